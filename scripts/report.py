#!/usr/bin/python3
"""A run's report: one self-contained HTML page, or the timing charts of timing.json files.

  scripts/report.py RUN_DIR [-o PATH] [--smooth]         RUN_DIR/report.html (or PATH)
  scripts/report.py out/timing.json [--out-dir DIR]      timing charts + summary for one run
  scripts/report.py A.json B.json [--out-dir DIR]        the same for both, and A against B

RUN_DIR is an `artrack overlay --out-dir` folder (poses.csv and timing.json), or a
`scripts/batch.py --out-dir` folder (batch_summary.json): one page with the batch's table
and a part per entry that ran. The page holds its plots as inline SVG and needs nothing
else (no script, no style sheet, no network): the run's summary; each stage's time (median
and p95, and its rolling median over the frames on a linear scale, outliers clipped and
counted); per-frame reprojection RMS and confidence per target; a track-state timeline per
target; the camera's trajectory in each target's frame (x, y, z over time and a top view);
jitter (frame-to-frame steps over tracked frames, their mean and spread). --smooth overlays
the smoothed poses that `artrack overlay --smooth` wrote into poses.csv (smooth_* columns).
It is written to a temporary file beside PATH and renamed: complete or absent.

From timing.json files it writes (in DIR, default: next to the first report, in report/):
  stages.png     per-stage time over the frames (wall clock, ms)
  latency.png    histogram of the decode-to-encode latency, p50 / p90 / p99 marked
  budget.png     mean CPU time per stage against the real-time budget of the input's rate
  summary.txt    the same figures as text
  compare.png    (two reports) mean stage CPU time side by side
Uses Debian's matplotlib and numpy (hence /usr/bin/python3). Bad input (a missing folder or
file, a malformed poses.csv or timing.json) is one line naming the file and field, exit 2.
"""
import argparse
import csv
import html
import io
import json
import math
import os
import re
import sys
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

STAGES = ["decode", "detect", "pose", "render", "composite", "encode"]
COLOURS = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860"]


class BadInput(SystemExit):
    """Exit 2 with a one-line message naming the file and the field (printed to stderr)."""

    def __init__(self, message):
        super().__init__(2)
        self.message = message

    def __str__(self):
        return self.message


def die(message):
    print(message, file=sys.stderr)
    raise BadInput(message)


def load(path):
    try:
        with open(path) as f:
            report = json.load(f)
    except (OSError, ValueError) as e:
        die(f"{path}: cannot read timing report: {e}")
    if not isinstance(report, dict):
        die(f"{path}: not an artrack timing.json (not a JSON object)")
    for key in ("frames", "summary", "input"):
        if key not in report:
            die(f"{path}: {key}: missing (not an artrack timing.json)")
    if not isinstance(report["frames"], list) or not report["frames"]:
        die(f"{path}: frames: empty")
    for i, f in enumerate(report["frames"]):
        for key in ["frame", "latency_ms"] + [s + "_ms" for s in STAGES]:
            v = f.get(key) if isinstance(f, dict) else None
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                die(f"{path}: frames[{i}].{key}: " + ("missing" if v is None else f"{v!r} is not a number"))
    s = report["summary"]
    for key in ("frames", "fps", "wall_s", "steady_state_ms"):
        if not isinstance(s, dict) or key not in s:
            die(f"{path}: summary.{key}: missing")
    for key in ("fps",):
        if not isinstance(report["input"], dict) or not isinstance(report["input"].get(key), (int, float)):
            die(f"{path}: input.{key}: missing")
    return report


def percentile(values, p):
    v = sorted(values)
    pos = p * (len(v) - 1)
    lo = int(pos)
    hi = min(lo + 1, len(v) - 1)
    return v[lo] + (v[hi] - v[lo]) * (pos - lo)


def label(report, path):
    return f"{os.path.basename(path)} ({'pipelined' if report.get('pipelined') else 'sequential'})"


def summary_text(report, path):
    s = report["summary"]
    fps_in = report["input"]["fps"]
    lines = [
        f"report: {path}",
        f"artrack {report.get('version', '?')} ({report.get('build_type', '?')}), "
        f"{report.get('machine', {}).get('cores', '?')} cores, renderer: {report.get('renderer', '?')}",
        f"input: {report['input']['video']} {report['input']['width']}x{report['input']['height']} "
        f"at {fps_in:g} fps",
        f"frames: {s['frames']} ({s.get('corrupt_frames', 0)} undecodable), wall {s['wall_s']:.2f} s, "
        f"{s['fps']:.1f} fps end to end ({s['fps'] / fps_in:.1f}x real time)",
        f"bound on this machine: {s.get('bound_fps', float('nan')):.1f} fps "
        f"({100 * s['fps'] / s.get('bound_fps', float('nan')):.0f} % reached)",
        "",
        f"{'stage':<10} {'mean':>8} {'p50':>8} {'p90':>8} {'p99':>8} {'max':>8}   "
        f"{'cpu mean':>8}   (ms, steady state; first frame apart)",
    ]
    for stage in STAGES + ["latency"]:
        w = s["steady_state_ms"][stage]
        cpu = s.get("steady_state_cpu_ms", {}).get(stage, {}).get("mean")
        cpu_text = f"{cpu:8.3f}" if cpu is not None else f"{'':>8}"
        lines.append(f"{stage:<10} {w['mean']:8.3f} {w['p50']:8.3f} {w['p90']:8.3f} "
                     f"{w['p99']:8.3f} {w['max']:8.3f}   {cpu_text}")
    first = s.get("first_frame", {})
    lines.append("")
    lines.append("first frame: " + ", ".join(f"{k[:-3]} {v:.2f}" for k, v in first.items()))
    budget = 1000.0 / fps_in
    work = s.get("process_cpu_per_frame_ms", sum(
        s.get("steady_state_cpu_ms", s["steady_state_ms"])[k]["mean"] for k in STAGES))
    lines.append(f"real-time budget {budget:.2f} ms per frame; CPU work {work:.2f} ms per frame "
                 f"({work / budget:.0%} of one core's budget)")
    return "\n".join(lines) + "\n"


