//! `caustic bench`: a fixed suite whose figures can be compared from run to run — BVH
//! build time and rays per second on generated meshes; the photon mapper's photon tracing
//! rate, photon pass, and kd-tree build and k-nearest queries over 1M real photons; and
//! samples per second of each integrator on the canonical scenes. Every figure is the
//! median of several timed runs.

use caustic_core::accel::{Accel, Shape};
use caustic_core::desc::generate::bumpy_uv_sphere;
use caustic_core::desc::{IntegratorKind, MeshDesc, SceneDesc};
use caustic_core::film::Film;
use caustic_core::geometry::{Frame, Ray, spawn_ray};
use caustic_core::integrator::Integrator;
use caustic_core::integrator::photon::kdtree::{KdPoint, KdTree, KnnHeap};
use caustic_core::integrator::photon::store::Photon;
use caustic_core::integrator::photon::{
    PROJECTION_AREA_CELLS, PROJECTION_DIR_CELLS, PhotonMaps, emit,
};
use caustic_core::render::{RenderRequest, render, thread_pool};
use caustic_core::sampling::{Sampler, cosine_hemisphere, mix64};
use caustic_core::world::Scene;
use glam::{Vec2, Vec3A};
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// One measured figure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Figure {
    /// Stable name, e.g. `bvh/100k/primary`.
    pub name: String,
    /// Median value.
    pub value: f64,
    /// Unit, e.g. `Mrays/s`.
    pub unit: String,
    /// True if larger is better.
    pub higher_is_better: bool,
}

/// A whole run of the suite.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    /// Schema version of this JSON.
    pub schema: u32,
    /// caustic version.
    pub caustic_version: String,
    /// Worker threads used for the integrator figures.
    pub threads: usize,
    /// The figures.
    pub figures: Vec<Figure>,
}

/// Suite size: `Full` is the default (under two minutes on 2 cores), `Quick` for tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Size {
    /// The full suite.
    Full,
    /// A tiny version with the same figure names, for tests.
    Quick,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time_runs(runs: usize, mut f: impl FnMut()) -> Vec<f64> {
    (0..runs)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .collect()
}

/// Triangles of a mesh as BVH shapes.
pub fn mesh_shapes(mesh: &MeshDesc) -> Vec<Shape> {
    mesh.triangles().map(Shape::Triangle).collect()
}

/// Rays from outside the bounds towards random points in the bounding box.
pub fn primary_rays(accel: &Accel, count: usize) -> Vec<Ray> {
    let b = accel.bounds();
    let center = (b.min + b.max) * 0.5;
    let eye = center + Vec3A::new(0.3, 0.4, 1.0).normalize() * b.diagonal_length() * 1.2;
    (0..count)
        .map(|i| {
            let mut s = Sampler::new(1, i as u64, 0, 1);
            let u = Vec3A::new(s.next_1d(), s.next_1d(), s.next_1d());
            let target = b.min + (b.max - b.min) * u;
            Ray::new(eye, (target - eye).normalize())
        })
        .collect()
}

