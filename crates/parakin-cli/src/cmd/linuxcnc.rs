//! `parakin linuxcnc install | config | run`: parakin inside LinuxCNC (docs/linuxcnc.md).
//!
//! - `install` builds the kinematics module `parakinkins`: parakin's static library
//!   (crates/parakin-linuxcnc, cargo profile `linuxcnc`) linked with its C half
//!   (crates/parakin-linuxcnc/module/parakinkins.c) by LinuxCNC's own Makefile.modinc, and
//!   installs it among LinuxCNC's modules.
//! - `config` writes a configuration: the INI (units mm and degrees, the axis limits that keep
//!   every drive within its limits, with the reasoning as comments), the HAL file, the robot file,
//!   the interpreter's parameter file (G28/G30 at the robot's home) and tool table, and the
//!   headless display that `run` uses.
//! - `run` starts LinuxCNC on such a configuration with the headless display, which homes, runs
//!   the program and records every servo period from a `sampler` stream (full doubles); the
//!   samples are written as a CSV.
//!
//! LinuxCNC refuses to run as root without a user to fall back to: as root, `run` gives it
//! `nobody` (RTAPI_UID) and a FIFO path that user can write (RTAPI_FIFO_PATH).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, Result, bail};
use parakin::Robot;
use parakin::direct::Status;
use parakin::kinematics::{axis_limits, conditioned_box, inverse_kinematics};

use crate::cli::{LinuxcncConfigArgs, LinuxcncInstallArgs, LinuxcncRunArgs};

/// The module's C half, its Makefile and the headless display, as shipped in the source tree.
const MODULE_C: &str = include_str!("../../../parakin-linuxcnc/module/parakinkins.c");
const MODULE_MAKEFILE: &str = include_str!("../../../parakin-linuxcnc/module/Makefile");
const HEADLESS: &str = include_str!("../../../parakin-linuxcnc/module/headless.py");

/// Drive limits when neither the flags nor the robot file give them [rad/s, rad/s^2].
const DEFAULT_DRIVE_SPEED: f64 = 6.0;
const DEFAULT_DRIVE_ACCEL: f64 = 60.0;
/// Encoder counts a turn the fault detector's threshold assumes.
const COUNTS: u64 = 65536;
/// Millimetres a metre, degrees a radian: LinuxCNC's units in these configurations.
const MM: f64 = 1000.0;
const DEG: f64 = 180.0 / std::f64::consts::PI;
/// The sampler's columns (as headless.py's CFG): t, x, y, c, the joint commands, the joint
/// feedback, the estimate, the residual, the status, the isolated joint.
const SAMPLER_CFG: &str = "ffffffffffffffffss";

fn linuxcnc_error(text: String) -> anyhow::Error {
    anyhow::Error::new(crate::Worded { kind: parakin::ErrorKind::Simulation, text })
}

/// Runs a command, its output captured; a failure is one line with the command's last words.
fn run_tool(cmd: &mut Command, what: &str) -> Result<()> {
    let out = cmd
        .output()
        .map_err(|e| linuxcnc_error(format!("{what}: cannot start {:?}: {e}", cmd.get_program())))?;
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("").trim().to_string();
        bail!(linuxcnc_error(format!("{what} failed ({}): {last}", out.status)));
    }
    Ok(())
}

