//! Progress on stderr for long runs: an indicatif bar, drawn only when stderr is a
//! terminal and only once the work has taken about a second (short runs and piped
//! output show nothing).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How long work runs before its bar appears.
pub const DELAY: Duration = Duration::from_secs(1);

/// A progress bar over a known number of steps.
pub struct Progress {
    bar: indicatif::ProgressBar,
    live: bool,
    shown: AtomicBool,
    start: Instant,
}

impl Progress {
    /// A bar over `total` steps of `unit` (e.g. "points"), drawn when `enabled`,
    /// stderr is a terminal and the work outlasts [`DELAY`].
    pub fn new(total: u64, unit: &str, enabled: bool) -> Progress {
        use std::io::IsTerminal as _;
        let bar = indicatif::ProgressBar::with_draw_target(
            Some(total),
            indicatif::ProgressDrawTarget::hidden(),
        );
        let template = if total > 0 {
            format!("{{msg:>18}} [{{bar:40}}] {{pos}}/{{len}} {unit} ({{elapsed}}, {{eta}} left)")
        } else {
            format!("{{msg:>18}} {{pos}} {unit} ({{elapsed}})")
        };
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress {
            bar,
            live: enabled && std::io::stderr().is_terminal(),
            shown: AtomicBool::new(false),
            start: Instant::now(),
        }
    }

    /// Advances by `n` steps (from any thread).
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if self.live
            && !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() > DELAY
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
    }

    /// The label in front of the bar.
    pub fn set_message(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }

    /// Removes the bar.
    pub fn finish_and_clear(&self) {
        self.bar.finish_and_clear();
    }
}
