// libFuzzer harness: the calibration reader (load_calibration: OpenCV's FileStorage, then our
// field checks) on arbitrary bytes, as YAML.
#include "artrack/detect/calibration.hpp"
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string error;
  const auto calib = artrack::detect::load_calibration(
      artrack::fuzz::write_input(data, size, "calib.yml"), &error);
  if (!calib && error.empty()) __builtin_trap();
  if (calib && !(calib->camera.fx > 0 && calib->image_width > 0)) __builtin_trap();
  return 0;
}
