//! Progress bars for the experiments: indicatif bars on standard error, or
//! nothing when standard error is not a terminal or the output is JSON.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// Whether to draw progress bars at all.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub visible: bool,
}

impl Progress {
    /// Visible only on a terminal, and never with machine-readable output.
    pub fn new(json: bool) -> Progress {
        Progress {
            visible: !json && std::io::stderr().is_terminal(),
        }
    }

    pub fn hidden() -> Progress {
        Progress { visible: false }
    }

    /// A bar of `len` steps labelled `what`.
    pub fn bar(&self, len: u64, what: &str) -> ProgressBar {
        if !self.visible {
            return ProgressBar::hidden();
        }
        let bar = ProgressBar::new(len);
        if let Ok(style) =
            ProgressStyle::with_template("{msg:>28} [{bar:30}] {pos}/{len} ({elapsed}, eta {eta})")
        {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_message(what.to_owned());
        bar
    }
}
