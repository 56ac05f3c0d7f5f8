//! Parameter sweeps of the error study: how each error term moves with the gather, RSM and
//! interpolation parameters.
//!
//! A sweep varies any of the parameters of [`Parameter`] over lists of values and runs the
//! error study ([`crate::study::decomposition`]) at every point of their cartesian
//! product. What a point's parameters cannot change is computed once: the references `T`
//! and `U` and the ray-traced direct light (they depend on the scene, the camera, the
//! lights and the singularity guard only) for the whole sweep; the RSMs, the shadow-mapped
//! direct light and `D` once per RSM size; `Dr` once per (RSM size, `r_max`); `S` once per
//! gather setting; `I` once per gather and interpolation setting. The points are visited
//! in that order (RSM size slowest, interpolation fastest), each list in the order given.
//!
//! The results: one [`SweepRow`] per point (its parameters, every error term's metrics,
//! each stage's time), written to `sweep.csv` ([`csv_text`], [`parse_csv`]), and plots
//! ([`plots`]): each error term's relative MSE against each numeric swept parameter on
//! log-log axes with the fitted convergence slope, and the error against the time taken.
//!
//! # The noise floor
//!
//! `T` and `U` are Monte Carlo estimates, so a term measured against them cannot be
//! measured below their own noise. Each term carries, besides the standard error of its
//! mean ([`TermMetrics::noise_floor`]), the part of its relative MSE and RMSE that the
//! references' noise alone accounts for ([`SweepTerm::relative_mse_floor`],
//! [`SweepTerm::rmse_floor`]): with `se_a`, `se_b` the per-pixel standard errors of the
//! term's two images (zero for the deterministic RSM quantities),
//! `mean((se_a^2 + se_b^2) / (b^2 + eps))` and `sqrt(mean(se_a^2 + se_b^2))` over the
//! covered pixels' channels. The plots draw it as a horizontal line.

use std::fmt::Write as _;
use std::time::Instant;

use crate::error::{Error, Result};
use crate::image::Image;
use crate::progress::Progress;
use crate::scene::{Light, Scene};
/// A parameter's value (the settings' [`settings::Value`]).
pub use crate::settings::Value;
use crate::settings::{self, Estimator, Kind, Settings};
use crate::study::decomposition::{
    InterpolatedSum, LightSum, RsmStage, StudyImages, StudyMetrics, StudySettings, TermMetrics,
    Timed, references,
};
use crate::study::plot::{self, HLine, Plot, Series};

/// A parameter a sweep can vary, named as on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// `samples`: gather samples per receiver ([`crate::settings::GatherSettings::samples`]).
    Samples,
    /// `rsm-size`: the RSM's side in texels ([`crate::settings::RsmSettings::size`]).
    RsmSize,
    /// `r-max`: the sampling disc's radius, a fraction of the map's side.
    RMax,
    /// `estimator`: any sampled estimator (`paper`, `unbiased`, `babylon`, `fwog`, ...;
    /// the exhaustive ones are `Dr` and `D`, computed at every point anyway).
    Estimator,
    /// `seed`: the sample pattern's seed. Plots average over it.
    Seed,
    /// `interp-factor`: the interpolation's low-resolution factor, pixels.
    InterpFactor,
    /// `interp-normal`: the interpolation's normal threshold, degrees.
    InterpNormal,
    /// `interp-distance`: the interpolation's distance threshold, a fraction of the scene's
    /// diagonal.
    InterpDistance,
    /// `interp-min`: how many of the four surrounding samples must be suitable.
    InterpMin,
}

/// Which cached stage a parameter invalidates, slowest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Level {
    Rsm,
    Disc,
    Sampled,
    Interpolated,
}

impl Parameter {
    /// Every parameter, in the order of the CSV's columns.
    pub const ALL: [Parameter; 9] = [
        Parameter::Samples,
        Parameter::RsmSize,
        Parameter::RMax,
        Parameter::Estimator,
        Parameter::Seed,
        Parameter::InterpFactor,
        Parameter::InterpNormal,
        Parameter::InterpDistance,
        Parameter::InterpMin,
    ];

