//! `parakin simulate SCENARIO.toml --output DIR`: runs a scenario and writes trajectory.csv
//! (desired), true.csv (plant poses with velocities), joints.csv (measured), `poses-<estimator>.csv`,
//! torques.csv and summary.json. Relative file names in the scenario are relative to it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use indicatif::ProgressBar;
use parakin::direct::Status;
use parakin::dynamics::State;
use parakin::simulation::{
    ControllerEntry, Record, Scenario, ScenarioFile, Sink, Summary, calibrate, simulate,
};
use parakin::trajectory::{Limits, Plan, TrajectorySample};
use parakin::{Pose, Robot};

use super::numbered;
use crate::cli::SimulateArgs;
use crate::output::plots::{Panel, Series, chart_size, svg_string};
use crate::output::report::{Animation, write_report};
use crate::output::stream::write_rows;
use crate::output::stream::{CsvRows, Times};
use crate::output::{write_atomic, write_dir_atomic};

/// Collects every control period (numbers; CSV, plots and the report are made from them). The
/// per-drive values are flat, n per period: about 300 bytes a period for the paper's robot and
/// three estimators (the CSV files are then written from these, row by row).
struct Collect {
    n: usize,
    names: Vec<String>,
    t: Vec<f64>,
    desired: Vec<TrajectorySample>,
    truth: Vec<State>,
    q: Vec<f64>,
    dq: Vec<f64>,
    est: Vec<Vec<(Pose, Status)>>,
    torques: Vec<f64>,
    progress: Option<ProgressBar>,
}

impl Sink for Collect {
    fn record(&mut self, r: &Record<'_>) {
        self.t.push(r.t);
        if let Some(d) = r.desired {
            self.desired.push(*d);
        }
        self.truth.push(*r.plant);
        self.q.extend_from_slice(r.q);
        self.dq.extend_from_slice(r.dq);
        for (j, e) in r.estimates.iter().enumerate() {
            self.est[j].push(*e);
        }
        self.torques.extend_from_slice(r.torques);
        if let Some(p) = &self.progress {
            p.set_position(r.k);
        }
    }
}

/// Writes `t` and, per row, the numbers `row(k)` gives, as a CSV file (atomically, row by row).
fn write_series<'a, I: IntoIterator<Item = &'a f64>>(
    path: &Path,
    header: &[String],
    t: &[f64],
    row: impl Fn(usize) -> I,
) -> Result<()> {
    write_rows(path, header, t.len(), |k, line| {
        line.num(t[k]);
        row(k).into_iter().for_each(|v| _ = line.num(*v));
    })
}

fn resolve(base: &Path, name: &str) -> String {
    if Robot::builtin(name).is_some() || name == "demo" || Path::new(name).is_absolute() {
        name.to_string()
    } else {
        base.join(name).display().to_string()
    }
}

fn read_torques(path: &str, n: usize) -> Result<Vec<(f64, Vec<f64>)>> {
    let mut rows = CsvRows::open(Path::new(path))?;
    let mut times = Times::of(&rows)?;
    let names = numbered("u", n);
    rows.require(&names, &format!(" (the robot has {n} drives)"))?;
    let columns = rows.columns(&names)?;
    let mut table = Vec::new();
    while rows.next_row()? {
        let t = times.next(&rows)?;
        table.push((t, columns.iter().map(|c| rows.finite(c)).collect::<Result<Vec<_>>>()?));
    }
    Ok(table)
}

/// Overrides of a scenario's timing (for `parakin rt`).
#[derive(Debug, Clone, Copy, Default)]
pub struct Overrides {
    /// Control period \[s\].
    pub ts: Option<f64>,
    /// Duration \[s\].
    pub duration: Option<f64>,
}

