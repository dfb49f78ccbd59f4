//! What a model file (glTF 2.0 `.gltf`/`.glb`, Wavefront `.obj`, PLY `.ply`) holds once read: a
//! [`Model`], which the readers in [`gltf`](super::gltf) and [`obj`](super::obj) produce
//! and [`load`](super::load) turns into a scene.

use std::path::Path;

use crate::Color;
use crate::desc::{CameraDesc, DirectionalLightDesc, ObjectDesc, PointLightDesc, SpotLightDesc};
use crate::material::{Bsdf, Material};

/// The contents of a model file, in the model's own (world) coordinates.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Model {
    /// Materials; objects refer to them by index.
    pub materials: Vec<Material>,
    /// Triangle meshes (one per glTF primitive or OBJ group).
    pub objects: Vec<ObjectDesc>,
    /// The model's first perspective camera, if it has one.
    pub camera: Option<CameraDesc>,
    /// Point lights (glTF KHR_lights_punctual).
    pub point_lights: Vec<PointLightDesc>,
    /// Spot lights.
    pub spot_lights: Vec<SpotLightDesc>,
    /// Directional lights.
    pub directional_lights: Vec<DirectionalLightDesc>,
    /// What was left out or approximated, one line each (unsupported extensions, missing
    /// files, ...).
    pub warnings: Vec<String>,
}

/// The kinds of model file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelFormat {
    /// Wavefront OBJ (+ MTL).
    Obj,
    /// glTF 2.0, JSON or binary.
    Gltf,
    /// Stanford PLY (ASCII or binary): geometry only.
    Ply,
}

impl ModelFormat {
    /// The format a path's extension names (case-insensitive), if it is a model file.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_string_lossy().to_ascii_lowercase();
        match ext.as_str() {
            "obj" => Some(ModelFormat::Obj),
            "gltf" | "glb" => Some(ModelFormat::Gltf),
            "ply" => Some(ModelFormat::Ply),
            _ => None,
        }
    }
}

/// True if `path` names a model file (`.obj`, `.gltf`, `.glb`, `.ply`) rather than a scene file.
pub fn is_model_file(path: &Path) -> bool {
    ModelFormat::from_path(path).is_some()
}

/// The albedo of [`fallback_material`].
pub const FALLBACK_ALBEDO: f32 = 0.8;

/// The material of groups whose material is unknown (lenient reading): grey diffuse.
pub fn fallback_material() -> Material {
    Material::new(
        "fallback",
        Bsdf::Diffuse {
            albedo: Color::splat(FALLBACK_ALBEDO),
        },
    )
}
