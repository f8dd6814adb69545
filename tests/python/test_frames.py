"""Frames from Python, no files: artrack.Tracker against `artrack overlay` on the same frames
(the same poses, track states and methods), and artrack.Detector against the pipeline's own
detection and pose of a tag, used as pupil-apriltags is."""

import csv
import json
import os

import cv2
import numpy as np
import pytest

import artrack
from conftest import DATA, SAMPLE, run_cli

CALIB = os.path.join(SAMPLE, "calib.yml")
SCENE = os.path.join(SAMPLE, "scene.json")
VIDEO = os.path.join(SAMPLE, "sample.mp4")
CUBE = "/usr/share/visp-images-data/ViSP-images/mbt/cube/image%04d.pgm"


def sample_frames(count=None):
    cap = cv2.VideoCapture(VIDEO)
    frames = []
    while count is None or len(frames) < count:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    return frames


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def g9(v):
    # poses.csv's number format (reports.cpp: format_number, "%.9g").
    return "" if v is None else "%.9g" % v


def test_tracker_gives_the_cli_overlay_poses_on_every_frame_of_the_sample(tmp_path):
    cli = run_cli(["overlay", "--no-progress", "--out", str(tmp_path / "o.mp4"),
                   "--poses", str(tmp_path / "poses.csv"), "--timing", str(tmp_path / "t.json")])
    assert cli.returncode == 0, cli.stderr
    rows = read_csv(tmp_path / "poses.csv")
    tracker = artrack.Tracker(CALIB, SCENE)
    got = []
    for i, frame in enumerate(sample_frames()):
        got += tracker.track(frame, time_s=i / 30.0)
    assert tracker.frames == 300
    assert len(got) == len(rows) == 300
    for p, r in zip(got, rows):
        assert (str(p.frame), "%.6f" % p.time_s, p.target, p.status, p.method, str(p.points),
                p.track) == (r["frame"], r["time_s"], r["target"], r["status"], r["method"],
                             r["points"], r["track"])
        # Identical poses: the file's digits are the tracker's doubles, printed the same way.
        assert [g9(v) for v in (*p.rvec, *p.t)] + ["%.4f" % p.rms_px] == [
            r[k] for k in ("rx", "ry", "rz", "tx", "ty", "tz", "reprojection_rms_px")]
    # The sample has acquisitions and tracking, not only one state.
    assert {p.track for p in got} >= {"acquired", "tracked"}


def test_tracker_poses_are_overlays_bit_for_bit_and_frame_layouts_do_not_matter(tmp_path):
    frames = sample_frames(40)
    run = artrack.overlay(out=tmp_path / "o.mp4", frames="0:40")
    expected = run.poses

    def track_all(make):
        tracker = artrack.Tracker(CALIB, SCENE)
        return [p for f in frames for p in tracker.track(make(f))]

    layouts = {
        "bgr": lambda f: f,
        # What detection reads: the grey frame, as the pipeline converts it.
        "grey": lambda f: cv2.cvtColor(f, cv2.COLOR_BGR2GRAY),
        "grey HxWx1": lambda f: cv2.cvtColor(f, cv2.COLOR_BGR2GRAY)[:, :, None],
        # A frame inside a larger buffer (rows apart in memory): read in place.
        "crop of a larger buffer": lambda f: np.pad(f, ((3, 5), (7, 9), (0, 0)))[3:-5, 7:-9],
        # Layouts that cannot be read in place are copied: the same poses.
        "fortran order": np.asfortranarray,
        "every other column of a wider frame": lambda f: np.repeat(f, 2, axis=1)[:, ::2],
        "read only": lambda f: np.frombuffer(f.tobytes(), np.uint8).reshape(f.shape),
    }
    for name, make in layouts.items():
        got = track_all(make)
        assert len(got) == len(expected), name
        for p, e in zip(got, expected):
            assert (p.frame, p.target, p.status, p.method, p.track, p.points) == (
                e.frame, e.target, e.status, e.method, e.track, e.points), name
            assert np.array_equal(p.R, e.R) and np.array_equal(p.t, e.t), name
            assert p.rms_px == e.rms_px, name
            assert p.time_s is None


