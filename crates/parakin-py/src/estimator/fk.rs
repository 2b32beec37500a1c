//! `Robot.fk` over a whole log: its arguments as one request ([`FkRequest`], gathered at the
//! method's entry in robot.rs) checked step by step, the estimator's run with the GIL released,
//! on several cores where the method allows it ([`run_estimator`]), the readings taken where
//! NumPy keeps them where they are already the drive angles; and `_time_rust_fk`, the
//! benchmark's timing of that Rust loop alone.

use std::borrow::Cow;
use std::sync::Arc;

use numpy::{AllowTypeChange, PyArrayLikeDyn};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use rayon::prelude::*;

use parakin::Pose;
use parakin::direct::batch::{Log, run};
use parakin::direct::{DirectKinematics, Method, Status};

use super::{Options, check_rates, reachable_pose};
use crate::arrays::{c_ordered, first_non_finite, rows_of, rows_view, to_array, values_of};
use crate::errors::{EstimatorError, ParakinError, lib_err};
use crate::interrupt::interrupted;
use crate::labels::Labels;
use crate::robot::Robot;

/// What Python asked of `Robot.fk`, gathered at its entry: the readings `q` (N, n), the
/// estimator's options, the first estimate `start`, the arrays beside `q` (the `desired` poses,
/// the drive rates `dq` and `ddq`), whether to return the `rates` and the `max_condition` that
/// labels near-singular samples. The method's docs (robot.rs) say what each means.
pub(crate) struct FkRequest<'a, 'py> {
    pub(crate) q: Bound<'py, PyAny>,
    pub(crate) options: Options<'a, 'py>,
    pub(crate) start: Option<Bound<'py, PyAny>>,
    pub(crate) desired: Option<Bound<'py, PyAny>>,
    pub(crate) dq: Option<Bound<'py, PyAny>>,
    pub(crate) ddq: Option<Bound<'py, PyAny>>,
    pub(crate) rates: bool,
    pub(crate) max_condition: Option<f64>,
}

impl<'py> FkRequest<'_, 'py> {
    /// `Robot.fk` on `robot`: the arguments checked in the order the messages promise (the
    /// limit, `q`, the arrays beside it, the options, the rates the method uses), the estimator
    /// run over the log with the GIL released, the good samples relabelled against
    /// `max_condition`, and the arrays returned as `(poses, status[, velocities,
    /// accelerations])`.
    pub(crate) fn run(self, py: Python<'py>, robot: &Arc<parakin::Robot>) -> PyResult<Bound<'py, PyTuple>> {
        let FkRequest { q, options, start, desired, dq, ddq, rates, max_condition } = self;
        if let Some(m) = max_condition {
            parakin::direct::max_condition(m).map_err(|e| EstimatorError::new_err(e.to_string()))?;
        }
        let n = robot.n_legs();
        let names = format!("q1..q{n} [rad]");
        let (q_array, rows, _) = rows_view("q", &q, n, &names)?;
        let desired = desired.map(|d| desired_poses(&d, rows)).transpose()?;
        let dq = dq.map(|d| beside(rows, "dq", &d, n, &format!("dq1..dq{n} [rad/s]"))).transpose()?;
        let (method, opts) = options.build(n)?;
        check_rates(method, dq.is_some(), ddq.is_some())?;
        let ddq = ddq.map(|d| beside(rows, "ddq", &d, n, &format!("ddq1..ddq{n} [rad/s^2]"))).transpose()?;
        if method.needs_desired() && desired.is_none() {
            return Err(EstimatorError::new_err(format!(
                "method {method} needs desired poses (eq. 26 uses them)"
            )));
        }
        let start = start_pose(robot, start, desired.as_deref(), method)?;
        let mut estimator =
            method.build(robot.clone(), &opts).map_err(|e| lib_err(&format!("method {method}"), &e))?;
        let qv = drive_angles(robot, &q_array);
        let (poses, mut codes, mut labels, rate_rows) = py.detach(move || {
            let log = Log { n, q: &qv, dq: dq.as_deref(), ddq: ddq.as_deref(), desired: desired.as_deref() };
            run_estimator(&mut estimator, start, &log, rates, cores())
        })?;
        if let Some(limit) = max_condition {
            let conditions = conditions_at(py, robot.clone(), &poses);
            labels.near_singular(&mut codes, &conditions, limit);
        }
        let mut out = vec![to_array(py, poses, rows, 3, false)?, labels.array(py, codes)?];
        if let Some((v, a)) = rate_rows {
            out.push(to_array(py, v, rows, 3, false)?);
            out.push(to_array(py, a, rows, 3, false)?);
        }
        PyTuple::new(py, out)
    }
}

/// An array beside q: one row per sample of q (`rows` of them), `width` values a row.
fn beside(rows: usize, what: &str, a: &Bound<'_, PyAny>, width: usize, names: &str) -> PyResult<Vec<f64>> {
    let (v, r, _) = rows_of(what, a, width, names)?;
    if r != rows {
        return Err(EstimatorError::new_err(format!("{what} has {r} rows, q has {rows}")));
    }
    Ok(v)
}

