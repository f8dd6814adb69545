#include "commands/regress_command.hpp"

#include <CLI/CLI.hpp>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "artrack/core/metrics.hpp"
#include "artrack/detect/video_source.hpp"
#include "pipeline/data_dir.hpp"
#include "pipeline/exit_codes.hpp"
#include "pipeline/output_files.hpp"
#include "pipeline/stages.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Expected {
  std::string target, status;
  Pose pose;
};

struct Failure {
  std::string what;
};

std::string resolve(const fs::path& base, const std::string& path) {
  return fs::path(path).is_absolute() ? path : (base / path).lexically_normal().string();
}

std::string poses_csv(const std::vector<track::TargetResult>& targets) {
  std::ostringstream f;
  f << "target,status,rx,ry,rz,tx,ty,tz\n";
  f.precision(12);
  for (const auto& t : targets) {
    f << t.target << "," << track::to_string(t.status);
    if (t.ok()) {
      const Vec3 r = rodrigues_from_rotation(t.cam_from_target.rotation);
      const Vec3& tr = t.cam_from_target.translation;
      f << "," << r.x() << "," << r.y() << "," << r.z() << "," << tr.x() << "," << tr.y() << ","
        << tr.z();
    } else {
      f << ",,,,,,";
    }
    f << "\n";
  }
  return f.str();
}

// Entry names become file names in the golden and the out folder: plain names only.
bool plain_name(const std::string& name) {
  if (name.empty() || name.size() > 128 || name[0] == '.') return false;
  for (unsigned char c : name)
    if (!std::isalnum(c) && c != '_' && c != '-' && c != '.') return false;
  return true;
}

// A golden file's path, relative to the manifest's folder and inside it.
std::string inside(const fs::path& base, const std::string& path, const std::string& field) {
  const fs::path p = fs::path(path).lexically_normal();
  if (p.is_absolute() || p.empty() || *p.begin() == "..")
    throw Failure{field + ": must be a path inside the manifest's folder, got " + path};
  return (base / p).string();
}

double cell_number(const std::string& cell, const std::string& where) {
  try {
    size_t used = 0;
    const double v = std::stod(cell, &used);
    if (used == cell.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw Failure{where + ": '" + cell + "' is not a number"};
}

std::vector<Expected> read_poses(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw Failure{path + ": cannot open golden poses (run with --update to create them)"};
  std::vector<Expected> out;
  std::string line;
  std::getline(f, line);
  int number = 1;
  while (std::getline(f, line)) {
    const std::string where = path + ":" + std::to_string(++number);
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() < 2) continue;
    Expected e;
    e.target = cells[0];
    e.status = cells[1];
    if (e.status == "ok" && cells.size() >= 8) {
      double v[6];
      for (int k = 0; k < 6; ++k) v[k] = cell_number(cells[2 + k], where);
      e.pose = Pose(rotation_from_rodrigues(Vec3(v[0], v[1], v[2])), Vec3(v[3], v[4], v[5]));
    }
    out.push_back(e);
  }
  // A golden file that compares nothing would pass anything.
  if (out.empty()) throw Failure{path + ": holds no target row (run with --update to make it)"};
  return out;
}

}  // namespace

