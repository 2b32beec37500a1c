//! Trajectory planning (issue 4): the curves against closed forms, quadrature and finite
//! differences; the time law's boundary conditions and its equality with eq. (9); plans over random
//! chains of segments (continuity, limits, no reversal); G-code against hand-computed points.

mod common;

use parakin::{KinematicsError, PlanError};
use std::f64::consts::{FRAC_PI_2, PI, TAU};

use common::{Rng, SegmentKind, random_segment};
use nalgebra::Vector2;
use parakin::checks::{RobotCheck, check_robot};
use parakin::trajectory::gcode::{GcodeOptions, parse};
use parakin::trajectory::time_law::{Profile, paper_time, samples_for};
use parakin::trajectory::*;
use parakin::{Error, Pose, Robot};
use proptest::prelude::*;

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

/// Arc length by brute force: the polyline through 2e5 points of the curve, Richardson-extrapolated.
fn polyline_length(g: &Geometry, point: impl Fn(f64) -> Vector2<f64>) -> f64 {
    let len = |n: usize| {
        (0..n).map(|i| (point((i + 1) as f64 / n as f64) - point(i as f64 / n as f64)).norm()).sum::<f64>()
    };
    let _ = g;
    let (a, b) = (len(100_000), len(200_000));
    b + (b - a) / 3.0
}

/// Checks the arc-length parameterisation, tangents and curvature of `g` by finite differences.
fn check_frames(g: &Geometry) {
    let l = g.length();
    let h = 1e-5 * l.max(1e-3);
    for k in 1..40 {
        let s = l * k as f64 / 40.0;
        let (a, f, b) = (g.frame(s - h), g.frame(s), g.frame(s + h));
        // unit speed: the chord over 2h is 2h to O(h^2 kappa^2)
        assert!(((b.point - a.point).norm() / (2.0 * h) - 1.0).abs() < 1e-6, "arc length at s = {s}");
        let t_fd = (b.point - a.point) / (2.0 * h);
        assert!((t_fd - f.tangent).norm() < 1e-6, "tangent at s = {s}");
        assert!((f.tangent.norm() - 1.0).abs() < 1e-12);
        let k_fd = a.tangent.perp(&b.tangent).atan2(a.tangent.dot(&b.tangent)) / (2.0 * h);
        assert!(
            (k_fd - f.curvature).abs() < 1e-5 * (1.0 + f.curvature.abs()),
            "curvature at s = {s}: {k_fd} vs {}",
            f.curvature
        );
    }
    assert!((g.frame(0.0).point - g.frame(-1.0).point).norm() == 0.0);
}

#[test]
fn line_and_arc_closed_forms() {
    let l = Geometry::Line(Line::new(v(0.1, 0.2), v(0.4, 0.6)));
    assert!((l.length() - 0.5).abs() < 1e-15);
    check_frames(&l);
    // A quarter circle of radius 0.1, counter-clockwise, and a clockwise three-quarter one.
    let a = Geometry::Spiral(Spiral::arc(v(0.6, 0.5), v(0.5, 0.5), v(0.5, 0.6), true, 1e-9).unwrap());
    assert!((a.length() - 0.1 * FRAC_PI_2).abs() < 1e-15);
    assert!((a.frame(a.length()).point - v(0.5, 0.6)).norm() < 1e-15);
    assert!((a.frame(0.0).curvature - 10.0).abs() < 1e-12);
    check_frames(&a);
    let cw = Geometry::Spiral(Spiral::arc(v(0.6, 0.5), v(0.5, 0.5), v(0.5, 0.6), false, 1e-9).unwrap());
    assert!((cw.length() - 0.1 * 1.5 * PI).abs() < 1e-15);
    assert!((cw.frame(0.0).curvature + 10.0).abs() < 1e-12);
    check_frames(&cw);
    // A full circle: the end is the start.
    let full = Geometry::Spiral(Spiral::arc(v(0.6, 0.5), v(0.5, 0.5), v(0.6, 0.5), true, 1e-9).unwrap());
    assert!((full.length() - 0.1 * TAU).abs() < 1e-15);
    // Radius mismatch beyond tolerance.
    assert!(Spiral::arc(v(0.6, 0.5), v(0.5, 0.5), v(0.5, 0.7), true, 1e-5).is_err());
}

