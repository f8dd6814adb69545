#include "pipeline/scene.hpp"

#include "artrack/detect/input_file.hpp"
#include "artrack/core/correspondence.hpp"
#include "artrack/core/symmetry.hpp"
#include "artrack/detect/model_file.hpp"
#include "pipeline/did_you_mean.hpp"

#include <array>
#include <cmath>
#include <filesystem>
#include <limits>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

namespace artrack::app {

namespace {

using nlohmann::json;
namespace fs = std::filesystem;

struct FieldError {
  std::string field, reason;
  bool out_of_memory = false;  // the machine's failure, not the file's
};

// load_scene stopped by its caller (SceneLoad::stop) between two of its steps.
struct Stopped {};

constexpr size_t kMaxSceneFileBytes = size_t{64} << 20;
// At most this many points for one tracked object's model.
constexpr size_t kMaxObjectPoints = 10000;

// Why a target name cannot be written into the text outputs as it is, or "".
std::string name_problem(const std::string& name) {
  for (size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (c < 0x20 || c == 0x7f) return "must not contain control characters (line breaks, NUL)";
    if (c == ',' || c == '"') return "must not contain ',' or '\"' (it is a CSV field)";
    // UTF-8 of U+200E, U+200F, U+202A..U+202E, U+2066..U+2069: text direction controls,
    // which show a log's fields in another order than they are.
    if (c == 0xE2 && i + 2 < name.size()) {
      const unsigned char c1 = static_cast<unsigned char>(name[i + 1]),
                          c2 = static_cast<unsigned char>(name[i + 2]);
      if ((c1 == 0x80 && (c2 == 0x8E || c2 == 0x8F || (c2 >= 0xAA && c2 <= 0xAE))) ||
          (c1 == 0x81 && c2 >= 0xA6 && c2 <= 0xA9))
        return "must not contain text-direction control characters";
    }
  }
  return "";
}

double number(const json& node, const std::string& field) {
  if (!node.is_number()) throw FieldError{field, "must be a number"};
  const double v = node.get<double>();
  if (!std::isfinite(v)) throw FieldError{field, "must be finite"};
  return v;
}

// Lengths and sizes: a scene is at most kMaxSceneExtent units across in any direction
// (1e30 would reach the renderer as infinities).
constexpr double kMaxSceneExtent = 1e6;

double positive(const json& node, const std::string& field) {
  const double v = number(node, field);
  if (!(v > 0)) throw FieldError{field, "must be > 0"};
  if (v > kMaxSceneExtent) throw FieldError{field, "must be at most 1e6"};
  return v;
}

int integer(const json& node, const std::string& field) {
  const double v = number(node, field);
  if (v != std::floor(v) || std::abs(v) > 1e9) throw FieldError{field, "must be an integer"};
  return static_cast<int>(v);
}

// A tag id of the family: 0 .. codes - 1 (tag36h11 has 587 codes).
int tag_id(const json& node, const std::string& family, const std::string& field) {
  const int id = integer(node, field);
  const auto info = detect::family_info(family);
  if (id < 0 || (info && id >= info->codes))
    throw FieldError{field, "must be a " + family + " id, 0.." +
                                std::to_string(info ? info->codes - 1 : 0)};
  return id;
}

Vec3 vec3(const json& node, const std::string& field) {
  if (!node.is_array() || node.size() != 3)
    throw FieldError{field, "must be an array of 3 numbers"};
  const Vec3 v(number(node[0], field + "[0]"), number(node[1], field + "[1]"),
               number(node[2], field + "[2]"));
  if (v.cwiseAbs().maxCoeff() > kMaxSceneExtent)
    throw FieldError{field, "components must be within +-1e6"};
  return v;
}

const json& required(const json& object, const char* key, const std::string& prefix) {
  if (!object.contains(key)) throw FieldError{prefix + "." + key, "is missing"};
  return object.at(key);
}

void check_keys(const json& object, const std::set<std::string>& known, const std::string& prefix) {
  for (const auto& [key, value] : object.items())
    if (!known.count(key))
      throw FieldError{prefix + "." + key,
                       "is not a known field" +
                           did_you_mean(key, {known.begin(), known.end()}, "\"")};
}

// "position" [x y z] and "rotation" (Rodrigues vector, radians), both optional.
Pose placement(const json& node, const std::string& prefix) {
  if (!node.is_object()) throw FieldError{prefix, "must be an object"};
  Pose pose;
  if (node.contains("position")) pose.translation = vec3(node.at("position"), prefix + ".position");
  if (node.contains("rotation"))
    pose.rotation = rotation_from_rodrigues(vec3(node.at("rotation"), prefix + ".rotation"));
  return pose;
}

render::Rgba colour(const json& node, const std::string& field, float alpha) {
  const Vec3 c = vec3(node, field);
  for (int i = 0; i < 3; ++i)
    if (c(i) < 0 || c(i) > 1) throw FieldError{field, "components must be in 0..1"};
  return {static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z()), alpha};
}

std::string family_of(const json& node, const std::string& prefix) {
  if (node.contains("family") && !node.at("family").is_string())
    throw FieldError{prefix + ".family", "must be a string naming a tag family"};
  const std::string family = node.value("family", std::string("tag36h11"));
  std::string why;
  detect::AprilTagOptions probe;
  probe.family = family;
  if (!probe.is_valid(&why)) throw FieldError{prefix + ".family", why};
  return family;
}

void parse_tag(const json& node, const std::string& prefix, detect::TargetModel& t) {
  check_keys(node, {"name", "type", "family", "id", "size"}, prefix);
  t.kind = detect::TargetModel::Kind::tags;
  t.family = family_of(node, prefix);
  t.tags.push_back({tag_id(required(node, "id", prefix), t.family, prefix + ".id"),
                    positive(required(node, "size", prefix), prefix + ".size"), Pose()});
}

// tag_board (tags in the board's plane) and tag_object (tags on any face).
void parse_tag_set(const json& node, const std::string& prefix, const std::string& type,
                   detect::TargetModel& t) {
  check_keys(node, {"name", "type", "family", "tags"}, prefix);
  t.kind = detect::TargetModel::Kind::tags;
  t.family = family_of(node, prefix);
  const json& tags = required(node, "tags", prefix);
  if (!tags.is_array() || tags.empty())
    throw FieldError{prefix + ".tags", "must be a non-empty array"};
  std::set<int> ids;
  for (size_t i = 0; i < tags.size(); ++i) {
    const std::string p = prefix + ".tags[" + std::to_string(i) + "]";
    check_keys(tags[i], {"id", "size", "position", "rotation"}, p);
    detect::TagPlacement tag;
    tag.id = tag_id(required(tags[i], "id", p), t.family, p + ".id");
    tag.size = positive(required(tags[i], "size", p), p + ".size");
    tag.target_from_tag = placement(tags[i], p);
    if (type == "tag_board" && tags[i].contains("rotation"))
      throw FieldError{p + ".rotation", "tags of a tag_board lie in its plane (use tag_object)"};
    if (!ids.insert(tag.id).second) throw FieldError{p + ".id", "appears twice"};
    t.tags.push_back(tag);
  }
}

void parse_tag_family(const json& node, const std::string& prefix, detect::TargetModel& t) {
  check_keys(node, {"name", "type", "family", "default_size", "sizes"}, prefix);
  t.kind = detect::TargetModel::Kind::tag_family;
  t.family = family_of(node, prefix);
  t.default_size = positive(required(node, "default_size", prefix), prefix + ".default_size");
  if (node.contains("sizes")) {
    const json& sizes = node.at("sizes");
    if (!sizes.is_object()) throw FieldError{prefix + ".sizes", "must map ids to sizes"};
    for (const auto& [key, value] : sizes.items()) {
      int id = 0;
      try {
        size_t used = 0;
        if (key.empty() || key.find_first_not_of("0123456789") != std::string::npos)
          throw std::invalid_argument(key);
        id = std::stoi(key, &used);
      } catch (const std::exception&) {
        throw FieldError{prefix + ".sizes." + key, "key must be a tag id"};
      }
      tag_id(json(id), t.family, prefix + ".sizes." + key);
      t.sizes[id] = positive(value, prefix + ".sizes." + key);
    }
  }
}

void parse_chessboard(const json& node, const std::string& prefix, detect::TargetModel& t) {
  check_keys(node, {"name", "type", "cols", "rows", "square"}, prefix);
  t.kind = detect::TargetModel::Kind::chessboard;
  t.cols = integer(required(node, "cols", prefix), prefix + ".cols");
  t.rows = integer(required(node, "rows", prefix), prefix + ".rows");
  if (t.cols < 2 || t.rows < 2)
    throw FieldError{prefix + ".cols", "a chessboard needs at least 2x2 inner corners"};
  t.square = positive(required(node, "square", prefix), prefix + ".square");
}

// A corner_object's model: its point detector, and points, faces and lines from a model file
// or written in the scene. The tracking options keep `tr`'s edges default (lines are searched).
void parse_object_model(const json& node, const std::string& prefix, const fs::path& base,
                        detect::TargetModel& t, track::TrackingOptions& tr,
                        std::vector<SceneFile>* files) {
  check_keys(
      node,
      {"name", "type", "points", "faces", "initial_pose", "gate_px", "max_rms_px", "detector",
       "edges", "edge_range_px", "edge_hypotheses", "edge_pose", "use_points", "lines", "face_appear_deg",
       "face_disappear_deg", "model", "acquire", "facing", "point_noise_px", "search_budget_ms", "min_confidence",
       "texture_points", "relocalize", "symmetry"},
      prefix);
  if (node.contains("detector")) {
    const json& d = node.at("detector");
    const std::string detector = d.is_string() ? d.get<std::string>() : "";
    if (detector == "corners")
      t.detector = detect::TargetModel::PointDetector::corners;
    else if (detector == "bright_blobs")
      t.detector = detect::TargetModel::PointDetector::bright_blobs;
    else if (detector == "dark_blobs")
      t.detector = detect::TargetModel::PointDetector::dark_blobs;
    else
      throw FieldError{prefix + ".detector", "must be corners, bright_blobs or dark_blobs"};
  }
  t.kind = detect::TargetModel::Kind::corner_object;
  if (node.contains("model")) {
    // Points, faces (oriented by winding) and lines from a .cao or .obj file.
    const json& m = node.at("model");
    if (!m.is_string() || m.get<std::string>().empty())
      throw FieldError{prefix + ".model", "must be a .cao or .obj file name"};
    for (const char* key : {"points", "faces", "lines"})
      if (node.contains(key))
        throw FieldError{prefix + "." + key, "is given by the model file (remove one of them)"};
    const fs::path file = base / m.get<std::string>();
    std::string why;
    // The point limit is checked while the model's includes are expanded, not after.
    auto loaded = detect::load_model_file(file.string(), &why, kMaxObjectPoints);
    if (!loaded) throw FieldError{prefix + ".model", why};
    for (const std::string& read : loaded->files) files->push_back({prefix + ".model", read});
    t.points = std::move(loaded->points);
    t.faces = std::move(loaded->faces);
    t.lines = std::move(loaded->lines);
    t.faces_wound = true;
    if (!t.lines.empty()) tr.edges = track::TrackingOptions::Edges::all;
  } else {
    const json& points = required(node, "points", prefix);
    if (!points.is_array() || points.size() < 4)
      throw FieldError{prefix + ".points", "must hold at least 4 points"};
    for (size_t i = 0; i < points.size(); ++i)
      t.points.push_back(vec3(points[i], prefix + ".points[" + std::to_string(i) + "]"));
    if (node.contains("lines")) {
      const json& lines = node.at("lines");
      if (!lines.is_array() || lines.empty())
        throw FieldError{prefix + ".lines", "must be an array of [i, j] point-index pairs"};
      for (size_t i = 0; i < lines.size(); ++i) {
        const std::string l = prefix + ".lines[" + std::to_string(i) + "]";
        if (!lines[i].is_array() || lines[i].size() != 2) throw FieldError{l, "must be [i, j]"};
        std::array<int, 2> line{integer(lines[i][0], l), integer(lines[i][1], l)};
        for (int k : line)
          if (k < 0 || k >= static_cast<int>(t.points.size()))
            throw FieldError{l, "index out of range"};
        if (line[0] == line[1]) throw FieldError{l, "needs two different points"};
        t.lines.push_back(line);
      }
      tr.edges = track::TrackingOptions::Edges::all;  // lines are searched; "edges" may override
    }
    static const json kNoFaces = json::array();
    // Faces say which points are seen; a constellation of spots (blobs) may have none, and
    // every spot is then looked for in every frame.
    const bool spots = t.detector != detect::TargetModel::PointDetector::corners;
    const json& faces = t.lines.empty() && !spots
                            ? required(node, "faces", prefix)
                            : (node.contains("faces") ? node.at("faces") : kNoFaces);
    if (!faces.is_array())
      throw FieldError{prefix + ".faces", "must be an array of point-index lists"};
    for (size_t i = 0; i < faces.size(); ++i) {
      const std::string f = prefix + ".faces[" + std::to_string(i) + "]";
      if (!faces[i].is_array() || faces[i].size() < 3)
        throw FieldError{f, "needs at least 3 indices"};
      std::vector<int> face;
      for (const json& k : faces[i]) {
        const int index = integer(k, f);
        if (index < 0 || index >= static_cast<int>(t.points.size()))
          throw FieldError{f, "index out of range"};
        face.push_back(index);
      }
      t.faces.push_back(face);
    }
  }
}

// How a corner_object is tracked (track::TrackingOptions).
// Long (about 150 lines): one block per scene field, in the order the fields depend on each
// other (acquire needs initial_pose, use_points needs edges, facing needs the points' plane);
// each block is a few lines and reads alone.
void parse_tracking(const json& node, const std::string& prefix, const detect::TargetModel& t,
                    track::TrackingOptions& tr) {
  // Without an initial pose the object is searched for in the whole frame.
  if (node.contains("initial_pose")) {
    const json& initial = node.at("initial_pose");
    if (initial.is_object()) check_keys(initial, {"position", "rotation"}, prefix + ".initial_pose");
    tr.initial_cam_from_target = placement(initial, prefix + ".initial_pose");
  }
  if (node.contains("acquire")) {
    if (!node.at("acquire").is_boolean())
      throw FieldError{prefix + ".acquire", "must be true or false"};
    tr.acquire = node.at("acquire").get<bool>();
  }
  if (!tr.initial_cam_from_target && !tr.acquire)
    throw FieldError{prefix + ".initial_pose",
                     "is needed with \"acquire\": false (nothing to start from)"};
  if (node.contains("gate_px")) tr.gate_px = positive(node.at("gate_px"), prefix + ".gate_px");
  if (node.contains("max_rms_px"))
    tr.max_rms_px = positive(node.at("max_rms_px"), prefix + ".max_rms_px");
  if (node.contains("edges")) {
    const json& e = node.at("edges");
    const std::string edges = e.is_string() ? e.get<std::string>() : "";
    using E = track::TrackingOptions::Edges;
    if (edges == "outline")
      tr.edges = E::outline;
    else if (edges == "all")
      tr.edges = E::all;
    else if (edges == "none")
      tr.edges = E::none;
    else
      throw FieldError{prefix + ".edges", "must be outline, all or none"};
    if (tr.edges != E::none && t.faces.empty() && t.lines.empty())
      throw FieldError{prefix + ".edges", "needs faces or lines (the edges are theirs)"};
  }
  if (node.contains("edge_pose")) {
    const json& e = node.at("edge_pose");
    const std::string pose = e.is_string() ? e.get<std::string>() : "";
    if (pose == "oi")
      tr.edge_pose = track::TrackingOptions::EdgePose::oi;
    else if (pose == "nll")
      tr.edge_pose = track::TrackingOptions::EdgePose::nll;
    else
      throw FieldError{prefix + ".edge_pose", "must be oi or nll"};
  }
  if (node.contains("use_points")) {
    if (!node.at("use_points").is_boolean())
      throw FieldError{prefix + ".use_points", "must be true or false"};
    tr.use_points = node.at("use_points").get<bool>();
  }
  if (!tr.use_points && tr.edges == track::TrackingOptions::Edges::none)
    throw FieldError{prefix + ".use_points", "false needs \"edges\" (nothing to track)"};
  if (node.contains("edge_range_px"))
    tr.edge_range_px = positive(node.at("edge_range_px"), prefix + ".edge_range_px");
  if (node.contains("edge_hypotheses")) {
    tr.edge_hypotheses = integer(node.at("edge_hypotheses"), prefix + ".edge_hypotheses");
    if (!(tr.edge_hypotheses >= 1 && tr.edge_hypotheses <= 8))
      throw FieldError{prefix + ".edge_hypotheses", "must be in 1..8"};
  }
  // Points matched unlabeled (spots, or corners without edges to lean on) must be a model the
  // correspondence search can work with: not all on one line, no two alike, at most its size.
  const GeometryInfo geometry = classify_points(t.points);
  if (t.detector != detect::TargetModel::PointDetector::corners && tr.use_points) {
    if (geometry.geometry == PointGeometry::collinear ||
        geometry.geometry == PointGeometry::coincident)
      throw FieldError{prefix + ".points", "are all on one line: no pose can be found from them"};
    for (size_t i = 0; i < t.points.size(); ++i)
      for (size_t j = i + 1; j < t.points.size(); ++j)
        if (t.points[i] == t.points[j])
          throw FieldError{prefix + ".points[" + std::to_string(j) + "]",
                           "is the same point as points[" + std::to_string(i) + "]"};
    if (t.points.size() > static_cast<size_t>(kMaxMatchModelPoints))
      throw FieldError{prefix + ".points", "more than " + std::to_string(kMaxMatchModelPoints) +
                                               " spots (the correspondence search's limit)"};
  }
  if (node.contains("facing")) {
    const Vec3 facing = vec3(node.at("facing"), prefix + ".facing");
    if (!(facing.norm() > 0)) throw FieldError{prefix + ".facing", "must not be [0, 0, 0]"};
    if (geometry.geometry != PointGeometry::coplanar)
      throw FieldError{prefix + ".facing", "is for coplanar points (a flat target) only"};
    if (std::abs(facing.normalized().dot(geometry.normal)) < 0.5)
      throw FieldError{prefix + ".facing",
                       "must point out of the points' plane (it lies within 60 degrees of it)"};
    tr.facing = facing.normalized();
  }
  if (node.contains("symmetry")) {
    // A spot model's symmetries: "cube" (the 24 rotations about the points' centroid of a cube
    // whose faces are perpendicular to the target frame's axes) or a list of rigid maps
    // {"rotation": Rodrigues vector, "position": translation} of the target frame. Each must
    // carry the points onto themselves: a symmetry the model does not have would merge
    // readings the image tells apart.
    const std::string field = prefix + ".symmetry";
    if (t.detector == detect::TargetModel::PointDetector::corners)
      throw FieldError{field, "is for spot models (bright_blobs, dark_blobs) only"};
    const json& sym = node.at("symmetry");
    if (sym.is_string() && sym.get<std::string>() == "cube") {
      Vec3 centroid = Vec3::Zero();
      for (const Vec3& p : t.points) centroid += p / static_cast<double>(t.points.size());
      tr.symmetries = cube_symmetries(centroid);
    } else if (sym.is_array() && !sym.empty()) {
      for (size_t i = 0; i < sym.size(); ++i) {
        const std::string f = field + "[" + std::to_string(i) + "]";
        if (!sym[i].is_object()) throw FieldError{f, "must be {\"rotation\": [...], \"position\": [...]}"};
        check_keys(sym[i], {"rotation", "position"}, f);
        const Vec3 r = vec3(required(sym[i], "rotation", f), f + ".rotation");
        const Vec3 p = sym[i].contains("position") ? vec3(sym[i].at("position"), f + ".position")
                                                   : Vec3::Zero();
        tr.symmetries.emplace_back(rotation_from_rodrigues(r), p);
      }
    } else {
      throw FieldError{field, "must be \"cube\" or a list of {\"rotation\", \"position\"}"};
    }
    // The points' smallest spacing sets how exactly a symmetry must map them.
    double spacing = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < t.points.size(); ++i)
      for (size_t j = i + 1; j < t.points.size(); ++j)
        spacing = std::min(spacing, (t.points[i] - t.points[j]).norm());
    for (size_t i = 0; i < tr.symmetries.size(); ++i)
      if (!maps_onto_itself(t.points, tr.symmetries[i], 0.01 * spacing))
        throw FieldError{field + (sym.is_array() ? "[" + std::to_string(i) + "]" : ""),
                         "does not map the points onto themselves"};
  }
  if (node.contains("point_noise_px"))
    tr.point_noise_px = positive(node.at("point_noise_px"), prefix + ".point_noise_px");
  if (node.contains("search_budget_ms")) {
    // 0: no clock; the search is bounded by its basis count alone (the same on any machine).
    tr.search_budget_ms = number(node.at("search_budget_ms"), prefix + ".search_budget_ms");
    if (!(tr.search_budget_ms >= 0 && tr.search_budget_ms <= 1e6))
      throw FieldError{prefix + ".search_budget_ms", "must be in 0..1000000 (0: no clock)"};
  }
  if (node.contains("min_confidence")) {
    tr.min_confidence = number(node.at("min_confidence"), prefix + ".min_confidence");
    if (!(tr.min_confidence >= 0 && tr.min_confidence <= 1))
      throw FieldError{prefix + ".min_confidence", "must be in 0..1"};
  }
  if (node.contains("texture_points")) {
    if (!node.at("texture_points").is_boolean())
      throw FieldError{prefix + ".texture_points", "must be true or false"};
    tr.texture = node.at("texture_points").get<bool>();
  }
  if (node.contains("relocalize")) {
    if (!node.at("relocalize").is_boolean())
      throw FieldError{prefix + ".relocalize", "must be true or false"};
    tr.relocalize = node.at("relocalize").get<bool>();
  }
  if (node.contains("face_appear_deg"))
    tr.face_appear_deg = number(node.at("face_appear_deg"), prefix + ".face_appear_deg");
  if (node.contains("face_disappear_deg"))
    tr.face_disappear_deg = number(node.at("face_disappear_deg"), prefix + ".face_disappear_deg");
  if (!(tr.face_appear_deg > 0 && tr.face_appear_deg <= tr.face_disappear_deg &&
        tr.face_disappear_deg < 90))
    throw FieldError{prefix + ".face_appear_deg",
                     "needs 0 < face_appear_deg <= face_disappear_deg < 90"};
}

