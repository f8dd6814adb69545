#include "artrack/detect/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "artrack/core/pose.hpp"
#include "artrack/detect/input_file.hpp"

namespace artrack::detect {

namespace {

namespace fs = std::filesystem;

constexpr size_t kMaxModelFileBytes = size_t{64} << 20;

struct ModelError {
  std::string text;  // "file:line: reason"
};

// Where each face came from, for messages.
struct FaceSource {
  std::string file;
  int line = 0;
  int index = 0;  // the face's index in its own file
};

struct Builder {
  ModelFile model;
  std::vector<FaceSource> sources;
};

[[noreturn]] void fail(const std::string& file, int line, const std::string& why) {
  throw ModelError{file + ":" + std::to_string(line) + ": " + why};
}

struct Token {
  std::string text;
  int line = 0;
};

// A .cao file's words with their line numbers, comments removed; `load(...)` lines apart.
struct CaoText {
  std::vector<Token> tokens;
  std::vector<std::pair<std::string, int>> loads;  // the text inside load( ... ), its line
};

// A model file's text, read only when it is a regular file (a FIFO would block) of a sane size.
std::istringstream read_text(const std::string& path) {
  std::string bytes, why;
  if (!read_regular_file(path, kMaxModelFileBytes, &bytes, &why)) fail(path, 0, why);
  return std::istringstream(std::move(bytes));
}

CaoText read_cao(const std::string& path) {
  std::istringstream in = read_text(path);
  CaoText out;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    const auto start = line.find_first_not_of(" \t\r");
    if (start == std::string::npos) continue;
    if (line.compare(start, 5, "load(") == 0) {
      const auto close = line.rfind(')');
      if (close == std::string::npos || close < start + 5) fail(path, number, "load( without )");
      out.loads.emplace_back(line.substr(start + 5, close - start - 5), number);
      continue;
    }
    std::istringstream words(line);
    std::string w;
    while (words >> w) out.tokens.push_back({w, number});
  }
  return out;
}

struct Cursor {
  const std::vector<Token>& tokens;
  const std::string& file;
  size_t at = 0;
  bool done() const { return at >= tokens.size(); }
  int line() const { return done() ? (tokens.empty() ? 0 : tokens.back().line) : tokens[at].line; }
  const Token& next(const char* what) {
    if (done()) fail(file, line(), std::string("ends where ") + what + " was expected");
    return tokens[at++];
  }
  double number(const char* what) {
    const Token& t = next(what);
    try {
      size_t used = 0;
      const double v = std::stod(t.text, &used);
      if (used == t.text.size() && std::isfinite(v)) return v;
    } catch (const std::exception&) {
    }
    fail(file, t.line, std::string(what) + ": '" + t.text + "' is not a number");
  }
  long count(const char* what) {
    const Token& t = next(what);
    if (t.text.empty() || t.text.find_first_not_of("0123456789") != std::string::npos ||
        t.text.size() > 7)
      fail(file, t.line, std::string(what) + ": '" + t.text + "' is not a count");
    const long n = std::stol(t.text);
    if (static_cast<size_t>(n) > kMaxModelElements)
      fail(file, t.line, std::string(what) + ": more than 100000");
    return n;
  }
  // Skips `key=value` words left on the line of the entry just read (ViSP's name=, useLod=).
  void skip_parameters(int entry_line) {
    while (!done() && tokens[at].line == entry_line &&
           tokens[at].text.find('=') != std::string::npos)
      ++at;
  }
};

// "t=[x,y,z]" / "tu=[a,b,c]" of a load( ) line: the included model's placement (tu: the
// rotation as axis times angle, ViSP's theta-u, radians).
Pose load_placement(const std::string& args, const std::string& file, int line) {
  Pose pose;
  for (const char* key : {"t", "tu"}) {
    const std::string tag = std::string(key) + "=[";  // "t=[" is no part of "tu=["
    const auto at = args.find(tag);
    if (at == std::string::npos) continue;
    const auto close = args.find(']', at);
    if (close == std::string::npos) fail(file, line, std::string(key) + "=[ without ]");
    std::string inside = args.substr(at + tag.size(), close - at - tag.size());
    std::replace(inside.begin(), inside.end(), ',', ' ');
    std::istringstream in(inside);
    Vec3 v;
    if (!(in >> v.x() >> v.y() >> v.z()) || !v.allFinite())
      fail(file, line, std::string(key) + "= needs three numbers");
    if (std::string(key) == "t")
      pose.translation = v;
    else
      pose.rotation = rotation_from_rodrigues(v);
  }
  return pose;
}

void read_cao_sections(const CaoText& text, const std::string& path, Builder& b);

// Every .cao file is read and expanded once, in its own frame, however often it is included:
// a copy is its expanded model placed (a diamond of 8 files each including the next 10 times
// was loaded 10^8 times before). The limits are checked while expanding, after each copy.
struct CaoLoader {
  size_t max_points = kMaxModelElements;
  std::map<std::string, Builder> expanded;  // canonical path -> the file with its includes
  std::vector<std::string> stack;           // the includes being expanded, for cycles
  std::vector<std::string> files;           // every file read, once each, in reading order
};

// Fails unless a model of b's elements plus `extra`'s stays within the limits.
void check_size(const Builder& b, const Builder* extra, size_t max_points,
                const std::string& file, int line) {
  const auto sum = [&](auto member) {
    return (b.model.*member).size() + (extra ? (extra->model.*member).size() : 0);
  };
  if (sum(&ModelFile::points) > max_points)
    fail(file, line, "the model holds more than " + std::to_string(max_points) +
                         " points with its load( ) includes");
  if (sum(&ModelFile::faces) > kMaxModelElements || sum(&ModelFile::lines) > kMaxModelElements)
    fail(file, line, "the model holds more than 100000 faces or lines with its load( ) includes");
}

// Appends `part` placed by `placement` to `b`, its indices shifted past b's points.
void append_placed(const Builder& part, const Pose& placement, Builder& b) {
  const int base = static_cast<int>(b.model.points.size());
  for (const Vec3& p : part.model.points) b.model.points.push_back(placement * p);
  for (auto face : part.model.faces) {
    for (int& k : face) k += base;
    b.model.faces.push_back(std::move(face));
  }
  for (const auto& l : part.model.lines) b.model.lines.push_back({l[0] + base, l[1] + base});
  b.sources.insert(b.sources.end(), part.sources.begin(), part.sources.end());
}

const Builder& load_cao(const std::string& path, CaoLoader& loader) {
  const std::string canonical = fs::weakly_canonical(path).string();
  if (std::find(loader.stack.begin(), loader.stack.end(), canonical) != loader.stack.end())
    fail(path, 0, "load( ) cycle: this file includes itself");
  if (const auto it = loader.expanded.find(canonical); it != loader.expanded.end())
    return it->second;
  if (loader.stack.size() >= 8) fail(path, 0, "load( ) nested more than 8 deep");
  loader.stack.push_back(canonical);
  loader.files.push_back(path);
  const CaoText text = read_cao(path);
  Builder b;
  for (const auto& [args, line] : text.loads) {
    const auto q1 = args.find('"'), q2 = args.find('"', q1 + 1);
    if (q1 == std::string::npos || q2 == std::string::npos)
      fail(path, line, "load( ) needs a quoted file name");
    const fs::path inner = fs::path(path).parent_path() / args.substr(q1 + 1, q2 - q1 - 1);
    std::error_code ec;
    if (!fs::is_regular_file(inner, ec))
      fail(path, line, "load( ): no such file (or not a regular file) " + inner.string());
    const Pose placement = load_placement(args.substr(q2 + 1), path, line);
    const Builder& part = load_cao(inner.string(), loader);
    check_size(b, &part, loader.max_points, path, line);  // before the copy is made
    append_placed(part, placement, b);
  }
  read_cao_sections(text, path, b);
  check_size(b, nullptr, loader.max_points, path, 0);
  loader.stack.pop_back();
  return loader.expanded.emplace(canonical, std::move(b)).first->second;
}

// The sections after the includes: V1, points, lines, faces, then cylinders and circles.
// A file may end after any section's entries (older files stop before the cylinders).
void read_cao_sections(const CaoText& text, const std::string& path, Builder& b) {
  Cursor c{text.tokens, path};
  if (c.done()) return;  // a file of load( ) lines only
  const Token& version = c.next("V1");
  if (version.text != "V1") fail(path, version.line, "a .cao model starts with V1");
  const int base = static_cast<int>(b.model.points.size());
  const long n_points = c.count("the number of points");
  for (long i = 0; i < n_points; ++i) {
    Vec3 p;
    p.x() = c.number("a point's x");
    p.y() = c.number("a point's y");
    p.z() = c.number("a point's z");
    b.model.points.push_back(p);
  }
  auto index = [&](int line) {
    const long k = c.count("a point index");
    if (k >= n_points)
      fail(path, line, "point index " + std::to_string(k) + " out of range (" +
                           std::to_string(n_points) + " points)");
    return base + static_cast<int>(k);
  };
  if (c.done()) return;
  const long n_lines = c.count("the number of 3D lines");
  for (long i = 0; i < n_lines; ++i) {
    const int line = c.line();
    const int a = index(line), d = index(line);
    c.skip_parameters(line);
    if (a == d) fail(path, line, "line " + std::to_string(i) + ": needs two different points");
    b.model.lines.push_back({a, d});
  }
  if (c.done()) return;
  const long n_line_faces = c.count("the number of faces from lines");
  if (n_line_faces > 0)
    fail(path, c.line(), "faces from lines are not supported: give the faces by their points");
  if (c.done()) return;
  const long n_faces = c.count("the number of faces from points");
  for (long f = 0; f < n_faces; ++f) {
    const int line = c.line();
    const long n = c.count("a face's number of points");
    if (n > static_cast<long>(kMaxFacePoints))
      fail(path, line, "face " + std::to_string(f) + ": more than " +
                           std::to_string(kMaxFacePoints) + " points");
    std::vector<int> face;
    for (long k = 0; k < n; ++k) face.push_back(index(line));
    c.skip_parameters(line);
    b.model.faces.push_back(face);
    b.sources.push_back({path, line, static_cast<int>(f)});
  }
  for (const char* what : {"cylinders", "circles"}) {
    if (c.done()) break;
    const int line = c.line();
    if (c.count(what == std::string("cylinders") ? "the number of cylinders"
                                                 : "the number of circles") > 0)
      fail(path, line, std::string(what) + " are not supported (points, lines and faces are)");
  }
  if (!c.done()) fail(path, c.line(), "unexpected '" + c.next("").text + "' after the model");
}

void load_obj(const std::string& path, Builder& b) {
  std::istringstream in = read_text(path);
  std::string line;
  int number = 0;
  auto vertex = [&](const std::string& word) {
    const std::string head = word.substr(0, word.find('/'));
    long k = 0;
    try {
      size_t used = 0;
      k = std::stol(head, &used);
      if (used != head.size()) throw std::invalid_argument(head);
    } catch (const std::exception&) {
      fail(path, number, "'" + word + "' is not a vertex index");
    }
    const long n = static_cast<long>(b.model.points.size());
    const long i = k > 0 ? k - 1 : n + k;  // 1-based; negative counts back from the end
    if (k == 0 || i < 0 || i >= n)
      fail(path, number, "vertex index " + std::to_string(k) + " out of range (" +
                             std::to_string(n) + " vertices so far)");
    return static_cast<int>(i);
  };
  int faces = 0;
  while (std::getline(in, line)) {
    ++number;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::string kind;
    if (!(words >> kind)) continue;
    if (kind == "v") {
      Vec3 p;
      if (!(words >> p.x() >> p.y() >> p.z()) || !p.allFinite())
        fail(path, number, "a vertex needs three finite numbers");
      b.model.points.push_back(p);
    } else if (kind == "f" || kind == "l") {
      std::vector<int> indices;
      std::string w;
      while (words >> w) indices.push_back(vertex(w));
      if (kind == "f") {
        if (indices.size() > kMaxFacePoints)
          fail(path, number, "a face of more than " + std::to_string(kMaxFacePoints) + " points");
        b.model.faces.push_back(indices);
        b.sources.push_back({path, number, faces++});
      } else {
        if (indices.size() < 2) fail(path, number, "a line needs two vertices");
        for (size_t k = 0; k + 1 < indices.size(); ++k)
          if (indices[k] != indices[k + 1]) b.model.lines.push_back({indices[k], indices[k + 1]});
      }
    } else if (kind == "vt" || kind == "vn" || kind == "vp" || kind == "g" || kind == "o" ||
               kind == "s" || kind == "usemtl" || kind == "mtllib") {
      continue;
    } else {
      fail(path, number, "unsupported statement '" + kind + "' (v, f and l are read)");
    }
    if (b.model.points.size() > kMaxModelElements || b.model.faces.size() > kMaxModelElements)
      fail(path, number, "more than 100000 vertices or faces");
  }
}

// The checks of the header comment, face by face, then across faces.
void check(const Builder& b) {
  const auto& pts = b.model.points;
  auto where = [&](size_t f) {
    return b.sources[f].file + ":" + std::to_string(b.sources[f].line) + ": face " +
           std::to_string(b.sources[f].index) + ": ";
  };
  std::map<std::pair<int, int>, size_t> directed;  // edge i -> j, the face that runs it
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : pts) centre += p / static_cast<double>(pts.size());
  for (size_t f = 0; f < b.model.faces.size(); ++f) {
    const auto& face = b.model.faces[f];
    if (face.size() < 3) throw ModelError{where(f) + "needs at least 3 points"};
    if (std::set<int>(face.begin(), face.end()).size() != face.size())
      throw ModelError{where(f) + "repeats a point"};
    const Vec3 normal = newell_normal(pts, face);
    // The face's size: its bounding box's diagonal, linear in its points (the largest
    // distance between two of them, over all pairs, took 24-50 s on a face of 100000
    // points). It is at least that distance and at most sqrt(3) times it, so the planarity
    // tolerance below (1 % of the size) is up to 1.7 % of the largest distance.
    Vec3 c = Vec3::Zero(), low = pts[face[0]], high = pts[face[0]];
    for (int k : face) {
      c += pts[k] / static_cast<double>(face.size());
      low = low.cwiseMin(pts[k]);
      high = high.cwiseMax(pts[k]);
    }
    const double size = (high - low).norm();
    if (!(normal.norm() > 1e-12 * size * size) || !(size > 0))
      throw ModelError{where(f) + "has no area (its points are collinear)"};
    const Vec3 n = normal.normalized();
    for (int m : face) {
      const double off = std::abs(n.dot(pts[m] - c));
      if (off > 0.01 * size)
        throw ModelError{where(f) + "not planar (point " + std::to_string(m) + " is " +
                         std::to_string(off) + " off its plane, more than 1 % of the face)"};
    }
    for (size_t k = 0; k < face.size(); ++k) {
      const std::pair<int, int> e{face[k], face[(k + 1) % face.size()]};
      const auto [it, fresh] = directed.emplace(e, f);
      if (!fresh)
        throw ModelError{where(f) + "runs edge " + std::to_string(e.first) + "-" +
                         std::to_string(e.second) + " the same way as " + where(it->second) +
                         "their windings disagree (one of them is reversed)"};
    }
  }
  // Closed: every edge run once each way. Then the enclosed volume must be positive
  // (divergence theorem over the faces' triangle fans), i.e. the normals point out.
  if (b.model.faces.empty()) return;
  bool closed = true;
  for (const auto& [e, f] : directed) closed = closed && directed.count({e.second, e.first});
  if (!closed) return;
  double volume = 0;
  for (const auto& face : b.model.faces)
    for (size_t k = 1; k + 1 < face.size(); ++k)
      volume += (pts[face[0]] - centre).dot((pts[face[k]] - centre).cross(pts[face[k + 1]] - centre));
  if (volume < 0)
    throw ModelError{b.sources[0].file + ": the faces are wound clockwise seen from outside "
                     "(the model is inside out): list each face's points the other way round"};
}

}  // namespace

