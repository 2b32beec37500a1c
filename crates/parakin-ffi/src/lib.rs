//! A stable C ABI for controllers: robots (built-in or from a robot file), inverse kinematics,
//! J1, Newton's method, and every direct-kinematics method of the library's registry
//! (`parakin_estimator_create` by name; the feedback (eq. 35) and feedforward (eq. 26) estimators
//! also with their own options), and the path controllers of the library's `control` layer (PD,
//! computed torque, with the torque limits) as create/step/free. Every function returns a [`ParakinStatus`] code (0 = ok); the message of the
//! last error on the calling thread is [`parakin_last_error`]. No panic crosses the boundary:
//! every entry point catches unwinding and reports [`ParakinStatus::Panic`].
//!
//! Handles are opaque. An estimator shares the robot (reference-counted), so the robot handle may
//! be freed while the estimator lives. The step functions allocate nothing.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;

use parakin::control::{ComputedTorque, Control, ControlInput, Desired, Pd, Saturation};
use parakin::direct::{
    DirectKinematics, Estimator, Gain, Method, MethodOptions, Newton, NewtonOptions, Sample, Status,
};
use parakin::dynamics::Distribution;
use parakin::kinematics::{inverse_kinematics_into, jacobian_into};
use parakin::nalgebra::Vector3;
use parakin::{Error, ErrorKind, Pose, Robot};

/// Result codes of every function.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParakinStatus {
    /// Success.
    Ok = 0,
    /// A null pointer, a wrong length or an invalid option.
    InvalidArgument = 1,
    /// A robot file that cannot be read or is not valid.
    RobotFile = 2,
    /// A pose out of reach of a leg.
    Unreachable = 3,
    /// A singular configuration (serial or parallel).
    Singular = 4,
    /// Newton's method did not converge.
    NotConverged = 5,
    /// A non-finite input (NaN or infinity).
    NonFinite = 6,
    /// A feedback gain outside its stability bound 0 <= k < 2/Ts.
    GainOutOfBounds = 7,
    /// A measurement rejected by an estimator (a jump or a missing desired pose); estimate held.
    Rejected = 8,
    /// An internal error (a caught panic); please report it.
    Panic = 9,
    /// `newton-fdi` found a drive inconsistent with the others and excluded it: the estimate was
    /// updated from the remaining drives and written (the drive is named by `parakin_last_error`).
    Isolated = 10,
    /// `newton-fdi` found the drives inconsistent with each other but cannot tell which drive is
    /// at fault (a slow fault): the estimate (the least-squares pose of all drives) is written.
    Inconsistent = 11,
}

/// An opaque robot.
#[derive(Debug)]
pub struct ParakinRobot {
    robot: Arc<Robot>,
}

