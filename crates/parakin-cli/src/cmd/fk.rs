//! `parakin fk`: joints CSV -> poses CSV by Newton's method, the feedforward or the feedback
//! estimator (README.md). Measurement faults are flagged in the `status` column and the run goes on;
//! a file that cannot be read is an error.

use anyhow::{Result, bail};
use parakin::KinematicsError;
use parakin::Pose;
use parakin::direct::{
    DirectKinematics, Estimator, Gain, Method, MethodOptions, OptionError, OptionRequest, Sample, SampleLabel,
};

use super::numbered;
use crate::cli::FkArgs;
use crate::output::write_table;
use parakin::files::table::{
    Column, CsvLine, CsvRows, Kind, TableOut, Times, floats, scan_times, smallest_step,
};

/// Relative tolerance of "uniformly spaced" and of matching sample times.
const TIME_TOL: f64 = 1e-6;

fn gains(list: &crate::cli::GainList) -> Gain {
    match list.0.as_slice() {
        [k] => Gain::Uniform(*k),
        k => Gain::PerDrive(k.to_vec()),
    }
}

/// How the sampling period is known: `--ts`, or the smallest step of the `t` column (the
/// smallest step, not the first, because the steps of a uniform log differ in their last bits).
/// Passes over the `t` column decide it before the run (as when the whole file was read first):
/// where a step is not a whole multiple of it, the methods that need Ts stop at that row, and the
/// others run without counting gaps.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Period {
    /// `--ts`, or the smallest step; every step a whole number of it.
    Known(f64),
    /// One sample: no step.
    OneSample,
    /// The steps are not whole multiples of one period.
    Irregular,
}

/// The period of `--input` (see [`Period`]), from one or two passes over its `t` column.
fn period_of(args: &FkArgs) -> Result<Period> {
    let input = &args.input;
    // a pass before the run needs a file (a pipe can be read once): without --ts for the period,
    // and for the methods without a period to count the gaps
    let file_first = || -> Result<()> {
        if std::fs::metadata(input).is_ok_and(|m| !m.is_file()) {
            bail!(
                "{}: not a regular file (a pipe?): fk reads its input twice here ({}); write it to a file first",
                input.display(),
                if args.ts.is_none() {
                    "first for the sampling period: --ts saves that pass"
                } else {
                    "first for its gaps"
                }
            );
        }
        Ok(())
    };
    let ts = match args.ts {
        Some(ts) if !(ts.is_finite() && ts > 0.0) => {
            bail!("--ts must be a positive number of seconds, got {ts}")
        }
        Some(ts) => ts,
        None => match file_first().and_then(|()| Ok(smallest_step(input)?))? {
            ts if ts.is_finite() => ts,
            _ => return Ok(Period::OneSample),
        },
    };
    if args.method.needs_sampling_period() {
        // every step must then be a whole number of periods: the run checks each as it comes
        // (one pass over the file fewer), and refuses the first that is not, as here
        return Ok(Period::Known(ts));
    }
    file_first()?;
    let (mut last, mut bad): (Option<f64>, Option<(u64, f64)>) = (None, None);
    scan_times(input, |line, t| {
        if let Some(l) = last
            && periods_in(t - l, ts).is_none()
        {
            bad = Some((line, t - l));
            return false;
        }
        last = Some(t);
        true
    })?;
    Ok(if bad.is_none() { Period::Known(ts) } else { Period::Irregular })
}

/// The whole number of periods `ts` in `step`, if it is one (at least 1; a gap is counted in a
/// u32: more periods than that is not a gap but a new log).
fn periods_in(step: f64, ts: f64) -> Option<u32> {
    let m = (step / ts).round();
    (m >= 1.0 && m <= f64::from(u32::MAX) && (step - m * ts).abs() <= TIME_TOL * ts * m).then_some(m as u32)
}

