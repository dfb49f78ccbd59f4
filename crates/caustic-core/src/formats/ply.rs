//! Stanford PLY triangle meshes: ASCII, binary little endian and binary big endian.
//!
//! The header declares elements (a name and a count) and their properties (a scalar type,
//! or a list with a count type and an item type); the body holds each element's instances
//! in order. Read: the `vertex` element's `x y z`, `nx ny nz`, texture coordinates (`u v`,
//! `s t`, `texture_u texture_v` or `texture_s texture_t`) and colours (`red green blue`,
//! integers scaled by their type's maximum, floats as they are), and the `face` element's
//! `vertex_indices` (or `vertex_index`) list, polygons of more than three corners cut into
//! fans. Every other element and property is skipped. Errors name the header line and
//! column, the line and column of an ASCII body, or the byte offset of a binary one; no
//! count is allocated before it is checked against the bytes left in the file.

use std::path::Path;

use crate::desc::MeshDesc;
use crate::desc::limits::MAX_COORDINATE;
use crate::files::read_input_file;
use crate::{Color, Diagnostic, Result, Vec2, Vec3};

/// A PLY file once read: its mesh and what was skipped.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PlyData {
    /// The triangles, in the file's coordinates. Normals, uvs and colours are empty unless
    /// the vertices carry them.
    pub mesh: MeshDesc,
    /// Faces of fewer than three corners dropped, and the like, one line each.
    pub warnings: Vec<String>,
}

/// Reads the PLY file at `path`.
pub fn load_ply(path: &Path) -> Result<PlyData> {
    let bytes = read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the PLY file: {e}")))?;
    parse_ply(&bytes, path)
}

/// The scalar types of PLY properties.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    /// The largest value of an integer type (colours are scaled by it); 1 for floats.
    fn unit(self) -> f64 {
        match self {
            Scalar::I8 => 127.0,
            Scalar::U8 => 255.0,
            Scalar::I16 => 32767.0,
            Scalar::U16 => 65535.0,
            Scalar::I32 => 2147483647.0,
            Scalar::U32 => 4294967295.0,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }
}

#[derive(Debug, Clone)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug, Clone)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug, Clone)]
struct Element {
    name: String,
    count: u64,
    properties: Vec<Property>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Binary { big_endian: bool },
}

/// Parses the bytes of a PLY file; `path` names it in messages.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<PlyData> {
    let (encoding, elements, body_start) = header(bytes, path)?;
    let mut body = Body {
        bytes,
        pos: body_start,
        encoding,
        path,
    };
    let mut data = PlyData::default();
    let mut vertex_count = 0usize;
    for element in &elements {
        let per_instance = body.min_instance_size(element);
        let left = (bytes.len() - body.pos) as u64;
        if element.count.saturating_mul(per_instance) > left {
            let msg = format!(
                "element {} declares {} instances, but only {left} bytes follow (at least {} \
                 each)",
                element.name, element.count, per_instance
            );
            return Err(body.error(msg));
        }
        match element.name.as_str() {
            "vertex" => {
                vertex_count = usize::try_from(element.count).unwrap_or(usize::MAX);
                if u32::try_from(element.count).is_err() {
                    return Err(body.error(format!(
                        "{} vertices are more than a mesh may have (2^32 - 1)",
                        element.count
                    )));
                }
                vertices(&mut body, element, &mut data.mesh)?;
            }
            "face" => faces(&mut body, element, vertex_count, &mut data)?,
            _ => {
                for _ in 0..element.count {
                    for p in &element.properties {
                        body.skip(p)?;
                    }
                }
            }
        }
    }
    if data.mesh.indices.is_empty() {
        let msg = "the PLY file has no faces (a `face` element with a `vertex_indices` list)";
        return Err(Diagnostic::whole_file(path, msg).into());
    }
    Ok(data)
}