def test_tracker_follows_a_corner_object_as_the_overlay_does_from_grey_frames(tmp_path):
    if not os.path.exists(CUBE % 0):
        pytest.skip("visp-images-data not installed")
    calib = os.path.join(DATA, "visp_cube/calib.yml")
    scene = os.path.join(DATA, "visp_cube/scene.json")
    run = artrack.overlay(video=CUBE, calib=calib, scene=scene,
                          out=tmp_path / "cube.mp4", frames="0:20")
    tracker = artrack.Tracker(calib, scene)
    got = [p for i in range(20)
           for p in tracker.track(cv2.imread(CUBE % i, cv2.IMREAD_GRAYSCALE))]
    assert len(got) == len(run.poses) == 20
    for p, e in zip(got, run.poses):
        assert (p.status, p.method, p.track) == (e.status, e.method, e.track)
        assert np.array_equal(p.R, e.R) and np.array_equal(p.t, e.t)
        assert p.confidence == e.confidence


def test_tracker_takes_a_camera_instead_of_a_calibration_file():
    frames = sample_frames(5)
    by_file = artrack.Tracker(CALIB, SCENE)
    expected = [by_file.track(f) for f in frames]
    cam, _, _ = artrack.Camera.from_file(CALIB)
    for calib in (cam, cam.K, (cam.fx, cam.fy, cam.cx, cam.cy)):
        tracker = artrack.Tracker(calib, SCENE)
        for f, e in zip(frames, expected):
            (p,) = tracker.track(f)
            assert np.array_equal(p.t, e[0].t) and p.track == e[0].track
        assert tracker.camera.fx == 600 and tracker.target_names == ["board"]
        assert tracker.family == "tag36h11"


def test_tracker_errors_name_the_argument(tmp_path):
    tracker = artrack.Tracker(CALIB, SCENE)
    frame = sample_frames(1)[0]
    with pytest.raises(TypeError, match="frame: must be uint8"):
        tracker.track(frame.astype(np.float32))
    with pytest.raises(TypeError, match="frame: must be an H x W"):
        tracker.track("frame.png")
    with pytest.raises(ValueError, match=r"frame: must be .*got shape \(480, 640, 4\)"):
        tracker.track(np.zeros((480, 640, 4), np.uint8))
    with pytest.raises(ValueError, match="frame: is 320x240 but .*calib.yml is for 640x480"):
        tracker.track(np.zeros((240, 320), np.uint8))
    with pytest.raises(TypeError, match="time_s: must be a number"):
        tracker.track(frame, time_s="0")
    assert tracker.frames == 0  # nothing was tracked
    tracker.track(frame)
    # Given a camera, not a file, the first frame fixes the size.
    by_camera = artrack.Tracker(tracker.camera, SCENE)
    by_camera.track(frame)
    with pytest.raises(ValueError, match="frame: is 320x240, the first frame was 640x480"):
        by_camera.track(np.zeros((240, 320), np.uint8))
    with pytest.raises(artrack.BadInputError, match="nope.yml"):
        artrack.Tracker(tmp_path / "nope.yml", SCENE)
    with pytest.raises(artrack.BadInputError, match="nope.json"):
        artrack.Tracker(CALIB, tmp_path / "nope.json")
    with pytest.raises(artrack.BadInputError, match="uses tag family tag36h11 but the detector "
                                                    "looks for tag25h9"):
        artrack.Tracker(CALIB, SCENE, family="tag25h9")
    with pytest.raises(artrack.BadInputError, match="full_scan_every"):
        artrack.Tracker(CALIB, SCENE, full_scan_every=0)
    with pytest.raises(TypeError, match="quad_decimate: must be a number, got str"):
        artrack.Tracker(CALIB, SCENE, quad_decimate="2")
    with pytest.raises(TypeError, match="full_scan_every: must be an integer, got float"):
        artrack.Tracker(CALIB, SCENE, full_scan_every=2.5)
    with pytest.raises(TypeError, match="scene: must be the path of a scene file"):
        artrack.Tracker(CALIB, {"targets": []})
    with pytest.raises(TypeError, match="calib: must be a Camera, a 3 x 3 matrix K"):
        artrack.Tracker(object(), SCENE)
    with pytest.raises(TypeError, match="unexpected keyword argument 'quad_decimat'"):
        artrack.Tracker(CALIB, SCENE, quad_decimat=2)


