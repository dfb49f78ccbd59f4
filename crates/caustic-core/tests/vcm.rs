//! Bidirectional path tracing (`--integrator bdpt`) and vertex connection and merging
//! (`--integrator vcm`): the MIS weights of every strategy sum to one, the emission
//! densities match their sampler, both agree with the path tracer per channel and region
//! within the standard error, light tracing alone agrees too, and renders are the same
//! bits on any number of threads, resumed, split into parts or merged.

mod common;

use common::regions::{passes_into, raw, region_stats, render_image, render_with};

use caustic_core::Color;
use caustic_core::desc::IntegratorKind;
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::integrator::vcm::mis::{
    MisFactors, SubpathMis, weight_connection, weight_emission_hit, weight_light_sample,
    weight_light_tracing, weight_merge,
};
use caustic_core::render::{Part, TILE_SIZE};
use caustic_core::world::Scene;

// ---------------------------------------------------------------- MIS weights

/// A tiny deterministic generator for the random paths.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
}

/// The numbers that fix every strategy's density for one path z_0 (on an area light) ..
/// z_k (the pinhole), k segments, no specular vertex.
#[derive(Clone)]
struct RandomPath {
    k: usize,
    /// Squared length of segment (z_i, z_i+1).
    dist2: Vec<f32>,
    /// Cosine at z_i towards z_i+1, and at z_i+1 towards z_i.
    cos_fwd: Vec<f32>,
    cos_back: Vec<f32>,
    /// At interior z_i: the density of the light walk's direction to z_i+1 and of the
    /// camera walk's direction to z_i-1.
    pdf_light: Vec<f32>,
    pdf_camera: Vec<f32>,
    emission_pdf_w: f32,
    direct_pdf_a: f32,
    camera_pdf_w: f32,
    /// Whether interior vertex z_i lies in a medium (no cosines there, no merging).
    medium: Vec<bool>,
    /// Whether z_0 is the environment's vertex at infinity: `direct_pdf_a` is then the
    /// light sample's solid-angle density of the direction, `emission_pdf_w` that times
    /// the disc's area density, the cosine at z_0 is one and `dist2[0]` means nothing.
    infinite: bool,
}

impl RandomPath {
    fn new(rng: &mut Rng, k: usize) -> RandomPath {
        let mut v = |lo, hi, n: usize| (0..n).map(|_| rng.range(lo, hi)).collect::<Vec<f32>>();
        let dist2 = v(0.05, 4.0, k);
        let cos_fwd = v(0.05, 1.0, k);
        let cos_back = v(0.05, 1.0, k);
        let pdf_light = v(0.05, 3.0, k + 1);
        let pdf_camera = v(0.05, 3.0, k + 1);
        RandomPath {
            k,
            dist2,
            cos_fwd,
            cos_back,
            pdf_light,
            pdf_camera,
            emission_pdf_w: rng.range(0.01, 2.0),
            direct_pdf_a: rng.range(0.01, 2.0),
            camera_pdf_w: rng.range(1.0, 500.0),
            medium: vec![false; k + 1],
            infinite: false,
        }
    }

    /// A random path whose light vertex is the environment's, at infinity.
    fn from_environment(rng: &mut Rng, k: usize) -> RandomPath {
        let mut p = RandomPath::new(rng, k);
        p.infinite = true;
        p.cos_fwd[0] = 1.0;
        p
    }

    /// A random path whose interior vertices lie in a medium with probability one half:
    /// their cosines (towards both neighbours) are one.
    fn with_media(rng: &mut Rng, k: usize) -> RandomPath {
        let mut p = RandomPath::new(rng, k);
        for i in 1..k {
            if rng.next() < 0.5 {
                p.medium[i] = true;
                p.cos_back[i - 1] = 1.0;
                p.cos_fwd[i] = 1.0;
            }
        }
        p
    }

