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
//! down to the stop at the end) allow, with that slope. Each cell is then one polynomial of eq. (9)
//! between its node speeds, and runs of cells on one curve that form one monotone ramp (or one
//! cruise) within all their caps are merged into a single polynomial: same time, lower jerk. So
//! the acceleration is continuous everywhere and zero at every polynomial's ends; a full ramp from
//! v_a to v_b takes 1.5 |v_b - v_a| / a_max, as long as a constant acceleration of (2/3) a_max
//! would: that factor is the price of the continuous acceleration against a time-optimal
//! (bang-bang) profile. The jerk of a polynomial is 6 |v_b - v_a| / T^2 at its ends; the plan
//! reports its largest ([`PlanSummary::max_jerk`]).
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

use crate::math::{DIVISION_GUARD, TIME_EPS};
use std::collections::VecDeque;
use std::sync::Arc;

use super::blend::corner_blend;
use super::geometry::{Geometry, turn_angle};
use super::path::{Limits, Motion, PathSpec, SegmentSpec, Timing};
use super::time_law::{Profile, paper_time, samples_for};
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
/// Spans shorter than this are left out (what rounding leaves of a segment that its two blends
/// consumed) \[m\].
const MIN_SPAN: Real = 1e-12;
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
pub struct Piece {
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

impl Piece {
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

impl Piece {
    /// The largest |x'''| of the path (the jerk vector in the plane) over the piece, evaluated at
    /// five instants \[m/s^3\]: with T, N the path's unit tangent and normal,
    /// x''' = (s''' - kappa^2 v^3) T + (3 kappa v a + kappa_s v^3) N (kappa_s = d kappa / ds).
    #[must_use]
    pub fn max_path_jerk(&self) -> Real {
        let [a1, a2, a3] = self.profile.a;
        let dur = self.profile.duration;
        let constant = match &*self.curve {
            Geometry::Line(_) => Some(0.0),
            Geometry::Spiral(sp) if sp.is_arc() => Some(self.curve.frame(0.0).curvature),
            _ => None,
        };
        let len = self.curve.length();
        let mut m: Real = 0.0;
        for q in 0..=4 {
            let t = dur * q as Real / 4.0;
            let (s, v, a) = self.profile.eval(t);
            let j = a1 + t * (2.0 * a2 + t * 3.0 * a3);
            let sc = self.s0 + s;
            let (k, ks) = match constant {
                Some(k) => (k, 0.0),
                None => match &*self.curve {
                    Geometry::Cubic(c) => c.curvature_slope(sc),
                    Geometry::Blend(b) => b.curvature_slope(sc),
                    _ => {
                        let h = 1e-6 * len.max(1e-9);
                        let (lo, hi) = ((sc - h).max(0.0), (sc + h).min(len));
                        let k = self.curve.frame(sc).curvature;
                        let ks = if hi > lo {
                            (self.curve.frame(hi).curvature - self.curve.frame(lo).curvature) / (hi - lo)
                        } else {
                            0.0
                        };
                        (k, ks)
                    }
                },
            };
            let tangential = j - k * k * v * v * v;
            let normal = 3.0 * k * v * a + ks * v * v * v;
            m = m.max(tangential.hypot(normal));
        }
        m
    }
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
            listed_jumps: usize::MAX,
        }
    }
}

fn path_err(place: &str, message: String) -> Error {
    Error::Path { place: place.to_string(), message }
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
}

impl Cell {
    fn len(&self) -> Real {
        self.s1 - self.s0
    }
    /// (4/3) a ds: the largest change of v^2 over the cell.
    fn reach(&self) -> Real {
        self.acc * self.len() / 0.75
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
}

impl Node {
    fn open(cap: Real) -> Self {
        Self { v: 0.0, cap, fixed: false, jump: None }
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
    out: VecDeque<Piece>,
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

impl<I: Iterator<Item = Result<SegmentSpec>>> PieceMaker<I> {
    fn new(segments: I, opts: PlanOptions) -> Result<Self> {
        let ts = opts.ts;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::SamplingPeriod { ts, finite: false });
        }
        opts.limits.validate()?;
        if opts.limits.has_drive_limits() && opts.robot.is_none() {
            return Err(path_err(
                "limits",
                "drive_speed and drive_accel need a robot (PlanOptions::robot) to be checked against".into(),
            ));
        }
        if !opts.start.iter().all(|v| v.is_finite()) {
            return Err(path_err("start", "the start pose must be finite".into()));
        }
        let mut nodes = VecDeque::new();
        nodes.push_back(Node { v: 0.0, cap: 0.0, fixed: true, jump: None });
        Ok(Self {
            segments,
            at: opts.start.xy(),
            psi: opts.start.z,
            opts,
            pending: None,
            index: 0,
            omega: 0.0,
            input_done: false,
            spans: VecDeque::new(),
            span_base: 0,
            cells: VecDeque::new(),
            nodes,
            since_pass: 0,
            clock: Clock::default(),
            out: VecDeque::new(),
            summary: PlanSummary::default(),
            finished: false,
            failed: false,
        })
    }

    /// The next piece, planning as far ahead as it takes.
    fn next_piece(&mut self) -> Option<Result<Piece>> {
        loop {
            if let Some(p) = self.out.pop_front() {
                return Some(Ok(p));
            }
            if self.finished || self.failed {
                return None;
            }
            if let Err(e) = self.advance() {
                self.failed = true;
                return Some(Err(e));
            }
        }
    }

