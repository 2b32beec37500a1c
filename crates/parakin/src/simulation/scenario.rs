//! The scenario: its file form and its resolved form.

use crate::error::{Place, SimulationError, SyntaxError, SyntaxFault};
use serde::Deserialize;

use std::sync::Arc;

use crate::direct::{Gain, Method, MethodOptions, OptionRequest};
use crate::dynamics::Distribution;
use crate::error::{Error, Result, ScenarioError};
use crate::math::{Pose, Real, Vector2};
use crate::model::{Leg, Robot};
use crate::syntax::names::named_enum;
use crate::syntax::tagged_tables::{self as tagged, tagged_enum};
use crate::trajectory::Plan;

/// The built-in "simulation" scenario of the paper's Fig. 8: the estimators tested directly on the
/// Fig. 7 path without control (the plant follows the desired trajectory exactly), Ts = 0.02 s.
pub const PAPER_SIM: &str = r#"# The paper's simulation case (Fig. 8): direct kinematics without control.
robot = "paper"
duration = 10.0
ts = 0.02
path = "demo"
[controller]
kind = "ideal"
[[estimator]]
method = "newton"
[[estimator]]
method = "feedforward"
[[estimator]]
method = "feedback"
gain = 10.0
"#;

/// The built-in "real-time" scenario of the paper's Figs. 9–10: Ts = 0.002 s, K = 10, the
/// proportional (PD) drive controller, a slightly miscalibrated plant (ours: base joints off by
/// up to 0.5 mm, arm lengths by up to 0.3 mm, encoder zero offsets up to 1 mrad) and 2^16-count
/// encoders.
pub const PAPER_RT: &str = r#"# The paper's real-time case (Figs. 9-10): P(D) control of a miscalibrated robot.
robot = "paper"
duration = 10.0
ts = 0.002
path = "demo"
[controller]
kind = "pd"
kp = 150.0
kd = 6.0
[[estimator]]
method = "newton"
[[estimator]]
method = "feedforward"
[[estimator]]
method = "feedback"
gain = 10.0
[sensor]
counts = 65536
velocity = "differenced"
[calibration]
base = [[0.0005, 0.0], [0.0, 0.0003], [-0.0004, 0.0002], [0.0, -0.0005]]
proximal = [0.0003, -0.0002, 0.0, 0.0001]
distal = [-0.0002, 0.0003, 0.0002, 0.0]
encoder_offset = [0.001, -0.0005, 0.0, 0.0008]
"#;

named_enum! {
    /// `controller.kind`.
    pub enum ControllerKind {
        /// PD control in drive space.
        Pd = "pd",
        /// Computed torque on an estimate.
        ComputedTorque = "computed-torque",
        /// Torques from a table.
        OpenLoop = "open-loop",
        /// The plant follows the desired motion exactly.
        Ideal = "ideal",
    }
    unknown = |other| ("controller.kind", ": pd, computed-torque, open-loop or ideal")
}

named_enum! {
    /// `controller.distribution`.
    pub enum DistributionKind {
        /// Least sum of squared torques.
        MinimumNorm = "minimum-norm",
        /// Minimum norm plus an internal preload.
        Preloaded = "preloaded",
        /// The least-norm torques within every drive's torque limit.
        Optimal = "optimal",
        /// Every drive's torque at least `torque_min` with a sign that never changes.
        BacklashFree = "backlash-free",
    }
    unknown = |other| ("controller.distribution", ": minimum-norm, preloaded, optimal or backlash-free")
}

named_enum! {
    /// `sensor.velocity`.
    pub enum VelocityKind {
        /// Backward differences of the angles.
        Differenced = "differenced",
        /// Measured velocities (a tachometer).
        Measured = "measured",
    }
    unknown = |other| ("sensor.velocity", ": differenced or measured")
}

named_enum! {
    /// `fault.kind`.
    pub enum FaultName {
        /// An offset of `size` rad from then on.
        Jump = "jump",
        /// The reading freezes.
        Stuck = "stuck",
        /// A growing offset of `size` rad/s.
        Drift = "drift",
        /// One non-finite sample.
        Nan = "nan",
        /// Non-finite samples from then on.
        Dead = "dead",
    }
    unknown = |other| ("fault.kind", ": jump, stuck, drift, nan or dead")
}

