#include "artrack/render/renderer.hpp"

// clang-format off
#include <GL/gl.h>
// clang-format on

#include <glm/gtc/type_ptr.hpp>
#include <opencv2/imgproc.hpp>
#include <algorithm>
#include <cmath>
#include <limits>

#include "artrack/render/projection.hpp"

namespace artrack::render {

std::vector<cv::Rect> merge_overlapping(std::vector<cv::Rect> rects) {
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t a = 0; a < rects.size() && !merged; ++a)
      for (size_t b = a + 1; b < rects.size() && !merged; ++b)
        if ((rects[a] & rects[b]).area() > 0) {
          rects[a] |= rects[b];
          rects.erase(rects.begin() + static_cast<long>(b));
          merged = true;
        }
  }
  return rects;
}

Renderer::Renderer(OffscreenContext& context, const Camera& camera, double near_plane,
                   double far_plane)
    : context_(context), camera_(camera), near_plane_(near_plane) {
  context_.make_current();
  glViewport(0, 0, context_.width(), context_.height());
  glMatrixMode(GL_PROJECTION);
  const Mat4 p = projection_from_intrinsics(camera, context_.width(), context_.height(), near_plane,
                                            far_plane);
  glLoadMatrixd(glm::value_ptr(p));  // column-major, as GL expects
  glMatrixMode(GL_MODELVIEW);
  glLoadIdentity();
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
}

int Renderer::add_texture(const cv::Mat& image) {
  cv::Mat rgba;
  if (image.channels() == 4)
    cv::cvtColor(image, rgba, cv::COLOR_BGRA2RGBA);
  else if (image.channels() == 3)
    cv::cvtColor(image, rgba, cv::COLOR_BGR2RGBA);
  else
    cv::cvtColor(image, rgba, cv::COLOR_GRAY2RGBA);
  GLuint id = 0;
  glGenTextures(1, &id);
  glBindTexture(GL_TEXTURE_2D, id);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  for (int i = 0; i < 16 && glGetError() != GL_NO_ERROR; ++i) {
  }  // earlier errors cleared, so that the one read below is this upload's
  glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, rgba.cols, rgba.rows, 0, GL_RGBA, GL_UNSIGNED_BYTE,
               rgba.isContinuous() ? rgba.data : rgba.clone().data);
  if (glGetError() == GL_OUT_OF_MEMORY) {
    glDeleteTextures(1, &id);
    return -1;
  }
  textures_.push_back(id);
  return static_cast<int>(textures_.size()) - 1;
}

void Renderer::note(const Pose& cam_from_object, const Vec3& point, double margin_px) {
  const Vec3 q = cam_from_object * point;
  if (!(q.z() > near_plane_)) {
    everywhere_ = true;  // clipped by GL somewhere we cannot bound from the vertices
    return;
  }
  const Vec2 px = camera_.project(q);
  if (parts_.empty()) begin_part();
  Bounds& b = parts_.back();
  b.x0 = std::min(b.x0, px.x() - margin_px);
  b.y0 = std::min(b.y0, px.y() - margin_px);
  b.x1 = std::max(b.x1, px.x() + margin_px);
  b.y1 = std::max(b.y1, px.y() + margin_px);
}

void Renderer::begin_part() {
  constexpr double inf = std::numeric_limits<double>::infinity();
  parts_.push_back({inf, inf, -inf, -inf});
}

cv::Rect Renderer::drawn_region() const {
  cv::Rect all;
  for (const cv::Rect& r : drawn_regions()) all = all.empty() ? r : (all | r);
  return all;
}

