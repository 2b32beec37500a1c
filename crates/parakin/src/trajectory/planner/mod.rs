//! Planning: from segments to a time-parameterised trajectory sampled at t = k Ts (eq. 15), in a
//! streaming fashion (memory bounded by the look-ahead, not by the path's length).
//!
//! **Explicit segments** (the paper's formulation): T = max(2s/(v_i+v_f), 2 dpsi/(omega_i+omega_f))
//! (eq. 6) rounded up to a whole multiple of Ts; s(t) and psi(t) follow the acceleration polynomial
//! (eqs. 7–14) over the same T, as the quintic where the rounding or the other coordinate's longer
//! time requires it (`time_law`). Their end speeds are fixed; a corner at a non-zero fixed speed is
//! an error.
//!
//! **Feed segments: look-ahead over the whole path.** The path is cut into *cells* along its arc
//! length. Each cell has a speed cap — the smallest over the cell of the feed, `limits.speed`,
//! the centripetal limit sqrt(accel / |kappa(s)|) with the *local* curvature, omega / |psi'(s)|,
//! and, with a robot and drive limits, qd_max / |g_i(s)| — and an acceleration cap (accel, and the
//! shares of alpha and of the drive accelerations that the tangential acceleration may use; see
//! below). A change of speed v_a -> v_b over a distance ds by the paper's polynomial with zero
//! border accelerations (eq. 9 with a(0) = a(T) = 0, T = 2 ds / (v_a + v_b) from eq. 6) peaks at
//! 1.5 |v_b - v_a| / T = 0.75 |v_b^2 - v_a^2| / ds in acceleration: in the (s, v^2) plane a ramp at
//! the limit is a line of slope (4/3) a_max. The node speeds between cells are the largest that
//! a forward pass (from each node, how fast the robot can be after accelerating) and a backward
//! pass (how fast it may be and still slow down for every later cap, however many segments ahead,
//! down to the stop at the end) allow. A full ramp from v_a to v_b takes 1.5 |v_b - v_a| / a_max,
//! as long as a constant acceleration of (2/3) a_max would: that factor is the price of the
//! continuous acceleration against a time-optimal (bang-bang) profile.
//!
//! **Ramps over many cells, and the jerk.** A polynomial's acceleration is zero at its ends, so a
//! chain of cells each changing the speed by its own polynomial makes the acceleration rise and
//! fall once a cell: on short cells (a blend on a short CAM move) within a period or two, which
//! the samples see as steps. Every change of speed is therefore held within a jerk bound (the
//! path's `jerk` where it sets a lower one, else accel / Ts, so that the acceleration changes by
//! at most `accel` from one sample to the next and is linear within a period: read at Ts / 10 it
//! changes ten times less), with the jerk of the curvature (kappa^2 + |kappa_s|) v^3 as a speed
//! cap ([`Cell::ramp_length`]). And the passes carry a change of speed over many cells as one
//! polynomial ([`Run`]): at each node the faster of the cell after it alone and of the ramp under
//! way taken on through it. The forward pass's ramps start where a cap stops one; the backward
//! pass's end where the next begins, and it ignores the forward speeds (a node a pretended stop
//! at the look-ahead's end does not slow is final only if no faster end could slow it either).
//! The pieces then follow the passes' ramps: rising, to where the forward ramp from the run's
//! start ends; falling, to where the backward ramp that made the start's speed ends; level, as
//! far as the speed stays (`run_end`). The jerk of a polynomial is 6 |v_b - v_a| / T^2 at its
//! ends; the plan reports the largest change of acceleration between samples
//! ([`PlanSummary::max_sampled_jerk`]).
//!
//! **Streaming.** Cells enter a look-ahead window as segments arrive. A backward pass from a
//! pretended stop at the window's end is pessimistic; every node where it does not lower the
//! forward speed is final (no later constraint can reach it), and the cells before it leave the
//! window as polynomials, then as samples. The window spans about the stopping distance, so
//! memory does not grow with the path.
//!
//! **Orientation.** Along a feed segment psi follows the path, not the clock: psi(s) = psi_a +
//! dpsi h(sigma), sigma the fraction of the segment's (unblended) length, h = 10 sigma^3 -
//! 15 sigma^4 + 6 sigma^5 (zero slope and curvature at both ends, like the quintic of eq. 9's
//! completion). Then omega = psi'(s) v and alpha = psi''(s) v^2 + psi'(s) a: the omega limit
//! caps v, and alpha is split in half between the v^2 part (a speed cap) and the a part (an
//! acceleration cap). A segment without length (a pure rotation) is a stop with a rest-to-rest
//! turn in time, as fast as omega and alpha allow.
//!
//! **Drive limits** (with a robot): q' = J1 x' = v g(s) and q'' = J1 x'' + J1' x' = a g(s) +
//! v^2 h(s) (eq. 23), with g = J1 (T, psi') and h = J1 (kappa N, psi'') + J1'(T, psi') (T, psi').
//! |q_i'| <= qd_max caps v; |q_i''| <= qdd_max is split in half like alpha.
//!
//! **Corners.** With `tolerance` = 0 a junction whose tangent turns by more than
//! [`CORNER_TOLERANCE`] is an exact stop. With `tolerance` > 0 it is replaced by a
//! curvature-continuous blend (`blend.rs`) within the tolerance, passed as fast as the caps
//! allow; where the blend would leave the path by less than [`BLEND_MIN_DEVIATION`] the segments
//! join without one; a reversal (a turn above [`MAX_BLEND_TURN`]) stays a stop. Each blend takes
//! at most half of each neighbouring segment, so blends never overlap. Where a tangent-continuous
//! junction joins different curvatures (a line into an arc), the normal acceleration must jump:
//! the node speed is capped so that the jump v^2 |kappa_after - kappa_before| is at most `accel`,
//! and each jump is reported; `stop_at_curvature_jumps` stops there instead.
//!
//! **Time.** The polynomials last what eq. (6) gives, not whole periods (rounding each ramp up to
//! whole periods made short ramps overshoot their caps: short moves at a low feed went faster than it). Every stop
//! lasts until the next sampling instant, so that a sample sees the robot at rest there and
//! explicit segments keep starting on whole periods.

