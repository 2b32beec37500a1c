//! G-code input (`*.ngc`, `*.gcode`, `*.nc`, `*.tap`): RS274/NGC as LinuxCNC reads it and CAM
//! programs write it, in the XY plane of a planar robot.
//!
//! The meaning of every code follows the LinuxCNC G-code reference (linuxcnc.org/docs/html/
//! gcode/g-code.html, m-code.html and overview.html: "Order of Execution", "Modal Groups"); each
//! arm of the interpreter below names the section it follows.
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

/// One refusal: the line, and what and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GcodeError {
    /// Source line, 1-based.
    pub line: usize,
    /// "G81: canned cycles cannot be followed (...)".
    pub message: String,
}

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

fn program_error(errors: &[GcodeError], more: usize) -> Error {
    let mut message: Vec<String> = errors.iter().map(|e| format!("line {}: {}", e.line, e.message)).collect();
    if more > 0 {
        message.push(format!("... and {more} more"));
    }
    Error::Program { count: errors.len() + more, message: message.join("\n") }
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
        return Err(Error::Path { place: "program".into(), message: "has no motion in the plane".into() });
    }
    if let Some(e) = inspected {
        return Err(e);
    }
    report.warnings = it.summary();
    report.notes = it.notes.clone();
    Ok(report)
}

// ---------------------------------------------------------------------------------------------
// The lexer

/// One word of a block: its letter, value and text as written.
#[derive(Debug, Clone)]
struct Word<'a> {
    letter: char,
    value: Real,
    text: &'a str,
}

