#include "bindings.hpp"

#include "artrack/core/pose.hpp"
#include "artrack/track/tracking.hpp"

namespace artrack::python {

Camera camera_from_matrix(const py::object& k_in, const py::object& dist, const char* name) {
  const Array k = real_array(k_in, name);
  if (!(k.ndim() == 2 && k.shape(0) == 3 && k.shape(1) == 3))
    throw py::value_error(std::string(name) + ": must be a 3 x 3 matrix K, got shape " +
                          shape_text(k));
  const auto K = k.unchecked<2>();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!std::isfinite(K(i, j)))
        throw py::value_error(std::string(name) + "[" + std::to_string(i) + "][" +
                              std::to_string(j) + "]: must be finite");
  // The pinhole model has no skew: K is [[fx, 0, cx], [0, fy, cy], [0, 0, 1]].
  if (K(0, 1) != 0 || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 || K(2, 2) != 1)
    throw py::value_error(std::string(name) +
                          ": a matrix K must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)");
  Camera c;
  c.fx = K(0, 0), c.fy = K(1, 1), c.cx = K(0, 2), c.cy = K(1, 2);
  if (!dist.is_none()) {
    const Array d = real_array(dist, "dist");
    if (d.size() > 5)
      throw py::value_error("dist: at most 5 coefficients (k1 k2 p1 p2 k3), got " +
                            std::to_string(d.size()));
    for (py::ssize_t i = 0; i < d.size(); ++i) {
      if (!std::isfinite(d.data()[i]))
        throw py::value_error("dist[" + std::to_string(i) + "]: must be finite");
      c.dist[static_cast<size_t>(i)] = d.data()[i];
    }
  }
  std::string why;
  if (!c.is_valid(&why)) throw py::value_error(std::string(name) + ": " + why);
  return c;
}

std::optional<Camera> camera_arg(const py::object& camera, const char* name) {
  if (camera.is_none()) return std::nullopt;
  if (py::isinstance<Camera>(camera)) return camera.cast<Camera>();
  const py::array a = py::array::ensure(camera);
  if (!a) PyErr_Clear();
  const std::string kinds = "fiub";  // numbers; numpy makes an array of anything
  if (!a || kinds.find(a.dtype().kind()) == std::string::npos)
    throw py::type_error(std::string(name) +
                         ": must be a Camera, a 3 x 3 matrix K or (fx, fy, cx, cy), got " +
                         type_name(camera));
  if (a.ndim() == 2) return camera_from_matrix(a, py::none(), name);
  const Array v = real_array(a, name);
  if (!(v.ndim() == 1 && v.shape(0) == 4))
    throw py::value_error(std::string(name) +
                          ": must be a Camera, a 3 x 3 matrix K or (fx, fy, cx, cy), got shape " +
                          shape_text(v));
  Camera c;
  c.fx = v.data()[0], c.fy = v.data()[1], c.cx = v.data()[2], c.cy = v.data()[3];
  std::string why;
  if (!std::isfinite(c.cx) || !std::isfinite(c.cy) || !c.is_valid(&why))
    throw py::value_error(std::string(name) + ": " + (why.empty() ? "must be finite" : why));
  return c;
}

PyPose to_py(const PoseResult& r, std::string method, const std::optional<Camera>& camera,
             const std::vector<Vec3>* object, const std::vector<Vec2>* image_px) {
  PyPose p;
  p.status = std::string(to_string(r.status));
  p.method = std::move(method);
  p.message = r.message;
  p.iterations = r.iterations;
  p.objective = r.objective;
  p.residual_rms = r.residual_rms;
  p.deformation = r.deformation;
  p.predicted_error = r.predicted_error;
  p.points_used = r.points_used;
  p.covariance = r.covariance;
  p.has_pose = r.cam_from_object.is_finite() && r.status != Status::invalid_input &&
               r.status != Status::too_few && r.status != Status::degenerate;
  if (p.has_pose) {
    p.R = r.cam_from_object.rotation;
    p.t = r.cam_from_object.translation;
    if (camera && object && image_px)
      p.residual_px = reprojection_rms_px(*camera, r.cam_from_object, *object, *image_px);
  }
  return p;
}

void read_detector_options(const py::dict& args, detect::AprilTagOptions* o) {
  read_option(args, "family", o->family);
  read_option(args, "quad_decimate", o->quad_decimate);
  read_option(args, "quad_sigma", o->quad_sigma);
  read_option(args, "detector_threads", o->nthreads);
  read_option(args, "refine_edges", o->refine_edges);
  read_option(args, "decode_sharpening", o->decode_sharpening);
  read_option(args, "max_hamming", o->max_hamming);
  read_option(args, "refine_corners", o->refine_corners);
}

py::dict pose_row_dict(const app::PoseRow& r) {
  py::dict row;
  row["frame"] = r.frame;
  row["time_s"] = number_or_none(r.time_s);
  row["target"] = r.target;
  row["status"] = std::string(track::to_string(r.status));
  row["method"] = std::string(track::to_string(r.method));
  if (r.ok()) {
    row["R"] = Mat3(r.cam_from_target.rotation);
    row["t"] = Vec3(r.cam_from_target.translation);
    row["rvec"] = Vec3(rodrigues_from_rotation(r.cam_from_target.rotation));
    row["rms_px"] = number_or_none(r.rms_px);
  } else {
    for (const char* key : {"R", "t", "rvec", "rms_px"}) row[key] = py::none();
  }
  row["points"] = r.points;
  row["track"] = std::string(track::to_string(r.track));
  row["predicted_error"] = number_or_none(r.predicted_error);
  row["confidence"] = number_or_none(r.confidence);
  row["covariance"] = r.ok() && r.covariance.allFinite() ? py::cast(r.covariance)
                                                          : py::object(py::none());
  return row;
}

}  // namespace artrack::python