/// An opaque estimator of any method; it shares the robot (an `Arc`), so the robot handle may be
/// freed first.
#[derive(Debug)]
pub struct ParakinEstimator {
    estimator: Estimator,
    n: usize,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_error(msg: &str) {
    LAST_ERROR.with(|e| *e.borrow_mut() = CString::new(msg.replace('\0', " ")).unwrap_or_default());
}

fn fail(code: ParakinStatus, msg: &str) -> ParakinStatus {
    set_error(msg);
    code
}

/// The status of an error's kind: the one map from the library's kinds to the C codes.
fn kind_status(kind: ErrorKind) -> ParakinStatus {
    match kind {
        ErrorKind::Unreachable => ParakinStatus::Unreachable,
        ErrorKind::Singular | ErrorKind::Numerical => ParakinStatus::Singular,
        ErrorKind::NonFinite => ParakinStatus::NonFinite,
        ErrorKind::StabilityBound => ParakinStatus::GainOutOfBounds,
        ErrorKind::Robot | ErrorKind::File => ParakinStatus::RobotFile,
        _ => ParakinStatus::InvalidArgument,
    }
}

fn from_error(e: &Error) -> ParakinStatus {
    fail(kind_status(e.kind()), &e.to_string())
}

fn from_status(s: Status) -> ParakinStatus {
    let code = match s {
        Status::Converged { .. } | Status::Updated => return ParakinStatus::Ok,
        Status::OutOfIterations { .. } => ParakinStatus::NotConverged,
        Status::Singular => ParakinStatus::Singular,
        Status::NonFinite { .. }
        | Status::NonFinitePose
        | Status::NonFiniteVelocity { .. }
        | Status::NonFiniteAcceleration { .. } => ParakinStatus::NonFinite,
        Status::Unreachable { .. } => ParakinStatus::Unreachable,
        Status::Isolated { .. } => ParakinStatus::Isolated,
        Status::Inconsistent => ParakinStatus::Inconsistent,
        Status::Dimension => ParakinStatus::InvalidArgument,
        _ => ParakinStatus::Rejected,
    };
    fail(code, &format!("estimator: {s}"))
}

/// Runs `f`, turning a panic into [`ParakinStatus::Panic`].
fn guard(f: impl FnOnce() -> ParakinStatus) -> ParakinStatus {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|_| fail(ParakinStatus::Panic, "internal error (panic)"))
}

/// The message of the last error on this thread (empty if none); valid until the next call that
/// fails on this thread.
#[unsafe(no_mangle)]
pub extern "C" fn parakin_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

fn put_robot(robot: Robot, out: *mut *mut ParakinRobot) -> ParakinStatus {
    // SAFETY: `out` was checked non-null by the caller of this helper.
    unsafe { *out = Box::into_raw(Box::new(ParakinRobot { robot: Arc::new(robot) })) };
    ParakinStatus::Ok
}

/// A built-in robot by name (`paper`, `paper3`, `ring3`..`ring8`).
///
/// # Safety
/// `name` must be a NUL-terminated string and `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_robot_builtin(
    name: *const c_char,
    out: *mut *mut ParakinRobot,
) -> ParakinStatus {
    guard(|| {
        if name.is_null() || out.is_null() {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        }
        // SAFETY: checked non-null; the caller promises a NUL-terminated string.
        let name = unsafe { CStr::from_ptr(name) }.to_string_lossy();
        match Robot::builtin(&name) {
            Some(r) => put_robot(r, out),
            None => fail(ParakinStatus::InvalidArgument, &format!("no built-in robot '{name}'")),
        }
    })
}

/// A robot from a robot file (docs/formats.md#robot-file).
///
/// # Safety
/// `path` must be a NUL-terminated string and `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_robot_from_file(
    path: *const c_char,
    out: *mut *mut ParakinRobot,
) -> ParakinStatus {
    guard(|| {
        if path.is_null() || out.is_null() {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        }
        // SAFETY: checked non-null; the caller promises a NUL-terminated string.
        let path = unsafe { CStr::from_ptr(path) }.to_string_lossy().into_owned();
        match parakin::files::read_robot(std::path::Path::new(&path)) {
            Ok(r) => put_robot(r, out),
            Err(e) => fail(kind_status(e.kind()), &parakin::files::message(&e)),
        }
    })
}

/// Frees a robot (null is ignored).
///
/// # Safety
/// `robot` must come from a `parakin_robot_*` constructor and not be used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_robot_free(robot: *mut ParakinRobot) {
    if !robot.is_null() {
        // SAFETY: created by Box::into_raw in put_robot; the caller gives up the handle.
        drop(unsafe { Box::from_raw(robot) });
    }
}

/// The number of legs (drives) n, or 0 for a null handle.
///
/// # Safety
/// `robot` must be a valid handle or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_robot_legs(robot: *const ParakinRobot) -> usize {
    // SAFETY: the caller promises a valid handle or null.
    unsafe { robot.as_ref() }.map_or(0, |r| r.robot.n_legs())
}

