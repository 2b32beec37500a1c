//! parakin inside LinuxCNC: the Rust half of the kinematics module `parakinkins` (its C half,
//! `module/parakinkins.c`, is LinuxCNC's kinematics interface and the HAL component).
//!
//! LinuxCNC's units, as the configs of `parakin linuxcnc config` set them: the axes X and Y in
//! millimetres of the robot's base frame, C (the platform's orientation psi) in degrees; the four
//! joints angular, in degrees (the drive angles q_i). This crate converts at its boundary and
//! works in metres and radians inside.
//!
//! - [`Kins::inverse`]: `kinematicsInverse`, the inverse kinematics (eq. 22) with the robot
//!   file's elbow signs;
//! - [`Kins::forward`]: `kinematicsForward`, the direct kinematics from all joints by Newton's
//!   method (eqs. 17–19), warm-started from the pose LinuxCNC passes in (its previous one),
//!   least squares where the joints disagree; an unreachable or singular configuration is an
//!   error, never a made-up pose;
//! - [`Kins::fdi`]: once a servo period on the joints' feedback, the redundant drive's fault
//!   detection and isolation (`newton-fdi`): the estimated pose, the inconsistency residual, the
//!   status and the isolated joint, for HAL pins.
//!
//! Every call after [`Kins::new`] allocates nothing (`tests/no_alloc.rs`). The C functions
//! (`pk_*`) act on one instance, made by [`pk_open`] when the module loads.

use std::sync::Arc;
use std::sync::atomic::{AtomicPtr, Ordering};

use parakin::direct::{DirectKinematics, FaultTolerant, FdiOptions, Newton, NewtonOptions, Sample, Status};
use parakin::kinematics::inverse_kinematics_into;
use parakin::{Pose, Real, Robot};

/// Millimetres per metre (X, Y).
pub const MM: Real = 1000.0;
/// Degrees per radian (C, the joints).
pub const DEG: Real = 180.0 / core::f64::consts::PI;

/// What a call of the module could not do (the codes its C functions return, negated).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Fault {
    /// A pose out of a leg's reach.
    Unreachable = 1,
    /// A singular configuration, or Newton's method without convergence.
    Singular = 2,
    /// A value that is not finite.
    NonFinite = 3,
    /// The module was not opened (or a wrong length).
    NotOpen = 4,
    /// Joints that disagree: their least-squares pose leaves the loop-closure equations off by
    /// more than [`INCONSISTENT`] (an encoder at fault: the fault detector's pins say which).
    Inconsistent = 5,
}

/// The largest |f(Z, q1)| (eq. 16) at which `kinematicsForward` still gives the least-squares
/// pose of joints that disagree \[m\]: beyond it the pose would be made up.
pub const INCONSISTENT: Real = 1e-3;

/// The fault detector's view of one servo period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FdiReport {
    /// The estimated pose (x, y \[mm\], psi \[deg\]).
    pub pose: [Real; 3],
    /// The inconsistency ‖e‖ of all joints at their least-squares pose \[deg\].
    pub residual: Real,
    /// The estimator's status ([`Status::code`]: 0 ok, `11 << 24 | j` joint j isolated, ...).
    pub status: u32,
    /// The isolated joint, 1-based (0: none).
    pub isolated: i32,
}

/// The module's state: the robot, the solver of `kinematicsForward`, the fault detector, and
/// the scratch of one period.
#[derive(Debug)]
pub struct Kins {
    robot: Arc<Robot>,
    newton: Newton,
    fdi: FaultTolerant,
    started: bool,
    q: Vec<Real>,
    last: Pose,
    /// The joints at the home pose \[deg\]: `inverse` gives each angle within 180 degrees of its
    /// home angle, so that a drive passing +-180 degrees moves on rather than jumping a turn (a
    /// rule of the angle alone: LinuxCNC asks for the joints of many poses, not in order).
    home_joints: Vec<Real>,
}

impl Kins {
    /// The module for `robot` at a servo period of `period` s, with encoders of `counts` counts
    /// a turn (0: ideal) for the fault detector's threshold.
    pub fn new(robot: Robot, period: Real, counts: u64) -> parakin::Result<Self> {
        let robot = Arc::new(robot);
        let options = FdiOptions { ts: period, counts, ..FdiOptions::default() };
        let mut home = vec![0.0; robot.n_legs()];
        inverse_kinematics_into(&robot, &robot.home(), &mut home)?;
        Ok(Self {
            home_joints: home.iter().map(|q| q * DEG).collect(),
            newton: Newton::new(robot.clone(), NewtonOptions::default()),
            fdi: FaultTolerant::new(robot.clone(), options)?,
            started: false,
            q: vec![0.0; robot.n_legs()],
            last: robot.home(),
            robot,
        })
    }

    /// The robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The home pose in LinuxCNC's units (x, y \[mm\], c \[deg\]).
    #[must_use]
    pub fn home(&self) -> [Real; 3] {
        to_world(&self.robot.home())
    }

