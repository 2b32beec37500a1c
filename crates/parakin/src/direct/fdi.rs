//! Fault detection and isolation with the redundant drive.
//!
//! With n > 3 measured drives and three degrees of freedom, the residual e = q1M - q1(x) of
//! eq. (28) at the least-squares pose x is the part of the measurement error that no pose
//! explains (it lies in the left null space of J1, of dimension n - 3). A drive whose measurement
//! is wrong (a jump, a stuck or a drifting encoder) shows up there.
//!
//! **Detection.** Without a fault, each drive's error is bounded by half an encoder count Δ/2 plus
//! the calibration's effect ε_cal, and the residual, a projection of the error, by its norm:
//! ‖e‖₂ <= sqrt(n) (Δ/2 + ε_cal). A calibration tolerance of δ metres (arm lengths, joint
//! positions) moves a drive angle by at most about δ ‖J1_i,xy‖ (the translational part of that
//! drive's row of J1, rad/m). So the threshold is
//! τ = margin · sqrt(n) · (Δ/2 + δ max_i ‖J1_i,xy‖), with Δ = 2π / counts and the margin
//! [`FdiOptions::margin`] (default 2). A residual above τ is a detected fault.
//!
//! **Isolation.** One parity relation (n = 4) detects but cannot tell by its direction which drive
//! is at fault: every single-drive fault moves the residual along the same null vector. The time
//! history can: the pose from the n - 1 other drives (leave-one-out, each a 3-leg robot for n = 4)
//! stays on the robot's path only when the faulty drive is the one left out. The isolated drive is
//! the one whose leave-one-out pose is nearest (position, and rotation times the platform radius)
//! to the prediction from the last fault-free estimate and velocity. From then on the estimate is
//! the pose of the other drives; the drive is readmitted when its residual against that pose stays
//! below τ for [`FdiOptions::recover_samples`] samples.
//!
//! **Ambiguity.** The prediction tells the faulty drive only when the fault is abrupt: its
//! leave-one-out pose is then far nearer the prediction than any other (measured on the paper's
//! robot: 50–100 times nearer for jumps of 0.01–0.05 rad). A slow fault (a drift) crosses τ long
//! after it began, when the estimate and so the prediction already carry part of it, and the
//! n leave-one-out poses are about equally far from the prediction (within a factor 1.6 in the
//! same measurements). The same holds for the stuck-encoder test (a reading frozen while the
//! estimate asks it to move): a drive merely at rest while another drifts passes it, since the
//! estimate carries the drift; so a frozen drive is taken as stuck only if the residual was at
//! most τ/2 when its reading stopped (a stuck encoder freezes while the drives still agree)
//! and two other drives' readings changed since (the robot moved: at rest only a drifting
//! drive's reading changes).
//! Otherwise a drive is isolated only when the runner-up is at least
//! [`ISOLATION_RATIO`] times farther from the prediction than the nearest; otherwise the sample
//! says [`Status::Inconsistent`] with the least-squares pose of all drives, and the test is made
//! again at the next sample. Blaming the wrong drive would give the pose of a robot with the
//! faulty drive in it and a good drive left out, with a status that says the fault was handled.
//!
//! **A stuck encoder, early.** Below τ the residual already tells a frozen reading from a drive
//! at rest: with the drives agreeing when its reading froze (at x_f), the residual vector moves
//! from e(x_f) only by the readings' rounding (at most a count Δ each), the change of the
//! calibration's effect and the drift the residual already had (a healthy robot's residual
//! drifts with the motion), so a frozen reading whose residual has grown by more than
//! τ_Δ = margin · (sqrt(n) · (Δ + δ (max_j ‖J1_j,xy(x) − J1_j,xy(x_f)‖ + max_j ‖J1_j,xy‖ |ψ − ψ_f|)) +
//! drift · samples) while two other drives moved is a fault. The bound is first order in the
//! motion since the freeze, so a drive is judged only within [`STUCK_AGE`] samples,
//! [`STUCK_REACH`] and [`STUCK_TURN`] of it. Which drive is told by the kink a freeze makes: the
//! stuck drive's leave-one-out pose goes on along the motion fitted to the last [`HISTORY`]
//! estimates before the freeze (a parabola: a drive that freezes at its turning point deviates at
//! second order), every other one turns away; the nearest must be [`STUCK_RATIO`] times nearer
//! than the runner-up. Otherwise the sample says [`Status::Inconsistent`]. Above τ the same test
//! decides whether a frozen drive is the culprit (a drive merely held still while another fails
//! has no kink of its own: taking any frozen drive the pose asked to move blamed it in 59 of 248
//! such cases, found by a second reader). Measured on the paper's robot with 16-bit encoders
//! (tests/fdi.rs): 35 of 40 stuck encoders isolated within 20 samples of the freeze (15–362
//! samples with a median of 43 when the test waited for τ), every one flagged within 205; no
//! flag below τ in 36 000 samples of a robot 0.4 mm off its drawing, nor in 1 200 runs with a
//! drive held still on robots up to 0.5 mm and 1 mrad off. A drive isolated as stuck agrees
//! again only once its reading has changed.
//!
//! **A dead encoder** (a reading NaN or infinite, e.g. a cut cable) needs no residual: the drive
//! is isolated at that sample and readmitted as above. Two such drives, or one beside a drive
//! already isolated, hold the estimate (`NonFinite`): n = 4 leaves no redundancy for two faults.
//!
//! A drive with a vanishing component in the parity relation cannot be detected at that pose;
//! away from singular poses the n - 1 remaining drives still determine the pose.

