//! The shapes of the tables of a scene file, as serde reads them. Every value that a later
//! check may reject is [`Spanned`], so that the check can point at it.

use serde::Deserialize;
use serde::de::IgnoredAny;
use toml::Spanned;

use super::values::{Int, Num, Rgb, V3};

/// The top-level tables other than `materials`, `objects` and `lights`, which are taken out
/// before this is read (their fields here only make error messages list them).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SettingsIn {
    pub(super) camera: CameraIn,
    #[serde(default)]
    pub(super) render: RenderIn,
    #[serde(default)]
    pub(super) whitted: WhittedIn,
    #[serde(default)]
    pub(super) path: PathIn,
    #[serde(default)]
    pub(super) photon: PhotonIn,
    #[serde(default)]
    pub(super) sppm: SppmIn,
    pub(super) environment: Option<EnvironmentIn>,
    #[serde(default)]
    pub(super) vcm: VcmIn,
    #[serde(rename = "materials")]
    _materials: Option<IgnoredAny>,
    #[serde(rename = "objects")]
    _objects: Option<IgnoredAny>,
    #[serde(rename = "lights")]
    _lights: Option<IgnoredAny>,
    #[serde(rename = "media")]
    _media: Option<IgnoredAny>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct CameraIn {
    pub(super) eye: Spanned<V3>,
    pub(super) look_at: Spanned<V3>,
    pub(super) up: Option<Spanned<V3>>,
    pub(super) fov: Spanned<Num>,
    pub(super) width: Spanned<Int>,
    pub(super) height: Spanned<Int>,
    pub(super) aperture: Option<Spanned<Num>>,
    pub(super) focus_distance: Option<Spanned<Num>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RenderIn {
    pub(super) integrator: Option<Spanned<String>>,
    pub(super) spp: Option<Spanned<Int>>,
    pub(super) seed: Option<Spanned<Int>>,
    pub(super) background: Option<Spanned<Rgb>>,
    pub(super) medium: Option<Spanned<String>>,
    pub(super) light_sampler: Option<Spanned<String>>,
}

/// `[environment]`: an equirectangular radiance map around the scene.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EnvironmentIn {
    pub(super) file: Spanned<String>,
    pub(super) scale: Option<Spanned<Num>>,
    pub(super) rotate_y: Option<Spanned<Num>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct WhittedIn {
    pub(super) max_depth: Option<Spanned<Int>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct PathIn {
    pub(super) max_depth: Option<Spanned<Int>>,
    pub(super) rr_start: Option<Spanned<Int>>,
    pub(super) shadow_rays: Option<Spanned<Int>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct PhotonIn {
    pub(super) global_photons: Option<Spanned<Int>>,
    pub(super) caustic_photons: Option<Spanned<Int>>,
    pub(super) global_k: Option<Spanned<Int>>,
    pub(super) caustic_k: Option<Spanned<Int>>,
    pub(super) global_radius: Option<Spanned<Num>>,
    pub(super) caustic_radius: Option<Spanned<Num>>,
    pub(super) gather_rays: Option<Spanned<Int>>,
    pub(super) filter: Option<Spanned<String>>,
    pub(super) shadow_rays: Option<Spanned<Int>>,
    pub(super) shadow_photons: Option<bool>,
    pub(super) max_depth: Option<Spanned<Int>>,
    pub(super) volume_estimate: Option<Spanned<String>>,
    pub(super) volume_k: Option<Spanned<Int>>,
    pub(super) volume_radius: Option<Spanned<Num>>,
    pub(super) volume_step: Option<Spanned<Num>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct SppmIn {
    pub(super) photons_per_pass: Option<Spanned<Int>>,
    pub(super) initial_radius: Option<Spanned<Num>>,
    pub(super) alpha: Option<Spanned<Num>>,
    pub(super) max_depth: Option<Spanned<Int>>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct VcmIn {
    pub(super) max_depth: Option<Spanned<Int>>,
    pub(super) rr_start: Option<Spanned<Int>>,
    pub(super) initial_radius: Option<Spanned<Num>>,
    pub(super) alpha: Option<Spanned<Num>>,
}

/// Material types, as written after `type =`.
pub(super) const MATERIAL_TYPES: [&str; 10] = [
    "diffuse",
    "mirror",
    "glossy",
    "glass",
    "plastic",
    "emitter",
    "boundary",
    "conductor",
    "rough_conductor",
    "rough_dielectric",
];

/// `conductor` (smooth) and `rough_conductor` (with `alpha`).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ConductorIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) metal: Option<Spanned<String>>,
    pub(super) eta: Option<Spanned<Rgb>>,
    pub(super) k: Option<Spanned<Rgb>>,
    pub(super) alpha: Option<Spanned<Num>>,
    pub(super) reflectance: Option<Spanned<Rgb>>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RoughDielectricIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) ior: Option<Spanned<Num>>,
    pub(super) alpha: Spanned<Num>,
    pub(super) medium: Option<Spanned<String>>,
    pub(super) outside_medium: Option<Spanned<String>>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DiffuseIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) albedo: Spanned<Rgb>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MirrorIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) reflectance: Option<Spanned<Rgb>>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GlossyIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) reflectance: Option<Spanned<Rgb>>,
    pub(super) exponent: Spanned<Num>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GlassIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) ior: Option<Spanned<Num>>,
    pub(super) exponent: Option<Spanned<Num>>,
    pub(super) absorption: Option<Spanned<Rgb>>,
    pub(super) medium: Option<Spanned<String>>,
    pub(super) outside_medium: Option<Spanned<String>>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct BoundaryIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) medium: Spanned<String>,
    pub(super) outside_medium: Option<Spanned<String>>,
}

