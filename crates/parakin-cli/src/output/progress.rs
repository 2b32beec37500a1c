//! Progress on stderr for long jobs, only when stderr is a terminal (never in a pipe or a log):
//! one line of at most 80 columns, the remaining time labelled.

use std::io::IsTerminal;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len` steps named `unit` ("periods", "rows"), labelled `what` (cut to 16 columns).
/// The bar redraws itself from its own thread ten times a second, so the job only counts.
#[must_use]
pub fn bar(what: &str, len: u64, unit: &str) -> Option<ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let p = ProgressBar::new(len);
        // 16 + 2 + 20 + 2 + 13 (6-digit counts) + 1 + unit + 11 + eta: within 80 columns
        let template = format!("{{msg:.16}} [{{bar:20}}] {{pos}}/{{len}} {unit}, ETA {{eta}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            p.set_style(style.progress_chars("=> "));
        }
        p.set_message(what.to_string());
        p.enable_steady_tick(Duration::from_millis(100));
        p
    })
}

/// A counter of `unit` ("samples") for a job whose length is not known in advance.
#[must_use]
pub fn counter(what: &str, unit: &str) -> Option<ProgressBar> {
    std::io::stderr().is_terminal().then(|| {
        let p = ProgressBar::new_spinner();
        let template = format!("{{spinner}} {{msg:.24}}: {{pos}} {unit} in {{elapsed}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            p.set_style(style);
        }
        p.set_message(what.to_string());
        p.enable_steady_tick(Duration::from_millis(100));
        p
    })
}