/// Reads and resolves a scenario given as text (`origin` names it in messages; `base` resolves
/// its file names).
pub fn load_scenario(text: &str, origin: &str, base: &Path, over: Overrides) -> Result<Scenario> {
    let mut file = ScenarioFile::from_toml_str(text).with_context(|| origin.to_string())?;
    if let Some(ts) = over.ts {
        file.ts = ts;
    }
    if let Some(d) = over.duration {
        file.duration = d;
    }
    file.check_timing().with_context(|| origin.to_string())?;
    let robot = crate::load_robot(&resolve(base, &file.robot))?;
    let model = match &file.model {
        Some(m) => crate::load_robot(&resolve(base, m))?,
        None => robot.clone(),
    };
    let plant = match &file.calibration {
        Some(c) => calibrate(&robot, c).with_context(|| format!("{origin}: calibration"))?,
        None => robot.clone(),
    };
    let desired = match &file.path {
        Some(p) => {
            let spec = super::plan::read_path(&resolve(base, p), model.home(), None, 1.0, Limits::default())?;
            Some(Plan::new(&spec, file.ts).with_context(|| p.to_string())?)
        }
        None => None,
    };
    let torques = match &file.controller {
        ControllerEntry::OpenLoop(c) => Some(read_torques(&resolve(base, &c.torques), model.n_legs())?),
        _ => None,
    };
    file.resolve(plant, model, desired, torques).with_context(|| origin.to_string())
}

/// Runs a scenario given as text and writes its outputs into `out`.
pub fn run_scenario(
    text: &str,
    origin: &str,
    base: &Path,
    out: &Path,
) -> Result<(Summary, Vec<String>, std::sync::Arc<Robot>)> {
    let scenario = load_scenario(text, origin, base, Overrides::default())?;
    let n = scenario.model.n_legs();
    let steps = (scenario.duration / scenario.ts).round() as u64;
    let progress = crate::output::progress::bar(origin, steps, "periods");
    let mut sink = Collect {
        n,
        names: Vec::new(),
        t: Vec::new(),
        desired: Vec::new(),
        truth: Vec::new(),
        q: Vec::new(),
        dq: Vec::new(),
        est: vec![Vec::new(); scenario.estimators.len()],
        torques: Vec::new(),
        progress,
    };
    let scenario = std::sync::Arc::new(scenario);
    let summary = simulate(scenario.clone(), &mut sink).with_context(|| origin.to_string())?;
    if let Some(p) = &sink.progress {
        p.finish_and_clear();
    }
    sink.names = summary.estimators.iter().map(|e| e.name.clone()).collect();
    write_dir_atomic(out, |dir| {
        write_outputs(&sink, &summary, dir, origin, &scenario.plant, &scenario.faults)
    })?;
    Ok((summary, sink.names.clone(), scenario.model.clone()))
}

fn write_outputs(
    c: &Collect,
    summary: &Summary,
    out: &Path,
    origin: &str,
    plant: &Robot,
    faults: &[parakin::simulation::Fault],
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let n = c.n;
    if !c.desired.is_empty() {
        write_series(
            &out.join("trajectory.csv"),
            &s(&["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"]),
            &c.t,
            |k| {
                let d = &c.desired[k];
                d.pose.iter().chain(d.velocity.iter()).chain(d.acceleration.iter())
            },
        )?;
    }
    write_series(&out.join("true.csv"), &s(&["t", "x", "y", "psi", "vx", "vy", "omega"]), &c.t, |k| {
        c.truth[k].pose.iter().chain(c.truth[k].velocity.iter())
    })?;
    let mut h = vec!["t".to_string()];
    h.extend(numbered("q", n));
    h.extend(numbered("dq", n));
    write_series(&out.join("joints.csv"), &h, &c.t, |k| {
        c.q[k * n..(k + 1) * n].iter().chain(&c.dq[k * n..(k + 1) * n])
    })?;
    for (name, est) in c.names.iter().zip(&c.est) {
        write_rows(
            &out.join(format!("poses-{name}.csv")),
            &s(&["t", "x", "y", "psi", "status"]),
            c.t.len(),
            |k, line| {
                let (p, status) = &est[k];
                line.num(c.t[k]).num(p.x).num(p.y).num(p.z);
                line.display(status);
            },
        )?;
    }
    let mut h = vec!["t".to_string()];
    h.extend(numbered("u", n));
    write_series(&out.join("torques.csv"), &h, &c.t, |k| &c.torques[k * n..(k + 1) * n])?;
    let json = serde_json::to_string_pretty(summary)?;
    write_atomic(&out.join("summary.json"), |w| Ok(w.write_all(json.as_bytes())?))?;
    let charts = charts(c, plant, faults);
    let mut inline = Vec::new();
    for (file, title, x_label, panels, equal) in &charts {
        // rendered once: the .svg file and the report's inline copy are the same text
        let svg = svg_string(title, x_label, panels, chart_size(panels.len(), *equal), *equal)?;
        write_atomic(&out.join(file), |w| Ok(w.write_all(svg.as_bytes())?))?;
        inline.push((title.clone(), svg));
    }
    let rapids =
        motion_stretches(&c.desired).into_iter().filter(|s| s.dashed).map(|s| s.points).collect::<Vec<_>>();
    let anim = Animation {
        rapids,
        t: c.t.clone(),
        poses: c.truth.iter().map(|x| x.pose).collect(),
        path: c.desired.iter().map(|d| (d.pose.x, d.pose.y)).collect(),
    };
    write_report(&out.join("report.html"), &format!("parakin: {origin}"), plant, summary, &inline, &anim)
}

