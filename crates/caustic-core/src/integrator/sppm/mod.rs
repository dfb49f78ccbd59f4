//! Stochastic progressive photon mapping (Hachisuka & Jensen 2009, "Stochastic
//! Progressive Photon Mapping"; the structure follows pbrt-v3's `SPPMIntegrator`, Pharr,
//! Jakob & Humphreys 2016, sec. 16.2, written anew here).
//!
//! A render is a sequence of passes. Pass `k` of a render of seed `s`:
//!
//! 1. **Camera**: one path per pixel, from the pixel's sample `k`, through delta bounces to
//!    a visible point ([`visible`]); the light found on the way (emission, and direct light
//!    at the visible point) is added to the pixel's `direct` sum.
//! 2. **Photons**: `photons_per_pass` photons from the lights and the environment, their
//!    stream keyed by `(s, k)` alone ([`photons`]); each visible point sums the flux
//!    `Phi` and the count `M` of the photons that land within its radius, found through a
//!    hash grid over the points ([`grid`]).
//! 3. **Update** (Hachisuka & Jensen, eq. 6-8): `N' = N + alpha M`,
//!    `R' = R sqrt(N' / (N + M))`, `tau' = (tau + beta Phi) R'^2 / R^2`.
//!
//! After `P` passes a pixel's radiance is `direct / P + tau / (P pi R^2)`: each photon
//! carries its emitter's power over the photon count of its pass, so `tau / P` is flux per
//! pass. The radius shrinks so that the bias vanishes while the variance does too
//! (consistent; the error of an alpha = 2/3 render falls about as `P^(-1/3)` in RMS,
//! Knaus & Zwicker 2011), unlike the photon mapper's fixed blur.
//!
//! In a scene with participating media the camera paths scatter in the media on their way
//! to a surface, and the photons fly through them; photons are gathered on surfaces only
//! ([`media`], which says why this is consistent).
//!
//! The state between passes is per pixel ([`crate::film::PhotonPixel`] in the film, which
//! checkpoints store): memory is bounded by the pixels, not by the photons traced. Each
//! pixel's statistics depend only on its own visible points and on the photons, which every
//! part of a split render traces alike: a part (`--part I/N`, tiles round-robin) keeps only
//! its pixels' visible points, and the parts' pixels assemble into the whole render bit for
//! bit (`caustic merge`). Every part pays for all of the photons.

pub mod grid;
pub mod media;
pub mod photons;
pub mod visible;

use super::TraceStats;
use super::path::PathTracer;
use crate::Color;
use crate::Result;
use crate::desc::{PathSettings, SppmSettings};
use crate::film::{Film, PhotonPixel, is_valid_sample};
use crate::geometry::Ray;
use crate::integrator::photon::emit::EmissionPlan;
use crate::render::{PassJob, RenderReport};
use crate::sampling::{Sampler, mix64};
use crate::world::Scene;
use glam::Vec2;
use grid::Grid;
use photons::{Gatherers, Record, trace_photon};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use visible::{VisiblePoint, camera_path};

/// Photons traced per parallel task.
const CHUNK: u64 = 1024;
/// Chunks whose records are held before they are added to the visible points.
const BATCH: u64 = 64;
/// Key of the photon streams, apart from the photon mapper's.
const PHOTON_KEY: u64 = 0x5bd1_e995_c2b2_ae35;

/// A ready SPPM integrator: its settings resolved for a scene.
#[derive(Debug, Clone)]
pub struct Sppm {
    /// Photons emitted per pass (about: every emitter gets at least one).
    pub photons_per_pass: u64,
    /// Radius of a pixel before its first pass.
    pub initial_radius: f32,
    /// The fraction of new photons kept per pass.
    pub alpha: f64,
    /// Bounces of camera and photon paths.
    pub max_depth: u32,
    /// Direct lighting at visible points (one light sample, with MIS).
    direct: PathTracer,
    /// The emission of every pass.
    plan: EmissionPlan,
}

