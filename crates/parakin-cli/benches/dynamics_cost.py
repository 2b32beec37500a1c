#!/usr/bin/env python3
"""What `plan --dynamics` costs in planning time: a random CAM-like G-code program of 10 000
moves (0.4-3 mm, turning up to 10 degrees, G64 P0.05, F3000) planned on
examples/robots/light-drives.toml at Ts = 2 ms with and without --dynamics, alternated, five runs
each; medians and worst cases of the wall time and the peak memory (GNU time).

Usage: python3 dynamics_cost.py [path/to/parakin] [moves]
"""
import math, os, random, statistics, subprocess, sys, tempfile

PARAKIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/parakin"
MOVES = int(sys.argv[2]) if len(sys.argv) > 2 else 10000
ROBOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../../examples/robots/light-drives.toml")


def program(path):
    random.seed(1)
    x = y = h = 0.0
    lines = ["G21 G90 G64 P0.05", "G0 X0 Y0", "F3000"]
    for _ in range(MOVES):
        h += math.radians(random.uniform(-10, 10))
        d = random.uniform(0.4, 3.0)
        x, y = x + d * math.cos(h), y + d * math.sin(h)
        if x * x + y * y > 80 ** 2:
            h += math.pi
        lines.append(f"G1 X{x:.3f} Y{y:.3f}")
    open(path, "w").write("\n".join(lines) + "\nM2\n")


def run(args):
    out = subprocess.run(["/usr/bin/time", "-f", "TIME %e %M"] + args, capture_output=True, text=True, check=True)
    line = [l for l in out.stderr.splitlines() if l.startswith("TIME ")][-1].split()
    duration = [l for l in out.stderr.splitlines() if "duration" in l][0].split("duration ")[1].split()[0]
    return float(line[1]), int(line[2]) / 1024.0, float(duration)


with tempfile.TemporaryDirectory() as d:
    prog, out = os.path.join(d, "cam.ngc"), os.path.join(d, "t.csv")
    program(prog)
    base = [PARAKIN, "plan", "--robot", ROBOT, "--path", prog, "--ts", "0.002", "--output", out]
    times = {"without": [], "with": []}
    for _ in range(5):
        for name, extra in (("without", []), ("with", ["--dynamics"])):
            times[name].append(run(base + extra))
    for name in ("without", "with"):
        wall = [t[0] for t in times[name]]
        mem = [t[1] for t in times[name]]
        print(f"{name} --dynamics: wall median {statistics.median(wall):.3f} s, worst {max(wall):.3f} s; "
              f"peak {max(mem):.1f} MiB; planned duration {times[name][0][2]} s")
    ratio = statistics.median(t[0] for t in times["with"]) / statistics.median(t[0] for t in times["without"])
    print(f"ratio of the medians: {ratio:.2f}")
