//! An estimator run over a whole log, on several cores where the method allows it, with the
//! bits of the run on one core.
//!
//! A recursive estimator cannot be split into independent parts: sample k needs the estimate of
//! sample k - 1. But the feedback estimator (eq. 35) forgets where it started: with every gain
//! k_i > 0 its error shrinks by about 1 - k Ts a sample (the module docs of `feedback`), so two
//! runs over the same samples from different estimates come together, first to the last digit
//! and then, once rounding makes them equal, bit for bit; from there they are the same run.
//! [`run`] uses this (a speculative split checked exactly):
//! 1. the log is cut into [`PARTS_PER_CORE`] parts a core (where the robot has more than three
//!    legs and the processor AVX, so that a core can step two at once; else one a core), every
//!    core the same number. The first part runs from the caller's start; each later part runs at the same time from a guess (Newton's solution of
//!    the sample before it), keeping a copy of its whole state every [`SNAPSHOT_EVERY`] samples.
//!    A core steps its two parts at once, interleaved (`Estimator::step_two`): one step's chain
//!    of dependent operations (rotation, elbow root, `atan2`, solve) fills the other's waits, so
//!    one core runs a log about 1.2x as fast as a plain loop of steps (`parakin bench`'s
//!    `fk_log_one_core` against `fk_log_sequential`);
//! 2. then, part after part, the exact run goes on from where the previous part ended and
//!    rewrites that part's rows until its state equals the part's copy bit for bit. From there
//!    the part's own rows are the exact ones. A part that never meets (a gain so small that the
//!    runs have not come together by its end) is rewritten whole: slower, never different.
//!
//! The result is the sequential run's to the last bit for any samples (faults and gaps
//! included); the tests compare the two. With the paper's K = 10 1/s and Ts = 2 ms the runs meet
//! after about 1500 samples, so the rewritten rows are a fraction of a per cent of a log of 10^6
//! samples. Other methods, and logs too short to split ([`MIN_PART`] samples a part), run on the
//! calling thread as one loop.

#[allow(unused_imports)]
use crate::prelude::*;

use super::{DirectKinematics, Estimator, Method, MethodOptions, Sample, Status};
use crate::math::{Pose, Real};
use core::sync::atomic::{AtomicBool, Ordering};

/// Samples between two copies of a later part's state (where the exact run checks whether it
/// has met the part).
pub const SNAPSHOT_EVERY: usize = 256;

/// The fewest samples a part of a split log has: shorter logs run on one core.
pub const MIN_PART: usize = 20_000;

/// The parts of a log that one core runs at once, interleaved (`Estimator::step_two`: one
/// feedback step's chain of dependent operations fills the other's waits).
pub const PARTS_PER_CORE: usize = 2;

/// How often (in samples) a run looks at `cancel` and a helper at the stop flag.
const CHECK_EVERY: usize = 4096;

/// A log of drive readings, one row of n values a sample, and what some methods need beside it.
#[derive(Debug, Clone, Copy)]
pub struct Log<'a> {
    /// Drives per row (the robot's n).
    pub n: usize,
    /// The readings q1M \[rad\], n a row.
    pub q: &'a [Real],
    /// Measured drive velocities \[rad/s\], n a row (`None`: backward differences).
    pub dq: Option<&'a [Real]>,
    /// Drive accelerations \[rad/s^2\], n a row (Newton's eq. 21).
    pub ddq: Option<&'a [Real]>,
    /// The desired pose a row (the feedforward estimator's eq. 26).
    pub desired: Option<&'a [Pose]>,
}

impl<'a> Log<'a> {
    /// The number of samples (rows of `q`).
    #[must_use]
    pub fn rows(&self) -> usize {
        self.q.len().checked_div(self.n).unwrap_or(0)
    }

    /// Sample `k` (a short slice, and so [`Status::Dimension`] from the step, past the end).
    #[must_use]
    pub fn sample(&self, k: usize) -> Sample<'a> {
        let n = self.n;
        let row = |v: &'a [Real]| v.get(k * n..(k + 1) * n).unwrap_or(&[]);
        Sample {
            q: row(self.q),
            dq: self.dq.map(row),
            ddq: self.ddq.map(row),
            desired: self.desired.and_then(|d| d.get(k).copied()),
            missed: 0,
        }
    }
}

