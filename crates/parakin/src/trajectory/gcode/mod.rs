//! G-code input (`*.ngc`, `*.gcode`, `*.nc`, `*.tap`): RS274/NGC as LinuxCNC reads it and CAM
//! programs write it, in the XY plane of a planar robot.
//!
//! The meaning of every code follows the LinuxCNC G-code reference (linuxcnc.org/docs/html/
//! gcode/g-code.html, m-code.html and overview.html: "Order of Execution", "Modal Groups"); each
//! arm of the interpreter (modal.rs) names the section it follows. The reader is four files: this
//! one (the options, `parse` and `check`, the interpreter's state), lex.rs (words), modal.rs
//! (block by block) and moves.rs (the segments a block emits).
//!
//! **Reading.** Lines are read by a small lexer of our own (the RS274/NGC word grammar: a letter
//! and a number, spaces ignored anywhere, any case, `( )` and `;` comments, `N` numbers, `%`
//! delimiters, `/` block delete). The `gcode` crate that read programs before gave messages such
//! as "Unexpected: s (expected: number)" for `O100 sub` and stopped at the first; here every
//! word keeps its text, so each message names the line, the word and why, and every error of the
//! file is collected (the first 20 are listed).
//!
//! **What the robot follows**: G0, G1, G2/G3 (I/J or R) with F (units per minute, G94); G17;
//! G20/G21; G90/G91 and G90.1/G91.1 (arc centres absolute or relative: G91.1, LinuxCNC's
//! default, unless told); G4 P (a dwell, seconds; 10 s or more is warned about, since Marlin
//! and plotter firmwares mean milliseconds); G61/G61.1 (exact stop: tolerance 0) and
//! G64 [P tol] [Q q] (blending within P program units; G64 alone: the path limits' tolerance; Q
//! merges runs of G1 moves that stay within q of one line, LinuxCNC's naive CAM detector);
//! G54–G59.3 with G10 L2/L20; G92, G92.1, G92.2, G92.3; G53 (machine coordinates for one move);
//! G28/G30 (to the robot's home pose, through the given intermediate point, for the given axes);
//! M0/M1 (a stop); M2/M30 (the end); the C axis (degrees) is psi. A program number (`O0001`,
//! an O number without a LinuxCNC keyword after it, as Fanuc, Haas and Mastercam write it, and
//! Fanuc's ISO `:1001` or `:O1001`) is skipped.
//!
//! **What the planar robot does not have**: Z and the other axes (A, B, U, V, W) are tracked,
//! not followed: a move of them alone leaves the robot still, and each is summarised once (how
//! many blocks moved it, the first line, its range). Tool, spindle, coolant and other machine
//! codes (T, M6, S, M3/M4/M5, M7–M9, M17/M18/M84 (stepper motors), G40, G43/G49 H, G80, G94,
//! M62–M65, M100+, ...) are accepted
//! with one summary warning per code (count and first line).
//!
//! **Arcs in G18/G19** (CAM's lead-ins) are followed as their projection on the robot's plane: a
//! line along X (XZ) or Y (YZ), out to the arc's extreme and back where it passes one; a helix in
//! those planes is refused.
//!
//! **What cannot be followed** is an error: cutter compensation G41/G42, inverse-time and per-revolution feeds G93/G95, canned
//! cycles G73/G76/G81–G89, O-word subroutines and control flow (`o100 sub`, `o100 call`), `#` parameters and `[ ]`
//! expressions, and words the dialect does not have.
//!
//! **Placement**: machine coordinates (program units, after G20/G21) are multiplied by `scale`
//! and placed with machine (0, 0) at `origin` in the robot frame. The program starts at program
//! zero; where the robot starts elsewhere (its home pose, or a path file's start), a G0 approach
//! move goes first: straight to the target of the program's first move if that is an absolute
//! G0, to program zero otherwise. F is the speed along the placed path (it is not scaled).

