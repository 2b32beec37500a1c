//! `parakin robot show NAME|FILE`: prints the robot as a robot file (docs/formats.md#robot-file), every key written out.

use anyhow::Result;

/// Prints the robot file of a built-in robot or of a validated file.
pub fn show(spec: &str) -> Result<()> {
    let robot = crate::load_robot(spec)?;
    print!("# parakin robot file (docs/formats.md#robot-file); {} legs\n{}", robot.n_legs(), robot.to_toml());
    Ok(())
}