/// `parakin linuxcnc install`.
pub fn install(args: &LinuxcncInstallArgs) -> Result<()> {
    let source = args.source.clone().unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../.."));
    if !source.join("crates/parakin-linuxcnc/Cargo.toml").exists() {
        bail!(linuxcnc_error(format!(
            "{}: not parakin's source tree (no crates/parakin-linuxcnc): give --source",
            source.display()
        )));
    }
    if !Path::new("/usr/share/linuxcnc/Makefile.modinc").exists() {
        bail!(linuxcnc_error(
            "LinuxCNC's build files are missing (/usr/share/linuxcnc/Makefile.modinc): install linuxcnc-uspace-dev".into()
        ));
    }
    // (CARGO_TARGET_DIR where set: a build from inside another cargo command needs its own)
    let target = std::env::var_os("CARGO_TARGET_DIR").map_or_else(|| source.join("target"), PathBuf::from);
    eprintln!(
        "linuxcnc: building parakin's static library (cargo build --profile linuxcnc -p parakin-linuxcnc)"
    );
    run_tool(
        Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
            .args(["build", "--profile", "linuxcnc", "-p", "parakin-linuxcnc"])
            .env("CARGO_TARGET_DIR", &target)
            .current_dir(&source),
        "cargo build",
    )?;
    let lib = target.join("linuxcnc/libparakin_linuxcnc.a");
    let build = tempdir("parakin-module")?;
    std::fs::write(build.join("parakinkins_shim.c"), MODULE_C)?;
    std::fs::write(build.join("Makefile"), MODULE_MAKEFILE)?;
    std::fs::copy(&lib, build.join("libparakin_linuxcnc.a"))
        .with_context(|| format!("cannot copy {}", lib.display()))?;
    eprintln!("linuxcnc: linking parakinkins.so (make -f Makefile.modinc)");
    run_tool(Command::new("make").arg("modules").current_dir(&build), "make")?;
    let modules = args.modules.clone().unwrap_or_else(|| PathBuf::from("/usr/lib/linuxcnc/modules"));
    let to = modules.join("parakinkins.so");
    std::fs::copy(build.join("parakinkins.so"), &to)
        .map_err(|e| linuxcnc_error(format!("cannot install {}: {e}", to.display())))?;
    let _ = std::fs::remove_dir_all(&build);
    eprintln!("linuxcnc: installed {}", to.display());
    Ok(())
}

fn tempdir(prefix: &str) -> Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("{prefix}-{}-{}", std::process::id(), nanos()));
    std::fs::create_dir_all(&dir)?;
    Ok(dir)
}

fn nanos() -> u128 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos())
}

/// `parakin linuxcnc config`.
pub fn config(args: &LinuxcncConfigArgs) -> Result<()> {
    let robot = crate::load_robot(&args.robot)?;
    let n = robot.n_legs();
    if n != 4 {
        bail!(
            "robot '{}' has {n} legs: these configurations are for four drives (one redundant, for the fault isolation; the recording has four joints)",
            robot.name()
        );
    }
    let (ws, wa) =
        (args.drive_speed.unwrap_or(DEFAULT_DRIVE_SPEED), args.drive_accel.unwrap_or(DEFAULT_DRIVE_ACCEL));
    for (name, v) in [
        ("--drive-speed", ws),
        ("--drive-accel", wa),
        ("--servo-period", args.servo_period),
        ("--max-condition", args.max_condition),
    ] {
        if !(v.is_finite() && v > 0.0) {
            bail!("{name} must be a positive number, got {v}");
        }
    }
    if !(args.psi_range.is_finite() && args.psi_range >= 0.0 && args.psi_range < 90.0) {
        bail!("--psi-range must be from 0 to 90 degrees, got {}", args.psi_range);
    }
    let out = &args.output;
    if out.exists() && std::fs::read_dir(out).map(|mut d| d.next().is_some()).unwrap_or(true) {
        bail!(
            "{}: exists and is not an empty folder (a configuration is written into a new one)",
            out.display()
        );
    }
    let psi = args.psi_range / DEG;
    let space = conditioned_box(&robot, psi, args.max_condition);
    if space.x.1 - space.x.0 < 1e-3 {
        bail!(
            "robot '{}': no box around its home pose keeps the condition number within {} (--max-condition)",
            robot.name(),
            args.max_condition
        );
    }
    let limits =
        axis_limits(&robot, &space, ws, wa).map_err(|e| anyhow::anyhow!("robot '{}': {e}", robot.name()))?;
    let home = robot.home();
    let home_q = inverse_kinematics(&robot, &home).context("the robot's home pose")?.q1();
    std::fs::create_dir_all(out).with_context(|| format!("cannot make {}", out.display()))?;
    let dir = std::fs::canonicalize(out)?;
    let period_ns = (args.servo_period * 1e9).round() as i64;
    let ini = ini_text(args, &robot, &dir, &space, &limits, ws, wa, &home_q, period_ns);
    std::fs::write(dir.join("parakin.ini"), ini)?;
    std::fs::write(dir.join("parakin.hal"), hal_text(n, args.sim))?;
    std::fs::write(dir.join("robot.toml"), robot.to_toml())?;
    std::fs::write(dir.join("tool.tbl"), "T1 P1 D0 Z0 ;no tool\n")?;
    // G28 (5161..) and G30 (5181..) at the robot's home: where the built-in reader sends them;
    // G54 (5221..) with program zero at the home too, as the built-in reader places a program
    let (hx, hy, hc) = (home.x * MM, home.y * MM, home.z * DEG);
    std::fs::write(
        dir.join("parakin.var"),
        format!(
            "5161\t{hx}\n5162\t{hy}\n5163\t0\n5166\t{hc}\n5181\t{hx}\n5182\t{hy}\n5183\t0\n5186\t{hc}\n5220\t1\n5221\t{hx}\n5222\t{hy}\n5223\t0\n5226\t{hc}\n"
        ),
    )?;
    std::fs::write(dir.join("headless.py"), HEADLESS)?;
    set_mode(&dir.join("headless.py"), 0o755)?;
    eprintln!(
        "linuxcnc: wrote {} (parakin.ini, parakin.hal, robot.toml, parakin.var, tool.tbl, headless.py): X {:.1}..{:.1} mm, Y {:.1}..{:.1} mm, C {:.1}..{:.1} deg; axis velocity {:.3} mm/s (C {:.3} deg/s), acceleration {:.3} mm/s^2 (C {:.3} deg/s^2) for drives within {ws} rad/s and {wa} rad/s^2",
        dir.display(),
        space.x.0 * MM,
        space.x.1 * MM,
        space.y.0 * MM,
        space.y.1 * MM,
        space.psi.0 * DEG,
        space.psi.1 * DEG,
        limits.velocity[0] * MM,
        limits.velocity[1] * DEG,
        limits.acceleration[0] * MM,
        limits.acceleration[1] * DEG
    );
    Ok(())
}

