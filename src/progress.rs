//! Progress reporting, per-stage timings, a live view, and cooperative cancellation for
//! long stages.
//!
//! A [`Progress`] is handed to a stage, which calls [`Progress::advance`] as it finishes
//! units of work (rows of an image) and stops with [`Error::Interrupted`] when
//! [`Progress::check`] sees the cancellation flag (set by the program's Ctrl-C handler).
//! Library callers that need neither use [`Progress::none`].
//!
//! The same object carries, when the caller attaches them:
//!
//! * a [`Stages`] log ([`Progress::with_stages`]): the pipeline functions report the
//!   wall-clock seconds of each named stage to it ([`Progress::record`],
//!   [`Progress::timed`]), and the bars name their stage's place in the run's plan
//!   ("stage 3 of 7") with an estimate of the whole run;
//! * a [`Viewer`] ([`Progress::with_viewer`]): every quantity is handed to it as soon as
//!   it is computed ([`Progress::show`]), e.g. to stream it to tev (`image::tev`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use glam::Vec3;
#[cfg(feature = "progress-bars")]
use indicatif::{ProgressBar, ProgressState, ProgressStyle};

use crate::error::{Error, Result};

/// Seconds spent in one named stage.
#[derive(Clone, Debug, PartialEq)]
pub struct StageTime {
    /// The stage's name (`gbuffer`, `rsm`, `direct`, `gather`, ...).
    pub stage: String,
    /// Wall-clock seconds (summed over the times the stage ran, e.g. once per light).
    pub seconds: f64,
}

/// Where the quantities of a run go as soon as they are computed (a live view).
///
/// Implementations must not change the run: they only look at the pixels. A viewer that
/// fails (its connection dropped) stays quiet and keeps its error for the caller.
pub trait Viewer: Send + Sync {
    /// Shows the image `name` of `width` x `height` linear-RGB pixels (W/m^2/sr for the
    /// radiance images), row-major, row 0 at the top.
    fn show(&self, name: &str, width: u32, height: u32, pixels: &[Vec3]);
}

/// The wall-clock log of a run's stages, in the order of its plan.
///
/// Made with the run's plan, the names of its stages in the order they run
/// (e.g. `["load", "gbuffer", "rsm", "direct", "gather", "write"]`); a stage that runs
/// several times (once per light) adds up. Cloning shares the log.
#[derive(Clone)]
pub struct Stages {
    plan: Arc<[String]>,
    start: Instant,
    log: Arc<Mutex<Vec<StageTime>>>,
}

impl Stages {
    /// A log for a run of the stages `plan`, in order; the run's clock starts now.
    pub fn new(plan: &[&str]) -> Stages {
        Stages {
            plan: plan.iter().map(|s| s.to_string()).collect(),
            start: Instant::now(),
            log: Arc::new(Mutex::new(Vec::new())),
        }
    }

    /// The plan's stage names, in order.
    pub fn plan(&self) -> &[String] {
        &self.plan
    }

    /// Adds `seconds` to the stage `stage` (a stage not in the plan is kept after the
    /// planned ones, in the order first recorded).
    pub fn record(&self, stage: &str, seconds: f64) {
        let mut log = self.log.lock().unwrap_or_else(|e| e.into_inner());
        match log.iter_mut().find(|t| t.stage == stage) {
            Some(t) => t.seconds += seconds,
            None => log.push(StageTime {
                stage: stage.to_string(),
                seconds,
            }),
        }
    }

    /// Runs `f` and records its wall-clock seconds as the stage `stage`.
    pub fn time<T>(&self, stage: &str, f: impl FnOnce() -> T) -> T {
        let clock = Instant::now();
        let r = f();
        self.record(stage, clock.elapsed().as_secs_f64());
        r
    }

    /// The stages that ran, with their seconds: the planned ones in the plan's order, then
    /// any others in the order first recorded.
    pub fn timings(&self) -> Vec<StageTime> {
        let log = self.log.lock().unwrap_or_else(|e| e.into_inner());
        let mut out: Vec<StageTime> = self
            .plan
            .iter()
            .filter_map(|p| log.iter().find(|t| &t.stage == p).cloned())
            .collect();
        out.extend(
            log.iter()
                .filter(|t| !self.plan.contains(&t.stage))
                .cloned(),
        );
        out
    }

