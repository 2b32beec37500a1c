"""Inverse and direct kinematics from Python against the command line, round trips, and the
estimator objects against the vectorised call."""

import numpy as np
import pytest

import parakin
from conftest import random_poses, read_csv, write_csv


@pytest.fixture(scope="module")
def paper():
    return parakin.Robot.builtin("paper")


def test_robot_properties(paper):
    assert paper.name == "paper" and paper.n_legs == 4 and paper.is_redundant
    assert np.allclose(paper.home, [0.5, 0.5, 0.0])
    assert paper.legs[2]["base"] == (1.0, 1.0) and paper.legs[0]["elbow"] == 1
    assert "paper" in parakin.Robot.builtin_names() and "newton" in parakin.METHODS
    again = parakin.Robot.from_toml(paper.to_toml())
    assert np.array_equal(again.ik(again.home), paper.ik(paper.home))
    assert repr(paper) == "Robot('paper', 4 legs)"


def test_robot_from_file(tmp_path, paper):
    f = tmp_path / "r.toml"
    f.write_text(paper.to_toml())
    assert parakin.Robot.from_file(f).legs == paper.legs
    assert parakin.Robot.from_file(str(f)).name == "paper"


def test_near_singular_samples_are_labelled_as_by_the_command_line(tmp_path, run_cli, paper):
    # a line from home to the workspace map's worst-conditioned reachable point: the estimates
    # near its end are ill-conditioned, and the feedback estimate, a sample ahead, leaves the reach
    w = paper.workspace(resolution=200, psi=0.0)
    c = np.where(w["reachable"], w["condition"], 0)
    j, i = np.unravel_index(np.argmax(c), c.shape)
    n, ts = 500, 0.002
    poses = np.column_stack([np.linspace(0.5, w["x"][i], n), np.linspace(0.5, w["y"][j], n), np.zeros(n)])
    q = paper.ik(poses, unwrap=True)
    write_csv(tmp_path / "j.csv", ["t", "q1", "q2", "q3", "q4"], np.column_stack([np.arange(n) * ts, q]))
    # a limit that the last tenth of the line exceeds
    limit = float(np.quantile(paper.condition_number(poses), 0.9))
    for method, kw in [("feedback", {"ts": ts}), ("newton", {})]:
        run_cli("fk", "--robot", "paper", "--input", tmp_path / "j.csv", "--output", tmp_path / "f.csv",
                "--method", method, "--ts", ts, "--max-condition", limit)
        _, cli = read_csv(tmp_path / "f.csv")
        x, status = paper.fk(q, method=method, max_condition=limit, **kw)
        assert list(status) == list(cli["status"]), method
        assert "near-singular" in set(status), method
        # without max_condition, no check: the same estimates, `ok`
        x0, plain = paper.fk(q, method=method, **kw)
        assert np.array_equal(x, x0) and "near-singular" not in set(plain)
    with pytest.raises(parakin.EstimatorError, match=r"max_condition must be above 1 \(a condition number\), got 0.5"):
        paper.fk(q, max_condition=0.5)


@pytest.mark.parametrize("name", ["paper", "paper3", "ring5"])
def test_ik_and_fk_agree_with_the_command_line(tmp_path, run_cli, name):
    robot = parakin.Robot.builtin(name)
    poses = random_poses(robot, 300, seed=7, walk=True)
    t = np.arange(len(poses)) * 0.01
    write_csv(tmp_path / "poses.csv", ["t", "x", "y", "psi"], np.column_stack([t, poses]))
    run_cli("ik", "--robot", name, "--input", tmp_path / "poses.csv", "--output", tmp_path / "joints.csv")
    _, cli = read_csv(tmp_path / "joints.csv")
    n = robot.n_legs
    q_cli = np.column_stack([cli[f"q{i + 1}"] for i in range(n)])
    # the command continues each drive from the previous row, as unwrap=True does
    q = robot.ik(poses, unwrap=True)
    assert q.shape == (len(poses), n)
    assert np.max(np.abs(q - q_cli)) <= 1e-12
    wrapped = robot.ik(poses)
    assert np.all(np.abs(wrapped) <= np.pi)
    assert np.max(np.abs(np.angle(np.exp(1j * (wrapped - q_cli))))) <= 1e-12
    # Newton, row by row from the previous solution, as `parakin fk` does
    # (the command labels good samples above --max-condition `near-singular`; Robot.fk gives the
    # estimator's own status, so the label is kept out of the comparison)
    run_cli("fk", "--robot", name, "--input", tmp_path / "joints.csv", "--output", tmp_path / "fk.csv",
            "--method", "newton", "--max-condition", "1e300")
    _, fk_cli = read_csv(tmp_path / "fk.csv")
    x, status = robot.fk(q_cli, method="newton")
    x_cli = np.column_stack([fk_cli["x"], fk_cli["y"], fk_cli["psi"]])
    assert list(status) == list(fk_cli["status"])
    assert np.max(np.abs(x - x_cli)) <= 1e-12
    # the round trip: the poses come back
    assert np.max(np.abs(x - poses)) <= 1e-10


