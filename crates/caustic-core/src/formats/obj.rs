//! Wavefront OBJ (+ MTL) loading into [`MeshDesc`]es, through `tobj`.
//!
//! The text is checked line by line before `tobj` sees it, so that every problem is a
//! [`Diagnostic`] naming the OBJ (or MTL) file and the line and column of the bad token, and
//! so that no input can make `tobj` panic. Faces are triangulated as fans; vertices are
//! single-indexed, so normals and texture coordinates line up with positions. CRLF line
//! ends, tabs and trailing comments are accepted. Vertex colours, points (`p`), polylines
//! (`l`), smoothing groups and free-form geometry are ignored.
//!
//! MTL materials are mapped onto caustic's materials as `docs/import.md` describes: `Kd`,
//! `Ks`, `Ns`, `Ni`, `d`/`Tr`, `Tf`, `illum` and `Ke` choose and parameterise a diffuse,
//! plastic, glossy, mirror or glass material; `map_Kd` is a base-colour texture, `map_Ke`
//! an emission texture and `map_d` an alpha-mask cut-out. Texture coordinates are flipped
//! in v (OBJ's v points up the image; caustic's, like glTF's, down).
//!
//! Strict by default (scene files): a missing MTL or texture file or an undefined `usemtl`
//! is an error. With [`ObjOptions::lenient`] (models rendered directly) each is a warning in
//! [`ObjData::warnings`] and the material falls back (to [`fallback_material`](super::model::fallback_material) or to no
//! texture).

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;

use crate::desc::MeshDesc;
use crate::files::read_input_file;
use crate::material::{Bsdf, Material};
use crate::texture::{AlphaMask, ImageData, MaterialTextures, Texture, Wrap};
use crate::{Color, Diagnostic, Error, Result, Vec2, Vec3};

/// How to read an OBJ file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ObjOptions {
    /// Read the `mtllib` files and map their materials; otherwise `mtllib` and `usemtl`
    /// are ignored.
    pub materials: bool,
    /// Missing MTL or texture files, undecodable textures, undefined `usemtl` names and
    /// out-of-range colours are warnings (with a fallback) rather than errors.
    pub lenient: bool,
}

/// The Phong exponent of an MTL material without `Ns`.
pub const DEFAULT_MTL_EXPONENT: f32 = 10.0;

/// The albedo of an MTL material without `Kd`.
pub const DEFAULT_MTL_ALBEDO: f32 = 0.8;

/// One group of triangles of an OBJ file (one `o`/`g` group and `usemtl` run).
#[derive(Debug, Clone, PartialEq)]
pub struct ObjMesh {
    /// The group's name in the OBJ file (`unnamed_object` when it has none).
    pub name: String,
    /// The triangles. Normals are unit length or empty (empty when some were missing or
    /// zero); uvs are empty unless every vertex has one. Zero-area triangles are dropped.
    pub mesh: MeshDesc,
    /// Index into [`ObjData::materials`], when the group has a known `usemtl`.
    pub material: Option<usize>,
}

/// What an OBJ file holds: its meshes and the materials of its MTL libraries.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ObjData {
    /// The groups that have at least one triangle.
    pub meshes: Vec<ObjMesh>,
    /// MTL materials (mapped as `docs/import.md` says), named `file.obj/name`.
    /// Empty unless materials were asked for.
    pub materials: Vec<Material>,
    /// What lenient reading let pass (missing files, unknown materials), one line each.
    pub warnings: Vec<String>,
}

/// Reads and parses the OBJ file at `path`. With `load_materials`, its `mtllib` files are
/// read too (relative to the OBJ file) and every `usemtl` must name one of their materials;
/// without, `mtllib` and `usemtl` are ignored.
pub fn load_obj(path: &Path, load_materials: bool) -> Result<ObjData> {
    let options = ObjOptions {
        materials: load_materials,
        lenient: false,
    };
    load_obj_with(path, &options)
}

/// Reads and parses the OBJ file at `path` with `options`.
pub fn load_obj_with(path: &Path, options: &ObjOptions) -> Result<ObjData> {
    let bytes = read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the OBJ file: {e}")))?;
    parse_obj_with(&bytes, path, options)
}

/// Parses OBJ data read from `path` (used in messages and to find `mtllib` files); see
/// [`load_obj`].
pub fn parse_obj(bytes: &[u8], path: &Path, load_materials: bool) -> Result<ObjData> {
    let options = ObjOptions {
        materials: load_materials,
        lenient: false,
    };
    parse_obj_with(bytes, path, &options)
}

