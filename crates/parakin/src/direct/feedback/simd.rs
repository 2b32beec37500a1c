//! The feedback step of eq. (35) on AVX registers for n > 3: `kinematics::pinv::pinv_apply_closed` with the
//! drive angle q1_i(x) = atan2 of the proximal arm and the bracket of [`Drives`], fused so that
//! the legs' values stay in registers from the pose to the normal equations. The same operations
//! in the same order as `direct::feedback`'s plain path (`kinematics::pinv::pinv_apply_closed`,
//! [`crate::math::atan2_4`] and its `drive_rate`), so the same bits and statuses; the residuals
//! e_i are written to `residual`.
//!
//! A kernel: one function holds the fused step so that the legs' values stay in registers (it is
//! long for that reason). It indexes arrays of P lanes by p < P and the drives' slices by a leg
//! below n, lengths the estimator checked on entry (`Status::Dimension`), so `direct`'s
//! indexing lint is lifted here (the kernel lived in `kinematics`, without it, until it moved
//! beside the estimator it serves).
#![allow(clippy::indexing_slicing)]

use super::Drives;
use crate::kinematics::pinv::{LANES, LegChunk, LegConstants, Normal3, PinvError};
use crate::math::simd::{atan2_v, load, store};
use crate::math::{Pose, Real, Vector3, wrap_angle};
use core::arch::x86_64::*;

/// [`simd`](self)'s step, or `None` on a processor without AVX.
#[inline]
pub(crate) fn feedback_closed(
    legs: &LegConstants,
    x: &Pose,
    drives: &Drives<'_>,
    residual: &mut [Real],
) -> Option<Result<Vector3<Real>, PinvError>> {
    if !crate::math::simd::has_avx() {
        return None;
    }
    // SAFETY: AVX was just found on this processor; the function only computes on
    // registers and reads and writes through safe references.
    #[allow(unsafe_code)]
    let [step] = unsafe { feedback_avx::<1>(legs, [x], [drives], [residual]) }?;
    Some(step)
}

