//! The parameters of each stage of the pipeline, with their units and defaults.
//!
//! A scene file sets them (see `scene::file`), and command-line options override the file.
//! [`Settings::validate`] refuses values that cannot work before any work starts.

use crate::error::{Error, Result};

/// The largest RSM side accepted, in texels. Larger maps would need more than about 6 GiB
/// ([`RSM_BYTES_PER_TEXEL`]).
pub const MAX_RSM_SIZE: u32 = 8192;
/// Bytes one RSM texel occupies while rendering (all planes together, including the
/// rasterizer's buffer): the memory model the limits on `rsm.size` are set from, and what
/// their errors quote, so that absurd sizes are refused before allocating.
pub const RSM_BYTES_PER_TEXEL: u64 = 96;
/// The largest number of gather samples per pixel accepted.
pub const MAX_SAMPLES: u32 = 1 << 20;

/// The fraction of the machine's memory a run may plan to use.
pub const MEMORY_FRACTION: f64 = 0.75;

/// The limit where the machine's memory cannot be read: 16 GiB.
pub const FALLBACK_MEMORY_LIMIT: u64 = 16 << 30;

/// The environment variable that sets the limit, in GiB (a positive number, `64` or
/// `0.5`), instead of [`MEMORY_FRACTION`] of the machine's memory.
pub const MEMORY_LIMIT_ENV: &str = "RSM_MEMORY_LIMIT";

/// A memory limit and where it came from (for messages).
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryLimit {
    /// Bytes.
    pub bytes: u64,
    /// Where it came from (`3/4 of this machine's 31.3 GiB`, `RSM_MEMORY_LIMIT=8`).
    pub source: String,
}

/// The limit a run's estimated peak memory must stay within
/// ([`crate::render::budget`]; the scene loader's textures too):
/// [`MEMORY_FRACTION`] of the machine's memory (the smaller of the physical memory,
/// `/proc/meminfo`'s `MemTotal`, and a cgroup's `memory.max`), or
/// [`FALLBACK_MEMORY_LIMIT`] where neither can be read. The environment variable
/// [`MEMORY_LIMIT_ENV`] (`RSM_MEMORY_LIMIT`, in GiB) replaces it, to raise it on a machine
/// with swap or to lower it.
///
/// # Errors
///
/// [`Error::Parameter`] naming [`MEMORY_LIMIT_ENV`] when it is set to anything but a
/// positive, finite number of GiB.
pub fn memory_limit() -> Result<MemoryLimit> {
    if let Some(text) = std::env::var_os(MEMORY_LIMIT_ENV) {
        let text = text.to_string_lossy();
        let gib: f64 = text
            .trim()
            .parse()
            .ok()
            .filter(|g: &f64| g.is_finite() && *g > 0.0)
            .ok_or_else(|| {
                Error::parameter(
                    MEMORY_LIMIT_ENV,
                    format!("`{text}` is not a positive number of GiB"),
                )
            })?;
        return Ok(MemoryLimit {
            bytes: (gib * GIB).min(u64::MAX as f64) as u64,
            source: format!("{MEMORY_LIMIT_ENV}={text}"),
        });
    }
    Ok(match machine_memory() {
        Some(bytes) => MemoryLimit {
            bytes: (bytes as f64 * MEMORY_FRACTION) as u64,
            source: format!(
                "{MEMORY_FRACTION} of this machine's {} (set {MEMORY_LIMIT_ENV}, in GiB, to change it)",
                format_bytes(bytes)
            ),
        },
        None => MemoryLimit {
            bytes: FALLBACK_MEMORY_LIMIT,
            source: format!(
                "the fixed limit where the machine's memory is unknown (set \
                 {MEMORY_LIMIT_ENV}, in GiB, to change it)"
            ),
        },
    })
}

const GIB: f64 = (1u64 << 30) as f64;

/// The machine's memory available to this process: the smaller of `/proc/meminfo`'s
/// `MemTotal` and the cgroup's `memory.max` (v2) or `memory.limit_in_bytes` (v1), where
/// they can be read.
fn machine_memory() -> Option<u64> {
    let total = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        kib.checked_mul(1024)
    });
    let cgroup = [
        "/sys/fs/cgroup/memory.max",
        "/sys/fs/cgroup/memory/memory.limit_in_bytes",
    ]
    .iter()
    .find_map(|p| std::fs::read_to_string(p).ok()?.trim().parse::<u64>().ok());
    match (total, cgroup) {
        (Some(t), Some(c)) => Some(t.min(c)),
        (t, c) => t.or(c),
    }
}

