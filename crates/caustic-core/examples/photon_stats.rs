//! Builds the photon maps of a scene file and prints their sizes and timings; with a second
//! argument, also draws the stored photons there (docs/report.md, figure 15):
//! `cargo run --release --example photon_stats -- scenes/cornell-spheres.toml [photons.png]`.

use caustic_core::formats::load_scene_file;
use caustic_core::image_io::{PngOptions, write_image};
use caustic_core::integrator::photon::{PhotonMaps, draw_photons};
use caustic_core::world::Scene;
use std::time::Instant;

fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or("scenes/cornell-spheres.toml".into());
    let desc = match load_scene_file(path.as_ref()) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("{e}");
            std::process::exit(2);
        }
    };
    let scene = Scene::build(&desc);
    let start = Instant::now();
    let maps = PhotonMaps::build(&scene, &desc.render.photon, desc.render.seed);
    let s = &maps.stats;
    println!("{path}: photon pass {:.3} s", start.elapsed().as_secs_f64());
    println!(
        "  emitted: {} global, {} caustic ({:.1} % of the light's power aimed at specular objects)",
        s.global_emitted,
        s.caustic_emitted,
        100.0 * s.caustic_fraction
    );
    println!(
        "  stored: {} global, {} caustic, {} direct + shadow, {} irradiance points",
        maps.global.len(),
        maps.caustic.len(),
        maps.visibility.len(),
        maps.irradiance.len()
    );
    println!(
        "  times: emit {:.3} s ({:.2} M photons/s), kd-trees {:.3} s, irradiance {:.3} s",
        s.emit_time.as_secs_f64(),
        (s.global_emitted + s.caustic_emitted) as f64 / s.emit_time.as_secs_f64() / 1e6,
        s.build_time.as_secs_f64(),
        s.irradiance_time.as_secs_f64()
    );
    println!(
        "  memory: {:.1} MB ({} bytes per photon), radii: global {:.4}, caustic {:.4}",
        maps.memory_bytes() as f64 / 1e6,
        std::mem::size_of::<caustic_core::integrator::photon::store::Photon>(),
        maps.global_radius,
        maps.caustic_radius
    );
    if let Some(out) = std::env::args().nth(2) {
        let (w, h) = (scene.camera.width(), scene.camera.height());
        let (image, _) = draw_photons(&scene, &maps, w, h, usize::MAX);
        if let Err(e) = write_image(out.as_ref(), w, h, &image, &PngOptions::default()) {
            eprintln!("{e}");
            std::process::exit(1);
        }
        println!("  drew the photons to {out}");
    }
}