/// Diffuse-bounce rays: cosine-distributed from the surface points that `primary` hit.
pub fn bounce_rays(accel: &Accel, primary: &[Ray]) -> Vec<Ray> {
    primary
        .iter()
        .enumerate()
        .filter_map(|(i, r)| {
            let hit = accel.closest_hit(r)?;
            let Shape::Triangle(tri) = hit.shape else {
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
            Some(spawn_ray(p, err, n, d))
        })
        .collect()
}

fn bvh_figures(label: &str, triangles: u32, size: Size, out: &mut Vec<Figure>) {
    let shapes = mesh_shapes(&bumpy_uv_sphere(triangles));
    let (runs, rays) = match size {
        Size::Full => (5, 200_000),
        Size::Quick => (1, 500),
    };
    let builds = time_runs(runs, || {
        std::hint::black_box(Accel::build(&shapes));
    });
    out.push(Figure {
        name: format!("bvh/{label}/build"),
        value: median(builds) * 1e3,
        unit: "ms".into(),
        higher_is_better: false,
    });
    let accel = Accel::build(&shapes);
    let primary = primary_rays(&accel, rays);
    let bounce = bounce_rays(&accel, &primary);
    let mut rate = |name: &str, rays: &[Ray], any_hit: bool| {
        let times = time_runs(runs, || {
            let hits = if any_hit {
                rays.iter().filter(|r| accel.occluded(r)).count()
            } else {
                rays.iter()
                    .filter(|r| accel.closest_hit(r).is_some())
                    .count()
            };
            std::hint::black_box(hits);
        });
        out.push(Figure {
            name: format!("bvh/{label}/{name}"),
            value: rays.len() as f64 / median(times) / 1e6,
            unit: "Mrays/s (1 thread)".into(),
            higher_is_better: true,
        });
    };
    rate("primary", &primary, false);
    rate("bounce", &bounce, false);
    rate("shadow", &bounce, true);
}

/// Photon figures on cornell-spheres: tracing (global and caustic photons alike, one
/// thread), the whole photon pass with the scene's settings, and the kd-tree over 1M of its
/// stored photons (global, caustic and direct, shuffled): build, and k = 50 nearest within
/// 0.1 of points jittered off the photons (one thread).
fn photon_figures(size: Size, threads: usize, out: &mut Vec<Figure>) -> caustic_core::Result<()> {
    let desc = caustic_core::formats::builtin::cornell_spheres();
    let scene = Scene::build(&desc);
    let (traced, points, queries, runs) = match size {
        Size::Full => (100_000u64, 1_000_000usize, 20_000usize, 5),
        Size::Quick => (1_000, 10_000, 100, 1),
    };
    let one = thread_pool(Some(1))?;
    let all = thread_pool(Some(threads))?;
    let (a, d) = (PROJECTION_AREA_CELLS, PROJECTION_DIR_CELLS);
    let times = one.install(|| {
        time_runs(runs, || {
            std::hint::black_box(emit::emit(&scene, 1, traced, traced, a, d, false));
        })
    });
    out.push(Figure {
        name: "photon/cornell-spheres/trace".into(),
        value: 2.0 * traced as f64 / median(times) / 1e6,
        unit: "Mphotons/s (1 thread)".into(),
        higher_is_better: true,
    });

    let mut settings = desc.render.photon.clone();
    if size == Size::Quick {
        settings.global_photons = 1_000;
        settings.caustic_photons = 1_000;
    }
    let times = all.install(|| {
        time_runs(runs.min(3), || {
            std::hint::black_box(PhotonMaps::build(&scene, &settings, 1));
        })
    });
    out.push(Figure {
        name: "photon/cornell-spheres/pass".into(),
        value: median(times) * 1e3,
        unit: format!("ms ({threads} threads)"),
        higher_is_better: false,
    });

    let (photons, near) = all.install(|| photon_workload(&scene, points, queries));
    let builds: Vec<f64> = (0..runs)
        .map(|_| {
            let input = photons.clone();
            let t = Instant::now();
            std::hint::black_box(one.install(|| KdTree::build(input)));
            t.elapsed().as_secs_f64()
        })
        .collect();
    out.push(Figure {
        name: "photon/kdtree/build-1M".into(),
        value: median(builds) * 1e3,
        unit: "ms (1 thread)".into(),
        higher_is_better: false,
    });
    let tree = KdTree::build(photons);
    let mut heap = KnnHeap::new(50);
    let times = time_runs(runs, || {
        let mut found = 0;
        for q in &near {
            tree.knn(*q, 0.1 * 0.1, &mut heap, |_, d2| Some(d2));
            found += heap.len();
        }
        std::hint::black_box(found);
    });
    out.push(Figure {
        name: "photon/kdtree/knn-50".into(),
        value: queries as f64 / median(times) / 1e6,
        unit: "Mqueries/s (1 thread)".into(),
        higher_is_better: true,
    });
    Ok(())
}

/// `points` stored photons of cornell-spheres' `scene` (70 % emitted for the global map, 30 %
/// for the caustic map; global, caustic and direct photons), shuffled deterministically so
/// that no tree gets them in emission order, and `queries` points near them (a photon's
/// position jittered by up to 0.01 on each axis): the kd-tree benchmarks' workload, here
/// and in `benches/photon.rs`.
pub fn photon_workload(
    scene: &Scene,
    points: usize,
    queries: usize,
) -> (Vec<Photon>, Vec<[f32; 3]>) {
    let (a, d) = (PROJECTION_AREA_CELLS, PROJECTION_DIR_CELLS);
    let e = emit::emit(
        scene,
        2,
        points as u64 * 7 / 10,
        points as u64 * 3 / 10,
        a,
        d,
        false,
    );
    let mut photons: Vec<Photon> = [e.global, e.caustic, e.visibility].concat();
    for i in (1..photons.len()).rev() {
        photons.swap(i, (mix64(i as u64) % (i as u64 + 1)) as usize);
    }
    photons.truncate(points);
    let n = photons.len().max(1) as u64;
    let near = (0..queries as u64)
        .map(|i| {
            let p = photons[(mix64(i ^ 0xabc) % n) as usize].position();
            let h = mix64(i);
            let jitter = |s: u32| ((h >> s) & 0xffff) as f32 / 65536.0 * 0.02 - 0.01;
            [p[0] + jitter(0), p[1] + jitter(16), p[2] + jitter(32)]
        })
        .collect();
    (photons, near)
}

fn integrator_figure(
    name: &str,
    desc: &SceneDesc,
    kind: IntegratorKind,
    size: Size,
    threads: usize,
    out: &mut Vec<Figure>,
) -> caustic_core::Result<()> {
    let mut desc = desc.clone();
    let (res, spp, runs) = match size {
        Size::Full => (128, 16, 3),
        Size::Quick => (8, 1, 1),
    };
    desc.camera.width = res;
    desc.camera.height = res;
    desc.render.integrator = kind;
    if size == Size::Quick {
        desc.render.photon.global_photons = 1_000;
        desc.render.photon.caustic_photons = 1_000;
        desc.render.sppm.photons_per_pass = Some(1_000);
    }
    let scene = Scene::build(&desc);
    // The photon pass is not timed here (photon/cornell-spheres/pass is).
    let integrator = Integrator::new(&scene, kind)?;
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed: 0,
        threads: Some(threads),
    };
    let mut rates = Vec::new();
    for _ in 0..runs {
        let mut film = Film::new(res, res);
        let report = render(&scene, &integrator, &request, &mut film, &|_| {})?;
        rates.push(report.samples as f64 / report.elapsed.as_secs_f64() / 1e6);
    }
    out.push(Figure {
        name: format!("render/{name}/{}", kind.name()),
        value: median(rates),
        unit: format!("Msamples/s ({threads} threads)"),
        higher_is_better: true,
    });
    Ok(())
}