use crate::error::{PlanError, Refusal};
use crate::math::{DIVISION_GUARD, TIME_EPS};
use std::collections::VecDeque;
use std::sync::Arc;

use super::blend::corner_blend;
use super::geometry::{Geometry, turn_angle};
use super::path::{Limits, Motion, PathSpec, SegmentSpec, Timing};
use super::time_law::{Profile, paper_time, samples_for};
use crate::dynamics::{CapsFault, Dynamics, TorqueCaps};
use crate::error::{Error, Result};
use crate::kinematics::{jacobian_row, leg_ik, leg_rate};
use crate::math::{Pose, Real, perp};
use crate::model::Robot;

/// Tangent turn above which a junction is a corner \[rad\].
pub(crate) const CORNER_TOLERANCE: Real = 1e-6;
/// Curvature difference above which a junction's normal acceleration jumps \[1/m\].
pub(crate) const CURVATURE_TOLERANCE: Real = 1e-9;
/// A blend that would leave the path by less than this is left out: the segments join \[m\].
pub(crate) const BLEND_MIN_DEVIATION: Real = 1e-9;
/// Corners that turn by more than this (nearly a reversal) are exact stops \[rad\].
pub(crate) const MAX_BLEND_TURN: Real = 179.0 * core::f64::consts::PI / 180.0;
/// Share of the alpha and drive-acceleration limits that the v^2 terms may use (the rest is the
/// tangential acceleration's).
const SPEED_SHARE: Real = 0.5;
/// Peak velocity factor of a rest-to-rest quintic: max s' = 1.875 s / T.
const QUINTIC_PEAK_SPEED: Real = 1.875;
/// Peak acceleration factor of a rest-to-rest quintic: max |s''| = (10 / sqrt 3) s / T^2.
const QUINTIC_PEAK_ACCEL: Real = 5.773_502_691_896_258;
/// The most cells one span is cut into.
const MAX_CELLS: usize = 4096;
/// Relative curvature change per cell along a spiral (so that the speed follows it to ~1 %),
/// down to cells of two periods at the feed.
const SPIRAL_CELL_CHANGE: Real = 0.01;
/// Cells per cubic piece and per blend.
const CELLS_PER_CUBIC: usize = 32;
const CELLS_PER_BLEND: usize = 16;
/// Cells along a segment that turns the platform.
const CELLS_TURNING: usize = 32;
/// Cell length where drive limits apply (J1 changes over centimetres) \[m\].
const DRIVE_CELL: Real = 2e-3;
/// The most orientation between two probes of a cell's drive and torque limits \[rad\].
const PSI_PROBE: Real = 5e-3;
/// Spans shorter than this are left out (what rounding leaves of a segment that its two blends
/// consumed) \[m\].
const MIN_SPAN: Real = 1e-12;
/// Instants (intervals) at which a piece's jerk in the plane is evaluated for the summary.
const PATH_JERK_INSTANTS: usize = 8;
/// Share of the jerk limit that the curvature's terms (kappa^2 + |kappa_s|) v^3 may use at a
/// cell's speed cap (the rest is what lets the speed change there).
const JERK_SPEED_SHARE: Real = 0.9;
/// With a jerk limit, the step of the normal acceleration at a curvature jump is at most this
/// share of jerk x Ts (what one period of the limit allows, with room for the jerk of the speed
/// changes beside it, whose share is halved in the two cells that meet there).
const JUMP_JERK_SHARE: Real = 0.4;
/// The fewest periods over which the acceleration may change by `accel` (the jerk bound
/// accel / (this Ts) of `PieceMaker::jerk_bound`, where the path sets no lower jerk limit).
const SAMPLED_RAMP_PERIODS: Real = 1.0;
/// Bisection steps for the speeds and peaks under a jerk limit (2^-60 of the bracket).
const JERK_BISECTIONS: usize = 60;
/// Newton steps for a cell's fastest speed under a jerk bound (a few settle it).
const JERK_NEWTON_STEPS: usize = 12;
/// Jumps listed in a streaming plan's summary (all are counted).
pub const LISTED_JUMPS: usize = 20;

