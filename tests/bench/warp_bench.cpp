// The distortion warp and compositing per frame, as the overlay's RenderStage runs them, beside the
// plain way (cv::remap with float maps over the whole canvas, then compositing the whole frame:
// what artrack did before and what a user writes first), measured in the same run at three
// sizes with a strong lens (OpenCV's left_intrinsics.yml, scaled). Also checks that the outputs
// are the same frames.
//   warp_bench [--frames N]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "artrack/render/composite.hpp"
#include "artrack/render/distortion_warp.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using namespace artrack;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 100;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--frames") == 0) frames = std::max(1, std::atoi(argv[i + 1]));
  std::printf("| size | plain: float maps, whole frame (ms) | artrack: fixed-point maps, drawn "
              "region (ms) | speed-up | region share | same frames |\n|---|---|---|---|---|---|\n");
  for (const cv::Size size : {cv::Size(640, 480), cv::Size(1280, 720), cv::Size(1920, 1080)}) {
    const double s = size.width / 640.0;
    Camera camera;
    camera.fx = camera.fy = 536 * s;
    camera.cx = 342.3 * s;
    camera.cy = 235.6 * s * size.height / (480.0 * s);
    camera.dist = {-0.266, -0.0386, 0.00178, -0.00028, 0.238};
    const render::DistortionWarp warp(camera, size.width, size.height);
    // The plain way's float maps, built the way the warp builds its own.
    cv::Mat map_x(size, CV_32F), map_y(size, CV_32F);
    const Camera& pinhole = warp.render_camera();
    for (int v = 0; v < size.height; ++v)
      for (int u = 0; u < size.width; ++u) {
        const Vec2 n = camera.normalized_from_pixel(Vec2(u, v));
        map_x.at<float>(v, u) = static_cast<float>(pinhole.fx * n.x() + pinhole.cx);
        map_y.at<float>(v, u) = static_cast<float>(pinhole.fy * n.y() + pinhole.cy);
      }
    std::string error;
    auto context = render::create_osmesa_context(warp.render_width(), warp.render_height(), &error);
    if (!context) {
      std::fprintf(stderr, "warp_bench: %s\n", error.c_str());
      return 1;
    }
    render::Renderer renderer(*context, warp.render_camera());
    cv::Mat background(size, CV_8UC3);
    cv::randu(background, 0, 255);
    double plain_ms = 0, ours_ms = 0, share = 0;
    bool same = true;
    double worst = 0;
    int differing = 0;
    cv::Mat warped_plain, warped_ours;
    for (int f = 0; f < frames; ++f) {
      // The bundled sample's boxes on a tag board, moving across the view.
      const double x = -0.12 + 0.24 * f / frames;
      const Pose cam_from_board(rotation_from_rodrigues(Vec3(2.6, 0.1, -0.2)), Vec3(x, 0.02, 0.45));
      render::BoxStyle box;
      box.size = Vec3(0.1, 0.1, 0.06);
      renderer.begin_frame();
      renderer.draw_box(cam_from_board, box);
      box.size = Vec3(0.05, 0.05, 0.04);
      renderer.draw_box(cam_from_board * Pose(Mat3::Identity(), Vec3(0, 0, 0.06)), box);
      const std::uint8_t* overlay = renderer.finish();
      cv::Mat a = background.clone(), b = background.clone();
      const cv::Mat canvas(warp.render_height(), warp.render_width(), CV_8UC4,
                           const_cast<std::uint8_t*>(overlay));
      auto t0 = Clock::now();
      cv::remap(canvas, warped_plain, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                cv::Scalar(0, 0, 0, 0));
      render::composite(a, warped_plain.ptr<std::uint8_t>(0));
      plain_ms += ms_since(t0);
      t0 = Clock::now();
      const cv::Rect region = warp.output_region(renderer.drawn_region());
      warp.apply(overlay, warped_ours, region);
      render::composite(b, warped_ours.ptr<std::uint8_t>(0), region);
      ours_ms += ms_since(t0);
      share += static_cast<double>(region.area()) / size.area();
      const double d = cv::norm(a, b, cv::NORM_INF);
      worst = std::max(worst, d);
      if (d > 0) {
        cv::Mat diff;
        cv::absdiff(a, b, diff);
        differing = std::max(differing, cv::countNonZero(diff.reshape(1)));
      }
      same = same && d == 0;
    }
    char verdict[64];
    std::snprintf(verdict, sizeof verdict, "%s (max %.0f, %d values)", same ? "yes" : "no", worst,
                  differing);
    std::printf("| %dx%d | %.3f | %.3f | %.1fx | %.0f %% | %s |\n", size.width, size.height,
                plain_ms / frames, ours_ms / frames, plain_ms / ours_ms, 100 * share / frames,
                verdict);
  }
  return 0;
}
