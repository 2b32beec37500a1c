//! The `Robot` class: a robot built in, from a robot file or its TOML, its parameters as Python
//! values, its robot file and MuJoCo model, and the calls on it: the kinematics over arrays
//! (`ik`, `passive`, `jacobian`, `conditioning`, `condition_number`), the workspace map, direct
//! kinematics over a log (`fk`: its arguments gathered here, its run in estimator/fk.rs) and the
//! dynamics (`forward_dynamics`, `integrate`).
//!
//! PyO3 takes one `#[pymethods]` block a class (more need its `multiple-pymethods` feature and
//! the `inventory` crate), so every method Python sees, with its docstring, is in this file.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;

use parakin::dynamics::{Dynamics, State, rk4_step};
use parakin::kinematics::{condition_number, conditioning, inverse_kinematics_into, jacobian};
use parakin::{Pose, Real};

use crate::arrays::{count_arg, first_non_finite, pose_of, rows_of, to_array, vector_of};
use crate::errors::{ParakinError, RobotError, any_err, lib_err};
use crate::estimator::Options;
use crate::estimator::fk::FkRequest;
use crate::interrupt::{CHECK_EVERY, interrupted};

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
    pub(crate) inner: Arc<parakin::Robot>,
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
        parakin::files::read_robot(&path).map(|r| Self { inner: Arc::new(r) }).map_err(|e| any_err(&e))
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
    /// `max_condition`). `resolution` is 2 to 2000 points a side (as `parakin workspace`), `psi_samples` 1 to 3600. On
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
        let most = parakin::kinematics::MAX_MAP_RESOLUTION as i64;
        let resolution = count_arg("resolution", resolution, 2, most)? as usize;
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
    #[pyo3(signature = (q, method = None, ts = None, gain = None, start = None, desired = None, dq = None, epsilon = None, max_iterations = None, compensate_lead = false, max_drive_step = None, ddq = None, rates = false, counts = None, calibration_tolerance = None, max_condition = None))]
    // Python's keywords are this method's parameters (the signature above, which is the
    // interface): they are gathered into an FkRequest (the estimator's Options among them) at
    // once, and estimator/fk.rs runs that.
    #[allow(clippy::too_many_arguments)]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: Bound<'py, PyAny>,
        method: Option<Bound<'py, PyAny>>,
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
        let method = crate::estimator::method_name(method.as_ref(), "newton")?;
        let options = Options {
            method: &method,
            ts,
            gain,
            epsilon,
            max_iterations,
            compensate_lead,
            max_drive_step,
            counts,
            calibration_tolerance,
        };
        FkRequest { q, options, start, desired, dq, ddq, rates, max_condition }.run(py, &self.inner)
    }

    /// Inverse dynamics (eq. 2) with the redundant drive: the drive torques [N m] (an array of
    /// n) that give the platform `acceleration` at the state `pose`, `velocity`, split as
    /// `distribution` says: `minimum-norm`, `optimal` (least-norm within every `torque_limit`),
    /// `preloaded` (the minimum-norm torques plus `torque_min` along the null space) or
    /// `backlash-free` (every |u_i| >= `torque_min` with the null space's signs, drive 1
    /// positive). With `wrench=True` it returns the wrench J1^T u (3) that every split gives.
    #[pyo3(signature = (pose, velocity, acceleration, distribution = "minimum-norm", torque_min = 0.0, wrench = false))]
    // Python's keywords are the parameters
    #[allow(clippy::too_many_arguments)]
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        pose: Bound<'py, PyAny>,
        velocity: Bound<'py, PyAny>,
        acceleration: Bound<'py, PyAny>,
        distribution: &str,
        torque_min: f64,
        wrench: bool,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        use parakin::dynamics::Distribution;
        let state = State { pose: pose_of("pose", &pose)?, velocity: pose_of("velocity", &velocity)? };
        let acc = pose_of("acceleration", &acceleration)?;
        if !(torque_min.is_finite() && torque_min >= 0.0) {
            return Err(ParakinError::new_err(format!(
                "torque_min must be zero or a positive torque [N m], got {torque_min}"
            )));
        }
        let dist = match distribution {
            "minimum-norm" => Distribution::MinimumNorm,
            "optimal" => Distribution::Optimal,
            "preloaded" => Distribution::Preloaded(torque_min),
            "backlash-free" => Distribution::BacklashFree(torque_min),
            other => {
                return Err(ParakinError::new_err(format!(
                    "distribution must be one of minimum-norm, optimal, preloaded, backlash-free, got {other:?}"
                )));
            }
        };
        let dynamics = Dynamics::new(self.inner.clone());
        let u = dynamics.inverse(&state, &acc, dist).map_err(|e| lib_err("inverse dynamics", &e))?;
        if wrench {
            let j = jacobian(&self.inner, &state.pose).map_err(|e| lib_err("inverse dynamics", &e))?;
            let w: Vec<f64> = (0..3).map(|k| (0..u.len()).map(|i| j[(i, k)] * u[i]).sum()).collect();
            return Ok(Array1::from_vec(w).into_pyarray(py));
        }
        Ok(Array1::from_vec(u).into_pyarray(py))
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