/// The refusal of a step that is not a whole number of periods, for the methods that need them.
fn not_whole(args: &FkArgs, line: u64, step: f64, ts: f64) -> anyhow::Error {
    let input = args.input.display();
    match args.ts {
        Some(_) => anyhow::anyhow!(
            "{input} line {line}: the step {step:?} s is not a whole number of --ts {ts:?} s: is --ts the file's sampling period?"
        ),
        None => anyhow::anyhow!(
            "{input} line {line}: the step {step:?} s is not a whole number of sampling periods of {ts:?} s (the smallest step of t); give --ts"
        ),
    }
}

/// The columns of a joints file, row by row: t, q1..qn and the optional dq and ddq groups, for
/// an n-drive robot.
struct Joints {
    rows: CsvRows,
    times: Times,
    q: Vec<Column>,
    dq: Option<Vec<Column>>,
    ddq: Option<Vec<Column>>,
    /// Per drive, the robot file's encoder offset \[rad\]: readings minus it are the angles.
    offsets: Vec<f64>,
}

impl Joints {
    fn open(path: &std::path::Path, robot: &parakin::Robot) -> Result<Self> {
        let n = robot.n_legs();
        let rows = CsvRows::open(path)?;
        let times = Times::of(&rows)?;
        let q = rows.drive_columns(robot)?;
        let dq_names = numbered("dq", n);
        let ddq_names = numbered("ddq", n);
        let has_dq = rows.group(&dq_names)?;
        let has_ddq = rows.group(&ddq_names)?;
        if has_ddq && !has_dq {
            bail!("{}: has ddq columns but no dq columns", rows.file);
        }
        let dq = if has_dq { Some(rows.columns(&dq_names)?) } else { None };
        let ddq = if has_ddq { Some(rows.columns(&ddq_names)?) } else { None };
        let offsets = robot.legs().iter().map(|l| l.encoder_offset).collect();
        Ok(Self { rows, times, q, dq, ddq, offsets })
    }

    /// The current row's q1..qn, then dq1..dqn and ddq1..ddqn where the file has them, appended
    /// to `values` (a [`Batch`]'s layout).
    /// The q values are encoder readings: the robot file's `encoder_offset` is taken off them
    /// (a constant offset leaves the rates as they are).
    fn read_into(&self, values: &mut Vec<f64>) -> Result<()> {
        for (c, offset) in self.q.iter().zip(&self.offsets) {
            values.push(self.rows.number(c)? - offset);
        }
        for c in self.dq.iter().flatten().chain(self.ddq.iter().flatten()) {
            values.push(self.rows.number(c)?);
        }
        Ok(())
    }
}

/// `--desired`, read in step with the joints: one pose per joints row, at the same times.
struct Desired {
    rows: CsvRows,
    times: Times,
    x: Vec<Column>,
}

impl Desired {
    fn open(path: &std::path::Path) -> Result<Self> {
        let rows = CsvRows::open(path)?;
        let times = Times::of(&rows)?;
        let names = ["x", "y", "psi"].map(String::from);
        rows.require(&names, " (a trajectory has t,x,y,psi,...)")?;
        let x = rows.columns(&names)?;
        Ok(Self { rows, times, x })
    }

    /// The desired pose at joints row `joints` (time `t`); `tol` is the time tolerance \[s\].
    fn next(&mut self, joints: &mut Joints, t: f64, tol: f64) -> Result<Pose> {
        if !self.rows.next_row()? {
            // as many samples as the joints file has are needed: say how many that is
            let have = self.rows.rows();
            while joints.rows.next_row()? {}
            bail!("{}: {have} samples, the joints file has {}", self.rows.file, joints.rows.rows());
        }
        let td = self.times.next(&self.rows)?;
        if (t - td).abs() > tol {
            bail!(
                "{} line {}: t = {td} where {} has t = {t}",
                self.rows.file,
                self.rows.line(),
                joints.rows.file
            );
        }
        let f = |i: usize| self.rows.finite(&self.x[i]);
        Ok(Pose::new(f(0)?, f(1)?, f(2)?))
    }
}