use crate::error::DirectError;
#[allow(unused_imports)]
use crate::prelude::*;

use super::newton::{NewtonOptions, NewtonReduced};
use super::{DirectKinematics, Sample, Status};
use crate::error::{Error, Result};
use crate::kinematics::{jacobian_row, leg_ik};
use crate::math::{Pose, Real, wrap_angle};
use crate::model::Robot;
use alloc::sync::Arc;

/// How much farther from the prediction the second-nearest leave-one-out pose must be than the
/// nearest for the nearest's drive to be isolated (module docs, "Ambiguity").
pub const ISOLATION_RATIO: Real = 4.0;

/// How much farther from the motion predicted at a freeze the second-nearest leave-one-out pose
/// must be than the frozen drive's, for the early stuck test ([`ISOLATION_RATIO`] for a jump):
/// the frozen reading and a residual grown beyond rounding are evidence already.
pub const STUCK_RATIO: Real = 2.0;

/// How far the estimate may have moved in the plane \[m\] since a drive's reading froze for the
/// stuck test to judge it: its bound on the residual's growth is first order in that motion, and
/// the motion fitted before the freeze a good prediction only near it (a drive held still over
/// centimetres of motion raised false alarms; a stuck encoder is found within a few millimetres).
pub const STUCK_REACH: Real = 5e-3;

/// The same for the orientation \[rad\].
pub const STUCK_TURN: Real = 0.02;

/// The same in samples: the residual's drift before the freeze, which the bound lets go on,
/// is a straight line only that far (a slow motion's residual bends over hundreds of samples).
pub const STUCK_AGE: u32 = 40;

/// Estimates in the parabola fitted to the motion a frozen reading is judged against.
pub const HISTORY: usize = 12;

/// Samples a reading must have stayed the same (the first included) before the drive may be
/// taken as stuck.
pub const STUCK_SAMPLES: u32 = 3;

/// Samples in a row in which all drives, an isolated one included, agree before its fault is
/// taken as over: a new disagreement is then a new fault, perhaps another drive's.
pub const AGREED_AGAIN: u32 = 3;

/// What the stuck test found (`FaultTolerant::frozen_drive`).
enum Frozen {
    /// This drive's reading is frozen while the robot moves it: the pose of the others.
    Stuck(usize, Pose),
    /// A frozen reading with a residual grown beyond rounding and calibration, but no drive
    /// stands out.
    Undecided,
}

/// Options of the fault detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdiOptions {
    /// Encoder counts per revolution (the resolution Δ = 2π / counts); 0 for ideal encoders.
    pub counts: u64,
    /// Calibration tolerance δ of lengths and joint positions \[m\].
    pub calibration_tolerance: Real,
    /// Safety factor on the bound \[-\].
    pub margin: Real,
    /// Samples with a small residual before an isolated drive is readmitted.
    pub recover_samples: u32,
    /// Sampling period \[s\] (for the prediction).
    pub ts: Real,
}

impl Default for FdiOptions {
    /// 2^16 counts, 0.5 mm calibration tolerance, margin 2, 50 samples to recover, Ts = 2 ms.
    fn default() -> Self {
        Self { counts: 65536, calibration_tolerance: 5e-4, margin: 2.0, recover_samples: 50, ts: 0.002 }
    }
}