/// Sets a file's or folder's permission bits (`0o755` a script LinuxCNC starts, `0o777` a
/// folder the user LinuxCNC falls back to writes in); nothing where there are none.
#[cfg(unix)]
fn set_mode(path: &Path, mode: u32) -> Result<()> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode))?;
    Ok(())
}

#[cfg(not(unix))]
fn set_mode(_: &Path, _: u32) -> Result<()> {
    Ok(())
}

#[allow(clippy::too_many_arguments)]
fn ini_text(
    args: &LinuxcncConfigArgs,
    robot: &Robot,
    dir: &Path,
    space: &parakin::kinematics::PoseBox,
    l: &parakin::kinematics::AxisLimits,
    ws: f64,
    wa: f64,
    home_q: &[f64],
    period_ns: i64,
) -> String {
    let n = robot.n_legs();
    let mut s = String::new();
    let d = dir.display();
    let (vx, vc, ax, ac) =
        (l.velocity[0] * MM, l.velocity[1] * DEG, l.acceleration[0] * MM, l.acceleration[1] * DEG);
    let _ = write!(
        s,
        "# LinuxCNC configuration for robot '{name}', written by `parakin linuxcnc config` (docs/linuxcnc.md).
# Units: X, Y in millimetres of the robot's base frame, C (the platform's orientation psi) in
# degrees; joints 0..{last} are the drives, angular, in degrees.
#
# The axis limits. LinuxCNC's planner bounds each axis by itself and never the joints in world
# mode, so the limits below keep every drive within {ws} rad/s and {wa} rad/s^2 (--drive-speed,
# --drive-accel) anywhere in the box X {x0:.3}..{x1:.3} mm, Y {y0:.3}..{y1:.3} mm, C {c0:.3}..{c1:.3} deg
# (the largest square around home whose poses have a condition number of at most {mc}, C within
# +-{pr} deg). A drive's speed is q_i' = J1_i . (x', y', c') (eq. 23): over |x'|, |y'| <= V and
# |c'| <= V / rho (rho = {rho:.6} m, the robot's characteristic length) it is at most
# V (|J_i,x| + |J_i,y| + |J_i,c| / rho); the largest of that gain over a grid of {poses} poses of the
# box is {g:.6} rad/m (drive {gi} at ({gx:.4}, {gy:.4}) m, {gp:.3} deg). Its acceleration adds the
# velocity terms y'^T H_i y' (H_i the Hessian of q_i), at most V^2 {k:.6} rad/m^2 (drive {ki} at
# ({kx:.4}, {ky:.4}) m). So V = min(W / gain, sqrt(A / 2 / curvature)) = {vx:.6} mm/s (C {vc:.6} deg/s),
# and the axis acceleration takes what the velocity terms leave: ({wa} - V^2 {k:.6}) / gain
# = {ax:.6} mm/s^2 (C {ac:.6} deg/s^2).
[EMC]
MACHINE = parakin-{name}{sim}
VERSION = 1.1
DEBUG = 0

[DISPLAY]
# `parakin linuxcnc run` replaces this with {d}/headless.py; `axis` for a person
DISPLAY = axis
POSITION_OFFSET = RELATIVE
POSITION_FEEDBACK = ACTUAL
MAX_LINEAR_VELOCITY = {vx:.6}

[KINS]
JOINTS = {n}
# robot= the robot file; period= the servo period [ns] (the fault detector's prediction);
# counts= encoder counts a turn (its threshold)
KINEMATICS = parakinkins robot={d}/robot.toml period={period_ns} counts={COUNTS}

[TASK]
TASK = milltask
CYCLE_TIME = 0.001

[RS274NGC]
PARAMETER_FILE = {d}/parakin.var
SUBROUTINE_PATH = {d}

[EMCMOT]
EMCMOT = motmod
SERVO_PERIOD = {period_ns}

[HAL]
HALFILE = {d}/parakin.hal

[TRAJ]
# Z is no joint's (a planar robot): it is here so that programs with Z moves run; they move nothing
COORDINATES = XYZC
LINEAR_UNITS = mm
ANGULAR_UNITS = degree
DEFAULT_LINEAR_VELOCITY = {dv:.6}
MAX_LINEAR_VELOCITY = {vx:.6}
DEFAULT_LINEAR_ACCELERATION = {ax:.6}
MAX_LINEAR_ACCELERATION = {ax:.6}

[EMCIO]
EMCIO = io
CYCLE_TIME = 0.100
TOOL_TABLE = {d}/tool.tbl

[AXIS_X]
MIN_LIMIT = {x0:.6}
MAX_LIMIT = {x1:.6}
MAX_VELOCITY = {vx:.6}
MAX_ACCELERATION = {ax:.6}

[AXIS_Y]
MIN_LIMIT = {y0:.6}
MAX_LIMIT = {y1:.6}
MAX_VELOCITY = {vx:.6}
MAX_ACCELERATION = {ax:.6}

[AXIS_Z]
# no joint's: programs' Z moves are accepted and move nothing
MIN_LIMIT = -1000
MAX_LIMIT = 1000
MAX_VELOCITY = {vx:.6}
MAX_ACCELERATION = {ax:.6}

[AXIS_C]
MIN_LIMIT = {c0:.6}
MAX_LIMIT = {c1:.6}
MAX_VELOCITY = {vc:.6}
MAX_ACCELERATION = {ac:.6}
",
        name = robot.name(),
        last = n - 1,
        x0 = space.x.0 * MM,
        x1 = space.x.1 * MM,
        y0 = space.y.0 * MM,
        y1 = space.y.1 * MM,
        c0 = space.psi.0 * DEG,
        c1 = space.psi.1 * DEG,
        mc = args.max_condition,
        pr = args.psi_range,
        rho = l.rho,
        poses = l.poses,
        g = l.speed_gain.0,
        gi = l.speed_gain.2,
        gx = l.speed_gain.1.x,
        gy = l.speed_gain.1.y,
        gp = l.speed_gain.1.z * DEG,
        k = l.curvature_gain.0,
        ki = l.curvature_gain.2,
        kx = l.curvature_gain.1.x,
        ky = l.curvature_gain.1.y,
        sim = if args.sim { "-sim" } else { "" },
        dv = 0.5 * vx,
    );
    for (j, q) in home_q.iter().enumerate() {
        let h = q * DEG;
        let _ = write!(
            s,
            "
[JOINT_{j}]
# drive {drive}; HOME = its angle at the robot's home pose [deg]; the joints' own limits are wide:
# the axis limits above keep the drives within theirs
TYPE = ANGULAR
HOME = {h:.12}
HOME_OFFSET = {h:.12}
HOME_SEARCH_VEL = 0
HOME_LATCH_VEL = 0
HOME_SEQUENCE = 0
MIN_LIMIT = {lo:.6}
MAX_LIMIT = {hi:.6}
MAX_VELOCITY = {jv:.6}
MAX_ACCELERATION = {ja:.6}
# following error [deg]: wide, so that a faulty encoder shows in parakinkins' pins before the
# machine stops
FERROR = 30
MIN_FERROR = 30
",
            drive = j + 1,
            lo = h - 180.0,
            hi = h + 180.0,
            jv = 2.0 * ws * DEG,
            ja = 2.0 * wa * DEG,
        );
    }
    s
}

