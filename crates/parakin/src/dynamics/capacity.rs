//! What the drives can do along a path: the wrenches that torques within the drives' limits give
//! form a zonotope, and a path's wrench is affine in the path acceleration.
//!
//! **The wrench along a path.** With the platform at y(s), y' = v w and y'' = a w + v^2 w_s
//! (w = dy/ds, w_s = d^2y/ds^2; for a curve w = (T, psi') and w_s = (kappa N, psi'')), the
//! torques of eq. (2) must give J1^T u = R^T M R y'' + R^T M R' y' - R^T g, which is
//! W = A a + B v^2 + F v + G with A = R^T M R w, B = R^T M R w_s + (R^T M R' y' at y' = w),
//! F = sum_i b_i J1_i^T (J1_i w) (the viscous friction, linear in v), G = -R^T g (gravity).
//!
//! **The zonotope.** The torques u_i in [lo_i, hi_i] give the wrenches c + sum_i t_i g_i with
//! |t_i| <= 1, c = sum_i J1_i^T (lo_i + hi_i) / 2 and the generators g_i = J1_i^T (hi_i - lo_i) / 2.
//! In 3-D its facets are spanned by pairs of generators: normal n_ij = g_i x g_j (unit), offset
//! d_ij = sum_k |n_ij . g_k|, and W is reachable iff |n_ij . (W - c)| <= d_ij for every pair (12
//! half-spaces for four drives). With three or four drives the optimal split
//! ([`Distribution::Optimal`]) reaches every such wrench (its torques of one wrench form a point or
//! a line); the minimum-norm split only those whose least-norm torques are within the limits. With
//! five or more drives the split moves along one null-space direction only and reaches less: the
//! planner's torque limits take three or four drives.
//! With a preload ([`Distribution::BacklashFree`]) the box is sign(z_i) u_i in [torque_min, limit_i],
//! the signs those of the null-space direction z (drive 1 positive).
//!
//! **Caps for the planner.** Per facet, |n.A| |a| + |n.B| v^2 + |n.F| v <= d - |n.(G - c)| = r
//! keeps the wrench inside at every a of that size. At a = 0 that allows v up to
//! v_k = 2 r / (|n.F| + sqrt(|n.F|^2 + 4 |n.B| r)); at v = 0, |a| up to a_k = r / |n.A|; between,
//! exactly |a| <= a_k (1 - theta_k x - (1 - theta_k) x^2) with x = v / v_k and theta_k =
//! |n.F| v_k / r the friction's share at v_k. That form falls as x or theta grows (x <= 1), so
//! the smallest a_k and v_k and the largest theta_k over the facets give a bound below every
//! facet's: what the planner keeps ([`TorqueCaps`]).

use nalgebra::Vector3;

use super::{Distribution, Dynamics, State};
use crate::error::Result;
use crate::math::{Pose, Real};

/// Share of each facet's offset that the planner's caps use: the caps are found at probes a
/// few millimetres apart, the torques between them may need a little more.
pub(crate) const TORQUE_MARGIN: Real = 0.99;

/// The torque caps of a path at one place: |a| <= accel (1 - friction x - (1 - friction) x^2),
/// x = v / speed, keeps the drives' torques within their box; `speed` is the largest speed at
/// a = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueCaps {
    /// The largest |path acceleration| at rest \[m/s^2\].
    pub accel: Real,
    /// The largest path speed at zero path acceleration \[m/s\].
    pub speed: Real,
    /// The viscous friction's share of the torque at that speed (0..1).
    pub friction: Real,
}

impl TorqueCaps {
    /// No torque limits.
    pub const NONE: Self = Self { accel: Real::INFINITY, speed: Real::INFINITY, friction: 0.0 };

    /// Caps below both `self` and `other` (the smaller accelerations and speeds, the larger
    /// friction share: the bound falls in each, so this one is below both).
    #[must_use]
    pub fn tighter(self, other: Self) -> Self {
        Self {
            accel: self.accel.min(other.accel),
            speed: self.speed.min(other.speed),
            friction: self.friction.max(other.friction),
        }
    }

    /// The largest |path acceleration| the caps allow at speeds up to `v` \[m/s^2\] (0 above
    /// `speed`).
    #[must_use]
    pub fn accel_at(&self, v: Real) -> Real {
        if !self.speed.is_finite() {
            return self.accel;
        }
        let x = v / self.speed;
        let left = 1.0 - self.friction * x - (1.0 - self.friction) * x * x;
        // (an infinite accel with a finite speed: no limit below the speed, none above it)
        if left <= 0.0 { 0.0 } else { self.accel * left }
    }
}

/// Why a place of a path has no torque caps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CapsFault {
    /// Not even at rest are the torques within their box (a preload too large, gravity too
    /// strong): the largest preload that would be \[N m\] (0 where none is).
    AtRest {
        /// The largest `torque_min` that the planner keeps at rest there \[N m\]
        /// ([`Dynamics::planned_preload`]).
        largest_preload: Real,
    },
}

