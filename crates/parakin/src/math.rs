//! Core numeric types and small planar helpers shared by every module.
//!
//! Everything is SI: metres, radians, seconds. A pose is `Vector3` `(x, y, psi)` of the platform's
//! reference point E (docs/formats.md#conventions); planar vectors are `Vector2`.

#[allow(unused_imports)]
use crate::prelude::*;
pub(crate) use nalgebra::{Matrix3, Vector2, Vector3};

/// The scalar type of the whole crate.
pub type Real = f64;

/// A platform pose `(x \[m\], y \[m\], psi \[rad\])`; also used for its velocity and acceleration.
pub type Pose = Vector3<Real>;

// The tolerances that recur across modules, named once. A tolerance used in one place only is
// named (or explained) where it is used.

/// A length below which a geometric quantity (a radius, a chord, a sweep, a curve's speed
/// |r'(u)|) counts as zero: about 10^4 roundings of a coordinate of the unit workspace \[m or rad\].
#[cfg_attr(not(feature = "std"), allow(dead_code))] // its users (paths, G-code) need std
pub(crate) const GEOMETRY_EPS: Real = 1e-12;

/// Two instants closer than this are one \[s\]: sample times are sums of Ts and carry rounding,
/// and 1e-12 s is far below any practical sampling period (a 1 MHz loop has Ts = 1e-6 s).
#[cfg_attr(not(feature = "std"), allow(dead_code))]
pub(crate) const TIME_EPS: Real = 1e-12;

/// Guards a division by a quantity that is zero only in a degenerate case. It is not a tolerance
/// (any positive number far below the data's scale would do) \[-\].
pub(crate) const DIVISION_GUARD: Real = 1e-300;

/// The perpendicular of `v`, rotated by +90 degrees: `(-v_y, v_x)`.
#[inline]
#[must_use]
pub(crate) fn perp(v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(-v.y, v.x)
}

/// The planar cross product `a_x b_y - a_y b_x` (the z component of `a x b`).
#[inline]
#[must_use]
pub(crate) fn cross(a: &Vector2<Real>, b: &Vector2<Real>) -> Real {
    a.x * b.y - a.y * b.x
}

/// Rotates `v` by the angle whose cosine and sine are `c` and `s`.
#[inline]
#[must_use]
pub(crate) fn rotate(c: Real, s: Real, v: &Vector2<Real>) -> Vector2<Real> {
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

#[cfg(feature = "std")]
/// Whether `a` and `b` are the same bits (0.0 and -0.0 differ, a NaN equals its own bits).
#[inline]
#[must_use]
pub(crate) fn same_bits(a: Real, b: Real) -> bool {
    a.to_bits() == b.to_bits()
}

#[cfg(feature = "std")]
/// [`same_bits`] element by element, and the same length.
#[must_use]
pub(crate) fn same_bits_all(a: &[Real], b: &[Real]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(a, b)| same_bits(*a, *b))
}

/// The tests' uniform numbers in [0, 1) (a 64-bit LCG, its top 53 bits): reproducible without a
/// crate, the same generator for every module's tests.
#[cfg(test)]
pub(crate) fn lcg(state: &mut u64) -> Real {
    *state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
    (*state >> 11) as Real / (1u64 << 53) as Real
}

/// Folds an angle difference into `(-pi, pi]`.
///
/// ```
/// # use parakin::wrap_angle;
/// assert!((wrap_angle(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
/// assert!((wrap_angle(-0.25) + 0.25).abs() < 1e-15);
/// ```
#[inline]
#[must_use]
pub fn wrap_angle(a: Real) -> Real {
    use core::f64::consts::{PI, TAU};
    if a > -PI && a <= PI {
        return a;
    }
    // `%` is exact (fmod), so this stays in range for any magnitude (a found by fuzzing: the
    // round-based form left multiples of 2 pi of 1e175-rad inputs unreduced). Within two turns
    // it is a itself or a -+ 2 pi, which is exact there (Sterbenz): the same number without the
    // call, for readings unwrapped by a turn or so.
    let r = if a.abs() < TAU {
        a
    } else if a.abs() < 2.0 * TAU {
        // (with a's sign, as fmod's: -2 pi gives -0)
        (a.abs() - TAU).copysign(a)
    } else {
        a % TAU
    };
    if r > PI {
        r - TAU
    } else if r <= -PI {
        r + TAU
    } else {
        r
    }
}

/// Returns the representative of `angle` (mod 2 pi) nearest to `reference`: the unwrapping step that
/// keeps angles continuous along a trajectory (docs/formats.md#conventions).
#[inline]
#[must_use]
pub fn unwrap_near(angle: Real, reference: Real) -> Real {
    reference + wrap_angle(angle - reference)
}

/// 2^60: `atan2` scales huge and subnormal arguments by it or its inverse (exactly).
const TWO_60: Real = 1_152_921_504_606_846_976.0;

/// tan(pi/8) = sqrt(2) - 1.
const TAN_PI_8: Real = 0.414_213_562_373_095_03;

