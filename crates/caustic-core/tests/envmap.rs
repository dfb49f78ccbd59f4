//! Environment maps: the map's sampling against its pdf (chi-square), the pdf's and the
//! radiance's integrals over the sphere, the orientation (Mitsuba's mapping), the
//! integrators against quadrature and against each other under a non-uniform map, the
//! variance that importance sampling saves, and the scene file's errors.
//!
//! Monte Carlo checks draw independent samples (a new seed each) and accept
//! `|mean - expected| < 5 SE`, SE from the samples; each such test also shows that a wrong
//! answer at hand (a rotated map, a pdf off by a few per cent) would fail it.

mod common;

use caustic_core::Color;
use caustic_core::desc::{EnvironmentDesc, IntegratorKind, PhotonSettings, SceneDesc, ShapeDesc};
use caustic_core::envmap::{EnvironmentMap, luminance};
use caustic_core::geometry::Ray;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::sampling::{Sampler, mix64};
use caustic_core::world::Scene;
use glam::{Mat3A, Vec2, Vec3, Vec3A};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f32::consts::{PI, TAU};
use std::path::PathBuf;

// ---------------------------------------------------------------------------------------
// Helpers

/// A uniform float in [0, 1) from a counter-based hash.
fn unit(key: u64) -> f32 {
    (mix64(key) >> 40) as f32 / (1u64 << 24) as f32
}

fn u2(i: u64, key: u64) -> Vec2 {
    Vec2::new(
        unit(i ^ key),
        unit(i.wrapping_mul(0x9e37_79b9) ^ key ^ 0x55),
    )
}

/// Mean and standard error of `values`.
fn mean_se(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// A non-uniform map: a smooth colour gradient over the sphere and one hot texel.
fn test_texels(w: u32, h: u32) -> Vec<f32> {
    let mut rgb = Vec::with_capacity((3 * w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = (x as f32 / w as f32, y as f32 / h as f32);
            let hot = if (x, y) == (w / 3, h / 3) { 40.0 } else { 0.0 };
            rgb.extend_from_slice(&[
                0.2 + 1.5 * fx + hot,
                0.3 + 0.8 * (1.0 - fy) + 0.5 * hot,
                0.1 + 0.4 * fy * fx,
            ]);
        }
    }
    rgb
}

fn env_desc(w: u32, h: u32, rgb: Vec<f32>, to_world: [[f32; 3]; 3]) -> EnvironmentDesc {
    EnvironmentDesc {
        width: w,
        height: h,
        rgb: std::sync::Arc::new(rgb),
        scale: 1.0,
        to_world,
    }
}

fn map_of(e: &EnvironmentDesc) -> EnvironmentMap {
    let m = Mat3A::from_cols_array_2d(&e.to_world).transpose();
    EnvironmentMap::new(e.width, e.height, &e.rgb, e.scale, m)
}

/// A tilted rotation (about y, then about x), row-major.
fn tilted() -> [[f32; 3]; 3] {
    let ry = glam::Mat3::from_rotation_y(0.7);
    let rx = glam::Mat3::from_rotation_x(-0.4);
    (rx * ry).transpose().to_cols_array_2d()
}

/// A unit direction from spherical angles about +y: theta from +y, phi in the x-z plane.
fn sphere_dir(theta: f32, phi: f32) -> Vec3A {
    Vec3A::new(
        theta.sin() * phi.cos(),
        theta.cos(),
        theta.sin() * phi.sin(),
    )
}

/// The integral of `f` over the sphere by the midpoint rule on an `n x 2n` grid.
fn sphere_quadrature(n: usize, f: impl Fn(Vec3A) -> [f64; 3]) -> [f64; 3] {
    let mut sum = [0.0f64; 3];
    let (dt, dp) = (PI as f64 / n as f64, TAU as f64 / (2 * n) as f64);
    for i in 0..n {
        let theta = (i as f64 + 0.5) * dt;
        let weight = theta.sin() * dt * dp;
        for j in 0..2 * n {
            let phi = (j as f64 + 0.5) * dp;
            let v = f(sphere_dir(theta as f32, phi as f32));
            for c in 0..3 {
                sum[c] += v[c] * weight;
            }
        }
    }
    sum
}

fn rgb64(c: Color) -> [f64; 3] {
    [c.r() as f64, c.g() as f64, c.b() as f64]
}

/// A diffuse sphere of albedo `albedo` (radius 1 at the origin) under `env`.
fn sphere_scene(albedo: f32, env: EnvironmentDesc) -> SceneDesc {
    SceneDesc {
        materials: vec![common::diffuse("ball", [albedo; 3])],
        objects: vec![common::object(
            "ball",
            ShapeDesc::Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
            },
            0,
        )],
        environment: Some(env),
        ..Default::default()
    }
}

