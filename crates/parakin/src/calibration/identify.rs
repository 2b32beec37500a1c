//! The identification: readings in, the fitted geometry and its report out.

#[allow(unused_imports)]
use crate::prelude::*;

use super::fit::{Estimate, Fitted, Normal, POSE_STEPS, Problem, ROBUST_ROUNDS, initial_poses};
use super::refusals::{ADVICE, Axes, check_amplification, check_condition, combination_text};
use super::*;
use crate::error::SampleFault;

/// Identifies the geometry of `nominal` from encoder readings alone.
///
/// `readings` holds N samples of the n drives' readings (row by row, N x n, radians, as the
/// encoders read them: true angle + offset); `starts` lists the samples where a new recording
/// begins (the first sample always does), so that each recording's first pose is found from the
/// home pose. Returns the calibrated robot (the nominal one's name with ` (calibrated)`, its
/// dynamics and home pose), the report and the fitted poses.
///
/// The steps: the readings checked, the samples near a singularity left out, the motion judged
/// at the nominal geometry, the fit (plain least squares, then the robust cost where that does
/// not explain the readings), the refusals at the answer, and the report.
pub fn identify(
    nominal: &Robot,
    readings: &[Real],
    starts: &[usize],
    options: &Options,
) -> Result<Identification> {
    let n = nominal.n_legs();
    check_readings(n, readings)?;
    let gauge = Gauge::of(nominal)?;
    let p = gauge.free.len();
    let needed = (10 * p).div_ceil(n - 3);
    let too_few = |samples: usize| {
        Error::Calibration(CalibrationError::TooFewSamples {
            samples,
            equations: samples * (n - 3),
            parameters: p,
            needed,
        })
    };
    if readings.len() / n < needed {
        return Err(too_few(readings.len() / n));
    }
    let mut kept = Kept::select(nominal, readings, starts, options)?;
    if kept.index.len() < needed {
        return Err(too_few(kept.index.len()));
    }
    let map = gauge.per_leg(n);
    let problem = Problem {
        nominal,
        gauge: &gauge,
        readings: &kept.readings,
        map: &map,
        options,
        theta0: geometry(nominal),
    };
    let zero = DVector::zeros(p);
    let normal = problem.normal_at(&zero, &mut kept.poses, None).map_err(|e| kept.renumber(e))?;
    let ssr_before = normal.ssr;
    let (h0, _) = normal.matrices();
    // the motion judged at the nominal geometry, before any step: a poor one is refused as such
    check_condition(&gauge, &h0, options)?;
    if let Some(axes) = Axes::of(&h0) {
        check_amplification(&gauge, &axes, kept.index.len(), options)?;
    }
    let start = Estimate { pvec: zero, poses: core::mem::take(&mut kept.poses), normal };
    let fitted = fit(&problem, start);
    report(&problem, &kept, fitted, ssr_before)
}

/// The readings' shape and values: n > 3 drives (the redundant equation), whole samples of n
/// values, every one finite.
fn check_readings(n: usize, readings: &[Real]) -> Result<()> {
    if n <= 3 {
        return Err(Error::Calibration(CalibrationError::NotRedundant { legs: n }));
    }
    if !readings.len().is_multiple_of(n) {
        return Err(Error::Calibration(CalibrationError::Shape { len: readings.len(), legs: n }));
    }
    if let Some(i) = readings.iter().position(|v| !v.is_finite()) {
        return Err(Error::Calibration(CalibrationError::Sample {
            sample: i / n,
            why: SampleFault::NonFiniteReading { drive: i % n + 1, value: readings[i] },
        }));
    }
    Ok(())
}

/// The samples the fit uses: those whose nominal pose is away from a singularity.
struct Kept {
    /// Each kept sample's number in the caller's readings.
    index: Vec<usize>,
    /// Their readings (kept x n).
    readings: Vec<Real>,
    /// Their poses at the nominal geometry (then at the fitted one).
    poses: Vec<Pose>,
    /// The samples left out.
    left_out: usize,
    /// All the samples given.
    all: usize,
}

impl Kept {
    /// The samples whose nominal pose (found from the home pose at each recording's start) has
    /// J1's condition number at most `options.max_pose_condition`.
    fn select(nominal: &Robot, readings: &[Real], starts: &[usize], options: &Options) -> Result<Self> {
        let n = nominal.n_legs();
        let all = readings.len() / n;
        let first = initial_poses(nominal, readings, starts)?;
        let mut kept = Kept {
            index: Vec::with_capacity(all),
            readings: Vec::with_capacity(readings.len()),
            poses: Vec::with_capacity(all),
            left_out: 0,
            all,
        };
        for (i, x) in first.iter().enumerate() {
            if crate::kinematics::condition_number(nominal, x).is_ok_and(|c| c <= options.max_pose_condition)
            {
                kept.index.push(i);
                kept.readings.extend_from_slice(&readings[i * n..(i + 1) * n]);
                kept.poses.push(*x);
            }
        }
        kept.left_out = all - kept.index.len();
        Ok(kept)
    }

