#!/usr/bin/python3
"""Runs `artrack overlay` over many videos on a Dask cluster.

    scripts/batch.py MANIFEST --out-dir DIR [--workers N] [--scheduler ADDRESS]
                     [--cluster local|slurm|pbs] [--cluster-option KEY=VALUE ...]
                     [--retries R] [--artrack PATH] [--timeout-s S] [--no-chart] [--force]
                     [--dashboard ADDRESS | --no-dashboard]

MANIFEST is JSON Lines, one video per line:

    {"id": "clip1", "video": "clips/1.mp4", "calib": "calib.yml", "scene": "scene.json",
     "options": ["--frames", "0:300", "--quad-decimate", "1"]}

`id` names the entry's output folder DIR/<id>/ (letters, digits, '.', '_', '-'; not one of the
batch's own names, batch_summary.json and batch_summary.png); relative
paths are relative to the manifest's folder; `options` (optional) are extra `artrack overlay`
arguments (not --out, --out-dir, --poses or --timing, which the batch sets; with --no-video
there is no overlay.mp4). Each entry runs as one `artrack overlay` on a worker, in a hidden
staging folder DIR/.<id>.tmp-XXXX that is renamed to DIR/<id>/ only when the run succeeded:
DIR/<id>/ is either complete (overlay.mp4, poses.csv, timing.json, log.txt, entry.json) or
absent.

A failure while running (exit 1, a crash, a lost worker, a timeout) is retried up to R times
(default 2). A deterministic one is not, since it would fail the same way again: bad input
(exit 2) and no target seen in any frame (exit 3). A failed entry's log (every attempt's)
is kept in DIR/batch_logs/<id>.log, and removed once the entry succeeds.

Resume: an entry whose DIR/<id>/ is complete and was made from the same inputs is skipped.
"The same" is a hash (entry.json's `key`) of the contents of the video (every file of an
image sequence or folder), the calibration, the scene and the model and texture files it
names (and the files a .cao model includes by load(...)), the options, and artrack's version
(`artrack --version`); paths are not part of it.
An entry whose hash changed (`--frames 0:10` added, the scene edited, a new artrack) runs
again and its new folder replaces the old one; --force runs every entry again.

One batch at a time writes into DIR: it holds a lock on DIR/.batch.lock, and a second batch
into the same DIR exits 2 saying the folder is in use. Staging folders left by a batch that
is gone are removed at start; at exit a batch removes only its own.

Writes DIR/batch_summary.json (per entry: id, status ok / skipped / failed / bad_input /
no_target, exit code, attempts, frames, fps, targets seen, frames without a pose, error
message, the failure's log) and
DIR/batch_summary.png (throughput and frames with and without a pose per entry). Exit 0 when
every entry succeeded (ran or was already complete), 1 when any failed or the scheduler cannot be
reached, 2 for a bad manifest or options.

The Dask dashboard (task stream, workers' load) is started with a local cluster, on
--dashboard (default :8787, another free port if that one is taken), and its link printed;
with --scheduler the link is that scheduler's. Its plots need bokeh >= 2.4.2, < 3 (not a
Debian package for this Dask): without it the page says what to install.

Clusters: a LocalCluster of N single-threaded worker processes by default (N: --workers, else
one per two cores, since each overlay pipelines over two threads); --scheduler connects to a
running `dask scheduler` (workers started with `dask worker ADDRESS`); --cluster slurm or pbs
starts workers as batch jobs through dask-jobqueue (not a Debian package: `pip install
dask-jobqueue`), --cluster-option passes its constructor arguments (cores=2, memory=4GB,
queue=..., walltime=...) and --workers the number of jobs. Every worker must see the
manifest's files and DIR under the same paths (a shared file system) and run the same artrack.
"""

import argparse
import difflib
import ctypes
import errno
import fcntl
import glob
import hashlib
import importlib.util
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import uuid

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT, EXIT_NO_TARGET = 0, 1, 2, 3
# Exit codes that running again on the same inputs would give again: never retried.
DETERMINISTIC = {EXIT_BAD_INPUT: "bad_input", EXIT_NO_TARGET: "no_target"}
OUTPUTS = ("overlay.mp4", "poses.csv", "timing.json")
RESERVED = ("--out", "--out-dir", "--poses", "--timing")
ENTRY_FIELDS = ("id", "video", "calib", "scene", "options")
LOGS = "batch_logs"
ID_PATTERN = re.compile(r"^[A-Za-z0-9_-][A-Za-z0-9._-]{0,127}$")
# The batch's own files in DIR: an entry of that id would collide with them (its folder
# renamed to batch_summary.json made the summary's write fail).
RESERVED_IDS = ("batch_summary.json", "batch_summary.png", LOGS)
LOCK_NAME = ".batch.lock"
DEFAULT_ARTRACK = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "build", "app",
                               "artrack")


