//! The library's file formats, in one room above the mathematics (it may use every layer: a
//! format writes what the model, the kinematics and the planner compute), behind the default-on
//! feature `files`, so that a `no_std` or embedded user keeps a small core.
//!
//! Here: the readers that take a file name ([`load_robot`], [`read_robot`], [`read_path`],
//! [`load_scenario`], each error a [`FileError`]), which the command line, the Python package and
//! the C interface share, so that a file reads the same way with the same messages from all;
//! [`table`], the CSV tables read row by row and the CSV and `.npy` tables written row by row;
//! [`atomic`], outputs written under a temporary name and put in place whole (no partial file, an
//! existing output kept when a run fails); [`mjcf`], the robot as a MuJoCo model (it needs the
//! inverse kinematics for its home keyframe, which is why it is not in `model`). The texts
//! themselves are parsed by `Robot::from_toml_str`, `trajectory::PathSpec::from_toml_str` and
//! `simulation::ScenarioFile::from_toml_str`.

pub mod atomic;
pub mod calibration;
pub mod mjcf;
mod read;
pub mod table;

pub use read::{
    FileError, Overrides, Placement, gcode_options, is_gcode, load_robot, load_scenario, looks_like_gcode,
    message, program_message, read_path, read_robot, resolve,
};