/// What the detector concluded at the last sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdiState {
    /// ‖e‖₂ at the least-squares pose of all drives \[rad\].
    pub residual: Real,
    /// The threshold τ at this pose \[rad\].
    pub threshold: Real,
    /// The drive excluded (0-based), if any.
    pub isolated: Option<usize>,
}

/// Newton's method on all drives with fault detection and isolation (method `newton-fdi`).
#[derive(Debug, Clone)]
pub struct FaultTolerant {
    robot: Arc<Robot>,
    options: FdiOptions,
    full: NewtonReduced,
    subsets: Vec<(NewtonReduced, Vec<Real>)>,
    x: Pose,
    velocity: Pose,
    state: FdiState,
    clean: u32,
    /// Whether all drives, the isolated one included, have agreed [`AGREED_AGAIN`] samples in a
    /// row since it was isolated (its fault is over: a new disagreement is a new fault, which
    /// may be another drive's).
    recovered: bool,
    residual: Vec<Real>,
    /// Per drive: the last measured value and the samples since it changed.
    last_q: Vec<Real>,
    unchanged: Vec<u32>,
    /// Per drive: the residual ‖e‖₂ at the sample its reading last changed \[rad\].
    residual_at_change: Vec<Real>,
    /// Per drive i, at the sample its reading last changed: the residual vector e (n values at
    /// `i * n`) and the parabola fitted to the estimates before (`motion_fit`): the stuck test's
    /// reference and prediction.
    residuals_at_change: Vec<Real>,
    poses_at_change: Vec<[Pose; 3]>,
    /// The last [`HISTORY`] estimates (a ring, `head` the oldest), whose fitted parabola gives
    /// the motion a frozen reading is judged against: the velocity of one difference carries
    /// the encoders' rounding (measured: 0.02 m/s on the paper's robot with 16-bit encoders).
    history: [Pose; HISTORY],
    head: usize,
    /// The residual vectors at those estimates (n values each, in the same ring), and per drive
    /// the residual's drift per sample over the window before its reading last changed: a
    /// healthy robot's residual drifts with the motion (the calibration's effect seen through a
    /// projection that turns with the pose), and the stuck test allows that drift to go on.
    residual_history: Vec<Real>,
    drift_at_change: Vec<Real>,
    /// Whether the isolated drive was isolated as stuck: it agrees again only once its reading
    /// has changed (a frozen reading agrees with the others' pose as the drive passes it).
    stuck_isolated: bool,
}

/// A robot without leg `skip` (for the leave-one-out poses).
fn without(robot: &Robot, skip: usize) -> Result<Robot> {
    let legs = robot.legs().iter().enumerate().filter(|(i, _)| *i != skip).map(|(_, l)| *l).collect();
    Robot::new(
        format!("{} without leg {}", robot.name(), skip + 1),
        robot.gravity(),
        legs,
        *robot.platform(),
        robot.home(),
    )
}

/// The n leave-one-out robots of `robot` (each without one leg), which [`FaultTolerant`]
/// builds for its isolation.
fn leave_one_out_robots(robot: &Robot) -> Result<Vec<Robot>> {
    let n = robot.n_legs();
    if n < 4 {
        return Err(Error::Direct(DirectError::NotRedundant { legs: n }));
    }
    (0..n).map(|i| without(robot, i)).collect()
}

impl FaultTolerant {
    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// A detector for a redundant robot (n > 3); builds its n leave-one-out robots (each
    /// without one leg) and all its state here, so a step allocates nothing.
    pub fn new(robot: impl Into<Arc<Robot>>, options: FdiOptions) -> Result<Self> {
        let robot: Arc<Robot> = robot.into();
        let n = robot.n_legs();
        let subsets = leave_one_out_robots(&robot)?;
        if !(options.margin > 0.0 && options.calibration_tolerance >= 0.0 && options.ts > 0.0) {
            return Err(Error::Direct(DirectError::FdiOptions {
                margin: options.margin,
                ts: options.ts,
                tolerance: options.calibration_tolerance,
            }));
        }
        let subsets = subsets
            .into_iter()
            .map(|r| (NewtonReduced::new(r, NewtonOptions::default()), vec![0.0; n - 1]))
            .collect();
        Ok(Self {
            options,
            full: NewtonReduced::new(robot.clone(), NewtonOptions::default()),
            subsets,
            x: robot.home(),
            velocity: Pose::zeros(),
            state: FdiState { residual: 0.0, threshold: 0.0, isolated: None },
            clean: 0,
            recovered: false,
            residual: vec![0.0; n],
            last_q: vec![0.0; n],
            unchanged: vec![0; n],
            residual_at_change: vec![0.0; n],
            residuals_at_change: vec![0.0; n * n],
            poses_at_change: vec![[robot.home(), Pose::zeros(), Pose::zeros()]; n],
            history: [robot.home(); HISTORY],
            head: 0,
            residual_history: vec![Real::INFINITY; HISTORY * n],
            drift_at_change: vec![Real::INFINITY; n],
            stuck_isolated: false,
            robot,
        })
    }

