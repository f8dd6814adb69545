// GL places known 3D points on the pixels the pinhole model gives, off-centre principal point
// included (the commonly copied K-to-GL formula is off by the principal point and half-pixel
// terms), and boxes land where their projected corners say.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>
#include <opencv2/imgproc.hpp>

#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"

namespace artrack::render {
namespace {

constexpr int kW = 640, kH = 480;

Camera off_centre_camera() {
  Camera c;
  c.fx = 610.0;
  c.fy = 598.0;
  c.cx = 300.3;  // far from (W - 1) / 2
  c.cy = 251.7;
  return c;
}

struct Gl {
  std::unique_ptr<OffscreenContext> context;
  std::unique_ptr<Renderer> renderer;
  explicit Gl(const Camera& camera, GlBackend backend = GlBackend::osmesa) {
    std::string error;
    context = create_context(backend, kW, kH, &error);
    EXPECT_TRUE(context) << error;
    if (context) renderer = std::make_unique<Renderer>(*context, camera);
  }
  unsigned alpha(int x, int y) const {
    return context->pixels()[(static_cast<size_t>(y) * kW + x) * 4 + 3];
  }
};

// A point of the plane z = depth whose projection is pixel (u, v).
Vec3 back_project(const Camera& c, double u, double v, double depth) {
  return {(u - c.cx) / c.fx * depth, (v - c.cy) / c.fy * depth, depth};
}

// GL fills a pixel when its centre is inside the polygon. A rectangle whose right edge
// projects to column k + delta fills column k for delta = +0.02 and not for delta = -0.02:
// the mapping is right to within 0.02 px (the half-pixel error of the usual formula would
// flip both).
TEST(Projection, PolygonEdgesLandOnPinholePixelsToAFiftiethOfAPixel) {
  const Camera camera = off_centre_camera();
  for (GlBackend backend : {GlBackend::osmesa, GlBackend::egl}) {
    SCOPED_TRACE(backend == GlBackend::egl ? "egl" : "osmesa");
    Gl gl(camera, backend);
    ASSERT_TRUE(gl.renderer);
    constexpr double kDelta = 0.02;
    for (int column : {5, 100, 300, 301, 500, 630})
      for (double sign : {+1.0, -1.0}) {
        gl.renderer->begin_frame();
        const double edge = column + sign * kDelta, depth = 2.0;
        gl.renderer->draw_polygon(
            Pose(),
            {back_project(camera, -50, -50, depth), back_project(camera, edge, -50, depth),
             back_project(camera, edge, kH + 50, depth), back_project(camera, -50, kH + 50, depth)},
            {1, 0, 0, 1});
        gl.renderer->finish();
        EXPECT_EQ(gl.alpha(column, 240) > 0, sign > 0) << "column " << column << " sign " << sign;
        EXPECT_EQ(gl.alpha(column - 1, 240), 255u);
        EXPECT_EQ(gl.alpha(column + 1, 240), 0u);
      }
    for (int row : {3, 120, 251, 252, 400, 476})
      for (double sign : {+1.0, -1.0}) {
        gl.renderer->begin_frame();
        const double edge = row + sign * kDelta, depth = 3.0;
        gl.renderer->draw_polygon(
            Pose(),
            {back_project(camera, -50, -50, depth), back_project(camera, kW + 50, -50, depth),
             back_project(camera, kW + 50, edge, depth), back_project(camera, -50, edge, depth)},
            {0, 1, 0, 1});
        gl.renderer->finish();
        EXPECT_EQ(gl.alpha(320, row) > 0, sign > 0) << "row " << row << " sign " << sign;
      }
  }
}

// The EGL surfaceless backend (OSMesa's replacement in newer Mesa) renders what OSMesa renders.
// One backend at a time: both frontends drive Mesa's one dispatch per thread.
TEST(GlContext, EglAndOsmesaRenderTheSameBox) {
  const Camera camera = off_centre_camera();
  const Pose cam_from_box(rotation_from_rodrigues(Vec3(2.4, 0.3, -0.2)), Vec3(0.02, -0.01, 0.5));
  BoxStyle style;
  style.size = Vec3(0.1, 0.08, 0.06);
  std::vector<std::uint8_t> images[2];
  std::string renderer_names[2];
  int k = 0;
  for (GlBackend backend : {GlBackend::osmesa, GlBackend::egl}) {
    Gl gl(camera, backend);
    ASSERT_TRUE(gl.renderer);
    gl.renderer->begin_frame();
    gl.renderer->draw_box(cam_from_box, style);
    const std::uint8_t* p = gl.renderer->finish();
    images[k].assign(p, p + static_cast<size_t>(kW) * kH * 4);
    renderer_names[k++] = gl.context->renderer();
  }
  int differing = 0, worst = 0;
  for (size_t i = 0; i < images[0].size(); ++i) {
    const int d = std::abs(images[0][i] - images[1][i]);
    worst = std::max(worst, d);
    differing += d > 2;
  }
  EXPECT_EQ(differing, 0) << "worst channel difference " << worst;
  EXPECT_NE(renderer_names[1].find("llvmpipe"), std::string::npos);
}

TEST(Projection, PointsLightThePixelTheirProjectionRoundsTo) {
  const Camera camera = off_centre_camera();
  Gl gl(camera);
  ASSERT_TRUE(gl.renderer);
  // Sub-pixel positions away from the rounding boundary, under a rotated, translated pose.
  const Pose cam_from_object(rotation_from_rodrigues(Vec3(0.3, -0.2, 0.1)), Vec3(0.1, -0.2, 4));
  const Pose object_from_cam = cam_from_object.inverse();
  for (double u : {10.2, 123.7, 300.3, 411.9, 629.6})
    for (double v : {8.3, 200.8, 251.7, 470.1}) {
      gl.renderer->begin_frame();
      gl.renderer->draw_points(cam_from_object, {object_from_cam * back_project(camera, u, v, 3.5)},
                               {1, 1, 1, 1});
      gl.renderer->finish();
      const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
      EXPECT_EQ(gl.alpha(x, y), 255u) << u << ", " << v;
      int lit = 0;
      for (int yy = 0; yy < kH; ++yy)
        for (int xx = 0; xx < kW; ++xx) lit += gl.alpha(xx, yy) > 0;
      EXPECT_EQ(lit, 1);
    }
}

TEST(Renderer, BoxCornersLandWhereThePinholeProjectionPutsThem) {
  const Camera camera = off_centre_camera();
  Gl gl(camera);
  ASSERT_TRUE(gl.renderer);
  const Pose cam_from_box(rotation_from_rodrigues(Vec3(2.4, 0.3, -0.2)), Vec3(0.02, -0.01, 0.5));
  BoxStyle style;
  style.size = Vec3(0.1, 0.08, 0.06);
  style.face = {1, 0, 0, 1};  // opaque
  style.edge_width_px = 0;
  gl.renderer->begin_frame();
  gl.renderer->draw_box(cam_from_box, style);
  gl.renderer->finish();
  // Every projected corner is on the silhouette: a pixel 1.5 px from it towards the
  // silhouette's centre is covered, one 1.5 px away from it (outwards) is not, for the
  // corners on the convex hull.
  std::vector<Vec2> corners;
  Vec2 centre = Vec2::Zero();
  for (int k = 0; k < 8; ++k) {
    const Vec3 p((k & 1 ? 0.5 : -0.5) * 0.1, (k & 2 ? 0.5 : -0.5) * 0.08,
                 (k & 4 ? 1.0 : 0.0) * 0.06);
    corners.push_back(camera.project(cam_from_box * p));
    centre += corners.back() / 8;
  }
  int hull_corners = 0;
  for (const Vec2& c : corners) {
    const Vec2 in = c + (centre - c).normalized() * 1.5;
    EXPECT_EQ(
        gl.alpha(static_cast<int>(std::lround(in.x())), static_cast<int>(std::lround(in.y()))),
        255u);
    const Vec2 out = c - (centre - c).normalized() * 1.5;
    const double farthest = (c - centre).norm();
    bool extreme = true;
    for (const Vec2& other : corners) extreme = extreme && (other - centre).norm() <= farthest;
    if (extreme) {
      ++hull_corners;
      EXPECT_EQ(
          gl.alpha(static_cast<int>(std::lround(out.x())), static_cast<int>(std::lround(out.y()))),
          0u);
    }
  }
  EXPECT_GE(hull_corners, 1);
}

TEST(GlContext, ReportsLlvmpipe) {
  std::string error;
  auto context = create_osmesa_context(64, 64, &error);
  ASSERT_TRUE(context) << error;
  EXPECT_FALSE(context->renderer().empty());
  EXPECT_FALSE(create_osmesa_context(0, 64, &error));
  EXPECT_FALSE(error.empty());
}

}  // namespace
}  // namespace artrack::render

