//! `parakin plan`: a path file or G-code program -> trajectory CSV, planned and written as a stream
//! (memory does not grow with the length), with a summary on stderr: length, duration, samples,
//! peak speeds and accelerations, corners blended and stopped at, the largest deviation from the
//! programmed path, the jumps of the normal acceleration, the jerk, and (with `--robot`) the worst
//! conditioning and the drive speeds.

use parakin::GcodeError;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use parakin::checks::{RobotCheck, RobotChecker, check_gcode};
use parakin::files::{FileError, gcode_options};
use parakin::nalgebra::Vector2;
use parakin::trajectory::gcode::{Segments, check};
use parakin::trajectory::{Limits, PathSpec, PlanOptions, PlanStream, PlanSummary, TrajectorySample};
use parakin::{Pose, Robot};

use crate::cli::PlanArgs;
use crate::output::write_table;
use parakin::files::table::Kind;

pub use parakin::files::is_gcode;

/// What follows the refusal of a placed program that leaves the robot's reach.
const WORKSPACE_HINT: &str = "; `parakin workspace --path` draws the placed part on the reachable region";

/// A G-code reading's error as the user reads it: `file:line: why`, one line each, the placement
/// by the command's flags.
pub fn gcode_error(path: &str, e: &parakin::Error) -> anyhow::Error {
    let mut text = parakin::files::program_message(path, e, "--origin X,Y", "--scale");
    if matches!(e, parakin::Error::Gcode(GcodeError::OutOfReach(_))) {
        text.push_str(WORKSPACE_HINT);
    }
    anyhow::Error::new(crate::Worded { kind: e.kind(), text })
}

/// A reader's error in the command's words: a program's refusals as [`gcode_error`] gives them,
/// a placement by the flags `--origin` and `--scale`, the rest as the library words them.
pub fn file_error(e: FileError) -> anyhow::Error {
    match &e {
        FileError::Program { file, error } => gcode_error(file, error),
        FileError::Placement(p) => {
            anyhow::Error::new(crate::Worded { kind: e.kind(), text: p.describe("--origin", "--scale") })
        }
        _ => anyhow::Error::new(e),
    }
}

/// Reads a path: `demo`, G-code (placed at `origin`, default the home position, with `limits`),
/// or a path file. G-code warnings go to stderr.
pub fn read_path(
    path: &str,
    home: Pose,
    origin: Option<Vector2<f64>>,
    scale: f64,
    limits: Limits,
) -> Result<PathSpec> {
    parakin::files::read_path(path, home, origin, scale, limits, &mut |w| eprintln!("parakin: warning: {w}"))
        .map_err(file_error)
}

/// The command line's limits over `base` (G-code's defaults, or a path file's `[limits]`): each
/// one given replaces the base's.
fn cli_limits(args: &PlanArgs, base: Limits) -> Limits {
    Limits {
        speed: args.speed.unwrap_or(base.speed),
        accel: args.accel.unwrap_or(base.accel),
        omega: args.omega.unwrap_or(base.omega),
        alpha: args.alpha.unwrap_or(base.alpha),
        tolerance: args.tolerance.unwrap_or(base.tolerance),
        drive_speed: args.drive_speed.unwrap_or(base.drive_speed),
        drive_accel: args.drive_accel.unwrap_or(base.drive_accel),
        jerk: args.jerk.unwrap_or(base.jerk),
        torque_min: args.torque_min.unwrap_or(base.torque_min),
    }
}

/// Reads the path of `parakin plan` (a path file or `demo`), with the command line's limits
/// applied.
pub fn load_path(args: &PlanArgs, robot: Option<&Robot>) -> Result<PathSpec> {
    let home = robot.map_or(Pose::new(0.5, 0.5, 0.0), Robot::home);
    let origin = args.origin;
    let mut spec = read_path(&args.path, home, origin, args.scale, cli_limits(args, Limits::default()))?;
    spec.stop_at_curvature_jumps |= args.stop_at_curvature_jumps;
    // every limit given on the command line overrides the path file's
    spec.limits = cli_limits(args, spec.limits);
    check_limits(args, &spec.limits, robot)?;
    Ok(spec)
}

