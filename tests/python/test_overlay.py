"""artrack.overlay() against `artrack overlay` on the same inputs: the same files, the same poses
in memory as in poses.csv, the same errors, and a progress callback that can stop the run."""

import csv
import os

import numpy as np
import pytest

import artrack
from conftest import DATA, SAMPLE, run_cli


def read_poses(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_overlay_writes_what_the_cli_writes(tmp_path):
    cli = run_cli(["overlay", "--no-progress", "--frames", "0:40", "--out",
                   str(tmp_path / "cli/overlay.mp4"), "--poses", str(tmp_path / "cli/poses.csv"),
                   "--timing", str(tmp_path / "cli/timing.json"),
                   "--tum", str(tmp_path / "cli/traj.txt")])
    assert cli.returncode == 0, cli.stderr
    calls = []
    res = artrack.overlay(out=tmp_path / "py/overlay.mp4", frames=(0, 40),
                          tum=tmp_path / "py/traj.txt",
                          progress=lambda done, total: calls.append((done, total)))
    assert sorted(os.listdir(tmp_path / "py")) == ["overlay.mp4", "poses.csv", "timing.json",
                                                    "traj.txt"]
    # The pose log is the same file, byte for byte: the same pipeline on the same frames.
    assert (tmp_path / "py/poses.csv").read_text() == (tmp_path / "cli/poses.csv").read_text()
    assert (tmp_path / "py/traj.txt").read_text() == (tmp_path / "cli/traj.txt").read_text()
    # ... and the rows in memory are that file's rows.
    rows = read_poses(tmp_path / "cli/poses.csv")
    assert len(res.poses) == len(rows) == 40
    for p, r in zip(res.poses, rows):
        assert (p.frame, p.target, p.status, p.method, p.track) == (
            int(r["frame"]), r["target"], r["status"], r["method"], r["track"])
        np.testing.assert_allclose(p.rvec, [float(r["rx"]), float(r["ry"]), float(r["rz"])],
                                   rtol=1e-7, atol=1e-9)
        np.testing.assert_allclose(p.t, [float(r["tx"]), float(r["ty"]), float(r["tz"])],
                                   rtol=1e-7, atol=1e-9)
        assert p.rms_px == pytest.approx(float(r["reprojection_rms_px"]), abs=1e-4)
        assert p.points == int(r["points"])
    assert res.summary["frames"] == 40
    assert res.targets["board"]["frames_with_pose"] == 40
    assert res.timing["input"]["width"] == 640
    # Progress: once per frame, in order, with the total known from the container.
    assert [c[0] for c in calls] == list(range(1, 41))
    assert all(c[1] == 40 for c in calls)
    traj = res.trajectory("board")
    assert traj["R"].shape == (40, 3, 3) and traj["t"].shape == (40, 3)


def test_write_tum_from_python_matches_the_cli_trajectory(tmp_path):
    res = artrack.overlay(out=tmp_path / "o.mp4", frames="0:15", tum=tmp_path / "cli_like.txt")
    res.write_tum(tmp_path / "py.txt", "board")
    a = np.loadtxt(tmp_path / "cli_like.txt")
    b = np.loadtxt(tmp_path / "py.txt")
    np.testing.assert_allclose(a, b, atol=1e-8)


def test_bad_input_raises_with_the_cli_message(tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text('{"targets": [{"name": "b", "type": "tag", "id": 0, "size": -1}]}')
    # The CLI takes no input from the sample once one is named: the sample's video and calib.
    cli = run_cli(["overlay", "--no-progress", "--scene", str(scene), "--out",
                   str(tmp_path / "cli/o.mp4"), "--video", os.path.join(SAMPLE, "sample.mp4"),
                   "--calib", os.path.join(SAMPLE, "calib.yml")])
    assert cli.returncode == 2
    with pytest.raises(artrack.BadInputError) as e:
        artrack.overlay(scene=scene, out=tmp_path / "py/o.mp4")
    assert str(e.value) == cli.stderr.strip()
    assert "scene.json" in str(e.value) and "size" in str(e.value)
    assert isinstance(e.value, ValueError)
    assert not (tmp_path / "py").exists() or not os.listdir(tmp_path / "py")
    with pytest.raises(artrack.BadInputError, match="frames"):
        artrack.overlay(out=tmp_path / "py/o.mp4", frames="5x:10")
    with pytest.raises(TypeError, match="quad_decimat"):
        artrack.overlay(out=tmp_path / "py/o.mp4", quad_decimat=2)


def test_wrong_types_are_type_errors_naming_the_option(tmp_path):
    # pybind11's own "RuntimeError: Unable to cast" before, and frames=(0.5, 3) ran from 0.
    with pytest.raises(TypeError, match="quad_decimate: must be a number, got str"):
        artrack.overlay(out=tmp_path / "o.mp4", frames="0:2", quad_decimate="x")
    with pytest.raises(TypeError, match="smooth: must be True or False"):
        artrack.overlay(out=tmp_path / "o.mp4", frames="0:2", smooth="yes")
    with pytest.raises(TypeError, match="smooth_lag: must be an integer"):
        artrack.overlay(out=tmp_path / "o.mp4", frames="0:2", smooth_lag=1.5)
    with pytest.raises(TypeError, match="frames: start and end must be integers"):
        artrack.overlay(out=tmp_path / "o.mp4", frames=(0.5, 3))
    with pytest.raises(TypeError, match="progress: must return True, False or None, got str"):
        artrack.overlay(out=tmp_path / "p/o.mp4", frames="0:3", sequential=True,
                        progress=lambda done, total: "go on")
    assert not (tmp_path / "p").exists() or os.listdir(tmp_path / "p") == []


def test_no_target_seen_is_a_run_error(tmp_path):
    scene = tmp_path / "scene.json"
    scene.write_text('{"targets": [{"name": "far", "type": "tag", "family": "tag36h11", '
                     '"id": 300, "size": 0.05}], "objects": []}')
    with pytest.raises(artrack.RunError, match="no target was seen"):
        artrack.overlay(scene=scene, out=tmp_path / "o.mp4", frames="0:5")


def test_progress_can_cancel_and_exceptions_propagate(tmp_path):
    with pytest.raises(artrack.Cancelled):
        artrack.overlay(out=tmp_path / "a/o.mp4", progress=lambda done, total: done < 5)
    assert not [f for f in os.listdir(tmp_path / "a") if f != ".keep"]

    class Stop(Exception):
        pass

    def boom(done, total):
        if done == 3:
            raise Stop("from the callback")

    with pytest.raises(Stop, match="from the callback"):
        artrack.overlay(out=tmp_path / "b/o.mp4", progress=boom, sequential=True)
    assert os.listdir(tmp_path / "b") == []


def test_detector_options_and_assumed_noise_pass_through(tmp_path):
    res = artrack.overlay(out=tmp_path / "o.mp4", frames="0:5", quad_decimate=1.0,
                          assumed_noise_px=0.5, sequential=True)
    assert res.timing["detector"]["quad_decimate"] == 1.0
    assert res.timing["pipelined"] is False
    assert all(p.predicted_error is not None and p.predicted_error > 0 for p in res.poses)
    with pytest.raises(artrack.BadInputError, match="family"):
        artrack.overlay(out=tmp_path / "x.mp4", frames="0:5", family="tag99h99")


def test_corner_object_targets_from_python(tmp_path):
    # ViSP's cube is in the Debian package the setup installs; without it, say so.
    video = "/usr/share/visp-images-data/ViSP-images/mbt/cube/image%04d.pgm"
    if not os.path.exists(video % 0):
        pytest.skip("visp-images-data not installed")
    res = artrack.overlay(video=video, calib=os.path.join(DATA, "visp_cube/calib.yml"),
                          scene=os.path.join(DATA, "visp_cube/scene.json"),
                          out=tmp_path / "cube.mp4", frames="0:30", covariance=True)
    assert sum(p.ok for p in res.poses) == 30
    # Edge-tracked poses carry their covariance (from the edge points), in Python and in
    # poses.csv's cov_* columns.
    assert all(p.covariance is not None and p.covariance.shape == (6, 6)
               and np.isfinite(p.covariance).all() and (np.diag(p.covariance) > 0).all()
               for p in res.poses)
    with open(tmp_path / "poses.csv") as f:
        rows = list(csv.DictReader(f))
    assert all(float(r["cov_noise_px"]) >= 0.05 and float(r["cov_tz_tz"]) > 0 for r in rows)
    # The evidence score behind each verdict (tags have none).
    assert all(0 <= p.confidence <= 1 for p in res.poses)
    assert all(p.confidence >= 0.7 for p in res.poses if p.track != "uncertain")
    board = artrack.overlay(out=tmp_path / "b.mp4", frames="0:3")
    assert all(p.confidence is None for p in board.poses)


def test_guidance_and_smoothing_options_pass_through(tmp_path):
    res = artrack.overlay(out=tmp_path / "o.mp4", frames="0:30", smooth=True,
                          full_scan_every=5)
    t = res.timing["tag_detection"]
    assert t["guided"] is True and t["full_scan_every"] == 5
    assert t["guided_frames"] + t["full_scans"] == 30 and t["guided_frames"] > 0
    assert res.timing["targets"]["board"]["smoothed"]["frames"] == 30
    with open(tmp_path / "poses.csv") as f:
        assert "smooth_rx" in f.readline()
    off = artrack.overlay(out=tmp_path / "p/o.mp4", frames="0:5", guided_detection=False)
    assert off.timing["tag_detection"]["guided_frames"] == 0
    with pytest.raises(artrack.BadInputError, match="full-scan-every"):
        artrack.overlay(out=tmp_path / "x.mp4", frames="0:5", full_scan_every=0)
    causal = artrack.overlay(out=tmp_path / "c/o.mp4", frames="0:30", smooth=True, smooth_lag=0)
    assert causal.timing["targets"]["board"]["smoothed"]["frames"] == 30
    with pytest.raises(artrack.BadInputError, match="smooth-lag"):
        artrack.overlay(out=tmp_path / "y.mp4", frames="0:5", smooth=True, smooth_lag=31)


def test_covariance_columns_are_the_rows_covariance(tmp_path):
    res = artrack.overlay(out=tmp_path / "o.mp4", frames="0:5", covariance=True)
    rows = read_poses(tmp_path / "poses.csv")
    axes = ("wx", "wy", "wz", "tx", "ty", "tz")
    names = [f"cov_{axes[i]}_{axes[j]}" for i in range(6) for j in range(i, 6)]
    with open(tmp_path / "poses.csv") as f:
        header = f.readline().strip().split(",")
    # Appended after the existing columns: readers by name or by position are unaffected.
    assert header[-22:] == ["cov_noise_px"] + names
    for p, r in zip(res.poses, rows):
        assert p.ok and p.covariance.shape == (6, 6)
        assert float(r["cov_noise_px"]) >= 0.05
        upper = [p.covariance[i, j] for i in range(6) for j in range(i, 6)]
        np.testing.assert_allclose([float(r[n]) for n in names], upper, rtol=1e-8)
        # Standard deviations of a 5 cm board's pose at 30-55 cm: well under a degree and a
        # centimetre.
        sd = np.sqrt(np.diag(p.covariance))
        assert np.all(sd[:3] < np.radians(1)) and np.all(sd[3:] < 0.01)
