//! `parakin simulate`'s entry: a scenario run alone ([`simulate`](super::simulate)), or, with a
//! `[calibrate]` table, three rounds: the run with the nominal model, the calibration motion and
//! the identification ([`calibrate`](super::calibrate)), and the run with the calibrated model.
//! It sits above both, so that neither imports the other's command (calibrate runs its motion
//! through simulate's scenario runner; simulate knows nothing of calibration).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use parakin::simulation::ScenarioFile;

use super::simulate::{Overrides, print_before_after, print_summary, run_scenario, run_scenario_with};
use crate::cli::SimulateArgs;
use crate::output::write_dir_atomic;

/// Runs `parakin simulate`.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let text = std::fs::read_to_string(args.scenario())
        .with_context(|| format!("cannot read {}", args.scenario().display()))?;
    let base: PathBuf = args.scenario().parent().map(Path::to_path_buf).unwrap_or_default();
    let origin = args.scenario().display().to_string();
    if args.output.exists() && !args.output.is_dir() {
        bail!("{} exists and is not a folder", args.output.display());
    }
    let file = ScenarioFile::from_toml_str(&text).with_context(|| origin.clone())?;
    match &file.calibrate {
        Some(entry) => run_calibrated(&text, &origin, &base, entry, &args.output),
        None => super::simulate::run_text(&text, &origin, &base, &args.output),
    }
}

/// `simulate` of a scenario with `[calibrate]`: the run with the nominal model (`nominal/`), the
/// calibration run and the identification (`calibration/`), the run with the calibrated model
/// (`calibrated/`), and the errors before and after.
fn run_calibrated(
    text: &str,
    origin: &str,
    base: &Path,
    entry: &parakin::simulation::CalibrateEntry,
    out: &Path,
) -> Result<()> {
    let mut printed = None;
    write_dir_atomic(out, |dir| {
        let (before, scenario) = run_scenario(text, origin, base, &dir.join("nominal"))?;
        let cal = super::calibrate::self_calibrate(
            text,
            origin,
            base,
            &dir.join("calibration"),
            &scenario.model,
            entry,
        )?;
        let over = Overrides { model: Some(cal.robot_file.display().to_string()), ..Overrides::default() };
        let (after, _) =
            run_scenario_with(text, &format!("{origin} (calibrated)"), base, &dir.join("calibrated"), over)?;
        let (frame, in_gauge) = super::calibrate::gauge_errors(
            &dir.join("calibrated"),
            &after,
            &scenario.model,
            &scenario.plant,
        )?;
        printed = Some((before, cal, after, frame, in_gauge));
        Ok(())
    })?;
    let (before, cal, after, frame, in_gauge) = printed.expect("the runs finished");
    print_summary(&format!("{origin}, nominal model"), &before);
    super::calibrate::print_brief(&cal);
    print_summary(&format!("{origin}, calibrated model"), &after);
    print_before_after(&before, &after);
    super::calibrate::print_gauge(&frame, &in_gauge);
    println!(
        "wrote {0}/nominal, {0}/calibration (the logged motion, calibrated.toml, report.json) and {0}/calibrated",
        out.display()
    );
    Ok(())
}
