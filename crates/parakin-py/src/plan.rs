//! `_plan`, the native part of `parakin.plan`: a path file, a G-code program or the demo path
//! planned into columns sampled at `ts`, checked sample by sample against a robot where one is
//! given.

use std::sync::Arc;

use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use parakin::Pose;
use parakin::checks::{RobotCheck, RobotChecker};
use parakin::trajectory::gcode::{GcodeProgram, parse as parse_gcode};
use parakin::trajectory::{Limits, PathSpec, PlanOptions, PlanStream, demo_path};

use crate::arrays::count_arg;
use crate::errors::{PathError, lib_err};
use crate::interrupt::{CHECK_EVERY, interrupted};
use crate::robot::Robot;

/// Plans a path into a trajectory sampled at `ts` (the native part of `parakin.plan`).
///
/// `source` is the path file's or G-code program's text (`gcode` says which) or `demo`;
/// `origin_name` names it in messages. Returns a dict of columns.
#[pyfunction]
#[pyo3(signature = (source, origin_name, gcode, ts, robot = None, limits = None, origin = None, scale = 1.0, stop_at_curvature_jumps = false, max_condition = None, max_samples = parakin::trajectory::SAMPLE_BUDGET as i64, dynamics = false))]
// Python's keywords are this function's parameters (the signature above, which `parakin.plan`
// calls): they are gathered into a PlanRequest at once, whose steps plan the path.
#[allow(clippy::too_many_arguments)]
pub(crate) fn _plan<'py>(
    py: Python<'py>,
    source: &str,
    origin_name: &str,
    gcode: bool,
    ts: f64,
    robot: Option<&Robot>,
    limits: Option<&Bound<'py, PyDict>>,
    origin: Option<(f64, f64)>,
    scale: f64,
    stop_at_curvature_jumps: bool,
    max_condition: Option<f64>,
    max_samples: i64,
    dynamics: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = robot.map(|r| r.inner.clone());
    PlanRequest {
        source,
        origin_name,
        gcode,
        ts,
        robot,
        limits,
        origin,
        scale,
        stop_at_curvature_jumps,
        max_condition,
        max_samples,
        dynamics,
    }
    .plan(py)
}

/// What Python asked of `_plan`, gathered at its entry: the path (`source`, named
/// `origin_name`, G-code where `gcode` says so, else a path file or `demo`), the period `ts`,
/// the robot to check it against, the `limits` that override the path's, a G-code program's
/// placement (`origin`, `scale`), whether to stop at curvature jumps, the robot check's
/// `max_condition` and the most samples kept.
struct PlanRequest<'a, 'py> {
    source: &'a str,
    origin_name: &'a str,
    gcode: bool,
    ts: f64,
    robot: Option<Arc<parakin::Robot>>,
    limits: Option<&'a Bound<'py, PyDict>>,
    origin: Option<(f64, f64)>,
    scale: f64,
    stop_at_curvature_jumps: bool,
    max_condition: Option<f64>,
    max_samples: i64,
    dynamics: bool,
}

