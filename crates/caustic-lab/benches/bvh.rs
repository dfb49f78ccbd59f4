//! BVH build time and rays per second (one thread) on a generated 1.3M-triangle mesh and,
//! when `../shared/models` is present, on the Stanford bunny; and, for small scenes (a
//! closed room of 12 triangles with spheres in it, 14 to 64 primitives), the flat layout
//! against the BVH (`cargo bench --bench bvh -- small`), which sets `FLAT_MAX_PRIMS`.
//!
//! `cargo bench --bench bvh`; the rays/s figure is criterion's throughput. With
//! `--features embree` (and Debian's libembree-dev installed), Embree 3 traces the same
//! rays after a check that it finds the same hits. `caustic bench`
//! measures the same things with the same ray sets, as a quick fixed suite.

use caustic_core::accel::{Accel, Layout, Shape};
use caustic_core::desc::generate::{bumpy_sphere, unit_cube};
use caustic_core::geometry::{Ray, Sphere};
use caustic_core::sampling::Sampler;
use caustic_lab::bench::{bounce_rays, mesh_shapes, primary_rays};
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3A;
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
    let closest = |r: &Ray| accel.closest_hit(r).is_some();
    let any = |r: &Ray| accel.occluded(r);
    ray_benches(&mut group, "", [&primary, &bounce], closest, any);
    #[cfg(feature = "embree")]
    embree_yardstick(&mut group, &shapes, &accel, &primary, &bounce);
    group.finish();
}

/// The same rays through Embree 3, after checking that it finds the same hits.
#[cfg(feature = "embree")]
fn embree_yardstick(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    shapes: &[Shape],
    accel: &Accel,
    primary: &[Ray],
    bounce: &[Ray],
) {
    use caustic_lab::embree::EmbreeScene;
    let Some(embree) = EmbreeScene::new(shapes) else {
        eprintln!("Embree could not build the scene (a sphere among the shapes, or an error)");
        return;
    };
    // The two must agree: the same triangle, or the same distance to 1e-4 (a shared edge).
    for (name, rays) in [("primary", primary), ("bounce", bounce)] {
        let differ = rays
            .iter()
            .filter(|r| match (accel.closest_hit(r), embree.closest_hit(r)) {
                (None, None) => false,
                (Some(a), Some((t, prim))) => {
                    a.prim != prim && (a.t - t).abs() > 1e-4 * a.t.max(1.0)
                }
                _ => true,
            })
            .count();
        eprintln!(
            "embree vs caustic, {name} rays: {differ} of {} differ",
            rays.len()
        );
    }
    let closest = |r: &Ray| embree.closest_hit(r).is_some();
    let any = |r: &Ray| embree.occluded(r);
    ray_benches(group, "embree ", [primary, bounce], closest, any);
}

/// Rays per second of closest hits on the primary and bounce rays and of any hits on the
/// bounce rays, each bench named with `prefix`.
fn ray_benches(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    prefix: &str,
    [primary, bounce]: [&[Ray]; 2],
    closest: impl Fn(&Ray) -> bool,
    any: impl Fn(&Ray) -> bool,
) {
    bench_rays(
        group,
        &format!("{prefix}primary closest hit"),
        primary,
        &closest,
    );
    bench_rays(
        group,
        &format!("{prefix}bounce closest hit"),
        bounce,
        &closest,
    );
    bench_rays(group, &format!("{prefix}bounce any hit"), bounce, &any);
}

/// Rays per second of `hit` over `rays`.
fn bench_rays(
    group: &mut criterion::BenchmarkGroup<criterion::measurement::WallTime>,
    name: &str,
    rays: &[Ray],
    hit: impl Fn(&Ray) -> bool,
) {
    group.throughput(Throughput::Elements(rays.len() as u64));
    group.bench_function(name, |b| b.iter(|| rays.iter().filter(|r| hit(r)).count()));
}

fn bvh(c: &mut Criterion) {
    // 20 * 4^8 = 1.31 M triangles.
    bench_shapes(c, "bumpy-sphere-1.3M", mesh_shapes(&bumpy_sphere(8)));
    let bunny = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("../shared/models/stanford-bunny/stanford-bunny.obj");
    if bunny.exists() {
        match caustic_core::formats::obj::load_obj(&bunny, false) {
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

/// A closed unit room (six quads, 12 triangles) holding `count - 12` small spheres.
fn room(count: usize) -> Vec<Shape> {
    let mut shapes = mesh_shapes(&unit_cube());
    for i in shapes.len()..count {
        let mut s = Sampler::new(3, i as u64, 0, 1);
        let c = Vec3A::new(s.next_1d(), s.next_1d(), s.next_1d()) * 0.8 + Vec3A::splat(0.1);
        shapes.push(Shape::Sphere(Sphere {
            center: c,
            radius: 0.02 + 0.06 * s.next_1d(),
        }));
    }
    shapes
}

/// Rays from random points inside the room in uniformly random directions.
fn room_rays(count: usize) -> Vec<Ray> {
    (0..count)
        .map(|i| {
            let mut s = Sampler::new(4, i as u64, 0, 1);
            let o = Vec3A::new(s.next_1d(), s.next_1d(), s.next_1d()) * 0.98 + Vec3A::splat(0.01);
            let d = caustic_core::sampling::uniform_sphere(s.next_2d());
            Ray::new(o, d)
        })
        .collect()
}

fn small(c: &mut Criterion) {
    let rays = room_rays(RAYS);
    for count in [14, 32, 64] {
        let shapes = room(count);
        let mut group = c.benchmark_group(format!("small/{count}"));
        group.sample_size(10);
        group.throughput(Throughput::Elements(rays.len() as u64));
        for layout in [Layout::Flat, Layout::Bvh] {
            let accel = Accel::build_with(&shapes, layout);
            group.bench_function(format!("{layout:?} closest hit"), |b| {
                b.iter(|| {
                    rays.iter()
                        .filter(|r| accel.closest_hit(r).is_some())
                        .count()
                })
            });
            group.bench_function(format!("{layout:?} any hit"), |b| {
                b.iter(|| rays.iter().filter(|r| accel.occluded(r)).count())
            });
        }
        group.finish();
    }
}

criterion_group!(benches, small, bvh);
criterion_main!(benches);
