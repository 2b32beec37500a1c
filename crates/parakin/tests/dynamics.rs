//! The dynamics (issue 5): eq. (2) against the DAE of eq. (1), inverse against forward dynamics,
//! energy conservation, and the linearisation against finite differences.

mod common;

use common::{Rng, random_pose};
use nalgebra::DVector;
use parakin::dynamics::*;
use parakin::{Pose, Robot};

fn frictionless(robot: &Robot) -> Robot {
    let text = robot.to_toml().replace("friction = 0.02", "friction = 0.0");
    Robot::from_toml_str(&text).unwrap()
}

fn random_state(robot: &Robot, rng: &mut Rng) -> State {
    State {
        pose: random_pose(robot, rng, 0.1, 100.0),
        velocity: Pose::new(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), rng.uniform(-1.0, 1.0)),
    }
}

#[test]
fn eq2_matches_the_dae_with_lagrange_multipliers() {
    let robot = Robot::from_toml_str(
        &Robot::builtin("paper").unwrap().to_toml().replace("gravity = [0.0, 0.0]", "gravity = [0.0, -9.81]"),
    )
    .unwrap();
    let dynamics = Dynamics::new(robot.clone());
    let mut rng = Rng(21);
    for _ in 0..40 {
        let x = random_state(&robot, &mut rng);
        let u: Vec<f64> = (0..4).map(|_| rng.uniform(-3.0, 3.0)).collect();
        let ydd = dynamics.forward(&x, &u).unwrap();
        // gamma = (d/dt Phi_s) s', independently by a central difference of Phi_s along s'.
        let bm = dynamics.body_motion(&x).unwrap();
        let sd = &bm.r * DVector::from_column_slice(x.velocity.as_slice());
        let h = 1e-6;
        let gamma = (dynamics.constraint_jacobian(&(&bm.s + &sd * h))
            - dynamics.constraint_jacobian(&(&bm.s - &sd * h)))
            / (2.0 * h)
            * &sd;
        // The state is consistent: f(s) = 0 and Phi_s s' = 0.
        assert!(dynamics.constraints(&bm.s).norm() < 1e-13);
        assert!((dynamics.constraint_jacobian(&bm.s) * &sd).norm() < 1e-12);
        let (sdd, _lambda) = dynamics.dae_accelerations(&x, &u, &gamma).unwrap();
        // The platform's angle and the centre E: theta_P'' = psi'', and E'' from the com's.
        assert!((sdd[2] - ydd.z).abs() < 1e-6 * (1.0 + ydd.z.abs()), "{} vs {}", sdd[2], ydd.z);
        // com = E (paper robot: c_P = 0), so x_P'' = x''
        assert!(
            (sdd[0] - ydd.x).abs() < 1e-6 * (1.0 + ydd.norm())
                && (sdd[1] - ydd.y).abs() < 1e-6 * (1.0 + ydd.norm())
        );
        // And every body: s'' = R y'' + R' y'.
        let from_eq2 = &bm.r * DVector::from_column_slice(ydd.as_slice()) + &bm.bias;
        assert!((&sdd - &from_eq2).amax() < 1e-6 * (1.0 + from_eq2.amax()));
    }
}

#[test]
fn inverse_dynamics_round_trips_through_forward() {
    for name in ["paper", "paper3", "ring5"] {
        let robot = Robot::builtin(name).unwrap();
        let dynamics = Dynamics::new(robot.clone());
        let mut rng = Rng(5);
        for _ in 0..50 {
            let x = random_state(&robot, &mut rng);
            let a = Pose::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-5.0, 5.0));
            for dist in [Distribution::MinimumNorm, Distribution::Preloaded(1.0), Distribution::Optimal] {
                let u = dynamics.inverse(&x, &a, dist).unwrap();
                let back = dynamics.forward(&x, &u).unwrap();
                assert!((back - a).norm() < 1e-9 * (1.0 + a.norm()), "{name} {dist:?}: {back:?} vs {a:?}");
            }
            // The minimum-norm torques are the smallest: preloading adds a null-space component.
            let um = dynamics.inverse(&x, &a, Distribution::MinimumNorm).unwrap();
            let up = dynamics.inverse(&x, &a, Distribution::Preloaded(1.0)).unwrap();
            let norm = |u: &[f64]| u.iter().map(|v| v * v).sum::<f64>();
            assert!(norm(&um) <= norm(&up) + 1e-12);
            if robot.n_legs() == 3 {
                assert!(um.iter().zip(&up).all(|(a, b)| (a - b).abs() < 1e-12));
            }
        }
    }
}

