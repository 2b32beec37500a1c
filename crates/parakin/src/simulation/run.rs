//! The simulation loop.

use crate::error::{InputError, KinematicsError, PlanError, SimulationError};
use crate::math::TIME_EPS;
use std::time::Instant;

use rand::SeedableRng;
use rand::rngs::SmallRng;
use rand_distr::{Distribution as _, Normal};

use super::scenario::{Controller, FaultKind, Scenario, VelocitySource};
use crate::control::{ComputedTorque, Control, ControlInput, Desired, Pd, Saturation};
use std::sync::Arc;

use crate::direct::{DirectKinematics, Estimator, Sample, Status};
use crate::dynamics::{Dynamics, State, rk4_step};
use crate::error::{Error, Result};
use crate::kinematics::{leg_ik, leg_rate};
use crate::math::{Pose, Real, unwrap_near, wrap_angle};
use crate::trajectory::TrajectorySample;

/// One control period as the simulation saw it.
#[derive(Debug, Clone, Copy)]
pub struct Record<'a> {
    /// Sample index k.
    pub k: u64,
    /// t = k Ts \[s\].
    pub t: Real,
    /// The desired sample (none in open loop).
    pub desired: Option<&'a TrajectorySample>,
    /// The plant's true state.
    pub plant: &'a State,
    /// Measured drive angles \[rad\] (unwrapped).
    pub q: &'a [Real],
    /// Measured or differenced drive velocities \[rad/s\].
    pub dq: &'a [Real],
    /// Each estimator's pose estimate and status.
    pub estimates: &'a [(Pose, Status)],
    /// Applied (saturated) torques \[N m\].
    pub torques: &'a [Real],
}

/// Receives every control period (CSV writers, plots and reports live outside the library).
pub trait Sink {
    /// Called once per control period, in order.
    fn record(&mut self, record: &Record<'_>);
}

/// Per-estimator figures of a run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EstimatorSummary {
    /// `feedback`, `newton`, ... with a number if the method appears twice.
    pub name: String,
    /// Max |error| of x, y \[m\] and psi \[rad\] against the true (plant) pose.
    pub max_error_true: [Real; 3],
    /// RMS error of x, y, psi against the true pose.
    pub rms_error_true: [Real; 3],
    /// Max |error| against the desired pose (absent in open loop).
    pub max_error_desired: Option<[Real; 3]>,
    /// RMS error against the desired pose.
    pub rms_error_desired: Option<[Real; 3]>,
    /// Mean time of one step \[ns\].
    pub mean_step_ns: Real,
    /// Worst time of one step \[ns\].
    pub worst_step_ns: Real,
    /// Samples whose status was not `ok` ([`crate::direct::Status::flagged`]: isolated drives
    /// included).
    pub flagged: u64,
    /// With injected faults: time from the first fault to this estimator's first flag or
    /// isolation \[s\] (absent when it never flagged one).
    pub fault_detected_after: Option<Real>,
    /// With injected faults: max |error| of x, y \[m\] and psi \[rad\] against the true pose from the
    /// first fault on.
    pub max_error_after_fault: Option<[Real; 3]>,
    /// With injected faults: the first drive (1-based) this estimator isolated from the first
    /// fault on (`newton-fdi`; absent when it isolated none).
    pub isolated_drive: Option<usize>,
}

/// The figures of a whole run (`summary.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    /// Control periods simulated (samples written: this + 1).
    pub steps: u64,
    /// Ts \[s\].
    pub ts: Real,
    /// Per estimator.
    pub estimators: Vec<EstimatorSummary>,
    /// Per drive, the number of periods its torque was saturated.
    pub saturations: Vec<u64>,
    /// With a plant whose drives have backlash: per drive, how many times its motor left a
    /// contact to cross its gap, the arm without torque meanwhile (empty without backlash).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub backlash_crossings: Vec<u64>,
    /// Max |x_true - x_desired| in x, y \[m\] and psi \[rad\] (the tracking error; absent in open loop).
    pub max_tracking_error: Option<[Real; 3]>,
    /// RMS tracking error.
    pub rms_tracking_error: Option<[Real; 3]>,
}

struct Stats {
    max: [Real; 3],
    sum2: [Real; 3],
    n: u64,
}