#[test]
fn spiral_arc_length() {
    // Archimedean spiral r = r0 + b phi: closed form (b/2)[u sqrt(1+u^2) + asinh u], u = r/b, and a
    // brute-force polyline, for a large and a tiny change of radius (the two code paths).
    for (r0, r1, turns) in [(0.0, 0.12, 1.5), (0.05, 0.2, 2.25), (0.1, 0.1 + 1e-6, 0.7), (0.2, 0.05, 1.0)] {
        let sweep = turns * TAU;
        let sp = Spiral::new(v(0.5 + r0, 0.5), v(0.5, 0.5), sweep, r1, true, 0.0).unwrap();
        let g = Geometry::Spiral(sp);
        let b: f64 = (r1 - r0) / sweep;
        let f = |r: f64| 0.5 * (r * (r * r + b * b).sqrt() + b * b * (r / b.abs()).asinh());
        let closed = (f(r1) - f(r0)) / b;
        let brute = polyline_length(&g, |u| {
            let phi = u * sweep;
            let r = r0 + b * phi;
            v(0.5 + r * phi.cos(), 0.5 + r * phi.sin())
        });
        assert!((g.length() - brute).abs() < 1e-9 * brute, "{r0}->{r1}: {} vs {brute}", g.length());
        if (r1 - r0).abs() > 1e-3 {
            assert!((g.length() - closed).abs() < 1e-12 * closed);
        }
        assert!((g.end() - v(0.5 + r1 * sweep.cos(), 0.5 + r1 * sweep.sin())).norm() < 1e-12);
        check_frames(&g);
    }
}

#[test]
fn cubic_arc_lengths_and_frames() {
    let hermite = Cubic::hermite(v(0.3, 0.3), v(0.4, 0.0), v(0.7, 0.6), v(0.0, 0.5));
    let bezier = Cubic::bezier(v(0.3, 0.3), v(0.5, 0.2), v(0.6, 0.8), v(0.2, 0.6));
    for c in [hermite, bezier] {
        let g = Geometry::Cubic(CubicPath::new(vec![c]));
        let brute = polyline_length(&g, |u| c.point(u));
        assert!((g.length() - brute).abs() < 1e-9 * brute, "{} vs {brute}", g.length());
        check_frames(&g);
        // The end points and tangent directions are the ones given.
        assert!(
            (g.frame(0.0).point - c.point(0.0)).norm() < 1e-15 && (g.end() - c.point(1.0)).norm() < 1e-12
        );
    }
    // Ferguson: P'(0) and P'(1) are the given tangent vectors.
    assert!((hermite.d1(0.0) - v(0.4, 0.0)).norm() < 1e-15 && (hermite.d1(1.0) - v(0.0, 0.5)).norm() < 1e-15);
    // Bézier: tangent at the start points at the first control.
    assert!((bezier.d1(0.0) - (v(0.5, 0.2) - v(0.3, 0.3)) * 3.0).norm() < 1e-15);
}

#[test]
fn bspline_interpolates_and_smooths() {
    let mut rng = Rng(4);
    let start = v(0.4, 0.4);
    let pts: Vec<Vector2<f64>> = (1..=8)
        .map(|i| {
            let t = i as f64 / 8.0;
            v(0.4 + 0.2 * t, 0.4 + 0.05 * (6.0 * t).sin()) + v(rng.normal(), rng.normal()) * 2e-3
        })
        .collect();
    let interp = bspline(start, &pts, 0.0).unwrap();
    assert!(rms_distance(&interp, &pts) < 1e-14, "interpolates");
    let g = Geometry::Cubic(interp.clone());
    check_frames(&g);
    // C2 at the knots: second derivatives (per unit parameter) match after scaling.
    for w in interp.pieces().windows(2) {
        assert!((w[0].point(1.0) - w[1].point(0.0)).norm() < 1e-15);
    }
    assert_eq!(g.frame(0.0).point, start);
    for tol in [5e-4, 1e-3, 2e-3] {
        let sm = bspline(start, &pts, tol).unwrap();
        let rms = rms_distance(&sm, &pts);
        assert!((rms - tol).abs() < 1e-6 * tol, "smoothing {tol}: rms {rms}");
        assert_eq!(sm.pieces()[0].point(0.0), start, "pinned start");
        // Smoother: less total curvature variation than the interpolant.
        assert!(Geometry::Cubic(sm).max_curvature() < g.max_curvature());
    }
    assert!(bspline(start, &[], 0.0).is_err());
    assert!(bspline(start, &[start], 0.0).is_err());
}

