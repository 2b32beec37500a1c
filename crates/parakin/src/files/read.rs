//! The readers that take a file name: a robot (`--robot`'s built-in name or file), a path (the
//! demo, a G-code program or a path file) and a scenario with every file it names, each error a
//! [`FileError`] that names the file. The command line and the Python package read through these,
//! so that a file reads the same way, with the same messages, from both.

use crate::error::GcodeError;
use std::path::Path;

use super::table::{CsvRows, TableError, Times};
use crate::error::{Error, ErrorKind};
use crate::math::{Pose, Vector2};
use crate::model::Robot;
use crate::simulation::{ControllerEntry, Scenario, ScenarioFile, apply_calibration_errors};
use crate::trajectory::gcode::{GcodeOptions, parse};
use crate::trajectory::{Limits, PathSpec, Plan, demo_path};

/// What a reader found wrong, with the file (as named) it was reading.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileError {
    /// A robot that is neither built in nor a file.
    #[error("robot '{spec}' is neither a built-in robot ({}) nor an existing file", Robot::BUILTIN_NAMES.join(", "))]
    UnknownRobot {
        /// The name given.
        spec: String,
    },
    /// A file that cannot be read.
    #[error("cannot read {what}{file}")]
    Read {
        /// What the file is ("robot file ", or "").
        what: &'static str,
        /// The file.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// A robot file that is not valid.
    #[error("{file}: {error}")]
    Robot {
        /// The file.
        file: String,
        /// What is wrong.
        error: Error,
    },
    /// A path file that is not valid (with a hint where its text looks like G-code).
    #[error("{file}: {error}{}", if *.looks_like_gcode { " (this looks like G-code: name it *.ngc, *.nc, *.gcode or *.tap)" } else { "" })]
    PathFile {
        /// The file.
        file: String,
        /// What is wrong.
        error: Error,
        /// Whether the text reads as G-code.
        looks_like_gcode: bool,
    },
    /// A G-code program that cannot be followed: its refusals, `file:line: why` one a line.
    #[error("{}", program_message(.file, .error, "`origin`", "`scale`"))]
    Program {
        /// The file.
        file: String,
        /// The reader's error (as a rule [`GcodeError::Program`] or [`GcodeError::OutOfReach`]).
        error: Error,
    },
    /// A placement (origin, scale) given for a path that is already in the robot's frame.
    #[error("{}", .0.describe("origin", "scale"))]
    Placement(Placement),
    /// A table's error.
    #[error(transparent)]
    Table(#[from] TableError),
    /// A scenario that is not valid, or whose path cannot be planned (`place`: the scenario's
    /// name, with what of it: "s.toml", "s.toml: calibration", the path's name).
    #[error("{place}: {error}")]
    Scenario {
        /// Where.
        place: String,
        /// What is wrong.
        error: Error,
    },
    /// A file a scenario names (its `path`, `robot` or `model`) that cannot be read
    /// or used: the scenario and the key, then what the file's reader said.
    #[error("{scenario}: {key} = \"{value}\"")]
    Named {
        /// The scenario, as named.
        scenario: String,
        /// The key.
        key: &'static str,
        /// The key's value as written.
        value: String,
        /// What the file's reader said.
        #[source]
        error: Box<FileError>,
    },
}

impl FileError {
    /// The library error inside, for a front end that maps its kinds (Python's exception
    /// classes).
    #[must_use]
    pub fn library_error(&self) -> Option<&Error> {
        match self {
            Self::Robot { error, .. }
            | Self::PathFile { error, .. }
            | Self::Program { error, .. }
            | Self::Scenario { error, .. } => Some(error),
            Self::Named { error, .. } => error.library_error(),
            _ => None,
        }
    }

    /// The error's kind: the library error's inside, else a file that cannot be read or has
    /// not its format's shape ([`ErrorKind::File`]), a robot name that names nothing
    /// ([`ErrorKind::Robot`]), a placement given to a path in the robot's frame
    /// ([`ErrorKind::Gcode`]).
    #[must_use]
    pub fn kind(&self) -> ErrorKind {
        match (self.library_error(), self) {
            (Some(e), _) => e.kind(),
            (None, Self::Named { error, .. }) => error.kind(),
            (None, Self::UnknownRobot { .. }) => ErrorKind::Robot,
            (None, Self::Placement(_)) => ErrorKind::Gcode,
            (None, _) => ErrorKind::File,
        }
    }
}

/// A placement given for a path in the robot's frame: the demo, a path file, or a file whose text
/// reads as G-code under another name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Placement {
    /// The path as named.
    pub path: String,
    /// Whether its text reads as G-code (it then wants a G-code name).
    pub looks_like_gcode: bool,
}

