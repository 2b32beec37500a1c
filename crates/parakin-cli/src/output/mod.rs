//! File formats: CSV read and written row by row with located errors (docs/formats.md#csv-files) and atomic writes (no partial output).

pub mod plots;
pub mod progress;
pub mod report;
pub mod stream;
mod write;

pub use write::{AtomicFile, remove_live_temporaries, write_atomic, write_dir_atomic};