    /// Its declaration: key, name, unit, default, range ([`settings::PARAMETERS`]).
    pub fn declared(self) -> &'static settings::Parameter {
        let key = match self {
            Parameter::Samples => "gather.samples",
            Parameter::RsmSize => "rsm.size",
            Parameter::RMax => "gather.r_max",
            Parameter::Estimator => "gather.estimator",
            Parameter::Seed => "gather.seed",
            Parameter::InterpFactor => "interpolation.factor",
            Parameter::InterpNormal => "interpolation.normal_threshold",
            Parameter::InterpDistance => "interpolation.distance_threshold",
            Parameter::InterpMin => "interpolation.min_suitable",
        };
        // Every key above is declared (a test checks it); the first entry stands in
        // should one not be, rather than a panic.
        settings::Parameter::by_key(key).unwrap_or(&settings::PARAMETERS[0])
    }

    /// The name on the command line (`rsm-size`, ...): the declared one.
    pub fn name(self) -> &'static str {
        self.declared().name
    }

    /// The CSV column's name (the name with `_` for `-`).
    pub fn column(self) -> String {
        self.name().replace('-', "_")
    }

    /// Parses a name written by [`Parameter::name`] (or [`Parameter::column`]).
    pub fn from_name(name: &str) -> Option<Parameter> {
        Parameter::ALL
            .into_iter()
            .find(|p| p.name() == name || p.column() == name)
    }

    /// Whether its values are numbers (which the plots put on an axis).
    pub fn is_numeric(self) -> bool {
        self != Parameter::Estimator
    }

    fn level(self) -> Level {
        match self {
            Parameter::RsmSize => Level::Rsm,
            Parameter::RMax => Level::Disc,
            Parameter::Samples | Parameter::Estimator | Parameter::Seed => Level::Sampled,
            _ => Level::Interpolated,
        }
    }

    /// Parses one value as its declaration does ([`settings::Parameter::parse`]; without
    /// range checks: [`Parameter::apply`] and [`Settings::validate`] check those), only
    /// the sampled estimators for `estimator`. Errors name `--vary NAME`.
    pub fn parse(self, text: &str) -> Result<Value> {
        let field = || format!("--vary {}", self.name());
        match self.declared().parse(text) {
            Ok(Value::Estimator(e)) if !e.is_sampled() => Err(Error::parameter(
                field(),
                format!(
                    "`{}` is not a sampled estimator; expected one of {} (the \
                     exhaustive sums are Dr and D, computed at every point)",
                    e.name(),
                    sampled_names()
                ),
            )),
            Ok(v) => Ok(v),
            Err(_) if self == Parameter::Estimator => Err(Error::parameter(
                field(),
                format!(
                    "unknown estimator `{}`; expected one of {}",
                    text.trim(),
                    sampled_names()
                ),
            )),
            Err(message) => Err(Error::parameter(field(), message)),
        }
    }

    /// Sets this parameter of `settings` to `value`, range-checked by its declaration
    /// (an integer stands for itself as a real). Errors name `--vary NAME`.
    pub fn apply(self, settings: &mut Settings, value: Value) -> Result<()> {
        let p = self.declared();
        let value = match (p.kind, value) {
            (Kind::Real(_) | Kind::OptionalReal(_), Value::Int(n)) => Value::Real(n as f32),
            _ => value,
        };
        p.set(settings, value).map_err(|e| {
            Error::parameter(format!("--vary {}", self.name()), format!("{value}: {e}"))
        })
    }

    /// This parameter's value in `settings`.
    pub fn get(self, settings: &Settings) -> Value {
        self.declared().get(settings)
    }
}

/// One varied parameter and its values, in order.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// The parameter.
    pub parameter: Parameter,
    /// Its values (at least one).
    pub values: Vec<Value>,
}

impl Vary {
    /// Parses `NAME=V1,V2,...` (the command line's `--vary`). Errors name the parameter.
    pub fn parse(spec: &str) -> Result<Vary> {
        let Some((name, list)) = spec.split_once('=') else {
            return Err(Error::parameter(
                "--vary",
                format!("`{spec}` is not NAME=V1,V2,...; {}", names_hint()),
            ));
        };
        let name = name.trim();
        let parameter = Parameter::from_name(name).ok_or_else(|| {
            Error::parameter(
                format!("--vary {name}"),
                format!("unknown parameter `{name}`; {}", names_hint()),
            )
        })?;
        let values = list
            .split(',')
            .filter(|v| !v.trim().is_empty())
            .map(|v| parameter.parse(v))
            .collect::<Result<Vec<_>>>()?;
        if values.is_empty() {
            return Err(Error::parameter(
                format!("--vary {name}"),
                "no values given",
            ));
        }
        Ok(Vary { parameter, values })
    }
}

/// The sampled estimators' names, comma-separated.
fn sampled_names() -> String {
    let names: Vec<&str> = Estimator::ALL
        .iter()
        .filter(|e| e.is_sampled())
        .map(|e| e.name())
        .collect();
    names.join(", ")
}

fn names_hint() -> String {
    let names: Vec<&str> = Parameter::ALL.iter().map(|p| p.name()).collect();
    format!("expected one of {}", names.join(", "))
}

/// The parameters of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSettings {
    /// The study's settings (the references' samples per pixel and seed, the relative
    /// MSE's `eps`, progress bars).
    pub study: StudySettings,
    /// The varied parameters; each appears at most once. Empty: the scene's settings
    /// alone (one point).
    pub varies: Vec<Vary>,
}

/// One point of a sweep: the parameters varied and the full settings.
#[derive(Clone, Debug, PartialEq)]
pub struct Configuration {
    /// The varied parameters' values, in the order of [`SweepSettings::varies`].
    pub values: Vec<(Parameter, Value)>,
    /// The scene's settings with those values applied.
    pub settings: Settings,
}