use super::geometry::{Geometry, Line, Spiral};
use super::path::{ARC_TOLERANCE, Limits, Motion, PathSpec, SegmentSpec, Timing};
use crate::error::{Error, Result};
use crate::error::{GcodeError, PlanError};
use crate::math::{DIVISION_GUARD, GEOMETRY_EPS};
use crate::math::{Pose, Real, Vector2, perp};

/// Where and how a program is placed and limited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GcodeOptions {
    /// The robot-frame position of machine (0, 0) \[m\].
    pub origin: Vector2<Real>,
    /// Multiplies program lengths before the placement.
    pub scale: Real,
    /// The pose the robot is at when the program starts (its home, or a path file's start).
    pub start: Pose,
    /// The robot's home pose: where G28 and G30 go.
    pub home: Pose,
    /// Limits (G0 moves at `limits.speed`; F is capped to it).
    pub limits: Limits,
    /// Stop where the curvature jumps.
    pub stop_at_curvature_jumps: bool,
}

impl GcodeOptions {
    /// Program zero at `origin`, the robot starting at `start` (also its home), scale 1.
    #[must_use]
    pub fn at(origin: Vector2<Real>, start: Pose, limits: Limits) -> Self {
        Self { origin, scale: 1.0, start, home: start, limits, stop_at_curvature_jumps: false }
    }
}

pub use crate::error::RefusedLine;
pub use canonical::{CanonicalProgram, canonical_segments};

/// The errors of a program listed at once.
pub const LISTED_ERRORS: usize = 20;

/// What a reading of the whole program found besides its moves.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GcodeReport {
    /// One line per ignored code or axis (count and first line), per capped feed, etc.
    pub warnings: Vec<String>,
    /// What was added: the approach move.
    pub notes: Vec<String>,
    /// Segments the program gives (the approach included).
    pub segments: usize,
    /// The program's length in the plane, placed \[m\].
    pub length: Real,
    /// The time of its moves at their feeds (capped), without acceleration: length / feed
    /// summed over the moves, plus the dwells \[s\].
    pub feed_time: Real,
}

/// A parsed program: the path and the warnings about what was ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct GcodeProgram {
    /// The path, in the robot frame.
    pub path: PathSpec,
    /// One line per ignored code or axis (with counts), capped feeds, the approach move.
    pub warnings: Vec<String>,
    /// The reading's report.
    pub report: GcodeReport,
}

fn program_error(errors: &[RefusedLine], more: usize) -> Error {
    Error::Gcode(GcodeError::Program { refused: errors.to_vec(), more })
}

/// Parses a whole program into a path (both readings: first every error, then the moves).
pub fn parse(src: &str, options: &GcodeOptions) -> Result<GcodeProgram> {
    let report = check(src, options)?;
    let segments = Segments::new(src, *options)?.collect::<Result<Vec<_>>>()?;
    Ok(GcodeProgram {
        path: PathSpec {
            start: options.start,
            limits: options.limits,
            segments,
            stop_at_curvature_jumps: options.stop_at_curvature_jumps,
        },
        warnings: report.warnings.iter().chain(&report.notes).cloned().collect(),
        report,
    })
}

/// Reads the whole program once: every error (the first [`LISTED_ERRORS`] listed, each with its
/// line) and the summary warnings. [`crate::checks::check_gcode`] adds the robot's reach.
pub fn check(src: &str, options: &GcodeOptions) -> Result<GcodeReport> {
    check_with(src, options, |_| None)
}