/// The start pose: `--start` (checked against the robot), the first desired pose for the
/// feedforward estimator, or the robot's home.
fn start_pose(args: &FkArgs, robot: &parakin::Robot, desired: Option<Pose>) -> Result<Pose> {
    Ok(match (&args.start, args.method, desired) {
        (Some(s), ..) => {
            // (the library's kind: a pose out of reach exits 5)
            parakin::kinematics::inverse_kinematics(robot, &s.pose).map_err(|e| crate::Worded {
                kind: e.kind(),
                text: format!("--start {} is not a pose of robot '{}': {e}", s.text, robot.name()),
            })?;
            s.pose
        }
        (None, Method::Feedforward, Some(d)) => d,
        _ => robot.home(),
    })
}

/// The options of `--method` from the command line (the sampling period only where the method
/// needs it: Newton's family takes any sample times). An option the method does not use is
/// refused, naming whose it is, as the Python package does: it would otherwise be ignored.
fn method_options(args: &FkArgs, n: usize, ts: Option<f64>, file: &str) -> Result<MethodOptions> {
    let m = args.method;
    let request = OptionRequest {
        ts: if m.needs_sampling_period() { ts } else { None },
        gain: args.gain.as_ref().map(gains),
        epsilon: args.epsilon,
        max_iterations: args.max_iterations,
        compensate_lead: args.compensate_lead,
        max_drive_step: args.max_drive_step,
        counts: args.counts,
        calibration_tolerance: args.calibration_tolerance,
    };
    request.resolve(m, n).map_err(|e| match e {
        OptionError::NeedsTs { .. } => {
            anyhow::anyhow!("{file}: one sample gives no sampling period; give --ts")
        }
        e => super::option_error(e),
    })
}

/// Runs `parakin fk`: reads the joints (and the desired poses) row by row, builds the method
/// from the registry, estimates and writes the poses with their status as it reads. Memory does
/// not grow with the file's length.
pub fn run(args: &FkArgs) -> Result<()> {
    let mut inputs: Vec<&std::path::Path> = vec![&args.input];
    if let Some(d) = &args.desired {
        inputs.push(d);
    }
    super::refuse_overwrite(&args.output, &inputs)?;
    parakin::direct::max_condition(args.max_condition).map_err(super::option_error)?;
    let robot = std::sync::Arc::new(crate::load_robot(&args.robot)?);
    let period = period_of(args)?;
    let mut done = None;
    write_table(&args.output, |out| {
        let d = run_once(args, &robot, period, out)?;
        done = Some(d);
        Ok(d.0)
    })?;
    let (samples, flagged, name) = done.expect("a finished run counted its samples");
    // the period in use, and where it came from: a jittered time stamp makes the smallest step
    // (and so Ts) smaller than the log's period, which the gap labels then show
    // to ten significant digits: the smallest step of a uniform log is Ts give or take its rounding
    let short = parakin::Readable;
    let period = match (period, args.ts) {
        // (`{:?}`: 1e-300 as such, not as 300 digits)
        (Period::Known(ts), Some(_)) => format!(" at Ts = {ts:?} s (--ts)"),
        (Period::Known(ts), None) => format!(" at Ts = {} s (the smallest step of t)", short(ts)),
        (Period::OneSample, _) => String::new(),
        (Period::Irregular, _) => " (steps not whole periods: no gaps counted)".to_string(),
    };
    eprintln!(
        "fk: {samples} samples by {name} on robot '{}'{period}; {flagged} flagged in the status column",
        robot.name()
    );
    Ok(())
}

/// Rows read ahead, parsed, in one message from the reading thread.
#[derive(Default)]
struct Batch {
    /// Per row: its line in the joints file, t, and (for `--desired`) the desired pose.
    rows: Vec<(u64, f64, Option<Pose>)>,
    /// Per row: q1..qn, then dq1..dqn and ddq1..ddqn where the file has them.
    values: Vec<f64>,
}

