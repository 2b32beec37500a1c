//! The command's writes to standard output and error, behind the crate's `println!` and
//! `eprintln!` (lib.rs): a reader that has gone is no panic.

use std::io::Write;

/// Writes `args` to standard output. A reader that has gone ends the command with 141, as the
/// shell reports a pipe's SIGPIPE; another failure is said on stderr, exit 3.
pub fn out(args: std::fmt::Arguments<'_>) {
    let mut stdout = std::io::stdout().lock();
    if let Err(e) = stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(141);
        }
        err(format_args!("parakin: error: cannot write to standard output: {e}\n"));
        std::process::exit(3);
    }
}

/// Writes `args` to standard error; a failure (its reader gone) is given up quietly.
pub fn err(args: std::fmt::Arguments<'_>) {
    let _ = std::io::stderr().lock().write_fmt(args);
}