std::vector<cv::Rect> Renderer::drawn_regions() const {
  const int w = context_.width(), h = context_.height();
  if (everywhere_) return {cv::Rect(0, 0, w, h)};
  std::vector<cv::Rect> rects;
  for (const Bounds& b : parts_) {
    if (!(b.x1 >= b.x0)) continue;
    const int left = std::clamp(static_cast<int>(std::floor(b.x0)), 0, w);
    const int top = std::clamp(static_cast<int>(std::floor(b.y0)), 0, h);
    const int right = std::clamp(static_cast<int>(std::ceil(b.x1)) + 1, 0, w);
    const int bottom = std::clamp(static_cast<int>(std::ceil(b.y1)) + 1, 0, h);
    if (right > left && bottom > top) rects.emplace_back(left, top, right - left, bottom - top);
  }
  return merge_overlapping(std::move(rects));
}

void Renderer::begin_frame() {
  // Only what the last frame drew needs clearing: the rest of the canvas is still clear from
  // before (the first frame clears it all). drawn_regions() hold every pixel a frame touches
  // (composite() relies on that already); at 720p the whole-canvas clear was most of an
  // almost empty frame's rendering time.
  const std::vector<cv::Rect> dirty =
      first_frame_ ? std::vector<cv::Rect>{cv::Rect(0, 0, context_.width(), context_.height())}
                   : drawn_regions();
  first_frame_ = false;
  parts_.clear();
  everywhere_ = false;
  context_.make_current();   // several renderers (contexts) may share a thread
  glClearColor(0, 0, 0, 0);  // transparent: composite() keeps the frame where nothing is drawn
  glClearDepth(1.0);
  for (const cv::Rect& r : dirty) {
    // GL's window y runs up from the bottom row; the canvas's rows run down from the top.
    glEnable(GL_SCISSOR_TEST);
    glScissor(r.x, context_.height() - r.y - r.height, r.width, r.height);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glDisable(GL_SCISSOR_TEST);
  }
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LEQUAL);
  glEnable(GL_BLEND);
  glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);  // premultiplied colours
  glDisable(GL_CULL_FACE);
  glDisable(GL_LIGHTING);
}

void Renderer::load_pose(const Pose& cam_from_object) {
  glMatrixMode(GL_MODELVIEW);
  const Mat4 v = view_from_pose(cam_from_object);
  glLoadMatrixd(glm::value_ptr(v));
}

namespace {

void premultiplied(const Rgba& c, float opacity = 1.0f) {
  const float a = c.a * opacity;
  glColor4f(c.r * a, c.g * a, c.b * a, a);
}

// Corner k of the box: bit 0 x, bit 1 y, bit 2 z.
Vec3 box_corner(const Vec3& size, int k) {
  return {(k & 1 ? 0.5 : -0.5) * size.x(), (k & 2 ? 0.5 : -0.5) * size.y(),
          (k & 4 ? 1.0 : 0.0) * size.z()};
}

struct Face {
  unsigned bit;
  int corners[4];  // counter-clockwise seen from outside; texture (0,0) (1,0) (1,1) (0,1)
};
constexpr Face kFaces[6] = {
    {kFacePlusX, {1, 3, 7, 5}},  {kFaceMinusX, {2, 0, 4, 6}}, {kFacePlusY, {3, 2, 6, 7}},
    {kFaceMinusY, {0, 1, 5, 4}}, {kFaceTop, {4, 5, 7, 6}},    {kFaceBottom, {2, 3, 1, 0}},
};

}  // namespace

