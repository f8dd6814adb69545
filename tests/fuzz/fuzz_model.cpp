// libFuzzer harness: the model file reader (load_model_file) on arbitrary bytes, as .cao and as
// .obj. An accepted model has its indices in range and at least 4 points, and stays within the
// point limit it was given.
//
// An input is up to four files, separated by lines "====": model.cao (the one loaded), b.cao,
// c.cao, d.cao (or .obj), so that load("b.cao") includes, diamonds and cycles between files
// are explored (tests/fuzz/corpus/model/diamond.cao).
#include <map>
#include <string>
#include <vector>

#include "artrack/detect/model_file.hpp"
#include "fuzz_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<std::string> parts;
  for (size_t at = 0; parts.size() < 4;) {
    const size_t next = text.find("\n====\n", at);
    parts.push_back(text.substr(at, next == std::string::npos ? std::string::npos : next - at));
    if (next == std::string::npos) break;
    at = next + 6;
  }
  constexpr size_t kLimit = 1000;  // small, so that the expansion limit is reached often
  for (const char* ext : {".cao", ".obj"}) {
    static const char* const kNames[] = {"model", "b", "c", "d"};
    // A file is rewritten only when its content changes (most inputs are one file: the
    // other three stay empty), so that the harness runs about as fast as with one file.
    static std::map<std::string, std::string> written;
    for (size_t i = 0; i < 4; ++i) {
      const std::string part = i < parts.size() ? parts[i] : "";
      const std::string name = std::string(kNames[i]) + ext;
      const auto it = written.find(name);
      if (it != written.end() && it->second == part) continue;
      artrack::fuzz::write_input(reinterpret_cast<const uint8_t*>(part.data()), part.size(),
                                 name.c_str());
      written[name] = part;
    }
    std::string error;
    const auto m = artrack::detect::load_model_file(
        (artrack::fuzz::input_dir() / (std::string("model") + ext)).string(), &error, kLimit);
    if (!m) {
      if (error.empty()) __builtin_trap();
      continue;
    }
    if (m->points.size() < 4 || m->points.size() > kLimit) __builtin_trap();
    for (const auto& face : m->faces)
      for (int i : face)
        if (i < 0 || static_cast<size_t>(i) >= m->points.size()) __builtin_trap();
    for (const auto& line : m->lines)
      for (int i : line)
        if (i < 0 || static_cast<size_t>(i) >= m->points.size()) __builtin_trap();
  }
  return 0;
}
