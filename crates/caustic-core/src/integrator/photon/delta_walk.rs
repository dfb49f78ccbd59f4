//! Following a ray through delta (mirror, smooth glass) bounces to the first surface that
//! scatters diffusely or glossily: the part that the photon mapper's camera rays, gather
//! rays and secondary bounces share. In a scene with media the walk also passes through
//! invisible boundaries (changing medium) and hands each piece of ray in a medium to the
//! caller, which adds the light the medium scatters into it and attenuates the throughput.

use crate::Color;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::TraceStats;
use crate::material::Bsdf;
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// The random numbers of a walk: a camera sample's or a gather ray's.
pub(super) trait WalkRng {
    /// The next four numbers in [0, 1).
    fn next_4d(&mut self) -> [f32; 4];
    /// The next number in [0, 1).
    fn next_1d(&mut self) -> f32;
}

impl WalkRng for Sampler {
    #[inline]
    fn next_4d(&mut self) -> [f32; 4] {
        Sampler::next_4d(self)
    }
    #[inline]
    fn next_1d(&mut self) -> f32 {
        Sampler::next_1d(self)
    }
}

/// Where a walk through delta bounces ended.
// Returned once per walk, never stored: the size of `Surface` costs nothing.
#[allow(clippy::large_enum_variant)]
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
        /// Radiance collected on the way (emission, light from media and, for escaped
        /// paths, background).
        l: Color,
        /// The medium the walk arrived at `hit` in.
        medium: Option<u32>,
    },
}

/// Follows `ray` (carrying throughput `beta`) through at most `max_depth + 1` hits while
/// they are delta, applying Beer's law inside absorbing glass. At each hit,
/// `emission(hit, beta, through_delta)` says what emitted radiance to add (already
/// weighted by `beta`), where `through_delta` tells whether a delta bounce lies behind the
/// hit (`start_delta` for the first hit). A ray that leaves the scene along `dir` adds the
/// constant background and the environment map's radiance times
/// `environment_weight(dir, through_delta)` (light sampling may have counted the map's
/// share). `rng` draws the numbers of each delta bounce.
///
/// The walk starts in `medium`. Each piece of ray in a medium, `(0, t_end)` of a ray
/// (`t_end` infinite where it leaves the scene), goes to
/// `segment(ray, t_end, medium, rng, stats)`, which returns the radiance the medium sends
/// along it to the walk's start (per unit throughput) and the transmittance by which the
/// throughput is multiplied.
#[allow(clippy::too_many_arguments)]
pub(super) fn follow_delta<R: WalkRng>(
    scene: &Scene,
    mut ray: Ray,
    mut beta: Color,
    start_delta: bool,
    max_depth: u32,
    mut medium: Option<u32>,
    rng: &mut R,
    emission: impl Fn(&SurfaceHit, Color, bool) -> Option<Color>,
    environment_weight: impl Fn(Vec3A, bool) -> f32,
    mut segment: impl FnMut(&Ray, f32, u32, &mut R, &mut TraceStats) -> (Color, Color),
    stats: &mut TraceStats,
) -> DeltaEnd {
    let mut through_delta = start_delta;
    let mut length = 0.0f32;
    let mut l = Color::ZERO;
    let mut depth = 0;
    let mut crossings = 0;
    while depth <= max_depth {
        stats.rays += 1;
        let hit = scene.intersect(&ray);
        if let Some(m) = medium {
            let t_end = hit.as_ref().map_or(f32::INFINITY, |h| h.t);
            let (lm, tr) = segment(&ray, t_end, m, rng, stats);
            l += beta * lm;
            beta *= tr;
        }
        let Some(hit) = hit else {
            if !scene.has_environment() {
                return DeltaEnd::Done(l + beta * scene.background);
            }
            let env = scene.environment_radiance(ray.dir);
            let w = environment_weight(ray.dir, through_delta);
            return DeltaEnd::Done(l + beta * (scene.background + env * w));
        };
        length += hit.t * ray.dir.length();
        let material = scene.material(&hit);
        if material.boundary {
            let Some(next) = scene.cross_boundary(material, &hit, medium, ray.dir, &mut crossings)
            else {
                return DeltaEnd::Done(l);
            };
            (medium, ray) = next;
            continue;
        }
        depth += 1;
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
                medium,
            };
        }
        let [u_lobe, ux, uy, _] = rng.next_4d();
        let Some(s) = hit.sample_bsdf(&bsdf, wo, u_lobe, Vec2::new(ux, uy)) else {
            return DeltaEnd::Done(l);
        };
        beta *= s.weight;
        through_delta = true;
        if s.wi.dot(hit.n) < 0.0 {
            medium = scene.medium_across(material, &hit, medium);
        }
        ray = spawn_ray(hit.p, hit.p_error, hit.n, s.wi);
    }
    DeltaEnd::Done(l)
}
