#!/usr/bin/python3
"""Derives the dot layout and the camera of ViSP's mire-2 recording from its images alone.

    /usr/bin/python3 scripts/derive_mire2.py [--frames DIR] [--out-dir data/visp_mire2]
        [--centroids build/mire2_centroids.csv] [--long-side 0.1]

ViSP ships the 501 frames (Debian visp-images-data, GPL-2, read in place) without a 3D layout
or a camera: a black plate with four white dots at the corners of a rectangle and a larger one
near its centre. This script
  1. finds the five dots in every frame (threshold, connected components, area, ellipse fit and
     a dark surround: the dots are white on the black plate, the clutter around is not), labels
     them in the first frame (the largest is the centre dot; the corners by their angle around
     it) and follows each by its nearest neighbour from the previous frame, moved on at the
     last frame-to-frame velocity;
  2. fits, jointly over all frames, the focal length (square pixels, principal point at the
     image centre, no distortion), the rectangle's side ratio and the centre dot's in-plane
     position, with one pose per frame, by minimizing the reprojection error (Levenberg-
     Marquardt on the sparse problem: bundle adjustment with a planar target, Zhang 2000 for the
     planar calibration it reduces to, Triggs et al. 2000 for the sparse structure). The start
     is a scan of f and the ratio on every 10th frame, each frame posed by IPPE (Collins &
     Bartoli 2014) and refined;
  3. writes calib.yml and scene.json beside data/visp_cube's, and the per-frame centroids (a
     CSV outside the repository: derived from the GPL-2 images) for mire2_bench's check.

The absolute scale cannot be seen: the long side is set to --long-side metres, so translations
are known only up to that scale (rotations and pixels are not affected).
"""
import argparse
import json
import math
import os
import sys

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

FRAMES = "/usr/share/visp-images-data/ViSP-images/mire-2"
WIDTH, HEIGHT = 384, 288