/// `K = q + s c` as `(hi, lo)` for the quadrant cases `q + s phi` (x >= 0 and |y| <= |x|:
/// `phi`; x >= 0, |y| > |x|: `pi/2 - phi`; x < 0, |y| <= |x|: `pi - phi`; x < 0, |y| > |x|:
/// `pi/2 + phi`), three `c` each (0, atan(1/2), pi/4); from `mpmath` at 50 digits.
const ATAN2_K: [(Real, Real); 12] = {
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
    [
        (0.0, 0.0),
        (0.463_647_609_000_806_1, 2.269_877_745_296_168_7e-17),
        (FRAC_PI_4, 3.061_616_997_868_383e-17),
        (FRAC_PI_2, 6.123_233_995_736_766e-17),
        (1.107_148_717_794_090_4, 9.404_471_373_566_38e-17),
        (FRAC_PI_4, 3.061_616_997_868_383e-17),
        (PI, 1.224_646_799_147_353_2e-16),
        (2.677_945_044_588_987, 1.552_770_536_930_314_7e-16),
        (2.356_194_490_192_345, 9.184_850_993_605_148e-17),
        (FRAC_PI_2, 6.123_233_995_736_766e-17),
        (2.034_443_935_795_702_7, 2.841_996_617_907_152e-17),
        (2.356_194_490_192_345, 9.184_850_993_605_148e-17),
    ]
};

/// `a` if `c`, else `b`, by a bitwise select (no branch).
#[inline(always)]
fn pick(c: bool, a: Real, b: Real) -> Real {
    let m = u64::from(c).wrapping_neg();
    Real::from_bits((a.to_bits() & m) | (b.to_bits() & !m))
}

/// The angle of the vector `(x, y)`, in `[-pi, pi]`: the four-quadrant arctangent, as
/// `f64::atan2` for finite arguments (signed zeros and `atan2(±0, x < 0) = ±pi` included; NaN in,
/// NaN out), without a library call, so that the feedback estimator's step (eq. 35) evaluates it
/// once a leg at the cost of one division and a few dozen multiplications and additions.
///
/// How (the reduction of fdlibm's `atan`, taken from the vector instead of from y/x):
/// - the angle of `(|x|, |y|)` is `phi` or `pi/2 - phi`, where `phi` in `[0, pi/4]` is the angle of
///   `(max, min)` of the two;
/// - `phi = c + atan(z)` with `(c, z)` one of `(0, min/max)`, `(atan(1/2), (2 min - max)/(2 max +
///   min))` and `(pi/4, (min - max)/(min + max))`, by whether `min/max` is below tan(pi/8), below
///   11/16 or above: `|z| <= tan(pi/8)`, and each numerator is exact (Sterbenz);
/// - `atan(z) = z + z w P(w)`, `w = z^2`, with `P` of degree 10 fitted at Chebyshev nodes
///   (`mpmath.chebyfit` at 60 digits on `[0, 1.002 tan^2(pi/8)]`; relative error 7e-18 with the
///   coefficients rounded to `f64`, 1/30 of an ulp);
/// - the multiple of pi/4 and `c` that the quadrant adds are one constant in two parts (`hi` and
///   the rounding `lo` of it), so that pi's rounding does not count.
///
/// Measured against the exact angle (`mpmath` at 40 digits, 3 * 10^5 points): within 1.43 ulp
/// (the rounding of `min/max` counts fully where `atan(z)` is in the binade below `z`), glibc's
/// `atan2` within 0.52 ulp; against glibc's, within 1 ulp on this crate's 2.4 * 10^6 test points
/// (`math::tests`), the same last bit for 96 % of them.
///
/// Arguments that are both infinite give NaN (`f64::atan2` gives an odd multiple of pi/4); the
/// estimator calls it on an arm vector of length l1. (A kernel of the feedback estimator's, not
/// an API of the crate: `f64::atan2` is the one for users.)
#[inline]
#[must_use]
pub(crate) fn atan2(y: Real, x: Real) -> Real {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    // Every choice below is a bitwise select, not a branch: the regions change from leg to leg
    // and a mispredicted branch costs more than computing both sides.
    let small = pick(swap, ax, ay);
    let big = pick(swap, ay, ax);
    // both scaled by a power of two (exact) where 2 big would overflow or TAN_PI_8 big round in
    // the subnormals
    let k = pick(big > 1e300, 1.0 / TWO_60, pick(big < 1e-300, TWO_60, 1.0));
    let (small, big) = (small * k, big * k);
    let first = small <= TAN_PI_8 * big;
    let second = small <= 0.6875 * big;
    let num = pick(first, small, pick(second, 2.0 * small - big, small - big));
    let den = pick(first, big, pick(second, 2.0 * big + small, small + big));
    // (small = 0 keeps the origin's angle 0 or pi instead of 0/0)
    let z = pick(first && small == 0.0, 0.0, num / den);
    let c = usize::from(!first) + usize::from(!second);
    let w = z * z;
    // P(w) by Estrin's scheme: short chains instead of one of ten steps.
    let w2 = w * w;
    let w4 = w2 * w2;
    let p01 = -0.333_333_333_333_333_3 + 0.199_999_999_999_954_38 * w;
    let p23 = -0.142_857_142_846_491_8 + 0.111_111_110_138_613_9 * w;
    let p45 = -0.090_909_045_215_001_48 + 0.076_921_818_766_966_24 * w;
    let p67 = -0.066_644_929_550_813_26 + 0.058_579_884_306_572_266 * w;
    let p89 = -0.050_846_107_775_821_89 + 0.039_207_445_320_545_6 * w;
    let p = (p01 + p23 * w2) + (p45 + p67 * w2) * w4 + (p89 + -0.019_147_263_763_236_98 * w2) * (w4 * w4);
    let r = z + z * (w * p);
    // x = -0 counts as negative, as for f64::atan2
    let negative_x = x.is_sign_negative();
    let (hi, lo) = ATAN2_K[6 * usize::from(negative_x) + 3 * usize::from(swap) + c];
    let r = pick(negative_x == swap, r, -r);
    // y's sign, signed zero included (a NaN stays NaN)
    (hi + (lo + r)).copysign(y)
}

