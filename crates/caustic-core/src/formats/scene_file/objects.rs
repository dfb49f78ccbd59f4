//! Objects and lights: `[[objects]]` (spheres, triangles, quads, OBJ meshes) and
//! `[[lights]]` tables.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

use toml::Spanned;
use toml::de::DeValue;

use super::tables::{LIGHT_TYPES, MeshIn, OBJECT_TYPES, PointLightIn, PolygonIn, SphereIn};
use super::values::show;
use super::{MAX_COORDINATE, Parser};
use crate::desc::{MeshDesc, ObjectDesc, PointLightDesc, SceneDesc, ShapeDesc};
use crate::formats::{gltf, obj, ply};
use crate::{Diagnostic, Error, Result, Vec3};

impl<'a> Parser<'a> {
    pub(super) fn object(
        &self,
        index: usize,
        value: Spanned<DeValue<'a>>,
        names: &HashMap<String, usize>,
        scene: &mut SceneDesc,
    ) -> Result<()> {
        let path = format!("objects[{index}]");
        let p = path.as_str();
        let ty = self.type_of(&value, p, &OBJECT_TYPES)?;
        match ty.as_str() {
            "sphere" => {
                let s: SphereIn = self.de(value, p)?;
                let radius = s.radius.get_ref().0;
                if !(radius > 0.0 && radius <= MAX_COORDINATE) {
                    let msg = format!(
                        "{p}.radius must be > 0 and at most {MAX_COORDINATE:e}, found {radius}"
                    );
                    return Err(self.error(&s.radius.span(), msg));
                }
                let material = self.material_index(&s.material, names, p)?;
                scene.objects.push(ObjectDesc {
                    name: s.name.unwrap_or(path),
                    shape: ShapeDesc::Sphere {
                        center: s.center.get_ref().vec3(),
                        radius,
                    },
                    material,
                });
            }
            "triangle" | "quad" => {
                let s: PolygonIn = self.de(value, p)?;
                let mut mesh = self.polygon(&s, &ty, p)?;
                let material = self.material_index(&s.material, names, p)?;
                // A quad with a normal or bump map gets the texture coordinates of its
                // corners, (0, 0), (1, 0), (1, 1), (0, 1), so that the map has one frame over
                // both its triangles (a triangle's barycentrics already are its own).
                let mapped = scene
                    .materials
                    .get(material as usize)
                    .is_some_and(|m| m.textures.shading.is_some());
                if mapped && ty == "quad" {
                    mesh.uvs = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
                        .map(glam::Vec2::from)
                        .to_vec();
                }
                scene.objects.push(ObjectDesc {
                    name: s.name.unwrap_or(path),
                    shape: ShapeDesc::Mesh(mesh),
                    material,
                });
            }
            _ => {
                let m: MeshIn = self.de(value, p)?;
                self.mesh(m, path, names, scene)?;
            }
        }
        Ok(())
    }

    /// A triangle or quad: corners checked, winding turned to agree with `facing`.
    fn polygon(&self, s: &PolygonIn, ty: &str, p: &str) -> Result<MeshDesc> {
        let want = if ty == "quad" { 4 } else { 3 };
        let corners: Vec<Vec3> = s.corners.get_ref().iter().map(|c| c.vec3()).collect();
        let span = s.corners.span();
        if corners.len() != want {
            let msg = format!(
                "{p}.corners: a {ty} has {want} corners [[x, y, z], ...], found {}",
                corners.len()
            );
            return Err(self.error(&span, msg));
        }
        // Both triangles (0 1 2) and (0 2 3) must have area and turn the same way.
        let normal = |a: Vec3, b: Vec3, c: Vec3| -> Option<Vec3> {
            let (e1, e2) = (b - a, c - a);
            let n = e1.cross(e2);
            let scale = e1.length() * e2.length();
            (n.is_finite() && n.length() > 1e-6 * scale).then_some(n)
        };
        let n = normal(corners[0], corners[1], corners[2]);
        let n2 = if want == 4 {
            normal(corners[0], corners[2], corners[3])
        } else {
            n
        };
        let (Some(n), Some(n2)) = (n, n2) else {
            let msg = format!(
                "{p}.corners: the {ty} has zero area (corners coincide or lie on one line)"
            );
            return Err(self.error(&span, msg));
        };
        if want == 4 {
            let n_unit = n.normalize();
            let size = (corners[2] - corners[0]).length();
            if n.dot(n2) <= 0.0 {
                let msg = format!(
                    "{p}.corners: the corners of a quad must go around it in order \
                     (these cross over)"
                );
                return Err(self.error(&span, msg));
            }
            if n_unit.dot(corners[3] - corners[0]).abs() > 1e-4 * size {
                let msg = format!("{p}.corners: the 4 corners of a quad must lie in one plane");
                return Err(self.error(&span, msg));
            }
        }
        let mut mesh = if want == 4 {
            MeshDesc::quad([corners[0], corners[1], corners[2], corners[3]])
        } else {
            MeshDesc::triangle([corners[0], corners[1], corners[2]])
        };
        if let Some(f) = &s.facing {
            let f_vec = f.get_ref().vec3();
            let Some(f_unit) = f_vec.try_normalize() else {
                return Err(
                    self.error(&f.span(), format!("{p}.facing must not be the zero vector"))
                );
            };
            let d = f_unit.dot(n.normalize());
            if d.abs() < 1e-3 {
                let msg = format!(
                    "{p}.facing {} lies in the plane of the {ty}; it must point to the side the \
                     {ty} faces",
                    show(f_vec.into())
                );
                return Err(self.error(&f.span(), msg));
            }
            if d < 0.0 {
                for t in &mut mesh.indices {
                    t.swap(1, 2);
                }
            }
        }
        Ok(mesh)
    }

