//! Singularity measures at a pose.
//!
//! What they mean for a user:
//! - [`Conditioning::condition_number`]: sigma_max / sigma_min of J1 with its rotation column divided
//!   by the platform radius L = max |b_i| (so that a rotation rate omega counts as the speed L omega
//!   of the platform joints). 1 is ideal; it grows without bound towards a parallel (type II)
//!   singularity, where the platform gains a motion that the drives no longer see or resist, and it
//!   is infinite at a serial singularity. It is the worst-case amplification of a relative drive
//!   error into a relative pose error. Values above a few hundred mean poorly determined poses.
//! - [`Conditioning::sigma_min`]: the smallest singular value of the scaled J1 \[rad/m\]: a platform
//!   motion of 1 mm (or L x 1 mrad) moves the drives by at least sigma_min mrad. Its inverse bounds
//!   how far the platform can move for one radian of drive error.
//! - [`Conditioning::leg_sine`]: per leg |sin(phi_i - q_i)|, the sine of the angle between its two
//!   arms: 0 when they are aligned (stretched or folded, the serial singularity of that leg: the
//!   drive then loses control of the elbow's motion along the arm), 1 at right angles.

use crate::error::InputError;
#[allow(unused_imports)]
use crate::prelude::*;
use nalgebra::Matrix3;

use super::jacobian::row_parts_at;
use crate::error::{Error, Result};
use crate::math::{Pose, Real, Vector2};
use crate::model::Robot;

/// Singularity measures at one pose (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Conditioning {
    /// Condition number of J1 with the rotation column scaled by the platform radius \[-\];
    /// `f64::INFINITY` at a singularity.
    pub condition_number: Real,
    /// Smallest singular value of the scaled J1 \[rad/m\].
    pub sigma_min: Real,
    /// Largest singular value of the scaled J1 \[rad/m\] (infinite at a serial singularity).
    pub sigma_max: Real,
    /// Per leg, |sin| of the angle between the proximal and distal arms \[-\].
    pub leg_sine: Vec<Real>,
}

/// The singularity measures at `pose`. An unreachable pose is an error.
pub fn conditioning(robot: &Robot, pose: &Pose) -> Result<Conditioning> {
    let mut leg_sine = Vec::with_capacity(robot.n_legs());
    let (condition_number, sigma_min, sigma_max) = measures(robot, pose, |s| leg_sine.push(s))?;
    Ok(Conditioning { condition_number, sigma_min, sigma_max, leg_sine })
}

/// [`Conditioning::condition_number`] alone, allocating nothing (a per-sample column of a log).
pub fn condition_number(robot: &Robot, pose: &Pose) -> Result<Real> {
    Ok(measures(robot, pose, |_| {})?.0)
}

/// [`condition_number`] at each of `poses`, into `out` (emptied first): the same numbers, bit
/// for bit, at about two thirds of the cost. Two poses' eigenvalue iterations run interleaved
/// (nalgebra's QR iteration, ported a sweep at a time): one sweep waits on its square roots and
/// divisions, and the processor works on the other pose's meanwhile (the `condition` column of
/// a long log).
pub fn condition_numbers(robot: &Robot, poses: &[Pose], out: &mut Vec<Result<Real>>) {
    out.clear();
    let condition = |a: Result<Option<Matrix3<Real>>>, eig: Option<nalgebra::Vector3<Real>>| {
        a.map(|a| match (a, eig) {
            (Some(_), Some(e)) => from_eigenvalue_list(&e).0,
            (Some(a), None) => from_eigenvalues(&a).0,
            (None, _) => Real::INFINITY,
        })
    };
    let mut pairs = poses.chunks_exact(2);
    for pair in &mut pairs {
        let a = normal_matrix(robot, &pair[0], |_| {});
        let b = normal_matrix(robot, &pair[1], |_| {});
        let (ea, eb) = match (&a, &b) {
            (Ok(Some(ma)), Ok(Some(mb))) => SymmetricQr::eigenvalues_of_two(ma, mb),
            _ => (None, None),
        };
        out.push(condition(a, ea));
        out.push(condition(b, eb));
    }
    for pose in pairs.remainder() {
        out.push(condition_number(robot, pose));
    }
}

