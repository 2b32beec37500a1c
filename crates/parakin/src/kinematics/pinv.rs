//! J1^+ without allocation (eqs. 24–25), and the small dense least-squares helpers behind it and
//! behind Newton's method: 3x3 normal equations accumulated row by row and solved by Cholesky, on
//! the stack.
//!
//! Why normal equations and Cholesky rather than QR: every least-squares problem here reduces
//! exactly to three unknowns (the passive coordinates are eliminated in closed form, see
//! `newton.rs`), so the normal matrix is 3x3 and can be accumulated leg by leg without storing the
//! tall matrix; squaring the condition number costs at most ~2 log10(cond) digits, which is 4–6 of
//! 16 in the workspace (cond < 1e3), and it does not limit the attainable accuracy of Newton's
//! method, whose fixed point is set by the residual, not by the step's linear solve.

use crate::math::{Matrix3, Real, Vector3};
#[allow(unused_imports)]
use crate::prelude::*;

/// A symmetric 3x3 system S x = r, accumulated as S = sum a a^T, r = sum a b.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Normal3 {
    pub s: Matrix3<Real>,
    pub r: Vector3<Real>,
}

/// Relative pivot below which S is taken as singular: cond(S) > 1e13, cond(J) > ~3e6.
const PIVOT_EPS: Real = 1e-13;

impl Normal3 {
    #[inline]
    pub fn new() -> Self {
        Self { s: Matrix3::zeros(), r: Vector3::zeros() }
    }

    /// Adds the row `a` with right-hand side `b`, weighted `1`.
    #[inline]
    pub fn add(&mut self, a: &Vector3<Real>, b: Real) {
        // Upper triangle only; `factor` reads nothing else.
        let s = &mut self.s;
        s[(0, 0)] += a.x * a.x;
        s[(0, 1)] += a.x * a.y;
        s[(0, 2)] += a.x * a.z;
        s[(1, 1)] += a.y * a.y;
        s[(1, 2)] += a.y * a.z;
        s[(2, 2)] += a.z * a.z;
        self.r += a * b;
    }

    /// Adds the row `a` with right-hand side `b`, weighted `w` (which may be negative: a
    /// second-order term of a Newton model).
    #[inline]
    pub fn add_weighted(&mut self, a: &Vector3<Real>, b: Real, w: Real) {
        let s = &mut self.s;
        s[(0, 0)] += w * a.x * a.x;
        s[(0, 1)] += w * a.x * a.y;
        s[(0, 2)] += w * a.x * a.z;
        s[(1, 1)] += w * a.y * a.y;
        s[(1, 2)] += w * a.y * a.z;
        s[(2, 2)] += w * a.z * a.z;
        self.r += a * (w * b);
    }

    /// The pivot below which S counts as singular, relative to its trace; `None` when the trace is
    /// not a positive number (the test that [`Self::factor`] and [`Self::solve_ldl`] share).
    #[inline]
    fn pivot_tolerance(&self) -> Option<Real> {
        let s = &self.s;
        let scale = s[(0, 0)] + s[(1, 1)] + s[(2, 2)];
        (scale.is_finite() && scale > 0.0).then_some(PIVOT_EPS * scale)
    }

    /// S^-1 r by S = L D L^T: the Cholesky factorisation without its square roots (three
    /// divisions, by the pivots, where [`Self::factor`] and [`Chol3::solve`] take three roots and
    /// nine divisions), so that the feedback step's solve is shorter. The pivots d0, d1, d2 are the
    /// squares of the Cholesky factor's diagonal, compared with the same tolerance: `None` exactly
    /// where [`Self::factor`] says singular, up to rounding. Backward stable as Cholesky is (a
    /// reviewer measured the adjugate, tried first, at a 24 % error where a leg is 1e-10 from its
    /// reach edge and S is one large rank-one term plus moderate ones; this keeps the reference's
    /// 1e-9).
    #[inline]
    pub fn solve_ldl(&self) -> Option<Vector3<Real>> {
        let s = &self.s;
        let tol = self.pivot_tolerance()?;
        let d0 = s[(0, 0)];
        if d0 <= tol {
            return None;
        }
        let l10 = s[(0, 1)] / d0;
        let l20 = s[(0, 2)] / d0;
        let d1 = s[(1, 1)] - l10 * s[(0, 1)];
        if d1 <= tol {
            return None;
        }
        let t = s[(1, 2)] - l20 * s[(0, 1)];
        let l21 = t / d1;
        let d2 = s[(2, 2)] - l20 * s[(0, 2)] - l21 * t;
        if d2 <= tol {
            return None;
        }
        // L y = r, D z = y, L^T x = z
        let r = &self.r;
        let y0 = r.x;
        let y1 = r.y - l10 * y0;
        let y2 = r.z - l20 * y0 - l21 * y1;
        let x2 = y2 / d2;
        let x1 = y1 / d1 - l21 * x2;
        let x0 = y0 / d0 - l10 * x1 - l20 * x2;
        Some(Vector3::new(x0, x1, x2))
    }

