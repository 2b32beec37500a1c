//! The native part of the Python package `parakin` (module `parakin._parakin`; the package's
//! `__init__.py` re-exports it and adds the pandas conversion of `plan`).
//!
//! Every array call converts its input once (any array-like of numbers), runs the library over
//! the whole array in Rust with the GIL released (inverse kinematics and the workspace map on
//! every core, the estimators' recursions in order) and hands the result to NumPy without a copy.
//! Errors are Python exceptions, all subclasses of `ParakinError(ValueError)`, carrying the
//! library's messages; nothing here panics on a user's input.

mod arrays;
mod errors;
mod interrupt;

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;

use parakin::direct::run::{Log, run};
use parakin::direct::{
    DirectKinematics, Gain, Method, MethodOptions, OptionRequest, Sample, SampleLabel, Status,
};
use parakin::dynamics::{Dynamics, State, rk4_step};
use parakin::kinematics::{condition_number, conditioning, inverse_kinematics_into, jacobian};
use parakin::trajectory::gcode::parse as parse_gcode;
use parakin::trajectory::{Limits, PathSpec, PlanOptions, PlanStream, demo_path};
use parakin::{Pose, Real};

use crate::arrays::{
    c_ordered, count_arg, first_non_finite, pose_of, rows_of, rows_view, to_array, values_of, vector_of,
};
use crate::errors::{
    CalibrationError, EstimatorError, FileError, ParakinError, PathError, RobotError, ScenarioError,
    UnreachableError, any_err, lib_err,
};
use crate::interrupt::{CHECK_EVERY, interrupted};

/// What [`run_estimator`] gives: the poses (3 a row), the status codes and their labels, and
/// where asked the velocities and accelerations (3 a row, NaN where a row has none).
type Run = (Vec<f64>, Vec<u32>, Labels, Option<(Vec<f64>, Vec<f64>)>);

