//! The feedback estimator (eq. 35, Fig. 6) and its stability bound.
//!
//! x(t_k) = x(t_{k-1}) + J1^+(x(t_{k-1})) (q1M'(t_k) + K (q1M(t_k) - q1(x(t_{k-1})))) Ts,
//! with K a non-negative diagonal gain; K = 0 is the uncorrected eq. (27).
//!
//! # The stability bound on K (the paper's §4.2.2, derived)
//! Let x* be the true pose and δ_k = x* - x(t_k) the estimation error. The residual of eq. (28) is,
//! to first order, e = q1M - q1(x) = J1 δ. For a robot at rest (q1M' = 0) eq. (35) gives
//! δ_k = δ_{k-1} - Ts J1^+ K J1 δ_{k-1} = (I - Ts M) δ_{k-1},  M = J1^+ K J1.
//! With J1^+ = (J1^T J1)^{-1} J1^T, M is similar to the symmetric matrix
//! (J1^T J1)^{-1/2} J1^T K J1 (J1^T J1)^{-1/2}, so its eigenvalues are real and lie in
//! [k_min, k_max] (a Rayleigh quotient of K). For n = 3, M = J1^{-1} K J1 and its eigenvalues are
//! exactly the k_i. The error recursion is asymptotically stable iff every eigenvalue λ of M has
//! |1 - Ts λ| < 1, i.e. 0 < λ < 2/Ts. Hence:
//! - **0 <= k_i < 2/Ts for every drive is sufficient at every pose** (and necessary for n = 3, and
//!   for any n with a uniform gain K = k I, where M = k I): that is [`stability_bound`], and gains
//!   outside it are rejected.
//! - With K = k I the error contracts by exactly `1 - k Ts` per sample ([`error_contraction`]),
//!   the discrete counterpart of the continuous e' = -K e (eq. 32) whose factor is exp(-k Ts).
//!   For Ts k < 1 the decay is monotone; 1 < Ts k < 2 converges while alternating in sign, and
//!   k = 1/Ts is dead-beat. The paper's K = 10 gives 0.8 per sample at Ts = 0.02 s and 0.98 at
//!   Ts = 0.002 s; the bounds are 100 and 1000 1/s.
//! - k = 0 leaves δ unchanged: the uncorrected eq. (27) integrates the velocity errors and drifts.
//!
//! # A one-sample lead while the robot moves
//! Eq. (35) compares the *new* measurement q1M(t_k) with q1 of the *previous* estimate, so the
//! residual contains the motion of the last sample, J1 x' Ts, which the velocity term q1M' Ts has
//! already integrated. To first order δ_k = (1 - k Ts) δ_{k-1} - k Ts^2 x', whose fixed point is
//! δ = -x' Ts: at steady speed the estimate runs one sample *ahead* of the true pose, whatever K.
//! (At the paper's real-time setting, 0.2 m/s and Ts = 0.002 s, that is 0.4 mm.) This is the
//! paper's algorithm and the default. [`FeedbackOptions::compensate_lead`] compares the measurement
//! with q1(x(t_{k-1})) + q1M' Ts instead (the residual at t_{k-1}), which leaves
//! δ_k = (1 - k Ts) δ_{k-1} + O(Ts^2): the same stability bound, no lead.
//!
//! # How the step is computed
//! For n > 3 legs the step evaluates eq. (35) in closed form, four legs at a time
//! (`kinematics::pinv::pinv_apply_closed`): J1^T J1 and J1^T v are accumulated from each leg's
//! elbow by Heron's product without dividing a row out, the 3x3 system is solved by L D L^T, and
//! q1(x(t_{k-1})) is the crate's own `atan2` of the proximal arm (a polynomial, within 1.43 ulp of the
//! exact angle). It gives the statuses of the general path (`pinv_apply`, which n = 3 keeps for
//! eq. 24's square solve), except within about 1e-13 (relative) of a leg's reach edge, where the
//! general path's own singular test is limited by rounding, and poses equal to rounding, in about
//! half the time (BENCHMARKS.md). On an x86_64 processor with AVX (found at run time) the same
//! operations run on AVX registers, the pose's chunk of four legs in one register from the
//! rotation to the normal equations (`direct::feedback::simd`): the same bits (tested), a fifth
//! less time.