/// PD gains (Kp \[N m/rad\], Kd \[N m s/rad\]) when the file gives none.
pub const PD_GAINS: (Real, Real) = (150.0, 6.0);
/// Computed-torque gains (Kp \[1/s²\], Kd \[1/s\]) when the file gives none.
pub const COMPUTED_TORQUE_GAINS: (Real, Real) = (400.0, 40.0);
/// The preload of the `preloaded` distribution when the file gives none \[N m\].
pub const DEFAULT_PRELOAD: Real = 0.5;
/// RK4 steps per control period when the file gives none.
pub const DEFAULT_SUBSTEPS: u32 = 10;

/// A scenario error.
fn bad(e: ScenarioError) -> Error {
    Error::Simulation(SimulationError::ScenarioValue(e))
}

tagged_enum! {
    /// `[controller]` of a scenario file (docs/scenario.md), tagged by its `kind`. Each kind takes
    /// only its own keys: `kp` on an `ideal` controller is an error, not ignored.
    pub enum ControllerEntry: ControllerKind, tag "kind";
    common {}
    /// `kind = "pd"`: PD control in drive space.
    Pd(PdEntry) = "pd" {
        /// Kp \[N m/rad\] (default [`PD_GAINS`]).
        kp: Option<Real>,
        /// Kd \[N m s/rad\] (default [`PD_GAINS`]).
        kd: Option<Real>,
    }
    /// `kind = "computed-torque"`: computed torque on an estimate.
    ComputedTorque(ComputedTorqueEntry) = "computed-torque" {
        /// Kp \[1/s²\] (default [`COMPUTED_TORQUE_GAINS`]).
        kp: Option<Real>,
        /// Kd \[1/s\] (default [`COMPUTED_TORQUE_GAINS`]).
        kd: Option<Real>,
        /// Which `[[estimator]]` gives x^, 1-based (default 1).
        estimator: Option<usize>,
        /// How the redundant drive's torques are chosen (default minimum-norm).
        distribution: Option<DistributionKind>,
        /// The `preloaded` distribution's internal torque \[N m\] (default [`DEFAULT_PRELOAD`]).
        preload: Option<Real>,
        /// The `backlash-free` distribution's least torque \[N m\] (default [`DEFAULT_PRELOAD`]).
        torque_min: Option<Real>,
    }
    /// `kind = "open-loop"`: torques from a table.
    OpenLoop(OpenLoopEntry) = "open-loop" {
        /// The torques file: columns t,u1..un \[N m\], each row held over \[t_k, t_k+1).
        torques: String,
    }
    /// `kind = "ideal"`: the plant follows the desired motion exactly.
    Ideal(IdealEntry) = "ideal" {}
}

tagged_enum! {
    /// One `[\[estimator\]]` (docs/scenario.md), tagged by its `method`; each method takes only
    /// its own keys.
    pub enum EstimatorEntry: Method, tag "method";
    common {}
    /// `method = "newton"`: Newton's method on all drives (eqs. 17–21).
    Newton(NewtonEntry) = "newton" {}
    /// `method = "newton-x"`: Newton's method on three drives.
    NewtonX(NewtonXEntry) = "newton-x" {}
    /// `method = "newton-fdi"`: Newton with fault detection and isolation by the redundant drive.
    NewtonFdi(NewtonFdiEntry) = "newton-fdi" {
        /// The calibration term of the detection threshold \[m\] (default: the library's).
        calibration_tolerance: Option<Real>,
    }
    /// `method = "feedforward"`: the feedforward estimator (eq. 26).
    Feedforward(FeedforwardEntry) = "feedforward" {}
    /// `method = "feedback"`: the feedback estimator (eq. 35).
    Feedback(FeedbackEntry) = "feedback" {
        /// K = k I, or per drive \[1/s\]; below 2 / estimation_ts.
        gain: Option<Gain>,
        /// Remove eq. (35)'s one-sample lead (default false).
        compensate_lead: Option<bool>,
    }
}

/// `[sensor]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct SensorEntry {
    pub counts: Option<u64>,
    pub noise: Option<Real>,
    pub velocity: Option<VelocityKind>,
    pub velocity_noise: Option<Real>,
    pub seed: Option<u64>,
}