    /// The detector's state after the last sample.
    #[must_use]
    pub fn state(&self) -> FdiState {
        self.state
    }

    /// Residual e = q1M - q1(x) per drive at `x` \[rad\]; `None` if `x` is out of reach.
    fn residuals(&mut self, q: &[Real], x: &Pose) -> Option<Real> {
        let (s, c) = x.z.sin_cos();
        let mut sum = 0.0;
        for (i, (leg, e)) in self.robot.legs().iter().zip(self.residual.iter_mut()).enumerate() {
            let (_, _, b) = leg.elbow_point(i, &x.xy(), c, s).ok()?;
            let p = b - leg.base;
            *e = wrap_angle(q.get(i).copied().unwrap_or(0.0) - p.y.atan2(p.x));
            sum += *e * *e;
        }
        Some(sum.sqrt())
    }

    /// The encoders' resolution Δ = 2π / counts \[rad\] (0 for ideal encoders).
    fn quantum(&self) -> Real {
        let counts = self.options.counts;
        if counts > 0 { core::f64::consts::TAU / counts as Real } else { 0.0 }
    }

    /// τ at pose `x` (module docs).
    fn threshold(&self, x: &Pose) -> Real {
        let o = &self.options;
        let quantum = self.quantum();
        let mut gain: Real = 0.0;
        for (i, leg) in self.robot.legs().iter().enumerate() {
            if let Ok(ik) = leg_ik(&self.robot, i, x)
                && let Ok(row) = jacobian_row(leg, i, &ik)
            {
                gain = gain.max(row.x.hypot(row.y));
            }
        }
        let n = self.robot.n_legs() as Real;
        // a floor of 1e-9 rad keeps ideal sensors from flagging rounding
        o.margin * n.sqrt() * (quantum / 2.0 + o.calibration_tolerance * gain) + 1e-9
    }

    /// The leave-one-out pose nearest the prediction `predicted` (its drive, pose and distance,
    /// lengths and rho times angles), and the runner-up's distance: what a detection, and a new
    /// disagreement while a drive is isolated, judge which drive stands out by.
    fn nearest_leave_one_out(
        &mut self,
        q: &[Real],
        start: &Pose,
        predicted: &Pose,
    ) -> (Option<(usize, Pose, Real)>, Real) {
        let l = self.robot.characteristic_length();
        let distance = |a: &Pose, b: &Pose| {
            ((a.xy() - b.xy()).norm_squared() + (l * wrap_angle(a.z - b.z)).powi(2)).sqrt()
        };
        let mut best: Option<(usize, Pose, Real)> = None;
        let mut second = Real::INFINITY;
        for i in 0..self.robot.n_legs() {
            if let Some(xi) = self.leave_one_out(q, i, start) {
                let d = distance(&xi, predicted);
                match best {
                    Some((_, _, bd)) if d >= bd => second = second.min(d),
                    _ => {
                        second = best.map_or(second, |(_, _, bd)| bd);
                        best = Some((i, xi, d));
                    }
                }
            }
        }
        (best, second)
    }

