//! # parakin
//!
//! Kinematics, direct kinematics and path control of planar, redundantly actuated parallel
//! robots, after Böhm, Belda and Valášek, "The Direct Kinematics for Path Control of Redundant
//! Parallel Robots". The conventions (units, frames, elbow signs) are those of the user's guide,
//! `docs/formats.md#conventions` in the repository.
//!
//! ## The modules, and how data flows through them
//!
//! ```text
//!  path file / G-code ──► trajectory ──► samples x_d(t_k), x_d', x_d''      (eqs. 4–15)
//!                             │
//!  robot file ──► model::Robot (immutable, shared as Arc<Robot>)
//!                   │            │
//!                   ▼            ▼
//!             kinematics     dynamics ◄── torques u ── control (PD, computed torque)
//!        q1 = f1(x) (eq. 22)   y'' = f(y, y', u) (eqs. 1–3)
//!        J1 (eq. 23), Phi        │
//!                   │            ▼ plant motion ──► encoders ──► q1M(t_k)
//!                   ▼                                              │
//!               direct ◄───────────────────────────────────────────┘
//!        x^(t_k): Newton (eqs. 17–21), feedforward (eq. 26), feedback (eq. 35), FDI
//! ```
//!
//! - At the root, the core types, each reachable by this one path: [`Real`], [`Pose`] (x, y, psi),
//!   [`wrap_angle`], [`unwrap_near`]; the [`Error`] enum, one variant per domain, each holding
//!   that domain's enum with typed fields ([`ModelError`], [`KinematicsError`], [`InputError`],
//!   [`DirectError`], [`PlanError`], [`GcodeError`], [`SimulationError`], [`CalibrationError`];
//!   messages name what is wrong and where), and [`ErrorKind`], the kind by which the command line,
//!   Python and C word and code an error; the validated, immutable [`Robot`]; and [`nalgebra`],
//!   the vectors and matrices of the API.
//! - [`model`]: what a [`Robot`] is made of (legs, platform, dynamics parameters), the built-in
//!   robots and the robot file.
//! - [`kinematics`]: inverse kinematics (eq. 22), J1 and J1' (eq. 23), the loop closure of eq. (16)
//!   and its Jacobians, conditioning and singularity measures, workspace maps.
//! - [`direct`]: direct kinematics. [`direct::Method`] is the registry of methods (names, what each
//!   needs, [`direct::Method::build`]); each estimator is a cyclic state machine (`reset`, then
//!   `step` once per sample) that owns its robot and allocates nothing per step.
//! - [`trajectory`]: paths (lines, arcs, spirals, Ferguson cubics, Bézier curves, B-splines,
//!   G-code), the paper's time law (eqs. 4–14), the look-ahead feed planner and its streaming form.
//! - [`dynamics`]: the multibody model of eqs. (1)–(3): forward and inverse dynamics, RK4.
//! - [`checks`]: a planned trajectory against a robot (reach, conditioning, drive speeds and
//!   accelerations).
//! - [`control`]: the path controllers (PD in drive space, computed torque on an estimate, the
//!   torque limits) as allocation-free reset/step state machines.
//! - [`simulation`]: closed-loop path control of a miscalibrated plant with sensor effects and
//!   injected faults, reported sample by sample to a [`simulation::Sink`].
//!
//! ## Features
//!
//! - `std` (default): the robot file (serde/toml), the planner and G-code, the dynamics and the
//!   simulation.
//! - Without `std` (`default-features = false`): [`model`] (built-in robots), [`kinematics`],
//!   [`direct`] and [`trajectory::time_law`] build for `no_std` targets with `alloc`, the float
//!   functions through libm.
//!
//! ## A first example
//!
//! ```
//! use parakin::{Robot, Pose, kinematics::inverse_kinematics, direct::{Newton, NewtonOptions}};
//! let robot = Robot::builtin("paper").unwrap();
//! let x = Pose::new(0.55, 0.45, 0.2);
//! let q1 = inverse_kinematics(&robot, &x).unwrap().q1();
//! let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
//! let report = newton.solve(&q1, &robot.home());
//! assert!(report.status.is_ok());
//! assert!((newton.pose() - x).norm() < 1e-12);
//! ```
//!
//! ## A controller that keeps its robot and its estimator
//!
//! Estimators hold the robot in an [`Arc`](alloc::sync::Arc) (the robot is immutable, so sharing
//! costs one reference count at construction and nothing per step), so a user's controller can
//! own both and move to a real-time thread:
//!
//! ```
//! use std::sync::Arc;
//! use parakin::{Pose, Real, Robot};
//! use parakin::direct::{DirectKinematics, Estimator, Method, MethodOptions, Sample};
//! use parakin::kinematics::{inverse_kinematics, inverse_kinematics_into};
//!
//! struct Controller {
//!     robot: Arc<Robot>,
//!     estimator: Estimator,
//!     q_desired: Vec<Real>,
//! }
//!
//! impl Controller {
//!     fn new(robot: Robot, method: &str) -> Result<Self, parakin::Error> {
//!         let robot = Arc::new(robot);
//!         let method: Method = method.parse()?;
//!         let options = MethodOptions { ts: 0.002, ..MethodOptions::default() };
//!         let estimator = method.build(robot.clone(), &options)?;
//!         Ok(Self { q_desired: vec![0.0; robot.n_legs()], robot, estimator })
//!     }
//!
//!     /// One period: estimate the pose from the drives, return the drive errors to the desired
//!     /// pose (no allocation).
//!     fn period(&mut self, q: &[Real], desired: Pose) -> Result<&[Real], parakin::Error> {
//!         let _status = self.estimator.step(&Sample { q, desired: Some(desired), ..Default::default() });
//!         inverse_kinematics_into(&self.robot, &desired, &mut self.q_desired)?;
//!         for (e, m) in self.q_desired.iter_mut().zip(q) {
//!             *e -= m;
//!         }
//!         Ok(&self.q_desired)
//!     }
//! }
//!
//! let mut c = Controller::new(Robot::builtin("paper").expect("built in"), "feedback")?;
//! let home = c.robot.home();
//! let q = inverse_kinematics(&c.robot, &home)?.q1();
//! c.estimator.reset(home, &q);
//! let c = std::thread::spawn(move || {
//!     let e = c.period(&q, home).map(<[Real]>::to_vec);
//!     (c, e)
//! });
//! let (c, e) = c.join().unwrap();
//! assert!(e?.iter().all(|v| v.abs() < 1e-12));
//! assert!((c.estimator.pose() - home).norm() < 1e-12);
//! # Ok::<(), parakin::Error>(())
//! ```
//!
//! The library does mathematics only; files, plots and the command line live in `parakin-cli`,
//! the C interface in `parakin-ffi`.

