//! Gauss–Legendre quadrature for arc lengths where no closed form exists.

use crate::math::Real;

/// Nodes on [-1, 1] of the 8-point Gauss–Legendre rule (positive half).
const X8: [Real; 4] =
    [0.183_434_642_495_649_8, 0.525_532_409_916_329, 0.796_666_477_413_626_7, 0.960_289_856_497_536_3];
/// Weights of the 8-point rule.
const W8: [Real; 4] =
    [0.362_683_783_378_362, 0.313_706_645_877_887_3, 0.222_381_034_453_374_5, 0.101_228_536_290_376_3];

/// The 8-point Gauss–Legendre integral of `f` over [a, b] (exact for polynomials of degree 15).
#[inline]
pub fn gauss8(a: Real, b: Real, f: impl Fn(Real) -> Real) -> Real {
    let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
    let mut sum = 0.0;
    for (x, w) in X8.iter().zip(&W8) {
        sum += w * (f(m - h * x) + f(m + h * x));
    }
    sum * h
}

/// A composite 8-point rule on `panels` equal panels of [a, b].
pub fn composite(a: Real, b: Real, panels: usize, f: impl Fn(Real) -> Real) -> Real {
    let h = (b - a) / panels as Real;
    (0..panels).map(|i| gauss8(a + h * i as Real, a + h * (i + 1) as Real, &f)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_degree_15_and_accurate_for_smooth() {
        let f = |x: Real| x.powi(15) - 3.0 * x.powi(7) + 1.0;
        let exact = |x: Real| x.powi(16) / 16.0 - 3.0 * x.powi(8) / 8.0 + x;
        assert!((gauss8(0.2, 1.3, f) - (exact(1.3) - exact(0.2))).abs() < 1e-13);
        assert!((composite(0.0, core::f64::consts::PI, 8, Real::sin) - 2.0).abs() < 1e-15);
    }
}
