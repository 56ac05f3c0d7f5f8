//! The interpolated gather against the full gather.
//!
//! `cargo bench --bench interpolate` renders the built-in Cornell box's G-buffer at 1280x720
//! and its RSM at 512x512 once, then times the full `unbiased` gather with 400 samples per
//! pixel (`S`) and the screen-space interpolated gather (`I`, default
//! [`InterpolationSettings`]: factor 4, 25 degrees, 0.05 of the diagonal, 3 of 4 suitable).
//!
//! Before timing, it prints the error of `I` against `S` and the recomputed fraction, for
//! the default settings and a few distance thresholds. The error is the relative MSE
//! `mean over pixels and channels of (I - S)^2 / (S^2 + eps)` with `eps = 1e-2`
//! (W/(m^2 sr))^2, i.e. errors are relative where `S` is above 0.1 W/(m^2 sr) (the box's
//! brighter indirect light) and absolute in units of 0.1 W/(m^2 sr) below, so that dark
//! pixels do not dominate; `sum (I - S)^2 / sum S^2` (no eps) is printed beside it.

use criterion::{Criterion, criterion_group, criterion_main};

use rsm_reference::gather::Gatherer;
use rsm_reference::image::Image;
use rsm_reference::progress::Progress;
use rsm_reference::render::camera_gbuffer;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::file;
use rsm_reference::settings::{Estimator, InterpolationSettings};
use rsm_reference::testing::{Interpolated, interpolate};

/// `eps` of the relative MSE, (W/(m^2 sr))^2.
const EPS: f64 = 1e-2;

/// `(mean (I - S)^2 / (S^2 + eps), sum (I - S)^2 / sum S^2)`, over pixels and channels.
fn errors(i: &Image, s: &Image) -> (f64, f64) {
    let (mut rel, mut num, mut den) = (0f64, 0f64, 0f64);
    for (a, b) in i.pixels.iter().zip(&s.pixels) {
        for c in 0..3 {
            let (a, b) = (f64::from(a[c]), f64::from(b[c]));
            rel += (a - b).powi(2) / (b * b + EPS);
            num += (a - b).powi(2);
            den += b * b;
        }
    }
    let n = (3 * s.pixels.len()).max(1) as f64;
    (rel / n, if den > 0.0 { num / den } else { 0.0 })
}

fn bench(c: &mut Criterion) {
    let (mut scene, settings) = file::builtin_cornell().expect("built-in scene");
    scene.camera.width = 1280;
    scene.camera.height = 720;
    let gbuffer = camera_gbuffer(&scene);
    let rsm = Rsm::render(&scene, &scene.lights[0], 512);
    let mut settings = settings.gather.clone();
    settings.samples = 400;
    settings.estimator = Estimator::Unbiased;
    let gatherer = Gatherer::new(&rsm, &settings);
    let (lo, hi) = scene.bounds();
    let diagonal = (hi - lo).length();
    let none = Progress::none();
    let interpolation = InterpolationSettings::default();

    let s = gatherer.radiance_image(&gbuffer, &none).expect("gather");
    let covered = gbuffer
        .triangle
        .iter()
        .filter(|&&t| t != rsm_reference::raster::NO_TRIANGLE)
        .count();
    println!("cornell 1280x720, rsm 512, unbiased, 400 samples; scene diagonal {diagonal:.3} m");
    println!("distance_threshold  recomputed  gathered  rel_mse(eps=1e-2)  sum_sq_err/sum_sq_S");
    for d in [0.01, 0.02, 0.05, 0.1] {
        let settings = InterpolationSettings {
            distance_threshold: d,
            ..interpolation.clone()
        };
        let i: Interpolated =
            interpolate(&gatherer, &gbuffer, &settings, diagonal, &none).expect("interpolate");
        let (rel, energy) = errors(&i.image, &s);
        println!(
            "{d:>18}  {:>10.4}  {:>8.4}  {rel:>17.3e}  {energy:>19.3e}{}",
            i.recomputed_fraction,
            i.gathered_fraction(covered),
            if settings == interpolation {
                "  (default)"
            } else {
                ""
            }
        );
    }

    let mut group = c.benchmark_group("interpolate");
    group.sample_size(10);
    group.bench_function("full_cornell_1280x720_rsm512_unbiased_400", |b| {
        b.iter(|| gatherer.radiance_image(&gbuffer, &none).expect("gather"))
    });
    group.bench_function("interpolated_cornell_1280x720_rsm512_unbiased_400", |b| {
        b.iter(|| {
            interpolate(&gatherer, &gbuffer, &interpolation, diagonal, &none).expect("interpolate")
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
