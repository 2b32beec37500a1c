//! Criterion benchmarks of the real-time operations; `parakin bench` prints the same set
//! with worst cases. The peer (Levenberg–Marquardt on the same problem) runs in the same process.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DVector, Vector3};
use parakin::Robot;
use parakin::direct::{
    DirectKinematics, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions, Newton, NewtonOptions,
    NewtonReduced, Sample,
};
use parakin::kinematics::{inverse_kinematics, inverse_kinematics_into, jacobian_into};
use parakin_cli::bench::Fixture;
use parakin_cli::bench::peers::LmProblem;

fn kinematics(c: &mut Criterion) {
    let robot = Robot::builtin("paper").unwrap();
    let fx = Fixture::new(&robot, 1000);
    let m = fx.poses.len();
    let mut q = vec![0.0; 4];
    let mut i = 0;
    c.bench_function("ik", |b| {
        b.iter(|| {
            i = (i + 1) % m;
            let _ = inverse_kinematics_into(&robot, black_box(&fx.poses[i]), &mut q);
        })
    });
    let mut rows = vec![Vector3::zeros(); 4];
    c.bench_function("jacobian", |b| {
        b.iter(|| {
            i = (i + 1) % m;
            let _ = jacobian_into(&robot, black_box(&fx.poses[i]), &mut rows);
        })
    });
    let mut fb = Feedback::new(robot.clone(), FeedbackOptions::default()).unwrap();
    let mut ff = Feedforward::new(robot.clone(), FeedforwardOptions::default()).unwrap();
    for (name, est) in
        [("feedback_step", &mut fb as &mut dyn DirectKinematics), ("feedforward_step", &mut ff)]
    {
        est.reset(fx.poses[0], &fx.q[0]);
        let mut k = 0;
        c.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                if k == m {
                    k = 1;
                    est.reset(fx.poses[0], &fx.q[0]);
                }
                let s = Sample { q: &fx.q[k], dq: None, ddq: None, desired: Some(fx.poses[k]), missed: 0 };
                black_box(est.step(&s))
            })
        });
    }
    let mut newton = Newton::new(robot.clone(), NewtonOptions::default());
    let mut reduced = NewtonReduced::new(robot.clone(), NewtonOptions::default());
    let home = robot.home();
    c.bench_function("newton_warm", |b| {
        b.iter(|| {
            i = 1 + (i + 1) % (m - 1);
            black_box(newton.solve(&fx.q[i], &fx.poses[i - 1]))
        })
    });
    c.bench_function("newton_home", |b| {
        b.iter(|| {
            i = (i + 1) % m;
            black_box(newton.solve(&fx.q[i], &home))
        })
    });
    c.bench_function("newton_x_warm", |b| {
        b.iter(|| {
            i = 1 + (i + 1) % (m - 1);
            black_box(reduced.solve(&fx.q[i], &fx.poses[i - 1]))
        })
    });
    let starts: Vec<DVector<f64>> = (0..m)
        .map(|k| {
            let x = fx.poses[k.saturating_sub(1)];
            let mut z = vec![x.x, x.y, x.z];
            z.extend(inverse_kinematics(&robot, &x).unwrap().q2());
            DVector::from_vec(z)
        })
        .collect();
    c.bench_function("newton_warm_lm_peer", |b| {
        b.iter(|| {
            i = 1 + (i + 1) % (m - 1);
            let p = LmProblem { robot: &robot, q: fx.q[i].clone(), z: starts[i].clone() };
            black_box(
                LevenbergMarquardt::new().with_ftol(1e-14).with_xtol(1e-14).with_gtol(1e-14).minimize(p),
            )
        })
    });
}

fn legs(c: &mut Criterion) {
    let mut group = c.benchmark_group("feedback_step_by_legs");
    for n in 3..=8 {
        let robot = Robot::builtin(&format!("ring{n}")).unwrap();
        let fx = Fixture::new(&robot, 500);
        let mut fb = Feedback::new(robot.clone(), FeedbackOptions::default()).unwrap();
        fb.reset(fx.poses[0], &fx.q[0]);
        let mut k = 0;
        group.bench_function(format!("n{n}"), |b| {
            b.iter(|| {
                k += 1;
                if k == fx.poses.len() {
                    k = 1;
                    fb.reset(fx.poses[0], &fx.q[0]);
                }
                black_box(fb.step(&Sample { q: &fx.q[k], ..Default::default() }))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kinematics, legs);
criterion_main!(benches);