/// The run was stopped by its `cancel` callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Cancelled;

/// Where a run writes its records, one row a sample: a mutable slice, or a pair of them (nested
/// for more), cut into one piece a part of the log so that each core writes its own rows.
pub trait Rows: Send + Sized {
    /// The number of rows.
    fn rows(&self) -> usize;
    /// The rows `..at` and `at..`.
    fn split(self, at: usize) -> (Self, Self);
}

impl<T: Send> Rows for &mut [T] {
    fn rows(&self) -> usize {
        self.len()
    }
    fn split(self, at: usize) -> (Self, Self) {
        self.split_at_mut(at.min(self.len()))
    }
}

impl<A: Rows, B: Rows> Rows for (A, B) {
    fn rows(&self) -> usize {
        self.0.rows().min(self.1.rows())
    }
    fn split(self, at: usize) -> (Self, Self) {
        let ((a0, a1), (b0, b1)) = (self.0.split(at), self.1.split(at));
        ((a0, b0), (a1, b1))
    }
}

/// Runs `estimator` over `log`: [`Estimator::start`] at `start` on sample 0, then a step a
/// sample, calling `record(out, i, estimator, status)` after each to write row i of `out`'s piece
/// (the sample's row in `out` for a run on one core). `record` must write the whole row: a row
/// that the exact run rewrites must keep nothing of the guess's. Leaves `estimator` in its state after
/// the last sample. `out` has a row a sample (the samples past its rows are not run). Up to
/// `threads` cores (see the module docs); the rows are those of one core bit for bit. `cancel`
/// is asked every few thousand samples, on the calling thread; when it says `true` the run stops
/// (the helpers too), `out` is partly written and the estimator's state is unspecified.
///
/// # Errors
/// [`Cancelled`] when `cancel` stopped the run.
pub fn run<O, F>(
    estimator: &mut Estimator,
    start: Pose,
    log: &Log<'_>,
    out: O,
    record: F,
    threads: usize,
    cancel: &mut dyn FnMut() -> bool,
) -> Result<(), Cancelled>
where
    O: Rows,
    F: Fn(&mut O, usize, &Estimator, Status) + Sync,
{
    run_with(estimator, start, log, out, record, threads, cancel).map(|_| ())
}

