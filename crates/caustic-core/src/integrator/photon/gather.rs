//! The rendering pass of the photon mapper.
//!
//! A camera ray follows delta (mirror, smooth glass) bounces, counting the emission it
//! meets, up to the first non-delta surface `x`, where the radiance towards the camera is
//! split by the last bounce of light before `x` (Jensen 1996), each path counted once:
//!
//! - **direct** light `L -> x`: light sampling with `shadow_rays` shadow rays, combined by
//!   multiple importance sampling with the gather rays that hit a light (the power
//!   heuristic with the light density weighted by `shadow_rays`, Veach 1997 sec. 9.2, and
//!   the gather rays counted as one sample: weights that grew with the gather count would
//!   hand the direct light to the gather rays, which rarely hit a small light);
//! - **caustics** `L -> specular+ -> x`: the caustic map's radiance estimate at `x` (gather
//!   rays ignore emission reached through a specular chain);
//! - **indirect** light `L -> ... -> y -> (specular*) -> x`, `y` non-delta: final gathering,
//!   `gather_rays` BSDF-sampled rays from `x` (a 4-D Owen-scrambled Sobol set per camera
//!   sample), each following delta bounces to `y`, where the radiance towards `x` is `y`'s
//!   direct light (one shadow ray) plus the global map's estimate at `y`. The global map
//!   holds no first-hit photons, so the two do not overlap. At a diffuse `y` the estimate is
//!   the precomputed irradiance (one nearest-point query) times albedo/pi; at any other
//!   non-delta `y`, a full radiance estimate with its BSDF.
//!
//! With `gather_rays = 0` the global map's radiance estimate at `x` replaces final
//! gathering (fast, blotchy; `docs/report.md`, figures 17 and 18); it leaves out the global
//! photons of caustic paths (light, specular+, `x`) when there is a caustic map, which
//! holds that light already.
//!
//! A gather ray shorter than [`SHORT_GATHER`] times the radius of `y`'s irradiance disc
//! would show the estimate's blur (at corners and contacts, where the disc also reaches
//! past the surface's edge): there `y`'s indirect light is found by one more BSDF-sampled
//! bounce instead (with `y`'s caustics from the caustic map), at most [`MAX_SECONDARY`]
//! times.

use super::PhotonMapper;
use super::delta_walk::{DeltaEnd, WalkRng, follow_delta};
use super::estimate::{self, NEAREST_SLACK, Photons, Query, lookup_irradiance};
use super::kdtree::KnnHeap;
use super::store::PhotonKind;
use super::volume_gather::VolumeRay;
use crate::Color;
use crate::desc::PhotonFilter;
use crate::geometry::{Ray, spawn_ray};
use crate::integrator::TraceStats;
use crate::integrator::direct::{LightCandidate, light_pdf, power_heuristic, sample_light};
use crate::material::Bsdf;
use crate::sampling::{Sampler, mix64};
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};
use std::f32::consts::FRAC_1_PI;

/// Gather rays shorter than this many irradiance radii take another bounce.
pub const SHORT_GATHER: f32 = 3.0;
/// Extra bounces for short gather rays, at most.
pub const MAX_SECONDARY: u32 = 2;
/// A precomputed caustic irradiance stands for a point at most this share of its disc's
/// radius away (beyond, the disc's estimate is not the point's: a k-nearest search).
pub const CAUSTIC_REACH: f32 = 0.5;
/// Visibility photons consulted to skip a shadow ray.
const VISIBILITY_K: usize = 16;

/// Numbers for one gather ray: 4-D Sobol sets indexed by the gather ray's number, scrambled
/// per camera sample, so that the gather rays of one sample are stratified together.
struct GatherRng {
    index: u32,
    seed: u32,
    set: u32,
}

impl WalkRng for GatherRng {
    #[inline]
    fn next_1d(&mut self) -> f32 {
        self.next_4d()[0]
    }

    #[inline]
    fn next_4d(&mut self) -> [f32; 4] {
        self.set += 1;
        if self.set < 64 {
            sobol_burley::sample_4d(self.index, self.set - 1, self.seed)
        } else {
            let h =
                mix64(((self.seed as u64) << 32) ^ ((self.set as u64) << 16) ^ self.index as u64);
            let f = |s: u32| ((h >> s) & 0xffff) as f32 / 65536.0;
            [f(0), f(16), f(32), f(48)]
        }
    }
}

