//! The one registry of direct-kinematics methods: their names, what each needs, and the builder
//! of an [`Estimator`] (used by `parakin fk`, the scenario's `[[estimator]]`, the simulation and
//! the C interface alike).

#[allow(unused_imports)]
use crate::prelude::*;

use alloc::sync::Arc;

use super::{
    DirectKinematics, FaultTolerant, FdiOptions, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions,
    Gain, Newton, NewtonOptions, NewtonReduced, Sample, Status,
};
use crate::error::Result;
use crate::math::{Pose, Real};
use crate::model::Robot;
use crate::syntax::names::named_enum;

named_enum! {
    /// A direct-kinematics method, by its name in files and on the command line.
    pub enum Method {
        /// `newton`: Newton's method on Z = [x; q2] (eqs. 17–21).
        Newton = "newton",
        /// `newton-x`: Gauss–Newton on x alone with the distance constraints (the same
        /// least-squares pose).
        NewtonX = "newton-x",
        /// `newton-fdi`: Newton on all drives with fault detection and isolation by the redundant
        /// drive.
        NewtonFdi = "newton-fdi",
        /// `feedforward`: the feedforward estimator (eq. 26); needs the desired pose.
        Feedforward = "feedforward",
        /// `feedback`: the feedback estimator (eq. 35); gain 0 is eq. (27).
        Feedback = "feedback",
    }
    unknown = |s| ("estimator method", ": newton, newton-x, newton-fdi, feedforward or feedback")
}

impl Method {
    /// One line on what the method does (the command line's help).
    #[must_use]
    pub const fn description(self) -> &'static str {
        match self {
            Method::Newton => "Newton's method on Z = [x; q2] (eqs. 17-21)",
            Method::NewtonX => {
                "Gauss-Newton on x alone with the distance constraints (same least-squares pose)"
            }
            Method::NewtonFdi => {
                "Newton on all drives with fault detection and isolation by the redundant drive"
            }
            Method::Feedforward => "the feedforward estimator (eq. 26); needs the desired pose",
            Method::Feedback => "the feedback estimator (eq. 35); gain 0 is eq. (27)",
        }
    }

    /// Whether the method solves each sample on its own (Newton's family: the first sample too)
    /// rather than integrating from the previous estimate (the estimators, whose first output is
    /// the start pose).
    #[must_use]
    pub const fn solves_each_sample(self) -> bool {
        matches!(self, Method::Newton | Method::NewtonX | Method::NewtonFdi)
    }

    /// Whether the method uses the sampling period Ts (the estimators integrate over it,
    /// `newton-fdi` predicts with it).
    #[must_use]
    pub const fn needs_sampling_period(self) -> bool {
        !matches!(self, Method::Newton | Method::NewtonX)
    }

    /// Whether each sample must carry the desired pose ([`Sample::desired`]).
    #[must_use]
    pub const fn needs_desired(self) -> bool {
        matches!(self, Method::Feedforward)
    }

    /// Whether the method needs a redundant robot (n > 3).
    #[must_use]
    pub const fn needs_redundancy(self) -> bool {
        matches!(self, Method::NewtonFdi)
    }

    /// Whether the method estimates velocities and accelerations from measured ones (eqs. 20–21).
    #[must_use]
    pub const fn has_rates(self) -> bool {
        matches!(self, Method::Newton | Method::NewtonX)
    }

    /// The estimator of this method for `robot`, with the options it uses of `options`; all its
    /// state is allocated here (a step allocates nothing). Errors: a gain outside its stability
    /// bound, a per-drive gain of the wrong length, a non-positive Ts, `newton-fdi` on a robot
    /// without redundancy.
    pub fn build(self, robot: impl Into<Arc<Robot>>, options: &MethodOptions) -> Result<Estimator> {
        let robot: Arc<Robot> = robot.into();
        let o = options;
        Ok(match self {
            Method::Newton => Estimator::Newton(Newton::new(robot, o.newton)),
            Method::NewtonX => Estimator::NewtonX(NewtonReduced::new(robot, o.newton)),
            Method::NewtonFdi => Estimator::NewtonFdi(Box::new(FaultTolerant::new(
                robot,
                FdiOptions {
                    counts: o.counts,
                    calibration_tolerance: o.calibration_tolerance,
                    ts: o.ts,
                    ..FdiOptions::default()
                },
            )?)),
            Method::Feedforward => Estimator::Feedforward(Feedforward::new(
                robot,
                FeedforwardOptions { ts: o.ts, max_drive_step: o.max_drive_step },
            )?),
            Method::Feedback => Estimator::Feedback(Feedback::new(
                robot,
                FeedbackOptions {
                    ts: o.ts,
                    gain: o.gain.clone(),
                    max_drive_step: o.max_drive_step,
                    compensate_lead: o.compensate_lead,
                },
            )?),
        })
    }
}

