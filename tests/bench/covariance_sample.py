#!/usr/bin/python3
"""The pose covariance (`artrack overlay --covariance`) against ground truth on rendered clips:
how the spread it predicts compares with the poses' real errors when the corners come from the
detector on rendered images (blur, sensor noise, edges shared by a tag's corners) rather than
from independent noise, which tests/core/pose_covariance_test.cpp checks.

For each clip: per parameter (wx wy wz tx ty tz: the rotation error about the camera's axes,
the translation error), the RMS error against ground truth over the RMS predicted standard
deviation (1 when the covariance is right; above 1 when the poses are worse than it says), and
the mean squared Mahalanobis distance e^T C^-1 e (6 when right); and the ratios again at the
noise the residuals show without the pose stage's 0.05 px floor.

Usage: tests/bench/covariance_sample.py [ARTRACK] [CLIP_DIR ...]
  ARTRACK: build/app/artrack; CLIP_DIR: folders as `artrack synth --out-dir` writes them
  (default: data/sample). Needs Debian's numpy and cv2 (/usr/bin/python3).
"""
import csv
import os
import subprocess
import sys
import tempfile

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
AXES = ("wx", "wy", "wz", "tx", "ty", "tz")


def covariance(row):
    c = np.zeros((6, 6))
    for i in range(6):
        for j in range(i, 6):
            c[i, j] = c[j, i] = float(row[f"cov_{AXES[i]}_{AXES[j]}"])
    return c


def measure(artrack, clip):
    with tempfile.TemporaryDirectory() as tmp:
        video = os.path.join(clip, "sample.mp4")
        subprocess.run([artrack, "overlay", "--no-progress", "--covariance", "--video", video,
                        "--calib", os.path.join(clip, "calib.yml"),
                        "--scene", os.path.join(clip, "scene.json"),
                        "--out", os.path.join(tmp, "o.mp4"),
                        "--poses", os.path.join(tmp, "poses.csv"),
                        "--timing", os.path.join(tmp, "timing.json")], check=True)
        rows = list(csv.DictReader(open(os.path.join(tmp, "poses.csv"))))
    truth = {int(r["frame"]): r for r in csv.DictReader(open(os.path.join(clip, "ground_truth.csv")))}
    rot = lambda r, p: cv2.Rodrigues(np.array([float(r[p + k]) for k in ("rx", "ry", "rz")]))[0]
    e2, var, maha, noise, unfloored, rotation_maha = [], [], [], [], [], []
    pooled = -1.0
    for r in rows:
        if r["status"] != "ok" or not r["cov_noise_px"]:
            continue
        # The pose stage's pooled noise without its 0.05 px floor (pose_stage.cpp).
        n, rms = int(r["points"]), float(r["reprojection_rms_px"])
        s2 = rms * rms * n / (2 * n - 6)
        pooled = s2 if pooled < 0 else 0.9 * pooled + 0.1 * s2
        unfloored.append(np.sqrt(pooled) / float(r["cov_noise_px"]))
        g = truth[int(r["frame"])]
        e = np.concatenate([cv2.Rodrigues(rot(r, "") @ rot(g, "").T)[0].ravel(),
                            [float(r[k]) - float(g[k]) for k in ("tx", "ty", "tz")]])
        c = covariance(r)
        e2.append(e * e)
        var.append(np.diag(c))
        maha.append(e @ np.linalg.solve(c, e))
        rotation_maha.append(e[:3] @ np.linalg.solve(c[:3, :3], e[:3]))
        noise.append(float(r["cov_noise_px"]))
    # Flips (the planar ambiguity's other minimum: a rotation error no noise explains, a squared
    # Mahalanobis distance of the rotation over 50) are counted and the ratios given without
    # them too: the covariance describes the spread about a minimum.
    flips = np.array(rotation_maha) > 50
    kept = ~flips
    ratio_kept = np.sqrt(np.mean(np.array(e2)[kept], axis=0) / np.mean(np.array(var)[kept], axis=0))
    ratio = np.sqrt(np.mean(e2, axis=0) / np.mean(var, axis=0))
    scale = np.array(unfloored)[:, None] ** 2
    ratio_unfloored = np.sqrt(np.mean(e2, axis=0) / np.mean(np.array(var) * scale, axis=0))
    print(f"{clip}: {len(e2)} poses, cov_noise_px median {np.median(noise):.3f}; "
          "RMS error / RMS predicted std (wx wy wz tx ty tz): "
          + " ".join(f"{x:.2f}" for x in ratio)
          + f"; mean Mahalanobis^2 {np.mean(maha):.1f} (6 if right); at the residuals' noise "
          f"without the 0.05 px floor (median {np.median(noise) * np.median(unfloored):.3f} px): "
          + " ".join(f"{x:.2f}" for x in ratio_unfloored)
          + f"; {flips.sum()} flips, without them: " + " ".join(f"{x:.2f}" for x in ratio_kept))


def main():
    args = sys.argv[1:]
    artrack = args.pop(0) if args and not os.path.isdir(args[0]) else os.path.join(
        ROOT, "build", "app", "artrack")
    for clip in args or [os.path.join(ROOT, "data", "sample")]:
        measure(artrack, clip)


if __name__ == "__main__":
    main()
