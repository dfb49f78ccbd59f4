//! Implicit spheres: the quadratic ray/sphere test in the numerically careful arrangement of Haines et al., "Precision Improvements for Ray/Sphere
//! Intersection", Ray Tracing Gems 2019).

use super::{Ray, gamma};
use glam::Vec3A;

/// A sphere; its normal points outward, and it is hit correctly from inside and outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    /// Centre.
    pub center: Vec3A,
    /// Radius, > 0.
    pub radius: f32,
}

impl Sphere {
    /// The nearest `t` in `(0, ray.t_max)` where the ray meets the sphere.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<f32> {
        let f = ray.origin - self.center;
        let a = ray.dir.length_squared();
        let b = f.dot(ray.dir);
        // Squared distance from the centre to the ray's line, without the cancellation
        // of b^2 - a c.
        let l = f - ray.dir * (b / a);
        let r2 = self.radius * self.radius;
        let disc = a * (r2 - l.length_squared());
        if disc < 0.0 {
            return None;
        }
        let c = f.length_squared() - r2;
        let q = -(b + disc.sqrt().copysign(b));
        let (mut t0, mut t1) = (c / q, q / a);
        if q == 0.0 {
            // The origin lies on the sphere and the ray is tangent or leaves it.
            (t0, t1) = (0.0, 0.0);
        }
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        if t0 > 0.0 && t0 < ray.t_max {
            Some(t0)
        } else if t1 > 0.0 && t1 < ray.t_max {
            Some(t1)
        } else {
            None
        }
    }

    /// The hit point at `t` moved onto the surface, its error bound and outward normal.
    #[inline]
    pub fn surface_point(&self, ray: &Ray, t: f32) -> (Vec3A, Vec3A, Vec3A) {
        let local = ray.at(t) - self.center;
        let local = local * (self.radius / local.length());
        let p = self.center + local;
        let error = gamma(6) * (self.center.abs() + local.abs());
        (p, error, local / self.radius)
    }

    /// Surface area.
    pub fn area(&self) -> f32 {
        4.0 * std::f32::consts::PI * self.radius * self.radius
    }
}