/// What the methods may need beside the robot; each takes the fields it uses (the defaults are
/// those of the command line and the scenario file).
#[derive(Debug, Clone, PartialEq)]
pub struct MethodOptions {
    /// Sampling period Ts \[s\] (estimators and `newton-fdi`).
    pub ts: Real,
    /// Newton's tolerance and iterations (`newton`, `newton-x`).
    pub newton: NewtonOptions,
    /// Feedback gain K of eq. (35) \[1/s\].
    pub gain: Gain,
    /// Feedback: remove the one-sample lead of eq. (35).
    pub compensate_lead: bool,
    /// Feedback, feedforward: a drive that moves more than this between samples is a jump \[rad\].
    pub max_drive_step: Real,
    /// `newton-fdi`: encoder counts per revolution (0: ideal encoders).
    pub counts: u64,
    /// `newton-fdi`: the calibration tolerance of its threshold \[m\].
    pub calibration_tolerance: Real,
}

impl Default for MethodOptions {
    /// Ts = 2 ms, Newton's defaults, K = 10 I, no lead compensation, 1 rad plausible step,
    /// 2^16 counts, 0.5 mm calibration tolerance.
    fn default() -> Self {
        let fdi = FdiOptions::default();
        let feedback = FeedbackOptions::default();
        Self {
            ts: feedback.ts,
            newton: NewtonOptions::default(),
            gain: feedback.gain,
            compensate_lead: feedback.compensate_lead,
            max_drive_step: feedback.max_drive_step,
            counts: fdi.counts,
            calibration_tolerance: fdi.calibration_tolerance,
        }
    }
}

/// An estimator of any method, owning its robot (an `Arc`): what [`Method::build`] returns.
/// It is `Send`, so it can move to a real-time thread, and a user's controller can store it.
#[derive(Debug, Clone)]
#[non_exhaustive]
pub enum Estimator {
    /// [`Method::Newton`].
    Newton(Newton),
    /// [`Method::NewtonX`].
    NewtonX(NewtonReduced),
    /// [`Method::NewtonFdi`] (boxed: it holds n - 1 further solvers).
    NewtonFdi(Box<FaultTolerant>),
    /// [`Method::Feedforward`].
    Feedforward(Feedforward),
    /// [`Method::Feedback`].
    Feedback(Feedback),
}

impl Estimator {
    /// The method of this estimator.
    #[must_use]
    pub fn method(&self) -> Method {
        match self {
            Estimator::Newton(_) => Method::Newton,
            Estimator::NewtonX(_) => Method::NewtonX,
            Estimator::NewtonFdi(_) => Method::NewtonFdi,
            Estimator::Feedforward(_) => Method::Feedforward,
            Estimator::Feedback(_) => Method::Feedback,
        }
    }

    /// The estimator behind the trait.
    #[must_use]
    pub fn as_dyn(&self) -> &dyn DirectKinematics {
        match self {
            Estimator::Newton(e) => e,
            Estimator::NewtonX(e) => e,
            Estimator::NewtonFdi(e) => e.as_ref(),
            Estimator::Feedforward(e) => e,
            Estimator::Feedback(e) => e,
        }
    }

    /// The estimator behind the trait, mutably.
    pub fn as_dyn_mut(&mut self) -> &mut dyn DirectKinematics {
        match self {
            Estimator::Newton(e) => e,
            Estimator::NewtonX(e) => e,
            Estimator::NewtonFdi(e) => e.as_mut(),
            Estimator::Feedforward(e) => e,
            Estimator::Feedback(e) => e,
        }
    }