def test_feedback_agrees_with_the_command_line(tmp_path, run_cli, paper):
    run_cli("plan", "--path", "demo", "--ts", "0.002", "--output", tmp_path / "traj.csv")
    run_cli("ik", "--robot", "paper", "--input", tmp_path / "traj.csv", "--output", tmp_path / "joints.csv")
    _, joints = read_csv(tmp_path / "joints.csv")
    q = np.column_stack([joints[f"q{i + 1}"] for i in range(4)])
    dq = np.column_stack([joints[f"dq{i + 1}"] for i in range(4)])
    assert np.max(np.abs(paper.ik(np.column_stack([read_csv(tmp_path / "traj.csv")[1][c] for c in "x y psi".split()]),
                                  unwrap=True) - q)) <= 1e-12
    for method, extra in [("feedback", ["--gain", "20"]), ("newton-fdi", [])]:
        run_cli("fk", "--robot", "paper", "--input", tmp_path / "joints.csv", "--output", tmp_path / "fk.csv",
                "--method", method, "--ts", "0.002", *extra)
        _, cli = read_csv(tmp_path / "fk.csv")
        # the joints file has the drive velocities: the command's feedback uses them, so does
        # ours (newton-fdi uses the readings alone, and refuses dq)
        rates = {"dq": dq} if method == "feedback" else {}
        x, status = paper.fk(q, method=method, ts=0.002, **rates, **({"gain": 20.0} if extra else {}))
        assert np.max(np.abs(x - np.column_stack([cli["x"], cli["y"], cli["psi"]]))) <= 1e-12, method
        assert list(status) == list(cli["status"]), method
    # newton-fdi's threshold as the command line sets it: ideal encoders, a tight calibration;
    # a step of 0.01 rad on drive 3 (which the defaults' threshold lets through) is isolated
    t = joints["t"]
    faulty = q.copy()
    faulty[600:, 2] += 0.01
    write_csv(tmp_path / "faulty.csv", ["t", "q1", "q2", "q3", "q4"], np.column_stack([t, faulty]))
    run_cli("fk", "--robot", "paper", "--input", tmp_path / "faulty.csv", "--output", tmp_path / "fdi.csv",
            "--method", "newton-fdi", "--ts", "0.002", "--counts", "0", "--calibration-tolerance", "1e-4")
    _, cli = read_csv(tmp_path / "fdi.csv")
    x, status = paper.fk(faulty, method="newton-fdi", ts=0.002, counts=0, calibration_tolerance=1e-4)
    assert np.max(np.abs(x - np.column_stack([cli["x"], cli["y"], cli["psi"]]))) <= 1e-12
    assert list(status) == list(cli["status"]) and "isolated:q3" in set(status)
    est = parakin.Estimator(paper, "newton-fdi", ts=0.002, counts=0, calibration_tolerance=1e-4)
    own = [est.start(paper.home, faulty[0])] + [est.step(r) for r in faulty[1:]]
    assert own == list(status)
    with pytest.raises(parakin.EstimatorError, match="counts and calibration_tolerance set newton-fdi's threshold"):
        paper.fk(q, method="feedback", ts=0.002, counts=0)
    with pytest.raises(parakin.EstimatorError, match="calibration_tolerance must be a non-negative length"):
        paper.fk(q, method="newton-fdi", ts=0.002, calibration_tolerance=-1.0)


