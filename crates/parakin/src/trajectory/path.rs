//! The path file (docs/planning.md#the-path-file) and the path specification the planner takes.

use crate::error::{Place, PlanError, SegmentFault, SyntaxError, SyntaxFault};
use serde::Deserialize;

use crate::syntax::names::named_enum;
use crate::syntax::tagged_tables::{self as tagged, tagged_enum};

use super::cubic::{Cubic, CubicPath};
use super::geometry::{Geometry, Line, Spiral};
use super::spline::bspline;
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2};

/// Planning limits (docs/planning.md#the-path-file), used where a segment gives a feed `speed`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Path speed \[m/s\].
    #[serde(default = "Limits::default_speed")]
    pub speed: Real,
    /// Tangential and centripetal acceleration, each \[m/s^2\].
    #[serde(default = "Limits::default_accel")]
    pub accel: Real,
    /// Angular speed \[rad/s\].
    #[serde(default = "Limits::default_omega")]
    pub omega: Real,
    /// Angular acceleration \[rad/s^2\].
    #[serde(default = "Limits::default_alpha")]
    pub alpha: Real,
    /// How far the path may leave a corner between feed segments so as not to stop there \[m\]
    /// (a curvature-continuous blend); 0 = an exact stop at every corner (G61).
    #[serde(default)]
    pub tolerance: Real,
    /// Cap on every drive speed |q_i'| along the path \[rad/s\]; 0 = none (needs a robot).
    #[serde(default)]
    pub drive_speed: Real,
    /// Cap on every drive acceleration |q_i''| \[rad/s^2\]; 0 = none (needs a robot).
    #[serde(default)]
    pub drive_accel: Real,
    /// Cap on the length of the platform's planar jerk vector |d a / dt| \[m/s^3\], from the
    /// changes of speed and of curvature (v^3 dkappa/ds) alike; 0 = none.
    #[serde(default)]
    pub jerk: Real,
    /// Backlash-free preload \[N m\]: with torque limits (`plan --dynamics`), every drive keeps
    /// |tau_i| >= this with a sign that never changes, stops included; 0 = none.
    #[serde(default)]
    pub torque_min: Real,
}

impl Limits {
    fn default_speed() -> Real {
        0.2
    }
    fn default_accel() -> Real {
        2.0
    }
    fn default_omega() -> Real {
        2.0
    }
    fn default_alpha() -> Real {
        10.0
    }

    /// Checks that every limit is positive and finite.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in
            [("speed", self.speed), ("accel", self.accel), ("omega", self.omega), ("alpha", self.alpha)]
        {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Plan(PlanError::Limit { name, value: v, zero_allowed: false }));
            }
        }
        for (name, v) in [
            ("tolerance", self.tolerance),
            ("drive_speed", self.drive_speed),
            ("drive_accel", self.drive_accel),
            ("jerk", self.jerk),
            ("torque_min", self.torque_min),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Plan(PlanError::Limit { name, value: v, zero_allowed: true }));
            }
        }
        Ok(())
    }

    /// The jerk limit, infinite where none is set \[m/s^3\].
    #[must_use]
    pub fn jerk_limit(&self) -> Real {
        if self.jerk > 0.0 { self.jerk } else { Real::INFINITY }
    }

    /// Whether drive-space limits are set (they need a robot).
    #[must_use]
    pub fn has_drive_limits(&self) -> bool {
        self.drive_speed > 0.0 || self.drive_accel > 0.0
    }
}

impl Default for Limits {
    /// 0.2 m/s, 2 m/s^2, 2 rad/s, 10 rad/s^2; exact stops at corners (tolerance 0); no drive
    /// limits.
    fn default() -> Self {
        Self {
            speed: 0.2,
            accel: 2.0,
            omega: 2.0,
            alpha: 10.0,
            tolerance: 0.0,
            drive_speed: 0.0,
            drive_accel: 0.0,
            jerk: 0.0,
            torque_min: 0.0,
        }
    }
}

