//! Wavefront OBJ (+ MTL) loading into [`MeshDesc`]es.
//!
//! One parser reads the text line by line, so that every problem is a [`Diagnostic`]
//! naming the OBJ (or MTL) file and the line and column of the bad token, and no input can
//! make it panic: `text` splits lines, `scanner` reads the OBJ statements, `mtl` the MTL
//! libraries, `material` maps MTL materials onto caustic's, and `mesh` assembles the faces
//! into meshes. Faces are triangulated as fans; vertices are single-indexed, so
//! normals and texture coordinates line up with positions. CRLF line ends, tabs and
//! trailing comments are accepted. Vertex colours, points (`p`), polylines (`l`),
//! smoothing groups and free-form geometry are ignored.
//!
//! MTL materials are mapped as `docs/import.md` describes. Texture coordinates are flipped
//! in v (OBJ's v points up the image; caustic's, like glTF's, down).
//!
//! Strict by default (scene files): a missing MTL or texture file or an undefined `usemtl`
//! is an error. With [`ObjOptions::lenient`] (models rendered directly) each is a warning in
//! [`ObjData::warnings`] and the material falls back (to [`fallback_material`](super::model::fallback_material) or to no
//! texture).

mod material;
mod mesh;
mod mtl;
mod scanner;
mod text;

use std::collections::HashMap;
use std::path::Path;

use crate::desc::MeshDesc;
use crate::files::read_input_file;
use crate::material::Material;
use crate::{Diagnostic, Error, Result};
use material::MaterialConversion;
use text::{location, utf8};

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
    load_obj_with(path, &strict(load_materials))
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
    parse_obj_with(bytes, path, &strict(load_materials))
}

fn strict(materials: bool) -> ObjOptions {
    ObjOptions {
        materials,
        lenient: false,
    }
}

/// Parses OBJ data read from `path` with `options`; see [`load_obj_with`].
///
/// Problems are reported in this order: the first in the OBJ text, then the first in the
/// MTL libraries (in `mtllib` order), then in the materials, then an undefined `usemtl`.
pub fn parse_obj_with(bytes: &[u8], path: &Path, options: &ObjOptions) -> Result<ObjData> {
    let text = utf8(bytes, path, "OBJ")?;
    from_scan(scanner::scan(text, path)?, text, path, options)
}

/// The rest of [`parse_obj_with`] after the OBJ statements of `text` are scanned.
fn from_scan(
    scan: scanner::ObjScan,
    text: &str,
    path: &Path,
    options: &ObjOptions,
) -> Result<ObjData> {
    let dir = path.parent().unwrap_or(Path::new(""));
    let mut data = ObjData::default();

    // The materials of each `mtllib` line: none when materials are not read or (lenient)
    // the library cannot be read.
    let mut libraries = Vec::with_capacity(scan.mtllibs.len());
    for lib in scan.mtllibs.iter().filter(|_| options.materials) {
        let materials = match mtl::load_libraries(dir, lib, text, path) {
            Ok(materials) => materials,
            Err(Error::Input(d))
                if options.lenient && d.message.starts_with("cannot read the MTL") =>
            {
                data.warnings.push(format!(
                    "{}: {}; its materials fall back to grey diffuse",
                    location(&d),
                    d.message
                ));
                Vec::new()
            }
            Err(e) => return Err(e),
        };
        libraries.push(materials);
    }
    libraries.resize_with(scan.mtllibs.len(), Vec::new);

    let mut convert = MaterialConversion {
        obj_path: path,
        lenient: options.lenient,
        images: HashMap::new(),
        warnings: &mut data.warnings,
    };
    for m in libraries.iter().flatten() {
        let material = convert.material(m)?;
        data.materials.push(material);
    }
    let names: Vec<Vec<&str>> = libraries
        .iter()
        .map(|lib| lib.iter().map(|m| m.name.as_str()).collect())
        .collect();
    if options.materials {
        check_usemtl(
            &scan,
            &names,
            text,
            path,
            options.lenient,
            &mut data.warnings,
        )?;
    }

    data.meshes = mesh::assemble(&scan, &names, path)?;
    if data.meshes.is_empty() {
        let msg = "the OBJ file has no faces (with non-zero area)";
        return Err(Diagnostic::whole_file(path, msg).into());
    }
    Ok(data)
}

