//! Per-stage timings: the pipeline functions report every stage of their plan to the
//! progress's stage log, once per stage name and in the plan's order, with non-negative
//! seconds that add up to no more than the run's total; the program's `--json` gives
//! them per command.

use rsm_reference::progress::{StageTime, Stages};
use rsm_reference::{Progress, builtin_cornell, render};

mod common;

fn small() -> (rsm_reference::Scene, rsm_reference::Settings) {
    let (mut scene, mut settings) = builtin_cornell().expect("cornell");
    scene.camera.width = 24;
    scene.camera.height = 18;
    settings.rsm.size = 16;
    settings.gather.samples = 8;
    (scene, settings)
}

/// The names in order, each seconds non-negative and finite, and their sum within `total`.
fn check(timings: &[StageTime], plan: &[&str], total: f64) {
    let names: Vec<&str> = timings.iter().map(|t| t.stage.as_str()).collect();
    assert_eq!(names, plan);
    for t in timings {
        assert!(t.seconds.is_finite() && t.seconds >= 0.0, "{t:?}");
    }
    let sum: f64 = timings.iter().map(|t| t.seconds).sum();
    assert!(sum <= total, "stages {sum} s > total {total} s");
}

#[test]
fn render_reports_each_stage_once_in_order() {
    let (scene, settings) = small();
    let stages = Stages::new(&rsm_reference::render::STAGES);
    let frame = render(
        &scene,
        &settings,
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("render");
    let total = stages.elapsed();
    let timings = stages.timings();
    check(&timings, &rsm_reference::render::STAGES, total);
    // The frame's own timings are the same numbers.
    assert_eq!(frame.timings, timings);
}

#[cfg(feature = "trace")]
#[test]
fn the_study_reports_each_stage_once_in_order() {
    use rsm_reference::study::decomposition::STAGES;
    use rsm_reference::{StudySettings, render_study};
    let (scene, settings) = small();
    let study = StudySettings {
        spp: 4,
        ..StudySettings::default()
    };
    let stages = Stages::new(&STAGES);
    render_study(
        &scene,
        &settings,
        &study,
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("study");
    check(&stages.timings(), &STAGES, stages.elapsed());
}

#[cfg(feature = "trace")]
#[test]
fn the_reference_reports_each_stage_once_in_order() {
    use rsm_reference::StudySettings;
    use rsm_reference::study::reference::{STAGES, reference_run};
    let (scene, settings) = small();
    let study = StudySettings {
        spp: 4,
        ..StudySettings::default()
    };
    let stages = Stages::new(&STAGES);
    reference_run(
        &scene,
        &settings,
        &study,
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("reference");
    check(&stages.timings(), &STAGES, stages.elapsed());
}

#[cfg(feature = "trace")]
#[test]
fn a_sweep_reports_each_stage_once_in_order() {
    use rsm_reference::StudySettings;
    use rsm_reference::study::sweep::{STAGES, SweepSettings, Vary, run_sweep};
    let (scene, settings) = small();
    let sweep = SweepSettings {
        study: StudySettings {
            spp: 4,
            ..StudySettings::default()
        },
        varies: vec![Vary::parse("samples=4,8").expect("vary")],
    };
    let stages = Stages::new(&STAGES);
    run_sweep(
        &scene,
        &settings,
        &sweep,
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("sweep");
    check(&stages.timings(), &STAGES, stages.elapsed());
}

#[test]
fn several_lights_add_up_under_one_name() {
    let (mut scene, settings) = small();
    let light = scene.lights[0].clone();
    scene.lights.push(light);
    let stages = Stages::new(&rsm_reference::render::STAGES);
    let frame = render(
        &scene,
        &settings,
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("render");
    check(
        &stages.timings(),
        &rsm_reference::render::STAGES,
        stages.elapsed(),
    );
    assert_eq!(frame.timings, stages.timings());
}

#[test]
fn export_reports_the_render_stages_then_its_files() {
    let (scene, settings) = small();
    let dir = tempfile::tempdir().expect("tempdir");
    let stages = Stages::new(&["gbuffer", "rsm", "direct", "gather", "write"]);
    rsm_reference::export(
        &scene,
        &settings,
        dir.path(),
        &Progress::none().with_stages(stages.clone()),
    )
    .expect("export");
    check(
        &stages.timings(),
        &["gbuffer", "rsm", "direct", "gather", "write"],
        stages.elapsed(),
    );
}

/// Runs `rsm ARGS --json` on the built-in Cornell box at 32x24 in a temporary directory
/// and checks its `"stages"` (the names, in order) and `"seconds"` (each stage's, and the
/// total they add up to no more than).
#[cfg(feature = "cli")]
fn check_command(args: &[&str], plan: &[&str]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut all: Vec<&str> = args.to_vec();
    all.extend(["--width", "32", "--height", "24", "--rsm-size", "16"]);
    all.extend(["--json", "--threads", "2", "--out", "o"]);
    let (code, stdout, stderr) = common::rsm(&all, dir.path());
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON document");
    let names: Vec<&str> = v["stages"]
        .as_array()
        .expect("stages")
        .iter()
        .map(|n| n.as_str().expect("a name"))
        .collect();
    assert_eq!(names, plan, "{}", args[0]);
    let seconds = v["seconds"].as_object().expect("seconds");
    assert_eq!(seconds.len(), plan.len() + 1, "each stage and the total");
    let total = seconds["total"].as_f64().expect("total");
    let timings: Vec<StageTime> = plan
        .iter()
        .map(|p| StageTime {
            stage: p.to_string(),
            seconds: seconds[*p].as_f64().expect("seconds of a stage"),
        })
        .collect();
    check(&timings, plan, total);
}

#[cfg(feature = "cli")]
#[test]
fn every_long_command_gives_its_stages_in_json() {
    let truth = ["gbuffer", "bvh", "direct-rt", "U", "T"];
    let study = ["rsm", "direct", "D", "Dr", "S", "I"];
    let with = |head: &[&str], tail: &[&str]| -> Vec<String> {
        let mut v = vec!["load".to_string()];
        v.extend(head.iter().chain(tail).map(|s| s.to_string()));
        v
    };
    let run = |args: &[&str], plan: Vec<String>| {
        let plan: Vec<&str> = plan.iter().map(String::as_str).collect();
        check_command(args, &plan);
    };
    run(
        &["render", "--samples", "8"],
        with(&rsm_reference::render::STAGES, &["write"]),
    );
    run(
        &["export", "--samples", "8"],
        with(&rsm_reference::render::STAGES, &["write"]),
    );
    run(
        &["reference", "--spp", "2"],
        with(&truth, &["rsm", "direct", "write"]),
    );
    let mut full = truth.to_vec();
    full.extend(study);
    run(
        &["study", "--samples", "8", "--spp", "2"],
        with(&full, &["metrics", "write"]),
    );
    run(
        &["sweep", "--vary", "samples=4,8", "--spp", "2"],
        with(&full, &["metrics", "write"]),
    );
}