/// The ray that hits the unit sphere at the origin at its point of normal `n`.
fn ray_at(n: Vec3A) -> Ray {
    Ray::new(n * 4.0, -n)
}

/// `samples` independent estimates of the radiance along `ray`.
fn estimates(
    scene: &Scene,
    integrator: &Integrator,
    ray: &Ray,
    samples: u64,
    seed: u64,
) -> Vec<f64> {
    let mut stats = TraceStats::default();
    (0..samples)
        .map(|s| {
            let mut sampler = Sampler::new(mix64(seed ^ s), 0, 0, 1);
            let l = integrator.li(scene, ray, &mut sampler, &mut stats);
            l.to_array().iter().map(|&v| v as f64).sum::<f64>() / 3.0
        })
        .collect()
}

/// The exact radiance leaving a convex diffuse surface of normal `n` under `map`:
/// albedo / pi times the cosine-weighted integral of the map over the hemisphere.
fn diffuse_reference(map: &EnvironmentMap, albedo: f64, n: Vec3A) -> f64 {
    let e = sphere_quadrature(300, |w| {
        let cos = w.dot(n).max(0.0) as f64;
        if cos == 0.0 {
            return [0.0; 3];
        }
        let l = rgb64(map.radiance(w));
        [l[0] * cos, l[1] * cos, l[2] * cos]
    });
    albedo / std::f64::consts::PI * (e[0] + e[1] + e[2]) / 3.0
}

fn chi2_p_value(observed: &[u64], expected: &[f64]) -> f64 {
    // Pool cells expecting fewer than 5 samples.
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let (mut cells, mut po, mut pe) = (Vec::new(), 0.0, 0.0);
    for &i in &order {
        po += observed[i] as f64;
        pe += expected[i];
        if pe >= 5.0 {
            cells.push((po, pe));
            (po, pe) = (0.0, 0.0);
        }
    }
    if let Some(last) = cells.last_mut() {
        last.0 += po;
        last.1 += pe;
    }
    let stat: f64 = cells.iter().map(|(o, e)| (o - e) * (o - e) / e).sum();
    let dof = (cells.len() - 1) as f64;
    1.0 - ChiSquared::new(dof).unwrap().cdf(stat)
}

// ---------------------------------------------------------------------------------------
// The map and its sampling