/// Parses OBJ data read from `path` with `options`; see [`load_obj_with`].
pub fn parse_obj_with(bytes: &[u8], path: &Path, options: &ObjOptions) -> Result<ObjData> {
    let load_materials = options.materials;
    let lenient = options.lenient;
    let text = utf8(bytes, path, "OBJ")?;
    let scan = scan_obj(text, path)?;
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();

    // tobj asks for each `mtllib` in file order; answer from our own scan so that the
    // line of a missing or bad library is known.
    let failure: RefCell<Option<Error>> = RefCell::new(None);
    let calls = RefCell::new(0usize);
    let mtl_infos: RefCell<Vec<MtlInfo>> = RefCell::new(Vec::new());
    let warnings: RefCell<Vec<String>> = RefCell::new(Vec::new());
    let loader = |_: &Path| -> tobj::MTLLoadResult {
        let index = {
            let mut c = calls.borrow_mut();
            *c += 1;
            *c - 1
        };
        let lib = scan.mtllibs.get(index);
        let Some(lib) = lib.filter(|_| load_materials && failure.borrow().is_none()) else {
            return Ok((Vec::new(), Default::default()));
        };
        match load_mtl_libs(&dir, lib, text, path) {
            Ok((materials, infos)) => {
                let map = materials
                    .iter()
                    .enumerate()
                    .map(|(i, m)| (m.name.clone(), i))
                    .collect();
                mtl_infos.borrow_mut().extend(infos);
                Ok((materials, map))
            }
            Err(Error::Input(d)) if lenient && d.message.starts_with("cannot read the MTL") => {
                warnings.borrow_mut().push(format!(
                    "{}: {}; its materials fall back to grey diffuse",
                    location(&d),
                    d.message
                ));
                Ok((Vec::new(), Default::default()))
            }
            Err(e) => {
                *failure.borrow_mut() = Some(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    };
    // tobj's `merging` and `reordering` features add fields: keep the update for them.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // The scan rules out everything known to make tobj fail or panic; this is a last guard.
    let loaded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut scan.clean.as_bytes(), &options, loader)
    }));
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    let (models, materials) = match loaded {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            let msg = format!("cannot load the OBJ file: {e}");
            return Err(Diagnostic::whole_file(path, msg).into());
        }
        Err(_) => {
            let msg = "cannot load the OBJ file (malformed)";
            return Err(Diagnostic::whole_file(path, msg).into());
        }
    };

    let mut data = ObjData {
        warnings: warnings.into_inner(),
        ..Default::default()
    };
    if load_materials {
        let materials = materials.unwrap_or_default();
        let infos = mtl_infos.into_inner();
        let mut images = HashMap::new();
        for (i, m) in materials.iter().enumerate() {
            let mut convert = MaterialConversion {
                info: infos.get(i),
                obj_path: path,
                lenient,
                images: &mut images,
                warnings: &mut data.warnings,
            };
            let material = convert.material(m)?;
            data.materials.push(material);
        }
        let mut reported = Vec::new();
        for (name, offset) in &scan.usemtl {
            if !materials.iter().any(|m| &m.name == name) {
                let msg = if scan.mtllibs.is_empty() {
                    format!("`usemtl {name}`, but the file has no `mtllib` to define it")
                } else {
                    format!("material `{name}` is not defined in this file's MTL libraries")
                };
                let d = Diagnostic::at_offset(path, text, *offset, msg);
                if !lenient {
                    return Err(d.into());
                }
                if !reported.contains(name) {
                    reported.push(name.clone());
                    data.warnings.push(format!(
                        "{}: {}; its faces use the fallback grey diffuse material",
                        location(&d),
                        d.message
                    ));
                }
            }
        }
    }

    for model in models {
        let mesh = convert_mesh(&model.mesh);
        if mesh.indices.is_empty() {
            continue;
        }
        data.meshes.push(ObjMesh {
            name: model.name,
            mesh,
            material: model.mesh.material_id.filter(|_| load_materials),
        });
    }
    if data.meshes.is_empty() {
        let msg = "the OBJ file has no faces (with non-zero area)";
        return Err(Diagnostic::whole_file(path, msg).into());
    }
    Ok(data)
}

