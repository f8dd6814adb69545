#include "commands/solve_command.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "artrack/detect/input_file.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/solve_json.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {

void add_solve_command(CLI::App& app, SolveCommand* c) {
  c->sub = app.add_subcommand(
      "solve", "Solve pose problems given as JSON (file or '-' for stdin); results on stdout");
  c->sub->add_option("--input,-i", c->input, "input JSON file, or - for stdin")
      ->capture_default_str();
}

namespace {

// `text` written whole to standard output, a write cut short by a signal resumed: once the
// results are complete a signal comes too late to stop them half-way. False on a write error.
bool write_stdout(const std::string& text) {
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(STDOUT_FILENO, text.data() + done, text.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

// 128 + the signal, with one line, once SIGINT / SIGTERM has come while the input is read.
int stopped_reading(const std::atomic<int>* stop) {
  const int sig = stop->load();
  if (sig == 0) return 0;
  std::cerr << "solve: stopped by " << stop_signal_name(sig)
            << " while reading the input; no output written\n";
  return 128 + sig;
}

}  // namespace

int run_solve_command(const SolveCommand& c) {
  // The input is capped (/dev/urandom reached 4 GB in 16 s) and is a regular file or stdin:
  // a device or a FIFO by name is refused, never read.
  constexpr size_t kMaxSolveInputBytes = size_t{256} << 20;
  const std::atomic<int>* stop = stop_signal();
  std::string text, why;
  if (c.input == "-") {
    std::vector<char> buffer(1 << 16);
    // A signal while the read waits on a terminal or a pipe ends the read (the handler has no
    // SA_RESTART): the run stops then instead of waiting for input that may never come.
    while (stop->load() == 0 &&
           (std::cin.read(buffer.data(), static_cast<std::streamsize>(buffer.size())) ||
            std::cin.gcount() > 0)) {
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
    if (const int code = stopped_reading(stop)) return code;
    std::cerr << c.input << ": " << why << "\n";
    return kExitBadInput;
  }
  if (const int code = stopped_reading(stop)) return code;
  // The results are collected and written at once, after run_solve's last check of the flag.
  std::ostringstream results;
  const int code = run_solve(text, c.input, results, std::cerr, stop);
  if (code != kExitOk) return code;
  if (!write_stdout(results.str())) {
    std::cerr << "solve: cannot write the results to standard output: " << std::strerror(errno)
              << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace artrack::app
