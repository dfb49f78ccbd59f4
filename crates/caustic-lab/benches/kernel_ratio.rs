//! caustic's BVH against Embree 3 on the same rays, one thread, as ratios of rays per
//! second measured in alternation: each round times caustic and then Embree on the same
//! ray set, so that a machine whose speed drifts (other work, frequency changes) slows
//! both alike; the median of the rounds' ratios is printed.
//!
//! `cargo bench -p caustic-lab --bench kernel_ratio --features embree` (needs Debian's
//! libembree-dev). Meshes: the generated 1.3M-triangle bumpy sphere and, when
//! `../shared/models` is present, the Stanford bunny.

use caustic_core::accel::{Accel, Shape};
use caustic_core::desc::generate::bumpy_sphere;
use caustic_core::geometry::Ray;
use caustic_lab::bench::{bounce_rays, mesh_shapes, primary_rays};
use caustic_lab::embree::EmbreeScene;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

const RAYS: usize = 100_000;
const ROUNDS: usize = 15;

/// Seconds to run `hit` over every ray.
fn time(rays: &[Ray], hit: impl Fn(&Ray) -> bool) -> f64 {
    let start = Instant::now();
    black_box(rays.iter().filter(|r| hit(r)).count());
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn compare(name: &str, shapes: &[Shape]) {
    let start = Instant::now();
    let accel = Accel::build(shapes);
    let build = start.elapsed().as_secs_f64();
    let start = Instant::now();
    let embree = EmbreeScene::new(shapes).expect("Embree builds the mesh");
    let embree_build = start.elapsed().as_secs_f64();
    let primary = primary_rays(&accel, RAYS);
    let bounce = bounce_rays(&accel, &primary);
    println!(
        "{name}: {} triangles, build caustic {build:.3} s, Embree {embree_build:.3} s",
        shapes.len()
    );
    type Query<'a> = (&'a str, &'a [Ray], bool);
    let queries: [Query; 3] = [
        ("primary closest", &primary, false),
        ("bounce closest", &bounce, false),
        ("bounce any", &bounce, true),
    ];
    for (label, rays, any) in queries {
        let mut ratios = Vec::new();
        let mut ours = Vec::new();
        let mut theirs = Vec::new();
        for _ in 0..ROUNDS {
            let a = if any {
                time(rays, |r| accel.occluded(r))
            } else {
                time(rays, |r| accel.closest_hit(r).is_some())
            };
            let b = if any {
                time(rays, |r| embree.occluded(r))
            } else {
                time(rays, |r| embree.closest_hit(r).is_some())
            };
            ratios.push(b / a);
            ours.push(rays.len() as f64 / a / 1e6);
            theirs.push(rays.len() as f64 / b / 1e6);
        }
        println!(
            "  {label:16} caustic {:.2} M rays/s, Embree {:.2} M rays/s, ratio {:.3} (median of {ROUNDS})",
            median(ours),
            median(theirs),
            median(ratios)
        );
    }
}

fn main() {
    // `cargo bench` passes `--bench`; nothing to parse.
    compare("bumpy-sphere-1.3M", &mesh_shapes(&bumpy_sphere(8)));
    let bunny = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("../shared/models/stanford-bunny/stanford-bunny.obj");
    if let Ok(data) = caustic_core::formats::obj::load_obj(&bunny, false) {
        let shapes: Vec<Shape> = data
            .meshes
            .iter()
            .flat_map(|m| mesh_shapes(&m.mesh))
            .collect();
        compare("stanford-bunny", &shapes);
    }
}
