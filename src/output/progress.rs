//! Progress bars for long work, on stderr; hidden with --quiet or off a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar over `total` samples (None: unknown, e.g. samples = "auto").
    pub fn new(total: Option<u64>, what: &str, quiet: bool) -> Self {
        let bar = match total {
            Some(n) => ProgressBar::new(n),
            None => ProgressBar::no_length(),
        };
        if quiet {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        let template = if total.is_some() {
            "{msg} [{bar:40}] {human_pos}/{human_len} samples, {per_sec}, ETA {eta}"
        } else {
            "{msg} {human_pos} samples, {per_sec}, {elapsed}"
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_string());
        Progress { bar }
    }

    pub fn advance(&self, samples: u64) {
        self.bar.inc(samples);
    }

    /// A line above the bar (the bar is redrawn below it); without a bar, a
    /// step notice.
    pub fn println(&self, line: &str) {
        if self.bar.is_hidden() {
            super::notice::step(line);
        } else {
            self.bar.println(line);
        }
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
