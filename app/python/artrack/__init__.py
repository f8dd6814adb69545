"""artrack from Python: the camera model, the pose solvers and the overlay pipeline.

Solvers take numpy arrays: object points N x 3 and image points N x 2, in pixels when a
``camera`` is given (undistorted through it, as ``artrack solve`` does) or in normalized
coordinates (x/z, y/z) when not. Each returns a :class:`PoseResult` whose ``status`` says what
happened (``ok``, ``too_few``, ``degenerate``, ``not_converged``, ``invalid_input``): a geometric
failure is a status, never an exception. Poses are ``cam_from_object``: X_cam = R X_obj + t.

The pipeline, :func:`overlay`, is ``artrack overlay`` in this process: the same files, the same
checks and messages. Bad input raises :class:`BadInputError` (the CLI's exit 2) with the CLI's
"file: field: reason" message; a failure while running raises :class:`RunError` (exit 1).

Frames from Python, no files: :class:`Detector` finds AprilTags (and, given a camera and the
tags' size, poses each) in a numpy image; :class:`Tracker` runs the overlay pipeline's own
detection and pose stages on one frame after another and returns each target's pose with its
track state, as ``artrack overlay`` would on the same frames.
"""

import json as _json
import numbers as _numbers
import os as _os

import numpy as _np

from ._artrack import (  # noqa: F401  (re-exported)
    Camera,
    PoseResult,
    TagDetection,
    __version__,
    match_points,
    nll,
    npl,
    oi,
    planar,
    posit,
    solve,
    solve_json,
)
from . import _artrack

__all__ = [
    "Camera", "PoseResult", "TagDetection", "Detector", "Tracker", "solve", "posit", "npl",
    "nll", "oi", "planar", "match_points", "solve_json", "overlay", "OverlayResult", "FramePose", "Error", "BadInputError",
    "RunError", "Cancelled", "write_tum", "__version__",
]


class Error(Exception):
    """Base of the errors the pipeline raises."""


class BadInputError(Error, ValueError):
    """Bad input (the CLI's exit 2): the message names the file and the field."""


class RunError(Error, RuntimeError):
    """A failure while running (the CLI's exit 1): renderer, disk, or no target ever seen."""


class Cancelled(Error):
    """The progress callback returned False: the run stopped and wrote nothing."""


class FramePose:
    """One target in one frame: a row of poses.csv (:func:`overlay`) or of
    :meth:`Tracker.track`.

    ``R``, ``t`` and ``rvec`` are cam_from_target (X_cam = R X_target + t), None when
    ``status`` is not ``ok``."""

    __slots__ = {
        "frame": "The frame's index (decoded frames from 0; Tracker: frames tracked before it).",
        "time_s": "The frame's time in seconds (frame / fps; Tracker: the time_s given, or None).",
        "target": "The target's name; 'family/ID' for one tag of a tag_family target.",
        "status": "ok, not_seen, too_few, degenerate, not_converged or invalid_input.",
        "method": "How the pose was found: posit, planar, planar_oi, ..., match_oi, edges_oi.",
        "R": "Rotation cam_from_target, 3 x 3 numpy array, or None.",
        "t": "Translation cam_from_target, (3,), the scene's units, or None.",
        "rvec": "R as a Rodrigues vector (OpenCV's rvec), (3,), or None.",
        "rms_px": "Reprojection RMS of the target's points, pixels, or None.",
        "points": "Points (or lines) the pose rests on.",
        "track": "acquired, tracked, lost, reacquired, uncertain or '' (see docs/REFERENCE.md).",
        "predicted_error": "NPL's predicted relative error at assumed_noise_px, or None.",
        "confidence": "Edge-tracked objects: the evidence score the track state rests on "
                      "(0..1); None elsewhere.",
        "covariance": "Tags, boards, chessboards when ok: the pose's 6 x 6 first-order covariance "
                      "over (wx, wy, wz, tx, ty, tz), the rotation error as small angles about the "
                      "camera's axes (radians) then the error of t (scene units), at the corner "
                      "noise in pixels the target's residuals show; None elsewhere.",
    }

    def __init__(self, row):
        for key in self.__slots__:
            value = row[key]
            if key in ("R", "t", "rvec") and value is not None:
                value = _np.asarray(value, dtype=float)
            setattr(self, key, value)

    @property
    def ok(self):
        """status == 'ok'."""
        return self.status == "ok"

    def __repr__(self):
        return (f"FramePose(frame={self.frame}, target={self.target!r}, status={self.status!r}, "
                f"track={self.track!r})")