def family_scene(tmp_path, size=0.05):
    path = tmp_path / "tags.json"
    path.write_text(json.dumps({"targets": [
        {"name": "tags", "type": "tag_family", "family": "tag36h11", "default_size": size}]}))
    return str(path)


def test_detector_finds_the_pipelines_tags_and_poses_them_as_the_pipeline_does(tmp_path):
    frame = sample_frames(1)[0]
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    cam, _, _ = artrack.Camera.from_file(CALIB)
    tags = artrack.Detector().detect(grey, camera=cam, tag_size=0.05)
    assert sorted(t.id for t in tags) == [0, 1, 2, 3]
    # Each tag as its own target (a tag_family scene): the pipeline's pose of a tag in its
    # first frame, bit for bit.
    rows = {p.target: p for p in artrack.Tracker(CALIB, family_scene(tmp_path)).track(frame)}
    assert sorted(rows) == ["tags/0", "tags/1", "tags/2", "tags/3"]
    for t in tags:
        row = rows[f"tags/{t.id}"]
        assert t.family == "tag36h11" and t.hamming == 0 and t.decision_margin > 20
        assert t.corners.shape == (4, 2) and t.center.shape == (2,)
        assert t.pose.ok and t.pose.method == row.method
        assert np.array_equal(t.pose.R, row.R) and np.array_equal(t.pose.t, row.t)
        assert t.pose.residual_px == row.rms_px < 0.5
        # Both minima of the planar ambiguity, the other one worse.
        assert t.pose.alternative is not None and t.pose.alternative.ok
        assert t.pose.alternative.residual_px >= t.pose.residual_px
        # corners: the tag frame's (-s/2,-s/2), (s/2,-s/2), (s/2,s/2), (-s/2,s/2) projected.
        s = 0.025
        model = np.array([[-s, -s, 0], [s, -s, 0], [s, s, 0], [-s, s, 0]])
        projected = cam.project(model @ t.pose.R.T + t.pose.t)
        assert np.abs(projected - t.corners).max() < 1.0
    # The same tags from the colour frame (converted as the pipeline converts).
    same = artrack.Detector().detect(frame)
    assert [(t.id, t.corners.tolist()) for t in same] == [(t.id, t.corners.tolist()) for t in tags]
    assert all(t.pose is None for t in same)


def test_detector_camera_forms_and_sizes_per_id():
    grey = cv2.cvtColor(sample_frames(1)[0], cv2.COLOR_BGR2GRAY)
    det = artrack.Detector(family="tag36h11", quad_decimate=1.0)
    cam = artrack.Camera(600, 600, 319.5, 239.5)
    ref = det.detect(grey, camera=cam, tag_size=0.05)
    for camera in (cam.K, cam.K.tolist(), (600, 600, 319.5, 239.5), np.array([600, 600, 319.5, 239.5])):
        got = det.detect(grey, camera=camera, tag_size=0.05)
        assert [t.pose.t.tolist() for t in got] == [t.pose.t.tolist() for t in ref]
    # A size per id; ids without one have no pose. A size in millimetres: t in millimetres.
    got = det.detect(grey, camera=cam, tag_size={0: 50.0, 3: 50.0})
    assert {t.id: t.pose is not None for t in got} == {0: True, 1: False, 2: False, 3: True}
    for t, r in zip(got, ref):
        if t.pose is not None:
            np.testing.assert_allclose(t.pose.t, 1000 * r.pose.t, rtol=1e-9)
    assert det.options["quad_decimate"] == 1.0 and det.family == "tag36h11"


