//! The path tracer against answers known in closed form, rendered through
//! `caustic_core::render::render`:
//!
//! - white furnace: objects that neither absorb nor emit, in a uniform environment of
//!   radiance 1, are invisible (every pixel 1); an object of albedo a(wo) in it has
//!   radiance a(wo) where no reflected ray comes back to it (a convex object);
//! - a closed diffuse sphere of albedo rho and emission Le seen from inside has radiance
//!   Le / (1 - rho) everywhere (Le (1 + rho + ... + rho^k) with at most k bounces);
//! - the error of a render against a long one falls like 1/sqrt(spp);
//! - path tracing and Whitted agree where there is only direct light from point lights.
//!
//! # Tolerances
//!
//! Every render is repeated R times with different seeds at one sample per pixel, so the
//! R values of a pixel are independent, identically distributed samples. (Several
//! stratified samples per replica would make the replica means lumpy: with 4 samples the
//! choice between two lights of probabilities 0.72 and 0.28 is 3:1 in 88% of the
//! replicas and 2:2 in the rest, so a few dozen replicas can all fall in the majority case
//! and show a tiny spread around a value 4% off.)
//!
//! The checks are on blocks of 4 x 4 pixels (a block's value in a replica is the mean of
//! its pixels) and on the whole image. Single pixels are too small: some events that
//! matter to a pixel's mean are rarer than 1/R (e.g. a Russian-roulette kill in the
//! glass sphere, about 1 path in 500), so a pixel's R samples often miss them and its
//! sample variance, hence its standard error, is underestimated; a block sees 16 times as
//! many. A block's estimate is the mean of its R values and its standard error their
//! sample standard deviation over sqrt(R); the deviation over the standard error follows
//! Student's t with R - 1 degrees of freedom. The acceptance bound is the two-sided t
//! quantile at level 1e-4 / (blocks x channels) (Bonferroni: a correct renderer fails any
//! block of a test with probability at most 1e-4), widened by the one-term Cornish-Fisher
//! correction (z^2 - 1) |g| / (6 sqrt R) for the measured skewness g of the block's
//! values (path radiance is skewed, and the mean of R samples is only approximately
//! normal so far out in the tail). Noise-free cases (a convex Lambert sphere: every path
//! has the same value) get an absolute floor of 1e-5 relative for the f32 arithmetic.
//! The mean over the whole image is checked the same way at level 1e-4 / channels; it is
//! far more sensitive to a small bias than any block.

mod common;

use caustic_core::Color;
use caustic_core::desc::{CameraDesc, IntegratorKind, SceneDesc, ShapeDesc};
use caustic_core::film::Film;
use caustic_core::integrator::Integrator;
use caustic_core::material::{Bsdf, Material};
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use glam::{Vec2, Vec3};
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::f64::consts::PI;

/// Family-wise level of the pixel checks of one test.
const FAMILY_ALPHA: f64 = 1e-4;

// ---------------------------------------------------------------- Student's t

/// The t with P(|T| > t) = alpha for Student's t with `dof` degrees of freedom.
fn t_quantile(alpha: f64, dof: f64) -> f64 {
    StudentsT::new(0.0, 1.0, dof)
        .expect("Student's t has positive degrees of freedom")
        .inverse_cdf(1.0 - 0.5 * alpha)
}

#[test]
fn student_t_quantiles_match_tables() {
    // Standard table values, two-sided.
    assert!((t_quantile(0.05, 10.0) - 2.228_138_851_986_5).abs() < 1e-6);
    assert!((t_quantile(0.01, 5.0) - 4.032_142_983_557_536).abs() < 1e-6);
    assert!((t_quantile(0.5, 1.0) - 1.0).abs() < 1e-9, "Cauchy quartile");
    // As far out as the tests look (a block at 1e-4 / 768 with R = 256): the quantile's
    // tail probability is right to 0.1 %.
    let t = StudentsT::new(0.0, 1.0, 255.0).unwrap();
    let alpha = 1e-4 / 768.0;
    let tail = 2.0 * t.sf(t_quantile(alpha, 255.0));
    assert!((tail / alpha - 1.0).abs() < 1e-3, "{tail} vs {alpha}");
    // Many dof: 1.960201 at 10^4 (near the normal quantile 1.959964). statrs 0.18 drifts
    // beyond: 1.959848 at 10^6, 1.2e-4 low; the tests here use at most 255 dof.
    assert!((t_quantile(0.05, 1e4) - 1.960_201).abs() < 1e-5);
}

// ---------------------------------------------------------------- rendering replicas

/// R independent renders of the same scene (seeds `seed..seed + R`).
struct Replicas {
    width: u32,
    height: u32,
    /// values[r][pixel]
    values: Vec<Vec<[f64; 3]>>,
}

fn render_film(scene: &Scene, integrator: &Integrator, spp: u32, seed: u64) -> Film {
    let mut film = Film::new(scene.camera.width(), scene.camera.height());
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: None,
    };
    let report = render(scene, integrator, &request, &mut film, &|_| {}).unwrap();
    assert_eq!(report.dropped_samples, 0, "NaN or infinite samples");
    film
}