def charts(report, path, out_dir, prefix=""):
    frames = report["frames"]
    index = [f["frame"] for f in frames]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for stage, colour in zip(STAGES, COLOURS):
        ax.plot(index, [f[stage + "_ms"] for f in frames], label=stage, color=colour, lw=0.9)
    ax.set_xlabel("frame")
    ax.set_ylabel("ms (wall clock)")
    ax.set_yscale("log")
    ax.set_title(f"Stage time per frame: {label(report, path)}")
    ax.legend(ncol=6, fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, prefix + "stages.png"), dpi=110)
    plt.close(fig)

    latency = [f["latency_ms"] for f in frames[1:]] or [frames[0]["latency_ms"]]
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.hist(latency, bins=40, color="#4c72b0", alpha=0.85)
    for p, style in ((0.5, "-"), (0.9, "--"), (0.99, ":")):
        v = percentile(latency, p)
        ax.axvline(v, color="black", ls=style, lw=1.2, label=f"p{int(p * 100)} {v:.1f} ms")
    ax.set_xlabel("latency, decode to encode (ms)")
    ax.set_ylabel("frames")
    ax.set_title("Latency (first frame excluded)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, prefix + "latency.png"), dpi=110)
    plt.close(fig)

    s = report["summary"]
    cpu = s.get("steady_state_cpu_ms", s["steady_state_ms"])
    budget = 1000.0 / report["input"]["fps"]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    left = 0.0
    for stage, colour in zip(STAGES, COLOURS):
        v = cpu[stage]["mean"]
        ax.barh([0], [v], left=left, color=colour, label=f"{stage} {v:.2f}")
        left += v
    ax.axvline(budget, color="black", lw=1.5, label=f"budget {budget:.1f} ms ({report['input']['fps']:g} fps)")
    wall_per_frame = 1000.0 / s["fps"]
    ax.axvline(wall_per_frame, color="#c44e52", ls="--", lw=1.5,
               label=f"achieved {wall_per_frame:.2f} ms/frame")
    ax.set_yticks([])
    ax.set_xlabel("ms per frame (mean CPU time per stage)")
    ax.set_title("Stage breakdown against the real-time budget")
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.35))
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, prefix + "budget.png"), dpi=110)
    plt.close(fig)


def compare(a, pa, b, pb, out_dir):
    ca = a["summary"].get("steady_state_cpu_ms", a["summary"]["steady_state_ms"])
    cb = b["summary"].get("steady_state_cpu_ms", b["summary"]["steady_state_ms"])
    lines = [f"A: {pa}", f"B: {pb}", "",
             f"{'stage':<10} {'A mean':>9} {'B mean':>9} {'B/A':>7}   {'A p90':>8} {'B p90':>8}  (ms)"]
    for stage in STAGES:
        ma, mb = ca[stage]["mean"], cb[stage]["mean"]
        ratio = mb / ma if ma > 0 else float("nan")
        lines.append(f"{stage:<10} {ma:9.3f} {mb:9.3f} {ratio:7.2f}   "
                     f"{a['summary']['steady_state_ms'][stage]['p90']:8.3f} "
                     f"{b['summary']['steady_state_ms'][stage]['p90']:8.3f}")
    fa, fb = a["summary"]["fps"], b["summary"]["fps"]
    lines.append(f"{'fps':<10} {fa:9.1f} {fb:9.1f} {fb / fa:7.2f}")
    fig, ax = plt.subplots(figsize=(8, 4))
    x = range(len(STAGES))
    ax.bar([i - 0.2 for i in x], [ca[s]["mean"] for s in STAGES], 0.4, label="A " + label(a, pa))
    ax.bar([i + 0.2 for i in x], [cb[s]["mean"] for s in STAGES], 0.4, label="B " + label(b, pb))
    ax.set_xticks(list(x))
    ax.set_xticklabels(STAGES)
    ax.set_ylabel("mean CPU ms per frame")
    ax.set_title(f"A {fa:.1f} fps against B {fb:.1f} fps")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "compare.png"), dpi=110)
    plt.close(fig)
    return "\n".join(lines) + "\n"


# ---- The HTML report of a run folder -------------------------------------------------------

POSE_COLUMNS = ["rx", "ry", "rz", "tx", "ty", "tz"]
SMOOTH_COLUMNS = ["smooth_" + c for c in POSE_COLUMNS]
REQUIRED_COLUMNS = ["frame", "time_s", "target", "status", "track"] + POSE_COLUMNS + [
    "reprojection_rms_px"]