/// One block's words, sorted: the G codes (number, minor, text), the M codes, and the value and
/// text of every other letter.
struct Block<'a> {
    words: Vec<Word<'a>>,
    gs: Vec<(u32, u32, &'a str)>,
    ms: Vec<(u32, &'a str)>,
    val: [Option<Real>; 26],
    texts: [&'a str; 26],
}

impl<'a> Block<'a> {
    /// The words of one line, checked against the dialect; `None`: nothing to do.
    fn read(text: &'a str) -> core::result::Result<Option<Self>, String> {
        let Some(words) = lex(text)? else {
            return Ok(None);
        };
        let mut gs: Vec<(u32, u32, &str)> = Vec::new();
        let mut ms: Vec<(u32, &str)> = Vec::new();
        let mut val: [Option<Real>; 26] = [None; 26];
        let mut texts: [&str; 26] = [""; 26];
        for w in &words {
            match w.letter {
                'N' => {}
                'G' | 'M' => {
                    let whole = w.value.trunc();
                    let digits = w.text.chars().filter(char::is_ascii_digit).count();
                    if w.value < 0.0 || digits > 5 {
                        return Err(format!("the code number after {} is too long", w.letter));
                    }
                    let minor = ((w.value - whole) * 10.0).round() as u32;
                    if w.letter == 'G' {
                        gs.push((whole as u32, minor, w.text));
                    } else {
                        ms.push((whole as u32, w.text));
                    }
                }
                l => {
                    let k = (l as u8 - b'A') as usize;
                    if val[k].is_some() {
                        return Err(format!("`{}`: {l} is given twice in the block", w.text));
                    }
                    val[k] = Some(w.value);
                    texts[k] = w.text;
                }
            }
        }
        for (k, v) in val.iter().enumerate() {
            let letter = (b'A' + k as u8) as char;
            if v.is_some() && !"XYZABCUVWIJKRFSTPQLHDE".contains(letter) {
                return Err(format!("`{}`: the word {letter} is not part of the dialect", texts[k]));
            }
        }
        if val[(b'E' - b'A') as usize].is_some() {
            return Err(format!(
                "`{}`: E (an extruder) cannot be followed: this reads milling and plotting programs",
                texts[(b'E' - b'A') as usize]
            ));
        }
        // Codes that cannot be followed, whatever else the block says.
        for &(g, minor, t) in &gs {
            let why = match (g, minor) {
                (41 | 42, _) => {
                    Some("cutter radius compensation cannot be followed (program the tool's centre path)")
                }
                (93, 0) => Some("inverse-time feed (G93) cannot be followed: only units per minute (G94)"),
                (95, 0) => Some("feed per revolution (G95) cannot be followed: only units per minute (G94)"),
                (73 | 76 | 81..=89, 0) => {
                    Some("canned cycles cannot be followed (a planar robot has no drilling axis)")
                }
                (33 | 38 | 7 | 8 | 96 | 5, _) => Some("is not a code of the planar dialect"),
                _ => None,
            };
            if let Some(why) = why {
                return Err(format!("`{t}`: {why}"));
            }
        }
        Ok(Some(Self { words, gs, ms, val, texts }))
    }

    /// The value of letter `c`, if the block gives it.
    fn get(&self, c: char) -> Option<Real> {
        self.val[(c as u8 - b'A') as usize]
    }

    /// The text of letter `c`'s word ("" if none).
    fn text_of(&self, c: char) -> &'a str {
        self.texts[(c as u8 - b'A') as usize]
    }
}

/// The keywords of LinuxCNC's O-words (o-code.html): an O number followed by one of them is a
/// subroutine or control flow, not a program number.
const O_KEYWORDS: [&str; 15] = [
    "sub",
    "endsub",
    "call",
    "do",
    "while",
    "endwhile",
    "if",
    "elseif",
    "else",
    "endif",
    "repeat",
    "endrepeat",
    "return",
    "break",
    "continue",
];

/// The words of one line, or why it cannot be read. `None`: nothing to do (empty, a comment, a
/// deleted block, `%`).
fn lex(line: &str) -> core::result::Result<Option<Vec<Word<'_>>>, String> {
    let trimmed = line.trim_start();
    // Block delete (LinuxCNC overview, "Block Delete"): a line starting with `/` is skipped, as
    // with the block-delete switch on.
    if trimmed.starts_with('/') || trimmed.starts_with('%') {
        return Ok(None);
    }
    let bytes = line.as_bytes();
    let mut words = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i] as char;
        match c {
            ' ' | '\t' | '\r' => i += 1,
            ';' => break,
            '(' => {
                // Comments do not nest in RS274/NGC, but CAM output (Estlcam) writes
                // "(Drill, 0.5mm (R))": the comment ends where its parentheses balance.
                match balanced_end(&line[i..], '(', ')', &[]) {
                    Some(e) => i += e,
                    None => {
                        return Err(format!(
                            "`{}`: a comment that is not closed on its line",
                            line[i..].trim_end()
                        ));
                    }
                }
            }
            ')' => return Err("`)` closes a comment that was not opened".into()),
            '#' => {
                let end = line[i..].find([';', '(']).map_or(line.len(), |e| i + e);
                return Err(format!(
                    "`{}`: # parameters and expressions cannot be followed (write the numbers out)",
                    line[i..end].trim()
                ));
            }
            '[' => {
                return Err(format!(
                    "`{}`: [ ] expressions cannot be followed (write the numbers out)",
                    line[i..].trim_end()
                ));
            }
            c if c.is_ascii_alphabetic() => {
                let letter = c.to_ascii_uppercase();
                let start = i;
                i += 1;
                if letter == 'O' {
                    let end = line[i..].find([';', '(']).map_or(line.len(), |e| i + e);
                    let rest = &line[i..end];
                    let after =
                        rest.trim_start_matches(|c: char| c.is_ascii_digit() || c == ' ' || c == '\t');
                    let number = rest[..rest.len() - after.len()].trim();
                    let keyword = after.split(|c: char| !c.is_ascii_alphabetic()).next().unwrap_or("");
                    let control = O_KEYWORDS.iter().any(|k| k.eq_ignore_ascii_case(keyword));
                    if words.iter().all(|w: &Word<'_>| w.letter == 'N') && !number.is_empty() && !control {
                        // A program number (Fanuc, Haas, Mastercam: `O0001 (PART)` after `%`, also
                        // behind a line number or before the first codes) names the program and
                        // does nothing; LinuxCNC's O-words carry a keyword (`o100 sub`, `o100
                        // call`) and stay refused below.
                        i = end - after.len();
                        continue;
                    }
                    return Err(format!(
                        "`{}`: O-word subroutines and control flow cannot be followed (expand them into moves)",
                        line[start..end].trim()
                    ));
                }
                // the number: spaces are allowed anywhere inside it (RS274/NGC)
                let mut digits = String::new();
                while i < bytes.len() {
                    let d = bytes[i] as char;
                    if d == ' ' || d == '\t' {
                        i += 1;
                    } else if d.is_ascii_digit() || d == '.' || ((d == '-' || d == '+') && digits.is_empty())
                    {
                        digits.push(d);
                        i += 1;
                    } else {
                        break;
                    }
                }
                let text = line[start..i].trim_end();
                if i < bytes.len() && (bytes[i] == b'#' || bytes[i] == b'[') {
                    // the word as written: through its balanced brackets, or to the next space
                    let end = balanced_end(&line[i..], '[', ']', &[' ', '\t', ';', '('])
                        .map_or(line.len(), |e| i + e);
                    return Err(format!(
                        "`{}`: # parameters and [ ] expressions cannot be followed (write the numbers out)",
                        &line[start..end]
                    ));
                }
                let value: Real =
                    digits.parse().map_err(|_| format!("`{text}`: {letter} needs a number after it"))?;
                if !value.is_finite() {
                    return Err(format!("`{text}`: not a finite number"));
                }
                words.push(Word { letter, value, text });
                if letter == 'M' && matches!(value, 17.0 | 18.0 | 84.0) {
                    // Marlin's `M84 X Y E`: the letters after it name motors, not a move
                    break;
                }
            }
            // Fanuc's ISO form of a program number, `:1001` (also written `:O1001`), at the start of
            // a block: skipped as `O1001` is
            ':' if words.iter().all(|w: &Word<'_>| w.letter == 'N') => {
                i += 1;
                let rest = &line[i..];
                let after = rest.trim_start_matches(|c: char| c.is_ascii_digit());
                if after.len() < rest.len() {
                    i += rest.len() - after.len();
                } else if !after.starts_with(['O', 'o']) {
                    return Err(format!(
                        "`{}`: `:` is a program number here, and needs digits after it",
                        line[i - 1..].trim_end()
                    ));
                }
            }
            other => return Err(format!("`{other}` is not a word of G-code here")),
        }
    }
    Ok(if words.is_empty() { None } else { Some(words) })
}

/// Where a run that starts at `text`'s beginning ends (exclusive): just after the `close` that
/// balances its `open`s, or, outside any of them, at the first of `stops`. `None` if neither
/// comes.
fn balanced_end(text: &str, open: char, close: char, stops: &[char]) -> Option<usize> {
    let mut depth = 0i32;
    for (k, ch) in text.char_indices() {
        if ch == open {
            depth += 1;
        } else if ch == close {
            depth -= 1;
            if depth == 0 {
                return Some(k + ch.len_utf8());
            }
        } else if depth == 0 && stops.contains(&ch) {
            return Some(k);
        }
    }
    None
}

