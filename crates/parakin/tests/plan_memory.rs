//! The streaming planner's memory does not grow with the path (issue 11): a global allocator that
//! tracks the bytes in use and their peak watches a plan of 2 000 and of 40 000 segments (a
//! raster with a blend at every corner). The whole-path design held every sample (~1 KB each).
//! The same allocator watches a workspace map drawn in blocks (`workspace --resolution 2000`).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};

use nalgebra::Vector2;
use parakin::Pose;
use parakin::trajectory::{Geometry, Line};
use parakin::trajectory::{Limits, Motion, PlanOptions, PlanStream, SegmentSpec, Timing};

struct Tracking;

static IN_USE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);

fn grow(bytes: usize) {
    let now = IN_USE.fetch_add(bytes as isize, Ordering::SeqCst) + bytes as isize;
    PEAK.fetch_max(now, Ordering::SeqCst);
}

// SAFETY: forwards to the system allocator; only counts.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        grow(layout.size());
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        IN_USE.fetch_sub(layout.size() as isize, Ordering::SeqCst);
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        IN_USE.fetch_sub(layout.size() as isize, Ordering::SeqCst);
        grow(new_size);
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Tracking = Tracking;

/// The counters are the process's: `cargo test` runs a binary's tests on threads at once, and
/// one test's allocations would raise another's peak. Each test holds this while it measures.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn alone() -> std::sync::MutexGuard<'static, ()> {
    ONE_AT_A_TIME.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A raster: 1 mm across, 0.5 mm up, 40 times, then back down the same way (a reversal).
fn vertex(i: u64) -> Vector2<f64> {
    let k = i % 160;
    let k = if k <= 80 { k } else { 160 - k };
    Vector2::new(0.46 + 1e-3 * k.div_ceil(2) as f64, 0.49 + 0.5e-3 * (k / 2) as f64)
}

/// Plans `n` segments as a stream (with `torques`, within the `paper` robot's torque limits at
/// 0.3 N m, their split computed for every sample as `plan --dynamics` does); returns (samples,
/// the peak of the bytes in use above the start).
fn stream(n: u64, torques: bool) -> (u64, isize) {
    let segments = (0..n).map(|i| {
        Ok(SegmentSpec {
            geometry: Geometry::Line(Line::new(vertex(i), vertex(i + 1))),
            psi_end: 0.0,
            timing: Timing::Feed { speed: 0.05 },
            place: format!("move {}", i + 1),
            line: i as usize + 1,
            motion: Motion::Feed,
            tolerance: None,
        })
    });
    let start = vertex(0);
    let options = PlanOptions {
        ts: 0.002,
        start: Pose::new(start.x, start.y, 0.0),
        limits: Limits { tolerance: 1e-4, ..Limits::default() },
        stop_at_curvature_jumps: false,
        robot: None,
        torques,
        listed_jumps: 20,
    };
    let robot = torques.then(|| {
        let text = parakin::Robot::builtin("paper")
            .unwrap()
            .to_toml()
            .replace("torque_limit = 15.0", "torque_limit = 0.3");
        std::sync::Arc::new(parakin::Robot::from_toml_str(&text).unwrap())
    });
    let options = PlanOptions { robot: robot.clone(), ..options };
    let mut split = robot.map(|r| parakin::trajectory::PlanTorques::new(r, 0.0));
    let base = IN_USE.load(Ordering::SeqCst);
    PEAK.store(base, Ordering::SeqCst);
    let mut plan = PlanStream::new(segments, options).unwrap();
    let mut count = 0;
    for s in plan.by_ref() {
        let s = s.unwrap();
        if let Some(t) = split.as_mut() {
            t.at(&s).unwrap();
        }
        count += 1;
    }
    assert_eq!(plan.summary().segments as u64, n);
    (count, PEAK.load(Ordering::SeqCst) - base)
}

#[test]
fn peak_memory_does_not_grow_with_the_path() {
    flat(false);
}

/// With torque limits too (`plan --dynamics`), 0.3 N m drives that slow the raster.
#[test]
fn peak_memory_with_torque_limits_does_not_grow_with_the_path() {
    flat(true);
}

fn flat(torques: bool) {
    let _alone = alone();
    let (short_samples, short_peak) = stream(2_000, torques);
    let (long_samples, long_peak) = stream(40_000, torques);
    eprintln!(
        "2 000 segments: {short_samples} samples, peak {short_peak} B; 40 000: {long_samples} samples, peak {long_peak} B"
    );
    assert!(long_samples > 15 * short_samples);
    // the look-ahead window, not the path: the same peak within a few kilobytes, far below one
    // byte per sample of the long plan
    assert!(long_peak < short_peak + 16_384, "{long_peak} B against {short_peak} B");
    // holding the samples (as the whole-path design did) needs this much
    let whole = long_samples as usize * std::mem::size_of::<parakin::trajectory::TrajectorySample>();
    assert!((long_peak as usize) * 50 < whole, "{long_peak} B against {whole} B for the samples");
}

/// A workspace map reduced a block at a time (`parakin workspace` above 500 points a side) keeps
/// the drawn cells, not the grid: at 480 points a side in blocks of 8 its peak is that of 120 in
/// blocks of 2 (the same 60 x 60 drawn cells) within the bands of rows in flight, and a tenth of
/// the whole 480-a-side map (5.5 MB; at 2000 a side the map held 160 MB).
#[test]
fn a_map_in_blocks_keeps_the_drawn_cells_not_the_grid() {
    use parakin::kinematics::workspace_map_blocks;
    let _alone = alone();
    let robot = parakin::Robot::builtin("paper").unwrap();
    let peak = |resolution: usize, block: usize| {
        let base = IN_USE.load(Ordering::SeqCst);
        PEAK.store(base, Ordering::SeqCst);
        let (map, _) = workspace_map_blocks(&robot, 0.0, resolution, block, 1, 100.0, &|| ());
        let peak = PEAK.load(Ordering::SeqCst) - base;
        assert_eq!((map.xs.len(), map.condition.len()), (60, 60));
        peak
    };
    peak(120, 2); // the thread pool's own allocations, once
    let (small, large) = (peak(120, 2), peak(480, 8));
    let whole = 480 * 480 * (std::mem::size_of::<Option<f64>>() + std::mem::size_of::<f64>());
    eprintln!("120 in blocks of 2: peak {small} B; 480 in blocks of 8: {large} B; the whole map {whole} B");
    assert!((large as usize) * 10 < whole, "{large} B against {whole} B for the whole map");
    assert!(large < 4 * small, "{large} B against {small} B");
}