/// Every point of the sweep in the order it is computed (see the module documentation);
/// every point's settings validated, the RSM side also against the cube maps of the point
/// lights among `lights` (`rsm::cube::check_size`). Errors name the parameter
/// (`--vary rsm-size`).
pub fn configurations(
    base: &Settings,
    lights: &[Light],
    varies: &[Vary],
) -> Result<Vec<Configuration>> {
    for (k, v) in varies.iter().enumerate() {
        if varies[..k].iter().any(|w| w.parameter == v.parameter) {
            return Err(Error::parameter(
                format!("--vary {}", v.parameter.name()),
                "given twice; give all its values in one --vary",
            ));
        }
        for &value in &v.values {
            let mut s = base.clone();
            v.parameter.apply(&mut s, value)?;
            s.validate()
                .and_then(|()| crate::rsm::cube::check_size(lights, s.rsm.size))
                .map_err(|e| {
                    Error::parameter(
                        format!("--vary {}", v.parameter.name()),
                        format!("{value}: {e}"),
                    )
                })?;
        }
    }
    // The order of computation: slowest level first, stable within a level.
    let mut order: Vec<usize> = (0..varies.len()).collect();
    order.sort_by_key(|&k| varies[k].parameter.level());
    let mut out = Vec::new();
    let mut index = vec![0usize; varies.len()];
    loop {
        let mut settings = base.clone();
        let mut values = Vec::with_capacity(varies.len());
        for (k, v) in varies.iter().enumerate() {
            let value = v.values[index[k]];
            v.parameter.apply(&mut settings, value)?;
            values.push((v.parameter, value));
        }
        settings.validate()?;
        out.push(Configuration { values, settings });
        // Advance the odometer, fastest (last in `order`) first.
        let mut carried = true;
        for &k in order.iter().rev() {
            index[k] += 1;
            if index[k] < varies[k].values.len() {
                carried = false;
                break;
            }
            index[k] = 0;
        }
        if carried {
            break;
        }
    }
    Ok(out)
}

/// Wall-clock seconds of each stage for one point. A stage reused from an earlier point
/// reports the time it took when it was computed (the cost of that point's parameters),
/// so that every row states its own cost.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageSeconds {
    /// The ray-traced direct light (the same in every row).
    pub direct_traced: f64,
    /// `U` (the same in every row).
    pub u: f64,
    /// `T` (the same in every row).
    pub t: f64,
    /// Rendering the RSMs.
    pub rsm: f64,
    /// The shadow-mapped direct light.
    pub direct: f64,
    /// `D`.
    pub d: f64,
    /// `Dr`.
    pub dr: f64,
    /// `S`.
    pub s: f64,
    /// `I`.
    pub i: f64,
    /// The metrics (FLIP included).
    pub metrics: f64,
}

impl StageSeconds {
    const NAMES: [&'static str; 10] = [
        "direct_traced",
        "u",
        "t",
        "rsm",
        "direct",
        "d",
        "dr",
        "s",
        "i",
        "metrics",
    ];

    fn values(&self) -> [f64; 10] {
        [
            self.direct_traced,
            self.u,
            self.t,
            self.rsm,
            self.direct,
            self.d,
            self.dr,
            self.s,
            self.i,
            self.metrics,
        ]
    }

    fn from_values(v: [f64; 10]) -> StageSeconds {
        StageSeconds {
            direct_traced: v[0],
            u: v[1],
            t: v[2],
            rsm: v[3],
            direct: v[4],
            d: v[5],
            dr: v[6],
            s: v[7],
            i: v[8],
            metrics: v[9],
        }
    }

    /// The cost of the sampled RSM `S`: rendering the RSMs plus the gather, seconds.
    pub fn sampled_cost(&self) -> f64 {
        self.rsm + self.s
    }

    /// The cost of the interpolated RSM `I`: rendering the RSMs plus the interpolated
    /// gather, seconds.
    pub fn interpolated_cost(&self) -> f64 {
        self.rsm + self.i
    }
}

/// One error term of one point, with the references' noise floor.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepTerm {
    /// The study's metrics of the term.
    pub metrics: TermMetrics,
    /// The part of the relative MSE the references' noise accounts for (see the module
    /// documentation); 0 for terms between deterministic quantities.
    pub relative_mse_floor: f64,
    /// The part of the RMSE the references' noise accounts for, W/m^2/sr.
    pub rmse_floor: f64,
}

/// `S` against `T` after the best single scale factor, and against `D`: what the
/// estimator table ([`crate::study::table`]) needs beside the error terms.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SampledFit {
    /// `s* = sum S T / sum S^2` (0 when `S` is zero everywhere).
    pub scale_factor: f64,
    /// The relative MSE of `s* S` against `T`.
    pub scaled_relative_mse: f64,
    /// The relative MSE of `S` against `D` (the target of whole-map estimators).
    pub relative_mse_vs_d: f64,
}

impl SampledFit {
    const NAMES: [&'static str; 3] = [
        "s_scale_factor",
        "s_scaled_relative_mse",
        "s_relative_mse_vs_d",
    ];

