//! `parakin simulate SCENARIO.toml --output DIR`: runs a scenario and writes trajectory.csv
//! (desired), true.csv (plant poses with velocities), joints.csv (measured), `poses-<estimator>.csv`,
//! torques.csv and summary.json. Relative file names in the scenario are relative to it.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressStyle};
use parakin::Robot;
use parakin::simulation::{Record, ScenarioFile, Sink, Summary, calibrate, simulate};
use parakin::trajectory::{Limits, Plan};

use super::{num, numbered};
use crate::cli::SimulateArgs;
use crate::output::{Table, write_atomic, write_csv};

/// Collects every control period as CSV rows.
struct Collect {
    n: usize,
    names: Vec<String>,
    desired: Vec<Vec<String>>,
    truth: Vec<Vec<String>>,
    joints: Vec<Vec<String>>,
    poses: Vec<Vec<Vec<String>>>,
    torques: Vec<Vec<String>>,
    progress: Option<ProgressBar>,
}

impl Sink for Collect {
    fn record(&mut self, r: &Record<'_>) {
        let t = num(r.t);
        if let Some(d) = r.desired {
            let mut row = vec![t.clone()];
            row.extend(d.pose.iter().chain(d.velocity.iter()).chain(d.acceleration.iter()).map(|v| num(*v)));
            self.desired.push(row);
        }
        let mut row = vec![t.clone()];
        row.extend(r.plant.pose.iter().chain(r.plant.velocity.iter()).map(|v| num(*v)));
        self.truth.push(row);
        let mut row = vec![t.clone()];
        row.extend(r.q.iter().chain(r.dq.iter()).map(|v| num(*v)));
        self.joints.push(row);
        for (j, (pose, status)) in r.estimates.iter().enumerate() {
            let mut row = vec![t.clone()];
            row.extend(pose.iter().map(|v| num(*v)));
            row.push(status.to_string());
            self.poses[j].push(row);
        }
        let mut row = vec![t];
        row.extend(r.torques.iter().map(|v| num(*v)));
        self.torques.push(row);
        if let Some(p) = &self.progress {
            p.set_position(r.k);
        }
    }
}

fn resolve(base: &Path, name: &str) -> String {
    if Robot::builtin(name).is_some() || name == "demo" || Path::new(name).is_absolute() {
        name.to_string()
    } else {
        base.join(name).display().to_string()
    }
}

fn read_torques(path: &str, n: usize) -> Result<Vec<(f64, Vec<f64>)>> {
    let table = Table::read(Path::new(path))?;
    let t = table.times()?;
    let names = numbered("u", n);
    table.require(&names, &format!(" (the robot has {n} drives)"))?;
    (0..table.len())
        .map(|r| Ok((t[r], names.iter().map(|c| table.finite(r, c)).collect::<Result<Vec<_>>>()?)))
        .collect()
}

/// Runs a scenario given as text (`origin` names it in messages; `base` resolves its file names)
/// and writes its outputs into `out`.
pub fn run_scenario(
    text: &str,
    origin: &str,
    base: &Path,
    out: &Path,
) -> Result<(Summary, Vec<String>, Robot)> {
    let file = ScenarioFile::from_toml_str(text).map_err(|e| anyhow!("{origin}: {e}"))?;
    file.check_timing().map_err(|e| anyhow!("{origin}: {e}"))?;
    let robot = crate::load_robot(&resolve(base, &file.robot))?;
    let model = match &file.model {
        Some(m) => crate::load_robot(&resolve(base, m))?,
        None => robot.clone(),
    };
    let plant = match &file.calibration {
        Some(c) => calibrate(&robot, c).map_err(|e| anyhow!("{origin}: calibration: {e}"))?,
        None => robot.clone(),
    };
    let desired = match &file.path {
        Some(p) => {
            let spec = super::plan::read_path(&resolve(base, p), model.home(), None, Limits::default())?;
            Some(Plan::new(&spec, file.ts).map_err(|e| anyhow!("{p}: {e}"))?)
        }
        None => None,
    };
    let torques = match &file.controller.torques {
        Some(t) => Some(read_torques(&resolve(base, t), model.n_legs())?),
        None => None,
    };
    let scenario = file.resolve(plant, model, desired, torques).map_err(|e| anyhow!("{origin}: {e}"))?;
    let n = scenario.model.n_legs();
    let steps = (scenario.duration / scenario.ts).round() as u64;
    let progress = std::io::stderr().is_terminal().then(|| {
        let p = ProgressBar::new(steps);
        if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} periods ({eta})") {
            p.set_style(style.progress_chars("=> "));
        }
        p.set_message(origin.to_string());
        p
    });
    let mut sink = Collect {
        n,
        names: Vec::new(),
        desired: Vec::new(),
        truth: Vec::new(),
        joints: Vec::new(),
        poses: vec![Vec::new(); scenario.estimators.len()],
        torques: Vec::new(),
        progress,
    };
    let summary = simulate(&scenario, &mut sink).map_err(|e| anyhow!("{origin}: {e}"))?;
    if let Some(p) = &sink.progress {
        p.finish_and_clear();
    }
    sink.names = summary.estimators.iter().map(|e| e.name.clone()).collect();
    write_outputs(&sink, &summary, out)?;
    Ok((summary, sink.names.clone(), scenario.model))
}

