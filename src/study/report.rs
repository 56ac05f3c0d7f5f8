//! The study's files: the multi-layer EXR, the PNG previews and error maps,
//! `metrics.json`, and a self-contained HTML report (images inline, no network); and a
//! sweep's files ([`write_sweep`]): `sweep.csv`, the plots, and its report.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use rayon::prelude::*;
use serde_json::json;

use crate::error::{Error, Result};
use crate::image::{Image, atomic, exr, legend, png};
use crate::study::decomposition::{StudyImages, StudyMetrics, StudySettings};
use crate::study::flip;
use crate::study::html::escape;
use crate::study::sweep::{self, SweepResult};
use crate::study::table;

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

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    atomic::write_atomically(path, |w| std::io::Write::write_all(w, bytes))
}

/// Writes the study into `dir`: `study.exr`, a PNG per quantity (one exposure shared by
/// the indirect quantities, another by the two direct-light images), an error map per
/// term with its legend (`error_NAME.png`, blue negative, red positive, grey no surface,
/// each with its own scale, [`crate::image::legend`]), `metrics.json` and `report.html`. `scene_name` and `parameters` describe the run.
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
        layers.push(exr::Layer::rgb(name, &img.pixels));
    }
    layers.push(exr::Layer::rgb("direct", &images.direct.pixels));
    layers.push(exr::Layer::rgb(
        "direct_traced",
        &images.direct_traced.pixels,
    ));
    layers.push(exr::Layer::rgb("T_se", &t_se.pixels));
    layers.push(exr::Layer::rgb("U_se", &u_se.pixels));
    for ((_, _, img), name) in differences.iter().zip(&layer_names) {
        layers.push(exr::Layer::rgb(name, &img.pixels));
    }
    // With several lights, each light's quantities and terms as `lightL.NAME` layers.
    let mut light_layers: Vec<(String, Image)> = Vec::new();
    for (l, light) in images.lights.iter().enumerate() {
        for (name, img) in [
            ("S", &light.s),
            ("I", &light.i),
            ("Dr", &light.dr),
            ("D", &light.d),
            ("U", &light.u.mean),
            ("T", &light.t.mean),
        ] {
            light_layers.push((format!("light{l}.{name}"), img.clone()));
        }
        for (name, _, a, b) in light.terms() {
            light_layers.push((
                format!("light{l}.error_{name}"),
                StudyImages::difference(a, b),
            ));
        }
    }
    for (name, img) in &light_layers {
        layers.push(exr::Layer::rgb(name, &img.pixels));
    }
    let exr_path = dir.join("study.exr");
    exr::write_layers(&exr_path, w, h, &layers)?;

    // Previews with one exposure, so that the images compare by eye.
    let figures = figures(images, metrics)?;
    let mut pngs = Vec::new();
    for f in figures.previews.iter().chain(&figures.errors) {
        let path = dir.join(&f.file);
        write_bytes(&path, &f.png)?;
        pngs.push(path);
    }
    let scales: serde_json::Map<String, serde_json::Value> = figures
        .errors
        .iter()
        .map(|f| (f.name.clone(), json!(f.scale)))
        .collect();
    let floors = sweep::noise_floors(images, metrics.relative_eps);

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
        "error_map_scales": scales,
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| Error::write(&metrics_path, std::io::Error::other(e.to_string())))?;
    write_bytes(&metrics_path, text.as_bytes())?;

    let report_path = dir.join("report.html");
    let html = report_html(scene_name, parameters, metrics, &figures, &floors);
    write_bytes(&report_path, html.as_bytes())?;
    Ok(StudyFiles {
        exr: exr_path,
        metrics: metrics_path,
        report: report_path,
        pngs,
    })
}

