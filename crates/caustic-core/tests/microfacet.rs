//! The GGX microfacet models (`material::microfacet`, `conductor`, `rough_dielectric`):
//! their pdfs integrate to the fraction of samples they keep, their values obey
//! reciprocity (the conductor's) and the eta^2 relation (the dielectric's), the directional
//! albedo estimated by sampling equals an independent quadrature of f cos (within a few
//! standard errors) and shows the single-scattering energy loss that grows with roughness,
//! and bidirectional path tracing, whose light paths scatter by the adjoint and whose MIS
//! needs the reverse pdfs, agrees with the path tracer on a box with a rough metal and a
//! rough glass sphere. (Sampling against the pdfs bin by bin: `chi_square.rs`.)

mod common;

use common::regions::render_image;

use caustic_core::Color;
use caustic_core::desc::{IntegratorKind, SceneDesc};
use caustic_core::film::Film;
use caustic_core::geometry::Frame;
use caustic_core::material::conductor::preset;
use caustic_core::material::dielectric::reflect;
use caustic_core::material::{Bsdf, Conductor, TransportMode};
use caustic_core::sampling::mix64;
use glam::{Vec2, Vec3A};
use std::f64::consts::{PI, TAU};

/// splitmix64 numbers in [0, 1).
struct Rng(u64);

