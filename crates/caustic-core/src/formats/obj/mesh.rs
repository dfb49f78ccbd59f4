//! Assembly of the scanned faces into meshes: one per run of faces that share a group
//! (`o`/`g`) and a material (`usemtl`), triangulated as fans, with a vertex for each
//! distinct position/texture coordinate/normal triple of the run, numbered in the order
//! first used.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::ops::Range;
use std::path::Path;

use super::ObjMesh;
use super::scanner::{Corner, Event, ObjScan};
use crate::desc::MeshDesc;
use crate::{Diagnostic, Result, Vec2, Vec3};

/// The meshes of `scan`. `libraries` holds, for each `mtllib` line, the names of the
/// materials it defined (none when they were not read): a `usemtl` names the last
/// material of that name from the libraries before it, numbered across all libraries.
pub(super) fn assemble(
    scan: &ObjScan,
    libraries: &[Vec<&str>],
    path: &Path,
) -> Result<Vec<ObjMesh>> {
    let mut known: HashMap<&str, usize> = HashMap::new();
    let mut defined = 0;
    let mut run = Run {
        scan,
        path,
        name: "unnamed_object".to_string(),
        material: None,
        start: 0,
        meshes: Vec::new(),
        numbering: Numbering {
            first: vec![NONE; scan.positions.len()],
            others: HashMap::default(),
        },
    };
    for (faces, event) in &scan.events {
        match event {
            Event::Group(name) => {
                run.end(*faces)?;
                run.name.clone_from(name);
            }
            Event::UseMtl(i) => {
                let material = known.get(scan.usemtl[*i].0.as_str()).copied();
                if material != run.material {
                    run.end(*faces)?;
                    run.material = material;
                }
            }
            Event::MtlLib(i) => {
                for (k, name) in libraries[*i].iter().enumerate() {
                    known.insert(name, defined + k);
                }
                defined += libraries[*i].len();
            }
        }
    }
    run.end(scan.face_ends.len())?;
    Ok(run.meshes)
}

/// The faces since the last change of group or material.
struct Run<'a> {
    scan: &'a ObjScan,
    path: &'a Path,
    name: String,
    material: Option<usize>,
    /// The first face of the run.
    start: usize,
    meshes: Vec<ObjMesh>,
    numbering: Numbering,
}

/// No vertex yet.
const NONE: u32 = u32::MAX;

/// Finds the vertex of a run that a corner already has, without hashing the common case:
/// most positions have one texture coordinate and normal in a run, so a table indexed by
/// position holds the first vertex at each, and only the other corners at a position go
/// in a hash map. (Hashing every corner was the largest sequential part of loading a
/// million-triangle OBJ.) Kept across runs and cleared of each run's entries after it.
struct Numbering {
    /// For each position of the file, the first vertex of the run at it, or [`NONE`].
    first: Vec<u32>,
    /// The vertices of the run whose corner is not its position's first.
    others: HashMap<Corner, u32, BuildHasherDefault<CornerHasher>>,
}

impl Run<'_> {
    /// Ends the run before face `end`: its mesh, if it has a triangle of non-zero area.
    fn end(&mut self, end: usize) -> Result<()> {
        if end > self.start {
            let mesh = triangulate(self.scan, self.start..end, self.path, &mut self.numbering)?;
            self.start = end;
            if !mesh.indices.is_empty() {
                self.meshes.push(ObjMesh {
                    name: self.name.clone(),
                    mesh,
                    material: self.material,
                });
            }
        }
        Ok(())
    }
}

/// The mesh of `faces`. Normals are made unit length and kept only when every vertex has
/// a non-zero one; texture coordinates are flipped in v and kept only when every vertex
/// has one. Zero-area triangles are dropped (their vertices stay).
fn triangulate(
    scan: &ObjScan,
    faces: Range<usize>,
    path: &Path,
    numbering: &mut Numbering,
) -> Result<MeshDesc> {
    let Numbering { first, others } = numbering;
    // The corner of each vertex, in order.
    let mut corners: Vec<Corner> = Vec::new();
    let mut mesh = MeshDesc::default();
    let mut triangles = Vec::new();
    let mut vertex = |c: Corner| -> Result<u32> {
        let at = first[c.position()];
        if at != NONE && corners[at as usize] == c {
            return Ok(at);
        }
        if let Some(&i) = others.get(&c) {
            return Ok(i);
        }
        let i = u32::try_from(mesh.positions.len()).map_err(|_| {
            Diagnostic::whole_file(path, "an OBJ group has more than 2^32 vertices")
        })?;
        // Vertex NONE (the 2^32nd) cannot mark a slot; it goes in the map.
        if at == NONE && i != NONE {
            first[c.position()] = i;
        } else {
            others.insert(c, i);
        }
        corners.push(c);
        mesh.positions.push(scan.positions[c.position()]);
        if let Some(t) = c.texcoord() {
            let uv = scan.texcoords[t];
            mesh.uvs.push(Vec2::new(uv.x, 1.0 - uv.y));
        }
        if let Some(n) = c.normal() {
            mesh.normals.push(scan.normals[n].normalize_or_zero());
        }
        Ok(i)
    };
    for f in faces {
        let corners = scan.face(f);
        for k in 2..corners.len() {
            let t = [
                vertex(corners[0])?,
                vertex(corners[k - 1])?,
                vertex(corners[k])?,
            ];
            triangles.push(t);
        }
    }
    for c in &corners {
        first[c.position()] = NONE;
    }
    others.clear();
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.normals.contains(&Vec3::ZERO) {
        mesh.normals.clear();
    }
    if mesh.uvs.len() != n {
        mesh.uvs.clear();
    }
    let positions = &mesh.positions;
    triangles.retain(|t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        (b - a).cross(c - a).length_squared() > 0.0
    });
    mesh.indices = triangles;
    Ok(mesh)
}

/// A multiply-rotate hash for [`Corner`]s (a few small integers), cheaper than the
/// default SipHash; the numbering does not depend on the hash. The final fold mixes the
/// high bits of the product into the low ones that choose the bucket.
#[derive(Default)]
struct CornerHasher(u64);

impl Hasher for CornerHasher {
    fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.write_u64(u64::from(*b));
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_usize(&mut self, x: usize) {
        self.write_u64(x as u64);
    }

    fn finish(&self) -> u64 {
        self.0 ^ (self.0 >> 29)
    }
}