/// Checks that every `usemtl` names a material of the file's libraries: an error, or
/// (lenient) one warning per undefined name.
fn check_usemtl(
    scan: &scanner::ObjScan,
    names: &[Vec<&str>],
    text: &str,
    path: &Path,
    lenient: bool,
    warnings: &mut Vec<String>,
) -> Result<()> {
    let mut reported = Vec::new();
    for (name, offset) in &scan.usemtl {
        if names.iter().flatten().any(|m| m == name) {
            continue;
        }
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
            warnings.push(format!(
                "{}: {}; its faces use the fallback grey diffuse material",
                location(&d),
                d.message
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The file parsed with the text cut into pieces of `chunk` bytes.
    fn parse_in_chunks(text: &str, chunk: usize) -> Result<ObjData> {
        let path = Path::new("chunks.obj");
        let scan = scanner::scan_in_chunks(text, path, chunk)?;
        from_scan(scan, text, path, &strict(false))
    }

    /// Every piece size from one byte (a piece per line) to the whole file gives what
    /// one pass gives.
    fn assert_same_in_chunks(text: &str) -> Result<ObjData> {
        let whole = parse_in_chunks(text, usize::MAX);
        for chunk in [1, 2, 5, 13, 40, 100, text.len()] {
            let pieces = parse_in_chunks(text, chunk);
            assert_eq!(format!("{pieces:?}"), format!("{whole:?}"), "chunk {chunk}");
        }
        whole
    }

    /// A file with groups, materials, relative (negative) indices reaching back across
    /// pieces, vertices defined after some faces, quads and comments.
    fn sample() -> String {
        let mut s = String::from("# sample\nmtllib none.mtl\no first\n");
        for i in 0..12 {
            let (x, y) = ((i % 4) as f32, (i / 4) as f32);
            s += &format!("v {x} {y} 0.5\nvt {} {}\nvn 0 0 1\n", x / 4.0, y / 3.0);
        }
        s += "f 1/1/1 2/2/2 6/6/6 5/5/5\r\ng second\nusemtl a\n";
        s += "f -12/-12/-12 -11/-11/-11 -7/-7/-7\n   # comment\n\n";
        s += "v 9 9 9 # late\nv 9 8 9\nf -1 -2 -3\nf 3//3 4//4 8//8\n";
        s += "o\nusemtl b\nf 13 -2 11\nf 6/6 7/7 11/11 10/10\n";
        s
    }

    #[test]
    fn pieces_give_the_meshes_of_one_pass() {
        let data = assert_same_in_chunks(&sample()).expect("the sample parses");
        assert!(data.meshes.len() >= 3, "{data:?}");
    }

    #[test]
    fn errors_in_later_pieces_are_located_as_in_one_pass() {
        let good = sample();
        let lines = good.lines().count();
        let bad = [
            "f 1 2 99",      // out of range, counted across pieces
            "f 1 -40 2",     // negative, out of range
            "v 1 nope 2",    // bad number
            "f 1/2/3/4 2 3", // bad corner
            "vn 1 2",        // short normal
            "f 1/x 2 3",     // bad index
            "f 99/x 2 3",    // out of range before the bad part
        ];
        for line in bad {
            let text = format!("{good}{line}\nv 0 0 0\n");
            let err = assert_same_in_chunks(&text).expect_err(line);
            let Error::Input(d) = err else {
                panic!("{line}: not an input error");
            };
            assert_eq!(d.line, lines + 1, "{line}: {d:?}");
        }
    }

    #[test]
    fn a_position_with_two_texture_coordinates_is_two_vertices_numbered_in_order() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 1\n\
                    f 1/1 2/1 3/1\nf 1/2 3/1 2/2\ng next\nf 2/2 3/2 1/1\n";
        let data = assert_same_in_chunks(text).expect("parses");
        let [a, b] = &data.meshes[..] else {
            panic!("two meshes: {data:?}");
        };
        assert_eq!(a.mesh.indices, [[0, 1, 2], [3, 2, 4]]);
        let x = |x, y| crate::Vec3::new(x, y, 0.0);
        let first = [x(0., 0.), x(1., 0.), x(0., 1.), x(0., 0.), x(1., 0.)];
        assert_eq!(a.mesh.positions, first);
        assert_eq!(b.mesh.indices, [[0, 1, 2]]);
        assert_eq!(b.mesh.positions, [x(1., 0.), x(0., 1.), x(0., 0.)]);
    }

    #[test]
    fn an_empty_or_unterminated_file_is_one_piece() {
        assert_eq!(scanner::chunk_ranges("", 4), vec![0..0]);
        assert_eq!(scanner::chunk_ranges("v 1\nv 2", 1), vec![0..4, 4..7]);
    }
}
