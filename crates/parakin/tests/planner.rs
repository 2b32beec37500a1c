//! The look-ahead feed planner (issue 11): corner blends within a tolerance, the local curvature,
//! drive limits, every limit at every sample over random paths, the low-feed regression, and the
//! duration against an independent time-optimal reference.

mod common;

use std::f64::consts::{PI, TAU};

use common::{Rng, SegmentKind, random_segment};
use nalgebra::Vector2;
use parakin::Robot;
use parakin::checks::{RobotCheck, check_robot};
use parakin::trajectory::*;
use proptest::prelude::*;

fn v(x: f64, y: f64) -> Vector2<f64> {
    Vector2::new(x, y)
}

fn dist_to_segment(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (a + d * t - p).norm()
}

/// A closed polyline approximating a circle: `n` segments of radius `r` about (0.5, 0.5).
fn polygon(n: usize, r: f64) -> Vec<Vector2<f64>> {
    (0..=n)
        .map(|i| v(0.5 + r * (TAU * i as f64 / n as f64).cos(), 0.5 + r * (TAU * i as f64 / n as f64).sin()))
        .collect()
}

fn polyline_path(pts: &[Vector2<f64>], feed: f64, limits: &str) -> PathSpec {
    let mut text = format!("start = [{}, {}, 0.0]\n[limits]\n{limits}\n", pts[0].x, pts[0].y);
    for p in &pts[1..] {
        text += &format!("[[segment]]\nkind = \"line\"\nto = [{}, {}]\nspeed = {feed}\n", p.x, p.y);
    }
    PathSpec::from_toml_str(&text).unwrap()
}

/// Tangential and normal acceleration of a sample.
fn split(s: &TrajectorySample) -> (f64, f64, f64) {
    let vel = s.velocity.xy();
    let speed = vel.norm();
    let a = s.acceleration.xy();
    if speed < 1e-12 {
        return (speed, a.norm(), 0.0);
    }
    let t = vel / speed;
    let at = a.dot(&t);
    (speed, at, (a - t * at).norm())
}

/// The largest change of the acceleration between consecutive samples, over Ts.
fn largest_accel_rate(samples: &[TrajectorySample], ts: f64) -> f64 {
    samples
        .windows(2)
        .map(|w| (w[1].acceleration.xy() - w[0].acceleration.xy()).norm() / ts)
        .fold(0.0, f64::max)
}

#[test]
fn polyline_circle_is_blended_within_the_tolerance() {
    let (n, r, feed, accel, tol, ts) = (300, 0.1, 0.1, 2.0, 1e-5, 0.001);
    let pts = polygon(n, r);
    let path = polyline_path(&pts, feed, &format!("speed = 0.2\naccel = {accel}\ntolerance = {tol}"));
    let plan = Plan::new(&path, ts).unwrap();
    let samples = plan.samples();
    let length: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    // Duration: the feed time plus what the start and end ramps cost (each 1.5 v / a long, at
    // half the speed on average: 1.5 v / a in all), and at most one period of rounding.
    let expected = length / feed + 1.5 * feed / accel;
    let d = plan.duration();
    assert!(d >= length / feed && d <= expected * 1.01 + ts, "duration {d} s against {expected} s");
    assert_eq!(plan.summary.blends, n - 1);
    assert_eq!(plan.summary.exact_stops, 0);
    assert!(plan.summary.max_deviation <= tol);
    // Every sample within the tolerance of the polyline.
    for s in &samples {
        let p = s.pose.xy();
        let dmin = pts.windows(2).map(|w| dist_to_segment(&p, &w[0], &w[1])).fold(f64::INFINITY, f64::min);
        assert!(dmin <= tol * (1.0 + 1e-6), "sample at t = {} is {dmin:e} m off the polyline", s.t);
    }
    // Every vertex within the tolerance of the sampled path.
    for q in &pts {
        let dmin = samples
            .windows(2)
            .map(|w| dist_to_segment(q, &w[0].pose.xy(), &w[1].pose.xy()))
            .fold(f64::INFINITY, f64::min);
        assert!(dmin <= tol * (1.0 + 1e-3), "vertex {q:?} is {dmin:e} m from the path");
    }
    // The acceleration is continuous: between samples it changes by at most the jerk the plan states.
    let rate = largest_accel_rate(&samples, ts);
    assert!(
        rate <= plan.summary.max_path_jerk * 1.1 + 1e-9,
        "|da|/Ts = {rate} above the stated jerk {}",
        plan.summary.max_path_jerk
    );
    // ... and the limits hold.
    for s in &samples {
        let (speed, at, an) = split(s);
        assert!(
            speed <= feed * (1.0 + 1e-9) && at.abs() <= accel * (1.0 + 1e-6) && an <= accel * (1.0 + 1e-6)
        );
    }

    // The same path with tolerance 0 stops at every vertex, and takes much longer.
    let mut exact = path.clone();
    exact.limits.tolerance = 0.0;
    let stop = Plan::new(&exact, ts).unwrap();
    assert_eq!(stop.summary.exact_stops, n - 1);
    let ss = stop.samples();
    for q in &pts {
        assert!(
            ss.iter().any(|s| (s.pose.xy() - q).norm() < 1e-12 && s.velocity.xy().norm() < 1e-12),
            "no stop at {q:?}"
        );
    }
    assert!(stop.duration() > 3.0 * d);
}

