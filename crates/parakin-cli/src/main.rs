//! `parakin`: the command line (README.md).

use clap::Parser;
use parakin_cli::cli::Cli;

fn main() -> std::process::ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // A value our own parser refused (--start, --origin, --gain, ...): its one line, as every
        // other error; clap's own errors (unknown flags, help, version) print as clap prints them.
        Err(e) if e.kind() == clap::error::ErrorKind::ValueValidation => {
            match std::error::Error::source(&e) {
                Some(why) => eprintln!("parakin: error: {why}"),
                None => eprintln!("parakin: error: {}", e.to_string().lines().next().unwrap_or_default()),
            }
            return std::process::ExitCode::FAILURE;
        }
        Err(e) => e.exit(),
    };
    match parakin_cli::cmd::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of contexts joined, never a backtrace or a panic.
            // A G-code program's refusals are listed one a line (`file:line: why`).
            // A cause that its parent's message already ends with (the library's errors print
            // their source) is not repeated.
            let mut msg = String::new();
            for cause in e.chain().map(|c| c.to_string()) {
                if msg.is_empty() {
                    msg = cause;
                } else if !msg.ends_with(&cause) {
                    msg = format!("{msg}: {cause}");
                }
            }
            for line in msg.lines() {
                eprintln!("parakin: error: {line}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
