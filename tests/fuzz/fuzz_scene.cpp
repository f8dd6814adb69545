// libFuzzer harness: the scene reader (load_scene) on arbitrary bytes. Beside the scene lie
// inputs of other kinds for it to name (tests/fuzz/corpus/scene/special_files.json): FIFOs
// (fifo.cao, fifo.png: opening one for reading would block the harness, a hang), a folder
// (dir.cao, dir.png) and a small valid model (box.cao).
#include <sys/stat.h>

#include <fstream>

#include "fuzz_file.hpp"
#include "pipeline/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool prepared = [] {
    const auto& dir = artrack::fuzz::input_dir();
    for (const char* fifo : {"fifo.cao", "fifo.png"}) ::mkfifo((dir / fifo).c_str(), 0600);
    for (const char* folder : {"dir.cao", "dir.png"}) std::filesystem::create_directories(dir / folder);
    std::ofstream(dir / "box.cao")
        << "V1\n8\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n0\n0\n6\n"
           "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 0 4 7 3\n0\n0\n";
    return true;
  }();
  (void)prepared;
  std::string error;
  const auto scene = artrack::app::load_scene(artrack::fuzz::write_input(data, size, "scene.json"),
                                              &error);
  if (!scene && error.empty()) __builtin_trap();  // a refusal always says why
  return 0;
}
