//! Argument definitions (clap derive), README.md.

use std::path::PathBuf;

use clap::builder::TypedValueParser as _;
use clap::{Args, Parser, Subcommand};
use parakin::direct::Method;

#[allow(clippy::wildcard_imports)]
use crate::help::*;

/// Kinematics and direct kinematics for the path control of planar redundant parallel robots.
#[derive(Debug, Parser)]
#[command(
    name = "parakin",
    version,
    about,
    long_about = None,
    after_help = "Exit codes: 0 done; 1 a value or flag the command refused; 2 usage (an unknown flag, a \
                  missing argument); 3 a file that cannot be read or written, or is not in its format; 4 a \
                  robot that is not valid; 5 a pose out of reach or singular; 6 a path or G-code program \
                  that cannot be planned, placed or followed by the robot; 7 a simulation that cannot \
                  run; 8 a calibration that cannot be done; 130, 143, 129 interrupted, terminated, hung up (128 + the signal). Errors are one line on stderr, `parakin: error: ...`."
)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// The main job: the paper's scenario end to end, built in.
    #[command(after_help = RUN_HELP)]
    Run(RunArgs),
    /// Robot files: print a built-in robot or a validated file, or export it for MuJoCo.
    Robot {
        /// What to do with the robot.
        #[command(subcommand)]
        action: RobotAction,
    },
    /// Inverse kinematics: a poses CSV to a joints CSV (eq. 22, eq. 23).
    #[command(after_help = IK_HELP)]
    Ik(IkArgs),
    /// Direct kinematics: a joints CSV to a poses CSV (Newton, feedforward or feedback).
    #[command(after_help = fk_help())]
    Fk(FkArgs),
    /// Plan a path (path file or G-code) into a trajectory sampled at Ts (eqs. 4–15).
    #[command(after_help = PLAN_HELP)]
    Plan(PlanArgs),
    /// Simulate path control: planner, controller, dynamics, sensors and estimators (docs/scenario.md).
    #[command(after_help = SIMULATE_HELP)]
    Simulate(SimulateArgs),
    /// Draw the reachable region, a conditioning heat map and the orientation range over the plane.
    #[command(after_help = WORKSPACE_HELP)]
    Workspace(WorkspaceArgs),
    /// Run the control and estimation step on a periodic real-time timer against the simulated plant.
    #[command(after_help = RT_HELP)]
    Rt(RtArgs),
    /// Time the real-time operations: medians and worst cases (beside a generic peer solver and the C interface in a build with `--features peers`: `cargo run --release --features peers -- bench`).
    #[command(after_help = BENCH_HELP)]
    Bench(BenchArgs),
    /// Self-calibration: identify the geometry (and the encoder offsets) from logged drive angles alone.
    #[command(after_help = CALIBRATE_HELP)]
    Calibrate(CalibrateArgs),
    /// parakin inside LinuxCNC: build and install the kinematics module, write a configuration, run a program headless (docs/linuxcnc.md).
    Linuxcnc {
        /// What to do.
        #[command(subcommand)]
        action: LinuxcncAction,
    },
}

/// `parakin linuxcnc ...`
#[derive(Debug, Subcommand)]
pub enum LinuxcncAction {
    /// Build the kinematics module `parakinkins` (parakin's static library and its C half) and install it where LinuxCNC finds its modules.
    #[command(after_help = LINUXCNC_INSTALL_HELP)]
    Install(LinuxcncInstallArgs),
    /// Write a LinuxCNC configuration for a robot: INI, HAL, the robot file, and with --sim a loopback of commands to feedback.
    #[command(after_help = LINUXCNC_CONFIG_HELP)]
    Config(LinuxcncConfigArgs),
    /// Run a G-code program through LinuxCNC headless on a --sim configuration and record every servo period.
    #[command(after_help = LINUXCNC_RUN_HELP)]
    Run(LinuxcncRunArgs),
}

