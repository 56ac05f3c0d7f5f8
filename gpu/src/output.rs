//! Writing the result: the indirect radiance image as an EXR with plain `R`, `G`, `B`
//! (32-bit float, what `rsm compare` reads by default), written atomically by the
//! reference crate's writer.

use std::path::Path;

use rsm_reference::image::{Image, exr};

use crate::error::Result;

/// Writes `image` (W/m^2/sr) to `path` as plain `R`, `G`, `B`.
///
/// # Errors
///
/// [`crate::Error::Reference`] naming `path` when it cannot be written.
pub fn write(path: &Path, image: &Image) -> Result<()> {
    exr::write_rgb(path, image, "")?;
    Ok(())
}