#[test]
fn near_tangent_cam_junctions_cost_nothing() {
    // A line cut into 1 mm pieces whose vertices are rounded to 1e-4 mm, as CAM output is:
    // junctions turn by ~1e-4 rad. With a tolerance they are blended or joined; the duration is
    // that of one straight line.
    let mut pts = vec![v(0.3, 0.4)];
    let mut rng = Rng(7);
    for i in 1..=200 {
        let x = 0.3 + 1e-3 * i as f64;
        let y = 0.4 + 2e-4 * i as f64 + (rng.uniform(-0.5, 0.5) * 1e-7);
        pts.push(v((x * 1e7).round() / 1e7, (y * 1e7).round() / 1e7));
    }
    let path = polyline_path(&pts, 0.1, "speed = 0.2\naccel = 2.0\ntolerance = 1e-5");
    let plan = Plan::new(&path, 0.001).unwrap();
    let length: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let expected = length / 0.1 + 1.5 * 0.1 / 2.0;
    assert!(plan.duration() <= expected + 0.0011, "{} against {expected}", plan.duration());
    assert_eq!(plan.summary.exact_stops, 0);
}

#[test]
fn spiral_speed_follows_its_local_curvature() {
    // An Archimedean spiral from its centre: r = b phi, kappa(r) = (r^2 + 2 b^2) / (r^2 + b^2)^1.5.
    let (turns, r1, feed, accel): (f64, f64, f64, f64) = (2.0, 0.05, 0.1, 0.5);
    let text = format!(
        "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = {accel}\n[[segment]]\nkind = \"spiral\"\ncenter = [0.5, 0.5]\nturns = {turns}\nend_radius = {r1}\nspeed = {feed}\n"
    );
    let path = PathSpec::from_toml_str(&text).unwrap();
    let plan = Plan::new(&path, 0.001).unwrap();
    let b = r1 / (turns * TAU);
    let kappa = |r: f64| (r * r + 2.0 * b * b) / (r * r + b * b).powf(1.5);
    // Where the speed can follow the curvature limit: a reference profile on a fine grid (the
    // curvature limit, and ramps of slope (4/3) accel in v^2 from the start and to the end),
    // as a function of the radius (which grows along the spiral).
    let g = &path.segments[0].geometry;
    let (n, l) = (20_000, g.length());
    let radius: Vec<f64> =
        (0..=n).map(|i| (g.frame(l * i as f64 / n as f64).point - v(0.5, 0.5)).norm()).collect();
    let mvc: Vec<f64> = radius.iter().map(|&r| feed.min((accel / kappa(r)).sqrt())).collect();
    let mut reference = mvc.clone();
    reference[0] = 0.0;
    reference[n] = 0.0;
    let step = 4.0 / 3.0 * accel * l / n as f64;
    for i in 0..n {
        reference[i + 1] = reference[i + 1].min((reference[i] * reference[i] + step).sqrt());
    }
    for i in (0..n).rev() {
        reference[i] = reference[i].min((reference[i + 1] * reference[i + 1] + step).sqrt());
    }
    let samples = plan.samples();
    let mut limited = 0;
    let mut at_feed = 0;
    for s in &samples {
        let r = (s.pose.xy() - v(0.5, 0.5)).norm();
        let bound = feed.min((accel / kappa(r)).sqrt());
        let (speed, _, _) = split(s);
        assert!(speed <= bound * (1.0 + 1e-6), "speed {speed} above {bound} at r = {r}");
        let i = radius.partition_point(|&x| x < r).min(n);
        // on the curvature limit (not in a ramp), and one grid step either side of it
        let on_limit = (i.saturating_sub(20)..=(i + 20).min(n)).all(|j| reference[j] >= 0.999 * mvc[j]);
        if !on_limit {
            continue;
        }
        if bound < feed * 0.98 {
            assert!(speed >= 0.97 * bound, "speed {speed} below the curvature limit {bound} at r = {r}");
            limited += 1;
        } else if bound >= feed {
            assert!(speed >= 0.97 * feed, "speed {speed} below the feed at r = {r}");
            at_feed += 1;
        }
    }
    assert!(limited > 100 && at_feed > 100, "both regimes are seen: {limited} {at_feed}");
}