/// `parakin linuxcnc install`
#[derive(Debug, Args)]
pub struct LinuxcncInstallArgs {
    /// The parakin source tree (its Cargo workspace) to build the static library from [default: the one this binary was built from].
    #[arg(long)]
    pub source: Option<PathBuf>,
    /// Where LinuxCNC's modules are [default: Makefile.modinc's, /usr/lib/linuxcnc/modules].
    #[arg(long)]
    pub modules: Option<PathBuf>,
}

/// `parakin linuxcnc config`
#[derive(Debug, Args)]
pub struct LinuxcncConfigArgs {
    /// A built-in robot name or a robot file.
    #[arg(long)]
    pub robot: String,
    /// The configuration's folder (made; an existing one is refused unless empty).
    #[arg(long)]
    pub output: PathBuf,
    /// A simulated machine: the joints' commands looped back as their feedback, with a fault injection on one joint.
    #[arg(long)]
    pub sim: bool,
    /// Every drive's speed limit [rad/s]: the axis velocities are chosen so that no drive exceeds it anywhere in the workspace [default: 6].
    #[arg(long, allow_hyphen_values = true)]
    pub drive_speed: Option<f64>,
    /// Every drive's acceleration limit [rad/s^2] [default: 60].
    #[arg(long, allow_hyphen_values = true)]
    pub drive_accel: Option<f64>,
    /// Servo period [s].
    #[arg(long, default_value_t = 0.001, allow_hyphen_values = true)]
    pub servo_period: f64,
    /// The C axis (orientation) range is +-this [deg].
    #[arg(long, default_value_t = 15.0, allow_hyphen_values = true)]
    pub psi_range: f64,
    /// The X/Y range is the largest square around home where every pose's condition number is at most this (near a singularity the drives' accelerations grow fast, and the axis limits with them shrink).
    #[arg(long, default_value_t = 5.0, allow_hyphen_values = true)]
    pub max_condition: f64,
}

/// `parakin linuxcnc run`
#[derive(Debug, Args)]
pub struct LinuxcncRunArgs {
    /// A configuration written by `parakin linuxcnc config --sim`.
    #[arg(long)]
    pub config: PathBuf,
    /// The G-code program (millimetres of the robot's base frame, C in degrees).
    #[arg(long)]
    pub program: PathBuf,
    /// The samples CSV: t,x,y,c,q1..qN,x_est,y_est,psi_est,residual,status, then q1_fb..qN_fb.
    #[arg(long)]
    pub output: PathBuf,
    /// A step on one joint's feedback, JOINT:STEP_RAD@T_S (JOINT from 1, T_S seconds after the program starts).
    #[arg(long)]
    pub fault: Option<String>,
    /// Seconds the program may take.
    #[arg(long, default_value_t = 600.0, allow_hyphen_values = true)]
    pub timeout: f64,
}

/// `parakin robot ...`
#[derive(Debug, Subcommand)]
pub enum RobotAction {
    /// Print a robot as a robot file (docs/formats.md#robot-file).
    #[command(after_help = ROBOT_SHOW_HELP)]
    Show {
        /// A built-in name (paper, paper3, ring3..ring8) or a robot file.
        robot: String,
    },
    /// Write the robot as a model for another simulator, on stdout.
    #[command(after_help = ROBOT_EXPORT_HELP)]
    Export {
        /// The format: mjcf (MuJoCo's XML).
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// A built-in name (paper, paper3, ring3..ring8) or a robot file.
        robot: String,
    },
}

/// A format of `parakin robot export`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ExportFormat {
    // MuJoCo's MJCF XML (a plain comment: a variant's doc would switch `--help` to clap's long
    // layout, unlike every other command's)
    Mjcf,
}

/// `parakin run`
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Output folder.
    #[arg(long, default_value = "parakin-out")]
    pub output: PathBuf,
}