/// The desired path cut where its motion changes between rapid (G0) and the rest: the cutting
/// stretches solid in the first colour (one legend entry "desired"), the rapids dashed grey
/// ("desired: rapid (G0)"). Neighbouring stretches share their joining point.
fn motion_stretches(desired: &[TrajectorySample]) -> Vec<Series> {
    let mut out: Vec<Series> = Vec::new();
    let (mut named_feed, mut named_rapid) = (false, false);
    let mut k = 0;
    while k < desired.len() {
        let rapid = desired[k].motion == parakin::trajectory::Motion::Rapid;
        let mut j = k;
        while j < desired.len() && (desired[j].motion == parakin::trajectory::Motion::Rapid) == rapid {
            j += 1;
        }
        let end = (j + 1).min(desired.len());
        let points: Vec<(f64, f64)> = desired[k..end].iter().map(|d| (d.pose.x, d.pose.y)).collect();
        let name = match (rapid, named_feed, named_rapid) {
            (false, false, _) => "desired",
            (true, _, false) => "desired: rapid (G0)",
            _ => "",
        };
        named_feed |= !rapid;
        named_rapid |= rapid;
        out.push(Series { name: name.into(), points, dashed: rapid, color: Some(if rapid { 7 } else { 0 }) });
        k = j;
    }
    out
}

type Chart = (String, String, String, Vec<Panel>, bool);