/// Per-call scratch space: the k-nearest heaps of the maps.
struct Scratch {
    caustic: KnnHeap,
    global: Option<KnnHeap>,
    volume: Option<KnnHeap>,
}

impl PhotonMapper {
    /// Radiance arriving along a camera ray.
    pub fn li(
        &self,
        scene: &Scene,
        camera_ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        let mut volume_heap = None;
        let end = follow_delta(
            scene,
            *camera_ray,
            Color::ONE,
            false,
            self.settings.max_depth,
            scene.medium,
            sampler,
            |hit, beta, _| Some(beta * scene.emitted(hit)),
            |_, _| 1.0,
            |ray, t_end, m, rng, stats| {
                let kind = VolumeRay::Camera;
                self.medium_segment(scene, ray, t_end, m, kind, &mut volume_heap, rng, stats)
            },
            stats,
        );
        match end {
            DeltaEnd::Done(l) => l,
            DeltaEnd::Surface {
                hit,
                bsdf,
                wo,
                beta,
                l,
                medium,
                ..
            } => {
                // Every camera hit takes one 4-D sample; the last one's goes unused.
                let _ = sampler.next_4d();
                let mut scratch = Scratch {
                    caustic: KnnHeap::new(self.settings.caustic_k.max(1) as usize),
                    global: None,
                    volume: volume_heap,
                };
                l + beta * self.shade(scene, &hit, wo, &bsdf, medium, sampler, &mut scratch, stats)
            }
        }
    }

    /// Radiance leaving the first non-delta camera hit towards the camera (no emission),
    /// reached in `medium`.
    #[allow(clippy::too_many_arguments)]
    fn shade(
        &self,
        scene: &Scene,
        x: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        medium: Option<u32>,
        sampler: &mut Sampler,
        scratch: &mut Scratch,
        stats: &mut TraceStats,
    ) -> Color {
        let maps = self.maps();
        let n_light = self.settings.shadow_rays.max(1);
        let n_gather = self.settings.gather_rays;

        // ---- direct light by light sampling (MIS with the gather rays)
        let mut l = Color::ZERO;
        for _ in 0..n_light {
            let [u_light, ux, uy, _] = sampler.next_4d();
            let u = Vec2::new(ux, uy);
            l += self.light_sample(
                scene, x, wo, bsdf, u_light, u, n_gather, medium, sampler, stats,
            ) / n_light as f32;
        }

        // ---- caustics from the caustic map
        l += self.caustics(scene, x, wo, bsdf, scratch);

        // ---- indirect light by final gathering
        if n_gather > 0 {
            let seed = sampler_seed(sampler);
            let mut sum = Color::ZERO;
            for j in 0..n_gather {
                let mut rng = GatherRng {
                    index: j,
                    seed,
                    set: 0,
                };
                sum += self.gather(scene, x, wo, bsdf, medium, &mut rng, scratch, stats);
            }
            l += sum / n_gather as f32;
        } else {
            // No final gathering: the global map's estimate seen directly, less its
            // photons of caustic paths when the caustic map above has counted that light.
            let photons = if maps.caustic.is_empty() {
                Photons::All
            } else {
                Photons::NotCausticPaths
            };
            let q = Query::at(x, wo, bsdf);
            l += self.global_radiance(scene, &q, scratch, self.settings.filter, photons);
        }
        l
    }

    /// The global map's radiance estimate at `q` (the heap of `scratch` made on first use).
    fn global_radiance(
        &self,
        scene: &Scene,
        q: &Query,
        scratch: &mut Scratch,
        filter: PhotonFilter,
        photons: Photons,
    ) -> Color {
        let maps = self.maps();
        let k = self.settings.global_k.max(1) as usize;
        let heap = scratch.global.get_or_insert_with(|| KnnHeap::new(k));
        let r2 = maps.global_radius * maps.global_radius;
        estimate::radiance(&maps.global, heap, q, r2, filter, Some(scene), photons)
    }

