//! glTF 2.0 import (`.gltf` with embedded or external buffers, `.glb`) into a [`Model`].
//!
//! The `gltf` crate parses and validates the JSON; buffers, images and accessors are read
//! here with every offset checked, so that a malformed file is an [`Error::Input`] naming
//! the part at fault (`accessors[3]`, `buffers[0]`, ...) and never a panic. What is read:
//! the default scene's node hierarchy with its transforms, triangle meshes (indexed or
//! not, strips and fans too, several primitives each), perspective cameras,
//! KHR_lights_punctual lights, and metallic-roughness materials with base colour and
//! emissive textures and alpha masks, mapped as `docs/import.md` describes. An extension
//! caustic does not support is a warning naming it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Mat3, Mat4, Vec4};
use gltf::json::validation::Validate;

use super::model::Model;
use crate::desc::{
    CameraDesc, DirectionalLightDesc, MeshDesc, ObjectDesc, PointLightDesc, ShapeDesc,
    SpotLightDesc,
};
use crate::material::{Bsdf, Material};
use crate::texture::{AlphaMask, ImageData, MaterialTextures, Texture, Wrap};
use crate::{Color, Diagnostic, Error, Result, Vec2, Vec3};

/// Extensions whose content caustic reads.
pub const SUPPORTED_EXTENSIONS: [&str; 4] = [
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
];

/// A roughness at or below this is a perfectly smooth (delta) surface.
pub const SMOOTH_ROUGHNESS: f32 = 0.05;
/// The largest Phong exponent a roughness maps to.
pub const MAX_EXPONENT: f32 = 10000.0;

/// The Phong exponent of a glTF roughness: n = 2 / alpha^2 - 2 with alpha = roughness^2
/// (Walter et al. 2007, eq. 26, relating Phong and Beckmann; glTF's alpha is roughness^2),
/// clamped to [0, [`MAX_EXPONENT`]].
pub fn phong_exponent(roughness: f32) -> f32 {
    let alpha = (roughness * roughness).max(1e-4);
    (2.0 / (alpha * alpha) - 2.0).clamp(0.0, MAX_EXPONENT)
}

/// Reads a `.gltf` or `.glb` file.
pub fn load_gltf(path: &Path) -> Result<Model> {
    let bytes = crate::files::read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the glTF file: {e}")))?;
    parse_gltf(&bytes, path)
}

/// Parses glTF data (JSON or GLB) read from `path` (which locates external files).
pub fn parse_gltf(bytes: &[u8], path: &Path) -> Result<Model> {
    let guarded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        Importer::new(bytes, path).and_then(Importer::run)
    }));
    match guarded {
        Ok(r) => r,
        Err(_) => Err(Diagnostic::whole_file(path, "the glTF file is malformed").into()),
    }
}

fn whole(path: &Path, msg: impl Into<String>) -> Error {
    Diagnostic::whole_file(path, msg).into()
}

struct Importer<'a> {
    path: &'a Path,
    doc: std::rc::Rc<gltf::Document>,
    buffers: Vec<Vec<u8>>,
    images: HashMap<usize, Option<Arc<ImageData>>>,
    materials: Vec<Material>,
    /// glTF material index (or None for the default) to index in `materials`.
    material_index: HashMap<Option<usize>, u32>,
    model: Model,
}

