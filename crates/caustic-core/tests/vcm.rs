//! Bidirectional path tracing (`--integrator bdpt`) and vertex connection and merging
//! (`--integrator vcm`): the MIS weights of every strategy sum to one, the emission
//! densities match their sampler, both agree with the path tracer per channel and region
//! within the standard error, light tracing alone agrees too, and renders are the same
//! bits on any number of threads, resumed, split into parts or merged.

mod common;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::integrator::vcm::mis::{
    MisFactors, SubpathMis, weight_connection, weight_emission_hit, weight_light_sample,
    weight_light_tracing, weight_merge,
};
use caustic_core::render::{
    Part, PassJob, RenderRequest, TILE_SIZE, render, render_pass, thread_pool,
};
use caustic_core::world::Scene;
use std::sync::atomic::AtomicBool;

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
            m.hit(self.dist2[i - 1], self.cos_back[i - 1], true);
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
            s.hit(self.dist2[i], self.cos_fwd[i], true);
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
        // No light vertex: the camera walk reaches the light.
        let cam0 = self.camera_at(0, f);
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
                    self.direct_pdf_a * self.dist2[0] / self.cos_fwd[0],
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
            for j in 1..k {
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
    for k in 2..8 {
        let p = RandomPath::new(&mut rng, k);
        let n_light = 300.0;
        let g = |x: f32| f64::from(x);
        // z_i from z_(i+1) by the camera walk.
        let camera_a = |i: usize| {
            let dir = if i + 1 == k {
                g(p.camera_pdf_w)
            } else {
                g(p.pdf_camera[i + 1])
            };
            dir * g(p.cos_fwd[i]) / g(p.dist2[i])
        };
        // z_i (i >= 2) from z_(i-1) by the light walk.
        let light_a = |i: usize| g(p.pdf_light[i - 1]) * g(p.cos_back[i - 1]) / g(p.dist2[i - 1]);
        let density = |s: usize| -> f64 {
            let mut d = match s {
                0 => 1.0,
                1 => g(p.direct_pdf_a),
                // z_0 and z_1 by emission: the point, then the direction to z_1.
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