/// [`check`] that also asks `inspect` about each segment as it is read; the first error it
/// returns is reported after the program's own errors (which are what a user fixes first).
pub fn check_with(
    src: &str,
    options: &GcodeOptions,
    mut inspect: impl FnMut(&SegmentSpec) -> Option<Error>,
) -> Result<GcodeReport> {
    let mut it = Segments::new(src, *options)?;
    let mut report = GcodeReport::default();
    let mut errors = Vec::new();
    let mut more = 0;
    let mut inspected: Option<Error> = None;
    while let Some(item) = it.next_item() {
        match item {
            Err(e) => {
                if errors.len() < LISTED_ERRORS {
                    errors.push(e);
                } else {
                    more += 1;
                }
            }
            Ok(seg) => {
                report.segments += 1;
                let l = seg.geometry.length();
                report.length += l;
                report.feed_time += match seg.timing {
                    Timing::Feed { speed } => l / speed,
                    Timing::Dwell { seconds } => seconds,
                    Timing::Explicit { .. } => 0.0,
                };
                if inspected.is_none() {
                    inspected = inspect(&seg);
                }
            }
        }
    }
    if !errors.is_empty() {
        return Err(program_error(&errors, more));
    }
    if report.segments == 0 {
        return Err(Error::Plan(PlanError::NoMotion));
    }
    if let Some(e) = inspected {
        return Err(e);
    }
    report.warnings = it.summary();
    report.notes = it.notes.clone();
    Ok(report)
}

mod canonical;
mod lex;
mod modal;
mod moves;

// ---------------------------------------------------------------------------------------------
// The interpreter's state (its block-by-block reading in modal.rs, the moves it emits in moves.rs)

/// A dwell this long (G4 P, seconds) is more likely milliseconds meant: warned about \[s\].
const LONG_DWELL: Real = 10.0;

/// An axis the robot does not have, tracked: blocks that moved it, the first line, its range.
#[derive(Debug, Clone, Copy)]
struct Tracked {
    value: Real,
    blocks: usize,
    first: usize,
    lo: Real,
    hi: Real,
}

/// A code accepted without effect: how often, and where first.
#[derive(Debug, Clone)]
struct Ignored {
    code: String,
    what: &'static str,
    count: usize,
    first: usize,
}

/// A run of G1 lines being merged (G64 Q).
#[derive(Debug, Clone)]
struct Run {
    start: Vector2<Real>,
    points: Vec<Vector2<Real>>,
    line: usize,
    speed: Real,
    tolerance: Option<Real>,
}

/// The program read block by block as a stream of segments (in the robot frame, starting where
/// the robot is). Errors come as they are met; [`check`] collects them all first.
#[derive(Debug)]
pub struct Segments<'a> {
    lines: core::iter::Enumerate<core::str::Lines<'a>>,
    opt: GcodeOptions,
    // modal state
    units: Real,
    absolute: bool,
    arc_absolute: bool,
    motion: Option<u32>,
    plane: u32,
    /// Whether an XZ (G18) or YZ (G19) arc was followed as its projection (noted once each).
    projected: [bool; 2],
    /// Dwells of LONG_DWELL or more: the first line and its P, how many, their sum \[s\].
    long_dwells: Option<(usize, Real, usize, Real)>,
    feed: Option<Real>,
    coord: usize,
    offsets: [Vector2<Real>; 9],
    g92: Vector2<Real>,
    g92_saved: Vector2<Real>,
    /// Machine position (program units times `units`, before scale and placement) \[m\].
    pos: Vector2<Real>,
    psi: Real,
    tolerance: Option<Real>,
    naive: Option<Real>,
    // bookkeeping
    tracked: [Option<Tracked>; 6],
    ignored: Vec<Ignored>,
    capped: Option<(usize, Real, usize)>,
    notes: Vec<String>,
    queue: std::collections::VecDeque<SegmentSpec>,
    run: Option<Run>,
    started: bool,
    ended: bool,
    at: Vector2<Real>,
    at_psi: Real,
}

/// The axes tracked but not followed.
const OTHER_AXES: [char; 6] = ['Z', 'A', 'B', 'U', 'V', 'W'];

/// Whether tracked axis `k` is linear (Z, U, V, W: tracked in mm) rather than rotary (A, B:
/// in the program's own numbers, degrees as a rule, which G20/G21 do not change).
fn linear(k: usize) -> bool {
    !matches!(OTHER_AXES.get(k), Some('A' | 'B'))
}

/// A number for a message: at most 6 significant digits, no float noise.
fn fmt_num(v: Real) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}