/// # Safety
/// `p` must point to `len` readable doubles.
unsafe fn slice<'a>(p: *const f64, len: usize) -> Option<&'a [f64]> {
    // SAFETY: the caller promises `len` readable values.
    (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts(p, len) })
}

/// # Safety
/// `p` must point to `len` writable doubles.
unsafe fn slice_mut<'a>(p: *mut f64, len: usize) -> Option<&'a mut [f64]> {
    // SAFETY: the caller promises `len` writable values.
    (!p.is_null()).then(|| unsafe { std::slice::from_raw_parts_mut(p, len) })
}

fn pose_of(p: &[f64]) -> Pose {
    Pose::new(p[0], p[1], p[2])
}

/// Inverse kinematics q1 = f1(x) (eq. 22): writes the n drive angles of `pose` (x, y, psi) into `q`.
///
/// # Safety
/// `robot` valid; `pose` 3 readable doubles; `q` n writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_ik(
    robot: *const ParakinRobot,
    pose: *const f64,
    q: *mut f64,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(r) = (unsafe { robot.as_ref() }) else {
            return fail(ParakinStatus::InvalidArgument, "null robot");
        };
        let n = r.robot.n_legs();
        // SAFETY: as above.
        let (Some(x), Some(q)) = (unsafe { slice(pose, 3) }, unsafe { slice_mut(q, n) }) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        match inverse_kinematics_into(&r.robot, &pose_of(x), q) {
            Ok(()) => ParakinStatus::Ok,
            Err(e) => from_error(&e),
        }
    })
}

/// The Jacobian J1 of eq. (23) at `pose`, n x 3, written row by row into `j` (3n doubles).
///
/// # Safety
/// `robot` valid; `pose` 3 readable doubles; `j` 3n writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_jacobian(
    robot: *const ParakinRobot,
    pose: *const f64,
    j: *mut f64,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(r) = (unsafe { robot.as_ref() }) else {
            return fail(ParakinStatus::InvalidArgument, "null robot");
        };
        let n = r.robot.n_legs();
        // SAFETY: as above.
        let (Some(x), Some(out)) = (unsafe { slice(pose, 3) }, unsafe { slice_mut(j, 3 * n) }) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        let mut rows = vec![Vector3::zeros(); n];
        match jacobian_into(&r.robot, &pose_of(x), &mut rows) {
            Ok(()) => {
                for (i, row) in rows.iter().enumerate() {
                    out[3 * i..3 * i + 3].copy_from_slice(row.as_slice());
                }
                ParakinStatus::Ok
            }
            Err(e) => from_error(&e),
        }
    })
}

/// How [`parakin_inverse_dynamics`] splits the torques among the drives.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParakinDistribution {
    /// The least sum of squared torques.
    MinimumNorm = 0,
    /// The least-norm torques within every drive's `torque_limit` (`plan --dynamics`).
    Optimal = 1,
    /// The minimum-norm torques plus `torque_min` along the null space of J1^T.
    Preloaded = 2,
    /// Every |u_i| >= `torque_min` with the null space's signs, drive 1 positive (`plan
    /// --dynamics` with a `torque_min`).
    BacklashFree = 3,
}