impl Placement {
    /// The refusal, with the front end's names of the two settings.
    #[must_use]
    pub fn describe(&self, origin: &str, scale: &str) -> String {
        let path = &self.path;
        if self.looks_like_gcode {
            format!(
                "{origin} and {scale} place G-code programs, read by their names: {path} looks like G-code, name it *.ngc, *.nc, *.gcode or *.tap"
            )
        } else {
            let what = if path == "demo" { "the built-in demo path" } else { "a path file" };
            format!(
                "{origin} and {scale} place G-code programs; {path} is {what}, already in the robot's frame (move its points instead)"
            )
        }
    }
}

/// A G-code reader's error as the refusals' lines `file:line: why`, with the front end's names of
/// the placement's two settings where the program leaves the robot's reach.
#[must_use]
pub fn program_message(file: &str, e: &Error, origin: &str, scale: &str) -> String {
    let lines = match e {
        Error::Gcode(program @ GcodeError::Program { .. }) => program.to_string(),
        Error::Gcode(GcodeError::OutOfReach(reach)) => reach.describe(origin, scale),
        other => other.to_string(),
    };
    lines
        .lines()
        .map(|l| match l.strip_prefix("line ").and_then(|r| r.split_once(": ")) {
            Some((n, why)) if n.chars().all(|c| c.is_ascii_digit()) => format!("{file}:{n}: {why}"),
            _ => format!("{file}: {l}"),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// An error and its causes as one message: each cause after a `: `, except one that the message
/// already ends with (the command's one line, and the Python exceptions' text).
#[must_use]
pub fn message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !msg.ends_with(&text) {
            msg = format!("{msg}: {text}");
        }
        cause = c.source();
    }
    msg
}

/// A robot: a built-in name (`paper`, ...) or a robot file.
pub fn load_robot(spec: &str) -> Result<Robot, FileError> {
    if let Some(robot) = Robot::builtin(spec) {
        return Ok(robot);
    }
    let path = Path::new(spec);
    if !path.exists() {
        return Err(FileError::UnknownRobot { spec: spec.to_string() });
    }
    read_robot(path)
}

/// A robot file (not a built-in name), validated; its errors name the file as given.
pub fn read_robot(path: &Path) -> Result<Robot, FileError> {
    let text = read_text("robot file ", path)?;
    Robot::from_toml_str(&text).map_err(|error| FileError::Robot { file: path.display().to_string(), error })
}

fn read_text(what: &'static str, path: &Path) -> Result<String, FileError> {
    std::fs::read_to_string(path).map_err(|source| FileError::Read {
        what,
        file: path.display().to_string(),
        source,
    })
}

/// Whether a path names a G-code program (by its extension: `.ngc`, `.gcode`, `.nc`, `.tap`).
#[must_use]
pub fn is_gcode(path: &str) -> bool {
    let lower = path.to_ascii_lowercase();
    [".ngc", ".gcode", ".nc", ".tap"].iter().any(|e| lower.ends_with(e))
}

/// Whether a text's first line of content reads as a G-code block (a word letter and a number).
#[must_use]
pub fn looks_like_gcode(text: &str) -> bool {
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('(') && !l.starts_with(';') && !l.starts_with('%'))
        .is_some_and(|l| {
            let c = l.chars().next().unwrap_or(' ').to_ascii_uppercase();
            matches!(c, 'G' | 'M' | 'N' | 'X' | 'Y' | 'F' | 'T' | 'S' | 'O')
                && l.chars().nth(1).is_some_and(|d| d.is_ascii_digit() || d == ' ' || d == '-')
        })
}

/// G-code placement: program zero at `origin` (default: the home position), lengths times
/// `scale`, the robot starting at `home`.
#[must_use]
pub fn gcode_options(home: Pose, origin: Option<Vector2<f64>>, scale: f64, limits: Limits) -> GcodeOptions {
    let origin = origin.unwrap_or(home.xy());
    GcodeOptions { origin, scale, start: home, home, limits, stop_at_curvature_jumps: false }
}

/// A path: `demo`, a G-code program (placed at `origin`, default the home position, times
/// `scale`, with `limits`) or a path file; the G-code reader's warnings, as `file: warning`,
/// handed to `note`.
pub fn read_path(
    path: &str,
    home: Pose,
    origin: Option<Vector2<f64>>,
    scale: f64,
    limits: Limits,
    note: &mut dyn FnMut(String),
) -> Result<PathSpec, FileError> {
    // a placement given for a path that is already in the robot's frame would be ignored
    if (path == "demo" || !is_gcode(path)) && (origin.is_some() || scale != 1.0) {
        // (a program under another extension, *.cnc say, is named as one, not as a path file)
        let looks_like_gcode =
            path != "demo" && std::fs::read_to_string(path).is_ok_and(|t| looks_like_gcode(&t));
        return Err(FileError::Placement(Placement { path: path.to_string(), looks_like_gcode }));
    }
    if path == "demo" {
        return Ok(demo_path());
    }
    let text = read_text("", Path::new(path))?;
    if is_gcode(path) {
        let program = parse(&text, &gcode_options(home, origin, scale, limits))
            .map_err(|error| FileError::Program { file: path.to_string(), error })?;
        for w in &program.warnings {
            note(format!("{path}: {w}"));
        }
        Ok(program.path)
    } else {
        PathSpec::from_toml_str(&text).map_err(|error| FileError::PathFile {
            file: path.to_string(),
            looks_like_gcode: looks_like_gcode(&text),
            error,
        })
    }
}