fn film_values(film: &Film) -> Vec<[f64; 3]> {
    let mut v = Vec::with_capacity((film.width() * film.height()) as usize);
    for y in 0..film.height() {
        for x in 0..film.width() {
            v.push(film.pixel_f64(x, y));
        }
    }
    v
}

fn render_replicas(
    desc: &SceneDesc,
    kind: IntegratorKind,
    spp: u32,
    r: u32,
    seed: u64,
) -> Replicas {
    let scene = Scene::build(desc);
    let integrator = Integrator::new(&scene, kind).unwrap();
    let values = (0..r)
        .map(|i| film_values(&render_film(&scene, &integrator, spp, seed + i as u64)))
        .collect();
    Replicas {
        width: desc.camera.width,
        height: desc.camera.height,
        values,
    }
}

impl Replicas {
    fn count(&self) -> usize {
        self.values.len()
    }

    /// Mean, standard error and sample skewness over the replicas of the average of
    /// `pixels` in channel `c`.
    fn cell_stats(&self, pixels: &[usize], c: usize) -> (f64, f64, f64) {
        let values: Vec<f64> = self
            .values
            .iter()
            .map(|v| pixels.iter().map(|&i| v[i][c]).sum::<f64>() / pixels.len() as f64)
            .collect();
        let r = values.len() as f64;
        let mean = values.iter().sum::<f64>() / r;
        let m2 = values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / r;
        let m3 = values.iter().map(|x| (x - mean).powi(3)).sum::<f64>() / r;
        let skew = if m2 > 0.0 { m3 / m2.powf(1.5) } else { 0.0 };
        (mean, (m2 / (r - 1.0)).sqrt(), skew)
    }

    /// Row-major indices of the pixels of the `BLOCK` x `BLOCK` block `(bx, by)`.
    fn block(&self, bx: u32, by: u32) -> Vec<usize> {
        let mut v = Vec::new();
        for y in by * BLOCK..((by + 1) * BLOCK).min(self.height) {
            for x in bx * BLOCK..((bx + 1) * BLOCK).min(self.width) {
                v.push((y * self.width + x) as usize);
            }
        }
        v
    }

    fn blocks(&self) -> Vec<Vec<usize>> {
        let (nx, ny) = (self.width.div_ceil(BLOCK), self.height.div_ceil(BLOCK));
        (0..ny)
            .flat_map(|by| (0..nx).map(move |bx| (bx, by)))
            .map(|(bx, by)| self.block(bx, by))
            .collect()
    }
}

/// Edge of the square blocks of pixels that the checks average over.
const BLOCK: u32 = 4;

/// The two-sided bound on |mean - expected| / se at level `alpha` for the mean of `r`
/// samples of skewness `skew` (t quantile, one-term Cornish-Fisher correction).
fn bound(alpha: f64, r: usize, skew: f64) -> f64 {
    let t = t_quantile(alpha, (r - 1) as f64);
    t + (t * t - 1.0) * skew.abs() / (6.0 * (r as f64).sqrt())
}

/// Checks every block of pixels for which `expected` gives values (a pixel's value and
/// the known error of that value, e.g. from quadrature; pixels without one are left out),
/// and the mean over all those pixels, as described at the top.
fn assert_matches(
    name: &str,
    rep: &Replicas,
    expected: &dyn Fn(u32, u32) -> Option<([f64; 3], f64)>,
) {
    let known = |i: usize| expected(i as u32 % rep.width, i as u32 / rep.width);
    let cells: Vec<Vec<usize>> = rep
        .blocks()
        .into_iter()
        .map(|b| {
            b.into_iter()
                .filter(|&i| known(i).is_some())
                .collect::<Vec<_>>()
        })
        .filter(|b| !b.is_empty())
        .collect();
    assert!(!cells.is_empty(), "{name}: no pixel to check");
    let all: Vec<usize> = cells.iter().flatten().copied().collect();
    let alpha = FAMILY_ALPHA / (cells.len() * 3) as f64;
    let check = |pixels: &[usize], alpha: f64, what: &str| {
        for c in 0..3 {
            let n = pixels.len() as f64;
            let e = pixels.iter().map(|&i| known(i).unwrap().0[c]).sum::<f64>() / n;
            let err = pixels.iter().map(|&i| known(i).unwrap().1).sum::<f64>() / n;
            let (mean, se, skew) = rep.cell_stats(pixels, c);
            let z = bound(alpha, rep.count(), skew);
            let tol = z * se + 1e-5 * e.abs().max(1e-3) + err;
            let first = pixels[0] as u32;
            assert!(
                (mean - e).abs() <= tol,
                "{name}: {what} from pixel ({}, {}), channel {c}: {mean:.6} +- {se:.2e}, \
                 expected {e:.6} (bound {tol:.2e} = {z:.2} se + floor)",
                first % rep.width,
                first / rep.width,
            );
        }
    };
    for cell in &cells {
        check(cell, alpha, "block");
    }
    check(&all, FAMILY_ALPHA / 3.0, "the mean of the image");
}