    fn mesh(
        &self,
        m: MeshIn,
        path: String,
        names: &HashMap<String, usize>,
        scene: &mut SceneDesc,
    ) -> Result<()> {
        let p = path.as_str();
        let file = m.file.get_ref();
        let file_span = m.file.span();
        let ext = Path::new(file)
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        if !matches!(ext.as_deref(), Some("obj" | "gltf" | "glb" | "ply")) {
            let msg = format!(
                "{p}.file: only Wavefront OBJ (.obj), glTF 2.0 (.gltf, .glb) and PLY (.ply) \
                 models are supported, found \"{file}\""
            );
            return Err(self.error(&file_span, msg));
        }
        let material = match &m.material {
            Some(name) => Some(self.material_index(name, names, p)?),
            None => None,
        };
        // Per-material overrides, by the model's material name.
        let mut overrides: Vec<(String, u32, Spanned<String>, bool)> = Vec::new();
        if let Some(map) = &m.materials {
            if let Some(all) = &m.material {
                let msg = format!(
                    "{p}: give either `material` (for the whole model) or `materials` (per \
                     model material), not both"
                );
                return Err(self.error(&all.span(), msg));
            }
            for (model_name, scene_name) in map.get_ref() {
                let path = format!("{p}.materials.{}", super::key_repr(model_name));
                let index = self.material_index(scene_name, names, &path)?;
                overrides.push((model_name.clone(), index, scene_name.clone(), false));
            }
        }
        let overrides = std::cell::RefCell::new(overrides);
        // The scene material that overrides the model's material `model_name`, if any.
        let override_of = |model_name: &str| -> Option<u32> {
            let short = model_name.rsplit('/').next().unwrap_or(model_name);
            let mut o = overrides.borrow_mut();
            let hit = o.iter_mut().find(|e| e.0 == model_name || e.0 == short)?;
            hit.3 = true;
            Some(hit.1)
        };
        let resolved = self.file.parent().unwrap_or(Path::new("")).join(file);
        let bytes = crate::files::read_input_file(&resolved).map_err(|e| {
            let msg = format!(
                "{p}.file: cannot read the mesh \"{file}\" ({}): {e}",
                resolved.display()
            );
            self.error(&file_span, msg)
        })?;
        let here = Diagnostic::at_offset(self.file, self.text, file_span.start, "");
        let note = |e: Error| -> Error {
            match e {
                Error::Input(mut d) => {
                    let _ = write!(
                        d.message,
                        " (mesh of {p}, {}:{}:{})",
                        here.file.display(),
                        here.line,
                        here.column
                    );
                    Error::Input(d)
                }
                other => other,
            }
        };
        let transform = self.transform(&m, p)?;
        let smooth = m.smooth.unwrap_or(true);
        let base = m.name.clone().unwrap_or(path.clone());
        let limit = Vec3::splat(MAX_COORDINATE);
        let out_of_range = |mesh: &MeshDesc| -> Option<Error> {
            if mesh.positions.iter().all(|v| v.abs().cmple(limit).all()) {
                return None;
            }
            let span = (m.scale.as_ref().map(|s| s.span()))
                .or(m.translate.as_ref().map(|t| t.span()))
                .unwrap_or(file_span.clone());
            let msg =
                format!("{p}: the transformed mesh has coordinates beyond +-{MAX_COORDINATE:e}");
            Some(self.error(&span, msg))
        };
        let unused_overrides = || -> Result<()> {
            match overrides.borrow().iter().find(|e| !e.3) {
                Some((name, _, value, _)) => {
                    let msg = format!(
                        "{p}.materials: the model \"{file}\" has no material named \"{name}\" \
                         (or none of its faces use it)"
                    );
                    Err(self.error(&value.span(), msg))
                }
                None => Ok(()),
            }
        };

        if ext.as_deref() == Some("ply") {
            let Some(material) = material else {
                let msg = format!(
                    "{p}: a PLY mesh has no materials of its own; give the object a `material`"
                );
                return Err(self.error(&file_span, msg));
            };
            unused_overrides()?;
            let data = ply::parse_ply(&bytes, &resolved).map_err(note)?;
            scene.warnings.extend(data.warnings);
            let mut mesh = data.mesh;
            if !smooth {
                mesh.normals.clear();
            }
            transform.apply(&mut mesh);
            if let Some(e) = out_of_range(&mesh) {
                return Err(e);
            }
            scene.objects.push(ObjectDesc {
                name: base,
                shape: ShapeDesc::Mesh(mesh),
                material,
            });
            return Ok(());
        }
        if ext.as_deref() != Some("obj") {
            let model = gltf::parse_gltf(&bytes, &resolved).map_err(note)?;
            for w in &model.warnings {
                scene.warnings.push(format!(
                    "{w} (mesh of {p}, {}:{}:{})",
                    here.file.display(),
                    here.line,
                    here.column
                ));
            }
            let mut model_index: HashMap<u32, u32> = HashMap::new();
            for (k, object) in model.objects.into_iter().enumerate() {
                let ShapeDesc::Mesh(mut mesh) = object.shape else {
                    continue;
                };
                let own = &model.materials[object.material as usize];
                let mat = match material.or_else(|| override_of(&own.name)) {
                    Some(i) => i,
                    None => *model_index.entry(object.material).or_insert_with(|| {
                        scene.materials.push(own.clone());
                        u32::try_from(scene.materials.len() - 1).unwrap_or(u32::MAX)
                    }),
                };
                if !smooth {
                    mesh.normals.clear();
                }
                transform.apply(&mut mesh);
                if let Some(e) = out_of_range(&mesh) {
                    return Err(e);
                }
                scene.objects.push(ObjectDesc {
                    name: if k == 0 && m.name.is_some() {
                        base.clone()
                    } else {
                        format!("{base}/{}", object.name)
                    },
                    shape: ShapeDesc::Mesh(mesh),
                    material: mat,
                });
            }
            return unused_overrides();
        }

        let data = obj::parse_obj(&bytes, &resolved, material.is_none()).map_err(note)?;

        // One object per material: the scene's, or each MTL material used.
        let mut groups: Vec<(u32, String, Vec<&obj::ObjMesh>)> = Vec::new();
        let mut mtl_index: HashMap<usize, u32> = HashMap::new();
        for mesh in &data.meshes {
            let mat = match (material, mesh.material) {
                (Some(i), _) => i,
                (None, Some(k)) if override_of(&data.materials[k].name).is_some() => {
                    override_of(&data.materials[k].name).unwrap_or_default()
                }
                (None, Some(k)) => match mtl_index.get(&k) {
                    Some(&i) => i,
                    None => {
                        let i = u32::try_from(scene.materials.len()).unwrap_or(u32::MAX);
                        scene.materials.push(data.materials[k].clone());
                        mtl_index.insert(k, i);
                        i
                    }
                },
                (None, None) => {
                    let msg = format!(
                        "{p}: group `{}` of \"{file}\" has no MTL material (no `usemtl`, or no \
                         `mtllib`); give the object a `material`",
                        mesh.name
                    );
                    return Err(self.error(&file_span, msg));
                }
            };
            match groups.iter_mut().find(|g| g.0 == mat) {
                Some(g) => g.2.push(mesh),
                None => {
                    let name = match (material, mesh.material) {
                        (None, Some(k)) => {
                            let mtl = &data.materials[k].name;
                            format!("{base}/{}", mtl.rsplit('/').next().unwrap_or(mtl))
                        }
                        _ => base.clone(),
                    };
                    groups.push((mat, name, vec![mesh]));
                }
            }
        }
        for (material, name, meshes) in groups {
            let mut merged = merge(&meshes).ok_or_else(|| {
                self.error(&file_span, format!("{p}: the mesh has too many vertices"))
            })?;
            if !smooth {
                merged.normals.clear();
            }
            transform.apply(&mut merged);
            if let Some(e) = out_of_range(&merged) {
                return Err(e);
            }
            scene.objects.push(ObjectDesc {
                name,
                shape: ShapeDesc::Mesh(merged),
                material,
            });
        }
        unused_overrides()
    }