    /// The quantities reaching z_i across `dist2` at cosine `cos`; `from_z0`: by the
    /// segment (z_0, z_1), whose distance a vertex at infinity leaves out.
    fn arrive(&self, m: &mut SubpathMis, i: usize, dist2: f32, cos: f32, from_z0: bool) {
        let by_distance = !(self.infinite && from_z0);
        if self.medium[i] {
            m.hit_medium(dist2, by_distance);
        } else {
            m.hit(dist2, cos, by_distance);
        }
    }

    /// The light subpath's quantities at z_j (j >= 1), as the integrator updates them.
    fn light_at(&self, j: usize, f: &MisFactors) -> SubpathMis {
        let mut m = SubpathMis::light(
            self.emission_pdf_w,
            self.direct_pdf_a,
            self.cos_fwd[0],
            false,
            f,
        );
        for i in 1..=j {
            self.arrive(&mut m, i, self.dist2[i - 1], self.cos_back[i - 1], i == 1);
            if i < j {
                m.scatter(
                    self.cos_fwd[i],
                    self.pdf_light[i],
                    self.pdf_camera[i],
                    false,
                    f,
                );
            }
        }
        m
    }

    /// The camera subpath's quantities at z_m (m <= k - 1).
    fn camera_at(&self, m: usize, f: &MisFactors) -> SubpathMis {
        let mut s = SubpathMis::camera(self.camera_pdf_w, f);
        for i in (m..self.k).rev() {
            if i == 0 && self.infinite {
                // The camera walk escapes towards z_0: its quantities stay as its last
                // scatter left them (the integrator's `escaped_radiance`).
                break;
            }
            self.arrive(&mut s, i, self.dist2[i], self.cos_fwd[i], false);
            if i > m {
                s.scatter(
                    self.cos_back[i - 1],
                    self.pdf_camera[i],
                    self.pdf_light[i],
                    false,
                    f,
                );
            }
        }
        s
    }

    /// The weights of every strategy that makes the path: (name, weight).
    fn weights(&self, f: &MisFactors, merging: bool) -> Vec<(String, f32)> {
        let k = self.k;
        let mut out = Vec::new();
        // No light vertex: the camera walk reaches the light (or escapes to it).
        let cam0 = self.camera_at(0, f);
        let direct_pdf_w = if self.infinite {
            self.direct_pdf_a
        } else {
            self.direct_pdf_a * self.dist2[0] / self.cos_fwd[0]
        };
        out.push((
            "s=0".into(),
            if k == 1 {
                1.0
            } else {
                weight_emission_hit(&cam0, self.direct_pdf_a, self.emission_pdf_w)
            },
        ));
        if k >= 2 {
            // A light sample at z_1.
            let cam1 = self.camera_at(1, f);
            out.push((
                "s=1".into(),
                weight_light_sample(
                    &cam1,
                    f,
                    self.pdf_camera[1],
                    self.pdf_light[1],
                    direct_pdf_w,
                    self.emission_pdf_w,
                    self.cos_back[0],
                    self.cos_fwd[0],
                    false,
                ),
            ));
            // Light tracing from z_(k-1).
            let light = self.light_at(k - 1, f);
            let camera_pdf_a = self.camera_pdf_w * self.cos_fwd[k - 1] / self.dist2[k - 1];
            out.push((
                "t=1".into(),
                weight_light_tracing(&light, f, camera_pdf_a, self.pdf_camera[k - 1]),
            ));
        }
        // Connections of z_j (light) and z_j+1 (camera).
        for j in 1..k.saturating_sub(1) {
            let (light, cam) = (self.light_at(j, f), self.camera_at(j + 1, f));
            out.push((
                format!("connect {j}"),
                weight_connection(
                    &cam,
                    &light,
                    f,
                    self.pdf_camera[j + 1] * self.cos_fwd[j] / self.dist2[j],
                    self.pdf_light[j + 1],
                    self.pdf_light[j] * self.cos_back[j] / self.dist2[j],
                    self.pdf_camera[j],
                ),
            ));
        }
        if merging {
            // No merging at medium vertices.
            for j in (1..k).filter(|&j| !self.medium[j]) {
                let (light, cam) = (self.light_at(j, f), self.camera_at(j, f));
                out.push((
                    format!("merge {j}"),
                    weight_merge(&cam, &light, f, self.pdf_camera[j], self.pdf_light[j]),
                ));
            }
        }
        out
    }
}

