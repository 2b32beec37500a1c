"""Planning and simulation from Python against the command line."""

import json

import numpy as np
import pytest

import parakin
from conftest import read_csv

COLUMNS = ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha", "segment", "line", "motion"]


@pytest.fixture(scope="module")
def paper():
    return parakin.Robot.builtin("paper")


@pytest.mark.parametrize("path", ["demo", "examples/paths/square.toml", "examples/part.ngc"])
def test_plan_equals_the_command_line(tmp_path, repo, run_cli, paper, path):
    source = path if path == "demo" else str(repo / path)
    run_cli("plan", "--robot", "paper", "--path", source, "--ts", "0.004", "--tolerance", "0.0005",
            "--output", tmp_path / "traj.csv")
    header, cli = read_csv(tmp_path / "traj.csv")
    assert header == COLUMNS
    ours = parakin.plan(source, 0.004, paper, tolerance=0.0005, as_frame=False)
    assert list(ours) == COLUMNS
    for c in COLUMNS[:12]:
        assert np.max(np.abs(ours[c] - cli[c])) <= 1e-12 * max(1.0, np.max(np.abs(cli[c]))), c
    assert list(ours["motion"]) == list(cli["motion"])


def test_plan_text_gcode_and_frames(paper):
    program = "G21 G90\nG1 X0 Y0 F600\nG1 X20 Y0\nG3 X20 Y20 I0 J10\n"
    frame = parakin.plan(program, 0.002, paper)  # pandas is installed here: a DataFrame
    assert list(frame.columns) == COLUMNS
    assert np.allclose(np.diff(frame["t"]), 0.002)
    # the program's zero is at the robot's home position; 20 mm right and 20 mm up at the end
    end = frame.iloc[-1]
    assert end["x"] == pytest.approx(0.52, abs=1e-12) and end["y"] == pytest.approx(0.52, abs=1e-12)
    d = parakin.plan(program, 0.002, paper, origin=(0.45, 0.45), as_frame=False)
    assert d["x"][-1] == pytest.approx(0.47, abs=1e-12)
    slow = parakin.plan(program, 0.002, paper, speed=0.005, as_frame=False)
    assert slow["t"][-1] > d["t"][-1]


def test_plan_with_a_jerk_limit_equals_the_command_line(tmp_path, run_cli, paper):
    run_cli("plan", "--path", "demo", "--ts", "0.002", "--jerk", "10", "--output", tmp_path / "traj.csv")
    _, cli = read_csv(tmp_path / "traj.csv")
    ours = parakin.plan("demo", 0.002, jerk=10.0, as_frame=False)
    assert len(ours["t"]) == len(cli["t"])
    assert np.max(np.abs(ours["ax"] - cli["ax"])) <= 1e-9
    rate = np.hypot(np.diff(ours["ax"]), np.diff(ours["ay"])) / 0.002
    assert rate.max() <= 10.0 * 1.02
    free = parakin.plan("demo", 0.002, as_frame=False)
    assert ours["t"][-1] > free["t"][-1]
    with pytest.raises(parakin.PathError, match="jerk must be zero or positive"):
        parakin.plan("demo", 0.002, jerk=-1.0)


def test_plan_with_dynamics_equals_the_command_line(tmp_path, repo, run_cli):
    robot_file, path = repo / "examples/robots/light-drives.toml", repo / "examples/paths/fast-circle.toml"
    robot = parakin.Robot.from_file(robot_file)
    for extra, torque_min in (((), None), (("--torque-min", "0.3"), 0.3)):
        run_cli("plan", "--robot", robot_file, "--dynamics", *extra, "--path", path, "--ts", "0.002",
                "--output", tmp_path / "traj.csv")
        header, cli = read_csv(tmp_path / "traj.csv")
        assert header == COLUMNS + ["tau1", "tau2", "tau3", "tau4"]
        ours = parakin.plan(str(path), 0.002, robot, dynamics=True, torque_min=torque_min, as_frame=False)
        assert list(ours) == header
        for c in header[:10] + header[13:]:
            assert np.max(np.abs(ours[c] - cli[c])) <= 1e-12 * max(1.0, np.max(np.abs(cli[c]))), c
        taus = np.stack([ours[f"tau{i}"] for i in range(1, 5)], 1)
        assert np.abs(taus).max() <= 1.5 * (1 + 1e-9) and np.abs(taus).max() > 1.45
        if torque_min:
            assert (np.abs(taus) >= torque_min * (1 - 1e-9)).all()
            assert (np.sign(taus) == np.sign(taus[0])).all()
        # J1^T tau is the wrench the dynamics model needs at every tenth sample
        for k in range(0, len(ours["t"]), 10):
            pose = [ours["x"][k], ours["y"][k], ours["psi"][k]]
            vel = [ours["vx"][k], ours["vy"][k], ours["omega"][k]]
            acc = [ours["ax"][k], ours["ay"][k], ours["alpha"][k]]
            w = robot.inverse_dynamics(pose, vel, acc, wrench=True)
            assert np.allclose(robot.jacobian(pose).T @ taus[k], w, rtol=1e-9, atol=1e-12)
    with pytest.raises(parakin.PathError, match="dynamics=True needs a robot"):
        parakin.plan(str(path), 0.002, dynamics=True)
    with pytest.raises(parakin.PathError, match="torque_min 0.2 N m"):
        parakin.plan(str(path), 0.002, robot, torque_min=0.2)
    with pytest.raises(parakin.PathError, match="torque_min 1.2 N m cannot be kept"):
        parakin.plan(str(path), 0.002, robot, dynamics=True, torque_min=1.2)