fn check_limits(args: &PlanArgs, limits: &Limits, robot: Option<&Robot>) -> Result<()> {
    limits.validate().with_context(|| args.path.to_string())?;
    if limits.has_drive_limits() && robot.is_none() {
        bail!("{}: drive limits (--drive-speed, --drive-accel or the path file's) need --robot", args.path);
    }
    if args.dynamics && robot.is_none() {
        bail!(
            "{}: --dynamics needs --robot (the torque limits and the dynamics are the robot file's)",
            args.path
        );
    }
    if limits.torque_min > 0.0 && !args.dynamics {
        bail!(
            "{}: torque_min {} N m (a preload of the drives' torques) needs --dynamics and --robot",
            args.path,
            limits.torque_min
        );
    }
    Ok(())
}

/// Running peaks of a trajectory: speed, tangential and normal acceleration, omega, alpha.
#[derive(Debug, Default, Clone, Copy)]
pub struct Peaks(pub [f64; 5]);

impl Peaks {
    /// Takes in one sample.
    pub fn add(&mut self, s: &TrajectorySample) {
        let p = &mut self.0;
        let v = s.velocity.xy();
        let speed = v.norm();
        let a = s.acceleration.xy();
        let at = if speed > 1e-12 { a.dot(&(v / speed)) } else { a.norm() };
        let an = (a.norm_squared() - at * at).max(0.0).sqrt();
        p[0] = p[0].max(speed);
        p[1] = p[1].max(at.abs());
        p[2] = p[2].max(an);
        p[3] = p[3].max(s.velocity.z.abs());
        p[4] = p[4].max(s.acceleration.z.abs());
    }
}

/// The trajectory CSV's header.
pub const HEADER: [&str; 13] =
    ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha", "segment", "line", "motion"];

fn options(args: &PlanArgs, spec: &PathSpec, ts: f64, robot: Option<&Robot>) -> PlanOptions {
    PlanOptions {
        robot: robot.map(|r| Arc::new(r.clone())),
        torques: args.dynamics && robot.is_some(),
        listed_jumps: parakin::trajectory::LISTED_JUMPS,
        ..PlanOptions::of(spec, ts)
    }
}

fn plural(n: impl Into<u64>, one: &str, many: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { one } else { many })
}

/// Runs `parakin plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let robot = args.robot.as_deref().map(crate::load_robot).transpose()?;
    if !(args.scale.is_finite() && args.scale > 0.0) {
        bail!("--scale must be a positive number, got {}", args.scale);
    }
    parakin::direct::max_condition(args.max_condition).map_err(super::option_error)?;
    if is_gcode(&args.path) {
        return run_gcode(args, robot.as_ref());
    }
    let spec = load_path(args, robot.as_ref())?;
    check_budget(args, spec.feed_time(), &args.path)?;
    let opts = options(args, &spec, args.ts, robot.as_ref());
    let segments = spec.segments.iter().cloned().map(Ok);
    let whole_path =
        || preload_hint(options(args, &spec, args.ts, robot.as_ref()), spec.segments.iter().cloned().map(Ok));
    write_plan(args, &spec, opts, segments, robot.as_ref(), &args.path, &whole_path)
}

/// Where a preload cannot be kept: the largest `torque_min` the whole path allows, and where
/// (the path planned again without torque limits; nothing said if that fails).
fn preload_hint(
    opts: PlanOptions,
    segments: impl Iterator<Item = parakin::Result<parakin::trajectory::SegmentSpec>>,
) -> Option<String> {
    let (best, at) = parakin::trajectory::largest_preload(segments, opts).ok()?;
    Some(format!(
        "along the whole path the largest torque_min is {best:.4} N m (smallest at ({:.6}, {:.6}, {:.6}))",
        at.x, at.y, at.z
    ))
}

/// Refuses, before anything is planned or written, a trajectory whose samples at `--ts` would
/// exceed `--max-samples` by the path's time at its feeds alone (`least` \[s\], a lower bound of
/// its duration): a `--ts` far too small, or a dwell of days, would otherwise fill a disk first;
/// and a `--ts` longer than that whole time, whose samples would not resolve the motion.
fn check_budget(args: &PlanArgs, least: f64, path_name: &str) -> Result<()> {
    if least > 0.0 && args.ts > least {
        bail!(
            "{path_name}: --ts {} s is longer than the whole motion ({} s at its feeds): its samples would not resolve it; give a Ts of a few milliseconds",
            readable(args.ts),
            readable(least)
        );
    }
    let samples = least / args.ts;
    if samples > args.max_samples as f64 {
        bail!(
            "{path_name}: at least {} samples at Ts = {} s (the moves at their feeds and the dwells take {} s), more than --max-samples {}: give a larger --ts or --max-samples",
            readable(samples.ceil()),
            readable(args.ts),
            readable(least),
            args.max_samples
        );
    }
    Ok(())
}

