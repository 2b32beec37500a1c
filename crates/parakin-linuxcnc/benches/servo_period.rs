//! The module's work per servo period: `kinematicsForward` warm-started (Newton's method on the
//! loop closure, eqs. 17-19), the fault detector (`newton-fdi`) and `kinematicsInverse`, beside a
//! genhexkins-style generic Newton (LinuxCNC's hexapod kinematics: the inverse kinematics
//! iterated with a Jacobian of finite differences, least squares over the four joints), run in
//! the same process on the same joints.
//!
//! `cargo bench -p parakin-linuxcnc --bench servo_period`

use criterion::{Criterion, criterion_group, criterion_main};
use parakin::kinematics::inverse_kinematics_into;
use parakin::{Pose, Robot};
use parakin_linuxcnc::{DEG, Kins};
use std::hint::black_box;

fn circle(k: usize) -> [f64; 3] {
    let t = k as f64 * 0.001;
    [500.0 + 40.0 * (2.0 * t).cos(), 500.0 + 40.0 * (2.0 * t).sin(), 10.0 * t.sin()]
}

/// genhexkins' scheme on this robot: x <- x + (J^T J)^-1 J^T (q - IK(x)), J by forward
/// differences of the inverse kinematics, until the step is below 1e-12 (at most 50 steps).
fn generic_newton(robot: &Robot, q: &[f64; 4], start: Pose) -> Pose {
    let mut x = start;
    let (mut f, mut g) = ([0.0; 4], [0.0; 4]);
    for _ in 0..50 {
        if inverse_kinematics_into(robot, &x, &mut f).is_err() {
            return x;
        }
        let mut j = nalgebra::Matrix4x3::zeros();
        for c in 0..3 {
            let mut d = Pose::zeros();
            d[c] = 1e-7;
            if inverse_kinematics_into(robot, &(x + d), &mut g).is_err() {
                return x;
            }
            for i in 0..4 {
                j[(i, c)] = wrap(g[i] - f[i]) / 1e-7;
            }
        }
        let e = nalgebra::Vector4::from_fn(|i, _| wrap(q[i] - f[i]));
        let Some(step) = (j.transpose() * j).try_inverse().map(|m| m * j.transpose() * e) else { return x };
        x += step;
        if step.norm() < 1e-12 {
            break;
        }
    }
    x
}

/// An angle difference in (-pi, pi].
fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * (a / t).round()
}

fn bench(c: &mut Criterion) {
    let robot = Robot::builtin("paper").unwrap();
    let mut kins = Kins::new(robot.clone(), 0.001, 65536).unwrap();
    let n = 1000;
    let mut joints = Vec::with_capacity(n);
    for k in 0..n {
        let mut q = [0.0; 4];
        kins.inverse(&circle(k), &mut q).unwrap();
        joints.push(q);
    }
    let mut g = c.benchmark_group("servo period");
    let mut k = 0;
    let mut w = circle(0);
    g.bench_function("kinematicsForward (warm Newton)", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            kins.forward(black_box(&joints[k]), &mut w).unwrap();
        });
    });
    g.bench_function("fault detector (newton-fdi)", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            black_box(kins.fdi(black_box(&joints[k])).unwrap());
        });
    });
    let mut q = [0.0; 4];
    g.bench_function("kinematicsInverse", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            kins.inverse(black_box(&circle(k)), &mut q).unwrap();
        });
    });
    let rad: Vec<[f64; 4]> = joints.iter().map(|q| q.map(|v| v / DEG)).collect();
    let mut x = Pose::new(0.54, 0.5, 0.0);
    // the peer converges to the same pose
    let check = generic_newton(&robot, &rad[10], Pose::new(0.54, 0.5, 0.0));
    let mut w10 = circle(0);
    kins.forward(&joints[10], &mut w10).unwrap();
    assert!(
        (check.x * 1000.0 - w10[0]).abs() < 1e-6 && (check.z * DEG - w10[2]).abs() < 1e-6,
        "{check:?} against {w10:?}"
    );
    g.bench_function("peer: genhexkins-style generic Newton (warm)", |b| {
        b.iter(|| {
            k = (k + 1) % n;
            x = generic_newton(&robot, black_box(&rad[k]), x);
        });
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