fn hal_text(n: usize, sim: bool) -> String {
    let mut s = String::from(
        "# HAL for parakinkins (`parakin linuxcnc config`, docs/linuxcnc.md)\n\
         loadrt [KINS]KINEMATICS\n\
         loadrt [EMCMOT]EMCMOT servo_period_nsec=[EMCMOT]SERVO_PERIOD num_joints=[KINS]JOINTS\n",
    );
    let _ = writeln!(
        s,
        "# every servo period recorded for `parakin linuxcnc run`\nloadrt sampler depth=65536 cfg={SAMPLER_CFG}"
    );
    s.push_str("addf motion-command-handler servo-thread\naddf motion-controller servo-thread\n");
    if sim {
        s.push_str("# the simulated machine: each joint's command is its feedback (parakinkins.loopback adds a fault-step)\naddf parakinkins.loopback servo-thread\n");
    }
    s.push_str("# the redundant drive's fault detection and isolation on the joints' feedback\naddf parakinkins.fdi servo-thread\naddf sampler.0 servo-thread\n");
    for j in 0..n {
        if sim {
            let _ = writeln!(s, "net j{j}-motor-cmd joint.{j}.motor-pos-cmd => parakinkins.cmd-{j}");
            let _ = writeln!(s, "net j{j}-motor-fb parakinkins.sim-fb-{j} => joint.{j}.motor-pos-fb");
        } else {
            let _ = writeln!(
                s,
                "# joint {j}: connect joint.{j}.motor-pos-cmd to drive {} and its encoder to joint.{j}.motor-pos-fb",
                j + 1
            );
        }
        let _ = writeln!(s, "net j{j}-fb joint.{j}.pos-fb => parakinkins.fb-{j}");
    }
    s.push_str(
        "# a machine: stop on parakinkins.fault, or carry on with three good encoders (docs/linuxcnc.md)\n\
         net estop-out iocontrol.0.user-enable-out => iocontrol.0.emc-enable-in\n\
         net tool-change iocontrol.0.tool-change => iocontrol.0.tool-changed\n\
         net tool-prep iocontrol.0.tool-prepare => iocontrol.0.tool-prepared\n\
         net rec-t parakinkins.time => sampler.0.pin.0\n\
         net rec-x axis.x.pos-cmd => sampler.0.pin.1\n\
         net rec-y axis.y.pos-cmd => sampler.0.pin.2\n\
         net rec-c axis.c.pos-cmd => sampler.0.pin.3\n",
    );
    for j in 0..4.min(n) {
        let _ = writeln!(s, "net rec-q{j} joint.{j}.pos-cmd => sampler.0.pin.{}", 4 + j);
        let _ = writeln!(s, "net j{j}-fb => sampler.0.pin.{}", 8 + j);
    }
    s.push_str(
        "net rec-xe parakinkins.x-est => sampler.0.pin.12\n\
         net rec-ye parakinkins.y-est => sampler.0.pin.13\n\
         net rec-pe parakinkins.psi-est => sampler.0.pin.14\n\
         net rec-r parakinkins.residual => sampler.0.pin.15\n\
         net rec-s parakinkins.status => sampler.0.pin.16\n\
         net rec-i parakinkins.isolated-joint => sampler.0.pin.17\n",
    );
    s
}

