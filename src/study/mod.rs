//! Measuring images against each other: the metrics ([`metrics`]) and the perceptual
//! difference FLIP ([`flip`]) that `rsm compare` reports, and that the error study uses;
//! the error study itself ([`decomposition`], [`report`]), parameter sweeps of it
//! ([`sweep`]) and their plots ([`plot`]); [`html`] escapes the reports' text.

pub mod decomposition;
pub mod flip;
pub mod html;
pub mod metrics;
pub mod plot;
pub mod report;
pub mod sweep;
