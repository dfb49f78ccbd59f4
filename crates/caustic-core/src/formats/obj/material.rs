//! MTL materials mapped onto caustic's materials, as `docs/import.md` describes: `Kd`,
//! `Ks`, `Ns`, `Ni`, `d`/`Tr`, `Tf`, `illum` and `Ke` choose and parameterise a diffuse,
//! plastic, glossy, mirror or glass material; `map_Kd` is a base-colour texture, `map_Ke`
//! an emission texture and `map_d` an alpha-mask cut-out.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::mtl::MtlMaterial;
use super::{DEFAULT_MTL_ALBEDO, DEFAULT_MTL_EXPONENT};
use crate::material::{Bsdf, Material};
use crate::texture::{AlphaMask, ImageData, MaterialTextures, Texture, Wrap};
use crate::{Color, Diagnostic, Error, Result};

/// The state of turning the MTL materials of one OBJ file into caustic materials.
pub(super) struct MaterialConversion<'a> {
    /// The OBJ file, whose name prefixes the materials' names.
    pub obj_path: &'a Path,
    /// Out-of-range colours and missing textures are warnings rather than errors.
    pub lenient: bool,
    /// Images decoded so far, by path: each is decoded once.
    pub images: HashMap<PathBuf, Arc<ImageData>>,
    /// Where the warnings go.
    pub warnings: &'a mut Vec<String>,
}

