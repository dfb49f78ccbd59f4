//! pbrt-v4 materials as caustic's: the one place the mapping lives (docs/import.md,
//! "pbrt-v4 scene files", has it as a table). pbrt's `diffuse`, `dielectric` (smooth or
//! Trowbridge-Reitz) and `conductor` (complex Fresnel, smooth or Trowbridge-Reitz) are
//! caustic's Lambert, dielectric, rough dielectric and conductor models exactly; the others
//! become the nearest (coated materials a Phong plastic or their conductor), with a warning
//! wherever the result differs from what pbrt would render.

use std::collections::HashMap;

use super::params::{ColorValue, Params, Reader};
use super::textures::{self, Tex, Textures};
use crate::formats::mitsuba::bsdf::{MAX_EXPONENT, phong_exponent};
use crate::material::Bsdf;
use crate::material::conductor::Conductor;
use crate::texture::{ImageData, MaterialTextures, NormalMap, ShadingMap, Texture, Wrap};
use crate::{Color, Result};
use std::sync::Arc;

/// A mapped material: its scattering model, textures, and whether it is pbrt's
/// `interface` (a boundary between media that is not a surface).
#[derive(Debug, Clone)]
pub struct Mapped {
    /// How it scatters.
    pub bsdf: Bsdf,
    /// Its base-colour texture, when it has one.
    pub textures: MaterialTextures,
    /// pbrt's `interface` material: only a change of medium.
    pub interface: bool,
}

/// The materials made by `MakeNamedMaterial`, by name.
pub type Named = HashMap<String, Mapped>;

/// pbrt-v4's default material: `diffuse` with reflectance 0.5.
pub fn default_material() -> Mapped {
    Mapped {
        bsdf: Bsdf::Diffuse {
            albedo: Color::splat(0.5),
        },
        textures: MaterialTextures::default(),
        interface: false,
    }
}