    /// The stuck test (module docs, "A stuck encoder, early"): a drive whose reading has stayed
    /// the same for [`STUCK_SAMPLES`] samples while two other drives' readings changed, whose
    /// drives agreed when it froze (residual at most τ/2), and which froze at most
    /// [`STUCK_AGE`] samples ago, the estimate moving less than [`STUCK_REACH`] and
    /// [`STUCK_TURN`] since (the bound below is first order in that motion, and the prediction
    /// good near the freeze only). Below τ (`below`) the residual
    /// vector e at `x_all` (in `self.residual`) must also have moved by more than
    /// τ_Δ = margin · sqrt(n) · (Δ + δ (max_j ‖J1_j,xy(x) − J1_j,xy(x_f)‖ + max_j ‖J1_j,xy‖ |ψ − ψ_f|)):
    /// each reading's rounding changes by at most a count Δ, the calibration's effect by δ times
    /// the change of the drives' sensitivity between the pose x_f at the freeze and x, and by δ
    /// times the sensitivity for the turn of the platform's joints (an encoder offset, constant,
    /// cancels to first order). Which drive is at fault is told by the kink the freeze makes:
    /// the leave-one-out pose of the stuck drive goes on along the motion fitted before the
    /// freeze, every other one turns away from it; the nearest must be [`STUCK_RATIO`] times
    /// nearer than the runner-up. `Undecided`: below τ, a frozen drive's residual grew beyond
    /// the bound and no drive stands out.
    fn frozen_drive(
        &mut self,
        q: &[Real],
        start: &Pose,
        x_all: &Pose,
        tau: Real,
        below: bool,
    ) -> Option<Frozen> {
        let n = self.robot.n_legs();
        let mut suspect = false;
        let o = self.options;
        let quantum = self.quantum();
        let rounding = o.margin * (n as Real).sqrt() * quantum;
        for i in 0..n {
            let frozen = *self.unchanged.get(i)?;
            let moved = self.unchanged.iter().enumerate().filter(|&(j, &u)| j != i && u < frozen).count();
            // the reading now, the one at the change and those between: frozen + 2 samples
            let same = q.get(i) == self.last_q.get(i);
            if !same
                || frozen + 2 < STUCK_SAMPLES
                || moved < 2
                || *self.residual_at_change.get(i)? > 0.5 * tau
            {
                continue;
            }
            let [x_f, v_f, c_f] = *self.poses_at_change.get(i)?;
            let turn = wrap_angle(x_all.z - x_f.z).abs();
            if frozen + 1 > STUCK_AGE || (x_all.xy() - x_f.xy()).norm() > STUCK_REACH || turn > STUCK_TURN {
                continue;
            }
            if below {
                let at_change = self.residuals_at_change.get(i * n..(i + 1) * n)?;
                let grown =
                    self.residual.iter().zip(at_change).map(|(a, b)| (a - b).powi(2)).sum::<Real>().sqrt();
                // cheap first: rounding alone explains it
                if grown <= rounding + 1e-9 {
                    continue;
                }
                let (mut change, mut gain): (Real, Real) = (0.0, 0.0);
                for (j, leg) in self.robot.legs().iter().enumerate() {
                    let row = |x: &Pose| {
                        leg_ik(&self.robot, j, x).ok().and_then(|ik| jacobian_row(leg, j, &ik).ok())
                    };
                    let (Some(a), Some(b)) = (row(x_all), row(&x_f)) else { return None };
                    change = change.max((a.x - b.x).hypot(a.y - b.y));
                    gain = gain.max(a.x.hypot(a.y));
                }
                let calibration = o.calibration_tolerance * (change + gain * turn);
                // the drift the residual had before the freeze, going on since
                let drift = *self.drift_at_change.get(i)? * (Real::from(frozen) + 1.0);
                if !(grown > o.margin * ((n as Real).sqrt() * (quantum + calibration) + drift) + 1e-9) {
                    continue;
                }
            }
            // the fit is centred (HISTORY - 1) / 2 samples before the change, frozen + 1 ago
            let ahead = Real::from(frozen) + 1.0 + (HISTORY - 1) as Real / 2.0;
            let predicted = x_f + v_f * ahead + c_f * (ahead * ahead);
            // (a runner-up is needed: the others' poses are what the kink is told from)
            if let (Some((j, xj, d)), second) = self.nearest_leave_one_out(q, start, &predicted)
                && j == i
                && second.is_finite()
                && second >= STUCK_RATIO * d
            {
                return Some(Frozen::Stuck(i, xj));
            }
            suspect |= below;
        }
        suspect.then_some(Frozen::Undecided)
    }

