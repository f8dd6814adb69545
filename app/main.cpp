// artrack: augmented-reality tracking for recorded video. Subcommands:
//   solve   batches of pose problems in JSON (DESIGN.md contract)
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "solve_command.hpp"
#include "synth_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"artrack " ARTRACK_VERSION ": AR tracking pipeline for recorded video"};
  app.require_subcommand(1);
  app.set_version_flag("--version", ARTRACK_VERSION);

  std::string solve_input = "-";
  CLI::App* solve = app.add_subcommand(
      "solve", "Solve pose problems given as JSON (file or '-' for stdin); results on stdout");
  solve->add_option("--input,-i", solve_input, "input JSON file, or - for stdin")
      ->capture_default_str();

  artrack::app::SynthOptions synth_options;
  CLI::App* synth = app.add_subcommand(
      "synth", "Make the bundled sample: a tag board clip with ground truth, calib and scene");
  synth->add_option("--out-dir", synth_options.out_dir, "output folder")->capture_default_str();
  synth->add_option("--seconds", synth_options.seconds, "clip length")->capture_default_str();
  synth->add_option("--fps", synth_options.fps, "frame rate")->capture_default_str();
  synth->add_option("--seed", synth_options.seed, "noise seed")->capture_default_str();
  synth->add_option("--codec", synth_options.codec, "fourcc (mp4v, avc1, MJPG)")
      ->capture_default_str();
  synth->add_option("--png-dir", synth_options.png_dir, "also write each frame as PNG here");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : artrack::app::kExitBadInput;
  }

  if (solve->parsed()) {
    std::string text;
    if (solve_input == "-") {
      text.assign(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
    } else {
      std::ifstream file(solve_input, std::ios::binary);
      if (!file) {
        std::cerr << solve_input << ": cannot open file\n";
        return artrack::app::kExitBadInput;
      }
      std::ostringstream buffer;
      buffer << file.rdbuf();
      text = buffer.str();
    }
    return artrack::app::run_solve(text, solve_input, std::cout, std::cerr);
  }
  if (synth->parsed()) return artrack::app::run_synth(synth_options);
  return artrack::app::kExitBadInput;
}
