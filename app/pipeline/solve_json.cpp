#include "pipeline/solve_json.hpp"

#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>
#include <set>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/correspondence.hpp"
#include "artrack/core/metrics.hpp"
#include "artrack/core/solve.hpp"
#include "pipeline/stop_signals.hpp"

namespace artrack::app {

namespace {

using nlohmann::json;

// Per problem: more points than this are refused (the solvers are linear in n, but a document
// of millions of points is a mistake, not a measurement). Lines and matching have their own,
// smaller limits in core (kMaxNllLines, kMaxMatchModelPoints, kMaxMatchImagePoints).
constexpr size_t kMaxSolvePoints = 100000;

// json::parse with the stop flag read at every 1024th object or array (a few dozen problems):
// nlohmann's DOM parser with its start_object / start_array wrapped, so that a signal ends the
// parse of a large document (about 4 s for 100 MB here), which is otherwise one long step. Not
// json::parse's callback: that parser took 220 s for the 100 MB that json::parse read in 4 s.
class StoppableParser : public nlohmann::detail::json_sax_dom_parser<json> {
 public:
  StoppableParser(json& root, const std::atomic<int>* stop)
      : json_sax_dom_parser(root, /*allow_exceptions=*/true), stop_(stop) {}
  bool start_object(std::size_t n) { return go_on() && json_sax_dom_parser::start_object(n); }
  bool start_array(std::size_t n) { return go_on() && json_sax_dom_parser::start_array(n); }
  bool stopped() const { return stopped_; }

