//! Following a ray through delta (mirror, smooth glass) bounces to the first surface that
//! scatters diffusely or glossily: the part that the photon mapper's camera rays, gather
//! rays and secondary bounces share.

use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::TraceStats;
use crate::material::Bsdf;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// Where a walk through delta bounces ended.
pub(super) enum DeltaEnd {
    /// The path is over (it escaped to the background, met a black surface, failed to
    /// sample a bounce or ran out of depth), with the radiance it collected.
    Done(Color),
    /// It reached a non-delta surface.
    Surface {
        /// The surface.
        hit: SurfaceHit,
        /// Its BSDF there.
        bsdf: Bsdf,
        /// Unit direction back along the arriving ray.
        wo: Vec3A,
        /// Length of the whole walk, from its start to `hit`.
        length: f32,
        /// Throughput from the start to `hit`.
        beta: Color,
        /// Radiance collected on the way (emission and, for escaped paths, background).
        l: Color,
    },
}

/// Follows `ray` (carrying throughput `beta`) through at most `max_depth + 1` hits while
/// they are delta, applying Beer's law inside absorbing glass. At each hit,
/// `emission(hit, beta, through_delta)` says what emitted radiance to add (already
/// weighted by `beta`), where `through_delta` tells whether a delta bounce lies behind the
/// hit (`start_delta` for the first hit). A ray that leaves the scene along `dir` adds the
/// constant background and the environment map's radiance times
/// `environment_weight(dir, through_delta)` (light sampling may have counted the map's
/// share). `next_4d` draws the numbers of each delta bounce.
#[allow(clippy::too_many_arguments)]
pub(super) fn follow_delta(
    scene: &Scene,
    mut ray: Ray,
    mut beta: Color,
    start_delta: bool,
    max_depth: u32,
    next_4d: &mut impl FnMut() -> [f32; 4],
    emission: impl Fn(&SurfaceHit, Color, bool) -> Option<Color>,
    environment_weight: impl Fn(Vec3A, bool) -> f32,
    stats: &mut TraceStats,
) -> DeltaEnd {
    let mut through_delta = start_delta;
    let mut length = 0.0f32;
    let mut l = Color::ZERO;
    for _ in 0..=max_depth {
        stats.rays += 1;
        let Some(hit) = scene.intersect(&ray) else {
            if !scene.has_environment() {
                return DeltaEnd::Done(l + beta * scene.background);
            }
            let env = scene.environment_radiance(ray.dir);
            let w = environment_weight(ray.dir, through_delta);
            return DeltaEnd::Done(l + beta * (scene.background + env * w));
        };
        length += hit.t * ray.dir.length();
        let bsdf = scene.bsdf_at(&hit);
        if let Some(transmittance) = hit.interior_transmittance(&bsdf, &ray) {
            beta *= transmittance;
        }
        if let Some(le) = emission(&hit, beta, through_delta) {
            l += le;
        }
        if bsdf.is_black() {
            return DeltaEnd::Done(l);
        }
        let wo = -ray.dir.normalize();
        if !bsdf.is_delta() {
            return DeltaEnd::Surface {
                hit,
                bsdf,
                wo,
                length,
                beta,
                l,
            };
        }
        let [u_lobe, ux, uy, _] = next_4d();
        let Some(s) = bsdf.sample(wo, hit.ns, hit.front_face, u_lobe, Vec2::new(ux, uy)) else {
            return DeltaEnd::Done(l);
        };
        beta *= s.weight;
        through_delta = true;
        ray = spawn_ray(hit.p, hit.p_error, hit.n, s.wi);
    }
    DeltaEnd::Done(l)
}
