// libFuzzer harness: the model file reader (load_model_file) on arbitrary bytes, as .cao and as
// .obj. An accepted model has its indices in range and at least 4 points.
#include "artrack/detect/model_file.hpp"
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  for (const char* name : {"model.cao", "model.obj"}) {
    std::string error;
    const auto m = artrack::detect::load_model_file(artrack::fuzz::write_input(data, size, name),
                                                    &error);
    if (!m) {
      if (error.empty()) __builtin_trap();
      continue;
    }
    if (m->points.size() < 4) __builtin_trap();
    for (const auto& face : m->faces)
      for (int i : face)
        if (i < 0 || static_cast<size_t>(i) >= m->points.size()) __builtin_trap();
    for (const auto& line : m->lines)
      for (int i : line)
        if (i < 0 || static_cast<size_t>(i) >= m->points.size()) __builtin_trap();
  }
  return 0;
}