    /// The Cholesky factor of S, or `None` when S is (numerically) singular.
    #[inline]
    pub fn factor(&self) -> Option<Chol3> {
        let s = &self.s;
        let tol = self.pivot_tolerance()?;
        let d0 = s[(0, 0)];
        if d0 <= tol {
            return None;
        }
        let l00 = d0.sqrt();
        let l10 = s[(0, 1)] / l00;
        let l20 = s[(0, 2)] / l00;
        let d1 = s[(1, 1)] - l10 * l10;
        if d1 <= tol {
            return None;
        }
        let l11 = d1.sqrt();
        let l21 = (s[(1, 2)] - l20 * l10) / l11;
        let d2 = s[(2, 2)] - l20 * l20 - l21 * l21;
        if d2 <= tol {
            return None;
        }
        let l22 = d2.sqrt();
        Some(Chol3 { l: [l00, l10, l11, l20, l21, l22] })
    }
}

/// A 3x3 lower Cholesky factor, packed row by row.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Chol3 {
    l: [Real; 6],
}

impl Chol3 {
    /// Solves S x = r.
    #[inline]
    pub fn solve(&self, r: &Vector3<Real>) -> Vector3<Real> {
        let [l00, l10, l11, l20, l21, l22] = self.l;
        let y0 = r.x / l00;
        let y1 = (r.y - l10 * y0) / l11;
        let y2 = (r.z - l20 * y0 - l21 * y1) / l22;
        let x2 = y2 / l22;
        let x1 = (y1 - l21 * x2) / l11;
        let x0 = (y0 - l10 * x1 - l20 * x2) / l00;
        Vector3::new(x0, x1, x2)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_detects_singular() {
        let rows = [
            Vector3::new(1.0, 2.0, 0.5),
            Vector3::new(-1.0, 0.3, 2.0),
            Vector3::new(0.2, 1.0, -1.0),
            Vector3::new(1.0, 1.0, 1.0),
        ];
        let mut n = Normal3::new();
        for (k, a) in rows.iter().enumerate() {
            n.add(a, k as Real - 1.5);
        }
        let x = n.factor().unwrap().solve(&n.r);
        let full =
            n.s.upper_triangle() + n.s.upper_triangle().transpose() - Matrix3::from_diagonal(&n.s.diagonal());
        assert!((full * x - n.r).norm() < 1e-13);
        let mut sing = Normal3::new();
        sing.add(&Vector3::new(1.0, 2.0, 3.0), 1.0);
        sing.add(&Vector3::new(2.0, 4.0, 6.0), 1.0);
        assert!(sing.factor().is_none());
    }
}

use crate::math::{Pose, Vector2, cross};
use crate::model::Robot;
use crate::model::robot::REACH_TOL;

/// Why J1^+ could not be applied at a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PinvError {
    /// The pose is out of reach of a leg (1-based).
    Unreachable {
        /// Leg number, 1-based.
        leg: usize,
    },
    /// J1 is singular there (a leg's serial singularity, or a parallel one).
    Singular,
}

/// The platform velocity x' = J1^+(x) q1' of drive velocities `dq` (eq. 24 for n = 3, the
/// left pseudo-inverse of eq. 25 for n > 3): what the estimators integrate and the computed-torque
/// controller uses. Allocates nothing.
pub fn pose_velocity(robot: &Robot, x: &Pose, dq: &[Real]) -> Result<Pose, PinvError> {
    pinv_apply(robot, x, |i, _| dq.get(i).copied().unwrap_or(0.0))
}

