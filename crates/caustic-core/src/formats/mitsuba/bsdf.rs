//! Mitsuba 3 BSDFs as caustic's materials: the one place the mapping lives (docs/import.md,
//! "Mitsuba 3 scene files", has it as a table). caustic's scattering models are Lambert,
//! Phong-lobe glossy reflection, a Fresnel dielectric (smooth or Phong-glossy), a Phong
//! plastic, GGX conductors (smooth or rough, complex Fresnel) and the GGX rough dielectric;
//! each Mitsuba BSDF becomes the nearest of them, with a warning naming the element
//! wherever the result differs from what Mitsuba would render.

use std::sync::Arc;

use super::props::{Ctx, Plugin, Value};
use super::textures::{self, Tex};
use super::xml::Node;
use crate::material::conductor::SMOOTH_ALPHA;
use crate::material::{Bsdf, Conductor};
use crate::texture::{AlphaMask, BumpMap, MaterialTextures, NormalMap, ShadingMap, Texture};
use crate::{Color, Result};

/// A mapped BSDF: the scattering model and its textures.
#[derive(Debug, Clone)]
pub struct Surface {
    /// How it scatters.
    pub bsdf: Bsdf,
    /// Base-colour texture and alpha mask, when the BSDF has them.
    pub textures: MaterialTextures,
}

/// The largest Phong exponent a roughness maps to (the smooth end).
pub const MAX_EXPONENT: f32 = 10000.0;

/// Mitsuba's default roughness (`alpha`) of the rough BSDFs.
pub const DEFAULT_ALPHA: f32 = 0.1;

/// The exponent of caustic's Phong lobe for a Beckmann/GGX roughness alpha. Walter et al.
/// ("Microfacet Models for Refraction through Rough Surfaces", EGSR 2007, sec. 5.2) relate
/// alpha to a Blinn-Phong exponent about the half vector, n_h = 2 / alpha^2 - 2; caustic's
/// lobe is cos^n about the mirror direction, whose angle from the reflected ray is about
/// twice the half vector's from the normal (cos^n_h(t) ~ exp(-n_h t^2 / 2) with t about
/// half the mirror angle), so n = n_h / 4. Clamped to [0, [`MAX_EXPONENT`]]. (The glTF
/// importer uses n_h itself.)
pub fn phong_exponent(alpha: f32) -> f32 {
    if alpha <= 0.0 {
        return MAX_EXPONENT;
    }
    ((2.0 / (alpha * alpha) - 2.0) / 4.0).clamp(0.0, MAX_EXPONENT)
}

