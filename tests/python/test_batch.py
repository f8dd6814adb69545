"""scripts/batch.py on a Dask LocalCluster: short clips of the bundled sample, one broken, one
that sees no target, ones that fail while running, an interrupted batch resumed, resume by
the entry's hash, the dashboard, an unreachable scheduler."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time

import pytest

from conftest import EXECUTABLE, SAMPLE, SOURCE_DIR

BATCH = os.path.join(SOURCE_DIR, "scripts", "batch.py")


def write_manifest(path, entries):
    with open(path, "w") as f:
        for e in entries:
            f.write(json.dumps(e) + "\n")


def sample_entry(id_, frames, **extra):
    e = {"id": id_, "video": os.path.join(SAMPLE, "sample.mp4"),
         "calib": os.path.join(SAMPLE, "calib.yml"), "scene": os.path.join(SAMPLE, "scene.json"),
         "options": ["--frames", frames]}
    e.update(extra)
    return e


def batch(*args, timeout=300):
    return subprocess.run([sys.executable, BATCH, *args, "--artrack", EXECUTABLE],
                          capture_output=True, text=True, timeout=timeout)


def staging_folders(out):
    return [n for n in os.listdir(out) if ".tmp-" in n]


def assert_complete(folder):
    for name in ("overlay.mp4", "poses.csv", "timing.json", "log.txt", "entry.json"):
        assert os.path.getsize(os.path.join(folder, name)) > 0, (folder, name)


def flaky_artrack(tmp_path):
    """An artrack that fails while running (exit 1, as a lost GL context would) for entry
    `doomed` always and for `flaky` the first time only; otherwise the real one."""
    wrapper = tmp_path / "artrack"
    wrapper.write_text(f"""#!/bin/sh
case "$*" in
  *.doomed.tmp-*) echo "overlay: render: the GL context was lost" >&2; exit 1 ;;
  *.flaky.tmp-*) if [ ! -e '{tmp_path}/flaked' ]; then touch '{tmp_path}/flaked'
                 echo "overlay: render: the GL context was lost" >&2; exit 1; fi ;;