    /// The parabola through the last [`HISTORY`] estimates (least squares, in samples from the
    /// middle of the window): the pose at the middle, its change per sample and half its second
    /// change per sample², so that the pose t samples after the middle is a + b t + c t². A
    /// parabola, not a line: a drive that freezes at its turning point (its velocity crossing
    /// zero) deviates from the motion only at second order.
    fn motion_fit(&self) -> [Pose; 3] {
        let centre = (HISTORY - 1) as Real / 2.0;
        let at = |k: usize| {
            let mut x = self.history.get((self.head + k) % HISTORY).map_or_else(Pose::zeros, |h| h - self.x);
            x.z = wrap_angle(x.z);
            x
        };
        let (mut s0, mut s1, mut s2) = (Pose::zeros(), Pose::zeros(), Pose::zeros());
        let (mut d2, mut d4) = (0.0, 0.0);
        for k in 0..HISTORY {
            let d = k as Real - centre;
            let x = at(k);
            s0 += x;
            s1 += x * d;
            s2 += x * (d * d);
            d2 += d * d;
            d4 += d * d * d * d;
        }
        let h = HISTORY as Real;
        let det = h * d4 - d2 * d2;
        let a = (s0 * d4 - s2 * d2) / det;
        let c = (s2 * h - s0 * d2) / det;
        [self.x + a, s1 / d2, c]
    }

    /// The pose from all drives but `skip`, solved from `start`.
    fn leave_one_out(&mut self, q: &[Real], skip: usize, start: &Pose) -> Option<Pose> {
        let (newton, qs) = self.subsets.get_mut(skip)?;
        for (dst, (_, v)) in qs.iter_mut().zip(q.iter().enumerate().filter(|(i, _)| *i != skip)) {
            *dst = *v;
        }
        let r = newton.solve(qs, start);
        r.status.is_ok().then(|| newton.pose())
    }
}

impl FaultTolerant {
    /// A sample whose drive `drive` (1-based, the first) is NaN or infinite: a dead encoder (a cut
    /// cable, a sensor reporting no value). When it is the only such drive, it is isolated at once
    /// and the pose comes from the other n - 1 drives, as for any other fault; no residual is
    /// needed to find it. It is readmitted as any isolated drive is, once its readings agree with
    /// the others' pose for [`FdiOptions::recover_samples`] samples. With two or more such drives,
    /// with another drive already isolated (two faults: four drives leave no redundancy to tell
    /// them apart), or when the others' pose cannot be solved, the estimate is held and the
    /// status says `NonFinite`, as the other methods do.
    fn non_finite(&mut self, q: &[Real], drive: usize, start: &Pose) -> Status {
        let i = drive - 1;
        let others_finite = q.iter().enumerate().all(|(j, v)| j == i || v.is_finite());
        if !others_finite {
            return Status::NonFinite { drive };
        }
        // Another drive already isolated: two faults, and n = 4 leaves no redundancy to tell.
        if self.state.isolated.is_some_and(|j| j != i) {
            return Status::NonFinite { drive };
        }
        let Some(xi) = self.leave_one_out(q, i, start) else {
            return Status::NonFinite { drive };
        };
        // No residual of all drives exists; infinity, as when their pose cannot be solved.
        self.state.residual = Real::INFINITY;
        self.state.threshold = self.threshold(&xi);
        self.state.isolated = Some(i);
        self.clean = 0;
        self.recovered = false;
        self.accept(q, xi)
    }

