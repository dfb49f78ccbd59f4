//! Materials: `[materials.NAME]` tables into [`Material`]s.

use std::collections::HashMap;

use toml::Spanned;
use toml::de::DeValue;

use super::tables::{
    BoundaryIn, ConductorIn, DiffuseIn, EmitterIn, GlassIn, GlossyIn, MATERIAL_TYPES, MirrorIn,
    PlasticIn, RoughDielectricIn,
};
use super::values::{Num, Rgb};
use super::{Named, Parser, Span, key_repr};
use crate::material::conductor::{CONDUCTOR_PRESETS, preset};
use crate::material::{Bsdf, Conductor, Material};
use crate::{Color, Result};

impl<'a> Parser<'a> {
    /// The material `[materials.NAME]`; `media` maps medium names to indices.
    pub(super) fn material(
        &self,
        name: &str,
        mut value: Spanned<DeValue<'a>>,
        media: &HashMap<String, usize>,
    ) -> Result<Material> {
        let path = format!("materials.{}", key_repr(name));
        let p = path.as_str();
        let ty = self.type_of(&value, p, &MATERIAL_TYPES)?;
        // Emitters and boundaries have no shading normal: the keys stay, and are unknown.
        let shading = match ty.as_str() {
            "emitter" | "boundary" => None,
            _ => self.take_shading_map(&mut value, p)?,
        };
        let mut medium = None;
        let mut outside = None;
        let (bsdf, emission, two_sided) = match ty.as_str() {
            "diffuse" => {
                let m: DiffuseIn = self.de(value, p)?;
                let albedo = self.unit_color(&m.albedo, &format!("{p}.albedo"))?;
                (Bsdf::Diffuse { albedo }, m.emission, m.two_sided)
            }
            "mirror" => {
                let m: MirrorIn = self.de(value, p)?;
                let tint = self.reflectance(&m.reflectance, p)?;
                let bsdf = Bsdf::Reflective {
                    tint,
                    exponent: None,
                };
                (bsdf, m.emission, m.two_sided)
            }
            "glossy" => {
                let m: GlossyIn = self.de(value, p)?;
                let tint = self.reflectance(&m.reflectance, p)?;
                let exponent = Some(self.exponent(&m.exponent, p)?);
                (Bsdf::Reflective { tint, exponent }, m.emission, m.two_sided)
            }
            "conductor" | "rough_conductor" => {
                let span = value.span();
                let m: ConductorIn = self.de(value, p)?;
                let (eta, k) = self.conductor_index(&m, &span, p)?;
                let alpha = match (&m.alpha, ty.as_str()) {
                    (Some(a), "rough_conductor") => self.alpha(a, p)?,
                    (None, "rough_conductor") => {
                        let msg = format!("{p}: a rough_conductor needs `alpha` in (0, 1]");
                        return Err(self.error(&span, msg));
                    }
                    (Some(a), _) => {
                        let msg = format!(
                            "{p}.alpha: a smooth conductor has no roughness; use                              type = \"rough_conductor\""
                        );
                        return Err(self.error(&a.span(), msg));
                    }
                    (None, _) => 0.0,
                };
                let tint = self.reflectance(&m.reflectance, p)?;
                let bsdf = Bsdf::Conductor(Conductor {
                    alpha,
                    eta,
                    k,
                    tint,
                });
                (bsdf, m.emission, m.two_sided)
            }
            "rough_dielectric" => {
                let m: RoughDielectricIn = self.de(value, p)?;
                let ior = self.ior(&m.ior, p)?;
                let alpha = self.alpha(&m.alpha, p)?;
                if let Some(name) = &m.medium {
                    medium = Some(self.medium_index(name, media, &format!("{p}.medium"))?);
                }
                outside = self.outside_medium(&m.outside_medium, medium, media, p)?;
                (
                    Bsdf::RoughDielectric { ior, alpha },
                    m.emission,
                    m.two_sided,
                )
            }
            "glass" => {
                let m: GlassIn = self.de(value, p)?;
                let ior = self.ior(&m.ior, p)?;
                let exponent = match &m.exponent {
                    Some(e) => Some(self.exponent(e, p)?),
                    None => None,
                };
                let absorption = match &m.absorption {
                    Some(a) => self.nonneg_color(a, &format!("{p}.absorption"))?,
                    None => Color::ZERO,
                };
                let bsdf = Bsdf::Transmissive {
                    ior,
                    exponent,
                    absorption,
                };
                if let Some(name) = &m.medium {
                    medium = Some(self.medium_index(name, media, &format!("{p}.medium"))?);
                }
                outside = self.outside_medium(&m.outside_medium, medium, media, p)?;
                (bsdf, m.emission, m.two_sided)
            }
            "plastic" => {
                let m: PlasticIn = self.de(value, p)?;
                let kd = self.unit_color(&m.kd, &format!("{p}.kd"))?;
                let ks = self.unit_color(&m.ks, &format!("{p}.ks"))?;
                let (kd_rgb, ks_rgb, sum) = (kd.to_array(), ks.to_array(), (kd + ks).to_array());
                if let Some(i) = sum.iter().position(|s| *s > 1.0 + 1e-6) {
                    let msg = format!(
                        "{p}: kd + ks must be at most 1 per channel (energy conservation); \
                         in channel {} it is {} + {} = {}",
                        ["red", "green", "blue"][i],
                        kd_rgb[i],
                        ks_rgb[i],
                        sum[i]
                    );
                    return Err(self.error(&m.ks.span(), msg));
                }
                let exponent = self.exponent(&m.exponent, p)?;
                (Bsdf::Plastic { kd, ks, exponent }, m.emission, m.two_sided)
            }
            "boundary" => {
                let m: BoundaryIn = self.de(value, p)?;
                let index = self.medium_index(&m.medium, media, &format!("{p}.medium"))?;
                let mut material = Material::boundary(name, index);
                material.outside_medium =
                    self.outside_medium(&m.outside_medium, Some(index), media, p)?;
                return Ok(material);
            }
            _ => {
                let m: EmitterIn = self.de(value, p)?;
                (Bsdf::BLACK, Some(m.emission), m.two_sided)
            }
        };
        let emission = match &emission {
            Some(e) => self.nonneg_color(e, &format!("{p}.emission"))?,
            None => Color::ZERO,
        };
        Ok(Material {
            name: name.to_string(),
            bsdf,
            emission,
            two_sided_emission: two_sided.unwrap_or(false),
            textures: crate::texture::MaterialTextures {
                shading,
                ..Default::default()
            },
            medium,
            outside_medium: outside,
            boundary: false,
        })
    }