/// Rows per [`Batch`], and batches in flight: about 13 MiB at most whatever the file's length (4096 rows
/// a batch run 10% faster than 1024: fewer hand-overs between the threads, on two cores).
const BATCH_ROWS: usize = 4096;
const BATCHES: usize = 4;

/// The reading thread: parses the joints (and the desired poses) in step and sends them in
/// batches, then `Ok(None)` at the end, or the first error. Emptied batches come back for reuse.
fn read_ahead(
    mut joints: Joints,
    mut desired: Option<Desired>,
    tol: f64,
    width: usize,
    send: &std::sync::mpsc::SyncSender<Result<Option<Batch>>>,
    reuse: &std::sync::mpsc::Receiver<Batch>,
) {
    let fill = |batch: &mut Batch| -> Result<bool> {
        while batch.rows.len() < BATCH_ROWS {
            if !joints.rows.next_row()? {
                return Ok(false);
            }
            let t = joints.times.next(&joints.rows)?;
            let line = joints.rows.line();
            joints.read_into(&mut batch.values)?;
            let x = match desired.as_mut() {
                Some(d) => Some(d.next(&mut joints, t, tol)?),
                None => None,
            };
            batch.rows.push((line, t, x));
        }
        debug_assert_eq!(batch.values.len(), batch.rows.len() * width);
        Ok(true)
    };
    let clear = |batch: &mut Batch| {
        batch.rows.clear();
        batch.values.clear();
    };
    super::send_batches(fill, clear, send, reuse);
}

/// One pass over the input with its period: the samples, the flagged ones and the method's
/// name. A reading thread parses the rows ahead (the CSV and the
/// numbers: about 40% of the work) while this one estimates, conditions and writes them.
fn run_once(
    args: &FkArgs,
    robot: &std::sync::Arc<parakin::Robot>,
    period: Period,
    out: &mut TableOut<'_>,
) -> Result<(u64, u64, &'static str)> {
    let Inputs { joints, desired, layout, first, ts, tol, file } = Inputs::open(args, robot, period)?;
    let (start, estimator) = estimator(args, robot, first.rows[0], desired.is_some(), ts, &file)?;
    let (columns, rates) = pose_columns(args, layout);
    let line = out.header(&columns)?;
    let w = out.writer();

    let (send, batches) = std::sync::mpsc::sync_channel(BATCHES);
    let (give_back, reuse) = std::sync::mpsc::channel();
    let (to_format, estimates) = std::sync::mpsc::sync_channel::<Vec<Estimate>>(BATCHES);
    let (formatted_send, formatted) = std::sync::mpsc::channel::<Formatted>();
    // the written text buffers go back to the formatting thread: a batch's text is half a MiB,
    // and buffers made in one thread and freed in another grow the allocator's arenas
    let (written_send, written) = std::sync::mpsc::channel::<Vec<u8>>();
    let max_condition = args.max_condition;
    let width = layout.width();
    std::thread::scope(|scope| {
        scope.spawn(move || read_ahead(joints, desired, tol, width, &send, &reuse));
        scope.spawn(move || {
            format_rows(robot, max_condition, rates, line, &estimates, (&formatted_send, &written))
        });
        // dropped when this side stops, early or not: a thread blocked on a full channel then
        // sees it closed and ends, so the scope can join it
        let (batches, to_format) = (batches, to_format);
        let mut stepper =
            Stepper { args, estimator, start, ts, layout, k: 0, flagged: 0, t_prev: first.rows[0].1 };
        let mut writing = Writing {
            formatted,
            buffers_back: written_send,
            w,
            labelled: 0,
            spare: Vec::new(),
            in_flight: 0,
        };
        let mut next = Some(first);
        while let Some(batch) = next.take() {
            let mut out = writing.spare.pop().unwrap_or_default();
            out.clear();
            stepper.estimate(&batch, &mut out)?;
            let _ = give_back.send(batch);
            if to_format.send(out).is_err() {
                break; // the formatting thread stopped: its error comes with the results
            }
            writing.in_flight += 1;
            writing.keep_up()?;
            next = batches.recv().expect("the reading thread ends with a message")?;
        }
        drop(to_format);
        writing.finish()?;
        Ok((stepper.k, stepper.flagged + writing.labelled, stepper.estimator.name()))
    })
}

