//! Participating media against answers known in closed form or by quadrature, with scenes
//! built in code:
//!
//! - the transmittance of a homogeneous slab is exp(-sigma_t d), through invisible
//!   boundaries and the scene's medium, and zero behind an opaque surface;
//! - a purely absorbing slab in front of a background of radiance 1 shows exp(-sigma_a d)
//!   (the path tracer on average, Whitted exactly);
//! - a medium of albedo 1 in a white furnace vanishes (radiance 1 everywhere), behind an
//!   invisible boundary and inside glass;
//! - single scattering of a point light, and of a sphere light (light and phase sampling
//!   combined by MIS), in fog equals the integral along the ray;
//! - free flights follow the mixture of the channels' exponentials (chi-square), and
//!   their weights are unbiased per channel;
//! - a heterogeneous medium (a density gradient): ratio tracking's transmittance, delta
//!   tracking's collision distances, spectral tracking's weights and the furnace;
//! - a floor in absorbing fog is lit by a point light through it (shadow rays carry the
//!   transmittance; Whitted exactly, the path tracer on average);
//! - scenes without media keep their render-state hash;
//! - every integrator takes media (the photon mapper's volume photon maps:
//!   `volume_photons.rs`; SPPM, BDPT and VCM against the path tracer: `media_bidir.rs`).
//!
//! # Tolerances
//!
//! Monte Carlo estimates are means of `N` independent paths (one pixel sample each, a
//! different pixel number per path); the bound is 4.5 standard errors (from the sample
//! variance), a two-sided normal level of about 7e-6 per channel: with the Bonferroni
//! correction over the few dozen comparisons below, a correct renderer fails with
//! probability below 1e-4. Each test also requires its standard error to be small enough
//! for the check to mean something.

#![allow(clippy::needless_range_loop)] // channel loops read best with the index

mod common;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, MediumDesc, SceneDesc};
use caustic_core::geometry::Ray;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::material::{Bsdf, Material};
use caustic_core::medium::{FreeFlight, Homogeneous, Medium};
use caustic_core::sampling::{Sampler, mix64};
use caustic_core::world::Scene;
use common::{diffuse, object, quad};
use glam::{Vec2, Vec3, Vec3A};
use statrs::distribution::{ChiSquared, ContinuousCDF};

const K_SIGMA: f64 = 4.5;

fn homogeneous(sigma_a: [f32; 3], sigma_s: [f32; 3], g: f32) -> Medium {
    Medium::Homogeneous(Homogeneous::new(sigma_a.into(), sigma_s.into(), g))
}

fn named(name: &str, medium: Medium) -> MediumDesc {
    MediumDesc {
        name: name.into(),
        medium,
    }
}

/// The six faces of the box `lo`..`hi`, facing outwards, in material `material`.
fn boxed(lo: [f32; 3], hi: [f32; 3], material: u32) -> Vec<caustic_core::desc::ObjectDesc> {
    let [x0, y0, z0] = lo;
    let [x1, y1, z1] = hi;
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
        .map(|(i, (c, f))| object(&format!("face {i}"), quad(c, f), material))
        .collect()
}

/// A slab z in [1, 3] (wide in x and y) of `medium` behind an invisible boundary, in front
/// of a background of radiance 1.
fn slab(medium: Medium) -> SceneDesc {
    SceneDesc {
        materials: vec![Material::boundary("slab", 0)],
        objects: boxed([-50., -50., 1.], [50., 50., 3.], 0),
        media: vec![named("slab", medium)],
        background: Color::ONE,
        ..Default::default()
    }
}

/// Mean and standard error per channel of `n` paths along `ray(i)`.
fn estimate(
    scene: &Scene,
    integrator: &Integrator,
    n: usize,
    seed: u64,
    ray: impl Fn(usize) -> Ray,
) -> ([f64; 3], [f64; 3]) {
    let mut stats = TraceStats::default();
    let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
    for i in 0..n {
        let mut sampler = Sampler::new(seed, i as u64, 0, 1);
        let l = integrator.li(scene, &ray(i), &mut sampler, &mut stats);
        assert!(l.is_finite() && l.is_non_negative(), "path {i}: {l:?}");
        for (c, v) in l.to_array().into_iter().enumerate() {
            sum[c] += v as f64;
            sum2[c] += v as f64 * v as f64;
        }
    }
    let n = n as f64;
    let mean = sum.map(|s| s / n);
    let se = [0, 1, 2].map(|c| ((sum2[c] / n - mean[c] * mean[c]).max(0.0) / (n - 1.0)).sqrt());
    (mean, se)
}

/// `mean` within [`K_SIGMA`] standard errors of `expected`, and `se` at most `max_rel_se`
/// of it.
fn assert_matches(
    name: &str,
    (mean, se): ([f64; 3], [f64; 3]),
    expected: [f64; 3],
    max_rel_se: f64,
) {
    if std::env::var_os("MEDIA_DEBUG").is_some() {
        eprintln!("{name}: {mean:?} +- {se:?}, expected {expected:?}");
    }
    for c in 0..3 {
        let bound = K_SIGMA * se[c] + 1e-6 * expected[c].abs();
        assert!(
            (mean[c] - expected[c]).abs() <= bound,
            "{name}, channel {c}: {} vs the expected {} (standard error {}, bound {bound})",
            mean[c],
            expected[c],
            se[c]
        );
        assert!(
            se[c] <= max_rel_se * expected[c].abs(),
            "{name}, channel {c}: standard error {} too large",
            se[c]
        );
    }
}