/// The run's charts: path in the plane (Figs. 3/7), kinematic components (Fig. 4), errors of each
/// estimator against the true and the desired pose (Figs. 8–9), desired against computed (Fig. 10),
/// drive angles and torques with their limits.
fn charts(c: &Collect, plant: &Robot, faults: &[parakin::simulation::Fault]) -> Vec<Chart> {
    let series_t = |name: &str, f: &dyn Fn(usize) -> f64| {
        Series::new(name, c.t.iter().enumerate().map(|(k, t)| (*t, f(k))).collect())
    };
    let mut out = Vec::new();
    let mut path = Vec::new();
    if !c.desired.is_empty() {
        // the desired path as solid stretches where it cuts (feeds, blends, dwells) and dashed
        // grey ones for the rapid moves (G0)
        path.extend(motion_stretches(&c.desired));
    }
    path.push(colored(
        Series::new("true (plant)", c.truth.iter().map(|x| (x.pose.x, x.pose.y)).collect()),
        TRUE_COLOR,
    ));
    for (i, (name, est)) in c.names.iter().zip(&c.est).enumerate() {
        path.push(colored(
            Series::new(format!("estimate: {name}"), est.iter().map(|(p, _)| (p.x, p.y)).collect()),
            estimator_color(i),
        ));
    }
    out.push((
        "path.svg".into(),
        "Path in the plane".into(),
        "x [m]".into(),
        vec![Panel { title: String::new(), y_label: "y [m]".into(), series: path }],
        true,
    ));
    if !c.desired.is_empty() {
        let d = &c.desired;
        // one unit per axis: the translation (x, y) and the rotation (psi) in panels of their own
        let xy = |title: &str,
                  names: [&str; 2],
                  unit: &str,
                  f: &dyn Fn(&TrajectorySample) -> parakin::Pose| Panel {
            title: title.into(),
            y_label: format!("{}, {} {unit}", names[0], names[1]),
            series: vec![series_t(names[0], &|k| f(&d[k]).x), series_t(names[1], &|k| f(&d[k]).y)],
        };
        let rot =
            |title: &str, name: &str, unit: &str, f: &dyn Fn(&TrajectorySample) -> parakin::Pose| Panel {
                title: title.into(),
                y_label: format!("{name} {unit}"),
                series: vec![colored(series_t(name, &|k| f(&d[k]).z), DESIRED_COLOR)],
            };
        out.push((
            "kinematics.svg".into(),
            "Desired trajectory: positions, velocities, accelerations".into(),
            "t [s]".into(),
            vec![
                xy("position", ["x", "y"], "[m]", &|s| s.pose),
                rot("orientation", "psi", "[rad]", &|s| s.pose),
                xy("velocity", ["vx", "vy"], "[m/s]", &|s| s.velocity),
                rot("angular velocity", "omega", "[rad/s]", &|s| s.velocity),
                xy("acceleration", ["ax", "ay"], "[m/s^2]", &|s| s.acceleration),
                rot("angular acceleration", "alpha", "[rad/s^2]", &|s| s.acceleration),
            ],
            false,
        ));
    }
    let mut panels = vec![
        Panel {
            title: "position error against the true pose".into(),
            y_label: "|x^ - x| [mm]".into(),
            series: Vec::new(),
        },
        Panel {
            title: "orientation error against the true pose".into(),
            y_label: "psi^ - psi [mrad]".into(),
            series: Vec::new(),
        },
    ];
    if !c.desired.is_empty() {
        panels.push(Panel {
            title: "position error against the desired pose".into(),
            y_label: "|x^ - x_d| [mm]".into(),
            series: Vec::new(),
        });
        panels.push(Panel {
            title: "orientation error against the desired pose".into(),
            y_label: "psi^ - psi_d [mrad]".into(),
            series: Vec::new(),
        });
    }
    for (i, (name, est)) in c.names.iter().zip(&c.est).enumerate() {
        let col = estimator_color(i);
        panels[0]
            .series
            .push(colored(series_t(name, &|k| (est[k].0.xy() - c.truth[k].pose.xy()).norm() * 1e3), col));
        panels[1].series.push(colored(
            series_t(name, &|k| parakin::wrap_angle(est[k].0.z - c.truth[k].pose.z) * 1e3),
            col,
        ));
        if !c.desired.is_empty() {
            panels[2].series.push(colored(
                series_t(name, &|k| (est[k].0.xy() - c.desired[k].pose.xy()).norm() * 1e3),
                col,
            ));
            panels[3].series.push(colored(
                series_t(name, &|k| parakin::wrap_angle(est[k].0.z - c.desired[k].pose.z) * 1e3),
                col,
            ));
        }
    }
    // a marker at each injected fault's time, across each panel's range
    for p in &mut panels {
        let (lo, hi) = p
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() && hi.is_finite() {
            for f in faults {
                let mut marker = Series::new(
                    format!("fault on q{} at {} s", f.drive + 1, f.time),
                    vec![(f.time, lo), (f.time, hi)],
                );
                marker.dashed = true;
                p.series.push(colored(marker, FAULT_COLOR));
            }
        }
    }
    out.push(("errors.svg".into(), "Errors of the direct kinematics".into(), "t [s]".into(), panels, false));
    if !c.desired.is_empty() {
        let mut p = Vec::new();
        for (label, idx, unit) in [("x", 0usize, "[m]"), ("y", 1, "[m]"), ("psi", 2, "[rad]")] {
            let mut series = vec![colored(series_t("desired", &|k| c.desired[k].pose[idx]), DESIRED_COLOR)];
            for (i, (name, est)) in c.names.iter().zip(&c.est).enumerate() {
                series.push(colored(
                    series_t(&format!("computed: {name}"), &|k| est[k].0[idx]),
                    estimator_color(i),
                ));
            }
            p.push(Panel { title: label.into(), y_label: format!("{label} {unit}"), series });
        }
        out.push((
            "tracking.svg".into(),
            "Desired against computed trajectory".into(),
            "t [s]".into(),
            p,
            false,
        ));
    }
    let mut angles =
        Panel { title: "measured drive angles".into(), y_label: "q [rad]".into(), series: Vec::new() };
    let mut torques = Panel {
        title: "drive torques (dashed: limits)".into(),
        y_label: "u [N m]".into(),
        series: Vec::new(),
    };
    for i in 0..c.n {
        angles.series.push(series_t(&format!("q{}", i + 1), &|k| c.q[k * c.n + i]));
        torques.series.push(series_t(&format!("u{}", i + 1), &|k| c.torques[k * c.n + i]));
    }
    let lim = plant.legs().iter().map(|l| l.dynamics.torque_limit).fold(0.0, f64::max);
    let (t0, t1) = (c.t.first().copied().unwrap_or(0.0), c.t.last().copied().unwrap_or(0.0));
    let peak = c.torques.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    let limits = torque_limit_series(lim, peak, t0, t1);
    if limits.is_empty() {
        torques.title = format!("drive torques (the limits, +-{lim} N m, are far off this scale)");
    }
    torques.series.extend(limits);
    out.push(("drives.svg".into(), "Drives".into(), "t [s]".into(), vec![angles, torques], false));
    out
}

