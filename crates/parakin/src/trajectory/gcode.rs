//! G-code input (`*.ngc`, `*.gcode`, `*.nc`): G0/G1/G2/G3 in the XY plane (G17) with I/J or R arcs,
//! F feed, G20/G21 units, G90/G91, comments, line numbers, and the C axis (degrees) as psi.
//!
//! The syntax is read by the `gcode` crate. Its numbers are `f32`, so each argument's value is
//! read again, as `f64`, from the source text its span points at: 123.456 mm stays 123.456 mm.
//! Program coordinates are placed in the robot frame at `origin`. Every move becomes a feed segment
//! (F in units per minute; G0 at the limits' speed), so the planner chooses the junction speeds.
//! Arc centres I, J are incremental (relative to the arc's start) in both G90 and G91. Harmless
//! words (spindle M3/M4/M5 and S, coolant M7/M8/M9, tools T and M6, G94, G40, G49, G80, G54, Z)
//! are listed as warnings; other unsupported codes are errors with their line number.

use super::geometry::{Geometry, Line, Spiral};
use super::path::{ARC_TOLERANCE, Limits, Motion, PathSpec, SegmentSpec, Timing};
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2, perp};

/// Where and how a program is placed and limited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GcodeOptions {
    /// The robot-frame position of program (0, 0) \[m\].
    pub origin: Vector2<Real>,
    /// The start pose (where the platform is when the program starts).
    pub start: Pose,
    /// Limits (G0 moves at `limits.speed`).
    pub limits: Limits,
    /// Stop where the curvature jumps.
    pub stop_at_curvature_jumps: bool,
}

/// A parsed program: the path and the warnings about what was ignored.
#[derive(Debug, Clone, PartialEq)]
pub struct GcodeProgram {
    /// The path, in the robot frame.
    pub path: PathSpec,
    /// One line per ignored word, with its line number.
    pub warnings: Vec<String>,
}

fn err(line: usize, message: impl Into<String>) -> Error {
    Error::Path { place: format!("line {line}"), message: message.into() }
}

/// One word (letter and value) of a block, its value read as `f64` from the source.
#[derive(Debug, Clone, Copy)]
struct Word {
    letter: char,
    value: Real,
}

fn word(
    src: &str,
    letter: char,
    value: &::gcode::Value,
    span: ::gcode::core::Span,
    line: usize,
) -> Result<Word> {
    match value {
        ::gcode::Value::Literal(f) => {
            let text = src.get(span.start..span.start + span.length).unwrap_or("");
            let digits = text.trim_start().get(1..).unwrap_or("").trim();
            let v = digits.parse::<Real>().unwrap_or(*f as Real);
            if !v.is_finite() {
                return Err(err(line, format!("{letter} is not a finite number")));
            }
            Ok(Word { letter: letter.to_ascii_uppercase(), value: v })
        }
        ::gcode::Value::Variable(v) => Err(err(line, format!("parameters are not supported ({letter}{v})"))),
        _ => Err(err(line, format!("unsupported value of {letter}"))),
    }
}

/// Rejects code numbers (G, M, T) with more than five digits before the point: the `gcode`
/// crate's number type overflows on them (found by fuzzing).
fn check_code_numbers(src: &str) -> Result<()> {
    for (i, line) in src.lines().enumerate() {
        // outside comments: before `;`, and not inside parentheses
        let code = line.split(';').next().unwrap_or("");
        let mut depth = 0;
        let b: Vec<u8> = code
            .bytes()
            .filter(|c| {
                match c {
                    b'(' => depth += 1,
                    b')' => depth = (depth - 1).max(0),
                    _ => return depth == 0,
                }
                false
            })
            .collect();
        for (k, c) in b.iter().enumerate() {
            if matches!(c.to_ascii_uppercase(), b'G' | b'M' | b'T') {
                let digits =
                    b[k + 1..].iter().skip_while(|c| **c == b' ').take_while(|c| c.is_ascii_digit()).count();
                if digits > 5 {
                    return Err(err(i + 1, format!("the code number after {} is too long", *c as char)));
                }
            }
        }
    }
    Ok(())
}

