// libFuzzer harness: the regress manifest reader (load_regress_manifest) on arbitrary bytes.
// Every accepted entry name is plain and every golden path inside the manifest's folder.
#include <filesystem>

#include "fuzz_file.hpp"
#include "commands/regress_command.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string error;
  const std::string path = artrack::fuzz::write_input(data, size, "manifest.json");
  const auto manifest = artrack::app::load_regress_manifest(path, &error);
  if (!manifest) {
    if (error.empty()) __builtin_trap();
    return 0;
  }
  const auto folder = std::filesystem::path(path).parent_path().string();
  for (const auto& e : manifest->entries) {
    if (e.name.empty() || e.name.find('/') != std::string::npos) __builtin_trap();
    for (const std::string& golden : {e.expected_image, e.expected_poses})
      if (golden.rfind(folder + "/", 0) != 0 || golden.find("/../") != std::string::npos)
        __builtin_trap();
  }
  return 0;
}