/// The desired poses, a finite pose beside each row of q.
fn desired_poses(d: &Bound<'_, PyAny>, rows: usize) -> PyResult<Vec<Pose>> {
    let v = beside(rows, "desired", d, 3, "x [m], y [m], psi [rad]")?;
    if let Some((r, c)) = first_non_finite(&v, 3) {
        return Err(EstimatorError::new_err(format!(
            "desired row {r}: {} is not finite",
            ["x", "y", "psi"][c]
        )));
    }
    Ok(v.chunks(3).map(|p| Pose::new(p[0], p[1], p[2])).collect::<Vec<_>>())
}

/// The first estimate: `start` where given (a pose of the robot), else the first desired pose
/// for the feedforward estimator, else the robot's home.
fn start_pose(
    robot: &parakin::Robot,
    start: Option<Bound<'_, PyAny>>,
    desired: Option<&[Pose]>,
    method: Method,
) -> PyResult<Pose> {
    Ok(match (start, desired) {
        (Some(s), _) => reachable_pose(robot, "start", &s)?,
        (None, Some(d)) if method == Method::Feedforward => d.first().copied().unwrap_or(robot.home()),
        _ => robot.home(),
    })
}

/// The drive angles of the readings. They are read where NumPy keeps them when they are already
/// the drive angles (float64, C order, no encoder offsets), as NumPy's own functions read their
/// arrays with the GIL released; else converted into a copy.
fn drive_angles<'a>(
    robot: &parakin::Robot,
    q_array: &'a PyArrayLikeDyn<'_, f64, AllowTypeChange>,
) -> Cow<'a, [f64]> {
    match c_ordered(q_array).filter(|_| !has_offsets(robot)) {
        Some(v) => Cow::Borrowed(v),
        None => {
            let mut v = values_of(q_array);
            angles_of_readings(robot, &mut v);
            Cow::Owned(v)
        }
    }
}

/// The condition number of J1 at each estimated pose (3 a row), and the leg out of reach where
/// a pose is out of the robot's reach (then the condition is infinite), on every core with the
/// GIL released: what `max_condition` labels, as `parakin fk`'s status column does (a good
/// sample whose pose has J1's condition number above the limit is `near-singular`, one out of
/// the robot's reach `unreachable:legI`).
fn conditions_at(py: Python<'_>, robot: Arc<parakin::Robot>, poses: &[f64]) -> Vec<(f64, Option<usize>)> {
    let at: Vec<Pose> = poses.chunks(3).map(|p| Pose::new(p[0], p[1], p[2])).collect();
    py.detach(move || {
        at.par_chunks(4096)
            .flat_map_iter(|chunk| {
                let mut out = Vec::with_capacity(chunk.len());
                parakin::kinematics::condition_numbers(&robot, chunk, &mut out);
                out.into_iter().map(|c| match c {
                    Ok(c) => (c, None),
                    Err(parakin::Error::Kinematics(parakin::KinematicsError::Unreachable {
                        leg, ..
                    })) => (f64::INFINITY, Some(leg)),
                    Err(_) => (f64::INFINITY, None),
                })
            })
            .collect()
    })
}

/// What [`run_estimator`] gives: the poses (3 a row), the status codes and their labels, and
/// where asked the velocities and accelerations (3 a row, NaN where a row has none).
pub(crate) type Run = (Vec<f64>, Vec<u32>, Labels, Option<(Vec<f64>, Vec<f64>)>);

