//! The OBJ statements read in one pass: every vertex, texture coordinate, normal and face
//! checked (a problem is a [`Diagnostic`] at its line and column) and kept, and the
//! statements that group the faces (`o`, `g`, `usemtl`, `mtllib`) kept in order for
//! [`mesh`](super::mesh) to assemble. Vertex colours, points (`p`), polylines (`l`),
//! smoothing groups and free-form geometry are ignored.

use std::ops::Range;
use std::path::Path;

use rayon::prelude::*;

use super::text::{Line, first_numbers, lines};
use crate::{Diagnostic, Error, Result, Vec2, Vec3};

/// One corner of a face: 0-based indices of its position, texture coordinate and normal,
/// each checked to be in range, [`ABSENT`] for a part the corner leaves out. Twelve bytes
/// rather than the forty of `usize`s and `Option`s: a million-triangle file has three
/// million corners, written by the scan, copied when its pieces join and read again by
/// the assembly, and that traffic was a third of the load.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(super) struct Corner {
    /// The position's index.
    pub v: u32,
    vt: u32,
    vn: u32,
}

/// A texture coordinate or normal that a corner does not name.
const ABSENT: u32 = u32::MAX;

/// The most `v`, `vt` or `vn` lines a file may have: their indices are `u32`s below
/// [`ABSENT`].
const MAX_ELEMENTS: usize = ABSENT as usize;

impl Corner {
    /// The position's index.
    #[inline]
    pub fn position(self) -> usize {
        self.v as usize
    }

    /// The texture coordinate's index, if the corner names one.
    #[inline]
    pub fn texcoord(self) -> Option<usize> {
        (self.vt != ABSENT).then_some(self.vt as usize)
    }