/// sin x and cos x of an angle up to 4 rad either way (a drive angle, wrapped or nearly so): x
/// reduced by the nearest multiple n pi/2 (fdlibm's Cody–Waite split of pi/2: its first 33 bits,
/// so that n pi/2's first part and x - n pi/2 are exact for |n| <= 3, and the rest), then
/// [`sin_cos`]'s kernels and the quadrant's swap of signs. The reduction's error is below 3e-26
/// before the reduced angle is rounded to a double (fdlibm keeps that rounding as a tail; here
/// it is dropped, up to 5.6e-17), so sin and cos are within 1.2e-16 of the C library's
/// (absolute: relative, they differ more where one of them is below 1e-10, a drive at a multiple
/// of pi/2 to 1e-10 rad); within pi/4 of 0 the kernels alone (no reduction, -0 keeps its sign);
/// above 4 rad, and for a NaN, the C library's. A third of the C library's instructions.
#[inline(always)]
#[must_use]
pub(crate) fn sin_cos_drive(x: Real) -> (Real, Real) {
    // fdlibm's pio2_1 (the first 33 bits of pi/2) and pio2_1t (pi/2 - pio2_1)
    const PIO2_1: Real = 1.570_796_326_734_125_6;
    const PIO2_1T: Real = 6.077_100_506_506_192e-11;
    if !(x.abs() <= 4.0) {
        return x.sin_cos();
    }
    if x.abs() <= core::f64::consts::FRAC_PI_4 {
        return sin_cos(x);
    }
    let n = (x * core::f64::consts::FRAC_2_PI).round();
    let r = (x - n * PIO2_1) - n * PIO2_1T;
    let (s, c) = sin_cos(r);
    // (n in -3..=3: its quadrant, n mod 4)
    match (n as i32).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// sin x and cos x of a small angle (a Newton step's turn of a passive angle): for |x| <= 2^-10
/// the Taylor series to x^5 and x^4 (the first terms left out, x^7/5040 and x^6/720, are at most
/// 1.2e-21 there: far under an ulp), elsewhere [`sin_cos`]. Within an ulp or two of the C
/// library's on the tests' points, in a third of the kernels' operations.
#[inline(always)]
#[must_use]
pub(crate) fn sin_cos_small(x: Real) -> (Real, Real) {
    if !(x.abs() <= 9.765_625e-4) {
        return sin_cos(x);
    }
    // (x and 1 where x^2 is below half an ulp of 1, -0 keeping its sign, as the kernels)
    if x.abs() < 7.450_580_596_923_828e-9 {
        return (x, 1.0);
    }
    let z = x * x;
    let sin = x + x * z * (-1.0 / 6.0 + z * (1.0 / 120.0));
    let cos = 1.0 + z * (-0.5 + z * (1.0 / 24.0));
    (sin, cos)
}

/// sin x and cos x: for |x| <= pi/4 (a platform's orientation, as a rule) the polynomials of
/// fdlibm's kernels (`k_sin.c`, `k_cos.c` of FreeBSD's libm, with no tail: x is exact), within an
/// ulp of the C library's on this crate's test points (`math::tests`); elsewhere, and for a NaN,
/// the C library's `sin_cos` itself. The feedback step's rotation of the platform points: about
/// a third of the C library's instructions (no range reduction, no call), and a shorter chain at
/// the head of the step. Inlined, it is the same operations on any processor (no FMA), so the
/// step's AVX path and its plain path keep the same bits.
#[inline(always)]
#[must_use]
pub(crate) fn sin_cos(x: Real) -> (Real, Real) {
    if !(x.abs() <= core::f64::consts::FRAC_PI_4) {
        return x.sin_cos();
    }
    // (fdlibm's coefficients, the same doubles: S1 = 0xBFC5555555555549, ..., C6 = 0xBDA8FAE9BE8838D4)
    const S1: Real = -0.166_666_666_666_666_32;
    const S2: Real = 0.008_333_333_333_322_49;
    const S3: Real = -0.000_198_412_698_298_579_5;
    const S4: Real = 2.755_731_370_707_006_8e-6;
    const S5: Real = -2.505_076_025_340_686_3e-8;
    const S6: Real = 1.589_690_995_211_55e-10;
    const C1: Real = 0.041_666_666_666_666_6;
    const C2: Real = -0.001_388_888_888_887_411;
    const C3: Real = 2.480_158_728_947_673e-5;
    const C4: Real = -2.755_731_435_139_066_3e-7;
    const C5: Real = 2.087_572_321_298_175e-9;
    const C6: Real = -1.135_964_755_778_819_5e-11;
    // (as the kernels: x itself and 1 where x^2 is below half an ulp of 1, -0 keeping its sign)
    if x.abs() < 7.450_580_596_923_828e-9 {
        return (x, 1.0);
    }
    let z = x * x;
    let w = z * z;
    // __kernel_sin(x, 0, 0): x + x^3 (S1 + z (S2 + ...))
    let r = (S2 + z * (S3 + z * S4)) + z * w * (S5 + z * S6);
    let v = z * x;
    let sin = x + v * (S1 + z * r);
    // __kernel_cos(x, 0): 1 - z/2 + z r, with 1 - z/2 split so that its rounding is kept
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one = 1.0 - hz;
    let cos = one + (((1.0 - one) - hz) + z * r);
    (sin, cos)
}

/// [`atan2`] of four vectors at once, lane for lane the same numbers (the same operations in the
/// same order), written one operation on all four lanes at a time so that the compiler packs
/// them into SIMD instructions: what the feedback estimator calls for four legs.
#[inline]
#[must_use]
pub(crate) fn atan2_4(y: [Real; 4], x: [Real; 4]) -> [Real; 4] {
    type L = [Real; 4];
    type M = [u64; 4];
    #[inline(always)]
    fn map(f: impl Fn(usize) -> Real) -> L {
        [f(0), f(1), f(2), f(3)]
    }
    #[inline(always)]
    fn mask(f: impl Fn(usize) -> bool) -> M {
        [0, 1, 2, 3].map(|j| u64::from(f(j)).wrapping_neg())
    }
    #[inline(always)]
    fn sel(m: &M, a: &L, b: &L) -> L {
        map(|j| Real::from_bits((a[j].to_bits() & m[j]) | (b[j].to_bits() & !m[j])))
    }
    let ax = map(|j| x[j].abs());
    let ay = map(|j| y[j].abs());
    let swap = mask(|j| ay[j] > ax[j]);
    let small = sel(&swap, &ax, &ay);
    let big = sel(&swap, &ay, &ax);
    let k = map(|j| pick(big[j] > 1e300, 1.0 / TWO_60, pick(big[j] < 1e-300, TWO_60, 1.0)));
    let small = map(|j| small[j] * k[j]);
    let big = map(|j| big[j] * k[j]);
    let first = mask(|j| small[j] <= TAN_PI_8 * big[j]);
    let second = mask(|j| small[j] <= 0.6875 * big[j]);
    let num =
        sel(&first, &small, &sel(&second, &map(|j| 2.0 * small[j] - big[j]), &map(|j| small[j] - big[j])));
    let den =
        sel(&first, &big, &sel(&second, &map(|j| 2.0 * big[j] + small[j]), &map(|j| small[j] + big[j])));
    let origin = mask(|j| first[j] != 0 && small[j] == 0.0);
    let z = sel(&origin, &[0.0; 4], &map(|j| num[j] / den[j]));
    let w = map(|j| z[j] * z[j]);
    let w2 = map(|j| w[j] * w[j]);
    let w4 = map(|j| w2[j] * w2[j]);
    let p01 = map(|j| -0.333_333_333_333_333_3 + 0.199_999_999_999_954_38 * w[j]);
    let p23 = map(|j| -0.142_857_142_846_491_8 + 0.111_111_110_138_613_9 * w[j]);
    let p45 = map(|j| -0.090_909_045_215_001_48 + 0.076_921_818_766_966_24 * w[j]);
    let p67 = map(|j| -0.066_644_929_550_813_26 + 0.058_579_884_306_572_266 * w[j]);
    let p89 = map(|j| -0.050_846_107_775_821_89 + 0.039_207_445_320_545_6 * w[j]);
    let p = map(|j| {
        (p01[j] + p23[j] * w2[j])
            + (p45[j] + p67[j] * w2[j]) * w4[j]
            + (p89[j] + -0.019_147_263_763_236_98 * w2[j]) * (w4[j] * w4[j])
    });
    let r = map(|j| z[j] + z[j] * (w[j] * p[j]));
    let negative_x = [0, 1, 2, 3].map(|j| x[j].is_sign_negative());
    let keep = mask(|j| negative_x[j] == (swap[j] != 0));
    let r = sel(&keep, &r, &map(|j| -r[j]));
    let index = [0, 1, 2, 3].map(|j| {
        6 * usize::from(negative_x[j])
            + 3 * usize::from(swap[j] != 0)
            + usize::from(first[j] == 0)
            + usize::from(second[j] == 0)
    });
    map(|j| {
        let (hi, lo) = ATAN2_K[index[j]];
        (hi + (lo + r[j])).copysign(y[j])
    })
}

/// AVX twins of the four-lane kernels, on x86_64 processors that have AVX (found at run time):
/// the same IEEE operations in the same order on the four lanes of one register, so the same
/// bits (the tests compare them). No fused multiply-add: it would round differently.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
pub(crate) mod simd {
    use super::{ATAN2_K, Real, TAN_PI_8, TWO_60};
    use core::arch::x86_64::*;

    /// Whether this processor has AVX (`std` caches the answer).
    #[inline]
    pub(crate) fn has_avx() -> bool {
        std::is_x86_feature_detected!("avx")
    }

    /// Four lanes into a register.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn load(a: &[Real; 4]) -> __m256d {
        _mm256_set_pd(a[3], a[2], a[1], a[0])
    }

    /// A register into four lanes.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn store(v: __m256d) -> [Real; 4] {
        let (lo, hi) = (_mm256_castpd256_pd128(v), _mm256_extractf128_pd::<1>(v));
        [
            _mm_cvtsd_f64(lo),
            _mm_cvtsd_f64(_mm_unpackhi_pd(lo, lo)),
            _mm_cvtsd_f64(hi),
            _mm_cvtsd_f64(_mm_unpackhi_pd(hi, hi)),
        ]
    }

    /// `m ? a : b` lane by lane (`m` all ones or all zeros).
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn sel(m: __m256d, a: __m256d, b: __m256d) -> __m256d {
        _mm256_blendv_pd(b, a, m)
    }

    /// [`super::atan2_4`] on AVX (what the tests compare; the feedback kernel calls [`atan2_v`]).
    #[cfg(test)]
    pub(crate) fn atan2_4(y: [Real; 4], x: [Real; 4]) -> [Real; 4] {
        // SAFETY: called only after `has_avx` said yes; the function only computes on registers.
        #[allow(unsafe_code)]
        unsafe {
            atan2_4_avx(y, x)
        }
    }

    #[cfg(test)]
    #[target_feature(enable = "avx")]
    fn atan2_4_avx(y: [Real; 4], x: [Real; 4]) -> [Real; 4] {
        store(atan2_v(load(&y), load(&x)))
    }

    /// [`super::atan2_4`] on registers.
    #[inline]
    #[target_feature(enable = "avx")]
    pub(crate) fn atan2_v(yv: __m256d, xv: __m256d) -> __m256d {
        let sign = _mm256_set1_pd(-0.0);
        let c = |v: Real| _mm256_set1_pd(v);
        let ax = _mm256_andnot_pd(sign, xv);
        let ay = _mm256_andnot_pd(sign, yv);
        let swap = _mm256_cmp_pd::<_CMP_GT_OQ>(ay, ax);
        let small = sel(swap, ax, ay);
        let big = sel(swap, ay, ax);
        let k = sel(
            _mm256_cmp_pd::<_CMP_GT_OQ>(big, c(1e300)),
            c(1.0 / TWO_60),
            sel(_mm256_cmp_pd::<_CMP_LT_OQ>(big, c(1e-300)), c(TWO_60), c(1.0)),
        );
        let (small, big) = (_mm256_mul_pd(small, k), _mm256_mul_pd(big, k));
        let first = _mm256_cmp_pd::<_CMP_LE_OQ>(small, _mm256_mul_pd(c(TAN_PI_8), big));
        let second = _mm256_cmp_pd::<_CMP_LE_OQ>(small, _mm256_mul_pd(c(0.6875), big));
        let num = sel(
            first,
            small,
            sel(second, _mm256_sub_pd(_mm256_mul_pd(c(2.0), small), big), _mm256_sub_pd(small, big)),
        );
        let den = sel(
            first,
            big,
            sel(second, _mm256_add_pd(_mm256_mul_pd(c(2.0), big), small), _mm256_add_pd(small, big)),
        );
        let origin = _mm256_and_pd(first, _mm256_cmp_pd::<_CMP_EQ_OQ>(small, _mm256_setzero_pd()));
        let z = sel(origin, _mm256_setzero_pd(), _mm256_div_pd(num, den));
        let w = _mm256_mul_pd(z, z);
        let w2 = _mm256_mul_pd(w, w);
        let w4 = _mm256_mul_pd(w2, w2);
        let pair = |a: Real, b: Real| _mm256_add_pd(c(a), _mm256_mul_pd(c(b), w));
        let p01 = pair(-0.333_333_333_333_333_3, 0.199_999_999_999_954_38);
        let p23 = pair(-0.142_857_142_846_491_8, 0.111_111_110_138_613_9);
        let p45 = pair(-0.090_909_045_215_001_48, 0.076_921_818_766_966_24);
        let p67 = pair(-0.066_644_929_550_813_26, 0.058_579_884_306_572_266);
        let p89 = pair(-0.050_846_107_775_821_89, 0.039_207_445_320_545_6);
        let p = _mm256_add_pd(
            _mm256_add_pd(
                _mm256_add_pd(p01, _mm256_mul_pd(p23, w2)),
                _mm256_mul_pd(_mm256_add_pd(p45, _mm256_mul_pd(p67, w2)), w4),
            ),
            _mm256_mul_pd(
                _mm256_add_pd(p89, _mm256_mul_pd(c(-0.019_147_263_763_236_98), w2)),
                _mm256_mul_pd(w4, w4),
            ),
        );
        let r = _mm256_add_pd(z, _mm256_mul_pd(z, _mm256_mul_pd(w, p)));
        // -r where x's sign and the swap differ: a flip of the sign bit, as `-r` is
        let flip = _mm256_xor_pd(_mm256_and_pd(xv, sign), _mm256_and_pd(swap, sign));
        let r = _mm256_xor_pd(r, flip);
        let (negative_x, swapped) = (_mm256_movemask_pd(xv), _mm256_movemask_pd(swap));
        let (not_first, not_second) = (!_mm256_movemask_pd(first), !_mm256_movemask_pd(second));
        let index = |j: i32| {
            let bit = |m: i32| ((m >> j) & 1) as usize;
            6 * bit(negative_x) + 3 * bit(swapped) + bit(not_first) + bit(not_second)
        };
        let (k0, k1, k2, k3) = (ATAN2_K[index(0)], ATAN2_K[index(1)], ATAN2_K[index(2)], ATAN2_K[index(3)]);
        let hi = _mm256_set_pd(k3.0, k2.0, k1.0, k0.0);
        let lo = _mm256_set_pd(k3.1, k2.1, k1.1, k0.1);
        let t = _mm256_add_pd(hi, _mm256_add_pd(lo, r));
        // y's sign on t's magnitude (copysign)
        _mm256_or_pd(_mm256_andnot_pd(sign, t), _mm256_and_pd(sign, yv))
    }
}