/// The optimal split (`Distribution::Optimal`) against a scan of the null-space line: it gives
/// the same wrench as the minimum-norm split (J1^T u equal to 1e-9), is the minimum-norm split
/// where that is within every drive's limit, is otherwise the torques of least norm within the
/// limits (none nearer the minimum-norm ones on the line is), and where no split is within them,
/// has the least largest |u_i| / limit_i a fine scan finds. With one drive at half the others'
/// limit, it reaches accelerations the minimum-norm split cannot.
#[test]
fn the_optimal_split_is_the_least_norm_within_the_limits() {
    let base = Robot::builtin("paper").unwrap();
    let mut file = base.to_file();
    file.leg[1].torque_limit = Some(0.5 * base.legs()[1].dynamics.torque_limit);
    let robot = Robot::from_file(&file).unwrap();
    let dynamics = Dynamics::new(robot.clone());
    let limits: Vec<f64> = robot.legs().iter().map(|l| l.dynamics.torque_limit).collect();
    let peak = |u: &[f64]| u.iter().zip(&limits).map(|(u, l)| u.abs() / l).fold(0.0, f64::max);
    let mut rng = Rng(31);
    let (mut within, mut rescued, mut beyond) = (0, 0, 0);
    for _ in 0..400 {
        let x = random_state(&robot, &mut rng);
        let scale = rng.uniform(0.5, 40.0);
        let a = Pose::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-3.0, 3.0)) * scale;
        let um = dynamics.inverse(&x, &a, Distribution::MinimumNorm).unwrap();
        let uo = dynamics.inverse(&x, &a, Distribution::Optimal).unwrap();
        let back = dynamics.forward(&x, &uo).unwrap();
        assert!((back - a).norm() < 1e-9 * (1.0 + a.norm()), "{back:?} vs {a:?}");
        // the null-space direction: what separates the two splits
        let d: Vec<f64> = uo.iter().zip(&um).map(|(o, m)| o - m).collect();
        let lambda = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if peak(&um) <= 1.0 {
            within += 1;
            assert!(lambda < 1e-12, "within the limits the minimum-norm split stands: {um:?} vs {uo:?}");
            continue;
        }
        // a scan along the line through the minimum-norm torques in the direction of the change
        // (or of any null-space vector where there is none)
        let z: Vec<f64> = if lambda > 1e-12 {
            d.iter().map(|v| v / lambda).collect()
        } else {
            let u2 = dynamics.inverse(&x, &a, Distribution::Preloaded(1.0)).unwrap();
            let z: Vec<f64> = u2.iter().zip(&um).map(|(p, m)| p - m).collect();
            let n = z.iter().map(|v| v * v).sum::<f64>().sqrt();
            z.iter().map(|v| v / n).collect()
        };
        let at = |l: f64| -> Vec<f64> { um.iter().zip(&z).map(|(m, z)| m + l * z).collect() };
        let scan_best = (-20000..=20000).map(|k| peak(&at(k as f64 * 1e-3))).fold(f64::INFINITY, f64::min);
        if peak(&uo) <= 1.0 + 1e-9 {
            rescued += 1;
            // the least norm within the limits: a step of 1e-6 towards the minimum-norm torques
            // leaves them
            let closer = at(lambda - 1e-6);
            assert!(peak(&closer) > 1.0 - 1e-12 || lambda < 1e-6, "{uo:?} is not the nearest");
        } else {
            beyond += 1;
            assert!(scan_best > 1.0 - 1e-6, "the scan found a split within the limits: {scan_best}");
            assert!(peak(&uo) <= scan_best + 1e-6, "{} against the scan's {scan_best}", peak(&uo));
        }
    }
    eprintln!(
        "optimal split: {within} within the limits as minimum norm, {rescued} brought within, {beyond} beyond any split"
    );
    assert!(within > 20 && rescued > 20 && beyond > 20, "{within} {rescued} {beyond}");
}

