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

/// Samples in a row in which all drives, an isolated one included, agree before its fault is
/// taken as over: a new disagreement is then a new fault, perhaps another drive's.
pub const AGREED_AGAIN: u32 = 3;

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
    /// Per drive: the last measured value, samples since it changed, and the motion the
    /// estimate asked of it since then \[rad\].
    last_q: Vec<Real>,
    unchanged: Vec<u32>,
    expected_motion: Vec<Real>,
    last_model_q: Vec<Real>,
    /// Per drive: the residual ‖e‖₂ at the sample its reading last changed \[rad\].
    residual_at_change: Vec<Real>,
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
            expected_motion: vec![0.0; n],
            residual_at_change: vec![0.0; n],
            last_model_q: vec![0.0; n],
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

    /// τ at pose `x` (module docs).
    fn threshold(&self, x: &Pose) -> Real {
        let o = &self.options;
        let quantum = if o.counts > 0 { core::f64::consts::TAU / o.counts as Real } else { 0.0 };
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
        if self.residuals(q, &x).is_some() {
            for i in 0..self.robot.n_legs() {
                let (Some(&qi), Some(&e)) = (q.get(i), self.residual.get(i)) else { continue };
                let model_q = qi - e;
                let (Some(last), Some(un), Some(mo), Some(lm)) = (
                    self.last_q.get_mut(i),
                    self.unchanged.get_mut(i),
                    self.expected_motion.get_mut(i),
                    self.last_model_q.get_mut(i),
                ) else {
                    continue;
                };
                if qi == *last {
                    *un += 1;
                    *mo += wrap_angle(model_q - *lm).abs();
                } else {
                    *un = 0;
                    *mo = 0.0;
                    if let Some(r) = self.residual_at_change.get_mut(i) {
                        *r = self.state.residual;
                    }
                }
                *last = qi;
                *lm = model_q;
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
        self.expected_motion.iter_mut().for_each(|m| *m = 0.0);
        self.residual_at_change.iter_mut().for_each(|r| *r = 0.0);
        if self.residuals(q, &pose).is_some() {
            for ((m, e), qi) in self.last_model_q.iter_mut().zip(&self.residual).zip(q) {
                *m = qi - e;
            }
        }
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
        let x_all = if full.status.is_ok() { Some(self.full.pose()) } else { None };
        let res_all = x_all.and_then(|x| self.residuals(q, &x)).unwrap_or(Real::INFINITY);
        let tau = self.threshold(&x_all.unwrap_or(start));
        self.state.residual = res_all;
        self.state.threshold = tau;
        let new_x = match self.state.isolated {
            None if res_all <= tau => x_all,
            None => {
                // Detected. A stuck encoder: a drive whose reading has not changed while the pose
                // asked it to move by more than four counts is the culprit, if the drives agreed
                // when its reading stopped (residual at most τ/2). A drive merely at rest while
                // another drifts stopped with the residual already near τ, and the estimate that
                // "asked it to move" carried the drift: not a stuck encoder (module docs).
                let quantum = if self.options.counts > 0 {
                    core::f64::consts::TAU / self.options.counts as Real
                } else {
                    1e-9
                };
                let stuck = (0..self.robot.n_legs())
                    .filter(|&i| {
                        let (Some(&frozen), Some(&motion), Some(&agreed)) = (
                            self.unchanged.get(i),
                            self.expected_motion.get(i),
                            self.residual_at_change.get(i),
                        ) else {
                            return false;
                        };
                        // the robot moved meanwhile: two other drives' readings changed since
                        // this one froze (at rest every reading is frozen but the drifting one,
                        // and a drift makes the estimate ask the resting drives to move)
                        let moved =
                            self.unchanged.iter().enumerate().filter(|&(j, &u)| j != i && u < frozen).count();
                        frozen >= 3 && motion > 4.0 * quantum && agreed <= 0.5 * tau && moved >= 2
                    })
                    .max_by(|&a, &b| {
                        self.expected_motion
                            .get(a)
                            .unwrap_or(&0.0)
                            .total_cmp(self.expected_motion.get(b).unwrap_or(&0.0))
                    });
                if let Some(i) = stuck
                    && let Some(xi) = self.leave_one_out(q, i, &start)
                {
                    self.state.isolated = Some(i);
                    self.clean = 0;
                    self.recovered = false;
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
                let agrees = xi.is_some_and(|x| {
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