class ManifestError(Exception):
    pass


def load_manifest(path):
    """The manifest's entries with absolute paths; ManifestError naming the line and field."""
    base = os.path.dirname(os.path.abspath(path))
    try:
        with open(path) as f:
            lines = f.readlines()
    except OSError as e:
        raise ManifestError(f"{path}: cannot read: {e.strerror}")
    entries, seen = [], set()
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        where = f"{path}:{number}"
        try:
            entry = json.loads(line)
        except json.JSONDecodeError as e:
            raise ManifestError(f"{where}: not valid JSON: {e.msg}")
        if not isinstance(entry, dict):
            raise ManifestError(f"{where}: must be a JSON object")
        unknown = set(entry) - set(ENTRY_FIELDS)
        if unknown:
            field = sorted(unknown)[0]
            near = difflib.get_close_matches(field, ENTRY_FIELDS, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ManifestError(f"{where}: {field}: is not a known field{hint}")
        for key in ("id", "video", "calib", "scene"):
            if not isinstance(entry.get(key), str) or not entry[key]:
                raise ManifestError(f"{where}: {key}: must be a non-empty string")
        if not ID_PATTERN.match(entry["id"]):
            raise ManifestError(f"{where}: id: must be a plain name (letters, digits, '.', '_', "
                                f"'-', not starting with '.'), got {entry['id']!r}")
        if entry["id"] in RESERVED_IDS or entry["id"].startswith("batch_summary"):
            raise ManifestError(f"{where}: id: {entry['id']!r} is reserved for the batch's own "
                                f"files (batch_summary.*, {LOGS})")
        if entry["id"] in seen:
            raise ManifestError(f"{where}: id: {entry['id']!r} appears twice")
        seen.add(entry["id"])
        options = entry.get("options", [])
        if not isinstance(options, list) or not all(isinstance(o, str) for o in options):
            raise ManifestError(f"{where}: options: must be a list of strings")
        for o in options:
            if o.split("=")[0] in RESERVED:
                raise ManifestError(f"{where}: options: {o} is set by the batch (DIR/<id>/)")
        for key in ("video", "calib", "scene"):
            entry[key] = os.path.join(base, entry[key])
        entry["options"] = options
        entries.append(entry)
    if not entries:
        raise ManifestError(f"{path}: no entries")
    return entries


def outputs_of(entry):
    return tuple(n for n in OUTPUTS
                 if not (n == "overlay.mp4" and "--no-video" in entry["options"]))


def is_complete(folder, entry):
    return all(os.path.isfile(os.path.join(folder, name)) for name in outputs_of(entry))


def _hash_file(h, path):
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)


def _video_files(video):
    """The files a video names: itself, a folder's files, or a printf pattern's frames."""
    if os.path.isdir(video):
        return sorted(os.path.join(video, n) for n in os.listdir(video)
                      if os.path.isfile(os.path.join(video, n)))
    if "%" in video:
        return sorted(glob.glob(re.sub(r"%0?\d*d", "*", glob.escape(video).replace("[%]", "%"))))
    return [video]


def _cao_includes(path, seen):
    """The files a ViSP .cao model includes by `load("name" ...)` lines (each relative to the
    including file's folder, as detect/model_file.cpp resolves them), recursively, each once;
    a file that cannot be read includes nothing (it hashes as unreadable)."""
    out = []
    try:
        with open(path, "rb") as f:
            text = f.read(64 << 20).decode("utf-8", "replace")
    except OSError:
        return out
    for line in text.splitlines():
        line = line.split("#", 1)[0].lstrip(" \t\r")
        if not line.startswith("load("):
            continue
        close = line.rfind(")")
        args = line[5:close] if close >= 5 else ""
        q1 = args.find('"')
        q2 = args.find('"', q1 + 1) if q1 >= 0 else -1
        if q2 < 0:
            continue  # the run reports the malformed line
        inner = os.path.join(os.path.dirname(path), args[q1 + 1:q2])
        real = os.path.realpath(inner)
        if real in seen:
            continue
        seen.add(real)
        out.append(inner)
        if inner.lower().endswith(".cao"):
            out.extend(_cao_includes(inner, seen))
    return out


