//! Inverse kinematics, Jacobians and loop closure, checked by hand, by round trips, against finite
//! differences and over random robots (issue 2).

mod common;

use parakin::{InputError, KinematicsError};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

use common::{Rng, closure_residual, random_pose, random_robot};
use nalgebra::{DMatrix, DVector, Vector3};
use parakin::kinematics::*;
use parakin::wrap_angle;
use parakin::{Error, Pose, Robot};
use proptest::prelude::*;

fn paper() -> Robot {
    Robot::builtin("paper").unwrap()
}

#[test]
fn ik_paper_home_by_hand() {
    let robot = paper();
    let ik = inverse_kinematics(&robot, &robot.home()).unwrap();
    // Leg 1: C1 = (0.4, 0.4), |C1 - A1| = 0.4 sqrt 2; law of cosines with l1 = l2 = 0.45:
    // q1 = 45 deg + acos(0.4 sqrt 2 / 0.9).
    let q1 = FRAC_PI_4 + (0.4 * 2f64.sqrt() / 0.9).acos();
    assert!((ik.legs[0].q - q1).abs() < 1e-14, "{}", ik.legs[0].q);
    // The elbow lies at l1 from A1 and l2 from C1, to the left of A1 -> C1 (elbow +1).
    let b = ik.legs[0].b;
    assert!((b.norm() - 0.45).abs() < 1e-14);
    assert!(((ik.legs[0].c - b).norm() - 0.45).abs() < 1e-14);
    assert!(b.y > b.x);
    // Fourfold symmetry of the paper robot at home.
    for i in 1..4 {
        let d = wrap_angle(ik.legs[i].q - ik.legs[i - 1].q);
        assert!((d - FRAC_PI_2).abs() < 1e-13, "leg {i}: {d}");
    }
    // The distal arm of an isosceles leg (l1 = l2) makes the mirror angle: phi = 2 atan2(C) - q.
    let phi = 2.0 * FRAC_PI_4 - q1;
    assert!((wrap_angle(ik.legs[0].phi - phi)).abs() < 1e-14);
}

#[test]
fn ik_paper_right_angle_elbow_by_hand() {
    let robot = paper();
    // Put C1 on the x axis at 0.45 sqrt 2: the arms of leg 1 form a right isosceles triangle,
    // so q1 = +45 deg exactly and B1 = 0.45 (cos 45, sin 45).
    let c1 = 0.45 * 2f64.sqrt();
    let x = Pose::new(c1 + 0.1, 0.1, 0.0);
    let leg = leg_ik(&robot, 0, &x).unwrap();
    assert!((leg.q - FRAC_PI_4).abs() < 1e-14);
    assert!((leg.phi + FRAC_PI_4).abs() < 1e-14);
    assert!((leg.b - nalgebra::Vector2::new(0.45, 0.45) / 2f64.sqrt()).norm() < 1e-15);
    // Stretched leg: C on the circle of radius l1 + l2 gives q = phi = the direction A -> C.
    let x = Pose::new(0.9 * 0.6 + 0.1, 0.9 * 0.8 + 0.1, 0.0);
    let leg = leg_ik(&robot, 0, &x).unwrap();
    let dir = 0.8f64.atan2(0.6);
    assert!((leg.q - dir).abs() < 1e-7 && (leg.phi - dir).abs() < 1e-7);
}

#[test]
fn ik_three_legs_by_hand() {
    let robot = Robot::builtin("paper3").unwrap();
    assert_eq!(robot.n_legs(), 3);
    assert!(!robot.is_redundant());
    let ik = inverse_kinematics(&robot, &robot.home()).unwrap();
    let q1 = FRAC_PI_4 + (0.4 * 2f64.sqrt() / 0.9).acos();
    assert!((ik.legs[0].q - q1).abs() < 1e-14);
    assert!((ik.legs[2].q - wrap_angle(q1 + PI)).abs() < 1e-13);
    // A rotated pose: leg 2 of a ring3 robot with psi = 0.3.
    let ring = Robot::builtin("ring3").unwrap();
    let x = Pose::new(0.52, 0.49, 0.3);
    for (i, leg) in ring.legs().iter().enumerate() {
        let (s, c) = x.z.sin_cos();
        let ci = nalgebra::Vector2::new(
            x.x + c * leg.platform.x - s * leg.platform.y,
            x.y + s * leg.platform.x + c * leg.platform.y,
        );
        let d = ci - leg.base;
        let r = d.norm();
        let expect = d.y.atan2(d.x)
            + leg.elbow.sign()
                * ((r * r + leg.proximal.powi(2) - leg.distal.powi(2)) / (2.0 * leg.proximal * r)).acos();
        let got = leg_ik(&ring, i, &x).unwrap().q;
        assert!(wrap_angle(got - expect).abs() < 1e-13, "leg {i}");
    }
}