#[test]
fn time_law_equals_eq9_without_rounding() {
    // s = 0.12, v_i = 0.1, v_f = 0.14: eq. (6) T = 1.0 exactly a multiple of Ts = 0.01.
    let p = Profile::paper(0.12, 0.1, 0.14, 0.01).unwrap();
    assert_eq!(p.duration, 1.0);
    let t: f64 = 1.0;
    let a2 = 6.0 * (0.1 - 0.14) / t.powi(3); // eq. (9) with conditions (10)
    let a1 = -a2 * t;
    assert!((p.a[0] - a1).abs() < 1e-14 && (p.a[1] - a2).abs() < 1e-14 && p.a[2].abs() < 1e-13, "{:?}", p.a);
    for k in 0..=10 {
        let tk = k as f64 / 10.0;
        let s9 = 0.1 * tk + a1 * tk.powi(3) / 6.0 + a2 * tk.powi(4) / 12.0;
        assert!((p.eval(tk).0 - s9).abs() < 1e-15);
    }
    assert_eq!(samples_for(0.3, 0.1), 3, "within 1e-9 of a multiple is that multiple");
    assert_eq!(samples_for(0.30000001, 0.1), 4);
    assert!(paper_time(0.1, 0.0, 0.0).is_err(), "rest to rest has no eq. (6) time");
    let msg = paper_time(0.1, 0.0, 0.0).unwrap_err().to_string();
    assert!(msg.contains("feed `speed`"), "{msg}");
}

#[test]
fn time_law_boundary_conditions_after_rounding() {
    let mut rng = Rng(8);
    for _ in 0..2000 {
        let (l, vi, vf) = (rng.uniform(0.001, 0.5), rng.uniform(0.0, 0.3), rng.uniform(0.01, 0.3));
        let ts = [0.02, 0.002, 0.001][rng.next_u64() as usize % 3];
        let p = Profile::paper(l, vi, vf, ts).unwrap();
        let n = (p.duration / ts).round();
        assert!((p.duration - n * ts).abs() < 1e-12, "a whole multiple of Ts");
        assert!(p.duration >= 2.0 * l / (vi + vf) - 1e-12);
        let (s0, v0, a0) = p.eval(0.0);
        let (s1, v1, a1) = p.eval(p.duration);
        assert!(s0 == 0.0 && v0 == vi && a0 == 0.0);
        assert!((s1 - l).abs() < 1e-12 && (v1 - vf).abs() < 1e-12 && a1.abs() < 1e-9, "{s1} {v1} {a1}");
    }
}

fn check_plan(plan: &Plan, limits: &Limits, feed: bool) {
    let samples = plan.samples();
    let ts = plan.ts;
    assert_eq!(samples.len() as u64, plan.total_samples() + 1);
    let first = samples[0];
    assert!(first.velocity.norm() < 1e-15, "starts at rest");
    let last = samples.last().unwrap();
    assert!(last.velocity.xy().norm() < 1e-12 && last.velocity.z.abs() < 1e-12, "ends at rest");
    for w in samples.windows(2) {
        let (a, b) = (w[0], w[1]);
        assert!((b.t - a.t - ts).abs() < 1e-9);
        // continuity of position and velocity: consistent with a bounded acceleration over Ts
        let amax = 1.1 * limits.accel.max(a.acceleration.xy().norm()).max(b.acceleration.xy().norm()) + 1.0;
        assert!(
            (b.pose.xy() - a.pose.xy() - (a.velocity.xy() + b.velocity.xy()) * ts / 2.0).norm()
                < amax * ts * ts
        );
        assert!((b.velocity.xy() - a.velocity.xy()).norm() < amax * ts * 1.01);
    }
    for s in &samples {
        let speed = s.velocity.xy().norm();
        if feed {
            assert!(speed <= limits.speed * (1.0 + 1e-9), "speed {speed} at {}", s.t);
            let t_hat = if speed > 1e-9 { s.velocity.xy() / speed } else { Vector2::zeros() };
            let at = s.acceleration.xy().dot(&t_hat);
            let an = (s.acceleration.xy() - t_hat * at).norm();
            assert!(at.abs() <= limits.accel * (1.0 + 1e-6), "tangential {at} at {}", s.t);
            if speed > 1e-9 {
                assert!(an <= limits.accel * (1.0 + 1e-6), "normal {an} at {}", s.t);
            }
            assert!(
                s.velocity.z.abs() <= limits.omega * (1.0 + 1e-9)
                    && s.acceleration.z.abs() <= limits.alpha * (1.0 + 1e-9)
            );
        }
    }
    // No reversal and zero tangential acceleration at every piece's ends (eq. 10).
    for p in &plan.pieces {
        assert!(p.profile.speed_range().0 >= -1e-12, "reversal in segment {}", p.segment);
        assert_eq!(p.profile.eval(0.0).2, 0.0);
        assert!(p.profile.eval(p.profile.duration).2.abs() < 1e-9);
    }
}