#[test]
fn drive_limits_hold_at_every_sample() {
    let robot = Robot::builtin("paper").unwrap();
    let mut path = demo_path();
    let free = Plan::new(&path, 0.002).unwrap();
    let free_report = check_robot(robot.clone(), &free.samples(), 0.002, &RobotCheck::default()).unwrap();
    let peak_speed = free_report.max_drive_speed.iter().copied().fold(0.0, f64::max);
    let peak_accel = free_report.max_drive_accel.iter().copied().fold(0.0, f64::max);
    // caps at 60 % of what the unlimited plan asks
    path.limits.drive_speed = 0.6 * peak_speed;
    path.limits.drive_accel = 0.6 * peak_accel;
    assert!(Plan::new(&path, 0.002).is_err(), "drive limits need a robot");
    let plan = Plan::with_robot(&path, 0.002, robot.clone()).unwrap();
    let report = check_robot(robot.clone(), &plan.samples(), 0.002, &RobotCheck::default()).unwrap();
    for i in 0..4 {
        assert!(report.max_drive_speed[i] <= path.limits.drive_speed * (1.0 + 1e-3), "{report:?}");
        assert!(report.max_drive_accel[i] <= path.limits.drive_accel * (1.0 + 1e-3), "{report:?}");
    }
    let top = report.max_drive_speed.iter().copied().fold(0.0, f64::max);
    assert!(top >= 0.9 * path.limits.drive_speed, "the speed cap binds: {top}");
    assert!(plan.duration() > free.duration());
}

/// The shortest time of a rest-to-rest line of length `l` at feed `v` under `a` with the paper's
/// ramp, sampled at `ts`: each ramp from rest to a speed u lasts max(1.5 u / a, sqrt(6 u / j))
/// with the planner's jerk bound j = a / Ts (the acceleration changes by at most `a` between
/// two samples) and covers u T / 2; a trapezoid, or if the line is too short a triangle.
fn ramp_minimum(l: f64, v: f64, a: f64, ts: f64) -> f64 {
    let ramp = |u: f64| (1.5 * u / a).max((6.0 * u * ts / a).sqrt());
    if l >= v * ramp(v) {
        return l / v + ramp(v);
    }
    let (mut lo, mut hi) = (0.0, v);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if mid * ramp(mid) <= l { lo = mid } else { hi = mid }
    }
    2.0 * ramp(lo)
}