 private:
  bool go_on() {
    if (++opened_ % 1024 == 0 && stop_->load() != 0) stopped_ = true;
    return !stopped_;
  }
  const std::atomic<int>* stop_;
  long opened_ = 0;
  bool stopped_ = false;
};

// An input error with the JSON path of the field at fault.
struct FieldError {
  std::string field;
  std::string reason;
};

double number_at(const json& node, const std::string& field) {
  if (!node.is_number()) throw FieldError{field, node.is_null() ? "is null" : "must be a number"};
  const double value = node.get<double>();
  if (!std::isfinite(value)) throw FieldError{field, "must be finite"};
  return value;
}

Camera parse_camera(const json& root) {
  if (!root.contains("camera")) throw FieldError{"camera", "is missing"};
  const json& node = root.at("camera");
  if (!node.is_object()) throw FieldError{"camera", "must be an object"};
  static const std::set<std::string> known{"fx", "fy", "cx", "cy", "dist"};
  for (const auto& [key, value] : node.items())
    if (!known.count(key)) throw FieldError{"camera." + key, "is not a known camera field"};
  Camera camera;
  for (const char* key : {"fx", "fy"})
    if (!node.contains(key)) throw FieldError{std::string("camera.") + key, "is missing"};
  camera.fx = number_at(node.at("fx"), "camera.fx");
  camera.fy = number_at(node.at("fy"), "camera.fy");
  camera.cx = node.contains("cx") ? number_at(node.at("cx"), "camera.cx") : 0.0;
  camera.cy = node.contains("cy") ? number_at(node.at("cy"), "camera.cy") : 0.0;
  // Focal lengths in pixels; normalized input uses 1. Outside this range the normalized
  // coordinates overflow (fx = 1e-320 made every point infinite).
  for (const auto& [value, field] : {std::pair{camera.fx, "camera.fx"}, {camera.fy, "camera.fy"}}) {
    if (value <= 0) throw FieldError{field, "must be > 0"};
    if (value < 1e-6 || value > 1e9) throw FieldError{field, "must be in 1e-6..1e9"};
  }
  if (node.contains("dist")) {
    const json& dist = node.at("dist");
    if (!dist.is_array() || dist.size() > 5)
      throw FieldError{"camera.dist", "must be an array of at most 5 numbers (k1 k2 p1 p2 k3)"};
    for (size_t i = 0; i < dist.size(); ++i)
      camera.dist[i] = number_at(dist[i], "camera.dist[" + std::to_string(i) + "]");
  }
  return camera;
}

SolveOptions parse_options(const json& root, const Camera& camera) {
  SolveOptions options;
  double noise_px = 0;
  if (!root.contains("options")) return options;
  const json& node = root.at("options");
  if (!node.is_object()) throw FieldError{"options", "must be an object"};
  for (const auto& [key, value] : node.items()) {
    const std::string field = "options." + key;
    if (key == "max_iterations") {
      const double v = number_at(value, field);
      if (v < 1 || v > 100000 || v != std::floor(v))
        throw FieldError{field, "must be an integer in 1..100000"};
      options.posit.max_iterations = options.oi.max_iterations = static_cast<int>(v);
    } else if (key == "posit_stop") {
      if (value == "epsilon")
        options.posit.stop = PositStop::epsilon;
      else if (value == "quantized")
        options.posit.stop = PositStop::quantized;
      else
        throw FieldError{field, "must be \"epsilon\" or \"quantized\""};
    } else if (key == "posit_epsilon") {
      options.posit.epsilon_threshold = number_at(value, field);
      if (options.posit.epsilon_threshold < 0) throw FieldError{field, "must be >= 0"};
    } else if (key == "oi_weighting") {
      if (value == "depth")
        options.oi.weighting = OiWeighting::depth;
      else if (value == "none")
        options.oi.weighting = OiWeighting::none;
      else
        throw FieldError{field, "must be \"depth\" or \"none\""};
    } else if (key == "oi_tolerance") {
      options.oi.relative_tolerance = number_at(value, field);
      if (options.oi.relative_tolerance < 0) throw FieldError{field, "must be >= 0"};
    } else if (key == "assumed_noise_px") {
      const double v = number_at(value, field);
      if (v < 0) throw FieldError{field, "must be >= 0"};
      noise_px = v;
    } else if (key == "noise_px") {
      // The covariance's image noise (pixels; the caller sets its camera); 0: the residual's.
      const double v = number_at(value, field);
      if (v < 0) throw FieldError{field, "must be >= 0"};
      options.covariance.noise = v;
    } else if (key == "npl_max_linear_points") {
      const double v = number_at(value, field);
      if (v < 4 || v > 64 || v != std::floor(v)) throw FieldError{field, "must be in 4..64"};
      options.npl.max_linear_points = static_cast<int>(v);
    } else {
      throw FieldError{field, "is not a known option"};
    }
  }
  // NPL's error prediction (Ansar & Daniilidis 2003 sec. 3) works in normalized units.
  options.npl.assumed_noise = camera.normalized_length(noise_px);
  // Each field was checked as read; the struct's own check catches what the fields' do not.
  if (std::string why; !options.is_valid(&why)) throw FieldError{"options", why};
  return options;
}

template <int N>
std::vector<Eigen::Matrix<double, N, 1>> parse_points(const json& problem, const char* key,
                                                      const std::string& prefix) {
  const std::string field = prefix + "." + key;
  if (!problem.contains(key)) throw FieldError{field, "is missing"};
  const json& list = problem.at(key);
  if (!list.is_array()) throw FieldError{field, "must be an array of points"};
  if (list.size() > kMaxSolvePoints)
    throw FieldError{field, "holds " + std::to_string(list.size()) + " entries; at most " +
                                std::to_string(kMaxSolvePoints) + " per problem"};
  std::vector<Eigen::Matrix<double, N, 1>> points;
  points.reserve(list.size());
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string pfield = field + "[" + std::to_string(i) + "]";
    const json& p = list[i];
    if (!p.is_array() || p.size() != N)
      throw FieldError{pfield, "must be an array of " + std::to_string(N) + " numbers"};
    Eigen::Matrix<double, N, 1> point;
    for (int k = 0; k < N; ++k) point(k) = number_at(p[k], pfield + "[" + std::to_string(k) + "]");
    points.push_back(point);
  }
  return points;
}

// A pixel through the camera's model; a point the distortion model cannot invert is that
// point's error, named.
Vec2 normalized(const Camera& camera, const Vec2& pixel, const std::string& field) {
  const Vec2 x = camera.normalized_from_pixel(pixel);
  if (!x.allFinite())
    throw FieldError{field, "cannot be undistorted with this camera (the result is not finite)"};
  return x;
}

json pose_json(const Pose& pose) {
  json r = json::array();
  for (int i = 0; i < 3; ++i)
    r.push_back({pose.rotation(i, 0), pose.rotation(i, 1), pose.rotation(i, 2)});
  const Vec3 rvec = rodrigues_from_rotation(pose.rotation);
  return {{"R", r},
          {"rvec", {rvec.x(), rvec.y(), rvec.z()}},
          {"t", {pose.translation.x(), pose.translation.y(), pose.translation.z()}}};
}

json number_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

// Lines: an object line is two 3D points on it, an image line two pixels on it (docs/DESIGN.md).
json solve_lines_problem(const json& problem, const std::string& prefix, Method method,
                         const Camera& camera, const SolveOptions& options) {
  const auto object6 = parse_points<6>(problem, "object_lines", prefix);
  const auto image4 = parse_points<4>(problem, "image_lines", prefix);
  if (object6.size() != image4.size())
    throw FieldError{prefix, "object_lines has " + std::to_string(object6.size()) +
                                 " lines but image_lines has " + std::to_string(image4.size())};
  std::vector<ObjectLine> object;
  std::vector<ImageLine> image;
  for (size_t i = 0; i < object6.size(); ++i) {
    object.push_back({object6[i].head<3>(), object6[i].tail<3>()});
    const std::string field = prefix + ".image_lines[" + std::to_string(i) + "]";
    image.push_back({normalized(camera, image4[i].head<2>(), field),
                     normalized(camera, image4[i].tail<2>(), field)});
  }
  const auto start = std::chrono::steady_clock::now();
  const PoseResult solved = solve_lines(method, object, image, options);
  const auto stop = std::chrono::steady_clock::now();
  const PoseResult& best = solved;
  json out;
  out["status"] = std::string(to_string(best.status));
  if (!best.ok()) out["error"] = prefix + ": " + best.message;
  out["method"] = std::string(to_string(solved.method));
  if (best.cam_from_object.is_finite() && best.status != Status::invalid_input &&
      best.status != Status::too_few && best.status != Status::degenerate) {
    out.update(pose_json(best.cam_from_object));
    // Distance in pixels of the projected object-line points to the image lines.
    double sum = 0;
    bool front = true;
    for (size_t i = 0; i < object.size(); ++i) {
      const Vec2 a = image4[i].head<2>(), b = image4[i].tail<2>();
      const Vec2 d = (b - a).normalized();
      for (const Vec3& p : {object[i].a, object[i].b}) {
        const Vec3 q = best.cam_from_object * p;
        if (!(q.z() > 0)) front = false;
        const Vec2 x = camera.project(q) - a;
        const double dist = x.x() * d.y() - x.y() * d.x();
        sum += dist * dist;
      }
    }
    out["reprojection_rms_px"] =
        front ? json(std::sqrt(sum / (2.0 * static_cast<double>(object.size())))) : json(nullptr);
  }
  out["iterations"] = best.iterations;
  out["solve_us"] = std::chrono::duration<double, std::micro>(stop - start).count();
  out["lines_used"] = static_cast<int>(object.size());
  if (std::isfinite(best.predicted_error)) out["predicted_error"] = best.predicted_error;
  return out;
}

// Unlabeled image points (possibly with extras): the assignment by minimum POS deformation,
// confirmed by the POSIT + OI residual (DeMenthon & Davis 1995 sec. 12).
json solve_match_problem(const json& problem, const std::string& prefix, const Camera& camera) {
  const auto object = parse_points<3>(problem, "object_points", prefix);
  const auto image_px = parse_points<2>(problem, "image_points", prefix);
  std::vector<Vec2> image(image_px.size());
  for (size_t i = 0; i < image.size(); ++i)
    image[i] = normalized(camera, image_px[i], prefix + ".image_points[" + std::to_string(i) + "]");
  const auto start = std::chrono::steady_clock::now();
  const MatchResult matched = match_points(object, image);
  const auto stop = std::chrono::steady_clock::now();
  json out;
  out["status"] = std::string(to_string(matched.pose.status));
  if (!matched.pose.ok()) out["error"] = prefix + ": " + matched.pose.message;
  out["method"] = "match";
  if (matched.pose.ok()) {
    out.update(pose_json(matched.pose.cam_from_object));
    out["assignment"] = matched.assignment;
    std::vector<Vec2> assigned_px;
    for (int j : matched.assignment) assigned_px.push_back(image_px[j]);
    out["reprojection_rms_px"] = number_or_null(
        reprojection_rms_px(camera, matched.pose.cam_from_object, object, assigned_px));
    out["deformation"] = matched.deformation;
  }
  out["iterations"] = matched.pose.iterations;
  out["bases_tried"] = matched.bases_tried;
  out["ambiguous"] = matched.ambiguous;
  out["false_alarms"] = number_or_null(matched.false_alarms);
  out["solve_us"] = std::chrono::duration<double, std::micro>(stop - start).count();
  return out;
}

json solve_one(const json& problem, size_t index, Method method, const Camera& camera,
               const SolveOptions& options) {
  const std::string prefix = "problems[" + std::to_string(index) + "]";
  json out;
  try {
    if (!problem.is_object()) throw FieldError{prefix, "must be an object"};
    if (problem.contains("match") && !problem.at("match").is_boolean())
      throw FieldError{prefix + ".match", "must be true or false"};
    if (problem.value("match", false)) return solve_match_problem(problem, prefix, camera);
    if (problem.contains("object_lines") || problem.contains("image_lines"))
      return solve_lines_problem(problem, prefix, method, camera, options);
    const auto object = parse_points<3>(problem, "object_points", prefix);
    const auto image_px = parse_points<2>(problem, "image_points", prefix);
    if (object.size() != image_px.size())
      throw FieldError{prefix, "object_points has " + std::to_string(object.size()) +
                                   " points but image_points has " +
                                   std::to_string(image_px.size())};
    std::vector<Vec2> image(image_px.size());
    for (size_t i = 0; i < image.size(); ++i)
    image[i] = normalized(camera, image_px[i], prefix + ".image_points[" + std::to_string(i) + "]");

    SolveOptions with_camera = options;
    with_camera.covariance.camera = &camera;  // corner noise in this camera's pixels
    const auto start = std::chrono::steady_clock::now();
    const PoseResult solved = solve(method, object, image, with_camera);
    const auto stop = std::chrono::steady_clock::now();

    const PoseResult& best = solved;
    out["status"] = std::string(to_string(best.status));
    if (!best.ok()) out["error"] = std::string(prefix) + ": " + best.message;
    out["method"] = std::string(to_string(solved.method));
    if (best.cam_from_object.is_finite() && best.status != Status::invalid_input &&
        best.status != Status::too_few && best.status != Status::degenerate) {
      out.update(pose_json(best.cam_from_object));
      out["reprojection_rms_px"] =
          number_or_null(reprojection_rms_px(camera, best.cam_from_object, object, image_px));
    }
    out["iterations"] = best.iterations;
    out["solve_us"] = std::chrono::duration<double, std::micro>(stop - start).count();
    if (std::isfinite(best.deformation)) out["deformation"] = best.deformation;
    if (std::isfinite(best.predicted_error)) out["predicted_error"] = best.predicted_error;
    if (best.points_used > 0) out["points_used"] = best.points_used;
    if (best.ok() && best.message[0] != '\0') out["note"] = best.message;
    if (best.ok() && best.covariance.allFinite()) {
      json rows = json::array();
      for (int i = 0; i < 6; ++i) {
        json row = json::array();
        for (int j = 0; j < 6; ++j) row.push_back(best.covariance(i, j));
        rows.push_back(row);
      }
      out["covariance"] = rows;
      out["covariance_noise_px"] = best.covariance_noise;
    }
    if (solved.alternative()) {
      json alt = pose_json(solved.alternative()->cam_from_object);
      alt["reprojection_rms_px"] = number_or_null(
          reprojection_rms_px(camera, solved.alternative()->cam_from_object, object, image_px));
      out["alternative"] = alt;
    }
  } catch (const FieldError& e) {
    out = json{{"status", std::string(to_string(Status::invalid_input))},
               {"error", e.field + ": " + e.reason}};
  }
  return out;
}

}  // namespace

