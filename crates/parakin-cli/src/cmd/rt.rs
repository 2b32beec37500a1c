//! `parakin rt SCENARIO.toml \[--period P\] \[--duration D\]`: the control and estimation step on a
//! periodic timer (absolute-time sleeps with `clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)`, so
//! the period does not drift), against the simulated plant stepped in lock-step.
//!
//! Per period k it records the OS wake-up latency (actual wake time minus the deadline
//! t0 + k P), the computation time (measurement, estimators and controller: what a real controller
//! runs each period) and the plant's simulation time (which a real robot does not need). A
//! *computation miss* is a computation longer than the period; an *overrun* is a period whose
//! whole work (computation and plant) ended after the next deadline. Optional real-time priority
//! (SCHED_FIFO) and CPU pinning, with a clear message where the system does not permit them.
//! The timer slack is set to 1 ns; `--spin US` sleeps until US microseconds before each deadline
//! and spins from there, trading CPU time for a wake-up that the OS latency no longer delays.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use parakin::simulation::{Record, Simulation, Sink, Summary};
use serde::Serialize;

use super::simulate::{Overrides, load_scenario};
use crate::cli::RtArgs;

struct Discard;
impl Sink for Discard {
    fn record(&mut self, _: &Record<'_>) {}
}

/// Upper bucket edges of the histograms \[ns\]; the last bucket is everything above.
pub const BUCKETS_NS: [u64; 14] = [
    1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000, 200_000, 500_000, 1_000_000, 2_000_000, 5_000_000,
    10_000_000, 20_000_000,
];

/// A distribution of times.
#[derive(Debug, Clone, Serialize)]
pub struct Histogram {
    /// Counts per bucket: below each edge of `edges_ns`, then the rest.
    pub counts: Vec<u64>,
    /// The bucket edges \[ns\].
    pub edges_ns: Vec<u64>,
    /// Mean \[ns\].
    pub mean_ns: f64,
    /// Median \[ns\].
    pub median_ns: f64,
    /// 99.9th percentile \[ns\].
    pub p999_ns: f64,
    /// Worst \[ns\].
    pub worst_ns: f64,
}

impl Histogram {
    fn of(mut v: Vec<f64>) -> Self {
        let mut counts = vec![0u64; BUCKETS_NS.len() + 1];
        for x in &v {
            let b = BUCKETS_NS.iter().position(|e| *x < *e as f64).unwrap_or(BUCKETS_NS.len());
            counts[b] += 1;
        }
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v.get(((v.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0.0);
        Self {
            counts,
            edges_ns: BUCKETS_NS.to_vec(),
            mean_ns: v.iter().sum::<f64>() / v.len().max(1) as f64,
            median_ns: at(0.5),
            p999_ns: at(0.999),
            worst_ns: v.last().copied().unwrap_or(0.0),
        }
    }
}

/// The report of `parakin rt`.
#[derive(Debug, Clone, Serialize)]
pub struct RtReport {
    /// The period \[s\].
    pub period_s: f64,
    /// Control steps run, k = 0 ..= the summary's `steps` (so `steps` + 1: the plant is advanced
    /// between them, `steps` times; `simulate` counts the same run as `steps` periods).
    pub periods: u64,
    /// OS wake-up latency after each deadline (the jitter of the timer, not of parakin).
    pub wakeup_latency: Histogram,
    /// Measurement, estimators and controller per period.
    pub computation: Histogram,
    /// The simulated plant per period (not part of a real controller's work).
    pub plant: Histogram,
    /// Periods whose computation took longer than the period.
    pub computation_misses: u64,
    /// Periods whose whole work ended after the next deadline.
    pub overruns: u64,
    /// Whether SCHED_FIFO was obtained (null: not asked).
    pub realtime_priority: Option<bool>,
    /// Whether the CPU pinning was obtained (null: not asked).
    pub pinned: Option<bool>,
}

#[allow(unsafe_code)]
mod os {
    //! The few system calls of the real-time loop.

    /// CLOCK_MONOTONIC now \[ns\].
    pub fn now_ns() -> i128 {
        let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: `ts` is a valid, writable timespec.
        unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
        i128::from(ts.tv_sec) * 1_000_000_000 + i128::from(ts.tv_nsec)
    }

    /// Sleeps until the absolute CLOCK_MONOTONIC time `t_ns` (no drift: deadlines are absolute).
    pub fn sleep_until(t_ns: i128) {
        let ts = libc::timespec {
            tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
            tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
            let r = unsafe {
                libc::clock_nanosleep(libc::CLOCK_MONOTONIC, libc::TIMER_ABSTIME, &ts, std::ptr::null_mut())
            };
            if r != libc::EINTR {
                break;
            }
        }
    }

    /// Sets this thread's timer slack to 1 ns (the default 50 us delays every wake-up).
    pub fn tight_timer_slack() {
        // SAFETY: PR_SET_TIMERSLACK takes one integer argument.
        unsafe {
            libc::prctl(
                libc::PR_SET_TIMERSLACK,
                1 as libc::c_ulong,
                0 as libc::c_ulong,
                0 as libc::c_ulong,
                0 as libc::c_ulong,
            )
        };
    }

    /// Asks for SCHED_FIFO at `priority`; false where not permitted.
    pub fn realtime(priority: i32) -> bool {
        let p = libc::sched_param { sched_priority: priority };
        // SAFETY: `p` is a valid sched_param; pid 0 is this thread.
        unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) == 0 }
    }

