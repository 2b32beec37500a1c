//! The library's file formats, in one room above the mathematics (it may use every layer: a
//! format writes what the model, the kinematics and the planner compute), behind the default-on
//! feature `files`, so that a `no_std` or embedded user keeps a small core.
//!
//! Now here: [`mjcf`], the robot as a MuJoCo model (it needs the inverse kinematics for its home
//! keyframe, which is why it is not in `model`); [`table`], the CSV tables read row by row. The robot, path and scenario files are still
//! read by `Robot::from_toml_str`, `trajectory::PathSpec::from_toml_str` and
//! `simulation::ScenarioFile::from_toml_str`; the readers that take a file name (and the tables'
//! writers) are the front ends' own for now and move here next (ARCHITECTURE.md, "Where things
//! are going").

pub mod mjcf;
pub mod table;