/// [`run`], returning for each later part where the exact run met it (`None`: rewritten whole).
fn run_with<O, F>(
    estimator: &mut Estimator,
    start: Pose,
    log: &Log<'_>,
    out: O,
    record: F,
    threads: usize,
    cancel: &mut dyn FnMut() -> bool,
) -> Result<Vec<Option<usize>>, Cancelled>
where
    O: Rows,
    F: Fn(&mut O, usize, &Estimator, Status) + Sync,
{
    let rows = log.rows().min(out.rows());
    // core w runs the parts w each..(w + 1) each at once
    let (cores, each) = cores_and_parts(estimator, rows, threads);
    let parts = cores * each;
    // part j: samples rows j / parts .. rows (j + 1) / parts
    let span = |j: usize| rows * j / parts..rows * (j + 1) / parts;
    let mut pieces = Vec::with_capacity(parts);
    let mut rest = out;
    for j in 0..parts {
        let (piece, after) = rest.split(span(j).len());
        pieces.push(piece);
        rest = after;
    }
    if parts == 1 {
        let Some(mut first) = pieces.pop() else { return Ok(Vec::new()) };
        let part = Part { rows: span(0), out: &mut first };
        run_exact(estimator, Some(start), log, part, &record, cancel, None)?;
        return Ok(Vec::new());
    }
    // every part a lane: the first from `start`, the later ones from a guess, with copies
    let mut lanes: Vec<Lane<O>> = pieces
        .into_iter()
        .enumerate()
        .map(|(j, out)| {
            let mut e = estimator.clone();
            let rows = span(j);
            let (start, snapshots) = if j == 0 {
                (Some(start), None)
            } else {
                guess(&mut e, start, log, rows.start);
                (None, Some(Vec::with_capacity(rows.len() / SNAPSHOT_EVERY + 1)))
            };
            Lane { estimator: e, rows, out, start, snapshots }
        })
        .collect();
    let mut groups: Vec<Vec<Lane<O>>> = Vec::with_capacity(cores);
    for _ in 0..cores {
        groups.push(lanes.drain(..each.min(lanes.len())).collect());
    }
    let stop = AtomicBool::new(false);
    let record = &record;
    let (own, others) = std::thread::scope(|s| {
        let mut groups = groups.into_iter();
        let own = groups.next();
        let helpers: Vec<_> = groups
            .map(|mut group| {
                let stop = &stop;
                s.spawn(move || {
                    run_lanes(&mut group, log, record, &mut || stop.load(Ordering::Relaxed)).map(|()| group)
                })
            })
            .collect();
        let own = own.map(|mut group| {
            let mut halt = || {
                let halt = cancel();
                if halt {
                    stop.store(true, Ordering::Relaxed);
                }
                halt
            };
            run_lanes(&mut group, log, record, &mut halt).map(|()| group)
        });
        // a helper that panicked (it cannot: the steps have no panic path) counts as stopped
        let others: Vec<_> =
            helpers.into_iter().map(|h| h.join().map_err(|_| Cancelled).and_then(|r| r)).collect();
        (own, others)
    });
    let mut lanes = Vec::with_capacity(parts);
    for group in own.into_iter().chain(others) {
        lanes.extend(group?);
    }
    let mut lanes = lanes.into_iter();
    let Some(first) = lanes.next() else { return Ok(Vec::new()) };
    *estimator = first.estimator;
    let mut met = Vec::with_capacity(parts - 1);
    for (j, mut lane) in (1..parts).zip(lanes) {
        // the exact run rewrites the part's rows until it meets one of the part's copies
        let snapshots = lane.snapshots.take().unwrap_or_default();
        let part = Part { rows: span(j), out: &mut lane.out };
        let meets = run_exact(estimator, None, log, part, record, cancel, Some(&snapshots))?;
        if meets.is_some() {
            *estimator = lane.estimator;
        }
        met.push(meets);
    }
    Ok(met)
}

/// The cores [`run`] uses for a log of `rows` samples and the parts each of them runs: every
/// core the same number of parts (so that none waits for another's extra part, and the calling
/// thread, which asks `cancel`, works to the end), [`PARTS_PER_CORE`] where the log is long
/// enough and the estimator steps two parts at once on this processor (`Estimator::pairs`),
/// else one. `(1, 1)` for estimators that do not merge.
fn cores_and_parts(estimator: &Estimator, rows: usize, threads: usize) -> (usize, usize) {
    if !estimator.merges() {
        return (1, 1);
    }
    let most = (rows / MIN_PART).max(1);
    let cores = threads.clamp(1, most);
    let each =
        if estimator.pairs() && most >= cores.saturating_mul(PARTS_PER_CORE) { PARTS_PER_CORE } else { 1 };
    (cores, each)
}

/// The copies of a later part's state: (sample, state after it).
type Snapshots = Vec<(usize, Estimator)>;

/// A part of the log as a core runs it: the first part from the run's `start`, a later one from
/// its guess, keeping [`Snapshots`].
struct Lane<O> {
    estimator: Estimator,
    rows: core::ops::Range<usize>,
    out: O,
    start: Option<Pose>,
    snapshots: Option<Snapshots>,
}

impl<O> Lane<O> {
    /// The lane's sample `i` on its own (the first part's sample 0 is its start).
    #[inline]
    fn single(
        &mut self,
        i: usize,
        log: &Log<'_>,
        record: &(impl Fn(&mut O, usize, &Estimator, Status) + Sync),
    ) {
        let sample = log.sample(self.rows.start + i);
        let status = match self.start {
            Some(pose) if i == 0 => self.estimator.start(pose, &sample),
            _ => self.estimator.step(&sample),
        };
        self.after(i, status, record);
    }

    /// After the lane's sample `i`: its record, and a copy of the state every
    /// [`SNAPSHOT_EVERY`] samples of a later part.
    #[inline]
    fn after(
        &mut self,
        i: usize,
        status: Status,
        record: &(impl Fn(&mut O, usize, &Estimator, Status) + Sync),
    ) {
        record(&mut self.out, i, &self.estimator, status);
        if let Some(copies) = self.snapshots.as_mut()
            && (i + 1).is_multiple_of(SNAPSHOT_EVERY)
        {
            copies.push((self.rows.start + i, self.estimator.clone()));
        }
    }
}

