//! Torque limits in the planner (`plan --dynamics`): the drives' torques that the dynamics model
//! needs (eqs. 1-3), split optimally through the redundant drive, stay within every drive's
//! limit at every sample; the backlash-free preload keeps its signs; the caps of
//! `Dynamics::torque_caps` hold inside and are tight.

mod common;

use std::sync::Arc;

use common::Rng;
use parakin::dynamics::{Distribution, Dynamics, State};
use parakin::trajectory::{PathSpec, Plan, PlanOptions, PlanTorques, TrajectorySample, largest_preload};
use parakin::{Error, PlanError, Pose, Refusal, Robot};

/// The `paper` robot with drive limits `limits` [N m] (friction kept: 0.02 N m s/rad).
fn robot(limits: [f64; 4]) -> Arc<Robot> {
    let mut text = String::new();
    let mut leg = 0;
    for line in Robot::builtin("paper").unwrap().to_toml().lines() {
        if line.starts_with("torque_limit") {
            text.push_str(&format!("torque_limit = {}\n", limits[leg]));
            leg += 1;
        } else {
            text.push_str(line);
            text.push('\n');
        }
    }
    Arc::new(Robot::from_toml_str(&text).unwrap())
}

const FAST: &str = "speed = 3.0\naccel = 200.0\nomega = 20.0\nalpha = 500.0\n";

fn circle(cx: f64, cy: f64, r: f64) -> String {
    format!(
        "start = [{cx}, {cy}, 0.0]\n[limits]\n{FAST}tolerance = 0.0005\n\
         [[segment]]\nkind = \"line\"\nto = [{}, {cy}]\n\
         [[segment]]\nkind = \"arc\"\ncenter = [{cx}, {cy}]\nto = [{}, {cy}]\n\
         [[segment]]\nkind = \"arc\"\ncenter = [{cx}, {cy}]\nto = [{}, {cy}]\n\
         [[segment]]\nkind = \"line\"\nto = [{cx}, {cy}]\n",
        cx + r,
        cx - r,
        cx + r
    )
}

/// A CAM-like run: short moves turning a few degrees, blended, with a turn of the platform.
fn cam_run(seed: u64) -> String {
    let mut rng = Rng(seed);
    let (mut x, mut y, mut h) = (0.45, 0.45, 0.3);
    let mut text = format!("start = [{x}, {y}, 0.0]\n[limits]\n{FAST}tolerance = 0.0002\n");
    for i in 0..60 {
        h += rng.uniform(-0.2, 0.2);
        let d = rng.uniform(0.002, 0.006);
        (x, y) = (x + d * f64::cos(h), y + d * f64::sin(h));
        let psi = if i == 30 { "\npsi_end = 0.2" } else { "" };
        text.push_str(&format!("[[segment]]\nkind = \"line\"\nto = [{x}, {y}]{psi}\n"));
    }
    text
}

fn bspline() -> String {
    format!(
        "start = [0.5, 0.4, 0.0]\n[limits]\n{FAST}\
         [[segment]]\nkind = \"bspline\"\npoints = [[0.54, 0.46], [0.58, 0.36], [0.62, 0.45], [0.66, 0.35], [0.7, 0.42]]\n"
    )
}

fn plan(text: &str, robot: &Arc<Robot>, torques: bool, torque_min: f64) -> parakin::Result<Plan> {
    let mut path = PathSpec::from_toml_str(text).unwrap();
    path.limits.torque_min = torque_min;
    let opts = PlanOptions { robot: Some(robot.clone()), torques, ..PlanOptions::of(&path, 0.001) };
    Plan::with_options(&path, opts)
}

/// The wrench that the dynamics model needs at a sample: R^T M R y'' + R^T M R' y' - R^T g
/// (eq. 2), and J1.
fn wrench(d: &Dynamics, s: &TrajectorySample) -> (parakin::nalgebra::Vector3<f64>, Vec<[f64; 3]>) {
    let (my, h, j1) = d.terms(&State { pose: s.pose, velocity: s.velocity }).unwrap();
    let rows = (0..j1.nrows()).map(|i| [j1[(i, 0)], j1[(i, 1)], j1[(i, 2)]]).collect();
    (my * s.acceleration + h, rows)
}

