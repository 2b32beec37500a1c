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

// A launch that repeats: the main job, `parakin run --output <folder>` (about 2.6 s), runs in six
// tests, each in a folder of its own: simulate::run_writes_the_papers_scenario_from_a_clean_folder
// (into the default folder), simulate::the_main_jobs_outputs_are_byte_for_byte_the_golden_ones,
// plots::plots_are_valid_and_carry_their_data, plots::report_works_in_a_browser,
// plots::svg_curves_have_sub_pixel_coordinates and
// files::streaming_ik_and_fk_write_what_the_whole_file_versions_wrote. The last five only read its
// outputs: one run shared through a `OnceLock` in `common` would save five launches (the tests
// were moved here as they were, not rewritten).
