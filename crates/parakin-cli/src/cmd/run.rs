//! `parakin run`: the main job — the paper's scenario end to end, built in.
//!
//! Two cases, as in the paper's §5, each written to its own folder under `--output`:
//! - `sim/`: the simulation case of Fig. 8 — the Fig. 7 path (spiral and arc, sine trend of psi)
//!   planned at Ts = 0.02 s, the plant following it exactly, and the three estimators (Newton,
//!   feedforward, feedback with K = 10) run directly on its drive angles;
//! - `rt/`: the real-time case of Figs. 9–10 — Ts = 0.002 s, a proportional (PD) drive controller
//!   on a slightly miscalibrated plant with 2^16-count encoders, the same three estimators.
//!
//! The scenarios are [`parakin::simulation::PAPER_SIM`] and [`parakin::simulation::PAPER_RT`];
//! `parakin simulate` runs the same files.

use std::path::Path;

use anyhow::Result;
use parakin::simulation::{PAPER_RT, PAPER_SIM};

use super::simulate::{print_summary, run_scenario};
use crate::cli::RunArgs;

/// Runs `parakin run`.
pub fn run(args: &RunArgs) -> Result<()> {
    println!("parakin run: the paper's experiment (Böhm, Belda, Valášek §5) on the built-in `paper` robot");
    println!("  path: Fig. 7 (Archimedean spiral out of the centre, arc back; psi up to 0.25 rad and back)");
    let mut summaries = serde_json::Map::new();
    let mut printed = Vec::new();
    crate::output::write_dir_atomic(&args.output, |dir| {
        for (tag, text, what) in [
            ("sim", PAPER_SIM, "simulation, Ts = 0.02 s, estimators on the ideal trajectory (Fig. 8)"),
            ("rt", PAPER_RT, "real-time setting, Ts = 0.002 s, PD control, miscalibrated plant (Figs. 9-10)"),
        ] {
            let (summary, _, _) = run_scenario(text, tag, Path::new("."), &dir.join(tag))?;
            summaries.insert(tag.to_string(), serde_json::to_value(&summary)?);
            printed.push((tag, what, summary));
        }
        let json = serde_json::to_string_pretty(&serde_json::Value::Object(summaries.clone()))?;
        crate::output::write_atomic(&dir.join("summary.json"), |w| Ok(w.write_all(json.as_bytes())?))
    })?;
    for (tag, what, summary) in &printed {
        println!();
        println!("{what}");
        print_summary(tag, summary);
    }
    println!();
    println!(
        "wrote {}/sim and {}/rt: trajectory.csv, true.csv, joints.csv, poses-*.csv, torques.csv, summary.json, the plots (*.svg) and report.html",
        args.output.display(),
        args.output.display()
    );
    Ok(())
}