    /// Joints \[deg\] of the pose `world` (x, y \[mm\], c \[deg\]): the inverse kinematics (eq. 22),
    /// each angle on the turn within 180 degrees of its home angle.
    pub fn inverse(&self, world: &[Real; 3], joints: &mut [Real]) -> Result<(), Fault> {
        if joints.len() != self.robot.n_legs() {
            return Err(Fault::NotOpen);
        }
        if !world.iter().all(|v| v.is_finite()) {
            return Err(Fault::NonFinite);
        }
        inverse_kinematics_into(&self.robot, &from_world(world), joints).map_err(|_| Fault::Unreachable)?;
        for (j, home) in joints.iter_mut().zip(&self.home_joints) {
            let q = *j * DEG;
            *j = q + 360.0 * ((home - q) / 360.0).round();
        }
        Ok(())
    }

    /// The pose (x, y \[mm\], c \[deg\]) of `joints` \[deg\], by Newton's method from `world` (the
    /// caller's previous pose; this module's last one where that is not finite), least squares
    /// over all joints; `world` is written only on success.
    pub fn forward(&mut self, joints: &[Real], world: &mut [Real; 3]) -> Result<(), Fault> {
        if joints.len() != self.robot.n_legs() {
            return Err(Fault::NotOpen);
        }
        for (q, j) in self.q.iter_mut().zip(joints) {
            *q = j / DEG;
        }
        let start = if world.iter().all(|v| v.is_finite()) { from_world(world) } else { self.last };
        let report = self.newton.solve(&self.q, &start);
        match report.status {
            Status::Converged { residual, .. } if residual > INCONSISTENT => Err(Fault::Inconsistent),
            Status::Converged { .. } => {
                self.last = self.newton.pose();
                *world = to_world(&self.last);
                Ok(())
            }
            Status::NonFinite { .. } | Status::NonFinitePose => Err(Fault::NonFinite),
            Status::Unreachable { .. } => Err(Fault::Unreachable),
            _ => Err(Fault::Singular),
        }
    }

    /// One servo period of the fault detector on the joints' feedback `joints` \[deg\]
    /// (`newton-fdi`, started at its first call from the pose `forward` last found).
    pub fn fdi(&mut self, joints: &[Real]) -> Result<FdiReport, Fault> {
        if joints.len() != self.robot.n_legs() {
            return Err(Fault::NotOpen);
        }
        for (q, j) in self.q.iter_mut().zip(joints) {
            *q = j / DEG;
        }
        let sample = Sample { q: &self.q, ..Sample::default() };
        let status = if self.started {
            self.fdi.step(&sample)
        } else {
            self.started = true;
            // the first period: the pose of these joints, from the last known one
            let start = match self.newton.solve(&self.q, &self.last).status {
                Status::Converged { .. } => self.newton.pose(),
                _ => self.last,
            };
            self.fdi.reset(start, &self.q);
            self.fdi.step(&sample)
        };
        let state = self.fdi.state();
        Ok(FdiReport {
            pose: to_world(&self.fdi.pose()),
            residual: state.residual * DEG,
            status: status.code(),
            isolated: state.isolated.map_or(0, |i| i as i32 + 1),
        })
    }
}

fn to_world(p: &Pose) -> [Real; 3] {
    [p.x * MM, p.y * MM, p.z * DEG]
}

fn from_world(w: &[Real; 3]) -> Pose {
    Pose::new(w[0] / MM, w[1] / MM, w[2] / DEG)
}

// ---------------------------------------------------------------------------------------------
// The C functions: one instance, made when the module loads.

static INSTANCE: AtomicPtr<Kins> = AtomicPtr::new(core::ptr::null_mut());

/// The instance, if open.
fn instance<'a>() -> Option<&'a mut Kins> {
    // SAFETY: the pointer is null or a leaked Box made by `pk_open`; LinuxCNC calls the module
    // from one thread at a time (the servo thread; the loading thread before it starts).
    unsafe { INSTANCE.load(Ordering::Acquire).as_mut() }
}

/// Copies `text` into the caller's buffer `out` (`len` bytes), NUL-terminated, cut to fit.
///
/// # Safety
/// `out` null or `len` writable bytes.
unsafe fn say(out: *mut core::ffi::c_char, len: usize, text: &str) {
    if out.is_null() || len == 0 {
        return;
    }
    let n = text.len().min(len - 1);
    // SAFETY: the caller's promise; n + 1 <= len.
    unsafe {
        core::ptr::copy_nonoverlapping(text.as_ptr(), out.cast::<u8>(), n);
        *out.add(n) = 0;
    }
}