/// Inverse dynamics (eq. 2) with the redundant drive: the drive torques `u` (n) that give the
/// platform `acceleration` (3) at the state `pose`, `velocity` (3 each), split as `distribution`
/// (a [`ParakinDistribution`]) says (`torque_min` \[N m\] for `Preloaded` and `BacklashFree`, else ignored): the torques
/// `parakin plan --dynamics` writes as tau1..tauN for a trajectory sample (with `Optimal`, or
/// `BacklashFree` and the path's `torque_min`). Allocates nothing.
///
/// # Safety
/// `robot` valid; `pose`, `velocity`, `acceleration` 3 readable doubles each; `u` n writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_inverse_dynamics(
    robot: *const ParakinRobot,
    pose: *const f64,
    velocity: *const f64,
    acceleration: *const f64,
    distribution: i32,
    torque_min: f64,
    u: *mut f64,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(r) = (unsafe { robot.as_ref() }) else {
            return fail(ParakinStatus::InvalidArgument, "null robot");
        };
        let n = r.robot.n_legs();
        // SAFETY: as above.
        let (Some(x), Some(v), Some(a), Some(u)) = (
            unsafe { slice(pose, 3) },
            unsafe { slice(velocity, 3) },
            unsafe { slice(acceleration, 3) },
            unsafe { slice_mut(u, n) },
        ) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        if !(torque_min.is_finite() && torque_min >= 0.0) {
            return fail(
                ParakinStatus::InvalidArgument,
                &format!("torque_min must be zero or positive, got {torque_min}"),
            );
        }
        if !x.iter().chain(v).chain(a).all(|c| c.is_finite()) {
            return fail(ParakinStatus::NonFinite, "a pose, velocity or acceleration that is not finite");
        }
        // (an int, not the enum: C may pass any value, and Rust may not receive an invalid enum)
        let dist = match distribution {
            d if d == ParakinDistribution::MinimumNorm as i32 => Distribution::MinimumNorm,
            d if d == ParakinDistribution::Optimal as i32 => Distribution::Optimal,
            d if d == ParakinDistribution::Preloaded as i32 => Distribution::Preloaded(torque_min),
            d if d == ParakinDistribution::BacklashFree as i32 => Distribution::BacklashFree(torque_min),
            other => {
                return fail(
                    ParakinStatus::InvalidArgument,
                    &format!(
                        "distribution must be 0 (minimum norm), 1 (optimal), 2 (preloaded) or 3 (backlash-free), got {other}"
                    ),
                );
            }
        };
        let state = parakin::dynamics::State { pose: pose_of(x), velocity: pose_of(v) };
        let mut rows = [Vector3::zeros(); MAX_LEGS];
        if n > MAX_LEGS {
            return fail(
                ParakinStatus::InvalidArgument,
                "more legs than the C interface's inverse dynamics takes",
            );
        }
        match parakin::dynamics::Dynamics::new(r.robot.clone()).inverse_into(
            &state,
            &pose_of(a),
            dist,
            &mut rows[..n],
            u,
        ) {
            Ok(()) => ParakinStatus::Ok,
            Err(e) => from_error(&e),
        }
    })
}

/// The most legs [`parakin_inverse_dynamics`] takes (its scratch is on the stack).
const MAX_LEGS: usize = 16;

/// Newton's method (eqs. 17–19): the pose (least squares for a redundant robot) whose drive
/// angles are `q` (n values), from `start` (3 values); writes `pose_out` (3) and, if not null,
/// the iterations taken.
///
/// # Safety
/// `robot` valid; `q` n readable doubles; `start` 3 readable; `pose_out` 3 writable;
/// `iterations` null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_newton(
    robot: *const ParakinRobot,
    q: *const f64,
    start: *const f64,
    pose_out: *mut f64,
    iterations: *mut u32,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(r) = (unsafe { robot.as_ref() }) else {
            return fail(ParakinStatus::InvalidArgument, "null robot");
        };
        let n = r.robot.n_legs();
        // SAFETY: as above.
        let (Some(q), Some(s), Some(out)) =
            (unsafe { slice(q, n) }, unsafe { slice(start, 3) }, unsafe { slice_mut(pose_out, 3) })
        else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        let mut newton = Newton::new(r.robot.clone(), NewtonOptions::default());
        let report = newton.solve(q, &pose_of(s));
        if !iterations.is_null() {
            // SAFETY: non-null, the caller promises it is writable.
            unsafe { *iterations = report.iterations };
        }
        let code = from_status(report.status);
        if code == ParakinStatus::Ok {
            out.copy_from_slice(newton.pose().as_slice());
        }
        code
    })
}