/// Runs the suite.
pub fn run(size: Size, threads: usize) -> caustic_core::Result<BenchReport> {
    let mut figures = Vec::new();
    for (label, n) in [("10k", 10_000), ("100k", 100_000), ("1M", 1_000_000)] {
        let n = if size == Size::Quick { n / 1000 } else { n };
        bvh_figures(label, n.max(64), size, &mut figures);
    }
    photon_figures(size, threads, &mut figures)?;
    let scenes = [
        (
            "cornell-spheres",
            caustic_core::formats::builtin::cornell_spheres(),
        ),
        (
            "cornell-diffuse",
            caustic_core::formats::builtin::cornell_diffuse(),
        ),
    ];
    for (name, desc) in &scenes {
        for kind in [
            IntegratorKind::Whitted,
            IntegratorKind::Path,
            IntegratorKind::Photon,
            IntegratorKind::Sppm,
            IntegratorKind::Bdpt,
            IntegratorKind::Vcm,
        ] {
            integrator_figure(name, desc, kind, size, threads, &mut figures)?;
        }
    }
    Ok(BenchReport {
        schema: 1,
        caustic_version: env!("CARGO_PKG_VERSION").to_string(),
        threads,
        figures,
    })
}

/// The table people read; with a baseline, each figure's ratio to it (> 1 is better).
pub fn table(report: &BenchReport, baseline: Option<&BenchReport>) -> String {
    let mut out = format!(
        "{:<34} {:>12}  {:<24}{}\n",
        "figure",
        "value",
        "unit",
        if baseline.is_some() {
            "  vs baseline"
        } else {
            ""
        }
    );
    for f in &report.figures {
        out += &format!("{:<34} {:>12.3}  {:<24}", f.name, f.value, f.unit);
        if let Some(base) = baseline {
            match base.figures.iter().find(|b| b.name == f.name) {
                Some(b) if b.value > 0.0 && f.value > 0.0 => {
                    let ratio = if f.higher_is_better {
                        f.value / b.value
                    } else {
                        b.value / f.value
                    };
                    out += &format!("  {ratio:.2}x");
                }
                _ => out += "  (new)",
            }
        }
        out += "\n";
    }
    out
}
