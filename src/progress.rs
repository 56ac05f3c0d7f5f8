//! Progress reporting and cooperative cancellation for long stages.
//!
//! A [`Progress`] is handed to a stage, which calls [`Progress::advance`] as it finishes
//! units of work (rows of an image) and stops with [`Error::Interrupted`] when
//! [`Progress::check`] sees the cancellation flag (set by the program's Ctrl-C handler).
//! Library callers that need neither use [`Progress::none`].

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

#[cfg(feature = "progress-bars")]
use indicatif::{ProgressBar, ProgressStyle};

use crate::error::{Error, Result};

/// A progress bar (optional), a cancellation flag (optional), and whether the stages
/// started from it draw bars.
#[derive(Clone, Default)]
pub struct Progress {
    bar: Option<ProgressBar>,
    cancel: Option<Arc<AtomicBool>>,
    show: bool,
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
            show: false,
        }
    }

    /// This reporter, with the stages started from it drawing bars on stderr (`show`
    /// true) or not (false, the default of [`Progress::none`] and
    /// [`Progress::with_cancel`]).
    pub fn showing(self, show: bool) -> Progress {
        Progress { show, ..self }
    }

    /// Whether the stages started from this reporter draw bars ([`Progress::showing`]).
    pub fn shows(&self) -> bool {
        self.show
    }

    /// A copy of this reporter that draws a bar of `total` units named `stage` on stderr
    /// (when this reporter [`shows`](Progress::shows) bars and stderr is a terminal;
    /// indicatif hides it otherwise). The copy itself starts no further bars.
    pub fn stage(&self, stage: &str, total: u64) -> Progress {
        let bar = if self.show {
            new_bar(stage, total)
        } else {
            None
        };
        Progress {
            bar,
            cancel: self.cancel.clone(),
            show: false,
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

/// A bar of `total` units named `stage` (indicatif hides it where stderr is no terminal).
#[cfg(feature = "progress-bars")]
fn new_bar(stage: &str, total: u64) -> Option<ProgressBar> {
    let bar = ProgressBar::new(total);
    let style = ProgressStyle::with_template(
        "{msg:>10} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(stage.to_string());
    Some(bar)
}

/// Without the `progress-bars` feature there are no bars.
#[cfg(not(feature = "progress-bars"))]
fn new_bar(_stage: &str, _total: u64) -> Option<ProgressBar> {
    None
}

/// Without the `progress-bars` feature: a bar that is never made.
#[cfg(not(feature = "progress-bars"))]
#[derive(Clone)]
struct ProgressBar;

#[cfg(not(feature = "progress-bars"))]
impl ProgressBar {
    fn inc(&self, _units: u64) {}
    fn finish_and_clear(&self) {}
}