/// How psi moves over a piece.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PsiLaw {
    /// Along the path: psi(s) = psi_a + dpsi h((s - from) / (to - from)), constant outside
    /// [from, to] (s the arc length on the piece's curve; h the quintic smoothstep).
    Along {
        /// psi at `from` \[rad\].
        psi_a: Real,
        /// Change over [from, to] \[rad\].
        dpsi: Real,
        /// Start of the turn on the curve \[m\].
        from: Real,
        /// End of the turn on the curve \[m\].
        to: Real,
    },
    /// In time: psi(t) = psi0 + the profile at the piece's local time (eqs. 11–14).
    Timed {
        /// psi at the piece's start \[rad\].
        psi0: Real,
        /// The profile.
        profile: Profile,
    },
}

/// The quintic smoothstep h(sigma) = 10 sigma^3 - 15 sigma^4 + 6 sigma^5 and its two derivatives.
fn smoothstep(sigma: Real) -> (Real, Real, Real) {
    let x = sigma.clamp(0.0, 1.0);
    let x2 = x * x;
    (
        x2 * x * (10.0 + x * (-15.0 + 6.0 * x)),
        30.0 * x2 * (1.0 - x) * (1.0 - x),
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    )
}

impl PsiLaw {
    /// (psi, dpsi/ds, d2psi/ds2) at arc length `s` (Along); (psi0, 0, 0) for Timed.
    fn along(&self, s: Real) -> (Real, Real, Real) {
        match *self {
            PsiLaw::Along { psi_a, dpsi, from, to } => {
                let l = to - from;
                if dpsi == 0.0 || l <= 0.0 {
                    return (psi_a + if l <= 0.0 && s >= to { dpsi } else { 0.0 }, 0.0, 0.0);
                }
                let (h, h1, h2) = smoothstep((s - from) / l);
                let inside = s > from && s < to;
                (
                    psi_a + dpsi * h,
                    if inside { dpsi * h1 / l } else { 0.0 },
                    if inside { dpsi * h2 / (l * l) } else { 0.0 },
                )
            }
            PsiLaw::Timed { psi0, .. } => (psi0, 0.0, 0.0),
        }
    }

    fn turns(&self) -> bool {
        matches!(*self, PsiLaw::Along { dpsi, .. } if dpsi != 0.0)
    }
}

/// A point in time on the sampling grid: `k` whole periods and a fraction \[s\] (0 <= frac < Ts).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Clock {
    /// Whole periods.
    pub k: u64,
    /// The remainder \[s\].
    pub frac: Real,
}

impl Clock {
    /// Time \[s\].
    #[must_use]
    pub fn t(&self, ts: Real) -> Real {
        self.k as Real * ts + self.frac
    }

    /// Local time of sample `k` after this instant \[s\] (negative before it).
    #[must_use]
    pub fn since(&self, k: u64, ts: Real) -> Real {
        if k >= self.k {
            (k - self.k) as Real * ts - self.frac
        } else {
            -((self.k - k) as Real * ts) - self.frac
        }
    }

    fn advance(&mut self, duration: Real, ts: Real) {
        let total = self.frac + duration;
        let mut m = (total / ts).floor();
        let mut rem = total - m * ts;
        // a remainder within TIME_EPS of a period is that period
        if ts - rem <= TIME_EPS {
            m += 1.0;
            rem = 0.0;
        }
        if rem <= TIME_EPS {
            rem = 0.0;
        }
        self.k += m.max(0.0) as u64;
        self.frac = rem.max(0.0);
    }
}

/// One polynomial piece of the trajectory: the arc length s = s0 + profile(tau) on `curve`, the
/// orientation by `psi`, from `start` for `duration`.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanPiece {
    /// Where it starts.
    pub start: Clock,
    /// Duration \[s\].
    pub duration: Real,
    /// The curve it moves along.
    pub curve: Arc<Geometry>,
    /// Arc length on the curve at the start \[m\].
    pub s0: Real,
    /// The path parameter's profile (eq. 9 or its quintic completion).
    pub profile: Profile,
    /// The orientation.
    pub psi: PsiLaw,
    /// Segment number, 1-based.
    pub segment: usize,
    /// Source line.
    pub line: usize,
    /// What kind of move.
    pub motion: Motion,
}