    /// A sample's number in an error is its number in the caller's readings.
    fn renumber(&self, e: Error) -> Error {
        match e {
            Error::Calibration(CalibrationError::Sample { sample, why }) => {
                Error::Calibration(CalibrationError::Sample { sample: self.index[sample], why })
            }
            other => other,
        }
    }
}

/// The fit from the nominal geometry: plain least squares first (it converges from a few
/// millimetres); where that stops without explaining the readings, rounds on Cauchy's robust cost
/// and plain least squares from there, the better answer standing.
fn fit(problem: &Problem<'_>, start: Estimate) -> Fitted {
    let (options, samples) = (problem.options, start.poses.len());
    let equations = problem.readings.len() / problem.nominal.n_legs() * (problem.nominal.n_legs() - 3);
    let plain = problem.levenberg_marquardt(None, start.clone());
    if (plain.estimate.normal.ssr / equations as Real).sqrt() <= options.max_residual_rms {
        return plain;
    }
    // With the nominal geometry a sample's least-squares pose is off by the readings'
    // inconsistency times J1's condition number, and the samples whose poses are far off pull the
    // first steps into another minimum; the robust cost weighs them down. Rounds of it, the scale
    // re-estimated from where the last one ended while they lower the plain residual markedly,
    // then plain least squares from there (its residuals and covariance are the report's).
    let mut at = start;
    let mut iterations = plain.iterations;
    for _ in 0..ROBUST_ROUNDS {
        let c2 = at.normal.ssr / samples as Real;
        if !(c2 > 0.0) {
            break;
        }
        let Ok(robust) = problem.normal_at(&at.pvec, &mut at.poses.clone(), Some(c2)) else {
            break;
        };
        let round = problem.levenberg_marquardt(Some(c2), Estimate { normal: robust, ..at.clone() });
        let Estimate { pvec, mut poses, .. } = round.estimate;
        let Ok(normal) = problem.normal_at(&pvec, &mut poses, None) else {
            break;
        };
        if !(normal.ssr < 0.5 * at.normal.ssr) {
            break;
        }
        at = Estimate { pvec, poses, normal };
        iterations += round.iterations;
    }
    let mut robust = problem.levenberg_marquardt(None, at);
    robust.iterations += iterations;
    if robust.estimate.normal.ssr < plain.estimate.normal.ssr { robust } else { plain }
}

