"""The bindings' solvers against `artrack solve` on the same inputs: the same status, pose,
iterations and figures (the CLI and the module call the same core; what could differ is the
conversion at each boundary, which is what these tests pin down)."""

import json

import numpy as np
import pytest

import artrack
from conftest import cli_solve

FX, FY, CX, CY = 760.0, 740.0, 320.0, 240.0
DIST = [-0.12, 0.05, 0.001, -0.0005, 0.0]
CAMERA = artrack.Camera(FX, FY, CX, CY, dist=DIST)
CAMERA_JSON = {"fx": FX, "fy": FY, "cx": CX, "cy": CY, "dist": DIST}

# Pose agreement between two runs of the same code on numbers that went through JSON (printed
# with 17 digits) or through numpy: the same to rounding.
POSE_TOL = 1e-9


def random_rotation(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def tilt(rng, max_angle):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(0, max_angle)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def problem(rng, n, coplanar=False, noise_px=0.5):
    obj = rng.uniform(-0.1, 0.1, size=(n, 3))
    if coplanar:
        # A target seen from its front, tilted up to 60 degrees (a tag or a board in a video).
        obj[:4, :2] = [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]][:n]
        obj[:, 2] = 0
    R = random_rotation(rng) if not coplanar else tilt(rng, np.radians(60))
    t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(0.5, 0.9)])
    cam_pts = obj @ R.T + t
    if coplanar and np.any(cam_pts[:, 2] <= 0.1):
        return problem(rng, n, coplanar, noise_px)
    px = CAMERA.project(cam_pts) + rng.normal(scale=noise_px, size=(n, 2))
    return obj, px


def document(method, problems, keys=("object_points", "image_points"), **extra):
    """An `artrack solve` document for (object, image) array pairs."""
    return {"camera": CAMERA_JSON, "method": method, **extra,
            "problems": [{keys[0]: o.tolist(), keys[1]: i.tolist()} for o, i in problems]}


def assert_same(py, cli, where):
    assert py.status == cli["status"], where
    assert py.method == cli["method"], where
    assert py.iterations == cli["iterations"], where
    if "R" in cli:
        np.testing.assert_allclose(py.R, np.array(cli["R"]), atol=POSE_TOL, err_msg=where)
        np.testing.assert_allclose(py.t, np.array(cli["t"]), atol=POSE_TOL, err_msg=where)
        np.testing.assert_allclose(py.rvec, np.array(cli["rvec"]), atol=POSE_TOL, err_msg=where)
        if cli.get("reprojection_rms_px") is not None:
            assert py.residual_px == pytest.approx(cli["reprojection_rms_px"], abs=1e-9), where
    else:
        assert py.R is None, where
    if "predicted_error" in cli:
        assert py.predicted_error == pytest.approx(cli["predicted_error"], rel=1e-9), where
    else:
        assert py.predicted_error is None, where
    if "deformation" in cli:
        assert py.deformation == pytest.approx(cli["deformation"], rel=1e-9, abs=1e-12), where
    if "points_used" in cli:
        assert py.points_used == cli["points_used"], where
    if "covariance" in cli:
        cov = np.array(cli["covariance"])
        np.testing.assert_allclose(py.covariance, cov, rtol=1e-6,
                                   atol=1e-9 * np.abs(cov).max(), err_msg=where)
    else:
        assert py.covariance is None, where


METHODS = ["posit", "posit+oi", "npl", "npl+oi", "oi", "auto"]


@pytest.mark.parametrize("method", METHODS)
def test_point_solvers_agree_with_the_cli(method):
    rng = np.random.default_rng(7)
    problems = [problem(rng, n) for n in (4, 5, 6, 8, 12) for _ in range(4)]
    options = {"assumed_noise_px": 0.5}
    results = cli_solve(document(method, problems, options=options))
    ok = 0
    for k, ((o, i), cli) in enumerate(zip(problems, results)):
        py = artrack.solve(o, i, camera=CAMERA, method=method, **options)
        assert_same(py, cli, f"{method} problem {k}")
        ok += py.ok
    # Agreement is the point, failures included (OI may stop at its cap on 4 noisy points, in
    # both); but most of these problems are easy.
    assert ok >= 0.8 * len(problems)