    /// Takes `x` as the new estimate and updates the per-drive stuck bookkeeping.
    fn accept(&mut self, q: &[Real], x: Pose) -> Status {
        self.velocity = (x - self.x) / self.options.ts;
        self.x = x;
        let slot = self.head;
        if let Some(h) = self.history.get_mut(slot) {
            *h = x;
        }
        self.head = (self.head + 1) % HISTORY;
        let fit = self.motion_fit();
        if self.residuals(q, &x).is_some() {
            let n = self.residual.len();
            if let Some(dst) = self.residual_history.get_mut(slot * n..(slot + 1) * n) {
                dst.copy_from_slice(&self.residual);
            }
            // (infinite until the window holds residuals of its own: no stuck test before)
            let drift =
                self.residual_history.get(self.head * n..(self.head + 1) * n).map_or(Real::INFINITY, |old| {
                    let d = self.residual.iter().zip(old).map(|(a, b)| (a - b).powi(2)).sum::<Real>().sqrt();
                    if d.is_finite() { d / (HISTORY - 1) as Real } else { Real::INFINITY }
                });
            for i in 0..self.robot.n_legs() {
                let (Some(&qi), Some(last), Some(un)) =
                    (q.get(i), self.last_q.get_mut(i), self.unchanged.get_mut(i))
                else {
                    continue;
                };
                if qi == *last {
                    *un += 1;
                } else {
                    *un = 0;
                    if let Some(r) = self.residual_at_change.get_mut(i) {
                        *r = self.state.residual;
                    }
                    let n = self.residual.len();
                    if let Some(dst) = self.residuals_at_change.get_mut(i * n..(i + 1) * n) {
                        dst.copy_from_slice(&self.residual);
                    }
                    if let Some(p) = self.poses_at_change.get_mut(i) {
                        *p = fit;
                    }
                    if let Some(d) = self.drift_at_change.get_mut(i) {
                        *d = drift;
                    }
                    if self.state.isolated == Some(i) {
                        self.stuck_isolated = false;
                    }
                }
                *last = qi;
            }
        }
        match self.state.isolated {
            Some(i) => Status::Isolated { drive: i + 1 },
            None => Status::Updated,
        }
    }
}

