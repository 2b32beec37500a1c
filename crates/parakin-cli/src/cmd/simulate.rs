//! `parakin simulate SCENARIO.toml --output DIR`: runs a scenario and writes trajectory.csv
//! (desired), true.csv (plant poses with velocities), joints.csv (measured), `poses-<estimator>.csv`,
//! torques.csv and summary.json. Relative file names in the scenario are relative to it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use parakin::direct::Status;
use parakin::dynamics::State;
use parakin::simulation::{Record, Scenario, Simulation, Sink, Summary};
use parakin::trajectory::TrajectorySample;
use parakin::{Pose, Robot};

use super::numbered;
use crate::output::plots::{Panel, Series, chart_size, svg_string};
use crate::output::report::{Animation, write_report};
use crate::output::{AtomicFile, write_atomic, write_dir_atomic};
use parakin::files::table::{CsvLine, write_header};

/// Control periods kept for the plots and the report. The per-drive values are flat, n per
/// period: about 300 bytes a period for the paper's robot and three estimators.
#[derive(Debug, Clone, Default)]
struct Kept {
    n: usize,
    t: Vec<f64>,
    desired: Vec<TrajectorySample>,
    truth: Vec<State>,
    q: Vec<f64>,
    dq: Vec<f64>,
    est: Vec<Vec<(Pose, Status)>>,
    torques: Vec<f64>,
}

impl Kept {
    fn new(n: usize, estimators: usize) -> Self {
        Self { n, est: vec![Vec::new(); estimators], ..Self::default() }
    }

    fn len(&self) -> usize {
        self.t.len()
    }

    /// The series `name` of `f(k)`, the value at kept period `k`, over the kept periods' times.
    fn over_time(&self, name: &str, f: &dyn Fn(usize) -> f64) -> Series {
        Series::new(name, self.t.iter().enumerate().map(|(k, t)| (*t, f(k))).collect())
    }

    fn push(&mut self, r: &Record<'_>) {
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
    }

    /// Period `k` of `other`.
    fn push_from(&mut self, other: &Kept, k: usize) {
        let n = self.n;
        self.t.push(other.t[k]);
        if let Some(d) = other.desired.get(k) {
            self.desired.push(*d);
        }
        self.truth.push(other.truth[k]);
        self.q.extend_from_slice(&other.q[k * n..(k + 1) * n]);
        self.dq.extend_from_slice(&other.dq[k * n..(k + 1) * n]);
        for (mine, theirs) in self.est.iter_mut().zip(&other.est) {
            mine.push(theirs[k]);
        }
        self.torques.extend_from_slice(&other.torques[k * n..(k + 1) * n]);
    }

    fn clear(&mut self) {
        self.t.clear();
        self.desired.clear();
        self.truth.clear();
        self.q.clear();
        self.dq.clear();
        self.est.iter_mut().for_each(Vec::clear);
        self.torques.clear();
    }

    /// Every quantity a plot draws (or an error between two of them) at period `k`, into `out`.
    fn quantities(&self, k: usize, out: &mut Vec<f64>) {
        let n = self.n;
        out.clear();
        let truth = &self.truth[k];
        out.extend(truth.pose.iter().chain(truth.velocity.iter()));
        let d = self.desired.get(k);
        if let Some(d) = d {
            out.extend(d.pose.iter().chain(d.velocity.iter()).chain(d.acceleration.iter()));
        }
        // the components of a difference, and its distance in the plane (the error plots' |x^ - x|)
        let diff = |a: &Pose, b: &Pose| {
            [a.x - b.x, a.y - b.y, parakin::wrap_angle(a.z - b.z), (a.xy() - b.xy()).norm()]
        };
        if let Some(d) = d {
            out.extend(diff(&truth.pose, &d.pose));
        }
        for e in &self.est {
            let p = &e[k].0;
            out.extend(p.iter());
            out.extend(diff(p, &truth.pose));
            if let Some(d) = d {
                out.extend(diff(p, &d.pose));
            }
        }
        out.extend(&self.q[k * n..(k + 1) * n]);
        out.extend(&self.dq[k * n..(k + 1) * n]);
        out.extend(&self.torques[k * n..(k + 1) * n]);
    }
}

/// Runs of up to this many periods are kept whole for the plots and the report; longer ones are
/// reduced as they run to [`BUCKETS`] stretches of periods, each keeping its first and last
/// period and those where any plotted quantity is lowest or highest, so that every peak a plot
/// can show stays and memory does not grow with the run.
const KEEP_WHOLE: usize = 100_000;
/// Stretches of a long run (about one a pixel column of a plot).
const BUCKETS: usize = 1024;