#[test]
fn elbow_minus_one_mirrors() {
    let text = Robot::builtin("paper").unwrap().to_toml().replacen("elbow = 1", "elbow = -1", 1);
    let robot = Robot::from_toml_str(&text).unwrap();
    let plus = leg_ik(&paper(), 0, &Pose::new(0.5, 0.5, 0.0)).unwrap();
    let minus = leg_ik(&robot, 0, &Pose::new(0.5, 0.5, 0.0)).unwrap();
    // Mirror about the line A1 -> C1 (45 degrees).
    assert!((wrap_angle(plus.q - FRAC_PI_4) + wrap_angle(minus.q - FRAC_PI_4)).abs() < 1e-13);
}

#[test]
fn unreachable_names_leg_and_shortfall() {
    let robot = paper();
    let x = Pose::new(1.2, 0.5, 0.0);
    match inverse_kinematics(&robot, &x) {
        Err(Error::Kinematics(KinematicsError::Unreachable { leg, shortfall, side, .. })) => {
            assert_eq!(leg, 1);
            assert_eq!(side, "beyond");
            let expect = (1.1f64.powi(2) + 0.4f64.powi(2)).sqrt() - 0.9;
            assert!((shortfall - expect).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    let msg = inverse_kinematics(&robot, &x).unwrap_err().to_string();
    assert!(msg.starts_with("leg 1 cannot reach the pose"), "{msg}");
    assert!(msg.contains(" m beyond the arm range"), "{msg}");
    assert!(matches!(
        inverse_kinematics(&robot, &Pose::new(f64::NAN, 0.5, 0.0)),
        Err(Error::Input(InputError::NonFiniteInput { .. }))
    ));
    let mut q = [0.0; 4];
    assert!(inverse_kinematics_into(&robot, &x, &mut q).is_err());
    assert!(inverse_kinematics_into(&robot, &robot.home(), &mut q[..3]).is_err());
}

#[test]
fn round_trip_closure_residual() {
    for robot in [paper(), Robot::builtin("paper3").unwrap(), Robot::builtin("ring6").unwrap()] {
        let mut rng = Rng(7);
        for _ in 0..2000 {
            let x = random_pose(&robot, &mut rng, 0.15, 1e4);
            let r = closure_residual(&robot, &x);
            assert!(r < 1e-12, "{}: residual {r} at {x:?}", robot.name());
            let mut q = vec![0.0; robot.n_legs()];
            inverse_kinematics_into(&robot, &x, &mut q).unwrap();
            assert_eq!(q, inverse_kinematics(&robot, &x).unwrap().q1());
        }
    }
}

const H: f64 = 1e-6;

fn fd_jacobian(robot: &Robot, x: &Pose) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(robot.n_legs(), 3);
    for k in 0..3 {
        let mut e = Pose::zeros();
        e[k] = H;
        let qp = inverse_kinematics(robot, &(x + e)).unwrap().q1();
        let qm = inverse_kinematics(robot, &(x - e)).unwrap().q1();
        for i in 0..robot.n_legs() {
            j[(i, k)] = wrap_angle(qp[i] - qm[i]) / (2.0 * H);
        }
    }
    j
}

fn check_jacobians(robot: &Robot, x: &Pose, v: &Pose) {
    let tol = H.sqrt() * 1e-2; // about sqrt(h), scaled to the entries' size
    let j = jacobian(robot, x).unwrap();
    let jf = fd_jacobian(robot, x);
    let scale = 1.0 + j.abs().max();
    assert!((&j - &jf).abs().max() < tol * scale, "J1 {}\nvs\n{}", j, jf);
    // J1' by central differences along x(t) = x + v t.
    let jd = jacobian_dot(robot, x, v).unwrap();
    let jdf = (jacobian(robot, &(x + v * H)).unwrap() - jacobian(robot, &(x - v * H)).unwrap()) / (2.0 * H);
    let scale = 1.0 + jd.abs().max();
    assert!((&jd - &jdf).abs().max() < tol * scale, "J1' {}\nvs\n{}", jd, jdf);
    // Phi_Z and Phi_q1 against differences of f(Z, q1).
    let ik = inverse_kinematics(robot, x).unwrap();
    let mut z: Vec<f64> = vec![x.x, x.y, x.z];
    z.extend(ik.q2());
    let q = ik.q1();
    let n = robot.n_legs();
    let pz = phi_z(robot, &z).unwrap();
    let pq = phi_q1(robot, &q).unwrap();
    for k in 0..3 + n {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[k] += H;
        zm[k] -= H;
        let col = (loop_closure(robot, &zp, &q).unwrap() - loop_closure(robot, &zm, &q).unwrap()) / (2.0 * H);
        assert!((pz.column(k) - col).abs().max() < tol, "Phi_Z column {k}");
    }
    for k in 0..n {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[k] += H;
        qm[k] -= H;
        let col = (loop_closure(robot, &z, &qp).unwrap() - loop_closure(robot, &z, &qm).unwrap()) / (2.0 * H);
        assert!((pq.column(k) - col).abs().max() < tol, "Phi_q1 column {k}");
    }
    // Their time derivatives along a consistent motion: Z' from eq. (20) via q1' = J1 x'.
    let qd: Vec<f64> = (&j * Vector3::from(*v)).iter().copied().collect();
    let mut zd = vec![v.x, v.y, v.z];
    // phi_i' from the distal arm's rotation, by differences of the inverse kinematics.
    let q2p = inverse_kinematics(robot, &(x + v * H)).unwrap().q2();
    let q2m = inverse_kinematics(robot, &(x - v * H)).unwrap().q2();
    zd.extend((0..n).map(|i| wrap_angle(q2p[i] - q2m[i]) / (2.0 * H)));
    // Eq. (20) holds: Phi_Z Z' + Phi_q1 q1' = 0.
    let res = &pz * DVector::from_vec(zd.clone()) + &pq * DVector::from_vec(qd.clone());
    // The phi_i' above are central differences of the IK with H = 1e-6: their error (H^2 times a
    // third derivative that grows near a serial singularity, plus rounding / H) reached 3e-7 on
    // a random robot (seed 14096685775028386103, kept in the regressions file); the exact terms
    // of eq. (20) would leave ~1e-15.
    let zd_scale = 1.0 + zd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(res.norm() < 1e-6 * zd_scale, "eq. 20 residual {res}");
    let zs = |s: f64| -> Vec<f64> { z.iter().zip(&zd).map(|(a, b)| a + b * s).collect() };
    let qs = |s: f64| -> Vec<f64> { q.iter().zip(&qd).map(|(a, b)| a + b * s).collect() };
    let pzd = phi_z_dot(robot, &z, &zd).unwrap();
    let pzd_f = (phi_z(robot, &zs(H)).unwrap() - phi_z(robot, &zs(-H)).unwrap()) / (2.0 * H);
    assert!((&pzd - &pzd_f).abs().max() < tol, "Phi_Z'");
    let pqd = phi_q1_dot(robot, &q, &qd).unwrap();
    let pqd_f = (phi_q1(robot, &qs(H)).unwrap() - phi_q1(robot, &qs(-H)).unwrap()) / (2.0 * H);
    assert!((&pqd - &pqd_f).abs().max() < tol, "Phi_q1'");
}

#[test]
fn jacobians_match_finite_differences() {
    let mut rng = Rng(11);
    for robot in [paper(), Robot::builtin("paper3").unwrap(), Robot::builtin("ring5").unwrap()] {
        for _ in 0..200 {
            let x = random_pose(&robot, &mut rng, 0.12, 200.0);
            let v = Pose::new(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0));
            check_jacobians(&robot, &x, &v);
        }
    }
}

#[test]
fn second_order_drive_kinematics() {
    // q1'' = J1 x'' + J1' x', against second differences of the IK along a curved motion.
    let robot = paper();
    for t in [0.0, 0.3, 1.1] {
        let (x, v, a) = common::circle(&robot, 0.08, 2.0, t);
        let h = 1e-4;
        let q = |s: f64| inverse_kinematics(&robot, &common::circle(&robot, 0.08, 2.0, s).0).unwrap().q1();
        let (qp, q0, qm) = (q(t + h), q(t), q(t - h));
        let qdd = jacobian(&robot, &x).unwrap() * Vector3::from(a)
            + jacobian_dot(&robot, &x, &v).unwrap() * Vector3::from(v);
        for i in 0..4 {
            let fd = (wrap_angle(qp[i] - q0[i]) - wrap_angle(q0[i] - qm[i])) / (h * h);
            assert!((qdd[i] - fd).abs() < 1e-4 * (1.0 + fd.abs()), "leg {i}: {} vs {fd}", qdd[i]);
        }
    }
}

#[test]
fn conditioning_measures() {
    let robot = paper();
    let c = conditioning(&robot, &robot.home()).unwrap();
    assert!(c.condition_number >= 1.0 && c.condition_number.is_finite());
    // the allocation-free number is the same number
    for dx in [0.0, 0.05, -0.1] {
        let p = robot.home() + Pose::new(dx, dx / 2.0, dx);
        let full = conditioning(&robot, &p).unwrap().condition_number;
        assert_eq!(parakin::kinematics::condition_number(&robot, &p).unwrap().to_bits(), full.to_bits());
    }
    assert!((c.condition_number - c.sigma_max / c.sigma_min).abs() < 1e-9);
    // At home, each leg's arms meet at the angle phi - q = -2 acos(0.4 sqrt2 / 0.9).
    let s = (2.0 * (0.4 * 2f64.sqrt() / 0.9).acos()).sin().abs();
    for v in &c.leg_sine {
        assert!((v - s).abs() < 1e-12);
    }
    // The singular values agree with a dense SVD of the scaled J1.
    let mut j = jacobian(&robot, &robot.home()).unwrap();
    let l = robot.characteristic_length();
    for i in 0..4 {
        j[(i, 2)] /= l;
    }
    let sv = j.svd(false, false).singular_values;
    assert!((sv.max() - c.sigma_max).abs() < 1e-10 && (sv.min() - c.sigma_min).abs() < 1e-10);
    // Towards a stretched leg the conditioning degrades without bound, and stays a number.
    let mut last = c.condition_number;
    for k in 1..=6 {
        let reach = 0.9 - 10f64.powi(-k);
        let x = Pose::new(0.1 + reach / 2f64.sqrt(), 0.1 + reach / 2f64.sqrt(), 0.0);
        let c = conditioning(&robot, &x).unwrap();
        assert!(c.condition_number > last, "{k}: {} <= {last}", c.condition_number);
        // leg 1's arms: sin(2 acos(reach / 0.9))
        let expect = (2.0 * (reach / 0.9).acos()).sin();
        assert!((c.leg_sine[0] - expect).abs() < 1e-6 * (1.0 + 1.0 / expect), "{k}");
        last = c.condition_number;
    }
}

#[test]
fn serial_singularity_is_an_error_not_nan() {
    let robot = paper();
    // C1 exactly at l1 + l2 = 0.9 m from A1 on the x axis: leg 1 stretched.
    let x = Pose::new(1.0, 0.1, 0.0);
    let ik = leg_ik(&robot, 0, &x).unwrap();
    assert!((ik.b - nalgebra::Vector2::new(0.45, 0.0)).norm() < 1e-15);
    assert!(matches!(
        jacobian_row(&robot.legs()[0], 0, &ik),
        Err(Error::Kinematics(KinematicsError::SerialSingular { leg: 1 }))
    ));
    // Within rounding of a stretch (diagonal), J1 is huge but finite, or undefined: never NaN.
    let x = Pose::new(0.1 + 0.9 / 2f64.sqrt(), 0.1 + 0.9 / 2f64.sqrt(), 0.0);
    let c = conditioning(&robot, &x).unwrap();
    assert!(c.condition_number > 1e6 && !c.condition_number.is_nan() && c.leg_sine[0] < 1e-6);
    match jacobian(&robot, &x) {
        Ok(j) => assert!(j.iter().all(|v| v.is_finite())),
        Err(e) => {
            assert!(matches!(e, Error::Kinematics(KinematicsError::SerialSingular { leg: 1 })))
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: common::cases(64), ..ProptestConfig::default() })]

    /// Random valid robots of 3 to 6 legs at random reachable poses: IK closes the loop, and the
    /// analytic Jacobians agree with finite differences.
    #[test]
    fn random_robots_and_poses(seed in any::<u64>(), n in 3usize..=6) {
        let mut rng = Rng(seed);
        let robot = random_robot(n, &mut rng);
        let x = random_pose(&robot, &mut rng, 0.05, 200.0);
        prop_assert!(closure_residual(&robot, &x) < 1e-12);
        let v = Pose::new(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0));
        check_jacobians(&robot, &x, &v);
        // The robot file round-trips.
        prop_assert_eq!(Robot::from_toml_str(&robot.to_toml()).unwrap(), robot);
    }
}

