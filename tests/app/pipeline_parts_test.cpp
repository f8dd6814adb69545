// The parts run_overlay is composed of, each on its own (pipeline/overlay_parts.hpp,
// reports.hpp, frame_source.hpp, runner.hpp): what each must do, without running the whole
// command. The whole command is specified by overlay_cli_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>

#include <malloc.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <fstream>
#include <iterator>
#include <sstream>

#include "app/cli_helpers.hpp"
#include "artrack/core/synthetic.hpp"
#include "pipeline/frame_source.hpp"
#include "pipeline/overlay_parts.hpp"
#include "pipeline/reports.hpp"
#include "pipeline/runner.hpp"

namespace artrack::app {
namespace {

namespace fs = std::filesystem;
using artrack::testing::cli::fresh_dir;
using artrack::testing::cli::kData;

OverlayOptions sample_options(const fs::path& dir) {
  OverlayOptions o;
  o.video = kData + "/sample/sample.mp4";
  o.calib = kData + "/sample/calib.yml";
  o.scene = kData + "/sample/scene.json";
  o.out = (dir / "o.mp4").string();
  o.poses = (dir / "p.csv").string();
  o.timing = (dir / "t.json").string();
  o.progress = false;
  return o;
}

TEST(OverlayParts, CheckOptionsRefusesBadOptionsBeforeTouchingAnyFile) {
  const fs::path dir = fresh_dir("parts_options");
  OverlayOptions o = sample_options(dir);
  std::ostringstream err;
  EXPECT_EQ(check_options(o, err), 0) << err.str();
  o.codec = "h264x";
  EXPECT_EQ(check_options(o, err), kExitBadInput);
  // The GL backend is an enum: its names are read (and refused) where they come in.
  EXPECT_EQ(render::gl_backend_from_string("egl"), render::GlBackend::egl);
  EXPECT_EQ(render::gl_backend_from_string(render::to_string(render::GlBackend::osmesa)),
            render::GlBackend::osmesa);
  EXPECT_FALSE(render::gl_backend_from_string("vulkan"));
  // The options alone: OverlayOptions::is_valid, its reason naming the CLI flag.
  const std::pair<const char*, void (*)(OverlayOptions&)> spoiled[] = {
      {"--codec", [](OverlayOptions& x) { x.codec = "h264x"; }},
      {"--full-scan-every", [](OverlayOptions& x) { x.guide.full_scan_every = 0; }},
      {"--tag-size", [](OverlayOptions& x) { x.tag_size = -1; }},
      {"--progress-every", [](OverlayOptions& x) { x.progress_every_s = -1; }},
      {"--smooth-lag", [](OverlayOptions& x) { x.smooth_lag = 31; }},
  };
  for (const auto& [flag, spoil] : spoiled) {
    OverlayOptions x = sample_options(dir);
    spoil(x);
    std::string why;
    EXPECT_FALSE(x.is_valid(&why)) << flag;
    EXPECT_EQ(why.rfind(flag, 0), 0u) << why;
    std::ostringstream e;
    EXPECT_EQ(check_options(x, e), kExitBadInput) << flag;
    EXPECT_EQ(e.str(), why + "\n");
  }
  o = sample_options(dir);
  o.poses = o.video;  // would overwrite an input
  EXPECT_EQ(check_options(o, err), kExitBadInput);
  EXPECT_NE(err.str().find("--poses"), std::string::npos) << err.str();
  EXPECT_TRUE(fs::is_empty(dir));
}

// A signal that comes while the inputs are read stops the run there: no output folder, no
// temporary (it was noticed only once the frames began, after a long load).
TEST(OverlayParts, ASignalWhileTheInputsAreReadStopsBeforeAnyOutput) {
  const fs::path dir = fresh_dir("parts_signal_loading");
  OverlayOptions o = sample_options(dir / "out");
  std::atomic<int> stop{SIGTERM};
  o.stop_signal = &stop;
  std::ostringstream log;
  o.log = &log;
  EXPECT_EQ(run_overlay(o), 128 + SIGTERM);
  EXPECT_NE(log.str().find("stopped by SIGTERM while reading the inputs"), std::string::npos)
      << log.str();
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(OverlayParts, OpenInputsGivesTheFirstFrameAndADetectorPerWorker) {
  const fs::path dir = fresh_dir("parts_inputs");
  OverlayOptions o = sample_options(dir);
  std::ostringstream err;
  Inputs in;
  ASSERT_EQ(open_inputs(o, err, &in), 0) << err.str();
  EXPECT_EQ(in.first.cols, 640);
  EXPECT_EQ(in.first.rows, 480);
  EXPECT_EQ(in.detectors.size(), static_cast<size_t>(kDetectWorkers));
  ASSERT_EQ(in.scene->targets.size(), 1u);
  EXPECT_EQ(in.scene->targets[0].model.name, in.scene->models().at(0).name);
  EXPECT_TRUE(in.undecodable_before.empty());
  // A calibration of another size than the video is bad input, named.
  std::ifstream sample(kData + "/sample/calib.yml");
  std::string text((std::istreambuf_iterator<char>(sample)), std::istreambuf_iterator<char>());
  const auto at = text.find("image_width: 640");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 16, "image_width: 800");
  std::ofstream(dir / "calib.yml") << text;
  o.calib = (dir / "calib.yml").string();
  Inputs other;
  EXPECT_EQ(open_inputs(o, err, &other), kExitBadInput);
  EXPECT_NE(err.str().find("does not match the video's 640x480"), std::string::npos) << err.str();
}

TEST(OverlayParts, FrameSourceMarksUndecodableAndWrongSizeFramesAndKeepsTheRange) {
  const fs::path dir = fresh_dir("parts_frames");
  artrack::testing::cli::write_sample_frames(dir, 6, [](int i, cv::Mat& frame) {
    if (i == 3) cv::resize(frame, frame, cv::Size(320, 240));
    return i != 0 && i != 4;  // 0 and 4 are not images
  });
  std::string error;
  auto source = detect::open_video_source((dir / "frames/%04d.png").string(), &error);
  ASSERT_TRUE(source) << error;
  cv::Mat first;
  std::vector<std::pair<long, std::string>> before;
  while (source->read(first) != detect::ReadStatus::frame) before.emplace_back(0L, "0000.png");
  FrameSource frames(*source, first, before, /*first_frame=*/0, /*last_frame=*/5);
  std::vector<long> index;
  std::vector<bool> skipped;
  FrameRecord w;
  while (frames.next(w, [] { return false; })) {
    index.push_back(w.index);
    skipped.push_back(w.corrupt);
    if (w.index == 3) {
      EXPECT_EQ(w.corrupt_reason, "frame is 320x240, not the calibration's 640x480");
    }
  }
  EXPECT_EQ(index, (std::vector<long>{0, 1, 2, 3, 4}));  // frame 5 is past the range
  EXPECT_EQ(skipped, (std::vector<bool>{true, false, false, true, true}));
}

// Outputs are staged: nothing appears under the final names until write_outputs commits, and
// a run with no frame in its range commits nothing.
TEST(OverlayParts, OutputsAppearOnlyWhenWrittenAndNotForAnEmptyRun) {
  const fs::path dir = fresh_dir("parts_outputs");
  for (bool with_frame : {true, false}) {
    OverlayOptions o = sample_options(dir);
    std::ostringstream err;
    Inputs in;
    ASSERT_EQ(open_inputs(o, err, &in), 0) << err.str();
    const Scene& scene = *in.scene;
    {
      Outputs out;
      ASSERT_EQ(open_outputs(o, 30, in.first.size(), err, &out), 0) << err.str();
      EXPECT_FALSE(fs::exists(o.out));
      EXPECT_FALSE(fs::exists(o.poses));
      FrameSink sink(o, out, 1, 1, err);
      if (with_frame) {
        FrameRecord w;
        w.frame = in.first.clone();
        w.started = Clock::now();
        sink(w);
      }
      out.writer.release();
      out.pose_log.close();
      RunFacts facts;
      facts.wall_s = 0.1;
      facts.width = in.first.cols;
      facts.height = in.first.rows;
      const int code = write_outputs(o, scene, out, sink, facts, err);
      EXPECT_EQ(code, with_frame ? 0 : kExitBadInput) << err.str();
    }
    // Committed outputs are there; an empty run left nothing (its temporaries removed too).
    EXPECT_EQ(fs::exists(o.out), with_frame);
    EXPECT_EQ(fs::exists(o.poses), with_frame);
    EXPECT_EQ(fs::exists(o.timing), with_frame);
    if (!with_frame) {
      EXPECT_NE(err.str().find("no frame in the requested range"), std::string::npos) << err.str();
      for (const auto& entry : fs::directory_iterator(dir))
        EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos)
            << entry.path();
    }
    fs::remove(o.out);
    fs::remove(o.poses);
    fs::remove(o.timing);
  }
}

track::TargetResult posed(const std::string& target, const Pose& pose, track::TrackState state) {
  track::TargetResult t;
  t.target = target;
  t.status = track::TargetStatus::ok;
  t.method = track::TrackMethod::planar_oi;
  t.cam_from_target = pose;
  t.rms_px = 0.25;
  t.points = 4;
  t.track = state;
  return t;
}

TEST(Reports, PoseLogRowsAreTheCsvColumnsInOrder) {
  const Pose pose(Mat3::Identity(), Vec3(0.1, -0.2, 1.5));
  EXPECT_EQ(PoseLog::row(7, 0.25, posed("board", pose, track::TrackState::tracked)),
            "7,0.250000,board,ok,planar+oi,0,0,0,0.1,-0.2,1.5,0.2500,4,tracked,,\n");
  track::TargetResult lost;
  lost.target = "board";
  lost.track = track::TrackState::lost;
  EXPECT_EQ(PoseLog::row(8, 0.5, lost), "8,0.500000,board,not_seen,,,,,,,,,0,lost,,\n");
  EXPECT_EQ(std::string(PoseLog::header()).substr(0, 33), "frame,time_s,target,status,method");
}

// --covariance: cov_noise_px and the upper triangle row by row, after the other columns;
// empty cells without a pose or a covariance.
TEST(Reports, PoseLogCovarianceColumnsAreTheUpperTriangleAppended) {
  const std::string header = PoseLog::header(false, true), plain = PoseLog::header();
  EXPECT_EQ(header.substr(0, plain.size() - 1), plain.substr(0, plain.size() - 1));
  EXPECT_NE(header.find(",confidence,cov_noise_px,cov_wx_wx,cov_wx_wy,"), std::string::npos);
  EXPECT_EQ(header.substr(header.size() - 31), ",cov_ty_ty,cov_ty_tz,cov_tz_tz\n");
  EXPECT_EQ(std::count(header.begin(), header.end(), ','), 15 + 22);
  track::TargetResult t = posed("board", Pose(Mat3::Identity(), Vec3(0, 0, 1)),
                                track::TrackState::tracked);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) t.covariance(i, j) = 10 * i + j + (i > j ? 100 : 0);
  t.covariance_noise_px = 0.3;
  const std::string row = PoseLog::row(1, 0, t, false, true);
  EXPECT_NE(row.find(",tracked,,,0.3000,0,1,2,3,4,5,11,12,13,14,15,22,"), std::string::npos)
      << row;
  EXPECT_EQ(row.substr(row.size() - 10), ",44,45,55\n");
  track::TargetResult lost;
  lost.target = "board";
  const std::string empty = PoseLog::row(2, 0, lost, true, true);
  EXPECT_EQ(empty.substr(empty.size() - 23), std::string(22, ',') + "\n");
}

