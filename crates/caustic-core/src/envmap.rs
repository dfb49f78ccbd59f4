//! Environment maps: radiance arriving from infinitely far away, stored as an
//! equirectangular (latitude-longitude) image, looked up bilinearly and sampled in
//! proportion to its luminance.
//!
//! The mapping is Mitsuba 3's `envmap` (`src/emitters/envmap.cpp`), so that imported
//! Mitsuba scenes look the same: in the map's own frame a direction `d` has
//! `u = atan2(d.x, -d.z) / 2 pi` (wrapped to [0, 1)) and `v = acos(d.y) / pi`, so the image's
//! top row is straight up (+y), its middle row the horizon, and its middle column looks
//! along +z; world directions are taken into that frame by the inverse of `to_world` (a
//! rotation). Texel column `x` sits at `u = (x + 1/2) / W` and wraps around; row `y` at
//! `v = y / (H - 1)`, so the first and last rows are the poles (a one-row map is constant
//! in `v`).
//!
//! Sampling (pbrt-v4's `ImageInfiniteLight`, Pharr, Jakob, Humphreys 2023, sec. 12.5.2,
//! with its cells laid on the bilinear patches): each patch between four texels is a cell
//! of a piecewise-constant 2-D distribution weighted by the patch's mean luminance times
//! the mean of `sin theta` over its band, which is positive wherever the bilinear radiance
//! is; the
//! density per solid angle is the density in `(u, v)` over `2 pi^2 sin theta`.

use crate::Color;
use crate::sampling::Distribution2D;
use glam::{Mat3A, Vec2, Vec3A};
use std::f32::consts::{PI, TAU};

/// An equirectangular radiance map ready to look up and sample.
#[derive(Clone, PartialEq)]
pub struct EnvironmentMap {
    width: u32,
    height: u32,
    /// Radiance per texel, row by row from the top, times the scale.
    texels: Vec<Color>,
    /// Map frame to world (a rotation).
    to_world: Mat3A,
    /// World to the map's frame.
    to_local: Mat3A,
    distribution: Distribution2D,
    /// Integral of the radiance over the sphere of directions, per channel (W/m^2/...).
    radiance_integral: Color,
}

impl std::fmt::Debug for EnvironmentMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvironmentMap")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("radiance_integral", &self.radiance_integral)
            .finish_non_exhaustive()
    }
}

/// Luminance of linear Rec. 709 RGB (the weights of the sampling distribution).
#[inline]
pub fn luminance(c: Color) -> f32 {
    0.2126 * c.r() + 0.7152 * c.g() + 0.0722 * c.b()
}

impl EnvironmentMap {
    /// The map of `width x height` texels `rgb` (3 floats each, row 0 at the top), each
    /// times `scale`, turned into the world by the rotation `to_world`. The caller has
    /// checked the sizes (at least 1 x 1, `rgb` of `3 * width * height` values) and that
    /// the values are finite and non-negative.
    pub fn new(width: u32, height: u32, rgb: &[f32], scale: f32, to_world: Mat3A) -> Self {
        let (w, h) = (width as usize, height as usize);
        assert!(w >= 1 && h >= 1 && rgb.len() == 3 * w * h);
        let texels: Vec<Color> = rgb
            .chunks_exact(3)
            .map(|c| Color::new(c[0], c[1], c[2]) * scale)
            .collect();
        // One cell per bilinear patch: W columns (wrapping) by max(H - 1, 1) rows.
        let rows = (h - 1).max(1);
        let mut weights = Vec::with_capacity(w * rows);
        let mut integral = [0.0f64; 3];
        for j in 0..rows {
            let (y0, y1) = (j.min(h - 1), (j + 1).min(h - 1));
            // The mean of sin theta over the row's band (exact for a constant map).
            let band = |k: usize| (PI * k as f32 / rows as f32).cos();
            let sin_theta = (band(j) - band(j + 1)) * rows as f32 / PI;
            for i in 0..w {
                let x1 = (i + 1) % w;
                let mean = (texels[y0 * w + i]
                    + texels[y0 * w + x1]
                    + texels[y1 * w + i]
                    + texels[y1 * w + x1])
                    * 0.25;
                weights.push(luminance(mean).max(0.0) * sin_theta);
                for (c, sum) in integral.iter_mut().enumerate() {
                    *sum += (mean[c] * sin_theta) as f64;
                }
            }
        }
        // Each cell covers du dv = 1 / (W rows), which is 2 pi^2 sin theta du dv of solid angle.
        let cells = (w * rows) as f64;
        let k = 2.0 * (PI as f64) * (PI as f64) / cells;
        let radiance_integral = Color::new(
            (integral[0] * k) as f32,
            (integral[1] * k) as f32,
            (integral[2] * k) as f32,
        );
        EnvironmentMap {
            width,
            height,
            texels,
            to_world,
            to_local: to_world.transpose(),
            distribution: Distribution2D::new(&weights, w, rows),
            radiance_integral,
        }
    }