/// What a row of values in a [`Batch`] holds: q1..qn, then dq1..dqn and ddq1..ddqn where read.
#[derive(Debug, Clone, Copy)]
struct Layout {
    n: usize,
    has_dq: bool,
    has_ddq: bool,
}

impl Layout {
    /// Values per row.
    fn width(self) -> usize {
        self.n * (1 + usize::from(self.has_dq) + usize::from(self.has_ddq))
    }

    /// The sample of a row's values `v`, with its desired pose and the samples missed before it.
    fn sample(self, v: &[f64], desired: Option<Pose>, missed: u32) -> Sample<'_> {
        let n = self.n;
        Sample {
            q: &v[..n],
            dq: self.has_dq.then(|| &v[n..2 * n]),
            ddq: self.has_ddq.then(|| &v[2 * n..3 * n]),
            desired,
            missed,
        }
    }
}

/// The inputs opened and their first row read (its time and desired pose start the estimator):
/// the files for the reading thread, and that row as the first batch, ahead of the thread's.
struct Inputs {
    joints: Joints,
    desired: Option<Desired>,
    layout: Layout,
    first: Batch,
    /// The sampling period where it is known, and the tolerance of the sample times \[s\].
    ts: Option<f64>,
    tol: f64,
    /// The joints file's name in messages.
    file: String,
}

impl Inputs {
    fn open(args: &FkArgs, robot: &parakin::Robot, period: Period) -> Result<Self> {
        let n = robot.n_legs();
        let mut joints = Joints::open(&args.input, robot)?;
        // the drive accelerations serve Newton's eq. (21) alone: the other methods do not read them
        // (a third of a joints file's numbers)
        if !args.method.has_rates() {
            joints.ddq = None;
        }
        let mut desired = args.desired.as_ref().map(|p| Desired::open(p)).transpose()?;
        let layout = Layout { n, has_dq: joints.dq.is_some(), has_ddq: joints.ddq.is_some() };
        let mut first = Batch::default();
        joints.rows.next_row()?;
        let t0 = joints.times.next(&joints.rows)?;
        joints.read_into(&mut first.values)?;
        let ts = match period {
            Period::Known(ts) => Some(ts),
            Period::OneSample | Period::Irregular => None,
        };
        let file = joints.rows.file.clone();
        let tol = TIME_TOL * ts.unwrap_or(1.0);
        let d0 = match desired.as_mut() {
            Some(d) => Some(d.next(&mut joints, t0, tol)?),
            None => None,
        };
        first.rows.push((joints.rows.line(), t0, d0));
        Ok(Self { joints, desired, layout, first, ts, tol, file })
    }
}

/// The pose the estimator starts from and the estimator of `--method`, built with the command
/// line's options: the first row `(line, t, desired pose)` gives the feedforward estimator its
/// start; `has_desired`: `--desired` was given.
fn estimator(
    args: &FkArgs,
    robot: &std::sync::Arc<parakin::Robot>,
    (_, _, d0): (u64, f64, Option<Pose>),
    has_desired: bool,
    ts: Option<f64>,
    file: &str,
) -> Result<(Pose, Estimator)> {
    let start = start_pose(args, robot, d0)?;
    if args.method.needs_desired() && !has_desired {
        bail!("--method {} needs --desired trajectory.csv (eq. 26 uses the desired pose)", args.method);
    }
    let options = method_options(args, robot.n_legs(), ts, file)?;
    Ok((start, args.method.build(robot.clone(), &options)?))
}