/// A uniform number in [0, 1) from a counter (splitmix64).
fn rng(seed: u64) -> impl FnMut() -> f32 {
    let mut state = mix64(seed);
    move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(state) >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

#[test]
fn transmittance_through_a_homogeneous_slab_is_exp_minus_sigma_t_d() {
    let sigma_a = [0.1f32, 0.4, 0.0];
    let sigma_s = [0.2f32, 0.0, 1.1];
    let sigma_t = [0.3f64, 0.4, 1.1];
    let m = homogeneous(sigma_a, sigma_s, 0.5);
    // The medium alone, along a ray whose direction is not unit: d = t |dir|.
    let ray = Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 3.0, 4.0));
    let tr = m.transmittance(&ray, 0.4, &mut rng(1)).to_array();
    for c in 0..3 {
        let want = (-sigma_t[c] * 2.0).exp();
        assert!(
            (tr[c] as f64 - want).abs() < 1e-6,
            "channel {c}: {} vs {want}",
            tr[c]
        );
    }
    assert_eq!(m.majorant(), Color::from(sigma_a) + Color::from(sigma_s));

    // A shadow ray from z = 0 to z = 5 crosses the slab's two invisible boundaries.
    let mut desc = slab(m);
    let scene = Scene::build(&desc);
    let shadow = Ray {
        origin: Vec3A::new(0.1, -0.2, 0.0),
        dir: Vec3A::new(0.5, 0.3, 5.0),
        t_max: 1.0,
    };
    let d = 2.0 * shadow.dir.length() as f64 / 5.0;
    let tr = scene.transmittance(&shadow, None, &mut rng(2)).to_array();
    for c in 0..3 {
        let want = (-sigma_t[c] * d).exp();
        assert!(
            (tr[c] as f64 - want).abs() < 1e-5,
            "channel {c}: {} vs {want}",
            tr[c]
        );
    }

    // With fog outside the slab too: 3 of the 5 units in fog.
    let fog = [0.05f32, 0.02, 0.01];
    desc.media
        .push(named("fog", homogeneous(fog, [0.0; 3], 0.0)));
    desc.medium = Some(1);
    let scene = Scene::build(&desc);
    let tr = scene
        .transmittance(&shadow, scene.medium, &mut rng(3))
        .to_array();
    for c in 0..3 {
        let want = (-sigma_t[c] * d - fog[c] as f64 * 1.5 * d).exp();
        assert!(
            (tr[c] as f64 - want).abs() < 1e-5,
            "channel {c}: {} vs {want}",
            tr[c]
        );
    }

    // An opaque wall inside the slab blocks the ray.
    desc.materials.push(diffuse("wall", [0.5; 3]));
    desc.objects.push(object(
        "wall",
        quad(
            [[-9., -9., 2.], [9., -9., 2.], [9., 9., 2.], [-9., 9., 2.]],
            [0., 0., -1.],
        ),
        1,
    ));
    let scene = Scene::build(&desc);
    assert_eq!(
        scene.transmittance(&shadow, scene.medium, &mut rng(4)),
        Color::ZERO
    );
}

#[test]
fn an_absorbing_slab_shows_beers_law_against_the_background() {
    let sigma_a = [0.2f32, 0.7, 1.5];
    let desc = slab(homogeneous(sigma_a, [0.0; 3], 0.0));
    let scene = Scene::build(&desc);
    // Rays from the origin, a little oblique: the slab is 2 / cos deep along them.
    let dir = Vec3A::new(0.3, -0.1, 1.0);
    let depth = 2.0 * dir.length() as f64;
    let expected = sigma_a.map(|s| (-(s as f64) * depth).exp());

    let whitted = Integrator::new(&scene, IntegratorKind::Whitted).unwrap();
    let mut sampler = Sampler::new(0, 0, 0, 1);
    let l = whitted.li(
        &scene,
        &Ray::new(Vec3A::ZERO, dir),
        &mut sampler,
        &mut Default::default(),
    );
    for c in 0..3 {
        let got = l.to_array()[c] as f64;
        assert!(
            (got - expected[c]).abs() < 1e-5 * expected[c] + 1e-7,
            "whitted channel {c}: {got} vs {}",
            expected[c]
        );
    }

    let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let est = estimate(&scene, &path, 40_000, 7, |_| Ray::new(Vec3A::ZERO, dir));
    assert_matches("absorbing slab, path tracer", est, expected, 0.02);
}

/// A white furnace (background 1, no lights) holding `desc`'s objects: every path's
/// expected radiance is 1 when nothing absorbs.
fn furnace_estimate(desc: SceneDesc, seed: u64) -> ([f64; 3], [f64; 3]) {
    let scene = Scene::build(&desc);
    let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    // Rays from z = -3 towards points of a disc of radius 1.2 at z = 0: most enter the
    // unit sphere at the origin, some graze it, a few miss.
    estimate(&scene, &path, 100_000, seed, |i| {
        let h = mix64(i as u64 ^ 0x51ed);
        let (u, v) = (
            (h >> 40) as f32 / (1 << 24) as f32,
            (h & 0xff_ffff) as f32 / (1 << 24) as f32,
        );
        let (r, phi) = (1.2 * u.sqrt(), std::f32::consts::TAU * v);
        let target = Vec3A::new(r * phi.cos(), r * phi.sin(), 0.0);
        let origin = Vec3A::new(0.0, 0.0, -3.0);
        Ray::new(origin, target - origin)
    })
}

#[test]
fn a_medium_of_albedo_one_vanishes_in_the_white_furnace() {
    // Chromatic, so that every channel's weight differs from one.
    let milk = homogeneous([0.0; 3], [0.6, 1.0, 1.6], 0.6);
    let sphere = caustic_core::desc::ShapeDesc::Sphere {
        center: Vec3::ZERO,
        radius: 1.0,
    };
    // Behind an invisible boundary.
    let desc = SceneDesc {
        materials: vec![Material::boundary("cloud", 0)],
        objects: vec![object("cloud", sphere.clone(), 0)],
        media: vec![named("milk", milk)],
        background: Color::ONE,
        ..Default::default()
    };
    assert_matches(
        "boundary sphere",
        furnace_estimate(desc, 11),
        [1.0; 3],
        0.01,
    );

    // Inside lossless glass, with backward scattering.
    let milk = homogeneous([0.0; 3], [1.6, 0.9, 0.5], -0.4);
    let mut glass = Material::new(
        "glass",
        Bsdf::Transmissive {
            ior: 1.5,
            exponent: None,
            absorption: Color::ZERO,
        },
    );
    glass.medium = Some(0);
    let desc = SceneDesc {
        materials: vec![glass],
        objects: vec![object("glass", sphere, 0)],
        media: vec![named("milk", milk)],
        background: Color::ONE,
        ..Default::default()
    };
    assert_matches("glass sphere", furnace_estimate(desc, 12), [1.0; 3], 0.01);
}