    /// Takes in one more segment (or finishes) and finalises what it can.
    fn advance(&mut self) -> Result<()> {
        if self.input_done {
            self.finish()?;
            return Ok(());
        }
        match self.segments.next() {
            Some(seg) => {
                let seg = seg?;
                self.take(seg)?;
                if self.since_pass >= 256 && self.since_pass * 2 >= self.cells.len() {
                    self.finalise(false)?;
                }
            }
            None => {
                self.input_done = true;
                if let Some(p) = self.pending.take() {
                    self.emit_segment(p, None)?;
                } else if self.index == 0 {
                    return Err(path_err("path", "has no segments".into()));
                }
            }
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        // End at rest (an explicit last segment keeps its v_end).
        let last_explicit =
            self.cells.back().is_some_and(|c| !c.feed) && self.nodes.back().is_some_and(|n| n.fixed);
        if let Some(n) = self.nodes.back_mut()
            && !last_explicit
        {
            n.cap = 0.0;
            n.fixed = true;
            n.v = 0.0;
        }
        self.close_last_node();
        self.finalise(true)?;
        self.summary.duration = self.clock.t(self.opts.ts);
        self.finished = true;
        Ok(())
    }

    // --- shaping: segments to spans ------------------------------------------------------

    fn take(&mut self, spec: SegmentSpec) -> Result<()> {
        self.index += 1;
        self.summary.segments += 1;
        let start = spec.geometry.frame(0.0).point;
        if (start - self.at).norm() > 1e-9 {
            return Err(path_err(
                &spec.place,
                format!(
                    "starts at ({}, {}) but the previous segment ends at ({}, {})",
                    start.x, start.y, self.at.x, self.at.y
                ),
            ));
        }
        self.at = spec.geometry.end();
        let curve = Arc::new(spec.geometry.clone());
        let next = Pending { curve, index: self.index, start_trim: 0.0, psi_start: self.psi, spec };
        self.psi = next.spec.psi_end;
        match self.pending.take() {
            None => self.pending = Some(next),
            Some(prev) => {
                let next = self.emit_segment(prev, Some(next))?;
                self.pending = next;
            }
        }
        Ok(())
    }

    /// Emits the spans of `seg` (trimmed at its end by the junction with `next`), then the
    /// junction; returns `next` with its start trim.
    fn emit_segment(&mut self, seg: Pending, next: Option<Pending>) -> Result<Option<Pending>> {
        let limits = self.opts.limits;
        let l = seg.curve.length();
        let dpsi = seg.spec.psi_end - seg.psi_start;
        let place: Arc<str> = Arc::from(seg.spec.place.as_str());
        let is_feed = |p: &Pending| matches!(p.spec.timing, Timing::Feed { .. }) && p.curve.length() > 0.0;
        // The junction with the next segment.
        enum Junction {
            End,
            Stop,
            Smooth,
            Blend(super::blend::Blend),
        }
        // the corner's tolerance: the smaller of its two segments' (G61/G64 per block)
        let tolerance = next.as_ref().map_or(0.0, |n| {
            seg.spec.tolerance.unwrap_or(limits.tolerance).min(n.spec.tolerance.unwrap_or(limits.tolerance))
        });
        let junction = match &next {
            None => Junction::End,
            Some(n) => {
                let before = seg.curve.frame(l).tangent;
                let after = n.curve.frame(0.0).tangent;
                let angle = turn_angle(&before, &after);
                let zero = l == 0.0 || n.curve.length() == 0.0;
                if !(is_feed(&seg) && is_feed(n)) || zero {
                    if zero || angle > CORNER_TOLERANCE { Junction::Stop } else { Junction::Smooth }
                } else if tolerance == 0.0 {
                    if angle > CORNER_TOLERANCE { Junction::Stop } else { Junction::Smooth }
                } else if angle <= 1e-12 {
                    Junction::Smooth
                } else if angle > MAX_BLEND_TURN {
                    Junction::Stop
                } else {
                    let share = |p: &Pending, len: Real| {
                        let turning = p.spec.psi_end != p.psi_start;
                        len * if turning { 0.25 } else { 0.5 }
                    };
                    let max_trim =
                        share(&seg, l).min(share(n, n.curve.length())).min(l - seg.start_trim).max(0.0);
                    match corner_blend(&seg.curve, &n.curve, tolerance, max_trim) {
                        Some(b) if b.deviation < BLEND_MIN_DEVIATION => Junction::Smooth,
                        Some(b) => Junction::Blend(b),
                        None => Junction::Stop,
                    }
                }
            }
        };
        let end_trim = if let Junction::Blend(b) = &junction { b.trim } else { 0.0 };
        // The segment's own span.
        let (sa, sb) = (seg.start_trim, (l - end_trim).max(seg.start_trim));
        match seg.spec.timing {
            Timing::Explicit { v_end, omega_end } => {
                let span = Span {
                    curve: seg.curve.clone(),
                    sa: 0.0,
                    sb: l,
                    psi: PsiLaw::Timed {
                        psi0: seg.psi_start,
                        profile: Profile::with_duration(0.0, 0.0, 0.0, 0.0),
                    },
                    kind: SpanKind::Explicit {
                        v_end,
                        omega_start: self.omega,
                        omega_end,
                        psi0: seg.psi_start,
                        dpsi,
                    },
                    segment: seg.index,
                    line: seg.spec.line,
                    motion: seg.spec.motion,
                    place: place.clone(),
                };
                self.omega = omega_end;
                self.push_span(span)?;
            }
            Timing::Feed { speed } => {
                if self.omega != 0.0 {
                    return Err(path_err(
                        &place,
                        format!(
                            "a feed segment starts with omega = 0, but the previous segment ends with omega_end = {}",
                            self.omega
                        ),
                    ));
                }
                if l == 0.0 {
                    if dpsi == 0.0 {
                        return Err(path_err(&place, "has neither length nor rotation".into()));
                    }
                    let samples = samples_for(psi_time(dpsi, &limits), self.opts.ts).max(1);
                    let turn = Profile::with_duration(dpsi, 0.0, 0.0, samples as Real * self.opts.ts);
                    self.push_hold(&seg, place.clone(), samples, Some(turn))?;
                } else {
                    let span = Span {
                        curve: seg.curve.clone(),
                        sa,
                        sb,
                        psi: PsiLaw::Along { psi_a: seg.psi_start, dpsi, from: sa, to: sb },
                        kind: SpanKind::Feed { feed: speed.min(limits.speed) },
                        segment: seg.index,
                        line: seg.spec.line,
                        motion: seg.spec.motion,
                        place: place.clone(),
                    };
                    // a body that the blends at both ends consumed (up to rounding) is left out
                    if sb - sa > MIN_SPAN {
                        self.push_span(span)?;
                    }
                }
            }
            Timing::Dwell { seconds } => {
                let samples = samples_for(seconds.max(0.0), self.opts.ts);
                if samples > 0 {
                    self.push_hold(&seg, place.clone(), samples, None)?;
                }
            }
        }
        let mut next = next;
        match junction {
            Junction::End => {}
            Junction::Stop => {
                if l > 0.0 && next.as_ref().is_some_and(|n| n.curve.length() > 0.0) {
                    self.summary.exact_stops += 1;
                }
                let explicit_end = matches!(seg.spec.timing, Timing::Explicit { v_end, .. } if v_end > 0.0);
                if explicit_end {
                    let n = next.as_ref().expect("a junction has a next segment");
                    let before = seg.curve.frame(l).tangent;
                    let after = n.curve.frame(0.0).tangent;
                    let Timing::Explicit { v_end, .. } = seg.spec.timing else { unreachable!() };
                    return Err(path_err(
                        &place,
                        format!(
                            "ends at a corner (the tangent turns by {:.3} deg) with v_end = {} m/s: the velocity would jump; use v_end = 0",
                            turn_angle(&before, &after).to_degrees(),
                            v_end
                        ),
                    ));
                }
                if let Some(n) = self.nodes.back_mut() {
                    n.cap = 0.0;
                }
            }
            Junction::Smooth => {
                let n = next.as_ref().expect("a junction has a next segment");
                if is_feed(&seg)
                    && is_feed(n)
                    && turn_angle(&seg.curve.frame(l).tangent, &n.curve.frame(0.0).tangent) > CORNER_TOLERANCE
                {
                    self.summary.joined += 1;
                }
                let dk = (n.curve.frame(0.0).curvature - seg.curve.frame(l).curvature).abs();
                if dk > CURVATURE_TOLERANCE {
                    let stop = self.opts.stop_at_curvature_jumps;
                    if let Some(node) = self.nodes.back_mut() {
                        node.cap = node.cap.min(if stop { 0.0 } else { (limits.accel / dk).sqrt() });
                        node.jump = Some(dk);
                    }
                }
            }
            Junction::Blend(b) => {
                self.summary.blends += 1;
                self.summary.max_deviation = self.summary.max_deviation.max(b.deviation);
                self.summary.max_tolerance = self.summary.max_tolerance.max(tolerance);
                let trim = b.trim;
                let curve = Arc::new(Geometry::Blend(b.curve));
                let len = curve.length();
                let n = next.as_mut().expect("a junction has a next segment");
                n.start_trim = trim;
                let feed = match (seg.spec.timing, n.spec.timing) {
                    (Timing::Feed { speed: a }, Timing::Feed { speed: b }) => a.min(b).min(limits.speed),
                    _ => limits.speed,
                };
                let motion = if seg.spec.motion == Motion::Rapid && n.spec.motion == Motion::Rapid {
                    Motion::Rapid
                } else {
                    Motion::Blend
                };
                self.push_span(Span {
                    curve,
                    sa: 0.0,
                    sb: len,
                    psi: PsiLaw::Along { psi_a: seg.spec.psi_end, dpsi: 0.0, from: 0.0, to: len },
                    kind: SpanKind::Feed { feed },
                    segment: seg.index,
                    line: seg.spec.line,
                    motion,
                    place,
                })?;
            }
        }
        Ok(next)
    }

    fn push_hold(
        &mut self,
        seg: &Pending,
        place: Arc<str>,
        samples: u64,
        turn: Option<Profile>,
    ) -> Result<()> {
        if let Some(n) = self.nodes.back_mut() {
            n.cap = 0.0;
        }
        let l = seg.curve.length();
        self.push_span(Span {
            curve: seg.curve.clone(),
            sa: l,
            sb: l,
            psi: PsiLaw::Timed {
                psi0: seg.psi_start,
                profile: turn.unwrap_or(Profile::with_duration(0.0, 0.0, 0.0, 0.0)),
            },
            kind: SpanKind::Hold { samples, psi0: seg.psi_start, turn },
            segment: seg.index,
            line: seg.spec.line,
            motion: if turn.is_some() { seg.spec.motion } else { Motion::Dwell },
            place,
        })
    }

    // --- cells ---------------------------------------------------------------------------

    fn push_span(&mut self, span: Span) -> Result<()> {
        let id = self.span_base + self.spans.len() as u64;
        self.summary.length += span.sb - span.sa;
        match span.kind {
            SpanKind::Feed { feed } => {
                // a whole blend: cells in its parameter, with their largest curvatures (cheap)
                let ranges: Vec<(Real, Real, Option<Real>)> = match &*span.curve {
                    Geometry::Blend(b) if span.sa == 0.0 && span.sb == b.length() => b
                        .parameter_cells(self.cell_count(&span))
                        .into_iter()
                        .map(|(a, c, k)| (a, c, Some(k)))
                        .collect(),
                    _ => self.cell_bounds(&span).windows(2).map(|w| (w[0], w[1], None)).collect(),
                };
                let n = ranges.len();
                let mut cells = Vec::with_capacity(n);
                for (s0, s1, kmax) in ranges {
                    let (cap, acc) = self.cell_limits(&span, s0, s1, feed, kmax)?;
                    cells.push(Cell { span: id, s0, s1, cap, acc, feed: true, whole: n == 1 });
                }
                self.spans.push_back(span);
                for c in cells {
                    self.push_cell(c, None);
                }
            }
            SpanKind::Explicit { v_end, .. } => {
                let (sa, sb) = (span.sa, span.sb);
                self.spans.push_back(span);
                self.push_cell(
                    Cell {
                        span: id,
                        s0: sa,
                        s1: sb,
                        cap: Real::INFINITY,
                        acc: Real::INFINITY,
                        feed: false,
                        whole: true,
                    },
                    Some(v_end),
                );
            }
            SpanKind::Hold { .. } => {
                let s = span.sb;
                self.spans.push_back(span);
                if let Some(n) = self.nodes.back_mut() {
                    n.cap = 0.0;
                }
                self.push_cell(
                    Cell { span: id, s0: s, s1: s, cap: 0.0, acc: Real::INFINITY, feed: false, whole: true },
                    Some(0.0),
                );
            }
        }
        Ok(())
    }

    /// Closes the open node (its forward speed, now that both its cells are known) and appends
    /// `cell` with a new open node (fixed at `end_speed` if given).
    fn push_cell(&mut self, cell: Cell, end_speed: Option<Real>) {
        if cell.feed
            && let Some(n) = self.nodes.back_mut()
        {
            n.cap = n.cap.min(cell.cap);
        }
        self.close_last_node();
        self.cells.push_back(cell);
        let node = match end_speed {
            Some(v) => Node { v, cap: v, fixed: true, jump: None },
            None => Node::open(cell.cap),
        };
        self.nodes.push_back(node);
        self.since_pass += 1;
    }

    /// The forward pass at the last node: v = min(cap, sqrt(v_prev^2 + (4/3) a ds)).
    fn close_last_node(&mut self) {
        let len = self.nodes.len();
        if len < 2 {
            return;
        }
        let prev_v = self.nodes[len - 2].v;
        let cell = self.cells[len - 2];
        let node = &mut self.nodes[len - 1];
        if node.fixed {
            return;
        }
        node.v = if cell.feed { node.cap.min((prev_v * prev_v + cell.reach()).sqrt()) } else { node.cap };
    }

    /// The cell boundaries of a feed span: uniform in arc length (`cell_count`), and along a
    /// spiral bisected further until the curvature changes by at most [`SPIRAL_CELL_CHANGE`]
    /// (relative) over each cell: near a spiral's centre it changes fastest.
    fn cell_bounds(&self, span: &Span) -> Vec<Real> {
        let (sa, sb) = (span.sa, span.sb);
        let n = self.cell_count(span);
        let mut bounds: Vec<Real> = (0..n).map(|j| sa + (sb - sa) * j as Real / n as Real).collect();
        bounds.push(sb);
        // no shorter than two periods at the feed: the samples resolve every polynomial, and
        // the jerk 6 |dv| / T^2 of the short ramps stays bounded
        let min_cell = match span.kind {
            SpanKind::Feed { feed } => 2.0 * self.opts.ts * feed,
            _ => 0.0,
        };
        if let Geometry::Spiral(sp) = &*span.curve
            && !sp.is_arc()
        {
            let kappa = |s: Real| span.curve.frame(s).curvature.abs();
            let mut out = Vec::with_capacity(bounds.len());
            let mut stack = Vec::new();
            for w in bounds.windows(2) {
                stack.push((w[1], kappa(w[1]), 0u32));
                let (mut s0, mut k0) = (w[0], kappa(w[0]));
                out.push(s0);
                while let Some((s1, k1, depth)) = stack.pop() {
                    let ratio = k0.max(k1) / k0.min(k1).max(DIVISION_GUARD);
                    if ratio > 1.0 + SPIRAL_CELL_CHANGE
                        && s1 - s0 > 2.0 * min_cell
                        && depth < 20
                        && out.len() + stack.len() < MAX_CELLS
                    {
                        let m = 0.5 * (s0 + s1);
                        stack.push((s1, k1, depth + 1));
                        stack.push((m, kappa(m), depth + 1));
                    } else {
                        if s1 < w[1] {
                            out.push(s1);
                        }
                        (s0, k0) = (s1, k1);
                    }
                }
            }
            out.push(sb);
            return out;
        }
        bounds
    }

    fn cell_count(&self, span: &Span) -> usize {
        let len = span.sb - span.sa;
        let mut n: usize = match &*span.curve {
            Geometry::Line(_) => 1,
            Geometry::Spiral(sp) => usize::from(!sp.is_arc()) * 7 + 1,
            Geometry::Cubic(c) => {
                let total = span.curve.length().max(DIVISION_GUARD);
                ((CELLS_PER_CUBIC * c.pieces().len()) as Real * len / total).ceil() as usize
            }
            // no shorter than two periods at the feed (as along spirals): the samples resolve
            // every polynomial and the jerk of the short ramps stays bounded
            Geometry::Blend(_) => {
                let min_cell = match span.kind {
                    SpanKind::Feed { feed } => 2.0 * self.opts.ts * feed,
                    _ => 0.0,
                };
                CELLS_PER_BLEND.min((len / min_cell.max(DIVISION_GUARD)).floor() as usize).max(4)
            }
        };
        if span.psi.turns() {
            n = n.max(CELLS_TURNING);
        }
        if self.opts.robot.is_some() && self.opts.limits.has_drive_limits() {
            n = n.max((len / DRIVE_CELL).ceil() as usize);
        }
        n.clamp(1, MAX_CELLS)
    }

    /// The speed cap and the tangential acceleration cap over [s0, s1] of `span`.
    fn cell_limits(
        &self,
        span: &Span,
        s0: Real,
        s1: Real,
        feed: Real,
        kmax: Option<Real>,
    ) -> Result<(Real, Real)> {
        let lim = &self.opts.limits;
        let mut cap = feed;
        let mut acc = lim.accel;
        let curved = !matches!(&*span.curve, Geometry::Line(_));
        let turning = span.psi.turns();
        let robot = self.opts.robot.as_deref().filter(|_| lim.has_drive_limits());
        if !curved && !turning && robot.is_none() {
            return Ok((cap, acc));
        }
        let mut probes: Vec<Real> = (0..=4).map(|j| s0 + (s1 - s0) * j as Real / 4.0).collect();
        if let PsiLaw::Along { from, to, .. } = span.psi {
            // where |h'| and |h''| peak: sigma = 1/2 and 1/2 +- sqrt(3)/6
            for sigma in [0.5, 0.5 - 0.288_675_134_594_812_9, 0.5 + 0.288_675_134_594_812_9] {
                let s = from + (to - from) * sigma;
                if s > s0 && s < s1 {
                    probes.push(s);
                }
            }
        }
        // the largest curvature over the cell: exact for arcs and spirals (monotone), refined for
        // polynomial curves
        let kmax = match &*span.curve {
            _ if kmax.is_some() => kmax.unwrap_or(0.0),
            Geometry::Line(_) => 0.0,
            Geometry::Spiral(_) => {
                span.curve.frame(s0).curvature.abs().max(span.curve.frame(s1).curvature.abs())
            }
            Geometry::Cubic(c) => c.max_curvature_between(s0, s1),
            Geometry::Blend(b) => b.max_curvature_between(s0, s1),
        };
        if kmax > 0.0 {
            cap = cap.min((lim.accel / kmax).sqrt());
        }
        let needs_probes = turning || robot.is_some();
        for &s in probes.iter().filter(|_| needs_probes) {
            let f = span.curve.frame(s);
            let (psi, p1, p2) = span.psi.along(s);
            if p1 != 0.0 {
                cap = cap.min(lim.omega / p1.abs());
                acc = acc.min((1.0 - SPEED_SHARE) * lim.alpha / p1.abs());
            }
            if p2 != 0.0 {
                cap = cap.min((SPEED_SHARE * lim.alpha / p2.abs()).sqrt());
            }
            if let Some(robot) = robot {
                let pose = Pose::new(f.point.x, f.point.y, psi);
                let w = Pose::new(f.tangent.x, f.tangent.y, p1);
                let nk = perp(&f.tangent) * f.curvature;
                let an = Pose::new(nk.x, nk.y, p2);
                for (i, leg) in robot.legs().iter().enumerate() {
                    let fail = |e: Error| {
                        path_err(
                            &span.place,
                            format!(
                                "the drive limits cannot be evaluated at ({:.6}, {:.6}, {:.6}): {e}",
                                pose.x, pose.y, pose.z
                            ),
                        )
                    };
                    let ik = leg_ik(robot, i, &pose).map_err(fail)?;
                    let row = jacobian_row(leg, i, &ik).map_err(fail)?;
                    let (g, row_dot) = leg_rate(leg, i, &ik, &w).map_err(fail)?;
                    let h = row.dot(&an) + row_dot.dot(&w);
                    if lim.drive_speed > 0.0 && g != 0.0 {
                        cap = cap.min(lim.drive_speed / g.abs());
                    }
                    if lim.drive_accel > 0.0 {
                        if g != 0.0 {
                            acc = acc.min((1.0 - SPEED_SHARE) * lim.drive_accel / g.abs());
                        }
                        if h != 0.0 {
                            cap = cap.min((SPEED_SHARE * lim.drive_accel / h.abs()).sqrt());
                        }
                    }
                }
            }
        }
        Ok((cap, acc))
    }

    // --- the backward pass and finalisation --------------------------------------------------

    /// Runs the backward pass over the window (from a pretended stop at its end unless `last`),
    /// finalises every node it does not lower and turns the cells before it into pieces.
    fn finalise(&mut self, last: bool) -> Result<()> {
        self.since_pass = 0;
        let n = self.cells.len();
        if n == 0 {
            return Ok(());
        }
        let mut vb: Vec<Real> = self.nodes.iter().map(|x| x.v).collect();
        if !last && !self.nodes[n].fixed {
            vb[n] = 0.0;
        }
        for i in (0..n).rev() {
            let c = &self.cells[i];
            if c.feed && !self.nodes[i].fixed {
                vb[i] = vb[i].min((vb[i + 1] * vb[i + 1] + c.reach()).sqrt());
            }
        }
        // The last node the pretended stop did not lower is final, and so is all before it.
        let k = if last { n } else { (0..n).rev().find(|&i| vb[i] >= self.nodes[i].v).unwrap_or(0) };
        if k == 0 {
            return Ok(());
        }
        // Check the fixed speeds can be met (a fixed node cannot be lowered).
        for i in 0..k {
            let c = &self.cells[i];
            if c.feed {
                let dv2 = (vb[i + 1] * vb[i + 1] - vb[i] * vb[i]).abs();
                if dv2 > c.reach() * (1.0 + 1e-9) + 1e-15 {
                    let span = &self.spans[(c.span - self.span_base) as usize];
                    return Err(path_err(
                        &span.place,
                        format!(
                            "cannot change speed from {} to {} m/s within its length at the acceleration limit {} m/s^2 (needs {:.6} m)",
                            vb[i],
                            vb[i + 1],
                            self.opts.limits.accel,
                            0.75 * dv2 / self.opts.limits.accel
                        ),
                    ));
                }
            }
        }
        // Pieces from cells 0..k; the last run stays in the window unless this is the end (a
        // later cell may extend it).
        let mut i = 0;
        let mut runs = Vec::new();
        while i < k {
            let j = self.run_end(i, k, &vb);
            runs.push((i, j));
            i = j;
        }
        let emit_to = if last { k } else { runs.last().map_or(0, |r| r.0) };
        for &(a, b) in &runs {
            if b > emit_to {
                break;
            }
            self.emit_run(a, b, &vb)?;
        }
        // drop the emitted cells and nodes; the new first node is final
        for _ in 0..emit_to {
            self.cells.pop_front();
            self.nodes.pop_front();
        }
        for (i, node) in self.nodes.iter_mut().enumerate() {
            if i <= k - emit_to {
                node.v = vb[i + emit_to];
                if i == 0 || i == k - emit_to {
                    node.fixed = true;
                }
            }
        }
        // drop finished spans
        let first_span = self.cells.front().map_or(self.span_base + self.spans.len() as u64, |c| c.span);
        while self.span_base < first_span {
            self.spans.pop_front();
            self.span_base += 1;
        }
        Ok(())
    }

    /// The end (exclusive) of the run of cells from `i` that one polynomial can cover.
    fn run_end(&self, i: usize, k: usize, vb: &[Real]) -> usize {
        let first = &self.cells[i];
        if !first.feed || first.whole {
            return i + 1;
        }
        let sign = |a: Real, b: Real| {
            let d = b - a;
            if d.abs() <= 1e-12 * a.abs().max(b.abs()) {
                0
            } else if d > 0.0 {
                1
            } else {
                -1
            }
        };
        let dir = sign(vb[i], vb[i + 1]);
        let (mut cap, mut acc) = (first.cap, first.acc);
        let mut j = i + 1;
        while j < k {
            let c = &self.cells[j];
            if !c.feed || c.span != first.span || sign(vb[j], vb[j + 1]) != dir {
                break;
            }
            let (cap2, acc2) = (cap.min(c.cap), acc.min(c.acc));
            let (va, vb_) = (vb[i], vb[j + 1]);
            let ds = c.s1 - first.s0;
            let peak = 0.75 * (vb_ * vb_ - va * va).abs() / ds;
            if va.max(vb_) > cap2 * (1.0 + 1e-12) || peak > acc2 * (1.0 + 1e-9) {
                break;
            }
            cap = cap2;
            acc = acc2;
            j += 1;
        }
        j
    }

    /// Turns cells a..b (one run) into a piece (or an explicit segment's or a hold's pieces).
    fn emit_run(&mut self, a: usize, b: usize, vb: &[Real]) -> Result<()> {
        let ts = self.opts.ts;
        let cell = self.cells[a];
        let span = self.spans[(cell.span - self.span_base) as usize].clone();
        let (va, v_end) = (vb[a], vb[b]);
        // a curvature jump at the run's start
        if let Some(dk) = self.nodes[a].jump
            && va > 0.0
        {
            self.summary.jump_count += 1;
            let jump = CurvatureJump { t: self.clock.t(ts), segment: span.segment, size: va * va * dk };
            if self.summary.jumps.len() < self.opts.listed_jumps {
                self.summary.jumps.push(jump);
            }
        }
        let piece = |start: Clock, duration: Real, s0: Real, profile: Profile, psi: PsiLaw| Piece {
            start,
            duration,
            curve: span.curve.clone(),
            s0,
            profile,
            psi,
            segment: span.segment,
            line: span.line,
            motion: span.motion,
        };
        match span.kind {
            SpanKind::Feed { .. } => {
                let s0 = cell.s0;
                let ds = self.cells[b - 1].s1 - s0;
                let phases = if cell.whole {
                    ramps(ds, va, v_end, cell.cap, cell.reach() / ds)
                } else {
                    vec![(ds, va, v_end)]
                };
                let mut s = s0;
                for (dist, v0, v1) in phases {
                    let sum = v0 + v1;
                    if !(sum > 0.0) {
                        return Err(path_err(
                            &span.place,
                            "the planner found no speed to move at (a limit is zero here)".into(),
                        ));
                    }
                    let t = 2.0 * dist / sum; // eq. (6)
                    let profile = Profile::with_duration(dist, v0, v1, t);
                    self.push_piece(piece(self.clock, t, s, profile, span.psi));
                    s += dist;
                }
            }
            SpanKind::Explicit { v_end: vf, omega_start, omega_end, psi0, dpsi } => {
                let l = span.sb - span.sa;
                let t1 = paper_time(l, va, vf).map_err(|e| path_err(&span.place, e.to_string()))?;
                let t2 = paper_time(dpsi, omega_start, omega_end)
                    .map_err(|e| path_err(&span.place, format!("orientation: {e}")))?;
                // eq. (6): the larger time, rounded up to a whole multiple of Ts
                let samples = samples_for(t1.max(t2), ts);
                if samples == 0 {
                    return Err(path_err(&span.place, "has neither length nor rotation".into()));
                }
                let t = samples as Real * ts;
                let profile = Profile::with_duration(l, va, vf, t);
                let (lo, _) = profile.speed_range();
                if lo < -1e-12 {
                    return Err(path_err(
                        &span.place,
                        format!(
                            "with its time rounded up to {t} s the path speed would reverse (min {lo:.3e} m/s); choose end speeds whose eq. (6) time is longer"
                        ),
                    ));
                }
                let psi =
                    PsiLaw::Timed { psi0, profile: Profile::with_duration(dpsi, omega_start, omega_end, t) };
                let p = piece(self.clock, t, 0.0, profile, psi);
                self.push_piece_whole(p, samples);
            }
            SpanKind::Hold { samples, psi0, turn } => {
                let psi = PsiLaw::Timed {
                    psi0,
                    profile: turn.unwrap_or(Profile::with_duration(0.0, 0.0, 0.0, 0.0)),
                };
                let t = samples as Real * ts;
                let p = piece(self.clock, t, span.sb, Profile::with_duration(0.0, 0.0, 0.0, t), psi);
                self.push_piece_whole(p, samples);
            }
        }
        Ok(())
    }

    /// What every piece adds to the summary.
    fn account(&mut self, p: &Piece) {
        self.summary.max_jerk = self.summary.max_jerk.max(p.max_jerk());
        self.summary.max_path_jerk = self.summary.max_path_jerk.max(p.max_path_jerk());
        self.summary.pieces += 1;
    }

    fn push_piece(&mut self, p: Piece) {
        let ts = self.opts.ts;
        let at_rest = p.profile.v_end == 0.0 && p.psi_at_rest();
        self.account(&p);
        self.clock.advance(p.duration, ts);
        // A stop lasts until the next sampling instant.
        let hold = (at_rest && self.clock.frac > 0.0).then(|| {
            let rest = ts - self.clock.frac;
            let end = p.eval(p.duration, 0.0);
            Piece {
                start: self.clock,
                duration: rest,
                s0: p.s0 + p.profile.distance,
                profile: Profile::with_duration(0.0, 0.0, 0.0, rest),
                psi: PsiLaw::Timed { psi0: end.pose.z, profile: Profile::with_duration(0.0, 0.0, 0.0, 0.0) },
                ..p.clone()
            }
        });
        self.out.push_back(p);
        if let Some(hold) = hold {
            self.clock = Clock { k: self.clock.k + 1, frac: 0.0 };
            self.summary.pieces += 1;
            self.out.push_back(hold);
        }
    }

    fn push_piece_whole(&mut self, p: Piece, samples: u64) {
        self.account(&p);
        self.clock.k += samples;
        self.out.push_back(p);
    }
}

/// Ramp up, cruise and ramp down over `len` between node speeds `va`, `vb` under `cap`, with
/// v^2 changing by at most `slope` per metre: (distance, v_start, v_end) of each phase.
fn ramps(len: Real, va: Real, vb: Real, cap: Real, slope: Real) -> Vec<(Real, Real, Real)> {
    // the peak speed the length allows: (vp^2 - va^2) / slope + (vp^2 - vb^2) / slope = len
    let vp = cap.min(((slope * len + va * va + vb * vb) / 2.0).sqrt()).max(va.max(vb));
    let l_up = ((vp * vp - va * va) / slope).max(0.0);
    let l_down = ((vp * vp - vb * vb) / slope).max(0.0);
    let l_cruise = (len - l_up - l_down).max(0.0);
    // a rounding remainder (l_up + l_down > len) is spread over the ramps
    let scale = if l_cruise == 0.0 && l_up + l_down > 0.0 { len / (l_up + l_down) } else { 1.0 };
    let mut out = Vec::with_capacity(3);
    for (d, v0, v1) in [(l_up * scale, va, vp), (l_cruise, vp, vp), (l_down * scale, vp, vb)] {
        if d > 1e-15 * len.max(DIVISION_GUARD) {
            out.push((d, v0, v1));
        }
    }
    if out.is_empty() {
        out.push((len, va, vb));
    }
    // the phases add up to the length exactly
    let sum: Real = out.iter().map(|p| p.0).sum();
    if let Some(last) = out.last_mut() {
        last.0 += len - sum;
    }
    out
}

// ---------------------------------------------------------------------------------------------
// The public faces: a stream of samples, and a whole plan.

/// A streaming planner: an iterator of trajectory samples at t = k Ts, planned as the segments
/// arrive, in memory bounded by the look-ahead window.
#[derive(Debug)]
pub struct PlanStream<I> {
    maker: PieceMaker<I>,
    pieces: VecDeque<Piece>,
    k: u64,
    done: bool,
}

impl<I: Iterator<Item = Result<SegmentSpec>>> PlanStream<I> {
    /// Plans `segments` (each starting where the previous ends) with `options`.
    pub fn new(segments: I, options: PlanOptions) -> Result<Self> {
        Ok(Self { maker: PieceMaker::new(segments, options)?, pieces: VecDeque::new(), k: 0, done: false })
    }