impl Sppm {
    /// From the scene file's `[sppm]` settings.
    pub fn new(scene: &Scene, settings: &SppmSettings) -> Sppm {
        let pixels = scene.camera.width() as u64 * scene.camera.height() as u64;
        let photons_per_pass = settings.photons_per_pass.map_or(pixels.max(1), u64::from);
        let bounds = scene.accel().bounds();
        let diagonal = if bounds.is_empty() {
            1.0
        } else {
            bounds.diagonal_length()
        };
        let initial_radius = settings
            .initial_radius
            .unwrap_or(diagonal / 100.0)
            .max(f32::MIN_POSITIVE);
        Sppm {
            photons_per_pass,
            initial_radius,
            alpha: f64::from(settings.alpha),
            max_depth: settings.max_depth,
            direct: PathTracer::new(&PathSettings {
                shadow_rays: 1,
                ..PathSettings::default()
            }),
            plan: EmissionPlan::new(scene, photons_per_pass),
        }
    }

    /// The part of a camera ray's radiance that needs no photons (emission and direct
    /// light at the visible point). SPPM has no per-ray estimate of the whole radiance:
    /// render it by passes ([`crate::render::render_pass`]).
    pub fn li(
        &self,
        scene: &Scene,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        camera_path(&self.direct, self.max_depth, scene, ray, sampler, stats).0
    }

    /// Runs passes `job.samples` (SPPM pass indices) over the tiles of `job.part` into
    /// `film`. When `stop` becomes true the passes are abandoned: `film` is left as it was
    /// and `Ok(None)` is returned.
    pub fn render_pass(
        &self,
        pool: &rayon::ThreadPool,
        scene: &Scene,
        job: &PassJob,
        film: &mut Film,
        stop: &AtomicBool,
        progress: &(dyn Fn(u64) + Sync),
    ) -> Result<Option<RenderReport>> {
        crate::render::run_passes(pool, scene, job, film, progress, |pass, target| {
            self.pass(scene, job, pass, target, stop)
        })
    }

