//! The scene as Mitsuba 3 XML (`scene.xml`, format version 3.0.0).
//!
//! | ours | Mitsuba 3 |
//! | --- | --- |
//! | camera: eye, target, up, vertical `fov`, width x height | `perspective` sensor, `fov` with `fov_axis` `y`, `to_world` `lookat`; `hdrfilm` (`rgb`, `float32`) with a `box` `rfilter` (radius half a pixel) |
//! | material: two-sided Lambertian, `Kd` (times the texture) | `twosided` around `diffuse`, `reflectance` `rgb` or `bitmap` (PFM, linear, bilinear, repeat) |
//! | mesh of one material | `obj` shape; `face_normals` where the shading is flat |
//! | spot: intensity [W/sr], beam and cutoff half-angles, `linear-angle` | `spot`: `intensity` [W/sr], `beam_width`, `cutoff_angle` (degrees), `to_world` `lookat` along the axis; its falloff is linear in the angle, as ours |
//! | point: intensity [W/sr] | `point`: `position`, `intensity` |
//! | directional: irradiance [W/m^2], travel direction | `directional`: `irradiance`, `direction` |
//!
//! The integrator is `path` with `max_depth` `$max_depth` (default 3: the camera ray's
//! hit, then at most two more vertices: direct light and one bounce) and `rr_depth` 5 (no
//! Russian roulette at these depths); `max_depth` 2 is the direct light alone, so that
//! `image(3) - image(2)` is our `T`. The sampler is `independent` with `$spp` samples per
//! pixel and seed `$seed`. Each `$NAME` is a default of the file that Mitsuba's command
//! line (`mitsuba -D max_depth=2 scene.xml`) or `mi.load_file(path, max_depth=2)` sets.

use std::fmt::Write;

use crate::interop::{
    ExportOptions, Format, MaterialMesh, mesh_file, scene_extent, texture_file, triple,
};
use crate::scene::{Light, Scene};

/// The scene file's name.
pub const SCENE_FILE: &str = "scene.xml";

/// The text of `scene.xml` for `scene` with the meshes `meshes` (written beside it).
pub fn scene_xml(scene: &Scene, meshes: &[MaterialMesh<'_>], options: &ExportOptions) -> String {
    let c = &scene.camera;
    let far = 4.0 * scene_extent(scene, c.eye);
    let mut x = String::new();
    let _ = write!(
        x,
        r#"<?xml version="1.0" encoding="utf-8"?>
<!-- Written by rsm export-scene from {source}.
     Radiance in W/(m^2 sr), linear RGB. max_depth 2: the direct light; 3: direct plus one
     bounce. image(max_depth 3) - image(max_depth 2) is rsm reference's T with
     --pixel-filter box, image(max_depth 2) its direct_traced. -->
<scene version="3.0.0">
    <default name="spp" value="{spp}"/>
    <default name="seed" value="{seed}"/>
    <default name="max_depth" value="3"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="{fov}"/>
        <string name="fov_axis" value="y"/>
        <float name="near_clip" value="{near}"/>
        <float name="far_clip" value="{far}"/>
        <transform name="to_world">
            <lookat origin="{eye}" target="{target}" up="{up}"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="$seed"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="{w}"/>
            <integer name="height" value="{h}"/>
            <string name="pixel_format" value="rgb"/>
            <string name="component_format" value="float32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
"#,
        source = xml_comment(&scene.source),
        spp = options.spp,
        seed = options.seed,
        fov = c.fov_y_degrees,
        near = far * 1e-7,
        far = far,
        eye = triple(c.eye, ", "),
        target = triple(c.target, ", "),
        up = triple(c.up, ", "),
        w = c.width,
        h = c.height,
    );
    for m in meshes {
        let name = xml_comment(&scene.materials[m.material].name);
        let _ = writeln!(x, "\n    <!-- material {}: {name} -->", m.material);
        let _ = writeln!(x, r#"    <shape type="obj">"#);
        let _ = writeln!(
            x,
            r#"        <string name="filename" value="{}"/>"#,
            mesh_file(Format::Mitsuba, m.material)
        );
        let _ = writeln!(
            x,
            r#"        <boolean name="face_normals" value="{}"/>"#,
            !m.normals
        );
        let _ = writeln!(x, r#"        <bsdf type="twosided">"#);
        let _ = writeln!(x, r#"            <bsdf type="diffuse">"#);
        if m.texcoords.is_empty() {
            let _ = writeln!(
                x,
                r#"                <rgb name="reflectance" value="{}"/>"#,
                triple(scene.materials[m.material].albedo, ", ")
            );
        } else {
            let _ = writeln!(
                x,
                r#"                <texture type="bitmap" name="reflectance">
                    <string name="filename" value="{}"/>
                    <string name="filter_type" value="bilinear"/>
                    <string name="wrap_mode" value="repeat"/>
                </texture>"#,
                texture_file(m.material)
            );
        }
        let _ = writeln!(x, "            </bsdf>\n        </bsdf>\n    </shape>");
    }
    for (i, light) in scene.lights.iter().enumerate() {
        let _ = writeln!(x, "\n    <!-- light[{i}]: {} -->", light.kind());
        match light {
            Light::Spot(s) => {
                let target = s.position + s.direction;
                // Any up vector not along the axis: the spot light is symmetric about it.
                let up = if s.direction.y.abs() > 0.9 {
                    glam::Vec3::Z
                } else {
                    glam::Vec3::Y
                };
                let _ = write!(
                    x,
                    r#"    <emitter type="spot">
        <transform name="to_world">
            <lookat origin="{}" target="{}" up="{}"/>
        </transform>
        <rgb name="intensity" value="{}"/>
        <float name="cutoff_angle" value="{}"/>
        <float name="beam_width" value="{}"/>
    </emitter>
"#,
                    triple(s.position, ", "),
                    triple(target, ", "),
                    triple(up, ", "),
                    triple(s.intensity, ", "),
                    f64::from(s.cutoff_angle).to_degrees(),
                    f64::from(s.beam_angle).to_degrees(),
                );
            }
            Light::Point(p) => {
                let _ = write!(
                    x,
                    r#"    <emitter type="point">
        <point name="position" x="{}" y="{}" z="{}"/>
        <rgb name="intensity" value="{}"/>
    </emitter>
"#,
                    p.position.x,
                    p.position.y,
                    p.position.z,
                    triple(p.intensity, ", "),
                );
            }
            Light::Directional(d) => {
                let dir = d.direction.normalize_or_zero();
                let _ = write!(
                    x,
                    r#"    <emitter type="directional">
        <vector name="direction" x="{}" y="{}" z="{}"/>
        <rgb name="irradiance" value="{}"/>
    </emitter>
"#,
                    dir.x,
                    dir.y,
                    dir.z,
                    triple(d.irradiance, ", "),
                );
            }
        }
    }
    x.push_str("</scene>\n");
    x
}

/// Text safe inside an XML comment and attribute-free: `--`, `<`, `>` and `&` replaced.
fn xml_comment(text: &str) -> String {
    text.replace("--", "- -")
        .replace('<', "(")
        .replace('>', ")")
        .replace('&', "+")
}