use super::feedforward::check_ts;
use super::lsq::{DriveHistory, LegConstants, PinvError, integrate, pinv_apply, pinv_apply_closed};
use super::{DirectKinematics, Sample, Status};
use crate::error::{DirectError, InputError};
use crate::error::{Error, Result};
use crate::math::{Pose, Real, atan2, atan2_4, wrap_angle};
use crate::model::Robot;
#[allow(unused_imports)]
use crate::prelude::*;
use alloc::sync::Arc;

#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod simd;

/// What the feedback estimator's bracket of eq. (35), q1M'_i + k_i (q1M_i - lead q1M'_i -
/// q1_i(x)) Ts/dt, takes for each drive: the readings, their rates and the gains (n each), the
/// lead (0, or dt with `compensate_lead`) and the correction's scale Ts/dt.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Drives<'a> {
    pub q_m: &'a [Real],
    pub dq: &'a [Real],
    pub k: &'a [Real],
    pub lead: Real,
    pub scale: Real,
}

/// The largest gain (exclusive) for which eq. (35) is stable at sampling period `ts`: 2/Ts \[1/s\].
#[must_use]
pub fn stability_bound(ts: Real) -> Real {
    2.0 / ts
}

/// The factor by which the error of eq. (35) shrinks per sample for a uniform gain k: 1 - k Ts.
#[must_use]
pub fn error_contraction(k: Real, ts: Real) -> Real {
    1.0 - k * ts
}

/// The feedback gain K of eq. (35). In a file: a number (K = k I) or a list of n numbers.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "std", derive(serde::Serialize), serde(untagged))]
pub enum Gain {
    /// K = k I \[1/s\].
    Uniform(Real),
    /// K = diag(k_1..k_n) \[1/s\].
    PerDrive(Vec<Real>),
}

/// A number or a list of numbers; anything else is refused with the one message
/// "gain: a number or a list of numbers".
#[cfg(feature = "std")]
impl<'de> serde::Deserialize<'de> for Gain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> core::result::Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Form {
            Uniform(Real),
            PerDrive(Vec<Real>),
        }
        match Form::deserialize(d) {
            Ok(Form::Uniform(k)) => Ok(Gain::Uniform(k)),
            Ok(Form::PerDrive(k)) => Ok(Gain::PerDrive(k)),
            Err(_) => Err(serde::de::Error::custom("gain: a number or a list of numbers")),
        }
    }
}

/// Options of the feedback estimator.
#[derive(Debug, Clone, PartialEq)]
pub struct FeedbackOptions {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// The gain K; `Gain::Uniform(0.0)` is the paper's uncorrected eq. (27).
    pub gain: Gain,
    /// A drive whose measurement moves more than this between two samples is a fault \[rad\].
    pub max_drive_step: Real,
    /// Remove the one-sample lead of eq. (35) (see the module docs); `false` is the paper's eq. (35).
    pub compensate_lead: bool,
}

impl Default for FeedbackOptions {
    /// The paper's real-time setting: Ts = 0.002 s, K = 10 I, eq. (35) as written.
    fn default() -> Self {
        Self { ts: 0.002, gain: Gain::Uniform(10.0), max_drive_step: 1.0, compensate_lead: false }
    }
}

/// The feedback direct kinematics of eq. (35).
#[derive(Debug, Clone)]
pub struct Feedback {
    robot: Arc<Robot>,
    ts: Real,
    max_drive_step: Real,
    compensate_lead: bool,
    k: Vec<Real>,
    x: Pose,
    xd: Option<Pose>,
    /// The last estimate at which J1^+ could be applied: where an estimate that left the reach
    /// (one wild sample integrated) goes back to, so that the estimator recovers.
    anchor: Option<Pose>,
    history: DriveHistory,
    residual: Vec<Real>,
    /// The legs' constants of the closed-form step (n > 3; eq. 24's square case keeps its LU).
    legs: LegConstants,
}

