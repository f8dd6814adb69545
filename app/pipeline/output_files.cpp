#include "pipeline/output_files.hpp"

#include <fcntl.h>
#include <signal.h>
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
#include <iterator>
#include <mutex>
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

// The process id in a temporary of StagedFile's naming (`.<stem>.<pid>-<8 hex>.partial<ext>`),
// or 0 when `name` is not one.
long temporary_owner(const std::string& name) {
  if (name.empty() || name[0] != '.') return 0;
  const auto partial = name.rfind(".partial");
  if (partial == std::string::npos || partial == 0) return 0;
  const auto dot = name.rfind('.', partial - 1);
  if (dot == std::string::npos) return 0;
  const std::string id = name.substr(dot + 1, partial - dot - 1);  // "<pid>-<hex>"
  const auto dash = id.find('-');
  if (dash == std::string::npos || dash == 0 || dash > 9 || id.size() - dash - 1 != 8 ||
      id.find_first_not_of("0123456789") != dash ||
      id.find_first_not_of("0123456789abcdef", dash + 1) != std::string::npos)
    return 0;
  return std::stol(id.substr(0, dash));
}

// Whether process `pid` is gone: no such process, or a zombie (dead, its parent has not yet
// collected it; its id is still taken).
bool process_gone(long pid) {
  if (::kill(static_cast<pid_t>(pid), 0) != 0) return errno == ESRCH;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  return close != std::string::npos && close + 2 < text.size() &&
         (text[close + 2] == 'Z' || text[close + 2] == 'X');
}

// Removes, once per folder and process, the temporaries of StagedFile's naming whose process
// is gone (a run killed by SIGKILL cannot remove its own). Only regular files of this user are
// removed; a temporary of a live process, or of a process id now reused, is left.
void remove_stale_temporaries(const fs::path& folder) {
  static std::mutex mutex;
  static std::set<std::string> swept;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (!swept.insert(identity(folder.empty() ? "." : folder.string())).second) return;
  }
  std::error_code ec;
  for (auto it = fs::directory_iterator(folder.empty() ? "." : folder, ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const long pid = temporary_owner(name);
    if (pid <= 0 || pid == static_cast<long>(getpid())) continue;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !S_ISREG(st.st_mode) || st.st_uid != geteuid())
      continue;
    if (process_gone(pid)) ::unlink(it->path().c_str());
  }
}

}  // namespace

bool check_run_paths(const std::vector<NamedPath>& inputs, const std::vector<NamedPath>& outputs,
                     std::string* error) {
  // A path's identity, and (for an existing file) its device and inode: a hard link or a
  // bind mount names the same file under another path.
  struct Known {
    std::string id;
    dev_t dev = 0;
    ino_t ino = 0;
    bool exists = false;
    const NamedPath* named = nullptr;
  };
  const auto known = [](const NamedPath& p) {
    Known k{identity(p.path), 0, 0, false, &p};
    struct stat st {};
    if (::stat(p.path.c_str(), &st) == 0) k.dev = st.st_dev, k.ino = st.st_ino, k.exists = true;
    return k;
  };
  std::vector<Known> all;
  for (const auto& p : inputs)
    if (!p.path.empty()) all.push_back(known(p));
  for (const auto& p : outputs) {
    if (p.path.empty()) continue;
    struct stat st {};
    if (lstat(p.path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
      *error = p.label + " " + p.path + ": exists and is not a regular file; refusing to replace it";
      return false;
    }
    const Known k = known(p);
    for (const Known& other : all)
      if (other.id == k.id || (k.exists && other.exists && other.dev == k.dev &&
                               other.ino == k.ino)) {
        *error = p.label + " " + p.path + " and " + other.named->label + " " + other.named->path +
                 " name the same file";
        return false;
      }
    all.push_back(k);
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
  remove_stale_temporaries(f.parent_path());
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