// ---------------------------------------------------------------- scenes

const W: u32 = 32;
const H: u32 = 32;

fn sphere(center: [f32; 3], radius: f32) -> ShapeDesc {
    ShapeDesc::Sphere {
        center: Vec3::from(center),
        radius,
    }
}

/// One unit sphere at the origin of `material`, seen from z = 4, in a uniform
/// environment of radiance 1.
fn furnace_sphere(bsdf: Bsdf) -> SceneDesc {
    let mut desc = SceneDesc {
        camera: CameraDesc {
            eye: Vec3::new(0.0, 0.0, 4.0),
            look_at: Vec3::ZERO,
            up: Vec3::Y,
            fov_x_degrees: 36.0,
            width: W,
            height: H,
            ..Default::default()
        },
        materials: vec![Material::new("m", bsdf)],
        objects: vec![common::object("ball", sphere([0.0, 0.0, 0.0], 1.0), 0)],
        background: Color::ONE,
        ..Default::default()
    };
    desc.render.integrator = IntegratorKind::Path;
    desc
}

fn everywhere(value: f64) -> impl Fn(u32, u32) -> Option<([f64; 3], f64)> {
    move |_, _| Some(([value; 3], 0.0))
}

/// Replicas (independent one-sample renders) per test.
const R: u32 = 256;

#[test]
fn lossless_spheres_vanish_in_the_white_furnace() {
    let models = [
        ("Lambert albedo 1", Bsdf::Diffuse { albedo: Color::ONE }),
        (
            "mirror",
            Bsdf::Reflective {
                tint: Color::ONE,
                exponent: None,
            },
        ),
        (
            "smooth glass",
            Bsdf::Transmissive {
                ior: 1.5,
                exponent: None,
                absorption: Color::ZERO,
            },
        ),
    ];
    for (k, (name, bsdf)) in models.into_iter().enumerate() {
        let rep = render_replicas(
            &furnace_sphere(bsdf),
            IntegratorKind::Path,
            1,
            R,
            100 * k as u64,
        );
        assert_matches(name, &rep, &everywhere(1.0));
    }
}

/// The Cornell box with every surface white (albedo 1, the lamp too and not emitting),
/// the mirror and glass spheres lossless, open at the front, in the furnace: long paths
/// between the walls, so Russian roulette (with its eta^2 correction in the glass) and
/// specular chains all have to be unbiased for the image to be exactly 1.
#[test]
fn lossless_cornell_box_vanishes_in_the_white_furnace() {
    let mut desc = common::cornell(true, W, H);
    for m in &mut desc.materials {
        if matches!(m.bsdf, Bsdf::Diffuse { .. }) {
            *m = Material::new(m.name.clone(), Bsdf::Diffuse { albedo: Color::ONE });
        }
    }
    assert!(desc.materials.iter().all(|m| !m.is_emissive()));
    desc.background = Color::ONE;
    desc.render.integrator = IntegratorKind::Path;
    let rep = render_replicas(&desc, IntegratorKind::Path, 1, R, 7);
    assert_matches("white cornell box", &rep, &everywhere(1.0));
}

/// Per pixel: `None` for pixels on the silhouette of the unit sphere at the origin (some
/// rays within 2% of the radius of its edge), otherwise the pixel-area average of
/// `on_sphere(cos theta_o)` (`off` where rays miss), by a 8 x 8 midpoint rule, with the
/// rule's error estimated as twice its change from a 4 x 4 rule.
fn sphere_pixels(
    desc: &SceneDesc,
    on_sphere: &dyn Fn(f64) -> [f64; 3],
    off: [f64; 3],
) -> Vec<Option<([f64; 3], f64)>> {
    let camera = caustic_core::camera::Camera::new(&desc.camera);
    let grid = |x: u32, y: u32, m: u32| -> Option<[f64; 3]> {
        let mut sum = [0.0f64; 3];
        let (mut hit, mut miss) = (false, false);
        for (o, d) in common::sub_pixel_rays(&camera, x, y, m) {
            let b = o.dot(d);
            let dist2 = o.length_squared() - b * b;
            let v = if dist2 < 0.98f64.powi(2) {
                hit = true;
                let t = -b - (1.0 - dist2).sqrt();
                let normal = (o + d * t).normalize();
                on_sphere(-d.dot(normal))
            } else if dist2 > 1.02f64.powi(2) {
                miss = true;
                off
            } else {
                return None;
            };
            for c in 0..3 {
                sum[c] += v[c] / (m * m) as f64;
            }
        }
        (!(hit && miss)).then_some(sum)
    };
    let pixel = |x: u32, y: u32| {
        let fine = grid(x, y, 8)?;
        let coarse = grid(x, y, 4)?;
        let err = (0..3)
            .map(|c| (fine[c] - coarse[c]).abs())
            .fold(0.0, f64::max);
        Some((fine, 2.0 * err))
    };
    (0..desc.camera.height)
        .flat_map(|y| (0..desc.camera.width).map(move |x| (x, y)))
        .map(|(x, y)| pixel(x, y))
        .collect()
}