fn utf8<'a>(bytes: &'a [u8], path: &Path, what: &str) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        // The line and column of the first bad byte; the line itself cannot be shown.
        let at = e.valid_up_to();
        let valid = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let msg = format!("the {what} file is not UTF-8 text");
        let mut d = Diagnostic::at_offset(path, valid, at, msg);
        d.source_line = None;
        d.into()
    })
}

fn convert_mesh(m: &tobj::Mesh) -> MeshDesc {
    let positions: Vec<Vec3> = m
        .positions
        .chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    let n = positions.len();
    let mut normals: Vec<Vec3> = m
        .normals
        .chunks_exact(3)
        .map(|p| Vec3::new(p[0], p[1], p[2]).normalize_or_zero())
        .collect();
    if normals.len() != n || normals.contains(&Vec3::ZERO) {
        normals.clear();
    }
    let mut uvs: Vec<Vec2> = m
        .texcoords
        .chunks_exact(2)
        .map(|p| Vec2::new(p[0], 1.0 - p[1]))
        .collect();
    if uvs.len() != n {
        uvs.clear();
    }
    let indices = m
        .indices
        .chunks_exact(3)
        .map(|t| [t[0], t[1], t[2]])
        .filter(|t| {
            let [a, b, c] = t.map(|i| positions.get(i as usize).copied());
            match (a, b, c) {
                (Some(a), Some(b), Some(c)) => (b - a).cross(c - a).length_squared() > 0.0,
                _ => false,
            }
        })
        .collect();
    MeshDesc {
        positions,
        normals,
        uvs,
        indices,
    }
}

// ---------------------------------------------------------------------------------------
// The OBJ scan: every check that tobj would fail on (or panic on) without a line number,
// and a clean copy of the text for tobj: no comments, no `\r`, no vertex colours, no
// polylines, single spaces.

#[derive(Default)]
struct ObjScan {
    /// The `mtllib` lines: the names and the byte offset of the first name.
    mtllibs: Vec<(String, usize)>,
    /// The `usemtl` names and their byte offsets.
    usemtl: Vec<(String, usize)>,
    /// The text tobj parses, line for line.
    clean: String,
}

/// Lines of `text` with the byte offset where each starts, `\r` and comments removed.
fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    let mut start = 0;
    text.split('\n').map(move |raw| {
        let at = start;
        start += raw.len() + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        let line = line.find('#').map_or(line, |i| &line[..i]);
        (at, line)
    })
}

/// One line split into its keyword and arguments, with absolute byte offsets.
struct Line<'a> {
    at: usize,
    text: &'a str,
    keyword: &'a str,
    keyword_at: usize,
    args: Vec<(usize, &'a str)>,
}

impl<'a> Line<'a> {
    fn split(at: usize, text: &'a str) -> Option<Self> {
        let mut toks = text
            .split_whitespace()
            .map(|t| (at + (t.as_ptr() as usize - text.as_ptr() as usize), t));
        let (keyword_at, keyword) = toks.next()?;
        Some(Line {
            at,
            text,
            keyword,
            keyword_at,
            args: toks.collect(),
        })
    }

    /// The rest of the line after the keyword, trimmed (names may hold spaces), and its
    /// offset.
    fn rest(&self) -> (usize, &'a str) {
        let after = &self.text[self.keyword_at - self.at + self.keyword.len()..];
        let trimmed = after.trim_start();
        let offset = self.at + (self.text.len() - trimmed.len());
        (offset, trimmed.trim_end())
    }

    fn end(&self) -> usize {
        self.at + self.text.len()
    }
}