#[test]
fn the_weights_of_every_strategy_sum_to_one_on_random_paths() {
    let mut rng = Rng(7);
    for trial in 0..400 {
        let k = 1 + trial % 7;
        let path = RandomPath::new(&mut rng, k);
        let n_light = rng.range(10.0, 5000.0);
        for radius in [None, Some(rng.range(0.005, 0.2))] {
            let f = MisFactors::new(n_light, radius);
            let w = path.weights(&f, radius.is_some());
            let sum: f64 = w.iter().map(|(_, w)| f64::from(*w)).sum();
            assert!(
                (sum - 1.0).abs() < 1e-3,
                "k = {k}, radius {radius:?}: weights sum to {sum}: {w:?}"
            );
            assert!(w.iter().all(|(_, w)| (0.0..=1.0).contains(w)), "{w:?}");
        }
    }
}

#[test]
fn the_weights_sum_to_one_on_random_paths_from_the_environment() {
    // The light vertex at infinity (an environment map): densities per solid angle there,
    // no distance on the first segment; some interior vertices in media too.
    let mut rng = Rng(29);
    for trial in 0..600 {
        let k = 1 + trial % 7;
        let mut path = if trial % 2 == 0 {
            RandomPath::new(&mut rng, k)
        } else {
            RandomPath::with_media(&mut rng, k)
        };
        path.infinite = true;
        path.cos_fwd[0] = 1.0;
        let n_light = rng.range(10.0, 5000.0);
        for radius in [None, Some(rng.range(0.005, 0.2))] {
            let f = MisFactors::new(n_light, radius);
            let w = path.weights(&f, radius.is_some());
            let sum: f64 = w.iter().map(|(_, w)| f64::from(*w)).sum();
            assert!(
                (sum - 1.0).abs() < 1e-3,
                "k = {k}, radius {radius:?}: weights sum to {sum}: {w:?}"
            );
            assert!(w.iter().all(|(_, w)| (0.0..=1.0).contains(w)), "{w:?}");
        }
    }
    // The test sees a light vertex at infinity treated as a finite one (its first segment
    // measured by distance): the sums are no longer one.
    let mut worst = 0.0f64;
    for _ in 0..20 {
        let path = RandomPath::from_environment(&mut rng, 4);
        let finite = RandomPath {
            infinite: false,
            ..path.clone()
        };
        let f = MisFactors::new(1000.0, None);
        let mixed: f64 = path
            .weights(&f, false)
            .iter()
            .zip(finite.weights(&f, false))
            .map(|((name, a), (_, b))| f64::from(if name.starts_with("s=") { *a } else { b }))
            .sum();
        worst = worst.max((mixed - 1.0).abs());
    }
    assert!(worst > 1e-2, "{worst}");
}

#[test]
fn the_weights_sum_to_one_on_random_paths_with_medium_vertices() {
    let mut rng = Rng(17);
    let mut with_medium = 0;
    for trial in 0..600 {
        let k = 2 + trial % 7;
        let path = RandomPath::with_media(&mut rng, k);
        with_medium += usize::from(path.medium.iter().any(|&m| m));
        let n_light = rng.range(10.0, 5000.0);
        for radius in [None, Some(rng.range(0.005, 0.2))] {
            let f = MisFactors::new(n_light, radius);
            let w = path.weights(&f, radius.is_some());
            let sum: f64 = w.iter().map(|(_, w)| f64::from(*w)).sum();
            assert!(
                (sum - 1.0).abs() < 1e-3,
                "k = {k}, media {:?}, radius {radius:?}: weights sum to {sum}: {w:?}",
                path.medium
            );
            assert!(w.iter().all(|(_, w)| (0.0..=1.0).contains(w)), "{w:?}");
        }
    }
    assert!(with_medium > 300, "{with_medium}");
}