impl Feedback {
    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        &self.robot
    }

    /// An estimator for `robot` starting at its home pose. Rejects gains that are negative, not
    /// finite or at or above [`stability_bound`], and a per-drive gain of the wrong length.
    pub fn new(robot: impl Into<Arc<Robot>>, options: FeedbackOptions) -> Result<Self> {
        let robot: Arc<Robot> = robot.into();
        check_ts(options.ts, options.max_drive_step)?;
        let n = robot.n_legs();
        let k = match options.gain {
            Gain::Uniform(k) => vec![k; n],
            Gain::PerDrive(k) if k.len() == n => k,
            Gain::PerDrive(k) => {
                return Err(Error::Input(InputError::Dimension { what: "the gain", got: k.len(), legs: n }));
            }
        };
        let bound = stability_bound(options.ts);
        for (i, &g) in k.iter().enumerate() {
            if !(g.is_finite() && g >= 0.0 && g < bound) {
                return Err(Error::Direct(DirectError::GainOutOfBounds {
                    drive: i + 1,
                    gain: g,
                    bound,
                    ts: options.ts,
                }));
            }
        }
        Ok(Self {
            ts: options.ts,
            max_drive_step: options.max_drive_step,
            compensate_lead: options.compensate_lead,
            k,
            x: robot.home(),
            xd: None,
            anchor: None,
            history: DriveHistory::new(n),
            residual: vec![0.0; n],
            legs: LegConstants::of(&robot),
            robot,
        })
    }

    /// The paper's eq. (27): no correction (K = 0).
    pub fn uncorrected(robot: impl Into<Arc<Robot>>, ts: Real) -> Result<Self> {
        Self::new(robot, FeedbackOptions { ts, gain: Gain::Uniform(0.0), ..FeedbackOptions::default() })
    }

    /// The residual e = q1M - q1(x(t_{k-1})) of eq. (28) used by the last step \[rad\]. After a
    /// step that failed (a status other than `ok`) it is partly that step's and partly older.
    #[must_use]
    pub fn residual(&self) -> &[Real] {
        &self.residual
    }

    /// The gains k_i \[1/s\].
    #[must_use]
    pub fn gains(&self) -> &[Real] {
        &self.k
    }

    #[cfg(feature = "std")]
    /// Whether the error of eq. (35) contracts at every pose (every k_i > 0; the stability
    /// bound holds by construction): then two runs over the same samples from different starts
    /// come together, which [`super::batch::run`] uses to run a log on several cores.
    pub(crate) fn contracts(&self) -> bool {
        self.k.iter().all(|&k| k > 0.0)
    }

    /// Whether [`Self::step_two`] runs two steps at once here: more than three legs (the closed
    /// form) on an x86_64 processor with AVX.
    #[cfg(feature = "std")]
    pub(crate) fn pairs(&self) -> bool {
        cfg!(target_arch = "x86_64") && self.legs.len() > 3 && avx()
    }

    #[cfg(feature = "std")]
    /// Whether `other` (an estimator of the same robot and options) holds bit for bit the same
    /// state: from here on both give the same bits for the same samples. Bits, not values: -0.0
    /// and 0.0 can part later (atan2), and NaN never equals itself.
    pub(crate) fn same_state(&self, other: &Self) -> bool {
        use crate::math::same_bits_all;
        let pose = |a: &Pose, b: &Pose| same_bits_all(a.as_slice(), b.as_slice());
        let maybe = |a: &Option<Pose>, b: &Option<Pose>| match (a, b) {
            (Some(a), Some(b)) => pose(a, b),
            (None, None) => true,
            _ => false,
        };
        pose(&self.x, &other.x)
            && maybe(&self.xd, &other.xd)
            && maybe(&self.anchor, &other.anchor)
            && self.history.same_state(&other.history)
            && same_bits_all(&self.residual, &other.residual)
    }

    /// x' of eq. (35) for the accepted `sample`, writing the residuals.
    fn solve(
        &mut self,
        sample: &Sample<'_>,
        dt: Real,
    ) -> core::result::Result<crate::math::Vector3<Real>, PinvError> {
        // eq. (35): x(t_k) = x(t_{k-1}) + J1^+(x(t_{k-1})) (q1M'(t_k) + K (q1M(t_k) - q1(x(t_{k-1})))) Ts
        // with q1(x(t_{k-1})) = atan2 of the elbow's arm vector p_i (eq. 22), the residual e of
        // eq. (28) folded into (-pi, pi] so that unwrapped measurements work.
        // e_i from the direction (px, py) of the proximal arm, whose angle is q_i(x(t_{k-1}));
        // (lengths were checked by `accept`: `get` only keeps a panic path out of the step)
        let Self { robot, legs, x, history, k, residual, ts, compensate_lead, .. } = self;
        let drives = drives(&history.dq, k, sample.q, (*ts, *compensate_lead), dt);
        if legs.len() == 3 {
            let Drives { q_m, dq, k, lead, scale } = drives;
            pinv_apply(robot, x, |i, p| {
                let q = atan2(p.y, p.x);
                drive_rate(i, (q_m, dq, k), (lead, scale), residual, q)
            })
        } else {
            closed_step(legs, x, &drives, residual, true)
        }
    }

    /// The pose after x' (or the step's failure) over `dt`.
    fn finish(
        &mut self,
        result: core::result::Result<crate::math::Vector3<Real>, PinvError>,
        dt: Real,
    ) -> Status {
        // An estimate out of the reach (a wild sample integrated) has no J1: go back to the last
        // one that had, and correct from there with the next samples, instead of staying lost.
        match &result {
            Ok(_) => self.anchor = Some(self.x),
            Err(PinvError::Unreachable { .. }) => {
                if let Some(a) = self.anchor {
                    self.x = a;
                }
            }
            Err(PinvError::Singular) => {}
        }
        integrate(&mut self.x, &mut self.xd, result, dt)
    }

    /// [`DirectKinematics::step`] of two estimators of the same robot (a clone of one another)
    /// on their own samples, with the bits and statuses of `a.step(sa)` and `b.step(sb)`: where
    /// both samples are accepted and the robot has more than three legs, the two steps of eq.
    /// (35) run interleaved on AVX registers (`direct::feedback::simd`), so that one's chain of
    /// dependent operations fills the other's waits. What [`super::batch::run`] runs on each core.
    #[cfg(feature = "std")]
    pub(crate) fn step_two(a: &mut Self, b: &mut Self, sa: &Sample<'_>, sb: &Sample<'_>) -> (Status, Status) {
        let dta = a.history.accept(sa, a.ts, a.max_drive_step);
        let dtb = b.history.accept(sb, b.ts, b.max_drive_step);
        let (dta, dtb) = match (dta, dtb) {
            (Ok(dta), Ok(dtb)) => (dta, dtb),
            (ra, rb) => {
                let finish = |e: &mut Self, r: core::result::Result<Real, Status>, s: &Sample<'_>| match r {
                    Ok(dt) => {
                        let result = e.solve(s, dt);
                        e.finish(result, dt)
                    }
                    Err(status) => status,
                };
                return (finish(a, ra, sa), finish(b, rb, sb));
            }
        };
        #[cfg(target_arch = "x86_64")]
        if a.legs.len() > 3 && Arc::ptr_eq(&a.robot, &b.robot) {
            let da = drives(&a.history.dq, &a.k, sa.q, (a.ts, a.compensate_lead), dta);
            let db = drives(&b.history.dq, &b.k, sb.q, (b.ts, b.compensate_lead), dtb);
            let two = simd::feedback_closed_two(
                &a.legs,
                [&a.x, &b.x],
                [&da, &db],
                [&mut a.residual, &mut b.residual],
            );
            if let Some([ra, rb]) = two {
                return (a.finish(ra, dta), b.finish(rb, dtb));
            }
        }
        let ra = a.solve(sa, dta);
        let rb = b.solve(sb, dtb);
        (a.finish(ra, dta), b.finish(rb, dtb))
    }
}