/// Opens the module on the robot file `robot` (a path, or a built-in name such as `paper`), at
/// the servo period `period` \[s\], with encoders of `counts` counts a turn (0: ideal). Returns the
/// number of joints, or -1 with a message in `error` (`error_len` bytes).
///
/// # Safety
/// `robot` a NUL-terminated string; `error` null or `error_len` writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pk_open(
    robot: *const core::ffi::c_char,
    period: f64,
    counts: u64,
    error: *mut core::ffi::c_char,
    error_len: usize,
) -> i32 {
    let fail = |text: &str| {
        // SAFETY: the caller's promise.
        unsafe { say(error, error_len, text) };
        -1
    };
    if robot.is_null() {
        return fail("parakinkins: no robot= given (a robot file or a built-in name)");
    }
    // SAFETY: the caller's promise.
    let name = unsafe { core::ffi::CStr::from_ptr(robot) }.to_string_lossy().into_owned();
    let loaded = match Robot::builtin(&name) {
        Some(r) => Ok(r),
        None => std::fs::read_to_string(&name)
            .map_err(|e| format!("parakinkins: cannot read robot file {name}: {e}"))
            .and_then(|t| Robot::from_toml_str(&t).map_err(|e| format!("parakinkins: {name}: {e}"))),
    };
    let robot = match loaded {
        Ok(r) => r,
        Err(e) => return fail(&e),
    };
    if !(period.is_finite() && period > 0.0) {
        return fail(&format!("parakinkins: the servo period must be positive, got {period} s"));
    }
    let kins = match Kins::new(robot, period, counts) {
        Ok(k) => k,
        Err(e) => return fail(&format!("parakinkins: {name}: {e}")),
    };
    let n = kins.robot.n_legs() as i32;
    let old = INSTANCE.swap(Box::into_raw(Box::new(kins)), Ordering::AcqRel);
    if !old.is_null() {
        // SAFETY: a Box leaked by an earlier `pk_open`.
        drop(unsafe { Box::from_raw(old) });
    }
    n
}

/// Closes the module (frees the instance).
#[unsafe(no_mangle)]
pub extern "C" fn pk_close() {
    let old = INSTANCE.swap(core::ptr::null_mut(), Ordering::AcqRel);
    if !old.is_null() {
        // SAFETY: a Box leaked by `pk_open`.
        drop(unsafe { Box::from_raw(old) });
    }
}

/// The home pose (x, y \[mm\], c \[deg\]) into `world` (3). 0, or -4 when not open.
///
/// # Safety
/// `world` 3 writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pk_home(world: *mut f64) -> i32 {
    let Some(k) = instance() else { return -(Fault::NotOpen as i32) };
    // SAFETY: the caller's promise.
    unsafe { core::ptr::copy_nonoverlapping(k.home().as_ptr(), world, 3) };
    0
}

/// `kinematicsInverse`: the joints \[deg\] (n) of the pose `world` (x, y \[mm\], c \[deg\]). 0, or a
/// negated [`Fault`].
///
/// # Safety
/// `world` 3 readable doubles; `joints` n writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pk_inverse(world: *const f64, joints: *mut f64) -> i32 {
    let Some(k) = instance() else { return -(Fault::NotOpen as i32) };
    let n = k.robot.n_legs();
    // SAFETY: the caller's promises.
    let (w, j) = unsafe { (&*world.cast::<[f64; 3]>(), core::slice::from_raw_parts_mut(joints, n)) };
    k.inverse(w, j).map_or_else(|f| -(f as i32), |()| 0)
}

/// `kinematicsForward`: the pose (x, y \[mm\], c \[deg\]) of the joints \[deg\], into `world`, which
/// holds the start (the previous pose). 0, or a negated [`Fault`] (`world` unchanged).
///
/// # Safety
/// `joints` n readable doubles; `world` 3 readable and writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pk_forward(joints: *const f64, world: *mut f64) -> i32 {
    let Some(k) = instance() else { return -(Fault::NotOpen as i32) };
    let n = k.robot.n_legs();
    // SAFETY: the caller's promises.
    let (j, w) = unsafe { (core::slice::from_raw_parts(joints, n), &mut *world.cast::<[f64; 3]>()) };
    k.forward(j, w).map_or_else(|f| -(f as i32), |()| 0)
}

/// One servo period of the fault detector on the joints' feedback \[deg\] (n): the estimate
/// (x, y \[mm\], c \[deg\]) into `world`, the residual \[deg\], the status code and the isolated joint
/// (1-based, 0 none). 0, or a negated [`Fault`].
///
/// # Safety
/// `joints` n readable doubles; `world` 3 writable; the others one writable value each.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn pk_fdi(
    joints: *const f64,
    world: *mut f64,
    residual: *mut f64,
    status: *mut u32,
    isolated: *mut i32,
) -> i32 {
    let Some(k) = instance() else { return -(Fault::NotOpen as i32) };
    let n = k.robot.n_legs();
    // SAFETY: the caller's promises.
    let j = unsafe { core::slice::from_raw_parts(joints, n) };
    match k.fdi(j) {
        Ok(r) => {
            // SAFETY: the caller's promises.
            unsafe {
                core::ptr::copy_nonoverlapping(r.pose.as_ptr(), world, 3);
                *residual = r.residual;
                *status = r.status;
                *isolated = r.isolated;
            }
            0
        }
        Err(f) => -(f as i32),
    }
}
