//! Equal-error time in the caustic under the glass sphere of cornell-spheres: path tracing
//! against photon mapping, both measured against a long path-traced reference of the same
//! pixels. `cargo run --release --example caustic_region -- [REFERENCE_SPP [SCENE.toml]]`
//! (a cornell-spheres variant: the region is fixed).
//!
//! Only the pixels of the region are rendered (x 160..216, y 226..252 of 256 x 256), on all
//! cores, so the reference can be long. The photon mapper's time includes its photon pass.

use caustic::Color;
use caustic::geometry::Ray;
use caustic::integrator::{Integrator, TraceStats};
use caustic::sampling::Sampler;
use caustic::scene::{IntegratorKind, Scene, load_scene_file};
use glam::Vec2;
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

const X: std::ops::Range<u32> = 160..216;
const Y: std::ops::Range<u32> = 226..252;

fn render(scene: &Scene, integrator: &Integrator, spp: u32, seed: u64) -> Vec<Color> {
    let width = scene.camera.width() as u64;
    let pixels: Vec<(u32, u32)> = Y.flat_map(|y| X.map(move |x| (x, y))).collect();
    pixels
        .par_iter()
        .map(|&(x, y)| {
            let mut sum = Color::ZERO;
            let mut stats = TraceStats::default();
            for s in 0..spp {
                let mut sampler = Sampler::new(seed, y as u64 * width + x as u64, s, spp);
                let jitter = sampler.pixel_jitter();
                let ray: Ray = scene
                    .camera
                    .generate_ray(Vec2::new(x as f32, y as f32) + jitter, Vec2::ZERO);
                let l = integrator.li(scene, &ray, &mut sampler, &mut stats);
                if l.is_finite() {
                    sum += l;
                }
            }
            sum / spp as f32
        })
        .collect()
}

fn rmse(a: &[Color], b: &[Color]) -> f64 {
    let sum: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| ((*x - *y) * (*x - *y)).element_sum() as f64 / 3.0)
        .sum();
    (sum / a.len() as f64).sqrt()
}

fn main() {
    let reference_spp: u32 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(16384);
    let path = std::env::args().nth(2).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cornell-spheres.toml"),
        Into::into,
    );
    let desc = load_scene_file(&path).expect("scenes/cornell-spheres.toml");
    let scene = Scene::build(&desc);
    let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let start = Instant::now();
    let reference = render(&scene, &pt, reference_spp, 1234);
    let mean = reference.iter().copied().sum::<Color>() / reference.len() as f32;
    println!(
        "reference: path tracing, {reference_spp} spp, {:.1} s, mean {mean}",
        start.elapsed().as_secs_f64()
    );
    for spp in [16u32, 64, 256, 1024, 4096] {
        let start = Instant::now();
        let image = render(&scene, &pt, spp, 7);
        let t = start.elapsed().as_secs_f64();
        println!(
            "path   {spp:5} spp: {t:7.3} s, RMSE {:.4}",
            rmse(&image, &reference)
        );
    }
    for (spp, gather) in [(4u32, 8u32), (16, 8), (64, 8), (256, 8)] {
        let mut d = desc.clone();
        d.render.photon.gather_rays = gather;
        let scene = Scene::build(&d);
        let start = Instant::now();
        let pm = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
        let pass = start.elapsed().as_secs_f64();
        let image = render(&scene, &pm, spp, 7);
        let t = start.elapsed().as_secs_f64();
        println!(
            "photon {spp:5} spp, {gather} gather rays: {t:7.3} s ({pass:.3} s of it the photon \
             pass, for the whole image), RMSE {:.4}",
            rmse(&image, &reference)
        );
    }
}