/// The robot of a `parakin_*_create` call whose handle goes to `out`: "null robot" or "null
/// argument" when either pointer is null.
///
/// # Safety
/// `robot` null or valid.
unsafe fn robot_for<'a, T>(
    robot: *const ParakinRobot,
    out: *mut *mut T,
) -> Result<&'a ParakinRobot, ParakinStatus> {
    // SAFETY: null or valid, as the caller promises.
    let Some(r) = (unsafe { robot.as_ref() }) else {
        return Err(fail(ParakinStatus::InvalidArgument, "null robot"));
    };
    if out.is_null() {
        return Err(fail(ParakinStatus::InvalidArgument, "null argument"));
    }
    Ok(r)
}

fn make_estimator(
    r: &ParakinRobot,
    out: *mut *mut ParakinEstimator,
    method: Method,
    options: &MethodOptions,
) -> ParakinStatus {
    match method.build(r.robot.clone(), options) {
        Ok(estimator) => {
            let e = ParakinEstimator { estimator, n: r.robot.n_legs() };
            // SAFETY: `out` checked non-null by the caller of this helper.
            unsafe { *out = Box::into_raw(Box::new(e)) };
            ParakinStatus::Ok
        }
        Err(e) => from_error(&e),
    }
}

/// An estimator of any direct-kinematics method by its name (`newton`, `newton-x`, `newton-fdi`,
/// `feedforward`, `feedback`, the names of `parakin fk --method`) with period `ts` \[s\] and the
/// method's default options (feedback: K = 10 I; newton-fdi: 2^16 counts, 0.5 mm calibration
/// tolerance), started at the robot's home pose. An unknown name is `InvalidArgument`.
///
/// # Safety
/// `robot` valid; `method` a NUL-terminated string; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_estimator_create(
    robot: *const ParakinRobot,
    method: *const c_char,
    ts: f64,
    out: *mut *mut ParakinEstimator,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let r = match unsafe { robot_for(robot, out) } {
            Ok(r) => r,
            Err(code) => return code,
        };
        if method.is_null() {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        }
        // SAFETY: non-null, NUL-terminated as promised.
        let Ok(name) = unsafe { CStr::from_ptr(method) }.to_str() else {
            return fail(ParakinStatus::InvalidArgument, "the method name is not UTF-8");
        };
        let method: Method = match name.parse() {
            Ok(m) => m,
            Err(e) => return from_error(&e),
        };
        make_estimator(r, out, method, &MethodOptions { ts, ..MethodOptions::default() })
    })
}

/// The feedback estimator of eq. (35) with period `ts` \[s\] and gains `gains` (`n_gains` = 1 for
/// K = k I, or n), started at the robot's home pose.
///
/// # Safety
/// `robot` valid; `gains` `n_gains` readable doubles; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_feedback_create(
    robot: *const ParakinRobot,
    ts: f64,
    gains: *const f64,
    n_gains: usize,
    out: *mut *mut ParakinEstimator,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let (Some(r), Some(g)) = (unsafe { robot.as_ref() }, unsafe { slice(gains, n_gains) }) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        if out.is_null() {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        }
        let gain = if g.len() == 1 { Gain::Uniform(g[0]) } else { Gain::PerDrive(g.to_vec()) };
        make_estimator(r, out, Method::Feedback, &MethodOptions { ts, gain, ..MethodOptions::default() })
    })
}

/// The feedforward estimator of eq. (26) with period `ts` \[s\], started at the robot's home pose.
///
/// # Safety
/// `robot` valid; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_feedforward_create(
    robot: *const ParakinRobot,
    ts: f64,
    out: *mut *mut ParakinEstimator,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let r = match unsafe { robot_for(robot, out) } {
            Ok(r) => r,
            Err(code) => return code,
        };
        make_estimator(r, out, Method::Feedforward, &MethodOptions { ts, ..MethodOptions::default() })
    })
}

