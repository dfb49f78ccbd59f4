//! Conductors: the Fresnel reflectance of a metal (complex index eta + i k per RGB channel)
//! on a smooth mirror or on a GGX microfacet surface (Cook and Torrance 1982 with the
//! microfacet model of Walter et al. 2007: f = F(wo.m) D(m) G2(wo, wi) / (4 |cos_o cos_i|),
//! m the half vector), sampled through the normals visible from `wo`
//! ([`Ggx::sample_visible`]). Reciprocal: light paths scatter by the same f.

use super::BsdfSample;
use super::dielectric::reflect;
use super::microfacet::Ggx;
use crate::Color;
use crate::geometry::Frame;
use glam::{Vec2, Vec3A};

/// Below this roughness a conductor is a smooth (delta) mirror: GGX's lobe is then narrower
/// than f32 directions resolve (pbrt-v4's `TrowbridgeReitzDistribution::EffectivelySmooth`
/// uses the same threshold).
pub const SMOOTH_ALPHA: f32 = 1e-3;

/// A named metal's complex index of refraction, eta + i k, per RGB channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConductorPreset {
    /// Its name in scene files (Mitsuba 3's `material` name in brackets in the docs).
    pub name: &'static str,
    /// Mitsuba 3's name for it.
    pub mitsuba: &'static str,
    /// Real part of the index, per channel.
    pub eta: [f32; 3],
    /// Extinction coefficient, per channel.
    pub k: [f32; 3],
}

/// The named metals. Values: Mitsuba 3.9's measured spectral tables
/// (`resources/data/ior/*.eta.spd`, `*.k.spd`) as its RGB variants reduce them to RGB
/// (read from `mi.traverse` of a `conductor` with `material` set, variant `scalar_rgb`),
/// so that a scene imported from Mitsuba names the same metal.
pub const CONDUCTOR_PRESETS: [ConductorPreset; 5] = [
    ConductorPreset {
        name: "gold",
        mitsuba: "Au",
        eta: [0.143036, 0.375307, 1.44205],
        k: [3.983, 2.38556, 1.60336],
    },
    ConductorPreset {
        name: "silver",
        mitsuba: "Ag",
        eta: [0.155276, 0.116728, 0.138388],
        k: [4.82835, 3.12222, 2.1469],
    },
    ConductorPreset {
        name: "copper",
        mitsuba: "Cu",
        eta: [0.201005, 0.92375, 1.10222],
        k: [3.91326, 2.45305, 2.14209],
    },
    ConductorPreset {
        name: "aluminium",
        mitsuba: "Al",
        eta: [1.6575, 0.880405, 0.521244],
        k: [9.22381, 6.2695, 4.837],
    },
    ConductorPreset {
        name: "chromium",
        mitsuba: "Cr",
        eta: [4.36967, 2.91651, 1.6549],
        k: [5.20655, 4.23131, 3.7547],
    },
];

/// The preset named `name` (caustic's or Mitsuba's name).
pub fn preset(name: &str) -> Option<&'static ConductorPreset> {
    CONDUCTOR_PRESETS
        .iter()
        .find(|p| p.name == name || p.mitsuba == name)
}

/// Fresnel reflectance of unpolarised light meeting a conductor of complex index
/// `eta + i k` (relative to the outside) at cosine `cos_i`: the Fresnel equations with a
/// complex index (Born and Wolf; pbrt-v4's `FrComplex`). k = 0 gives the dielectric's.
#[inline]
pub fn fresnel_complex(cos_i: f32, eta: f32, k: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let sin2_i = 1.0 - cos_i * cos_i;
    let n = Complex(eta, k);
    // sin^2 t = sin^2 i / n^2, cos t = sqrt(1 - sin^2 t), both complex.
    let sin2_t = Complex(sin2_i, 0.0).div(n.mul(n));
    let cos_t = Complex(1.0 - sin2_t.0, -sin2_t.1).sqrt();
    let ci = Complex(cos_i, 0.0);
    let n_ci = n.mul(ci);
    let n_ct = n.mul(cos_t);
    let r_parallel = n_ci.sub(cos_t).div(n_ci.add(cos_t));
    let r_perpendicular = ci.sub(n_ct).div(ci.add(n_ct));
    0.5 * (r_parallel.norm() + r_perpendicular.norm())
}

/// [`fresnel_complex`] per channel.
#[inline]
pub fn fresnel_conductor(cos_i: f32, eta: Color, k: Color) -> Color {
    Color::new(
        fresnel_complex(cos_i, eta.r(), k.r()),
        fresnel_complex(cos_i, eta.g(), k.g()),
        fresnel_complex(cos_i, eta.b(), k.b()),
    )
}

/// Just the complex arithmetic the Fresnel equations need.
#[derive(Clone, Copy)]
struct Complex(f32, f32);