impl Stats {
    fn new() -> Self {
        Self { max: [0.0; 3], sum2: [0.0; 3], n: 0 }
    }
    fn add(&mut self, e: &Pose) {
        let e = [e.x, e.y, wrap_angle(e.z)];
        for ((m, s2), v) in self.max.iter_mut().zip(self.sum2.iter_mut()).zip(e) {
            *m = m.max(v.abs());
            *s2 += v * v;
        }
        self.n += 1;
    }
    fn rms(&self) -> [Real; 3] {
        let n = self.n.max(1) as Real;
        self.sum2.map(|s| (s / n).sqrt())
    }
}

/// One estimator's running figures.
struct EstimatorStats {
    /// Errors against the true (plant) pose.
    true_error: Stats,
    /// Errors against the desired pose.
    desired_error: Stats,
    /// Sum and worst of the step times \[ns\], and the steps timed.
    step_ns_sum: f64,
    step_ns_worst: f64,
    steps: u64,
    /// Samples flagged ([`Status::flagged`]).
    flagged: u64,
}

impl EstimatorStats {
    fn new() -> Self {
        Self {
            true_error: Stats::new(),
            desired_error: Stats::new(),
            step_ns_sum: 0.0,
            step_ns_worst: 0.0,
            steps: 0,
            flagged: 0,
        }
    }
}

/// The running state of a simulation, stepped one control period at a time (so a real-time loop
/// can drive it period by period; [`simulate`] runs it as fast as it goes).
pub struct Simulation {
    sc: Arc<Scenario>,
    n: usize,
    plant_dyn: Dynamics,
    estimators: Vec<Estimator>,
    names: Vec<String>,
    steps: u64,
    state: State,
    rng: SmallRng,
    angle_noise: Normal<Real>,
    vel_noise: Option<Normal<Real>>,
    quantum: Real,
    q: Vec<Real>,
    /// The readings less the model robot's encoder offsets: the angles the model believes.
    q_model: Vec<Real>,
    /// Per drive, its last finite reading, and how many periods ago it was taken (0: none yet):
    /// a drive's velocity is differenced over the gap a non-finite reading left, and the other
    /// drives' are not disturbed by it.
    q_prev: Vec<Real>,
    prev_age: Vec<u32>,
    dq: Vec<Real>,
    /// The drive velocities computed torque sees: `dq` without a drive its estimator isolated.
    dq_seen: Vec<Real>,
    u: Vec<Real>,
    estimates: Vec<(Pose, Status)>,
    est_stats: Vec<EstimatorStats>,
    track: Stats,
    controller: Option<Box<dyn Control + Send>>,
    saturation: Saturation,
    /// The plant's drive backlash, and the torques its arms receive (`u` where none).
    backlash: Option<super::backlash::Backlash>,
    u_arm: Vec<Real>,
    /// J1 rows: the ideal case's inverse dynamics scratch.
    rows: Vec<nalgebra::Vector3<Real>>,
    desired: Option<TrajectorySample>,
    stuck: Vec<Option<Real>>,
    /// Since when (and for which drive, 1-based) the readings have not all been finite while
    /// the controller held its torques (cleared by a period it did not hold).
    unobserved: Option<(Real, usize)>,
    detected: Vec<Option<Real>>,
    isolated: Vec<Option<usize>>,
    after_fault: Vec<Stats>,
}

impl core::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Simulation").field("steps", &self.steps).field("state", &self.state).finish()
    }
}

