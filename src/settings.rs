//! The parameters of each stage of the pipeline, with their units and defaults.
//!
//! A scene file sets them (see `scene::file`), and command-line options override the file.
//! [`Settings::validate`] refuses values that cannot work before any work starts.
//!
//! Each parameter is declared once, in [`PARAMETERS`]: its scene-file key, command-line
//! name, unit, default, typed range ([`Kind`]) and doc, with the field of [`Settings`] it
//! reads and writes. The scene file's reading, the range checks and their messages, the
//! flags' help, the sweep's names and the outputs' JSON are all derived from it.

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

/// A parameter's value, of the type its [`Kind`] declares.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// An integer ([`Kind::Int`]).
    Int(u64),
    /// A real number ([`Kind::Real`], [`Kind::OptionalReal`]).
    Real(f32),
    /// An estimator ([`Kind::Estimator`]).
    Estimator(Estimator),
    /// A pixel filter ([`Kind::PixelFilter`]).
    PixelFilter(PixelFilter),
    /// No value: an optional parameter left out ([`Kind::OptionalReal`]).
    Absent,
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Int(v) => write!(f, "{v}"),
            Value::Real(v) => write!(f, "{v}"),
            Value::Estimator(e) => f.write_str(e.name()),
            Value::PixelFilter(p) => f.write_str(p.name()),
            Value::Absent => f.write_str("none"),
        }
    }
}

impl Value {
    /// The value as a number (for plots' axes); `None` for a name or no value.
    pub fn as_f64(self) -> Option<f64> {
        match self {
            Value::Int(v) => Some(v as f64),
            Value::Real(v) => Some(f64::from(v)),
            Value::Estimator(_) | Value::PixelFilter(_) | Value::Absent => None,
        }
    }

    /// The value in JSON outputs: a number, a name, or 0 for no value (the
    /// guard's `min_distance` is 0 without a guard).
    pub fn json(self) -> serde_json::Value {
        match self {
            Value::Int(v) => serde_json::json!(v),
            Value::Real(v) => serde_json::json!(v),
            Value::Estimator(e) => serde_json::json!(e.name()),
            Value::PixelFilter(p) => serde_json::json!(p.name()),
            Value::Absent => serde_json::json!(0.0f32),
        }
    }
}

/// An interval of the real line; values outside it, and non-finite values, are refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The lower bound.
    pub min: f32,
    /// Whether `min` itself is excluded.
    pub min_open: bool,
    /// The upper bound (`f32::INFINITY`: none).
    pub max: f32,
    /// Whether `max` itself is excluded (always, for an infinite `max`).
    pub max_open: bool,
}

impl Interval {
    /// Whether `v` is finite and lies in the interval.
    pub fn contains(&self, v: f32) -> bool {
        v.is_finite()
            && (if self.min_open {
                v > self.min
            } else {
                v >= self.min
            })
            && (if self.max_open {
                v < self.max
            } else {
                v <= self.max
            })
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let open = if self.min_open { '(' } else { '[' };
        let close = if self.max_open { ')' } else { ']' };
        if self.max == f32::INFINITY {
            write!(f, "{open}{}, infinity{close}", self.min)
        } else {
            write!(f, "{open}{}, {}{close}", self.min, self.max)
        }
    }
}

/// The type of a parameter and the values it accepts: its range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kind {
    /// An integer in `min..=max`.
    Int {
        /// The smallest value accepted.
        min: u64,
        /// The largest value accepted.
        max: u64,
    },
    /// A finite real number in the interval.
    Real(Interval),
    /// A finite real number in the interval, or no value ([`Value::Absent`]).
    OptionalReal(Interval),
    /// An estimator's name ([`Estimator::from_name`]).
    Estimator,
    /// A pixel filter's name ([`PixelFilter::from_name`]).
    PixelFilter,
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            // A TOML integer's largest value, as the documentation writes it.
            Kind::Int { min, max } if *max == i64::MAX as u64 => write!(f, "{min}..=2^63-1"),
            Kind::Int { min, max } => write!(f, "{min}..={max}"),
            Kind::Real(i) | Kind::OptionalReal(i) => i.fmt(f),
            Kind::Estimator => {
                let names: Vec<&str> = Estimator::ALL.iter().map(|e| e.name()).collect();
                f.write_str(&names.join(", "))
            }
            Kind::PixelFilter => {
                let names: Vec<&str> = PixelFilter::ALL.iter().map(|p| p.name()).collect();
                f.write_str(&names.join(", "))
            }
        }
    }
}

/// One parameter of a run, declared once: the scene file's key, the command-line name, its
/// unit, default, range and meaning, and where it lives in [`Settings`]. Everything else is
/// derived from the declaration: the scene file's reading (`scene::file`), the range checks
/// and their messages ([`Parameter::check`], [`Settings::validate`]), the flags' help
/// ([`Parameter::help`]), the sweep's names (`study::sweep`) and the JSON of the outputs
/// ([`Settings::json`]).
#[derive(Clone, Copy, Debug)]
pub struct Parameter {
    /// The scene file's key, `TABLE.NAME` (`gather.r_max`): what range errors name.
    pub key: &'static str,
    /// The name on the command line (`r-max`): the flag `--r-max` where a command offers
    /// it, and `rsm sweep --vary r-max=...`.
    pub name: &'static str,
    /// Whether the commands offer the flag `--NAME` (else only the scene file, and the
    /// sweep where it can vary it, set it).
    pub flag: bool,
    /// The unit (`texels`, `metres`, ...; `1` for a pure number, `name` for a name).
    pub unit: &'static str,
    /// The default.
    pub default: Value,
    /// The type and the accepted range.
    pub kind: Kind,
    /// What it does, in a few words.
    pub doc: &'static str,
    /// Its value in the settings.
    get: fn(&Settings) -> Value,
    /// Stores a value of its kind, already checked by [`Parameter::check`].
    put: fn(&mut Settings, Value),
    /// The words an out-of-range error adds in place of the unit, if any.
    explain: Option<fn(Value) -> Option<String>>,
}

