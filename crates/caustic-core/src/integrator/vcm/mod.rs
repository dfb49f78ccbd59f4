//! Bidirectional path tracing and vertex connection and merging (Veach 1997, ch. 10;
//! Georgiev, Krivanek, Davidovic & Slusallek 2012, "Light Transport Simulation with
//! Vertex Connection and Merging"; the structure of Georgiev's SmallVCM and his technical
//! report "Implementing Vertex Connection and Merging", written anew here).
//!
//! A render is a sequence of passes; `--spp N` means N passes. Pass `k`:
//!
//! 1. **Light subpaths** ([`subpath`]): one per pixel of the whole image, traced in fixed
//!    chunks on rayon from numbers keyed by `(seed, k, path)`, from every light the
//!    light sampler picks, the environment map included. Each vertex that is not purely
//!    specular is kept, and connected to the camera (light tracing; to a point drawn on a
//!    thin lens): its contribution is a splat at the pixel it projects to. The splats are summed into a
//!    per-pixel image in path order, the same sums on any number of threads.
//! 2. **Merging** (`vcm` only, [`merge`]): a hash grid over the pass's light vertices, of
//!    radius `r_k = r_0 (k + 1)^((alpha - 1) / 2)` (SmallVCM's schedule).
//! 3. **Camera subpaths** ([`connect`]): one per pixel of this part, from the pixel's
//!    sample `k`; at each vertex the emitter it found, a light sample, a connection to
//!    every vertex of the light subpath of the same pixel number, and the merges.
//!
//! Every strategy is weighted by the power heuristic through the recursive quantities of
//! [`mis`]. The pixel's sample of the pass is its camera estimate plus its splats, added
//! to the film as one sample: films of passes and of parts add as for every integrator.
//! A part (`--part I/N`) traces every light subpath (its pixels' splats may come from any
//! of them) and keeps its own pixels' sums; the radius depends on the pass number only,
//! so resume and merge are bit-exact. With merging off (`bdpt`) this is an unbiased
//! bidirectional path tracer with every connection strategy (s, t), t = 1 included.
//!
//! Participating media: both walks scatter in them, and every connection carries the
//! transmittance of its segment; merging is done on surfaces only ([`media`]). The camera
//! is a pinhole or a thin lens. An environment map is a light like the others, its light
//! vertex at infinity (its densities per solid angle: [`escaped_radiance`]); the constant
//! background is no light, found by camera walks only, with weight one.

pub mod connect;
pub mod media;
pub mod merge;
pub mod mis;
pub mod subpath;

use super::TraceStats;
use super::path::PathTracer;
use crate::Color;
use crate::Result;
use crate::desc::{PathSettings, VcmSettings};
use crate::film::Film;
use crate::geometry::Ray;
use crate::render::{PassJob, RenderReport};
use crate::sampling::{Sampler, mix64};
use crate::world::Scene;
use glam::{Vec2, Vec3A};
use merge::MergeGrid;
use mis::MisFactors;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use subpath::{LightVertex, Splat, trace_light_path};

/// Light subpaths traced per parallel task.
const CHUNK: u64 = 256;
/// Chunks traced before their vertices are appended to the pass's.
const BATCH: u64 = 64;
/// Key of the light subpaths' numbers, apart from the camera's.
const LIGHT_KEY: u64 = 0x2545_f491_4f6c_dd1d;
/// Bounces after which Russian roulette kills at least 5 % of the paths (as the path
/// tracer's rule).
const RR_CAP_DEPTH: u32 = 64;

/// The radiance arriving from outside the scene along the unit direction `dir`, found by
/// a camera subpath whose last quantities are `mis` (after its last scatter; `None`: the
/// camera ray itself, weight one). The constant background has weight one (no light
/// subpath starts from it); the environment map's radiance is weighted against the light
/// samples and light subpaths that find it too (SmallVCM's background light: the light
/// vertex at infinity, picked by light sampling with the solid-angle density
/// `pick * pdf_map(dir)`, emitted with that times 1 / (pi r^2) of the scene's disc, as
/// pbrt-v3's `InfiniteAreaLight::Pdf_Le`).
#[inline]
pub fn escaped_radiance(scene: &Scene, dir: Vec3A, mis: Option<&mis::SubpathMis>) -> Color {
    let Some(index) = scene.environment_light() else {
        return scene.background;
    };
    let le = scene.environment_radiance(dir);
    let Some(mis) = mis else {
        return scene.background + le;
    };
    if le == Color::ZERO {
        return scene.background;
    }
    let pick = scene.light_sampler.pmf(index);
    let (pdf_pos, pdf_dir) = scene.lights[index].pdf_le(-dir, -dir);
    let w = mis::weight_emission_hit(mis, pick * pdf_dir, pick * pdf_pos * pdf_dir);
    scene.background + le * w
}

