//! The `parakin` command's internals: argument definitions, one module per subcommand, and the
//! file formats of docs/formats.md#csv-files (CSV tables) with atomic writes. The binary in
//! `main.rs` only calls [`main`]; the one public module besides is [`bench`](mod@bench), whose fixtures the
//! criterion benchmarks share.

// `println!`, `print!` and `eprintln!` for the whole crate, declared before its
// modules so that they replace std's there: std's panic when the reader of a pipe has gone
// (`parakin robot show paper | true` exited 101 with a panic's message). Standard output whose
// reader has gone ends the command as a pipe's SIGPIPE would (exit 141, 128 + 13) — nothing is
// left to say, and the files are written (their writes are atomic) — and any other failure to
// write it is said on stderr with exit 3 (a file that cannot be written); standard error whose
// reader has gone is given up quietly, there being no one to tell.
macro_rules! println {
    () => { $crate::terminal::out(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::terminal::out(format_args!("{}\n", format_args!($($arg)*))) };
}
macro_rules! print {
    ($($arg:tt)*) => { $crate::terminal::out(format_args!($($arg)*)) };
}
macro_rules! eprintln {
    () => { $crate::terminal::err(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::terminal::err(format_args!("{}\n", format_args!($($arg)*))) };
}

pub mod bench;
pub(crate) mod terminal;
// The doc comments of `cli` are clap's help text, plain text with units in brackets.
#[allow(rustdoc::broken_intra_doc_links)]
pub(crate) mod cli;
pub(crate) mod cmd;
pub(crate) mod help;
pub(crate) mod output;

/// An error's chain of contexts joined into the one message the command prints: each cause after
/// a `: `, except a cause that its parent's message already ends with (the library's errors
/// print their source).
#[must_use]
pub(crate) fn error_message(e: &anyhow::Error) -> String {
    let mut msg = String::new();
    for cause in e.chain().map(ToString::to_string) {
        if msg.is_empty() {
            msg = cause;
        } else if !msg.ends_with(&cause) {
            msg = format!("{msg}: {cause}");
        }
    }
    msg
}

/// A library error in the command's words (its flags for the library's names), keeping the
/// library's kind for the exit code.
#[derive(Debug)]
pub(crate) struct Worded {
    /// The library's kind.
    pub kind: parakin::ErrorKind,
    /// The message, as the command says it.
    pub text: String,
}

impl std::fmt::Display for Worded {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

impl std::error::Error for Worded {}

/// The kind of the outermost library error in `e`'s chain, if there is one: a file that cannot
/// be read or written (an I/O error, the library's `WriteError`) is a file's.
fn kind_of(e: &anyhow::Error) -> Option<parakin::ErrorKind> {
    use parakin::files::{FileError, atomic::WriteError, table::TableError};
    e.chain().find_map(|c| {
        c.downcast_ref::<parakin::Error>()
            .map(parakin::Error::kind)
            .or_else(|| c.downcast_ref::<FileError>().map(FileError::kind))
            .or_else(|| c.downcast_ref::<Worded>().map(|w| w.kind))
            .or_else(|| {
                (c.is::<TableError>() || c.is::<WriteError>() || c.is::<std::io::Error>())
                    .then_some(parakin::ErrorKind::File)
            })
    })
}

/// The exit code of a failed command: the one map from the library's error kinds to the
/// command's codes (README.md's table of exit codes; `parakin --help`). 1 is what the command refused
/// itself (a flag's value, a combination of flags, an output it will not overwrite) and the
/// library's input and option errors; 2 is a usage error (clap's); 128 + a signal's number an interrupted or terminated run.
#[must_use]
pub fn exit_code(kind: Option<parakin::ErrorKind>) -> u8 {
    use parakin::ErrorKind as K;
    match kind {
        Some(K::File) => 3,
        Some(K::Robot) => 4,
        Some(K::Unreachable | K::Singular | K::Numerical) => 5,
        Some(K::Path | K::Gcode) => 6,
        Some(K::Simulation) => 7,
        Some(K::Calibration) => 8,
        _ => 1,
    }
}

/// The `parakin` command: parses the arguments, runs the subcommand, and prints an error as one
/// line (a G-code program's refusals one a line, `file:line: why`) with a non-zero exit.
#[must_use]
pub fn main() -> std::process::ExitCode {
    use clap::Parser as _;
    use cli::Cli;
    // An interrupted run (Ctrl-C, SIGTERM, SIGHUP) removes its temporary outputs and exits with
    // the shell's code for its signal, 128 + its number (130, 143, 129); the outputs it was
    // replacing are left as they were.
    on_signals();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // A value our own parser refused (--start, --origin, --gain, ...): its one line, as every
        // other error; clap's own errors (unknown flags, help, version) print as clap prints them.
        // A number's parser names no option ("invalid digit found in string"): the option and
        // the value are put before it.
        Err(e) if e.kind() == clap::error::ErrorKind::ValueValidation => {
            use clap::error::{ContextKind, ContextValue};
            let context = |kind| match e.get(kind) {
                Some(ContextValue::String(s)) => Some(s.clone()),
                _ => None,
            };
            let flag =
                context(ContextKind::InvalidArg).map(|a| a.split(' ').next().unwrap_or_default().to_string());
            match (std::error::Error::source(&e), flag) {
                (Some(why), Some(flag)) if !why.to_string().contains(&flag) => {
                    let value = context(ContextKind::InvalidValue).unwrap_or_default();
                    eprintln!("parakin: error: {flag} '{value}': {why}");
                }
                (Some(why), _) => eprintln!("parakin: error: {why}"),
                (None, _) => {
                    eprintln!("parakin: error: {}", e.to_string().lines().next().unwrap_or_default())
                }
            }
            return std::process::ExitCode::FAILURE;
        }
        Err(e) => e.exit(),
    };
    // `-` is not standard output here: every output is written whole, atomically, to a file (a
    // file named `-` was made)
    let args: Vec<String> = std::env::args().collect();
    let dash = args.windows(2).find_map(|w| {
        let flag = matches!(w[0].as_str(), "--output" | "--report") && w[1] == "-";
        flag.then(|| w[0].clone())
    });
    let joined = args
        .iter()
        .find(|a| matches!(a.as_str(), "--output=-" | "--report=-"))
        .map(|a| a[..a.len() - 2].to_string());
    if let Some(flag) = dash.or(joined) {
        eprintln!(
            "parakin: error: {flag} -: the outputs are files, written whole (no standard output): give a file name"
        );
        return std::process::ExitCode::FAILURE;
    }
    match cmd::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of contexts joined, never a backtrace or a panic.
            // A G-code program's refusals are listed one a line (`file:line: why`).
            for line in error_message(&e).lines() {
                eprintln!("parakin: error: {line}");
            }
            std::process::ExitCode::from(exit_code(kind_of(&e)))
        }
    }
}