#[test]
fn half_albedo_lambert_sphere_has_radiance_one_half() {
    // Convex: every reflected ray escapes to the environment, so L = albedo * 1.
    let desc = furnace_sphere(Bsdf::Diffuse {
        albedo: Color::splat(0.5),
    });
    let rep = render_replicas(&desc, IntegratorKind::Path, 1, R, 11);
    let expected = sphere_pixels(&desc, &|_| [0.5; 3], [1.0; 3]);
    assert_matches("Lambert 0.5 sphere", &rep, &|x, y| {
        expected[(y * W + x) as usize]
    });
}

/// The pixel jitter must cover the whole pixel at every sample count, not only at
/// squares: the silhouette of the Lambert 0.5 sphere (0.5 on the sphere, 1 off it) is
/// rendered at `spp` samples per replica and each pixel must equal 1 - 0.5 c, c the pixel
/// area the sphere covers (64 x 64 midpoint rule; its error, about one sub-cell row of
/// the edge, 1/64 of 0.5, is added to the bound). Replicas of several stratified samples
/// have a bounded, discrete distribution here (no light choice), so the t bound holds.
///
/// This failed for 8 and 32 samples before commit 7599c02: `Sampler::pixel_jitter` put
/// sample `s` in cell `permute(s, spp)` of an m x n grid with m n > spp, so the cells
/// numbered spp..m n (the bottom-right corner of every pixel) were never sampled and
/// pixels along edges were biased by up to (m n - spp) / (m n) of the contrast.
#[test]
fn silhouettes_are_unbiased_at_any_sample_count() {
    let desc = furnace_sphere(Bsdf::Diffuse {
        albedo: Color::splat(0.5),
    });
    let camera = caustic_core::camera::Camera::new(&desc.camera);
    let coverage = |x: u32, y: u32| -> f64 {
        let m = 64;
        let rays = common::sub_pixel_rays(&camera, x, y, m);
        let hits = rays
            .iter()
            .filter(|(o, d)| o.length_squared() - o.dot(*d).powi(2) < 1.0)
            .count();
        hits as f64 / (m * m) as f64
    };
    let expected: Vec<Option<([f64; 3], f64)>> = (0..H)
        .flat_map(|y| (0..W).map(move |x| (x, y)))
        .map(|(x, y)| {
            let c = coverage(x, y);
            // Only the silhouette: pixels partly covered.
            (c > 0.0 && c < 1.0).then_some(([1.0 - 0.5 * c; 3], 0.5 / 64.0))
        })
        .collect();
    for (k, spp) in [4u32, 8, 32].into_iter().enumerate() {
        let rep = render_replicas(&desc, IntegratorKind::Path, spp, 64, 900 + 100 * k as u64);
        assert_matches(&format!("silhouette at {spp} spp"), &rep, &|x, y| {
            expected[(y * W + x) as usize]
        });
    }
}

/// Directional albedo of the glossy lobe ks (n+2)/(2 pi) cos^n(alpha) with ks = 1, at
/// incidence `theta_o`: with u = cos(alpha) about the mirror direction,
/// A = (n+2)/(2 pi) integral_0^1 u^n Phi(u) du, Phi(u) = integral max(cos theta_i, 0) dphi,
/// cos theta_i = u cos(theta_o) + sqrt(1 - u^2) sin(theta_o) cos(phi), whose positive part
/// integrates over phi in closed form. The u integral is composite 8-point Gauss-Legendre
/// in v = 1 - u on geometrically graded panels (v from 1e-9 doubling to 1, so that a lobe
/// of any width is resolved), each split in 4, with an extra edge where the lobe meets
/// the horizon (u = sin theta_o, where Phi loses smoothness).
fn glossy_albedo(exponent: f64, theta_o: f64) -> f64 {
    const GL8: [(f64, f64); 8] = common::GAUSS_LEGENDRE_8;
    let (so, co) = theta_o.sin_cos();
    let phi_integral = |u: f64| -> f64 {
        let sin_a = (1.0 - u * u).max(0.0).sqrt();
        let (a, b) = (u * co, sin_a * so);
        if a >= b {
            2.0 * PI * a
        } else if a <= -b {
            0.0
        } else {
            let phi0 = (-a / b).acos();
            2.0 * (a * phi0 + b * phi0.sin())
        }
    };
    let mut edges = vec![0.0];
    let mut v = 1e-9;
    while v < 1.0 {
        edges.push(v);
        v *= 2.0;
    }
    edges.push(1.0);
    let kink = 1.0 - so;
    if kink > 0.0 && kink < 1.0 {
        edges.push(kink);
    }
    edges.sort_by(f64::total_cmp);
    let mut sum = 0.0;
    for pair in edges.windows(2) {
        let (v0, v1) = (pair[0], pair[1]);
        let h = (v1 - v0) / 4.0;
        for k in 0..4 {
            for &(x, w) in &GL8 {
                let v = v0 + h * (k as f64 + 0.5 + 0.5 * x);
                let u = 1.0 - v;
                sum += 0.5 * h * w * u.powf(exponent) * phi_integral(u);
            }
        }
    }
    (exponent + 2.0) / (2.0 * PI) * sum
}

