//! `parakin calibrate`: the geometry identified from logged drive angles alone
//! ([`parakin::calibration`]), or with `--suggest-path` a path file that excites it.

use anyhow::{Context, Result, bail};
use parakin::calibration::{Identification, Options, identify, suggest};
use parakin::{CalibrationError, Error, Robot};

use crate::cli::CalibrateArgs;
use crate::output::{AtomicFile, write_atomic};
use parakin::files::calibration::{Readings, calibrated_robot_file, suggested_path_file};
use parakin::files::table::CsvRows;

/// The J1 condition number that the suggested motion stays under.
const SUGGEST_POSE_CONDITION: f64 = 20.0;

/// Runs `parakin calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let robot = crate::load_robot(&args.robot)?;
    if args.suggest_path {
        return suggest_path(args, &robot);
    }
    if args.input.is_empty() {
        bail!(
            "calibrate needs --input JOINTS.csv (the drive angles logged along a motion); to plan a motion that excites the geometry: parakin calibrate --robot {} --suggest-path --output excite.toml",
            args.robot
        );
    }
    let inputs: Vec<&std::path::Path> = args.input.iter().map(|p| p.as_path()).collect();
    super::refuse_overwrite(&args.output, &inputs)?;
    let mut seen = std::collections::HashSet::new();
    for input in &args.input {
        if !seen.insert(std::fs::canonicalize(input).unwrap_or_else(|_| input.clone())) {
            bail!("--input {} is given twice: its samples would count double", input.display());
        }
    }
    if let Some(report) = &args.report {
        super::refuse_overwrite(report, &inputs)
            .map_err(|e| anyhow::anyhow!(e.to_string().replacen("--output", "--report", 1)))?;
        if report == &args.output {
            bail!("--report and --output are the same file ({})", report.display());
        }
    }
    if !(args.max_std.is_finite() && args.max_std > 0.0) {
        bail!("--max-std must be a positive number, got {}", args.max_std);
    }
    let inputs: Vec<&std::path::Path> = args.input.iter().map(|p| p.as_path()).collect();
    let log = Readings::read(&inputs, &robot)?;
    let options = Options { max_std: args.max_std, ..Options::default() };
    let started = std::time::Instant::now();
    let id = identify(&robot, &log.readings, &log.starts, &options).map_err(|e| placed(e, &log))?;
    let seconds = started.elapsed().as_secs_f64();
    let report = &id.report;
    let json = serde_json::to_string_pretty(report)?;
    let text = calibrated_robot_file(&id, &log.files);
    use std::io::Write as _;
    // Both files are made before either is put in place: an output that cannot be created
    // leaves no report behind (and the other way round).
    let mut robot_out = AtomicFile::create(&args.output)?;
    let mut report_out = args.report.as_deref().map(AtomicFile::create).transpose()?;
    robot_out.writer().write_all(text.as_bytes())?;
    if let Some(r) = report_out.as_mut() {
        r.writer().write_all(json.as_bytes())?;
    }
    robot_out.finish()?;
    if let Some(r) = report_out {
        r.finish()?;
    }
    print_summary(&id, &log, seconds);
    println!(
        "wrote {}{}",
        args.output.display(),
        args.report.as_ref().map_or(String::new(), |r| format!(" and {}", r.display()))
    );
    Ok(())
}

/// A sample's error at its file and line; a motion that cannot identify the geometry, with the
/// command that writes one that can. The kind stays the library's (exit code 8).
fn placed(e: Error, log: &Readings) -> anyhow::Error {
    let text = match &e {
        Error::Calibration(CalibrationError::Sample { sample, why }) => match log.origin_of(*sample) {
            Some((file, line)) => format!("{file} line {line}: {why}"),
            None => return e.into(),
        },
        Error::Calibration(
            CalibrationError::NotIdentifiable { .. }
            | CalibrationError::Imprecise { .. }
            | CalibrationError::WeaklyExcited { .. },
        ) => format!("{e} (`parakin calibrate --suggest-path` writes such a motion)"),
        _ => return e.into(),
    };
    anyhow::Error::new(crate::Worded { kind: e.kind(), text })
}