/// `parakin ik`
#[derive(Debug, Args)]
pub struct IkArgs {
    /// A built-in robot name or a robot file.
    #[arg(long)]
    pub robot: String,
    /// Poses CSV: t,x,y,psi [,vx,vy,omega [,ax,ay,alpha]] (a trajectory CSV works).
    #[arg(long)]
    pub input: PathBuf,
    /// Joints CSV to write: t,q1..qn [,dq1..dqn [,ddq1..ddqn]]; `*.npy`: the same columns as a NumPy record array.
    #[arg(long)]
    pub output: PathBuf,
}

/// `parakin calibrate`
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The nominal robot: a built-in name or a robot file. Its dynamics keys are copied.
    #[arg(long)]
    pub robot: String,
    /// Joints CSV of measured drive angles (t,q1..qn as the encoders read them); give it several times to pool recordings.
    #[arg(long)]
    pub input: Vec<PathBuf>,
    /// The calibrated robot file to write (with --suggest-path: the path file).
    #[arg(long)]
    pub output: PathBuf,
    /// Also write the report as JSON: residuals before and after, each parameter with its standard deviation, the conditioning.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Write a path file that excites every identifiable parameter instead of calibrating.
    #[arg(long, conflicts_with_all = ["input", "report"])]
    pub suggest_path: bool,
    /// Refuse when a combination of parameters is known worse than this (one standard deviation, m or rad).
    #[arg(long, default_value_t = 1e-3, allow_hyphen_values = true)]
    pub max_std: f64,
}

/// Comma-separated numbers, or `None` if any is not a number.
fn numbers(text: &str) -> Option<Vec<f64>> {
    text.split(',').map(|s| s.trim().parse::<f64>().ok()).collect()
}

/// `--start x,y,psi`: the pose and the text it was given as (for messages).
#[derive(Debug, Clone, PartialEq)]
pub struct StartPose {
    /// The pose.
    pub pose: parakin::Pose,
    /// As the user wrote it.
    pub text: String,
}

/// `--start x,y,psi`: three finite numbers.
pub fn start_pose(text: &str) -> Result<StartPose, String> {
    let v = numbers(text).ok_or_else(|| format!("--start '{text}' is not three numbers x,y,psi"))?;
    if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
        return Err(format!("--start '{text}' is not three finite numbers x,y,psi"));
    }
    Ok(StartPose { pose: parakin::Pose::new(v[0], v[1], v[2]), text: text.to_string() })
}

/// `--origin x,y`: two finite numbers.
pub fn origin_point(text: &str) -> Result<nalgebra::Vector2<f64>, String> {
    let v = numbers(text).ok_or_else(|| format!("--origin '{text}' is not two numbers x,y"))?;
    if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
        return Err(format!("--origin '{text}' is not two numbers x,y"));
    }
    Ok(nalgebra::Vector2::new(v[0], v[1]))
}

/// `--gain k` or `--gain k1,..,kn` \[1/s\]: one number (K = k I) or one per drive (the count is
/// checked against the robot when it is known).
#[derive(Debug, Clone, PartialEq)]
pub struct GainList(pub Vec<f64>);

/// Parses [`GainList`].
pub fn gain_list(text: &str) -> Result<GainList, String> {
    numbers(text)
        .map(GainList)
        .ok_or_else(|| format!("--gain '{text}' is not a number or a comma-separated list"))
}

/// `--method`: the library's registry of direct-kinematics methods (their descriptions are listed
/// after the options, [`fk_help`], so that `fk --help` keeps the layout of every other command).
pub fn method_parser() -> impl clap::builder::TypedValueParser<Value = Method> {
    clap::builder::PossibleValuesParser::new(Method::ALL.map(|m| clap::builder::PossibleValue::new(m.name())))
        .try_map(|s| s.parse::<Method>())
}

