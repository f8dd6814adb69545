// `artrack solve`: reads a solve document (a file or standard input) and writes the results
// on standard output; the document's format is the pipeline's (pipeline/solve_json.hpp).
#pragma once

// The CLI's layer: artrack_commands defines this for itself and for whatever links it (the
// executable, the commands' tests). The pipeline and the Python module do not link it, so a
// command's header included there fails to compile.
#ifndef ARTRACK_COMMANDS_LAYER
#error "commands/ is the CLI's layer: the pipeline and the Python module must not include it"
#endif

#include <string>

namespace CLI {
class App;
}

namespace artrack::app {

// What `solve`'s command line fills.
struct SolveCommand {
  CLI::App* sub = nullptr;  // the subcommand, once added
  std::string input = "-";  // a file, or "-" for standard input
};

void add_solve_command(CLI::App& app, SolveCommand* command);

// The parsed command run; its exit code.
int run_solve_command(const SolveCommand& command);

}  // namespace artrack::app
