//! The gauge: the seven parameters that drive angles cannot see, kept at their nominal values,
//! and the frame that puts another robot in the nominal one's gauge.

#[allow(unused_imports)]
use crate::prelude::*;

use super::parameters::KEYS;
use super::*;

/// One free parameter of the gauge-fixed identification.
#[derive(Debug, Clone, PartialEq)]
pub struct FreeParameter {
    /// Its name, `legI.KEY[.x|.y]`.
    pub name: String,
    /// Its leg, from 1.
    pub leg: usize,
    /// Its robot-file key.
    pub key: &'static str,
    /// Its component, for a point.
    pub component: Option<&'static str>,
    /// How it moves θ: (index, coefficient) pairs (two for a point on a fixed direction).
    pub(super) entries: Vec<(usize, Real)>,
    /// The entry of θ that is reported as its value, and that entry's coefficient.
    pub(super) reported: (usize, Real),
}

/// The gauge: which parameters are identified and which are kept at their nominal values.
#[derive(Debug, Clone, PartialEq)]
pub struct Gauge {
    /// The identified parameters, in leg order.
    pub free: Vec<FreeParameter>,
    /// The names of the parameters kept at their nominal values.
    pub fixed: Vec<String>,
}

impl Gauge {
    /// The gauge of the module's documentation for `robot`: leg 1's base and platform points,
    /// the directions from them to leg 2's, and leg 1's proximal length kept.
    pub fn of(robot: &Robot) -> Result<Self> {
        let legs = robot.legs();
        let mut free = Vec::new();
        let mut fixed = Vec::new();
        let single = |index: usize| {
            let (key, component) = KEYS[index % PER_LEG];
            FreeParameter {
                name: parameter_name(index),
                leg: index / PER_LEG + 1,
                key,
                component,
                entries: vec![(index, 1.0)],
                reported: (index, 1.0),
            }
        };
        for index in 0..4 {
            fixed.push(parameter_name(index));
        }
        fixed.push(parameter_name(4));
        free.push(single(5));
        free.push(single(6));
        // leg 2's base and platform points, on the lines from leg 1's through them
        for (offset, from, to) in [(0, legs[0].base, legs[1].base), (2, legs[0].platform, legs[1].platform)] {
            let d = to - from;
            let length = d.norm();
            if length <= 1e-9 {
                let point = if offset == 0 { "base" } else { "platform" };
                return Err(Error::Calibration(CalibrationError::SameGaugePoint { point }));
            }
            let d = d / length;
            let (along, across) = if d.x.abs() >= d.y.abs() { (0, 1) } else { (1, 0) };
            let index = PER_LEG + offset;
            let (key, _) = KEYS[offset];
            let component = KEYS[offset + along].1;
            free.push(FreeParameter {
                name: parameter_name(index + along),
                leg: 2,
                key,
                component,
                entries: vec![(index, d.x), (index + 1, d.y)],
                reported: (index + along, d[along]),
            });
            // the other component is fixed where the direction runs along an axis; otherwise it
            // follows the line, and the gauge fixes the direction itself
            fixed.push(if d[across] == 0.0 {
                parameter_name(index + across)
            } else {
                format!("leg2.{key} (on the line from leg1.{key} to its nominal place)")
            });
        }
        for k in 4..PER_LEG {
            free.push(single(PER_LEG + k));
        }
        for index in 2 * PER_LEG..PER_LEG * legs.len() {
            free.push(single(index));
        }
        // leg order in the report: sort the free parameters by their reported index
        free.sort_by_key(|f| f.reported.0);
        Ok(Self { free, fixed })
    }

    /// θ = θ0 + G p.
    pub(super) fn theta(&self, theta0: &[Real], p: &[Real]) -> Vec<Real> {
        let mut theta = theta0.to_vec();
        for (f, v) in self.free.iter().zip(p) {
            for &(i, c) in &f.entries {
                theta[i] += c * v;
            }
        }
        theta
    }

