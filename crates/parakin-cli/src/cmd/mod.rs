//! One module per subcommand; [`dispatch`] runs the parsed command line.

pub mod calibrate;
pub mod fk;
pub mod ik;
pub mod linuxcnc;
pub mod plan;
pub mod robot;
pub mod rt;
pub mod run;
pub mod scenario;
pub mod simulate;
pub mod workspace;

use anyhow::Result;

use crate::cli::{Cli, Command, LinuxcncAction, RobotAction};

/// The producing end of a command's pipeline of batches: takes an emptied batch back from
/// `reuse` (or a new one), empties it with `clear`, has `fill` fill it (`Ok(false)` at the end of
/// the input) and sends it, until the end: then `Ok(None)`, or the first error. A closed channel
/// (the other side stopped, with an error of its own) ends it too.
pub(crate) fn send_batches<B: Default>(
    mut fill: impl FnMut(&mut B) -> Result<bool>,
    clear: impl Fn(&mut B),
    send: &std::sync::mpsc::SyncSender<Result<Option<B>>>,
    reuse: &std::sync::mpsc::Receiver<B>,
) {
    loop {
        let mut batch = reuse.try_recv().unwrap_or_default();
        clear(&mut batch);
        let more = fill(&mut batch);
        let last = !matches!(more, Ok(true));
        let message = more.map(|_| Some(batch));
        if send.send(message).is_err() || last {
            if last {
                let _ = send.send(Ok(None));
            }
            return;
        }
    }
}

/// Runs a parsed command line.
/// An estimator option's refusal in the command's words: each option by its flag
/// (`max_iterations` is `--max-iterations`).
pub(crate) fn option_error(e: parakin::direct::OptionError) -> anyhow::Error {
    let text = e.describe(|o| format!("--{}", o.key().replace('_', "-")));
    anyhow::Error::new(crate::Worded { kind: parakin::ErrorKind::Estimator, text })
}

pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Robot { action: RobotAction::Show { robot } } => robot::show(&robot),
        Command::Robot { action: RobotAction::Export { format, robot } } => robot::export(&robot, format),
        Command::Ik(args) => ik::run(&args),
        Command::Fk(args) => fk::run(&args),
        Command::Plan(args) => plan::run(&args),
        Command::Simulate(args) => scenario::run(&args),
        Command::Workspace(args) => workspace::run(&args),
        Command::Rt(args) => rt::run(&args),
        Command::Bench(args) => crate::bench::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Linuxcnc { action: LinuxcncAction::Install(args) } => linuxcnc::install(&args),
        Command::Linuxcnc { action: LinuxcncAction::Config(args) } => linuxcnc::config(&args),
        Command::Linuxcnc { action: LinuxcncAction::Run(args) } => linuxcnc::run(&args),
    }
}

/// Refuses an `output` that is one of the `inputs`: writing it would replace the input (the
/// output is renamed over it at the end, after a whole run of reading it).
pub fn refuse_overwrite(output: &std::path::Path, inputs: &[&std::path::Path]) -> Result<()> {
    let resolve = |p: &std::path::Path| -> Option<std::path::PathBuf> {
        if let Ok(c) = std::fs::canonicalize(p) {
            return Some(c);
        }
        let parent = p.parent().filter(|x| !x.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
        std::fs::canonicalize(parent).ok().map(|d| d.join(p.file_name().unwrap_or_default()))
    };
    let out = resolve(output);
    for input in inputs {
        if out.is_some() && resolve(input) == out {
            anyhow::bail!(
                "--output {} is also an input ({}): it would be replaced; write to another file",
                output.display(),
                input.display()
            );
        }
    }
    Ok(())
}

/// Column names `prefix1..prefixn`.
#[must_use]
pub fn numbered(prefix: &str, n: usize) -> Vec<String> {
    (1..=n).map(|i| format!("{prefix}{i}")).collect()
}