impl Simulation {
    /// Prepares a run of `sc`: the plant at its start pose, at rest; the estimators built.
    pub fn new(sc: impl Into<Arc<Scenario>>) -> Result<Self> {
        let sc: Arc<Scenario> = sc.into();
        let n = sc.model.n_legs();
        let estimators = sc
            .estimators
            .iter()
            .map(|e| e.method.build(sc.model.clone(), &e.options))
            .collect::<Result<Vec<_>>>()?;
        // A method listed more than once is numbered by its place among its kind: `feedback-1`, ...
        let names: Vec<String> = sc
            .estimators
            .iter()
            .enumerate()
            .map(|(j, e)| {
                let same = |x: &&super::scenario::EstimatorSpec| x.method == e.method;
                if sc.estimators.iter().filter(same).count() > 1 {
                    format!("{}-{}", e.method, sc.estimators[..j].iter().filter(same).count() + 1)
                } else {
                    e.method.to_string()
                }
            })
            .collect();
        let angle_noise = Normal::new(0.0, sc.sensor.noise.max(0.0))
            .map_err(|_| Error::Input(InputError::NonFiniteInput { what: "sensor.noise" }))?;
        let vel_noise =
            match sc.sensor.velocity {
                VelocitySource::Measured(s) => Some(Normal::new(0.0, s.max(0.0)).map_err(|_| {
                    Error::Input(InputError::NonFiniteInput { what: "sensor.velocity_noise" })
                })?),
                VelocitySource::Differenced => None,
            };
        let m = estimators.len();
        Ok(Self {
            n,
            plant_dyn: Dynamics::new(sc.plant.clone()),
            estimators,
            names,
            steps: (sc.duration / sc.ts).round() as u64,
            state: State { pose: sc.start, velocity: Pose::zeros() },
            rng: SmallRng::seed_from_u64(sc.sensor.seed),
            angle_noise,
            vel_noise,
            quantum: if sc.sensor.counts > 0 {
                core::f64::consts::TAU / sc.sensor.counts as Real
            } else {
                0.0
            },
            q: vec![0.0; n],
            q_model: vec![0.0; n],
            q_prev: vec![0.0; n],
            prev_age: vec![0; n],
            dq: vec![0.0; n],
            dq_seen: vec![0.0; n],
            u: vec![0.0; n],
            estimates: vec![(sc.start, Status::Updated); m],
            est_stats: (0..m).map(|_| EstimatorStats::new()).collect(),
            track: Stats::new(),
            controller: match &sc.controller {
                Controller::Pd { kp, kd } => Some(Box::new(Pd::new(sc.model.clone(), *kp, *kd))),
                Controller::ComputedTorque { kp, kd, distribution, .. } => {
                    Some(Box::new(ComputedTorque::new(sc.model.clone(), *kp, *kd, *distribution)))
                }
                Controller::Ideal | Controller::OpenLoop(_) => None,
            },
            saturation: Saturation::new(&sc.plant),
            backlash: super::backlash::Backlash::of(&sc.plant),
            u_arm: vec![0.0; n],
            rows: vec![nalgebra::Vector3::zeros(); n],
            desired: None,
            stuck: vec![None; sc.faults.len()],
            unobserved: None,
            detected: vec![None; m],
            isolated: vec![None; m],
            after_fault: (0..m).map(|_| Stats::new()).collect(),
            sc,
        })
    }

    /// The number of control periods (samples are k = 0 ..= this).
    #[must_use]
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The estimators' names, in the order of [`Record::estimates`] (a method listed more than
    /// once is numbered: `feedback-1`, `feedback-2`).
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The plant's error `e` at period k (t = k Ts): its own kinematics or dynamics refusing its
    /// state is [`SimulationError::Plant`] (the plant was driven out of the robot's reach); any other error
    /// is the period's sample's.
    fn at(&self, k: u64, e: Error) -> Error {
        let t = k as Real * self.sc.ts;
        match e {
            Error::Kinematics(KinematicsError::Unreachable { .. })
            | Error::Kinematics(KinematicsError::SerialSingular { .. }) => match self.unobserved {
                Some((since, drive)) if !matches!(self.sc.controller, Controller::Ideal) => {
                    Error::Simulation(SimulationError::PlantUnobserved {
                        t,
                        period: k,
                        drive,
                        since,
                        source: Box::new(e),
                    })
                }
                _ => Error::Simulation(SimulationError::Plant { t, period: k, source: Box::new(e) }),
            },
            e => Error::Plan(PlanError::Sample {
                t,
                sample: k,
                segment: self.desired.map_or(0, |d| d.segment),
                source: Box::new(e),
            }),
        }
    }

    /// The desired sample of period k: before the path starts / after it ends the plan holds its
    /// first / last sample at rest.
    fn desired_at(&self, k: u64) -> Option<TrajectorySample> {
        let t = k as Real * self.sc.ts;
        self.sc.desired.as_ref().map(|p| {
            let mut d = p.sample(k.min(p.total_samples()));
            d.t = t;
            if k > p.total_samples() {
                d.velocity = Pose::zeros();
                d.acceleration = Pose::zeros();
            }
            d
        })
    }

