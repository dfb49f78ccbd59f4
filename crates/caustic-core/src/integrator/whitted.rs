//! Whitted ray tracing (report: "Whitted Ray Tracing", figure 19): perfect mirrors,
//! Fresnel-weighted reflection and refraction at dielectrics (two rays), total internal
//! reflection, and direct light at diffuse surfaces through one shadow ray per light. An
//! area light acts as a point at its centre, so shadows are hard.

use super::TraceStats;
use crate::Color;
use crate::geometry::{Ray, spawn_ray, spawn_ray_to};
use crate::light::Light;
use crate::material::Bsdf;
use crate::material::dielectric::{fresnel_dielectric, reflect, refract};
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::Vec3A;
use std::f32::consts::PI;

/// The Whitted integrator's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Whitted {
    /// Maximum number of specular bounces.
    pub max_depth: u32,
}

impl Whitted {
    /// Radiance along a camera ray.
    pub fn li(
        &self,
        scene: &Scene,
        ray: &Ray,
        _sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        self.trace(scene, ray, 0, stats)
    }

    fn trace(&self, scene: &Scene, ray: &Ray, depth: u32, stats: &mut TraceStats) -> Color {
        stats.rays += 1;
        let Some(hit) = scene.intersect(ray) else {
            return scene.background;
        };
        let wo = -ray.dir.normalize();
        let mut l = scene.emitted(&hit);
        let bsdf = scene.bsdf_at(&hit);
        match &bsdf {
            Bsdf::Diffuse { .. } | Bsdf::Plastic { .. } => {
                l += direct_light(scene, &hit, wo, &bsdf, stats);
            }
            Bsdf::Reflective { tint, .. } => {
                if depth < self.max_depth {
                    let wi = reflect(wo, hit.ns);
                    let next = spawn_ray(hit.p, hit.p_error, hit.n, wi);
                    l += *tint * self.trace(scene, &next, depth + 1, stats);
                }
            }
            Bsdf::Transmissive { ior, .. } => {
                if depth < self.max_depth {
                    l += self.dielectric(scene, &hit, wo, *ior, depth, stats);
                }
                if let Some(transmittance) = hit.interior_transmittance(&bsdf, ray) {
                    l *= transmittance;
                }
            }
        }
        l
    }

    /// Both branches at a smooth dielectric, weighted by exact Fresnel reflectance.
    fn dielectric(
        &self,
        scene: &Scene,
        hit: &SurfaceHit,
        wo: Vec3A,
        ior: f32,
        depth: u32,
        stats: &mut TraceStats,
    ) -> Color {
        // Entering when the ray hit the outside; eta = index behind / index in front.
        let eta = if hit.front_face { ior } else { 1.0 / ior };
        let cos_i = wo.dot(hit.ns).max(0.0);
        let fr = fresnel_dielectric(cos_i, eta);
        let wr = reflect(wo, hit.ns);
        let reflected = spawn_ray(hit.p, hit.p_error, hit.n, wr);
        let mut l = fr * self.trace(scene, &reflected, depth + 1, stats);
        if fr < 1.0
            && let Some(wt) = refract(wo, hit.ns, eta)
        {
            let refracted = spawn_ray(hit.p, hit.p_error, hit.n, wt);
            // Radiance is compressed by eta^2 on the way in and expanded on the way out.
            l += (1.0 - fr) / (eta * eta) * self.trace(scene, &refracted, depth + 1, stats);
        }
        l
    }
}