#include "artrack/render/composite.hpp"
#include "artrack/render/distortion_warp.hpp"

namespace artrack::render {
namespace {

// With lens distortion the overlay is rendered in the pinhole model on a larger canvas and
// warped: a box's corners must land on the distorted projections of its corners.
TEST(DistortionWarp, OverlayCornersLandOnDistortedProjections) {
  Camera camera;
  camera.fx = 536;
  camera.fy = 536;
  camera.cx = 342.3;
  camera.cy = 235.6;
  camera.dist = {-0.266, -0.0386, 0.00178, -0.00028, 0.238};  // OpenCV's left_intrinsics.yml
  const DistortionWarp warp(camera, kW, kH);
  ASSERT_FALSE(warp.identity());
  EXPECT_GT(warp.render_width(), kW);  // barrel distortion: the canvas is larger
  std::string error;
  auto context = create_osmesa_context(warp.render_width(), warp.render_height(), &error);
  ASSERT_TRUE(context) << error;
  Renderer renderer(*context, warp.render_camera());
  int checked = 0;
  for (const Vec3& t : {Vec3(0, 0, 0.6), Vec3(0.18, 0.12, 0.6), Vec3(-0.2, -0.13, 0.55)}) {
    const Pose cam_from_box(rotation_from_rodrigues(Vec3(2.5, 0.2, -0.3)), t);
    BoxStyle style;
    style.size = Vec3(0.12, 0.1, 0.08);
    style.face = {1, 0, 0, 1};
    style.edge_width_px = 0;
    renderer.begin_frame();
    renderer.draw_box(cam_from_box, style);
    cv::Mat warped;
    warp.apply(renderer.finish(), warped);
    ASSERT_EQ(warped.size(), cv::Size(kW, kH));
    std::vector<Vec2> corners;
    Vec2 centre = Vec2::Zero();
    for (int k = 0; k < 8; ++k) {
      const Vec3 p((k & 1 ? 0.5 : -0.5) * 0.12, (k & 2 ? 0.5 : -0.5) * 0.1,
                   (k & 4 ? 1.0 : 0.0) * 0.08);
      corners.push_back(camera.project(cam_from_box * p));  // distorted projection
      centre += corners.back() / 8;
    }
    auto alpha = [&](const Vec2& p) {
      return warped.at<cv::Vec4b>(static_cast<int>(std::lround(p.y())),
                                  static_cast<int>(std::lround(p.x())))[3];
    };
    for (const Vec2& c : corners) {
      bool extreme = true;
      for (const Vec2& o : corners) extreme = extreme && (o - centre).norm() <= (c - centre).norm();
      if (!extreme) continue;
      const Vec2 towards = (centre - c).normalized();
      EXPECT_GT(alpha(c + 2.0 * towards), 200) << "inside, corner " << c.transpose();
      EXPECT_LT(alpha(c - 2.0 * towards), 50) << "outside, corner " << c.transpose();
      // Without the warp the pinhole corner would be several pixels away near the edges.
      ++checked;
    }
  }
  EXPECT_GE(checked, 3);
}

TEST(DistortionWarp, IsTheIdentityWithoutDistortion) {
  Camera camera;
  camera.fx = camera.fy = 500;
  camera.cx = 320;
  camera.cy = 240;
  const DistortionWarp warp(camera, kW, kH);
  EXPECT_TRUE(warp.identity());
  EXPECT_EQ(warp.render_width(), kW);
  EXPECT_EQ(warp.render_height(), kH);
}

// The warp's maps are built by Newton's method from the rows above (fast); they must be the
// maps that the camera model's own inverse (Camera::normalized_from_pixel, per pixel) gives:
// the same warped frame to the bit, for a strong barrel lens, a strong lens with tangential
// terms and k3 (OpenCV's left_intrinsics.yml), and a pincushion one.
TEST(DistortionWarp, MapsAreTheCameraModelsOwnInverse) {
  struct Lens {
    double f, cx, cy;
    std::array<double, 5> dist;
  };
  for (const Lens& lens : {Lens{500, 320, 240, {-0.25, 0.08, 0, 0, 0}},
                           Lens{536, 342.3, 235.6, {-0.266, -0.0386, 0.00178, -0.00028, 0.238}},
                           Lens{700, 300, 250, {0.1, -0.05, 0.001, 0.002, 0.01}}}) {
    Camera camera;
    camera.fx = camera.fy = lens.f;
    camera.cx = lens.cx;
    camera.cy = lens.cy;
    camera.dist = lens.dist;
    const DistortionWarp warp(camera, kW, kH);
    const Camera& pinhole = warp.render_camera();
    cv::Mat map_x(kH, kW, CV_32F), map_y(kH, kW, CV_32F);
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const Vec2 n = camera.normalized_from_pixel(Vec2(u, v));
        map_x.at<float>(v, u) = static_cast<float>(camera.fx * n.x() + camera.cx) +
                                static_cast<float>(pinhole.cx - camera.cx);
        map_y.at<float>(v, u) = static_cast<float>(camera.fy * n.y() + camera.cy) +
                                static_cast<float>(pinhole.cy - camera.cy);
      }
    cv::Mat xy, frac;
    cv::convertMaps(map_x, map_y, xy, frac, CV_16SC2);
    cv::Mat canvas(warp.render_height(), warp.render_width(), CV_8UC4);
    cv::randu(canvas, 0, 256);
    cv::Mat expected, warped;
    cv::remap(canvas, expected, xy, frac, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
    warp.apply(canvas.data, warped);
    EXPECT_EQ(cv::norm(expected, warped, cv::NORM_INF), 0) << lens.dist[0];
  }
}

}  // namespace
}  // namespace artrack::render