impl Rng {
    fn f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        (mix64(self.0) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
}

/// A tilted normal, so that frames other than the identity are used.
fn normal() -> Vec3A {
    Vec3A::new(0.3, -0.5, 0.8).normalize()
}

/// A unit direction at `theta_deg` from `n`.
fn at_angle(n: Vec3A, theta_deg: f64) -> Vec3A {
    let t = theta_deg.to_radians();
    let local = Vec3A::new(t.sin() as f32, 0.0, t.cos() as f32);
    Frame::from_normal(n).to_world(local).normalize()
}

/// A conductor that reflects everything at every angle: index 0 + 1i (Mitsuba's `none`).
fn perfect_conductor(alpha: f32) -> Bsdf {
    Bsdf::Conductor(Conductor {
        alpha,
        eta: Color::ZERO,
        k: Color::ONE,
        tint: Color::ONE,
    })
}

fn gold(alpha: f32) -> Bsdf {
    let p = preset("gold").unwrap();
    Bsdf::Conductor(Conductor {
        alpha,
        eta: Color::from(p.eta),
        k: Color::from(p.k),
        tint: Color::ONE,
    })
}

/// Mean and standard error of the first channel of the sample weights of `n` draws in
/// `mode` (zero for a draw that returns nothing), and the fraction of draws kept.
fn sampled_albedo(
    bsdf: &Bsdf,
    wo: Vec3A,
    n: Vec3A,
    front: bool,
    mode: TransportMode,
    count: usize,
    seed: u64,
) -> (f64, f64, f64) {
    let mut rng = Rng(seed);
    let (mut sum, mut sum2, mut kept) = (0.0f64, 0.0f64, 0usize);
    for _ in 0..count {
        let (ul, u) = (rng.f32(), rng.vec2());
        if let Some(s) = bsdf.sample_mode(wo, n, n, front, ul, u, mode) {
            let w = s.weight.r() as f64;
            sum += w;
            sum2 += w * w;
            kept += 1;
        }
    }
    let c = count as f64;
    let mean = sum / c;
    let var = (sum2 / c - mean * mean).max(0.0);
    (mean, (var / c).sqrt(), kept as f64 / c)
}

/// Midpoint quadrature over the whole sphere of `g(wi)` in the frame of `n`, with theta
/// bins `nt` and phi bins `np`. Fine enough for lobes of roughness >= 0.2.
fn sphere_quadrature(n: Vec3A, nt: usize, np: usize, g: impl Fn(Vec3A) -> f64) -> f64 {
    let frame = Frame::from_normal(n);
    let (dt, dp) = (PI / nt as f64, TAU / np as f64);
    let mut sum = 0.0;
    for i in 0..nt {
        let t = (i as f64 + 0.5) * dt;
        let (st, ct) = t.sin_cos();
        for j in 0..np {
            let p = (j as f64 + 0.5) * dp;
            let local = Vec3A::new((st * p.cos()) as f32, (st * p.sin()) as f32, ct as f32);
            sum += g(frame.to_world(local)) * st;
        }
    }
    sum * dt * dp
}

/// The conductor's albedo by quadrature over half vectors m (theta_m by tan(theta_m) =
/// alpha s / (1 - s), which puts the nodes where D is): the integral of f cos over wi is
/// that of f(wo, wi) cos_i 4 |wo.m| over m, wi the reflection of wo about m. Uses only
/// `eval`, never the sampler or its pdf.
fn conductor_albedo_quadrature(bsdf: &Bsdf, wo: Vec3A, n: Vec3A, alpha: f64) -> f64 {
    let frame = Frame::from_normal(n);
    let (ns, np) = (3000, 256);
    let mut sum = 0.0;
    for i in 0..ns {
        let s = (i as f64 + 0.5) / ns as f64;
        let tan = alpha * s / (1.0 - s);
        let t = tan.atan();
        // d theta / d s = alpha / (1 - s)^2 / (1 + tan^2).
        let jac_t = alpha / (1.0 - s).powi(2) / (1.0 + tan * tan) / ns as f64;
        let (st, ct) = t.sin_cos();
        for j in 0..np {
            let p = (j as f64 + 0.5) / np as f64 * TAU;
            let m = frame.to_world(Vec3A::new(
                (st * p.cos()) as f32,
                (st * p.sin()) as f32,
                ct as f32,
            ));
            let wo_m = wo.dot(m) as f64;
            if wo_m <= 0.0 {
                continue;
            }
            let wi = reflect(wo, m).normalize();
            let cos_i = wi.dot(n) as f64;
            if cos_i <= 0.0 {
                continue;
            }
            let f = bsdf.eval(wo, wi, n, true).r() as f64;
            sum += f * cos_i * 4.0 * wo_m * st * jac_t * (TAU / np as f64);
        }
    }
    sum
}

#[test]
fn conductor_white_furnace_matches_quadrature_and_loses_energy_with_roughness() {
    let n = normal();
    let mut previous_loss = 0.0;
    for alpha in [0.2f32, 0.5, 1.0] {
        let mut losses = Vec::new();
        for theta in [0.0, 45.0, 75.0] {
            let wo = at_angle(n, theta);
            let bsdf = perfect_conductor(alpha);
            let quad = conductor_albedo_quadrature(&bsdf, wo, n, alpha as f64);
            let (mc, se, _) =
                sampled_albedo(&bsdf, wo, n, true, TransportMode::Radiance, 200_000, 7);
            assert!(
                (mc - quad).abs() < 5.0 * se + 2e-3,
                "alpha {alpha} theta {theta}: sampled {mc} +- {se}, quadrature {quad}"
            );
            // The sampled albedo is G2/G1 on average: below 1 (single scattering only).
            assert!(mc < 1.0 - 5.0 * se, "alpha {alpha} theta {theta}: {mc}");
            losses.push(1.0 - quad);
        }
        let loss = losses.iter().sum::<f64>() / losses.len() as f64;
        eprintln!("alpha {alpha}: albedo losses {losses:?}");
        assert!(
            loss > previous_loss,
            "the loss {loss} at alpha {alpha} does not exceed {previous_loss}"
        );
        previous_loss = loss;
    }
    // Known size of the loss (Kulla and Conty 2017, fig. 3: GGX loses tens of per cent
    // at alpha 1, a few at 0.2).
    assert!(previous_loss > 0.15, "{previous_loss}");
}

#[test]
fn the_conductor_albedo_at_alpha_one_and_normal_incidence_is_one_minus_ln_2() {
    // At alpha 1, D = 1/pi and Lambda(wo = n) = 0, G2 = 2 mu / (1 + mu) (mu = cos_i), so
    // E = int_0^1 mu / (1 + mu) d mu = 1 - ln 2 in closed form.
    let n = normal();
    let bsdf = perfect_conductor(1.0);
    let (mc, se, _) = sampled_albedo(&bsdf, n, n, true, TransportMode::Radiance, 400_000, 5);
    let exact = 1.0 - 2f64.ln();
    assert!((mc - exact).abs() < 5.0 * se, "{mc} +- {se} vs {exact}");
}

#[test]
fn the_furnace_test_sees_a_wrong_roughness() {
    // Samples of alpha 0.5 against the quadrature of alpha 0.6 at 75 degrees: the
    // comparison must fail, or it could not see an error of that size.
    let n = normal();
    let wo = at_angle(n, 75.0);
    let quad = conductor_albedo_quadrature(&perfect_conductor(0.6), wo, n, 0.6);
    let (mc, se, _) = sampled_albedo(
        &perfect_conductor(0.5),
        wo,
        n,
        true,
        TransportMode::Radiance,
        200_000,
        7,
    );
    assert!(
        (mc - quad).abs() > 5.0 * se + 2e-3,
        "{mc} +- {se} vs {quad}"
    );
}

#[test]
fn pdfs_integrate_to_the_fraction_of_samples_kept() {
    let n = normal();
    let cases: [(Bsdf, bool, f64); 5] = [
        (gold(0.3), true, 30.0),
        (gold(0.3), true, 85.0),
        (
            Bsdf::RoughDielectric {
                ior: 1.5,
                alpha: 0.3,
            },
            true,
            60.0,
        ),
        (
            Bsdf::RoughDielectric {
                ior: 1.5,
                alpha: 0.5,
            },
            false,
            30.0,
        ),
        (
            Bsdf::RoughDielectric {
                ior: 1.5,
                alpha: 0.5,
            },
            false,
            70.0,
        ),
    ];
    for (i, (bsdf, front, theta)) in cases.iter().enumerate() {
        let wo = at_angle(n, *theta);
        let integral = sphere_quadrature(n, 1200, 400, |wi| bsdf.pdf(wo, wi, n, *front) as f64);
        let count = 200_000;
        let (_, _, kept) = sampled_albedo(bsdf, wo, n, *front, TransportMode::Radiance, count, 3);
        let se = (kept * (1.0 - kept) / count as f64).sqrt();
        assert!(
            (integral - kept).abs() < 5.0 * se + 2e-3,
            "case {i}: the pdf integrates to {integral}, {kept} of the samples are kept"
        );
        assert!(integral <= 1.0 + 2e-3, "case {i}: {integral}");
    }
}

#[test]
fn the_conductor_is_reciprocal() {
    let n = normal();
    let mut rng = Rng(11);
    let bsdf = gold(0.25);
    let mut checked = 0;
    for _ in 0..2000 {
        let local = |r: &mut Rng| {
            let (u, v) = (r.f32(), r.f32());
            let (s, phi) = ((1.0 - u * u).max(0.0).sqrt(), TAU as f32 * v);
            Frame::from_normal(n).to_world(Vec3A::new(s * phi.cos(), s * phi.sin(), u))
        };
        let (wo, wi) = (local(&mut rng), local(&mut rng));
        let (a, b) = (bsdf.eval(wo, wi, n, true), bsdf.eval(wi, wo, n, true));
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-4 * a[c].max(b[c]) + 1e-7,
                "{a} vs {b}"
            );
        }
        checked += (a.r() > 0.0) as u32;
    }
    assert!(checked > 1900, "{checked}");
}