/// A CSV file of a run, its header written: filled as the run goes, renamed into place at the end.
fn csv_file(path: &Path, header: &[String]) -> Result<AtomicFile> {
    let mut f = AtomicFile::create(path)?;
    write_header(f.writer(), header)?;
    Ok(f)
}

/// The CSV files of a run, written as it runs (each under a temporary name, renamed at the end).
struct Files {
    trajectory: Option<AtomicFile>,
    truth: AtomicFile,
    joints: AtomicFile,
    poses: Vec<AtomicFile>,
    torques: AtomicFile,
    line: CsvLine,
    dir: PathBuf,
}

impl Files {
    fn open(dir: &Path, n: usize, names: &[String]) -> Result<Self> {
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        let mut joints = vec!["t".to_string()];
        joints.extend(numbered("q", n));
        joints.extend(numbered("dq", n));
        let mut torques = vec!["t".to_string()];
        torques.extend(numbered("u", n));
        Ok(Self {
            trajectory: None,
            truth: csv_file(&dir.join("true.csv"), &s(&["t", "x", "y", "psi", "vx", "vy", "omega"]))?,
            joints: csv_file(&dir.join("joints.csv"), &joints)?,
            poses: names
                .iter()
                .map(|name| {
                    csv_file(&dir.join(format!("poses-{name}.csv")), &s(&["t", "x", "y", "psi", "status"]))
                })
                .collect::<Result<_>>()?,
            torques: csv_file(&dir.join("torques.csv"), &torques)?,
            line: CsvLine::default(),
            dir: dir.to_path_buf(),
        })
    }

    fn write(&mut self, r: &Record<'_>) -> Result<()> {
        let line = &mut self.line;
        if let Some(d) = r.desired {
            if self.trajectory.is_none() {
                let header =
                    ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"].map(String::from);
                self.trajectory = Some(csv_file(&self.dir.join("trajectory.csv"), &header)?);
            }
            line.num(r.t);
            d.pose
                .iter()
                .chain(d.velocity.iter())
                .chain(d.acceleration.iter())
                .for_each(|v| _ = line.num(*v));
            line.end(self.trajectory.as_mut().expect("just opened").writer())?;
        }
        line.num(r.t);
        r.plant.pose.iter().chain(r.plant.velocity.iter()).for_each(|v| _ = line.num(*v));
        line.end(self.truth.writer())?;
        line.num(r.t);
        r.q.iter().chain(r.dq).for_each(|v| _ = line.num(*v));
        line.end(self.joints.writer())?;
        for (file, (p, status)) in self.poses.iter_mut().zip(r.estimates) {
            line.num(r.t).num(p.x).num(p.y).num(p.z).display(status);
            line.end(file.writer())?;
        }
        line.num(r.t);
        r.torques.iter().for_each(|v| _ = line.num(*v));
        Ok(line.end(self.torques.writer())?)
    }

    fn finish(self) -> Result<()> {
        for f in self
            .trajectory
            .into_iter()
            .chain([self.truth, self.joints])
            .chain(self.poses)
            .chain([self.torques])
        {
            f.finish()?;
        }
        Ok(())
    }
}

/// Per quantity in a stretch: its lowest value and period, its highest value and period.
type Extremes = (f64, usize, f64, usize);

/// Receives every control period: writes it to the CSV files and keeps it (or, in a long run,
/// what its plots need of it).
struct Collect {
    names: Vec<String>,
    kept: Kept,
    /// A long run: the current stretch, and its length in periods (0: keep every period).
    bucket: Kept,
    bucket_len: usize,
    files: Option<Files>,
    error: Option<anyhow::Error>,
    progress: Option<crate::output::progress::Progress>,
    scratch: (Vec<f64>, Vec<Extremes>),
}