/// The columns of the poses file, and whether it has the velocity and the acceleration (where
/// the method estimates them from the rates the joints file has).
fn pose_columns(args: &FkArgs, layout: Layout) -> (Vec<(String, Kind)>, (bool, bool)) {
    let mut header: Vec<String> = ["t", "x", "y", "psi"].map(String::from).to_vec();
    let write_v = args.method.has_rates() && layout.has_dq;
    let write_a = args.method.has_rates() && layout.has_ddq;
    if write_v {
        header.extend(["vx", "vy", "omega"].map(String::from));
    }
    if write_a {
        header.extend(["ax", "ay", "alpha"].map(String::from));
    }
    let mut columns = floats(&header);
    // `.npy`: the longest status is `unreachable:leg` with a two-digit leg, `gap:` with 10 digits
    columns.push(("status".into(), Kind::Text(20)));
    // An extra column (extra columns may follow the fixed ones: docs/formats.md#csv-files): the condition number of J1 at the estimate.
    columns.push(("condition".into(), Kind::F64));
    (columns, (write_v, write_a))
}

/// The estimator going through the rows, a batch at a time: the rows so far, the flagged ones,
/// and the last one's time (each step is checked against the sampling period).
struct Stepper<'a> {
    args: &'a FkArgs,
    estimator: Estimator,
    start: Pose,
    ts: Option<f64>,
    layout: Layout,
    k: u64,
    flagged: u64,
    t_prev: f64,
}

impl Stepper<'_> {
    /// The estimates of `batch`'s rows, into `out`.
    fn estimate(&mut self, batch: &Batch, out: &mut Vec<Estimate>) -> Result<()> {
        let width = self.layout.width();
        for (r, &(file_line, t, x_desired)) in batch.rows.iter().enumerate() {
            let missed = self.missed_before(file_line, t)?;
            let sample = self.layout.sample(&batch.values[r * width..(r + 1) * width], x_desired, missed);
            // An estimator's first row is its start pose; Newton's family solves it (README, `fk`).
            let e = &mut self.estimator;
            let status = if self.k == 0 { e.start(self.start, &sample) } else { e.step(&sample) };
            self.flagged += u64::from(status.flagged());
            let ok = status.is_ok();
            out.push(Estimate {
                t,
                x: e.pose(),
                v: e.velocity().filter(|_| ok),
                a: e.acceleration().filter(|_| ok),
                status,
                missed,
            });
            self.k += 1;
            self.t_prev = t;
        }
        Ok(())
    }

    /// The samples missing before the row at `t`, line `file_line` (0 without a period); a
    /// step that is not a whole number of periods is refused.
    fn missed_before(&self, file_line: u64, t: f64) -> Result<u32> {
        if self.k > 0
            && let Some(ts) = self.ts
        {
            // `period_of` checked the steps of the methods without a period before the
            // run; those that need one are checked here
            return match periods_in(t - self.t_prev, ts) {
                Some(m) => Ok(m - 1),
                None => Err(not_whole(self.args, file_line, t - self.t_prev, ts)),
            };
        }
        Ok(0)
    }
}

/// This side of the formatting thread: writes its formatted batches in order, keeping a few in
/// flight, and counts the samples their status column labels. The emptied estimates are kept
/// for reuse and the text buffers sent back.
struct Writing<'a> {
    formatted: std::sync::mpsc::Receiver<Formatted>,
    buffers_back: std::sync::mpsc::Sender<Vec<u8>>,
    w: &'a mut (dyn std::io::Write + Send),
    labelled: u64,
    spare: Vec<Vec<Estimate>>,
    /// Batches sent to be formatted and not yet written.
    in_flight: usize,
}