def _scene_files(scene):
    """The model and texture files a scene names (relative to its folder) and the files those
    models include (.cao `load(...)`); [] when the scene cannot be read (the run then says
    why)."""
    try:
        with open(scene) as f:
            root = json.load(f)
    except (OSError, ValueError):
        return []
    base, found = os.path.dirname(scene), []
    for key in ("targets", "objects"):
        for node in root.get(key, []) if isinstance(root, dict) else []:
            for field in ("model", "texture"):
                if isinstance(node, dict) and isinstance(node.get(field), str):
                    path = os.path.join(base, node[field])
                    found.append(path)
                    if field == "model" and path.lower().endswith(".cao"):
                        found.extend(_cao_includes(path, {os.path.realpath(path)}))
    return found


def entry_key(entry, version):
    """The hash resume goes by: the inputs' contents, the options and artrack's version."""
    h = hashlib.sha256()
    h.update(json.dumps({"artrack": version, "options": entry["options"]}).encode())
    parts = [("video", p) for p in _video_files(entry["video"])] + [
        ("calib", entry["calib"]), ("scene", entry["scene"])] + [
        ("scene file", p) for p in _scene_files(entry["scene"])]
    for label, path in parts:
        h.update(f"\0{label} {os.path.basename(path)}\0".encode())
        try:
            _hash_file(h, path)
        except OSError as e:  # the run reports it; the key must only differ from a good one
            h.update(f"unreadable: {e.strerror}".encode())
    return h.hexdigest()


def stored_key(folder):
    try:
        with open(os.path.join(folder, "entry.json")) as f:
            return json.load(f).get("key")
    except (OSError, ValueError, AttributeError):
        return None


def _die_with_parent():
    # The overlay must not outlive its worker (a killed worker, an interrupted batch): it
    # would go on writing into a staging folder nobody will rename or remove.
    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    except OSError:
        pass


def run_entry(entry, out_dir, artrack, timeout_s, batch_token="x", key=None, replace=False):
    """On a worker: one `artrack overlay` into a staging folder, renamed into place on success
    (over an earlier complete result of the entry when `replace`). The staging folder's name
    carries the batch's token: a batch removes only its own."""
    final = os.path.join(out_dir, entry["id"])
    stage = os.path.join(out_dir, f".{entry['id']}.tmp-{batch_token}-{uuid.uuid4().hex[:8]}")
    os.makedirs(stage)
    cmd = [artrack, "overlay", "--no-progress", "--video", entry["video"], "--calib",
           entry["calib"], "--scene", entry["scene"], "--out-dir", stage, *entry["options"]]
    started = time.time()
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                              preexec_fn=_die_with_parent)
        code, log = proc.returncode, proc.stderr
    except subprocess.TimeoutExpired as e:
        partial = e.stderr or ""
        if isinstance(partial, bytes):
            partial = partial.decode(errors="replace")
        code, log = -1, partial + f"\nbatch: timed out after {timeout_s} s"
    except OSError as e:
        code, log = -1, f"batch: cannot run {artrack}: {e.strerror}"
    result = {"exit_code": code, "log": log, "wall_s": time.time() - started,
              "host": os.uname().nodename}
    if code == EXIT_OK and is_complete(stage, entry):
        with open(os.path.join(stage, "log.txt"), "w") as f:
            f.write(log)
        write_json_atomic(os.path.join(stage, "entry.json"),
                          {"key": key, "id": entry["id"], "video": entry["video"],
                           "calib": entry["calib"], "scene": entry["scene"],
                           "options": entry["options"]})
        try:
            if replace and os.path.isdir(final):
                # Out of the way under a staging name (removed at the next start if this
                # process dies here), then the new folder in its place.
                old = os.path.join(out_dir, f".{entry['id']}.tmp-{batch_token}-old-"
                                            f"{uuid.uuid4().hex[:8]}")
                os.rename(final, old)
                shutil.rmtree(old, ignore_errors=True)
            os.rename(stage, final)  # atomic: the folder is complete or absent
        except OSError as e:
            result["exit_code"] = -1
            result["log"] = log + f"\nbatch: cannot move {stage} to {final}: {e.strerror}"
            shutil.rmtree(stage, ignore_errors=True)
    else:
        shutil.rmtree(stage, ignore_errors=True)
        if code == EXIT_OK:
            result["exit_code"] = -1
            result["log"] = log + "\nbatch: artrack exited 0 but an output is missing"
    return result