Vec3 newell_normal(const std::vector<Vec3>& points, const std::vector<int>& face) {
  Vec3 n = Vec3::Zero();
  for (size_t k = 0; k < face.size(); ++k) {
    const Vec3& a = points[face[k]];
    const Vec3& b = points[face[(k + 1) % face.size()]];
    n += Vec3((a.y() - b.y()) * (a.z() + b.z()), (a.z() - b.z()) * (a.x() + b.x()),
              (a.x() - b.x()) * (a.y() + b.y()));
  }
  return n;
}

std::optional<ModelFile> load_model_file(const std::string& path, std::string* error,
                                         size_t max_points) {
  try {
    std::error_code ec;
    if (!fs::exists(path, ec)) throw ModelError{path + ": no such file"};
    if (!fs::is_regular_file(path, ec))
      throw ModelError{path + ": not a regular file; only files are read"};
    std::string ext = fs::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char ch) { return std::tolower(ch); });
    Builder b;
    std::vector<std::string> files{path};
    if (ext == ".cao") {
      CaoLoader loader;
      loader.max_points = std::min(max_points, kMaxModelElements);
      b = load_cao(path, loader);
      files = std::move(loader.files);
    } else if (ext == ".obj") {
      load_obj(path, b);
      if (b.model.points.size() > max_points)
        throw ModelError{path + ": more than " + std::to_string(max_points) + " points"};
    } else {
      throw ModelError{path + ": a model is a .cao (ViSP) or .obj (Wavefront) file"};
    }
    if (b.model.points.size() < 4) throw ModelError{path + ": a model needs at least 4 points"};
    if (b.model.faces.empty() && b.model.lines.empty())
      throw ModelError{path + ": the model has neither faces nor lines"};
    check(b);
    b.model.files = std::move(files);
    return b.model;
  } catch (const ModelError& e) {
    if (error) *error = e.text;
  } catch (const std::exception& e) {  // filesystem errors
    if (error) *error = path + ": " + e.what();
  }
  return std::nullopt;
}

}  // namespace artrack::detect
