//! Writing a rendered [`Frame`] to a directory.
//!
//! * `render.exr`: layers `direct`, `indirect`, `combined` (linear radiance, W/m^2/sr);
//! * `direct.png`, `indirect.png`, `combined.png`: previews (exposure, clamp, sRGB);
//! * `rsm.exr` (`rsm-K.exr` for light `K` when the scene has several lights): the RSM's
//!   `position.X/Y/Z` (m), `normal.X/Y/Z`, `flux.R/G/B` (W), `depth.Z` (m along the
//!   light's axis; `inf` where empty). A point light's cube map is written as one image
//!   `N` wide and `6N` tall, the faces stacked in face order (`rsm::cube`).
//!
//! Every file is written atomically (a temporary name, then a rename).

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::error::Result;
use crate::image::{atomic, exr, png};
use crate::render::Frame;
use crate::rsm::Rsm;

/// The paths of the files [`write_frame`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WrittenFiles {
    /// The multi-layer radiance EXR.
    pub render_exr: PathBuf,
    /// The PNG previews, `(layer, path)`.
    pub previews: Vec<(String, PathBuf)>,
    /// The RSM EXRs, one per light.
    pub rsm_exr: Vec<PathBuf>,
}

/// Writes `frame` into `dir` (created if needed), previews tone-mapped with `exposure`
/// stops. The files are written side by side on the rayon pool (each file's bytes are a
/// function of its image alone, so the bytes do not depend on the threads); when several
/// fail, the error is that of the first in the order of the module documentation.
pub fn write_frame(frame: &Frame, dir: &Path, exposure: f32) -> Result<WrittenFiles> {
    atomic::ensure_dir(dir)?;
    let (w, h) = (frame.direct.width, frame.direct.height);
    let render_exr = dir.join("render.exr");
    let layers = [
        ("direct", &frame.direct),
        ("indirect", &frame.indirect),
        ("combined", &frame.combined),
    ];
    let previews: Vec<(String, PathBuf)> = layers
        .iter()
        .map(|(name, _)| (name.to_string(), dir.join(format!("{name}.png"))))
        .collect();
    let rsm_exr: Vec<PathBuf> = (0..frame.rsms.len())
        .map(|k| dir.join(rsm_file_name(k, frame.rsms.len())))
        .collect();
    // One job per file: the EXR, the previews, the RSMs.
    let jobs = 1 + layers.len() + frame.rsms.len();
    let results: Vec<Result<()>> = (0..jobs)
        .into_par_iter()
        .map(|job| match job {
            0 => {
                let exr_layers: Vec<exr::Layer> = layers
                    .iter()
                    .map(|(name, img)| exr::Layer::rgb(name, &img.pixels))
                    .collect();
                exr::write_layers(&render_exr, w, h, &exr_layers)
            }
            k if k <= layers.len() => {
                png::write_preview(&previews[k - 1].1, layers[k - 1].1, exposure)
            }
            k => {
                let r = k - 1 - layers.len();
                write_rsm(&rsm_exr[r], &frame.rsms[r])
            }
        })
        .collect();
    results.into_iter().collect::<Result<Vec<()>>>()?;
    Ok(WrittenFiles {
        render_exr,
        previews,
        rsm_exr,
    })
}

/// Whether [`write_frame`] writes a file named `name` for a scene of `lights` lights
/// (`render.exr`, the three previews, the RSM files of [`rsm_file_name`]): the names an
/// [`OutputGuard`](atomic::OutputGuard) checks in the output directory before the work.
pub fn writes_file(name: &str, lights: usize) -> bool {
    matches!(
        name,
        "render.exr" | "direct.png" | "indirect.png" | "combined.png"
    ) || (0..lights).any(|k| rsm_file_name(k, lights) == name)
}

/// The RSM file name of light `k` of `lights`: `rsm.exr` for a single light, `rsm-K.exr`
/// when there are several.
pub fn rsm_file_name(k: usize, lights: usize) -> String {
    if lights == 1 {
        "rsm.exr".to_string()
    } else {
        format!("rsm-{k}.exr")
    }
}

/// Writes one RSM as a multi-layer EXR: `position.X/Y/Z`, `normal.X/Y/Z`, `flux.R/G/B`,
/// `depth.Z` (see the module documentation).
pub fn write_rsm(path: &Path, rsm: &Rsm) -> Result<()> {
    let n = rsm.size();
    // N x N for a planar map, N x 6N (the faces stacked) for a cube map.
    let rows = (rsm.depth.len() / (n.max(1) as usize)) as u32;
    exr::write_layers(
        path,
        n,
        rows,
        &[
            exr::Layer::xyz("position", &rsm.position),
            exr::Layer::xyz("normal", &rsm.normal),
            exr::Layer::rgb("flux", &rsm.flux),
            exr::Layer::depth("depth", &rsm.depth),
        ],
    )
}