esac
exec '{EXECUTABLE}' "$@"
""")
    wrapper.chmod(0o755)
    return str(wrapper)


def test_runs_retries_failures_and_not_deterministic_ones(tmp_path):
    no_target = tmp_path / "no_target.json"
    no_target.write_text('{"targets": [{"name": "far", "type": "tag", "family": "tag36h11", '
                         '"id": 300, "size": 0.05}], "objects": []}')
    # Relative paths are the manifest folder's: the broken entry names a video that is not there.
    write_manifest(tmp_path / "m.jsonl", [
        sample_entry("first", "0:20"),
        sample_entry("second", "20:45"),
        {"id": "broken", "video": "missing.mp4", "calib": os.path.join(SAMPLE, "calib.yml"),
         "scene": os.path.join(SAMPLE, "scene.json")},
        sample_entry("unseen", "0:5", scene=str(no_target)),
        sample_entry("flaky", "0:5"),
        sample_entry("doomed", "0:5"),
        sample_entry("poses_only", "0:5", options=["--frames", "0:5", "--no-video"]),
    ])
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, BATCH, str(tmp_path / "m.jsonl"), "--out-dir", str(out),
                        "--workers", "2", "--retries", "2", "--artrack", flaky_artrack(tmp_path)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 1, r.stderr
    summary = json.loads((out / "batch_summary.json").read_text())
    rows = {e["id"]: e for e in summary["entries"]}
    assert [e["id"] for e in summary["entries"]] == ["first", "second", "broken", "unseen",
                                                      "flaky", "doomed", "poses_only"]
    assert rows["first"]["status"] == "ok" and rows["first"]["frames"] == 20
    assert rows["second"]["status"] == "ok" and rows["second"]["frames"] == 25
    assert rows["first"]["targets_seen"] == ["board"]
    assert rows["first"]["frames_without_pose"] == 0 and rows["first"]["fps"] > 0
    assert rows["broken"]["status"] == "bad_input" and rows["broken"]["exit_code"] == 2
    assert rows["broken"]["attempts"] == 1
    assert "missing.mp4" in rows["broken"]["error"]
    # No target seen: its own exit code, and like bad input not retried (it would not change).
    assert rows["unseen"]["status"] == "no_target" and rows["unseen"]["exit_code"] == 3
    assert rows["unseen"]["attempts"] == 1
    assert "no target was seen" in rows["unseen"]["error"]
    # A failure while running is retried: once for the one that then succeeds, twice more
    # (three attempts) for the one that never does.
    assert rows["flaky"]["status"] == "ok" and rows["flaky"]["attempts"] == 2
    assert rows["doomed"]["status"] == "failed" and rows["doomed"]["exit_code"] == 1
    assert rows["doomed"]["attempts"] == 3
    assert rows["poses_only"]["status"] == "ok" and rows["poses_only"]["frames"] == 5
    assert sorted(os.listdir(out / "poses_only")) == ["entry.json", "log.txt", "poses.csv",
                                                       "timing.json"]
    assert summary["ok"] == 4 and summary["failed"] == 3
    assert_complete(out / "first")
    assert_complete(out / "second")
    assert_complete(out / "flaky")
    assert not (out / "broken").exists() and not (out / "unseen").exists()
    # A failed entry's log is kept, every attempt of it; none for those that succeeded.
    logs = out / "batch_logs"
    assert sorted(os.listdir(logs)) == ["broken.log", "doomed.log", "unseen.log"]
    assert "missing.mp4" in (logs / "broken.log").read_text()
    assert "tag36h11 tags found: 0 (5 frames)" in (logs / "unseen.log").read_text()
    doomed = (logs / "doomed.log").read_text()
    assert doomed.count("the GL context was lost") == 3 and "attempt 3, exit 1" in doomed
    assert rows["doomed"]["log"] == str(logs / "doomed.log")
    assert staging_folders(out) == []
    assert (out / "batch_summary.png").stat().st_size > 1000


def test_bad_manifests_are_refused_before_anything_runs(tmp_path):
    cases = {
        "not json": ("{oops\n", "m.jsonl:1: not valid JSON"),
        "missing field": ('{"id": "a", "video": "v.mp4", "calib": "c.yml"}\n',
                          "m.jsonl:1: scene: must be a non-empty string"),
        "path id": (json.dumps(sample_entry("../escape", "0:2")) + "\n",
                    "m.jsonl:1: id: must be a plain name"),
        "reserved option": (json.dumps(sample_entry("a", "0:2", options=["--out", "x.mp4"]))
                            + "\n", "m.jsonl:1: options: --out is set by the batch"),
        "duplicate": ((json.dumps(sample_entry("a", "0:2")) + "\n") * 2,
                      "m.jsonl:2: id: 'a' appears twice"),
        # Its folder would have taken the summary's name (an IsADirectoryError traceback).
        "reserved id": (json.dumps(sample_entry("batch_summary.json", "0:2")) + "\n",
                        "m.jsonl:1: id: 'batch_summary.json' is reserved"),
        "logs id": (json.dumps(sample_entry("batch_logs", "0:2")) + "\n",
                    "m.jsonl:1: id: 'batch_logs' is reserved"),
        "mistyped field": ('{"id": "a", "vidoe": "v.mp4", "calib": "c.yml", "scene": "s"}\n',
                           "m.jsonl:1: vidoe: is not a known field; did you mean 'video'?"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / "m.jsonl").write_text(text)
        r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out"))
        assert r.returncode == 2, name
        assert message in r.stderr, (name, r.stderr)
        assert not (tmp_path / "out").exists() or os.listdir(tmp_path / "out") == []


def test_one_batch_at_a_time_into_a_folder_and_only_its_own_staging_removed(tmp_path):
    import fcntl

    write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:2")])
    out = tmp_path / "out"
    out.mkdir()
    # Another batch's staging folder, while that batch holds the folder's lock.
    (out / ".a.tmp-0badc0de-12345678").mkdir()
    holder = os.open(out / ".batch.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(holder, fcntl.LOCK_EX)
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--no-chart")
    assert r.returncode == 2, r.stderr
    assert "is in use by another batch" in r.stderr
    assert (out / ".a.tmp-0badc0de-12345678").is_dir()
    assert not (out / "a").exists() and not (out / "batch_summary.json").exists()
    os.close(holder)  # that batch is gone: its staging folder is stale now
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--no-chart")
    assert r.returncode == 0, r.stderr
    assert staging_folders(out) == []
    assert_complete(out / "a")


def test_a_summary_that_cannot_be_written_is_one_line_and_no_temporary(tmp_path):
    write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:2")])
    out = tmp_path / "out"
    (out / "batch_summary.json" / "occupied").mkdir(parents=True)
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--no-chart")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert "cannot write the summary" in r.stderr
    assert [n for n in os.listdir(out) if "tmp" in n] == []
    assert_complete(out / "a")


def test_an_interrupted_batch_leaves_no_half_output_and_resumes(tmp_path):
    ids = [f"clip{i}" for i in range(5)]
    write_manifest(tmp_path / "m.jsonl", [sample_entry(i, "0:90") for i in ids])
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, BATCH, str(tmp_path / "m.jsonl"), "--out-dir",
                             str(out), "--workers", "1", "--artrack", EXECUTABLE],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        if out.exists() and any((out / i / "timing.json").exists() for i in ids):
            break
        time.sleep(0.05)
    else:
        proc.kill()
        pytest.fail("no entry finished within 120 s")
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    done_before = [i for i in ids if (out / i).exists()]
    assert 1 <= len(done_before) < len(ids), done_before
    for i in done_before:
        assert_complete(out / i)
    assert staging_folders(out) == []
    assert not (out / "batch_summary.json").exists()
    time.sleep(1)  # an overlay killed with its worker must not write anything afterwards
    assert staging_folders(out) == []

    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--workers", "1")
    assert r.returncode == 0, r.stderr
    rows = {e["id"]: e for e in json.loads((out / "batch_summary.json").read_text())["entries"]}
    for i in ids:
        assert rows[i]["status"] == ("skipped" if i in done_before else "ok"), rows[i]
        assert rows[i]["frames"] == 90
        assert_complete(out / i)


def test_sigterm_while_the_cluster_starts_is_one_line_and_143(tmp_path):
    # SIGTERM at several moments after the batch says what it will run: Dask is then being
    # imported or its local cluster started. Those hold the signal until the cluster is whole,
    # then stop as after any interrupt. (A KeyboardInterrupt inside them used to leave Dask's
    # own traceback, from about 0.5 s on.)
    for k, delay in enumerate((0.0, 0.3, 0.6, 1.0)):
        ids = [f"clip{i}" for i in range(2)]
        write_manifest(tmp_path / f"m{k}.jsonl", [sample_entry(i, "0:90") for i in ids])
        out = tmp_path / f"out{k}"
        log = tmp_path / f"stderr{k}.txt"
        with open(log, "w") as err_file:
            proc = subprocess.Popen([sys.executable, BATCH, str(tmp_path / f"m{k}.jsonl"),
                                     "--out-dir", str(out), "--workers", "1", "--artrack",
                                     EXECUTABLE],
                                    stdout=subprocess.DEVNULL, stderr=err_file, text=True)
            deadline = time.time() + 60
            while "to run" not in log.read_text() and time.time() < deadline:
                time.sleep(0.01)
            time.sleep(delay)
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=120)
        err = log.read_text()
        assert proc.returncode == 143, (delay, err)
        assert "Traceback" not in err, (delay, err)
        assert "interrupted" in err, (delay, err)
        assert not out.exists() or staging_folders(out) == [], delay


def test_sigterm_stops_a_batch_with_143_and_nothing_half_written(tmp_path):
    # SIGTERM once an entry is done: the same clean stop as Ctrl-C, with SIGTERM's exit code.
    ids = [f"clip{i}" for i in range(3)]
    write_manifest(tmp_path / "m.jsonl", [sample_entry(i, "0:90") for i in ids])
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, BATCH, str(tmp_path / "m.jsonl"), "--out-dir",
                             str(out), "--workers", "1", "--artrack", EXECUTABLE],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not any((out / i / "timing.json").exists() for i in ids) and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert staging_folders(out) == []
    assert not (out / "batch_summary.json").exists()
    for i in ids:
        if (out / i).exists():
            assert_complete(out / i)


def test_runs_on_a_running_scheduler_given_by_address(tmp_path):
    # A cluster started apart from the driver, on the loopback interface (as `dask scheduler`
    # and `dask worker` would be on other machines); the driver only gets its address.
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:10"), sample_entry("b", "10:20")])
        out = tmp_path / "out"
        r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--scheduler",
                  cluster.scheduler_address)
        assert r.returncode == 0, r.stderr
        rows = json.loads((out / "batch_summary.json").read_text())["entries"]
        assert [(e["id"], e["status"], e["frames"]) for e in rows] == [("a", "ok", 10),
                                                                        ("b", "ok", 10)]
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")


def test_slurm_without_dask_jobqueue_says_what_to_install(tmp_path):
    try:
        import dask_jobqueue  # noqa: F401
        pytest.skip("dask-jobqueue is installed here: the Slurm path would try to submit jobs")
    except ImportError:
        pass
    write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:2")])
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out"), "--cluster", "slurm")
    assert r.returncode == 2, r.stderr
    assert "dask-jobqueue" in r.stderr
    assert not (tmp_path / "out" / "a").exists()


def load_batch_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location("artrack_batch", BATCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_resume_hashes_the_model_a_scene_names_and_the_files_it_loads(tmp_path):
    # A corner_object's model (relative to the scene) and the .cao files it includes by
    # load(...) (relative to the including file) are part of the key: editing either runs the
    # entry again, nothing edited skips it; a missing include hashes as missing.
    mod = load_batch_module()
    scene_dir = tmp_path / "scene"
    (scene_dir / "parts").mkdir(parents=True)
    shutil.copy(os.path.join(SAMPLE, "scene.json"), scene_dir / "scene.json")
    scene = json.loads((scene_dir / "scene.json").read_text())
    scene.setdefault("targets", []).append(
        {"name": "box", "type": "corner_object", "model": "models/box.cao"})
    (scene_dir / "scene.json").write_text(json.dumps(scene))
    (scene_dir / "models").mkdir()
    (scene_dir / "models" / "box.cao").write_text(
        'V1\n# a box from its parts\nload("../parts/half.cao", t=[0, 0, 0], tu=[0, 0, 0])\n'
        "0\n0\n0\n0\n0\n0\n")
    (scene_dir / "parts" / "half.cao").write_text(
        'V1\nload("lid.cao")\n4\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0\n0\n1\n4 0 1 2 3\n0\n0\n0\n')
    (scene_dir / "parts" / "lid.cao").write_text("V1\n0\n0\n0\n0\n0\n0\n")
    entry = sample_entry("a", "0:10", scene=str(scene_dir / "scene.json"))
    entry.setdefault("options", [])

    def key():
        return mod.entry_key(entry, "1.0")

    first = key()
    assert key() == first  # unchanged: the same key, the entry is skipped
    files = [os.path.normpath(os.path.relpath(p, scene_dir))
             for p in mod._scene_files(entry["scene"])]
    at = files.index(os.path.join("models", "box.cao"))
    assert files[at + 1:at + 3] == [os.path.join("parts", "half.cao"),
                                    os.path.join("parts", "lid.cao")]
    with open(scene_dir / "models" / "box.cao", "a") as f:
        f.write("\n")
    edited_model = key()
    assert edited_model != first
    with open(scene_dir / "parts" / "lid.cao", "a") as f:
        f.write("# edited\n")
    edited_include = key()
    assert edited_include not in (first, edited_model)
    assert key() == edited_include
    (scene_dir / "parts" / "lid.cao").unlink()
    missing = key()  # no crash; a key of its own
    assert missing not in (first, edited_model, edited_include)
    # A model that includes itself is hashed once, not forever.
    (scene_dir / "parts" / "lid.cao").write_text('V1\nload("lid.cao")\n')
    assert len(mod._scene_files(entry["scene"])) == len(files)


def test_resume_goes_by_a_hash_of_the_inputs_options_and_version(tmp_path):
    scene_dir = tmp_path / "scene"
    scene_dir.mkdir()
    for name in ("scene.json", "texture.png"):
        shutil.copy(os.path.join(SAMPLE, name), scene_dir / name)
    entry = sample_entry("a", "0:10", scene=str(scene_dir / "scene.json"))
    out = tmp_path / "out"

    def run(entry, *extra):
        write_manifest(tmp_path / "m.jsonl", [entry])
        r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(out), "--no-chart",
                  "--no-dashboard", *extra)
        assert r.returncode == 0, r.stderr
        row = json.loads((out / "batch_summary.json").read_text())["entries"][0]
        return row["status"], row["frames"]

    assert run(entry) == ("ok", 10)
    assert run(entry) == ("skipped", 10)
    # The options changed: its old 10-frame result is not "skipped" but made again, in place.
    entry["options"] = ["--frames", "0:5"]
    assert run(entry) == ("ok", 5)
    assert run(entry) == ("skipped", 5)
    assert sorted(n for n in os.listdir(out) if n.startswith(".") and n != ".batch.lock") == []
    # The contents count, not the names: the scene edited, then a file the scene names.
    (scene_dir / "scene.json").write_text((scene_dir / "scene.json").read_text() + "\n")
    assert run(entry) == ("ok", 5)
    with open(scene_dir / "texture.png", "ab") as f:
        f.write(b"\0")
    assert run(entry) == ("ok", 5)
    assert run(entry) == ("skipped", 5)
    assert run(entry, "--force") == ("ok", 5)
    key = json.loads((out / "a" / "entry.json").read_text())["key"]
    assert len(key) == 64 and staging_folders(out) == []
    # A new artrack (another --version) makes it again too.
    other = tmp_path / "artrack_next"
    other.write_text(f"""#!/bin/sh