/// One inline image of a report.
pub struct Figure {
    /// The quantity's or the term's name (`S`, `sampling`).
    pub name: String,
    /// Its title (`S`, `sampling: S - Dr`, ...).
    pub title: String,
    /// Its caption.
    pub caption: String,
    /// The file name it is written under by [`write_study`].
    pub file: String,
    /// The PNG file's bytes.
    pub png: Vec<u8>,
    /// For an error map, its saturation value, W/m^2/sr; `None` for a preview.
    pub scale: Option<f32>,
}

/// A study's images as PNGs: the previews, and the error maps of every term with their
/// legends.
pub struct Figures {
    /// The previews in pipeline order: the two direct-light images (shadow-mapped, ray
    /// traced; at [`Figures::direct_exposure`]), then the indirect quantities from the
    /// truth to the method, `T, U, D, Dr, S, I` (at [`StudyMetrics::exposure`]). Each has
    /// its caption burnt in below the image ([`legend::preview_caption`]: what it is, the
    /// unit, the exposure and the radiance shown white).
    pub previews: Vec<Figure>,
    /// The error maps, in the order of [`StudyImages::terms`], each at its own scale:
    /// [`legend::robust_scale`] of the term's channel mean over the covered pixels.
    pub errors: Vec<Figure>,
    /// The exposure (stops) of the direct-light previews: their own
    /// ([`flip::auto_exposure`] of the shadow-mapped direct light over the covered pixels),
    /// since direct light is far brighter than one bounce.
    pub direct_exposure: f32,
}

/// Encodes a study's previews and error maps (see [`Figures`]).
pub fn figures(images: &StudyImages, metrics: &StudyMetrics) -> Result<Figures> {
    let (w, h) = (images.s.width, images.s.height);
    let mask = images.mask();
    let exposure = metrics.exposure;
    let direct_exposure = flip::auto_exposure(&images.direct, Some(&mask));
    let previews_list: [(&str, &str, &Image, f32); 8] = [
        (
            "direct",
            "shadow-mapped direct light",
            &images.direct,
            direct_exposure,
        ),
        (
            "direct_traced",
            "ray-traced direct light",
            &images.direct_traced,
            direct_exposure,
        ),
        (
            "T",
            "true one-bounce (path traced)",
            &images.t.mean,
            exposure,
        ),
        ("U", "unoccluded one-bounce", &images.u.mean, exposure),
        ("D", "exhaustive RSM over the map", &images.d, exposure),
        ("Dr", "exhaustive RSM over the disc", &images.dr, exposure),
        ("S", "sampled RSM", &images.s, exposure),
        ("I", "interpolated RSM", &images.i, exposure),
    ];
    // The figures are encoded side by side on the rayon pool (each one's bytes depend on
    // its image alone), kept in their order; the first failure in that order is the error.
    let previews: Vec<Result<Figure>> = previews_list
        .par_iter()
        .map(|&(name, what, img, stops)| {
            let file = format!("{name}.png");
            let caption = legend::preview_caption(&format!("{name}: {what}"), stops);
            let (cw, ch, rgb) = legend::with_caption(&png::to_srgb8(img, stops), w, h, &caption);
            let png = png::encode_rgb8(Path::new(&file), cw, ch, &rgb)?;
            Ok(Figure {
                name: name.to_string(),
                title: name.to_string(),
                caption: format!("{what}; exposure {stops:+.2} stops"),
                file,
                png,
                scale: None,
            })
        })
        .collect();
    let previews = previews.into_iter().collect::<Result<Vec<Figure>>>()?;
    let errors: Vec<Result<Figure>> = images
        .terms()
        .par_iter()
        .map(|&(name, expr, a, b)| {
            let d = StudyImages::difference(a, b);
            let values: Vec<f32> = d
                .pixels
                .iter()
                .zip(&mask)
                .map(|(p, &m)| if m { (p.x + p.y + p.z) / 3.0 } else { 0.0 })
                .collect();
            let scale = legend::robust_scale(&values, &mask);
            let value = scale.value;
            let (left, right) = expr.split_once(" - ").unwrap_or((expr, "the reference"));
            let file = format!("error_{name}.png");
            let png = legend::ErrorLegend {
                title: format!("{name} error {expr}, mean of R, G, B"),
                unit: "W/(m^2 sr)".into(),
                positive: format!("{left} > {right}"),
                scale,
                not_measured: "no surface".into(),
            }
            .encode_png(Path::new(&file), &values, &mask, w, h)?;
            Ok(Figure {
                name: name.to_string(),
                title: format!("{name}: {expr}"),
                caption: format!("saturates at +-{} W/(m^2 sr)", legend::format_value(value)),
                file,
                png,
                scale: Some(value),
            })
        })
        .collect();
    let errors = errors.into_iter().collect::<Result<Vec<Figure>>>()?;
    Ok(Figures {
        previews,
        errors,
        direct_exposure,
    })
}