def entry_figures(folder):
    """frames, fps, targets seen and frames without any pose, from a finished entry's files."""
    with open(os.path.join(folder, "timing.json")) as f:
        timing = json.load(f)
    summary = timing.get("summary", {})
    targets = timing.get("targets", {})
    posed = set()
    with open(os.path.join(folder, "poses.csv")) as f:
        header = f.readline().strip().split(",")
        frame_col, status_col = header.index("frame"), header.index("status")
        frames = set()
        for line in f:
            cells = line.rstrip("\n").split(",")
            frames.add(cells[frame_col])
            if cells[status_col] == "ok":
                posed.add(cells[frame_col])
    return {"frames": summary.get("frames", 0), "fps": summary.get("fps"),
            "targets_seen": sorted(t for t, v in targets.items() if v.get("frames_with_pose")),
            "frames_without_pose": len(frames - posed)}


def last_error(log):
    lines = [l for l in (log or "").splitlines() if l.strip()]
    errors = [l for l in lines if not (l.startswith("overlay: ") and " -> " in l)]
    return (errors or lines or [""])[-1]


def with_signals_held(fn):
    """fn's result, with SIGINT and SIGTERM held while it runs, and the signals that came.

    Dask's import and a local cluster's start cannot be interrupted cleanly: a
    KeyboardInterrupt inside them leaves a half-made cluster, whose own exit handler then prints
    a traceback as it closes it. A signal during those few seconds is acted on once fn returns,
    when the caller holds the cluster and closes it as after any interrupt."""
    held = []

    def hold(signum, frame):
        held.append(signum)

    old = {s: signal.signal(s, hold) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        result = fn()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    return result, held


def make_client(args):
    from distributed import Client, LocalCluster

    if args.scheduler:
        return connect(args.scheduler), None
    if args.cluster in ("slurm", "pbs"):
        try:
            import dask_jobqueue
        except ImportError:
            raise ManifestError("--cluster slurm/pbs needs dask-jobqueue (pip install "
                                "dask-jobqueue); it is not a Debian package")
        kwargs = {}
        for item in args.cluster_option:
            key, _, value = item.partition("=")
            kwargs[key] = int(value) if value.isdigit() else value
        kwargs.setdefault("cores", 2)
        kwargs.setdefault("memory", "4GB")
        cls = dask_jobqueue.SLURMCluster if args.cluster == "slurm" else dask_jobqueue.PBSCluster
        cluster = cls(**kwargs)
        cluster.scale(jobs=args.workers or 1)
        return Client(cluster), cluster
    workers = args.workers or max(1, (os.cpu_count() or 2) // 2)
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None if args.no_dashboard else args.dashboard,
                           silence_logs=40)
    return Client(cluster), cluster


class Unreachable(Exception):
    pass


def connect(address):
    """A client of the scheduler at `address`, or Unreachable with one line saying why:
    Dask's own Client waits 30 s and raises a traceback for a port nobody listens on."""
    from distributed import Client

    hostport = address.split("://", 1)[-1]
    host, _, port = hostport.rpartition(":")
    if not host or not port.isdigit():
        raise ManifestError(f"--scheduler: {address}: must be HOST:PORT or tcp://HOST:PORT")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as e:
        why = e.strerror or str(e) or type(e).__name__
        raise Unreachable(f"batch: --scheduler {address}: cannot connect ({why}); is "
                          "`dask scheduler` running there?")
    try:
        return Client(address, timeout=10)
    except (OSError, TimeoutError) as e:
        raise Unreachable(f"batch: --scheduler {address}: no Dask scheduler answered ({e})")


def print_dashboard(client):
    # Only a scheduler that serves one has a dashboard in its services (Dask's client makes
    # up a link either way).
    try:
        served = "dashboard" in client.scheduler_info().get("services", {})
    except Exception:  # an old scheduler without the field: the link may still be good
        served = True
    link = getattr(client, "dashboard_link", None)
    if not link or not served:
        return
    note = "" if importlib.util.find_spec("bokeh") else (
        " (its plots need bokeh >= 2.4.2, < 3, not installed here: the page says how)")
    print(f"batch: dashboard {link}{note}", file=sys.stderr)


def artrack_version(artrack):
    """`artrack --version`'s text: part of every entry's key (a new artrack reruns them)."""
    try:
        r = subprocess.run([artrack, "--version"], capture_output=True, text=True, timeout=60)
        return r.stdout.strip() or f"exit {r.returncode}"
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"unknown ({e})"


def write_log(out_dir, entry_id, attempts):
    """A failed entry's log, every attempt's, in DIR/batch_logs/<id>.log; its path."""
    folder = os.path.join(out_dir, LOGS)
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, f"{entry_id}.log")
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w") as f:
        f.write("\n".join(attempts))
    os.replace(tmp, path)
    return path