/// Whether the condition number at `pose` is at most `max` (a workspace map's test, 72 times a
/// grid point), deciding from bounds on the eigenvalues of A = J^T J where they settle it and
/// from the eigenvalues otherwise, so the answer is [`condition_number`]'s. With tr = trace(A)
/// and det = det(A): lambda_max <= tr and lambda_min >= det / (lambda_1 lambda_2) >= 4 det / tr^2
/// give cond^2 <= tr^3 / (4 det); lambda_max >= tr / 3 and lambda_min <= det^(1/3) give
/// cond^2 >= tr / (3 det^(1/3)). A relative margin of 1e-9 keeps the rounding of tr and det (and
/// of the eigenvalues) off the decision.
pub fn condition_at_most(robot: &Robot, pose: &Pose, max: Real) -> Result<bool> {
    Ok(normal_at_most(normal_matrix(robot, pose, |_| {})?, max))
}

/// [`condition_at_most`] at the position `e` and the orientation of cosine `c` and sine `s`
/// (a caller that tries many positions at the same orientations computes each sine once).
pub(crate) fn condition_at_most_at(
    robot: &Robot,
    e: &Vector2<Real>,
    c: Real,
    s: Real,
    max: Real,
) -> Result<bool> {
    Ok(normal_at_most(normal_matrix_at(robot, e, c, s, |_| {})?, max))
}

/// [`condition_at_most`]'s decision from A = J^T J (`None` at a leg's serial singularity).
fn normal_at_most(a: Option<Matrix3<Real>>, max: Real) -> bool {
    let Some(a) = a else { return Real::INFINITY <= max };
    let (tr, det) = (a.trace(), a.determinant());
    let max2 = max * max;
    if det > 0.0 && tr > 0.0 {
        if tr * tr * tr / (4.0 * det) <= max2 * (1.0 - 1e-9) {
            return true;
        }
        if tr / (3.0 * det.cbrt()) >= max2 * (1.0 + 1e-9) {
            return false;
        }
    }
    from_eigenvalues(&a).0 <= max
}

/// The condition number, sigma_min and sigma_max at `pose`; each leg's sine goes to `sine`.
fn measures(robot: &Robot, pose: &Pose, sine_of: impl FnMut(Real)) -> Result<(Real, Real, Real)> {
    Ok(match normal_matrix(robot, pose, sine_of)? {
        Some(a) => from_eigenvalues(&a),
        None => (Real::INFINITY, 0.0, Real::INFINITY),
    })
}

/// A = J^T J of the scaled J1 at `pose`, or `None` at a leg's serial singularity; each leg's sine
/// goes to `sine_of`.
fn normal_matrix(robot: &Robot, pose: &Pose, sine_of: impl FnMut(Real)) -> Result<Option<Matrix3<Real>>> {
    if !pose.iter().all(|v| v.is_finite()) {
        return Err(Error::Input(InputError::NonFiniteInput { what: "pose" }));
    }
    let (s, c) = pose.z.sin_cos();
    normal_matrix_at(robot, &pose.xy(), c, s, sine_of)
}

/// [`normal_matrix`] at the position `e` and the orientation's cosine `c` and sine `s`.
fn normal_matrix_at(
    robot: &Robot,
    e: &Vector2<Real>,
    c: Real,
    s: Real,
    mut sine_of: impl FnMut(Real),
) -> Result<Option<Matrix3<Real>>> {
    let l = robot.characteristic_length();
    let mut jtj = Matrix3::zeros();
    let mut serial = false;
    // the legs' points as `leg_ik` finds them, without its angles (two atan2 a leg)
    for (i, leg) in robot.legs().iter().enumerate() {
        let (w, cj, b) = leg.elbow_point(i, e, c, s)?;
        let (mut n, den) = row_parts_at(leg, &w, &cj, &b);
        let sine = (den / (leg.proximal * leg.distal)).abs().min(1.0);
        sine_of(sine);
        if sine <= super::jacobian::SERIAL_EPS {
            serial = true;
            continue;
        }
        n.z /= l;
        let row = n / den;
        jtj += row * row.transpose();
    }
    Ok((!serial).then_some(jtj))
}