#[test]
fn low_feeds_and_high_accelerations_take_the_ramp_minimum() {
    // Issue 11's regression: a 10 mm line at 254 mm/min took 1.875x its feed time (each phase was
    // rounded up to whole periods and the overshooting phases fell back to one slow quintic).
    let ts = 0.002;
    for feed_mm_min in [1.0f64, 10.0, 254.0, 1000.0, 6000.0, 12000.0] {
        for accel in [0.1, 0.5, 2.0, 10.0, 50.0] {
            let feed = feed_mm_min / 60e3;
            let text = format!(
                "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = {accel}\n[[segment]]\nkind = \"line\"\nto = [0.51, 0.5]\nspeed = {feed}\n"
            );
            let plan = Plan::new(&PathSpec::from_toml_str(&text).unwrap(), ts).unwrap();
            let t_min = ramp_minimum(0.01, feed.min(0.2), accel, ts);
            let d = plan.duration();
            assert!(
                d >= t_min - 1e-9 && d <= t_min + ts + 1e-9,
                "F{feed_mm_min} a {accel}: {d} s against {t_min} s"
            );
            let peak_a = plan.samples().iter().map(|s| split(s).1.abs()).fold(0.0, f64::max);
            assert!(peak_a <= accel * (1.0 + 1e-9));
        }
    }
    // More acceleration is never slower.
    let mut last = f64::INFINITY;
    for accel in [1.0, 2.0, 5.0, 10.0, 50.0] {
        let pts = polygon(40, 0.05);
        let path = polyline_path(&pts, 0.05, &format!("speed = 0.2\naccel = {accel}"));
        let d = Plan::new(&path, 0.002).unwrap().duration();
        assert!(d <= last + 1e-9, "accel {accel}: {d} s after {last} s");
        last = d;
    }
}

/// A time-optimal reference for a single curve under |s''| <= a and v <= min(feed,
/// sqrt(a / |kappa(s)|)): the classic forward/backward integration on a fine grid with exact
/// constant-acceleration steps (bang-bang, no limit on the jerk). Independent of the planner.
fn time_optimal(g: &parakin::trajectory::Geometry, feed: f64, a: f64) -> f64 {
    let n = 200_000;
    let l = g.length();
    let ds = l / n as f64;
    let cap: Vec<f64> = (0..=n)
        .map(|i| {
            let k = g.frame(i as f64 * ds).curvature.abs();
            if k > 0.0 { feed.min((a / k).sqrt()) } else { feed }
        })
        .collect();
    let mut v = cap.clone();
    v[0] = 0.0;
    v[n] = 0.0;
    for i in 0..n {
        v[i + 1] = v[i + 1].min((v[i] * v[i] + 2.0 * a * ds).sqrt());
    }
    for i in (0..n).rev() {
        v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * a * ds).sqrt());
    }
    (0..n).map(|i| 2.0 * ds / (v[i] + v[i + 1])).sum()
}

#[test]
fn near_time_optimal_the_excess_is_the_continuous_acceleration() {
    // A spiral whose speed follows its curvature, and a line: the planned duration against the
    // bang-bang optimum. The only excess allowed is the ramps': 1.5x the optimal ramp time.
    let text = "start = [0.5, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = 0.5\n[[segment]]\nkind = \"spiral\"\ncenter = [0.5, 0.5]\nturns = 2\nend_radius = 0.05\nspeed = 0.1\n";
    let path = PathSpec::from_toml_str(text).unwrap();
    let plan = Plan::new(&path, 0.0005).unwrap();
    let opt = time_optimal(&path.segments[0].geometry, 0.1, 0.5);
    let ratio = plan.duration() / opt;
    assert!(
        (1.0..1.2).contains(&ratio),
        "spiral: {} s against the optimum {opt} s (ratio {ratio})",
        plan.duration()
    );
    let line = "start = [0.4, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = 2.0\n[[segment]]\nkind = \"line\"\nto = [0.6, 0.5]\nspeed = 0.2\n";
    let path = PathSpec::from_toml_str(line).unwrap();
    let plan = Plan::new(&path, 0.0005).unwrap();
    let opt = time_optimal(&path.segments[0].geometry, 0.2, 2.0);
    // bang-bang ramps take v / a each, the paper's 1.5 v / a: the excess is 0.5 v / a in all
    let excess = plan.duration() - opt;
    assert!((excess - 0.5 * 0.2 / 2.0).abs() < 0.0005 + 1e-4, "line: excess {excess} s");
}

