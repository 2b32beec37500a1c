//! `parakin fk`: joints CSV -> poses CSV by Newton's method, the feedforward or the feedback
//! estimator (README.md). Measurement faults are flagged in the `status` column and the run goes on;
//! a file that cannot be read is an error.

use anyhow::{Result, bail};
use parakin::Pose;
use parakin::direct::{DirectKinematics, Gain, Method, MethodOptions, NewtonOptions, Sample};

use super::{num, numbered};
use crate::cli::FkArgs;
use crate::output::{Table, write_csv};

/// Relative tolerance of "uniformly spaced" and of matching sample times.
const TIME_TOL: f64 = 1e-6;

fn gains(list: &crate::cli::GainList, n: usize) -> Result<Gain> {
    match list.0.len() {
        1 => Ok(Gain::Uniform(list.0[0])),
        len if len == n => Ok(Gain::PerDrive(list.0.clone())),
        len => bail!("--gain has {len} values: give one (K = k I) or one per drive ({n})"),
    }
}

/// The sampling period and, per row, the samples missing before it. Ts is `--ts` or the smallest
/// step of the `t` column; every step must be a whole multiple of it (a larger multiple is a gap
/// of missing samples, which the estimators integrate over and the status column reports).
fn sampling_period(args: &FkArgs, t: &[f64], table: &Table) -> Result<(Option<f64>, Vec<u32>)> {
    let mut missed = vec![0u32; t.len()];
    let ts = match args.ts {
        Some(ts) => {
            if !(ts.is_finite() && ts > 0.0) {
                bail!("--ts must be a positive number of seconds, got {ts}");
            }
            ts
        }
        None if t.len() < 2 => return Ok((None, missed)),
        None => t.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min),
    };
    for k in 1..t.len() {
        let step = t[k] - t[k - 1];
        let m = (step / ts).round();
        if m < 1.0 || (step - m * ts).abs() > TIME_TOL * ts * m {
            bail!(
                "{} line {}: the step {step} s is not a whole number of sampling periods of {ts} s; give --ts",
                table.file,
                table.line(k)
            );
        }
        missed[k] = m as u32 - 1;
    }
    Ok((Some(ts), missed))
}

/// The measured drives of a joints file, row by row.
struct Joints {
    table: Table,
    t: Vec<f64>,
    q: Vec<Vec<f64>>,
    dq: Option<Vec<Vec<f64>>>,
    ddq: Option<Vec<Vec<f64>>>,
}

/// Reads `--input`: t, q1..qn and the optional dq and ddq groups, for an n-drive robot.
fn read_joints(path: &std::path::Path, robot: &parakin::Robot) -> Result<Joints> {
    let n = robot.n_legs();
    let table = Table::read(path)?;
    let t = table.times()?;
    let q_names = numbered("q", n);
    table.require(&q_names, &format!(" (robot '{}' has {n} drives)", robot.name()))?;
    // a file with more drives than the robot: a drive would be silently ignored
    let extra = format!("q{}", n + 1);
    if table.has(&extra) {
        bail!(
            "{}: has a column {extra} but robot '{}' has {n} drives (q1..q{n}): is it the robot the angles were measured on?",
            table.file,
            robot.name()
        );
    }
    let dq_names = numbered("dq", n);
    let ddq_names = numbered("ddq", n);
    let has_dq = table.group(&dq_names)?;
    let has_ddq = table.group(&ddq_names)?;
    if has_ddq && !has_dq {
        bail!("{}: has ddq columns but no dq columns", table.file);
    }
    let read = |names: &[String]| -> Result<Vec<Vec<f64>>> {
        (0..table.len()).map(|row| names.iter().map(|c| table.number(row, c)).collect()).collect()
    };
    let q = read(&q_names)?;
    let dq = if has_dq { Some(read(&dq_names)?) } else { None };
    let ddq = if has_ddq { Some(read(&ddq_names)?) } else { None };
    Ok(Joints { table, t, q, dq, ddq })
}

/// Reads `--desired`: one pose per joints row, at the same times.
fn read_desired(path: &std::path::Path, joints: &Joints, ts: Option<f64>) -> Result<Vec<Pose>> {
    let d = Table::read(path)?;
    let td = d.times()?;
    d.require(&["x", "y", "psi"].map(String::from), " (a trajectory has t,x,y,psi,...)")?;
    if d.len() < joints.table.len() {
        bail!("{}: {} samples, the joints file has {}", d.file, d.len(), joints.table.len());
    }
    for (row, (a, b)) in joints.t.iter().zip(&td).enumerate() {
        if (a - b).abs() > TIME_TOL * ts.unwrap_or(1.0) {
            bail!("{} line {}: t = {b} where {} has t = {a}", d.file, d.line(row), joints.table.file);
        }
    }
    (0..joints.table.len())
        .map(|r| Ok(Pose::new(d.finite(r, "x")?, d.finite(r, "y")?, d.finite(r, "psi")?)))
        .collect()
}

/// The start pose: `--start` (checked against the robot), the first desired pose for the
/// feedforward estimator, or the robot's home.
fn start_pose(args: &FkArgs, robot: &parakin::Robot, desired: Option<&[Pose]>) -> Result<Pose> {
    Ok(match (&args.start, args.method, desired) {
        (Some(s), ..) => {
            parakin::kinematics::inverse_kinematics(robot, &s.pose).map_err(|e| {
                anyhow::anyhow!("--start {} is not a pose of robot '{}': {e}", s.text, robot.name())
            })?;
            s.pose
        }
        (None, Method::Feedforward, Some(d)) => d[0],
        _ => robot.home(),
    })
}