#[test]
fn workspace_map_agrees_with_ik() {
    let robot = paper();
    let map = workspace_map(&robot, 0.2, 41, 36, 100.0);
    let mut rng = Rng(31);
    let (mut reach, mut out) = (0, 0);
    for _ in 0..400 {
        let (i, j) = ((rng.next_u64() % 41) as usize, (rng.next_u64() % 41) as usize);
        let x = Pose::new(map.xs[i], map.ys[j], 0.2);
        let ik = inverse_kinematics(&robot, &x);
        assert_eq!(map.condition[j][i].is_some(), ik.is_ok(), "at {x:?}");
        if let Some(c) = map.condition[j][i] {
            assert_eq!(c, conditioning(&robot, &x).unwrap().condition_number);
            reach += 1;
        } else {
            out += 1;
            assert_eq!(
                map.orientation_range[j][i] > 0.0,
                (0..36).any(|k| {
                    let p = Pose::new(x.x, x.y, -PI + k as f64 * std::f64::consts::TAU / 36.0);
                    inverse_kinematics(&robot, &p).is_ok()
                        && conditioning(&robot, &p).unwrap().condition_number <= 100.0
                })
            );
        }
    }
    assert!(reach > 50 && out > 50, "both kinds sampled: {reach} {out}");
    // The centre of the paper robot turns all the way round.
    assert!((map.orientation_range[20][20] - std::f64::consts::TAU).abs() < 1e-12);
}

