//! The study's progress bar.

use ipm::study;

/// The study's progress as a bar on stderr (drawn only when stderr is a terminal).
pub struct Bar(indicatif::ProgressBar);

impl Bar {
    /// A bar, or a hidden one when `show` is false (`--quiet`).
    pub fn new(show: bool) -> Self {
        if !show {
            return Bar(indicatif::ProgressBar::hidden());
        }
        let bar = indicatif::ProgressBar::new(0);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} study [{bar:40}] {pos}/{len} runs ({eta} left)",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Bar(bar)
    }
}

impl study::Progress for Bar {
    fn start(&self, total: u64) {
        self.0.set_length(total);
    }
    fn advance(&self) {
        self.0.inc(1);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