impl Dynamics {
    /// The torque caps at pose `pose` for the path direction `w` = dy/ds and its derivative
    /// d^2y/ds^2 = the sum of `ws` (each term bounded by itself: |n.B| <= sum_j |n.M ws_j| +
    /// |n.(R^T M R' y')|, so that a caller may pass the largest curvature of a stretch as one
    /// term and psi'' as another), every drive within its `torque_limit` and, with
    /// `torque_min` > 0, keeping sign(z_i) u_i >= torque_min ([`Distribution::BacklashFree`]).
    pub fn torque_caps(
        &self,
        pose: &Pose,
        w: &Pose,
        ws: &[Pose],
        torque_min: Real,
    ) -> Result<core::result::Result<TorqueCaps, CapsFault>> {
        let n = self.robot().n_legs();
        let mut rows = vec![Vector3::zeros(); n];
        let moving = State { pose: *pose, velocity: *w };
        let (my, h1) = self.terms_into(&moving, |i, r| rows[i] = *r)?;
        let g = self.robot().gravity();
        let gravity = if g.x == 0.0 && g.y == 0.0 {
            Vector3::zeros()
        } else {
            self.terms_into(&State { pose: *pose, velocity: Pose::zeros() }, |_, _| {})?.1
        };
        let mut friction = Vector3::zeros();
        for (leg, r) in self.robot().legs().iter().zip(&rows) {
            friction += r * (leg.dynamics.friction * r.dot(w));
        }
        let a = my * w;
        let velocity_terms = h1 - gravity - friction;
        let (center, gens) = self.torque_box(&rows, torque_min)?;
        let mut caps = TorqueCaps::NONE;
        if !self.holds_at_rest(&rows, gravity, torque_min)? {
            return Ok(Err(CapsFault::AtRest {
                largest_preload: self.planned_preload_of(pose, &rows, gravity)?,
            }));
        }
        for (normal, offset) in facets(&gens) {
            let rest = TORQUE_MARGIN * offset - normal.dot(&(gravity - center)).abs();
            let bc = ws.iter().map(|t| normal.dot(&(my * t)).abs()).sum::<Real>()
                + normal.dot(&velocity_terms).abs();
            let (ac, fc) = (normal.dot(&a).abs(), normal.dot(&friction).abs());
            if ac > 0.0 {
                caps.accel = caps.accel.min(rest / ac);
            }
            if bc > 0.0 || fc > 0.0 {
                let v = 2.0 * rest / (fc + (fc * fc + 4.0 * bc * rest).sqrt());
                caps.speed = caps.speed.min(v);
                caps.friction = caps.friction.max((fc * v / rest).min(1.0));
            }
        }
        Ok(Ok(caps))
    }

    /// The largest `torque_min` that the planner keeps at rest at `pose` \[N m\]: as
    /// [`Dynamics::largest_preload`], within the planner's margin (1 % of each facet's offset).
    pub fn planned_preload(&self, pose: &Pose) -> Result<Real> {
        let n = self.robot().n_legs();
        let mut rows = vec![Vector3::zeros(); n];
        let (_, gravity) =
            self.terms_into(&State { pose: *pose, velocity: Pose::zeros() }, |i, r| rows[i] = *r)?;
        self.planned_preload_of(pose, &rows, gravity)
    }