/// The material of type `ty` with `params` (a `Material` or `MakeNamedMaterial`).
pub fn map_material(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    textures: &Textures,
    named: &Named,
    dir: &std::path::Path,
) -> Result<Mapped> {
    let loc = params.loc;
    let mut out = default_material();
    let what = format!("material \"{ty}\"");
    match ty {
        "diffuse" => {
            let (albedo, tex) = reflectance(r, params, "reflectance", 0.5, textures)?;
            out.bsdf = Bsdf::Diffuse { albedo };
            out.textures.base_color = tex;
        }
        "coateddiffuse" => {
            // A smooth or rough dielectric coat over a diffuse base: caustic's Phong plastic
            // with the coat's Fresnel reflectance at normal incidence.
            let (base, tex) = reflectance(r, params, "reflectance", 0.5, textures)?;
            let eta = eta(r, params, "eta", textures)?;
            let f0 = ((eta - 1.0) / (eta + 1.0)).powi(2);
            let alpha = roughness(r, params, "", textures)?;
            let exponent = alpha.map_or(MAX_EXPONENT, phong_exponent);
            for p in ["thickness", "albedo", "g", "maxdepth", "nsamples"] {
                params.ignore(p);
            }
            r.warn(
                loc,
                format!(
                    "coateddiffuse is read as caustic's Phong plastic (kd = reflectance x (1 - \
                     F0), ks = F0 = {f0:.4}, exponent {exponent}): the coat's internal \
                     reflections, thickness and absorption are not modelled"
                ),
            );
            out.bsdf = Bsdf::Plastic {
                kd: base * (1.0 - f0),
                ks: Color::splat(f0),
                exponent,
            };
            out.textures.base_color = tex;
        }
        "dielectric" | "thindielectric" => {
            let ior = eta(r, params, "eta", textures)?;
            if ty == "thindielectric" {
                r.warn(
                    loc,
                    "thindielectric is read as straight transmission (index 1): the sheet's \
                     reflection is lost",
                );
                out.bsdf = Bsdf::INVISIBLE;
            } else {
                // pbrt-v4's rough dielectric is Trowbridge-Reitz (GGX) with the same alpha.
                out.bsdf = match roughness(r, params, "", textures)? {
                    Some(alpha) => Bsdf::RoughDielectric {
                        ior,
                        alpha: alpha.min(1.0),
                    },
                    None => Bsdf::Transmissive {
                        ior,
                        exponent: None,
                        absorption: Color::ZERO,
                    },
                };
            }
        }
        "conductor" | "coatedconductor" => {
            let prefix = if ty == "conductor" { "" } else { "conductor." };
            let (index, k, tex) = conductor_index(r, params, prefix, textures)?;
            let alpha = roughness(r, params, prefix, textures)?;
            if ty == "coatedconductor" {
                let _ = roughness(r, params, "interface.", textures)?;
                let _ = eta(r, params, "interface.eta", textures)?;
                r.warn(
                    loc,
                    "coatedconductor is read as its conductor alone (the coat is not modelled)",
                );
            }
            // pbrt-v4's conductor: complex Fresnel, smooth or Trowbridge-Reitz (GGX).
            out.bsdf = Bsdf::Conductor(Conductor {
                alpha: alpha.map_or(0.0, |a| a.min(1.0)),
                eta: index,
                k,
                tint: Color::ONE,
            });
            out.textures.base_color = tex;
        }
        "diffusetransmission" => {
            let (albedo, tex) = reflectance(r, params, "reflectance", 0.25, textures)?;
            let _ = params.color(r, "transmittance", false)?;
            r.warn(
                loc,
                "diffusetransmission is read as diffuse reflection (its transmission is lost)",
            );
            out.bsdf = Bsdf::Diffuse { albedo };
            out.textures.base_color = tex;
        }
        "mix" => {
            let names = params.strings(r, "materials")?.unwrap_or_default();
            let _ = params.float_or_texture(r, "amount")?;
            let first = names.first().ok_or_else(|| {
                r.error(
                    loc,
                    "a mix material needs \"string materials\" [ \"a\" \"b\" ]",
                )
            })?;
            let Some(m) = named.get(first) else {
                return Err(r.error(
                    params.loc_of("materials"),
                    format!("no material named \"{first}\" is made before this mix"),
                ));
            };
            r.warn(
                loc,
                format!("a mix of materials is read as its first, \"{first}\""),
            );
            out = m.clone();
        }
        "interface" | "none" | "" => {
            out.bsdf = Bsdf::INVISIBLE;
            out.interface = true;
        }
        other => {
            r.warn(
                loc,
                format!("the material \"{other}\" is not supported; grey diffuse 0.5 used"),
            );
            for p in &params.list {
                p.used.set(true);
            }
        }
    }
    if let Some(file) = params.string(r, "normalmap")? {
        out.textures.shading = Some(normal_map(r, params, &dir.join(file))?);
    }
    params.finish(r, &what);
    Ok(out)
}

/// pbrt-v4's `normalmap` "filename": an image read linear, RGB 2 c - 1 in the frame of
/// dp/du and the shading normal (pbrt-v4's `NormalMap`, 4th ed. sec. 10.5.2).
fn normal_map(r: &mut Reader, params: &Params, path: &std::path::Path) -> Result<ShadingMap> {
    let image = ImageData::load(path).map_err(|why| {
        r.error(
            params.loc_of("normalmap"),
            format!("cannot use the normal map \"{}\": {why}", path.display()),
        )
    })?;
    let texture = Arc::new(Texture::new(Arc::new(image), false, [Wrap::Repeat; 2]));
    Ok(ShadingMap::Normal(NormalMap {
        texture,
        scale: 1.0,
    }))
}

