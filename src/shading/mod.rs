//! Shading at the camera's visible points: the direct light (the indirect light is the
//! gather's, in [`crate::gather`]).

pub mod direct;
