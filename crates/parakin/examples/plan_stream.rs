//! Streams a long generated path through the planner and reports the throughput and the peak
//! memory: `cargo run --release --example plan_stream -- SEGMENTS [TS] [TOLERANCE]`.
//!
//! The path is a staircase of 1 mm and 0.5 mm moves turning by 90 degrees at every corner (blended
//! within TOLERANCE, default 0.1 mm), at 0.05 m/s, back and forth as often as it takes to make
//! SEGMENTS segments. The segments are made as the planner asks for them, so the only memory that
//! can grow is the planner's.

use parakin::Pose;
use parakin::trajectory::{Geometry, Line};
use parakin::trajectory::{Limits, Motion, PlanOptions, PlanStream, SegmentSpec, Timing};

fn peak_rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .map(|l| l[6..].trim().trim_end_matches(" kB").trim().parse().unwrap_or(0))
        })
        .unwrap_or(0)
}

/// The n-th vertex of the raster: a staircase of 1 mm across and 0.5 mm up, 40 steps, then back
/// down the same way (a reversal: an exact stop), and again.
fn vertex(i: u64) -> nalgebra::Vector2<f64> {
    let k = i % 160;
    let k = if k <= 80 { k } else { 160 - k };
    nalgebra::Vector2::new(0.46 + 1e-3 * k.div_ceil(2) as f64, 0.49 + 0.5e-3 * (k / 2) as f64)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(100_000);
    let ts: f64 = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0.001);
    let tol: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(1e-4);
    let start = vertex(0);
    let segments = (0..n).map(|i| {
        let (a, b) = (vertex(i), vertex(i + 1));
        Ok(SegmentSpec {
            geometry: Geometry::Line(Line::new(a, b)),
            psi_end: 0.0,
            timing: Timing::Feed { speed: 0.05 },
            place: format!("move {}", i + 1),
            line: i as usize + 1,
            motion: Motion::Feed,
            tolerance: None,
        })
    });
    let options = PlanOptions {
        ts,
        start: Pose::new(start.x, start.y, 0.0),
        limits: Limits { tolerance: tol, ..Limits::default() },
        stop_at_curvature_jumps: false,
        robot: None,
        torques: false,
        listed_jumps: 20,
    };
    let t0 = std::time::Instant::now();
    let mut stream = PlanStream::new(segments, options).expect("valid options");
    let mut samples = 0u64;
    let mut check = 0.0;
    for s in stream.by_ref() {
        let s = s.expect("plans");
        check += s.pose.x;
        samples += 1;
    }
    let wall = t0.elapsed().as_secs_f64();
    let sum = stream.summary();
    println!(
        "{n} segments, {samples} samples, {:.1} s of motion, {} blends, {} stops: {:.3} s wall, {:.0} segments/s, {:.0} samples/s, peak RSS {} KiB (checksum {check:.3})",
        sum.duration,
        sum.blends,
        sum.exact_stops,
        wall,
        n as f64 / wall,
        samples as f64 / wall,
        peak_rss_kib()
    );
}