/// Medium types, as written after `type =`.
pub(super) const MEDIUM_TYPES: [&str; 2] = ["homogeneous", "grid"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HomogeneousIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) sigma_a: Option<Spanned<Rgb>>,
    pub(super) sigma_s: Option<Spanned<Rgb>>,
    pub(super) albedo: Option<Spanned<Rgb>>,
    pub(super) mean_free_path: Option<Spanned<Rgb>>,
    pub(super) g: Option<Spanned<Num>>,
}

/// A `type = "grid"` medium: the homogeneous medium's coefficients (at density 1) times a
/// density grid from a file.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct GridIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) density: Spanned<String>,
    pub(super) grid_name: Option<Spanned<String>>,
    pub(super) bounds: Option<Spanned<Vec<V3>>>,
    pub(super) density_scale: Option<Spanned<Num>>,
    pub(super) sigma_a: Option<Spanned<Rgb>>,
    pub(super) sigma_s: Option<Spanned<Rgb>>,
    pub(super) albedo: Option<Spanned<Rgb>>,
    pub(super) mean_free_path: Option<Spanned<Rgb>>,
    pub(super) g: Option<Spanned<Num>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PlasticIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) kd: Spanned<Rgb>,
    pub(super) ks: Spanned<Rgb>,
    pub(super) exponent: Spanned<Num>,
    pub(super) emission: Option<Spanned<Rgb>>,
    pub(super) two_sided: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct EmitterIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) emission: Spanned<Rgb>,
    pub(super) two_sided: Option<bool>,
}

/// Object types, as written after `type =`.
pub(super) const OBJECT_TYPES: [&str; 4] = ["sphere", "triangle", "quad", "mesh"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct SphereIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) center: Spanned<V3>,
    pub(super) radius: Spanned<Num>,
    pub(super) material: Spanned<String>,
    pub(super) name: Option<String>,
}

/// A triangle or a quad.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PolygonIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) corners: Spanned<Vec<V3>>,
    pub(super) facing: Option<Spanned<V3>>,
    pub(super) material: Spanned<String>,
    pub(super) name: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct MeshIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) file: Spanned<String>,
    pub(super) material: Option<Spanned<String>>,
    /// Per-material overrides: the model's material name to a scene material name.
    pub(super) materials: Option<Spanned<std::collections::BTreeMap<String, Spanned<String>>>>,
    pub(super) name: Option<String>,
    pub(super) smooth: Option<bool>,
    pub(super) scale: Option<Spanned<Rgb>>,
    pub(super) rotate: Option<Spanned<V3>>,
    pub(super) translate: Option<Spanned<V3>>,
}

/// Light types, as written after `type =`.
pub(super) const LIGHT_TYPES: [&str; 1] = ["point"];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PointLightIn {
    #[serde(rename = "type")]
    _type: IgnoredAny,
    pub(super) position: Spanned<V3>,
    pub(super) intensity: Spanned<Rgb>,
}
