//! `rsm merge`: the tiles of a ground-truth run (`rsm reference --tile K/N`, one directory
//! each) back into the frame, bit-identical to the run of the whole frame.
//!
//! A tile's directory holds its `reference.exr` (the band of rows,
//! [`crate::render::tile`]) and `tile.json` ([`TileManifest`]): which tile it is, the frame's
//! size, the samples per pixel, and the run's parameters. The merge refuses tiles of
//! different runs (any parameter differs), a tile given twice, a missing tile, and a band
//! whose size is not the one its manifest names; the message names the file.

use std::path::{Path, PathBuf};

use glam::Vec3;
use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::image::{Image, atomic, exr};
use crate::render::tile::Tile;
use crate::scene::camera::{MAX_IMAGE_PIXELS, MAX_IMAGE_SIDE};
use crate::study::reference::{ReferenceFiles, ReferenceImages, write_reference_images};
use crate::trace::estimate::Estimate;

/// The file that describes a tile, beside its images.
pub const MANIFEST: &str = "tile.json";

/// What `tile.json` says.
#[derive(Clone, Debug, PartialEq)]
pub struct TileManifest {
    /// Which tile.
    pub tile: Tile,
    /// The whole frame's width and height in pixels.
    pub frame: [u32; 2],
    /// The frame rows this tile holds.
    pub rows: [u32; 2],
    /// Ground-truth samples per pixel.
    pub spp: u32,
    /// The run's parameters (everything that decides a pixel's value), compared between
    /// tiles.
    pub parameters: Value,
}

impl TileManifest {
    /// The manifest as JSON.
    pub fn to_json(&self) -> Value {
        json!({
            "format": "rsm-reference tile",
            "version": 1,
            "command": "reference",
            "tile": { "index": self.tile.index, "count": self.tile.count },
            "frame": { "width": self.frame[0], "height": self.frame[1] },
            "rows": self.rows,
            "spp": self.spp,
            "parameters": self.parameters,
        })
    }

    /// Writes `tile.json` into `dir` (atomically).
    pub fn write(&self, dir: &Path) -> Result<PathBuf> {
        let path = dir.join(MANIFEST);
        let text = serde_json::to_string_pretty(&self.to_json())
            .map_err(|e| Error::write(&path, std::io::Error::other(e.to_string())))?;
        atomic::write_atomically(&path, |w| {
            use std::io::Write;
            w.write_all(text.as_bytes())?;
            w.write_all(b"\n")
        })?;
        Ok(path)
    }

    /// Reads `dir/tile.json`; errors name the file and the field.
    pub fn read(dir: &Path) -> Result<TileManifest> {
        let path = dir.join(MANIFEST);
        let bad = |message: String| Error::Image {
            path: path.clone(),
            message,
        };
        let text = crate::scene::mesh::read_text_with_limit(&path, 1 << 24)?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not a tile manifest (JSON: {e})")))?;
        if v["format"] != "rsm-reference tile" || v["command"] != "reference" {
            return Err(bad(
                "not a tile of `rsm reference --tile` (its `format` or `command`)".into(),
            ));
        }
        let whole = |value: &Value, field: &str| {
            value
                .as_u64()
                .and_then(|n| u32::try_from(n).ok())
                .ok_or_else(|| bad(format!("`{field}` must be a whole number")))
        };
        let tile = Tile {
            index: whole(&v["tile"]["index"], "tile.index")?,
            count: whole(&v["tile"]["count"], "tile.count")?,
        };
        let frame = [
            whole(&v["frame"]["width"], "frame.width")?,
            whole(&v["frame"]["height"], "frame.height")?,
        ];
        let rows = [
            whole(&v["rows"][0], "rows[0]")?,
            whole(&v["rows"][1], "rows[1]")?,
        ];
        let spp = whole(&v["spp"], "spp")?;
        let [w, h] = frame;
        if w == 0
            || h == 0
            || w > MAX_IMAGE_SIDE
            || h > MAX_IMAGE_SIDE
            || u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS
        {
            return Err(bad(format!(
                "frame {w}x{h} is out of range (sides 1..={MAX_IMAGE_SIDE}, at most \
                 {MAX_IMAGE_PIXELS} pixels)"
            )));
        }
        if tile.count == 0 || tile.count > Tile::MAX_COUNT.min(h) || tile.index >= tile.count {
            return Err(bad(format!(
                "tile {}/{} does not exist in a frame {h} rows high",
                tile.index, tile.count
            )));
        }
        let expected = tile.rows(frame[1]);
        if rows != [expected.start, expected.end] || rows[0] >= rows[1] {
            return Err(bad(format!(
                "rows {rows:?} are not tile {tile}'s rows {expected:?} of a frame {} rows high",
                frame[1]
            )));
        }
        if spp < 2 {
            return Err(bad(format!("`spp` {spp} is below 2")));
        }
        Ok(TileManifest {
            tile,
            frame,
            rows,
            spp,
            parameters: v["parameters"].clone(),
        })
    }
}

/// The reference images of a merged frame.
pub struct MergedReference {
    /// `T`.
    pub t: Estimate,
    /// `U`.
    pub u: Estimate,
    /// The ray-traced direct light.
    pub direct_traced: Image,
    /// The ray-traced direct light with its halves, when the tiles hold them (the box
    /// pixel filter).
    pub direct_traced_estimate: Option<Estimate>,
    /// The shadow-mapped direct light.
    pub direct: Image,
    /// The manifest every tile shared (its `tile` is the first tile's).
    pub manifest: TileManifest,
}