/// The platform velocity from the drives that can be read: x' = J_S^+(x) q1_S', the left
/// pseudo-inverse of eq. (25) over the rows S of J1 whose drive is in `seen` (a dead encoder's
/// drive left out). With n > 3 drives, one drive lost still leaves three rows: the redundant
/// drive is what lets a controller go on. Fewer than three rows, or a singular J_S, is
/// [`PinvError::Singular`]. With every drive seen this is [`pose_velocity`]'s x' to rounding (the
/// same normal equations; n = 3 solves them where [`pose_velocity`] solves eq. 24). Allocates
/// nothing.
pub fn pose_velocity_seen(
    robot: &Robot,
    x: &Pose,
    dq: &[Real],
    seen: impl Fn(usize) -> bool,
) -> Result<Pose, PinvError> {
    let (s, c) = x.z.sin_cos();
    let e = x.xy();
    let mut normal = Normal3::new();
    let mut rows = 0usize;
    for (i, leg) in robot.legs().iter().enumerate() {
        if !seen(i) {
            continue;
        }
        let (row, _) = j1_row(leg, i, &e, c, s)?;
        normal.add(&row, dq.get(i).copied().unwrap_or(0.0));
        rows += 1;
    }
    if rows < 3 {
        return Err(PinvError::Singular);
    }
    // eq. (25) on the rows kept: x' = (J_S^T J_S)^-1 J_S^T q1_S'
    Ok(normal.factor().ok_or(PinvError::Singular)?.solve(&normal.r))
}

/// Row i of J1 at the platform position `e` and orientation (cos, sin) = (`c`, `s`), with the
/// proximal arm vector p_i = B_i - A_i: n_i / d_i, n_i = [u_x, u_y, w_i x u_i], d_i = p_i x u_i
/// (eq. 23). A leg out of reach or at its serial singularity is an error.
#[inline]
fn j1_row(
    leg: &crate::model::Leg,
    i: usize,
    e: &Vector2<Real>,
    c: Real,
    s: Real,
) -> Result<(Vector3<Real>, Vector2<Real>), PinvError> {
    let (w, cj, b) = leg.elbow_point(i, e, c, s).map_err(|_| PinvError::Unreachable { leg: i + 1 })?;
    let p = b - leg.base;
    let u = cj - b;
    let den = cross(&p, &u);
    if den.abs() <= 1e-12 * leg.proximal * leg.distal {
        return Err(PinvError::Singular);
    }
    Ok((Vector3::new(u.x, u.y, cross(&w, &u)) / den, p))
}

/// x' = J1^+(x) v (eq. 24 for n = 3, the left pseudo-inverse of eq. 25 for n > 3), with
/// v_i = `drive(i, p_i)` computed from the proximal arm vector p_i = B_i(x) - A_i, so that the
/// feedback estimator can form its residual without another inverse kinematics. Allocates nothing.
///
/// Row i of J1 is n_i / d_i with n_i = [u_x, u_y, w_i x u_i], d_i = p_i x u_i (eq. 23).
#[inline]
pub(crate) fn pinv_apply<F>(robot: &Robot, x: &Pose, mut drive: F) -> Result<Vector3<Real>, PinvError>
where
    F: FnMut(usize, &Vector2<Real>) -> Real,
{
    let (s, c) = x.z.sin_cos();
    let e = x.xy();
    let n_legs = robot.n_legs();
    let mut normal = Normal3::new();
    let mut square = Matrix3::zeros();
    let mut v3 = Vector3::zeros();
    for (i, leg) in robot.legs().iter().enumerate() {
        let (row, p) = j1_row(leg, i, &e, c, s)?;
        let v = drive(i, &p);
        if n_legs == 3 {
            square.set_row(i, &row.transpose());
            if let Some(slot) = v3.get_mut(i) {
                *slot = v;
            }
        } else {
            normal.add(&row, v);
        }
    }
    if n_legs == 3 {
        // eq. (24): x' = J1^-1 q1'
        let det = square.determinant();
        let scale = square.row(0).norm() * square.row(1).norm() * square.row(2).norm();
        if !(det.abs() > 1e-12 * scale) {
            return Err(PinvError::Singular);
        }
        square.lu().solve(&v3).ok_or(PinvError::Singular)
    } else {
        // eq. (25): x' = (J1^T J1)^-1 J1^T q1'
        Ok(normal.factor().ok_or(PinvError::Singular)?.solve(&normal.r))
    }
}