    /// One pass; `None` (film untouched) when stopped. Returns pixels done and rays.
    fn pass(
        &self,
        scene: &Scene,
        job: &PassJob,
        pass: u32,
        film: &mut Film,
        stop: &AtomicBool,
    ) -> Option<(u64, u64)> {
        let stopped = || stop.load(Ordering::Relaxed);
        let width = film.width() as u64;
        // ---- 1. camera paths of this part's pixels, tile by tile
        let tiles = crate::render::part_tiles(film, &job.part);
        let camera = &scene.camera;
        type PixelResult = (u64, Color, Option<VisiblePoint>);
        let traced: Vec<Option<(Vec<PixelResult>, u64)>> = tiles
            .par_iter()
            .map(|tile| {
                if stopped() {
                    return None;
                }
                let mut stats = TraceStats::default();
                let out = tile
                    .pixel_coords()
                    .map(|(x, y)| {
                        let pixel = y as u64 * width + x as u64;
                        let mut sampler = Sampler::new(job.seed, pixel, pass, job.spp);
                        let jitter = sampler.pixel_jitter();
                        let lens = if camera.has_lens() {
                            let [u, v, _, _] = sampler.next_4d();
                            Vec2::new(u, v)
                        } else {
                            Vec2::ZERO
                        };
                        let ray = camera.generate_ray(Vec2::new(x as f32, y as f32) + jitter, lens);
                        let (l, vp) = camera_path(
                            &self.direct,
                            self.max_depth,
                            scene,
                            &ray,
                            &mut sampler,
                            &mut stats,
                        );
                        (pixel, l, vp)
                    })
                    .collect();
                Some((out, stats.rays))
            })
            .collect();
        if stopped() || traced.iter().any(Option::is_none) {
            return None;
        }
        let mut rays: u64 = traced.iter().flatten().map(|t| t.1).sum();
        let pixels: Vec<PixelResult> = traced.into_iter().flatten().flat_map(|t| t.0).collect();

        // ---- 2. photons into the visible points
        let stats = film.photon_pixels_mut();
        let mut points = Vec::new();
        let mut balls = Vec::new();
        for (pixel, _, vp) in &pixels {
            if let Some(vp) = vp {
                let r = radius_of(&stats[*pixel as usize], self.initial_radius) as f32;
                points.push(*vp);
                balls.push((vp.p, r));
            }
        }
        let grid = Grid::build(&balls);
        let radius2: Vec<f32> = balls.iter().map(|b| b.1 * b.1).collect();
        let gatherers = Gatherers {
            points: &points,
            radius2: &radius2,
            grid: &grid,
        };
        let mut phi = vec![[0.0f64; 3]; points.len()];
        let mut count = vec![0u64; points.len()];
        let key = mix64(mix64(job.seed ^ PHOTON_KEY) ^ u64::from(pass));
        let total = self.plan.total();
        let chunks = total.div_ceil(CHUNK);
        if !points.is_empty() {
            let mut first = 0;
            while first < chunks {
                let last = (first + BATCH).min(chunks);
                let batch: Vec<Option<(Vec<Record>, u64)>> = (first..last)
                    .into_par_iter()
                    .map(|c| {
                        if stopped() {
                            return None;
                        }
                        let mut records = Vec::new();
                        let mut rays = 0;
                        for i in c * CHUNK..((c + 1) * CHUNK).min(total) {
                            rays += trace_photon(
                                scene,
                                &self.plan,
                                key,
                                i,
                                self.max_depth,
                                &gatherers,
                                &mut records,
                            );
                        }
                        Some((records, rays))
                    })
                    .collect();
                if stopped() || batch.iter().any(Option::is_none) {
                    return None;
                }
                // In photon order: the same sums on any number of threads.
                for (records, r) in batch.into_iter().flatten() {
                    rays += r;
                    for rec in records {
                        let k = rec.point as usize;
                        let [a, b, c] = rec.flux.to_array();
                        phi[k][0] += f64::from(a);
                        phi[k][1] += f64::from(b);
                        phi[k][2] += f64::from(c);
                        count[k] += 1;
                    }
                }
                first = last;
            }
        }

        // ---- 3. the per-pixel update (Hachisuka & Jensen 2009, eq. 6-8)
        let mut dropped = 0;
        let mut next_point = 0;
        for (pixel, l, vp) in &pixels {
            let s = &mut stats[*pixel as usize];
            if is_valid_sample(*l) {
                let [a, b, c] = l.to_array();
                s.direct[0] += f64::from(a);
                s.direct[1] += f64::from(b);
                s.direct[2] += f64::from(c);
            } else {
                dropped += 1;
            }
            let r = radius_of(s, self.initial_radius);
            s.radius = r;
            if let Some(vp) = vp {
                let k = next_point;
                next_point += 1;
                let m = count[k] as f64;
                if m > 0.0 {
                    let n_new = s.photons + self.alpha * m;
                    let shrink = n_new / (s.photons + m); // R'^2 / R^2
                    let beta = vp.beta.to_array();
                    for ch in 0..3 {
                        s.tau[ch] = (s.tau[ch] + f64::from(beta[ch]) * phi[k][ch]) * shrink;
                    }
                    s.photons = n_new;
                    s.radius = r * shrink.sqrt();
                }
            }
        }
        // ---- the image: sum = direct + tau / (pi R^2) over `passes` samples
        let snapshot: Vec<(u64, PhotonPixel)> = pixels
            .iter()
            .map(|(p, _, _)| (*p, stats[*p as usize]))
            .collect();
        for (pixel, s) in snapshot {
            let (x, y) = ((pixel % width) as u32, (pixel / width) as u32);
            let area = std::f64::consts::PI * s.radius * s.radius;
            let sum = [0, 1, 2].map(|c| {
                let indirect = if s.tau[c] > 0.0 { s.tau[c] / area } else { 0.0 };
                s.direct[c] + indirect
            });
            let passes = film.samples(x, y) + 1;
            film.set_pixel_sum(x, y, sum, passes);
        }
        film.set_dropped_samples(film.dropped_samples() + dropped);
        Some((pixels.len() as u64, rays))
    }

    /// Bytes one pass holds per pixel of its part, at most: the camera paths' results
    /// (twice, while they are gathered), the visible point and its ball, at most eight grid
    /// entries (twice, while they are sorted) and the photon sums.
    pub fn bytes_per_pixel() -> u64 {
        let result = std::mem::size_of::<(u64, Color, Option<VisiblePoint>)>();
        let point = std::mem::size_of::<VisiblePoint>() + 16 + 4;
        (2 * result + point + 2 * 8 * grid::ENTRY_BYTES + 24 + 8) as u64
    }
}

/// A pixel's radius: its own once it has one, the initial radius before.
#[inline]
fn radius_of(s: &PhotonPixel, initial: f32) -> f64 {
    if s.radius > 0.0 {
        s.radius
    } else {
        f64::from(initial)
    }
}