@pytest.mark.parametrize("method", ["planar", "planar+oi", "auto"])
def test_planar_minima_agree_with_the_cli(method):
    rng = np.random.default_rng(11)
    problems = [problem(rng, n, coplanar=True) for n in (4, 6, 9) for _ in range(5)]
    for k, ((o, i), cli) in enumerate(zip(problems, cli_solve(document(method, problems)))):
        py = artrack.solve(o, i, camera=CAMERA, method=method)
        assert_same(py, cli, f"{method} problem {k}")
        if "alternative" in cli:
            alt = py.alternative
            assert alt is not None
            np.testing.assert_allclose(alt.R, np.array(cli["alternative"]["R"]), atol=POSE_TOL)
            np.testing.assert_allclose(alt.t, np.array(cli["alternative"]["t"]), atol=POSE_TOL)
            assert alt.residual_px == pytest.approx(cli["alternative"]["reprojection_rms_px"])


def test_covariance_is_6x6_at_the_residuals_noise_or_the_stated_one():
    rng = np.random.default_rng(11)
    tag = problem(rng, 4, coplanar=True)
    for n, (o, i) in ((4, tag), (8, problem(rng, 8))):
        r = artrack.solve(o, i, camera=CAMERA)
        assert r.ok
        c = r.covariance
        assert isinstance(c, np.ndarray) and c.shape == (6, 6)
        np.testing.assert_allclose(c, c.T, rtol=0, atol=1e-15 * np.abs(c).max())
        assert np.all(np.linalg.eigvalsh(c) > 0)
        # The residual's noise estimate, sqrt(N rms^2 / (2N - 6)), stated gives the same.
        sigma = np.sqrt(n * r.residual_px ** 2 / (2 * n - 6))
        stated = artrack.solve(o, i, camera=CAMERA, noise_px=sigma).covariance
        np.testing.assert_allclose(stated, c, rtol=1e-6, atol=1e-9 * np.abs(c).max())
        # A stated noise scales it by its square.
        np.testing.assert_allclose(artrack.solve(o, i, camera=CAMERA, noise_px=1.0).covariance,
                                   stated / sigma ** 2, rtol=1e-9)
    # Only solve() gives one (not the single-method functions), and only for a pose.
    assert artrack.planar(*tag, camera=CAMERA)[0].covariance is None
    assert artrack.solve(tag[0][:3], tag[1][:3], camera=CAMERA).covariance is None


def test_planar_gives_both_minima_best_first():
    rng = np.random.default_rng(3)
    for _ in range(20):
        o, i = problem(rng, 4, coplanar=True, noise_px=0.3)
        best, solutions = artrack.planar(o, i, camera=CAMERA, refine=True)
        assert best.ok
        assert 1 <= len(solutions) <= 2
        np.testing.assert_allclose(solutions[0].R, best.R)
        if len(solutions) == 2:
            assert solutions[0].residual_px <= solutions[1].residual_px
            assert best.alternative is not None


def test_line_solvers_agree_with_the_cli():
    rng = np.random.default_rng(5)
    for method in ("nll", "nll+oi"):
        problems = []
        for _ in range(6):
            n = 6
            a = rng.uniform(-0.1, 0.1, size=(n, 3))
            b = a + rng.normal(size=(n, 3)) * 0.08
            R, t = random_rotation(rng), np.array([0.01, -0.02, 0.7])
            pa = CAMERA.project(a @ R.T + t) + rng.normal(scale=0.3, size=(n, 2))
            pb = CAMERA.project(b @ R.T + t) + rng.normal(scale=0.3, size=(n, 2))
            problems.append((np.hstack([a, b]), np.hstack([pa, pb])))
        doc = document(method, problems, keys=("object_lines", "image_lines"))
        for k, ((o, i), cli) in enumerate(zip(problems, cli_solve(doc))):
            py = artrack.solve(o, i, camera=CAMERA, method=method)
            assert_same(py, cli, f"{method} problem {k}")
            py2 = artrack.nll(o, i, camera=CAMERA, refine=(method == "nll+oi"))
            np.testing.assert_allclose(py2.R, py.R, atol=POSE_TOL)