/// The reports' style sheet: figures in a six-column grid that follows the pipeline, and
/// tables whose numbers never wrap (a wide table scrolls sideways instead).
const STYLE: &str = "body{font-family:sans-serif;margin:2em;max-width:1500px;line-height:1.35}\
table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #999;padding:3px 8px;text-align:right}\
td{white-space:nowrap;font-variant-numeric:tabular-nums}th{background:#eee;vertical-align:bottom}\
td:first-child,th:first-child{text-align:left}.scroll{overflow-x:auto}\
.grid{display:grid;grid-template-columns:repeat(6,minmax(0,1fr));gap:8px;align-items:start}\
figure{margin:0}figure img{width:100%;image-rendering:pixelated;display:block}\
figcaption{font-size:80%}.plot svg{max-width:100%;height:auto}code{background:#f4f4f4}\
.plots{display:grid;grid-template-columns:repeat(auto-fill,minmax(560px,1fr));gap:8px}\
h3{margin:1em 0 0.3em}.nw{white-space:nowrap}";

/// An `<img>` with a PNG data URI.
fn img_tag(alt: &str, png: &[u8]) -> String {
    format!(
        "<img alt=\"{}\" src=\"data:image/png;base64,{}\">",
        escape(alt),
        b64(png)
    )
}

/// One `<figure>` of the grid, or an empty cell for `None`.
fn figure_html(f: Option<&Figure>) -> String {
    match f {
        Some(f) => format!(
            "<figure>{}<figcaption><b>{}</b>: {}</figcaption></figure>",
            img_tag(&f.title, &f.png),
            escape(&f.title),
            escape(&f.caption)
        ),
        None => "<div></div>".into(),
    }
}

/// The images section, laid out as a paper's figure in pipeline order: the direct light;
/// then the one-bounce quantities from the truth to the method (`T, U, D, Dr, S, I`: each
/// step drops one thing), with the error term of each step under the quantity it leads
/// to; then the totals.
fn images_html(f: &Figures, exposure: f32) -> String {
    let preview = |n: &str| f.previews.iter().find(|p| p.name == n);
    let error = |n: &str| f.errors.iter().find(|e| e.name == n);
    let mut h = String::new();
    let _ = write!(
        h,
        "<h2>Images</h2><p>Outgoing radiance, tone mapped (exposure, clamp, sRGB). The \
         direct light has its own exposure ({:+.2} stops); the one-bounce images share one \
         ({exposure:+.2} stops, chosen from T), so that they compare by eye. Each error map \
         has its own scale (the 99th percentile of its |error| over the covered pixels, \
         written in its caption and in its legend): blue negative, white zero, red \
         positive, grey no surface. Open an image alone to see it at full size with its \
         legend.</p><h3>Direct light</h3><div class=\"grid\">{}{}</div>",
        f.direct_exposure,
        figure_html(preview("direct")),
        figure_html(preview("direct_traced")),
    );
    h.push_str(
        "<h3>One-bounce indirect light, from the truth to the method</h3><p>Left to right, \
         each step drops one thing: visibility between the bounce and the receiver (U), the \
         continuous surfaces for the map's texels (D), the texels outside the disc (Dr), the \
         texels not sampled (S), the pixels not gathered (I). Under each quantity, the error \
         of the step that led to it.</p><div class=\"grid\">",
    );
    for n in ["T", "U", "D", "Dr", "S", "I"] {
        h.push_str(&figure_html(preview(n)));
    }
    h.push_str(&figure_html(None));
    for n in [
        "visibility",
        "discretization",
        "truncation",
        "sampling",
        "interpolation",
    ] {
        h.push_str(&figure_html(error(n)));
    }
    h.push_str("</div><h3>Total error</h3><div class=\"grid\">");
    h.push_str(&figure_html(error("total")));
    h.push_str(&figure_html(error("total_sampled")));
    h.push_str("</div>");
    h
}