/// Whether this processor has AVX (`false` off x86_64).
#[cfg(feature = "std")]
fn avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    return crate::math::simd::has_avx();
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}

/// The bracket of eq. (35) for an accepted sample of readings `q_m`, `dt` after the last one
/// (a multiple of Ts after rejected samples), with the rates `dq` and gains `k`.
#[inline]
fn drives<'a>(
    dq: &'a [Real],
    k: &'a [Real],
    q_m: &'a [Real],
    (ts, compensate_lead): (Real, bool),
    dt: Real,
) -> Drives<'a> {
    let lead = if compensate_lead { dt } else { 0.0 };
    // After rejected samples the velocity term integrates over the whole gap dt, while the
    // correction is applied once with Ts, so the contraction 1 - k Ts (and the bound) is kept.
    Drives { q_m, dq, k, lead, scale: ts / dt }
}

/// The bracket of eq. (35) for drive i, q1M'_i + k_i (q1M_i - q1_i(x)) (scaled after a gap), with
/// q1_i(x) = `q`; the residual e_i is stored. Past the last drive (a lane of the closed-form
/// kernel that holds no leg) it is 0 and stores nothing.
#[inline(always)]
fn drive_rate(
    i: usize,
    (q_m, dq, k): (&[Real], &[Real], &[Real]),
    (lead, correction_scale): (Real, Real),
    residual: &mut [Real],
    q: Real,
) -> Real {
    let (qm, d, ki) = (
        q_m.get(i).copied().unwrap_or(0.0),
        dq.get(i).copied().unwrap_or(0.0),
        k.get(i).copied().unwrap_or(0.0),
    );
    let e = wrap_angle(qm - lead * d - q);
    if let Some(r) = residual.get_mut(i) {
        *r = e;
    }
    d + ki * e * correction_scale
}

