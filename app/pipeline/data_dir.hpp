// Where the bundled data is (the sample `overlay` runs with no input, the golden frames of
// `regress`, the examples): found from the running binary's own place, so that an installed
// prefix moved elsewhere still reads its own data and never the source tree it was built from.
#pragma once

#include <string>

namespace artrack::app {

// The bundled data for the binary (executable or Python module) at `binary`: its folder joined
// with `to_data` (the installed layout's relative path, e.g. "../share/artrack") where that
// folder exists; otherwise, for a binary inside the build tree, the source tree's data/; else
// the installed path all the same, so that a missing file's message names where it was looked
// for.
std::string find_data_dir(const std::string& binary, const std::string& to_data);

// The source tree's data/: for programs that run from the build tree only (tests, benchmarks).
std::string source_data_dir();

// The running executable's path (/proc/self/exe); "" when it cannot be read.
std::string executable_path();

}  // namespace artrack::app
