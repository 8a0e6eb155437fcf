//! Progress on stderr for the commands that take more than a moment: a spinner naming the
//! current stage, then a bar over the frames with the time left. Drawn only when stderr is a
//! terminal; elsewhere (a log, a pipe, CI) nothing, so that the command's one summary line is
//! all it prints.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::Duration;

/// Whether progress is drawn at all: stderr is a terminal.
pub fn shown() -> bool {
    std::io::stderr().is_terminal()
}

/// A line on stderr that belongs with the progress (what was loaded, and how long it took):
/// printed on a terminal only.
pub fn note(line: &str) {
    if shown() {
        eprintln!("{line}");
    }
}

/// A spinner with the stage's name and its elapsed time; clear it with [`Stage::done`].
pub struct Stage(ProgressBar);

impl Stage {
    pub fn start(message: &str) -> Self {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_message(message.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Self(bar)
    }

    pub fn done(self) {
        self.0.finish_and_clear();
    }
}

/// A bar over `total` steps (`what`: "frames", "renders") with the time left.
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    let template = format!("{{msg}} {{bar:30}} {{pos}}/{{len}} {what}, {{eta}} left");
    bar.set_style(ProgressStyle::with_template(&template).unwrap_or_else(|_| ProgressStyle::default_bar()));
    bar
}