/// `parakin fk`
#[derive(Debug, Args)]
pub struct FkArgs {
    /// A built-in robot name or a robot file.
    #[arg(long)]
    pub robot: String,
    /// Joints CSV: t,q1..qn [,dq1..dqn [,ddq1..ddqn]].
    #[arg(long)]
    pub input: PathBuf,
    /// Poses CSV to write: t,x,y,psi [,vx,vy,omega [,ax,ay,alpha]],status,condition; `*.npy`: the same columns as a NumPy record array.
    #[arg(long)]
    pub output: PathBuf,
    /// Direct-kinematics method.
    #[arg(long, value_parser = method_parser(), default_value = "newton")]
    pub method: Method,
    /// Feedback gain K [1/s]: one number (K = k I) or n comma-separated numbers [default: 10].
    #[arg(long, allow_hyphen_values = true, value_parser = gain_list)]
    pub gain: Option<GainList>,
    /// Sampling period Ts [s] (default: the smallest step of the input's t column; a longer step is a gap of whole periods, flagged `gap:N`).
    #[arg(long, allow_hyphen_values = true)]
    pub ts: Option<f64>,
    /// Desired trajectory CSV (t,x,y,psi,...) for the feedforward estimator, sampled as the input.
    #[arg(long)]
    pub desired: Option<PathBuf>,
    /// Start pose x,y,psi [m, m, rad] (default: the robot's home; feedforward: the first desired pose).
    #[arg(long, allow_hyphen_values = true, value_parser = start_pose)]
    pub start: Option<StartPose>,
    /// newton, newton-x: stop when |dZ| <= epsilon [m, rad] [default: 1e-12].
    #[arg(long, allow_hyphen_values = true)]
    pub epsilon: Option<f64>,
    /// newton, newton-x: most steps per sample [default: 50].
    #[arg(long, value_name = "N")]
    pub max_iterations: Option<u32>,
    /// feedback: remove the one-sample lead of eq. (35) (compare with the previous sample).
    #[arg(long)]
    pub compensate_lead: bool,
    /// feedforward, feedback: a drive moving more than this between samples is flagged as a jump and not used [rad] [default: 1].
    #[arg(long, allow_hyphen_values = true, value_name = "RAD")]
    pub max_drive_step: Option<f64>,
    /// Condition number of J1 above which a sample's status says `near-singular` (see `condition`).
    #[arg(long, default_value_t = 1000.0, allow_hyphen_values = true)]
    pub max_condition: f64,
    /// newton-fdi: encoder counts per revolution (its threshold's resolution term; 0: ideal) [default: 65536].
    #[arg(long)]
    pub counts: Option<u64>,
    /// newton-fdi: calibration tolerance [m] (its threshold's calibration term) [default: 0.0005].
    #[arg(long, allow_hyphen_values = true, value_name = "METRES")]
    pub calibration_tolerance: Option<f64>,
}

