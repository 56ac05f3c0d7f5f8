//! Reflective Shadow Maps (Dachsbacher and Stamminger, I3D 2005), by the book, on the CPU.
//!
//! The pipeline, in the order data flows (nothing reaches back up):
//!
//! 1. [`scene`]: a TOML scene file ([`scene::file`]) names OBJ/MTL meshes, a pinhole
//!    camera and lights (spot, point, directional) and the parameters of every stage
//!    ([`settings`]); it is loaded into a plain [`scene::Scene`] of triangles, with the
//!    run's [`Settings`] beside it.
//! 2. [`raster`]: a software rasterizer (near-plane clipping, an exact top-left fill rule,
//!    a depth test, perspective-correct attributes) renders the camera's G-buffer and,
//!    from each light, the [`rsm::Rsm`]: per texel the world position, the normal, the
//!    depth and the *reflected flux* `Phi_p = rho I dOmega_p` (spot, with the texel's
//!    exact solid angle; a point light's map is a cube of six faces) or
//!    `rho E A_p` (directional).
//! 3. [`shading::direct`]: direct light at the camera's visible points, shadowed by the
//!    RSM's depth plane.
//! 4. [`gather`]: every RSM texel is a virtual point light; a receiver's indirect
//!    irradiance is gathered from the texels around its projection into the map with the
//!    paper's polar sample pattern (`paper`, `unbiased`) or exhaustively (`exhaustive-disc`,
//!    `exhaustive-map`), and turned into outgoing radiance `L = rho / pi * E`.
//! 5. [`render`](mod@render): one frame, all lights; [`render::output`] writes the EXR (linear
//!    radiance) and PNG (tone-mapped sRGB) files atomically ([`image`]).
//!
//! Every image is radiance in W/(m^2 sr); there are no fudge factors. Randomness is a pure
//! function of (seed, stream, index), so outputs are bit-identical for any
//! number of threads. Errors ([`Error`]) name the file, line or field at fault.
//!
//! Beside the method, the crate holds its judge and the tools to check other
//! implementations: the path-traced ground truth and the error study (`trace`, `study`,
//! behind the default feature `trace`), the exact inputs of the gather for a GPU port
//! ([`export`](mod@export)) and the comparison of any image against a reference ([`compare`](mod@compare)).
//!
//! # The API
//!
//! What a user needs is re-exported at the crate root: the scene ([`Scene`], [`Camera`],
//! [`Light`] and its three kinds, [`Triangle`], [`Material`]; [`load_scene`],
//! [`builtin_cornell`]), the run's [`Settings`], [`render()`] and its [`Frame`], the
//! [`Rsm`], the [`Image`], [`export()`] and [`read_buffers`] (an export's files, or a GPU
//! pipeline's own buffers in them, read back), [`compare()`] with [`CompareOptions`] and its
//! [`Report`], [`conform`](conform::run) with [`ConformOptions`], [`Progress`], [`Error`],
//! and the study (`render_study`, feature `trace`). [`glam`] is re-exported: an
//! [`Image`]'s pixels are `glam::Vec3`, so users need not pin its version.
//!
//! The modules stay public for the stages one at a time (the G-buffer, one light's map,
//! the gather, the path tracer's estimators) and for the program built on the library;
//! their kernels (the SIMD loops, the disc/texel overlaps, the cube map's face geometry,
//! the BVH traversal, the samplers) are private to the crate. `testing` (hidden) re-exports
//! the few internals the crate's own tests and benchmarks compare the stages against; it is
//! not part of the API.
//!
//! # Example
//!
//! Render the built-in Cornell box small, and compare its indirect light with itself:
//!
//! ```
//! use rsm_reference::{CompareOptions, Progress, builtin_cornell, compare, render};
//!
//! let (mut scene, mut settings) = builtin_cornell()?;
//! scene.camera.width = 32;
//! scene.camera.height = 24;
//! settings.rsm.size = 32;
//! settings.gather.samples = 16;
//! let frame = render(&scene, &settings, &Progress::none())?;
//! assert!(frame.indirect.mean().x > 0.0);
//! let report = compare(&frame.indirect, &frame.indirect, &CompareOptions::default())?;
//! assert!(report.passed());
//! # Ok::<(), rsm_reference::Error>(())
//! ```
//!
//! # Features
//!
//! * `cli` (default): the `rsm` program; implies `trace`, `progress-bars` and `tev`.
//! * `trace`: the path tracer (module `trace`) and the error study (`study::decomposition`,
//!   `reference`, `sweep`, `report`, `plot`).
//! * `progress-bars`: bars on stderr ([`Progress::showing`]).
//! * `tev`: the live view, each quantity streamed to a running tev as it is computed
//!   (`image::tev`, attached with [`Progress::with_viewer`]).
//!
//! Without them (`default-features = false`) the crate loads scenes, renders, exports and
//! compares, and compiles neither clap, indicatif, tev_client nor the path tracer.

#![warn(missing_docs)]

pub mod compare;
pub mod conform;
pub mod error;
pub mod export;
pub mod gather;
pub mod image;
pub mod interop;
pub mod progress;
pub(crate) mod random;
pub mod raster;
pub mod render;
pub mod rsm;
pub mod scene;
pub mod settings;
pub mod shading;
pub mod study;
#[cfg(feature = "trace")]
pub mod trace;
pub(crate) mod transfer;

/// The vector types of the API ([`Image`]'s pixels, positions, normals): the version this
/// crate is built with, so that users need not pin it.
pub use glam;

pub use compare::{CompareOptions, PixelTolerance, Report, Thresholds, compare};
pub use conform::ConformOptions;
pub use error::{Error, Result};
pub use export::export;
pub use export::import::read_buffers;
pub use image::Image;
pub use progress::Progress;
pub use render::{Frame, render};
pub use rsm::Rsm;
pub use scene::file::{builtin_cornell, load_scene};
pub use scene::{
    Camera, DirectionalLight, Light, Material, PointLight, Scene, SpotFalloff, SpotLight, Triangle,
};
pub use settings::{Estimator, Settings, SingularityGuard};
#[cfg(feature = "trace")]
pub use study::decomposition::{StudySettings, render_study};

/// Internals that the crate's own integration tests and benchmarks reach: the SIMD loop's
/// versions, brute-force twins and closed forms the tests check the stages against (some,
/// such as `texel_irradiance`, only the unit tests call), the random numbers and samplers.
/// Not part of the API: no documentation, no stability.
#[doc(hidden)]
pub mod testing {
    pub use crate::conform::stats::{normal_quantile_upper, student_t_quantile_two_sided};
    pub use crate::gather::cube::CubeGather;
    pub use crate::gather::disc::disc_polygon_overlap;
    pub use crate::gather::importance::FluxImportance;
    pub use crate::gather::interpolate::{
        Interpolated, interpolate, progress_units, sample_coordinates,
    };
    pub use crate::gather::kernel::Isa;
    pub use crate::gather::lowdisc::{BlueNoiseRotation, Rotation};
    pub use crate::gather::vpl::texel_irradiance;
    pub use crate::random::{hash3, uniform_f32, uniform_f64};
    pub use crate::rsm::cube::project;
    pub use crate::rsm::faces::{plane_direction, texel_of_direction};
    pub use crate::rsm::frame::rectangle_solid_angle;
    #[cfg(feature = "trace")]
    pub use crate::trace::bvh::BuildOptions;
    #[cfg(feature = "trace")]
    pub use crate::trace::sampling::{SpotCone, cosine_hemisphere};
    #[cfg(feature = "trace")]
    pub use crate::trace::surface::SurfacePoint;
    pub use crate::transfer::geometry_term;
}
