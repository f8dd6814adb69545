"""The package as tools see it: signatures inspect reads, stubs that say the same, attribute
docstrings, py.typed; and the arguments cv2 users pass: camera=K or (fx, fy, cx, cy), N x 1 x 2
point arrays, with errors that name the argument."""

import ast
import inspect
import os
import subprocess
import sys

import numpy as np
import pytest

import artrack
from artrack import _artrack

PACKAGE = os.path.dirname(artrack.__file__)


def public_callables():
    """(qualified name, object) of every public function, class and method of the package."""
    for name in artrack.__all__:
        obj = getattr(artrack, name)
        if inspect.isclass(obj):
            if issubclass(obj, BaseException):
                continue
            yield name, obj
            for attr, member in vars(obj).items():
                if attr.startswith("_") or isinstance(member, property):
                    continue
                if callable(member) or isinstance(member, (staticmethod, classmethod)):
                    yield f"{name}.{attr}", getattr(obj, attr)
        elif callable(obj):
            yield name, obj


def test_inspect_reads_every_signature():
    # inspect.signature(artrack.solve) raised "no signature found for builtin" before.
    names = []
    for name, obj in public_callables():
        if name in ("PoseResult", "TagDetection"):  # made by the module, not by users
            continue
        sig = inspect.signature(obj)
        assert "args" not in sig.parameters and "kwargs" not in sig.parameters, (name, sig)
        names.append(name)
    assert {"solve", "Camera", "Camera.project", "Camera.from_matrix", "Detector",
            "Detector.detect", "Tracker", "Tracker.track", "overlay"} <= set(names)
    assert str(inspect.signature(artrack.solve)) == (
        "(object, image, camera=None, method='auto', **options)")
    assert str(inspect.signature(artrack.Camera)) == "(fx, fy, cx=0.0, cy=0.0, dist=None)"
    assert str(inspect.signature(artrack.Camera(1, 1).project)) == "(points)"


def stub_functions():
    """name -> ast.FunctionDef of every function and method in __init__.pyi."""
    tree = ast.parse(open(os.path.join(PACKAGE, "__init__.pyi")).read())
    out = {}
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            out[node.name] = node
        elif isinstance(node, ast.ClassDef):
            out[node.name] = node
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    out[f"{node.name}.{item.name}"] = item
    return out


def stub_parameters(fn):
    a = fn.args
    params = []
    positional = a.posonlyargs + a.args
    defaults = [None] * (len(positional) - len(a.defaults)) + a.defaults
    for arg, default in zip(positional, defaults):
        params.append((arg.arg, "positional",
                       inspect.Parameter.empty if default is None else ast.literal_eval(default)))
    for arg, default in zip(a.kwonlyargs, a.kw_defaults):
        params.append((arg.arg, "keyword",
                       inspect.Parameter.empty if default is None else ast.literal_eval(default)))
    if a.kwarg:
        params.append((a.kwarg.arg, "var_keyword", inspect.Parameter.empty))
    if params and params[0][0] == "self":
        params = params[1:]
    return params


def runtime_parameters(sig):
    kinds = {inspect.Parameter.POSITIONAL_OR_KEYWORD: "positional",
             inspect.Parameter.POSITIONAL_ONLY: "positional",
             inspect.Parameter.KEYWORD_ONLY: "keyword",
             inspect.Parameter.VAR_KEYWORD: "var_keyword"}
    return [(p.name, kinds[p.kind], p.default) for p in sig.parameters.values()
            if p.name != "self"]


def test_stubs_say_what_inspect_reads():
    stubs = stub_functions()
    for name, obj in public_callables():
        assert name in stubs, f"{name} is not in __init__.pyi"
        if inspect.isclass(obj):
            if name in ("PoseResult", "TagDetection", "FramePose"):
                continue
            stub = stubs[f"{name}.__init__"]
        else:
            stub = stubs[name]
        assert stub_parameters(stub) == runtime_parameters(inspect.signature(obj)), name
    for name in artrack.__all__:
        assert name in stubs or name == "__version__", name
    assert os.path.isfile(os.path.join(PACKAGE, "py.typed"))


def test_attributes_have_docstrings():
    for cls in (artrack.Camera, artrack.PoseResult, artrack.TagDetection, artrack.FramePose):
        attributes = [a for a, m in vars(cls).items() if not a.startswith("_") and not callable(m)]
        assert len(attributes) >= 4, cls
        for a in attributes:
            doc = inspect.getdoc(getattr(cls, a))  # FramePose: its __slots__ dict
            assert doc and doc.strip() and "(self:" not in doc, f"{cls.__name__}.{a}"
    for name, obj in public_callables():
        assert obj.__doc__ and obj.__doc__.strip(), name
    # help() shows the signature line inspect reads, not pybind11's typed one.
    assert artrack.solve.__doc__.startswith("Pose from points")
    assert artrack.PoseResult.residual_px.__doc__.startswith("RMS reprojection error")


def test_python_defaults_are_the_pipelines():
    detector = inspect.signature(artrack.Detector).parameters
    for key, value in _artrack._default_detector_options().items():
        assert detector[key].default == pytest.approx(value), key
    tracker = inspect.signature(artrack.Tracker).parameters
    for key, value in _artrack._default_tracker_options().items():
        if key != "family":  # the scene's, unless given
            assert tracker[key].default == pytest.approx(value), key
    assert artrack.Detector().options == _artrack._default_detector_options()


CUBE = np.array([[x, y, z] for x in (0, .1) for y in (0, .1) for z in (0, .1)])