/// The interval `[min, infinity)`.
const fn at_least(min: f32) -> Interval {
    Interval {
        min,
        min_open: false,
        max: f32::INFINITY,
        max_open: true,
    }
}

/// The integer of a checked value of a `u32` parameter (its declared range lies in `u32`).
fn as_u32(v: Value) -> u32 {
    match v {
        Value::Int(n) => u32::try_from(n).unwrap_or(u32::MAX),
        _ => 0,
    }
}

/// The real number of a checked value.
fn as_f32(v: Value) -> f32 {
    match v {
        Value::Real(x) => x,
        _ => 0.0,
    }
}

/// The memory an out-of-range RSM side would need.
fn rsm_memory(v: Value) -> Option<String> {
    match v {
        Value::Int(size) if size > u64::from(MAX_RSM_SIZE) => {
            let bytes = (size as f64) * (size as f64) * RSM_BYTES_PER_TEXEL as f64;
            Some(format!(
                "a {size}x{size} RSM would need {:.1} GiB",
                bytes / (1u64 << 30) as f64
            ))
        }
        _ => None,
    }
}

/// Every parameter of [`Settings`], in the scene file's order.
pub const PARAMETERS: [Parameter; 16] = [
    Parameter {
        key: "rsm.size",
        name: "rsm-size",
        flag: true,
        unit: "texels",
        default: Value::Int(256),
        kind: Kind::Int {
            min: 1,
            max: MAX_RSM_SIZE as u64,
        },
        doc: "side of the square RSM; for a point light, of each of its cube map's faces, \
              at most 3344",
        get: |s| Value::Int(u64::from(s.rsm.size)),
        put: |s, v| s.rsm.size = as_u32(v),
        explain: Some(rsm_memory),
    },
    Parameter {
        key: "gather.samples",
        name: "samples",
        flag: true,
        unit: "1",
        default: Value::Int(400),
        kind: Kind::Int {
            min: 1,
            max: MAX_SAMPLES as u64,
        },
        doc: "gather samples per receiver of the sampled estimators",
        get: |s| Value::Int(u64::from(s.gather.samples)),
        put: |s, v| s.gather.samples = as_u32(v),
        explain: None,
    },
    Parameter {
        key: "gather.r_max",
        name: "r-max",
        flag: true,
        unit: "a fraction of the map's side",
        default: Value::Real(0.1),
        kind: Kind::Real(Interval {
            min: 0.0,
            min_open: true,
            max: 2.0,
            max_open: false,
        }),
        doc: "radius of the sampling disc",
        get: |s| Value::Real(s.gather.r_max),
        put: |s, v| s.gather.r_max = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "gather.estimator",
        name: "estimator",
        flag: true,
        unit: "name",
        default: Value::Estimator(Estimator::Unbiased),
        kind: Kind::Estimator,
        doc: "how the gather weights the texels",
        get: |s| Value::Estimator(s.gather.estimator),
        put: |s, v| {
            if let Value::Estimator(e) = v {
                s.gather.estimator = e;
            }
        },
        explain: None,
    },
    Parameter {
        key: "gather.seed",
        name: "seed",
        flag: true,
        unit: "1",
        default: Value::Int(0),
        kind: Kind::Int {
            min: 0,
            max: i64::MAX as u64,
        },
        doc: "seed of the sample pattern",
        get: |s| Value::Int(s.gather.seed),
        put: |s, v| {
            if let Value::Int(n) = v {
                s.gather.seed = n;
            }
        },
        explain: None,
    },
    Parameter {
        key: "gather.min_distance",
        name: "min-distance",
        flag: true,
        unit: "metres",
        default: Value::Absent,
        kind: Kind::OptionalReal(Interval {
            min: 0.0,
            min_open: true,
            max: f32::INFINITY,
            max_open: true,
        }),
        doc: "singularity guard: the distance below which |x - x_p|^2 is clamped",
        get: |s| match s.gather.guard {
            SingularityGuard::None => Value::Absent,
            SingularityGuard::MinDistance(d) => Value::Real(d),
        },
        put: |s, v| {
            s.gather.guard = match v {
                Value::Real(d) => SingularityGuard::MinDistance(d),
                _ => SingularityGuard::None,
            }
        },
        explain: None,
    },
    Parameter {
        key: "shadow.constant_bias",
        name: "constant-bias",
        flag: false,
        unit: "texel widths",
        default: Value::Real(1.0),
        kind: Kind::Real(at_least(0.0)),
        doc: "constant part of the shadow map's depth bias",
        get: |s| Value::Real(s.shadow.constant_bias),
        put: |s, v| s.shadow.constant_bias = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "shadow.slope_bias",
        name: "slope-bias",
        flag: false,
        unit: "texel widths per unit of tan(theta)",
        default: Value::Real(1.0),
        kind: Kind::Real(at_least(0.0)),
        doc: "slope-scaled part of the depth bias",
        get: |s| Value::Real(s.shadow.slope_bias),
        put: |s, v| s.shadow.slope_bias = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "shadow.normal_offset",
        name: "normal-offset",
        flag: false,
        unit: "texel widths",
        default: Value::Real(1.0),
        kind: Kind::Real(at_least(0.0)),
        doc: "offset of the shadow lookup along the receiver's normal",
        get: |s| Value::Real(s.shadow.normal_offset),
        put: |s, v| s.shadow.normal_offset = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "shadow.pcf_radius",
        name: "pcf-radius",
        flag: false,
        unit: "texels",
        default: Value::Int(0),
        kind: Kind::Int { min: 0, max: 16 },
        doc: "percentage-closer filtering radius",
        get: |s| Value::Int(u64::from(s.shadow.pcf_radius)),
        put: |s, v| s.shadow.pcf_radius = as_u32(v),
        explain: None,
    },
    Parameter {
        key: "interpolation.factor",
        name: "interp-factor",
        flag: false,
        unit: "pixels",
        default: Value::Int(4),
        kind: Kind::Int {
            min: 1,
            max: MAX_INTERPOLATION_FACTOR as u64,
        },
        doc: "one low-resolution gather sample per factor x factor pixels",
        get: |s| Value::Int(u64::from(s.interpolation.factor)),
        put: |s, v| s.interpolation.factor = as_u32(v),
        explain: None,
    },
    Parameter {
        key: "interpolation.normal_threshold",
        name: "interp-normal",
        flag: false,
        unit: "degrees",
        default: Value::Real(25.0),
        kind: Kind::Real(Interval {
            min: 0.0,
            min_open: false,
            max: 180.0,
            max_open: false,
        }),
        doc: "largest angle between a pixel's and a sample's normals",
        get: |s| Value::Real(s.interpolation.normal_threshold_degrees),
        put: |s, v| s.interpolation.normal_threshold_degrees = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "interpolation.distance_threshold",
        name: "interp-distance",
        flag: false,
        unit: "a fraction of the scene's bounding-box diagonal",
        default: Value::Real(0.05),
        kind: Kind::Real(at_least(0.0)),
        doc: "largest distance between a pixel's and a sample's positions",
        get: |s| Value::Real(s.interpolation.distance_threshold),
        put: |s, v| s.interpolation.distance_threshold = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "interpolation.min_suitable",
        name: "interp-min",
        flag: false,
        unit: "samples",
        default: Value::Int(3),
        kind: Kind::Int { min: 1, max: 4 },
        doc: "how many of the four surrounding samples must be suitable to interpolate",
        get: |s| Value::Int(u64::from(s.interpolation.min_suitable)),
        put: |s, v| s.interpolation.min_suitable = as_u32(v),
        explain: None,
    },
    Parameter {
        key: "gltf.luminous_efficacy",
        name: "luminous-efficacy",
        flag: false,
        unit: "lm/W",
        default: Value::Real(683.0),
        kind: Kind::Real(Interval {
            min: 0.0,
            min_open: true,
            max: f32::INFINITY,
            max_open: true,
        }),
        doc: "luminous efficacy that turns a glTF light's candela into W/sr and lux into \
              W/m^2 (divided by it); 683 lm/W is that of 555 nm light, which defines the candela",
        get: |s| Value::Real(s.gltf.luminous_efficacy),
        put: |s, v| s.gltf.luminous_efficacy = as_f32(v),
        explain: None,
    },
    Parameter {
        key: "reference.pixel_filter",
        name: "pixel-filter",
        flag: true,
        unit: "name",
        default: Value::PixelFilter(PixelFilter::Center),
        kind: Kind::PixelFilter,
        doc: "where the ground truth's receivers lie in a pixel: its centre (the G-buffer \
              the RSM gathers at) or, box, over its whole area (as Mitsuba's and pbrt's \
              box-filtered images)",
        get: |s| Value::PixelFilter(s.reference.pixel_filter),
        put: |s, v| {
            if let Value::PixelFilter(p) = v {
                s.reference.pixel_filter = p;
            }
        },
        explain: None,
    },
];

