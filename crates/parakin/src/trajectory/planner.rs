//! Planning: from a [`PathSpec`] to a time-parameterised [`Plan`] sampled at t = k Ts (eq. 15).
//!
//! **Explicit segments** (the paper's formulation): T = max(2s/(v_i+v_f), 2 dpsi/(omega_i+omega_f))
//! (eq. 6) rounded up to a whole multiple of Ts; s(t) and psi(t) follow the acceleration polynomial
//! (eqs. 7–14) over the same T, as the quintic where the rounding or the other coordinate's longer
//! time requires it (`time_law`).
//!
//! **Feed segments**: the planner chooses the junction speeds. Each segment's speed cap is
//! min(feed, limits.speed, sqrt(accel / kappa_max), L / T_psi) where T_psi is the shortest time in
//! which a rest-to-rest turn of dpsi meets the omega and alpha limits (1.875 |dpsi| / omega_max and
//! sqrt(5.7735 |dpsi| / alpha_max) for the quintic). The orientation makes a rest-to-rest quintic
//! turn over each feed segment, so omega = 0 at feed junctions. Junctions at corners (tangent
//! turning) are stops; the path starts and ends at rest. A change of speed v_a -> v_b by the
//! paper's polynomial peaks at 1.5 |v_b - v_a| / T in acceleration and so needs the distance
//! 0.75 |v_b^2 - v_a^2| / accel; forward and backward passes keep every junction speed within
//! that, and each feed segment becomes ramp up, cruise, ramp down — each phase the paper's
//! polynomial with its duration rounded up to a whole multiple of Ts. The whole plan is checked
//! exactly (speed >= 0, speed and acceleration limits) and replanned with a 10 % lower
//! acceleration if the rounding of a short phase broke a limit.
//!
//! **Continuity of acceleration**: the tangential acceleration is zero at every junction (eq. 10),
//! but the normal acceleration v^2 kappa jumps where curvatures differ at a non-zero speed. Every
//! jump is reported ([`Plan::curvature_jumps`]); `stop_at_curvature_jumps` removes them by stopping
//! there, which costs the time of the extra stops (the planner reports both durations).

use super::geometry::{Geometry, turn_angle};
use super::path::{Limits, PathSpec, Timing};
use super::time_law::{Profile, samples_for};
use crate::error::{Error, Result};
use crate::math::{Pose, Real, perp};

/// Tangent turn above which a junction is a corner that must be passed at rest \[rad\].
pub const CORNER_TOLERANCE: Real = 1e-6;
/// Curvature difference above which a junction's normal acceleration jumps \[1/m\].
pub const CURVATURE_TOLERANCE: Real = 1e-9;
/// The fewest sampling periods a feed segment is passed in (its speed cap is length / (this Ts)).
pub const MIN_SEGMENT_SAMPLES: Real = 4.0;
/// Relative slack of the limit checks (rounding of the floating-point arithmetic).
const LIMIT_SLACK: Real = 1e-9;

/// Peak velocity factor of a rest-to-rest quintic: max s' = 1.875 s / T.
const QUINTIC_PEAK_SPEED: Real = 1.875;
/// Peak acceleration factor of a rest-to-rest quintic: max |s''| = (10 / sqrt 3) s / T^2.
const QUINTIC_PEAK_ACCEL: Real = 5.773_502_691_896_258;

/// One phase of a segment's path parameter: a profile over `samples` periods from `s0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// Arc length at the phase's start, from the segment's start \[m\].
    pub s0: Real,
    /// Its number of sampling periods.
    pub samples: u64,
    /// Its profile.
    pub profile: Profile,
}

/// A planned segment.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedSegment {
    /// The curve.
    pub geometry: Geometry,
    /// The path parameter's phases (one for an explicit segment).
    pub phases: Vec<Phase>,
    /// Orientation at the start \[rad\].
    pub psi0: Real,
    /// The orientation's profile over the whole segment (eqs. 11–14).
    pub psi: Profile,
    /// Number of sampling periods of the segment.
    pub samples: u64,
    /// First sample index of the segment.
    pub first_sample: u64,
    /// Where it came from.
    pub place: String,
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

/// One trajectory sample (SPEC §5 trajectory CSV, plus the segment).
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
}

