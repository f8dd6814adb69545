#!/usr/bin/python3
"""A long run's memory: `artrack overlay` on a long synthetic clip, its resident memory (RSS,
from /proc) read beside the progress line's frame count, and the growth per frame from the
frames 20-35 % of the run to frames 80-95 % (medians of each window; warm-up left out: the
queues fill, the detectors' buffers reach their size).

Usage: tests/bench/long_run_memory.py [ARTRACK] [--clip DIR] [--frames N] [--env NAME=VALUE]
(ARTRACK: build/app/artrack; the clip, `artrack synth --seconds N/30`, is made into DIR once,
default /tmp/artrack_long_run; --env, e.g. MALLOC_ARENA_MAX=1, tells fragmentation from what
is kept.) Needs only the standard library.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("artrack", nargs="?", default=os.path.join(ROOT, "build", "app", "artrack"))
    ap.add_argument("--clip", default="/tmp/artrack_long_run")
    ap.add_argument("--frames", type=int, default=6000)
    ap.add_argument("--env", action="append", default=[])
    a = ap.parse_args()
    video = os.path.join(a.clip, "sample.mp4")
    if not os.path.exists(video):
        subprocess.run([a.artrack, "synth", "--out-dir", a.clip, "--seconds",
                        str(a.frames / 30 + 1)], check=True)
    env = dict(os.environ)
    for kv in a.env:
        k, v = kv.split("=", 1)
        env[k] = v
    with tempfile.TemporaryDirectory() as out:
        log_path = os.path.join(out, "log.txt")
        with open(log_path, "w") as log:
            p = subprocess.Popen([a.artrack, "overlay", "--progress-every", "0.5", "--frames",
                                  f"0:{a.frames}", "--video", video, "--calib",
                                  os.path.join(a.clip, "calib.yml"), "--scene",
                                  os.path.join(ROOT, "data", "sample", "scene.json"),
                                  "--out-dir", out], stderr=log, env=env)
            samples = []  # (frames written, RSS kB)
            while p.poll() is None:
                try:
                    with open(f"/proc/{p.pid}/status") as f:
                        rss = [int(l.split()[1]) for l in f if l.startswith("VmRSS")]
                except OSError:
                    break
                with open(log_path) as f:
                    frames = re.findall(r"frame (\d+)", f.read())
                if rss and frames:
                    samples.append((int(frames[-1]), rss[0]))
                time.sleep(0.25)
        if p.wait() != 0:
            sys.exit(f"artrack exited {p.returncode}: {open(log_path).read()[-500:]}")
    def window(lo, hi):  # median frame and median RSS: one reading is off by the queued frames
        inside = [s for s in samples if lo * a.frames <= s[0] <= hi * a.frames]
        frames, rss = sorted(s[0] for s in inside), sorted(s[1] for s in inside)
        return frames[len(frames) // 2], rss[len(rss) // 2]

    early, late = window(0.2, 0.35), window(0.8, 0.95)
    for q in (0.1, 0.25, 0.5, 0.75, 0.95):
        s = min(samples, key=lambda s: abs(s[0] - a.frames * q))
        print(f"frame {s[0]:6d}: RSS {s[1] / 1024:.1f} MB")
    print(f"growth from frame {early[0]} to {late[0]}: "
          f"{(late[1] - early[1]) * 1024 / (late[0] - early[0]):.0f} bytes a frame")


if __name__ == "__main__":
    main()