    /// Wall-clock seconds since the log was made ([`Stages::new`]): the run's total.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The place of `stage` in the plan, 1-based, and the plan's length; `None` for a
    /// stage not in the plan.
    pub fn position(&self, stage: &str) -> Option<(usize, usize)> {
        self.plan
            .iter()
            .position(|p| p == stage)
            .map(|i| (i + 1, self.plan.len()))
    }

    /// A rough estimate of the seconds left in the run when stage `place` (1-based) of
    /// `of` is the fraction `done` (0 to 1) through: the stages done and the part of this
    /// one so far took [`Stages::elapsed`], and the stages left are assumed to take the
    /// mean time per stage so far (the stages' costs are not known before they run).
    /// `None` before any progress.
    pub fn remaining(&self, place: usize, of: usize, done: f64) -> Option<f64> {
        let of = of.max(1) as f64;
        let fraction = ((place.saturating_sub(1)) as f64 + done.clamp(0.0, 1.0)) / of;
        if fraction <= 0.0 {
            return None;
        }
        let elapsed = self.elapsed();
        Some(elapsed * (1.0 - fraction) / fraction)
    }
}

/// A progress bar (optional), a cancellation flag (optional), whether the stages started
/// from it draw bars, a stage log (optional) and a live view (optional).
#[derive(Clone, Default)]
pub struct Progress {
    bar: Option<ProgressBar>,
    cancel: Option<Arc<AtomicBool>>,
    show: bool,
    stages: Option<Stages>,
    viewer: Option<Arc<dyn Viewer>>,
}

impl Progress {
    /// No bar, never cancelled.
    pub fn none() -> Progress {
        Progress::default()
    }

    /// A progress reporter that only watches `cancel`.
    pub fn with_cancel(cancel: Arc<AtomicBool>) -> Progress {
        Progress {
            cancel: Some(cancel),
            ..Progress::default()
        }
    }

    /// This reporter, with the stages started from it drawing bars on stderr (`show`
    /// true) or not (false, the default of [`Progress::none`] and
    /// [`Progress::with_cancel`]).
    pub fn showing(self, show: bool) -> Progress {
        Progress { show, ..self }
    }

    /// This reporter, with the pipeline functions recording their stages' seconds into
    /// `stages`, and the bars naming each stage's place in its plan.
    pub fn with_stages(self, stages: Stages) -> Progress {
        Progress {
            stages: Some(stages),
            ..self
        }
    }

    /// This reporter, with every quantity handed to `viewer` as it is computed.
    pub fn with_viewer(self, viewer: Arc<dyn Viewer>) -> Progress {
        Progress {
            viewer: Some(viewer),
            ..self
        }
    }

    /// Whether the stages started from this reporter draw bars ([`Progress::showing`]).
    pub fn shows(&self) -> bool {
        self.show
    }

    /// The stage log attached with [`Progress::with_stages`], if any.
    pub fn stages(&self) -> Option<&Stages> {
        self.stages.as_ref()
    }

    /// Whether a viewer is attached ([`Progress::with_viewer`]): lets a stage skip making
    /// an image that only the viewer would see.
    pub fn has_viewer(&self) -> bool {
        self.viewer.is_some()
    }

    /// Hands the image `name` to the viewer, if one is attached (nothing otherwise).
    pub fn show(&self, name: &str, width: u32, height: u32, pixels: &[Vec3]) {
        if let Some(v) = &self.viewer {
            v.show(name, width, height, pixels);
        }
    }

    /// Adds `seconds` to the stage `stage` of the attached log (nothing without one).
    pub fn record(&self, stage: &str, seconds: f64) {
        if let Some(s) = &self.stages {
            s.record(stage, seconds);
        }
    }

    /// Runs `f` and records its wall-clock seconds as the stage `stage`
    /// ([`Progress::record`]).
    pub fn timed<T>(&self, stage: &str, f: impl FnOnce() -> T) -> T {
        let clock = Instant::now();
        let r = f();
        self.record(stage, clock.elapsed().as_secs_f64());
        r
    }

