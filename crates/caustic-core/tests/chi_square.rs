//! Chi-square goodness-of-fit tests of every sampling routine against its pdf.
//!
//! # Method
//!
//! Each test draws `N` samples from a sampler and counts them in bins: directions in
//! (theta, phi) bins of a local frame (the lobe axis, the normal or the direction to a
//! light), points in cells of the plane for the 2D warps. The expected count of a bin is
//! `N` times the pdf integrated over the bin: numerically, by adaptive Gauss-Legendre
//! cubature (so the test never trusts the closed forms it is checking), exactly for the
//! cells whose area is known in closed form. A sampler that returns `None` (a zero-weight
//! sample) puts its sample in a "lost" bin whose expected mass is `1 - integral of the pdf
//! over the sphere`.
//!
//! Bins whose expected count is below 5 are pooled (in order of increasing expected count)
//! until every pooled cell expects at least 5, the usual validity condition of the
//! chi-square approximation. The statistic `sum (O - E)^2 / E` over `k` cells is compared
//! with the chi-square distribution with `k - 1` degrees of freedom.
//!
//! # Significance
//!
//! The whole file runs fewer than [`TESTS_IN_FILE`] goodness-of-fit tests. With a
//! Bonferroni correction every test runs at level `1e-4 / TESTS_IN_FILE`, so if every
//! sampler is right the probability that any test of the file fails is at most `1e-4`.
//! (The seeds are fixed, so a run is deterministic; the level says how unlucky a seed can
//! be before a correct sampler fails.) The chi-square survival function and quantiles are
//! the `statrs` crate's, checked below against standard tables.
//!
//! Negative controls (`*_rejects_*`) feed the harness a sampler and a pdf that differ by a
//! few per cent and require it to reject: the tests have the power to fail. Tests whose
//! documentation says FAILS demonstrate bugs in the library; each says what is wrong and
//! how to fix it.

mod common;

use caustic_core::Color;
use caustic_core::geometry::triangle::RayShear;
use caustic_core::geometry::{Frame, Ray, Sphere, Triangle};
use caustic_core::light::Light;
use caustic_core::material::Bsdf;
use caustic_core::material::dielectric::{reflect, refract};
use caustic_core::sampling::{
    cosine_hemisphere, cosine_hemisphere_pdf, mix64, phong_lobe, phong_lobe_pdf, uniform_cone,
    uniform_cone_pdf, uniform_disk, uniform_sphere, uniform_triangle,
};
use glam::{Vec2, Vec3A};
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::f64::consts::{PI, TAU};

/// Upper bound on the number of goodness-of-fit tests in this file (Bonferroni): 116 with
/// the GGX cases (`CHI2_DEBUG=1 ... -- --nocapture` prints one line per test).
const TESTS_IN_FILE: f64 = 150.0;
/// Family-wise significance of the file.
const FAMILY_ALPHA: f64 = 1e-4;
/// Minimum expected count of a cell after pooling.
const MIN_EXPECTED: f64 = 5.0;

// ---------------------------------------------------------------- random numbers

/// splitmix64: independent uniform numbers, not the renderer's stratified sampler.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(mix64(seed ^ 0x5851_f42d_4c95_7f2d))
    }
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }
    /// Uniform in [0, 1) with 24 bits, like the renderer's numbers.
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
    fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }
}

// ---------------------------------------------------------------- chi-square distribution

fn chi_squared(dof: f64) -> ChiSquared {
    ChiSquared::new(dof).expect("a chi-square distribution has positive degrees of freedom")
}

/// P(X > x) for X chi-square with `dof` degrees of freedom.
fn chi2_sf(x: f64, dof: f64) -> f64 {
    chi_squared(dof).sf(x)
}

/// The x with P(X > x) = alpha.
fn chi2_quantile_upper(alpha: f64, dof: f64) -> f64 {
    chi_squared(dof).inverse_cdf(1.0 - alpha)
}

#[test]
fn chi_square_tails_match_closed_forms_and_tables() {
    // Even dof: Q(k/2, x/2) = e^{-x/2} sum_{j < k/2} (x/2)^j / j!  (Poisson sum).
    for dof in [2u32, 4, 10, 50, 100, 400, 2000] {
        for x_over_dof in [0.3, 0.9, 1.0, 1.2, 1.6, 2.5] {
            let x = x_over_dof * dof as f64;
            let h = 0.5 * x;
            // Sum in log space so that large dof does not overflow.
            let mut log_term = -h;
            let mut exact = log_term.exp();
            for j in 1..dof / 2 {
                log_term += h.ln() - (j as f64).ln();
                exact += log_term.exp();
            }
            let got = chi2_sf(x, dof as f64);
            let tol = 1e-9 * exact.max(1e-300) + 1e-14;
            assert!(
                (got - exact).abs() <= tol.max(1e-9 * exact),
                "dof {dof} x {x}: {got} vs {exact}"
            );
        }
    }
    // One dof: P(X > x) = erfc(sqrt(x/2)); the 5% point is 3.841458820694124,
    // the 1e-4 point 15.136705226623606 (standard tables). 10 dof, 1%: 23.209251158954356.
    assert!((chi2_quantile_upper(0.05, 1.0) - 3.841_458_820_694_124).abs() < 1e-7);
    assert!((chi2_quantile_upper(1e-4, 1.0) - 15.136_705_226_623_606).abs() < 1e-6);
    assert!((chi2_quantile_upper(0.01, 10.0) - 23.209_251_158_954_356).abs() < 1e-6);
    // As far out as the tests look (each at 1e-4 / TESTS_IN_FILE), over the degrees of
    // freedom they have: the quantile's tail probability is right to 0.1 %.
    let alpha = FAMILY_ALPHA / TESTS_IN_FILE;
    for dof in [1.0, 10.0, 100.0, 1000.0, 5000.0] {
        let tail = chi2_sf(chi2_quantile_upper(alpha, dof), dof);
        assert!(
            (tail / alpha - 1.0).abs() < 1e-3,
            "dof {dof}: {tail} vs {alpha}"
        );
    }
}

// ---------------------------------------------------------------- the test

/// Result of one goodness-of-fit test.
#[derive(Debug)]
struct Fit {
    statistic: f64,
    dof: f64,
    p_value: f64,
    cells: usize,
}

