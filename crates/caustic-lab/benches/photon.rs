//! Photon maps: the hand-written kd-tree against kiddo 6 on the same points (build time for
//! 1M photons, k = 50 nearest queries within a radius, on one thread), and the emission
//! pass (photons traced per second) on cornell-spheres.
//!
//! `cargo bench --bench photon`. The points are real photons of cornell-spheres (global,
//! caustic, direct and shadow photons, 1M of them); the queries are points of the photon
//! map itself, jittered along the surface, as the renderer's queries are.

use caustic_core::formats::load_scene_file;
use caustic_core::integrator::photon::kdtree::{KdPoint, KdTree, KnnHeap};
use caustic_core::integrator::photon::store::Photon;
use caustic_core::integrator::photon::{PROJECTION_AREA_CELLS, PROJECTION_DIR_CELLS, emit};
use caustic_core::world::Scene;
use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::hint::black_box;
use std::num::NonZero;
use std::path::Path;

const POINTS: usize = 1_000_000;
const QUERIES: usize = 20_000;
const K: usize = 50;
const RADIUS: f32 = 0.1;

fn scene() -> (Scene, caustic_core::desc::SceneDesc) {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("scenes/cornell-spheres.toml");
    let desc = load_scene_file(&path).expect("scenes/cornell-spheres.toml");
    (Scene::build(&desc), desc)
}

/// 1M photons of cornell-spheres and query points near them.
fn photons() -> (Vec<Photon>, Vec<[f32; 3]>) {
    let (scene, _) = scene();
    let (points, queries) = caustic_lab::bench::photon_workload(&scene, POINTS, QUERIES);
    assert!(points.len() >= POINTS, "only {} photons", points.len());
    (points, queries)
}

fn one_thread<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(f)
}

fn bench_trees(c: &mut Criterion) {
    let (points, queries) = photons();
    let positions: Vec<[f32; 3]> = points.iter().map(|p| p.position()).collect();
    eprintln!(
        "photon: {} bytes per photon; {} points, {} queries, k = {K}, radius {RADIUS}",
        std::mem::size_of::<Photon>(),
        points.len(),
        queries.len()
    );

    let mut group = c.benchmark_group("photon/kd-tree build 1M");
    group.sample_size(10);
    group.bench_function("caustic kdtree (1 thread)", |b| {
        b.iter_batched(
            || points.clone(),
            |p| one_thread(|| black_box(KdTree::build(p))),
            BatchSize::LargeInput,
        )
    });
    group.bench_function("kiddo 6 ImmutableKdTree (1 thread)", |b| {
        b.iter(|| black_box(ImmutableKdTree::<f32, 3>::new_from_slice(&positions).unwrap()))
    });
    group.finish();

    let ours = one_thread(|| KdTree::build(points.clone()));
    let theirs = ImmutableKdTree::<f32, 3>::new_from_slice(&positions).unwrap();
    // Both find the same neighbours.
    let mut heap = KnnHeap::new(K);
    for q in queries.iter().take(200) {
        ours.knn(*q, RADIUS * RADIUS, &mut heap, |_, d2| Some(d2));
        let mut a: Vec<f32> = heap.entries().iter().map(|e| e.0).collect();
        a.sort_by(f32::total_cmp);
        let mut b: Vec<f32> = theirs
            .query(q)
            .nearest_n::<SquaredEuclidean<f32>>(NonZero::new(K).unwrap())
            .within(RADIUS * RADIUS)
            .exclusive_boundaries()
            .execute()
            .iter()
            .map(|r| r.distance)
            .collect();
        b.sort_by(f32::total_cmp);
        assert_eq!(a, b, "the trees disagree at {q:?}");
    }

    let mut group = c.benchmark_group("photon/k-nearest k=50");
    group.sample_size(10);
    group.throughput(Throughput::Elements(queries.len() as u64));
    group.bench_function("caustic kdtree", |b| {
        let mut heap = KnnHeap::new(K);
        b.iter(|| {
            let mut found = 0;
            for q in &queries {
                ours.knn(*q, RADIUS * RADIUS, &mut heap, |_, d2| Some(d2));
                found += heap.len();
            }
            black_box(found)
        })
    });
    group.bench_function("kiddo 6 nearest_n within, unsorted", |b| {
        b.iter(|| {
            let mut found = 0;
            for q in &queries {
                let r = theirs
                    .query(q)
                    .nearest_n::<SquaredEuclidean<f32>>(NonZero::new(K).unwrap())
                    .within(RADIUS * RADIUS)
                    .unsorted()
                    .execute();
                found += r.len();
            }
            black_box(found)
        })
    });
    group.bench_function("caustic kdtree, nearest one", |b| {
        b.iter(|| {
            let mut found = 0;
            for q in &queries {
                found += ours
                    .nearest(*q, RADIUS * RADIUS, |_, d2| Some(d2))
                    .is_some() as usize;
            }
            black_box(found)
        })
    });
    group.bench_function("kiddo 6 nearest_one", |b| {
        b.iter(|| {
            let mut found = 0.0;
            for q in &queries {
                found += theirs
                    .query(q)
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute()
                    .distance;
            }
            black_box(found)
        })
    });
    group.finish();
}

fn bench_emission(c: &mut Criterion) {
    let (scene, _) = scene();
    let mut group = c.benchmark_group("photon/emission cornell-spheres");
    group.sample_size(10);
    let n = 100_000u64;
    group.throughput(Throughput::Elements(2 * n));
    group.bench_function("100k global + 100k caustic photons (1 thread)", |b| {
        let (a, d) = (PROJECTION_AREA_CELLS, PROJECTION_DIR_CELLS);
        b.iter(|| one_thread(|| black_box(emit::emit(&scene, 1, n, n, a, d, false))))
    });
    group.finish();
}

criterion_group!(benches, bench_trees, bench_emission);
criterion_main!(benches);