impl Parameter {
    /// The parameter of scene-file key `key`, if there is one.
    pub fn by_key(key: &str) -> Option<&'static Parameter> {
        PARAMETERS.iter().find(|p| p.key == key)
    }

    /// The parameter of command-line name `name` (`rsm-size`, without dashes).
    pub fn by_name(name: &str) -> Option<&'static Parameter> {
        PARAMETERS.iter().find(|p| p.name == name)
    }

    /// The parameter the command-line flag `--FLAG` (`rsm-size`, without dashes)
    /// overrides; `None` when no command offers that flag.
    pub fn by_flag(flag: &str) -> Option<&'static Parameter> {
        Parameter::by_name(flag).filter(|p| p.flag)
    }

    /// The scene file's table (`gather` of `gather.r_max`).
    pub fn table(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(t, _)| t)
    }

    /// The key within its table (`r_max` of `gather.r_max`).
    pub fn field(&self) -> &'static str {
        self.key.split_once('.').map_or(self.key, |(_, f)| f)
    }

    /// Its value in `settings`.
    pub fn get(&self, settings: &Settings) -> Value {
        (self.get)(settings)
    }

    /// Sets it in `settings` after checking `value` ([`Parameter::check`]).
    ///
    /// # Errors
    ///
    /// [`Error::Parameter`] naming the key, when the value is out of range or of the wrong
    /// type.
    pub fn set(&self, settings: &mut Settings, value: Value) -> Result<()> {
        self.check(value)?;
        (self.put)(settings, value);
        Ok(())
    }

    /// Checks a value's type and range; the error names the key and quotes the range:
    /// `0 is out of range 1..=8192 (texels)`.
    ///
    /// # Errors
    ///
    /// [`Error::Parameter`] naming the key.
    pub fn check(&self, value: Value) -> Result<()> {
        let ok = match (self.kind, value) {
            (Kind::Int { min, max }, Value::Int(n)) => (min..=max).contains(&n),
            (Kind::Real(i) | Kind::OptionalReal(i), Value::Real(x)) => i.contains(x),
            (Kind::OptionalReal(_), Value::Absent) => true,
            (Kind::Estimator, Value::Estimator(_)) => true,
            (Kind::PixelFilter, Value::PixelFilter(_)) => true,
            (_, other) => {
                return Err(Error::parameter(
                    self.key,
                    format!("`{other}` is not {}", self.kind_words()),
                ));
            }
        };
        if ok {
            return Ok(());
        }
        let why = self
            .explain
            .and_then(|f| f(value))
            .or_else(|| self.unit_words().map(str::to_owned));
        let why = why.map(|w| format!(" ({w})")).unwrap_or_default();
        Err(Error::parameter(
            self.key,
            format!("{value} is out of range {}{why}", self.kind),
        ))
    }

    /// Parses a value written as text (a command-line value); the range is not checked
    /// here ([`Parameter::check`]). The error is the message alone, for the caller to
    /// name the flag.
    ///
    /// # Errors
    ///
    /// The message, when the text is not a value of the parameter's type.
    pub fn parse(&self, text: &str) -> std::result::Result<Value, String> {
        let text = text.trim();
        match self.kind {
            Kind::Int { .. } => text
                .parse::<u64>()
                .map(Value::Int)
                .map_err(|_| format!("`{text}` is not a non-negative integer")),
            Kind::Real(_) | Kind::OptionalReal(_) => match text.parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(Value::Real(v)),
                _ => Err(format!("`{text}` is not a finite number")),
            },
            Kind::Estimator => Estimator::from_name(text)
                .map(Value::Estimator)
                .ok_or_else(|| {
                    format!(
                        "unknown estimator `{text}`; expected one of {} (exhaustive = \
                         exhaustive-map)",
                        self.kind
                    )
                }),
            Kind::PixelFilter => PixelFilter::from_name(text)
                .map(Value::PixelFilter)
                .ok_or_else(|| {
                    format!(
                        "unknown pixel filter `{text}`; expected one of {}",
                        self.kind
                    )
                }),
        }
    }

    /// `an integer`, `a number`, `an estimator's name`: the type, for messages.
    pub fn kind_words(&self) -> &'static str {
        match self.kind {
            Kind::Int { .. } => "an integer",
            Kind::Real(_) | Kind::OptionalReal(_) => "a number",
            Kind::Estimator => "an estimator's name",
            Kind::PixelFilter => "a pixel filter's name",
        }
    }

    /// The unit as messages quote it; `None` for a pure number or a name.
    fn unit_words(&self) -> Option<&'static str> {
        match self.unit {
            "1" | "name" => None,
            unit => Some(unit),
        }
    }

    /// The text of the command-line help of its flag: the meaning, the unit in brackets,
    /// and the key, default and range it overrides (`Radius of the sampling disc [a
    /// fraction of the map's side]. Overrides gather.r_max; default 0.1; range (0, 2]`).
    pub fn help(&self) -> String {
        let mut doc = self.doc.to_string();
        if let Some(first) = doc.get(..1).map(str::to_ascii_uppercase) {
            doc.replace_range(..1, &first);
        }
        let unit = self
            .unit_words()
            .map(|u| format!(" [{u}]"))
            .unwrap_or_default();
        format!(
            "{doc}{unit}. Overrides {}; default {}; range {}",
            self.key, self.default, self.kind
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
    /// A Hammersley point set mapped onto the disc with the polar pattern's density (as
    /// `unbiased`'s samples, weights `2 pi R^2 u' / K`), with a Cranley-Patterson rotation
    /// per pixel drawn from the seed (`gather::lowdisc`). Its expectation over
    /// seeds is [`Estimator::ExhaustiveDisc`].
    Hammersley,
    /// The Hammersley set of [`Estimator::Hammersley`], rotated per pixel by a tiled
    /// blue-noise value shifted by the seed (`gather::bluenoise`). Its expectation
    /// over seeds is [`Estimator::ExhaustiveDisc`].
    BlueNoise,
    /// Texels of the whole map drawn in proportion to their reflected flux (the sum of its
    /// three channels) from an alias table, weight `1 / (K p)` with the table's exact
    /// per-texel probability `p` (`gather::importance`). Its expectation over
    /// seeds is [`Estimator::ExhaustiveMap`]: no disc, no truncation.
    FluxImportance,
    /// Babylon.js's GIRSM gather: the paper's `xi1^2` weights unnormalised, a rotation per
    /// receiver, texels moved back along their normals (`gather::variants`,
    /// `docs/estimators.md`).
    Babylon,
    /// Fwog's RSM gather: Hammersley points, linear weights, the distance clamped at 1 cm
    /// (`gather::variants`, `docs/estimators.md`).
    Fwog,
}

impl Estimator {
    /// Every estimator, in documentation order.
    pub const ALL: [Estimator; 9] = [
        Estimator::Paper,
        Estimator::Unbiased,
        Estimator::ExhaustiveDisc,
        Estimator::ExhaustiveMap,
        Estimator::Hammersley,
        Estimator::BlueNoise,
        Estimator::FluxImportance,
        Estimator::Babylon,
        Estimator::Fwog,
    ];

    /// The name used in scene files, on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            Estimator::Paper => "paper",
            Estimator::Unbiased => "unbiased",
            Estimator::ExhaustiveDisc => "exhaustive-disc",
            Estimator::ExhaustiveMap => "exhaustive-map",
            Estimator::Hammersley => "hammersley",
            Estimator::BlueNoise => "blue-noise",
            Estimator::FluxImportance => "flux-importance",
            Estimator::Babylon => "babylon",
            Estimator::Fwog => "fwog",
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

    /// Whether this estimator samples (its result depends on the seed and the sample
    /// count): every estimator but the two exhaustive sums.
    pub fn is_sampled(self) -> bool {
        !matches!(self, Estimator::ExhaustiveDisc | Estimator::ExhaustiveMap)
    }

    /// Whether this estimator reads the one sample pattern shared by every receiver
    /// ([`crate::gather::SamplePattern`], the export's `pattern.bin`): `paper` and
    /// `unbiased`. The other sampled estimators draw their own samples (per pixel, or a
    /// published variant's own pattern and weights).
    pub fn uses_shared_pattern(self) -> bool {
        matches!(self, Estimator::Paper | Estimator::Unbiased)
    }
}

impl std::fmt::Display for Estimator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Where the ground truth's receivers lie within a pixel (`reference.pixel_filter`).
///
/// The RSM gathers at the G-buffer's pixel centres, so a reference at the same points is
/// the one to judge an RSM against. Other renderers average each pixel over its area
/// (Mitsuba 3's and pbrt-v4's box filter); at geometric edges, where one pixel sees
/// several surfaces, the two differ, and a reference meant to be compared with theirs
/// must average too.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum PixelFilter {
    /// The receiver is the point the pixel's centre sees (the camera G-buffer's). Default.
    #[default]
    Center,
    /// Each sample's receiver is the first hit of its own camera ray through a uniformly
    /// jittered point of the pixel's square: the references are averages over the pixel's
    /// area (a box filter of one pixel's width), a sample whose ray escapes counting zero.
    Box,
}