// The target's model, and (corner_object) how it is tracked.
detect::TargetModel parse_target(const json& node, const std::string& prefix,
                                 const fs::path& base, track::TrackingOptions* tracking,
                                 std::vector<SceneFile>* files) {
  if (!node.is_object()) throw FieldError{prefix, "must be an object"};
  detect::TargetModel t;
  track::TrackingOptions& tr = *tracking;
  tr = {};
  const json& name = required(node, "name", prefix);
  if (!name.is_string() || name.get<std::string>().empty())
    throw FieldError{prefix + ".name", "must be a non-empty string"};
  t.name = name.get<std::string>();
  if (t.name.find('/') != std::string::npos)
    throw FieldError{prefix + ".name", "must not contain '/'"};
  // Names are written raw into the CSV pose log, the TUM files' comments and the summaries: a
  // comma, a quote or a line break there made rows of 4, 13 and 15 fields under one header.
  if (const std::string why = name_problem(t.name); !why.empty())
    throw FieldError{prefix + ".name", why};
  const json& type_node = required(node, "type", prefix);
  const std::string type = type_node.is_string() ? type_node.get<std::string>() : "";
  if (type == "tag") {
    parse_tag(node, prefix, t);
  } else if (type == "tag_board" || type == "tag_object") {
    parse_tag_set(node, prefix, type, t);
  } else if (type == "tag_family") {
    parse_tag_family(node, prefix, t);
  } else if (type == "chessboard") {
    parse_chessboard(node, prefix, t);
  } else if (type == "corner_object") {
    parse_object_model(node, prefix, base, t, tr, files);
    parse_tracking(node, prefix, t, tr);
    // Each field was checked as it was read, with its own message; this is the backstop for
    // the combination (and for fields a later change adds without a check of their own).
    if (std::string why; !tr.is_valid(&why)) throw FieldError{prefix, why};
  } else {
    throw FieldError{prefix + ".type",
                     "must be tag, tag_board, tag_object, tag_family, chessboard or corner_object" +
                         did_you_mean(type, {"tag", "tag_board", "tag_object", "tag_family",
                                             "chessboard", "corner_object"},
                                      "\"")};
  }
  return t;
}