    /// Locks the process's memory (no page faults in the loop); false where not permitted.
    pub fn lock_memory() -> bool {
        // SAFETY: mlockall takes flags only.
        unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) == 0 }
    }

    /// Pins this thread to `cpu`; false where not permitted.
    pub fn pin(cpu: usize) -> bool {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET writes inside it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
        }
    }
}

/// Runs `parakin rt`: checks the options and loads the scenario, asks the OS for what was
/// asked (priority, pinning), runs the control steps on the timer and reports their times.
pub fn run(args: &RtArgs) -> Result<()> {
    let (scenario, origin) = load(args)?;
    check_priority_and_cpu(args)?;
    let (realtime_priority, pinned) = ask_the_os(args);
    check_spin(args, scenario.ts)?;
    os::tight_timer_slack();
    let spin_ns = (args.spin * 1e3).round() as i128;
    let scenario = std::sync::Arc::new(scenario);
    let mut sim = Simulation::new(scenario.clone()).with_context(|| origin.to_string())?;
    let timings = run_periods(&mut sim, scenario.ts, spin_ns, &origin)?;
    let report = RtReport {
        period_s: scenario.ts,
        periods: sim.steps() + 1,
        wakeup_latency: Histogram::of(timings.wake),
        computation: Histogram::of(timings.computation),
        plant: Histogram::of(timings.plant),
        computation_misses: timings.misses,
        overruns: timings.overruns,
        realtime_priority,
        pinned,
    };
    let summary = sim.summary();
    if args.json {
        println!("{}", serde_json::json!({ "rt": report, "summary": summary }));
        return Ok(());
    }
    print_report(args, &origin, &report, &summary);
    Ok(())
}

/// Reads the scenario with `--period` and `--duration` in place of its own (`--period` checked
/// first); returns it and the name messages give it.
fn load(args: &RtArgs) -> Result<(parakin::simulation::Scenario, String)> {
    let text = std::fs::read_to_string(args.scenario())
        .with_context(|| format!("cannot read {}", args.scenario().display()))?;
    let base: PathBuf = args.scenario().parent().map(Path::to_path_buf).unwrap_or_default();
    let origin = args.scenario().display().to_string();
    if let Some(p) = args.period
        && !(p.is_finite() && p >= 1e-5)
    {
        bail!("--period must be at least 1e-5 s, got {p}");
    }
    let scenario = load_scenario(
        &text,
        &origin,
        &base,
        Overrides { ts: args.period, duration: args.duration, ..Overrides::default() },
    )?;
    Ok((scenario, origin))
}

/// Refuses a `--priority` outside SCHED_FIFO's range and a `--cpu` this machine does not have.
fn check_priority_and_cpu(args: &RtArgs) -> Result<()> {
    if let Some(p) = args.priority
        && !(1..=99).contains(&p)
    {
        bail!("--priority must be a SCHED_FIFO priority from 1 to 99, got {p}");
    }
    if let Some(c) = args.cpu {
        let n = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
        if c >= n {
            bail!("--cpu {c}: this machine has {n} CPUs, numbered 0 to {}", n - 1);
        }
    }
    Ok(())
}

/// Asks for `--priority` (with the memory locked) and `--cpu`, warning of each refusal: whether
/// SCHED_FIFO and the pinning were obtained (None: not asked).
fn ask_the_os(args: &RtArgs) -> (Option<bool>, Option<bool>) {
    let realtime_priority = args.priority.map(|p| {
        if !os::lock_memory() {
            eprintln!("parakin: warning: locking memory (mlockall) was not permitted; page faults may delay the loop");
        }
        let ok = os::realtime(p);
        if !ok {
            eprintln!("parakin: warning: SCHED_FIFO priority {p} was not permitted here (needs CAP_SYS_NICE or root with an RT budget); running at normal priority");
        }
        ok
    });
    let pinned = args.cpu.map(|c| {
        let ok = os::pin(c);
        if !ok {
            eprintln!("parakin: warning: pinning to CPU {c} was not permitted; running unpinned");
        }
        ok
    });
    (realtime_priority, pinned)
}

/// Refuses a `--spin` that is negative or not shorter than the period `ts` \[s\].
fn check_spin(args: &RtArgs, ts: f64) -> Result<()> {
    // a spin of the whole period or more would never sleep: the CPU spins for the run
    if !(args.spin.is_finite() && args.spin >= 0.0 && args.spin * 1e-6 < ts) {
        bail!(
            "--spin {} us: it must be at least 0 and shorter than the period, {} us (a longer spin never sleeps)",
            args.spin,
            ts * 1e6
        );
    }
    Ok(())
}