@pytest.mark.parametrize("name", ["paper", "paper3", "ring5"])
def test_round_trips_from_home(name):
    """Poses drawn independently over the workspace, each solved by Newton from home."""
    robot = parakin.Robot.builtin(name)
    poses = random_poses(robot, 300, seed=5)
    q = robot.ik(poses)
    newton = parakin.Estimator(robot, "newton")
    for p, qk in zip(poses, q):
        assert newton.start(robot.home, qk) == "ok"
        assert np.max(np.abs(newton.pose - p)) <= 1e-10, p


def test_encoder_offsets_are_readings(tmp_path, run_cli, paper):
    text = paper.to_toml().replace("elbow = 1\n", "elbow = 1\nencoder_offset = 0.01\n", 1)
    robot = parakin.Robot.from_toml(text)
    assert robot.legs[0]["encoder_offset"] == 0.01
    poses = random_poses(robot, 20, seed=3)
    q = robot.ik(poses)
    assert np.allclose(q[:, 0] - paper.ik(poses)[:, 0], 0.01, atol=1e-15)
    x, _ = robot.fk(q)
    assert np.max(np.abs(x - poses)) <= 1e-10


def test_single_pose_and_array_likes(paper):
    q = paper.ik([0.55, 0.45, 0.1])
    assert q.shape == (4,)
    assert np.array_equal(q, paper.ik(np.array([[0.55, 0.45, 0.1]]))[0])
    # integer input, non-contiguous slices
    big = np.zeros((10, 6))
    big[:, 0], big[:, 2], big[:, 4] = 0.5, 0.5, np.linspace(-0.2, 0.2, 10)
    assert np.array_equal(paper.ik(big[:, ::2]), paper.ik(np.ascontiguousarray(big[:, ::2])))
    assert paper.ik(np.zeros((0, 3))).shape == (0, 4)


def test_jacobian_is_the_derivative_of_ik(paper):
    x = np.array([0.52, 0.47, 0.1])
    j = paper.jacobian(x)
    assert j.shape == (4, 3)
    h = 1e-6
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        fd = (paper.ik(x + e) - paper.ik(x - e)) / (2 * h)
        assert np.max(np.abs(fd - j[:, k])) < 1e-7


def test_conditioning_and_workspace(paper):
    c = paper.conditioning(paper.home)
    assert c["condition_number"] == pytest.approx(paper.condition_number(paper.home))
    assert len(c["leg_sine"]) == 4
    w = paper.workspace(resolution=40)
    assert w["condition"].shape == (40, 40) and w["reachable"].dtype == bool
    assert np.array_equal(np.isnan(w["condition"]), ~w["reachable"])
    # every point marked reachable is one that ik reaches, and the others are not
    for j in range(0, 40, 7):
        for i in range(0, 40, 7):
            p = [w["x"][i], w["y"][j], 0.0]
            try:
                paper.ik(p)
                ok = True
            except parakin.UnreachableError:
                ok = False
            assert ok == bool(w["reachable"][j, i]), p


def test_estimator_objects_equal_the_vectorised_call(paper):
    plan = parakin.plan("demo", 0.002, paper, as_frame=False)
    poses = np.column_stack([plan["x"], plan["y"], plan["psi"]])[:1500]
    q = paper.ik(poses)
    rng = np.random.default_rng(1)
    q = q + rng.normal(0, 1e-4, q.shape)
    q[700, 2] = np.nan  # a measurement fault: flagged, the run goes on
    for method, kw in [("feedback", {"ts": 0.002, "gain": [10, 12, 14, 16]}), ("newton", {}),
                       ("feedforward", {"ts": 0.002}), ("newton-fdi", {"ts": 0.002})]:
        desired = poses if method == "feedforward" else None
        x, status = paper.fk(q, method=method, desired=desired, **kw)
        est = parakin.Estimator(paper, method, **kw)
        start = poses[0] if method == "feedforward" else paper.home
        own = [est.start(start, q[0], desired=None if desired is None else desired[0])]
        xs = [est.pose]
        for k in range(1, len(q)):
            own.append(est.step(q[k], desired=None if desired is None else desired[k]))
            xs.append(est.pose)
        assert np.array_equal(np.array(xs), x), method
        assert own == list(status), method
        # newton-fdi estimates without a dead drive; the others hold their estimate
        assert status[700] == ("isolated:q3" if method == "newton-fdi" else "nonfinite:q3"), method
        assert np.max(np.abs(x[1000:] - poses[1000:])) < 2e-3, method