    /// One gather ray from `x`: the radiance it brings back, weighted by f cos / pdf.
    #[allow(clippy::too_many_arguments)]
    fn gather(
        &self,
        scene: &Scene,
        x: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        medium: Option<u32>,
        rng: &mut GatherRng,
        scratch: &mut Scratch,
        stats: &mut TraceStats,
    ) -> Color {
        let [u_lobe, ux, uy, _] = rng.next_4d();
        let Some(bs) = x.sample_bsdf(bsdf, wo, u_lobe, Vec2::new(ux, uy)) else {
            return Color::ZERO;
        };
        let no_caustic_map = self.maps().caustic.is_empty();
        let n_light = self.settings.shadow_rays.max(1);
        let emission = |y: &SurfaceHit, beta: Color, through_delta: bool| {
            let le = scene.emitted(y);
            if le == Color::ZERO {
                None
            } else if !through_delta {
                // Direct light found by the BSDF sample, weighted against light samples.
                let p_light = light_pdf(scene, x.p, x.ns, y);
                let w = power_heuristic(bs.pdf, n_light as f32 * p_light);
                Some(beta * le * w)
            } else {
                // No caustic map: caustics come from the gather rays.
                no_caustic_map.then(|| beta * le)
            }
        };
        // The environment map found directly is weighted against the light samples, as
        // emission is; through a specular chain it is all the gather ray's (no caustic
        // photons leave the map).
        let environment = |dir: Vec3A, through_delta: bool| {
            if through_delta {
                1.0
            } else {
                power_heuristic(bs.pdf, n_light as f32 * scene.environment_pdf(dir))
            }
        };
        let ray = spawn_ray(x.p, x.p_error, x.n, bs.wi);
        let max_depth = self.settings.max_depth;
        let start = medium_after(scene, x, bs.wi, medium);
        let heap = &mut scratch.volume;
        let segment = |ray: &Ray, t_end, m, rng: &mut GatherRng, stats: &mut TraceStats| {
            self.medium_segment(scene, ray, t_end, m, VolumeRay::Gather, heap, rng, stats)
        };
        let end = follow_delta(
            scene,
            ray,
            bs.weight,
            bs.delta,
            max_depth,
            start,
            rng,
            emission,
            environment,
            segment,
            stats,
        );
        match end {
            DeltaEnd::Done(l) => l,
            DeltaEnd::Surface {
                hit: y,
                bsdf: bsdf_y,
                wo: wo_y,
                length,
                beta,
                l,
                medium,
            } => {
                let at = Vertex {
                    hit: &y,
                    wo: wo_y,
                    bsdf: &bsdf_y,
                    medium,
                };
                l + beta * self.radiance_at(scene, &at, length, 0, rng, scratch, stats)
            }
        }
    }

    /// Radiance leaving the non-delta point `y` towards `wo` by direct light (one shadow
    /// ray) and indirect light (the global map, or one more bounce when `y` is close to
    /// where its light goes: `distance` < [`SHORT_GATHER`] radii).
    #[allow(clippy::too_many_arguments)]
    fn radiance_at(
        &self,
        scene: &Scene,
        at: &Vertex,
        distance: f32,
        level: u32,
        rng: &mut GatherRng,
        scratch: &mut Scratch,
        stats: &mut TraceStats,
    ) -> Color {
        let (y, wo, bsdf) = (at.hit, at.wo, at.bsdf);
        let maps = self.maps();
        let r2 = maps.global_radius * maps.global_radius;
        let [u_light, ux, uy, _] = rng.next_4d();
        let u = Vec2::new(ux, uy);
        let mut l = self.direct_at_gather(scene, at, u_light, u, rng, stats);

        let diffuse_albedo = match bsdf {
            Bsdf::Diffuse { albedo } => Some(*albedo),
            _ => None,
        };
        let irradiance = if diffuse_albedo.is_some() {
            lookup_irradiance(&maps.irradiance, y.p, y.n, r2, NEAREST_SLACK).map(|(ip, _)| ip)
        } else {
            None
        };
        let radius = irradiance.map_or(maps.global_radius, |ip| ip.radius);
        if level < MAX_SECONDARY && distance < SHORT_GATHER * radius {
            // Caustics at y from the caustic map, the rest by another bounce.
            l += self.caustics(scene, y, wo, bsdf, scratch);
            return l + self.secondary(scene, at, level, rng, scratch, stats);
        }
        match (diffuse_albedo, irradiance) {
            (Some(albedo), Some(ip)) => {
                l += albedo * FRAC_1_PI * Color::from(ip.irradiance);
            }
            (Some(_), None) => {}
            (None, _) => {
                let q = Query::at(y, wo, bsdf);
                l += self.global_radiance(scene, &q, scratch, PhotonFilter::Box, Photons::All);
            }
        }
        l
    }

