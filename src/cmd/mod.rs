//! The commands of `rsm`, one module each. Each parses its options into the library's
//! settings, calls one library function, and prints what came back; the work itself is in
//! the library. What several commands share (the scene and its overrides, the thread
//! pool, the JSON convention, the printed parameters) is here.

pub mod compare;
pub mod conform;
pub mod export;
pub mod export_scene;
pub mod merge;
pub mod reference;
pub mod render;
pub mod study;
pub mod sweep;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Args;
use serde_json::{Value, json};

use rsm_reference::error::{Error, Result};
use rsm_reference::image::atomic::{self, OutputGuard};
use rsm_reference::image::tev::{self, Tev};
use rsm_reference::progress::{Progress, Stages};
use rsm_reference::render as pipeline;
use rsm_reference::scene::{Light, Scene, file, gltf};
use rsm_reference::settings::{
    Parameter, PixelFilter, Settings, SingularityGuard, Value as Setting,
};
use rsm_reference::study::decomposition::StudySettings;

/// The scene file and the camera's size: every command that renders takes them.
#[derive(Args, Debug, Default, Clone)]
pub struct SceneArgs {
    /// The scene file (TOML), or a glTF file (.gltf, .glb) with its camera and lights.
    /// Default: the built-in Cornell box.
    #[arg(value_name = "SCENE")]
    pub file: Option<PathBuf>,
    /// Image width in pixels (overrides camera.width).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height in pixels (overrides camera.height).
    #[arg(long)]
    pub height: Option<u32>,
    /// A glTF scene's camera to render from: the camera's or its node's name (default:
    /// the first camera in node order).
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// Worker threads (default: one per core). Results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
}

/// The side of the light's maps: the RSM, and the shadow map of the direct light.
#[derive(Args, Debug, Default, Clone)]
pub struct MapArgs {
    // The settings' flags: their help is the declaration in `settings::PARAMETERS`.
    #[arg(long, help = flag_help("rsm-size"))]
    pub rsm_size: Option<u32>,
}

/// The sampled gather's options: only commands that run the gather offer them.
#[derive(Args, Debug, Default, Clone)]
pub struct GatherArgs {
    #[arg(long, help = flag_help("samples"))]
    pub samples: Option<u32>,
    #[arg(long, help = flag_help("r-max"))]
    pub r_max: Option<f32>,
    #[arg(long, help = flag_help("estimator"))]
    pub estimator: Option<String>,
    #[arg(long, help = flag_help("seed"))]
    pub seed: Option<u64>,
}

/// The singularity guard: the gather's and the unoccluded reference `U`'s.
#[derive(Args, Debug, Default, Clone)]
pub struct GuardArgs {
    #[arg(long, help = flag_help("min-distance"))]
    pub min_distance: Option<f32>,
}

/// `--json[=FILE]`, the same on every command.
#[derive(Args, Debug, Default, Clone)]
pub struct JsonArgs {
    /// Print the summary as one JSON document on stdout in place of the human-readable
    /// report. `--json=FILE` writes it to FILE instead (atomically) and keeps the report.
    #[arg(
        long,
        value_name = "FILE",
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "-"
    )]
    pub json: Option<PathBuf>,
}

impl JsonArgs {
    /// Whether the JSON replaces the human-readable report on stdout.
    pub fn on_stdout(&self) -> bool {
        self.json.as_deref() == Some(Path::new("-"))
    }

    /// The file the JSON goes to, if any (not stdout).
    pub fn file(&self) -> Option<&Path> {
        self.json.as_deref().filter(|p| *p != Path::new("-"))
    }

    /// Checks, before the work, that the JSON file may be written (not an input of the
    /// run, not a special file).
    pub fn check(&self, guard: &OutputGuard) -> Result<()> {
        self.file().map_or(Ok(()), |p| guard.check(p))
    }

