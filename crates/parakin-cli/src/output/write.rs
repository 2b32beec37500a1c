//! Atomic output: every file is written under a temporary name beside it and renamed on success, so
//! an error leaves no partial file and an existing output is not destroyed by a failing run.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

fn temp_name(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.parakin-tmp-{}", std::process::id()))
}

/// Writes `path` through `fill`, atomically.
pub fn write_atomic(path: &Path, fill: impl FnOnce(&mut dyn Write) -> Result<()>) -> Result<()> {
    write_atomic_file(path, |w| fill(w))
}

/// [`write_atomic`] with the buffered file itself (which can seek: a header patched at the end).
pub fn write_atomic_file(path: &Path, fill: impl FnOnce(&mut BufWriter<File>) -> Result<()>) -> Result<()> {
    let mut file = AtomicFile::create(path)?;
    fill(file.writer())?;
    file.finish()
}

/// A file written under a temporary name beside `path` and renamed to it by
/// [`AtomicFile::finish`]; dropped unfinished (an error on the way), the temporary file is
/// removed. [`write_atomic`] is one in a closure; a simulation keeps several open as it runs.
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    w: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file (a folder at `path` is refused: it would be renamed over).
    pub fn create(path: &Path) -> Result<Self> {
        if path.is_dir() {
            anyhow::bail!("cannot write {}: it is a directory (give a file name)", path.display());
        }
        let tmp = temp_name(path);
        let file = File::create(&tmp).with_context(|| format!("cannot create {}", path.display()))?;
        Ok(Self { path: path.to_path_buf(), tmp, w: Some(BufWriter::new(file)) })
    }

    /// Where the contents go.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.w.as_mut().expect("open until finished")
    }

    /// Flushes, syncs and renames the file into place.
    pub fn finish(mut self) -> Result<()> {
        let mut w = self.w.take().expect("finished once");
        let done = (|| {
            w.flush().with_context(|| format!("cannot write {}", self.path.display()))?;
            w.into_inner().map_err(|e| e.into_error())?.sync_all().ok();
            std::fs::rename(&self.tmp, &self.path)
                .with_context(|| format!("cannot write {}", self.path.display()))
        })();
        if done.is_err() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        done
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.w.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes a whole output folder atomically: `fill` writes into a fresh temporary folder beside
/// `out`, which then replaces `out`, so a failing run leaves no half-written folder and an existing
/// output survives it. An existing `out` is replaced only when it is empty or an earlier parakin
/// output (it holds `summary.json`); any other existing folder is written into file by file
/// (each file still atomic) and nothing in it is removed.
pub fn write_dir_atomic(out: &Path, fill: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let replaceable = !out.exists()
        || out.join("summary.json").exists()
        || std::fs::read_dir(out).map(|mut d| d.next().is_none()).unwrap_or(false);
    if !replaceable {
        return fill(out);
    }
    let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).with_context(|| format!("cannot create {}", parent.display()))?;
    let tmp = parent.join(format!(".{name}.parakin-tmp-{}", std::process::id()));
    let old = parent.join(format!(".{name}.parakin-old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
    if let Err(e) = fill(&tmp) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::rename(out, &old).with_context(|| format!("cannot replace {}", out.display()))?;
    }
    if let Err(e) = std::fs::rename(&tmp, out) {
        let _ = std::fs::rename(&old, out);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", out.display()));
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}
