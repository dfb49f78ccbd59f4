//! caustic: a physically based global-illumination renderer.
//!
//! A scene file, a model or a built-in scene is read by [`formats`] into a plain
//! [`desc::SceneDesc`], built into a [`world::Scene`] (shapes in one BVH, materials, lights,
//! camera) and rendered by one of three integrators (Whitted, path tracing, photon mapping)
//! into a [`film::Film`], which [`image_io`] writes as PNG, EXR, HDR or PFM.

#![warn(missing_docs)]

pub mod accel;
pub mod camera;
pub mod checkpoint;
pub mod color;
pub mod desc;
mod digest;
pub mod envmap;
pub mod error;
pub mod files;
pub mod film;
pub mod formats;
pub mod geometry;
pub mod image_io;
pub mod integrator;
pub mod light;
pub mod material;
pub mod medium;
pub mod render;
pub mod sampling;
pub mod texture;
pub mod world;

pub use color::Color;

/// This renderer's version (the caustic-core crate's): part of the keys of anything kept
/// between runs whose pixels a fixed bug would change (the reference cache of `compare`).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
pub use error::{Diagnostic, Error, Result};

/// 3-vector of positions and directions in scene descriptions.
pub type Vec3 = glam::Vec3;
/// 2-vector.
pub type Vec2 = glam::Vec2;
