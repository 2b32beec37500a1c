//! Atomic output (the command's, and any program's that writes what parakin computes): every file is written under a temporary name beside it and renamed on success, so
//! an error leaves no partial file and an existing output is not destroyed by a failing run.
//!
//! The output path is resolved first ([`Target::of`]): a symbolic link is written through (the
//! file it points to is replaced, the link stays), and a path that is not a regular file (a FIFO,
//! `/dev/stdout`, `/dev/null`, a terminal) is written into, never replaced: the contents are made
//! in a temporary file in the system's temporary folder and copied into it on success, so a
//! reader still gets all or nothing.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Why an output could not be written: each with the file as named.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The output is a folder: it would be renamed over.
    #[error("cannot write {file}: it is a directory (give a file name)")]
    Directory {
        /// The output.
        file: String,
    },
    /// The temporary file or a folder cannot be made.
    #[error("cannot create {file}")]
    Create {
        /// What was to be made.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The contents cannot be written or put in place.
    #[error("cannot write {file}")]
    Write {
        /// The output.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// An existing output folder cannot be moved aside.
    #[error("cannot replace {file}")]
    Replace {
        /// The output.
        file: String,
        /// Why.
        #[source]
        source: std::io::Error,
    },
}

fn shown(p: &Path) -> String {
    p.display().to_string()
}

/// The temporary files and folders being written: what an interrupted run (Ctrl-C, SIGTERM,
/// SIGHUP) removes before it exits, so it leaves no hidden partial file beside the output.
static LIVE: std::sync::Mutex<Vec<PathBuf>> = std::sync::Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn register(tmp: &Path) {
    live().push(tmp.to_path_buf());
}

fn unregister(tmp: &Path) {
    live().retain(|p| p != tmp);
}

/// Removes every temporary file and folder still being written (the interrupt handler's work).
pub fn remove_live_temporaries() {
    for p in live().drain(..) {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(&p);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// What `path` points to when it is a symbolic link to something that exists.
fn link_target(path: &Path) -> Option<PathBuf> {
    std::fs::symlink_metadata(path)
        .is_ok_and(|m| m.file_type().is_symlink())
        .then(|| std::fs::canonicalize(path).ok())
        .flatten()
}

/// Where an output goes and how it is put there.
#[derive(Debug, Clone)]
pub struct Target {
    /// The file that receives the contents (a link's target; the path itself otherwise).
    pub path: PathBuf,
    /// Whether it is not a regular file (a FIFO, a device): copied into, not renamed over.
    pub special: bool,
    /// The temporary file the contents are made in.
    pub tmp: PathBuf,
}

impl Target {
    /// Resolves `path` (a folder is refused: it would be renamed over); `suffix` ends the
    /// temporary file's name (an image format is chosen by it).
    ///
    /// # Errors
    /// [`WriteError::Directory`] for a folder.
    pub fn of(path: &Path, suffix: &str) -> Result<Self, WriteError> {
        let pid = std::process::id();
        let name = |p: &Path| p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
        let (target, special) = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => return Err(WriteError::Directory { file: shown(path) }),
            Ok(m) if m.is_file() => (link_target(path).unwrap_or_else(|| path.to_path_buf()), false),
            Ok(_) => (path.to_path_buf(), true),
            // a dangling link: create the file it names
            Err(_) if is_link => match std::fs::read_link(path) {
                Ok(to) => (path.parent().map_or_else(|| to.clone(), |d| d.join(&to)), false),
                Err(_) => (path.to_path_buf(), false),
            },
            Err(_) => (path.to_path_buf(), false),
        };
        let tmp = if special {
            std::env::temp_dir().join(format!("parakin-tmp-{pid}-{}{suffix}", name(&target)))
        } else {
            target.with_file_name(format!(".{}.parakin-tmp-{pid}{suffix}", name(&target)))
        };
        register(&tmp);
        Ok(Self { path: target, special, tmp })
    }

    /// Puts the finished temporary file in place: renamed over a regular file, copied into a
    /// special one. The temporary file is gone afterwards, whatever happened; `shown` names the
    /// output in an error.
    ///
    /// # Errors
    /// [`WriteError::Write`] when it cannot be renamed or copied.
    pub fn commit(&self, output: &Path) -> Result<(), WriteError> {
        let done = if self.special {
            (|| -> std::io::Result<()> {
                let mut from = File::open(&self.tmp)?;
                let mut to = std::fs::OpenOptions::new().write(true).open(&self.path)?;
                std::io::copy(&mut from, &mut to)?;
                to.flush()
            })()
        } else {
            std::fs::rename(&self.tmp, &self.path)
        };
        let _ = std::fs::remove_file(&self.tmp);
        unregister(&self.tmp);
        done.map_err(|source| WriteError::Write { file: shown(output), source })
    }

    /// Removes the temporary file (an error on the way).
    pub fn discard(&self) {
        let _ = std::fs::remove_file(&self.tmp);
        unregister(&self.tmp);
    }
}

/// Writes `path` through `fill`, atomically; `fill`'s error (any type a [`WriteError`] converts
/// into) leaves no file.
///
/// # Errors
/// `fill`'s, or a [`WriteError`].
pub fn write_atomic<E: From<WriteError>>(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> Result<(), E>,
) -> Result<(), E> {
    write_atomic_file(path, |w| fill(w))
}

/// [`write_atomic`] with the buffered file itself (which can seek: a header patched at the end).
///
/// # Errors
/// `fill`'s, or a [`WriteError`].
pub fn write_atomic_file<E: From<WriteError>>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<(), E>,
) -> Result<(), E> {
    let mut file = AtomicFile::create(path)?;
    fill(file.writer())?;
    Ok(file.finish()?)
}

/// A file written under a temporary name beside `path` and renamed to it by
/// [`AtomicFile::finish`] (copied into it when it is a FIFO or a device, see [`Target`]); dropped
/// unfinished (an error on the way), the temporary file is removed. [`write_atomic`] is one in a
/// closure; a simulation keeps several open as it runs.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    target: Target,
    w: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Creates the temporary file (a folder at `path` is refused: it would be renamed over).
    ///
    /// # Errors
    /// [`WriteError::Directory`], or [`WriteError::Create`] when the temporary file cannot be made.
    pub fn create(path: &Path) -> Result<Self, WriteError> {
        let target = Target::of(path, "")?;
        let file = match File::create(&target.tmp) {
            Ok(file) => file,
            Err(e) => {
                target.discard();
                return Err(WriteError::Create { file: shown(path), source: e });
            }
        };
        Ok(Self { path: path.to_path_buf(), target, w: Some(BufWriter::new(file)) })
    }

    /// Where the contents go.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.w.as_mut().expect("open until finished")
    }

    /// Flushes, syncs and renames the file into place.
    ///
    /// # Errors
    /// [`WriteError::Write`] when the contents cannot be flushed or put in place.
    pub fn finish(mut self) -> Result<(), WriteError> {
        let mut w = self.w.take().expect("finished once");
        let flushed = (|| {
            w.flush()?;
            w.into_inner().map_err(std::io::IntoInnerError::into_error)?.sync_all().ok();
            Ok(())
        })()
        .map_err(|source| WriteError::Write { file: shown(&self.path), source });
        match flushed {
            Ok(()) => self.target.commit(&self.path),
            Err(e) => {
                self.target.discard();
                Err(e)
            }
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.w.take().is_some() {
            self.target.discard();
        }
    }
}

