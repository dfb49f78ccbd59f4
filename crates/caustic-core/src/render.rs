//! Rendering: passes of samples over tiles.
//!
//! The image is cut into tiles that rayon's threads take in any order; every pixel belongs
//! to one tile and its samples are summed in sample order, so a pass gives the same bits on
//! any number of threads. A render is a fixed sequence of passes ([`pass_schedule`]),
//! which depends only on the sample count and the image size, never on time: a render
//! stopped after any pass and resumed, or split into parts by tiles and merged, equals the
//! uninterrupted render bit for bit.

use crate::film::features::FeatureTile;
use crate::film::{Film, FilmTile};
use crate::integrator::{Integrator, TraceStats};
use crate::world::Scene;
use crate::{Error, Result};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

pub mod features;

/// Edge length of a render tile in pixels.
pub const TILE_SIZE: u32 = 16;

/// Pixel samples per pass are capped near this many per image, so that a pass stays short
/// (an interrupt or a time limit loses at most one pass).
const SAMPLES_PER_PASS: u64 = 1 << 21;

/// A deterministic share of a render's tiles: tile `t` belongs to part `t % count`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Part {
    /// This part, 0-based.
    pub index: u32,
    /// Number of parts, >= 1.
    pub count: u32,
}

impl Part {
    /// The whole render.
    pub const WHOLE: Part = Part { index: 0, count: 1 };

    /// True if tile number `tile` belongs to this part.
    #[inline]
    pub fn owns(&self, tile: usize) -> bool {
        tile % self.count as usize == self.index as usize
    }
}

/// The passes of a render of `spp` samples per pixel over `pixels` pixels: 1, 1, 2, 4, ...
/// samples, doubling up to a size that keeps a pass near 2^21 samples.
pub fn pass_schedule(spp: u32, pixels: u64) -> PassSchedule {
    let cap = (SAMPLES_PER_PASS / pixels.max(1)).clamp(1, 256) as u32;
    pass_schedule_capped(spp, cap)
}

/// [`pass_schedule`] with passes of at most `cap` samples (rounded down to a power of two;
/// at least 1).
pub fn pass_schedule_capped(spp: u32, cap: u32) -> PassSchedule {
    let cap = cap.max(1);
    PassSchedule {
        spp,
        start: 0,
        size: 1,
        count: 0,
        cap: 1 << (31 - cap.leading_zeros()), // a power of two
    }
}

/// The iterator of [`pass_schedule`].
#[derive(Debug, Clone)]
pub struct PassSchedule {
    spp: u32,
    start: u32,
    size: u32,
    count: u32,
    cap: u32,
}

impl Iterator for PassSchedule {
    type Item = Range<u32>;

    fn next(&mut self) -> Option<Range<u32>> {
        if self.start >= self.spp {
            return None;
        }
        let end = self.start.saturating_add(self.size).min(self.spp);
        let pass = self.start..end;
        self.start = end;
        self.count += 1;
        if self.count > 1 {
            self.size = (self.size * 2).min(self.cap);
        }
        Some(pass)
    }
}

/// What to render.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderRequest {
    /// Samples per pixel of the whole render (the stratification is over all of them).
    pub spp: u32,
    /// Which of those samples to take now; `0..spp` for all. Passes are the schedule's
    /// passes clipped to this range.
    pub samples: Range<u32>,
    /// Seed of every random number.
    pub seed: u64,
    /// Worker threads; `None` uses rayon's global pool.
    pub threads: Option<usize>,
}

/// What a render did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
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

impl RenderReport {
    /// Adds the counts and time of another render's report.
    pub fn add(&mut self, other: &RenderReport) {
        self.elapsed += other.elapsed;
        self.samples += other.samples;
        self.rays += other.rays;
        self.dropped_samples += other.dropped_samples;
    }
}

