#!/usr/bin/env python3
# Unlabeled points with 1-3 spurious ones: is match_points' assignment ever worse, by image residual,
# than the true one? (issue: the search itself; C++ test Correspondence.TheSearchFinds...)
# PYTHONPATH=build/python /usr/bin/python3 tests/bench/match_search.py [N]   (env SEED, CONFIRM)
# worse (by image residual) than the true assignment?
import numpy as np, artrack, sys, os
rng = np.random.default_rng(int(os.environ.get("SEED", "3")))
cam = artrack.Camera(800, 800, 320, 240)
N = int(sys.argv[1]) if len(sys.argv) > 1 else 200
confirm = int(os.environ.get("CONFIRM", "5"))
def rodrigues(v):
    th = np.linalg.norm(v); k = v/th; K = np.array([[0,-k[2],k[1]],[k[2],0,-k[0]],[-k[1],k[0],0]])
    return np.eye(3)+np.sin(th)*K+(1-np.cos(th))*K@K
def proj(R, t, X):
    q = (R@X.T).T + t; return np.c_[800*q[:,0]/q[:,2]+320, 800*q[:,1]/q[:,2]+240]
worse = none = 0; stats=[]; times=[]
for k in range(N):
    n = int(rng.integers(5, 9)); s = int(rng.integers(1, 4)); noise = rng.uniform(0, 1.0)
    X = rng.uniform(-0.05, 0.05, size=(n, 3))
    R = rodrigues(rng.normal(size=3)); t = np.array([rng.uniform(-.05,.05), rng.uniform(-.05,.05), rng.uniform(0.3, 0.6)])
    px = proj(R, t, X) + rng.normal(scale=noise, size=(n, 2))
    lo, hi = px.min(0), px.max(0)
    spur = rng.uniform(lo, hi, size=(s, 2))
    allpx = np.vstack([px, spur]); perm = rng.permutation(len(allpx)); img = allpx[perm]
    truth = [int(np.where(perm == i)[0][0]) for i in range(n)]
    import time; t0=time.perf_counter(); r = artrack.match_points(X, img, camera=cam, confirm=confirm); times.append(time.perf_counter()-t0)
    ref = artrack.solve(X, px, camera=cam)  # the true assignment, solved
    if r.status != "ok" or not r.has_pose if hasattr(r,'has_pose') else r.status != "ok":
        none += 1; stats.append((k, n, s, noise, "no pose", r.status, r.message, ref.residual_px, ref.status)); continue
    if list(r.assignment) != truth and r.residual_px > ref.residual_px * 1.0001 + 1e-9:
        worse += 1; stats.append((k, n, s, noise, list(r.assignment) == truth, r.residual_px, ref.residual_px))
print(f"confirm {confirm}: {N} problems, worse than the true assignment {worse}, no pose {none}, search ms median {1000*np.median(times):.2f} p90 {1000*np.quantile(times,0.9):.2f} max {1000*max(times):.2f}")
for x in stats[:12]: print(x)