    /// Prints `document` on stdout or writes it to the file; nothing without `--json`.
    pub fn emit(&self, document: &Value) -> Result<()> {
        let text = serde_json::to_string_pretty(document)
            .map_err(|e| Error::parameter("--json", e.to_string()))?;
        if self.on_stdout() {
            say!("{text}");
        } else if let Some(path) = self.file() {
            atomic::write_atomically(path, |w| {
                use std::io::Write;
                w.write_all(text.as_bytes())?;
                w.write_all(b"\n")
            })?;
        }
        Ok(())
    }
}

/// `--tev[=HOST:PORT]`, the live view: on the long commands (`render`, `reference`,
/// `study`, `sweep`).
#[derive(Args, Debug, Default, Clone)]
pub struct TevArgs {
    /// Stream each quantity to a running tev image viewer as it is computed (tev's IPC over
    /// TCP). `--tev` alone connects to tev's default 127.0.0.1:14158, `--tev=HOST:PORT`
    /// elsewhere. When no tev listens: one line on stderr, and the run goes on unchanged.
    #[arg(
        long,
        value_name = "HOST:PORT",
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = tev::DEFAULT_ADDRESS
    )]
    pub tev: Option<String>,
}

impl TevArgs {
    /// `progress` with the live view attached, when `--tev` is given and a tev accepts the
    /// connection (otherwise one line on stderr, and `progress` as it was); the view, for
    /// [`TevArgs::finish`]. An address that is not `HOST:PORT` (a port 0 to 65535) is an
    /// error.
    pub fn attach(&self, progress: Progress) -> Result<(Progress, Option<Arc<Tev>>)> {
        let Some(address) = &self.tev else {
            return Ok((progress, None));
        };
        let port = address.rsplit_once(':').map(|(_, p)| p.parse::<u16>());
        if !matches!(port, Some(Ok(_))) {
            return Err(Error::parameter(
                "--tev",
                format!(
                    "`{address}` is not HOST:PORT (e.g. {})",
                    tev::DEFAULT_ADDRESS
                ),
            ));
        }
        Ok(match Tev::connect(address) {
            Ok(view) => {
                let view = Arc::new(view);
                (progress.with_viewer(view.clone()), Some(view))
            }
            Err(e) => {
                complain!("note: --tev: no tev at {address} ({e}); going on without the live view");
                (progress, None)
            }
        })
    }

    /// One line on stderr if the live view stopped during the run (tev was closed).
    pub fn finish(view: Option<Arc<Tev>>) {
        if let Some(failure) = view.and_then(|v| v.failure()) {
            complain!("note: --tev: the live view stopped: {failure}");
        }
    }
}

/// The stage log of a command's run: `load`, then the library's `stages`, then `after`
/// (the command's own stages, e.g. `metrics`, `write`). The run's clock starts now.
pub fn stage_log(stages: &[&str], after: &[&str]) -> Stages {
    let plan: Vec<&str> = std::iter::once("load")
        .chain(stages.iter().copied())
        .chain(after.iter().copied())
        .collect();
    Stages::new(&plan)
}

/// The `--json` fields of a run's stages: `"seconds"`, each stage's wall-clock seconds by
/// name and `"total"`, the whole run so far (the stages add up to no more); `"stages"`,
/// the names of the stages that ran, in the plan's order.
pub fn stages_json(stages: &Stages) -> (Value, Value) {
    let timings = stages.timings();
    let mut seconds: serde_json::Map<String, Value> = timings
        .iter()
        .map(|t| (t.stage.clone(), json!(t.seconds)))
        .collect();
    seconds.insert("total".into(), json!(stages.elapsed()));
    let names: Vec<&str> = timings.iter().map(|t| t.stage.as_str()).collect();
    (Value::Object(seconds), json!(names))
}

/// The help of the flag `--FLAG` that overrides a setting: from its declaration
/// ([`Parameter::help`]).
fn flag_help(flag: &str) -> String {
    Parameter::by_flag(flag).map_or_else(String::new, Parameter::help)
}