#[test]
fn explicit_segments_keep_the_papers_time_law() {
    // Explicit end speeds: eq. (6) times rounded up to whole periods, whatever the tolerance.
    let text = r#"
start = [0.5, 0.5, 0.0]
[limits]
tolerance = 0.001
[[segment]]
kind = "line"
to = [0.6, 0.5]
v_end = 0.1
[[segment]]
kind = "arc"
center = [0.6, 0.6]
to = [0.7, 0.6]
v_end = 0.05
[[segment]]
kind = "line"
to = [0.7, 0.7]
v_end = 0.0
"#;
    let path = PathSpec::from_toml_str(text).unwrap();
    let plan = Plan::new(&path, 0.01).unwrap();
    assert_eq!(plan.pieces.len(), 3);
    let l2 = 0.1 * PI / 2.0;
    let expect = [2.0 * 0.1 / 0.1, 2.0 * l2 / 0.15, 2.0 * 0.1 / 0.05];
    for (p, t) in plan.pieces.iter().zip(expect) {
        assert_eq!(p.duration, parakin::trajectory::time_law::samples_for(t, 0.01) as f64 * 0.01);
        assert_eq!(p.start.frac, 0.0);
    }
    assert_eq!(plan.summary.blends, 0);
}

#[test]
fn dwell_holds_still() {
    let seg = |g, timing, line| SegmentSpec {
        geometry: g,
        psi_end: 0.0,
        timing,
        place: format!("line {line}"),
        line,
        motion: if matches!(timing, Timing::Dwell { .. }) { Motion::Dwell } else { Motion::Feed },
        tolerance: None,
    };
    use parakin::trajectory::{Geometry, Line};
    let a = v(0.5, 0.5);
    let b = v(0.55, 0.5);
    let path = PathSpec {
        start: parakin::Pose::new(0.5, 0.5, 0.0),
        limits: Limits::default(),
        segments: vec![
            seg(Geometry::Line(Line::new(a, b)), Timing::Feed { speed: 0.1 }, 3),
            seg(Geometry::Line(Line::new(b, b)), Timing::Dwell { seconds: 0.5 }, 4),
            seg(Geometry::Line(Line::new(b, a)), Timing::Feed { speed: 0.1 }, 5),
        ],
        stop_at_curvature_jumps: false,
    };
    let plan = Plan::new(&path, 0.01).unwrap();
    let samples = plan.samples();
    let dwell: Vec<_> = samples.iter().filter(|s| s.motion == Motion::Dwell).collect();
    assert!(dwell.len() >= 50 && dwell.iter().all(|s| s.line == 4 && (s.pose.xy() - b).norm() < 1e-12));
    assert!(dwell.iter().all(|s| s.velocity.norm() == 0.0));
    let one = ramp_minimum(0.05, 0.1, 2.0, 0.01);
    assert!((plan.duration() - (2.0 * one + 0.5)).abs() <= 0.03, "{}", plan.duration());
}

