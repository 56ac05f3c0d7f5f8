//! The reflective shadow map (pending).

/// Bytes one RSM texel occupies while rendering (all planes together), for memory checks.
pub const BYTES_PER_TEXEL: u64 = 64;