/// The Henyey-Greenstein phase function in f64, written out for the quadratures (not the
/// renderer's code).
fn henyey_greenstein(g: f64, cos: f64) -> f64 {
    (1.0 - g * g) / (4.0 * std::f64::consts::PI * (1.0 + g * g - 2.0 * g * cos).powf(1.5))
}

#[test]
fn single_scattering_of_a_point_light_in_fog_matches_quadrature() {
    // Fog everywhere, a point light off the camera ray; one bounce only, so the radiance
    // along the ray is the single-scattering integral
    //   L = int_0^inf T(s) sigma_s p(cos theta(s)) I T(r(s)) / r(s)^2 ds.
    let sigma_t = [0.3f32, 0.6, 1.2];
    let sigma_s = sigma_t.map(|s| 0.8 * s);
    let sigma_a = [0, 1, 2].map(|c| sigma_t[c] - sigma_s[c]);
    let g = 0.5f32;
    let light = Vec3::new(0.0, 1.0, 2.0);
    let intensity = [2.0f32, 3.0, 4.0];
    let mut desc = SceneDesc {
        media: vec![named("fog", homogeneous(sigma_a, sigma_s, g))],
        medium: Some(0),
        point_lights: vec![common::point_light(light.into(), intensity)],
        ..Default::default()
    };
    desc.render.path.max_depth = Some(1);
    let scene = Scene::build(&desc);
    let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();

    let hg = |cos: f64| henyey_greenstein(g as f64, cos);
    let mut expected = [0.0f64; 3];
    let (steps, s_end) = (400_000, 80.0f64);
    let ds = s_end / steps as f64;
    for i in 0..steps {
        let s = (i as f64 + 0.5) * ds;
        let to_light = glam::DVec3::new(0.0, 1.0, 2.0 - s);
        let r = to_light.length();
        let cos = to_light.z / r;
        for c in 0..3 {
            let st = sigma_t[c] as f64;
            expected[c] += (-st * s).exp()
                * sigma_s[c] as f64
                * hg(cos)
                * intensity[c] as f64
                * (-st * r).exp()
                / (r * r)
                * ds;
        }
    }
    let est = estimate(&scene, &path, 60_000, 21, |_| {
        Ray::new(Vec3A::ZERO, Vec3A::Z)
    });
    assert_matches("single scattering", est, expected, 0.01);
}

#[test]
fn single_scattering_of_a_sphere_light_in_fog_matches_quadrature() {
    // As above with a sphere light, which light sampling and phase sampling both find:
    // the power heuristic's weights must add up to one over the light's cone.
    //   L = int_0^inf T(s) sigma_s int_cone p(cos) Le T(d(w)) dw ds.
    let sigma_t = [0.2f32, 0.5, 0.9];
    let sigma_s = sigma_t.map(|s| 0.9 * s);
    let sigma_a = [0, 1, 2].map(|c| sigma_t[c] - sigma_s[c]);
    // Close to the ray and large, so that phase sampling finds it often enough for its
    // share of the weights to matter.
    let g = 0.2f32;
    let (center, radius) = (glam::DVec3::new(0.0, 0.5, 1.5), 0.4f64);
    let le = [1.0f32, 2.0, 3.0];
    let mut lamp = Material::new("lamp", Bsdf::BLACK);
    lamp.emission = le.into();
    let mut desc = SceneDesc {
        materials: vec![lamp],
        objects: vec![object(
            "lamp",
            caustic_core::desc::ShapeDesc::Sphere {
                center: center.as_vec3(),
                radius: radius as f32,
            },
            0,
        )],
        media: vec![named("fog", homogeneous(sigma_a, sigma_s, g))],
        medium: Some(0),
        ..Default::default()
    };
    desc.render.path.max_depth = Some(1);
    let scene = Scene::build(&desc);
    let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();

    let hg = |cos: f64| henyey_greenstein(g as f64, cos);
    // Midpoint rule in s, and over the cone in (cos, phi) about the direction to the centre.
    let mut expected = [0.0f64; 3];
    let (steps, s_end) = (3000, 60.0f64);
    let ds = s_end / steps as f64;
    let (nc, np) = (48, 48);
    for i in 0..steps {
        let s = (i as f64 + 0.5) * ds;
        let x = glam::DVec3::new(0.0, 0.0, s);
        let to_c = center - x;
        let dc = to_c.length();
        let axis = to_c / dc;
        let cos_max = (1.0 - (radius / dc).powi(2)).max(0.0).sqrt();
        let (t1, t2) = {
            let t1 = if axis.x.abs() < 0.9 {
                glam::DVec3::X
            } else {
                glam::DVec3::Y
            };
            let t1 = (t1 - axis * axis.dot(t1)).normalize();
            (t1, axis.cross(t1))
        };
        let mut inner = [0.0f64; 3];
        for a in 0..nc {
            let cos = cos_max + (1.0 - cos_max) * (a as f64 + 0.5) / nc as f64;
            let sin = (1.0 - cos * cos).max(0.0).sqrt();
            for b in 0..np {
                let phi = std::f64::consts::TAU * (b as f64 + 0.5) / np as f64;
                let w = axis * cos + (t1 * phi.cos() + t2 * phi.sin()) * sin;
                // Distance to the sphere along w (the nearer root).
                let bq = w.dot(to_c);
                let d = bq - (bq * bq - (dc * dc - radius * radius)).max(0.0).sqrt();
                let p = hg(w.z);
                for c in 0..3 {
                    inner[c] += p * le[c] as f64 * (-(sigma_t[c] as f64) * d).exp();
                }
            }
        }
        let dw = (1.0 - cos_max) * std::f64::consts::TAU / (nc * np) as f64;
        for c in 0..3 {
            let st = sigma_t[c] as f64;
            expected[c] += (-st * s).exp() * sigma_s[c] as f64 * inner[c] * dw * ds;
        }
    }
    // The ray along +z from the origin passes below the lamp.
    let est = estimate(&scene, &path, 60_000, 31, |_| {
        Ray::new(Vec3A::ZERO, Vec3A::Z)
    });
    assert_matches("single scattering of a sphere light", est, expected, 0.01);
}

