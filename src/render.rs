//! Rendering: the image is cut into tiles that rayon's threads take in any order; every
//! pixel belongs to one tile and its samples are summed in sample order, so the image is
//! the same bit for bit on any number of threads.

use crate::film::{Film, FilmTile};
use crate::integrator::{Integrator, TraceStats};
use crate::sampling::Sampler;
use crate::scene::Scene;
use crate::{Error, Result};
use glam::Vec2;
use rayon::prelude::*;
use std::ops::Range;
use std::time::{Duration, Instant};

/// Edge length of a render tile in pixels.
pub const TILE_SIZE: u32 = 16;

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderRequest {
    /// Samples per pixel of the whole render (the stratification is over all of them).
    pub spp: u32,
    /// Which of those samples to take now (a pass); `0..spp` for all.
    pub samples: Range<u32>,
    /// Seed of every random number.
    pub seed: u64,
    /// Worker threads; `None` uses every core.
    pub threads: Option<usize>,
}

/// What a render did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderReport {
    /// Wall-clock time.
    pub elapsed: Duration,
    /// Pixel samples taken.
    pub samples: u64,
    /// Rays traced.
    pub rays: u64,
    /// Samples dropped for being NaN or infinite.
    pub dropped_samples: u64,
}

/// Renders `request.samples` of every pixel into `film`. `progress` is called with the
/// number of pixel samples finished so far, from worker threads, after each tile.
pub fn render(
    scene: &Scene,
    integrator: &Integrator,
    request: &RenderRequest,
    film: &mut Film,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderReport> {
    let start = Instant::now();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = request.threads {
        builder = builder.num_threads(n);
    }
    let pool = builder
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))?;
    let dropped_before = film.dropped_samples();
    let tiles = film.tiles(TILE_SIZE);
    let done = std::sync::atomic::AtomicU64::new(0);
    let per_pixel = (request.samples.end.saturating_sub(request.samples.start)) as u64;
    let results: Vec<(FilmTile, TraceStats)> = pool.install(|| {
        tiles
            .into_par_iter()
            .map(|mut tile| {
                let stats = render_tile(scene, integrator, request, &mut tile);
                let pixels = (tile.width() * tile.height()) as u64;
                let total =
                    done.fetch_add(pixels * per_pixel, std::sync::atomic::Ordering::Relaxed);
                progress(total + pixels * per_pixel);
                (tile, stats)
            })
            .collect()
    });
    let mut rays = 0;
    for (tile, stats) in &results {
        film.merge_tile(tile);
        rays += stats.rays;
    }
    Ok(RenderReport {
        elapsed: start.elapsed(),
        samples: per_pixel * film.width() as u64 * film.height() as u64,
        rays,
        dropped_samples: film.dropped_samples() - dropped_before,
    })
}

/// Every requested sample of every pixel of one tile.
fn render_tile(
    scene: &Scene,
    integrator: &Integrator,
    request: &RenderRequest,
    tile: &mut FilmTile,
) -> TraceStats {
    let mut stats = TraceStats::default();
    let width = scene.camera.width() as u64;
    for (x, y) in tile.pixel_coords() {
        let pixel_index = y as u64 * width + x as u64;
        for s in request.samples.clone() {
            let mut sampler = Sampler::new(request.seed, pixel_index, s, request.spp);
            let jitter = sampler.pixel_jitter();
            let lens = if scene.camera.has_lens() {
                let [u, v, _, _] = sampler.next_4d();
                Vec2::new(u, v)
            } else {
                Vec2::ZERO
            };
            let ray = scene
                .camera
                .generate_ray(Vec2::new(x as f32, y as f32) + jitter, lens);
            let l = integrator.li(scene, &ray, &mut sampler, &mut stats);
            tile.add_sample(x, y, l);
        }
    }
    stats
}
