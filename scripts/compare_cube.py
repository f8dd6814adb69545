#!/usr/bin/python3
"""Sets an artrack poses.csv against a peer's poses (ViSP's vpMbEdgeTracker on mbt/cube, written
by build/tests/bench/visp_cube_peer) frame by frame: the model corners projected by both poses,
their mean distance in pixels, and the rotation and translation differences.

  /usr/bin/python3 scripts/compare_cube.py out/poses.csv visp.csv [--target cube]
      [--frames /usr/share/visp-images-data/ViSP-images/mbt/cube/image%04d.pgm]

With --frames, each pose is also scored against the image alone, the same way for both: the
cube's projected silhouette (convex hull of its corners) sampled every pixel, and the mean
distance of those samples to the nearest Canny edge of the frame (capped at 10 px). Neither
tracker computes this score, so it can say which of two disagreeing poses the image supports.
"""
import argparse
import csv
import sys

import numpy as np

CORNERS = np.array([[0, 0, 0], [-.084, 0, 0], [-.084, .084, 0], [0, .084, 0],
                    [0, 0, .084], [-.084, 0, .084], [-.084, .084, .084], [0, .084, .084]])


def rotation(v):
    v = np.asarray(v, float)
    a = np.linalg.norm(v)
    if a < 1e-12:
        return np.eye(3)
    k = v / a
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def read(path, target=None):
    poses = {}
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        if target is not None and r.get("target", target) != target:
            continue
        if "status" in r and r["status"] != "ok":
            continue
        poses[int(r["frame"])] = (rotation([float(r[k]) for k in ("rx", "ry", "rz")]),
                                  np.array([float(r[k]) for k in ("tx", "ty", "tz")]))
    return poses, len(rows)


def project(K, pose, points):
    R, t = pose
    q = points @ R.T + t
    return (q[:, :2] / q[:, 2:3]) * [K[0], K[1]] + [K[2], K[3]]


def outline_score(K, pose, image):
    """Mean distance (px, capped at 10) of the projected silhouette to the frame's Canny edges."""
    import cv2
    h, w = image.shape
    pts = project(K, pose, CORNERS).astype(np.float32)
    hull = cv2.convexHull(pts).reshape(-1, 2)
    edges = cv2.Canny(cv2.GaussianBlur(image, (5, 5), 1.0), 20, 60)
    dist = cv2.distanceTransform(255 - edges, cv2.DIST_L2, 5)
    samples = []
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        n = max(2, int(np.linalg.norm(b - a)))
        for t in np.linspace(0, 1, n, endpoint=False):
            x, y = a + t * (b - a)
            if 0 <= x < w and 0 <= y < h:
                samples.append(min(10.0, dist[int(y), int(x)]))
    return float(np.mean(samples)) if samples else 10.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ours")
    ap.add_argument("peer")
    ap.add_argument("--target", default="cube")
    ap.add_argument("--fx", type=float, default=547.7367575)
    ap.add_argument("--fy", type=float, default=542.0744058)
    ap.add_argument("--cx", type=float, default=338.7036994)
    ap.add_argument("--cy", type=float, default=234.5083345)
    ap.add_argument("--per-frame", action="store_true", help="print a line per frame")
    ap.add_argument("--agree-px", type=float, default=3.0,
                    help="corners within this mean distance count as agreeing")
    ap.add_argument("--frames", help="image pattern (printf style) for the silhouette score")
    a = ap.parse_args()
    K = (a.fx, a.fy, a.cx, a.cy)
    ours, total = read(a.ours, a.target)
    peer, _ = read(a.peer)
    px, deg, mm, agree = [], [], [], 0
    scores = []  # (frame, ours, peer) silhouette distances where both have a pose
    for f in sorted(peer):
        if f not in ours:
            if a.per_frame:
                print(f"{f:4d} lost")
            continue
        d = np.linalg.norm(project(K, ours[f], CORNERS) - project(K, peer[f], CORNERS), axis=1)
        dr = ours[f][0] @ peer[f][0].T
        ang = np.degrees(np.arccos(np.clip((np.trace(dr) - 1) / 2, -1, 1)))
        dt = 1000 * np.linalg.norm(ours[f][1] - peer[f][1])
        px.append(d.mean())
        deg.append(ang)
        mm.append(dt)
        agree += d.mean() <= a.agree_px
        line = f"{f:4d} {d.mean():7.2f} px {ang:6.2f} deg {dt:6.1f} mm"
        if a.frames:
            import cv2
            image = cv2.imread(a.frames % f, cv2.IMREAD_GRAYSCALE)
            if image is not None:
                so, sp = outline_score(K, ours[f], image), outline_score(K, peer[f], image)
                scores.append((f, so, sp, d.mean() > a.agree_px))
                line += f"  silhouette ours {so:5.2f} px peer {sp:5.2f} px"
        if a.per_frame:
            print(line)
    n = len(peer)
    px, deg, mm = map(np.array, (px, deg, mm))
    print(f"frames {n}, ours accepted {len(px)}, agreeing with the peer "
          f"(mean corner distance <= {a.agree_px} px) {agree}")
    if len(px):
        print(f"corner distance px: median {np.median(px):.2f}, p90 {np.percentile(px, 90):.2f}, "
              f"max {px.max():.2f}; rotation deg median {np.median(deg):.2f}; "
              f"translation mm median {np.median(mm):.1f}")
    if scores:
        s = np.array([(o, p) for _, o, p, _ in scores])
        print(f"silhouette to image edges px (mean): ours {s[:, 0].mean():.2f}, "
              f"peer {s[:, 1].mean():.2f}")
        dis = np.array([(o, p) for _, o, p, off in scores if off])
        if len(dis):
            better = int((dis[:, 0] < dis[:, 1]).sum())
            print(f"where they disagree ({len(dis)} frames): ours {dis[:, 0].mean():.2f} px, "
                  f"peer {dis[:, 1].mean():.2f} px; ours closer to the image in {better}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
