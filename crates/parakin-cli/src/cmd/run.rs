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
use parakin::Robot;
use parakin::simulation::{CalibrateEntry, PAPER_RT, PAPER_SIM};

use super::simulate::{Overrides, print_before_after, print_summary, run_scenario, run_scenario_with};
use crate::cli::RunArgs;

/// Runs `parakin run`.
pub fn run(args: &RunArgs) -> Result<()> {
    println!("parakin run: the paper's experiment (Böhm, Belda, Valášek §5) on the built-in `paper` robot");
    println!("  path: Fig. 7 (Archimedean spiral out of the centre, arc back; psi up to 0.25 rad and back)");
    let mut summaries = serde_json::Map::new();
    let mut printed = Vec::new();
    let mut calibrated = None;
    parakin::files::atomic::write_dir_atomic(&args.output, |dir| {
        for (tag, text, what) in [
            ("sim", PAPER_SIM, "simulation, Ts = 0.02 s, estimators on the ideal trajectory (Fig. 8)"),
            ("rt", PAPER_RT, "real-time setting, Ts = 0.002 s, PD control, miscalibrated plant (Figs. 9-10)"),
        ] {
            let (summary, _) = run_scenario(text, tag, Path::new("."), &dir.join(tag))?;
            summaries.insert(tag.to_string(), serde_json::to_value(&summary)?);
            printed.push((tag, what, summary));
        }
        // Self-calibration: the real-time case once more, its model calibrated from logged drive
        // angles. The rt run's own log is tried first; its path turns the platform only 0.25 rad,
        // so the identification refuses it, and the plant is run along the suggested exciting
        // motion instead (the same controller and encoders), as a user would before production.
        let model = Robot::builtin("paper").expect("built in");
        let own = super::calibrate::try_log(&dir.join("rt/joints.csv"), &model);
        let entry = CalibrateEntry::default();
        let cal = super::calibrate::self_calibrate(
            PAPER_RT,
            "rt",
            Path::new("."),
            &dir.join("calibration"),
            &model,
            &entry,
        )?;
        let over = Overrides { model: Some(cal.robot_file.display().to_string()), ..Overrides::default() };
        let (after, scenario) =
            run_scenario_with(PAPER_RT, "rt-calibrated", Path::new("."), &dir.join("rt-calibrated"), over)?;
        summaries.insert("rt-calibrated".to_string(), serde_json::to_value(&after)?);
        let (frame, in_gauge) =
            super::calibrate::gauge_errors(&dir.join("rt-calibrated"), &after, &model, &scenario.plant)?;
        summaries.insert("calibration".to_string(), serde_json::to_value(&cal.identification.report)?);
        calibrated = Some((own, cal, after, frame, in_gauge));
        let json = serde_json::to_string_pretty(&serde_json::Value::Object(summaries.clone()))?;
        crate::output::write_atomic(&dir.join("summary.json"), |w| Ok(w.write_all(json.as_bytes())?))
    })?;
    for (tag, what, summary) in &printed {
        println!();
        println!("{what}");
        print_summary(tag, summary);
    }
    if let Some((own, cal, after, frame, in_gauge)) = &calibrated {
        println!();
        println!("the real-time case once more, the model self-calibrated from logged drive angles alone");
        match own {
            Ok(()) => println!("  (the rt run's own log identifies the geometry too)"),
            Err(e) => println!("  the rt run's own log cannot be used: {e}"),
        }
        println!(
            "  so the plant first follows the exciting motion of `parakin calibrate --suggest-path`, logged by its encoders"
        );
        super::calibrate::print_brief(cal);
        print_summary("rt-calibrated", after);
        if let Some((_, _, before)) = printed.iter().find(|(tag, _, _)| *tag == "rt") {
            print_before_after(before, after);
        }
        super::calibrate::print_gauge(frame, in_gauge);
    }
    println!();
    println!(
        "wrote {0}/sim, {0}/rt and {0}/rt-calibrated: trajectory.csv, true.csv, joints.csv, poses-*.csv, torques.csv, summary.json, the plots (*.svg) and report.html; {0}/calibration: the logged motion, calibrated.toml and report.json",
        args.output.display()
    );
    Ok(())
}
