// Frames from Python, no files: tag detection (`_Detector`, TagDetection) and tracking
// (`_Tracker`) on numpy images, for the package's Detector and Tracker (__init__.py).
//
// The tracker is the overlay pipeline's own detection and pose stages (app/pipeline/stages.hpp:
// DetectStage with its guided detection, OrderedPoseStage with each target's state), fed one frame
// per call instead of by the video source: the same frames give the same poses as `artrack
// overlay`. A numpy image is read in place when its layout allows (rows anywhere in memory,
// pixels and channels packed, as any C-ordered array or a crop of one is); other layouts are
// copied once. Detection and pose run with the GIL released; one call at a time per object.
#include <algorithm>
#include <mutex>
#include <opencv2/imgproc.hpp>

#include "artrack/detect/calibration.hpp"
#include "artrack/detect/tag_guide.hpp"
#include "artrack/detect/targets.hpp"
#include "bindings.hpp"
#include "pipeline/reports.hpp"
#include "pipeline/scene.hpp"
#include "pipeline/stages.hpp"

namespace artrack::python {

namespace {

// An 8-bit image (H x W grey, H x W x 1, or H x W x 3 BGR where `color_ok`) as a cv::Mat over
// the array's memory, or over a packed copy kept in `*keep` when the strides do not allow a view.
cv::Mat image_view(const py::object& value, const char* name, bool color_ok, py::array* keep) {
  const char* what = color_ok ? "an H x W (grey) or H x W x 3 (BGR) uint8 array"
                              : "an H x W uint8 array (grey)";
  py::array a = py::array::ensure(value);
  if (!a) PyErr_Clear();
  const std::string kinds = "fiub";  // numbers; numpy makes an array of anything
  if (!a || kinds.find(a.dtype().kind()) == std::string::npos)
    throw py::type_error(std::string(name) + ": must be " + what + ", got " + type_name(value));
  if (!a.dtype().is(py::dtype::of<std::uint8_t>()))
    throw py::type_error(std::string(name) + ": must be uint8 (8-bit), got dtype " +
                         std::string(py::str(a.dtype())));
  const bool grey = a.ndim() == 2 || (a.ndim() == 3 && a.shape(2) == 1);
  const bool bgr = color_ok && a.ndim() == 3 && a.shape(2) == 3;
  if (!grey && !bgr)
    throw py::value_error(std::string(name) + ": must be " + what + ", got shape " +
                          shape_text(a));
  if (a.shape(0) < 1 || a.shape(1) < 1 || a.shape(0) > (1 << 15) || a.shape(1) > (1 << 15))
    throw py::value_error(std::string(name) + ": must be 1 to 32768 pixels a side, got shape " +
                          shape_text(a));
  const int channels = bgr ? 3 : 1;
  const auto packed = [&](const py::array& x) {
    return x.strides(1) == channels && (x.ndim() == 2 || x.strides(2) == 1) &&
           x.strides(0) >= x.shape(1) * channels;
  };
  if (!packed(a)) a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(a);
  *keep = a;
  // Read only (detection never writes into its frame): the const is the array's.
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)),
                 bgr ? CV_8UC3 : CV_8UC1, const_cast<void*>(a.data()),
                 static_cast<size_t>(a.strides(0)));
}

// ---- Detector -----------------------------------------------------------------------------

// One detected tag, with its pose when a camera and a size were given.
struct PyTag {
  std::string family;
  int id = -1, hamming = 0;
  double decision_margin = 0;
  py::array corners;  // 4 x 2 pixels, libapriltag's order
  py::array center;   // (2,)
  py::object pose = py::none();  // PoseResult or None
};

struct PyDetector {
  detect::AprilTagOptions options;
  std::unique_ptr<detect::AprilTagDetector> detector;
  std::mutex mutex;  // a libapriltag detector serves one call at a time
};

py::dict options_dict(const detect::AprilTagOptions& o) {
  py::dict d;
  d["family"] = o.family;
  d["quad_decimate"] = o.quad_decimate;
  d["quad_sigma"] = o.quad_sigma;
  d["detector_threads"] = o.nthreads;
  d["refine_edges"] = o.refine_edges;
  d["decode_sharpening"] = o.decode_sharpening;
  d["max_hamming"] = o.max_hamming;
  d["refine_corners"] = o.refine_corners;
  return d;
}