/// The columns t, pose, velocity, acceleration; segment, line, motion; the drive torques.
type PlanColumns = ([Vec<f64>; 10], Vec<i64>, Vec<i64>, Vec<&'static str>, Vec<Vec<f64>>);

impl<'py> PlanRequest<'_, 'py> {
    /// The plan, step by step: the numbers checked, the path read with its limits, the robot's
    /// checker, the samples taken with the GIL released, and the dict of columns and warnings.
    fn plan(self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let max_samples = count_arg("max_samples", self.max_samples, 1, i64::from(u32::MAX))? as usize;
        let ts = self.ts;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(PathError::new_err(format!("ts must be a positive number of seconds, got {ts}")));
        }
        let scale = self.scale;
        if !(scale.is_finite() && scale > 0.0) {
            return Err(PathError::new_err(format!("scale must be a positive number, got {scale}")));
        }
        let (spec, warnings) = self.path()?;
        let robot = self.robot.clone();
        if self.dynamics && robot.is_none() {
            return Err(PathError::new_err(format!(
                "{}: dynamics=True needs a robot (the torque limits and the dynamics are the robot's)",
                self.origin_name
            )));
        }
        if spec.limits.torque_min > 0.0 && !self.dynamics {
            return Err(PathError::new_err(format!(
                "{}: torque_min {} N m (a preload of the drives' torques) needs dynamics=True and a robot",
                self.origin_name, spec.limits.torque_min
            )));
        }
        let torques = robot
            .clone()
            .filter(|_| self.dynamics)
            .map(|r| parakin::trajectory::PlanTorques::new(r, spec.limits.torque_min));
        let options =
            PlanOptions { robot: robot.clone(), torques: self.dynamics, ..PlanOptions::of(&spec, ts) };
        let name = self.origin_name.to_string();
        let sampling = Sampling {
            checker: self.robot_checker()?,
            on_robot: robot.as_ref().map(|r| format!("{name} on robot '{}'", r.name())).unwrap_or_default(),
            name,
            max_samples,
            ts,
            torques,
        };
        let columns = py.detach(move || sampling.columns(spec, options))?;
        columns_dict(py, columns, warnings)
    }

    /// The path to plan and the G-code reader's warnings: the demo path, a G-code program
    /// (placed by `origin` and `scale`, checked against the robot's workspace first) or a path
    /// file, with the limits given and the stop at curvature jumps, its limits checked.
    fn path(&self) -> PyResult<(PathSpec, Vec<String>)> {
        let (source, gcode, origin_name) = (self.source, self.gcode, self.origin_name);
        let mut warnings = Vec::new();
        let mut spec: PathSpec = if source == "demo" && !gcode {
            demo_path()
        } else if gcode {
            let program = self.gcode_program()?;
            warnings = program.warnings;
            program.path
        } else {
            if self.scale != 1.0 || self.origin.is_some() {
                return Err(PathError::new_err(format!(
                    "{origin_name}: origin and scale place G-code programs; this is a path file"
                )));
            }
            PathSpec::from_toml_str(source).map_err(|e| lib_err(origin_name, &e))?
        };
        if !gcode {
            self.apply_limits(&mut spec.limits)?;
        }
        spec.stop_at_curvature_jumps |= self.stop_at_curvature_jumps;
        spec.limits.validate().map_err(|e| lib_err(origin_name, &e))?;
        if spec.limits.has_drive_limits() && self.robot.is_none() {
            return Err(PathError::new_err(format!(
                "{origin_name}: drive limits (drive_speed, drive_accel) need a robot"
            )));
        }
        Ok((spec, warnings))
    }

    /// The G-code program read with the limits given over G-code's defaults, placed by `origin`
    /// and `scale` (from the robot's home, or (0.5, 0.5) without a robot).
    fn gcode_program(&self) -> PyResult<GcodeProgram> {
        let (source, origin_name) = (self.source, self.origin_name);
        let robot = self.robot.as_deref();
        let home = robot.map_or(Pose::new(0.5, 0.5, 0.0), parakin::Robot::home);
        let mut l = Limits::default();
        self.apply_limits(&mut l)?;
        l.validate().map_err(|e| lib_err(origin_name, &e))?;
        let origin = self.origin.map(|(x, y)| parakin::nalgebra::Vector2::new(x, y));
        let mut g = parakin::files::gcode_options(home, origin, self.scale, l);
        g.stop_at_curvature_jumps = self.stop_at_curvature_jumps;
        // the refusals as `name:line: why`, the placement by this function's arguments
        let gcode_err = |e: &parakin::Error| {
            PathError::new_err(parakin::files::program_message(origin_name, e, "origin=(x, y)", "scale="))
        };
        // with a robot, the program's toolpath is checked against its workspace first, as
        // `parakin plan --robot` does: the line that leaves it, and how to place the part
        if let Some(r) = robot {
            parakin::checks::check_gcode(source, &g, r).map_err(|e| gcode_err(&e))?;
        }
        parse_gcode(source, &g).map_err(|e| gcode_err(&e))
    }

    /// The limits given (not None in `limits`) written over `l`'s: they override the path
    /// file's (and G-code's defaults).
    fn apply_limits(&self, l: &mut Limits) -> PyResult<()> {
        let given = |name: &str| -> PyResult<Option<f64>> {
            match self.limits {
                Some(d) => match d.get_item(name)? {
                    Some(v) if !v.is_none() => Ok(Some(v.extract()?)),
                    _ => Ok(None),
                },
                None => Ok(None),
            }
        };
        for (name, slot) in [
            ("speed", &mut l.speed),
            ("accel", &mut l.accel),
            ("omega", &mut l.omega),
            ("alpha", &mut l.alpha),
            ("tolerance", &mut l.tolerance),
            ("drive_speed", &mut l.drive_speed),
            ("drive_accel", &mut l.drive_accel),
            ("jerk", &mut l.jerk),
            ("torque_min", &mut l.torque_min),
        ] {
            if let Some(v) = given(name)? {
                *slot = v;
            }
        }
        Ok(())
    }

    /// With a robot, every sample is checked against it as `parakin plan --robot` does (reach,
    /// conditioning, drive speeds), at `max_condition` (checked, default the command's).
    fn robot_checker(&self) -> PyResult<Option<RobotChecker>> {
        let check =
            RobotCheck { max_condition: self.max_condition.unwrap_or(RobotCheck::default().max_condition) };
        parakin::direct::max_condition(check.max_condition).map_err(|e| PathError::new_err(e.to_string()))?;
        Ok(self.robot.as_ref().map(|r| RobotChecker::new(r.clone(), self.ts, check)))
    }
}