fn scan_obj(text: &str, path: &Path) -> Result<ObjScan> {
    let mut scan = ObjScan {
        clean: String::with_capacity(text.len()),
        ..Default::default()
    };
    let (mut nv, mut nvt, mut nvn) = (0usize, 0usize, 0usize);
    let err =
        |at: usize, msg: String| -> Error { Diagnostic::at_offset(path, text, at, msg).into() };
    for (line_at, raw) in lines(text) {
        let Some(line) = Line::split(line_at, raw) else {
            scan.clean.push('\n');
            continue;
        };
        let args = &line.args;
        let mut keep = args.len();
        match line.keyword {
            "v" => {
                if !matches!(args.len(), 3 | 4 | 6) {
                    let msg = format!(
                        "a vertex has {} numbers; expected `v x y z`, `v x y z w` or `v x y z r g b`",
                        args.len()
                    );
                    return Err(err(line.keyword_at, msg));
                }
                let xyz = numbers(&args[..3], &err)?;
                if args.len() == 4 {
                    let w = numbers(&args[3..], &err)?[0];
                    if w == 0.0 || xyz.iter().any(|c| !(c / w).is_finite()) {
                        let msg = "the vertex weight w must be non-zero".to_string();
                        return Err(err(args[3].0, msg));
                    }
                } else {
                    keep = 3; // vertex colours are not used
                }
                nv += 1;
            }
            "vt" => {
                if args.len() < 2 {
                    let msg = "expected a texture coordinate `vt u v`".to_string();
                    return Err(err(line.keyword_at, msg));
                }
                numbers(&args[..2], &err)?;
                keep = 2;
                nvt += 1;
            }
            "vn" => {
                if args.len() != 3 {
                    return Err(err(line.keyword_at, "expected a normal `vn x y z`".into()));
                }
                numbers(args, &err)?;
                nvn += 1;
            }
            "f" => {
                if args.len() < 3 {
                    let msg = format!(
                        "a face needs at least 3 vertices, this one has {}",
                        args.len()
                    );
                    return Err(err(line.keyword_at, msg));
                }
                for &(at, t) in args {
                    check_face_vertex(t, at, [nv, nvt, nvn], &err)?;
                }
            }
            "mtllib" | "usemtl" | "o" | "g" => {
                let (at, name) = line.rest();
                if name.is_empty() && matches!(line.keyword, "mtllib" | "usemtl") {
                    return Err(err(line.end(), format!("`{}` needs a name", line.keyword)));
                }
                match line.keyword {
                    "mtllib" => scan.mtllibs.push((name.to_string(), at)),
                    "usemtl" => scan.usemtl.push((name.to_string(), at)),
                    _ => {}
                }
                scan.clean.push_str(line.keyword);
                scan.clean.push(' ');
                scan.clean
                    .push_str(if name.is_empty() { "unnamed" } else { name });
                scan.clean.push('\n');
                continue;
            }
            // Everything else (`l`, `p`, `s`, curves, ...) is left out.
            _ => keep = usize::MAX,
        }
        if keep != usize::MAX {
            scan.clean.push_str(line.keyword);
            for (_, t) in &args[..keep] {
                scan.clean.push(' ');
                scan.clean.push_str(t);
            }
        }
        scan.clean.push('\n');
    }
    Ok(scan)
}

fn numbers(args: &[(usize, &str)], err: &impl Fn(usize, String) -> Error) -> Result<Vec<f32>> {
    args.iter()
        .map(|&(at, t)| match t.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(err(at, format!("expected a finite number, found `{t}`"))),
            Err(_) => Err(err(at, format!("expected a number, found `{t}`"))),
        })
        .collect()
}

