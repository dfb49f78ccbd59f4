//! Whitted ray tracing (report: "Whitted Ray Tracing", figure 19): perfect mirrors,
//! Fresnel-weighted reflection and refraction at dielectrics (two rays), total internal
//! reflection, and direct light at diffuse surfaces through one shadow ray per light. An
//! area light acts as a point at its centre, so shadows are hard.
//!
//! Participating media only attenuate: every ray and shadow ray is multiplied by the
//! transmittance of the media it crosses (Beer's law, exp(-sigma_t d), for a homogeneous
//! medium), and invisible boundaries are passed straight through. There is no
//! in-scattering (fog darkens and hides, it does not glow); the path tracer computes that.

use super::TraceStats;
use crate::Color;
use crate::geometry::{Ray, spawn_ray, spawn_ray_to};
use crate::light::Light;
use crate::material::dielectric::{fresnel_dielectric, reflect, refract};
use crate::material::{Bsdf, conductor};
use crate::sampling::Sampler;
use crate::world::{MAX_CROSSINGS, Scene, SurfaceHit};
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
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        // Two instances: scenes without media compile every medium check away.
        if scene.has_media() {
            self.trace::<true>(scene, ray, scene.medium, 0, sampler, stats)
        } else {
            self.trace::<false>(scene, ray, None, 0, sampler, stats)
        }
    }

    /// Radiance along `ray`, which starts in `medium`; `MEDIA` is [`Scene::has_media`].
    fn trace<const MEDIA: bool>(
        &self,
        scene: &Scene,
        ray: &Ray,
        medium: Option<u32>,
        depth: u32,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        stats.rays += 1;
        let (mut ray, mut medium) = (*ray, medium);
        let mut hit = scene.intersect(&ray);
        let mut tr = Color::ONE;
        if MEDIA {
            // Through the media (and invisible boundaries) to the first visible surface.
            let mut crossings = 0;
            loop {
                if let Some(m) = medium {
                    let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
                    let m = &scene.media[m as usize];
                    tr *= m.transmittance(&ray, t_end, &mut || sampler.next_1d());
                }
                let Some(h) = hit.filter(|h| scene.material(h).boundary) else {
                    break;
                };
                crossings += 1;
                if tr == Color::ZERO || crossings > MAX_CROSSINGS {
                    return Color::ZERO;
                }
                medium = scene.medium_across(scene.material(&h), &h, medium);
                ray = spawn_ray(h.p, h.p_error, h.n, ray.dir);
                stats.rays += 1;
                hit = scene.intersect(&ray);
            }
        }
        let Some(hit) = hit else {
            return tr * scene.background_radiance(ray.dir);
        };
        let l = self.shade::<MEDIA>(scene, &ray, &hit, medium, depth, sampler, stats);
        if MEDIA { tr * l } else { l }
    }

    /// Radiance leaving the surface at `hit` back along `ray`, which arrived in `medium`.
    #[allow(clippy::too_many_arguments)]
    fn shade<const MEDIA: bool>(
        &self,
        scene: &Scene,
        ray: &Ray,
        hit: &SurfaceHit,
        medium: Option<u32>,
        depth: u32,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        let hit = *hit;
        let wo = -ray.dir.normalize();
        let mut l = scene.emitted(&hit);
        let bsdf = scene.bsdf_at(&hit);
        match &bsdf {
            Bsdf::Conductor(c) if c.is_smooth() => {
                if depth < self.max_depth {
                    let wi = reflect(wo, hit.ns);
                    let next = spawn_ray(hit.p, hit.p_error, hit.n, wi);
                    let li = self.trace::<MEDIA>(scene, &next, medium, depth + 1, sampler, stats);
                    let fresnel = conductor::fresnel_conductor(wo.dot(hit.ns), c.eta, c.k);
                    l += c.tint * fresnel * li;
                }
            }
            // Rough surfaces are lit directly only, as Whitted's diffuse ones.
            Bsdf::Diffuse { .. }
            | Bsdf::Plastic { .. }
            | Bsdf::Conductor(_)
            | Bsdf::RoughDielectric { .. } => {
                l += direct_light::<MEDIA>(scene, &hit, wo, &bsdf, medium, sampler, stats);
            }
            Bsdf::Reflective { tint, .. } => {
                if depth < self.max_depth {
                    let wi = reflect(wo, hit.ns);
                    let next = spawn_ray(hit.p, hit.p_error, hit.n, wi);
                    let li = self.trace::<MEDIA>(scene, &next, medium, depth + 1, sampler, stats);
                    l += *tint * li;
                }
            }
            Bsdf::Transmissive { ior, .. } => {
                if depth < self.max_depth {
                    l += self
                        .dielectric::<MEDIA>(scene, &hit, wo, *ior, medium, depth, sampler, stats);
                }
                if let Some(transmittance) = hit.interior_transmittance(&bsdf, ray) {
                    l *= transmittance;
                }
            }
        }
        l
    }

    /// Both branches at a smooth dielectric, weighted by exact Fresnel reflectance; the
    /// refracted ray goes on in the medium across the surface.
    #[allow(clippy::too_many_arguments)]
    fn dielectric<const MEDIA: bool>(
        &self,
        scene: &Scene,
        hit: &SurfaceHit,
        wo: Vec3A,
        ior: f32,
        medium: Option<u32>,
        depth: u32,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        // Entering when the ray hit the outside; eta = index behind / index in front.
        let eta = if hit.front_face { ior } else { 1.0 / ior };
        let cos_i = wo.dot(hit.ns).max(0.0);
        let fr = fresnel_dielectric(cos_i, eta);
        let wr = reflect(wo, hit.ns);
        let reflected = spawn_ray(hit.p, hit.p_error, hit.n, wr);
        let mut l = fr * self.trace::<MEDIA>(scene, &reflected, medium, depth + 1, sampler, stats);
        if fr < 1.0
            && let Some(wt) = refract(wo, hit.ns, eta)
        {
            let refracted = spawn_ray(hit.p, hit.p_error, hit.n, wt);
            // Radiance is compressed by eta^2 on the way in and expanded on the way out.
            let inside = if MEDIA {
                scene.medium_across(scene.material(hit), hit, medium)
            } else {
                medium
            };
            let li = self.trace::<MEDIA>(scene, &refracted, inside, depth + 1, sampler, stats);
            l += (1.0 - fr) / (eta * eta) * li;
        }
        l
    }
}