impl Writing<'_> {
    /// Writes the next formatted batch, waiting for it if `block`: false if none was there.
    fn write_next(&mut self, block: bool) -> Result<bool> {
        let got = if block { self.formatted.recv().ok() } else { self.formatted.try_recv().ok() };
        let Some((bytes, labelled, emptied)) = got else { return Ok(false) };
        self.w.write_all(&bytes)?;
        self.labelled += labelled;
        self.spare.push(emptied);
        // (a stopped formatting thread needs no buffer)
        let _ = self.buffers_back.send(bytes);
        Ok(true)
    }

    /// Writes what is formatted, waiting while more than [`BATCHES`] are in flight.
    fn keep_up(&mut self) -> Result<()> {
        while self.write_next(self.in_flight > BATCHES)? {
            self.in_flight -= 1;
            if self.in_flight <= BATCHES {
                break;
            }
        }
        Ok(())
    }

    /// Writes every batch still in flight.
    fn finish(&mut self) -> Result<()> {
        while self.in_flight > 0 && self.write_next(true)? {
            self.in_flight -= 1;
        }
        Ok(())
    }
}

/// One estimate, for the formatting thread.
#[derive(Debug, Clone, Copy)]
struct Estimate {
    t: f64,
    x: Pose,
    v: Option<Pose>,
    a: Option<Pose>,
    status: parakin::direct::Status,
    missed: u32,
}

/// A formatted batch: its text, the good samples its status column labels, and the emptied
/// estimates for reuse.
type Formatted = (Vec<u8>, u64, Vec<Estimate>);

/// The formatting thread: the conditioning at each estimate (how well the drives determine the
/// pose there) and the row's text, a batch at a time, back in order with the good samples that
/// its status column flags.
fn format_rows(
    robot: &parakin::Robot,
    max_condition: f64,
    (write_v, write_a): (bool, bool),
    mut line: CsvLine,
    estimates: &std::sync::mpsc::Receiver<Vec<Estimate>>,
    (formatted, written): (&std::sync::mpsc::Sender<Formatted>, &std::sync::mpsc::Receiver<Vec<u8>>),
) {
    let (mut poses, mut conditions) = (Vec::with_capacity(BATCH_ROWS), Vec::with_capacity(BATCH_ROWS));
    while let Ok(batch) = estimates.recv() {
        let mut bytes = written.try_recv().unwrap_or_else(|_| Vec::with_capacity(batch.len() * 128));
        bytes.clear();
        let mut labelled_count = 0;
        // the batch's conditions at once: two at a time, bit for bit `condition_number`'s
        poses.clear();
        poses.extend(batch.iter().map(|e| e.x));
        parakin::kinematics::condition_numbers(robot, &poses, &mut conditions);
        for (e, condition) in batch.iter().zip(&conditions) {
            // an estimate the method gave out of the robot's reach is `unreachable:legI`, not a
            // good estimate that is near-singular
            let leg = match condition {
                Err(parakin::Error::Kinematics(KinematicsError::Unreachable { leg, .. })) => Some(*leg),
                _ => None,
            };
            let condition = *condition.as_ref().unwrap_or(&f64::INFINITY);
            let label = SampleLabel::of(e.status, leg, condition, max_condition, e.missed);
            let out_of_reach = e.status.is_ok() && leg.is_some();
            line.num(e.t).num(e.x.x).num(e.x.y).num(e.x.z);
            for (on, rate) in [(write_v, e.v), (write_a, e.a)] {
                if on {
                    match rate {
                        Some(r) => r.iter().for_each(|c| _ = line.num(*c)),
                        None => _ = line.blank().blank().blank(),
                    }
                }
            }
            let labelled = label.relabels(e.status) && !out_of_reach;
            // writing into a Vec cannot fail
            line.with(|out| _ = std::io::Write::write_fmt(out, format_args!("{label}")));
            labelled_count += u64::from(out_of_reach || (!e.status.flagged() && labelled));
            if condition.is_finite() {
                line.num(condition);
            } else {
                line.text("inf");
            }
            // writing into a Vec cannot fail
            let _ = line.end(&mut bytes);
        }
        if formatted.send((bytes, labelled_count, batch)).is_err() {
            return;
        }
    }
}