def candidates(gray, threshold=200):
    """White spots on a dark surround: (centroid x, y, area) per spot, binary centroids (as ViSP's
    vpDot2 takes them), pixel centres at integer coordinates."""
    _, mask = cv2.threshold(gray, threshold, 255, cv2.THRESH_BINARY)
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    out = []
    for k in range(1, n):
        x, y, w, h, area = stats[k]
        if area < 12 or area > 6000:
            continue
        if x == 0 or y == 0 or x + w >= gray.shape[1] or y + h >= gray.shape[0]:
            continue
        blob = (labels[y:y + h, x:x + w] == k).astype(np.uint8)
        contours, _ = cv2.findContours(blob, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        c = max(contours, key=len)
        if len(c) < 5:
            continue
        (_, _), (a, b), _ = cv2.fitEllipse(c)
        if a <= 0 or b <= 0:
            continue
        # The contour runs through boundary pixel centres: the spot is a pixel wider.
        a, b = a + 1, b + 1
        fill = area / (math.pi * a * b / 4)  # 1 for a filled ellipse
        if not 0.75 < fill < 1.25 or min(a, b) / max(a, b) < 0.25:
            continue
        # The surround: a ring as wide as a third of the spot around it, mostly dark (the plate;
        # a dot near the plate's border has the white box in part of its ring).
        pad = max(3, int(0.35 * max(w, h)))
        x0, y0 = max(0, x - pad), max(0, y - pad)
        x1, y1 = min(gray.shape[1], x + w + pad), min(gray.shape[0], y + h + pad)
        sub = labels[y0:y1, x0:x1] == k
        ring = cv2.dilate(sub.astype(np.uint8), np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)) > 0
        ring &= ~cv2.dilate(sub.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        if ring.sum() == 0 or np.median(gray[y0:y1, x0:x1][ring]) > 160:
            continue
        out.append((centroids[k][0], centroids[k][1], float(area)))
    return out


def detect_sequence(frames_dir):
    """Per frame the five centroids, in the order: the four corners (top-left, top-right,
    bottom-right, bottom-left in the first frame) and the centre dot."""
    tracks, prev, velocity = [], None, np.zeros((5, 2))
    for i in range(1, 100000):
        path = os.path.join(frames_dir, "image.%04d.pgm" % i)
        if not os.path.exists(path):
            break
        gray = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        if gray is None:
            break
        c = candidates(gray)
        if prev is None:
            if len(c) < 5:
                sys.exit("%s: %d spots found, 5 needed" % (path, len(c)))
            c.sort(key=lambda s: -s[2])
            centre = np.array(c[0][:2])
            # The four spots nearest the centre dot among the rest are the corners.
            rest = sorted(c[1:], key=lambda s: np.hypot(s[0] - centre[0], s[1] - centre[1]))[:4]
            # Image y points down: top-left has the angle nearest -135 degrees, then clockwise
            # on the screen (increasing atan2 angle).
            ang = [math.atan2(s[1] - centre[1], s[0] - centre[0]) for s in rest]
            order = np.argsort([(a + 3 * math.pi / 4) % (2 * math.pi) for a in ang])
            pts = np.array([rest[k][:2] for k in order] + [centre])
        else:
            guess = prev + velocity
            cand = np.array([s[:2] for s in c]) if c else np.zeros((0, 2))
            pts = np.full((5, 2), np.nan)
            used = set()
            for j in range(5):
                if len(cand) == 0:
                    break
                d = np.hypot(*(cand - guess[j]).T)
                k = int(np.argmin(d))
                if d[k] < 15 and k not in used:
                    pts[j] = cand[k]
                    used.add(k)
            if np.isnan(pts).any():
                sys.exit("%s: not every dot found within 15 px of its prediction" % path)
            velocity = pts - prev
        tracks.append(pts)
        prev = pts
    return np.array(tracks)


def model_points(ratio, centre, long_side=1.0):
    """Corners TL, TR, BR, BL (first frame's image order) and the centre dot: x along TL->TR,
    y along BL->TL (up the first image), so z points out of the plate, towards the camera."""
    a, b = long_side / 2, ratio * long_side / 2
    return np.array([[-a, b, 0], [a, b, 0], [a, -b, 0], [-a, -b, 0],
                     [centre[0] * long_side, centre[1] * long_side, 0]], float)


def camera_matrix(f):
    return np.array([[f, 0, WIDTH / 2], [0, f, HEIGHT / 2], [0, 0, 1]], float)


def poses(obs, f, ratio, centre):
    """Each frame's pose for a given camera and layout: the planar solver (IPPE, Collins &
    Bartoli 2014) refined by Levenberg-Marquardt; the summed squared residual (px^2)."""
    obj = model_points(ratio, centre)
    k = camera_matrix(f)
    rv, tv, sq = [], [], 0.0
    for o in obs:
        _, r, t = cv2.solvePnP(obj, o, k, None, flags=cv2.SOLVEPNP_IPPE)
        r, t = cv2.solvePnPRefineLM(obj, o, k, None, r, t)
        sq += float(((project(obj, r.ravel(), t.ravel(), f) - o) ** 2).sum())
        rv.append(r.ravel())
        tv.append(t.ravel())
    return rv, tv, sq


def project(points, rvec, tvec, f):
    r, _ = cv2.Rodrigues(rvec)
    q = points @ r.T + tvec
    return np.column_stack([f * q[:, 0] / q[:, 2] + WIDTH / 2, f * q[:, 1] / q[:, 2] + HEIGHT / 2])


def bundle(obs, f, ratio, centre, rvecs, tvecs):
    """Joint Levenberg-Marquardt over f, the ratio, the centre dot (x, y) and every frame's pose
    (long side fixed at 1: the scale gauge)."""
    n = len(obs)
    x0 = np.concatenate([[f, ratio, centre[0], centre[1]],
                         np.column_stack([np.array(rvecs).reshape(n, 3),
                                          np.array(tvecs).reshape(n, 3)]).ravel()])

    def residuals(x):
        pts = model_points(x[1], x[2:4])
        poses = x[4:].reshape(n, 6)
        out = np.empty((n, 5, 2))
        for i in range(n):
            out[i] = project(pts, poses[i, :3], poses[i, 3:], x[0]) - obs[i]
        return out.ravel()

    sparsity = lil_matrix((10 * n, 4 + 6 * n), dtype=int)
    for i in range(n):
        sparsity[10 * i:10 * i + 10, 0:4] = 1
        sparsity[10 * i:10 * i + 10, 4 + 6 * i:10 + 6 * i] = 1
    fit = least_squares(residuals, x0, jac_sparsity=sparsity, method="trf", x_scale="jac",
                        xtol=1e-12, ftol=1e-12)
    # Standard errors of the four shared numbers: their block of the Gauss-Newton covariance,
    # by the Schur complement of the per-frame pose blocks (Triggs et al. 2000, sec. 6).
    r = fit.fun.reshape(n, 5, 2)
    sigma2 = float((fit.fun ** 2).sum() / (fit.fun.size - fit.x.size))
    J = fit.jac.toarray() if hasattr(fit.jac, "toarray") else np.asarray(fit.jac)
    schur = np.zeros((4, 4))
    for i in range(n):
        rows = J[10 * i:10 * i + 10]
        a, b = rows[:, :4], rows[:, 4 + 6 * i:10 + 6 * i]
        schur += a.T @ a - a.T @ b @ np.linalg.solve(b.T @ b, b.T @ a)
    cov = np.linalg.inv(schur) * sigma2
    return fit.x, r, np.sqrt(np.diag(cov)[:4])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", default=FRAMES)
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(here)
    ap.add_argument("--out-dir", default=os.path.join(root, "data", "visp_mire2"))
    ap.add_argument("--centroids", default=os.path.join(root, "build", "mire2_centroids.csv"))
    ap.add_argument("--long-side", type=float, default=0.1)
    args = ap.parse_args()

    obs = detect_sequence(args.frames)
    n = len(obs)
    if n == 0:
        sys.exit("no frames %s/image.NNNN.pgm (Debian visp-images-data)" % args.frames)
    print("frames: %d, five dots found and followed in each" % n, flush=True)

    # The start: f and the ratio scanned on every 10th frame with the centre dot at the
    # rectangle's centre, each frame posed on its own (the joint fit below frees all of them).
    best = None
    for f in np.arange(400.0, 1000.0, 50.0):
        for ratio in np.arange(0.60, 1.50, 0.04):
            _, _, sq = poses(obs[::10], f, ratio, (0.0, 0.0))
            if best is None or sq < best[0]:
                best = (sq, f, ratio)
    sq0, f0, ratio0 = best
    print("scan: f %.0f px, ratio %.2f, rms %.3f px (centre dot at the rectangle's centre)"
          % (f0, ratio0, math.sqrt(sq0 / (5 * len(obs[::10])))), flush=True)
    rv, tv, _ = poses(obs, f0, ratio0, (0.0, 0.0))

    x, r, se = bundle(obs, f0, ratio0, (0.0, 0.0), rv, tv)
    f, ratio, cx, cy = x[:4]
    err = np.hypot(r[..., 0], r[..., 1])
    rms = math.sqrt((r ** 2).sum() / (n * 5))
    print("joint fit: f %.2f px (+-%.2f), side ratio TL-BL / TL-TR %.4f (+-%.4f), centre dot at "
          "(%.4f, %.4f) TL-TR sides (+-%.4f, %.4f)"
          % (f, se[0], ratio, se[1], cx, cy, se[2], se[3]))
    print("residuals: rms %.3f px, mean %.3f, p99 %.3f, worst %.3f px (frame %d); per dot rms %s"
          % (rms, err.mean(), np.percentile(err, 99), err.max(),
             1 + int(np.argmax(err.max(axis=1))),
             " ".join("%.3f" % math.sqrt((r[:, j] ** 2).sum() / n) for j in range(5))))

    # Is the principal point at the image centre? Freed for the check only (every 5th frame:
    # cv2.calibrateCamera's dense solver is slow on hundreds of views).
    obj = model_points(ratio, (cx, cy)).astype(np.float32)
    flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_ASPECT_RATIO |
             cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 |
             cv2.CALIB_FIX_K3)
    sub = obs[::5]
    rms_pp, k_pp, _, _, _ = cv2.calibrateCamera(
        [obj] * len(sub), [o.astype(np.float32) for o in sub], (WIDTH, HEIGHT), camera_matrix(f),
        np.zeros(5), flags=flags)
    print("check, principal point free (every 5th frame): (%.1f, %.1f), f %.1f px, rms %.3f px"
          % (k_pp[0, 2], k_pp[1, 2], k_pp[0, 0], rms_pp), flush=True)

    # x along the long side: when the fitted ratio exceeds 1 the TL-BL side is the long one,
    # and the frame is turned a quarter about z (x along TL->BL, z still towards the camera).
    pts = model_points(ratio, (cx, cy), 1.0)
    if ratio > 1:
        pts = np.column_stack([-pts[:, 1], pts[:, 0], pts[:, 2]]) / ratio
    pts *= args.long_side
    print("short / long side %.4f; centre dot %.2f, %.2f mm from the rectangle's centre at a "
          "long side of 100 mm" % (min(ratio, 1 / ratio), 1000 * pts[4, 0] * 0.1 / args.long_side,
                                   1000 * pts[4, 1] * 0.1 / args.long_side))
    print("layout (metres, long side %.3f): %s" % (args.long_side,
          " ".join("(%.5f, %.5f)" % (p[0], p[1]) for p in pts)))

    os.makedirs(args.out_dir, exist_ok=True)
    with open(os.path.join(args.out_dir, "calib.yml"), "w") as out:
        out.write(
            "%%YAML:1.0\n---\n"
            "# The camera of ViSP's mire-2 recording, fitted to its images by\n"
            "# scripts/derive_mire2.py (ViSP ships none): square pixels, principal point at the\n"
            "# image centre, no distortion. The images stay in Debian's visp-images-data (GPL-2);\n"
            "# only these numbers are here.\n"
            "image_width: %d\nimage_height: %d\n"
            "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
            "   data: [ %.4f, 0., %.1f, 0., %.4f, %.1f, 0., 0., 1. ]\n"
            "distortion_coefficients: !!opencv-matrix\n   rows: 5\n   cols: 1\n   dt: d\n"
            "   data: [ 0., 0., 0., 0., 0. ]\n" % (WIDTH, HEIGHT, f, WIDTH / 2, f, HEIGHT / 2))
    r5 = [[round(float(v), 6) for v in p] for p in pts]
    scene_points = ",\n                ".join(json.dumps(p) for p in r5)
    long_side, short_side = args.long_side, args.long_side * min(ratio, 1 / ratio)
    with open(os.path.join(args.out_dir, "scene.json"), "w") as out:
        out.write(
            '{\n  "targets": [\n'
            '    {"name": "mire", "type": "corner_object", "detector": "bright_blobs",\n'
            '     "points": [%s],\n'
            # The dots are printed on the plate's +z side (z towards the camera in frame 1).
            '     "facing": [0, 0, 1], "use_points": true}\n'
            '  ],\n  "objects": [\n'
            '    {"type": "box", "target": "mire", "size": [%.4f, %.4f, 0.004],\n'
            '     "color": [0.2, 0.6, 1.0], "opacity": 0.35, "edge_color": [1, 1, 1],'
            ' "edge_width": 2}\n'
            '  ]\n}\n' % (scene_points, 1.2 * long_side, 1.2 * short_side))
    os.makedirs(os.path.dirname(os.path.abspath(args.centroids)), exist_ok=True)
    with open(args.centroids, "w") as out:
        out.write("frame,tl_x,tl_y,tr_x,tr_y,br_x,br_y,bl_x,bl_y,centre_x,centre_y\n")
        for i, o in enumerate(obs):
            out.write("%d,%s\n" % (i, ",".join("%.4f" % v for v in o.ravel())))
    print("wrote %s/calib.yml, %s/scene.json, %s" % (args.out_dir, args.out_dir, args.centroids))


if __name__ == "__main__":
    main()