    /// A copy of this reporter that draws a bar of `total` units named `stage` on stderr
    /// (when this reporter [`shows`](Progress::shows) bars and stderr is a terminal;
    /// indicatif hides it otherwise). With a stage log the bar names the stage's place in
    /// the plan and the run's time so far with a rough estimate of the time left
    /// ([`Stages::remaining`]). The copy itself starts no further bars; it keeps the
    /// cancellation flag, the log and the viewer. The bar records no time: the stage does
    /// ([`Progress::record`]).
    pub fn stage(&self, stage: &str, total: u64) -> Progress {
        let bar = if self.show {
            new_bar(stage, total, self.stages.as_ref())
        } else {
            None
        };
        Progress {
            bar,
            show: false,
            ..self.clone()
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

/// `seconds` as `1:02:03`, `2:03` or `3s`.
pub fn clock_time(seconds: f64) -> String {
    let s = seconds.max(0.0).round() as u64;
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}:{s:02}"),
        (h, m, s) => format!("{h}:{m:02}:{s:02}"),
    }
}

/// The bar's prefix: the stage's place in the plan (empty without a log, or for a stage
/// not in the plan).
fn place_label(stages: Option<&Stages>, stage: &str) -> String {
    match stages.and_then(|s| s.position(stage)) {
        Some((k, n)) => format!("stage {k} of {n}"),
        None => String::new(),
    }
}

/// A bar of `total` units named `stage` (indicatif hides it where stderr is no terminal).
#[cfg(feature = "progress-bars")]
fn new_bar(stage: &str, total: u64, stages: Option<&Stages>) -> Option<ProgressBar> {
    let bar = ProgressBar::new(total);
    let place = stages.and_then(|s| s.position(stage));
    let log = stages.cloned();
    let overall = move |state: &ProgressState, w: &mut dyn std::fmt::Write| {
        if let (Some(log), Some((k, n))) = (&log, place) {
            let left = log
                .remaining(k, n, f64::from(state.fraction()))
                .map_or_else(|| "?".to_string(), clock_time);
            let _ = write!(w, "run {}, ~{left} left", clock_time(log.elapsed()));
        }
    };
    let style = ProgressStyle::with_template(
        "{prefix:>12} {msg:>10} [{bar:30}] {percent:>3}% {elapsed_precise} eta {eta}  {overall}",
    )
    .unwrap_or_else(|_| ProgressStyle::default_bar())
    .with_key("overall", overall)
    .progress_chars("=> ");
    bar.set_style(style);
    bar.set_prefix(place_label(stages, stage));
    bar.set_message(stage.to_string());
    Some(bar)
}

/// Without the `progress-bars` feature there are no bars.
#[cfg(not(feature = "progress-bars"))]
fn new_bar(stage: &str, _total: u64, stages: Option<&Stages>) -> Option<ProgressBar> {
    let _ = place_label(stages, stage);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_add_up_per_name_in_plan_order() {
        let s = Stages::new(&["a", "b", "c"]);
        s.record("c", 1.0);
        s.record("a", 0.5);
        s.record("x", 2.0);
        s.record("c", 0.25);
        let t = s.timings();
        let names: Vec<&str> = t.iter().map(|t| t.stage.as_str()).collect();
        assert_eq!(names, ["a", "c", "x"]);
        assert_eq!(t[1].seconds, 1.25);
        assert_eq!(s.position("b"), Some((2, 3)));
        assert_eq!(s.position("x"), None);
    }

    #[test]
    fn remaining_is_exact_for_equal_stages() {
        // With the elapsed time e at fraction f, the rest is e (1 - f) / f.
        let s = Stages::new(&["a", "b", "c", "d"]);
        let e = s.elapsed();
        let r = s.remaining(3, 4, 0.0).expect("half way");
        // f = 1/2: the rest equals the elapsed time (read after it, so at least e).
        assert!(r >= e && r <= s.elapsed());
        assert_eq!(s.remaining(1, 4, 0.0), None);
        assert_eq!(s.remaining(4, 4, 1.0), Some(0.0));
    }

    #[test]
    fn clock_time_formats() {
        assert_eq!(clock_time(3.4), "3s");
        assert_eq!(clock_time(123.0), "2:03");
        assert_eq!(clock_time(3723.0), "1:02:03");
    }

    #[test]
    fn show_and_record_without_attachments_do_nothing() {
        let p = Progress::none();
        p.show("x", 1, 1, &[Vec3::ONE]);
        p.record("x", 1.0);
        assert!(!p.has_viewer());
        assert!(p.stages().is_none());
        assert_eq!(p.timed("x", || 3), 3);
    }
}