/// A planned path.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Sampling period Ts \[s\].
    pub ts: Real,
    /// The planned segments.
    pub segments: Vec<PlannedSegment>,
    /// Jumps of the normal acceleration at junctions.
    pub curvature_jumps: Vec<CurvatureJump>,
    /// Speed at each junction, from the start (index 0) to the end \[m/s\].
    pub junction_speeds: Vec<Real>,
    /// The acceleration the feed phases were planned with (<= limits.accel) \[m/s^2\].
    pub planned_accel: Real,
}

fn path_err(place: &str, message: String) -> Error {
    Error::Path { place: place.to_string(), message }
}

/// Shortest time of a rest-to-rest quintic turn of `dpsi` within the limits \[s\].
fn psi_time(dpsi: Real, limits: &Limits) -> Real {
    let d = dpsi.abs();
    (QUINTIC_PEAK_SPEED * d / limits.omega).max((QUINTIC_PEAK_ACCEL * d / limits.alpha).sqrt())
}

impl Plan {
    /// Plans `path` at sampling period `ts`.
    pub fn new(path: &PathSpec, ts: Real) -> Result<Self> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::InvalidOption(format!("the sampling period Ts must be positive, got {ts}")));
        }
        path.limits.validate()?;
        let mut accel = path.limits.accel;
        let mut last_err = None;
        for _ in 0..40 {
            match plan_with(path, ts, accel) {
                Ok(plan) => return Ok(plan),
                Err((e, retry)) => {
                    if !retry {
                        return Err(e);
                    }
                    last_err = Some(e);
                    accel *= 0.9;
                }
            }
        }
        Err(last_err.unwrap_or_else(|| Error::InvalidOption("planning failed".into())))
    }

    /// Total number of sampling periods (the last sample is k = this).
    #[must_use]
    pub fn total_samples(&self) -> u64 {
        self.segments.last().map_or(0, |s| s.first_sample + s.samples)
    }

    /// Duration \[s\].
    #[must_use]
    pub fn duration(&self) -> Real {
        self.total_samples() as Real * self.ts
    }

    /// Path length \[m\].
    #[must_use]
    pub fn length(&self) -> Real {
        self.segments.iter().map(|s| s.geometry.length()).sum()
    }

    /// Start time of segment `i` (0-based) \[s\].
    #[must_use]
    pub fn segment_start(&self, i: usize) -> Real {
        self.segments[i].first_sample as Real * self.ts
    }

    /// The sample at t = k Ts (eq. 15): pose, velocity and acceleration decomposed in x and y
    /// (x'' = T s'' + N kappa s'^2, the centripetal term included).
    #[must_use]
    pub fn sample(&self, k: u64) -> TrajectorySample {
        let k = k.min(self.total_samples());
        // The segment holding k (a junction sample belongs to the later segment).
        let i = self.segments.partition_point(|s| s.first_sample <= k).saturating_sub(1);
        let seg = &self.segments[i];
        let local = (k - seg.first_sample).min(seg.samples);
        let mut start = 0;
        let mut phase = &seg.phases[0];
        for (n, p) in seg.phases.iter().enumerate() {
            phase = p;
            if local < start + p.samples || n + 1 == seg.phases.len() {
                break;
            }
            start += p.samples;
        }
        let tau = (local - start) as Real * self.ts;
        let (s, v, a) = phase.profile.eval(tau);
        let f = seg.geometry.frame(phase.s0 + s);
        let (dpsi, omega, alpha) = seg.psi.eval(local as Real * self.ts);
        let vel = f.tangent * v;
        let acc = f.tangent * a + perp(&f.tangent) * (f.curvature * v * v);
        TrajectorySample {
            t: k as Real * self.ts,
            pose: Pose::new(f.point.x, f.point.y, seg.psi0 + dpsi),
            velocity: Pose::new(vel.x, vel.y, omega),
            acceleration: Pose::new(acc.x, acc.y, alpha),
            segment: i + 1,
        }
    }

    /// All samples, k = 0 ..= total.
    #[must_use]
    pub fn samples(&self) -> Vec<TrajectorySample> {
        (0..=self.total_samples()).map(|k| self.sample(k)).collect()
    }
}

type PlanError = (Error, bool);