/// A number for a message: [`parakin::Readable`]'s significant digits (1e300 s printed three
/// hundred digits; a sum of feed times printed 0.000999999999995449 s).
fn readable(v: f64) -> String {
    parakin::Readable(v).to_string()
}

/// `parakin plan` on G-code: one reading for every error and the warnings, then the moves
/// streamed into the planner.
fn run_gcode(args: &PlanArgs, robot: Option<&Robot>) -> Result<()> {
    let path = &args.path;
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {path}"))?;
    let home = robot.map_or(Pose::new(0.5, 0.5, 0.0), Robot::home);
    let limits = cli_limits(args, Limits::default());
    check_limits(args, &limits, robot)?;
    let mut gopts = gcode_options(home, args.origin, args.scale, limits);
    gopts.stop_at_curvature_jumps = args.stop_at_curvature_jumps;
    if args.interpreter == crate::cli::Interpreter::Rs274 {
        return run_rs274(args, robot, &gopts);
    }
    let report = match robot {
        Some(r) => check_gcode(&text, &gopts, r),
        None => check(&text, &gopts),
    }
    .map_err(|e| gcode_error(path, &e))?;
    check_budget(args, report.feed_time, path)?;
    for w in &report.warnings {
        eprintln!("parakin: warning: {path}: {w}");
    }
    for n in &report.notes {
        eprintln!("plan: {n}");
    }
    let spec = PathSpec {
        start: gopts.start,
        limits,
        segments: Vec::new(),
        stop_at_curvature_jumps: gopts.stop_at_curvature_jumps,
    };
    let opts = options(args, &spec, args.ts, robot);
    let segments = Segments::new(&text, gopts).map_err(|e| gcode_error(path, &e))?;
    let whole_path = || {
        let segments = Segments::new(&text, gopts).ok()?;
        preload_hint(options(args, &spec, args.ts, robot), segments)
    };
    write_plan(args, &spec, opts, segments, robot, path, &whole_path)?;
    eprintln!(
        "plan: the program's moves at their feeds take {:.6} s (length {:.6} m, {} segments, the approach included), without acceleration",
        report.feed_time, report.length, report.segments
    );
    Ok(())
}