/// The run of `Robot.fk` over the angles `q` (n a row, offsets taken off): the estimator started
/// at `start` on the first row and stepped on each later one, with the rows of `dq`, `ddq` and
/// `desired` where given, and with `rates` the estimator's velocity and acceleration after each
/// good row (`parakin fk`'s vx..alpha columns). On up to `threads` cores where the method
/// allows it ([`parakin::direct::run`]: the bits of one core). Looks at Ctrl-C every few
/// thousand rows.
#[allow(clippy::too_many_arguments)]
fn run_estimator(
    estimator: &mut parakin::direct::Estimator,
    start: Pose,
    n: usize,
    q: &[f64],
    (dq, ddq): (Option<&[f64]>, Option<&[f64]>),
    desired: Option<&[Pose]>,
    rates: bool,
    threads: usize,
) -> PyResult<Run> {
    let rows = q.len() / n;
    let log = Log { n, q, dq, ddq, desired };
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
        run(estimator, start, &log, out, record, threads, &mut cancel).map(|()| Some((v, a)))
    } else {
        let out = (pose_rows, codes.as_mut_slice());
        run(estimator, start, &log, out, pose_and_code, threads, &mut cancel).map(|()| None)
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

/// Refuses the drive rates that `method` would ignore: `ddq` (eq. 21) serves `newton` and
/// `newton-x` alone and needs `dq`; `newton-fdi` uses neither (it isolates a drive from the
/// readings alone).
fn check_rates(method: Method, dq: bool, ddq: bool) -> PyResult<()> {
    if dq && method == Method::NewtonFdi {
        return Err(EstimatorError::new_err(
            "method newton-fdi does not use dq: it isolates a faulty drive from the readings alone (its velocity is the backward difference of its poses)",
        ));
    }
    if ddq && !method.has_rates() {
        return Err(EstimatorError::new_err(format!(
            "method {method} does not use ddq: the drive accelerations serve eq. (21) of newton and newton-x alone"
        )));
    }
    if ddq && !dq {
        return Err(EstimatorError::new_err("ddq needs dq (eq. 21 uses the velocity of eq. 20)"));
    }
    Ok(())
}

/// A pose argument that `robot` can take (its inverse kinematics exists).
fn reachable_pose(robot: &parakin::Robot, what: &str, pose: &Bound<'_, PyAny>) -> PyResult<Pose> {
    let p = pose_of(what, pose)?;
    parakin::kinematics::inverse_kinematics(robot, &p)
        .map_err(|e| lib_err(&format!("{what} is not a pose of robot '{}'", robot.name()), &e))?;
    Ok(p)
}

/// A gain argument: one number (K = k I) or n numbers (a sequence or an array).
fn gain_arg(gain: &Bound<'_, PyAny>) -> PyResult<Gain> {
    let wrong =
        || EstimatorError::new_err("gain must be a number (K = k I) or a sequence of one number per drive");
    if gain.is_instance_of::<pyo3::types::PyBool>() || gain.is_instance_of::<pyo3::types::PyString>() {
        return Err(wrong());
    }
    if let Ok(k) = gain.extract::<f64>() {
        return Ok(Gain::Uniform(k));
    }
    let values: Vec<f64> = gain.extract().map_err(|_| wrong())?;
    Ok(match values.as_slice() {
        [k] => Gain::Uniform(*k),
        _ => Gain::PerDrive(values),
    })
}

/// A planar, redundantly actuated parallel robot: n RRR legs (base joint A_i with the drive,
/// proximal arm, elbow B_i, distal arm, platform joint C_i) holding a platform with pose
/// (x, y, psi). Immutable; build it with `Robot.builtin`, `Robot.from_file` or `Robot.from_toml`.
///
/// Units: metres, radians, seconds, kilograms, newton metres. Drive angles in and out of the
/// array methods are encoder readings: the robot file's `encoder_offset` is added by `ik` and
/// taken off by `fk` and the estimators, as the command line does (zero unless calibrated).
#[pyclass(module = "parakin", frozen)]
#[derive(Debug, Clone)]
pub struct Robot {
    inner: Arc<parakin::Robot>,
}

#[pymethods]
impl Robot {
    /// A built-in robot by name: `paper` (the paper's 4-leg robot), `paper3` (its first three
    /// legs), `ring3` .. `ring8`. `Robot.builtin_names()` lists them.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        parakin::Robot::builtin(name).map(|r| Self { inner: Arc::new(r) }).ok_or_else(|| {
            RobotError::new_err(format!(
                "no built-in robot '{name}' (there are {})",
                parakin::Robot::BUILTIN_NAMES.join(", ")
            ))
        })
    }

    /// The names `Robot.builtin` takes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        parakin::Robot::BUILTIN_NAMES.to_vec()
    }

    /// A robot file (TOML, the format `parakin robot show` prints), validated.
    #[staticmethod]
    fn from_file(path: PathBuf) -> PyResult<Self> {
        parakin::files::read_robot(&path.display().to_string())
            .map(|r| Self { inner: Arc::new(r) })
            .map_err(|e| any_err(&e))
    }

    /// A robot from the text of a robot file (TOML), validated.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        parakin::Robot::from_toml_str(text)
            .map(|r| Self { inner: Arc::new(r) })
            .map_err(|e| lib_err("robot", &e))
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name().to_string()
    }

    /// The number of legs (and drives) n.
    #[getter]
    fn n_legs(&self) -> usize {
        self.inner.n_legs()
    }

    /// Whether the robot has more drives than the platform's three degrees of freedom.
    #[getter]
    fn is_redundant(&self) -> bool {
        self.inner.is_redundant()
    }

    /// The home pose (x [m], y [m], psi [rad]), as an array of 3.
    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let h = self.inner.home();
        Array1::from_vec(vec![h.x, h.y, h.z]).into_pyarray(py)
    }

    /// The gravity vector in the plane (gx, gy) [m/s^2].
    #[getter]
    fn gravity(&self) -> (f64, f64) {
        let g = self.inner.gravity();
        (g.x, g.y)
    }

    /// The platform's radius, the length that scales psi against x and y in the conditioning [m].
    #[getter]
    fn characteristic_length(&self) -> f64 {
        self.inner.characteristic_length()
    }

    /// The platform: a dict of `mass` [kg], `inertia` [kg m^2] and `com` (x, y) in platform
    /// coordinates [m].
    #[getter]
    fn platform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.inner.platform();
        let d = PyDict::new(py);
        d.set_item("mass", p.mass)?;
        d.set_item("inertia", p.inertia)?;
        d.set_item("com", (p.com.x, p.com.y))?;
        Ok(d)
    }

    /// The legs, in drive order, each a dict with the robot file's keys: `base` (A_i, base
    /// frame) and `platform` (b_i, platform coordinates) as (x, y) [m], `proximal` and `distal`
    /// lengths [m], `elbow` (+1 or -1), `encoder_offset` [rad] and the dynamics parameters
    /// (`proximal_mass`, `proximal_com`, `proximal_inertia`, `distal_mass`, `distal_com`,
    /// `distal_inertia`, `rotor_inertia`, `friction`, `torque_limit`).
    #[getter]
    fn legs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for leg in self.inner.legs() {
            let d = PyDict::new(py);
            d.set_item("base", (leg.base.x, leg.base.y))?;
            d.set_item("platform", (leg.platform.x, leg.platform.y))?;
            d.set_item("proximal", leg.proximal)?;
            d.set_item("distal", leg.distal)?;
            d.set_item("elbow", leg.elbow.to_int())?;
            d.set_item("encoder_offset", leg.encoder_offset)?;
            let y = &leg.dynamics;
            for (k, v) in [
                ("proximal_mass", y.proximal_mass),
                ("proximal_com", y.proximal_com),
                ("proximal_inertia", y.proximal_inertia),
                ("distal_mass", y.distal_mass),
                ("distal_com", y.distal_com),
                ("distal_inertia", y.distal_inertia),
                ("rotor_inertia", y.rotor_inertia),
                ("friction", y.friction),
                ("torque_limit", y.torque_limit),
            ] {
                d.set_item(k, v)?;
            }
            list.append(d)?;
        }
        Ok(list)
    }

    /// The robot file's text (TOML), every key written out.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// The robot as a MuJoCo model (MJCF XML): bodies `legI_proximal`, `legI_distal` and
    /// `platform`, hinges `qI` (the drive angles), the loops closed by equality constraints, the
    /// motors `drive1`..`driveN` and the keyframe `home`. `mujoco.MjModel.from_xml_string` loads it.
    fn to_mjcf(&self) -> PyResult<String> {
        parakin::files::mjcf::to_mjcf(&self.inner).map_err(|e| lib_err("mjcf", &e))
    }

    fn __repr__(&self) -> String {
        format!("Robot('{}', {} legs)", self.inner.name(), self.inner.n_legs())
    }

    /// Two robots are equal when every parameter is (their robot files say the same).
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Robot>().is_ok_and(|o| *o.get().inner == *self.inner)
    }

    /// Pickling (multiprocessing, copy): the robot file's text, read back by `Robot.from_toml`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let from_toml = py.get_type::<Robot>().getattr("from_toml")?;
        Ok((from_toml, (self.inner.to_toml(),)))
    }

    /// Inverse kinematics (eq. 22): the drive angles of each pose.
    ///
    /// `poses`: an (N, 3) array of (x [m], y [m], psi [rad]), or one pose of 3. Returns an (N, n)
    /// array of drive readings [rad] (an array of n for one pose): the angles in (-pi, pi], or
    /// with `unwrap=True` each drive continued from the previous row (no jump of 2 pi along a
    /// motion, as `parakin ik` writes a trajectory's joints), plus the robot file's encoder
    /// offsets. Computed on every core with the GIL released. A pose out of reach raises
    /// `UnreachableError` naming the first such row and the leg.
    #[pyo3(signature = (poses, unwrap = false))]
    fn ik<'py>(
        &self,
        py: Python<'py>,
        poses: Bound<'py, PyAny>,
        unwrap: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (x, rows, single) = rows_of("poses", &poses, 3, "x [m], y [m], psi [rad]")?;
        let robot = self.inner.clone();
        let n = robot.n_legs();
        let result = py.detach(move || -> Result<Vec<f64>, (usize, parakin::Error)> {
            let mut q = vec![0.0; rows * n];
            const CHUNK: usize = 4096;
            let failures: Vec<(usize, parakin::Error)> = q
                .par_chunks_mut(CHUNK * n)
                .zip(x.par_chunks(CHUNK * 3))
                .enumerate()
                .filter_map(|(c, (qc, xc))| {
                    for (r, (qr, xr)) in qc.chunks_mut(n).zip(xc.chunks(3)).enumerate() {
                        if let Err(e) = inverse_kinematics_into(&robot, &Pose::new(xr[0], xr[1], xr[2]), qr) {
                            return Some((c * CHUNK + r, e));
                        }
                    }
                    None
                })
                .collect();
            if let Some(f) = failures.into_iter().min_by_key(|f| f.0) {
                return Err(f);
            }
            if unwrap {
                // in order: each row continues the previous one (the first as it comes)
                for k in 1..rows {
                    let (done, row) = q.split_at_mut(k * n);
                    let prev = &done[(k - 1) * n..];
                    for (v, p) in row[..n].iter_mut().zip(prev) {
                        *v = parakin::unwrap_near(*v, *p);
                    }
                }
            }
            q.par_chunks_mut(CHUNK * n).for_each(|c| c.chunks_mut(n).for_each(|r| robot.to_readings(r)));
            Ok(q)
        });
        match result {
            Ok(q) => to_array(py, q, rows, n, single),
            Err((row, e)) => Err(lib_err(&format!("poses row {row}"), &e)),
        }
    }

    /// The passive angles phi_i of eq. (16) (the distal arms' directions B_i -> C_i from the
    /// x-axis) at each pose: an (N, n) array in (-pi, pi] (an array of n for one pose), the
    /// second half of the inverse kinematics (the GIL released). A pose out of reach raises
    /// `UnreachableError`.
    fn passive<'py>(&self, py: Python<'py>, poses: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let (x, rows, single) = rows_of("poses", &poses, 3, "x [m], y [m], psi [rad]")?;
        let n = self.inner.n_legs();
        let robot = self.inner.clone();
        let phi = py.detach(move || -> Result<Vec<f64>, (usize, parakin::Error)> {
            let mut phi = Vec::with_capacity(rows * n);
            for (row, p) in x.chunks(3).enumerate() {
                let ik = parakin::kinematics::inverse_kinematics(&robot, &Pose::new(p[0], p[1], p[2]))
                    .map_err(|e| (row, e))?;
                phi.extend(ik.q2());
            }
            Ok(phi)
        });
        let phi = phi.map_err(|(row, e)| lib_err(&format!("poses row {row}"), &e))?;
        to_array(py, phi, rows, n, single)
    }

    /// The Jacobian J1 = dq1/dx of eq. (23) at one pose: an (n, 3) array, row i the derivative
    /// of drive angle q_i by (x, y, psi).
    fn jacobian<'py>(&self, py: Python<'py>, pose: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let x = pose_of("pose", &pose)?;
        let j = jacobian(&self.inner, &x).map_err(|e| lib_err("jacobian", &e))?;
        let n = self.inner.n_legs();
        let values: Vec<f64> =
            (0..n).flat_map(|i| (0..3).map(move |k| (i, k))).map(|(i, k)| j[(i, k)]).collect();
        to_array(py, values, n, 3, false)
    }

    /// The singularity measures at one pose: a dict of `condition_number` (of J1 with the
    /// rotation column scaled by the platform radius; inf at a singularity), `sigma_min`,
    /// `sigma_max` (its singular values [rad/m]) and `leg_sine` (per leg, |sin| of the angle
    /// between the arms: 0 at a leg's serial singularity).
    fn conditioning<'py>(&self, py: Python<'py>, pose: Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
        let x = pose_of("pose", &pose)?;
        let c = conditioning(&self.inner, &x).map_err(|e| lib_err("conditioning", &e))?;
        let d = PyDict::new(py);
        d.set_item("condition_number", c.condition_number)?;
        d.set_item("sigma_min", c.sigma_min)?;
        d.set_item("sigma_max", c.sigma_max)?;
        d.set_item("leg_sine", c.leg_sine)?;
        Ok(d)
    }

    /// The condition number of the scaled J1 at each pose of an (N, 3) array: an array of N
    /// (inf at a singularity), on every core with the GIL released. A pose out of reach raises
    /// `UnreachableError`.
    fn condition_number<'py>(
        &self,
        py: Python<'py>,
        poses: Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (x, rows, single) = rows_of("poses", &poses, 3, "x [m], y [m], psi [rad]")?;
        let robot = self.inner.clone();
        let out: Vec<Result<f64, parakin::Error>> = py.detach(move || {
            x.par_chunks(3).map(|p| condition_number(&robot, &Pose::new(p[0], p[1], p[2]))).collect()
        });
        let mut values = Vec::with_capacity(rows);
        for (row, v) in out.into_iter().enumerate() {
            values.push(v.map_err(|e| lib_err(&format!("poses row {row}"), &e))?);
        }
        Ok(if single {
            values[0].into_pyobject(py)?.into_any()
        } else {
            Array1::from_vec(values).into_pyarray(py).into_any()
        })
    }

    /// The workspace map over the base joints' box (the command `parakin workspace` draws it):
    /// a dict of `x` and `y` (the grid, arrays of `resolution`), `reachable` (bool,
    /// (resolution, resolution), indexed [j, i] for (x[i], y[j])), `condition` (the condition
    /// number at orientation `psi`; NaN exactly where `reachable` is False) and
    /// `orientation_range` (the measure [rad] of the orientations in [-pi, pi), sampled at
    /// `psi_samples`, at which the point is reachable with a condition number at most
    /// `max_condition`). `resolution` is 2 to 4000 points a side, `psi_samples` 1 to 3600. On
    /// every core, the GIL released.
    #[pyo3(signature = (resolution = 100, psi = 0.0, psi_samples = 72, max_condition = 100.0))]
    fn workspace<'py>(
        &self,
        py: Python<'py>,
        resolution: i64,
        psi: f64,
        psi_samples: i64,
        max_condition: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let resolution = count_arg("resolution", resolution, 2, 4000)? as usize;
        let psi_samples = count_arg("psi_samples", psi_samples, 1, 3600)? as usize;
        parakin::direct::max_condition(max_condition).map_err(|e| ParakinError::new_err(e.to_string()))?;
        if !psi.is_finite() {
            return Err(ParakinError::new_err(format!("psi must be finite, got {psi}")));
        }
        let robot = self.inner.clone();
        // the rows of `workspace_map_parallel`, a few per core at a time, with a look at Ctrl-C
        // between (a map of 2000 x 2000 at 360 orientations takes most of a minute)
        let map = py.detach(move || -> PyResult<parakin::kinematics::WorkspaceMap> {
            let (xs, ys) = parakin::kinematics::workspace_grid(&robot, resolution);
            let (mut condition, mut orientation_range) = (Vec::new(), Vec::new());
            for block in ys.chunks(2 * rayon::current_num_threads()) {
                let rows: Vec<(Vec<Option<f64>>, Vec<f64>)> = block
                    .par_iter()
                    .map(|&y| {
                        parakin::kinematics::workspace_row(&robot, psi, &xs, y, psi_samples, max_condition)
                    })
                    .collect();
                for (c, r) in rows {
                    condition.push(c);
                    orientation_range.push(r);
                }
                interrupted()?;
            }
            Ok(parakin::kinematics::WorkspaceMap { xs, ys, condition, orientation_range })
        })?;
        let r = resolution;
        let condition: Vec<f64> = map.condition.iter().flatten().map(|v| v.unwrap_or(f64::NAN)).collect();
        let reachable: Vec<bool> = map.condition.iter().flatten().map(Option::is_some).collect();
        let range: Vec<f64> = map.orientation_range.into_iter().flatten().collect();
        let d = PyDict::new(py);
        d.set_item("x", Array1::from_vec(map.xs).into_pyarray(py))?;
        d.set_item("y", Array1::from_vec(map.ys).into_pyarray(py))?;
        let shape =
            |v: Vec<f64>| Array2::from_shape_vec((r, r), v).map_err(|e| ParakinError::new_err(e.to_string()));
        d.set_item("condition", shape(condition)?.into_pyarray(py))?;
        d.set_item("orientation_range", shape(range)?.into_pyarray(py))?;
        let reach =
            Array2::from_shape_vec((r, r), reachable).map_err(|e| ParakinError::new_err(e.to_string()))?;
        d.set_item("reachable", reach.into_pyarray(py))?;
        Ok(d)
    }

    /// Direct kinematics over a whole log of drive readings, in Rust with the GIL released.
    /// A long `feedback` run (every gain above 0, 40 000 rows or more) is split into parts, two
    /// a core, stepped at once: later parts start from a guess, and each is checked against the
    /// exact run until the two hold the same state bit for bit, so the results are those of one
    /// step after the other to the last bit.
    ///
    /// `q`: an (N, n) array of drive readings [rad], one row per sample at the period `ts`.
    /// `method`: `newton` (Newton's method, eqs. 17-21, warm-started from the previous row),
    /// `newton-x`, `newton-fdi` (fault isolation by the redundant drive), `feedforward` (eq. 26;
    /// needs `desired`) or `feedback` (eq. 35). `ts` [s] is needed by all but `newton` and
    /// `newton-x`; `gain` is K of eq. (35) [1/s], one number (K = k I) or n. `start` is the first
    /// estimate (default: the home pose; feedforward: the first desired pose); `dq` the measured
    /// drive velocities (N, n) (default: backward differences of `q`), `desired` the (N, 3)
    /// desired poses. `newton-x` is Gauss-Newton on the pose alone with the distance
    /// constraints: the same least-squares pose as `newton`, about a third faster.
    /// Newton's family: `epsilon` [m or rad] is the step size at which it has converged, and
    /// `max_iterations` its limit (1 to 1000). The estimators: `compensate_lead=True` removes the
    /// one-sample lead of eq. (35) while moving; `max_drive_step` [rad] is the largest plausible
    /// change of a reading between samples (default 1 rad; larger is a `jump`). It bounds the
    /// drive's speed: after k flagged samples a change of (k + 1) `max_drive_step` is accepted,
    /// so a lasting slip of an encoder is taken in after a few samples; the redundant drive's
    /// `newton-fdi` is the check for faults that last. `newton-fdi`'s threshold: `counts` (the
    /// encoders' counts per revolution, for their quantisation; 0: ideal; default 65536) and
    /// `calibration_tolerance` [m] (default 5e-4), as `parakin fk --counts
    /// --calibration-tolerance`. `max_condition` (default: no check) labels a good sample whose
    /// pose has J1's condition number above it `near-singular`, and one out of the robot's reach
    /// `unreachable:legI`, as `parakin fk --max-condition` (whose default is 1000) does.
    ///
    /// Returns `(poses, status)`: an (N, 3) array of estimates and an array of N status strings,
    /// as the `status` column of `parakin fk`: `ok`; `not-converged`, `singular`,
    /// `unreachable:leg2` (the estimate left where it was); `nonfinite:q1`, `jump:q2` (a
    /// reading refused); `nonfinite:dq1`, `nonfinite:ddq1` (a NaN in `dq` or `ddq`: Newton
    /// keeps its pose without the rates); `isolated:q3` (newton-fdi: the pose from the other
    /// drives); `inconsistent` (newton-fdi: the drives disagree and none stands out as the
    /// cause; the least-squares pose of all drives);
    /// `no-desired`. The first row is the start pose for the estimators (Newton's family solves
    /// it); a flagged sample keeps the previous estimate. Newton's `ok` means converged: for
    /// readings that no pose explains (a faulty drive, a robot other than the model) it is the
    /// least-squares pose, which `newton-fdi` checks against the redundant drive.
    ///
    /// `rates=True` returns `(poses, status, velocities, accelerations)`, each (N, 3) [m/s,
    /// rad/s; m/s^2, rad/s^2] with NaN where a row has none: `newton` and `newton-x` give the
    /// velocity (eq. 20) from `dq` and the acceleration (eq. 21) from `ddq` (N, n) [rad/s^2]
    /// too; the estimators give their step's velocity; `newton-fdi` (which takes neither `dq`
    /// nor `ddq`) the backward difference of its poses; a flagged row has neither.
    #[pyo3(signature = (q, method = "newton", ts = None, gain = None, start = None, desired = None, dq = None, epsilon = None, max_iterations = None, compensate_lead = false, max_drive_step = None, ddq = None, rates = false, counts = None, calibration_tolerance = None, max_condition = None))]
    #[allow(clippy::too_many_arguments)]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: Bound<'py, PyAny>,
        method: &str,
        ts: Option<f64>,
        gain: Option<Bound<'py, PyAny>>,
        start: Option<Bound<'py, PyAny>>,
        desired: Option<Bound<'py, PyAny>>,
        dq: Option<Bound<'py, PyAny>>,
        epsilon: Option<f64>,
        max_iterations: Option<i64>,
        compensate_lead: bool,
        max_drive_step: Option<f64>,
        ddq: Option<Bound<'py, PyAny>>,
        rates: bool,
        counts: Option<i64>,
        calibration_tolerance: Option<f64>,
        max_condition: Option<f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        if let Some(m) = max_condition {
            parakin::direct::max_condition(m).map_err(|e| EstimatorError::new_err(e.to_string()))?;
        }
        let n = self.inner.n_legs();
        let names = format!("q1..q{n} [rad]");
        let (q_array, rows, _) = rows_view("q", &q, n, &names)?;
        // an array beside q: one row per sample of q
        let beside = |what: &str, a: &Bound<'py, PyAny>, width: usize, names: &str| {
            let (v, r, _) = rows_of(what, a, width, names)?;
            if r != rows {
                return Err(EstimatorError::new_err(format!("{what} has {r} rows, q has {rows}")));
            }
            Ok(v)
        };
        let desired = match desired {
            Some(d) => {
                let v = beside("desired", &d, 3, "x [m], y [m], psi [rad]")?;
                if let Some((r, c)) = first_non_finite(&v, 3) {
                    return Err(EstimatorError::new_err(format!(
                        "desired row {r}: {} is not finite",
                        ["x", "y", "psi"][c]
                    )));
                }
                Some(v.chunks(3).map(|p| Pose::new(p[0], p[1], p[2])).collect::<Vec<_>>())
            }
            None => None,
        };
        let dq = dq.map(|d| beside("dq", &d, n, &format!("dq1..dq{n} [rad/s]"))).transpose()?;
        let options = Options {
            method,
            ts,
            gain,
            epsilon,
            max_iterations,
            compensate_lead,
            max_drive_step,
            counts,
            calibration_tolerance,
        };
        let (method, opts) = options.build(n)?;
        check_rates(method, dq.is_some(), ddq.is_some())?;
        let ddq = ddq.map(|d| beside("ddq", &d, n, &format!("ddq1..ddq{n} [rad/s^2]"))).transpose()?;
        if method.needs_desired() && desired.is_none() {
            return Err(EstimatorError::new_err(format!(
                "method {method} needs desired poses (eq. 26 uses them)"
            )));
        }
        let start = match (start, &desired) {
            (Some(s), _) => reachable_pose(&self.inner, "start", &s)?,
            (None, Some(d)) if method == Method::Feedforward => {
                d.first().copied().unwrap_or(self.inner.home())
            }
            _ => self.inner.home(),
        };
        let robot = self.inner.clone();
        let mut estimator =
            method.build(robot.clone(), &opts).map_err(|e| lib_err(&format!("method {method}"), &e))?;
        // The readings are read where NumPy keeps them when they are already the drive angles
        // (float64, C order, no encoder offsets), as NumPy's own functions read their arrays
        // with the GIL released; else converted into a copy.
        let owned: Vec<f64>;
        let qv: &[f64] = match c_ordered(&q_array).filter(|_| !has_offsets(&robot)) {
            Some(v) => v,
            None => {
                let mut v = values_of(&q_array);
                angles_of_readings(&robot, &mut v);
                owned = v;
                &owned
            }
        };
        let (poses, mut codes, mut labels, rate_rows) = py.detach(move || {
            let rows = (dq.as_deref(), ddq.as_deref());
            run_estimator(&mut estimator, start, n, qv, rows, desired.as_deref(), rates, cores())
        })?;
        if let Some(limit) = max_condition {
            // as `parakin fk`'s status column: a good sample whose pose has J1's condition number
            // above the limit is `near-singular`, one out of the robot's reach `unreachable:legI`
            let at: Vec<Pose> = poses.chunks(3).map(|p| Pose::new(p[0], p[1], p[2])).collect();
            let conditions: Vec<(f64, Option<usize>)> = py.detach(move || {
                at.par_chunks(4096)
                    .flat_map_iter(|chunk| {
                        let mut out = Vec::with_capacity(chunk.len());
                        parakin::kinematics::condition_numbers(&robot, chunk, &mut out);
                        out.into_iter().map(|c| match c {
                            Ok(c) => (c, None),
                            Err(parakin::Error::Unreachable { leg, .. }) => (f64::INFINITY, Some(leg)),
                            Err(_) => (f64::INFINITY, None),
                        })
                    })
                    .collect()
            });
            labels.near_singular(&mut codes, &conditions, limit);
        }
        let mut out = vec![to_array(py, poses, rows, 3, false)?, labels.array(py, codes)?];
        if let Some((v, a)) = rate_rows {
            out.push(to_array(py, v, rows, 3, false)?);
            out.push(to_array(py, a, rows, 3, false)?);
        }
        PyTuple::new(py, out)
    }

    /// The platform's acceleration (eq. 2) at a state under drive torques: `pose` and
    /// `velocity` (x, y, psi and their rates), `torques` an array of n [N m]. Returns an array
    /// of 3 (ax, ay, alpha).
    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        pose: Bound<'py, PyAny>,
        velocity: Bound<'py, PyAny>,
        torques: Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.n_legs();
        let state = State { pose: pose_of("pose", &pose)?, velocity: pose_of("velocity", &velocity)? };
        let u = vector_of("torques", &torques, n, &format!("u1..u{n} [N m]"))?;
        let a = Dynamics::new(self.inner.clone())
            .forward(&state, &u)
            .map_err(|e| lib_err("forward dynamics", &e))?;
        if !a.iter().all(|v| v.is_finite()) {
            return Err(ParakinError::new_err(format!(
                "forward dynamics: the acceleration is not finite at this state (a velocity or torque too large?): {a:?}"
            )));
        }
        Ok(Array1::from_vec(vec![a.x, a.y, a.z]).into_pyarray(py))
    }

    /// The plant's motion under open-loop drive torques: eq. (3) integrated by RK4 (the
    /// simulation's plant), each row of `torques` (N, n) [N m] held for one period `h` [s] and
    /// integrated in `substeps` RK4 steps. Starts at `start` (default: home) with `velocity`
    /// (default: at rest). Returns a dict of `t` (N + 1), `pose` and `velocity` ((N + 1, 3)) and
    /// `q` ((N + 1, n), the drive angles without encoder offsets).
    #[pyo3(signature = (torques, h, start = None, velocity = None, substeps = 1))]
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        torques: Bound<'py, PyAny>,
        h: f64,
        start: Option<Bound<'py, PyAny>>,
        velocity: Option<Bound<'py, PyAny>>,
        substeps: i64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.inner.n_legs();
        if !(h.is_finite() && h > 0.0) {
            return Err(ParakinError::new_err(format!("h must be a positive number of seconds, got {h}")));
        }
        let substeps = count_arg("substeps", substeps, 1, 1_000_000)?;
        let (u, rows, _) = rows_of("torques", &torques, n, &format!("u1..u{n} [N m]"))?;
        if let Some((r, c)) = first_non_finite(&u, n) {
            return Err(ParakinError::new_err(format!("torques row {r}: u{} is not finite", c + 1)));
        }
        let pose = match start {
            Some(s) => pose_of("start", &s)?,
            None => self.inner.home(),
        };
        let vel = match velocity {
            Some(v) => pose_of("velocity", &v)?,
            None => Pose::zeros(),
        };
        let robot = self.inner.clone();
        // pose, velocity and drive angles per period, or the period that failed
        type Motion = (Vec<f64>, Vec<f64>, Vec<f64>);
        let out = py.detach(move || -> PyResult<Motion> {
            let failed = |k: usize, e: parakin::Error| {
                lib_err(&format!("integrate, period {k} (t = {} s)", k as f64 * h), &e)
            };
            let dynamics = Dynamics::new(robot.clone());
            let mut x = State { pose, velocity: vel };
            let (mut p, mut v, mut q) = (
                Vec::with_capacity(3 * (rows + 1)),
                Vec::with_capacity(3 * (rows + 1)),
                vec![0.0; n * (rows + 1)],
            );
            let dt = h / Real::from(substeps);
            for k in 0..=rows {
                p.extend_from_slice(&[x.pose.x, x.pose.y, x.pose.z]);
                v.extend_from_slice(&[x.velocity.x, x.velocity.y, x.velocity.z]);
                inverse_kinematics_into(&robot, &x.pose, &mut q[k * n..(k + 1) * n])
                    .map_err(|e| failed(k, e))?;
                if k < rows {
                    for _ in 0..substeps {
                        x = rk4_step(&dynamics, &x, &u[k * n..(k + 1) * n], dt).map_err(|e| failed(k, e))?;
                    }
                }
                // Ctrl-C, every few thousand RK4 steps
                if (k + 1) % (CHECK_EVERY / 16 / substeps as usize).max(1) == 0 {
                    interrupted()?;
                }
            }
            Ok((p, v, q))
        });
        let (p, v, q) = out?;
        let d = PyDict::new(py);
        let t: Vec<f64> = (0..=rows).map(|k| k as f64 * h).collect();
        d.set_item("t", Array1::from_vec(t).into_pyarray(py))?;
        d.set_item("pose", to_array(py, p, rows + 1, 3, false)?)?;
        d.set_item("velocity", to_array(py, v, rows + 1, 3, false)?)?;
        d.set_item("q", to_array(py, q, rows + 1, n, false)?)?;
        Ok(d)
    }
}