/// The legs that [`pinv_apply_closed`] takes at once: a chunk fills the lanes of the vector unit
/// (two SSE2 or one AVX register of `f64`s each way the compiler maps it).
pub(crate) const LANES: usize = 4;

/// One value per leg of a chunk.
pub(crate) type Lanes = [Real; LANES];

/// Four legs' constants for [`pinv_apply_closed`], one array per quantity (structure of arrays),
/// so that each step of the kernel is one operation on all four legs.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegChunk {
    pub(crate) ax: Lanes,
    pub(crate) ay: Lanes,
    pub(crate) bx: Lanes,
    pub(crate) by: Lanes,
    /// l1^2 - l2^2 \[m^2\].
    pub(crate) k: Lanes,
    /// (l1 + l2)^2 and (l1 - l2)^2 \[m^2\].
    pub(crate) outer: Lanes,
    pub(crate) inner: Lanes,
    /// [`crate::model::Leg::elbow_point`]'s reach test on rho = |C_i - A_i|^2: the leg reaches
    /// when `reach_min <= rho <= reach_max` and `rho > reach_zero` \[m^2\].
    pub(crate) reach_max: Lanes,
    pub(crate) reach_min: Lanes,
    pub(crate) reach_zero: Lanes,
    /// The D at or below which the leg is serial-singular: |p_i x u_i| = sqrt(D)/2 <= 1e-12 l1 l2,
    /// the test of [`pinv_apply`] \[m^4\].
    pub(crate) singular: Lanes,
    /// The working mode e_i (eq. 22).
    pub(crate) sign: Lanes,
    /// 1 for a leg, 0 for a lane past the last leg (it repeats the first leg and counts nothing).
    pub(crate) live: Lanes,
    /// The number of legs in the chunk (1..=LANES).
    pub(crate) count: usize,
}

/// A robot's legs in chunks of [`LANES`], computed once (what the feedback estimator keeps).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LegConstants {
    pub(crate) chunks: Vec<LegChunk>,
    /// The number of legs.
    pub(crate) legs: usize,
}

impl LegConstants {
    /// The constants of every leg of `robot`, in order.
    pub fn of(robot: &Robot) -> Self {
        let legs = robot.legs();
        let chunks = legs
            .chunks(LANES)
            .map(|part| {
                let mut ch = LegChunk {
                    ax: [0.0; LANES],
                    ay: [0.0; LANES],
                    bx: [0.0; LANES],
                    by: [0.0; LANES],
                    k: [0.0; LANES],
                    outer: [0.0; LANES],
                    inner: [0.0; LANES],
                    reach_max: [0.0; LANES],
                    reach_min: [0.0; LANES],
                    reach_zero: [0.0; LANES],
                    singular: [0.0; LANES],
                    sign: [0.0; LANES],
                    live: [0.0; LANES],
                    count: part.len(),
                };
                for j in 0..LANES {
                    let (leg, live) = match part.get(j) {
                        Some(leg) => (leg, 1.0),
                        None => (&part[0], 0.0),
                    };
                    let (l1, l2) = (leg.proximal, leg.distal);
                    let (max, min) = (l1 + l2, (l1 - l2).abs());
                    let tol = REACH_TOL * max;
                    let low = min - tol;
                    ch.ax[j] = leg.base.x;
                    ch.ay[j] = leg.base.y;
                    ch.bx[j] = leg.platform.x;
                    ch.by[j] = leg.platform.y;
                    ch.k[j] = l1 * l1 - l2 * l2;
                    ch.outer[j] = max * max;
                    ch.inner[j] = min * min;
                    ch.reach_max[j] = (max + tol) * (max + tol);
                    ch.reach_min[j] = if low > 0.0 { low * low } else { Real::NEG_INFINITY };
                    ch.reach_zero[j] = tol * tol;
                    ch.singular[j] = 4.0 * (1e-12 * l1 * l2) * (1e-12 * l1 * l2);
                    ch.sign[j] = leg.elbow.sign();
                    ch.live[j] = live;
                }
                ch
            })
            .collect();
        Self { chunks, legs: legs.len() }
    }