impl<'a> Importer<'a> {
    fn new(bytes: &[u8], path: &'a Path) -> Result<Self> {
        let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| {
            let msg = match &e {
                gltf::Error::Deserialize(j) if bytes.starts_with(b"glTF") => format!(
                    "invalid JSON in the GLB's JSON chunk (line {}, column {}): {j}",
                    j.line(),
                    j.column()
                ),
                gltf::Error::Deserialize(j) => {
                    let mut d = Diagnostic::whole_file(path, format!("invalid glTF JSON: {j}"));
                    d.line = j.line();
                    d.column = j.column();
                    return Error::Input(Box::new(d));
                }
                gltf::Error::Binary(b) => format!("invalid GLB container: {b}"),
                other => format!("cannot parse the glTF file: {other}"),
            };
            whole(path, msg)
        })?;
        let mut model = Model::default();
        let root = gltf.document.as_json();
        // The validator indexes POSITION accessors unchecked: check those first.
        for (i, mesh) in root.meshes.iter().enumerate() {
            for (j, prim) in mesh.primitives.iter().enumerate() {
                let key = gltf::json::validation::Checked::Valid(gltf::Semantic::Positions);
                if let Some(a) = prim.attributes.get(&key)
                    && a.value() >= root.accessors.len()
                {
                    return Err(whole(
                        path,
                        format!(
                            "invalid glTF: meshes[{i}].primitives[{j}].attributes[\"POSITION\"]: \
                             accessor {} does not exist (the file has {})",
                            a.value(),
                            root.accessors.len()
                        ),
                    ));
                }
            }
        }
        let mut problems = Vec::new();
        root.validate(root, gltf::json::Path::new, &mut |p, e| {
            problems.push((p().to_string(), e))
        });
        // Problems caustic can live with: unsupported extensions (warned about below) and
        // POSITION accessors without min/max (which nothing here needs).
        problems.retain(|(p, e)| {
            !(matches!(e, gltf::json::validation::Error::Unsupported)
                || p.ends_with("[\"POSITION\"].min")
                || p.ends_with("[\"POSITION\"].max"))
        });
        if let Some((p, e)) = problems.first() {
            let more = if problems.len() > 1 {
                format!(" (and {} more problems)", problems.len() - 1)
            } else {
                String::new()
            };
            return Err(whole(path, format!("invalid glTF: {p}: {e}{more}")));
        }
        let mut seen = Vec::new();
        let required: Vec<&str> = gltf.document.extensions_required().collect();
        for ext in gltf
            .document
            .extensions_used()
            .chain(required.iter().copied())
        {
            if SUPPORTED_EXTENSIONS.contains(&ext) || seen.contains(&ext) {
                continue;
            }
            seen.push(ext);
            let how = if required.contains(&ext) {
                "required by the file, but not supported: the model may look wrong"
            } else {
                "not supported; ignored"
            };
            model
                .warnings
                .push(format!("{}: glTF extension {ext} is {how}", path.display()));
        }
        let mut importer = Importer {
            path,
            doc: std::rc::Rc::new(gltf.document),
            buffers: Vec::new(),
            images: HashMap::new(),
            materials: Vec::new(),
            material_index: HashMap::new(),
            model,
        };
        importer.load_buffers(gltf.blob)?;
        Ok(importer)
    }

    fn err(&self, msg: impl Into<String>) -> Error {
        whole(self.path, msg)
    }

    fn warn(&mut self, msg: impl AsRef<str>) {
        let line = format!("{}: {}", self.path.display(), msg.as_ref());
        if !self.model.warnings.contains(&line) {
            self.model.warnings.push(line);
        }
    }

    fn dir(&self) -> PathBuf {
        self.path.parent().unwrap_or(Path::new("")).to_path_buf()
    }

    // --- buffers and images -----------------------------------------------------------

    fn load_buffers(&mut self, mut blob: Option<Vec<u8>>) -> Result<()> {
        let dir = self.dir();
        for buffer in self.doc.buffers() {
            let i = buffer.index();
            let data = match buffer.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    self.err(format!(
                        "buffers[{i}] refers to the GLB binary chunk, but there is none"
                    ))
                })?,
                gltf::buffer::Source::Uri(uri) => read_uri(uri, &dir)
                    .map_err(|why| self.err(format!("buffers[{i}] ({}): {why}", short(uri))))?,
            };
            if data.len() < buffer.length() {
                return Err(self.err(format!(
                    "buffers[{i}] holds {} bytes, but its byteLength is {}",
                    data.len(),
                    buffer.length()
                )));
            }
            self.buffers.push(data);
        }
        Ok(())
    }

    /// The bytes of a buffer view, checked against its buffer.
    fn view_bytes(&self, view: &gltf::buffer::View, what: &str) -> Result<&[u8]> {
        let b = view.buffer().index();
        let data = &self.buffers[b];
        let (start, len) = (view.offset(), view.length());
        start
            .checked_add(len)
            .filter(|&end| end <= data.len())
            .map(|end| &data[start..end])
            .ok_or_else(|| {
                self.err(format!(
                    "bufferViews[{}] (of {what}) covers bytes {start}..{} of buffers[{b}], which \
                     has {} bytes",
                    view.index(),
                    start.saturating_add(len),
                    data.len()
                ))
            })
    }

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

    /// A texture of a material: its image decoded, its sampler's wrap modes.
    fn texture(
        &mut self,
        info: &gltf::texture::Info,
        srgb: bool,
        what: &str,
    ) -> Result<Option<Arc<Texture>>> {
        if info.tex_coord() != 0 {
            self.warn(format!(
                "{what} uses TEXCOORD_{}; only TEXCOORD_0 is read, so it is mapped with that",
                info.tex_coord()
            ));
        }
        let texture = info.texture();
        let Some(image) = self.image(texture.source())? else {
            return Ok(None);
        };
        let sampler = texture.sampler();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        Ok(Some(Arc::new(Texture::new(
            image,
            srgb,
            [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
        ))))
    }

    // --- accessors ----------------------------------------------------------------------

    /// Every component of every element of an accessor, as f64 (exact for u32 indices),
    /// normalised integers mapped to [0, 1] or [-1, 1].
    fn read_accessor(&self, acc: &gltf::Accessor, what: &str) -> Result<(Vec<f64>, usize)> {
        use gltf::accessor::DataType;
        let i = acc.index();
        let dims = acc.dimensions().multiplicity();
        let ty = acc.data_type();
        let size = ty.size();
        let elem = size * dims;
        let count = acc.count();
        let normalized = acc.normalized();
        let name = format!("accessors[{i}] ({what})");
        let decode = |b: &[u8]| -> f64 {
            match ty {
                DataType::I8 => {
                    let v = b[0] as i8 as f64;
                    if normalized { (v / 127.0).max(-1.0) } else { v }
                }
                DataType::U8 => {
                    let v = b[0] as f64;
                    if normalized { v / 255.0 } else { v }
                }
                DataType::I16 => {
                    let v = i16::from_le_bytes([b[0], b[1]]) as f64;
                    if normalized {
                        (v / 32767.0).max(-1.0)
                    } else {
                        v
                    }
                }
                DataType::U16 => {
                    let v = u16::from_le_bytes([b[0], b[1]]) as f64;
                    if normalized { v / 65535.0 } else { v }
                }
                DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
                DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            }
        };
        let total = count
            .checked_mul(dims)
            .filter(|&n| n <= 1 << 31)
            .ok_or_else(|| self.err(format!("{name}: count {count} is too large")))?;
        let mut out = vec![0.0f64; total];
        let read_into = |out: &mut [f64],
                         bytes: &[u8],
                         offset: usize,
                         stride: usize,
                         n: usize,
                         part: &str|
         -> Result<()> {
            if n == 0 {
                return Ok(());
            }
            let need = offset
                .checked_add(stride.saturating_mul(n - 1))
                .and_then(|x| x.checked_add(elem));
            match need {
                Some(end) if end <= bytes.len() => {}
                _ => {
                    return Err(self.err(format!(
                        "{name}: {part}{n} elements of {elem} bytes from byte offset {offset} \
                         (stride {stride}) do not fit in the {} bytes of their buffer view",
                        bytes.len()
                    )));
                }
            }
            for k in 0..n {
                let at = offset + k * stride;
                for c in 0..dims {
                    out[k * dims + c] = decode(&bytes[at + c * size..]);
                }
            }
            Ok(())
        };
        if let Some(view) = acc.view() {
            let bytes = self.view_bytes(&view, &name)?;
            let stride = view.stride().unwrap_or(elem);
            if stride < elem {
                return Err(self.err(format!(
                    "{name}: bufferViews[{}] has byteStride {stride}, less than the {elem} bytes \
                     of one element",
                    view.index()
                )));
            }
            read_into(&mut out, bytes, acc.offset(), stride, count, "")?;
        }
        if let Some(sparse) = acc.sparse() {
            let n = sparse.count();
            let ind = sparse.indices();
            let ibytes = self.view_bytes(&ind.view(), &name)?;
            let isize = match ind.index_type() {
                gltf::accessor::sparse::IndexType::U8 => 1,
                gltf::accessor::sparse::IndexType::U16 => 2,
                gltf::accessor::sparse::IndexType::U32 => 4,
            };
            let ioff = ind.offset();
            if ioff.saturating_add(n.saturating_mul(isize)) > ibytes.len() {
                return Err(self.err(format!(
                    "{name}: its sparse indices overrun their buffer view"
                )));
            }
            let vals = sparse.values();
            let vbytes = self.view_bytes(&vals.view(), &name)?;
            let mut values = vec![0.0f64; n.saturating_mul(dims).min(1 << 31)];
            read_into(
                &mut values,
                vbytes,
                vals.offset(),
                elem,
                n,
                "sparse values: ",
            )?;
            for k in 0..n {
                let b = &ibytes[ioff + k * isize..];
                let target = match isize {
                    1 => b[0] as usize,
                    2 => u16::from_le_bytes([b[0], b[1]]) as usize,
                    _ => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize,
                };
                if target >= count {
                    return Err(self.err(format!(
                        "{name}: sparse index {target} is out of range (count {count})"
                    )));
                }
                out[target * dims..(target + 1) * dims]
                    .copy_from_slice(&values[k * dims..(k + 1) * dims]);
            }
        }
        Ok((out, dims))
    }

    /// A float attribute of `want` components.
    fn attribute(&self, acc: &gltf::Accessor, want: usize, what: &str) -> Result<Vec<f64>> {
        let (data, dims) = self.read_accessor(acc, what)?;
        if dims != want {
            return Err(self.err(format!(
                "accessors[{}] ({what}) has {dims} components per element, expected {want}",
                acc.index()
            )));
        }
        if let Some(bad) = data.iter().position(|v| !v.is_finite() || v.abs() > 1e15) {
            return Err(self.err(format!(
                "accessors[{}] ({what}): element {} is not a finite number in range",
                acc.index(),
                bad / want
            )));
        }
        Ok(data)
    }

    // --- materials ----------------------------------------------------------------------

    fn material(&mut self, m: &gltf::Material) -> Result<u32> {
        if let Some(&i) = self.material_index.get(&m.index()) {
            return Ok(i);
        }
        let material = match m.index() {
            None => super::model::fallback_material(),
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
                absorption: Color::ZERO,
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
        })
    }

    // --- the node hierarchy ------------------------------------------------------------

    fn run(mut self) -> Result<Model> {
        let doc = self.doc.clone();
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => {
                // No scene: every node that is nobody's child.
                let mut child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        child[c.index()] = true;
                    }
                }
                (0..child.len()).filter(|&i| !child[i]).collect()
            }
        };
        if doc.skins().next().is_some() {
            self.warn("skins are not supported: skinned meshes are rendered in their bind pose");
        }
        if doc.animations().next().is_some() {
            self.warn("animations are ignored (the model is rendered at rest)");
        }
        let nodes: Vec<gltf::Node> = doc.nodes().collect();
        // Depth-first, with the path held to catch cycles.
        let mut stack: Vec<(usize, Mat4, usize)> = roots
            .iter()
            .rev()
            .map(|&r| (r, Mat4::IDENTITY, 0))
            .collect();
        let mut path: Vec<usize> = Vec::new();
        let mut visits = 0usize;
        while let Some((index, parent, depth)) = stack.pop() {
            path.truncate(depth);
            if path.contains(&index) {
                return Err(self.err(format!(
                    "nodes[{index}] is its own ancestor: the node hierarchy has a cycle"
                )));
            }
            visits += 1;
            if visits > 10_000_000 {
                return Err(self.err("the node hierarchy is too large (over 10^7 node instances)"));
            }
            path.push(index);
            let node = nodes[index].clone();
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if !world.is_finite() {
                return Err(self.err(format!("nodes[{index}]: its transform is not finite")));
            }
            if let Some(mesh) = node.mesh() {
                self.mesh(&mesh, &world, index)?;
            }
            if let Some(camera) = node.camera() {
                self.camera(&camera, &world);
            }
            if let Some(light) = node.light() {
                self.light(&light, &world);
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child.index(), world, depth + 1));
            }
        }
        self.model.materials = std::mem::take(&mut self.materials);
        Ok(self.model)
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, world: &Mat4, node: usize) -> Result<()> {
        let mesh_name = mesh
            .name()
            .map_or_else(|| format!("meshes[{}]", mesh.index()), str::to_string);
        let linear = Mat3::from_mat4(*world);
        let normal_matrix = linear.inverse().transpose();
        let flips = linear.determinant() < 0.0;
        for prim in mesh.primitives() {
            let what = format!("meshes[{}].primitives[{}]", mesh.index(), prim.index());
            use gltf::mesh::Mode;
            let mode = prim.mode();
            if matches!(
                mode,
                Mode::Points | Mode::Lines | Mode::LineLoop | Mode::LineStrip
            ) {
                self.warn(format!("{what}: {mode:?} primitives are not rendered"));
                continue;
            }
            let Some(pos_acc) = prim.get(&gltf::Semantic::Positions) else {
                return Err(self.err(format!("{what} has no POSITION attribute")));
            };
            if pos_acc.view().is_none() && pos_acc.sparse().is_none() {
                self.warn(format!(
                    "{what}: POSITION has no data (compressed by an extension?); skipped"
                ));
                continue;
            }
            let pos = self.attribute(&pos_acc, 3, &format!("POSITION of {what}"))?;
            let n = pos.len() / 3;
            if n > u32::MAX as usize {
                return Err(self.err(format!("{what} has too many vertices")));
            }
            let mut positions: Vec<Vec3> = pos
                .chunks_exact(3)
                .map(|p| world.transform_point3(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)))
                .collect();
            if positions
                .iter()
                .any(|p| !p.is_finite() || p.abs().max_element() > 1e15)
            {
                return Err(self.err(format!(
                    "{what}: the transformed positions (node {node}) are out of range"
                )));
            }
            let mut normals: Vec<Vec3> = match prim.get(&gltf::Semantic::Normals) {
                Some(acc) if acc.count() == n => self
                    .attribute(&acc, 3, &format!("NORMAL of {what}"))?
                    .chunks_exact(3)
                    .map(|v| {
                        (normal_matrix * Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32))
                            .normalize_or_zero()
                    })
                    .collect(),
                Some(_) => {
                    self.warn(format!(
                        "{what}: NORMAL count differs from POSITION; ignored"
                    ));
                    Vec::new()
                }
                None => Vec::new(),
            };
            if normals.contains(&Vec3::ZERO) {
                normals.clear();
            }
            let uvs: Vec<Vec2> = match prim.get(&gltf::Semantic::TexCoords(0)) {
                Some(acc) if acc.count() == n => self
                    .attribute(&acc, 2, &format!("TEXCOORD_0 of {what}"))?
                    .chunks_exact(2)
                    .map(|v| Vec2::new(v[0] as f32, v[1] as f32))
                    .collect(),
                Some(_) => {
                    self.warn(format!(
                        "{what}: TEXCOORD_0 count differs from POSITION; ignored"
                    ));
                    Vec::new()
                }
                None => Vec::new(),
            };
            let order: Vec<u32> = match prim.indices() {
                Some(acc) => {
                    let (data, dims) = self.read_accessor(&acc, &format!("indices of {what}"))?;
                    if dims != 1 {
                        return Err(self.err(format!(
                            "accessors[{}] (indices of {what}) must be SCALAR",
                            acc.index()
                        )));
                    }
                    let mut out = Vec::with_capacity(data.len());
                    for (k, v) in data.into_iter().enumerate() {
                        if v.fract() != 0.0 || v < 0.0 || v >= n as f64 {
                            return Err(self.err(format!(
                                "accessors[{}] (indices of {what}): index {k} is {v}, but the \
                                 primitive has {n} vertices",
                                acc.index()
                            )));
                        }
                        out.push(v as u32);
                    }
                    out
                }
                None => (0..n as u32).collect(),
            };
            let mut indices: Vec<[u32; 3]> = match mode {
                Mode::TriangleStrip => (2..order.len())
                    .map(|k| {
                        if k % 2 == 0 {
                            [order[k - 2], order[k - 1], order[k]]
                        } else {
                            [order[k - 1], order[k - 2], order[k]]
                        }
                    })
                    .collect(),
                Mode::TriangleFan => (2..order.len())
                    .map(|k| [order[0], order[k - 1], order[k]])
                    .collect(),
                _ => order.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
            };
            if flips {
                for t in &mut indices {
                    t.swap(1, 2);
                }
            }
            indices.retain(|t| {
                let [a, b, c] = t.map(|i| positions[i as usize]);
                (b - a).cross(c - a).length_squared() > 0.0
            });
            if indices.is_empty() {
                continue;
            }
            positions.shrink_to_fit();
            let material = self.material(&prim.material())?;
            self.model.objects.push(ObjectDesc {
                name: format!("{mesh_name}/{}", prim.index()),
                shape: ShapeDesc::Mesh(MeshDesc {
                    positions,
                    normals,
                    uvs,
                    indices,
                }),
                material,
            });
        }
        Ok(())
    }

    fn camera(&mut self, camera: &gltf::Camera, world: &Mat4) {
        if self.model.camera.is_some() {
            return; // the first camera found is the one used
        }
        let gltf::camera::Projection::Perspective(p) = camera.projection() else {
            self.warn(format!(
                "cameras[{}] is orthographic; only perspective cameras are used",
                camera.index()
            ));
            return;
        };
        let aspect = p
            .aspect_ratio()
            .filter(|a| a.is_finite() && *a > 0.01 && *a < 100.0)
            .unwrap_or(16.0 / 9.0);
        let yfov = p.yfov();
        let fov_x = (2.0 * ((yfov * 0.5).tan() * aspect).atan()).to_degrees();
        let eye = world.transform_point3(Vec3::ZERO);
        let forward = world.transform_vector3(Vec3::NEG_Z).normalize_or_zero();
        let up = world.transform_vector3(Vec3::Y).normalize_or_zero();
        if !(fov_x > 0.0 && fov_x < 179.0) || forward == Vec3::ZERO || up == Vec3::ZERO {
            self.warn(format!(
                "cameras[{}] is degenerate (field of view or transform); not used",
                camera.index()
            ));
            return;
        }
        let width = 640u32;
        let height = ((width as f32 / aspect).round() as u32).clamp(1, 65536);
        self.model.camera = Some(CameraDesc {
            eye,
            look_at: eye + forward,
            up,
            fov_x_degrees: fov_x,
            width,
            height,
            ..Default::default()
        });
    }

    fn light(&mut self, light: &gltf::khr_lights_punctual::Light, world: &Mat4) {
        use gltf::khr_lights_punctual::Kind;
        let color = Color::from(light.color()).max(Color::ZERO) * light.intensity().max(0.0);
        let position = world.transform_point3(Vec3::ZERO);
        let direction = world.transform_vector3(Vec3::NEG_Z);
        let direction = direction.try_normalize().unwrap_or(Vec3::NEG_Z);
        if !color.is_finite() || !position.is_finite() {
            self.warn(format!("lights[{}] is not finite; not used", light.index()));
            return;
        }
        match light.kind() {
            Kind::Point => self.model.point_lights.push(PointLightDesc {
                position,
                intensity: color,
            }),
            Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => self.model.spot_lights.push(SpotLightDesc {
                position,
                direction,
                intensity: color,
                inner_angle: inner_cone_angle.max(0.0),
                outer_angle: outer_cone_angle.clamp(1e-4, std::f32::consts::FRAC_PI_2),
            }),
            Kind::Directional => self.model.directional_lights.push(DirectionalLightDesc {
                direction,
                irradiance: color,
            }),
        }
    }
}