/// Free flights of `medium` along a ray of direction length 2 over parameters (0, 1.5)
/// (3 units): observed counts in 30 distance bins and the pass bin, expected counts under
/// the mixture of the channels' exponentials.
fn flight_histogram(m: &Medium, sigma_t: [f64; 3], n: usize, seed: u64) -> (Vec<f64>, Vec<f64>) {
    let ray = Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 1.2, 1.6));
    let (t_max, s_max, bins) = (1.5f32, 3.0f64, 30);
    let mut observed = vec![0.0; bins + 1];
    let mut u = rng(seed);
    for _ in 0..n {
        match m.sample_free_flight(&ray, t_max, &mut u) {
            FreeFlight::Scatter { t, .. } => {
                let s = t as f64 * 2.0;
                assert!(
                    (0.0..s_max).contains(&s),
                    "a collision at {s}, outside the segment"
                );
                observed[((s / s_max * bins as f64) as usize).min(bins - 1)] += 1.0;
            }
            FreeFlight::Pass { .. } => observed[bins] += 1.0,
        }
    }
    let cdf = |s: f64| sigma_t.iter().map(|st| 1.0 - (-st * s).exp()).sum::<f64>() / 3.0;
    let mut expected: Vec<f64> = (0..bins)
        .map(|i| {
            let (a, b) = (
                s_max * i as f64 / bins as f64,
                s_max * (i + 1) as f64 / bins as f64,
            );
            (cdf(b) - cdf(a)) * n as f64
        })
        .collect();
    expected.push((1.0 - cdf(s_max)) * n as f64);
    (observed, expected)
}

fn chi_square_p(observed: &[f64], expected: &[f64]) -> f64 {
    assert!(
        expected.iter().all(|&e| e >= 5.0),
        "bins too small: {expected:?}"
    );
    let stat: f64 = observed
        .iter()
        .zip(expected)
        .map(|(o, e)| (o - e) * (o - e) / e)
        .sum();
    ChiSquared::new((observed.len() - 1) as f64)
        .unwrap()
        .sf(stat)
}

#[test]
fn free_flights_follow_the_mixture_of_the_channels_exponentials() {
    let n = 400_000;
    for (i, (sa, ss)) in [
        ([0.0, 0.0, 0.0], [0.7f32, 0.7, 0.7]),
        ([0.1, 0.0, 0.5], [0.1, 0.5, 1.5]),
    ]
    .into_iter()
    .enumerate()
    {
        let m = homogeneous(sa, ss, 0.2);
        let sigma_t = [0, 1, 2].map(|c| (sa[c] + ss[c]) as f64);
        let (o, e) = flight_histogram(&m, sigma_t, n, 40 + i as u64);
        let p = chi_square_p(&o, &e);
        assert!(
            p > 1e-5,
            "case {i}: free-flight distances do not fit (p = {p:e})"
        );
        // The test has the power to tell the mixture from its middle channel alone.
        let middle = [sigma_t[1]; 3];
        if i == 1 {
            let (o, e) = flight_histogram(&m, middle, n, 50);
            let p = chi_square_p(&o, &e);
            assert!(
                p < 1e-5,
                "the chi-square test accepted a wrong distribution (p = {p:e})"
            );
        }
    }
}

#[test]
fn free_flight_weights_are_unbiased_per_channel() {
    // E[weight at a collision] = int_0^d sigma_s e^(-sigma_t s) ds and
    // E[weight on passing] = e^(-sigma_t d), per channel, whatever channel is sampled.
    let (sa, ss) = ([0.1f32, 0.0, 0.9], [0.2f32, 1.3, 0.4]);
    let m = homogeneous(sa, ss, 0.0);
    let ray = Ray::new(Vec3A::ZERO, Vec3A::new(0.0, 0.0, 0.5));
    let (t_max, d) = (4.0f32, 2.0f64);
    let n = 200_000;
    let mut u = rng(60);
    let (mut scatter, mut pass) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let (ws, wp) = match m.sample_free_flight(&ray, t_max, &mut u) {
            FreeFlight::Scatter { weight, .. } => (weight, Color::ZERO),
            FreeFlight::Pass { weight } => (Color::ZERO, weight),
        };
        assert!(ws.is_finite() && wp.is_finite());
        scatter.push(ws.to_array());
        pass.push(wp.to_array());
    }
    let stats = |v: &[[f32; 3]]| {
        let n = v.len() as f64;
        let mean = [0, 1, 2].map(|c| v.iter().map(|x| x[c] as f64).sum::<f64>() / n);
        let se = [0, 1, 2].map(|c| {
            let var = v
                .iter()
                .map(|x| (x[c] as f64 - mean[c]).powi(2))
                .sum::<f64>()
                / (n - 1.0);
            (var / n).sqrt()
        });
        (mean, se)
    };
    let st = [0, 1, 2].map(|c| (sa[c] + ss[c]) as f64);
    let want_scatter = [0, 1, 2].map(|c| ss[c] as f64 / st[c] * (1.0 - (-st[c] * d).exp()));
    let want_pass = st.map(|s| (-s * d).exp());
    assert_matches("collision weights", stats(&scatter), want_scatter, 0.01);
    assert_matches("pass weights", stats(&pass), want_pass, 0.01);
}

#[test]
fn every_integrator_takes_media() {
    let mut desc = slab(homogeneous([0.1; 3], [0.1; 3], 0.0));
    desc.render.photon.global_photons = 1000;
    let scene = Scene::build(&desc);
    for kind in [
        IntegratorKind::Whitted,
        IntegratorKind::Path,
        IntegratorKind::Photon,
        IntegratorKind::Sppm,
        IntegratorKind::Bdpt,
        IntegratorKind::Vcm,
    ] {
        assert!(Integrator::new(&scene, kind).is_ok(), "{kind:?}");
    }
}