    /// The number of legs.
    #[inline]
    pub fn len(&self) -> usize {
        self.legs
    }
}

/// [`pinv_apply`] for n > 3 in closed form and four legs at a time: the same
/// x' = (J1^T J1)^-1 J1^T v of eq. (25), in about half the time, and the same statuses except
/// within about 1e-13 (relative) of a leg's reach edge: there the reach test on rho against
/// squared bounds, and [`pinv_apply`]'s singular test on its rounded |p x u|, can each fall on
/// the other side.
/// `drive(first, py, px, v)` fills `v` for legs `first..first + LANES` from `(px, py)`, a
/// positive multiple of each leg's proximal arm vector p_i (its angle is q_i); lanes past the
/// last leg are ignored. Allocates nothing.
///
/// With d = C_i - A_i, rho = |d|^2 and k = l1^2 - l2^2, the law of cosines gives the elbow without
/// dividing by |d|: 2 rho p_i = (rho + k) d + e_i sqrt(D) perp(d) and 2 rho u_i = (rho - k) d -
/// e_i sqrt(D) perp(d) (u_i = C_i - B_i), where D = 4 l1^2 rho - (rho + k)^2 =
/// ((l1 + l2)^2 - rho) (rho - (l1 - l2)^2) is Heron's product (16 times the squared area of the
/// triangle A_i B_i C_i), which loses no digits near the edges of the reach. Then
/// p_i x u_i = p_i x d = -e_i sqrt(D) / 2, so row i of J1 (eq. 23), `[u, w_i x u] / (p_i x u_i)`,
/// is `-e_i U / (rho sqrt(D))` with U = (2 rho u_i, w_i x 2 rho u_i): each leg adds
/// U U^T / (rho^2 D) to J1^T J1 and -e_i U v_i / (rho sqrt(D)) to J1^T v, one division and one
/// square root a leg where [`pinv_apply`] takes six divisions and two roots. The 3x3 system is
/// solved by L D L^T ([`Normal3::solve_ldl`]).
#[inline]
pub(crate) fn pinv_apply_closed<F>(
    legs: &LegConstants,
    x: &Pose,
    mut drive: F,
) -> Result<Vector3<Real>, PinvError>
where
    F: FnMut(usize, &Lanes, &Lanes, &mut Lanes),
{
    let (s, c) = crate::math::sin_cos(x.z);
    // per lane: the six entries of J1^T J1's upper triangle, then J1^T v
    let mut acc = [[0.0; LANES]; 9];
    for (number, ch) in legs.chunks.iter().enumerate() {
        let first = number * LANES;
        let (mut wx, mut wy, mut dx, mut dy, mut rho, mut heron) =
            ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for j in 0..LANES {
            wx[j] = c * ch.bx[j] - s * ch.by[j];
            wy[j] = s * ch.bx[j] + c * ch.by[j];
            dx[j] = (x.x + wx[j]) - ch.ax[j];
            dy[j] = (x.y + wy[j]) - ch.ay[j];
            rho[j] = dx[j] * dx[j] + dy[j] * dy[j];
            heron[j] = ((ch.outer[j] - rho[j]) * (rho[j] - ch.inner[j])).max(0.0);
        }
        for j in 0..ch.count {
            if !(rho[j] <= ch.reach_max[j] && rho[j] >= ch.reach_min[j] && rho[j] > ch.reach_zero[j]) {
                return Err(PinvError::Unreachable { leg: first + j + 1 });
            }
            if heron[j] <= ch.singular[j] {
                return Err(PinvError::Singular);
            }
        }
        let (mut px, mut py, mut root) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for j in 0..LANES {
            root[j] = ch.sign[j] * heron[j].sqrt();
            let plus = rho[j] + ch.k[j];
            // 2 rho p_i
            px[j] = dx[j] * plus - dy[j] * root[j];
            py[j] = dy[j] * plus + dx[j] * root[j];
        }
        let mut v = [0.0; LANES];
        drive(first, &py, &px, &mut v);
        for j in 0..LANES {
            let minus = rho[j] - ch.k[j];
            // U = (2 rho u_i, w_i x 2 rho u_i)
            let ux = dx[j] * minus + dy[j] * root[j];
            let uy = dy[j] * minus - dx[j] * root[j];
            let uz = wx[j] * uy - wy[j] * ux;
            let g = ch.live[j] / (rho[j] * rho[j] * heron[j]);
            let (gx, gy, gz) = (ux * g, uy * g, uz * g);
            let b = -root[j] * rho[j] * g * v[j];
            acc[0][j] += gx * ux;
            acc[1][j] += gx * uy;
            acc[2][j] += gx * uz;
            acc[3][j] += gy * uy;
            acc[4][j] += gy * uz;
            acc[5][j] += gz * uz;
            acc[6][j] += ux * b;
            acc[7][j] += uy * b;
            acc[8][j] += uz * b;
        }
    }
    let sum = |l: &Lanes| (l[0] + l[1]) + (l[2] + l[3]);
    let mut normal = Normal3::new();
    normal.s[(0, 0)] = sum(&acc[0]);
    normal.s[(0, 1)] = sum(&acc[1]);
    normal.s[(0, 2)] = sum(&acc[2]);
    normal.s[(1, 1)] = sum(&acc[3]);
    normal.s[(1, 2)] = sum(&acc[4]);
    normal.s[(2, 2)] = sum(&acc[5]);
    normal.r = Vector3::new(sum(&acc[6]), sum(&acc[7]), sum(&acc[8]));
    normal.solve_ldl().ok_or(PinvError::Singular)
}

