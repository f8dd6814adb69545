// artrack: augmented-reality tracking for recorded video. One function per command, in its
// own file (commands/*_command.cpp): overlay, solve, synth, regress. What is here is the CLI's
// own: the command's name and unknown options answered with what they most likely stand for.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "commands/overlay_command.hpp"
#include "commands/regress_command.hpp"
#include "commands/solve_command.hpp"
#include "commands/synth_command.hpp"
#include "pipeline/did_you_mean.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {
namespace {

// The long option names `sub` takes, with their dashes ("--video").
std::vector<std::string> long_options(const CLI::App& sub) {
  std::vector<std::string> names = {"--help"};
  for (const CLI::Option* opt : sub.get_options())
    for (const std::string& n : opt->get_lnames()) names.push_back("--" + n);
  return names;
}

// What CLI11 says of an argument it did not expect ("The following arguments were not
// expected: --vidoe x.mp4"), said about the first such argument, with the option it most
// likely stands for; "" when every argument is known.
std::string unknown_argument(CLI::App& app, int argc, char** argv) {
  if (argc < 2) return "";
  const std::string command = argv[1];
  const CLI::App* sub = nullptr;
  for (const CLI::App* s : app.get_subcommands([](CLI::App*) { return true; }))
    if (s->get_name() == command) sub = s;
  if (!sub) return "";
  const std::vector<std::string> known = long_options(*sub);
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg.rfind("--", 0) != 0 || arg == "--") continue;
    const std::string name = arg.substr(0, arg.find('='));
    if (std::find(known.begin(), known.end(), name) != known.end()) continue;
    return command + ": unknown option " + name +
           did_you_mean(name, known) + " (artrack " + command + " --help lists " +
           "them)";
  }
  return "";
}

// A mistyped command: CLI11 says only "A subcommand is required". The message, or "".
std::string unknown_command(int argc, char** argv) {
  const std::vector<std::string> commands = {"overlay", "solve", "synth", "regress"};
  if (argc < 2 || argv[1][0] == '-' ||
      std::find(commands.begin(), commands.end(), argv[1]) != commands.end())
    return "";
  return std::string("artrack: unknown command ") + argv[1] + did_you_mean(argv[1], commands) +
         " (commands: overlay, solve, synth, regress; artrack --help)";
}

// The command line parsed; an exit code when that ends the run (--help, --version, an error).
std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::ExtrasError& e) {
    const std::string message = unknown_argument(app, argc, argv);
    if (message.empty()) return app.exit(e) == 0 ? 0 : kExitBadInput;
    std::cerr << message << "\n";
    return kExitBadInput;
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kExitBadInput;
  }
  return std::nullopt;
}

}  // namespace
}  // namespace artrack::app

namespace {

// Every command catches SIGINT / SIGTERM from the earliest point a program can: its
// executable's preinit array, which the dynamic loader runs once it has mapped and relocated
// the libraries and before any of their constructors (OpenCV's, Mesa's, LLVM's: about a third
// of the start) and before main. A signal while it starts or reads its inputs then stops it
// cleanly (130 / 143) instead of killing it. What comes before (exec and the loader's
// relocation of the 250 or so libraries) cannot catch a signal: docs/REFERENCE.md,
// "Reliability", says how long. Each of the four commands checks the flag at its long steps
// (overlay, solve, synth and regress); anything else (--help, --version, a mistyped command)
// keeps the default action: a flag nobody reads would make it ignore the signal.
void catch_stop_signals_early(int argc, char** argv, char**) {
  if (argc < 2) return;
  for (const char* command : {"overlay", "solve", "synth", "regress"})
    if (std::strcmp(argv[1], command) == 0) artrack::app::catch_stop_signals();
}

__attribute__((section(".preinit_array"), used)) void (*const kCatchStopSignalsEarly)(
    int, char**, char**) = &catch_stop_signals_early;

}  // namespace

int main(int argc, char** argv) try {
  using namespace artrack::app;
  if (const std::string m = unknown_command(argc, argv); !m.empty()) {
    std::cerr << m << "\n";
    return kExitBadInput;
  }
  CLI::App app{"artrack " ARTRACK_VERSION ": AR tracking pipeline for recorded video"};
  app.require_subcommand(1);
  app.set_version_flag("--version", ARTRACK_VERSION);
  SolveCommand solve;
  OverlayCommand overlay;
  RegressCommand regress;
  SynthCommand synth;
  add_solve_command(app, &solve);
  add_overlay_command(app, &overlay);
  add_regress_command(app, &regress);
  add_synth_command(app, &synth);
  if (const std::optional<int> code = parse(app, argc, argv)) return *code;

  if (solve.sub->parsed()) return run_solve_command(solve);
  if (synth.sub->parsed()) return run_synth_command(synth);
  if (regress.sub->parsed()) return run_regress_command(regress);
  if (overlay.sub->parsed()) return run_overlay_command(overlay);
  return kExitBadInput;
} catch (const std::bad_alloc&) {
  // An allocation failure no step reported itself (a failure of the machine: worth a retry).
  std::cerr << "artrack: out of memory\n";
  return artrack::app::kExitFailure;
} catch (const std::exception& e) {
  // Every known bad input is reported where it is read; this is the net for what is not.
  std::cerr << "artrack: internal error: " << e.what() << "\n";
  return artrack::app::kExitFailure;
}