/// The options an estimator is built from, as Python gives them (shared by `Robot.fk` and
/// `Estimator`).
struct Options<'a, 'py> {
    method: &'a str,
    ts: Option<f64>,
    gain: Option<Bound<'py, PyAny>>,
    epsilon: Option<f64>,
    max_iterations: Option<i64>,
    compensate_lead: bool,
    max_drive_step: Option<f64>,
    /// newton-fdi's threshold: the encoders' counts per revolution and the calibration tolerance.
    counts: Option<i64>,
    calibration_tolerance: Option<f64>,
}

impl Options<'_, '_> {
    fn build(self, n: usize) -> PyResult<(Method, MethodOptions)> {
        let gain = self.gain.as_ref().map(gain_arg).transpose()?;
        let method: Method =
            self.method.parse().map_err(|e: parakin::Error| EstimatorError::new_err(e.to_string()))?;
        let counts = self.counts.map(|c| count_arg("counts", c, 0, i64::from(u32::MAX))).transpose()?;
        let request = OptionRequest {
            ts: self.ts,
            gain,
            epsilon: self.epsilon,
            // a negative count is as few iterations as 0 (the library's "at least 1")
            max_iterations: self.max_iterations.map(|m| u32::try_from(m.max(0)).unwrap_or(u32::MAX)),
            compensate_lead: self.compensate_lead,
            max_drive_step: self.max_drive_step,
            counts: counts.map(u64::from),
            calibration_tolerance: self.calibration_tolerance,
        };
        let options = request.resolve(method, n).map_err(|e| EstimatorError::new_err(e.to_string()))?;
        Ok((method, options))
    }
}