def test_inverse_dynamics_distributions(paper):
    pose, vel, acc = [0.55, 0.45, 0.1], [0.1, -0.05, 0.2], [1.0, 0.5, -2.0]
    w = paper.inverse_dynamics(pose, vel, acc, wrench=True)
    j = paper.jacobian(pose)
    for dist in ("minimum-norm", "optimal", "preloaded", "backlash-free"):
        u = paper.inverse_dynamics(pose, vel, acc, distribution=dist, torque_min=0.5)
        assert np.allclose(j.T @ u, w, rtol=1e-9, atol=1e-12), dist
    u = paper.inverse_dynamics(pose, vel, acc, distribution="backlash-free", torque_min=0.5)
    assert (u * np.array([1, -1, 1, -1]) >= 0.5 - 1e-9).all()
    with pytest.raises(parakin.ParakinError, match="distribution must be one of"):
        paper.inverse_dynamics(pose, vel, acc, distribution="fair")


def test_simulate_equals_the_command_line(tmp_path, repo, run_cli):
    text = (repo / "examples" / "scenario.toml").read_text().replace("duration = 4.0", "duration = 0.6")
    scenario = tmp_path / "examples" / "s.toml"
    (tmp_path / "examples").mkdir()
    (tmp_path / "examples" / "paths").mkdir()
    (tmp_path / "examples" / "paths" / "square.toml").write_text((repo / "examples/paths/square.toml").read_text())
    scenario.write_text(text)
    run_cli("simulate", scenario, "--output", tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    r = parakin.simulate(scenario)
    assert r["names"] == ["newton", "feedback"]
    n = len(r["t"])
    assert n == 301 and r["plant"].shape == (n, 3) and r["q"].shape == (n, 4) and r["torque"].shape == (n, 4)
    assert r["estimates"]["feedback"].shape == (n, 3) and r["status"]["newton"].shape == (n,)
    for e_py, e_cli in zip(r["summary"]["estimators"], summary["estimators"]):
        assert e_py["name"] == e_cli["name"]
        assert np.allclose(e_py["rms_error_true"], e_cli["rms_error_true"], rtol=1e-12, atol=0)
    # the plant's log in the command's CSV, row by row
    _, plant = read_csv(tmp_path / "out" / "true.csv")
    assert np.max(np.abs(r["plant"][:, 0] - plant["x"])) <= 1e-12
    _, feedback = read_csv(tmp_path / "out" / "poses-feedback.csv")
    assert np.max(np.abs(r["estimates"]["feedback"][:, 2] - feedback["psi"])) <= 1e-12
    assert list(r["status"]["feedback"]) == list(feedback["status"])
    # the estimate follows the true pose to a fraction of a millimetre
    assert np.max(np.abs(r["estimates"]["newton"][:, :2] - r["plant"][:, :2])) < 1e-3


def test_simulate_gcode_notes_are_warnings(repo):
    """A scenario whose path is G-code: the reader's notes (the approach move from the robot's
    home to the program's start) arrive as warnings, not on stderr."""
    text = 'robot = "paper"\nduration = 0.1\nts = 0.002\npath = "part.ngc"\n[controller]\nkind = "pd"\n' \
           '[[estimator]]\nmethod = "feedback"\n'
    with pytest.warns(UserWarning, match=r"part.ngc: approach: a G0 move"):
        r = parakin.simulate(text, base=repo / "examples")
    assert "notes" not in r and len(r["t"]) == 51


def test_simulate_text_with_base(repo):
    text = 'robot = "paper"\nduration = 0.2\nts = 0.002\npath = "paths/square.toml"\n[controller]\nkind = "pd"\n' \
           '[[estimator]]\nmethod = "feedback"\n'
    r = parakin.simulate(text, base=repo / "examples")
    assert len(r["t"]) == 101 and not np.any(np.isnan(r["desired"]))
