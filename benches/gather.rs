//! Gather throughput: RSM-sample evaluations per second.
//!
//! `cargo bench --bench gather` renders the built-in Cornell box's G-buffer at 1280x720 and
//! its RSM at 512x512 once, then times the full `unbiased` gather with 400 samples per
//! pixel (the configuration of the speed issues). Throughput in evaluations per second is
//! `pixels * samples / time` (criterion reports it as elements per second).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

use rsm_reference::gather::Gatherer;
use rsm_reference::progress::Progress;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::file;
use rsm_reference::settings::Estimator;

fn gather(c: &mut Criterion) {
    let mut scene = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 1280;
    scene.camera.height = 720;
    let gbuffer = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 512);
    let mut settings = scene.settings.gather.clone();
    settings.samples = 400;
    settings.estimator = Estimator::Unbiased;
    let gatherer = Gatherer::new(&rsm, &settings);
    let evaluations = u64::from(scene.camera.width) * u64::from(scene.camera.height) * 400;
    let mut group = c.benchmark_group("gather");
    group.sample_size(10);
    group.throughput(Throughput::Elements(evaluations));
    group.bench_function("cornell_1280x720_rsm512_unbiased_400", |b| {
        b.iter(|| {
            gatherer
                .radiance_image(&gbuffer, &Progress::none())
                .expect("gather")
        })
    });
    group.finish();
}

criterion_group!(benches, gather);
criterion_main!(benches);
