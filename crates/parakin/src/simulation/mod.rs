//! Closed-loop simulation of path control (the paper's §5): planner -> controller -> robot
//! dynamics (eq. 2) -> measured drive angles -> direct-kinematics estimates, with a plant whose
//! geometry differs from the controller's model (calibration errors) and with sensor effects.
//!
//! The scenario file is documented in `docs/scenario.md` at the repository root; its fixed core is
//! docs/scenario.md. [`ScenarioFile`] is its serde form; the command line resolves the files it names and
//! builds a [`Scenario`]; [`simulate`] runs it and reports every sample to a [`Sink`], so the
//! simulation knows nothing of CSV, plots or HTML.
//!
//! Per control period k (t_k = k Ts), in this order: the plant's drive angles are measured
//! (inverse kinematics of the plant, encoder offset, quantisation, noise; velocities measured or
//! differenced); every estimator steps once (every `estimation_ts`); the controller computes the
//! torques with the *model* robot; they are saturated at the plant's torque limits and held while
//! the plant is integrated over [t_k, t_k+1) by RK4 with `substeps` steps.

mod backlash;
mod run;
mod scenario;

pub use run::{EstimatorSummary, Record, Simulation, Sink, Summary, simulate};
pub use scenario::{
    COMPUTED_TORQUE_GAINS, CalibrateEntry, Calibration, ComputedTorqueEntry, Controller, ControllerEntry,
    ControllerKind, DEFAULT_PRELOAD, DEFAULT_SUBSTEPS, DistributionKind, EstimatorEntry, EstimatorSpec,
    Fault, FaultEntry, FaultKind, FaultName, IdealEntry, MAX_PERIODS, OpenLoopEntry, PAPER_RT, PAPER_SIM,
    PD_GAINS, PdEntry, Scenario, ScenarioFile, Sensor, SensorEntry, VelocityKind, VelocitySource,
    apply_calibration_errors,
};