/// The metrics table of a study's terms, with the references' noise floors.
fn terms_table_html(m: &StudyMetrics, floors: &[(f64, f64)]) -> String {
    let mut h = String::new();
    let _ = write!(
        h,
        "<div class=\"scroll\"><table><tr><th>term</th><th>expression</th><th>mean (channel avg)</th>\
         <th>share of mean(T)</th><th>noise floor of the mean</th><th>mean abs</th><th>RMSE</th>\
         <th>relative MSE <span class=\"nw\">(eps {:.0e})</span></th><th>relative MSE noise floor</th><th>FLIP</th></tr>",
        m.relative_eps
    );
    for (k, t) in m.terms.iter().enumerate() {
        let mean = (t.mean[0] + t.mean[1] + t.mean[2]) / 3.0;
        let floor = floors.get(k).map(|f| f.0).unwrap_or(0.0);
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&t.name),
            escape(&t.expression),
            fmt_value(mean),
            fmt_share(t.share_of_t),
            fmt_value(t.noise_floor),
            fmt_value(t.mean_abs),
            fmt_value(t.rmse),
            fmt_value(t.relative_mse),
            fmt_value(floor),
            fmt_flip(t.flip)
        );
    }
    h.push_str("</table></div>");
    h
}

/// `S` and `I` against `T` after the best single scale factor.
fn scale_fit_html(m: &StudyMetrics) -> String {
    let mut h = String::from(
        "<h2>Structure and scale</h2><p>Engines use their own intensity scales; the best          single factor <code>s* = sum X T / sum X<sup>2</sup></code> (least squares over the          covered pixels' channels) separates the scale from the structure: the error that          remains after it is what no intensity slider can fix.</p><table><tr>         <th>quantity</th><th>s*</th><th>relative MSE of s* X vs T</th><th>RMSE of s* X vs T</th></tr>",
    );
    for f in &m.scale_fits {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:.4}</td><td>{}</td><td>{}</td></tr>",
            escape(&f.quantity),
            f.factor,
            fmt_value(f.relative_mse),
            fmt_value(f.rmse)
        );
    }
    h.push_str("</table>");
    h
}

/// The split of each light of a scene with several (nothing for one light).
fn per_light_html(m: &StudyMetrics) -> String {
    if m.per_light.is_empty() {
        return String::new();
    }
    let mut h = String::from(
        "<h2>Error terms per light</h2><p>Every quantity is linear in the light, so the \
         scene's terms above are the sums of these. Shares are of that light's mean(T).</p>\
         <div class=\"scroll\"><table><tr><th>light</th><th>kind</th><th>mean(T)</th><th>noise floor of mean(T)</th>",
    );
    let names: Vec<&str> = m.terms.iter().map(|t| t.name.as_str()).collect();
    for n in &names {
        let _ = write!(h, "<th>{}</th>", escape(n));
    }
    h.push_str("</tr>");
    for l in &m.per_light {
        let t_mean = l
            .means
            .iter()
            .find(|(n, _)| n == "T")
            .map_or(0.0, |(_, v)| (v[0] + v[1] + v[2]) / 3.0);
        let _ = write!(
            h,
            "<tr><td>light[{}]</td><td>{}</td><td>{}</td><td>{}</td>",
            l.light,
            escape(&l.kind),
            fmt_value(t_mean),
            fmt_value(l.t_standard_error)
        );
        for t in &l.terms {
            let _ = write!(
                h,
                "<td>{} <small>(&plusmn;{})</small></td>",
                fmt_share(t.share_of_t),
                fmt_share(if t_mean != 0.0 {
                    t.noise_floor / t_mean
                } else {
                    0.0
                })
            );
        }
        h.push_str("</tr>");
    }
    h.push_str("</table></div>");
    h
}