/// The step of eq. (35) for n > 3 (the closed form of `pinv_apply_closed`): with `try_avx` on
/// AVX registers where the processor has AVX (the kernel asks), else in plain Rust; the same
/// bits either way.
#[inline]
fn closed_step(
    legs: &LegConstants,
    x: &Pose,
    drives: &Drives<'_>,
    residual: &mut [Real],
    try_avx: bool,
) -> core::result::Result<crate::math::Vector3<Real>, PinvError> {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    if try_avx && let Some(step) = simd::feedback_closed(legs, x, drives, residual) {
        return step;
    }
    let _ = try_avx;
    let Drives { q_m, dq, k, lead, scale } = *drives;
    pinv_apply_closed(legs, x, |first, py, px, v| {
        let q = atan2_4(*py, *px);
        for (j, (v, q)) in v.iter_mut().zip(q).enumerate() {
            *v = drive_rate(first + j, (q_m, dq, k), (lead, scale), residual, q);
        }
    })
}

impl DirectKinematics for Feedback {
    fn name(&self) -> &'static str {
        "feedback"
    }

    fn reset(&mut self, pose: Pose, q: &[Real]) {
        self.x = pose;
        self.xd = None;
        self.anchor = None;
        self.history.reset(q);
    }

    fn step(&mut self, sample: &Sample<'_>) -> Status {
        match self.history.accept(sample, self.ts, self.max_drive_step) {
            Ok(dt) => {
                let result = self.solve(sample, dt);
                self.finish(result, dt)
            }
            Err(s) => s,
        }
    }

    fn pose(&self) -> Pose {
        self.x
    }

    fn velocity(&self) -> Option<Pose> {
        self.xd
    }
}

#[cfg(all(test, feature = "std", target_arch = "x86_64"))]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
mod avx_tests {
    use super::*;

    use crate::math::lcg;

