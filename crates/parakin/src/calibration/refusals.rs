//! The refusals: a motion that does not determine a combination of parameters (the scaled
//! condition number), or determines it only by noise-free readings, named by the combination.

#[allow(unused_imports)]
use crate::prelude::*;

use super::*;

/// The combination `v` (by free parameter) as text: `0.71 leg3.base.x - 0.71 leg3.platform.x`.
pub(super) fn combination_text(gauge: &Gauge, v: &DVector<Real>) -> String {
    let mut terms: Vec<(usize, Real)> =
        v.iter().copied().enumerate().filter(|(_, c)| c.abs() >= 0.1).collect();
    terms.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    terms.truncate(6);
    let mut out = String::new();
    for (i, (k, c)) in terms.iter().enumerate() {
        let sign = if *c < 0.0 { "-" } else { "+" };
        if i == 0 {
            if *c < 0.0 {
                out.push('-');
            }
        } else {
            out.push_str(&format!(" {sign} "));
        }
        out.push_str(&format!("{:.2} {}", c.abs(), gauge.free[*k].name));
    }
    out
}

/// The column scaling D = diag(H)^-1/2, the scaled matrix's eigen decomposition, and its
/// condition number sqrt(λmax / λmin) (that of the scaled reduced Jacobian).
pub(super) fn scaled_condition(
    h: &DMatrix<Real>,
) -> (DVector<Real>, SymmetricEigen<Real, nalgebra::Dyn>, Real) {
    let p = h.nrows();
    let d = DVector::from_iterator(p, (0..p).map(|k| 1.0 / h[(k, k)].max(Real::MIN_POSITIVE).sqrt()));
    let hs = DMatrix::from_fn(p, p, |i, j| h[(i, j)] * d[i] * d[j]);
    let eig = hs.symmetric_eigen();
    let max = eig.eigenvalues.max();
    let min = eig.eigenvalues.min();
    let number = if min > 0.0 { (max / min).sqrt() } else { Real::INFINITY };
    (d, eig, number)
}

pub(super) const ADVICE: &str =
    "log a motion that covers more of the workspace and turns the platform through a wider range of psi";

/// Refuses an information matrix whose column-scaled condition number exceeds the limit, naming
/// the combination the motion does not see.
pub(super) fn check_condition(gauge: &Gauge, h: &DMatrix<Real>, options: &Options) -> Result<Real> {
    let (d, eig, number) = scaled_condition(h);
    if !(number <= options.max_condition) {
        let k = eig.eigenvalues.imin();
        let mut v = eig.eigenvectors.column(k).component_mul(&d);
        let norm = v.norm();
        v /= norm;
        return Err(Error::Calibration(CalibrationError::NotIdentifiable {
            combination: combination_text(gauge, &v),
            condition: number,
            limit: options.max_condition,
            advice: ADVICE.to_string(),
        }));
    }
    Ok(number)
}

/// The covariance per unit of reading noise H⁻¹ and its principal axes, the least well
/// determined first.
pub(super) struct Axes {
    pub(super) cov: DMatrix<Real>,
    pub(super) values: Vec<Real>,
    pub(super) vectors: Vec<DVector<Real>>,
}

impl Axes {
    /// `None` where H is not positive definite.
    pub(super) fn of(h: &DMatrix<Real>) -> Option<Self> {
        let cov = h.clone().cholesky()?.inverse();
        let eig = cov.clone().symmetric_eigen();
        let mut order: Vec<usize> = (0..h.nrows()).collect();
        order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
        let values = order.iter().map(|&k| eig.eigenvalues[k].max(0.0)).collect();
        let vectors = order.iter().map(|&k| eig.eigenvectors.column(k).into_owned()).collect();
        Some(Self { cov, values, vectors })
    }

    /// The three weakest combinations, their standard deviations for reading noise `sigma`.
    pub(super) fn weak(&self, gauge: &Gauge, sigma: Real) -> Vec<Weak> {
        self.values
            .iter()
            .zip(&self.vectors)
            .take(3)
            .map(|(value, v)| Weak {
                std: sigma * value.sqrt(),
                combination: v
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.abs() >= 0.1)
                    .map(|(i, c)| (gauge.free[i].name.clone(), *c))
                    .collect(),
            })
            .collect()
    }
}

/// Refuses a motion whose least determined combination has a standard deviation above
/// `max_amplification` / sqrt(samples) per unit of reading noise.
pub(super) fn check_amplification(
    gauge: &Gauge,
    axes: &Axes,
    samples: usize,
    options: &Options,
) -> Result<()> {
    let amplification = axes.values[0].sqrt() * (samples as Real).sqrt();
    if amplification > options.max_amplification {
        return Err(Error::Calibration(CalibrationError::WeaklyExcited {
            combination: combination_text(gauge, &axes.vectors[0]),
            amplification,
            limit: options.max_amplification,
            advice: ADVICE.to_string(),
        }));
    }
    Ok(())
}
