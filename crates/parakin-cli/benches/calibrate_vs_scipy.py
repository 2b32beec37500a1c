"""`parakin calibrate` beside SciPy's sparse least squares on the same problem, in the same run.

The peer is what a researcher without parakin writes: the readings' residuals
wrap(m - o - q(x; geometry)) vectorised in NumPy over every sample, the 21 gauge-free parameters
of the `paper` robot (the same gauge as parakin's) and every sample's pose as unknowns, and
scipy.optimize.least_squares ('trf', LSMR on the sparse Jacobian, finite differences grouped by
its sparsity; SciPy's default tolerances, 1e-8). Both start from the nominal geometry and the same poses (parakin's own Newton
direct kinematics with the nominal robot, not timed for the peer, inside parakin's time for
parakin).

Usage (from the repository root, after `cargo build --release`):
    python3 crates/parakin-cli/benches/calibrate_vs_scipy.py [samples ...]
Needs numpy, scipy. Prints one table row per size: wall times, their ratio and the largest
difference between the two identified geometries.
"""

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.sparse import lil_matrix

BIN = os.path.join(os.path.dirname(__file__), "../../../target/release/parakin")
BIN = os.path.abspath(BIN)

# paper: per leg base A, platform b, l1, l2, elbow +1
A = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
Bp = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
THETA0 = np.concatenate([np.r_[A[j], Bp[j], 0.45, 0.45, 0.0] for j in range(4)])
# the gauge: leg 1's base (0, 1), platform (2, 3), proximal (4); leg 2's base y (8), platform y (10)
FIXED = [0, 1, 2, 3, 4, 8, 10]
FREE = [i for i in range(28) if i not in FIXED]


def readings(theta, poses):
    """Predicted encoder readings (N x 4) of the geometry theta at poses (N x 3)."""
    t = theta.reshape(4, 7)
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    out = np.empty((len(poses), 4))
    for j in range(4):
        ax, ay, bx, by, l1, l2, o = t[j]
        cx = poses[:, 0] + c * bx - s * by - ax
        cy = poses[:, 1] + s * bx + c * by - ay
        r2 = cx * cx + cy * cy
        r = np.sqrt(r2)
        a = (r2 + l1 * l1 - l2 * l2) / (2 * r)
        h = np.sqrt(np.maximum(l1 * l1 - a * a, 0.0))
        px = (cx * a - cy * h) / r
        py = (cy * a + cx * h) / r
        out[:, j] = np.arctan2(py, px) + o
    return out


def residuals(z, m, n):
    theta = THETA0.copy()
    theta[FREE] += z[:21]
    poses = z[21:].reshape(n, 3)
    d = m - readings(theta, poses)
    return (np.mod(d + np.pi, 2 * np.pi) - np.pi).ravel()


def sparsity(n):
    s = lil_matrix((4 * n, 21 + 3 * n), dtype=int)
    s[:, :21] = 1
    for i in range(n):
        s[4 * i : 4 * i + 4, 21 + 3 * i : 24 + 3 * i] = 1
    return s


def read_csv(path, cols):
    with open(path) as f:
        header = f.readline().strip().split(",")
    idx = [header.index(c) for c in cols]
    return np.loadtxt(path, delimiter=",", skiprows=1, usecols=idx, dtype=float, ndmin=2)


def run(samples, work):
    excite = os.path.join(work, "excite.toml")
    traj = os.path.join(work, f"traj{samples}.csv")
    joints = os.path.join(work, f"joints{samples}.csv")
    subprocess.run([BIN, "calibrate", "--robot", "paper", "--suggest-path", "--output", excite], check=True, capture_output=True)
    # the suggested motion lasts 52.08 s at its feed: Ts for the wanted sample count
    ts = 52.08 / samples
    subprocess.run([BIN, "plan", "--robot", "paper", "--path", excite, "--ts", repr(ts), "--output", traj], check=True, capture_output=True)
    robot = os.path.join(os.path.dirname(__file__), "../../../examples/miscalibrated.toml")
    subprocess.run([BIN, "ik", "--robot", robot, "--input", traj, "--output", joints], check=True, capture_output=True)
    m = read_csv(joints, ["q1", "q2", "q3", "q4"])
    # 2^16-count encoders
    count = 2 * np.pi / 65536
    m = np.round(m / count) * count
    qfile = os.path.join(work, f"quantised{samples}.csv")
    np.savetxt(qfile, np.column_stack([np.arange(len(m)), m]), delimiter=",", header="t,q1,q2,q3,q4", comments="", fmt="%.17g")
    n = len(m)
    report = os.path.join(work, "report.json")
    t0 = time.perf_counter()
    subprocess.run([BIN, "calibrate", "--robot", "paper", "--input", qfile, "--output", os.path.join(work, "cal.toml"), "--report", report], check=True, capture_output=True)
    t_parakin = time.perf_counter() - t0
    rep = json.load(open(report))
    ours = {p["name"]: p["value"] for p in rep["parameters"]}
    # the peer's start: Newton's poses with the nominal robot (not timed)
    fk = os.path.join(work, "fk.csv")
    subprocess.run([BIN, "fk", "--robot", "paper", "--input", qfile, "--output", fk, "--method", "newton"], check=True, capture_output=True)
    poses = read_csv(fk, ["x", "y", "psi"])
    z0 = np.concatenate([np.zeros(21), poses.ravel()])
    t0 = time.perf_counter()
    sol = least_squares(residuals, z0, args=(m, n), jac_sparsity=sparsity(n), method="trf", tr_solver="lsmr", x_scale="jac")
    t_scipy = time.perf_counter() - t0
    theta = THETA0.copy()
    theta[FREE] += sol.x[:21]
    names = [f"leg{j + 1}.{k}" for j in range(4) for k in ["base.x", "base.y", "platform.x", "platform.y", "proximal", "distal", "encoder_offset"]]
    diff = max(abs(theta[names.index(k)] - v) for k, v in ours.items())
    rms = np.sqrt(np.sum(sol.fun ** 2) / n)
    return n, t_parakin, t_scipy, diff, rep["residual_rms_after"], rms, sol.nfev


def main():
    sizes = [int(a) for a in sys.argv[1:]] or [10_000, 100_000]
    print("| samples | parakin calibrate [s] | scipy least_squares [s] | scipy / parakin | largest difference [m or rad] | residual RMS parakin / scipy [rad] | scipy evaluations |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as work:
        for s in sizes:
            n, tp, ts, diff, r1, r2, nfev = run(s, work)
            print(f"| {n} | {tp:.2f} | {ts:.2f} | {ts / tp:.1f} | {diff:.1e} | {r1:.3e} / {r2:.3e} | {nfev} |", flush=True)


if __name__ == "__main__":
    main()