/// Status strings, each stored once: codes per sample, then one NumPy array of strings.
#[derive(Debug, Default)]
struct Labels {
    names: Vec<String>,
    last: Option<(Status, u32)>,
}

impl Labels {
    /// Relabels the good samples (`ok`) as `parakin fk` does ([`SampleLabel`]): out of the robot's
    /// reach `unreachable:legI`, a condition number not at most `limit` `near-singular`.
    fn near_singular(&mut self, codes: &mut [u32], conditions: &[(f64, Option<usize>)], limit: f64) {
        let Some(ok) = self.names.iter().position(|n| n == "ok") else { return };
        // (every good status reads `ok`: `Updated` stands for them)
        let status = Status::Updated;
        let mut near = None;
        for (c, &(condition, out_of_reach)) in codes.iter_mut().zip(conditions) {
            if *c != ok as u32 {
                continue;
            }
            match SampleLabel::of(status, out_of_reach, condition, limit, 0) {
                SampleLabel::Status(s) if s != status => *c = self.code(s),
                SampleLabel::NearSingular => {
                    *c = *near.get_or_insert_with(|| {
                        self.names.push(SampleLabel::NearSingular.to_string());
                        (self.names.len() - 1) as u32
                    });
                }
                _ => {}
            }
        }
    }

