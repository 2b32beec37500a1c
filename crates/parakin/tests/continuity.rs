//! The planned acceleration is continuous as the samples see it: on CAM-like runs of short moves
//! (generated here), on the corpus of real programs (tests/gcode-corpus) and on the demo, the
//! acceleration changes between two samples at Ts by at most accel, and the same plan read at
//! Ts / 10 changes by at most a tenth of that between its samples: a continuous change shrinks
//! ten times, a step would not. Programmed curvature jumps (a line into an arc, tangent) are the
//! exception the plan lists, limited by `accel` as before.

mod common;

use common::Rng;
use nalgebra::Vector2;
use parakin::checks::check_gcode;
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::*;
use parakin::{Pose, Robot};

/// The largest changes of the acceleration in the plane that `plan` makes, outside the periods
/// that hold one of its curvature jumps: (between samples at Ts, between samples at Ts / 10)
/// with the time where each is largest.
fn largest_changes(plan: &Plan) -> ((f64, f64), (f64, f64)) {
    let ts = plan.ts;
    let jumps: Vec<f64> = plan.curvature_jumps().iter().map(|j| j.t).collect();
    let holds_jump = |t0: f64, t1: f64| jumps.iter().any(|&t| t >= t0 - 1e-9 && t <= t1 + 1e-9);
    let (mut coarse, mut fine) = ((0.0, 0.0), (0.0, 0.0));
    let mut last = plan.sample(0).acceleration.xy();
    for k in 0..plan.total_samples() {
        let (t0, t1) = (k as f64 * ts, (k + 1) as f64 * ts);
        if holds_jump(t0, t1) {
            last = plan.sample(k + 1).acceleration.xy();
            continue;
        }
        let next = plan.sample(k + 1).acceleration.xy();
        let d = (next - last).norm();
        if d > coarse.0 {
            coarse = (d, t0);
        }
        let mut a = last;
        for q in 1..=10 {
            let b = plan.at(t0 + ts * q as f64 / 10.0).acceleration.xy();
            let d = (b - a).norm();
            if d > fine.0 {
                fine = (d, t0);
            }
            a = b;
        }
        last = next;
    }
    (coarse, fine)
}

/// Asserts what the module's text says, of `plan` under `accel`.
fn assert_continuous(name: &str, plan: &Plan, accel: f64) {
    let ((coarse, tc), (fine, tf)) = largest_changes(plan);
    let bound = accel * 1.02;
    assert!(
        coarse <= bound,
        "{name}: the acceleration changes by {coarse} m/s^2 in one period at t = {tc} s"
    );
    assert!(fine <= bound / 10.0, "{name}: by {fine} m/s^2 in a tenth of a period at t = {tf} s (a step)");
}

/// A CAM-like program: runs of G1 moves 0.4-3 mm long turning by 2-10 degrees (the contour of a
/// part, rounded to 4 decimals as CAM output is), some arcs among them, rapids between the runs.
fn cam_program(rng: &mut Rng, feed_mm_min: f64) -> String {
    let mut text = String::from("G21 G90 G64 P0.1\nG0 X0 Y0\n");
    let (mut x, mut y, mut heading) = (0.0_f64, 0.0_f64, 0.0_f64);
    for run in 0..3 {
        text += &format!("G1 F{feed_mm_min}\n");
        for _ in 0..60 {
            let len = rng.uniform(0.4, 3.0);
            let turn = rng.uniform(2.0, 10.0).to_radians();
            heading += if rng.next_u64().is_multiple_of(4) { -turn } else { turn };
            if (x + len * heading.cos()).abs() > 30.0 || (y + len * heading.sin()).abs() > 30.0 {
                heading += std::f64::consts::PI;
            }
            if rng.next_u64().is_multiple_of(15) {
                // an arc tangent to the run: a quarter of a circle of radius 2-5 mm, to the left
                let r = rng.uniform(2.0, 5.0);
                let (cx, cy) = (x - r * heading.sin(), y + r * heading.cos());
                heading += std::f64::consts::FRAC_PI_2;
                let (ex, ey) = (cx + r * heading.sin(), cy - r * heading.cos());
                text += &format!("G3 X{ex:.4} Y{ey:.4} I{:.4} J{:.4}\n", cx - x, cy - y);
                (x, y) = (ex, ey);
            } else {
                x += len * heading.cos();
                y += len * heading.sin();
                text += &format!("G1 X{x:.4} Y{y:.4}\n");
            }
        }
        if run < 2 {
            x = rng.uniform(-20.0, 20.0);
            y = rng.uniform(-20.0, 20.0);
            text += &format!("G0 X{x:.4} Y{y:.4}\n");
        }
    }
    text + "M2\n"
}

