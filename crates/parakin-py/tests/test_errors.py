"""Every error path raises a ParakinError (a ValueError) of its kind with the library's message:
never a crash, never a silent NaN."""

import re

import numpy as np
import pytest

import parakin


@pytest.fixture(scope="module")
def paper():
    return parakin.Robot.builtin("paper")


def raises(kind, match):
    return pytest.raises(kind, match=match)


def test_the_classes_are_value_errors():
    for kind in [parakin.RobotError, parakin.UnreachableError, parakin.EstimatorError, parakin.PathError,
                 parakin.ScenarioError, parakin.CalibrationError, parakin.FileError]:
        assert issubclass(kind, parakin.ParakinError) and issubclass(kind, ValueError)


def test_robot_errors(tmp_path, paper):
    with raises(parakin.RobotError, r"no built-in robot 'papr' \(there are paper, paper3, ring3"):
        parakin.Robot.builtin("papr")
    with raises(parakin.FileError, r"cannot read robot file .*missing.toml"):
        parakin.Robot.from_file(tmp_path / "missing.toml")
    bad = paper.to_toml().replace("proximal = 0.45", "proximal = -0.45", 1)
    with raises(parakin.RobotError, r"leg 1: proximal must be positive and finite, got -0.45"):
        parakin.Robot.from_toml(bad)
    with raises(parakin.RobotError, r"line \d+"):
        parakin.Robot.from_toml("name = 'x'\n[[leg]]\nbase = [0.0]\n")
    f = tmp_path / "bad.toml"
    f.write_text(bad)
    with raises(parakin.RobotError, r"bad.toml: leg 1: proximal"):
        parakin.Robot.from_file(f)