def test_a_long_feedback_run_on_every_core_equals_the_estimator_stepped_alone(paper):
    """Robot.fk cuts a long feedback run into one part a core (every gain above 0: the runs
    come together) and checks where each part meets the exact run: the poses, statuses and
    rates are those of the estimator stepped sample by sample, to the last bit, with faults at
    the cut of two parts."""
    n = 2 * 20_000 + 1000  # two parts of at least 20 000 samples where there are two cores
    t = np.arange(n) * 0.002
    poses = np.column_stack([0.5 + 0.08 * np.cos(0.5 * t), 0.5 + 0.08 * np.sin(0.5 * t), 0.3 * np.sin(0.2 * t)])
    q = paper.ik(poses, unwrap=True)
    cut = n // 2
    q[cut - 1, 0] = np.nan
    q[cut, 2] = np.inf
    q[cut + 1, 1] += 3.0  # a jump
    x, status, v, a = paper.fk(q, method="feedback", ts=0.002, gain=10.0, rates=True)
    est = parakin.Estimator(paper, "feedback", ts=0.002, gain=10.0)
    own = [est.start(paper.home, q[0])]
    xs, vs = [est.pose], [np.full(3, np.nan)]
    for k in range(1, n):
        own.append(est.step(q[k]))
        xs.append(est.pose)
        vs.append(est.velocity if own[-1] == "ok" else np.full(3, np.nan))
    assert np.array_equal(np.array(xs), x)
    assert own == list(status)
    assert np.array_equal(np.array(vs), v, equal_nan=True)
    assert [status[cut - 1], status[cut], status[cut + 1]] == ["nonfinite:q1", "nonfinite:q3", "jump:q2"]
    assert np.isnan(a).all()  # the estimators have no acceleration


def test_fortran_ordered_and_strided_arrays_are_read_by_rows(paper):
    """An (N, w) array in Fortran order (NumPy's .T of a (w, N) one, asfortranarray) or with
    strides is read row by row, as a C-ordered one (its memory is column by column)."""
    t = np.linspace(0.0, 1.0, 50)
    poses = np.column_stack([0.5 + 0.05 * t, 0.5 - 0.03 * t, 0.2 * t])
    q = paper.ik(poses)
    for variant in [np.asfortranarray(poses), np.array([poses[:, 0], poses[:, 1], poses[:, 2]]).T,
                    np.repeat(poses, 2, axis=0)[::2]]:
        assert np.array_equal(paper.ik(variant), q)
    kept = q.copy()
    for method in ["newton", "feedback"]:
        x, status = paper.fk(q, method=method, ts=0.002) if method == "feedback" else paper.fk(q, method=method)
        # fk reads the readings where NumPy keeps them, and leaves them as they were, writable
        assert np.array_equal(q, kept) and q.flags.writeable, method
        x_f, status_f = (paper.fk(np.asfortranarray(q), method=method, ts=0.002) if method == "feedback"
                         else paper.fk(np.asfortranarray(q), method=method))
        assert np.array_equal(x, x_f) and list(status) == list(status_f), method