/// Palette places: the desired path, the plant, then one per estimator (the same in every plot).
const DESIRED_COLOR: usize = 0;
const TRUE_COLOR: usize = 1;
/// The injected faults' markers.
const FAULT_COLOR: usize = 7;

fn estimator_color(i: usize) -> usize {
    2 + i % 5
}

fn colored(mut s: Series, color: usize) -> Series {
    s.color = Some(color);
    s
}

/// The dashed torque-limit lines, drawn only where the torques come within half of the limit:
/// otherwise they would squash torques of a few N m into a flat line at the scale of +-15.
fn torque_limit_series(limit: f64, peak: f64, t0: f64, t1: f64) -> Vec<Series> {
    if !(peak >= 0.5 * limit) {
        return Vec::new();
    }
    [("+limit", limit), ("-limit", -limit)]
        .into_iter()
        .map(|(name, v)| Series {
            name: name.into(),
            points: vec![(t0, v), (t1, v)],
            dashed: true,
            color: Some(7),
        })
        .collect()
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
    println!(
        "wrote {}: true.csv, joints.csv, poses-*.csv, torques.csv, summary.json, the plots (*.svg) and report.html",
        args.output.display()
    );
    Ok(())
}

/// A table a person can read in ten seconds.
pub fn print_summary(case: &str, s: &Summary) {
    println!("{case}: {} periods of {} s", s.steps, s.ts);
    // two header lines whose columns sit over the numbers (11 wide each)
    println!(
        "  {:<14} {:^33}   {:^33} {:>11} {:>8}",
        "", "max error vs true", "max error vs desired", "mean step", ""
    );
    println!(
        "  {:<14} {:>11}{:>11}{:>11}   {:>11}{:>11}{:>11} {:>11} {:>8}",
        "estimator", "x [mm]", "y [mm]", "psi [mrad]", "x [mm]", "y [mm]", "psi [mrad]", "[ns]", "flagged"
    );
    for e in &s.estimators {
        let f = |v: &[f64; 3]| format!("{:11.4}{:11.4}{:11.4}", v[0] * 1e3, v[1] * 1e3, v[2] * 1e3);
        let d = e.max_error_desired.as_ref().map_or_else(|| format!("{:>33}", "-"), f);
        println!(
            "  {:<14} {}   {} {:>11.0} {:>8}",
            e.name,
            f(&e.max_error_true),
            d,
            e.mean_step_ns,
            e.flagged
        );
    }
    for e in &s.estimators {
        if let (Some(t), Some(err)) = (e.fault_detected_after, &e.max_error_after_fault) {
            let isolated = e.isolated_drive.map_or(String::new(), |d| format!(", q{d} isolated"));
            println!(
                "  {:<14} fault detected {:.4} s after it began{isolated}; from then, max error x {:.4} mm, y {:.4} mm, psi {:.4} mrad",
                e.name,
                t,
                err[0] * 1e3,
                err[1] * 1e3,
                err[2] * 1e3
            );
        } else if let Some(err) = &e.max_error_after_fault {
            println!(
                "  {:<14} fault not detected; from its start, max error x {:.4} mm, y {:.4} mm, psi {:.4} mrad",
                e.name,
                err[0] * 1e3,
                err[1] * 1e3,
                err[2] * 1e3
            );
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_limits_are_drawn_only_where_the_torques_come_near() {
        assert!(torque_limit_series(15.0, 1.8, 0.0, 1.0).is_empty());
        let l = torque_limit_series(15.0, 9.0, 0.0, 1.0);
        assert_eq!(l.len(), 2);
        assert!(l.iter().all(|s| s.dashed) && l[0].points[0].1 == 15.0 && l[1].points[1].1 == -15.0);
    }

    #[test]
    fn every_estimator_keeps_its_colour() {
        // places 2..6, never the desired path's or the plant's
        let c: Vec<usize> = (0..5).map(estimator_color).collect();
        assert_eq!(c, [2, 3, 4, 5, 6]);
        assert!(!c.contains(&DESIRED_COLOR) && !c.contains(&TRUE_COLOR));
    }
}