#[test]
fn unforced_frictionless_motion_conserves_energy() {
    let robot = frictionless(&Robot::builtin("paper").unwrap());
    let dynamics = Dynamics::new(robot.clone());
    let mut x = State { pose: Pose::new(0.5, 0.5, 0.0), velocity: Pose::new(0.05, -0.03, 0.2) };
    let e0 = dynamics.kinetic_energy(&x).unwrap();
    let u = [0.0; 4];
    let h = 2e-4;
    let mut worst: f64 = 0.0;
    for _ in 0..5000 {
        x = rk4_step(&dynamics, &x, &u, h).unwrap();
        worst = worst.max((dynamics.kinetic_energy(&x).unwrap() - e0).abs() / e0);
    }
    eprintln!("relative energy drift over 1 s: {worst:e}");
    assert!(worst < 1e-9, "{worst}");
    assert!((x.pose - Pose::new(0.5, 0.5, 0.0)).norm() > 0.01, "it moved");
    // With friction, energy decreases.
    let robot = Robot::builtin("paper").unwrap();
    let d2 = Dynamics::new(robot.clone());
    let mut y = State { pose: Pose::new(0.5, 0.5, 0.0), velocity: Pose::new(0.05, -0.03, 0.2) };
    for _ in 0..1000 {
        y = rk4_step(&d2, &y, &u, h).unwrap();
    }
    assert!(d2.kinetic_energy(&y).unwrap() < 0.99 * e0);
    // With gravity, kinetic plus potential energy is conserved.
    let robot = Robot::from_toml_str(
        &frictionless(&Robot::builtin("paper").unwrap())
            .to_toml()
            .replace("gravity = [0.0, 0.0]", "gravity = [0.0, -9.81]"),
    )
    .unwrap();
    let d3 = Dynamics::new(robot.clone());
    let mut z = State { pose: Pose::new(0.5, 0.5, 0.0), velocity: Pose::zeros() };
    let total = |s: &State| d3.kinetic_energy(s).unwrap() + d3.potential_energy(s).unwrap();
    let e0 = total(&z);
    for _ in 0..1000 {
        z = rk4_step(&d3, &z, &u, h).unwrap();
    }
    assert!(z.velocity.norm() > 0.1, "it falls");
    assert!((total(&z) - e0).abs() < 1e-9 * d3.kinetic_energy(&z).unwrap());
}

#[test]
fn linearisation_matches_finite_differences() {
    let robot = Robot::builtin("paper").unwrap();
    let dynamics = Dynamics::new(robot.clone());
    let mut rng = Rng(17);
    for _ in 0..20 {
        let x = random_state(&robot, &mut rng);
        let u: Vec<f64> = (0..4).map(|_| rng.uniform(-2.0, 2.0)).collect();
        let (a, b) = dynamics.linearize(&x, &u).unwrap();
        let f = |x: &State, u: &[f64]| {
            let d = dynamics.state_derivative(x, u).unwrap();
            [d.pose.x, d.pose.y, d.pose.z, d.velocity.x, d.velocity.y, d.velocity.z]
        };
        let h = 1e-6;
        for k in 0..6 {
            let mut xp = x;
            let mut xm = x;
            if k < 3 {
                xp.pose[k] += h;
                xm.pose[k] -= h;
            } else {
                xp.velocity[k - 3] += h;
                xm.velocity[k - 3] -= h;
            }
            let (fp, fm) = (f(&xp, &u), f(&xm, &u));
            for r in 0..6 {
                let fd = (fp[r] - fm[r]) / (2.0 * h);
                assert!((a[(r, k)] - fd).abs() < 1e-3 * (1.0 + fd.abs()), "A[{r},{k}] {} vs {fd}", a[(r, k)]);
            }
        }
        for i in 0..4 {
            let mut up = u.clone();
            let mut um = u.clone();
            up[i] += 1e-3;
            um[i] -= 1e-3;
            let (fp, fm) = (f(&x, &up), f(&x, &um));
            for r in 0..6 {
                let fd = (fp[r] - fm[r]) / 2e-3;
                assert!((b[(r, i)] - fd).abs() < 1e-9 * (1.0 + fd.abs()), "B[{r},{i}]");
            }
        }
    }
}