/// Directions drawn from a rotated, non-uniform map fall in its cells as the pdf says: the
/// expected count of a cell is `N` times the integral of `pdf` over it (midpoint rule in
/// (u, v) with the solid-angle Jacobian `2 pi^2 sin theta`, exact for a density constant
/// per cell). A pdf 5 % off in half of the cells is rejected by the same harness.
#[test]
fn sampling_follows_the_pdf() {
    let (w, h) = (16u32, 9u32);
    let desc = env_desc(w, h, test_texels(w, h), tilted());
    let map = map_of(&desc);
    let (cols, rows) = (w as usize, (h - 1) as usize);
    let cell_of = |uv: Vec2| {
        let mut u = uv.x - 0.5 / w as f32;
        if u < 0.0 {
            u += 1.0;
        }
        let i = ((u * cols as f32) as usize).min(cols - 1);
        let j = ((uv.y * rows as f32) as usize).min(rows - 1);
        j * cols + i
    };
    let n = 200_000u64;
    let mut observed = vec![0u64; cols * rows];
    let mut lost = 0;
    for i in 0..n {
        match map.sample(u2(i, 0x1234)) {
            Some((dir, _, _)) => observed[cell_of(map.uv_of(dir))] += 1,
            None => lost += 1,
        }
    }
    assert_eq!(lost, 0, "samples lost");
    let sub = 4;
    let mut expected = vec![0.0f64; cols * rows];
    for j in 0..rows {
        for i in 0..cols {
            let mut mass = 0.0f64;
            for a in 0..sub {
                for b in 0..sub {
                    let cu = (i as f32 + (a as f32 + 0.5) / sub as f32) / cols as f32;
                    let v = (j as f32 + (b as f32 + 0.5) / sub as f32) / rows as f32;
                    let u = (cu + 0.5 / w as f32).fract();
                    let (dir, sin_theta) = map.direction_of(Vec2::new(u, v));
                    mass += (map.pdf(dir) * 2.0 * PI * PI * sin_theta) as f64
                        / (cols * rows * sub * sub) as f64;
                }
            }
            expected[j * cols + i] = mass * n as f64;
        }
    }
    let total: f64 = expected.iter().sum();
    assert!(
        (total / n as f64 - 1.0).abs() < 1e-3,
        "cell masses sum to {}",
        total / n as f64
    );
    let p = chi2_p_value(&observed, &expected);
    assert!(
        p > 1e-5,
        "chi-square p = {p:.2e}: the samples do not follow the pdf"
    );
    // Negative control: 5 % more in every other cell, less in the rest.
    let wrong: Vec<f64> = expected
        .iter()
        .enumerate()
        .map(|(k, e)| e * if k % 2 == 0 { 1.05 } else { 0.95 })
        .collect();
    let scale = total / wrong.iter().sum::<f64>();
    let wrong: Vec<f64> = wrong.iter().map(|e| e * scale).collect();
    let p = chi2_p_value(&observed, &wrong);
    assert!(p < 1e-5, "the harness accepted a pdf 5 % off (p = {p:.2e})");
}

/// The pdf integrates to 1 over the sphere (quadrature in world angles, independent of the
/// map's own parametrisation); the density a sample reports is `pdf` of its direction;
/// and the radiance's integral (the light's power over pi R^2) is the quadrature's.
#[test]
fn pdf_and_radiance_integrate_over_the_sphere() {
    let (w, h) = (16u32, 9u32);
    let map = map_of(&env_desc(w, h, test_texels(w, h), tilted()));
    let total = sphere_quadrature(600, |d| [map.pdf(d) as f64; 3])[0];
    assert!((total - 1.0).abs() < 0.01, "the pdf integrates to {total}");

    let mut mismatched = 0;
    for i in 0..2000 {
        let (dir, l, pdf) = map.sample(u2(i, 77)).expect("a sample");
        let again = map.pdf(dir);
        if (again / pdf - 1.0).abs() > 1e-3 {
            mismatched += 1;
        }
        let l2 = map.radiance(dir);
        assert!((l - l2).abs().max_element() <= 1e-3 * l2.max_element().max(1.0));
    }
    // Only samples on a cell's edge may round into the neighbouring cell.
    assert!(
        mismatched < 10,
        "{mismatched} of 2000 samples report another pdf"
    );

    let quad = sphere_quadrature(600, |d| rgb64(map.radiance(d)));
    let integral = map.radiance_integral();
    for c in 0..3 {
        let got = integral[c] as f64;
        assert!(
            (got / quad[c] - 1.0).abs() < 0.01,
            "channel {c}: radiance integral {got} vs quadrature {}",
            quad[c]
        );
    }
    // The constant map: exactly 4 pi L.
    let one = EnvironmentMap::constant(Color::splat(2.0));
    assert!((one.radiance_integral().g() / (8.0 * PI) - 1.0).abs() < 1e-5);
}