/// How the reports write a metric's value (`1.2345e-3`).
pub fn fmt_value(v: f64) -> String {
    format!("{v:.4e}")
}

/// How the reports write a share of mean(T) (`+12.34%`).
pub fn fmt_share(v: f64) -> String {
    format!("{:+.2}%", 100.0 * v)
}

/// How the reports write a FLIP value (`0.1234`).
pub fn fmt_flip(v: f64) -> String {
    format!("{v:.4}")
}

fn head_html(title: &str) -> String {
    format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>{}</title>\
         <style>{STYLE}</style></head><body>",
        escape(title)
    )
}

fn noise_html(m: &StudyMetrics) -> String {
    format!(
        "<p><b>Noise floor.</b> T and U are Monte Carlo estimates: the standard error of \
         mean(T) is {:.3e} and of mean(U) {:.3e} W/(m<sup>2</sup> sr). A term's mean within \
         about twice its noise floor is not distinguishable from zero, and a relative MSE near \
         its noise floor is the references' noise, not the RSM's error. Interpolation \
         recomputed {:.2}% of the covered pixels.</p>",
        m.t_standard_error,
        m.u_standard_error,
        100.0 * m.recomputed_fraction
    )
}

fn report_html(
    scene: &str,
    parameters: &serde_json::Value,
    m: &StudyMetrics,
    figures: &Figures,
    floors: &[(f64, f64)],
) -> String {
    let mut h = head_html(&format!("RSM error study: {scene}"));
    let _ = write!(
        h,
        "<h1>RSM error study</h1><p>Scene: <code>{}</code></p>",
        escape(scene)
    );
    h.push_str(&intro_html(m.covered_pixels));
    h.push_str(&images_html(figures, m.exposure));
    h.push_str("<h2>Error terms</h2>");
    h.push_str(&terms_table_html(m, floors));
    h.push_str(&scale_fit_html(m));
    h.push_str(&noise_html(m));
    h.push_str(&per_light_html(m));
    h.push_str("<h2>Means</h2><table><tr><th>quantity</th><th>mean R, G, B</th></tr>");
    for (name, v) in &m.means {
        let _ = write!(h, "<tr><td>{}</td><td>{}</td></tr>", escape(name), fmt3(*v));
    }
    h.push_str("</table>");
    h.push_str(&parameters_html(parameters));
    h.push_str("</body></html>\n");
    h
}

fn intro_html(covered: usize) -> String {
    format!(
        "<p>Every image is outgoing radiance, W/(m<sup>2</sup> sr); the RSM quantities, T and U \
         are one-bounce indirect light, and every number is over the {covered} pixels that see \
         a surface. The split: <code>I - T = (I - S) + (S - Dr) + (Dr - D) + (D - U) + (U - T)</code> \
         (interpolation, sampling, truncation, discretization, visibility).</p>"
    )
}

