// Distortion-true overlays: the renderer draws in the pinhole model; this warp moves the
// rendered overlay by the camera's lens distortion so that it registers on the raw frame.
//
// For every raw (distorted) pixel, its undistorted normalized coordinate (Camera's
// normalized_from_pixel) gives the pinhole pixel to sample; maps are computed once per camera.
// Barrel distortion pulls the frame's edges in, so their pinhole pixels lie outside W x H: the
// overlay is rendered on a larger pinhole canvas (render_camera(), render_width(),
// render_height()) with the principal point moved by the margin.
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>

#include "artrack/core/camera.hpp"

namespace artrack::render {

class DistortionWarp {
 public:
  DistortionWarp(const Camera& camera, int width, int height);

  bool identity() const { return identity_; }  // no distortion: render straight into W x H
  const Camera& render_camera() const { return render_camera_; }  // pinhole, for the canvas
  int render_width() const { return render_width_; }
  int render_height() const { return render_height_; }

  // Premultiplied RGBA of render_width x render_height in, W x H out (bilinear).
  void apply(const std::uint8_t* rendered_rgba, cv::Mat& warped_rgba) const;
  // The same for the output pixels in `region` only (warped_rgba is W x H; outside the region
  // it is left as it was).
  void apply(const std::uint8_t* rendered_rgba, cv::Mat& warped_rgba,
             const cv::Rect& region) const;
  // The output pixels that sample a canvas region (conservative, clipped to W x H): the
  // bounding box of the region's boundary mapped through the lens model, plus 2 px for the
  // bilinear footprint. The lens model is invertible over the image (checked when the
  // calibration is loaded), so the boundary's image bounds the region's.
  cv::Rect output_region(const cv::Rect& canvas_region) const;

 private:
  bool identity_ = true;
  Camera camera_;  // with its distortion
  Camera render_camera_;
  int width_ = 0, height_ = 0;
  int render_width_ = 0, render_height_ = 0;
  // Where each raw pixel samples the canvas, in OpenCV's fixed-point form (cv::convertMaps:
  // integer pixel pairs and a 5-bit sub-pixel index): what cv::remap computes per call from
  // float maps for bilinear interpolation, done once.
  cv::Mat map_xy_, map_frac_;
};

}  // namespace artrack::render