// ---------------------------------------------------------------------------------------------
// The interpreter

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

impl<'a> Segments<'a> {
    /// The reader of `src` with `options`.
    pub fn new(src: &'a str, options: GcodeOptions) -> Result<Self> {
        options.limits.validate()?;
        if !(options.scale.is_finite() && options.scale > 0.0) {
            return Err(Error::Scale { scale: options.scale });
        }
        if !options
            .origin
            .iter()
            .chain(options.start.iter())
            .chain(options.home.iter())
            .all(|v| v.is_finite())
        {
            return Err(Error::NonFinitePlacement);
        }
        Ok(Self {
            lines: src.lines().enumerate(),
            opt: options,
            units: 1e-3,
            absolute: true,
            arc_absolute: false,
            motion: None,
            plane: 17,
            projected: [false; 2],
            long_dwells: None,
            feed: None,
            coord: 0,
            offsets: [Vector2::zeros(); 9],
            g92: Vector2::zeros(),
            g92_saved: Vector2::zeros(),
            pos: Vector2::zeros(),
            psi: options.start.z,
            tolerance: None,
            naive: None,
            tracked: [None; 6],
            ignored: Vec::new(),
            capped: None,
            notes: Vec::new(),
            queue: std::collections::VecDeque::new(),
            run: None,
            started: false,
            ended: false,
            at: options.start.xy(),
            at_psi: options.start.z,
        })
    }

    /// The robot-frame point of machine position `p`.
    fn place(&self, p: &Vector2<Real>) -> Vector2<Real> {
        self.opt.origin + p * self.opt.scale
    }

    fn offset(&self) -> Vector2<Real> {
        self.offsets[self.coord] + self.g92
    }

    /// The summary warnings: one per ignored code and per tracked axis, and the capped feed.
    #[must_use]
    pub fn summary(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (k, t) in self.tracked.iter().enumerate() {
            if let Some(t) = t {
                let blocks = format!("{} block{}", t.blocks, if t.blocks == 1 { "" } else { "s" });
                let units = if linear(k) { "mm" } else { "program units" };
                out.push(if t.lo == t.hi {
                    // given but never moved (a `Z0` on every line): no range to speak of
                    format!(
                        "{} given in {blocks} (first at line {}), always {} {units}: not an axis of the planar robot",
                        OTHER_AXES[k],
                        t.first,
                        fmt_num(t.lo)
                    )
                } else {
                    format!(
                        "{} moved in {blocks} (first at line {}, from {} to {} {units}): not an axis of the planar robot, its moves take no time here",
                        OTHER_AXES[k],
                        t.first,
                        fmt_num(t.lo),
                        fmt_num(t.hi)
                    )
                });
            }
        }
        for i in &self.ignored {
            out.push(format!(
                "{} ({}) in {} block{}, first at line {}: ignored",
                i.code,
                i.what,
                i.count,
                if i.count == 1 { "" } else { "s" },
                i.first
            ));
        }
        if let Some((line, p, n, total)) = self.long_dwells {
            out.push(format!(
                "G4 P of {} s or more in {n} block{}, first at line {line} (P{}), {} s of dwells in all: P is seconds here, as in LinuxCNC and Fanuc; a program for Marlin or a plotter means milliseconds (P{} would be {} s)",
                fmt_num(LONG_DWELL),
                if n == 1 { "" } else { "s" },
                fmt_num(p),
                fmt_num(total),
                fmt_num(p),
                fmt_num(p / 1000.0)
            ));
        }
        if let Some((line, f, n)) = self.capped {
            out.push(format!(
                "line {line}: F is {} m/s, above the speed limit {} m/s: capped to it ({n} block{} in all)",
                fmt_num(f),
                fmt_num(self.opt.limits.speed),
                if n == 1 { "" } else { "s" }
            ));
        }
        out
    }

    fn ignore(&mut self, code: String, what: &'static str, line: usize) {
        match self.ignored.iter_mut().find(|i| i.code == code) {
            Some(i) => i.count += 1,
            None => self.ignored.push(Ignored { code, what, count: 1, first: line }),
        }
    }

    /// The next segment or error.
    fn next_item(&mut self) -> Option<core::result::Result<SegmentSpec, GcodeError>> {
        loop {
            if let Some(s) = self.queue.pop_front() {
                return Some(Ok(s));
            }
            if self.ended {
                return None;
            }
            let Some((i, text)) = self.lines.next() else {
                self.ended = true;
                self.flush_run();
                continue;
            };
            let line = i + 1;
            if let Err(message) = self.block(text, line) {
                return Some(Err(GcodeError { line, message }));
            }
        }
    }

    /// Interprets one block, in LinuxCNC's order of execution (overview, "G-code Order of
    /// Execution").
    /// One block (line), in the order of RS274/NGC's execution (g-code.html#gcode:order): the
    /// words read and checked, the settings and machine codes (2–10), the modal codes (11–19),
    /// the non-modal group (20), the motion (21), then the stops.
    fn block(&mut self, text: &str, line: usize) -> core::result::Result<(), String> {
        let Some(b) = Block::read(text)? else {
            return Ok(());
        };
        let stop_after = self.settings(&b, line)?;
        Self::one_motion_code(&b)?;
        let non_modal = self.modal_codes(&b, line)?;
        self.words_used(&b)?;
        if let Some(code) = non_modal
            && self.non_modal(&b, code, line)?
        {
            return self.finish_block(stop_after, line);
        }
        self.motion_of(&b, line)?;
        self.track_axes(&|c| b.get(c), line);
        self.finish_block(stop_after, line)
    }