#[cfg(all(test, feature = "std"))]
mod tests {

    #[test]
    fn atan2_keeps_the_signs_of_zero_and_the_quadrant() {
        let (y, x) = (0.3, -0.7);
        assert!((atan2(y, x) - y.atan2(x)).abs() <= 4.0 * f64::EPSILON);
        assert_eq!(atan2(-0.0, -1.0), -core::f64::consts::PI);
        assert_eq!(atan2(0.0, -1.0), core::f64::consts::PI);
    }

    use super::*;

    /// Units in the last place between two floats of the same sign.
    fn ulps(a: Real, b: Real) -> u64 {
        if a == b {
            return 0;
        }
        assert_eq!(a.is_sign_negative(), b.is_sign_negative(), "{a} and {b}");
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Within two turns, wrap_angle's shortcut is the remainder's own number.
    #[test]
    fn wrap_angle_within_two_turns_is_the_remainders() {
        use core::f64::consts::{PI, TAU};
        let reference = |a: Real| {
            let r = a % TAU;
            if r > PI {
                r - TAU
            } else if r <= -PI {
                r + TAU
            } else {
                r
            }
        };
        let mut state = 9;
        let mut edges = vec![];
        for e in [PI, TAU, 2.0 * TAU, 3.0 * PI] {
            for v in [e, -e] {
                edges.extend([v, v.next_up(), v.next_down()]);
            }
        }
        let random = (0..1_000_000).map(|_| (lcg(&mut state) - 0.5) * 6.0 * TAU);
        for a in edges.into_iter().chain(random) {
            if !(a > -PI && a <= PI) {
                assert!(same_bits(wrap_angle(a), reference(a)), "{a:e}");
            }
        }
    }

    /// The drive angles' reduction: sin and cos within 1.2e-16 (absolute) of the C library's over
    /// |x| <= 4 (uniform points, points next to each multiple of pi/4, zeros), and the C library's
    /// own beyond.
    #[test]
    fn drive_angles_sin_cos_is_within_1e_16_of_the_c_librarys() {
        let mut state = 23;
        let mut worst: Real = 0.0;
        let mut check = |x: Real| {
            let ((s, c), (s0, c0)) = (sin_cos_drive(x), x.sin_cos());
            let d = (s - s0).abs().max((c - c0).abs());
            assert!(d <= 1.2e-16, "sin_cos_drive({x:e}) = ({s:e}, {c:e}), the C library's ({s0:e}, {c0:e})");
            worst = worst.max(d);
        };
        for _ in 0..1_000_000 {
            check((lcg(&mut state) * 2.0 - 1.0) * 4.0);
        }
        for k in -5..=5 {
            let m = k as Real * core::f64::consts::FRAC_PI_4;
            for _ in 0..2000 {
                let e = -(lcg(&mut state) * 60.0);
                check((m + (lcg(&mut state) - 0.5) * 2f64.powf(e)).clamp(-4.0, 4.0));
            }
        }
        for x in [0.0, -0.0, 4.0, -4.0, core::f64::consts::PI, -core::f64::consts::PI, 5e-324] {
            check(x);
        }
        for x in [4.0f64.next_up(), -5.0, 1e6, Real::INFINITY] {
            let ((s, c), (s0, c0)) = (sin_cos_drive(x), x.sin_cos());
            assert!(same_bits(s, s0) && same_bits(c, c0), "{x}");
        }
        assert!(sin_cos_drive(Real::NAN).0.is_nan());
        assert!(sin_cos_drive(-0.0).0.is_sign_negative() && sin_cos_drive(0.0).0.is_sign_positive());
        std::println!("sin_cos_drive: worst {worst:e}");
    }

    /// The small angles' series is within two ulps of the C library's sin and cos over
    /// |x| <= 2^-10 (every magnitude, both signs, zeros), and the kernels' beyond.
    #[test]
    fn small_angles_sin_cos_is_within_two_ulps_of_the_c_librarys() {
        let mut state = 11;
        let mut worst = 0;
        let mut check = |x: Real| {
            let ((s, c), (s0, c0)) = (sin_cos_small(x), x.sin_cos());
            let d = ulps(s, s0).max(ulps(c, c0));
            assert!(
                d <= 2,
                "sin_cos_small({x:e}) = ({s:e}, {c:e}), the C library's ({s0:e}, {c0:e}): {d} ulp"
            );
            worst = worst.max(d);
        };
        for _ in 0..1_000_000 {
            check((lcg(&mut state) * 2.0 - 1.0) * 9.765_625e-4);
        }
        for _ in 0..200_000 {
            let e = -(lcg(&mut state) * 1060.0);
            check((lcg(&mut state) - 0.5) * 2e-3 * 2f64.powf(e));
        }
        for x in [0.0, -0.0, 5e-324, 9.765_625e-4, -9.765_625e-4, 1e-3, 0.5, -2.0, 7.450_580_596_923_828e-9] {
            check(x);
        }
        assert!(sin_cos_small(-0.0).0.is_sign_negative());
        std::println!("sin_cos_small: worst {worst} ulp");
    }

    /// The polynomials are within an ulp of the C library's sin and cos over |x| <= pi/4 (from
    /// the subnormals to the edge, both signs, zeros), and outside it are the C library's.
    #[test]
    fn sin_cos_is_within_an_ulp_of_the_c_librarys() {
        use core::f64::consts::FRAC_PI_4;
        let mut state = 5;
        let (mut worst, mut differ, mut total) = (0, 0, 0);
        let mut check = |x: Real| {
            let ((s, c), (s0, c0)) = (sin_cos(x), x.sin_cos());
            let d = ulps(s, s0).max(ulps(c, c0));
            assert!(d <= 1, "sin_cos({x:e}) = ({s:e}, {c:e}), the C library's ({s0:e}, {c0:e}): {d} ulp");
            worst = worst.max(d);
            differ += usize::from(d > 0);
            total += 1;
        };
        for _ in 0..1_000_000 {
            check((lcg(&mut state) * 2.0 - 1.0) * FRAC_PI_4);
        }
        for _ in 0..200_000 {
            // every magnitude down to the subnormals
            let e = -(lcg(&mut state) * 1070.0);
            check(((lcg(&mut state) - 0.5) * 2.0 * FRAC_PI_4 * 2f64.powf(e)).clamp(-FRAC_PI_4, FRAC_PI_4));
        }
        for x in [0.0, -0.0, 5e-324, -5e-324, 1e-300, FRAC_PI_4, -FRAC_PI_4, 0.5, 0.785] {
            check(x);
        }
        assert!(sin_cos(-0.0).0.is_sign_negative() && sin_cos(0.0).0.is_sign_positive());
        // outside, the C library's own
        for x in [
            FRAC_PI_4.next_up(),
            -FRAC_PI_4.next_up(),
            1.0,
            -3.0,
            1e6,
            1e300,
            Real::INFINITY,
            Real::NEG_INFINITY,
        ] {
            let ((s, c), (s0, c0)) = (sin_cos(x), x.sin_cos());
            assert!(same_bits(s, s0) && same_bits(c, c0), "{x}");
        }
        let (s, c) = sin_cos(Real::NAN);
        assert!(s.is_nan() && c.is_nan());
        std::println!("sin_cos: {differ} of {total} differ from the C library's by an ulp (worst {worst})");
    }

    /// A small deterministic generator (the library has no `rand` without `std`).
    // Long on purpose: the argument classes one after another (every direction and length, the
    // octant boundaries, signed zeros, near overflow, subnormals, the specials, the four-lane
    // versions), each checked against the C library.
    #[test]
    fn atan2_is_within_an_ulp_of_the_c_librarys() {
        let mut state = 7;
        let (mut worst, mut differ, mut total) = (0, 0, 0);
        let mut check = |y: Real, x: Real| {
            let (a, b) = (atan2(y, x), y.atan2(x));
            let d = ulps(a, b);
            assert!(d <= 1, "atan2({y:e}, {x:e}) = {a:e}, the C library's {b:e}: {d} ulp");
            worst = worst.max(d);
            differ += usize::from(d > 0);
            total += 1;
        };
        for _ in 0..1_000_000 {
            // every direction at lengths from 1e-6 to 1e6, and the octant boundaries closely
            let t = (lcg(&mut state) * 2.0 - 1.0) * core::f64::consts::PI;
            let r = 10f64.powf(lcg(&mut state) * 12.0 - 6.0);
            check(r * t.sin(), r * t.cos());
            let k = (lcg(&mut state) * 8.0).floor() * core::f64::consts::FRAC_PI_8;
            let t = k + (lcg(&mut state) - 0.5) * 1e-9;
            check(t.sin(), t.cos());
        }
        for (y, x) in
            [(0.0, 1.0), (-0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (1.0, 0.0), (1.0, -0.0), (-1.0, 0.0)]
        {
            check(y, x);
        }
        // near overflow and in the subnormals (a reviewer's cases: 2 big overflowed, and
        // TAN_PI_8 big rounded, before both were scaled)
        for (y, x) in [
            (1e308, 1.5e308),
            (6e307, 1e308),
            (1.7e308, 1.6e308),
            (-1.7e308, -1.6e308),
            (5e-324, 1e-323),
            (-3e-322, 2e-322),
        ] {
            check(y, x);
        }
        for _ in 0..200_000 {
            let t = (lcg(&mut state) * 2.0 - 1.0) * core::f64::consts::PI;
            for r in [1.7e308 * lcg(&mut state), 1e-310 * lcg(&mut state)] {
                let (y, x) = (r * t.sin(), r * t.cos());
                if x != 0.0 || y != 0.0 {
                    check(y, x);
                }
            }
        }
        for (y, x) in [(0.0, 0.0), (-0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (1e-300, 1e300), (1e300, -1e-300)]
        {
            assert_eq!(atan2(y, x).to_bits(), y.atan2(x).to_bits(), "atan2({y:e}, {x:e})");
        }
        assert!(
            atan2(Real::NAN, 1.0).is_nan()
                && atan2(1.0, Real::NAN).is_nan()
                && atan2(0.0, Real::NAN).is_nan()
        );
        assert_eq!(atan2(1.0, Real::INFINITY), 0.0);
        assert_eq!(atan2(1.0, Real::NEG_INFINITY), core::f64::consts::PI);
        assert_eq!(atan2(-Real::INFINITY, 1.0), -core::f64::consts::FRAC_PI_2);
        // the four-lane versions (plain, and AVX where the processor has it) give the same bits
        // lane for lane, over every octant and magnitude and at the special values
        type Four = fn([Real; 4], [Real; 4]) -> [Real; 4];
        let fours: Vec<(&str, Four)> = {
            let mut v: Vec<(&str, Four)> = vec![("lanes", atan2_4)];
            #[cfg(target_arch = "x86_64")]
            if simd::has_avx() {
                v.push(("avx", simd::atan2_4));
            }
            v
        };
        let same_as_scalar = |y: [Real; 4], x: [Real; 4]| {
            for (name, f) in &fours {
                let four = f(y, x);
                for j in 0..4 {
                    let scalar = atan2(y[j], x[j]);
                    assert_eq!(
                        four[j].to_bits(),
                        scalar.to_bits(),
                        "{name} lane {j}: atan2({}, {})",
                        y[j],
                        x[j]
                    );
                }
            }
        };
        let scales = [1.0, 1e-310, 1e-290, 1e-150, 1e150, 1e299, 1e306, Real::MAX / 2.0];
        let mut state = 3;
        for n in 0..100_000 {
            let mut y = [0.0; 4];
            let mut x = [0.0; 4];
            for j in 0..4 {
                let t = (lcg(&mut state) * 2.0 - 1.0) * core::f64::consts::PI;
                let scale = scales[(n + j) % scales.len()];
                (y[j], x[j]) = (t.sin() * scale, t.cos() * scale);
            }
            same_as_scalar(y, x);
        }
        let inf = Real::INFINITY;
        let special = [0.0, -0.0, 1.0, -1.0, inf, -inf, Real::NAN, 5e-324, -5e-324, Real::MAX];
        for (a, b, c, d) in (0..special.len().pow(4)).map(|i| {
            let m = special.len();
            (i % m, i / m % m, i / m / m % m, i / m / m / m)
        }) {
            let (y, x) = (
                [special[a], special[b], special[c], special[d]],
                [special[d], special[c], special[a], special[b]],
            );
            same_as_scalar(y, x);
        }
        let special = ([0.0, -0.0, 1.0, Real::NAN], [-0.0, -1.0, -0.0, 1.0]);
        let four = atan2_4(special.0, special.1);
        for (j, a) in four.iter().take(3).enumerate() {
            assert_eq!(a.to_bits(), special.0[j].atan2(special.1[j]).to_bits());
        }
        assert!(four[3].is_nan());
        std::println!("atan2: worst {worst} ulp from the C library's, {differ} of {total} differ");
    }
}