// ---------------------------------------------------------------- a heterogeneous medium

fn gradient(sigma_a: [f32; 3], sigma_s: [f32; 3], base: f32, slope: [f32; 3]) -> Medium {
    Medium::Gradient(caustic_core::medium::Gradient {
        sigma_a: sigma_a.into(),
        sigma_s: sigma_s.into(),
        phase: caustic_core::medium::HenyeyGreenstein { g: 0.3 },
        base,
        slope: slope.into(),
    })
}

/// Mean and standard error per channel of `n` colours drawn by `f`.
fn mean_of(n: usize, mut f: impl FnMut() -> Color) -> ([f64; 3], [f64; 3]) {
    let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
    for _ in 0..n {
        let c = f();
        assert!(c.is_finite() && c.is_non_negative(), "{c:?}");
        for (k, v) in c.to_array().into_iter().enumerate() {
            sum[k] += v as f64;
            sum2[k] += v as f64 * v as f64;
        }
    }
    let n = n as f64;
    let mean = sum.map(|s| s / n);
    let se = [0, 1, 2].map(|k| ((sum2[k] / n - mean[k] * mean[k]).max(0.0) / (n - 1.0)).sqrt());
    (mean, se)
}

#[test]
fn ratio_tracking_estimates_the_transmittance_of_a_density_gradient() {
    let (sa, ss) = ([0.3f32, 0.1, 0.6], [0.2f32, 0.9, 0.3]);
    // Density 0.2 + 0.15 z: zero below z = -4/3, below 1 up to z = 16/3.
    let m = gradient(sa, ss, 0.2, [0.0, 0.0, 0.15]);
    let tau = |z0: f64, z1: f64| {
        let f = |z: f64| 0.2 * z + 0.075 * z * z;
        f(z1) - f(z0.max(-4.0 / 3.0))
    };
    for (i, (origin, t_max, dir_len)) in [(0.0f32, 2.0f32, 2.0f32), (-5.0, 3.0, 3.0)]
        .into_iter()
        .enumerate()
    {
        let ray = Ray::new(Vec3A::new(0.0, 0.0, origin), Vec3A::new(0.0, 0.0, dir_len));
        let z1 = origin as f64 + (t_max * dir_len) as f64;
        let depth = tau(origin as f64, z1);
        let want = [0, 1, 2].map(|c| (-((sa[c] + ss[c]) as f64) * depth).exp());
        let mut u = rng(70 + i as u64);
        let est = mean_of(100_000, || m.transmittance(&ray, t_max, &mut u));
        assert_matches(&format!("ratio tracking, ray {i}"), est, want, 0.01);
    }
}

#[test]
fn delta_tracking_follows_the_density_gradient() {
    // Grey and purely scattering: analog delta tracking, collisions at the density
    // sigma_t rho(s) exp(-sigma_t tau(s)), tau(s) = 0.2 s + 0.075 s^2.
    let m = gradient([0.0; 3], [0.8; 3], 0.2, [0.0, 0.0, 0.15]);
    let ray = Ray::new(Vec3A::ZERO, Vec3A::Z);
    let (s_max, bins, n) = (4.0f64, 30, 400_000);
    let histogram = |seed: u64| {
        let mut o = vec![0.0; bins + 1];
        let mut u = rng(seed);
        for _ in 0..n {
            match m.sample_free_flight(&ray, s_max as f32, &mut u) {
                FreeFlight::Scatter { t, weight } => {
                    let w = weight.to_array();
                    assert!(
                        w.iter().all(|x| (x - 1.0).abs() < 1e-6),
                        "grey weight {w:?}"
                    );
                    o[((t as f64 / s_max * bins as f64) as usize).min(bins - 1)] += 1.0;
                }
                FreeFlight::Pass { weight } => {
                    let w = weight.to_array();
                    assert!(
                        w.iter().all(|x| (x - 1.0).abs() < 1e-6),
                        "grey weight {w:?}"
                    );
                    o[bins] += 1.0;
                }
            }
        }
        o
    };
    let expected = |tau: &dyn Fn(f64) -> f64| {
        let cdf = |s: f64| 1.0 - (-0.8 * tau(s)).exp();
        let mut e: Vec<f64> = (0..bins)
            .map(|i| {
                let (a, b) = (
                    s_max * i as f64 / bins as f64,
                    s_max * (i + 1) as f64 / bins as f64,
                );
                (cdf(b) - cdf(a)) * n as f64
            })
            .collect();
        e.push((1.0 - cdf(s_max)) * n as f64);
        e
    };
    let o = histogram(80);
    let p = chi_square_p(&o, &expected(&|s| 0.2 * s + 0.075 * s * s));
    assert!(p > 1e-5, "delta tracking distances do not fit (p = {p:e})");
    // The same test rejects a homogeneous medium of the same optical depth.
    let p = chi_square_p(&o, &expected(&|s| 0.5 * s));
    assert!(
        p < 1e-5,
        "the chi-square test accepted a wrong distribution (p = {p:e})"
    );
}

/// Mean and standard error per channel of the free flights' weights over `(0, t_max)`:
/// at collisions (zero for passes) and on passing (zero for collisions), from 200 000
/// flights of `m` along `ray`.
#[allow(clippy::type_complexity)]
fn flight_weights(
    m: &Medium,
    ray: &Ray,
    t_max: f32,
    seed: u64,
) -> (([f64; 3], [f64; 3]), ([f64; 3], [f64; 3])) {
    let mut u = rng(seed);
    let mut pass = Vec::new();
    let scatter = mean_of(200_000, || match m.sample_free_flight(ray, t_max, &mut u) {
        FreeFlight::Scatter { weight, .. } => {
            pass.push(Color::ZERO);
            weight
        }
        FreeFlight::Pass { weight } => {
            pass.push(weight);
            Color::ZERO
        }
    });
    let mut it = pass.into_iter();
    (scatter, mean_of(200_000, || it.next().unwrap()))
}