    /// Measures the plant's drives at time t: the plant's inverse kinematics, the encoder offset,
    /// the quantisation, the noise and the injected faults; the angles unwrapped along the run and
    /// the velocities measured or differenced.
    fn measure(&mut self, t: Real) -> Result<()> {
        let sc = Arc::clone(&self.sc);
        for i in 0..self.n {
            let ik = leg_ik(&sc.plant, i, &self.state.pose)?;
            // the reading: the plant robot's own encoder offset (its robot file's) and the
            // scenario's calibration error
            let mut m = ik.q + sc.plant.legs()[i].encoder_offset + sc.sensor.encoder_offset[i];
            if self.quantum > 0.0 {
                m = (m / self.quantum).round() * self.quantum;
            }
            if sc.sensor.noise > 0.0 {
                m += self.angle_noise.sample(&mut self.rng);
            }
            let m = self.inject(i, t, m);
            let age = self.prev_age[i];
            self.q[i] = if age > 0 && m.is_finite() { unwrap_near(m, self.q_prev[i]) } else { m };
            self.q_model[i] = self.q[i] - sc.model.legs()[i].encoder_offset;
            self.dq[i] = match (self.vel_noise, age > 0) {
                (Some(noise), _) => {
                    let leg = &sc.plant.legs()[i];
                    let (qd, _) = leg_rate(leg, i, &ik, &self.state.velocity)?;
                    qd + if noise.std_dev() > 0.0 { noise.sample(&mut self.rng) } else { 0.0 }
                }
                (None, true) if self.q[i].is_finite() => {
                    (self.q[i] - self.q_prev[i]) / (Real::from(age) * sc.ts)
                }
                (None, true) => 0.0,
                (None, false) => 0.0,
            };
        }
        let blind = self.q.iter().chain(&self.dq).position(|v| !v.is_finite());
        self.unobserved = match (blind, self.unobserved) {
            (None, _) => None,
            (Some(_), Some(since)) => Some(since),
            (Some(i), None) => Some((t, i % self.n + 1)),
        };
        Ok(())
    }

    /// The running figures of period t: each estimator's errors against the true and the desired
    /// pose and its flags, the tracking error, and after a fault the detection time.
    fn account(&mut self, t: Real, desired: Option<&TrajectorySample>) {
        for (j, est) in self.estimates.iter().enumerate() {
            let s = &mut self.est_stats[j];
            s.true_error.add(&(est.0 - self.state.pose));
            if let Some(d) = desired {
                s.desired_error.add(&(est.0 - d.pose));
            }
            s.flagged += u64::from(est.1.flagged());
        }
        if let Some(d) = desired {
            self.track.add(&(self.state.pose - d.pose));
        }
        if let Some(t_fault) = self.first_fault()
            && t + TIME_EPS >= t_fault
        {
            for (j, (pose, status)) in self.estimates.iter().enumerate() {
                self.after_fault[j].add(&(pose - self.state.pose));
                if self.detected[j].is_none() && status.flagged() {
                    self.detected[j] = Some(t - t_fault);
                }
                if let (None, Status::Isolated { drive }) = (self.isolated[j], status) {
                    self.isolated[j] = Some(*drive);
                }
            }
        }
    }

    /// Steps every estimator (at k = 0 its start, then every `estimation_every` periods), timing
    /// each step.
    fn estimate(&mut self, k: u64, desired: Option<&TrajectorySample>) {
        let sc = Arc::clone(&self.sc);
        for (j, est) in self.estimators.iter_mut().enumerate() {
            if k == 0 {
                let sample = Sample {
                    q: &self.q_model,
                    dq: None,
                    ddq: None,
                    desired: desired.map(|d| d.pose),
                    missed: 0,
                };
                let status = est.start(sc.start, &sample);
                self.estimates[j] = (est.pose(), status);
            } else if k.is_multiple_of(u64::from(sc.estimation_every)) {
                let sample = Sample {
                    q: &self.q_model,
                    dq: if self.vel_noise.is_some() { Some(&self.dq) } else { None },
                    ddq: None,
                    desired: desired.map(|d| d.pose),
                    missed: 0,
                };
                let s0 = Instant::now();
                let status = est.step(&sample);
                let dt = s0.elapsed().as_nanos() as f64;
                let s = &mut self.est_stats[j];
                s.step_ns_sum += dt;
                s.step_ns_worst = s.step_ns_worst.max(dt);
                s.steps += 1;
                self.estimates[j] = (est.pose(), status);
            }
        }
    }

