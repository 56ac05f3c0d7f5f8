//! Reflective Shadow Maps, by the book, on the CPU.
//!
//! (crate documentation: to be written)

pub mod error;
pub mod gather;
pub mod image;
pub mod progress;
pub mod random;
pub mod raster;
pub mod render;
pub mod rsm;
pub mod scene;
pub mod settings;
pub mod shading;

pub use error::{Error, Result};