# poses.csv's `track` values (docs/REFERENCE.md), in the timeline's order, with their colours;
# "" (the target stays away) is drawn as "away".
STATES = ["acquired", "tracked", "reacquired", "uncertain", "lost", "away"]
STATE_COLOURS = {"acquired": "#4c72b0", "tracked": "#55a868", "reacquired": "#8172b3",
                 "uncertain": "#e5ae38", "lost": "#c44e52", "away": "#d9d9d9"}
TARGET_COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22"]
MAX_TARGETS = 10  # drawn per chart; the rest are listed in the summary table only
MEASURED, SMOOTHED = "#1f77b4", "#d62728"


def _number(path, line, column, text, integer=False):
    try:
        v = int(text) if integer else float(text)
    except ValueError:
        die(f"{path}: line {line}: {column}: {text!r} is not {'an integer' if integer else 'a number'}")
    if not integer and not math.isfinite(v):
        die(f"{path}: line {line}: {column}: {text!r} is not a finite number")
    return v


def rotation(r):
    """The rotation matrix of a Rodrigues vector."""
    r = np.asarray(r, dtype=float)
    theta = np.linalg.norm(r)
    if theta < 1e-15:
        return np.eye(3)
    k = r / theta
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * K + (1 - math.cos(theta)) * K @ K


def load_poses(path):
    """poses.csv as {target: {"frame", "time", "state", "status", "rms", "confidence", "pose"
    (frame -> (R, t) of cam_from_target), "smooth" (frame -> (R, t)), "smooth_state"}}, and
    whether the file has the smoothed columns."""
    try:
        f = open(path, newline="")
    except OSError as e:
        die(f"{path}: cannot read poses: {e.strerror or e}")
    with f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            die(f"{path}: empty (no header line)")
        except (csv.Error, UnicodeDecodeError) as e:
            die(f"{path}: line 1: not CSV: {e}")
        col = {name: i for i, name in enumerate(header)}
        for name in REQUIRED_COLUMNS:
            if name not in col:
                die(f"{path}: column {name}: missing (not an artrack poses.csv)")
        smooth = all(c in col for c in ["smooth"] + SMOOTH_COLUMNS)
        targets = {}
        try:
            rows = list(enumerate(reader, start=2))
        except (csv.Error, UnicodeDecodeError) as e:
            die(f"{path}: line {reader.line_num}: not CSV: {e}")
    for line, cells in rows:
        if not cells:
            continue
        if len(cells) < len(header):
            die(f"{path}: line {line}: {len(cells)} fields, the header has {len(header)}")
        get = lambda name: cells[col[name]]  # noqa: E731
        name = get("target")
        if not name:
            die(f"{path}: line {line}: target: empty")
        t = targets.setdefault(name, {"frame": [], "time": [], "state": [], "status": [],
                                      "method": [], "rms": [], "confidence": [], "pose": {},
                                      "smooth": {}, "smooth_state": {}})
        frame = _number(path, line, "frame", get("frame"), integer=True)
        t["frame"].append(frame)
        t["time"].append(_number(path, line, "time_s", get("time_s")) if get("time_s") else math.nan)
        state = get("track") or "away"
        if state not in STATES:
            die(f"{path}: line {line}: track: {state!r} is not one of "
                + ", ".join(s for s in STATES if s != "away"))
        t["state"].append(state)
        t["status"].append(get("status"))
        t["method"].append(cells[col["method"]] if "method" in col else "")
        cells_pose = [get(c) for c in POSE_COLUMNS]
        if all(cells_pose):
            v = [_number(path, line, c, x) for c, x in zip(POSE_COLUMNS, cells_pose)]
            t["pose"][frame] = (rotation(v[:3]), np.array(v[3:]))
        elif any(cells_pose):
            missing = POSE_COLUMNS[[bool(x) for x in cells_pose].index(False)]
            die(f"{path}: line {line}: {missing}: empty where the row's other pose fields are not")
        rms = get("reprojection_rms_px")
        t["rms"].append(_number(path, line, "reprojection_rms_px", rms) if rms else math.nan)
        conf = cells[col["confidence"]] if "confidence" in col else ""
        t["confidence"].append(_number(path, line, "confidence", conf) if conf else math.nan)
        if smooth:
            t["smooth_state"][frame] = get("smooth")
            cells_smooth = [get(c) for c in SMOOTH_COLUMNS]
            if all(cells_smooth) and get("smooth") not in ("", "none"):
                v = [_number(path, line, c, x) for c, x in zip(SMOOTH_COLUMNS, cells_smooth)]
                t["smooth"][frame] = (rotation(v[:3]), np.array(v[3:]))
    if not targets:
        die(f"{path}: no rows (no frame was tracked)")
    return targets, smooth


def camera_position(pose):
    """The camera's position in the target's frame (target_from_cam's translation, as the
    TUM trajectory file has it) from cam_from_target (R, t)."""
    R, t = pose
    return -R.T @ t


