// SIGINT / SIGTERM for every command: a flag the command's long steps check, so that a signal
// stops the run where it is, its temporaries removed and nothing final written (130 / 143).
// In the pipeline because the four commands share it (a command's file includes no other
// command's header); only the executable installs it (main.cpp), never the Python module.
#pragma once

#include <atomic>

namespace artrack::app {

// From now on SIGINT / SIGTERM set the flag stop_signal() points to (to the signal's number)
// instead of ending the process; a second signal is not caught (it ends the process at once).
// The executable calls it before main (main.cpp's preinit entry), so that a signal while the
// run starts or reads its inputs is not missed. It only calls sigaction: it may run before any
// library is initialised. Without SA_RESTART: a read blocked on a terminal or a pipe
// (`solve --input -`) returns at the signal instead of waiting for more input.
void catch_stop_signals();

// The flag: 0, or the signal caught. Only a command that checks it at each long step may
// catch the signals (a flag nobody reads would make the command ignore them).
const std::atomic<int>* stop_signal();

// "SIGINT", "SIGTERM" or "a signal": for the one line a stopped command writes.
const char* stop_signal_name(int sig);

}  // namespace artrack::app