impl Collect {
    /// Keeps the stretch's first and last periods, and per quantity its lowest and highest,
    /// and where the motion or an estimator's status changes.
    fn flush(&mut self) {
        let b = &self.bucket;
        if b.len() == 0 {
            return;
        }
        let (values, extremes) = &mut self.scratch;
        extremes.clear();
        let mut keep = vec![0, b.len() - 1];
        let (mut motion_changed, mut status_changed) = (false, vec![false; b.est.len()]);
        for k in 0..b.len() {
            b.quantities(k, values);
            if extremes.is_empty() {
                extremes.extend(values.iter().map(|&v| (v, k, v, k)));
            }
            for (e, &v) in extremes.iter_mut().zip(values.iter()) {
                if v < e.0 {
                    (e.0, e.1) = (v, k);
                }
                if v > e.2 {
                    (e.2, e.3) = (v, k);
                }
            }
            // the first change of the motion and of each estimator's status in the stretch (a
            // status that flickers would otherwise keep every period)
            if k > 0 {
                if !motion_changed
                    && b.desired.get(k).map(|d| d.motion) != b.desired.get(k - 1).map(|d| d.motion)
                {
                    motion_changed = true;
                    keep.extend([k - 1, k]);
                }
                for (e, seen) in b.est.iter().zip(status_changed.iter_mut()) {
                    if !*seen && e[k].1.is_ok() != e[k - 1].1.is_ok() {
                        *seen = true;
                        keep.extend([k - 1, k]);
                    }
                }
            }
        }
        keep.extend(extremes.iter().flat_map(|e| [e.1, e.3]));
        keep.sort_unstable();
        keep.dedup();
        for k in keep {
            self.kept.push_from(&self.bucket, k);
        }
        self.bucket.clear();
    }
}

impl Sink for Collect {
    fn record(&mut self, r: &Record<'_>) {
        if let (Some(f), None) = (self.files.as_mut(), &self.error)
            && let Err(e) = f.write(r)
        {
            self.error = Some(e);
        }
        if self.bucket_len == 0 {
            self.kept.push(r);
        } else {
            self.bucket.push(r);
            if self.bucket.len() >= self.bucket_len {
                self.flush();
            }
        }
        if let Some(p) = &self.progress {
            p.set_position(r.k);
        }
    }
}

pub use parakin::files::{Overrides, resolve};

/// Reads and resolves a scenario given as text (`origin` names it in messages; `base` resolves
/// its file names); the G-code reader's notes on its path go to stderr.
pub fn load_scenario(text: &str, origin: &str, base: &Path, over: Overrides) -> Result<Scenario> {
    parakin::files::load_scenario(text, origin, base, over, &mut |w| eprintln!("parakin: warning: {w}"))
        .map_err(super::plan::file_error)
}

/// Runs a scenario given as text and writes its outputs into `out`: the CSV files as it runs,
/// then the summary, the plots and the report.
pub fn run_scenario(
    text: &str,
    origin: &str,
    base: &Path,
    out: &Path,
) -> Result<(Summary, std::sync::Arc<Scenario>)> {
    run_scenario_with(text, origin, base, out, Overrides::default())
}

/// [`run_scenario`] with some of the scenario's keys overridden. Returns the summary and the
/// scenario as it ran (its plant and model robots, ...).
pub fn run_scenario_with(
    text: &str,
    origin: &str,
    base: &Path,
    out: &Path,
    over: Overrides,
) -> Result<(Summary, std::sync::Arc<Scenario>)> {
    let scenario = std::sync::Arc::new(load_scenario(text, origin, base, over)?);
    let n = scenario.model.n_legs();
    let mut sim = Simulation::new(scenario.clone()).with_context(|| origin.to_string())?;
    let steps = sim.steps();
    let periods = steps as usize + 1;
    let names = sim.names().to_vec();
    let mut summary = None;
    write_dir_atomic(out, |dir| {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let mut sink = Collect {
            names: names.clone(),
            kept: Kept::new(n, names.len()),
            bucket: Kept::new(n, names.len()),
            bucket_len: if periods <= KEEP_WHOLE { 0 } else { periods.div_ceil(BUCKETS) },
            files: Some(Files::open(dir, n, &names)?),
            error: None,
            progress: Some(crate::output::progress::bar(origin, steps, "periods")),
            scratch: (Vec::new(), Vec::new()),
        };
        let ran = (|| -> Result<()> {
            for k in 0..=steps {
                sim.control(k, &mut sink)?;
                if k < steps {
                    sim.advance(k)?;
                }
            }
            Ok(())
        })()
        .with_context(|| origin.to_string());
        if let Some(p) = sink.progress.take() {
            p.finish();
        }
        ran?;
        if let Some(e) = sink.error.take() {
            return Err(e);
        }
        sink.flush();
        sink.files.take().expect("the files are open").finish()?;
        let s = sim.summary();
        write_outputs(&sink, &s, dir, origin, &scenario.plant, &scenario.faults)?;
        summary = Some(s);
        Ok(())
    })?;
    Ok((summary.expect("a finished run has its summary"), scenario))
}

