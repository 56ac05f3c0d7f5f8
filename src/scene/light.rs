//! Light sources: a closed set of types.
//!
//! * [`SpotLight`]: a point emitter of radiant intensity `I` [W/sr] inside a cone, with a
//!   falloff from the beam angle to the cutoff angle.
//! * [`DirectionalLight`]: a distant emitter of irradiance `E` [W/m^2] (measured on a plane
//!   perpendicular to its direction).
//! * [`PointLight`]: an isotropic point emitter of radiant intensity `I` [W/sr] in every
//!   direction (radiant flux `4 pi I`); its RSM is a cube map (`rsm::cube`).

use glam::Vec3;

use crate::error::{Error, Result};

/// How a spot light's intensity falls from its beam angle `b` to its cutoff angle `c`, as a
/// function of the angle `theta` from the axis, or of `mu = cos(theta)`. Every falloff is
/// 1 on the axis, at most 1, and 0 beyond the cutoff angle.
///
/// ```text
/// linear-angle:   1 (theta <= b), (c - theta) / (c - b) (b < theta < c), 0 (theta >= c)
/// smoothstep-cos: s(t) = 3 t^2 - 2 t^3, t = clamp((mu - cos c) / (cos b - cos c), 0, 1)
///                 (b = c: 1 for mu >= cos c, else 0)
/// gltf:           clamp((mu - cos c) / max(0.001, cos b - cos c), 0, 1)^2
/// ```
///
/// `linear-angle` is Mitsuba 3's `spot`; `smoothstep-cos` is pbrt-v4's `spotlight`
/// (`SmoothStep(cosFalloffEnd, cosFalloffStart, cos theta)`, with `coneangle` the cutoff
/// and `coneangle - conedelta` the beam); `gltf` is the angular attenuation of the glTF
/// `KHR_lights_punctual` extension with `innerConeAngle` the beam and `outerConeAngle` the
/// cutoff, including its guard `max(0.001, ...)` (so for `cos b - cos c < 0.001` the
/// intensity reaches 1 only inside the angle whose cosine is `cos c + 0.001`, if at all).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpotFalloff {
    /// Linear in the angle (Mitsuba 3); the default.
    #[default]
    LinearAngle,
    /// Smoothstep in the cosine (pbrt-v4).
    SmoothstepCos,
    /// The square of a clamped linear ramp in the cosine (glTF `KHR_lights_punctual`).
    Gltf,
}

impl SpotFalloff {
    /// Every falloff, in the order of [`SpotFalloff::NAMES`].
    pub const ALL: [SpotFalloff; 3] = [
        SpotFalloff::LinearAngle,
        SpotFalloff::SmoothstepCos,
        SpotFalloff::Gltf,
    ];
    /// The names scene files and exports use, in the order of [`SpotFalloff::ALL`].
    pub const NAMES: [&'static str; 3] = ["linear-angle", "smoothstep-cos", "gltf"];
    /// The guard of the glTF falloff's denominator: `max(GLTF_MIN_COS_DELTA, cos b - cos c)`.
    pub const GLTF_MIN_COS_DELTA: f64 = 0.001;

    /// The name as written in scene files (`falloff = "..."`).
    pub fn name(self) -> &'static str {
        match self {
            SpotFalloff::LinearAngle => Self::NAMES[0],
            SpotFalloff::SmoothstepCos => Self::NAMES[1],
            SpotFalloff::Gltf => Self::NAMES[2],
        }
    }

    /// The falloff of a scene-file name, `None` for an unknown name.
    pub fn from_name(name: &str) -> Option<SpotFalloff> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The formula in words, for exports (`theta` the angle from the axis, `mu = cos(theta)`,
    /// `beam` and `cutoff` the light's angles).
    pub fn formula(self) -> &'static str {
        match self {
            SpotFalloff::LinearAngle => {
                "1 inside beam_angle, (cutoff - theta) / (cutoff - beam) between, 0 beyond cutoff"
            }
            SpotFalloff::SmoothstepCos => {
                "smoothstep(cos(cutoff), cos(beam), cos(theta)) = 3 t^2 - 2 t^3 with \
                 t = clamp((cos(theta) - cos(cutoff)) / (cos(beam) - cos(cutoff)), 0, 1); \
                 for beam = cutoff: 1 if cos(theta) >= cos(cutoff), else 0 (pbrt-v4)"
            }
            SpotFalloff::Gltf => {
                "clamp((cos(theta) - cos(cutoff)) / max(0.001, cos(beam) - cos(cutoff)), 0, 1)^2 \
                 (glTF KHR_lights_punctual, inner = beam, outer = cutoff)"
            }
        }
    }
}