/// How a segment is timed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    /// The paper's formulation: speeds at the segment's end.
    Explicit {
        /// Path speed at the end \[m/s\].
        v_end: Real,
        /// Angular speed at the end \[rad/s\].
        omega_end: Real,
    },
    /// A feed speed; the planner chooses the junction speeds within the limits.
    Feed {
        /// Feed speed \[m/s\].
        speed: Real,
    },
    /// A stop of a given length at the segment's start point (G4); the segment has no length.
    Dwell {
        /// Duration \[s\].
        seconds: Real,
    },
}

/// What a segment (and each trajectory sample on it) is: the trajectory CSV's `motion` column (docs/formats.md#csv-files).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Motion {
    /// A positioning move (G0).
    Rapid,
    /// A programmed move at a feed (G1–G3, a path file's segment).
    #[default]
    Feed,
    /// A corner blend inserted by the planner.
    Blend,
    /// A dwell or programmed stop (G4, M0/M1).
    Dwell,
}

impl Motion {
    /// The name written in the trajectory CSV.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Motion::Rapid => "rapid",
            Motion::Feed => "feed",
            Motion::Blend => "blend",
            Motion::Dwell => "dwell",
        }
    }
}

impl core::fmt::Display for Motion {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// One segment ready for planning.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSpec {
    /// Its curve, starting where the previous segment ended.
    pub geometry: Geometry,
    /// Orientation at the end \[rad\].
    pub psi_end: Real,
    /// How it is timed.
    pub timing: Timing,
    /// Where it came from, for messages: "segment 3 (arc, line 12)" or "line 17 (G2)".
    pub place: String,
    /// The source line (of the path file's `[[segment]]` or the G-code block), 0 if none.
    pub line: usize,
    /// What kind of move it is.
    pub motion: Motion,
    /// Its own corner tolerance \[m\] (G-code's G61/G64 P), in place of the limits' `tolerance`.
    pub tolerance: Option<Real>,
}

/// A path ready for planning.
#[derive(Debug, Clone, PartialEq)]
pub struct PathSpec {
    /// Start pose (x, y, psi), at rest.
    pub start: Pose,
    /// Limits for feed segments.
    pub limits: Limits,
    /// The segments, in order.
    pub segments: Vec<SegmentSpec>,
    /// Stop where the curvature jumps (removes the jumps of the normal acceleration, at a cost in time).
    pub stop_at_curvature_jumps: bool,
}

named_enum! {
    /// A segment's `kind` in a path file.
    pub enum SegmentKind {
        /// A straight line to `to`.
        Line = "line",
        /// A circular arc about `center` to `to`.
        Arc = "arc",
        /// An Archimedean spiral about `center`.
        Spiral = "spiral",
        /// A Ferguson (Hermite) cubic with end tangents.
        Hermite = "hermite",
        /// A cubic Bézier curve.
        Bezier = "bezier",
        /// An interpolating or smoothing B-spline through `points`.
        Bspline = "bspline",
    }
    unknown = |other| ("unknown kind", " (line, arc, spiral, hermite, bezier, bspline)")
}