    /// What the planner did so far (complete once the stream is exhausted).
    #[must_use]
    pub fn summary(&self) -> &PlanSummary {
        &self.maker.summary
    }

    fn ts(&self) -> Real {
        self.maker.opts.ts
    }
}

impl<I: Iterator<Item = Result<SegmentSpec>>> Iterator for PlanStream<I> {
    type Item = Result<TrajectorySample>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let ts = self.ts();
        let k = self.k;
        // Pieces until one starts after t_k (or the plan ends).
        loop {
            let started = self.pieces.back().is_some_and(|p| p.start.since(k, ts) < -TIME_EPS);
            if started || self.maker.finished && self.maker.out.is_empty() {
                break;
            }
            match self.maker.next_piece() {
                Some(Ok(p)) => self.pieces.push_back(p),
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(e));
                }
                None => break,
            }
        }
        while self.pieces.len() >= 2 && self.pieces[1].start.since(k, ts) >= -TIME_EPS {
            self.pieces.pop_front();
        }
        let total = self.maker.clock.k + u64::from(self.maker.clock.frac > 0.0);
        if self.maker.finished && self.maker.out.is_empty() && k > total {
            self.done = true;
            return None;
        }
        let p = self.pieces.front()?;
        let s = p.eval(p.start.since(k, ts), k as Real * ts);
        self.k += 1;
        Some(Ok(s))
    }
}

