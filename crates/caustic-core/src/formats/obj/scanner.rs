//! The OBJ statements read in one pass: every vertex, texture coordinate, normal and face
//! checked (a problem is a [`Diagnostic`] at its line and column) and kept, and the
//! statements that group the faces (`o`, `g`, `usemtl`, `mtllib`) kept in order for
//! [`mesh`](super::mesh) to assemble. Vertex colours, points (`p`), polylines (`l`),
//! smoothing groups and free-form geometry are ignored.

use std::path::Path;

use super::text::{Line, lines, numbers};
use crate::{Diagnostic, Error, Result, Vec2, Vec3};

/// One corner of a face: 0-based indices of its position, texture coordinate and normal,
/// each checked to be in range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct Corner {
    pub v: usize,
    pub vt: Option<usize>,
    pub vn: Option<usize>,
}

/// A statement that changes how the faces after it are grouped.
#[derive(Debug)]
pub(super) enum Event {
    /// `o` or `g`: the name of the group that starts.
    Group(String),
    /// `usemtl`: an index into [`ObjScan::usemtl`].
    UseMtl(usize),
    /// `mtllib`: an index into [`ObjScan::mtllibs`].
    MtlLib(usize),
}

/// What an OBJ file holds, checked.
#[derive(Debug, Default)]
pub(super) struct ObjScan {
    /// `v` lines (divided by their weight `w` when they have one).
    pub positions: Vec<Vec3>,
    /// `vt` lines, (u, v) as written.
    pub texcoords: Vec<Vec2>,
    /// `vn` lines, as written.
    pub normals: Vec<Vec3>,
    /// The corners of every face, face after face.
    pub corners: Vec<Corner>,
    /// Where each face's corners end in `corners`.
    pub face_ends: Vec<usize>,
    /// The grouping statements, each with the number of faces before it.
    pub events: Vec<(usize, Event)>,
    /// The `mtllib` lines: the names and the byte offset of the first name.
    pub mtllibs: Vec<(String, usize)>,
    /// The `usemtl` names and their byte offsets.
    pub usemtl: Vec<(String, usize)>,
}

impl ObjScan {
    /// The corners of face `f`.
    pub fn face(&self, f: usize) -> &[Corner] {
        let start = if f == 0 { 0 } else { self.face_ends[f - 1] };
        &self.corners[start..self.face_ends[f]]
    }
}

/// Reads the OBJ text `text` of `path`.
pub(super) fn scan(text: &str, path: &Path) -> Result<ObjScan> {
    let mut scan = ObjScan::default();
    let err =
        |at: usize, msg: String| -> Error { Diagnostic::at_offset(path, text, at, msg).into() };
    for (line_at, raw) in lines(text) {
        let Some(line) = Line::split(line_at, raw) else {
            continue;
        };
        let args = &line.args;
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
                let mut p = Vec3::new(xyz[0], xyz[1], xyz[2]);
                // Six numbers are a position and a vertex colour, which is not used.
                if args.len() == 4 {
                    let w = numbers(&args[3..], &err)?[0];
                    if w == 0.0 || xyz.iter().any(|c| !(c / w).is_finite()) {
                        let msg = "the vertex weight w must be non-zero".to_string();
                        return Err(err(args[3].0, msg));
                    }
                    p = Vec3::new(xyz[0] / w, xyz[1] / w, xyz[2] / w);
                }
                scan.positions.push(p);
            }
            "vt" => {
                if args.len() < 2 {
                    let msg = "expected a texture coordinate `vt u v`".to_string();
                    return Err(err(line.keyword_at, msg));
                }
                let uv = numbers(&args[..2], &err)?;
                scan.texcoords.push(Vec2::new(uv[0], uv[1]));
            }
            "vn" => {
                if args.len() != 3 {
                    return Err(err(line.keyword_at, "expected a normal `vn x y z`".into()));
                }
                let n = numbers(args, &err)?;
                scan.normals.push(Vec3::new(n[0], n[1], n[2]));
            }
            "f" => {
                if args.len() < 3 {
                    let msg = format!(
                        "a face needs at least 3 vertices, this one has {}",
                        args.len()
                    );
                    return Err(err(line.keyword_at, msg));
                }
                let counts = [
                    scan.positions.len(),
                    scan.texcoords.len(),
                    scan.normals.len(),
                ];
                for &(at, t) in args {
                    let corner = face_vertex(t, at, counts, &err)?;
                    scan.corners.push(corner);
                }
                scan.face_ends.push(scan.corners.len());
            }
            "mtllib" | "usemtl" | "o" | "g" => {
                let (at, name) = line.rest();
                let faces = scan.face_ends.len();
                let event = match line.keyword {
                    "mtllib" | "usemtl" if name.is_empty() => {
                        return Err(err(line.end(), format!("`{}` needs a name", line.keyword)));
                    }
                    "mtllib" => {
                        scan.mtllibs.push((name.to_string(), at));
                        Event::MtlLib(scan.mtllibs.len() - 1)
                    }
                    "usemtl" => {
                        scan.usemtl.push((name.to_string(), at));
                        Event::UseMtl(scan.usemtl.len() - 1)
                    }
                    _ if name.is_empty() => Event::Group("unnamed".to_string()),
                    _ => Event::Group(name.to_string()),
                };
                scan.events.push((faces, event));
            }
            // Everything else (`l`, `p`, `s`, curves, ...) is left out.
            _ => {}
        }
    }
    Ok(scan)
}

/// Reads one `v`, `v/vt`, `v//vn` or `v/vt/vn` of a face, checked against the counts of
/// positions, texture coordinates and normals so far. Negative indices count back from
/// the last one read.
fn face_vertex(
    token: &str,
    at: usize,
    counts: [usize; 3],
    err: &impl Fn(usize, String) -> Error,
) -> Result<Corner> {
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    const KW: [&str; 3] = ["v", "vt", "vn"];
    let mut split = token.split('/');
    let parts = [split.next(), split.next(), split.next()];
    if split.next().is_some() || parts[0].is_none_or(str::is_empty) {
        let msg = format!("bad face vertex `{token}`; expected `v`, `v/vt`, `v//vn` or `v/vt/vn`");
        return Err(err(at, msg));
    }
    let mut found = [None; 3];
    for (i, part) in parts.into_iter().enumerate() {
        let Some(part) = part.filter(|p| !p.is_empty()) else {
            continue;
        };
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
        // In range: 1 <= |index| <= count, so neither side can wrap.
        let magnitude = index.unsigned_abs() as usize;
        found[i] = Some(if index > 0 {
            magnitude - 1
        } else {
            counts[i] - magnitude
        });
    }
    Ok(Corner {
        // The position part was checked to be present above.
        v: found[0].unwrap_or_default(),
        vt: found[1],
        vn: found[2],
    })
}