/// The run's parameters as a table: one row per leaf of `parameters`, named by its path
/// (`gather.r_max`), arrays on one row; numbers as [`fmt_parameter`] writes them.
fn parameters_html(parameters: &serde_json::Value) -> String {
    let mut rows = Vec::new();
    parameter_rows("", parameters, &mut rows);
    let mut h = String::from("<h2>Parameters</h2><table><tr><th>parameter</th><th>value</th></tr>");
    for (name, value) in rows {
        let _ = write!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td></tr>",
            escape(&name),
            escape(&value)
        );
    }
    h.push_str("</table>");
    h
}

/// Flattens `v` into `(path, text)` rows: objects by key, everything else one row.
fn parameter_rows(path: &str, v: &serde_json::Value, rows: &mut Vec<(String, String)>) {
    match v {
        serde_json::Value::Object(map) if !map.is_empty() => {
            for (k, child) in map {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                parameter_rows(&p, child, rows);
            }
        }
        other => rows.push((path.to_string(), fmt_parameter(other))),
    }
}

/// A parameter's value as the reports write it. A number that is an `f32` widened to
/// `f64` (every float parameter is an `f32`) is written in the shortest form that reads
/// back as that `f32` (`0.278`, not `0.27799999713897705`); other numbers in their
/// shortest `f64` form; both in plain digits from 1e-4 to 1e9, as `1.5e-7` beyond; strings bare; arrays as comma-separated lists.
pub fn fmt_parameter(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Number(n) => {
            if let Some(i) = n.as_i64() {
                i.to_string()
            } else if let Some(u) = n.as_u64() {
                u.to_string()
            } else {
                let x = n.as_f64().unwrap_or(f64::NAN);
                let narrow = x as f32;
                // Plain digits for moderate magnitudes, `1.5e-7` beyond.
                let plain = x == 0.0 || (1e-4..1e9).contains(&x.abs());
                match (f64::from(narrow) == x, plain) {
                    (true, true) => narrow.to_string(),
                    (true, false) => format!("{narrow:e}"),
                    (false, true) => x.to_string(),
                    (false, false) => format!("{x:e}"),
                }
            }
        }
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Array(items) => items
            .iter()
            .map(fmt_parameter)
            .collect::<Vec<_>>()
            .join(", "),
        serde_json::Value::Null => "none".into(),
        other => other.to_string(),
    }
}

/// The paths [`write_sweep`] wrote.
#[derive(Clone, Debug, Default)]
pub struct SweepFiles {
    /// `sweep.csv`.
    pub csv: PathBuf,
    /// `report.html`.
    pub report: PathBuf,
    /// Every plot, SVG and PNG (`NAME.svg`, `NAME.png`).
    pub plots: Vec<PathBuf>,
    /// The estimator table ([`crate::study::table`]): `estimators.csv` and
    /// `estimators.md`.
    pub table: [PathBuf; 2],
}

/// The previews [`write_study`] writes, `NAME.png` (see [`figures`]).
const STUDY_PREVIEWS: [&str; 8] = ["direct", "direct_traced", "T", "U", "D", "Dr", "S", "I"];

/// Whether [`write_study`] may write a file named `name`: `study.exr`, `metrics.json`,
/// `report.html`, the previews (`S.png`, ...) and the error maps (`error_TERM.png`).
/// The names an [`OutputGuard`](crate::image::atomic::OutputGuard) checks in the output
/// directory before the work.
pub fn study_writes_file(name: &str) -> bool {
    matches!(name, "study.exr" | "metrics.json" | "report.html")
        || name
            .strip_suffix(".png")
            .is_some_and(|stem| STUDY_PREVIEWS.contains(&stem) || stem.starts_with("error_"))
}

/// Whether [`write_sweep`] may write a file named `name`: `sweep.csv`, `report.html`,
/// the estimator table (`estimators.csv`, `estimators.md`) and its plots (`cost` and
/// `TERM_vs_PARAMETER`, each as `.svg` and `.png`). See [`study_writes_file`].
pub fn sweep_writes_file(name: &str) -> bool {
    let plot = |stem: &str| stem == "cost" || stem.contains("_vs_");
    matches!(
        name,
        "sweep.csv" | "report.html" | "estimators.csv" | "estimators.md"
    ) || name.strip_suffix(".svg").is_some_and(plot)
        || name.strip_suffix(".png").is_some_and(plot)
}