/// A table of `glossy_albedo` every 0.05 degrees, linearly interpolated (error below
/// h^2/8 max|A''| < 1e-6).
fn glossy_albedo_table(exponent: f64) -> impl Fn(f64) -> f64 {
    let steps = 1800;
    let table: Vec<f64> = (0..=steps)
        .map(|i| glossy_albedo(exponent, 0.5 * PI * i as f64 / steps as f64))
        .collect();
    move |cos_o: f64| {
        let theta = cos_o.clamp(0.0, 1.0).acos();
        let x = theta / (0.5 * PI) * steps as f64;
        let i = (x as usize).min(steps - 1);
        let f = x - i as f64;
        table[i] * (1.0 - f) + table[i + 1] * f
    }
}

#[test]
fn glossy_albedo_quadrature_is_right() {
    // At normal incidence the lobe lies above the surface: albedo exactly 1. Without the
    // horizon, E[cos theta_i] = cos(theta_o) (n+1)/(n+2), so the albedo is cos(theta_o)
    // plus what the horizon cuts off (positive, tiny for a narrow lobe).
    for n in [1.0, 21.0, 2001.0] {
        assert!((glossy_albedo(n, 0.0) - 1.0).abs() < 1e-9, "n {n}");
        for theta in [0.3f64, 0.8, 1.2, 1.5] {
            let a = glossy_albedo(n, theta);
            assert!(
                a >= theta.cos() - 1e-9 && a <= 1.0,
                "n {n} theta {theta}: {a}"
            );
        }
    }
    assert!((glossy_albedo(2001.0, 0.8) - 0.8f64.cos()).abs() < 1e-9);
}

/// Glossy and plastic spheres in the furnace. The modified Phong lobe is energy
/// conserving but not energy preserving: the part of the lobe below the horizon is lost
/// and the sampled weight carries cos(theta_i), so its albedo is about cos(theta_o), not
/// 1 (exactly 1 only at normal incidence). So these spheres do not vanish; each pixel must
/// equal the albedo kd + ks A_n(theta_o) averaged over the pixel (A_n by quadrature above).
#[test]
fn glossy_and_plastic_spheres_show_their_albedo_in_the_furnace() {
    let cases = [
        (
            "glossy n 21",
            Bsdf::Reflective {
                tint: Color::ONE,
                exponent: Some(21.0),
            },
            0.0,
            1.0,
            21.0,
        ),
        (
            "glossy n 400",
            Bsdf::Reflective {
                tint: Color::ONE,
                exponent: Some(400.0),
            },
            0.0,
            1.0,
            400.0,
        ),
        (
            "plastic kd 0.5 ks 0.5 n 21",
            Bsdf::Plastic {
                kd: Color::splat(0.5),
                ks: Color::splat(0.5),
                exponent: 21.0,
            },
            0.5,
            0.5,
            21.0,
        ),
    ];
    for (k, (name, bsdf, kd, ks, n)) in cases.into_iter().enumerate() {
        let desc = furnace_sphere(bsdf);
        let albedo = glossy_albedo_table(n);
        let expected = sphere_pixels(&desc, &|cos_o| [kd + ks * albedo(cos_o); 3], [1.0; 3]);
        let rep = render_replicas(&desc, IntegratorKind::Path, 1, R, 200 + 50 * k as u64);
        assert_matches(name, &rep, &|x, y| expected[(y * W + x) as usize]);
        // And no block is brighter than the environment.
        let blocks = rep.blocks();
        for block in &blocks {
            let (mean, se, skew) = rep.cell_stats(block, 0);
            let b = bound(FAMILY_ALPHA / blocks.len() as f64, R as usize, skew);
            assert!(
                mean <= 1.0 + b * se + 1e-5,
                "{name}: block of pixel {} = {mean}",
                block[0]
            );
        }
    }
}

// ---------------------------------------------------------------- closed sphere