    fn transform(&self, m: &MeshIn, p: &str) -> Result<Transform> {
        let scale = m.scale.as_ref().map_or(Vec3::ONE, |s| s.get_ref().vec3());
        if let Some(s) = &m.scale
            && scale.abs().min_element() == 0.0
        {
            let msg = format!(
                "{p}.scale must not be zero in any axis, found {}",
                show(scale.into())
            );
            return Err(self.error(&s.span(), msg));
        }
        let r = m.rotate.as_ref().map_or(Vec3::ZERO, |r| r.get_ref().vec3());
        let rotation = glam::Mat3::from_rotation_z(r.z.to_radians())
            * glam::Mat3::from_rotation_y(r.y.to_radians())
            * glam::Mat3::from_rotation_x(r.x.to_radians());
        Ok(Transform {
            linear: rotation * glam::Mat3::from_diagonal(scale),
            normal: rotation * glam::Mat3::from_diagonal(scale.recip()),
            translate: m
                .translate
                .as_ref()
                .map_or(Vec3::ZERO, |t| t.get_ref().vec3()),
            flips: scale.x * scale.y * scale.z < 0.0,
        })
    }

    // --- lights -------------------------------------------------------------------------

    pub(super) fn light(
        &self,
        index: usize,
        value: Spanned<DeValue<'a>>,
    ) -> Result<PointLightDesc> {
        let path = format!("lights[{index}]");
        let p = path.as_str();
        self.type_of(&value, p, &LIGHT_TYPES)?;
        let l: PointLightIn = self.de(value, p)?;
        Ok(PointLightDesc {
            position: l.position.get_ref().vec3(),
            intensity: self.nonneg_color(&l.intensity, &format!("{p}.intensity"))?,
        })
    }
}

