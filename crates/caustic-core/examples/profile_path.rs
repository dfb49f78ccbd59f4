//! Renders the built-in-like Cornell scenes with the path tracer for profiling:
//! `cargo run --release --example profile_path -- [spheres|diffuse] [spp] [threads]`.

use caustic_core::desc::IntegratorKind;
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let spheres = args.get(1).is_none_or(|a| a == "spheres");
    let spp: u32 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(64);
    let threads: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(1);
    let res: u32 = std::env::var("RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let mut desc = common::cornell(spheres, res, res);
    desc.render.integrator = IntegratorKind::Path;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(res, res);
    let seed: u64 = std::env::var("SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let req = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: Some(threads),
    };
    let out = args.get(4).cloned();
    let rep = render(&scene, &integrator, &req, &mut film, &|_| {}).unwrap();
    let secs = rep.elapsed.as_secs_f64();
    println!(
        "{:.3} s, {:.3} M samples/s, {:.2} M rays/s, {:.2} rays/sample, mean {}",
        secs,
        rep.samples as f64 / secs / 1e6,
        rep.rays as f64 / secs / 1e6,
        rep.rays as f64 / rep.samples as f64,
        film.mean_color()
    );
    if let Some(out) = out {
        caustic_core::image_io::write_image(
            std::path::Path::new(&out),
            res,
            res,
            &film.to_rgb_f32(),
            &Default::default(),
        )
        .unwrap();
    }
}