impl PlanPiece {
    fn psi_at_rest(&self) -> bool {
        match self.psi {
            PsiLaw::Timed { profile, .. } => profile.v_end == 0.0,
            PsiLaw::Along { .. } => true,
        }
    }

    /// The sample at local time `tau` (clamped to the piece), at global time `t`.
    #[must_use]
    pub fn eval(&self, tau: Real, t: Real) -> TrajectorySample {
        let tau = tau.clamp(0.0, self.duration);
        let (s, v, a) = self.profile.eval(tau);
        let sc = self.s0 + s;
        let f = self.curve.frame(sc);
        let (psi, omega, alpha) = match self.psi {
            PsiLaw::Timed { psi0, profile } => {
                let (d, w, al) = profile.eval(tau);
                (psi0 + d, w, al)
            }
            law => {
                let (p, p1, p2) = law.along(sc);
                (p, p1 * v, p2 * v * v + p1 * a)
            }
        };
        let vel = f.tangent * v;
        // x'' = T s'' + N kappa s'^2: the centripetal term included
        let acc = f.tangent * a + perp(&f.tangent) * (f.curvature * v * v);
        TrajectorySample {
            t,
            pose: Pose::new(f.point.x, f.point.y, psi),
            velocity: Pose::new(vel.x, vel.y, omega),
            acceleration: Pose::new(acc.x, acc.y, alpha),
            segment: self.segment,
            line: self.line,
            motion: self.motion,
        }
    }

    /// The largest |jerk| of the path parameter over the piece \[m/s^3\] (exact).
    #[must_use]
    pub fn max_jerk(&self) -> Real {
        let [a1, a2, a3] = self.profile.a;
        let t_end = self.profile.duration;
        let j = |t: Real| (a1 + t * (2.0 * a2 + t * 3.0 * a3)).abs();
        let mut m = j(0.0).max(j(t_end));
        if a3 != 0.0 {
            let tv = -a2 / (3.0 * a3);
            if tv > 0.0 && tv < t_end {
                m = m.max(j(tv));
            }
        }
        m
    }
}

impl PlanPiece {
    /// The largest |x'''| of the path (the jerk vector in the plane) over the piece, evaluated at
    /// nine instants \[m/s^3\]: with T, N the path's unit tangent and normal,
    /// x''' = (s''' - kappa^2 v^3) T + (3 kappa v a + kappa_s v^3) N (kappa_s = d kappa / ds).
    #[must_use]
    pub fn max_path_jerk(&self) -> Real {
        let [a1, a2, a3] = self.profile.a;
        let dur = self.profile.duration;
        let mut m: Real = 0.0;
        for q in 0..=PATH_JERK_INSTANTS {
            let t = dur * q as Real / PATH_JERK_INSTANTS as Real;
            let (s, v, a) = self.profile.eval(t);
            let j = a1 + t * (2.0 * a2 + t * 3.0 * a3);
            let (k, ks) = curvature_and_slope(&self.curve, self.s0 + s);
            let tangential = j - k * k * v * v * v;
            let normal = 3.0 * k * v * a + ks * v * v * v;
            m = m.max(tangential.hypot(normal));
        }
        m
    }
}

/// The curvature kappa and its slope d kappa / ds at arc length `s` of `curve`: exact for lines,
/// arcs, cubics and blends, a central difference along a spiral.
pub(crate) fn curvature_and_slope(curve: &Geometry, s: Real) -> (Real, Real) {
    match curve {
        Geometry::Line(_) => (0.0, 0.0),
        Geometry::Spiral(sp) if sp.is_arc() => (curve.frame(0.0).curvature, 0.0),
        Geometry::Cubic(c) => c.curvature_slope(s),
        Geometry::Blend(b) => b.curvature_slope(s),
        Geometry::Spiral(_) => {
            let len = curve.length();
            let h = 1e-6 * len.max(1e-9);
            let (lo, hi) = ((s - h).max(0.0), (s + h).min(len));
            let k = curve.frame(s).curvature;
            let ks = if hi > lo {
                (curve.frame(hi).curvature - curve.frame(lo).curvature) / (hi - lo)
            } else {
                0.0
            };
            (k, ks)
        }
    }
}

/// D (v0 + v1) = (vm - vl) (vm + vl)^2 of a ramp between a lower speed vl and a higher vm, or
/// where vl < vm / 3 its largest value over vl' >= vl, 32/27 vm^3: the smallest bound that does not
/// grow as vl rises. The planner's passes need that: a node that a pretended stop at the end of
/// the look-ahead does not slow is final only if no later speed above zero can slow it either
/// (with the exact term, slowing to a small speed would need more jerk than stopping).
fn ramp_cube(v0: Real, v1: Real) -> Real {
    let (vl, vm) = (v0.min(v1), v0.max(v1));
    if vl < vm / 3.0 { 32.0 / 27.0 * vm * vm * vm } else { (vm - vl) * (vm + vl) * (vm + vl) }
}

