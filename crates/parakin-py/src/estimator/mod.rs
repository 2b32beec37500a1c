//! Direct kinematics from Python: the options an estimator is built from as Python gives them
//! ([`Options`], the gain), the checks that `Robot.fk` and the `Estimator` class share (the drive
//! rates a method uses, a start pose of the robot) and the `Estimator` class, one sample a call;
//! `Robot.fk`'s run over a whole log is fk.rs.

pub(crate) mod fk;

use std::sync::Arc;

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1};
use pyo3::prelude::*;

use parakin::Pose;
use parakin::direct::{DirectKinematics, Gain, Method, MethodOptions, OptionRequest, Sample};

use crate::arrays::{count_arg, first_non_finite, pose_of, rows_of};
use crate::errors::{EstimatorError, lib_err};
use crate::robot::Robot;

/// Refuses the drive rates that `method` would ignore: `ddq` (eq. 21) serves `newton` and
/// `newton-x` alone and needs `dq`; `newton-fdi` uses neither (it isolates a drive from the
/// readings alone).
pub(crate) fn check_rates(method: Method, dq: bool, ddq: bool) -> PyResult<()> {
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
pub(crate) fn reachable_pose(robot: &parakin::Robot, what: &str, pose: &Bound<'_, PyAny>) -> PyResult<Pose> {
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

/// A `method=` argument: a method's name (`default` where none is given); anything else is an
/// `EstimatorError` that lists the names (PyO3's own says only that an int is not a string).
pub(crate) fn method_name(method: Option<&Bound<'_, PyAny>>, default: &str) -> PyResult<String> {
    let Some(m) = method.filter(|m| !m.is_none()) else { return Ok(default.to_string()) };
    m.extract::<String>().map_err(|_| {
        let names: Vec<&str> = Method::ALL.iter().map(|m| m.name()).collect();
        let kind = m.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string());
        let shown = m.repr().map_or_else(|_| "?".to_string(), |r| r.to_string());
        EstimatorError::new_err(format!(
            "method must be a method's name, one of {}; got {shown} ({kind})",
            names.join(", ")
        ))
    })
}

/// The options an estimator is built from, as Python gives them (shared by `Robot.fk` and
/// `Estimator`).
pub(crate) struct Options<'a, 'py> {
    pub(crate) method: &'a str,
    pub(crate) ts: Option<f64>,
    pub(crate) gain: Option<Bound<'py, PyAny>>,
    pub(crate) epsilon: Option<f64>,
    pub(crate) max_iterations: Option<i64>,
    pub(crate) compensate_lead: bool,
    pub(crate) max_drive_step: Option<f64>,
    /// newton-fdi's threshold: the encoders' counts per revolution and the calibration tolerance.
    pub(crate) counts: Option<i64>,
    pub(crate) calibration_tolerance: Option<f64>,
}

impl Options<'_, '_> {
    pub(crate) fn build(self, n: usize) -> PyResult<(Method, MethodOptions)> {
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
    #[pyo3(signature = (robot, method = None, ts = None, gain = None, epsilon = None, max_iterations = None, compensate_lead = false, max_drive_step = None, counts = None, calibration_tolerance = None))]
    // Python's keywords are this constructor's parameters (the signature above: the options of
    // Robot.fk): they are gathered into the estimator's Options at once, which build it.
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &Robot,
        method: Option<Bound<'_, PyAny>>,
        ts: Option<f64>,
        gain: Option<Bound<'_, PyAny>>,
        epsilon: Option<f64>,
        max_iterations: Option<i64>,
        compensate_lead: bool,
        max_drive_step: Option<f64>,
        counts: Option<i64>,
        calibration_tolerance: Option<f64>,
    ) -> PyResult<Self> {
        let method = method_name(method.as_ref(), "feedback")?;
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
        let n = robot.inner.n_legs();
        let (method, opts) = options.build(n)?;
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