/// A spot light.
///
/// Its radiant intensity toward a direction at angle `theta` from its axis is
/// `intensity * falloff(theta)`, with the falloff one of [`SpotFalloff`]'s; the default,
/// [`SpotFalloff::LinearAngle`], is linear in angle:
///
/// ```text
/// falloff(theta) = 1                                       theta <= beam
///                = (cutoff - theta) / (cutoff - beam)      beam < theta < cutoff
///                = 0                                       theta >= cutoff
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct SpotLight {
    /// Position, metres.
    pub position: Vec3,
    /// Unit direction of the cone's axis.
    pub direction: Vec3,
    /// Radiant intensity on the axis, W/sr, linear RGB.
    pub intensity: Vec3,
    /// Half-angle of the fully lit beam, radians, in [0, cutoff].
    pub beam_angle: f32,
    /// Half-angle where the intensity reaches zero, radians, in (0, 89 degrees]. The RSM's
    /// square map has this half-angle, so that it covers the whole cone.
    pub cutoff_angle: f32,
    /// The shape of the intensity between the beam and the cutoff angle; default
    /// [`SpotFalloff::LinearAngle`].
    pub falloff: SpotFalloff,
}

impl SpotLight {
    /// Default of the scene-file key `beam_angle` (half-angle), degrees.
    pub const DEFAULT_BEAM_ANGLE_DEGREES: f32 = 30.0;
    /// Default of the scene-file key `cutoff_angle` (half-angle), degrees.
    pub const DEFAULT_CUTOFF_ANGLE_DEGREES: f32 = 45.0;

    /// The falloff factor in [0, 1] for a direction at angle `theta` (radians) from the axis.
    pub fn falloff(&self, theta: f32) -> f32 {
        match self.falloff {
            SpotFalloff::LinearAngle => self.linear_angle(theta),
            SpotFalloff::SmoothstepCos | SpotFalloff::Gltf => self.falloff_cos(theta.cos()),
        }
    }

    /// The falloff factor in [0, 1] for a direction whose cosine with the axis is `mu`. For
    /// [`SpotFalloff::LinearAngle`] it is `falloff(acos(mu))`; the others are evaluated in
    /// the cosine (in f64) without an arc cosine.
    pub fn falloff_cos(&self, mu: f32) -> f32 {
        let mu = mu.clamp(-1.0, 1.0);
        match self.falloff {
            SpotFalloff::LinearAngle => self.linear_angle(mu.acos()),
            SpotFalloff::SmoothstepCos => {
                let (cos_b, cos_c) = self.cosines();
                let mu = f64::from(mu);
                if cos_b <= cos_c {
                    return if mu >= cos_c { 1.0 } else { 0.0 };
                }
                let t = ((mu - cos_c) / (cos_b - cos_c)).clamp(0.0, 1.0);
                (t * t * (3.0 - 2.0 * t)) as f32
            }
            SpotFalloff::Gltf => {
                let (cos_b, cos_c) = self.cosines();
                let scale = 1.0 / (cos_b - cos_c).max(SpotFalloff::GLTF_MIN_COS_DELTA);
                let t = ((f64::from(mu) - cos_c) * scale).clamp(0.0, 1.0);
                (t * t) as f32
            }
        }
    }

    /// `(cos(beam), cos(cutoff))` in f64.
    fn cosines(&self) -> (f64, f64) {
        (
            f64::from(self.beam_angle).cos(),
            f64::from(self.cutoff_angle).cos(),
        )
    }

    /// The linear-in-angle falloff.
    fn linear_angle(&self, theta: f32) -> f32 {
        if theta <= self.beam_angle {
            1.0
        } else if theta >= self.cutoff_angle {
            0.0
        } else {
            (self.cutoff_angle - theta) / (self.cutoff_angle - self.beam_angle)
        }
    }

    /// The radiant intensity [W/sr] toward the unit direction `w` (from the light).
    pub fn intensity_towards(&self, w: Vec3) -> Vec3 {
        let mu = w.dot(self.direction).clamp(-1.0, 1.0);
        match self.falloff {
            SpotFalloff::LinearAngle => self.intensity * self.linear_angle(mu.acos()),
            SpotFalloff::SmoothstepCos | SpotFalloff::Gltf => self.intensity * self.falloff_cos(mu),
        }
    }
}

/// The square region of a directional light's map, on a plane perpendicular to the light.
#[derive(Clone, Debug, PartialEq)]
pub struct MapRegion {
    /// The region's centre, metres (any point on the line through the centre).
    pub center: Vec3,
    /// The side of the square, metres.
    pub size: f32,
}

/// A directional light.
#[derive(Clone, Debug, PartialEq)]
pub struct DirectionalLight {
    /// Unit direction in which the light travels.
    pub direction: Vec3,
    /// Irradiance on a plane perpendicular to `direction`, W/m^2, linear RGB.
    pub irradiance: Vec3,
    /// The region its map covers; `None` fits the map to the scene's bounds (the smallest
    /// square, perpendicular to the light, that holds the bounding box's projection).
    pub region: Option<MapRegion>,
}

/// An isotropic point light.
///
/// Its radiant intensity is `intensity` toward every direction, so its radiant flux is
/// `4 pi intensity` and the irradiance it produces at distance `r` on a surface turned by
/// `theta` from it is `intensity cos(theta) / r^2`.
#[derive(Clone, Debug, PartialEq)]
pub struct PointLight {
    /// Position, metres.
    pub position: Vec3,
    /// Radiant intensity, the same in every direction, W/sr, linear RGB.
    pub intensity: Vec3,
}

