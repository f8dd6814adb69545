// Exit codes shared by every command and by run_overlay (docs/DESIGN.md).
#pragma once

namespace artrack::app {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;      // failure while running (a write, the renderer)
inline constexpr int kExitBadInput = 2;     // bad input: the message names the file and field
// `overlay`: every output written, but no target of the scene was posed in any frame. Its own
// code because, like bad input, running again on the same inputs gives the same result (a
// batch does not retry it), while a failure (1) may not.
inline constexpr int kExitNoTarget = 3;
inline constexpr int kExitCancelled = 130;  // run_overlay's on_frame asked to stop

}  // namespace artrack::app
