//! Measuring images against each other: the metrics ([`metrics`]) and the perceptual
//! difference FLIP ([`flip`]) that `rsm compare` reports, and that the error study uses;
//! the error study itself (`decomposition`, `report`), the ground truth alone
//! (`reference`), parameter sweeps of it
//! (`sweep`), their plots (`plot`) and the estimator table (`table`); `html`
//! escapes the reports' text. All but [`metrics`] and [`flip`] need the `trace` feature
//! (default).

#[cfg(feature = "trace")]
pub mod decomposition;
pub mod flip;
#[cfg(feature = "trace")]
pub(crate) mod html;
#[cfg(feature = "trace")]
pub mod merge;
pub mod metrics;
#[cfg(feature = "trace")]
pub mod plot;
#[cfg(feature = "trace")]
pub mod reference;
#[cfg(feature = "trace")]
pub mod report;
#[cfg(feature = "trace")]
pub mod sweep;
#[cfg(feature = "trace")]
pub mod table;
