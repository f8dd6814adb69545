// A 2x2 tag36h11 board (the bundled sample's: ids 0 1 / 2 3, 5 cm tags 8 cm apart, on a white
// card on a grey table) rendered through a pinhole camera with optional radial distortion,
// supersampled 2x, blurred and with sensor noise: frames with exact ground truth for the guided
// detection tests and the occluder clip (tests/bench/occluder_bench.cpp). Header-only.
#pragma once

#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/detect/apriltag_detector.hpp"
#include "artrack/detect/targets.hpp"

namespace artrack::testing {

struct TagBoard {
  static constexpr double kTagSize = 0.05, kSpacing = 0.08;
  static constexpr double kPlaneWidth = 0.40, kPlaneHeight = 0.30;
  static constexpr double kPixelsPerMetre = 3200;  // a cell (6.25 mm) is 20 texture pixels
  cv::Mat plane;                                   // BGR texture, board frame x right, y up

  static cv::Point3d centre(int index) {
    const double h = kSpacing / 2;
    return {index % 2 ? h : -h, index < 2 ? h : -h, 0};
  }

  TagBoard() {
    const int w = static_cast<int>(kPlaneWidth * kPixelsPerMetre);
    const int h = static_cast<int>(kPlaneHeight * kPixelsPerMetre);
    plane = cv::Mat(h, w, CV_8UC3, cv::Scalar(120, 128, 136));
    const double half = kSpacing / 2 + kTagSize * 0.85;
    cv::rectangle(plane, to_texture(-half, half), to_texture(half, -half),
                  cv::Scalar(235, 238, 240), cv::FILLED);
    for (int i = 0; i < 4; ++i) {
      const auto tag = detect::tag_image("tag36h11", i);
      const double cell = kTagSize / tag->width_at_border * kPixelsPerMetre;
      const int px = static_cast<int>(std::lround(cell * tag->total_width));
      cv::Mat big;
      cv::resize(tag->cells, big, cv::Size(px, px), 0, 0, cv::INTER_NEAREST);
      cv::cvtColor(big, big, cv::COLOR_GRAY2BGR);
      const cv::Point3d c = centre(i);
      const cv::Point at = to_texture(c.x, c.y) - cv::Point(px / 2, px / 2);
      big.copyTo(plane(cv::Rect(at.x, at.y, px, px)));
    }
  }

  static cv::Point to_texture(double x, double y) {
    return {static_cast<int>(std::lround((x + kPlaneWidth / 2) * kPixelsPerMetre)),
            static_cast<int>(std::lround((kPlaneHeight / 2 - y) * kPixelsPerMetre))};
  }

  // The scene's target for this board.
  static detect::TargetModel model(const std::string& name = "board") {
    detect::TargetModel m;
    m.name = name;
    m.kind = detect::TargetModel::Kind::tags;
    for (int i = 0; i < 4; ++i) {
      const cv::Point3d c = centre(i);
      m.tags.push_back({i, kTagSize, Pose(Mat3::Identity(), Vec3(c.x, c.y, 0))});
    }
    return m;
  }
};

// Board-frame polygons drawn over the board, in front of it (an occluder), in a flat colour.
struct Occluder {
  std::vector<std::vector<Vec3>> polygons;  // board frame
  cv::Scalar colour{60, 90, 150};
};

// Where each output pixel takes the pinhole image (its undistorted position): compute once per
// camera and pass to render_board.
struct Lens {
  cv::Mat x, y;
  Lens() = default;
  Lens(const Camera& camera, cv::Size size) {
    if (!camera.has_distortion()) return;
    x.create(size, CV_32F);
    y.create(size, CV_32F);
    for (int v = 0; v < size.height; ++v)
      for (int u = 0; u < size.width; ++u) {
        const Vec2 n = camera.normalized_from_pixel(Vec2(u, v));
        x.at<float>(v, u) = static_cast<float>(camera.fx * n.x() + camera.cx);
        y.at<float>(v, u) = static_cast<float>(camera.fy * n.y() + camera.cy);
      }
  }
};

// The view of `board` from `cam_from_board`: 8-bit BGR, `size` pixels, pinhole `camera`
// (distortion applied by remapping the pinhole image, as `artrack synth` does).
inline cv::Mat render_board(const TagBoard& board, const Camera& camera, const Pose& cam_from_board,
                            cv::Size size, std::mt19937& rng, double blur_sigma = 0.7,
                            double noise_sigma = 2.0, const Occluder* occluder = nullptr,
                            const Lens* lens = nullptr) {
  const int ss = 2;
  const double ppm = TagBoard::kPixelsPerMetre;
  Mat3 k_ss;
  k_ss << camera.fx * ss, 0, camera.cx * ss + (ss - 1) / 2.0, 0, camera.fy * ss,
      camera.cy * ss + (ss - 1) / 2.0, 0, 0, 1;
  Mat3 board_from_texture;
  board_from_texture << 1 / ppm, 0, 0.5 / ppm - TagBoard::kPlaneWidth / 2, 0, -1 / ppm,
      TagBoard::kPlaneHeight / 2 - 0.5 / ppm, 0, 0, 1;
  Mat3 rt;
  rt.col(0) = cam_from_board.rotation.col(0);
  rt.col(1) = cam_from_board.rotation.col(1);
  rt.col(2) = cam_from_board.translation;
  const Mat3 h = k_ss * rt * board_from_texture;
  cv::Matx33d hm;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) hm(r, c) = h(r, c);
  cv::Mat big, frame;
  cv::warpPerspective(board.plane, big, hm, cv::Size(size.width * ss, size.height * ss),
                      cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(70, 70, 70));
  if (occluder)
    for (const auto& poly : occluder->polygons) {
      std::vector<cv::Point> pts;
      for (const Vec3& p : poly) {
        const Vec3 x = k_ss * (cam_from_board * p);
        pts.emplace_back(static_cast<int>(std::lround(x.x() / x.z() * 16)),
                         static_cast<int>(std::lround(x.y() / x.z() * 16)));
      }
      cv::fillPoly(big, std::vector<std::vector<cv::Point>>{pts}, occluder->colour, cv::LINE_AA, 4);
    }
  cv::resize(big, frame, size, 0, 0, cv::INTER_AREA);
  if (camera.has_distortion()) {
    const Lens own = lens ? Lens() : Lens(camera, size);
    const Lens& l = lens ? *lens : own;
    const cv::Mat pinhole = frame.clone();
    cv::remap(pinhole, frame, l.x, l.y, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(70, 70, 70));
  }
  if (blur_sigma > 0) cv::GaussianBlur(frame, frame, cv::Size(0, 0), blur_sigma);
  if (noise_sigma > 0) {
    cv::Mat noise(frame.size(), CV_32FC3);
    std::normal_distribution<float> n(0.0f, static_cast<float>(noise_sigma));
    for (auto it = noise.begin<cv::Vec3f>(); it != noise.end<cv::Vec3f>(); ++it)
      *it = cv::Vec3f(n(rng), n(rng), n(rng));
    cv::Mat f;
    frame.convertTo(f, CV_32FC3);
    f += noise;
    f.convertTo(frame, CV_8UC3);
  }
  return frame;
}

}  // namespace artrack::testing
