//! Properties every scattering model must have: reciprocity, energy conservation,
//! agreement of `sample` with `eval` and `pdf`, and (for smooth glass) branch
//! probabilities equal to the Fresnel reflectance with the right weights.
//!
//! Monte Carlo estimates here use independent random numbers and the test's own
//! importance sampling (not the library's warps), so they check the library's `eval`
//! against numbers it did not produce.
//!
//! The glossy dielectric (`Transmissive` with an exponent) is documented as *not*
//! reciprocal (Fresnel is taken at the outgoing direction, and refraction carries the
//! 1/eta^2 radiance scaling), so it is left out of the reciprocity test; its energy test
//! counts flux (transmitted radiance times eta^2). Importance transport (the adjoint BSDF
//! that photons scatter by, with the shading-normal correction) is checked against the
//! radiance `eval` with its arguments swapped.

use caustic_core::Color;
use caustic_core::material::Bsdf;
use caustic_core::material::dielectric::{fresnel_dielectric, reflect, refract};
use caustic_core::sampling::mix64;
use glam::{DVec3, Vec3A};
use std::f64::consts::{PI, TAU};

/// splitmix64 uniform numbers.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(mix64(seed ^ 0x2545_f491_4f6c_dd1d))
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }
    /// Uniform in [0, 1) with 53 bits.
    fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [0, 1) with 24 bits, like the renderer's numbers.
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

fn v32(v: DVec3) -> Vec3A {
    Vec3A::new(v.x as f32, v.y as f32, v.z as f32)
}