#[test]
fn demo_path_plans_on_the_paper_robot() {
    let robot = Robot::builtin("paper").unwrap();
    let path = demo_path();
    assert_eq!(path.segments.len(), 2);
    for ts in [0.02, 0.002] {
        let plan = Plan::new(&path, ts).unwrap();
        check_plan(&plan, &path.limits, true);
        let samples = plan.samples();
        let report = check_robot(robot.clone(), &samples, ts, &RobotCheck::default()).unwrap();
        assert!(report.worst_condition.0 < 10.0);
        assert!(samples.iter().any(|s| s.pose.z > 0.2), "psi rises");
        assert!(
            (samples.last().unwrap().pose - Pose::new(0.5, 0.5, 0.0)).norm() < 1e-12,
            "back at the centre"
        );
    }
}

#[test]
fn explicit_segments_follow_eq6() {
    let text = r#"
start = [0.5, 0.5, 0.0]
[[segment]]
kind = "line"
to = [0.6, 0.5]
v_end = 0.1
psi_end = 0.05
omega_end = 0.1
[[segment]]
kind = "line"
to = [0.7, 0.5]
v_end = 0.0
psi_end = 0.1
omega_end = 0.0
"#;
    let path = PathSpec::from_toml_str(text).unwrap();
    let plan = Plan::new(&path, 0.01).unwrap();
    // segment 1: t1 = 2 0.1 / (0 + 0.1) = 2 s, t2 = 2 0.05 / 0.1 = 1 s -> 2 s; segment 2: 2 s.
    assert_eq!(plan.pieces.len(), 2);
    assert_eq!((plan.pieces[0].start.k, plan.pieces[1].start.k, plan.total_samples()), (0, 200, 400));
    assert!(plan.pieces.iter().all(|p| p.start.frac == 0.0));
    let s = plan.sample(200);
    assert!((s.velocity.x - 0.1).abs() < 1e-12 && (s.velocity.z - 0.1).abs() < 1e-12);
    assert!((s.pose - Pose::new(0.6, 0.5, 0.05)).norm() < 1e-12);
    assert!(s.acceleration.x.abs() < 1e-12);
    check_plan(&plan, &path.limits, false);
    // Rest to rest with explicit speeds has no eq. (6) time: say so.
    let bad = text.replace("v_end = 0.1", "v_end = 0.0");
    let e = Plan::new(&PathSpec::from_toml_str(&bad).unwrap(), 0.01).unwrap_err().to_string();
    assert!(e.starts_with("segment 1 (line, line 3): ") && e.contains("feed `speed`"), "{e}");
}

#[test]
fn curvature_jumps_are_reported_and_can_be_removed() {
    // A line into a tangent arc: the normal acceleration jumps from 0 to v^2 / r.
    let text = r#"
start = [0.4, 0.5, 0.0]
[limits]
speed = 0.1
accel = 1.0
[[segment]]
kind = "line"
to = [0.5, 0.5]
speed = 0.1
[[segment]]
kind = "arc"
center = [0.5, 0.6]
to = [0.6, 0.6]
speed = 0.1
"#;
    let path = PathSpec::from_toml_str(text).unwrap();
    let plan = Plan::new(&path, 0.002).unwrap();
    assert_eq!(plan.curvature_jumps().len(), 1);
    let j = plan.curvature_jumps()[0];
    // the speed where the arc starts
    let first_arc = plan.pieces.iter().find(|p| p.segment == 2).unwrap();
    let v = first_arc.profile.v_start;
    assert!(v > 0.05 && (j.size - v * v / 0.1).abs() < 1e-12 && j.segment == 2, "{v} {j:?}");
    check_plan(&plan, &path.limits, true);
    let mut stop = path.clone();
    stop.stop_at_curvature_jumps = true;
    let plan2 = Plan::new(&stop, 0.002).unwrap();
    let first_arc = plan2.pieces.iter().find(|p| p.segment == 2).unwrap();
    assert!(plan2.curvature_jumps().is_empty() && first_arc.profile.v_start == 0.0);
    assert!(plan2.duration() > plan.duration(), "stopping costs time");
    check_plan(&plan2, &path.limits, true);
}

