//! The sample robots shared by tests, examples and benchmarks (Pinocchio's `sample-models`).

use super::robot::{Elbow, Leg, LegDynamics, PlatformDynamics, Robot};
use crate::math::{Pose, Real, Vector2};
#[allow(unused_imports)]
use crate::prelude::*;

fn leg(base: [Real; 2], platform: [Real; 2], l1: Real, l2: Real, elbow: Real) -> Leg {
    let elbow = if elbow < 0.0 { Elbow::Right } else { Elbow::Left };
    Leg {
        base: Vector2::from(base),
        platform: Vector2::from(platform),
        proximal: l1,
        distal: l2,
        elbow,
        encoder_offset: 0.0,
        dynamics: LegDynamics { proximal_com: 0.5 * l1, distal_com: 0.5 * l2, ..LegDynamics::default() },
    }
}

fn paper_legs() -> Vec<Leg> {
    vec![
        leg([0.0, 0.0], [-0.1, -0.1], 0.45, 0.45, 1.0),
        leg([1.0, 0.0], [0.1, -0.1], 0.45, 0.45, 1.0),
        leg([1.0, 1.0], [0.1, 0.1], 0.45, 0.45, 1.0),
        leg([0.0, 1.0], [-0.1, 0.1], 0.45, 0.45, 1.0),
    ]
}

/// The built-in `paper` robot of docs/formats.md#the-built-in-robots: a 1 m square frame, drives at the corners, a 0.2 m square
/// platform, arms of 0.45 m, home at the centre.
#[must_use]
pub fn paper() -> Robot {
    Robot::new("paper", Vector2::zeros(), paper_legs(), PlatformDynamics::default(), Pose::new(0.5, 0.5, 0.0))
        .expect("the built-in paper robot is valid")
}

/// The `paper` robot with leg 4 removed: the non-redundant 3-RRR counterpart (n = 3).
#[must_use]
pub fn paper3() -> Robot {
    let mut legs = paper_legs();
    legs.truncate(3);
    Robot::new("paper3", Vector2::zeros(), legs, PlatformDynamics::default(), Pose::new(0.5, 0.5, 0.0))
        .expect("the built-in paper3 robot is valid")
}

/// `n` legs (3 to 8) evenly spaced: bases on a circle of radius 0.55 m about (0.5, 0.5), platform
/// joints on a circle of radius 0.1 m, arms of 0.3 m, all elbows +1, home at the centre.
#[must_use]
pub fn ring(n: usize) -> Robot {
    let legs = (0..n)
        .map(|i| {
            let a = core::f64::consts::TAU * i as Real / n as Real + 0.25 * core::f64::consts::PI;
            let (s, c) = a.sin_cos();
            leg([0.5 + 0.55 * c, 0.5 + 0.55 * s], [0.1 * c, 0.1 * s], 0.3, 0.3, 1.0)
        })
        .collect();
    Robot::new(
        format!("ring{n}"),
        Vector2::zeros(),
        legs,
        PlatformDynamics::default(),
        Pose::new(0.5, 0.5, 0.0),
    )
    .expect("the ring sample robots are valid")
}

/// A smooth test motion shared by tests, benchmarks and the demo: a circle of radius `radius` \[m\]
/// through the home position, traversed at `rate` \[rad/s\] (so at speed radius x rate), with the
/// orientation following a slow sine trend psi = home_psi + 0.2 sin(0.7 t). Returns the pose, its
/// velocity and its acceleration at time `t` \[s\].
#[must_use]
pub fn circle_motion(robot: &Robot, radius: Real, rate: Real, t: Real) -> (Pose, Pose, Pose) {
    let h = robot.home();
    let (s, c) = (rate * t).sin_cos();
    let (amp, w) = (0.2, 0.7);
    let (sp, cp) = (w * t).sin_cos();
    let x = Pose::new(h.x + radius * (c - 1.0), h.y + radius * s, h.z + amp * sp);
    let v = Pose::new(-radius * rate * s, radius * rate * c, amp * w * cp);
    let a = Pose::new(-radius * rate * rate * c, -radius * rate * rate * s, -amp * w * w * sp);
    (x, v, a)
}

impl Robot {
    /// A built-in robot by name: `paper` (docs/formats.md#the-built-in-robots), `paper3` (the paper's robot without leg 4, the
    /// non-redundant counterpart), or `ring3` .. `ring8` (n legs evenly spaced on a circle, for
    /// studies of how cost grows with n). `None` for other names.
    #[must_use]
    pub fn builtin(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(paper()),
            "paper3" => Some(paper3()),
            _ => {
                let n: usize = name.strip_prefix("ring")?.parse().ok()?;
                (3..=8).contains(&n).then(|| ring(n))
            }
        }
    }

    /// Names accepted by [`Robot::builtin`].
    pub const BUILTIN_NAMES: &'static [&'static str] =
        &["paper", "paper3", "ring3", "ring4", "ring5", "ring6", "ring7", "ring8"];
}