/// `--fault JOINT:STEP_RAD@T_S` checked: (joint from 1, step [rad], time [s]).
fn parse_fault(text: &str, joints: usize) -> Result<(usize, f64, f64)> {
    let bad = || {
        anyhow::anyhow!("--fault {text}: give JOINT:STEP_RAD@T_S, e.g. 2:0.05@1.0 (joint from 1 to {joints})")
    };
    let (joint, rest) = text.split_once(':').ok_or_else(bad)?;
    let (step, at) = rest.split_once('@').ok_or_else(bad)?;
    let joint: usize = joint.trim().parse().map_err(|_| bad())?;
    let step: f64 = step.trim().parse().map_err(|_| bad())?;
    let at: f64 = at.trim().parse().map_err(|_| bad())?;
    if joint == 0 || joint > joints || !step.is_finite() || !(at.is_finite() && at >= 0.0) {
        return Err(bad());
    }
    Ok((joint, step, at))
}

/// `parakin linuxcnc run`.
pub fn run(args: &LinuxcncRunArgs) -> Result<()> {
    let dir = std::fs::canonicalize(&args.config)
        .map_err(|e| linuxcnc_error(format!("--config {}: {e}", args.config.display())))?;
    let ini_path = dir.join("parakin.ini");
    let ini = std::fs::read_to_string(&ini_path).map_err(|e| {
        linuxcnc_error(format!(
            "{}: {e} (write one with `parakin linuxcnc config --sim`)",
            ini_path.display()
        ))
    })?;
    if !ini.contains("addf parakinkins.loopback")
        && !std::fs::read_to_string(dir.join("parakin.hal"))
            .unwrap_or_default()
            .contains("addf parakinkins.loopback")
    {
        bail!(linuxcnc_error(format!(
            "{}: not a --sim configuration (`run` drives the simulated machine)",
            dir.display()
        )));
    }
    let robot = crate::load_robot(dir.join("robot.toml").to_str().unwrap_or_default())?;
    let n = robot.n_legs();
    let program = std::fs::canonicalize(&args.program)
        .map_err(|e| linuxcnc_error(format!("--program {}: {e}", args.program.display())))?;
    let fault = args.fault.as_deref().map(|f| parse_fault(f, n)).transpose()?;
    if !(args.timeout.is_finite() && args.timeout > 0.0) {
        bail!("--timeout must be a positive number of seconds, got {}", args.timeout);
    }
    if Command::new("linuxcnc").arg("-h").output().is_err() {
        bail!(linuxcnc_error(
            "LinuxCNC is not installed (no `linuxcnc` on the PATH): apt-get install linuxcnc-uspace".into()
        ));
    }
    // the same configuration with the headless display
    let work = tempdir("parakin-linuxcnc-run")?;
    let run_ini = dir.join(format!(".parakin-run-{}.ini", std::process::id()));
    let text: String = ini
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("DISPLAY =") {
                format!("DISPLAY = {}/headless.py", dir.display())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&run_ini, text + "\n")?;
    let (record, result) = (work.join("record.csv"), work.join("result.txt"));
    let mut cmd = Command::new("linuxcnc");
    cmd.arg(&run_ini)
        .env("PARAKIN_PROGRAM", &program)
        .env("PARAKIN_RECORD", &record)
        .env("PARAKIN_RESULT", &result)
        .env("PARAKIN_TIMEOUT", format!("{}", args.timeout))
        .current_dir(&dir);
    if let Some((j, step, at)) = fault {
        cmd.env("PARAKIN_FAULT", format!("{j}:{}@{at}", step * DEG));
    }
    // SAFETY: getuid has no preconditions.
    #[allow(unsafe_code)]
    let root = unsafe { libc::getuid() } == 0;
    if root {
        // LinuxCNC refuses root without a user to fall back to, and a FIFO that user can write
        let nobody = Command::new("id")
            .args(["-u", "nobody"])
            .output()
            .ok()
            .and_then(|o| String::from_utf8(o.stdout).ok());
        let uid =
            nobody.map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).unwrap_or_else(|| "65534".into());
        cmd.env("RTAPI_UID", uid).env("RTAPI_FIFO_PATH", work.join("rtapi_fifo"));
        set_mode(&work, 0o777)?;
    }
    let out = cmd.output().map_err(|e| linuxcnc_error(format!("cannot start linuxcnc: {e}")));
    let _ = std::fs::remove_file(&run_ini);
    let out = out?;
    let said = std::fs::read_to_string(&result).unwrap_or_default();
    if said.trim() != "ok" {
        let log = String::from_utf8_lossy(&out.stderr).to_string() + &String::from_utf8_lossy(&out.stdout);
        let why = if said.trim().is_empty() {
            log.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no reason given").trim().to_string()
        } else {
            said.trim().to_string()
        };
        let _ = std::fs::remove_dir_all(&work);
        bail!(linuxcnc_error(format!("{}: {why}", program.display())));
    }
    let raw = std::fs::read_to_string(&record).context("the run's samples")?;
    let _ = std::fs::remove_dir_all(&work);
    let rows = write_samples(&args.output, &raw, n)?;
    eprintln!(
        "linuxcnc: ran {} on {} headless: {rows} servo periods written to {}",
        program.display(),
        dir.display(),
        args.output.display()
    );
    Ok(())
}