    /// The labels of an array of [`Status::code`]s, which become the labels' numbers (in the
    /// order the labels first appear).
    fn of_codes(codes: &mut [u32]) -> Self {
        let mut labels = Labels::default();
        for c in codes.iter_mut() {
            // (`code` keeps the last status's number: a run of equal codes is one comparison each)
            *c = labels.code(Status::from_code(*c).unwrap_or(Status::Dimension));
        }
        labels
    }

    fn code(&mut self, status: Status) -> u32 {
        if let Some((s, c)) = self.last
            && s == status
        {
            return c;
        }
        let name = status.to_string();
        let c = match self.names.iter().position(|n| *n == name) {
            Some(i) => i as u32,
            None => {
                self.names.push(name);
                (self.names.len() - 1) as u32
            }
        };
        self.last = Some((status, c));
        c
    }

    /// numpy.asarray(names)[codes]: an array of strings (NumPy's `<U` of the longest label),
    /// written here as its UCS-4 bytes and viewed, not gathered by NumPy (a tenth of the time
    /// for 10^6 rows).
    fn array<'py>(&self, py: Python<'py>, codes: Vec<u32>) -> PyResult<Bound<'py, PyAny>> {
        let width = self.names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(1);
        let templates: Vec<Vec<u8>> = self
            .names
            .iter()
            .map(|n| {
                let mut t: Vec<u8> = n.chars().flat_map(|c| u32::from(c).to_le_bytes()).collect();
                t.resize(4 * width, 0);
                t
            })
            .collect();
        let mut bytes = Vec::with_capacity(codes.len() * 4 * width);
        for &c in &codes {
            match templates.get(c as usize) {
                Some(t) => bytes.extend_from_slice(t),
                None => return Err(ParakinError::new_err(format!("internal: status code {c} has no label"))),
            }
        }
        Array1::from_vec(bytes).into_pyarray(py).call_method1("view", (format!("<U{width}"),))
    }
}