/// Sets the estimate to `pose` (3) with `q` (n) as the start sample (for the differences).
///
/// # Safety
/// `est` valid; `pose` 3 readable doubles; `q` n readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_estimator_reset(
    est: *mut ParakinEstimator,
    pose: *const f64,
    q: *const f64,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(e) = (unsafe { est.as_mut() }) else {
            return fail(ParakinStatus::InvalidArgument, "null estimator");
        };
        // SAFETY: as above.
        let (Some(x), Some(q)) = (unsafe { slice(pose, 3) }, unsafe { slice(q, e.n) }) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        e.estimator.reset(pose_of(x), q);
        ParakinStatus::Ok
    })
}

/// One step with the measured drive angles `q` (n), optional measured velocities `dq` (n, or
/// null for backward differences) and the desired pose `desired` (3; needed by feedforward, null
/// otherwise); writes the estimate into `pose_out` (3). On a rejected sample the estimate is held
/// and written, and the code says why. Allocates nothing.
///
/// # Safety
/// `est` valid; `q` n readable; `dq` null or n readable; `desired` null or 3 readable;
/// `pose_out` 3 writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_estimator_step(
    est: *mut ParakinEstimator,
    q: *const f64,
    dq: *const f64,
    desired: *const f64,
    pose_out: *mut f64,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(e) = (unsafe { est.as_mut() }) else {
            return fail(ParakinStatus::InvalidArgument, "null estimator");
        };
        let n = e.n;
        // SAFETY: as above.
        let (Some(q), Some(out)) = (unsafe { slice(q, n) }, unsafe { slice_mut(pose_out, 3) }) else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        // SAFETY: null or readable, as promised.
        let dq = unsafe { slice(dq, n) };
        // SAFETY: null or readable, as promised.
        let desired = unsafe { slice(desired, 3) }.map(pose_of);
        let d = &mut e.estimator;
        let status = d.step(&Sample { q, dq, ddq: None, desired, missed: 0 });
        out.copy_from_slice(d.pose().as_slice());
        from_status(status)
    })
}

/// Frees an estimator (null is ignored).
///
/// # Safety
/// `est` must come from a `parakin_*_create` function and not be used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_estimator_free(est: *mut ParakinEstimator) {
    if est.is_null() {
        return;
    }
    // SAFETY: created by Box::into_raw in make_estimator; the caller gives up the handle.
    drop(unsafe { Box::from_raw(est) });
}

/// An opaque path controller (PD in drive space or computed torque) with the robot's torque
/// limits: the library's `control` layer, the same code `parakin simulate` and `parakin rt` run.
pub struct ParakinController {
    controller: Box<dyn Control + Send>,
    saturation: Saturation,
    n: usize,
}

impl std::fmt::Debug for ParakinController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ParakinController")
            .field("kind", &self.controller.name())
            .field("legs", &self.n)
            .finish()
    }
}

fn put_controller(
    r: &ParakinRobot,
    controller: Box<dyn Control + Send>,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    let c = ParakinController { controller, saturation: Saturation::new(&r.robot), n: r.robot.n_legs() };
    // SAFETY: `out` checked non-null by the caller of this helper.
    unsafe { *out = Box::into_raw(Box::new(c)) };
    ParakinStatus::Ok
}

/// Which controller [`make_controller`] makes.
#[derive(Clone, Copy)]
enum Made {
    /// PD in drive space.
    Pd,
    /// Computed torque with a preload (0: the minimum-norm torques).
    Preloaded(f64),
    /// Computed torque with the optimal split.
    Optimal,
    /// Computed torque with the backlash-free split and its least torque.
    BacklashFree(f64),
}

