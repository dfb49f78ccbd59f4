//! Assembly of the scanned faces into meshes: one per run of faces that share a group
//! (`o`/`g`) and a material (`usemtl`), triangulated as fans, with a vertex for each
//! distinct position/texture coordinate/normal triple of the run, numbered in the order
//! first used.

use std::collections::HashMap;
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
}

impl Run<'_> {
    /// Ends the run before face `end`: its mesh, if it has a triangle of non-zero area.
    fn end(&mut self, end: usize) -> Result<()> {
        if end > self.start {
            let mesh = triangulate(self.scan, self.start..end, self.path)?;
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
fn triangulate(scan: &ObjScan, faces: Range<usize>, path: &Path) -> Result<MeshDesc> {
    let mut numbers: HashMap<Corner, u32> = HashMap::new();
    let mut mesh = MeshDesc::default();
    let mut triangles = Vec::new();
    let mut vertex = |c: Corner| -> Result<u32> {
        if let Some(&i) = numbers.get(&c) {
            return Ok(i);
        }
        let i = u32::try_from(mesh.positions.len()).map_err(|_| {
            Diagnostic::whole_file(path, "an OBJ group has more than 2^32 vertices")
        })?;
        mesh.positions.push(scan.positions[c.v]);
        if let Some(t) = c.vt {
            let uv = scan.texcoords[t];
            mesh.uvs.push(Vec2::new(uv.x, 1.0 - uv.y));
        }
        if let Some(n) = c.vn {
            mesh.normals.push(scan.normals[n].normalize_or_zero());
        }
        numbers.insert(c, i);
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