/// Every sample: J1^T tau equals the model's wrench (1e-9 relative), every |tau_i| within its
/// limit; the limits bind somewhere (so the check is not idle) and cost time against the plan
/// without them.
#[test]
fn planned_torques_give_the_wrench_and_stay_within_every_limit() {
    let paths = [
        ("centred circle", circle(0.5, 0.5, 0.1)),
        ("off-centre circle", circle(0.6, 0.4, 0.08)),
        ("B-spline", bspline()),
        ("CAM run", cam_run(7)),
        ("CAM run", cam_run(8)),
    ];
    for limits in [[1.5; 4], [1.5, 0.75, 1.5, 1.5], [2.0, 1.0, 1.5, 0.8]] {
        let robot = robot(limits);
        let dynamics = Dynamics::new(robot.clone());
        for (name, text) in &paths {
            let free = plan(text, &robot, false, 0.0).unwrap();
            let held = plan(text, &robot, true, 0.0).unwrap();
            let mut torques = PlanTorques::new(robot.clone(), 0.0);
            let mut top: f64 = 0.0;
            for s in held.samples() {
                let u = torques.at(&s).unwrap_or_else(|e| panic!("{name} {limits:?}: {e}")).to_vec();
                let (w, rows) = wrench(&dynamics, &s);
                for k in 0..3 {
                    let jt: f64 = (0..4).map(|i| rows[i][k] * u[i]).sum();
                    assert!(
                        (jt - w[k]).abs() <= 1e-9 * w.norm().max(1e-3),
                        "{name} {limits:?} t = {}: J1^T tau {jt} against the wrench {}",
                        s.t,
                        w[k]
                    );
                }
                for i in 0..4 {
                    assert!(
                        u[i].abs() <= limits[i] * (1.0 + 1e-9),
                        "{name} {limits:?} t = {}: tau{} = {}",
                        s.t,
                        i + 1,
                        u[i]
                    );
                    top = top.max(u[i].abs() / limits[i]);
                }
            }
            assert!(top > 0.97, "{name} {limits:?}: the torques never come near their limits ({top})");
            let (tf, th) = (free.summary.duration, held.summary.duration);
            assert!(th > 1.05 * tf, "{name} {limits:?}: {th} s with torque limits, {tf} s without");
        }
    }
}

/// Where the torques do not bind (the `paper` robot's 15 N m at the default limits), the plan
/// with them lasts as long as the one without (to a period: the cells are cut finer).
#[test]
fn torque_limits_that_do_not_bind_cost_nothing() {
    let robot = Arc::new(Robot::builtin("paper").unwrap());
    let demo = parakin::trajectory::demo_path();
    for text in
        [circle(0.5, 0.5, 0.1).replace(FAST, "speed = 0.2\naccel = 2.0\n"), cam_run(3).replace(FAST, "")]
    {
        let free = plan(&text, &robot, false, 0.0).unwrap().summary.duration;
        let held = plan(&text, &robot, true, 0.0).unwrap().summary.duration;
        assert!((held - free).abs() <= 0.002, "{held} s against {free} s");
    }
    let opts = PlanOptions { robot: Some(robot.clone()), torques: true, ..PlanOptions::of(&demo, 0.002) };
    let held = Plan::with_options(&demo, opts).unwrap().summary.duration;
    let free = Plan::new(&demo, 0.002).unwrap().summary.duration;
    assert!((held - free).abs() <= 0.002, "demo: {held} s against {free} s");
}

/// The caps hold inside: at random poses, directions and curvatures, every (v, a) with
/// v <= speed and |a| <= accel_at(v) has an optimal split within the limits. And without
/// friction they are tight along a line: at a = 0, 2 % above `speed` no split is within them
/// (with friction, |n.B| v^2 + |n.F| v bounds a sum whose terms may have opposite signs).
#[test]
fn torque_caps_hold_inside_and_are_tight() {
    for friction in [true, false] {
        caps_inside_and_tight(friction);
    }
}