/// A reflectance (constant in [0, 1] or an image texture times a constant), clamped with
/// a warning.
fn reflectance(
    r: &mut Reader,
    params: &Params,
    name: &str,
    default: f32,
    textures: &Textures,
) -> Result<(Color, Option<std::sync::Arc<crate::texture::Texture>>)> {
    let t = textures::lookup(r, params, name, Color::splat(default), false, textures)?;
    let (c, tex) = match t {
        Tex::Const(c) => (c, None),
        Tex::Image(t, s) => (s, Some(t)),
    };
    let clamped = c.clamp(Color::ZERO, Color::ONE);
    if clamped != c {
        r.warn(
            params.loc_of(name),
            format!(
                "the reflectance `{name}` {:?} is clamped to [0, 1]",
                c.to_array()
            ),
        );
    }
    Ok((clamped, tex))
}

/// An index of refraction: a float, a named glass spectrum, or a constant spectrum;
/// pbrt's default 1.5.
fn eta(r: &mut Reader, params: &Params, name: &str, textures: &Textures) -> Result<f32> {
    if let Some(s) = params.spectrum_name(name) {
        return Ok(match super::color::named_glass(s) {
            Some(v) => {
                r.warn(
                    params.loc_of(name),
                    format!(
                        "the glass \"{s}\" is read as its index at 587.6 nm, {v} (no dispersion)"
                    ),
                );
                v
            }
            None => {
                r.warn(
                    params.loc_of(name),
                    format!("the spectrum \"{s}\" is not a glass caustic knows; eta 1.5 used"),
                );
                1.5
            }
        });
    }
    let v = mean_of(r, params, name, Color::splat(1.5), textures)?;
    if v.max_element() - v.min_element() > 1e-6 {
        r.warn(
            params.loc_of(name),
            "an eta that varies with colour is read as its red value",
        );
    }
    let v = v.r();
    if !(v > 0.0 && v < 100.0) {
        return Err(r.error(
            params.loc_of(name),
            format!("eta must be in (0, 100), found {v}"),
        ));
    }
    Ok(v)
}

/// The value of a parameter that caustic takes as a constant: a texture becomes its mean
/// (warned).
fn mean_of(
    r: &mut Reader,
    params: &Params,
    name: &str,
    default: Color,
    textures: &Textures,
) -> Result<Color> {
    let t = textures::lookup(r, params, name, default, false, textures)?;
    if let Tex::Image(..) = t {
        r.warn(
            params.loc_of(name),
            format!("a texture for `{name}` is read as its mean"),
        );
    }
    Ok(textures::mean(&t))
}

/// The microfacet alpha of `roughness` (or the mean of `uroughness` and `vroughness`),
/// with pbrt-v4's `remaproughness` (alpha = sqrt(roughness), true by default); `None` when
/// the surface is smooth (pbrt-v4 treats alpha < 1e-3 as a delta BSDF).
fn roughness(
    r: &mut Reader,
    params: &Params,
    prefix: &str,
    textures: &Textures,
) -> Result<Option<f32>> {
    let one = |r: &mut Reader, name: &str| -> Result<Option<f32>> {
        let full = format!("{prefix}{name}");
        Ok(match params.float_or_texture(r, &full)? {
            None => None,
            Some(ColorValue::Const(c)) => Some(c.r()),
            Some(ColorValue::Texture(t)) => {
                r.warn(
                    params.loc_of(&full),
                    format!("a texture for `{full}` is read as its mean"),
                );
                Some(textures::mean(&textures::named(r, params.loc_of(&full), &t, textures)?).r())
            }
        })
    };
    let rough = one(r, "roughness")?;
    let u = one(r, "uroughness")?;
    let v = one(r, "vroughness")?;
    let value = match (u, v) {
        (Some(u), Some(v)) => {
            if (u - v).abs() > 1e-6 {
                r.warn(
                    params.loc,
                    format!("anisotropic roughness ({u}, {v}) is read as its mean"),
                );
            }
            (u + v) / 2.0
        }
        (Some(x), None) | (None, Some(x)) => x,
        (None, None) => rough.unwrap_or(0.0),
    };
    if !(0.0..=1e6).contains(&value) {
        return Err(r.error(params.loc, format!("roughness must be >= 0, found {value}")));
    }
    let remap = params.bool_or(r, "remaproughness", true)?;
    let alpha = if remap { value.sqrt() } else { value };
    Ok((alpha >= 1e-3).then_some(alpha))
}