#[test]
fn medium_vertices_that_kept_their_merges_would_not_sum_to_one() {
    // A medium vertex updated as a surface (cosine one, but its merging kept in the
    // recursion) while no merge happens there: with merging on, the sums miss one.
    let mut rng = Rng(23);
    let mut worst = 0.0f64;
    for _ in 0..50 {
        let mut path = RandomPath::with_media(&mut rng, 5);
        path.medium[2] = true;
        path.cos_back[1] = 1.0;
        path.cos_fwd[2] = 1.0;
        let f = MisFactors::new(1000.0, Some(0.05));
        let right: f64 = path.weights(&f, true).iter().map(|w| f64::from(w.1)).sum();
        assert!((right - 1.0).abs() < 1e-3, "{right}");
        // The same numbers with z_2's recursion as a surface's, its merge still excluded.
        let wrong = {
            let mut as_surface = RandomPath { ..path.clone() };
            as_surface.medium[2] = false;
            let w = as_surface.weights(&f, true);
            w.iter()
                .filter(|(name, _)| name != "merge 2")
                .map(|w| f64::from(w.1))
                .sum::<f64>()
        };
        worst = worst.max((wrong - 1.0).abs());
    }
    assert!(worst > 1e-2, "{worst}");
}

#[test]
fn the_weight_test_fails_on_a_wrong_recursion() {
    // A camera start that forgets the light paths' count: the sums are no longer one.
    let mut rng = Rng(11);
    let path = RandomPath::new(&mut rng, 4);
    let f = MisFactors::new(1000.0, None);
    let wrong = MisFactors { n_light: 1.0, ..f };
    let light = path.light_at(3, &f);
    let cam_pdf_a = path.camera_pdf_w * path.cos_fwd[3] / path.dist2[3];
    let good: f32 = path.weights(&f, false).iter().map(|w| w.1).sum();
    let bad = good - weight_light_tracing(&light, &f, cam_pdf_a, path.pdf_camera[3])
        + weight_light_tracing(&light, &wrong, cam_pdf_a, path.pdf_camera[3]);
    assert!((good - 1.0).abs() < 1e-4);
    assert!((bad - 1.0).abs() > 1e-2, "{bad}");
}