/// Mitsuba 3's named indices of refraction (docs, `dielectric`, "Table of IOR values").
pub const NAMED_IORS: [(&str, f32); 23] = [
    ("vacuum", 1.0),
    ("helium", 1.00004),
    ("hydrogen", 1.00013),
    ("air", 1.00028),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// The complex index of refraction (eta, k per RGB channel) of Mitsuba 3's named
/// conductors, as Mitsuba 3.9.1's `scalar_rgb` variant holds it (its spectral tables turned
/// into RGB by Mitsuba; `bench/peers/mitsuba/conductor_ior.py` prints this table). "none" is
/// Mitsuba's perfect mirror, 0 + 1i. AlSb is left out: its red channel comes out NaN.
#[allow(clippy::approx_constant)]
pub const CONDUCTOR_IOR: [(&str, [f32; 3], [f32; 3]); 33] = [
    ("none", [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    (
        "a-C",
        [2.94405, 2.22714, 1.96816],
        [0.887465, 0.799299, 0.81529],
    ),
    (
        "Ag",
        [0.155276, 0.116728, 0.138388],
        [4.82835, 3.12222, 2.1469],
    ),
    ("Al", [1.6575, 0.880405, 0.521244], [9.22381, 6.2695, 4.837]),
    (
        "Au",
        [0.143036, 0.375307, 1.44205],
        [3.983, 2.38556, 1.60336],
    ),
    (
        "Be",
        [4.18501, 3.18503, 2.78406],
        [3.83547, 3.01012, 2.86899],
    ),
    ("Cr", [4.36967, 2.91651, 1.6549], [5.20655, 4.23131, 3.7547]),
    ("CsI", [2.1449, 1.70232, 1.66243], [0.0, 0.0, 0.0]),
    (
        "Cu",
        [0.201005, 0.92375, 1.10222],
        [3.91326, 2.45305, 2.14209],
    ),
    (
        "Cu2O",
        [3.55177, 2.94987, 2.75188],
        [0.114207, 0.193897, 0.606134],
    ),
    (
        "CuO",
        [3.24754, 2.44781, 2.21022],
        [0.52109, 0.570031, 0.722179],
    ),
    ("d-C", [2.70872, 2.31883, 2.2289], [0.0, 0.0, 0.0]),
    (
        "Hg",
        [2.39894, 1.44003, 0.90957],
        [6.32759, 4.37192, 3.42176],
    ),
    (
        "HgTe",
        [4.77904, 3.2312, 2.6599],
        [1.63161, 1.58081, 1.72929],
    ),
    (
        "Ir",
        [3.0863, 2.08219, 1.61791],
        [5.59215, 4.06709, 3.26731],
    ),
    (
        "K",
        [0.0640432, 0.0464098, 0.0381849],
        [2.1042, 1.34894, 0.913126],
    ),
    (
        "Li",
        [0.265791, 0.195618, 0.220949],
        [3.54015, 2.31112, 1.66861],
    ),
    (
        "Mo",
        [4.48397, 3.52513, 2.77631],
        [4.11144, 3.42083, 3.15061],
    ),
    (
        "Na_palik",
        [0.0602694, 0.0561409, 0.0619884],
        [3.17927, 2.11249, 1.57904],
    ),
    (
        "Nb",
        [3.42007, 2.79009, 2.39563],
        [3.44139, 2.73767, 2.57975],
    ),
    (
        "Ni_palik",
        [2.3673, 1.66337, 1.46708],
        [4.49881, 3.05015, 2.34544],
    ),
    (
        "Rh",
        [2.58579, 1.86022, 1.55426],
        [6.78226, 4.70299, 3.97607],
    ),
    (
        "Se",
        [4.05831, 2.84294, 2.82085],
        [0.75405, 0.638444, 0.521808],
    ),
    ("SnTe", [4.52425, 1.98164, 1.28159], [0.0, 0.0, 0.0]),
    (
        "Ta",
        [2.06272, 2.39294, 2.62793],
        [2.40836, 1.74149, 1.94703],
    ),
    (
        "Te",
        [7.39023, 4.4821, 2.63711],
        [3.25602, 3.52706, 3.29205],
    ),
    ("ThF4", [1.83071, 1.44223, 1.38765], [0.0, 0.0, 0.0]),
    (
        "TiC",
        [3.70053, 2.83742, 2.58229],
        [3.26564, 2.35159, 2.17279],
    ),
    (
        "TiN",
        [1.64845, 1.15052, 1.37982],
        [3.36833, 1.9435, 1.10207],
    ),
    (
        "VC",
        [3.65757, 2.75274, 2.53267],
        [3.0683, 2.19869, 1.96319],
    ),
    (
        "V_palik",
        [4.27758, 3.51295, 2.76107],
        [3.4913, 2.88945, 3.11152],
    ),
    (
        "VN",
        [2.8656, 2.11919, 1.94009],
        [3.03224, 2.05612, 1.61631],
    ),
    (
        "W",
        [4.37082, 3.30025, 2.99841],
        [3.50064, 2.60487, 2.27323],
    ),
];

/// The BSDFs that reflect from one side only in Mitsuba (black from behind) unless wrapped
/// in `twosided`; caustic's reflect from both.
const ONE_SIDED: [&str; 6] = [
    "diffuse",
    "conductor",
    "roughconductor",
    "plastic",
    "roughplastic",
    "principled",
];

/// Maps the `<bsdf>` element `node`. `in_twosided` is true inside a `twosided` wrapper.
pub fn map_bsdf(ctx: &Ctx, node: &Node, in_twosided: bool) -> Result<Surface> {
    let p = Plugin::new(ctx, node)?;
    let mut textures = MaterialTextures::default();
    let bsdf = match p.ty {
        "diffuse" => {
            let (albedo, tex) = reflectance(ctx, &p, "reflectance", Color::splat(0.5))?;
            textures.base_color = tex;
            Bsdf::Diffuse { albedo }
        }
        "dielectric" | "thindielectric" | "roughdielectric" => {
            let ior = relative_ior(&p, 1.5046)?;
            match p.ty {
                "dielectric" => smooth_glass(ior),
                "thindielectric" => {
                    p.warn(
                        "caustic has no thin dielectric: mapped to straight transmission (index \
                         1), so the sheet's reflection is lost",
                    );
                    smooth_glass(1.0)
                }
                _ => match ggx_alpha(&p)? {
                    // As smooth as f32 directions resolve: the smooth dielectric.
                    a if a < SMOOTH_ALPHA => smooth_glass(ior),
                    alpha => Bsdf::RoughDielectric { ior, alpha },
                },
            }
        }
        "conductor" | "roughconductor" => {
            let (eta, k) = conductor_ior(ctx, &p)?;
            let (tint, tex) = reflectance(ctx, &p, "specular_reflectance", Color::ONE)?;
            textures.base_color = tex;
            let alpha = if p.ty == "roughconductor" {
                ggx_alpha(&p)?
            } else {
                0.0
            };
            Bsdf::Conductor(Conductor {
                alpha,
                eta,
                k,
                tint,
            })
        }
        "plastic" | "roughplastic" => {
            let (kd, tex) = reflectance(ctx, &p, "diffuse_reflectance", Color::splat(0.5))?;
            textures.base_color = tex;
            let ks = reflectance_const(ctx, &p, "specular_reflectance", Color::ONE)?;
            let eta = relative_ior(&p, 1.49)?;
            p.bool_or("nonlinear", false)?;
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            let exponent = if p.ty == "roughplastic" {
                phong_exponent(alpha(&p)?)
            } else {
                MAX_EXPONENT
            };
            let (mut kd, mut ks) = (kd * (1.0 - f0), ks * f0);
            let sum = (kd + ks).max_element();
            if sum > 1.0 {
                kd *= 1.0 / sum;
                ks *= 1.0 / sum;
            }
            p.warn(format!(
                "approximated by caustic's Phong plastic: kd = diffuse_reflectance x (1 - F0), \
                 ks = F0 = {f0:.4} (eta {eta:.4}), exponent {exponent:.1}"
            ));
            Bsdf::Plastic { kd, ks, exponent }
        }
        "twosided" => {
            let inner = p.objects("bsdf")?;
            if inner.len() > 1 {
                p.warn(
                    "a different BSDF for the back side is not supported; the first is used \
                     on both sides",
                );
            }
            let surface = match inner.first() {
                Some(b) => map_bsdf(ctx, b, true)?,
                None => {
                    p.warn("no nested BSDF; grey diffuse (0.5) used");
                    default_surface()
                }
            };
            p.finish();
            return Ok(surface);
        }
        "mask" => {
            let mut surface = nested(ctx, &p, in_twosided)?;
            let (factor, texture) = match p.color("opacity")? {
                None => (0.5, None),
                Some(Value::Const(c)) => (c.max_element(), None),
                Some(Value::Texture(t)) => match textures::map(ctx, t)? {
                    Tex::Image(t) => (1.0, Some(t)),
                    Tex::Mean(c) => (c.max_element(), None),
                },
            };
            p.warn(
                "the opacity becomes a cut-out: where it is below 0.5 the surface is not there, \
                 elsewhere it is opaque",
            );
            surface.textures.alpha = Some(AlphaMask {
                texture,
                channel: 0,
                factor,
                cutoff: 0.5,
            });
            p.finish();
            return Ok(surface);
        }
        "normalmap" => {
            // Mitsuba 3's `normalmap`: the texture's RGB, 2 c - 1, in the shading frame
            // (s along dp/du, t = n x s); its docs ask for a raw (linear) bitmap, and as in
            // Mitsuba only `raw` decides the decoding.
            let mut surface = nested(ctx, &p, in_twosided)?;
            let map = match p.color("normalmap")? {
                Some(Value::Texture(t)) => match textures::map(ctx, t)? {
                    Tex::Image(t) => Some(t),
                    Tex::Mean(_) => None,
                },
                _ => None,
            };
            match map {
                Some(texture) => {
                    if texture.srgb {
                        p.warn(
                            "the normal map's bitmap is not raw: it is sRGB-decoded, as Mitsuba                              does (its docs ask for <boolean name=\"raw\" value=\"true\"/>)",
                        );
                    }
                    surface.textures.shading = Some(ShadingMap::Normal(NormalMap {
                        texture,
                        scale: 1.0,
                    }));
                }
                None => p.warn("no bitmap `normalmap` texture: the nested BSDF is unperturbed"),
            }
            p.finish();
            return Ok(surface);
        }
        "bumpmap" => {
            // Mitsuba 3's `bumpmap`: the height texture's gradient times `scale` along the
            // shading normal added to dp/du and dp/dv, as pbrt-v4's BumpMap.
            let mut surface = nested(ctx, &p, in_twosided)?;
            let scale = p.float_or("scale", 1.0)?;
            let map = match p.objects("texture")?.first() {
                Some(t) => match textures::map(ctx, t)? {
                    Tex::Image(t) => Some(t),
                    Tex::Mean(_) => None,
                },
                None => None,
            };
            match map {
                Some(texture) if scale.is_finite() => {
                    surface.textures.shading = Some(ShadingMap::Bump(BumpMap { texture, scale }));
                }
                _ => p.warn(
                    "no bitmap height texture (or a non-finite scale): the nested BSDF is \
                     unperturbed",
                ),
            }
            p.finish();
            return Ok(surface);
        }
        "null" => {
            p.warn("mapped to straight transmission (index 1); it blocks shadow rays in caustic");
            Bsdf::INVISIBLE
        }
        other => {
            p.warn(format!(
                "the BSDF type \"{other}\" has no caustic counterpart; grey diffuse (0.5) used"
            ));
            return Ok(default_surface());
        }
    };
    if !in_twosided && ONE_SIDED.contains(&p.ty) && !bsdf.is_black() {
        p.warn(
            "Mitsuba's BSDF is black seen from behind (not inside a `twosided`); caustic's \
             materials reflect on both sides",
        );
    }
    p.finish();
    Ok(Surface { bsdf, textures })
}

/// Mitsuba's BSDF of a shape that names none: diffuse, reflectance 0.5.
pub fn default_surface() -> Surface {
    Surface {
        bsdf: Bsdf::Diffuse {
            albedo: Color::splat(0.5),
        },
        textures: MaterialTextures::default(),
    }
}

fn smooth_glass(ior: f32) -> Bsdf {
    Bsdf::Transmissive {
        ior,
        exponent: None,
        absorption: Color::ZERO,
    }
}

/// The BSDF nested in a wrapper (`mask`, `bumpmap`).
fn nested(ctx: &Ctx, p: &Plugin, in_twosided: bool) -> Result<Surface> {
    match p.objects("bsdf")?.first() {
        Some(b) => map_bsdf(ctx, b, in_twosided),
        None => {
            p.warn("no nested BSDF; grey diffuse (0.5) used");
            Ok(default_surface())
        }
    }
}

/// The GGX roughness of a rough conductor or dielectric: [`alpha`], in (0, 1]. Mitsuba's
/// default distribution is Beckmann, which caustic renders as GGX of the same alpha
/// (warned); Mitsuba's masking is the separable G1(wo) G1(wi), caustic's the
/// height-correlated form (Heitz 2014), a difference of well under 1 % of the albedo at
/// alpha 0.2 (bench/microfacet.md).
fn ggx_alpha(p: &Plugin) -> Result<f32> {
    let distribution = p.string("distribution")?.unwrap_or("beckmann");
    if distribution != "ggx" {
        p.warn(format!(
            "the \"{distribution}\" microfacet distribution is rendered as GGX of the same alpha \
             (the tails of the highlight differ)"
        ));
    }
    let a = alpha(p)?;
    if a.is_nan() {
        p.warn("alpha is not a number; 0 (smooth) used");
        return Ok(0.0);
    }
    if a > 1.0 {
        p.warn(format!(
            "alpha {a} is beyond caustic's range (0, 1]; 1 used"
        ));
        return Ok(1.0);
    }
    Ok(a)
}

/// `alpha`, or the mean of `alpha_u` and `alpha_v` (anisotropy warned).
fn alpha(p: &Plugin) -> Result<f32> {
    let _ = p.bool_or("sample_visible", true)?;
    if let Some(a) = p.float("alpha")? {
        return Ok(a.abs());
    }
    match (p.float("alpha_u")?, p.float("alpha_v")?) {
        (None, None) => Ok(DEFAULT_ALPHA),
        (u, v) => {
            let (u, v) = (u.unwrap_or(DEFAULT_ALPHA), v.unwrap_or(DEFAULT_ALPHA));
            if u != v {
                p.warn(format!(
                    "anisotropic roughness (alpha_u {u}, alpha_v {v}) is taken as isotropic, \
                     their mean"
                ));
            }
            Ok(0.5 * (u.abs() + v.abs()))
        }
    }
}

/// `int_ior / ext_ior`, each a number or one of [`NAMED_IORS`].
fn relative_ior(p: &Plugin, default_int: f32) -> Result<f32> {
    let int = ior(p, "int_ior", default_int)?;
    let ext = ior(p, "ext_ior", 1.000277)?;
    Ok(int / ext)
}

fn ior(p: &Plugin, name: &str, default: f32) -> Result<f32> {
    if p.tag(name) != Some("string") {
        let v = p.float(name)?.unwrap_or(default);
        return positive(p, name, v);
    }
    let s = p.string(name)?.unwrap_or_default();
    match NAMED_IORS.iter().find(|(n, _)| n.eq_ignore_ascii_case(s)) {
        Some((_, v)) => Ok(*v),
        None => match super::props::parse_float(s) {
            Some(v) => positive(p, name, v),
            None => {
                p.warn(format!(
                    "unknown index of refraction \"{s}\" for `{name}`; {default} used"
                ));
                Ok(default)
            }
        },
    }
}

fn positive(p: &Plugin, name: &str, v: f32) -> Result<f32> {
    if v > 0.0 {
        Ok(v)
    } else {
        p.warn(format!("`{name}` {v} is not positive; 1 used"));
        Ok(1.0)
    }
}

/// The complex index (eta, k) of a conductor: from `eta` and `k` (Mitsuba's defaults, 0
/// and 1, for the one left out), or from a named `material` ("none" when neither is given).
fn conductor_ior(ctx: &Ctx, p: &Plugin) -> Result<(Color, Color)> {
    let eta = reflectance_const(ctx, p, "eta", Color::ZERO)?;
    let k = reflectance_const(ctx, p, "k", Color::ONE)?;
    let material = p.string("material")?;
    if p.has("eta") || p.has("k") {
        if !(eta.is_finite() && k.is_finite() && eta.is_non_negative() && k.is_non_negative()) {
            p.warn("`eta` and `k` must be finite and not negative; a perfect mirror used");
            return Ok((Color::ZERO, Color::ONE));
        }
        return Ok((eta, k));
    }
    let name = material.unwrap_or("none");
    match CONDUCTOR_IOR.iter().find(|(n, _, _)| *n == name) {
        Some((_, eta, k)) => Ok((Color::from(*eta), Color::from(*k))),
        None => {
            p.warn(format!(
                "unknown conductor material \"{name}\"; a perfect mirror (\"none\") used"
            ));
            Ok((Color::ZERO, Color::ONE))
        }
    }
}

/// A colour property that may be textured: (constant, texture). A texture becomes the
/// base-colour texture (constant 1) when caustic can sample it, else its mean (warned).
fn reflectance(
    ctx: &Ctx,
    p: &Plugin,
    name: &str,
    default: Color,
) -> Result<(Color, Option<Arc<Texture>>)> {
    match p.color(name)? {
        None => Ok((default, None)),
        Some(Value::Const(c)) => Ok((clamp_unit(p, c), None)),
        Some(Value::Texture(t)) => match textures::map(ctx, t)? {
            Tex::Image(t) => Ok((Color::ONE, Some(t))),
            Tex::Mean(c) => Ok((clamp_unit(p, c), None)),
        },
    }
}

/// A colour property where caustic takes a constant: a texture's mean (warned).
fn reflectance_const(ctx: &Ctx, p: &Plugin, name: &str, default: Color) -> Result<Color> {
    match p.color(name)? {
        None => Ok(default),
        Some(Value::Const(c)) => Ok(c),
        Some(Value::Texture(t)) => {
            let c = textures::mean(ctx, t)?;
            p.warn(format!(
                "the texture of `{name}` is replaced by its mean {:?}",
                c.to_array()
            ));
            Ok(c)
        }
    }
}

/// Reflectances above 1 (which Mitsuba accepts) clamped, with a warning.
fn clamp_unit(p: &Plugin, c: Color) -> Color {
    let clamped = c.max(Color::ZERO).min(Color::ONE);
    if clamped != c {
        p.warn(format!(
            "reflectance {:?} clamped to [0, 1] (caustic's materials conserve energy)",
            c.to_array()
        ));
    }
    clamped
}
