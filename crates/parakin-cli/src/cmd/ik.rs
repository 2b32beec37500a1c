//! `parakin ik`: poses CSV -> joints CSV through q1 = f1(x) (eq. 22), q1' = J1 x' (eq. 23) and
//! q1'' = J1 x'' + J1' x'. Angles are unwrapped along the file (docs/formats.md#conventions), and
//! written as the encoders read them: q + the robot file's `encoder_offset`.
//! The file is read and written row by row: memory does not grow with its length.

use anyhow::{Context, Result, bail};
use parakin::Pose;
use parakin::kinematics::{jacobian_row, leg_ik, leg_rate};
use parakin::unwrap_near;

use super::numbered;
use crate::cli::IkArgs;
use crate::output::write_table;
use parakin::files::table::{Column, CsvRows, Times, floats};

fn triple(rows: &CsvRows, c: &[Column]) -> Result<Pose> {
    Ok(Pose::new(rows.finite(&c[0])?, rows.finite(&c[1])?, rows.finite(&c[2])?))
}

fn names(list: [&str; 3]) -> Vec<String> {
    list.map(String::from).to_vec()
}

/// Runs `parakin ik`.
pub fn run(args: &IkArgs) -> Result<()> {
    super::refuse_overwrite(&args.output, &[&args.input])?;
    let robot = crate::load_robot(&args.robot)?;
    let n = robot.n_legs();
    let rows = CsvRows::open(&args.input)?;
    let times = Times::of(&rows)?;
    rows.require(&names(["x", "y", "psi"]), " (a poses file has t,x,y,psi)")?;
    let has_v = rows.group(&names(["vx", "vy", "omega"]))?;
    let has_a = rows.group(&names(["ax", "ay", "alpha"]))?;
    if has_a && !has_v {
        bail!("{}: has accelerations ax,ay,alpha but no velocities vx,vy,omega", rows.file);
    }
    let x_cols = rows.columns(&names(["x", "y", "psi"]))?;
    let v_cols = if has_v { rows.columns(&names(["vx", "vy", "omega"]))? } else { Vec::new() };
    let a_cols = if has_a { rows.columns(&names(["ax", "ay", "alpha"]))? } else { Vec::new() };
    let mut header = vec!["t".to_string()];
    header.extend(numbered("q", n));
    if has_v {
        header.extend(numbered("dq", n));
    }
    if has_a {
        header.extend(numbered("ddq", n));
    }
    let width = n * (1 + usize::from(has_v) + usize::from(has_a));
    let columns = Columns { x: x_cols, v: has_v.then_some(v_cols), a: has_a.then_some(a_cols) };
    let offsets: Vec<f64> = robot.legs().iter().map(|l| l.encoder_offset).collect();
    write_table(&args.output, |out| {
        let mut line = out.header(&floats(&header))?;
        let w = out.writer();
        // a second thread reads the rows and solves them, a batch at a time (the CSV, the numbers
        // and the legs: half the work), while this one formats and writes them
        let (send, batches) = std::sync::mpsc::sync_channel::<Result<Option<Batch>>>(BATCHES);
        let (give_back, reuse) = std::sync::mpsc::channel::<Batch>();
        std::thread::scope(|scope| {
            let robot = &robot;
            scope.spawn(move || solve_ahead(robot, rows, times, &columns, width, &send, &reuse));
            // dropped when this side stops, early or not: the solving thread then ends
            let batches = batches;
            let mut count = 0u64;
            let next = || batches.recv().map_err(|_| anyhow::anyhow!("internal: the solving thread stopped"));
            while let Some(batch) = next()?? {
                for (r, t) in batch.t.iter().enumerate() {
                    let v = &batch.values[r * width..(r + 1) * width];
                    line.num(*t);
                    // the encoder readings: q + the robot file's encoder_offset (zero without one)
                    v[..n].iter().zip(&offsets).for_each(|(q, o)| _ = line.num(*q + o));
                    v[n..].iter().for_each(|v| _ = line.num(*v));
                    line.end(w)?;
                }
                count += batch.t.len() as u64;
                let _ = give_back.send(batch);
            }
            Ok(count)
        })
    })
}

/// The pose columns of a poses file: x, y, psi, and the velocity and acceleration groups where
/// it has them.
struct Columns {
    x: Vec<Column>,
    v: Option<Vec<Column>>,
    a: Option<Vec<Column>>,
}

/// Solved rows, in one message from the solving thread: each row's t, and its q1..qn (without
/// the encoder offsets), then dq1..dqn and ddq1..ddqn where the file has the pose's rates.
#[derive(Default)]
struct Batch {
    t: Vec<f64>,
    values: Vec<f64>,
}

/// Rows per [`Batch`], and batches in flight (a few MiB whatever the file's length).
const BATCH_ROWS: usize = 4096;
const BATCHES: usize = 4;

/// The solving thread: reads each row, solves its legs (eqs. 22, 23) and sends the rows in
/// batches, then `Ok(None)` at the end, or the first error (the file, line and t, and the leg).
fn solve_ahead(
    robot: &parakin::Robot,
    mut rows: CsvRows,
    mut times: Times,
    columns: &Columns,
    width: usize,
    send: &std::sync::mpsc::SyncSender<Result<Option<Batch>>>,
    reuse: &std::sync::mpsc::Receiver<Batch>,
) {
    let n = robot.n_legs();
    let (mut q, mut dq, mut ddq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut first = true;
    let fill = |batch: &mut Batch| -> Result<bool> {
        while batch.t.len() < BATCH_ROWS {
            if !rows.next_row()? {
                return Ok(false);
            }
            let t = times.next(&rows)?;
            let at = || format!("{} line {} (t = {t})", rows.file, rows.line());
            let x = triple(&rows, &columns.x)?;
            let v = columns.v.as_ref().map(|c| triple(&rows, c)).transpose()?;
            let a = columns.a.as_ref().map(|c| triple(&rows, c)).transpose()?;
            for (i, leg) in robot.legs().iter().enumerate() {
                let ik = leg_ik(robot, i, &x).with_context(at)?;
                // unwrapped against the previous row (the first row as it comes)
                q[i] = if first { ik.q } else { unwrap_near(ik.q, q[i]) };
                if let Some(v) = &v {
                    let row_j = jacobian_row(leg, i, &ik).with_context(at)?;
                    let (qd, row_dot) = leg_rate(leg, i, &ik, v).with_context(at)?;
                    dq[i] = qd;
                    if let Some(a) = &a {
                        // q1'' = J1 x'' + J1' x'
                        ddq[i] = row_j.dot(a) + row_dot.dot(v);
                    }
                }
            }
            first = false;
            batch.t.push(t);
            batch.values.extend_from_slice(&q);
            if v.is_some() {
                batch.values.extend_from_slice(&dq);
            }
            if a.is_some() {
                batch.values.extend_from_slice(&ddq);
            }
        }
        debug_assert_eq!(batch.values.len(), batch.t.len() * width);
        Ok(true)
    };
    let clear = |batch: &mut Batch| {
        batch.t.clear();
        batch.values.clear();
    };
    super::send_batches(fill, clear, send, reuse);
}
