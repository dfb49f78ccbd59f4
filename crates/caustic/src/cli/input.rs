//! Loading what the user names: a TOML scene, a Mitsuba 3 scene (.xml), a pbrt-v4 scene
//! (.pbrt), or a model file
//! (.obj, .gltf, .glb, .ply) rendered
//! directly. Warnings and the importer's notes go to stderr.

use caustic_core::desc::{EnvironmentDesc, SceneDesc};
use caustic_core::formats::{
    is_mitsuba_file, is_model_file, is_pbrt_file, load_mitsuba_scene, load_model_scene_in,
    load_pbrt_scene, load_scene_file,
};
use caustic_core::{Color, Result};
use std::path::Path;

/// The scene at `path`; `quiet` silences the notes (never errors).
pub fn load(path: &Path, quiet: bool) -> Result<SceneDesc> {
    load_lit(path, quiet, None)
}

/// [`load`], with `environment` (when given) in place of the scene's distant light: its
/// environment map and its background constant, or a bare model's default lighting.
pub fn load_lit(
    path: &Path,
    quiet: bool,
    environment: Option<EnvironmentDesc>,
) -> Result<SceneDesc> {
    let (mut desc, notes) = if is_model_file(path) {
        load_model_scene_in(path, environment.clone())?
    } else if is_mitsuba_file(path) {
        (load_mitsuba_scene(path)?, Vec::new())
    } else if is_pbrt_file(path) {
        (load_pbrt_scene(path)?, Vec::new())
    } else {
        (load_scene_file(path)?, Vec::new())
    };
    if let Some(env) = environment {
        desc.environment = Some(env);
        desc.background = Color::ZERO;
    }
    if !quiet {
        for note in &notes {
            eprintln!("{note}");
        }
        for warning in &desc.warnings {
            eprintln!("warning: {warning}");
        }
    }
    Ok(desc)
}