/// The largest intensity (W/sr) or irradiance (W/m^2) component a light may have: `1e20`.
/// Larger ones (a typo, most likely) would overflow f32 in the flux and radiance images
/// (f32 ends at `3.4e38`; the radiance near a light grows as `I / r^2`).
pub const MAX_LIGHT_VALUE: f32 = 1e20;

/// A light source.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// A spot light.
    Spot(SpotLight),
    /// A directional light.
    Directional(DirectionalLight),
    /// An isotropic point light.
    Point(PointLight),
}

impl Light {
    /// The light's kind as written in scene files.
    pub fn kind(&self) -> &'static str {
        match self {
            Light::Spot(_) => "spot",
            Light::Directional(_) => "directional",
            Light::Point(_) => "point",
        }
    }

    /// The position of a light at a point (spot, point), `None` for a directional light.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Light::Spot(s) => Some(s.position),
            Light::Point(p) => Some(p.position),
            Light::Directional(_) => None,
        }
    }

    /// The vector from `x` toward the light (not normalised): to the light's position, or
    /// against a directional light's direction of travel.
    pub fn towards_light(&self, x: Vec3) -> Vec3 {
        match self {
            Light::Spot(s) => s.position - x,
            Light::Point(p) => p.position - x,
            Light::Directional(d) => -d.direction,
        }
    }

    /// Checks the light's values; `field` is the scene-file prefix used in messages
    /// (for example `light[0]`).
    pub fn validate(&self, field: &str) -> Result<()> {
        let bad = |name: &str, msg: String| Err(Error::parameter(format!("{field}.{name}"), msg));
        let check_rgb = |name: &str, v: Vec3| -> Result<()> {
            if !v.is_finite() || v.min_element() < 0.0 {
                return bad(name, format!("{v} must be finite and non-negative"));
            }
            if v.max_element() > MAX_LIGHT_VALUE {
                return bad(
                    name,
                    format!(
                        "{v} exceeds {MAX_LIGHT_VALUE:e}: values this large overflow the f32 \
                         flux and radiance images"
                    ),
                );
            }
            Ok(())
        };
        match self {
            Light::Spot(s) => {
                if !s.position.is_finite() {
                    return bad("position", format!("{} is not finite", s.position));
                }
                if !s.direction.is_finite() || (s.direction.length() - 1.0).abs() > 1e-3 {
                    return bad("direction", format!("{} is not a unit vector", s.direction));
                }
                check_rgb("intensity", s.intensity)?;
                let max = 89f32.to_radians();
                if !(s.cutoff_angle.is_finite() && s.cutoff_angle > 0.0 && s.cutoff_angle <= max) {
                    return bad(
                        "cutoff_angle",
                        format!(
                            "{} degrees is out of range (0, 89]",
                            s.cutoff_angle.to_degrees()
                        ),
                    );
                }
                if !(s.beam_angle.is_finite()
                    && s.beam_angle >= 0.0
                    && s.beam_angle <= s.cutoff_angle)
                {
                    return bad(
                        "beam_angle",
                        format!(
                            "{} degrees must lie in [0, cutoff_angle = {}]",
                            s.beam_angle.to_degrees(),
                            s.cutoff_angle.to_degrees()
                        ),
                    );
                }
            }
            Light::Point(p) => {
                if !p.position.is_finite() {
                    return bad("position", format!("{} is not finite", p.position));
                }
                check_rgb("intensity", p.intensity)?;
            }
            Light::Directional(d) => {
                if !d.direction.is_finite() || (d.direction.length() - 1.0).abs() > 1e-3 {
                    return bad("direction", format!("{} is not a unit vector", d.direction));
                }
                check_rgb("irradiance", d.irradiance)?;
                if let Some(r) = &d.region {
                    if !r.center.is_finite() {
                        return bad("region.center", format!("{} is not finite", r.center));
                    }
                    if !(r.size.is_finite() && r.size > 0.0) {
                        return bad("region.size", format!("{} must be positive", r.size));
                    }
                }
            }
        }
        Ok(())
    }
}

/// A light as a glTF file gives it (`KHR_lights_punctual`): in photometric units, before
/// the conversion to radiometric ones ([`PunctualLight::radiometric`]).
#[derive(Clone, Debug, PartialEq)]
pub struct PunctualLight {
    /// Where it came from, for messages: `<file>: KHR_lights_punctual light 0 "lamp" (node 3)`.
    pub origin: String,
    /// The light with its `intensity` in candela (spot, point) or its `irradiance` in lux
    /// (directional), the glTF `color` times `intensity`, per channel.
    pub photometric: Light,
}

impl PunctualLight {
    /// The light in radiometric units: candela (lm/sr) to W/sr and lux (lm/m^2) to W/m^2,
    /// each channel divided by `luminous_efficacy` (lm/W).
    pub fn radiometric(&self, luminous_efficacy: f32) -> Light {
        let mut light = self.photometric.clone();
        match &mut light {
            Light::Spot(s) => s.intensity /= luminous_efficacy,
            Light::Point(p) => p.intensity /= luminous_efficacy,
            Light::Directional(d) => d.irradiance /= luminous_efficacy,
        }
        light
    }
}