impl PixelFilter {
    /// Every filter, in documentation order.
    pub const ALL: [PixelFilter; 2] = [PixelFilter::Center, PixelFilter::Box];

    /// The name used in scene files, on the command line and in outputs.
    pub fn name(self) -> &'static str {
        match self {
            PixelFilter::Center => "center",
            PixelFilter::Box => "box",
        }
    }

    /// Parses a name written by [`PixelFilter::name`].
    pub fn from_name(name: &str) -> Option<PixelFilter> {
        PixelFilter::ALL.into_iter().find(|p| p.name() == name)
    }
}

impl std::fmt::Display for PixelFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Parameters of the path-traced ground truth that the scene file can set.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceSettings {
    /// Where the receivers lie within a pixel. Declared as `reference.pixel_filter`.
    pub pixel_filter: PixelFilter,
}

impl Default for ReferenceSettings {
    fn default() -> Self {
        Settings::declared().reference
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
    /// map; with a point light at most `rsm::cube::MAX_CUBE_FACE_SIZE`).
    /// Declared as `rsm.size` in [`PARAMETERS`] (default, range).
    pub size: u32,
}

impl Default for RsmSettings {
    fn default() -> Self {
        Settings::declared().rsm
    }
}

/// Parameters of the gather pass (pass 2).
#[derive(Clone, Debug, PartialEq)]
pub struct GatherSettings {
    /// Samples per receiver for the sampled estimators. Declared as `gather.samples`
    /// (the default is the paper's).
    pub samples: u32,
    /// Radius of the sampling disc as a fraction of the map's side (texture coordinates).
    /// Declared as `gather.r_max`.
    pub r_max: f32,
    /// The estimator. Declared as `gather.estimator`.
    pub estimator: Estimator,
    /// Seed of the sample pattern; the pattern is a pure function of it. Declared as
    /// `gather.seed`.
    pub seed: u64,
    /// The singularity guard. Declared as `gather.min_distance` (absent: no guard).
    pub guard: SingularityGuard,
}

impl Default for GatherSettings {
    fn default() -> Self {
        Settings::declared().gather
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
    /// Constant part of the depth bias, in texel widths. Declared as
    /// `shadow.constant_bias`.
    pub constant_bias: f32,
    /// Slope-scaled part of the depth bias, in texel widths per unit of `tan(theta)`.
    /// Declared as `shadow.slope_bias`.
    pub slope_bias: f32,
    /// Offset of the lookup point along the receiver's normal, in texel widths. Declared
    /// as `shadow.normal_offset`.
    pub normal_offset: f32,
    /// Percentage-closer filtering radius in texels: the visibility is the mean over the
    /// `(2 r + 1)^2` texels around the receiver's (0: a single lookup). Declared as
    /// `shadow.pcf_radius`.
    pub pcf_radius: u32,
}

impl Default for ShadowSettings {
    fn default() -> Self {
        Settings::declared().shadow
    }
}

/// All pipeline parameters that are not part of the scene's geometry, camera or lights.
/// Each field is declared (key, unit, default, range, doc) in [`PARAMETERS`], and its
/// `Default` is the declared defaults.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// The RSM pass.
    pub rsm: RsmSettings,
    /// The gather pass.
    pub gather: GatherSettings,
    /// The shadow-mapped direct light.
    pub shadow: ShadowSettings,
    /// Screen-space interpolation of the gather (`gather::interpolate`).
    pub interpolation: InterpolationSettings,
    /// Reading glTF files ([`crate::scene::gltf`]): the units of their lights.
    pub gltf: GltfSettings,
    /// The path-traced ground truth.
    pub reference: ReferenceSettings,
}

/// The parameters of reading glTF files: the conversion of `KHR_lights_punctual`'s
/// photometric units. The scene loader applies it to each glTF light as it loads the scene
/// (a scene file's `[gltf]` table; a glTF file loaded directly uses the default).
#[derive(Clone, Debug, PartialEq)]
pub struct GltfSettings {
    /// Luminous efficacy, lm/W: a glTF light's candela become `cd / luminous_efficacy`
    /// W/sr, its lux `lx / luminous_efficacy` W/m^2. Default 683.
    pub luminous_efficacy: f32,
}

impl Settings {
    /// Checks every parameter's range ([`Parameter::check`], in the order of
    /// [`PARAMETERS`]); the error names the key (`gather.r_max`).
    pub fn validate(&self) -> Result<()> {
        PARAMETERS.iter().try_for_each(|p| p.check(p.get(self)))
    }