/// A URI for messages: data URIs are cut short.
fn short(uri: &str) -> String {
    if uri.starts_with("data:") {
        let head: String = uri.chars().take(40).collect();
        format!("{head}...")
    } else {
        uri.to_string()
    }
}

/// The bytes a glTF URI names: a data URI or a file relative to `dir`.
fn read_uri(uri: &str, dir: &Path) -> std::result::Result<Vec<u8>, String> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let Some((meta, data)) = rest.split_once(',') else {
            return Err("a data URI without a comma".into());
        };
        return if meta.ends_with(";base64") {
            base64_decode(data).ok_or_else(|| "the data URI is not valid base64".into())
        } else {
            Ok(percent_decode(data))
        };
    }
    if let Some((scheme, _)) = uri.split_once("://") {
        return Err(format!(
            "only data URIs and relative file paths can be read, not {scheme}:// URIs"
        ));
    }
    let decoded = percent_decode(uri);
    let name = String::from_utf8_lossy(&decoded).into_owned();
    let file = dir.join(name);
    crate::files::read_input_file(&file).map_err(|e| format!("cannot read {}: {e}", file.display()))
}

fn percent_decode(s: &str) -> Vec<u8> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push(h * 16 + l);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    out
}

fn hex(c: u8) -> Option<u8> {
    match c {
        b'0'..=b'9' => Some(c - b'0'),
        b'a'..=b'f' => Some(c - b'a' + 10),
        b'A'..=b'F' => Some(c - b'A' + 10),
        _ => None,
    }
}

/// Standard base64 (padding optional, whitespace skipped).
pub fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let mut out = Vec::with_capacity(s.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            b' ' | b'\n' | b'\r' | b'\t' => continue,
            _ => return None,
        };
        acc = (acc << 6) | v as u32;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_round_trip() {
        assert_eq!(base64_decode("aGVsbG8=").unwrap(), b"hello");
        assert_eq!(base64_decode("aGVsbG8").unwrap(), b"hello");
        assert_eq!(base64_decode("AAECAw==").unwrap(), [0, 1, 2, 3]);
        assert!(base64_decode("a$").is_none());
        assert_eq!(percent_decode("a%20b.bin"), b"a b.bin");
    }

    #[test]
    fn exponent_of_roughness() {
        assert_eq!(phong_exponent(1.0), 0.0);
        // roughness 0.5: alpha = 0.25, n = 2 / 0.0625 - 2 = 30.
        assert!((phong_exponent(0.5) - 30.0).abs() < 1e-3);
        assert_eq!(phong_exponent(0.0), MAX_EXPONENT);
    }
}
