//! Renders of a scene description, and their means per image region with standard errors
//! over independent seeds: the statistics the integrator-agreement tests compare.

use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;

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
