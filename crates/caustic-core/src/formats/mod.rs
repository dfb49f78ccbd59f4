//! Files that describe scenes, read into a [`SceneDesc`](crate::desc::SceneDesc): the TOML
//! scene format ([`scene_file`]), Mitsuba 3 scene files ([`mitsuba`]), pbrt-v4 scene files
//! ([`pbrt`]), model files ([`gltf`],
//! [`obj`], [`ply`], gathered into a [`Model`] and made scenes by [`load`]) and the scenes compiled in ([`builtin`]).
//! Nothing here is needed to render: the world is built from the description alone.

pub mod builtin;
pub mod gltf;
pub mod load;
pub mod mitsuba;
pub mod model;
pub mod obj;
pub mod pbrt;
pub mod ply;
pub mod scene_file;
pub mod vdb;
pub mod vol;

pub use load::{load_model, load_model_scene, load_model_scene_in};
pub use mitsuba::{is_mitsuba_file, load_mitsuba_scene};
pub use model::{Model, is_model_file};
pub use pbrt::{is_pbrt_file, load_pbrt_scene};
pub use scene_file::{load_scene_file, parse_scene_str};