/// The condition number, sigma_min and sigma_max from A = J^T J: nalgebra's symmetric QR
/// iteration without the eigenvectors (the same eigenvalues, bit for bit, as the full
/// decomposition, at a fraction of its cost: the `condition` column of every estimate pays it).
fn from_eigenvalues(a: &Matrix3<Real>) -> (Real, Real, Real) {
    from_eigenvalue_list(&a.symmetric_eigenvalues())
}

/// [`from_eigenvalues`] from the eigenvalues of A.
fn from_eigenvalue_list(eig: &nalgebra::Vector3<Real>) -> (Real, Real, Real) {
    let max = eig.max().max(0.0).sqrt();
    let min = eig.min().max(0.0).sqrt();
    let condition_number = if min > max * 1e-15 { max / min } else { Real::INFINITY };
    (condition_number, min, max)
}

/// nalgebra's symmetric QR iteration (`SymmetricEigen::do_decompose` without the eigenvectors,
/// nalgebra 0.34) for a 3x3 matrix, one sweep at a time so that two matrices can be iterated
/// together: the same operations in the same order from nalgebra's own pieces (the Householder
/// tridiagonalisation, the Wilkinson shift, the Givens rotations, the 2x2 eigenvalues), so the
/// same eigenvalues bit for bit, which a test holds against `symmetric_eigenvalues`.
struct SymmetricQr {
    diag: nalgebra::Vector3<Real>,
    off_diag: nalgebra::Vector2<Real>,
    start: usize,
    end: usize,
    scale: Real,
    /// A 2x2 block without real eigenvalues (impossible for a symmetric one): nalgebra's own
    /// routine then decides.
    failed: bool,
}

impl SymmetricQr {
    const EPS: Real = Real::EPSILON;

    fn new(a: &Matrix3<Real>) -> Self {
        let mut m = *a;
        let scale = m.camax();
        if scale != 0.0 {
            m.unscale_mut(scale);
        }
        let (diag, mut off_diag) = nalgebra::linalg::SymmetricTridiagonal::new(m).unpack_tridiagonal();
        let (start, end) = Self::delimit(&diag, &mut off_diag, 2);
        Self { diag, off_diag, start, end, scale, failed: false }
    }

    fn done(&self) -> bool {
        self.end == self.start || self.failed
    }

    /// `delimit_subproblem`: the unreduced block that ends at or before `end`.
    fn delimit(
        diag: &nalgebra::Vector3<Real>,
        off: &mut nalgebra::Vector2<Real>,
        end: usize,
    ) -> (usize, usize) {
        let mut n = end;
        while n > 0 {
            let m = n - 1;
            if off[m].abs() > Self::EPS * (diag[n].abs() + diag[m].abs()) {
                break;
            }
            n -= 1;
        }
        if n == 0 {
            return (0, 0);
        }
        let mut new_start = n - 1;
        while new_start > 0 {
            let m = new_start - 1;
            if off[m] == 0.0 || off[m].abs() <= Self::EPS * (diag[new_start].abs() + diag[m].abs()) {
                off[m] = 0.0;
                break;
            }
            new_start -= 1;
        }
        (new_start, n)
    }

