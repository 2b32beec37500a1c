//! Trajectory planning (the paper's §3): paths of lines, arcs, spirals, Ferguson cubics, Bézier
//! curves and B-splines, time-parameterised by the acceleration polynomial (eqs. 4–14) and sampled
//! at t = k Ts (eq. 15); G-code as an input.
//!
//! Entry points: [`PathSpec::from_toml_str`] (docs/planning.md#the-path-file) or [`gcode::parse`] give a [`PathSpec`];
//! [`Plan::new`] plans it; [`Plan::samples`] samples it; [`crate::checks::check_robot`] checks the samples
//! against a robot; [`demo_path`] is the paper's Fig. 7 path.

#[cfg(feature = "std")]
mod blend;
#[cfg(feature = "std")]
mod cubic;
#[cfg(feature = "std")]
mod frame;
#[cfg(feature = "std")]
pub mod gcode;
#[cfg(feature = "std")]
mod geometry;
#[cfg(feature = "std")]
mod path;
#[cfg(feature = "std")]
mod planner;
#[cfg(feature = "std")]
mod quadrature;
#[cfg(feature = "std")]
mod spline;
pub mod time_law;
#[cfg(feature = "std")]
mod torques;

// Each public item has one path: the modules are private and their items are re-exported here
// (gcode and time_law stay namespaces of their own).
#[cfg(feature = "std")]
pub use blend::{Blend, corner_blend};
#[cfg(feature = "std")]
pub use cubic::{BlendCurve, Cubic, CubicPath, Piece, PolyPath, Quintic};
#[cfg(feature = "std")]
pub use frame::Frame;
#[cfg(feature = "std")]
pub use geometry::{Geometry, Line, Spiral};
#[cfg(feature = "std")]
pub use path::{
    ARC_TOLERANCE, ArcSegment, BezierSegment, BsplineSegment, HermiteSegment, Limits, LineSegment, Motion,
    PathSpec, SegmentEntry, SegmentKind, SegmentSpec, SpiralSegment, Timing,
};
#[cfg(feature = "std")]
pub use planner::{
    Clock, CurvatureJump, LISTED_JUMPS, Plan, PlanOptions, PlanPiece, PlanStream, PlanSummary, PsiLaw,
    TrajectorySample,
};
#[cfg(feature = "std")]
pub use spline::{bspline, rms_distance};
#[cfg(feature = "std")]
pub use torques::{PlanTorques, largest_preload};

/// The most samples a trajectory or a simulation may have unless the caller asks for more: 10^7,
/// about 600 MB of `plan` CSV, 5.5 h at Ts = 2 ms, 17 min at 10 kHz. One budget for `plan
/// --max-samples`, Python's `max_samples` and a scenario's periods, checked from the duration
/// before anything is sampled: a dwell of a day (`G4 P100000`) wrote 2.9 GB within the old
/// budget of 10^8 before anyone could look at it.
pub const SAMPLE_BUDGET: u64 = 10_000_000;

/// The paper's demonstration path (Fig. 7) on the `paper` robot, as a path file: from the
/// workspace centre an Archimedean spiral of 1.5 turns out to a radius of 0.12 m, then an arc back
/// to the centre; the orientation follows a slow sine-like trend (up to 0.25 rad on the spiral,
/// back to 0 on the arc: each a smoothstep along the path, whose shape is a smoothed half-wave).
/// Feed speed 0.1 m/s within the limits below. The paper gives no dimensions; these are ours.
///
/// The arc is tangent to the spiral where they meet: its centre lies on the spiral's end normal,
/// at the radius 0.0603368 m that brings it back through the centre (0.5, 0.5). With
/// b = 0.12 / (3 pi) the spiral's end tangent is (-b, -0.12) / |.|, so the centre is
/// (0.38, 0.5) + rho (0.12, -b) / |.| = (0.44, 0.5 - 0.02 / pi). The curvature still changes
/// there (8.4 -> 16.6 1/m): the normal acceleration steps by v^2 8.2 1/m = 0.082 m/s^2 at the
/// feed, within `accel`, and the plan reports it.
#[cfg(feature = "std")]
pub const DEMO_PATH: &str = r#"# The paper's Fig. 7 path: spiral and arc, psi with a slow sine trend.
start = [0.5, 0.5, 0.0]
[limits]
speed = 0.1
accel = 1.0
omega = 1.0
alpha = 5.0
[[segment]]
kind = "spiral"
center = [0.5, 0.5]
turns = 1.5
end_radius = 0.12
ccw = true
psi_end = 0.25
speed = 0.1
[[segment]]
kind = "arc"
center = [0.44, 0.4936338022763242]
to = [0.5, 0.5]
ccw = true
psi_end = 0.0
speed = 0.1
"#;

/// The paper's demonstration path ([`DEMO_PATH`]) parsed.
#[cfg(feature = "std")]
#[must_use]
pub fn demo_path() -> PathSpec {
    PathSpec::from_toml_str(DEMO_PATH).expect("the built-in demo path is valid")
}