TEST(Reports, TrackSummaryCountsAcquisitionsLossesAndAFlip) {
  TrackSummary summary;
  const Mat3 flipped = rotation_from_rodrigues(Vec3(0, 0.5, 0));  // 28.6 degrees
  for (long f = 0; f < 6; ++f) {
    const Mat3 r = f == 3 ? flipped : Mat3::Identity();
    summary.add(f, posed("tag", Pose(r, Vec3(0, 0, 1)),
                         f == 0 ? track::TrackState::acquired : track::TrackState::tracked));
  }
  track::TargetResult gone;
  gone.target = "tag";
  gone.track = track::TrackState::lost;
  summary.add(6, gone);
  summary.add(7, posed("tag", Pose(), track::TrackState::reacquired));
  const auto j = summary.json().at("tag");
  EXPECT_EQ(j.at("frames_with_pose"), 7);
  EXPECT_EQ(j.at("acquisitions"), 2);
  EXPECT_EQ(j.at("reacquisitions"), 1);
  EXPECT_EQ(j.at("losses"), 1);
  EXPECT_EQ(j.at("flips"), 1);
  EXPECT_GT(j.at("jitter_rotation_deg").get<double>(), 10.0);
  EXPECT_EQ(j.at("jitter_translation").get<double>(), 0.0);
}

