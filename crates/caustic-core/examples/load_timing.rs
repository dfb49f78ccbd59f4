//! Where the time to first pixel goes for a model file: reading it, parsing the OBJ,
//! the rest of `load_model_scene`, `Scene::build` and, within it, the BVH build alone.
//!
//! `cargo run --release -p caustic-core --example load_timing -- model.obj [runs]`
//! prints one line per run (seconds).

use std::path::PathBuf;
use std::time::Instant;

use caustic_core::accel::{Accel, Shape};
use caustic_core::desc::ShapeDesc;
use caustic_core::files::read_input_file;
use caustic_core::formats::load_model_scene;
use caustic_core::formats::obj::{ObjOptions, parse_obj_with};
use caustic_core::geometry::Triangle;
use caustic_core::world::Scene;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = PathBuf::from(args.next().ok_or("usage: load_timing model.obj [runs]")?);
    let runs: usize = args.next().map_or(Ok(1), |r| r.parse())?;
    let options = ObjOptions {
        materials: true,
        lenient: true,
    };
    println!("read parse load_model_scene scene_build bvh_alone");
    for _ in 0..runs {
        let t = Instant::now();
        let bytes = read_input_file(&path)?;
        let read = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let data = parse_obj_with(&bytes, &path, &options)?;
        let parse = t.elapsed().as_secs_f64();
        drop((data, bytes));

        let t = Instant::now();
        let (desc, _) = load_model_scene(&path)?;
        let load = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let scene = Scene::build(&desc);
        let build = t.elapsed().as_secs_f64();
        drop(scene);

        // The BVH alone, on the same triangles.
        let mut shapes = Vec::new();
        for o in &desc.objects {
            if let ShapeDesc::Mesh(m) = &o.shape {
                shapes.extend(m.indices.iter().map(|i| {
                    Shape::Triangle(Triangle {
                        p: i.map(|k| m.positions[k as usize].into()),
                    })
                }));
            }
        }
        let t = Instant::now();
        let accel = Accel::build(&shapes);
        let bvh = t.elapsed().as_secs_f64();
        drop(accel);
        println!("{read:.3} {parse:.3} {load:.3} {build:.3} {bvh:.3}");
    }
    Ok(())
}
