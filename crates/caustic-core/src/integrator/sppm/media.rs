//! SPPM's two walks in a scene with participating media, taken only when the scene has
//! one ([`Scene::has_media`]), so that scenes without media run the surface walks
//! unchanged.
//!
//! The media are handled by the camera paths, as the volumetric path tracer handles them
//! (pbrt-v4 sec. 14.1): each segment in a medium is a free flight; where it scatters, the
//! direct light there is light-sampled ([`crate::integrator::direct::sample_light_from_medium`], with the
//! transmittance of the shadow ray) and the path goes on by a phase-function sample,
//! MIS-weighted against the light sample where it finds an emitter. A scattering in a
//! medium is treated like a non-diffuse event: the path continues through it, and visible
//! points stay on surfaces that are not delta ones. At a visible point, the light that has
//! not scattered since it left an emitter is the camera's (light samples and the BSDF
//! sample, each with the transmittance of its segment); every other light is the
//! photons'.
//!
//! Photons fly through the media as the photon mapper's do
//! ([`crate::integrator::photon::emit`]): attenuated by each free flight, scattered by the
//! phase function with Russian roulette on the flight's weight. They are deposited only
//! at visible points on surfaces, and a light's photon is deposited once it has scattered
//! or bounced (before that it carries the light the camera samples). So the media's part
//! of the image is unbiased (no density estimation in the volume), and the surfaces'
//! keeps SPPM's usual consistent bias.

