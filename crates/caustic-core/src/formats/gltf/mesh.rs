//! Mesh primitives: triangles (lists, strips and fans, indexed or not) with their
//! positions, normals and texture coordinates transformed into world coordinates.

use glam::{Mat3, Mat4};

use super::Importer;
use crate::desc::{MeshDesc, ObjectDesc, ShapeDesc};
use crate::{Result, Vec2, Vec3};

impl Importer<'_> {
    /// Reads the triangles of every primitive of `mesh`, placed by `world` (the transform
    /// of node `node`).
    pub(super) fn mesh(&mut self, mesh: &gltf::Mesh, world: &Mat4, node: usize) -> Result<()> {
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
                    let data = self.accessor(&acc, &format!("indices of {what}"))?;
                    if data.dims != 1 {
                        return Err(self.err(format!(
                            "accessors[{}] (indices of {what}) must be SCALAR",
                            acc.index()
                        )));
                    }
                    let data = data.decode();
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
}