/// LinuxCNC's interpreter as the reader: its canonical commands (the script `canon_rs274.py`,
/// run with LinuxCNC's /usr/bin/python3, whose `gcode` module is the interpreter), turned into
/// segments by the library and planned as the built-in reader's are. The interpreter gets what a
/// program expects of a machine: a parameter file whose G28 and G30 positions are the robot's
/// home in the program's machine coordinates (where the built-in reader sends them), tools
/// without offsets, the program's folder as the subroutine path.
fn run_rs274(
    args: &PlanArgs,
    robot: Option<&Robot>,
    gopts: &parakin::trajectory::gcode::GcodeOptions,
) -> Result<()> {
    let path = &args.path;
    let python = "/usr/bin/python3";
    let ok = std::process::Command::new(python)
        .args(["-c", "import gcode, rs274.interpret"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        bail!(crate::Worded {
            kind: parakin::ErrorKind::Gcode,
            text: format!(
                "{path}: --interpreter rs274 needs LinuxCNC's interpreter (its Python module `gcode` for {python}): apt-get install linuxcnc-uspace, or --interpreter builtin"
            ),
        });
    }
    let program = std::fs::canonicalize(path).with_context(|| format!("cannot read {path}"))?;
    let folder = program.parent().map_or_else(|| std::path::PathBuf::from("."), std::path::Path::to_path_buf);
    let work =
        std::env::temp_dir().join(format!("parakin-rs274-{}-{}", std::process::id(), args.ts.to_bits()));
    std::fs::create_dir_all(&work)?;
    // G28 and G30 at the robot's home, in the program's machine millimetres
    let h = (gopts.home.xy() - gopts.origin) / gopts.scale * 1000.0;
    let c = gopts.home.z.to_degrees();
    std::fs::write(
        work.join("rs.var"),
        format!(
            "5161\t{}\n5162\t{}\n5163\t0\n5166\t{c}\n5181\t{}\n5182\t{}\n5183\t0\n5186\t{c}\n5220\t1\n",
            h.x, h.y, h.x, h.y
        ),
    )?;
    std::fs::write(
        work.join("rs.ini"),
        format!(
            "[RS274NGC]\nPARAMETER_FILE = {}\nSUBROUTINE_PATH = {}\n",
            work.join("rs.var").display(),
            folder.display()
        ),
    )?;
    // (LinuxCNC 2.9's module crashes on tool changes and tool length offsets, T, M6 with G43 H,
    // without a running LinuxCNC's tool data: the words go; neither moves a planar robot)
    let source = std::fs::read_to_string(&program).with_context(|| format!("cannot read {path}"))?;
    let (stripped, tools) = without_tool_selects(&source);
    let read = work.join(program.file_name().unwrap_or_default());
    std::fs::write(&read, stripped)?;
    if tools > 0 {
        eprintln!(
            "parakin: warning: {path}: {} of tool changes and tool length offsets (T, M6, G43, H) left out before LinuxCNC's interpreter reads the program (its standalone module crashes on them; neither moves the planar robot)",
            plural(tools as u64, "word", "words")
        );
    }
    let script = work.join("canon_rs274.py");
    std::fs::write(&script, include_str!("canon_rs274.py"))?;
    let out = std::process::Command::new(python)
        .arg(&script)
        .arg(&read)
        .arg(work.join("rs.var"))
        .env("INI_FILE_NAME", work.join("rs.ini"))
        .current_dir(&folder)
        .output();
    let _ = std::fs::remove_dir_all(&work);
    if let Ok(o) = &out
        && o.status.code().is_none()
    {
        bail!(crate::Worded {
            kind: parakin::ErrorKind::Gcode,
            text: format!("{path}: LinuxCNC's interpreter crashed ({}) reading the program", o.status),
        });
    }
    let out = out.with_context(|| format!("{path}: cannot run LinuxCNC's interpreter"))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let why = err.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("refused").trim().to_string();
        bail!(crate::Worded {
            kind: parakin::ErrorKind::Gcode,
            text: format!("{path}: LinuxCNC's interpreter: {why}")
        });
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let canonical =
        parakin::trajectory::gcode::canonical_segments(&text, gopts).map_err(|e| gcode_error(path, &e))?;
    for w in &canonical.warnings {
        eprintln!("parakin: warning: {path}: {w}");
    }
    for n in &canonical.notes {
        eprintln!("plan: {n}");
    }
    // (the segments' time at their feeds, as a path file's: `PathSpec::feed_time`)
    let mut spec = PathSpec {
        start: gopts.start,
        limits: gopts.limits,
        segments: canonical.segments,
        stop_at_curvature_jumps: gopts.stop_at_curvature_jumps,
    };
    let feed_time = spec.feed_time();
    check_budget(args, feed_time, path)?;
    let segments = std::mem::take(&mut spec.segments);
    let count = segments.len();
    let opts = options(args, &spec, args.ts, robot);
    let segments = segments.into_iter().map(Ok);
    let none = || None;
    write_plan(args, &spec, opts, segments, robot, path, &none)?;
    eprintln!(
        "plan: LinuxCNC's interpreter read the program: {count} segments, the approach included; at their feeds they take {feed_time:.6} s"
    );
    Ok(())
}

/// `text` without its tool changes and tool length offsets: the words T (any number), M6, G43
/// (and G43.1, G43.2) and H, outside comments and `<...>` names, each replaced by spaces so that
/// every word keeps its place; and how many words went.
fn without_tool_selects(text: &str) -> (String, usize) {
    let tool_word = |letter: char, value: &str| match letter.to_ascii_uppercase() {
        'T' | 'H' => true,
        'M' => value.parse::<f64>().is_ok_and(|v| v == 6.0),
        'G' => value.parse::<f64>().is_ok_and(|v| v == 43.0 || v == 43.1 || v == 43.2),
        _ => false,
    };
    let mut out = String::with_capacity(text.len());
    let mut count = 0;
    for line in text.split_inclusive('\n') {
        let chars: Vec<char> = line.chars().collect();
        let (mut depth, mut name, mut rest) = (0usize, false, false);
        let mut i = 0;
        while i < chars.len() {
            let c = chars[i];
            match c {
                '(' if !name => depth += 1,
                ')' if depth > 0 => depth -= 1,
                ';' if depth == 0 && !name => rest = true,
                '<' if depth == 0 && !rest => name = true,
                '>' if name => name = false,
                c if c.is_ascii_alphabetic() && depth == 0 && !name && !rest => {
                    // the word's number: spaces, then digits and a point
                    let mut j = i + 1;
                    while j < chars.len() && chars[j] == ' ' {
                        j += 1;
                    }
                    let from = j;
                    while j < chars.len() && (chars[j].is_ascii_digit() || chars[j] == '.') {
                        j += 1;
                    }
                    // (a letter inside a keyword or function name, `ATAN`, `RETURN`: no number follows)
                    let prev_letter = i > 0 && chars[i - 1].is_ascii_alphabetic();
                    // T and H take a parameter or an expression too: `T#<tool>`, `T#5`, `H[#1+1]`
                    // (LinuxCNC's own 3D_Chips.ngc has `T#<t>M6`; the module crashed on it)
                    if j == from && !prev_letter && matches!(c.to_ascii_uppercase(), 'T' | 'H') {
                        let end = parameter_or_expression(&chars, j);
                        if end > j {
                            out.extend(std::iter::repeat_n(' ', end - i));
                            count += 1;
                            i = end;
                            continue;
                        }
                    }
                    let value: String = chars[from..j].iter().collect();
                    if j > from && !prev_letter && tool_word(c, &value) {
                        out.extend(std::iter::repeat_n(' ', j - i));
                        count += 1;
                        i = j;
                        continue;
                    }
                }
                _ => {}
            }
            out.push(c);
            i += 1;
        }
    }
    (out, count)
}

/// The end of the parameter (`#5`, `#<name>`, `##1`) or bracketed expression (`[#1 + 1]`,
/// nested brackets) at `at` in `chars`, or `at` itself where none begins there.
fn parameter_or_expression(chars: &[char], at: usize) -> usize {
    match chars.get(at) {
        Some('#') => match chars.get(at + 1) {
            Some('<') => chars[at..].iter().position(|&c| c == '>').map_or(at, |k| at + k + 1),
            Some('#' | '[') => parameter_or_expression(chars, at + 1).max(at + 1),
            Some(c) if c.is_ascii_digit() => {
                at + 1 + chars[at + 1..].iter().take_while(|c| c.is_ascii_digit()).count()
            }
            _ => at,
        },
        Some('[') => {
            let mut depth = 0usize;
            for (k, &c) in chars[at..].iter().enumerate() {
                match c {
                    '[' => depth += 1,
                    ']' => {
                        depth -= 1;
                        if depth == 0 {
                            return at + k + 1;
                        }
                    }
                    _ => {}
                }
            }
            at
        }
        _ => at,
    }
}

/// Samples per batch handed to the writing thread, and batches in flight (a few MiB at most).
const BATCH_ROWS: usize = 4096;
const BATCHES: usize = 4;

fn write_plan<I: Iterator<Item = parakin::Result<parakin::trajectory::SegmentSpec>>>(
    args: &PlanArgs,
    spec: &PathSpec,
    opts: PlanOptions,
    segments: I,
    robot: Option<&Robot>,
    path_name: &str,
    whole_path: &dyn Fn() -> Option<String>,
) -> Result<()> {
    let mut checker = robot
        .map(|r| RobotChecker::new(r.clone(), args.ts, RobotCheck { max_condition: args.max_condition }));
    let mut peaks = Peaks::default();
    let mut count: u64 = 0;
    let mut summary = PlanSummary::default();
    let gcode = is_gcode(path_name);
    let err = |e: parakin::Error| {
        let mut out = if gcode {
            gcode_error(path_name, &e)
        } else {
            anyhow::Error::new(crate::Worded { kind: e.kind(), text: format!("{path_name}: {e}") })
        };
        // a preload that cannot be kept somewhere: what the whole path allows
        if let parakin::Error::Plan(parakin::PlanError::Refused {
            why: parakin::Refusal::Torques { torque_min, .. },
            ..
        }) = &e
            && *torque_min > 0.0
            && let Some(hint) = whole_path()
        {
            out = anyhow::Error::new(crate::Worded { kind: e.kind(), text: format!("{out}; {hint}") });
        }
        out
    };
    let mut torques = robot
        .filter(|_| args.dynamics)
        .map(|r| parakin::trajectory::PlanTorques::new(Arc::new(r.clone()), spec.limits.torque_min));
    let legs = torques.as_ref().map_or(0, |_| robot.map_or(0, Robot::n_legs));
    let mut peak_torques = vec![0.0_f64; legs];
    let progress = crate::output::progress::counter(path_name, "samples");
    let written = write_table(&args.output, |out| {
        let mut stream = PlanStream::new(segments, opts).map_err(err)?;
        let mut columns: Vec<(String, Kind)> =
            HEADER[..10].iter().map(|c| (c.to_string(), Kind::F64)).collect();
        // `.npy`: the motion is `rapid`, `feed`, `blend` or `dwell`
        columns.extend(
            HEADER[10..].iter().zip([Kind::I64, Kind::I64, Kind::Text(8)]).map(|(c, k)| (c.to_string(), k)),
        );
        columns.extend((1..=legs).map(|i| (format!("tau{i}"), Kind::F64)));
        let mut line = out.header(&columns)?;
        let w = out.writer();
        // the samples are planned and checked here, and formatted and written by a second thread
        // a batch at a time (the text is most of the work)
        // a batch: the samples, and with --dynamics their torques (`legs` a sample)
        type Batch = (Vec<TrajectorySample>, Vec<f64>);
        let (send, planned) = std::sync::mpsc::sync_channel::<Batch>(BATCHES);
        let (give_back, reuse) = std::sync::mpsc::channel::<Batch>();
        std::thread::scope(|scope| -> Result<u64> {
            let writer = scope.spawn(move || -> Result<()> {
                for batch in planned {
                    for (k, s) in batch.0.iter().enumerate() {
                        line.num(s.t);
                        for v in s.pose.iter().chain(s.velocity.iter()).chain(s.acceleration.iter()) {
                            line.num(*v);
                        }
                        line.display(s.segment).display(s.line).display(s.motion);
                        for tau in &batch.1[k * legs..(k + 1) * legs] {
                            line.num(*tau);
                        }
                        line.end(w)?;
                    }
                    let _ = give_back.send(batch);
                }
                Ok(())
            });
            // (an error here drops `send` on the way out: the writing thread then ends)
            let mut batch: Batch = (Vec::with_capacity(BATCH_ROWS), Vec::with_capacity(BATCH_ROWS * legs));
            for s in stream.by_ref() {
                let s = s.map_err(err)?;
                if let (Some(c), Some(r)) = (checker.as_mut(), robot) {
                    c.check(&s).with_context(|| format!("{path_name} on robot '{}'", r.name()))?;
                }
                if let Some(t) = torques.as_mut() {
                    let u = t.at(&s).map_err(err)?;
                    for (peak, x) in peak_torques.iter_mut().zip(u) {
                        *peak = peak.max(x.abs());
                    }
                    batch.1.extend_from_slice(u);
                }
                peaks.add(&s);
                count += 1;
                if count > args.max_samples {
                    bail!(
                        "{path_name}: more than --max-samples {} samples at Ts = {} s (the trajectory lasts longer than {} s): give a larger --ts or --max-samples, or look at the limits",
                        args.max_samples,
                        readable(args.ts),
                        readable(args.max_samples as f64 * args.ts)
                    );
                }
                if count.is_multiple_of(4096) {
                    progress.set_position(count);
                }
                batch.0.push(s);
                if batch.0.len() == BATCH_ROWS {
                    let next = reuse.try_recv().unwrap_or_else(|_| {
                        (Vec::with_capacity(BATCH_ROWS), Vec::with_capacity(BATCH_ROWS * legs))
                    });
                    // a closed channel: the writing thread stopped, with its error
                    if send.send(std::mem::replace(&mut batch, next)).is_err() {
                        break;
                    }
                    batch.0.clear();
                    batch.1.clear();
                }
            }
            let _ = send.send(batch);
            drop(send);
            writer
                .join()
                .unwrap_or_else(|_| Err(anyhow::anyhow!("internal: the writing thread panicked")))?;
            summary = stream.summary().clone();
            Ok(count)
        })
    });
    progress.finish();
    written?;
    report(args, spec, &summary, &peaks, count, robot, checker.as_ref());
    if let (Some(r), Some(t)) = (robot, torques.as_ref()) {
        let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ");
        let limits: Vec<f64> = r.legs().iter().map(|l| l.dynamics.torque_limit).collect();
        eprintln!(
            "plan: drive torques ({}): peaks [{}] N m, limits [{}] N m{}",
            match t.distribution() {
                parakin::dynamics::Distribution::BacklashFree(_) => "backlash-free, signs kept",
                _ => "split optimally",
            },
            fmt(&peak_torques),
            fmt(&limits),
            if spec.limits.torque_min > 0.0 {
                format!(", every |tau_i| >= {} N m", readable(spec.limits.torque_min))
            } else {
                String::new()
            }
        );
    }
    Ok(())
}

/// The plan's summary on stderr: the path and its peaks, the corners, the acceleration's
/// continuity and jumps, what stopping at the curvature jumps costs, the limits it exceeds, and
/// (with `--robot`) the conditioning and the drives.
fn report(
    args: &PlanArgs,
    spec: &PathSpec,
    summary: &PlanSummary,
    peaks: &Peaks,
    count: u64,
    robot: Option<&Robot>,
    checker: Option<&RobotChecker>,
) {
    report_path(args, summary, peaks, count);
    report_corners(spec, summary);
    report_acceleration(summary, &spec.limits);
    if spec.stop_at_curvature_jumps {
        report_cost_of_stops(args, spec, summary, robot);
    }
    let over = over_limits(&spec.limits, peaks, checker);
    if !over.is_empty() {
        eprintln!(
            "parakin: warning: {}: the trajectory exceeds its limits ({}): segments with `v_end` are planned as written, the limits bound feed segments (give `speed` instead to have them kept)",
            args.path,
            over.join(", ")
        );
    }
    if let (Some(r), Some(c)) = (robot, checker) {
        report_robot(args, r, c);
    }
}

/// Segments, length, duration and samples; the peak speeds and accelerations.
fn report_path(args: &PlanArgs, summary: &PlanSummary, peaks: &Peaks, count: u64) {
    let p = peaks.0;
    eprintln!(
        "plan: {}, length {:.6} m, duration {:.6} s, {} at Ts = {} s",
        plural(summary.segments as u64, "segment", "segments"),
        summary.length,
        summary.duration,
        plural(count, "sample", "samples"),
        readable(args.ts)
    );
    eprintln!(
        "plan: peak speed {:.4} m/s, tangential accel {:.4} m/s^2, normal accel {:.4} m/s^2, omega {:.4} rad/s, alpha {:.4} rad/s^2",
        p[0], p[1], p[2], p[3], p[4]
    );
}

/// The corners blended, stopped at and joined, with a hint where no tolerance lets any blend.
fn report_corners(spec: &PathSpec, summary: &PlanSummary) {
    let tol = if summary.blends > 0 { summary.max_tolerance } else { spec.limits.tolerance };
    eprintln!(
        "plan: corners: {} blended within {} m (largest deviation {:.3e} m), {} exact, {} joined without a blend (turn below the tolerances)",
        summary.blends,
        readable(tol),
        summary.max_deviation,
        summary.exact_stops,
        summary.joined
    );
    if summary.exact_stops > 0 && summary.blends == 0 && tol == 0.0 {
        eprintln!(
            "plan: hint: the robot stops at each of the {} corners: no tolerance lets it blend them (a G64 without P, no G64, no `tolerance` in [limits]); --tolerance 0.00005 blends them within 0.05 mm where the program does not ask for exact stops (G61)",
            summary.exact_stops
        );
    }
}

/// The largest jerk, and the jumps of the normal acceleration (the first 20 listed).
fn report_acceleration(summary: &PlanSummary, limits: &Limits) {
    eprintln!(
        "plan: the acceleration is continuous (the paper's polynomial for every change of speed); largest jerk {:.4} m/s^3 in the plane (the change of acceleration between samples, per period){}; {} polynomial pieces",
        summary.max_sampled_jerk,
        if limits.jerk > 0.0 { format!(", limit {} m/s^3", readable(limits.jerk)) } else { String::new() },
        summary.pieces
    );
    if summary.jump_count == 0 {
        eprintln!("plan: no jumps of the normal acceleration");
    } else {
        eprintln!(
            "plan: {} of the normal acceleration where the curvature changes at a tangent junction (use --stop-at-curvature-jumps to remove them):",
            plural(summary.jump_count as u64, "jump", "jumps")
        );
        for j in summary.jumps.iter().take(20) {
            eprintln!("plan:   t = {:.6} s, into segment {}: {:.4} m/s^2", j.t, j.segment, j.size);
        }
    }
}

/// What `--stop-at-curvature-jumps` costs: the path planned again without the stops (nothing
/// said if that plan fails).
fn report_cost_of_stops(args: &PlanArgs, spec: &PathSpec, summary: &PlanSummary, robot: Option<&Robot>) {
    let mut free = spec.clone();
    free.stop_at_curvature_jumps = false;
    let mut opts = options(args, &free, args.ts, robot);
    opts.stop_at_curvature_jumps = false;
    if let Ok(mut other) = PlanStream::new(free.segments.iter().cloned().map(Ok), opts)
        && other.by_ref().all(|s| s.is_ok())
    {
        let o = other.summary();
        eprintln!(
            "plan: stopping at {} costs {:.6} s ({:.6} s without the stops)",
            plural(o.jump_count as u64, "curvature jump", "curvature jumps"),
            summary.duration - o.duration,
            o.duration
        );
    }
}

/// Each of `limits` the trajectory's peaks exceed (and with a robot, its drives' peaks), as
/// "name peak unit > limit".
fn over_limits(l: &Limits, peaks: &Peaks, checker: Option<&RobotChecker>) -> Vec<String> {
    let p = peaks.0;
    // Feed segments keep the limits; segments with `v_end` are planned as written, so a path of
    // them can exceed the limits it was given: say so rather than let it pass.
    let mut over: Vec<String> = [
        ("speed", p[0], l.speed, "m/s"),
        ("tangential accel", p[1], l.accel, "m/s^2"),
        ("normal accel", p[2], l.accel, "m/s^2"),
        ("omega", p[3].abs(), l.omega, "rad/s"),
        ("alpha", p[4].abs(), l.alpha, "rad/s^2"),
    ]
    .iter()
    .filter(|(_, peak, limit, _)| *limit > 0.0 && *peak > limit * (1.0 + 1e-6))
    .map(|(name, peak, limit, unit)| format!("{name} {peak:.4} {unit} > {limit}"))
    .collect();
    if let Some(c) = checker {
        let rep = c.report();
        let top = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
        for (name, peak, limit, unit) in [
            ("drive speed", top(&rep.max_drive_speed), l.drive_speed, "rad/s"),
            ("drive accel", top(&rep.max_drive_accel), l.drive_accel, "rad/s^2"),
        ] {
            if limit > 0.0 && peak > limit * (1.0 + 1e-6) {
                over.push(format!("{name} {peak:.4} {unit} > {limit}"));
            }
        }
    }
    over
}

/// The robot's worst conditioning on the trajectory, and its drives' peak speeds and accelerations.
fn report_robot(args: &PlanArgs, robot: &Robot, checker: &RobotChecker) {
    let rep = checker.report();
    eprintln!(
        "plan: robot '{}': worst condition number {:.3} at t = {:.6} s (limit {})",
        robot.name(),
        rep.worst_condition.0,
        rep.worst_condition.1,
        args.max_condition
    );
    let fmt = |v: &[f64]| v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", ");
    eprintln!(
        "plan: peak drive speeds [{}] rad/s, accelerations [{}] rad/s^2",
        fmt(&rep.max_drive_speed),
        fmt(&rep.max_drive_accel)
    );
}

#[cfg(test)]
mod tests {
    use super::without_tool_selects;

    /// The tool words go, their places kept, whatever their value: a number, a parameter or an
    /// expression (`T#<t>M6` crashed LinuxCNC's module); comments, names and keywords stay.
    #[test]
    fn tool_words_go_with_their_parameters_and_expressions() {
        for (line, kept, words) in [
            ("T1 M6\n", "     \n", 2),
            ("T#<t>M6 G43 H#<t>\n", "                 \n", 4),
            ("T#5 M06 (T2 M6) G1 X1\n", "        (T2 M6) G1 X1\n", 2),
            ("H[#1 + [#2 * 2]] G43.1\n", "                      \n", 2),
            ("#<tool> = 3 (tool <T1>) o<t1> call\n", "#<tool> = 3 (tool <T1>) o<t1> call\n", 0),
            ("#1 = [ATAN[1]/[2]] ; T3\n", "#1 = [ATAN[1]/[2]] ; T3\n", 0),
        ] {
            let (out, n) = without_tool_selects(line);
            assert_eq!((out.as_str(), n), (kept, words), "{line:?}");
            assert_eq!(out.chars().count(), line.chars().count(), "{line:?}: places kept");
        }
    }
}