    fn values(&self) -> [f64; 3] {
        [
            self.scale_factor,
            self.scaled_relative_mse,
            self.relative_mse_vs_d,
        ]
    }
}

/// One row of `sweep.csv`: one point of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The point's index in the order of computation, from 0.
    pub index: usize,
    /// Every parameter of [`Parameter::ALL`] (varied or not), in that order.
    pub parameters: Vec<(Parameter, Value)>,
    /// The singularity guard's minimum distance, metres (0: none). Not varied.
    pub min_distance: f32,
    /// The references' samples per pixel.
    pub spp: u32,
    /// The references' seed.
    pub reference_seed: u64,
    /// The error terms in the order of [`StudyImages::terms`].
    pub terms: Vec<SweepTerm>,
    /// The fraction of covered pixels the interpolation recomputed.
    pub recomputed_fraction: f64,
    /// `S` after the best scale factor, and against `D`.
    pub fit: SampledFit,
    /// Each stage's time.
    pub seconds: StageSeconds,
}

impl SweepRow {
    /// The value of `parameter` at this point.
    pub fn value(&self, parameter: Parameter) -> Option<Value> {
        self.parameters
            .iter()
            .find(|(p, _)| *p == parameter)
            .map(|(_, v)| *v)
    }

    /// The term called `name` (`sampling`, ...).
    pub fn term(&self, name: &str) -> Option<&SweepTerm> {
        self.terms.iter().find(|t| t.metrics.name == name)
    }
}

/// A finished sweep.
pub struct SweepResult {
    /// One row per point, in the order computed.
    pub rows: Vec<SweepRow>,
    /// The varied parameters.
    pub varies: Vec<Vary>,
    /// The images of the last point (for the report).
    pub last_images: StudyImages,
    /// The metrics of the last point.
    pub last_metrics: StudyMetrics,
    /// The last point's configuration.
    pub last: Configuration,
}

/// The references' noise floor of each term of `images` (in the order of
/// [`StudyImages::terms`]): `(relative_mse_floor, rmse_floor)`, see the module docs.
pub fn noise_floors(images: &StudyImages, eps: f64) -> Vec<(f64, f64)> {
    let mask = images.mask();
    let t_se = images.t.standard_error();
    let u_se = images.u.standard_error();
    images
        .terms()
        .iter()
        .map(|(_, expression, _, b)| {
            let mut sources: Vec<&Image> = Vec::new();
            for (side, name) in expression.split(" - ").enumerate() {
                let _ = side;
                match name.trim() {
                    "T" => sources.push(&t_se),
                    "U" => sources.push(&u_se),
                    _ => {}
                }
            }
            if sources.is_empty() {
                return (0.0, 0.0);
            }
            let (mut rel, mut sq, mut n) = (0.0f64, 0.0f64, 0usize);
            for (k, &m) in mask.iter().enumerate() {
                if !m {
                    continue;
                }
                let q = b.pixels[k];
                if !q.is_finite() {
                    continue;
                }
                for c in 0..3 {
                    let var: f64 = sources
                        .iter()
                        .map(|s| f64::from(s.pixels[k][c]).powi(2))
                        .sum();
                    let qc = f64::from(q[c]);
                    rel += var / (qc * qc + eps);
                    sq += var;
                    n += 1;
                }
            }
            if n == 0 {
                (0.0, 0.0)
            } else {
                (rel / n as f64, (sq / n as f64).sqrt())
            }
        })
        .collect()
}

/// The stages of a sweep ([`run_sweep`]) in the order they first run, as the progress's
/// stage log names them ([`Progress::with_stages`]): those of a study
/// ([`crate::study::decomposition::STAGES`], each run again only for the points that
/// change its inputs), then the metrics of every point.
pub const STAGES: [&str; 12] = [
    "gbuffer",
    "bvh",
    "direct-rt",
    "U",
    "T",
    "rsm",
    "direct",
    "D",
    "Dr",
    "S",
    "I",
    "metrics",
];