/// `[calibration]`: the plant's errors against the named robot (the model does not know them).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Per leg, the base joint's offset \[m\].
    #[serde(default, deserialize_with = "crate::syntax::arrays::list")]
    pub base: Vec<[Real; 2]>,
    /// Per leg, the platform joint's offset in platform coordinates \[m\].
    #[serde(default, deserialize_with = "crate::syntax::arrays::list")]
    pub platform: Vec<[Real; 2]>,
    /// Per leg, the proximal arm's length error \[m\].
    #[serde(default)]
    pub proximal: Vec<Real>,
    /// Per leg, the distal arm's length error \[m\].
    #[serde(default)]
    pub distal: Vec<Real>,
    /// Per drive, the encoder's zero offset: measured = true + offset \[rad\].
    #[serde(default)]
    pub encoder_offset: Vec<Real>,
}

/// A scenario file (docs/scenario.md).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct ScenarioFile {
    pub robot: String,
    pub model: Option<String>,
    pub duration: Real,
    pub ts: Real,
    pub estimation_ts: Option<Real>,
    #[serde(default, deserialize_with = "crate::syntax::arrays::option")]
    pub start: Option<[Real; 3]>,
    pub path: Option<String>,
    pub substeps: Option<u32>,
    pub controller: ControllerEntry,
    #[serde(default)]
    pub estimator: Vec<EstimatorEntry>,
    pub sensor: Option<SensorEntry>,
    pub calibration: Option<Calibration>,
    pub calibrate: Option<CalibrateEntry>,
    #[serde(default)]
    pub fault: Vec<FaultEntry>,
}

/// `[calibrate]`: self-calibrate the model from logged drive angles before the run
/// (docs/scenario.md#self-calibration). The run that logs them, the identification and the
/// runs with the nominal and the calibrated model are the command line's business; the library's
/// part is [`crate::calibration`].
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct CalibrateEntry {
    /// The motion to log: a path file (default: the exciting motion that
    /// [`crate::calibration::suggest`] designs for the model robot).
    pub path: Option<String>,
    /// How long to log it \[s\] (default: the planned motion's duration).
    pub duration: Option<Real>,
    /// The largest standard deviation accepted for a combination of parameters (default 1e-3).
    pub max_std: Option<Real>,
}

tagged_enum! {
    /// One `[\[fault\]]`: a measurement fault injected into one drive's encoder, tagged by its
    /// `kind`.
    pub enum FaultEntry: FaultName, tag "kind";
    common {
        /// Drive, 1-based.
        drive: usize,
        /// When it starts \[s\].
        time: Real,
    }
    /// `kind = "jump"`: an offset of `size` from then on.
    Jump(JumpEntry) = "jump" {
        /// The offset \[rad\].
        size: Real,
    }
    /// `kind = "stuck"`: the reading freezes.
    Stuck(StuckEntry) = "stuck" {}
    /// `kind = "drift"`: an offset growing at `size`.
    Drift(DriftEntry) = "drift" {
        /// The drift rate \[rad/s\].
        size: Real,
    }
    /// `kind = "nan"`: one non-finite sample.
    Nan(NanEntry) = "nan" {}
    /// `kind = "dead"`: the encoder gives no value (NaN) from then on: a cut cable.
    Dead(DeadEntry) = "dead" {}
}

impl FaultEntry {
    /// The drive (1-based) and the start time \[s\].
    #[must_use]
    pub fn when(&self) -> (usize, Real) {
        match self {
            Self::Jump(f) => (f.drive, f.time),
            Self::Stuck(f) => (f.drive, f.time),
            Self::Drift(f) => (f.drive, f.time),
            Self::Nan(f) => (f.drive, f.time),
            Self::Dead(f) => (f.drive, f.time),
        }
    }
}

/// A measurement fault (see [`FaultEntry`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// Offset \[rad\].
    Jump(Real),
    /// The reading freezes.
    Stuck,
    /// A growing offset \[rad/s\].
    Drift(Real),
    /// One non-finite sample.
    NotANumber,
    /// Non-finite samples from then on.
    Dead,
}

/// A resolved fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    /// Drive, 0-based.
    pub drive: usize,
    /// Start \[s\].
    pub time: Real,
    /// What happens.
    pub kind: FaultKind,
}