tagged_enum! {
    /// One `[\[segment\]]` table of a path file (docs/planning.md#the-path-file), tagged by its
    /// `kind`. Serde reads it with `#[serde(tag = "kind")]`; [`PathSpec::from_toml_str`] reads it
    /// key by key to report each mistake at its own line.
    pub enum SegmentEntry: SegmentKind, tag "kind";
    common {
        /// Orientation psi at the segment's end \[rad\] (default: the orientation at its start).
        psi_end: Option<Real>,
        /// Explicit timing: the path speed at the end \[m/s\] (the paper's time law, eqs. 5–14).
        v_end: Option<Real>,
        /// Explicit timing: the angular speed at the end \[rad/s\] (with `v_end`).
        omega_end: Option<Real>,
        /// Feed timing: the path speed \[m/s\] the planner keeps where the limits allow.
        speed: Option<Real>,
    }
    /// `kind = "line"`: a straight line from the previous end to `to`.
    Line(LineSegment) = "line" {
        /// The end point \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        to: [Real; 2],
    }
    /// `kind = "arc"`: a circular arc about `center` to `to` (a radius mismatch up to
    /// [`ARC_TOLERANCE`] is absorbed by a spiral).
    Arc(ArcSegment) = "arc" {
        /// The end point \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        to: [Real; 2],
        /// The centre \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        center: [Real; 2],
        /// Counter-clockwise (default true).
        ccw: Option<bool>,
    }
    /// `kind = "spiral"`: an Archimedean spiral about `center`.
    Spiral(SpiralSegment) = "spiral" {
        /// The centre \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        center: [Real; 2],
        /// The turns swept (> 0).
        turns: Real,
        /// The radius at the end \[m\].
        end_radius: Real,
        /// Counter-clockwise (default true).
        ccw: Option<bool>,
        /// A spiral leaving its own centre: the direction it leaves in \[rad\] (default 0).
        start_angle: Option<Real>,
    }
    /// `kind = "hermite"`: a Ferguson (Hermite) cubic to `to` with the end tangents.
    Hermite(HermiteSegment) = "hermite" {
        /// The end point \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        to: [Real; 2],
        /// The tangent r'(0) at the start \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        start_tangent: [Real; 2],
        /// The tangent r'(1) at the end \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::array")]
        end_tangent: [Real; 2],
    }
    /// `kind = "bezier"`: a cubic Bézier curve.
    Bezier(BezierSegment) = "bezier" {
        /// The 3 control points after the start \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::list")]
        controls: Vec<[Real; 2]>,
    }
    /// `kind = "bspline"`: an interpolating or smoothing cubic B-spline.
    Bspline(BsplineSegment) = "bspline" {
        /// The points after the start \[m\].
        #[serde(deserialize_with = "crate::syntax::arrays::list")]
        points: Vec<[Real; 2]>,
        /// The RMS distance allowed from the points \[m\] (default 0: through them).
        smoothing: Option<Real>,
    }
}

/// The keys every kind takes.
struct TimingKeys {
    psi_end: Option<Real>,
    v_end: Option<Real>,
    omega_end: Option<Real>,
    speed: Option<Real>,
}

impl SegmentEntry {
    fn timing(&self) -> TimingKeys {
        macro_rules! common {
            ($($kind:ident),*) => {
                match self {
                    $(Self::$kind(e) => TimingKeys { psi_end: e.psi_end, v_end: e.v_end, omega_end: e.omega_end, speed: e.speed },)*
                }
            };
        }
        common!(Line, Arc, Spiral, Hermite, Bezier, Bspline)
    }
}

/// The top of a path file: everything but the segments.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PathHead {
    #[serde(deserialize_with = "crate::syntax::arrays::array")]
    start: [Real; 3],
    limits: Option<Limits>,
    stop_at_curvature_jumps: Option<bool>,
    /// Taken out before the head is read (the segments are read one by one); declared so that an
    /// unknown key's message lists it among the file's keys.
    #[allow(dead_code)]
    segment: Option<serde::de::IgnoredAny>,
}

/// The tolerance on an arc's radius mismatch between start and end \[m\] (as G-code controllers
/// allow): absorbed by a spiral that ends exactly at the end point.
pub const ARC_TOLERANCE: Real = 1e-5;

fn v2(a: [Real; 2]) -> Vector2<Real> {
    Vector2::new(a[0], a[1])
}

/// A TOML or serde error at its line: `line 5: unknown field ...`.
fn toml_error(lines: &tagged::Lines, e: &toml::de::Error, otherwise: &'static str) -> Error {
    Error::Plan(PlanError::Syntax(lines.toml_error(e, otherwise)))
}

