// Exit codes shared by every command and by run_overlay (docs/DESIGN.md).
#pragma once

namespace artrack::app {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;      // failure while running (a write, the renderer)
inline constexpr int kExitBadInput = 2;     // bad input: the message names the file and field
inline constexpr int kExitCancelled = 130;  // run_overlay's on_frame asked to stop

}  // namespace artrack::app