/// A jump of the normal acceleration at a junction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurvatureJump {
    /// Time of the junction \[s\].
    pub t: Real,
    /// The segment that starts there (1-based).
    pub segment: usize,
    /// |v^2 (kappa_after - kappa_before)| \[m/s^2\].
    pub size: Real,
}

/// One trajectory sample (the trajectory CSV's columns, with the segment, source line and motion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectorySample {
    /// t = k Ts \[s\].
    pub t: Real,
    /// (x, y, psi).
    pub pose: Pose,
    /// (vx, vy, omega).
    pub velocity: Pose,
    /// (ax, ay, alpha).
    pub acceleration: Pose,
    /// Segment number, 1-based.
    pub segment: usize,
    /// Source line of the segment (0 if none).
    pub line: usize,
    /// What kind of move.
    pub motion: Motion,
}

/// What the planner did, for the summary on stderr.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlanSummary {
    /// Segments planned.
    pub segments: usize,
    /// Length of the planned path, blends included \[m\].
    pub length: Real,
    /// Duration \[s\] (the last sample's time).
    pub duration: Real,
    /// Corners replaced by blends.
    pub blends: usize,
    /// Corners passed at rest (exact stops), not counting the start and the end.
    pub exact_stops: usize,
    /// Junctions joined without a blend because their turn was below the tolerances.
    pub joined: usize,
    /// The largest deviation of a blend from the programmed path \[m\].
    pub max_deviation: Real,
    /// The largest corner tolerance a blend was made within \[m\] (G-code's G64 P may set it
    /// per block).
    pub max_tolerance: Real,
    /// Number of jumps of the normal acceleration.
    pub jump_count: usize,
    /// The jumps (all of them for [`Plan`], the first [`LISTED_JUMPS`] for a stream).
    pub jumps: Vec<CurvatureJump>,
    /// The largest |jerk| of the path parameter s''' \[m/s^3\] (exact).
    pub max_jerk: Real,
    /// The largest |x'''| of the path in the plane, the curvature's share included \[m/s^3\]
    /// (evaluated at five instants of every piece).
    pub max_path_jerk: Real,
    /// Polynomial pieces of the trajectory.
    pub pieces: u64,
    /// The largest change of the acceleration in the plane between consecutive samples, per
    /// period: max |a(t_k+1) - a(t_k)| / Ts \[m/s^3\], what the samples show (kept by
    /// [`PlanStream`] as it samples; a [`Plan`] gives it by [`Plan::sampled_jerk`]).
    pub max_sampled_jerk: Real,
}

/// Planner inputs besides the segments.
#[derive(Debug, Clone)]
pub struct PlanOptions {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// Start pose, at rest.
    pub start: Pose,
    /// The limits.
    pub limits: Limits,
    /// Stop where the curvature jumps.
    pub stop_at_curvature_jumps: bool,
    /// The robot, for the drive limits.
    pub robot: Option<Arc<Robot>>,
    /// Keep every drive's torque within its `torque_limit` (and above `limits.torque_min`), the
    /// torques of the dynamics model (eqs. 1-3) split optimally among the drives
    /// ([`crate::dynamics::Distribution::Optimal`], or `BacklashFree` with a `torque_min`;
    /// needs `robot`).
    pub torques: bool,
    /// How many jumps to list (all are counted).
    pub listed_jumps: usize,
}

impl PlanOptions {
    /// The options of `path` at `ts`, without a robot.
    #[must_use]
    pub fn of(path: &PathSpec, ts: Real) -> Self {
        Self {
            ts,
            start: path.start,
            limits: path.limits,
            stop_at_curvature_jumps: path.stop_at_curvature_jumps,
            robot: None,
            torques: false,
            listed_jumps: usize::MAX,
        }
    }
}

fn refused(place: &str, why: Refusal) -> Error {
    Error::Plan(PlanError::Refused { place: place.to_string(), why })
}

/// The torque caps at one probe of `place`: [`Dynamics::torque_caps`] for the path direction
/// `w` and the terms `ws` of its derivative, its faults as the planner's refusals (a pose where
/// they cannot be evaluated; a preload, or gravity, that the drives cannot hold there at rest).
fn probe_torque_caps(
    dynamics: &Dynamics,
    pose: &Pose,
    w: &Pose,
    ws: &[Pose],
    torque_min: Real,
    place: &str,
) -> Result<TorqueCaps> {
    let at = [pose.x, pose.y, pose.z];
    let caps = dynamics
        .torque_caps(pose, w, ws, torque_min)
        .map_err(|e| refused(place, Refusal::DriveLimitsUnevaluable { pose: at, cause: Box::new(e) }))?;
    caps.map_err(|CapsFault::AtRest { largest_preload }| {
        refused(place, Refusal::Torques { pose: at, torque_min, largest_preload })
    })
}