    /// A map of one radiance in every direction (a 1 x 1 map).
    pub fn constant(radiance: Color) -> Self {
        EnvironmentMap::new(1, 1, &radiance.to_array(), 1.0, Mat3A::IDENTITY)
    }

    /// Width and height in texels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The integral of the radiance over the sphere of directions (the irradiance a
    /// sphere's point would get from all around, per channel).
    pub fn radiance_integral(&self) -> Color {
        self.radiance_integral
    }

    /// The map's `(u, v)` of the world direction `dir` (need not be unit).
    #[inline]
    pub fn uv_of(&self, dir: Vec3A) -> Vec2 {
        let d = (self.to_local * dir).normalize_or(Vec3A::Y);
        let mut u = d.x.atan2(-d.z) / TAU;
        if u < 0.0 {
            u += 1.0;
        }
        Vec2::new(u.min(1.0), d.y.clamp(-1.0, 1.0).acos() / PI)
    }

    /// The unit world direction of `(u, v)`, and `sin theta` there.
    #[inline]
    pub fn direction_of(&self, uv: Vec2) -> (Vec3A, f32) {
        let (sin_theta, cos_theta) = (PI * uv.y).sin_cos();
        let (sin_phi, cos_phi) = (TAU * uv.x).sin_cos();
        let local = Vec3A::new(sin_phi * sin_theta, cos_theta, -cos_phi * sin_theta);
        ((self.to_world * local).normalize(), sin_theta)
    }

    /// The radiance arriving along the reverse of `dir`: what a ray travelling along
    /// `dir` sees when it leaves the scene.
    #[inline]
    pub fn radiance(&self, dir: Vec3A) -> Color {
        self.radiance_at(self.uv_of(dir))
    }

    /// The bilinear radiance at `(u, v)`.
    #[inline]
    pub fn radiance_at(&self, uv: Vec2) -> Color {
        let (w, h) = (self.width as usize, self.height as usize);
        // Texel centres at u = (x + 1/2) / W, wrapping; rows at v = y / (H - 1).
        let mut x = uv.x * w as f32 - 0.5;
        if x < 0.0 {
            x += w as f32;
        }
        let x0 = (x as usize).min(w - 1);
        let fx = (x - x0 as f32).clamp(0.0, 1.0);
        let x1 = (x0 + 1) % w;
        let (y0, y1, fy) = if h == 1 {
            (0, 0, 0.0)
        } else {
            let y = uv.y.clamp(0.0, 1.0) * (h - 1) as f32;
            let y0 = (y as usize).min(h - 2);
            (y0, y0 + 1, (y - y0 as f32).clamp(0.0, 1.0))
        };
        let t = |x: usize, y: usize| self.texels[y * w + x];
        let top = t(x0, y0) * (1.0 - fx) + t(x1, y0) * fx;
        let bottom = t(x0, y1) * (1.0 - fx) + t(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }

    /// The cell coordinates of `(u, v)` in the sampling distribution: `u` shifted by half
    /// a texel so that cells lie on the bilinear patches.
    #[inline]
    fn cell_uv(&self, uv: Vec2) -> Vec2 {
        let mut u = uv.x - 0.5 / self.width as f32;
        if u < 0.0 {
            u += 1.0;
        }
        Vec2::new(u.clamp(0.0, 1.0), uv.y)
    }

    /// A direction towards the map for `u` in [0, 1)^2 (unit, pointing away from the
    /// scene), its radiance and its solid-angle density; `None` where the density is zero.
    #[inline]
    pub fn sample(&self, u: Vec2) -> Option<(Vec3A, Color, f32)> {
        let (cell, pdf_uv) = self.distribution.sample(u);
        let mut uv = Vec2::new(cell.x + 0.5 / self.width as f32, cell.y);
        if uv.x >= 1.0 {
            uv.x -= 1.0;
        }
        let (dir, sin_theta) = self.direction_of(uv);
        if pdf_uv <= 0.0 || sin_theta <= 0.0 {
            return None;
        }
        let pdf = pdf_uv / (2.0 * PI * PI * sin_theta);
        Some((dir, self.radiance_at(uv), pdf))
    }

    /// The solid-angle density with which [`Self::sample`] picks the direction `dir`.
    #[inline]
    pub fn pdf(&self, dir: Vec3A) -> f32 {
        let d = (self.to_local * dir).normalize_or(Vec3A::Y);
        let sin_theta = (d.x * d.x + d.z * d.z).sqrt();
        if sin_theta <= 0.0 {
            return 0.0;
        }
        let uv = self.uv_of(dir);
        self.distribution.pdf(self.cell_uv(uv)) / (2.0 * PI * PI * sin_theta)
    }
}