    /// The AVX step and the plain one give the same bits (the update or the same error, and the
    /// residuals) at random poses of the 4- to 8-leg robots, inside, near and out of the reach,
    /// with readings near the pose's and some a turn or more away (the wrap), NaN among them,
    /// with and without the lead and after a gap.
    #[test]
    fn the_avx_step_gives_the_plain_steps_bits() {
        if !crate::math::simd::has_avx() {
            std::println!("no AVX here: nothing to compare");
            return;
        }
        let mut state = 5;
        let (mut solved, mut refused, mut wrapped) = (0, 0, 0);
        for name in ["paper", "ring4", "ring5", "ring6", "ring7", "ring8"] {
            let robot = Robot::builtin(name).unwrap();
            let legs = LegConstants::of(&robot);
            let n = robot.n_legs();
            let home = robot.home();
            for t in 0..20_000 {
                let spread = if t % 4 == 0 { 0.6 } else { 0.15 };
                let mut r = || lcg(&mut state) - 0.5;
                let x = home + Pose::new(r() * spread, r() * spread, r() * 2.0 * spread);
                let near = crate::kinematics::inverse_kinematics(&robot, &home).unwrap().q1();
                let mut q_m: Vec<Real> = near.iter().map(|q| q + r() * 0.2).collect();
                match t % 10 {
                    0 => q_m[t % n] += 7.0,
                    1 => q_m[t % n] -= 20.0 * core::f64::consts::PI,
                    2 => q_m[t % n] = Real::NAN,
                    _ => {}
                }
                let dq: Vec<Real> = (0..n).map(|_| r() * 3.0).collect();
                let k: Vec<Real> = (0..n).map(|_| (r() + 0.5) * 50.0).collect();
                let lead = if t % 3 == 0 { 0.002 } else { 0.0 };
                let scale = if t % 7 == 0 { 0.5 } else { 1.0 };
                let drives = Drives { q_m: &q_m, dq: &dq, k: &k, lead, scale };
                let (mut plain_e, mut avx_e) = (vec![9.0; n], vec![9.0; n]);
                let plain = closed_step(&legs, &x, &drives, &mut plain_e, false);
                let avx = closed_step(&legs, &x, &drives, &mut avx_e, true);
                match (plain, avx) {
                    (Ok(a), Ok(b)) => {
                        let bits = |v: crate::math::Vector3<Real>| v.map(Real::to_bits);
                        assert_eq!(bits(a), bits(b), "{name} at {x:?}");
                        solved += 1;
                    }
                    (a, b) => {
                        assert_eq!(a.err(), b.err(), "{name} at {x:?}");
                        refused += 1;
                    }
                }
                let bits = |v: &[Real]| v.iter().map(|e| e.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&plain_e), bits(&avx_e), "{name} at {x:?}: the residuals");
                wrapped += usize::from(t % 10 < 2);
            }
        }
        assert!(solved > 60_000 && refused > 1_000 && wrapped > 0, "{solved} solved, {refused} refused");
    }

    /// The kernel for two poses gives each pose its own kernel's bits and residuals, or `None`
    /// exactly where one of them fails a leg's check (then the steps run one at a time).
    #[test]
    fn the_two_pose_kernel_gives_each_pose_its_own_bits() {
        use simd::{feedback_closed, feedback_closed_two};
        if !crate::math::simd::has_avx() {
            std::println!("no AVX here: nothing to compare");
            return;
        }
        let mut state = 11;
        let (mut two, mut one_by_one) = (0, 0);
        for name in ["paper", "ring4", "ring5", "ring8"] {
            let robot = Robot::builtin(name).unwrap();
            let legs = LegConstants::of(&robot);
            let n = robot.n_legs();
            let home = robot.home();
            let near = crate::kinematics::inverse_kinematics(&robot, &home).unwrap().q1();
            for t in 0..10_000 {
                let mut r = || lcg(&mut state) - 0.5;
                let spread = if t % 5 == 0 { 0.7 } else { 0.15 };
                let x: [Pose; 2] =
                    core::array::from_fn(|_| home + Pose::new(r() * spread, r() * spread, r() * spread));
                let q_m: [Vec<Real>; 2] = core::array::from_fn(|p| {
                    let mut q: Vec<Real> = near.iter().map(|q| q + r() * 0.2).collect();
                    if (t + p) % 9 == 0 {
                        q[t % n] += 9.0;
                    }
                    q
                });
                let dq: [Vec<Real>; 2] = core::array::from_fn(|_| (0..n).map(|_| r() * 3.0).collect());
                let k: Vec<Real> = (0..n).map(|_| (r() + 0.5) * 50.0).collect();
                let d: [Drives<'_>; 2] = core::array::from_fn(|p| Drives {
                    q_m: &q_m[p],
                    dq: &dq[p],
                    k: &k,
                    lead: if p == 0 { 0.0 } else { 0.002 },
                    scale: if t % 4 == p { 0.5 } else { 1.0 },
                });
                let mut alone = [vec![9.0; n], vec![9.0; n]];
                let singles: [_; 2] =
                    core::array::from_fn(|p| feedback_closed(&legs, &x[p], &d[p], &mut alone[p]).unwrap());
                let [mut ea, mut eb] = [vec![9.0; n], vec![9.0; n]];
                let bits = |v: &[Real]| v.iter().map(|e| e.to_bits()).collect::<Vec<_>>();
                match feedback_closed_two(&legs, [&x[0], &x[1]], [&d[0], &d[1]], [&mut ea, &mut eb]) {
                    Some(pair) => {
                        for (p, (a, b)) in pair.into_iter().zip(singles).enumerate() {
                            let v = |r: core::result::Result<crate::math::Vector3<Real>, PinvError>| {
                                r.map(|v| v.map(Real::to_bits))
                            };
                            assert_eq!(v(a), v(b), "{name}, pose {p} at {:?}", x[p]);
                        }
                        assert_eq!((bits(&ea), bits(&eb)), (bits(&alone[0]), bits(&alone[1])), "{name}");
                        two += 1;
                    }
                    None => {
                        // a leg check failed: then one of the poses' own steps says so
                        assert!(singles.iter().any(|r| r.is_err()), "{name}: {singles:?}");
                        one_by_one += 1;
                    }
                }
            }
        }
        assert!(two > 30_000 && one_by_one > 1_000, "{two} pairs, {one_by_one} one by one");
    }
}

