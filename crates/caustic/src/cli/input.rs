//! Loading what the user names: a TOML scene, a Mitsuba 3 scene (.xml), a pbrt-v4 scene
//! (.pbrt), or a model file
//! (.obj, .gltf, .glb, .ply) rendered
//! directly. Warnings and the importer's notes go to stderr.

use caustic_core::Result;
use caustic_core::desc::SceneDesc;
use caustic_core::formats::{
    is_mitsuba_file, is_model_file, is_pbrt_file, load_mitsuba_scene, load_model_scene,
    load_pbrt_scene, load_scene_file,
};
use std::path::Path;

/// The scene at `path`; `quiet` silences the notes (never errors).
pub fn load(path: &Path, quiet: bool) -> Result<SceneDesc> {
    let (desc, notes) = if is_model_file(path) {
        load_model_scene(path)?
    } else if is_mitsuba_file(path) {
        (load_mitsuba_scene(path)?, Vec::new())
    } else if is_pbrt_file(path) {
        (load_pbrt_scene(path)?, Vec::new())
    } else {
        (load_scene_file(path)?, Vec::new())
    };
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
