//! The backward pass and finalisation: nodes no later constraint can reach become final, runs
//! of cells become polynomials of eq. (9), and the polynomials become pieces on the clock.

#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

impl<I: Iterator<Item = Result<SegmentSpec>>> PieceMaker<I> {
    /// Runs the backward pass over the window (from a pretended stop at its end unless `last`),
    /// finalises every node it does not lower and turns the cells before it into pieces.
    pub(super) fn finalise(&mut self, last: bool) -> Result<()> {
        self.since_pass = 0;
        let n = self.cells.len();
        if n == 0 {
            return Ok(());
        }
        // The backward pass: each node's fastest speed that still slows down for what follows
        // (`bw`, the nodes' caps its only other bound), through the cell after it alone or by
        // one polynomial with the ramp under way (its end ahead); then the slower of that and the
        // forward speed. The backward speeds ignore the forward ones, so that a faster end of the
        // look-ahead never makes one of them slower (a ramp cut where a forward speed bound it
        // would be, and a node made final by a pretended stop could not slow down any more).
        let mut bw: Vec<Real> = self.nodes.iter().map(|x| x.v).collect();
        if !last && !self.nodes[n].fixed {
            bw[n] = 0.0;
        }
        let mut run: Option<Run> = None;
        // where the ramp that made each node's backward speed ends (span, place)
        let mut ends: Vec<Option<(u64, Real)>> = vec![None; n + 1];
        for i in (0..n).rev() {
            let c = &self.cells[i];
            if !c.feed {
                run = None;
                continue;
            }
            let mut best = (c.next_speed(bw[i + 1]).min(c.cap), Run::start(bw[i + 1], c.s1, c));
            if let Some(r) = run.and_then(|r| r.extend(c)) {
                let v = r.reach(c.s0, c);
                if v > best.0 {
                    best = (v, r);
                }
            }
            if self.nodes[i].fixed {
                // a speed made final: the ramp that allowed it goes on from it (where it still
                // does), and the ramps before start there
                if self.nodes[i].v <= best.0 * (1.0 + 1e-12) {
                    ends[i] = Some((best.1.span, best.1.at));
                }
                run = None;
                continue;
            }
            let v = self.nodes[i].cap.min(best.0);
            run = (v >= best.0).then_some(best.1);
            ends[i] = Some((best.1.span, best.1.at));
            bw[i] = v;
        }
        let vb: Vec<Real> = self.nodes.iter().zip(&bw).map(|(node, &b)| node.v.min(b)).collect();
        // The last node the pretended stop did not lower is final, and so is all before it.
        let k = if last { n } else { (0..n).rev().find(|&i| vb[i] >= self.nodes[i].v).unwrap_or(0) };
        if k == 0 {
            return Ok(());
        }
        // Pieces from cells 0..k; the last run stays in the window unless this is the end (a
        // later cell may extend it).
        let mut i = 0;
        let mut runs = Vec::new();
        while i < k {
            let j = self.run_end(i, k, &vb, &ends);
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
                node.run = None;
                if i == 0 || i == k - emit_to {
                    node.fixed = true;
                }
            }
        }
        // the ramps of the forward pass beyond the final nodes started before them, at speeds
        // the final nodes may no longer have: the pass again from there (the last node stays
        // open)
        for j in (k - emit_to + 1)..self.nodes.len().saturating_sub(1) {
            self.close_node(j);
        }
        // drop finished spans
        let first_span = self.cells.front().map_or(self.span_base + self.spans.len() as u64, |c| c.span);
        while self.span_base < first_span {
            self.spans.pop_front();
            self.span_base += 1;
        }
        Ok(())
    }

    /// The end (exclusive) of the run of cells from `i` that one polynomial covers: where the
    /// passes' ramp through node i ends. Rising, the nodes whose forward ramp started at node i;
    /// falling, up to where the backward ramp that made node i's speed (`ends`) ends; level, as
    /// far as the speed stays. Each within one span, its speeds going one way. The pass's ramp
    /// keeps every limit (a check, and the farthest run that does if not; a single cell where
    /// none does).
    pub(super) fn run_end(&self, i: usize, k: usize, vb: &[Real], ends: &[Option<(u64, Real)>]) -> usize {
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
        // may the run go on through cell j (to node j + 1)?
        let goes_on = |j: usize| {
            j < k && {
                let c = &self.cells[j];
                c.feed && !c.whole && c.span == first.span && sign(vb[j], vb[j + 1]) == dir
            }
        };
        let origin = (first.span, first.s0);
        let mut end = i + 1;
        match dir {
            1 if self.nodes[i + 1].from == Some(origin) => {
                while goes_on(end) && self.nodes[end + 1].from == Some(origin) {
                    end += 1;
                }
            }
            -1 => {
                if let Some((span, at)) = ends[i].filter(|e| e.0 == first.span) {
                    while self.cells[end - 1].s1 != at && goes_on(end) && span == first.span {
                        end += 1;
                    }
                }
            }
            0 => {
                while goes_on(end) {
                    end += 1;
                }
            }
            _ => {}
        }
        // the check: the run's polynomial within every limit of its cells, or the farthest that is
        let mut run = Run::start(vb[i], first.s0, first);
        let mut admitted = None;
        for j in i..end {
            if j > i {
                run = run.extend(&self.cells[j]).unwrap_or(run);
            }
            let c = &self.cells[j];
            if run.admits(vb[j + 1], c.s1, c) {
                admitted = Some(j + 1);
            }
        }
        match admitted {
            Some(a) if a == end => end,
            Some(a) => a,
            None => i + 1,
        }
    }

    /// Turns cells a..b (one run) into a piece (or an explicit segment's or a hold's pieces).
    pub(super) fn emit_run(&mut self, a: usize, b: usize, vb: &[Real]) -> Result<()> {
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
        let piece = |start: Clock, duration: Real, s0: Real, profile: Profile, psi: PsiLaw| PlanPiece {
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
                if !cell.whole {
                    self.check_run(a, b, vb, &span)?;
                }
                let phases =
                    if cell.whole { ramps(&cell, va, v_end) } else { self.ramp_then_cruise(a, b, va, v_end) };
                let mut s = s0;
                for (dist, v0, v1) in phases {
                    let sum = v0 + v1;
                    if !(sum > 0.0) {
                        return Err(refused(&span.place, Refusal::NoSpeed));
                    }
                    let t = 2.0 * dist / sum; // eq. (6)
                    let profile = Profile::with_duration(dist, v0, v1, t);
                    self.push_piece(piece(self.clock, t, s, profile, span.psi));
                    s += dist;
                }
            }
            SpanKind::Explicit { v_end: vf, omega_start, omega_end, psi0, dpsi } => {
                let l = span.sb - span.sa;
                let t1 =
                    paper_time(l, va, vf).map_err(|e| refused(&span.place, Refusal::Time(Box::new(e))))?;
                let t2 = paper_time(dpsi, omega_start, omega_end)
                    .map_err(|e| refused(&span.place, Refusal::OrientationTime(Box::new(e))))?;
                // eq. (6): the larger time, rounded up to a whole multiple of Ts
                let samples = samples_for(t1.max(t2), ts);
                if samples == 0 {
                    return Err(refused(&span.place, Refusal::NoLengthNorRotation));
                }
                let t = samples as Real * ts;
                let profile = Profile::with_duration(l, va, vf, t);
                let (lo, _) = profile.speed_range();
                if lo < -1e-12 {
                    return Err(refused(&span.place, Refusal::Reversal { t, min: lo }));
                }
                let psi =
                    PsiLaw::Timed { psi0, profile: Profile::with_duration(dpsi, omega_start, omega_end, t) };
                let p = piece(self.clock, t, 0.0, profile, psi);
                // the paper's segment keeps its time (eq. 6): under a jerk limit it is checked,
                // not reshaped
                let limit = self.opts.limits.jerk;
                if limit > 0.0 && p.max_path_jerk() > limit * (1.0 + 1e-9) {
                    return Err(refused(&span.place, Refusal::Jerk { needs: p.max_path_jerk(), limit }));
                }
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

    /// The cells a..b of one run as one cell: its length, and the tightest acceleration, jerk and
    /// caps and the largest curvature terms of its cells ([`Run`]).
    fn run_cell(&self, a: usize, b: usize) -> Cell {
        let first = &self.cells[a];
        let mut run = Run::start(0.0, first.s0, first);
        for c in self.cells.range(a + 1..b) {
            run = run.extend(c).unwrap_or(run);
        }
        let last = &self.cells[b - 1];
        run.as_cell(last.s1, last)
    }

    /// Refuses the run of cells a..b from speed vb\[a\] to vb\[b\] where no polynomial keeps
    /// its limits: a speed fixed at both ends (a stop, an explicit segment's end, a node made
    /// final) that its length cannot join.
    fn check_run(&self, a: usize, b: usize, vb: &[Real], span: &Span) -> Result<()> {
        let cell = self.run_cell(a, b);
        let dv2 = (vb[b] * vb[b] - vb[a] * vb[a]).abs();
        let accel = cell.acc_at(vb[a].max(vb[b]));
        if dv2 > accel * cell.len() / 0.75 * (1.0 + 1e-9) + 1e-15 {
            return Err(refused(
                &span.place,
                Refusal::SpeedChange { from: vb[a], to: vb[b], accel, needs: 0.75 * dv2 / accel },
            ));
        }
        if self.opts.limits.jerk > 0.0 && cell.ramp_length(vb[a], vb[b]) > cell.len() * (1.0 + 1e-9) {
            let limit = self.opts.limits.jerk;
            let needs = cell.ramp_jerk(vb[a], vb[b]) * limit / cell.jerk;
            return Err(refused(&span.place, Refusal::Jerk { needs, limit }));
        }
        Ok(())
    }

    /// The phases of a run of cells a..b that rises (or falls) from `va` to `vb`: the change of
    /// speed as one polynomial no longer than the run's tightest acceleration (and jerk) needs,
    /// the rest a cruise at the higher speed, after the rise or before the fall. Spread over the
    /// whole run, a change of speed would hold the robot below the speeds its nodes allow (a
    /// long cell at a spiral's end slowed from the feed over all its length); the cruise is at a
    /// speed every cell of the run allows (`run_end` keeps both speeds within all their caps),
    /// and it reaches `vb` where the run ends, as the passes require.
    fn ramp_then_cruise(&self, a: usize, b: usize, va: Real, vb: Real) -> Vec<(Real, Real, Real)> {
        let run = self.run_cell(a, b);
        let len = run.len();
        let ramp = run.exact_ramp_length(va, vb).min(len);
        let cruise = len - ramp;
        if va == vb || cruise <= 1e-12 * len.max(DIVISION_GUARD) {
            return vec![(len, va, vb)];
        }
        if vb > va { vec![(ramp, va, vb), (cruise, vb, vb)] } else { vec![(cruise, va, va), (ramp, va, vb)] }
    }

    /// What every piece adds to the summary.
    pub(super) fn account(&mut self, p: &PlanPiece) {
        self.summary.max_jerk = self.summary.max_jerk.max(p.max_jerk());
        self.summary.max_path_jerk = self.summary.max_path_jerk.max(p.max_path_jerk());
        self.summary.pieces += 1;
    }

    pub(super) fn push_piece(&mut self, p: PlanPiece) {
        let ts = self.opts.ts;
        let at_rest = p.profile.v_end == 0.0 && p.psi_at_rest();
        self.account(&p);
        self.clock.advance(p.duration, ts);
        // A stop lasts until the next sampling instant.
        let hold = (at_rest && self.clock.frac > 0.0).then(|| {
            let rest = ts - self.clock.frac;
            let end = p.eval(p.duration, 0.0);
            PlanPiece {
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

    pub(super) fn push_piece_whole(&mut self, p: PlanPiece, samples: u64) {
        self.account(&p);
        self.clock.k += samples;
        self.out.push_back(p);
    }
}

/// Ramp up, cruise and ramp down over a whole cell between node speeds `va`, `vb`: the peak speed
/// vp in [max(va, vb), cap] the cell's length allows for a ramp up and a ramp down of
/// [`Cell::exact_ramp_length`] (within its acceleration and jerk bound; bisection: their lengths
/// grow with vp), then a cruise at vp over the rest: (distance, v_start, v_end) of each phase.
pub(super) fn ramps(cell: &Cell, va: Real, vb: Real) -> Vec<(Real, Real, Real)> {
    let len = cell.len();
    let fits = |vp: Real| cell.exact_ramp_length(va, vp) + cell.exact_ramp_length(vp, vb) <= len;
    let floor = va.max(vb);
    let vp = if fits(cell.cap.max(floor)) {
        cell.cap.max(floor)
    } else {
        let (mut lo, mut hi) = (floor, cell.cap.max(floor));
        for _ in 0..JERK_BISECTIONS {
            let mid = 0.5 * (lo + hi);
            if fits(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    let (l_up, l_down) = (cell.exact_ramp_length(va, vp), cell.exact_ramp_length(vp, vb));
    let mut out = Vec::with_capacity(3);
    for (d, v0, v1) in [(l_up, va, vp), ((len - l_up - l_down).max(0.0), vp, vp), (l_down, vp, vb)] {
        if d > 1e-15 * len.max(DIVISION_GUARD) {
            out.push((d, v0, v1));
        }
    }
    if out.is_empty() {
        out.push((len, va, vb));
    }
    let sum: Real = out.iter().map(|p| p.0).sum();
    if let Some(last) = out.last_mut() {
        last.0 += len - sum;
    }
    out
}