/// Shortest time of a rest-to-rest quintic turn of `dpsi` within the limits \[s\].
fn psi_time(dpsi: Real, limits: &Limits) -> Real {
    let d = dpsi.abs();
    (QUINTIC_PEAK_SPEED * d / limits.omega).max((QUINTIC_PEAK_ACCEL * d / limits.alpha).sqrt())
}

// ---------------------------------------------------------------------------------------------
// Spans and cells

#[derive(Debug, Clone, Copy, PartialEq)]
enum SpanKind {
    /// Feed motion at a feed speed (already capped by limits.speed).
    Feed { feed: Real },
    /// The paper's explicit segment.
    Explicit { v_end: Real, omega_start: Real, omega_end: Real, psi0: Real, dpsi: Real },
    /// At rest for a duration (a dwell, or a pure rotation with its profile).
    Hold { samples: u64, psi0: Real, turn: Option<Profile> },
}

/// A stretch of one curve with one law of motion.
#[derive(Debug, Clone)]
struct Span {
    curve: Arc<Geometry>,
    sa: Real,
    sb: Real,
    psi: PsiLaw,
    kind: SpanKind,
    segment: usize,
    line: usize,
    motion: Motion,
    place: Arc<str>,
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    span: u64,
    s0: Real,
    s1: Real,
    cap: Real,
    acc: Real,
    feed: bool,
    /// The span's only cell: its speed may rise above both node speeds inside it (ramp up,
    /// cruise, ramp down: exact for a constant cap). Cells of spans cut finer follow their node
    /// speeds, so that a cap that varies along the span gives no bumps.
    whole: bool,
    /// The largest |kappa| over the cell \[1/m\] (for the jerk's cross term 3 kappa v a).
    kappa: Real,
    /// The largest kappa^2 + |kappa_s| over the cell \[1/m^2\]: times v^3, the jerk of the
    /// curvature at speed v.
    k3: Real,
    /// The jerk limit over the cell \[m/s^3\] (halved beside a curvature jump); infinite
    /// without one.
    jerk: Real,
    /// With torque limits: the tangential acceleration the drives' torques allow, by speed
    /// ([`Cell::acc_at`]); infinite without.
    torques: TorqueCaps,
}

impl Cell {
    /// The one cell of a span timed by itself (an explicit segment, a hold): not a feed, no
    /// limits of the feed passes but its speed `cap`.
    fn timed(span: u64, s0: Real, s1: Real, cap: Real) -> Self {
        Self {
            span,
            s0,
            s1,
            cap,
            acc: Real::INFINITY,
            feed: false,
            whole: true,
            kappa: 0.0,
            k3: 0.0,
            jerk: Real::INFINITY,
            torques: TorqueCaps::NONE,
        }
    }

    /// The tangential acceleration the cell allows at speeds up to `vm`: `acc`, and what the
    /// drives' torques leave ([`TorqueCaps::accel_at`]: below every facet's bound).
    fn acc_at(&self, vm: Real) -> Real {
        self.acc.min(self.torques.accel_at(vm))
    }

    fn len(&self) -> Real {
        self.s1 - self.s0
    }
    /// The fastest speed from `v` by the acceleration's bound alone: sqrt(v^2 + (4/3) a ds)
    /// with a = `acc`, and with the torques' a(w) = A (1 - theta w / V - (1 - theta) w^2 / V^2)
    /// the root of (1 + q (1 - theta) / V^2) w^2 + (q theta / V) w - (v^2 + q), q = (4/3) A ds.
    /// Never below `v`.
    fn accel_reach(&self, v: Real) -> Real {
        let q = self.len() / 0.75;
        let mut w = (v * v + self.acc * q).sqrt();
        let t = &self.torques;
        if t.accel.is_finite() {
            let q = t.accel * q;
            let (a, b) = if t.speed.is_finite() {
                (1.0 + q * (1.0 - t.friction) / (t.speed * t.speed), q * t.friction / t.speed)
            } else {
                (1.0, 0.0)
            };
            let c = v * v + q;
            // w = (-b + sqrt(b^2 + 4 a c)) / (2 a), without cancellation
            w = w.min(2.0 * c / (b + (b * b + 4.0 * a * c).sqrt()));
        }
        w.max(v)
    }