class OverlayResult:
    """What :func:`overlay` returns.

    ``poses``: every :class:`FramePose` in frame order (the rows of poses.csv);
    ``timing``: the whole timing report (timing.json as a dict); ``summary``: its summary
    (frames, fps, steady-state stage times, bound_fps); ``targets``: per target, frames with a
    pose, acquisitions, losses, jitter, flips; ``files``: the paths written."""

    def __init__(self, rows, timing_text, files):
        self.poses = [FramePose(r) for r in rows]
        self.timing = _json.loads(timing_text) if timing_text else {}
        self.summary = self.timing.get("summary", {})
        self.targets = self.timing.get("targets", {})
        self.files = files

    def target_names(self):
        """The targets of the rows (sorted)."""
        return sorted({p.target for p in self.poses})

    def trajectory(self, target):
        """The frames where ``target`` has a pose: dict of numpy arrays ``frame`` (N,),
        ``time_s`` (N,), ``R`` (N, 3, 3), ``t`` (N, 3) (cam_from_target)."""
        rows = [p for p in self.poses if p.target == target and p.ok]
        return {
            "frame": _np.array([p.frame for p in rows], dtype=int),
            "time_s": _np.array([p.time_s for p in rows], dtype=float),
            "R": _np.array([p.R for p in rows], dtype=float).reshape(-1, 3, 3),
            "t": _np.array([p.t for p in rows], dtype=float).reshape(-1, 3),
        }

    def write_tum(self, path, target):
        """Writes ``target``'s trajectory as ``artrack overlay --tum`` does (the camera in the
        target's frame, ``timestamp tx ty tz qx qy qz qw``)."""
        traj = self.trajectory(target)
        write_tum(path, traj["time_s"], traj["R"], traj["t"], target=target)

    def __repr__(self):
        return (f"OverlayResult(frames={self.summary.get('frames')}, "
                f"targets={self.target_names()}, fps={self.summary.get('fps')})")


