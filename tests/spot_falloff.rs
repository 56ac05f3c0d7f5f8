//! The spot light's falloffs (`linear-angle`, `smoothstep-cos`, `gltf`): their values at
//! the axis, beam, cutoff and midpoint against the closed forms, the emitted flux against
//! a quadrature, the path tracer's light sampler (its total mass, its inverse CDF and a
//! histogram of its samples), and the RSM's flux over a plane.

mod common;

use std::f64::consts::PI;

use glam::Vec3;
use rsm_reference::rsm::Rsm;
use rsm_reference::scene::{Light, SpotFalloff, SpotLight};
use rsm_reference::testing::SpotCone;
use rsm_reference::testing::uniform_f64;

/// Beam and cutoff half-angles (degrees): ordinary, a narrow ring, a beam of zero, equal
/// angles for the linear falloff, and one whose ring is so thin (`cos b - cos c < 0.001`)
/// that glTF's guard acts.
const CONES: [(f64, f64); 4] = [(30.0, 45.0), (55.0, 70.0), (0.0, 20.0), (40.0, 40.05)];

fn spot(beam_deg: f64, cutoff_deg: f64, falloff: SpotFalloff) -> SpotLight {
    SpotLight {
        position: Vec3::new(0.0, 1.0, 0.0),
        direction: Vec3::new(0.0, -1.0, 0.0),
        intensity: Vec3::new(2.0, 3.0, 5.0),
        beam_angle: (beam_deg as f32).to_radians(),
        cutoff_angle: (cutoff_deg as f32).to_radians(),
        falloff,
    }
}

/// The falloff at `theta` (radians), written out here from the formulas (not the
/// library's code), in f64, for the light's own (f32) angles.
fn exact_falloff(s: &SpotLight, theta: f64) -> f64 {
    let (b, c) = (f64::from(s.beam_angle), f64::from(s.cutoff_angle));
    let (mu, cb, cc) = (theta.cos(), b.cos(), c.cos());
    match s.falloff {
        SpotFalloff::LinearAngle => ((c - theta) / (c - b)).clamp(0.0, 1.0),
        SpotFalloff::SmoothstepCos => {
            let t = ((mu - cc) / (cb - cc)).clamp(0.0, 1.0);
            t * t * (3.0 - 2.0 * t)
        }
        SpotFalloff::Gltf => {
            let t = ((mu - cc) / (cb - cc).max(0.001)).clamp(0.0, 1.0);
            t * t
        }
    }
}

/// `F` (sr), the falloff's integral over the sphere, in closed form.
fn exact_weight(s: &SpotLight) -> f64 {
    let (b, c) = (f64::from(s.beam_angle), f64::from(s.cutoff_angle));
    let (cb, cc) = (b.cos(), c.cos());
    2.0 * PI
        * match s.falloff {
            SpotFalloff::LinearAngle => 1.0 - (c.sin() - b.sin()) / (c - b),
            // Inside the beam 1 - cos b; the ring is (cos b - cos c) times the mean of
            // smoothstep on [0, 1], 1/2.
            SpotFalloff::SmoothstepCos => 1.0 - cb + (cb - cc) / 2.0,
            SpotFalloff::Gltf => {
                let d = (cb - cc).max(0.001);
                let m = (cc + d).min(1.0);
                1.0 - m + (m - cc).powi(3) / (3.0 * d * d)
            }
        }
}

/// The angles where a falloff's derivative jumps (beam, cutoff, and glTF's guarded
/// full-intensity angle), in `[0, pi]`, sorted, with 0 and pi.
fn kinks(s: &SpotLight) -> Vec<f64> {
    let (b, c) = (f64::from(s.beam_angle), f64::from(s.cutoff_angle));
    let mut k = vec![0.0, b, c, PI];
    if s.falloff == SpotFalloff::Gltf {
        let full = (c.cos() + (b.cos() - c.cos()).max(0.001)).min(1.0);
        k.push(full.acos());
    }
    k.sort_by(f64::total_cmp);
    k.dedup();
    k
}

/// Composite 8-point Gauss-Legendre quadrature of `f` on `[a, b]` with `m` panels.
fn gauss(a: f64, b: f64, m: usize, f: &dyn Fn(f64) -> f64) -> f64 {
    const X: [f64; 4] = [
        0.183_434_642_495_649_8,
        0.525_532_409_916_329,
        0.796_666_477_413_626_7,
        0.960_289_856_497_536_3,
    ];
    const W: [f64; 4] = [
        0.362_683_783_378_362,
        0.313_706_645_877_887_3,
        0.222_381_034_453_374_5,
        0.101_228_536_290_376_3,
    ];
    let h = (b - a) / m as f64;
    let mut sum = 0.0;
    for p in 0..m {
        let mid = a + (p as f64 + 0.5) * h;
        for (x, w) in X.iter().zip(W) {
            sum += w * (f(mid - x * h / 2.0) + f(mid + x * h / 2.0));
        }
    }
    sum * h / 2.0
}