/// Bytes as `12.3 GiB` / `45.6 MiB`.
pub fn format_bytes(bytes: u64) -> String {
    let b = bytes as f64;
    if b >= GIB {
        format!("{:.1} GiB", b / GIB)
    } else {
        format!("{:.1} MiB", b / (1u64 << 20) as f64)
    }
}

/// One parameter of a run, declared once: the scene file's key, the command-line flag that
/// overrides it, its unit, default, range and meaning. Range errors name the key
/// ([`Settings::validate`]); the program names the flag instead when the value came from
/// it ([`Parameter::flag`]); `rsm --help` and the scene-file documentation quote the rest.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parameter {
    /// The scene file's key, `TABLE.NAME` (`gather.r_max`).
    pub key: &'static str,
    /// The command-line flag that overrides the key, without its dashes (`r-max` for
    /// `--r-max`); `None` when only the scene file sets it.
    pub flag: Option<&'static str>,
    /// The unit (`texels`, `metres`, ...; `1` for a pure number).
    pub unit: &'static str,
    /// The default, as written in a scene file.
    pub default: &'static str,
    /// The accepted range.
    pub range: &'static str,
    /// What it does, in a few words.
    pub doc: &'static str,
}

/// Every parameter of [`Settings`], in the scene file's order.
pub const PARAMETERS: [Parameter; 14] = [
    Parameter {
        key: "rsm.size",
        flag: Some("rsm-size"),
        unit: "texels",
        default: "256",
        range: "1..=8192 (a point light's cube map: 1..=3344 per face)",
        doc: "side of the square RSM, of each cube face for a point light",
    },
    Parameter {
        key: "gather.samples",
        flag: Some("samples"),
        unit: "1",
        default: "400",
        range: "1..=1048576",
        doc: "gather samples per receiver of the sampled estimators",
    },
    Parameter {
        key: "gather.r_max",
        flag: Some("r-max"),
        unit: "a fraction of the map's side",
        default: "0.1",
        range: "(0, 2]",
        doc: "radius of the sampling disc",
    },
    Parameter {
        key: "gather.estimator",
        flag: Some("estimator"),
        unit: "name",
        default: "unbiased",
        range: "paper, unbiased, exhaustive-disc, exhaustive-map",
        doc: "how the gather weights the texels",
    },
    Parameter {
        key: "gather.seed",
        flag: Some("seed"),
        unit: "1",
        default: "0",
        range: "0..=2^63-1",
        doc: "seed of the sample pattern",
    },
    Parameter {
        key: "gather.min_distance",
        flag: Some("min-distance"),
        unit: "metres",
        default: "none",
        range: "(0, infinity)",
        doc: "singularity guard: the distance below which |x - x_p|^2 is clamped",
    },
    Parameter {
        key: "shadow.constant_bias",
        flag: None,
        unit: "texel widths",
        default: "1.0",
        range: "[0, infinity)",
        doc: "constant part of the shadow map's depth bias",
    },
    Parameter {
        key: "shadow.slope_bias",
        flag: None,
        unit: "texel widths per unit of tan(theta)",
        default: "1.0",
        range: "[0, infinity)",
        doc: "slope-scaled part of the depth bias",
    },
    Parameter {
        key: "shadow.normal_offset",
        flag: None,
        unit: "texel widths",
        default: "1.0",
        range: "[0, infinity)",
        doc: "offset of the shadow lookup along the receiver's normal",
    },
    Parameter {
        key: "shadow.pcf_radius",
        flag: None,
        unit: "texels",
        default: "0",
        range: "0..=16",
        doc: "percentage-closer filtering radius",
    },
    Parameter {
        key: "interpolation.factor",
        flag: None,
        unit: "pixels",
        default: "4",
        range: "1..=1024",
        doc: "one low-resolution gather sample per factor x factor pixels",
    },
    Parameter {
        key: "interpolation.normal_threshold",
        flag: None,
        unit: "degrees",
        default: "25",
        range: "[0, 180]",
        doc: "largest angle between a pixel's and a sample's normals",
    },
    Parameter {
        key: "interpolation.distance_threshold",
        flag: None,
        unit: "a fraction of the scene's bounding-box diagonal",
        default: "0.05",
        range: "[0, infinity)",
        doc: "largest distance between a pixel's and a sample's positions",
    },
    Parameter {
        key: "interpolation.min_suitable",
        flag: None,
        unit: "samples",
        default: "3",
        range: "1..=4",
        doc: "how many of the four surrounding samples must be suitable to interpolate",
    },
];