/// One bright texel: importance sampling estimates the map's integral with far less
/// variance than uniform sphere sampling (the same number of samples, both unbiased).
#[test]
fn a_bright_texel_is_sampled_far_better_than_uniformly() {
    let (w, h) = (64u32, 33u32);
    let mut rgb = vec![0.01f32; (3 * w * h) as usize];
    let t = (20 * w + 40) as usize * 3;
    rgb[t..t + 3].copy_from_slice(&[1000.0, 1000.0, 1000.0]);
    let map = map_of(&env_desc(w, h, rgb, EnvironmentDesc::rotation_y(0.0)));
    let exact = luminance(map.radiance_integral()) as f64;
    let n = 100_000u64;
    let importance: Vec<f64> = (0..n)
        .map(|i| {
            let (_, l, pdf) = map.sample(u2(i, 5)).expect("a sample");
            luminance(l) as f64 / pdf as f64
        })
        .collect();
    let uniform: Vec<f64> = (0..n)
        .map(|i| {
            let d = caustic_core::sampling::uniform_sphere(u2(i, 6));
            luminance(map.radiance(d)) as f64 * 4.0 * std::f64::consts::PI
        })
        .collect();
    let (mi, si) = mean_se(&importance);
    let (mu, su) = mean_se(&uniform);
    eprintln!("integral {exact:.3}: importance {mi:.3} +- {si:.3}, uniform {mu:.3} +- {su:.3}");
    assert!(
        (mi - exact).abs() < 5.0 * si + 1e-3 * exact,
        "importance {mi} vs {exact}"
    );
    assert!((mu - exact).abs() < 5.0 * su, "uniform {mu} vs {exact}");
    let ratio = (su / si).powi(2);
    assert!(ratio > 100.0, "variance ratio only {ratio:.1}");
}

/// Mitsuba's mapping: the top row is +y, the bottom -y, the middle column (u = 1/2) looks
/// along +z and u = 1/4 along +x; a texel's centre is at the direction of the formula
/// `(sin phi sin theta, cos theta, -cos phi sin theta)`, phi = 2 pi (x + 1/2) / W, theta =
/// pi y / (H - 1); `rotate_y` turns it about +y by the right-hand rule.
#[test]
fn the_orientation_is_mitsubas() {
    let (w, h) = (8u32, 5u32);
    // Texel (x, y) has radiance (x, y, 1).
    let rgb: Vec<f32> = (0..h)
        .flat_map(|y| (0..w).flat_map(move |x| [x as f32, y as f32, 1.0]))
        .collect();
    let map = map_of(&env_desc(
        w,
        h,
        rgb.clone(),
        EnvironmentDesc::rotation_y(0.0),
    ));
    let close = |a: Color, b: Color| (a - b).abs().max_element() < 1e-4;
    // Straight up reads row 0 (green 0), straight down the last row (green 4).
    assert!(map.radiance(Vec3A::Y).g().abs() < 1e-5);
    assert!((map.radiance(Vec3A::NEG_Y).g() - 4.0).abs() < 1e-5);
    for (x, y) in [(0u32, 1u32), (3, 2), (6, 3), (7, 1)] {
        let phi = TAU * (x as f32 + 0.5) / w as f32;
        let theta = PI * y as f32 / (h - 1) as f32;
        let d = Vec3A::new(
            phi.sin() * theta.sin(),
            theta.cos(),
            -phi.cos() * theta.sin(),
        );
        assert!(
            close(map.radiance(d), Color::new(x as f32, y as f32, 1.0)),
            "texel ({x}, {y}) along {d:?} reads {:?}",
            map.radiance(d)
        );
    }
    // u = 1/2 (between columns 3 and 4) along +z at the horizon (row 2), u = 1/4 along +x.
    assert!(close(map.radiance(Vec3A::Z), Color::new(3.5, 2.0, 1.0)));
    assert!(close(map.radiance(Vec3A::X), Color::new(1.5, 2.0, 1.0)));
    // u = 3/4 along -x (between columns 5 and 6).
    assert!(close(map.radiance(Vec3A::NEG_X), Color::new(5.5, 2.0, 1.0)));
    // Rotated by 90 degrees about +y, what looked along +z looks along +x.
    let turned = map_of(&env_desc(w, h, rgb, EnvironmentDesc::rotation_y(90.0)));
    assert!(close(turned.radiance(Vec3A::X), map.radiance(Vec3A::Z)));
    assert!(close(turned.radiance(Vec3A::NEG_Z), map.radiance(Vec3A::X)));
}

