// Writing a command's outputs so that nothing partial is ever left in place and nothing is
// written where it should not be:
//   - every output is written to a temporary of its own in the final file's folder, created
//     exclusively (O_CREAT | O_EXCL, a unique name: a planted symlink or a concurrent run is
//     never followed or shared), and renamed over the final name only when complete;
//   - the renames of one run happen under an advisory lock on each output folder, so two runs
//     writing the same outputs leave one run's complete set, never a mix;
//   - an existing output that is not a regular file (a device, a folder, a symlink) is refused
//     before anything is written, and so are two paths of a run that name the same file;
//   - a temporary not committed is removed (StagedFile's destructor).
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace artrack::app {

// A labelled path of a run ("--video", path).
struct NamedPath {
  std::string label, path;
};

// False and a message naming both options when two of the paths (inputs or outputs) are the
// same file (compared after resolving '.', '..' and symlinks of existing parents), or when an
// output exists and is not a regular file.
bool check_run_paths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                     std::string* error);

class StagedFile {
 public:
  StagedFile() = default;
  // Creates the folder of `final_path` if needed and an empty, exclusively created temporary
  // beside it: `.<name>.<unique>.partial<ext>` (the extension kept, for writers that choose a
  // container from it). False and a reason on failure.
  bool create(const std::string& final_path, std::string* error);
  ~StagedFile();
  StagedFile(StagedFile&& other) noexcept;
  StagedFile& operator=(StagedFile&& other) noexcept;
  StagedFile(const StagedFile&) = delete;
  StagedFile& operator=(const StagedFile&) = delete;

  const std::string& temp() const { return temp_; }
  const std::string& final_path() const { return final_; }
  void discard();  // removes the temporary (idempotent)

 private:
  friend bool commit_all(std::vector<StagedFile*> files, std::string* error);
  std::string temp_, final_;
};

// Renames every temporary over its final name, under an exclusive lock on each folder
// involved. On failure the renames not yet done are discarded and the reason returned (an
// earlier output of the same name is then still the old one for those files).
bool commit_all(std::vector<StagedFile*> files, std::string* error);

// Writes `text` to `path` (truncating it): false unless the write, the flush and the close
// all succeeded (a full disk shows at the flush).
bool write_text_checked(const std::string& path, const std::string& text);

// Writes `text` to `path` through a StagedFile: write_text_checked, then renamed.
bool write_file_atomically(const std::string& path, const std::string& text, std::string* error);

}  // namespace artrack::app
