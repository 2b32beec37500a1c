//! The `parakin` command's internals: argument definitions, one module per subcommand, and the
//! file formats of docs/formats.md#csv-files (CSV tables) with atomic writes. The binary in `main.rs` only parses the
//! arguments and prints the one-line error.

pub mod bench;
// The doc comments of `cli` are clap's help text, plain text with units in brackets.
#[allow(rustdoc::broken_intra_doc_links)]
pub mod cli;
pub mod cmd;
pub mod output;

use anyhow::{Context, Result, bail};
use parakin::Robot;

/// Loads `--robot`: a built-in name (`paper`, ...) or a robot file path, with one-line errors that
/// name the file.
pub fn load_robot(spec: &str) -> Result<Robot> {
    if let Some(robot) = Robot::builtin(spec) {
        return Ok(robot);
    }
    let path = std::path::Path::new(spec);
    if !path.exists() {
        bail!(
            "robot '{spec}' is neither a built-in robot ({}) nor an existing file",
            Robot::BUILTIN_NAMES.join(", ")
        );
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read robot file {spec}"))?;
    Robot::from_toml_str(&text).with_context(|| spec.to_string())
}