/// Reads one tagged table of a scenario, each mistake at its line where it has one.
fn read_tagged<T: tagged::Tagged>(
    lines: &tagged::Lines,
    table: toml::Spanned<toml::de::DeValue<'_>>,
    entry: tagged::Entry,
) -> Result<T> {
    tagged::read::<T>(lines, table, entry).map_err(|e| Error::Simulation(SimulationError::Syntax(e)))
}

impl ScenarioFile {
    /// Parses a scenario file's text; errors carry the line.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let lines = tagged::Lines::new(text);
        let error =
            |e: &toml::de::Error| Error::Simulation(SimulationError::Syntax(lines.toml_error(e, "scenario")));
        // The tagged tables are read key by key first: serde's tagged form, which reads them
        // below, would put each of their mistakes at the table's header line.
        let mut root = toml::de::DeTable::parse(text).map_err(|e| error(&e))?;
        if let Some(table) = tagged::take(root.get_mut(), "controller") {
            let entry = tagged::Entry { table: "controller", number: None, noun: "controller" };
            read_tagged::<ControllerEntry>(&lines, table, entry)?;
        }
        for (key, noun) in [("estimator", "estimator"), ("fault", "fault")] {
            let Some(list) = tagged::take(root.get_mut(), key) else { continue };
            let line = lines.line_of(list.span().start);
            let toml::de::DeValue::Array(tables) = list.into_inner() else {
                let fault = SyntaxFault::NotTable { key, array: true };
                return Err(Error::Simulation(SimulationError::Syntax(SyntaxError::at(
                    Place::Line(line),
                    fault,
                ))));
            };
            for (i, table) in tables.into_iter().enumerate() {
                let entry = tagged::Entry { table: key, number: Some(i + 1), noun };
                if key == "estimator" {
                    read_tagged::<EstimatorEntry>(&lines, table, entry)?;
                } else {
                    read_tagged::<FaultEntry>(&lines, table, entry)?;
                }
            }
        }
        toml::from_str(text).map_err(|e| error(&e))
    }
}

/// How the drive velocities are obtained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum VelocitySource {
    /// Backward differences of the measured angles.
    Differenced,
    /// Measured (a tachometer), with Gaussian noise of this standard deviation \[rad/s\].
    Measured(Real),
}

/// The drive encoders.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensor {
    /// Counts per revolution; 0 is an ideal encoder.
    pub counts: u64,
    /// Gaussian angle noise, standard deviation \[rad\].
    pub noise: Real,
    /// Where the velocities come from.
    pub velocity: VelocitySource,
    /// Noise seed.
    pub seed: u64,
    /// Per drive zero offset \[rad\].
    pub encoder_offset: Vec<Real>,
}

/// The controller.
#[derive(Debug, Clone, PartialEq)]
pub enum Controller {
    /// No dynamics: the plant follows the desired trajectory exactly (the paper's simulation case).
    Ideal,
    /// u = Kp (q1d - q1M) + Kd (q1d' - q1M') with q1d = f1(x_d) of the model (the paper's test).
    Pd {
        /// \[N m/rad\].
        kp: Real,
        /// \[N m s/rad\].
        kd: Real,
    },
    /// Computed torque in Cartesian coordinates on the estimate x^ of one estimator:
    /// x'' = x_d'' + Kd (x_d' - x^') + Kp (x_d - x^), u from eq. (2) of the model and the distribution.
    ComputedTorque {
        /// \[1/s^2\].
        kp: Real,
        /// \[1/s\].
        kd: Real,
        /// Index (0-based) of the estimator whose x^ is used.
        estimator: usize,
        /// Torque distribution among the redundant drives.
        distribution: Distribution,
    },
    /// Torques from a table: rows (t, u), each held over [t_k, t_k+1).
    OpenLoop(Vec<(Real, Vec<Real>)>),
}

/// One estimator to run.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorSpec {
    /// The method.
    pub method: Method,
    /// Its options (Ts is the estimation period; the counts are the sensor's).
    pub options: MethodOptions,
}

/// A resolved scenario.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The plant (with its calibration errors applied).
    pub plant: Arc<Robot>,
    /// The controller's and estimators' robot.
    pub model: Arc<Robot>,
    /// Duration \[s\].
    pub duration: Real,
    /// Control period Ts \[s\].
    pub ts: Real,
    /// Estimators step every this many control periods.
    pub estimation_every: u32,
    /// Initial pose of the plant, at rest.
    pub start: Pose,
    /// The desired trajectory, planned at Ts (none in open loop).
    pub desired: Option<Plan>,
    /// The controller.
    pub controller: Controller,
    /// The estimators.
    pub estimators: Vec<EstimatorSpec>,
    /// The encoders.
    pub sensor: Sensor,
    /// RK4 steps per control period.
    pub substeps: u32,
    /// Injected measurement faults.
    pub faults: Vec<Fault>,
}

