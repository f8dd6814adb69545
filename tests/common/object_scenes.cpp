#include "object_scenes.hpp"

#include "rendered_objects.hpp"

#include "artrack/detect/model_file.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <utility>

#include "artrack/core/synthetic.hpp"
#include "artrack/render/composite.hpp"
#include "artrack/render/gl_context.hpp"
#include "artrack/render/renderer.hpp"

#ifndef ARTRACK_DATA_DIR
#define ARTRACK_DATA_DIR "data"
#endif

namespace artrack::testing {

namespace {

using Rng = std::mt19937;
constexpr double kPi = 3.14159265358979323846;
double deg(double d) { return d * kPi / 180.0; }
double uni(Rng& r, double a, double b) { return std::uniform_real_distribution<double>(a, b)(r); }
int pick(Rng& r, int n) { return std::uniform_int_distribution<int>(0, n - 1)(r); }

// Background photos, read at run time where they are installed (none is copied into the
// repository). In this order:
//  - ViSP's Klimt and Solvay photos: Debian package visp-images-data
//    (/usr/share/visp-images-data/ViSP-images/), GPL-2 (its copyright file, Files: *);
//  - OpenCV's sample photos: Debian package opencv-doc (/usr/share/doc/opencv-doc/examples/
//    data/*.jpg, OpenCV's samples/data), Apache-2.0 AND BSD-3-Clause (Files: *);
//  - the project's data/opencv_left/*.jpg (copies of OpenCV's left*.jpg, same licence:
//    data/README.md).
// Which sequence a seed gives depends on the set found: compare runs on one machine set-up.
// Each with its weight in the draw: the chessboard photos (OpenCV's left*/right*, the
// project's copies of the left ones counted once) weigh 4 photos together, the four sizes of
// the Solvay photo one; every other photo one.
struct PhotoFile {
  std::string path;
  double weight;
};
std::vector<PhotoFile> find_photos() {
  namespace fs = std::filesystem;
  auto list = [](const std::string& dir, const std::string& ext) {
    std::vector<std::string> found;
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
      if (it->path().extension() == ext) found.push_back(it->path().string());
    std::sort(found.begin(), found.end());
    return found;
  };
  auto name = [](const std::string& path) { return fs::path(path).filename().string(); };
  auto chessboard = [&](const std::string& path) {
    const std::string n = name(path);
    return n.rfind("left", 0) == 0 || n.rfind("right", 0) == 0;
  };
  std::vector<std::string> plain, boards;
  const std::string klimt = "/usr/share/visp-images-data/ViSP-images/Klimt/Klimt.png";
  if (fs::exists(klimt)) plain.push_back(klimt);
  const std::vector<std::string> solvay = list("/usr/share/visp-images-data/ViSP-images/Solvay", ".png");
  for (const std::string& p : list("/usr/share/doc/opencv-doc/examples/data", ".jpg"))
    (chessboard(p) ? boards : plain).push_back(p);
  for (const std::string& p : list(std::string(ARTRACK_DATA_DIR) + "/opencv_left", ".jpg"))
    if (std::none_of(boards.begin(), boards.end(), [&](const std::string& b) { return name(b) == name(p); }))
      boards.push_back(p);
  std::vector<PhotoFile> out;
  for (const std::string& p : plain) out.push_back({p, 1.0});
  for (const std::string& p : solvay) out.push_back({p, 1.0 / static_cast<double>(solvay.size())});
  for (const std::string& p : boards) out.push_back({p, 4.0 / static_cast<double>(boards.size())});
  return out;
}

struct Photos {
  std::vector<std::string> paths;
  std::vector<cv::Mat> images;  // BGR
  std::vector<double> cumulative;  // the weights summed
};

const Photos& photos() {
  static const Photos p = [] {
    Photos ph;
    double sum = 0;
    for (const PhotoFile& file : find_photos()) {
      cv::Mat im = cv::imread(file.path, cv::IMREAD_COLOR);
      if (im.empty() || im.cols < 64 || im.rows < 64) continue;
      ph.paths.push_back(file.path);
      ph.images.push_back(im);
      ph.cumulative.push_back(sum += file.weight);
    }
    return ph;
  }();
  return p;
}

int pick_photo(Rng& rng) {
  const Photos& ph = photos();
  const double x = uni(rng, 0, ph.cumulative.back());
  const auto it = std::upper_bound(ph.cumulative.begin(), ph.cumulative.end(), x);
  return std::min(static_cast<int>(it - ph.cumulative.begin()), static_cast<int>(ph.images.size()) - 1);
}

// A crop of a photo of the given aspect (w / h), scaled to w x h, maybe mirrored.
cv::Mat photo_crop(Rng& rng, int w, int h, double zoom_max, std::string* name = nullptr) {
  const Photos& ph = photos();
  if (ph.images.empty()) {
    const int g = static_cast<int>(uni(rng, 120, 200));
    return cv::Mat(h, w, CV_8UC3, cv::Scalar::all(g));
  }
  const int i = pick_photo(rng);
  if (name) *name = std::filesystem::path(ph.paths[static_cast<size_t>(i)]).filename().string();
  const cv::Mat& im = ph.images[static_cast<size_t>(i)];
  const double scale = std::max(static_cast<double>(w) / im.cols, static_cast<double>(h) / im.rows) *
                       uni(rng, 1.0, zoom_max);
  // The source rectangle that scales to w x h.
  const double sw = w / scale, sh = h / scale;
  const double x0 = uni(rng, 0, std::max(0.0, im.cols - sw)), y0 = uni(rng, 0, std::max(0.0, im.rows - sh));
  const cv::Rect src(static_cast<int>(x0), static_cast<int>(y0),
                     std::min(im.cols - static_cast<int>(x0), std::max(1, static_cast<int>(sw))),
                     std::min(im.rows - static_cast<int>(y0), std::max(1, static_cast<int>(sh))));
  cv::Mat out;
  cv::resize(im(src), out, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  if (pick(rng, 2)) cv::flip(out, out, 1);
  return out;
}

// ---- Solids: model faces, and the rectangles the renderer draws them as ----

// A rectangle of a face, in the face's (u, v) frame (metres); its corners in the object frame
// in the renderer's order (image top-left, top-right, bottom-right, bottom-left). A face is
// drawn as rectangles only: a textured quad maps its texture affinely, exact for a rectangle.
struct Piece {
  std::array<Vec3, 4> corners;
  cv::Rect2d uv;
};
struct RFace {
  Vec3 normal;          // outward, object frame
  cv::Rect2d bounds;    // the face's extent in its (u, v) frame: its texture covers it
  std::vector<Piece> pieces;
  int pips = 0;         // a die's face value
  // A dot target's face: its dots' centres in the (u, v) frame and their radius (metres).
  std::vector<cv::Point2d> dots;
  double dot_radius = 0;
};

struct Solid {
  detect::TargetModel model;
  std::vector<RFace> faces;  // everything drawn (an open box draws faces its model lacks)
};

class Builder {
 public:
  explicit Builder(const std::string& name) {
    solid_.model.name = name;
    solid_.model.kind = detect::TargetModel::Kind::corner_object;
    solid_.model.faces_wound = true;
  }
  // A planar face: origin o, unit axes u (right) and v (down) seen from outside (the outward
  // normal is -(u x v)); its outline and rectangles in (u, v).
  void face(const Vec3& o, const Vec3& u, const Vec3& v, const std::vector<cv::Point2d>& outline,
            const std::vector<cv::Rect2d>& rects, bool in_model = true, int pips = 0) {
    RFace rf;
    rf.normal = -u.cross(v).normalized();
    rf.pips = pips;
    double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
    for (const auto& p : outline) {
      u0 = std::min(u0, p.x), u1 = std::max(u1, p.x), v0 = std::min(v0, p.y), v1 = std::max(v1, p.y);
    }
    rf.bounds = cv::Rect2d(u0, v0, u1 - u0, v1 - v0);
    for (const cv::Rect2d& r : rects) {
      auto at = [&](double a, double b) { return Vec3(o + a * u + b * v); };
      rf.pieces.push_back({{at(r.x, r.y), at(r.x + r.width, r.y), at(r.x + r.width, r.y + r.height),
                            at(r.x, r.y + r.height)},
                           r});
    }
    solid_.faces.push_back(rf);
    if (!in_model) return;
    std::vector<int> ids;
    std::vector<Vec3> pts;
    for (const auto& p : outline) {
      pts.push_back(o + p.x * u + p.y * v);
      ids.push_back(vertex(pts.back()));
    }
    Vec3 newell = Vec3::Zero();
    for (size_t k = 0; k < pts.size(); ++k) newell += pts[k].cross(pts[(k + 1) % pts.size()]);
    if (newell.dot(rf.normal) < 0) std::reverse(ids.begin(), ids.end());
    solid_.model.faces.push_back(ids);
  }
  // A rectangle: top-left corner o, edges U (right) and V (down) seen from outside.
  void rect(const Vec3& o, const Vec3& U, const Vec3& V, bool in_model = true, int pips = 0) {
    const double w = U.norm(), h = V.norm();
    face(o, U / w, V / h, {{0, 0}, {w, 0}, {w, h}, {0, h}}, {cv::Rect2d(0, 0, w, h)}, in_model, pips);
  }
  Solid take() { return std::move(solid_); }
  Solid& peek() { return solid_; }

 private:
  int vertex(const Vec3& p) {
    auto& pts = solid_.model.points;
    for (size_t i = 0; i < pts.size(); ++i)
      if ((pts[i] - p).norm() < 1e-9) return static_cast<int>(i);
    pts.push_back(p);
    return static_cast<int>(pts.size() - 1);
  }
  Solid solid_;
};

// A box x0..x1, y0..y1, z0..z1; `in_model`: bottom, top, -y, +y, +x, -x; pips: a die's.
Solid box_solid(const std::string& name, double x0, double x1, double y0, double y1, double z0,
                double z1, std::array<bool, 6> in_model = {true, true, true, true, true, true},
                bool die = false) {
  Builder b(name);
  const double w = x1 - x0, h = y1 - y0, d = z1 - z0;
  b.rect({x0, y0, z0}, {w, 0, 0}, {0, h, 0}, in_model[0], die ? 6 : 0);
  b.rect({x0, y1, z1}, {w, 0, 0}, {0, -h, 0}, in_model[1], die ? 1 : 0);
  b.rect({x0, y0, z1}, {w, 0, 0}, {0, 0, -d}, in_model[2], die ? 2 : 0);
  b.rect({x1, y1, z1}, {-w, 0, 0}, {0, 0, -d}, in_model[3], die ? 5 : 0);
  b.rect({x1, y0, z1}, {0, h, 0}, {0, 0, -d}, in_model[4], die ? 3 : 0);
  b.rect({x0, y1, z1}, {0, -h, 0}, {0, 0, -d}, in_model[5], die ? 4 : 0);
  return b.take();
}

// An L profile in the xz plane (a plate L long, P high, with a tower Tw wide and Th high at
// x = 0), extruded over y in [-D, D].
Solid l_block_solid(double L, double P, double Tw, double Th, double D) {
  Builder b("l_block");
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  // Front cap (y = -D): (u, v) = (x, Th - z).
  b.face({0, -D, Th}, X, -Z, {{0, Th}, {L, Th}, {L, Th - P}, {Tw, Th - P}, {Tw, 0}, {0, 0}},
         {cv::Rect2d(0, Th - P, L, P), cv::Rect2d(0, 0, Tw, Th - P)});
  // Back cap (y = +D): (u, v) = (L - x, Th - z).
  b.face({L, D, Th}, -X, -Z, {{L, Th}, {0, Th}, {0, Th - P}, {L - Tw, Th - P}, {L - Tw, 0}, {L, 0}},
         {cv::Rect2d(0, Th - P, L, P), cv::Rect2d(L - Tw, 0, Tw, Th - P)});
  b.rect({0, -D, 0}, {L, 0, 0}, {0, 2 * D, 0});            // bottom
  b.rect({L, -D, P}, {0, 2 * D, 0}, {0, 0, -P});           // the plate's end
  b.rect({Tw, D, P}, {L - Tw, 0, 0}, {0, -2 * D, 0});      // the plate's top
  b.rect({Tw, -D, Th}, {0, 2 * D, 0}, {0, 0, -(Th - P)});  // the tower's inner side
  b.rect({0, D, Th}, {Tw, 0, 0}, {0, -2 * D, 0});          // the tower's top
  b.rect({0, D, Th}, {0, -2 * D, 0}, {0, 0, -Th});         // the outer side
  (void)Y;
  return b.take();
}

// A house: a floor slab [0, L] x [0, W] x [0, hs] with a tower x in [a, b], y in [0, d],
// standing on it against its back (y = 0), ht high. One closed solid: the slab's back face and
// the tower's are one face, the slab's top has the tower's notch.
Solid house_solid(double L, double W, double hs, double a, double b, double d, double ht) {
  Builder bl("house");
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  const double top = hs + ht;
  bl.rect({0, 0, 0}, {L, 0, 0}, {0, W, 0});    // bottom
  bl.rect({L, W, hs}, {-L, 0, 0}, {0, 0, -hs});  // front (y = W)
  bl.rect({0, W, hs}, {0, -W, 0}, {0, 0, -hs});  // left (x = 0)
  bl.rect({L, 0, hs}, {0, W, 0}, {0, 0, -hs});   // right (x = L)
  // Back (y = 0): (u, v) = (x, top - z).
  bl.face({0, 0, top}, X, -Z, {{0, ht}, {a, ht}, {a, 0}, {b, 0}, {b, ht}, {L, ht}, {L, top}, {0, top}},
          {cv::Rect2d(0, ht, L, hs), cv::Rect2d(a, 0, b - a, ht)});
  // The slab's top (z = hs): (u, v) = (x, W - y).
  bl.face({0, W, hs}, X, -Y,
          {{0, W}, {a, W}, {a, W - d}, {b, W - d}, {b, W}, {L, W}, {L, 0}, {0, 0}},
          {cv::Rect2d(0, 0, a, W), cv::Rect2d(a, 0, b - a, W - d), cv::Rect2d(b, 0, L - b, W)});
  bl.rect({b, d, top}, {-(b - a), 0, 0}, {0, 0, -ht});  // tower front (y = d)
  bl.rect({a, d, top}, {0, -d, 0}, {0, 0, -ht});        // tower left (x = a)
  bl.rect({b, 0, top}, {0, d, 0}, {0, 0, -ht});         // tower right (x = b)
  bl.rect({a, d, top}, {b - a, 0, 0}, {0, -d, 0});      // tower top
  return bl.take();
}

// A dot target's faces as the renderer draws them (dot_scenes' DotModel::drawn): each face a
// rectangle seen from outside (u right, -v down, so that the outward normal is u x v), with its
// dots. None is in the tracked model (that is the dots: dot_tracking).
Solid dot_solid(const DotModel& m) {
  Builder b("dots");
  for (const DotFace& f : m.drawn) {
    const Vec3 o = f.origin + f.height * f.v;  // the top-left corner seen from outside
    b.rect(o, f.width * f.u, -f.height * f.v, false);
    Solid& s = b.peek();
    RFace& rf = s.faces.back();
    rf.dot_radius = m.dot_radius;
    for (int id : f.dots) {
      const Vec3 d = m.points[static_cast<size_t>(id)] - o;
      rf.dots.emplace_back(d.dot(f.u), -d.dot(f.v));
    }
  }
  return b.take();
}

// ---- Prints ----

enum class Print { plain, quadrants, logo, pips, photo, dots };
const char* print_name(Print p) {
  switch (p) {
    case Print::plain: return "plain";
    case Print::quadrants: return "quadrants";
    case Print::logo: return "logo";
    case Print::pips: return "pips";
    case Print::photo: return "photo";
    case Print::dots: return "dots";
  }
  return "";
}

cv::Scalar colour(Rng& rng, double lo = 50, double hi = 230) {
  const double b = uni(rng, lo, hi), g = uni(rng, lo, hi), r = uni(rng, lo, hi);
  return cv::Scalar(b, g, r);
}

// A face's print, w x h pixels, dimmed by its light factor.
cv::Mat make_print(Print print, Rng& rng, int w, int h, double light, int pips) {
  cv::Mat img(h, w, CV_8UC3, colour(rng));
  const int m = std::min(w, h);
  switch (print) {
    case Print::plain:
      break;
    case Print::quadrants: {
      const int sx = w / 2, sy = h / 2;
      const cv::Rect q[4] = {{0, 0, sx, sy}, {sx, 0, w - sx, sy}, {0, sy, sx, h - sy}, {sx, sy, w - sx, h - sy}};
      for (const cv::Rect& r : q) img(r).setTo(colour(rng, 60, 200));
      cv::circle(img, {static_cast<int>(uni(rng, 0.25, 0.75) * w), static_cast<int>(uni(rng, 0.25, 0.75) * h)},
                 static_cast<int>(uni(rng, 0.1, 0.2) * m), colour(rng, 150, 250), -1, cv::LINE_AA);
      break;
    }
    case Print::logo: {
      const int n = 2 + pick(rng, 3);
      for (int k = 0; k < n; ++k) {
        const cv::Point c(static_cast<int>(uni(rng, 0.2, 0.8) * w), static_cast<int>(uni(rng, 0.2, 0.8) * h));
        const cv::Scalar col = colour(rng, 20, 250);
        const int kind = pick(rng, 3);
        if (kind == 0) {  // a filled ellipse
          cv::ellipse(img, c, cv::Size(static_cast<int>(uni(rng, 0.08, 0.3) * m), static_cast<int>(uni(rng, 0.05, 0.2) * m)),
                      uni(rng, 0, 180), 0, 360, col, -1, cv::LINE_AA);
        } else if (kind == 1) {  // an arc
          const double a0 = uni(rng, 0, 360);
          cv::ellipse(img, c, cv::Size(static_cast<int>(uni(rng, 0.12, 0.35) * m), static_cast<int>(uni(rng, 0.08, 0.3) * m)),
                      uni(rng, 0, 180), a0, a0 + uni(rng, 90, 270), col,
                      std::max(2, static_cast<int>(uni(rng, 0.02, 0.07) * m)), cv::LINE_AA);
        } else {  // a blob: a smooth closed curve
          std::vector<cv::Point> pts;
          const double r0 = uni(rng, 0.08, 0.22) * m, a1 = uni(rng, 0.1, 0.35), a2 = uni(rng, 0.0, 0.2);
          const int k1 = 2 + pick(rng, 3), k2 = 3 + pick(rng, 3);
          const double p1 = uni(rng, 0, 2 * kPi), p2 = uni(rng, 0, 2 * kPi);
          for (int i = 0; i < 48; ++i) {
            const double t = 2 * kPi * i / 48;
            const double r = r0 * (1 + a1 * std::sin(k1 * t + p1) + a2 * std::sin(k2 * t + p2));
            pts.emplace_back(static_cast<int>(c.x + r * std::cos(t)), static_cast<int>(c.y + r * std::sin(t)));
          }
          cv::fillPoly(img, std::vector<std::vector<cv::Point>>{pts}, col, cv::LINE_AA);
        }
      }
      break;
    }
    case Print::pips: {
      img.setTo(colour(rng, 170, 245));
      const cv::Scalar dark = colour(rng, 10, 70);
      const int n = pips > 0 ? pips : 1 + pick(rng, 6);
      // The die's layout on a 3 x 3 grid.
      static const std::vector<std::vector<std::pair<int, int>>> layout = {
          {{1, 1}},
          {{0, 0}, {2, 2}},
          {{0, 0}, {1, 1}, {2, 2}},
          {{0, 0}, {2, 0}, {0, 2}, {2, 2}},
          {{0, 0}, {2, 0}, {1, 1}, {0, 2}, {2, 2}},
          {{0, 0}, {2, 0}, {0, 1}, {2, 1}, {0, 2}, {2, 2}}};
      for (const auto& [i, j] : layout[static_cast<size_t>(n - 1)])
        cv::circle(img, {static_cast<int>(w * (0.22 + 0.28 * i)), static_cast<int>(h * (0.22 + 0.28 * j))},
                   std::max(2, static_cast<int>(0.09 * m)), dark, -1, cv::LINE_AA);
      break;
    }
    case Print::photo:
      img = photo_crop(rng, w, h, 3.0);
      break;
    case Print::dots:  // dots_print draws these: the dots' places are the face's
      break;
  }
  img.convertTo(img, -1, light);
  return img;
}

// ---- Lighting ----

struct Lighting {
  std::string name;
  double strength = 0;  // 0: every face as bright; 1: a face turned from the light is black
  Vec3 direction = Vec3::UnitZ();
};

Lighting draw_lighting(Rng& rng) {
  Lighting l;
  const int k = pick(rng, 3);
  l.name = k == 0 ? "flat" : k == 1 ? "soft" : "strong";
  l.strength = k == 0 ? uni(rng, 0.0, 0.08) : k == 1 ? uni(rng, 0.25, 0.45) : uni(rng, 0.6, 0.85);
  const double az = uni(rng, 0, 2 * kPi), el = deg(uni(rng, 30, 80));
  l.direction = Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
  return l;
}

double light_factor(const Lighting& l, const Vec3& normal, Rng& rng) {
  const double lambert = std::max(0.0, normal.dot(l.direction));
  return std::clamp(1.0 - l.strength * (1.0 - lambert) + uni(rng, -0.015, 0.015), 0.05, 1.0);
}

// A dot target's face: a dark plate (grey 15-45) with white dots (grey 215-250), each a disc
// at its place, to 1/16 texel, dimmed by the face's light factor (printed dots are lit like
// the plate: in strong shading a face turned from the light shows them dim). A texel's centre
// is at (i + 0.5) / w of the quad's side (OpenGL's convention), hence the half texel.
cv::Mat dots_print(Rng& rng, int w, int h, double light, const RFace& f) {
  cv::Mat img(h, w, CV_8UC3, cv::Scalar::all(uni(rng, 15, 45)));
  const cv::Scalar white = cv::Scalar::all(uni(rng, 215, 250));
  const double sx = w / f.bounds.width, sy = h / f.bounds.height;
  for (const cv::Point2d& d : f.dots)
    cv::circle(img,
               cv::Point(static_cast<int>(std::lround(((d.x - f.bounds.x) * sx - 0.5) * 16)),
                         static_cast<int>(std::lround(((d.y - f.bounds.y) * sy - 0.5) * 16))),
               static_cast<int>(std::lround(f.dot_radius * 0.5 * (sx + sy) * 16)), white, cv::FILLED,
               cv::LINE_AA, 4);
  img.convertTo(img, -1, light);
  return img;
}

// The textures of a solid's pieces (crops of each face's print), in draw order.
struct Drawn {
  std::array<Vec3, 4> corners;
  int texture;
};
std::vector<Drawn> upload(const Solid& solid, Print print, const Lighting& light, Rng& rng,
                          render::Renderer& renderer) {
  std::vector<Drawn> out;
  for (const RFace& f : solid.faces) {
    const double s = 320.0 / std::max(f.bounds.width, f.bounds.height);
    const int tw = std::max(16, static_cast<int>(std::lround(f.bounds.width * s)));
    const int th = std::max(16, static_cast<int>(std::lround(f.bounds.height * s)));
    const cv::Mat tex = print == Print::dots ? dots_print(rng, tw, th, light_factor(light, f.normal, rng), f)
                                             : make_print(print, rng, tw, th, light_factor(light, f.normal, rng), f.pips);
    for (const Piece& p : f.pieces) {
      const int x0 = static_cast<int>(std::lround((p.uv.x - f.bounds.x) / f.bounds.width * tw));
      const int x1 = static_cast<int>(std::lround((p.uv.x + p.uv.width - f.bounds.x) / f.bounds.width * tw));
      const int y0 = static_cast<int>(std::lround((p.uv.y - f.bounds.y) / f.bounds.height * th));
      const int y1 = static_cast<int>(std::lround((p.uv.y + p.uv.height - f.bounds.y) / f.bounds.height * th));
      const cv::Rect r(std::clamp(x0, 0, tw - 1), std::clamp(y0, 0, th - 1), 1, 1);
      const cv::Rect crop(r.x, r.y, std::max(1, std::min(x1, tw) - r.x), std::max(1, std::min(y1, th) - r.y));
      out.push_back({p.corners, renderer.add_texture(tex(crop).clone())});
    }
  }
  return out;
}

// ---- Camera paths ----

struct Path {
  std::string name;
  Vec3 centre;
  double az0 = 0, az_rate = 0, el0 = 0, el_rate = 0, d0 = 0, d_rate = 0, roll0 = 0, roll_rate = 0;
  double min_distance = 0;
  int frames = 40;
  // pan_*: the pan's amplitude (radians) and axis; fast: the shake.
  double pan = 0;
  int pan_axis = 0;  // 0: about the camera's y (left/right), 1: about its x (top/bottom)
  // fast: a swing of the camera, out by `swing` radians and back over [swing_t0, swing_t0 +
  // swing_frames] (sin^2), about an axis in the image plane at swing_dir.
  double swing = 0, swing_t0 = 0, swing_frames = 10, swing_dir = 0;

  // The pan's profile: out over the first 35 % of the frames, held to 50 %, back by 85 %.
  double profile(double t) const {
    const double u = t / std::max(1, frames - 1);
    auto smooth = [](double x) { x = std::clamp(x, 0.0, 1.0); return x * x * (3 - 2 * x); };
    if (u < 0.35) return smooth(u / 0.35);
    if (u < 0.5) return 1;
    return 1 - smooth((u - 0.5) / 0.35);
  }
  Pose at(double t) const {
    const double az = az0 + az_rate * t;
    const double el = std::clamp(el0 + el_rate * t, deg(12), deg(72));
    const double d = std::max(min_distance, d0 * (1 + d_rate * t / std::max(1, frames)));
    const Vec3 eye = centre + d * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    Pose p = Pose(rotation_from_rodrigues(Vec3(0, 0, roll0 + roll_rate * t)), Vec3::Zero()) *
             synthetic::look_at(eye, centre);
    if (pan != 0) {
      const double a = pan * profile(t);
      const Vec3 axis = pan_axis == 0 ? Vec3(0, a, 0) : Vec3(a, 0, 0);
      p = Pose(rotation_from_rodrigues(axis), Vec3::Zero()) * p;
    }
    if (swing != 0 && t > swing_t0 && t < swing_t0 + swing_frames) {
      const double s = std::sin(kPi * (t - swing_t0) / swing_frames), a = swing * s * s;
      p = Pose(rotation_from_rodrigues(a * Vec3(std::cos(swing_dir), std::sin(swing_dir), 0)), Vec3::Zero()) * p;
    }
    return p;
  }
};

// The occluding panel: fronto-parallel at depth z (camera frame), w x h pixels, its centre
// moving across the image in x from x_from to x_to over frames [t0, t1].
struct Panel {
  bool on = false;
  double z = 0, w = 0, h = 0, y = 0, x_from = 0, x_to = 0, t0 = 0, t1 = 0;
  double x(double t) const { return x_from + (x_to - x_from) * std::clamp((t - t0) / (t1 - t0), 0.0, 1.0); }
  cv::Rect2d rect(double t) const { return on ? cv::Rect2d(x(t) - w / 2, y - h / 2, w, h) : cv::Rect2d(); }
};

void bounds_of(const std::vector<Vec3>& pts, Vec3* lo, Vec3* hi) {
  *lo = Vec3::Constant(1e9);
  *hi = Vec3::Constant(-1e9);
  for (const Vec3& p : pts) {
    *lo = lo->cwiseMin(p);
    *hi = hi->cwiseMax(p);
  }
}

// Whether each model face is turned to the camera (its outward normal against the line of sight).
std::vector<bool> front_faces(const detect::TargetModel& model, const Pose& pose) {
  std::vector<bool> front;
  for (const auto& f : model.faces) {
    Vec3 n = Vec3::Zero();
    for (size_t k = 0; k < f.size(); ++k)
      n += model.points[static_cast<size_t>(f[k])].cross(model.points[static_cast<size_t>(f[(k + 1) % f.size()])]);
    const Vec3 p = pose * model.points[static_cast<size_t>(f[0])];
    front.push_back((pose.rotation * n).dot(p) < 0);
  }
  return front;
}

}  // namespace

std::vector<std::string> background_photo_paths() { return photos().paths; }

std::string background_photos_status() {
  if (!photos().images.empty()) return "";
  return "no background photo found (looked for /usr/share/visp-images-data/ViSP-images/Klimt/"
         "Klimt.png, /usr/share/visp-images-data/ViSP-images/Solvay/*.png, "
         "/usr/share/doc/opencv-doc/examples/data/*.jpg, " +
         std::string(ARTRACK_DATA_DIR) + "/opencv_left/*.jpg)";
}

namespace {
// The segment from `eye` to `p` passes through the box [lo, hi] before reaching p (a point on the
// box's surface, the object standing on a plate, is not hidden by it).
bool blocked(const Vec3& eye, const Vec3& p, const Vec3& lo, const Vec3& hi) {
  double t0 = 0, t1 = 1;
  for (int i = 0; i < 3; ++i) {
    const double d = p[i] - eye[i];
    if (std::abs(d) < 1e-15) {
      if (eye[i] < lo[i] || eye[i] > hi[i]) return false;
      continue;
    }
    double ta = (lo[i] - eye[i]) / d, tb = (hi[i] - eye[i]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return t0 < 0.995;
}
}  // namespace

double outline_in_view(const detect::TargetModel& model, const Camera& camera, cv::Size size,
                       const Pose& pose, const cv::Rect2d& panel, double* hidden,
                       const std::vector<std::array<Vec3, 2>>& boxes) {
  const Vec3 eye = -(pose.rotation.transpose() * pose.translation);  // the camera, object frame
  const std::vector<bool> front = front_faces(model, pose);
  std::map<std::pair<int, int>, std::vector<int>> edge_faces;
  for (size_t f = 0; f < model.faces.size(); ++f) {
    const auto& face = model.faces[f];
    for (size_t k = 0; k < face.size(); ++k) {
      const int a = face[k], b = face[(k + 1) % face.size()];
      edge_faces[{std::min(a, b), std::max(a, b)}].push_back(static_cast<int>(f));
    }
  }
  constexpr double kNear = 0.01;
  constexpr int kSamples = 64;
  double total = 0, inside = 0, behind = 0;
  for (const auto& [edge, faces] : edge_faces) {
    const bool outline = faces.size() == 1 ? front[static_cast<size_t>(faces[0])]
                         : faces.size() == 2 ? front[static_cast<size_t>(faces[0])] != front[static_cast<size_t>(faces[1])]
                                             : false;
    if (!outline) continue;
    Vec3 a = pose * model.points[static_cast<size_t>(edge.first)];
    Vec3 b = pose * model.points[static_cast<size_t>(edge.second)];
    if (a.z() < kNear && b.z() < kNear) continue;
    if (a.z() < kNear) a = a + (b - a) * ((kNear - a.z()) / (b.z() - a.z()));
    if (b.z() < kNear) b = b + (a - b) * ((kNear - b.z()) / (a.z() - b.z()));
    Vec2 prev = camera.project(a);
    for (int k = 1; k <= kSamples; ++k) {
      const Vec2 px = camera.project(a + (b - a) * (static_cast<double>(k) / kSamples));
      const double len = (px - prev).norm();
      const Vec2 mid = 0.5 * (px + prev);
      prev = px;
      total += len;
      if (mid.x() < 0 || mid.y() < 0 || mid.x() >= size.width || mid.y() >= size.height) continue;
      bool covered = panel.area() > 0 && panel.contains(cv::Point2d(mid.x(), mid.y()));
      if (!covered && !boxes.empty()) {
        const Vec3 q = pose.rotation.transpose() *
                       (a + (b - a) * ((k - 0.5) / kSamples) - pose.translation);  // object frame
        for (const auto& box : boxes) covered = covered || blocked(eye, q, box[0], box[1]);
      }
      if (covered)
        behind += len;
      else
        inside += len;
    }
  }
  if (hidden) *hidden = total > 0 ? behind / total : 0;
  return total > 0 ? inside / total : 0;
}

Pose perturbed_first_pose(const GeneratedSequence& s) {
  // rendered_objects' perturbation (2 degrees, 4 mm for an 8 cm cube 0.5 m away at f = 600),
  // turned about the object's centre and its shift scaled with the centre's depth from 0.5 m
  // and with 600 / f: the same few pixels for a 3 cm die at 0.25 m and a house at 1 m.
  const Pose& t = s.truth.at(0);
  Vec3 lo, hi;
  bounds_of(s.model.points, &lo, &hi);
  const Vec3 c = 0.5 * (lo + hi);
  const double depth = (t * c).z();
  const Mat3 r = rotation_from_rodrigues(Vec3(0.02, -0.025, 0.01)) * t.rotation;
  return Pose(r, t.rotation * c + t.translation - r * c +
                     (depth / 0.5) * (600 / s.camera.fx) * Vec3(0.003, -0.002, 0.002));
}

double visible_corner_error_px(const GeneratedSequence& s, int frame, const Pose& pose,
                               bool up_to_symmetry) {
  const Pose& truth = s.truth.at(static_cast<size_t>(frame));
  const auto& pts = s.model.points;
  const std::vector<bool> front = front_faces(s.model, truth);
  std::vector<bool> on_front(pts.size(), false);
  for (size_t f = 0; f < s.model.faces.size(); ++f)
    if (front[f])
      for (int i : s.model.faces[f]) on_front[static_cast<size_t>(i)] = true;
  std::vector<Vec3> visible, in_image;
  for (size_t i = 0; i < pts.size(); ++i) {
    const Vec3 q = truth * pts[i];
    const Vec2 px = s.camera.project(q);
    if (q.z() > 0.01 && px.x() >= 0 && px.y() >= 0 && px.x() < s.size.width && px.y() < s.size.height) {
      in_image.push_back(pts[i]);
      if (on_front[i]) visible.push_back(pts[i]);
    }
  }
  const std::vector<Vec3>& scored = !visible.empty() ? visible : !in_image.empty() ? in_image : pts;
  return mean_corner_distance_px(s.camera, truth, pose, scored, pts, up_to_symmetry);
}

bool draws_dot_target(std::uint32_t seed) {
  std::seed_seq own{seed, 22u};
  Rng rng(own);
  return pick(rng, 9) < 4;  // 4 dot targets among the library's 9 kinds
}

// Long (about 290 lines): one sequence's draws, in their order; split, the order that keeps a
// seed's sequence from one version to the next would be spread over functions.
GeneratedSequence generate_sequence(std::uint32_t seed, int frames, bool draw_frames, Library library) {
  GeneratedSequence seq;
  seq.seed = seed;
  frames = std::max(1, frames);
  // A dot target's draws come from a stream of their own, so that no edge object's changes.
  const bool dots = library == Library::dots || (library == Library::all && draws_dot_target(seed));
  Rng rng(seed);
  if (dots) {
    std::seed_seq own{seed, 0xd075u};
    rng.seed(own);
  }

  // The camera.
  const double f = uni(rng, 600, 800);
  seq.camera.fx = seq.camera.fy = f;
  seq.camera.cx = 319.5 + uni(rng, -8, 8);
  seq.camera.cy = 239.5 + uni(rng, -6, 6);

  // The object.
  const int kind = dots ? -1 : pick(rng, 5);
  Solid solid;
  if (dots) {
    static constexpr DotTarget kDotTargets[4] = {DotTarget::plate4, DotTarget::plate5,
                                                 DotTarget::constellation, DotTarget::die};
    const DotTarget target = kDotTargets[pick(rng, 4)];
    seq.dots = true;
    seq.dot = dot_model(target);
    solid = dot_solid(seq.dot);
    seq.object = target == DotTarget::die ? "dot_die" : to_string(target);
  } else if (kind == 0) {  // a box of random proportions
    double s[3];
    do {
      for (double& x : s) x = uni(rng, 0.035, 0.15);
    } while (*std::max_element(s, s + 3) > 3.5 * *std::min_element(s, s + 3));
    solid = box_solid("box", -s[0] / 2, s[0] / 2, -s[1] / 2, s[1] / 2, 0, s[2]);
    seq.object = "box";
  } else if (kind == 1) {
    const double L = uni(rng, 0.08, 0.16), P = uni(rng, 0.02, 0.045), Tw = uni(rng, 0.025, 0.5 * L),
                 Th = uni(rng, P + 0.03, P + 0.1), D = uni(rng, 0.015, 0.04);
    solid = l_block_solid(L, P, Tw, Th, D);
    seq.object = "l_block";
  } else if (kind == 2) {
    const double L = uni(rng, 0.09, 0.18), W = uni(rng, 0.06, 0.14), hs = uni(rng, 0.015, 0.04);
    const double a = uni(rng, 0.012, 0.45 * L), b = uni(rng, a + 0.3 * (L - a) , L - 0.012);
    const double d = uni(rng, 0.35, 0.8) * W, ht = uni(rng, 0.03, 0.1);
    solid = house_solid(L, W, hs, a, b, d, ht);
    seq.object = "house";
  } else if (kind == 3) {
    const double s = uni(rng, 0.03, 0.07);
    solid = box_solid("die", -s / 2, s / 2, -s / 2, s / 2, 0, s, {true, true, true, true, true, true}, true);
    seq.object = "die";
  } else {
    double s[3];
    do {
      for (double& x : s) x = uni(rng, 0.04, 0.14);
    } while (*std::max_element(s, s + 3) > 3 * *std::min_element(s, s + 3));
    // No bottom; maybe no back (+y), maybe no left (-x) either.
    const int open = pick(rng, 3);
    solid = box_solid("open_box", -s[0] / 2, s[0] / 2, -s[1] / 2, s[1] / 2, 0, s[2],
                      {false, true, true, open < 1, true, open < 2});
    seq.object = "open_box";
  }
  seq.model = dots ? dot_tracking(seq.dot, 0).model : solid.model;
  const Print print = dots ? Print::dots : kind == 3 ? Print::pips : static_cast<Print>(pick(rng, 5));
  seq.print = print_name(print);
  const Lighting light = draw_lighting(rng);
  seq.light = light.name;

  Vec3 lo, hi;
  bounds_of(seq.model.points, &lo, &hi);
  const Vec3 centre = 0.5 * (lo + hi);
  const double radius = 0.5 * (hi - lo).norm();

  // The distractor.
  const int distractor = pick(rng, 5);  // 0, 1, 2: none; 3: a second box; 4: a plate
  Solid extra;
  Print extra_print = print;
  std::vector<Spot> spots;  // a dot target's distractor
  if (dots) {
    if (distractor >= 3) spots = draw_spots(rng, 1 + pick(rng, 100), seq.size);
    seq.distractor = spots.empty() ? "none" : "spots";
  } else if (distractor == 3) {
    const Vec3 ext = hi - lo;
    const double sx = ext.x() * uni(rng, 0.6, 1.1), sy = ext.y() * uni(rng, 0.6, 1.1),
                 sz = ext.z() * uni(rng, 0.6, 1.1);
    const double phi = uni(rng, 0, 2 * kPi);
    const double gap = 0.5 * std::hypot(ext.x(), ext.y()) + 0.5 * std::hypot(sx, sy) + uni(rng, 0.01, 0.04);
    const double cx = centre.x() + gap * std::cos(phi), cy = centre.y() + gap * std::sin(phi);
    extra = box_solid("second_box", cx - sx / 2, cx + sx / 2, cy - sy / 2, cy + sy / 2, 0, sz);
    extra_print = print == Print::pips ? Print::pips : static_cast<Print>(pick(rng, 2) ? static_cast<int>(print) : pick(rng, 5));
    seq.distractor = "second_box";
  } else if (distractor == 4) {
    const double m = uni(rng, 0.005, 0.015), t = uni(rng, 0.005, 0.012);
    extra = box_solid("plate", lo.x() - m, hi.x() + m, lo.y() - m, hi.y() + m, -t, 0);
    extra_print = Print::plain;
    seq.distractor = "plate";
  } else {
    seq.distractor = "none";
  }

  // The path.
  Path path;
  path.frames = frames;
  path.centre = centre;
  const double rpx = uni(rng, 55, 120);  // the object's radius in the image, pixels
  path.d0 = f * radius / rpx;
  path.min_distance = 2.5 * radius;
  path.az0 = uni(rng, 0, 2 * kPi);
  path.el0 = deg(uni(rng, 20, 60));
  path.roll0 = deg(uni(rng, -20, 20));
  path.roll_rate = deg(uni(rng, -0.5, 0.5));
  path.el_rate = deg(uni(rng, -0.3, 0.3));
  path.d_rate = uni(rng, -0.25, 0.25);
  const int kind_of_path = pick(rng, 7);
  Panel panel;
  double exposure = 0;  // motion blur: the share of the frame interval the shutter is open
  if (kind_of_path == 0) {
    path.name = "orbit";
    path.az_rate = deg(uni(rng, 0.5, 1.5)) * (pick(rng, 2) ? 1 : -1);
  } else if (kind_of_path <= 4) {
    static const char* names[4] = {"pan_left", "pan_right", "pan_top", "pan_bottom"};
    const int border = kind_of_path - 1;
    path.name = names[border];
    path.az_rate = deg(uni(rng, 0.2, 0.7)) * (pick(rng, 2) ? 1 : -1);
    // To the border, then beyond it by s object radii: from partly (s < 0: the centre stays
    // inside) to wholly out (s > 1).
    const double to_border = border == 0   ? std::atan(seq.camera.cx / f)
                             : border == 1 ? std::atan((640 - seq.camera.cx) / f)
                             : border == 2 ? std::atan(seq.camera.cy / f)
                                           : std::atan((480 - seq.camera.cy) / f);
    const double a = to_border + uni(rng, -0.5, 1.8) * std::atan(rpx / f);
    path.pan_axis = border < 2 ? 0 : 1;
    // About y, +: the object moves right; about x, +: it moves up.
    path.pan = border == 0 ? -a : border == 1 ? a : border == 2 ? a : -a;
  } else if (kind_of_path == 5) {
    path.name = "fast";
    // An orbit, and in it a swing out and back: peak speeds of 1-4 degrees a frame (12-50 px at
    // f = 700), blurred over half to all of the frame interval.
    path.az_rate = deg(uni(rng, 0.5, 1.5)) * (pick(rng, 2) ? 1 : -1);
    path.swing = deg(uni(rng, 4, 10));
    path.swing_frames = uni(rng, 8, 14);
    path.swing_t0 = uni(rng, 0.2, 0.45) * frames;
    path.swing_dir = uni(rng, 0, 2 * kPi);
    exposure = uni(rng, 0.5, 1.0);
  } else {
    path.name = "occluder";
    path.az_rate = deg(uni(rng, 0.3, 1.0)) * (pick(rng, 2) ? 1 : -1);
    panel.on = true;
    panel.z = path.d0 * uni(rng, 0.35, 0.6);
    panel.h = uni(rng, 0.6, 1.3) * 480;
    panel.y = uni(rng, 0.3, 0.7) * 480;
    panel.w = 2 * rpx * uni(rng, 0.6, 1.5);
    const bool rightwards = pick(rng, 2);
    const double a = -panel.w / 2 - 20, b = 640 + panel.w / 2 + 20;
    panel.x_from = rightwards ? a : b;
    panel.x_to = rightwards ? b : a;
    panel.t0 = 0.15 * frames;
    panel.t1 = 0.8 * frames;
  }
  seq.path = path.name;

  // The lens and the sensor.
  const double lens_sigma = uni(rng, 0.6, 1.0), noise_sigma = uni(rng, 0.8, 2.5);
  cv::RNG noise_rng(static_cast<std::uint64_t>(rng()) << 32 | rng());

  // The background.
  cv::Mat background = photo_crop(rng, 640, 480, 1.6, &seq.background);
  paint_spots(background, spots);  // lamps and reflections behind the target

  // The distractor, as a box that may stand between the camera and the object's outline.
  std::vector<std::array<Vec3, 2>> blockers;
  if (!extra.model.points.empty()) {
    Vec3 elo, ehi;
    bounds_of(extra.model.points, &elo, &ehi);
    blockers.push_back({elo, ehi});
  }
  for (int k = 0; k < frames && dots; ++k) {
    // A dot target: the share of the dots it shows (dots_shown) that are resolved and not
    // behind the panel.
    seq.truth.push_back(path.at(k));
    const DotsShown shown = dots_shown(seq.dot, seq.camera, seq.size, seq.truth.back());
    const cv::Rect2d covering = panel.rect(k);
    int clear = 0, behind = 0;
    for (size_t j = 0; j < shown.scored.size(); ++j) {
      if (!shown.resolved[j]) continue;
      const Vec2 px = seq.camera.project(seq.truth.back() * seq.dot.points[static_cast<size_t>(shown.scored[j])]);
      (covering.area() > 0 && covering.contains(cv::Point2d(px.x(), px.y())) ? behind : clear) += 1;
    }
    const double n = std::max<double>(1, static_cast<double>(shown.scored.size()));
    seq.in_view.push_back(shown.scored.empty() || !shown.all_in_view ? std::min(clear / n, 0.99) : clear / n);
    seq.hidden.push_back(behind / n);
    seq.occluded.push_back(behind / n >= 0.25);
    seq.scored.push_back(shown.scored);
  }
  for (int k = 0; k < frames && !dots; ++k) {
    seq.truth.push_back(path.at(k));
    double hidden = 0;
    seq.in_view.push_back(
        outline_in_view(seq.model, seq.camera, seq.size, seq.truth.back(), panel.rect(k), &hidden, blockers));
    seq.hidden.push_back(hidden);
    seq.occluded.push_back(hidden >= 0.25);
  }

  if (!draw_frames) return seq;
  std::string error;
  auto context = render::create_osmesa_context(640, 480, &error);
  if (!context) return seq;
  render::Renderer renderer(*context, seq.camera);
  const std::vector<Drawn> object = upload(solid, print, light, rng, renderer);
  const std::vector<Drawn> others = upload(extra, extra_print, light, rng, renderer);
  // The constellation's light sources: each a disc facing the camera (dot_scenes draws them so),
  // a quad turned to the camera every frame with a disc of premultiplied alpha, unlit.
  int light_texture = -1;
  double light_half = 0;
  if (dots && seq.dot.target == DotTarget::constellation) {
    constexpr int kTex = 64;
    constexpr double kDisc = 30;  // the disc's radius in texels
    cv::Mat alpha(kTex * 4, kTex * 4, CV_8U, cv::Scalar(0));  // supersampled 4 x
    cv::circle(alpha, cv::Point(2 * kTex * 16 - 8, 2 * kTex * 16 - 8), static_cast<int>(kDisc * 4 * 16),
               cv::Scalar(255), cv::FILLED, cv::LINE_AA, 4);
    cv::resize(alpha, alpha, cv::Size(kTex, kTex), 0, 0, cv::INTER_AREA);
    const double level = uni(rng, 215, 250) / 255.0;
    cv::Mat bgra(kTex, kTex, CV_8UC4);
    for (int y = 0; y < kTex; ++y)
      for (int x = 0; x < kTex; ++x) {
        const double a = alpha.at<std::uint8_t>(y, x);
        const auto c = static_cast<std::uint8_t>(std::lround(a * level));
        bgra.at<cv::Vec4b>(y, x) = cv::Vec4b(c, c, c, static_cast<std::uint8_t>(a));
      }
    light_texture = renderer.add_texture(bgra);
    light_half = seq.dot.dot_radius * (kTex / 2.0) / kDisc;
  }
  int panel_texture = -1;
  if (panel.on) {
    const int pw = 256, ph = std::max(16, static_cast<int>(256 * panel.h / panel.w));
    cv::Mat tex = pick(rng, 2) ? photo_crop(rng, pw, ph, 2.0)
                               : cv::Mat(ph, pw, CV_8UC3, cv::Scalar::all(uni(rng, 60, 200)));
    panel_texture = renderer.add_texture(tex);
  }
  auto draw = [&](double t, cv::Mat* out) {
    const Pose pose = path.at(t);
    renderer.begin_frame();
    for (const Drawn& d : object) renderer.draw_textured_quad(pose, d.corners, d.texture, 1.0f);
    for (const Drawn& d : others) renderer.draw_textured_quad(pose, d.corners, d.texture, 1.0f);
    if (light_texture >= 0) {
      const Vec3 u = light_half * pose.rotation.transpose().col(0), v = light_half * pose.rotation.transpose().col(1);
      for (const Vec3& p : seq.dot.points)
        renderer.draw_textured_quad(pose, {p - u - v, p + u - v, p + u + v, p - u + v}, light_texture, 1.0f);
    }
    if (panel.on) {
      const cv::Rect2d r = panel.rect(t);
      auto back = [&](double x, double y) {
        return Vec3((x - seq.camera.cx) / f * panel.z, (y - seq.camera.cy) / f * panel.z, panel.z);
      };
      renderer.draw_textured_quad(Pose{}, {back(r.x, r.y), back(r.x + r.width, r.y),
                                           back(r.x + r.width, r.y + r.height), back(r.x, r.y + r.height)},
                                  panel_texture, 1.0f);
    }
    *out = background.clone();
    render::composite(*out, renderer.finish());
  };
  constexpr int kSubframes = 7;
  for (int k = 0; k < frames; ++k) {
    cv::Mat frame;
    if (exposure > 0) {  // the shutter open over k -+ exposure / 2: blur along the motion
      cv::Mat sum(480, 640, CV_32FC3, cv::Scalar::all(0)), sub;
      for (int j = 0; j < kSubframes; ++j) {
        draw(k + exposure * (static_cast<double>(j) / (kSubframes - 1) - 0.5), &sub);
        cv::accumulate(sub, sum);
      }
      sum.convertTo(frame, CV_8UC3, 1.0 / kSubframes);
    } else {
      draw(k, &frame);
    }
    cv::Mat gray, noisy;
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    cv::GaussianBlur(gray, gray, cv::Size(0, 0), lens_sigma);  // a lens
    cv::Mat noise(gray.size(), CV_32F);
    noise_rng.fill(noise, cv::RNG::NORMAL, 0, noise_sigma);
    gray.convertTo(noisy, CV_32F);
    noisy += noise;
    noisy.convertTo(gray, CV_8U);
    seq.gray.push_back(gray);
  }
  return seq;
}

std::vector<bool> faces_seen(const GeneratedSequence& s, const Pose& pose) {
  std::vector<bool> seen;
  for (const auto& face : s.model.faces) {
    const Vec3 n = pose.rotation * detect::newell_normal(s.model.points, face).normalized();
    const Vec3 a = pose * s.model.points[static_cast<size_t>(face[0])];
    seen.push_back(-n.dot(a.normalized()) > std::cos(65 * M_PI / 180));
  }
  return seen;
}

std::vector<Vec3> face_normals(const GeneratedSequence& s) {
  std::vector<Vec3> out;
  for (const auto& face : s.model.faces) out.push_back(detect::newell_normal(s.model.points, face).normalized());
  return out;
}

}  // namespace artrack::testing