fn write_outputs(c: &Collect, summary: &Summary, out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    if !c.desired.is_empty() {
        write_csv(
            &out.join("trajectory.csv"),
            &s(&["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"]),
            &c.desired,
        )?;
    }
    write_csv(&out.join("true.csv"), &s(&["t", "x", "y", "psi", "vx", "vy", "omega"]), &c.truth)?;
    let mut h = vec!["t".to_string()];
    h.extend(numbered("q", c.n));
    h.extend(numbered("dq", c.n));
    write_csv(&out.join("joints.csv"), &h, &c.joints)?;
    for (name, rows) in c.names.iter().zip(&c.poses) {
        write_csv(&out.join(format!("poses-{name}.csv")), &s(&["t", "x", "y", "psi", "status"]), rows)?;
    }
    let mut h = vec!["t".to_string()];
    h.extend(numbered("u", c.n));
    write_csv(&out.join("torques.csv"), &h, &c.torques)?;
    let json = serde_json::to_string_pretty(summary)?;
    write_atomic(&out.join("summary.json"), |w| Ok(w.write_all(json.as_bytes())?))?;
    Ok(())
}

/// Runs `parakin simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("cannot read {}", args.scenario.display()))?;
    let base: PathBuf = args.scenario.parent().map(Path::to_path_buf).unwrap_or_default();
    let origin = args.scenario.display().to_string();
    if args.output.exists() && !args.output.is_dir() {
        bail!("{} exists and is not a folder", args.output.display());
    }
    let (summary, _, _) = run_scenario(&text, &origin, &base, &args.output)?;
    print_summary(&origin, &summary);
    println!("wrote {}", args.output.display());
    Ok(())
}

/// A table a person can read in ten seconds.
pub fn print_summary(case: &str, s: &Summary) {
    println!("{case}: {} periods of {} s", s.steps, s.ts);
    println!(
        "  {:<14} {:>30} {:>30} {:>11} {:>7}",
        "estimator",
        "max error vs true x, y [mm], psi [mrad]",
        "vs desired x, y [mm], psi [mrad]",
        "step [ns]",
        "flagged"
    );
    for e in &s.estimators {
        let f = |v: &[f64; 3]| format!("{:8.4} {:8.4} {:8.4}", v[0] * 1e3, v[1] * 1e3, v[2] * 1e3);
        let d = e.max_error_desired.as_ref().map_or_else(|| "-".to_string(), f);
        println!(
            "  {:<14} {:>30} {:>30} {:>11.0} {:>7}",
            e.name,
            f(&e.max_error_true),
            d,
            e.mean_step_ns,
            e.flagged
        );
    }
    if let Some(t) = &s.max_tracking_error {
        println!(
            "  tracking (true vs desired): max x {:.4} mm, y {:.4} mm, psi {:.4} mrad; torque saturations {:?}",
            t[0] * 1e3,
            t[1] * 1e3,
            t[2] * 1e3,
            s.saturations
        );
    }
}