/// A direct-kinematics estimator for a user's own loop: `reset` (or `start`), then `step` once
/// per sample, allocation-free in Rust. `Robot.fk` runs the same estimator over a whole array
/// and gives the same poses.
///
/// `Estimator(robot, method, ts=None, gain=None, ...)` takes the options of `Robot.fk`.
/// Drive angles are readings (the robot's encoder offsets are taken off).
#[pyclass(module = "parakin")]
#[derive(Debug, Clone)]
pub struct Estimator {
    inner: parakin::direct::Estimator,
    robot: Arc<parakin::Robot>,
    q: Vec<f64>,
    /// Whether the last sample was used: a flagged one has no rates (as `Robot.fk`'s NaN rows),
    /// whatever the estimator kept from before.
    rates_current: bool,
}

/// An optional array argument, borrowed.
type OptionalArray<'a, 'py> = Option<&'a Bound<'py, PyAny>>;

impl Estimator {
    fn readings(&mut self, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let n = self.robot.n_legs();
        let (v, _, single) = rows_of("q", q, n, &format!("q1..q{n} [rad]"))?;
        if !single {
            return Err(EstimatorError::new_err(
                "q must be one sample of n drive readings; Robot.fk takes arrays",
            ));
        }
        self.q.copy_from_slice(&v);
        self.robot.from_readings(&mut self.q);
        Ok(())
    }

    fn sample_step(
        &mut self,
        q: &Bound<'_, PyAny>,
        (dq, ddq): (OptionalArray<'_, '_>, OptionalArray<'_, '_>),
        desired: Option<&Bound<'_, PyAny>>,
        missed: u32,
        first: Option<Pose>,
    ) -> PyResult<String> {
        self.readings(q)?;
        let n = self.robot.n_legs();
        // a measurement's NaN is the estimator's to flag (a status), not an error
        let one = |what: &str, d: OptionalArray<'_, '_>, unit: &str| {
            d.map(|d| {
                let (v, _, single) = rows_of(what, d, n, unit)?;
                if !single {
                    return Err(EstimatorError::new_err(format!("{what} must be one sample of n {unit}")));
                }
                Ok(v)
            })
            .transpose()
        };
        check_rates(self.inner.method(), dq.is_some(), ddq.is_some())?;
        let dq = one("dq", dq, "drive velocities [rad/s]")?;
        let ddq = one("ddq", ddq, "drive accelerations [rad/s^2]")?;
        let desired = desired.map(|d| pose_of("desired", d)).transpose()?;
        let sample = Sample { q: &self.q, dq: dq.as_deref(), ddq: ddq.as_deref(), desired, missed };
        let status = match first {
            Some(start) => self.inner.start(start, &sample),
            None => self.inner.step(&sample),
        };
        self.rates_current = status.is_ok();
        Ok(status.to_string())
    }
}

#[pymethods]
impl Estimator {
    #[new]
    #[pyo3(signature = (robot, method = "feedback", ts = None, gain = None, epsilon = None, max_iterations = None, compensate_lead = false, max_drive_step = None, counts = None, calibration_tolerance = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &Robot,
        method: &str,
        ts: Option<f64>,
        gain: Option<Bound<'_, PyAny>>,
        epsilon: Option<f64>,
        max_iterations: Option<i64>,
        compensate_lead: bool,
        max_drive_step: Option<f64>,
        counts: Option<i64>,
        calibration_tolerance: Option<f64>,
    ) -> PyResult<Self> {
        let n = robot.inner.n_legs();
        let (method, opts) = Options {
            method,
            ts,
            gain,
            epsilon,
            max_iterations,
            compensate_lead,
            max_drive_step,
            counts,
            calibration_tolerance,
        }
        .build(n)?;
        let inner =
            method.build(robot.inner.clone(), &opts).map_err(|e| lib_err(&format!("method {method}"), &e))?;
        Ok(Self { inner, robot: robot.inner.clone(), q: vec![0.0; n], rates_current: false })
    }

    /// The method's name (`newton`, `newton-x`, `newton-fdi`, `feedforward`, `feedback`).
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.method().name()
    }

    /// Sets the estimate to `pose` (x, y, psi), a pose of the robot, and takes the readings `q`
    /// (n, finite) as the sample there (for the differences).
    fn reset(&mut self, pose: Bound<'_, PyAny>, q: Bound<'_, PyAny>) -> PyResult<()> {
        let pose = reachable_pose(&self.robot, "pose", &pose)?;
        self.readings(&q)?;
        if let Some((_, c)) = first_non_finite(&self.q, self.q.len()) {
            return Err(EstimatorError::new_err(format!(
                "reset: reading q{} is not finite (a start needs a good sample; step() flags bad ones)",
                c + 1
            )));
        }
        self.inner.reset(pose, &self.q);
        self.rates_current = false;
        Ok(())
    }

    /// The first sample of a run, as `Robot.fk` treats it: `reset(pose, q)`, then Newton's
    /// family solves the sample from `pose` while the estimators keep `pose`. `pose` must be a
    /// pose of the robot; a non-finite reading is flagged in the status. Returns the status.
    #[pyo3(signature = (pose, q, dq = None, desired = None, ddq = None))]
    fn start(
        &mut self,
        pose: Bound<'_, PyAny>,
        q: Bound<'_, PyAny>,
        dq: Option<Bound<'_, PyAny>>,
        desired: Option<Bound<'_, PyAny>>,
        ddq: Option<Bound<'_, PyAny>>,
    ) -> PyResult<String> {
        let pose = reachable_pose(&self.robot, "pose", &pose)?;
        self.sample_step(&q, (dq.as_ref(), ddq.as_ref()), desired.as_ref(), 0, Some(pose))
    }

    /// One sample: the readings `q` (n) [rad], optionally measured velocities `dq` (n) [rad/s]
    /// and (Newton's family, eq. 21) accelerations `ddq` (n) [rad/s^2], the desired pose
    /// (feedforward) and the samples `missed` since the previous one. Returns the status string
    /// (`ok` when the sample was used); the estimate is `pose`.
    #[pyo3(signature = (q, dq = None, desired = None, missed = 0, ddq = None))]
    fn step(
        &mut self,
        q: Bound<'_, PyAny>,
        dq: Option<Bound<'_, PyAny>>,
        desired: Option<Bound<'_, PyAny>>,
        missed: i64,
        ddq: Option<Bound<'_, PyAny>>,
    ) -> PyResult<String> {
        let missed = count_arg("missed", missed, 0, i64::from(u32::MAX))?;
        self.sample_step(&q, (dq.as_ref(), ddq.as_ref()), desired.as_ref(), missed, None)
    }

    /// The current pose estimate (x, y, psi), an array of 3.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let x = self.inner.pose();
        Array1::from_vec(vec![x.x, x.y, x.z]).into_pyarray(py)
    }

    /// The velocity estimate (vx, vy, omega) of the last sample, or None where there is none:
    /// `newton` and `newton-x` have one (eq. 20) only from measured drive velocities (`dq`),
    /// the estimators their step's, `newton-fdi` the backward difference of its poses; a
    /// flagged sample (and a reset) has none, as `Robot.fk(rates=True)`'s NaN rows.
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let v = self.inner.velocity().filter(|_| self.rates_current)?;
        Some(Array1::from_vec(vec![v.x, v.y, v.z]).into_pyarray(py))
    }

    /// The acceleration estimate (ax, ay, alpha) of the last sample, or None: `newton` and
    /// `newton-x` have one (eq. 21) only from measured drive velocities and accelerations (`dq`
    /// and `ddq`); a flagged sample has none.
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        let a = self.inner.acceleration().filter(|_| self.rates_current)?;
        Some(Array1::from_vec(vec![a.x, a.y, a.z]).into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!("Estimator('{}', robot '{}')", self.inner.method().name(), self.robot.name())
    }

    /// `copy.copy(estimator)`: an independent estimator in the same state (its estimate, its
    /// last readings, Newton's warm start), to branch a run: both go on as the original would.
    /// (An estimator cannot be pickled: its state lives in Rust.)
    fn __copy__(&self) -> Self {
        self.clone()
    }

    /// `copy.deepcopy(estimator)`: as `copy.copy` (the robot it shares is immutable).
    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }
}