bool parse_solve_options(const std::string& options_json, const Camera& camera,
                         SolveOptions* options, std::string* error) {
  try {
    json root = {{"options", json::parse(options_json)}};
    *options = parse_options(root, camera);
    return true;
  } catch (const json::exception& e) {
    *error = std::string("options: ") + e.what();
  } catch (const FieldError& e) {
    *error = e.field + ": " + e.reason;
  }
  return false;
}

int run_solve(const std::string& json_text, const std::string& source_name, std::ostream& out,
              std::ostream& err, const std::atomic<int>* stop_signal) {
  const auto stopped = [&](const std::string& when) {
    const int sig = stop_signal ? stop_signal->load() : 0;
    if (sig != 0)
      err << "solve: stopped by " << stop_signal_name(sig) << " " << when
          << "; no output written\n";
    return sig == 0 ? 0 : 128 + sig;
  };
  json root;
  try {
    if (stop_signal) {
      StoppableParser parser(root, stop_signal);
      if (!json::sax_parse(json_text, &parser) && parser.stopped())
        return stopped("while reading the input");
    } else {
      root = json::parse(json_text);
    }
  } catch (const json::exception& e) {  // syntax, and numbers out of range (1e400)
    err << source_name << ": not valid JSON: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (const int code = stopped("while reading the input")) return code;
  try {
    if (!root.is_object()) throw FieldError{"(top level)", "must be an object"};
    const Camera camera = parse_camera(root);
    Method method = Method::automatic;
    if (root.contains("method")) {
      const json& m = root.at("method");
      const auto parsed = m.is_string() ? method_from_string(m.get<std::string>()) : std::nullopt;
      if (!parsed)
        throw FieldError{"method",
                         "must be one of posit, posit+oi, npl, npl+oi, oi, planar, planar+oi, "
                         "nll, nll+oi, auto"};
      method = *parsed;
    }
    const SolveOptions options = parse_options(root, camera);
    if (!root.contains("problems")) throw FieldError{"problems", "is missing"};
    const json& problems = root.at("problems");
    if (!problems.is_array()) throw FieldError{"problems", "must be an array"};
    json results = json::array();
    for (size_t i = 0; i < problems.size(); ++i) {
      // The results are written once all are solved: a run stopped between problems writes
      // nothing, never a partial document.
      if (const int code = stopped("after " + std::to_string(i) + " of " +
                                   std::to_string(problems.size()) + " problems"))
        return code;
      results.push_back(solve_one(problems[i], i, method, camera, options));
    }
    const std::string text = json{{"results", results}}.dump(1);
    if (const int code = stopped("after solving every problem")) return code;
    out << text << "\n";
    return kExitOk;
  } catch (const FieldError& e) {
    err << source_name << ": " << e.field << ": " << e.reason << "\n";
    return kExitBadInput;
  }
}

}  // namespace artrack::app
