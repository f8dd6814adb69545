// libFuzzer harness: the scene reader (load_scene) on arbitrary bytes.
#include "fuzz_file.hpp"
#include "pipeline/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string error;
  const auto scene = artrack::app::load_scene(artrack::fuzz::write_input(data, size, "scene.json"),
                                              &error);
  if (!scene && error.empty()) __builtin_trap();  // a refusal always says why
  return 0;
}