/// A ready BDPT / VCM integrator.
#[derive(Debug, Clone)]
pub struct Vcm {
    /// Maximum bounces of a path (scattering vertices between camera and light);
    /// `None`: Russian roulette only.
    pub max_depth: Option<u32>,
    /// Bounces before Russian roulette starts.
    pub rr_start: u32,
    /// Merging radius of the first pass; `None`: no merging (bidirectional path tracing).
    pub initial_radius: Option<f32>,
    /// The radius shrinks as `(pass + 1)^((alpha - 1) / 2)`.
    pub alpha: f32,
    /// Debugging: only light tracing (every other strategy off, its weight 1), and the
    /// emitters and background the camera sees directly (which no light subpath reaches).
    pub light_tracing_only: bool,
    /// The per-ray estimate for [`Vcm::li`].
    path: PathTracer,
}

/// What one pass shares with its camera subpaths.
pub(super) struct Pass<'a> {
    factors: MisFactors,
    merging: Option<MergeGrid<'a>>,
}

impl Vcm {
    /// From the scene file's `[vcm]` settings; `merging` false gives BDPT.
    pub fn new(scene: &Scene, settings: &VcmSettings, merging: bool) -> Vcm {
        let bounds = scene.accel().bounds();
        let diagonal = if bounds.is_empty() {
            1.0
        } else {
            bounds.diagonal_length()
        };
        let radius = settings
            .initial_radius
            .unwrap_or(diagonal / 200.0)
            .max(f32::MIN_POSITIVE);
        Vcm {
            max_depth: settings.max_depth,
            rr_start: settings.rr_start,
            initial_radius: merging.then_some(radius),
            alpha: settings.alpha,
            light_tracing_only: false,
            path: PathTracer::new(&PathSettings {
                max_depth: settings.max_depth,
                rr_start: settings.rr_start,
                shadow_rays: 1,
            }),
        }
    }

    /// The merging radius of pass `pass` (0-based), if merging.
    pub fn radius(&self, pass: u32) -> Option<f32> {
        let exponent = 0.5 * (f64::from(self.alpha) - 1.0);
        self.initial_radius
            .map(|r0| (f64::from(r0) * (f64::from(pass) + 1.0).powf(exponent)) as f32)
            .map(|r| r.max(1e-7))
    }

    /// A per-ray estimate of the radiance along `ray`: the path tracer's (BDPT and VCM
    /// render by passes, [`crate::render::render_pass`]).
    pub fn li(
        &self,
        scene: &Scene,
        ray: &Ray,
        sampler: &mut Sampler,
        stats: &mut TraceStats,
    ) -> Color {
        self.path.li(scene, ray, sampler, stats)
    }

    /// Runs passes `job.samples` over the tiles of `job.part` into `film`. When `stop`
    /// becomes true the passes are abandoned: `film` is left as it was and `Ok(None)` is
    /// returned.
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
        let n_light = width * film.height() as u64;
        let factors = MisFactors::new(n_light as f32, self.radius(pass));

