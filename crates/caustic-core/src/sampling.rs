//! Random numbers and warps.
//!
//! [`Sampler`] gives the numbers of one pixel sample. Each number is a hash of (seed,
//! pixel, sample index, dimension), so an image never depends on thread count, tile order
//! or timing. The pixel positions of a sample count that is a square are stratified like the
//! jittered grid, sqrt(spp) x sqrt(spp) cells with one sample in each: by
//! correlated multi-jittered sampling (Kensler 2013; also one sample in each of the spp thin
//! rows and columns), or at powers of two by the first two dimensions of an Owen-scrambled
//! Sobol sequence, whose every power-of-two prefix is a (0, k, 2)-net. Other counts, and
//! renders whose count is open (a time limit), take Sobol too, so a render stopped after
//! any pass is well covered.

use glam::{Vec2, Vec3A};

mod distribution;
mod sobol;
pub use distribution::{Distribution1D, Distribution2D};
use std::f32::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

/// The splitmix64 finaliser: a bijective 64-bit mix with good avalanche.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A uniform float in [0, 1) from the top 24 bits of a hash.
#[inline]
fn unit_float(h: u64) -> f32 {
    (h >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
}

/// A pseudo-random permutation of `0..len` keyed by `key`, evaluated at `i` (cycle walking
/// over a bijective hash on the next power of two).
#[inline]
pub fn permute(i: u32, len: u32, key: u64) -> u32 {
    debug_assert!(i < len);
    if len <= 1 {
        return 0;
    }
    let bits = 32 - (len - 1).leading_zeros();
    let mask = (1u64 << bits) - 1;
    let half = bits.div_ceil(2);
    let mut x = i as u64;
    loop {
        // Each step is a bijection on `bits`-bit integers.
        x ^= key & mask;
        x = x.wrapping_mul(0x9e37_79b9_7f4a_7c15 | 1) & mask;
        x ^= x >> half;
        x = x.wrapping_mul((key >> 32) | 1) & mask;
        x ^= x >> half;
        if x < len as u64 {
            // Cycle walking alone favours small outputs for some lengths; a keyed rotation
            // (still a bijection) makes every output equally likely over keys. The rotation
            // is taken by multiply-shift (Lemire 2019), not `%`: divisions cost ~40 cycles.
            let rotation = ((mix64(key) >> 32) * len as u64) >> 32;
            let y = x + rotation;
            return if y >= len as u64 { y - len as u64 } else { y } as u32;
        }
    }
}

/// The random numbers of one pixel sample.
///
/// Integrators draw most numbers in sets of four with [`Sampler::next_4d`]: each set is a
/// 4-D Owen-scrambled Sobol point (Burley 2020, through `sobol_burley`), stratified over the
/// pixel's samples, with a different scramble per set and per pixel ("padding"), so that
/// e.g. the light choice and the point on the light of one bounce are stratified jointly.
/// [`Sampler::next_1d`] gives independent hashed numbers for everything else.
#[derive(Debug, Clone)]
pub struct Sampler {
    key: u64,
    pattern: u64,
    sample: u32,
    spp: u32,
    dimension: u64,
    set: u32,
}

impl Sampler {
    /// Numbers for sample `sample` of `spp` in pixel number `pixel` (row-major index).
    #[inline]
    pub fn new(seed: u64, pixel: u64, sample: u32, spp: u32) -> Self {
        let pattern = mix64(mix64(seed ^ 0x6a09_e667_f3bc_c908) ^ pixel);
        let key = mix64(pattern ^ (sample as u64).wrapping_mul(0xbb67_ae85_84ca_a73b));
        Sampler {
            key,
            pattern,
            sample,
            spp: spp.max(1),
            dimension: 0,
            set: 0,
        }
    }

    /// The next four numbers in [0, 1)^4, jointly stratified over the pixel's samples.
    #[inline]
    pub fn next_4d(&mut self) -> [f32; 4] {
        // Sobol points are indexed below 2^16 per seed; later samples take a new seed.
        let index = self.sample & 0xffff;
        let epoch = (self.sample >> 16) as u64;
        let seed = mix64(self.pattern ^ mix64(((self.set as u64) << 32) | epoch));
        self.set += 1;
        sobol::sample_4d(index, seed as u32)
    }

    /// The next number in [0, 1).
    #[inline]
    pub fn next_1d(&mut self) -> f32 {
        self.dimension += 1;
        unit_float(mix64(
            self.key ^ self.dimension.wrapping_mul(0x3c6e_f372_fe94_f82b),
        ))
    }

    /// The next two numbers in [0, 1)^2.
    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_1d(), self.next_1d())
    }

    /// The sample's position inside its pixel, in [0, 1)^2, stratified over the pixel's
    /// `spp` samples: a jittered grid for square counts that are not powers of two (9, 49,
    /// 3600), Sobol otherwise. At a power of two, Sobol's net holds the grid's strata (for
    /// 16 spp: 4 x 4 cells, and 16 x 1, 8 x 2, 2 x 8, 1 x 16 too) and costs about 240
    /// instructions against the grid's 320 (callgrind).
    pub fn pixel_jitter(&mut self) -> Vec2 {
        let m = self.spp.isqrt();
        if m * m == self.spp && !self.spp.is_power_of_two() {
            self.grid_jitter(m)
        } else {
            self.sobol_jitter()
        }
    }

    /// Correlated multi-jitter on an `m` x `m` grid (`m * m == spp`).
    fn grid_jitter(&mut self, m: u32) -> Vec2 {
        let s = permute(self.sample % self.spp, self.spp, self.pattern);
        let (col, row) = (s % m, s / m);
        let sx = permute(col, m, mix64(self.pattern ^ 0xa511_e9b3));
        let sy = permute(row, m, mix64(self.pattern ^ 0x63d8_3595));
        let jitter = self.next_2d();
        let m = m as f32;
        Vec2::new(
            (col as f32 + (sy as f32 + jitter.x) / m) / m,
            (row as f32 + (sx as f32 + jitter.y) / m) / m,
        )
        .min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
    }

    /// The first two dimensions of the pixel's own Owen-scrambled Sobol sequence (a seed
    /// apart from every set of [`Sampler::next_4d`]).
    fn sobol_jitter(&mut self) -> Vec2 {
        let index = self.sample & 0xffff;
        let epoch = (self.sample >> 16) as u64;
        let seed = mix64(self.pattern ^ 0x5851_f42d_4c95_7f2d ^ mix64(epoch));
        let [x, y, _, _] = sobol::sample_4d(index, seed as u32);
        Vec2::new(x, y)
    }
}