    /// Per leg, the (free parameter, entry within the leg, coefficient) triples of G.
    pub(super) fn per_leg(&self, legs: usize) -> Vec<Vec<(usize, usize, Real)>> {
        let mut out = vec![Vec::new(); legs];
        for (k, f) in self.free.iter().enumerate() {
            for &(i, c) in &f.entries {
                if c != 0.0 {
                    out[i / PER_LEG].push((k, i % PER_LEG, c));
                }
            }
        }
        out
    }
}

/// The similarity that expresses a robot in the gauge of another: where drive angles alone put
/// the frames. A calibration from drive angles identifies the true robot *as seen in the gauge*:
/// the base frame placed by leg 1's base point and the direction to leg 2's, the platform frame
/// by leg 1's platform point and the direction to leg 2's, the scale by leg 1's proximal length,
/// all at the nominal values. [`GaugeFrame::robot`] is the true robot so expressed (what a
/// perfect calibration returns) and [`GaugeFrame::pose`] a true pose so expressed (what the
/// calibrated robot's direct kinematics returns).
///
/// With s = l1_1,nom / l1_1, α the turn from the true direction A_1 -> A_2 to the nominal one and
/// β the same for the platform points: A_j' = s Rot(α) (A_j - A_1) + A_1,nom,
/// b_j' = s Rot(β) (b_j - b_1) + b_1,nom, lengths scaled by s, offsets o_j' = o_j - α, and a
/// pose (E, psi) becomes psi' = psi + α - β, E' = s Rot(α) (E + Rot(psi) b_1 - A_1) + A_1,nom -
/// Rot(psi') b_1,nom. Every reading is unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaugeFrame {
    /// s.
    pub scale: Real,
    /// α \[rad\].
    pub alpha: Real,
    /// β \[rad\].
    pub beta: Real,
    a1: Vector2<Real>,
    b1: Vector2<Real>,
    a1_nominal: Vector2<Real>,
    b1_nominal: Vector2<Real>,
}

pub(super) fn angle(v: &Vector2<Real>) -> Real {
    v.y.atan2(v.x)
}

impl GaugeFrame {
    /// The frame that puts `truth` in `nominal`'s gauge.
    #[must_use]
    pub fn of(nominal: &Robot, truth: &Robot) -> Self {
        let (n, t) = (nominal.legs(), truth.legs());
        Self {
            scale: n[0].proximal / t[0].proximal,
            alpha: wrap_angle(angle(&(n[1].base - n[0].base)) - angle(&(t[1].base - t[0].base))),
            beta: wrap_angle(
                angle(&(n[1].platform - n[0].platform)) - angle(&(t[1].platform - t[0].platform)),
            ),
            a1: t[0].base,
            b1: t[0].platform,
            a1_nominal: n[0].base,
            b1_nominal: n[0].platform,
        }
    }

    /// A pose of the true robot, expressed in the gauge.
    #[must_use]
    pub fn pose(&self, pose: &Pose) -> Pose {
        let (sa, ca) = self.alpha.sin_cos();
        let (s, c) = pose.z.sin_cos();
        let psi = pose.z + self.alpha - self.beta;
        let (s2, c2) = psi.sin_cos();
        let c1 = pose.xy() + rotate(c, s, &self.b1) - self.a1;
        let e = rotate(ca, sa, &c1) * self.scale + self.a1_nominal - rotate(c2, s2, &self.b1_nominal);
        Pose::new(e.x, e.y, psi)
    }

    /// The true robot expressed in the gauge (its name and dynamics kept).
    pub fn robot(&self, truth: &Robot) -> Result<Robot> {
        let (sa, ca) = self.alpha.sin_cos();
        let (sb, cb) = self.beta.sin_cos();
        let legs = truth
            .legs()
            .iter()
            .map(|l| {
                let mut l = *l;
                l.base = rotate(ca, sa, &(l.base - self.a1)) * self.scale + self.a1_nominal;
                l.platform = rotate(cb, sb, &(l.platform - self.b1)) * self.scale + self.b1_nominal;
                l.proximal *= self.scale;
                l.distal *= self.scale;
                l.encoder_offset -= self.alpha;
                l
            })
            .collect();
        Robot::new(truth.name(), truth.gravity(), legs, *truth.platform(), self.pose(&truth.home()))
    }
}
