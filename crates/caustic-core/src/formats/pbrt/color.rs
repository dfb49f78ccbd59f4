//! pbrt-v4's spectral values in caustic's linear RGB (sRGB primaries): blackbody emitters
//! and the named spectra scenes use most (glass indices, metals).

use crate::Color;

/// The CIE 1931 colour matching functions by the multi-lobe fit of Wyman, Sloan and
/// Shirley ("Simple Analytic Approximations to the CIE XYZ Color Matching Functions",
/// JCGT 2(2), 2013, eq. 2-4), wavelength in nm.
fn cie_xyz(lambda: f64) -> [f64; 3] {
    let g = |mu: f64, s1: f64, s2: f64| {
        let t = (lambda - mu) / if lambda < mu { s1 } else { s2 };
        (-0.5 * t * t).exp()
    };
    [
        1.056 * g(599.8, 37.9, 31.0) + 0.362 * g(442.0, 16.0, 26.7) - 0.065 * g(501.1, 20.4, 26.2),
        0.821 * g(568.8, 46.9, 40.5) + 0.286 * g(530.9, 16.3, 31.1),
        1.217 * g(437.0, 11.8, 36.0) + 0.681 * g(459.0, 26.0, 13.8),
    ]
}

/// Planck's law up to a constant factor: spectral radiance of a blackbody at `t` kelvin.
fn planck(lambda_nm: f64, t: f64) -> f64 {
    const C2: f64 = 1.438_776_9e-2; // hc / k in m K
    let l = lambda_nm * 1e-9;
    1.0 / (l.powi(5) * ((C2 / (l * t)).exp_m1()))
}

/// The CIE XYZ of a blackbody at `t` kelvin, scaled to luminance Y = 1.
pub fn blackbody_xyz(t: f32) -> [f64; 3] {
    let mut xyz = [0.0f64; 3];
    let mut lambda = 360.0;
    while lambda <= 830.0 {
        let b = planck(lambda, t as f64);
        let m = cie_xyz(lambda);
        for c in 0..3 {
            xyz[c] += b * m[c];
        }
        lambda += 1.0;
    }
    let y = xyz[1];
    if y > 0.0 && y.is_finite() {
        xyz.map(|v| v / y)
    } else {
        [0.0; 3]
    }
}

/// The linear sRGB (D65) colour of luminance 1 of a blackbody at `t` kelvin: pbrt-v4's
/// `"blackbody L" T`, which it normalises to a luminance of 1 nit for lights. Negative
/// components (outside the sRGB gamut) are clamped to 0.
pub fn blackbody_rgb(t: f32) -> Color {
    let [x, y, z] = blackbody_xyz(t);
    // XYZ to linear sRGB (IEC 61966-2-1).
    let r = 3.240_454_2 * x - 1.537_138_5 * y - 0.498_531_4 * z;
    let g = -0.969_266_0 * x + 1.876_010_8 * y + 0.041_556_0 * z;
    let b = 0.055_643_4 * x - 0.204_025_9 * y + 1.057_225_2 * z;
    Color::new(r.max(0.0) as f32, g.max(0.0) as f32, b.max(0.0) as f32)
}

/// Refractive indices at the sodium d line (587.6 nm) of the glasses pbrt-v4 names
/// (Schott catalogue values), for `"spectrum eta" "glass-..."`.
pub const NAMED_GLASS: [(&str, f32); 10] = [
    ("glass-BK7", 1.5168),
    ("glass-BAF10", 1.6700),
    ("glass-FK51A", 1.4866),
    ("glass-LASF9", 1.8503),
    ("glass-F5", 1.6034),
    ("glass-F10", 1.6200),
    ("glass-F11", 1.6209),
    ("glass-SF5", 1.6727),
    ("glass-SF10", 1.7283),
    ("glass-SF11", 1.7847),
];

/// The index of refraction of a named glass.
pub fn named_glass(name: &str) -> Option<f32> {
    NAMED_GLASS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
}

/// The metal of a pbrt-v4 named conductor spectrum (`metal-Cu-eta`, `metal-Au-k`, ...) and
/// its complex index (eta, k) in RGB from Mitsuba's table of the same measured data
/// ([`crate::formats::mitsuba::bsdf::CONDUCTOR_IOR`]); `None` for metals not in it.
pub fn named_metal(name: &str) -> Option<(&str, Color, Color)> {
    let metal = name
        .strip_prefix("metal-")?
        .strip_suffix("-eta")
        .or_else(|| name.strip_prefix("metal-")?.strip_suffix("-k"))?;
    crate::formats::mitsuba::bsdf::CONDUCTOR_IOR
        .iter()
        .find(|(n, _, _)| *n == metal)
        .map(|(_, eta, k)| (metal, Color::from(*eta), Color::from(*k)))
}

/// A named spectrum used as a colour: the glasses' indices as grey (for `eta`); `None` for
/// the others (metals are read by the conductor mapping itself).
pub fn named_spectrum(name: &str) -> Option<Color> {
    named_glass(name).map(Color::splat)
}
