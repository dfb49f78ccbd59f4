//! Lights: point lights and emissive primitives (any shape whose material emits).
//!
//! Area lights are listed per emissive primitive, for sampling. [`EmitterObject`] groups
//! the primitives of one emissive object, for the Whitted integrator, which treats each
//! such object as a point light at its centre (hard shadows, the report's figure 19).

use crate::Color;
use crate::geometry::{Sphere, Triangle};
use glam::Vec3A;
use std::f32::consts::PI;

/// One light.
#[derive(Debug, Clone, PartialEq)]
pub enum Light {
    /// An isotropic point light of radiant intensity `intensity` (W/sr).
    Point {
        /// Position.
        position: Vec3A,
        /// Radiant intensity.
        intensity: Color,
    },
    /// An emissive triangle.
    Triangle {
        /// Geometry; emission leaves the side its winding normal points to, unless two-sided.
        tri: Triangle,
        /// Emitted radiance.
        emission: Color,
        /// Emits from both sides.
        two_sided: bool,
        /// Primitive index in the scene.
        prim: u32,
    },
    /// An emissive sphere (emits outward).
    Sphere {
        /// Geometry.
        sphere: Sphere,
        /// Emitted radiance.
        emission: Color,
        /// Primitive index in the scene.
        prim: u32,
    },
}

impl Light {
    /// Total emitted power (W per channel): pi A Le per emitting side, 4 pi I for a point.
    pub fn power(&self) -> Color {
        match self {
            Light::Point { intensity, .. } => *intensity * 4.0 * PI,
            Light::Triangle {
                tri,
                emission,
                two_sided,
                ..
            } => {
                let sides = if *two_sided { 2.0 } else { 1.0 };
                *emission * (PI * tri.area() * sides)
            }
            Light::Sphere {
                sphere, emission, ..
            } => *emission * (PI * sphere.area()),
        }
    }
}

/// The lights of one emissive object, seen from afar as a point at its centre.
#[derive(Debug, Clone, PartialEq)]
pub struct EmitterObject {
    /// Area-weighted centroid.
    pub center: Vec3A,
    /// Range of this object's primitives in [`crate::scene::Scene::lights`].
    pub lights: std::ops::Range<usize>,
}
