//! End-to-end: the built binary on files in temporary folders (issues 2 and 3), including bad
//! files, which must give one clear line, a non-zero exit and no output file.
//!
//! One test binary (one link for all of them), a module per subcommand or theme; `common` and
//! `golden` hold what they share.

mod common;
mod golden;

mod calibrate;
mod docs;
mod errors;
mod files;
mod fk;
mod gcode;
mod ik;
mod linuxcnc;
mod plan;
mod plots;
mod robot;
mod simulate;
mod timing;

// The main job, `parakin run --output <folder>` (about 2.6 s), runs twice: once into the
// default folder (simulate::run_writes_the_papers_scenario_from_a_clean_folder, which checks that
// case), and once for the five tests that only read its outputs (`common::main_job`, a
// `OnceLock`): the golden files, the plots, the report in a browser, the SVG coordinates and the
// streamed ik/fk inputs.