/// One core's lanes (one or two), sample by sample: two lanes' steps at once
/// ([`Estimator::step_two`]) while both have samples, then the longer one's last. `halt` is
/// asked every few thousand samples.
fn run_lanes<O>(
    lanes: &mut [Lane<O>],
    log: &Log<'_>,
    record: &(impl Fn(&mut O, usize, &Estimator, Status) + Sync),
    halt: &mut dyn FnMut() -> bool,
) -> Result<(), Cancelled> {
    let mut check =
        |i: usize| if i % CHECK_EVERY == CHECK_EVERY - 1 && halt() { Err(Cancelled) } else { Ok(()) };
    let mut from = 0;
    if let [a, b] = lanes {
        // (a first part's sample 0 is its start, on its own)
        let both = a.rows.len().min(b.rows.len());
        let first = usize::from(a.start.is_some() || b.start.is_some()).min(both);
        for i in 0..first {
            a.single(i, log, record);
            b.single(i, log, record);
        }
        for i in first..both {
            let (sa, sb) = (log.sample(a.rows.start + i), log.sample(b.rows.start + i));
            let (ta, tb) = Estimator::step_two(&mut a.estimator, &mut b.estimator, &sa, &sb);
            a.after(i, ta, record);
            b.after(i, tb, record);
            check(i)?;
        }
        from = both;
    }
    for lane in lanes.iter_mut() {
        for i in from..lane.rows.len() {
            lane.single(i, log, record);
            check(i)?;
        }
    }
    Ok(())
}

/// A part of a run: the samples `rows` and the rows of the output they write (row
/// `k - rows.start` after sample k).
struct Part<'o, O> {
    rows: core::ops::Range<usize>,
    out: &'o mut O,
}

/// The exact run over a part (`start`: the part's first sample is the run's sample 0). With
/// `meet`, stops at the first copy whose state it equals and returns its sample (the rows from
/// there on are the part's own, exact).
fn run_exact<O>(
    estimator: &mut Estimator,
    start: Option<Pose>,
    log: &Log<'_>,
    part: Part<'_, O>,
    record: &(impl Fn(&mut O, usize, &Estimator, Status) + Sync),
    cancel: &mut dyn FnMut() -> bool,
    meet: Option<&Snapshots>,
) -> Result<Option<usize>, Cancelled> {
    let Part { rows, out } = part;
    let mut copies = meet.map(|m| m.iter().peekable());
    let first = rows.start;
    for k in rows {
        let sample = log.sample(k);
        let status = match start {
            Some(pose) if k == first => estimator.start(pose, &sample),
            _ => estimator.step(&sample),
        };
        record(out, k - first, estimator, status);
        if let Some(copies) = copies.as_mut()
            && let Some((_, copy)) = copies.next_if(|(at, _)| *at == k)
            && estimator.same_state(copy)
        {
            return Ok(Some(k));
        }
        if k % CHECK_EVERY == CHECK_EVERY - 1 && cancel() {
            return Err(Cancelled);
        }
    }
    Ok(None)
}

/// A later part's start, sample `at`: the estimator reset to a guess, Newton's solution of the
/// sample before it (from `start`; `start` itself if Newton fails).
fn guess(estimator: &mut Estimator, start: Pose, log: &Log<'_>, at: usize) {
    let before = log.sample(at.saturating_sub(1));
    let guess = Method::Newton
        .build(estimator.robot().clone(), &MethodOptions::default())
        .ok()
        .and_then(|mut newton| newton.start(start, &before).is_ok().then(|| newton.pose()))
        .unwrap_or(start);
    estimator.reset(guess, before.q);
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]
mod tests {
    use super::*;
    use crate::direct::Gain;
    use alloc::sync::Arc;