VirtualObject parse_object(const json& node, const std::string& prefix, const fs::path& base,
                           const std::vector<SceneTarget>& targets,
                           std::vector<SceneFile>* files) {
  if (!node.is_object()) throw FieldError{prefix, "must be an object"};
  VirtualObject o;
  const json& target = required(node, "target", prefix);
  if (!target.is_string()) throw FieldError{prefix + ".target", "must be a target name"};
  o.target = target.get<std::string>();
  const std::string base_name = o.target.substr(0, o.target.find('/'));
  bool known = false;
  for (const auto& t : targets) known = known || t.model.name == base_name;
  if (!known) throw FieldError{prefix + ".target", "names no target of this scene"};
  o.target_from_object = placement(node, prefix);
  if (node.contains("texture")) {
    const json& tex = node.at("texture");
    if (!tex.is_string()) throw FieldError{prefix + ".texture", "must be a file name"};
    const fs::path p = base / tex.get<std::string>();
    std::error_code ec;
    if (!fs::exists(p, ec)) throw FieldError{prefix + ".texture", "no such file: " + p.string()};
    // Decoded now, so that a bad image is bad input (exit 2), not a renderer failure later;
    // its header's size first (a 69-byte PNG may declare 60000x60000 pixels).
    std::string bytes, why;
    if (!detect::read_regular_file(p.string(), detect::kMaxImageFileBytes, &bytes, &why))
      throw FieldError{prefix + ".texture", p.string() + ": " + why};
    bool out_of_memory = false;
    if (detect::decode_image_checked(bytes, cv::IMREAD_UNCHANGED, detect::kMaxTextureSide, &why,
                                     &out_of_memory)
            .empty())
      throw FieldError{prefix + ".texture",
                       why.rfind("cannot decode", 0) == 0 ? why + " " + p.string()
                                                          : p.string() + ": " + why,
                       out_of_memory};
    o.texture_path = p.string();
    files->push_back({prefix + ".texture", o.texture_path});
  }
  const json& type_node = required(node, "type", prefix);
  const std::string type = type_node.is_string() ? type_node.get<std::string>() : "";
  if (type == "box") {
    check_keys(node,
               {"type", "target", "size", "position", "rotation", "color", "opacity", "edge_color",
                "edge_width", "texture", "textured_faces"},
               prefix);
    o.kind = VirtualObject::Kind::box;
    o.box.size = vec3(required(node, "size", prefix), prefix + ".size");
    if ((o.box.size.array() <= 0).any()) throw FieldError{prefix + ".size", "must be positive"};
    const float opacity = node.contains("opacity")
                              ? static_cast<float>(number(node.at("opacity"), prefix + ".opacity"))
                              : 0.6f;
    if (opacity < 0 || opacity > 1) throw FieldError{prefix + ".opacity", "must be in 0..1"};
    if (node.contains("color")) o.box.face = colour(node.at("color"), prefix + ".color", opacity);
    o.box.face.a = opacity;
    if (node.contains("edge_color"))
      o.box.edge = colour(node.at("edge_color"), prefix + ".edge_color", 1.0f);
    if (node.contains("edge_width")) {
      o.box.edge_width_px =
          static_cast<float>(number(node.at("edge_width"), prefix + ".edge_width"));
      if (o.box.edge_width_px < 0 || o.box.edge_width_px > 20)
        throw FieldError{prefix + ".edge_width", "must be in 0..20 pixels"};
    }
    if (node.contains("textured_faces")) {
      if (o.texture_path.empty()) throw FieldError{prefix + ".textured_faces", "needs a texture"};
      const json& faces = node.at("textured_faces");
      if (!faces.is_array()) throw FieldError{prefix + ".textured_faces", "must be an array"};
      for (size_t i = 0; i < faces.size(); ++i) {
        const std::string f = faces[i].is_string() ? faces[i].get<std::string>() : "";
        const std::string field = prefix + ".textured_faces[" + std::to_string(i) + "]";
        if (f == "top")
          o.box.textured_faces |= render::kFaceTop;
        else if (f == "bottom")
          o.box.textured_faces |= render::kFaceBottom;
        else if (f == "+x")
          o.box.textured_faces |= render::kFacePlusX;
        else if (f == "-x")
          o.box.textured_faces |= render::kFaceMinusX;
        else if (f == "+y")
          o.box.textured_faces |= render::kFacePlusY;
        else if (f == "-y")
          o.box.textured_faces |= render::kFaceMinusY;
        else
          throw FieldError{field, "must be top, bottom, +x, -x, +y or -y"};
      }
    } else if (!o.texture_path.empty()) {
      o.box.textured_faces = render::kFaceTop | render::kFacePlusX | render::kFaceMinusX |
                             render::kFacePlusY | render::kFaceMinusY;
    }
  } else if (type == "textured_quad") {
    check_keys(node,
               {"type", "target", "texture", "width", "height", "position", "rotation", "opacity"},
               prefix);
    o.kind = VirtualObject::Kind::textured_quad;
    if (o.texture_path.empty()) throw FieldError{prefix + ".texture", "is missing"};
    o.width = positive(required(node, "width", prefix), prefix + ".width");
    o.height = positive(required(node, "height", prefix), prefix + ".height");
    if (node.contains("opacity")) {
      o.opacity = static_cast<float>(number(node.at("opacity"), prefix + ".opacity"));
      if (o.opacity < 0 || o.opacity > 1) throw FieldError{prefix + ".opacity", "must be in 0..1"};
    }
  } else {
    throw FieldError{prefix + ".type", "must be box or textured_quad" +
                                           did_you_mean(type, {"box", "textured_quad"}, "\"")};
  }
  return o;
}

}  // namespace