/// The most control periods a scenario may run (duration / ts): the sample budget of `plan`
/// ([`crate::trajectory::SAMPLE_BUDGET`]), hours of simulation.
pub const MAX_PERIODS: u64 = crate::trajectory::SAMPLE_BUDGET;

impl ScenarioFile {
    /// Checks the timing keys (ts, duration, estimation_ts) before anything is planned.
    pub fn check_timing(&self) -> Result<()> {
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return Err(bad(ScenarioError::Ts(self.ts)));
        }
        if !(self.duration.is_finite() && self.duration >= 0.0) {
            return Err(bad(ScenarioError::Duration(self.duration)));
        }
        // checked before the run, not met in its hundredth hour
        let periods = (self.duration / self.ts).ceil();
        if periods > MAX_PERIODS as f64 {
            return Err(bad(ScenarioError::TooManyPeriods { periods, max: MAX_PERIODS }));
        }
        Ok(())
    }

    /// Everything of the scenario but the robots, the path and the torque table, which the caller
    /// resolves (files are the binary's business): controller, estimators, sensor, timing.
    pub fn resolve(
        &self,
        plant: Robot,
        model: Robot,
        desired: Option<Plan>,
        torques: Option<Vec<(Real, Vec<Real>)>>,
    ) -> Result<Scenario> {
        self.check_timing()?;
        if plant.n_legs() != model.n_legs() {
            return Err(bad(ScenarioError::Legs { plant: plant.n_legs(), model: model.n_legs() }));
        }
        let n = model.n_legs();
        let estimation_every = self.estimation_every()?;
        let controller = self.controller(torques)?;
        if desired.is_none() && !matches!(controller, Controller::OpenLoop(_)) {
            return Err(bad(ScenarioError::NoPath));
        }
        let model = Arc::new(model);
        let counts = self.sensor.as_ref().and_then(|s| s.counts).unwrap_or(0);
        let estimators = self.estimators(&model, desired.is_some(), estimation_every, counts)?;
        let sensor = self.sensor_of(n)?;
        let substeps = self.substeps.unwrap_or(DEFAULT_SUBSTEPS);
        if substeps == 0 {
            return Err(bad(ScenarioError::Substeps));
        }
        let faults = self.faults(n)?;
        let start = self
            .start
            .map(Pose::from)
            .or_else(|| desired.as_ref().map(|p| p.sample(0).pose))
            .unwrap_or(plant.home());
        // the plant starts there: a pose out of its reach is the scenario's mistake, said before
        // the run (at period 0 it would read as a plant driven out of reach)
        if let Err(e) = crate::kinematics::inverse_kinematics(&plant, &start) {
            let whose = match (self.start, &desired) {
                (Some(_), _) => "the start pose",
                (None, Some(_)) => "the path's first pose",
                (None, None) => "the robot's home",
            };
            let pose = [start.x, start.y, start.z];
            return Err(Error::Simulation(SimulationError::StartOutOfReach {
                whose,
                pose,
                source: Box::new(e),
            }));
        }
        Ok(Scenario {
            plant: Arc::new(plant),
            model,
            duration: self.duration,
            ts: self.ts,
            estimation_every,
            start,
            desired,
            controller,
            estimators,
            sensor,
            substeps,
            faults,
        })
    }

    /// `estimation_ts` as a whole number of control periods.
    fn estimation_every(&self) -> Result<u32> {
        let Some(e) = self.estimation_ts else { return Ok(1) };
        let m = (e / self.ts).round();
        if !(m >= 1.0 && (m * self.ts - e).abs() <= 1e-9) {
            return Err(bad(ScenarioError::EstimationTs { estimation_ts: e, ts: self.ts }));
        }
        Ok(m as u32)
    }

    /// `[controller]`, with the defaults of each kind.
    fn controller(&self, torques: Option<Vec<(Real, Vec<Real>)>>) -> Result<Controller> {
        let gains = |kp: Option<Real>, kd: Option<Real>, (kp0, kd0): (Real, Real)| -> Result<(Real, Real)> {
            let (p, d) = (kp.unwrap_or(kp0), kd.unwrap_or(kd0));
            if !(p.is_finite() && p >= 0.0 && d.is_finite() && d >= 0.0) {
                return Err(bad(ScenarioError::Gains { kp: p, kd: d }));
            }
            Ok((p, d))
        };
        Ok(match &self.controller {
            ControllerEntry::Ideal(_) => Controller::Ideal,
            ControllerEntry::Pd(c) => {
                let (kp, kd) = gains(c.kp, c.kd, PD_GAINS)?;
                Controller::Pd { kp, kd }
            }
            ControllerEntry::ComputedTorque(c) => {
                let (kp, kd) = gains(c.kp, c.kd, COMPUTED_TORQUE_GAINS)?;
                let estimator = c.estimator.unwrap_or(1);
                if estimator == 0 || estimator > self.estimator.len() {
                    return Err(bad(ScenarioError::EstimatorIndex {
                        index: estimator,
                        count: self.estimator.len(),
                    }));
                }
                let kind = c.distribution.unwrap_or(DistributionKind::MinimumNorm);
                if c.torque_min.is_some() && kind != DistributionKind::BacklashFree {
                    return Err(bad(ScenarioError::Inapplicable {
                        key: "controller.torque_min",
                        applies: "with distribution = \"backlash-free\"",
                    }));
                }
                let distribution = match kind {
                    DistributionKind::MinimumNorm if c.preload.is_some() => {
                        return Err(bad(ScenarioError::Inapplicable {
                            key: "controller.preload",
                            applies: "with distribution = \"preloaded\"",
                        }));
                    }
                    DistributionKind::MinimumNorm => Distribution::MinimumNorm,
                    DistributionKind::Optimal if c.preload.is_some() => {
                        return Err(bad(ScenarioError::Inapplicable {
                            key: "controller.preload",
                            applies: "with distribution = \"preloaded\"",
                        }));
                    }
                    DistributionKind::Optimal => Distribution::Optimal,
                    DistributionKind::Preloaded => {
                        Distribution::Preloaded(c.preload.unwrap_or(DEFAULT_PRELOAD))
                    }
                    DistributionKind::BacklashFree if c.preload.is_some() => {
                        return Err(bad(ScenarioError::Inapplicable {
                            key: "controller.preload",
                            applies: "with distribution = \"preloaded\" (backlash-free takes `torque_min`)",
                        }));
                    }
                    DistributionKind::BacklashFree => {
                        let t = c.torque_min.unwrap_or(DEFAULT_PRELOAD);
                        if !(t.is_finite() && t >= 0.0) {
                            return Err(bad(ScenarioError::TorqueMin(t)));
                        }
                        Distribution::BacklashFree(t)
                    }
                };
                Controller::ComputedTorque { kp, kd, estimator: estimator - 1, distribution }
            }
            ControllerEntry::OpenLoop(_) => {
                Controller::OpenLoop(torques.ok_or_else(|| bad(ScenarioError::NoTorques))?)
            }
        })
    }

    /// `[sensor]` and the calibration's encoder offsets.
    fn sensor_of(&self, n: usize) -> Result<Sensor> {
        let s = self.sensor.clone().unwrap_or_default();
        let velocity = match s.velocity.unwrap_or(VelocityKind::Differenced) {
            VelocityKind::Differenced => VelocitySource::Differenced,
            VelocityKind::Measured => VelocitySource::Measured(s.velocity_noise.unwrap_or(0.0)),
        };
        let offsets = self.calibration.as_ref().map(|c| c.encoder_offset.clone()).unwrap_or_default();
        let encoder_offset = if offsets.is_empty() { vec![0.0; n] } else { offsets };
        if encoder_offset.len() != n {
            return Err(bad(ScenarioError::Count {
                key: "calibration.encoder_offset".into(),
                got: encoder_offset.len(),
                legs: n,
                drives: true,
            }));
        }
        let noise = s.noise.unwrap_or(0.0);
        if !(noise.is_finite() && noise >= 0.0) {
            return Err(bad(ScenarioError::Noise(noise)));
        }
        Ok(Sensor {
            counts: s.counts.unwrap_or(0),
            noise,
            velocity,
            seed: s.seed.unwrap_or(1),
            encoder_offset,
        })
    }

    /// The `[[estimator]]` tables, each built once from the registry to check its options.
    fn estimators(
        &self,
        model: &Arc<Robot>,
        has_desired: bool,
        estimation_every: u32,
        counts: u64,
    ) -> Result<Vec<EstimatorSpec>> {
        let n = model.n_legs();
        self.estimator
            .iter()
            .map(|e| {
                let method = e.kind();
                if method.needs_redundancy() && n < 4 {
                    return Err(bad(ScenarioError::NotRedundant { method: method.name(), legs: n }));
                }
                if method.needs_desired() && !has_desired {
                    return Err(bad(ScenarioError::NoDesired { method: method.name() }));
                }
                let mut request = OptionRequest {
                    ts: Some(self.ts * Real::from(estimation_every)),
                    ..OptionRequest::default()
                };
                match e {
                    EstimatorEntry::Feedback(f) => {
                        request.gain = f.gain.clone();
                        request.compensate_lead = f.compensate_lead == Some(true);
                    }
                    EstimatorEntry::NewtonFdi(f) => {
                        request.calibration_tolerance = f.calibration_tolerance;
                        request.counts = Some(counts);
                    }
                    _ => {}
                }
                let options = request.resolve(method, n).map_err(|x| {
                    bad(ScenarioError::Estimator { method: method.name(), source: Box::new(x.into()) })
                })?;
                // validates the options (e.g. a feedback gain against the stability bound 2 / Ts
                // of the estimation period) where the file says them
                method.build(model.clone(), &options).map_err(|x| {
                    bad(ScenarioError::Estimator { method: method.name(), source: Box::new(x) })
                })?;
                Ok(EstimatorSpec { method, options })
            })
            .collect()
    }

    /// The `[[fault]]` tables.
    fn faults(&self, n: usize) -> Result<Vec<Fault>> {
        self.fault
            .iter()
            .map(|f| {
                let (drive, time) = f.when();
                if drive == 0 || drive > n {
                    return Err(bad(ScenarioError::FaultDrive { drive, drives: n }));
                }
                let (kind, size) = match f {
                    FaultEntry::Jump(j) => (FaultKind::Jump(j.size), j.size),
                    FaultEntry::Stuck(_) => (FaultKind::Stuck, 0.0),
                    FaultEntry::Drift(d) => (FaultKind::Drift(d.size), d.size),
                    FaultEntry::Nan(_) => (FaultKind::NotANumber, 0.0),
                    FaultEntry::Dead(_) => (FaultKind::Dead, 0.0),
                };
                if !(time.is_finite() && size.is_finite()) {
                    return Err(bad(ScenarioError::FaultValues));
                }
                if time > self.duration {
                    return Err(bad(ScenarioError::FaultAfterEnd { time, duration: self.duration }));
                }
                Ok(Fault { drive: drive - 1, time, kind })
            })
            .collect()
    }
}