impl Parameter {
    /// The parameter of scene-file key `key`, if there is one.
    pub fn by_key(key: &str) -> Option<&'static Parameter> {
        PARAMETERS.iter().find(|p| p.key == key)
    }

    /// The parameter a command-line flag (`rsm-size`, without dashes) overrides.
    pub fn by_flag(flag: &str) -> Option<&'static Parameter> {
        PARAMETERS.iter().find(|p| p.flag == Some(flag))
    }

    /// The text of the command-line help of its flag: the meaning, the unit, and the key
    /// and default it overrides.
    pub fn help(&self) -> String {
        let mut doc = self.doc.to_string();
        if let Some(first) = doc.get(..1).map(str::to_ascii_uppercase) {
            doc.replace_range(..1, &first);
        }
        let unit = match self.unit {
            "1" | "name" => String::new(),
            unit => format!(" ({unit})"),
        };
        format!(
            "{doc}{unit}. Overrides {}; default {}; range {}",
            self.key, self.default, self.range
        )
    }
}

/// How the gather turns RSM texels into indirect irradiance at a receiver.
///
/// All estimators are normalised so that a constant field of texels inside the sampling
/// disc is reproduced exactly: their weights sum to the disc's area in texels,
/// `pi (r_max N)^2`, where `N` is the RSM side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Estimator {
    /// The paper's estimator: weights proportional to `xi1^2`. Biased (the polar pattern's
    /// density falls as `1/r`, not `1/r^2`), kept because GPU implementations ship it.
    Paper,
    /// Weights proportional to `xi1`: each sample stands for its share of the disc's area.
    /// Its expectation over seeds is [`Estimator::ExhaustiveDisc`].
    Unbiased,
    /// Every texel overlapping the disc, weighted by the exact area of its overlap with the
    /// disc: the sampled estimators' expectation (`Dr` in `docs/definitions.md`).
    ExhaustiveDisc,
    /// Every texel of the map, weight one: the converged RSM (`D` in `docs/definitions.md`).
    ExhaustiveMap,
}

impl Estimator {
    /// Every estimator, in documentation order.
    pub const ALL: [Estimator; 4] = [
        Estimator::Paper,
        Estimator::Unbiased,
        Estimator::ExhaustiveDisc,
        Estimator::ExhaustiveMap,
    ];

    /// The name used in scene files, on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Paper => "paper",
            Estimator::Unbiased => "unbiased",
            Estimator::ExhaustiveDisc => "exhaustive-disc",
            Estimator::ExhaustiveMap => "exhaustive-map",
        }
    }

    /// Parses a name as written by [`Estimator::name`]; `exhaustive` is accepted for
    /// `exhaustive-map`.
    pub fn from_name(name: &str) -> Option<Estimator> {
        match name {
            "exhaustive" => Some(Estimator::ExhaustiveMap),
            _ => Estimator::ALL.into_iter().find(|e| e.name() == name),
        }
    }

    /// Whether this estimator uses the random sample pattern.
    pub fn is_sampled(self) -> bool {
        matches!(self, Estimator::Paper | Estimator::Unbiased)
    }
}

impl std::fmt::Display for Estimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The guard against the `1/|x - x_p|^2` singularity where a receiver meets a texel.
///
/// Whatever the guard, a texel at exactly the receiver's position contributes nothing
/// (both cosine factors of the formula are zero there; the guard only decides what
/// happens near it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SingularityGuard {
    /// No guard: the formula of `docs/definitions.md` as written. Default.
    None,
    /// The squared distance in the denominator is clamped from below:
    /// `|x - x_p|^4` becomes `max(|x - x_p|^2, d_min^2)^2`, with `d_min` in metres.
    MinDistance(f32),
}

impl SingularityGuard {
    /// The name used in outputs (`none` or `min-distance`).
    pub fn name(self) -> &'static str {
        match self {
            SingularityGuard::None => "none",
            SingularityGuard::MinDistance(_) => "min-distance",
        }
    }

    /// The minimum distance in metres (0 for [`SingularityGuard::None`]).
    pub fn min_distance(self) -> f32 {
        match self {
            SingularityGuard::None => 0.0,
            SingularityGuard::MinDistance(d) => d,
        }
    }
}