fn write_outputs(
    collect: &Collect,
    summary: &Summary,
    out: &Path,
    origin: &str,
    plant: &Robot,
    faults: &[parakin::simulation::Fault],
) -> Result<()> {
    let c = &collect.kept;
    let json = serde_json::to_string_pretty(summary)?;
    write_atomic(&out.join("summary.json"), |w| Ok(w.write_all(json.as_bytes())?))?;
    let charts = charts(c, &collect.names, plant, faults);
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
/// drive angles and torques with their limits. Those of the desired trajectory only where the run
/// has one.
fn charts(c: &Kept, names: &[String], plant: &Robot, faults: &[parakin::simulation::Fault]) -> Vec<Chart> {
    let mut out = vec![path_chart(c, names)];
    out.extend(kinematics_chart(c));
    out.push(errors_chart(c, names, faults));
    out.extend(tracking_chart(c, names, faults));
    out.push(drives_chart(c, plant, faults));
    out
}

/// The path in the plane: the desired one (if any), the plant's, and each estimator's.
fn path_chart(c: &Kept, names: &[String]) -> Chart {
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
    for (i, (name, est)) in names.iter().zip(&c.est).enumerate() {
        path.push(colored(
            Series::new(format!("estimate: {name}"), est.iter().map(|(p, _)| (p.x, p.y)).collect()),
            estimator_color(i),
        ));
    }
    (
        "path.svg".into(),
        "Path in the plane".into(),
        "x [m]".into(),
        vec![Panel { title: String::new(), y_label: "y [m]".into(), series: path }],
        true,
    )
}

/// The desired trajectory's positions, velocities and accelerations (none without one).
fn kinematics_chart(c: &Kept) -> Option<Chart> {
    if c.desired.is_empty() {
        return None;
    }
    let d = &c.desired;
    // one unit per axis: the translation (x, y) and the rotation (psi) in panels of their own
    let xy =
        |title: &str, names: [&str; 2], unit: &str, f: &dyn Fn(&TrajectorySample) -> parakin::Pose| Panel {
            title: title.into(),
            y_label: format!("{}, {} {unit}", names[0], names[1]),
            series: vec![c.over_time(names[0], &|k| f(&d[k]).x), c.over_time(names[1], &|k| f(&d[k]).y)],
        };
    let rot = |title: &str, name: &str, unit: &str, f: &dyn Fn(&TrajectorySample) -> parakin::Pose| Panel {
        title: title.into(),
        y_label: format!("{name} {unit}"),
        series: vec![colored(c.over_time(name, &|k| f(&d[k]).z), DESIRED_COLOR)],
    };
    Some((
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
    ))
}

/// Each estimator's position and orientation errors against the true pose, and against the
/// desired one where the run has it, with the injected faults marked.
fn errors_chart(c: &Kept, names: &[String], faults: &[parakin::simulation::Fault]) -> Chart {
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
    for (i, (name, est)) in names.iter().zip(&c.est).enumerate() {
        let col = estimator_color(i);
        panels[0]
            .series
            .push(colored(c.over_time(name, &|k| (est[k].0.xy() - c.truth[k].pose.xy()).norm() * 1e3), col));
        panels[1].series.push(colored(
            c.over_time(name, &|k| parakin::wrap_angle(est[k].0.z - c.truth[k].pose.z) * 1e3),
            col,
        ));
        if !c.desired.is_empty() {
            panels[2].series.push(colored(
                c.over_time(name, &|k| (est[k].0.xy() - c.desired[k].pose.xy()).norm() * 1e3),
                col,
            ));
            panels[3].series.push(colored(
                c.over_time(name, &|k| parakin::wrap_angle(est[k].0.z - c.desired[k].pose.z) * 1e3),
                col,
            ));
        }
    }
    mark_faults(&mut panels, faults);
    ("errors.svg".into(), "Errors of the direct kinematics".into(), "t [s]".into(), panels, false)
}

/// A marker at each injected fault's time, across each panel's range (none in a panel without
/// finite values).
fn mark_faults(panels: &mut [Panel], faults: &[parakin::simulation::Fault]) {
    for p in panels {
        let (lo, hi) = p
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.1))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
        if lo.is_finite() && hi.is_finite() {
            for f in faults {
                let mut marker = Series::new(
                    format!("fault on q{} at {} s", f.drive + 1, parakin::Readable(f.time)),
                    vec![(f.time, lo), (f.time, hi)],
                );
                marker.dashed = true;
                p.series.push(colored(marker, FAULT_COLOR));
            }
        }
    }
}

