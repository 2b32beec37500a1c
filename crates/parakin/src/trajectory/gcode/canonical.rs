//! LinuxCNC's interpreter as the reader (`plan --interpreter rs274`): its canonical machine
//! commands, which it has expanded from the whole RS274/NGC dialect (O-word subroutines,
//! parameters and expressions, canned cycles, cutter compensation), turned into segments.
//!
//! The commands come as text, one a line, from the front end that ran the interpreter (the
//! command line runs LinuxCNC's Python module `gcode` with a canon object that prints them at
//! full precision). Positions are LinuxCNC's internal units, inches, with the work offsets
//! applied; angles in degrees; feed rates in inches a minute:
//!
//! ```text
//! rapid LINE X Y Z A B C         straight_traverse to (X, Y, Z) with C the orientation
//! feed LINE X Y Z A B C          straight_feed
//! arc LINE X Y CX CY TURNS Z A B C   arc_feed in the XY plane to (X, Y) about (CX, CY),
//!                                TURNS > 0 counter-clockwise (G3), < 0 clockwise, |TURNS| - 1
//!                                full circles first
//! dwell LINE SECONDS             G4
//! rate F                         the feed rate
//! plane P                        1 XY (arcs in other planes cannot be followed)
//! ```
//!
//! Placement and limits are the built-in reader's ([`GcodeOptions`]): program lengths scaled by
//! `scale` and placed at `origin`, G0 at `limits.speed`, F capped to it (said once), the first
//! motion in the plane preceded by an approach from the robot's start, Z ignored (the robot is
//! planar: a move of Z alone leaves it still).

#[allow(unused_imports)]
use crate::prelude::*;

use super::GcodeOptions;
use super::moves::segment;
use crate::error::{Error, GcodeError, RefusedLine, Result};
use crate::math::{Real, Vector2};
use crate::trajectory::geometry::{Geometry, Line, Spiral};
use crate::trajectory::path::{ARC_TOLERANCE, Motion, SegmentSpec, Timing};

/// Metres an inch.
const INCH: Real = 0.0254;
/// Below this a move in the plane is none \[m\].
const STILL: Real = 1e-12;

/// What the canonical commands made: the segments, and what to say about them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CanonicalProgram {
    /// The segments to plan, in order.
    pub segments: Vec<SegmentSpec>,
    /// Notes (the approach).
    pub notes: Vec<String>,
    /// Warnings (a capped feed).
    pub warnings: Vec<String>,
}

fn refused(line: usize, message: String) -> Error {
    Error::Gcode(GcodeError::Program { refused: vec![RefusedLine { line, message }], more: 0 })
}