// What a long run keeps per frame for timing.json: its times, not a JSON object per frame
// (about 1 KB a frame, 10000 frames at 640x480 grew the process by 11 MB). The per-frame list
// is still in the report, built at the end.
TEST(Reports, TimingKeepsAtMost300BytesAFrameWhileRunning) {
  constexpr int kFrames = 10000;
  TimingReport report;
  const size_t before = mallinfo2().uordblks;
  if (before == 0) GTEST_SKIP() << "this allocator does not report its use (a sanitizer's)";
  for (int f = 0; f < kFrames; ++f) {
    FrameRecord w;
    w.index = f;
    w.times.decode = 1;
    report.add_frame(w, 5);
  }
  const double per_frame =
      (static_cast<double>(mallinfo2().uordblks) - static_cast<double>(before)) / kFrames;
  // 128 bytes of times a frame, up to twice that while a vector has grown but not filled.
  EXPECT_LT(per_frame, 300) << per_frame << " bytes a frame";
  RunFacts facts;
  facts.wall_s = 1;
  const auto j = report.json(facts);
  ASSERT_EQ(j.at("frames").size(), static_cast<size_t>(kFrames));
  EXPECT_EQ(j.at("frames")[kFrames - 1].at("frame"), kFrames - 1);
  EXPECT_EQ(j.at("frames")[0].at("decode_ms"), 1.0);
  // The text written is that report, to the byte, its frames dumped one at a time.
  EXPECT_EQ(report.text(facts), j.dump(1));
  EXPECT_EQ(TimingReport().text(facts), TimingReport().json(facts).dump(1));
}