fn print_summary(id: &Identification, log: &Readings, seconds: f64) {
    let r = &id.report;
    println!(
        "parakin calibrate: {} samples from {} file{} in {seconds:.2} s ({} iterations)",
        r.samples,
        log.files.len(),
        if log.files.len() == 1 { "" } else { "s" },
        r.iterations
    );
    println!(
        "  residual RMS of the redundant equation: {:.3e} rad with the nominal geometry, {:.3e} rad calibrated",
        r.residual_rms_before, r.residual_rms_after
    );
    println!("  condition number {:.1}; kept: {}", r.condition.number, r.fixed.join(", "));
    println!("  {:<22} {:>12} {:>12} {:>12} {:>10}", "parameter", "nominal", "identified", "change", "std");
    for p in &r.parameters {
        println!(
            "  {:<22} {:>12.6} {:>12.6} {:>12.3e} {:>10.2e}",
            p.name,
            p.nominal,
            p.value,
            p.value - p.nominal,
            p.std
        );
    }
    for w in &r.warnings {
        println!("  warning: {w}");
    }
    // where the outlier is in the files
    if let Some(o) = &r.outlier
        && let Some((file, line)) = log.origin_of(o.sample)
    {
        println!("  warning: that sample is {file} line {line}");
    }
}

/// `--suggest-path`: the motion as a path file, and how well it identifies the geometry.
fn suggest_path(args: &CalibrateArgs, robot: &Robot) -> Result<()> {
    let Some(s) = suggest(robot, SUGGEST_POSE_CONDITION)? else {
        bail!(
            "robot '{}': no grid of positions about its home pose keeps J1's condition number under {SUGGEST_POSE_CONDITION}: design the exciting motion by hand",
            robot.name()
        );
    };
    let text = suggested_path_file(&format!("parakin calibrate --suggest-path --robot {}", robot.name()), &s);
    // the path must plan, in reach, before it is offered
    let spec = parakin::trajectory::PathSpec::from_toml_str(&text).context("the suggested path")?;
    // planned at the period its comment advises, so that the count below is the plan's own
    let ts = 0.004;
    let plan = parakin::trajectory::Plan::with_robot(&spec, ts, robot.clone())
        .context("planning the suggested path")?;
    write_atomic(&args.output, |w| Ok(w.write_all(text.as_bytes())?))?;
    let e = &s.excitation;
    println!(
        "parakin calibrate --suggest-path: {} waypoints over ±{:.3} m about the home pose, the platform turning up to ±{:.2} rad; {:.1} s at 0.1 m/s",
        s.waypoints.len(),
        s.reach,
        s.waypoints.iter().map(|w| (w.z - robot.home().z).abs()).fold(0.0, f64::max),
        plan.duration()
    );
    println!(
        "  identification condition number {:.1} (column-scaled, judged on the straight lines; calibrate reports the logged motion's own); J1's condition number at most {:.1}",
        e.condition, s.max_pose_condition
    );
    let amplification = e.worst_std_per_noise * (s.poses.len() as f64).sqrt();
    let samples = plan.total_samples() + 1;
    println!(
        "  the least determined combination's standard deviation is {amplification:.0} x the encoders' noise / sqrt(samples): e.g. {:.1e} with 2^16-count encoders (2.8e-5 rad) logged at Ts = 0.004 s ({samples} samples)",
        amplification * 2.77e-5 / (samples as f64).sqrt()
    );
    println!("wrote {}", args.output.display());
    Ok(())
}

/// What [`self_calibrate`] did: the calibrated robot's file and the identification.
#[derive(Debug)]
pub struct SelfCalibration {
    /// The calibrated robot file written.
    pub robot_file: std::path::PathBuf,
    /// The identification.
    pub identification: Identification,
    /// The path the logged motion followed, as the user knows it.
    pub path: String,
    /// How long the logged motion ran \[s\].
    pub duration: f64,
}