/// PD or computed torque on `robot`, as `made` says.
///
/// # Safety
/// `robot` null or valid; `out` null or a valid pointer to a handle.
unsafe fn make_controller(
    robot: *const ParakinRobot,
    kp: f64,
    kd: f64,
    made: Made,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    let preload = match made {
        Made::Pd => None,
        Made::Preloaded(p) => Some(p),
        Made::Optimal => Some(0.0),
        Made::BacklashFree(t) => Some(t),
    };
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let r = match unsafe { robot_for(robot, out) } {
            Ok(r) => r,
            Err(code) => return code,
        };
        let p = preload.unwrap_or(0.0);
        if !(kp.is_finite() && kp >= 0.0 && kd.is_finite() && kd >= 0.0 && p.is_finite() && p >= 0.0) {
            let what = match made {
                Made::BacklashFree(_) => format!(", torque_min = {p}"),
                _ if preload.is_some() => format!(", preload = {p}"),
                _ => String::new(),
            };
            return fail(
                ParakinStatus::InvalidArgument,
                &format!("controller gains must be non-negative, got kp = {kp}, kd = {kd}{what}"),
            );
        }
        let controller: Box<dyn Control + Send> = match made {
            Made::Pd => Box::new(Pd::new(r.robot.clone(), kp, kd)),
            Made::Preloaded(p) => {
                let distribution =
                    if p > 0.0 { Distribution::Preloaded(p) } else { Distribution::MinimumNorm };
                Box::new(ComputedTorque::new(r.robot.clone(), kp, kd, distribution))
            }
            Made::Optimal => Box::new(ComputedTorque::new(r.robot.clone(), kp, kd, Distribution::Optimal)),
            Made::BacklashFree(t) => {
                Box::new(ComputedTorque::new(r.robot.clone(), kp, kd, Distribution::BacklashFree(t)))
            }
        };
        put_controller(r, controller, out)
    })
}

/// PD control in drive space: u = kp (q1d - q1M) + kd (q1d' - q1M'), with q1d = f1(x_d) (eq. 22)
/// and q1d' = J1(x_d) x_d' (eq. 23) on the robot's model.
///
/// # Safety
/// `robot` valid; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_pd_create(
    robot: *const ParakinRobot,
    kp: f64,
    kd: f64,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe { make_controller(robot, kp, kd, Made::Pd, out) }
}

/// Computed torque on a pose estimate: x'' = x_d'' + kd (x_d' - x^') + kp (x_d - x^), with
/// x^' = J1^+(x^) q1M' (eq. 25) and u from the inverse dynamics (eq. 2); `preload` > 0 adds an
/// internal preload of the redundant drives along the null space of J1^T \[N m\] (0: the
/// minimum-norm torques).
///
/// # Safety
/// `robot` valid; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_computed_torque_create(
    robot: *const ParakinRobot,
    kp: f64,
    kd: f64,
    preload: f64,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe { make_controller(robot, kp, kd, Made::Preloaded(preload), out) }
}

/// Computed torque as [`parakin_computed_torque_create`], its torques the least-norm ones within
/// every drive's `torque_limit` (the minimum-norm torques where they are within; else moved along
/// the null space of J1^T just far enough, a weaker drive taking less; where no split is within
/// the limits, the one whose largest share of its limit is least).
///
/// # Safety
/// `robot` valid; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_computed_torque_optimal_create(
    robot: *const ParakinRobot,
    kp: f64,
    kd: f64,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe { make_controller(robot, kp, kd, Made::Optimal, out) }
}

/// Computed torque as [`parakin_computed_torque_create`], its torques backlash-free: every drive
/// keeps |u_i| >= `torque_min` \[N m\] with a sign that never changes (the signs of the null
/// space of J1^T, drive 1 positive: (+, -, +, -) on the `paper` robot), the least such preload
/// within every drive's `torque_limit`; where none is within them, the largest preload that is.
///
/// # Safety
/// `robot` valid; `out` a valid pointer to a handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_computed_torque_backlash_free_create(
    robot: *const ParakinRobot,
    kp: f64,
    kd: f64,
    torque_min: f64,
    out: *mut *mut ParakinController,
) -> ParakinStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe { make_controller(robot, kp, kd, Made::BacklashFree(torque_min), out) }
}

