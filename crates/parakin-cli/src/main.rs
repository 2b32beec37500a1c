//! `parakin`: the command line (README.md).

fn main() -> std::process::ExitCode {
    parakin_cli::main()
}