#[test]
fn spectral_tracking_weights_are_unbiased_per_channel() {
    // E[weight on passing] = T(d) and E[weight at a collision] = int sigma_s rho T ds,
    // per channel, for a chromatic medium whose density varies.
    let (sa, ss) = ([0.4f32, 0.0, 0.2], [0.3f32, 1.2, 0.1]);
    let m = gradient(sa, ss, 0.1, [0.0, 0.0, 0.2]);
    let ray = Ray::new(Vec3A::ZERO, Vec3A::Z);
    let d = 4.0f64;
    let rho = |s: f64| 0.1 + 0.2 * s;
    let tau = |s: f64| 0.1 * s + 0.1 * s * s;
    let st = [0, 1, 2].map(|c| (sa[c] + ss[c]) as f64);
    let want_pass = st.map(|x| (-x * tau(d)).exp());
    let mut want_scatter = [0.0f64; 3];
    let steps = 100_000;
    for i in 0..steps {
        let s = (i as f64 + 0.5) * d / steps as f64;
        for c in 0..3 {
            want_scatter[c] += ss[c] as f64 * rho(s) * (-st[c] * tau(s)).exp() * d / steps as f64;
        }
    }
    let (est_scatter, est_pass) = flight_weights(&m, &ray, d as f32, 90);
    assert_matches(
        "spectral tracking, collisions",
        est_scatter,
        want_scatter,
        0.02,
    );
    assert_matches("spectral tracking, passes", est_pass, want_pass, 0.02);
}

#[test]
fn a_heterogeneous_medium_of_albedo_one_vanishes_in_the_white_furnace() {
    let cloud = gradient([0.0; 3], [0.8, 1.6, 2.4], 0.5, [0.4, 0.3, 0.0]);
    let desc = SceneDesc {
        materials: vec![Material::boundary("cloud", 0)],
        objects: vec![object(
            "cloud",
            caustic_core::desc::ShapeDesc::Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
            },
            0,
        )],
        media: vec![named("cloud", cloud)],
        background: Color::ONE,
        ..Default::default()
    };
    assert_matches(
        "gradient sphere",
        furnace_estimate(desc, 13),
        [1.0; 3],
        0.01,
    );
}

#[test]
fn scenes_without_media_hash_as_before_media_existed() {
    use caustic_core::checkpoint::scene_hash;
    // The render-state hash is that of the description's Debug text: without media it
    // must not mention them, so that render states made before media existed resume.
    let desc = common::cornell(true, 8, 8);
    let text = format!("{desc:?}");
    assert!(
        !text.contains("media") && !text.contains("boundary"),
        "{text}"
    );
    // With media, every part of them counts.
    let mut fog = desc.clone();
    fog.media
        .push(named("fog", homogeneous([0.0; 3], [0.1; 3], 0.3)));
    let unused = scene_hash(&fog);
    assert_ne!(scene_hash(&desc), unused);
    fog.medium = Some(0);
    assert_ne!(scene_hash(&fog), unused);
    let mut milky = desc.clone();
    milky.media = fog.media.clone();
    milky.materials[5].medium = Some(0);
    assert_ne!(scene_hash(&milky), unused);
    let mut thicker = fog.clone();
    thicker.media[0].medium = homogeneous([0.0; 3], [0.2; 3], 0.3);
    assert_ne!(scene_hash(&thicker), scene_hash(&fog));
}

#[test]
fn a_surface_in_absorbing_fog_is_lit_through_it() {
    // A Lambertian floor under a point light, in fog that only absorbs: the radiance at
    // the floor point below the light is (rho / pi) I T(1), seen through T(sqrt 5). One
    // bounce, so that only the light-sampled (shadow ray) part counts.
    let sigma_a = [0.1f32, 0.3, 0.6];
    let (rho, intensity) = (0.6f32, [2.0f32, 3.0, 4.0]);
    let mut desc = SceneDesc {
        materials: vec![diffuse("floor", [rho; 3])],
        objects: vec![object(
            "floor",
            quad(
                [[-5., 0., -5.], [5., 0., -5.], [5., 0., 5.], [-5., 0., 5.]],
                [0., 1., 0.],
            ),
            0,
        )],
        media: vec![named("fog", homogeneous(sigma_a, [0.0; 3], 0.0))],
        medium: Some(0),
        point_lights: vec![common::point_light([0.0, 1.0, 0.0], intensity)],
        ..Default::default()
    };
    desc.render.path.max_depth = Some(1);
    let scene = Scene::build(&desc);
    let expected = [0, 1, 2].map(|c| {
        let s = sigma_a[c] as f64;
        rho as f64 / std::f64::consts::PI
            * intensity[c] as f64
            * (-s).exp()
            * (-s * 5f64.sqrt()).exp()
    });
    let ray = Ray::new(Vec3A::new(0.0, 1.0, 2.0), Vec3A::new(0.0, -1.0, -2.0));

    let whitted = Integrator::new(&scene, IntegratorKind::Whitted).unwrap();
    let mut sampler = Sampler::new(0, 0, 0, 1);
    let l = whitted
        .li(&scene, &ray, &mut sampler, &mut Default::default())
        .to_array();
    for c in 0..3 {
        let rel = (l[c] as f64 / expected[c] - 1.0).abs();
        assert!(
            rel < 1e-4,
            "whitted channel {c}: {} vs {}",
            l[c],
            expected[c]
        );
    }
    let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    let est = estimate(&scene, &path, 40_000, 41, |_| ray);
    assert_matches("floor in absorbing fog, path tracer", est, expected, 0.02);
}

// ---------------------------------------------------------------- a density grid

/// A 12 x 9 x 7 grid over [-1, 1] x [0, 2] x [-1, 1] whose densities vary from voxel to
/// voxel, with an empty corner region (a majorant cell of zeros) and a dense blob.
fn density_grid() -> std::sync::Arc<caustic_core::medium::DensityGrid> {
    let res = [12usize, 9, 7];
    let mut values = Vec::new();
    for k in 0..res[2] {
        for j in 0..res[1] {
            for i in 0..res[0] {
                let hash =
                    (mix64((i * 131 + j * 17 + k * 7) as u64) >> 40) as f32 / (1 << 24) as f32;
                let empty = i < 5 && j < 4;
                let blob = (i as f32 - 8.0).hypot(j as f32 - 5.0) < 2.5;
                values.push(if empty {
                    0.0
                } else if blob {
                    2.0 + hash
                } else {
                    hash * 0.6
                });
            }
        }
    }
    let bounds = caustic_core::geometry::Bounds {
        min: Vec3A::new(-1.0, 0.0, -1.0),
        max: Vec3A::new(1.0, 2.0, 1.0),
    };
    std::sync::Arc::new(caustic_core::medium::DensityGrid::new(bounds, res, values))
}