impl PathSpec {
    /// The time of the path at its feeds, without acceleration, dwells included \[s\]: a lower
    /// bound of the planned duration (each feed segment at the smaller of its feed and
    /// `limits.speed`; explicit segments count nothing), for a budget checked before planning.
    #[must_use]
    pub fn feed_time(&self) -> Real {
        self.segments
            .iter()
            .map(|s| match s.timing {
                Timing::Feed { speed } => s.geometry.length() / speed.min(self.limits.speed),
                Timing::Dwell { seconds } => seconds,
                Timing::Explicit { .. } => 0.0,
            })
            .sum()
    }

    /// Parses a path file's text. Errors are one line with the line number (and the segment).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        use toml::de::{DeTable, DeValue, Deserializer};
        let lines = tagged::Lines::new(text);
        let mut root = DeTable::parse(text).map_err(|e| toml_error(&lines, &e, "path"))?;
        // the segments are read one by one below; the rest of the file is the head
        let mut tables = Vec::new();
        if let Some(value) = tagged::take(root.get_mut(), "segment") {
            let span = value.span();
            match value.into_inner() {
                DeValue::Array(items) => tables.extend(items),
                _ => {
                    let fault = SyntaxFault::NotTable { key: "segment", array: true };
                    let place = Place::Line(lines.line_of(span.start));
                    return Err(Error::Plan(PlanError::Syntax(SyntaxError::at(place, fault))));
                }
            }
        }
        let head =
            PathHead::deserialize(Deserializer::from(root)).map_err(|e| toml_error(&lines, &e, "path"))?;
        if !head.start.iter().all(|v| v.is_finite()) {
            return Err(Error::Plan(PlanError::StartNotFinite));
        }
        let limits = head.limits.unwrap_or_default();
        limits.validate()?;
        if tables.is_empty() {
            return Err(Error::Plan(PlanError::NoSegments));
        }
        let mut at = v2([head.start[0], head.start[1]]);
        let mut psi = head.start[2];
        let mut segments = Vec::with_capacity(tables.len());
        for (i, table) in tables.into_iter().enumerate() {
            let line = lines.line_of(table.span().start);
            let entry = read_segment(&lines, table, i + 1)?;
            let place = format!("segment {} ({}, line {line})", i + 1, entry.kind());
            let mut seg = build(&entry, at, psi, &place, limits.speed)
                .map_err(|why| Error::Plan(PlanError::Segment { place: place.clone(), why }))?;
            seg.line = line;
            at = seg.geometry.end();
            psi = seg.psi_end;
            segments.push(seg);
        }
        Ok(Self {
            start: Pose::from(head.start),
            limits,
            segments,
            stop_at_curvature_jumps: head.stop_at_curvature_jumps.unwrap_or(false),
        })
    }
}

/// Reads segment `number`, each mistake at its own line where it has one.
fn read_segment(
    lines: &tagged::Lines,
    table: toml::Spanned<toml::de::DeValue<'_>>,
    number: usize,
) -> Result<SegmentEntry> {
    let entry = tagged::Entry { table: "segment", number: Some(number), noun: "segment" };
    tagged::read::<SegmentEntry>(lines, table, entry).map_err(|e| Error::Plan(PlanError::Syntax(e)))
}

