#!/usr/bin/env python3
"""What parakin's jerk limit costs in time: point-to-point moves planned by `parakin plan` with and
without `--jerk`, against Ruckig (the `ruckig` package), the time-optimal jerk-limited reference,
under the same speed, acceleration and jerk limits, run in the same session.

A move is a straight line from rest to rest: for Ruckig one degree of freedom (the arc length)
from 0 to L with |v| <= speed, |a| <= accel, |j| <= jerk. Ruckig's profile is made of constant-jerk
phases (time-optimal, the jerk bang-bang); parakin keeps the paper's polynomial for every change
of speed (eq. 9: the acceleration c t (T - t), zero at both ends, the jerk largest at them), so its
ramps are longer: from rest to v, T = max(1.5 v / accel, sqrt(6 v / jerk)), where Ruckig needs
sqrt(4 v / jerk) or v / accel + accel / jerk. Each row also checks parakin's largest change of
acceleration between samples against the limit.

Usage: python3 jerk_vs_ruckig.py [path/to/parakin]   (needs ruckig)
"""
import csv, math, os, re, subprocess, sys, tempfile

from ruckig import InputParameter, Result, Ruckig, Trajectory

PARAKIN = sys.argv[1] if len(sys.argv) > 1 else "target/release/parakin"
TS = 0.0005


def parakin(length, speed, accel, jerk):
    """(duration [s], the largest change of acceleration between samples per period [m/s^3])."""
    text = (f"start = [0.4, 0.5, 0.0]\n[limits]\nspeed = {speed}\naccel = {accel}\njerk = {jerk}\n"
            f'[[segment]]\nkind = "line"\nto = [{0.4 + length!r}, 0.5]\nspeed = {speed}\n')
    with tempfile.TemporaryDirectory() as d:
        path, out = os.path.join(d, "p.toml"), os.path.join(d, "t.csv")
        open(path, "w").write(text)
        run = subprocess.run([PARAKIN, "plan", "--path", path, "--ts", str(TS), "--output", out],
                             check=True, capture_output=True, text=True)
        duration = float(re.search(r"duration ([0-9.]+) s", run.stderr).group(1))
        rows = list(csv.DictReader(open(out)))
        a = [float(r["ax"]) for r in rows]
        rate = max(abs(y - x) / TS for x, y in zip(a, a[1:]))
        return duration, rate


def ruckig(length, speed, accel, jerk):
    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [length], [0.0], [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [speed], [accel], [jerk]
    traj = Trajectory(1)
    assert Ruckig(1).calculate(inp, traj) == Result.Working
    return traj.duration


def main():
    print("| move | limits (speed, accel, jerk) | parakin, no jerk limit [s] | parakin --jerk [s] | "
          "Ruckig [s] | parakin --jerk / Ruckig | largest jerk between samples [m/s^3] |")
    print("|---|---|---|---|---|---|---|")
    ratios = []
    for length in (0.002, 0.02, 0.2):
        for speed, accel, jerk in ((0.2, 2.0, 20.0), (0.2, 2.0, 200.0), (0.05, 0.5, 5.0)):
            free, _ = parakin(length, speed, accel, 0.0)
            limited, rate = parakin(length, speed, accel, jerk)
            reference = ruckig(length, speed, accel, jerk)
            ratios.append(limited / reference)
            print(f"| line {length} m | {speed} m/s, {accel} m/s^2, {jerk} m/s^3 | {free:.4f} | "
                  f"{limited:.4f} | {reference:.4f} | {limited / reference:.3f} | {rate:.3f} |")
            assert rate <= jerk * 1.02, (length, speed, accel, jerk, rate)
    print(f"\nratio to Ruckig: {min(ratios):.3f} to {max(ratios):.3f}, "
          f"geometric mean {math.exp(sum(map(math.log, ratios)) / len(ratios)):.3f}")


if __name__ == "__main__":
    main()