/// What the command line overrides in a scene file; what is not here keeps the file's
/// value (or the default). Built from the option groups a command offers.
#[derive(Debug, Default, Clone)]
pub struct Overrides {
    /// `--width` (camera.width).
    pub width: Option<u32>,
    /// `--height` (camera.height).
    pub height: Option<u32>,
    /// `--camera`: the glTF camera to use.
    pub camera: Option<String>,
    /// The settings' flags given, each with its declaration and value.
    pub settings: Vec<(&'static Parameter, Setting)>,
}

impl Overrides {
    /// The overrides of the option groups given (`None`: the command does not offer it).
    ///
    /// # Errors
    ///
    /// [`Error::Parameter`] naming the flag, for a value its parameter cannot take the
    /// type of (an unknown estimator).
    pub fn new(
        scene: &SceneArgs,
        map: Option<&MapArgs>,
        gather: Option<&GatherArgs>,
        guard: Option<&GuardArgs>,
    ) -> Result<Overrides> {
        let int = |n: Option<u32>| n.map(|n| Setting::Int(n.into()));
        let real = |x: Option<f32>| x.map(Setting::Real);
        let mut given = vec![
            ("rsm-size", int(map.and_then(|m| m.rsm_size))),
            ("samples", int(gather.and_then(|g| g.samples))),
            ("r-max", real(gather.and_then(|g| g.r_max))),
            ("seed", gather.and_then(|g| g.seed).map(Setting::Int)),
            ("min-distance", real(guard.and_then(|g| g.min_distance))),
        ];
        let mut settings = Vec::new();
        if let Some(name) = gather.and_then(|g| g.estimator.as_deref()) {
            let p = declared("estimator")?;
            let v = p
                .parse(name)
                .map_err(|m| Error::parameter("--estimator", m))?;
            given.push(("estimator", Some(v)));
        }
        for (flag, value) in given {
            if let Some(v) = value {
                settings.push((declared(flag)?, v));
            }
        }
        Ok(Overrides {
            width: scene.width,
            height: scene.height,
            camera: scene.camera.clone(),
            settings,
        })
    }

    /// These overrides with the ground truth's flags (`--pixel-filter`) added.
    ///
    /// # Errors
    ///
    /// [`Error::Parameter`] naming the flag, for an unknown pixel filter.
    pub fn with_truth(mut self, truth: &study::TruthArgs) -> Result<Overrides> {
        if let Some(name) = truth.pixel_filter.as_deref() {
            let p = declared("pixel-filter")?;
            let v = p
                .parse(name)
                .map_err(|m| Error::parameter("--pixel-filter", m))?;
            self.settings.push((p, v));
        }
        Ok(self)
    }

    /// Whether the flag `--NAME` (a parameter's command-line name) was given.
    pub fn sets(&self, name: &str) -> bool {
        self.settings.iter().any(|(p, _)| p.name == name)
    }

    /// Whether any override was given (a flag of the scene or of a setting).
    pub fn any(&self) -> bool {
        self.width.is_some()
            || self.height.is_some()
            || self.camera.is_some()
            || !self.settings.is_empty()
    }
}

/// The file names a command writes into its output directory, for a scene of so many
/// lights (`render::output::writes_file`, ...).
pub type Writes<'a> = &'a dyn Fn(&str, usize) -> bool;

/// The declaration of the parameter the flag `--FLAG` sets.
fn declared(flag: &str) -> Result<&'static Parameter> {
    Parameter::by_flag(flag)
        .ok_or_else(|| Error::parameter(format!("--{flag}"), "is not a declared parameter"))
}