/// `2 pi int_0^theta_max falloff(t) sin(t) dt` of the library's (f32) falloff, the panels
/// split at the kinks so that each is smooth.
fn weight_by_quadrature(s: &SpotLight, theta_max: f64) -> f64 {
    let f = |t: f64| f64::from(s.falloff(t as f32)) * t.sin();
    let k = kinks(s);
    let mut total = 0.0;
    for w in k.windows(2) {
        let (a, b) = (w[0], w[1].min(theta_max));
        if b > a {
            total += gauss(a, b, 64, &f);
        }
    }
    2.0 * PI * total
}

/// A bound on the falloff's slope, per radian for the linear falloff and per unit of the
/// cosine for the others.
fn slope_bound(s: &SpotLight) -> f64 {
    let (b, c) = (f64::from(s.beam_angle), f64::from(s.cutoff_angle));
    1.0 / (c - b) + 2.0 / (b.cos() - c.cos()).max(0.001)
}

fn falloffs_and_cones() -> impl Iterator<Item = SpotLight> {
    SpotFalloff::ALL.into_iter().flat_map(|f| {
        CONES
            .into_iter()
            .map(move |(b, c)| spot(b, c, f))
            .filter(|s| s.beam_angle < s.cutoff_angle)
    })
}

#[test]
fn the_falloff_at_the_axis_beam_cutoff_and_midpoint_is_the_closed_form() {
    for s in falloffs_and_cones() {
        let (b, c) = (f64::from(s.beam_angle), f64::from(s.cutoff_angle));
        let (cb, cc) = (b.cos(), c.cos());
        let guarded = cb - cc < 0.001;
        // On the axis and beyond the cutoff, exactly 1 and 0 (to the direction too).
        assert_eq!(s.falloff(0.0), 1.0, "{s:?}");
        assert_eq!(s.intensity_towards(-Vec3::Y), s.intensity, "{s:?}");
        assert_eq!(s.falloff((c + 0.01) as f32), 0.0, "{s:?}");
        assert_eq!(s.falloff_cos((c + 0.01).cos() as f32), 0.0, "{s:?}");
        // The beam: 1, except where glTF's guard keeps the ramp from reaching it.
        let at_beam = match s.falloff {
            SpotFalloff::Gltf if guarded => ((cb - cc) / 0.001).powi(2),
            _ => 1.0,
        };
        // The midpoint of the ramp's variable: the angle for linear-angle (1/2), the cosine
        // for the others (smoothstep(1/2) = 1/2, glTF (1/2)^2 = 1/4, the guard aside).
        let (theta_mid, at_mid) = match s.falloff {
            SpotFalloff::LinearAngle => ((b + c) / 2.0, 0.5),
            SpotFalloff::SmoothstepCos => (((cb + cc) / 2.0).acos(), 0.5),
            SpotFalloff::Gltf => {
                let d = (cb - cc).max(0.001);
                ((cc + d / 2.0).acos(), 0.25)
            }
        };
        for (theta, exact) in [(b, at_beam), (c, 0.0), (theta_mid, at_mid)] {
            assert!(
                (exact_falloff(&s, theta) - exact).abs() < 1e-9,
                "the test's formula at {theta} for {s:?}"
            );
            // The library evaluates at the f32 angle (or its f32 cosine): its value differs
            // from the exact one at the rounded argument by f32 rounding (2^-24 relative per
            // operation, a few operations, amplified by the ramp's slope for the linear
            // falloff's subtractions) and by the argument's rounding times the slope.
            let t32 = theta as f32;
            let got = f64::from(s.falloff(t32));
            let at_rounded = exact_falloff(&s, f64::from(t32));
            let slope = match s.falloff {
                SpotFalloff::LinearAngle => 1.0 / (c - b),
                SpotFalloff::SmoothstepCos => 1.5 / (cb - cc),
                SpotFalloff::Gltf => 2.0 / (cb - cc).max(0.001),
            };
            // The cosine of the f32 angle is rounded to f32 for the cosine forms.
            let tol = 8.0 * f64::from(f32::EPSILON) * (1.0 + slope * c.max(1.0));
            assert!(
                (got - at_rounded).abs() <= tol,
                "{s:?} theta {theta}: {got} vs {at_rounded} (tol {tol})"
            );
        }
    }
}