fn plan_with(path: &PathSpec, ts: Real, accel: Real) -> core::result::Result<Plan, PlanError> {
    let segs = &path.segments;
    let n = segs.len();
    let limits = &path.limits;
    let fatal = |e: Error| (e, false);
    // Per-segment speed caps for feed segments.
    let mut caps = Vec::with_capacity(n);
    let mut psi_before = path.start.z;
    for seg in segs {
        caps.push(match seg.timing {
            Timing::Feed { speed } => {
                let l = seg.geometry.length();
                let kappa = seg.geometry.max_curvature();
                let mut cap = speed.min(limits.speed);
                if kappa > 0.0 {
                    cap = cap.min((limits.accel / kappa).sqrt());
                }
                let dpsi = seg.psi_end - psi_before;
                if dpsi != 0.0 && l > 0.0 {
                    cap = cap.min(l / psi_time(dpsi, limits));
                }
                // Every phase lasts whole periods: a segment is passed in at least
                // MIN_SEGMENT_SAMPLES periods, so that the rounding cannot reverse the path.
                if l > 0.0 {
                    cap = cap.min(l / (MIN_SEGMENT_SAMPLES * ts));
                }
                cap
            }
            Timing::Explicit { .. } => Real::INFINITY,
        });
        psi_before = seg.psi_end;
    }
    // Junction speeds: fixed by explicit segments, free (capped) otherwise.
    let mut v = vec![0.0; n + 1];
    let mut fixed = vec![false; n + 1];
    fixed[0] = true;
    for j in 1..=n {
        let prev = &segs[j - 1];
        if let Timing::Explicit { v_end, .. } = prev.timing {
            v[j] = v_end;
            fixed[j] = true;
            continue;
        }
        let mut cap = caps[j - 1];
        if j < n {
            if let Timing::Feed { .. } = segs[j].timing {
                cap = cap.min(caps[j]);
            }
            let before = prev.geometry.frame(prev.geometry.length());
            let after = segs[j].geometry.frame(0.0);
            let corner = prev.geometry.length() == 0.0
                || segs[j].geometry.length() == 0.0
                || turn_angle(&before.tangent, &after.tangent) > CORNER_TOLERANCE;
            let jump = (before.curvature - after.curvature).abs() > CURVATURE_TOLERANCE;
            if corner || (jump && path.stop_at_curvature_jumps) {
                cap = 0.0;
            }
        } else {
            cap = 0.0; // end at rest
        }
        v[j] = cap;
    }
    // Corners at fixed non-zero speeds cannot be passed.
    for j in 1..n {
        if fixed[j] && v[j] > 0.0 {
            let (prev, next) = (&segs[j - 1], &segs[j]);
            let before = prev.geometry.frame(prev.geometry.length()).tangent;
            let after = next.geometry.frame(0.0).tangent;
            let angle = turn_angle(&before, &after);
            if angle > CORNER_TOLERANCE || next.geometry.length() == 0.0 {
                return Err(fatal(path_err(
                    &prev.place,
                    format!(
                        "ends at a corner (the tangent turns by {:.3} deg) with v_end = {} m/s: the velocity would jump; use v_end = 0",
                        angle.to_degrees(),
                        v[j]
                    ),
                )));
            }
        }
    }
    // Forward and backward passes over feed segments (distance needed: 0.75 |v_b^2 - v_a^2| / accel).
    let reach = |l: Real, v0: Real| (v0 * v0 + l * accel / 0.75).sqrt();
    for j in 0..n {
        if matches!(segs[j].timing, Timing::Feed { .. }) && !fixed[j + 1] {
            v[j + 1] = v[j + 1].min(reach(segs[j].geometry.length(), v[j]));
        }
    }
    for j in (0..n).rev() {
        if matches!(segs[j].timing, Timing::Feed { .. }) && !fixed[j] {
            v[j] = v[j].min(reach(segs[j].geometry.length(), v[j + 1]));
        }
    }
    // Build the segments.
    let mut planned = Vec::with_capacity(n);
    let mut first_sample = 0;
    let mut psi0 = path.start.z;
    let mut omega0 = 0.0;
    for (j, seg) in segs.iter().enumerate() {
        let (va, vb) = (v[j], v[j + 1]);
        let l = seg.geometry.length();
        let dpsi = seg.psi_end - psi0;
        let (phases, samples, psi) = match seg.timing {
            Timing::Explicit { v_end, omega_end } => {
                let t1 = super::time_law::paper_time(l, va, v_end)
                    .map_err(|e| fatal(path_err(&seg.place, e.to_string())))?;
                let t2 = super::time_law::paper_time(dpsi, omega0, omega_end)
                    .map_err(|e| fatal(path_err(&seg.place, format!("orientation: {e}"))))?;
                // eq. (6): the larger time, rounded up to a whole multiple of Ts
                let samples = samples_for(t1.max(t2), ts);
                if samples == 0 {
                    return Err(fatal(path_err(&seg.place, "has neither length nor rotation".into())));
                }
                let t = samples as Real * ts;
                let profile = Profile::with_duration(l, va, v_end, t);
                let (lo, _) = profile.speed_range();
                if lo < -1e-12 {
                    return Err(fatal(path_err(
                        &seg.place,
                        format!(
                            "with its time rounded up to {t} s the path speed would reverse (min {lo:.3e} m/s); choose end speeds whose eq. (6) time is longer"
                        ),
                    )));
                }
                let omega_start = omega0;
                omega0 = omega_end;
                (
                    vec![Phase { s0: 0.0, samples, profile }],
                    samples,
                    Profile::with_duration(dpsi, omega_start, omega_end, t),
                )
            }
            Timing::Feed { .. } => {
                if omega0 != 0.0 {
                    return Err(fatal(path_err(
                        &seg.place,
                        format!(
                            "a feed segment starts with omega = 0, but the previous segment ends with omega_end = {omega0}"
                        ),
                    )));
                }
                let feasible = 0.75 * (vb * vb - va * va).abs() / accel;
                if feasible > l * (1.0 + LIMIT_SLACK) + 1e-12 {
                    return Err(fatal(path_err(
                        &seg.place,
                        format!(
                            "cannot change speed from {va} to {vb} m/s within its {l:.6} m at the acceleration limit {} m/s^2 (needs {feasible:.6} m)",
                            limits.accel
                        ),
                    )));
                }
                let kappa = seg.geometry.max_curvature();
                let mut phases = feed_phases(l, va, vb, caps[j], accel, ts);
                if !phases.iter().all(|p| within(&p.profile, caps[j], limits.accel, kappa)) {
                    // Short phases broken by the rounding: one profile over the whole segment,
                    // the shortest whole number of periods that meets every limit.
                    if let Some(single) = single_phase(l, va, vb, caps[j], limits.accel, kappa, ts) {
                        phases = vec![single];
                    }
                }
                let mut samples: u64 = phases.iter().map(|p| p.samples).sum();
                let t_psi = if dpsi != 0.0 { psi_time(dpsi, limits) } else { 0.0 };
                let psi_samples = samples_for(t_psi, ts);
                if psi_samples > samples {
                    // A pure rotation (no length): hold still while turning.
                    if l > 0.0 {
                        return Err((
                            path_err(&seg.place, "the turn needs more time than the cap allows".into()),
                            true,
                        ));
                    }
                    phases = vec![Phase {
                        s0: 0.0,
                        samples: psi_samples,
                        profile: Profile::with_duration(0.0, 0.0, 0.0, psi_samples as Real * ts),
                    }];
                    samples = psi_samples;
                }
                if samples == 0 {
                    return Err(fatal(path_err(&seg.place, "has neither length nor rotation".into())));
                }
                (phases, samples, Profile::with_duration(dpsi, 0.0, 0.0, samples as Real * ts))
            }
        };
        planned.push(PlannedSegment {
            geometry: seg.geometry.clone(),
            phases,
            psi0,
            psi,
            samples,
            first_sample,
            place: seg.place.clone(),
        });
        first_sample += samples;
        psi0 = seg.psi_end;
    }
    // Exact checks of every feed phase against the limits; retry with less acceleration if the
    // rounding of a short phase broke one.
    for ((seg, spec), &cap) in planned.iter().zip(segs).zip(&caps) {
        if let Timing::Feed { .. } = spec.timing {
            let kappa = seg.geometry.max_curvature();
            for p in &seg.phases {
                if !within(&p.profile, cap, limits.accel, kappa) {
                    let (lo, hi) = p.profile.speed_range();
                    let a = p.profile.max_abs_accel();
                    return Err((
                        path_err(
                            &seg.place,
                            format!(
                                "a speed phase breaks a limit after rounding (speeds {lo:.4}..{hi:.4} m/s, |a| {a:.4} m/s^2)"
                            ),
                        ),
                        true,
                    ));
                }
            }
            let psi = &seg.psi;
            let (wlo, whi) = psi.speed_range();
            if wlo.abs().max(whi.abs()) > limits.omega * (1.0 + LIMIT_SLACK)
                || psi.max_abs_accel() > limits.alpha * (1.0 + LIMIT_SLACK)
            {
                return Err((path_err(&seg.place, "the turn breaks the omega or alpha limit".into()), true));
            }
        }
    }
    let mut jumps = Vec::new();
    for j in 1..n {
        let (a, b) = (&planned[j - 1].geometry, &planned[j].geometry);
        let dk = b.frame(0.0).curvature - a.frame(a.length()).curvature;
        let size = v[j] * v[j] * dk.abs();
        if v[j] > 0.0 && dk.abs() > CURVATURE_TOLERANCE {
            jumps.push(CurvatureJump { t: planned[j].first_sample as Real * ts, segment: j + 1, size });
        }
    }
    Ok(Plan { ts, segments: planned, curvature_jumps: jumps, junction_speeds: v, planned_accel: accel })
}

