//! Progress bars for long stages (hidden when quiet, when stderr is not a terminal, or for
//! stages that end within half a second).

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::Duration;

/// A bar that appears only after half a second.
#[derive(Debug)]
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    /// A bar labelled `what`; `quiet` hides it.
    pub fn new(what: &str, quiet: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        if !quiet {
            bar.set_style(
                ProgressStyle::with_template("{msg:>12} [{bar:40}] {percent:>3}% {elapsed}")
                    .expect("a valid template")
                    .progress_chars("=> "),
            );
            bar.set_message(what.to_string());
        }
        Self { bar: if quiet { ProgressBar::hidden() } else { bar } }
    }

    /// The library's progress callback.
    pub fn update(&self, done: usize, total: usize) {
        if self.bar.length() != Some(total as u64) {
            self.bar.set_length(total as u64);
        }
        self.bar.set_position(done as u64);
        if self.bar.is_hidden() && self.bar.elapsed() > Duration::from_millis(500) && !self.bar.is_finished()
        {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    /// Clears the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
