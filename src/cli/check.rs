//! `caustic check`: validate a scene and print what it holds.

use caustic::Result;
use caustic::scene::{Scene, load_scene_file};
use std::path::Path;
use std::time::Instant;

/// Loads, validates and builds the scene, then prints a summary on stdout.
pub fn run(path: &Path) -> Result<()> {
    let start = Instant::now();
    let desc = load_scene_file(path)?;
    let load = start.elapsed();
    let start = Instant::now();
    let scene = Scene::build(&desc);
    let build = start.elapsed();
    let s = scene.stats();
    let c = &desc.camera;
    println!("{}: ok", path.display());
    println!(
        "  camera     eye {:?} look_at {:?} fov {} deg, {}x{}{}",
        c.eye.to_array(),
        c.look_at.to_array(),
        c.fov_x_degrees,
        c.width,
        c.height,
        if c.aperture_radius > 0.0 {
            format!(", lens radius {}", c.aperture_radius)
        } else {
            String::new()
        }
    );
    println!(
        "  render     {} at {} spp, seed {}",
        desc.render.integrator.name(),
        desc.render.spp,
        desc.render.seed
    );
    println!("  objects    {}", s.objects);
    println!("  triangles  {}", s.triangles);
    println!("  spheres    {}", s.spheres);
    println!(
        "  lights     {} emissive primitives, {} point lights",
        s.area_lights, s.point_lights
    );
    let names: Vec<&str> = desc.materials.iter().map(|m| m.name.as_str()).collect();
    println!("  materials  {} ({})", s.materials, names.join(", "));
    if s.bounds.is_empty() {
        println!("  bounds     empty");
    } else {
        println!(
            "  bounds     {:?} to {:?}",
            s.bounds.min.to_array(),
            s.bounds.max.to_array()
        );
    }
    println!(
        "  time       load {:.3} s, BVH build {:.3} s",
        load.as_secs_f64(),
        build.as_secs_f64()
    );
    Ok(())
}
