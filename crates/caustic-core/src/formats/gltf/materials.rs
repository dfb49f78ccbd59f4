//! glTF materials: images decoded once each, textures with their samplers' wrap modes, and
//! metallic-roughness materials mapped onto caustic's as `docs/import.md` describes.

use std::sync::Arc;

use glam::Vec4;

use super::uri::read_uri;
use super::{Importer, SMOOTH_ROUGHNESS, phong_exponent};
use crate::formats::model::fallback_material;
use crate::material::{Bsdf, Material};
use crate::texture::{
    AlphaMask, ImageData, MaterialTextures, NormalMap, ShadingMap, Texture, UvTransform, Wrap,
};
use crate::{Color, Result};

impl Importer<'_> {
    /// Decodes image `index` once; `None` (after a warning) when it cannot be read.
    fn image(&mut self, image: gltf::Image) -> Result<Option<Arc<ImageData>>> {
        let i = image.index();
        if let Some(done) = self.images.get(&i) {
            return Ok(done.clone());
        }
        let name = image.name().map_or_else(
            || format!("images[{i}]"),
            |n| format!("images[{i}] \"{n}\""),
        );
        let decoded = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let bytes = self.view_bytes(&view, &name)?;
                ImageData::decode(bytes, name.clone())
            }
            gltf::image::Source::Uri { uri, .. } => read_uri(uri, &self.dir())
                .and_then(|bytes| ImageData::decode(&bytes, uri.to_string())),
        };
        let result = match decoded {
            Ok(img) => Some(Arc::new(img)),
            Err(why) => {
                self.warn(format!(
                    "{name}: {why}; the textures that use it are left out"
                ));
                None
            }
        };
        self.images.insert(i, result.clone());
        Ok(result)
    }

    /// A texture of a material: its image decoded, its sampler's wrap modes, its
    /// `KHR_texture_transform`.
    fn texture(
        &mut self,
        info: &gltf::texture::Info,
        srgb: bool,
        what: &str,
    ) -> Result<Option<Arc<Texture>>> {
        let transform = info.texture_transform().map(|t| {
            let uv = UvTransform::khr(t.offset(), t.rotation(), t.scale());
            (uv, t.tex_coord())
        });
        self.texture_of(info.texture(), info.tex_coord(), transform, srgb, what)
    }

    /// A normal texture: as [`Self::texture`], linear, its `KHR_texture_transform` read
    /// from the extension's JSON (the gltf crate types it only on other textures).
    fn normal_texture(
        &mut self,
        info: &gltf::material::NormalTexture,
        what: &str,
    ) -> Result<Option<Arc<Texture>>> {
        let transform = info
            .extension_value("KHR_texture_transform")
            .map(khr_texture_transform);
        self.texture_of(info.texture(), info.tex_coord(), transform, false, what)
    }

    fn texture_of(
        &mut self,
        texture: gltf::Texture,
        tex_coord: u32,
        transform: Option<(UvTransform, Option<u32>)>,
        srgb: bool,
        what: &str,
    ) -> Result<Option<Arc<Texture>>> {
        // The extension's texCoord overrides the texture's own (its README).
        let tex_coord = transform.and_then(|t| t.1).unwrap_or(tex_coord);
        if tex_coord != 0 {
            self.warn(format!(
                "{what} uses TEXCOORD_{tex_coord}; only TEXCOORD_0 is read, so it is mapped with that"
            ));
        }
        let Some(image) = self.image(texture.source())? else {
            return Ok(None);
        };
        let sampler = texture.sampler();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let mut t = Texture::new(
            image,
            srgb,
            [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        );
        if let Some((uv, _)) = transform {
            if !(uv.u_row.iter().chain(&uv.v_row).all(|x| x.is_finite())) {
                self.warn(format!(
                    "{what}: KHR_texture_transform has non-finite numbers; ignored"
                ));
            } else {
                t = t.with_transform(uv);
            }
        }
        Ok(Some(Arc::new(t)))
    }

    // --- materials ----------------------------------------------------------------------

    pub(super) fn material(&mut self, m: &gltf::Material) -> Result<u32> {
        if let Some(&i) = self.material_index.get(&m.index()) {
            return Ok(i);
        }
        let material = match m.index() {
            None => fallback_material(),
            Some(i) => self.convert_material(m, i)?,
        };
        let index = self.materials.len() as u32;
        self.materials.push(material);
        self.material_index.insert(m.index(), index);
        Ok(index)
    }

    fn convert_material(&mut self, m: &gltf::Material, i: usize) -> Result<Material> {
        let what = m.name().map_or_else(
            || format!("materials[{i}]"),
            |n| format!("materials[{i}] \"{n}\""),
        );
        let pbr = m.pbr_metallic_roughness();
        let base = Vec4::from(pbr.base_color_factor()).clamp(Vec4::ZERO, Vec4::ONE);
        let mut metallic = pbr.metallic_factor().clamp(0.0, 1.0);
        let mut roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        if let Some(info) = pbr.metallic_roughness_texture()
            && let Some(t) =
                self.texture(&info, false, &format!("{what} metallicRoughnessTexture"))?
        {
            // caustic's material kind is not spatially varying: the texture's mean is used.
            let mean = t.average();
            roughness *= mean.y;
            metallic *= mean.z;
        }
        let mut transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
        if let Some(t) = m.transmission()
            && let Some(info) = t.transmission_texture()
            && let Some(tex) = self.texture(&info, false, &format!("{what} transmissionTexture"))?
        {
            transmission *= tex.average().x;
        }
        let ior = m
            .ior()
            .filter(|i| i.is_finite() && *i >= 1.0)
            .unwrap_or(1.5);
        let smooth = roughness <= SMOOTH_ROUGHNESS;
        let exponent = phong_exponent(roughness);
        let rgb = Color::from(base.truncate().to_array());
        let bsdf = if metallic >= 0.5 {
            Bsdf::Reflective {
                tint: rgb,
                exponent: (!smooth).then_some(exponent),
            }
        } else if transmission >= 0.5 {
            Bsdf::Transmissive {
                ior,
                exponent: (!smooth).then_some(exponent),
                absorption: volume_absorption(m),
            }
        } else if exponent < 1.0 {
            Bsdf::Diffuse { albedo: rgb }
        } else {
            let f0 = ((ior - 1.0) / (ior + 1.0)).powi(2);
            Bsdf::Plastic {
                kd: rgb * (1.0 - f0),
                ks: Color::splat(f0),
                exponent,
            }
        };
        let strength = m.emissive_strength().unwrap_or(1.0).max(0.0);
        let emission = (Color::from(m.emissive_factor()) * strength).max(Color::ZERO);
        let mut textures = MaterialTextures::default();
        if let Some(info) = pbr.base_color_texture() {
            textures.base_color = self.texture(&info, true, &format!("{what} baseColorTexture"))?;
        }
        if let Some(info) = m.emissive_texture()
            && emission.max_element() > 0.0
        {
            textures.emission = self.texture(&info, true, &format!("{what} emissiveTexture"))?;
        }
        if let Some(info) = m.normal_texture()
            && let Some(texture) = self.normal_texture(&info, &format!("{what} normalTexture"))?
        {
            let scale = if info.scale().is_finite() {
                info.scale()
            } else {
                1.0
            };
            textures.shading = Some(ShadingMap::Normal(NormalMap { texture, scale }));
        }
        let cutoff = match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => None,
            gltf::material::AlphaMode::Mask => Some(m.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => {
                self.warn(format!(
                    "{what}: alphaMode BLEND is rendered as MASK with alphaCutoff 0.5"
                ));
                Some(0.5)
            }
        };
        if let Some(cutoff) = cutoff {
            textures.alpha = Some(AlphaMask {
                texture: textures.base_color.clone(),
                channel: 3,
                factor: base.w,
                cutoff,
            });
        }
        Ok(Material {
            name: m
                .name()
                .map_or_else(|| format!("materials[{i}]"), str::to_string),
            bsdf,
            emission,
            two_sided_emission: m.double_sided(),
            textures,
            medium: None,
            outside_medium: None,
            boundary: false,
        })
    }
}

