//! A span's cells: where they are cut (uniform in arc length, finer along a spiral) and each
//! cell's speed and acceleration caps (feed, centripetal, omega, alpha, the drives).

#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

impl<I: Iterator<Item = Result<SegmentSpec>>> PieceMaker<I> {
    /// spiral bisected further until the curvature changes by at most [`SPIRAL_CELL_CHANGE`]
    /// (relative) over each cell: near a spiral's centre it changes fastest.
    pub(super) fn cell_bounds(&self, span: &Span) -> Vec<Real> {
        let (sa, sb) = (span.sa, span.sb);
        let n = self.cell_count(span);
        let mut bounds: Vec<Real> = (0..n).map(|j| sa + (sb - sa) * j as Real / n as Real).collect();
        bounds.push(sb);
        // no shorter than two periods at the feed: the samples resolve every polynomial, and
        // the jerk 6 |dv| / T^2 of the short ramps stays bounded
        let min_cell = self.min_cell(span);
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

    pub(super) fn cell_count(&self, span: &Span) -> usize {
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
                let min_cell = 2.0 * self.opts.ts * span_feed(span);
                CELLS_PER_BLEND.min((len / min_cell.max(DIVISION_GUARD)).floor() as usize).max(4)
            }
        };
        if span.psi.turns() {
            n = n.max(CELLS_TURNING);
        }
        if self.opts.robot.is_some() && (self.opts.limits.has_drive_limits() || self.opts.torques) {
            n = n.max((len / DRIVE_CELL).ceil() as usize);
        }
        n.clamp(1, MAX_CELLS)
    }

    /// The jerk the cells keep within: the path's limit where it sets a lower one, else the one
    /// that keeps the acceleration continuous as the samples see it, accel / ([`SAMPLED_RAMP_PERIODS`]
    /// Ts): no change of speed quicker than the samples resolve (a polynomial of a period or two
    /// whose acceleration rises and falls between two samples reads as a step), no curvature
    /// that turns the normal acceleration faster (a blend passed in a period). Curvature jumps
    /// stay limited by `accel` alone then, as programmed.
    pub(super) fn jerk_bound(&self) -> Real {
        let lim = &self.opts.limits;
        let sampled = lim.accel / (SAMPLED_RAMP_PERIODS * self.opts.ts);
        if lim.jerk > 0.0 { lim.jerk.min(sampled) } else { sampled }
    }

    /// The shortest cell of a span: two periods at its feed (the samples resolve every
    /// polynomial).
    pub(super) fn min_cell(&self, span: &Span) -> Real {
        2.0 * self.opts.ts * span_feed(span)
    }

    /// The speed cap, the tangential acceleration cap, the largest |kappa| and kappa^2 + |kappa_s|,
    /// and the jerk limit over [s0, s1] of `span`.
    pub(super) fn cell_limits(
        &self,
        span: &Span,
        s0: Real,
        s1: Real,
        feed: Real,
        kmax: Option<Real>,
    ) -> Result<Caps> {
        let lim = &self.opts.limits;
        let mut cap = feed;
        let mut acc = lim.accel;
        let curved = !matches!(&*span.curve, Geometry::Line(_));
        let turning = span.psi.turns();
        let robot = self.opts.robot.as_deref().filter(|_| lim.has_drive_limits() || self.opts.torques);
        let jerk = self.jerk_bound();
        let mut torques = TorqueCaps::NONE;
        if !curved && !turning && robot.is_none() {
            return Ok(Caps { cap, acc, kappa: 0.0, k3: 0.0, jerk, torques });
        }
        // five probes a cell, and no further apart than the drive limits' cells
        // (and no more than PSI_PROBE of orientation apart: a turning span changes the drives'
        // leverage with psi as much as with the position)
        let m = if robot.is_some() {
            let turn = (span.psi.along(s1).0 - span.psi.along(s0).0).abs();
            ((s1 - s0) / DRIVE_CELL).ceil().max((turn / PSI_PROBE).ceil()).max(4.0) as usize
        } else {
            4
        };
        let mut probes: Vec<Real> = (0..=m).map(|j| s0 + (s1 - s0) * j as Real / m as Real).collect();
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
        // the jerk of the curvature at speed v: kappa^2 v^3 along the tangent (the turning of the
        // normal acceleration) and kappa_s v^3 along the normal (the jerk vector of
        // `PlanPiece::max_path_jerk`), their largest sum over the cell held within a share of
        // the limit
        let mut k3_max = 0.0;
        if jerk.is_finite() && curved {
            // (every half millimetre, at least 8 and at most 256 a cell)
            let m = ((s1 - s0) / 5e-4).ceil().clamp(8.0, 256.0) as usize;
            let k3 = (0..=m)
                .map(|j| {
                    let (k, ks) = curvature_and_slope(&span.curve, s0 + (s1 - s0) * j as Real / m as Real);
                    k * k + ks.abs()
                })
                .fold(kmax * kmax, Real::max);
            if k3 > 0.0 {
                cap = cap.min((JERK_SPEED_SHARE * jerk / k3).cbrt());
            }
            k3_max = k3;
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
                        let pose = [pose.x, pose.y, pose.z];
                        refused(&span.place, Refusal::DriveLimitsUnevaluable { pose, cause: Box::new(e) })
                    };
                    let ik = leg_ik(robot, i, &pose).map_err(fail)?;
                    let row = jacobian_row(leg, i, &ik).map_err(fail)?;
                    let (g, row_dot) = leg_rate(leg, i, &ik, &w).map_err(fail)?;
                    let h = row.dot(&an) + row_dot.dot(&w);
                    if !lim.has_drive_limits() {
                        continue;
                    }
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
                // the drives' torques (eqs. 1-3): the wrench A a + B v^2 + F v + G within the
                // zonotope of the torque box (`TorqueCaps`)
                if let (true, Some(shared)) = (self.opts.torques, &self.opts.robot) {
                    let dynamics = crate::dynamics::Dynamics::new(shared.clone());
                    // the curvature bounded by the cell's largest, psi'' by itself
                    let bent = perp(&f.tangent) * kmax;
                    let terms = [Pose::new(bent.x, bent.y, 0.0), Pose::new(0.0, 0.0, p2)];
                    let probe = probe_torque_caps(&dynamics, &pose, &w, &terms, lim.torque_min, &span.place)?;
                    torques = torques.tighter(probe);
                }
            }
        }
        cap = cap.min(torques.speed);
        Ok(Caps { cap, acc, kappa: kmax, k3: k3_max, jerk, torques })
    }
}

/// The feed of a feed span (0 for others).
fn span_feed(span: &Span) -> Real {
    match span.kind {
        SpanKind::Feed { feed } => feed,
        _ => 0.0,
    }
}

/// A cell's limits (see [`Cell`]).
#[derive(Debug, Clone, Copy)]
pub(super) struct Caps {
    pub(super) cap: Real,
    pub(super) acc: Real,
    pub(super) kappa: Real,
    pub(super) k3: Real,
    pub(super) jerk: Real,
    pub(super) torques: TorqueCaps,
}
