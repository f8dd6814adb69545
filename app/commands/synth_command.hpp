// `artrack synth`: makes the bundled sample, a recorded-looking clip of a tag board on a
// textured table along a smooth camera path, with its ground truth.
#pragma once

#include <string>

namespace artrack::app {

struct SynthOptions {
  std::string out_dir = "data/sample";
  int width = 640, height = 480;
  double fps = 30.0;
  double seconds = 10.0;
  unsigned seed = 7;
  double noise_sigma = 2.0;  // sensor noise, grey levels
  double blur_sigma = 0.6;   // optical blur, pixels
  std::string codec = "mp4v";
  std::string png_dir;  // also write every frame losslessly as PNG here (empty: no)
};

// Writes sample.mp4, calib.yml, scene.json, texture.png and ground_truth.csv into out_dir.
int run_synth(const SynthOptions& options);

}  // namespace artrack::app