/// The sampling of a plan: its names for the messages (the path's, and `NAME on robot 'R'` for
/// the robot check's), the robot's checker, and the most samples kept at `ts`.
struct Sampling {
    name: String,
    on_robot: String,
    checker: Option<RobotChecker>,
    max_samples: usize,
    ts: f64,
    torques: Option<parakin::trajectory::PlanTorques>,
}

impl Sampling {
    /// The plan's samples as columns, each checked against the robot; looks at Ctrl-C every
    /// [`CHECK_EVERY`] samples (runs with the GIL released).
    fn columns(mut self, spec: PathSpec, options: PlanOptions) -> PyResult<PlanColumns> {
        let (name, max_samples, ts) = (&self.name, self.max_samples, self.ts);
        let legs = options.robot.as_ref().filter(|_| self.torques.is_some()).map_or(0, |r| r.n_legs());
        let mut stream =
            PlanStream::new(spec.segments.into_iter().map(Ok), options).map_err(|e| lib_err(name, &e))?;
        let (mut f, mut segment, mut line, mut motion) =
            (<[Vec<f64>; 10]>::default(), Vec::new(), Vec::new(), Vec::new());
        let mut tau: Vec<Vec<f64>> = vec![Vec::new(); legs];
        for s in &mut stream {
            let s = s.map_err(|e| lib_err(name, &e))?;
            if let Some(c) = self.checker.as_mut() {
                c.check(&s).map_err(|e| lib_err(&self.on_robot, &e))?;
            }
            if let Some(t) = self.torques.as_mut() {
                let u = t.at(&s).map_err(|e| lib_err(name, &e))?;
                for (col, x) in tau.iter_mut().zip(u) {
                    col.push(*x);
                }
            }
            if segment.len() >= max_samples {
                return Err(PathError::new_err(format!(
                    "{name}: more than max_samples = {max_samples} samples at ts = {ts} s (the path lasts longer than {} s): give a larger ts, or a larger max_samples",
                    max_samples as f64 * ts
                )));
            }
            let (p, v, a) = (s.pose, s.velocity, s.acceleration);
            for (c, value) in f.iter_mut().zip([s.t, p.x, p.y, p.z, v.x, v.y, v.z, a.x, a.y, a.z]) {
                c.push(value);
            }
            segment.push(s.segment as i64);
            line.push(s.line as i64);
            motion.push(s.motion.name());
            if segment.len().is_multiple_of(CHECK_EVERY) {
                interrupted()?;
            }
        }
        Ok((f, segment, line, motion, tau))
    }
}

/// `_plan`'s result: a dict of `columns` (each a NumPy array: t, x, y, psi, vx, vy, omega, ax,
/// ay, alpha, segment, line, motion) and the G-code reader's `warnings`.
fn columns_dict<'py>(
    py: Python<'py>,
    (f, segment, line, motion, tau): PlanColumns,
    warnings: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (key, col) in ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"].into_iter().zip(f) {
        d.set_item(key, Array1::from_vec(col).into_pyarray(py))?;
    }
    d.set_item("segment", Array1::from_vec(segment).into_pyarray(py))?;
    d.set_item("line", Array1::from_vec(line).into_pyarray(py))?;
    let np = py.import("numpy")?;
    d.set_item("motion", np.call_method1("asarray", (motion,))?)?;
    for (i, col) in tau.into_iter().enumerate() {
        d.set_item(format!("tau{}", i + 1), Array1::from_vec(col).into_pyarray(py))?;
    }
    let w = PyList::new(py, warnings)?;
    let out = PyDict::new(py);
    out.set_item("columns", d)?;
    out.set_item("warnings", w)?;
    Ok(out)
}
