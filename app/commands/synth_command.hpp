// `artrack synth`: makes the bundled sample, a recorded-looking clip of a tag board on a
// textured table along a smooth camera path, with its ground truth.
#pragma once

// The CLI's layer: artrack_commands defines this for itself and for whatever links it (the
// executable, the commands' tests). The pipeline and the Python module do not link it, so a
// command's header included there fails to compile.
#ifndef ARTRACK_COMMANDS_LAYER
#error "commands/ is the CLI's layer: the pipeline and the Python module must not include it"
#endif

#include <atomic>
#include <map>
#include <string>

#include "artrack/core/pose.hpp"

namespace CLI {
class App;
}

namespace artrack::app {

struct SynthOptions {
  std::string out_dir = "data/sample";
  int width = 640, height = 480;
  double focal = 0;          // px; 0: 600 x width / 640 (the sample's field of view at any size)
  double k1 = 0, k2 = 0;     // radial lens distortion of the clip (written to calib.yml)
  // Hand-held shake: the aim wobbles by about this many degrees at 3-7 Hz (0: the sample's
  // smooth path); and the camera's distance from the board scaled (smaller tags, noisier poses).
  double shake_deg = 0;
  double distance_scale = 1;
  double fps = 30.0;
  double seconds = 10.0;
  unsigned seed = 7;
  double noise_sigma = 2.0;  // sensor noise, grey levels
  double blur_sigma = 0.6;   // optical blur, pixels
  std::string codec = "mp4v";
  std::string png_dir;  // also write every frame losslessly as PNG here (empty: no)
  // Set (to the signal's number) by a signal handler: the run stops at the next frame, removes
  // its temporaries, writes nothing and returns 128 + the signal. Null: never stopped.
  const std::atomic<int>* stop_signal = nullptr;
};

// Writes sample.mp4, calib.yml, scene.json, texture.png and ground_truth.csv into out_dir (and
// the frames into png_dir): each staged beside its final name and all renamed together at the
// end, so that a stopped or failed run leaves none of them, not even in part.
int run_synth(const SynthOptions& options);

// ground_truth.csv as run_synth writes it (frame,time_s,rx,ry,rz,tx,ty,tz): cam_from_board by
// frame; rows that do not parse are skipped.
std::map<long, Pose> read_ground_truth(const std::string& path);

// What `synth`'s command line fills.
struct SynthCommand {
  CLI::App* sub = nullptr;  // the subcommand, once added
  SynthOptions options;
};

void add_synth_command(CLI::App& app, SynthCommand* command);
// The parsed command run with the stop flag of SIGINT / SIGTERM (pipeline/stop_signals.hpp).
int run_synth_command(SynthCommand& command);

}  // namespace artrack::app