def rotation_angle_deg(Ra, Rb):
    c = (np.trace(Rb @ Ra.T) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def steps(poses, frames):
    """Frame-to-frame steps between consecutive frames both in `frames`: (frame, camera
    translation step, rotation step in degrees)."""
    out = []
    keep = sorted(f for f in frames if f in poses)
    for a, b in zip(keep, keep[1:]):
        if b != a + 1:
            continue
        out.append((b, float(np.linalg.norm(camera_position(poses[b]) - camera_position(poses[a]))),
                    rotation_angle_deg(poses[a][0], poses[b][0])))
    return out


def svg(fig, name):
    """The figure as an inline <svg> element: no XML prolog, no metadata, its ids prefixed
    with its name so that two figures on one page never share one."""
    matplotlib.rcParams["svg.hashsalt"] = name
    buf = io.StringIO()
    fig.savefig(buf, format="svg", metadata={"Date": None})
    plt.close(fig)
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, count=1, flags=re.S)
    # Every id and every reference to one (clip paths, markers, glyphs) prefixed by the name.
    text = re.sub(r'(\bid="|href="#|url\(#)([^"\)]+)', lambda m: f"{m[1]}{name}-{m[2]}", text)
    return text.replace("<svg ", f'<svg class="plot" id="plot-{name}" role="img" ', 1)


def figure(fig, name, caption):
    return (f'<figure class="chart" id="fig-{name}">{svg(fig, name)}'
            f"<figcaption>{caption}</figcaption></figure>\n")


def rolling_median(values, window):
    v = np.asarray(values, dtype=float)
    half = window // 2
    padded = np.pad(v, half, mode="edge")
    return np.array([np.median(padded[i:i + window]) for i in range(len(v))])