/// The desired pose against each estimator's, per component (none without a desired trajectory).
fn tracking_chart(c: &Kept, names: &[String], faults: &[parakin::simulation::Fault]) -> Option<Chart> {
    if c.desired.is_empty() {
        return None;
    }
    let mut p = Vec::new();
    for (label, idx, unit) in [("x", 0usize, "[m]"), ("y", 1, "[m]"), ("psi", 2, "[rad]")] {
        let mut series = vec![colored(c.over_time("desired", &|k| c.desired[k].pose[idx]), DESIRED_COLOR)];
        for (i, (name, est)) in names.iter().zip(&c.est).enumerate() {
            series.push(colored(
                c.over_time(&format!("computed: {name}"), &|k| est[k].0[idx]),
                estimator_color(i),
            ));
        }
        p.push(Panel { title: label.into(), y_label: format!("{label} {unit}"), series });
    }
    mark_faults(&mut p, faults);
    Some(("tracking.svg".into(), "Desired against computed trajectory".into(), "t [s]".into(), p, false))
}

/// The measured drive angles, and the drive torques with the plant's limits where they come near;
/// the faults' times marked on both.
fn drives_chart(c: &Kept, plant: &Robot, faults: &[parakin::simulation::Fault]) -> Chart {
    let mut angles =
        Panel { title: "measured drive angles".into(), y_label: "q [rad]".into(), series: Vec::new() };
    let mut torques = Panel {
        title: "drive torques (dashed: limits)".into(),
        y_label: "u [N m]".into(),
        series: Vec::new(),
    };
    for i in 0..c.n {
        angles.series.push(c.over_time(&format!("q{}", i + 1), &|k| c.q[k * c.n + i]));
        torques.series.push(c.over_time(&format!("u{}", i + 1), &|k| c.torques[k * c.n + i]));
    }
    let lim = plant.legs().iter().map(|l| l.dynamics.torque_limit).fold(0.0, f64::max);
    let (t0, t1) = (c.t.first().copied().unwrap_or(0.0), c.t.last().copied().unwrap_or(0.0));
    let peak = c.torques.iter().fold(0.0f64, |m, u| m.max(u.abs()));
    let limits = torque_limit_series(lim, peak, t0, t1);
    if limits.is_empty() {
        torques.title = format!("drive torques (the limits, +-{lim} N m, are far off this scale)");
    }
    torques.series.extend(limits);
    let mut panels = vec![angles, torques];
    mark_faults(&mut panels, faults);
    ("drives.svg".into(), "Drives".into(), "t [s]".into(), panels, false)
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

/// `parakin simulate` of a scenario without `[calibrate]`: runs it into `out` and prints its
/// summary (`cmd::scenario` decides).
pub fn run_text(text: &str, origin: &str, base: &Path, out: &Path) -> Result<()> {
    let (summary, _) = run_scenario(text, origin, base, out)?;
    print_summary(origin, &summary);
    let trajectory = if out.join("trajectory.csv").exists() { "trajectory.csv, " } else { "" };
    let poses = if summary.estimators.is_empty() { "" } else { "poses-*.csv, " };
    println!(
        "wrote {}: {trajectory}true.csv, joints.csv, {poses}torques.csv, summary.json, the plots (*.svg) and report.html",
        out.display()
    );
    Ok(())
}

/// Each estimator's largest errors against the true pose with the nominal and the calibrated
/// model.
pub fn print_before_after(before: &Summary, after: &Summary) {
    println!("  error vs true, nominal -> calibrated model (max; RMS):");
    for (b, a) in before.estimators.iter().zip(&after.estimators) {
        let part = |k: usize, scale: f64, unit: &str, name: &str| {
            format!(
                "{name} {:.3} -> {:.3} {unit} ({:.3} -> {:.3})",
                b.max_error_true[k] * scale,
                a.max_error_true[k] * scale,
                b.rms_error_true[k] * scale,
                a.rms_error_true[k] * scale
            )
        };
        println!(
            "  {:<12} {}; {}; {}",
            b.name,
            part(0, 1e3, "mm", "x"),
            part(1, 1e3, "mm", "y"),
            part(2, 1e3, "mrad", "psi")
        );
    }
}

/// A table a person can read in ten seconds.
pub fn print_summary(case: &str, s: &Summary) {
    // (`rt` counts the same: N periods, N + 1 control steps)
    println!(
        "{case}: {} periods of {} s ({} control steps, k = 0 to {})",
        s.steps,
        parakin::Readable(s.ts),
        s.steps + 1,
        s.steps
    );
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
    if !s.backlash_crossings.is_empty() {
        println!(
            "  backlash: the motors left their contact and crossed the gap {:?} times (per drive; the arm unpowered meanwhile)",
            s.backlash_crossings
        );
    }
    // a controller saturated most of the run does not control: said loudly, once per drive set
    // (the saturations are counted per control step, N + 1 of them for N periods)
    let steps = (s.steps + 1) as f64;
    let saturated: Vec<String> = s
        .saturations
        .iter()
        .enumerate()
        .filter(|&(_, &c)| c as f64 > SATURATED_SHARE * steps)
        .map(|(i, &c)| format!("drive {} in {:.0} %", i + 1, 100.0 * c as f64 / steps))
        .collect();
    if !saturated.is_empty() {
        eprintln!(
            "parakin: warning: the torques were at their limits most of the run ({} of {} control steps): the controller cannot follow the path; look at the gains (kp, kd) or the torque limits",
            saturated.join(", "),
            s.steps + 1
        );
    }
}

/// The share of a run's periods above which a drive's saturated torque is warned of.
const SATURATED_SHARE: f64 = 0.5;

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

    /// A long run keeps what its plots can show: every one-period spike of any plotted quantity
    /// (here an error spike, a torque spike and a status flip, each in its own stretch), the
    /// first and last periods, and no more than a bounded number of periods whatever the length.
    #[test]
    fn a_long_run_keeps_every_spike_in_bounded_memory() {
        let (n, periods) = (4, 400_000usize);
        let bucket_len = periods.div_ceil(BUCKETS);
        let mut c = Collect {
            names: vec!["a".into(), "b".into()],
            kept: Kept::new(n, 2),
            bucket: Kept::new(n, 2),
            bucket_len,
            files: None,
            error: None,
            progress: None,
            scratch: (Vec::new(), Vec::new()),
        };
        let (err_spike, torque_spike, flip) = (123_457, 250_001, 300_003);
        for k in 0..periods {
            let t = k as f64 * 1e-4;
            let x = Pose::new(0.5 + 0.01 * (t * 3.0).sin(), 0.5, 0.01 * t.cos());
            let d = TrajectorySample {
                t,
                pose: x,
                velocity: Pose::zeros(),
                acceleration: Pose::zeros(),
                segment: 1,
                line: 0,
                motion: parakin::trajectory::Motion::Feed,
            };
            let truth = State { pose: x, velocity: Pose::zeros() };
            let noise = 1e-6 * ((k * 7919) % 101) as f64;
            let spike = if k == err_spike { 1e-3 } else { 0.0 };
            let status = if k == flip { Status::Singular } else { Status::Updated };
            let est = [(x + Pose::new(noise + spike, 0.0, 0.0), Status::Updated), (x, status)];
            let u = [0.1, if k == torque_spike { 9.0 } else { 0.2 }, 0.3, 0.4];
            let q = [t, 2.0 * t, 3.0 * t, 4.0 * t];
            c.record(&Record {
                k: k as u64,
                t,
                desired: Some(&d),
                plant: &truth,
                q: &q,
                dq: &q,
                estimates: &est,
                torques: &u,
            });
        }
        c.flush();
        let kept: Vec<usize> = c.kept.t.iter().map(|t| (t / 1e-4).round() as usize).collect();
        for k in [0, err_spike, torque_spike, flip, periods - 1] {
            assert!(kept.contains(&k), "period {k} kept");
        }
        assert!(kept.windows(2).all(|w| w[0] < w[1]), "in order, once each");
        // two per bucket and quantity at most, and here far fewer: bounded by the buckets
        assert!(c.kept.len() < BUCKETS * 64, "{} periods kept", c.kept.len());
        assert!(c.kept.len() > BUCKETS, "{} periods kept", c.kept.len());
        assert_eq!(c.kept.desired.len(), c.kept.len());
        assert_eq!(c.kept.q.len(), n * c.kept.len());
    }
}