    /// [`Dynamics::planned_preload`] by bisection (feasibility falls as the preload grows).
    fn planned_preload_of(
        &self,
        pose: &Pose,
        rows: &[Vector3<Real>],
        gravity: Vector3<Real>,
    ) -> Result<Real> {
        if !self.holds_at_rest(rows, gravity, 0.0)? {
            return Ok(0.0);
        }
        let (mut lo, mut hi) = (0.0, self.largest_preload(pose)?);
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if self.holds_at_rest(rows, gravity, mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }

    /// Whether the wrench `gravity` (the robot at rest) is inside the torque box's zonotope,
    /// every facet within `TORQUE_MARGIN` of its offset.
    fn holds_at_rest(
        &self,
        rows: &[Vector3<Real>],
        gravity: Vector3<Real>,
        torque_min: Real,
    ) -> Result<bool> {
        let (center, gens) = self.torque_box(rows, torque_min)?;
        Ok(facets(&gens)
            .all(|(normal, offset)| TORQUE_MARGIN * offset - normal.dot(&(gravity - center)).abs() > 0.0))
    }

    /// The centre c and the generators g_i of the zonotope of the torque box: |u_i| <= limit_i,
    /// or with a preload sign(z_i) u_i in [torque_min, limit_i].
    fn torque_box(
        &self,
        rows: &[Vector3<Real>],
        torque_min: Real,
    ) -> Result<(Vector3<Real>, Vec<Vector3<Real>>)> {
        let legs = self.robot().legs();
        let mut center = Vector3::zeros();
        let mut gens = Vec::with_capacity(rows.len());
        let signs = if torque_min > 0.0 { self.preload_signs(rows)? } else { vec![0.0; rows.len()] };
        for ((r, leg), sign) in rows.iter().zip(legs).zip(signs) {
            let l = leg.dynamics.torque_limit;
            if torque_min > 0.0 {
                center += r * (sign * 0.5 * (l + torque_min));
                gens.push(r * (0.5 * (l - torque_min)));
            } else {
                gens.push(r * l);
            }
        }
        Ok((center, gens))
    }

    /// sign(z_i) of the null-space direction z of J1^T oriented as [`Distribution::BacklashFree`]
    /// orients it (drive 1 positive): z from the distribution itself, as the torques of a zero
    /// wrench under an infinitesimal preload.
    fn preload_signs(&self, rows: &[Vector3<Real>]) -> Result<Vec<Real>> {
        let z = self.null_direction_of(rows)?;
        Ok(z.iter().map(|&zi| if zi.abs() > 1e-9 { zi.signum() } else { 0.0 }).collect())
    }

    /// The null-space direction of J1^T (|z|_max = 1, drive 1 positive) that
    /// [`Distribution::BacklashFree`] preloads along, for the J1 rows `rows` (empty for n = 3).
    fn null_direction_of(&self, rows: &[Vector3<Real>]) -> Result<Vec<Real>> {
        let mut z = vec![0.0; rows.len()];
        self.null_direction_into(rows, &mut z)?;
        Ok(z)
    }

    /// [`Dynamics::preload_direction`] for the J1 rows `rows`, into `z`: the distribution's
    /// torques for a zero wrench under a small preload (lambda z with lambda = t0 / min|z_i|),
    /// divided by their largest. Allocates nothing.
    pub(crate) fn null_direction_into(&self, rows: &[Vector3<Real>], z: &mut [Real]) -> Result<()> {
        self.distribute(rows, Vector3::zeros(), Distribution::BacklashFree(1e-6), z)?;
        let top = z.iter().fold(0.0, |m: Real, x| m.max(x.abs()));
        if top > 0.0 {
            for x in z.iter_mut() {
                *x /= top;
            }
        }
        Ok(())
    }

    /// The null-space direction of J1^T at `pose` that [`Distribution::BacklashFree`] preloads
    /// along (|z|_max = 1, drive 1 positive; zeros for n = 3).
    pub fn preload_direction(&self, pose: &Pose) -> Result<Vec<Real>> {
        let n = self.robot().n_legs();
        let mut rows = vec![Vector3::zeros(); n];
        self.terms_into(&State { pose: *pose, velocity: Pose::zeros() }, |i, r| rows[i] = *r)?;
        self.null_direction_of(&rows)
    }

    /// The largest `torque_min` that the robot holds at rest at `pose` \[N m\]: with the torques
    /// u_0 that hold it (minimum norm; zero without gravity) and the preload direction z,
    /// max over lambda of min_i sign(z_i) (u_0,i + lambda z_i) with every drive within its limit:
    /// lambda = min_i (limit_i - sign(z_i) u_0,i) / |z_i|. 0 where none (n = 3, a drive that z
    /// leaves out).
    pub fn largest_preload(&self, pose: &Pose) -> Result<Real> {
        let n = self.robot().n_legs();
        let at_rest = State { pose: *pose, velocity: Pose::zeros() };
        let u0 = self.inverse(&at_rest, &Pose::zeros(), Distribution::MinimumNorm)?;
        let z = self.preload_direction(pose)?;
        if n <= 3 || z.iter().any(|zi| zi.abs() <= 1e-9) {
            return Ok(0.0);
        }
        let legs = self.robot().legs();
        let lambda = (0..n)
            .map(|i| (legs[i].dynamics.torque_limit - z[i].signum() * u0[i]) / z[i].abs())
            .fold(Real::INFINITY, Real::min);
        Ok((0..n)
            .map(|i| z[i].signum() * u0[i] + lambda * z[i].abs())
            .fold(Real::INFINITY, Real::min)
            .max(0.0))
    }
}

/// The facets of the zonotope with generators `gens`: (unit normal, offset) for every pair of
/// generators that spans a plane (one of each opposite pair; the other is its negative).
pub(crate) fn facets(gens: &[Vector3<Real>]) -> impl Iterator<Item = (Vector3<Real>, Real)> + '_ {
    (0..gens.len()).flat_map(move |i| {
        (i + 1..gens.len()).filter_map(move |j| {
            let cross = gens[i].cross(&gens[j]);
            let size = cross.norm();
            (size > 1e-12 * gens[i].norm() * gens[j].norm()).then(|| {
                let normal = cross / size;
                (normal, gens.iter().map(|g| normal.dot(g).abs()).sum())
            })
        })
    })
}