#[test]
fn weights_match_the_power_heuristic_of_the_path_densities() {
    // Independently of the recursion: the density of the whole path under strategy s
    // (light vertices z_0 .. z_(s-1), camera vertices z_s .. z_k) is the product of the
    // area densities of its vertices, times n_light for light tracing (that many samples
    // per pixel); the weight is p_s^2 / sum p^2.
    let mut rng = Rng(3);
    for (trial, k) in (2..8).chain(2..8).chain(2..8).enumerate() {
        // Surfaces only, or with medium vertices (their cosines one); the third round from
        // the environment (z_0 at infinity: its measure is the direction's solid angle).
        let mut p = if rng.next() < 0.5 {
            RandomPath::new(&mut rng, k)
        } else {
            RandomPath::with_media(&mut rng, k)
        };
        if trial >= 12 {
            p.infinite = true;
            p.cos_fwd[0] = 1.0;
        }
        let n_light = 300.0;
        let g = |x: f32| f64::from(x);
        // z_i from z_(i+1) by the camera walk.
        let camera_a = |i: usize| {
            let dir = if i + 1 == k {
                g(p.camera_pdf_w)
            } else {
                g(p.pdf_camera[i + 1])
            };
            if i == 0 && p.infinite {
                return dir;
            }
            dir * g(p.cos_fwd[i]) / g(p.dist2[i])
        };
        // z_i (i >= 2) from z_(i-1) by the light walk.
        let light_a = |i: usize| g(p.pdf_light[i - 1]) * g(p.cos_back[i - 1]) / g(p.dist2[i - 1]);
        let density = |s: usize| -> f64 {
            let mut d = match s {
                0 => 1.0,
                1 => g(p.direct_pdf_a),
                // z_0 and z_1 by emission: the point, then the direction to z_1 (from
                // infinity: the direction, then z_1 on the disc across it).
                _ if p.infinite => g(p.emission_pdf_w) * g(p.cos_back[0]),
                _ => g(p.emission_pdf_w) * g(p.cos_back[0]) / g(p.dist2[0]),
            };
            for i in 2..s {
                d *= light_a(i);
            }
            for i in s..k {
                d *= camera_a(i);
            }
            if s == k {
                d *= f64::from(n_light);
            }
            d
        };
        let pd: Vec<f64> = (0..=k).map(density).collect();
        let total: f64 = pd.iter().map(|x| x * x).sum();
        let f = MisFactors::new(n_light, None);
        let w = p.weights(&f, false);
        let find = |name: &str| f64::from(w.iter().find(|(n, _)| n == name).unwrap().1);
        let mut expected = vec![("s=0".to_string(), pd[0]), ("s=1".into(), pd[1])];
        for j in 1..k - 1 {
            expected.push((format!("connect {j}"), pd[j + 1]));
        }
        expected.push(("t=1".into(), pd[k]));
        for (name, d) in expected {
            let want = d * d / total;
            let got = find(&name);
            assert!(
                (got - want).abs() < 1e-3 * want.max(1e-3),
                "k = {k}, {name}: weight {got}, power heuristic {want}"
            );
        }
    }
}

// ---------------------------------------------------------------- emission densities

#[test]
fn emission_densities_match_the_emission_sampler() {
    use caustic_core::light::Light;
    use caustic_core::sampling::uniform_sphere;
    // For each light: (1) the direction density integrates to one over the sphere (the
    // mean of 4 pi pdf over uniform directions), and (2) it is the density the sampler
    // draws from: the mean of a test function g over the sampler's draws equals the mean
    // of 4 pi g pdf over uniform directions, g(w) = (w . a + 1)^2 for an axis a.
    let desc = {
        let mut d = common::cornell(true, 4, 4);
        d.point_lights
            .push(common::point_light([0.2, 1.0, 0.1], [1.0, 1.0, 1.0]));
        d.spot_lights.push(caustic_core::desc::SpotLightDesc {
            position: caustic_core::Vec3::new(0.0, 1.5, 0.0),
            direction: caustic_core::Vec3::new(0.3, -1.0, 0.2),
            intensity: Color::ONE,
            inner_angle: 0.2,
            outer_angle: 0.6,
        });
        d
    };
    let scene = Scene::build(&desc);
    let n = 200_000;
    let mut rng = Rng(5);
    let mut checked = 0;
    let mean_se = |xs: &[f64]| {
        let m = xs.iter().sum::<f64>() / xs.len() as f64;
        let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() as f64 - 1.0);
        (m, (v / xs.len() as f64).sqrt())
    };
    for light in &scene.lights {
        let mut u2 = || glam::Vec2::new(rng.next(), rng.next());
        let normal = light.sample_le(u2(), u2()).normal;
        let axis = match light {
            Light::Spot { direction, .. } => *direction,
            Light::Point { .. } => glam::Vec3A::Y,
            Light::Triangle { .. } => normal,
            _ => continue,
        };
        let g = |w: glam::Vec3A| f64::from((w.dot(axis) + 1.0).powi(2));
        let four_pi = 4.0 * std::f64::consts::PI;
        let (mut total, mut expected, mut drawn) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..n {
            let w = uniform_sphere(u2());
            let pdf = f64::from(light.pdf_le(normal, w).1);
            total.push(four_pi * pdf);
            expected.push(four_pi * pdf * g(w));
            let e = light.sample_le(u2(), u2());
            let (pos, dir) = light.pdf_le(e.normal, e.dir);
            assert!(pos > 0.0 && dir > 0.0, "{light:?}: {pos} {dir}");
            drawn.push(g(e.dir));
        }
        let (t, st) = mean_se(&total);
        assert!(
            (t - 1.0).abs() < 5.0 * st + 1e-6,
            "{light:?}: integrates to {t} +- {st}"
        );
        let ((a, sa), (b, sb)) = (mean_se(&expected), mean_se(&drawn));
        let se = (sa * sa + sb * sb).sqrt();
        assert!(
            (a - b).abs() < 5.0 * se,
            "{light:?}: {a} +- {sa} against {b} +- {sb}"
        );
        // The test sees a wrong density: a uniform hemisphere instead of the cosine.
        if matches!(light, Light::Triangle { .. }) {
            let wrong: Vec<f64> = (0..n)
                .map(|_| {
                    let w = uniform_sphere(u2());
                    if w.dot(normal) > 0.0 { 2.0 * g(w) } else { 0.0 }
                })
                .collect();
            let (c, sc) = mean_se(&wrong);
            assert!((c - b).abs() > 5.0 * (sc * sc + sb * sb).sqrt(), "{c} {b}");
        }
        checked += 1;
    }
    assert!(checked >= 4, "{checked}");
}