/// Direct light from every light, each treated as a point (an emissive object at its
/// area-weighted centre), with one shadow ray each.
fn direct_light(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    stats: &mut TraceStats,
) -> Color {
    if bsdf.is_black() {
        return Color::ZERO;
    }
    let mut l = Color::ZERO;
    for light in &scene.lights {
        match light {
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                let towards = |w| light.intensity_towards(w);
                l += light_from_point(scene, hit, wo, bsdf, *position, *position, towards, stats);
            }
            Light::Directional { .. } => {
                l += light_from_direction(scene, hit, wo, bsdf, light, stats);
            }
            Light::Triangle { .. } | Light::Sphere { .. } => {}
        }
    }
    for emitter in &scene.emitters {
        let parts = &scene.lights[emitter.lights.clone()];
        // Visibility is tested to the emitter's surface; the centre gives the distance.
        let target = match parts {
            [Light::Sphere { sphere, .. }] => {
                sphere.center + (hit.p - sphere.center).normalize_or_zero() * sphere.radius
            }
            _ => emitter.center,
        };
        l += light_from_point(
            scene,
            hit,
            wo,
            bsdf,
            target,
            emitter.center,
            |w| point_intensity(parts, w),
            stats,
        );
    }
    l
}

/// Light reaching `hit` from a point source at `center` whose radiant intensity towards
/// a direction is `intensity(direction)`; the shadow ray goes to `target`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn light_from_point(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    target: Vec3A,
    center: Vec3A,
    intensity: impl Fn(Vec3A) -> Color,
    stats: &mut TraceStats,
) -> Color {
    let to_light = center - hit.p;
    let dist2 = to_light.length_squared();
    if dist2 == 0.0 {
        return Color::ZERO;
    }
    let wi = to_light / dist2.sqrt();
    let cos = wi.dot(hit.ns);
    if cos <= 0.0 || wi.dot(hit.n) <= 0.0 {
        return Color::ZERO;
    }
    let f = bsdf.eval(wo, wi, hit.ns, hit.front_face);
    let i = intensity(-wi);
    if f == Color::ZERO || i == Color::ZERO {
        return Color::ZERO;
    }
    stats.rays += 1;
    let shadow = spawn_ray_to(hit.p, hit.p_error, hit.n, target, Vec3A::ZERO, Vec3A::ZERO);
    if scene.occluded(&shadow) {
        Color::ZERO
    } else {
        f * i * (cos / dist2)
    }
}

/// Light reaching `hit` from a directional light, with one shadow ray.
fn light_from_direction(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    light: &Light,
    stats: &mut TraceStats,
) -> Color {
    let Some(ls) = light.sample_li(hit.p, glam::Vec2::ZERO) else {
        return Color::ZERO;
    };
    let cos = ls.wi.dot(hit.ns);
    if cos <= 0.0 || ls.wi.dot(hit.n) <= 0.0 {
        return Color::ZERO;
    }
    let f = bsdf.eval(wo, ls.wi, hit.ns, hit.front_face);
    if f == Color::ZERO || ls.radiance == Color::ZERO {
        return Color::ZERO;
    }
    stats.rays += 1;
    let shadow = spawn_ray_to(
        hit.p,
        hit.p_error,
        hit.n,
        ls.point,
        Vec3A::ZERO,
        Vec3A::ZERO,
    );
    if scene.occluded(&shadow) {
        Color::ZERO
    } else {
        f * ls.radiance * cos
    }
}

/// Radiant intensity (W/sr) of a group of emissive primitives towards direction `w`,
/// seen from far away: the sum of Le A cos over its primitives.
fn point_intensity(parts: &[Light], w: Vec3A) -> Color {
    parts
        .iter()
        .map(|light| match light {
            Light::Triangle {
                tri,
                emission,
                two_sided,
                ..
            } => {
                let cross = tri.cross();
                let cos_area = 0.5 * cross.dot(w);
                let cos_area = if *two_sided {
                    cos_area.abs()
                } else {
                    cos_area.max(0.0)
                };
                *emission * cos_area
            }
            Light::Sphere {
                sphere, emission, ..
            } => *emission * (PI * sphere.radius * sphere.radius),
            Light::Point { .. } | Light::Spot { .. } | Light::Directional { .. } => Color::ZERO,
        })
        .sum()
}
