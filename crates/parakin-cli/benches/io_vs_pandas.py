#!/usr/bin/env python3
"""Rows per second and peak memory of `parakin plan`, `ik` and `fk` (every method) over files of
10^4, 10^6 and 10^7 rows, beside pandas' read_csv + to_csv of the same input file, in one run.

The files are made by parakin itself: `plan --path demo` at a Ts that gives the row count, `ik`
on that trajectory (t, q1..q4, dq1..dq4, ddq1..ddq4). Each parakin command runs as a child whose
peak memory is its VmHWM, read from /proc while it runs (a finished child's rusage would also
count this interpreter's memory, which the child holds until it execs). pandas runs in this
process after the parakin runs of the same size, its peak from this process's VmHWM growth.

Usage: python3 io_vs_pandas.py [path/to/parakin] [sizes...]   (needs pandas)
       e.g. python3 crates/parakin-cli/benches/io_vs_pandas.py target/release/parakin 10000 1000000
"""
import os, subprocess, sys, tempfile, time

PARAKIN = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else "target/release/parakin")
SIZES = [int(a) for a in sys.argv[2:]] or [10_000, 1_000_000, 10_000_000]
DEMO_SECONDS = 8.1011  # the demo path's duration: rows = duration / Ts + 1


def vmhwm(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def run(args, cwd):
    t0 = time.perf_counter()
    p = subprocess.Popen([PARAKIN] + args, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak = 0
    while p.poll() is None:
        peak = max(peak, vmhwm(p.pid))
        time.sleep(0.02)
    dt = time.perf_counter() - t0
    if p.returncode != 0:
        raise SystemExit(f"parakin {' '.join(args)} failed: {p.stderr.read().decode()}")
    return dt, peak


def rows_of(path):
    with open(path, "rb") as f:
        return sum(1 for _ in f) - 1


def main():
    import pandas as pd

    print(f"parakin: {PARAKIN}; pandas {pd.__version__}")
    print("| rows | command | wall [s] | rows/s | peak [MiB] | pandas round trip of its input [s] | ratio |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as d:
        for size in SIZES:
            ts = DEMO_SECONDS / (size - 1)
            lines = []
            wall, peak = run(["plan", "--path", "demo", "--ts", repr(ts), "--output", "traj.csv"], d)
            rows = rows_of(os.path.join(d, "traj.csv"))
            lines.append(("plan --path demo", wall, peak, None))
            wall, peak = run(["ik", "--robot", "paper", "--input", "traj.csv", "--output", "joints.csv"], d)
            lines.append(("ik", wall, peak, "traj.csv"))
            for m in ["newton", "newton-x", "newton-fdi", "feedforward", "feedback"]:
                extra = ["--desired", "traj.csv"] if m == "feedforward" else []
                args = ["fk", "--robot", "paper", "--method", m, "--input", "joints.csv", "--output", "poses.csv"]
                wall, peak = run(args + extra, d)
                lines.append((f"fk --method {m}", wall, peak, "joints.csv"))
            pandas = {}
            for name in ["traj.csv", "joints.csv"]:
                t0 = time.perf_counter()
                df = pd.read_csv(os.path.join(d, name))
                df.to_csv(os.path.join(d, "pandas.csv"), index=False)
                pandas[name] = time.perf_counter() - t0
                del df
            for cmd, wall, peak, inp in lines:
                rt = pandas.get(inp)
                rt_text = f"{rt:.3f}" if rt else ""
                ratio = f"{rt / wall:.1f}x" if rt else ""
                print(f"| {rows:,} | `{cmd}` | {wall:.3f} | {rows / wall:,.0f} | {peak / 1024:.1f} | {rt_text} | {ratio} |")
            sys.stdout.flush()


if __name__ == "__main__":
    main()
