#include "pipeline/output_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

namespace artrack::app {

namespace {

namespace fs = std::filesystem;

// The file a path names, for comparing paths: the existing part resolved through symlinks,
// the rest normalized.
std::string identity(const std::string& path) {
  std::error_code ec;
  const fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec);
  return ec ? fs::absolute(path).lexically_normal().string() : p.string();
}

std::string unique_suffix() {
  static std::atomic<unsigned> counter{0};
  std::random_device rd;
  const unsigned long r = (static_cast<unsigned long>(rd()) << 16) ^ counter++;
  char b[64];
  std::snprintf(b, sizeof b, "%d-%08lx", static_cast<int>(getpid()), r & 0xffffffffUL);
  return b;
}

}  // namespace

bool check_run_paths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                     std::string* error) {
  std::vector<std::pair<std::string, const NamedPath*>> all;
  for (const auto& p : inputs)
    if (!p.path.empty()) all.emplace_back(identity(p.path), &p);
  for (const auto& p : outputs) {
    if (p.path.empty()) continue;
    struct stat st {};
    if (lstat(p.path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
      *error = p.label + " " + p.path + ": exists and is not a regular file; refusing to replace it";
      return false;
    }
    const std::string id = identity(p.path);
    for (const auto& [other_id, other] : all)
      if (other_id == id) {
        *error = p.label + " " + p.path + " and " + other->label + " " + other->path +
                 " name the same file";
        return false;
      }
    all.emplace_back(id, &p);
  }
  return true;
}

bool StagedFile::create(const std::string& final_path, std::string* error) {
  discard();
  const fs::path f(final_path);
  std::error_code ec;
  if (!f.parent_path().empty()) {
    fs::create_directories(f.parent_path(), ec);
    if (ec) {
      *error = f.parent_path().string() + ": cannot create the folder: " + ec.message();
      return false;
    }
  }
  for (int attempt = 0; attempt < 16; ++attempt) {
    // Built by append: GCC 12 warns (-Wrestrict, a false positive) on "." + std::string.
    std::string name = ".";
    name += f.stem().string();
    name += '.';
    name += unique_suffix();
    name += ".partial";
    name += f.extension().string();
    const fs::path t = f.parent_path() / name;
    const int fd = ::open(t.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0644);
    if (fd >= 0) {
      ::close(fd);
      temp_ = t.string();
      final_ = final_path;
      return true;
    }
    if (errno != EEXIST) {
      *error = final_path + ": cannot write in its folder: " + std::strerror(errno);
      return false;
    }
  }
  *error = final_path + ": cannot make a unique temporary name";
  return false;
}

StagedFile::~StagedFile() { discard(); }

StagedFile::StagedFile(StagedFile&& other) noexcept
    : temp_(std::move(other.temp_)), final_(std::move(other.final_)) {
  other.temp_.clear();
}

StagedFile& StagedFile::operator=(StagedFile&& other) noexcept {
  if (this != &other) {
    discard();
    temp_ = std::move(other.temp_);
    final_ = std::move(other.final_);
    other.temp_.clear();
  }
  return *this;
}

void StagedFile::discard() {
  if (!temp_.empty()) ::unlink(temp_.c_str());
  temp_.clear();
}

bool commit_all(std::vector<StagedFile*> files, std::string* error) {
  // One lock per folder, taken in a fixed order (no deadlock between runs).
  std::set<std::string> folders;
  for (const StagedFile* f : files) {
    const fs::path parent = fs::path(f->final_).parent_path();
    folders.insert(parent.empty() ? "." : parent.string());
  }
  std::vector<int> locks;
  for (const std::string& folder : folders) {
    const int fd = ::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
      ::flock(fd, LOCK_EX);
      locks.push_back(fd);
    }
  }
  bool ok = true;
  for (StagedFile* f : files) {
    if (!ok || f->temp_.empty()) {
      f->discard();
      continue;
    }
    if (::rename(f->temp_.c_str(), f->final_.c_str()) != 0) {
      *error = f->final_ + ": cannot move the finished file into place: " + std::strerror(errno);
      ok = false;
      f->discard();
      continue;
    }
    f->temp_.clear();
  }
  for (int fd : locks) ::close(fd);  // closing releases the lock
  return ok;
}

bool write_text_checked(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
  out.flush();
  out.close();
  return static_cast<bool>(out);
}

bool write_file_atomically(const std::string& path, const std::string& text, std::string* error) {
  StagedFile staged;
  if (!staged.create(path, error)) return false;
  if (!write_text_checked(staged.temp(), text)) {
    *error = path + ": cannot write (disk full?)";
    return false;
  }
  return commit_all({&staged}, error);
}

}  // namespace artrack::app