    /// A log of `rows` samples of circles about the paper robot's home (its IK), with `faults`
    /// applied to the readings.
    fn log(robot: &crate::Robot, rows: usize, faults: &[(usize, usize, Real)]) -> Vec<Real> {
        let n = robot.n_legs();
        let mut q = vec![0.0; rows * n];
        for k in 0..rows {
            let t = k as Real * 0.002;
            let p =
                Pose::new(0.5 + 0.08 * (0.5 * t).cos(), 0.5 + 0.08 * (0.5 * t).sin(), 0.3 * (0.2 * t).sin());
            let ik = crate::kinematics::inverse_kinematics(robot, &p).unwrap();
            q[k * n..(k + 1) * n].copy_from_slice(&ik.q1());
        }
        for &(k, drive, value) in faults {
            q[k * n + drive] = value;
        }
        q
    }

    type Record = ([u64; 3], Status);

    fn bits(e: &Estimator, s: Status) -> Record {
        let x = e.pose();
        ([x.x.to_bits(), x.y.to_bits(), x.z.to_bits()], s)
    }

    fn record(out: &mut &mut [Record], i: usize, e: &Estimator, s: Status) {
        out[i] = bits(e, s);
    }

    fn rows(log: &Log<'_>) -> Vec<Record> {
        vec![([0; 3], Status::Dimension); log.rows()]
    }

    /// The records and the final state on `threads` cores.
    fn on(estimator: &Estimator, log: &Log<'_>, threads: usize) -> (Vec<Record>, Estimator) {
        let mut e = estimator.clone();
        let home = e.robot().home();
        let mut out = rows(log);
        let met = run_with(&mut e, home, log, out.as_mut_slice(), record, threads, &mut || false).unwrap();
        let (cores, each) = cores_and_parts(estimator, log.rows(), threads);
        assert_eq!(met.len(), cores * each - 1);
        (out, e)
    }

    /// The records and the final state of the run sample after sample, as one loop.
    fn sequential(estimator: &Estimator, log: &Log<'_>) -> (Vec<Record>, Estimator) {
        let mut e = estimator.clone();
        let home = e.robot().home();
        let mut out = rows(log);
        for (k, row) in out.iter_mut().enumerate() {
            let sample = log.sample(k);
            let status = if k == 0 { e.start(home, &sample) } else { e.step(&sample) };
            *row = bits(&e, status);
        }
        (out, e)
    }

    fn feedback(gain: Gain) -> Estimator {
        let robot = Arc::new(crate::Robot::builtin("paper").unwrap());
        let options = MethodOptions { gain, ..MethodOptions::default() };
        Method::Feedback.build(robot, &options).unwrap()
    }

    fn same_as_one_core(estimator: &Estimator, q: &[Real]) {
        let log = Log { n: 4, q, dq: None, ddq: None, desired: None };
        let (one, end) = sequential(estimator, &log);
        assert_eq!(one.len(), log.rows());
        for threads in [1, 2, 3] {
            let (many, many_end) = on(estimator, &log, threads);
            assert_eq!(many.len(), one.len());
            if let Some(k) = (0..one.len()).find(|&k| one[k] != many[k]) {
                panic!("{threads} cores: sample {k} differs: {:?} against {:?}", many[k], one[k]);
            }
            // (same_state knows the feedback estimator's state; the others run on one core)
            let state = !estimator.merges() || end.same_state(&many_end);
            assert!(state && bits(&end, Status::Updated) == bits(&many_end, Status::Updated));
        }
    }

    #[test]
    fn the_feedback_estimator_on_several_cores_gives_the_bits_of_one() {
        let e = feedback(Gain::Uniform(10.0));
        assert!(e.merges());
        let robot = e.robot().clone();
        let rows = 4 * MIN_PART;
        same_as_one_core(&e, &log(&robot, rows, &[]));
        // faults at and beside the cuts of two, three and four parts, and inside the first part
        let cuts = [rows / 4, rows / 3, rows / 2, 2 * rows / 3, 3 * rows / 4];
        let mut faults = vec![(100, 0, Real::NAN), (5000, 2, 3.0)];
        for c in cuts {
            faults.extend([
                (c - 1, 1, Real::NAN),
                (c, 3, Real::INFINITY),
                (c + 1, 0, 2.5),
                (c + 300, 2, Real::NAN),
            ]);
        }
        same_as_one_core(&e, &log(&robot, rows, &faults));
        // parts of unequal lengths (a core's second part a sample longer than its first)
        same_as_one_core(&e, &log(&robot, rows + 3, &[(rows / 2 + 1, 2, Real::NAN)]));
        // a per-drive gain, over three parts (two on one core, or one a core)
        let three = 3 * MIN_PART;
        same_as_one_core(&feedback(Gain::PerDrive(vec![10.0, 20.0, 5.0, 40.0])), &log(&robot, three, &[]));
    }