    /// Two of G0, G1, G2 and G3 in one block are an error, as in LinuxCNC: which one moves would
    /// be a guess. (G80 beside one of them is taken, as Fanuc-style programs write `G80 G00` on a
    /// safety line: it cancels canned cycles, which are not followed here, and the motion holds.)
    /// Two different codes of another modal group followed here (plane, distance, arc
    /// distance, units, coordinate system, path control, tool length, canned-cycle return) are
    /// refused the same way, where the block would otherwise take the last: `G17 G18` is a
    /// program error, not a choice (LinuxCNC refuses both; the same code twice says one thing
    /// and is taken).
    fn one_motion_code(b: &Block<'_>) -> core::result::Result<(), String> {
        let mut motion = b.gs.iter().filter(|g| matches!((g.0, g.1), (0..=3, 0)));
        if let (Some(first), Some(second)) = (motion.next(), motion.next()) {
            return Err(format!(
                "`{} {}`: two motion codes (G0, G1, G2, G3) in one block",
                first.2, second.2
            ));
        }
        // (name, codes as (G, minor)) of LinuxCNC's modal groups 2, 3, 4, 6, 8, 10, 12, 13
        let group = |g: u32, minor: u32| -> Option<(&'static str, &'static str)> {
            Some(match (g, minor) {
                (17..=19, 0) => ("plane", "G17, G18, G19"),
                (90 | 91, 0) => ("distance", "G90, G91"),
                (90 | 91, 1) => ("arc distance", "G90.1, G91.1"),
                (20 | 21, 0) => ("units", "G20, G21"),
                (43, _) | (49, 0) => ("tool length offset", "G43, G49"),
                (98 | 99, 0) => ("canned-cycle return", "G98, G99"),
                (54..=58, 0) | (59, 0..=3) => ("coordinate system", "G54 to G59.3"),
                (61, 0 | 1) | (64, 0) => ("path control", "G61, G61.1, G64"),
                _ => return None,
            })
        };
        for (i, &(g, minor, t)) in b.gs.iter().enumerate() {
            let Some(this) = group(g, minor) else { continue };
            if let Some(&(_, _, other)) =
                b.gs.iter().skip(i + 1).find(|x| group(x.0, x.1) == Some(this) && (x.0, x.1) != (g, minor))
            {
                return Err(format!(
                    "`{t} {other}`: two codes of the {} group ({}) in one block",
                    this.0, this.1
                ));
            }
        }
        Ok(())
    }

    /// P, Q and L must belong to a command of the block (after its modal codes are read): a word
    /// no command uses would change nothing here while the program means something by it (an
    /// arc's P is its number of turns in LinuxCNC).
    fn words_used(&self, b: &Block<'_>) -> core::result::Result<(), String> {
        let g = |code: u32| b.gs.iter().any(|x| x.0 == code && x.1 == 0);
        // M62–M68 (digital and analog outputs) and user M codes take P, Q, L, E: ignored with them
        let m_words = b.ms.iter().any(|&(m, _)| (62..=68).contains(&m) || m >= 100);
        let moves =
            "XYC".chars().any(|c| b.get(c).is_some()) || ['I', 'J', 'R'].iter().any(|&c| b.get(c).is_some());
        let arc =
            moves && matches!(self.motion, Some(2 | 3)) && !g(4) && !g(10) && !g(28) && !g(30) && !g(92);
        if let Some(p) = b.get('P') {
            if arc {
                // one turn is the arc as written; more go round the circle again
                if p != 1.0 {
                    return Err(format!(
                        "`{}`: an arc of {p} turns (P) cannot be followed: give each turn as an arc of its own",
                        b.text_of('P')
                    ));
                }
            } else if !(g(4) || g(10) || g(64) || m_words) {
                return Err(format!(
                    "`{}`: no command of this block takes P (G4's dwell, G10, G64's tolerance, an arc's turns)",
                    b.text_of('P')
                ));
            }
        }
        if b.get('Q').is_some() && !(g(64) || m_words) {
            return Err(format!(
                "`{}`: no command of this block takes Q (G64's naive-CAM tolerance)",
                b.text_of('Q')
            ));
        }
        if b.get('L').is_some() && !(g(10) || m_words) {
            return Err(format!("`{}`: no command of this block takes L (G10)", b.text_of('L')));
        }
        Ok(())
    }