    /// The shortest distance over which one polynomial of eq. (9) with zero border accelerations
    /// changes the speed from `v0` to `v1` within the cell's acceleration and jerk. With
    /// D = |v1^2 - v0^2| over d: T = 2 d / (v0 + v1) (eq. 6), the peak acceleration
    /// 1.5 |v1 - v0| / T = 0.75 D / d, and the jerk 6 |v1 - v0| / T^2 = 1.5 D (v0 + v1) / d^2 at
    /// the ends. The jerk in the plane, (s_ttt - kappa^2 v^3) T + (3 kappa v a + kappa_s v^3) N,
    /// is at most |s_ttt| + 3 kappa v |a| + (kappa^2 + |kappa_s|) v^3, which with
    /// v <= vm = max(v0, v1) gives A / d^2 + B / d <= j - k3 vm^3 with A = 1.5 D (v0 + v1) and
    /// B = 2.25 kappa vm D. So d is the larger of 0.75 D / acc and that root (infinite where the
    /// curvature's jerk alone uses the limit up). D (v0 + v1) is taken as its envelope
    /// [`ramp_cube`], so that the length never grows as the lower speed rises.
    fn ramp_length(&self, v0: Real, v1: Real) -> Real {
        self.ramp_length_by(v0, v1, ramp_cube)
    }

    /// [`Cell::ramp_length`] with D (v0 + v1) itself, for the ramps inside a cell whose end
    /// speeds are known (the passes use the envelope).
    fn exact_ramp_length(&self, v0: Real, v1: Real) -> Real {
        self.ramp_length_by(v0, v1, |v0, v1| (v1 * v1 - v0 * v0).abs() * (v0 + v1))
    }

    fn ramp_length_by(&self, v0: Real, v1: Real, cube: fn(Real, Real) -> Real) -> Real {
        let d2 = (v1 * v1 - v0 * v0).abs();
        let vm = v0.max(v1);
        if d2 == 0.0 {
            return 0.0;
        }
        let by_accel = 0.75 * d2 / self.acc_at(vm);
        if !self.jerk.is_finite() {
            return by_accel;
        }
        let left = self.jerk - self.k3 * vm * vm * vm;
        if left <= 0.0 {
            return Real::INFINITY;
        }
        let a = 1.5 * cube(v0, v1);
        let b = 2.25 * self.kappa * vm * d2;
        // 1/d = (-B + sqrt(B^2 + 4 A j)) / (2 A), in the form without cancellation
        let inverse = 2.0 * left / (b + (b * b + 4.0 * a * left).sqrt());
        by_accel.max(1.0 / inverse)
    }

    /// The jerk bound of [`Cell::ramp_length`] for a polynomial from `v0` to `v1` over the
    /// whole cell \[m/s^3\].
    fn ramp_jerk(&self, v0: Real, v1: Real) -> Real {
        let (d2, d, vm) = ((v1 * v1 - v0 * v0).abs(), self.len(), v0.max(v1));
        1.5 * ramp_cube(v0, v1) / (d * d) + 2.25 * self.kappa * vm * d2 / d + self.k3 * vm * vm * vm
    }

    /// The fastest speed the cell reaches from `v` at one end (either way: the bounds are
    /// symmetric in the two speeds): sqrt(v^2 + (4/3) a ds), and under a jerk bound the largest
    /// speed w whose ramp fits the cell. That is the root of g(w) = 1.5 D(v, w) (v + w) / ds^2 +
    /// 2.25 kappa w (w^2 - v^2) / ds + k3 w^3 - jerk ([`Cell::ramp_length`] with d = ds), convex
    /// and rising in w >= v: Newton's steps from the acceleration's bound approach it from above,
    /// and the last step back below it (bisection where they do not settle).
    fn next_speed(&self, v: Real) -> Real {
        let hi = self.accel_reach(v);
        let len = self.len();
        if !self.jerk.is_finite() || self.ramp_length(v, hi) <= len {
            return hi;
        }
        let g = |w: Real| {
            let vm3 = w * w * w;
            1.5 * ramp_cube(v, w) / (len * len)
                + 2.25 * self.kappa * w * (w * w - v * v) / len
                + self.k3 * vm3
                - self.jerk
        };
        let slope = |w: Real| {
            let cube = if v < w / 3.0 { 32.0 / 9.0 * w * w } else { (w + v) * (3.0 * w - v) };
            1.5 * cube / (len * len) + 2.25 * self.kappa * (3.0 * w * w - v * v) / len + 3.0 * self.k3 * w * w
        };
        let mut w = hi;
        for _ in 0..JERK_NEWTON_STEPS {
            let (gw, dg) = (g(w), slope(w));
            if !(gw > 0.0 && dg > 0.0) {
                break;
            }
            let next = (w - gw / dg).max(v);
            if next >= w * (1.0 - 1e-15) {
                break;
            }
            w = next;
        }
        // from above: the root is below w; a step down past it, checked as the passes check
        for _ in 0..4 {
            if self.ramp_length(v, w) <= len {
                return w;
            }
            w = v + (w - v) * (1.0 - 1e-9);
        }
        let (mut lo, mut hi) = (v, w);
        for _ in 0..JERK_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if self.ramp_length(v, mid) <= len {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }
}

#[derive(Debug, Clone, Copy)]
struct Node {
    /// Forward speed (final once finalised).
    v: Real,
    cap: Real,
    fixed: bool,
    /// Curvature difference across the node, if it jumps.
    jump: Option<Real>,
    /// The forward pass's ramp that arrives here and may go on (`None` where one starts here).
    run: Option<Run>,
    /// Where the forward pass's ramp that made `v` started: its span and place on the span's
    /// curve (`None` where no ramp did: a fixed speed, a cap alone).
    from: Option<(u64, Real)>,
}

impl Node {
    fn open(cap: Real) -> Self {
        Self { v: 0.0, cap, fixed: false, jump: None, run: None, from: None }
    }