/// Parameters of the RSM pass (pass 1).
#[derive(Clone, Debug, PartialEq)]
pub struct RsmSettings {
    /// Side of the square RSM in texels (of each of the six faces of a point light's cube
    /// map). Default 256. Range 1..=[`MAX_RSM_SIZE`]; with a point light at most
    /// [`crate::rsm::cube::MAX_CUBE_FACE_SIZE`].
    pub size: u32,
}

impl Default for RsmSettings {
    fn default() -> Self {
        RsmSettings { size: 256 }
    }
}

/// Parameters of the gather pass (pass 2).
#[derive(Clone, Debug, PartialEq)]
pub struct GatherSettings {
    /// Samples per receiver for the sampled estimators. Default 400 (the paper's).
    /// Range 1..=[`MAX_SAMPLES`].
    pub samples: u32,
    /// Radius of the sampling disc as a fraction of the map's side (texture coordinates).
    /// Default 0.1. Range (0, 2].
    pub r_max: f32,
    /// The estimator. Default [`Estimator::Unbiased`].
    pub estimator: Estimator,
    /// Seed of the sample pattern. Default 0. The pattern is a pure function of it.
    pub seed: u64,
    /// The singularity guard. Default [`SingularityGuard::None`].
    pub guard: SingularityGuard,
}

impl Default for GatherSettings {
    fn default() -> Self {
        GatherSettings {
            samples: 400,
            r_max: 0.1,
            estimator: Estimator::Unbiased,
            seed: 0,
            guard: SingularityGuard::None,
        }
    }
}

/// Parameters of the shadow-mapped direct light.
///
/// The receiver `x` with normal `n` is first moved to `x + normal_offset * w * n`; the
/// moved point at light-space depth `z` is lit by a shadow-map texel of depth `z_p` when
/// `z <= z_p + bias`, with `bias = (constant_bias + slope_bias * tan(theta)) * w`, where
/// `theta` is the angle between the receiver's normal and the direction to the light and
/// `w` the world-space width of one texel at the receiver (`tan(theta)` is capped at 100).
#[derive(Clone, Debug, PartialEq)]
pub struct ShadowSettings {
    /// Constant part of the depth bias, in texel widths. Default 1.0.
    pub constant_bias: f32,
    /// Slope-scaled part of the depth bias, in texel widths per unit of `tan(theta)`.
    /// Default 1.0.
    pub slope_bias: f32,
    /// Offset of the lookup point along the receiver's normal, in texel widths. Default 1.0.
    pub normal_offset: f32,
    /// Percentage-closer filtering radius in texels: the visibility is the mean over the
    /// `(2 r + 1)^2` texels around the receiver's. Default 0 (a single lookup).
    pub pcf_radius: u32,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        ShadowSettings {
            constant_bias: 1.0,
            slope_bias: 1.0,
            normal_offset: 1.0,
            pcf_radius: 0,
        }
    }
}

/// All pipeline parameters that are not part of the scene's geometry, camera or lights.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Settings {
    /// The RSM pass.
    pub rsm: RsmSettings,
    /// The gather pass.
    pub gather: GatherSettings,
    /// The shadow-mapped direct light.
    pub shadow: ShadowSettings,
    /// Screen-space interpolation of the gather ([`crate::gather::interpolate`]).
    pub interpolation: InterpolationSettings,
}

impl Settings {
    /// Checks every parameter's range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let size = self.rsm.size;
        if size == 0 {
            return Err(Error::parameter(
                "rsm.size",
                format!("0 is out of range 1..={MAX_RSM_SIZE} (texels per side)"),
            ));
        }
        if size > MAX_RSM_SIZE {
            let bytes = u64::from(size) * u64::from(size) * RSM_BYTES_PER_TEXEL;
            return Err(Error::parameter(
                "rsm.size",
                format!(
                    "{size} is out of range 1..={MAX_RSM_SIZE} (a {size}x{size} RSM would need {:.1} GiB)",
                    bytes as f64 / (1u64 << 30) as f64
                ),
            ));
        }
        let g = &self.gather;
        if g.samples == 0 || g.samples > MAX_SAMPLES {
            return Err(Error::parameter(
                "gather.samples",
                format!("{} is out of range 1..={MAX_SAMPLES}", g.samples),
            ));
        }
        if !(g.r_max.is_finite() && g.r_max > 0.0 && g.r_max <= 2.0) {
            return Err(Error::parameter(
                "gather.r_max",
                format!(
                    "{} is out of range (0, 2] (a fraction of the map's side)",
                    g.r_max
                ),
            ));
        }
        if let SingularityGuard::MinDistance(d) = g.guard
            && !(d.is_finite() && d > 0.0)
        {
            return Err(Error::parameter(
                "gather.min_distance",
                format!("{d} must be a positive, finite distance in metres"),
            ));
        }
        let s = &self.shadow;
        for (name, v) in [
            ("shadow.constant_bias", s.constant_bias),
            ("shadow.slope_bias", s.slope_bias),
            ("shadow.normal_offset", s.normal_offset),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::parameter(
                    name,
                    format!("{v} must be finite and >= 0"),
                ));
            }
        }
        if s.pcf_radius > 16 {
            return Err(Error::parameter(
                "shadow.pcf_radius",
                format!("{} is out of range 0..=16", s.pcf_radius),
            ));
        }
        self.interpolation.validate()?;
        Ok(())
    }
}