std::optional<RegressManifest> load_regress_manifest(const std::string& manifest_path,
                                                     std::string* error) {
  json manifest;
  {
    std::ifstream f(manifest_path);
    if (!f) {
      *error = manifest_path + ": cannot open";
      return std::nullopt;
    }
    try {
      manifest = json::parse(f);
    } catch (const json::exception& e) {  // syntax, and numbers out of range (1e400)
      *error = manifest_path + ": not valid JSON: " + e.what();
      return std::nullopt;
    }
  }
  const fs::path base = fs::path(manifest_path).parent_path();
  RegressManifest out;
  RegressPolicy& policy = out.policy;
  std::vector<RegressEntry>& entries = out.entries;
  try {
    if (manifest.contains("policy")) {
      const json& p = manifest.at("policy");
      policy.pixel_tolerance = p.value("pixel_tolerance", policy.pixel_tolerance);
      policy.max_differing_share = p.value("max_differing_share", policy.max_differing_share);
      policy.min_psnr_db = p.value("min_psnr_db", policy.min_psnr_db);
      policy.max_rotation_deg = p.value("max_rotation_deg", policy.max_rotation_deg);
      policy.max_translation_rel = p.value("max_translation_rel", policy.max_translation_rel);
      if (policy.pixel_tolerance < 0 || policy.pixel_tolerance > 255)
        throw Failure{"policy.pixel_tolerance: must be in 0..255"};
      if (!(policy.max_differing_share >= 0 && policy.max_differing_share <= 1))
        throw Failure{"policy.max_differing_share: must be in 0..1"};
      if (!(policy.min_psnr_db >= 0 && policy.min_psnr_db <= 400))
        throw Failure{"policy.min_psnr_db: must be in 0..400"};
      if (!(policy.max_rotation_deg >= 0 && policy.max_rotation_deg <= 180))
        throw Failure{"policy.max_rotation_deg: must be in 0..180"};
      if (!(policy.max_translation_rel >= 0 && policy.max_translation_rel <= 1))
        throw Failure{"policy.max_translation_rel: must be in 0..1"};
    }
    if (!manifest.is_object() || !manifest.contains("entries") ||
        !manifest.at("entries").is_array())
      throw Failure{"entries: must be an array"};
    const json& list = manifest.at("entries");
    for (size_t i = 0; i < list.size(); ++i) {
      const json& e = list[i];
      RegressEntry entry;
      for (const char* key : {"name", "video", "calib", "scene"})
        if (!e.contains(key) || !e.at(key).is_string())
          throw Failure{"entries[" + std::to_string(i) + "]." + key + ": missing or not a string"};
      entry.name = e.at("name");
      if (!plain_name(entry.name))
        throw Failure{"entries[" + std::to_string(i) +
                      "].name: must be a plain name (letters, digits, '.', '_', '-', not "
                      "starting with '.'): it names the golden and diff files"};
      entry.video = resolve(base, e.at("video"));
      entry.calib = resolve(base, e.at("calib"));
      entry.scene = resolve(base, e.at("scene"));
      const std::string p = "entries[" + std::to_string(i) + "]";
      entry.frame = e.value("frame", 0L);
      if (entry.frame < 0 || entry.frame > 10'000'000)
        throw Failure{p + ".frame: must be in 0..10000000"};
      entry.expected_image =
          inside(base, e.value("expected_image", entry.name + ".png"), p + ".expected_image");
      entry.expected_poses =
          inside(base, e.value("expected_poses", entry.name + ".csv"), p + ".expected_poses");
      entries.push_back(entry);
    }
  } catch (const json::exception& e) {
    *error = manifest_path + ": " + e.what();
    return std::nullopt;
  } catch (const Failure& f) {
    *error = manifest_path + ": " + f.what;
    return std::nullopt;
  }
  return out;
}