/// One lit texel lights the side of a diffuse sphere that faces its direction (from the
/// formula), as the path tracer renders it, and leaves the opposite side black; turned by
/// `rotate_y`, the lit side turns with it.
#[test]
fn a_lit_texel_lights_the_side_it_faces() {
    let (w, h) = (32u32, 17u32);
    let (x, y) = (5u32, 6u32);
    let mut rgb = vec![0.0f32; (3 * w * h) as usize];
    let t = (y * w + x) as usize * 3;
    rgb[t..t + 3].copy_from_slice(&[50.0, 50.0, 50.0]);
    let phi = TAU * (x as f32 + 0.5) / w as f32;
    let theta = PI * y as f32 / (h - 1) as f32;
    let d = Vec3A::new(
        phi.sin() * theta.sin(),
        theta.cos(),
        -phi.cos() * theta.sin(),
    );
    for degrees in [0.0f32, 90.0] {
        let desc = sphere_scene(
            0.5,
            env_desc(w, h, rgb.clone(), EnvironmentDesc::rotation_y(degrees)),
        );
        let scene = Scene::build(&desc);
        let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
        let facing = glam::Mat3A::from_rotation_y(degrees.to_radians()) * d;
        let lit = mean_se(&estimates(&scene, &pt, &ray_at(facing), 400, 1)).0;
        let dark = mean_se(&estimates(&scene, &pt, &ray_at(-facing), 400, 2)).0;
        let side = facing.cross(Vec3A::Y).normalize();
        let beside = mean_se(&estimates(&scene, &pt, &ray_at(side), 400, 3)).0;
        eprintln!("rotate_y {degrees}: lit {lit:.4}, beside {beside:.4}, opposite {dark:.4}");
        assert!(lit > 0.05, "the side facing the texel is not lit ({lit})");
        assert_eq!(dark, 0.0, "the far side is lit");
        assert!(
            lit > 3.0 * beside,
            "the lit side {lit} is not brighter than the side {beside}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Integrators

/// The white furnace: a constant map of radiance 1 (a 1 x 1 map, sampled by NEE with MIS)
/// around a diffuse sphere of albedo 1/2: every point of the sphere has radiance 1/2, rays
/// that miss see 1, with the path tracer and the photon mapper; Whitted sees 1 around.
#[test]
fn white_furnace_with_a_constant_map() {
    let desc = sphere_scene(
        0.5,
        env_desc(1, 1, vec![1.0; 3], EnvironmentDesc::rotation_y(0.0)),
    );
    let scene = Scene::build(&desc);
    let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let miss = Ray::new(Vec3A::new(0.0, 3.0, 4.0), Vec3A::Z);
    assert_eq!(estimates(&scene, &pt, &miss, 4, 9), vec![1.0; 4]);
    let wt = Integrator::new(&scene, IntegratorKind::Whitted).unwrap();
    assert_eq!(estimates(&scene, &wt, &miss, 1, 9), vec![1.0]);
    for (k, n) in [Vec3A::Y, Vec3A::X, Vec3A::new(0.3, -0.8, 0.52).normalize()]
        .into_iter()
        .enumerate()
    {
        let (m, se) = mean_se(&estimates(&scene, &pt, &ray_at(n), 2000, 100 + k as u64));
        assert!(
            (m - 0.5).abs() < 5.0 * se + 1e-5,
            "path: {m} +- {se} at {n:?}"
        );
        // The estimator has noise (MIS of two strategies), so the check has power.
        assert!(se > 0.0 && se < 0.01, "se {se}");
    }
    let settings = PhotonSettings {
        global_photons: 20_000,
        caustic_photons: 0,
        ..Default::default()
    };
    let mut pdesc = desc.clone();
    pdesc.render.photon = settings;
    let scene = Scene::build(&pdesc);
    let pm = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
    let (m, se) = mean_se(&estimates(&scene, &pm, &ray_at(Vec3A::Y), 1000, 7));
    assert!((m - 0.5).abs() < 5.0 * se + 1e-3, "photon: {m} +- {se}");
}

/// The volumetric white furnace: a sphere of non-absorbing, chromatic, anisotropic medium
/// behind an invisible boundary, in a constant map of radiance 1: the volumetric path
/// tracer (light sampling of the map through the medium, MIS with phase sampling) sees 1
/// through it, every channel.
#[test]
fn a_medium_of_albedo_one_vanishes_under_a_constant_map() {
    use caustic_core::desc::MediumDesc;
    use caustic_core::material::Material;
    use caustic_core::medium::{Homogeneous, Medium};
    let milk = Medium::Homogeneous(Homogeneous::new(
        Color::ZERO,
        Color::new(0.6, 1.0, 1.6),
        0.6,
    ));
    let desc = SceneDesc {
        materials: vec![Material::boundary("cloud", 0)],
        objects: vec![common::object(
            "cloud",
            ShapeDesc::Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
            },
            0,
        )],
        media: vec![MediumDesc {
            name: "milk".into(),
            medium: milk,
        }],
        environment: Some(env_desc(
            1,
            1,
            vec![1.0; 3],
            EnvironmentDesc::rotation_y(0.0),
        )),
        ..Default::default()
    };
    let scene = Scene::build(&desc);
    let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let mut stats = TraceStats::default();
    for (k, n) in [Vec3A::Z, Vec3A::new(0.2, 0.3, 0.9).normalize()]
        .into_iter()
        .enumerate()
    {
        let ray = Ray::new(n * 4.0 + Vec3A::new(0.1, 0.0, 0.0), -n);
        let mut per_channel = [Vec::new(), Vec::new(), Vec::new()];
        for s in 0..4000u64 {
            let mut sampler = Sampler::new(mix64(0xf00 ^ s ^ (k as u64) << 32), 0, 0, 1);
            let l = pt.li(&scene, &ray, &mut sampler, &mut stats);
            for c in 0..3 {
                per_channel[c].push(l[c] as f64);
            }
        }
        for (c, values) in per_channel.iter().enumerate() {
            let (m, se) = mean_se(values);
            assert!(
                (m - 1.0).abs() < 5.0 * se + 1e-4,
                "channel {c}: {m} +- {se}"
            );
            assert!(se > 0.0 && se < 0.05, "channel {c}: se {se}");
        }
    }
}

/// Under a non-uniform rotated map, the path tracer (NEE with MIS) at points of a convex
/// diffuse sphere gives the quadrature of the map's cosine-weighted radiance, as does
/// BSDF-only sampling (cosine-distributed directions, each worth albedo times the map);
/// the reference of the map turned 90 degrees differs by far more than the tolerance.
#[test]
fn nee_with_mis_matches_bsdf_sampling_and_quadrature() {
    let (w, h) = (16u32, 9u32);
    let env = env_desc(w, h, test_texels(w, h), tilted());
    let map = map_of(&env);
    let scene = Scene::build(&sphere_scene(0.5, env.clone()));
    let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let mut turned = env.clone();
    turned.to_world = EnvironmentDesc::rotation_y(90.0);
    let turned = map_of(&turned);
    for (k, n) in [
        Vec3A::Y,
        Vec3A::NEG_Y,
        Vec3A::new(0.6, 0.0, -0.8),
        Vec3A::new(-0.5, 0.5, 0.707).normalize(),
    ]
    .into_iter()
    .enumerate()
    {
        let reference = diffuse_reference(&map, 0.5, n);
        let (m, se) = mean_se(&estimates(&scene, &pt, &ray_at(n), 3000, 500 + k as u64));
        let frame = caustic_core::geometry::Frame::from_normal(n);
        let bsdf_only: Vec<f64> = (0..3000u64)
            .map(|i| {
                let local = caustic_core::sampling::cosine_hemisphere(u2(i, 900 + k as u64));
                let l = map.radiance(frame.to_world(local));
                0.5 * (l.r() + l.g() + l.b()) as f64 / 3.0
            })
            .collect();
        let (mb, seb) = mean_se(&bsdf_only);
        eprintln!(
            "n {n:?}: quadrature {reference:.4}, nee+mis {m:.4} +- {se:.4}, bsdf {mb:.4} +- {seb:.4}"
        );
        assert!(
            (m - reference).abs() < 5.0 * se + 1e-3 * reference,
            "nee+mis {m} vs {reference}"
        );
        assert!(
            (mb - reference).abs() < 5.0 * seb + 1e-3 * reference,
            "bsdf {mb} vs {reference}"
        );
        let wrong = diffuse_reference(&turned, 0.5, n);
        if (wrong - reference).abs() > 0.05 * reference {
            assert!(
                (m - wrong).abs() > 5.0 * se,
                "the test cannot tell a turned map"
            );
        }
    }
}

/// A diffuse sphere on a diffuse floor under a sky with a sun: the photon mapper agrees
/// with the path tracer on the mean over points of the floor and the sphere, within 5
/// standard errors plus 3 % for the density estimate's blur.
/// A diffuse sphere (albedo 0.7) on a diffuse floor (albedo 1/2) under a sky map with a
/// sun, turned 20 degrees, seen from above.
fn sky_scene() -> SceneDesc {
    let (w, h) = (32u32, 17u32);
    let mut rgb = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let up = 1.0 - y as f32 / (h - 1) as f32;
            let sun = if (x, y) == (20, 4) { 30.0 } else { 0.0 };
            rgb.extend_from_slice(&[0.3 * up + sun, 0.5 * up + 0.9 * sun, 0.9 * up + 0.7 * sun]);
        }
    }
    let env = env_desc(w, h, rgb, EnvironmentDesc::rotation_y(20.0));
    let mut desc = sphere_scene(0.7, env);
    desc.materials.push(common::diffuse("floor", [0.5; 3]));
    desc.objects.push(common::object(
        "floor",
        common::quad(
            [
                [-4.0, -1.0, -4.0],
                [4.0, -1.0, -4.0],
                [4.0, -1.0, 4.0],
                [-4.0, -1.0, 4.0],
            ],
            [0.0, 1.0, 0.0],
        ),
        1,
    ));
    desc.camera = caustic_core::desc::CameraDesc {
        eye: Vec3::new(0.5, 3.0, 3.5),
        look_at: Vec3::new(0.0, -0.5, 0.0),
        up: Vec3::Y,
        fov_x_degrees: 60.0,
        width: 24,
        height: 16,
        ..Default::default()
    };
    desc
}