/// Writes a whole output folder atomically: `fill` writes into a fresh temporary folder beside
/// `out`, which then replaces `out`, so a failing run leaves no half-written folder and an existing
/// output survives it. An existing `out` is replaced only when it is empty or an earlier parakin
/// output (it holds `summary.json`); any other existing folder is written into file by file
/// (each file still atomic) and nothing in it is removed.
///
/// # Errors
/// `fill`'s, or a [`WriteError`].
pub fn write_dir_atomic<E: From<WriteError>>(
    out: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    // a link to a folder: replace the folder it points to, not the link
    let resolved = link_target(out);
    let out = resolved.as_deref().unwrap_or(out);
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
    std::fs::create_dir_all(&parent).map_err(|source| WriteError::Create { file: shown(&parent), source })?;
    let tmp = parent.join(format!(".{name}.parakin-tmp-{}", std::process::id()));
    let old = parent.join(format!(".{name}.parakin-old-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    // (the message names the folder asked for, not the temporary one beside it)
    std::fs::create_dir(&tmp).map_err(|source| WriteError::Create { file: shown(out), source })?;
    register(&tmp);
    let filled = fill(&tmp);
    unregister(&tmp);
    if let Err(e) = filled {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(e);
    }
    if out.exists() {
        std::fs::rename(out, &old).map_err(|source| WriteError::Replace { file: shown(out), source })?;
    }
    if let Err(e) = std::fs::rename(&tmp, out) {
        let _ = std::fs::rename(&old, out);
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(WriteError::Write { file: shown(out), source: e }.into());
    }
    let _ = std::fs::remove_dir_all(&old);
    Ok(())
}
