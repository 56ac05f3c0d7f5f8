//! The study's files: the multi-layer EXR, the PNG previews and error maps,
//! `metrics.json`, and a self-contained HTML report (images inline, no network).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use serde_json::json;

use crate::error::{Error, Result};
use crate::image::{Image, atomic, exr, png};
use crate::study::decomposition::{StudyImages, StudyMetrics, StudySettings};

/// The paths [`write_study`] wrote.
#[derive(Clone, Debug, Default)]
pub struct StudyFiles {
    /// `study.exr`.
    pub exr: PathBuf,
    /// `metrics.json`.
    pub metrics: PathBuf,
    /// `report.html`.
    pub report: PathBuf,
    /// Every PNG (previews and error maps).
    pub pngs: Vec<PathBuf>,
}

/// The 99th percentile of `|v|` over the masked values (a shared scale for error maps).
fn percentile_99(values: &[Vec<f32>], mask: &[bool]) -> f32 {
    let mut all: Vec<f32> = values
        .iter()
        .flat_map(|v| {
            v.iter()
                .zip(mask)
                .filter(|(_, m)| **m)
                .map(|(x, _)| x.abs())
        })
        .filter(|x| x.is_finite())
        .collect();
    if all.is_empty() {
        return 1.0;
    }
    all.sort_by(f32::total_cmp);
    let p = all[((all.len() - 1) as f64 * 0.99) as usize];
    if p > 0.0 { p } else { 1.0 }
}

fn png_bytes(rgb: &[u8], width: u32, height: u32, path: &Path) -> Result<Vec<u8>> {
    use image::ImageEncoder as _;
    let mut out = Vec::new();
    image::codecs::png::PngEncoder::new(&mut out)
        .write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(out)
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic::write_atomically(path, |w| std::io::Write::write_all(w, bytes))
}

fn error_rgb(values: &[f32], max: f32) -> Vec<u8> {
    values
        .iter()
        .flat_map(|&v| png::false_colour(v, max))
        .collect()
}

