//! `parakin plan`: a path file or G-code program -> trajectory CSV (SPEC §5–§7), with a summary on
//! stderr: length, duration, samples, peak speeds and accelerations, the jumps of the normal
//! acceleration, and (with `--robot`) the worst conditioning and the drive speeds.

use anyhow::{Context, Result, bail};
use parakin::math::Vector2;
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::{Limits, PathSpec, Plan, RobotCheck, TrajectorySample, check_robot, demo_path};
use parakin::{Pose, Robot};

use super::num;
use crate::cli::PlanArgs;
use crate::output::write_csv;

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

/// Reads the path of `parakin plan`.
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
    let limits = Limits { speed: args.speed, accel: args.accel, omega: args.omega, alpha: args.alpha };
    let mut spec = read_path(&args.path, home, origin, limits)?;
    spec.stop_at_curvature_jumps |= args.stop_at_curvature_jumps;
    Ok(spec)
}

fn peaks(samples: &[TrajectorySample]) -> [f64; 5] {
    let mut p = [0.0f64; 5];
    for s in samples {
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
    p
}

/// Runs `parakin plan`.
pub fn run(args: &PlanArgs) -> Result<()> {
    let robot = args.robot.as_deref().map(crate::load_robot).transpose()?;
    let spec = load_path(args, robot.as_ref())?;
    let plan = Plan::new(&spec, args.ts).map_err(|e| anyhow::anyhow!("{}: {e}", args.path))?;
    let samples = plan.samples();
    let report = match &robot {
        Some(r) => Some(
            check_robot(r, &samples, args.ts, &RobotCheck { max_condition: args.max_condition })
                .map_err(|e| anyhow::anyhow!("{} on robot '{}': {e}", args.path, r.name()))?,
        ),
        None => None,
    };
    let header =
        ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha", "segment"].map(String::from);
    let rows: Vec<Vec<String>> = samples
        .iter()
        .map(|s| {
            let mut r = vec![num(s.t)];
            r.extend(s.pose.iter().chain(s.velocity.iter()).chain(s.acceleration.iter()).map(|v| num(*v)));
            r.push(s.segment.to_string());
            r
        })
        .collect();
    write_csv(&args.output, &header, &rows)?;

    let p = peaks(&samples);
    eprintln!(
        "plan: {} segments, length {:.6} m, duration {:.6} s, {} samples at Ts = {} s",
        plan.segments.len(),
        plan.length(),
        plan.duration(),
        samples.len(),
        args.ts
    );
    eprintln!(
        "plan: peak speed {:.4} m/s, tangential accel {:.4} m/s^2, normal accel {:.4} m/s^2, omega {:.4} rad/s, alpha {:.4} rad/s^2",
        p[0], p[1], p[2], p[3], p[4]
    );
    if plan.curvature_jumps.is_empty() {
        eprintln!("plan: no jumps of the normal acceleration");
    } else {
        eprintln!(
            "plan: {} jumps of the normal acceleration (use --stop-at-curvature-jumps to remove them):",
            plan.curvature_jumps.len()
        );
        for j in plan.curvature_jumps.iter().take(20) {
            eprintln!("plan:   t = {:.6} s, into segment {}: {:.4} m/s^2", j.t, j.segment, j.size);
        }
    }
    if spec.stop_at_curvature_jumps {
        let mut free = spec.clone();
        free.stop_at_curvature_jumps = false;
        if let Ok(other) = Plan::new(&free, args.ts) {
            eprintln!(
                "plan: stopping at {} curvature jumps costs {:.6} s ({:.6} s without the stops)",
                other.curvature_jumps.len(),
                plan.duration() - other.duration(),
                other.duration()
            );
        }
    }
    if let (Some(r), Some(rep)) = (&robot, &report) {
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
    Ok(())
}
