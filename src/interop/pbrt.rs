//! The scene in pbrt-v4's scene format (`scene.pbrt`: direct light plus one bounce,
//! `direct.pbrt`: the direct light alone).
//!
//! | ours | pbrt-v4 |
//! | --- | --- |
//! | camera: eye, target, up, vertical `fov`, width x height | `Scale -1 1 1` (pbrt's camera space is left-handed, ours right-handed: without it the image is mirrored), `LookAt`, `Camera "perspective"` with `fov` the field of view of the image's *shorter* axis (ours when the image is wider than tall, else `2 atan(tan(fov/2) w/h)`); `Film "rgb"`; `PixelFilter "box"` of radius 0.5 |
//! | material: two-sided Lambertian, `Kd` (times the texture) | `Material "diffuse"` (two-sided in pbrt) with `rgb reflectance` or an `imagemap` texture (PFM, linear, bilinear, repeat) |
//! | mesh of one material | `Shape "plymesh"` |
//! | spot: `smoothstep-cos`, intensity [W/sr], beam `b` and cutoff `c` | `LightSource "spot"`: `rgb I`, `coneangle` = `c`, `conedelta` = `c - b` (degrees): `smoothstep(cos c, cos b, cos theta)`, our `smoothstep-cos` |
//! | point: intensity [W/sr] | `LightSource "point"`: `rgb I`, `from` |
//! | directional: irradiance [W/m^2], travel direction `d` | `LightSource "distant"`: `rgb L`, `from 0 0 0` `to d` |
//!
//! The integrator is `path` with `maxdepth` 2 (`scene.pbrt`: direct light and one bounce) or
//! 1 (`direct.pbrt`): pbrt counts bounces, Mitsuba path vertices (its `max_depth` is one
//! more). `scene.pbrt` minus `direct.pbrt` is our `T`.
//!
//! Units: pbrt-v4 turns an RGB light colour into a spectrum (`RGBIlluminantSpectrum`, the
//! colour space's illuminant times a smooth reflectance spectrum) and divides a light's
//! spectrum by the photometric luminance of that illuminant before its `scale` (1 here), so
//! that an `rgb` of `(1, 1, 1)` renders as 1 in its RGB film; the round trip through the
//! spectral representation is close to, not exactly, the identity on other colours. This
//! export is not checked by rendering in this project's tests (pbrt-v4 is not installed
//! there): the Mitsuba 3 export is.

use std::fmt::Write;

use crate::interop::{ExportOptions, Format, MaterialMesh, mesh_file, texture_file, triple};
use crate::scene::{Light, Scene};

/// The file with direct light and one bounce (`maxdepth` 2).
pub const SCENE_FILE: &str = "scene.pbrt";
/// The file with the direct light alone (`maxdepth` 1).
pub const DIRECT_FILE: &str = "direct.pbrt";

/// The text of a pbrt-v4 scene file for `scene` with the meshes `meshes` (written beside
/// it) and the path integrator's `maxdepth` `depth`.
pub fn scene_pbrt(
    scene: &Scene,
    meshes: &[MaterialMesh<'_>],
    options: &ExportOptions,
    depth: u32,
) -> String {
    let c = &scene.camera;
    let (w, h) = (c.width, c.height);
    let fov = if w >= h {
        f64::from(c.fov_y_degrees)
    } else {
        let t = (0.5 * f64::from(c.fov_y_degrees).to_radians()).tan();
        2.0 * (t * f64::from(w) / f64::from(h)).atan().to_degrees()
    };
    let image = if depth == 1 { "direct" } else { "scene" };
    let mut x = String::new();
    let _ = write!(
        x,
        r#"# Written by rsm export-scene from {source}.
# Radiance in W/(m^2 sr), linear RGB. maxdepth {depth} ({what}); scene.pbrt minus direct.pbrt
# is rsm reference's T with --pixel-filter box, direct.pbrt its direct_traced.
Scale -1 1 1
LookAt {eye}
       {target}
       {up}
Camera "perspective" "float fov" [ {fov} ]
Sampler "independent" "integer pixelsamples" [ {spp} ] "integer seed" [ {seed} ]
Film "rgb" "integer xresolution" [ {w} ] "integer yresolution" [ {h} ]
     "string filename" [ "{image}.exr" ]
PixelFilter "box" "float xradius" [ 0.5 ] "float yradius" [ 0.5 ]
Integrator "path" "integer maxdepth" [ {depth} ] "bool regularize" false

WorldBegin
"#,
        source = comment(&scene.source),
        what = if depth == 1 {
            "the direct light"
        } else {
            "direct light and one bounce"
        },
        eye = triple(c.eye, " "),
        target = triple(c.target, " "),
        up = triple(c.up, " "),
        spp = options.spp,
        seed = options.seed,
    );
    for (i, light) in scene.lights.iter().enumerate() {
        let _ = writeln!(x, "# light[{i}]: {}", light.kind());
        match light {
            Light::Spot(s) => {
                let cutoff = f64::from(s.cutoff_angle).to_degrees();
                let beam = f64::from(s.beam_angle).to_degrees();
                let _ = writeln!(
                    x,
                    "LightSource \"spot\" \"point3 from\" [ {} ] \"point3 to\" [ {} ]\n    \
                     \"rgb I\" [ {} ] \"float coneangle\" [ {cutoff} ] \"float conedelta\" [ {} ]",
                    triple(s.position, " "),
                    triple(s.position + s.direction, " "),
                    triple(s.intensity, " "),
                    cutoff - beam,
                );
            }
            Light::Point(p) => {
                let _ = writeln!(
                    x,
                    "LightSource \"point\" \"point3 from\" [ {} ] \"rgb I\" [ {} ]",
                    triple(p.position, " "),
                    triple(p.intensity, " "),
                );
            }
            Light::Directional(d) => {
                let _ = writeln!(
                    x,
                    "LightSource \"distant\" \"point3 from\" [ 0 0 0 ] \"point3 to\" [ {} ] \
                     \"rgb L\" [ {} ]",
                    triple(d.direction.normalize_or_zero(), " "),
                    triple(d.irradiance, " "),
                );
            }
        }
    }
    for m in meshes {
        let _ = writeln!(
            x,
            "\n# material {}: {}\nAttributeBegin",
            m.material,
            comment(&scene.materials[m.material].name)
        );
        if m.texcoords.is_empty() {
            let _ = writeln!(
                x,
                "  Material \"diffuse\" \"rgb reflectance\" [ {} ]",
                triple(scene.materials[m.material].albedo, " ")
            );
        } else {
            let _ = writeln!(
                x,
                "  Texture \"albedo{m}\" \"spectrum\" \"imagemap\" \"string filename\" [ \"{}\" ]\n    \
                 \"string filter\" [ \"bilinear\" ] \"string wrap\" [ \"repeat\" ]\n  \
                 Material \"diffuse\" \"texture reflectance\" [ \"albedo{m}\" ]",
                texture_file(m.material),
                m = m.material,
            );
        }
        let _ = writeln!(
            x,
            "  Shape \"plymesh\" \"string filename\" [ \"{}\" ]\nAttributeEnd",
            mesh_file(Format::Pbrt, m.material)
        );
    }
    x
}

/// Text on one comment line.
fn comment(text: &str) -> String {
    text.replace(['\n', '\r'], " ")
}