/// Renders every pass of `request` into `film` (a convenience for tests and the library).
/// `progress` is called with the number of pixel samples finished so far.
pub fn render(
    scene: &Scene,
    integrator: &Integrator,
    request: &RenderRequest,
    film: &mut Film,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<RenderReport> {
    let pool = thread_pool(request.threads)?;
    let pixels = film.width() as u64 * film.height() as u64;
    let mut report = RenderReport::default();
    let never = AtomicBool::new(false);
    for pass in integrator.passes(request.spp, pixels) {
        let samples = pass.start.max(request.samples.start)..pass.end.min(request.samples.end);
        if samples.is_empty() {
            continue;
        }
        let done_before = report.samples;
        let pass_progress = |n: u64| progress(done_before + n);
        let job = PassJob {
            spp: request.spp,
            seed: request.seed,
            samples,
            part: Part::WHOLE,
        };
        let outcome = render_pass(&pool, scene, integrator, &job, film, &never, &pass_progress)?;
        report.add(&outcome.expect("a pass that is never stopped completes"));
    }
    Ok(report)
}

/// A pool with `threads` workers, or rayon's global pool's size when `None`.
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| Error::Internal(format!("cannot start worker threads: {e}")))
}

/// One pass: a range of every pixel's samples, over the tiles of one part.
#[derive(Debug, Clone, PartialEq)]
pub struct PassJob {
    /// Samples per pixel of the whole render.
    pub spp: u32,
    /// Seed.
    pub seed: u64,
    /// The samples of this pass.
    pub samples: Range<u32>,
    /// The tiles to render.
    pub part: Part,
}

/// The [`TILE_SIZE`] tiles of `film` that `part` renders, in the film's order.
pub fn part_tiles(film: &Film, part: &Part) -> Vec<FilmTile> {
    film.tiles(TILE_SIZE)
        .into_iter()
        .enumerate()
        .filter(|(i, _)| part.owns(*i))
        .map(|(_, t)| t)
        .collect()
}

/// Runs the whole-image passes `job.samples` of a pass-based integrator (SPPM, BDPT/VCM)
/// into `film`, one after another, each by `pass(pass, film)`: the pixels it finished and
/// its rays, or `None` when it was stopped. Several passes commit together (they work on a
/// copy), so a stop leaves `film` as it was and gives `Ok(None)`. `progress` gets the
/// samples done so far.
pub(crate) fn run_passes(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    job: &PassJob,
    film: &mut Film,
    progress: &(dyn Fn(u64) + Sync),
    pass: impl Fn(u32, &mut Film) -> Option<(u64, u64)> + Sync,
) -> Result<Option<RenderReport>> {
    let start = Instant::now();
    if film.width() != scene.camera.width() || film.height() != scene.camera.height() {
        return Err(Error::Internal(
            "the film and the camera differ in size".into(),
        ));
    }
    let mut copy = (job.samples.len() > 1).then(|| film.clone());
    let target = copy.as_mut().unwrap_or(film);
    let dropped_before = target.dropped_samples();
    let mut report = RenderReport::default();
    for k in job.samples.clone() {
        let Some((samples, rays)) = pool.install(|| pass(k, target)) else {
            return Ok(None);
        };
        report.samples += samples;
        report.rays += rays;
        progress(report.samples);
    }
    report.dropped_samples = target.dropped_samples() - dropped_before;
    if let Some(copy) = copy {
        *film = copy;
    }
    report.elapsed = start.elapsed();
    Ok(Some(report))
}

/// Renders one pass into `film` (for SPPM, passes `job.samples` of
/// [`crate::integrator::sppm::Sppm::render_pass`]). When `stop` becomes true the pass is abandoned: `film` is
/// left as it was and `Ok(None)` is returned. `progress` gets the samples done in the pass.
///
/// A film that keeps feature buffers ([`Film::with_features`]) gets the first hits of the
/// pass's camera rays too ([`features`]), traced before the integrator's pass and merged
/// only once that pass is complete, so a stopped pass leaves the features as it leaves the
/// image.
pub fn render_pass(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    integrator: &Integrator,
    job: &PassJob,
    film: &mut Film,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Option<RenderReport>> {
    let feature_tiles = if film.has_features() {
        let Some(tiles) = render_features(pool, scene, job, film, stop) else {
            return Ok(None);
        };
        Some(tiles)
    } else {
        None
    };
    let outcome = match integrator {
        Integrator::Sppm(sppm) => sppm.render_pass(pool, scene, job, film, stop, progress)?,
        Integrator::Vcm(vcm) => vcm.render_pass(pool, scene, job, film, stop, progress)?,
        _ => render_tiles(pool, scene, integrator, job, film, stop, progress),
    };
    let Some(mut report) = outcome else {
        return Ok(None);
    };
    if let Some((tiles, rays)) = feature_tiles {
        for tile in &tiles {
            film.merge_feature_tile(tile);
        }
        report.rays += rays;
    }
    Ok(Some(report))
}

/// The feature tiles of `job` over the part's tiles of `film`, and the rays traced; `None`
/// when stopped.
fn render_features(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    job: &PassJob,
    film: &Film,
    stop: &AtomicBool,
) -> Option<(Vec<FeatureTile>, u64)> {
    let tiles = part_tiles(film, &job.part);
    let results: Vec<Option<(FeatureTile, u64)>> = pool.install(|| {
        tiles
            .into_par_iter()
            .map(|t| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                let mut tile = FeatureTile::new(t.x0(), t.y0(), t.width(), t.height());
                let rays = features::render_feature_tile(
                    scene,
                    job.seed,
                    job.spp,
                    job.samples.clone(),
                    &mut tile,
                    t.pixel_coords(),
                );
                Some((tile, rays))
            })
            .collect()
    });
    if stop.load(Ordering::Relaxed) {
        return None;
    }
    let results: Option<Vec<_>> = results.into_iter().collect();
    let results = results?;
    let rays = results.iter().map(|r| r.1).sum();
    Some((results.into_iter().map(|r| r.0).collect(), rays))
}

