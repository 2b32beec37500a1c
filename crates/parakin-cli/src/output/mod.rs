//! What people look at: plots, the HTML report and the progress line. The tables (CSV and
//! `.npy`, read and written row by row) and the atomic writes are the library's
//! (`parakin::files::table`, `parakin::files::atomic`).

pub mod plots;
pub mod progress;
pub mod report;

use std::path::Path;

pub use parakin::files::atomic::AtomicFile;
use parakin::files::table::TableOut;

/// [`parakin::files::atomic::write_atomic`] with the command's error type, so that a closure's `?`
/// needs no annotation.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn std::io::Write) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    parakin::files::atomic::write_atomic(path, fill)
}

/// [`parakin::files::atomic::write_dir_atomic`] with the command's error type.
pub fn write_dir_atomic(out: &Path, fill: impl FnOnce(&Path) -> anyhow::Result<()>) -> anyhow::Result<()> {
    parakin::files::atomic::write_dir_atomic(out, fill)
}

/// [`parakin::files::table::write_table`] with the command's error type.
pub fn write_table(
    path: &Path,
    fill: impl FnOnce(&mut TableOut<'_>) -> anyhow::Result<u64>,
) -> anyhow::Result<()> {
    parakin::files::table::write_table(path, fill)
}