impl MaterialConversion<'_> {
    /// Maps one MTL material (see `docs/import.md`).
    pub fn material(&mut self, m: &MtlMaterial) -> Result<Material> {
        let name = m.name.as_str();
        let textured = m.map_kd.is_some();
        let default_kd = if textured { 1.0 } else { DEFAULT_MTL_ALBEDO };
        let kd = m.kd.map_or(Color::splat(default_kd), Color::from);
        let kd = self.unit(m, kd, "Kd (diffuse albedo)", m.kd_at)?;
        let ks = m.ks.map_or(Color::ZERO, Color::from);
        let ks = self.unit(m, ks, "Ks (specular reflectance)", None)?;
        let ns = m.ns.unwrap_or(DEFAULT_MTL_EXPONENT).max(0.0);
        let ni = m.ni.filter(|n| *n > 0.0).unwrap_or(1.5);
        let d = m.d.or(m.tr.map(|t| 1.0 - t)).unwrap_or(1.0).clamp(0.0, 1.0);
        let tf = m.tf.as_ref().map(|v| match v.as_slice() {
            [x] => Color::splat(*x),
            [r, g, b] => Color::new(*r, *g, *b),
            _ => Color::ONE,
        });
        let ke = m.ke.map_or(Color::ZERO, Color::from);
        // An emission map without `Ke` emits what the map says.
        let ke = if ke == Color::ZERO && m.map_ke.is_some() && m.ke.is_none() {
            Color::ONE
        } else {
            ke
        };
        if ke.min_element() < 0.0 || !ke.is_finite() {
            let msg = format!("material `{name}`: Ke (emission) must not be negative");
            return Err(error(m, m.ke_at, msg));
        }
        let has_mask = m.map_d.is_some();

        let bsdf = match m.illum {
            Some(4 | 6 | 7 | 9) => glass(ni, tf),
            _ if d < 1.0 && !has_mask => glass(ni, tf),
            Some(3 | 5 | 8) => Bsdf::Reflective {
                tint: if ks.max_element() > 0.0 { ks } else { kd },
                exponent: None,
            },
            Some(0 | 1) => Bsdf::Diffuse { albedo: kd },
            _ if ks.max_element() <= 0.0 => Bsdf::Diffuse { albedo: kd },
            _ if kd.max_element() <= 0.0 && !textured => Bsdf::Reflective {
                tint: ks,
                exponent: Some(ns),
            },
            _ => {
                // Energy conservation: kd + ks <= 1 per channel.
                let sum = (kd + ks).max_element();
                let scale = if sum > 1.0 { 1.0 / sum } else { 1.0 };
                Bsdf::Plastic {
                    kd: kd * scale,
                    ks: ks * scale,
                    exponent: ns,
                }
            }
        };

        let mut textures = MaterialTextures::default();
        if let Some(spec) = &m.map_kd {
            textures.base_color = self.texture(m, spec, true)?;
        }
        if let Some(spec) = &m.map_ke {
            textures.emission = self.texture(m, spec, true)?;
        }
        if let Some(spec) = &m.map_d
            && let Some(t) = self.texture(m, spec, false)?
        {
            let channel = if t.image.has_alpha { 3 } else { 0 };
            textures.alpha = Some(AlphaMask {
                texture: Some(t),
                channel,
                factor: d,
                cutoff: 0.5,
            });
        }
        let file = self
            .obj_path
            .file_name()
            .map_or_else(String::new, |f| f.to_string_lossy().into_owned());
        Ok(Material {
            name: format!("{file}/{name}"),
            bsdf,
            emission: ke,
            two_sided_emission: false,
            textures,
            medium: None,
            outside_medium: None,
            boundary: false,
        })
    }

    /// A colour that must be in [0, 1]: an error, or clamped with a warning when lenient.
    fn unit(&mut self, m: &MtlMaterial, c: Color, what: &str, at: Option<usize>) -> Result<Color> {
        if c.min_element() >= 0.0 && c.max_element() <= 1.0 {
            return Ok(c);
        }
        let msg = format!(
            "material `{}`: {what} must be in [0, 1] per channel",
            m.name
        );
        if !self.lenient {
            return Err(error(m, at, msg));
        }
        self.warnings.push(format!("{msg}; clamped"));
        Ok(c.clamp(Color::ZERO, Color::ONE))
    }

    /// The texture of a `map_*` statement, resolved against the MTL file's folder.
    fn texture(&mut self, m: &MtlMaterial, spec: &str, srgb: bool) -> Result<Option<Arc<Texture>>> {
        let dir = m.source.0.parent().unwrap_or(Path::new(""));
        // Options such as `-s 1 1 1` or `-bm 0.5` may come first: the file is the last word
        // unless the whole text names a file (names with spaces).
        let whole = dir.join(spec);
        let file = if whole.is_file() {
            whole
        } else {
            dir.join(spec.split_whitespace().last().unwrap_or(spec))
        };
        let image = match self.images.get(&file) {
            Some(i) => i.clone(),
            None => match ImageData::load(&file) {
                Ok(i) => {
                    let i = Arc::new(i);
                    self.images.insert(file.clone(), i.clone());
                    i
                }
                Err(why) => {
                    let msg = format!("material `{}`: texture {}: {why}", m.name, file.display());
                    if !self.lenient {
                        return Err(error(m, None, msg));
                    }
                    self.warnings
                        .push(format!("{msg}; the material is used without it"));
                    return Ok(None);
                }
            },
        };
        Ok(Some(Arc::new(Texture::new(image, srgb, [Wrap::Repeat; 2]))))
    }
}

/// An error about material `m`, at offset `at` of its MTL file (at its `newmtl` when
/// `None`).
fn error(m: &MtlMaterial, at: Option<usize>, msg: String) -> Error {
    let at = at.unwrap_or(m.newmtl_at);
    Diagnostic::at_offset(&m.source.0, &m.source.1, at, msg).into()
}

/// Smooth glass of index `ior`; a coloured `Tf` becomes an absorption coefficient per unit
/// length, -ln(Tf / max(Tf)) (the brightest channel passes unabsorbed, so a grey `Tf` is
/// clear glass).
fn glass(ior: f32, tf: Option<Color>) -> Bsdf {
    let absorption = match tf {
        Some(tf) if tf.max_element() > 0.0 && tf.min_element() < tf.max_element() => {
            let rel = (tf / tf.max_element()).max(Color::splat(1e-3));
            -Color::new(rel.r().ln(), rel.g().ln(), rel.b().ln())
        }
        _ => Color::ZERO,
    };
    Bsdf::Transmissive {
        ior,
        exponent: None,
        absorption,
    }
}
