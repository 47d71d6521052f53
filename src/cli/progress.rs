//! A progress bar over simulated time, drawn on stderr only when stderr is a terminal and only once a
//! run has lasted long enough to be worth one; otherwise it costs a clock read every few hundred steps.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Runs shorter than this never show a bar.
const SHOW_AFTER: Duration = Duration::from_millis(400);

/// Progress of one run from `t0` to `t_end`.
pub struct Progress {
    bar: Option<ProgressBar>,
    t0: f64,
    start: Instant,
}

impl Progress {
    /// A bar labelled `message` for a run over `[t0, t_end]` (hidden when stderr is not a terminal).
    pub fn new(message: &str, t0: f64, t_end: f64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let ms = ((t_end - t0) * 1e3).max(1.0) as u64;
            let bar = ProgressBar::with_draw_target(Some(ms), ProgressDrawTarget::hidden());
            let style = ProgressStyle::with_template("{msg} [{wide_bar}] {percent:>3}% ({elapsed}, about {eta} left)")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> ");
            bar.set_style(style);
            bar.set_message(message.to_string());
            bar
        });
        Self { bar, t0, start: Instant::now() }
    }

    /// Reports that the run has reached time `t`.
    pub fn update(&self, t: f64) {
        let Some(bar) = &self.bar else { return };
        if bar.is_hidden() {
            if self.start.elapsed() < SHOW_AFTER {
                return;
            }
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        bar.set_position(((t - self.t0) * 1e3).max(0.0) as u64);
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}