/// Loads the scene `file` (the built-in Cornell box when `None`) with the overrides,
/// checks the scene and the run's settings ([`pipeline::check`]), checks that the output
/// directory `out` can take a file and that none of the files the command writes there
/// (`writes`) is an input of the run or a special file, all before any work. Returns the
/// guard of the run's inputs, for its other outputs (`--json=FILE`).
pub fn load(
    file: Option<&Path>,
    o: &Overrides,
    out: &Path,
    writes: Writes<'_>,
) -> Result<(Scene, Settings, OutputGuard)> {
    let (mut scene, mut settings, inputs) = match file {
        Some(path) => {
            let loaded = if gltf::is_gltf_path(path) {
                file::load_gltf_scene(path, o.camera.as_deref())
            } else if o.camera.is_some() {
                Err(Error::parameter(
                    "--camera",
                    format!(
                        "chooses a glTF file's camera; {} is a scene file, whose [camera] \
                         table is the camera",
                        path.display()
                    ),
                ))
            } else {
                file::load_scene_full(path)
            }
            .map_err(|e| command_hint(e, path))?;
            for w in &loaded.warnings {
                complain!("warning: {w}");
            }
            (loaded.scene, loaded.settings, loaded.inputs)
        }
        None => {
            if o.camera.is_some() {
                return Err(Error::parameter(
                    "--camera",
                    "chooses a glTF file's camera; the built-in Cornell box has its own",
                ));
            }
            let (scene, settings) = file::builtin_cornell()?;
            (scene, settings, Vec::new())
        }
    };
    if let Some(w) = o.width {
        scene.camera.width = w;
    }
    if let Some(h) = o.height {
        scene.camera.height = h;
    }
    for &(p, v) in &o.settings {
        p.set(&mut settings, v)
            .map_err(|e| name_source(e, file, o))?;
    }
    pipeline::check(&scene, &settings).map_err(|e| name_source(e, file, o))?;
    // An output directory that can never be written fails now, not after the work.
    atomic::check_dir(out)?;
    let guard = OutputGuard::new(inputs);
    let lights = scene.lights.len();
    guard.check_outputs_in(out, &|name| writes(name, lights))?;
    Ok((scene, settings, guard))
}

/// The commands' names, for the hint when a scene file that does not exist looks like a
/// mistyped command (`rsm stduy`: the default command reads it as a scene file).
const COMMANDS: [&str; 9] = [
    "render",
    "export",
    "export-scene",
    "compare",
    "conform",
    "reference",
    "merge",
    "study",
    "sweep",
];

/// Adds to a missing scene file's error that `rsm` took it for a scene because it is not a
/// command, when it looks like one (no extension, no directory).
fn command_hint(e: Error, path: &Path) -> Error {
    let looks_like_command = !path.exists()
        && path.extension().is_none()
        && path.parent().is_none_or(|p| p.as_os_str().is_empty());
    if !looks_like_command {
        return e;
    }
    Error::Scene {
        file: path.display().to_string(),
        message: format!(
            "no such scene file, and not a command (the commands: {}; see `rsm --help`)",
            COMMANDS.join(", ")
        ),
    }
}

/// Names what the user wrote in a range error of the run's checks: the flag when the
/// value came from one (`invalid --rsm-size (rsm.size): ...`), else the scene file and its
/// key (`scene.toml: rsm.size: ...`).
fn name_source(e: Error, file: Option<&Path>, o: &Overrides) -> Error {
    let Error::Parameter { field, message } = e else {
        return e;
    };
    // The run's memory and its limit are neither a flag's nor the scene file's; where the
    // estimate's terms quote a setting the user gave as a flag, they name the flag.
    if field == "memory" {
        let mut message = message;
        for (flag, key) in o.settings.iter().map(|(p, _)| (p.name, p.key)) {
            message = message.replace(&format!("{key} "), &format!("--{flag} ({key}) "));
        }
        return Error::Parameter { field, message };
    }
    if field == rsm_reference::settings::MEMORY_LIMIT_ENV {
        return Error::Parameter { field, message };
    }
    // The flags behind the field: one key, or a product of keys (`camera.width x
    // camera.height`, the image's pixel count).
    let camera = [
        ("width", "camera.width", o.width.is_some()),
        ("height", "camera.height", o.height.is_some()),
    ];
    let settings = o.settings.iter().map(|(p, _)| (p.name, p.key, true));
    let flags: Vec<String> = camera
        .into_iter()
        .chain(settings)
        .filter(|(_, key, set)| *set && field.split(" x ").any(|k| k == *key))
        .map(|(flag, _, _)| format!("--{flag}"))
        .collect();
    if !flags.is_empty() {
        return Error::parameter(format!("{} ({field})", flags.join(" and ")), message);
    }
    match file {
        Some(path) => Error::Scene {
            file: path.display().to_string(),
            message: format!("{field}: {message}"),
        },
        None => Error::Parameter { field, message },
    }
}

