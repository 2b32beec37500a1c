//! Path controllers of the redundant robot: PD in drive space, computed torque on a
//! direct-kinematics estimate (with the torque distributions of the redundant drive), and the
//! saturation at the drives' torque limits.
//!
//! Each controller is a cyclic state machine like the estimators: built once (all its state
//! allocated there), [`Control::reset`] at the start of a run, then [`Control::step`] once per
//! control period with the measurement and the desired motion, writing the torques. The steps
//! allocate nothing (`tests/no_alloc.rs`), so `parakin simulate`, `parakin rt` and a user's own
//! real-time loop share this one implementation:
//!
//! ```
//! use std::sync::Arc;
//! use parakin::{Pose, Robot};
//! use parakin::control::{Control, ControlInput, Desired, Pd, Saturation};
//! use parakin::kinematics::inverse_kinematics;
//!
//! let robot = Arc::new(Robot::builtin("paper").expect("built in"));
//! let mut pd = Pd::new(robot.clone(), 150.0, 6.0);
//! let mut limits = Saturation::new(&robot);
//! let target = Pose::new(0.51, 0.5, 0.0);
//! let q = inverse_kinematics(&robot, &robot.home())?.q1();
//! let dq = vec![0.0; robot.n_legs()];
//! let mut u = vec![0.0; robot.n_legs()];
//! pd.reset();
//! let input = ControlInput { desired: Desired::at(target), q: &q, dq: &dq, estimate: robot.home() };
//! pd.step(&input, &mut u)?;
//! limits.apply(&mut u);
//! assert!(u.iter().any(|t| t.abs() > 0.0));
//! # Ok::<(), parakin::Error>(())
//! ```

use crate::error::{InputError, KinematicsError};
use std::sync::Arc;

use nalgebra::Vector3;

use crate::dynamics::{Distribution, Dynamics, State};
use crate::error::{Error, Result};
use crate::kinematics::{PinvError, jacobian, leg_ik, leg_rate, pose_velocity, pose_velocity_seen};
use crate::math::{Pose, Real, unwrap_near, wrap_angle};
use crate::model::Robot;

/// The desired motion at one control period: x_d, x_d', x_d''.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Desired {
    /// x_d = (x, y, psi).
    pub pose: Pose,
    /// x_d' \[m/s, rad/s\].
    pub velocity: Pose,
    /// x_d'' \[m/s², rad/s²\].
    pub acceleration: Pose,
}

impl Desired {
    /// Holding `pose` at rest.
    #[must_use]
    pub fn at(pose: Pose) -> Self {
        Self { pose, velocity: Pose::zeros(), acceleration: Pose::zeros() }
    }
}

impl From<&crate::trajectory::TrajectorySample> for Desired {
    fn from(s: &crate::trajectory::TrajectorySample) -> Self {
        Self { pose: s.pose, velocity: s.velocity, acceleration: s.acceleration }
    }
}

/// What a controller sees in one control period.
#[derive(Debug, Clone, Copy)]
pub struct ControlInput<'a> {
    /// The desired motion.
    pub desired: Desired,
    /// Measured drive angles q1M \[rad\] (unwrapped along the run), n values.
    pub q: &'a [Real],
    /// Measured (or differenced) drive velocities q1M' \[rad/s\], n values.
    pub dq: &'a [Real],
    /// The pose estimate x^ of a direct-kinematics method (used by computed torque).
    pub estimate: Pose,
}