fn caps_inside_and_tight(friction: bool) {
    let mut rng = Rng(11);
    let robot = robot([1.5, 0.75, 1.5, 1.2]);
    let robot = if friction {
        robot
    } else {
        Arc::new(Robot::from_toml_str(&robot.to_toml().replace("friction = 0.02", "friction = 0.0")).unwrap())
    };
    let d = Dynamics::new(robot.clone());
    let limits: Vec<f64> = robot.legs().iter().map(|l| l.dynamics.torque_limit).collect();
    let within = |u: &[f64], scale: f64| u.iter().zip(&limits).all(|(x, l)| x.abs() <= l * scale);
    let mut tight = 0;
    for case in 0..300 {
        let pose = common::random_pose(&robot, &mut rng, 0.12, 20.0);
        let h = rng.uniform(0.0, std::f64::consts::TAU);
        let (t, n) = (Pose::new(h.cos(), h.sin(), 0.0), Pose::new(-h.sin(), h.cos(), 0.0));
        let kappa = if case % 3 == 0 { 0.0 } else { rng.uniform(-40.0, 40.0) };
        let ws = n * kappa;
        let caps = d.torque_caps(&pose, &t, &[ws], 0.0).unwrap().unwrap();
        assert!(caps.speed > 0.0 && caps.accel > 0.0);
        for _ in 0..20 {
            let v = rng.uniform(0.0, caps.speed.min(5.0));
            let a = rng.uniform(-1.0, 1.0) * caps.accel_at(v);
            let state = State { pose, velocity: t * v };
            let acc = t * a + ws * (v * v);
            let u = d.inverse(&state, &acc, Distribution::Optimal).unwrap();
            assert!(within(&u, 1.0 + 1e-9), "case {case}: v {v} a {a}: {u:?} against {limits:?}");
        }
        if kappa == 0.0 && caps.speed.is_finite() && !friction {
            let v = 1.02 * caps.speed;
            let u =
                d.inverse(&State { pose, velocity: t * v }, &Pose::zeros(), Distribution::Optimal).unwrap();
            assert!(
                !within(&u, 1.0 + 1e-9),
                "case {case}: 2 % above the cap {} still within: {u:?}",
                caps.speed
            );
            tight += 1;
        }
    }
    assert!(friction || tight > 50, "{tight}");
}

/// The backlash-free distribution: at rest its torques are the null-space direction with the
/// signs (drive 1 positive) and the least one exactly `torque_min`; moving, every
/// sign(z_i) u_i >= torque_min while the limits allow, and J1^T u is the wrench.
#[test]
fn backlash_free_split_keeps_the_signs_and_the_least_preload() {
    let robot = robot([1.5; 4]);
    let d = Dynamics::new(robot.clone());
    let mut rng = Rng(5);
    for _ in 0..100 {
        let pose = common::random_pose(&robot, &mut rng, 0.15, 20.0);
        let rest = State { pose, velocity: Pose::zeros() };
        let t0 = rng.uniform(0.05, 0.3);
        let u = d.inverse(&rest, &Pose::zeros(), Distribution::BacklashFree(t0)).unwrap();
        let z = d.preload_direction(&pose).unwrap();
        assert!(z[0] > 0.0);
        let least = (0..4).map(|i| z[i].signum() * u[i]).fold(f64::INFINITY, f64::min);
        assert!((least - t0).abs() < 1e-9, "{u:?} least {least} against {t0}");
        // on the paper robot the signs alternate
        assert!(u[0] > 0.0 && u[1] < 0.0 && u[2] > 0.0 && u[3] < 0.0, "{u:?}");
        // the largest preload at rest: with it the weakest drive is at its limit
        let top = d.largest_preload(&pose).unwrap();
        let u = d.inverse(&rest, &Pose::zeros(), Distribution::BacklashFree(top)).unwrap();
        let peak = u.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!((peak - 1.5).abs() < 1e-9, "at the largest preload {top}: {u:?}");
        assert!(d.planned_preload(&pose).unwrap() <= top);
    }
}