/// The header: the encoding, the elements and where the body starts.
fn header(bytes: &[u8], path: &Path) -> Result<(Encoding, Vec<Element>, usize)> {
    const END: &[u8] = b"end_header";
    let end = bytes
        .windows(END.len())
        .position(|w| w == END)
        .ok_or_else(|| Diagnostic::whole_file(path, "not a PLY file: no `end_header` line"))?;
    // The body starts after the line break that ends `end_header`.
    let mut body_start = end + END.len();
    if bytes.get(body_start) == Some(&b'\r') {
        body_start += 1;
    }
    if bytes.get(body_start) == Some(&b'\n') {
        body_start += 1;
    }
    let text = std::str::from_utf8(&bytes[..end]).map_err(|e| {
        Diagnostic::whole_file(
            path,
            format!(
                "the PLY header is not ASCII text (byte {})",
                e.valid_up_to()
            ),
        )
    })?;
    let err = |offset: usize, msg: String| Diagnostic::at_offset(path, text, offset, msg);
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut offset = 0usize;
    for (k, raw) in text.split('\n').enumerate() {
        let line_offset = offset;
        offset += raw.len() + 1;
        let line = raw.trim_end_matches('\r');
        let words: Vec<&str> = line.split_whitespace().collect();
        // The offset of word `i` of this line (its end when there is none), for messages.
        let starts: Vec<usize> = words
            .iter()
            .map(|w| line_offset + (w.as_ptr() as usize - line.as_ptr() as usize))
            .collect();
        let at = |i: usize| starts.get(i).copied().unwrap_or(line_offset + line.len());
        if k == 0 {
            if line != "ply" {
                return Err(err(0, "not a PLY file: the first line must be `ply`".into()).into());
            }
            continue;
        }
        match words.first().copied() {
            None | Some("comment" | "obj_info") => {}
            Some("format") => {
                encoding = Some(match words.get(1).copied() {
                    Some("ascii") => Encoding::Ascii,
                    Some("binary_little_endian") => Encoding::Binary { big_endian: false },
                    Some("binary_big_endian") => Encoding::Binary { big_endian: true },
                    _ => {
                        let msg = "expected `format ascii 1.0`, `format binary_little_endian \
                                   1.0` or `format binary_big_endian 1.0`";
                        return Err(err(at(1), msg.into()).into());
                    }
                });
            }
            Some("element") => {
                let (Some(name), Some(count)) = (words.get(1), words.get(2)) else {
                    let msg = "expected `element NAME COUNT`";
                    return Err(err(at(0), msg.into()).into());
                };
                let count: u64 = count.parse().map_err(|_| {
                    err(
                        at(2),
                        format!("expected a count (a whole number >= 0), found `{count}`"),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    properties: Vec::new(),
                });
            }
            Some("property") => {
                let Some(element) = elements.last_mut() else {
                    let msg = "a `property` line must follow an `element` line";
                    return Err(err(at(0), msg.into()).into());
                };
                let ty = |i: usize| -> Result<Scalar> {
                    let name = words.get(i).copied().unwrap_or("");
                    Scalar::from_name(name).ok_or_else(|| {
                        let msg = format!(
                            "expected a property type (char, uchar, short, ushort, int, uint, \
                             float, double, or int8 ... float64), found `{name}`"
                        );
                        err(at(i), msg).into()
                    })
                };
                let (kind, name_at) = if words.get(1) == Some(&"list") {
                    let count = ty(2)?;
                    if !count.is_integer() {
                        let msg = "the count type of a list must be an integer type";
                        return Err(err(at(2), msg.into()).into());
                    }
                    (
                        Kind::List {
                            count,
                            item: ty(3)?,
                        },
                        4,
                    )
                } else {
                    (Kind::Scalar(ty(1)?), 2)
                };
                let Some(name) = words.get(name_at) else {
                    return Err(err(at(0), "expected a property name after its type".into()).into());
                };
                element.properties.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            Some(other) => {
                let msg = format!(
                    "unknown header line `{other}`: expected format, element, property, \
                     comment or end_header"
                );
                return Err(err(at(0), msg).into());
            }
        }
    }
    let Some(encoding) = encoding else {
        return Err(err(0, "the PLY header has no `format` line".into()).into());
    };
    Ok((encoding, elements, body_start))
}

/// The body being read: a cursor over the bytes after the header.
struct Body<'a> {
    bytes: &'a [u8],
    pos: usize,
    encoding: Encoding,
    path: &'a Path,
}

impl Body<'_> {
    /// An error at the cursor: line and column in an ASCII body, the byte in a binary one.
    fn error(&self, msg: String) -> crate::Error {
        match self.encoding {
            Encoding::Ascii => {
                let text = String::from_utf8_lossy(self.bytes);
                let mut d = Diagnostic::at_offset(self.path, &text, self.pos, msg);
                if d.source_line.as_ref().is_some_and(|l| l.len() > 200) {
                    d.source_line = None;
                }
                d.into()
            }
            Encoding::Binary { .. } => Diagnostic::whole_file(
                self.path,
                format!("at byte {} (in the binary body): {msg}", self.pos),
            )
            .into(),
        }
    }

    /// The fewest bytes one instance of `element` can take: its scalars and list counts
    /// (binary), or one character per value (ASCII).
    fn min_instance_size(&self, element: &Element) -> u64 {
        element
            .properties
            .iter()
            .map(|p| match (self.encoding, &p.kind) {
                (Encoding::Ascii, _) => 1,
                (_, Kind::Scalar(s)) => s.size() as u64,
                (_, Kind::List { count, .. }) => count.size() as u64,
            })
            .sum::<u64>()
            .max(1)
    }

    /// The next value of type `ty`.
    fn read(&mut self, ty: Scalar) -> Result<f64> {
        match self.encoding {
            Encoding::Ascii => self.read_ascii(ty),
            Encoding::Binary { big_endian } => {
                let n = ty.size();
                let Some(b) = self.bytes.get(self.pos..self.pos + n) else {
                    let msg = format!(
                        "the file ends inside a {n}-byte value (it is truncated, or the header \
                         declares more than the body holds)"
                    );
                    return Err(self.error(msg));
                };
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(b);
                if big_endian {
                    a[..n].reverse();
                }
                self.pos += n;
                Ok(match ty {
                    Scalar::I8 => a[0] as i8 as f64,
                    Scalar::U8 => a[0] as f64,
                    Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
                    Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
                    Scalar::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }

    fn read_ascii(&mut self, ty: Scalar) -> Result<f64> {
        while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let start = self.pos;
        while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        let word = std::str::from_utf8(&self.bytes[start..self.pos]).unwrap_or("");
        let bad = |body: &mut Self, msg: String| {
            body.pos = start;
            Err(body.error(msg))
        };
        if start == self.bytes.len() {
            return bad(
                self,
                "the file ends before the values the header declares".into(),
            );
        }
        let value: f64 = match word.parse() {
            Ok(v) => v,
            Err(_) => return bad(self, format!("expected a number, found `{word}`")),
        };
        if ty.is_integer() && (value.fract() != 0.0 || !value.is_finite()) {
            return bad(self, format!("expected a whole number, found `{word}`"));
        }
        Ok(value)
    }

    fn skip(&mut self, p: &Property) -> Result<()> {
        match p.kind {
            Kind::Scalar(s) => {
                self.read(s)?;
            }
            Kind::List { count, item } => {
                let n = self.list_count(count)?;
                for _ in 0..n {
                    self.read(item)?;
                }
            }
        }
        Ok(())
    }

    fn list_count(&mut self, ty: Scalar) -> Result<u64> {
        let at = self.pos;
        let n = self.read(ty)?;
        if n < 0.0 {
            self.pos = at;
            return Err(self.error(format!("a list cannot have {n} items")));
        }
        Ok(n as u64)
    }
}

/// Reads the vertex element into `mesh`'s positions, normals, uvs and colours.
fn vertices(body: &mut Body, element: &Element, mesh: &mut MeshDesc) -> Result<()> {
    let slot = |names: &[&str]| {
        element
            .properties
            .iter()
            .position(|p| names.contains(&p.name.as_str()) && matches!(p.kind, Kind::Scalar(_)))
    };
    let (x, y, z) = (slot(&["x"]), slot(&["y"]), slot(&["z"]));
    let (Some(x), Some(y), Some(z)) = (x, y, z) else {
        return Err(body.error("the vertex element has no x, y and z properties".into()));
    };
    let normal = (slot(&["nx"]), slot(&["ny"]), slot(&["nz"]));
    let uv = (
        slot(&["u", "s", "texture_u", "texture_s"]),
        slot(&["v", "t", "texture_v", "texture_t"]),
    );
    let color = (
        slot(&["red", "r"]),
        slot(&["green", "g"]),
        slot(&["blue", "b"]),
    );
    let unit = |i: usize| match element.properties[i].kind {
        Kind::Scalar(s) => s.unit(),
        Kind::List { .. } => 1.0,
    };
    let n = element.count as usize;
    mesh.positions.reserve_exact(n);
    let mut values = vec![0.0f64; element.properties.len()];
    for _ in 0..n {
        for (k, p) in element.properties.iter().enumerate() {
            values[k] = match p.kind {
                Kind::Scalar(s) => body.read(s)?,
                Kind::List { .. } => {
                    body.skip(p)?;
                    0.0
                }
            };
        }
        let v = Vec3::new(values[x] as f32, values[y] as f32, values[z] as f32);
        if !(v.is_finite() && v.abs().max_element() <= MAX_COORDINATE) {
            let msg = format!(
                "vertex {} has a coordinate that is not finite or beyond +-{MAX_COORDINATE:e}",
                mesh.positions.len()
            );
            return Err(body.error(msg));
        }
        mesh.positions.push(v);
        if let (Some(a), Some(b), Some(c)) = normal {
            let nv = Vec3::new(values[a] as f32, values[b] as f32, values[c] as f32);
            mesh.normals.push(nv.normalize_or_zero());
        }
        if let (Some(a), Some(b)) = uv {
            mesh.uvs.push(Vec2::new(values[a] as f32, values[b] as f32));
        }
        if let (Some(r), Some(g), Some(b)) = color {
            let c = |i: usize| ((values[i] / unit(i)) as f32).clamp(0.0, 1.0);
            mesh.colors.push(Color::new(c(r), c(g), c(b)));
        }
    }
    // Zero or non-finite normals: none at all, the faces' own are used.
    if mesh
        .normals
        .iter()
        .any(|n| *n == Vec3::ZERO || !n.is_finite())
    {
        mesh.normals.clear();
    }
    if !mesh.uvs.iter().all(|t| t.is_finite()) {
        mesh.uvs.clear();
    }
    Ok(())
}

/// Reads the face element: each polygon's corners, cut into a fan of triangles.
fn faces(
    body: &mut Body,
    element: &Element,
    vertex_count: usize,
    data: &mut PlyData,
) -> Result<()> {
    let list = element.properties.iter().position(|p| {
        matches!(p.name.as_str(), "vertex_indices" | "vertex_index")
            && matches!(p.kind, Kind::List { .. })
    });
    let Some(list) = list else {
        let msg = "the face element has no `vertex_indices` list";
        return Err(body.error(msg.into()));
    };
    data.mesh.indices.reserve(element.count as usize);
    let mut corners: Vec<u32> = Vec::new();
    let mut short = 0u64;
    for face in 0..element.count {
        for (k, p) in element.properties.iter().enumerate() {
            if k != list {
                body.skip(p)?;
                continue;
            }
            let Kind::List { count, item } = p.kind else {
                continue;
            };
            let n = body.list_count(count)?;
            corners.clear();
            for _ in 0..n {
                let at = body.pos;
                let i = body.read(item)?;
                if !(i >= 0.0 && (i as usize) < vertex_count) {
                    body.pos = at;
                    let msg = format!(
                        "face {face} names vertex {i}, but there are {vertex_count} vertices"
                    );
                    return Err(body.error(msg));
                }
                corners.push(i as u32);
            }
            if corners.len() < 3 {
                short += 1;
                continue;
            }
            for j in 1..corners.len() - 1 {
                data.mesh
                    .indices
                    .push([corners[0], corners[j], corners[j + 1]]);
            }
        }
    }
    if short > 0 {
        data.warnings.push(format!(
            "{}: {short} faces with fewer than 3 corners were skipped",
            body.path.display()
        ));
    }
    Ok(())
}