std::vector<detect::TargetModel> Scene::models() const {
  std::vector<detect::TargetModel> out;
  out.reserve(targets.size());
  for (const SceneTarget& t : targets) out.push_back(t.model);
  return out;
}

std::vector<track::TrackingOptions> Scene::tracking() const {
  std::vector<track::TrackingOptions> out;
  out.reserve(targets.size());
  for (const SceneTarget& t : targets) out.push_back(t.tracking);
  return out;
}

Scene tag_family_scene(const std::string& family, double size) {
  Scene scene;
  detect::TargetModel t;
  t.name = family;
  t.kind = detect::TargetModel::Kind::tag_family;
  t.family = family;
  t.default_size = size;
  scene.targets.push_back({t, {}});
  VirtualObject cube;
  cube.target = family;
  cube.box.size = Vec3::Constant(size / 2);
  cube.box.face.a = 0.6f;  // the scene files' default opacity
  scene.objects.push_back(cube);
  return scene;
}

std::optional<Scene> load_scene(const std::string& path, std::string* error, SceneLoad* load) {
  auto fail = [&](const std::string& field, const std::string& why) -> std::optional<Scene> {
    if (error) *error = path + ": " + (field.empty() ? "" : field + ": ") + why;
    return std::nullopt;
  };
  // Between two targets or two objects: a model or a texture can take a second to read.
  const auto check_stop = [&] {
    if (load && load->stop && load->stop()) throw Stopped{};
  };
  // Only a regular file is opened (a FIFO named as the scene blocked in open()).
  std::string text, why;
  if (!detect::read_regular_file(path, kMaxSceneFileBytes, &text, &why)) return fail("", why);
  json root;
  try {
    root = json::parse(text);
  } catch (const json::exception& e) {  // syntax, and numbers out of range (1e400)
    return fail("", std::string("not valid JSON: ") + e.what());
  }
  try {
    if (!root.is_object()) throw FieldError{"(top level)", "must be an object"};
    check_keys(root, {"targets", "objects"}, "scene");
    Scene scene;
    const json& targets = required(root, "targets", "scene");
    if (!targets.is_array() || targets.empty())
      throw FieldError{"targets", "must be a non-empty array"};
    std::set<std::string> names;
    for (size_t i = 0; i < targets.size(); ++i) {
      check_stop();
      SceneTarget target;
      target.model = parse_target(targets[i], "targets[" + std::to_string(i) + "]",
                                  fs::path(path).parent_path(), &target.tracking, &scene.files);
      scene.targets.push_back(std::move(target));
      if (!names.insert(scene.targets.back().model.name).second)
        throw FieldError{"targets[" + std::to_string(i) + "].name", "appears twice"};
    }
    if (root.contains("objects")) {
      const json& objects = root.at("objects");
      if (!objects.is_array()) throw FieldError{"objects", "must be an array"};
      const fs::path base = fs::path(path).parent_path();
      for (size_t i = 0; i < objects.size(); ++i) {
        check_stop();
        scene.objects.push_back(
            parse_object(objects[i], "objects[" + std::to_string(i) + "]", base, scene.targets,
                         &scene.files));
      }
    }
    return scene;
  } catch (const FieldError& e) {
    std::string field = e.field;
    if (field.rfind("scene.", 0) == 0) field = field.substr(6);
    if (load) load->out_of_memory = e.out_of_memory;
    return fail(field, e.reason);
  } catch (const Stopped&) {
    if (load) load->stopped = true;
    return fail("", "stopped while loading");
  } catch (const std::bad_alloc&) {  // a model's points and faces, say
    if (load) load->out_of_memory = true;
    return fail("", "out of memory while loading the scene");
  }
}

}  // namespace artrack::app