def test_match_points_agrees_with_the_cli_and_finds_the_assignment():
    rng = np.random.default_rng(9)
    problems, truths = [], []
    for _ in range(10):
        o, i = problem(rng, 6, noise_px=0.3)
        order = rng.permutation(6)
        spurious = i.mean(axis=0) + rng.normal(scale=30, size=(1, 2))
        shuffled = np.vstack([i[order], spurious])
        truths.append(np.argsort(order))
        problems.append((o, shuffled))
    doc = {"camera": CAMERA_JSON,
           "problems": [{"match": True, "object_points": o.tolist(), "image_points": i.tolist()}
                        for o, i in problems]}
    right = 0
    for k, ((o, i), cli, truth) in enumerate(zip(problems, cli_solve(doc), truths)):
        py = artrack.match_points(o, i, camera=CAMERA)
        assert py.status == cli["status"]
        assert py.bases_tried == cli["bases_tried"]
        if py.ok:
            assert list(py.assignment) == cli["assignment"]
            np.testing.assert_allclose(py.R, np.array(cli["R"]), atol=POSE_TOL)
            right += list(py.assignment) == list(truth)
    assert right >= 9


def test_warm_starts_and_initial_poses_take_results_or_pairs():
    rng = np.random.default_rng(1)
    o, i = problem(rng, 8)
    first = artrack.posit(o, i, camera=CAMERA)
    assert first.ok
    again = artrack.posit(o, i, camera=CAMERA, warm_start=first)
    assert again.ok and again.iterations <= first.iterations
    refined = artrack.oi(o, i, camera=CAMERA, initial=(first.R, first.t))
    assert refined.ok and refined.residual_px <= first.residual_px + 1e-9
    with pytest.raises(ValueError, match="initial"):
        artrack.oi(o, i, camera=CAMERA, initial="nope")


def test_normalized_input_without_a_camera():
    rng = np.random.default_rng(2)
    o, px = problem(rng, 6, noise_px=0)
    xy = CAMERA.normalized_from_pixel(px)
    a = artrack.solve(o, xy, method="npl+oi")
    b = artrack.solve(o, px, camera=CAMERA, method="npl+oi")
    np.testing.assert_allclose(a.R, b.R, atol=1e-9)
    assert a.residual_px is None and b.residual_px < 1e-6


def test_camera_model_round_trips_and_matches_the_pinhole_formula():
    rng = np.random.default_rng(4)
    px = rng.uniform([0, 0], [640, 480], size=(50, 2))
    back = CAMERA.pixel_from_normalized(CAMERA.normalized_from_pixel(px))
    np.testing.assert_allclose(back, px, atol=1e-6)
    plain = artrack.Camera(FX, FY, CX, CY)
    pts = rng.uniform([-0.2, -0.2, 0.5], [0.2, 0.2, 1.5], size=(20, 3))
    uv = (pts[:, :2] / pts[:, 2:]) * [FX, FY] + [CX, CY]
    np.testing.assert_allclose(plain.project(pts), uv, atol=1e-9)
    np.testing.assert_allclose(plain.K, [[FX, 0, CX], [0, FY, CY], [0, 0, 1]])
    assert CAMERA.has_distortion and not plain.has_distortion
    cam, w, h = artrack.Camera.from_file(f"{__import__('conftest').SAMPLE}/calib.yml")
    assert (w, h) == (640, 480) and cam.fx > 0