    #[test]
    fn a_part_that_never_meets_the_exact_run_is_rewritten_whole() {
        // k Ts = 1e-4: the runs come together after about 3e5 samples, far past a part's end
        let e = feedback(Gain::Uniform(0.05));
        assert!(e.merges());
        let robot = e.robot().clone();
        let q = log(&robot, 2 * MIN_PART, &[]);
        let log = Log { n: 4, q: &q, dq: None, ddq: None, desired: None };
        let mut copy = e.clone();
        let home = robot.home();
        let met =
            run_with(&mut copy, home, &log, rows(&log).as_mut_slice(), record, 2, &mut || false).unwrap();
        assert_eq!(met, vec![None]);
        same_as_one_core(&e, &q);
        // the paper's gain meets within a few thousand samples
        let mut out = rows(&log);
        let met = run_with(
            &mut feedback(Gain::Uniform(10.0)),
            home,
            &log,
            out.as_mut_slice(),
            record,
            2,
            &mut || false,
        )
        .unwrap();
        let at = met[0].unwrap();
        assert!((MIN_PART..MIN_PART + 5000).contains(&at), "met at {at}");
    }

    #[test]
    fn without_contraction_or_samples_enough_the_log_runs_on_one_core() {
        let robot = Arc::new(crate::Robot::builtin("paper").unwrap());
        let q = log(&robot, 2 * MIN_PART, &[]);
        for e in [
            feedback(Gain::Uniform(0.0)),
            feedback(Gain::PerDrive(vec![10.0, 0.0, 10.0, 10.0])),
            Method::Newton.build(robot.clone(), &MethodOptions::default()).unwrap(),
        ] {
            assert!(!e.merges());
            same_as_one_core(&e, &q);
        }
        // too short a log for two parts
        same_as_one_core(&feedback(Gain::Uniform(10.0)), &q[..4 * (2 * MIN_PART - 1)]);
    }

    #[test]
    fn the_same_state_is_the_same_bits_of_every_part_of_it() {
        let a = feedback(Gain::Uniform(10.0));
        let home = a.robot().home();
        let q = log(a.robot(), 3, &[]);
        let (q0, q1) = (&q[..4], &q[4..8]);
        let started = |pose: Pose| {
            let mut e = a.clone();
            e.reset(pose, q0);
            e
        };
        let mut b = started(home);
        assert!(b.same_state(&started(home)));
        // the pose, to the sign of a zero (atan2 tells -0 from 0)
        assert!(!b.same_state(&started(Pose::new(home.x, home.y + 1e-16, home.z))));
        assert!(!started(Pose::new(0.5, 0.5, 0.0)).same_state(&started(Pose::new(0.5, 0.5, -0.0))));
        // the readings kept
        let mut c = a.clone();
        c.reset(home, q1);
        assert!(!b.same_state(&c));
        // a rejected sample holds the pose but not the history (its gap)
        let mut d = started(home);
        assert!(
            !d.step(&Sample { q: &[Real::NAN; 4], dq: None, ddq: None, desired: None, missed: 0 }).is_ok()
        );
        assert_eq!(d.pose(), b.pose());
        assert!(!b.same_state(&d));
        // the velocity, the anchor and the residual, after the same step from two poses
        let mut e = started(Pose::new(home.x + 1e-9, home.y, home.z));
        let step = Sample { q: q1, dq: None, ddq: None, desired: None, missed: 0 };
        assert!(b.step(&step).is_ok() && e.step(&step).is_ok());
        assert!(!b.same_state(&e));
        let mut f = b.clone();
        assert!(f.same_state(&b) && !f.same_state(&feedback(Gain::Uniform(10.0))));
        // a state equal in everything but the velocity: the step of the same sample from the end
        f.reset(b.pose(), q1);
        assert!(!f.same_state(&b), "reset forgets the velocity");
    }