impl DirectKinematics for FaultTolerant {
    fn name(&self) -> &'static str {
        "newton-fdi"
    }

    fn reset(&mut self, pose: Pose, q: &[Real]) {
        self.x = pose;
        self.velocity = Pose::zeros();
        self.state.isolated = None;
        self.clean = 0;
        self.recovered = false;
        self.full.reset(pose, q);
        for (dst, v) in self.last_q.iter_mut().zip(q) {
            *dst = *v;
        }
        self.unchanged.iter_mut().for_each(|u| *u = 0);
        // no reference for the early stuck test until a drive's reading changes (the residual
        // at the pose given is not the one at the least-squares pose the test compares with)
        self.residual_at_change.iter_mut().for_each(|r| *r = Real::INFINITY);
        self.stuck_isolated = false;
        self.poses_at_change.iter_mut().for_each(|p| *p = [pose, Pose::zeros(), Pose::zeros()]);
        self.history = [pose; HISTORY];
        self.head = 0;
        self.residual_history.iter_mut().for_each(|r| *r = Real::INFINITY);
        self.drift_at_change.iter_mut().for_each(|d| *d = Real::INFINITY);
        self.residuals_at_change.iter_mut().for_each(|r| *r = 0.0);
    }

    // Long on purpose: one period of the real-time loop, in the period's order (the checks, Newton
    // on all drives, the parity test, isolation, readmission), allocation-free, on one page.
    fn step(&mut self, sample: &Sample<'_>) -> Status {
        let q = sample.q;
        if q.len() != self.robot.n_legs() {
            return Status::Dimension;
        }
        let start = self.x;
        if let Some(d) = super::first_non_finite(q) {
            return self.non_finite(q, d, &start);
        }
        let predicted = self.x + self.velocity * self.options.ts;
        // The least-squares pose of all drives and its residual.
        let full = self.full.solve(q, &start);
        // (a solve out of iterations still gives a pose, whose residual is the least-squares
        // one or larger: its test can only err towards a detection; taking it as none detected
        // a fault on healthy samples where Gauss-Newton converges slowly, on a large residual)
        let converged = full.status.is_ok() || matches!(full.status, Status::OutOfIterations { .. });
        let x_all = Some(self.full.pose()).filter(|x| converged && x.iter().all(|v| v.is_finite()));
        let res_all = x_all.and_then(|x| self.residuals(q, &x)).unwrap_or(Real::INFINITY);
        let tau = self.threshold(&x_all.unwrap_or(start));
        self.state.residual = res_all;
        self.state.threshold = tau;
        let new_x = match self.state.isolated {
            // Below the threshold, a frozen reading whose residual has grown since it froze by
            // more than rounding and calibration allow (the early stuck test): isolated before
            // the residual reaches τ, the estimate following the frozen reading meanwhile.
            // (on a converged pose only: elsewhere the residual carries the solver's own error)
            None if res_all <= tau => match x_all
                .filter(|_| full.status.is_ok())
                .and_then(|x| self.frozen_drive(q, &start, &x, tau, true))
            {
                Some(Frozen::Stuck(i, xi)) => {
                    self.state.isolated = Some(i);
                    self.clean = 0;
                    self.recovered = false;
                    self.stuck_isolated = true;
                    return self.accept(q, xi);
                }
                // the readings disagree beyond rounding and calibration, and which drive is
                // not yet known (a drive frozen at its turning point): the pose of all, flagged
                Some(Frozen::Undecided) => {
                    if let Some(x) = x_all {
                        self.accept(q, x);
                    }
                    return Status::Inconsistent;
                }
                None => x_all,
            },
            None => {
                // Detected. A stuck encoder: a frozen drive whose leave-one-out pose goes on along
                // the motion fitted before its freeze, near the freeze (the same test as below τ,
                // `frozen_drive`). A drive merely at rest while another drifts or jumps is not
                // one: its reading froze before the fault, and the kink is another drive's (it
                // was blamed when any frozen drive that the pose asked to move was taken).
                if let Some(x) = x_all
                    && let Some(Frozen::Stuck(i, xi)) = self.frozen_drive(q, &start, &x, tau, false)
                {
                    self.state.isolated = Some(i);
                    self.clean = 0;
                    self.recovered = false;
                    self.stuck_isolated = true;
                    return self.accept(q, xi);
                }
                // Otherwise (a jump): leave-one-out against the prediction, the nearest and the
                // runner-up's distance.
                let (best, second) = self.nearest_leave_one_out(q, &start, &predicted);
                match best {
                    // one drive stands out: isolated
                    Some((i, xi, d)) if second >= ISOLATION_RATIO * d => {
                        self.state.isolated = Some(i);
                        self.clean = 0;
                        self.recovered = false;
                        Some(xi)
                    }
                    // none does: the drives disagree, and which is at fault is not known. The
                    // least-squares pose of all drives (or, where the disagreement is too large
                    // for it to be solved, the nearest leave-one-out pose), flagged
                    Some((_, xb, _)) => {
                        self.accept(q, x_all.unwrap_or(xb));
                        return Status::Inconsistent;
                    }
                    None => None,
                }
            }
            // All drives agree again, the isolated one included: its fault is over (a spike,
            // an encoder that recovered). Still the pose of the others (within the threshold
            // an agreement may be off by the calibration tolerance), the drive readmitted
            // once they have agreed for `recover_samples` samples (a drive that comes and goes
            // is not trusted at its first good reading).
            Some(i) if res_all <= tau && x_all.is_some() => {
                // the isolated drive's own residual at the others' pose, as the test of its
                // agreement (the least-squares residual of all spreads its error over them)
                let xi = self.leave_one_out(q, i, &start);
                // (a drive isolated as stuck agrees only once its reading has changed)
                let agrees = !self.stuck_isolated
                    && xi.is_some_and(|x| {
                        self.residuals(q, &x).is_some()
                            && self.residual.get(i).copied().unwrap_or(Real::INFINITY).abs() <= tau
                    });
                self.clean = if agrees { self.clean + 1 } else { 0 };
                // (a stuck encoder agrees for a sample or two as the drive passes its value;
                // an encoder whose fault is over goes on agreeing)
                self.recovered |= self.clean >= AGREED_AGAIN;
                if self.clean >= self.options.recover_samples {
                    self.state.isolated = None;
                    x_all
                } else {
                    xi.or(x_all)
                }
            }
            Some(i) => {
                self.clean = 0;
                // The drives disagree. Where they all agreed since the isolation (the isolated
                // drive's fault is over), this is a new fault: which drive now? Leave-one-out
                // over all of them, as at a detection; another drive standing out is isolated
                // in the first one's place. Otherwise (the first fault goes on, or none stands
                // out) the isolated drive stays isolated.
                if !self.recovered {
                    return match self.leave_one_out(q, i, &start) {
                        Some(x) => self.accept(q, x),
                        None => Status::Singular,
                    };
                }
                let (best, second) = self.nearest_leave_one_out(q, &start, &predicted);
                match best {
                    Some((j, xj, d)) if j != i && second >= ISOLATION_RATIO * d => {
                        self.state.isolated = Some(j);
                        self.recovered = false;
                        Some(xj)
                    }
                    _ => self.leave_one_out(q, i, &start),
                }
            }
        };
        match new_x {
            Some(x) => self.accept(q, x),
            None => Status::Singular,
        }
    }

    fn pose(&self) -> Pose {
        self.x
    }

    fn velocity(&self) -> Option<Pose> {
        Some(self.velocity)
    }
}
