//! Scenes: the plain description ([`desc`]), its file format ([`file`](mod@file),
//! [`obj`]), scenes compiled in ([`builtin`]) or generated in code ([`generate`]), and the
//! renderable [`Scene`] ([`world`]).

pub mod builtin;
pub mod desc;
pub mod file;
pub mod generate;
pub mod gltf_import;
pub mod import;
pub mod obj;
pub mod world;

pub use desc::*;
pub use file::{load_scene_file, parse_scene_str};
pub use import::{Model, is_model_file, load_model, load_model_scene};
pub use world::{Scene, SceneStats, SurfaceHit};
