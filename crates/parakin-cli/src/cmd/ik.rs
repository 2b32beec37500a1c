//! `parakin ik`: poses CSV -> joints CSV through q1 = f1(x) (eq. 22), q1' = J1 x' (eq. 23) and
//! q1'' = J1 x'' + J1' x'. Angles are unwrapped along the file (docs/formats.md#conventions).

use anyhow::{Context, Result, bail};
use parakin::Pose;
use parakin::kinematics::{jacobian_row, leg_ik, leg_rate};
use parakin::unwrap_near;

use super::{num, numbered};
use crate::cli::IkArgs;
use crate::output::{Table, write_csv};

fn triple(table: &Table, row: usize, names: [&str; 3]) -> Result<Pose> {
    Ok(Pose::new(table.finite(row, names[0])?, table.finite(row, names[1])?, table.finite(row, names[2])?))
}

/// Runs `parakin ik`.
pub fn run(args: &IkArgs) -> Result<()> {
    super::refuse_overwrite(&args.output, &[&args.input])?;
    let robot = crate::load_robot(&args.robot)?;
    let n = robot.n_legs();
    let table = Table::read(&args.input)?;
    let t = table.times()?;
    table.require(&["x", "y", "psi"].map(String::from), " (a poses file has t,x,y,psi)")?;
    let has_v = table.group(&["vx", "vy", "omega"].map(String::from))?;
    let has_a = table.group(&["ax", "ay", "alpha"].map(String::from))?;
    if has_a && !has_v {
        bail!("{}: has accelerations ax,ay,alpha but no velocities vx,vy,omega", table.file);
    }
    let mut header = vec!["t".to_string()];
    header.extend(numbered("q", n));
    if has_v {
        header.extend(numbered("dq", n));
    }
    if has_a {
        header.extend(numbered("ddq", n));
    }
    let mut rows = Vec::with_capacity(table.len());
    let mut last_q: Option<Vec<f64>> = None;
    for (row, &t_row) in t.iter().enumerate() {
        let at = || format!("{} line {} (t = {t_row})", table.file, table.line(row));
        let x = triple(&table, row, ["x", "y", "psi"])?;
        let v = if has_v { Some(triple(&table, row, ["vx", "vy", "omega"])?) } else { None };
        let a = if has_a { Some(triple(&table, row, ["ax", "ay", "alpha"])?) } else { None };
        let mut q = vec![0.0; n];
        let mut dq = vec![0.0; n];
        let mut ddq = vec![0.0; n];
        for (i, leg) in robot.legs().iter().enumerate() {
            let ik = leg_ik(&robot, i, &x).with_context(at)?;
            q[i] = match &last_q {
                Some(prev) => unwrap_near(ik.q, prev[i]),
                None => ik.q,
            };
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
        let mut out = vec![num(t_row)];
        out.extend(q.iter().map(|v| num(*v)));
        if has_v {
            out.extend(dq.iter().map(|v| num(*v)));
        }
        if has_a {
            out.extend(ddq.iter().map(|v| num(*v)));
        }
        rows.push(out);
        last_q = Some(q);
    }
    write_csv(&args.output, &header, &rows)
}