/// Checks one `v`, `v/vt`, `v//vn` or `v/vt/vn` of a face against the counts so far.
fn check_face_vertex(
    token: &str,
    at: usize,
    counts: [usize; 3],
    err: &impl Fn(usize, String) -> Error,
) -> Result<()> {
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    const KW: [&str; 3] = ["v", "vt", "vn"];
    let parts: Vec<&str> = token.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        let msg = format!("bad face vertex `{token}`; expected `v`, `v/vt`, `v//vn` or `v/vt/vn`");
        return Err(err(at, msg));
    }
    for (i, part) in parts.iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        let Ok(index) = part.parse::<i64>() else {
            let msg = format!("bad face vertex `{token}`: `{part}` is not an index");
            return Err(err(at, msg));
        };
        let count = counts[i] as u64;
        if index == 0 || index.unsigned_abs() > count {
            let msg = format!(
                "{} index {index} is out of range: {count} `{}` line(s) come before this face{}",
                WHAT[i],
                KW[i],
                if index == 0 {
                    " (indices start at 1)"
                } else {
                    ""
                }
            );
            return Err(err(at, msg));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// MTL libraries.

/// Where a material's `newmtl`, `Kd` and `Ke` are, for messages.
#[derive(Clone)]
struct MtlInfo {
    source: Rc<(PathBuf, String)>,
    newmtl_at: usize,
    kd_at: Option<usize>,
    ke_at: Option<usize>,
}

/// Loads the library (or libraries, when the name is a list) of one `mtllib` line.
fn load_mtl_libs(
    dir: &Path,
    (name, at): &(String, usize),
    obj_text: &str,
    obj_path: &Path,
) -> Result<(Vec<tobj::Material>, Vec<MtlInfo>)> {
    let whole = dir.join(name);
    let files: Vec<PathBuf> = if whole.is_file() || !name.contains(char::is_whitespace) {
        vec![whole]
    } else {
        name.split_whitespace().map(|n| dir.join(n)).collect()
    };
    let mut materials = Vec::new();
    let mut infos = Vec::new();
    for file in files {
        let bytes = read_input_file(&file).map_err(|e| {
            let msg = format!("cannot read the MTL file {}: {e}", file.display());
            Diagnostic::at_offset(obj_path, obj_text, *at, msg)
        })?;
        let text = utf8(&bytes, &file, "MTL")?;
        let source = Rc::new((file.clone(), text.to_string()));
        let (file_infos, clean) = scan_mtl(&source)?;
        let loaded = std::panic::catch_unwind(|| tobj::load_mtl_buf(&mut clean.as_bytes()));
        let mats = match loaded {
            Ok(Ok((mats, _))) if mats.len() == file_infos.len() => mats,
            Ok(Err(e)) => {
                let msg = format!("cannot load the MTL file: {e}");
                return Err(Diagnostic::whole_file(&file, msg).into());
            }
            _ => return Err(Diagnostic::whole_file(&file, "cannot load the MTL file").into()),
        };
        materials.extend(mats);
        infos.extend(file_infos);
    }
    Ok((materials, infos))
}

/// Checks an MTL file; returns where each material is, and a clean copy for tobj.
fn scan_mtl(source: &Rc<(PathBuf, String)>) -> Result<(Vec<MtlInfo>, String)> {
    let (path, text) = (&source.0, source.1.as_str());
    let err =
        |at: usize, msg: String| -> Error { Diagnostic::at_offset(path, text, at, msg).into() };
    let mut infos: Vec<MtlInfo> = Vec::new();
    let mut clean = String::with_capacity(text.len());
    for (line_at, raw) in lines(text) {
        if let Some(line) = Line::split(line_at, raw) {
            let (kw, kw_at, args) = (line.keyword, line.keyword_at, &line.args);
            match kw {
                "newmtl" => {
                    if args.is_empty() {
                        return Err(err(kw_at, "`newmtl` needs a name".into()));
                    }
                    infos.push(MtlInfo {
                        source: source.clone(),
                        newmtl_at: kw_at,
                        kd_at: None,
                        ke_at: None,
                    });
                }
                "Ka" | "Kd" | "Ks" | "Ke" => {
                    if args.len() < 3 {
                        return Err(err(kw_at, format!("expected three numbers `{kw} r g b`")));
                    }
                    numbers(&args[..3], &err)?;
                    match (infos.last_mut(), kw) {
                        (Some(info), "Kd") => info.kd_at = Some(kw_at),
                        (Some(info), "Ke") => info.ke_at = Some(kw_at),
                        _ => {}
                    }
                }
                "Tf" => {
                    if !matches!(args.len(), 1 | 3) {
                        return Err(err(kw_at, "expected `Tf r g b` (or `Tf x`)".into()));
                    }
                    numbers(args, &err)?;
                }
                "Ns" | "Ni" | "d" | "Tr" => {
                    if args.is_empty() {
                        return Err(err(kw_at, format!("expected a number after `{kw}`")));
                    }
                    numbers(&args[..1], &err)?;
                }
                "illum" if args.first().is_none_or(|(_, t)| t.parse::<u8>().is_err()) => {
                    let msg = "expected an illumination model number after `illum`";
                    return Err(err(kw_at, msg.into()));
                }
                k if (k.starts_with("map_") || k == "bump") && args.is_empty() => {
                    return Err(err(kw_at, format!("`{kw}` needs a file name")));
                }
                _ => {}
            }
            clean.push_str(kw);
            clean.push(' ');
            clean.push_str(line.rest().1);
        }
        clean.push('\n');
    }
    Ok((infos, clean))
}

/// Where a diagnostic points, as `file:line:column`, for warnings.
fn location(d: &Diagnostic) -> String {
    if d.line > 0 {
        format!("{}:{}:{}", d.file.display(), d.line, d.column)
    } else {
        d.file.display().to_string()
    }
}

/// The state of turning MTL materials into caustic materials.
struct MaterialConversion<'a> {
    info: Option<&'a MtlInfo>,
    obj_path: &'a Path,
    lenient: bool,
    /// Images decoded so far, by path: each is decoded once.
    images: &'a mut HashMap<PathBuf, Arc<ImageData>>,
    warnings: &'a mut Vec<String>,
}