def remove_log(out_dir, entry_id):
    try:
        os.unlink(os.path.join(out_dir, LOGS, f"{entry_id}.log"))
    except FileNotFoundError:
        pass


def write_json_atomic(path, value):
    """Writes through a temporary that is removed when the write fails (a full disk)."""
    tmp = f"{path}.tmp-{os.getpid()}"
    try:
        with open(tmp, "w") as f:
            json.dump(value, f, indent=1)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def lock_out_dir(out_dir):
    """An exclusive lock on DIR/.batch.lock (held until the process ends), or None when
    another batch holds it."""
    fd = os.open(os.path.join(out_dir, LOCK_NAME), os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError as e:
        os.close(fd)
        if e.errno in (errno.EWOULDBLOCK, errno.EACCES):
            return None
        raise
    return fd


def remove_staging(out_dir, token=None):
    """Removes the staging folders of batch `token`, or (None) every one: only while holding
    the folder's lock, when no other batch can be running into it."""
    for name in os.listdir(out_dir):
        if name.startswith(".") and ".tmp-" in name and (
                token is None or f".tmp-{token}-" in name):
            shutil.rmtree(os.path.join(out_dir, name), ignore_errors=True)


def write_chart(path, rows):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ids = [r["id"] for r in rows]
    colors = {"ok": "tab:blue", "skipped": "tab:gray", "failed": "tab:red",
              "bad_input": "tab:orange", "no_target": "tab:brown"}
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(max(6, 0.5 * len(ids) + 2), 6),
                                      sharex=True)
    fps = [r.get("fps") or 0 for r in rows]
    top.bar(ids, fps, color=[colors[r["status"]] for r in rows])
    for x, r in enumerate(rows):
        if r["status"] not in ("ok", "skipped"):  # no throughput to show: say why
            top.text(x, 0, r["status"].replace("_", " "), ha="center", va="bottom",
                     rotation=90, color=colors[r["status"]], fontsize=9)
    top.set_ylabel("frames / s")
    top.set_title("artrack batch: throughput per entry\n(blue ran, grey already complete, "
                  "red failed, orange bad input, brown no target seen)", fontsize=9)
    # Frames with a pose and without one, stacked, each entry's count written on it: with only
    # the frames without a pose drawn, a batch whose every frame had one showed an empty panel.
    without = [r.get("frames_without_pose") or 0 for r in rows]
    posed = [max(0, (r.get("frames") or 0) - w) for r, w in zip(rows, without)]
    bottom.bar(ids, posed, color="tab:green", label="with a pose")
    bottom.bar(ids, without, bottom=posed, color="tab:purple", label="without a pose")
    for x, r in enumerate(rows):
        if r.get("frames_without_pose") is None:
            text = "did not run" if r["status"] not in ("ok", "skipped") else "?"
        else:
            text = f"{without[x]} of {posed[x] + without[x]}\nwithout a pose"
        bottom.text(x, posed[x] + without[x], text, ha="center", va="bottom", fontsize=8)
    bottom.set_ylim(bottom=0, top=1.25 * max(1, *(p + w for p, w in zip(posed, without))))
    bottom.yaxis.get_major_locator().set_params(integer=True)
    bottom.set_ylabel("frames")
    bottom.legend(fontsize=8, loc="upper right")
    bottom.tick_params(axis="x", rotation=60, labelsize=8)
    fig.tight_layout()
    tmp = f"{path}.tmp-{os.getpid()}.png"
    try:
        fig.savefig(tmp, dpi=90)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        plt.close(fig)


