//! Progress on stderr for long jobs. On a terminal: one line of at most 80 columns, the remaining
//! time labelled. In a pipe or a log: a job still running after [`PIPED_AFTER`] says so in one
//! line, and when it ends, how long it took (a short job says nothing: its one line of output,
//! or of error, stays the only one).

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};
use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::Instant;

/// How long a job runs in a pipe before it says so (`PARAKIN_PIPED_AFTER_MS` sets another, for
/// the tests).
pub const PIPED_AFTER: Duration = Duration::from_secs(2);

fn piped_after() -> Duration {
    std::env::var("PARAKIN_PIPED_AFTER_MS")
        .ok()
        .and_then(|v| v.parse().ok())
        .map_or(PIPED_AFTER, Duration::from_millis)
}

/// A job's progress: the bar on a terminal, else the piped job's start and end lines.
#[derive(Debug)]
pub struct Progress {
    bar: Option<ProgressBar>,
    /// 0 running and silent, 1 the start line said, 2 finished
    piped: Arc<AtomicU8>,
    started: Instant,
    what: String,
}

impl Progress {
    fn new(bar: Option<ProgressBar>, what: &str, unit: &str, len: Option<u64>) -> Self {
        let piped = Arc::new(AtomicU8::new(0));
        if bar.is_none() {
            let (flag, what, unit) = (piped.clone(), what.to_string(), unit.to_string());
            let after = piped_after();
            std::thread::spawn(move || {
                std::thread::sleep(after);
                if flag.compare_exchange(0, 1, Ordering::AcqRel, Ordering::Acquire).is_ok() {
                    let of = len.map_or_else(String::new, |n| format!(" ({n} {unit})"));
                    eprintln!("parakin: {what}: running{of}, started {:.1} s ago", after.as_secs_f64());
                }
            });
        }
        Self { bar, piped, started: Instant::now(), what: what.to_string() }
    }

    /// The steps done so far.
    pub fn set_position(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.set_position(n);
        }
    }

    /// One more step done.
    pub fn inc(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }

    /// The job ended: the bar cleared, or in a pipe, where the start line was said, the end line.
    pub fn finish(self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
        if self.piped.swap(2, Ordering::AcqRel) == 1 {
            eprintln!("parakin: {}: done in {:.1} s", self.what, self.started.elapsed().as_secs_f64());
        }
    }
}

/// A bar over `len` steps named `unit` ("periods", "rows"), labelled `what` (cut to 16 columns).
/// The bar redraws itself from its own thread ten times a second, so the job only counts.
#[must_use]
pub fn bar(what: &str, len: u64, unit: &str) -> Progress {
    let bar = std::io::stderr().is_terminal().then(|| {
        let p = ProgressBar::new(len);
        // 16 + 2 + 20 + 2 + 13 (6-digit counts) + 1 + unit + 11 + eta: within 80 columns
        // (`{msg:16!}`: 16 columns, cut; `{msg:.16}` was the colour 16, black on a dark terminal)
        let template = format!("{{msg:16!}} [{{bar:20}}] {{pos}}/{{len}} {unit}, ETA {{eta}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            p.set_style(style.progress_chars("=> "));
        }
        p.set_message(what.to_string());
        p.enable_steady_tick(Duration::from_millis(100));
        p
    });
    Progress::new(bar, what, unit, Some(len))
}

/// A counter of `unit` ("samples") for a job whose length is not known in advance.
#[must_use]
pub fn counter(what: &str, unit: &str) -> Progress {
    let bar = std::io::stderr().is_terminal().then(|| {
        let p = ProgressBar::new_spinner();
        let template = format!("{{spinner}} {{msg:24!}}: {{pos}} {unit} in {{elapsed}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            p.set_style(style);
        }
        p.set_message(what.to_string());
        p.enable_steady_tick(Duration::from_millis(100));
        p
    });
    Progress::new(bar, what, unit, None)
}

/// The templates' message fields: a width with `!` (cut to it), never a bare `.N`, which
/// indicatif reads as a colour.
#[cfg(test)]
mod tests {
    #[test]
    fn the_message_is_cut_not_coloured() {
        let src = include_str!("progress.rs");
        let src = src.split("#[cfg(test)]").next().unwrap_or_default();
        let code: String =
            src.lines().filter(|l| !l.trim_start().starts_with("//")).collect::<Vec<_>>().join("\n");
        assert!(!code.contains("{{msg:."), "a message field with a colour");
        assert!(code.contains("{{msg:16!}}") && code.contains("{{msg:24!}}"));
    }
}
