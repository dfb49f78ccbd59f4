//! Mitsuba's `serialized` meshes (Mitsuba docs, `serialized`: "a compact binary format").
//! A file holds one or more meshes, each a little-endian `u16` 0x041C and a `u16` version
//! (3 or 4) followed by a zlib stream: `u32` flags (0x0001 vertex normals, 0x0002 texture
//! coordinates, 0x0008 vertex colours, 0x0010 face normals, 0x1000 single or 0x2000 double
//! precision), the mesh's name (version 4, NUL-terminated), `u64` vertex and triangle
//! counts, then positions, normals, uvs and colours (3, 3, 2, 3 floats per vertex) and the
//! triangles' indices (`u32`, or `u64` past 2^32 vertices). The file ends with the offset
//! of each mesh (`u64` in version 4, `u32` in version 3) and a `u32` mesh count;
//! `shape_index` picks the mesh. Counts are checked against the decompressed size before
//! anything is allocated, and the decompressed size is bounded.

use std::path::Path;

use crate::desc::MeshDesc;
use crate::desc::limits::MAX_COORDINATE;
use crate::files::read_input_file;
use crate::{Color, Diagnostic, Result, Vec2, Vec3};

/// The largest decompressed mesh read (1 GiB).
pub const MAX_DECOMPRESSED: usize = 1 << 30;

const MAGIC: u16 = 0x041C;

/// Reads mesh `shape_index` of the serialized file at `path`.
pub fn load_serialized(path: &Path, shape_index: usize) -> Result<MeshDesc> {
    let bytes = read_input_file(path)
        .map_err(|e| Diagnostic::whole_file(path, format!("cannot read the mesh: {e}")))?;
    parse_serialized(&bytes, shape_index, path)
}

/// Parses mesh `shape_index` of a serialized file's bytes; `path` names it in messages.
pub fn parse_serialized(bytes: &[u8], shape_index: usize, path: &Path) -> Result<MeshDesc> {
    let bad = |msg: String| -> crate::Error { Diagnostic::whole_file(path, msg).into() };
    let u16_at = |at: usize| -> Option<u16> {
        Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
    };
    if u16_at(0) != Some(MAGIC) {
        return Err(bad(
            "not a Mitsuba serialized mesh (no 0x041C header)".into()
        ));
    }
    let version = u16_at(2).unwrap_or(0);
    if !matches!(version, 3 | 4) {
        return Err(bad(format!(
            "serialized mesh version {version} is not supported (3 or 4)"
        )));
    }
    // The dictionary at the end: offsets, then the count.
    let n = bytes.len();
    let count = bytes
        .get(n.saturating_sub(4)..)
        .and_then(|b| b.try_into().ok())
        .map(u32::from_le_bytes)
        .unwrap_or(0) as usize;
    let width = if version == 4 { 8 } else { 4 };
    let dict = count
        .checked_mul(width)
        .and_then(|d| d.checked_add(4))
        .filter(|d| *d <= n.saturating_sub(4) && count > 0)
        .ok_or_else(|| {
            bad(format!(
                "the file's mesh dictionary (count {count}) does not fit"
            ))
        })?;
    if shape_index >= count {
        return Err(bad(format!(
            "shape_index {shape_index}: the file holds {count} meshes"
        )));
    }
    let offset = |i: usize| -> usize {
        let at = n - dict + i * width;
        let b = &bytes[at..at + width];
        if width == 8 {
            u64::from_le_bytes(b.try_into().unwrap_or_default()) as usize
        } else {
            u32::from_le_bytes(b.try_into().unwrap_or_default()) as usize
        }
    };
    let start = offset(shape_index);
    let end = if shape_index + 1 < count {
        offset(shape_index + 1)
    } else {
        n - dict
    };
    if !(start + 4 <= end && end <= n - dict) || u16_at(start) != Some(MAGIC) {
        return Err(bad(format!(
            "mesh {shape_index} lies outside the file or has no header (offset {start})"
        )));
    }
    let compressed = &bytes[start + 4..end];
    let limit = MAX_DECOMPRESSED.min(compressed.len().saturating_mul(1100).max(1 << 16));
    let data = miniz_oxide::inflate::decompress_to_vec_zlib_with_limit(compressed, limit).map_err(
        |e| {
            bad(format!(
                "mesh {shape_index}: cannot decompress it ({:?})",
                e.status
            ))
        },
    )?;
    decode(&data, version).map_err(|msg| bad(format!("mesh {shape_index}: {msg}")))
}

