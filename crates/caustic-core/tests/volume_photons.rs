//! Volume photon maps (Jensen & Christensen 1998) against the volumetric path tracer and
//! answers known in closed form, with scenes built in code:
//!
//! - a fog-filled Cornell box: the photon mapper's image agrees with the path tracer's
//!   (mean and each quarter within 2 %), with the beam estimate and with ray marching,
//!   which agree with each other;
//! - its error against the path tracer falls from N to 8N photons;
//! - a purely absorbing medium: a camera ray through a slab sees exp(-sigma_a d) exactly,
//!   and the direct photons that reach a floor through absorbing fog carry the power
//!   that the integral of exp(-sigma_a r) cos / r^2 over the floor gives;
//! - a render with media is the same on one thread and on several;
//! - power bookkeeping in an infinite medium: the photons stored per emitted photon and
//!   their power per channel are what the geometric series of scatterings gives
//!   (chromatic coefficients, so the per-channel flight weights are tested).
//!
//! # Tolerances
//!
//! Photon mapping is consistent, not unbiased: its agreement with the path tracer is a
//! relative bound (2 %) to which the path tracer's own standard error (from independent
//! seeds) is added at 4.5 sigma; each test also requires that standard error to be small.
//! The bookkeeping tests are unbiased estimates: 4.5 standard errors from batches of
//! independent seeds.

#![allow(clippy::needless_range_loop)] // channel loops read best with the index

mod common;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, MediumDesc, SceneDesc, VolumeEstimate};
use caustic_core::film::Film;
use caustic_core::geometry::Ray;
use caustic_core::integrator::photon::emit;
use caustic_core::integrator::photon::store::PhotonKind;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::material::{Bsdf, Material};
use caustic_core::medium::{Homogeneous, Medium};
use caustic_core::render::{RenderRequest, render};
use caustic_core::sampling::Sampler;
use caustic_core::world::Scene;
use common::{object, point_light, quad};
use glam::{Vec3, Vec3A};

const K_SIGMA: f64 = 4.5;
/// Image size of the box renders.
const W: u32 = 24;

fn fog(sigma_a: [f32; 3], sigma_s: [f32; 3], g: f32) -> MediumDesc {
    MediumDesc {
        name: "fog".into(),
        medium: Medium::Homogeneous(Homogeneous::new(sigma_a.into(), sigma_s.into(), g)),
    }
}

/// cornell-diffuse filled with fog (the scene's medium, outside the box too).
fn foggy_box() -> SceneDesc {
    let mut desc = common::cornell(false, W, W);
    desc.media = vec![fog([0.05; 3], [0.3, 0.25, 0.2], 0.3)];
    desc.medium = Some(0);
    desc.render.photon.caustic_photons = 0;
    desc.render.photon.global_photons = 40_000;
    desc.render.path.max_depth = None;
    desc
}

/// The image of `desc` by `kind` at `spp` samples with `seed`: per quarter and overall
/// mean luminance-like sums (the channels' sum).
fn render_regions(desc: &SceneDesc, kind: IntegratorKind, spp: u32, seed: u64) -> [f64; 5] {
    let mut desc = desc.clone();
    desc.render.integrator = kind;
    desc.render.seed = seed;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, kind).unwrap();
    let mut film = Film::new(W, W);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: None,
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    regions(&film)
}

/// Mean of the channel sums over each quarter of the film (row-major) and over it all.
fn regions(film: &Film) -> [f64; 5] {
    let mut out = [0.0f64; 5];
    let h = W / 2;
    for y in 0..W {
        for x in 0..W {
            let v: f64 = film.pixel_f64(x, y).iter().sum();
            out[((y / h) * 2 + x / h) as usize] += v / (h * h) as f64;
            out[4] += v / (W * W) as f64;
        }
    }
    out
}

/// Mean and standard error over `runs`.
fn mean_se(runs: &[[f64; 5]]) -> ([f64; 5], [f64; 5]) {
    let n = runs.len() as f64;
    let mean: [f64; 5] = std::array::from_fn(|i| runs.iter().map(|r| r[i]).sum::<f64>() / n);
    let se = std::array::from_fn(|i| {
        let var = runs.iter().map(|r| (r[i] - mean[i]).powi(2)).sum::<f64>() / (n - 1.0);
        (var / n).sqrt()
    });
    (mean, se)
}

