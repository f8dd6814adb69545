// Draws virtual objects for one camera into the offscreen context: solid boxes with depth test
// and their edges on top, textured planar quads and textured box faces (Ansar & Daniilidis 2003,
// Line Experiment 1). The output is premultiplied RGBA, composited onto the frame by composite().
#pragma once

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/render/gl_context.hpp"

namespace artrack::render {

struct Rgba {
  float r = 1, g = 1, b = 1, a = 1;
};

// Box faces, for choosing which ones carry a texture.
enum BoxFace : unsigned {
  kFacePlusX = 1,
  kFaceMinusX = 2,
  kFacePlusY = 4,
  kFaceMinusY = 8,
  kFaceTop = 16,  // +z
  kFaceBottom = 32,
};

// A box in its own frame: x in [-sx/2, sx/2], y in [-sy/2, sy/2], z in [0, sz]: it stands on
// the xy plane of its parent (a tag's frame has z towards the viewer, so the box rises from
// the tag).
struct BoxStyle {
  Vec3 size{1, 1, 1};
  Rgba face{0.2f, 0.6f, 1.0f, 0.6f};  // a < 1: translucent faces
  Rgba edge{1, 1, 1, 1};
  float edge_width_px = 2.0f;
  int texture = -1;             // texture id, or -1
  unsigned textured_faces = 0;  // BoxFace bits that show the texture
};

// Rectangles that overlap replaced by their bounding box, until none do.
std::vector<cv::Rect> merge_overlapping(std::vector<cv::Rect> rects);

class Renderer {
 public:
  // The context must stay alive and be used only through this renderer on one thread.
  Renderer(OffscreenContext& context, const Camera& camera, double near_plane = 0.01,
           double far_plane = 1000.0);

  // Uploads a BGR or BGRA image; returns its id, or -1 when the GL had no memory for it.
  int add_texture(const cv::Mat& image);

  void begin_frame();
  void draw_box(const Pose& cam_from_box, const BoxStyle& style);
  // Corners in the quad's frame, in the order image top-left, top-right, bottom-right,
  // bottom-left.
  void draw_textured_quad(const Pose& cam_from_quad, const std::array<Vec3, 4>& corners,
                          int texture, float opacity);
  // Points as single pixels (for tests and debugging).
  void draw_points(const Pose& cam_from_object, const std::vector<Vec3>& points, Rgba colour);
  // Filled convex polygon without blending or depth (for tests).
  void draw_polygon(const Pose& cam_from_object, const std::vector<Vec3>& points, Rgba colour);
  // Premultiplied RGBA, top-down rows, width*4 bytes per row.
  const std::uint8_t* finish();
  // The part of the canvas this frame's drawing can cover (conservative: the projected
  // vertices' bounding box, widened by the line width and a pixel; the whole canvas when a
  // vertex is behind the near plane); empty when nothing was drawn. Outside it the canvas is
  // transparent, so the warp and the compositing skip it.
  cv::Rect drawn_region() const;
  // The same, per drawing call (a box, a quad, ...), those that overlap merged: disjoint
  // rectangles whose union holds every pixel drawn. Two objects apart (a box on a board and a
  // quad beside it) leave the space between them out of the readback, the warp and the
  // compositing. The whole canvas, one rectangle, when a vertex is behind the near plane.
  std::vector<cv::Rect> drawn_regions() const;

  int width() const { return context_.width(); }
  int height() const { return context_.height(); }

 private:
  void load_pose(const Pose& cam_from_object);
  void note(const Pose& cam_from_object, const Vec3& point, double margin_px);
  OffscreenContext& context_;
  Camera camera_;
  double near_plane_;
  std::vector<unsigned> textures_;
  struct Bounds {
    double x0, y0, x1, y1;  // canvas pixels
  };
  void begin_part();
  std::vector<Bounds> parts_;  // this frame's drawn bounds, one per drawing call
  bool everywhere_ = false;   // a vertex was behind the near plane
  bool first_frame_ = true;   // the canvas has never been cleared
};

}  // namespace artrack::render