/// A planned path, held whole: its pieces, sampled on demand.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// The polynomial pieces, in order.
    pub pieces: Vec<Piece>,
    /// What the planner did.
    pub summary: PlanSummary,
    total: u64,
}

impl Plan {
    /// Plans `path` at sampling period `ts`.
    pub fn new(path: &PathSpec, ts: Real) -> Result<Self> {
        Self::with_options(path, PlanOptions::of(path, ts))
    }

    /// Plans `path` at `ts` within the drive limits of `robot` (where the limits set them). The
    /// robot is taken as the estimators take it (`Robot` or `Arc<Robot>`): a shared one is not copied.
    pub fn with_robot(path: &PathSpec, ts: Real, robot: impl Into<Arc<Robot>>) -> Result<Self> {
        Self::with_options(path, PlanOptions { robot: Some(robot.into()), ..PlanOptions::of(path, ts) })
    }

    /// Plans `path` with explicit options (its start, limits and jump setting are taken from
    /// `options`).
    pub fn with_options(path: &PathSpec, options: PlanOptions) -> Result<Self> {
        let ts = options.ts;
        let mut maker = PieceMaker::new(path.segments.iter().cloned().map(Ok), options)?;
        let mut pieces = Vec::new();
        while let Some(p) = maker.next_piece() {
            pieces.push(p?);
        }
        let total = maker.clock.k + u64::from(maker.clock.frac > 0.0);
        Ok(Self { ts, pieces, summary: maker.summary, total })
    }

