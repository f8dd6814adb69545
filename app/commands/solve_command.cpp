#include "commands/solve_command.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>
#include <string>
#include <vector>

#include "artrack/detect/input_file.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/solve_json.hpp"

namespace artrack::app {

void add_solve_command(CLI::App& app, SolveCommand* c) {
  c->sub = app.add_subcommand(
      "solve", "Solve pose problems given as JSON (file or '-' for stdin); results on stdout");
  c->sub->add_option("--input,-i", c->input, "input JSON file, or - for stdin")
      ->capture_default_str();
}

int run_solve_command(const SolveCommand& c) {
  // The input is capped (/dev/urandom reached 4 GB in 16 s) and is a regular file or stdin:
  // a device or a FIFO by name is refused, never read.
  constexpr size_t kMaxSolveInputBytes = size_t{256} << 20;
  std::string text, why;
  if (c.input == "-") {
    std::vector<char> buffer(1 << 16);
    while (std::cin.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) ||
           std::cin.gcount() > 0) {
      const size_t n = static_cast<size_t>(std::cin.gcount());
      // Grown by doubling, but never past the cap and one buffer: a string's own doubling
      // held 512 MB for 300 MB of input.
      if (text.size() + n > text.capacity())
        text.reserve(std::min(std::max(2 * text.capacity(), text.size() + n),
                              kMaxSolveInputBytes + buffer.size()));
      text.append(buffer.data(), n);
      if (text.size() > kMaxSolveInputBytes) {
        std::cerr << "standard input (-): larger than 256 MB; refused\n";
        return kExitBadInput;
      }
    }
  } else if (!detect::read_regular_file(c.input, kMaxSolveInputBytes, &text, &why)) {
    std::cerr << c.input << ": " << why << "\n";
    return kExitBadInput;
  }
  return run_solve(text, c.input, std::cout, std::cerr);
}

}  // namespace artrack::app
