// What the two offscreen backends share (internal to render/).
#pragma once

#include <string>

namespace artrack::render::detail {

// GL_RENDERER of the current context ("llvmpipe (LLVM 15.0.6, 256 bits)").
std::string current_renderer();
// Sizes a context may have; false and a reason otherwise.
bool valid_render_size(int width, int height, std::string* error);

}  // namespace artrack::render::detail
