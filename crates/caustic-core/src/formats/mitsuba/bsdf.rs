//! Mitsuba 3 BSDFs as caustic's materials: the one place the mapping lives (docs/import.md,
//! "Mitsuba 3 scene files", has it as a table). caustic's scattering models are Lambert,
//! Phong-lobe glossy reflection, a Fresnel dielectric (smooth or Phong-glossy) and a
//! Phong plastic; each Mitsuba BSDF becomes the nearest of them, with a warning naming the
//! element wherever the result differs from what Mitsuba would render. A microfacet model
//! added to caustic later replaces the `rough*` arms here.

use std::sync::Arc;

use super::props::{Ctx, Plugin, Value};
use super::textures::{self, Tex};
use super::xml::Node;
use crate::material::Bsdf;
use crate::texture::{AlphaMask, MaterialTextures, Texture};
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

/// Reflectance at normal incidence of Mitsuba 3's named conductors, as Mitsuba 3.9.1's
/// `scalar_rgb` variant evaluates `<bsdf type="conductor"><string name="material"
/// value="..."/></bsdf>` for a ray along the normal (its spectral eta and k data turned
/// into RGB by Mitsuba; `bench/peers/mitsuba/conductor_f0.py` prints this table).
#[allow(clippy::approx_constant)]
pub const CONDUCTOR_F0: [(&str, [f32; 3]); 37] = [
    ("none", [1.0, 1.0, 1.0]),
    ("a-C", [0.2794, 0.1940, 0.1691]),
    ("Ag", [0.9748, 0.9575, 0.9063]),
    ("Al", [0.9280, 0.9178, 0.9189]),
    ("AlAs", [0.3200, 0.2783, 0.1430]),
    ("Au", [0.9667, 0.8020, 0.3241]),
    ("Be", [0.5975, 0.5206, 0.5062]),
    ("Cr", [0.6876, 0.6491, 0.6870]),
    ("CsI", [0.1325, 0.0675, 0.0619]),
    ("Cu", [0.9520, 0.6198, 0.5106]),
    ("Cu2O", [0.3147, 0.2455, 0.2379]),
    ("CuO", [0.2907, 0.1982, 0.1834]),
    ("d-C", [0.2123, 0.1579, 0.1449]),
    ("Hg", [0.8140, 0.7702, 0.7631]),
    ("HgTe", [0.4699, 0.3665, 0.3507]),
    ("Ir", [0.7426, 0.6802, 0.6308]),
    ("K", [0.9539, 0.9363, 0.9201]),
    ("Li", [0.9248, 0.8844, 0.7933]),
    ("MgO", [0.1244, 0.0603, 0.0526]),
    ("Mo", [0.6182, 0.5618, 0.5409]),
    ("Na_palik", [0.9785, 0.9597, 0.9315]),
    ("Nb", [0.5640, 0.4895, 0.4731]),
    ("Ni_palik", [0.7001, 0.5942, 0.4936]),
    ("Rh", [0.8243, 0.7544, 0.7216]),
    ("Se", [0.3793, 0.2507, 0.2413]),
    ("SiC", [0.2711, 0.1873, 0.1808]),
    ("SnTe", [0.4070, 0.1084, 0.0152]),
    ("Ta", [0.4565, 0.3419, 0.3799]),
    ("Te", [0.6350, 0.5781, 0.5617]),
    ("ThF4", [0.0861, 0.0328, 0.0264]),
    ("TiC", [0.5482, 0.4397, 0.4116]),
    ("TiN", [0.6409, 0.4523, 0.1976]),
    ("TiO2", [0.3039, 0.2246, 0.2380]),
    ("VC", [0.5297, 0.4179, 0.3798]),
    ("V_palik", [0.5727, 0.5107, 0.5365]),
    ("VN", [0.5251, 0.3926, 0.3106]),
    ("W", [0.5746, 0.4778, 0.4331]),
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
                _ => {
                    let alpha = alpha(&p)?;
                    p.warn(format!(
                        "approximated by caustic's glossy glass: Phong exponent {:.1} from alpha \
                         {alpha} (n = (2 / alpha^2 - 2) / 4)",
                        phong_exponent(alpha)
                    ));
                    Bsdf::Transmissive {
                        ior,
                        exponent: Some(phong_exponent(alpha)),
                        absorption: Color::ZERO,
                    }
                }
            }
        }
        "conductor" | "roughconductor" => {
            let f0 = conductor_f0(ctx, &p)?;
            let (scale, tex) = reflectance(ctx, &p, "specular_reflectance", Color::ONE)?;
            textures.base_color = tex;
            let tint = clamp_unit(&p, f0 * scale);
            let exponent = if p.ty == "roughconductor" {
                let alpha = alpha(&p)?;
                p.warn(format!(
                    "approximated by caustic's glossy reflector: Phong exponent {:.1} from alpha \
                     {alpha}, tint = the Fresnel reflectance at normal incidence (darker at \
                     oblique angles than Mitsuba's microfacet model)",
                    phong_exponent(alpha)
                ));
                Some(phong_exponent(alpha))
            } else {
                if f0 != Color::ONE {
                    p.warn(
                        "mapped to a mirror tinted by its Fresnel reflectance at normal \
                         incidence (the rise towards grazing angles is not modelled)",
                    );
                }
                None
            };
            Bsdf::Reflective { tint, exponent }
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
        "bumpmap" | "normalmap" => {
            let surface = nested(ctx, &p, in_twosided)?;
            p.warn("caustic has no bump or normal maps: the nested BSDF is used unperturbed");
            // The map itself is knowingly not read.
            let _ = p.objects("texture");
            let _ = p.color("normalmap");
            let _ = p.float("scale");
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

/// `alpha`, or the mean of `alpha_u` and `alpha_v` (anisotropy warned).
fn alpha(p: &Plugin) -> Result<f32> {
    let _ = p.string("distribution")?;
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

/// The Fresnel reflectance at normal incidence of a conductor: from `eta` and `k`,
/// ((eta - 1)^2 + k^2) / ((eta + 1)^2 + k^2) per channel, or from a named `material`.
fn conductor_f0(ctx: &Ctx, p: &Plugin) -> Result<Color> {
    let eta = reflectance_const(ctx, p, "eta", Color::ZERO)?;
    let k = reflectance_const(ctx, p, "k", Color::ONE)?;
    let material = p.string("material")?;
    if p.has("eta") || p.has("k") {
        let f = |e: f32, k: f32| ((e - 1.0).powi(2) + k * k) / ((e + 1.0).powi(2) + k * k);
        return Ok(Color::new(
            f(eta.r(), k.r()),
            f(eta.g(), k.g()),
            f(eta.b(), k.b()),
        ));
    }
    let name = material.unwrap_or("none");
    match CONDUCTOR_F0.iter().find(|(n, _)| *n == name) {
        Some((_, c)) => Ok(Color::new(c[0], c[1], c[2])),
        None => {
            p.warn(format!(
                "unknown conductor material \"{name}\"; a perfect mirror (\"none\") used"
            ));
            Ok(Color::ONE)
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
