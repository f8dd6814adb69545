// The readers that take a path (scene, calibration, regress manifest) get the fuzzer's bytes
// through a temporary file of the right extension, in a folder of their own.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace artrack::fuzz {

// The harness's own folder (one per process).
inline const std::filesystem::path& input_dir() {
  static const std::filesystem::path dir = [] {
    const auto d = std::filesystem::temp_directory_path() /
                   ("artrack_fuzz_" + std::to_string(getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

inline std::string write_input(const uint8_t* data, size_t size, const char* name) {
  const std::string path = (input_dir() / name).string();
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path;
}

}  // namespace artrack::fuzz