/// Runs the sweep of `scene`; `base` is the run's settings, which every point changes.
///
/// Shows a bar over the points (and the references' bars) when `progress`
/// [`shows`](Progress::shows) them; records the seconds of each of [`STAGES`] into its
/// stage log and hands each quantity and error term to its viewer as it is computed;
/// stops with [`Error::Interrupted`] when `progress` is cancelled.
pub fn run_sweep(
    scene: &Scene,
    base: &Settings,
    settings: &SweepSettings,
    progress: &Progress,
) -> Result<SweepResult> {
    scene.camera.validate()?;
    let configs = configurations(base, &scene.lights, &settings.varies)?;
    for config in &configs {
        crate::render::budget::check(scene, &config.settings, crate::render::budget::Run::Study)?;
    }
    let study = &settings.study;
    let refs = references(scene, study, base.gather.guard, progress)?;
    let g = &refs.gbuffer;
    let bar = progress.stage("sweep", configs.len() as u64);
    let mut rsm_cache: Option<(Settings, RsmStage)> = None;
    let mut dr_cache: Option<(Settings, Timed<LightSum>)> = None;
    let mut s_cache: Option<(Settings, Timed<LightSum>)> = None;
    let mut i_cache: Option<(Settings, Timed<InterpolatedSum>)> = None;
    let mut rows = Vec::with_capacity(configs.len());
    let mut last: Option<(StudyImages, StudyMetrics)> = None;
    let mut floors: Option<Vec<(f64, f64)>> = None;
    for (index, config) in configs.iter().enumerate() {
        bar.check()?;
        let s = &config.settings;
        if !rsm_cache.as_ref().is_some_and(|(k, _)| same_rsm(k, s)) {
            // Free the previous maps before rendering the next.
            drop(rsm_cache.take());
            let stage = RsmStage::render(scene, g, s, &bar)?;
            rsm_cache = Some((s.clone(), stage));
        }
        let Some((_, rsm)) = rsm_cache.as_ref() else {
            return Err(Error::Interrupted);
        };
        if !dr_cache
            .as_ref()
            .is_some_and(|(k, _)| same_rsm(k, s) && k.gather.r_max == s.gather.r_max)
        {
            dr_cache = Some((s.clone(), rsm.disc(g, &s.gather, &bar)?));
        }
        if !s_cache
            .as_ref()
            .is_some_and(|(k, _)| same_rsm(k, s) && k.gather == s.gather)
        {
            s_cache = Some((s.clone(), rsm.sampled(g, &s.gather, &bar)?));
        }
        if !i_cache.as_ref().is_some_and(|(k, _)| {
            same_rsm(k, s) && k.gather == s.gather && k.interpolation == s.interpolation
        }) {
            let i = rsm.interpolated(scene, g, &s.gather, &s.interpolation, &bar)?;
            i_cache = Some((s.clone(), i));
        }
        let (Some((_, dr)), Some((_, sampled)), Some((_, interpolated))) =
            (dr_cache.as_ref(), s_cache.as_ref(), i_cache.as_ref())
        else {
            return Err(Error::Interrupted);
        };
        let images = StudyImages::assemble(
            &refs,
            rsm,
            dr.clone(),
            sampled.clone(),
            interpolated.clone(),
        );
        let clock = Instant::now();
        let metrics = images.metrics(study)?;
        let metrics_seconds = clock.elapsed().as_secs_f64();
        bar.record("metrics", metrics_seconds);
        if bar.has_viewer() {
            images.show_errors(&bar);
        }
        let fit = sampled_fit(&images, &metrics, study.relative_eps)?;
        let floors = floors.get_or_insert_with(|| noise_floors(&images, study.relative_eps));
        let seconds = StageSeconds {
            direct_traced: refs.seconds[0],
            u: refs.seconds[1],
            t: refs.seconds[2],
            rsm: rsm.seconds[0],
            direct: rsm.seconds[1],
            d: rsm.seconds[2],
            dr: dr.seconds,
            s: sampled.seconds,
            i: interpolated.seconds,
            metrics: metrics_seconds,
        };
        let mut r = row(index, config, base, study, &metrics, floors, seconds);
        r.fit = fit;
        rows.push(r);
        last = Some((images, metrics));
        bar.advance(1);
    }
    bar.finish();
    let (Some((last_images, last_metrics)), Some(last_config)) = (last, configs.last().cloned())
    else {
        return Err(Error::parameter("--vary", "the sweep has no point"));
    };
    Ok(SweepResult {
        rows,
        varies: settings.varies.clone(),
        last_images,
        last_metrics,
        last: last_config,
    })
}

/// The point's [`SampledFit`] from its images and its metrics' scale fit of `S`.
fn sampled_fit(images: &StudyImages, metrics: &StudyMetrics, eps: f64) -> Result<SampledFit> {
    let mask = images.mask();
    let s_fit = metrics.scale_fits.iter().find(|f| f.quantity == "S");
    Ok(SampledFit {
        scale_factor: s_fit.map_or(0.0, |f| f.factor),
        scaled_relative_mse: s_fit.map_or(0.0, |f| f.relative_mse),
        relative_mse_vs_d: crate::study::metrics::relative_mse(
            &images.s,
            &images.d,
            eps,
            Some(&mask),
        )?,
    })
}

fn same_rsm(a: &Settings, b: &Settings) -> bool {
    a.rsm == b.rsm && a.shadow == b.shadow && a.gather.guard == b.gather.guard
}