/// The largest low-resolution factor accepted by [`InterpolationSettings::factor`].
pub const MAX_INTERPOLATION_FACTOR: u32 = 1024;

/// Parameters of the screen-space interpolation of the gather (the paper's speed-up; see
/// [`crate::gather::interpolate`] for the method).
///
/// The indirect irradiance is gathered at one low-resolution sample per `factor x factor`
/// pixels; every other pixel interpolates it from the (up to) four surrounding samples that
/// are *suitable* for it (normal within `normal_threshold_degrees`, position within
/// `distance_threshold` times the scene's diagonal), and is gathered fully when fewer than
/// `min_suitable` of them are.
#[derive(Clone, Debug, PartialEq)]
pub struct InterpolationSettings {
    /// The low-resolution factor `k`, in pixels: the samples are the pixels `(k a, k b)`
    /// (plus the last column and row). Default 4 (1/16 of the pixels are samples). `1` makes
    /// every pixel a sample, so the interpolated image equals the full gather exactly.
    /// Range 1..=[`MAX_INTERPOLATION_FACTOR`].
    pub factor: u32,
    /// A sample is suitable for a pixel when the angle between their normals is at most
    /// this, in degrees. Default 25. Range [0, 180].
    pub normal_threshold_degrees: f32,
    /// A sample is suitable for a pixel when their world positions are at most
    /// `distance_threshold * d` apart, where `d` is the diagonal of the scene's bounding
    /// box (a fraction, no unit). Default 0.05: for the Cornell box (d = 0.96 m) 4.8 cm,
    /// more than the world footprint of a 4x4-pixel cell even on the walls the camera sees
    /// at grazing angles, at 640x360 and above, and well below the depth steps at the
    /// blocks' silhouettes (tens of centimetres; where faces meet at an angle the normal
    /// test decides). Measured on the Cornell box with factor 4 and 25 degrees: 0.02
    /// recomputes 39% of the pixels at 640x360 (the grazing floor, ceiling and side walls)
    /// and 7.1% at 1280x720; 0.05 recomputes 9.5% and 3.8% (essentially the silhouettes and
    /// the room's edges), with the error against the full gather within 2% of 0.02's at
    /// 1280x720. Range [0, infinity).
    pub distance_threshold: f32,
    /// How many of the four surrounding samples must be suitable for a pixel to be
    /// interpolated (from the suitable ones, with renormalised bilinear weights); with fewer
    /// it is gathered fully. Default 3 (the paper's). Range 1..=4.
    pub min_suitable: u32,
}

impl Default for InterpolationSettings {
    fn default() -> Self {
        InterpolationSettings {
            factor: 4,
            normal_threshold_degrees: 25.0,
            distance_threshold: 0.05,
            min_suitable: 3,
        }
    }
}

