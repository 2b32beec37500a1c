//! Reading and planning a long polyline written two ways, as a path file and as G-code, with the
//! same geometry in the same run: `cargo bench -p parakin --bench path_files`.
//!
//! Both inputs go the way `parakin plan` takes them: the path file is parsed (`PathSpec::
//! from_toml_str`) and its segments planned; the program is read once for its refusals and
//! warnings (`gcode::check`) and then streamed into the planner (`gcode::Segments`). Every sample
//! at Ts = 2 ms is drawn. The path file's time used to grow with the square of its length (each
//! segment's line was found by counting the newlines before it); the two rows of one size show
//! whether the path file now costs what the program costs.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use parakin::Pose;
use parakin::trajectory::gcode::{GcodeOptions, Segments, check};
use parakin::trajectory::{Limits, PathSpec, PlanOptions, PlanStream};

/// The vertices of a zig-zag polyline: `n` moves of 0.5-1.5 mm turning by up to 7 degrees, kept
/// within a 0.1 m square around (0.5, 0.5) (a quarter turn where it would leave it).
fn vertices(n: usize) -> Vec<(f64, f64)> {
    let (mut x, mut y, mut heading) = (0.45_f64, 0.5_f64, 0.0_f64);
    (0..n)
        .map(|k| {
            let k = k as f64;
            heading += 7.0_f64.to_radians() * (0.37 * k).sin();
            let length = 1e-3 * (1.0 + 0.5 * (0.11 * k).sin());
            x += length * heading.cos();
            y += length * heading.sin();
            if (x - 0.5).abs() > 0.05 || (y - 0.5).abs() > 0.05 {
                heading += core::f64::consts::FRAC_PI_2;
            }
            // the six decimals both files print
            ((x * 1e6).round() / 1e6, (y * 1e6).round() / 1e6)
        })
        .collect()
}

fn path_file(points: &[(f64, f64)]) -> String {
    let mut s =
        String::from("start = [0.45, 0.5, 0.0]\n[limits]\nspeed = 0.05\naccel = 1.0\ntolerance = 0.0001\n");
    for (x, y) in points {
        s += &format!("\n[[segment]]\nkind = \"line\"\nto = [{x:.6}, {y:.6}]\nspeed = 0.05\n");
    }
    s
}

/// The same moves in millimetres about program zero at (0.45, 0.5), blended within 0.1 mm.
fn program(points: &[(f64, f64)]) -> String {
    let mut s = String::from("G21 G90 G64 P0.1\n");
    for (x, y) in points {
        s += &format!("G1 X{:.3} Y{:.3} F3000\n", (x - 0.45) * 1e3, (y - 0.5) * 1e3);
    }
    s + "M2\n"
}

fn limits() -> Limits {
    Limits { speed: 0.05, accel: 1.0, tolerance: 1e-4, ..Limits::default() }
}

fn plan_path_file(text: &str) -> u64 {
    let spec = PathSpec::from_toml_str(text).expect("a valid path file");
    let options = PlanOptions::of(&spec, 0.002);
    let stream = PlanStream::new(spec.segments.iter().cloned().map(Ok), options).expect("valid options");
    stream.map(|s| s.expect("plannable").t.to_bits() & 1).sum()
}

fn plan_program(text: &str) -> u64 {
    let start = Pose::new(0.45, 0.5, 0.0);
    let options = GcodeOptions::at(start.xy(), start, limits());
    let report = check(text, &options).expect("a valid program");
    assert!(report.segments > 0);
    let spec = PathSpec { start, limits: limits(), segments: Vec::new(), stop_at_curvature_jumps: false };
    let segments = Segments::new(text, options).expect("valid options");
    let stream = PlanStream::new(segments, PlanOptions::of(&spec, 0.002)).expect("valid options");
    stream.map(|s| s.expect("plannable").t.to_bits() & 1).sum()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan_polyline");
    group.sample_size(10);
    for n in [1_000, 16_000, 100_000] {
        let points = vertices(n);
        let (file, gcode) = (path_file(&points), program(&points));
        group.bench_with_input(BenchmarkId::new("path_file", n), &file, |b, t| b.iter(|| plan_path_file(t)));
        group.bench_with_input(BenchmarkId::new("gcode", n), &gcode, |b, t| b.iter(|| plan_program(t)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
