//! `Robot.fk` over a whole log: the estimator's run with the GIL released, on several cores
//! where the method allows it ([`run_estimator`]), the readings taken where NumPy keeps them
//! where they are already the drive angles, and `_time_rust_fk`, the benchmark's timing of that
//! Rust loop alone.

use pyo3::prelude::*;

use parakin::Pose;
use parakin::direct::run::{Log, run};
use parakin::direct::{DirectKinematics, Status};

use super::Options;
use crate::arrays::rows_of;
use crate::errors::{ParakinError, lib_err};
use crate::interrupt::interrupted;
use crate::labels::Labels;
use crate::robot::Robot;

/// What [`run_estimator`] gives: the poses (3 a row), the status codes and their labels, and
/// where asked the velocities and accelerations (3 a row, NaN where a row has none).
pub(crate) type Run = (Vec<f64>, Vec<u32>, Labels, Option<(Vec<f64>, Vec<f64>)>);

/// The run of `Robot.fk` over `log` (its angles `q` with the offsets taken off, and the rows of
/// `dq`, `ddq` and `desired` where given): the estimator started at `start` on the first row and
/// stepped on each later one, and with `rates` the estimator's velocity and acceleration after
/// each good row (`parakin fk`'s vx..alpha columns). On up to `threads` cores where the method
/// allows it ([`parakin::direct::run`]: the bits of one core). Looks at Ctrl-C every few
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
#[allow(clippy::too_many_arguments)]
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
