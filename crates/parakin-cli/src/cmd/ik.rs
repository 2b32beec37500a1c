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
use crate::output::stream::{Column, CsvRows, Times, floats, write_table};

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
    let mut rows = CsvRows::open(&args.input)?;
    let mut times = Times::of(&rows)?;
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
    let (mut q, mut dq, mut ddq) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    write_table(&args.output, |out| {
        let mut line = out.header(&floats(&header))?;
        let w = out.writer();
        let mut first = true;
        while rows.next_row()? {
            let t = times.next(&rows)?;
            let at = || format!("{} line {} (t = {t})", rows.file, rows.line());
            let x = triple(&rows, &x_cols)?;
            let v = if has_v { Some(triple(&rows, &v_cols)?) } else { None };
            let a = if has_a { Some(triple(&rows, &a_cols)?) } else { None };
            for (i, leg) in robot.legs().iter().enumerate() {
                let ik = leg_ik(&robot, i, &x).with_context(at)?;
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
            line.num(t);
            // the encoder readings: q + the robot file's encoder_offset (zero without one)
            q.iter().zip(robot.legs()).for_each(|(v, l)| _ = line.num(*v + l.encoder_offset));
            if has_v {
                dq.iter().for_each(|v| _ = line.num(*v));
            }
            if has_a {
                ddq.iter().for_each(|v| _ = line.num(*v));
            }
            line.end(w)?;
        }
        Ok(rows.rows())
    })
}