def test_kinematics_errors(paper):
    with raises(parakin.UnreachableError, r"poses row 1: leg \d cannot reach the pose"):
        paper.ik([[0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [4.0, 0.5, 0.0]])
    with raises(parakin.ParakinError, r"poses row 0: pose is not finite"):
        paper.ik([[np.nan, 0.5, 0.0]])
    with raises(parakin.ParakinError, r"poses must be an \(N, 3\) array .* got shape \[4, 2\]"):
        paper.ik(np.zeros((4, 2)))
    with raises(parakin.ParakinError, r"pose must be one pose"):
        paper.jacobian(np.zeros((2, 3)) + 0.5)
    with raises(parakin.UnreachableError, r"leg"):
        paper.conditioning([2.0, 2.0, 0.0])
    with raises(parakin.ParakinError, r"resolution must be between 2 and 2000"):
        paper.workspace(resolution=1)


def test_estimator_errors(paper):
    q = paper.ik([paper.home, paper.home])
    with raises(parakin.EstimatorError, r"estimator method `newtn`: newton, newton-x, newton-fdi"):
        paper.fk(q, method="newtn")
    with raises(parakin.EstimatorError, r"method feedback needs ts"):
        paper.fk(q, method="feedback")
    with raises(parakin.EstimatorError, r"method feedforward needs desired poses"):
        paper.fk(q, method="feedforward", ts=0.002)
    with raises(parakin.EstimatorError, r"gain has 3 values: give one \(K = k I\) or one per drive \(4\)"):
        paper.fk(q, method="feedback", ts=0.002, gain=[1, 2, 3])
    with raises(parakin.EstimatorError, r"gain"):
        paper.fk(q, method="feedback", ts=0.002, gain=1e9)
    with raises(parakin.EstimatorError, r"ts must be a positive number of seconds, got -1"):
        paper.fk(q, method="feedback", ts=-1.0)
    with raises(parakin.EstimatorError, r"desired has 1 rows, q has 2"):
        paper.fk(q, method="feedforward", ts=0.002, desired=[paper.home])
    with raises(parakin.ParakinError, r"q must be an \(N, 4\) array"):
        paper.fk(np.zeros((2, 3)))
    with raises(parakin.EstimatorError, r"fault isolation needs a redundant robot"):
        parakin.Estimator(parakin.Robot.builtin("paper3"), "newton-fdi", ts=0.002)
    with raises(parakin.UnreachableError, r"start is not a pose of robot 'paper'"):
        paper.fk(q, start=[3.0, 3.0, 0.0])
    with raises(parakin.EstimatorError, r"q must be one sample"):
        parakin.Estimator(paper, "feedback", ts=0.002).step(q)


def test_a_measurement_fault_is_a_status_not_an_error(paper):
    q = paper.ik([paper.home] * 3)
    q[1, 0] = np.inf
    x, status = paper.fk(q, method="feedback", ts=0.002)
    assert list(status) == ["ok", "nonfinite:q1", "ok"] and np.all(np.isfinite(x))
    # a NaN in a rate names the rate's column
    dq = np.zeros_like(q)
    dq[1, 2] = np.nan
    q[1, 0] = q[0, 0]
    assert list(paper.fk(q, method="feedback", ts=0.002, dq=dq)[1]) == ["ok", "nonfinite:dq3", "ok"]
    ddq = np.zeros_like(q)
    ddq[2, 3] = np.nan
    _, status, v, a = paper.fk(q, method="newton", dq=np.zeros_like(q), ddq=ddq, rates=True)
    assert list(status) == ["ok", "ok", "nonfinite:ddq4"] and np.isnan(a[2]).all() and np.isnan(v[2]).all()


def test_plan_errors(tmp_path, paper):
    with raises(parakin.PathError, r"ts must be a positive number of seconds, got 0"):
        parakin.plan("demo", 0.0)
    with raises(parakin.PathError, r"path: line 2"):
        parakin.plan("[limits]\nspeed = 'fast'\n", 0.002)
    with raises(parakin.PathError, r"path:2: .*"):
        parakin.plan("G21 G90\nG2 X10 Y0 I0 J0 F600\n", 0.002, paper, gcode=True)
    with raises(parakin.FileError, r"cannot read .*nothere.ngc"):
        parakin.plan(str(tmp_path / "nothere.ngc"), 0.002)
    with raises(parakin.PathError, r"drive limits .* need a robot"):
        parakin.plan("demo", 0.002, drive_speed=1.0)
    with raises(parakin.PathError, r"speed"):
        parakin.plan("demo", 0.002, speed=-1.0)


def test_simulate_errors(tmp_path):
    with raises(parakin.ScenarioError, r"scenario: line 1"):
        parakin.simulate("robot = 3\n")
    with raises(parakin.ScenarioError, r"ts"):
        parakin.simulate('robot = "paper"\nduration = 1.0\nts = -0.002\npath = "demo"\n[controller]\nkind = "pd"\n')
    with raises(parakin.FileError, r"cannot read scenario .*none.toml"):
        parakin.simulate(str(tmp_path / "none.toml"))
    with raises(parakin.ParakinError, r"robot '.*nobody' is neither a built-in robot"):
        parakin.simulate('robot = "nobody"\nduration = 1.0\nts = 0.002\npath = "demo"\n[controller]\nkind = "pd"\n')
    # torques that push the plant out of reach: the scenario's error, naming the period and the leg
    (tmp_path / "push.csv").write_text("t,u1,u2,u3,u4\n0,50,-50,50,0\n10,50,-50,50,0\n")
    with raises(parakin.ScenarioError, r"^scenario: t = [0-9.]+ s \(period \d+\): the plant left the robot's reach, "
                r"driven there by its torques .*: leg \d cannot reach the pose"):
        parakin.simulate('robot = "paper"\nduration = 2.0\nts = 0.002\n[controller]\nkind = "open-loop"\n'
                         'torques = "push.csv"\n', base=tmp_path)
    # a dead encoder under PD: the torques held, the plant drifts away; the error names the drive
    with raises(parakin.ScenarioError, r"^scenario: t = [0-9.]+ s \(period \d+\): the plant left the robot's reach "
                r"while the controller held its torques: drive 2's reading has not been finite since t = 1 s"):
        parakin.simulate('robot = "paper"\nduration = 3.0\nts = 0.002\npath = "demo"\n[controller]\nkind = "pd"\n'
                         '[[fault]]\nkind = "dead"\ndrive = 2\ntime = 1.0\n')


def test_dynamics_errors(paper):
    with raises(parakin.ParakinError, r"torques row 1: u2 is not finite"):
        paper.integrate([[0, 0, 0, 0], [0, np.nan, 0, 0]], 0.001)
    with raises(parakin.ParakinError, r"h must be a positive number of seconds, got 0"):
        paper.integrate([[0, 0, 0, 0]], 0.0)
    with raises(parakin.ParakinError, r"torques must be one row of 4"):
        paper.forward_dynamics(paper.home, [0, 0, 0], [[0, 0, 0, 0]] * 2)


def test_arguments_out_of_range_are_parakin_errors(paper):
    q = paper.ik([paper.home, paper.home])
    with raises(parakin.ParakinError, r"substeps must be between 1 and"):
        paper.integrate([[0, 0, 0, 0]], 0.001, substeps=-1)
    with raises(parakin.ParakinError, r"max_iterations must be at least 1"):
        paper.fk(q, max_iterations=-1)
    with raises(parakin.ParakinError, r"missed must be between 0 and"):
        parakin.Estimator(paper, "feedback", ts=0.002).step(q[0], missed=-1)
    with raises(parakin.ParakinError, r"resolution must be between 2 and 2000, got -1"):
        paper.workspace(resolution=-1)
    with raises(parakin.ParakinError, r"psi_samples must be between 1 and 3600, got 0"):
        paper.workspace(psi_samples=0)
    with raises(parakin.EstimatorError, r"gain must be a number \(K = k I\) or a sequence"):
        paper.fk(q, method="feedback", ts=0.002, gain="10")
    with raises(parakin.EstimatorError, r"gain must be a number"):
        paper.fk(q, method="feedback", ts=0.002, gain=True)
    one, _ = paper.fk(q, method="feedback", ts=0.002, gain=[12.0])
    assert np.array_equal(one, paper.fk(q, method="feedback", ts=0.002, gain=12.0)[0])
    with raises(parakin.EstimatorError, r"max_drive_step is the feedback and feedforward estimators'"):
        paper.fk(q, method="newton", max_drive_step=0.1)
    with raises(parakin.EstimatorError, r"epsilon and max_iterations are Newton's"):
        paper.fk(q, method="feedback", ts=0.002, epsilon=1e-9)
    with raises(parakin.EstimatorError, r"ts must be a positive number of seconds, got -1"):
        parakin.Estimator(paper, "newton", ts=-1.0)


def test_array_arguments_that_are_not_numbers_name_the_argument(paper):
    # NumPy alone would raise its own ValueError or TypeError without the argument's name, and
    # cast complex values (dropping the imaginary part) and strings of digits silently
    q = paper.ik([paper.home, paper.home])
    est = parakin.Estimator(paper, "feedback", ts=0.002)
    est.reset(paper.home, q[0])
    cases = [
        (lambda: paper.ik([[0.5, 0.5, 0.0], [0.5, 0.5]]), r"poses must be an array of real numbers, got rows of different lengths$"),
        (lambda: paper.ik([["0.5", "0.5", "0"]]), r"poses must be an array of real numbers, got a list of strings$"),
        (lambda: paper.ik(np.array([[0.5 + 1j, 0.5, 0.0]])), r"poses .* got an array of complex numbers$"),
        (lambda: paper.ik([[0.5 + 1j, 0.5, 0.0]]), r"poses must be an array of real numbers, got a list of complex numbers$"),
        (lambda: paper.ik(None), r"poses must be an array of real numbers, got None$"),
        (lambda: paper.ik({"x": 0.5}), r"poses must be an array of real numbers, got dict$"),
        (lambda: paper.ik([[0.5, None, 0.0]]), r"poses .* got a list of objects"),
        (lambda: paper.jacobian("0.5 0.5 0"), r"pose must be an array of real numbers, got str$"),
        (lambda: paper.fk([q[0], q[1][:2]], method="newton"), r"^q must be an array of real numbers, got rows of different"),
        (lambda: paper.fk(q, method="newton", start="home"), r"^start must be an array of real numbers, got str$"),
        (lambda: paper.fk(q, method="feedforward", ts=0.002, desired=[["a"] * 3] * 2), r"^desired must be an array"),
        (lambda: paper.fk(q, method="newton", dq=np.array([["1"] * 4] * 2)), r"^dq must be an array of real numbers, got an array of strings$"),
        (lambda: est.step(["1", "2", "3", "4"]), r"^q must be an array of real numbers, got a list of strings$"),
        (lambda: est.step(q[1], dq=object()), r"^dq must be an array of real numbers, got object$"),
        (lambda: paper.forward_dynamics(paper.home, None, [0, 0, 0, 0]), r"^velocity must be an array of real numbers, got None$"),
    ]
    for call, match in cases:
        with raises(parakin.ParakinError, match):
            call()
    # what NumPy reads as real numbers is taken: bools, integers, object arrays of numbers (a
    # pandas frame with a nullable integer column, an integer above 2^63)
    big = paper.ik(np.array([[0.5, 0.5, 0.0]], dtype=object))
    assert np.array_equal(big, paper.ik([[0.5, 0.5, 0.0]]))
    try:
        import pandas
    except ImportError:
        pandas = None
    if pandas is not None:
        frame = pandas.DataFrame({"x": [0.5], "y": [0.5], "psi": pandas.array([0], dtype="Int64")})
        assert np.array_equal(paper.ik(frame), paper.ik([[0.5, 0.5, 0.0]]))
    with raises(parakin.ParakinError, r"^torques .* got an array of objects"):
        paper.integrate(np.array([[0, None, 0, 0]], dtype=object), 0.001)
    assert np.array_equal(paper.ik(np.array([[1, 1, 0]]) * 0.5), paper.ik([[0.5, 0.5, 0.0]]))
    assert np.array_equal(paper.fk(q.astype(np.float32).astype(np.float64), method="newton")[0],
                          paper.fk(q.astype(np.float32), method="newton")[0])


def test_scalar_arguments_name_themselves(paper):
    with raises(parakin.PathError, r"^ts must be a number, got the string 'x'$"):
        parakin.plan("demo", "x")
    with raises(parakin.PathError, r"^speed must be a number, got list$"):
        parakin.plan("demo", 0.01, speed=[1.0])
    with raises(parakin.PathError, r"^scale must be a number, got NoneType$"):
        parakin.plan("demo", 0.01, scale=None)
    with raises(parakin.PathError, r"^max_samples must be a whole number, got 2.5$"):
        parakin.plan("demo", 0.01, max_samples=2.5)
    with raises(parakin.ScenarioError, r"^max_periods must be a whole number, got 'many'$"):
        parakin.simulate('robot = "paper"\nduration = 1.0\nts = 0.002\npath = "demo"\n', max_periods="many")
    # NumPy's scalars are numbers
    assert len(parakin.plan("demo", np.float64(0.01), max_samples=np.int64(10**6), as_frame=False)["t"]) > 100


def test_estimator_starts_where_the_robot_can_be(paper):
    est = parakin.Estimator(paper, "feedforward", ts=0.002)
    q = paper.ik(paper.home)
    with raises(parakin.UnreachableError, r"pose is not a pose of robot 'paper'"):
        est.start([5.0, 5.0, 0.0], q)
    with raises(parakin.UnreachableError, r"pose is not a pose of robot 'paper'"):
        est.reset([5.0, 5.0, 0.0], q)
    with raises(parakin.EstimatorError, r"reset: reading q2 is not finite"):
        est.reset(paper.home, [q[0], np.nan, q[2], q[3]])
    # a bad reading at the start is a measurement fault, flagged as in Robot.fk
    assert parakin.Estimator(paper, "newton").start(paper.home, [np.nan, *q[1:]]) == "nonfinite:q1"


def test_forward_dynamics_never_returns_nan(paper):
    with raises(parakin.ParakinError, r"the acceleration is not finite"):
        paper.forward_dynamics(paper.home, [1e200, 0.0, 0.0], [0, 0, 0, 0])


def test_plan_arguments(paper):
    with raises(parakin.PathError, r"origin must be two finite numbers"):
        parakin.plan("G21\nG1 X1 F600\n", 0.01, paper, origin=(0.5,))
    with raises(parakin.FileError, r"cannot read path file nope.path: no such file"):
        parakin.plan("nope.path", 0.01)
    with raises(parakin.FileError, r"cannot read path file Demo"):
        parakin.plan("Demo", 0.01)
    assert len(parakin.plan(b"demo", 0.01, as_frame=False)["t"]) > 100
    # a program that starts with an O-word is G-code: a program number (Fanuc, Haas) is skipped,
    # a LinuxCNC subroutine is refused by the reader
    assert len(parakin.plan("O1000\nG21 G90\nG1 X1 F600\n", 0.01, paper, as_frame=False)["t"]) > 1
    with raises(parakin.PathError, r"path:1: `o100 sub`: O-word"):
        parakin.plan("o100 sub\nG21 G90\nG1 X1 F600\n", 0.01, paper)
    with raises(parakin.PathError, r"more than max_samples = 1000 samples at ts = 0.001 s"):
        parakin.plan("demo", 0.001, max_samples=1000)
    # with a robot every sample is checked against it, as `parakin plan --robot` does
    with raises(parakin.PathError, r"path on robot 'paper': t = .* leg \d cannot reach the pose"):
        parakin.plan('start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = "line"\nto = [1.3, 0.5]\nspeed = 0.1\n', 0.01, paper)
    # a G-code toolpath out of the workspace is named by its line first, as by `parakin plan --robot`
    with raises(parakin.PathError, r"^path:2: the toolpath leaves the robot's workspace at .* place the part with "
                r"origin=\(x, y\) \(now 0.5, 0.5\) or shrink it with scale= \(now 1\)"):
        parakin.plan("G21 G90\nG1 X1000 F600\n", 0.01, paper)


def test_gcode_in_a_file_of_another_name_gets_the_command_lines_hint(tmp_path, paper):
    (tmp_path / "part.txt").write_text("G21 G90\nG1 X10 Y0 F600\n")
    with raises(parakin.PathError, r"part.txt: .*\(this looks like G-code: name it \*.ngc, .* or pass gcode=True\)$"):
        parakin.plan(tmp_path / "part.txt", 0.002)
    assert len(parakin.plan(tmp_path / "part.txt", 0.002, gcode=True, as_frame=False)["t"]) > 10


def test_simulate_arguments(tmp_path):
    base = 'robot = "paper"\nduration = 1.0\nts = 0.002\n'
    with raises(parakin.ScenarioError, r"501 control periods .* more than max_periods = 100"):
        parakin.simulate(base + 'path = "demo"\n[controller]\nkind = "pd"\n', max_periods=100)
    with raises(parakin.FileError, r"nope.csv"):
        parakin.simulate(base + '[controller]\nkind = "open-loop"\ntorques = "nope.csv"\n', base=tmp_path)
    with raises(parakin.RobotError, r"robot '.*papr' is neither a built-in robot"):
        parakin.simulate(base.replace('"paper"', '"papr"') + 'path = "demo"\n[controller]\nkind = "pd"\n')
    with raises(parakin.FileError, r"cannot read scenario nope: no such file"):
        parakin.simulate("nope")


def test_robots_compare_and_pickle(paper):
    import copy
    import pickle

    assert paper == parakin.Robot.builtin("paper") and paper != parakin.Robot.builtin("paper3")
    assert paper != "paper"
    again = pickle.loads(pickle.dumps(paper))
    assert again == paper and copy.deepcopy(paper) == paper


def test_ctrl_c_interrupts_the_long_calls(paper):
    # each call below runs for tens of seconds; a Ctrl-C (here simulated by interrupt_main, as
    # the terminal's SIGINT would arrive) must end it with KeyboardInterrupt, not after it is done
    import _thread
    import signal
    import threading

    # (a process started in the background of a non-interactive shell inherits SIGINT ignored,
    # and Python then leaves it so: interrupt_main would do nothing. Ctrl-C's handler, as in a
    # terminal, for the length of the test)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        _interrupt_the_long_calls(paper, _thread, threading)
    finally:
        signal.signal(signal.SIGINT, previous)


def _interrupt_the_long_calls(paper, _thread, threading):
    q = paper.ik([paper.home] * 3_000_000)
    calls = {
        "workspace": lambda: paper.workspace(2000, psi_samples=360),
        "integrate": lambda: paper.integrate(np.zeros((200_000, 4)), 0.001, substeps=50),
        "fk": lambda: [paper.fk(q, method="newton") for _ in range(20)],
    }
    import time

    for name, call in calls.items():
        timer = threading.Timer(0.3, _thread.interrupt_main)
        timer.start()
        started = time.perf_counter()
        try:
            with pytest.raises(KeyboardInterrupt):
                call()
        finally:
            timer.cancel()
        # (a call that ignores Ctrl-C raises it too, once it returns: after 20 s or more. The
        # bound is loose, for a busy machine: the calls look every few milliseconds)
        assert time.perf_counter() - started < 10.0, name


def test_a_newcomers_python_messages():
    """Issue 33: one line of text that is no file but has TOML's marks is read as a scenario,
    so its TOML error shows (it said "no such file"); `method=3` names the methods (PyO3's own
    error said only that an int is not a string); `workspace()` stops where the command does."""
    with pytest.raises(parakin.ScenarioError) as e:
        parakin.simulate("not toml [[")
    assert "no such file" not in str(e.value)
    robot = parakin.Robot.builtin("paper")
    q = robot.ik([[0.5, 0.5, 0.0], [0.51, 0.5, 0.0]])
    with pytest.raises(parakin.EstimatorError, match=r"method must be a method's name, one of newton, .*; got 3 \(int\)"):
        robot.fk(q, method=3)
    with pytest.raises(parakin.EstimatorError, match="method must be a method's name"):
        parakin.Estimator(robot, method=["feedback"])
    assert robot.fk(q)[0].shape == (2, 3)  # the default is still newton
    with pytest.raises(parakin.ParakinError, match="resolution must be between 2 and 2000, got 4000"):
        robot.workspace(resolution=4000)


def test_rows_and_samples_count_from_zero_in_every_message():
    """Every message that names a row or a sample counts it from 0, NumPy's index, so that
    ``array[k]`` is the row named: the poses of ik, passive and condition_number, the torques of
    integrate, fk's desired poses, and plan's samples (t = k ts)."""
    robot = parakin.Robot.builtin("paper")
    poses = np.array([[0.5, 0.5, 0.0], [0.5, 0.5, 0.0], [5.0, 5.0, 0.0]])
    for call in (robot.ik, robot.passive, robot.condition_number):
        with raises(parakin.UnreachableError, r"^poses row 2: leg 1 cannot reach the pose"):
            call(poses)
    torques = np.zeros((3, 4))
    torques[1, 2] = np.nan
    with raises(parakin.ParakinError, r"^torques row 1: u3 is not finite$"):
        robot.integrate(torques, 0.002)
    q = robot.ik(poses[:2])
    desired = poses[:2].copy()
    desired[1, 0] = np.inf
    with raises(parakin.EstimatorError, r"^desired row 1: "):
        robot.fk(q, method="feedback", ts=0.002, desired=desired)
    # a path out of the robot's reach: the sample named is the one at t = k ts
    path = (
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.1\naccel = 1.0\n"
        "[[segment]]\nkind = \"line\"\nto = [1.5, 0.5]\n"
    )
    with pytest.raises(parakin.PathError) as e:
        parakin.plan(path, 0.01, robot=robot)
    found = re.search(r"t = ([0-9.]+) s \(sample ([0-9]+),", str(e.value))
    assert found, str(e.value)
    assert abs(float(found.group(1)) - 0.01 * int(found.group(2))) < 1e-9, str(e.value)