namespace {

// What render_entry returns when the stop flag was set: the caller says so and stops.
constexpr int kEntryStopped = -1;

bool stop_set(const std::atomic<int>* stop) { return stop && stop->load() != 0; }

// One golden entry rendered as the pipeline renders it (frame `entry.frame`, every stage once):
// 0 with the frame and its rows in *w, or the exit code with the message on stderr, or
// kEntryStopped once `stop` holds a signal (checked at each frame read on the way to
// entry.frame, which may be ten million frames in, and before and after the renderer starts).
int render_entry(const RegressEntry& entry, render::GlBackend backend,
                 const std::atomic<int>* stop, FrameRecord* w) {
  std::string error;
  const auto calib = detect::load_calibration(entry.calib, &error);
  const auto scene = calib ? load_scene(entry.scene, &error) : std::nullopt;
  if (stop_set(stop)) return kEntryStopped;
  auto source = scene ? detect::open_video_source(entry.video, &error) : nullptr;
  if (!source) {
    if (stop_set(stop)) return kEntryStopped;
    std::cerr << entry.name << ": " << error << "\n";
    return kExitBadInput;
  }
  for (long i = 0; i <= entry.frame; ++i) {
    if (stop_set(stop)) return kEntryStopped;
    if (source->read(w->frame) != detect::ReadStatus::frame) {
      std::cerr << entry.name << ": " << entry.video << ": no decodable frame " << entry.frame
                << "\n";
      return kExitBadInput;
    }
  }
  if (w->frame.cols != calib->image_width || w->frame.rows != calib->image_height) {
    std::cerr << entry.name << ": " << entry.calib << ": size does not match the frame\n";
    return kExitBadInput;
  }
  DetectStage detect_stage(*scene, detect::AprilTagDetector::create({}, &error));
  OrderedPoseStage pose_stage(*scene, *calib);
  RenderStage render_stage(*scene, *calib, backend);
  if (stop_set(stop)) return kEntryStopped;
  if (!render_stage.init(&error)) {
    std::cerr << entry.name << ": render: " << error << "\n";
    return kExitFailure;
  }
  if (render_stage.renderer_name().find("llvmpipe") == std::string::npos) {
    std::cerr << "regress: golden frames are llvmpipe's; this GL renderer is "
              << render_stage.renderer_name() << "\n";
    return kExitFailure;
  }
  if (stop_set(stop)) return kEntryStopped;
  detect_stage.process(*w);
  pose_stage.process(*w);
  render_stage.process(*w);
  return kExitOk;
}

// Every file a run writes (the golden files with --update, the diff images, summary.json),
// staged beside its final name (pipeline/output_files.hpp) and renamed together once the
// whole run is done: a run stopped by a signal, or ended by a later entry's error, replaces
// no golden file and leaves no partial image.
class RegressOutputs {
 public:
  // `bytes` staged for `path`: false and the reason in *error.
  bool add(const std::string& path, const std::string& bytes, std::string* error) {
    files_.emplace_back();
    if (!files_.back().create(path, error)) return false;
    if (!write_text_checked(files_.back().temp(), bytes)) {
      *error = path + ": cannot write (disk full?)";
      return false;
    }
    return true;
  }
  // `image` as PNG staged for `path`.
  bool add_png(const std::string& path, const cv::Mat& image, std::string* error) {
    std::vector<uchar> png;
    if (!cv::imencode(".png", image, png)) {
      *error = path + ": cannot encode the image";
      return false;
    }
    return add(path, std::string(png.begin(), png.end()), error);
  }
  bool commit(std::string* error) {
    std::vector<StagedFile*> all;
    for (StagedFile& f : files_) all.push_back(&f);
    return commit_all(all, error);
  }

