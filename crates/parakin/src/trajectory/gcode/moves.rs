//! The moves a block emits: lines (merged by G64 Q), arcs (in the plane and projected from
//! G18/G19), dwells, the approach; and their geometric helpers.

#[allow(unused_imports)]
use crate::prelude::*;

use super::lex::Block;
use super::*;

/// Where a move comes from: its program line and its motion code as written (`G2`), which name
/// its segment's place.
#[derive(Debug, Clone, Copy)]
pub(super) struct Source<'a> {
    /// The program line, 1-based.
    pub(super) line: usize,
    /// The motion code as written.
    pub(super) code: &'a str,
}

/// The plane of an arc followed as its projection: XZ (G18) or YZ (G19), with its axes' names.
struct ArcPlane {
    /// G18 (else G19).
    xz: bool,
    /// "XZ" or "YZ".
    name: &'static str,
    /// The XY axis that must not move (Y for G18, X for G19): it would make a helix.
    across: char,
    /// The XY axis followed (X for G18, Y for G19).
    along: char,
    /// The XY centre word the plane does not have (J for G18, I for G19).
    off_axis: char,
    /// The centre words of (u, v).
    centre_letters: (char, char),
}

impl ArcPlane {
    fn of(plane: u32) -> Self {
        if plane == 18 {
            Self { xz: true, name: "XZ", across: 'Y', along: 'X', off_axis: 'J', centre_letters: ('K', 'I') }
        } else {
            Self { xz: false, name: "YZ", across: 'X', along: 'Y', off_axis: 'I', centre_letters: ('J', 'K') }
        }
    }

    /// (u, v) of an XY point at height `z`: (Z, X) for G18, (Y, Z) for G19, the order in which G2
    /// is clockwise.
    fn uv(&self, xy: &Vector2<Real>, z: Real) -> Vector2<Real> {
        if self.xz { Vector2::new(z, xy.x) } else { Vector2::new(xy.y, z) }
    }

    /// What cannot be followed: a helix (the plane's third axis moving), C, the other plane's
    /// centre word.
    fn check(
        &self,
        b: &Block<'_>,
        start: Vector2<Real>,
        end: Vector2<Real>,
        tol: Real,
        code: &str,
    ) -> core::result::Result<(), String> {
        let (name, across, off_axis) = (self.name, self.across, self.off_axis);
        let fixed = usize::from(self.xz); // the XY component that must not move: y for G18, x for G19
        if (end[fixed] - start[fixed]).abs() > tol {
            return Err(format!(
                "`{code}`: a helix ({across} moving with an arc in the {name} plane) cannot be followed: its projection on the robot's plane is a curve"
            ));
        }
        if b.get('C').is_some() {
            return Err(format!("`{code}`: C with an arc in the {name} plane cannot be followed"));
        }
        if b.get(off_axis).is_some() {
            return Err(format!("`{code}`: {off_axis} is not a centre word of an arc in the {name} plane"));
        }
        Ok(())
    }
}

/// An arc's angles about its centre: where it starts and how far it sweeps (positive for G3).
struct SweptArc {
    t0: Real,
    sweep: Real,
}

impl SweptArc {
    /// The arc from `a` to `e` about `centre`: a sweep in (0, 2 pi] (a full turn when it ends
    /// where it starts), negative for G2.
    fn new(centre: Vector2<Real>, a: Vector2<Real>, e: Vector2<Real>, ccw: bool) -> Self {
        let angle = |p: Vector2<Real>| (p.y - centre.y).atan2(p.x - centre.x);
        let (t0, t1) = (angle(a), angle(e));
        let full = (e - a).norm() <= GEOMETRY_EPS;
        let tau = core::f64::consts::TAU;
        let sweep = if full { tau } else { (t1 - t0).rem_euclid(tau) };
        let sweep = if ccw {
            sweep
        } else if full {
            -tau
        } else {
            -((t0 - t1).rem_euclid(tau))
        };
        Self { t0, sweep }
    }