/// Chi-square statistic of `observed` counts against `expected` counts (same length,
/// sums equal up to numerical integration error), pooling small cells.
fn chi_square(observed: &[u64], expected: &[f64]) -> Fit {
    assert_eq!(observed.len(), expected.len());
    let mut order: Vec<usize> = (0..expected.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let mut cells: Vec<(f64, f64)> = Vec::new();
    let (mut pool_o, mut pool_e) = (0.0, 0.0);
    for &i in &order {
        pool_o += observed[i] as f64;
        pool_e += expected[i].max(0.0);
        if pool_e >= MIN_EXPECTED {
            cells.push((pool_o, pool_e));
            (pool_o, pool_e) = (0.0, 0.0);
        }
    }
    if pool_o > 0.0 || pool_e > 0.0 {
        match cells.last_mut() {
            Some(last) => {
                last.0 += pool_o;
                last.1 += pool_e;
            }
            None => cells.push((pool_o, pool_e)),
        }
    }
    let mut statistic = 0.0;
    for &(o, e) in &cells {
        if e <= 0.0 {
            // Samples where the pdf says there are none.
            statistic = if o > 0.0 { f64::INFINITY } else { statistic };
            continue;
        }
        statistic += (o - e) * (o - e) / e;
    }
    let dof = (cells.len().max(2) - 1) as f64;
    Fit {
        statistic,
        dof,
        p_value: chi2_sf(statistic, dof),
        cells: cells.len(),
    }
}

/// Per-test significance after the Bonferroni correction.
fn per_test_alpha() -> f64 {
    FAMILY_ALPHA / TESTS_IN_FILE
}

fn assert_fits(name: &str, observed: &[u64], expected: &[f64]) {
    let fit = chi_square(observed, expected);
    if std::env::var_os("CHI2_DEBUG").is_some() {
        let mut worst: Vec<(f64, usize)> = (0..observed.len())
            .filter(|&i| expected[i] > 0.0)
            .map(|i| {
                let d = observed[i] as f64 - expected[i];
                (d * d / expected[i], i)
            })
            .collect();
        worst.sort_by(|a, b| b.0.total_cmp(&a.0));
        eprintln!("{name}: {fit:?}");
        for &(c, i) in worst.iter().take(12) {
            eprintln!(
                "  bin {i}: O {} E {:.1} contribution {c:.1}",
                observed[i], expected[i]
            );
        }
    }
    let alpha = per_test_alpha();
    assert!(
        fit.p_value >= alpha,
        "{name}: chi-square {:.1} with {} dof ({} cells) exceeds the critical value {:.1} \
         (p = {:.3e} < {alpha:.1e}): the samples do not follow the pdf",
        fit.statistic,
        fit.dof,
        fit.cells,
        chi2_quantile_upper(alpha, fit.dof),
        fit.p_value
    );
}

fn assert_rejects(name: &str, observed: &[u64], expected: &[f64]) {
    let fit = chi_square(observed, expected);
    assert!(
        fit.p_value < per_test_alpha(),
        "{name}: the harness accepted a wrong pdf ({fit:?})"
    );
}

// ---------------------------------------------------------------- direction bins

/// Bins on the sphere of directions: theta bins with the given edges (0 to pi) and
/// `n_phi` equal phi bins, in `frame` (theta measured from `frame.n`).
struct SphereBins {
    frame: Frame,
    theta_edges: Vec<f64>,
    n_phi: usize,
}

/// `k` equal theta bins over [0, pi].
fn uniform_edges(k: usize) -> Vec<f64> {
    (0..=k).map(|i| PI * i as f64 / k as f64).collect()
}

/// `k_core` bins over [0, theta_core] and `k_rest` over [theta_core, pi]: fine bins near
/// the axis of a narrow lobe.
fn concentrated_edges(theta_core: f64, k_core: usize, k_rest: usize) -> Vec<f64> {
    let theta_core = theta_core.min(PI);
    let mut edges: Vec<f64> = (0..=k_core)
        .map(|i| theta_core * i as f64 / k_core as f64)
        .collect();
    for i in 1..=k_rest {
        edges.push(theta_core + (PI - theta_core) * i as f64 / k_rest as f64);
    }
    edges.dedup();
    edges
}

/// Edges for a cos^n lobe: fine up to the angle holding all but 1e-5 of its mass.
fn lobe_edges(exponent: f64) -> Vec<f64> {
    let theta_core = (1e-5f64).powf(1.0 / (exponent + 1.0)).acos();
    concentrated_edges(theta_core, 24, 10)
}

/// Nodes and weights of 3-point Gauss-Legendre on [-1, 1].
const GL3: [(f64, f64); 3] = [
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.0, 8.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

impl SphereBins {
    fn new(axis: Vec3A, theta_edges: Vec<f64>, n_phi: usize) -> Self {
        SphereBins {
            frame: Frame::from_normal(axis.normalize()),
            theta_edges,
            n_phi,
        }
    }

    fn len(&self) -> usize {
        (self.theta_edges.len() - 1) * self.n_phi
    }

    fn direction(&self, theta: f64, phi: f64) -> Vec3A {
        let (st, ct) = theta.sin_cos();
        let local = Vec3A::new((st * phi.cos()) as f32, (st * phi.sin()) as f32, ct as f32);
        self.frame.to_world(local)
    }

    fn index(&self, w: Vec3A) -> usize {
        let l = self.frame.to_local(w.normalize());
        let (x, y, z) = (l.x as f64, l.y as f64, l.z as f64);
        // atan2, not acos(z): near the axis z is 1 - a few ulps and has no precision left.
        let theta = (x * x + y * y).sqrt().atan2(z);
        let phi = y.atan2(x).rem_euclid(TAU);
        let n_theta = self.theta_edges.len() - 1;
        let it = self
            .theta_edges
            .partition_point(|&e| e <= theta)
            .saturating_sub(1)
            .min(n_theta - 1);
        let ip = ((phi / TAU * self.n_phi as f64) as usize).min(self.n_phi - 1);
        it * self.n_phi + ip
    }

    /// Integral of a solid-angle pdf over every bin (adaptive 3 x 3-point Gauss-Legendre
    /// cubature on s x s sub-cells, in theta and phi with the sin(theta) Jacobian). A bin
    /// is refined until two levels agree to 2e-4 relative; bins that the pdf's support
    /// boundary crosses always get 64 x 64 sub-cells. An error d (relative) in a bin that
    /// expects E counts adds about E d^2 to the statistic: with E up to 1e4 and d < 2e-4
    /// that is < 4e-4 per bin, far below the statistic's standard deviation
    /// sqrt(2 dof) ~ 50.
    fn integrate(&self, pdf: &dyn Fn(Vec3A) -> f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len());
        for it in 0..self.theta_edges.len() - 1 {
            let (t0, t1) = (self.theta_edges[it], self.theta_edges[it + 1]);
            for ip in 0..self.n_phi {
                let p0 = TAU * ip as f64 / self.n_phi as f64;
                let p1 = TAU * (ip + 1) as f64 / self.n_phi as f64;
                out.push(self.integrate_bin(pdf, t0, t1, p0, p1));
            }
        }
        out
    }

    fn integrate_bin(&self, pdf: &dyn Fn(Vec3A) -> f64, t0: f64, t1: f64, p0: f64, p1: f64) -> f64 {
        // The rule on s x s sub-cells, and whether the pdf's support ends inside the bin
        // (some nodes zero, some not): two levels of a rule can agree by chance across
        // such an edge, so those bins always get the finest level.
        let rule = |s: usize| -> (f64, bool) {
            let (ht, hp) = ((t1 - t0) / s as f64, (p1 - p0) / s as f64);
            let (mut sum, mut zeros, mut nonzeros) = (0.0, false, false);
            for i in 0..s {
                for &(xt, wt) in &GL3 {
                    let theta = t0 + ht * (i as f64 + 0.5 + 0.5 * xt);
                    let jac = theta.sin();
                    for j in 0..s {
                        for &(xp, wp) in &GL3 {
                            let phi = p0 + hp * (j as f64 + 0.5 + 0.5 * xp);
                            let v = pdf(self.direction(theta, phi));
                            zeros |= v == 0.0;
                            nonzeros |= v != 0.0;
                            sum += wt * wp * jac * v;
                        }
                    }
                }
            }
            (sum * 0.25 * ht * hp, zeros && nonzeros)
        };
        const FINEST: usize = 64;
        let (mut coarse, edge) = rule(4);
        if edge {
            return rule(FINEST).0;
        }
        let mut s = 4;
        loop {
            let (fine, edge) = rule(2 * s);
            s *= 2;
            if edge && s < FINEST {
                return rule(FINEST).0;
            }
            if (fine - coarse).abs() <= 2e-4 * fine.abs() + 1e-13 || s >= FINEST {
                return fine;
            }
            coarse = fine;
        }
    }
}

/// Draws `n` directions (or losses) and tests them against `pdf`.
fn direction_test(
    name: &str,
    bins: &SphereBins,
    n: usize,
    seed: u64,
    mut sample: impl FnMut(&mut Rng) -> Option<Vec3A>,
    pdf: &dyn Fn(Vec3A) -> f64,
    expect_fit: bool,
) {
    let (observed, expected) = histogram(bins, n, seed, &mut sample, pdf);
    if expect_fit {
        assert_fits(name, &observed, &expected);
    } else {
        assert_rejects(name, &observed, &expected);
    }
}

/// Observed and expected counts; the last entry is the lost bin.
fn histogram(
    bins: &SphereBins,
    n: usize,
    seed: u64,
    sample: &mut dyn FnMut(&mut Rng) -> Option<Vec3A>,
    pdf: &dyn Fn(Vec3A) -> f64,
) -> (Vec<u64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let mut observed = vec![0u64; bins.len() + 1];
    for _ in 0..n {
        match sample(&mut rng) {
            Some(w) => {
                assert!(
                    w.is_finite() && (w.length() - 1.0).abs() < 1e-4,
                    "not a unit direction: {w}"
                );
                observed[bins.index(w)] += 1;
            }
            None => observed[bins.len()] += 1,
        }
    }
    let mass = bins.integrate(pdf);
    let total: f64 = mass.iter().sum();
    assert!(
        total <= 1.0 + 1e-3,
        "the pdf integrates to {total} > 1 over the sphere"
    );
    let mut expected: Vec<f64> = mass.iter().map(|m| m * n as f64).collect();
    expected.push((1.0 - total).max(0.0) * n as f64);
    (observed, expected)
}

/// A unit vector from spherical angles about +z (radians).
fn dir(theta_deg: f64, phi_deg: f64) -> Vec3A {
    let (t, p) = (theta_deg.to_radians(), phi_deg.to_radians());
    Vec3A::new(
        (t.sin() * p.cos()) as f32,
        (t.sin() * p.sin()) as f32,
        t.cos() as f32,
    )
}

/// A tilted shading normal, so that frames other than the identity are exercised.
fn tilted_normal() -> Vec3A {
    Vec3A::new(0.3, -0.5, 0.8).normalize()
}

/// `wo` at `theta_deg` from `n`, in an arbitrary azimuth.
fn outgoing(n: Vec3A, theta_deg: f64) -> Vec3A {
    let f = Frame::from_normal(n);
    f.to_world(dir(theta_deg, 37.0)).normalize()
}

const N: usize = 1_000_000;

// ---------------------------------------------------------------- warps

#[test]
fn cosine_hemisphere_follows_its_pdf() {
    let bins = SphereBins::new(Vec3A::Z, uniform_edges(36), 48);
    direction_test(
        "cosine_hemisphere",
        &bins,
        N,
        1,
        |r| Some(cosine_hemisphere(r.vec2())),
        &|w| cosine_hemisphere_pdf(w.z) as f64,
        true,
    );
}

#[test]
fn cosine_hemisphere_rejects_the_uniform_pdf() {
    let bins = SphereBins::new(Vec3A::Z, uniform_edges(36), 48);
    direction_test(
        "cosine samples vs uniform-hemisphere pdf",
        &bins,
        N,
        2,
        |r| Some(cosine_hemisphere(r.vec2())),
        &|w| if w.z > 0.0 { 1.0 / TAU } else { 0.0 },
        false,
    );
}

#[test]
fn phong_lobe_follows_its_pdf() {
    for (i, exponent) in [1.0f32, 21.0, 2001.0].into_iter().enumerate() {
        let bins = SphereBins::new(Vec3A::Z, lobe_edges(exponent as f64), 36);
        direction_test(
            &format!("phong_lobe n = {exponent}"),
            &bins,
            N,
            10 + i as u64,
            |r| Some(phong_lobe(r.vec2(), exponent)),
            &|w| phong_lobe_pdf(w.z, exponent) as f64,
            true,
        );
    }
}

#[test]
fn phong_lobe_test_rejects_a_slightly_wrong_exponent() {
    // n = 2001 samples against the pdf of n = 2101 (5% narrower): must be rejected.
    let bins = SphereBins::new(Vec3A::Z, lobe_edges(2001.0), 36);
    direction_test(
        "phong 2001 vs pdf 2101",
        &bins,
        N,
        13,
        |r| Some(phong_lobe(r.vec2(), 2001.0)),
        &|w| phong_lobe_pdf(w.z, 2101.0) as f64,
        false,
    );
}

#[test]
fn uniform_sphere_follows_its_pdf() {
    let bins = SphereBins::new(tilted_normal(), uniform_edges(36), 48);
    direction_test(
        "uniform_sphere",
        &bins,
        N,
        20,
        |r| Some(uniform_sphere(r.vec2())),
        &|_| 1.0 / (4.0 * PI),
        true,
    );
}

#[test]
fn uniform_cone_follows_its_pdf() {
    for (i, half_angle_deg) in [5.0f64, 30.0, 89.0, 150.0].into_iter().enumerate() {
        cone_test(half_angle_deg, 30 + i as u64);
    }
}

/// FAILS at the time of writing: `uniform_cone` computes `sin(theta)` as
/// `sqrt(1 - cos^2)` from an `f32` cosine, which cancels catastrophically in narrow cones
/// (at 1 degree `1 - cos(theta)` is at most 2600 ulps of 1, and near the axis a few ulps),
/// so the directions' angles from the axis are wrong by up to several per cent. Fix:
/// compute `x = u.x * (1 - cos_max)` (the exact `1 - cos(theta)`), `cos_theta = 1 - x`
/// and `sin_theta = sqrt(x * (2 - x))` (pbrt-v4 avoids the same cancellation for small
/// cones); with it this test passes (checked on a copy of the tree).
#[test]
fn uniform_cone_keeps_its_precision_in_narrow_cones() {
    for (i, half_angle_deg) in [1.0f64, 0.5].into_iter().enumerate() {
        cone_test(half_angle_deg, 35 + i as u64);
    }
}

/// `uniform_cone` for the cone whose `f32` cosine is that of `half_angle_deg`. The cone
/// the warp means is the one of `1 - cos_max` (exact in f32 near 1), so the test's pdf is
/// 1 / (2 pi (1 - cos_max)) inside the angle 2 asin(sqrt((1 - cos_max) / 2)) (measured
/// with atan2: no precision is lost near the axis), as `uniform_cone_pdf` says.
fn cone_test(half_angle_deg: f64, seed: u64) {
    let cos_max = half_angle_deg.to_radians().cos() as f32;
    let one_minus_cos = 1.0 - cos_max as f64;
    let theta_max = 2.0 * (0.5 * one_minus_cos).sqrt().asin();
    let bins = SphereBins::new(Vec3A::Z, concentrated_edges(theta_max, 24, 6), 36);
    direction_test(
        &format!("uniform_cone {half_angle_deg} deg"),
        &bins,
        N,
        seed,
        |r| Some(uniform_cone(r.vec2(), cos_max)),
        &|w| {
            let (x, y, z) = (w.x as f64, w.y as f64, w.z as f64);
            if (x * x + y * y).sqrt().atan2(z) <= theta_max {
                uniform_cone_pdf(cos_max) as f64
            } else {
                0.0
            }
        },
        true,
    );
}

/// 2D test of `uniform_triangle` on the triangle (0,0), (1,0), (0,1) in an m x m grid:
/// a cell below the diagonal holds area 1/m^2, a cell on it 1/(2 m^2) (exact).
fn triangle_histogram(
    m: usize,
    n: usize,
    seed: u64,
    warp: impl Fn(Vec2) -> [f32; 3],
) -> (Vec<u64>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let mut observed = vec![0u64; m * m];
    for _ in 0..n {
        let b = warp(rng.vec2());
        assert!(b.iter().all(|&x| (0.0..=1.0).contains(&x)), "{b:?}");
        assert!((b[0] + b[1] + b[2] - 1.0).abs() < 1e-6, "{b:?}");
        let (x, y) = (b[1] as f64, b[2] as f64);
        let i = ((x * m as f64) as usize).min(m - 1);
        let j = ((y * m as f64) as usize).min(m - 1);
        observed[j * m + i] += 1;
    }
    let cell = 1.0 / (m * m) as f64;
    let expected = (0..m * m)
        .map(|k| {
            let (i, j) = (k % m, k / m);
            let area = if i + j + 2 <= m {
                cell
            } else if i + j >= m {
                0.0
            } else {
                0.5 * cell
            };
            area / 0.5 * n as f64
        })
        .collect();
    (observed, expected)
}

#[test]
fn uniform_triangle_is_uniform_on_the_triangle() {
    let (o, e) = triangle_histogram(40, N, 40, uniform_triangle);
    assert_fits("uniform_triangle", &o, &e);
}

#[test]
fn triangle_test_rejects_the_naive_warp() {
    // b0 = 1 - u (no square root) crowds samples towards the p0 corner.
    let naive = |u: Vec2| {
        let s = u.x.sqrt().powf(1.1);
        let b0 = 1.0 - s;
        let b1 = u.y * s;
        [b0, b1, 1.0 - b0 - b1]
    };
    let (o, e) = triangle_histogram(40, N, 41, naive);
    assert_rejects("triangle warp with s = sqrt(u)^1.1", &o, &e);
}

/// Area of the cell [x0, x1] x [y0, y1] inside the unit disk (composite 8-point
/// Gauss-Legendre in x over 64 panels; the integrand is continuous with kinks, so the
/// error is far below a count's standard error).
fn disk_cell_area(x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    const GL8: [(f64, f64); 8] = common::GAUSS_LEGENDRE_8;
    let panels = 64;
    let h = (x1 - x0) / panels as f64;
    let mut area = 0.0;
    for p in 0..panels {
        for &(x, w) in &GL8 {
            let xx = x0 + h * (p as f64 + 0.5 + 0.5 * x);
            let s = (1.0 - xx * xx).max(0.0).sqrt();
            let len = (y1.min(s) - y0.max(-s)).max(0.0);
            area += 0.5 * h * w * len;
        }
    }
    area
}

#[test]
fn uniform_disk_is_uniform_on_the_disk() {
    // Cartesian cells (numerical areas): sensitive to the concentric map's square seams.
    let m = 32;
    let mut rng = Rng::new(50);
    let mut observed = vec![0u64; m * m];
    for _ in 0..N {
        let p = uniform_disk(rng.vec2());
        assert!(p.length_squared() <= 1.0 + 1e-6, "{p}");
        let i = (((p.x as f64 + 1.0) * 0.5 * m as f64) as usize).min(m - 1);
        let j = (((p.y as f64 + 1.0) * 0.5 * m as f64) as usize).min(m - 1);
        observed[j * m + i] += 1;
    }
    let h = 2.0 / m as f64;
    let expected: Vec<f64> = (0..m * m)
        .map(|k| {
            let (i, j) = (k % m, k / m);
            let (x0, y0) = (-1.0 + h * i as f64, -1.0 + h * j as f64);
            disk_cell_area(x0, x0 + h, y0, y0 + h) / PI * N as f64
        })
        .collect();
    let total: f64 = expected.iter().sum::<f64>() / N as f64;
    assert!(
        (total - 1.0).abs() < 1e-6,
        "cell areas sum to {total} of pi"
    );
    assert_fits("uniform_disk (cartesian)", &observed, &expected);

    disk_polar_test("uniform_disk (polar)", 51, |r| uniform_disk(r.vec2()));
}

/// Points of the unit disk from `sample` against the uniform distribution, in polar cells
/// with exact areas: (r1^2 - r0^2) (phi1 - phi0) / (2 pi).
fn disk_polar_test(name: &str, seed: u64, mut sample: impl FnMut(&mut Rng) -> Vec2) {
    let (nr, nphi) = (16, 32);
    let mut rng = Rng::new(seed);
    let mut observed = vec![0u64; nr * nphi];
    for _ in 0..N {
        let p = sample(&mut rng);
        let (x, y) = (p.x as f64, p.y as f64);
        let r = (x * x + y * y).sqrt();
        assert!(r <= 1.0 + 1e-5, "{name}: {p} is off the disk");
        let phi = y.atan2(x).rem_euclid(TAU);
        let ir = ((r * nr as f64) as usize).min(nr - 1);
        let ip = ((phi / TAU * nphi as f64) as usize).min(nphi - 1);
        observed[ir * nphi + ip] += 1;
    }
    let expected: Vec<f64> = (0..nr * nphi)
        .map(|k| {
            let ir = k / nphi;
            let (r0, r1) = (ir as f64 / nr as f64, (ir + 1) as f64 / nr as f64);
            (r1 * r1 - r0 * r0) / nphi as f64 * N as f64
        })
        .collect();
    assert_fits(name, &observed, &expected);
}

/// The pixel jitter is uniform over the pixel for every sample count: positions of all
/// samples of 4000 pixels (each pixel's pattern is independent) in a 12 x 12 grid of the
/// pixel, expected uniform. The samples of one pixel are stratified, which makes the
/// counts less variable than multinomial counts, so the chi-square test is conservative
/// for them (it can only pass more easily), while a region of the pixel that is never
/// sampled still stands out.
///
/// FAILS at the time of writing (commit 98df75c) for 5, 8, 9, 25 and 32 samples:
/// `sampling::permute(i, len, key)` walks a keyed bijection of the next power of two
/// until it lands below `len`, and for a fixed `i` the result is far from uniform over
/// keys when `len` is not a power of two (`permute(0, 3, key)` is 0 for half of all keys,
/// `permute(0, 9, key)` is 8 for 14% instead of 11%). The cell of a sample is a
/// permutation of the cells, so each pixel still gets one sample per cell, but the
/// sub-cell strata `sx = permute(col, m)` and `sy = permute(row, n)` then favour some
/// positions inside the cells (for m = 3, column 0 takes the first sub-row half the
/// time), so the pixel is not sampled uniformly. (Before commit 7599c02 the cells
/// spp..m n were never sampled at all.) Fix: end `permute` with a key-dependent rotation,
/// `return ((x + mix64(key) % len as u64) % len as u64) as u32;` - still a bijection,
/// and uniform over keys for every `i`; with it every count here passes. (The rotation is
/// now taken by multiply-shift, and non-square counts use Sobol points instead.)
#[test]
fn pixel_jitter_is_uniform_for_every_sample_count() {
    use caustic_core::sampling::Sampler;
    let g = 12;
    let mut failures = Vec::new();
    for spp in [1u32, 2, 3, 4, 5, 8, 9, 16, 25, 32, 128] {
        let pixels = 4000 * 16 / spp.min(16) as u64;
        let mut observed = vec![0u64; g * g];
        for pixel in 0..pixels {
            for s in 0..spp {
                let j = Sampler::new(77, pixel, s, spp).pixel_jitter();
                assert!((0.0..1.0).contains(&j.x) && (0.0..1.0).contains(&j.y));
                let (i, k) = ((j.x * g as f32) as usize, (j.y * g as f32) as usize);
                observed[k.min(g - 1) * g + i.min(g - 1)] += 1;
            }
        }
        let total = (pixels * spp as u64) as f64;
        let expected = vec![total / (g * g) as f64; g * g];
        let fit = chi_square(&observed, &expected);
        if fit.p_value < per_test_alpha() {
            failures.push(format!(
                "{spp} spp: chi-square {:.0} with {} dof (critical value {:.0})",
                fit.statistic,
                fit.dof,
                chi2_quantile_upper(per_test_alpha(), fit.dof)
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "the pixel jitter is not uniform at {}",
        failures.join("; ")
    );
}

// ---------------------------------------------------------------- BSDFs

fn bsdf_test(
    name: &str,
    bsdf: &Bsdf,
    n: Vec3A,
    wo: Vec3A,
    front_face: bool,
    bins: &SphereBins,
    seed: u64,
) {
    direction_test(
        name,
        bins,
        N,
        seed,
        |r| {
            let u_lobe = r.f32();
            let u = r.vec2();
            bsdf.sample(wo, n, front_face, u_lobe, u).map(|s| {
                assert!(
                    !s.delta,
                    "{name}: a non-delta model returned a delta sample"
                );
                s.wi
            })
        },
        &|w| bsdf.pdf(wo, w, n, front_face) as f64,
        true,
    );
}

#[test]
fn diffuse_sample_follows_pdf() {
    let bsdf = Bsdf::Diffuse {
        albedo: Color::new(0.2, 0.5, 0.9),
    };
    let n = tilted_normal();
    for (i, theta) in [0.0, 60.0, 89.0].into_iter().enumerate() {
        let wo = outgoing(n, theta);
        let bins = SphereBins::new(n, uniform_edges(36), 48);
        for front_face in [true, false] {
            bsdf_test(
                &format!("diffuse theta_o {theta} front {front_face}"),
                &bsdf,
                n,
                wo,
                front_face,
                &bins,
                100 + 2 * i as u64 + front_face as u64,
            );
        }
    }
}

/// The chi-square test of `bsdf` (a lobe of exponent `e` about the mirror direction) at
/// each incidence angle of `angles` (degrees) on the tilted normal.
fn lobe_case(label: &str, bsdf: &Bsdf, e: f32, angles: &[f64], seed: u64) {
    let n = tilted_normal();
    for (i, &theta) in angles.iter().enumerate() {
        let wo = outgoing(n, theta);
        let bins = SphereBins::new(reflect(wo, n), lobe_edges(e as f64), 36);
        bsdf_test(
            &format!("{label} theta_o {theta}"),
            bsdf,
            n,
            wo,
            true,
            &bins,
            seed + i as u64,
        );
    }
}

fn plastic_case(kd: Color, ks: Color, e: f32, seed: u64) {
    let bsdf = Bsdf::Plastic {
        kd,
        ks,
        exponent: e,
    };
    let label = format!("plastic kd {kd} ks {ks} n {e}");
    lobe_case(&label, &bsdf, e, &[0.0, 45.0, 80.0], seed);
}

#[test]
fn plastic_sample_follows_pdf_broad_lobes() {
    plastic_case(Color::splat(0.5), Color::splat(0.5), 21.0, 200);
    plastic_case(Color::splat(0.8), Color::splat(0.1), 5.0, 210);
}

#[test]
fn plastic_sample_follows_pdf_narrow_lobes() {
    plastic_case(Color::splat(0.2), Color::splat(0.7), 200.0, 220);
    plastic_case(
        Color::new(0.7, 0.2, 0.1),
        Color::new(0.1, 0.3, 0.2),
        50.0,
        230,
    );
    plastic_case(Color::ZERO, Color::splat(0.9), 2001.0, 240);
}

fn glossy_reflector_case(e: f32, angles: [f64; 4], seed: u64) {
    let bsdf = Bsdf::Reflective {
        tint: Color::ONE,
        exponent: Some(e),
    };
    lobe_case(&format!("glossy reflector n {e}"), &bsdf, e, &angles, seed);
}

#[test]
fn glossy_reflector_sample_follows_pdf_n21() {
    glossy_reflector_case(21.0, [0.0, 30.0, 60.0, 85.0], 300);
}

#[test]
fn glossy_reflector_sample_follows_pdf_n2001() {
    glossy_reflector_case(2001.0, [0.0, 45.0, 80.0, 89.0], 310);
}

#[test]
fn glossy_reflector_test_rejects_a_slightly_wrong_pdf() {
    // The sampler of n = 21 against the pdf of n = 22 (a lobe 2% narrower): an
    // off-by-one in an exponent must not pass. The chi-square divergence of the two
    // lobes is about 0.002, so 1e6 samples give a statistic ~2000 above its dof.
    let n = tilted_normal();
    let wo = outgoing(n, 30.0);
    let bsdf = Bsdf::Reflective {
        tint: Color::ONE,
        exponent: Some(21.0),
    };
    let wrong = Bsdf::Reflective {
        tint: Color::ONE,
        exponent: Some(22.0),
    };
    let bins = SphereBins::new(reflect(wo, n), lobe_edges(21.0), 36);
    direction_test(
        "glossy n 21 vs pdf of n 22",
        &bins,
        N,
        350,
        |r| {
            let (ul, u) = (r.f32(), r.vec2());
            bsdf.sample(wo, n, true, ul, u).map(|s| s.wi)
        },
        &|w| wrong.pdf(wo, w, n, true) as f64,
        false,
    );
}

/// The glossy dielectric (ior 1.5) from outside (entering, eta = 1.5) and inside
/// (leaving, eta = 1/1.5; the critical angle is 41.8 degrees, so 60 degrees is total
/// internal reflection), binned about `bins_about`.
fn glossy_dielectric_case(e: f32, bins_about: &str, seed: u64) {
    let n = tilted_normal();
    let bsdf = Bsdf::Transmissive {
        ior: 1.5,
        exponent: Some(e),
        absorption: Color::ZERO,
    };
    let mut seed = seed;
    for (front_face, angles) in [(true, [0.0, 40.0, 75.0]), (false, [20.0, 40.0, 60.0])] {
        for theta in angles {
            let wo = outgoing(n, theta);
            let eta = if front_face { 1.5 } else { 1.0 / 1.5 };
            let axis = match bins_about {
                "normal" => n,
                "reflected" => reflect(wo, n),
                _ => refract(wo, n, eta).unwrap_or(reflect(wo, n)),
            };
            let edges = if bins_about == "normal" {
                uniform_edges(46) // the horizon is a bin edge
            } else {
                lobe_edges(e as f64)
            };
            let bins = SphereBins::new(axis, edges, 36);
            seed += 1;
            bsdf_test(
                &format!(
                    "glossy dielectric n {e} front {front_face} theta_o {theta} \
                     (bins about the {bins_about} direction)"
                ),
                &bsdf,
                n,
                wo,
                front_face,
                &bins,
                seed,
            );
        }
    }
}

#[test]
fn glossy_dielectric_sample_follows_pdf_n21() {
    glossy_dielectric_case(21.0, "normal", 400);
}

#[test]
fn glossy_dielectric_sample_follows_pdf_n2001_refraction_lobe() {
    glossy_dielectric_case(2001.0, "refracted", 410);
}

#[test]
fn glossy_dielectric_sample_follows_pdf_n2001_reflection_lobe() {
    glossy_dielectric_case(2001.0, "reflected", 420);
}

/// Importance transport samples the glossy dielectric's adjoint with its own mixture
/// (radiance sampler plus a far-side cosine lobe): its directions must follow `pdf_mode`,
/// from outside and inside (60 degrees inside is total internal reflection for the
/// radiance sampler, not for the adjoint). Bins about the normal, the horizon an edge.
#[test]
fn glossy_dielectric_importance_sample_follows_pdf_mode() {
    use caustic_core::material::TransportMode;
    let n = tilted_normal();
    let mut seed = 430;
    for e in [4.0f32, 21.0] {
        let bsdf = Bsdf::Transmissive {
            ior: 1.5,
            exponent: Some(e),
            absorption: Color::ZERO,
        };
        for (front_face, theta) in [(true, 0.0), (true, 75.0), (false, 20.0), (false, 60.0)] {
            let wo = outgoing(n, theta);
            let bins = SphereBins::new(n, uniform_edges(46), 36);
            let mode = TransportMode::Importance;
            seed += 1;
            direction_test(
                &format!("glossy dielectric n {e} front {front_face} theta_o {theta}, importance"),
                &bins,
                N,
                seed,
                |r| {
                    let (u_lobe, u) = (r.f32(), r.vec2());
                    bsdf.sample_mode(wo, n, n, front_face, u_lobe, u, mode)
                        .map(|s| s.wi)
                },
                &|w| bsdf.pdf_mode(wo, w, n, front_face, mode) as f64,
                true,
            );
        }
    }
}

// ---------------------------------------------------------------- lights

/// The light's pdf as a function of direction from `p`: the first point of the light's
/// shape along the ray, then `pdf_li` there (zero if the ray misses).
fn light_direction_pdf(light: &Light, p: Vec3A, w: Vec3A) -> f64 {
    let ray = Ray::new(p, w);
    match light {
        Light::Triangle { tri, .. } => {
            let Some(hit) = tri.intersect(&ray, &RayShear::new(ray.dir)) else {
                return 0.0;
            };
            let (q, _) = tri.surface_point(hit.b);
            light.pdf_li(p, q, tri.cross().normalize()) as f64
        }
        Light::Sphere { sphere, .. } => {
            let Some(t) = sphere.intersect(&ray) else {
                return 0.0;
            };
            let (q, _, n_q) = sphere.surface_point(&ray, t);
            light.pdf_li(p, q, n_q) as f64
        }
        // Point lights (and any other light without an area): no ray finds them.
        _ => 0.0,
    }
}

fn light_test(name: &str, light: &Light, p: Vec3A, bins: &SphereBins, seed: u64) {
    direction_test(
        name,
        bins,
        N,
        seed,
        |r| {
            light.sample_li(p, r.vec2()).map(|ls| {
                // The sample's own pdf and target agree with pdf_li and its direction.
                let pdf = light.pdf_li(p, ls.point, ls.normal);
                assert!(
                    (ls.pdf - pdf).abs() <= 1e-3 * pdf,
                    "{name}: sample pdf {} vs pdf_li {pdf}",
                    ls.pdf
                );
                let to_point = (ls.point - p).normalize();
                assert!(
                    to_point.dot(ls.wi) > 1.0 - 1e-5,
                    "{name}: wi misses the point"
                );
                ls.wi
            })
        },
        &|w| light_direction_pdf(light, p, w),
        true,
    );
}

/// Bins about the direction from `p` to the centre of a light seen under half-angle
/// `theta_max` (radians): fine inside, coarse outside.
fn light_bins(axis: Vec3A, theta_max: f64) -> SphereBins {
    SphereBins::new(axis, concentrated_edges(theta_max * 1.0001, 24, 4), 36)
}

#[test]
fn triangle_light_sample_li_follows_pdf_li() {
    let tri = Triangle {
        p: [
            Vec3A::new(0.0, 2.0, 0.0),
            Vec3A::new(1.0, 2.2, 0.5),
            Vec3A::new(-0.3, 2.1, 1.0),
        ],
    };
    let normal = tri.cross().normalize();
    let centroid = (tri.p[0] + tri.p[1] + tri.p[2]) / 3.0;
    // Shading points: far on the emitting side, close to the plane on it, and behind it
    // (only a two-sided triangle lights that one).
    let cases = [
        (
            "far, front",
            centroid + 2.0 * normal + Vec3A::new(0.3, 0.0, -0.2),
            false,
        ),
        (
            "close, front",
            centroid + 0.05 * normal + Vec3A::new(0.1, 0.0, 0.05),
            false,
        ),
        ("behind, two-sided", centroid - 1.0 * normal, true),
    ];
    for (i, (label, p, two_sided)) in cases.into_iter().enumerate() {
        // With one-sided emission the winding normal must face p.
        let facing = (p - centroid).dot(normal) > 0.0;
        assert!(two_sided || facing);
        let light = Light::Triangle {
            tri,
            emission: Color::ONE,
            two_sided,
            prim: 0,
        };
        let axis = (centroid - p).normalize();
        let theta_max = tri
            .p
            .iter()
            .map(|&v| {
                ((v - p).normalize().dot(axis) as f64)
                    .clamp(-1.0, 1.0)
                    .acos()
            })
            .fold(0.0, f64::max);
        light_test(
            &format!("triangle light, {label}"),
            &light,
            p,
            &light_bins(axis, theta_max),
            500 + i as u64,
        );
    }
}

#[test]
fn sphere_light_sample_li_follows_pdf_li() {
    let sphere = Sphere {
        center: Vec3A::new(0.5, 1.0, -0.3),
        radius: 0.7,
    };
    let away = Vec3A::new(0.6, 0.48, 0.64).normalize();
    // Outside, far and close (the cone is then almost a hemisphere), both one- and
    // two-sided; inside, two-sided (uniform area sampling).
    let cases = [
        ("outside, 4 radii", sphere.center + away * 2.8, false),
        ("outside, 1.02 radii", sphere.center + away * 0.714, true),
        ("inside, two-sided", sphere.center + away * 0.42, true),
        ("inside near the surface", sphere.center - away * 0.69, true),
    ];
    for (i, (label, p, two_sided)) in cases.into_iter().enumerate() {
        let light = Light::Sphere {
            sphere,
            emission: Color::ONE,
            two_sided,
            prim: 0,
        };
        let to_center = sphere.center - p;
        let d = to_center.length() as f64;
        let bins = if d > sphere.radius as f64 {
            let theta_max = (sphere.radius as f64 / d).asin();
            light_bins(to_center, theta_max)
        } else {
            SphereBins::new(to_center, uniform_edges(36), 48)
        };
        light_test(
            &format!("sphere light, {label}"),
            &light,
            p,
            &bins,
            600 + i as u64,
        );
    }
}

#[test]
fn sphere_light_test_rejects_area_sampling_pdf_from_outside() {
    // Cone samples from outside against the (valid, but different) area-sampling pdf of
    // the visible cap: the harness must tell the two apart.
    let sphere = Sphere {
        center: Vec3A::ZERO,
        radius: 1.0,
    };
    let light = Light::Sphere {
        sphere,
        emission: Color::ONE,
        two_sided: false,
        prim: 0,
    };
    let p = Vec3A::new(0.0, 0.0, 1.5);
    let theta_max = (1.0f64 / 1.5).asin();
    let bins = light_bins(-Vec3A::Z, theta_max);
    direction_test(
        "sphere cone samples vs cap-area pdf",
        &bins,
        N,
        650,
        |r| light.sample_li(p, r.vec2()).map(|ls| ls.wi),
        &|w| {
            // Uniform over the visible cap's area, converted to solid angle.
            let ray = Ray::new(p, w);
            let Some(t) = sphere.intersect(&ray) else {
                return 0.0;
            };
            let (q, _, n_q) = sphere.surface_point(&ray, t);
            let d = q - p;
            let cos_l = (-d.normalize().dot(n_q)) as f64;
            let cap_area = TAU * (1.0 - 1.0 / 1.5);
            d.length_squared() as f64 / (cos_l * cap_area)
        },
        false,
    );
}

/// FAILS at the time of writing (the light-level consequence of the narrow-cone problem
/// above): a sphere seen under about 1 degree. Its cone samples come from `uniform_cone`.
#[test]
fn sphere_light_sample_li_follows_pdf_li_for_a_small_sphere() {
    let sphere = Sphere {
        center: Vec3A::new(0.5, 1.0, -0.3),
        radius: 0.05,
    };
    let light = Light::Sphere {
        sphere,
        emission: Color::ONE,
        two_sided: false,
        prim: 0,
    };
    let p = sphere.center + Vec3A::new(0.6, 0.48, 0.64).normalize() * 2.8;
    let to_center = sphere.center - p;
    let theta_max = (0.05f64 / 2.8).asin();
    light_test(
        "sphere light under 1 degree",
        &light,
        p,
        &light_bins(to_center, theta_max),
        660,
    );
}

/// FAILS at the time of writing: next-event estimation from a small, distant sphere
/// light is biased dark. For unit emission, `E[1{sample} / pdf]` must equal the solid
/// angle the sphere subtends. `sample_li` samples the cone from the `f32` `cos_max`,
/// which for a sphere under 0.057 degrees is `1 - 8` or `1 - 9` ulps instead of the true
/// `1 - 8.4` ulps: the sampled cone is about 5% off the sphere, so sampled rays miss it
/// (`None`, about 5.5% of them) while `pdf` comes from `sin2_max`. Fix: give the cone warp
/// `1 - cos_max` computed without cancellation (`sin2_max / (1 + cos_max)`, already in
/// `cone_pdf`), e.g. a `uniform_cone` variant taking `one_minus_cos_max` and computing
/// `x = u.x * one_minus_cos_max`, `cos = 1 - x`, `sin = sqrt(x (2 - x))`.
///
/// Tolerance: `1/pdf` is the same for every sample, so the estimate is `(hits / n) / pdf`,
/// binomial with standard error `sqrt(h (1 - h) / n) / pdf`; we allow 4 of those plus
/// 1e-4 relative for the `f32` arithmetic of the pdf.
#[test]
fn small_distant_sphere_light_is_not_darkened() {
    let mut failures = Vec::new();
    for (radius, distance) in [(0.7f32, 2.8f32), (0.02, 2.8), (0.01, 10.0)] {
        let sphere = Sphere {
            center: Vec3A::ZERO,
            radius,
        };
        let light = Light::Sphere {
            sphere,
            emission: Color::ONE,
            two_sided: false,
            prim: 0,
        };
        let p = Vec3A::new(0.0, 0.0, distance);
        let mut rng = Rng::new(670);
        let n = 1_000_000;
        let (mut hits, mut inv_pdf) = (0u64, 0.0f64);
        for _ in 0..n {
            if let Some(ls) = light.sample_li(p, rng.vec2()) {
                hits += 1;
                inv_pdf = 1.0 / ls.pdf as f64;
            }
        }
        let h = hits as f64 / n as f64;
        let estimate = h * inv_pdf;
        let se = (h * (1.0 - h) / n as f64).sqrt() * inv_pdf;
        let (r, d) = (radius as f64, distance as f64);
        let sin2 = (r / d) * (r / d);
        let solid_angle = TAU * sin2 / (1.0 + (1.0 - sin2).sqrt());
        if (estimate - solid_angle).abs() > 4.0 * se + 1e-4 * solid_angle {
            failures.push(format!(
                "sphere of radius {radius} at {distance} (half-angle {:.3} deg): \
                 E[1/pdf] = {estimate:.6e} vs solid angle {solid_angle:.6e} \
                 ({:.2}% of samples lost)",
                (r / d).asin().to_degrees(),
                100.0 * (1.0 - h)
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

// ---------------------------------------------------------------- emission (sample_le)

/// The directions of `light.sample_le` (through `local`, a map of the emission sample to
/// a unit direction: the ray itself, or the ray in the frame of its normal) against `pdf`.
fn emission_test(
    name: &str,
    light: &Light,
    bins: &SphereBins,
    seed: u64,
    local: impl Fn(&caustic_core::light::EmissionSample) -> Vec3A,
    pdf: &dyn Fn(Vec3A) -> f64,
) {
    let sample = |r: &mut Rng| {
        let (u_area, u_dir) = (r.vec2(), r.vec2());
        Some(local(&light.sample_le(u_area, u_dir)))
    };
    direction_test(name, bins, N, seed, sample, pdf, true);
}

#[test]
fn point_light_emits_uniformly_over_the_sphere() {
    let light = Light::Point {
        position: Vec3A::new(0.3, 1.0, -0.2),
        intensity: Color::ONE,
    };
    let bins = SphereBins::new(tilted_normal(), uniform_edges(18), 36);
    let uniform = |_: Vec3A| 1.0 / (4.0 * PI);
    emission_test("point light", &light, &bins, 400, |e| e.dir, &uniform);
}

#[test]
fn spot_light_emits_in_proportion_to_its_falloff() {
    let axis = tilted_normal();
    for (i, (inner, outer)) in [(20.0f64, 30.0f64), (0.0, 45.0), (44.0, 45.0), (60.0, 90.0)]
        .into_iter()
        .enumerate()
    {
        let (ci, co) = (
            inner.to_radians().cos() as f32,
            outer.to_radians().cos() as f32,
        );
        let light = Light::Spot {
            position: Vec3A::new(0.0, 2.0, 0.0),
            direction: axis,
            intensity: Color::ONE,
            cos_inner: ci,
            cos_outer: co,
        };
        // The falloff integrated over the sphere: the smooth ramp t^2 from cos_outer to
        // cos_inner holds (ci - co) / 3 of cos theta, the core 1 - ci.
        let (ci64, co64) = (f64::from(ci), f64::from(co));
        let total = TAU * ((ci64 - co64) / 3.0 + 1.0 - ci64);
        let pdf = |w: Vec3A| f64::from(Light::spot_falloff(w.dot(axis), ci, co)) / total;
        let bins = SphereBins::new(axis, concentrated_edges(outer.to_radians(), 24, 4), 36);
        let name = format!("spot light {inner} to {outer} degrees");
        emission_test(&name, &light, &bins, 410 + i as u64, |e| e.dir, &pdf);
    }
}

#[test]
fn sphere_light_emits_from_uniform_points_in_cosine_directions() {
    let sphere = Sphere {
        center: Vec3A::new(0.5, 1.0, -0.3),
        radius: 0.7,
    };
    for (i, two_sided) in [false, true].into_iter().enumerate() {
        let light = Light::Sphere {
            sphere,
            emission: Color::ONE,
            two_sided,
            prim: 0,
        };
        let seed = 420 + 10 * i as u64;
        // Points: their directions from the centre are uniform over the sphere.
        let bins = SphereBins::new(tilted_normal(), uniform_edges(18), 36);
        let from_center = |e: &caustic_core::light::EmissionSample| {
            assert!(((e.point - sphere.center).length() - sphere.radius).abs() < 1e-5);
            (e.point - sphere.center).normalize()
        };
        let uniform = |_: Vec3A| 1.0 / (4.0 * PI);
        let name = format!("sphere light points (two-sided {two_sided})");
        emission_test(&name, &light, &bins, seed, from_center, &uniform);
        // Directions in the frame of the outward normal: cosine-weighted outwards, and
        // half of them inwards too when two-sided.
        let outward = |e: &caustic_core::light::EmissionSample| {
            let n = (e.point - sphere.center).normalize();
            Frame::from_normal(n).to_local(e.dir)
        };
        let cosine = |w: Vec3A| {
            let c = f64::from(w.z);
            let share = if two_sided { 0.5 } else { 1.0 };
            if c > 0.0 || two_sided {
                share * c.abs() / PI
            } else {
                0.0
            }
        };
        let bins = SphereBins::new(Vec3A::Z, uniform_edges(18), 36);
        let name = format!("sphere light directions (two-sided {two_sided})");
        emission_test(&name, &light, &bins, seed + 1, outward, &cosine);
    }
}

#[test]
fn directional_light_emits_parallel_rays_from_a_uniform_disk() {
    let direction = tilted_normal();
    let (scene_center, scene_radius) = (Vec3A::new(1.0, -2.0, 0.5), 3.0f32);
    let light = Light::Directional {
        direction,
        irradiance: Color::ONE,
        scene_radius,
        scene_center,
    };
    let frame = Frame::from_normal(direction);
    let disk_center = scene_center - direction * scene_radius;
    disk_polar_test("directional light", 440, |r| {
        let e = light.sample_le(r.vec2(), r.vec2());
        assert!(e.dir.dot(direction) > 1.0 - 1e-6, "the rays are parallel");
        let local = frame.to_local(e.point - disk_center) / scene_radius;
        assert!(local.z.abs() < 1e-5, "{local}: off the disk's plane");
        Vec2::new(local.x, local.y)
    });
}

// ---------------------------------------------------------------- phase functions

/// Henyey-Greenstein sampling about a tilted direction of travel, against its own pdf.
fn henyey_greenstein_case(g_sample: f32, g_pdf: f32, seed: u64, expect_fit: bool) {
    use caustic_core::medium::HenyeyGreenstein;
    let d_in = tilted_normal();
    // Fine bins near the forward (g > 0) or backward (g < 0) peak.
    let edges = if g_pdf.abs() > 0.5 {
        concentrated_edges(0.6, 24, 16)
    } else {
        uniform_edges(36)
    };
    let axis = if g_pdf < 0.0 { -d_in } else { d_in };
    let bins = SphereBins::new(axis, edges, 32);
    let (sampler, pdf) = (
        HenyeyGreenstein { g: g_sample },
        HenyeyGreenstein { g: g_pdf },
    );
    direction_test(
        &format!("henyey_greenstein g {g_sample} against pdf g {g_pdf}"),
        &bins,
        N,
        seed,
        |r| Some(sampler.sample(d_in, r.vec2()).wi),
        &|w| pdf.pdf(d_in, w) as f64,
        expect_fit,
    );
}

#[test]
fn henyey_greenstein_sample_follows_pdf() {
    for (i, g) in [-0.7f32, 0.0, 0.0005, 0.3, 0.9].into_iter().enumerate() {
        henyey_greenstein_case(g, g, 300 + i as u64, true);
    }
}

#[test]
fn henyey_greenstein_test_rejects_a_slightly_wrong_g() {
    henyey_greenstein_case(0.3, 0.32, 310, false);
    henyey_greenstein_case(0.9, 0.89, 311, false);
}

// ---------------------------------------------------------------- microfacet (GGX)

/// Edges for a GGX lobe of roughness `alpha`: fine bins out to a few alpha (the lobe's
/// half-width in slope), coarse beyond.
fn ggx_edges(alpha: f64) -> Vec<f64> {
    concentrated_edges((6.0 * alpha).atan() * 2.0, 24, 12)
}

fn gold(alpha: f32) -> Bsdf {
    let p = caustic_core::material::conductor::preset("gold").unwrap();
    Bsdf::Conductor(caustic_core::material::Conductor {
        alpha,
        eta: Color::from(p.eta),
        k: Color::from(p.k),
        tint: Color::ONE,
    })
}

/// The conductor's visible-normal sampling against its pdf, binned about the mirror
/// direction, at incidences up to grazing (89 degrees loses most samples below the
/// horizon: the lost bin checks that the pdf leaves out exactly those).
fn conductor_case(alpha: f32, seed: u64) {
    let n = tilted_normal();
    for (i, theta) in [0.0, 45.0, 80.0, 89.0].into_iter().enumerate() {
        let wo = outgoing(n, theta);
        let bins = SphereBins::new(reflect(wo, n), ggx_edges(alpha as f64), 36);
        bsdf_test(
            &format!("ggx conductor alpha {alpha} theta_o {theta}"),
            &gold(alpha),
            n,
            wo,
            true,
            &bins,
            seed + i as u64,
        );
    }
}

#[test]
fn ggx_conductor_sample_follows_pdf() {
    conductor_case(0.05, 1000);
    conductor_case(0.3, 1010);
    conductor_case(1.0, 1020);
}

#[test]
fn ggx_conductor_test_rejects_a_slightly_wrong_roughness() {
    // Samples of alpha 0.3 against the pdf of alpha 0.31: a 3% error in the roughness
    // (or a G1 left out of the visible density) must not pass.
    let n = tilted_normal();
    let wo = outgoing(n, 45.0);
    let (bsdf, wrong) = (gold(0.3), gold(0.31));
    let bins = SphereBins::new(reflect(wo, n), ggx_edges(0.3), 36);
    direction_test(
        "ggx alpha 0.3 vs pdf of alpha 0.31",
        &bins,
        N,
        1050,
        |r| {
            let (ul, u) = (r.f32(), r.vec2());
            bsdf.sample(wo, n, true, ul, u).map(|s| s.wi)
        },
        &|w| wrong.pdf(wo, w, n, true) as f64,
        false,
    );
}

/// The rough dielectric (ior 1.5) from outside and from inside (beyond the critical angle
/// of 41.8 degrees at 60), bins about the normal with the horizon a bin edge, in both
/// transport modes (they draw the same directions).
fn rough_dielectric_case(alpha: f32, seed: u64) {
    let n = tilted_normal();
    let bsdf = Bsdf::RoughDielectric { ior: 1.5, alpha };
    let mut seed = seed;
    for (front_face, angles) in [(true, [0.0, 50.0, 85.0]), (false, [20.0, 40.0, 60.0])] {
        for theta in angles {
            let wo = outgoing(n, theta);
            let eta = if front_face { 1.5 } else { 1.0 / 1.5 };
            // Fine bins about the refracted direction where there is one.
            let axis = refract(wo, n, eta).unwrap_or(n);
            let bins = SphereBins::new(axis, ggx_edges(alpha as f64 * 1.5), 36);
            seed += 1;
            bsdf_test(
                &format!("ggx dielectric alpha {alpha} front {front_face} theta_o {theta}"),
                &bsdf,
                n,
                wo,
                front_face,
                &bins,
                seed,
            );
        }
    }
}

#[test]
fn ggx_dielectric_sample_follows_pdf() {
    rough_dielectric_case(0.1, 1100);
    rough_dielectric_case(0.5, 1120);
}