/// Uniform point on the unit disk (Shirley and Chiu's concentric map).
#[inline]
pub fn uniform_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, FRAC_PI_2 - FRAC_PI_4 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// Cosine-weighted direction on the hemisphere about +z; pdf = cos(theta)/pi.
#[inline]
pub fn cosine_hemisphere(u: Vec2) -> Vec3A {
    let d = uniform_disk(u);
    let z = (1.0 - d.length_squared()).max(0.0).sqrt();
    Vec3A::new(d.x, d.y, z)
}

/// Pdf of [`cosine_hemisphere`] per solid angle.
#[inline]
pub fn cosine_hemisphere_pdf(cos_theta: f32) -> f32 {
    cos_theta.max(0.0) / PI
}

/// Direction in the Phong lobe cos^n about +z: theta = acos(u^(1/(n+1))).
#[inline]
pub fn phong_lobe(u: Vec2, exponent: f32) -> Vec3A {
    let cos_theta = u.x.powf(1.0 / (exponent + 1.0));
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// Pdf of [`phong_lobe`] per solid angle: (n+1)/(2 pi) cos^n.
#[inline]
pub fn phong_lobe_pdf(cos_theta: f32, exponent: f32) -> f32 {
    if cos_theta <= 0.0 {
        0.0
    } else {
        (exponent + 1.0) / TAU * cos_theta.powf(exponent)
    }
}

/// Point `i` of `n` on the spherical Fibonacci lattice: nearly evenly spread unit
/// vectors, deterministic, for tests that sweep all directions (Keinert et al. 2015,
/// "Spherical Fibonacci Mapping").
pub fn spherical_fibonacci(i: u32, n: u32) -> Vec3A {
    let z = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
    // The golden angle, 2 pi (1 - 1 / phi).
    let phi = i as f32 * 2.399_963;
    let r = (1.0 - z * z).max(0.0).sqrt();
    Vec3A::new(r * phi.cos(), r * phi.sin(), z).normalize()
}

/// Uniform direction on the unit sphere; pdf = 1/(4 pi).
#[inline]
pub fn uniform_sphere(u: Vec2) -> Vec3A {
    let z = 1.0 - 2.0 * u.x;
    let r = (1.0 - z * z).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3A::new(r * phi.cos(), r * phi.sin(), z)
}

/// Uniform direction in the cone about +z with cosine half-angle `cos_max`;
/// pdf = 1/(2 pi (1 - cos_max)).
#[inline]
pub fn uniform_cone(u: Vec2, cos_max: f32) -> Vec3A {
    uniform_cone_1mc(u, 1.0 - cos_max)
}

/// [`uniform_cone`] given `1 - cos_max` directly, which keeps narrow cones precise:
/// with x = 1 - cos(theta), sin(theta) = sqrt(x (2 - x)) does not cancel near the axis.
#[inline]
pub fn uniform_cone_1mc(u: Vec2, one_minus_cos_max: f32) -> Vec3A {
    let x = u.x * one_minus_cos_max;
    let cos_theta = 1.0 - x;
    let sin_theta = (x * (2.0 - x)).max(0.0).sqrt();
    let phi = TAU * u.y;
    Vec3A::new(sin_theta * phi.cos(), sin_theta * phi.sin(), cos_theta)
}

/// Pdf of [`uniform_cone`] per solid angle.
#[inline]
pub fn uniform_cone_pdf(cos_max: f32) -> f32 {
    1.0 / (TAU * (1.0 - cos_max))
}

/// Uniform barycentric coordinates on a triangle (b0, b1, b2).
#[inline]
pub fn uniform_triangle(u: Vec2) -> [f32; 3] {
    let s = u.x.sqrt();
    let b0 = 1.0 - s;
    let b1 = u.y * s;
    [b0, b1, 1.0 - b0 - b1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_is_a_permutation() {
        for len in [1u32, 2, 3, 7, 16, 17, 100, 1000] {
            for key in [0u64, 1, 0xdead_beef, u64::MAX] {
                let mut seen = vec![false; len as usize];
                for i in 0..len {
                    let p = permute(i, len, key) as usize;
                    assert!(!seen[p], "len {len} key {key}: {p} twice");
                    seen[p] = true;
                }
            }
        }
    }

    #[test]
    fn square_spp_fills_every_grid_cell_once() {
        for spp in [1u32, 4, 16, 49, 64] {
            let m = (spp as f32).sqrt() as usize;
            let mut cells = vec![0; spp as usize];
            let mut columns = vec![0; spp as usize];
            for s in 0..spp {
                let j = Sampler::new(7, 12345, s, spp).pixel_jitter();
                assert!((0.0..1.0).contains(&j.x) && (0.0..1.0).contains(&j.y));
                let (cx, cy) = ((j.x * m as f32) as usize, (j.y * m as f32) as usize);
                cells[cy * m + cx] += 1;
                // n-rooks: each of the spp thin columns holds one sample too.
                columns[(j.x * spp as f32) as usize] += 1;
            }
            assert!(cells.iter().all(|&c| c == 1), "spp {spp}: {cells:?}");
            assert!(columns.iter().all(|&c| c == 1), "spp {spp}: {columns:?}");
        }
    }

    /// Non-square and open-ended counts: every power-of-two prefix of a pixel's samples is
    /// a (0, k, 2)-net, one sample in each of the 2^k cells of every shape 2^-a x 2^-(k-a).
    #[test]
    fn non_square_spp_prefixes_are_nets() {
        for spp in [2u32, 3, 8, 10, 32, 200, 1 << 31] {
            for pixel in [0u64, 99, 123_456] {
                let points: Vec<Vec2> = (0..spp.min(256))
                    .map(|s| Sampler::new(3, pixel, s, spp).pixel_jitter())
                    .collect();
                let mut k = 0;
                while 1usize << k <= points.len() {
                    let prefix = &points[..1 << k];
                    for a in 0..=k {
                        let (cols, rows) = (1usize << a, 1usize << (k - a));
                        let mut cells = vec![0; 1 << k];
                        for p in prefix {
                            let (cx, cy) =
                                ((p.x * cols as f32) as usize, (p.y * rows as f32) as usize);
                            cells[cy * cols + cx] += 1;
                        }
                        assert!(
                            cells.iter().all(|&c| c == 1),
                            "spp {spp} pixel {pixel}: first {} samples in {cols}x{rows} cells {cells:?}",
                            1 << k
                        );
                    }
                    k += 1;
                }
            }
        }
    }

    /// With spp < m n cells, every part of the pixel must still be equally likely: the mean
    /// sample position over many pixels is the centre, and each row band gets its share.
    #[test]
    fn non_square_spp_covers_the_pixel_uniformly() {
        for spp in [2u32, 3, 8, 32, 200] {
            let pixels = 4000u64;
            let mut bands = [0u32; 6];
            let mut sum = Vec2::ZERO;
            for p in 0..pixels {
                for s in 0..spp {
                    let j = Sampler::new(11, p, s, spp).pixel_jitter();
                    sum += j;
                    bands[(j.y * 6.0) as usize] += 1;
                }
            }
            let total = (pixels * spp as u64) as f32;
            let mean = sum / total;
            // Standard error of a uniform coordinate's mean: 1/sqrt(12 N); allow 5 of them.
            let tol = 5.0 / (12.0 * total).sqrt();
            assert!(
                (mean - Vec2::splat(0.5)).abs().max_element() < tol,
                "spp {spp}: {mean}"
            );
            for b in bands {
                let share = b as f32 / total;
                // Binomial standard error of a 1/6 share, 5 of them.
                let tol = 5.0 * (1.0 / 6.0 * 5.0 / 6.0 / total).sqrt();
                assert!(
                    (share - 1.0 / 6.0).abs() < tol,
                    "spp {spp}: bands {bands:?}"
                );
            }
        }
    }

    #[test]
    fn samplers_are_deterministic_and_distinct() {
        let a: Vec<f32> = (0..8)
            .map(|_| 0)
            .scan(Sampler::new(1, 2, 3, 16), |s, _| Some(s.next_1d()))
            .collect();
        let b: Vec<f32> = (0..8)
            .map(|_| 0)
            .scan(Sampler::new(1, 2, 3, 16), |s, _| Some(s.next_1d()))
            .collect();
        let c: Vec<f32> = (0..8)
            .map(|_| 0)
            .scan(Sampler::new(1, 2, 4, 16), |s, _| Some(s.next_1d()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
