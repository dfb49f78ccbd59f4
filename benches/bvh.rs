//! BVH build time and rays per second (one thread) on generated meshes and, when
//! `../shared/models` is present, on the Stanford bunny.
//!
//! `cargo bench --bench bvh`; the rays/s figure is criterion's throughput.

use caustic::accel::{Accel, Shape};
use caustic::geometry::{Frame, Ray, Triangle};
use caustic::sampling::{Sampler, cosine_hemisphere};
use caustic::scene::MeshDesc;
use caustic::scene::generate::bumpy_sphere;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3A};
use std::hint::black_box;
use std::path::Path;

const RAYS: usize = 100_000;

fn triangles(mesh: &MeshDesc) -> Vec<Shape> {
    mesh.indices
        .iter()
        .map(|idx| {
            Shape::Triangle(Triangle {
                p: idx.map(|i| Vec3A::from(mesh.positions[i as usize])),
            })
        })
        .collect()
}

/// Rays from a camera outside the mesh's bounds towards random points of its box.
fn primary_rays(accel: &Accel) -> Vec<Ray> {
    let b = accel.bounds();
    let center = (b.min + b.max) * 0.5;
    let eye = center + Vec3A::new(0.3, 0.4, 1.0).normalize() * b.diagonal_length() * 1.2;
    (0..RAYS)
        .map(|i| {
            let mut s = Sampler::new(1, i as u64, 0, 1);
            let u = Vec3A::new(s.next_1d(), s.next_1d(), s.next_1d());
            let target = b.min + (b.max - b.min) * u;
            Ray::new(eye, (target - eye).normalize())
        })
        .collect()
}

/// Diffuse-bounce rays: from surface points the primary rays found, cosine-distributed.
fn bounce_rays(accel: &Accel, primary: &[Ray]) -> Vec<Ray> {
    primary
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let hit = accel.closest_hit(r)?;
            let Shape::Triangle(tri) = accel.shape(hit.prim) else {
                return None;
            };
            let (p, err) = tri.surface_point(hit.b);
            let mut n = tri.cross().normalize();
            if n.dot(r.dir) > 0.0 {
                n = -n;
            }
            let mut s = Sampler::new(2, i as u64, 0, 1);
            let d = Frame::from_normal(n)
                .to_world(cosine_hemisphere(Vec2::new(s.next_1d(), s.next_1d())));
            Some(caustic::geometry::spawn_ray(p, err, n, d))
        })
        .collect()
}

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
    let primary = primary_rays(&accel);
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
    bench_shapes(c, "bumpy-sphere-1.3M", triangles(&bumpy_sphere(8)));
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/models/stanford-bunny/stanford-bunny.obj");
    if bunny.exists() {
        match caustic::scene::obj::load_obj(&bunny, false) {
            Ok(data) => {
                let shapes = data
                    .meshes
                    .iter()
                    .flat_map(|m| triangles(&m.mesh))
                    .collect();
                bench_shapes(c, "stanford-bunny", shapes);
            }
            Err(e) => eprintln!("bunny not loaded: {e}"),
        }
    }
}

criterion_group!(benches, bvh);
criterion_main!(benches);
