//! glTF 2.0 import (`.gltf` with embedded or external buffers, `.glb`) into a [`Model`].
//!
//! The `gltf` crate parses and validates the JSON and decodes accessor data; buffers,
//! images and accessors are checked here, every offset and length, so that a malformed file
//! is an [`Error::Input`] naming the part at fault (`accessors[3]`, `buffers[0]`, ...) and
//! never a panic. What is read: the default scene's node hierarchy with its transforms,
//! triangle meshes (indexed or not, strips and fans too, several primitives each),
//! perspective cameras, KHR_lights_punctual lights, and metallic-roughness materials with
//! base colour and emissive textures and alpha masks, mapped as `docs/import.md` describes.
//! An extension caustic does not support is a warning naming it.
//!
//! The parts: `uri` (data URIs and relative paths), `buffers`, `accessors`, `materials`
//! (with images and textures), `nodes` (the hierarchy), `mesh` (primitives), `cameras` and
//! `lights`, each an `impl` block of the one importer.

mod accessors;
mod buffers;
mod cameras;
mod lights;
mod materials;
mod mesh;
mod nodes;
mod uri;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::model::Model;
use crate::material::Material;
use crate::texture::ImageData;
use crate::{Diagnostic, Error, Result};
pub use uri::base64_decode;

/// Extensions whose content caustic reads.
pub const SUPPORTED_EXTENSIONS: [&str; 6] = [
    "KHR_lights_punctual",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_materials_emissive_strength",
    "KHR_materials_volume",
    "KHR_texture_transform",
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
    // A last guard around the `gltf` crate's parsing and validation, which index some
    // arrays unchecked (see `Importer::new`); caustic's own reading checks every offset.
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

/// One import: the document, its buffers, and what has been read of it so far. Each part
/// of the format is read by an `impl` block in its own file.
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
        let gltf = parse(bytes, path)?;
        check_positions(gltf.document.as_json(), path)?;
        let gltf = validated(gltf, bytes, path)?;
        let mut model = Model::default();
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
}

/// The glTF or GLB file's JSON, read without validation.
fn parse(bytes: &[u8], path: &Path) -> Result<gltf::Gltf> {
    if bytes.is_empty() {
        return Err(whole(path, "the glTF file is empty"));
    }
    gltf::Gltf::from_slice_without_validation(bytes).map_err(|e| {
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
    })
}

/// The validator indexes POSITION accessors unchecked: those are checked first.
fn check_positions(root: &gltf::json::Root, path: &Path) -> Result<()> {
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
    Ok(())
}

/// The document, validated by the gltf crate (`Document::from_json`: calling
/// `Validate::validate` here would compile the validation of the whole schema again, in
/// this crate and at its optimisation level, 40 % of its release build). Problems caustic
/// can live with pass: unsupported extensions (warned about by the importer) and POSITION
/// accessors without min/max (which nothing here needs).
fn validated(gltf: gltf::Gltf, bytes: &[u8], path: &Path) -> Result<gltf::Gltf> {
    let gltf::Gltf { document, blob } = gltf;
    let errors = match gltf::Document::from_json(document.into_json()) {
        Ok(document) => return Ok(gltf::Gltf { document, blob }),
        Err(gltf::Error::Validation(errors)) => errors,
        Err(other) => return Err(whole(path, format!("invalid glTF: {other}"))),
    };
    let problems: Vec<(String, _)> = errors
        .into_iter()
        .map(|(p, e)| (p.to_string(), e))
        .filter(|(p, e)| {
            !(matches!(e, gltf::json::validation::Error::Unsupported)
                || p.ends_with("[\"POSITION\"].min")
                || p.ends_with("[\"POSITION\"].max"))
        })
        .collect();
    if let Some((p, e)) = problems.first() {
        let more = if problems.len() > 1 {
            format!(" (and {} more problems)", problems.len() - 1)
        } else {
            String::new()
        };
        return Err(whole(path, format!("invalid glTF: {p}: {e}{more}")));
    }
    // Only problems caustic lives with; the validation consumed the document, so read it
    // again (rare: only such files pay for it).
    parse(bytes, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponent_of_roughness() {
        assert_eq!(phong_exponent(1.0), 0.0);
        // roughness 0.5: alpha = 0.25, n = 2 / 0.0625 - 2 = 30.
        assert!((phong_exponent(0.5) - 30.0).abs() < 1e-3);
        assert_eq!(phong_exponent(0.0), MAX_EXPONENT);
    }
}