    /// The torques of period k (not yet saturated) into `self.u`, with the model robot.
    fn torques(&mut self, k: u64, t: Real, desired: Option<&TrajectorySample>) -> Result<()> {
        let sc = Arc::clone(&self.sc);
        let u = &mut self.u;
        match &sc.controller {
            // The plant follows the desired motion exactly; the torques are those that motion
            // needs (the plant's inverse dynamics, eq. 2, minimum-norm over the redundant drive):
            // what the drives would have to give, for the torque plot and torques.csv.
            Controller::Ideal => match desired {
                Some(d) => {
                    let state = State { pose: d.pose, velocity: d.velocity };
                    self.plant_dyn.inverse_into(
                        &state,
                        &d.acceleration,
                        crate::dynamics::Distribution::MinimumNorm,
                        &mut self.rows,
                        u,
                    )?;
                }
                None => u.iter_mut().for_each(|v| *v = 0.0),
            },
            Controller::OpenLoop(table) => {
                let row = table.iter().rev().find(|(tr, _)| *tr <= t + 1e-9).or_else(|| table.first());
                if let Some((_, uu)) = row {
                    u.copy_from_slice(uu);
                }
            }
            Controller::Pd { .. } | Controller::ComputedTorque { .. } => {
                let (Some(controller), Some(d)) = (self.controller.as_mut(), desired) else {
                    return Err(Error::Simulation(SimulationError::NoPath));
                };
                if k == 0 {
                    controller.reset();
                }
                self.dq_seen.copy_from_slice(&self.dq);
                let estimate = match &sc.controller {
                    // a pose the estimator held through an unread drive is stale: NaN, so that
                    // computed torque holds rather than servo on it (it goes on where the
                    // estimator updated from the other drives: newton-fdi)
                    Controller::ComputedTorque { estimator, .. } => {
                        let (pose, status) = self.estimates[*estimator];
                        // a drive the estimator isolated is left out of x^' as an unread one is
                        // (a stuck encoder's zero velocity pulled the plant 6 mm off the path
                        // after its isolation)
                        if let crate::direct::Status::Isolated { drive } = status
                            && let Some(v) = self.dq_seen.get_mut(drive - 1)
                        {
                            *v = Real::NAN;
                        }
                        let read = self.q_model.iter().chain(&self.dq).all(|v| v.is_finite());
                        if read || status.updated() { pose } else { Pose::repeat(Real::NAN) }
                    }
                    _ => self.state.pose,
                };
                let input =
                    ControlInput { desired: Desired::from(d), q: &self.q_model, dq: &self.dq_seen, estimate };
                controller.step(&input, u)?;
                // the plant is unobserved only while the controller holds its torques for want
                // of a reading (computed torque goes on without one drive: its period is not)
                if !controller.held() {
                    self.unobserved = None;
                }
            }
        }
        Ok(())
    }

    /// Control period k: measure the plant, step the estimators, compute and saturate the torques,
    /// and report to `sink`. Returns the time the estimators and the controller took \[ns\] (the
    /// controller's computation, which a real-time loop must fit into the period).
    pub fn control(&mut self, k: u64, sink: &mut dyn Sink) -> Result<f64> {
        let sc = Arc::clone(&self.sc);
        let t = k as Real * sc.ts;
        let desired = self.desired_at(k);
        self.desired = desired;
        let segment = desired.map_or(0, |d| d.segment);
        let at = |e: Error| Error::Plan(PlanError::Sample { t, sample: k, segment, source: Box::new(e) });
        if let (Controller::Ideal, Some(d)) = (&sc.controller, &desired) {
            self.state = State { pose: d.pose, velocity: d.velocity };
        }
        // the ideal controller puts the plant on the path: out of reach there, the path is the
        // cause (a path sample's error), not torques
        let ideal = matches!(sc.controller, Controller::Ideal);
        self.measure(t).map_err(|e| if ideal { at(e) } else { self.at(k, e) })?;
        let t0 = Instant::now();
        self.estimate(k, desired.as_ref());
        self.torques(k, t, desired.as_ref()).map_err(at)?;
        self.saturation.apply(&mut self.u);
        let compute_ns = t0.elapsed().as_nanos() as f64;
        self.account(t, desired.as_ref());
        sink.record(&Record {
            k,
            t,
            desired: desired.as_ref(),
            plant: &self.state,
            q: &self.q,
            dq: &self.dq,
            estimates: &self.estimates,
            torques: &self.u,
        });
        // a non-finite reading is not a reference for the next difference: its drive keeps its
        // last finite one (one period older), the others go on as usual
        for ((prev, age), q) in self.q_prev.iter_mut().zip(&mut self.prev_age).zip(&self.q) {
            if q.is_finite() {
                *prev = *q;
                *age = 1;
            } else if *age > 0 {
                *age = age.saturating_add(1);
            }
        }
        Ok(compute_ns)
    }

