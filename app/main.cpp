// artrack: augmented-reality tracking for recorded video. Subcommands:
//   solve   batches of pose problems in JSON (DESIGN.md contract)
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "solve_command.hpp"

int main(int argc, char** argv) {
  CLI::App app{"artrack " ARTRACK_VERSION ": AR tracking pipeline for recorded video"};
  app.require_subcommand(1);
  app.set_version_flag("--version", ARTRACK_VERSION);

  std::string solve_input = "-";
  CLI::App* solve = app.add_subcommand(
      "solve", "Solve pose problems given as JSON (file or '-' for stdin); results on stdout");
  solve->add_option("--input,-i", solve_input, "input JSON file, or - for stdin")
      ->capture_default_str();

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
  return artrack::app::kExitBadInput;
}