/// Writes a sweep into `dir`: `sweep.csv`, the estimator table ([`table`]) as
/// `estimators.csv` and `estimators.md`, each plot of [`sweep::plots`] as `NAME.svg` and
/// `NAME.png`, and a self-contained `report.html` (the scene, the parameters, the
/// estimator table, the last point's images side by side with one exposure, its metrics
/// table, a table of every point, the plots inline as SVG, and the references' noise
/// floor).
pub fn write_sweep(
    result: &SweepResult,
    scene_name: &str,
    parameters: &serde_json::Value,
    dir: &Path,
) -> Result<SweepFiles> {
    atomic::ensure_dir(dir)?;
    let csv = dir.join("sweep.csv");
    write_bytes(&csv, sweep::csv_text(&result.rows).as_bytes())?;
    let table_rows = table::rows(scene_name, &result.rows);
    let table_files = [dir.join("estimators.csv"), dir.join("estimators.md")];
    write_bytes(&table_files[0], table::csv_text(&table_rows).as_bytes())?;
    write_bytes(&table_files[1], table::markdown(&table_rows).as_bytes())?;
    let plots = sweep::plots(&result.rows, &result.varies);
    let mut files = Vec::new();
    for p in &plots {
        let svg = dir.join(format!("{}.svg", p.name));
        write_bytes(&svg, p.plot.to_svg().as_bytes())?;
        let png = dir.join(format!("{}.png", p.name));
        write_bytes(&png, &p.plot.to_png()?)?;
        files.push(svg);
        files.push(png);
    }
    let figures = figures(&result.last_images, &result.last_metrics)?;
    let floors = sweep::noise_floors(&result.last_images, result.last_metrics.relative_eps);
    let mut html = sweep_html(result, scene_name, parameters, &figures, &floors, &plots);
    // The estimator table goes first, after the sweep's list of varied parameters.
    if let Some(at) = html.find("</ul>") {
        html.insert_str(at + "</ul>".len(), &table::html(&table_rows, escape));
    }
    let report = dir.join("report.html");
    write_bytes(&report, html.as_bytes())?;
    Ok(SweepFiles {
        csv,
        report,
        plots: files,
        table: table_files,
    })
}