/// Seen from inside, a closed sphere of albedo rho emitting Le (both sides) has radiance
/// L = Le + rho L, i.e. Le / (1 - rho), everywhere: the emissive sphere is the only light
/// and also the only reflector, so every vertex adds light both through next-event
/// estimation and through the BSDF-sampled ray hitting the emitter, and the two must be
/// combined with MIS weights summing to 1. With at most k bounces the answer is
/// Le (1 + rho + ... + rho^k): k = 1 and 2 (no Russian roulette: it starts after 3
/// bounces) check the MIS combination on its own, unbounded paths check the roulette too.
#[test]
fn closed_diffuse_sphere_radiance_is_le_over_one_minus_rho() {
    let le = [1.0f64, 0.6, 0.3];
    let cases: [(f64, Option<u32>, u32, u32); 6] = [
        (0.5, None, 3, 1),
        (0.8, None, 3, 1),
        (0.8, None, 1, 3),
        (0.5, Some(1), 3, 1),
        (0.8, Some(2), 3, 1),
        (0.8, Some(1), 3, 2),
    ];
    for (k, (rho, max_depth, rr_start, shadow_rays)) in cases.into_iter().enumerate() {
        let mut material = Material::new(
            "glow",
            Bsdf::Diffuse {
                albedo: Color::splat(rho as f32),
            },
        );
        material.emission = Color::new(le[0] as f32, le[1] as f32, le[2] as f32);
        material.two_sided_emission = true;
        let mut desc = SceneDesc {
            camera: CameraDesc {
                eye: Vec3::new(0.5, 0.3, 0.8),
                look_at: Vec3::new(0.2, 0.1, -1.0),
                up: Vec3::Y,
                fov_x_degrees: 100.0,
                width: 24,
                height: 24,
                ..Default::default()
            },
            materials: vec![material],
            objects: vec![common::object("shell", sphere([0.1, -0.2, 0.3], 2.0), 0)],
            ..Default::default()
        };
        desc.render.integrator = IntegratorKind::Path;
        desc.render.path.max_depth = max_depth;
        desc.render.path.rr_start = rr_start;
        desc.render.path.shadow_rays = shadow_rays;
        let scene = Scene::build(&desc);
        assert_eq!(scene.lights.len(), 1, "the shell is the one light");
        let series = match max_depth {
            None => 1.0 / (1.0 - rho),
            Some(d) => (0..=d).map(|j| rho.powi(j as i32)).sum(),
        };
        let expected = [le[0] * series, le[1] * series, le[2] * series];
        let rep = render_replicas(&desc, IntegratorKind::Path, 1, R, 300 + 40 * k as u64);
        assert_matches(
            &format!(
                "closed sphere rho {rho} max_depth {max_depth:?} rr_start {rr_start} \
                 shadow_rays {shadow_rays}"
            ),
            &rep,
            &|_, _| Some((expected, 0.0)),
        );
    }
}

// ---------------------------------------------------------------- convergence

/// RMSE against a long render falls like 1/sqrt(spp).
///
/// The diffuse Cornell box (32 x 32) is rendered at N = 4 and 4N = 16 spp (seeds 1 and 2)
/// and compared with a reference at 64N = 256 spp (seed 3), over the pixels that do not
/// see the lamp (see below). With per-pixel variance s^2 / spp,
/// E[MSE_N] = s^2/N + s^2/(64N) (the reference's own noise adds), so the expected ratio
/// RMSE_N / RMSE_4N is sqrt((1 + 1/64) / (1/4 + 1/64)) = sqrt(65/17) = 1.955.
///
/// The noise of the measured ratio comes from the spread of the per-pixel squared
/// errors: with e_i^A, e_i^B the squared errors of pixel i (mean of the channels) over P
/// pixels, MSE_A = mean(e^A) has variance v_A = var(e^A)/P, and by the delta method
/// var(ln ratio) = (1/4) [v_A / M_A^2 + v_B / M_B^2 - 2 c_AB / (M_A M_B)], with c_AB the
/// covariance of the two means (they share the reference). Measured: ln ratio has a
/// standard error of about 0.04-0.05.
///
/// Lower bound: ln(ratio) >= ln(1.955) - 4.5 se (one-sided level 3e-6): the error must
/// fall at least at the Monte Carlo rate; a bias, or samples that repeat or correlate
/// across sample indices, keeps it from falling (ratio near 1). Upper bound:
/// ln(ratio) <= ln(2.7) + 4.5 se. The renderer's samples are stratified (jittered pixel
/// grid, Owen-scrambled Sobol sets per bounce), which may legitimately beat the Monte
/// Carlo rate a little (measured ratios 2.0-2.3 over six seed triples), but a ratio
/// above 2.7 (error falling faster than N^-0.72) for many-bounce paths would mean the
/// 16-spp render is not independent of the reference.
#[test]
fn error_halves_when_samples_quadruple() {
    let mut desc = common::cornell(false, 32, 32);
    desc.render.integrator = IntegratorKind::Path;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, IntegratorKind::Path).unwrap();
    // Square sample counts (4, 16, 256): the pixel jitter is a full grid for them.
    let n = 4;
    let a = film_values(&render_film(&scene, &integrator, n, 1));
    let b = film_values(&render_film(&scene, &integrator, 4 * n, 2));
    let reference = film_values(&render_film(&scene, &integrator, 64 * n, 3));
    // Pixels that see the lamp are left out: its edges are straight, nearly aligned with
    // the pixel grid, and the jittered grid's n-rooks stratification makes their error
    // fall like 1/spp, which is a property of the pixel sampler, not of path tracing.
    let sees_lamp = |x: u32, y: u32| -> bool {
        (0..8).any(|j| {
            (0..8).any(|i| {
                let film = Vec2::new(
                    x as f32 + (i as f32 + 0.5) / 8.0,
                    y as f32 + (j as f32 + 0.5) / 8.0,
                );
                let ray = scene.camera.generate_ray(film, Vec2::ZERO);
                scene
                    .intersect(&ray)
                    .is_some_and(|hit| scene.material(&hit).is_emissive())
            })
        })
    };
    let keep: Vec<bool> = (0..desc.camera.height)
        .flat_map(|y| (0..desc.camera.width).map(move |x| (x, y)))
        .map(|(x, y)| !sees_lamp(x, y))
        .collect();
    assert!(
        keep.iter().filter(|&&k| !k).count() > 10,
        "the lamp is in view"
    );
    let sq = |img: &[[f64; 3]]| -> Vec<f64> {
        img.iter()
            .zip(&reference)
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|((p, q), _)| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>() / 3.0)
            .collect()
    };
    let (ea, eb) = (sq(&a), sq(&b));
    let p = ea.len() as f64;
    let (ma, mb) = (ea.iter().sum::<f64>() / p, eb.iter().sum::<f64>() / p);
    let va = ea.iter().map(|e| (e - ma).powi(2)).sum::<f64>() / (p - 1.0) / p;
    let vb = eb.iter().map(|e| (e - mb).powi(2)).sum::<f64>() / (p - 1.0) / p;
    let cab = ea
        .iter()
        .zip(&eb)
        .map(|(x, y)| (x - ma) * (y - mb))
        .sum::<f64>()
        / (p - 1.0)
        / p;
    let ln_ratio = 0.5 * (ma / mb).ln();
    let se = 0.5
        * (va / (ma * ma) + vb / (mb * mb) - 2.0 * cab / (ma * mb))
            .max(0.0)
            .sqrt();
    let ratio = ln_ratio.exp();
    eprintln!("RMSE ratio {ratio:.4}, se of ln ratio {se:.4}");
    let expected = (65.0f64 / 17.0).sqrt();
    let low = (expected.ln() - 4.5 * se).exp();
    let high = (2.7f64.ln() + 4.5 * se).exp();
    assert!(
        (low..=high).contains(&ratio),
        "RMSE at {n} spp / RMSE at {} spp = {ratio:.3} (expected {expected:.3} for 1/sqrt(spp), \
         accepted {low:.3}..{high:.3}; se of ln ratio {se:.3}); RMSE {:.4} vs {:.4}",
        4 * n,
        ma.sqrt(),
        mb.sqrt()
    );
}