/// The path tracer's image regions of the foggy box: mean and standard error over seeds
/// (computed once for the tests that share it).
fn path_reference(desc: &SceneDesc) -> ([f64; 5], [f64; 5]) {
    static REFERENCE: std::sync::OnceLock<([f64; 5], [f64; 5])> = std::sync::OnceLock::new();
    *REFERENCE.get_or_init(|| {
        let runs: Vec<[f64; 5]> = (0..8)
            .map(|s| render_regions(desc, IntegratorKind::Path, 512, 100 + s))
            .collect();
        let (mean, se) = mean_se(&runs);
        for i in 0..5 {
            assert!(
                se[i] < 0.008 * mean[i],
                "reference too noisy: {se:?} of {mean:?}"
            );
        }
        (mean, se)
    })
}

/// Relative error of each region against the reference.
fn relative_errors(got: &[f64; 5], want: &[f64; 5]) -> [f64; 5] {
    std::array::from_fn(|i| got[i] / want[i] - 1.0)
}

#[test]
fn volume_photon_mapping_agrees_with_the_volumetric_path_tracer_in_a_foggy_box() {
    let desc = foggy_box();
    let (want, se) = path_reference(&desc);
    let mut images = Vec::new();
    for estimate in [VolumeEstimate::Beam, VolumeEstimate::March] {
        let mut d = desc.clone();
        d.render.photon.volume.estimate = estimate;
        let got = render_regions(&d, IntegratorKind::Photon, 16, 1);
        let err = relative_errors(&got, &want);
        for i in 0..5 {
            let bound = 0.02 + K_SIGMA * se[i] / want[i];
            assert!(
                err[i].abs() < bound,
                "{estimate:?}: region {i}: {} vs path {} ({:+.2} %, bound {:.2} %)",
                got[i],
                want[i],
                100.0 * err[i],
                100.0 * bound
            );
        }
        images.push(got);
    }
    // The two estimates read the same photons: they agree more closely still.
    let err = relative_errors(&images[0], &images[1]);
    assert!(
        err.iter().all(|e| e.abs() < 0.015),
        "beam against march: {err:?}"
    );
    // A test that could fail: the fog matters (the box without it is brighter).
    let mut clear = desc.clone();
    clear.media.clear();
    clear.medium = None;
    let clear = render_regions(&clear, IntegratorKind::Photon, 4, 1);
    assert!(clear[4] > 1.1 * want[4], "{clear:?} vs {want:?}");
}

#[test]
fn the_error_against_the_path_tracer_falls_with_the_photon_count() {
    let desc = foggy_box();
    let (want, se) = path_reference(&desc);
    let rms = |n: u32| {
        let mut d = desc.clone();
        d.render.photon.global_photons = n;
        // Few volume neighbours: the estimate's noise, which more photons reduce, shows.
        d.render.photon.volume.k = 8;
        let got = render_regions(&d, IntegratorKind::Photon, 8, 3);
        let err = relative_errors(&got, &want);
        (err.iter().map(|e| e * e).sum::<f64>() / 5.0).sqrt()
    };
    let (coarse, fine) = (rms(1_500), rms(12_000));
    // The reference's own error is the floor both share.
    let floor = (se
        .iter()
        .zip(&want)
        .map(|(s, w)| (s / w).powi(2))
        .sum::<f64>()
        / 5.0)
        .sqrt();
    assert!(
        fine + 2.0 * floor < coarse,
        "rms error {coarse:.4} with N photons, {fine:.4} with 8N (reference's {floor:.4})"
    );
}

#[test]
fn a_render_with_media_is_the_same_on_any_number_of_threads() {
    let mut desc = foggy_box();
    desc.render.photon.global_photons = 5_000;
    desc.render.photon.caustic_photons = 5_000;
    desc.render.integrator = IntegratorKind::Photon;
    let film = |threads: usize, estimate: VolumeEstimate| {
        let mut d = desc.clone();
        d.render.photon.volume.estimate = estimate;
        let scene = Scene::build(&d);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let integrator = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
            let mut film = Film::new(W, W);
            let request = RenderRequest {
                spp: 2,
                samples: 0..2,
                seed: 5,
                threads: Some(threads),
            };
            render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
            film.to_rgb_f32()
        })
    };
    for estimate in [VolumeEstimate::Beam, VolumeEstimate::March] {
        let one = film(1, estimate);
        assert!(one.iter().any(|&v| v > 0.0));
        assert!(one == film(3, estimate), "{estimate:?}");
    }
}