fn sweep_html(
    r: &SweepResult,
    scene: &str,
    parameters: &serde_json::Value,
    figures: &Figures,
    floors: &[(f64, f64)],
    plots: &[sweep::NamedPlot],
) -> String {
    let m = &r.last_metrics;
    let mut h = head_html(&format!("RSM parameter sweep: {scene}"));
    let _ = write!(
        h,
        "<h1>RSM parameter sweep</h1><p>Scene: <code>{}</code>. {} points; the references T \
         and U were computed once and reused at every point.</p><ul>",
        escape(scene),
        r.rows.len()
    );
    for v in &r.varies {
        let values: Vec<String> = v.values.iter().map(|x| x.to_string()).collect();
        let _ = write!(
            h,
            "<li><code>{}</code> = {}</li>",
            escape(v.parameter.name()),
            escape(&values.join(", "))
        );
    }
    h.push_str("</ul>");
    h.push_str(&intro_html(m.covered_pixels));
    h.push_str(
        "<h2>Plots</h2><p>Relative MSE of each term against each swept parameter \
        (log-log; points averaged over the swept seeds; the legend gives the least-squares \
        slope in log-log, -1 being Monte Carlo's rate), and against time. The dashed line is \
        the references' noise floor where the term involves T or U.</p>",
    );
    h.push_str("<div class=\"plots\">");
    for p in plots {
        let _ = write!(
            h,
            "<div class=\"plot\" id=\"plot-{}\">{}</div>",
            escape(&p.name),
            p.plot.to_svg()
        );
    }
    h.push_str("</div>");
    let last: Vec<String> = r
        .last
        .values
        .iter()
        .map(|(p, v)| format!("{}={v}", p.name()))
        .collect();
    let _ = write!(
        h,
        "<h2>The last point</h2><p>Images and metrics of the last point computed: <code>{}</code>.</p>",
        escape(&last.join(" "))
    );
    h.push_str(&images_html(figures, m.exposure));
    h.push_str("<h2>Error terms of the last point</h2>");
    h.push_str(&terms_table_html(m, floors));
    h.push_str(&noise_html(m));
    h.push_str(
        "<h2>Every point</h2><p>Relative MSE of each term, and seconds per stage \
        (the full metrics are in <code>sweep.csv</code>).</p><div class=\"scroll\"><table><tr><th>#</th>",
    );
    for v in &r.varies {
        let _ = write!(h, "<th>{}</th>", escape(v.parameter.name()));
    }
    if let Some(first) = r.rows.first() {
        for t in &first.terms {
            let _ = write!(h, "<th>{}</th>", escape(&t.metrics.expression));
        }
    }
    h.push_str("<th>RSM s</th><th>S s</th><th>I s</th></tr>");
    for row in &r.rows {
        let _ = write!(h, "<tr><td>{}</td>", row.index);
        for v in &r.varies {
            let value = row
                .value(v.parameter)
                .map(|x| x.to_string())
                .unwrap_or_default();
            let _ = write!(h, "<td>{}</td>", escape(&value));
        }
        for t in &row.terms {
            let _ = write!(h, "<td>{}</td>", fmt_value(t.metrics.relative_mse));
        }
        let s = &row.seconds;
        let _ = write!(
            h,
            "<td>{:.3}</td><td>{:.3}</td><td>{:.3}</td></tr>",
            s.rsm, s.s, s.i
        );
    }
    h.push_str("</table></div>");
    h.push_str(&parameters_html(parameters));
    h.push_str("</body></html>\n");
    h
}

fn b64(bytes: &[u8]) -> String {
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn fmt3(v: [f64; 3]) -> String {
    format!("{:.4e}, {:.4e}, {:.4e}", v[0], v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_print_as_their_shortest_f32() {
        let v = json!({
            "camera": {"eye": [0.278f32, 0.273f32, -0.8f32], "fov": 39.3f32, "width": 640},
            "gather": {"r_max": 0.1f32, "estimator": "unbiased", "seed": 0},
            "exact": 0.1f64,
            "none": null,
        });
        let mut rows = Vec::new();
        parameter_rows("", &v, &mut rows);
        let get = |k: &str| rows.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str());
        assert_eq!(get("camera.eye"), Some("0.278, 0.273, -0.8"));
        assert_eq!(get("camera.fov"), Some("39.3"));
        assert_eq!(get("camera.width"), Some("640"));
        assert_eq!(get("gather.r_max"), Some("0.1"));
        assert_eq!(get("gather.estimator"), Some("unbiased"));
        assert_eq!(get("exact"), Some("0.1"));
        assert_eq!(get("none"), Some("none"));
        // An f64 that is no f32 keeps its own shortest form.
        assert_eq!(fmt_parameter(&json!(0.3f64)), "0.3");
        assert_eq!(fmt_parameter(&json!(1e300)), "1e300");
        assert_eq!(fmt_parameter(&json!(1.5e-7f32)), "1.5e-7");
        assert_eq!(fmt_parameter(&json!(1e20f32)), "1e20");
        let html = parameters_html(&v);
        assert!(
            html.contains("<td><code>gather.r_max</code></td><td>0.1</td>"),
            "{html}"
        );
        assert!(!html.contains("0.27799999"), "{html}");
    }
}
