//! Helpers shared by the integration tests: a seeded generator, random robots and poses.
#![allow(dead_code)]

use parakin::kinematics::{conditioning, inverse_kinematics};
use parakin::model::{Leg, LegDynamics, PlatformDynamics};
use parakin::nalgebra::Vector2;
use parakin::{Pose, Robot};

/// SplitMix64: small, seeded, good enough for test sampling.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform(1e-300, 1.0);
        let u2 = self.uniform(0.0, 1.0);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A random pose of `robot` near its home, reachable, and with condition number below `max_cond`.
pub fn random_pose(robot: &Robot, rng: &mut Rng, spread: f64, max_cond: f64) -> Pose {
    loop {
        let h = robot.home();
        let x = Pose::new(
            h.x + rng.uniform(-spread, spread),
            h.y + rng.uniform(-spread, spread),
            h.z + rng.uniform(-0.5, 0.5),
        );
        if let Ok(c) = conditioning(robot, &x)
            && c.condition_number < max_cond
            && c.leg_sine.iter().all(|s| *s > 0.05)
        {
            return x;
        }
    }
}

/// A random valid robot with `n` legs: bases roughly on a circle, random arm lengths and elbows.
pub fn random_robot(n: usize, rng: &mut Rng) -> Robot {
    loop {
        let radius = rng.uniform(0.4, 0.7);
        let legs: Vec<Leg> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * (i as f64 + rng.uniform(-0.2, 0.2)) / n as f64;
                let pa = a + rng.uniform(-0.3, 0.3);
                let rp = rng.uniform(0.05, 0.15);
                let l1 = rng.uniform(0.25, 0.45);
                let l2 = rng.uniform(0.25, 0.45);
                Leg {
                    base: Vector2::new(0.5 + radius * a.cos(), 0.5 + radius * a.sin()),
                    platform: Vector2::new(rp * pa.cos(), rp * pa.sin()),
                    proximal: l1,
                    distal: l2,
                    elbow: if rng.next_u64().is_multiple_of(2) {
                        parakin::model::Elbow::Left
                    } else {
                        parakin::model::Elbow::Right
                    },
                    encoder_offset: 0.0,
                    dynamics: LegDynamics::default(),
                }
            })
            .collect();
        let home = Pose::new(0.5, 0.5, 0.0);
        if let Ok(robot) =
            Robot::new(format!("random{n}"), Vector2::zeros(), legs, PlatformDynamics::default(), home)
            && conditioning(&robot, &home)
                .is_ok_and(|c| c.condition_number < 50.0 && c.leg_sine.iter().all(|s| *s > 0.1))
        {
            return robot;
        }
    }
}

/// |f(Z, q1)| (eq. 16) at the inverse kinematics of `x`.
pub fn closure_residual(robot: &Robot, x: &Pose) -> f64 {
    let ik = inverse_kinematics(robot, x).unwrap();
    let mut z = vec![x.x, x.y, x.z];
    z.extend(ik.q2());
    parakin::kinematics::loop_closure(robot, &z, &ik.q1()).unwrap().norm()
}

/// The shared smooth test motion (see `parakin::model::samples::circle_motion`).
pub fn circle(robot: &Robot, r: f64, w: f64, t: f64) -> (Pose, Pose, Pose) {
    parakin::model::samples::circle_motion(robot, r, w, t)
}

/// Number of property-test cases: `default`, or `PROPTEST_CASES` from the environment (raise it
/// from the command line for a longer stress run).
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// The kinds of a random path-file segment ([`random_segment`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentKind {
    Line,
    /// An arc from the start about a centre within `spread` of it.
    Arc {
        spread: f64,
    },
    Bezier,
    /// With a random smoothing (0 or 1e-4) if `smoothing`, else interpolating.
    Bspline {
        smoothing: bool,
    },
    Spiral,
}

/// The TOML keys of one random segment of `kind` from `at` towards `at + d` (a path file's
/// `[[segment]]` body, without its psi and speed), shared by the planner's random-path tests.
pub fn random_segment(rng: &mut Rng, at: Vector2<f64>, d: Vector2<f64>, kind: SegmentKind) -> String {
    let v = Vector2::new;
    let to = at + d;
    match kind {
        SegmentKind::Line => format!("kind = \"line\"\nto = [{}, {}]\n", to.x, to.y),
        SegmentKind::Arc { spread } => {
            let c = at + v(rng.uniform(-spread, spread), rng.uniform(-spread, spread));
            let r = (at - c).norm();
            let a = rng.uniform(0.0, std::f64::consts::TAU);
            let end = c + v(a.cos(), a.sin()) * r;
            format!(
                "kind = \"arc\"\ncenter = [{}, {}]\nto = [{}, {}]\nccw = {}\n",
                c.x,
                c.y,
                end.x,
                end.y,
                rng.next_u64().is_multiple_of(2)
            )
        }
        SegmentKind::Bezier => format!(
            "kind = \"bezier\"\ncontrols = [[{}, {}], [{}, {}], [{}, {}]]\n",
            at.x + d.y,
            at.y - d.x,
            to.x - d.y,
            to.y + d.x,
            to.x,
            to.y
        ),
        SegmentKind::Bspline { smoothing } => {
            let m = at + d * 0.5 + v(-d.y, d.x) * 0.3;
            let mut s = format!("kind = \"bspline\"\npoints = [[{}, {}], [{}, {}]]\n", m.x, m.y, to.x, to.y);
            if smoothing {
                s += &format!("smoothing = {}\n", if rng.next_u64().is_multiple_of(2) { 0.0 } else { 1e-4 });
            }
            s
        }
        SegmentKind::Spiral => {
            let c = at + v(0.02, 0.0);
            format!(
                "kind = \"spiral\"\ncenter = [{}, {}]\nturns = {}\nend_radius = {}\n",
                c.x,
                c.y,
                rng.uniform(0.2, 1.5),
                rng.uniform(0.01, 0.05)
            )
        }
    }
}
