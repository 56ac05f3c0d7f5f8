//! Reflective Shadow Maps, by the book, on the CPU.
//!
//! (crate documentation: to be written)

pub mod error;
pub mod image;
pub mod raster;
pub mod rsm;
pub mod scene;
pub mod settings;

pub use error::{Error, Result};