/// Plans a path into a trajectory sampled at `ts` (the native part of `parakin.plan`).
///
/// `source` is the path file's or G-code program's text (`gcode` says which) or `demo`;
/// `origin_name` names it in messages. Returns a dict of columns.
#[pyfunction]
#[pyo3(signature = (source, origin_name, gcode, ts, robot = None, limits = None, origin = None, scale = 1.0, stop_at_curvature_jumps = false, max_condition = None, max_samples = 20_000_000))]
#[allow(clippy::too_many_arguments)]
fn _plan<'py>(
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
) -> PyResult<Bound<'py, PyDict>> {
    let max_samples = count_arg("max_samples", max_samples, 1, i64::from(u32::MAX))? as usize;
    if !(ts.is_finite() && ts > 0.0) {
        return Err(PathError::new_err(format!("ts must be a positive number of seconds, got {ts}")));
    }
    if !(scale.is_finite() && scale > 0.0) {
        return Err(PathError::new_err(format!("scale must be a positive number, got {scale}")));
    }
    let robot = robot.map(|r| r.inner.clone());
    let home = robot.as_deref().map_or(Pose::new(0.5, 0.5, 0.0), parakin::Robot::home);
    // the limits given override the path file's (and G-code's defaults)
    let given = |name: &str| -> PyResult<Option<f64>> {
        match limits {
            Some(d) => match d.get_item(name)? {
                Some(v) if !v.is_none() => Ok(Some(v.extract()?)),
                _ => Ok(None),
            },
            None => Ok(None),
        }
    };
    let apply = |l: &mut Limits| -> PyResult<()> {
        for (name, slot) in [
            ("speed", &mut l.speed),
            ("accel", &mut l.accel),
            ("omega", &mut l.omega),
            ("alpha", &mut l.alpha),
            ("tolerance", &mut l.tolerance),
            ("drive_speed", &mut l.drive_speed),
            ("drive_accel", &mut l.drive_accel),
        ] {
            if let Some(v) = given(name)? {
                *slot = v;
            }
        }
        Ok(())
    };
    let mut warnings = Vec::new();
    let mut spec: PathSpec = if source == "demo" && !gcode {
        demo_path()
    } else if gcode {
        let mut l = Limits::default();
        apply(&mut l)?;
        l.validate().map_err(|e| lib_err(origin_name, &e))?;
        let origin = origin.map(|(x, y)| parakin::nalgebra::Vector2::new(x, y));
        let mut g = parakin::files::gcode_options(home, origin, scale, l);
        g.stop_at_curvature_jumps = stop_at_curvature_jumps;
        // the refusals as `name:line: why`, the placement by this function's arguments
        let gcode_err = |e: &parakin::Error| {
            PathError::new_err(parakin::files::program_message(origin_name, e, "origin=(x, y)", "scale="))
        };
        // with a robot, the program's toolpath is checked against its workspace first, as
        // `parakin plan --robot` does: the line that leaves it, and how to place the part
        if let Some(r) = robot.as_deref() {
            parakin::checks::check_gcode(source, &g, r).map_err(|e| gcode_err(&e))?;
        }
        let program = parse_gcode(source, &g).map_err(|e| gcode_err(&e))?;
        warnings = program.warnings;
        program.path
    } else {
        if scale != 1.0 || origin.is_some() {
            return Err(PathError::new_err(format!(
                "{origin_name}: origin and scale place G-code programs; this is a path file"
            )));
        }
        PathSpec::from_toml_str(source).map_err(|e| lib_err(origin_name, &e))?
    };
    if !gcode {
        apply(&mut spec.limits)?;
    }
    spec.stop_at_curvature_jumps |= stop_at_curvature_jumps;
    spec.limits.validate().map_err(|e| lib_err(origin_name, &e))?;
    if spec.limits.has_drive_limits() && robot.is_none() {
        return Err(PathError::new_err(format!(
            "{origin_name}: drive limits (drive_speed, drive_accel) need a robot"
        )));
    }
    let options = PlanOptions { robot: robot.clone(), ..PlanOptions::of(&spec, ts) };
    let name = origin_name.to_string();
    // the columns t, pose, velocity, acceleration; segment, line, motion
    type PlanColumns = ([Vec<f64>; 10], Vec<i64>, Vec<i64>, Vec<&'static str>);
    // with a robot, every sample is checked against it as `parakin plan --robot` does (reach,
    // conditioning, drive speeds)
    let check = parakin::checks::RobotCheck {
        max_condition: max_condition.unwrap_or(parakin::checks::RobotCheck::default().max_condition),
    };
    parakin::direct::max_condition(check.max_condition).map_err(|e| PathError::new_err(e.to_string()))?;
    let mut checker = robot.as_ref().map(|r| parakin::checks::RobotChecker::new(r.clone(), ts, check));
    let on_robot = robot.as_ref().map(|r| format!("{name} on robot '{}'", r.name())).unwrap_or_default();
    let columns = py.detach(move || -> PyResult<PlanColumns> {
        let mut stream =
            PlanStream::new(spec.segments.into_iter().map(Ok), options).map_err(|e| lib_err(&name, &e))?;
        let (mut f, mut segment, mut line, mut motion) =
            (<[Vec<f64>; 10]>::default(), Vec::new(), Vec::new(), Vec::new());
        for s in &mut stream {
            let s = s.map_err(|e| lib_err(&name, &e))?;
            if let Some(c) = checker.as_mut() {
                c.check(&s).map_err(|e| lib_err(&on_robot, &e))?;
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
        Ok((f, segment, line, motion))
    });
    let (f, segment, line, motion) = columns?;
    let d = PyDict::new(py);
    for (key, col) in ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"].into_iter().zip(f) {
        d.set_item(key, Array1::from_vec(col).into_pyarray(py))?;
    }
    d.set_item("segment", Array1::from_vec(segment).into_pyarray(py))?;
    d.set_item("line", Array1::from_vec(line).into_pyarray(py))?;
    let np = py.import("numpy")?;
    d.set_item("motion", np.call_method1("asarray", (motion,))?)?;
    let w = PyList::new(py, warnings)?;
    let out = PyDict::new(py);
    out.set_item("columns", d)?;
    out.set_item("warnings", w)?;
    Ok(out)
}

/// Collects a simulation's records as columns.
#[derive(Debug, Default)]
struct Columns {
    t: Vec<f64>,
    desired: Vec<f64>,
    plant: Vec<f64>,
    velocity: Vec<f64>,
    q: Vec<f64>,
    dq: Vec<f64>,
    torque: Vec<f64>,
    estimates: Vec<Vec<f64>>,
    codes: Vec<Vec<u32>>,
    labels: Vec<Labels>,
}

impl parakin::simulation::Sink for Columns {
    fn record(&mut self, r: &parakin::simulation::Record<'_>) {
        self.t.push(r.t);
        match r.desired {
            Some(d) => self.desired.extend_from_slice(&[d.pose.x, d.pose.y, d.pose.z]),
            None => self.desired.extend_from_slice(&[f64::NAN; 3]),
        }
        let (p, v) = (r.plant.pose, r.plant.velocity);
        self.plant.extend_from_slice(&[p.x, p.y, p.z]);
        self.velocity.extend_from_slice(&[v.x, v.y, v.z]);
        self.q.extend_from_slice(r.q);
        self.dq.extend_from_slice(r.dq);
        self.torque.extend_from_slice(r.torques);
        for (i, (x, status)) in r.estimates.iter().enumerate() {
            self.estimates[i].extend_from_slice(&[x.x, x.y, x.z]);
            let c = self.labels[i].code(*status);
            self.codes[i].push(c);
        }
    }
}

/// Runs a scenario (the native part of `parakin.simulate`): `text` is the scenario file's
/// text, `origin_name` names it, `base` resolves its file names; `max_periods` bounds the arrays
/// kept.
#[pyfunction]
#[pyo3(signature = (text, origin_name, base, max_periods = 20_000_000))]
fn _simulate<'py>(
    py: Python<'py>,
    text: &str,
    origin_name: &str,
    base: PathBuf,
    max_periods: u64,
) -> PyResult<Bound<'py, PyDict>> {
    // the G-code reader's notes on the scenario's path: Python warnings (in `parakin.simulate`)
    let mut notes = Vec::new();
    let scenario = parakin::files::load_scenario(
        text,
        origin_name,
        &base,
        parakin::files::Overrides::default(),
        &mut |w| notes.push(w),
    )
    .map_err(|e| any_err(&e))?;
    let scenario = Arc::new(scenario);
    let n = scenario.model.n_legs();
    let mut sim =
        parakin::simulation::Simulation::new(scenario.clone()).map_err(|e| lib_err(origin_name, &e))?;
    let names = sim.names().to_vec();
    let k = names.len();
    let name = origin_name.to_string();
    let periods = sim.steps().saturating_add(1);
    if periods > max_periods {
        return Err(ScenarioError::new_err(format!(
            "{name}: {periods} control periods (duration / ts) is more than max_periods = {max_periods}: a shorter duration, a larger ts, or a larger max_periods (the command `parakin simulate` streams any length to files)"
        )));
    }
    let (cols, summary) = py.detach(move || -> PyResult<(Columns, parakin::simulation::Summary)> {
        let mut c = Columns {
            estimates: vec![Vec::new(); k],
            codes: vec![Vec::new(); k],
            labels: (0..k).map(|_| Labels::default()).collect(),
            ..Columns::default()
        };
        let steps = sim.steps();
        let fail = |e: parakin::Error| lib_err(&name, &e);
        for j in 0..=steps {
            sim.control(j, &mut c).map_err(fail)?;
            if j < steps {
                sim.advance(j).map_err(fail)?;
            }
            if j % 4096 == 4095 {
                interrupted()?;
            }
        }
        Ok((c, sim.summary()))
    })?;
    let rows = cols.t.len();
    let d = PyDict::new(py);
    d.set_item("names", names.clone())?;
    d.set_item("notes", notes)?;
    d.set_item("t", Array1::from_vec(cols.t).into_pyarray(py))?;
    d.set_item("desired", to_array(py, cols.desired, rows, 3, false)?)?;
    d.set_item("plant", to_array(py, cols.plant, rows, 3, false)?)?;
    d.set_item("plant_velocity", to_array(py, cols.velocity, rows, 3, false)?)?;
    d.set_item("q", to_array(py, cols.q, rows, n, false)?)?;
    d.set_item("dq", to_array(py, cols.dq, rows, n, false)?)?;
    d.set_item("torque", to_array(py, cols.torque, rows, n, false)?)?;
    let estimates = PyDict::new(py);
    let status = PyDict::new(py);
    for (i, ((e, codes), labels)) in cols.estimates.into_iter().zip(cols.codes).zip(&cols.labels).enumerate()
    {
        estimates.set_item(&names[i], to_array(py, e, rows, 3, false)?)?;
        status.set_item(&names[i], labels.array(py, codes)?)?;
    }
    d.set_item("estimates", estimates)?;
    d.set_item("status", status)?;
    let json = serde_json::to_string(&summary).map_err(|e| ParakinError::new_err(e.to_string()))?;
    d.set_item("summary_json", json)?;
    Ok(d)
}

