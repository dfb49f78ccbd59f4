//! Scenes compiled into the binary, so `caustic render` works with no files at all.

use super::scene_file::parse_scene_str;
use crate::desc::SceneDesc;
use std::path::Path;

/// The text of `scenes/cornell-spheres.toml`.
pub const CORNELL_SPHERES_TOML: &str = include_str!("../../../../scenes/cornell-spheres.toml");

/// The canonical cornell-spheres scene (mirror and glass spheres in the Cornell box).
pub fn cornell_spheres() -> SceneDesc {
    parse_scene_str(
        CORNELL_SPHERES_TOML,
        Path::new("<built-in>/cornell-spheres.toml"),
    )
    .expect("the built-in scene is valid (tested)")
}

/// The text of `scenes/cornell-diffuse.toml`.
pub const CORNELL_DIFFUSE_TOML: &str = include_str!("../../../../scenes/cornell-diffuse.toml");

/// The canonical cornell-diffuse scene (two white spheres in the Cornell box).
pub fn cornell_diffuse() -> SceneDesc {
    parse_scene_str(
        CORNELL_DIFFUSE_TOML,
        Path::new("<built-in>/cornell-diffuse.toml"),
    )
    .expect("the built-in scene is valid (tested)")
}

#[cfg(test)]
mod tests {
    #[test]
    fn builtin_scene_parses() {
        let desc = super::cornell_spheres();
        assert_eq!(desc.objects.len(), 8);
        assert_eq!(desc.camera.width, 256);
        assert_eq!(super::cornell_diffuse().objects.len(), 8);
    }
}
