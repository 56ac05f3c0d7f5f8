//! Measuring images against each other: the metrics ([`metrics`]) and the perceptual
//! difference FLIP ([`flip`]) that `rsm compare` reports, and that the error study uses.

pub mod decomposition;
pub mod flip;
pub mod metrics;
pub mod report;
