//! Rays, surface frames, robust floating-point helpers and the two primitive shapes.

pub mod frame;
pub mod offset;
pub mod sphere;
pub mod triangle;

pub use frame::Frame;
pub use offset::{offset_ray_origin, spawn_ray, spawn_ray_to};
pub use sphere::Sphere;
pub use triangle::Triangle;

use glam::Vec3A;

/// A ray: origin, direction (not necessarily normalised) and the far end of its segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec3A,
    /// Direction.
    pub dir: Vec3A,
    /// The ray covers parameters `t` in `(0, t_max)`.
    pub t_max: f32,
}

impl Ray {
    /// A ray of unbounded length.
    pub fn new(origin: Vec3A, dir: Vec3A) -> Self {
        Ray {
            origin,
            dir,
            t_max: f32::INFINITY,
        }
    }

    /// The point at parameter `t`.
    pub fn at(&self, t: f32) -> Vec3A {
        self.origin + self.dir * t
    }
}

/// Bound on the relative error of `n` floating-point operations (pbrt's gamma(n)).
#[inline]
pub fn gamma(n: i32) -> f32 {
    let e = f32::EPSILON * 0.5;
    (n as f32 * e) / (1.0 - n as f32 * e)
}

/// The smallest float greater than `v`.
#[inline]
pub fn next_float_up(v: f32) -> f32 {
    v.next_up()
}

/// The largest float less than `v`.
#[inline]
pub fn next_float_down(v: f32) -> f32 {
    v.next_down()
}

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// Lower corner.
    pub min: Vec3A,
    /// Upper corner.
    pub max: Vec3A,
}

impl Bounds {
    /// The empty box (union identity).
    pub const EMPTY: Bounds = Bounds {
        min: Vec3A::splat(f32::INFINITY),
        max: Vec3A::splat(f32::NEG_INFINITY),
    };

    /// The smallest box holding both.
    pub fn union(self, other: Bounds) -> Bounds {
        Bounds {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The box grown to hold `p`.
    pub fn including(self, p: Vec3A) -> Bounds {
        Bounds {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// True if the box holds nothing.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Length of the diagonal (0 for an empty box).
    pub fn diagonal_length(&self) -> f32 {
        if self.is_empty() {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }
}
