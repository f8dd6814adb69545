// Uses one thing from each installed library: core solves a pose, detect makes an AprilTag
// detector, render builds the GL projection, track follows a tag over two frames. Prints
// "consumer ok" and exits 0 when all three agree with what they should give.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/render/projection.hpp"
#include "artrack/track/pose_stage.hpp"

int main() {
  using namespace artrack;
  Camera camera;
  camera.fx = camera.fy = 800;
  camera.cx = 320;
  camera.cy = 240;
  const std::vector<Vec3> object = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}, {0.1, 0.1, 0.1}};
  const Pose truth(rotation_from_rodrigues(Vec3(0.2, -0.1, 0.05)), Vec3(0.01, -0.02, 0.6));
  std::vector<Vec2> image;
  for (const Vec3& p : object) {
    const Vec3 q = truth * p;
    image.push_back(q.head<2>() / q.z());
  }
  const PoseResult solved = solve(Method::posit_oi, object, image);
  const double t_error = (solved.cam_from_object.translation - truth.translation).norm();
  if (!solved.ok() || t_error > 1e-6) {
    std::printf("core: %s, translation error %g\n", std::string(to_string(solved.status)).c_str(), t_error);
    return 1;
  }
  std::string error;
  auto detector = detect::AprilTagDetector::create(detect::AprilTagOptions{}, &error);
  if (!detector) {
    std::printf("detect: %s\n", error.c_str());
    return 1;
  }
  const render::Mat4 projection = render::projection_from_intrinsics(camera, 640, 480, 0.01, 10);
  if (!std::isfinite(projection[0][0]) || std::abs(projection[0][0] - 2 * 800.0 / 640) > 1e-9) {
    std::printf("render: unexpected projection\n");
    return 1;
  }
  detect::TargetModel tag;
  tag.name = "tag";
  tag.tags.push_back({0, 0.1, Pose{}});
  const std::vector<detect::TargetModel> models = {tag};
  const std::vector<track::TrackingOptions> tracking(1);
  track::PoseStage stage(models, tracking, camera);
  track::FrameDetections frame;
  detect::Correspondences seen;
  seen.target = "tag";
  seen.model = &models[0];
  for (int k = 0; k < 4; ++k) {
    seen.object.push_back(detect::tag_corner(0.1, k));
    const Vec2 px = camera.project(truth * seen.object.back());
    seen.image_px.emplace_back(px.x(), px.y());
  }
  frame.found.push_back(seen);
  stage.process(frame);
  const auto rows = stage.process(frame);
  if (rows.size() != 1 || !rows[0].ok() || rows[0].track != track::TrackState::tracked) {
    std::printf("track: %s, track state '%s'\n",
                rows.empty() ? "no row" : std::string(track::to_string(rows[0].status)).c_str(),
                rows.empty() ? "" : std::string(track::to_string(rows[0].track)).c_str());
    return 1;
  }
  std::printf("consumer ok: %s, %d iterations\n", std::string(to_string(solved.method)).c_str(),
              solved.iterations);
  return 0;
}
