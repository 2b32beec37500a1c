#!/usr/bin/env python3
"""Planned duration of `parakin plan --dynamics` (torque limits, the drives' torques split
optimally) against TOPP-RA (the `toppra` package) on the same paths and robots, in one session:
TOPP-RA with the zonotope of the drives' wrenches as its linear constraint (what the optimal
split reaches: the time-optimal reference) and with the minimum-norm split's torques bounded
(|(J1 (J1^T J1)^-1 W)_i| <= limit_i, what a planner that splits by minimum norm can use).

Both plan the same geometry: the pose (x, y, psi) along the arc length s is read from parakin's
own trajectory (its corner blends included) and given to TOPP-RA as a spline y(s). The wrench
W(y, y', y'') comes from parakin's dynamics model (`Robot.inverse_dynamics(..., wrench=True)`,
eq. 2); TOPP-RA's second-order constraint takes it as M(y) y'' + y'^T C(y) y' + g(y), which
holds without viscous friction: the robots here have `friction = 0` (parakin's planner keeps
friction, which is linear in the speed; its tests cover that). The kinematic limits are set far
above what the torques allow, so that only the torques bind. TOPP-RA is bang-bang in the path
acceleration; parakin's ramps are the paper's polynomials (continuous acceleration), which cost
up to sqrt(1.5) = 1.22x on a torque-limited rest-to-rest move.

Usage: python3 torques_vs_toppra.py [path/to/parakin]   (needs numpy, toppra and parakin's
Python package: `maturin develop` in crates/parakin-py)
"""
import math, os, subprocess, sys, tempfile, time

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

import parakin

ta.setup_logging("WARNING")
PARAKIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/parakin"
LIMITS = "speed = 5.0\naccel = 500.0\nomega = 50.0\nalpha = 1000.0\n"


def robot_text(limits):
    text = parakin.Robot.builtin("paper").to_toml()
    out, leg = [], -1
    for line in text.splitlines():
        if line.strip() == "[[leg]]":
            leg += 1
        if line.startswith("friction"):
            line = "friction = 0.0"
        if line.startswith("torque_limit"):
            line = "torque_limit = %r" % limits[leg]
        out.append(line)
    return "\n".join(out) + "\n"


def circle(cx, cy, r, turns=2):
    s = "start = [%r, %r, 0.0]\n[limits]\n%s" % (cx, cy, LIMITS)
    s += "tolerance = 0.002\n"
    s += '[[segment]]\nkind = "line"\nto = [%r, %r]\n' % (cx + r, cy)
    for _ in range(turns):
        s += '[[segment]]\nkind = "arc"\ncenter = [%r, %r]\nto = [%r, %r]\n' % (cx, cy, cx - r, cy)
        s += '[[segment]]\nkind = "arc"\ncenter = [%r, %r]\nto = [%r, %r]\n' % (cx, cy, cx + r, cy)
    s += '[[segment]]\nkind = "line"\nto = [%r, %r]\n' % (cx, cy)
    return s


def line(a, b):
    return 'start = [%r, %r, 0.0]\n[limits]\n%s[[segment]]\nkind = "line"\nto = [%r, %r]\n' % (a[0], a[1], LIMITS, b[0], b[1])


def bspline(points, shift):
    pts = ", ".join("[%r, %r]" % (x + shift[0], y + shift[1]) for x, y in points[1:])
    return 'start = [%r, %r, 0.0]\n[limits]\n%s[[segment]]\nkind = "bspline"\npoints = [%s]\n' % (
        points[0][0] + shift[0], points[0][1] + shift[1], LIMITS, pts)


def cases():
    equal, weak = [1.5] * 4, [1.5, 0.75, 1.5, 1.5]
    wave = [(0.40, 0.50), (0.44, 0.56), (0.48, 0.46), (0.52, 0.55), (0.56, 0.45), (0.60, 0.52)]
    yield "circle r 0.1 m centred, 2 turns", circle(0.5, 0.5, 0.1), equal, True
    yield "circle r 0.1 m off-centre (0.62, 0.40), 2 turns", circle(0.62, 0.40, 0.1), equal, True
    yield "circle r 0.1 m centred, 2 turns, drive 2 at half", circle(0.5, 0.5, 0.1), weak, True
    yield "circle r 0.1 m off-centre, drive 2 at half", circle(0.62, 0.40, 0.1), weak, True
    yield "B-spline wave 0.2 m centred", bspline(wave, (0.0, 0.0)), equal, False
    yield "B-spline wave off-centre, drive 2 at half", bspline(wave, (0.1, -0.1)), weak, False
    yield "line 0.2 m rest to rest", line((0.4, 0.5), (0.6, 0.5)), equal, False
    yield "line 0.2 m off-centre, drive 2 at half", line((0.5, 0.35), (0.7, 0.45)), weak, False
    yield "line 0.2 m at x = 0.35, drive 2 at half", line((0.35, 0.55), (0.35, 0.75)), weak, False
    yield "circle r 0.08 m at (0.38, 0.62), 2 turns, drive 2 at half", circle(0.38, 0.62, 0.08), weak, True