 private:
  std::vector<StagedFile> files_;
};

struct Comparison {
  std::vector<std::string> reasons;  // empty: the entry passes
  double differing_share = 1, psnr_db = 0, worst_rotation_deg = 0, worst_translation_rel = 0;
  bool wrote_diff_images = false;
};

// The frame against the golden image; on a difference, the diff and actual images are staged
// for out_dir, for a person to read.
void compare_image(const RegressEntry& entry, const RegressPolicy& policy, const cv::Mat& frame,
                   const std::string& out_dir, RegressOutputs* outputs, Comparison* c) {
  const cv::Mat golden = cv::imread(entry.expected_image, cv::IMREAD_COLOR);
  if (golden.empty() || golden.size() != frame.size()) {
    c->reasons.push_back(entry.expected_image + ": missing or of another size");
    return;
  }
  const size_t before = c->reasons.size();
  cv::Mat diff;
  cv::absdiff(frame, golden, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  cv::Mat worst = cv::max(cv::max(channels[0], channels[1]), channels[2]);
  const int differing = cv::countNonZero(worst > policy.pixel_tolerance);
  c->differing_share = static_cast<double>(differing) / static_cast<double>(worst.total());
  c->psnr_db = cv::PSNR(frame, golden);
  if (c->differing_share > policy.max_differing_share)
    c->reasons.push_back("image: " + std::to_string(differing) + " pixels differ by more than " +
                         std::to_string(policy.pixel_tolerance));
  if (c->psnr_db < policy.min_psnr_db)
    c->reasons.push_back("image: PSNR " + std::to_string(c->psnr_db) + " dB");
  if (c->reasons.size() == before) return;
  // A diff image a person can read: differences amplified, beyond-tolerance pixels red.
  cv::Mat shown = diff * 8;
  shown.setTo(cv::Scalar(0, 0, 255), worst > policy.pixel_tolerance);
  std::string error;
  c->wrote_diff_images =
      outputs->add_png((fs::path(out_dir) / (entry.name + "_diff.png")).string(), shown, &error) &&
      outputs->add_png((fs::path(out_dir) / (entry.name + "_actual.png")).string(), frame, &error);
  if (!c->wrote_diff_images)
    c->reasons.push_back("(could not write the diff images in " + out_dir + ")");
}

// The frame's rows against the golden poses: status, rotation and relative translation.
void compare_poses(const RegressEntry& entry, const RegressPolicy& policy,
                   const std::vector<track::TargetResult>& rows, Comparison* c) {
  try {
    for (const Expected& e : read_poses(entry.expected_poses)) {
      const track::TargetResult* actual = nullptr;
      for (const auto& t : rows)
        if (t.target == e.target) actual = &t;
      if (!actual) {
        c->reasons.push_back("pose: target " + e.target + " missing");
        continue;
      }
      if (track::to_string(actual->status) != e.status) {
        c->reasons.push_back("pose: " + e.target + " status " +
                             std::string(track::to_string(actual->status)) + ", golden " +
                             e.status);
        continue;
      }
      if (e.status != "ok") continue;
      const double rot =
          rotation_error_rad(e.pose.rotation, actual->cam_from_target.rotation) * 180 / M_PI;
      const double trans =
          relative_translation_error(e.pose.translation, actual->cam_from_target.translation);
      c->worst_rotation_deg = std::max(c->worst_rotation_deg, rot);
      c->worst_translation_rel = std::max(c->worst_translation_rel, trans);
      if (rot > policy.max_rotation_deg)
        c->reasons.push_back("pose: " + e.target + " rotated by " + std::to_string(rot) + " deg");
      if (trans > policy.max_translation_rel)
        c->reasons.push_back("pose: " + e.target + " moved by " + std::to_string(trans * 100) +
                             " % of its distance");
    }
  } catch (const Failure& f) {
    c->reasons.push_back(f.what);
  }
}

}  // namespace

// 128 + the signal, with one line, once SIGINT / SIGTERM has come (nothing is committed then:
// the staged outputs are removed with RegressOutputs); else 0.
int regress_stopped(const RegressOptions& options, size_t entries_done) {
  const int sig = options.stop_signal ? options.stop_signal->load() : 0;
  if (sig == 0) return 0;
  std::cout.flush();
  std::cerr << "regress: stopped by " << stop_signal_name(sig) << " after " << entries_done
            << " entries; no output written\n";
  return 128 + sig;
}

int run_regress(const RegressOptions& options) {
  const std::string manifest_path =
      options.manifest.empty()
          ? find_data_dir(executable_path(), ARTRACK_DATA_FROM_BINARY) + "/golden/manifest.json"
          : options.manifest;
  std::string error;
  const auto loaded = load_regress_manifest(manifest_path, &error);
  if (!loaded) {
    std::cerr << error << "\n";
    return kExitBadInput;
  }
  // Golden frames are llvmpipe's, rendered on one thread: pin both.
  setenv("GALLIUM_DRIVER", "llvmpipe", 1);
  setenv("LP_NUM_THREADS", "0", 1);
  RegressOutputs outputs;
  json summary = json::array();
  std::vector<std::string> updated;  // said once the golden files are in place
  int failures = 0, diff_images = 0;
  std::cout << "regress: " << loaded->entries.size() << " entries from " << manifest_path << " ("
            << render::to_string(options.gl_backend) << ")\n";
  for (size_t done = 0; done < loaded->entries.size(); ++done) {
    const RegressEntry& entry = loaded->entries[done];
    if (const int code = regress_stopped(options, done)) return code;
    FrameRecord w;
    if (const int code = render_entry(entry, options.gl_backend, options.stop_signal, &w))
      return code == kEntryStopped ? regress_stopped(options, done) : code;
    json result = {{"name", entry.name}};
    if (options.update) {
      if (!outputs.add_png(entry.expected_image, w.frame, &error) ||
          !outputs.add(entry.expected_poses, poses_csv(w.targets), &error)) {
        std::cerr << entry.name << ": " << error << "\n";
        return kExitFailure;
      }
      result["updated"] = true;
      updated.push_back("  " + entry.name + ": updated " + entry.expected_image);
      summary.push_back(result);
      continue;
    }
    Comparison c;
    compare_image(entry, loaded->policy, w.frame, options.out_dir, &outputs, &c);
    compare_poses(entry, loaded->policy, w.targets, &c);
    diff_images += c.wrote_diff_images;
    result["pass"] = c.reasons.empty();
    result["differing_share"] = c.differing_share;
    result["psnr_db"] = c.psnr_db;
    result["rotation_diff_deg"] = c.worst_rotation_deg;
    result["translation_diff_rel"] = c.worst_translation_rel;
    result["reasons"] = c.reasons;
    summary.push_back(result);
    char line[256];
    std::snprintf(line, sizeof line,
                  "  %-14s %s  differing %.4f %%  PSNR %.1f dB  rot %.4f deg  trans %.5f %%",
                  entry.name.c_str(), c.reasons.empty() ? "pass" : "FAIL",
                  100 * c.differing_share, c.psnr_db, c.worst_rotation_deg,
                  100 * c.worst_translation_rel);
    std::cout << line << "\n";
    for (const auto& r : c.reasons) std::cout << "      " << r << "\n";
    failures += !c.reasons.empty();
  }
  if (!outputs.add((fs::path(options.out_dir) / "summary.json").string(),
                   json{{"manifest", manifest_path}, {"entries", summary}}.dump(1) + "\n",
                   &error)) {
    std::cerr << "regress: " << error << "\n";
    return kExitFailure;
  }
  // The last check: a signal after it comes too late, every output is complete.
  if (const int code = regress_stopped(options, loaded->entries.size())) return code;
  if (!outputs.commit(&error)) {
    std::cerr << "regress: " << error << "\n";
    return kExitFailure;
  }
  if (options.update) {
    for (const std::string& line : updated) std::cout << line << "\n";
    std::cout
        << "regress: golden files rewritten; `git diff --stat data/golden` shows what changed\n";
    return kExitOk;
  }
  std::cout << "regress: " << loaded->entries.size() - failures << " passed, " << failures
            << " failed" << (diff_images ? " (diff images in " + options.out_dir + ")" : "")
            << "\n";
  return failures ? kExitFailure : kExitOk;
}

int run_regress_command(RegressCommand& c) {
  const auto backend = render::gl_backend_from_string(c.gl_backend);
  if (!backend) {
    std::cerr << "--gl-backend: must be osmesa or egl\n";
    return kExitBadInput;
  }
  c.options.gl_backend = *backend;
  c.options.stop_signal = stop_signal();  // SIGINT / SIGTERM: stopped at the next step
  return run_regress(c.options);
}

void add_regress_command(CLI::App& app, RegressCommand* c) {
  CLI::App* regress = c->sub = app.add_subcommand(
      "regress", "Re-run the pipeline headless on the golden frames and compare (data/golden)");
  regress->add_option("--manifest", c->options.manifest, "golden manifest JSON");
  regress->add_option("--out-dir", c->options.out_dir, "diff images and summary")
      ->capture_default_str();
  regress->add_flag("--update", c->options.update, "rewrite the golden files");
  regress->add_option("--gl-backend", c->gl_backend, "osmesa or egl")
      ->capture_default_str();
}

}  // namespace artrack::app
