// The RSM gather (Dachsbacher & Stamminger 2005), `paper` and `unbiased` estimators, as
// docs/validation.md states it: one invocation per camera pixel, every light, every sample
// of the shared pattern. The two estimators differ only in the weights `w_k` of the pattern
// buffer, so one shader serves both.
//
//   E = sum_k (Phi_p * (1/pi)) * (w_k * G)          irradiance, W/m^2
//   G = max(0, n_p.(x - x_p)) * max(0, n.(x_p - x)) / max(d^2, d_min^2)^2
//   L = (rho * E) * (1/pi)                          outgoing radiance, W/m^2/sr
//
// The pipeline-overridable constants below select the summation order and plant the two
// bugs the validation must catch; the defaults are the correct gather.

struct Params {
    // Image size in pixels.
    width: u32,
    height: u32,
    // RSM side N in texels.
    map_size: u32,
    // Samples K in the pattern.
    sample_count: u32,
    // Lights (layers of the RSM textures, entries of `light_matrices`).
    light_count: u32,
    // d_min^2 (m^2; 0 without a guard).
    min_distance_sq: f32,
    // coincident_distance^2 (m^2).
    coincident_sq: f32,
    // The disc's radius R in texels (used by the own-pattern mode).
    radius_texels: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
// Per sample (o.x, o.y, w, xi1): offset from (s N, t N) and weight, in texels (pattern.bin),
// and the sample's xi1 (pattern.json; read only in the own-pattern mode).
@group(0) @binding(1) var<storage, read> pattern: array<vec4<f32>>;
// Per light, `view_projection` (column-major, as params.json writes it).
@group(0) @binding(2) var<storage, read> light_matrices: array<mat4x4<f32>>;
// The RSMs, one layer per light: x_p (m), n_p, Phi_p (W, not divided by pi).
@group(0) @binding(3) var rsm_position: texture_2d_array<f32>;
@group(0) @binding(4) var rsm_normal: texture_2d_array<f32>;
@group(0) @binding(5) var rsm_flux: texture_2d_array<f32>;
// The camera's G-buffer: x (m) with coverage in w, n, rho.
@group(0) @binding(6) var g_position: texture_2d<f32>;
@group(0) @binding(7) var g_normal: texture_2d<f32>;
@group(0) @binding(8) var g_albedo: texture_2d<f32>;
// The result, L per pixel (w = 1), row-major, row 0 at the top.
@group(0) @binding(9) var<storage, read_write> radiance: array<vec4<f32>>;

// 1/pi rounded to f32 (the value of Rust's `1.0 / std::f32::consts::PI`; a test checks it).
const INV_PI: f32 = 0.31830987;

// Partial sums: 1 (one running sum in the pattern's order, the obvious loop) or 8 (the
// reference's order: lane l takes samples l, l + 8, ...; docs/validation.md).
override LANES: u32 = 1u;
// Planted bug: the texel chosen by rounding, floor(s N + o + 0.5), half a texel off.
override BUG_HALF_TEXEL: bool = false;
// Planted bug: the texel's Lambertian 1/pi left out (the paper's printed formula).
override BUG_NO_INV_PI: bool = false;
// The own-pattern mode, as engines do it: every pixel gets its own Cranley-Patterson
// rotation of the exported pattern from a hash of (pixel, PATTERN_SEED): theta' = theta +
// 2 pi h2 and xi1' = fract(xi1 + h1) for even k, fract(xi1 - h1) for odd k, which keeps the
// pattern's antithetic pairs (xi1, 1 - xi1) antithetic. Every sample is again
// polar-distributed (r = R xi1', p = 1 / (2 pi R r)), independent between pixels, with
// the unbiased weight 2 pi R^2 xi1' / K. (Shifting every xi1 by +h1 breaks the pairs: their
// sum then follows h1, and the frames' variance measured 14% above the i.i.d. model.)
// The result is no longer S: `rsm conform --density polar` judges it.
override OWN_PATTERN: bool = false;
override PATTERN_SEED: u32 = 0u;

// A 32-bit hash (PCG's output permutation of one LCG step).
fn pcg(v: u32) -> u32 {
    let state = v * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

// A uniform number in [0, 1) from the 24 high bits of a hash.
fn unit(h: u32) -> f32 {
    return f32(h >> 8u) * (1.0 / 16777216.0);
}

// Whether `v` is neither infinite nor NaN (WGSL has no isinf/isnan; the exponent bits
// decide, whatever the compiler assumes about NaN).
fn finite(v: f32) -> bool {
    return (bitcast<u32>(v) & 0x7f800000u) != 0x7f800000u;
}

// sum_k f_p * (w_k * G) over the pattern around the receiver's projection into light
// `light`'s map: the irradiance E (W/m^2) at x with normal n.
fn irradiance(light: u32, x: vec3<f32>, n: vec3<f32>, rotation: vec2<f32>) -> vec3<f32> {
    let m = light_matrices[light];
    // clip = M (x, 1), summed column by column.
    let clip = m[0] * x.x + m[1] * x.y + m[2] * x.z + m[3];
    // At or behind a spot light's plane (or no finite projection): nothing.
    if !(clip.w > 0.0) || !(finite(clip.x) && finite(clip.y) && finite(clip.z) && finite(clip.w)) {
        return vec3<f32>(0.0);
    }
    let s = 0.5 * (clip.x / clip.w + 1.0);
    let t = 0.5 * (1.0 - clip.y / clip.w);
    let side = f32(params.map_size);
    let centre = vec2<f32>(s * side, t * side);
    let shift = select(0.0, 0.5, BUG_HALF_TEXEL);
    let texel_inv_pi = select(INV_PI, 1.0, BUG_NO_INV_PI);

    var acc: array<vec3<f32>, 8>;
    for (var k = 0u; k < params.sample_count; k += 1u) {
        var o = pattern[k];
        if OWN_PATTERN {
            let xi1 = fract(o.w + select(rotation.x, -rotation.x, (k & 1u) == 1u));
            let theta = atan2(o.x, o.y) + 6.2831855 * rotation.y;
            let r = params.radius_texels * xi1;
            let area = 3.1415927 * params.radius_texels * params.radius_texels;
            o = vec4<f32>(r * sin(theta), r * cos(theta), 2.0 * area * xi1 / f32(params.sample_count), xi1);
        }
        // Nearest texel, no filtering; outside the map the sample gives nothing.
        let fi = floor(centre.x + o.x + shift);
        let fj = floor(centre.y + o.y + shift);
        if !(fi >= 0.0 && fj >= 0.0 && fi < side && fj < side) {
            continue;
        }
        let texel = vec2<i32>(i32(fi), i32(fj));
        let x_p = textureLoad(rsm_position, texel, light, 0).xyz;
        let n_p = textureLoad(rsm_normal, texel, light, 0).xyz;
        let phi = textureLoad(rsm_flux, texel, light, 0).xyz;
        let d = x - x_p;
        let d2 = d.x * d.x + d.y * d.y + d.z * d.z;
        // The coincident rule (also for NaN): no contribution.
        if !(d2 > params.coincident_sq) {
            continue;
        }
        let c_p = max(0.0, n_p.x * d.x + n_p.y * d.y + n_p.z * d.z);
        let c_x = max(0.0, -(n.x * d.x + n.y * d.y + n.z * d.z));
        let den = max(d2, params.min_distance_sq);
        let g = c_p * c_x / (den * den);
        let f_p = phi * texel_inv_pi;
        let lane = k % LANES;
        acc[lane] = acc[lane] + f_p * (o.z * g);
    }
    return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

@compute @workgroup_size(8, 8)
fn gather(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= params.width || id.y >= params.height {
        return;
    }
    let pixel = vec2<i32>(id.xy);
    let x = textureLoad(g_position, pixel, 0);
    var l = vec3<f32>(0.0);
    if x.w != 0.0 {
        let n = textureLoad(g_normal, pixel, 0).xyz;
        let rho = textureLoad(g_albedo, pixel, 0).xyz;
        let h1 = pcg((id.y * params.width + id.x) ^ pcg(PATTERN_SEED));
        let rotation = vec2<f32>(unit(h1), unit(pcg(h1 ^ 0x9e3779b9u)));
        for (var light = 0u; light < params.light_count; light += 1u) {
            let e = irradiance(light, x.xyz, n, rotation);
            l = l + (rho * e) * INV_PI;
        }
    }
    radiance[id.y * params.width + id.x] = vec4<f32>(l, 1.0);
}