    /// The parameters that `include` accepts as JSON, one object per table keyed by the
    /// key's field (`{"gather": {"r_max": 0.1, ...}}`; values as [`Value::json`]): the
    /// form every output quotes them in.
    pub fn json(&self, include: impl Fn(&Parameter) -> bool) -> serde_json::Value {
        let mut out = serde_json::Map::new();
        for p in PARAMETERS.iter().filter(|p| include(p)) {
            let table = out
                .entry(p.table())
                .or_insert_with(|| serde_json::Value::Object(serde_json::Map::new()));
            if let Some(t) = table.as_object_mut() {
                t.insert(p.field().to_owned(), p.get(self).json());
            }
        }
        serde_json::Value::Object(out)
    }

    /// The declared defaults ([`Parameter::default`]), from which every `Default` of the
    /// settings' types is taken.
    fn declared() -> Settings {
        let mut s = Settings {
            rsm: RsmSettings { size: 0 },
            gather: GatherSettings {
                samples: 0,
                r_max: 0.0,
                estimator: Estimator::Unbiased,
                seed: 0,
                guard: SingularityGuard::None,
            },
            shadow: ShadowSettings {
                constant_bias: 0.0,
                slope_bias: 0.0,
                normal_offset: 0.0,
                pcf_radius: 0,
            },
            interpolation: InterpolationSettings {
                factor: 0,
                normal_threshold_degrees: 0.0,
                distance_threshold: 0.0,
                min_suitable: 0,
            },
            gltf: GltfSettings {
                luminous_efficacy: 0.0,
            },
            reference: ReferenceSettings {
                pixel_filter: PixelFilter::Center,
            },
        };
        for p in &PARAMETERS {
            (p.put)(&mut s, p.default);
        }
        s
    }
}

impl Default for Settings {
    fn default() -> Self {
        Settings::declared()
    }
}

/// The largest low-resolution factor accepted by [`InterpolationSettings::factor`].
pub const MAX_INTERPOLATION_FACTOR: u32 = 1024;

/// Parameters of the screen-space interpolation of the gather (the paper's speed-up; see
/// `gather::interpolate` for the method).
///
/// The indirect irradiance is gathered at one low-resolution sample per `factor x factor`
/// pixels; every other pixel interpolates it from the (up to) four surrounding samples that
/// are *suitable* for it (normal within `normal_threshold_degrees`, position within
/// `distance_threshold` times the scene's diagonal), and is gathered fully when fewer than
/// `min_suitable` of them are.
#[derive(Clone, Debug, PartialEq)]
pub struct InterpolationSettings {
    /// The low-resolution factor `k`, in pixels: the samples are the pixels `(k a, k b)`
    /// (plus the last column and row); 4 makes 1/16 of the pixels samples, `1` every
    /// pixel, so that the interpolated image equals the full gather exactly. Declared as
    /// `interpolation.factor`.
    pub factor: u32,
    /// A sample is suitable for a pixel when the angle between their normals is at most
    /// this, in degrees. Declared as `interpolation.normal_threshold`.
    pub normal_threshold_degrees: f32,
    /// A sample is suitable for a pixel when their world positions are at most
    /// `distance_threshold * d` apart, where `d` is the diagonal of the scene's bounding
    /// box (a fraction, no unit). Declared as `interpolation.distance_threshold`. The
    /// default, 0.05: for the Cornell box (d = 0.96 m) 4.8 cm,
    /// more than the world footprint of a 4x4-pixel cell even on the walls the camera sees
    /// at grazing angles, at 640x360 and above, and well below the depth steps at the
    /// blocks' silhouettes (tens of centimetres; where faces meet at an angle the normal
    /// test decides). Measured on the Cornell box with factor 4 and 25 degrees: 0.02
    /// recomputes 39% of the pixels at 640x360 (the grazing floor, ceiling and side walls)
    /// and 7.1% at 1280x720; 0.05 recomputes 9.5% and 3.8% (essentially the silhouettes and
    /// the room's edges), with the error against the full gather within 2% of 0.02's at
    /// 1280x720.
    pub distance_threshold: f32,
    /// How many of the four surrounding samples must be suitable for a pixel to be
    /// interpolated (from the suitable ones, with renormalised bilinear weights); with fewer
    /// it is gathered fully. Declared as `interpolation.min_suitable` (the default is
    /// the paper's).
    pub min_suitable: u32,
}

impl Default for InterpolationSettings {
    fn default() -> Self {
        Settings::declared().interpolation
    }
}

impl InterpolationSettings {
    /// Checks every parameter's range, as [`Settings::validate`] does; the error names
    /// the key (`interpolation.factor`, ...).
    pub fn validate(&self) -> Result<()> {
        let s = Settings {
            interpolation: self.clone(),
            ..Settings::default()
        };
        PARAMETERS
            .iter()
            .filter(|p| p.table() == "interpolation")
            .try_for_each(|p| p.check(p.get(&s)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The values just inside and just outside each bound of a parameter's range.
    fn probes(kind: Kind) -> (Vec<Value>, Vec<Value>) {
        match kind {
            Kind::Int { min, max } => {
                let mut outside = vec![Value::Int(max + 1)];
                if min > 0 {
                    outside.push(Value::Int(min - 1));
                }
                (vec![Value::Int(min), Value::Int(max)], outside)
            }
            Kind::Real(i) | Kind::OptionalReal(i) => {
                let (inside_min, outside_min) = if i.min_open {
                    (i.min.next_up(), i.min)
                } else {
                    (i.min, i.min.next_down())
                };
                let (inside_max, outside_max) = if i.max == f32::INFINITY {
                    (f32::MAX, f32::INFINITY)
                } else if i.max_open {
                    (i.max.next_down(), i.max)
                } else {
                    (i.max, i.max.next_up())
                };
                let mut inside = vec![Value::Real(inside_min), Value::Real(inside_max)];
                if matches!(kind, Kind::OptionalReal(_)) {
                    inside.push(Value::Absent);
                }
                let outside = [outside_min, outside_max, f32::NAN, f32::NEG_INFINITY]
                    .map(Value::Real)
                    .to_vec();
                (inside, outside)
            }
            Kind::Estimator => (Estimator::ALL.map(Value::Estimator).to_vec(), vec![]),
            Kind::PixelFilter => (PixelFilter::ALL.map(Value::PixelFilter).to_vec(), vec![]),
        }
    }

    /// The declared range is exactly the range [`Settings::validate`] enforces: just
    /// inside each bound passes, just outside fails naming the key, for every parameter.
    #[test]
    fn validate_enforces_exactly_the_declared_ranges() {
        assert!(Settings::default().validate().is_ok());
        for p in &PARAMETERS {
            let (inside, outside) = probes(p.kind);
            for v in inside {
                let mut s = Settings::default();
                (p.put)(&mut s, v);
                assert!(s.validate().is_ok(), "{} = {v}", p.key);
                assert!(p.set(&mut Settings::default(), v).is_ok());
            }
            for v in outside {
                let mut s = Settings::default();
                (p.put)(&mut s, v);
                match s.validate() {
                    Err(Error::Parameter { field, message }) => {
                        assert_eq!(field, p.key, "{v}");
                        assert!(message.contains(&p.kind.to_string()), "{message}");
                    }
                    other => panic!("{} = {v}: {other:?}", p.key),
                }
                let mut s = Settings::default();
                assert!(p.set(&mut s, v).is_err(), "{} = {v}", p.key);
                assert_eq!(s, Settings::default(), "a refused value is not stored");
            }
            // A value of another type is refused, naming the key.
            let mut s = Settings::default();
            let wrong = match p.kind {
                Kind::Estimator => Value::Int(1),
                _ => Value::Estimator(Estimator::Paper),
            };
            assert!(matches!(
                p.set(&mut s, wrong),
                Err(Error::Parameter { field, .. }) if field == p.key
            ));
        }
    }

    /// Each parameter's getter reads the field its setter writes, and no other: a value
    /// inside the range set on one parameter is read back from it alone.
    #[test]
    fn each_parameter_reads_and_writes_its_own_field() {
        for p in &PARAMETERS {
            let (inside, _) = probes(p.kind);
            let v = inside
                .into_iter()
                .find(|v| *v != p.default)
                .expect("a value other than the default");
            let mut s = Settings::default();
            p.set(&mut s, v).expect("inside the range");
            assert_eq!(p.get(&s), v, "{}", p.key);
            for q in PARAMETERS.iter().filter(|q| q.key != p.key) {
                assert_eq!(q.get(&s), q.default, "{} moved {}", p.key, q.key);
            }
        }
    }

    /// The defaults, written out once more by hand (the brute-force twin of the table).
    #[test]
    fn declared_defaults_are_the_documented_ones() {
        let d = Settings::default();
        assert_eq!(d.rsm.size, 256);
        assert_eq!(d.gather.samples, 400);
        assert_eq!(d.gather.r_max, 0.1);
        assert_eq!(d.gather.estimator, Estimator::Unbiased);
        assert_eq!(d.gather.seed, 0);
        assert_eq!(d.gather.guard, SingularityGuard::None);
        assert_eq!(
            (
                d.shadow.constant_bias,
                d.shadow.slope_bias,
                d.shadow.normal_offset
            ),
            (1.0, 1.0, 1.0)
        );
        assert_eq!(d.shadow.pcf_radius, 0);
        let i = &d.interpolation;
        assert_eq!(
            (
                i.factor,
                i.normal_threshold_degrees,
                i.distance_threshold,
                i.min_suitable
            ),
            (4, 25.0, 0.05, 3)
        );
        assert_eq!(RsmSettings::default(), d.rsm);
        assert_eq!(GatherSettings::default(), d.gather);
        assert_eq!(ShadowSettings::default(), d.shadow);
        assert_eq!(InterpolationSettings::default(), d.interpolation);
        for p in &PARAMETERS {
            assert!(p.check(p.default).is_ok(), "{}", p.key);
        }
    }

    /// The ranges the rest of the program relies on are the declared ones, and every
    /// integer range fits the field's type.
    #[test]
    fn declared_ranges_are_the_limits() {
        let int = |key| match Parameter::by_key(key).map(|p| p.kind) {
            Some(Kind::Int { min, max }) => (min, max),
            other => panic!("{key}: {other:?}"),
        };
        assert_eq!(int("rsm.size"), (1, u64::from(MAX_RSM_SIZE)));
        assert_eq!(int("gather.samples"), (1, u64::from(MAX_SAMPLES)));
        assert_eq!(int("gather.seed"), (0, i64::MAX as u64));
        assert_eq!(int("shadow.pcf_radius"), (0, 16));
        assert_eq!(
            int("interpolation.factor"),
            (1, u64::from(MAX_INTERPOLATION_FACTOR))
        );
        assert_eq!(int("interpolation.min_suitable"), (1, 4));
        for p in PARAMETERS.iter().filter(|p| p.key != "gather.seed") {
            if let Kind::Int { max, .. } = p.kind {
                assert!(max < u64::from(u32::MAX), "{}", p.key);
            }
        }
    }

    /// Keys, names and flags are unique; flags find their parameters; the help quotes
    /// the key, the default and the range.
    #[test]
    fn names_are_unique_and_flags_find_their_parameters() {
        for (i, p) in PARAMETERS.iter().enumerate() {
            for q in &PARAMETERS[..i] {
                assert_ne!(p.key, q.key);
                assert_ne!(p.name, q.name);
            }
            assert_eq!(Parameter::by_key(p.key).map(|q| q.key), Some(p.key));
            assert_eq!(Parameter::by_name(p.name).map(|q| q.key), Some(p.key));
            assert_eq!(
                Parameter::by_flag(p.name).map(|q| q.key),
                p.flag.then_some(p.key)
            );
            assert_eq!(format!("{}.{}", p.table(), p.field()), p.key);
            let help = p.help();
            assert!(help.contains(p.key), "{help}");
            assert!(help.contains(&format!("default {}", p.default)), "{help}");
            assert!(help.contains(&p.kind.to_string()), "{help}");
        }
        assert_eq!(
            Parameter::by_flag("r-max").map(|p| p.key),
            Some("gather.r_max")
        );
        assert_eq!(Parameter::by_flag("interp-factor").map(|p| p.key), None);
        assert_eq!(
            Parameter::by_key("gather.r_max")
                .map(Parameter::help)
                .as_deref(),
            Some(
                "Radius of the sampling disc [a fraction of the map's side]. Overrides \
                 gather.r_max; default 0.1; range (0, 2]"
            )
        );
    }

    /// The range errors' wording: the value, the range, and the unit or the memory.
    #[test]
    fn range_errors_quote_the_value_the_range_and_the_unit() {
        let message = |key: &str, v: Value| match Parameter::by_key(key).map(|p| p.check(v)) {
            Some(Err(Error::Parameter { message, .. })) => message,
            other => panic!("{key}: {other:?}"),
        };
        assert_eq!(
            message("rsm.size", Value::Int(0)),
            "0 is out of range 1..=8192 (texels)"
        );
        assert_eq!(
            message("rsm.size", Value::Int(100_000)),
            "100000 is out of range 1..=8192 (a 100000x100000 RSM would need 894.1 GiB)"
        );
        assert_eq!(
            message("gather.r_max", Value::Real(0.0)),
            "0 is out of range (0, 2] (a fraction of the map's side)"
        );
        assert_eq!(
            message("gather.seed", Value::Int(u64::MAX)),
            "18446744073709551615 is out of range 0..=2^63-1"
        );
        assert_eq!(
            message("shadow.slope_bias", Value::Real(f32::NAN)),
            "NaN is out of range [0, infinity) (texel widths per unit of tan(theta))"
        );
    }

    /// The JSON of the settings: every declared key of the tables asked for, with its value.
    #[test]
    fn json_holds_each_key_of_the_tables_asked_for() {
        let mut s = Settings::default();
        s.gather.guard = SingularityGuard::MinDistance(0.25);
        let j = s.json(|p| ["rsm", "gather"].contains(&p.table()));
        assert_eq!(j["rsm"]["size"], 256);
        assert_eq!(j["gather"]["r_max"], serde_json::json!(0.1f32));
        assert_eq!(j["gather"]["estimator"], "unbiased");
        assert_eq!(j["gather"]["min_distance"], 0.25);
        assert!(j.get("shadow").is_none());
        let j = Settings::default().json(|p| p.table() == "gather");
        assert_eq!(j["gather"]["min_distance"], 0.0);
        assert_eq!(j["gather"].as_object().map(|o| o.len()), Some(5));
    }
}