#[test]
fn the_rough_dielectric_obeys_the_eta_squared_relation() {
    // Veach 1997, eq. 5.14: f(wo, wi) / eta(wo)^2 = f(wi, wo) / eta(wi)^2, eta(w) the
    // index on the side of w; reflections are plainly reciprocal. (Far in the tails, where
    // f < 1e-3, f32 half vectors lose digits: an absolute 1e-5 allows for that.)
    let n = normal();
    let ior = 1.5f32;
    let bsdf = Bsdf::RoughDielectric { ior, alpha: 0.4 };
    let mut rng = Rng(13);
    let (mut refractions, mut reflections) = (0, 0);
    for _ in 0..4000 {
        let (u, v) = (2.0 * rng.f32() - 1.0, rng.f32());
        let s = (1.0 - u * u).max(0.0).sqrt();
        let phi = TAU as f32 * v;
        let wi = Frame::from_normal(n).to_world(Vec3A::new(s * phi.cos(), s * phi.sin(), u));
        let wo = at_angle(n, 85.0 * rng.f32() as f64);
        // wo outside (front face, n towards it); swapped, the normal faces wi.
        let (n_wi, front_wi) = if wi.dot(n) >= 0.0 {
            (n, true)
        } else {
            (-n, false)
        };
        let a = bsdf.eval(wo, wi, n, true).r();
        let b = bsdf.eval(wi, wo, n_wi, front_wi).r();
        let eta_wi = if front_wi { 1.0 } else { ior };
        let (lhs, rhs) = (a, b / (eta_wi * eta_wi));
        assert!(
            (lhs - rhs).abs() <= 1e-3 * lhs.max(rhs) + 1e-5,
            "wo {wo} wi {wi}: {lhs} vs {rhs}"
        );
        if a > 0.0 {
            if front_wi {
                reflections += 1;
            } else {
                refractions += 1;
            }
        }
    }
    assert!(
        refractions > 300 && reflections > 1000,
        "{refractions} {reflections}"
    );
}