/// The samples CSV from the sampler's lines: the periods from the first where the machine is
/// homed (the axis commands leave 0) to the end, in parakin's units but for LinuxCNC's axis
/// commands (mm, deg).
fn write_samples(path: &Path, raw: &str, n: usize) -> Result<u64> {
    let mut rows = Vec::new();
    for (k, line) in raw.lines().enumerate() {
        let v: Vec<f64> =
            line.split(',').map(|x| x.trim().parse::<f64>()).collect::<std::result::Result<_, _>>().map_err(
                |_| {
                    linuxcnc_error(format!(
                        "the recording's line {}: not {} numbers: {line}",
                        k + 1,
                        SAMPLER_CFG.len()
                    ))
                },
            )?;
        if v.len() != SAMPLER_CFG.len() {
            bail!(linuxcnc_error(format!(
                "the recording's line {} has {} values, not {}",
                k + 1,
                v.len(),
                SAMPLER_CFG.len()
            )));
        }
        rows.push(v);
    }
    let first = rows.iter().position(|r| r[1] != 0.0 || r[2] != 0.0).unwrap_or(rows.len());
    let mut count = 0;
    crate::output::write_atomic(path, |w| {
        let mut h = String::from("t,x,y,c");
        for i in 1..=n {
            let _ = write!(h, ",q{i}");
        }
        h.push_str(",x_est,y_est,psi_est,residual,status");
        for i in 1..=n {
            let _ = write!(h, ",q{i}_fb");
        }
        writeln!(w, "{h}")?;
        let t0 = rows.get(first).map_or(0.0, |r| r[0]);
        for r in &rows[first..] {
            let status =
                Status::from_code(r[16] as u32).map_or_else(|| format!("code:{}", r[16]), |s| s.to_string());
            let mut line = format!("{},{},{},{}", r[0] - t0, r[1], r[2], r[3]);
            for q in &r[4..4 + n.min(4)] {
                let _ = write!(line, ",{}", q / DEG);
            }
            let _ = write!(line, ",{},{},{},{},{status}", r[12] / MM, r[13] / MM, r[14] / DEG, r[15] / DEG);
            for q in &r[8..8 + n.min(4)] {
                let _ = write!(line, ",{}", q / DEG);
            }
            writeln!(w, "{line}")?;
            count += 1;
        }
        Ok(())
    })?;
    Ok(count)
}