/// A path with a preload it allows: every |tau_i| >= torque_min, the signs those of the first
/// sample throughout (stops included), within the limits. A preload it does not allow: an
/// error naming the place and the largest there, and `largest_preload` gives what the whole
/// path allows, which plans.
#[test]
fn preloaded_plans_keep_torque_min_with_constant_signs_or_say_how_much_is_possible() {
    let robot = robot([1.5; 4]);
    for text in [circle(0.5, 0.5, 0.1), cam_run(4), bspline()] {
        let plan = plan(&text, &robot, true, 0.3).unwrap();
        let mut torques = PlanTorques::new(robot.clone(), 0.3);
        let mut signs: Option<Vec<f64>> = None;
        for s in plan.samples() {
            let u = torques.at(&s).unwrap().to_vec();
            let now: Vec<f64> = u.iter().map(|x| x.signum()).collect();
            assert!(
                u.iter().all(|x| x.abs() >= 0.3 * (1.0 - 1e-9) && x.abs() <= 1.5 * (1.0 + 1e-9)),
                "t = {}: {u:?}",
                s.t
            );
            assert_eq!(signs.get_or_insert(now.clone()), &now, "t = {}: the signs changed", s.t);
        }
        let mut path = PathSpec::from_toml_str(&text).unwrap();
        let opts = PlanOptions { robot: Some(robot.clone()), torques: true, ..PlanOptions::of(&path, 0.001) };
        let (best, _) = largest_preload(path.segments.iter().cloned().map(Ok), opts.clone()).unwrap();
        assert!(best > 0.3 && best < 1.5, "{best}");
        path.limits.torque_min = best * 1.05;
        let opts = PlanOptions { limits: path.limits, ..opts };
        match Plan::with_options(&path, opts.clone()) {
            Err(Error::Plan(PlanError::Refused {
                why: Refusal::Torques { largest_preload, torque_min, .. },
                ..
            })) => {
                assert!(largest_preload < torque_min && largest_preload >= best * (1.0 - 1e-9));
            }
            other => {
                panic!("torque_min {} beyond {best}: {:?}", best * 1.05, other.map(|p| p.summary.duration))
            }
        }
        path.limits.torque_min = best * 0.98;
        Plan::with_options(&path, PlanOptions { limits: path.limits, ..opts }).unwrap();
    }
}

/// Where the orientation turns (along a line, and in place: a segment of no length), the
/// torques stay within their limits too; a robot of five drives is refused (its split moves
/// along one null-space direction only, short of the zonotope).
#[test]
fn turning_motions_keep_the_limits_and_five_drives_are_refused() {
    let robot = robot([1.5; 4]);
    let turning = format!(
        "start = [0.5, 0.5, 0.0]\n[limits]\n{FAST}\n\
         [[segment]]\nkind = \"line\"\nto = [0.52, 0.52]\npsi_end = -0.3\n\
         [[segment]]\nkind = \"line\"\nto = [0.52, 0.52]\npsi_end = 0.4\n\
         [[segment]]\nkind = \"line\"\nto = [0.5, 0.5]\npsi_end = 0.0\n"
    );
    for torque_min in [0.0, 0.2] {
        let plan = plan(&turning, &robot, true, torque_min).unwrap();
        let mut torques = PlanTorques::new(robot.clone(), torque_min);
        let mut top: f64 = 0.0;
        for s in plan.samples() {
            let u = torques.at(&s).unwrap_or_else(|e| panic!("torque_min {torque_min}: {e}")).to_vec();
            top = top.max(u.iter().fold(0.0, |m: f64, x| m.max(x.abs())));
        }
        assert!(top > 1.4, "torque_min {torque_min}: the limits bind ({top})");
    }
    let ring5 = Arc::new(Robot::builtin("ring5").unwrap());
    match plan(&circle(0.5, 0.5, 0.05), &ring5, true, 0.0) {
        Err(Error::Plan(PlanError::Refused { why: Refusal::TorquesNeedRobot { legs: Some(5) }, .. })) => {}
        other => panic!("{:?}", other.map(|p| p.summary.duration)),
    }
}
