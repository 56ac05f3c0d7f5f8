//! Reflective Shadow Maps (Dachsbacher and Stamminger, I3D 2005), by the book, on the CPU.
//!
//! The pipeline, in the order data flows (nothing reaches back up):
//!
//! 1. [`scene`]: a TOML scene file ([`scene::file`]) names OBJ/MTL meshes, a pinhole
//!    camera and lights (spot, directional) and the parameters of every stage
//!    ([`settings`]); it is loaded into a plain [`scene::Scene`] of triangles.
//! 2. [`raster`]: a software rasterizer (near-plane clipping, an exact top-left fill rule,
//!    a depth test, perspective-correct attributes) renders the camera's G-buffer and,
//!    from each light, the [`rsm::Rsm`]: per texel the world position, the normal, the
//!    depth and the *reflected flux* `Phi_p = rho I dOmega_p` (spot, with the texel's
//!    exact solid angle) or `rho E A_p` (directional).
//! 3. [`shading::direct`]: direct light at the camera's visible points, shadowed by the
//!    RSM's depth plane ([`rsm::shadow`]).
//! 4. [`gather`]: every RSM texel is a virtual point light; a receiver's indirect
//!    irradiance is gathered from the texels around its projection into the map with the
//!    paper's polar sample pattern (`paper`, `unbiased`) or exhaustively (`exhaustive-disc`,
//!    `exhaustive-map`), and turned into outgoing radiance `L = rho / pi * E`.
//! 5. [`render`]: one frame, all lights; [`render::output`] writes the EXR (linear
//!    radiance) and PNG (tone-mapped sRGB) files atomically ([`image`]).
//!
//! Every image is radiance in W/(m^2 sr); there are no fudge factors. Randomness is a pure
//! function of (seed, stream, index) ([`random`]), so outputs are bit-identical for any
//! number of threads. Errors ([`Error`]) name the file, line or field at fault.

pub mod compare;
pub mod conform;
pub mod error;
pub mod export;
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
pub mod study;
pub mod trace;

pub use error::{Error, Result};
