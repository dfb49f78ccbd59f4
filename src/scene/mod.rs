//! Scenes: the plain description ([`desc`]), the renderable [`Scene`] ([`world`]) and
//! their file formats.

pub mod desc;
pub mod world;

pub use desc::*;
pub use world::{Scene, SceneStats, SurfaceHit};
pub mod generate;
pub mod file;
pub mod obj;

pub use file::{load_scene_file, parse_scene_str};
