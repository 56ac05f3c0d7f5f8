//! Progress reporting and cooperative cancellation for long stages.
//!
//! A [`Progress`] is handed to a stage, which calls [`Progress::advance`] as it finishes
//! units of work (rows of an image) and stops with [`Error::Interrupted`] when
//! [`Progress::check`] sees the cancellation flag (set by the program's Ctrl-C handler).
//! Library callers that need neither use [`Progress::none`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

use crate::error::{Error, Result};

/// A progress bar (optional) and a cancellation flag (optional).
#[derive(Clone, Default)]
pub struct Progress {
    bar: Option<ProgressBar>,
    cancel: Option<Arc<AtomicBool>>,
}

impl Progress {
    /// No bar, never cancelled.
    pub fn none() -> Progress {
        Progress::default()
    }

    /// A progress reporter that only watches `cancel`.
    pub fn with_cancel(cancel: Arc<AtomicBool>) -> Progress {
        Progress {
            bar: None,
            cancel: Some(cancel),
        }
    }

    /// A copy of this reporter that draws a bar of `total` units named `stage` on stderr
    /// (when `show` is true and stderr is a terminal; indicatif hides it otherwise).
    pub fn stage(&self, stage: &str, total: u64, show: bool) -> Progress {
        let bar = show.then(|| {
            let bar = ProgressBar::new(total);
            let style = ProgressStyle::with_template(
                "{msg:>10} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> ");
            bar.set_style(style);
            bar.set_message(stage.to_string());
            bar
        });
        Progress {
            bar,
            cancel: self.cancel.clone(),
        }
    }

    /// Records `units` more units done.
    pub fn advance(&self, units: u64) {
        if let Some(bar) = &self.bar {
            bar.inc(units);
        }
    }

    /// Removes the bar from the terminal.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }

    /// Whether cancellation was requested.
    pub fn is_cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// `Err(Error::Interrupted)` once cancellation was requested.
    pub fn check(&self) -> Result<()> {
        if self.is_cancelled() {
            Err(Error::Interrupted)
        } else {
            Ok(())
        }
    }
}