// ---------------------------------------------------------------- path vs Whitted

/// A diffuse plane under two point lights and nothing else: only direct light exists,
/// which Whitted computes exactly and the path tracer estimates (one light chosen by
/// power per shadow ray, its BSDF-sampled ray escaping to a black background). Both must
/// agree per pixel within their combined standard errors (Welch; the bound of the other
/// tests with the larger of the two skewnesses), and the image means likewise.
#[test]
fn path_tracing_matches_whitted_on_direct_light() {
    let lights = vec![
        common::point_light([0.4, 1.5, -0.3], [3.0, 3.0, 3.0]),
        common::point_light([-1.0, 0.8, 0.9], [0.5, 1.0, 2.0]),
    ];
    let mut desc = common::lit_plane([0.6, 0.5, 0.4], lights);
    desc.render.integrator = IntegratorKind::Path;
    let path = render_replicas(&desc, IntegratorKind::Path, 1, R, 400);
    let whitted = render_replicas(&desc, IntegratorKind::Whitted, 1, R, 500);
    let blocks = path.blocks();
    let all: Vec<usize> = (0..(desc.camera.width * desc.camera.height) as usize).collect();
    let compare = |cell: &[usize], alpha: f64, what: &str| {
        for c in 0..3 {
            let (mp, sp, gp) = path.cell_stats(cell, c);
            let (mw, sw, gw) = whitted.cell_stats(cell, c);
            let z = bound(alpha, R as usize, gp.abs().max(gw.abs()));
            let tol = z * (sp * sp + sw * sw).sqrt() + 1e-5 * mw.abs();
            assert!(
                (mp - mw).abs() <= tol,
                "{what} from pixel {}, channel {c}: path {mp} +- {sp:.2e} vs whitted {mw} \
                 +- {sw:.2e} (bound {tol:.2e})",
                cell[0]
            );
        }
    };
    let alpha = FAMILY_ALPHA / (3 * blocks.len()) as f64;
    for block in &blocks {
        compare(block, alpha, "block");
    }
    compare(&all, FAMILY_ALPHA / 3.0, "the image mean");
    // The light choice is the path tracer's extra noise: most blocks are noisier.
    let noisier = blocks
        .iter()
        .filter(|b| path.cell_stats(b, 0).1 > whitted.cell_stats(b, 0).1)
        .count();
    assert!(
        noisier * 2 > blocks.len(),
        "{noisier} of {} blocks noisier",
        blocks.len()
    );
}

// ---------------------------------------------------------------- MIS with several shadow rays