[ "$1" = --version ] && {{ echo 99.0.0; exit 0; }}
exec '{EXECUTABLE}' "$@"
""")
    other.chmod(0o755)
    write_manifest(tmp_path / "m.jsonl", [entry])
    r = subprocess.run([sys.executable, BATCH, str(tmp_path / "m.jsonl"), "--out-dir", str(out),
                        "--no-chart", "--no-dashboard", "--artrack", str(other)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "batch_summary.json").read_text())["entries"][0]["status"] == "ok"


def test_the_dashboard_is_started_and_its_link_printed(tmp_path):
    write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:2")])
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out"), "--no-chart",
              "--dashboard", "127.0.0.1:0")
    assert r.returncode == 0, r.stderr
    lines = [l for l in r.stderr.splitlines() if l.startswith("batch: dashboard http://127.0.0.1:")]
    assert len(lines) == 1, r.stderr
    assert "/status" in lines[0]
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out2"), "--no-chart",
              "--no-dashboard")
    assert r.returncode == 0, r.stderr
    assert "batch: dashboard" not in r.stderr


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    with socket.socket() as s:  # a port nobody listens on once closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    write_manifest(tmp_path / "m.jsonl", [sample_entry("a", "0:2")])
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out"), "--scheduler",
              f"tcp://127.0.0.1:{port}")
    assert r.returncode == 1, r.stderr
    assert "Traceback" not in r.stderr
    # Refused at once by the batch's own check, not after Dask's 30 s connect timeout
    # ("Timed out trying to connect").
    errors = [l for l in r.stderr.splitlines() if "scheduler" in l]
    assert errors == [f"batch: --scheduler tcp://127.0.0.1:{port}: cannot connect (Connection "
                      "refused); is `dask scheduler` running there?"], r.stderr
    assert not (tmp_path / "out" / "a").exists()
    r = batch(str(tmp_path / "m.jsonl"), "--out-dir", str(tmp_path / "out"), "--scheduler",
              "nonsense")
    assert r.returncode == 2 and "must be HOST:PORT" in r.stderr, r.stderr


def test_the_charts_lower_panel_shows_frames_when_every_frame_had_a_pose(tmp_path):
    """batch_summary.png drew only the frames without a pose: a batch whose every frame had
    one got an empty lower panel. Now the frames with a pose are drawn under them."""
    import runpy

    import matplotlib.image
    import numpy as np

    write_chart = runpy.run_path(BATCH, run_name="batch")["write_chart"]
    rows = [{"id": "a", "status": "ok", "frames": 30, "fps": 100.0, "frames_without_pose": 0},
            {"id": "b", "status": "ok", "frames": 30, "fps": 90.0, "frames_without_pose": 0},
            {"id": "c", "status": "bad_input", "frames": None, "fps": None,
             "frames_without_pose": None}]
    write_chart(str(tmp_path / "chart.png"), rows)
    image = matplotlib.image.imread(str(tmp_path / "chart.png"))[:, :, :3]
    lower = image[image.shape[0] // 2:]
    green = np.abs(lower - np.array([0x2c, 0xa0, 0x2c]) / 255).max(axis=2) < 0.05  # tab:green
    assert green.sum() > 2000, green.sum()