    fn first_fault(&self) -> Option<Real> {
        self.sc.faults.iter().map(|f| f.time).reduce(Real::min)
    }

    /// The measurement of drive `i` at time `t` with the injected faults applied.
    fn inject(&mut self, i: usize, t: Real, m: Real) -> Real {
        let mut m = m;
        for (f, stuck) in self.sc.faults.iter().zip(self.stuck.iter_mut()) {
            if f.drive != i || t + TIME_EPS < f.time {
                continue;
            }
            match f.kind {
                FaultKind::Jump(size) => m += size,
                FaultKind::Drift(rate) => m += rate * (t - f.time),
                FaultKind::Stuck => m = *stuck.get_or_insert(m),
                FaultKind::NotANumber => {
                    if stuck.is_none() {
                        *stuck = Some(0.0);
                        m = Real::NAN;
                    }
                }
                FaultKind::Dead => m = Real::NAN,
            }
        }
        m
    }

    /// Integrates the plant over [t_k, t_k+1) with the torques of period k held.
    pub fn advance(&mut self, k: u64) -> Result<()> {
        let sc = Arc::clone(&self.sc);
        if matches!(sc.controller, Controller::Ideal) {
            return Ok(());
        }
        let h = sc.ts / Real::from(sc.substeps);
        for _ in 0..sc.substeps {
            let u = match self.backlash.as_mut() {
                Some(b) => {
                    b.step(&self.u, h, &mut self.u_arm);
                    &self.u_arm
                }
                None => &self.u,
            };
            self.state = rk4_step(&self.plant_dyn, &self.state, u, h).map_err(|e| self.at(k, e))?;
        }
        if !self.state.pose.iter().chain(self.state.velocity.iter()).all(|v| v.is_finite()) {
            return Err(self.at(k, Error::Simulation(SimulationError::UnstablePlant)));
        }
        Ok(())
    }

    /// The figures of the run so far.
    #[must_use]
    pub fn summary(&self) -> Summary {
        let sc = Arc::clone(&self.sc);
        let estimators = self
            .names
            .iter()
            .zip(&self.est_stats)
            .enumerate()
            .map(|(j, (name, s))| EstimatorSummary {
                name: name.clone(),
                max_error_true: s.true_error.max,
                rms_error_true: s.true_error.rms(),
                max_error_desired: sc.desired.as_ref().map(|_| s.desired_error.max),
                rms_error_desired: sc.desired.as_ref().map(|_| s.desired_error.rms()),
                mean_step_ns: if s.steps > 0 { s.step_ns_sum / s.steps as f64 } else { 0.0 },
                worst_step_ns: s.step_ns_worst,
                flagged: s.flagged,
                fault_detected_after: if sc.faults.is_empty() { None } else { self.detected[j] },
                max_error_after_fault: (!sc.faults.is_empty()).then(|| self.after_fault[j].max),
                isolated_drive: if sc.faults.is_empty() { None } else { self.isolated[j] },
            })
            .collect();
        Summary {
            steps: self.steps,
            ts: sc.ts,
            estimators,
            saturations: self.saturation.counts().to_vec(),
            backlash_crossings: self.backlash.as_ref().map_or_else(Vec::new, |b| b.crossings().to_vec()),
            max_tracking_error: sc.desired.as_ref().map(|_| self.track.max),
            rms_tracking_error: sc.desired.as_ref().map(|_| self.track.rms()),
        }
    }
}

/// Runs a scenario, reporting each control period to `sink`.
pub fn simulate(sc: impl Into<Arc<Scenario>>, sink: &mut dyn Sink) -> Result<Summary> {
    let mut sim = Simulation::new(sc)?;
    for k in 0..=sim.steps() {
        sim.control(k, sink)?;
        if k < sim.steps() {
            sim.advance(k)?;
        }
    }
    Ok(sim.summary())
}
