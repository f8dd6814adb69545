// `artrack overlay`: its command line (the pipeline's options, and what only the CLI decides:
// all inputs or none, where the outputs go, Ctrl-C) and its run (pipeline/overlay.hpp).
#pragma once

// The CLI's layer: artrack_commands defines this for itself and for whatever links it (the
// executable, the commands' tests). The pipeline and the Python module do not link it, so a
// command's header included there fails to compile.
#ifndef ARTRACK_COMMANDS_LAYER
#error "commands/ is the CLI's layer: the pipeline and the Python module must not include it"
#endif

#include <string>

#include "pipeline/overlay.hpp"

namespace CLI {
class App;
}

namespace artrack::app {

// What `overlay`'s command line fills.
struct OverlayCommand {
  CLI::App* sub = nullptr;  // the subcommand, once added
  OverlayOptions options;
  std::string frames_range, out_dir;
  std::string gl_backend = "osmesa";  // --gl-backend, parsed into options.gl_backend
  bool no_video = false;
};

void add_overlay_command(CLI::App& app, OverlayCommand* command);

// The parsed command run; its exit code.
int run_overlay_command(OverlayCommand& command);

}  // namespace artrack::app