#[test]
fn falloff_cos_and_intensity_towards_agree_with_falloff() {
    for s in falloffs_and_cones() {
        for k in 0..=400 {
            let theta = f64::from(s.cutoff_angle) * 1.1 * f64::from(k) / 400.0;
            let w = Vec3::new(theta.sin() as f32, -(theta.cos() as f32), 0.0);
            let mu = w.dot(s.direction);
            let by_cos = s.falloff_cos(mu);
            let by_dir = s.intensity_towards(w).x / s.intensity.x;
            assert_eq!(by_cos, by_dir, "{s:?} theta {theta}");
            let by_angle = s.falloff(mu.clamp(-1.0, 1.0).acos());
            // acos and cos in f32 round: cos(acos(mu)) is mu to a few ulps (2^-24), times
            // the ramp's slope in the cosine.
            let tol = 8.0 * f32::EPSILON * (1.0 + slope_bound(&s) as f32);
            assert!(
                (by_angle - by_cos).abs() <= tol,
                "{s:?} theta {theta}: {by_angle} vs {by_cos}"
            );
        }
    }
}

#[test]
fn the_emitted_flux_is_the_closed_form_and_the_samplers_mass() {
    for s in falloffs_and_cones() {
        let exact = exact_weight(&s);
        let cone = SpotCone::new(&s);
        // The sampler's mass is the same closed form in f64.
        let w = cone.solid_angle_weight();
        assert!(
            (w - exact).abs() <= 1e-12 * exact,
            "{s:?}: sampler {w} vs {exact}"
        );
        // The quadrature of the f32 falloff: panels smooth, 64 x 8 points, so the quadrature
        // error is far below the integrand's f32 rounding (a few 2^-24 relative).
        let q = weight_by_quadrature(&s, PI);
        assert!(
            (q - exact).abs() <= 16.0 * f64::from(f32::EPSILON) * exact,
            "{s:?}: quadrature {q} vs {exact}"
        );
    }
    // The degenerate cone b = c: a hard edge, the cap's solid angle 2 pi (1 - cos c) for
    // linear-angle and smoothstep-cos; glTF's guard ramps within 0.001 of cos c.
    for f in SpotFalloff::ALL {
        let s = spot(25.0, 25.0, f);
        let cc = f64::from(s.cutoff_angle).cos();
        let exact = match f {
            SpotFalloff::Gltf => 2.0 * PI * (1.0 - cc - 0.001 + 0.001 / 3.0),
            _ => 2.0 * PI * (1.0 - cc),
        };
        let w = SpotCone::new(&s).solid_angle_weight();
        assert!((w - exact).abs() <= 1e-12 * exact, "{f:?}: {w} vs {exact}");
    }
}

#[test]
fn the_light_samplers_inverse_cdf_is_exact() {
    // The mass within theta(u), by quadrature of the falloff, is u of the whole: the
    // sampler's pdf falloff / F integrates to 1 and its inverse CDF is the CDF's inverse.
    for s in falloffs_and_cones() {
        let cone = SpotCone::new(&s);
        let w = cone.solid_angle_weight();
        let total = weight_by_quadrature(&s, PI) / w;
        assert!(
            (total - 1.0).abs() <= 16.0 * f64::from(f32::EPSILON),
            "{s:?}: pdf integrates to {total}"
        );
        for u in [0.0, 1e-6, 0.05, 0.2, 0.4, 0.5, 0.6, 0.8, 0.95, 0.999, 1.0] {
            let theta = cone.theta(u);
            assert!(
                (0.0..=f64::from(s.cutoff_angle) + 1e-12).contains(&theta),
                "{s:?} u {u}: theta {theta}"
            );
            let cdf = weight_by_quadrature(&s, theta) / w;
            assert!(
                (cdf - u).abs() <= 16.0 * f64::from(f32::EPSILON),
                "{s:?} u {u}: CDF(theta(u)) = {cdf}"
            );
            let c = cone.cos_theta(u);
            assert!((c - theta.cos()).abs() < 1e-12, "{s:?} u {u}: {c}");
        }
    }
}