#[test]
fn a_camera_ray_through_an_absorbing_slab_sees_its_transmittance() {
    let (sa, d) = ([0.3f32, 0.6, 0.1], 2.0f32);
    let mut desc = SceneDesc {
        materials: vec![Material::boundary("slab", 0)],
        objects: common_slab(),
        media: vec![fog(sa, [0.0; 3], 0.0)],
        background: Color::ONE,
        ..Default::default()
    };
    desc.render.photon.global_photons = 1000;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
    let mut stats = TraceStats::default();
    for i in 0..16 {
        let mut sampler = Sampler::new(1, i, 0, 1);
        let dir = Vec3A::new(0.02 * i as f32, -0.01 * i as f32, 1.0);
        let ray = Ray::new(Vec3A::ZERO, dir);
        let l = integrator.li(&scene, &ray, &mut sampler, &mut stats);
        // The slab z in [1, 3] along a slanted ray.
        let path = d * dir.length() / dir.z;
        for c in 0..3 {
            let want = (-sa[c] * path).exp();
            let got = l.to_array()[c];
            assert!((got - want).abs() < 1e-4 * want, "{c}: {got} vs {want}");
        }
    }
}

/// The six faces of the slab z in [1, 3], wide in x and y, facing outwards, in material 0.
fn common_slab() -> Vec<caustic_core::desc::ObjectDesc> {
    let (x0, x1, y0, y1, z0, z1) = (-50.0, 50.0, -50.0, 50.0, 1.0, 3.0);
    let faces = [
        (
            [[x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]],
            [0., 0., -1.],
        ),
        (
            [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1]],
            [0., 0., 1.],
        ),
        (
            [[x0, y0, z0], [x0, y1, z0], [x0, y1, z1], [x0, y0, z1]],
            [-1., 0., 0.],
        ),
        (
            [[x1, y0, z0], [x1, y1, z0], [x1, y1, z1], [x1, y0, z1]],
            [1., 0., 0.],
        ),
        (
            [[x0, y0, z0], [x1, y0, z0], [x1, y0, z1], [x0, y0, z1]],
            [0., -1., 0.],
        ),
        (
            [[x0, y1, z0], [x1, y1, z0], [x1, y1, z1], [x0, y1, z1]],
            [0., 1., 0.],
        ),
    ];
    faces
        .into_iter()
        .enumerate()
        .map(|(i, (c, f))| object(&format!("face {i}"), quad(c, f), 0))
        .collect()
}

#[test]
fn direct_photons_reach_a_floor_through_absorbing_fog_with_the_right_power() {
    // A point light of intensity I at height h over a square floor of half-width a, in
    // fog that only absorbs: the power reaching the floor is
    // I * integral of h / r^3 exp(-sigma r) over the floor.
    let (h, a, sigma, intensity) = (1.0f64, 2.0f64, [0.4f64, 1.0, 0.1], 3.0f64);
    let mut desc = SceneDesc {
        materials: vec![common::diffuse("floor", [0.5; 3])],
        objects: vec![object(
            "floor",
            quad(
                [
                    [-a as f32, 0., -a as f32],
                    [a as f32, 0., -a as f32],
                    [a as f32, 0., a as f32],
                    [-a as f32, 0., a as f32],
                ],
                [0., 1., 0.],
            ),
            0,
        )],
        point_lights: vec![point_light([0.0, h as f32, 0.0], [intensity as f32; 3])],
        media: vec![fog(sigma.map(|s| s as f32), [0.0; 3], 0.0)],
        medium: Some(0),
        ..Default::default()
    };
    desc.camera.eye = Vec3::new(0.0, 1.0, 5.0);
    desc.camera.look_at = Vec3::ZERO;
    let scene = Scene::build(&desc);
    // Midpoint quadrature over the floor.
    let n = 800;
    let mut want = [0.0f64; 3];
    let cell = 2.0 * a / n as f64;
    for i in 0..n {
        for j in 0..n {
            let x = -a + (i as f64 + 0.5) * cell;
            let z = -a + (j as f64 + 0.5) * cell;
            let r = (x * x + z * z + h * h).sqrt();
            for c in 0..3 {
                want[c] += intensity * h / r.powi(3) * (-sigma[c] * r).exp() * cell * cell;
            }
        }
    }
    // Independent seeds give the standard error of the total.
    let runs: Vec<[f64; 5]> = (0..8)
        .map(|seed| {
            let e = emit::emit(&scene, seed, 20_000, 0, 1, 1, false);
            let mut sum = [0.0f64; 5];
            for ph in e
                .visibility
                .iter()
                .filter(|p| p.kind() == PhotonKind::Direct)
            {
                for c in 0..3 {
                    sum[c] += ph.power()[c] as f64;
                }
            }
            sum
        })
        .collect();
    let (mean, se) = mean_se(&runs);
    for c in 0..3 {
        assert!(se[c] < 0.01 * want[c], "{se:?}");
        assert!(
            (mean[c] - want[c]).abs() < K_SIGMA * se[c],
            "channel {c}: photons carry {} W, the integral gives {} (se {})",
            mean[c],
            want[c],
            se[c]
        );
        // Without the fog's absorption the floor would get visibly more.
        let clear = intensity * 4.0 * (a * a / (h * (2.0 * a * a + h * h).sqrt())).atan();
        assert!(clear > want[c] + 10.0 * se[c]);
    }
}