fn gcode_plan(src: &str, limits: Limits, ts: f64) -> Plan {
    let o = GcodeOptions::at(Vector2::new(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), limits);
    let program = parse(src, &o).unwrap();
    Plan::new(&program.path, ts).unwrap()
}

#[test]
fn cam_like_runs_of_short_moves_keep_the_acceleration_continuous() {
    for seed in 0..6u64 {
        let mut rng = Rng(0xca11_0000 + seed);
        // the feeds of a finishing pass (0.06 m/s) and of a rough one (0.2 m/s)
        let feed = [3600.0, 12000.0][(seed % 2) as usize];
        let src = cam_program(&mut rng, feed);
        let tolerance = [1e-4, 1e-5, 5e-4][(seed % 3) as usize];
        for ts in [0.002, 0.001] {
            let limits = Limits { tolerance, ..Limits::default() };
            let plan = gcode_plan(&src, limits, ts);
            assert!(plan.summary.blends > 100, "seed {seed}: {} blends", plan.summary.blends);
            assert_continuous(&format!("seed {seed}, Ts {ts}"), &plan, limits.accel);
        }
    }
}

#[test]
fn the_demo_keeps_its_acceleration_continuous_but_at_its_curvature_jump() {
    for ts in [0.01, 0.002, 0.0005] {
        let plan = Plan::new(&demo_path(), ts).unwrap();
        assert_eq!(plan.curvature_jumps().len(), 1);
        assert_continuous(&format!("demo at Ts {ts}"), &plan, demo_path().limits.accel);
    }
}

#[test]
fn the_corpus_keeps_its_acceleration_continuous() {
    let robot = Robot::builtin("paper").unwrap();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/gcode-corpus");
    let mut files: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let mut seen = 0;
    for path in files {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.ends_with(".md") || name.starts_with("err-") {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let limits = Limits { tolerance: 1e-4, ..Limits::default() };
        // placed at the robot's home with scale 1, 0.5 or 0.2: the first that fits
        let fitting = [1.0, 0.5, 0.2].into_iter().find_map(|scale| {
            let mut o = GcodeOptions::at(Vector2::new(0.5, 0.5), robot.home(), limits);
            o.scale = scale;
            check_gcode(&src, &o, &robot).ok().map(|_| o)
        });
        let Some(o) = fitting else { continue };
        let program = parse(&src, &o).unwrap();
        let plan = Plan::new(&program.path, 0.002).unwrap();
        assert_continuous(&name, &plan, limits.accel);
        seen += 1;
    }
    assert!(seen >= 12, "{seen} programs planned");
}

/// `Plan::at` between the samples agrees with the samples at them.
#[test]
fn the_plan_between_samples_meets_its_samples() {
    let plan = Plan::new(&demo_path(), 0.002).unwrap();
    for k in (0..plan.total_samples()).step_by(37) {
        let (a, b) = (plan.sample(k), plan.at(k as f64 * 0.002));
        assert!((a.pose - b.pose).norm() < 1e-12 && (a.acceleration - b.acceleration).norm() < 1e-9, "k {k}");
    }
}