impl MergedReference {
    /// The images, as [`write_reference_images`] takes them.
    pub fn images(&self) -> ReferenceImages<'_> {
        ReferenceImages {
            t: &self.t,
            u: &self.u,
            direct_traced: &self.direct_traced,
            direct_traced_estimate: self.direct_traced_estimate.as_ref(),
            direct: &self.direct,
            quantities: crate::study::decomposition::Quantities::ALL,
        }
    }
}

/// The layers of `reference.exr` that are pasted (the `_se` layers follow from the halves);
/// the last two only when the tiles have them (the box pixel filter's direct light).
const LAYERS: [&str; 10] = [
    "T",
    "T_a",
    "T_b",
    "U",
    "U_a",
    "U_b",
    "direct_traced",
    "direct",
    "direct_traced_a",
    "direct_traced_b",
];

/// How many of [`LAYERS`] every tile holds.
const ALWAYS: usize = 8;

/// Reads the tiles in `dirs` (any order) and pastes them into the frame.
pub fn merge_reference_tiles(dirs: &[PathBuf]) -> Result<MergedReference> {
    let Some(first_dir) = dirs.first() else {
        return Err(Error::parameter("TILE_DIR", "no tile directory given"));
    };
    let first = TileManifest::read(first_dir)?;
    let [w, h] = first.frame;
    let count = first.tile.count;
    let mut seen: Vec<Option<&Path>> = vec![None; count as usize];
    let mut planes: Vec<Vec<Vec3>> = vec![vec![Vec3::ZERO; w as usize * h as usize]; LAYERS.len()];
    // Whether the tiles hold the direct light's halves: the first tile read decides, and
    // every other tile must agree.
    let mut halves: Option<bool> = None;
    for dir in dirs {
        let m = TileManifest::read(dir)?;
        let manifest = dir.join(MANIFEST);
        let differs = |what: &str| Error::Image {
            path: manifest.clone(),
            message: format!(
                "{what} differs from {}'s: the tiles are not of one run",
                first_dir.join(MANIFEST).display()
            ),
        };
        if m.tile.count != count {
            return Err(differs("the tile count"));
        }
        if m.frame != first.frame {
            return Err(differs("the frame size"));
        }
        if m.spp != first.spp {
            return Err(differs("`spp`"));
        }
        if m.parameters != first.parameters {
            return Err(differs("`parameters`"));
        }
        if let Some(other) = seen[m.tile.index as usize] {
            return Err(Error::Image {
                path: manifest,
                message: format!("tile {} is also in {}", m.tile, other.display()),
            });
        }
        seen[m.tile.index as usize] = Some(dir);
        let exr_path = dir.join("reference.exr");
        let set = exr::read_channels(&exr_path)?;
        let band_rows = m.rows[1] - m.rows[0];
        if set.width != w || set.height != band_rows {
            return Err(Error::Image {
                path: exr_path,
                message: format!(
                    "is {}x{}; tile {} of a {w}x{h} frame is {w}x{band_rows}",
                    set.width, set.height, m.tile
                ),
            });
        }
        let offset = m.rows[0] as usize * w as usize;
        let has = set.rgb_layers().contains(&"direct_traced_a");
        if *halves.get_or_insert(has) != has {
            return Err(Error::Image {
                path: exr_path,
                message: "the ray-traced direct light's halves (direct_traced_a) are in some \
                          tiles but not in others: the tiles are not of one run"
                    .into(),
            });
        }
        let used = if has { LAYERS.len() } else { ALWAYS };
        for (plane, name) in planes.iter_mut().zip(LAYERS).take(used) {
            let band = set.rgb(Some(name))?;
            plane[offset..offset + band.pixels.len()].copy_from_slice(&band.pixels);
        }
    }
    let missing: Vec<String> = seen
        .iter()
        .enumerate()
        .filter(|(_, d)| d.is_none())
        .map(|(k, _)| format!("{k}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::parameter(
            "TILE_DIR",
            format!("tiles missing: {}", missing.join(", ")),
        ));
    }
    let image = |pixels: Vec<Vec3>| Image {
        width: w,
        height: h,
        pixels,
    };
    let mut planes = planes.into_iter().map(image);
    let mut next = || planes.next().unwrap_or_else(|| Image::new(w, h));
    let n_a = first.spp.div_ceil(2);
    let n_b = first.spp - n_a;
    let mut estimate = || Estimate {
        mean: next(),
        half_a: next(),
        half_b: next(),
        n_a,
        n_b,
    };
    let t = estimate();
    let u = estimate();
    let direct_traced = next();
    let direct = next();
    let (half_a, half_b) = (next(), next());
    let direct_traced_estimate = (halves == Some(true)).then(|| Estimate {
        mean: direct_traced.clone(),
        half_a,
        half_b,
        n_a,
        n_b,
    });
    Ok(MergedReference {
        t,
        u,
        direct_traced,
        direct_traced_estimate,
        direct,
        manifest: first,
    })
}

/// Merges the tiles in `dirs` and writes the frame's `reference.exr` and previews into
/// `out` ([`write_reference_images`]), with the previews at `exposure` stops (`None`: from
/// `T`, as `rsm reference` chooses it). `out` may not be one of the tile directories.
pub fn merge_reference(
    dirs: &[PathBuf],
    out: &Path,
    exposure: Option<f32>,
) -> Result<(MergedReference, ReferenceFiles)> {
    let inputs = dirs
        .iter()
        .flat_map(|d| [d.join("reference.exr"), d.join(MANIFEST)]);
    let guard = atomic::OutputGuard::new(inputs);
    for name in ["reference.exr", "T.png", "U.png", "direct_traced.png"] {
        guard.check(&out.join(name))?;
    }
    let merged = merge_reference_tiles(dirs)?;
    let files = write_reference_images(merged.images(), exposure, out)?;
    Ok((merged, files))
}