// ---------------------------------------------------------------- renders

/// Asserts that `a` and `b` agree per region and channel within `k` combined standard
/// errors, and that the test could see a `sensitivity` relative error of the mean.
fn assert_agree(name: &str, a: &[[(f64, f64); 3]], b: &[[(f64, f64); 3]], sensitivity: f64) {
    let mut worst = 0.0f64;
    for (r, (ra, rb)) in a.iter().zip(b).enumerate() {
        for c in 0..3 {
            let ((ma, sa), (mb, sb)) = (ra[c], rb[c]);
            let se = (sa * sa + sb * sb).sqrt();
            let z = (ma - mb) / se.max(1e-12);
            worst = worst.max(z.abs());
            assert!(
                z.abs() < 5.0,
                "{name}: region {r} channel {c}: {ma} +- {sa} against {mb} +- {sb} (z = {z:.2})"
            );
            if mb > 0.05 {
                assert!(
                    5.0 * se < sensitivity * mb,
                    "{name}: region {r} channel {c}: too noisy to see {sensitivity}: {se} of {mb}"
                );
            }
        }
    }
    eprintln!("{name}: worst |z| {worst:.2}");
}

#[test]
fn bdpt_agrees_with_the_path_tracer_on_the_diffuse_box() {
    let desc = common::cornell(false, 16, 16);
    let path = region_stats(&desc, IntegratorKind::Path, 256, 12, 2, |_| {});
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 64, 12, 2, |_| {});
    assert_agree("bdpt, cornell-diffuse", &bdpt, &path, 0.03);
}

#[test]
fn bdpt_agrees_with_the_path_tracer_on_the_box_with_mirror_and_glass() {
    let desc = common::cornell(true, 16, 16);
    let path = region_stats(&desc, IntegratorKind::Path, 512, 12, 2, |_| {});
    let bdpt = region_stats(&desc, IntegratorKind::Bdpt, 64, 12, 2, |_| {});
    // The caustic region is the path tracer's noisiest: 8 % is what 512 spp can see there.
    assert_agree("bdpt, cornell-spheres", &bdpt, &path, 0.08);
}