TEST(Reports, TimingSteadyStateLeavesTheFirstFrameOutAndBoundsByTheSlowestStage) {
  TimingReport report;
  for (int f = 0; f < 3; ++f) {
    FrameRecord w;
    w.index = f;
    const double scale = f == 0 ? 10 : 1;  // the first frame pays for initialisation
    w.cpu.decode = 1 * scale;
    w.cpu.detect = 4 * scale;           // shared by two workers: 2 ms of the bound
    w.cpu.detect_tracked = 0.5 * scale;  // on the pose thread, with pose, render, composite
    w.cpu.pose = 0.5 * scale;
    w.cpu.render = 1 * scale;
    w.cpu.composite = 1 * scale;
    w.cpu.encode = 2 * scale;
    w.times = w.cpu;
    report.add_frame(w, 5);
  }
  RunFacts facts;
  facts.wall_s = 1;
  facts.pipelined = true;
  facts.detect_workers = 2;
  facts.process_cpu_ms = 3 * 10.0;  // 10 ms a frame: 5 ms on two cores
  const auto s = report.json(facts).at("summary");
  const auto& cpu = s.at("steady_state_cpu_ms");
  EXPECT_DOUBLE_EQ(cpu.at("detect").at("mean").get<double>(), 4.5);  // both kinds of detection
  EXPECT_DOUBLE_EQ(cpu.at("pose").at("mean").get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(s.at("work_per_frame_ms").get<double>(), 10.0);
  // Serial stages: decode 1, detect 4/2 = 2, pose thread 0.5 + 0.5 + 1 + 1 = 3, encode 2; the
  // work on two cores (10 / 2 = 5 ms) is larger: 200 fps.
  EXPECT_DOUBLE_EQ(s.at("bound_fps").get<double>(), 200.0);
  EXPECT_DOUBLE_EQ(s.at("first_frame").at("detect_ms").get<double>(), 45.0);
}

TEST(Reports, TumLogKeepsOneTrajectoryPerTargetWithPosedFramesOnly) {
  TumLog tum;
  track::TargetResult unseen;
  unseen.target = "b";
  tum.add(0.5, {posed("a", Pose(Mat3::Identity(), Vec3(0, 0, 2)), track::TrackState::acquired),
                unseen});
  ASSERT_EQ(tum.lines().size(), 1u);
  // The camera in the target's frame: 2 m behind it, no rotation (qw = 1).
  EXPECT_EQ(tum.lines().at("a"), "0.500000 -0 -0 -2 0 0 0 1\n");
  EXPECT_EQ(TumLog::text("a", "x\n").rfind("# artrack ", 0), 0u);
}

// The runner drives the same stages to the same rows one frame at a time and pipelined.
TEST(Runner, SequentialAndPipelinedGiveTheSameRowsInFrameOrder) {
  const fs::path dir = fresh_dir("parts_runner");
  std::vector<std::string> rows[2];
  for (int pipelined = 0; pipelined < 2; ++pipelined) {
    OverlayOptions o = sample_options(dir);
    o.pipelined = pipelined == 1;
    o.last_frame = 40;
    std::ostringstream err;
    Inputs in;
    ASSERT_EQ(open_inputs(o, err, &in), 0) << err.str();
    OrderedPoseStage track(*in.scene, *in.calib);
    RenderStage draw(*in.scene, *in.calib);
    Stages stages{{}, track, draw};
    for (auto& d : in.detectors) stages.detect.emplace_back(*in.scene, std::move(d));
    FrameSource frames(*in.source, in.first, in.undecodable_before, 0, o.last_frame);
    std::string failure;
    long last = -1;
    ASSERT_TRUE(run_stages(stages, frames, {o.pipelined, 4, nullptr},
                           [&](FrameRecord& w) {
                             EXPECT_EQ(w.index, last + 1);
                             last = w.index;
                             for (const auto& t : w.targets)
                               rows[pipelined].push_back(PoseLog::row(w.index, w.time_s, t));
                           },
                           &failure))
        << failure;
    EXPECT_EQ(last, 39);
  }
  EXPECT_EQ(rows[0].size(), 40u);
  EXPECT_EQ(rows[0], rows[1]);
}

}  // namespace
}  // namespace artrack::app

