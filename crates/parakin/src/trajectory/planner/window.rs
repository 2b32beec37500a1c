//! The look-ahead window: segments in, corners blended, spans cut into cells, the forward pass
//! node by node.

use crate::error::DirectError;
#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

/// How a segment meets the next one.
enum Junction {
    /// The path's end.
    End,
    /// An exact stop.
    Stop,
    /// Tangent-continuous: no stop, no blend.
    Smooth,
    /// A corner replaced by a blend.
    Blend(crate::trajectory::blend::Blend),
}

/// Whether a segment is a feed move with a length (a blend joins two of them).
fn is_feed(p: &Pending) -> bool {
    matches!(p.spec.timing, Timing::Feed { .. }) && p.curve.length() > 0.0
}

impl<I: Iterator<Item = Result<SegmentSpec>>> PieceMaker<I> {
    pub(super) fn new(segments: I, opts: PlanOptions) -> Result<Self> {
        let ts = opts.ts;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::Direct(DirectError::SamplingPeriod { ts, finite: false }));
        }
        opts.limits.validate()?;
        if opts.limits.has_drive_limits() && opts.robot.is_none() {
            return Err(refused("limits", Refusal::DriveLimitsNeedRobot));
        }
        if opts.torques || opts.limits.torque_min > 0.0 {
            match opts.robot.as_deref().map(Robot::n_legs) {
                Some(3 | 4) if opts.torques => {}
                legs => {
                    return Err(refused(
                        "limits",
                        Refusal::TorquesNeedRobot { legs: legs.filter(|_| opts.torques) },
                    ));
                }
            }
        }
        if !opts.start.iter().all(|v| v.is_finite()) {
            return Err(refused("start", Refusal::NonFiniteStart));
        }
        let mut nodes = VecDeque::new();
        nodes.push_back(Node::fixed_at(0.0));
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
    pub(super) fn next_piece(&mut self) -> Option<Result<PlanPiece>> {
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
    pub(super) fn advance(&mut self) -> Result<()> {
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
                    return Err(refused("path", Refusal::NoSegments));
                }
            }
        }
        Ok(())
    }

    pub(super) fn finish(&mut self) -> Result<()> {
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

    pub(super) fn take(&mut self, spec: SegmentSpec) -> Result<()> {
        self.index += 1;
        self.summary.segments += 1;
        let start = spec.geometry.frame(0.0).point;
        if (start - self.at).norm() > 1e-9 {
            return Err(refused(
                &spec.place,
                Refusal::Discontinuous { start: [start.x, start.y], previous_end: [self.at.x, self.at.y] },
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
    pub(super) fn emit_segment(&mut self, seg: Pending, next: Option<Pending>) -> Result<Option<Pending>> {
        let place: Arc<str> = Arc::from(seg.spec.place.as_str());
        let (junction, tolerance) = self.junction(&seg, next.as_ref());
        let end_trim = if let Junction::Blend(b) = &junction { b.trim } else { 0.0 };
        self.push_body(&seg, &place, end_trim)?;
        let mut next = next;
        match junction {
            Junction::End => {}
            Junction::Stop => self.stop_at(&seg, next.as_ref(), &place)?,
            Junction::Smooth => self.join(&seg, next.as_ref().expect("a junction has a next segment")),
            Junction::Blend(b) => {
                let n = next.as_mut().expect("a junction has a next segment");
                self.push_blend(&seg, n, b, tolerance, place)?;
            }
        }
        Ok(next)
    }

    /// How `seg` meets `next`, and the corner's tolerance: the smaller of its two segments' (G61/G64
    /// per block).
    fn junction(&self, seg: &Pending, next: Option<&Pending>) -> (Junction, Real) {
        let limits = self.opts.limits;
        let l = seg.curve.length();
        let tolerance = next.map_or(0.0, |n| {
            seg.spec.tolerance.unwrap_or(limits.tolerance).min(n.spec.tolerance.unwrap_or(limits.tolerance))
        });
        let junction = match next {
            None => Junction::End,
            Some(n) => {
                let before = seg.curve.frame(l).tangent;
                let after = n.curve.frame(0.0).tangent;
                let angle = turn_angle(&before, &after);
                let zero = l == 0.0 || n.curve.length() == 0.0;
                if !(is_feed(seg) && is_feed(n)) || zero {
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
                        share(seg, l).min(share(n, n.curve.length())).min(l - seg.start_trim).max(0.0);
                    match corner_blend(&seg.curve, &n.curve, tolerance, max_trim) {
                        Some(b) if b.deviation < BLEND_MIN_DEVIATION => Junction::Smooth,
                        Some(b) => Junction::Blend(b),
                        None => Junction::Stop,
                    }
                }
            }
        };
        (junction, tolerance)
    }

    /// The segment's own span, between its start trim and `end_trim` before its end: an
    /// explicit segment's timed span, a feed span (or a turn in place, for a segment without
    /// length), or a dwell's hold.
    fn push_body(&mut self, seg: &Pending, place: &Arc<str>, end_trim: Real) -> Result<()> {
        let limits = self.opts.limits;
        let l = seg.curve.length();
        let dpsi = seg.spec.psi_end - seg.psi_start;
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
                    return Err(refused(place, Refusal::FeedAfterTurning { omega_end: self.omega }));
                }
                if l == 0.0 {
                    if dpsi == 0.0 {
                        return Err(refused(place, Refusal::NoLengthNorRotation));
                    }
                    let least = psi_time(dpsi, &limits).max(self.turn_time_for_torques(seg, dpsi, place)?);
                    let samples = samples_for(least, self.opts.ts).max(1);
                    let turn = Profile::with_duration(dpsi, 0.0, 0.0, samples as Real * self.opts.ts);
                    self.push_hold(seg, place.clone(), samples, Some(turn))?;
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
                    self.push_hold(seg, place.clone(), samples, None)?;
                }
            }
        }
        Ok(())
    }

    /// An exact stop where `seg` meets `next`: counted (between two moves), refused after an
    /// explicit segment that ends moving, and the node there capped at 0.
    fn stop_at(&mut self, seg: &Pending, next: Option<&Pending>, place: &Arc<str>) -> Result<()> {
        let l = seg.curve.length();
        if l > 0.0 && next.is_some_and(|n| n.curve.length() > 0.0) {
            self.summary.exact_stops += 1;
        }
        let explicit_end = matches!(seg.spec.timing, Timing::Explicit { v_end, .. } if v_end > 0.0);
        if explicit_end {
            let n = next.expect("a junction has a next segment");
            let before = seg.curve.frame(l).tangent;
            let after = n.curve.frame(0.0).tangent;
            let Timing::Explicit { v_end, .. } = seg.spec.timing else { unreachable!() };
            return Err(refused(
                place,
                Refusal::CornerAtSpeed { turn_deg: turn_angle(&before, &after).to_degrees(), v_end },
            ));
        }
        if let Some(n) = self.nodes.back_mut() {
            n.cap = 0.0;
        }
        Ok(())
    }

    /// A junction passed without a stop or a blend: counted as joined where the tangent still
    /// turns (by more than [`CORNER_TOLERANCE`], a blend too small to keep), and where the curvature jumps the node's speed capped so that the normal
    /// acceleration's jump v^2 |dkappa| stays within `accel` (or a stop).
    fn join(&mut self, seg: &Pending, n: &Pending) {
        let limits = self.opts.limits;
        let l = seg.curve.length();
        if is_feed(seg)
            && is_feed(n)
            && turn_angle(&seg.curve.frame(l).tangent, &n.curve.frame(0.0).tangent) > CORNER_TOLERANCE
        {
            self.summary.joined += 1;
        }
        let dk = (n.curve.frame(0.0).curvature - seg.curve.frame(l).curvature).abs();
        if dk > CURVATURE_TOLERANCE {
            let stop = self.opts.stop_at_curvature_jumps;
            // Under a jerk limit the step is what one period of it allows (a share of jerk x Ts,
            // seen by the samples as one period's change), and the cells on either side change
            // their speed with half their jerk, so that the period across the jump stays within
            // jerk x Ts.
            let jerk = limits.jerk_limit();
            let step = if jerk.is_finite() {
                limits.accel.min(JUMP_JERK_SHARE * jerk * self.opts.ts)
            } else {
                limits.accel
            };
            if let Some(node) = self.nodes.back_mut() {
                node.cap = node.cap.min(if stop { 0.0 } else { (step / dk).sqrt() });
                node.jump = Some(dk);
            }
            if jerk.is_finite()
                && let Some(cell) = self.cells.back_mut()
            {
                cell.jerk *= 0.5;
            }
        }
    }

    /// The corner's blend as a feed span of its own, at the slower of the two feeds; `n` starts
    /// after the blend's trim.
    fn push_blend(
        &mut self,
        seg: &Pending,
        n: &mut Pending,
        b: crate::trajectory::blend::Blend,
        tolerance: Real,
        place: Arc<str>,
    ) -> Result<()> {
        let limits = self.opts.limits;
        self.summary.blends += 1;
        self.summary.max_deviation = self.summary.max_deviation.max(b.deviation);
        self.summary.max_tolerance = self.summary.max_tolerance.max(tolerance);
        let trim = b.trim;
        let curve = Arc::new(Geometry::Blend(b.curve));
        let len = curve.length();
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
        })
    }

    /// With torque limits, the shortest time of a rest-to-rest turn of `dpsi` in place (the
    /// quintic of eq. 9's completion: peak speed 1.875 dpsi / T, peak acceleration
    /// 5.7735 dpsi / T^2) whose peak acceleration stays within the torques' cap at its peak
    /// speed (`TorqueCaps` with psi as the path parameter, the smallest over nine probes of the
    /// turn): T doubled until it fits, then bisected. 0 without torque limits.
    fn turn_time_for_torques(&self, seg: &Pending, dpsi: Real, place: &Arc<str>) -> Result<Real> {
        let Some(robot) = self.opts.robot.clone().filter(|_| self.opts.torques) else { return Ok(0.0) };
        let dynamics = crate::dynamics::Dynamics::new(robot);
        let at = seg.curve.frame(0.0).point;
        let mut caps = TorqueCaps::NONE;
        for k in 0..=8 {
            let pose = Pose::new(at.x, at.y, seg.psi_start + dpsi * k as Real / 8.0);
            let w = Pose::new(0.0, 0.0, 1.0);
            caps = caps.tighter(probe_torque_caps(
                &dynamics,
                &pose,
                &w,
                &[],
                self.opts.limits.torque_min,
                place,
            )?);
        }
        let d = dpsi.abs();
        let fits = |t: Real| QUINTIC_PEAK_ACCEL * d / (t * t) <= caps.accel_at(QUINTIC_PEAK_SPEED * d / t);
        let mut hi = 1e-3_f64.max(QUINTIC_PEAK_SPEED * d / caps.speed.min(Real::MAX));
        let mut tries = 0;
        while !fits(hi) {
            hi *= 2.0;
            tries += 1;
            if tries > 80 {
                return Err(refused(place, Refusal::NoSpeed));
            }
        }
        let mut lo = 0.5 * hi;
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if fits(mid) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(hi)
    }

    pub(super) fn push_hold(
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

    pub(super) fn push_span(&mut self, span: Span) -> Result<()> {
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
                    let cells::Caps { cap, acc, kappa, k3, jerk, torques } =
                        self.cell_limits(&span, s0, s1, feed, kmax)?;
                    cells.push(Cell {
                        span: id,
                        s0,
                        s1,
                        cap,
                        acc,
                        feed: true,
                        whole: n == 1,
                        kappa,
                        k3,
                        jerk,
                        torques,
                    });
                }
                self.spans.push_back(span);
                for c in cells {
                    self.push_cell(c, None);
                }
            }
            SpanKind::Explicit { v_end, .. } => {
                let (sa, sb) = (span.sa, span.sb);
                self.spans.push_back(span);
                self.push_cell(Cell::timed(id, sa, sb, Real::INFINITY), Some(v_end));
            }
            SpanKind::Hold { .. } => {
                let s = span.sb;
                self.spans.push_back(span);
                if let Some(n) = self.nodes.back_mut() {
                    n.cap = 0.0;
                }
                self.push_cell(Cell::timed(id, s, s, 0.0), Some(0.0));
            }
        }
        Ok(())
    }

    /// Closes the open node (its forward speed, now that both its cells are known) and appends
    /// `cell` with a new open node (fixed at `end_speed` if given).
    pub(super) fn push_cell(&mut self, cell: Cell, end_speed: Option<Real>) {
        let mut cell = cell;
        if self.nodes.back().is_some_and(|n| n.jump.is_some()) {
            // the cell after a curvature jump: half the jerk limit (see `join`)
            cell.jerk *= 0.5;
        }
        if cell.feed
            && let Some(n) = self.nodes.back_mut()
        {
            n.cap = n.cap.min(cell.cap);
        }
        self.close_last_node();
        self.cells.push_back(cell);
        let node = match end_speed {
            Some(v) => Node::fixed_at(v),
            None => Node::open(cell.cap),
        };
        self.nodes.push_back(node);
        self.since_pass += 1;
    }

    /// The forward pass at the last node ([`Self::close_node`]).
    pub(super) fn close_last_node(&mut self) {
        let len = self.nodes.len();
        if len >= 2 {
            self.close_node(len - 1);
        }
    }

    /// The forward pass at node `j`: the fastest speed within its cap that the cell before it
    /// reaches from node j - 1 (v = sqrt(v_prev^2 + (4/3) a ds) within the jerk bound,
    /// [`Cell::next_speed`]), or that the ramp arriving at node j - 1 reaches if it goes on
    /// through that cell as one polynomial ([`Run`]).
    pub(super) fn close_node(&mut self, j: usize) {
        let prev = self.nodes[j - 1];
        let cell = self.cells[j - 1];
        let node = &mut self.nodes[j];
        node.from = None;
        if node.fixed {
            node.run = None;
            return;
        }
        if !cell.feed {
            node.v = node.cap;
            node.run = None;
            return;
        }
        let mut best = (cell.next_speed(prev.v).min(cell.cap), Run::start(prev.v, cell.s0, &cell));
        if let Some(run) = prev.run.and_then(|r| r.extend(&cell)) {
            let v = run.reach(cell.s1, &cell);
            if v > best.0 {
                best = (v, run);
            }
        }
        node.v = node.cap.min(best.0);
        node.from = Some((best.1.span, best.1.at));
        // a node whose cap stops the ramp is where the next one starts
        node.run = (node.v >= best.0).then_some(best.1);
    }
}
