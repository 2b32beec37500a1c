"""The MJCF export, loaded by MuJoCo: its geometry against parakin's inverse kinematics, and its
forward dynamics under open-loop torques against parakin's own plant (eqs. 1-3 by RK4)."""

import numpy as np
import pytest

import parakin
from conftest import random_poses

import mujoco


def gravity_robot():
    """The paper robot standing upright (gravity in the plane) with its platform's centre of
    mass off E and unequal legs: every dynamics parameter of the export in play."""
    text = parakin.Robot.builtin("paper").to_toml()
    text = text.replace("gravity = [0.0, 0.0]", "gravity = [0.0, -9.81]")
    text = text.replace("distal_mass = 0.6", "distal_mass = 0.8", 1).replace("friction = 0.02", "friction = 0.05", 1)
    assert "com = [0.0, 0.0]" in text
    text = text.replace("com = [0.0, 0.0]", "com = [0.02, -0.01]")
    return parakin.Robot.from_toml(text)


def holding_torques(robot):
    """The least torques that hold the robot at rest at home: the acceleration of eq. (2) is
    affine in the torques, a = a0 + B u; solve B u = -a0."""
    home, rest = robot.home, np.zeros(3)
    n = robot.n_legs
    a0 = robot.forward_dynamics(home, rest, np.zeros(n))
    b = np.column_stack([robot.forward_dynamics(home, rest, np.eye(n)[i]) - a0 for i in range(n)])
    u = np.linalg.lstsq(b, -a0, rcond=None)[0]
    assert np.max(np.abs(robot.forward_dynamics(home, rest, u))) < 1e-9
    return u


def set_key(block, key, value):
    """A [[leg]] block with `key = value` (replaced, or added)."""
    lines = [l for l in block.splitlines() if not l.startswith(f"{key} = ")]
    return "\n".join(lines[:1] + [f"{key} = {value}"] + lines[1:]) + "\n"


def varied_robot():
    """ring6 with every leg different: centres of mass off the middle of the arms, mixed elbows,
    encoder offsets, its own inertias, friction and torque limit; gravity with an x component and
    a platform centre of mass off E. Whatever the export mixes up, this robot shows."""
    text = parakin.Robot.builtin("ring6").to_toml()
    head, *legs = text.split("[[leg]]")
    last, platform = legs[-1].split("[platform]")
    legs[-1] = last
    for i, leg in enumerate(legs):
        for key, value in [("elbow", -1 if i % 2 else 1), ("encoder_offset", round(0.3 * (i + 1) - 1.0, 3)),
                           ("proximal_mass", 0.5 + 0.2 * i), ("distal_mass", 0.3 + 0.15 * i),
                           ("proximal_com", 0.05 + 0.03 * i), ("distal_com", 0.2 - 0.025 * i),
                           ("proximal_inertia", 0.004 + 0.002 * i), ("distal_inertia", 0.01 - 0.001 * i),
                           ("rotor_inertia", 0.001 * (i + 1)), ("friction", 0.01 + 0.03 * i),
                           ("torque_limit", 20.0 + i)]:
            leg = set_key(leg, key, value)
        legs[i] = leg
    text = head + "".join("[[leg]]" + leg for leg in legs) + "[platform]" + platform
    text = text.replace("gravity = [0.0, 0.0]", "gravity = [3.0, -9.81]")
    assert "com = [0.0, 0.0]" in text
    text = text.replace("com = [0.0, 0.0]", "com = [0.03, -0.02]")
    robot = parakin.Robot.from_toml(text)
    assert [leg["elbow"] for leg in robot.legs] == [1, -1, 1, -1, 1, -1]
    return robot


def true_angles(robot, readings):
    """Drive readings minus the robot file's encoder offsets: the joints' true angles."""
    return readings - np.array([leg["encoder_offset"] for leg in robot.legs])


ROBOTS = {"paper": lambda: parakin.Robot.builtin("paper"), "ring3": lambda: parakin.Robot.builtin("ring3"),
          "upright": gravity_robot, "varied": varied_robot}


def load(robot):
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf())
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    return model, data