/// A scenario's `[calibrate]`: runs the scenario's plant, controller and sensors along the
/// calibration motion (the entry's path, or the suggested exciting one), identifies `model`'s
/// geometry from the logged drive angles, and writes into `dir`: `excite.toml` (when suggested),
/// `run/` (the logged run), `calibrated.toml` and `report.json`.
pub fn self_calibrate(
    text: &str,
    origin: &str,
    base: &std::path::Path,
    dir: &std::path::Path,
    model: &Robot,
    entry: &parakin::simulation::CalibrateEntry,
) -> Result<SelfCalibration> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (key, value) in [("max_std", entry.max_std), ("duration", entry.duration)] {
        if let Some(v) = value
            && !(v.is_finite() && v > 0.0)
        {
            bail!("{origin}: [calibrate]: {key} must be a positive number, got {v}");
        }
    }
    let (path, shown) = match &entry.path {
        Some(p) => (super::simulate::resolve(base, p), p.clone()),
        None => {
            let Some(s) = suggest(model, SUGGEST_POSE_CONDITION)? else {
                bail!(
                    "{origin}: [calibrate]: no exciting motion keeps robot '{}' well conditioned: give calibrate.path",
                    model.name()
                );
            };
            // absolute: the scenario's own relative names are relative to its folder
            let file = std::path::absolute(dir.join("excite.toml"))?;
            let text = suggested_path_file(
                &format!("parakin calibrate --suggest-path --robot {}", model.name()),
                &s,
            );
            write_atomic(&file, |w| Ok(w.write_all(text.as_bytes())?))?;
            (
                file.display().to_string(),
                "the suggested exciting motion (calibration/excite.toml)".to_string(),
            )
        }
    };
    let file = parakin::simulation::ScenarioFile::from_toml_str(text).with_context(|| origin.to_string())?;
    let duration = match entry.duration {
        Some(d) => d,
        None => {
            let spec = super::plan::read_path(
                &path,
                model.home(),
                None,
                1.0,
                parakin::trajectory::Limits::default(),
            )?;
            parakin::trajectory::Plan::new(&spec, file.ts).with_context(|| path.clone())?.duration() + 0.2
        }
    };
    // the faults act on the runs the scenario is about, not on the motion the model is
    // calibrated from (docs/scenario.md)
    let over = super::simulate::Overrides {
        path: Some(path.clone()),
        duration: Some(duration),
        without_faults: true,
        ..super::simulate::Overrides::default()
    };
    let run = dir.join("run");
    super::simulate::run_scenario_with(text, &format!("{origin} (calibration motion)"), base, &run, over)?;
    let log = Readings::read(&[run.join("joints.csv").as_path()], model)?;
    let options =
        Options { max_std: entry.max_std.unwrap_or(Options::default().max_std), ..Options::default() };
    let identification = identify(model, &log.readings, &log.starts, &options)
        .map_err(|e| placed(e, &log))
        .with_context(|| format!("{origin}: [calibrate]"))?;
    let json = serde_json::to_string_pretty(&identification.report)?;
    write_atomic(&dir.join("report.json"), |w| Ok(w.write_all(json.as_bytes())?))?;
    // absolute, like the path: the caller names it as the scenario's model
    let robot_file = std::path::absolute(dir.join("calibrated.toml"))?;
    let text = calibrated_robot_file(&identification, &log.files);
    write_atomic(&robot_file, |w| Ok(w.write_all(text.as_bytes())?))?;
    Ok(SelfCalibration { robot_file, identification, path: shown, duration })
}

/// Three lines on a self-calibration.
pub fn print_brief(cal: &SelfCalibration) {
    let r = &cal.identification.report;
    println!();
    println!(
        "self-calibration from {} logged samples ({:.1} s along {}): residual RMS {:.3e} -> {:.3e} rad, condition number {:.1}",
        r.samples, cal.duration, cal.path, r.residual_rms_before, r.residual_rms_after, r.condition.number
    );
    let worst = r.parameters.iter().map(|p| p.std).fold(0.0, f64::max);
    println!(
        "  {} parameters identified (largest std {:.2e}); kept at nominal (what drive angles cannot see): {}",
        r.parameters.len(),
        worst,
        r.fixed.join(", ")
    );
    for w in &r.warnings {
        println!("  warning: {w}");
    }
}

