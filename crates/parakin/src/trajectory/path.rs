//! The path file (docs/planning.md#the-path-file) and the path specification the planner takes.

use serde::Deserialize;

use crate::named::named_enum;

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
                return Err(Error::Path {
                    place: "limits".into(),
                    message: format!("{name} must be positive, got {v}"),
                });
            }
        }
        for (name, v) in [
            ("tolerance", self.tolerance),
            ("drive_speed", self.drive_speed),
            ("drive_accel", self.drive_accel),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Path {
                    place: "limits".into(),
                    message: format!("{name} must be zero or positive, got {v}"),
                });
            }
        }
        Ok(())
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

impl SegmentKind {
    /// The geometry keys this kind takes (the timing keys apply to all).
    #[must_use]
    pub fn keys(self) -> &'static [&'static str] {
        match self {
            SegmentKind::Line => &["to"],
            SegmentKind::Arc => &["to", "center", "ccw"],
            SegmentKind::Spiral => &["center", "turns", "end_radius", "ccw", "start_angle"],
            SegmentKind::Hermite => &["to", "start_tangent", "end_tangent"],
            SegmentKind::Bezier => &["controls"],
            SegmentKind::Bspline => &["points", "smoothing"],
        }
    }
}

/// One `[\[segment\]]` table (docs/planning.md#the-path-file). Which keys apply depends on `kind`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SegmentEntry {
    /// The segment's kind; an unknown name is reported at its own line.
    pub kind: SegmentKind,
    pub to: Option<[Real; 2]>,
    pub center: Option<[Real; 2]>,
    pub ccw: Option<bool>,
    pub turns: Option<Real>,
    pub end_radius: Option<Real>,
    /// Spiral leaving its own centre: the direction it leaves in \[rad\] (default 0).
    pub start_angle: Option<Real>,
    pub start_tangent: Option<[Real; 2]>,
    pub end_tangent: Option<[Real; 2]>,
    pub controls: Option<Vec<[Real; 2]>>,
    pub points: Option<Vec<[Real; 2]>>,
    pub smoothing: Option<Real>,
    pub psi_end: Option<Real>,
    pub v_end: Option<Real>,
    pub omega_end: Option<Real>,
    pub speed: Option<Real>,
}

/// The path file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathFile {
    /// Start pose x, y, psi.
    pub start: [Real; 3],
    /// Limits for feed segments (defaults: [`Limits::default`]).
    pub limits: Option<Limits>,
    /// Stop where the curvature jumps (default false: the jumps are reported).
    pub stop_at_curvature_jumps: Option<bool>,
    /// The segments.
    pub segment: Vec<toml::Spanned<SegmentEntry>>,
}

/// The tolerance on an arc's radius mismatch between start and end \[m\] (as G-code controllers
/// allow): absorbed by a spiral that ends exactly at the end point.
pub const ARC_TOLERANCE: Real = 1e-5;

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

fn v2(a: [Real; 2]) -> Vector2<Real> {
    Vector2::new(a[0], a[1])
}

impl PathSpec {
    /// Parses a path file's text. Errors are one line with the line number (and the segment).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let file: PathFile = toml::from_str(text).map_err(|e| {
            let message = e.message().trim().replace('\n', "; ");
            let place =
                e.span().map_or_else(|| "path".to_string(), |s| format!("line {}", line_of(text, s.start)));
            Error::Path { place, message }
        })?;
        if !file.start.iter().all(|v| v.is_finite()) {
            return Err(Error::Path {
                place: "start".into(),
                message: "the start pose must be finite".into(),
            });
        }
        let limits = file.limits.unwrap_or_default();
        limits.validate()?;
        let mut at = v2([file.start[0], file.start[1]]);
        let mut psi = file.start[2];
        let mut segments = Vec::with_capacity(file.segment.len());
        if file.segment.is_empty() {
            return Err(Error::Path { place: "path".into(), message: "has no [[segment]]".into() });
        }
        for (i, spanned) in file.segment.iter().enumerate() {
            let line = line_of(text, spanned.span().start);
            let entry = spanned.get_ref();
            let place = format!("segment {} ({}, line {line})", i + 1, entry.kind);
            let mut seg = build(entry, at, psi, &place).map_err(|e| match e {
                Error::Path { .. } => e,
                other => Error::Path { place: place.clone(), message: other.to_string() },
            })?;
            seg.line = line;
            at = seg.geometry.end();
            psi = seg.psi_end;
            segments.push(seg);
        }
        Ok(Self {
            start: Pose::from(file.start),
            limits,
            segments,
            stop_at_curvature_jumps: file.stop_at_curvature_jumps.unwrap_or(false),
        })
    }
}