/// What a shadow ray needs besides its geometry: the medium it starts in, numbers for
/// media whose transmittance is estimated, and the ray counter.
struct Shadow<'a, const MEDIA: bool> {
    medium: Option<u32>,
    sampler: &'a mut Sampler,
    stats: &'a mut TraceStats,
}

impl<const MEDIA: bool> Shadow<'_, MEDIA> {
    /// `unoccluded`, the light that arrives along `ray` if nothing blocks it, times what
    /// gets through: all or nothing without media; with them the transmittance of the
    /// media the ray crosses.
    #[inline]
    fn light(&mut self, scene: &Scene, ray: &Ray, unoccluded: Color) -> Color {
        self.stats.rays += 1;
        if !MEDIA {
            if scene.occluded(ray) {
                Color::ZERO
            } else {
                unoccluded
            }
        } else {
            let sampler = &mut *self.sampler;
            unoccluded * scene.transmittance(ray, self.medium, &mut || sampler.next_1d())
        }
    }
}

/// Direct light from every light, each treated as a point (an emissive object at its
/// area-weighted centre), with one shadow ray each, which starts in `medium`.
fn direct_light<const MEDIA: bool>(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    medium: Option<u32>,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Color {
    let mut shadow = Shadow::<MEDIA> {
        medium,
        sampler,
        stats,
    };
    if bsdf.is_black() {
        return Color::ZERO;
    }
    let mut l = Color::ZERO;
    for light in &scene.lights {
        match light {
            Light::Point { position, .. } | Light::Spot { position, .. } => {
                let towards = |w| light.intensity_towards(w);
                let p = *position;
                l += light_from_point(scene, hit, wo, bsdf, p, p, towards, &mut shadow);
            }
            Light::Directional { .. } => {
                l += light_from_direction(scene, hit, wo, bsdf, light, &mut shadow);
            }
            // Area lights are lit through `emitters` below; the environment only by the
            // rays that leave the scene.
            Light::Triangle { .. } | Light::Sphere { .. } | Light::Environment { .. } => {}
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
            &mut shadow,
        );
    }
    l
}

/// Light reaching `hit` from a point source at `center` whose radiant intensity towards
/// a direction is `intensity(direction)`; the shadow ray goes to `target`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn light_from_point<const MEDIA: bool>(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    target: Vec3A,
    center: Vec3A,
    intensity: impl Fn(Vec3A) -> Color,
    shadow: &mut Shadow<MEDIA>,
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
    let ray = spawn_ray_to(hit.p, hit.p_error, hit.n, target, Vec3A::ZERO, Vec3A::ZERO);
    shadow.light(scene, &ray, f * i * (cos / dist2))
}

/// Light reaching `hit` from a directional light, with one shadow ray.
fn light_from_direction<const MEDIA: bool>(
    scene: &Scene,
    hit: &SurfaceHit,
    wo: Vec3A,
    bsdf: &Bsdf,
    light: &Light,
    shadow: &mut Shadow<MEDIA>,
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
    let ray = spawn_ray_to(
        hit.p,
        hit.p_error,
        hit.n,
        ls.point,
        Vec3A::ZERO,
        Vec3A::ZERO,
    );
    shadow.light(scene, &ray, f * ls.radiance * cos)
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
            Light::Point { .. }
            | Light::Spot { .. }
            | Light::Directional { .. }
            | Light::Environment { .. } => Color::ZERO,
        })
        .sum()
}