/// The parallel map is the serial one, value for value.
#[test]
fn the_parallel_map_is_the_serial_one() {
    use parakin::kinematics::workspace_map_parallel;
    for name in ["paper", "ring5"] {
        let robot = Robot::builtin(name).unwrap();
        let serial = workspace_map(&robot, 0.1, 37, 24, 100.0);
        let rows = std::sync::atomic::AtomicUsize::new(0);
        let parallel = workspace_map_parallel(&robot, 0.1, 37, 24, 100.0, &|| {
            rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        });
        assert_eq!(serial, parallel, "{name}");
        assert_eq!(rows.into_inner(), 37, "{name}: one tick a row");
    }
}

/// A map reduced a block at a time is the whole map's blocks, each the worst of its points (the
/// largest condition number of the reachable ones, none when none is; the smallest range), the
/// partial blocks at the end included (37 = 12 x 3 + 1), with the reachable points counted on the
/// whole grid and one tick a grid row; with blocks of one it is the serial map, value for value.
#[test]
fn a_map_in_blocks_is_the_worst_of_each_block() {
    use parakin::kinematics::workspace_map_blocks;
    for name in ["paper", "ring5"] {
        let robot = Robot::builtin(name).unwrap();
        let whole = workspace_map(&robot, 0.1, 37, 24, 100.0);
        let (one, reachable) = workspace_map_blocks(&robot, 0.1, 37, 1, 24, 100.0, &|| ());
        assert_eq!(one, whole, "{name}: blocks of one are the serial map");
        assert_eq!(reachable, whole.condition.iter().flatten().filter(|c| c.is_some()).count());
        let rows = std::sync::atomic::AtomicUsize::new(0);
        let (blocks, reachable3) = workspace_map_blocks(&robot, 0.1, 37, 3, 24, 100.0, &|| {
            rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        });
        assert_eq!(rows.into_inner(), 37, "{name}: one tick a grid row");
        assert_eq!(reachable3, reachable, "{name}");
        assert_eq!((blocks.xs.len(), blocks.ys.len()), (13, 13), "{name}");
        let step = (whole.xs[36] - whole.xs[0]) / 36.0;
        for b in 0..13 {
            // the centre of a full block is its middle point
            assert!((blocks.xs[b] - (whole.xs[0] + step * (3 * b + 1) as f64)).abs() < 1e-12);
            assert!(
                (blocks.ys[b]
                    - (whole.ys[0] + step * 0.0 + (whole.ys[36] - whole.ys[0]) / 36.0 * (3 * b + 1) as f64))
                    .abs()
                    < 1e-12
            );
            for a in 0..13 {
                let points = || {
                    (3 * b..(3 * b + 3).min(37))
                        .flat_map(|j| (3 * a..(3 * a + 3).min(37)).map(move |i| (j, i)))
                };
                let worst = points()
                    .filter_map(|(j, i)| whole.condition[j][i])
                    .fold(None, |w: Option<f64>, c| Some(w.map_or(c, |w| w.max(c))));
                let least =
                    points().map(|(j, i)| whole.orientation_range[j][i]).fold(f64::INFINITY, f64::min);
                assert_eq!(blocks.condition[b][a], worst, "{name}: block ({a}, {b})");
                assert_eq!(blocks.orientation_range[b][a], least, "{name}: block ({a}, {b})");
            }
        }
        // the edge of the reach runs through blocks: one reachable where its middle point is not
        let edge = (0..13).any(|b| {
            (0..13).any(|a| {
                blocks.condition[b][a].is_some()
                    && whole.condition[(3 * b + 1).min(36)][(3 * a + 1).min(36)].is_none()
            })
        });
        assert!(edge, "{name}");
    }
}