    /// The normal's index, if the corner names one.
    #[inline]
    pub fn normal(self) -> Option<usize> {
        (self.vn != ABSENT).then_some(self.vn as usize)
    }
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

/// Below this many bytes a file is scanned as one piece: splitting costs more than it saves.
const MIN_CHUNK: usize = 1 << 20;

/// Reads the OBJ text `text` of `path`, in parallel pieces for a large file.
pub(super) fn scan(text: &str, path: &Path) -> Result<ObjScan> {
    let pieces = rayon::current_num_threads() * 4;
    scan_in_chunks(text, path, (text.len() / pieces).max(MIN_CHUNK))
}

/// [`scan`] with the text cut into pieces of about `chunk` bytes (whole lines each).
///
/// The result and the errors are those of scanning the whole text in one pass: a first
/// pass counts the `v`, `vt` and `vn` lines of each piece, so that each piece is then
/// scanned knowing how many of each come before it (face indices, negative ones too,
/// are resolved and checked exactly as in one pass), and the pieces are joined in order.
/// The first piece with an error holds the first error of the file: the pieces before it
/// scan exactly as in one pass, so their counts are right.
pub(super) fn scan_in_chunks(text: &str, path: &Path, chunk: usize) -> Result<ObjScan> {
    let ranges = chunk_ranges(text, chunk.max(1));
    if ranges.len() == 1 {
        return scan_range(text, 0..text.len(), [0; 3], path);
    }
    let counts: Vec<[usize; 3]> = ranges
        .par_iter()
        .map(|r| count_vertices(&text[r.clone()]))
        .collect();
    let mut before = Vec::with_capacity(ranges.len());
    let mut sum = [0; 3];
    for c in &counts {
        before.push(sum);
        for k in 0..3 {
            sum[k] += c[k];
        }
    }
    let scans: Vec<Result<ObjScan>> = ranges
        .into_par_iter()
        .zip(before)
        .map(|(r, before)| scan_range(text, r, before, path))
        .collect();
    let mut all = ObjScan::default();
    for piece in scans {
        all.append(piece?);
    }
    Ok(all)
}

/// `text` cut after a `\n` about every `chunk` bytes (one range for a short text).
pub(super) fn chunk_ranges(text: &str, chunk: usize) -> Vec<Range<usize>> {
    let bytes = text.as_bytes();
    let mut ranges = Vec::new();
    let mut start = 0;
    while start < bytes.len() {
        let target = start.saturating_add(chunk).min(bytes.len());
        // `\n` is never inside a multi-byte character, so the cut is a char boundary.
        let end = bytes[target..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| target + i + 1);
        ranges.push(start..end);
        start = end;
    }
    if ranges.is_empty() {
        ranges.push(0..0);
    }
    ranges
}

/// The `v`, `vt` and `vn` lines of `text`: the keywords as [`scan_range`] sees them.
fn count_vertices(text: &str) -> [usize; 3] {
    let mut counts = [0; 3];
    for (_, line) in lines(text) {
        if let Some(k) = vertex_keyword(line) {
            counts[k] += 1;
        }
    }
    counts
}

/// 0, 1 or 2 when the first word of `line` (a line of [`lines`]) is `v`, `vt` or `vn`.
/// Reads bytes, not characters, where the line starts with ASCII: this pass runs over
/// every line of the file before the scan proper, and splitting each into `char` words
/// had cost as much as the scan.
#[inline]
fn vertex_keyword(line: &str) -> Option<usize> {
    let is_space = |b: u8| matches!(b, b' ' | b'\t' | b'\n' | b'\x0b' | b'\x0c' | b'\r');
    let bytes = line.as_bytes();
    let start = bytes.iter().position(|&b| !is_space(b))?;
    let word = &bytes[start..];
    let end = word.iter().position(|&b| is_space(b)).unwrap_or(word.len());
    if !word[..end].is_ascii() {
        // A word with other characters, or a Unicode space ending an ASCII one.
        return match line.split_whitespace().next() {
            Some("v") => Some(0),
            Some("vt") => Some(1),
            Some("vn") => Some(2),
            _ => None,
        };
    }
    match &word[..end] {
        b"v" => Some(0),
        b"vt" => Some(1),
        b"vn" => Some(2),
        _ => None,
    }
}

impl ObjScan {
    /// Appends the scan of the text after this one's: face, `mtllib` and `usemtl`
    /// numbers are shifted past this one's (vertex indices are already file-wide).
    fn append(&mut self, next: ObjScan) {
        // Every statement that is kept adds to one of these.
        let empty = [
            self.positions.len(),
            self.texcoords.len(),
            self.normals.len(),
        ] == [0; 3]
            && self.face_ends.is_empty()
            && self.events.is_empty();
        if empty {
            // The first piece: nothing to shift, nothing to copy.
            *self = next;
            return;
        }
        let (faces, corners) = (self.face_ends.len(), self.corners.len());
        let (mtllibs, usemtl) = (self.mtllibs.len(), self.usemtl.len());
        self.positions.extend(next.positions);
        self.texcoords.extend(next.texcoords);
        self.normals.extend(next.normals);
        self.corners.extend(next.corners);
        self.face_ends
            .extend(next.face_ends.into_iter().map(|e| e + corners));
        self.events
            .extend(next.events.into_iter().map(|(f, event)| {
                let event = match event {
                    Event::UseMtl(i) => Event::UseMtl(i + usemtl),
                    Event::MtlLib(i) => Event::MtlLib(i + mtllibs),
                    group => group,
                };
                (f + faces, event)
            }));
        self.mtllibs.extend(next.mtllibs);
        self.usemtl.extend(next.usemtl);
    }
}

/// Scans the lines of `text[range]` (`range` starts a line), with `before` the numbers
/// of `v`, `vt` and `vn` lines before it; offsets are into the whole `text`.
fn scan_range(text: &str, range: Range<usize>, before: [usize; 3], path: &Path) -> Result<ObjScan> {
    let mut scan = ObjScan::default();
    let err =
        |at: usize, msg: String| -> Error { Diagnostic::at_offset(path, text, at, msg).into() };
    let base = range.start;
    let mut buf = Vec::new();
    for (line_at, raw) in lines(&text[range]) {
        let line = match Line::split_reusing(base + line_at, raw, buf) {
            Ok(line) => line,
            Err(b) => {
                buf = b;
                continue;
            }
        };
        let args = &line.args;
        let had = match line.keyword {
            "v" => before[0] + scan.positions.len(),
            "vt" => before[1] + scan.texcoords.len(),
            "vn" => before[2] + scan.normals.len(),
            _ => 0,
        };
        if had >= MAX_ELEMENTS {
            let msg = format!("more than {MAX_ELEMENTS} `{}` lines", line.keyword);
            return Err(err(line.keyword_at, msg));
        }
        match line.keyword {
            "v" => {
                if !matches!(args.len(), 3 | 4 | 6) {
                    let msg = format!(
                        "a vertex has {} numbers; expected `v x y z`, `v x y z w` or `v x y z r g b`",
                        args.len()
                    );
                    return Err(err(line.keyword_at, msg));
                }
                let xyz: [f32; 3] = first_numbers(args, &err)?;
                let mut p = Vec3::new(xyz[0], xyz[1], xyz[2]);
                // Six numbers are a position and a vertex colour, which is not used.
                if args.len() == 4 {
                    let [w] = first_numbers(&args[3..], &err)?;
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
                let uv: [f32; 2] = first_numbers(args, &err)?;
                scan.texcoords.push(Vec2::new(uv[0], uv[1]));
            }
            "vn" => {
                if args.len() != 3 {
                    return Err(err(line.keyword_at, "expected a normal `vn x y z`".into()));
                }
                let n: [f32; 3] = first_numbers(args, &err)?;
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
                    before[0] + scan.positions.len(),
                    before[1] + scan.texcoords.len(),
                    before[2] + scan.normals.len(),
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
        buf = line.args;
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
    let indices = match plain_indices(token) {
        Some(indices) => indices,
        None => spelled_indices(token, at, err)?,
    };
    let mut found = [ABSENT; 3];
    for (i, index) in indices.into_iter().enumerate() {
        let Some(index) = index else {
            continue;
        };
        found[i] = resolve(index, i, counts[i], at, err)?;
    }
    Ok(Corner {
        v: found[0],
        vt: found[1],
        vn: found[2],
    })
}

/// The indices of a face vertex written the common way, parts of an optional `-` and one
/// to eighteen digits (which cannot overflow an `i64`), without the string searches of
/// [`spelled_indices`]; `None` for anything else (signs, long numbers, bad text), which
/// that function then reads, with its errors.
#[inline]
fn plain_indices(token: &str) -> Option<[Option<i64>; 3]> {
    let mut parts = [None; 3];
    let mut part = 0;
    let mut value: i64 = 0;
    let mut digits = 0;
    let mut negative = false;
    let mut bytes = token.as_bytes().iter();
    loop {
        match bytes.next() {
            Some(&b) if b.is_ascii_digit() && digits < 18 => {
                value = value * 10 + i64::from(b - b'0');
                digits += 1;
            }
            Some(b'-') if digits == 0 && !negative => negative = true,
            end @ (None | Some(b'/')) => {
                if digits > 0 {
                    parts[part] = Some(if negative { -value } else { value });
                } else if negative || part == 0 {
                    // A lone `-`, or no position: the slow path says what is wrong.
                    return None;
                }
                if end.is_none() {
                    return Some(parts);
                }
                part += 1;
                if part == 3 {
                    return None;
                }
                (value, digits, negative) = (0, 0, false);
            }
            Some(_) => return None,
        }
    }
}

/// The indices of any face vertex, or the error that says why it is not one.
fn spelled_indices(
    token: &str,
    at: usize,
    err: &impl Fn(usize, String) -> Error,
) -> Result<[Option<i64>; 3]> {
    let mut split = token.split('/');
    let parts = [split.next(), split.next(), split.next()];
    if split.next().is_some() || parts[0].is_none_or(str::is_empty) {
        let msg = format!("bad face vertex `{token}`; expected `v`, `v/vt`, `v//vn` or `v/vt/vn`");
        return Err(err(at, msg));
    }
    let mut indices = [None; 3];
    for (index, part) in indices.iter_mut().zip(parts) {
        let Some(part) = part.filter(|p| !p.is_empty()) else {
            continue;
        };
        let Ok(value) = part.parse::<i64>() else {
            let msg = format!("bad face vertex `{token}`: `{part}` is not an index");
            return Err(err(at, msg));
        };
        *index = Some(value);
    }
    Ok(indices)
}

/// The 0-based index of the 1-based (or, negative, counted back) OBJ `index` of part `i`
/// (position, texture coordinate, normal) of a face vertex at `at`, with `count` of
/// that part read so far.
fn resolve(
    index: i64,
    i: usize,
    count: usize,
    at: usize,
    err: &impl Fn(usize, String) -> Error,
) -> Result<u32> {
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    const KW: [&str; 3] = ["v", "vt", "vn"];
    if index == 0 || index.unsigned_abs() > count as u64 {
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
    // In range: 1 <= |index| <= count < ABSENT, so neither side can wrap and the result
    // fits a u32 below ABSENT.
    let magnitude = index.unsigned_abs() as usize;
    let zero_based = if index > 0 {
        magnitude - 1
    } else {
        count - magnitude
    };
    Ok(zero_based as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every token the fast reading accepts, it reads as the general one does; the ones it
    /// declines the general one reads (or rejects) by itself.
    #[test]
    fn plain_indices_agree_with_the_general_reading() {
        let parts = [
            "",
            "1",
            "-1",
            "+2",
            "007",
            "x",
            "-",
            "--3",
            "1-2",
            "999999999999999999",
            "1000000000000000000",
            "-999999999999999999",
            "99999999999999999999",
        ];
        let err =
            |_: usize, msg: String| -> Error { Diagnostic::whole_file(Path::new("t"), msg).into() };
        let mut accepted = 0;
        for n in 1..=4 {
            let mut stack = vec![vec![]];
            for _ in 0..n {
                stack = stack
                    .into_iter()
                    .flat_map(|p: Vec<&str>| {
                        parts.iter().map(move |q| [p.clone(), vec![*q]].concat())
                    })
                    .collect();
            }
            for p in stack {
                let token = p.join("/");
                if token.is_empty() {
                    continue;
                }
                let general = spelled_indices(&token, 0, &err);
                if let Some(fast) = plain_indices(&token) {
                    accepted += 1;
                    assert_eq!(Some(fast), general.ok(), "{token}");
                }
            }
        }
        // The common forms do take the fast path.
        for token in [
            "1",
            "1/2",
            "1//3",
            "1/2/3",
            "-1/-2/-3",
            "999999999999999999",
        ] {
            assert!(plain_indices(token).is_some(), "{token}");
        }
        assert!(accepted > 100, "{accepted}");
    }
}