/// Forgets the run so far (call before the first period).
///
/// # Safety
/// `c` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_controller_reset(c: *mut ParakinController) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(c) = (unsafe { c.as_mut() }) else {
            return fail(ParakinStatus::InvalidArgument, "null controller");
        };
        c.controller.reset();
        ParakinStatus::Ok
    })
}

/// One control period: the measured drive angles `q` (n) and velocities `dq` (n), the desired
/// pose `desired` (3), its velocity and acceleration (3 each, or null for rest), and the pose
/// estimate `estimate` (3; used by computed torque, null for PD) give the torques `u_out` (n),
/// clamped at the robot's torque limits; `saturated` (null or writable) receives how many drives
/// were clamped. Allocates nothing.
///
/// # Safety
/// `c` valid; `q`, `dq` n readable doubles; `desired` 3 readable; `desired_velocity`,
/// `desired_acceleration`, `estimate` null or 3 readable (`estimate` not null for computed torque);
/// `u_out` n writable and not overlapping any input; `saturated` null or writable.
#[unsafe(no_mangle)]
// The C signature is the interface (include/parakin.h): a C caller passes plain arrays, one
// argument each, so the arguments cannot be grouped into a Rust type here.
#[allow(clippy::too_many_arguments)]
pub unsafe extern "C" fn parakin_controller_step(
    c: *mut ParakinController,
    q: *const f64,
    dq: *const f64,
    desired: *const f64,
    desired_velocity: *const f64,
    desired_acceleration: *const f64,
    estimate: *const f64,
    u_out: *mut f64,
    saturated: *mut u32,
) -> ParakinStatus {
    guard(|| {
        // SAFETY: the caller's promises, checked for null.
        let Some(c) = (unsafe { c.as_mut() }) else {
            return fail(ParakinStatus::InvalidArgument, "null controller");
        };
        let n = c.n;
        // SAFETY: as above.
        let (Some(q), Some(dq), Some(xd), Some(u)) =
            (unsafe { slice(q, n) }, unsafe { slice(dq, n) }, unsafe { slice(desired, 3) }, unsafe {
                slice_mut(u_out, n)
            })
        else {
            return fail(ParakinStatus::InvalidArgument, "null argument");
        };
        // SAFETY: null or readable, as promised.
        let (v, a, e) =
            unsafe { (slice(desired_velocity, 3), slice(desired_acceleration, 3), slice(estimate, 3)) };
        let desired = Desired {
            pose: pose_of(xd),
            velocity: v.map_or(Pose::zeros(), pose_of),
            acceleration: a.map_or(Pose::zeros(), pose_of),
        };
        let estimate = match e {
            Some(e) => pose_of(e),
            None if c.controller.name() == "computed-torque" => {
                return fail(ParakinStatus::InvalidArgument, "computed torque needs the pose estimate");
            }
            None => desired.pose,
        };
        let input = ControlInput { desired, q, dq, estimate };
        if let Err(err) = c.controller.step(&input, u) {
            return from_error(&err);
        }
        let before: u64 = c.saturation.counts().iter().sum();
        c.saturation.apply(u);
        if !saturated.is_null() {
            let after: u64 = c.saturation.counts().iter().sum();
            // SAFETY: non-null, the caller promises it is writable.
            unsafe { *saturated = u32::try_from(after - before).unwrap_or(u32::MAX) };
        }
        ParakinStatus::Ok
    })
}

/// Frees a controller (null is ignored).
///
/// # Safety
/// `c` must come from a `parakin_*_create` controller function and not be used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn parakin_controller_free(c: *mut ParakinController) {
    if c.is_null() {
        return;
    }
    // SAFETY: created by Box::into_raw in put_controller; the caller gives up the handle.
    drop(unsafe { Box::from_raw(c) });
}