/// A conductor's complex index of refraction (eta, k per channel): from `reflectance` r
/// when given, as pbrt-v4 does (eta 1, k = 2 sqrt(r) / sqrt(1 - r), which reflects r at
/// normal incidence; a texture is read as its mean, and multiplies the reflectance as the
/// surface's texture); else from `eta` and `k` (named metal spectra through Mitsuba's table
/// of the same data, or numbers); pbrt's default is copper.
fn conductor_index(
    r: &mut Reader,
    params: &Params,
    prefix: &str,
    textures: &Textures,
) -> Result<(
    Color,
    Color,
    Option<std::sync::Arc<crate::texture::Texture>>,
)> {
    let refl = format!("{prefix}reflectance");
    let refl = if params.has(&refl) {
        refl
    } else {
        "reflectance".to_string()
    };
    let (eta_name, k_name) = (format!("{prefix}eta"), format!("{prefix}k"));
    if params.has(&refl) {
        for n in [&eta_name, &k_name] {
            if params.has(n) {
                r.warn(
                    params.loc_of(n),
                    format!("`{n}` is ignored when a reflectance is given"),
                );
                params.ignore(n);
            }
        }
        let (f0, tex) = reflectance(r, params, &refl, 1.0, textures)?;
        // With a texture the index is white (k from r = 0.999) and the texture tints it.
        let f0 = if tex.is_some() {
            Color::splat(0.999)
        } else {
            f0
        };
        let k = |x: f32| {
            let x = x.clamp(0.0, 0.999);
            2.0 * x.sqrt() / (1.0 - x).sqrt()
        };
        let k = Color::new(k(f0.r()), k(f0.g()), k(f0.b()));
        return Ok((Color::ONE, k, tex));
    }
    let copper = || {
        super::color::named_metal("metal-Cu-eta")
            .map(|(_, e, k)| (e, k))
            .unwrap_or((Color::splat(0.2), Color::splat(3.9)))
    };
    let named_eta = params.spectrum_name(&eta_name).map(str::to_string);
    let named_k = params.spectrum_name(&k_name).map(str::to_string);
    let metal = |name: &Option<String>| {
        name.as_deref()
            .map(|n| super::color::named_metal(n).map(|(m, e, k)| (m.to_string(), e, k)))
    };
    match (metal(&named_eta), metal(&named_k)) {
        (None, None) if !params.has(&eta_name) && !params.has(&k_name) => {
            let (e, k) = copper();
            Ok((e, k, None))
        }
        (Some(Some((a, e, k))), Some(Some((b, _, _)))) if a == b => Ok((e, k, None)),
        (Some(Some((a, e, k))), None) | (None, Some(Some((a, e, k)))) => {
            r.warn(
                params.loc,
                format!("a conductor with only one of eta and k named: read as {a}"),
            );
            Ok((e, k, None))
        }
        (Some(_), _) | (_, Some(_)) => {
            r.warn(
                params.loc,
                format!(
                    "the conductor spectra ({:?}, {:?}) are not metals caustic knows or differ; \
                     copper used",
                    named_eta, named_k
                ),
            );
            let (e, k) = copper();
            Ok((e, k, None))
        }
        (None, None) => {
            let eta = mean_of(r, params, &eta_name, Color::splat(0.2), textures)?;
            let k = mean_of(r, params, &k_name, Color::splat(3.9), textures)?;
            let valid = |c: Color| c.is_finite() && c.min_element() >= 0.0;
            if !valid(eta) || !valid(k) || eta.max_element() + k.max_element() <= 0.0 {
                return Err(r.error(
                    params.loc,
                    "a conductor's eta and k must be finite and non-negative, not both zero",
                ));
            }
            Ok((eta, k, None))
        }
    }
}
