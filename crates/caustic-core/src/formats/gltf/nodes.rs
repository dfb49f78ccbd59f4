//! The node hierarchy: the default scene's nodes (else the first scene's, else every root
//! node), walked depth-first with their transforms composed, each node's mesh, camera and
//! light read in world coordinates. A mesh that several nodes place is read once, in its
//! own coordinates, and each node's placement becomes an instance of it (stored once: see
//! `accel::instances`); a mirroring placement, or one with morph weights of its own, is
//! read into world coordinates as before.

use glam::{Affine3A, Mat4};
use std::collections::HashMap;
use std::sync::Arc;

use super::Importer;
use crate::Result;
use crate::desc::{InstanceDesc, MeshDesc, ObjectDesc, ShapeDesc};
use crate::formats::model::Model;

/// A shared mesh's primitives as read in mesh coordinates: name, mesh, material.
type SharedPrimitives = Vec<(String, Arc<MeshDesc>, u32)>;

impl Importer<'_> {
    /// Reads the whole model.
    pub(super) fn run(mut self) -> Result<Model> {
        let doc = self.doc.clone();
        let roots: Vec<usize> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => {
                // No scene: every node that is nobody's child.
                let mut child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        child[c.index()] = true;
                    }
                }
                (0..child.len()).filter(|&i| !child[i]).collect()
            }
        };
        if doc.skins().next().is_some() {
            self.warn("skins are not supported: skinned meshes are rendered in their bind pose");
        }
        if doc.animations().next().is_some() {
            self.warn("animations are ignored (the model is rendered at rest)");
        }
        let nodes: Vec<gltf::Node> = doc.nodes().collect();
        let mut placements_of_mesh = vec![0usize; doc.meshes().len()];
        for node in &nodes {
            if let Some(mesh) = node.mesh() {
                placements_of_mesh[mesh.index()] += 1;
            }
        }
        let mut shared: HashMap<usize, SharedPrimitives> = HashMap::new();
        // Depth-first, with the path held to catch cycles.
        let mut stack: Vec<(usize, Mat4, usize)> = roots
            .iter()
            .rev()
            .map(|&r| (r, Mat4::IDENTITY, 0))
            .collect();
        let mut path: Vec<usize> = Vec::new();
        let mut visits = 0usize;
        while let Some((index, parent, depth)) = stack.pop() {
            path.truncate(depth);
            if path.contains(&index) {
                return Err(self.err(format!(
                    "nodes[{index}] is its own ancestor: the node hierarchy has a cycle"
                )));
            }
            visits += 1;
            if visits > 10_000_000 {
                return Err(self.err("the node hierarchy is too large (over 10^7 node instances)"));
            }
            path.push(index);
            let node = nodes[index].clone();
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            if !world.is_finite() {
                return Err(self.err(format!("nodes[{index}]: its transform is not finite")));
            }
            if let Some(mesh) = node.mesh() {
                if node.skin().is_some() {
                    self.warn(format!(
                        "nodes[{index}]: skins are not read; the mesh is in its bind pose"
                    ));
                }
                // A node's morph weights override its mesh's defaults.
                let weights = node.weights().or(mesh.weights()).unwrap_or_default();
                let instanced = placements_of_mesh[mesh.index()] > 1
                    && node.weights().is_none()
                    && glam::Mat3::from_mat4(world).determinant() > 0.0;
                if instanced {
                    let primitives = match shared.entry(mesh.index()) {
                        std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
                        std::collections::hash_map::Entry::Vacant(e) => {
                            e.insert(self.primitives_in_mesh_space(&mesh, index, weights)?)
                        }
                    };
                    self.place(primitives, &world, index)?;
                } else {
                    self.mesh(&mesh, &world, index, weights)?;
                }
            }
            if let Some(camera) = node.camera() {
                self.camera(&camera, &world);
            }
            if let Some(light) = node.light() {
                self.light(&light, &world);
            }
            for child in node.children().collect::<Vec<_>>().into_iter().rev() {
                stack.push((child.index(), world, depth + 1));
            }
        }
        self.model.materials = std::mem::take(&mut self.materials);
        Ok(self.model)
    }

    /// The primitives of `mesh` read in its own coordinates (first placed by node `node`).
    fn primitives_in_mesh_space(
        &mut self,
        mesh: &gltf::Mesh,
        node: usize,
        weights: &[f32],
    ) -> Result<SharedPrimitives> {
        let before = self.model.objects.len();
        self.mesh(mesh, &Mat4::IDENTITY, node, weights)?;
        let read = self.model.objects.split_off(before);
        Ok(read
            .into_iter()
            .filter_map(|o| match o.shape {
                ShapeDesc::Mesh(m) => Some((o.name, Arc::new(m), o.material)),
                _ => None,
            })
            .collect())
    }

    /// Places the shared `primitives` by node `node`'s transform `world`.
    fn place(&mut self, primitives: &SharedPrimitives, world: &Mat4, node: usize) -> Result<()> {
        let to_world = Affine3A::from_mat4(*world);
        for (name, mesh, material) in primitives {
            let mut min = glam::Vec3::INFINITY;
            let mut max = glam::Vec3::NEG_INFINITY;
            let shape = ShapeDesc::Instance(InstanceDesc {
                mesh: mesh.clone(),
                to_world,
            });
            shape.grow_bounds(&mut min, &mut max);
            if !min.is_finite() || !max.is_finite() || min.abs().max(max.abs()).max_element() > 1e15
            {
                if mesh.positions.is_empty() {
                    continue;
                }
                return Err(self.err(format!(
                    "{name}: the transformed positions (node {node}) are out of range"
                )));
            }
            self.model.objects.push(ObjectDesc {
                name: name.clone(),
                shape,
                material: *material,
            });
        }
        Ok(())
    }
}