fn row(
    index: usize,
    config: &Configuration,
    base: &Settings,
    study: &StudySettings,
    metrics: &StudyMetrics,
    floors: &[(f64, f64)],
    seconds: StageSeconds,
) -> SweepRow {
    let s = &config.settings;
    let mut parameters: Vec<(Parameter, Value)> =
        Parameter::ALL.iter().map(|&p| (p, p.get(s))).collect();
    // S replaces an estimator that is not sampled by `unbiased`; say what was used.
    if let Some(e) = parameters
        .iter_mut()
        .find(|(p, _)| *p == Parameter::Estimator)
        && let Value::Estimator(est) = e.1
        && !est.is_sampled()
    {
        e.1 = Value::Estimator(Estimator::Unbiased);
    }
    SweepRow {
        index,
        parameters,
        min_distance: base.gather.guard.min_distance(),
        spp: study.spp,
        reference_seed: study.seed,
        terms: metrics
            .terms
            .iter()
            .zip(floors)
            .map(|(m, &(rel, rmse))| SweepTerm {
                metrics: m.clone(),
                relative_mse_floor: rel,
                rmse_floor: rmse,
            })
            .collect(),
        recomputed_fraction: metrics.recomputed_fraction,
        fit: SampledFit::default(),
        seconds,
    }
}

// ---------------------------------------------------------------------------------------
// sweep.csv

/// The metric columns of each term, after `TERM_` (`mean_r`, `mean_g`, `mean_b` are the
/// channels of [`TermMetrics::mean`], `mean` their average).
pub const TERM_COLUMNS: [&str; 12] = [
    "expression",
    "mean",
    "mean_r",
    "mean_g",
    "mean_b",
    "share_of_t",
    "mean_abs",
    "rmse",
    "relative_mse",
    "flip",
    "noise_floor",
    "relative_mse_floor",
];

const RMSE_FLOOR: &str = "rmse_floor";

/// The header of `sweep.csv` for terms named `terms`.
pub fn csv_header(terms: &[&str]) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(Parameter::ALL.iter().map(|p| p.column()));
    h.extend(["min_distance", "spp", "reference_seed"].map(String::from));
    for t in terms {
        h.extend(TERM_COLUMNS.iter().map(|c| format!("{t}_{c}")));
        h.push(format!("{t}_{RMSE_FLOOR}"));
    }
    h.push("recomputed_fraction".into());
    h.extend(SampledFit::NAMES.map(String::from));
    h.extend(StageSeconds::NAMES.iter().map(|n| format!("seconds_{n}")));
    h
}

/// `sweep.csv`'s text: a header line, then one line per row; numbers are written so that
/// they parse back to the same value ([`parse_csv`]); no field holds a comma or a quote.
pub fn csv_text(rows: &[SweepRow]) -> String {
    let names: Vec<&str> = rows
        .first()
        .map(|r| r.terms.iter().map(|t| t.metrics.name.as_str()).collect())
        .unwrap_or_default();
    let mut out = csv_header(&names).join(",");
    out.push('\n');
    for r in rows {
        let mut f: Vec<String> = vec![r.index.to_string()];
        f.extend(r.parameters.iter().map(|(_, v)| v.to_string()));
        f.push(r.min_distance.to_string());
        f.push(r.spp.to_string());
        f.push(r.reference_seed.to_string());
        for t in &r.terms {
            let m = &t.metrics;
            f.push(m.expression.replace(' ', ""));
            f.push(format!("{:e}", (m.mean[0] + m.mean[1] + m.mean[2]) / 3.0));
            f.extend(m.mean.iter().map(|v| format!("{v:e}")));
            for v in [
                m.share_of_t,
                m.mean_abs,
                m.rmse,
                m.relative_mse,
                m.flip,
                m.noise_floor,
                t.relative_mse_floor,
                t.rmse_floor,
            ] {
                f.push(format!("{v:e}"));
            }
        }
        f.push(format!("{:e}", r.recomputed_fraction));
        f.extend(r.fit.values().iter().map(|v| format!("{v:e}")));
        f.extend(r.seconds.values().iter().map(|v| format!("{v:e}")));
        let _ = writeln!(out, "{}", f.join(","));
    }
    out
}