/// Random chains of mixed segments with random limits, tolerances and drive limits.
fn random_path(rng: &mut Rng) -> PathSpec {
    let mut text = String::from("start = [0.5, 0.5, 0.0]\n[limits]\n");
    let (speed, accel) = (rng.uniform(0.02, 0.3), rng.uniform(0.2, 3.0));
    let tol = [0.0, 1e-5, 1e-4, 1e-3][rng.next_u64() as usize % 4];
    text += &format!(
        "speed = {speed}\naccel = {accel}\nomega = {}\nalpha = {}\ntolerance = {tol}\n",
        rng.uniform(0.5, 3.0),
        rng.uniform(2.0, 20.0)
    );
    if rng.next_u64().is_multiple_of(3) {
        text +=
            &format!("drive_speed = {}\ndrive_accel = {}\n", rng.uniform(0.2, 1.0), rng.uniform(1.0, 10.0));
    }
    let mut at = v(0.5, 0.5);
    for i in 0..(2 + rng.next_u64() % 6) {
        let psi = rng.uniform(-0.3, 0.3);
        let feed = rng.uniform(0.01, 0.4);
        let mut d = v(rng.uniform(-0.06, 0.06), rng.uniform(-0.06, 0.06));
        // the walk stays within 0.1 m of the centre, where the paper robot reaches every
        // orientation of the path with the curves' overshoot (a walk of seven steps could leave
        // the workspace: seed 18151156940098041950 did)
        if (at + d - v(0.5, 0.5)).norm() > 0.1 {
            d = -d;
        }
        let kind = match (i + rng.next_u64()) % 5 {
            0 | 4 => SegmentKind::Line,
            1 => SegmentKind::Arc { spread: 0.04 },
            2 => SegmentKind::Bezier,
            _ => SegmentKind::Bspline { smoothing: false },
        };
        let seg = random_segment(rng, at, d, kind);
        let psi_key =
            if rng.next_u64().is_multiple_of(2) { format!("psi_end = {psi}\n") } else { String::new() };
        text += &format!("[[segment]]\n{seg}{psi_key}speed = {feed}\n");
        let p = PathSpec::from_toml_str(&text).unwrap();
        at = p.segments.last().unwrap().geometry.end();
    }
    PathSpec::from_toml_str(&text).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: common::cases(40), ..ProptestConfig::default() })]

    /// Every limit holds at every sample, whatever the segments, tolerances and limits.
    #[test]
    fn every_limit_holds_at_every_sample(seed in any::<u64>()) {
        let mut rng = Rng(seed);
        let path = random_path(&mut rng);
        let ts = [0.01, 0.002][(seed % 2) as usize];
        let robot = Robot::builtin("paper").unwrap();
        let plan = Plan::with_robot(&path, ts, robot.clone()).unwrap();
        let lim = path.limits;
        let samples = plan.samples();
        prop_assert!(samples[0].velocity.norm() == 0.0);
        prop_assert!(samples.last().unwrap().velocity.norm() < 1e-12, "ends at rest");
        let slack = 1.0 + 1e-6;
        for s in &samples {
            let (speed, at, an) = split(s);
            prop_assert!(speed <= lim.speed * slack, "speed {} at {}", speed, s.t);
            prop_assert!(at.abs() <= lim.accel * slack, "tangential {} at {}", at, s.t);
            prop_assert!(an <= lim.accel * slack, "normal {} at {}", an, s.t);
            prop_assert!(s.velocity.z.abs() <= lim.omega * slack, "omega {} at {}", s.velocity.z, s.t);
            prop_assert!(s.acceleration.z.abs() <= lim.alpha * slack, "alpha {} at {}", s.acceleration.z, s.t);
        }
        if lim.has_drive_limits() {
            let rep = check_robot(robot.clone(), &samples, ts, &RobotCheck { max_condition: 1e9 }).unwrap();
            for i in 0..4 {
                // the caps are probed at five points a cell: allow 1 % between probes
                prop_assert!(rep.max_drive_speed[i] <= lim.drive_speed * 1.01, "{:?}", rep);
                prop_assert!(rep.max_drive_accel[i] <= lim.drive_accel * 1.01, "{:?}", rep);
            }
        }
        // position and velocity continuous; the acceleration too except where the plan reports a
        // jump of the normal acceleration
        for w in samples.windows(2) {
            let (a, b) = (w[0], w[1]);
            prop_assert!((b.pose.xy() - a.pose.xy()).norm() <= lim.speed * ts * slack + 1e-12);
            prop_assert!((b.velocity.xy() - a.velocity.xy()).norm() <= 2.0 * lim.accel * ts * slack + 1e-12);
        }
        if plan.summary.jump_count == 0 {
            let rate = largest_accel_rate(&samples, ts);
            prop_assert!(rate <= plan.summary.max_path_jerk * 1.1 + 1e-6, "{} > {}", rate, plan.summary.max_path_jerk);
        }
        prop_assert!(plan.summary.max_deviation <= lim.tolerance);
    }
}