#![deny(missing_docs)]
#![cfg_attr(not(feature = "std"), no_std)]
#![cfg_attr(docsrs, feature(doc_cfg))]

extern crate alloc;

mod prelude;
mod syntax;

#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod calibration;
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod checks;
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod control;
pub mod direct;
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod dynamics;
mod error;
#[cfg(feature = "files")]
#[cfg_attr(docsrs, doc(cfg(feature = "files")))]
pub mod files;
pub mod kinematics;
mod math;
pub mod model;
#[cfg(feature = "std")]
#[cfg_attr(docsrs, doc(cfg(feature = "std")))]
pub mod simulation;
pub mod trajectory;

// The crate's core types live at the root and only there (each public item has one path): the
// modules that define them are private or re-export everything else they hold.
pub use error::{
    CalibrationError, DirectError, Error, ErrorKind, GcodeError, GeometryError, InputError, KinematicsError,
    ModelError, OutOfReach, Place, PlanError, Readable, Refusal, Result, SampleFault, ScenarioError,
    SegmentFault, SimulationError, SyntaxError, SyntaxFault,
};
pub use math::{Pose, Real, unwrap_near, wrap_angle};
pub use model::robot::Robot;
/// The linear-algebra crate of the public API (vectors, matrices), re-exported so that a user's
/// `nalgebra` version cannot differ from the one parakin was built with.
pub use nalgebra;

/// The README's Rust examples, compiled and run as doctests (so the front page cannot go stale).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