/// Mean, variance and the variance's standard error of the direct light (one bounce) seen
/// along one ray to a glossy floor under a quad light, over `n` independent samples, with
/// `shadow_rays` light samples.
fn glossy_direct_light(shadow_rays: u32, n: u64) -> (f64, f64, f64) {
    use caustic_core::geometry::Ray;
    use caustic_core::integrator::TraceStats;
    use caustic_core::integrator::path::PathTracer;
    use caustic_core::sampling::Sampler;
    let floor = Material::new(
        "glossy",
        Bsdf::Plastic {
            kd: Color::splat(0.2),
            ks: Color::splat(0.7),
            exponent: 40.0,
        },
    );
    let mut lamp = common::diffuse("lamp", [0.0; 3]);
    lamp.emission = Color::splat(4.0);
    let desc = SceneDesc {
        materials: vec![floor, lamp],
        objects: vec![
            common::object(
                "floor",
                common::quad(
                    [
                        [-4.0, 0.0, -4.0],
                        [4.0, 0.0, -4.0],
                        [4.0, 0.0, 4.0],
                        [-4.0, 0.0, 4.0],
                    ],
                    [0.0, 1.0, 0.0],
                ),
                0,
            ),
            // Across the mirror direction of the ray below, which meets y = 1 at z = -2.
            common::object(
                "lamp",
                common::quad(
                    [
                        [-0.6, 1.0, -2.8],
                        [0.6, 1.0, -2.8],
                        [0.6, 1.0, -1.6],
                        [-0.6, 1.0, -1.6],
                    ],
                    [0.0, -1.0, 0.0],
                ),
                1,
            ),
        ],
        ..Default::default()
    };
    let scene = Scene::build(&desc);
    let tracer = PathTracer {
        max_depth: Some(1),
        rr_start: 100,
        shadow_rays,
    };
    let eye = glam::Vec3A::new(0.0, 1.0, 2.0);
    let ray = Ray::new(eye, -eye);
    let mut stats = TraceStats::default();
    let values: Vec<f64> = (0..n)
        .map(|s| {
            let mut sampler = Sampler::new(1000 + s, 0, 0, 1);
            tracer.li(&scene, &ray, &mut sampler, &mut stats).g() as f64
        })
        .collect();
    let mean = values.iter().sum::<f64>() / n as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    // Var(s^2) ~ (m4 - s^4) / n, m4 the fourth central moment.
    let m4 = values.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64;
    (mean, var, ((m4 - var * var).max(0.0) / n as f64).sqrt())
}

/// Veach (1997, sec. 9.2): with n_l light samples and one BSDF sample, the power heuristic
/// weighs densities by their sample counts, (n_l p_l)^2 / ((n_l p_l)^2 + p_b^2). The
/// estimate stays unbiased (4 shadow rays against 1, within 4 standard errors) and 4
/// shadow rays at least halve the variance here, where the lamp is large against the
/// glossy lobe and light sampling carries most of the integral (alone, its variance would
/// fall to a quarter). Measured (20 000 samples): variance 0.0929 with one shadow ray;
/// with four, 0.0555 when each light sample was weighted as if it were the only one
/// (ratio 0.60), 0.0327 count-weighted (0.35).
#[test]
fn shadow_rays_are_weighted_by_their_count() {
    let n = 20_000;
    let (m1, v1, sv1) = glossy_direct_light(1, n);
    let (m4, v4, sv4) = glossy_direct_light(4, n);
    let se = (v1 / n as f64 + v4 / n as f64).sqrt();
    assert!((m1 - m4).abs() <= 4.0 * se, "means {m1} and {m4}, se {se}");
    // The ratio's standard error by the delta method (the two runs are independent).
    let ratio = v4 / v1;
    let se_ratio = ratio * ((sv1 / v1).powi(2) + (sv4 / v4).powi(2)).sqrt();
    assert!(
        ratio + 4.0 * se_ratio <= 0.5,
        "variance {v1:.5} with 1 shadow ray, {v4:.5} with 4: ratio {ratio:.3} (se {se_ratio:.3})"
    );
}

/// A path caught inside a closed perfect mirror (throughput 1 at every bounce, never
/// below the roulette's threshold) still ends: past 64 bounces at most 95 % survive.
#[test]
fn a_path_inside_a_closed_mirror_ends() {
    use caustic_core::geometry::Ray;
    use caustic_core::integrator::TraceStats;
    use caustic_core::integrator::path::PathTracer;
    use caustic_core::sampling::Sampler;
    let mirror = Material::new(
        "mirror",
        Bsdf::Reflective {
            tint: Color::ONE,
            exponent: None,
        },
    );
    let desc = SceneDesc {
        materials: vec![mirror],
        objects: vec![common::object("shell", sphere([0.0, 0.0, 0.0], 1.0), 0)],
        ..Default::default()
    };
    let scene = Scene::build(&desc);
    let tracer = PathTracer {
        max_depth: None,
        rr_start: 0,
        shadow_rays: 1,
    };
    let ray = Ray::new(
        glam::Vec3A::new(0.1, 0.2, 0.0),
        glam::Vec3A::new(0.3, 1.0, 0.5),
    );
    let mut stats = TraceStats::default();
    for s in 0..200 {
        let mut sampler = Sampler::new(s, 0, 0, 1);
        assert_eq!(
            tracer.li(&scene, &ray, &mut sampler, &mut stats),
            Color::ZERO
        );
    }
    // 64 bounces, then 20 more on average.
    let per_path = stats.rays as f64 / 200.0;
    assert!(
        (64.0..200.0).contains(&per_path),
        "{per_path} rays per path"
    );
}