    /// Total number of sampling periods (the last sample is k = this).
    #[must_use]
    pub fn total_samples(&self) -> u64 {
        self.total
    }

    /// Duration \[s\].
    #[must_use]
    pub fn duration(&self) -> Real {
        self.total as Real * self.ts
    }

    /// Path length, blends included \[m\].
    #[must_use]
    pub fn length(&self) -> Real {
        self.summary.length
    }

    /// Jumps of the normal acceleration at junctions.
    #[must_use]
    pub fn curvature_jumps(&self) -> &[CurvatureJump] {
        &self.summary.jumps
    }

    /// The sample at t = k Ts (eq. 15): pose, velocity and acceleration decomposed in x and y.
    #[must_use]
    pub fn sample(&self, k: u64) -> TrajectorySample {
        let k = k.min(self.total);
        let ts = self.ts;
        let i = self.pieces.partition_point(|p| p.start.since(k, ts) >= -TIME_EPS).saturating_sub(1);
        let p = &self.pieces[i];
        p.eval(p.start.since(k, ts), k as Real * ts)
    }

    /// All samples, k = 0 ..= total.
    #[must_use]
    pub fn samples(&self) -> Vec<TrajectorySample> {
        (0..=self.total).map(|k| self.sample(k)).collect()
    }
}
