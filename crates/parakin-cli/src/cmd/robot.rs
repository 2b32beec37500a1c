//! `parakin robot show NAME|FILE`: prints the robot as a robot file (docs/formats.md#robot-file), every key written out;
//! `parakin robot export --format mjcf NAME|FILE`: prints it as a MuJoCo model (docs/python.md#mujoco).

use anyhow::Result;

/// Prints the robot file of a built-in robot or of a validated file.
pub fn show(spec: &str) -> Result<()> {
    let robot = crate::load_robot(spec)?;
    print!("# parakin robot file (docs/formats.md#robot-file); {} legs\n{}", robot.n_legs(), robot.to_toml());
    Ok(())
}

/// Prints the robot in another simulator's format.
pub fn export(spec: &str, format: crate::cli::ExportFormat) -> Result<()> {
    let robot = crate::load_robot(spec)?;
    match format {
        crate::cli::ExportFormat::Mjcf => print!("{}", parakin::files::mjcf::to_mjcf(&robot)?),
    }
    Ok(())
}