std::unique_ptr<PyDetector> make_detector(const py::dict& options) {
  for (const auto& item : options) {
    const std::string key = py::str(item.first);
    if (!options_dict(detect::AprilTagOptions{}).contains(key))
      throw py::type_error("Detector() got an unknown option: " + key);
  }
  auto d = std::make_unique<PyDetector>();
  read_detector_options(options, &d->options);
  std::string error;
  d->detector = detect::AprilTagDetector::create(d->options, &error);
  if (!d->detector) throw py::value_error("detector options: " + error);
  return d;
}

// The tag's model for a pose: a tag_family target, as a scene's "tag_family" is (a size for
// every id, or one per id).
detect::TargetModel family_model(const std::string& family, const py::object& tag_size) {
  detect::TargetModel m;
  m.name = "tag";
  m.kind = detect::TargetModel::Kind::tag_family;
  m.family = family;
  const auto size_of = [](const py::handle& v, const std::string& label) {
    double s = 0;
    try {
      if (py::isinstance<py::bool_>(v)) throw py::cast_error();
      s = v.cast<double>();
    } catch (const py::cast_error&) {
      throw py::type_error(label + ": must be a number, got " + type_name(v));
    }
    if (!(s > 0) || !std::isfinite(s)) throw py::value_error(label + ": must be > 0");
    return s;
  };
  if (py::isinstance<py::dict>(tag_size)) {
    for (const auto& item : tag_size.cast<py::dict>()) {
      int id = 0;
      try {
        if (py::isinstance<py::bool_>(item.first) || py::isinstance<py::float_>(item.first))
          throw py::cast_error();
        id = item.first.cast<int>();
      } catch (const py::cast_error&) {
        throw py::type_error("tag_size: keys must be tag ids (integers), got " +
                             type_name(item.first));
      }
      m.sizes[id] = size_of(item.second, "tag_size[" + std::to_string(id) + "]");
    }
  } else {
    m.default_size = size_of(tag_size, "tag_size");
  }
  return m;
}

py::list detect_tags(PyDetector& d, const py::object& image, const py::object& camera_in,
                     const py::object& tag_size) {
  py::array keep;
  const cv::Mat view = image_view(image, "image", true, &keep);
  const std::optional<Camera> camera = camera_arg(camera_in);
  if (camera.has_value() != !tag_size.is_none())
    throw py::value_error(camera ? "tag_size: a pose needs the tag's size too"
                                 : "camera: a pose needs the camera too");
  std::optional<detect::TargetModel> model;
  if (camera) model = family_model(d.options.family, tag_size);
  std::vector<detect::TagDetection> tags;
  std::vector<PoseResult> poses;
  std::vector<std::vector<Vec3>> objects;
  std::vector<std::vector<Vec2>> pixels;
  {
    py::gil_scoped_release release;
    const std::lock_guard<std::mutex> lock(d.mutex);
    cv::Mat grey;
    if (view.channels() == 3)
      cv::cvtColor(view, grey, cv::COLOR_BGR2GRAY);  // as the pipeline converts its frames
    else
      grey = view;
    tags = d.detector->detect(grey);
    poses.resize(tags.size());
    objects.resize(tags.size());
    pixels.resize(tags.size());
    if (model) {
      // The pipeline's correspondences (match_tags) and its pose of a tag it has not seen
      // before (PoseStage: core's solve, automatic method, no warm start).
      for (size_t i = 0; i < tags.size(); ++i) {
        const auto found = detect::match_tags({*model}, {tags[i]});
        if (found.empty()) continue;  // no size for this id
        const detect::Correspondences& c = found.front();
        std::vector<Vec2> image_n(c.image_px.size());
        for (size_t k = 0; k < c.image_px.size(); ++k) {
          pixels[i].emplace_back(c.image_px[k].x, c.image_px[k].y);
          image_n[k] = camera->normalized_from_pixel(pixels[i].back());
        }
        objects[i] = c.object;
        poses[i] = solve(Method::automatic, c.object, image_n, SolveOptions{});
      }
    }
  }
  py::list out;
  for (size_t i = 0; i < tags.size(); ++i) {
    const detect::TagDetection& t = tags[i];
    PyTag p;
    p.family = t.family;
    p.id = t.id;
    p.hamming = t.hamming;
    p.decision_margin = t.decision_margin;
    py::array_t<double> corners({4, 2});
    auto c = corners.mutable_unchecked<2>();
    for (int k = 0; k < 4; ++k) c(k, 0) = t.corners[k].x, c(k, 1) = t.corners[k].y;
    py::array_t<double> center(2);
    center.mutable_at(0) = t.centre.x;
    center.mutable_at(1) = t.centre.y;
    p.corners = corners;
    p.center = center;
    if (!objects[i].empty()) {
      const PoseResult& r = poses[i];
      const std::string method(to_string(r.method));
      PyPose pose = to_py(r, method, camera, &objects[i], &pixels[i]);
      if (r.alternative())
        pose.alternative = py::cast(to_py(*r.alternative(), method, camera, &objects[i], &pixels[i]));
      p.pose = py::cast(std::move(pose));
    }
    out.append(py::cast(std::move(p)));
  }
  return out;
}