#[test]
fn light_tracing_alone_agrees_with_the_path_tracer_on_the_diffuse_box() {
    let desc = common::cornell(false, 16, 16);
    let path = region_stats(&desc, IntegratorKind::Path, 256, 12, 2, |_| {});
    let only_light_tracing = |i: &mut Integrator| {
        if let Integrator::Vcm(v) = i {
            v.light_tracing_only = true;
        }
    };
    let lt = region_stats(&desc, IntegratorKind::Bdpt, 128, 12, 2, only_light_tracing);
    assert_agree("light tracing, cornell-diffuse", &lt, &path, 0.05);
    // The switch changes the estimate (it is not the full bidirectional one).
    let full = render_image(&desc, IntegratorKind::Bdpt, 4, 1);
    let alone = render_with(&desc, IntegratorKind::Bdpt, 4, 1, only_light_tracing);
    assert_ne!(raw(&full), raw(&alone));
}

/// The mean of `film` over the pixel rectangle of fractions `x0..x1`, `y0..y1`.
fn rect_mean(film: &Film, x: (f32, f32), y: (f32, f32)) -> f64 {
    let (w, h) = (film.width() as f32, film.height() as f32);
    let (mut sum, mut n) = (0.0, 0);
    for py in (y.0 * h) as u32..(y.1 * h) as u32 {
        for px in (x.0 * w) as u32..(x.1 * w) as u32 {
            sum += film.pixel_f64(px, py).iter().sum::<f64>() / 3.0;
            n += 1;
        }
    }
    sum / f64::from(n)
}

#[test]
fn vcm_converges_to_the_path_tracers_mean_on_the_box_with_mirror_and_glass() {
    let desc = common::cornell(true, 16, 16);
    // The caustic of the glass sphere on the floor, as the 128 x 128 BDPT render shows it.
    let caustic = ((0.625, 0.8125), (0.8125, 1.0));
    let whole = ((0.0, 1.0), (0.0, 1.0));
    let path: Vec<Film> = (0..4)
        .map(|s| render_image(&desc, IntegratorKind::Path, 2048, 10 + s))
        .collect();
    let mean_of = |films: &[Film], r: ((f32, f32), (f32, f32))| {
        films.iter().map(|f| rect_mean(f, r.0, r.1)).sum::<f64>() / films.len() as f64
    };
    let (ref_mean, ref_caustic) = (mean_of(&path, whole), mean_of(&path, caustic));
    let errors: Vec<(u32, f64, f64)> = [16u32, 256]
        .into_iter()
        .map(|passes| {
            let vcm: Vec<Film> = (0..2)
                .map(|s| render_image(&desc, IntegratorKind::Vcm, passes, 20 + s))
                .collect();
            let e_mean = mean_of(&vcm, whole) / ref_mean - 1.0;
            let e_caustic = mean_of(&vcm, caustic) / ref_caustic - 1.0;
            eprintln!("vcm, {passes} passes: image mean {e_mean:+.4}, caustic {e_caustic:+.4}");
            (passes, e_mean, e_caustic)
        })
        .collect();
    let (_, m16, c16) = errors[0];
    let (_, m256, c256) = errors[1];
    assert!(m256.abs() < 0.01, "image mean off by {m256}");
    assert!(c256.abs() < 0.05, "caustic off by {c256}");
    assert!(
        c256.abs() <= c16.abs() + 0.005 && m256.abs() <= m16.abs() + 0.005,
        "{errors:?}"
    );
}

