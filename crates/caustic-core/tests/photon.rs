//! The photon mapper: its kd-tree against brute force, the power of the emitted photons,
//! agreement with a converged path tracer on cornell-diffuse (image mean and every 4x4
//! block, corners and edges included), consistency (the error falls as photons are added)
//! and determinism.

mod common;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::integrator::photon::emit::{allocate, emission};
use caustic_core::integrator::photon::kdtree::{KdPoint, KdTree, KnnHeap};
use caustic_core::integrator::photon::store::{Photon, PhotonKind};
use caustic_core::integrator::photon::{PhotonMaps, draw_photons};
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use glam::Vec3A;
use proptest::prelude::*;
use std::f32::consts::PI;
use std::sync::OnceLock;

// ---------------------------------------------------------------------------------------
// kd-tree

#[derive(Debug, Clone, Copy)]
struct Pt {
    p: [f32; 3],
    id: u32,
    axis: u8,
}

impl KdPoint for Pt {
    fn position(&self) -> [f32; 3] {
        self.p
    }
    fn axis(&self) -> usize {
        self.axis as usize
    }
    fn set_axis(&mut self, axis: usize) {
        self.axis = axis as u8;
    }
}

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (0..3).map(|i| (a[i] - b[i]) * (a[i] - b[i])).sum()
}

/// The k smallest squared distances within the limit, by brute force, ascending.
fn brute(points: &[[f32; 3]], q: [f32; 3], k: usize, max_d2: f32) -> Vec<f32> {
    let mut d: Vec<f32> = points
        .iter()
        .map(|p| d2(*p, q))
        .filter(|&d| d < max_d2)
        .collect();
    d.sort_by(f32::total_cmp);
    d.truncate(k);
    d
}

/// The points as kd-tree items, each knowing its index.
fn numbered(points: &[[f32; 3]]) -> Vec<Pt> {
    let number = |(i, &p): (usize, &[f32; 3])| Pt {
        p,
        id: i as u32,
        axis: 0,
    };
    points.iter().enumerate().map(number).collect()
}