    /// F, S, T, H, D and the M codes; the program stop or end the block asks for.
    fn settings(&mut self, b: &Block<'_>, line: usize) -> core::result::Result<Option<u32>, String> {
        // 2–10: feed mode, F, S, T, M6, spindle, coolant, overrides (m-code.html, g-code.html)
        if let Some(f) = b.get('F') {
            if !(f > 0.0) {
                return Err(format!("`{}`: the feed must be positive", b.text_of('F')));
            }
            let speed = f * self.units / 60.0; // units per minute (G94)
            if speed > self.opt.limits.speed {
                self.capped = Some(match self.capped {
                    None => (line, speed, 1),
                    Some((l, s, n)) => (l, s, n + 1),
                });
            }
            self.feed = Some(speed.min(self.opt.limits.speed));
        }
        if b.get('S').is_some() {
            self.ignore("S".into(), "spindle speed", line);
        }
        if b.get('T').is_some() {
            self.ignore("T".into(), "tool select", line);
        }
        if b.get('H').is_some() && !b.gs.iter().any(|g| g.0 == 43) {
            self.ignore("H".into(), "tool length offset number", line);
        }
        if b.get('D').is_some() {
            self.ignore("D".into(), "cutter radius number", line);
        }
        let mut stop_after: Option<u32> = None;
        for &(m, t) in &b.ms {
            let what = match m {
                0 | 1 => {
                    stop_after = Some(m);
                    continue;
                }
                2 | 30 => {
                    stop_after = Some(m);
                    continue;
                }
                3 | 4 => "spindle on",
                5 => "spindle stop",
                6 => "tool change",
                7 | 8 => "coolant on",
                9 => "coolant off",
                48..=53 => "override switches",
                60 => "pallet change pause",
                17 | 18 | 84 => "stepper motors on or off",
                61 => "set current tool",
                62..=68 => "digital or analog output",
                70..=73 => "modal state save and restore",
                100..=199 => "user-defined M code",
                300.. => "machine-specific M code",
                _ => return Err(format!("`{t}`: unknown M code")),
            };
            self.ignore(format!("M{m}"), what, line);
        }
        Ok(stop_after)
    }