    /// How far along the sweep the angle `t` comes, where it is passed strictly inside it.
    fn passed(&self, t: Real) -> Option<Real> {
        let tau = core::f64::consts::TAU;
        let f = if self.sweep > 0.0 { (t - self.t0).rem_euclid(tau) } else { (self.t0 - t).rem_euclid(tau) };
        (f > 1e-12 && f < self.sweep.abs() - 1e-12).then_some(f)
    }
}

/// A segment of the program's line `line`, named as both readers name it: "line N (G1)"; no
/// corner tolerance of its own (the built-in reader's [`Segments::segment`] gives the modal one).
pub(super) fn segment(
    geometry: Geometry,
    psi_end: Real,
    timing: Timing,
    motion: Motion,
    line: usize,
    code: &str,
) -> SegmentSpec {
    SegmentSpec {
        geometry,
        psi_end,
        timing,
        place: format!("line {line} ({code})"),
        line,
        motion,
        tolerance: None,
    }
}

impl Segments<'_> {
    /// [`segment`] with the program's modal corner tolerance (G64 P).
    pub(super) fn segment(
        &self,
        geometry: Geometry,
        psi_end: Real,
        timing: Timing,
        motion: Motion,
        line: usize,
        code: &str,
    ) -> SegmentSpec {
        SegmentSpec { tolerance: self.tolerance, ..segment(geometry, psi_end, timing, motion, line, code) }
    }

    /// The approach move before the first one, from where the robot is to the program's start.
    pub(super) fn approach(&mut self, to: Vector2<Real>, psi: Real, line: usize) {
        self.started = true;
        let from = self.at;
        if (to - from).norm() <= GEOMETRY_EPS && (psi - self.at_psi).abs() <= 1e-15 {
            return;
        }
        self.notes.push(format!(
            "approach: a G0 move from the robot's start ({:.6}, {:.6}) to the program's first position ({:.6}, {:.6}), {:.3} mm, before line {line}",
            from.x,
            from.y,
            to.x,
            to.y,
            (to - from).norm() * 1e3
        ));
        let seg = self.segment(
            Geometry::Line(Line::new(from, to)),
            psi,
            Timing::Feed { speed: self.opt.limits.speed },
            Motion::Rapid,
            line,
            "approach",
        );
        self.at = to;
        self.at_psi = psi;
        self.queue.push_back(seg);
    }

    pub(super) fn emit(&mut self, seg: SegmentSpec) {
        self.at = seg.geometry.end();
        self.at_psi = seg.psi_end;
        self.queue.push_back(seg);
    }

    pub(super) fn flush_run(&mut self) {
        if let Some(run) = self.run.take() {
            let end = *run.points.last().expect("a run has a point");
            if (end - run.start).norm() <= GEOMETRY_EPS {
                // a run that comes back to its start (out and back within Q) would merge into a
                // line of no length: its moves as programmed instead
                let mut from = run.start;
                for &p in &run.points {
                    if (p - from).norm() > GEOMETRY_EPS {
                        let mut seg = self.segment(
                            Geometry::Line(Line::new(from, p)),
                            self.at_psi,
                            Timing::Feed { speed: run.speed },
                            Motion::Feed,
                            run.line,
                            "G1",
                        );
                        seg.tolerance = run.tolerance;
                        self.emit(seg);
                        from = p;
                    }
                }
                return;
            }
            // how far the programmed moves are from the one line that stands for them
            let (inner, _) = run.points.split_at(run.points.len() - 1);
            let deviation = inner.iter().map(|p| distance_to_line(p, &run.start, &end)).fold(0.0, Real::max);
            let off_path = deviation > GEOMETRY_EPS;
            let mut seg = self.segment(
                Geometry::Line(Line::new(run.start, end)),
                self.at_psi,
                Timing::Feed { speed: run.speed },
                // off the programmed path, as a blend is (within the tolerance: see `merge_within`)
                if off_path { Motion::Blend } else { Motion::Feed },
                run.line,
                "G1",
            );
            // its corners blended within what the merge left of the corner tolerance, so that the
            // path stays within it of the program
            seg.tolerance = if off_path {
                Some((run.tolerance.unwrap_or(self.opt.limits.tolerance) - deviation).max(0.0))
            } else {
                run.tolerance
            };
            self.emit(seg);
        }
    }

    /// G64 Q's tolerance as merged: Q, but no more than half the corner tolerance P where there
    /// is one, so that the blends at a merged line's ends keep at least half of P and the path
    /// stays within P of the program. (LinuxCNC lets the two add up; a path that leaves the
    /// program by more than the tolerance it was given would not say so.)
    fn merge_within(&self, q: Real) -> Real {
        let p = self.tolerance.unwrap_or(self.opt.limits.tolerance);
        if p > 0.0 { q.min(0.5 * p) } else { q }
    }

    pub(super) fn push_line(
        &mut self,
        end: Vector2<Real>,
        psi_end: Real,
        motion: Motion,
        speed: Real,
        src: Source<'_>,
    ) -> core::result::Result<(), String> {
        let Source { line, code } = src;
        let to = self.place(&end);
        if !self.started {
            if motion == Motion::Rapid && self.absolute {
                // the program's first move is a positioning move: the approach goes there directly
                self.pos = end;
                self.psi = psi_end;
                self.approach(to, psi_end, line);
                return Ok(());
            }
            let zero = self.place(&self.pos);
            self.approach(zero, self.psi, line);
        }
        self.pos = end;
        let psi0 = self.psi;
        self.psi = psi_end;
        let from = self.run.as_ref().map_or(self.at, |r| *r.points.last().expect("a run has a point"));
        if (to - from).norm() <= GEOMETRY_EPS && (psi_end - psi0).abs() <= 1e-15 {
            return Ok(());
        }
        // G64 Q: merge runs of G1 moves that stay within q of one line
        if let (Some(q), Motion::Feed) = (self.naive, motion)
            && psi_end == psi0
        {
            let q = self.merge_within(q);
            if let Some(run) = &mut self.run {
                let fits = run.speed == speed
                    && run.tolerance == self.tolerance
                    && run.points.len() < 256
                    && follows_line(&run.points, &run.start, &to, q);
                if fits {
                    run.points.push(to);
                    return Ok(());
                }
            }
            self.flush_run();
            self.run = Some(Run { start: self.at, points: vec![to], line, speed, tolerance: self.tolerance });
            return Ok(());
        }
        self.flush_run();
        let seg = self.segment(
            Geometry::Line(Line::new(self.at, to)),
            psi_end,
            Timing::Feed { speed },
            motion,
            line,
            code,
        );
        self.emit(seg);
        Ok(())
    }

    /// An arc in the XY plane (G2/G3) from the current position to `end`, its centre from the
    /// block's I/J or R (`get`), at `speed`.
    pub(super) fn push_arc(
        &mut self,
        end: Vector2<Real>,
        psi_end: Real,
        ccw: bool,
        get: &dyn Fn(char) -> Option<Real>,
        speed: Real,
        from: Source<'_>,
    ) -> core::result::Result<(), String> {
        let Source { line, code } = from;
        if !self.started {
            let zero = self.place(&self.pos);
            self.approach(zero, self.psi, line);
        }
        self.flush_run();
        let start = self.pos;
        let (i, j, r) = (get('I'), get('J'), get('R'));
        if get('K').is_some() {
            self.ignore("K".into(), "arc centre along Z in the XY plane", line);
        }
        // g-code.html#gcode:g2-g3: centre format (I, J relative to the start in G91.1,
        // absolute in G90.1) or radius format (R > 0 the short way, R < 0 the long way)
        let center = match (i.is_some() || j.is_some(), r) {
            (true, Some(_)) => return Err(format!("`{code}`: an arc takes I/J or R, not both")),
            (true, None) => {
                // (interp_convert.cc: "I word missing in absolute center arc"; G91.1 takes a
                // missing offset as 0, G90.1 has no such default: the centre would be on an axis)
                if self.arc_absolute {
                    absolute_centre_given(code, ('I', i), ('J', j))?;
                }
                let ij = Vector2::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * self.units;
                if self.arc_absolute { self.offset() + ij } else { start + ij }
            }
            (false, Some(r)) => {
                radius_center(start, end, r * self.units, ccw).map_err(|m| format!("`{code}` R: {m}"))?
            }
            (false, None) => return Err(format!("`{code}`: an arc needs I/J or R")),
        };
        let (a, b, c) = (self.place(&start), self.place(&end), self.place(&center));
        let tolerance = ARC_TOLERANCE * self.opt.scale.max(1.0);
        // P turns: P - 1 full circles about the centre first (LinuxCNC's full turns), the
        // orientation turning over all of them (each circle its share), then the arc as written
        let turns = get('P').map_or(1, |p| p as u32).max(1);
        let psi0 = self.psi;
        let full =
            Geometry::Spiral(Spiral::arc(a, c, a, ccw, tolerance).map_err(|e| format!("`{code}`: {e}"))?);
        let partial =
            Geometry::Spiral(Spiral::arc(a, c, b, ccw, tolerance).map_err(|e| format!("`{code}`: {e}"))?);
        let total = Real::from(turns - 1) * full.length() + partial.length();
        let mut done = 0.0;
        for _ in 1..turns {
            done += full.length();
            let psi = psi0 + (psi_end - psi0) * done / total;
            let seg = self.segment(full.clone(), psi, Timing::Feed { speed }, Motion::Feed, line, code);
            self.emit(seg);
        }
        self.pos = end;
        self.psi = psi_end;
        let seg = self.segment(partial, psi_end, Timing::Feed { speed }, Motion::Feed, line, code);
        self.emit(seg);
        Ok(())
    }

    /// An arc in the XZ (G18) or YZ (G19) plane, followed as its projection on the robot's plane:
    /// a line along X (G18) or Y (G19) from the start to the end, out to the arc's extreme and back
    /// where it passes one, at F along the projection (as a G1 that moves Z too: the Z motion takes
    /// no time here). CAM programs use such arcs for lead-ins and lead-outs.
    ///
    /// The arc is worked out in its plane's axes (u, v) = (Z, X) for G18 and (Y, Z) for G19, the
    /// order in which G2 is clockwise (g-code.html#gcode:g2-g3), with the centre from I/K or J/K
    /// (relative to the start in G91.1, absolute in G90.1) or from R. A helix (the third axis of
    /// the plane, Y in G18, X in G19, moving too) and C are refused: their projection is a curve.
    pub(super) fn push_projected_arc(
        &mut self,
        b: &Block<'_>,
        end: Vector2<Real>,
        ccw: bool,
        speed: Real,
        src: Source<'_>,
    ) -> core::result::Result<(), String> {
        let Source { line, code } = src;
        let plane = ArcPlane::of(self.plane);
        let start = self.pos;
        // (the placed tolerance of the arcs, in machine metres)
        let tol = ARC_TOLERANCE * self.opt.scale.max(1.0) / self.opt.scale;
        plane.check(b, start, end, tol, code)?;
        // Z in mm, as the tracked axis holds it (its offsets are not followed; only differences
        // count here), then in m
        let z0 = self.tracked[0].map_or(0.0, |t| t.value);
        let z1 = match b.get('Z') {
            None => z0,
            Some(v) if self.absolute => v * self.mm_per_unit(),
            Some(v) => z0 + v * self.mm_per_unit(),
        };
        let (z0, z1) = (z0 * 1e-3, z1 * 1e-3);
        let (a, e) = (plane.uv(&start, z0), plane.uv(&end, z1));
        let centre = self.projected_centre(&plane, b, (a, e), ccw, code)?;
        let radius = (a - centre).norm();
        if !(radius > GEOMETRY_EPS) {
            return Err(format!("`{code}`: {}", crate::error::GeometryError::CentreAtStart));
        }
        let end_radius = (e - centre).norm();
        if !((end_radius - radius).abs() <= tol) {
            let scale = self.opt.scale;
            let why = crate::error::GeometryError::NotOnCircle {
                start: radius * scale,
                end: end_radius * scale,
                tolerance: tol * scale,
            };
            return Err(format!("`{code}`: {why}"));
        }
        let arc = SweptArc::new(centre, a, e, ccw);
        // where the followed coordinate (v = X for G18, u = Y for G19) turns back: at the angles
        // where it is extreme, passed strictly inside the sweep
        let extremes = if plane.xz {
            [core::f64::consts::FRAC_PI_2, -core::f64::consts::FRAC_PI_2]
        } else {
            [0.0, core::f64::consts::PI]
        };
        let mut turns: Vec<Real> = extremes.iter().filter_map(|&t| arc.passed(t)).collect();
        turns.sort_by(Real::total_cmp);
        // Z's own extremes inside the sweep widen its tracked range (its ends are tracked by the
        // block's Z word): u = Z for G18 (extreme at 0 and pi), v = Z for G19 (at +-pi/2)
        let z_extremes = if plane.xz { [0.0, core::f64::consts::PI] } else { extremes };
        for t in z_extremes {
            if arc.passed(t).is_some() {
                let z =
                    if plane.xz { centre.x + radius * t.cos() } else { centre.y + radius * t.sin() } * 1e3;
                let tr = self.tracked[0].get_or_insert(Tracked {
                    value: z0 * 1e3,
                    blocks: 0,
                    first: line,
                    lo: z,
                    hi: z,
                });
                tr.lo = tr.lo.min(z);
                tr.hi = tr.hi.max(z);
            }
        }
        if !self.projected[usize::from(!plane.xz)] {
            self.projected[usize::from(!plane.xz)] = true;
            self.notes.push(format!(
                "line {line}: arcs in the {} plane (G{}) are followed as their projection on the robot's plane, a line along {} (the Z motion takes no time here)",
                plane.name, self.plane, plane.along
            ));
        }
        let psi = self.psi;
        for f in turns {
            let t = if arc.sweep > 0.0 { arc.t0 + f } else { arc.t0 - f };
            let mut p = start;
            if plane.xz {
                p.x = centre.y + radius * t.sin();
            } else {
                p.y = centre.x + radius * t.cos();
            }
            self.push_line(p, psi, Motion::Feed, speed, src)?;
        }
        self.push_line(end, psi, Motion::Feed, speed, src)
    }

    /// The centre of an arc in `plane` from `a` to `e` (in its (u, v) axes): from the block's
    /// centre words (relative to the start in G91.1, absolute in G90.1) or from R.
    fn projected_centre(
        &self,
        plane: &ArcPlane,
        b: &Block<'_>,
        (a, e): (Vector2<Real>, Vector2<Real>),
        ccw: bool,
        code: &str,
    ) -> core::result::Result<Vector2<Real>, String> {
        let letters = plane.centre_letters;
        let (cu, cv) = (b.get(letters.0), b.get(letters.1));
        match (cu.is_some() || cv.is_some(), b.get('R')) {
            (true, Some(_)) => Err(format!("`{code}`: an arc takes a centre or R, not both")),
            (true, None) => {
                if self.arc_absolute {
                    absolute_centre_given(code, (letters.0, cu), (letters.1, cv))?;
                }
                let d = Vector2::new(cu.unwrap_or(0.0), cv.unwrap_or(0.0)) * self.units;
                Ok(if self.arc_absolute {
                    let o = self.offset();
                    d + if plane.xz { Vector2::new(0.0, o.x) } else { Vector2::new(o.y, 0.0) }
                } else {
                    a + d
                })
            }
            (false, Some(r)) => {
                radius_center(a, e, r * self.units, ccw).map_err(|m| format!("`{code}` R: {m}"))
            }
            (false, None) => Err(format!(
                "`{code}`: an arc in the {} plane needs {} and {} or R",
                plane.name, letters.0, letters.1
            )),
        }
    }

    /// A dwell or a stop where the robot is. Before the program's first move in the plane it
    /// happens at the robot's start: the approach goes to the first programmed point afterwards
    /// (to program zero it went, a point the program never commands, perhaps out of reach).
    pub(super) fn push_dwell(&mut self, seconds: Real, line: usize) {
        self.flush_run();
        let p = self.at;
        let seg = self.segment(
            Geometry::Line(Line::new(p, p)),
            self.at_psi,
            Timing::Dwell { seconds },
            Motion::Dwell,
            line,
            if seconds > 0.0 { "G4" } else { "stop" },
        );
        self.queue.push_back(seg);
    }
}

