#!/usr/bin/python3
"""Frame-timing charts and summaries from `artrack overlay`'s timing.json.

  scripts/report.py out/timing.json [--out-dir DIR]      charts + summary for one run
  scripts/report.py A.json B.json [--out-dir DIR]        the same for both, and A against B

Writes (in DIR, default: next to the first report, in report/):
  stages.png     per-stage time over the frames (wall clock, ms)
  latency.png    histogram of the decode-to-encode latency, p50 / p90 / p99 marked
  budget.png     mean CPU time per stage against the real-time budget of the input's rate
  summary.txt    the same figures as text
  compare.png    (two reports) mean stage CPU time side by side
Uses Debian's matplotlib (hence /usr/bin/python3). Exit 2 on unreadable input.
"""
import argparse
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["decode", "detect", "pose", "render", "composite", "encode"]
COLOURS = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860"]


def load(path):
    try:
        with open(path) as f:
            report = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"{path}: cannot read timing report: {e}")
    for key in ("frames", "summary", "input"):
        if key not in report:
            sys.exit(f"{path}: {key}: missing (not an artrack timing.json)")
    if not report["frames"]:
        sys.exit(f"{path}: frames: empty")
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


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("reports", nargs="+", help="one or two timing.json files")
    parser.add_argument("--out-dir", help="where the charts go")
    args = parser.parse_args()
    if len(args.reports) > 2:
        parser.error("give one report, or two to compare")
    reports = [load(p) for p in args.reports]
    out_dir = args.out_dir or os.path.join(os.path.dirname(os.path.abspath(args.reports[0])), "report")
    os.makedirs(out_dir, exist_ok=True)
    text = ""
    for i, (r, p) in enumerate(zip(reports, args.reports)):
        prefix = "" if len(reports) == 1 else "AB"[i] + "_"
        charts(r, p, out_dir, prefix)
        text += summary_text(r, p) + "\n"
    if len(reports) == 2:
        text += compare(reports[0], args.reports[0], reports[1], args.reports[1], out_dir)
    with open(os.path.join(out_dir, "summary.txt"), "w") as f:
        f.write(text)
    sys.stdout.write(text)
    print(f"charts in {out_dir}")


if __name__ == "__main__":
    main()
