"""Plan, estimate, simulate and plot from Python, notebook style: each block below is a cell.

    pip install ./crates/parakin-py matplotlib pandas
    python crates/parakin-py/examples/plan_simulate_plot.py --output parakin-example.png
"""

import argparse
import pathlib

import matplotlib.pyplot as plt
import numpy as np

import parakin

EXAMPLES = pathlib.Path(__file__).resolve().parents[3] / "examples"

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--output", default="parakin-example.png", help="the figure to write (PNG)")
args = parser.parse_args()

# %% The robot: the paper's square frame with four drives (one redundant)
robot = parakin.Robot.builtin("paper")
print(robot, "home", robot.home)

# %% Plan a CAM program (G-code) at Ts = 2 ms: the corners blended within 0.5 mm
trajectory = parakin.plan(EXAMPLES / "part.ngc", 0.002, robot, tolerance=0.0005, as_frame=False)
poses = np.column_stack([trajectory["x"], trajectory["y"], trajectory["psi"]])
print(f"part.ngc: {len(poses)} samples, {trajectory['t'][-1]:.2f} s")

# %% Inverse kinematics of every sample (vectorised, on every core), then 16-bit encoders
q = robot.ik(poses, unwrap=True)
counts = 2**16
q_measured = np.round(q / (2 * np.pi) * counts) * (2 * np.pi) / counts

# %% Direct kinematics from the quantised readings: Newton and the feedback estimator (eq. 35)
newton, _ = robot.fk(q_measured, method="newton")
feedback, status = robot.fk(q_measured, method="feedback", ts=0.002, gain=20.0)
print("feedback: flagged samples", int(np.sum(status != "ok")))

# %% A closed-loop simulation of the example scenario: PD control of a miscalibrated plant
run = parakin.simulate(EXAMPLES / "scenario.toml")
for e in run["summary"]["estimators"]:
    print(f"{e['name']:>9}: RMS error against the true pose x {e['rms_error_true'][0] * 1e3:.3f} mm, "
          f"y {e['rms_error_true'][1] * 1e3:.3f} mm, psi {e['rms_error_true'][2] * 1e3:.3f} mrad")

# %% Plots
fig, ax = plt.subplots(2, 2, figsize=(11, 8))
ax[0, 0].plot(poses[:, 0] * 1e3, poses[:, 1] * 1e3, label="planned")
ax[0, 0].set(title="part.ngc in the robot frame", xlabel="x [mm]", ylabel="y [mm]", aspect="equal")
t = trajectory["t"]
for name, est in [("Newton", newton), ("feedback K = 20/s", feedback)]:
    ax[0, 1].plot(t, np.hypot(*(est[:, :2] - poses[:, :2]).T) * 1e6, label=name)
ax[0, 1].set(title="estimate from 16-bit encoders", xlabel="t [s]", ylabel="position error [um]")
ax[0, 1].legend()
ax[1, 0].plot(run["desired"][:, 0], run["desired"][:, 1], "k--", label="desired")
ax[1, 0].plot(run["plant"][:, 0], run["plant"][:, 1], label="plant (true)")
ax[1, 0].plot(run["estimates"]["newton"][:, 0], run["estimates"]["newton"][:, 1], ":", label="Newton estimate")
ax[1, 0].set(title="closed loop, examples/scenario.toml", xlabel="x [m]", ylabel="y [m]", aspect="equal")
ax[1, 0].legend()
ax[1, 1].plot(run["t"], run["torque"])
ax[1, 1].set(title="drive torques", xlabel="t [s]", ylabel="u [N m]")
ax[1, 1].legend([f"drive {i + 1}" for i in range(robot.n_legs)])
fig.tight_layout()
fig.savefig(args.output, dpi=90)
print("wrote", args.output)