// ---- Tracker ------------------------------------------------------------------------------

struct PyTracker {
  detect::Calibration calib;  // image size 0 x 0: given as a camera, the size is not known
  std::string calib_name;
  app::Scene scene;
  detect::AprilTagOptions detector_options;
  detect::TagGuideOptions guide_options;
  double assumed_noise_px = 0;
  std::unique_ptr<detect::AprilTagDetector> detector;  // until the first frame
  std::unique_ptr<detect::TagGuide> guide;
  std::unique_ptr<app::DetectStage> detect;
  std::unique_ptr<app::OrderedPoseStage> track;
  cv::Size size;
  long frames = 0;
  std::mutex mutex;
};

std::unique_ptr<PyTracker> make_tracker(const py::object& calib, const std::string& scene_path,
                                        const py::dict& options) {
  static const char* const kKnown[] = {"family", "quad_decimate", "quad_sigma",
                                       "detector_threads", "refine_edges", "decode_sharpening",
                                       "max_hamming", "refine_corners", "guided_detection",
                                       "full_scan_every", "assumed_noise_px"};
  for (const auto& item : options) {
    const std::string key = py::str(item.first);
    if (std::none_of(std::begin(kKnown), std::end(kKnown), [&](const char* k) { return key == k; }))
      throw py::type_error("Tracker() got an unknown option: " + key);
  }
  auto t = std::make_unique<PyTracker>();
  std::string error;
  if (py::isinstance<py::str>(calib)) {
    t->calib_name = calib.cast<std::string>();
    auto loaded = detect::load_calibration(t->calib_name, &error);
    if (!loaded) throw py::value_error(error);
    t->calib = *loaded;
  } else {
    t->calib.camera = *camera_arg(calib, "calib");
  }
  auto scene = app::load_scene(scene_path, &error);
  if (!scene) throw py::value_error(error);
  t->scene = std::move(*scene);
  // The detector looks for the scene's tag family unless told otherwise.
  for (const auto& [target, tracking] : t->scene.targets)
    if (target.kind == detect::TargetModel::Kind::tags ||
        target.kind == detect::TargetModel::Kind::tag_family) {
      t->detector_options.family = target.family;
      break;
    }
  read_detector_options(options, &t->detector_options);
  read_option(options, "guided_detection", t->guide_options.enabled);
  read_option(options, "full_scan_every", t->guide_options.full_scan_every);
  read_option(options, "assumed_noise_px", t->assumed_noise_px);
  if (!(t->assumed_noise_px >= 0) || !std::isfinite(t->assumed_noise_px))
    throw py::value_error("assumed_noise_px: must be a finite number >= 0");
  if (std::string why; !t->guide_options.is_valid(&why))
    throw py::value_error("full_scan_every: " + why.substr(why.find(' ') + 1));
  for (const auto& [target, tracking] : t->scene.targets)
    if ((target.kind == detect::TargetModel::Kind::tags ||
         target.kind == detect::TargetModel::Kind::tag_family) &&
        target.family != t->detector_options.family)
      throw py::value_error(scene_path + ": target " + target.name + " uses tag family " +
                            target.family + " but the detector looks for " +
                            t->detector_options.family + " (family=)");
  t->detector = detect::AprilTagDetector::create(t->detector_options, &error);
  if (!t->detector) throw py::value_error("detector options: " + error);
  t->track = std::make_unique<app::OrderedPoseStage>(t->scene, t->calib, t->assumed_noise_px);
  return t;
}

