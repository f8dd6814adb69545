// The solve document: batches of pose problems in JSON, and their results (the contract in
// docs/DESIGN.md). `artrack solve` (commands/solve_command.cpp) and the Python module's
// solve_json() and solver options both read it here, so the two cannot drift apart.
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>

#include "artrack/core/camera.hpp"
#include "artrack/core/solve.hpp"
#include "pipeline/exit_codes.hpp"

namespace artrack::app {

// Reads the JSON text, solves every problem, writes the results JSON to `out`. `source_name`
// names the input in error messages ("-" for stdin). Errors that make the whole input
// unusable go to `err` as "source: field: reason" and return kExitBadInput; a bad problem only
// gets a non-ok status in its own result. `stop_signal`, when given, is read while the text is
// parsed and between problems: once it holds a signal's number, run_solve stops there, writes
// nothing to `out`, says so in one line on `err` and returns 128 + the signal.
int run_solve(const std::string& json_text, const std::string& source_name, std::ostream& out,
              std::ostream& err, const std::atomic<int>* stop_signal = nullptr);

// The `options` object of a solve document (JSON text, e.g. {"max_iterations": 50}), checked and
// converted as `artrack solve` does, for callers that are not the CLI (the Python module): false
// and "options.KEY: reason" in `error` for an unknown key or a bad value.
bool parse_solve_options(const std::string& options_json, const Camera& camera,
                         SolveOptions* options, std::string* error);

}  // namespace artrack::app
