// A 3D target: tags on three faces of a cube, rendered by our GL renderer (real OSMesa),
// detected by libapriltag and solved jointly. The points are not coplanar, so the solver takes
// the POSIT path (DeMenthon & Davis 1995) refined by OI, and the pose must match the rendering's.
#include <gtest/gtest.h>

#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "artrack/core/synthetic.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/targets.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"

namespace artrack {
namespace {

constexpr double kCube = 0.10, kTag = 0.06;

// Tag frames on the +z, +x and -y faces: z_t is the outward normal, y_t the tag's top.
std::vector<detect::TagPlacement> faces() {
  auto place = [](int id, const Vec3& x, const Vec3& y, const Vec3& n) {
    Mat3 r;
    r.col(0) = x;
    r.col(1) = y;
    r.col(2) = n;
    return detect::TagPlacement{id, kTag, Pose(r, n * (kCube / 2))};
  };
  return {place(10, Vec3::UnitX(), Vec3::UnitY(), Vec3::UnitZ()),
          place(11, Vec3::UnitY(), Vec3::UnitZ(), Vec3::UnitX()),
          place(12, Vec3::UnitX(), Vec3::UnitZ(), -Vec3::UnitY())};
}

TEST(TagObject, ThreeFacedCubeIsSolvedByPositAndOi) {
  Camera camera;
  camera.fx = camera.fy = 700;
  camera.cx = 320.5;
  camera.cy = 238.5;
  std::string error;
  auto context = render::create_osmesa_context(640, 480, &error);
  ASSERT_TRUE(context) << error;
  render::Renderer renderer(*context, camera);
  detect::TargetModel model;
  model.name = "cube";
  model.kind = detect::TargetModel::Kind::tags;
  model.tags = faces();
  std::vector<int> textures;
  for (const auto& tag : model.tags) {
    const auto image = detect::tag_image("tag36h11", tag.id);
    ASSERT_TRUE(image);
    cv::Mat big, bgr;
    cv::resize(image->cells, big, cv::Size(400, 400), 0, 0, cv::INTER_NEAREST);
    cv::cvtColor(big, bgr, cv::COLOR_GRAY2BGR);
    textures.push_back(renderer.add_texture(bgr));
  }
  auto detector = detect::AprilTagDetector::create({}, &error);
  synthetic::Rng rng(71);
  std::uniform_real_distribution<double> jitter(-0.25, 0.25);
  int solved = 0;
  double worst_rot = 0, worst_trans = 0;
  for (int trial = 0; trial < 10; ++trial) {
    // Looking at the corner between the three faces, from 45-60 cm.
    const Vec3 eye = Vec3(1.0 + jitter(rng), -1.0 + jitter(rng), 1.0 + jitter(rng)).normalized() *
                     (0.45 + 0.015 * trial);
    const Pose cam_from_cube = synthetic::look_at(eye, Vec3::Zero());

    renderer.begin_frame();
    render::BoxStyle white;
    white.size = Vec3::Constant(kCube);
    white.face = {1, 1, 1, 1};
    white.edge_width_px = 0;
    renderer.draw_box(cam_from_cube * Pose(Mat3::Identity(), Vec3(0, 0, -kCube / 2)), white);
    for (size_t i = 0; i < model.tags.size(); ++i) {
      // The texture spans the tag's whole pattern (total_width = 10 cells, black square 8),
      // just off the face to avoid depth ties.
      const double h = kTag * 10 / 8 / 2;
      const Pose cam_from_tag =
          cam_from_cube * model.tags[i].target_from_tag * Pose(Mat3::Identity(), Vec3(0, 0, 1e-4));
      renderer.draw_textured_quad(cam_from_tag,
                                  {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)},
                                  textures[i], 1.0f);
    }
    const std::uint8_t* rgba = renderer.finish();
    cv::Mat frame(480, 640, CV_8UC3, cv::Scalar(90, 90, 90));
    for (int r = 0; r < 480; ++r)
      for (int c = 0; c < 640; ++c) {
        const std::uint8_t* p = rgba + (r * 640 + c) * 4;
        cv::Vec3b& d = frame.at<cv::Vec3b>(r, c);
        for (int k = 0; k < 3; ++k)
          d[k] = static_cast<std::uint8_t>(p[2 - k] + d[k] * (255 - p[3]) / 255);
      }
    cv::Mat gray;
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    const auto found = detect::match_tags({model}, detector->detect(gray));
    ASSERT_EQ(found.size(), 1u);
    EXPECT_EQ(found[0].tags_seen, 3) << "trial " << trial;
    std::vector<Vec2> image;
    for (const auto& p : found[0].image_px)
      image.push_back(camera.normalized_from_pixel({p.x, p.y}));
    const PoseResult result = solve(Method::automatic, found[0].object, image);
    ASSERT_TRUE(result.ok()) << result.message;
    EXPECT_EQ(result.method, Method::posit_oi);
    const double rot_deg =
        rotation_error_rad(cam_from_cube.rotation, result.cam_from_object.rotation) * 180 /
        M_PI;
    const double trans_m =
        (cam_from_cube.translation - result.cam_from_object.translation).norm();
    worst_rot = std::max(worst_rot, rot_deg);
    worst_trans = std::max(worst_trans, trans_m);
    ++solved;
  }
  EXPECT_EQ(solved, 10);
  // Rendered corners without anti-aliasing, 45-60 cm away: measured at most 0.18 degrees and
  // 1.3 mm (0.25 % of the distance, mostly along the line of sight).
  EXPECT_LT(worst_rot, 0.3);
  EXPECT_LT(worst_trans, 0.002);
  std::printf("worst rotation %.3f deg, translation %.2f mm\n", worst_rot, worst_trans * 1000);
}

}  // namespace
}  // namespace artrack
