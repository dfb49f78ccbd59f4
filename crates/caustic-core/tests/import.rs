//! Model import: glTF 2.0 (embedded, external and GLB buffers; node hierarchies; materials;
//! textures; alpha masks; cameras and lights; bad files) and OBJ/MTL (material mapping,
//! textures, lenient loading), all from small files written here in a temp directory.

use caustic_core::desc::{IntegratorKind, ShapeDesc};
use caustic_core::formats::{Model, load_model, load_model_scene, load_scene_file};
use caustic_core::geometry::Ray;
use caustic_core::integrator::{Integrator, TraceStats};
use caustic_core::light::Light;
use caustic_core::material::Bsdf;
use caustic_core::sampling::Sampler;
use caustic_core::texture::{ImageData, ShadingMap, Texture, UvTransform, Wrap};
use caustic_core::world::Scene;
use caustic_core::{Color, Error};
use glam::{Vec2, Vec3, Vec3A, Vec4};
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-import-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A PNG of `w` x `h` RGBA pixels, row-major from the top.
fn png(w: u32, h: u32, px: &[[u8; 4]]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, w, h);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().unwrap();
    writer.write_image_data(px.as_flattened()).unwrap();
    writer.finish().unwrap();
    out
}

// ---------------------------------------------------------------------------------------
// A small glTF writer: one binary buffer, accessors appended to it.

#[derive(Default)]
struct Gltf {
    bin: Vec<u8>,
    views: Vec<String>,
    accessors: Vec<String>,
}