/// The mean of the image rendered by `kind` at `spp` (passes for SPPM) with `seed`.
fn image_mean(desc: &SceneDesc, kind: IntegratorKind, spp: u32, seed: u64) -> [f64; 3] {
    use caustic_core::film::Film;
    use caustic_core::render::{RenderRequest, render};
    let mut desc = desc.clone();
    desc.render.integrator = kind;
    desc.render.seed = seed;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, kind).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: None,
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    let m = film.mean_color();
    [m.r() as f64, m.g() as f64, m.b() as f64]
}

/// SPPM under the same sky (the map's photons, and its light sampled at the visible points
/// with MIS against their BSDF samples) converges to the path tracer's image mean: within
/// 5 standard errors of the two (from four seeds each) plus 1 % for the radius's blur.
#[test]
fn sppm_agrees_with_the_path_tracer_under_a_map() {
    let mut desc = sky_scene();
    desc.render.sppm.photons_per_pass = Some(2048);
    let runs = |kind, spp| -> Vec<[f64; 3]> {
        (0..4)
            .map(|s| image_mean(&desc, kind, spp, 40 + s))
            .collect()
    };
    let path = runs(IntegratorKind::Path, 128);
    let sppm = runs(IntegratorKind::Sppm, 64);
    for c in 0..3 {
        let (a, sa) = mean_se(&path.iter().map(|m| m[c]).collect::<Vec<_>>());
        let (b, sb) = mean_se(&sppm.iter().map(|m| m[c]).collect::<Vec<_>>());
        eprintln!(
            "channel {c}: path {a:.4} +- {sa:.4}, sppm {b:.4} +- {sb:.4} ({:+.2} %)",
            100.0 * (b / a - 1.0)
        );
        assert!(
            (a - b).abs() < 5.0 * sa.hypot(sb) + 0.01 * a,
            "channel {c}: sppm {b} vs path {a}"
        );
    }
}