def test_rates_agree_with_the_command_line(tmp_path, run_cli, paper):
    """Newton's velocities (eq. 20) and accelerations (eq. 21) from the drives' rates, as the
    command's vx..alpha columns; the estimators' velocities, as their objects give them."""
    run_cli("plan", "--path", "demo", "--ts", "0.002", "--output", tmp_path / "traj.csv")
    run_cli("ik", "--robot", "paper", "--input", tmp_path / "traj.csv", "--output", tmp_path / "joints.csv")
    _, j = read_csv(tmp_path / "joints.csv")
    q, dq, ddq = (np.column_stack([j[f"{g}{i + 1}"] for i in range(4)]) for g in ("q", "dq", "ddq"))
    q[300, 1] = np.nan  # a flagged row has no rates, in both
    write_csv(tmp_path / "faulty.csv", list(j), np.column_stack([j["t"], q, dq, ddq]))
    for method in ["newton", "newton-x"]:
        run_cli("fk", "--robot", "paper", "--input", tmp_path / "faulty.csv", "--output", tmp_path / "fk.csv",
                "--method", method, "--max-condition", "1e300")
        _, cli = read_csv(tmp_path / "fk.csv")
        x, status, v, a = paper.fk(q, method=method, dq=dq, ddq=ddq, rates=True)
        assert list(status) == list(cli["status"]) and status[300] != "ok", method
        for got, names in [(x, "x y psi"), (v, "vx vy omega"), (a, "ax ay alpha")]:
            want = np.column_stack([cli[c] for c in names.split()])
            assert np.array_equal(np.isnan(got), np.isnan(want)), (method, names)
            assert np.nanmax(np.abs(got - want)) <= 1e-12, (method, names)
        assert np.isnan(v[300]).all() and np.isfinite(v[301:]).all(), method
        # the poses are those of the call without rates
        assert np.array_equal(paper.fk(q, method=method, dq=dq, ddq=ddq)[0], x), method
        # stepped one by one, the object gives the same
        est = parakin.Estimator(paper, method)
        est.start(paper.home, q[0], dq=dq[0], ddq=ddq[0])
        for k in range(1, 400):
            if est.step(q[k], dq=dq[k], ddq=ddq[k]) == "ok":
                assert np.array_equal(est.velocity, v[k]), (method, k)
                assert np.array_equal(est.acceleration, a[k]), (method, k)
    # without ddq Newton has velocities and no accelerations; feedback its step's velocity
    _, _, v, a = paper.fk(q, method="newton", dq=dq, rates=True)
    assert np.isfinite(v[1:300]).all() and np.isnan(a).all()
    x, status, v, a = paper.fk(q, method="feedback", ts=0.002, dq=dq, rates=True)
    est = parakin.Estimator(paper, "feedback", ts=0.002)
    est.start(paper.home, q[0], dq=dq[0])
    for k in range(1, 400):
        est.step(q[k], dq=dq[k])
        if status[k] == "ok":
            assert np.array_equal(est.velocity, v[k]), k
    assert np.isnan(a).all() and np.isnan(v[300]).all()
    assert np.max(np.abs(v[200:290] - np.gradient(x[:, :], 0.002, axis=0)[200:290])) < 1e-3
    # ddq where it serves nothing, or without dq, is refused
    for method in ["feedback", "feedforward"]:
        with pytest.raises(parakin.EstimatorError, match="does not use ddq"):
            paper.fk(q, method=method, ts=0.002, dq=dq, ddq=ddq)
    with pytest.raises(parakin.EstimatorError, match="ddq needs dq"):
        paper.fk(q, method="newton", ddq=ddq)
    with pytest.raises(parakin.EstimatorError, match="ddq has 3 rows"):
        paper.fk(q, method="newton", dq=dq, ddq=ddq[:3])
    with pytest.raises(parakin.EstimatorError, match="does not use ddq"):
        parakin.Estimator(paper, "feedback", ts=0.002).step(q[0], dq=dq[0], ddq=ddq[0])
    with pytest.raises(parakin.EstimatorError, match="newton-fdi does not use dq"):
        paper.fk(q, method="newton-fdi", ts=0.002, dq=dq)
    with pytest.raises(parakin.EstimatorError, match="newton-fdi does not use dq"):
        parakin.Estimator(paper, "newton-fdi", ts=0.002).step(q[0], dq=dq[0])
    # a flagged step has no rates in the object either (it kept the previous step's)
    for method, kw in [("newton", {"ddq": ddq}), ("feedback", {"ts": 0.002})]:
        est = parakin.Estimator(paper, method, ts=kw.get("ts"))
        est.start(paper.home, q[0], dq=dq[0], ddq=None if method != "newton" else ddq[0])
        rates = {"ddq": ddq[1]} if method == "newton" else {}
        assert est.step(q[1], dq=dq[1], **rates) == "ok" and est.velocity is not None, method
        assert est.step(q[300], dq=dq[300], **({"ddq": ddq[300]} if method == "newton" else {})) != "ok"
        assert est.velocity is None and est.acceleration is None, method
        assert est.step(q[2], dq=dq[2], **({"ddq": ddq[2]} if method == "newton" else {})) == "ok"
        assert est.velocity is not None, method
        est.reset(paper.home, q[0])
        assert est.velocity is None, method