/// Parses a program into a path.
pub fn parse(src: &str, options: &GcodeOptions) -> Result<GcodeProgram> {
    check_code_numbers(src)?;
    // The parser should not panic; should it anyway on some input, that is an error here.
    let parsed = std::panic::catch_unwind(|| ::gcode::parse(src))
        .map_err(|_| err(1, "the G-code parser failed on this program"))?;
    let program = parsed.map_err(|d| {
        let first = d.iter().next();
        let line = first.map_or(1, |x| x.span.line + 1);
        err(line, first.map_or_else(|| "cannot be parsed".to_string(), |x| x.kind.to_string()))
    })?;
    options.limits.validate()?;
    let mut warnings = Vec::new();
    let mut segments = Vec::new();
    let mut scale = 1e-3; // G21: millimetres
    let mut absolute = true;
    let mut motion: Option<u32> = None;
    let mut feed: Option<Real> = None; // [m/s]
    let mut pos = options.start.xy();
    let mut psi = options.start.z;
    'blocks: for block in &program.blocks {
        let line = block.span.line + 1;
        let mut words: Vec<Word> = Vec::new();
        let mut gs: Vec<(u32, Option<u32>)> = Vec::new();
        let mut ms: Vec<u32> = Vec::new();
        for code in &block.codes {
            match code {
                ::gcode::Code::General(g) => {
                    gs.push((g.number.major(), g.number.minor().map(|m| m.get())));
                    for a in &g.args {
                        words.push(word(src, a.letter, &a.value, a.span, line)?);
                    }
                }
                ::gcode::Code::Miscellaneous(m) => {
                    ms.push(m.number.major());
                    for a in &m.args {
                        words.push(word(src, a.letter, &a.value, a.span, line)?);
                    }
                }
                ::gcode::Code::ToolChange(t) => {
                    warnings.push(format!("line {line}: tool T{} ignored", t.number.major()));
                    for a in &t.args {
                        words.push(word(src, a.letter, &a.value, a.span, line)?);
                    }
                }
                _ => return Err(err(line, "unsupported code")),
            }
        }
        for w in &block.word_addresses {
            words.push(word(src, w.letter, &w.value, w.span, line)?);
        }
        for &(g, minor) in &gs {
            match (g, minor) {
                (0..=3, None) => motion = Some(g),
                (17, None) => {}
                (18 | 19, None) => {
                    return Err(err(
                        line,
                        format!("G{g} selects another plane: only the XY plane (G17) is supported"),
                    ));
                }
                (20, None) => scale = 0.0254,
                (21, None) => scale = 1e-3,
                (90, None) => absolute = true,
                (91, None) => absolute = false,
                (94, None) | (40, None) | (49, None) | (80, None) | (54, None) => {
                    warnings.push(format!("line {line}: G{g} ignored"));
                }
                (g, Some(m)) => return Err(err(line, format!("unsupported G-code G{g}.{m}"))),
                (g, None) => return Err(err(line, format!("unsupported G-code G{g}"))),
            }
        }
        for &m in &ms {
            match m {
                2 | 30 => {
                    break 'blocks;
                }
                3..=9 => warnings.push(format!("line {line}: M{m} (spindle, tool or coolant) ignored")),
                _ => return Err(err(line, format!("unsupported M-code M{m}"))),
            }
        }
        let get = |c: char| words.iter().rev().find(|w| w.letter == c).map(|w| w.value);
        for w in &words {
            match w.letter {
                'X' | 'Y' | 'C' | 'I' | 'J' | 'R' | 'F' => {}
                'S' => warnings.push(format!("line {line}: spindle speed S ignored")),
                'Z' => warnings.push(format!("line {line}: Z ignored (a planar robot)")),
                other => return Err(err(line, format!("unsupported word {other}"))),
            }
        }
        if let Some(f) = get('F') {
            if !(f > 0.0) {
                return Err(err(line, format!("feed F must be positive, got {f}")));
            }
            feed = Some(f * scale / 60.0);
        }
        let (x, y, c) = (get('X'), get('Y'), get('C'));
        let (i, j, r) = (get('I'), get('J'), get('R'));
        let moves = x.is_some() || y.is_some() || c.is_some() || i.is_some() || j.is_some() || r.is_some();
        if !moves {
            continue;
        }
        let Some(mode) = motion else {
            return Err(err(line, "coordinates without a motion mode (G0, G1, G2 or G3)"));
        };
        let target = |axis: Option<Real>, current: Real, origin: Real| match axis {
            None => current,
            Some(v) if absolute => origin + v * scale,
            Some(v) => current + v * scale,
        };
        let end = Vector2::new(target(x, pos.x, options.origin.x), target(y, pos.y, options.origin.y));
        let psi_end = match c {
            None => psi,
            Some(deg) if absolute => deg.to_radians(),
            Some(deg) => psi + deg.to_radians(),
        };
        let speed = if mode == 0 {
            options.limits.speed
        } else {
            feed.ok_or_else(|| err(line, format!("G{mode} without a feed rate F")))?
        };
        let geometry = match mode {
            0 | 1 => {
                if i.is_some() || j.is_some() || r.is_some() {
                    return Err(err(line, format!("I, J or R on a straight move G{mode}")));
                }
                if (end - pos).norm() <= 1e-12 && (psi_end - psi).abs() <= 1e-15 {
                    continue;
                }
                Geometry::Line(Line::new(pos, end))
            }
            _ => {
                let ccw = mode == 3;
                let center = match (i.is_some() || j.is_some(), r) {
                    (true, Some(_)) => return Err(err(line, "an arc takes I/J or R, not both")),
                    (true, None) => pos + Vector2::new(i.unwrap_or(0.0), j.unwrap_or(0.0)) * scale,
                    (false, Some(r)) => radius_center(pos, end, r * scale, ccw).map_err(|m| err(line, m))?,
                    (false, None) => return Err(err(line, format!("G{mode} needs I/J or R"))),
                };
                Geometry::Spiral(
                    Spiral::arc(pos, center, end, ccw, ARC_TOLERANCE)
                        .map_err(|e| err(line, e.to_string()))?,
                )
            }
        };
        segments.push(SegmentSpec {
            geometry,
            psi_end,
            timing: Timing::Feed { speed },
            place: format!("line {line} (G{mode})"),
            line,
            motion: if mode == 0 { Motion::Rapid } else { Motion::Feed },
        });
        pos = end;
        psi = psi_end;
    }
    if segments.is_empty() {
        return Err(err(1, "the program has no motion"));
    }
    Ok(GcodeProgram {
        path: PathSpec {
            start: options.start,
            limits: options.limits,
            segments,
            stop_at_curvature_jumps: options.stop_at_curvature_jumps,
        },
        warnings,
    })
}

/// The centre of an R-form arc from `a` to `b`: R > 0 the short way (<= 180 deg), R < 0 the long way.
fn radius_center(
    a: Vector2<Real>,
    b: Vector2<Real>,
    r: Real,
    ccw: bool,
) -> core::result::Result<Vector2<Real>, String> {
    let chord = b - a;
    let d = chord.norm();
    if d <= 1e-12 {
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