#[test]
fn the_light_samplers_histogram_follows_the_falloff() {
    const N: u64 = 200_000;
    const BINS: usize = 24;
    for s in falloffs_and_cones() {
        let cone = SpotCone::new(&s);
        let w = cone.solid_angle_weight();
        let c = f64::from(s.cutoff_angle);
        let mut counts = [0u64; BINS];
        let mut worst = 0f64;
        for k in 0..N {
            let d = cone
                .sample(uniform_f64(17, 0, k), uniform_f64(17, 1, k))
                .as_dvec3();
            let axis = s.direction.as_dvec3();
            // atan2 of the two components, not acos: precise near the axis.
            let theta = d.cross(axis).length().atan2(d.dot(axis));
            // f32 directions: their angle is good to about 1e-7 rad.
            assert!(theta <= c + 1e-6, "{s:?}: sample at {theta} beyond {c}");
            let bin = ((theta / c * BINS as f64) as usize).min(BINS - 1);
            counts[bin] += 1;
        }
        for (bin, &n) in counts.iter().enumerate() {
            let (a, b) = (
                c * bin as f64 / BINS as f64,
                c * (bin + 1) as f64 / BINS as f64,
            );
            let p = (weight_by_quadrature(&s, b) - weight_by_quadrature(&s, a)) / w;
            let mean = N as f64 * p;
            let sigma = (N as f64 * p * (1.0 - p)).sqrt();
            if sigma > 0.0 {
                worst = worst.max((n as f64 - mean).abs() / sigma);
            }
            // A bin's count is binomial: 5 standard deviations (plus one count for the
            // bins whose probability is 0) leaves a false alarm probability of about 6e-7
            // per bin, 2e-4 over the whole test's 288 bins.
            assert!(
                (n as f64 - mean).abs() <= 5.0 * sigma + 1.0,
                "{s:?} bin {bin}: {n} samples, {mean:.1} +- {sigma:.1} expected"
            );
        }
        println!(
            "{:?} beam {:.2} cutoff {:.2}: worst bin {worst:.2} sigma",
            s.falloff,
            s.beam_angle.to_degrees(),
            s.cutoff_angle.to_degrees()
        );
    }
}

#[test]
fn a_spot_rsm_over_a_plane_sums_to_the_closed_form_flux() {
    for f in SpotFalloff::ALL {
        let (beam, cutoff) = (30.0, 60.0);
        let s = spot(beam, cutoff, f);
        let light = Light::Spot(s.clone());
        let exact = exact_weight(&s);
        for size in [128u32, 256] {
            let (t, m) = (
                common::floor(0.0, 100.0, 0).to_vec(),
                vec![common::grey(0.5)],
            );
            let cam = common::camera(Vec3::new(0.0, 2.0, 2.0), Vec3::ZERO, 8, 8);
            let scene = common::scene(t, m, cam, vec![light.clone()]);
            let rsm = Rsm::render(&scene, &light, size);
            assert_eq!(rsm.covered_texels(), (size * size) as usize);
            let mut sum = [0f64; 3];
            for (p, a) in rsm.flux.iter().zip(&rsm.albedo) {
                sum[0] += f64::from(p.x / a.x);
                sum[1] += f64::from(p.y / a.y);
                sum[2] += f64::from(p.z / a.z);
            }
            println!(
                "{f:?} N = {size}: flux / closed form - 1 = {:.2e}",
                sum[0] / (2.0 * exact) - 1.0
            );
            for (ch, intensity) in [2.0, 3.0, 5.0].into_iter().enumerate() {
                let rel = sum[ch] / (intensity * exact) - 1.0;
                // The texel-centre rule errs where the falloff's slope changes (the beam
                // and cutoff circles), as 1/N^2: the bound tests/rsm_flux.rs allows the
                // linear falloff from N = 64 up.
                assert!(
                    rel.abs() < 2e-3,
                    "{f:?} size {size} channel {ch}: {} vs {}",
                    sum[ch],
                    intensity * exact
                );
            }
        }
    }
}

#[test]
fn the_direct_irradiance_carries_the_falloff() {
    use rsm_reference::shading::direct::irradiance;
    for s in falloffs_and_cones() {
        let light = Light::Spot(s.clone());
        for k in 0..40 {
            let x = Vec3::new(0.05 * k as f32, 0.0, 0.0);
            let (e, _) = irradiance(&light, x, Vec3::Y);
            let d = s.position - x;
            let d2 = f64::from(d.length_squared());
            let cos = f64::from(d.y) / d2.sqrt();
            let theta = cos.acos();
            let exact = 2.0 * exact_falloff(&s, theta) * cos / d2;
            // f32 geometry: the cosine is good to a few 2^-24 (the angle to a few 2^-24 /
            // sin(theta)), times the ramp's slope, relative to the irradiance scale I / d^2.
            let sin = theta.sin().max(0.05);
            let tol = 32.0 * f64::from(f32::EPSILON) * (1.0 + slope_bound(&s) / sin) * 2.0 / d2;
            assert!(
                (f64::from(e.x) - exact).abs() <= tol,
                "{s:?} x {x}: {} vs {exact}",
                e.x
            );
        }
    }
}