fn build(
    e: &SegmentEntry,
    start: Vector2<Real>,
    psi: Real,
    place: &str,
    default_feed: Real,
) -> core::result::Result<SegmentSpec, SegmentFault> {
    let geometry_fault = |x: Error| SegmentFault::Geometry(Box::new(x));
    let finite = |vals: &[Real]| vals.iter().all(|v| v.is_finite());
    let geometry = match e {
        SegmentEntry::Line(l) => Geometry::Line(Line::new(start, v2(l.to))),
        SegmentEntry::Arc(a) => Geometry::Spiral(
            Spiral::arc(start, v2(a.center), v2(a.to), a.ccw.unwrap_or(true), ARC_TOLERANCE)
                .map_err(geometry_fault)?,
        ),
        SegmentEntry::Spiral(s) => {
            let sweep = s.turns * core::f64::consts::TAU;
            Geometry::Spiral(
                Spiral::new(
                    start,
                    v2(s.center),
                    sweep,
                    s.end_radius,
                    s.ccw.unwrap_or(true),
                    s.start_angle.unwrap_or(0.0),
                )
                .map_err(geometry_fault)?,
            )
        }
        SegmentEntry::Hermite(h) => Geometry::Cubic(CubicPath::new(vec![Cubic::hermite(
            start,
            v2(h.start_tangent),
            v2(h.to),
            v2(h.end_tangent),
        )])),
        SegmentEntry::Bezier(b) => {
            let c = &b.controls;
            if c.len() != 3 {
                return Err(SegmentFault::ControlPoints { got: c.len() });
            }
            Geometry::Cubic(CubicPath::new(vec![Cubic::bezier(start, v2(c[0]), v2(c[1]), v2(c[2]))]))
        }
        SegmentEntry::Bspline(b) => {
            let pts: Vec<Vector2<Real>> = b.points.iter().map(|a| v2(*a)).collect();
            if !pts.iter().all(|q| finite(q.as_slice())) {
                return Err(SegmentFault::NotFinite { key: "points" });
            }
            Geometry::Cubic(bspline(start, &pts, b.smoothing.unwrap_or(0.0)).map_err(geometry_fault)?)
        }
    };
    let e = e.timing();
    let length = geometry.length();
    if !length.is_finite() || !geometry.end().iter().all(|v| v.is_finite()) {
        return Err(SegmentFault::GeometryNotFinite);
    }
    let psi_end = e.psi_end.unwrap_or(psi);
    let timing = match (e.speed, e.v_end) {
        (Some(_), Some(_)) => {
            return Err(SegmentFault::FeedAndEndSpeed);
        }
        (Some(speed), None) => {
            if e.omega_end.is_some() {
                return Err(SegmentFault::OmegaWithFeed);
            }
            if !(speed.is_finite() && speed > 0.0) {
                return Err(SegmentFault::Speed { speed });
            }
            Timing::Feed { speed }
        }
        (None, Some(v_end)) => {
            let omega_end = e.omega_end.unwrap_or(0.0);
            if !(v_end.is_finite() && v_end >= 0.0 && omega_end.is_finite()) {
                return Err(SegmentFault::EndSpeeds { v_end, omega_end });
            }
            Timing::Explicit { v_end, omega_end }
        }
        // no timing of its own: the path's speed limit is its feed, as G-code's modal F is
        (None, None) if e.omega_end.is_some() => return Err(SegmentFault::OmegaWithFeed),
        (None, None) => Timing::Feed { speed: default_feed },
    };
    if !psi_end.is_finite() {
        return Err(SegmentFault::NotFinite { key: "psi_end" });
    }
    Ok(SegmentSpec {
        geometry,
        psi_end,
        timing,
        place: place.to_string(),
        line: 0,
        motion: Motion::Feed,
        tolerance: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_table_is_a_serde_tagged_enum() {
        let e: SegmentEntry =
            toml::from_str("kind = \"arc\"\nto = [0.6, 0.5]\ncenter = [0.55, 0.5]\nspeed = 0.1").unwrap();
        assert_eq!(e.kind(), SegmentKind::Arc);
        let SegmentEntry::Arc(a) = &e else { panic!("{e:?}") };
        assert_eq!((a.to, a.center, a.ccw, a.speed), ([0.6, 0.5], [0.55, 0.5], None, Some(0.1)));
        // each kind's struct refuses the keys of the others
        assert!(toml::from_str::<SegmentEntry>("kind = \"line\"\nto = [0.6, 0.5]\nturns = 1").is_err());
        // the key lists are the structs' fields, the timing keys in every kind
        for kind in SegmentKind::ALL {
            let keys = SegmentEntry::keys(kind);
            assert!(keys.ends_with(&["psi_end", "v_end", "omega_end", "speed"]), "{kind}: {keys:?}");
        }
        assert_eq!(
            SegmentEntry::keys(SegmentKind::Spiral)[..5],
            ["center", "turns", "end_radius", "ccw", "start_angle"]
        );
    }
}
