#!/usr/bin/env python3
# npl+oi (or METHOD) on a 5 cm tag's four corners at 0.3-1 m, f = 700, seeded poses, against the
# fully converged planar minimum (BENCHMARKS.md, "OI on planar targets").
# PYTHONPATH=build/python /usr/bin/python3 tests/bench/oi_planar.py [N]   (env METHOD, OPT as JSON options)
import sys, numpy as np, artrack
rng = np.random.default_rng(1)
cam = artrack.Camera(700, 700, 320, 240) if hasattr(artrack,'Camera') else None
s = 0.05
tag = np.array([[-s/2,-s/2,0],[s/2,-s/2,0],[s/2,s/2,0],[-s/2,s/2,0]])
def rodrigues(v):
    th = np.linalg.norm(v)
    if th < 1e-12: return np.eye(3)
    k = v/th; K = np.array([[0,-k[2],k[1]],[k[2],0,-k[0]],[-k[1],k[0],0]])
    return np.eye(3)+np.sin(th)*K+(1-np.cos(th))*K@K
def angle(a,b):
    c=(np.trace(a.T@b)-1)/2; return np.degrees(np.arccos(np.clip(c,-1,1)))
import os, json
OPT=json.loads(os.environ.get("OPT","{}"))
N=int(sys.argv[1]) if len(sys.argv)>1 else 200
for noise in [0.0, 0.02, 0.3]:
    bad=0; its=[]; errs=[]; far=0
    for k in range(N):
        # a random pose: tag facing the camera within 60 deg
        ax = rng.normal(size=3); ax/=np.linalg.norm(ax)
        R = rodrigues(ax*np.radians(rng.uniform(0,60))) @ np.diag([1,-1,-1])
        z = rng.uniform(0.3,1.0); t = np.array([rng.uniform(-0.3,0.3)*z, rng.uniform(-0.2,0.2)*z, z])
        q = (R@tag.T).T + t
        px = np.c_[700*q[:,0]/q[:,2]+320, 700*q[:,1]/q[:,2]+240] + rng.normal(scale=noise,size=(4,2))
        r = artrack.solve(tag, px, camera=cam, method=os.environ.get("METHOD","npl+oi"), **OPT)
        p = artrack.solve(tag, px, camera=cam, method="planar+oi", oi_tolerance=1e-12, max_iterations=5000)
        its.append(r.iterations)
        if r.status != "ok": bad+=1
        d = angle(np.array(r.R), np.array(p.R))
        if p.alternative is not None: d=min(d, angle(np.array(r.R), np.array(p.alternative.R)))
        errs.append(d)
        if d > 0.01: far+=1
    e=np.array(errs); print(f"noise {noise}: not_converged {bad}/{N}, iterations median {np.median(its):.0f} max {max(its)}, off planar+oi minimum: p50 {np.median(e):.4f} p90 {np.quantile(e,0.9):.4f} p99 {np.quantile(e,0.99):.3f} worst {e.max():.3f} deg, >1 deg {int((e>1).sum())}")