/// [`feedback_closed`] for two estimators of the same robot at once: the two poses' steps
/// interleaved instruction by instruction, so that one's chain of dependent operations
/// (rotation, elbow root, `atan2`, solve) fills the other's waits. Each pose gets the bits
/// and residuals of its own [`feedback_closed`]. `None` on a processor without AVX, and
/// where a leg of either pose is out of its reach or singular (then step them one at a
/// time: the residuals this call wrote are the ones those steps write again).
#[inline]
pub(crate) fn feedback_closed_two(
    legs: &LegConstants,
    x: [&Pose; 2],
    drives: [&Drives<'_>; 2],
    residual: [&mut [Real]; 2],
) -> Option<[Result<Vector3<Real>, PinvError>; 2]> {
    if !crate::math::simd::has_avx() {
        return None;
    }
    // SAFETY: as in `feedback_closed`.
    #[allow(unsafe_code)]
    unsafe {
        feedback_avx::<2>(legs, x, drives, residual)
    }
}

/// Lanes `first..first + 4` of `v`, 0 past its end.
#[inline(always)]
fn lanes(v: &[Real], first: usize) -> [Real; LANES] {
    match v.get(first..first + LANES).and_then(|l| <[Real; LANES]>::try_from(l).ok()) {
        Some(l) => l,
        None => core::array::from_fn(|j| v.get(first + j).copied().unwrap_or(0.0)),
    }
}

/// `f` of each pose.
#[inline(always)]
fn each<const P: usize>(f: impl FnMut(usize) -> __m256d) -> [__m256d; P] {
    core::array::from_fn(f)
}

/// The kernel for `P` poses (1 or 2), each statement written for every pose in turn. `None`
/// only for `P > 1`, where a pose fails a leg's check (see [`feedback_closed_two`]).
#[target_feature(enable = "avx")]
fn feedback_avx<const P: usize>(
    legs: &LegConstants,
    x: [&Pose; P],
    drives: [&Drives<'_>; P],
    mut residual: [&mut [Real]; P],
) -> Option<[Result<Vector3<Real>, PinvError>; P]> {
    // (a loop, not `from_fn`: the call was left out of line)
    let mut sc = [(0.0, 0.0); P];
    for (sc, x) in sc.iter_mut().zip(x) {
        *sc = crate::math::sin_cos(x.z);
    }
    let sv = each::<P>(|p| _mm256_set1_pd(sc[p].0));
    let cv = each::<P>(|p| _mm256_set1_pd(sc[p].1));
    let xv = each::<P>(|p| _mm256_set1_pd(x[p].x));
    let yv = each::<P>(|p| _mm256_set1_pd(x[p].y));
    let zero = _mm256_setzero_pd();
    let sign = _mm256_set1_pd(-0.0);
    let pi = _mm256_set1_pd(core::f64::consts::PI);
    let mut acc = [[zero; 9]; P];
    for (number, ch) in legs.chunks.iter().enumerate() {
        let first = number * LANES;
        let LegChunk { ax, ay, bx, by, k, outer, inner, reach_max, reach_min, reach_zero, singular, .. } = ch;
        let (bx, by) = (load(bx), load(by));
        let wx = each::<P>(|p| _mm256_sub_pd(_mm256_mul_pd(cv[p], bx), _mm256_mul_pd(sv[p], by)));
        let wy = each::<P>(|p| _mm256_add_pd(_mm256_mul_pd(sv[p], bx), _mm256_mul_pd(cv[p], by)));
        let dx = each::<P>(|p| _mm256_sub_pd(_mm256_add_pd(xv[p], wx[p]), load(ax)));
        let dy = each::<P>(|p| _mm256_sub_pd(_mm256_add_pd(yv[p], wy[p]), load(ay)));
        let rho = each::<P>(|p| _mm256_add_pd(_mm256_mul_pd(dx[p], dx[p]), _mm256_mul_pd(dy[p], dy[p])));
        let heron = each::<P>(|p| {
            let product =
                _mm256_mul_pd(_mm256_sub_pd(load(outer), rho[p]), _mm256_sub_pd(rho[p], load(inner)));
            // (max returns its second operand, 0, for a NaN product, as f64::max does)
            _mm256_max_pd(product, zero)
        });
        let live_lanes = (1 << ch.count) - 1;
        for p in 0..P {
            let reaches = _mm256_and_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_LE_OQ>(rho[p], load(reach_max)),
                    _mm256_cmp_pd::<_CMP_GE_OQ>(rho[p], load(reach_min)),
                ),
                _mm256_cmp_pd::<_CMP_GT_OQ>(rho[p], load(reach_zero)),
            );
            let singular_leg = _mm256_cmp_pd::<_CMP_LE_OQ>(heron[p], load(singular));
            if (!_mm256_movemask_pd(reaches) | _mm256_movemask_pd(singular_leg)) & live_lanes != 0 {
                if P > 1 {
                    return None;
                }
                // the plain kernel's verdict, leg by leg in order
                let (rho, heron) = (store(rho[p]), store(heron[p]));
                for j in 0..ch.count {
                    if !(rho[j] <= reach_max[j] && rho[j] >= reach_min[j] && rho[j] > reach_zero[j]) {
                        return Some(core::array::from_fn(|_| {
                            Err(PinvError::Unreachable { leg: first + j + 1 })
                        }));
                    }
                    if heron[j] <= singular[j] {
                        return Some(core::array::from_fn(|_| Err(PinvError::Singular)));
                    }
                }
            }
        }
        let root = each::<P>(|p| _mm256_mul_pd(load(&ch.sign), _mm256_sqrt_pd(heron[p])));
        let plus = each::<P>(|p| _mm256_add_pd(rho[p], load(k)));
        let px = each::<P>(|p| _mm256_sub_pd(_mm256_mul_pd(dx[p], plus[p]), _mm256_mul_pd(dy[p], root[p])));
        let py = each::<P>(|p| _mm256_add_pd(_mm256_mul_pd(dy[p], plus[p]), _mm256_mul_pd(dx[p], root[p])));
        let q = each::<P>(|p| atan2_v(py[p], px[p]));
        // the bracket of eq. (35): e = wrap(q1M - lead q1M' - q), v = q1M' + k e Ts/dt
        let d = each::<P>(|p| load(&lanes(drives[p].dq, first)));
        let e = each::<P>(|p| {
            let lead = _mm256_mul_pd(_mm256_set1_pd(drives[p].lead), d[p]);
            let e = _mm256_sub_pd(_mm256_sub_pd(load(&lanes(drives[p].q_m, first)), lead), q[p]);
            let inside = _mm256_and_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(e, _mm256_xor_pd(pi, sign)),
                _mm256_cmp_pd::<_CMP_LE_OQ>(e, pi),
            );
            if _mm256_movemask_pd(inside) == 0b1111 { e } else { load(&store(e).map(wrap_angle)) }
        });
        for (p, residual) in residual.iter_mut().enumerate() {
            let e = store(e[p]);
            match residual.get_mut(first..first + LANES) {
                Some(r) => r.copy_from_slice(&e),
                None => {
                    for (r, e) in residual.iter_mut().skip(first).zip(e) {
                        *r = e;
                    }
                }
            }
        }
        let v = each::<P>(|p| {
            let gain = load(&lanes(drives[p].k, first));
            _mm256_add_pd(d[p], _mm256_mul_pd(_mm256_mul_pd(gain, e[p]), _mm256_set1_pd(drives[p].scale)))
        });
        for p in 0..P {
            let minus = _mm256_sub_pd(rho[p], load(k));
            let ux = _mm256_add_pd(_mm256_mul_pd(dx[p], minus), _mm256_mul_pd(dy[p], root[p]));
            let uy = _mm256_sub_pd(_mm256_mul_pd(dy[p], minus), _mm256_mul_pd(dx[p], root[p]));
            let uz = _mm256_sub_pd(_mm256_mul_pd(wx[p], uy), _mm256_mul_pd(wy[p], ux));
            let g = _mm256_div_pd(load(&ch.live), _mm256_mul_pd(_mm256_mul_pd(rho[p], rho[p]), heron[p]));
            let (gx, gy, gz) = (_mm256_mul_pd(ux, g), _mm256_mul_pd(uy, g), _mm256_mul_pd(uz, g));
            let b =
                _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_xor_pd(root[p], sign), rho[p]), g), v[p]);
            let terms = [
                _mm256_mul_pd(gx, ux),
                _mm256_mul_pd(gx, uy),
                _mm256_mul_pd(gx, uz),
                _mm256_mul_pd(gy, uy),
                _mm256_mul_pd(gy, uz),
                _mm256_mul_pd(gz, uz),
                _mm256_mul_pd(ux, b),
                _mm256_mul_pd(uy, b),
                _mm256_mul_pd(uz, b),
            ];
            for (a, t) in acc[p].iter_mut().zip(terms) {
                *a = _mm256_add_pd(*a, t);
            }
        }
    }
    Some(core::array::from_fn(|p| {
        let sums = sum9(&acc[p]);
        let mut normal = Normal3::new();
        normal.s[(0, 0)] = sums[0];
        normal.s[(0, 1)] = sums[1];
        normal.s[(0, 2)] = sums[2];
        normal.s[(1, 1)] = sums[3];
        normal.s[(1, 2)] = sums[4];
        normal.s[(2, 2)] = sums[5];
        normal.r = Vector3::new(sums[6], sums[7], sums[8]);
        normal.solve_ldl().ok_or(PinvError::Singular)
    }))
}

/// Each register's lanes summed as the plain kernel sums them, (l0 + l1) + (l2 + l3):
/// `vhaddpd` gives the inner pairs of two registers, and the halves of two such are added.
#[inline]
#[target_feature(enable = "avx")]
fn sum9(acc: &[__m256d; 9]) -> [Real; 9] {
    let four = |a: __m256d, b: __m256d, c: __m256d, d: __m256d| {
        // [a01, b01, a23, b23] and [c01, d01, c23, d23]
        let (ab, cd) = (_mm256_hadd_pd(a, b), _mm256_hadd_pd(c, d));
        let low = _mm256_permute2f128_pd::<0x20>(ab, cd);
        let high = _mm256_permute2f128_pd::<0x31>(ab, cd);
        store(_mm256_add_pd(low, high))
    };
    let [s0, s1, s2, s3] = four(acc[0], acc[1], acc[2], acc[3]);
    let [s4, s5, s6, s7] = four(acc[4], acc[5], acc[6], acc[7]);
    let l = store(acc[8]);
    [s0, s1, s2, s3, s4, s5, s6, s7, (l[0] + l[1]) + (l[2] + l[3])]
}
