#include "pipeline/data_dir.hpp"

#include <algorithm>
#include <filesystem>
#include <system_error>

namespace artrack::app {

namespace fs = std::filesystem;

std::string find_data_dir(const std::string& binary, const std::string& to_data) {
  std::error_code ec;
  const fs::path installed = (fs::absolute(binary, ec).parent_path() / to_data).lexically_normal();
  if (fs::is_directory(installed, ec)) return installed.string();
  // Only a binary the build tree holds falls back to the sources: an installed one reading them
  // would work where it was built and nowhere else.
  const fs::path build = fs::weakly_canonical(ARTRACK_BUILD_DIR, ec);
  const fs::path at = fs::weakly_canonical(binary, ec);
  if (!binary.empty() && !build.empty() &&
      std::mismatch(build.begin(), build.end(), at.begin(), at.end()).first == build.end())
    return source_data_dir();
  return installed.string();
}

std::string source_data_dir() { return ARTRACK_SOURCE_DATA_DIR; }

std::string executable_path() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

}  // namespace artrack::app