/// A cursor over the decompressed mesh.
struct Cursor<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn take(&mut self, n: usize) -> std::result::Result<&[u8], String> {
        let b = self
            .pos
            .checked_add(n)
            .and_then(|end| self.data.get(self.pos..end))
            .ok_or_else(|| format!("the data ends at byte {} of {}", self.pos, self.data.len()))?;
        self.pos += n;
        Ok(b)
    }

    fn u32(&mut self) -> std::result::Result<u32, String> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }

    fn u64(&mut self) -> std::result::Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }

    fn float(&mut self, double: bool) -> std::result::Result<f32, String> {
        Ok(if double {
            f64::from_le_bytes(self.take(8)?.try_into().unwrap_or_default()) as f32
        } else {
            f32::from_le_bytes(self.take(4)?.try_into().unwrap_or_default())
        })
    }

    fn left(&self) -> usize {
        self.data.len() - self.pos
    }
}

fn decode(data: &[u8], version: u16) -> std::result::Result<MeshDesc, String> {
    let mut c = Cursor { data, pos: 0 };
    let flags = c.u32()?;
    let double = flags & 0x2000 != 0;
    if version == 4 {
        // The name, NUL-terminated.
        let end = data[c.pos..]
            .iter()
            .position(|&b| b == 0)
            .ok_or("the mesh name is not terminated")?;
        c.pos += end + 1;
    }
    let vertices = c.u64()?;
    let triangles = c.u64()?;
    let fsize: u64 = if double { 8 } else { 4 };
    let per_vertex = 3
        + if flags & 1 != 0 { 3 } else { 0 }
        + if flags & 2 != 0 { 2 } else { 0 }
        + if flags & 8 != 0 { 3 } else { 0 };
    // Indices are u32 up to 2^32 vertices (u64 beyond, which no caustic mesh holds).
    let need = vertices
        .checked_mul(per_vertex * fsize)
        .and_then(|v| triangles.checked_mul(3 * 4).and_then(|t| v.checked_add(t)));
    if need.is_none_or(|need| need > c.left() as u64) || vertices > u32::MAX as u64 {
        return Err(format!(
            "{vertices} vertices and {triangles} triangles do not fit in the {} bytes of data",
            c.left()
        ));
    }
    let (nv, nt) = (vertices as usize, triangles as usize);
    let mut mesh = MeshDesc::default();
    let vec3s = |c: &mut Cursor| -> std::result::Result<Vec<Vec3>, String> {
        let mut v = Vec::with_capacity(nv);
        for _ in 0..nv {
            v.push(Vec3::new(
                c.float(double)?,
                c.float(double)?,
                c.float(double)?,
            ));
        }
        Ok(v)
    };
    mesh.positions = vec3s(&mut c)?;
    let limit = Vec3::splat(MAX_COORDINATE);
    if !mesh
        .positions
        .iter()
        .all(|p| p.is_finite() && p.abs().cmple(limit).all())
    {
        return Err(format!(
            "a vertex is not finite or beyond +-{MAX_COORDINATE:e}"
        ));
    }
    if flags & 1 != 0 {
        mesh.normals = vec3s(&mut c)?
            .into_iter()
            .map(|n| n.normalize_or_zero())
            .collect();
        if mesh.normals.contains(&Vec3::ZERO) || flags & 0x10 != 0 {
            mesh.normals.clear();
        }
    }
    if flags & 2 != 0 {
        let mut uvs = Vec::with_capacity(nv);
        for _ in 0..nv {
            uvs.push(Vec2::new(c.float(double)?, c.float(double)?));
        }
        if uvs.iter().all(|t| t.is_finite()) {
            mesh.uvs = uvs;
        }
    }
    if flags & 8 != 0 {
        let colors = vec3s(&mut c)?;
        if colors.iter().all(|c| c.is_finite()) {
            mesh.colors = colors
                .into_iter()
                .map(|v| Color::new(v.x, v.y, v.z).clamp(Color::ZERO, Color::ONE))
                .collect();
        }
    }
    mesh.indices.reserve_exact(nt);
    for t in 0..nt {
        let mut tri = [0u32; 3];
        for k in &mut tri {
            let i = c.u32()? as u64;
            if i >= vertices {
                return Err(format!(
                    "triangle {t} names vertex {i}, but there are {vertices}"
                ));
            }
            *k = i as u32;
        }
        mesh.indices.push(tri);
    }
    Ok(mesh)
}
