//! The node hierarchy: the default scene's nodes (else the first scene's, else every root
//! node), walked depth-first with their transforms composed, each node's mesh, camera and
//! light read in world coordinates.

use glam::Mat4;

use super::Importer;
use crate::Result;
use crate::formats::model::Model;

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
                self.mesh(&mesh, &world, index, weights)?;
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
}