/// A pass of a per-ray integrator: tiles on rayon, merged in the film's order.
fn render_tiles(
    pool: &rayon::ThreadPool,
    scene: &Scene,
    integrator: &Integrator,
    job: &PassJob,
    film: &mut Film,
    stop: &AtomicBool,
    progress: &(dyn Fn(u64) + Sync),
) -> Option<RenderReport> {
    let start = Instant::now();
    let dropped_before = film.dropped_samples();
    let tiles = part_tiles(film, &job.part);
    let done = AtomicU64::new(0);
    let per_pixel = job.samples.len() as u64;
    let results: Vec<Option<(FilmTile, TraceStats)>> = pool.install(|| {
        tiles
            .into_par_iter()
            .map(|mut tile| {
                if stop.load(Ordering::Relaxed) {
                    return None;
                }
                let stats = render_tile(scene, integrator, job, &mut tile);
                let n = (tile.width() * tile.height()) as u64 * per_pixel;
                progress(done.fetch_add(n, Ordering::Relaxed) + n);
                Some((tile, stats))
            })
            .collect()
    });
    if stop.load(Ordering::Relaxed) || results.iter().any(Option::is_none) {
        return None;
    }
    let mut rays = 0;
    let mut samples = 0;
    for (tile, stats) in results.iter().flatten() {
        film.merge_tile(tile);
        rays += stats.rays;
        samples += (tile.width() * tile.height()) as u64 * per_pixel;
    }
    Some(RenderReport {
        elapsed: start.elapsed(),
        samples,
        rays,
        dropped_samples: film.dropped_samples() - dropped_before,
    })
}

/// Every sample of the pass for every pixel of one tile.
fn render_tile(
    scene: &Scene,
    integrator: &Integrator,
    job: &PassJob,
    tile: &mut FilmTile,
) -> TraceStats {
    let mut stats = TraceStats::default();
    for (x, y) in tile.pixel_coords() {
        for s in job.samples.clone() {
            let (ray, mut sampler) = features::camera_ray(scene, job.seed, job.spp, x, y, s);
            let l = integrator.li(scene, &ray, &mut sampler, &mut stats);
            tile.add_sample(x, y, l);
        }
    }
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_cover_every_sample_once_in_order() {
        for (spp, pixels) in [
            (1, 1),
            (7, 100),
            (1000, 65536),
            (4096, 1 << 24),
            (3, 1 << 30),
        ] {
            let passes: Vec<_> = pass_schedule(spp, pixels).collect();
            assert_eq!(passes[0].start, 0);
            assert_eq!(passes.last().unwrap().end, spp);
            for w in passes.windows(2) {
                assert_eq!(w[0].end, w[1].start);
                assert!(!w[0].is_empty());
            }
            let largest = passes.iter().map(|p| p.len() as u64).max().unwrap();
            assert!(largest == 1 || largest * pixels <= 2 * SAMPLES_PER_PASS);
        }
    }

    #[test]
    fn parts_share_tiles_without_overlap() {
        for count in 1..6 {
            for tile in 0..50 {
                let owners = (0..count)
                    .filter(|&i| Part { index: i, count }.owns(tile))
                    .count();
                assert_eq!(owners, 1);
            }
        }
    }
}