def test_detector_used_as_pupil_apriltags_is():
    grey = cv2.cvtColor(sample_frames(1)[0], cv2.COLOR_BGR2GRAY)
    # pupil_apriltags.Detector's keywords and detect()'s, unchanged.
    at_detector = artrack.Detector(families="tag36h11", nthreads=1, quad_decimate=2.0,
                                   quad_sigma=0.0, refine_edges=1, decode_sharpening=0.25)
    tags = at_detector.detect(grey, estimate_tag_pose=True,
                              camera_params=(600.0, 600.0, 319.5, 239.5), tag_size=0.05)
    assert len(tags) == 4
    for tag in tags:
        assert tag.tag_family == "tag36h11" and tag.tag_id == tag.id
        assert tag.center.shape == (2,) and tag.corners.shape == (4, 2)
        assert tag.pose_R.shape == (3, 3) and tag.pose_t.shape == (3, 1)
        np.testing.assert_array_equal(tag.pose_t[:, 0], tag.pose.t)
        assert 0.2 < tag.pose_t[2, 0] < 1.0  # the board is tens of centimetres away
        assert np.allclose(tag.pose_R @ tag.pose_R.T, np.eye(3))
    assert all(t.pose is None for t in at_detector.detect(
        grey, estimate_tag_pose=False, camera_params=(600.0, 600.0, 319.5, 239.5), tag_size=0.05))
    with pytest.raises(ValueError, match="estimate_tag_pose: needs camera"):
        at_detector.detect(grey, estimate_tag_pose=True)
    with pytest.raises(ValueError, match="families: one family per Detector"):
        artrack.Detector(families="tag36h11 tag25h9")
    with pytest.raises(TypeError, match="family and families"):
        artrack.Detector("tag25h9", families="tag36h11")


def test_detector_errors_name_the_argument():
    det = artrack.Detector()
    grey = np.zeros((48, 64), np.uint8)
    assert det.detect(grey) == []
    with pytest.raises(TypeError, match="image: must be uint8 .*float64"):
        det.detect(grey.astype(float))
    with pytest.raises(ValueError, match=r"image: must be .*got shape \(64,\)"):
        det.detect(grey[0])
    with pytest.raises(TypeError, match="camera: must be a Camera, a 3 x 3 matrix K or "
                                        r"\(fx, fy, cx, cy\), got str"):
        det.detect(grey, camera="K", tag_size=0.05)
    with pytest.raises(ValueError, match=r"camera: .*got shape \(3,\)"):
        det.detect(grey, camera=(600, 600, 320), tag_size=0.05)
    with pytest.raises(ValueError, match="camera: a matrix K must be .*no skew"):
        det.detect(grey, camera=[[600, 1, 320], [0, 600, 240], [0, 0, 1]], tag_size=0.05)
    with pytest.raises(ValueError, match="tag_size: a pose needs the tag's size"):
        det.detect(grey, camera=(600, 600, 320, 240))
    with pytest.raises(ValueError, match="camera: a pose needs the camera"):
        det.detect(grey, tag_size=0.05)
    with pytest.raises(ValueError, match="tag_size: must be > 0"):
        det.detect(grey, camera=(600, 600, 320, 240), tag_size=-1)
    with pytest.raises(TypeError, match="tag_size: must be a number, got str"):
        det.detect(grey, camera=(600, 600, 320, 240), tag_size="5cm")
    with pytest.raises(ValueError, match="detector options: .*family"):
        artrack.Detector(family="tag99h99")
    with pytest.raises(TypeError, match="max_hamming: must be an integer, got float"):
        artrack.Detector(max_hamming=1.0)
    with pytest.raises(TypeError, match="refine_edges: must be True or False, got str"):
        artrack.Detector(refine_edges="yes")