/// Overrides of a scenario's keys (the command line's `rt` and `calibrate` use them).
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// Control period \[s\].
    pub ts: Option<f64>,
    /// Duration \[s\].
    pub duration: Option<f64>,
    /// Another path (a file name as the scenario would give it); the plant then starts at its start.
    pub path: Option<String>,
    /// Another model robot (a built-in name or a robot file).
    pub model: Option<String>,
    /// Leave the scenario's `[[fault]]`s out (the logged motion of `[calibrate]`: the faults
    /// belong to the runs the scenario is about, not to the readings the model is calibrated on).
    pub without_faults: bool,
}

/// A file name of a scenario, resolved against the scenario's folder `base` (built-in robots,
/// `demo` and absolute paths as they are).
#[must_use]
pub fn resolve(base: &Path, name: &str) -> String {
    if Robot::builtin(name).is_some() || name == "demo" || Path::new(name).is_absolute() {
        name.to_string()
    } else {
        base.join(name).display().to_string()
    }
}

/// An open-loop controller's torques: `t` and `u1..un` of a table.
fn read_torques(path: &str, n: usize) -> Result<Vec<(f64, Vec<f64>)>, TableError> {
    let mut rows = CsvRows::open(Path::new(path))?;
    let mut times = Times::of(&rows)?;
    let names: Vec<String> = (1..=n).map(|i| format!("u{i}")).collect();
    rows.require(&names, &format!(" (the robot has {n} drives)"))?;
    let columns = rows.columns(&names)?;
    let mut table = Vec::new();
    while rows.next_row()? {
        let t = times.next(&rows)?;
        table.push((t, columns.iter().map(|c| rows.finite(c)).collect::<Result<Vec<_>, _>>()?));
    }
    Ok(table)
}

/// A scenario given as text, resolved with every file it names (`origin` names it in messages;
/// `base` resolves its file names); the G-code reader's notes on its path handed to `note`.
pub fn load_scenario(
    text: &str,
    origin: &str,
    base: &Path,
    over: Overrides,
    note: &mut dyn FnMut(String),
) -> Result<Scenario, FileError> {
    let at = |place: &str| {
        let place = place.to_string();
        move |error| FileError::Scenario { place, error }
    };
    let mut file = ScenarioFile::from_toml_str(text).map_err(at(origin))?;
    if let Some(ts) = over.ts {
        file.ts = ts;
    }
    if let Some(d) = over.duration {
        file.duration = d;
    }
    if let Some(p) = over.path {
        file.path = Some(p);
        file.start = None;
    }
    if let Some(m) = over.model {
        file.model = Some(m);
    }
    if over.without_faults {
        file.fault.clear();
    }
    file.check_timing().map_err(at(origin))?;
    // a file the scenario names: its reader's error under the scenario's name and key
    let named = |key: &'static str, value: &str| {
        let (scenario, value) = (origin.to_string(), value.to_string());
        move |error: FileError| FileError::Named { scenario, key, value, error: Box::new(error) }
    };
    let robot = load_robot(&resolve(base, &file.robot)).map_err(named("robot", &file.robot))?;
    let model = match &file.model {
        Some(m) => load_robot(&resolve(base, m)).map_err(named("model", m))?,
        None => robot.clone(),
    };
    let plant = match &file.calibration {
        Some(c) => apply_calibration_errors(&robot, c).map_err(at(&format!("{origin}: calibration")))?,
        None => robot.clone(),
    };
    let desired = match &file.path {
        Some(p) => {
            let spec = read_path(&resolve(base, p), model.home(), None, 1.0, Limits::default(), note)
                .map_err(named("path", p))?;
            Some(Plan::new(&spec, file.ts).map_err(at(p))?)
        }
        None => None,
    };
    let torques = match &file.controller {
        ControllerEntry::OpenLoop(c) => Some(read_torques(&resolve(base, &c.torques), model.n_legs())?),
        _ => None,
    };
    file.resolve(plant, model, desired, torques).map_err(at(origin))
}