/// Whether a joints log identifies `model`'s geometry (`Err` says why not).
pub fn try_log(path: &std::path::Path, model: &Robot) -> Result<()> {
    let log = Readings::read(&[path], model)?;
    identify(model, &log.readings, &log.starts, &Options::default()).map_err(|e| placed(e, &log))?;
    Ok(())
}

/// An estimator's name, largest and RMS errors (x, y, psi) against the truth in the gauge.
pub type GaugeErrors = (String, [f64; 3], [f64; 3]);

/// The frame that puts `plant` in `nominal`'s gauge ([`parakin::calibration::GaugeFrame`]), and
/// each estimator of `summary`'s run (its outputs in `dir`) with its largest and RMS errors
/// against the true poses expressed in it: what the calibration achieved, apart from the frame
/// and scale that drive angles cannot see.
pub fn gauge_errors(
    dir: &std::path::Path,
    summary: &parakin::simulation::Summary,
    nominal: &Robot,
    plant: &Robot,
) -> Result<(parakin::calibration::GaugeFrame, Vec<GaugeErrors>)> {
    let frame = parakin::calibration::GaugeFrame::of(nominal, plant);
    let xyz = ["x", "y", "psi"].map(String::from);
    let read = |file: &std::path::Path| -> Result<Vec<parakin::Pose>> {
        let mut rows = CsvRows::open(file)?;
        let cols = rows.columns(&xyz)?;
        let mut out = Vec::new();
        while rows.next_row()? {
            out.push(parakin::Pose::new(
                rows.number(&cols[0])?,
                rows.number(&cols[1])?,
                rows.number(&cols[2])?,
            ));
        }
        Ok(out)
    };
    let truth: Vec<parakin::Pose> = read(&dir.join("true.csv"))?.iter().map(|x| frame.pose(x)).collect();
    let errors = summary
        .estimators
        .iter()
        .map(|e| {
            let name = &e.name;
            let est = read(&dir.join(format!("poses-{name}.csv")))?;
            let (mut max, mut sum) = ([0.0f64; 3], [0.0f64; 3]);
            let mut count = 0usize;
            for (e, t) in est.iter().zip(&truth) {
                let d = [e.x - t.x, e.y - t.y, parakin::wrap_angle(e.z - t.z)];
                if d.iter().all(|v| v.is_finite()) {
                    count += 1;
                    for k in 0..3 {
                        max[k] = max[k].max(d[k].abs());
                        sum[k] += d[k] * d[k];
                    }
                }
            }
            let rms = sum.map(|s| (s / count.max(1) as f64).sqrt());
            Ok((name.clone(), max, rms))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((frame, errors))
}

/// The paragraph on the gauge: how the plant's frame differs from the one drive angles define, and
/// the calibrated model's errors against the true poses in that frame.
pub fn print_gauge(frame: &parakin::calibration::GaugeFrame, in_gauge: &[GaugeErrors]) {
    println!(
        "  the calibrated model lives in the frame drive angles define: leg 1's base point and platform point, the directions from them to"
    );
    println!(
        "  leg 2's and leg 1's proximal length at their nominal values. The plant's own differ: its frame is shifted, turned by {:.3} mrad",
        frame.alpha * 1e3
    );
    println!(
        "  and scaled by {:.6} (its platform frame turned by {:.3} mrad). Against the true poses expressed in that frame (max; RMS):",
        frame.scale,
        frame.beta * 1e3
    );
    for (name, max, rms) in in_gauge {
        println!(
            "  {name:<12} x {:.3} mm ({:.3}), y {:.3} mm ({:.3}), psi {:.3} mrad ({:.3})",
            max[0] * 1e3,
            rms[0] * 1e3,
            max[1] * 1e3,
            rms[1] * 1e3,
            max[2] * 1e3,
            rms[2] * 1e3
        );
    }
    // (the estimators are named by their method, numbered when repeated: `feedforward-1`)
    if in_gauge.iter().any(|(name, ..)| name.starts_with("feedforward")) {
        println!(
            "  (the feedforward estimator follows the desired trajectory, which is in the nominal frame: its errors are not the model's)"
        );
    }
}