/// What the loop measured, per control step \[ns\], and its counts.
struct Timings {
    wake: Vec<f64>,
    computation: Vec<f64>,
    plant: Vec<f64>,
    misses: u64,
    overruns: u64,
}

/// The control steps k = 0 ..= `sim.steps()` on the timer of period `ts` \[s\], each woken
/// `spin_ns` early to spin to its deadline, the plant advanced between them; a progress bar
/// named `origin` counts them.
fn run_periods(sim: &mut Simulation, ts: f64, spin_ns: i128, origin: &str) -> Result<Timings> {
    let period_ns = (ts * 1e9).round() as i128;
    let steps = sim.steps();
    let mut timings = Timings {
        wake: Vec::with_capacity(steps as usize + 1),
        computation: Vec::with_capacity(steps as usize + 1),
        plant: Vec::with_capacity(steps as usize + 1),
        misses: 0,
        overruns: 0,
    };
    // The bar redraws from its own thread; the loop only counts (an atomic add).
    let progress = crate::output::progress::bar(origin, steps + 1, "control steps");
    let t0 = os::now_ns() + period_ns;
    for k in 0..=steps {
        let deadline = t0 + i128::from(k) * period_ns;
        // Sleep to `spin` before the deadline, then spin on the clock (a hybrid wait: the OS wake-up
        // latency then only delays the start of the spin).
        os::sleep_until(deadline - spin_ns);
        let mut woke = os::now_ns();
        while woke < deadline {
            std::hint::spin_loop();
            woke = os::now_ns();
        }
        timings.wake.push((woke - deadline).max(0) as f64);
        let c = sim.control(k, &mut Discard).with_context(|| origin.to_string())?;
        timings.computation.push(c);
        timings.misses += u64::from(c > period_ns as f64);
        let p0 = os::now_ns();
        if k < steps {
            sim.advance(k).with_context(|| origin.to_string())?;
        }
        let done = os::now_ns();
        timings.plant.push((done - p0) as f64);
        timings.overruns += u64::from(done > deadline + period_ns);
        progress.inc(1);
    }
    progress.finish();
    Ok(timings)
}

/// The report as text: the run, what the OS granted, the times' table and histograms, and the
/// tracking error.
fn print_report(args: &RtArgs, origin: &str, report: &RtReport, summary: &Summary) {
    // the same count as `simulate`'s "N periods of Ts", with the control steps at both ends
    println!(
        "parakin rt: {} periods of {} s from {origin} ({} control steps, k = 0 to {})",
        summary.steps,
        parakin::Readable(report.period_s),
        report.periods,
        summary.steps
    );
    let said = |asked: Option<bool>, yes: String, no: String| match asked {
        Some(true) => yes,
        Some(false) => no,
        None => "not asked".to_string(),
    };
    println!(
        "  real-time priority: {}; CPU: {}",
        said(
            report.realtime_priority,
            format!("SCHED_FIFO {}", args.priority.unwrap_or(0)),
            "refused by the OS (normal priority)".into()
        ),
        said(
            report.pinned,
            format!("pinned to {}", args.cpu.unwrap_or(0)),
            "pinning refused by the OS (unpinned)".into()
        )
    );
    println!(
        "  {:<22} {:>12} {:>12} {:>12} {:>12}",
        "", "median [ns]", "mean [ns]", "p99.9 [ns]", "worst [ns]"
    );
    for (name, h) in [
        ("OS wake-up latency", &report.wakeup_latency),
        ("computation", &report.computation),
        ("plant simulation", &report.plant),
    ] {
        println!(
            "  {:<22} {:>12.0} {:>12.0} {:>12.0} {:>12.0}",
            name, h.median_ns, h.mean_ns, h.p999_ns, h.worst_ns
        );
    }
    println!("  computation misses (longer than the period): {}", report.computation_misses);
    println!("  overruns (the period's work, plant included, past the next deadline): {}", report.overruns);
    print_histograms(report);
    if let Some(t) = summary.max_tracking_error {
        println!(
            "  tracking error: max x {:.4} mm, y {:.4} mm, psi {:.4} mrad",
            t[0] * 1e3,
            t[1] * 1e3,
            t[2] * 1e3
        );
    }
}

/// The wake-up and computation histograms, each count under its bucket's label.
fn print_histograms(report: &RtReport) {
    let labels: Vec<String> = BUCKETS_NS
        .iter()
        .map(|e| format!("<{}us", e / 1000))
        .chain(std::iter::once(">=20ms".to_string()))
        .collect();
    println!("  histogram        {}", labels.join(" "));
    for (name, h) in [("wake-up", &report.wakeup_latency), ("computation", &report.computation)] {
        println!(
            "  {:<16} {}",
            name,
            h.counts
                .iter()
                .zip(&labels)
                .map(|(c, l)| format!("{c:>w$}", w = l.len()))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
}