fn v64(v: Vec3A) -> DVec3 {
    DVec3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// An orthonormal basis (s, t) completing `n`, built independently of the library's.
fn basis(n: DVec3) -> (DVec3, DVec3) {
    let helper = if n.x.abs() < 0.7 { DVec3::X } else { DVec3::Y };
    let s = helper.cross(n).normalize();
    (s, n.cross(s))
}

/// The direction at polar angle `cos_theta`, azimuth `phi` about `axis`.
fn about(axis: DVec3, cos_theta: f64, phi: f64) -> DVec3 {
    let (s, t) = basis(axis);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    (s * (sin_theta * phi.cos()) + t * (sin_theta * phi.sin()) + axis * cos_theta).normalize()
}

/// A direction at `theta_deg` from `n`, azimuth 37 degrees.
fn at_angle(n: Vec3A, theta_deg: f64) -> Vec3A {
    v32(about(
        v64(n),
        theta_deg.to_radians().cos(),
        37f64.to_radians(),
    ))
}

fn tilted_normal() -> Vec3A {
    Vec3A::new(0.3, -0.5, 0.8).normalize()
}

/// Every reflection model tested (the glossy dielectric is handled apart).
fn reflectors() -> Vec<(String, Bsdf)> {
    let mut v = vec![(
        "diffuse".to_string(),
        Bsdf::Diffuse {
            albedo: Color::new(0.3, 0.6, 0.9),
        },
    )];
    for (kd, ks, e) in [
        (Color::splat(0.5), Color::splat(0.5), 21.0f32),
        (Color::splat(0.2), Color::splat(0.7), 200.0),
        (Color::splat(0.8), Color::splat(0.1), 5.0),
        (Color::new(0.7, 0.2, 0.1), Color::new(0.3, 0.6, 0.2), 50.0),
        (Color::ZERO, Color::ONE, 2001.0),
    ] {
        v.push((
            format!("plastic kd {kd} ks {ks} n {e}"),
            Bsdf::Plastic {
                kd,
                ks,
                exponent: e,
            },
        ));
    }
    for e in [1.0f32, 21.0, 2001.0] {
        v.push((
            format!("glossy n {e}"),
            Bsdf::Reflective {
                tint: Color::new(1.0, 0.7, 0.4),
                exponent: Some(e),
            },
        ));
    }
    v
}

fn exponent_of(bsdf: &Bsdf) -> f64 {
    match bsdf {
        Bsdf::Plastic { exponent, .. } => *exponent as f64,
        Bsdf::Reflective {
            exponent: Some(e), ..
        }
        | Bsdf::Transmissive {
            exponent: Some(e), ..
        } => *e as f64,
        _ => 0.0,
    }
}

// ---------------------------------------------------------------- reciprocity

/// f(wo, wi) == f(wi, wo). Pairs: uniform over the upper hemisphere, and pairs near the
/// mirror configuration (where a narrow lobe is not negligible).
///
/// Tolerance: both orders compute cos(alpha) = 2 (wo.n)(wi.n) - wo.wi to within a few
/// f32 ulps (~3e-7 absolute); cos^n amplifies a relative error d of cos(alpha) to n d, so
/// we allow 2e-6 + n * 1e-6 relative (n = 2001: 2e-3), plus 1e-7 absolute.
#[test]
fn reflectors_are_reciprocal() {
    let n = tilted_normal();
    let n64 = v64(n);
    let mut rng = Rng::new(1);
    for (name, bsdf) in reflectors() {
        let e = exponent_of(&bsdf);
        let tol = (2e-6 + e * 1e-6) as f32;
        let mut nonzero = 0;
        for k in 0..20_000 {
            let wo = about(n64, rng.f64(), TAU * rng.f64());
            let wi = if k % 2 == 0 {
                about(n64, rng.f64(), TAU * rng.f64())
            } else {
                // Near the mirror direction of wo, within the lobe's width.
                let axis = 2.0 * wo.dot(n64) * n64 - wo;
                let spread = (3.0 / (e + 1.0)).min(1.0);
                about(axis, 1.0 - spread * rng.f64(), TAU * rng.f64())
            };
            let (wo, wi) = (v32(wo), v32(wi));
            for front_face in [true, false] {
                let a = bsdf.eval(wo, wi, n, front_face);
                let b = bsdf.eval(wi, wo, n, front_face);
                for c in 0..3 {
                    let scale = a[c].abs().max(b[c].abs());
                    assert!(
                        (a[c] - b[c]).abs() <= tol * scale + 1e-7,
                        "{name}: f(wo, wi) = {a} but f(wi, wo) = {b} for wo {wo}, wi {wi}"
                    );
                }
                nonzero += (a.max_element() > 0.0) as u32;
            }
        }
        assert!(
            nonzero > 1000,
            "{name}: too few pairs with f > 0 ({nonzero})"
        );
    }
}

#[test]
fn nothing_is_reflected_from_below_the_surface() {
    let n = tilted_normal();
    let mut rng = Rng::new(2);
    for (name, bsdf) in reflectors() {
        for _ in 0..2000 {
            let up = v32(about(v64(n), rng.f64(), TAU * rng.f64()));
            let down = v32(about(-v64(n), rng.f64(), TAU * rng.f64()));
            for (wo, wi) in [(up, down), (down, up), (down, down)] {
                assert_eq!(bsdf.eval(wo, wi, n, true), Color::ZERO, "{name}");
                assert_eq!(bsdf.pdf(wo, wi, n, true), 0.0, "{name}");
            }
            assert!(
                bsdf.sample(
                    down,
                    n,
                    true,
                    rng.f32(),
                    glam::Vec2::new(rng.f32(), rng.f32())
                )
                .is_none(),
                "{name}: sampled a direction for wo below the surface"
            );
        }
    }
}

// ---------------------------------------------------------------- energy

/// Mean and standard error of the mean per channel.
struct Estimate {
    mean: [f64; 3],
    se: [f64; 3],
}

/// Estimates the integral over the sphere of `g(wi)` (a colour) with `m` samples from a
/// defensive mixture: uniform over the sphere, plus cos^e lobes about `axes` (the test's
/// own warp, pdf (e+1)/(2 pi) cos^e). Every component has the same weight, so the mixture
/// pdf is positive everywhere and the estimator g / p_mix is unbiased.
fn integrate_sphere(
    m: usize,
    seed: u64,
    axes: &[DVec3],
    e: f64,
    g: &dyn Fn(Vec3A) -> Color,
) -> Estimate {
    let mut rng = Rng::new(seed);
    let parts = 1 + axes.len();
    let (mut sum, mut sum2) = ([0.0f64; 3], [0.0f64; 3]);
    for _ in 0..m {
        let k = ((rng.f64() * parts as f64) as usize).min(parts - 1);
        let w = if k == 0 {
            let z = 1.0 - 2.0 * rng.f64();
            about(DVec3::Z, z, TAU * rng.f64())
        } else {
            let cos = rng.f64().powf(1.0 / (e + 1.0));
            about(axes[k - 1], cos, TAU * rng.f64())
        };
        let w32 = v32(w);
        let w = v64(w32).normalize();
        let mut p = 1.0 / (4.0 * PI);
        for axis in axes {
            let c = w.dot(*axis);
            if c > 0.0 {
                p += (e + 1.0) / TAU * c.powf(e);
            }
        }
        p /= parts as f64;
        let v = g(w32);
        for c in 0..3 {
            let x = v[c] as f64 / p;
            sum[c] += x;
            sum2[c] += x * x;
        }
    }
    let mut est = Estimate {
        mean: [0.0; 3],
        se: [0.0; 3],
    };
    for c in 0..3 {
        let mean = sum[c] / m as f64;
        let var = (sum2[c] / m as f64 - mean * mean).max(0.0) * m as f64 / (m - 1) as f64;
        est.mean[c] = mean;
        est.se[c] = (var / m as f64).sqrt();
    }
    est
}

/// Directional albedo  a(wo) = integral f(wo, wi) |cos theta_i| dwi  of the reflectors,
/// at several angles. Energy conservation: a <= 1 (within 4 standard errors). Where the
/// answer is known exactly it must be met within 4 standard errors:
/// Lambert a = albedo at every angle; the glossy lobe at normal incidence lies wholly
/// above the surface and a = ks (n+2)/(2 pi) integral cos^(n+1) = ks; plastic there is
/// kd + ks.
#[test]
fn reflectors_conserve_energy() {
    let n = tilted_normal();
    let mut seed = 100;
    for (name, bsdf) in reflectors() {
        let e = exponent_of(&bsdf);
        for theta in [0.0, 30.0, 60.0, 80.0, 89.0] {
            let wo = at_angle(n, theta);
            let mirror = v64(reflect(wo, n)).normalize();
            let axes: Vec<DVec3> = if e > 0.0 { vec![mirror] } else { vec![] };
            seed += 1;
            let est = integrate_sphere(200_000, seed, &axes, e.max(1.0), &|wi| {
                bsdf.eval(wo, wi, n, true) * wi.dot(n).abs()
            });
            let exact: Option<Color> = match &bsdf {
                Bsdf::Diffuse { albedo } => Some(*albedo),
                Bsdf::Reflective { tint, .. } if theta == 0.0 => Some(*tint),
                Bsdf::Plastic { kd, ks, .. } if theta == 0.0 => Some(*kd + *ks),
                _ => None,
            };
            for c in 0..3 {
                let (mean, se) = (est.mean[c], est.se[c]);
                assert!(
                    mean <= 1.0 + 4.0 * se,
                    "{name} at {theta} deg: albedo {mean} +- {se} exceeds 1"
                );
                if let Some(exact) = exact {
                    assert!(
                        (mean - exact[c] as f64).abs() <= 4.0 * se + 1e-6,
                        "{name} at {theta} deg: albedo {mean} +- {se}, expected {}",
                        exact[c]
                    );
                }
            }
        }
    }
}

/// The glossy dielectric: the transmitted flux is radiance times eta^2, so
/// integral of f |cos| (times eta^2 for transmitted directions) is the fraction of the
/// incident energy scattered, at most 1. At normal incidence both lobes lie wholly on
/// their side (the reflection lobe about n, the refraction lobe about -n), so it is
/// exactly F + (1 - F) = 1.
#[test]
fn glossy_dielectric_conserves_flux() {
    let n = tilted_normal();
    let mut seed = 200;
    for e in [21.0f32, 2001.0] {
        let bsdf = Bsdf::Transmissive {
            ior: 1.5,
            exponent: Some(e),
            absorption: Color::ZERO,
        };
        for (front_face, angles) in [
            (true, [0.0, 40.0, 75.0, 89.0]),
            (false, [0.0, 20.0, 40.0, 60.0]),
        ] {
            let eta = if front_face { 1.5f32 } else { 1.0 / 1.5 };
            for theta in angles {
                let wo = at_angle(n, theta);
                let mut axes = vec![v64(reflect(wo, n)).normalize()];
                if let Some(wt) = refract(wo, n, eta) {
                    axes.push(v64(wt).normalize());
                }
                seed += 1;
                let est = integrate_sphere(200_000, seed, &axes, e as f64, &|wi| {
                    let cos = wi.dot(n);
                    let flux = if cos < 0.0 { eta * eta } else { 1.0 };
                    bsdf.eval(wo, wi, n, front_face) * (cos.abs() * flux)
                });
                let (mean, se) = (est.mean[0], est.se[0]);
                let label = format!("glossy dielectric n {e} front {front_face} at {theta} deg");
                assert!(
                    mean <= 1.0 + 4.0 * se,
                    "{label}: scattered {mean} +- {se} > 1"
                );
                if theta == 0.0 {
                    assert!(
                        (mean - 1.0).abs() <= 4.0 * se + 1e-6,
                        "{label}: scattered {mean} +- {se}, expected 1"
                    );
                }
            }
        }
    }
}

// ---------------------------------------------------------------- sample vs eval / pdf

/// For every non-delta sample: unit `wi`, `pdf` equal to `Bsdf::pdf(wo, wi)`, and
/// `weight == eval * |cos| / pdf`. Both sides evaluate the same f32 expressions in
/// different orders, so 1e-3 relative is generous (cos^2001 amplifies rounding ~2001x).
#[test]
fn sample_weight_and_pdf_agree_with_eval_and_pdf() {
    let n = tilted_normal();
    let mut models: Vec<(String, Bsdf, bool)> = reflectors()
        .into_iter()
        .map(|(name, b)| (name, b, true))
        .collect();
    for e in [21.0f32, 2001.0] {
        for front_face in [true, false] {
            models.push((
                format!("glossy dielectric n {e} front {front_face}"),
                Bsdf::Transmissive {
                    ior: 1.5,
                    exponent: Some(e),
                    absorption: Color::ZERO,
                },
                front_face,
            ));
        }
    }
    let mut rng = Rng::new(300);
    for (name, bsdf, front_face) in models {
        for theta in [0.0, 30.0, 60.0, 85.0] {
            let wo = at_angle(n, theta);
            let mut taken = 0;
            for _ in 0..20_000 {
                let u_lobe = rng.f32();
                let u = glam::Vec2::new(rng.f32(), rng.f32());
                let Some(s) = bsdf.sample(wo, n, front_face, u_lobe, u) else {
                    continue;
                };
                taken += 1;
                let label = format!("{name} at {theta} deg, wi {}", s.wi);
                assert!(!s.delta, "{label}: delta sample from a non-delta model");
                assert!((s.wi.length() - 1.0).abs() < 1e-5, "{label}: |wi| != 1");
                let pdf = bsdf.pdf(wo, s.wi, n, front_face);
                assert!(
                    pdf > 0.0 && (s.pdf - pdf).abs() <= 1e-3 * pdf,
                    "{label}: sample pdf {} vs pdf() {pdf}",
                    s.pdf
                );
                let f = bsdf.eval(wo, s.wi, n, front_face);
                let expected = f * (s.wi.dot(n).abs() / pdf);
                for c in 0..3 {
                    assert!(
                        s.weight[c].is_finite()
                            && (s.weight[c] - expected[c]).abs() <= 1e-3 * expected[c].abs() + 1e-7,
                        "{label}: weight {} vs f cos / pdf {expected}",
                        s.weight
                    );
                }
            }
            assert!(taken > 1000, "{name} at {theta} deg: only {taken} samples");
        }
    }
}

/// The glossy dielectric's sample weights are 1 for reflection and 1/eta^2 for
/// refraction (radiance scaling), with `eta` reported for refraction only.
#[test]
fn glossy_refraction_weight_is_inverse_eta_squared() {
    let n = tilted_normal();
    let mut rng = Rng::new(400);
    for front_face in [true, false] {
        let eta = if front_face { 1.5f32 } else { 1.0 / 1.5 };
        let bsdf = Bsdf::Transmissive {
            ior: 1.5,
            exponent: Some(21.0),
            absorption: Color::ZERO,
        };
        let wo = at_angle(n, 25.0);
        let (mut reflected, mut refracted) = (0, 0);
        for _ in 0..20_000 {
            let u = glam::Vec2::new(rng.f32(), rng.f32());
            let Some(s) = bsdf.sample(wo, n, front_face, rng.f32(), u) else {
                continue;
            };
            if s.wi.dot(n) > 0.0 {
                reflected += 1;
                assert_eq!(s.weight, Color::ONE, "reflection weight");
                assert_eq!(s.eta, 1.0);
            } else {
                refracted += 1;
                let expected = 1.0 / (eta * eta);
                assert!(
                    (s.weight - Color::splat(expected)).abs().max_element() <= 1e-6 * expected,
                    "front {front_face}: refraction weight {} vs 1/eta^2 = {expected}",
                    s.weight
                );
                assert!((s.eta - eta).abs() < 1e-6, "eta {} vs {eta}", s.eta);
            }
        }
        assert!(
            reflected > 100 && refracted > 1000,
            "{reflected} {refracted}"
        );
    }
}

// ---------------------------------------------------------------- smooth glass and mirror

/// Smooth glass picks reflection with probability F = fresnel_dielectric(cos, eta).
/// Binomial test: the count k of reflections in N trials has mean N F and standard
/// deviation sqrt(N F (1 - F)); 9 angles with a family-wise level of 1e-4 give 1.1e-5
/// per angle, two-sided z = 4.4, so we allow 4.5 standard deviations (plus 1 for
/// the discreteness of k). Each sample must also carry the right direction, pdf (the
/// branch probability), weight (1 for reflection, 1/eta^2 for refraction) and eta.
#[test]
fn smooth_glass_reflects_with_the_fresnel_probability() {
    let n = tilted_normal();
    let bsdf = Bsdf::Transmissive {
        ior: 1.5,
        exponent: None,
        absorption: Color::ZERO,
    };
    assert!(bsdf.is_delta());
    let trials = 200_000u64;
    let mut rng = Rng::new(500);
    // Inside, beyond the critical angle of 41.8 degrees (60), all light is reflected.
    for (front_face, theta) in [
        (true, 0.0),
        (true, 30.0),
        (true, 60.0),
        (true, 80.0),
        (true, 89.0),
        (false, 0.0),
        (false, 30.0),
        (false, 41.0),
        (false, 60.0),
    ] {
        let eta = if front_face { 1.5f32 } else { 1.0 / 1.5 };
        let wo = at_angle(n, theta);
        let fr = fresnel_dielectric(wo.dot(n), eta) as f64;
        let mirror = reflect(wo, n);
        let transmitted = refract(wo, n, eta);
        let mut k = 0u64;
        for _ in 0..trials {
            let u = glam::Vec2::new(rng.f32(), rng.f32());
            let s = bsdf
                .sample(wo, n, front_face, rng.f32(), u)
                .expect("smooth glass always scatters");
            let label = format!("front {front_face} at {theta} deg");
            assert!(s.delta, "{label}: not a delta sample");
            if s.wi.dot(n) > 0.0 {
                k += 1;
                assert!(
                    (s.wi - mirror).length() < 1e-5,
                    "{label}: reflection direction"
                );
                assert_eq!(s.weight, Color::ONE, "{label}: reflection weight");
                assert_eq!(s.eta, 1.0, "{label}");
                let p = if transmitted.is_some() { fr } else { 1.0 };
                assert!(
                    (s.pdf as f64 - p).abs() < 1e-6,
                    "{label}: pdf {} vs {p}",
                    s.pdf
                );
            } else {
                let wt = transmitted.expect("refraction only where it exists");
                assert!((s.wi - wt).length() < 1e-5, "{label}: refraction direction");
                let w = 1.0 / (eta * eta);
                assert!(
                    (s.weight - Color::splat(w)).abs().max_element() <= 1e-6 * w,
                    "{label}: refraction weight {} vs 1/eta^2 = {w}",
                    s.weight
                );
                assert!((s.eta - eta).abs() < 1e-6, "{label}: eta {}", s.eta);
                assert!((s.pdf as f64 - (1.0 - fr)).abs() < 1e-6, "{label}: pdf");
            }
            // A delta model evaluates to zero for any pair of directions.
            assert_eq!(bsdf.eval(wo, s.wi, n, front_face), Color::ZERO);
            assert_eq!(bsdf.pdf(wo, s.wi, n, front_face), 0.0);
        }
        let expected = trials as f64 * fr;
        let sd = (trials as f64 * fr * (1.0 - fr)).sqrt();
        assert!(
            (k as f64 - expected).abs() <= 4.5 * sd + 1.0,
            "front {front_face} at {theta} deg: {k} reflections of {trials}, expected \
             {expected:.0} +- {sd:.0} (F = {fr})"
        );
    }
}

#[test]
fn mirror_reflects_with_its_tint() {
    let n = tilted_normal();
    let tint = Color::new(0.9, 0.5, 0.2);
    let bsdf = Bsdf::Reflective {
        tint,
        exponent: None,
    };
    assert!(bsdf.is_delta());
    for theta in [0.0, 45.0, 89.0] {
        let wo = at_angle(n, theta);
        let s = bsdf
            .sample(wo, n, true, 0.5, glam::Vec2::splat(0.5))
            .unwrap();
        assert!(s.delta);
        assert_eq!(s.weight, tint);
        assert!((s.wi - reflect(wo, n)).length() < 1e-6);
        assert!((s.wi.dot(n) - wo.dot(n)).abs() < 1e-6);
        assert_eq!(bsdf.eval(wo, s.wi, n, true), Color::ZERO);
        assert_eq!(bsdf.pdf(wo, s.wi, n, true), 0.0);
    }
}

// ---------------------------------------------------------------- importance transport

/// A geometric normal about 25 degrees from [`tilted_normal`], as a coarse smooth-shaded
/// mesh has (the shading normal interpolated, the facet's own elsewhere).
fn facet_normal() -> Vec3A {
    at_angle(tilted_normal(), 25.0)
}

/// The models whose importance mode is tested: the reflectors, the glossy dielectric from
/// both sides (not reciprocal) and smooth glass.
fn importance_models() -> Vec<(String, Bsdf, bool)> {
    let mut models: Vec<(String, Bsdf, bool)> = reflectors()
        .into_iter()
        .map(|(name, b)| (name, b, true))
        .collect();
    for e in [Some(4.0f32), Some(40.0), None] {
        for front_face in [true, false] {
            models.push((
                format!("dielectric n {e:?} front {front_face}"),
                Bsdf::Transmissive {
                    ior: 1.5,
                    exponent: e,
                    absorption: Color::ZERO,
                },
                front_face,
            ));
        }
    }
    models
}

/// Adjointness (Veach 1997, sec. 3.7 and 5.3): in importance transport the BSDF is
/// f*(wo, wi) = f(wi, wo) |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|), and a sampled direction
/// carries f* |wi.ns| / pdf. Checked, for every importance sample of each model at several
/// angles with shading and geometric normals 25 degrees apart, against the radiance
/// `eval` with its arguments swapped (smooth glass: weight 1, no 1/eta^2, times the
/// correction).
///
/// The rule photon tracing used before (the radiance sample's weight times eta^2, with
/// no correction) is checked by the same comparison, which must reject it: for the glossy
/// dielectric and for shading normals it is wrong by more than the tolerance on a large
/// share of the samples.
#[test]
fn importance_transport_is_adjoint_with_the_shading_correction() {
    use caustic_core::material::{TransportMode, shading_correction};
    let (ns, ng) = (tilted_normal(), facet_normal());
    let mut rng = Rng::new(600);
    let close = |a: f32, b: f32| (a - b).abs() <= 2e-3 * b.abs() + 1e-6;
    let (mut old_rule_wrong, mut compared) = (0usize, 0usize);
    for (name, bsdf, front_face) in importance_models() {
        for theta in [0.0, 30.0, 60.0, 80.0] {
            let wo = at_angle(ns, theta);
            let mut taken = 0;
            for _ in 0..5_000 {
                let (u_lobe, u) = (rng.f32(), glam::Vec2::new(rng.f32(), rng.f32()));
                let mode = TransportMode::Importance;
                let Some(s) = bsdf.sample_mode(wo, ns, ng, front_face, u_lobe, u, mode) else {
                    continue;
                };
                let label = format!("{name} at {theta} deg, wi {}", s.wi);
                let pdf = bsdf.pdf_mode(wo, s.wi, ns, front_face, mode);
                assert!(
                    s.delta || close(s.pdf, pdf),
                    "{label}: pdf {} vs {pdf}",
                    s.pdf
                );
                let correction = shading_correction(wo, s.wi, ns, ng);
                // Crossing the surface: eta^2 is what the old rule multiplied by.
                let eta2 = s.eta * s.eta;
                let (expected, old_rule) = if s.delta {
                    // The same numbers give the same branch in radiance transport.
                    let r = bsdf.sample(wo, ns, front_face, u_lobe, u).expect(&label);
                    assert_eq!((s.wi, s.pdf), (r.wi, r.pdf), "{label}");
                    (correction, r.weight[0] * eta2)
                } else {
                    let f_swapped = bsdf.eval(s.wi, wo, ns, front_face)[0];
                    let f_imp = bsdf.eval_mode(wo, s.wi, ns, ng, front_face, mode)[0];
                    assert!(
                        close(f_imp, f_swapped * correction),
                        "{label}: eval_mode {f_imp}"
                    );
                    let cos = s.wi.dot(ns).abs();
                    let f_old = bsdf.eval(wo, s.wi, ns, front_face)[0] * eta2;
                    (f_swapped * correction * cos / s.pdf, f_old * cos / s.pdf)
                };
                assert!(
                    s.weight[0].is_finite() && close(s.weight[0], expected),
                    "{label}: importance weight {} vs adjoint f* cos / pdf {expected}",
                    s.weight[0]
                );
                old_rule_wrong += !close(old_rule, expected) as usize;
                compared += 1;
                taken += 1;
            }
            assert!(taken > 500, "{name} at {theta} deg: only {taken} samples");
        }
    }
    eprintln!("the old rule is off on {old_rule_wrong} of {compared} samples");
    assert!(
        old_rule_wrong * 2 > compared,
        "the old rule passes on {} of {compared} samples: the check has no power",
        compared - old_rule_wrong
    );
}

/// Energy of importance sampling: the mean weight of importance samples equals the
/// integral of f*(wo, wi) |wi.ns| over the sphere, which the test computes with its own
/// warp from the radiance `eval` (arguments swapped) and the correction. Both means within
/// 4 standard errors of their difference. The sampled directions are those of radiance
/// mode, whose distribution `chi_square.rs` tests.
#[test]
fn importance_sample_weights_integrate_the_adjoint() {
    use caustic_core::material::{TransportMode, shading_correction};
    let (ns, ng) = (tilted_normal(), facet_normal());
    let mut rng = Rng::new(700);
    let mut seed = 800;
    for (name, bsdf, front_face) in importance_models() {
        if bsdf.is_delta() {
            continue;
        }
        let e = exponent_of(&bsdf).max(1.0);
        let eta = if front_face { 1.5f32 } else { 1.0 / 1.5 };
        for theta in [10.0, 50.0, 75.0] {
            let wo = at_angle(ns, theta);
            let mut axes = vec![v64(reflect(wo, ns)).normalize(), v64(ns)];
            if let Some(wt) = refract(wo, ns, eta) {
                axes.push(v64(wt).normalize());
            }
            seed += 1;
            let exact = integrate_sphere(100_000, seed, &axes, e, &|wi| {
                bsdf.eval(wi, wo, ns, front_face)
                    * (shading_correction(wo, wi, ns, ng) * wi.dot(ns).abs())
            });
            let m = 100_000;
            let (mut sum, mut sum2) = (0.0f64, 0.0f64);
            for _ in 0..m {
                let (u_lobe, u) = (rng.f32(), glam::Vec2::new(rng.f32(), rng.f32()));
                let mode = TransportMode::Importance;
                if let Some(s) = bsdf.sample_mode(wo, ns, ng, front_face, u_lobe, u, mode) {
                    let w = s.weight[0] as f64;
                    sum += w;
                    sum2 += w * w;
                }
            }
            let mean = sum / m as f64;
            let se = ((sum2 / m as f64 - mean * mean).max(0.0) / (m - 1) as f64).sqrt();
            let sigma = se.hypot(exact.se[0]);
            assert!(
                (mean - exact.mean[0]).abs() <= 4.0 * sigma + 1e-6,
                "{name} at {theta} deg: importance weights average {mean:.5} +- {se:.1e}, \
                 the adjoint integrates to {:.5} +- {:.1e}",
                exact.mean[0],
                exact.se[0]
            );
        }
    }
}
