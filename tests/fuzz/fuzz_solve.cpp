// libFuzzer harness: `artrack solve` on arbitrary bytes (the JSON reader, the field checks and
// every solver behind them). Must never crash, hang or leak; the exit code is any of 0 or 2.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "pipeline/solve_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::ostringstream out, err;
  const int code = artrack::app::run_solve(text, "fuzz", out, err);
  if (code != artrack::app::kExitOk && code != artrack::app::kExitBadInput) std::abort();
  return 0;
}