    /// One pass of `do_decompose`'s loop: a shifted QR sweep over a 3x3 block, or the 2x2 block's
    /// eigenvalues, then the block re-delimited.
    fn sweep(&mut self) {
        use nalgebra::linalg::givens::GivensRotation;
        let (diag, off) = (&mut self.diag, &mut self.off_diag);
        let (start, mut end) = (self.start, self.end);
        if end - start + 1 > 2 {
            let (m, n) = (end - 1, end);
            let shift = nalgebra::linalg::wilkinson_shift(diag[m], diag[n], off[m]);
            let mut v = nalgebra::Vector2::new(diag[start] - shift, off[start]);
            for i in start..n {
                let j = i + 1;
                let Some((rot, norm)) = GivensRotation::cancel_y(&v) else { break };
                if i > start {
                    off[i - 1] = norm;
                }
                let (mii, mjj, mij) = (diag[i], diag[j], off[i]);
                let (cc, ss, cs) = (rot.c() * rot.c(), rot.s() * rot.s(), rot.c() * rot.s());
                let b = cs * 2.0 * mij;
                diag[i] = (cc * mii + ss * mjj) - b;
                diag[j] = (ss * mii + cc * mjj) + b;
                off[i] = cs * (mii - mjj) + mij * (cc - ss);
                if i != n - 1 {
                    v.x = off[i];
                    v.y = -rot.s() * off[i + 1];
                    off[i + 1] *= rot.c();
                }
            }
            if off[m].abs() <= Self::EPS * (diag[m].abs() + diag[n].abs()) {
                end -= 1;
            }
        } else {
            let block = nalgebra::Matrix2::new(diag[start], off[start], off[start], diag[start + 1]);
            let Some(values) = block.eigenvalues() else {
                self.failed = true;
                return;
            };
            diag[start] = values[0];
            diag[start + 1] = values[1];
            end -= 1;
        }
        (self.start, self.end) = Self::delimit(diag, off, end);
    }

    fn eigenvalues(&self) -> Option<nalgebra::Vector3<Real>> {
        (!self.failed).then(|| self.diag * self.scale)
    }

