//! Materials: `[materials.NAME]` tables into [`Material`]s.

use std::collections::HashMap;

use toml::Spanned;
use toml::de::DeValue;

use super::tables::{
    BoundaryIn, DiffuseIn, EmitterIn, GlassIn, GlossyIn, MATERIAL_TYPES, MirrorIn, PlasticIn,
};
use super::values::Rgb;
use super::{Named, Parser, key_repr};
use crate::material::{Bsdf, Material};
use crate::{Color, Result};

impl<'a> Parser<'a> {
    /// The material `[materials.NAME]`; `media` maps medium names to indices.
    pub(super) fn material(
        &self,
        name: &str,
        value: Spanned<DeValue<'a>>,
        media: &HashMap<String, usize>,
    ) -> Result<Material> {
        let path = format!("materials.{}", key_repr(name));
        let p = path.as_str();
        let ty = self.type_of(&value, p, &MATERIAL_TYPES)?;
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
            "glass" => {
                let m: GlassIn = self.de(value, p)?;
                let ior = match &m.ior {
                    Some(i) if i.get_ref().0 <= 0.0 => {
                        let msg = format!(
                            "{p}.ior (index of refraction) must be > 0, found {}",
                            i.get_ref().0
                        );
                        return Err(self.error(&i.span(), msg));
                    }
                    Some(i) => i.get_ref().0,
                    None => 1.5,
                };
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
            textures: Default::default(),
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
