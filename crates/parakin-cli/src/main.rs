//! `parakin`: the command line (README.md).

use clap::Parser;
use parakin_cli::cli::Cli;

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    match parakin_cli::cmd::dispatch(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line: the chain of contexts joined, never a backtrace or a panic.
            // A G-code program's refusals are listed one a line (`file:line: why`).
            let msg = e.chain().map(|c| c.to_string()).collect::<Vec<_>>().join(": ");
            for line in msg.lines() {
                eprintln!("parakin: error: {line}");
            }
            std::process::ExitCode::FAILURE
        }
    }
}