def test_camera_as_matrix_or_four_numbers_gives_the_same_pose():
    cam = artrack.Camera(800, 810, 320, 240)
    image = cam.project(CUBE + [0.02, -0.01, 0.6])
    ref = artrack.solve(CUBE, image, camera=cam)
    for camera in (cam.K, cam.K.tolist(), (800, 810, 320, 240), np.array([800., 810, 320, 240])):
        for solver in (artrack.solve, artrack.posit, artrack.npl, artrack.oi):
            r = solver(CUBE, image, camera=camera)
            assert r.ok and np.allclose(r.t, [0.02, -0.01, 0.6]), (solver, camera)
        assert np.array_equal(artrack.solve(CUBE, image, camera=camera).t, ref.t)
    # camera=K failed with pybind11's "incompatible function arguments" before.
    with pytest.raises(TypeError, match=r"camera: must be a Camera, a 3 x 3 matrix K or "
                                        r"\(fx, fy, cx, cy\), got str"):
        artrack.solve(CUBE, image, camera="cam")
    with pytest.raises(ValueError, match=r"camera: must be .*got shape \(2, 2\)"):
        artrack.solve(CUBE, image, camera=np.eye(2))
    with pytest.raises(ValueError, match="camera: a matrix K must be .*no skew"):
        artrack.solve(CUBE, image, camera=[[800, 2, 320], [0, 800, 240], [0, 0, 1]])
    with pytest.raises(ValueError, match="camera: .*fx"):
        artrack.solve(CUBE, image, camera=(0, 800, 320, 240))


def test_camera_from_opencv_matrix_and_distortion():
    K = np.array([[800., 0, 320], [0, 800, 240], [0, 0, 1]])
    dist = np.array([[-0.2, 0.05, 0.001, -0.002, 0.01]])  # OpenCV's 1 x 5 distCoeffs
    cam = artrack.Camera.from_matrix(K, dist)
    assert cam.dist == pytest.approx([-0.2, 0.05, 0.001, -0.002, 0.01])
    assert np.array_equal(cam.K, K)
    same = artrack.Camera(800, 800, 320, 240, dist=[-0.2, 0.05, 0.001, -0.002, 0.01])
    px = cam.project(CUBE + [0, 0, 0.6])
    assert np.array_equal(px, same.project(CUBE + [0, 0, 0.6]))
    with pytest.raises(ValueError, match="dist: at most 5 coefficients"):
        artrack.Camera.from_matrix(K, np.zeros(8))


def test_opencv_point_arrays_n_by_1_by_2():
    cam = artrack.Camera(800, 800, 320, 240)
    image = cam.project(CUBE + [0.02, -0.01, 0.6])
    ref = artrack.solve(CUBE, image, camera=cam)
    # cv2.projectPoints and findChessboardCorners give N x 1 x 2 (float32 as often as not).
    for img in (image[:, None, :], image[:, None, :].astype(np.float32)):
        r = artrack.solve(CUBE[:, None, :], img, camera=cam)
        assert r.ok and np.allclose(r.t, ref.t, atol=1e-5)
    assert np.array_equal(artrack.planar(CUBE[:4] * [1, 1, 0], image[:4, None])[0].status,
                          artrack.planar(CUBE[:4] * [1, 1, 0], image[:4])[0].status)
    assert np.array_equal(cam.normalized_from_pixel(image[:, None]),
                          cam.normalized_from_pixel(image))
    with pytest.raises(ValueError, match=r"image: must be an N x 2 array \(or N x 1 x 2\), "
                                         r"got shape \(8, 2, 1\)"):
        artrack.solve(CUBE, image[:, :, None], camera=cam)


def test_stubs_pass_mypy_stubtest(tmp_path):
    # mypy's own check of stubs against the runtime: names, signatures, properties, __all__.
    pytest.importorskip("mypy.stubtest", reason="python3-mypy not installed (scripts/setup.sh)")
    config = tmp_path / "mypy.ini"
    # The packaged scripts (_tools/) import Dask and matplotlib, which ship no stubs.
    config.write_text("[mypy]\nignore_missing_imports = True\ncache_dir = " + str(tmp_path) +
                      "\n[mypy-artrack._tools.*]\nignore_errors = True\n")
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(PACKAGE)
    r = subprocess.run([sys.executable, "-m", "mypy.stubtest", "artrack", "--mypy-config-file",
                        str(config), "--allowlist", os.path.join(here, "stubtest_allowlist.txt")],
                       cwd=root, env={**os.environ, "MYPYPATH": root}, capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


def test_scalar_arguments_of_the_wrong_type_name_the_argument():
    # pybind11's "incompatible function arguments" listed every overload and named none.
    o, i = np.zeros((4, 3)), np.zeros((4, 2))
    cases = [
        (lambda: artrack.posit(o, i, max_iterations="5"), "max_iterations: must be an integer"),
        (lambda: artrack.posit(o, i, max_iterations=5.0), "max_iterations: must be an integer"),
        (lambda: artrack.oi(o, i, weighting=3), "weighting: must be a string, got int"),
        (lambda: artrack.oi(o, i, tolerance="x"), "tolerance: must be a number, got str"),
        (lambda: artrack.planar(o, i, refine="x"), "refine: must be True or False, got str"),
        (lambda: artrack.npl(o, i, max_linear_points=None), "max_linear_points: must be an"),
        (lambda: artrack.match_points(o, i, gate_px="1"), "gate_px: must be a number"),
        (lambda: artrack.solve(o, i, method=None), "method: must be a string, got NoneType"),
        (lambda: artrack.Camera("600", 600), "fx: must be a number, got str"),
        (lambda: artrack.Camera.from_file(3), r"path: must be a path \(str or os.PathLike\)"),
        (lambda: artrack.solve_json(b"{}"[0]), "text: must be a string, got int"),
    ]
    for call, message in cases:
        with pytest.raises(TypeError, match=message):
            call()