/// The worker threads of a run: `threads` of them (default: one per core).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    if threads == Some(0) || threads.is_some_and(|t| t > 1024) {
        return Err(Error::parameter(
            "--threads",
            format!("{} is out of range 1..=1024", threads.unwrap_or(0)),
        ));
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Error::parameter("--threads", e.to_string()))
}

/// Checks an `--exposure` value (stops).
pub fn check_exposure(exposure: Option<f32>) -> Result<()> {
    if exposure.is_some_and(|e| !e.is_finite()) {
        return Err(Error::parameter("--exposure", "must be finite"));
    }
    Ok(())
}

/// The parameters as written into output files: without the thread count, which does not
/// change any result, so that the files are bit-identical for any `--threads`.
pub fn without_threads(parameters: &Value) -> Value {
    let mut p = parameters.clone();
    if let Some(map) = p.as_object_mut() {
        map.remove("threads");
    }
    p
}

/// A path as JSON text.
pub fn path_str(p: &Path) -> String {
    p.display().to_string()
}

/// Which of the run's settings a command uses, for what it prints and reports: the
/// gather's (`render`, `export`, `study`, `sweep`) or only the maps and the guard
/// (`reference`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Uses {
    /// The RSM gather and everything else.
    Gather,
    /// The maps' side (the shadow-mapped direct light) and the singularity guard of `U`.
    MapsAndGuard,
}

/// The run's parameters as JSON (those the command uses).
pub fn parameters_json(scene: &Scene, s: &Settings, threads: usize, uses: Uses) -> Value {
    let c = &scene.camera;
    // The settings as declared; the reference `U` uses only the maps and the guard.
    let mut p = s.json(|p| match uses {
        Uses::Gather => matches!(p.table(), "rsm" | "gather" | "shadow"),
        Uses::MapsAndGuard => {
            matches!(p.key, "rsm.size" | "gather.min_distance") || p.table() == "shadow"
        }
    });
    p["gather"]["guard"] = json!(s.gather.guard.name());
    p["camera"] = json!({
        "eye": c.eye.to_array(), "target": c.target.to_array(), "up": c.up.to_array(),
        "fov": c.fov_y_degrees, "width": c.width, "height": c.height,
    });
    p["lights"] = json!(scene.lights.iter().map(|l| l.kind()).collect::<Vec<_>>());
    p["triangles"] = json!(scene.triangles.len());
    p["threads"] = json!(threads);
    p
}

/// The run's parameters as JSON, with its reference's (`"reference": {"spp", "seed"}`): the
/// parameters of the commands that run the path tracer (`study`, `sweep`, `reference`).
pub fn parameters_json_with_reference(
    scene: &Scene,
    s: &Settings,
    threads: usize,
    uses: Uses,
    truth: &StudySettings,
) -> Value {
    let mut p = parameters_json(scene, s, threads, uses);
    p["reference"] = json!({ "spp": truth.spp, "seed": truth.seed });
    // Quoted only when not the default centre, so that the default's JSON is unchanged.
    if truth.pixel_filter != PixelFilter::Center {
        p["reference"]["pixel_filter"] = json!(truth.pixel_filter.name());
    }
    p
}

/// Prints the run's parameters and its reference's samples per pixel and seed: the header
/// of the commands that run the path tracer (`study`, `sweep`, `reference`).
pub fn print_parameters_with_reference(
    command: &str,
    scene: &Scene,
    s: &Settings,
    threads: usize,
    uses: Uses,
    truth: &StudySettings,
) {
    print_parameters(command, scene, s, threads, uses);
    let filter = match truth.pixel_filter {
        PixelFilter::Center => String::new(),
        other => format!(", pixel filter {other}"),
    };
    say!(
        "  reference  {} samples per pixel, seed {}{filter}",
        truth.spp,
        truth.seed
    );
}