/// Whether a feed profile keeps 0 <= v <= cap, |a| <= accel and v^2 kappa <= accel.
fn within(p: &Profile, cap: Real, accel: Real, kappa: Real) -> bool {
    let (lo, hi) = p.speed_range();
    lo >= -1e-12
        && hi <= cap * (1.0 + LIMIT_SLACK) + 1e-12
        && p.max_abs_accel() <= accel * (1.0 + LIMIT_SLACK)
        && hi * hi * kappa <= accel * (1.0 + LIMIT_SLACK)
}

/// One profile for a whole feed segment: the fewest whole periods (from the shortest the limits
/// allow, searching up to 100 times that) whose profile meets every limit.
fn single_phase(l: Real, va: Real, vb: Real, cap: Real, accel: Real, kappa: Real, ts: Real) -> Option<Phase> {
    let t_min = (QUINTIC_PEAK_ACCEL * l / accel)
        .sqrt()
        .max(QUINTIC_PEAK_SPEED * l / cap.max(1e-300))
        .min(2.0 * l / (va + vb).max(1e-300));
    let first = samples_for(t_min.max(0.0), ts).max(1);
    (first..first.saturating_mul(100).max(first + 1000)).find_map(|n| {
        let profile = Profile::with_duration(l, va, vb, n as Real * ts);
        within(&profile, cap, accel, kappa).then_some(Phase { s0: 0.0, samples: n, profile })
    })
}