/// Scale, then rotate (about x, then y, then z), then translate.
struct Transform {
    linear: glam::Mat3,
    normal: glam::Mat3,
    translate: Vec3,
    flips: bool,
}

impl Transform {
    fn apply(&self, mesh: &mut MeshDesc) {
        for v in &mut mesh.positions {
            *v = self.linear * *v + self.translate;
        }
        for n in &mut mesh.normals {
            *n = (self.normal * *n).normalize_or_zero();
        }
        if mesh.normals.contains(&Vec3::ZERO) {
            mesh.normals.clear();
        }
        if self.flips {
            // A mirroring transform turns the winding; turn it back so fronts stay fronts.
            for t in &mut mesh.indices {
                t.swap(1, 2);
            }
        }
    }
}

/// Concatenates meshes; normals and uvs survive only when every part has them.
fn merge(meshes: &[&obj::ObjMesh]) -> Option<MeshDesc> {
    let mut out = MeshDesc::default();
    let all_normals = meshes.iter().all(|m| !m.mesh.normals.is_empty());
    let all_uvs = meshes.iter().all(|m| !m.mesh.uvs.is_empty());
    for m in meshes {
        let offset = u32::try_from(out.positions.len()).ok()?;
        u32::try_from(out.positions.len() + m.mesh.positions.len()).ok()?;
        out.positions.extend_from_slice(&m.mesh.positions);
        if all_normals {
            out.normals.extend_from_slice(&m.mesh.normals);
        }
        if all_uvs {
            out.uvs.extend_from_slice(&m.mesh.uvs);
        }
        out.indices
            .extend(m.mesh.indices.iter().map(|t| t.map(|i| i + offset)));
    }
    Some(out)
}