impl Gltf {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(format!(
            r#"{{"buffer": 0, "byteOffset": {offset}, "byteLength": {}}}"#,
            bytes.len()
        ));
        self.views.len() - 1
    }

    fn floats(&mut self, v: &[f32], ty: &str) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let n = match ty {
            "VEC2" => 2,
            "VEC3" => 3,
            _ => 1,
        };
        let (min, max) = if ty == "VEC3" {
            let mut mn = [f32::INFINITY; 3];
            let mut mx = [f32::NEG_INFINITY; 3];
            for p in v.chunks(3) {
                for k in 0..3 {
                    mn[k] = mn[k].min(p[k]);
                    mx[k] = mx[k].max(p[k]);
                }
            }
            (format!(r#", "min": {mn:?}, "max": {mx:?}"#), String::new())
        } else {
            (String::new(), String::new())
        };
        self.accessors.push(format!(
            r#"{{"bufferView": {view}, "componentType": 5126, "count": {}, "type": "{ty}"{min}{max}}}"#,
            v.len() / n
        ));
        self.accessors.len() - 1
    }

    fn indices(&mut self, v: &[u16]) -> usize {
        let bytes: Vec<u8> = v.iter().flat_map(|f| f.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors.push(format!(
            r#"{{"bufferView": {view}, "componentType": 5123, "count": {}, "type": "SCALAR"}}"#,
            v.len()
        ));
        self.accessors.len() - 1
    }

    /// The JSON with `rest` (top-level members after the arrays) and the buffer `uri`
    /// (`None` for a GLB's binary chunk).
    fn json(&self, uri: Option<&str>, rest: &str) -> String {
        let uri = uri.map_or(String::new(), |u| format!(r#", "uri": "{u}""#));
        format!(
            r#"{{"asset": {{"version": "2.0"}},
 "buffers": [{{"byteLength": {}{uri}}}],
 "bufferViews": [{}],
 "accessors": [{}],
 {rest}}}"#,
            self.bin.len(),
            self.views.join(","),
            self.accessors.join(",")
        )
    }

    fn data_uri(&self) -> String {
        format!("data:application/octet-stream;base64,{}", base64(&self.bin))
    }

    fn glb(&self, rest: &str) -> Vec<u8> {
        let mut json = self.json(None, rest).into_bytes();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::new();
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// A unit quad in the xy plane (z = 0) facing +z, corners (0,0) (1,0) (1,1) (0,1), with
/// uvs of glTF orientation (v down: the top edge y = 1 has v = 0).
fn quad(g: &mut Gltf) -> (usize, usize, usize) {
    let pos = g.floats(
        &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0, 0.0],
        "VEC3",
    );
    let uv = g.floats(&[0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "VEC2");
    let idx = g.indices(&[0, 1, 2, 0, 2, 3]);
    (pos, uv, idx)
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Object `i`'s mesh in world coordinates (an instance's carried there).
fn mesh(model: &Model, i: usize) -> caustic_core::desc::MeshDesc {
    match &model.objects[i].shape {
        ShapeDesc::Mesh(m) => m.clone(),
        ShapeDesc::Instance(inst) => caustic_core::desc::MeshDesc {
            positions: inst
                .mesh
                .positions
                .iter()
                .map(|&p| inst.to_world.transform_point3(p))
                .collect(),
            ..(*inst.mesh).clone()
        },
        other => panic!("not a mesh: {other:?}"),
    }
}

#[track_caller]
fn input_error(r: caustic_core::Result<Model>) -> String {
    match r {
        Err(Error::Input(d)) => d.to_string(),
        Err(e) => panic!("expected an input error, got {e}"),
        Ok(_) => panic!("expected an error"),
    }
}

#[track_caller]
fn close(a: Vec3, b: Vec3) {
    assert!((a - b).length() < 1e-5, "{a} != {b}");
}

// ---------------------------------------------------------------------------------------
// glTF geometry.

#[test]
fn gltf_node_hierarchy_transforms_and_primitives() {
    let dir = temp_dir("hierarchy");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let tri = g.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    // Parent: translate (10, 0, 0), scale 2. Child: rotate 90 degrees about z (quaternion
    // [0, 0, sin 45, cos 45]), translate (0, 1, 0) in the parent's frame.
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rest = format!(
        r#""meshes": [{{"name": "m", "primitives": [
            {{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}},
            {{"attributes": {{"POSITION": {tri}}}}}]}}],
         "nodes": [
            {{"children": [1], "translation": [10, 0, 0], "scale": [2, 2, 2]}},
            {{"mesh": 0, "rotation": [0, 0, {s}, {s}], "translation": [0, 1, 0]}}],
         "scenes": [{{"nodes": [0]}}], "scene": 0"#
    );
    let p = write(&dir, "h.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.objects.len(), 2, "two primitives");
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    // World = T(10,0,0) S(2) T(0,1,0) R(90 z): (1,0,0) -> R (0,1,0) -> +(0,1,0) (0,2,0)
    // -> S (0,4,0) -> T (10,4,0).
    let q = mesh(&model, 0);
    assert_eq!(q.indices.len(), 2);
    close(q.positions[0], Vec3::new(10.0, 2.0, 0.0));
    close(q.positions[1], Vec3::new(10.0, 4.0, 0.0));
    close(q.positions[2], Vec3::new(8.0, 4.0, 0.0));
    // The non-indexed triangle.
    let t = mesh(&model, 1);
    assert_eq!(t.indices, vec![[0, 1, 2]]);
    close(t.positions[2], Vec3::new(8.0, 2.0, 0.0));
    // A mirroring scale keeps the front face: the winding is turned.
    let rest_mirror = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {tri}}}}}]}}],
         "nodes": [{{"mesh": 0, "scale": [-1, 1, 1]}}]"#
    );
    let p = write(
        &dir,
        "mirror.gltf",
        g.json(Some(&g.data_uri()), &rest_mirror),
    );
    let model = load_model(&p).unwrap();
    let m = mesh(&model, 0);
    let n = (m.positions[m.indices[0][1] as usize] - m.positions[m.indices[0][0] as usize])
        .cross(m.positions[m.indices[0][2] as usize] - m.positions[m.indices[0][0] as usize]);
    assert!(n.z > 0.0, "front face kept: {n}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_nodes_sharing_a_mesh_are_instances_of_it() {
    let dir = temp_dir("instances");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    // Three nodes place mesh 0: two by orientation-keeping transforms (instances of one
    // shared mesh), one mirrored (read into world coordinates, its winding turned).
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [
            {{"mesh": 0, "translation": [5, 0, 0]}},
            {{"mesh": 0, "scale": [2, 3, 1]}},
            {{"mesh": 0, "scale": [-1, 1, 1]}}]"#
    );
    let p = write(&dir, "shared.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.objects.len(), 3);
    let instance = |i: usize| match &model.objects[i].shape {
        ShapeDesc::Instance(inst) => inst.clone(),
        other => panic!("object {i} is not an instance: {other:?}"),
    };
    let (a, b) = (instance(0), instance(1));
    assert!(
        std::sync::Arc::ptr_eq(&a.mesh, &b.mesh),
        "one mesh, stored once"
    );
    close(a.mesh.positions[2], Vec3::new(1.0, 1.0, 0.0));
    close(
        a.to_world.transform_point3(a.mesh.positions[2]),
        Vec3::new(6.0, 1.0, 0.0),
    );
    close(
        b.to_world.transform_point3(b.mesh.positions[2]),
        Vec3::new(2.0, 3.0, 0.0),
    );
    let mirrored = mesh(&model, 2);
    close(mirrored.positions[1], Vec3::new(-1.0, 0.0, 0.0));
    // The scene sees the instances where the transforms put them.
    let scene = caustic_core::world::Scene::build(&caustic_core::desc::SceneDesc {
        objects: model.objects.clone(),
        materials: model.materials.clone(),
        ..Default::default()
    });
    assert_eq!(scene.stats().triangles, 6);
    for (x, y, hit) in [
        (5.5, 0.5, true),
        (1.5, 2.5, true),
        (-0.5, 0.5, true),
        (3.5, 0.5, false),
    ] {
        let ray = caustic_core::geometry::Ray::new(
            glam::Vec3A::new(x, y, 5.0),
            glam::Vec3A::new(0.0, 0.0, -1.0),
        );
        let found = scene.intersect(&ray);
        assert_eq!(found.is_some(), hit, "ray at ({x}, {y})");
        if let Some(h) = found {
            assert!((h.t - 5.0).abs() < 1e-5);
            assert!(
                h.front_face,
                "each placement faces +z, as its node makes it"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_embedded_external_and_glb_buffers_agree() {
    let dir = temp_dir("buffers");
    let mut g = Gltf::default();
    let (pos, uv, idx) = quad(&mut g);
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}, "TEXCOORD_0": {uv}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0, "translation": [0, 0, -2]}}]"#
    );
    let embedded = write(&dir, "e.gltf", g.json(Some(&g.data_uri()), &rest));
    write(&dir, "quad data.bin", &g.bin);
    let external = write(&dir, "x.gltf", g.json(Some("quad%20data.bin"), &rest));
    let glb = write(&dir, "b.glb", g.glb(&rest));
    let a = load_model(&embedded).unwrap();
    let b = load_model(&external).unwrap();
    let c = load_model(&glb).unwrap();
    assert_eq!(a.objects, b.objects);
    assert_eq!(a.objects, c.objects);
    let m = mesh(&a, 0);
    assert_eq!(m.uvs[2], Vec2::new(1.0, 0.0));
    close(m.positions[2], Vec3::new(1.0, 1.0, -2.0));
    // A missing external buffer is named.
    std::fs::remove_file(dir.join("quad data.bin")).unwrap();
    let e = input_error(load_model(&external));
    assert!(e.contains("buffers[0] (quad%20data.bin)"), "{e}");
    assert!(e.contains("quad data.bin"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_bad_files_name_what_is_wrong() {
    let dir = temp_dir("bad");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let good = |g: &Gltf, prim: &str| {
        g.json(
            Some(&g.data_uri()),
            &format!(r#""meshes": [{{"primitives": [{prim}]}}], "nodes": [{{"mesh": 0}}]"#),
        )
    };
    let cases: Vec<(String, &str)> = vec![
        (
            "{ \"asset\": {\"version\": \"2.0\"},\n  \"nodes\": [ }".into(),
            "invalid glTF JSON",
        ),
        (
            good(&g, r#"{"attributes": {"POSITION": 17}}"#),
            "meshes[0].primitives[0].attributes[\"POSITION\"]: accessor 17 does not exist",
        ),
        (
            good(&g, &format!(r#"{{"attributes": {{"NORMAL": {pos}}}}}"#)),
            "attributes[\"POSITION\"]: Missing data",
        ),
        (
            // Indices that point past the vertices.
            {
                let mut g2 = Gltf::default();
                let (p2, _, _) = quad(&mut g2);
                let bad = g2.indices(&[0, 1, 9]);
                good(
                    &g2,
                    &format!(r#"{{"attributes": {{"POSITION": {p2}}}, "indices": {bad}}}"#),
                )
            },
            "index 2 is 9, but the primitive has 4 vertices",
        ),
        (
            // A buffer shorter than its byteLength.
            good(
                &g,
                &format!(r#"{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}"#),
            )
            .replace(
                &format!("\"byteLength\": {}", g.bin.len()),
                "\"byteLength\": 4000",
            ),
            "buffers[0] holds",
        ),
        (
            // A node that is its own child.
            g.json(
                Some(&g.data_uri()),
                &format!(
                    r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}}}]}}],
                     "nodes": [{{"mesh": 0, "children": [1]}}, {{"children": [0]}}],
                     "scenes": [{{"nodes": [0]}}]"#
                ),
            ),
            "cycle",
        ),
        ("glTF\u{2}\0\0\0garbage".into(), "GLB"),
    ];
    for (k, (text, want)) in cases.iter().enumerate() {
        let p = write(&dir, &format!("bad{k}.gltf"), text);
        let e = input_error(load_model(&p));
        assert!(e.contains(want), "case {k}: {e}");
        assert!(
            e.contains(&format!("bad{k}.gltf")),
            "case {k} names the file: {e}"
        );
    }
    // The JSON error has a line and column.
    let p = dir.join("bad0.gltf");
    let Err(Error::Input(d)) = load_model(&p) else {
        panic!()
    };
    assert_eq!(d.line, 2, "{d}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_positions_without_bounds_load() {
    // The schema requires min and max on POSITION accessors; nothing here needs them, and
    // exporters leave them out.
    let dir = temp_dir("nobounds");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let accessor = &mut g.accessors[pos];
    let bounds = accessor.find(r#", "min""#).unwrap();
    accessor.replace_range(bounds..accessor.len() - 1, "");
    assert!(!accessor.contains("max"), "{accessor}");
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "nobounds.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.objects.len(), 1);
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_sparse_accessor_without_a_view_cannot_ask_for_gigabytes() {
    // 715M zero vertices with one sparse value: 17 GB as f64 from a file of a few hundred
    // bytes. Refused before anything is allocated.
    let dir = temp_dir("sparse-huge");
    let mut g = Gltf::default();
    let (_, _, idx) = quad(&mut g);
    let indices = g.view(&0u32.to_le_bytes());
    let values = g.view(&[1.0f32, 2.0, 3.0].map(f32::to_le_bytes).concat());
    g.accessors.push(format!(
        r#"{{"componentType": 5126, "count": 715000000, "type": "VEC3",
            "min": [0, 0, 0], "max": [1, 2, 3],
            "sparse": {{"count": 1,
                "indices": {{"bufferView": {indices}, "componentType": 5125}},
                "values": {{"bufferView": {values}}}}}}}"#
    ));
    let pos = g.accessors.len() - 1;
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "huge.gltf", g.json(Some(&g.data_uri()), &rest));
    let e = input_error(load_model(&p));
    assert!(
        e.contains("without a buffer view") && e.contains("MB"),
        "{e}"
    );
    assert!(e.contains(&format!("accessors[{pos}]")), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_morph_targets_apply_the_default_weights() {
    // One triangle, two POSITION targets; the mesh's weights (0.5, 0.25) for the first
    // node, the second node's own (1, 0) overriding them. Vertex colours are read.
    let dir = temp_dir("morph");
    let mut g = Gltf::default();
    let pos = g.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
    let d1 = g.floats(&[0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "VEC3");
    let d2 = g.floats(&[0.0, 0.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0], "VEC3");
    let colors = g.floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "VEC3");
    let idx = g.indices(&[0, 1, 2]);
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}, "COLOR_0": {colors}}},
            "indices": {idx}, "targets": [{{"POSITION": {d1}}}, {{"POSITION": {d2}}}]}}],
            "weights": [0.5, 0.25]}}],
         "nodes": [{{"mesh": 0}}, {{"mesh": 0, "weights": [1.0, 0.0]}}]"#
    );
    let p = write(&dir, "morph.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.objects.len(), 2);
    let mesh_weights = [
        Vec3::new(0.0, 0.0, 1.0),
        Vec3::new(2.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    let node_weights = [
        Vec3::new(0.0, 0.0, 2.0),
        Vec3::new(1.0, 0.0, 0.0),
        Vec3::new(0.0, 1.0, 0.0),
    ];
    assert_eq!(mesh(&model, 0).positions, mesh_weights);
    assert_eq!(mesh(&model, 1).positions, node_weights);
    // Vertex colours are read (no longer a warning), unaffected by the morph.
    for i in 0..2 {
        assert_eq!(mesh(&model, i).colors[1], Color::new(0.0, 1.0, 0.0));
    }
    let w = model.warnings.join("\n");
    assert!(!w.contains("COLOR_0"), "{w}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_unsupported_extensions_are_warnings() {
    let dir = temp_dir("ext");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let rest = format!(
        r#""extensionsUsed": ["KHR_materials_sheen", "KHR_lights_punctual", "EXT_fancy"],
         "extensionsRequired": ["EXT_fancy"],
         "meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "ext.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.objects.len(), 1);
    let w = model.warnings.join("\n");
    assert!(w.contains("KHR_materials_sheen is not supported"), "{w}");
    assert!(
        w.contains("EXT_fancy is required by the file, but not supported"),
        "{w}"
    );
    assert!(!w.contains("KHR_lights_punctual"), "{w}");
    assert_eq!(model.warnings.len(), 2, "{w}");
    let (_, log) = load_model_scene(&p).unwrap();
    assert!(log.iter().any(|l| l.contains("EXT_fancy")), "{log:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// glTF materials, textures, cameras and lights.

#[test]
fn gltf_materials_map_onto_caustic_materials() {
    let dir = temp_dir("materials");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let mats = [
        // 0: smooth metal
        r#"{"name": "chrome", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.8, 0.7, 1], "metallicFactor": 1, "roughnessFactor": 0}}"#,
        // 1: rough metal
        r#"{"pbrMetallicRoughness": {"metallicFactor": 1, "roughnessFactor": 0.5}}"#,
        // 2: dielectric, roughness 0.5
        r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.25, 1, 1], "metallicFactor": 0, "roughnessFactor": 0.5}}"#,
        // 3: fully rough dielectric
        r#"{"pbrMetallicRoughness": {"baseColorFactor": [0.2, 0.4, 0.6, 1], "metallicFactor": 0}}"#,
        // 4: glass
        r#"{"pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0}, "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_ior": {"ior": 1.33}}}"#,
        // 5: emitter, double-sided
        r#"{"emissiveFactor": [1, 0.5, 0.25], "doubleSided": true, "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 4}}, "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}"#,
        // 6: tinted glass with a volume: -ln(c) / 2 per channel
        r#"{"pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0}, "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_volume": {"thicknessFactor": 0.1, "attenuationDistance": 2, "attenuationColor": [1, 0.5, 0.25]}}}"#,
        // 7: a thin-walled volume (thickness 0) absorbs nothing
        r#"{"pbrMetallicRoughness": {"metallicFactor": 0, "roughnessFactor": 0}, "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1}, "KHR_materials_volume": {"attenuationDistance": 2, "attenuationColor": [1, 0.5, 0.25]}}}"#,
    ];
    let prims: Vec<String> = (0..mats.len())
        .map(|m| {
            format!(r#"{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}, "material": {m}}}"#)
        })
        .collect();
    let rest = format!(
        r#""extensionsUsed": ["KHR_materials_transmission", "KHR_materials_ior", "KHR_materials_emissive_strength", "KHR_materials_volume"],
         "materials": [{}],
         "meshes": [{{"primitives": [{}, {{"attributes": {{"POSITION": {pos}}}}}]}}],
         "nodes": [{{"mesh": 0}}]"#,
        mats.join(","),
        prims.join(",")
    );
    let p = write(&dir, "m.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert!(model.warnings.is_empty(), "{:?}", model.warnings);
    let mat = |i: usize| &model.materials[model.objects[i].material as usize];
    assert_eq!(mat(0).name, "chrome");
    assert_eq!(
        mat(0).bsdf,
        Bsdf::Reflective {
            tint: Color::new(0.9, 0.8, 0.7),
            exponent: None
        }
    );
    // n = 2 / alpha^2 - 2 with alpha = roughness^2 = 0.25: 30.
    let Bsdf::Reflective {
        tint,
        exponent: Some(n),
    } = mat(1).bsdf
    else {
        panic!("{:?}", mat(1).bsdf)
    };
    assert_eq!(tint, Color::ONE);
    assert!((n - 30.0).abs() < 1e-3, "{n}");
    let Bsdf::Plastic { kd, ks, exponent } = mat(2).bsdf else {
        panic!("{:?}", mat(2).bsdf)
    };
    assert!((ks - Color::splat(0.04)).abs().max_element() < 1e-6, "{ks}");
    assert!((kd - Color::new(0.5, 0.25, 1.0) * 0.96).abs().max_element() < 1e-6);
    assert!((exponent - 30.0).abs() < 1e-3);
    assert_eq!(
        mat(3).bsdf,
        Bsdf::Diffuse {
            albedo: Color::new(0.2, 0.4, 0.6)
        }
    );
    assert_eq!(
        mat(4).bsdf,
        Bsdf::Transmissive {
            ior: 1.33,
            exponent: None,
            absorption: Color::ZERO
        }
    );
    assert_eq!(mat(5).emission, Color::new(4.0, 2.0, 1.0));
    assert!(mat(5).two_sided_emission);
    assert!(mat(5).is_emissive());
    let Bsdf::Transmissive { absorption, .. } = mat(6).bsdf else {
        panic!("{:?}", mat(6).bsdf)
    };
    let want = Color::new(0.0, 2f32.ln() / 2.0, 4f32.ln() / 2.0);
    assert!(
        (absorption - want).abs().max_element() < 1e-6,
        "{absorption}"
    );
    assert!(
        matches!(mat(7).bsdf, Bsdf::Transmissive { absorption, .. } if absorption == Color::ZERO)
    );
    // A primitive without a material gets the grey fallback.
    assert_eq!(
        mat(8).bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.8)
        }
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn texture_lookup_filtering_and_wrapping() {
    // 2 x 2: red, green / blue, white (top row first), sRGB.
    let px = [
        [255, 0, 0, 255],
        [0, 255, 0, 255],
        [0, 0, 255, 0],
        [255, 255, 255, 128],
    ];
    let img = Arc::new(ImageData::decode(&png(2, 2, &px), "t").unwrap());
    assert_eq!((img.width, img.height), (2, 2));
    let t = Texture::new(img.clone(), true, [Wrap::Repeat, Wrap::ClampToEdge]);
    // Texel centres.
    assert_eq!(
        t.sample(Vec2::new(0.25, 0.25)),
        Vec4::new(1.0, 0.0, 0.0, 1.0)
    );
    assert_eq!(
        t.sample(Vec2::new(0.75, 0.25)),
        Vec4::new(0.0, 1.0, 0.0, 1.0)
    );
    assert_eq!(
        t.sample(Vec2::new(0.25, 0.75)),
        Vec4::new(0.0, 0.0, 1.0, 0.0)
    );
    // Bilinear: the centre is the mean of the four (decoded) texels.
    let c = t.sample(Vec2::new(0.5, 0.5));
    let want = Vec4::new(0.5, 0.5, 0.5, (1.0 + 1.0 + 0.0 + 128.0 / 255.0) / 4.0);
    assert!((c - want).abs().max_element() < 1e-6, "{c}");
    // Repeat along u: u = 1.25 is u = 0.25. Clamp along v: v = -3 is the top row.
    assert_eq!(
        t.sample(Vec2::new(1.25, -3.0)),
        Vec4::new(1.0, 0.0, 0.0, 1.0)
    );
    // Between the left column's centres, clamped vertically: half red, half blue.
    let m = t.sample(Vec2::new(0.25, 0.5));
    assert!(
        (m - Vec4::new(0.5, 0.0, 0.5, 0.5)).abs().max_element() < 1e-6,
        "{m}"
    );
    // Linear (data) decoding and mirrored repeat.
    let lin = Texture::new(img.clone(), false, [Wrap::MirroredRepeat; 2]);
    let w = lin.sample(Vec2::new(0.75, 0.75));
    assert!(
        (w - Vec4::new(1.0, 1.0, 1.0, 128.0 / 255.0))
            .abs()
            .max_element()
            < 1e-6
    );
    assert_eq!(
        lin.sample(Vec2::new(-0.25, 0.25)),
        lin.sample(Vec2::new(0.25, 0.25))
    );
    assert_eq!(
        lin.sample(Vec2::new(1.25, 0.25)),
        lin.sample(Vec2::new(0.75, 0.25))
    );
    // sRGB decoding of a mid grey.
    let grey = Arc::new(ImageData::decode(&png(1, 1, &[[128, 64, 200, 255]]), "g").unwrap());
    let s = Texture::new(grey, true, [Wrap::Repeat; 2]).sample(Vec2::ZERO);
    let want = Vec3::new(srgb_to_linear(128), srgb_to_linear(64), srgb_to_linear(200));
    assert!((s.truncate() - want).abs().max_element() < 1e-6, "{s}");
    // Not an image.
    assert!(ImageData::decode(b"hello", "x").is_err());
}

/// The albedo the scene resolves where a ray along -z through (x, y) meets the quad at z = 0.
fn albedo_at(scene: &Scene, x: f32, y: f32) -> Option<Color> {
    let ray = Ray::new(Vec3A::new(x, y, 1.0), Vec3A::NEG_Z);
    let hit = scene.intersect(&ray)?;
    match scene.bsdf_at(&hit) {
        Bsdf::Diffuse { albedo } => Some(albedo),
        Bsdf::Plastic { kd, .. } => Some(kd),
        other => panic!("{other:?}"),
    }
}

#[test]
fn gltf_base_colour_texture_and_alpha_mask_at_known_coordinates() {
    let dir = temp_dir("texture");
    let mut g = Gltf::default();
    let (pos, uv, idx) = quad(&mut g);
    // 2 x 1: left texel opaque orange, right texel transparent.
    let image = png(2, 1, &[[255, 128, 0, 255], [0, 0, 255, 0]]);
    let image_view = g.view(&image);
    let backdrop = g.floats(
        &[
            -5.0, -5.0, -1.0, 5.0, -5.0, -1.0, 5.0, 5.0, -1.0, -5.0, 5.0, -1.0,
        ],
        "VEC3",
    );
    let rest = format!(
        r#""images": [{{"bufferView": {image_view}, "mimeType": "image/png"}}],
         "samplers": [{{"wrapS": 33071, "wrapT": 33071}}],
         "textures": [{{"source": 0, "sampler": 0}}],
         "materials": [
           {{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}, "baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0}}, "alphaMode": "MASK", "alphaCutoff": 0.5}},
           {{"pbrMetallicRoughness": {{"baseColorFactor": [0.1, 0.2, 0.3, 1], "metallicFactor": 0}}}}],
         "meshes": [{{"primitives": [
            {{"attributes": {{"POSITION": {pos}, "TEXCOORD_0": {uv}}}, "indices": {idx}, "material": 0}},
            {{"attributes": {{"POSITION": {backdrop}}}, "indices": {idx}, "material": 1}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "t.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    let t = model.materials[0].textures.base_color.as_ref().unwrap();
    assert_eq!(t.wrap, [Wrap::ClampToEdge; 2]);
    assert!(model.materials[0].textures.alpha.is_some());
    let (desc, _) = load_model_scene(&p).unwrap();
    let scene = Scene::build(&desc);
    // Left quarter of the quad (u = 0.1, inside the left texel's flat region after
    // clamping): the orange texel, decoded from sRGB.
    let orange = Color::new(1.0, srgb_to_linear(128), 0.0);
    let a = albedo_at(&scene, 0.1, 0.5).unwrap();
    assert!((a - orange).abs().max_element() < 1e-5, "{a}");
    // Right quarter: transparent, so the ray goes on to the backdrop.
    let b = albedo_at(&scene, 0.9, 0.5).unwrap();
    assert!(
        (b - Color::new(0.1, 0.2, 0.3)).abs().max_element() < 1e-6,
        "{b}"
    );
    // Shadow rays pass the hole too, and are stopped where the quad is opaque.
    let shadow = |x: f32| {
        let mut r = Ray::new(Vec3A::new(x, 0.5, 0.5), Vec3A::NEG_Z);
        r.t_max = 1.4;
        scene.occluded(&r)
    };
    assert!(shadow(0.1));
    assert!(!shadow(0.9));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_cameras_lights_and_default_lighting() {
    let dir = temp_dir("lights");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let rest = format!(
        r#""extensionsUsed": ["KHR_lights_punctual"],
         "extensions": {{"KHR_lights_punctual": {{"lights": [
            {{"type": "point", "color": [1, 0.5, 0.5], "intensity": 10}},
            {{"type": "spot", "intensity": 20, "spot": {{"innerConeAngle": 0.2, "outerConeAngle": 0.5}}}},
            {{"type": "directional", "intensity": 3}}]}}}},
         "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "aspectRatio": 2.0, "znear": 0.1}}}}],
         "meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}},
            {{"camera": 0, "translation": [0.5, 0.5, 4]}},
            {{"extensions": {{"KHR_lights_punctual": {{"light": 0}}}}, "translation": [1, 2, 3]}},
            {{"extensions": {{"KHR_lights_punctual": {{"light": 1}}}}, "rotation": [-0.7071068, 0, 0, 0.7071068]}},
            {{"extensions": {{"KHR_lights_punctual": {{"light": 2}}}}}}],
         "scenes": [{{"nodes": [0, 1, 2, 3, 4]}}]"#
    );
    let p = write(&dir, "l.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert_eq!(model.point_lights.len(), 1);
    assert_eq!(model.point_lights[0].position, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(model.point_lights[0].intensity, Color::new(10.0, 5.0, 5.0));
    let spot = &model.spot_lights[0];
    // Rotated -90 degrees about x: the spot's -z axis points down.
    close(spot.direction, Vec3::NEG_Y);
    assert_eq!((spot.inner_angle, spot.outer_angle), (0.2, 0.5));
    close(model.directional_lights[0].direction, Vec3::NEG_Z);
    let cam = model.camera.as_ref().unwrap();
    assert_eq!(cam.eye, Vec3::new(0.5, 0.5, 4.0));
    close(cam.look_at, Vec3::new(0.5, 0.5, 3.0));
    assert_eq!((cam.width, cam.height), (640, 320));
    let want_fov = (2.0 * (0.4f32.tan() * 2.0).atan()).to_degrees();
    assert!((cam.fov_x_degrees - want_fov).abs() < 1e-4);
    let (desc, log) = load_model_scene(&p).unwrap();
    assert_eq!(desc.background, Color::ZERO);
    assert!(
        log.iter().any(|l| l.contains("using the model's camera")),
        "{log:?}"
    );
    assert!(
        log.iter().any(|l| l.contains("using the model's lights")),
        "{log:?}"
    );
    let scene = Scene::build(&desc);
    assert!(scene.lights.iter().any(|l| matches!(l, Light::Spot { .. })));
    assert!(
        scene
            .lights
            .iter()
            .any(|l| matches!(l, Light::Directional { .. }))
    );

    // No camera and no lights: a framing camera, an environment and a key light.
    let bare = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "bare.gltf", g.json(Some(&g.data_uri()), &bare));
    let (desc, log) = load_model_scene(&p).unwrap();
    assert!(
        log.iter()
            .any(|l| l.contains("no camera; framing it from the upper")),
        "{log:?}"
    );
    assert!(
        log.iter()
            .any(|l| l.contains("no lights; added a default environment"))
    );
    assert!(desc.background.max_element() > 0.0);
    assert_eq!(desc.directional_lights.len(), 1);
    assert_eq!(desc.camera.look_at, Vec3::new(0.5, 0.5, 0.0));
    assert!(desc.camera.eye.z > 1.0 && desc.camera.eye.y > 1.0);
    assert_eq!(desc.render.integrator, IntegratorKind::Path);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Radiance along a ray straight down at the origin of a white plane y = 0.
fn plane_radiance(light: &str, kind: IntegratorKind) -> f32 {
    let dir = temp_dir(&format!("plane-{}", kind.name()));
    let mut g = Gltf::default();
    let pos = g.floats(
        &[
            -50.0, 0.0, -50.0, -50.0, 0.0, 50.0, 50.0, 0.0, 50.0, 50.0, 0.0, -50.0,
        ],
        "VEC3",
    );
    let idx = g.indices(&[0, 1, 2, 0, 2, 3]);
    let rest = format!(
        r#""extensionsUsed": ["KHR_lights_punctual"],
         "extensions": {{"KHR_lights_punctual": {{"lights": [{light}]}}}},
         "materials": [{{"pbrMetallicRoughness": {{"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0}}}}],
         "meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}, "material": 0}}]}}],
         "nodes": [{{"mesh": 0}},
            {{"extensions": {{"KHR_lights_punctual": {{"light": 0}}}}, "translation": [0, 2, 0],
              "rotation": [-0.3826834, 0, 0, 0.9238795]}}]"#
    );
    let p = write(&dir, "plane.gltf", g.json(Some(&g.data_uri()), &rest));
    let (mut desc, _) = load_model_scene(&p).unwrap();
    desc.render.integrator = kind;
    let scene = Scene::build(&desc);
    let integrator = Integrator::new(&scene, kind).unwrap();
    let ray = Ray::new(Vec3A::new(0.0, 1.0, 0.0), Vec3A::NEG_Y);
    let mut stats = TraceStats::default();
    let n = 64;
    let mut sum = 0.0;
    for s in 0..n {
        let mut sampler = Sampler::new(1, 0, s, n);
        sum += integrator.li(&scene, &ray, &mut sampler, &mut stats).r();
    }
    let _ = std::fs::remove_dir_all(&dir);
    sum / n as f32
}

#[test]
fn directional_and_spot_lights_light_a_plane_as_expected() {
    // The light node is rotated -45 degrees about x: it points down and towards -z.
    let cos45 = std::f32::consts::FRAC_1_SQRT_2;
    let albedo_over_pi = 0.5 / std::f32::consts::PI;
    for kind in [IntegratorKind::Whitted, IntegratorKind::Path] {
        // Directional: L = albedo / pi * E cos(45).
        let l = plane_radiance(r#"{"type": "directional", "intensity": 2}"#, kind);
        let want = albedo_over_pi * 2.0 * cos45;
        assert!(
            (l - want).abs() < 1e-4 * want.max(1.0),
            "{kind:?}: {l} vs {want}"
        );
        // Spot at (0, 2, 0) pointing 45 degrees off the vertical: the origin is 45 degrees
        // off its axis. Inside the inner cone (inner 0.9 rad): full intensity.
        let l = plane_radiance(
            r#"{"type": "spot", "intensity": 8, "spot": {"innerConeAngle": 0.9, "outerConeAngle": 1.2}}"#,
            kind,
        );
        let want = albedo_over_pi * 8.0 / 4.0;
        assert!((l - want).abs() < 1e-4, "{kind:?}: {l} vs {want}");
        // Outside the outer cone: dark.
        let l = plane_radiance(
            r#"{"type": "spot", "intensity": 8, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}}"#,
            kind,
        );
        assert_eq!(l, 0.0, "{kind:?}");
    }
}

// ---------------------------------------------------------------------------------------
// OBJ / MTL.

const BOX_OBJ: &str = "# groups, several materials, negative indices, CRLF\r\n\
mtllib box.mtl\r\n\
v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\n\
vt 0 0\r\nvt 1 0\r\nvt 1 1\r\nvt 0 1\r\n\
g front\r\nusemtl tex\r\nf 1/1 2/2 3/3 4/4\r\n\
g back\r\nusemtl plastic\r\nf -1 -2 -3\r\n\
usemtl mirror\r\nf -4 -3 -2\r\n\
usemtl glass\r\nf 1 3 4\r\n\
usemtl lamp\r\nf 2 3 4\r\n\
usemtl nowhere\r\nf 1 2 4\r\n";

const BOX_MTL: &str = "newmtl tex\r\nKd 1 1 1\r\nmap_Kd -s 1 1 1 tex.png\r\n\
newmtl plastic\r\nKd 0.6 0.5 0.4\r\nKs 0.6 0.6 0.6\r\nNs 50\r\nillum 2\r\n\
newmtl mirror\r\nKd 0.01 0.01 0.01\r\nKs 0.9 0.9 0.9\r\nillum 5\r\n\
newmtl glass\r\nNi 1.4\r\nTf 1 0.5 1\r\nillum 7\r\n\
newmtl lamp\r\nKd 0 0 0\r\nKe 5 4 3\r\nmap_Kd missing.png\r\n";

#[test]
fn obj_mtl_mapping_textures_and_warnings() {
    let dir = temp_dir("obj");
    write(&dir, "box.obj", BOX_OBJ);
    write(&dir, "box.mtl", BOX_MTL);
    // tex.png: 1 x 2, top texel red, bottom texel blue.
    write(
        &dir,
        "tex.png",
        png(1, 2, &[[255, 0, 0, 255], [0, 0, 255, 255]]),
    );
    let model = load_model(&dir.join("box.obj")).unwrap();
    let by_name = |n: &str| {
        model
            .materials
            .iter()
            .find(|m| m.name.ends_with(n))
            .unwrap_or_else(|| panic!("no {n}"))
    };
    let Bsdf::Plastic { kd, ks, exponent } = by_name("/plastic").bsdf else {
        panic!()
    };
    // Kd + Ks = 1.2 at most: both scaled by 1 / 1.2.
    assert!(
        (kd - Color::new(0.5, 0.5 / 1.2, 0.4 / 1.2))
            .abs()
            .max_element()
            < 1e-6,
        "{kd}"
    );
    assert!((ks - Color::splat(0.5)).abs().max_element() < 1e-6);
    assert_eq!(exponent, 50.0);
    assert_eq!(
        by_name("/mirror").bsdf,
        Bsdf::Reflective {
            tint: Color::splat(0.9),
            exponent: None
        }
    );
    let Bsdf::Transmissive {
        ior, absorption, ..
    } = by_name("/glass").bsdf
    else {
        panic!()
    };
    assert_eq!(ior, 1.4);
    assert!(
        (absorption - Color::new(0.0, 2f32.ln(), 0.0))
            .abs()
            .max_element()
            < 1e-6
    );
    assert_eq!(by_name("/lamp").emission, Color::new(5.0, 4.0, 3.0));
    assert!(by_name("/tex").textures.base_color.is_some());
    // Warnings: the missing texture and the undefined material; a fallback for the latter.
    let w = model.warnings.join("\n");
    assert!(w.contains("missing.png"), "{w}");
    assert!(w.contains("material `nowhere` is not defined"), "{w}");
    assert!(model.materials.iter().any(|m| m.name == "fallback"));
    // Groups: front and back (back split by material).
    assert!(model.objects.iter().any(|o| o.name == "front"));
    assert!(model.objects.iter().filter(|o| o.name == "back").count() >= 5);
    // Negative indices: `f -1 -2 -3` is vertices 4 3 2.
    let back = model.objects.iter().find(|o| o.name == "back").unwrap();
    let ShapeDesc::Mesh(m) = &back.shape else {
        panic!()
    };
    let tri = m.indices[0].map(|i| m.positions[i as usize]);
    assert_eq!(
        tri,
        [
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0)
        ]
    );

    // Texture lookup through OBJ's v-up coordinates: the bottom of the quad (v = 0 in the
    // OBJ) shows the image's bottom texel (blue), the top shows red.
    let mut desc = load_model_scene(&dir.join("box.obj")).unwrap().0;
    desc.objects.retain(|o| o.name == "front");
    let scene = Scene::build(&desc);
    // (At the texel centres: OBJ v = 0.25 is image row 1's centre, v = 0.75 row 0's.)
    let bottom = albedo_at(&scene, 0.5, 0.25).unwrap();
    let top = albedo_at(&scene, 0.5, 0.75).unwrap();
    assert!(
        (bottom - Color::new(0.0, 0.0, 1.0)).abs().max_element() < 1e-6,
        "{bottom}"
    );
    assert!(
        (top - Color::new(1.0, 0.0, 0.0)).abs().max_element() < 1e-6,
        "{top}"
    );

    // A missing MTL file: a warning and the fallback material everywhere.
    std::fs::remove_file(dir.join("box.mtl")).unwrap();
    let model = load_model(&dir.join("box.obj")).unwrap();
    let w = model.warnings.join("\n");
    assert!(w.contains("cannot read the MTL file"), "{w}");
    assert!(w.contains("box.obj:2:8"), "names the mtllib line: {w}");
    assert!(
        model
            .objects
            .iter()
            .all(|o| model.materials[o.material as usize].name == "fallback")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// Scene files that include models.

#[test]
fn scene_files_include_gltf_models_with_transforms_and_overrides() {
    let dir = temp_dir("include");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let rest = format!(
        r#""extensionsUsed": ["EXT_other"],
         "materials": [{{"name": "paint", "pbrMetallicRoughness": {{"metallicFactor": 0}}}}, {{"name": "steel"}}],
         "meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}, "material": 0}},
                                    {{"attributes": {{"POSITION": {pos}}}, "indices": {idx}, "material": 1}}]}}],
         "nodes": [{{"mesh": 0, "translation": [0, 0, 1]}}]"#
    );
    write(&dir, "q.gltf", g.json(Some(&g.data_uri()), &rest));
    let scene = |object: &str| {
        format!(
            "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\nwidth = 8\nheight = 8\n\
             [materials.red]\ntype = \"diffuse\"\nalbedo = [1, 0, 0]\n\
             [[objects]]\ntype = \"mesh\"\nfile = \"q.gltf\"\n{object}\n"
        )
    };
    let p = write(
        &dir,
        "s.toml",
        scene(
            "translate = [1, 2, 3]\nscale = 2\nrotate = [0, 0, 90]\nmaterials = { paint = \"red\" }",
        ),
    );
    let desc = load_scene_file(&p).unwrap();
    assert_eq!(desc.objects.len(), 2);
    assert_eq!(
        desc.materials[desc.objects[0].material as usize].name,
        "red"
    );
    assert_eq!(
        desc.materials[desc.objects[1].material as usize].name,
        "steel"
    );
    let ShapeDesc::Mesh(m) = &desc.objects[0].shape else {
        panic!()
    };
    // (1, 0, 1) in the model: scale 2 -> (2, 0, 2), rotate 90 about z -> (0, 2, 2), + (1, 2, 3).
    close(m.positions[1], Vec3::new(1.0, 4.0, 5.0));
    assert!(
        desc.warnings.iter().any(|w| w.contains("EXT_other")),
        "{:?}",
        desc.warnings
    );
    // One material for the whole model; an override naming no model material is an error.
    let p = write(&dir, "s2.toml", scene("material = \"red\""));
    let desc = load_scene_file(&p).unwrap();
    assert!(
        desc.objects
            .iter()
            .all(|o| desc.materials[o.material as usize].name == "red")
    );
    let p = write(&dir, "s3.toml", scene("materials = { nothing = \"red\" }"));
    let Err(Error::Input(d)) = load_scene_file(&p) else {
        panic!()
    };
    assert!(
        d.message.contains("has no material named \"nothing\""),
        "{d}"
    );
    assert_eq!(d.line, 13, "{d}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scene_memory_is_reported_per_triangle() {
    let dir = temp_dir("memory");
    let mut g = Gltf::default();
    let (pos, _, idx) = quad(&mut g);
    let rest = format!(
        r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}}}, "indices": {idx}}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "q.gltf", g.json(Some(&g.data_uri()), &rest));
    let (desc, _) = load_model_scene(&p).unwrap();
    let scene = Scene::build(&desc);
    assert_eq!(scene.stats().triangles, 2);
    let bytes = scene.memory_bytes();
    assert!(bytes > 2 * 36 && bytes < 100_000, "{bytes}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// Textured emitters and the scene hash.

/// A unit quad in z = 0 facing +z, its emission textured by `lamp.png` (written by the
/// caller), u from x = 0 to 1, v from y = 1 (top of the image) to 0.
fn textured_lamp(dir: &Path) -> PathBuf {
    std::fs::write(
        dir.join("lamp.obj"),
        "mtllib lamp.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
         vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl lamp\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("lamp.mtl"),
        "newmtl lamp\nKd 0 0 0\nKe 1 1 1\nmap_Ke lamp.png\n",
    )
    .unwrap();
    dir.join("lamp.obj")
}

/// An 8 x 2 image: its left half black, its right half white.
fn half_black_half_white() -> Vec<[u8; 4]> {
    (0..16)
        .map(|i| if i % 8 < 4 { [0, 0, 0, 255] } else { [255; 4] })
        .collect()
}

#[test]
fn the_scene_hash_follows_the_texels_of_textures() {
    use caustic_core::checkpoint::scene_hash;
    let dir = temp_dir("hash-texels");
    let obj = textured_lamp(&dir);
    let mut px = half_black_half_white();
    std::fs::write(dir.join("lamp.png"), png(8, 2, &px)).unwrap();
    let first = scene_hash(&load_model_scene(&obj).unwrap().0);
    // Two loads of the same files: the same hash.
    assert_eq!(scene_hash(&load_model_scene(&obj).unwrap().0), first);
    // One texel one step brighter: another hash.
    px[3][1] += 1;
    std::fs::write(dir.join("lamp.png"), png(8, 2, &px)).unwrap();
    let edited = scene_hash(&load_model_scene(&obj).unwrap().0);
    assert_ne!(edited, first, "a texel changed, the hash did not");
}

/// A mesh enters the scene hash through a digest of each array: one vertex coordinate one
/// ulp away, normals, texture coordinates, colours or one index changed gives another hash,
/// and the same arrays give the same one.
#[test]
fn the_scene_hash_follows_every_number_of_a_mesh() {
    use caustic_core::checkpoint::scene_hash;
    use caustic_core::desc::{MeshDesc, SceneDesc, ShapeDesc};
    fn mesh(desc: &mut SceneDesc) -> &mut MeshDesc {
        desc.objects
            .iter_mut()
            .find_map(|o| match &mut o.shape {
                ShapeDesc::Mesh(m) => Some(m),
                _ => None,
            })
            .expect("the lamp is a mesh")
    }
    let dir = temp_dir("hash-mesh");
    let obj = textured_lamp(&dir);
    std::fs::write(dir.join("lamp.png"), png(8, 2, &half_black_half_white())).unwrap();
    let desc = load_model_scene(&obj).unwrap().0;
    let first = scene_hash(&desc);
    assert_eq!(scene_hash(&desc.clone()), first);
    type Edit = (&'static str, fn(&mut MeshDesc));
    let edits: [Edit; 5] = [
        ("a vertex one ulp away", |m| {
            m.positions[2].x = m.positions[2].x.next_up()
        }),
        ("the normals", |m| {
            m.normals = vec![glam::Vec3::Z; m.positions.len()]
        }),
        ("a texture coordinate", |m| m.uvs[1].y += 0.25),
        ("the colours", |m| {
            m.colors = vec![caustic_core::Color::ONE; m.positions.len()]
        }),
        ("an index", |m| m.indices[0].swap(1, 2)),
    ];
    for (what, edit) in edits {
        let mut edited = desc.clone();
        edit(mesh(&mut edited));
        assert_ne!(
            scene_hash(&edited),
            first,
            "{what} changed, the hash did not"
        );
    }
}

/// The emission texture of the lamp's material.
fn lamp_texture(desc: &caustic_core::desc::SceneDesc) -> Texture {
    let m = desc.materials.iter().find(|m| m.is_emissive()).unwrap();
    (**m.textures.emission.as_ref().unwrap()).clone()
}

/// Photons leave a half black, half white emitter as the texture has it: the power of the
/// photons starting in each eighth of the quad (a texel column) is pi times the texture's
/// integral over it, within standard errors (the black half gets none but the bilinear
/// ramp's); each photon carried the quad's mean before.
#[test]
fn photons_leave_a_textured_emitter_as_its_texture() {
    use caustic_core::integrator::photon::emit::emission;
    let dir = temp_dir("photon-texture");
    let obj = textured_lamp(&dir);
    std::fs::write(dir.join("lamp.png"), png(8, 2, &half_black_half_white())).unwrap();
    let (desc, _) = load_model_scene(&obj).unwrap();
    let scene = Scene::build(&desc);
    assert!(
        scene
            .lights
            .iter()
            .all(|l| matches!(l, Light::Triangle { .. }))
    );
    let texture = lamp_texture(&desc);
    let n = 100_000;
    let photons = emission(&scene, 1, n);
    let bands = 8;
    let (mut sum, mut sum2) = (vec![0.0f64; bands], vec![0.0f64; bands]);
    for (_, ray, power) in &photons {
        let b = ((ray.origin.x * bands as f32) as usize).min(bands - 1);
        let p = power.g() as f64;
        sum[b] += p;
        sum2[b] += p * p;
    }
    let count = photons.len() as f64;
    for b in 0..bands {
        // pi Le times the texture's integral over the band (unit height; u = x, the
        // texture the same along v), by a fine midpoint rule.
        let steps = 4000;
        let integral: f64 = (0..steps)
            .map(|i| {
                let x = (b as f64 + (i as f64 + 0.5) / steps as f64) / bands as f64;
                texture.color(Vec2::new(x as f32, 0.5)).g() as f64
            })
            .sum::<f64>()
            / (steps * bands) as f64;
        let expected = std::f64::consts::PI * integral;
        // The standard error of a sum of `count` independent photons' shares (the
        // stratified photons do better).
        let var = sum2[b] - sum[b] * sum[b] / count;
        let se = var.max(0.0).sqrt();
        assert!(
            (sum[b] - expected).abs() <= 5.0 * se + 1e-4 * std::f64::consts::PI,
            "band {b}: photons carry {:.5} W, the texture {expected:.5} W (se {se:.2e})",
            sum[b]
        );
    }
}

/// A triangle without texture coordinates reads its texture at its barycentrics for its
/// mean (its power) as for everything else: the emitted power is pi times the texture's
/// integral at barycentrics. (It read texel (0, 0), black here, and made no light.)
#[test]
fn a_triangle_without_texture_coordinates_reads_them_one_way() {
    let dir = temp_dir("no-uv-texture");
    let obj = textured_lamp(&dir);
    std::fs::write(dir.join("lamp.png"), png(8, 2, &half_black_half_white())).unwrap();
    let (mut desc, _) = load_model_scene(&obj).unwrap();
    for o in &mut desc.objects {
        if let ShapeDesc::Mesh(m) = &mut o.shape {
            m.uvs.clear();
        }
    }
    let texture = lamp_texture(&desc);
    let scene = Scene::build(&desc);
    let power: f64 = scene.lights.iter().map(|l| l.power().g() as f64).sum();
    // The same triangles given explicit coordinates (0, 0), (1, 0), (0, 1) at corners 0, 1,
    // 2 (each triangle its own vertices) must emit exactly the same power per light: the
    // mean is then computed the same way from the same coordinates.
    let mut explicit = desc.clone();
    for o in &mut explicit.objects {
        if let ShapeDesc::Mesh(m) = &mut o.shape {
            let corners: Vec<[u32; 3]> = std::mem::take(&mut m.indices);
            let positions = std::mem::take(&mut m.positions);
            let normals = std::mem::take(&mut m.normals);
            for (t, idx) in corners.iter().enumerate() {
                for (k, &i) in idx.iter().enumerate() {
                    m.positions.push(positions[i as usize]);
                    if !normals.is_empty() {
                        m.normals.push(normals[i as usize]);
                    }
                    m.uvs.push([Vec2::ZERO, Vec2::X, Vec2::Y][k]);
                }
                let first = 3 * t as u32;
                m.indices.push([first, first + 1, first + 2]);
            }
        }
    }
    let explicit_scene = Scene::build(&explicit);
    let per_light = |s: &Scene| s.lights.iter().map(|l| l.power()).collect::<Vec<_>>();
    assert_eq!(per_light(&scene), per_light(&explicit_scene));
    // Each triangle of the quad has area 1/2 and reads the texture at (b1, b2): a fine
    // midpoint rule over the triangle u + v <= 1.
    let steps = 400;
    let mut integral = 0.0f64;
    for i in 0..steps {
        for j in 0..steps {
            let uv = Vec2::new(
                (i as f32 + 0.5) / steps as f32,
                (j as f32 + 0.5) / steps as f32,
            );
            if uv.x + uv.y < 1.0 {
                integral += texture.color(uv).g() as f64 / (steps * steps) as f64;
            }
        }
    }
    // Two triangles, each of area 1/2 = the parameter triangle's: the same integral.
    let expected = std::f64::consts::PI * 2.0 * integral;
    // The mean (which only steers light choice; every sample reads the texture) is a 3 x 3
    // stratified estimate for a triangle over 8 texels: deterministic, within 20 % here.
    assert!(
        (power - expected).abs() <= 0.2 * expected,
        "lights' power {power:.4} W, the texture at barycentrics {expected:.4} W"
    );
}

/// One triangle with red, green and blue vertices: COLOR_0 as VEC3 floats, or as VEC4
/// normalised unsigned bytes (glTF 2.0 specification, section 3.7.2.1).
#[test]
fn gltf_vertex_colours_are_read_as_floats_and_normalized_bytes() {
    let dir = temp_dir("colors");
    let triangle = |g: &mut Gltf| {
        let pos = g.floats(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0], "VEC3");
        let idx = g.indices(&[0, 1, 2]);
        (pos, idx)
    };
    let rest = |pos: usize, color: usize, idx: usize| {
        format!(
            r#""meshes": [{{"primitives": [{{"attributes": {{"POSITION": {pos}, "COLOR_0": {color}}}, "indices": {idx}}}]}}],
             "nodes": [{{"mesh": 0}}]"#
        )
    };
    let rgb = [
        Color::new(1.0, 0.0, 0.0),
        Color::new(0.0, 1.0, 0.0),
        Color::new(0.0, 0.0, 1.0),
    ];

    // VEC3 float.
    let mut g = Gltf::default();
    let (pos, idx) = triangle(&mut g);
    let color = g.floats(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], "VEC3");
    let p = write(
        &dir,
        "float.gltf",
        g.json(Some(&g.data_uri()), &rest(pos, color, idx)),
    );
    let model = load_model(&p).unwrap();
    assert_eq!(mesh(&model, 0).colors, rgb);
    assert!(
        model.warnings.iter().all(|w| !w.contains("COLOR")),
        "{:?}",
        model.warnings
    );

    // VEC4 normalised u8 (opaque), and the same bytes with a vertex alpha below 1.
    for (alpha, name) in [(255u8, "u8.gltf"), (128, "u8-alpha.gltf")] {
        let mut g = Gltf::default();
        let (pos, idx) = triangle(&mut g);
        let view = g.view(&[255, 0, 0, alpha, 0, 255, 0, 255, 0, 0, 255, 255]);
        g.accessors.push(format!(
            r#"{{"bufferView": {view}, "componentType": 5121, "normalized": true, "count": 3, "type": "VEC4"}}"#
        ));
        let color = g.accessors.len() - 1;
        let p = write(
            &dir,
            name,
            g.json(Some(&g.data_uri()), &rest(pos, color, idx)),
        );
        let model = load_model(&p).unwrap();
        assert_eq!(mesh(&model, 0).colors, rgb);
        let alpha_warned = model
            .warnings
            .iter()
            .any(|w| w.contains("alpha of COLOR_0"));
        assert_eq!(alpha_warned, alpha < 255, "{:?}", model.warnings);
    }

    // Unsigned bytes that are not normalised are not a colour: a located error.
    let mut g = Gltf::default();
    let (pos, idx) = triangle(&mut g);
    let view = g.view(&[255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255]);
    g.accessors.push(format!(
        r#"{{"bufferView": {view}, "componentType": 5121, "count": 3, "type": "VEC4"}}"#
    ));
    let color = g.accessors.len() - 1;
    let p = write(
        &dir,
        "raw.gltf",
        g.json(Some(&g.data_uri()), &rest(pos, color, idx)),
    );
    let e = input_error(load_model(&p));
    assert!(
        e.contains(&format!(
            "accessors[{color}] (COLOR_0 of meshes[0].primitives[0])"
        )),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gltf_texture_transforms_and_normal_textures() {
    let dir = temp_dir("khr-transform");
    let mut g = Gltf::default();
    let (pos, uv, idx) = quad(&mut g);
    // 8 x 1: red, green, blue, white, two texels each (flat between the pair's centres).
    let colours = [
        [255, 0, 0, 255],
        [0, 255, 0, 255],
        [0, 0, 255, 255],
        [255; 4],
    ];
    let texels: Vec<[u8; 4]> = colours.iter().flat_map(|c| [*c, *c]).collect();
    let image = png(8, 1, &texels);
    let image_view = g.view(&image);
    let normal = png(1, 1, &[[160, 128, 240, 255]]);
    let normal_view = g.view(&normal);
    // u' = 0.5 u + 0.5 (scale, then offset): u = 0.25 reads u' = 0.625, blue; without the
    // transform it would read between red and green.
    let khr = r#""extensions": {"KHR_texture_transform": {"offset": [0.5, 0], "scale": [0.5, 1]}}"#;
    let khr_normal = r#""extensions": {"KHR_texture_transform": {"offset": [0.25, 0.5], "rotation": 0.5, "scale": [2, 3], "texCoord": 0}}"#;
    let rest = format!(
        r#""extensionsUsed": ["KHR_texture_transform"],
         "images": [{{"bufferView": {image_view}, "mimeType": "image/png"}},
                    {{"bufferView": {normal_view}, "mimeType": "image/png"}}],
         "textures": [{{"source": 0}}, {{"source": 1}}],
         "materials": [
           {{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0, {khr}}}, "metallicFactor": 0}},
             "normalTexture": {{"index": 1, "scale": 0.7, {khr_normal}}}}}],
         "meshes": [{{"primitives": [
            {{"attributes": {{"POSITION": {pos}, "TEXCOORD_0": {uv}}}, "indices": {idx}, "material": 0}}]}}],
         "nodes": [{{"mesh": 0}}]"#
    );
    let p = write(&dir, "t.gltf", g.json(Some(&g.data_uri()), &rest));
    let model = load_model(&p).unwrap();
    assert!(
        model
            .warnings
            .iter()
            .all(|w| !w.contains("KHR_texture_transform")),
        "{:?}",
        model.warnings
    );
    let textures = &model.materials[0].textures;
    let base = textures.base_color.as_ref().unwrap();
    assert_eq!(
        base.transform,
        Some(UvTransform::khr([0.5, 0.0], 0.0, [0.5, 1.0]))
    );
    // The lookup reads the transformed texel: the same as sampling at the transformed uv.
    let plain = Texture::new(base.image.clone(), base.srgb, base.wrap);
    let at = glam::Vec2::new(0.25, 0.5);
    assert_eq!(base.sample(at), plain.sample(glam::Vec2::new(0.625, 0.5)));
    match &textures.shading {
        Some(ShadingMap::Normal(m)) => {
            assert_eq!(m.scale, 0.7);
            assert!(!m.texture.srgb);
            assert_eq!(
                m.texture.transform,
                Some(UvTransform::khr([0.25, 0.5], 0.5, [2.0, 3.0]))
            );
        }
        other => panic!("{other:?}"),
    }
    // Rendered: the hit at u = 0.25 (x = 0.25 on the quad) is blue.
    let (desc, _) = load_model_scene(&p).unwrap();
    let scene = Scene::build(&desc);
    let a = albedo_at(&scene, 0.25, 0.5).unwrap();
    assert!(
        (a - Color::new(0.0, 0.0, 1.0)).abs().max_element() < 1e-6,
        "{a}"
    );
    // And the normal map tilts the hit's shading normal.
    let hit = scene
        .intersect(&Ray::new(Vec3A::new(0.25, 0.5, 1.0), Vec3A::NEG_Z))
        .unwrap();
    assert!(hit.mapped && hit.ns.dot(hit.n) < 0.999, "{}", hit.ns);
    let _ = std::fs::remove_dir_all(&dir);
}
