//! Statistical conformance of any sampled RSM gather, whatever its pattern.
//!
//! An implementation that draws its own samples (its own pattern, rotation, count or number
//! of accumulated frames) cannot match the reference's `S` pixel for pixel; it can match its
//! *distribution*. This module computes, from the exported inputs, each pixel's exact
//! expectation and one-sample variance ([`moments`], [`radial`]) and tests candidate frames
//! against them ([`stats`], [`verdict`]), with a report ([`report`]). docs/conformance.md
//! derives every formula and states what each test assumes.

pub mod input;
pub mod moments;
pub mod radial;

pub use input::{ConformInput, read_export};
pub use moments::{Density, PixelMoments, SampledEstimator, pixel_moments};