#[cfg(all(test, feature = "std"))]
#[allow(clippy::unwrap_used)]
mod closed_tests {
    use super::*;

    use crate::math::lcg;

    /// The closed form agrees with the reference path (elbow points, rows divided out, Cholesky)
    /// to rounding times the condition number, and gives the same status, at random poses of the
    /// paper robot and the 4- to 8-leg rings: inside the reach, near its edge, out of it and at a
    /// serial singularity.
    #[test]
    fn the_closed_form_is_the_reference_pseudo_inverse() {
        let mut state = 11;
        let (mut compared, mut statuses) = (0, 0);
        for name in ["paper", "ring4", "ring5", "ring6", "ring7", "ring8"] {
            let robot = Robot::builtin(name).unwrap();
            let legs = LegConstants::of(&robot);
            assert_eq!(legs.len(), robot.n_legs());
            let home = robot.home();
            for k in 0..20_000 {
                let spread = if k % 4 == 0 { 0.6 } else { 0.15 };
                let x = home
                    + Pose::new(
                        (lcg(&mut state) - 0.5) * spread,
                        (lcg(&mut state) - 0.5) * spread,
                        (lcg(&mut state) - 0.5) * 2.0 * spread,
                    );
                let v: Vec<Real> = (0..robot.n_legs()).map(|_| lcg(&mut state) - 0.5).collect();
                let reference = pinv_apply(&robot, &x, |i, _| v[i]);
                let mut seen = vec![false; robot.n_legs()];
                let closed = pinv_apply_closed(&legs, &x, |first, _, _, out| {
                    for (j, o) in out.iter_mut().enumerate() {
                        if let Some(vi) = v.get(first + j) {
                            *o = *vi;
                            seen[first + j] = true;
                        }
                    }
                });
                match (reference, closed) {
                    (Ok(a), Ok(b)) => {
                        let condition = crate::kinematics::condition_number(&robot, &x).unwrap_or(1e6);
                        let tol = 1e-14 * condition * condition * a.norm().max(1.0);
                        assert!(
                            (a - b).norm() <= tol,
                            "{name} at {x:?}: {a:?} against {b:?} (cond {condition:e})"
                        );
                        assert!(seen.iter().all(|s| *s));
                        compared += 1;
                    }
                    (a, b) => {
                        assert_eq!(a.err(), b.err(), "{name} at {x:?}");
                        statuses += 1;
                    }
                }
            }
        }
        // the sample reached both sides
        assert!(compared > 50_000 && statuses > 1_000, "{compared} solved, {statuses} refused");
    }

    /// A robot with unequal arms and mixed working modes (the built-in ones have neither).
    fn mixed() -> Robot {
        let paper = Robot::builtin("paper").unwrap();
        let mut legs = paper.legs().to_vec();
        for (i, leg) in legs.iter_mut().enumerate() {
            if i % 2 == 1 {
                leg.elbow = crate::model::Elbow::Right;
            }
            (leg.proximal, leg.distal) = if i < 2 { (0.5, 0.4) } else { (0.4, 0.45) };
        }
        Robot::new("mixed", Vector2::zeros(), legs, crate::model::PlatformDynamics::default(), paper.home())
            .unwrap()
    }