#[test]
fn photon_mapping_agrees_with_the_path_tracer_under_a_map() {
    let mut desc = sky_scene();
    desc.render.photon = PhotonSettings {
        global_photons: 60_000,
        caustic_photons: 0,
        ..Default::default()
    };
    let scene = Scene::build(&desc);
    let rays: Vec<Ray> = (0..24)
        .map(|i| {
            let a = TAU * i as f32 / 24.0;
            let target = if i % 2 == 0 {
                Vec3A::new(2.0 * a.cos(), -1.0, 2.0 * a.sin())
            } else {
                Vec3A::new(a.cos(), 0.3, a.sin()).normalize()
            };
            let eye = Vec3A::new(0.5, 3.0, 3.5);
            Ray::new(eye, (target - eye).normalize())
        })
        .collect();
    let mean_over = |integrator: &Integrator, n: u64| {
        let per: Vec<(f64, f64)> = rays
            .iter()
            .enumerate()
            .map(|(k, r)| mean_se(&estimates(&scene, integrator, r, n, 31 * k as u64)))
            .collect();
        let m = per.iter().map(|p| p.0).sum::<f64>() / per.len() as f64;
        let se = per.iter().map(|p| p.1 * p.1).sum::<f64>().sqrt() / per.len() as f64;
        (m, se)
    };
    let pt = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let (a, sa) = mean_over(&pt, 400);
    let pm = Integrator::new(&scene, IntegratorKind::Photon).unwrap();
    let (b, sb) = mean_over(&pm, 100);
    eprintln!(
        "path {a:.4} +- {sa:.4}, photon {b:.4} +- {sb:.4} ({:+.2} %)",
        100.0 * (b / a - 1.0)
    );
    assert!(
        (a - b).abs() < 5.0 * sa.hypot(sb) + 0.03 * a,
        "photon {b} vs path {a}"
    );
}

