#!/usr/bin/python3
"""Pose smoothing (`artrack overlay --smooth`) against ground truth, on the bundled sample and
on clips `artrack synth` renders with hand-held shake and from farther away (small tags: the
noisy, flip-prone poses users see jitter on).

For each clip, with the causal filter alone (--smooth-lag 0) and with the default three frames
of look-ahead: raw (poses.csv's measured pose) and smoothed (its smooth_* columns) mean
rotation and translation error, and jitter: the RMS of the frame-to-frame change of the error
(how much the overlay shakes against the world; the camera's own motion does not count).

Usage: tests/bench/smoothing.py [ARTRACK] [--clips DIR]   (ARTRACK: build/app/artrack)
Needs Debian's numpy and cv2 (/usr/bin/python3).
"""
import csv
import json
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def errors(truth_csv, poses_csv):
    truth = {int(r["frame"]): r for r in csv.DictReader(open(truth_csv))}
    rot = lambda v: cv2.Rodrigues(np.array(v, float))[0]
    out = {"": ([], []), "smooth_": ([], [])}
    frames = 0
    for r in csv.DictReader(open(poses_csv)):
        if r["status"] != "ok" or r["smooth"] == "none":
            continue
        g = truth[int(r["frame"])]
        rg = rot([float(g[k]) for k in ("rx", "ry", "rz")])
        tg = np.array([float(g[k]) for k in ("tx", "ty", "tz")])
        frames += 1
        for prefix, (e_rot, e_trans) in out.items():
            re = rot([float(r[prefix + k]) for k in ("rx", "ry", "rz")])
            e_rot.append(cv2.Rodrigues(re @ rg.T)[0].ravel())
            e_trans.append(np.array([float(r[prefix + k]) for k in ("tx", "ty", "tz")]) - tg)
    result = {}
    for prefix, (e_rot, e_trans) in out.items():
        e, t = np.array(e_rot), np.array(e_trans)
        result[prefix or "raw"] = (
            np.degrees(np.linalg.norm(e, axis=1)).mean(),
            np.degrees(np.sqrt((np.diff(e, axis=0) ** 2).sum(1).mean())),
            1000 * np.linalg.norm(t, axis=1).mean(),
            1000 * np.sqrt((np.diff(t, axis=0) ** 2).sum(1).mean()))
    return frames, result


def main():
    args = sys.argv[1:]
    clips = os.path.join(tempfile.gettempdir(), "artrack_smoothing_clips")
    if "--clips" in args:
        i = args.index("--clips")
        clips = args[i + 1]
        del args[i:i + 2]
    artrack = os.path.abspath(args[0]) if args else os.path.join(ROOT, "build/app/artrack")
    cases = [("bundled sample (640x480, 0.3-0.5 m)", os.path.join(ROOT, "data/sample"), None),
             ("hand-held: 1 deg shake at 3-7 Hz, 0.7-1.1 m", os.path.join(clips, "shake1_x2.2"),
              ["--shake", "1.0", "--distance-scale", "2.2"]),
             ("hand-held: 0.3 deg shake, 1-1.6 m (small tags)", os.path.join(clips, "shake0.3_x3"),
              ["--shake", "0.3", "--distance-scale", "3"]),
             ("steady, 1-1.6 m (small tags)", os.path.join(clips, "shake0_x3"),
              ["--distance-scale", "3"])]
    print("| clip | look-ahead | frames | rotation error mean, raw -> smoothed (deg) | "
          "rotation jitter | translation error mean (mm) | translation jitter (mm) | outliers | "
          "resets |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (name, folder, synth), lag in [(c, lag) for c in cases for lag in (0, 3)]:
        if synth and not os.path.exists(os.path.join(folder, "ground_truth.csv")):
            subprocess.run([artrack, "synth", "--out-dir", folder] + synth, check=True,
                           stderr=subprocess.DEVNULL)
        with tempfile.TemporaryDirectory() as out:
            subprocess.run([artrack, "overlay", "--no-progress", "--smooth",
                            "--smooth-lag", str(lag),
                            "--video", os.path.join(folder, "sample.mp4"),
                            "--calib", os.path.join(folder, "calib.yml"),
                            "--scene", os.path.join(folder, "scene.json"),
                            "--out", os.path.join(out, "o.mp4"),
                            "--poses", os.path.join(out, "poses.csv"),
                            "--timing", os.path.join(out, "timing.json")], check=True,
                           stderr=subprocess.DEVNULL, cwd=out)
            frames, r = errors(os.path.join(folder, "ground_truth.csv"),
                               os.path.join(out, "poses.csv"))
            s = json.load(open(os.path.join(out, "timing.json")))["targets"]["board"]["smoothed"]
        raw, sm = r["raw"], r["smooth_"]
        print(f"| {name} | {lag} | {frames} | {raw[0]:.4f} -> {sm[0]:.4f} | {raw[1]:.4f} -> {sm[1]:.4f} | "
              f"{raw[2]:.3f} -> {sm[2]:.3f} | {raw[3]:.3f} -> {sm[3]:.3f} | {s['outliers']} | "
              f"{s['resets']} |")


if __name__ == "__main__":
    main()