impl MaterialConversion<'_> {
    fn error(&self, at: Option<usize>, msg: String) -> Error {
        match self.info {
            Some(info) => {
                let at = at.unwrap_or(info.newmtl_at);
                Diagnostic::at_offset(&info.source.0, &info.source.1, at, msg).into()
            }
            None => Diagnostic::whole_file(self.obj_path, msg).into(),
        }
    }

    /// A colour that must be in [0, 1]: an error, or clamped with a warning when lenient.
    fn unit(&mut self, c: Color, what: &str, name: &str, at: Option<usize>) -> Result<Color> {
        if c.min_element() >= 0.0 && c.max_element() <= 1.0 {
            return Ok(c);
        }
        let msg = format!("material `{name}`: {what} must be in [0, 1] per channel");
        if !self.lenient {
            return Err(self.error(at, msg));
        }
        self.warnings.push(format!("{msg}; clamped"));
        Ok(c.clamp(Color::ZERO, Color::ONE))
    }

    /// The texture of a `map_*` statement, resolved against the MTL file's folder.
    fn texture(&mut self, spec: &str, srgb: bool, name: &str) -> Result<Option<Arc<Texture>>> {
        let dir = match self.info {
            Some(info) => info
                .source
                .0
                .parent()
                .unwrap_or(Path::new(""))
                .to_path_buf(),
            None => self
                .obj_path
                .parent()
                .unwrap_or(Path::new(""))
                .to_path_buf(),
        };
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
                    let msg = format!("material `{name}`: texture {}: {why}", file.display());
                    if !self.lenient {
                        return Err(self.error(None, msg));
                    }
                    self.warnings
                        .push(format!("{msg}; the material is used without it"));
                    return Ok(None);
                }
            },
        };
        Ok(Some(Arc::new(Texture::new(image, srgb, [Wrap::Repeat; 2]))))
    }

    /// Maps one MTL material (see `docs/import.md`).
    fn material(&mut self, m: &tobj::Material) -> Result<Material> {
        let name = m.name.as_str();
        let kd_at = self.info.and_then(|i| i.kd_at);
        let ke_at = self.info.and_then(|i| i.ke_at);
        let textured = m.diffuse_texture.is_some();
        let default_kd = if textured { 1.0 } else { DEFAULT_MTL_ALBEDO };
        let kd = m.diffuse.map_or(Color::splat(default_kd), Color::from);
        let kd = self.unit(kd, "Kd (diffuse albedo)", name, kd_at)?;
        let ks = m.specular.map_or(Color::ZERO, Color::from);
        let ks = self.unit(ks, "Ks (specular reflectance)", name, None)?;
        let ns = m.shininess.unwrap_or(DEFAULT_MTL_EXPONENT).max(0.0);
        let ni = m.optical_density.filter(|n| *n > 0.0).unwrap_or(1.5);
        let param = |k: &str| -> Option<Vec<f32>> {
            m.unknown_param.get(k).map(|v| {
                v.split_whitespace()
                    .filter_map(|t| t.parse::<f32>().ok())
                    .collect()
            })
        };
        let tr = param("Tr").and_then(|v| v.first().copied());
        let d = m
            .dissolve
            .or(tr.map(|t| 1.0 - t))
            .unwrap_or(1.0)
            .clamp(0.0, 1.0);
        let tf = param("Tf").map(|v| match v.as_slice() {
            [x] => Color::splat(*x),
            [r, g, b] => Color::new(*r, *g, *b),
            _ => Color::ONE,
        });
        let ke = m.emissive.map_or(Color::ZERO, Color::from);
        let ke_map = m.unknown_param.get("map_Ke").filter(|s| !s.is_empty());
        let ke = if ke == Color::ZERO && ke_map.is_some() && m.emissive.is_none() {
            Color::ONE
        } else {
            ke
        };
        if ke.min_element() < 0.0 || !ke.is_finite() {
            let msg = format!("material `{name}`: Ke (emission) must not be negative");
            return Err(self.error(ke_at, msg));
        }
        let illum = m.illumination_model;
        let has_mask = m.dissolve_texture.is_some();

        let bsdf = match illum {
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
        if let Some(spec) = &m.diffuse_texture {
            textures.base_color = self.texture(spec, true, name)?;
        }
        if let Some(spec) = ke_map {
            textures.emission = self.texture(spec, true, name)?;
        }
        if let Some(spec) = &m.dissolve_texture
            && let Some(t) = self.texture(spec, false, name)?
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
        })
    }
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
