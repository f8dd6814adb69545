// `artrack regress`: headless regression on golden frames (data/golden/manifest.json).
#pragma once

#include <string>

namespace artrack::app {

struct RegressOptions {
  std::string manifest;  // empty: data/golden/manifest.json
  std::string out_dir = "out/regress";
  bool update = false;                // rewrite the golden files instead of comparing
  std::string gl_backend = "osmesa";  // or "egl": the same golden frames must pass with both
};

// 0: every entry within tolerance (or updated); 1: a regression (diff images and a summary in
// out_dir) or a renderer other than llvmpipe; 2: unreadable manifest or entry inputs.
int run_regress(const RegressOptions& options);

}  // namespace artrack::app