// ---------------------------------------------------------------------------------------
// Scene files

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-envmap-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const CAMERA: &str =
    "[camera]\neye = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov = 40\nwidth = 8\nheight = 8\n";

/// A scene file's `[environment]` reads the map (relative to the file) with its scale and
/// rotation; the constant background stays beside it.
#[test]
fn the_scene_file_reads_an_environment() {
    let dir = temp_dir("ok");
    let rgb = test_texels(6, 3);
    let png = caustic_core::image_io::PngOptions::default();
    caustic_core::image_io::write_image(&dir.join("sky.pfm"), 6, 3, &rgb, &png).unwrap();
    let text = format!(
        "{CAMERA}[render]\nbackground = [0.1, 0.1, 0.1]\n[environment]\nfile = \"sky.pfm\"\nscale = 2\nrotate_y = 90\n"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, &text).unwrap();
    let desc = caustic_core::formats::scene_file::load_scene_file(&path).unwrap();
    let env = desc.environment.as_ref().expect("an environment");
    assert_eq!((env.width, env.height, env.scale), (6, 3, 2.0));
    assert_eq!(env.rgb.len(), rgb.len());
    for (a, b) in env.rgb.iter().zip(&rgb) {
        assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0));
    }
    let r = env.to_world;
    assert!(
        (r[0][2] - 1.0).abs() < 1e-6 && (r[2][0] + 1.0).abs() < 1e-6,
        "{r:?}"
    );
    let scene = Scene::build(&desc);
    assert!(scene.has_environment());
    let l = scene.background_radiance(Vec3A::Y);
    assert!(l.g() > 0.1, "{l:?}");
}

/// Bad environments are located errors: a missing file, a truncated image, a texel that is
/// not finite, a negative scale and an unknown key each point at their line and column.
#[test]
fn bad_environments_are_located_errors() {
    let dir = temp_dir("bad");
    // A PFM whose header promises 4 x 2 texels and holds 3.
    let mut truncated = b"PF\n4 2\n-1.0\n".to_vec();
    truncated.extend(std::iter::repeat_n(0u8, 3 * 4 * 3));
    std::fs::write(dir.join("short.pfm"), truncated).unwrap();
    let mut infinite = b"PF\n1 1\n-1.0\n".to_vec();
    for v in [1.0f32, f32::INFINITY, 0.5] {
        infinite.extend(v.to_le_bytes());
    }
    std::fs::write(dir.join("inf.pfm"), infinite).unwrap();
    let cases = [
        (
            "file = \"nope.hdr\"",
            "8:8",
            "cannot use the environment map \"nope.hdr\"",
        ),
        ("file = \"short.pfm\"", "8:8", "not a valid"),
        ("file = \"inf.pfm\"", "8:8", "must be finite"),
        (
            "file = \"inf.pfm\"\nscale = -1",
            "9:9",
            "environment.scale must not be negative",
        ),
        (
            "file = \"inf.pfm\"\nrotate = 3",
            "9:1",
            "unknown field `rotate`",
        ),
    ];
    for (body, at, says) in cases {
        let text = format!("{CAMERA}[environment]\n{body}\n");
        let path = dir.join("scene.toml");
        std::fs::write(&path, &text).unwrap();
        let err = caustic_core::formats::scene_file::load_scene_file(&path)
            .expect_err(body)
            .to_string();
        assert!(err.contains(&format!("scene.toml:{at}")), "{body}: {err}");
        assert!(err.contains(says), "{body}: {err}");
    }
}