/// The plant: `robot` with the scenario's calibration errors applied (and validated again).
pub fn apply_calibration_errors(robot: &Robot, cal: &Calibration) -> Result<Robot> {
    let n = robot.n_legs();
    for (name, len) in [
        ("base", cal.base.len()),
        ("platform", cal.platform.len()),
        ("proximal", cal.proximal.len()),
        ("distal", cal.distal.len()),
    ] {
        if len != 0 && len != n {
            return Err(bad(ScenarioError::Count {
                key: format!("calibration.{name}"),
                got: len,
                legs: n,
                drives: false,
            }));
        }
    }
    let legs: Vec<Leg> = robot
        .legs()
        .iter()
        .enumerate()
        .map(|(i, l)| {
            let mut l = *l;
            if let Some(d) = cal.base.get(i) {
                l.base += Vector2::from(*d);
            }
            if let Some(d) = cal.platform.get(i) {
                l.platform += Vector2::from(*d);
            }
            l.proximal += cal.proximal.get(i).copied().unwrap_or(0.0);
            l.distal += cal.distal.get(i).copied().unwrap_or(0.0);
            l
        })
        .collect();
    Robot::new(
        format!("{} (calibrated plant)", robot.name()),
        robot.gravity(),
        legs,
        *robot.platform(),
        robot.home(),
    )
}
