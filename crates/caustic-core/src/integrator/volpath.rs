//! Volumetric path tracing (pbrt-v4 sec. 14.1; Pharr, Jakob, Humphreys 2023): the path
//! tracer's loop for scenes with participating media, taken only when the scene has one
//! ([`Scene::has_media`]), so that scenes without media run the surface loop unchanged.
//!
//! Each segment in a medium is a free flight ([`Medium::sample_free_flight`]): it either
//! scatters inside the medium (a vertex: next-event estimation with the phase function,
//! then a phase-sampled direction) or reaches the surface. Chromatic media are sampled
//! with one channel per flight and the mean density over channels (spectral MIS), so the
//! throughput stays unbiased in every channel. Shadow rays carry the transmittance of the
//! media they cross ([`Scene::transmittance`]: closed form for homogeneous media) and pass
//! through invisible boundaries. Light and phase (or BSDF) samples are combined by the
//! power heuristic of their directional densities; the transmittance, the same for both
//! strategies' direction, stays out of the weights, which still sum to one (pbrt-v3's
//! volpath). Invisible boundaries are no vertices: the previous vertex keeps its place
//! for MIS and depth.
//!
//! [`Medium::sample_free_flight`]: crate::medium::Medium::sample_free_flight

use super::TraceStats;
use super::direct::{power_heuristic, sample_light_from_medium};
use super::path::PathTracer;
use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::material::Bsdf;
use crate::medium::{FreeFlight, HenyeyGreenstein};
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

impl PathTracer {
    /// [`PathTracer::li`] in a scene with media.
    pub(super) fn li_volumetric(
        &self,
        scene: &Scene,
        camera_ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        let mut l = Color::ZERO;
        let mut beta = Color::ONE;
        let mut eta_scale = 1.0f32;
        let mut ray = *camera_ray;
        let mut prev_delta = true;
        let mut prev_pdf = 0.0f32;
        let mut prev_p = ray.origin;
        // The previous vertex's shading normal; zero in a medium (no receiver cosine).
        let mut prev_n = Vec3A::ZERO;
        let mut depth = 0u32;
        let mut medium = scene.medium;
        let mut crossings = 0u32;
        loop {
            stats.rays += 1;
            let hit = scene.intersect(&ray);

            // ---- a free flight through the medium the ray is in
            if let Some(m) = medium {
                let m = &scene.media[m as usize];
                let t_max = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
                match m.sample_free_flight(&ray, t_max, &mut || sampler.next_1d()) {
                    FreeFlight::Pass { weight } => beta *= weight,
                    FreeFlight::Scatter { t, weight } => {
                        beta *= weight;
                        if beta.max_element() <= 0.0 || self.max_depth.is_some_and(|d| depth >= d) {
                            break;
                        }
                        crossings = 0;
                        let d_in = ray.dir.normalize();
                        let p = ray.at(t);
                        let phase = m.phase();
                        // The same four numbers as a surface vertex draws.
                        let [_, u_x, u_y, u_rr] = sampler.next_4d();
                        l +=
                            beta * self.medium_light(scene, p, d_in, phase, medium, sampler, stats);
                        let ps = phase.sample(d_in, Vec2::new(u_x, u_y));
                        beta *= ps.weight;
                        prev_delta = false;
                        prev_pdf = ps.pdf;
                        prev_p = p;
                        prev_n = Vec3A::ZERO;
                        ray = Ray::new(p, ps.wi);
                        depth += 1;
                        if !self.roulette(&mut beta, eta_scale, depth, u_rr) {
                            break;
                        }
                        continue;
                    }
                }
            }

            let Some(hit) = hit else {
                l += beta * self.escaped(scene, ray.dir, prev_delta, prev_pdf);
                break;
            };
            let material = scene.material(&hit);
            if material.boundary {
                let Some(next) =
                    scene.cross_boundary(material, &hit, medium, ray.dir, &mut crossings)
                else {
                    break;
                };
                (medium, ray) = next;
                continue;
            }
            crossings = 0;
            let bsdf = scene.bsdf_at(&hit);
            if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
                beta *= transmittance;
            }

            // ---- emission found by the BSDF or phase sample
            let le = scene.emitted(&hit);
            if le != Color::ZERO {
                l += beta
                    * le
                    * self.emission_weight(scene, prev_delta, prev_pdf, prev_p, prev_n, &hit);
            }
            if bsdf.is_black() || self.max_depth.is_some_and(|max| depth >= max) {
                break;
            }
            let wo = -ray.dir.normalize();
            let [u_lobe, u_x, u_y, u_rr] = sampler.next_4d();

            // ---- next-event estimation through the media
            if !bsdf.is_delta() {
                l += beta * self.surface_light(scene, &hit, wo, &bsdf, medium, sampler, stats);
            } else {
                self.skip_light_samples(sampler);
            }

            // ---- continue by sampling the BSDF
            let u = Vec2::new(u_x, u_y);
            let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) else {
                break;
            };
            if bs.weight == Color::ZERO {
                break;
            }
            beta *= bs.weight;
            if bs.eta != 1.0 {
                eta_scale *= bs.eta * bs.eta;
            }
            if bs.wi.dot(hit.n) < 0.0 {
                medium = scene.medium_across(material, &hit, medium);
            }
            prev_delta = bs.delta;
            prev_pdf = bs.pdf;
            prev_p = hit.p;
            prev_n = hit.ns;
            ray = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
            depth += 1;
            if !self.roulette(&mut beta, eta_scale, depth, u_rr) {
                break;
            }
        }
        l
    }

    /// Light-sampled direct light at `hit` (the ray arrived in `medium`), with the
    /// transmittance of each shadow ray, MIS-weighted against BSDF sampling.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn surface_light(
        &self,
        scene: &Scene,
        hit: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        medium: Option<u32>,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        self.direct_light_through(scene, hit, wo, bsdf, sampler, stats, |c, sampler| {
            // A shadow ray through a transmissive surface starts on its other side.
            let start = if c.wi.dot(hit.n) < 0.0 {
                scene.medium_across(scene.material(hit), hit, medium)
            } else {
                medium
            };
            Some(scene.transmittance(&c.shadow, start, &mut || sampler.next_1d()))
        })
    }

    /// Light-sampled direct light scattered at the point `p` of `medium` by `phase` into
    /// the direction opposite to `d_in` (the ray's direction there), MIS-weighted against
    /// phase sampling; averaged over `shadow_rays` samples.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn medium_light(
        &self,
        scene: &Scene,
        p: Vec3A,
        d_in: Vec3A,
        phase: HenyeyGreenstein,
        medium: Option<u32>,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        let mut sum = Color::ZERO;
        for _ in 0..self.shadow_rays {
            let [u_light, u_x, u_y, _] = sampler.next_4d();
            let Some(ls) = sample_light_from_medium(scene, p, u_light, Vec2::new(u_x, u_y)) else {
                continue;
            };
            let f = phase.p(d_in, ls.wi);
            if f.is_nan() || f <= 0.0 {
                continue;
            }
            stats.rays += 1;
            let tr = scene.transmittance(&ls.shadow, medium, &mut || sampler.next_1d());
            if tr == Color::ZERO {
                continue;
            }
            let w = if scene.lights[ls.light].is_delta() {
                1.0
            } else {
                power_heuristic(self.shadow_rays as f32 * ls.pdf, phase.pdf(d_in, ls.wi))
            };
            sum += ls.le * tr * (f * w / ls.pdf);
        }
        sum / self.shadow_rays as f32
    }
}