pub(super) fn distance_to_line(p: &Vector2<Real>, a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    let d = b - a;
    let l = d.norm();
    if l <= DIVISION_GUARD { (p - a).norm() } else { crate::math::cross(&d, &(p - a)).abs() / l }
}

/// Whether the run's points, in order, stay within `q` of the segment a -> b and go along it
/// without turning back by more than `q`: only then is the line the path they make (a run that goes
/// out along the line and comes back, or past its end, is not a line from its first point to its
/// last; a stranger's V-carve lost its tips when the distance was to the infinite line).
pub(super) fn follows_line(points: &[Vector2<Real>], a: &Vector2<Real>, b: &Vector2<Real>, q: Real) -> bool {
    let d = b - a;
    let l = d.norm();
    if l <= DIVISION_GUARD {
        return points.iter().all(|p| (p - a).norm() <= q);
    }
    let mut furthest: Real = 0.0;
    points.iter().all(|p| {
        // the distance along the line from a [m]
        let s = (p - a).dot(&d) / l;
        let ok = distance_to_line(p, a, b) <= q && s >= -q && s <= l + q && s >= furthest - q;
        furthest = furthest.max(s);
        ok
    })
}

/// In G90.1 an arc's centre is given by both its words: a missing one is an error, as in
/// LinuxCNC ("I word missing in absolute center arc"); in G91.1 it is an offset of 0.
pub(super) fn absolute_centre_given(
    code: &str,
    (a, u): (char, Option<Real>),
    (b, v): (char, Option<Real>),
) -> core::result::Result<(), String> {
    // (the two letters in the alphabet's order: I and K for G18, whose arc is worked in (Z, X))
    let (first, second) = (a.min(b), a.max(b));
    let missing = |l: char| {
        Err(format!(
            "`{code}`: {l} missing: in G90.1 an arc's centre needs both {first} and {second} (absolute)"
        ))
    };
    match (u, v) {
        (None, _) => missing(a),
        (_, None) => missing(b),
        _ => Ok(()),
    }
}

/// The centre of an R-form arc from `a` to `b`: R > 0 the short way (<= 180 deg), R < 0 the long way.
pub(super) fn radius_center(
    a: Vector2<Real>,
    b: Vector2<Real>,
    r: Real,
    ccw: bool,
) -> core::result::Result<Vector2<Real>, String> {
    let chord = b - a;
    let d = chord.norm();
    if d <= GEOMETRY_EPS {
        return Err("an R-form arc cannot be a full circle (its end is its start): use I/J".into());
    }
    let half = d / 2.0;
    if r.abs() < half - ARC_TOLERANCE {
        return Err(format!("the radius {:.6} m is shorter than half the chord {half:.6} m", r.abs()));
    }
    let h = (r * r - half * half).max(0.0).sqrt();
    let mid = (a + b) / 2.0;
    let left = perp(&(chord / d));
    // Counter-clockwise short arcs have their centre on the left of the chord; clockwise on the right.
    let side = if ccw == (r > 0.0) { 1.0 } else { -1.0 };
    Ok(mid + left * (side * h))
}