/// The orientation range of every grid point, against the scan written out: each of the samples
/// tested by `condition_at_most` on its own pose (no shared sines, no point skipped as out of
/// reach at every orientation), for robots whose legs reach differently, at a resolution whose
/// grid passes close to the edges of the reach.
#[test]
fn the_orientation_range_is_the_plain_scans() {
    use parakin::kinematics::{condition_at_most, workspace_grid, workspace_row};
    for name in ["paper", "ring3", "ring7"] {
        let robot = Robot::builtin(name).unwrap();
        let (xs, ys) = workspace_grid(&robot, 61);
        let (samples, limit) = (48, 80.0);
        let step = std::f64::consts::TAU / samples as f64;
        let mut skipped_kinds = (0, 0);
        for &y in &ys {
            let (_, range) = workspace_row(&robot, 0.1, &xs, y, samples, limit);
            for (i, &x) in xs.iter().enumerate() {
                let count = (0..samples)
                    .filter(|&k| {
                        let p = Pose::new(x, y, -PI + k as f64 * step);
                        condition_at_most(&robot, &p, limit).is_ok_and(|ok| ok)
                    })
                    .count();
                assert_eq!(range[i], count as f64 * step, "{name} at ({x}, {y})");
                if count == 0 { skipped_kinds.0 += 1 } else { skipped_kinds.1 += 1 }
            }
        }
        assert!(skipped_kinds.0 > 100 && skipped_kinds.1 > 100, "{name}: {skipped_kinds:?}");
    }
}

