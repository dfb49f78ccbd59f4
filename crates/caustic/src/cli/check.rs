//! `caustic check`: validate a scene and print what it holds.

use caustic_core::Result;
use caustic_core::world::Scene;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

/// `writeln!` into a String (which cannot fail).
macro_rules! outln {
    ($out:expr, $($arg:tt)*) => {
        writeln!($out, $($arg)*).expect("writing to a String")
    };
}
use std::time::Instant;

/// Loads, validates and builds the scene, then prints a summary on stdout.
pub fn run(path: &Path) -> Result<()> {
    let mut out = String::new();
    let start = Instant::now();
    let desc = super::input::load(path, false)?;
    let load = start.elapsed();
    let start = Instant::now();
    let scene = Scene::build(&desc);
    let build = start.elapsed();
    let s = scene.stats();
    let c = &desc.camera;
    outln!(out, "{}: ok", path.display());
    outln!(
        out,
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
    outln!(
        out,
        "  render     {} at {} spp, seed {}",
        desc.render.integrator.name(),
        desc.render.spp,
        desc.render.seed
    );
    outln!(out, "  objects    {}", s.objects);
    let memory = scene.memory_bytes();
    outln!(
        out,
        "  triangles  {}{}",
        s.triangles,
        if s.triangles > 0 {
            format!(
                " ({:.1} MiB in memory, {:.0} bytes per triangle)",
                memory as f64 / (1u64 << 20) as f64,
                memory as f64 / s.triangles as f64
            )
        } else {
            String::new()
        }
    );
    let layout = scene.accel().bvh_layout();
    if layout.packets > 0 {
        outln!(
            out,
            "  bvh        {} nodes, {} packets ({:.2} triangles each)",
            layout.nodes,
            layout.packets,
            layout.packed_triangles as f64 / layout.packets as f64
        );
    }
    outln!(out, "  spheres    {}", s.spheres);
    outln!(
        out,
        "  lights     {} emissive primitives, {} point, {} spot, {} directional",
        s.area_lights,
        s.point_lights,
        s.spot_lights,
        s.directional_lights
    );
    if let Some(e) = &desc.environment {
        outln!(
            out,
            "  env map    {} x {} texels, scale {}",
            e.width,
            e.height,
            e.scale
        );
    }
    let names: Vec<&str> = desc.materials.iter().map(|m| m.name.as_str()).collect();
    outln!(out, "  materials  {} ({})", s.materials, names.join(", "));
    if !desc.media.is_empty() {
        let names: Vec<&str> = desc.media.iter().map(|m| m.name.as_str()).collect();
        let filled = match desc.medium {
            Some(i) => format!("; outside the objects: {}", desc.media[i as usize].name),
            None => String::new(),
        };
        outln!(
            out,
            "  media      {} ({}){filled}",
            names.len(),
            names.join(", ")
        );
    }
    if s.bounds.is_empty() {
        outln!(out, "  bounds     empty");
    } else {
        outln!(
            out,
            "  bounds     {:?} to {:?}",
            s.bounds.min.to_array(),
            s.bounds.max.to_array()
        );
    }
    outln!(
        out,
        "  time       load {:.3} s, BVH build {:.3} s",
        load.as_secs_f64(),
        build.as_secs_f64()
    );
    match std::io::stdout().write_all(out.as_bytes()) {
        // A reader that stopped early (`| head`) is not an error.
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(caustic_core::Error::Output {
            path: "<stdout>".into(),
            source: e,
        }),
        _ => Ok(()),
    }
}