/// `parakin plan`
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Robot to check the trajectory against (reach, conditioning, drive speeds); a built-in name or a file.
    #[arg(long)]
    pub robot: Option<String>,
    /// Path file (docs/planning.md#the-path-file), G-code (*.ngc, *.gcode, *.nc, *.tap), or `demo` (the paper's Fig. 7 path).
    #[arg(long)]
    pub path: String,
    /// Sampling period Ts [s].
    #[arg(long, allow_hyphen_values = true)]
    pub ts: f64,
    /// Trajectory CSV to write: t,x,y,psi,vx,vy,omega,ax,ay,alpha,segment,line,motion (with --dynamics then tau1..tauN); `*.npy`: the same columns as a NumPy record array.
    #[arg(long)]
    pub output: PathBuf,
    /// G-code: robot-frame position of program (0, 0), as x,y [m, m] (default: the robot's home, or 0.5,0.5).
    #[arg(long, allow_hyphen_values = true, value_parser = origin_point)]
    pub origin: Option<nalgebra::Vector2<f64>>,
    /// G-code: multiply program lengths by this before placing them at --origin (F is not scaled).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub scale: f64,
    /// Largest allowed condition number of the scaled J1 along the path.
    #[arg(long, default_value_t = parakin::checks::RobotCheck::default().max_condition, allow_hyphen_values = true)]
    pub max_condition: f64,
    /// Stop where the curvature jumps, removing the jumps of the normal acceleration (costs time).
    #[arg(long)]
    pub stop_at_curvature_jumps: bool,
    /// Refuse a trajectory of more samples than this, counted from its duration before anything
    /// is sampled (a tiny --ts, a long dwell or `speed = 1e-9` would otherwise fill the disk):
    /// the default is about 600 MB of CSV, 5.5 h at Ts = 2 ms; a longer job asks for more.
    #[arg(long, default_value_t = parakin::trajectory::SAMPLE_BUDGET)]
    pub max_samples: u64,
    /// Path speed limit [m/s] (G-code's G0 moves at it): overrides a path file's `[limits]`;
    /// G-code's default 0.2.
    #[arg(long, allow_hyphen_values = true)]
    pub speed: Option<f64>,
    /// Tangential and centripetal acceleration limit [m/s^2]: overrides a path file's; G-code's
    /// default 2.
    #[arg(long, allow_hyphen_values = true)]
    pub accel: Option<f64>,
    /// Angular speed limit [rad/s]: overrides a path file's; G-code's default 2.
    #[arg(long, allow_hyphen_values = true)]
    pub omega: Option<f64>,
    /// Angular acceleration limit [rad/s^2]: overrides a path file's; G-code's default 10.
    #[arg(long, allow_hyphen_values = true)]
    pub alpha: Option<f64>,
    /// Corner tolerance [m]: how far the path may leave a corner so as not to stop there (a
    /// curvature-continuous blend); 0 = exact stop at every corner. Overrides a path file's.
    #[arg(long, allow_hyphen_values = true)]
    pub tolerance: Option<f64>,
    /// Cap on every drive speed |dq_i/dt| [rad/s] (needs --robot); 0 = none. Overrides a path file's.
    #[arg(long, allow_hyphen_values = true)]
    pub drive_speed: Option<f64>,
    /// Cap on every drive acceleration |d2q_i/dt2| [rad/s^2] (needs --robot); 0 = none. Overrides a
    /// path file's.
    #[arg(long, allow_hyphen_values = true)]
    pub drive_accel: Option<f64>,
    /// Cap on the platform's jerk |da/dt| in the plane [m/s^3], from speed and curvature changes
    /// alike; 0 = none. Overrides a path file's.
    #[arg(long, allow_hyphen_values = true)]
    pub jerk: Option<f64>,
    /// Keep every drive's torque within the robot file's `torque_limit` (needs --robot): the
    /// torques of the dynamics model split optimally among the drives (the redundant one
    /// included), written as the columns tau1..tauN [N m].
    #[arg(long)]
    pub dynamics: bool,
    /// With --dynamics, a backlash-free preload [N m]: every drive keeps |tau_i| >= this with a
    /// sign that never changes, stops included; 0 = none. Overrides a path file's `torque_min`.
    #[arg(long, allow_hyphen_values = true)]
    pub torque_min: Option<f64>,
    /// Who reads a G-code program: parakin's own reader, or LinuxCNC's interpreter (the whole
    /// RS274/NGC dialect: O-words, parameters, expressions, canned cycles; needs LinuxCNC, docs/linuxcnc.md).
    #[arg(long, value_enum, default_value_t = Interpreter::Builtin)]
    pub interpreter: Interpreter,
}

/// `plan --interpreter`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Interpreter {
    // parakin's reader (docs/gcode.md); plain comments, as on `ExportFormat`
    Builtin,
    // LinuxCNC's interpreter, through its Python module `gcode`
    Rs274,
}

/// `parakin simulate`
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Scenario file (see docs/scenario.md); or give it as --scenario.
    #[arg(value_name = "SCENARIO", required_unless_present = "scenario_flag")]
    pub scenario: Option<PathBuf>,
    /// Scenario file, as a flag (as the other commands take their inputs).
    #[arg(long = "scenario", id = "scenario_flag", value_name = "SCENARIO", conflicts_with = "scenario")]
    pub scenario_flag: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "parakin-out")]
    pub output: PathBuf,
}

