//! File formats: CSV tables with located errors (docs/formats.md#csv-files) and atomic writes (no partial output).

pub mod plots;
pub mod progress;
pub mod report;
mod table;
mod write;

pub use table::Table;
pub use write::{write_atomic, write_csv, write_dir_atomic};