use anyhow::Result;
use parakin::Robot;

/// Loads `--robot`: a built-in name (`paper`, ...) or a robot file path, with one-line errors that
/// name the file.
pub fn load_robot(spec: &str) -> Result<Robot> {
    Ok(parakin::files::load_robot(spec)?)
}

/// The signals that end a run (SIGINT, SIGTERM, SIGHUP) go to one thread, which removes the
/// run's temporary outputs and exits with 128 + the signal's number: they are blocked in every
/// thread (the mask is set before any thread starts, and threads inherit it) and taken by
/// `sigwait` there. Child processes start with the mask cleared (the standard library's spawn
/// resets it).
#[cfg(unix)]
#[allow(unsafe_code)]
fn on_signals() {
    // SAFETY: plain libc calls on a local signal set, before any other thread exists.
    unsafe {
        let mut set: libc::sigset_t = std::mem::zeroed();
        libc::sigemptyset(&mut set);
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            libc::sigaddset(&mut set, sig);
        }
        if libc::pthread_sigmask(libc::SIG_BLOCK, &set, std::ptr::null_mut()) != 0 {
            return;
        }
        let set = set;
        std::thread::spawn(move || {
            let mut sig: libc::c_int = 0;
            // SAFETY: a valid signal set and an out-pointer.
            if libc::sigwait(&set, &mut sig) == 0 {
                parakin::files::atomic::remove_live_temporaries();
                let what = if sig == libc::SIGINT { "interrupted" } else { "terminated" };
                eprintln!("parakin: {what}: no output written");
                std::process::exit(128 + sig);
            }
        });
    }
}

#[cfg(not(unix))]
fn on_signals() {
    let _ = ctrlc::set_handler(|| {
        parakin::files::atomic::remove_live_temporaries();
        eprintln!("parakin: interrupted: no output written");
        std::process::exit(130);
    });
}