/// The workspace's threshold test decides from eigenvalue bounds where they settle it: its
/// answer is the condition number's, for random poses (reachable or not, near singularities or
/// not) and thresholds on both sides of each pose's own condition number, down to 1e-12 from it.
#[test]
fn condition_at_most_answers_as_the_condition_number() {
    use parakin::kinematics::{condition_at_most, condition_number};
    let mut x: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut decided = 0;
    for name in ["paper", "paper3", "ring8"] {
        let robot = Robot::builtin(name).unwrap();
        for _ in 0..20_000 {
            let p = robot.home() + Pose::new(0.5 * next() - 0.25, 0.5 * next() - 0.25, 6.3 * next() - 3.15);
            let exact = condition_number(&robot, &p);
            let c = match &exact {
                Ok(c) => *c,
                Err(_) => {
                    assert!(condition_at_most(&robot, &p, 100.0).is_err(), "{name} {p:?}");
                    continue;
                }
            };
            for max in
                [1.0, 2.0, 10.0, 100.0, 1e4, c, c * (1.0 + 1e-12), c * (1.0 - 1e-12), c * 1.01, c / 1.01]
            {
                assert_eq!(condition_at_most(&robot, &p, max).unwrap(), c <= max, "{name} {p:?} {c} {max}");
                decided += 1;
            }
        }
    }
    assert!(decided > 100_000, "{decided}");
}