std::string size_text(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

py::list track_frame(PyTracker& t, const py::object& frame, const py::object& time_in) {
  py::array keep;
  const cv::Mat view = image_view(frame, "frame", true, &keep);
  double time_s = kNaN;
  if (!time_in.is_none()) {
    try {
      if (py::isinstance<py::bool_>(time_in)) throw py::cast_error();
      time_s = time_in.cast<double>();
    } catch (const py::cast_error&) {
      throw py::type_error("time_s: must be a number, got " + type_name(time_in));
    }
    if (!std::isfinite(time_s)) throw py::value_error("time_s: must be finite");
  }
  std::vector<track::TargetResult> results;
  long index = 0;
  {
    py::gil_scoped_release release;
    const std::lock_guard<std::mutex> lock(t.mutex);
    if (!t.detect) {  // the first frame fixes the size, as the video's first frame does
      const cv::Size calib_size(t.calib.image_width, t.calib.image_height);
      if (calib_size.area() > 0 && view.size() != calib_size)
        throw py::value_error("frame: is " + size_text(view.size()) + " but " + t.calib_name +
                              " is for " + size_text(calib_size) +
                              " (image_width x image_height)");
      t.size = view.size();
      t.guide = std::make_unique<detect::TagGuide>(t.guide_options, t.size, app::kDetectWorkers,
                                                   t.detector_options.quad_decimate);
      t.guide->set_predictor([targets = t.scene.models(), camera = t.calib.camera](
                                 const std::vector<detect::TagDetection>& found) {
        return detect::predict_tag_quads(targets, camera, found);
      });
      t.detect = std::make_unique<app::DetectStage>(t.scene, std::move(t.detector), t.guide.get());
      t.track->prepare(t.size);
    } else if (view.size() != t.size) {
      throw py::value_error("frame: is " + size_text(view.size()) + ", the first frame was " +
                            size_text(t.size));
    }
    app::FrameRecord w;
    w.seq = w.index = index = t.frames;
    w.time_s = time_s;
    w.frame = view;
    try {
      t.detect->process(w);
    } catch (...) {
      t.guide->skip(w.seq);  // the next plans do not wait for this frame's record
      ++t.frames;
      throw;
    }
    ++t.frames;
    t.track->push(std::move(w), [&](app::FrameRecord& done) { results = std::move(done.targets); });
  }
  py::list rows;
  for (const track::TargetResult& r : results)
    rows.append(pose_row_dict(app::PoseLog::pose_row(index, time_s, r)));
  return rows;
}

}  // namespace

