//! BVH build time and rays per second (one thread) on a generated 1.3M-triangle mesh and,
//! when `../shared/models` is present, on the Stanford bunny.
//!
//! `cargo bench --bench bvh`; the rays/s figure is criterion's throughput. `caustic bench`
//! measures the same things with the same ray sets, as a quick fixed suite.

use caustic::accel::{Accel, Shape};
use caustic::bench::{bounce_rays, mesh_shapes, primary_rays};
use caustic::scene::generate::bumpy_sphere;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;

const RAYS: usize = 100_000;

fn bench_shapes(c: &mut Criterion, name: &str, shapes: Vec<Shape>) {
    let mut group = c.benchmark_group(format!("bvh/{name}"));
    group.sample_size(10);
    group.bench_function("build", |b| {
        b.iter_batched(
            || shapes.clone(),
            |s| black_box(Accel::build(&s)),
            BatchSize::LargeInput,
        )
    });
    let accel = Accel::build(&shapes);
    let primary = primary_rays(&accel, RAYS);
    let bounce = bounce_rays(&accel, &primary);
    group.throughput(Throughput::Elements(primary.len() as u64));
    group.bench_function("primary closest hit", |b| {
        b.iter(|| {
            primary
                .iter()
                .filter(|r| accel.closest_hit(r).is_some())
                .count()
        })
    });
    group.throughput(Throughput::Elements(bounce.len() as u64));
    group.bench_function("bounce closest hit", |b| {
        b.iter(|| {
            bounce
                .iter()
                .filter(|r| accel.closest_hit(r).is_some())
                .count()
        })
    });
    group.bench_function("bounce any hit", |b| {
        b.iter(|| bounce.iter().filter(|r| accel.occluded(r)).count())
    });
    group.finish();
}

fn bvh(c: &mut Criterion) {
    // 20 * 4^8 = 1.31 M triangles.
    bench_shapes(c, "bumpy-sphere-1.3M", mesh_shapes(&bumpy_sphere(8)));
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/models/stanford-bunny/stanford-bunny.obj");
    if bunny.exists() {
        match caustic::scene::obj::load_obj(&bunny, false) {
            Ok(data) => {
                let shapes = data
                    .meshes
                    .iter()
                    .flat_map(|m| mesh_shapes(&m.mesh))
                    .collect();
                bench_shapes(c, "stanford-bunny", shapes);
            }
            Err(e) => eprintln!("bunny not loaded: {e}"),
        }
    }
}

criterion_group!(benches, bvh);
criterion_main!(benches);