    #[test]
    fn a_status_code_is_shared_by_the_statuses_that_print_the_same() {
        let mut all = vec![
            Status::Converged { iterations: 3, residual: 1e-13 },
            Status::Updated,
            Status::OutOfIterations { iterations: 50, residual: 0.1 },
            Status::Singular,
            Status::NonFinitePose,
            Status::NoDesired,
            Status::Dimension,
            Status::Inconsistent,
        ];
        for i in [1, 2, 4, 9, 1000] {
            all.extend([
                Status::NonFinite { drive: i },
                Status::NonFiniteVelocity { drive: i },
                Status::NonFiniteAcceleration { drive: i },
                Status::Jump { drive: i },
                Status::Unreachable { leg: i },
                Status::Isolated { drive: i },
            ]);
        }
        for a in &all {
            let back = Status::from_code(a.code()).unwrap();
            assert_eq!((back.to_string(), back.code()), (a.to_string(), a.code()));
            for b in &all {
                assert_eq!(a.code() == b.code(), a.to_string() == b.to_string(), "{a} and {b}");
            }
        }
        assert_eq!(Status::Updated.code(), 0);
        assert_eq!(Status::from_code(13 << 24), None);
        assert_eq!(Status::from_code((12 << 24) | 1), None);
        assert_eq!(Status::from_code((2 << 24) | 5), None);
    }

    #[test]
    fn a_reading_step_that_overflows_is_a_jump_not_a_nan_pose() {
        // -1e308 is a plausible step from 0 (it wraps to 0.56 rad); 1e308 after it is an
        // infinite step, whose wrap is NaN: it used to pass the plausibility test (NaN > limit is
        // false) and integrate a NaN rate into the pose
        for method in [Method::Feedback, Method::Feedforward] {
            let robot = Arc::new(crate::Robot::builtin("paper").unwrap());
            let mut e = method.build(robot.clone(), &MethodOptions::default()).unwrap();
            let home = robot.home();
            let mut q = crate::kinematics::inverse_kinematics(&robot, &home).unwrap().q1();
            q[0] = 0.0;
            e.reset(home, &q);
            let desired = Some(home);
            let mut step = |v: Real| {
                q[0] = v;
                e.step(&Sample { q: &q, dq: None, ddq: None, desired, missed: 0 })
            };
            assert!(crate::math::wrap_angle(-1e308 - 0.0).abs() < 1.0);
            let _ = step(-1e308);
            assert_eq!(step(1e308), Status::Jump { drive: 1 }, "{method}");
            assert!(e.pose().iter().all(|v| v.is_finite()), "{method}: {:?}", e.pose());
        }
    }

    #[test]
    fn cancel_stops_every_core() {
        use core::sync::atomic::AtomicUsize;
        let e = feedback(Gain::Uniform(10.0));
        let robot = e.robot().clone();
        let q = log(&robot, 2 * MIN_PART, &[]);
        let log = Log { n: 4, q: &q, dq: None, ddq: None, desired: None };
        // The helper waits at its 1000th row until cancel has been asked twice (so that it
        // cannot finish first, however the threads are scheduled); from there it may only run to
        // its next look at the stop flag or the one after.
        let main = std::thread::current().id();
        let (asked_twice, helper_rows) = (AtomicBool::new(false), AtomicUsize::new(0));
        let counted = |o: &mut &mut [Record], i: usize, e: &Estimator, s: Status| {
            if std::thread::current().id() != main && helper_rows.fetch_add(1, Ordering::SeqCst) == 999 {
                while !asked_twice.load(Ordering::SeqCst) {
                    std::hint::spin_loop();
                }
            }
            record(o, i, e, s);
        };
        let mut asked = 0;
        let mut cancel = || {
            asked += 1;
            asked_twice.store(asked >= 2, Ordering::SeqCst);
            asked == 2
        };
        let r = run(&mut e.clone(), robot.home(), &log, rows(&log).as_mut_slice(), counted, 2, &mut cancel);
        assert_eq!(r.err(), Some(Cancelled));
        assert_eq!(asked, 2);
        let helper = helper_rows.load(Ordering::SeqCst);
        assert!((1000..=2 * CHECK_EVERY).contains(&helper), "the helper wrote {helper} rows of {}", MIN_PART);
    }
}