/// Writes the study into `dir`: `study.exr`, a PNG per quantity (shared exposure), an
/// error map per term (`error_NAME.png`, blue negative, red positive, shared scale),
/// `metrics.json` and `report.html`. `scene_name` and `parameters` describe the run.
pub fn write_study(
    images: &StudyImages,
    metrics: &StudyMetrics,
    settings: &StudySettings,
    scene_name: &str,
    parameters: &serde_json::Value,
    dir: &Path,
) -> Result<StudyFiles> {
    atomic::ensure_dir(dir)?;
    let (w, h) = (images.s.width, images.s.height);
    let mask = images.mask();
    let t_se = images.t.standard_error();
    let u_se = images.u.standard_error();
    let differences: Vec<(&str, &str, Image)> = images
        .terms()
        .iter()
        .map(|(name, expr, a, b)| (*name, *expr, StudyImages::difference(a, b)))
        .collect();

    // The EXR: every quantity, the noise, and every error term.
    let layer_names: Vec<String> = differences
        .iter()
        .map(|(n, _, _)| format!("error_{n}"))
        .collect();
    let mut layers: Vec<exr::Layer> = Vec::new();
    let quantities = images.quantities();
    for (name, img) in &quantities {
        layers.push(exr::Layer {
            name,
            channels: exr::Channels::Rgb(&img.pixels),
        });
    }
    layers.push(exr::Layer {
        name: "direct",
        channels: exr::Channels::Rgb(&images.direct.pixels),
    });
    layers.push(exr::Layer {
        name: "direct_traced",
        channels: exr::Channels::Rgb(&images.direct_traced.pixels),
    });
    layers.push(exr::Layer {
        name: "T_se",
        channels: exr::Channels::Rgb(&t_se.pixels),
    });
    layers.push(exr::Layer {
        name: "U_se",
        channels: exr::Channels::Rgb(&u_se.pixels),
    });
    for ((_, _, img), name) in differences.iter().zip(&layer_names) {
        layers.push(exr::Layer {
            name,
            channels: exr::Channels::Rgb(&img.pixels),
        });
    }
    let exr_path = dir.join("study.exr");
    exr::write_layers(&exr_path, w, h, &layers)?;

    // Previews with one exposure, so that the images compare by eye.
    let mut pngs = Vec::new();
    let mut inline: Vec<(String, String, String)> = Vec::new(); // (title, caption, base64)
    let exposure = metrics.exposure;
    let mut previews: Vec<(&str, &Image)> = vec![("direct", &images.direct)];
    previews.extend(quantities.iter().map(|(n, i)| (*n, *i)));
    for (name, img) in previews {
        let path = dir.join(format!("{name}.png"));
        let bytes = png_bytes(&png::to_srgb8(img, exposure), w, h, &path)?;
        write_bytes(&path, &bytes)?;
        inline.push((
            name.to_string(),
            format!("exposure {exposure:+.2} stops"),
            b64(&bytes),
        ));
        pngs.push(path);
    }
    let signed: Vec<Vec<f32>> = differences
        .iter()
        .map(|(_, _, d)| {
            d.pixels
                .iter()
                .zip(&mask)
                .map(|(p, &m)| if m { (p.x + p.y + p.z) / 3.0 } else { 0.0 })
                .collect()
        })
        .collect();
    let scale = percentile_99(&signed[signed.len() - 1..], &mask);
    let mut error_inline = Vec::new();
    for ((name, expr, _), values) in differences.iter().zip(&signed) {
        let path = dir.join(format!("error_{name}.png"));
        let bytes = png_bytes(&error_rgb(values, scale), w, h, &path)?;
        write_bytes(&path, &bytes)?;
        error_inline.push((format!("{name}: {expr}"), b64(&bytes)));
        pngs.push(path);
    }

    let metrics_path = dir.join("metrics.json");
    let doc = json!({
        "scene": scene_name,
        "parameters": parameters,
        "study": {
            "spp": settings.spp,
            "seed": settings.seed,
            "relative_mse_eps": settings.relative_eps,
            "relative_mse": "mean((a - b)^2 / (b^2 + eps)) over the covered pixels' channels",
            "flip": "mean FLIP of a against b, both tone mapped at `exposure` stops, 67 pixels per degree",
            "noise_floor": "standard error of the term's mean from the Monte Carlo noise of T and U",
        },
        "metrics": metrics,
        "error_map_scale": scale,
    });
    let text = serde_json::to_string_pretty(&doc).map_err(|e| Error::Image {
        path: metrics_path.clone(),
        message: e.to_string(),
    })?;
    write_bytes(&metrics_path, text.as_bytes())?;

    let report_path = dir.join("report.html");
    let html = report_html(
        scene_name,
        parameters,
        metrics,
        &inline,
        &error_inline,
        scale,
    );
    write_bytes(&report_path, html.as_bytes())?;
    Ok(StudyFiles {
        exr: exr_path,
        metrics: metrics_path,
        report: report_path,
        pngs,
    })
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn fmt3(v: [f64; 3]) -> String {
    format!("{:.4e}, {:.4e}, {:.4e}", v[0], v[1], v[2])
}

fn report_html(
    scene: &str,
    parameters: &serde_json::Value,
    m: &StudyMetrics,
    previews: &[(String, String, String)],
    errors: &[(String, String)],
    scale: f32,
) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>RSM error study: {}</title>\
         <style>body{{font-family:sans-serif;margin:2em;max-width:1400px}}\
         table{{border-collapse:collapse}}td,th{{border:1px solid #999;padding:3px 8px;text-align:right}}\
         th{{background:#eee}}figure{{display:inline-block;margin:4px}}img{{width:320px;image-rendering:pixelated}}\
         figcaption{{font-size:80%}}</style></head><body>",
        escape(scene)
    );
    let _ = write!(
        h,
        "<h1>RSM error study</h1><p>Scene: <code>{}</code></p>",
        escape(scene)
    );
    let _ = write!(
        h,
        "<p>Every image is one-bounce indirect outgoing radiance, W/(m<sup>2</sup> sr), over the \
         {} pixels that see a surface. The split: <code>I - T = (I - S) + (S - Dr) + (Dr - D) + (D - U) + (U - T)</code> \
         (interpolation, sampling, truncation, discretization, visibility).</p>",
        m.covered_pixels
    );
    h.push_str("<h2>Images</h2><div>");
    for (title, caption, data) in previews {
        let _ = write!(
            h,
            "<figure><img alt=\"{t}\" src=\"data:image/png;base64,{data}\"><figcaption><b>{t}</b> ({c})</figcaption></figure>",
            t = escape(title),
            c = escape(caption)
        );
    }
    h.push_str("</div><h2>Error maps</h2>");
    let _ = write!(
        h,
        "<p>Signed channel mean of each term; blue negative, white zero, red positive, saturating at \
         &plusmn;{scale:.3e} (the 99th percentile of |I - T|).</p><div>"
    );
    for (title, data) in errors {
        let _ = write!(
            h,
            "<figure><img alt=\"{t}\" src=\"data:image/png;base64,{data}\"><figcaption>{t}</figcaption></figure>",
            t = escape(title)
        );
    }
    h.push_str("</div><h2>Means</h2><table><tr><th>quantity</th><th>mean R, G, B</th></tr>");
    for (name, v) in &m.means {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td></tr>", escape(name), fmt3(*v));
    }
    let _ = write!(
        h,
        "</table><p>Noise floor: standard error of mean(T) = {:.3e}, of mean(U) = {:.3e}. \
         Interpolation recomputed {:.2}% of the covered pixels.</p>",
        m.t_standard_error,
        m.u_standard_error,
        100.0 * m.recomputed_fraction
    );
    let _ = write!(
        h,
        "<h2>Error terms</h2><table><tr><th>term</th><th>expression</th><th>mean (channel avg)</th>\
         <th>share of mean(T)</th><th>noise floor</th><th>mean abs</th><th>RMSE</th>\
         <th>relative MSE (eps {:.0e})</th><th>FLIP</th></tr>",
        m.relative_eps
    );
    for t in &m.terms {
        let mean = (t.mean[0] + t.mean[1] + t.mean[2]) / 3.0;
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{mean:.4e}</td><td>{:+.2}%</td><td>{:.2e}</td><td>{:.4e}</td>\
             <td>{:.4e}</td><td>{:.4e}</td><td>{:.4}</td></tr>",
            escape(&t.name),
            escape(&t.expression),
            100.0 * t.share_of_t,
            t.noise_floor,
            t.mean_abs,
            t.rmse,
            t.relative_mse,
            t.flip
        );
    }
    h.push_str("</table><h2>Parameters</h2><pre>");
    h.push_str(&escape(
        &serde_json::to_string_pretty(parameters).unwrap_or_default(),
    ));
    h.push_str("</pre></body></html>\n");
    h
}