/// The common interface of the controllers.
pub trait Control {
    /// A short name: `pd` or `computed-torque`.
    fn name(&self) -> &'static str;
    /// Forgets the run so far (call before the first period).
    fn reset(&mut self);
    /// One control period: writes the drive torques u \[N m\] (n values, not yet saturated). A
    /// period whose input it cannot use (an encoder's NaN) holds the previous period's torques;
    /// [`ComputedTorque`] goes on without a drive it cannot read where three others remain.
    fn step(&mut self, input: &ControlInput<'_>, u: &mut [Real]) -> Result<()>;
    /// Whether the last [`Control::step`] held the previous torques (its input could not be
    /// used). Default: never.
    fn held(&self) -> bool {
        false
    }
}

/// Whether every number of the input is finite; a NaN or infinite measurement (an encoder fault)
/// makes a controller hold its previous torques for that period instead of passing the NaN on to
/// the drives.
fn finite(input: &ControlInput<'_>) -> bool {
    readings_finite(input) && poses_finite(input)
}

/// Whether every drive angle and velocity of the input is finite.
fn readings_finite(input: &ControlInput<'_>) -> bool {
    input.q.iter().chain(input.dq).all(|v| v.is_finite())
}

/// Whether the desired motion and the estimate are finite (what computed torque needs besides
/// the drive velocities).
fn poses_finite(input: &ControlInput<'_>) -> bool {
    [input.desired.pose, input.desired.velocity, input.desired.acceleration, input.estimate]
        .iter()
        .all(|p| p.iter().all(|v| v.is_finite()))
}

/// Whether drive i can be read this period: its angle and velocity both finite (a dead encoder
/// reads NaN, and the velocity differenced from it is not to be trusted either).
fn readable(input: &ControlInput<'_>, i: usize) -> bool {
    input.q.get(i).is_some_and(|v| v.is_finite()) && input.dq.get(i).is_some_and(|v| v.is_finite())
}

fn check_lengths(robot: &Robot, input: &ControlInput<'_>, u: &[Real]) -> Result<()> {
    let n = robot.n_legs();
    for (what, len) in [("q", input.q.len()), ("dq", input.dq.len()), ("u", u.len())] {
        if len != n {
            return Err(Error::Input(InputError::Dimension { what, got: len, legs: n }));
        }
    }
    Ok(())
}

/// PD control in drive space with the model robot: u = Kp (q1d - q1M) + Kd (q1d' - q1M'), where
/// q1d = f1(x_d) (eq. 22, unwrapped along the run) and q1d' = J1(x_d) x_d' (eq. 23).
#[derive(Debug, Clone)]
pub struct Pd {
    robot: Arc<Robot>,
    /// Kp \[N m / rad\].
    pub kp: Real,
    /// Kd \[N m s / rad\].
    pub kd: Real,
    q_desired: Vec<Real>,
    last_u: Vec<Real>,
    started: bool,
    held: bool,
}

impl Pd {
    /// A PD controller for the model `robot`.
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>, kp: Real, kd: Real) -> Self {
        let robot: Arc<Robot> = robot.into();
        let n = robot.n_legs();
        Self { q_desired: vec![0.0; n], last_u: vec![0.0; n], robot, kp, kd, started: false, held: false }
    }
}

impl Control for Pd {
    fn name(&self) -> &'static str {
        "pd"
    }

    fn reset(&mut self) {
        self.started = false;
        self.held = false;
        self.last_u.iter_mut().for_each(|v| *v = 0.0);
    }

    fn held(&self) -> bool {
        self.held
    }

    fn step(&mut self, input: &ControlInput<'_>, u: &mut [Real]) -> Result<()> {
        self.held = false;
        check_lengths(&self.robot, input, u)?;
        // PD servos each drive on its own reading: a drive it cannot read it cannot servo, so
        // the period holds (`estimate` is not a measurement here: a simulation passes the plant's
        // true pose)
        self.held = !finite(input);
        if self.held {
            u.copy_from_slice(&self.last_u);
            return Ok(());
        }
        let d = &input.desired;
        for (i, ((ui, leg), qd_i)) in
            u.iter_mut().zip(self.robot.legs()).zip(self.q_desired.iter_mut()).enumerate()
        {
            let ik = leg_ik(&self.robot, i, &d.pose)?;
            let (qdd, _) = leg_rate(leg, i, &ik, &d.velocity)?;
            let q = input.q.get(i).copied().unwrap_or(0.0);
            let reference = if self.started { *qd_i } else { q };
            let qdes = unwrap_near(ik.q, reference);
            *qd_i = qdes;
            *ui = self.kp * wrap_angle(qdes - q) + self.kd * (qdd - input.dq.get(i).copied().unwrap_or(0.0));
        }
        self.started = true;
        self.last_u.copy_from_slice(u);
        Ok(())
    }
}

/// Computed torque in Cartesian coordinates on the estimate x^ of a direct-kinematics method:
/// x'' = x_d'' + Kd (x_d' - x^') + Kp (x_d - x^) with x^' = J1^+(x^) q1M' (eq. 25), and u from the
/// model's inverse dynamics (eq. 2) with the chosen distribution of the redundant drive.
///
/// A drive that cannot be read (its angle or velocity not finite: a dead encoder) is left out of
/// x^' when at least three drives remain, so with a fault-isolating estimator (`newton-fdi`) the
/// robot goes on along its path on the other drives' readings; the unread drive's motor keeps
/// its share of the torque. A drive the estimator isolated (`isolated:qN`, a stuck or jumping
/// encoder whose reading is finite but wrong) is to be passed the same way, its velocity NaN:
/// `simulate` does (kept in, a stuck encoder's zero velocity pulled the plant 6.3 mm off the path). With fewer drives read, or a non-finite x^, the period holds its
/// torques ([`Control::held`]). So a caller whose estimator did not update x^ from a period with
/// an unread drive (it held its last pose: `newton`, `feedback`, `feedforward` with a dead
/// encoder; [`crate::direct::Status::updated`] false) passes x^ as NaN, and the controller holds
/// instead of servoing on a stale pose (`simulate` does).
#[derive(Debug, Clone)]
pub struct ComputedTorque {
    dynamics: Dynamics,
    /// Kp \[1/s²\].
    pub kp: Real,
    /// Kd \[1/s\].
    pub kd: Real,
    /// How the redundant drives share the torque.
    pub distribution: Distribution,
    rows: Vec<Vector3<Real>>,
    last_u: Vec<Real>,
    held: bool,
}