    /// The modal G codes; the non-modal code of the block, if any.
    fn modal_codes<'b>(
        &mut self,
        b: &Block<'b>,
        line: usize,
    ) -> core::result::Result<Option<(u32, u32, &'b str)>, String> {
        // 11: dwell (g-code.html#gcode:g4)
        let mut non_modal: Option<(u32, u32, &str)> = None;
        for &(g, minor, t) in &b.gs {
            match (g, minor) {
                (0..=3, 0) => self.motion = Some(g),
                (80, 0) => {
                    // beside a motion code (`G80 G00`, `G0 G80`) the motion holds
                    if !b.gs.iter().any(|x| matches!((x.0, x.1), (0..=3, 0))) {
                        self.motion = None;
                    }
                    self.ignore("G80".into(), "cancel canned cycle", line);
                }
                (4, 0) | (10, 0) | (28, 0) | (30, 0) | (53, 0) | (92, 0) => {
                    if non_modal.is_some() && g != 53 {
                        return Err(format!("`{t}`: two codes of the non-modal group in one block"));
                    }
                    if g != 53 {
                        non_modal = Some((g, minor, t));
                    }
                }
                (28 | 30, 1) => self.ignore(
                    format!("G{g}.1"),
                    "store the home position (G28/G30 go to the robot's home pose)",
                    line,
                ),
                (92, 1) => {
                    self.g92 = Vector2::zeros();
                    self.g92_saved = Vector2::zeros();
                }
                (92, 2) => self.g92 = Vector2::zeros(),
                (92, 3) => self.g92 = self.g92_saved,
                (17, 0) => self.plane = 17,
                // (its arcs are noted where the first is followed)
                (18, 0) | (19, 0) => self.plane = g,
                (20, 0) => self.units = 0.0254,
                (21, 0) => self.units = 1e-3,
                (40, 0) => self.ignore("G40".into(), "cutter compensation off", line),
                (43, _) | (49, 0) => self.ignore(
                    format!("G{g}{}", if minor > 0 { format!(".{minor}") } else { String::new() }),
                    "tool length offset",
                    line,
                ),
                (54..=59, 0) => self.coord = (g - 54) as usize,
                (59, 1..=3) => self.coord = 5 + minor as usize,
                (61, 0 | 1) => self.tolerance = Some(0.0),
                (64, 0) => {
                    // g-code.html#gcode:g64: P the tolerance, Q the naive CAM detector
                    for c in ['P', 'Q'] {
                        if b.get(c).is_some_and(|v| !(v >= 0.0)) {
                            return Err(format!("`{}`: G64's tolerance must not be negative", b.text_of(c)));
                        }
                    }
                    self.tolerance = b.get('P').map(|p| p * self.units * self.opt.scale);
                    self.naive =
                        b.get('Q').map(|q| q.abs() * self.units * self.opt.scale).filter(|q| *q > 0.0);
                    if b.get('P').is_none() {
                        self.tolerance = None;
                    }
                }
                (90, 0) => self.absolute = true,
                (91, 0) => self.absolute = false,
                (90, 1) => self.arc_absolute = true,
                (91, 1) => self.arc_absolute = false,
                (94, 0) => self.ignore("G94".into(), "units-per-minute feed mode, the one followed", line),
                (97, 0) => self.ignore("G97".into(), "spindle RPM mode", line),
                (98 | 99, 0) => self.ignore(format!("G{g}"), "canned cycle return level", line),
                (g, m) => {
                    return Err(format!(
                        "`{t}`: unknown G code G{g}{}",
                        if m > 0 { format!(".{m}") } else { String::new() }
                    ));
                }
            }
        }
        Ok(non_modal)
    }

    /// The non-modal group (G4, G10, G28/G30, G92); whether it was the whole block.
    fn non_modal(
        &mut self,
        b: &Block<'_>,
        code: (u32, u32, &str),
        line: usize,
    ) -> core::result::Result<bool, String> {
        let (g, _, t) = code;
        let axes_given = "XYCZABUVW".chars().any(|c| b.get(c).is_some());
        // 20: home, coordinate data, offsets
        match g {
            4 => {
                // G4 P: dwell P seconds
                let p = b.get('P').ok_or_else(|| format!("`{t}`: a dwell needs P (seconds)"))?;
                if !(p >= 0.0) {
                    return Err(format!("`{t}`: the dwell P must not be negative"));
                }
                if p >= LONG_DWELL {
                    // Marlin and some plotter firmwares read G4 P in milliseconds (and S in
                    // seconds): a program written for them dwells a thousand times longer here.
                    // Summarised once (a plotter program has one per pen lift).
                    let d = self.long_dwells.get_or_insert((line, p, 0, 0.0));
                    d.2 += 1;
                    d.3 += p;
                }
                self.push_dwell(p, line);
            }
            10 => self.g10(&|c| b.get(c), t, line)?,
            28 | 30 => {
                // g-code.html#gcode:g28-g28.1: to the intermediate point of the given axes,
                // then home for those axes (all of them if none is given)
                let xy_given = b.get('X').is_some() || b.get('Y').is_some();
                if xy_given {
                    let mid = self.target(b.get('X'), b.get('Y'), false);
                    self.push_line(mid, self.psi, Motion::Rapid, self.opt.limits.speed, line, t)?;
                }
                self.track_axes(&|c| b.get(c), line);
                if xy_given || !axes_given {
                    let home = (self.opt.home.xy() - self.opt.origin) / self.opt.scale;
                    let psi = if b.get('C').is_some() || !axes_given { self.opt.home.z } else { self.psi };
                    self.push_line(home, psi, Motion::Rapid, self.opt.limits.speed, line, t)?;
                }
                return Ok(true);
            }
            92 => {
                // G92: the current point gets the given coordinates
                let cur = self.pos - self.offsets[self.coord];
                if let Some(x) = b.get('X') {
                    self.g92.x = cur.x - x * self.units;
                }
                if let Some(y) = b.get('Y') {
                    self.g92.y = cur.y - y * self.units;
                }
                self.g92_saved = self.g92;
                return Ok(true);
            }
            _ => {}
        }
        Ok(g == 10)
    }

    /// The motion of the block (G0–G3 with the axes it gives).
    fn motion_of(&mut self, b: &Block<'_>, line: usize) -> core::result::Result<(), String> {
        let machine = b.gs.iter().any(|g| g.0 == 53 && g.1 == 0);
        // 21: motion
        // (K is an arc word outside the XY plane: a YZ arc may give only Z and K)
        let arc_words = b.get('I').is_some()
            || b.get('J').is_some()
            || b.get('R').is_some()
            || (self.plane != 17 && b.get('K').is_some());
        let plane_axes = b.get('X').is_some() || b.get('Y').is_some() || b.get('C').is_some();
        if plane_axes || arc_words {
            let Some(mode) = self.motion else {
                return Err(format!(
                    "`{}`: coordinates without a motion mode (G0, G1, G2 or G3)",
                    b.words.iter().find(|w| "XYCIJR".contains(w.letter)).map_or("", |w| w.text)
                ));
            };
            if machine && !self.absolute {
                return Err("`G53`: machine coordinates need absolute distances (G90)".into());
            }
            let end = self.target(b.get('X'), b.get('Y'), machine);
            let psi_end = match b.get('C') {
                None => self.psi,
                Some(deg) if self.absolute => deg.to_radians(),
                Some(deg) => self.psi + deg.to_radians(),
            };
            let mode_text = b.gs.iter().find(|g| g.0 <= 3).map_or(format!("G{mode}"), |g| g.2.to_string());
            match mode {
                0 | 1 => {
                    if arc_words {
                        return Err(format!("`{mode_text}`: I, J or R on a straight move"));
                    }
                    let (motion, speed) = if mode == 0 {
                        (Motion::Rapid, self.opt.limits.speed)
                    } else {
                        (
                            Motion::Feed,
                            self.feed.ok_or_else(|| format!("`{mode_text}`: G1 without a feed rate F"))?,
                        )
                    };
                    self.push_line(end, psi_end, motion, speed, line, &mode_text)?;
                }
                _ => {
                    let speed =
                        self.feed.ok_or_else(|| format!("`{mode_text}`: G{mode} without a feed rate F"))?;
                    if self.plane != 17 {
                        self.push_projected_arc(b, end, mode == 3, speed, line, &mode_text)?;
                    } else {
                        self.push_arc(end, psi_end, mode == 3, &|c| b.get(c), speed, line, &mode_text)?;
                    }
                }
            }
        }
        Ok(())
    }

    fn finish_block(&mut self, stop_after: Option<u32>, line: usize) -> core::result::Result<(), String> {
        match stop_after {
            // m-code.html#mcode:m0-m1: a program stop (M1 optional: taken)
            Some(0 | 1) => self.push_dwell(0.0, line),
            // m-code.html#mcode:m2-m30: the end
            Some(_) => {
                self.flush_run();
                self.ended = true;
            }
            None => {}
        }
        Ok(())
    }

    /// G10 L2 / L20 (g-code.html#gcode:g10-l2, #gcode:g10-l20).
    fn g10(
        &mut self,
        get: &dyn Fn(char) -> Option<Real>,
        t: &str,
        line: usize,
    ) -> core::result::Result<(), String> {
        let l = get('L').ok_or_else(|| format!("`{t}`: G10 needs L (2 or 20 set a work offset)"))?;
        if l == 1.0 || l == 10.0 || l == 11.0 {
            self.ignore(format!("G10 L{l}"), "tool table", line);
            return Ok(());
        }
        if l != 2.0 && l != 20.0 {
            return Err(format!("`{t}` L{l}: only G10 L2 and L20 (work offsets) can be followed"));
        }
        if get('R').is_some_and(|r| r != 0.0) {
            return Err(format!("`{t}` R: rotated coordinate systems cannot be followed"));
        }
        let p = get('P').unwrap_or(0.0);
        if !((0.0..=9.0).contains(&p) && p.fract() == 0.0) {
            return Err(format!("`{t}` P{p}: the coordinate system must be 0 (the current one) to 9"));
        }
        let k = if p == 0.0 { self.coord } else { p as usize - 1 };
        let cur = self.pos - self.g92;
        for (axis, c) in [('X', 0), ('Y', 1)] {
            if let Some(v) = get(axis) {
                self.offsets[k][c] = if l == 2.0 { v * self.units } else { cur[c] - v * self.units };
            }
        }
        Ok(())
    }

    /// The machine position of a move's end from its X, Y words.
    fn target(&self, x: Option<Real>, y: Option<Real>, machine: bool) -> Vector2<Real> {
        let off = if machine { Vector2::zeros() } else { self.offset() };
        let axis = |v: Option<Real>, c: usize| match v {
            None => self.pos[c],
            Some(v) if self.absolute || machine => off[c] + v * self.units,
            Some(v) => self.pos[c] + v * self.units,
        };
        Vector2::new(axis(x, 0), axis(y, 1))
    }

    /// Millimetres per program unit (G20: 25.4, G21: 1).
    fn mm_per_unit(&self) -> Real {
        if self.units == 0.0254 { 25.4 } else { 1.0 }
    }

    fn track_axes(&mut self, get: &dyn Fn(char) -> Option<Real>, line: usize) {
        for (k, axis) in OTHER_AXES.iter().enumerate() {
            if let Some(v) = get(*axis) {
                // (linear axes in mm, whatever the units of the block: a program may switch)
                let v = if linear(k) { v * self.mm_per_unit() } else { v };
                let prev = self.tracked[k].map_or(0.0, |t| t.value);
                let value = if self.absolute { v } else { prev + v };
                let t = self.tracked[k].get_or_insert(Tracked {
                    value,
                    blocks: 0,
                    first: line,
                    lo: value,
                    hi: value,
                });
                t.blocks += 1;
                t.value = value;
                t.lo = t.lo.min(value);
                t.hi = t.hi.max(value);
            }
        }
    }

    fn segment(
        &self,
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
            tolerance: self.tolerance,
        }
    }

    /// The approach move before the first one, from where the robot is to the program's start.
    fn approach(&mut self, to: Vector2<Real>, psi: Real, line: usize) {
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

    fn emit(&mut self, seg: SegmentSpec) {
        self.at = seg.geometry.end();
        self.at_psi = seg.psi_end;
        self.queue.push_back(seg);
    }

    fn flush_run(&mut self) {
        if let Some(run) = self.run.take() {
            let end = *run.points.last().expect("a run has a point");
            let mut seg = self.segment(
                Geometry::Line(Line::new(run.start, end)),
                self.at_psi,
                Timing::Feed { speed: run.speed },
                Motion::Feed,
                run.line,
                "G1",
            );
            seg.tolerance = run.tolerance;
            self.emit(seg);
        }
    }

    fn push_line(
        &mut self,
        end: Vector2<Real>,
        psi_end: Real,
        motion: Motion,
        speed: Real,
        line: usize,
        code: &str,
    ) -> core::result::Result<(), String> {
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

    #[allow(clippy::too_many_arguments)]
    fn push_arc(
        &mut self,
        end: Vector2<Real>,
        psi_end: Real,
        ccw: bool,
        get: &dyn Fn(char) -> Option<Real>,
        speed: Real,
        line: usize,
        code: &str,
    ) -> core::result::Result<(), String> {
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
        self.pos = end;
        self.psi = psi_end;
        let geometry = Geometry::Spiral(
            Spiral::arc(a, c, b, ccw, ARC_TOLERANCE * self.opt.scale.max(1.0))
                .map_err(|e| format!("`{code}`: {e}"))?,
        );
        let seg = self.segment(geometry, psi_end, Timing::Feed { speed }, Motion::Feed, line, code);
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
    fn push_projected_arc(
        &mut self,
        b: &Block<'_>,
        end: Vector2<Real>,
        ccw: bool,
        speed: Real,
        line: usize,
        code: &str,
    ) -> core::result::Result<(), String> {
        let xz = self.plane == 18;
        let (name, across, along) = if xz { ("XZ", 'Y', 'X') } else { ("YZ", 'X', 'Y') };
        let (off_axis, centre_letters) = if xz { ('J', ('K', 'I')) } else { ('I', ('J', 'K')) };
        let start = self.pos;
        let fixed = usize::from(xz); // the XY component that must not move: y for G18, x for G19
        // (the placed tolerance of the arcs, in machine metres)
        let tol = ARC_TOLERANCE * self.opt.scale.max(1.0) / self.opt.scale;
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
        // Z in mm, as the tracked axis holds it (its offsets are not followed; only differences
        // count here), then in m
        let z0 = self.tracked[0].map_or(0.0, |t| t.value);
        let z1 = match b.get('Z') {
            None => z0,
            Some(v) if self.absolute => v * self.mm_per_unit(),
            Some(v) => z0 + v * self.mm_per_unit(),
        };
        let (z0, z1) = (z0 * 1e-3, z1 * 1e-3);
        // (u, v): (Z, X) for G18, (Y, Z) for G19
        let uv = |xy: &Vector2<Real>, z: Real| if xz { Vector2::new(z, xy.x) } else { Vector2::new(xy.y, z) };
        let (a, e) = (uv(&start, z0), uv(&end, z1));
        let (cu, cv) = (b.get(centre_letters.0), b.get(centre_letters.1));
        let centre = match (cu.is_some() || cv.is_some(), b.get('R')) {
            (true, Some(_)) => return Err(format!("`{code}`: an arc takes a centre or R, not both")),
            (true, None) => {
                if self.arc_absolute {
                    absolute_centre_given(code, (centre_letters.0, cu), (centre_letters.1, cv))?;
                }
                let d = Vector2::new(cu.unwrap_or(0.0), cv.unwrap_or(0.0)) * self.units;
                if self.arc_absolute {
                    let o = self.offset();
                    d + if xz { Vector2::new(0.0, o.x) } else { Vector2::new(o.y, 0.0) }
                } else {
                    a + d
                }
            }
            (false, Some(r)) => {
                radius_center(a, e, r * self.units, ccw).map_err(|m| format!("`{code}` R: {m}"))?
            }
            (false, None) => {
                return Err(format!(
                    "`{code}`: an arc in the {name} plane needs {} and {} or R",
                    centre_letters.0, centre_letters.1
                ));
            }
        };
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
        let angle = |p: Vector2<Real>| (p.y - centre.y).atan2(p.x - centre.x);
        let (t0, t1) = (angle(a), angle(e));
        let full = (e - a).norm() <= GEOMETRY_EPS;
        let tau = core::f64::consts::TAU;
        // the sweep, positive for G3: in (0, 2 pi], a full turn when the arc ends where it starts
        let sweep = if full { tau } else { (t1 - t0).rem_euclid(tau) };
        let sweep = if ccw {
            sweep
        } else if full {
            -tau
        } else {
            -((t0 - t1).rem_euclid(tau))
        };
        // where the followed coordinate (v = X for G18, u = Y for G19) turns back: at the angles
        // where it is extreme, passed strictly inside the sweep
        let extremes = if xz {
            [core::f64::consts::FRAC_PI_2, -core::f64::consts::FRAC_PI_2]
        } else {
            [0.0, core::f64::consts::PI]
        };
        // how far along the sweep the angle t comes, where it is passed strictly inside it
        let passed = |t: Real| {
            let f = if sweep > 0.0 { (t - t0).rem_euclid(tau) } else { (t0 - t).rem_euclid(tau) };
            (f > 1e-12 && f < sweep.abs() - 1e-12).then_some(f)
        };
        let mut turns: Vec<Real> = extremes.iter().filter_map(|&t| passed(t)).collect();
        turns.sort_by(Real::total_cmp);
        // Z's own extremes inside the sweep widen its tracked range (its ends are tracked by the
        // block's Z word): u = Z for G18 (extreme at 0 and pi), v = Z for G19 (at +-pi/2)
        let z_extremes = if xz { [0.0, core::f64::consts::PI] } else { extremes };
        for t in z_extremes {
            if passed(t).is_some() {
                let z = if xz { centre.x + radius * t.cos() } else { centre.y + radius * t.sin() } * 1e3;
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
        if !self.projected[usize::from(!xz)] {
            self.projected[usize::from(!xz)] = true;
            self.notes.push(format!(
                "line {line}: arcs in the {name} plane (G{}) are followed as their projection on the robot's plane, a line along {along} (the Z motion takes no time here)",
                self.plane
            ));
        }
        let psi = self.psi;
        for f in turns {
            let t = if sweep > 0.0 { t0 + f } else { t0 - f };
            let mut p = start;
            if xz {
                p.x = centre.y + radius * t.sin();
            } else {
                p.y = centre.x + radius * t.cos();
            }
            self.push_line(p, psi, Motion::Feed, speed, line, code)?;
        }
        self.push_line(end, psi, Motion::Feed, speed, line, code)
    }

    fn push_dwell(&mut self, seconds: Real, line: usize) {
        if !self.started {
            let zero = self.place(&self.pos);
            self.approach(zero, self.psi, line);
        }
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

impl Iterator for Segments<'_> {
    type Item = Result<SegmentSpec>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_item()
            .map(|r| r.map_err(|e| Error::Path { place: format!("line {}", e.line), message: e.message }))
    }
}

fn distance_to_line(p: &Vector2<Real>, a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    let d = b - a;
    let l = d.norm();
    if l <= DIVISION_GUARD { (p - a).norm() } else { crate::math::cross(&d, &(p - a)).abs() / l }
}

/// Whether the run's points, in order, stay within `q` of the segment a -> b and go along it
/// without turning back by more than `q`: only then is the line the path they make (a run that goes
/// out along the line and comes back, or past its end, is not a line from its first point to its
/// last; a stranger's V-carve lost its tips when the distance was to the infinite line).
fn follows_line(points: &[Vector2<Real>], a: &Vector2<Real>, b: &Vector2<Real>, q: Real) -> bool {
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

/// A number for a message: at most 6 significant digits, no float noise.
fn fmt_num(v: Real) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// In G90.1 an arc's centre is given by both its words: a missing one is an error, as in
/// LinuxCNC ("I word missing in absolute center arc"); in G91.1 it is an offset of 0.
fn absolute_centre_given(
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
fn radius_center(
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
