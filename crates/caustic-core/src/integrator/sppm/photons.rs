//! The photon half of an SPPM pass (Hachisuka & Jensen 2009, sec. 4; pbrt-v3 sec.
//! 16.2.4): photons leave the lights and the environment as the photon mapper's do
//! ([`EmissionPlan`], importance transport, Russian roulette by the BSDF's weight) and, at
//! every surface that is not a delta one, give `power * f(wo, wi)` to each visible point
//! whose ball holds them. A light's photon gives nothing at its first surface (the visible
//! points light-sample direct light); the environment's does (no light sample sees the
//! background).
//!
//! Contributions are recorded per fixed chunk of photons and added to the visible points
//! in photon order after each batch of chunks: every sum takes its terms in the same order
//! on any number of threads, and memory stays bounded by the batch.

use super::grid::Grid;
use super::visible::VisiblePoint;
use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::photon::emit::{EmissionPlan, scatter, stored_power};
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::Vec3A;

/// One photon's gift to one visible point: `power * f`, before the point's throughput.
#[derive(Debug, Clone, Copy)]
pub struct Record {
    /// Index of the visible point.
    pub point: u32,
    /// The flux it receives.
    pub flux: Color,
}

/// Visible points and their grid, for the photons of one pass.
pub struct Gatherers<'a> {
    /// The pass's visible points.
    pub points: &'a [VisiblePoint],
    /// Their radii, squared.
    pub radius2: &'a [f32],
    /// The grid over them.
    pub grid: &'a Grid,
}

/// Traces photon `i` of `plan` (stream `key`) for at most `max_depth` bounces, appending
/// its records.
pub fn trace_photon(
    scene: &Scene,
    plan: &EmissionPlan,
    key: u64,
    i: u64,
    max_depth: u32,
    gatherers: &Gatherers<'_>,
    records: &mut Vec<Record>,
) -> u64 {
    let (emitter, ray, power, mut sampler) = plan.photon(scene, key, i);
    let from_environment = emitter >= scene.lights.len();
    if scene.has_media() {
        return super::media::trace_photon(
            scene,
            ray,
            power,
            from_environment,
            &mut sampler,
            max_depth,
            gatherers,
            records,
        );
    }
    trace(
        scene,
        ray,
        power,
        from_environment,
        &mut sampler,
        max_depth,
        gatherers,
        records,
    )
}

#[allow(clippy::too_many_arguments)]
fn trace(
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
    for bounce in 0..=max_depth {
        rays += 1;
        let Some((hit, bsdf)) = scene.next_surface(&ray, &mut power) else {
            break;
        };
        let dir = ray.dir.normalize();
        if !bsdf.is_delta() && !bsdf.is_black() && (bounce > 0 || from_environment) {
            deposit(g, &hit, power, -dir, records);
        }
        if bounce == max_depth {
            break;
        }
        let Some((wi, factor, _)) = scatter(&bsdf, &hit, dir, sampler) else {
            break;
        };
        power *= factor;
        ray = spawn_ray(hit.p, hit.p_error, hit.n, wi);
    }
    rays
}

/// A photon of `power` that arrived at `hit` from `wi` (unit, away from the surface): its
/// records for every visible point whose ball holds it and that accepts its surface.
#[inline]
pub(super) fn deposit(
    g: &Gatherers<'_>,
    hit: &SurfaceHit,
    power: Color,
    wi: Vec3A,
    records: &mut Vec<Record>,
) {
    let flux = stored_power(power, wi, hit);
    g.grid.for_each_candidate(hit.p, |k| {
        let vp = &g.points[k as usize];
        if vp.p.distance_squared(hit.p) <= g.radius2[k as usize] && vp.accepts(hit.material, hit.n)
        {
            let gift = flux * vp.f(wi);
            if gift != Color::ZERO && gift.is_finite() {
                records.push(Record {
                    point: k,
                    flux: gift,
                });
            }
        }
    });
}