impl ComputedTorque {
    /// A computed-torque controller on the model `robot`.
    #[must_use]
    pub fn new(robot: impl Into<Arc<Robot>>, kp: Real, kd: Real, distribution: Distribution) -> Self {
        let dynamics = Dynamics::new(robot);
        let n = dynamics.robot().n_legs();
        Self {
            dynamics,
            kp,
            kd,
            distribution,
            rows: vec![Vector3::zeros(); n],
            last_u: vec![0.0; n],
            held: false,
        }
    }
}

impl Control for ComputedTorque {
    fn name(&self) -> &'static str {
        "computed-torque"
    }

    fn reset(&mut self) {
        self.held = false;
        self.last_u.iter_mut().for_each(|v| *v = 0.0);
    }

    fn held(&self) -> bool {
        self.held
    }

    fn step(&mut self, input: &ControlInput<'_>, u: &mut [Real]) -> Result<()> {
        self.held = false;
        let robot = self.dynamics.robot();
        check_lengths(robot, input, u)?;
        if !poses_finite(input) {
            self.held = true;
            u.copy_from_slice(&self.last_u);
            return Ok(());
        }
        let d = &input.desired;
        let xh = input.estimate;
        if !readings_finite(input) {
            // A drive that cannot be read (a dead encoder: its angle NaN). The controller needs
            // the drive angles only through x^, which a fault-isolating estimator (newton-fdi)
            // still gives from the other drives; and x^' = J_S^+(x^) q1M_S' (eq. 25 on the rows
            // S of the drives read) exists while three drives remain: the redundant drive's
            // use. The unread drive's motor still works and keeps its share of the torque.
            // Fewer than three drives read, or a singular J_S: the period holds.
            match pose_velocity_seen(robot, &xh, input.dq, |i| readable(input, i)) {
                Ok(xhd) => return self.torques(d, xh, xhd, u),
                Err(_) => {
                    self.held = true;
                    u.copy_from_slice(&self.last_u);
                    return Ok(());
                }
            }
        }
        // x^' = J1^+(x^) q1M' (eq. 25)
        let xhd = match pose_velocity(robot, &xh, input.dq) {
            Ok(v) => v,
            Err(PinvError::Unreachable { leg }) => {
                // the full reason, with the leg's numbers
                leg_ik(robot, leg - 1, &xh)?;
                return Err(Error::Kinematics(KinematicsError::SerialSingular { leg }));
            }
            Err(PinvError::Singular) => {
                // At (or next to) a singularity the normal equations give no velocity; the
                // truncated-SVD pseudo-inverse still does (what this controller used before the
                // allocation-free J1^+; this path allocates, and only here).
                let j = jacobian(robot, &xh)?;
                let v = j
                    .svd(true, true)
                    .solve(&nalgebra::DVector::from_column_slice(input.dq), 1e-12)
                    .map_err(|_| {
                        Error::Kinematics(KinematicsError::SingularSystem {
                            what: "J1 at the estimate",
                            consequence: ": no velocity estimate",
                        })
                    })?;
                Pose::new(v[0], v[1], v[2])
            }
        };
        self.torques(d, xh, xhd, u)
    }
}

impl ComputedTorque {
    /// u from x^ and x^': x'' = x_d'' + Kd (x_d' - x^') + Kp (x_d - x^) and the model's inverse
    /// dynamics (eq. 2) with the chosen distribution.
    fn torques(&mut self, d: &Desired, xh: Pose, xhd: Pose, u: &mut [Real]) -> Result<()> {
        let mut e = d.pose - xh;
        e.z = wrap_angle(e.z);
        let acc = d.acceleration + (d.velocity - xhd) * self.kd + e * self.kp;
        self.dynamics.inverse_into(
            &State { pose: xh, velocity: xhd },
            &acc,
            self.distribution,
            &mut self.rows,
            u,
        )?;
        self.last_u.copy_from_slice(u);
        Ok(())
    }
}

/// The drives' torque limits (`torque_limit` of each leg): clamps and counts the periods each
/// drive was saturated.
#[derive(Debug, Clone, PartialEq)]
pub struct Saturation {
    limits: Vec<Real>,
    counts: Vec<u64>,
}

impl Saturation {
    /// The limits of `robot`'s drives (the plant's, in a simulation).
    #[must_use]
    pub fn new(robot: &Robot) -> Self {
        let limits: Vec<Real> = robot.legs().iter().map(|l| l.dynamics.torque_limit).collect();
        Self { counts: vec![0; limits.len()], limits }
    }

    /// Clamps `u` to the limits; returns whether any drive was saturated. Allocates nothing.
    pub fn apply(&mut self, u: &mut [Real]) -> bool {
        let mut any = false;
        for ((ui, lim), count) in u.iter_mut().zip(&self.limits).zip(self.counts.iter_mut()) {
            if ui.abs() > *lim {
                *ui = ui.clamp(-lim, *lim);
                *count += 1;
                any = true;
            }
        }
        any
    }

    /// Per drive, the periods its torque was saturated so far.
    #[must_use]
    pub fn counts(&self) -> &[u64] {
        &self.counts
    }
}