def main(argv=None):
    """Every failure is one line on stderr and an exit code, never a traceback."""
    try:
        return run_batch(argv)
    except KeyboardInterrupt:  # before any entry was submitted (reading, hashing the inputs)
        print("batch: interrupted before any entry ran; nothing written", file=sys.stderr)
        return 128 + _stop_signal[0]
    except OSError as e:
        where = f": {e.filename}" if getattr(e, "filename", None) else ""
        print(f"batch: {e.strerror or e}{where}", file=sys.stderr)
        return EXIT_FAILURE


def run_batch(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("manifest")
    parser.add_argument("--out-dir", required=True)
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--scheduler", default="")
    parser.add_argument("--cluster", choices=("local", "slurm", "pbs"), default="local")
    parser.add_argument("--cluster-option", action="append", default=[])
    parser.add_argument("--retries", type=int, default=2)
    parser.add_argument("--artrack", default=DEFAULT_ARTRACK)
    parser.add_argument("--timeout-s", type=float, default=3600)
    parser.add_argument("--no-chart", action="store_true")
    parser.add_argument("--force", action="store_true",
                        help="run every entry again, even those complete from the same inputs")
    parser.add_argument("--dashboard", default=":8787",
                        help="the local cluster's dashboard address (default :8787)")
    parser.add_argument("--no-dashboard", action="store_true")
    args = parser.parse_args(argv)
    if args.workers < 0 or args.retries < 0 or args.timeout_s <= 0:
        print("batch: --workers, --retries must be >= 0 and --timeout-s > 0", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        entries = load_manifest(args.manifest)
    except ManifestError as e:
        print(e, file=sys.stderr)
        return EXIT_BAD_INPUT
    artrack = os.path.abspath(args.artrack)
    if not os.access(artrack, os.X_OK):
        print(f"--artrack: {artrack}: not an executable (build it: scripts/build.sh)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    out_dir = os.path.abspath(args.out_dir)
    try:
        os.makedirs(out_dir, exist_ok=True)
    except OSError as e:
        print(f"--out-dir: {out_dir}: cannot create: {e.strerror}", file=sys.stderr)
        return EXIT_BAD_INPUT
    lock = lock_out_dir(out_dir)
    if lock is None:
        print(f"--out-dir: {out_dir} is in use by another batch (it holds {LOCK_NAME}); "
              "wait for it to end or choose another folder", file=sys.stderr)
        return EXIT_BAD_INPUT
    # Staging folders of an earlier batch that is gone (it no longer holds the lock): never
    # renamed, so never complete.
    remove_staging(out_dir)
    token = uuid.uuid4().hex[:8]

    rows = {e["id"]: {"id": e["id"], "status": None, "exit_code": None, "attempts": 0,
                      "frames": None, "fps": None, "targets_seen": [],
                      "frames_without_pose": None, "error": "", "log": None}
            for e in entries}
    version = artrack_version(artrack)
    todo, keys, replace = [], {}, set()
    for e in entries:
        folder = os.path.join(out_dir, e["id"])
        keys[e["id"]] = entry_key(e, version)
        if is_complete(folder, e):
            if stored_key(folder) == keys[e["id"]] and not args.force:
                rows[e["id"]].update(status="skipped", exit_code=0, **entry_figures(folder))
                remove_log(out_dir, e["id"])
            else:  # ours (complete), made from other inputs or --force: made again
                replace.add(e["id"])
                todo.append(e)
        else:
            if os.path.exists(folder):  # not ours to judge: never overwrite it
                rows[e["id"]].update(status="failed", error=f"{folder} exists but is not a "
                                     "complete output; remove it to run this entry again")
                continue
            todo.append(e)
    print(f"batch: {len(entries)} entries, {len(entries) - len(todo)} already done or blocked, "
          f"{len(todo)} to run", file=sys.stderr)

    client = cluster = None
    interrupted = False
    try:
        if todo:
            def start():
                from distributed import as_completed  # noqa: F401 (imported with signals held)
                return make_client(args)

            (client, cluster), held = with_signals_held(start)
            if held:  # the cluster is whole now: it closes below as after any interrupt
                _stop_signal[0] = held[0]
                raise KeyboardInterrupt
            from distributed import as_completed
            if not args.no_dashboard:
                print_dashboard(client)
            by_key = {}
            logs = {e["id"]: [] for e in todo}

            def submit(entry):
                rows[entry["id"]]["attempts"] += 1
                f = client.submit(run_entry, entry, out_dir, artrack, args.timeout_s, token,
                                  keys[entry["id"]], entry["id"] in replace, pure=False,
                                  key=f"{entry['id']}-{rows[entry['id']]['attempts']}"
                                      f"-{uuid.uuid4().hex[:6]}")
                by_key[f.key] = entry
                return f

            pending = as_completed([submit(e) for e in todo])
            done = 0
            for future in pending:
                entry = by_key.pop(future.key)
                row = rows[entry["id"]]
                try:
                    result = future.result()
                except Exception as e:  # the worker died or the task could not run
                    result = {"exit_code": -1, "log": f"batch: {type(e).__name__}: {e}"}
                code = result["exit_code"]
                row["exit_code"] = code
                logs[entry["id"]].append(f"batch: attempt {row['attempts']}, exit {code}, on "
                                         f"{result.get('host', '?')}\n{result['log']}")
                if code == EXIT_OK:
                    row.update(status="ok", error="",
                               **entry_figures(os.path.join(out_dir, entry["id"])))
                    remove_log(out_dir, entry["id"])
                elif code in DETERMINISTIC:
                    row.update(status=DETERMINISTIC[code], error=last_error(result["log"]),
                               log=write_log(out_dir, entry["id"], logs[entry["id"]]))
                elif row["attempts"] <= args.retries:
                    print(f"batch: {entry['id']}: attempt {row['attempts']} failed (exit "
                          f"{code}): {last_error(result['log'])}; retrying", file=sys.stderr)
                    pending.add(submit(entry))
                    continue
                else:
                    row.update(status="failed", error=last_error(result["log"]),
                               log=write_log(out_dir, entry["id"], logs[entry["id"]]))
                done += 1
                fps = f", {row['fps']:.0f} fps" if row.get("fps") else ""
                print(f"batch: [{done}/{len(todo)}] {entry['id']}: {row['status']}"
                      f"{fps}{': ' + row['error'] if row['error'] else ''}", file=sys.stderr)
    except ManifestError as e:
        print(e, file=sys.stderr)
        return EXIT_BAD_INPUT
    except Unreachable as e:
        print(e, file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        interrupted = True
        print("batch: interrupted; complete entries are kept, run again to resume",
              file=sys.stderr)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        remove_staging(out_dir, token)
    if interrupted:
        return 128 + _stop_signal[0]

    table = [rows[e["id"]] for e in entries]
    summary_path = os.path.join(out_dir, "batch_summary.json")
    try:
        write_json_atomic(summary_path,
                          {"entries": table,
                           "ok": sum(r["status"] in ("ok", "skipped") for r in table),
                           "failed": sum(r["status"] not in ("ok", "skipped") for r in table)})
        if not args.no_chart:
            write_chart(os.path.join(out_dir, "batch_summary.png"), table)
    except OSError as e:
        print(f"batch: cannot write the summary in {out_dir}: {e.strerror or e} (disk full?); "
              "the entries' folders are complete or absent", file=sys.stderr)
        return EXIT_FAILURE
    bad = [r for r in table if r["status"] not in ("ok", "skipped")]
    print(f"batch: {len(table) - len(bad)} of {len(table)} entries done -> "
          f"{os.path.join(out_dir, 'batch_summary.json')}", file=sys.stderr)
    return EXIT_OK if not bad else EXIT_FAILURE


# The signal that interrupted the batch (SIGINT unless SIGTERM came): its exit is 128 + it.
_stop_signal = [signal.SIGINT]


def _on_sigterm(signum, frame):
    _stop_signal[0] = signum
    raise KeyboardInterrupt


if __name__ == "__main__":
    # Before anything slow (Dask is imported only once there is work): a SIGTERM while the
    # manifest is read or the inputs hashed stops the batch as Ctrl-C does, exit 143.
    signal.signal(signal.SIGTERM, _on_sigterm)
    sys.exit(main())