def _quaternion_xyzw(R):
    # Shepperd's method on the largest diagonal term, as Eigen's Quaternion(Matrix3) does; w >= 0.
    m = _np.asarray(R, dtype=float)
    tr = _np.trace(m)
    if tr > 0:
        s = 2.0 * _np.sqrt(tr + 1.0)
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    else:
        i = int(_np.argmax(_np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * _np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        q = [0.0, 0.0, 0.0, (m[k, j] - m[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (m[j, i] + m[i, j]) / s
        q[k] = (m[k, i] + m[i, k]) / s
    q = _np.array(q)
    return -q if q[3] < 0 else q


def write_tum(path, time_s, R, t, target="target"):
    """Writes cam_from_target poses (R: N x 3 x 3, t: N x 3) as a TUM trajectory: each line
    ``timestamp tx ty tz qx qy qz qw`` of the camera in the target's frame (the inverse pose)."""
    R = _np.asarray(R, dtype=float).reshape(-1, 3, 3)
    t = _np.asarray(t, dtype=float).reshape(-1, 3)
    lines = [f"# artrack {__version__}: camera trajectory in the frame of target {target} "
             "(timestamp tx ty tz qx qy qz qw)\n"]
    for ts, r, tr in zip(time_s, R, t):
        position = -r.T @ tr
        q = _quaternion_xyzw(r.T)
        lines.append(f"{ts:.6f} " + " ".join(f"{v:.9g}" for v in (*position, *q)) + "\n")
    tmp = f"{path}.partial-{_os.getpid()}"
    with open(tmp, "w") as f:
        f.writelines(lines)
    _os.replace(tmp, path)


def overlay(video=None, calib=None, scene=None, out="out/overlay.mp4", poses=None, timing=None,
            tum=None, frames=None, progress=None, **options):
    """Runs ``artrack overlay`` in this process and returns an :class:`OverlayResult`.

    ``video``, ``calib``, ``scene``: as the CLI's options (None: the bundled sample).
    ``out``: the overlaid video; ``poses`` and ``timing`` default to ``poses.csv`` and
    ``timing.json`` beside it; ``tum``: also write TUM trajectories (one per target when the
    scene has several: ``<stem>_<target><ext>``). ``frames``: "START:END" or (start, end), end
    exclusive, either may be None. ``progress``: called as ``progress(done, total)`` after each
    frame (total None when unknown); returning False cancels (:class:`Cancelled`), an
    exception it raises cancels and propagates, and so does Ctrl-C. Other keywords: ``codec``,
    ``family``, ``quad_decimate``, ``quad_sigma``, ``detector_threads``, ``refine_edges``,
    ``decode_sharpening``, ``max_hamming``, ``refine_corners``, ``gl_backend``,
    ``assumed_noise_px``, ``draw_evidence``, ``sequential``, ``smooth``, ``smooth_lag``,
    ``covariance`` (poses.csv's ``cov_*`` columns), ``guided_detection`` (False: ``--no-guided-detection``), ``full_scan_every`` (the CLI's options, dashes as
    underscores)."""
    known = {"codec", "family", "quad_decimate", "quad_sigma", "detector_threads", "refine_edges",
             "decode_sharpening", "max_hamming", "refine_corners", "gl_backend",
             "assumed_noise_px", "draw_evidence", "sequential", "smooth", "smooth_lag",
             "covariance", "guided_detection", "full_scan_every"}
    unknown = sorted(set(options) - known)
    if unknown:
        raise TypeError(f"overlay() got unknown option(s): {', '.join(unknown)}")
    folder = _os.path.dirname(_os.fspath(out))
    args = dict(options)
    args.update(
        video=_path(video), calib=_path(calib), scene=_path(scene), out=_os.fspath(out),
        poses=_path(poses) or _os.path.join(folder, "poses.csv"),
        timing=_path(timing) or _os.path.join(folder, "timing.json"), tum=_path(tum))
    if frames is not None:
        if isinstance(frames, str):
            args["frames"] = frames
        else:
            start, end = frames
            for value in (start, end):
                # int(0.5) would be 0: a frame number is an integer or nothing.
                if value is not None and (isinstance(value, bool) or
                                          not isinstance(value, _numbers.Integral)):
                    raise TypeError(f"frames: start and end must be integers or None, got "
                                    f"{type(value).__name__}")
            args["frames"] = f"{'' if start is None else int(start)}:" \
                             f"{'' if end is None else int(end)}"
    try:
        code, log, rows, timing_text, tum_files = _artrack._run_overlay(args, progress)
    except ValueError as e:  # an option the module itself refused (frames, assumed_noise_px)
        raise BadInputError(str(e)) from None
    messages = [line for line in log.splitlines() if line.strip()]
    if code == 0:
        files = [args["out"], args["poses"], args["timing"], *tum_files]
        return OverlayResult(rows, timing_text, files)
    # The closing "overlay: N frames ... -> files" line is not part of an error.
    errors = [m for m in messages if not (m.startswith("overlay: ") and " -> " in m)]
    message = "\n".join(errors) or f"artrack overlay exited {code}"
    if code == 2:
        raise BadInputError(message)
    if code == _artrack.EXIT_CANCELLED:
        raise Cancelled(message)
    raise RunError(message)


_DETECTOR_OPTIONS = ("quad_decimate", "quad_sigma", "detector_threads", "refine_edges",
                     "decode_sharpening", "max_hamming", "refine_corners")


def _one_of(name, value, alias, alias_value, default):
    # pupil-apriltags' spelling of an option (families, nthreads) is taken too, not both.
    if alias_value is None:
        return value
    if value != default:
        raise TypeError(f"{name} and {alias}: give one of them")
    return alias_value


class Detector:
    """AprilTag detection on numpy images: libapriltag 3 with artrack's corner re-fit, as the
    pipeline detects (docs/REFERENCE.md, "From Python").

    ``family``: one of libapriltag's families (tag36h11, tag25h9, tag16h5, tagStandard41h12,
    ...); the other keywords are the detector options of ``artrack overlay`` (dashes as
    underscores). pupil-apriltags' ``families`` (a single family) and ``nthreads`` are taken
    for ``family`` and ``detector_threads``. Bad values raise ValueError, wrong types
    TypeError, each naming the option."""

    def __init__(self, family="tag36h11", *, quad_decimate=2.0, quad_sigma=0.0,
                 detector_threads=1, refine_edges=True, decode_sharpening=0.25, max_hamming=1,
                 refine_corners=True, families=None, nthreads=None):
        family = _one_of("family", family, "families", families, "tag36h11")
        if isinstance(family, str) and len(family.split()) > 1:
            raise ValueError(f"families: one family per Detector, got {family!r} (make one "
                             "Detector per family)")
        detector_threads = _one_of("detector_threads", detector_threads, "nthreads", nthreads, 1)
        values = locals()
        options = {"family": family, **{k: values[k] for k in _DETECTOR_OPTIONS}}
        self._detector = _artrack._Detector(options)

    @property
    def options(self):
        """The detector's options (a dict: family, quad_decimate, ...)."""
        return self._detector.options

    @property
    def family(self):
        """The tag family detected."""
        return self._detector.options["family"]

    def detect(self, image, camera=None, tag_size=None, *, estimate_tag_pose=None,
               camera_params=None):
        """The tags in ``image`` (a list of :class:`TagDetection`).

        ``image``: uint8, H x W grey or H x W x 3 BGR (OpenCV's order), read in place when its
        rows are packed. With ``camera`` (a :class:`Camera`, a 3 x 3 matrix K or ``(fx, fy,
        cx, cy)``) and ``tag_size`` (the black square's edge, in the unit the pose's ``t``
        should have; or a dict ``{id: size}``, ids not in it get no pose) each tag carries its
        ``pose``: both minima of the planar ambiguity (``pose`` and ``pose.alternative``),
        the residual in pixels. pupil-apriltags' ``estimate_tag_pose`` and ``camera_params``
        are taken too."""
        if camera_params is not None:
            if camera is not None:
                raise TypeError("camera and camera_params: give one of them")
            camera = camera_params
        if estimate_tag_pose is not None and not isinstance(estimate_tag_pose, bool):
            raise TypeError(f"estimate_tag_pose: must be True or False, got "
                            f"{type(estimate_tag_pose).__name__}")
        if estimate_tag_pose is False:
            camera = tag_size = None
        elif estimate_tag_pose and (camera is None or tag_size is None):
            raise ValueError("estimate_tag_pose: needs camera (or camera_params) and tag_size")
        return self._detector.detect(image, camera, tag_size)

    def __repr__(self):
        return f"Detector({', '.join(f'{k}={v!r}' for k, v in self.options.items())})"


class Tracker:
    """The overlay pipeline's detection and pose stages on frames you hand it, one at a time:
    the same frames give the same poses as ``artrack overlay`` (guided tag detection, each
    target's state: warm starts, the planar choice, acquisitions and losses).

    ``calib``: an OpenCV calibration file (its image size is then checked against the first
    frame) or a camera (a :class:`Camera`, a 3 x 3 matrix K or ``(fx, fy, cx, cy)``);
    ``scene``: a scene file (docs/REFERENCE.md, "Scene files"). ``family``: the scene's tag
    family unless given. The other keywords are ``artrack overlay``'s options of the same
    names. A calibration or scene that cannot be used raises :class:`BadInputError` with the
    CLI's message."""

    def __init__(self, calib, scene, *, family=None, quad_decimate=2.0, quad_sigma=0.0,
                 detector_threads=1, refine_edges=True, decode_sharpening=0.25, max_hamming=1,
                 refine_corners=True, guided_detection=True, full_scan_every=10,
                 assumed_noise_px=0.0):
        values = locals()
        options = {k: values[k] for k in (*_DETECTOR_OPTIONS, "guided_detection",
                                          "full_scan_every", "assumed_noise_px")}
        if family is not None:
            options["family"] = family
        if isinstance(calib, (str, bytes, _os.PathLike)):
            calib = _os.fsdecode(calib)
        if not isinstance(scene, (str, bytes, _os.PathLike)):
            raise TypeError(f"scene: must be the path of a scene file, got "
                            f"{type(scene).__name__}")
        try:
            self._tracker = _artrack._Tracker(calib, _os.fsdecode(scene), options)
        except ValueError as e:
            raise BadInputError(str(e)) from None

    def track(self, frame, time_s=None):
        """The next frame's poses: a list of :class:`FramePose`, one per target (a tag_family
        target: one per tag seen), in poses.csv's order, with ``track`` the target's track
        state. ``frame``: uint8, H x W x 3 BGR (as cv2 decodes) or H x W grey, of the same
        size every call; read in place when its rows are packed. ``time_s``: the frame's
        time, kept in the rows (None: none)."""
        return [FramePose(row) for row in self._tracker.track(frame, time_s)]

    @property
    def camera(self):
        """The :class:`Camera` poses are solved through."""
        return self._tracker.camera

    @property
    def frames(self):
        """How many frames were tracked."""
        return self._tracker.frames

    @property
    def family(self):
        """The tag family the detector looks for."""
        return self._tracker.family

    @property
    def target_names(self):
        """The scene's targets, in the scene's order."""
        return self._tracker.target_names

    def __repr__(self):
        return f"Tracker(targets={self.target_names!r}, frames={self.frames})"


def _path(p):
    return None if p is None else _os.fspath(p)