    /// Radiance leaving `x` towards `wo` by the caustic map: at a diffuse surface, the
    /// precomputed caustic irradiance nearest to `x` when `x` lies within [`CAUSTIC_REACH`]
    /// of that point's disc radius; elsewhere (other materials, a caustic's rim, where the
    /// nearest point's disc ends short of `x`), a k-nearest estimate at `x`.
    fn caustics(
        &self,
        scene: &Scene,
        x: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        scratch: &mut Scratch,
    ) -> Color {
        let maps = self.maps();
        if maps.caustic.is_empty() {
            return Color::ZERO;
        }
        let r2 = maps.caustic_radius * maps.caustic_radius;
        if let Bsdf::Diffuse { albedo } = bsdf
            && let Some((ip, d2)) = lookup_irradiance(&maps.caustic_irradiance, x.p, x.n, r2, 1.0)
            && d2 <= (CAUSTIC_REACH * ip.radius).powi(2)
        {
            return *albedo * FRAC_1_PI * Color::from(ip.irradiance);
        }
        let q = Query::at(x, wo, bsdf);
        let filter = self.settings.filter;
        estimate::radiance(
            &maps.caustic,
            &mut scratch.caustic,
            &q,
            r2,
            filter,
            Some(scene),
            Photons::All,
        )
    }

    /// Indirect light at `y` by one BSDF-sampled bounce, caustics excepted: emission is
    /// counted neither directly (direct light at `y` was sampled already) nor after
    /// specular bounces (the caustic map's), unless there is no caustic map.
    #[allow(clippy::too_many_arguments)]
    fn secondary(
        &self,
        scene: &Scene,
        at: &Vertex,
        level: u32,
        rng: &mut GatherRng,
        scratch: &mut Scratch,
        stats: &mut TraceStats,
    ) -> Color {
        let (y, wo, bsdf) = (at.hit, at.wo, at.bsdf);
        let [u_lobe, ux, uy, u_rr] = rng.next_4d();
        let Some(bs) = y.sample_bsdf(bsdf, wo, u_lobe, Vec2::new(ux, uy)) else {
            return Color::ZERO;
        };
        let mut beta = bs.weight;
        // Russian roulette keeps deep corners from costing much.
        let q = beta.max_element().min(1.0);
        if q.is_nan() || q <= 0.0 || u_rr >= q {
            return Color::ZERO;
        }
        beta /= q;
        let no_caustic_map = self.maps().caustic.is_empty();
        // Light reached through a specular chain is the caustic map's, when there is one.
        let emission = |z: &SurfaceHit, beta: Color, through_delta: bool| {
            (through_delta && no_caustic_map).then(|| beta * scene.emitted(z))
        };
        // The environment map seen directly from y is in y's light sample; through a
        // specular chain it is this ray's (no caustic photons leave the map).
        let environment = |_: Vec3A, through_delta: bool| if through_delta { 1.0 } else { 0.0 };
        let ray = spawn_ray(y.p, y.p_error, y.n, bs.wi);
        let max_depth = self.settings.max_depth;
        let start = medium_after(scene, y, bs.wi, at.medium);
        let heap = &mut scratch.volume;
        let segment = |ray: &Ray, t_end, m, rng: &mut GatherRng, stats: &mut TraceStats| {
            self.medium_segment(scene, ray, t_end, m, VolumeRay::Gather, heap, rng, stats)
        };
        let end = follow_delta(
            scene,
            ray,
            beta,
            bs.delta,
            max_depth,
            start,
            rng,
            emission,
            environment,
            segment,
            stats,
        );
        match end {
            DeltaEnd::Done(l) => l,
            DeltaEnd::Surface {
                hit: z,
                bsdf: bsdf_z,
                wo: wo_z,
                length,
                beta,
                l,
                medium,
            } => {
                let at = Vertex {
                    hit: &z,
                    wo: wo_z,
                    bsdf: &bsdf_z,
                    medium,
                };
                l + beta * self.radiance_at(scene, &at, length, level + 1, rng, scratch, stats)
            }
        }
    }

    /// One light sample at the camera hit `x`, weighted against `n_gather` BSDF samples.
    #[allow(clippy::too_many_arguments)]
    fn light_sample(
        &self,
        scene: &Scene,
        x: &SurfaceHit,
        wo: Vec3A,
        bsdf: &Bsdf,
        u_light: f32,
        u: Vec2,
        n_gather: u32,
        medium: Option<u32>,
        rng: &mut impl WalkRng,
        stats: &mut TraceStats,
    ) -> Color {
        let Some(c) = sample_light(scene, x, wo, bsdf, u_light, u).filter(|c| x.keeps_side(c.wi))
        else {
            return Color::ZERO;
        };
        let tr = shadow_transmittance(scene, x, &c, medium, rng, stats);
        if tr == Color::ZERO {
            return Color::ZERO;
        }
        let weight = if n_gather == 0 {
            1.0
        } else {
            c.mis_weight(bsdf, wo, x, self.settings.shadow_rays.max(1))
        };
        tr * c.weighted(weight)
    }