/// The refusals at the answer (condition, excitation, residual, precision) and the report: each
/// parameter with its standard deviation, the weakest combinations, the warnings and the largest
/// single residual.
fn report(problem: &Problem<'_>, kept: &Kept, fitted: Fitted, ssr_before: Real) -> Result<Identification> {
    let (nominal, gauge, options) = (problem.nominal, problem.gauge, problem.options);
    let Fitted { estimate: Estimate { pvec, poses, normal }, iterations, converged } = fitted;
    let n = nominal.n_legs();
    let samples = kept.index.len();
    let equations = samples * (n - 3);
    let p = gauge.free.len();
    let theta0 = &problem.theta0;
    let readings = problem.readings;
    let (index, left_out) = (&kept.index, kept.left_out);
    let theta = problem.theta(&pvec);
    let (h, _) = normal.matrices();
    let number = check_condition(gauge, &h, options)?;
    let axes = Axes::of(&h);
    if let Some(axes) = &axes {
        check_amplification(gauge, axes, samples, options)?;
    }
    let dof = (equations - p) as Real;
    let sigma2 = normal.ssr / dof;
    let rms_fit = (normal.ssr / equations as Real).sqrt();
    if rms_fit > options.max_residual_rms {
        return Err(Error::Calibration(CalibrationError::PoorFit {
            rms: rms_fit,
            limit: options.max_residual_rms,
            iterations,
        }));
    }
    let axes = axes.ok_or(Error::Calibration(CalibrationError::NotPositiveDefinite))?;
    let cov = &axes.cov * sigma2;
    // the principal axes of the covariance: the least well determined combinations
    let weak = axes.weak(gauge, sigma2.sqrt());
    if let Some(w) = weak.first()
        && w.std > options.max_std
    {
        return Err(Error::Calibration(CalibrationError::Imprecise {
            combination: combination_text(gauge, &axes.vectors[0]),
            std: w.std,
            limit: options.max_std,
            advice: ADVICE.to_string(),
        }));
    }
    let parameters: Vec<ParameterReport> = gauge
        .free
        .iter()
        .enumerate()
        .map(|(k, f)| ParameterReport {
            name: f.name.clone(),
            leg: f.leg,
            key: f.key,
            component: f.component,
            nominal: theta0[f.reported.0],
            value: theta[f.reported.0],
            std: f.reported.1.abs() * cov[(k, k)].max(0.0).sqrt(),
        })
        .collect();
    let mut warnings = fit_warnings(options, kept, number, &normal, &parameters, (iterations, converged));
    let robot = with_geometry(nominal, &format!("{} (calibrated)", nominal.name()), &theta)
        .map_err(|e| Error::Calibration(CalibrationError::Invalid(Box::new(e))))?;
    let rms = |ssr: Real| (ssr / equations as Real).sqrt();
    let rms_after = rms_fit;
    let outlier = largest_residual(&robot, readings, &poses, index)
        .filter(|w| w.2 > OUTLIER_FLOOR && w.2 > OUTLIER_RATIO * rms_after)
        .map(|(sample, drive, residual)| Outlier { sample, drive, residual, ratio: residual / rms_after });
    if let Some(o) = &outlier {
        warnings.push(format!(
            "sample {}: its residual {:.3e} rad (largest at q{}) is {:.0} times the RMS: a glitch in the log (a jump of one reading, which the redundant equation sees but cannot pin on a drive) biases the fit; leave that sample out",
            o.sample,
            o.residual,
            o.drive,
            o.ratio
        ));
    }
    Ok(Identification {
        robot,
        report: Report {
            samples,
            left_out,
            residual_rms_before: rms(ssr_before),
            residual_rms_after: rms_after,
            parameters,
            fixed: gauge.fixed.clone(),
            condition: Condition { number, weak },
            warnings,
            iterations,
            outlier,
        },
        poses,
        used: index.clone(),
    })
}

/// The report's warnings on the fit: samples left out, a high condition number, poses that did
/// not settle, a fit that stopped early (`run`: its iterations and whether it converged), and
/// parameters that moved far from their nominal values.
fn fit_warnings(
    options: &Options,
    kept: &Kept,
    number: Real,
    normal: &Normal,
    parameters: &[ParameterReport],
    run: (usize, bool),
) -> Vec<String> {
    let (left_out, all) = (kept.left_out, kept.all);
    let (iterations, converged) = run;
    let mut warnings = Vec::new();
    if left_out > 0 {
        warnings.push(format!(
            "{left_out} of {all} samples were left out: near a singularity (J1's condition number above {}), the drive angles determine the pose poorly",
            options.max_pose_condition
        ));
    }
    if number > options.warn_condition {
        warnings.push(format!(
            "the condition number {number:.3e} is above {:.0e}: the motion excites some combinations weakly (see condition.weak)",
            options.warn_condition
        ));
    }
    if normal.unsettled > 0 {
        warnings.push(format!(
            "{} samples' poses did not settle within {POSE_STEPS} Gauss–Newton steps at the identified geometry",
            normal.unsettled
        ));
    }
    if !converged {
        warnings.push(format!("stopped after {iterations} iterations before the residual settled"));
    }
    for q in parameters {
        if (q.value - q.nominal).abs() > 0.01 {
            warnings.push(format!(
                "{} moved by {:.4} from its nominal value: is the nominal robot the one the readings came from?",
                q.name,
                q.value - q.nominal
            ));
        }
    }
    warnings
}

/// The largest residual of one drive over the fit's samples, as (the sample's number in the
/// caller's readings, the drive (1-based), the residual \[rad\]): a glitch stands far out of the
/// rest. The residual is the reading less the fit's own model of it (eq. 16) at the sample's pose.
fn largest_residual(
    robot: &Robot,
    readings: &[Real],
    poses: &[Pose],
    index: &[usize],
) -> Option<(usize, usize, Real)> {
    let n = robot.n_legs();
    let mut worst: Option<(usize, usize, Real)> = None;
    for (k, x) in poses.iter().enumerate() {
        for (i, leg) in robot.legs().iter().enumerate() {
            let Ok(model) = leg_reading(leg, i, x) else { continue };
            let e = wrap_angle(readings[k * n + i] - model.reading).abs();
            if worst.is_none_or(|w| e > w.2) {
                worst = Some((index[k], i + 1, e));
            }
        }
    }
    worst
}