/// The run of `Robot.fk` over `log` (its angles `q` with the offsets taken off, and the rows of
/// `dq`, `ddq` and `desired` where given): the estimator started at `start` on the first row and
/// stepped on each later one, and with `rates` the estimator's velocity and acceleration after
/// each good row (`parakin fk`'s vx..alpha columns). On up to `threads` cores where the method
/// allows it ([`parakin::direct::batch::run`]: the bits of one core). Looks at Ctrl-C every few
/// thousand rows.
pub(crate) fn run_estimator(
    estimator: &mut parakin::direct::Estimator,
    start: Pose,
    log: &Log<'_>,
    rates: bool,
    threads: usize,
) -> PyResult<Run> {
    let rows = log.rows();
    let mut stopped = None;
    let mut cancel = || match interrupted() {
        Ok(()) => false,
        Err(e) => {
            stopped = Some(e);
            true
        }
    };
    // (without a Python error the run was stopped by a helper thread that ended early: it cannot,
    // its steps have no panic path, but were it to, this says so)
    let fail = |stopped: Option<PyErr>| {
        stopped.unwrap_or_else(|| ParakinError::new_err("internal: a helper thread of the run stopped early"))
    };
    // The arrays are written in place, each core its rows: the poses, Status::code of each
    // row (turned into labels after the run), and with `rates` the velocities and accelerations
    // after a good row (NaN elsewhere, as the command line's vx..alpha columns).
    let mut poses = vec![0.0; 3 * rows];
    let mut codes = vec![0u32; rows];
    let (pose_rows, _) = poses.as_chunks_mut::<3>();
    let ran = if rates {
        let (mut v, mut a) = (vec![f64::NAN; 3 * rows], vec![f64::NAN; 3 * rows]);
        let out = ((pose_rows, codes.as_mut_slice()), (v.as_chunks_mut::<3>().0, a.as_chunks_mut::<3>().0));
        type Out<'a> = (PosesAndCodes<'a>, (&'a mut [[f64; 3]], &'a mut [[f64; 3]]));
        let record = |o: &mut Out<'_>, i: usize, e: &parakin::direct::Estimator, s: Status| {
            let (first, (v, a)) = o;
            pose_and_code(first, i, e, s);
            // (every column of the row is written: a row the exact run rewrites keeps nothing of
            // the part's own)
            let nan = Pose::from_element(f64::NAN);
            for (to, rate) in [(v, e.velocity()), (a, e.acceleration())] {
                put(to, i, rate.filter(|_| s.is_ok()).unwrap_or(nan));
            }
        };
        run(estimator, start, log, out, record, threads, &mut cancel).map(|()| Some((v, a)))
    } else {
        let out = (pose_rows, codes.as_mut_slice());
        run(estimator, start, log, out, pose_and_code, threads, &mut cancel).map(|()| None)
    };
    let Ok(rate_rows) = ran else { return Err(fail(stopped)) };
    let labels = Labels::of_codes(&mut codes);
    Ok((poses, codes, labels, rate_rows))
}

/// The two columns every run of `Robot.fk` writes: the poses (3 a row) and the status codes.
type PosesAndCodes<'a> = (&'a mut [[f64; 3]], &'a mut [u32]);

/// Row `i` of the poses and codes: the estimator's pose and [`Status::code`] after the sample.
fn pose_and_code(o: &mut PosesAndCodes<'_>, i: usize, e: &parakin::direct::Estimator, s: Status) {
    put(o.0, i, e.pose());
    if let Some(c) = o.1.get_mut(i) {
        *c = s.code();
    }
}

/// Row `i` of an array of poses (3 a row) set to `x`.
fn put(rows: &mut [[f64; 3]], i: usize, x: Pose) {
    if let Some(r) = rows.get_mut(i) {
        *r = [x.x, x.y, x.z];
    }
}

/// Readings (n a row) into drive angles in place: the robot's encoder offsets taken off, and no
/// pass over the rows where every offset is +0 (q - 0 is q, bit for bit).
pub(crate) fn angles_of_readings(robot: &parakin::Robot, q: &mut [f64]) {
    if has_offsets(robot) {
        q.chunks_mut(robot.n_legs()).for_each(|row| robot.from_readings(row));
    }
}

/// Whether a robot's readings differ from its drive angles (an encoder offset other than +0).
pub(crate) fn has_offsets(robot: &parakin::Robot) -> bool {
    robot.legs().iter().any(|l| l.encoder_offset.to_bits() != 0)
}

/// The cores `Robot.fk` runs on (every core the process may use).
pub(crate) fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |t| t.get())
}

/// Times the Rust loop of `Robot.fk` alone over readings already in Rust (for the benchmark
/// that sets the Python call beside it): `repeats` runs on `threads` cores (default: as
/// `Robot.fk`), returns each run's seconds.
#[pyfunction]
#[pyo3(signature = (robot, q, method, ts, repeats = 5, threads = None))]
pub(crate) fn _time_rust_fk(
    py: Python<'_>,
    robot: &Robot,
    q: Bound<'_, PyAny>,
    method: &str,
    ts: f64,
    repeats: usize,
    threads: Option<usize>,
) -> PyResult<Vec<f64>> {
    let threads = threads.unwrap_or_else(cores).max(1);
    let n = robot.inner.n_legs();
    let (mut qv, _, _) = rows_of("q", &q, n, "drive readings")?;
    let (method, opts) = Options {
        method,
        ts: Some(ts),
        gain: None,
        epsilon: None,
        max_iterations: None,
        compensate_lead: false,
        max_drive_step: None,
        counts: None,
        calibration_tolerance: None,
    }
    .build(n)?;
    let r = robot.inner.clone();
    let mut estimator = method.build(r.clone(), &opts).map_err(|e| lib_err(method.name(), &e))?;
    py.detach(move || {
        (0..repeats)
            .map(|_| {
                let started = std::time::Instant::now();
                let mut q = std::mem::take(&mut qv);
                angles_of_readings(&r, &mut q);
                let log = Log { n, q: &q, dq: None, ddq: None, desired: None };
                let run = run_estimator(&mut estimator, r.home(), &log, false, threads)?;
                std::hint::black_box(&run);
                let s = started.elapsed().as_secs_f64();
                for row in q.chunks_mut(n) {
                    r.to_readings(row);
                }
                qv = q;
                Ok(s)
            })
            .collect()
    })
}