    /// Direct light at a gather point `y` from one light sample (no MIS: gather paths do
    /// not count emission they hit from a non-delta surface).
    fn direct_at_gather(
        &self,
        scene: &Scene,
        at: &Vertex,
        u_light: f32,
        u: Vec2,
        rng: &mut GatherRng,
        stats: &mut TraceStats,
    ) -> Color {
        let y = at.hit;
        let Some(c) =
            sample_light(scene, y, at.wo, at.bsdf, u_light, u).filter(|c| y.keeps_side(c.wi))
        else {
            return Color::ZERO;
        };
        let tr = match self.visibility_hint(scene, y) {
            Some(true) => Color::ONE,
            Some(false) => Color::ZERO,
            None => shadow_transmittance(scene, y, &c, at.medium, rng, stats),
        };
        tr * c.weighted(1.0)
    }

    /// With `shadow_photons` on and one light: `Some(true)` where the nearest visibility
    /// photons are all direct, `Some(false)` where they are all shadow photons, `None`
    /// otherwise (trace a shadow ray).
    fn visibility_hint(&self, scene: &Scene, y: &SurfaceHit) -> Option<bool> {
        // A photon does not say which light it came from: with several lights, a point lit
        // by one could be in the shadow of the light sampled.
        // In a medium, a lit neighbourhood says nothing of the transmittance.
        if !self.settings.shadow_photons || scene.lights.len() != 1 || scene.has_media() {
            return None;
        }
        let maps = self.maps();
        let mut heap = KnnHeap::new(VISIBILITY_K);
        let r2 = maps.global_radius * maps.global_radius;
        maps.visibility.knn(y.p.into(), r2, &mut heap, |ph, d2| {
            estimate::disc_key(ph.pos(), ph.normal(), y.p, y.n, d2)
        });
        if !heap.is_full() {
            return None;
        }
        let mut kinds = heap
            .entries()
            .iter()
            .map(|&(_, i)| maps.visibility.items()[i as usize].kind());
        let first = kinds.next()?;
        kinds
            .all(|k| k == first)
            .then_some(first == PhotonKind::Direct)
    }
}

/// A non-delta surface point that a gather ray or a secondary bounce reached.
struct Vertex<'a> {
    hit: &'a SurfaceHit,
    /// Unit direction back along the arriving ray.
    wo: Vec3A,
    bsdf: &'a Bsdf,
    /// The medium the ray arrived in.
    medium: Option<u32>,
}

/// The medium a ray leaving `hit` along `wi` starts in, the ray having arrived in
/// `medium`: the other side's when `wi` goes through the surface.
#[inline]
fn medium_after(scene: &Scene, hit: &SurfaceHit, wi: Vec3A, medium: Option<u32>) -> Option<u32> {
    if wi.dot(hit.n) < 0.0 {
        scene.medium_across(scene.material(hit), hit, medium)
    } else {
        medium
    }
}

/// The transmittance of the light sample `c`'s shadow ray from `hit` (arrived in
/// `medium`): 0 or 1 in a scene without media (an occlusion test), else through the media
/// and invisible boundaries it crosses.
fn shadow_transmittance(
    scene: &Scene,
    hit: &SurfaceHit,
    c: &LightCandidate,
    medium: Option<u32>,
    rng: &mut impl WalkRng,
    stats: &mut TraceStats,
) -> Color {
    stats.rays += 1;
    if !scene.has_media() {
        return if scene.occluded(&c.shadow) {
            Color::ZERO
        } else {
            Color::ONE
        };
    }
    let start = medium_after(scene, hit, c.wi, medium);
    scene.transmittance(&c.shadow, start, &mut || rng.next_1d())
}

/// A 32-bit scramble seed from the camera sample's numbers.
#[inline]
fn sampler_seed(sampler: &mut Sampler) -> u32 {
    let a = sampler.next_1d().to_bits() as u64;
    let b = sampler.next_1d().to_bits() as u64;
    mix64((a << 32) | b) as u32
}