    fn fixed_at(v: Real) -> Self {
        Self { v, cap: v, fixed: true, jump: None, run: None, from: None }
    }
}

/// A change of speed under way in a pass, as one polynomial of eq. (9) over several cells of one
/// span: from its origin (a node where the acceleration is zero: a cap, a stop, where a span
/// starts), with the tightest limits of its cells. A chain of cells, each its own polynomial,
/// makes the acceleration fall to zero at every cell's end: under a jerk bound it needs far more
/// time than one polynomial through them, so the passes carry the run along and take whichever
/// reaches the faster speed.
#[derive(Debug, Clone, Copy)]
struct Run {
    span: u64,
    /// The origin's place on the span's curve \[m\] and its speed \[m/s\].
    at: Real,
    v0: Real,
    acc: Real,
    jerk: Real,
    kappa: Real,
    k3: Real,
    cap: Real,
    torques: TorqueCaps,
}

impl Run {
    /// A run from speed `v0` at the end `at` of cell `c` (its start or its end), over `c`.
    fn start(v0: Real, at: Real, c: &Cell) -> Self {
        Self {
            span: c.span,
            at,
            v0,
            acc: c.acc,
            jerk: c.jerk,
            kappa: c.kappa,
            k3: c.k3,
            cap: c.cap,
            torques: c.torques,
        }
    }

    /// The run taken over the next cell `c` too, where one polynomial can cross it.
    fn extend(&self, c: &Cell) -> Option<Self> {
        (c.feed && !c.whole && c.span == self.span).then(|| Self {
            acc: self.acc.min(c.acc),
            jerk: self.jerk.min(c.jerk),
            kappa: self.kappa.max(c.kappa),
            k3: self.k3.max(c.k3),
            cap: self.cap.min(c.cap),
            torques: self.torques.tighter(c.torques),
            ..*self
        })
    }

    /// The run as one cell from its origin to `to` (a cell's other end), the cell `c` its template.
    fn as_cell(&self, to: Real, c: &Cell) -> Cell {
        Cell {
            s0: self.at.min(to),
            s1: self.at.max(to),
            cap: self.cap,
            acc: self.acc,
            kappa: self.kappa,
            k3: self.k3,
            jerk: self.jerk,
            torques: self.torques,
            whole: false,
            ..*c
        }
    }

    /// The fastest speed at `to` that one polynomial from the origin reaches (or comes from),
    /// within the run's caps.
    fn reach(&self, to: Real, c: &Cell) -> Real {
        self.as_cell(to, c).next_speed(self.v0).min(self.cap)
    }

    /// Whether one polynomial from the origin's speed to `v` at `to` keeps every limit of the run.
    fn admits(&self, v: Real, to: Real, c: &Cell) -> bool {
        let cell = self.as_cell(to, c);
        self.v0.max(v) <= self.cap * (1.0 + 1e-12)
            && cell.ramp_length(self.v0, v) <= cell.len() * (1.0 + 1e-9)
    }
}

/// Cuts segments into spans and cells and turns finalised cells into pieces.
#[derive(Debug)]
struct PieceMaker<I> {
    segments: I,
    opts: PlanOptions,
    // shaping
    pending: Option<Pending>,
    index: usize,
    at: crate::math::Vector2<Real>,
    psi: Real,
    omega: Real,
    input_done: bool,
    // look-ahead window
    spans: VecDeque<Span>,
    span_base: u64,
    cells: VecDeque<Cell>,
    nodes: VecDeque<Node>,
    since_pass: usize,
    // output
    clock: Clock,
    out: VecDeque<PlanPiece>,
    summary: PlanSummary,
    finished: bool,
    failed: bool,
}

#[derive(Debug)]
struct Pending {
    spec: SegmentSpec,
    curve: Arc<Geometry>,
    index: usize,
    start_trim: Real,
    psi_start: Real,
}

mod cells;
mod passes;
mod stream;
mod window;

pub use stream::{Plan, PlanStream};
