//! Renders of a scene description, and their means per image region with standard errors
//! over independent seeds: the statistics the integrator-agreement tests compare.

use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::render::{Part, PassJob, RenderRequest, render, render_pass, thread_pool};
use caustic_core::world::Scene;
use std::sync::atomic::AtomicBool;

/// A render of `desc` by `kind` at `spp` (passes for the progressive integrators) with
/// `seed`, the integrator adjusted by `tweak` first.
pub fn render_with(
    desc: &SceneDesc,
    kind: IntegratorKind,
    spp: u32,
    seed: u64,
    tweak: impl FnOnce(&mut Integrator),
) -> Film {
    let scene = Scene::build(desc);
    let mut integrator = Integrator::new(&scene, kind).unwrap();
    tweak(&mut integrator);
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: None,
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    film
}

/// Per region (a `regions` x `regions` grid) and channel, the mean over `seeds`
/// independent renders and the standard error of that mean.
pub fn region_stats(
    desc: &SceneDesc,
    kind: IntegratorKind,
    spp: u32,
    seeds: u64,
    regions: u32,
    tweak: impl Fn(&mut Integrator),
) -> Vec<[(f64, f64); 3]> {
    let (w, h) = (desc.camera.width, desc.camera.height);
    let per_seed: Vec<Vec<[f64; 3]>> = (0..seeds)
        .map(|seed| {
            let film = render_with(desc, kind, spp, 100 + seed, &tweak);
            let mut sums = vec![[0.0f64; 3]; (regions * regions) as usize];
            for y in 0..h {
                for x in 0..w {
                    let r = (y * regions / h * regions + x * regions / w) as usize;
                    let p = film.pixel_f64(x, y);
                    for c in 0..3 {
                        sums[r][c] += p[c] / f64::from(w * h / (regions * regions));
                    }
                }
            }
            sums
        })
        .collect();
    (0..(regions * regions) as usize)
        .map(|r| {
            [0, 1, 2].map(|c| {
                let n = seeds as f64;
                let mean = per_seed.iter().map(|s| s[r][c]).sum::<f64>() / n;
                let var = per_seed
                    .iter()
                    .map(|s| (s[r][c] - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1.0);
                (mean, (var / n).sqrt())
            })
        })
        .collect()
}

/// A render of `desc` by `kind` at `spp` with `seed`.
pub fn render_image(desc: &SceneDesc, kind: IntegratorKind, spp: u32, seed: u64) -> Film {
    render_with(desc, kind, spp, seed, |_| {})
}

/// Renders the samples (passes) `passes` of a render of `total` with `seed` into `film`,
/// for one part, on `threads`: what a resumed or split render does.
#[allow(clippy::too_many_arguments)]
pub fn passes_into(
    scene: &Scene,
    integrator: &Integrator,
    seed: u64,
    total: u32,
    passes: std::ops::Range<u32>,
    part: Part,
    threads: usize,
    film: &mut Film,
) {
    let pool = thread_pool(Some(threads)).unwrap();
    let never = AtomicBool::new(false);
    for pass in integrator.passes(total, 0) {
        let samples = pass.start.max(passes.start)..pass.end.min(passes.end);
        if samples.is_empty() {
            continue;
        }
        let job = PassJob {
            spp: total,
            seed,
            samples,
            part,
        };
        render_pass(&pool, scene, integrator, &job, film, &never, &|_| {})
            .unwrap()
            .unwrap();
    }
}

/// The film's raw sums, for bit-for-bit comparisons.
pub fn raw(film: &Film) -> Vec<u8> {
    let mut out = Vec::new();
    film.write_raw(&mut out).unwrap();
    out
}