fn grid_medium(sigma_a: [f32; 3], sigma_s: [f32; 3]) -> Medium {
    Medium::Grid(caustic_core::medium::Grid {
        sigma_a: sigma_a.into(),
        sigma_s: sigma_s.into(),
        phase: caustic_core::medium::HenyeyGreenstein { g: 0.3 },
        density: density_grid(),
    })
}

/// The optical depth of unit density along `origin + s d` (unit `d`) over `[0, s]`, by
/// the midpoint rule on the interpolated density.
fn grid_depth(origin: Vec3A, d: Vec3A, s: f64) -> f64 {
    let grid = density_grid();
    let steps = 20_000;
    let h = s / steps as f64;
    (0..steps)
        .map(|i| grid.density(origin + d * ((i as f64 + 0.5) * h) as f32) as f64 * h)
        .sum()
}

/// Rays through the grid: one crossing the dense blob, one starting inside and leaving
/// through the empty corner, one entirely outside, one grazing along a face.
fn grid_rays() -> [(Vec3A, Vec3A, f32); 4] {
    [
        (
            Vec3A::new(-2.0, 1.2, 0.1),
            Vec3A::new(1.0, 0.05, -0.02).normalize(),
            5.0,
        ),
        (
            Vec3A::new(0.3, 1.5, 0.2),
            Vec3A::new(-0.8, -0.9, 0.1).normalize(),
            3.0,
        ),
        (Vec3A::new(-2.0, 3.0, 0.0), Vec3A::X, 4.0),
        (Vec3A::new(-1.5, 1.0, 1.0), Vec3A::X, 3.0),
    ]
}

#[test]
fn ratio_tracking_estimates_the_transmittance_of_a_density_grid() {
    let (sa, ss) = ([0.3f32, 0.1, 0.6], [0.2f32, 0.9, 0.3]);
    let m = grid_medium(sa, ss);
    for (i, (origin, d, s)) in grid_rays().into_iter().enumerate() {
        // A direction of length 2: parameters are half lengths.
        let ray = Ray::new(origin, d * 2.0);
        let depth = grid_depth(origin, d, s as f64);
        let want = [0, 1, 2].map(|c| (-((sa[c] + ss[c]) as f64) * depth).exp());
        let mut u = rng(200 + i as u64);
        let est = mean_of(60_000, || m.transmittance(&ray, s / 2.0, &mut u));
        assert_matches(&format!("grid ratio tracking, ray {i}"), est, want, 0.01);
    }
}

#[test]
fn delta_tracking_follows_the_density_grid() {
    // Grey and purely scattering: analog delta tracking; collision distances have the CDF
    // 1 - exp(-sigma_s tau(s)).
    let m = grid_medium([0.0; 3], [0.9; 3]);
    let (origin, d, s_max) = grid_rays()[0];
    let ray = Ray::new(origin, d);
    // Collisions can only be inside the box: bins over the ray's chord through it.
    let inv = Vec3A::ONE / d;
    let (t0, t1) = (
        (Vec3A::new(-1.0, 0.0, -1.0) - origin) * inv,
        (Vec3A::new(1.0, 2.0, 1.0) - origin) * inv,
    );
    let (s_in, s_out) = (
        t0.min(t1).max_element() as f64,
        t0.max(t1).min_element() as f64,
    );
    assert!(0.0 < s_in && s_out < s_max as f64);
    let (bins, n) = (30usize, 200_000usize);
    let mut observed = vec![0.0; bins + 1];
    let mut u = rng(210);
    for _ in 0..n {
        match m.sample_free_flight(&ray, s_max, &mut u) {
            FreeFlight::Scatter { t, weight } => {
                assert!(weight.to_array().iter().all(|w| (w - 1.0).abs() < 1e-6));
                let x = (t as f64 - s_in) / (s_out - s_in);
                assert!(
                    (-1e-4..1.0 + 1e-4).contains(&x),
                    "a collision outside the grid at {t}"
                );
                observed[((x * bins as f64) as usize).min(bins - 1)] += 1.0;
            }
            FreeFlight::Pass { weight } => {
                assert!(weight.to_array().iter().all(|w| (w - 1.0).abs() < 1e-6));
                observed[bins] += 1.0;
            }
        }
    }
    let edges: Vec<f64> = (0..=bins)
        .map(|i| s_in + (s_out - s_in) * i as f64 / bins as f64)
        .collect();
    let depths: Vec<f64> = edges.iter().map(|&s| grid_depth(origin, d, s)).collect();
    let expected = |scale: f64| {
        let cdf = |tau: f64| 1.0 - (-0.9 * scale * tau).exp();
        let mut e: Vec<f64> = (0..bins)
            .map(|i| (cdf(depths[i + 1]) - cdf(depths[i])) * n as f64)
            .collect();
        e.push((1.0 - cdf(depths[bins])) * n as f64);
        e
    };
    let p = chi_square_p(&observed, &expected(1.0));
    assert!(
        p > 1e-5,
        "delta tracking distances do not fit the grid (p = {p:e})"
    );
    // The test can fail: a medium 10 % denser is rejected.
    let p = chi_square_p(&observed, &expected(1.1));
    assert!(
        p < 1e-5,
        "the chi-square test accepted a denser medium (p = {p:e})"
    );
}