/// Means and standard errors over seeds of what the photons of a point light in an
/// unbounded medium store: power per channel, then photons per emitted photon.
fn infinite_medium(sigma_a: [f32; 3], sigma_s: [f32; 3]) -> ([f64; 5], [f64; 5]) {
    let desc = SceneDesc {
        // A black speck far away gives the scene its bounds; no photon gets there.
        materials: vec![Material::new("black", Bsdf::BLACK)],
        objects: vec![object(
            "speck",
            quad(
                [
                    [1e4, 1e4, 1e4],
                    [1e4 + 1.0, 1e4, 1e4],
                    [1e4 + 1.0, 1e4 + 1.0, 1e4],
                    [1e4, 1e4 + 1.0, 1e4],
                ],
                [0., 0., 1.],
            ),
            0,
        )],
        point_lights: vec![point_light([0.0; 3], [1.0; 3])],
        media: vec![fog(sigma_a, sigma_s, 0.5)],
        medium: Some(0),
        ..Default::default()
    };
    let scene = Scene::build(&desc);
    let n = 20_000u64;
    let runs: Vec<[f64; 5]> = (0..8)
        .map(|seed| {
            let e = emit::emit(&scene, seed, n, 0, 1, 1, false);
            assert!(e.global.is_empty() && e.visibility.is_empty());
            let mut sum = [0.0f64; 5];
            for ph in &e.volume {
                for c in 0..3 {
                    sum[c] += ph.power()[c] as f64;
                }
            }
            sum[3] = e.volume.len() as f64 / n as f64;
            sum
        })
        .collect();
    mean_se(&runs)
}

#[test]
fn stored_volume_power_in_an_infinite_medium_follows_the_series_of_scatterings() {
    // A point light (4 pi W) in an unbounded homogeneous medium of albedo a per channel:
    // every photon collides; the n-th collision happens with probability a^(n-1) and
    // stores (from the second on: the first is direct light) power Phi a. So
    // Phi a^2 / (1 - a) is stored per channel. Chromatic extinction makes the flights'
    // per-channel weights (one channel sampled, weighted against all three) matter.
    let phi = 4.0 * std::f64::consts::PI;
    let (sigma_a, sigma_s) = ([0.2f32, 0.6, 0.4], [0.8f32, 0.9, 0.3]);
    let (mean, se) = infinite_medium(sigma_a, sigma_s);
    for c in 0..3 {
        let a = sigma_s[c] as f64 / (sigma_s[c] + sigma_a[c]) as f64;
        let want = phi * a * a / (1.0 - a);
        assert!(se[c] < 0.02 * want, "{se:?} of {want}");
        assert!(
            (mean[c] - want).abs() < K_SIGMA * se[c],
            "channel {c}: {} W stored, the series gives {want} (se {})",
            mean[c],
            se[c]
        );
        // A wrong weight (the hero channel's alone, or none) is far off.
        assert!((phi * a / (1.0 - a) - want).abs() > 10.0 * se[c]);
    }
    // Grey extinction: the collision weight is the albedo per channel, Russian roulette
    // keeps a photon with the largest, a_max; the photons stored per photon are
    // a_max / (1 - a_max), the mean number of scatterings less the first.
    let (sigma_a, sigma_s) = ([0.1f32, 0.3, 0.5], [0.9f32, 0.7, 0.5]);
    let (mean, se) = infinite_medium(sigma_a, sigma_s);
    let a_max = 0.9;
    let want = a_max / (1.0 - a_max);
    assert!(se[3] < 0.02 * want, "{se:?}");
    assert!(
        (mean[3] - want).abs() < K_SIGMA * se[3],
        "{} photons stored per photon, the series gives {want} (se {})",
        mean[3],
        se[3]
    );
    for c in 0..3 {
        let a = sigma_s[c] as f64;
        let want = phi * a * a / (1.0 - a);
        assert!(
            (mean[c] - want).abs() < K_SIGMA * se[c],
            "channel {c}: {} vs {want}",
            mean[c]
        );
    }
}