def test_estimator_reset_and_velocity(paper):
    est = parakin.Estimator(paper, "newton")
    q = paper.ik(paper.home)
    est.reset(paper.home, q)
    assert est.step(q) == "ok" and np.allclose(est.pose, paper.home, atol=1e-12)
    assert est.velocity is None  # Newton estimates the velocity from measured ones (eq. 20)
    assert est.step(q, dq=np.zeros(4)) == "ok" and np.allclose(est.velocity, 0.0, atol=1e-12)
    assert est.method == "newton"
    fb = parakin.Estimator(paper, "feedback", ts=0.002)
    assert fb.velocity is None


def test_a_copied_estimator_goes_on_as_the_original(paper):
    import copy
    import pickle

    plan = parakin.plan("demo", 0.002, paper, as_frame=False)
    q = paper.ik(np.column_stack([plan["x"], plan["y"], plan["psi"]])[:400])
    for method, kw in [("feedback", {"ts": 0.002}), ("newton", {}), ("newton-fdi", {"ts": 0.002})]:
        est = parakin.Estimator(paper, method, **kw)
        est.start(paper.home, q[0])
        for k in range(1, 200):
            est.step(q[k])
        branch, deep = copy.copy(est), copy.deepcopy(est)
        assert np.array_equal(branch.pose, est.pose) and branch.method == method
        # the branch is independent: stepping it elsewhere leaves the original where it was
        before = est.pose.copy()
        branch.step(q[210])
        assert np.array_equal(est.pose, before) and not np.array_equal(branch.pose, before)
        for k in range(200, 400):
            a, b = est.step(q[k]), deep.step(q[k])
            assert a == b and np.array_equal(est.pose, deep.pose), (method, k)
    with pytest.raises(TypeError, match="pickle"):
        pickle.dumps(parakin.Estimator(paper, "feedback", ts=0.002))


def test_empty_inputs_and_defaults(paper):
    # no rows in, no rows out, as ik does
    assert paper.ik(np.zeros((0, 3))).shape == (0, 4)
    x, status = paper.fk(np.zeros((0, 4)), method="feedback", ts=0.002)
    assert x.shape == (0, 3) and status.shape == (0,) and status.dtype.kind == "U"
    x, status, v, a = paper.fk(np.zeros((0, 4)), rates=True)
    assert x.shape == v.shape == a.shape == (0, 3)
    x, status = paper.fk(np.zeros((0, 4)), method="feedforward", ts=0.002, desired=np.zeros((0, 3)))
    assert x.shape == (0, 3) and status.shape == (0,)
    # an Estimator's default method is the feedback estimator, which needs ts
    with pytest.raises(parakin.EstimatorError, match="method feedback needs ts"):
        parakin.Estimator(paper)
    assert parakin.Estimator(paper, ts=0.002).method == "feedback"


def test_docstrings_read_well():
    assert "Inverse kinematics (eq. 22)" in parakin.Robot.ik.__doc__
    assert "GIL released" in parakin.Robot.fk.__doc__
    assert "pandas DataFrame" in parakin.plan.__doc__
    assert parakin.Robot.__doc__.startswith("A planar, redundantly actuated parallel robot")


def test_the_array_calls_release_the_gil(paper):
    """While a long fk or ik runs in one thread, Python code in another keeps running: with the
    GIL held it could not run from the moment the call starts until it returns, so the longest
    pause between its steps would be the call's whole length."""
    import threading
    import time

    t = np.arange(400_000) * 0.002
    poses = np.column_stack([0.5 + 0.05 * np.cos(t), 0.5 + 0.05 * np.sin(t), 0.2 * np.sin(0.3 * t)])
    q = paper.ik(poses, unwrap=True)
    for name, call in [("fk", lambda: paper.fk(q, method="newton")), ("ik", lambda: paper.ik(np.tile(poses, (10, 1))))]:
        done = threading.Event()
        length = []

        def work():
            t0 = time.perf_counter()
            call()
            length.append(time.perf_counter() - t0)
            done.set()

        worker = threading.Thread(target=work)
        last = time.perf_counter()
        longest = 0.0
        worker.start()
        while not done.is_set():
            now = time.perf_counter()
            longest = max(longest, now - last)
            last = now
        worker.join()
        assert length[0] > 0.05, f"{name}: the call must be long for the test to mean anything"
        assert longest < 0.5 * length[0], (name, longest, length[0])
