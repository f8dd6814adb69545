// `artrack regress`: headless regression on golden frames (data/golden/manifest.json).
#pragma once

// The CLI's layer: artrack_commands defines this for itself and for whatever links it (the
// executable, the commands' tests). The pipeline and the Python module do not link it, so a
// command's header included there fails to compile.
#ifndef ARTRACK_COMMANDS_LAYER
#error "commands/ is the CLI's layer: the pipeline and the Python module must not include it"
#endif

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "artrack/render/gl_context.hpp"

namespace CLI {
class App;
}

namespace artrack::app {

struct RegressOptions {
  std::string manifest;  // empty: golden/manifest.json in the bundled data (find_data_dir)
  std::string out_dir = "out/regress";
  bool update = false;                // rewrite the golden files instead of comparing
  // or egl: the same golden frames must pass with both
  render::GlBackend gl_backend = render::GlBackend::osmesa;
  // Set (to the signal's number) by a signal handler: the run stops at the next entry or frame
  // read, writes nothing (no golden file replaced, no summary) and returns 128 + the signal.
  const std::atomic<int>* stop_signal = nullptr;
};

// The comparison policy (manifest "policy"; these are the defaults).
struct RegressPolicy {
  int pixel_tolerance = 12;            // a pixel differs when a channel moves by more than this
  double max_differing_share = 0.001;  // ... and at most this share of the pixels may differ
  double min_psnr_db = 38.0;
  double max_rotation_deg = 0.02;
  double max_translation_rel = 3e-4;  // |t - t_golden| / |t_golden|
};

struct RegressEntry {
  std::string name, video, calib, scene, expected_image, expected_poses;
  long frame = 0;
};

struct RegressManifest {
  RegressPolicy policy;
  std::vector<RegressEntry> entries;
};

// Reads and checks a manifest (entry names plain, golden paths inside the manifest's folder,
// inputs resolved against it); nullopt and "path: field: reason" otherwise.
std::optional<RegressManifest> load_regress_manifest(const std::string& path, std::string* error);

// 0: every entry within tolerance (or updated); 1: a regression (diff images and a summary in
// out_dir) or a renderer other than llvmpipe; 2: unreadable manifest or entry inputs; 128 + the
// signal when stopped. Every output is written at the end, all or none.
int run_regress(const RegressOptions& options);

// What `regress`'s command line fills; run_regress(options) runs it.
struct RegressCommand {
  CLI::App* sub = nullptr;  // the subcommand, once added
  RegressOptions options;
  std::string gl_backend = "osmesa";  // --gl-backend, parsed into options.gl_backend
};

void add_regress_command(CLI::App& app, RegressCommand* command);
// The parsed command line run: its --gl-backend read, then run_regress.
int run_regress_command(RegressCommand& command);

}  // namespace artrack::app
