//! Mesh primitives: triangles (lists, strips and fans, indexed or not) with their
//! positions, normals, texture coordinates and vertex colours, morphed by the node's (or mesh's) default
//! weights and transformed into world coordinates.

use glam::{Mat3, Mat4};

use super::Importer;
use crate::desc::{MeshDesc, ObjectDesc, ShapeDesc};
use crate::{Color, Result, Vec2, Vec3};

impl Importer<'_> {
    /// Reads the triangles of every primitive of `mesh`, morphed by `weights` (one per
    /// morph target, missing ones 0) and placed by `world` (the transform of node `node`).
    pub(super) fn mesh(
        &mut self,
        mesh: &gltf::Mesh,
        world: &Mat4,
        node: usize,
        weights: &[f32],
    ) -> Result<()> {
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
            // Morph targets: deltas of POSITION and NORMAL, weighted.
            let (mut position_deltas, mut normal_deltas) = (Vec::new(), Vec::new());
            for (k, target) in prim.morph_targets().enumerate() {
                let w = f64::from(weights.get(k).copied().unwrap_or(0.0));
                if w == 0.0 {
                    continue;
                }
                let of = |attribute: &str| format!("{attribute} of morph target {k} of {what}");
                if let Some(acc) = target.positions() {
                    let delta = self.attribute(&acc, 3, &of("POSITION"))?;
                    position_deltas.push((w, acc.index(), delta));
                }
                if let Some(acc) = target.normals() {
                    let delta = self.attribute(&acc, 3, &of("NORMAL"))?;
                    normal_deltas.push((w, acc.index(), delta));
                }
            }
            let what_pos = format!("POSITION of {what}");
            let pos = self.morphed(&pos_acc, &what_pos, &position_deltas)?;
            let n = pos.len() / 3;
            for (semantic, _) in prim.attributes() {
                if let gltf::Semantic::Colors(k @ 1..) = semantic {
                    self.warn(format!("{what}: vertex colours COLOR_{k} are not read"));
                }
            }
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
                    .morphed(&acc, &format!("NORMAL of {what}"), &normal_deltas)?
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
            let colors = match prim.get(&gltf::Semantic::Colors(0)) {
                Some(acc) if acc.count() == n => self.colors(&acc, &what)?,
                Some(_) => {
                    self.warn(format!(
                        "{what}: COLOR_0 count differs from POSITION; ignored"
                    ));
                    Vec::new()
                }
                None => Vec::new(),
            };
            let tangents = self.tangents(&prim, n, world, flips, &what)?;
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
                    colors,
                    tangents,
                    indices,
                }),
                material,
            });
        }
        Ok(())
    }

    /// The primitive's TANGENT (xyz turned by the node's transform, w the handedness,
    /// flipped with a mirroring transform), or empty where it has none or a bad one.
    fn tangents(
        &mut self,
        prim: &gltf::Primitive,
        n: usize,
        world: &glam::Mat4,
        flips: bool,
        what: &str,
    ) -> Result<Vec<glam::Vec4>> {
        let Some(acc) = prim.get(&gltf::Semantic::Tangents) else {
            return Ok(Vec::new());
        };
        if acc.count() != n {
            self.warn(format!(
                "{what}: TANGENT count differs from POSITION; ignored"
            ));
            return Ok(Vec::new());
        }
        let mirror = if flips { -1.0 } else { 1.0 };
        let tangents: Vec<glam::Vec4> = self
            .attribute(&acc, 4, &format!("TANGENT of {what}"))?
            .chunks_exact(4)
            .map(|v| {
                let t = world.transform_vector3(Vec3::new(v[0] as f32, v[1] as f32, v[2] as f32));
                let w = if v[3] < 0.0 { -mirror } else { mirror };
                t.normalize_or_zero().extend(w)
            })
            .collect();
        if tangents.iter().any(|t| t.truncate() == Vec3::ZERO) {
            self.warn(format!(
                "{what}: TANGENT has zero or non-finite vectors; tangents from the texture \
                 coordinates are used"
            ));
            return Ok(Vec::new());
        }
        Ok(tangents)
    }

    /// The vertex colours COLOR_0 of primitive `what`: VEC3 or VEC4 of float, or of
    /// normalised unsigned byte or short (glTF 2.0 specification, section 3.7.2.1), linear
    /// RGB multiplying the base colour (section 3.9.2). Floats outside [0, 1] are clamped
    /// with a warning; the alpha of VEC4 colours is not read (a warning when some is
    /// below 1).
    fn colors(&mut self, acc: &gltf::Accessor, what: &str) -> Result<Vec<Color>> {
        use gltf::accessor::DataType;
        let name = format!("accessors[{}] (COLOR_0 of {what})", acc.index());
        let data = self.accessor(acc, &format!("COLOR_0 of {what}"))?;
        let dims = data.dims;
        if dims != 3 && dims != 4 {
            return Err(self.err(format!(
                "{name} has {dims} components per element; COLOR_0 must be VEC3 or VEC4"
            )));
        }
        let allowed = match data.ty {
            DataType::F32 => true,
            DataType::U8 | DataType::U16 => data.normalized,
            _ => false,
        };
        if !allowed {
            return Err(self.err(format!(
                "{name} has components of {:?}{}; COLOR_0 must be float or normalized \
                 unsigned byte or short",
                data.ty,
                if data.normalized { " (normalized)" } else { "" }
            )));
        }
        let values = data.decode();
        if let Some(bad) = values.iter().position(|v| !v.is_finite()) {
            return Err(self.err(format!(
                "{name}: element {} is not a finite number",
                bad / dims
            )));
        }
        if values.iter().any(|v| !(0.0..=1.0).contains(v)) {
            self.warn(format!("{name}: colours outside [0, 1] are clamped to it"));
        }
        if dims == 4 && values.chunks_exact(4).any(|c| c[3] < 1.0) {
            self.warn(format!(
                "{what}: the alpha of COLOR_0 is not read (vertex colours multiply the base \
                 colour only)"
            ));
        }
        Ok(values
            .chunks_exact(dims)
            .map(|c| {
                Color::new(c[0] as f32, c[1] as f32, c[2] as f32).clamp(Color::ZERO, Color::ONE)
            })
            .collect())
    }

    /// A 3-component attribute plus its morph-target deltas, each `(weight, accessor index,
    /// values)`, which must have as many elements.
    fn morphed(
        &self,
        acc: &gltf::Accessor,
        what: &str,
        deltas: &[(f64, usize, Vec<f64>)],
    ) -> Result<Vec<f64>> {
        let mut values = self.attribute(acc, 3, what)?;
        for (w, index, delta) in deltas {
            if delta.len() != values.len() {
                return Err(self.err(format!(
                    "accessors[{index}] (a morph target of {what}) has {} elements, the \
                     attribute {}",
                    delta.len() / 3,
                    values.len() / 3
                )));
            }
            for (v, d) in values.iter_mut().zip(delta) {
                *v += w * d;
            }
        }
        Ok(values)
    }
}