/// The Beer's-law absorption inside a transmissive material with KHR_materials_volume:
/// sigma = -ln(attenuationColor) / attenuationDistance per channel (the extension's
/// definition, natural log; the distance is in world space, as caustic's coefficients are).
/// A thin-walled material (`thicknessFactor` 0, the default) has no volume, and an infinite
/// distance (the default) absorbs nothing. Colour channels are clamped to [1e-30, 1].
fn volume_absorption(m: &gltf::Material) -> Color {
    let Some(volume) = m.volume() else {
        return Color::ZERO;
    };
    let distance = volume.attenuation_distance();
    if !(volume.thickness_factor() > 0.0 && distance.is_finite() && distance > 0.0) {
        return Color::ZERO;
    }
    let c = volume.attenuation_color().map(|c| c.clamp(1e-30, 1.0));
    Color::from(c.map(|c| (-c.ln() / distance).min(crate::desc::limits::MAX_SIGMA)))
}

/// `KHR_texture_transform` from its JSON: offset, rotation, scale (the extension's
/// defaults where absent or not numbers) and the texCoord override.
fn khr_texture_transform(v: &serde_json::Value) -> (UvTransform, Option<u32>) {
    let num = |v: Option<&serde_json::Value>| v.and_then(serde_json::Value::as_f64);
    let pair = |key: &str, default: f32| -> [f32; 2] {
        let a = v.get(key).and_then(serde_json::Value::as_array);
        let at = |i: usize| num(a.and_then(|a| a.get(i))).map_or(default, |x| x as f32);
        [at(0), at(1)]
    };
    let rotation = num(v.get("rotation")).map_or(0.0, |x| x as f32);
    let tex_coord = v
        .get("texCoord")
        .and_then(serde_json::Value::as_u64)
        .map(|k| k.min(u64::from(u32::MAX)) as u32);
    (
        UvTransform::khr(pair("offset", 0.0), rotation, pair("scale", 1.0)),
        tex_coord,
    )
}
