//! Renders a model file (.obj, .gltf, .glb; or a .toml scene, with the path tracer) directly, as `caustic render MODEL` does:
//! `cargo run --release --example render_model -- MODEL OUT.png [SPP] [SIZE]`. Prints the
//! importer's log lines, the load and BVH times and the memory per triangle.

use caustic_core::film::Film;
use caustic_core::formats::{load_model_scene, load_scene_file};
use caustic_core::image_io::{PngOptions, write_image};
use caustic_core::integrator::Integrator;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use std::path::PathBuf;
use std::time::Instant;

fn main() -> caustic_core::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(model), Some(out)) = (args.first(), args.get(1)) else {
        eprintln!("usage: render_model MODEL OUT.png [SPP] [SIZE]");
        std::process::exit(2);
    };
    let start = Instant::now();
    let path = PathBuf::from(model);
    let (mut desc, log) = if path.extension().is_some_and(|e| e == "toml") {
        let mut d = load_scene_file(&path)?;
        d.render.integrator = caustic_core::desc::IntegratorKind::Path;
        let w = std::mem::take(&mut d.warnings);
        (d, w)
    } else {
        load_model_scene(&path)?
    };
    let load = start.elapsed();
    for line in &log {
        eprintln!("{line}");
    }
    if let Some(spp) = args.get(2).and_then(|s| s.parse().ok()) {
        desc.render.spp = spp;
    }
    if let Some(size) = args.get(3).and_then(|s| s.parse::<u32>().ok()) {
        let aspect = desc.camera.height as f32 / desc.camera.width as f32;
        desc.camera.width = size;
        desc.camera.height = ((size as f32 * aspect).round() as u32).max(1);
    }
    let start = Instant::now();
    let scene = Scene::build(&desc);
    let build = start.elapsed();
    let s = scene.stats();
    let bytes = scene.memory_bytes();
    eprintln!(
        "{model}: {} triangles, load {:.3} s, BVH {:.3} s, {:.1} MB = {:.1} bytes/triangle",
        s.triangles,
        load.as_secs_f64(),
        build.as_secs_f64(),
        bytes as f64 / 1e6,
        bytes as f64 / s.triangles.max(1) as f64
    );
    let integrator = Integrator::new(&scene, desc.render.integrator)?;
    let spp = desc.render.spp;
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed: desc.render.seed,
        threads: None,
    };
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let report = render(&scene, &integrator, &request, &mut film, &|_| {})?;
    let rgb = film.to_rgb_f32();
    write_image(
        &PathBuf::from(out),
        film.width(),
        film.height(),
        &rgb,
        &PngOptions::default(),
    )?;
    eprintln!(
        "rendered {}x{} at {spp} spp in {:.2} s -> {out}",
        film.width(),
        film.height(),
        report.elapsed.as_secs_f64()
    );
    Ok(())
}