#[cfg(all(test, feature = "std"))]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
mod two_tests {
    use super::*;
    use crate::math::lcg;

    /// `step_two` leaves each estimator in the state, bit for bit, and with the status of its
    /// own `step`: over long runs with NaN readings, jumps, readings that throw the estimate out
    /// of the reach (the anchor), gaps and a lead, for robots of 3 (no closed form), 4, 5 and 8
    /// legs.
    #[test]
    fn two_steps_at_once_are_the_two_steps() {
        let mut state = 3;
        let mut statuses = std::collections::BTreeSet::new();
        let (mut ok, mut steps) = (0, 0);
        for name in ["paper3", "paper", "ring5", "ring8"] {
            let robot = Arc::new(Robot::builtin(name).unwrap());
            let n = robot.n_legs();
            let home = robot.home();
            for lead in [false, true] {
                let options = FeedbackOptions { compensate_lead: lead, ..FeedbackOptions::default() };
                let base = Feedback::new(robot.clone(), options).unwrap();
                let (mut a, mut b) = (base.clone(), base.clone());
                let start = crate::kinematics::inverse_kinematics(&robot, &home).unwrap().q1();
                a.reset(home, &start);
                b.reset(home + Pose::new(0.01, -0.02, 0.03), &start);
                let (mut a1, mut b1) = (a.clone(), b.clone());
                let mut walk = [start.clone(), start.clone()];
                for t in 0..4_000 {
                    let samples: [Vec<Real>; 2] = core::array::from_fn(|p| {
                        let mut r = || lcg(&mut state) - 0.5;
                        for q in walk[p].iter_mut() {
                            *q += r() * 0.01;
                        }
                        let mut q = walk[p].clone();
                        match (t + 7 * p) % 41 {
                            0 => q[t % n] = Real::NAN,
                            1 => q[t % n] += 5.0,
                            // a plausible step that the gain turns into a wild rate
                            2 => q[t % n] += 0.9,
                            _ => {}
                        }
                        q
                    });
                    let [sa, sb] = [0, 1].map(|p| Sample {
                        q: &samples[p],
                        dq: None,
                        ddq: None,
                        desired: None,
                        missed: 0,
                    });
                    let (ta, tb) = Feedback::step_two(&mut a, &mut b, &sa, &sb);
                    let (ua, ub) = (a1.step(&sa), b1.step(&sb));
                    assert_eq!((ta, tb), (ua, ub), "{name} at {t}");
                    assert!(a.same_state(&a1) && b.same_state(&b1), "{name} at {t}");
                    statuses.extend([ta.to_string(), tb.to_string()]);
                    ok += usize::from(ta.is_ok()) + usize::from(tb.is_ok());
                    steps += 2;
                }
            }
        }
        // every kind of step was seen
        let has = |s: &str| statuses.iter().any(|t| t.starts_with(s));
        assert!(has("jump") && has("nonfinite") && has("unreachable"), "{statuses:?}");
        assert!(ok * 2 > steps, "{ok} of {steps} steps ok: the pairs are the common case");
    }
}
