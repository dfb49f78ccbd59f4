//! Rays through media and invisible boundaries: which medium a ray is in after crossing a
//! surface, and the transmittance of a shadow ray.

use super::{Scene, SurfaceHit};
use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::material::Material;

/// Boundary crossings one shadow ray (or one path segment) may make before it is taken as
/// blocked: only degenerate geometry (coincident boundaries) comes near it.
pub const MAX_CROSSINGS: u32 = 256;

impl Scene {
    /// A path segment that met the invisible medium boundary `material` at `hit` (in
    /// `medium`, along `dir`), stepped through it: the medium on the far side and the ray
    /// going on from there. `crossings` counts the boundaries crossed since the last real
    /// surface; past [`MAX_CROSSINGS`] (a ray caught between coincident boundaries) the
    /// answer is `None` and the walk ends.
    #[inline]
    pub fn cross_boundary(
        &self,
        material: &Material,
        hit: &SurfaceHit,
        medium: Option<u32>,
        dir: glam::Vec3A,
        crossings: &mut u32,
    ) -> Option<(Option<u32>, Ray)> {
        *crossings += 1;
        if *crossings > MAX_CROSSINGS {
            return None;
        }
        let ray = spawn_ray(hit.p, hit.p_error, hit.n, dir);
        Some((self.medium_across(material, hit, medium), ray))
    }

    /// The medium a ray is in after it crosses the surface of `material` at `hit` (having
    /// been in `current`): entering the interior from the front, returning to the medium
    /// outside (the material's `outside_medium`, else the scene's) from the back. A material
    /// that names no medium changes nothing (pbrt-v4's rule for shapes without a medium
    /// interface).
    #[inline]
    pub fn medium_across(
        &self,
        material: &Material,
        hit: &SurfaceHit,
        current: Option<u32>,
    ) -> Option<u32> {
        match material.medium {
            None => current,
            Some(_) if hit.front_face => material.medium,
            Some(_) => material.outside_medium.or(self.medium),
        }
    }

    /// The transmittance of the shadow segment `ray` (parameters `(0, ray.t_max)`) that
    /// starts in `medium`: zero where a surface blocks it; through invisible boundaries,
    /// the product of each piece's transmittance in the medium it lies in. `rng` is for
    /// media whose transmittance is estimated.
    pub fn transmittance(
        &self,
        ray: &Ray,
        medium: Option<u32>,
        rng: &mut impl FnMut() -> f32,
    ) -> Color {
        let mut tr = Color::ONE;
        let mut ray = *ray;
        let mut medium = medium;
        for _ in 0..MAX_CROSSINGS {
            let hit = self.intersect(&ray);
            let t_end = hit.as_ref().map_or(ray.t_max, |h| h.t);
            if let Some(m) = medium {
                tr *= self.media[m as usize].transmittance(&ray, t_end, rng);
            }
            let Some(hit) = hit else {
                return tr;
            };
            let material = self.material(&hit);
            if !material.boundary || tr == Color::ZERO {
                return Color::ZERO;
            }
            medium = self.medium_across(material, &hit, medium);
            // On from the far side, to the same end point.
            let end = ray.at(ray.t_max);
            let next = spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
            ray = Ray {
                origin: next.origin,
                dir: end - next.origin,
                t_max: 1.0,
            };
            if ray.dir.dot(next.dir) <= 0.0 {
                // The boundary lay at the very end of the segment.
                return tr;
            }
        }
        Color::ZERO
    }
}
