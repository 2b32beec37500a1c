//! `parakin plan`: a path file or G-code program -> trajectory CSV, planned and written as a stream
//! (memory does not grow with the length), with a summary on stderr: length, duration, samples,
//! peak speeds and accelerations, corners blended and stopped at, the largest deviation from the
//! programmed path, the jumps of the normal acceleration, the jerk, and (with `--robot`) the worst
//! conditioning and the drive speeds.

use std::sync::Arc;

use anyhow::{Context, Result, bail};
use parakin::math::Vector2;
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::{
    Limits, PathSpec, PlanOptions, PlanStream, PlanSummary, RobotCheck, RobotChecker, TrajectorySample,
    demo_path,
};
use parakin::{Pose, Robot};

use super::num;
use crate::cli::PlanArgs;
use crate::output::write_atomic;

fn is_gcode(path: &str) -> bool {
    let lower = path.to_ascii_lowercase();
    [".ngc", ".gcode", ".nc"].iter().any(|e| lower.ends_with(e))
}

/// Reads a path: `demo`, G-code (placed at `origin`, default the home position, with `limits`),
/// or a path file. G-code warnings go to stderr.
pub fn read_path(path: &str, home: Pose, origin: Option<Vector2<f64>>, limits: Limits) -> Result<PathSpec> {
    if path == "demo" {
        return Ok(demo_path());
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {path}"))?;
    if is_gcode(path) {
        let origin = origin.unwrap_or(home.xy());
        let options = GcodeOptions {
            origin,
            start: Pose::new(origin.x, origin.y, home.z),
            limits,
            stop_at_curvature_jumps: false,
        };
        let program = parse(&text, &options).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
        for w in &program.warnings {
            eprintln!("parakin: warning: {path}: {w}");
        }
        Ok(program.path)
    } else {
        PathSpec::from_toml_str(&text).map_err(|e| anyhow::anyhow!("{path}: {e}"))
    }
}

/// Reads the path of `parakin plan`, with the command line's limits applied.
pub fn load_path(args: &PlanArgs, robot: Option<&Robot>) -> Result<PathSpec> {
    let home = robot.map_or(Pose::new(0.5, 0.5, 0.0), Robot::home);
    let origin = match &args.origin {
        Some(o) => {
            let v: Vec<f64> = o.split(',').filter_map(|s| s.trim().parse().ok()).collect();
            if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
                bail!("--origin '{o}' is not two numbers x,y");
            }
            Some(Vector2::new(v[0], v[1]))
        }
        None => None,
    };
    let limits = Limits {
        speed: args.speed,
        accel: args.accel,
        omega: args.omega,
        alpha: args.alpha,
        ..Limits::default()
    };
    let mut spec = read_path(&args.path, home, origin, limits)?;
    spec.stop_at_curvature_jumps |= args.stop_at_curvature_jumps;
    if let Some(t) = args.tolerance {
        spec.limits.tolerance = t;
    }
    if let Some(v) = args.drive_speed {
        spec.limits.drive_speed = v;
    }
    if let Some(v) = args.drive_accel {
        spec.limits.drive_accel = v;
    }
    spec.limits.validate().map_err(|e| anyhow::anyhow!("{}: {e}", args.path))?;
    if spec.limits.has_drive_limits() && robot.is_none() {
        bail!("{}: drive limits (--drive-speed, --drive-accel or the path file's) need --robot", args.path);
    }
    Ok(spec)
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

fn options(spec: &PathSpec, ts: f64, robot: Option<&Robot>) -> PlanOptions {
    PlanOptions {
        robot: robot.map(|r| Arc::new(r.clone())),
        listed_jumps: parakin::trajectory::planner::LISTED_JUMPS,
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
    let spec = load_path(args, robot.as_ref())?;
    let opts = options(&spec, args.ts, robot.as_ref());
    let mut checker = robot
        .as_ref()
        .map(|r| RobotChecker::new(r, args.ts, RobotCheck { max_condition: args.max_condition }));
    let mut peaks = Peaks::default();
    let mut count: u64 = 0;
    let mut summary = PlanSummary::default();
    let path_name = args.path.clone();
    write_atomic(&args.output, |w| {
        let mut stream = PlanStream::new(spec.segments.iter().cloned().map(Ok), opts.clone())
            .map_err(|e| anyhow::anyhow!("{path_name}: {e}"))?;
        writeln!(w, "{}", HEADER.join(","))?;
        for s in stream.by_ref() {
            let s = s.map_err(|e| anyhow::anyhow!("{path_name}: {e}"))?;
            if let (Some(c), Some(r)) = (checker.as_mut(), robot.as_ref()) {
                c.check(&s).map_err(|e| anyhow::anyhow!("{path_name} on robot '{}': {e}", r.name()))?;
            }
            peaks.add(&s);
            count += 1;
            write!(w, "{}", num(s.t))?;
            for v in s.pose.iter().chain(s.velocity.iter()).chain(s.acceleration.iter()) {
                write!(w, ",{}", num(*v))?;
            }
            writeln!(w, ",{},{},{}", s.segment, s.line, s.motion)?;
        }
        summary = stream.summary().clone();
        Ok(())
    })?;
    report(args, &spec, &summary, &peaks, count, robot.as_ref(), checker.as_ref());
    Ok(())
}

fn report(
    args: &PlanArgs,
    spec: &PathSpec,
    summary: &PlanSummary,
    peaks: &Peaks,
    count: u64,
    robot: Option<&Robot>,
    checker: Option<&RobotChecker<'_>>,
) {
    let p = peaks.0;
    eprintln!(
        "plan: {}, length {:.6} m, duration {:.6} s, {} at Ts = {} s",
        plural(summary.segments as u64, "segment", "segments"),
        summary.length,
        summary.duration,
        plural(count, "sample", "samples"),
        args.ts
    );
    eprintln!(
        "plan: peak speed {:.4} m/s, tangential accel {:.4} m/s^2, normal accel {:.4} m/s^2, omega {:.4} rad/s, alpha {:.4} rad/s^2",
        p[0], p[1], p[2], p[3], p[4]
    );
    let tol = spec.limits.tolerance;
    eprintln!(
        "plan: corners: {} blended within {} m (largest deviation {:.3e} m), {} exact, {} joined without a blend (turn below the tolerances)",
        summary.blends, tol, summary.max_deviation, summary.exact_stops, summary.joined
    );
    eprintln!(
        "plan: the acceleration is continuous (the paper's polynomial for every change of speed); largest jerk {:.4} m/s^3 along the path, {:.4} m/s^3 in the plane; {} polynomial pieces",
        summary.max_jerk, summary.max_path_jerk, summary.pieces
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
    if spec.stop_at_curvature_jumps {
        let mut free = spec.clone();
        free.stop_at_curvature_jumps = false;
        let mut opts = options(&free, args.ts, robot);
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
    if let (Some(r), Some(c)) = (robot, checker) {
        let rep = c.report();
        eprintln!(
            "plan: robot '{}': worst condition number {:.3} at t = {:.6} s (limit {})",
            r.name(),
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
}