    /// Where one leg is within (l1 + l2) 10^-k of its outer reach (or of its inner one, l1 != l2),
    /// k = 4..11, J1^T J1 is one large rank-one term plus moderate ones: the closed form keeps the
    /// reference's accuracy there (an adjugate solve, tried first, was 24 % off at 1e-10), and
    /// gives its status.
    #[test]
    fn the_closed_form_holds_at_the_edges_of_the_reach() {
        let mut state = 5;
        let mut compared = 0;
        for robot in [mixed(), Robot::builtin("ring5").unwrap()] {
            let legs = LegConstants::of(&robot);
            for k in 4..=11 {
                for _ in 0..60 {
                    let i = (lcg(&mut state) * robot.n_legs() as Real) as usize % robot.n_legs();
                    let leg = robot.legs()[i];
                    let x0 = robot.home()
                        + Pose::new(
                            (lcg(&mut state) - 0.5) * 0.1,
                            (lcg(&mut state) - 0.5) * 0.1,
                            (lcg(&mut state) - 0.5) * 0.4,
                        );
                    let (s, c) = x0.z.sin_cos();
                    let d = x0.xy() + crate::math::rotate(c, s, &leg.platform) - leg.base;
                    let (l1, l2) = (leg.proximal, leg.distal);
                    let edge = if l1 != l2 && lcg(&mut state) < 0.5 {
                        (l1 - l2).abs() * (1.0 + 10f64.powi(-k))
                    } else {
                        (l1 + l2) * (1.0 - 10f64.powi(-k))
                    };
                    let step = d.normalize() * (edge - d.norm());
                    let x = Pose::new(x0.x + step.x, x0.y + step.y, x0.z);
                    let v: Vec<Real> = (0..robot.n_legs()).map(|_| lcg(&mut state) - 0.5).collect();
                    let reference = pinv_apply(&robot, &x, |j, _| v[j]);
                    let closed = pinv_apply_closed(&legs, &x, |first, _, _, out| {
                        for (j, o) in out.iter_mut().enumerate() {
                            *o = v.get(first + j).copied().unwrap_or(0.0);
                        }
                    });
                    match (reference, closed) {
                        (Ok(a), Ok(b)) => {
                            let condition = crate::kinematics::condition_number(&robot, &x).unwrap();
                            let tol = 1e-14 * condition * condition * a.norm().max(1.0);
                            assert!(
                                (a - b).norm() <= tol,
                                "{} leg {} at 1e-{k} of its edge: {a:?} against {b:?} (cond {condition:e})",
                                robot.name(),
                                i + 1
                            );
                            compared += 1;
                        }
                        (a, b) => assert_eq!(
                            a.err(),
                            b.err(),
                            "{} leg {} at 1e-{k} of its edge",
                            robot.name(),
                            i + 1
                        ),
                    }
                }
            }
        }
        assert!(compared > 300, "{compared} solved");
    }

    /// At a leg's serial singularity (the leg stretched: |C - A| = l1 + l2) both say `Singular`,
    /// and a pose out of reach names the same leg.
    #[test]
    fn the_closed_form_names_the_same_leg_and_singularity() {
        let robot = Robot::builtin("paper").unwrap();
        let legs = LegConstants::of(&robot);
        let leg = robot.legs()[2];
        let home = robot.home();
        let (s, c) = home.z.sin_cos();
        let cj = home.xy() + crate::math::rotate(c, s, &leg.platform);
        let out = (cj - leg.base).normalize();
        for (stretch, want) in [(1.0, PinvError::Singular), (1.0 + 1e-6, PinvError::Unreachable { leg: 3 })] {
            let reach = (leg.proximal + leg.distal) * stretch;
            let target = leg.base + out * reach;
            let x = Pose::new(home.x + (target - cj).x, home.y + (target - cj).y, home.z);
            let reference = pinv_apply(&robot, &x, |_, _| 1.0).unwrap_err();
            let closed = pinv_apply_closed(&legs, &x, |_, _, _, v| *v = [1.0; LANES]).unwrap_err();
            assert_eq!(reference, want);
            assert_eq!(closed, want);
        }
    }
}
