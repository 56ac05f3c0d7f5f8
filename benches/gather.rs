//! Gather throughput: RSM-sample evaluations per second.
//!
//! `cargo bench --bench gather` renders the built-in Cornell box's G-buffer at 1280x720 and
//! its RSM at 512x512 once, then times the full `unbiased` gather with 400 samples per
//! pixel (the configuration of the README's performance table). Throughput in evaluations per second is
//! `pixels * samples / time` (criterion reports it as elements per second).
//!
//! The same gather on a generated closed room of 1M triangles
//! ([`rsm_reference::scene::generate::closed_room`]) shows the paper's central claim: the
//! gather's cost does not depend on the scene's complexity. The `rsm_1m` group times pass
//! 1 (the RSM, 1024x1024) for that room. The `kernel` group times the Cornell frame with
//! every version of the sampled loop this CPU supports (`Isa`),
//! to check on a new machine which one `Isa::detect` should pick. The `exhaustive` group
//! times the study's exhaustive sums `D` and `Dr`. The closed room has more pixels to gather than the
//! Cornell box (its camera sees no background); `scenes/large` is the Cornell box itself
//! with three tessellated spheres, 1,005,750 triangles, same camera and light: the direct
//! comparison for that claim.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{Scene, file, generate};
use rsm_reference::settings::{Estimator, Settings};
use rsm_reference::testing::Isa;

fn frame(c: &mut Criterion, name: &str, (mut scene, settings): (Scene, Settings)) {
    scene.camera.width = 1280;
    scene.camera.height = 720;
    let gbuffer = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 512);
    let mut settings = settings.gather.clone();
    settings.samples = 400;
    settings.estimator = Estimator::Unbiased;
    let gatherer = Gatherer::new(&rsm, &settings);
    let evaluations = u64::from(scene.camera.width) * u64::from(scene.camera.height) * 400;
    // Pixels that see a surface with a projection into the map are the ones gathered.
    let gathered = (0..gbuffer.triangle.len())
        .filter(|&k| {
            gbuffer.triangle[k] != rsm_reference::raster::NO_TRIANGLE
                && rsm.frame.project(gbuffer.position[k]).is_some()
        })
        .count();
    eprintln!(
        "{name}: {} triangles, {gathered} of {} pixels gathered ({:.1}%), {} evaluations",
        scene.triangles.len(),
        gbuffer.triangle.len(),
        100.0 * gathered as f64 / gbuffer.triangle.len() as f64,
        gathered as u64 * 400
    );
    let mut group = c.benchmark_group("gather");
    group.sample_size(10);
    group.throughput(Throughput::Elements(evaluations));
    group.bench_function(name, |b| {
        b.iter(|| {
            gatherer
                .radiance_image(&gbuffer, &Progress::none())
                .expect("gather")
        })
    });
    group.finish();
}

fn gather(c: &mut Criterion) {
    frame(
        c,
        "cornell_1280x720_rsm512_unbiased_400",
        file::builtin_cornell().expect("built-in scene"),
    );
    frame(
        c,
        "closed_room_1m_1280x720_rsm512_unbiased_400",
        (generate::closed_room(1_002_000), Settings::default()),
    );
    let large = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/large/scene.toml");
    frame(
        c,
        "large_cornell_1m_1280x720_rsm512_unbiased_400",
        file::load_scene(&large).expect("scenes/large/scene.toml"),
    );
}

fn kernel(c: &mut Criterion) {
    let (mut scene, scene_settings) = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 1280;
    scene.camera.height = 720;
    let gbuffer = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 512);
    let mut settings = scene_settings.gather.clone();
    settings.samples = 400;
    settings.estimator = Estimator::Unbiased;
    let evaluations = u64::from(scene.camera.width) * u64::from(scene.camera.height) * 400;
    eprintln!("kernel: Isa::detect() = {}", Isa::detect().name());
    let mut group = c.benchmark_group("kernel");
    group.sample_size(10);
    group.throughput(Throughput::Elements(evaluations));
    for isa in Isa::ALL.into_iter().filter(|isa| isa.supported()) {
        let gatherer = Gatherer::new(&rsm, &settings).with_isa(isa);
        group.bench_function(format!("cornell_1280x720_{}", isa.name()), |b| {
            b.iter(|| {
                gatherer
                    .radiance_image(&gbuffer, &Progress::none())
                    .expect("gather")
            })
        });
    }
    group.finish();
}

/// The exhaustive sums of the study: `D` (`exhaustive-map`) and `Dr` (`exhaustive-disc`,
/// `r_max` 0.1 and 1), Cornell box at 320x240 with an RSM of 256^2. Throughput counts
/// the texel evaluations performed: gathered pixels times covered texels for `D`, times
/// the texels of the disc's bounding box for `Dr`.
fn exhaustive(c: &mut Criterion) {
    let (mut scene, scene_settings) = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 320;
    scene.camera.height = 240;
    let gbuffer = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 256);
    let receivers = (0..gbuffer.triangle.len())
        .filter(|&k| gbuffer.triangle[k] != rsm_reference::raster::NO_TRIANGLE)
        .count() as u64;
    let covered = rsm
        .triangle
        .iter()
        .filter(|&&t| t != rsm_reference::raster::NO_TRIANGLE)
        .count() as u64;
    let mut group = c.benchmark_group("exhaustive");
    group.sample_size(10);
    for (name, estimator, r_max) in [
        ("d_cornell_320x240_rsm256", Estimator::ExhaustiveMap, 0.1),
        (
            "dr_cornell_320x240_rsm256_rmax0.1",
            Estimator::ExhaustiveDisc,
            0.1,
        ),
        // The disc of `scenes/light-leak` and `sun-window`: mostly the inside runs.
        (
            "dr_cornell_320x240_rsm256_rmax1",
            Estimator::ExhaustiveDisc,
            1.0,
        ),
    ] {
        let mut settings = scene_settings.gather.clone();
        settings.estimator = estimator;
        settings.r_max = r_max;
        let gatherer = Gatherer::new(&rsm, &settings);
        let per_receiver = if estimator == Estimator::ExhaustiveMap {
            covered
        } else {
            let side = (2.0 * r_max * 256.0).ceil() as u64 + 1;
            side.min(256) * side.min(256)
        };
        eprintln!(
            "{name}: {receivers} receivers x {per_receiver} texels = {} evaluations",
            receivers * per_receiver
        );
        group.throughput(Throughput::Elements(receivers * per_receiver));
        group.bench_function(name, |b| {
            b.iter(|| {
                gatherer
                    .radiance_image(&gbuffer, &Progress::none())
                    .expect("gather")
            })
        });
    }
    group.finish();
}

fn rsm_1m(c: &mut Criterion) {
    let scene = generate::closed_room(1_002_000);
    let mut group = c.benchmark_group("rsm_1m");
    group.sample_size(10);
    group.bench_function("closed_room_1m_rsm1024", |b| {
        b.iter(|| Rsm::render(&scene, &scene.lights[0], 1024))
    });
    group.finish();
}

criterion_group!(benches, kernel, exhaustive, gather, rsm_1m);
criterion_main!(benches);