    #[cfg(feature = "std")]
    /// Whether two runs of this estimator over the same samples from different states come
    /// together bit for bit, so that [`super::batch::run`] may start later parts of a log on other
    /// cores and check where they meet the exact run: the feedback estimator with every gain
    /// above 0 (its error contracts by about 1 - k Ts a sample).
    pub(crate) fn merges(&self) -> bool {
        match self {
            Estimator::Feedback(e) => e.contracts(),
            _ => false,
        }
    }

    #[cfg(feature = "std")]
    /// Whether [`Estimator::step_two`] steps two of these estimators at once on this processor
    /// (interleaved, the two-pose AVX kernel), rather than one after the other.
    pub(crate) fn pairs(&self) -> bool {
        match self {
            Estimator::Feedback(e) => e.pairs(),
            _ => false,
        }
    }

    #[cfg(feature = "std")]
    /// Whether `other` holds bit for bit this estimator's state (for [`Estimator::merges`]'s
    /// methods; `false` for the others).
    pub(crate) fn same_state(&self, other: &Estimator) -> bool {
        match (self, other) {
            (Estimator::Feedback(a), Estimator::Feedback(b)) => a.same_state(b),
            _ => false,
        }
    }

    #[cfg(feature = "std")]
    /// `a.step(sa)` and `b.step(sb)`, with their bits: two feedback estimators of the same robot
    /// step at once, interleaved (`Feedback::step_two`); others one after the other.
    pub(crate) fn step_two(
        a: &mut Estimator,
        b: &mut Estimator,
        sa: &Sample<'_>,
        sb: &Sample<'_>,
    ) -> (Status, Status) {
        match (a, b) {
            (Estimator::Feedback(a), Estimator::Feedback(b)) => Feedback::step_two(a, b, sa, sb),
            (a, b) => (a.step(sa), b.step(sb)),
        }
    }

    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Arc<Robot> {
        match self {
            Estimator::Newton(e) => e.robot(),
            Estimator::NewtonX(e) => e.robot(),
            Estimator::NewtonFdi(e) => e.robot(),
            Estimator::Feedforward(e) => e.robot(),
            Estimator::Feedback(e) => e.robot(),
        }
    }

    /// The first sample of a run: the estimate set to `start` with `q` as its sample; Newton's
    /// family then solves that sample (from `start`), the estimators keep `start` as their first
    /// output. The one definition of a run's first row for every caller.
    pub fn start(&mut self, start: Pose, sample: &Sample<'_>) -> Status {
        self.reset(start, sample.q);
        if self.method().solves_each_sample() {
            self.step(sample)
        } else {
            match super::first_non_finite(sample.q) {
                Some(drive) => Status::NonFinite { drive },
                None => Status::Updated,
            }
        }
    }
}

impl DirectKinematics for Estimator {
    fn name(&self) -> &'static str {
        self.method().name()
    }
    fn reset(&mut self, pose: Pose, q: &[Real]) {
        self.as_dyn_mut().reset(pose, q);
    }
    // (the two calls of every sample by a direct call, not through `as_dyn`'s table)
    fn step(&mut self, sample: &Sample<'_>) -> Status {
        match self {
            Estimator::Newton(e) => e.step(sample),
            Estimator::NewtonX(e) => e.step(sample),
            Estimator::NewtonFdi(e) => e.step(sample),
            Estimator::Feedforward(e) => e.step(sample),
            Estimator::Feedback(e) => e.step(sample),
        }
    }
    fn pose(&self) -> Pose {
        match self {
            Estimator::Newton(e) => e.pose(),
            Estimator::NewtonX(e) => e.pose(),
            Estimator::NewtonFdi(e) => e.pose(),
            Estimator::Feedforward(e) => e.pose(),
            Estimator::Feedback(e) => e.pose(),
        }
    }
    fn velocity(&self) -> Option<Pose> {
        self.as_dyn().velocity()
    }
    fn acceleration(&self) -> Option<Pose> {
        self.as_dyn().acceleration()
    }
}