/// x' from the drives read (`pose_velocity_seen`): with every drive, `pose_velocity`'s x' to
/// rounding; without any one drive of a redundant robot, still the x' that made the drive
/// velocities (q1' = J1 x', eq. 23: the rows kept determine it), whatever the unread drive's
/// value; with fewer than three drives, singular.
#[test]
fn pose_velocity_from_the_drives_read() {
    let mut rng = Rng(0x5eed_0fd1_ed00);
    let mut robots: Vec<Robot> =
        ["paper", "ring8", "paper3"].iter().map(|n| Robot::builtin(n).unwrap()).collect();
    robots.extend((0..6).map(|k| random_robot(4 + k % 3, &mut rng)));
    for robot in &robots {
        let n = robot.n_legs();
        for _ in 0..50 {
            let x = random_pose(robot, &mut rng, 0.05, 50.0);
            let v = Pose::new(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0));
            let j = jacobian(robot, &x).unwrap();
            let dq: Vec<f64> = (0..n).map(|i| (j.row(i) * v)[0]).collect();
            let all = pose_velocity_seen(robot, &x, &dq, |_| true).unwrap();
            let plain = pose_velocity(robot, &x, &dq).unwrap();
            assert!((all - plain).norm() <= 1e-12 * (1.0 + v.norm()), "{}: {all} vs {plain}", robot.name());
            assert!((all - v).norm() <= 1e-9 * (1.0 + v.norm()), "{}", robot.name());
            if n > 3 {
                for out in 0..n {
                    let mut bad = dq.clone();
                    bad[out] = f64::NAN;
                    let got = pose_velocity_seen(robot, &x, &bad, |i| i != out).unwrap();
                    assert!(
                        (got - v).norm() <= 1e-9 * (1.0 + v.norm()),
                        "{} without {out}: {got} vs {v}",
                        robot.name()
                    );
                }
            }
            // readings no pose explains (noise on every drive): the least-squares x' of the rows
            // kept, against an SVD solve of J1 without the row
            if n > 3 {
                let noisy: Vec<f64> = dq.iter().map(|v| v + rng.uniform(-0.05, 0.05)).collect();
                for out in 0..n {
                    let rows: Vec<usize> = (0..n).filter(|&i| i != out).collect();
                    let js = DMatrix::from_fn(n - 1, 3, |r, c| j[(rows[r], c)]);
                    let b = DVector::from_iterator(n - 1, rows.iter().map(|&i| noisy[i]));
                    let want = js.svd(true, true).solve(&b, 1e-14).unwrap();
                    let got = pose_velocity_seen(robot, &x, &noisy, |i| i != out).unwrap();
                    let err = (got - Vector3::new(want[0], want[1], want[2])).norm();
                    assert!(
                        err <= 1e-8 * (1.0 + want.norm()),
                        "{} without {out}: {got} vs {want}",
                        robot.name()
                    );
                }
            }
            // three rows is the least
            assert_eq!(pose_velocity_seen(robot, &x, &dq, |i| i < 2), Err(PinvError::Singular));
        }
    }
}
