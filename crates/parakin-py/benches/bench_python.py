"""The Python package beside its peers, each pair in the same process (BENCHMARKS.md):

- `Robot.ik` over N poses against the same closed form (eq. 22) vectorised in NumPy;
- `Robot.fk(..., method="feedback")` over N samples against the same Rust loop timed inside
  Rust (`_time_rust_fk`: no conversion, no Python; on all cores as `Robot.fk`, and on one),
  and against the same recursion (eq. 35)
  written as a Python loop over NumPy, which is what a user without parakin writes (a recursive
  estimator cannot be vectorised). The NumPy versions are checked against parakin's results
  before they are timed.

    python crates/parakin-py/benches/bench_python.py [--samples 1000000] [--loop-samples 20000]

Prints one JSON object of medians and worst cases [s] and the ratios.
"""

import argparse
import json
import os
import platform
import statistics
import time

import numpy as np

import parakin


def timed(f, repeats):
    out, times = None, []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return out, {"median_s": statistics.median(times), "worst_s": max(times), "runs": repeats}


def numpy_robot(robot):
    legs = robot.legs
    a = np.array([leg["base"] for leg in legs])  # (n, 2)
    b = np.array([leg["platform"] for leg in legs])
    l1 = np.array([leg["proximal"] for leg in legs])
    l2 = np.array([leg["distal"] for leg in legs])
    e = np.array([leg["elbow"] for leg in legs], dtype=float)
    return a, b, l1, l2, e


def numpy_ik(geometry, poses):
    """Eq. (22) over (N, 3) poses, vectorised: q_i = atan2(C_i - A_i) + e_i acos(...)."""
    a, b, l1, l2, e = geometry
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    cx = poses[:, 0:1] + c * b[:, 0] - s * b[:, 1] - a[:, 0]  # (N, n): C_i - A_i
    cy = poses[:, 1:2] + s * b[:, 0] + c * b[:, 1] - a[:, 1]
    r2 = cx * cx + cy * cy
    cos_beta = (r2 + l1 * l1 - l2 * l2) / (2 * l1 * np.sqrt(r2))
    q = np.arctan2(cy, cx) + e * np.arccos(np.clip(cos_beta, -1.0, 1.0))
    return np.angle(np.exp(1j * q))  # into (-pi, pi]


def numpy_feedback_loop(geometry, q_m, ts, k, start, textbook=False):
    """Eq. (35) as a Python loop over NumPy, one sample at a time:
    x_k = x_{k-1} + J1^+(x_{k-1}) (q1M'_k + K (q1M_k - q1(x_{k-1}))) Ts, with q1M' the backward
    difference of the readings and J1 row i = [u_x, u_y, u . perp(w)] / (perp(p) . u)."""
    a, b, l1, l2, e = geometry
    x = np.array(start, dtype=float)
    out = np.empty((len(q_m), 3))
    out[0] = x
    for j in range(1, len(q_m)):
        c, s = np.cos(x[2]), np.sin(x[2])
        w = np.column_stack([c * b[:, 0] - s * b[:, 1], s * b[:, 0] + c * b[:, 1]])
        d = x[:2] + w - a
        r2 = np.einsum("ij,ij->i", d, d)
        q = np.arctan2(d[:, 1], d[:, 0]) + e * np.arccos(np.clip((r2 + l1 * l1 - l2 * l2) / (2 * l1 * np.sqrt(r2)), -1, 1))
        p = l1[:, None] * np.column_stack([np.cos(q), np.sin(q)])
        u = d - p
        den = p[:, 0] * u[:, 1] - p[:, 1] * u[:, 0]
        jac = np.column_stack([u[:, 0], u[:, 1], u[:, 1] * w[:, 0] - u[:, 0] * w[:, 1]]) / den[:, None]
        dq = np.angle(np.exp(1j * (q_m[j] - q_m[j - 1]))) / ts
        rhs = dq + k * np.angle(np.exp(1j * (q_m[j] - q)))
        if textbook:
            x = x + np.linalg.pinv(jac) @ rhs * ts  # the pseudo-inverse as written in eq. (35)
        else:
            x = x + np.linalg.solve(jac.T @ jac, jac.T @ rhs) * ts  # its normal equations
        out[j] = x
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--loop-samples", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    robot = parakin.Robot.builtin("paper")
    geometry = numpy_robot(robot)
    n = args.samples
    ts = 0.002
    # a long motion: circles about home, the demo's kind of speed
    t = np.arange(n) * ts
    poses = np.column_stack([0.5 + 0.08 * np.cos(0.5 * t), 0.5 + 0.08 * np.sin(0.5 * t), 0.3 * np.sin(0.2 * t)])
    report = {"machine": platform.node(), "cpus": os.cpu_count(), "samples": n, "parakin": parakin.__version__}

    # ik: parakin against NumPy, same closed form
    q_np, t_np = timed(lambda: numpy_ik(geometry, poses), args.repeats)
    q_pk, t_pk = timed(lambda: robot.ik(poses), args.repeats)
    diff = float(np.max(np.abs(np.angle(np.exp(1j * (q_np - q_pk))))))
    assert diff < 1e-9, f"the NumPy closed form disagrees with parakin by {diff}"
    report["ik"] = {"parakin": t_pk, "numpy": t_np, "agree_rad": diff,
                    "speedup": t_np["median_s"] / t_pk["median_s"]}

    # fk feedback: the Python call against the Rust loop alone, same process
    q = robot.ik(poses, unwrap=True)
    (x_pk, status), t_call = timed(lambda: robot.fk(q, method="feedback", ts=ts, gain=10.0), args.repeats)
    rust = parakin._parakin._time_rust_fk(robot, q, "feedback", ts, args.repeats)
    t_rust = {"median_s": statistics.median(rust), "worst_s": max(rust), "runs": len(rust)}
    # the same loop on one core (Robot.fk splits a long feedback run over the cores; same bits)
    one = parakin._parakin._time_rust_fk(robot, q, "feedback", ts, args.repeats, threads=1)
    t_one = {"median_s": statistics.median(one), "worst_s": max(one), "runs": len(one)}
    m = args.loop_samples
    x_loop, t_loop = timed(lambda: numpy_feedback_loop(geometry, q[:m], ts, 10.0, robot.home), 1)
    agree = float(np.max(np.abs(x_loop - x_pk[:m])))
    assert agree < 1e-9, f"the NumPy loop disagrees with parakin by {agree}"
    x_text, t_text = timed(lambda: numpy_feedback_loop(geometry, q[:m], ts, 10.0, robot.home, textbook=True), 1)
    assert float(np.max(np.abs(x_text - x_pk[:m]))) < 1e-9
    per_loop = t_loop["median_s"] / m
    per_call = t_call["median_s"] / n
    report["fk_feedback"] = {
        "parakin_call": t_call,
        "rust_loop": t_rust,
        "call_over_rust_loop": t_call["median_s"] / t_rust["median_s"],
        "rust_loop_one_core": t_one,
        "one_core_over_all_cores": t_one["median_s"] / t_rust["median_s"],
        "numpy_python_loop": {**t_loop, "samples": m, "per_sample_s": per_loop},
        "numpy_python_loop_pinv": {**t_text, "samples": m, "per_sample_s": t_text["median_s"] / m},
        "speedup_over_python_loop_pinv": t_text["median_s"] / m / per_call,
        "agree_m": agree,
        "speedup_over_python_loop": per_loop / per_call,
        "rows_per_s": n / t_call["median_s"],
    }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