/// Readings (n a row) into drive angles in place: the robot's encoder offsets taken off, and no
/// pass over the rows where every offset is +0 (q - 0 is q, bit for bit).
fn angles_of_readings(robot: &parakin::Robot, q: &mut [f64]) {
    if has_offsets(robot) {
        q.chunks_mut(robot.n_legs()).for_each(|row| robot.from_readings(row));
    }
}

/// Whether a robot's readings differ from its drive angles (an encoder offset other than +0).
fn has_offsets(robot: &parakin::Robot) -> bool {
    robot.legs().iter().any(|l| l.encoder_offset.to_bits() != 0)
}

/// The cores `Robot.fk` runs on (every core the process may use).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |t| t.get())
}

/// Times the Rust loop of `Robot.fk` alone over readings already in Rust (for the benchmark
/// that sets the Python call beside it): `repeats` runs on `threads` cores (default: as
/// `Robot.fk`), returns each run's seconds.
#[pyfunction]
#[pyo3(signature = (robot, q, method, ts, repeats = 5, threads = None))]
#[allow(clippy::too_many_arguments)]
fn _time_rust_fk(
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
                let run = run_estimator(&mut estimator, r.home(), n, &q, (None, None), None, false, threads)?;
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

/// The native module `parakin._parakin`.
#[pymodule]
fn _parakin(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    // NumPy's C API is fetched here, at import, not inside the first call that returns an array
    // (where a Ctrl-C arriving meanwhile would turn into a panic)
    let _ = PyArray1::<f64>::zeros(py, 0, false);
    m.add_class::<Robot>()?;
    m.add_class::<Estimator>()?;
    m.add_function(wrap_pyfunction!(_plan, m)?)?;
    m.add_function(wrap_pyfunction!(_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(_time_rust_fk, m)?)?;
    m.add("ParakinError", py.get_type::<ParakinError>())?;
    m.add("RobotError", py.get_type::<RobotError>())?;
    m.add("UnreachableError", py.get_type::<UnreachableError>())?;
    m.add("EstimatorError", py.get_type::<EstimatorError>())?;
    m.add("PathError", py.get_type::<PathError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("CalibrationError", py.get_type::<CalibrationError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    m.add("METHODS", Method::ALL.iter().map(|m| m.name()).collect::<Vec<_>>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