/// Parses `sweep.csv`'s text back into rows (the inverse of [`csv_text`]). Errors name
/// the line and the column.
pub fn parse_csv(text: &str) -> Result<Vec<SweepRow>> {
    let bad = |line: usize, msg: String| Error::parameter(format!("sweep.csv:{line}"), msg);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(bad(1, "empty file".into()));
    };
    let header: Vec<&str> = header.split(',').collect();
    // The term names, in order, from the `_expression` columns.
    let terms: Vec<String> = header
        .iter()
        .filter_map(|h| h.strip_suffix("_expression").map(String::from))
        .collect();
    let term_refs: Vec<&str> = terms.iter().map(String::as_str).collect();
    let expected = csv_header(&term_refs);
    if header != expected {
        return Err(bad(1, "the header is not a sweep.csv header".into()));
    }
    let mut rows = Vec::new();
    for (n, line) in lines {
        let n = n + 1;
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != header.len() {
            return Err(bad(
                n,
                format!("{} fields, expected {}", fields.len(), header.len()),
            ));
        }
        let mut k = 0usize;
        let mut next = || {
            let f = fields[k];
            let name = header[k];
            k += 1;
            (f, name)
        };
        let num = |(f, name): (&str, &str)| -> Result<f64> {
            f.parse::<f64>()
                .map_err(|_| bad(n, format!("{name}: `{f}` is not a number")))
        };
        let int = |(f, name): (&str, &str)| -> Result<u64> {
            f.parse::<u64>()
                .map_err(|_| bad(n, format!("{name}: `{f}` is not an integer")))
        };
        let index = int(next())? as usize;
        let mut parameters = Vec::new();
        for p in Parameter::ALL {
            let (f, _) = next();
            let value = p.parse(f).map_err(|e| bad(n, e.to_string()))?;
            parameters.push((p, value));
        }
        let (f, name) = next();
        let min_distance = f
            .parse::<f32>()
            .map_err(|_| bad(n, format!("{name}: `{f}` is not a number")))?;
        let spp = u32::try_from(int(next())?).map_err(|_| bad(n, "spp is too large".into()))?;
        let reference_seed = int(next())?;
        let mut row_terms = Vec::new();
        for t in &terms {
            let (expr, _) = next();
            let _channel_mean = num(next())?;
            let mean = [num(next())?, num(next())?, num(next())?];
            let mut v = [0.0; 8];
            for x in &mut v {
                *x = num(next())?;
            }
            row_terms.push(SweepTerm {
                metrics: TermMetrics {
                    name: t.clone(),
                    expression: expr.replace('-', " - "),
                    mean,
                    share_of_t: v[0],
                    mean_abs: v[1],
                    rmse: v[2],
                    relative_mse: v[3],
                    flip: v[4],
                    noise_floor: v[5],
                },
                relative_mse_floor: v[6],
                rmse_floor: v[7],
            });
        }
        let recomputed_fraction = num(next())?;
        let fit = SampledFit {
            scale_factor: num(next())?,
            scaled_relative_mse: num(next())?,
            relative_mse_vs_d: num(next())?,
        };
        let mut secs = [0.0; 10];
        for s in &mut secs {
            *s = num(next())?;
        }
        rows.push(SweepRow {
            index,
            parameters,
            min_distance,
            spp,
            reference_seed,
            terms: row_terms,
            recomputed_fraction,
            fit,
            seconds: StageSeconds::from_values(secs),
        });
    }
    Ok(rows)
}

// ---------------------------------------------------------------------------------------
// Plots

/// A plot with the file stem it is written under (`sampling_vs_samples`, `cost`).
pub struct NamedPlot {
    /// The file stem.
    pub name: String,
    /// The plot.
    pub plot: Plot,
}

/// The mean of `f` over the rows of each series and x value: rows are grouped by the
/// varied parameters other than `x` and `seed` (the series), and within a series by the
/// value of `x` (averaging over seeds). Returns `(label, points sorted by x)`.
pub fn series_means(
    rows: &[SweepRow],
    varies: &[Vary],
    x: Parameter,
    f: impl Fn(&SweepRow) -> Option<f64>,
) -> Vec<(String, Vec<(f64, f64)>)> {
    let others: Vec<Parameter> = varies
        .iter()
        .map(|v| v.parameter)
        .filter(|&p| p != x && p != Parameter::Seed)
        .collect();
    // (label, [(x, sum of y, count)])
    type Group = (String, Vec<(f64, f64, usize)>);
    let mut groups: Vec<Group> = Vec::new();
    for r in rows {
        let label = others
            .iter()
            .filter_map(|&p| r.value(p).map(|v| format!("{}={v}", p.name())))
            .collect::<Vec<_>>()
            .join(" ");
        let (Some(xv), Some(yv)) = (r.value(x).and_then(Value::as_f64), f(r)) else {
            continue;
        };
        let k = match groups.iter().position(|(l, _)| *l == label) {
            Some(k) => k,
            None => {
                groups.push((label, Vec::new()));
                groups.len() - 1
            }
        };
        let pts = &mut groups[k].1;
        match pts.iter_mut().find(|p| p.0 == xv) {
            Some(p) => {
                p.1 += yv;
                p.2 += 1;
            }
            None => pts.push((xv, yv, 1)),
        }
    }
    groups
        .into_iter()
        .map(|(label, mut pts)| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            (
                label,
                pts.into_iter().map(|(x, s, n)| (x, s / n as f64)).collect(),
            )
        })
        .collect()
}

