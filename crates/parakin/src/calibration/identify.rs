//! The identification: readings in, the fitted geometry and its report out.

#[allow(unused_imports)]
use crate::prelude::*;

use super::fit::{Normal, POSE_STEPS, ROBUST_ROUNDS, initial_poses, levenberg_marquardt, normal_equations};
use super::refusals::{ADVICE, Axes, check_amplification, check_condition, combination_text};
use super::*;

/// Identifies the geometry of `nominal` from encoder readings alone.
///
/// `readings` holds N samples of the n drives' readings (row by row, N x n, radians, as the
/// encoders read them: true angle + offset); `starts` lists the samples where a new recording
/// begins (the first sample always does), so that each recording's first pose is found from the
/// home pose. Returns the calibrated robot (the nominal one's name with ` (calibrated)`, its
/// dynamics and home pose), the report and the fitted poses.
pub fn identify(
    nominal: &Robot,
    readings: &[Real],
    starts: &[usize],
    options: &Options,
) -> Result<Identification> {
    let n = nominal.n_legs();
    if n <= 3 {
        return Err(Error::Calibration(CalibrationError::NotRedundant { legs: n }));
    }
    if !readings.len().is_multiple_of(n) {
        return Err(Error::Calibration(CalibrationError::Shape { len: readings.len(), legs: n }));
    }
    if let Some(i) = readings.iter().position(|v| !v.is_finite()) {
        return Err(Error::Calibration(CalibrationError::Sample {
            sample: i / n,
            message: format!("drive {}'s reading is not finite ({})", i % n + 1, readings[i]),
        }));
    }
    let gauge = Gauge::of(nominal)?;
    let p = gauge.free.len();
    let all = readings.len() / n;
    let needed = (10 * p).div_ceil(n - 3);
    let too_few = |samples: usize| {
        Error::Calibration(CalibrationError::TooFewSamples {
            samples,
            equations: samples * (n - 3),
            parameters: p,
            needed,
        })
    };
    if all < needed {
        return Err(too_few(all));
    }
    // the poses of the nominal geometry; samples near a singularity are left out
    let first = initial_poses(nominal, readings, starts)?;
    let mut index = Vec::with_capacity(all);
    let mut kept = Vec::with_capacity(readings.len());
    let mut poses = Vec::with_capacity(all);
    for (i, x) in first.iter().enumerate() {
        if crate::kinematics::condition_number(nominal, x).is_ok_and(|c| c <= options.max_pose_condition) {
            index.push(i);
            kept.extend_from_slice(&readings[i * n..(i + 1) * n]);
            poses.push(*x);
        }
    }
    let left_out = all - index.len();
    let samples = index.len();
    if samples < needed {
        return Err(too_few(samples));
    }
    let readings = &kept[..];
    // a sample's number in an error is its number in the caller's readings
    let renumber = |e: Error| match e {
        Error::Calibration(CalibrationError::Sample { sample, message }) => {
            Error::Calibration(CalibrationError::Sample { sample: index[sample], message })
        }
        other => other,
    };
    let equations = samples * (n - 3);
    let map = gauge.per_leg(n);
    let theta0 = geometry(nominal);
    let normal = normal_equations(nominal, &theta0, readings, &mut poses, &map, p, None).map_err(renumber)?;
    let ssr_before = normal.ssr;
    let (h0, _) = normal.matrices();
    // the motion judged at the nominal geometry, before any step: a poor one is refused as such
    check_condition(&gauge, &h0, options)?;
    if let Some(axes) = Axes::of(&h0) {
        check_amplification(&gauge, &axes, samples, options)?;
    }

    // Plain least squares from the nominal geometry first: it converges from a few millimetres.
    let start = (poses.clone(), normal.clone());
    let plain =
        levenberg_marquardt(nominal, &gauge, readings, &map, options, None, DVector::zeros(p), poses, normal);
    let explained = |nm: &Normal| (nm.ssr / equations as Real).sqrt() <= options.max_residual_rms;
    let (pvec, poses, normal, iterations, converged) = if explained(&plain.2) {
        plain
    } else {
        // Where it stops without explaining the readings, again on Cauchy's robust cost: with the
        // nominal geometry a sample's least-squares pose is off by the readings' inconsistency
        // times J1's condition number, and the samples whose poses are far off pull the first
        // steps into another minimum; the robust cost weighs them down. Rounds of it, the scale
        // re-estimated from where the last one ended while they lower the plain residual
        // markedly, then plain least squares from there (its residuals and covariance are the
        // report's); the better of the two answers stands.
        let (mut poses, mut normal) = start;
        let (mut pvec, mut iterations) = (DVector::zeros(p), plain.3);
        for _ in 0..ROBUST_ROUNDS {
            let c2 = normal.ssr / samples as Real;
            if !(c2 > 0.0) {
                break;
            }
            let theta = gauge.theta(&theta0, pvec.as_slice());
            let Ok(robust) =
                normal_equations(nominal, &theta, readings, &mut poses.clone(), &map, p, Some(c2))
            else {
                break;
            };
            let (p1, poses1, _, it1, _) = levenberg_marquardt(
                nominal,
                &gauge,
                readings,
                &map,
                options,
                Some(c2),
                pvec.clone(),
                poses.clone(),
                robust,
            );
            let mut again = poses1;
            let Ok(plain) = normal_equations(
                nominal,
                &gauge.theta(&theta0, p1.as_slice()),
                readings,
                &mut again,
                &map,
                p,
                None,
            ) else {
                break;
            };
            if !(plain.ssr < 0.5 * normal.ssr) {
                break;
            }
            (pvec, poses, normal) = (p1, again, plain);
            iterations += it1;
        }
        let (pvec, poses, normal, more, converged) =
            levenberg_marquardt(nominal, &gauge, readings, &map, options, None, pvec, poses, normal);
        let robust = (pvec, poses, normal, iterations + more, converged);
        if robust.2.ssr < plain.2.ssr { robust } else { plain }
    };

    let theta = gauge.theta(&theta0, pvec.as_slice());
    let (h, _) = normal.matrices();
    let number = check_condition(&gauge, &h, options)?;
    let axes = Axes::of(&h);
    if let Some(axes) = &axes {
        check_amplification(&gauge, axes, samples, options)?;
    }
    let dof = (equations - p) as Real;
    let sigma2 = normal.ssr / dof;
    let rms_after = (normal.ssr / equations as Real).sqrt();
    if rms_after > options.max_residual_rms {
        return Err(Error::Calibration(CalibrationError::PoorFit {
            rms: rms_after,
            limit: options.max_residual_rms,
            iterations,
        }));
    }
    let axes = axes.ok_or_else(|| {
        Error::Calibration(CalibrationError::Invalid(
            "the reduced normal matrix is not positive definite".into(),
        ))
    })?;
    let cov = &axes.cov * sigma2;
    // the principal axes of the covariance: the least well determined combinations
    let weak = axes.weak(&gauge, sigma2.sqrt());
    if let Some(w) = weak.first()
        && w.std > options.max_std
    {
        return Err(Error::Calibration(CalibrationError::Imprecise {
            combination: combination_text(&gauge, &axes.vectors[0]),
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
    for q in &parameters {
        if (q.value - q.nominal).abs() > 0.01 {
            warnings.push(format!(
                "{} moved by {:.4} from its nominal value: is the nominal robot the one the readings came from?",
                q.name,
                q.value - q.nominal
            ));
        }
    }
    let robot = with_geometry(nominal, &format!("{} (calibrated)", nominal.name()), &theta)
        .map_err(|e| Error::Calibration(CalibrationError::Invalid(e.to_string())))?;
    let rms = |ssr: Real| (ssr / equations as Real).sqrt();
    // the largest residual of one drive: a glitch stands far out of the rest
    let mut worst: Option<(usize, usize, Real)> = None;
    for (k, x) in poses.iter().enumerate() {
        for (i, leg) in robot.legs().iter().enumerate() {
            // the fit's own model of a reading (eq. 16)
            let Ok(model) = leg_reading(leg, i, x) else { continue };
            let e = wrap_angle(readings[k * n + i] - model.reading).abs();
            if worst.is_none_or(|w| e > w.2) {
                worst = Some((index[k], i + 1, e));
            }
        }
    }
    let rms_after = rms(normal.ssr);
    let outlier = worst
        .filter(|w| w.2 > OUTLIER_FLOOR && w.2 > OUTLIER_RATIO * rms_after)
        .map(|(sample, drive, residual)| Outlier { sample, drive, residual, ratio: residual / rms_after });
    if let Some(o) = &outlier {
        warnings.push(format!(
            "sample {}: its residual {:.3e} rad (largest at q{}) is {:.0} times the RMS: a glitch in the log (a jump of one reading, which the redundant equation sees but cannot pin on a drive) biases the fit; leave that sample out",
            o.sample + 1,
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
        used: index,
    })
}