use super::photons::{Gatherers, Record};
use super::visible::VisiblePoint;
use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::TraceStats;
use crate::integrator::path::PathTracer;
use crate::integrator::photon::emit::{flight, scatter, scatter_in_medium};
use crate::medium::FreeFlight;
use crate::sampling::Sampler;
use crate::world::{MAX_CROSSINGS, Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// [`super::visible::camera_path`] in a scene with media.
pub fn camera_path(
    direct: &PathTracer,
    max_depth: u32,
    scene: &Scene,
    camera_ray: &Ray,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> (Color, Option<VisiblePoint>) {
    let mut l = Color::ZERO;
    let mut beta = Color::ONE;
    let mut ray = *camera_ray;
    let mut medium = scene.medium;
    // The last vertex that was no invisible boundary, for the MIS of emitters found.
    let (mut prev_delta, mut prev_pdf, mut prev_p) = (true, 0.0f32, ray.origin);
    // The previous vertex's shading normal; zero in a medium.
    let mut prev_n = Vec3A::ZERO;
    let (mut depth, mut crossings) = (0u32, 0u32);
    loop {
        stats.rays += 1;
        let hit = scene.intersect(&ray);

        // ---- a free flight through the medium the ray is in
        if let Some(m) = medium {
            let med = &scene.media[m as usize];
            let t_max = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            match med.sample_free_flight(&ray, t_max, &mut || sampler.next_1d()) {
                FreeFlight::Pass { weight } => beta *= weight,
                FreeFlight::Scatter { t, weight } => {
                    beta *= weight;
                    if beta.max_element() <= 0.0 || depth >= max_depth {
                        break;
                    }
                    crossings = 0;
                    let d_in = ray.dir.normalize();
                    let p = ray.at(t);
                    let phase = med.phase();
                    let [_, u_x, u_y, u_rr] = sampler.next_4d();
                    l += beta * direct.medium_light(scene, p, d_in, phase, medium, sampler, stats);
                    let ps = phase.sample(d_in, Vec2::new(u_x, u_y));
                    beta *= ps.weight;
                    (prev_delta, prev_pdf, prev_p, prev_n) = (false, ps.pdf, p, Vec3A::ZERO);
                    ray = Ray::new(p, ps.wi);
                    depth += 1;
                    if !direct.roulette(&mut beta, 1.0, depth, u_rr) {
                        break;
                    }
                    continue;
                }
            }
        }

        let Some(hit) = hit else {
            // After delta bounces only, the whole background (as the surface walk); after
            // a scattering in a medium, weighted against that vertex's light sample.
            l += beta
                * if prev_delta {
                    scene.background_radiance(ray.dir)
                } else {
                    direct.escaped(scene, ray.dir, prev_delta, prev_pdf)
                };
            break;
        };
        let material = scene.material(&hit);
        if material.boundary {
            let Some(next) = scene.cross_boundary(material, &hit, medium, ray.dir, &mut crossings)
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
        let le = scene.emitted(&hit);
        if le != Color::ZERO {
            l += beta
                * le
                * direct.emission_weight(scene, prev_delta, prev_pdf, prev_p, prev_n, &hit);
        }
        if bsdf.is_black() {
            break;
        }
        let wo = -ray.dir.normalize();
        let [u_lobe, u_x, u_y, _] = sampler.next_4d();
        let u = Vec2::new(u_x, u_y);
        if !bsdf.is_delta() {
            // ---- the light that has not scattered: light samples and the BSDF sample
            l += beta * direct.surface_light(scene, &hit, wo, &bsdf, medium, sampler, stats);
            if let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) {
                let mut weight = bs.weight;
                if weight != Color::ZERO {
                    let start = if bs.wi.dot(hit.n) < 0.0 {
                        scene.medium_across(material, &hit, medium)
                    } else {
                        medium
                    };
                    let next = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
                    match unscattered_surface(scene, next, start, &mut weight, sampler, stats) {
                        Some(light_hit) => {
                            let le = scene.emitted(&light_hit);
                            if le != Color::ZERO {
                                let mis = direct.emission_weight(
                                    scene, bs.delta, bs.pdf, hit.p, hit.ns, &light_hit,
                                );
                                l += beta * weight * le * mis;
                            }
                        }
                        None if scene.has_environment() && weight != Color::ZERO => {
                            let le = direct.escaped_environment(scene, next.dir, bs.delta, bs.pdf);
                            l += beta * weight * le;
                        }
                        None => {}
                    }
                }
            }
            let point = VisiblePoint {
                p: hit.p,
                n: hit.n,
                ns: hit.ns,
                front_face: hit.front_face,
                wo,
                bsdf,
                beta,
                material: hit.material,
            };
            return (l, Some(point));
        }
        if depth >= max_depth {
            break;
        }
        let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) else {
            break;
        };
        beta *= bs.weight;
        if beta == Color::ZERO {
            break;
        }
        if bs.wi.dot(hit.n) < 0.0 {
            medium = scene.medium_across(material, &hit, medium);
        }
        (prev_delta, prev_pdf, prev_p, prev_n) = (bs.delta, bs.pdf, hit.p, hit.ns);
        ray = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
        depth += 1;
    }
    (l, None)
}

/// The first surface that is no invisible boundary along `ray` (which starts in
/// `medium`), with `weight` multiplied by the transmittance of the media on the way (and
/// of absorbing glass); `None` when the ray leaves the scene (`weight` then carries the
/// transmittance to infinity) or is blocked by too many boundaries (`weight` zero).
fn unscattered_surface(
    scene: &Scene,
    mut ray: Ray,
    mut medium: Option<u32>,
    weight: &mut Color,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Option<SurfaceHit> {
    for _ in 0..MAX_CROSSINGS {
        stats.rays += 1;
        let hit = scene.intersect(&ray);
        if let Some(m) = medium {
            let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            *weight *=
                scene.media[m as usize].transmittance(&ray, t_end, &mut || sampler.next_1d());
        }
        let hit = hit?;
        let material = scene.material(&hit);
        if !material.boundary {
            let bsdf = scene.bsdf_at(&hit);
            if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
                *weight *= transmittance;
            }
            return Some(hit);
        }
        medium = scene.medium_across(material, &hit, medium);
        ray = spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
    }
    *weight = Color::ZERO;
    None
}

/// [`super::photons::trace_photon`]'s walk in a scene with media: from the scene's
/// medium, through free flights and phase-function scatterings, for at most `max_depth`
/// scatterings and bounces, appending its records. Returns the rays traced.
#[allow(clippy::too_many_arguments)]
pub fn trace_photon(
    scene: &Scene,
    mut ray: Ray,
    mut power: Color,
    from_environment: bool,
    sampler: &mut Sampler,
    max_depth: u32,
    g: &Gatherers<'_>,
    records: &mut Vec<Record>,
) -> u64 {
    let mut rays = 0;
    let mut medium = scene.medium;
    // Until the photon scatters or bounces it carries the light the camera samples.
    let mut interacted = from_environment;
    let (mut depth, mut crossings) = (0u32, 0u32);
    loop {
        rays += 1;
        let hit = scene.intersect(&ray);
        if let Some((m, p, weight)) = flight(scene, &ray, hit.as_ref(), medium, &mut power, sampler)
        {
            if depth >= max_depth {
                break;
            }
            depth += 1;
            crossings = 0;
            interacted = true;
            let dir = ray.dir.normalize();
            let Some(wi) = scatter_in_medium(scene, m, dir, weight, &mut power, sampler) else {
                break;
            };
            ray = Ray::new(p, wi);
            continue;
        }
        let Some(hit) = hit else {
            break;
        };
        let material = scene.material(&hit);
        if material.boundary {
            let Some(next) = scene.cross_boundary(material, &hit, medium, ray.dir, &mut crossings)
            else {
                break;
            };
            (medium, ray) = next;
            continue;
        }
        crossings = 0;
        let bsdf = scene.bsdf_at(&hit);
        if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
            power *= transmittance;
        }
        let dir = ray.dir.normalize();
        if !bsdf.is_delta() && !bsdf.is_black() && interacted {
            super::photons::deposit(g, &hit, power, -dir, records);
        }
        if depth >= max_depth {
            break;
        }
        let Some((wi, factor, _)) = scatter(&bsdf, &hit, dir, sampler) else {
            break;
        };
        power *= factor;
        if wi.dot(hit.n) < 0.0 {
            medium = scene.medium_across(material, &hit, medium);
        }
        interacted = true;
        depth += 1;
        ray = spawn_ray(hit.p, hit.p_error, hit.n, wi);
    }
    rays
}