impl InterpolationSettings {
    /// Checks every parameter's range; the error names the field (`interpolation.factor`,
    /// ...).
    pub fn validate(&self) -> Result<()> {
        if self.factor == 0 || self.factor > MAX_INTERPOLATION_FACTOR {
            return Err(Error::parameter(
                "interpolation.factor",
                format!(
                    "{} is out of range 1..={MAX_INTERPOLATION_FACTOR} (pixels per low-resolution sample, per side)",
                    self.factor
                ),
            ));
        }
        let a = self.normal_threshold_degrees;
        if !(a.is_finite() && (0.0..=180.0).contains(&a)) {
            return Err(Error::parameter(
                "interpolation.normal_threshold",
                format!("{a} is out of range [0, 180] (degrees)"),
            ));
        }
        let d = self.distance_threshold;
        if !(d.is_finite() && d >= 0.0) {
            return Err(Error::parameter(
                "interpolation.distance_threshold",
                format!("{d} must be finite and >= 0 (a fraction of the scene's diagonal)"),
            ));
        }
        if !(1..=4).contains(&self.min_suitable) {
            return Err(Error::parameter(
                "interpolation.min_suitable",
                format!("{} is out of range 1..=4", self.min_suitable),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every range error of [`Settings::validate`] names a key of [`PARAMETERS`], and every
    /// key of the table has such an error: one bad value per parameter.
    #[test]
    fn every_range_error_names_a_declared_key() {
        /// Puts one parameter out of range.
        type Breaker = fn(&mut Settings);
        let bad: [(&str, Breaker); 13] = [
            ("rsm.size", |s| s.rsm.size = 0),
            ("gather.samples", |s| s.gather.samples = 0),
            ("gather.r_max", |s| s.gather.r_max = 0.0),
            ("gather.min_distance", |s| {
                s.gather.guard = SingularityGuard::MinDistance(-1.0)
            }),
            ("shadow.constant_bias", |s| s.shadow.constant_bias = -1.0),
            ("shadow.slope_bias", |s| s.shadow.slope_bias = f32::NAN),
            ("shadow.normal_offset", |s| s.shadow.normal_offset = -1.0),
            ("shadow.pcf_radius", |s| s.shadow.pcf_radius = 17),
            ("interpolation.factor", |s| s.interpolation.factor = 0),
            ("interpolation.normal_threshold", |s| {
                s.interpolation.normal_threshold_degrees = 181.0
            }),
            ("interpolation.distance_threshold", |s| {
                s.interpolation.distance_threshold = -1.0
            }),
            ("interpolation.min_suitable", |s| {
                s.interpolation.min_suitable = 5
            }),
            ("rsm.size", |s| s.rsm.size = MAX_RSM_SIZE + 1),
        ];
        assert!(Settings::default().validate().is_ok());
        for (key, break_it) in bad {
            let mut s = Settings::default();
            break_it(&mut s);
            match s.validate() {
                Err(Error::Parameter { field, .. }) => {
                    assert_eq!(field, key);
                    assert!(Parameter::by_key(&field).is_some(), "{field}");
                }
                other => panic!("{key}: {other:?}"),
            }
        }
        // The two without a range (estimator names and seeds are all valid) are parsed,
        // not range-checked.
        let checked = bad.map(|(k, _)| k);
        for p in &PARAMETERS {
            assert!(
                checked.contains(&p.key) || ["gather.estimator", "gather.seed"].contains(&p.key),
                "{} has no range error",
                p.key
            );
        }
    }

    /// The declared defaults are [`Settings::default`]'s.
    #[test]
    fn declared_defaults_are_the_defaults() {
        let d = Settings::default();
        let actual = |key: &str| -> String {
            match key {
                "rsm.size" => d.rsm.size.to_string(),
                "gather.samples" => d.gather.samples.to_string(),
                "gather.r_max" => d.gather.r_max.to_string(),
                "gather.estimator" => d.gather.estimator.name().to_string(),
                "gather.seed" => d.gather.seed.to_string(),
                "gather.min_distance" => d.gather.guard.name().to_string(),
                "shadow.constant_bias" => format!("{:?}", d.shadow.constant_bias),
                "shadow.slope_bias" => format!("{:?}", d.shadow.slope_bias),
                "shadow.normal_offset" => format!("{:?}", d.shadow.normal_offset),
                "shadow.pcf_radius" => d.shadow.pcf_radius.to_string(),
                "interpolation.factor" => d.interpolation.factor.to_string(),
                "interpolation.normal_threshold" => {
                    d.interpolation.normal_threshold_degrees.to_string()
                }
                "interpolation.distance_threshold" => {
                    d.interpolation.distance_threshold.to_string()
                }
                "interpolation.min_suitable" => d.interpolation.min_suitable.to_string(),
                other => panic!("{other} is not a parameter"),
            }
        };
        for p in &PARAMETERS {
            assert_eq!(p.default, actual(p.key), "{}", p.key);
        }
    }

    /// The flags are unique and name their keys.
    #[test]
    fn flags_find_their_parameters() {
        assert_eq!(
            Parameter::by_flag("rsm-size").map(|p| p.key),
            Some("rsm.size")
        );
        assert_eq!(
            Parameter::by_flag("r-max").map(|p| p.key),
            Some("gather.r_max")
        );
        for p in &PARAMETERS {
            if let Some(f) = p.flag {
                assert_eq!(Parameter::by_flag(f), Some(p));
            }
            assert!(p.help().contains(p.key));
        }
    }
}