/// Ramp up, cruise and ramp down for a feed segment of length `l` between junction speeds
/// `va`, `vb`, under the speed cap and acceleration, each phase rounded up to whole periods.
fn feed_phases(l: Real, va: Real, vb: Real, cap: Real, accel: Real, ts: Real) -> Vec<Phase> {
    if l == 0.0 {
        return Vec::new();
    }
    let k = 0.75 / accel;
    // the peak speed the length allows: k (vp^2 - va^2) + k (vp^2 - vb^2) = l
    let vp = cap.min(((l / k + va * va + vb * vb) / 2.0).sqrt()).max(va.max(vb));
    let l_up = (k * (vp * vp - va * va)).max(0.0);
    let l_down = (k * (vp * vp - vb * vb)).max(0.0);
    let l_cruise = (l - l_up - l_down).max(0.0);
    // Distribute a rounding remainder (l_up + l_down > l by rounding) over the ramps.
    let scale = if l_cruise == 0.0 && l_up + l_down > 0.0 { l / (l_up + l_down) } else { 1.0 };
    let mut phases = Vec::with_capacity(3);
    let mut s0 = 0.0;
    for (dist, v0, v1) in [(l_up * scale, va, vp), (l_cruise, vp, vp), (l_down * scale, vp, vb)] {
        if dist <= 1e-15 * l.max(1.0) {
            continue;
        }
        let t = 2.0 * dist / (v0 + v1);
        let samples = samples_for(t, ts).max(1);
        phases.push(Phase {
            s0,
            samples,
            profile: Profile::with_duration(dist, v0, v1, samples as Real * ts),
        });
        s0 += dist;
    }
    phases
}