        // ---- 1. light subpaths, in chunks, with their splats
        let key = mix64(mix64(job.seed ^ LIGHT_KEY) ^ u64::from(pass));
        type Chunk = (Vec<LightVertex>, Vec<u32>, Vec<Splat>, u64);
        let trace_chunk = |c: u64| -> Option<Chunk> {
            if stopped() {
                return None;
            }
            let mut stats = TraceStats::default();
            let (mut vertices, mut ends, mut splats) = (Vec::new(), Vec::new(), Vec::new());
            for path in c * CHUNK..((c + 1) * CHUNK).min(n_light) {
                let mut sampler = Sampler::new(key, path, pass, job.spp);
                trace_light_path(
                    self,
                    scene,
                    &factors,
                    &mut sampler,
                    &mut vertices,
                    &mut splats,
                    &mut stats,
                );
                ends.push(vertices.len() as u32);
            }
            Some((vertices, ends, splats, stats.rays))
        };
        let mut rays = 0;
        let mut vertices = Vec::new();
        let mut path_ends = Vec::with_capacity(n_light as usize);
        let mut splat_image = vec![Color::ZERO; n_light as usize];
        // Batches of chunks, appended in order as they finish: the pass holds its light
        // vertices once, and one batch twice.
        let chunks = n_light.div_ceil(CHUNK);
        let mut first = 0;
        while first < chunks {
            let last = (first + BATCH).min(chunks);
            let batch: Vec<Option<Chunk>> =
                (first..last).into_par_iter().map(trace_chunk).collect();
            if stopped() || batch.iter().any(Option::is_none) {
                return None;
            }
            for (v, ends, splats, r) in batch.into_iter().flatten() {
                let base = vertices.len() as u32;
                vertices.extend_from_slice(&v);
                path_ends.extend(ends.iter().map(|e| base + e));
                // In path order: the same sums on any number of threads.
                for (pixel, c) in splats {
                    splat_image[pixel as usize] += c;
                }
                rays += r;
            }
            first = last;
        }

        // ---- 2. the merging grid
        let merging = self.radius(pass).map(|r| MergeGrid::build(&vertices, r));
        let shared = Pass { factors, merging };

        // ---- 3. camera subpaths of this part's pixels, tile by tile
        let tiles = crate::render::part_tiles(film, &job.part);
        let camera = &scene.camera;
        type TileResult = (Vec<(u32, u32, Color)>, u64);
        let traced: Vec<Option<TileResult>> = tiles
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
                        // As the render loop draws it (a pinhole draws nothing).
                        let lens = if camera.has_lens() {
                            let [u, v, _, _] = sampler.next_4d();
                            Vec2::new(u, v)
                        } else {
                            Vec2::ZERO
                        };
                        let ray = camera.generate_ray(Vec2::new(x as f32, y as f32) + jitter, lens);
                        let first = if pixel == 0 {
                            0
                        } else {
                            path_ends[pixel as usize - 1] as usize
                        };
                        let light_path = &vertices[first..path_ends[pixel as usize] as usize];
                        let l = connect::camera_path(
                            self,
                            scene,
                            &shared,
                            light_path,
                            &ray,
                            &mut sampler,
                            &mut stats,
                        );
                        (x, y, l + splat_image[pixel as usize])
                    })
                    .collect();
                Some((out, stats.rays))
            })
            .collect();
        if stopped() || traced.iter().any(Option::is_none) {
            return None;
        }
        let mut pixels = 0;
        for (out, r) in traced.into_iter().flatten() {
            rays += r;
            for (x, y, l) in out {
                film.add_sample(x, y, l);
                pixels += 1;
            }
        }
        Some((pixels, rays))
    }

    /// Bytes one pass holds per pixel of the image, about: the splat image, the path
    /// ends, and the light vertices (several per path) with their grid entries.
    pub fn bytes_per_pixel() -> u64 {
        let vertex = std::mem::size_of::<LightVertex>() as u64;
        12 + 4 + 4 * (2 * vertex + 8 * crate::integrator::sppm::grid::ENTRY_BYTES as u64 + 16)
    }
}

/// Russian roulette after `rr_start` bounces on the bounce's own weight (as photons
/// take it: throughputs of light subpaths are powers, not fractions): `Some(1 / q)` to
/// continue, `None` to end the path.
#[inline]
pub(super) fn survival_weight(vcm: &Vcm, weight: Color, depth: u32, u_rr: f32) -> Option<f32> {
    if depth < vcm.rr_start {
        return Some(1.0);
    }
    let cap = if depth < RR_CAP_DEPTH { 1.0 } else { 0.95 };
    let q = weight.max_element().min(cap);
    if q.is_nan() || q <= 0.0 || u_rr >= q {
        None
    } else {
        Some(1.0 / q)
    }
}