/// A path on which the jerk the summary stated (a piece's jerk in the plane, evaluated at five
/// instants) was below what the samples show: 38.5 against 43.2 m/s^3, the curvature's change
/// peaking between the instants (seed 7171163892882055553 of the proptest above). Nine instants
/// see it.
#[test]
fn the_stated_jerk_bounds_the_samples_on_a_path_where_it_did_not() {
    let seed = 7_171_163_892_882_055_553_u64;
    let mut rng = Rng(seed);
    let path = random_path(&mut rng);
    let ts = [0.01, 0.002][(seed % 2) as usize];
    let plan = Plan::with_robot(&path, ts, Robot::builtin("paper").unwrap()).unwrap();
    let rate = largest_accel_rate(&plan.samples(), ts);
    assert_eq!(plan.summary.jump_count, 0);
    assert!(rate <= plan.summary.max_path_jerk * 1.1 + 1e-6, "{rate} > {}", plan.summary.max_path_jerk);
}

/// `random_path` with a jerk limit of its own, about what its speeds and accelerations need.
fn jerk_limited_path(rng: &mut Rng) -> PathSpec {
    let mut path = random_path(rng);
    path.limits.jerk = rng.uniform(2.0, 60.0);
    path
}

/// The change of acceleration between samples, per period, at or below the jerk limit (+2 %)
/// everywhere, on paths of every kind of segment, with and without corner blends and drive
/// limits, at two periods; the summary of a stream states what the samples show; and the limit
/// costs time, never saves it.
#[test]
fn the_jerk_limit_holds_between_every_two_samples() {
    let (mut seen, mut log_ratio) = (0, 0.0);
    for seed in 0..60u64 {
        let mut rng = Rng(0x5eed_0000 + seed);
        let path = jerk_limited_path(&mut rng);
        let ts = [0.01, 0.002, 0.001][(seed % 3) as usize];
        let robot = Robot::builtin("paper").unwrap();
        let plan = match Plan::with_robot(&path, ts, robot.clone()) {
            Ok(p) => p,
            // a speed fixed at both ends that the limit cannot join is refused, named
            Err(e) => {
                assert!(e.to_string().contains("jerk limit"), "seed {seed}: {e}");
                continue;
            }
        };
        seen += 1;
        let samples = plan.samples();
        let rate = largest_accel_rate(&samples, ts);
        let j = path.limits.jerk;
        assert!(rate <= j * 1.02, "seed {seed}: {rate} m/s^3 between samples, limit {j}");
        assert_eq!(plan.sampled_jerk(), rate, "seed {seed}");
        let opts = PlanOptions { robot: Some(robot.clone().into()), ..PlanOptions::of(&path, ts) };
        let mut stream = PlanStream::new(path.segments.iter().cloned().map(Ok), opts).unwrap();
        let streamed: Vec<TrajectorySample> = stream.by_ref().map(Result::unwrap).collect();
        assert_eq!(streamed.len(), samples.len());
        assert_eq!(stream.summary().max_sampled_jerk, rate, "seed {seed}");
        let mut free = path.clone();
        free.limits.jerk = 0.0;
        let free = Plan::with_robot(&free, ts, robot).unwrap();
        // (the planner's choices of where ramps start are not globally optimal: a lower limit
        // came out a period faster once)
        assert!(
            plan.duration() >= free.duration() - 2.0 * ts,
            "seed {seed}: {} < {}",
            plan.duration(),
            free.duration()
        );
        log_ratio += (plan.duration() / free.duration()).ln();
    }
    assert!(seen >= 50, "only {seen} of 60 paths planned");
    let mean = (log_ratio / f64::from(seen)).exp();
    eprintln!("time with the jerk limit over without: geometric mean {mean:.3} over {seen} paths");
}