    /// The eigenvalues of `a` and of `b`, their sweeps interleaved.
    fn eigenvalues_of_two(
        a: &Matrix3<Real>,
        b: &Matrix3<Real>,
    ) -> (Option<nalgebra::Vector3<Real>>, Option<nalgebra::Vector3<Real>>) {
        let (mut p, mut q) = (Self::new(a), Self::new(b));
        loop {
            let (p_done, q_done) = (p.done(), q.done());
            if p_done && q_done {
                return (p.eigenvalues(), q.eigenvalues());
            }
            if !p_done {
                p.sweep();
            }
            if !q_done {
                q.sweep();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SymmetricEigen;

    /// The eigenvalues without the eigenvectors are the full decomposition's, bit for bit (the
    /// QR iteration does not depend on whether the rotations are accumulated), for the matrices
    /// of [`symmetric_cases`]: the condition numbers printed before this change are printed still.
    #[test]
    fn the_eigenvalues_alone_are_the_full_decompositions() {
        for m in &symmetric_cases() {
            let full = SymmetricEigen::new(*m).eigenvalues;
            let alone = m.symmetric_eigenvalues();
            assert_eq!(full.as_slice(), alone.as_slice(), "{m}");
        }
    }

    /// Random symmetric matrices of every conditioning (to 1e15), repeated and zero eigenvalues,
    /// diagonal, tridiagonal and zero matrices, scales from 1e-150 to 1e150, and the normal
    /// matrices of the builtin robots at random poses.
    fn symmetric_cases() -> Vec<Matrix3<f64>> {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let d = |a: f64, b: f64, c: f64| Matrix3::from_diagonal(&nalgebra::Vector3::new(a, b, c));
        let mut cases = vec![
            Matrix3::zeros(),
            Matrix3::identity(),
            d(1.0, 1.0, 4.0),
            d(3.0, 0.0, 1.0),
            d(0.0, 0.0, 2.0),
            d(5.0, 5.0, 5.0 + 1e-9),
            Matrix3::new(2.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 2.0),
            Matrix3::new(1.0, 0.0, 1e-300, 0.0, 1.0, 0.0, 1e-300, 0.0, 1.0),
        ];
        for k in 0..20_000 {
            let decades = (k % 16) as f64;
            let mut l = nalgebra::Vector3::new(1.0, 10f64.powf(-decades * uniform()), 10f64.powf(-decades));
            match k % 7 {
                0 => l.y = l.x,
                1 => l.y = l.z,
                2 => l.z = 0.0,
                _ => {}
            }
            let (a, b, c) = (uniform() * 6.3, uniform() * 6.3, uniform() * 6.3);
            let r = nalgebra::Rotation3::from_euler_angles(a, b, c).into_inner();
            let scale = 10f64.powi((k % 31) * 10 - 150) * (0.1 + 10.0 * uniform());
            let m = r * Matrix3::from_diagonal(&l) * r.transpose() * scale;
            cases.push((m + m.transpose()) * 0.5);
        }
        for name in crate::model::Robot::BUILTIN_NAMES {
            let robot = crate::model::Robot::builtin(name).unwrap();
            let home = robot.home();
            for _ in 0..2000 {
                let pose = Pose::new(
                    home.x + (uniform() - 0.5) * 0.4,
                    home.y + (uniform() - 0.5) * 0.4,
                    home.z + (uniform() - 0.5) * 1.5,
                );
                if let Ok(Some(a)) = normal_matrix(&robot, &pose, |_| {}) {
                    cases.push(a);
                }
            }
        }
        cases
    }

    /// The sweep-at-a-time port of nalgebra's iteration gives nalgebra's eigenvalues bit for bit,
    /// alone and interleaved with another matrix's (whichever of the two converges first).
    #[test]
    fn the_interleaved_iteration_is_nalgebras() {
        let cases = symmetric_cases();
        assert!(cases.len() > 20_000 + 5 * 1000, "{}", cases.len());
        for (k, pair) in cases.windows(2).enumerate() {
            let (a, b) = (pair[0], pair[1]);
            let (ea, eb) = SymmetricQr::eigenvalues_of_two(&a, &b);
            let (ea, eb) = (ea.unwrap(), eb.unwrap());
            assert_eq!(ea.as_slice(), a.symmetric_eigenvalues().as_slice(), "case {k}: {a}");
            assert_eq!(eb.as_slice(), b.symmetric_eigenvalues().as_slice(), "case {}: {b}", k + 1);
        }
    }

    /// condition_numbers is condition_number at every pose, bit for bit, for odd and even
    /// counts, with unreachable and non-finite poses among them.
    #[test]
    fn the_condition_numbers_are_condition_number_at_each_pose() {
        for name in crate::model::Robot::BUILTIN_NAMES {
            let robot = crate::model::Robot::builtin(name).unwrap();
            let (home, r) = (robot.home(), 0.5 * robot.characteristic_length());
            let mut poses: Vec<Pose> = (0..501)
                .map(|k| {
                    let t = k as f64 * 0.37;
                    Pose::new(
                        home.x + r * t.sin(),
                        home.y + r * (1.3 * t).cos(),
                        home.z + 0.8 * (0.7 * t).sin(),
                    )
                })
                .collect();
            poses[7] = Pose::new(10.0, 10.0, 0.0);
            poses[8] = Pose::new(f64::NAN, 0.0, 0.0);
            let mut out = Vec::new();
            for count in [0, 1, 2, 3, 500, 501] {
                condition_numbers(&robot, &poses[..count], &mut out);
                assert_eq!(out.len(), count);
                for (pose, got) in poses.iter().zip(&out) {
                    match (condition_number(&robot, pose), got) {
                        (Ok(want), Ok(got)) => assert_eq!(want.to_bits(), got.to_bits(), "{name} {pose:?}"),
                        (Err(want), Err(got)) => assert_eq!(want.to_string(), got.to_string()),
                        (want, got) => panic!("{name} {pose:?}: {want:?} against {got:?}"),
                    }
                }
            }
            assert!(out.iter().filter(|c| c.is_err()).count() >= 2, "{name}");
            assert!(out.iter().filter(|c| c.as_ref().is_ok_and(|c| c.is_finite())).count() > 100, "{name}");
        }
    }
}