#[test]
fn renders_are_the_same_bits_on_any_threads_resumed_and_split() {
    // 40 x 36: three columns of tiles and a ragged edge.
    let (w, h) = (40, 36);
    let desc = common::cornell(true, w, h);
    let scene = Scene::build(&desc);
    for kind in [IntegratorKind::Bdpt, IntegratorKind::Vcm] {
        let integrator = Integrator::new(&scene, kind).unwrap();
        let total = 6;
        let mut whole = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..total,
            Part::WHOLE,
            1,
            &mut whole,
        );
        let mut three = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..total,
            Part::WHOLE,
            3,
            &mut three,
        );
        assert_eq!(raw(&whole), raw(&three), "{kind:?}: threads");

        // Stopped after two passes, stored, read back and finished.
        let mut first = Film::new(w, h);
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            0..2,
            Part::WHOLE,
            2,
            &mut first,
        );
        let mut resumed = Film::read_raw(w, h, &raw(&first)).unwrap();
        passes_into(
            &scene,
            &integrator,
            5,
            total,
            2..total,
            Part::WHOLE,
            2,
            &mut resumed,
        );
        assert_eq!(raw(&resumed), raw(&whole), "{kind:?}: resumed");

        // Three parts, assembled tile by tile and added as films.
        let count = 3;
        let parts: Vec<Film> = (0..count)
            .map(|index| {
                let mut film = Film::new(w, h);
                let part = Part { index, count };
                passes_into(&scene, &integrator, 5, total, 0..total, part, 2, &mut film);
                film
            })
            .collect();
        let mut assembled = Film::new(w, h);
        for (i, tile) in assembled.tiles(TILE_SIZE).iter().enumerate() {
            let src = &parts[i % count as usize];
            assembled.copy_rect_from(src, tile.x0(), tile.y0(), tile.width(), tile.height());
        }
        assert_eq!(raw(&assembled), raw(&whole), "{kind:?}: parts assembled");
        let mut added = parts[0].clone();
        for p in &parts[1..] {
            added.merge(p).unwrap();
        }
        assert_eq!(raw(&added), raw(&whole), "{kind:?}: parts added");
        // The splats reached the film: light tracing is on.
        assert!(whole.mean_color().max_element() > 0.0);
    }
}

#[test]
fn bdpt_agrees_with_the_path_tracer_with_every_kind_of_light_and_glossy_surfaces() {
    use caustic_core::Vec3;
    use caustic_core::desc::{DirectionalLightDesc, SpotLightDesc};
    use caustic_core::material::Bsdf;
    // The Cornell box without its spheres (point-like lights and smooth specular surfaces
    // make caustics the path tracer cannot find), a plastic red wall and a glossy green
    // one, a point, a spot and a directional light (through the open front) and a
    // background that is not black.
    let mut d = common::cornell(false, 16, 16);
    d.materials[1].bsdf = Bsdf::Plastic {
        kd: Color::new(0.5, 0.1, 0.1),
        ks: Color::splat(0.3),
        exponent: 30.0,
    };
    d.materials[2].bsdf = Bsdf::Reflective {
        tint: Color::new(0.2, 0.6, 0.2),
        exponent: Some(20.0),
    };
    d.point_lights
        .push(common::point_light([0.5, 1.5, 0.3], [0.6, 0.6, 0.6]));
    d.spot_lights.push(SpotLightDesc {
        position: Vec3::new(-0.6, 1.8, 0.5),
        direction: Vec3::new(0.3, -1.0, -0.2),
        intensity: Color::new(1.0, 1.5, 2.0),
        inner_angle: 0.3,
        outer_angle: 0.5,
    });
    d.directional_lights.push(DirectionalLightDesc {
        direction: Vec3::new(0.2, -0.4, -1.0),
        irradiance: Color::new(0.5, 0.4, 0.3),
    });
    d.background = Color::new(0.1, 0.15, 0.2);
    // And a small emissive sphere (sampled by the cone it subtends).
    let mut glow = caustic_core::material::Material::new("glow", Bsdf::BLACK);
    glow.emission = Color::new(8.0, 12.0, 4.0);
    d.materials.push(glow);
    d.objects.push(common::object(
        "glow",
        caustic_core::desc::ShapeDesc::Sphere {
            center: Vec3::new(-0.5, 0.2, 0.45),
            radius: 0.12,
        },
        d.materials.len() as u32 - 1,
    ));
    let path = region_stats(&d, IntegratorKind::Path, 256, 12, 2, |_| {});
    let bdpt = region_stats(&d, IntegratorKind::Bdpt, 64, 12, 2, |_| {});
    assert_agree("bdpt, every light", &bdpt, &path, 0.05);
}