fn build(e: &SegmentEntry, start: Vector2<Real>, psi: Real, place: &str) -> Result<SegmentSpec> {
    let err = |message: String| Error::Path { place: place.to_string(), message };
    let need = |v: Option<[Real; 2]>, key: &str| v.map(v2).ok_or_else(|| err(format!("missing key `{key}`")));
    let kind = e.kind;
    let allowed = kind.keys();
    let present = [
        ("to", e.to.is_some()),
        ("center", e.center.is_some()),
        ("ccw", e.ccw.is_some()),
        ("turns", e.turns.is_some()),
        ("end_radius", e.end_radius.is_some()),
        ("start_angle", e.start_angle.is_some()),
        ("start_tangent", e.start_tangent.is_some()),
        ("end_tangent", e.end_tangent.is_some()),
        ("controls", e.controls.is_some()),
        ("points", e.points.is_some()),
        ("smoothing", e.smoothing.is_some()),
    ];
    for (key, is) in present {
        if is && !allowed.contains(&key) {
            return Err(err(format!("key `{key}` does not apply to a {}", e.kind)));
        }
    }
    let finite = |vals: &[Real]| vals.iter().all(|v| v.is_finite());
    let geometry = match kind {
        SegmentKind::Line => {
            let to = need(e.to, "to")?;
            Geometry::Line(Line::new(start, to))
        }
        SegmentKind::Arc => {
            let (to, c) = (need(e.to, "to")?, need(e.center, "center")?);
            Geometry::Spiral(
                Spiral::arc(start, c, to, e.ccw.unwrap_or(true), ARC_TOLERANCE)
                    .map_err(|x| err(x.to_string()))?,
            )
        }
        SegmentKind::Spiral => {
            let c = need(e.center, "center")?;
            let turns = e.turns.ok_or_else(|| err("missing key `turns`".into()))?;
            let r1 = e.end_radius.ok_or_else(|| err("missing key `end_radius`".into()))?;
            let sweep = turns * core::f64::consts::TAU;
            Geometry::Spiral(
                Spiral::new(start, c, sweep, r1, e.ccw.unwrap_or(true), e.start_angle.unwrap_or(0.0))
                    .map_err(|x| err(x.to_string()))?,
            )
        }
        SegmentKind::Hermite => {
            let (to, t0, t1) = (
                need(e.to, "to")?,
                need(e.start_tangent, "start_tangent")?,
                need(e.end_tangent, "end_tangent")?,
            );
            Geometry::Cubic(CubicPath::new(vec![Cubic::hermite(start, t0, to, t1)]))
        }
        SegmentKind::Bezier => {
            let c = e.controls.as_ref().ok_or_else(|| err("missing key `controls`".into()))?;
            if c.len() != 3 {
                return Err(err(format!("`controls` must be the 3 points after the start, got {}", c.len())));
            }
            Geometry::Cubic(CubicPath::new(vec![Cubic::bezier(start, v2(c[0]), v2(c[1]), v2(c[2]))]))
        }
        SegmentKind::Bspline => {
            let p = e.points.as_ref().ok_or_else(|| err("missing key `points`".into()))?;
            let pts: Vec<Vector2<Real>> = p.iter().map(|a| v2(*a)).collect();
            if !pts.iter().all(|q| finite(q.as_slice())) {
                return Err(err("`points` must be finite".into()));
            }
            Geometry::Cubic(bspline(start, &pts, e.smoothing.unwrap_or(0.0)).map_err(|x| err(x.to_string()))?)
        }
    };
    let length = geometry.length();
    if !length.is_finite() || !geometry.end().iter().all(|v| v.is_finite()) {
        return Err(err("the geometry is not finite (check the numbers)".into()));
    }
    let psi_end = e.psi_end.unwrap_or(psi);
    let timing = match (e.speed, e.v_end) {
        (Some(_), Some(_)) => {
            return Err(err("give either a feed `speed` or `v_end`/`omega_end`, not both".into()));
        }
        (Some(speed), None) => {
            if e.omega_end.is_some() {
                return Err(err("`omega_end` goes with `v_end`, not with a feed `speed`".into()));
            }
            if !(speed.is_finite() && speed > 0.0) {
                return Err(err(format!("`speed` must be positive, got {speed}")));
            }
            Timing::Feed { speed }
        }
        (None, Some(v_end)) => {
            let omega_end = e.omega_end.unwrap_or(0.0);
            if !(v_end.is_finite() && v_end >= 0.0 && omega_end.is_finite()) {
                return Err(err(format!(
                    "`v_end` must be a non-negative speed and `omega_end` finite, got {v_end}, {omega_end}"
                )));
            }
            Timing::Explicit { v_end, omega_end }
        }
        (None, None) => return Err(err("give `v_end` (and `omega_end`) or a feed `speed`".into())),
    };
    if !psi_end.is_finite() {
        return Err(err("`psi_end` must be finite".into()));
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