void bind_frames(py::module_& m) {
  py::class_<PyTag> tag(m, "TagDetection",
                        "One tag found by Detector.detect(): pixels in OpenCV's convention "
                        "(pixel centres at integers), corners in libapriltag's order.");
  tag.def_readonly("family", &PyTag::family, "The tag family (tag36h11, ...).")
      .def_readonly("id", &PyTag::id, "The tag's id in its family.")
      .def_readonly("hamming", &PyTag::hamming, "Bits corrected to decode it.")
      .def_readonly("decision_margin", &PyTag::decision_margin,
                    "libapriltag's decision margin (higher: a surer decoding).")
      .def_readonly("corners", &PyTag::corners,
                    "4 x 2 pixels: the tag-frame corners (-s/2,-s/2), (s/2,-s/2), (s/2,s/2), "
                    "(-s/2,s/2) in the image (x right, y to the tag's top, z out of the face).")
      .def_readonly("center", &PyTag::center, "(2,) pixels: the tag's centre.")
      .def_readonly("pose", &PyTag::pose,
                    "With a camera and a tag size: the pose cam_from_tag (a PoseResult: R, t, "
                    "residual_px, and alternative, the planar ambiguity's other minimum); else "
                    "None.")
      .def_property_readonly(
          "tag_id", [](const PyTag& p) { return p.id; }, "pupil-apriltags' name for id.")
      .def_property_readonly(
          "tag_family", [](const PyTag& p) { return p.family; }, "pupil-apriltags' name for family.")
      .def_property_readonly(
          "pose_R",
          [](const PyTag& p) { return p.pose.is_none() ? p.pose : p.pose.attr("R"); },
          "pose.R, or None (pupil-apriltags' name; artrack's tag frame, see corners).")
      .def_property_readonly(
          "pose_t",
          [](const PyTag& p) -> py::object {
            if (p.pose.is_none() || p.pose.attr("t").is_none()) return py::none();
            return p.pose.attr("t").attr("reshape")(3, 1);
          },
          "pose.t as a 3 x 1 column, or None (pupil-apriltags' shape).")
      .def("__repr__", [](const PyTag& p) {
        std::ostringstream s;
        s << "TagDetection(family=" << p.family << ", id=" << p.id << ", center=["
          << p.center.attr("__getitem__")(0).cast<double>() << ", "
          << p.center.attr("__getitem__")(1).cast<double>() << "]"
          << (p.pose.is_none() ? "" : ", pose=" + std::string(py::repr(p.pose))) << ")";
        return s.str();
      });

  py::class_<PyDetector> detector(m, "_Detector",
                                  "AprilTag detection on numpy images (the package's Detector).");
  def_init(detector, py::init(&make_detector), "Options: the Detector's keywords.",
           py::arg("options"));
  def_method(detector, "detect", &detect_tags,
             "Tags in an 8-bit image; with camera and tag_size, each tag's pose.",
             py::arg("image"), py::arg("camera") = py::none(), py::arg("tag_size") = py::none());
  detector.def_property_readonly(
      "options", [](const PyDetector& d) { return options_dict(d.options); },
      "The detector's options, defaults filled in (a dict).");
  def_function(
      m, "_default_detector_options", [] { return options_dict(detect::AprilTagOptions{}); },
      "The detector options' defaults (a dict).");
  def_function(
      m, "_default_tracker_options",
      [] {
        py::dict d = options_dict(detect::AprilTagOptions{});
        detect::TagGuideOptions guide;
        d["guided_detection"] = guide.enabled;
        d["full_scan_every"] = guide.full_scan_every;
        d["assumed_noise_px"] = app::OverlayOptions{}.assumed_noise_px;
        return d;
      },
      "The tracker options' defaults (a dict).");

  py::class_<PyTracker> tracker(m, "_Tracker",
                                "The overlay pipeline's detection and pose stages on numpy "
                                "frames (the package's Tracker).");
  def_init(tracker, py::init(&make_tracker), "A calibration file or a camera, a scene file.",
           py::arg("calib"), py::arg("scene"), py::arg("options"));
  def_method(tracker, "track", &track_frame,
             "The next frame's rows (dicts of FramePose's fields), in the pipeline's order.",
             py::arg("frame"), py::arg("time_s") = py::none());
  tracker
      .def_property_readonly(
          "camera", [](const PyTracker& t) { return t.calib.camera; }, "The camera.")
      .def_property_readonly(
          "frames", [](const PyTracker& t) { return t.frames; }, "Frames tracked so far.")
      .def_property_readonly(
          "family", [](const PyTracker& t) { return t.detector_options.family; },
          "The tag family the detector looks for.")
      .def_property_readonly(
          "target_names",
          [](const PyTracker& t) {
            std::vector<std::string> names;
            for (const auto& target : t.scene.targets) names.push_back(target.model.name);
            return names;
          },
          "The scene's targets, in the scene's order.");
}

}  // namespace artrack::python