/// The rough dielectric's albedo in `mode` at `wo`, by sampling and by quadrature of
/// `eval_mode` |cos| over the sphere.
fn dielectric_albedo(alpha: f32, front: bool, theta: f64, mode: TransportMode) -> (f64, f64, f64) {
    let n = normal();
    let wo = at_angle(n, theta);
    let bsdf = Bsdf::RoughDielectric { ior: 1.5, alpha };
    let quad = sphere_quadrature(n, 2400, 480, |wi| {
        let f = bsdf.eval_mode(wo, wi, n, n, front, mode).r() as f64;
        f * wi.dot(n).abs() as f64
    });
    let (mc, se, _) = sampled_albedo(&bsdf, wo, n, front, mode, 200_000, 17);
    (mc, se, quad)
}

#[test]
fn rough_dielectric_albedo_is_at_most_one_and_matches_quadrature() {
    // Importance transport carries flux: reflected plus refracted is at most what
    // arrives (each microfacet splits it by its Fresnel reflectance), below it by the
    // single-scattering loss. From outside and from inside, below and beyond the critical
    // angle (41.8 degrees).
    for (alpha, front, theta) in [
        (0.2f32, true, 0.0),
        (0.5, true, 60.0),
        (0.3, false, 20.0),
        (0.5, false, 60.0),
    ] {
        let (mc, se, quad) = dielectric_albedo(alpha, front, theta, TransportMode::Importance);
        assert!(
            (mc - quad).abs() < 5.0 * se + 3e-3,
            "alpha {alpha} front {front} theta {theta}: sampled {mc} +- {se}, quadrature {quad}"
        );
        assert!(mc < 1.0 + 5.0 * se && quad < 1.0 + 3e-3, "{mc} {quad}");
        // Single scattering loses energy as the conductor does (a third at alpha 0.5).
        assert!(mc > 0.5, "alpha {alpha} front {front} theta {theta}: {mc}");
    }
    // Radiance transport: refraction into glass carries 1/eta^2, so the albedo seen from
    // outside is much less than one; sampled and integrated agree there too.
    let (mc, se, quad) = dielectric_albedo(0.3, true, 30.0, TransportMode::Radiance);
    assert!(
        (mc - quad).abs() < 5.0 * se + 3e-3,
        "{mc} +- {se} vs {quad}"
    );
    assert!(mc < 0.6, "{mc}");
}