/// The options of `--method` from the command line (the sampling period only where the method
/// needs it: Newton's family takes any sample times).
fn method_options(args: &FkArgs, n: usize, ts: impl FnOnce() -> Result<f64>) -> Result<MethodOptions> {
    if !(args.epsilon.is_finite() && args.epsilon > 0.0) {
        bail!("--epsilon must be positive, got {}", args.epsilon);
    }
    Ok(MethodOptions {
        ts: if args.method.needs_sampling_period() { ts()? } else { MethodOptions::default().ts },
        newton: NewtonOptions { epsilon: args.epsilon, max_iterations: args.max_iterations },
        gain: if args.method == Method::Feedback { gains(&args.gain, n)? } else { Gain::Uniform(0.0) },
        compensate_lead: args.compensate_lead,
        max_drive_step: args.max_drive_step,
        counts: args.counts,
        calibration_tolerance: args.calibration_tolerance,
    })
}

/// The `status` column: the estimator's status, or for a good sample `near-singular` (J1's
/// condition above the limit) or `gap:N` (N samples missing before it).
fn status_label(status: parakin::direct::Status, condition: f64, max_condition: f64, missed: u32) -> String {
    if !status.is_ok() {
        status.to_string()
    } else if !(condition <= max_condition) {
        "near-singular".to_string()
    } else if missed > 0 {
        format!("gap:{missed}")
    } else {
        status.to_string()
    }
}

/// Runs `parakin fk`: reads the joints (and the desired poses), builds the method from the
/// registry, estimates row by row and writes the poses with their status.
pub fn run(args: &FkArgs) -> Result<()> {
    let mut inputs: Vec<&std::path::Path> = vec![&args.input];
    if let Some(d) = &args.desired {
        inputs.push(d);
    }
    super::refuse_overwrite(&args.output, &inputs)?;
    if args.max_iterations == 0 {
        bail!("--max-iterations must be at least 1");
    }
    let robot = crate::load_robot(&args.robot)?;
    let n = robot.n_legs();
    let joints = read_joints(&args.input, &robot)?;
    let (table, t) = (&joints.table, &joints.t);
    let (q, dq, ddq) = (&joints.q, &joints.dq, &joints.ddq);
    let (has_dq, has_ddq) = (dq.is_some(), ddq.is_some());
    // Only the estimators need Ts; Newton takes any sample times.
    let ts_result = sampling_period(args, t, table);
    let ts = ts_result.as_ref().ok().and_then(|r| r.0);
    let missed: Vec<u32> = ts_result.as_ref().map(|r| r.1.clone()).unwrap_or_else(|_| vec![0; t.len()]);
    let need_ts = || -> Result<f64> {
        match &ts_result {
            Err(e) => bail!("{e}"),
            Ok((None, _)) => bail!("{}: one sample gives no sampling period; give --ts", table.file),
            Ok((Some(ts), _)) => Ok(*ts),
        }
    };
    let desired = args.desired.as_ref().map(|path| read_desired(path, &joints, ts)).transpose()?;
    let start = start_pose(args, &robot, desired.as_deref())?;
    if args.method.needs_desired() && desired.is_none() {
        bail!("--method {} needs --desired trajectory.csv (eq. 26 uses the desired pose)", args.method);
    }
    let options = method_options(args, n, need_ts)?;
    let robot = std::sync::Arc::new(robot);
    let mut estimator = args.method.build(robot.clone(), &options)?;
    let mut header: Vec<String> = ["t", "x", "y", "psi"].map(String::from).to_vec();
    let write_v = args.method.has_rates() && has_dq;
    let write_a = args.method.has_rates() && has_ddq;
    if write_v {
        header.extend(["vx", "vy", "omega"].map(String::from));
    }
    if write_a {
        header.extend(["ax", "ay", "alpha"].map(String::from));
    }
    header.push("status".into());
    // An extra column (extra columns may follow the fixed ones: docs/formats.md#csv-files): the condition number of J1 at the estimate.
    header.push("condition".into());

    let mut rows = Vec::with_capacity(table.len());
    let mut flagged = 0usize;
    for k in 0..table.len() {
        let sample = Sample {
            q: &q[k],
            dq: dq.as_ref().map(|d| d[k].as_slice()),
            ddq: ddq.as_ref().map(|d| d[k].as_slice()),
            desired: desired.as_ref().map(|d| d[k]),
            missed: missed[k],
        };
        // An estimator's first row is its start pose; Newton's family solves it (README, `fk`).
        let status = if k == 0 { estimator.start(start, &sample) } else { estimator.step(&sample) };
        flagged += usize::from(status.flagged());
        let x = estimator.pose();
        let mut out = vec![num(t[k]), num(x.x), num(x.y), num(x.z)];
        let blank = || vec![String::new(); 3];
        if write_v {
            let v = estimator.velocity().filter(|_| status.is_ok());
            out.extend(v.map_or_else(blank, |v| v.iter().map(|c| num(*c)).collect()));
        }
        if write_a {
            let a = estimator.acceleration().filter(|_| status.is_ok());
            out.extend(a.map_or_else(blank, |a| a.iter().map(|c| num(*c)).collect()));
        }
        // The conditioning at the estimate: how well the drives determine the pose there.
        let condition =
            parakin::kinematics::conditioning(&robot, &x).map_or(f64::INFINITY, |c| c.condition_number);
        let label = status_label(status, condition, args.max_condition, missed[k]);
        flagged += usize::from(!status.flagged() && label != "ok");
        out.push(label);
        out.push(if condition.is_finite() { num(condition) } else { "inf".to_string() });
        rows.push(out);
    }
    write_csv(&args.output, &header, &rows)?;
    eprintln!(
        "fk: {} samples by {} on robot '{}'; {flagged} flagged in the status column",
        table.len(),
        estimator.name(),
        robot.name()
    );
    Ok(())
}