def addresses(model, names):
    return [model.joint(n).qposadr[0] for n in names]


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_the_model_has_the_fixed_names(name):
    robot = ROBOTS[name]()
    model, data = load(robot)
    n = robot.n_legs
    assert model.nu == n and [model.actuator(i).name for i in range(n)] == [f"drive{i + 1}" for i in range(n)]
    assert model.body("platform").id > 0 and model.key("home").id == 0
    # the platform's frame is at E turned by psi; the home keyframe is the home pose, at rest
    assert np.allclose(data.body("platform").xpos[:2], robot.home[:2], atol=1e-15)
    assert np.all(data.qvel == 0)
    for i in range(n):
        lo, hi = model.actuator(i).ctrlrange
        assert hi == robot.legs[i]["torque_limit"] and lo == -hi
        assert model.body(f"leg{i + 1}_proximal").mass[0] == robot.legs[i]["proximal_mass"]


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_static_poses_match_the_inverse_kinematics(name):
    """At poses across the workspace the export's chains close where parakin's IK puts the arms,
    and MuJoCo's drive joints read parakin's drive angles."""
    robot = ROBOTS[name]()
    model, data = load(robot)
    n = robot.n_legs
    q_adr = addresses(model, [f"q{i + 1}" for i in range(n)])
    e_adr = addresses(model, [f"leg{i + 1}_elbow" for i in range(n)])
    p_adr = addresses(model, ["x", "y", "psi"])
    # the keyframe's drive angles are the IK's at home (true angles: the offsets are the encoders')
    assert np.max(np.abs(data.qpos[q_adr] - true_angles(robot, robot.ik(robot.home)))) <= 1e-12
    for pose in random_poses(robot, 20, seed=11):
        q, phi = true_angles(robot, robot.ik(pose)), robot.passive(pose)
        data.qpos[q_adr], data.qpos[e_adr], data.qpos[p_adr] = q, phi - q, pose
        mujoco.mj_forward(model, data)
        for i in range(n):
            gap = data.site(f"leg{i + 1}_C").xpos - data.site(f"platform_C{i + 1}").xpos
            assert np.max(np.abs(gap)) <= 1e-9, (pose, i)
        assert np.max(np.abs(np.angle(np.exp(1j * (data.qpos[q_adr] - q))))) <= 1e-9


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_forward_dynamics_agree_with_the_plant(name):
    """The same open-loop torques for 0.5 s (upright: on top of those holding it at home): the
    platform's pose from MuJoCo (RK4, 0.2 ms, stiff loop constraints) and from parakin's plant
    (RK4 on eq. 3, 0.1 ms) agree to 1e-6 m and 1e-6 rad (measured: about 1e-8)."""
    robot = ROBOTS[name]()
    model, data = load(robot)
    n = robot.n_legs
    h = 0.001
    duration = 0.5
    t = np.arange(int(round(duration / h))) * h
    u = np.stack([0.3 * np.sin(2 * np.pi * 1.5 * t + i) + 0.15 * np.cos(2 * np.pi * 0.7 * (i + 1) * t)
                  for i in range(n)], axis=1)
    if name in ("upright", "varied"):
        u = u + holding_torques(robot)
    ours = robot.integrate(u, h, substeps=10)
    p_adr = addresses(model, ["x", "y", "psi"])
    q_adr = addresses(model, [f"q{i + 1}" for i in range(n)])
    substeps = int(round(h / model.opt.timestep))
    worst_xy, worst_psi, worst_q = 0.0, 0.0, 0.0
    for k in range(len(t)):
        data.ctrl[:] = u[k]
        for _ in range(substeps):
            mujoco.mj_step(model, data)
        x = data.qpos[p_adr]
        worst_xy = max(worst_xy, np.max(np.abs(x[:2] - ours["pose"][k + 1, :2])))
        worst_psi = max(worst_psi, abs(x[2] - ours["pose"][k + 1, 2]))
        worst_q = max(worst_q, np.max(np.abs(np.angle(np.exp(1j * (data.qpos[q_adr] - ours["q"][k + 1]))))))
    moved = np.max(np.abs(ours["pose"][-1, :2] - ours["pose"][0, :2]))
    assert moved > 0.02, "the torques must move the platform for the comparison to mean anything"
    assert worst_xy <= 1e-6 and worst_psi <= 1e-6 and worst_q <= 1e-5, (worst_xy, worst_psi, worst_q)


def test_the_motors_saturate_at_the_torque_limit():
    """Torques above the robot file's limit: MuJoCo clamps them (ctrlrange) as the simulation's
    saturation does, so its motion is the plant's under the clamped torques."""
    text = parakin.Robot.builtin("paper").to_toml().replace("torque_limit = 15.0", "torque_limit = 0.2")
    robot = parakin.Robot.from_toml(text)
    model, data = load(robot)
    h = 0.001
    t = np.arange(500) * h
    u = np.stack([0.45 * np.sin(2 * np.pi * 1.5 * t + i) for i in range(4)], axis=1)
    clamped = np.clip(u, -0.2, 0.2)
    assert np.max(np.abs(u - clamped)) > 0.2
    ours = robot.integrate(clamped, h, substeps=10)
    p_adr = addresses(model, ["x", "y", "psi"])
    worst = 0.0
    for k in range(len(t)):
        data.ctrl[:] = u[k]
        for _ in range(int(round(h / model.opt.timestep))):
            mujoco.mj_step(model, data)
        worst = max(worst, np.max(np.abs(data.qpos[p_adr][:2] - ours["pose"][k + 1, :2])))
    assert worst <= 1e-6, worst


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_mujoco_finds_the_inverse_kinematics_of_a_static_pose(name):
    """The platform held at a pose by three joint equalities and the arms started 20-30 mrad off:
    MuJoCo's own constraint solver closes the loops (no gravity, some damping, 2 s), and its
    drive angles come to rest at parakin's inverse kinematics to 1e-9 rad."""
    robot = ROBOTS[name]()
    n = robot.n_legs
    for pose in random_poses(robot, 5, seed=13):
        held = "".join(f'    <joint joint1="{j}" polycoef="{float(v)!r} 0 0 0 0"/>\n'
                       for j, v in zip(("x", "y", "psi"), pose))
        model = mujoco.MjModel.from_xml_string(robot.to_mjcf().replace("  </equality>", held + "  </equality>"))
        data = mujoco.MjData(model)
        model.opt.gravity[:] = 0.0
        model.dof_damping[:] += 0.2
        q_adr = addresses(model, [f"q{i + 1}" for i in range(n)])
        e_adr = addresses(model, [f"leg{i + 1}_elbow" for i in range(n)])
        q, phi = true_angles(robot, robot.ik(pose)), robot.passive(pose)
        data.qpos[q_adr], data.qpos[e_adr] = q + 0.02, phi - q - 0.03
        data.qpos[addresses(model, ["x", "y", "psi"])] = pose
        mujoco.mj_forward(model, data)
        assert np.max(np.abs(data.efc_pos)) > 1e-3, "the loops start open"
        for _ in range(10000):
            mujoco.mj_step(model, data)
        assert np.max(np.abs(data.qvel)) < 1e-9
        assert np.max(np.abs(np.angle(np.exp(1j * (data.qpos[q_adr] - q))))) <= 1e-9, pose