/// The segments of LinuxCNC's canonical commands `text` (the format above), placed and limited
/// by `options`. A line that is not one of the commands, an arc outside the XY plane, or numbers
/// that are not finite are an error naming the command's source line.
pub fn canonical_segments(text: &str, options: &GcodeOptions) -> Result<CanonicalProgram> {
    let mut out = CanonicalProgram::default();
    let place = |x: Real, y: Real| options.origin + Vector2::new(x, y) * (INCH * options.scale);
    let mut at = options.start.xy();
    let mut psi = options.start.z;
    let mut started = false;
    let mut rate: Real = 0.0;
    let mut capped = false;
    let mut plane = 1;
    for (k, raw) in text.lines().enumerate() {
        let words: Vec<&str> = raw.split_whitespace().collect();
        let Some((&kind, rest)) = words.split_first() else { continue };
        let nums: Vec<Real> = rest
            .iter()
            .map(|w| w.parse::<Real>())
            .collect::<core::result::Result<_, _>>()
            .map_err(|_| refused(0, format!("canonical command {} is not numbers: `{raw}`", k + 1)))?;
        if nums.iter().any(|v| !v.is_finite()) {
            return Err(refused(
                0,
                format!("canonical command {}: a number that is not finite: `{raw}`", k + 1),
            ));
        }
        let line = nums.first().map_or(0, |&l| l.max(0.0) as usize);
        let want = |n: usize| -> Result<()> {
            if nums.len() == n {
                Ok(())
            } else {
                Err(refused(
                    line,
                    format!("canonical `{kind}` takes {n} numbers, got {}: `{raw}`", nums.len()),
                ))
            }
        };
        match kind {
            "rate" => {
                want(1)?;
                rate = nums[0] * INCH / 60.0;
            }
            "plane" => {
                want(1)?;
                plane = nums[0] as i64;
            }
            "dwell" => {
                want(2)?;
                let p = at;
                let timing = Timing::Dwell { seconds: nums[1].max(0.0) };
                out.segments.push(segment(
                    Geometry::Line(Line::new(p, p)),
                    psi,
                    timing,
                    Motion::Dwell,
                    line,
                    "G4",
                ));
            }
            "rapid" | "feed" => {
                want(7)?;
                let to = place(nums[1], nums[2]);
                let psi_end = nums[6].to_radians();
                if (to - at).norm() <= STILL && (psi_end - psi).abs() <= 1e-15 {
                    continue; // Z (or another axis) alone: the robot stays
                }
                let rapid = kind == "rapid";
                let speed = if rapid {
                    options.limits.speed
                } else {
                    feed(rate, options.limits.speed, &mut capped, line)?
                };
                if !started && !rapid {
                    approach(&mut out, options, &mut at, psi, line);
                }
                started = true;
                let (motion, code) = if rapid { (Motion::Rapid, "G0") } else { (Motion::Feed, "G1") };
                let line_to = Geometry::Line(Line::new(at, to));
                out.segments.push(segment(line_to, psi_end, Timing::Feed { speed }, motion, line, code));
                (at, psi) = (to, psi_end);
            }
            "arc" => {
                want(10)?;
                if plane != 1 {
                    return Err(refused(
                        line,
                        "an arc outside the XY plane (G18, G19) cannot be followed by a planar robot".into(),
                    ));
                }
                let (end, centre) = (place(nums[1], nums[2]), place(nums[3], nums[4]));
                let turns = nums[5] as i64;
                let psi_end = nums[9].to_radians();
                let speed = feed(rate, options.limits.speed, &mut capped, line)?;
                if !started {
                    approach(&mut out, options, &mut at, psi, line);
                }
                started = true;
                let ccw = turns > 0;
                let tolerance = ARC_TOLERANCE * options.scale.max(1.0);
                let arc = |to: Vector2<Real>| {
                    Spiral::arc(at, centre, to, ccw, tolerance)
                        .map(Geometry::Spiral)
                        .map_err(|e| refused(line, format!("arc: {e}")))
                };
                let (full, partial) = (arc(at)?, arc(end)?);
                let circles = turns.unsigned_abs().max(1) - 1;
                let total = circles as Real * full.length() + partial.length();
                let code = if ccw { "G3" } else { "G2" };
                let mut done = 0.0;
                let psi0 = psi;
                for _ in 0..circles {
                    done += full.length();
                    let psi = psi0 + (psi_end - psi0) * done / total;
                    out.segments.push(segment(
                        full.clone(),
                        psi,
                        Timing::Feed { speed },
                        Motion::Feed,
                        line,
                        code,
                    ));
                }
                out.segments.push(segment(
                    partial,
                    psi_end,
                    Timing::Feed { speed },
                    Motion::Feed,
                    line,
                    code,
                ));
                (at, psi) = (end, psi_end);
            }
            other => {
                return Err(refused(
                    line,
                    format!("`{other}` is no canonical command this reader knows: `{raw}`"),
                ));
            }
        }
    }
    if capped {
        out.warnings.push(format!("F above the speed limit {} m/s: capped to it", options.limits.speed));
    }
    Ok(out)
}

/// The feed speed of a feed move: F, capped at the speed limit (noted once); a feed move at F0 is
/// an error.
fn feed(rate: Real, limit: Real, capped: &mut bool, line: usize) -> Result<Real> {
    if !(rate > 0.0) {
        return Err(refused(line, "a feed move with no feed rate (F0 or no F)".into()));
    }
    if rate > limit {
        *capped = true;
    }
    Ok(rate.min(limit))
}

/// The approach from the robot's start to where the interpreter is before its first feed move
/// (program zero where nothing moved before), at the speed limit.
fn approach(
    out: &mut CanonicalProgram,
    options: &GcodeOptions,
    at: &mut Vector2<Real>,
    psi: Real,
    line: usize,
) {
    let to = options.origin;
    if (to - *at).norm() <= STILL {
        return;
    }
    out.notes.push(format!(
        "approach: a G0 move from the robot's start ({:.6}, {:.6}) to ({:.6}, {:.6}), before line {line}",
        at.x, at.y, to.x, to.y
    ));
    let mut seg = segment(
        Geometry::Line(Line::new(*at, to)),
        psi,
        Timing::Feed { speed: options.limits.speed },
        Motion::Rapid,
        line,
        "approach",
    );
    seg.place = "approach".into();
    out.segments.push(seg);
    *at = to;
}