/// `parakin workspace`
#[derive(Debug, Args)]
pub struct WorkspaceArgs {
    /// A built-in robot name or a robot file.
    #[arg(long)]
    pub robot: String,
    /// Orientation of the conditioning map [rad].
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub psi: f64,
    /// A path (file, G-code or `demo`) to draw on top.
    #[arg(long)]
    pub path: Option<String>,
    /// G-code: robot-frame position of program (0, 0), as x,y [m, m] (default: the robot's home).
    #[arg(long, allow_hyphen_values = true, value_parser = origin_point)]
    pub origin: Option<nalgebra::Vector2<f64>>,
    /// G-code: multiply program lengths by this before placing them at --origin.
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub scale: f64,
    /// The map: SVG, or PNG for `*.png`.
    #[arg(long)]
    pub output: PathBuf,
    /// Grid points per side (2 to 2000; an SVG map at most 400: a PNG draws finer ones). Above 500
    /// a drawn cell is a block of grid points, the worst of them (a thin singular curve shows).
    #[arg(long, default_value_t = 100)]
    pub resolution: usize,
    /// Orientations sampled for the orientation range: psi = -pi + k·2pi/N, k = 0..N, over the
    /// whole turn [-pi, pi). A point's range is the measure of those it reaches with a condition
    /// number at most --max-condition (count × 2pi/N, in degrees on the map), not one interval.
    #[arg(long, default_value_t = 72)]
    pub psi_samples: usize,
    /// Condition numbers above this count as singular in the orientation range (and top the scale).
    #[arg(long, default_value_t = 100.0, allow_hyphen_values = true)]
    pub max_condition: f64,
}

/// `parakin rt`
#[derive(Debug, Args)]
pub struct RtArgs {
    /// Scenario file (see docs/scenario.md); or give it as --scenario.
    #[arg(value_name = "SCENARIO", required_unless_present = "scenario_flag")]
    pub scenario: Option<PathBuf>,
    /// Scenario file, as a flag (as the other commands take their inputs).
    #[arg(long = "scenario", id = "scenario_flag", value_name = "SCENARIO", conflicts_with = "scenario")]
    pub scenario_flag: Option<PathBuf>,
    /// Period [s] (default: the scenario's ts).
    #[arg(long, allow_hyphen_values = true)]
    pub period: Option<f64>,
    /// Duration [s] (default: the scenario's).
    #[arg(long, allow_hyphen_values = true)]
    pub duration: Option<f64>,
    /// Ask for SCHED_FIFO with this priority (1–99).
    #[arg(long)]
    pub priority: Option<i32>,
    /// Pin the loop to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Sleep until this many microseconds before each deadline, then spin (0: sleep only).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub spin: f64,
    /// Print one JSON object (the report and the run's summary).
    #[arg(long)]
    pub json: bool,
}

/// `parakin bench`
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print one JSON object (README.md) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Scale the number of timed calls (1.0 is a few seconds in all).
    #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
    pub scale: f64,
    /// Also time this many consecutive feedback steps one by one for the worst case (e.g. 10000000).
    #[arg(long, default_value_t = 0)]
    pub worst_of: u64,
}

impl SimulateArgs {
    /// The scenario file, given either way.
    #[must_use]
    pub fn scenario(&self) -> &std::path::Path {
        self.scenario.as_deref().or(self.scenario_flag.as_deref()).unwrap_or(std::path::Path::new(""))
    }
}

impl RtArgs {
    /// The scenario file, given either way.
    #[must_use]
    pub fn scenario(&self) -> &std::path::Path {
        self.scenario.as_deref().or(self.scenario_flag.as_deref()).unwrap_or(std::path::Path::new(""))
    }
}
