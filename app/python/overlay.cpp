// The Python module's overlay: the pipeline run in this process (the package's overlay() turns
// its answer into results or exceptions), with Python's signals and the progress callback
// checked once per written frame.
#include <exception>
#include <sstream>
#include <string>

#include "artrack/render/gl_context.hpp"
#include "bindings.hpp"

namespace artrack::python {

namespace {

// The bundled data, found from the module's own file when it is imported (module.cpp).
std::string g_data_dir;

// The overlay pipeline in this process. Returns (exit code, messages, rows, timing JSON text,
// TUM files); the package's overlay() turns that into results or exceptions.
py::tuple run_overlay_py(const py::dict& args, const py::object& progress) {
  app::OverlayOptions o;
  o.data_dir = g_data_dir;
  const auto str = [&](const char* key, std::string& field) {
    if (args.contains(key) && !args[key].is_none()) field = py::str(args[key]);
  };
  str("video", o.video);
  str("calib", o.calib);
  str("scene", o.scene);
  str("out", o.out);
  str("poses", o.poses);
  str("timing", o.timing);
  str("tum", o.tum);
  str("codec", o.codec);
  if (args.contains("gl_backend") && !args["gl_backend"].is_none()) {
    const auto backend = render::gl_backend_from_string(std::string(py::str(args["gl_backend"])));
    if (!backend) throw py::value_error("gl_backend: must be osmesa or egl");
    o.gl_backend = *backend;
  }
  if (args.contains("frames") && !args["frames"].is_none()) {
    std::string error;
    if (!app::parse_frame_range(py::str(args["frames"]), &o.first_frame, &o.last_frame, &error))
      throw py::value_error(error.substr(2));  // "frames: ..." without the CLI's dashes
  }
  // A value of the wrong type is a TypeError naming the option (read_option).
  read_detector_options(args, &o.detector);
  read_option(args, "guided_detection", o.guide.enabled);
  read_option(args, "full_scan_every", o.guide.full_scan_every);
  read_option(args, "assumed_noise_px", o.assumed_noise_px);
  read_option(args, "draw_evidence", o.draw_evidence);
  read_option(args, "smooth", o.smooth);
  read_option(args, "smooth_lag", o.smooth_lag);
  read_option(args, "covariance", o.covariance);
  bool sequential = false;
  read_option(args, "sequential", sequential);
  o.pipelined = !sequential;
  if (o.assumed_noise_px < 0 || !std::isfinite(o.assumed_noise_px))
    throw py::value_error("assumed_noise_px: must be a finite number >= 0");
  o.progress = false;  // the callback replaces the stderr line
  std::ostringstream log;
  o.log = &log;
  app::OverlayReport report;
  o.report = &report;
  std::exception_ptr raised;
  // On the calling thread, once per written frame: Python's signal handlers run here (Ctrl-C
  // cancels the run cleanly), then the user's callback; an exception from either cancels.
  o.on_frame = [&](long written, long expected) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!progress.is_none()) {
        const py::object total = expected < 0 ? py::object(py::none()) : py::object(py::int_(expected));
        const py::object r = progress(written, total);
        if (r.is_none()) return true;
        bool go_on = true;
        try {
          go_on = r.cast<bool>();
        } catch (const py::cast_error&) {
          throw py::type_error("progress: must return True, False or None, got " +
                               std::string(py::str(py::type::of(r).attr("__name__"))));
        }
        if (!go_on) return false;
      }
      return true;
    } catch (...) {
      raised = std::current_exception();
      return false;
    }
  };
  int code;
  {
    py::gil_scoped_release release;
    code = app::run_overlay(o);
  }
  if (raised) std::rethrow_exception(raised);
  py::list rows;
  for (const app::PoseRow& r : report.rows) rows.append(pose_row_dict(r));
  return py::make_tuple(code, log.str(), rows, report.timing_json, report.tum_files);
}

}  // namespace

void bind_overlay(py::module_& m, const std::string& data_dir) {
  g_data_dir = data_dir;
  def_function(m, "_run_overlay", &run_overlay_py,
               "The overlay pipeline (the package's overlay() calls it).", py::arg("args"),
               py::arg("progress") = py::none());
  m.attr("EXIT_CANCELLED") = app::kExitCancelled;
}

}  // namespace artrack::python