    /// A material's `outside_medium`: only beside a `medium` (and not the same one).
    fn outside_medium(
        &self,
        name: &Option<Spanned<String>>,
        inside: Option<u32>,
        media: &HashMap<String, usize>,
        p: &str,
    ) -> Result<Option<u32>> {
        let Some(name) = name else {
            return Ok(None);
        };
        let path = format!("{p}.outside_medium");
        let index = self.medium_index(name, media, &path)?;
        match inside {
            None => Err(self.error(
                &name.span(),
                format!("{path} needs a `medium` inside the object as well"),
            )),
            Some(i) if i == index => Err(self.error(
                &name.span(),
                format!("{path} is the medium inside too; leave it out"),
            )),
            Some(_) => Ok(Some(index)),
        }
    }

    /// An index of refraction: > 0 and finite, 1.5 when left out.
    fn ior(&self, ior: &Option<Spanned<Num>>, p: &str) -> Result<f32> {
        match ior {
            Some(i) if !(i.get_ref().0 > 0.0 && i.get_ref().0.is_finite()) => {
                let msg = format!(
                    "{p}.ior (index of refraction) must be > 0, found {}",
                    i.get_ref().0
                );
                Err(self.error(&i.span(), msg))
            }
            Some(i) => Ok(i.get_ref().0),
            None => Ok(1.5),
        }
    }

    /// A GGX roughness, in (0, 1].
    fn alpha(&self, a: &Spanned<Num>, p: &str) -> Result<f32> {
        let v = a.get_ref().0;
        if !(v > 0.0 && v <= 1.0) {
            let msg = format!("{p}.alpha (GGX roughness) must be in (0, 1], found {v}");
            return Err(self.error(&a.span(), msg));
        }
        Ok(v)
    }

    /// A conductor's complex index: a named `metal`, or `eta` and `k` (finite, eta >= 0,
    /// k >= 0), not both.
    fn conductor_index(&self, m: &ConductorIn, span: &Span, p: &str) -> Result<(Color, Color)> {
        match (&m.metal, &m.eta, &m.k) {
            (Some(name), None, None) => match preset(name.get_ref()) {
                Some(preset) => Ok((Color::from(preset.eta), Color::from(preset.k))),
                None => {
                    let names: Vec<&str> = CONDUCTOR_PRESETS.iter().map(|c| c.name).collect();
                    let msg = format!(
                        "{p}.metal: unknown metal {:?}; expected one of {}",
                        name.get_ref(),
                        names.join(", ")
                    );
                    Err(self.error(&name.span(), msg))
                }
            },
            (None, Some(eta), Some(k)) => {
                let path_eta = format!("{p}.eta");
                let path_k = format!("{p}.k");
                Ok((
                    self.finite_color(eta, &path_eta)?,
                    self.finite_color(k, &path_k)?,
                ))
            }
            (Some(name), _, _) => {
                let msg = format!("{p}: give either `metal` or `eta` and `k`, not both");
                Err(self.error(&name.span(), msg))
            }
            _ => {
                let msg = format!(
                    "{p}: a conductor needs `metal` (a name) or both `eta` and `k` \
                     (its complex index of refraction per channel)"
                );
                Err(self.error(span, msg))
            }
        }
    }

    /// A colour with finite, non-negative channels.
    fn finite_color(&self, c: &Spanned<Rgb>, path: &str) -> Result<Color> {
        let v = c.get_ref().0;
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            let msg = format!(
                "{path} must be finite; channel {} is {}",
                ["red", "green", "blue"][i],
                v[i]
            );
            return Err(self.error(&c.span(), msg));
        }
        self.nonneg_color(c, path)
    }

    fn reflectance(&self, r: &Option<Spanned<Rgb>>, path: &str) -> Result<Color> {
        match r {
            Some(r) => self.unit_color(r, &format!("{path}.reflectance")),
            None => Ok(Color::ONE),
        }
    }

    pub(super) fn material_index(
        &self,
        m: &Spanned<String>,
        names: &HashMap<String, usize>,
        path: &str,
    ) -> Result<u32> {
        self.named_index(m, names, path, ".material", Named::MATERIAL)
    }
}
