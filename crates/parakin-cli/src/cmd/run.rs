//! `parakin run`: the main job.
//!
//! The full job — the paper's Fig. 7 path planned with the time law, the closed-loop simulation
//! with a miscalibrated plant, and the report — needs the trajectory planner and the dynamics
//! (issues 4 and 5), which do not exist yet, and this command says so. Until then it runs the part
//! that does exist: the paper's three direct-kinematics methods (Newton, feedforward, feedback with
//! K = 10) on the `paper` robot at the paper's two sampling periods (0.02 s and 0.002 s), on the
//! built-in smooth test motion (a 0.08 m circle at 0.16 m/s with a sine trend of psi), written to
//! the output folder, with a table of their errors against the true pose.

use std::path::Path;

use anyhow::{Context, Result};
use parakin::Robot;
use parakin::direct::{
    DirectKinematics, Feedback, FeedbackOptions, Feedforward, FeedforwardOptions, Gain, Newton,
    NewtonOptions, Sample,
};
use parakin::kinematics::inverse_kinematics;
use parakin::model::samples::circle_motion;

use super::{num, numbered};
use crate::cli::RunArgs;
use crate::output::write_csv;

/// Runs `parakin run`.
pub fn run(args: &RunArgs) -> Result<()> {
    eprintln!(
        "parakin run: the full main job (Fig. 7 path, closed-loop simulation, report) arrives with the \
         trajectory and dynamics issues; running the direct-kinematics part on a built-in test motion."
    );
    let robot = Robot::builtin("paper").expect("built in");
    std::fs::create_dir_all(&args.output)
        .with_context(|| format!("cannot create {}", args.output.display()))?;
    let duration: f64 = 6.0;
    println!(
        "{:<12} {:>8} {:>14} {:>14} {:>8}",
        "method", "Ts [s]", "max |e_xy| [m]", "max |e_psi|", "flagged"
    );
    for ts in [0.02, 0.002] {
        let steps = (duration / ts).round() as usize;
        let truth: Vec<_> = (0..=steps).map(|k| circle_motion(&robot, 0.08, 2.0, k as f64 * ts)).collect();
        let q: Vec<Vec<f64>> = truth
            .iter()
            .map(|(x, _, _)| inverse_kinematics(&robot, x).map(|ik| ik.q1()))
            .collect::<Result<_, _>>()?;
        let tag = if ts == 0.02 { "sim" } else { "rt" };
        write_trajectory(&args.output.join(format!("trajectory-{tag}.csv")), ts, &truth)?;
        let mut header = vec!["t".to_string()];
        header.extend(numbered("q", robot.n_legs()));
        let rows: Vec<Vec<String>> = q
            .iter()
            .enumerate()
            .map(|(k, qk)| std::iter::once(num(k as f64 * ts)).chain(qk.iter().map(|v| num(*v))).collect())
            .collect();
        write_csv(&args.output.join(format!("joints-{tag}.csv")), &header, &rows)?;
        let mut newton = Newton::new(&robot, NewtonOptions::default());
        let mut ff = Feedforward::new(&robot, FeedforwardOptions { ts, ..Default::default() })?;
        let mut fb =
            Feedback::new(&robot, FeedbackOptions { ts, gain: Gain::Uniform(10.0), ..Default::default() })?;
        for est in [&mut newton as &mut dyn DirectKinematics, &mut ff, &mut fb] {
            est.reset(truth[0].0, &q[0]);
            let mut out =
                vec![vec![num(0.0), num(truth[0].0.x), num(truth[0].0.y), num(truth[0].0.z), "ok".into()]];
            let (mut exy, mut epsi, mut flagged): (f64, f64, usize) = (0.0, 0.0, 0);
            for k in 1..=steps {
                let status = est.step(&Sample { q: &q[k], dq: None, ddq: None, desired: Some(truth[k].0) });
                flagged += usize::from(!status.is_ok());
                let x = est.pose();
                exy = exy.max((x.xy() - truth[k].0.xy()).norm());
                epsi = epsi.max((x.z - truth[k].0.z).abs());
                out.push(vec![num(k as f64 * ts), num(x.x), num(x.y), num(x.z), status.to_string()]);
            }
            let header = ["t", "x", "y", "psi", "status"].map(String::from);
            write_csv(&args.output.join(format!("poses-{}-{tag}.csv", est.name())), &header, &out)?;
            println!("{:<12} {:>8} {:>14.3e} {:>14.3e} {:>8}", est.name(), ts, exy, epsi, flagged);
        }
    }
    println!("wrote {}", args.output.display());
    Ok(())
}

fn write_trajectory(
    path: &Path,
    ts: f64,
    truth: &[(parakin::Pose, parakin::Pose, parakin::Pose)],
) -> Result<()> {
    let header = ["t", "x", "y", "psi", "vx", "vy", "omega", "ax", "ay", "alpha"].map(String::from);
    let rows: Vec<Vec<String>> = truth
        .iter()
        .enumerate()
        .map(|(k, (x, v, a))| {
            std::iter::once(num(k as f64 * ts))
                .chain(x.iter().chain(v.iter()).chain(a.iter()).map(|c| num(*c)))
                .collect()
        })
        .collect();
    write_csv(path, &header, &rows)
}