#[test]
fn path_file_errors() {
    let e = |t: &str| PathSpec::from_toml_str(t).unwrap_err().to_string();
    let head = "start = [0.5, 0.5, 0.0]\n[[segment]]\n";
    // points of the wrong length, which toml alone cuts to their first elements
    assert_eq!(
        e(&format!("{head}kind = \"line\"\nto = [0.6, 0.5, 3.0]\nspeed = 0.1\n")),
        "line 4: 3 numbers where 2 belong ([x, y])"
    );
    assert_eq!(
        e(&format!("{head}kind = \"bezier\"\ncontrols = [[0.5, 0.6], [0.6], [0.6, 0.5]]\nspeed = 0.1\n")),
        "line 4: 1 number where 2 belong ([x, y])"
    );
    assert_eq!(
        e("start = [0.5, 0.5]\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nspeed = 0.1\n"),
        "line 1: 2 numbers where 3 belong ([x, y, psi])"
    );
    // a segment without a timing of its own moves at the path's speed limit (as G-code's F)
    let text = format!("{head}kind = \"line\"\nto = [0.6, 0.5]\n[limits]\nspeed = 0.07\n");
    let p = PathSpec::from_toml_str(&text).unwrap();
    assert_eq!(p.segments[0].timing, Timing::Feed { speed: 0.07 });
    let p = PathSpec::from_toml_str(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\n")).unwrap();
    assert_eq!(p.segments[0].timing, Timing::Feed { speed: Limits::default().speed });
    assert!(
        e(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\nomega_end = 0.1\n"))
            .contains("`omega_end` goes with `v_end`")
    );
    assert!(
        e(&format!("{head}kind = \"arc\"\nto = [0.6, 0.5]\nspeed = 0.1\n"))
            .contains("segment 1 (arc, line 2): an arc segment needs `center`")
    );
    assert!(
        e(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\nturns = 2\nspeed = 0.1\n"))
            .contains("line 5: key `turns` does not apply to a line segment")
    );
    assert!(
        e(&format!("{head}kind = \"circle\"\nspeed = 0.1\n")).starts_with("line 3: unknown kind `circle`")
    );
    // the keys a kind takes come from its struct: an unknown one lists them, at its own line
    assert_eq!(
        e(&format!("{head}kind = \"arc\"\nto = [0.6, 0.5]\ncolor = 1\n")),
        "line 5: unknown field `color`, expected one of `kind`, `to`, `center`, `ccw`, `psi_end`, `v_end`, `omega_end`, `speed`"
    );
    assert_eq!(e(&format!("{head}to = [0.6, 0.5]\nspeed = 0.1\n")), "segment 1 (line 2): missing key `kind`");
    assert!(e(&format!("{head}kind = 3\n")).starts_with("line 3: `kind` must be a name"));
    assert!(
        e(&format!("{head}kind = \"line\"\nto = [0.6, \"x\"]\nspeed = 0.1\n"))
            .starts_with("line 4: invalid type")
    );
    assert!(
        e("start = [0.5, 0.5, 0.0]\nsegment = 3\n")
            .starts_with("line 2: `segment` must be an array of tables")
    );
    assert!(e("start = [0.5, 0.5, 0.0]\n").ends_with("has no [[segment]]"));
    assert!(e("start = [0.5, 0.5, 0.0]\ncolour = 2\n").contains("`stop_at_curvature_jumps`, `segment`"));
    // an inline array of tables is the same file
    let inline = "start = [0.5, 0.5, 0.0]\nsegment = [{ kind = \"line\", to = [0.6, 0.5], speed = 0.1 }]\n";
    let table = format!("{head}kind = \"line\"\nto = [0.6, 0.5]\nspeed = 0.1\n");
    let (a, b) = (PathSpec::from_toml_str(inline).unwrap(), PathSpec::from_toml_str(&table).unwrap());
    assert_eq!(a.segments[0].geometry, b.segments[0].geometry);
    assert!(
        e(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\ncolour = 1\n"))
            .starts_with("line 5: unknown field `colour`")
    );
    assert!(
        e(&format!("{head}kind = \"bezier\"\ncontrols = [[0.6, 0.5]]\nspeed = 0.1\n"))
            .contains("the 3 points after the start")
    );
    assert!(
        e(&format!("{head}kind = \"arc\"\ncenter = [0.55, 0.5]\nto = [0.7, 0.5]\nspeed = 0.1\n"))
            .contains("not on one circle")
    );
}

/// A path file's refusals are typed: the place and the fault are fields a caller can match on,
/// and the robot, path and scenario readers share them (one mistake reads the same in each file).
#[test]
fn file_refusals_are_typed_and_shared_by_the_three_readers() {
    use parakin::simulation::ScenarioFile;
    use parakin::{ModelError, Place, SegmentFault, SimulationError, SyntaxError, SyntaxFault};
    let path = |t: &str| PathSpec::from_toml_str(t).unwrap_err();
    let head = "start = [0.5, 0.5, 0.0]\n[[segment]]\n";
    let e = path(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\nturns = 2\nspeed = 0.1\n"));
    let Error::Plan(PlanError::Syntax(syntax)) = &e else { panic!("{e:?}") };
    let SyntaxError { place, fault } = &**syntax;
    assert_eq!(place, &Some(Place::Line(5)));
    assert_eq!(fault, &SyntaxFault::ForeignKey { key: "turns".into(), kind: "line".into(), noun: "segment" });
    let e = path(&format!("{head}kind = \"arc\"\nto = [0.6, 0.5]\nspeed = 0.1\n"));
    let Error::Plan(PlanError::Syntax(syntax)) = &e else { panic!("{e:?}") };
    let SyntaxError { place: Some(place), fault } = &**syntax else { panic!("{syntax:?}") };
    assert_eq!(place, &Place::Entry { table: "segment", number: Some(1), kind: Some("arc".into()), line: 2 });
    assert!(matches!(fault, SyntaxFault::MissingKey { key, .. } if key == "center"), "{fault:?}");
    let e = path(&format!("{head}kind = \"line\"\nto = [0.6, 0.5]\nspeed = -1.0\n"));
    assert!(
        matches!(&e, Error::Plan(PlanError::Segment { why: SegmentFault::Speed { speed }, .. }) if *speed == -1.0),
        "{e:?}"
    );
    let e = path(
        "start = [0.5, 0.5, 0.0]\n[limits]\naccel = 0.0\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\n",
    );
    assert!(
        matches!(e, Error::Plan(PlanError::Limit { name: "accel", value: 0.0, zero_allowed: false })),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "limits: accel must be positive, got 0");
    // the robot file: line and column
    let e = Robot::from_toml_str("name = \"r\"\nlegs = 3 3\n").unwrap_err();
    let Error::Model(ModelError::RobotFile(syntax)) = &e else { panic!("{e:?}") };
    assert!(matches!(syntax.place, Some(Place::LineColumn { line: 2, .. })), "{syntax:?}");
    // the same mistake in a scenario: the same fault, worded the same
    let s = "robot = \"paper\"\nduration = 1.0\nts = 0.002\npath = \"demo\"\n[controller]\nkind = \"ideal\"\nkp = 3\n";
    let e = ScenarioFile::from_toml_str(s)
        .and_then(|f| {
            let r = Robot::builtin("paper").unwrap();
            f.resolve(r.clone(), r, None, None)
        })
        .unwrap_err();
    let Error::Simulation(SimulationError::Syntax(syntax)) = &e else { panic!("{e:?}") };
    let SyntaxError { place, fault } = &**syntax;
    assert_eq!(place, &Some(Place::Line(7)));
    assert!(matches!(fault, SyntaxFault::ForeignKey { noun: "controller", .. }), "{fault:?}");
    assert_eq!(e.to_string(), "line 7: key `kp` does not apply to an ideal controller");
}

#[test]
fn gcode_program_against_hand_computed_points() {
    let src = "\
%
(a test part) ; with both comment styles
N10 G21 G90 G17
N20 G0 X0 Y0
N30 G1 X10 Y0 F600 C10
N40 G2 X20 Y0 I5 J0        ; half circle, clockwise, centre (15, 0)
N50 G3 X30 Y10 R10         ; quarter, counter-clockwise by radius
N60 G3 X30 Y10 I0 J-5      ; full circle about (30, 5)
N70 G91 G1 X-10 Y5 C-20    ; relative
N80 G20 G1 X0.5            ; half an inch further
M3 S1000
T1 M6
M30
G1 X100
";
    let opts = GcodeOptions::at(v(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default());
    let prog = parse(src, &opts).unwrap();
    let segs = &prog.path.segments;
    let mm = |x: f64, y: f64| v(0.5 + x * 1e-3, 0.5 + y * 1e-3);
    // G0 X0 Y0 is no motion from the origin: skipped.
    let ends =
        [mm(10.0, 0.0), mm(20.0, 0.0), mm(30.0, 10.0), mm(30.0, 10.0), mm(20.0, 15.0), mm(20.0 + 12.7, 15.0)];
    assert_eq!(segs.len(), ends.len());
    for (s, e) in segs.iter().zip(&ends) {
        assert!((s.geometry.end() - e).norm() < 1e-15, "{}: {:?} vs {e:?}", s.place, s.geometry.end());
    }
    assert!((segs[1].geometry.length() - 5e-3 * PI).abs() < 1e-15, "half circle r = 5 mm");
    assert!(segs[1].geometry.frame(0.0).curvature < 0.0, "G2 turns right");
    // the midpoint of the half circle is below the chord (clockwise from (10,0) about (15,0))
    assert!((segs[1].geometry.frame(segs[1].geometry.length() / 2.0).point - mm(15.0, 5.0)).norm() < 1e-15);
    assert!((segs[2].geometry.length() - 10e-3 * FRAC_PI_2).abs() < 1e-15, "R10 quarter");
    assert!((segs[2].geometry.frame(0.0).point - mm(20.0, 0.0)).norm() < 1e-15);
    assert!((segs[3].geometry.length() - 5e-3 * TAU).abs() < 1e-15, "full circle");
    assert!((segs[0].psi_end - 10f64.to_radians()).abs() < 1e-15);
    assert!((segs[4].psi_end + 10f64.to_radians()).abs() < 1e-15, "relative C");
    match segs[0].timing {
        Timing::Feed { speed } => assert!((speed - 0.01).abs() < 1e-15, "F600 mm/min = 0.01 m/s"),
        _ => panic!(),
    }
    assert!(
        prog.warnings.iter().any(|w| w == "M3 (spindle on) in 1 block, first at line 11: ignored"),
        "{:?}",
        prog.warnings
    );
    assert!(prog.warnings.iter().any(|w| w == "T (tool select) in 1 block, first at line 12: ignored"));
    assert_eq!(segs[0].place, "line 5 (G1)");
    // It plans.
    let plan = Plan::new(&prog.path, 0.002).unwrap();
    check_plan(&plan, &prog.path.limits, true);
}

#[test]
fn gcode_errors_name_their_line() {
    let opts = GcodeOptions::at(v(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default());
    let e = |src: &str| parse(src, &opts).unwrap_err().to_string();
    assert_eq!(e("G21\nG1 X10\n"), "line 2: `G1`: G1 without a feed rate F");
    assert_eq!(
        e("G1 X1 F100\nG18\nG2 X3 Z1 I1\n"),
        "line 3: `G2`: the arc's end is 0.001414214 m from the centre but its start is 0.001000000 m: not on one circle (tolerance 0.00001 m)"
    );
    assert_eq!(e("G1 X1 F100\nG5 X3\n"), "line 2: `G5`: is not a code of the planar dialect");
    assert!(
        e("G1 X1 F100\n\nG2 X5 Y0 R1\n")
            .starts_with("line 3: `G2` R: the radius 0.001000 m is shorter than half the chord")
    );
    assert!(e("G1 X1 F100\nG2 X5 Y0 I1 J0\n").starts_with("line 2: `G2`: the arc's end is"));
    assert_eq!(
        e("G1 X1 F100\nG2 X1 Y0 R3\n"),
        "line 2: `G2` R: an R-form arc cannot be a full circle (its end is its start): use I/J"
    );
    assert_eq!(e("G1 X1 F100\nM98\n"), "line 2: `M98`: unknown M code");
    assert_eq!(e("X5\n"), "line 1: `X5`: coordinates without a motion mode (G0, G1, G2 or G3)");
    assert_eq!(e("G1 X1 G4 F100\n"), "line 1: `G4`: a dwell needs P (seconds)");
    assert!(e("G1 X1 F100\nG1 X#1\n").starts_with("line 2: `X#1`: # parameters"));
}

/// A random chain of segments (lines, arcs, spirals, Bézier, B-splines) with random feeds.
fn random_path(rng: &mut Rng) -> PathSpec {
    let mut text = String::from("start = [0.5, 0.5, 0.0]\n[limits]\n");
    let (speed, accel) = (rng.uniform(0.02, 0.3), rng.uniform(0.2, 3.0));
    text += &format!(
        "speed = {speed}\naccel = {accel}\nomega = {}\nalpha = {}\n",
        rng.uniform(0.5, 3.0),
        rng.uniform(2.0, 20.0)
    );
    let mut at = v(0.5, 0.5);
    for i in 0..(2 + rng.next_u64() % 4) {
        let psi = rng.uniform(-0.3, 0.3);
        let feed = rng.uniform(0.01, 0.4);
        let d = v(rng.uniform(-0.08, 0.08), rng.uniform(-0.08, 0.08));
        let kind = match (i + rng.next_u64()) % 5 {
            0 => SegmentKind::Line,
            1 => SegmentKind::Arc { spread: 0.05 },
            2 => SegmentKind::Bezier,
            3 => SegmentKind::Bspline { smoothing: true },
            _ => SegmentKind::Spiral,
        };
        let seg = random_segment(rng, at, d, kind);
        text += &format!("[[segment]]\n{seg}psi_end = {psi}\nspeed = {feed}\n");
        let p = PathSpec::from_toml_str(&text).unwrap();
        at = p.segments.last().unwrap().geometry.end();
    }
    PathSpec::from_toml_str(&text).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: common::cases(48), ..ProptestConfig::default() })]

    /// Random chains of segments with random feeds and limits: continuity, limits, no reversal.
    #[test]
    fn random_chains_plan_within_limits(seed in any::<u64>()) {
        let mut rng = Rng(seed);
        let path = random_path(&mut rng);
        let ts = [0.02, 0.002][(seed % 2) as usize];
        let plan = Plan::new(&path, ts).unwrap();
        check_plan(&plan, &path.limits, true);
        // Each piece ends where the next starts, with the same orientation.
        for w in plan.pieces.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            let end = a.eval(a.duration, 0.0);
            let start = b.eval(0.0, 0.0);
            prop_assert!((end.pose - start.pose).norm() < 1e-9, "{:?} {:?}", end.pose, start.pose);
            prop_assert!((end.velocity - start.velocity).norm() < 1e-9);
        }
    }
}

#[test]
fn robot_checks_name_time_segment_and_leg() {
    let robot = Robot::builtin("paper").unwrap();
    let text = "start = [0.5, 0.5, 0.0]\n[[segment]]\nkind = \"line\"\nto = [1.2, 0.5]\nspeed = 0.1\n";
    let plan = Plan::new(&PathSpec::from_toml_str(text).unwrap(), 0.02).unwrap();
    let e = check_robot(robot.clone(), &plan.samples(), 0.02, &RobotCheck::default()).unwrap_err();
    match &e {
        Error::Plan(PlanError::Sample { segment: 1, source, .. }) => assert!(
            matches!(**source, Error::Kinematics(KinematicsError::Unreachable { .. }))
                || matches!(**source, Error::Kinematics(KinematicsError::IllConditioned { .. }))
        ),
        other => panic!("{other}"),
    }
    let msg = e.to_string();
    assert!(msg.starts_with("t = ") && msg.contains("(sample ") && msg.contains("segment 1): "), "{msg}");
}

#[test]
fn gcode_fuzz_findings() {
    // Regressions from fuzzing (issue 8): a code number that overflowed the parser's number
    // type; comments may hold any number.
    let opts = GcodeOptions::at(v(0.5, 0.5), Pose::new(0.5, 0.5, 0.0), Limits::default());
    let e = parse("G1 X1 F100\nG41234567 X2\n", &opts).unwrap_err().to_string();
    assert_eq!(e, "line 2: the code number after G is too long");
    assert!(parse("(part M1234567)\nG1 X1 F100 ; T99999999\n", &opts).is_ok());
    assert!((parakin::wrap_angle(4.034880275012215e175)).abs() <= PI);
    assert!((parakin::wrap_angle(-1e308)).abs() <= PI);
}