def facets(gens):
    rows, offs = [], []
    for i in range(len(gens)):
        for j in range(i + 1, len(gens)):
            n = np.cross(gens[i], gens[j])
            size = np.linalg.norm(n)
            if size > 1e-12 * np.linalg.norm(gens[i]) * np.linalg.norm(gens[j]):
                n = n / size
                rows.append(n)
                offs.append(sum(abs(n @ g) for g in gens))
    rows, offs = np.array(rows), np.array(offs)
    return np.vstack([rows, -rows]), np.concatenate([offs, offs])


def toppra_time(robot, limits, ss, poses, split):
    geo = ta.SplineInterpolator(ss, poses)

    def inv_dyn(q, qd, qdd):
        return robot.inverse_dynamics(q, qd, qdd, wrench=True)

    n = len(limits)
    rows = n * (n - 1) if split == "zonotope" else 2 * n

    def jacobian(q):
        # (toppra asks for the shape at q = 0, out of this robot's reach)
        try:
            return robot.jacobian(q)
        except parakin.UnreachableError:
            return robot.jacobian(robot.home)

    def cnst_f(q):
        j = jacobian(q)
        if split == "zonotope":
            return facets([limits[i] * j[i] for i in range(len(limits))])[0]
        p = j @ np.linalg.inv(j.T @ j)
        return np.vstack([p, -p])

    def cnst_g(q):
        j = jacobian(q)
        if split == "zonotope":
            return facets([limits[i] * j[i] for i in range(len(limits))])[1]
        return np.concatenate([limits, limits])

    pc = constraint.SecondOrderConstraint(inv_dyn, cnst_f, cnst_g, dof=3,
                                          discretization_scheme=constraint.DiscretizationType.Interpolation)
    grid = np.linspace(0, ss[-1], 1001)
    instance = algo.TOPPRA([pc], geo, gridpoints=grid, parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0, 0)
    if traj is None:
        return float("nan")
    return traj.duration


def run_case(name, text, limits, cruise, ts=0.0005):
    with tempfile.TemporaryDirectory() as d:
        path, rfile, out = (os.path.join(d, f) for f in ("p.toml", "r.toml", "t.csv"))
        open(path, "w").write(text)
        open(rfile, "w").write(robot_text(limits))
        t0 = time.perf_counter()
        subprocess.run([PARAKIN, "plan", "--robot", rfile, "--dynamics", "--path", path, "--ts", str(ts),
                        "--output", out], check=True, capture_output=True)
        wall = time.perf_counter() - t0
        data = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding=None)
        robot = parakin.Robot.from_file(rfile)
    p = np.stack([data["x"], data["y"], data["psi"]], 1)
    taus = np.stack([data["tau%d" % (i + 1)] for i in range(4)], 1)
    over = np.max(np.abs(taus) / np.array(limits))
    ds = np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1)
    keep = np.concatenate([[True], ds > 1e-9])
    p = p[keep]
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p[:, :2], axis=0), axis=1))])
    # every 0.5 mm of the path as the spline's knots (its samples bunch where it is slow)
    knots = np.linspace(0, ss[-1], max(int(ss[-1] / 5e-4), 8) + 1)
    poses = np.stack([np.interp(knots, ss, p[:, k]) for k in range(3)], 1)
    duration = data["t"][-1]
    t0 = time.perf_counter()
    zono = toppra_time(robot, limits, knots, poses, "zonotope")
    minnorm = toppra_time(robot, limits, knots, poses, "minimum-norm")
    t_toppra = time.perf_counter() - t0
    print(f"| {name} | {ss[-1]:.4f} | {'cruise' if cruise else 'ramps'} | {duration:.4f} | {zono:.4f} | "
          f"{minnorm:.4f} | {duration / zono:.3f} | {minnorm / zono:.3f} | {duration / minnorm:.3f} | {over:.4f} | "
          f"{wall * 1e3:.0f} | {t_toppra * 1e3:.0f} |")


print("| path | length [m] | dominated by | parakin --dynamics [s] | TOPP-RA zonotope [s] | TOPP-RA min-norm [s] "
      "| parakin / zonotope | min-norm / zonotope | parakin / min-norm | max abs(tau)/limit | parakin wall [ms] "
      "| TOPP-RA wall (both) [ms] |")
print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for c in cases():
    run_case(*c)