def timing_section(report, uid):
    frames = report["frames"]
    index = np.array([f["frame"] for f in frames])
    steady = frames[1:] if len(frames) > 1 else frames  # the first frame pays for GL start-up
    fps_in = report["input"]["fps"]
    budget = 1000.0 / fps_in if fps_in else None
    parts = []

    # Median and p95 per stage (steady state), side by side, against the frame budget.
    med = [float(np.median([f[s + "_ms"] for f in steady])) for s in STAGES]
    p95 = [float(np.percentile([f[s + "_ms"] for f in steady], 95)) for s in STAGES]
    fig, ax = plt.subplots(figsize=(9, 3.2))
    y = np.arange(len(STAGES))
    ax.barh(y - 0.2, med, 0.4, color=COLOURS, label="median")
    ax.barh(y + 0.2, p95, 0.4, color=COLOURS, alpha=0.45, hatch="//", label="p95")
    for i in range(len(STAGES)):
        ax.text(max(med[i], 0), y[i] - 0.2, f" {med[i]:.2f}", va="center", fontsize=8)
        ax.text(max(p95[i], 0), y[i] + 0.2, f" {p95[i]:.2f}", va="center", fontsize=8)
    ax.set_yticks(y)
    ax.set_yticklabels(STAGES)
    ax.invert_yaxis()
    if budget:
        ax.axvline(budget, color="black", lw=1.2, ls="--", label=f"frame budget {budget:.1f} ms")
    ax.set_xlim(0, max(max(p95), budget or 0) * 1.15 or 1)
    ax.set_xlabel("ms per frame (wall clock, first frame excluded)")
    ax.set_title("Stage time: median (solid) and p95 (hatched)")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    parts.append(figure(fig, f"{uid}stage-bars", "Each stage's median and 95th percentile over "
                        "the frames after the first; the dashed line is the input's frame budget."))

    # Each stage over the frames, its own panel and linear scale, clipped at 1.5x its p99.
    window = max(5, (len(frames) // 40) | 1)
    fig, axes = plt.subplots(len(STAGES), 1, figsize=(9, 1.35 * len(STAGES) + 0.8), sharex=True)
    notes = []
    for ax, stage, colour in zip(axes, STAGES, COLOURS):
        v = np.array([f[stage + "_ms"] for f in frames])
        sv = np.array([f[stage + "_ms"] for f in steady])
        top = max(1.5 * float(np.percentile(sv, 99)), 1e-3)
        if not np.any(v > 0):
            ax.text(0.5, 0.5, f"{stage}: 0 ms on every frame (not run)", transform=ax.transAxes,
                    ha="center", va="center", fontsize=9, color="#555555")
            ax.set_ylim(0, 1)
        else:
            ax.plot(index, np.minimum(v, top), color=colour, lw=0.6, alpha=0.35)
            ax.plot(index, rolling_median(v, window), color=colour, lw=1.8)
            over = np.nonzero(v > top)[0]
            if len(over):
                ax.plot(index[over], np.full(len(over), top), "v", color=colour, ms=4)
                worst = over[np.argmax(v[over])]
                notes.append(f"{stage}: {len(over)} frame{'s' * (len(over) > 1)} above "
                             f"{top:.2f} ms (max {v[worst]:.1f} ms at frame {index[worst]})")
            ax.set_ylim(0, top * 1.05)
        ax.set_ylabel(f"{stage}\nms", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"Stage time per frame: rolling median over {window} frames (thick), "
                      "each frame (thin); clipped frames marked ▼", fontsize=9)
    axes[-1].set_xlabel("frame")
    fig.tight_layout()
    caption = ("Linear scale, each stage on its own axis, clipped at 1.5 times its 99th "
               "percentile. " + ("Clipped: " + "; ".join(notes) + "." if notes else
                                 "No frame was clipped."))
    parts.append(figure(fig, f"{uid}stage-series", html.escape(caption)))
    return "".join(parts)


def target_colours(names):
    return {n: TARGET_COLOURS[i % len(TARGET_COLOURS)] for i, n in enumerate(names)}


def errors_section(targets, names, uid):
    colours = target_colours(names)
    has_conf = any(np.isfinite(targets[n]["confidence"]).any() for n in names)
    fig, axes = plt.subplots(2 if has_conf else 1, 1, figsize=(9, 5.2 if has_conf else 3),
                             sharex=True, squeeze=False)
    ax = axes[0][0]
    for n in names:
        t = targets[n]
        frame, rms = np.array(t["frame"]), np.array(t["rms"])
        ax.plot(frame, rms, ".-", color=colours[n], lw=0.8, ms=2.5, label=n)
        unc = np.array([s == "uncertain" for s in t["state"]]) & np.isfinite(rms)
        if unc.any():
            ax.plot(frame[unc], rms[unc], "o", mfc="none", color=STATE_COLOURS["uncertain"],
                    ms=6, label=f"{n}: uncertain")
    ax.set_ylabel("reprojection RMS (px)")
    ax.set_ylim(bottom=0)
    ax.set_title("Reprojection RMS per frame" + (" and confidence" if has_conf else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    if has_conf:
        ax = axes[1][0]
        for n in names:
            t = targets[n]
            ax.plot(t["frame"], t["confidence"], ".-", color=colours[n], lw=0.8, ms=2.5, label=n)
        ax.set_ylabel("confidence")
        ax.set_ylim(0, 1.05)
        ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("frame")
    fig.tight_layout()
    note = "" if has_conf else (" No row of this run has a <code>confidence</code> (only "
                                "edge-tracked <code>corner_object</code> poses carry one).")
    return figure(fig, f"{uid}errors", "Per frame and target, from poses.csv's "
                  "<code>reprojection_rms_px</code> and <code>confidence</code>; gaps are "
                  "frames without a pose." + note)


def runs(frames, states):
    """Consecutive frames of one state as (state, first frame, length)."""
    out = []
    for f, s in sorted(zip(frames, states)):
        if out and out[-1][0] == s and out[-1][1] + out[-1][2] == f:
            out[-1][2] += 1
        else:
            out.append([s, f, 1])
    return out


def states_section(targets, names, uid):
    fig, ax = plt.subplots(figsize=(9, 0.5 * len(names) + 1.5))
    seen = set()
    for row, n in enumerate(names):
        for state, first, length in runs(targets[n]["frame"], targets[n]["state"]):
            ax.broken_barh([(first - 0.5, length)], (row - 0.4, 0.8),
                           facecolors=STATE_COLOURS[state])
            seen.add(state)
    ax.set_yticks(range(len(names)))
    ax.set_yticklabels(names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("frame")
    ax.set_title("Track state per target")
    handles = [Patch(color=STATE_COLOURS[s], label=s) for s in STATES if s in seen]
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return figure(fig, f"{uid}states", "poses.csv's <code>track</code> per frame: "
                  + ", ".join(f'<span class="swatch" style="background:{STATE_COLOURS[s]}"></span>{s}'
                              for s in STATES if s in seen)
                  + " (away: the target is not in view and was not just lost).")


def trajectory_section(targets, names, smooth, uid):
    parts = []
    for n in names:
        t = targets[n]
        time_of = dict(zip(t["frame"], t["time"]))
        if not t["pose"]:
            parts.append(f"<p>{html.escape(n)}: no pose in any frame.</p>")
            continue
        fig = plt.figure(figsize=(9, 4.2))
        grid = fig.add_gridspec(3, 2, width_ratios=[1.7, 1])
        axes = [fig.add_subplot(grid[0, 0])]
        axes += [fig.add_subplot(grid[k, 0], sharex=axes[0]) for k in (1, 2)]
        top = fig.add_subplot(grid[:, 1])
        series = [("measured", MEASURED, t["pose"])]
        if smooth and t["smooth"]:
            series.append(("smoothed", SMOOTHED, t["smooth"]))
        use_time = all(math.isfinite(time_of.get(f, math.nan)) for f in t["pose"])
        for label_, colour, poses in series:
            fs = sorted(poses)
            c = np.array([camera_position(poses[f]) for f in fs])
            x = np.array([time_of[f] for f in fs] if use_time else fs, dtype=float)
            breaks = np.nonzero(np.diff(fs) != 1)[0] + 1  # frames without a pose break the lines
            lw, alpha = (2.4, 0.45) if len(series) > 1 and label_ == "measured" else (1.1, 1.0)
            for k, ax in enumerate(axes):
                for sx, sc in zip(np.split(x, breaks), np.split(c[:, k], breaks)):
                    ax.plot(sx, sc, color=colour, lw=lw, alpha=alpha)
            for seg in np.split(c, breaks):
                top.plot(seg[:, 0], seg[:, 1], color=colour, lw=lw, alpha=alpha)
            top.plot(c[:1, 0], c[:1, 1], "o", color=colour, ms=4)
        for ax, axis in zip(axes, "xyz"):
            ax.set_ylabel(axis, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        for ax in axes[:-1]:
            ax.tick_params(labelbottom=False)
        axes[0].set_title(f"{n}: camera position in the target's frame (scene units)", fontsize=9)
        axes[-1].set_xlabel("time (s)" if use_time else "frame")
        top.set_title("top view: x (right), y (up); o: first pose", fontsize=9)
        top.set_aspect("equal", adjustable="datalim")
        top.tick_params(labelsize=7)
        top.grid(alpha=0.3)
        top.legend(handles=[Line2D([], [], color=c_, label=l_, lw=2)
                            for l_, c_, _ in series], fontsize=7, loc="best")
        fig.tight_layout()
        parts.append(figure(fig, f"{uid}trajectory-{len(parts)}",
                            f"{html.escape(n)}: the camera in the target's frame "
                            "(-R<sup>T</sup>t of poses.csv's <code>cam_from_target</code>, as "
                            "<code>--tum</code> writes it)"
                            + ("; red: the smoothed poses (poses.csv's <code>smooth_*</code>)"
                               if len(series) > 1 else "") + "."))
    return "".join(parts)


TRACKED = ("acquired", "tracked", "reacquired")


def second_differences(poses, frames):
    """timing.json's jitter terms over runs of three consecutive frames all in `frames`:
    (frame, |second difference of cam_from_target's t|, second difference of the rotation
    angle in degrees), as app/pipeline/reports.cpp computes them."""
    out = []
    keep = sorted(f for f in frames if f in poses)
    for a, b, c in zip(keep, keep[1:], keep[2:]):
        if c != b + 1 or b != a + 1:
            continue
        (Ra, ta), (Rb, tb), (Rc, tc) = poses[a], poses[b], poses[c]
        dt = (tc - tb) - (tb - ta)
        rb, rc = Rb @ Ra.T, Rc @ Rb.T
        out.append((c, float(np.linalg.norm(dt)), rotation_angle_deg(rb, rc)))
    return out


def jitter_section(targets, names, smooth, timing, uid):
    colours = target_colours(names)
    fig, axes = plt.subplots(2, 2, figsize=(9, 4.8), sharex=True)
    rows = []
    drawn = False
    for n in names:
        t = targets[n]
        tracked = {f for f, s in zip(t["frame"], t["state"]) if s in TRACKED}
        series = [("measured", t["pose"], "-", colours[n])]
        if smooth and t["smooth"]:
            series.append(("smoothed", t["smooth"], "--",
                           SMOOTHED if len(names) == 1 else colours[n]))
        for label_, poses, style, colour in series:
            st, sd = steps(poses, tracked), second_differences(poses, tracked)
            row = [n, label_, len(st)] + [None] * 6
            lw = 0.9 if label_ == "measured" else 1.3
            if st:
                f, dt, dr = (np.array(v) for v in zip(*st))
                axes[0][0].plot(f, dt, style, color=colour, lw=lw, label=f"{n} {label_}")
                axes[1][0].plot(f, dr, style, color=colour, lw=lw)
                row[3:7] = [dt.mean(), dt.std(), dr.mean(), dr.std()]
                drawn = True
            if sd:
                f, jt, jr = (np.array(v) for v in zip(*sd))
                axes[0][1].plot(f, jt, style, color=colour, lw=lw)
                axes[1][1].plot(f, jr, style, color=colour, lw=lw)
                row[7:9] = [math.sqrt(float(np.mean(jt ** 2))), math.sqrt(float(np.mean(jr ** 2)))]
            rows.append(row)
    if not drawn:
        plt.close(fig)
        return "<p>No two consecutive tracked frames: no jitter to show.</p>"
    axes[0][0].set_title("frame-to-frame step of the camera", fontsize=9)
    axes[0][1].set_title("second difference (jitter)", fontsize=9)
    axes[0][0].set_ylabel("translation\n(scene units)", fontsize=8)
    axes[1][0].set_ylabel("rotation\n(degrees)", fontsize=8)
    axes[0][0].legend(fontsize=7, ncol=2, loc="upper right")
    for ax in axes.flat:
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frame", fontsize=8)
    fig.tight_layout()
    cell = lambda v: "" if v is None else format(v, ".3g")  # noqa: E731
    table = ["<table><tr><th>target</th><th>poses</th><th>steps</th>"
             "<th>translation step mean</th><th>std</th><th>rotation step mean (deg)</th>"
             "<th>std</th><th>jitter: translation RMS</th><th>rotation RMS (deg)</th>"
             "<th>timing.json: translation</th><th>rotation (deg)</th></tr>"]
    for n, label_, count, tm, ts, rm, rs, jt, jr in rows:
        j = timing.get("targets", {}).get(n, {})
        if label_ == "smoothed":
            j = j.get("smoothed", {})
        table.append(f"<tr><td>{html.escape(n)}</td><td>{label_}</td><td>{count}</td>"
                     + "".join(f"<td>{cell(v)}</td>" for v in (tm, ts, rm, rs, jt, jr))
                     + f"<td>{cell(j.get('jitter_translation'))}</td>"
                     f"<td>{cell(j.get('jitter_rotation_deg'))}</td></tr>")
    table.append("</table>")
    return (figure(fig, f"{uid}jitter", "Over consecutive frames that are all "
                   "<code>acquired</code>, <code>tracked</code> or <code>reacquired</code>. Left: "
                   "the camera's step from the frame before (its own motion included). Right: "
                   "the second difference, (t<sub>i</sub> - t<sub>i-1</sub>) - (t<sub>i-1</sub> "
                   "- t<sub>i-2</sub>) of <code>cam_from_target</code>'s t and the same of the "
                   "rotation angle, which a steady motion leaves near 0"
                   + ("; dashed: the smoothed poses" if smooth else "") + ".")
            + "".join(table) + "<p class=\"note\">The jitter columns are the RMS of the second "
            "differences over tracked frames; timing.json's are the same over every frame with a "
            "pose (<code>uncertain</code> ones too).</p>")


def summary_section(report, targets, names_all, smooth, has_smooth):
    s = report["summary"]
    inp = report["input"]
    fps_in = inp.get("fps") or 0
    facts = [
        ("input", f"{inp.get('video', '?')} {inp.get('width', '?')}x{inp.get('height', '?')} "
                  f"at {fps_in:g} fps"),
        ("frames", f"{s['frames']} ({s.get('corrupt_frames', 0)} undecodable)"),
        ("speed", f"{s['fps']:.1f} fps end to end, wall {s['wall_s']:.2f} s"
                  + (f" ({s['fps'] / fps_in:.1f}x real time)" if fps_in else "")),
        ("artrack", f"{report.get('version', '?')} ({report.get('build_type', '?')}), "
                    f"{'pipelined' if report.get('pipelined') else 'sequential'}, renderer "
                    f"{report.get('renderer', '?')}"),
        ("targets", f"{len(names_all)}: " + ", ".join(names_all)),
        ("smoothed poses", ("shown" if smooth else "in poses.csv; add --smooth to show them")
         if has_smooth else "none (the run was not made with --smooth)"),
    ]
    out = ["<table class=\"facts\">"]
    out += [f"<tr><th>{k}</th><td>{html.escape(v)}</td></tr>" for k, v in facts]
    out.append("</table>")
    seen_states = [st for st in STATES if any(st in targets[n]["state"] for n in names_all)]
    out.append("<table><tr><th>target</th><th>rows</th><th>with a pose</th>"
               + "".join(f"<th>{st}</th>" for st in seen_states)
               + "<th>losses</th><th>flips</th><th>median RMS (px)</th></tr>")
    for n in names_all:
        t = targets[n]
        j = report.get("targets", {}).get(n, {})
        rms = np.array(t["rms"])
        rms = rms[np.isfinite(rms)]
        counts = "".join(f"<td>{t['state'].count(st)}</td>" for st in seen_states)
        out.append(f"<tr><td>{html.escape(n)}</td><td>{len(t['frame'])}</td><td>{len(t['pose'])}</td>"
                   f"{counts}<td>{j.get('losses', '')}</td><td>{j.get('flips', '')}</td>"
                   f"<td>{'' if not len(rms) else format(float(np.median(rms)), '.3g')}</td></tr>")
    out.append("</table>")
    return "".join(out)


STYLE = """
body { font-family: sans-serif; margin: 24px auto; max-width: 1000px; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc; margin-top: 1.6em; }
h3 { font-size: 1.05em; }
figure.chart { margin: 12px 0; }
figure.chart svg { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85em; color: #444; }
table { border-collapse: collapse; font-size: 0.85em; margin: 8px 0; }
th, td { border: 1px solid #ccc; padding: 2px 8px; text-align: left; }
td { font-variant-numeric: tabular-nums; }
pre { font-size: 0.78em; background: #f6f6f6; padding: 8px; overflow-x: auto; }
.swatch { display: inline-block; width: 0.9em; height: 0.9em; margin: 0 3px 0 6px; vertical-align: middle; }
.note { font-size: 0.85em; color: #444; }
"""


def run_parts(run_dir, smooth, uid="", heading=2, strict=True):
    """A run folder's sections (HTML), its timing report and its targets. --smooth on a run
    without smoothed poses is bad input (strict), or is ignored for it (a batch's entry)."""
    poses_path = os.path.join(run_dir, "poses.csv")
    timing_path = os.path.join(run_dir, "timing.json")
    for p in (timing_path, poses_path):
        if not os.path.isfile(p):
            die(f"{p}: missing (not an artrack overlay output folder)")
    report = load(timing_path)
    targets, has_smooth = load_poses(poses_path)
    if smooth and not has_smooth and not strict:
        smooth = False
    if smooth and not has_smooth:
        die(f"{poses_path}: column smooth_tx: missing (--smooth shows the smoothed poses of a "
            "run made with `artrack overlay --smooth`)")
    names_all = list(targets)
    names = names_all[:MAX_TARGETS]
    more = (f"<p class=\"note\">Charts show the first {MAX_TARGETS} of {len(names_all)} "
            "targets; the table lists all.</p>" if len(names_all) > MAX_TARGETS else "")
    h = f"h{heading}"
    sections = [
        ("summary", "Summary", summary_section(report, targets, names_all, smooth, has_smooth)
         + f"<pre>{html.escape(summary_text(report, timing_path))}</pre>"),
        ("timing", "Timing per stage", timing_section(report, uid)),
        ("errors", "Reprojection RMS and confidence", more + errors_section(targets, names, uid)),
        ("states", "Track states", states_section(targets, names, uid)),
        ("trajectory", "Trajectory" + (" (measured and smoothed)" if smooth else ""),
         trajectory_section(targets, names, smooth, uid)),
        ("jitter", "Jitter", jitter_section(targets, names, smooth, report, uid)),
    ]
    body = "".join(f'<section id="{uid}{sid}"><{h}>{title}</{h}>\n{content}</section>\n'
                   for sid, title, content in sections)
    return body, report, targets


def batch_parts(batch_dir, smooth):
    path = os.path.join(batch_dir, "batch_summary.json")
    try:
        with open(path) as f:
            table = json.load(f)
    except (OSError, ValueError) as e:
        die(f"{path}: cannot read batch summary: {e}")
    entries = table.get("entries", table) if isinstance(table, dict) else table
    if not isinstance(entries, list):
        die(f"{path}: not a batch summary (no list of entries)")
    head = ["<section id=\"batch\"><h2>Batch</h2><table><tr><th>entry</th><th>status</th>"
            "<th>frames</th><th>fps</th><th>frames without a pose</th><th>targets seen</th>"
            "<th>error</th></tr>"]
    body = []
    for i, e in enumerate(entries):
        if not isinstance(e, dict) or "id" not in e or "status" not in e:
            die(f"{path}: entries[{i}]: id or status missing")
        fps = e.get("fps")
        link = html.escape(str(e["id"]))
        ran = e["status"] in ("ok", "skipped") and os.path.isdir(os.path.join(batch_dir, str(e["id"])))
        if ran:
            link = f'<a href="#e{i}-summary">{link}</a>'
        value = lambda k: "" if e.get(k) is None else html.escape(str(e[k]))  # noqa: E731
        head.append(f"<tr><td>{link}</td><td>{html.escape(e['status'])}</td>"
                    f"<td>{value('frames')}</td><td>{'' if fps is None else format(fps, '.1f')}</td>"
                    f"<td>{value('frames_without_pose')}</td>"
                    f"<td>{html.escape(', '.join(e.get('targets_seen') or []))}</td>"
                    f"<td>{html.escape(e.get('error') or '')}</td></tr>")
        if ran:
            part, _, _ = run_parts(os.path.join(batch_dir, str(e["id"])), smooth, uid=f"e{i}-",
                                   heading=3, strict=False)
            body.append(f'<h2 id="entry-{i}">Entry {html.escape(str(e["id"]))}</h2>\n{part}')
    head.append("</table></section>\n")
    return "".join(head) + "".join(body)


def write_html(run_dir, output, smooth):
    run_dir = run_dir.rstrip("/") or "/"
    if not os.path.isdir(run_dir):
        die(f"{run_dir}: no such folder (give an `artrack overlay --out-dir` folder, or "
            "timing.json files)")
    if os.path.isfile(os.path.join(run_dir, "batch_summary.json")) and not os.path.isfile(
            os.path.join(run_dir, "poses.csv")):
        body, title = batch_parts(run_dir, smooth), f"artrack batch: {os.path.abspath(run_dir)}"
    else:
        body, _, _ = run_parts(run_dir, smooth)
        title = f"artrack run: {os.path.abspath(run_dir)}"
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>\n<body>\n"
            f"<h1>{html.escape(title)}</h1>\n{body}</body></html>\n")
    output = output or os.path.join(run_dir, "report.html")
    folder = os.path.dirname(os.path.abspath(output))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".report-", suffix=".html.tmp", dir=folder)
    except OSError as e:
        die(f"{output}: cannot write: {e.strerror or e}")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(page)
        os.chmod(tmp, 0o644)
        os.replace(tmp, output)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return output


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("inputs", nargs="+", metavar="RUN_DIR | TIMING.json",
                        help="a run's folder (poses.csv, timing.json) or a batch's, for the HTML "
                             "page; or one or two timing.json files, for the charts")
    parser.add_argument("-o", "--output", metavar="PATH", help="the HTML page (default RUN_DIR/report.html)")
    parser.add_argument("--smooth", action="store_true",
                        help="overlay the smoothed poses (a run made with artrack overlay --smooth)")
    parser.add_argument("--out-dir", metavar="DIR", help="timing.json files: where the charts go")
    args = parser.parse_args(argv)
    if len(args.inputs) == 1 and not args.inputs[0].endswith(".json"):
        if args.out_dir:
            parser.error("--out-dir is for timing.json files; a run folder's page goes to -o PATH")
        output = write_html(args.inputs[0], args.output, args.smooth)
        print(f"report: {output}")
        return 0
    if args.output or args.smooth:
        parser.error("-o and --smooth are for a run folder's HTML page, not timing.json files")
    if len(args.inputs) > 2:
        parser.error("give one report, or two to compare")
    reports = [load(p) for p in args.inputs]
    out_dir = args.out_dir or os.path.join(os.path.dirname(os.path.abspath(args.inputs[0])), "report")
    os.makedirs(out_dir, exist_ok=True)
    text = ""
    for i, (r, p) in enumerate(zip(reports, args.inputs)):
        prefix = "" if len(reports) == 1 else "AB"[i] + "_"
        charts(r, p, out_dir, prefix)
        text += summary_text(r, p) + "\n"
    if len(reports) == 2:
        text += compare(reports[0], args.inputs[0], reports[1], args.inputs[1], out_dir)
    with open(os.path.join(out_dir, "summary.txt"), "w") as f:
        f.write(text)
    sys.stdout.write(text)
    print(f"charts in {out_dir}")
    return 0


if __name__ == "__main__":
    main()