def test_bad_arguments_name_the_argument_and_match_the_cli_messages():
    o = np.zeros((5, 3))
    with pytest.raises(ValueError,
                       match=r"image: must be an N x 2 array \(or N x 1 x 2\), got shape \(5, 3\)"):
        artrack.solve(o, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"object\[1\]\[2\]: must be finite"):
        bad = np.ones((5, 3))
        bad[1, 2] = np.nan
        artrack.posit(bad, np.zeros((5, 2)))
    with pytest.raises(ValueError, match="method: must be one of"):
        artrack.solve(o, np.zeros((5, 2)), method="magic")
    with pytest.raises(ValueError, match="fx"):
        artrack.Camera(-1, 700)
    # Options: the CLI's own checks and words.
    r = __import__("conftest").run_cli(
        ["solve"], stdin=json.dumps({"camera": {"fx": 700, "fy": 700},
                                     "options": {"max_iterations": 0}, "problems": []}))
    assert r.returncode == 2
    cli_message = r.stderr.strip().split(": ", 1)[1]  # without the input's name
    with pytest.raises(ValueError) as e:
        artrack.solve(o, np.zeros((5, 2)), camera=CAMERA, max_iterations=0)
    assert str(e.value) == cli_message
    # The solvers' own options checks name the field and its range.
    with pytest.raises(ValueError, match=r"^max_iterations must be >= 1 \(got 0\)$"):
        artrack.posit(o, np.zeros((5, 2)), max_iterations=0)
    with pytest.raises(ValueError, match=r"^max_linear_points must be >= 4 \(got 3\)$"):
        artrack.npl(o, np.zeros((5, 2)), max_linear_points=3)
    with pytest.raises(ValueError, match=r"^confirm must be >= 1 \(got 0\)$"):
        artrack.match_points(o, np.zeros((5, 2)), confirm=0)
    with pytest.raises(ValueError, match="options.bogus: is not a known option"):
        artrack.solve(o, np.zeros((5, 2)), bogus=1)
    with pytest.raises(ValueError, match="calib.yml"):
        artrack.Camera.from_file("/nonexistent/calib.yml")


def test_point_sets_are_real_two_dimensional_arrays_for_every_solver():
    # A 1-D array was one point for posit and oi (a status) but raised in solve; complex
    # numbers were cast to real without a word.
    for solver in (artrack.solve, artrack.posit, artrack.oi, artrack.npl):
        with pytest.raises(ValueError, match=r"object: must be an N x 3 array \(or N x 1 x 3\), "
                                             r"got shape \(3,\)"):
            solver(np.zeros(3), np.zeros((1, 2)))
        with pytest.raises(TypeError, match="object: complex numbers are not points"):
            solver(np.ones((5, 3), dtype=complex), np.zeros((5, 2)))
        with pytest.raises(TypeError, match="image: must be an array of numbers"):
            solver(np.ones((5, 3)), [["a", "b"]] * 5)
    # The camera's conversions still take a single point.
    assert CAMERA.normalized_from_pixel(np.array([CX, CY])).shape == (1, 2)


def test_geometric_failures_are_statuses_not_exceptions():
    line = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]], dtype=float)
    r = artrack.solve(line, np.random.default_rng(0).normal(size=(4, 2)))
    assert r.status == "degenerate" and r.R is None and r.message
    r = artrack.posit(np.zeros((2, 3)), np.zeros((2, 2)))
    assert r.status == "too_few"


def test_solve_json_is_the_cli():
    doc = json.dumps({"camera": CAMERA_JSON, "problems": [
        {"object_points": [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]],
         "image_points": [[320, 240], [400, 240], [320, 320], [330, 250]]}]})
    code, out, err = artrack.solve_json(doc)
    r = __import__("conftest").run_cli(["solve"], stdin=doc)
    assert code == r.returncode == 0 and err == ""
    a, b = json.loads(out)["results"][0], json.loads(r.stdout)["results"][0]
    a.pop("solve_us"), b.pop("solve_us")
    assert a == b