#[test]
fn spectral_tracking_weights_are_unbiased_in_a_density_grid() {
    let (sa, ss) = ([0.4f32, 0.0, 0.2], [0.3f32, 1.2, 0.1]);
    let m = grid_medium(sa, ss);
    let (origin, d, s_max) = grid_rays()[1];
    let ray = Ray::new(origin, d);
    let st = [0, 1, 2].map(|c| (sa[c] + ss[c]) as f64);
    let steps = 4000;
    let h = s_max as f64 / steps as f64;
    let grid = density_grid();
    let (mut tau, mut want_scatter) = (0.0f64, [0.0f64; 3]);
    for i in 0..steps {
        let s = (i as f64 + 0.5) * h;
        let rho = grid.density(origin + d * s as f32) as f64;
        let tau_mid = tau + rho * h / 2.0;
        for c in 0..3 {
            want_scatter[c] += ss[c] as f64 * rho * (-st[c] * tau_mid).exp() * h;
        }
        tau += rho * h;
    }
    let want_pass = st.map(|x| (-x * tau).exp());
    let (est_scatter, est_pass) = flight_weights(&m, &ray, s_max, 220);
    assert_matches(
        "grid spectral tracking, collisions",
        est_scatter,
        want_scatter,
        0.02,
    );
    assert_matches("grid spectral tracking, passes", est_pass, want_pass, 0.02);
}

#[test]
fn a_density_grid_of_albedo_one_vanishes_in_the_white_furnace() {
    let furnace = |cloud: Medium| SceneDesc {
        materials: vec![Material::boundary("cloud", 0)],
        objects: boxed([-1.0, 0.0, -1.0], [1.0, 2.0, 1.0], 0),
        media: vec![named("cloud", cloud)],
        background: Color::ONE,
        ..Default::default()
    };
    let scattering = furnace(grid_medium([0.0; 3], [0.5, 1.0, 1.5]));
    assert_matches("grid box", furnace_estimate(scattering, 17), [1.0; 3], 0.01);
    // The rays do enter the grid: with absorption the furnace darkens.
    let (mean, _) = furnace_estimate(furnace(grid_medium([1.0; 3], [0.5, 1.0, 1.5])), 17);
    assert!(
        mean.iter().all(|&m| m < 0.9),
        "an absorbing grid kept {mean:?}"
    );
}

/// A closed box whose walls emit `e` and reflect diffusely with albedo `a` holds the
/// uniform radiance e / (1 - a) everywhere; a medium that scatters without absorbing leaves
/// a uniform, isotropic field as it is. So every path from inside the box has the expected
/// radiance 1 (e = a = 1/2), with or without fog, through every strategy that meets the
/// walls as lights: next-event estimation from walls and from fog points through the fog,
/// emission found by BSDF and phase samples, and their MIS weights.
#[test]
fn an_emissive_furnace_filled_with_fog_keeps_its_uniform_radiance() {
    let mut wall = diffuse("wall", [0.5; 3]);
    wall.emission = Color::splat(0.5);
    wall.two_sided_emission = true;
    let with = |medium: Option<Medium>| {
        let desc = SceneDesc {
            materials: vec![wall.clone()],
            objects: boxed([-1.0; 3], [1.0; 3], 0),
            media: medium.into_iter().map(|m| named("fog", m)).collect(),
            ..Default::default()
        };
        let mut desc = desc;
        desc.medium = (!desc.media.is_empty()).then_some(0);
        let scene = Scene::build(&desc);
        let path = Integrator::new(&scene, IntegratorKind::Path).unwrap();
        estimate(&scene, &path, 40_000, 23, |i| {
            let h = mix64(i as u64 ^ 0xf00d);
            let u = Vec2::new(
                (h >> 40) as f32 / (1 << 24) as f32,
                (h & 0xff_ffff) as f32 / (1 << 24) as f32,
            );
            let origin = Vec3A::new(0.3, -0.2, 0.1);
            Ray::new(origin, caustic_core::sampling::uniform_sphere(u))
        })
    };
    assert_matches("emissive furnace", with(None), [1.0; 3], 0.01);
    let fog = homogeneous([0.0; 3], [0.4, 0.9, 1.7], 0.3);
    // Hero-wavelength sampling of the chromatic fog makes its blue channel the noisiest.
    assert_matches("emissive furnace in fog", with(Some(fog)), [1.0; 3], 0.03);
    let cloud = grid_medium([0.0; 3], [0.4, 0.9, 1.7]);
    assert_matches(
        "emissive furnace in a grid",
        with(Some(cloud)),
        [1.0; 3],
        0.03,
    );
}

/// Nested media: a box of medium B inside a box of medium A, the inner box's material
/// naming A as its `outside_medium`. A shadow ray through both crosses 2 units of each;
/// without the interface it would leave the inner box into the scene's medium (none).
#[test]
fn nested_media_follow_the_outside_medium_of_the_inner_boundary() {
    let (sa, sb) = (0.3f32, 1.0f32);
    let nested = |outside: Option<u32>| {
        let mut inner = Material::boundary("inner", 1);
        inner.outside_medium = outside;
        let mut objects = boxed([-2.0; 3], [2.0; 3], 0);
        objects.extend(boxed([-1.0; 3], [1.0; 3], 1));
        let desc = SceneDesc {
            materials: vec![Material::boundary("outer", 0), inner],
            objects,
            media: vec![
                named("a", homogeneous([sa; 3], [0.0; 3], 0.0)),
                named("b", homogeneous([sb; 3], [0.0; 3], 0.0)),
            ],
            ..Default::default()
        };
        let scene = Scene::build(&desc);
        // A shadow segment: parameters (0, 1).
        let mut ray = Ray::new(Vec3A::new(-3.0, 0.1, 0.2), Vec3A::new(6.0, 0.0, 0.0));
        ray.t_max = 1.0;
        scene.transmittance(&ray, None, &mut rng(1)).g() as f64
    };
    let want = (-2.0 * sa as f64 - 2.0 * sb as f64).exp();
    assert!(
        (nested(Some(0)) - want).abs() < 1e-5,
        "{} vs {want}",
        nested(Some(0))
    );
    let flat = (-(sa as f64) - 2.0 * sb as f64).exp();
    assert!(
        (nested(None) - flat).abs() < 1e-5,
        "{} vs {flat}",
        nested(None)
    );
}