// ---------------------------------------------------------------- renders

/// Per quadrant and channel, the mean over `seeds` renders and its standard error.
fn quadrant_stats(
    desc: &SceneDesc,
    kind: IntegratorKind,
    spp: u32,
    seeds: u64,
) -> Vec<[(f64, f64); 3]> {
    let (w, h) = (desc.camera.width, desc.camera.height);
    let per_seed: Vec<Vec<[f64; 3]>> = (0..seeds)
        .map(|seed| {
            let film = render_image(desc, kind, spp, 500 + seed);
            let mut sums = vec![[0.0f64; 3]; 4];
            for y in 0..h {
                for x in 0..w {
                    let r = (y * 2 / h * 2 + x * 2 / w) as usize;
                    let p = film.pixel_f64(x, y);
                    for c in 0..3 {
                        sums[r][c] += p[c] / f64::from(w * h / 4);
                    }
                }
            }
            sums
        })
        .collect();
    (0..4)
        .map(|r| {
            [0, 1, 2].map(|c| {
                let n = seeds as f64;
                let mean = per_seed.iter().map(|s| s[r][c]).sum::<f64>() / n;
                let var = per_seed
                    .iter()
                    .map(|s| (s[r][c] - mean).powi(2))
                    .sum::<f64>()
                    / (n - 1.0);
                (mean, (var / n).sqrt())
            })
        })
        .collect()
}

/// The Cornell box with a rough gold sphere and a rough glass one.
fn rough_box() -> SceneDesc {
    let mut d = common::cornell(true, 16, 16);
    for m in &mut d.materials {
        m.bsdf = match m.bsdf {
            Bsdf::Reflective { .. } => gold(0.2),
            Bsdf::Transmissive { .. } => Bsdf::RoughDielectric {
                ior: 1.5,
                alpha: 0.3,
            },
            b => b,
        };
    }
    d
}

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
                "{name}: quadrant {r} channel {c}: {ma} +- {sa} vs {mb} +- {sb}"
            );
            if mb > 0.05 {
                assert!(
                    5.0 * se < sensitivity * mb,
                    "{name}: too noisy: {se} of {mb}"
                );
            }
        }
    }
    eprintln!("{name}: worst |z| {worst:.2}");
}

#[test]
fn bdpt_agrees_with_the_path_tracer_on_rough_metal_and_glass() {
    let desc = rough_box();
    let path = quadrant_stats(&desc, IntegratorKind::Path, 256, 10);
    let bdpt = quadrant_stats(&desc, IntegratorKind::Bdpt, 48, 10);
    assert_agree("bdpt, rough box", &bdpt, &path, 0.05);
}

#[test]
fn photon_mapping_and_sppm_roughly_agree_with_the_path_tracer() {
    // Biased estimators: only the whole image's mean, within 10 %.
    let desc = rough_box();
    let mean = |film: &Film| {
        let (w, h) = (desc.camera.width, desc.camera.height);
        let mut s = 0.0;
        for y in 0..h {
            for x in 0..w {
                s += film.pixel_f64(x, y).iter().sum::<f64>();
            }
        }
        s / f64::from(w * h * 3)
    };
    let path = mean(&render_image(&desc, IntegratorKind::Path, 1024, 1));
    for kind in [IntegratorKind::Photon, IntegratorKind::Sppm] {
        let other = mean(&render_image(&desc, kind, 256, 1));
        assert!(
            (other - path).abs() < 0.1 * path,
            "{kind:?}: {other} vs path {path}"
        );
    }
}