#include "artrack/core/metrics.hpp"
#include "artrack/core/pose.hpp"
#include "commands/synth_command.hpp"

namespace artrack::app {
namespace {

// `artrack overlay` on a clip folder (sample.mp4, calib.yml, scene.json), outputs into `out`;
// the report's rows and timing, or a failure with the run's log.
struct ClipRun {
  int code = -1;
  std::string log;
  OverlayReport report;
};
ClipRun run_clip(const fs::path& clip, const fs::path& out, bool smooth, bool guided = true,
                 bool pipelined = true, int smooth_lag = 3) {
  OverlayOptions o;
  o.video = (clip / "sample.mp4").string();
  o.calib = (clip / "calib.yml").string();
  o.scene = (clip / "scene.json").string();
  o.out = (out / "o.mp4").string();
  o.poses = (out / "p.csv").string();
  o.timing = (out / "t.json").string();
  o.progress = false;
  o.smooth = smooth;
  o.smooth_lag = smooth_lag;
  o.pipelined = pipelined;
  o.guide.enabled = guided;
  std::ostringstream log;
  o.log = &log;
  ClipRun run;
  o.report = &run.report;
  run.code = run_overlay(o);
  run.log = log.str();
  return run;
}

double rotation_deg(const Mat3& a, const Mat3& b) { return rotation_error_rad(a, b) * 180 / M_PI; }

// `artrack synth --k1 --k2` renders through the lens its calib.yml describes: tracked with that
// calibration, every frame is posed close to the ground truth (kDistortedClipDeg); had the
// rendering applied the model backwards, the board would be off by degrees at the corners.
// Guided detection is as accurate on it as full-frame detection.
TEST(Synth, ADistortedClipIsTrackedWithItsOwnCalibration) {
  constexpr double kDistortedClipDeg = 0.15;
  const fs::path dir = fresh_dir("synth_distorted");
  SynthOptions s;
  s.out_dir = (dir / "clip").string();
  s.width = 480;
  s.height = 320;
  s.k1 = -0.3;
  s.k2 = 0.1;
  s.seconds = 1;
  ASSERT_EQ(run_synth(s), 0);
  const auto truth = read_ground_truth((dir / "clip" / "ground_truth.csv").string());
  ASSERT_EQ(truth.size(), 30u);
  const ClipRun guided = run_clip(dir / "clip", dir, false, true);
  const ClipRun full = run_clip(dir / "clip", dir, false, false);
  ASSERT_EQ(guided.code, 0) << guided.log;
  ASSERT_EQ(full.code, 0) << full.log;
  const auto& g = guided.report.rows;
  const auto& f = full.report.rows;
  ASSERT_EQ(g.size(), 30u);
  ASSERT_EQ(f.size(), 30u);
  double worst = 0, worst_guided = 0, mean = 0, mean_guided = 0;
  for (size_t i = 0; i < f.size(); ++i) {
    ASSERT_TRUE(f[i].ok()) << "frame " << i;
    ASSERT_TRUE(g[i].ok()) << "frame " << i;
    const Mat3& r = truth.at(f[i].frame).rotation;
    const double e = rotation_deg(r, f[i].cam_from_target.rotation);
    const double ge = rotation_deg(r, g[i].cam_from_target.rotation);
    worst = std::max(worst, e);
    worst_guided = std::max(worst_guided, ge);
    mean += e / 30;
    mean_guided += ge / 30;
  }
  RecordProperty("mean_deg_full_frame", std::to_string(mean));
  RecordProperty("mean_deg_guided", std::to_string(mean_guided));
  EXPECT_LT(worst, kDistortedClipDeg);
  EXPECT_LT(worst_guided, kDistortedClipDeg);
  EXPECT_LT(mean_guided, mean * 1.2 + 0.002) << "guidance costs no accuracy";
}

// Raw and smoothed rotation errors of a --smooth run: mean, and jitter (RMS of the frame-to-
// frame change of the error: the overlay's shake against the world).
struct SmoothedErrors {
  double raw = 0, smoothed = 0, raw_jitter = 0, smoothed_jitter = 0;
};
SmoothedErrors smoothed_errors(const std::vector<PoseRow>& rows, const std::map<long, Pose>& truth) {
  SmoothedErrors e;
  Vec3 last_raw = Vec3::Zero(), last_smoothed = Vec3::Zero();
  int n = 0;
  for (const PoseRow& r : rows) {
    if (!r.ok() || r.smooth == track::SmoothState::none) continue;
    const Mat3& t = truth.at(r.frame).rotation;
    const Vec3 a = rodrigues_from_rotation(r.cam_from_target.rotation * t.transpose());
    const Vec3 s = rodrigues_from_rotation(r.smoothed.rotation * t.transpose());
    e.raw += a.norm();
    e.smoothed += s.norm();
    if (n > 0) {
      e.raw_jitter += (a - last_raw).squaredNorm();
      e.smoothed_jitter += (s - last_smoothed).squaredNorm();
    }
    last_raw = a;
    last_smoothed = s;
    ++n;
  }
  e.raw /= n;
  e.smoothed /= n;
  e.raw_jitter = std::sqrt(e.raw_jitter / (n - 1));
  e.smoothed_jitter = std::sqrt(e.smoothed_jitter / (n - 1));
  return e;
}

// A hand-held camera (0.3 degree shake at 3-7 Hz) three times farther than the sample's: the
// 5 cm tags are ~20 px and the raw poses jitter by degrees (the planar ambiguity flips them);
// smoothed, the jitter is at most half (measured over these 4 s: 20.9 -> 0.52 deg) with a mean
// error no worse.
TEST(Smoothing, AFarShakyClipHasAtMostHalfTheJitter) {
  const fs::path dir = fresh_dir("smoothing_far");
  SynthOptions s;
  s.out_dir = (dir / "clip").string();
  s.seconds = 4;
  s.shake_deg = 0.3;
  s.distance_scale = 3;
  ASSERT_EQ(run_synth(s), 0);
  const ClipRun run = run_clip(dir / "clip", dir, true);
  ASSERT_EQ(run.code, 0) << run.log;
  const SmoothedErrors e =
      smoothed_errors(run.report.rows, read_ground_truth((dir / "clip" / "ground_truth.csv").string()));
  RecordProperty("raw_and_smoothed_jitter_deg", std::to_string(e.raw_jitter * 180 / M_PI) + " " +
                                                    std::to_string(e.smoothed_jitter * 180 / M_PI));
  EXPECT_LT(e.smoothed_jitter, 0.5 * e.raw_jitter);
  EXPECT_LE(e.smoothed, e.raw);
}

// --smooth on the bundled sample: the measured poses are the unsmoothed run's, the smoothed
// ones sit beside them, are no less accurate against the ground truth, and shake at most half
// as much (kSmoothedJitterRatio of the raw frame-to-frame change of the error; measured 0.49
// with the default 3 frames of look-ahead, 0.84 with the causal filter alone).
TEST(Smoothing, TheSampleSmoothedBesideTheMeasuredPoses) {
  constexpr double kSmoothedJitterRatio = 0.5;
  const fs::path dir = fresh_dir("smoothing");
  const fs::path sample = kData + "/sample";
  const ClipRun plain = run_clip(sample, dir, false);
  ASSERT_EQ(plain.code, 0) << plain.log;
  const ClipRun smoothed = run_clip(sample, dir, true);
  ASSERT_EQ(smoothed.code, 0) << smoothed.log;
  std::string header;
  std::getline(std::ifstream(dir / "p.csv") >> std::ws, header);
  EXPECT_NE(header.find(",smooth,smooth_rx,smooth_ry,smooth_rz,smooth_tx,smooth_ty,smooth_tz"),
            std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(smoothed.report.timing_json)["targets"]["board"]["smoothed"]["frames"], 300);
  const auto& a = plain.report.rows;
  const auto& b = smoothed.report.rows;
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < b.size(); ++i) {
    ASSERT_TRUE(b[i].ok());
    ASSERT_NE(b[i].smooth, track::SmoothState::none);
    EXPECT_TRUE(b[i].cam_from_target.rotation.isApprox(a[i].cam_from_target.rotation, 1e-12))
        << "the measured pose is the same with and without --smooth";
  }
  const SmoothedErrors e = smoothed_errors(b, read_ground_truth(kData + "/sample/ground_truth.csv"));
  std::printf("[ measured ] sample: rotation jitter raw %.4f smoothed %.4f deg (ratio %.3f), mean "
              "%.4f -> %.4f deg\n", e.raw_jitter * 180 / M_PI, e.smoothed_jitter * 180 / M_PI,
              e.smoothed_jitter / e.raw_jitter, e.raw * 180 / M_PI, e.smoothed * 180 / M_PI);
  EXPECT_LE(e.smoothed, e.raw);
  EXPECT_LT(e.smoothed_jitter / e.raw_jitter, kSmoothedJitterRatio);
}

// Look-ahead holds frames back in the pose stage (OrderedPoseStage::push): the pipelined run gives
// exactly the sequential one's rows, the causal filter (lag 0) the same measured poses and
// other smoothed ones, and every frame comes out once, in order.
TEST(Smoothing, LookAheadIsTheSameSequentialAndPipelined) {
  const fs::path dir = fresh_dir("smoothing_lag");
  const fs::path sample = kData + "/sample";
  const ClipRun pipelined = run_clip(sample, dir, true, true, true, 3);
  const ClipRun sequential = run_clip(sample, dir, true, true, false, 3);
  const ClipRun causal = run_clip(sample, dir, true, true, true, 0);
  ASSERT_EQ(pipelined.code, 0) << pipelined.log;
  ASSERT_EQ(sequential.code, 0) << sequential.log;
  ASSERT_EQ(causal.code, 0) << causal.log;
  const auto& p = pipelined.report.rows;
  const auto& q = sequential.report.rows;
  const auto& c = causal.report.rows;
  ASSERT_EQ(p.size(), 300u);
  ASSERT_EQ(q.size(), p.size());
  ASSERT_EQ(c.size(), p.size());
  int differ = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p[i].frame, static_cast<long>(i));
    EXPECT_EQ(q[i].frame, p[i].frame);
    EXPECT_EQ(q[i].smooth, p[i].smooth);
    EXPECT_EQ(q[i].cam_from_target.rotation, p[i].cam_from_target.rotation);
    EXPECT_EQ(q[i].smoothed.rotation, p[i].smoothed.rotation) << "frame " << i;
    EXPECT_EQ(q[i].smoothed.translation, p[i].smoothed.translation) << "frame " << i;
    EXPECT_TRUE(c[i].cam_from_target.rotation.isApprox(p[i].cam_from_target.rotation, 1e-12));
    differ += !c[i].smoothed.rotation.isApprox(p[i].smoothed.rotation, 1e-9);
  }
  EXPECT_GT(differ, 250) << "look-ahead changes the smoothed poses";
}

}  // namespace
}  // namespace artrack::app