/// Prints the run's parameters (those the command uses) as the report's header.
pub fn print_parameters(command: &str, scene: &Scene, s: &Settings, threads: usize, uses: Uses) {
    let c = &scene.camera;
    say!("rsm {command}: {}", scene.source);
    say!(
        "  scene      {} triangles ({} skipped), {} light(s): {}",
        scene.triangles.len(),
        scene.skipped_triangles,
        scene.lights.len(),
        scene
            .lights
            .iter()
            .map(|l| l.kind())
            .collect::<Vec<_>>()
            .join(", ")
    );
    say!(
        "  camera     {}x{}, fov {} deg",
        c.width,
        c.height,
        c.fov_y_degrees
    );
    let maps = if uses == Uses::Gather {
        "rsm       "
    } else {
        "shadow map"
    };
    if scene.lights.iter().any(|l| matches!(l, Light::Point(_))) {
        say!(
            "  {maps} {0}x{0} texels (per face of a point light's cube map)",
            s.rsm.size
        );
    } else {
        say!("  {maps} {0}x{0} texels", s.rsm.size);
    }
    let guard = match s.gather.guard {
        SingularityGuard::None => "none".to_string(),
        SingularityGuard::MinDistance(d) => format!("min-distance {d} m"),
    };
    match uses {
        Uses::Gather => say!(
            "  gather     {} estimator, {} samples, r_max {}, seed {}, guard {guard}",
            s.gather.estimator,
            s.gather.samples,
            s.gather.r_max,
            s.gather.seed,
        ),
        Uses::MapsAndGuard => say!("  guard      {guard} (of U)"),
    }
    say!("  threads    {threads}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Command;
    use rsm_reference::settings::PARAMETERS;

    /// The settings' flags the option groups define are exactly the declared flags, each
    /// with its declared help, and `Overrides` carries each one given to its parameter.
    #[test]
    fn the_option_groups_define_exactly_the_declared_flags() {
        let mut cmd = Command::new("t");
        cmd = <MapArgs as Args>::augment_args(cmd);
        cmd = <GatherArgs as Args>::augment_args(cmd);
        cmd = <GuardArgs as Args>::augment_args(cmd);
        cmd = <study::TruthArgs as Args>::augment_args(cmd);
        let mut defined: Vec<(String, String)> = cmd
            .get_arguments()
            .filter_map(|a| {
                let help = a.get_help().map(|h| h.to_string()).unwrap_or_default();
                a.get_long().map(|l| (l.to_owned(), help))
            })
            // The ground truth's own options, not settings of the scene file.
            .filter(|(l, _)| l != "spp" && l != "reference-seed")
            .collect();
        defined.sort();
        let mut declared: Vec<(String, String)> = PARAMETERS
            .iter()
            .filter(|p| p.flag)
            .map(|p| (p.name.to_owned(), p.help()))
            .collect();
        declared.sort();
        assert_eq!(defined, declared);

        let map = MapArgs { rsm_size: Some(64) };
        let gather = GatherArgs {
            samples: Some(8),
            r_max: Some(0.25),
            estimator: Some("paper".into()),
            seed: Some(3),
        };
        let guard = GuardArgs {
            min_distance: Some(0.5),
        };
        let o = Overrides::new(
            &SceneArgs::default(),
            Some(&map),
            Some(&gather),
            Some(&guard),
        )
        .and_then(|o| {
            o.with_truth(&study::TruthArgs {
                pixel_filter: Some("box".into()),
                ..study::TruthArgs::default()
            })
        })
        .expect("valid flags");
        let mut set: Vec<&str> = o.settings.iter().map(|(p, _)| p.name).collect();
        set.sort_unstable();
        let mut flags: Vec<&str> = declared.iter().map(|(n, _)| n.as_str()).collect();
        flags.sort_unstable();
        assert_eq!(set, flags);
        let mut s = Settings::default();
        for &(p, v) in &o.settings {
            p.set(&mut s, v).expect("in range");
        }
        assert_eq!(
            (s.rsm.size, s.gather.samples, s.gather.r_max, s.gather.seed),
            (64, 8, 0.25, 3)
        );
        assert_eq!(s.gather.estimator.name(), "paper");
        assert_eq!(s.gather.guard, SingularityGuard::MinDistance(0.5));
        assert_eq!(
            s.reference.pixel_filter,
            rsm_reference::settings::PixelFilter::Box
        );
    }
}
