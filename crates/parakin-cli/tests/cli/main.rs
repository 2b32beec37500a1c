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
mod plan;
mod plots;
mod robot;
mod simulate;
mod timing;
