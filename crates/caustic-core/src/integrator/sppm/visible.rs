//! The camera half of an SPPM pass (Hachisuka & Jensen 2009, sec. 4; pbrt-v3 sec.
//! 16.2.2): a camera path follows delta (mirror, smooth glass) bounces to the first surface
//! that is not a delta one and leaves a *visible point* there, glossy ones included. The
//! light that needs no photons is added on the way: emission seen directly or through
//! delta bounces, and direct light at the visible point by light sampling and BSDF
//! sampling, weighted by multiple importance sampling as the path tracer weighs them.
//!
//! pbrt-v3 samples its way through purely glossy surfaces to a diffuse one instead (a sharp
//! lobe gathers photons noisily). Built that way here, rough glass lit by a point light
//! came out 1.4 to 1.8 % brighter than the path tracer, not falling with the passes (1024),
//! where a visible point on the glass itself agrees (-0.01 %); so the simpler rule stays
//! until that is understood (bench/sppm.md, which also records rough glass's own gap).

use super::super::TraceStats;
use super::super::path::PathTracer;
use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::material::Bsdf;
use crate::sampling::Sampler;
use crate::world::Scene;
use glam::{Vec2, Vec3A};

/// Where a camera path ends in one pass: the point whose neighbourhood gathers photons.
#[derive(Debug, Clone, Copy)]
pub struct VisiblePoint {
    /// Position.
    pub p: Vec3A,
    /// Geometric normal, on the side the camera path came from.
    pub n: Vec3A,
    /// Shading normal, on the same side.
    pub ns: Vec3A,
    /// Whether the path hit the surface's outside.
    pub front_face: bool,
    /// Unit direction back along the camera path.
    pub wo: Vec3A,
    /// The surface's BSDF there.
    pub bsdf: Bsdf,
    /// The camera path's throughput up to the point.
    pub beta: Color,
    /// The material index of the surface.
    pub material: u32,
}

impl VisiblePoint {
    /// Whether a photon that landed on a surface of material `material` and geometric
    /// normal `n` (on its side of arrival) is counted: the material must be the point's and
    /// the two surfaces must face alike (within 60 degrees; both ways for glass, which is
    /// lit through), so that light does not leak through thin walls, around corners or from
    /// another object within the radius (a photon inside a glass ball resting on a floor
    /// would light the floor before it gets there). As the radius shrinks only the point's
    /// own surface is left, so the test removes bias and adds none.
    #[inline]
    pub fn accepts(&self, material: u32, n: Vec3A) -> bool {
        if material != self.material {
            return false;
        }
        let cos = self.n.dot(n);
        if self.bsdf.transmits() {
            cos.abs() > 0.5
        } else {
            cos > 0.5
        }
    }

    /// f(wo, wi) for a photon arriving from `wi` (unit, pointing away from the surface).
    #[inline]
    pub fn f(&self, wi: Vec3A) -> Color {
        self.bsdf.eval(self.wo, wi, self.ns, self.front_face)
    }
}

/// Traces the camera path of `ray`: the light found without photons, and the visible point
/// (none when the path leaves the scene, is absorbed or runs out of `max_depth` bounces).
pub fn camera_path(
    direct: &PathTracer,
    max_depth: u32,
    scene: &Scene,
    camera_ray: &Ray,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> (Color, Option<VisiblePoint>) {
    if scene.has_media() {
        return super::media::camera_path(direct, max_depth, scene, camera_ray, sampler, stats);
    }
    let mut l = Color::ZERO;
    let mut beta = Color::ONE;
    let mut ray = *camera_ray;
    for depth in 0..=max_depth {
        stats.rays += 1;
        let Some((hit, bsdf)) = scene.next_surface(&ray, &mut beta) else {
            // The background seen through delta bounces. (The constant background's light
            // on a visible point comes from the environment's photons; the map's from
            // light sampling below.)
            l += beta * scene.background_radiance(ray.dir);
            break;
        };
        // Every earlier vertex was a delta one: no light sample could have found this.
        l += beta * scene.emitted(&hit);
        if bsdf.is_black() {
            break;
        }
        let wo = -ray.dir.normalize();
        let [u_lobe, u_x, u_y, _] = sampler.next_4d();
        let u = Vec2::new(u_x, u_y);
        if !bsdf.is_delta() {
            l += beta
                * direct.direct_light_through(scene, &hit, wo, &bsdf, sampler, stats, |c, _| {
                    (!scene.occluded(&c.shadow)).then_some(Color::ONE)
                });
            // The BSDF-sampled half of direct light: emitters it finds, MIS-weighted.
            if let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) {
                let mut weight = bs.weight;
                let next = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
                stats.rays += 1;
                if weight != Color::ZERO {
                    match scene.next_surface(&next, &mut weight) {
                        Some((light_hit, _)) => {
                            let le = scene.emitted(&light_hit);
                            if le != Color::ZERO {
                                let mis = direct.emission_weight(
                                    scene, bs.delta, bs.pdf, hit.p, hit.ns, &light_hit,
                                );
                                l += beta * weight * le * mis;
                            }
                        }
                        // The environment map found by the BSDF sample, MIS-weighted (the
                        // constant background's part is the photons').
                        None if scene.has_environment() => {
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
        if depth == max_depth {
            break;
        }
        let Some(bs) = hit.sample_bsdf(&bsdf, wo, u_lobe, u) else {
            break;
        };
        beta *= bs.weight;
        if beta == Color::ZERO {
            break;
        }
        ray = spawn_ray(hit.p, hit.p_error, hit.n, bs.wi);
    }
    (l, None)
}