void Renderer::draw_box(const Pose& cam_from_box, const BoxStyle& style) {
  begin_part();
  for (int k = 0; k < 8; ++k)
    note(cam_from_box, box_corner(style.size, k), 1.0 + std::max(0.0f, style.edge_width_px));
  load_pose(cam_from_box);
  const bool translucent = style.face.a < 1.0f;
  // Faces first, pushed back a little so that the edges drawn after them win depth ties.
  glEnable(GL_POLYGON_OFFSET_FILL);
  glPolygonOffset(1.0f, 1.0f);
  glDepthMask(translucent ? GL_FALSE : GL_TRUE);
  for (const Face& face : kFaces) {
    const bool textured = style.texture >= 0 && (style.textured_faces & face.bit) &&
                          style.texture < static_cast<int>(textures_.size());
    if (textured) {
      glEnable(GL_TEXTURE_2D);
      glBindTexture(GL_TEXTURE_2D, textures_[style.texture]);
      glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
      glColor4f(1, 1, 1, 1);  // a textured face is opaque
    } else {
      premultiplied(style.face);
    }
    static constexpr float kUv[4][2] = {{0, 1}, {1, 1}, {1, 0}, {0, 0}};
    glBegin(GL_QUADS);
    for (int k = 0; k < 4; ++k) {
      if (textured) glTexCoord2f(kUv[k][0], kUv[k][1]);
      const Vec3 c = box_corner(style.size, face.corners[k]);
      glVertex3d(c.x(), c.y(), c.z());
    }
    glEnd();
    if (textured) glDisable(GL_TEXTURE_2D);
  }
  glDepthMask(GL_TRUE);
  glDisable(GL_POLYGON_OFFSET_FILL);
  // Edges.
  if (style.edge_width_px > 0 && style.edge.a > 0) {
    glLineWidth(style.edge_width_px);
    premultiplied(style.edge);
    static constexpr int kEdges[12][2] = {{0, 1}, {1, 3}, {3, 2}, {2, 0}, {4, 5}, {5, 7},
                                          {7, 6}, {6, 4}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
    glBegin(GL_LINES);
    for (const auto& e : kEdges)
      for (int k : e) {
        const Vec3 c = box_corner(style.size, k);
        glVertex3d(c.x(), c.y(), c.z());
      }
    glEnd();
  }
}

void Renderer::draw_textured_quad(const Pose& cam_from_quad, const std::array<Vec3, 4>& corners,
                                  int texture, float opacity) {
  if (texture < 0 || texture >= static_cast<int>(textures_.size())) return;
  begin_part();
  for (const Vec3& c : corners) note(cam_from_quad, c, 1.0);
  load_pose(cam_from_quad);
  glEnable(GL_TEXTURE_2D);
  glBindTexture(GL_TEXTURE_2D, textures_[texture]);
  glTexEnvi(GL_TEXTURE_ENV, GL_TEXTURE_ENV_MODE, GL_MODULATE);
  glColor4f(opacity, opacity, opacity, opacity);  // premultiplied texel * opacity
  static constexpr float kUv[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  glBegin(GL_QUADS);
  for (int k = 0; k < 4; ++k) {
    glTexCoord2f(kUv[k][0], kUv[k][1]);
    glVertex3d(corners[k].x(), corners[k].y(), corners[k].z());
  }
  glEnd();
  glDisable(GL_TEXTURE_2D);
}

void Renderer::draw_points(const Pose& cam_from_object, const std::vector<Vec3>& points,
                           Rgba colour) {
  begin_part();
  for (const Vec3& p : points) note(cam_from_object, p, 1.0);
  load_pose(cam_from_object);
  glPointSize(1.0f);
  premultiplied(colour);
  glBegin(GL_POINTS);
  for (const Vec3& p : points) glVertex3d(p.x(), p.y(), p.z());
  glEnd();
}

void Renderer::draw_polygon(const Pose& cam_from_object, const std::vector<Vec3>& points,
                            Rgba colour) {
  begin_part();
  for (const Vec3& p : points) note(cam_from_object, p, 1.0);
  load_pose(cam_from_object);
  glDisable(GL_BLEND);
  glDisable(GL_DEPTH_TEST);
  premultiplied(colour);
  glBegin(GL_POLYGON);
  for (const Vec3& p : points) glVertex3d(p.x(), p.y(), p.z());
  glEnd();
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_BLEND);
}

const std::uint8_t* Renderer::finish() {
  // Outside drawn_regions() the canvas is transparent (cleared by begin_frame, nothing drawn
  // there): only the regions are read back.
  return context_.pixels_within(drawn_regions());
}

}  // namespace artrack::render
