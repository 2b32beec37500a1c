//! The plant's drive backlash: a dead zone of `backlash` rad (robot file, per leg) between each
//! motor and its arm.
//!
//! The motor turns by delta against its arm within |delta| <= b / 2. In contact (|delta| = b/2)
//! and pushing into it, the motor's torque reaches the arm; a torque of the other sign lets the
//! motor leave the contact and cross the gap alone, under delta'' = u / J_r (J_r the rotor
//! inertia; the arm's own acceleration meanwhile is left out of the gap's kinematics), the arm
//! receiving no torque until the motor meets the other side (an inelastic contact: delta' = 0).
//! The rotor inertia stays in the arm's dynamics (eq. 2) throughout, and the encoders read the
//! arms. A run starts with every motor in the middle of its gap. A drive whose torque keeps its
//! sign crosses its gap once at the start and never again: what a backlash-free split of the
//! redundant drive's torques (`Distribution::BacklashFree`) is for.

use crate::math::Real;
use crate::model::Robot;

/// The gaps of a plant's drives, stepped with the motors' torques.
#[derive(Debug, Clone)]
pub(crate) struct Backlash {
    /// Per drive: b / 2 \[rad\], J_r \[kg m^2\], delta \[rad\], delta' \[rad/s\], in contact.
    gaps: Vec<Gap>,
    /// Per drive, how many times its motor left a contact to cross the gap.
    crossings: Vec<u64>,
}

#[derive(Debug, Clone, Copy)]
struct Gap {
    half: Real,
    rotor: Real,
    delta: Real,
    rate: Real,
    touching: bool,
}

impl Backlash {
    /// The gaps of `plant`'s drives, or `None` where no drive has backlash.
    pub(crate) fn of(plant: &Robot) -> Option<Self> {
        plant.legs().iter().any(|l| l.dynamics.backlash > 0.0).then(|| Self {
            gaps: plant
                .legs()
                .iter()
                .map(|l| Gap {
                    half: 0.5 * l.dynamics.backlash,
                    rotor: l.dynamics.rotor_inertia,
                    delta: 0.0,
                    rate: 0.0,
                    touching: l.dynamics.backlash <= 0.0,
                })
                .collect(),
            crossings: vec![0; plant.n_legs()],
        })
    }

    /// Over a step of `h` s with the motors' torques `u`: the torques the arms receive, into
    /// `arm`. Allocates nothing.
    pub(crate) fn step(&mut self, u: &[Real], h: Real, arm: &mut [Real]) {
        for (i, g) in self.gaps.iter_mut().enumerate() {
            if g.half <= 0.0 {
                arm[i] = u[i];
                continue;
            }
            let side = g.delta.signum();
            let pushing = g.touching && (u[i] == 0.0 || u[i].signum() == side);
            if pushing {
                arm[i] = u[i];
                g.rate = 0.0;
                continue;
            }
            if g.touching {
                g.touching = false;
                self.crossings[i] += 1;
            }
            arm[i] = 0.0;
            if g.rotor <= 0.0 {
                // no rotor inertia: the motor crosses at once
                g.delta = g.half * u[i].signum();
                g.touching = true;
                arm[i] = u[i];
                continue;
            }
            g.rate += u[i] / g.rotor * h;
            g.delta += g.rate * h;
            if g.delta.abs() >= g.half {
                g.delta = g.half * g.delta.signum();
                g.rate = 0.0;
                g.touching = true;
            }
        }
    }

    /// Per drive, how many times its motor left a contact to cross its gap (the first crossing,
    /// from the middle where a run starts, not counted).
    pub(crate) fn crossings(&self) -> &[u64] {
        &self.crossings
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// From the middle of its gap under a constant torque u, a motor of rotor inertia J meets
    /// the contact after sqrt(2 (b/2) J / u) (delta'' = u / J), the arm unpowered until then and
    /// powered after; a torque of the other sign crosses the whole gap b in sqrt(2 b J / u), and
    /// counts one crossing.
    #[test]
    fn a_gap_is_crossed_in_the_time_its_rotor_takes() {
        let text = Robot::builtin("paper")
            .unwrap()
            .to_toml()
            .replace("torque_limit = 15.0", "torque_limit = 15.0\nbacklash = 0.01");
        let robot = Robot::from_toml_str(&text).unwrap();
        let mut b = Backlash::of(&robot).unwrap();
        let (h, u) = (1e-6, 0.5);
        let j = robot.legs()[0].dynamics.rotor_inertia;
        let mut arm = [0.0; 4];
        let mut until = |b: &mut Backlash, torque: f64| {
            let mut t = 0.0;
            loop {
                b.step(&[torque; 4], h, &mut arm);
                if arm[0] != 0.0 {
                    return t;
                }
                t += h;
                assert!(t < 1.0);
            }
        };
        let first = until(&mut b, u);
        let expected = (2.0 * 0.005 * j / u).sqrt();
        assert!((first - expected).abs() < 2e-5, "{first} s against {expected} s");
        assert_eq!(b.crossings(), &[0; 4]);
        let back = until(&mut b, -u);
        let expected = (2.0 * 0.01 * j / u).sqrt();
        assert!((back - expected).abs() < 2e-5, "{back} s against {expected} s");
        assert_eq!(b.crossings(), &[1; 4]);
        assert_eq!(arm, [-u; 4]);
    }
}