impl Complex {
    fn add(self, o: Complex) -> Complex {
        Complex(self.0 + o.0, self.1 + o.1)
    }
    fn sub(self, o: Complex) -> Complex {
        Complex(self.0 - o.0, self.1 - o.1)
    }
    fn mul(self, o: Complex) -> Complex {
        Complex(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
    fn div(self, o: Complex) -> Complex {
        let d = o.0 * o.0 + o.1 * o.1;
        Complex(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
    /// |z|^2.
    fn norm(self) -> f32 {
        self.0 * self.0 + self.1 * self.1
    }
    /// The principal square root (non-negative real part).
    fn sqrt(self) -> Complex {
        let r = self.norm().sqrt();
        if r == 0.0 {
            return Complex(0.0, 0.0);
        }
        let re = (0.5 * (r + self.0)).max(0.0).sqrt();
        let im = (0.5 * (r - self.0)).max(0.0).sqrt();
        Complex(re, if self.1 < 0.0 { -im } else { im })
    }
}

/// The parameters of a conductor surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conductor {
    /// GGX roughness; below [`SMOOTH_ALPHA`] a delta mirror.
    pub alpha: f32,
    /// Real part of the complex index, per channel.
    pub eta: Color,
    /// Extinction coefficient, per channel.
    pub k: Color,
    /// A factor on the reflectance (Mitsuba's `specular_reflectance`), in [0, 1].
    pub tint: Color,
}

impl Conductor {
    /// True when the surface is a smooth mirror.
    #[inline]
    pub fn is_smooth(&self) -> bool {
        self.alpha < SMOOTH_ALPHA
    }

    #[inline]
    fn fresnel(&self, cos: f32) -> Color {
        self.tint * fresnel_conductor(cos, self.eta, self.k)
    }

    /// f(wo, wi) about the shading normal `n` on the side of `wo` (zero for the smooth
    /// mirror, and where either direction is below the surface).
    #[inline]
    pub fn eval(&self, wo: Vec3A, wi: Vec3A, n: Vec3A) -> Color {
        if self.is_smooth() {
            return Color::ZERO;
        }
        let frame = Frame::from_normal(n);
        let (o, i) = (frame.to_local(wo), frame.to_local(wi));
        if o.z <= 0.0 || i.z <= 0.0 {
            return Color::ZERO;
        }
        let Some(m) = (o + i).try_normalize() else {
            return Color::ZERO;
        };
        let ggx = Ggx::isotropic(self.alpha);
        let value = ggx.d(m) * ggx.g2(o, i) / (4.0 * o.z * i.z);
        self.fresnel(o.dot(m)) * value
    }

    /// Solid-angle pdf of [`Conductor::sample`] producing `wi`: D_wo(m) / (4 wo.m).
    #[inline]
    pub fn pdf(&self, wo: Vec3A, wi: Vec3A, n: Vec3A) -> f32 {
        if self.is_smooth() {
            return 0.0;
        }
        let frame = Frame::from_normal(n);
        let (o, i) = (frame.to_local(wo), frame.to_local(wi));
        if o.z <= 0.0 || i.z <= 0.0 {
            return 0.0;
        }
        let Some(m) = (o + i).try_normalize() else {
            return 0.0;
        };
        let o_m = o.dot(m);
        if o_m <= 0.0 {
            return 0.0;
        }
        Ggx::isotropic(self.alpha).pdf_visible(o, m) / (4.0 * o_m)
    }

    /// Draws `wi` for `wo` (shading normal `n` on its side): the mirror direction with the
    /// Fresnel weight when smooth, else a visible normal's reflection, weighted by
    /// f cos / pdf = F G2 / G1(wo).
    #[inline]
    pub fn sample(&self, wo: Vec3A, n: Vec3A, u: Vec2) -> Option<BsdfSample> {
        let cos_o = wo.dot(n);
        if cos_o <= 0.0 {
            return None;
        }
        if self.is_smooth() {
            return Some(BsdfSample {
                wi: reflect(wo, n),
                weight: self.fresnel(cos_o),
                pdf: 1.0,
                delta: true,
                eta: 1.0,
            });
        }
        let frame = Frame::from_normal(n);
        let o = frame.to_local(wo);
        let ggx = Ggx::isotropic(self.alpha);
        let m = ggx.sample_visible(o, u);
        let o_m = o.dot(m);
        let i = reflect(o, m);
        if i.z <= 0.0 || o_m <= 0.0 {
            return None;
        }
        let pdf = ggx.pdf_visible(o, m) / (4.0 * o_m);
        if pdf <= 0.0 || !pdf.is_finite() {
            return None;
        }
        let weight = self.fresnel(o_m) * (ggx.g2(o, i) / ggx.g1(o));
        Some(BsdfSample {
            wi: frame.to_world(i),
            weight,
            pdf,
            delta: false,
            eta: 1.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_extinction_is_the_dielectric_fresnel() {
        for cos in [1.0f32, 0.7, 0.3, 0.05] {
            let a = fresnel_complex(cos, 1.5, 0.0);
            let b = super::super::dielectric::fresnel_dielectric(cos, 1.5);
            assert!((a - b).abs() < 1e-5, "cos {cos}: {a} vs {b}");
        }
    }

    #[test]
    fn normal_incidence_matches_the_closed_form() {
        // ((n-1)^2 + k^2) / ((n+1)^2 + k^2).
        let (n, k) = (0.143f32, 3.983f32);
        let closed = ((n - 1.0).powi(2) + k * k) / ((n + 1.0).powi(2) + k * k);
        assert!((fresnel_complex(1.0, n, k) - closed).abs() < 1e-5);
        // Every metal reflects everything at grazing incidence.
        assert!((fresnel_complex(0.0, n, k) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn presets_are_found_by_either_name() {
        assert_eq!(preset("gold"), preset("Au"));
        assert!(preset("gold").is_some() && preset("unobtainium").is_none());
    }
}