/// A rest-to-rest line under a jerk limit: the ramps are the shortest the paper's polynomial
/// allows, T = max(1.5 v / a, sqrt(6 v / j)) each way, so the duration is known in closed form.
#[test]
fn a_jerk_limited_line_takes_the_closed_form_time() {
    for (feed, accel, jerk) in [(0.2_f64, 2.0_f64, 5.0_f64), (0.2, 2.0, 500.0), (0.05, 0.5, 1.0)] {
        let len = 0.2;
        let text = format!(
            "start = [0.4, 0.5, 0.0]\n[limits]\nspeed = {feed}\naccel = {accel}\njerk = {jerk}\n[[segment]]\nkind = \"line\"\nto = [{}, 0.5]\nspeed = {feed}\n",
            0.4 + len
        );
        let path = PathSpec::from_toml_str(&text).unwrap();
        let plan = Plan::new(&path, 1e-4).unwrap();
        let t_ramp = (1.5 * feed / accel).max((6.0 * feed / jerk).sqrt());
        // each ramp covers v T / 2; the cruise the rest
        let expected = 2.0 * t_ramp + (len - feed * t_ramp) / feed;
        assert!(
            (plan.duration() - expected).abs() <= 2e-4,
            "{feed} {accel} {jerk}: {} s against {expected} s",
            plan.duration()
        );
        assert!(plan.sampled_jerk() <= jerk * 1.001, "{}", plan.sampled_jerk());
    }
}

/// Spirals and arcs: the curvature's own jerk (kappa^2 v^3 turning the normal acceleration,
/// kappa_s v^3 as the curvature changes) is held too, and a curvature jump is passed where its
/// step fits in one period of the limit.
#[test]
fn the_jerk_limit_holds_on_spirals_arcs_and_curvature_jumps() {
    for jerk in [2.0, 10.0, 50.0] {
        for ts in [0.002, 0.0005] {
            let mut path = demo_path();
            path.limits.jerk = jerk;
            let plan = Plan::new(&path, ts).unwrap();
            let rate = largest_accel_rate(&plan.samples(), ts);
            assert!(rate <= jerk * 1.02, "demo, jerk {jerk}, Ts {ts}: {rate}");
            assert!(plan.summary.jump_count > 0, "the demo's spiral meets its arc at a curvature jump");
        }
    }
}

/// A spiral holds its feed where its curvature allows it (>= 97 % of min(feed, sqrt(accel /
/// kappa)) outside the ramps from and to rest). Where a spiral's cells are long (its curvature
/// changes slowly, at its outer end) a cell that spread its change of speed over all its length
/// slowed the robot over the whole last cell: 0.35 s of braking where 0.075 s do (0.035 m/s at
/// r = 0.12 m, 0.2 s before the end). A run now ramps, then cruises (or cruises, then ramps).
#[test]
fn a_spiral_holds_its_feed_where_the_curvature_allows() {
    let (feed, accel, ts) = (0.1, 2.0, 0.002);
    let ramp = 1.5 * feed / accel;
    for (r0, end_radius, turns) in
        [(0.01, 0.12, 3.0), (0.05, 0.15, 3.0), (0.15, 0.02, 3.0), (0.15, 0.12, 1.0)]
    {
        let text = format!(
            "start = [{}, 0.5, 0.0]\n[limits]\nspeed = 0.2\naccel = {accel}\n[[segment]]\nkind = \"spiral\"\ncenter = [0.5, 0.5]\nturns = {turns}\nend_radius = {end_radius}\nspeed = {feed}\n",
            0.5 + r0
        );
        let plan = Plan::new(&PathSpec::from_toml_str(&text).unwrap(), ts).unwrap();
        let end = plan.duration();
        for s in plan.samples().iter().filter(|s| s.t > 2.0 * ramp && s.t < end - 2.0 * ramp) {
            let (v, _, an) = split(s);
            let kappa = an / (v * v);
            let allowed = feed.min((accel / kappa).sqrt());
            assert!(
                v >= 0.97 * allowed,
                "r0 {r0} to {end_radius}, {turns} turns: {v} m/s at t = {}, {allowed} allowed",
                s.t
            );
        }
    }
}

/// Periods far from a servo loop's (a year, a nanosecond's multiple) plan or are refused: never
/// a panic (1e300 s once indexed past the look-ahead window).
#[test]
fn extreme_periods_plan_or_are_refused() {
    for ts in [1e300, 1e6, 10.0, 1.0, 1e-6] {
        let r = std::panic::catch_unwind(|| Plan::new(&demo_path(), ts).map(|p| p.duration()));
        assert!(r.is_ok(), "Ts {ts}: a panic");
    }
}
