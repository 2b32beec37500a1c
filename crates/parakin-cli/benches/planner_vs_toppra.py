#!/usr/bin/env python3
"""Planned duration of parakin's feed planner against TOPP-RA (the `toppra` package), on the
same paths under the same limits, run in the same session.

The comparison is exact for parakin's path limits: with the arc length s as a one-dimensional
"joint", |s'| <= min(feed, sqrt(accel / |kappa(s)|)) is a velocity limit that varies along s
(toppra's JointVelocityConstraintVarying) and |s''| <= accel is an acceleration limit. kappa(s)
is read from parakin's own trajectory (|v x a| / |v|^3 at each sample: the blends included), so
both plan the same geometry. TOPP-RA's answer is bang-bang in the acceleration (time-optimal,
jerk unbounded); parakin's ramps use the paper's zero-border polynomial, which needs 1.5x the
time of a constant-acceleration ramp: that is the expected excess.

Usage: python3 planner_vs_toppra.py [path/to/parakin]   (needs numpy and toppra)
"""
import math, os, subprocess, sys, tempfile, time

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

ta.setup_logging("WARNING")
PARAKIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/parakin"


def polyline(pts, feed, limits):
    s = "start = [%r, %r, 0.0]\n[limits]\n%s\n" % (pts[0][0], pts[0][1], limits)
    for p in pts[1:]:
        s += '[[segment]]\nkind = "line"\nto = [%r, %r]\nspeed = %r\n' % (p[0], p[1], feed)
    return s


def cases():
    yield "line 0.2 m, 0.2 m/s, 2 m/s^2", 0.2, 2.0, (
        'start = [0.4, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = 2.0\n'
        '[[segment]]\nkind = "line"\nto = [0.6, 0.5]\nspeed = 0.2\n')
    yield "spiral 2 turns to 0.05 m, 0.1 m/s, 0.5 m/s^2", 0.1, 0.5, (
        'start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = 0.5\n'
        '[[segment]]\nkind = "spiral"\ncenter = [0.5, 0.5]\nturns = 2\nend_radius = 0.05\nspeed = 0.1\n')
    n = 300
    pts = [(0.5 + 0.1 * math.cos(2 * math.pi * i / n), 0.5 + 0.1 * math.sin(2 * math.pi * i / n)) for i in range(n + 1)]
    yield "300-gon circle r 0.1 m, tolerance 10 um, 0.1 m/s, 2 m/s^2", 0.1, 2.0, polyline(
        pts, 0.1, "speed = 0.2\naccel = 2.0\ntolerance = 1e-5")
    yield "cubic Bezier 0.25 m, 0.1 m/s, 0.5 m/s^2", 0.1, 0.5, (
        'start = [0.4, 0.45, 0.0]\n[limits]\nspeed = 0.2\naccel = 0.5\n'
        '[[segment]]\nkind = "bezier"\ncontrols = [[0.45, 0.6], [0.55, 0.35], [0.6, 0.5]]\nspeed = 0.1\n')
    yield "B-spline through 6 points, 0.1 m/s, 0.5 m/s^2", 0.1, 0.5, (
        'start = [0.4, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = 0.5\n'
        '[[segment]]\nkind = "bspline"\npoints = [[0.44, 0.56], [0.48, 0.46], [0.52, 0.55], [0.56, 0.45], [0.6, 0.52]]\nspeed = 0.1\n')
    # a zigzag of 2 mm moves turning by 90 degrees (a pocket's raster), blended within 50 um
    zz = [(0.45, 0.45)]
    for i in range(40):
        x, y = zz[-1]
        zz.append((x + 0.002, y) if i % 2 == 0 else (x, y + (0.002 if (i // 2) % 2 == 0 else -0.002)))
    yield "zigzag 40 x 2 mm, tolerance 50 um, 0.05 m/s, 2 m/s^2", 0.05, 2.0, polyline(
        zz, 0.05, "speed = 0.2\naccel = 2.0\ntolerance = 5e-5")


def run_case(name, feed, accel, text, ts=0.0005):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "p.toml")
        out = os.path.join(d, "t.csv")
        open(path, "w").write(text)
        t0 = time.perf_counter()
        subprocess.run([PARAKIN, "plan", "--path", path, "--ts", str(ts), "--output", out],
                       check=True, capture_output=True)
        t_parakin = time.perf_counter() - t0
        data = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding=None)
    t = data["t"]
    p = np.stack([data["x"], data["y"]], 1)
    v = np.stack([data["vx"], data["vy"]], 1)
    a = np.stack([data["ax"], data["ay"]], 1)
    duration = t[-1]
    ds = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(ds)])
    speed = np.linalg.norm(v, axis=1)
    ok = speed > 1e-3 * feed
    kappa = np.zeros_like(speed)
    kappa[ok] = np.abs(v[ok, 0] * a[ok, 1] - v[ok, 1] * a[ok, 0]) / speed[ok] ** 3
    # where the speed is ~0 (the ends) take the nearest valid curvature
    idx = np.where(ok)[0]
    kappa = np.interp(np.arange(len(kappa)), idx, kappa[idx])
    keep = np.concatenate([[True], np.diff(s) > 1e-12])
    s, kappa = s[keep], kappa[keep]
    length = s[-1]

    def vlim(x):
        k = np.interp(x, s, kappa)
        vmax = min(feed, math.sqrt(accel / k)) if k > 1e-9 else feed
        return np.array([[-vmax, vmax]])

    gridn = 4000
    path_geo = ta.SplineInterpolator([0.0, length], [[0.0], [length]])  # q(s) = s
    pc_vel = constraint.JointVelocityConstraintVarying(vlim)
    pc_acc = constraint.JointAccelerationConstraint(np.array([[-accel, accel]]))
    instance = algo.TOPPRA([pc_vel, pc_acc], path_geo, gridpoints=np.linspace(0, length, gridn + 1),
                           parametrizer="ParametrizeConstAccel")
    t0 = time.perf_counter()
    traj = instance.compute_trajectory(0, 0)
    t_toppra = time.perf_counter() - t0
    opt = traj.duration
    print(f"| {name} | {length:.4f} | {duration:.4f} | {opt:.4f} | {duration / opt:.3f} | {t_parakin * 1e3:.1f} | {t_toppra * 1e3:.1f} |")


print("| path | length [m] | parakin [s] | TOPP-RA [s] | ratio | parakin plan wall [ms] | TOPP-RA wall [ms] |")
print("|---|---:|---:|---:|---:|---:|---:|")
for c in cases():
    run_case(*c)