namespace artrack::render {
namespace {

// Renderer::finish reads back only the drawn region (OffscreenContext::pixels_within); the
// canvas it returns must be the whole canvas that OSMesa's own full copy gives, every pixel,
// frame after frame while two boxes move across the view (their edges 1-3 px wide), leave it
// partly and come back (what an earlier frame read outside the new region must be cleared).
TEST(Renderer, TheDrawnRegionsReadbackIsTheWholeCanvas) {
  Camera camera;
  camera.fx = camera.fy = 536;
  camera.cx = 342.3;
  camera.cy = 235.6;
  std::string error;
  auto context = create_osmesa_context(kW, kH, &error);
  ASSERT_TRUE(context) << error;
  Renderer renderer(*context, camera);
  int compared = 0;
  for (int f = 0; f < 12; ++f) {
    const Vec3 t(-0.5 + 0.1 * f, 0.2 * std::sin(f), 0.6 + 0.02 * f);
    BoxStyle style;
    style.size = Vec3(0.12, 0.1, 0.08);
    style.edge_width_px = static_cast<float>(1 + f % 3);
    renderer.begin_frame();
    if (f != 5) renderer.draw_box(Pose(rotation_from_rodrigues(Vec3(2.5, 0.2 * f, -0.3)), t), style);
    // A second box, apart from the first on some frames and overlapping it on others (their
    // regions then merge), absent on one.
    if (f != 8)
      renderer.draw_box(Pose(rotation_from_rodrigues(Vec3(0.3, 2.0, 0.1 * f)),
                             Vec3(0.25 - 0.06 * f, -0.1, 0.7)),
                        style);
    const std::vector<cv::Rect> parts = renderer.drawn_regions();
    for (size_t a = 0; a < parts.size(); ++a)
      for (size_t b = a + 1; b < parts.size(); ++b)
        EXPECT_EQ((parts[a] & parts[b]).area(), 0) << "frame " << f << ": regions overlap";
    const std::uint8_t* region = renderer.finish();
    const std::vector<std::uint8_t> part(region, region + static_cast<size_t>(kW) * kH * 4);
    const std::uint8_t* whole = context->pixels();
    EXPECT_TRUE(std::equal(part.begin(), part.end(), whole)) << "frame " << f;
    int area = 0;
    for (const cv::Rect& r : parts) area += r.area();
    EXPECT_LT(area, kW * kH / 2) << "frame " << f << ": the regions should be the boxes'";
    ++compared;
  }
  EXPECT_EQ(compared, 12);
}

// Warping and compositing only the drawn region gives the very frame the whole-frame path
// gives (the region is conservative; outside it the overlay is transparent), with and without
// distortion, for boxes near the centre, near a corner and partly outside the view.
TEST(DistortionWarp, TheDrawnRegionAloneGivesTheWholeFramesResult) {
  for (bool distorted : {true, false}) {
    Camera camera;
    camera.fx = 536;
    camera.fy = 536;
    camera.cx = 342.3;
    camera.cy = 235.6;
    if (distorted) camera.dist = {-0.266, -0.0386, 0.00178, -0.00028, 0.238};
    const DistortionWarp warp(camera, kW, kH);
    std::string error;
    auto context = create_osmesa_context(warp.render_width(), warp.render_height(), &error);
    ASSERT_TRUE(context) << error;
    Renderer renderer(*context, warp.render_camera());
    cv::Mat background(kH, kW, CV_8UC3);
    cv::randu(background, 0, 255);
    for (const Vec3& t : {Vec3(0, 0, 0.6), Vec3(0.26, 0.18, 0.6), Vec3(-0.36, -0.1, 0.55)}) {
      const Pose cam_from_box(rotation_from_rodrigues(Vec3(2.5, 0.2, -0.3)), t);
      BoxStyle style;
      style.size = Vec3(0.12, 0.1, 0.08);
      renderer.begin_frame();
      renderer.draw_box(cam_from_box, style);
      const std::uint8_t* overlay = renderer.finish();
      const cv::Rect region = warp.output_region(renderer.drawn_region());
      EXPECT_LT(region.area(), kW * kH / 2) << "the region should be the box's, not the frame";
      cv::Mat whole = background.clone(), part = background.clone(), full, warped;
      if (warp.identity()) {
        composite(whole, overlay);
        composite(part, overlay, region);
      } else {
        warp.apply(overlay, full);
        composite(whole, full.ptr<std::uint8_t>(0));
        warp.apply(overlay, warped, region);
        composite(part, warped.ptr<std::uint8_t>(0), region);
      }
      EXPECT_EQ(cv::norm(whole, part, cv::NORM_INF), 0.0) << "distorted " << distorted << " at "
                                                          << t.transpose();
      EXPECT_GT(cv::norm(whole, background, cv::NORM_INF), 0.0);  // something was drawn
    }
  }
}

}  // namespace
}  // namespace artrack::render