/// The sweep's plots: for every numeric varied parameter with two values or more, and
/// every error term whose relative MSE is not the same at every point, the term's relative
/// MSE against the parameter (log-log, averaged over seeds, the fitted slope in the
/// legend, the references' noise floor as a dashed line where the term has one); then the
/// cost plot `cost`: the relative MSE of `S - T` and `I - T` against the seconds that `S`
/// (RSM + gather) and `I` (RSM + interpolated gather) took.
pub fn plots(rows: &[SweepRow], varies: &[Vary]) -> Vec<NamedPlot> {
    let mut out = Vec::new();
    let Some(first) = rows.first() else {
        return out;
    };
    let terms: Vec<(String, String, f64)> = first
        .terms
        .iter()
        .map(|t| {
            (
                t.metrics.name.clone(),
                t.metrics.expression.clone(),
                t.relative_mse_floor,
            )
        })
        .collect();
    for v in varies {
        let p = v.parameter;
        let distinct = {
            let mut xs: Vec<f64> = v.values.iter().filter_map(|x| x.as_f64()).collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            xs.len()
        };
        if !p.is_numeric() || p == Parameter::Seed || distinct < 2 {
            continue;
        }
        for (name, expression, floor) in &terms {
            let constant = rows.iter().all(|r| {
                r.term(name).map(|t| t.metrics.relative_mse)
                    == first.term(name).map(|t| t.metrics.relative_mse)
            });
            if constant {
                continue;
            }
            let groups = series_means(rows, varies, p, |r| {
                r.term(name).map(|t| t.metrics.relative_mse)
            });
            let series = groups
                .into_iter()
                .map(|(label, points)| {
                    let slope = plot::fit_log_log(&points)
                        .map(|(s, _)| format!("slope {s:+.2}"))
                        .unwrap_or_else(|| "no slope".into());
                    let label = if label.is_empty() {
                        format!("{expression}: {slope}")
                    } else {
                        format!("{expression}, {label}: {slope}")
                    };
                    Series {
                        label,
                        points,
                        line: true,
                        point_labels: Vec::new(),
                    }
                })
                .collect();
            let hlines = if *floor > 0.0 {
                vec![HLine {
                    label: format!("noise floor of the references: {floor:.3e}"),
                    y: *floor,
                }]
            } else {
                Vec::new()
            };
            out.push(NamedPlot {
                name: format!("{name}_vs_{}", p.column()),
                plot: Plot {
                    title: format!("{name} ({expression}) against {}", p.name()),
                    x_label: p.name().to_string(),
                    y_label: "relative MSE".into(),
                    log_x: true,
                    log_y: true,
                    series,
                    hlines,
                },
            });
        }
    }
    // Each cost point is labelled with its row's varied values (`samples=64`).
    let point_label = |r: &SweepRow| -> String {
        varies
            .iter()
            .filter_map(|v| {
                r.value(v.parameter)
                    .map(|x| format!("{}={x}", v.parameter.name()))
            })
            .collect::<Vec<_>>()
            .join(" ")
    };
    let pick = |name: &str, cost: fn(&StageSeconds) -> f64| -> (Vec<(f64, f64)>, Vec<String>) {
        rows.iter()
            .filter_map(|r| {
                r.term(name)
                    .map(|t| ((cost(&r.seconds), t.metrics.relative_mse), point_label(r)))
            })
            .unzip()
    };
    let (sampled, sampled_labels) = pick("total_sampled", StageSeconds::sampled_cost);
    let (interpolated, interpolated_labels) = pick("total", StageSeconds::interpolated_cost);
    let floor = first.term("total").map(|t| t.relative_mse_floor);
    out.push(NamedPlot {
        name: "cost".into(),
        plot: Plot {
            title: "error against time (cost/quality)".into(),
            x_label: "seconds (RSM + gather)".into(),
            y_label: "relative MSE".into(),
            log_x: true,
            log_y: true,
            series: vec![
                Series {
                    label: "S - T against RSM + S seconds".into(),
                    points: sampled,
                    line: false,
                    point_labels: sampled_labels,
                },
                Series {
                    label: "I - T against RSM + I seconds".into(),
                    points: interpolated,
                    line: false,
                    point_labels: interpolated_labels,
                },
            ],
            hlines: floor
                .filter(|f| *f > 0.0)
                .map(|f| {
                    vec![HLine {
                        label: format!("noise floor of the references: {f:.3e}"),
                        y: f,
                    }]
                })
                .unwrap_or_default(),
        },
    });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each sweep parameter is a distinct declared parameter (none falls back to another),
    /// and its names are the declaration's.
    #[test]
    fn each_sweep_parameter_is_a_distinct_declaration() {
        for (i, p) in Parameter::ALL.iter().enumerate() {
            let d = p.declared();
            for q in &Parameter::ALL[..i] {
                assert_ne!(q.declared().key, d.key, "{p:?} and {q:?}");
            }
            assert_eq!(p.name(), d.name);
            assert_eq!(Parameter::from_name(d.name), Some(*p));
            assert_eq!(Parameter::from_name(&p.column()), Some(*p));
            assert_eq!(p.get(&Settings::default()), d.default);
        }
        assert_eq!(Parameter::RsmSize.declared().key, "rsm.size");
        assert_eq!(Parameter::InterpNormal.name(), "interp-normal");
    }

    /// `apply` range-checks through the declaration and names `--vary NAME`.
    #[test]
    fn apply_checks_the_declared_range() {
        let mut s = Settings::default();
        let e = Parameter::InterpMin.apply(&mut s, Value::Int(5));
        assert!(
            matches!(&e, Err(Error::Parameter { field, message })
                if field == "--vary interp-min" && message.contains("1..=4")),
            "{e:?}"
        );
        assert_eq!(s, Settings::default());
        Parameter::RMax
            .apply(&mut s, Value::Int(1))
            .expect("an integer r_max");
        assert_eq!(s.gather.r_max, 1.0);
    }
}