fn point() -> impl Strategy<Value = [f32; 3]> {
    // A coarse grid as well as continuous values, so that ties and duplicates occur.
    prop_oneof![
        prop::array::uniform3(-10.0f32..10.0),
        prop::array::uniform3((-4i32..4).prop_map(|i| i as f32 * 0.5)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn knn_equals_brute_force(
        points in prop::collection::vec(point(), 0..400),
        queries in prop::collection::vec(point(), 1..8),
        k in 1usize..40,
        radius in prop_oneof![Just(f32::INFINITY), 0.1f32..8.0],
    ) {
        let tree = KdTree::build(numbered(&points));
        prop_assert_eq!(tree.len(), points.len());
        let max_d2 = radius * radius;
        let mut heap = KnnHeap::new(k);
        for q in queries {
            tree.knn(q, max_d2, &mut heap, |_, d2| Some(d2));
            let mut got: Vec<f32> = heap.entries().iter().map(|e| e.0).collect();
            got.sort_by(f32::total_cmp);
            prop_assert_eq!(&got, &brute(&points, q, k, max_d2));
            // The entries name the points they measure.
            for &(d, i) in heap.entries() {
                let item = &tree.items()[i as usize];
                prop_assert_eq!(d, d2(item.p, q));
                prop_assert_eq!(item.p, points[item.id as usize]);
            }
            // The nearest-point query agrees with k = 1.
            let nearest = tree.nearest(q, max_d2, |_, d2| Some(d2)).map(|(_, d)| d);
            prop_assert_eq!(nearest, brute(&points, q, 1, max_d2).first().copied());
        }
    }

    #[test]
    fn knn_with_a_filter_equals_brute_force(
        points in prop::collection::vec(point(), 0..300),
        q in point(),
        k in 1usize..20,
    ) {
        // Only points with an even id count, ranked by a stretched distance (as the disc
        // search ranks photons off the tangent plane).
        let tree = KdTree::build(numbered(&points));
        let key = |p: [f32; 3]| d2(p, q) + 3.0 * (p[1] - q[1]) * (p[1] - q[1]);
        let mut heap = KnnHeap::new(k);
        tree.knn(q, 25.0, &mut heap, |pt, _| (pt.id % 2 == 0).then(|| key(pt.p)));
        let mut got: Vec<f32> = heap.entries().iter().map(|e| e.0).collect();
        got.sort_by(f32::total_cmp);
        let mut want: Vec<f32> = points
            .iter()
            .enumerate()
            .filter(|(i, _)| i % 2 == 0)
            .map(|(_, p)| key(*p))
            .filter(|&d| d < 25.0)
            .collect();
        want.sort_by(f32::total_cmp);
        want.truncate(k);
        prop_assert_eq!(got, want);
    }

    #[test]
    fn allocation_is_proportional_and_complete(
        weights in prop::collection::vec(prop_oneof![Just(0.0f64), 0.001f64..100.0], 1..20),
        n in 0u64..100_000,
    ) {
        let counts = allocate(&weights, n);
        let positive = weights.iter().filter(|w| **w > 0.0).count() as u64;
        let total: u64 = counts.iter().sum();
        if n == 0 || positive == 0 {
            prop_assert_eq!(total, 0);
        } else {
            prop_assert!(total >= n && total <= n.max(positive) + positive);
            let sum: f64 = weights.iter().sum();
            for (c, w) in counts.iter().zip(&weights) {
                prop_assert_eq!(*c == 0, *w == 0.0);
                prop_assert!((*c as f64 - w / sum * n as f64).abs() <= 1.0 + 1e-9);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Emission

/// cornell-diffuse with a front wall: every photon that leaves the light lands somewhere.
/// The Cornell box with its two spheres, `global` and `caustic` photons asked for.
fn spheres_box(width: u32, height: u32, global: u32, caustic: u32) -> SceneDesc {
    let mut desc = common::cornell(true, width, height);
    desc.render.photon.global_photons = global;
    desc.render.photon.caustic_photons = caustic;
    desc
}

fn closed_cornell(width: u32, height: u32) -> SceneDesc {
    let mut desc = common::cornell(false, width, height);
    desc.objects.push(common::object(
        "front",
        common::quad(
            [[-1., 0., 1.], [1., 0., 1.], [1., 2., 1.], [-1., 2., 1.]],
            [0., 0., -1.],
        ),
        0,
    ));
    desc
}

#[test]
fn emitted_photons_carry_the_lights_power() {
    let scene = Scene::build(&common::cornell(false, 8, 8));
    // The quad light: two one-sided triangles, Le = (17, 12, 4), area 0.5 x 0.5.
    let expected = Color::new(17.0, 12.0, 4.0) * (PI * 0.25);
    let total: Color = scene.lights.iter().map(|l| l.power()).sum();
    assert!((total - expected).abs().max_element() < 1e-4 * expected.max_element());
    for n in [1u64, 7, 1000, 65_537] {
        let photons = emission(&scene, 3, n);
        assert!(photons.len() as u64 >= n && photons.len() as u64 <= n + 2);
        let sum = photons.iter().fold([0.0f64; 3], |s, (_, _, p)| {
            [
                s[0] + p.r() as f64,
                s[1] + p.g() as f64,
                s[2] + p.b() as f64,
            ]
        });
        let expected = expected.to_array();
        for c in 0..3 {
            let rel = (sum[c] - expected[c] as f64).abs() / expected[c] as f64;
            assert!(
                rel < 1e-5,
                "n = {n}: channel {c}: {} vs {}",
                sum[c],
                expected[c]
            );
        }
    }
    // Cosine-distributed about the light's normal (-y): E[cos] = 2/3, E[cos^2] = 1/2;
    // uniform over the light: mean point at its centre, mean x^2 = 0.25^2 / 3.
    let photons = emission(&scene, 3, 100_000);
    let n = photons.len() as f64;
    let (mut c1, mut c2, mut px, mut pz, mut px2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (_, ray, _) in &photons {
        let cos = -ray.dir.normalize().y as f64;
        assert!(cos > 0.0);
        c1 += cos;
        c2 += cos * cos;
        px += ray.origin.x as f64;
        pz += ray.origin.z as f64;
        px2 += (ray.origin.x as f64).powi(2);
        assert!(ray.origin.x.abs() <= 0.2501 && ray.origin.z.abs() <= 0.2501);
    }
    // Stratified: far tighter than the 1/sqrt(n) of independent samples.
    assert!((c1 / n - 2.0 / 3.0).abs() < 1e-3, "E[cos] = {}", c1 / n);
    assert!((c2 / n - 0.5).abs() < 1e-3, "E[cos^2] = {}", c2 / n);
    assert!((px / n).abs() < 1e-3 && (pz / n).abs() < 1e-3);
    assert!((px2 / n - 0.0625 / 3.0).abs() < 1e-4);
}

#[test]
fn in_a_closed_box_the_direct_photons_carry_all_the_power() {
    let mut desc = closed_cornell(8, 8);
    desc.render.photon.global_photons = 20_000;
    desc.render.photon.caustic_photons = 0;
    let scene = Scene::build(&desc);
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 1);
    let direct: Vec<_> = maps
        .visibility
        .items()
        .iter()
        .filter(|p| p.kind() == PhotonKind::Direct)
        .collect();
    assert_eq!(direct.len() as u64, maps.stats.global_emitted);
    let sum: Color = direct.iter().map(|p| p.power()).sum();
    let expected: Color = scene.lights.iter().map(|l| l.power()).sum();
    assert!(
        (sum - expected).abs().max_element() < 1e-3 * expected.max_element(),
        "{sum} vs {expected}"
    );
    // Russian roulette divides by the largest channel of the albedo: a bounce never raises a
    // photon's largest channel (grey walls keep the power as it is).
    let p0 = direct[0].power().max_element();
    let most = maps
        .global
        .items()
        .iter()
        .map(|p| p.power().max_element())
        .fold(0.0, f32::max);
    assert!(most <= p0 * 1.0001, "{most} vs {p0}");
    assert!(maps.caustic.is_empty());
}

#[test]
fn caustic_photons_are_aimed_at_the_spheres_and_stored_behind_them() {
    let desc = spheres_box(8, 8, 1000, 50_000);
    let scene = Scene::build(&desc);
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 1);
    let f = maps.stats.caustic_fraction;
    // Each sphere subtends about 5 % of the light's cosine-weighted hemisphere; the map's
    // cells are coarser than that but must cover it and not the whole hemisphere.
    assert!(f > 0.08 && f < 0.4, "covered fraction {f}");
    // Most aimed photons reach a sphere and then a wall.
    assert!(
        maps.caustic.len() > 20_000,
        "{} caustic photons",
        maps.caustic.len()
    );
    // The glass sphere's caustic: a bright spot on the floor under it.
    let under_glass = maps
        .caustic
        .items()
        .iter()
        .filter(|p| p.position[1] < 1e-3 && (p.pos() - Vec3A::new(0.45, 0.0, 0.25)).length() < 0.3)
        .count();
    assert!(under_glass > 2_000, "{under_glass} under the glass sphere");
    // Caustic photons cannot land on specular surfaces (the floor touches the spheres).
    for p in maps.caustic.items().iter().filter(|p| p.position[1] > 1e-3) {
        let on_sphere = [Vec3A::new(-0.45, 0.4, -0.3), Vec3A::new(0.45, 0.4, 0.25)]
            .iter()
            .any(|c| ((p.pos() - *c).length() - 0.4).abs() < 1e-3);
        assert!(!on_sphere);
    }
}

// ---------------------------------------------------------------------------------------
// Agreement with the path tracer on cornell-diffuse

const W: u32 = 32;
const H: u32 = 32;
const BLOCK: u32 = 4;
const SEEDS: u64 = 4;

fn render_desc(desc: &SceneDesc, spp: u32, seed: u64, threads: usize) -> Film {
    let mut desc = desc.clone();
    desc.render.seed = seed;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: Some(threads),
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    film
}

/// Mean and standard error of each 4x4 block's mean (and of the whole image, last) over
/// `SEEDS` independent renders, per channel.
struct Stats {
    mean: Vec<[f64; 3]>,
    se: Vec<[f64; 3]>,
    /// The largest red value of a pixel in the block, over the renders.
    max: Vec<f64>,
}

fn block_stats(films: &[Film]) -> Stats {
    let nb = (W / BLOCK * H / BLOCK) as usize;
    let per_film: Vec<Vec<[f64; 3]>> = films
        .iter()
        .map(|f| {
            let mut b = vec![[0.0f64; 3]; nb + 1];
            for y in 0..H {
                for x in 0..W {
                    let i = ((y / BLOCK) * (W / BLOCK) + x / BLOCK) as usize;
                    let p = f.pixel_f64(x, y);
                    for c in 0..3 {
                        b[i][c] += p[c] / (BLOCK * BLOCK) as f64;
                        b[nb][c] += p[c] / (W * H) as f64;
                    }
                }
            }
            b
        })
        .collect();
    let mut max = vec![0.0f64; nb + 1];
    for f in films {
        for y in 0..H {
            for x in 0..W {
                let i = ((y / BLOCK) * (W / BLOCK) + x / BLOCK) as usize;
                max[i] = max[i].max(f.pixel_f64(x, y)[0]);
            }
        }
    }
    let n = films.len() as f64;
    let mut mean = vec![[0.0; 3]; nb + 1];
    let mut se = vec![[0.0; 3]; nb + 1];
    for i in 0..=nb {
        for c in 0..3 {
            let m = per_film.iter().map(|b| b[i][c]).sum::<f64>() / n;
            let var = per_film.iter().map(|b| (b[i][c] - m).powi(2)).sum::<f64>() / (n - 1.0);
            mean[i][c] = m;
            se[i][c] = (var / n).sqrt();
        }
    }
    Stats { mean, se, max }
}

/// Path-traced cornell-diffuse, `SEEDS` renders of 256 spp at 32 x 32.
fn reference() -> &'static Stats {
    static REF: OnceLock<Stats> = OnceLock::new();
    REF.get_or_init(|| {
        let mut desc = common::cornell(false, W, H);
        desc.render.integrator = IntegratorKind::Path;
        let films: Vec<Film> = (0..SEEDS)
            .map(|s| render_desc(&desc, 256, 100 + s, 2))
            .collect();
        block_stats(&films)
    })
}

fn photon_desc() -> SceneDesc {
    let mut desc = common::cornell(false, W, H);
    desc.render.integrator = IntegratorKind::Photon;
    desc.render.photon.global_photons = 200_000;
    desc
}

#[test]
fn final_gathering_agrees_with_the_path_tracer_on_cornell_diffuse() {
    let reference = reference();
    let desc = photon_desc();
    // Each seed traces its own photon maps: the spread covers the maps' noise too.
    let films: Vec<Film> = (0..SEEDS)
        .map(|s| render_desc(&desc, 4, 200 + s, 2))
        .collect();
    let pm = block_stats(&films);
    let nb = pm.mean.len() - 1;

    // The image mean, per channel, within 2 %.
    for c in 0..3 {
        let (a, b) = (pm.mean[nb][c], reference.mean[nb][c]);
        assert!(
            (a - b).abs() < 0.02 * b,
            "channel {c}: photon {a:.5} vs path {b:.5} ({:+.2} %)",
            100.0 * (a / b - 1.0)
        );
    }

    // Every 4x4 block (the corners and edges of the box among them) within the noise of
    // both estimates (4 sigma) plus a bias budget of 4 % of the block's value for what
    // density estimation is allowed to blur (the photon map's kernel is a disc of about
    // 0.1 of the box, seen only through final gathering).
    let mut worst = (0.0f64, 0usize, 0usize);
    for i in 0..nb {
        for c in 0..3 {
            let (a, b) = (pm.mean[i][c], reference.mean[i][c]);
            let sigma = (pm.se[i][c].powi(2) + reference.se[i][c].powi(2)).sqrt();
            let allowed = 4.0 * sigma + 0.04 * b + 1e-4;
            let excess = (a - b).abs() / allowed;
            if excess > worst.0 {
                worst = (excess, i, c);
            }
        }
    }
    let (excess, i, c) = worst;
    eprintln!(
        "worst block {i} (x {}, y {}) channel {c}: photon {:.4} path {:.4}, {:.2} of the tolerance",
        i % (W / BLOCK) as usize,
        i / (W / BLOCK) as usize,
        pm.mean[i][c],
        reference.mean[i][c],
        excess
    );
    assert!(
        excess <= 1.0,
        "block {i} channel {c} is off by {excess:.2} x its tolerance"
    );
}

/// Root-mean-square error of the blocks against the reference, relative to its mean; blocks
/// that see the light and their neighbours are left out (their error is the pixel-coverage
/// noise of the light's edge at few samples per pixel, the same for every photon count).
fn block_rmse(films: &[Film]) -> f64 {
    let s = block_stats(films);
    let reference = reference();
    let nb = s.mean.len() - 1;
    let mut sum = 0.0;
    let mut count = 0;
    let bw = (W / BLOCK) as i64;
    let near_light = |i: usize| {
        let (x, y) = (i as i64 % bw, i as i64 / bw);
        (-1..=1).any(|dy| {
            (-1..=1).any(|dx| {
                let (u, v) = (x + dx, y + dy);
                (0..bw).contains(&u)
                    && (0..bw).contains(&v)
                    && reference.max[(v * bw + u) as usize] > 1.5
            })
        })
    };
    for i in (0..nb).filter(|&i| !near_light(i)) {
        for c in 0..3 {
            sum += (s.mean[i][c] - reference.mean[i][c]).powi(2);
            count += 1;
        }
    }
    let m = (0..3).map(|c| reference.mean[nb][c]).sum::<f64>() / 3.0;
    (sum / count as f64).sqrt() / m
}

#[test]
fn with_k_fixed_the_error_falls_as_photons_are_added() {
    // The global map seen directly (no final gathering), k = 16: bias and noise both shrink
    // with the photon count (a consistent estimator).
    let mut errors = Vec::new();
    for photons in [5_000u32, 20_000, 80_000] {
        let mut desc = photon_desc();
        desc.render.photon.global_photons = photons;
        desc.render.photon.global_k = 16;
        desc.render.photon.gather_rays = 0;
        let films: Vec<Film> = (0..2).map(|s| render_desc(&desc, 4, 300 + s, 2)).collect();
        errors.push((photons, block_rmse(&films)));
    }
    eprintln!("photons -> relative block RMSE: {errors:?}");
    for w in errors.windows(2) {
        assert!(w[1].1 < 0.85 * w[0].1, "the error did not fall: {errors:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Determinism and the photon picture

#[test]
fn same_seed_same_image_on_one_and_two_threads() {
    let mut desc = spheres_box(24, 16, 20_000, 20_000);
    desc.render.integrator = IntegratorKind::Photon;
    desc.render.photon.gather_rays = 4;
    desc.render.seed = 5;
    let scene = Scene::build(&desc);
    let build = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| Integrator::new(&scene, IntegratorKind::Photon).unwrap())
    };
    let (one, two) = (build(1), build(2));
    let (Integrator::Photon(a), Integrator::Photon(b)) = (&one, &two) else {
        panic!("not a photon mapper");
    };
    for (x, y) in [
        (a.maps().global.items(), b.maps().global.items()),
        (a.maps().caustic.items(), b.maps().caustic.items()),
        (a.maps().visibility.items(), b.maps().visibility.items()),
    ] {
        assert_eq!(x, y);
    }
    let image = |integrator: &Integrator, threads: usize| {
        let mut film = Film::new(24, 16);
        let request = RenderRequest {
            spp: 2,
            samples: 0..2,
            seed: 5,
            threads: Some(threads),
        };
        render(&scene, integrator, &request, &mut film, &|_| {}).unwrap();
        film.to_rgb_f32()
    };
    let reference = image(&one, 1);
    assert!(reference.iter().any(|v| *v > 0.0));
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&reference), bits(&image(&two, 2)));
    assert_eq!(bits(&reference), bits(&image(&one, 2)));
}

#[test]
fn the_photon_picture_shows_each_kind_in_its_colour() {
    let mut desc = spheres_box(64, 64, 20_000, 20_000);
    let scene = Scene::build(&desc);
    // Shadow photons are traced only when asked for (`caustic photons --shadow-photons`).
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 1);
    let shadow = |maps: &PhotonMaps| {
        maps.visibility
            .items()
            .iter()
            .filter(|p| p.kind() == PhotonKind::Shadow)
            .count()
    };
    assert_eq!(shadow(&maps), 0);
    desc.render.photon.shadow_photons = true;
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 1);
    assert!(shadow(&maps) > 0);
    let (image, drawn) = draw_photons(&scene, &maps, 64, 64, usize::MAX);
    assert_eq!(image.len(), 64 * 64 * 3);
    assert_eq!(drawn, [1.0; 3]);
    let count = |rgb: [f32; 3]| image.chunks(3).filter(|p| *p == rgb).count();
    let (white, red, cyan) = (
        count([1.0; 3]),
        count([1.0, 0.1, 0.1]),
        count([0.1, 0.8, 1.0]),
    );
    assert!(white > 500 && red > 20 && cyan > 20, "{white} {red} {cyan}");
    // Shadow photons lie under the spheres: the lower half of the image.
    let red_low = image
        .chunks(3)
        .enumerate()
        .filter(|(i, p)| *p == [1.0, 0.1, 0.1] && i / 64 >= 32)
        .count();
    assert!(red_low * 2 > red, "{red_low} of {red} red pixels low");

    // Thinned to at most 300 photons a map, every kind still shows, each in fewer pixels.
    let (thin, drawn) = draw_photons(&scene, &maps, 64, 64, 300);
    let sizes = [maps.global.len(), maps.caustic.len(), maps.visibility.len()];
    for (share, len) in drawn.iter().zip(sizes) {
        assert_eq!(*share, 1.0 / len.div_ceil(300) as f64, "{len} photons");
    }
    let count = |rgb: [f32; 3]| thin.chunks(3).filter(|p| *p == rgb).count();
    let thin_counts = [
        count([1.0; 3]),
        count([1.0, 0.1, 0.1]),
        count([0.1, 0.8, 1.0]),
    ];
    for (t, all) in thin_counts.iter().zip([white, red, cyan]) {
        assert!(
            *t > 0 && *t < all && *t <= 2 * 300,
            "{thin_counts:?} of {white} {red} {cyan}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Light from the background

/// Share of the cavity's sphere that its opening takes (a cap of height 1/2 of radius 1).
const OPENING: f64 = 0.25;
const CAVITY_ALBEDO: f64 = 0.5;

/// A diffuse spherical cavity of radius 1 and albedo 1/2, open at the top where a cap of
/// [`OPENING`] of the sphere is missing, in a uniform environment of radiance 1, seen from
/// its centre looking down. Every point inside sees the opening with the same projected
/// solid angle, pi [`OPENING`] (the form factor between two places on a sphere is the
/// second's share of its area), and the rest of the sphere likewise, so the radiance inside
/// is uniform: `L = rho (f + (1 - f) L)`, `L = rho f / (1 - rho (1 - f))` (0.2; 0.125 of it
/// straight from the opening). A UV sphere of 40 rings and 96 segments: its facets and the
/// polygon of the opening change this by about 1e-3.
fn open_cavity(size: u32) -> SceneDesc {
    let (rings, segments) = (40u32, 96u32);
    let theta0 = (1.0f32 - 2.0 * OPENING as f32).acos();
    let mut positions = Vec::new();
    for i in 0..rings {
        let theta = theta0 + (PI - theta0) * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = 2.0 * PI * j as f32 / segments as f32;
            positions.push(glam::Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            ));
        }
    }
    positions.push(glam::Vec3::NEG_Y);
    let pole = rings * segments;
    let mut indices = Vec::new();
    for i in 0..rings {
        for j in 0..segments {
            let a = i * segments + j;
            let b = i * segments + (j + 1) % segments;
            if i + 1 == rings {
                indices.push([a, b, pole]);
            } else {
                indices.push([a, b, b + segments]);
                indices.push([a, b + segments, a + segments]);
            }
        }
    }
    let mut desc = SceneDesc {
        camera: caustic_core::desc::CameraDesc {
            eye: glam::Vec3::ZERO,
            look_at: glam::Vec3::NEG_Y,
            up: glam::Vec3::Z,
            fov_x_degrees: 100.0,
            width: size,
            height: size,
            ..Default::default()
        },
        materials: vec![common::diffuse("rough", [CAVITY_ALBEDO as f32; 3])],
        objects: vec![common::object(
            "cavity",
            caustic_core::desc::ShapeDesc::Mesh(caustic_core::desc::MeshDesc {
                positions,
                indices,
                ..Default::default()
            }),
            0,
        )],
        background: Color::ONE,
        ..Default::default()
    };
    desc.render.photon.global_photons = 200_000;
    desc
}

/// Mean of the channels over the pixels `x0..x1`, `y0..y1` of `seeds` renders (each with its
/// own photon maps), and its standard error over the renders.
fn region_mean(desc: &SceneDesc, spp: u32, seeds: u64, region: [u32; 4]) -> (f64, f64) {
    let [x0, y0, x1, y1] = region;
    let means: Vec<f64> = (0..seeds)
        .map(|s| {
            let f = render_desc(desc, spp, 500 + s, 2);
            let sum: f64 = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .map(|(x, y)| f.pixel_f64(x, y).iter().sum::<f64>() / 3.0)
                .sum();
            sum / ((x1 - x0) * (y1 - y0)) as f64
        })
        .collect();
    let n = means.len() as f64;
    let mean = means.iter().sum::<f64>() / n;
    let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// The image mean (channels averaged) of `seeds` renders, each with its own photon maps:
/// the mean over the renders and its standard error.
fn replica_mean(desc: &SceneDesc, kind: IntegratorKind, spp: u32, seeds: u64) -> (f64, f64) {
    let mut desc = desc.clone();
    desc.render.integrator = kind;
    let whole = [0, 0, desc.camera.width, desc.camera.height];
    region_mean(&desc, spp, seeds, whole)
}

#[test]
fn the_background_lights_an_open_cavity_through_the_photon_maps() {
    let desc = open_cavity(16);
    let (rho, f) = (CAVITY_ALBEDO, OPENING);
    let expected = rho * f / (1.0 - rho * (1.0 - f));
    // The environment emits its power, pi R^2 4 pi L for the ball of radius R it shines
    // into, along lines through that ball; its photons go into the global map, first hits
    // included.
    let scene = Scene::build(&desc);
    let env = caustic_core::integrator::photon::emit::Environment::of(&scene).unwrap();
    let photons = emission(&scene, 3, 10_000);
    assert!(photons.iter().all(|(l, ray, _)| {
        let d = ray.dir.normalize();
        let v = env.center - ray.origin;
        *l == 0 && (v - d * v.dot(d)).length() <= env.radius * 1.0001
    }));
    let total: f64 = photons.iter().map(|(_, _, p)| p.r() as f64).sum();
    let power = 4.0 * (PI * env.radius) as f64 * (PI * env.radius) as f64;
    assert!((total / power - 1.0).abs() < 1e-4, "{total} vs {power}");
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 1);
    assert!(
        maps.global.len() > 20_000 && maps.visibility.is_empty(),
        "{} global, {} visibility photons",
        maps.global.len(),
        maps.visibility.len()
    );

    // The path tracer confirms the closed form for this mesh: within 4 standard errors and
    // 0.5 % for the facets.
    let (pt, pt_se) = replica_mean(&desc, IntegratorKind::Path, 64, 4);
    eprintln!("path tracing: {pt:.5} +- {pt_se:.1e}");
    assert!(
        (pt - expected).abs() <= 4.0 * pt_se + 0.005 * expected,
        "path tracing {pt:.5} +- {pt_se:.1e}, expected {expected:.5}"
    );

    // Photon mapping, with final gathering and with the global map seen directly: within 4
    // standard errors (over seeds, so the maps' noise counts) and a density-estimation
    // budget of 2 % (as for cornell-diffuse's image mean: discs on a curved surface, the opening's rim). Without the background's
    // photons, gathering finds only the light straight from the opening (0.125).
    for gather_rays in [desc.render.photon.gather_rays, 0] {
        let mut d = desc.clone();
        d.render.photon.gather_rays = gather_rays;
        let (pm, pm_se) = replica_mean(&d, IntegratorKind::Photon, 4, 6);
        eprintln!("{gather_rays} gather rays: {pm:.5} +- {pm_se:.1e}, expected {expected:.5}");
        assert!(
            (pm - expected).abs() <= 4.0 * pm_se + 0.02 * expected,
            "photon mapping, {gather_rays} gather rays: {pm:.5} +- {pm_se:.1e}, expected \
             {expected:.5}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// The caustic, counted once

/// With `gather_rays = 0` the global map is seen directly; it also holds the photons that
/// came through the glass sphere, which the caustic map adds already. The caustic under the
/// glass sphere must come out as bright as with final gathering (where the global map is
/// seen only one bounce away): it came out 70 % brighter when both maps counted it.
#[test]
fn without_final_gathering_the_caustic_is_counted_once() {
    let mut desc = caustic_core::formats::builtin::cornell_spheres();
    desc.camera.width = 128;
    desc.camera.height = 128;
    desc.render.integrator = IntegratorKind::Photon;
    desc.render.photon.global_photons = 50_000;
    desc.render.photon.caustic_photons = 200_000;
    // The caustic's bright core (x 180..200, y 236..246 at 256x256).
    let core = [90, 118, 100, 123];
    let (gathered, gathered_se) = region_mean(&desc, 4, 4, core);
    desc.render.photon.gather_rays = 0;
    let (direct, direct_se) = region_mean(&desc, 4, 4, core);
    eprintln!(
        "caustic core: final gathering {gathered:.4} +- {gathered_se:.1e}, global map seen directly {direct:.4} +- {direct_se:.1e}"
    );
    // 4 standard errors and 5 % for the global map's blur, seen directly.
    let allowed = 4.0 * gathered_se.hypot(direct_se) + 0.05 * gathered;
    assert!(
        (direct - gathered).abs() <= allowed,
        "caustic core {direct:.4} without final gathering, {gathered:.4} with ({:+.1} %)",
        100.0 * (direct / gathered - 1.0)
    );
}

// ---------------------------------------------------------------------------------------
// The [photon] table of scene files

fn parse(photon: &str) -> caustic_core::Result<SceneDesc> {
    let text = format!("{}\n[photon]\n{photon}\n", common::CAMERA_TOML);
    caustic_core::formats::parse_scene_str(&text, std::path::Path::new("test.toml"))
}

fn error_of(photon: &str) -> (usize, String) {
    match parse(photon) {
        Err(caustic_core::Error::Input(d)) => (d.line, d.message),
        other => panic!("expected an input error for {photon:?}, got {other:?}"),
    }
}

#[test]
fn the_photon_table_is_read_and_checked() {
    use caustic_core::desc::{PhotonFilter, PhotonSettings, VolumeEstimate, VolumePhotonSettings};
    let defaults = parse("").unwrap().render.photon;
    assert_eq!(defaults, PhotonSettings::default());
    let s = parse(
        "global_photons = 1000\ncaustic_photons = 0\nglobal_k = 10\ncaustic_k = 20\n\
         global_radius = 0.5\ncaustic_radius = 0.1\ngather_rays = 0\nfilter = \"gaussian\"\n\
         shadow_rays = 4\nshadow_photons = true\nmax_depth = 3\nvolume_estimate = \"march\"\n\
         volume_k = 12\nvolume_radius = 0.2\nvolume_step = 0.05",
    )
    .unwrap()
    .render
    .photon;
    assert_eq!(
        s,
        PhotonSettings {
            global_photons: 1000,
            caustic_photons: 0,
            global_k: 10,
            caustic_k: 20,
            global_radius: Some(0.5),
            caustic_radius: Some(0.1),
            gather_rays: 0,
            filter: PhotonFilter::Gaussian,
            shadow_rays: 4,
            shadow_photons: true,
            max_depth: 3,
            volume: VolumePhotonSettings {
                estimate: VolumeEstimate::March,
                k: 12,
                radius: Some(0.2),
                step: Some(0.05),
            },
        }
    );
    // The [photon] table is on line 9 of the text, its key on line 10.
    for (bad, needle) in [
        ("photons = 5", "unknown field `photons`"),
        (
            "global_k = 0",
            "photon.global_k must be a whole number from 1 to 4096, found 0",
        ),
        (
            "caustic_radius = -1",
            "photon.caustic_radius must be > 0, found -1",
        ),
        (
            "global_radius = 0",
            "photon.global_radius must be > 0, found 0",
        ),
        (
            "filter = \"tent\"",
            "photon.filter: unknown filter \"tent\"; expected one of \"box\", \"cone\", \"gaussian\"",
        ),
        ("gather_rays = 1.5", "expected a whole number"),
        ("shadow_photons = 1", "invalid type"),
        (
            "volume_estimate = \"marching\"",
            "photon.volume_estimate: unknown estimate \"marching\"; expected one of \"beam\", \"march\"",
        ),
        (
            "volume_k = 0",
            "photon.volume_k must be a whole number from 1 to 4096",
        ),
        ("volume_step = 0", "photon.volume_step must be > 0, found 0"),
        (
            "global_photons = 100000001",
            "photon.global_photons must be a whole number from 0 to 100000000",
        ),
    ] {
        let (line, message) = error_of(bad);
        assert!(message.contains(needle), "{bad}: {message}");
        assert!(
            // The [photon] table's one line follows the camera's 7 and a blank one.
            line == 9 || (line == 8 && needle.starts_with("unknown")),
            "{bad}: line {line}"
        );
    }
}

/// The coverage probes of the estimates cast rays straight along the normal, whose other
/// components are -0.0 as often as +0.0: the BVH must not miss them.
#[test]
fn rays_with_negative_zero_components_hit() {
    use caustic_core::geometry::Ray;
    let scene = Scene::build(&common::cornell(false, 8, 8));
    for d in [
        [-0.0f32, -0.003, -0.0],
        [0.0, -0.003, -0.0],
        [-0.0, -0.003, 0.0],
        [0.0, -0.003, 0.0],
    ] {
        let ray = Ray {
            origin: Vec3A::new(0.01, 0.003, 0.02),
            dir: d.into(),
            t_max: 2.0,
        };
        assert_eq!(scene.intersect(&ray).map(|h| h.t), Some(1.0), "{d:?}");
        assert!(scene.occluded(&ray), "{d:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Photon mapping against the path tracer beside a ball: rough glass and shading normals,
// and a smooth glass ball's caustic

/// The floor rectangle `[x0, x1, z0, z1]` that the pixels `x0..x1`, `y0..y1` of `desc`'s
/// camera (looking straight down at y = 0) cover, and checks that each of their centres
/// sees the floor (material 0) first.
fn floor_rect(desc: &SceneDesc, pixels: [u32; 4]) -> [f32; 4] {
    let scene = Scene::build(desc);
    let [px0, py0, px1, py1] = pixels;
    let on_floor = |x: f32, y: f32| {
        let ray = scene
            .camera
            .generate_ray(glam::Vec2::new(x, y), glam::Vec2::splat(0.5));
        let hit = scene
            .intersect(&ray)
            .expect("the floor is everywhere below");
        (hit.material, hit.p)
    };
    for y in py0..py1 {
        for x in px0..px1 {
            let (material, _) = on_floor(x as f32 + 0.5, y as f32 + 0.5);
            assert_eq!(material, 0, "pixel ({x}, {y}) does not see the floor");
        }
    }
    let (_, a) = on_floor(px0 as f32, py0 as f32);
    let (_, b) = on_floor(px1 as f32, py1 as f32);
    [a.x.min(b.x), a.x.max(b.x), a.z.min(b.z), a.z.max(b.z)]
}

/// The bias of a disc-kernel density estimate of radius `r`, averaged over the floor
/// rectangle `rect`, as outgoing radiance of the floor (`f` = albedo / pi), from the floor's
/// photons (y = 0) themselves, and the standard error of that figure.
///
/// The kernel estimate spreads each photon's flux over its disc (Silverman 1986, sec. 2.2),
/// so the region receives the share `a` of the disc that lies inside it instead of all or
/// nothing: the bias is the sum over photons of flux times `a - [inside]`, nonzero only
/// within `r` of the edge. For a density that varies linearly across the edge what goes out
/// and what comes in cancel; what is left is this sum, which the photons estimate. A
/// k-nearest disc is no larger than the search limit `r`, so it moves less.
fn edge_bias(photons: &[Photon], rect: [f32; 4], r: f32, f: f64) -> (f64, f64) {
    let [x0, x1, z0, z1] = rect;
    let r = r as f64;
    // Share of the disc beyond a line at signed distance h from its centre (h > 0: the
    // centre on the near side).
    let beyond = |h: f64| {
        let t = h.abs().min(r) / r;
        let segment = (t.acos() - t * (1.0 - t * t).sqrt()) / std::f64::consts::PI;
        if h >= 0.0 { segment } else { 1.0 - segment }
    };
    let (mut bias, mut var) = (0.0f64, 0.0f64);
    for ph in photons.iter().filter(|ph| ph.position[1].abs() < 1e-4) {
        let (x, z) = (ph.position[0] as f64, ph.position[2] as f64);
        let share = |lo: f32, hi: f32, v: f64| {
            (1.0 - beyond(v - lo as f64) - beyond(hi as f64 - v)).max(0.0)
        };
        let a = share(x0, x1, x) * share(z0, z1, z);
        let inside = (x0 as f64..=x1 as f64).contains(&x) && (z0 as f64..=z1 as f64).contains(&z);
        let d = ph.power().element_sum() as f64 / 3.0 * (a - inside as u8 as f64);
        bias += d;
        var += d * d;
    }
    let area = ((x1 - x0) * (z1 - z0)) as f64;
    (f * bias / area, f * var.sqrt() / area)
}

/// Mean radiance (channels averaged) of every pixel, over `seeds` renders of `kind`, with
/// its standard error over the renders (each photon render traces its own maps).
fn image_mean(desc: &SceneDesc, kind: IntegratorKind, spp: u32, seeds: u64) -> (f64, f64) {
    replica_mean(desc, kind, spp, seeds)
}

/// A ball of rough (glossy) glass, a smooth-shaded mesh (10 x 16 facets), beside the
/// camera's view of a smooth-shaded floor (its shading normal 20 degrees from its facets'),
/// lit by a spot light aimed at the ball: the floor in view is lit by light through the
/// glass only (and a rim of the cone). Photon tracing must use the adjoint BSDF (Veach
/// 1997, ch. 3 and 5): the glossy dielectric is not reciprocal (Fresnel at the outgoing
/// direction, the lobe about the ideal refraction of the outgoing direction), and shading
/// normals make any BSDF non-symmetric (sec. 5.3), and photons must be stored with their
/// flux per shading-normal cosine. The global map is seen directly on the floor (no final
/// gathering; estimates on the glass itself are tested by
/// `photon_estimates_on_rough_glass_gather_the_light_refracted_from_its_other_side`).
/// Before the fix the photon image was 18 % too bright (with the floor flat-shaded, 3.5 %
/// too dark).
///
/// Coarser glass (5 x 8 facets, shading normals up to 20 degrees off) still leaves some
/// 2 %: directions below the shading hemisphere of the side they arrive on, which both
/// samplers refuse (the path tracer's unchanged, so that its images stay the same).
///
/// Tolerance: 4 standard errors of the difference (over seeds: the maps' noise counts)
/// plus the photon estimate's bias budget, [`edge_bias`] for the global map's largest
/// search radius (inside the region the k-nearest estimate, (k - 1) / (pi r^2), is
/// unbiased for a locally uniform density).
#[test]
fn photon_mapping_agrees_with_the_path_tracer_through_rough_smooth_shaded_glass() {
    let glass = caustic_core::material::Material::new(
        "rough glass",
        caustic_core::material::Bsdf::Transmissive {
            ior: 1.5,
            exponent: Some(6.0),
            absorption: Color::ZERO,
        },
    );
    let ball = caustic_core::desc::ShapeDesc::Mesh(common::uv_sphere(
        glam::Vec3::new(0.0, 1.0, 0.0),
        0.5,
        10,
        16,
    ));
    let size = 16;
    let mut desc = common::ball_over_floor(glass, ball, size);
    // The floor smooth-shaded too, its shading normal 20 degrees from its facets'.
    if let caustic_core::desc::ShapeDesc::Mesh(m) = &mut desc.objects[0].shape {
        m.normals = vec![glam::Vec3::new(0.3, 1.0, 0.2).normalize(); 4];
    }
    // The ball subtends 5.1 degrees from the light: a cone of 6 covers it.
    desc.spot_lights.push(caustic_core::desc::SpotLightDesc {
        position: glam::Vec3::new(-4.0, 5.0, 0.0),
        direction: glam::Vec3::new(1.0, -1.0, 0.0),
        intensity: Color::splat(100.0),
        inner_angle: 5.5f32.to_radians(),
        outer_angle: 6.0f32.to_radians(),
    });
    let radius = 0.1;
    let photon = &mut desc.render.photon;
    photon.global_photons = 120_000;
    photon.caustic_photons = 0;
    photon.gather_rays = 0;
    photon.global_radius = Some(radius);
    let rect = floor_rect(&desc, [0, 0, size, size]);

    let (pt, pt_se) = image_mean(&desc, IntegratorKind::Path, 1024, 4);
    let (pm, pm_se) = image_mean(&desc, IntegratorKind::Photon, 4, 6);
    let scene = Scene::build(&desc);
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 500);
    let (bias, bias_se) = edge_bias(maps.global.items(), rect, radius, 0.5 / PI as f64);
    assert_within_budget(
        "through rough glass",
        (pt, pt_se),
        (pm, pm_se),
        (bias, bias_se),
        &format!("{} global photons", maps.global.len()),
    );
}

/// A ball of rough glass alone, seen directly (every pixel on it), lit by a background of
/// radiance 1: the photon mapper's estimate at a point of the glass (seen directly with
/// `gather_rays = 0`, or on the far side of the ball, inside it, where gather rays end)
/// must hold the light refracted from the other side, i.e. the photons that landed on the
/// other side of the surface. When the estimate took only the photons of the query's side
/// it was -95 % seen directly (ior 1.5, exponent 4; -11 % through final gathering on a
/// like scene) against the path tracer. What is left is the blur of the k-nearest
/// estimate on a sphere of radius 0.5 (+1.8 % and +0.6 % here, with 200 000 photons;
/// falling as photons are added: +2.4 % at 200 000 and +0.4 % at 2 000 000 on a like
/// scene), within the 3 % allowed.
#[test]
fn photon_estimates_on_rough_glass_gather_the_light_refracted_from_its_other_side() {
    let glass = caustic_core::material::Material::new(
        "rough glass",
        caustic_core::material::Bsdf::Transmissive {
            ior: 1.5,
            exponent: Some(4.0),
            absorption: Color::ZERO,
        },
    );
    let ball = caustic_core::desc::ShapeDesc::Sphere {
        center: glam::Vec3::new(0.0, 1.0, 0.0),
        radius: 0.5,
    };
    let mut desc = common::ball_over_floor(glass, ball, 8);
    // The ball alone: the environment's photons then go to it, not to a wide floor.
    desc.objects.remove(0);
    // Every pixel sees the ball: 0.3 either side of its centre, 3 away.
    desc.camera.eye = glam::Vec3::new(0.0, 1.0, 3.0);
    desc.camera.look_at = glam::Vec3::new(0.0, 1.0, 0.0);
    desc.camera.up = glam::Vec3::Y;
    desc.camera.fov_x_degrees = 2.0 * 0.1f32.atan().to_degrees();
    desc.background = Color::ONE;
    desc.render.photon.global_photons = 200_000;
    desc.render.photon.caustic_photons = 0;
    let (pt, pt_se) = image_mean(&desc, IntegratorKind::Path, 512, 4);
    for gather_rays in [0, 2] {
        desc.render.photon.gather_rays = gather_rays;
        let (pm, pm_se) = image_mean(&desc, IntegratorKind::Photon, 4, 8);
        let sigma = pt_se.hypot(pm_se);
        eprintln!(
            "{gather_rays} gather rays: path {pt:.5} +- {pt_se:.1e}, photon {pm:.5} +- \
             {pm_se:.1e}: {:+.2} %",
            100.0 * (pm / pt - 1.0)
        );
        assert!(
            (pm - pt).abs() <= 4.0 * sigma + 0.03 * pt,
            "{gather_rays} gather rays: photon {pm:.5} +- {pm_se:.1e} vs path {pt:.5} +- \
             {pt_se:.1e}"
        );
    }
}

/// A smooth glass ball focuses a small spherical light onto the floor beside the camera's
/// view; the photon mapper's caustic (the caustic map, read through precomputed caustic
/// irradiance) must agree with the path tracer, which finds it by BSDF sampling through
/// the ball.
///
/// Bias budget: the caustic estimate at a floor point is the caustic irradiance of a
/// precomputed point up to [`CAUSTIC_REACH`] of its disc's radius away, and that disc's
/// radius is at most the caustic map's search radius r: no photon's flux reaches farther
/// than (1 + reach) r. So over the region, the estimate's mean differs from the truth's only
/// by what a kernel of that radius carries across the region's edge, which the caustic
/// photons there give ([`edge_bias`], with its own standard error); inside, the
/// (k - 1) / (pi r_k^2) estimate is unbiased where the density is locally uniform. The global map is seen only through final gathering here
/// (light that went floor, ball, floor), whose blur is left to the standard errors.
#[test]
fn the_caustic_of_a_glass_ball_agrees_with_the_path_tracer() {
    let glass = caustic_core::material::Material::new(
        "glass",
        caustic_core::material::Bsdf::Transmissive {
            ior: 1.5,
            exponent: None,
            absorption: Color::ZERO,
        },
    );
    let ball = caustic_core::desc::ShapeDesc::Sphere {
        center: glam::Vec3::new(0.0, 1.0, 0.0),
        radius: 0.5,
    };
    let size = 16;
    let mut desc = common::ball_over_floor(glass, ball, size);
    let mut light =
        caustic_core::material::Material::new("light", caustic_core::material::Bsdf::BLACK);
    light.emission = Color::splat(10.0);
    desc.materials.push(light);
    // A square 0.8 across at (-4, 5, 0), facing the ball.
    let (c, u, v) = (
        glam::Vec3::new(-4.0, 5.0, 0.0),
        glam::Vec3::new(0.4, 0.4, 0.0) / 2f32.sqrt(),
        glam::Vec3::new(0.0, 0.0, 0.4),
    );
    let corners = [c - u - v, c + u - v, c + u + v, c - u + v].map(|p| p.to_array());
    desc.objects.push(common::object(
        "light",
        common::quad(corners, [1.0, -1.0, 0.0]),
        2,
    ));
    let radius = 0.05;
    let photon = &mut desc.render.photon;
    photon.global_photons = 20_000;
    photon.caustic_photons = 100_000;
    photon.caustic_radius = Some(radius);
    let rect = floor_rect(&desc, [0, 0, size, size]);

    let (pt, pt_se) = image_mean(&desc, IntegratorKind::Path, 4096, 4);
    let (pm, pm_se) = image_mean(&desc, IntegratorKind::Photon, 4, 8);
    let scene = Scene::build(&desc);
    let maps = PhotonMaps::build(&scene, &desc.render.photon, 500);
    let reach = 1.0 + caustic_core::integrator::photon::gather::CAUSTIC_REACH;
    let (bias, bias_se) = edge_bias(maps.caustic.items(), rect, reach * radius, 0.5 / PI as f64);
    assert_within_budget(
        "caustic",
        (pt, pt_se),
        (pm, pm_se),
        (bias, bias_se),
        &format!("{} caustic photons", maps.caustic.len()),
    );
}

/// Asserts that the photon estimate `pm` agrees with the path tracer's `pt` within four
/// standard errors of their difference plus the edge-bias budget (the measured bias and
/// four of its standard errors), after printing both.
fn assert_within_budget(
    what: &str,
    (pt, pt_se): (f64, f64),
    (pm, pm_se): (f64, f64),
    (bias, bias_se): (f64, f64),
    extra: &str,
) {
    let budget = bias.abs() + 4.0 * bias_se;
    let sigma = pt_se.hypot(pm_se);
    eprintln!(
        "{what}: path {pt:.5} +- {pt_se:.1e}, photon {pm:.5} +- {pm_se:.1e}: {:+.2} %, \
         {:.1} sigma; edge bias {bias:.1e} +- {bias_se:.1e}; {extra}",
        100.0 * (pm / pt - 1.0),
        (pm - pt) / sigma,
    );
    assert!(
        (pm - pt).abs() <= 4.0 * sigma + budget,
        "{what}: photon {pm:.5} +- {pm_se:.1e} vs path {pt:.5} +- {pt_se:.1e}: {:.1} sigma, \
         budget {budget:.2e}",
        (pm - pt) / sigma
    );
}

// ---------------------------------------------------------------------------------------
// The k-nearest estimate

/// Photons uniform on a plane, of density `lambda`: the k-nearest irradiance estimate must
/// average `lambda` (times the photons' power, 1). Dividing k photons by the area of the
/// k-th one's disc averages lambda k / (k - 1) (pi lambda r_k^2 is Gamma(k) distributed, the
/// mean of its inverse 1 / (k - 1)), +33 % at k = 4; leaving out the photon on the rim,
/// whose distance sets the disc, makes it exact for any filter: given r_k the other k - 1
/// are uniform in the disc. Queries 4 apart, 5 disc radii: nearly independent, so the
/// standard error is that of their mean.
#[test]
fn the_k_nearest_estimate_of_a_uniform_density_is_unbiased() {
    use caustic_core::desc::PhotonFilter;
    use caustic_core::integrator::photon::estimate;
    let scene = Scene::build(&common::lit_plane([0.5; 3], Vec::new()));
    let (half, n) = (50.0f32, 40_000u32);
    let lambda = n as f64 / (4.0 * (half * half) as f64);
    for (k, filter) in [
        (4usize, PhotonFilter::Box),
        (8, PhotonFilter::Box),
        (4, PhotonFilter::Cone),
    ] {
        let mut values = Vec::new();
        for map in 0..8u64 {
            let mut state = caustic_core::sampling::mix64(map + 17);
            let mut next = || {
                state = caustic_core::sampling::mix64(state.wrapping_add(0x9e37_79b9_7f4a_7c15));
                (state >> 40) as f32 / (1u64 << 24) as f32
            };
            let photons: Vec<Photon> = (0..n)
                .map(|_| {
                    let p = Vec3A::new(
                        (2.0 * next() - 1.0) * half,
                        0.0,
                        (2.0 * next() - 1.0) * half,
                    );
                    Photon::new(p, Color::ONE, Vec3A::Y, Vec3A::Y, PhotonKind::Global)
                })
                .collect();
            let tree = KdTree::build(photons);
            let mut heap = KnnHeap::new(k);
            for i in 0..20 {
                for j in 0..20 {
                    let p = Vec3A::new(-38.0 + 4.0 * i as f32, 0.0, -38.0 + 4.0 * j as f32);
                    let (e, _) =
                        estimate::irradiance(&scene, &tree, &mut heap, p, Vec3A::Y, 100.0, filter);
                    values.push(e.r() as f64);
                }
            }
        }
        let m = values.len() as f64;
        let mean = values.iter().sum::<f64>() / m;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0);
        let se = (var / m).sqrt();
        eprintln!(
            "k {k} {filter:?}: {mean:.4} +- {se:.4} for density {lambda:.4} ({:+.1} %, {:.1} \
             standard errors)",
            100.0 * (mean / lambda - 1.0),
            (mean - lambda) / se
        );
        assert!(
            (mean - lambda).abs() <= 4.0 * se,
            "k {k} {filter:?}: mean estimate {mean:.4} +- {se:.4}, density {lambda:.4}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Interrupts

/// A photon pass whose stop flag is raised (before it starts, or while it traces) returns
/// `None` within a fraction of the time the whole pass takes.
#[test]
fn a_raised_stop_flag_ends_the_photon_pass_promptly() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};
    let mut desc = common::cornell(true, 8, 8);
    // Millions of photons: many seconds of tracing in a debug build.
    desc.render.photon.global_photons = 5_000_000;
    desc.render.photon.caustic_photons = 5_000_000;
    let scene = Scene::build(&desc);
    let settings = &desc.render.photon;

    let raised = AtomicBool::new(true);
    let start = Instant::now();
    assert!(PhotonMaps::build_until(&scene, settings, 1, &raised).is_none());
    assert!(
        start.elapsed() < Duration::from_millis(500),
        "{:?}",
        start.elapsed()
    );

    let stop = AtomicBool::new(false);
    let (maps, after_signal) = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(200));
            stop.store(true, Ordering::Relaxed);
        });
        let maps = PhotonMaps::build_until(&scene, settings, 1, &stop);
        (maps, start.elapsed())
    });
    assert!(maps.is_none());
    // The flag went up ~0.7 s after `start`; a chunk of 2048 photons takes milliseconds.
    assert!(
        after_signal < Duration::from_millis(500 + 200 + 1000),
        "{after_signal:?}"
    );
}