namespace artrack::render {
namespace {

// composite() blends sixteen pixels at a time where the processor allows; every pixel must
// come out as the per-pixel rule gives it: out = min(255, src + round(dst * (255 - a) / 255))
// on premultiplied RGBA over BGR, a transparent pixel leaving the frame as it was. Seeded
// random frames and overlays (alpha 0 and 255 over-represented), regions of every alignment
// and width, including ones narrower than sixteen pixels.
TEST(Composite, EveryPixelFollowsThePremultipliedRule) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 40; ++trial) {
    const int w = 37 + trial * 7, h = 9 + trial % 5;
    cv::Mat frame(h, w, CV_8UC3), overlay(h, w, CV_8UC4);
    cv::randu(frame, 0, 256);
    cv::randu(overlay, 0, 256);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const int pick = static_cast<int>(rng() % 4);
        if (pick == 0) overlay.at<cv::Vec4b>(y, x)[3] = 0;
        if (pick == 1) overlay.at<cv::Vec4b>(y, x)[3] = 255;
      }
    const cv::Rect region(static_cast<int>(rng() % 9), static_cast<int>(rng() % 3),
                          w - 9 - static_cast<int>(rng() % 20), h - 3);
    cv::Mat expected = frame.clone();
    for (int y = region.y; y < region.y + region.height; ++y)
      for (int x = region.x; x < region.x + region.width; ++x) {
        const cv::Vec4b s = overlay.at<cv::Vec4b>(y, x);
        if (s[3] == 0) continue;
        cv::Vec3b& d = expected.at<cv::Vec3b>(y, x);
        const unsigned keep = 255u - s[3];
        for (int c = 0; c < 3; ++c)
          d[c] = static_cast<uchar>(std::min(255u, s[2 - c] + (d[c] * keep + 127) / 255));
      }
    composite(frame, overlay.ptr<std::uint8_t>(0), region);
    EXPECT_EQ(cv::norm(expected, frame, cv::NORM_INF), 0) << "trial " << trial;
  }
}

}  // namespace
}  // namespace artrack::render
