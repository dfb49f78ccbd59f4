//! Subpath vertices in participating media (Veach 1997, sec. 10.2 and pbrt-v3's
//! `BDPTIntegrator`, sec. 16.3, which scatter in media with the phase function as the
//! vertex's "BSDF"; written anew here).
//!
//! - **The walks**: each segment in a medium is a free flight
//!   ([`crate::medium::Medium::sample_free_flight`]); where it scatters, the subpath gets
//!   a vertex there (`Step::Medium`), whose "BSDF" is the phase function (its value,
//!   and its density for both directions: Henyey-Greenstein is symmetric). Invisible
//!   boundaries are crossed and are no vertices.
//! - **Connections** (light samples, vertex-vertex connections, light tracing) carry the
//!   transmittance of their segment ([`crate::world::Scene::transmittance`]: closed form
//!   in homogeneous media, ratio tracking in the others), from the medium on the side of
//!   each vertex the segment leaves by.
//! - **MIS**: the densities converted to area measure take no cosine at a medium vertex
//!   ([`super::mis::SubpathMis::hit_medium`]); as pbrt-v3's `ConvertDensity`, they leave
//!   out the free-flight densities (transmittance and sigma_t), which every strategy
//!   then leaves out alike: the weights are the power heuristic of these densities, they
//!   still sum to one over the strategies that make a path, and the estimate stays
//!   unbiased (tested on random paths with medium vertices in `tests/vcm.rs`).
//! - **Merging** (VCM) happens at surface vertices only: a medium vertex has no merging
//!   technique, and the recursive quantities leave its merge out.

use super::super::TraceStats;
use crate::Color;
use crate::geometry::Ray;
use crate::material::{Bsdf, TransportMode};
use crate::medium::{FreeFlight, HenyeyGreenstein};
use crate::sampling::Sampler;
use crate::world::{MAX_CROSSINGS, Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// What a subpath's ray found next.
pub(super) enum Step {
    /// It left the scene.
    Escaped,
    /// A surface that is no invisible boundary, with its BSDF.
    Surface(SurfaceHit, Bsdf),
    /// A scattering in a medium: the vertex (a [`medium_point`]), the medium's index, and
    /// the free flight's weight (already in the throughput; for Russian roulette).
    Medium(SurfaceHit, u32, Color),
}

/// A point of a medium as a vertex: no normal (every cosine is one), no error bound (rays
/// leave it from the point itself).
#[inline]
pub(super) fn medium_point(p: Vec3A, t: f32) -> SurfaceHit {
    SurfaceHit {
        t,
        p,
        p_error: Vec3A::ZERO,
        n: Vec3A::ZERO,
        ns: Vec3A::ZERO,
        mapped: false,
        front_face: true,
        uv: Vec2::ZERO,
        vertex_color: Color::ONE,
        material: 0,
        prim: u32::MAX,
    }
}

/// The next vertex along `ray`, which starts in `*medium` (updated as boundaries are
/// crossed), with `beta` multiplied by the free flights' weights and Beer's law in
/// absorbing glass. Scenes without media take [`Scene::next_surface`] alone.
#[inline]
pub(super) fn next_vertex(
    scene: &Scene,
    ray: &Ray,
    medium: &mut Option<u32>,
    beta: &mut Color,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Step {
    if !scene.has_media() {
        return match scene.next_surface(ray, beta) {
            Some((hit, bsdf)) => Step::Surface(hit, bsdf),
            None => Step::Escaped,
        };
    }
    let mut ray = *ray;
    for crossing in 0..=MAX_CROSSINGS {
        if crossing > 0 {
            stats.rays += 1;
        }
        let hit = scene.intersect(&ray);
        if let Some(m) = *medium {
            let t_max = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            let med = &scene.media[m as usize];
            match med.sample_free_flight(&ray, t_max, &mut || sampler.next_1d()) {
                FreeFlight::Pass { weight } => *beta *= weight,
                FreeFlight::Scatter { t, weight } => {
                    *beta *= weight;
                    return Step::Medium(medium_point(ray.at(t), t), m, weight);
                }
            }
        }
        let Some(hit) = hit else {
            return Step::Escaped;
        };
        let material = scene.material(&hit);
        if !material.boundary {
            let bsdf = scene.bsdf_at(&hit);
            if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
                *beta *= transmittance;
            }
            return Step::Surface(hit, bsdf);
        }
        *medium = scene.medium_across(material, &hit, *medium);
        ray = crate::geometry::spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
    }
    *beta = Color::ZERO;
    Step::Escaped
}

/// What scatters at a subpath vertex: a BSDF at a surface, a phase function in a medium.
#[derive(Debug, Clone, Copy)]
pub(super) struct Scatterer<'a> {
    /// The vertex (a [`medium_point`] in a medium).
    pub hit: &'a SurfaceHit,
    /// The BSDF at a surface (unused in a medium).
    pub bsdf: &'a Bsdf,
    /// The phase function in a medium.
    pub phase: Option<HenyeyGreenstein>,
}

impl Scatterer<'_> {
    /// f for light leaving towards `wo` that arrived from `wi` (both unit, away from the
    /// vertex), in `mode`: at a medium vertex the phase function of the propagation
    /// directions `-wi` and `wo`.
    #[inline]
    pub fn f(&self, wo: Vec3A, wi: Vec3A, mode: TransportMode) -> Color {
        match self.phase {
            Some(p) => Color::splat(p.p(-wi, wo)),
            None => super::subpath::eval_at(self.bsdf, self.hit, wo, wi, mode),
        }
    }

    /// The solid-angle density with which a walk in `mode` that arrived along `wo`
    /// samples `wi`.
    #[inline]
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A, mode: TransportMode) -> f32 {
        match self.phase {
            Some(p) => p.pdf(-wo, wi),
            None => super::subpath::pdf_at(self.bsdf, self.hit, wo, wi, mode),
        }
    }

    /// |cos| of the unit direction `d` about the geometric normal (1 in a medium).
    #[inline]
    pub fn cos(&self, d: Vec3A) -> f32 {
        if self.phase.is_some() {
            1.0
        } else {
            d.dot(self.hit.n).abs()
        }
    }

    /// |cos| of `d` about the shading normal (1 in a medium).
    #[inline]
    pub fn cos_shading(&self, d: Vec3A) -> f32 {
        if self.phase.is_some() {
            1.0
        } else {
            d.dot(self.hit.ns).abs()
        }
    }

    /// The medium a segment leaving along `d` starts in, for a walk that arrived in
    /// `medium` (a surface's normal faces the side the walk came from).
    #[inline]
    pub fn medium_towards(&self, scene: &Scene, medium: Option<u32>, d: Vec3A) -> Option<u32> {
        if self.phase.is_none() && d.dot(self.hit.n) < 0.0 {
            scene.medium_across(scene.material(self.hit), self.hit, medium)
        } else {
            medium
        }
    }
}

/// What gets through the segment `shadow`, which starts in `medium`: 0 or 1 in a scene
/// without media (an occlusion test alone), else the transmittance.
#[inline]
pub(super) fn visibility(
    scene: &Scene,
    shadow: &Ray,
    medium: Option<u32>,
    sampler: &mut Sampler,
) -> Color {
    if !scene.has_media() {
        if scene.occluded(shadow) {
            Color::ZERO
        } else {
            Color::ONE
        }
    } else {
        scene.transmittance(shadow, medium, &mut || sampler.next_1d())
    }
}
