//! PLY meshes (`formats::ply`): ASCII, binary little and big endian written by the test
//! and read back, polygons cut into triangles, and malformed files (truncated bodies,
//! bad headers, counts beyond the file, indices out of range) refused with a location.
//! A TOML scene can name a `.ply` mesh.

use std::path::{Path, PathBuf};

use caustic_core::desc::ShapeDesc;
use caustic_core::formats::{load_model, load_scene_file, ply};
use caustic_core::{Error, Vec2, Vec3};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-ply-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A mesh to write: a unit square in z = 0 as one quad plus a triangle, with normals, uvs
/// and colours.
struct Mesh {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    colors: Vec<[u8; 3]>,
    faces: Vec<Vec<u32>>,
}

fn sample() -> Mesh {
    Mesh {
        positions: vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 2.0, -0.25],
        ],
        normals: vec![[0.0, 0.0, 1.0]; 5],
        uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]],
        colors: vec![
            [255, 0, 0],
            [0, 255, 0],
            [0, 0, 255],
            [255, 255, 255],
            [51, 102, 153],
        ],
        faces: vec![vec![0, 1, 2, 3], vec![3, 2, 4]],
    }
}

#[derive(Clone, Copy)]
enum Format {
    Ascii,
    Little,
    Big,
}

fn header(m: &Mesh, format: &str) -> String {
    format!(
        "ply\nformat {format} 1.0\ncomment written by the test\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\n\
         property float u\nproperty float v\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face {}\nproperty list uchar int vertex_indices\n\
         element extra 1\nproperty double unused\nend_header\n",
        m.positions.len(),
        m.faces.len()
    )
}

fn encode(m: &Mesh, f: Format) -> Vec<u8> {
    match f {
        Format::Ascii => {
            let mut s = header(m, "ascii");
            for i in 0..m.positions.len() {
                let [x, y, z] = m.positions[i];
                let [a, b, c] = m.normals[i];
                let [u, v] = m.uvs[i];
                let [r, g, bl] = m.colors[i];
                s.push_str(&format!("{x} {y} {z} {a} {b} {c} {u} {v} {r} {g} {bl}\n"));
            }
            for face in &m.faces {
                let idx: Vec<String> = face.iter().map(|i| i.to_string()).collect();
                s.push_str(&format!("{} {}\n", face.len(), idx.join(" ")));
            }
            s.push_str("42.5\n");
            s.into_bytes()
        }
        Format::Little | Format::Big => {
            let big = matches!(f, Format::Big);
            let name = if big {
                "binary_big_endian"
            } else {
                "binary_little_endian"
            };
            let mut out = header(m, name).into_bytes();
            let f32b = |out: &mut Vec<u8>, v: f32| {
                out.extend(if big {
                    v.to_be_bytes()
                } else {
                    v.to_le_bytes()
                })
            };
            for i in 0..m.positions.len() {
                for v in m.positions[i]
                    .into_iter()
                    .chain(m.normals[i])
                    .chain(m.uvs[i])
                {
                    f32b(&mut out, v);
                }
                out.extend(m.colors[i]);
            }
            for face in &m.faces {
                out.push(face.len() as u8);
                for &i in face {
                    let i = i as i32;
                    out.extend(if big {
                        i.to_be_bytes()
                    } else {
                        i.to_le_bytes()
                    });
                }
            }
            out.extend(if big {
                42.5f64.to_be_bytes()
            } else {
                42.5f64.to_le_bytes()
            });
            out
        }
    }
}

fn parse(bytes: &[u8]) -> caustic_core::Result<ply::PlyData> {
    ply::parse_ply(bytes, Path::new("test.ply"))
}

fn input_error(r: caustic_core::Result<ply::PlyData>) -> caustic_core::Diagnostic {
    match r {
        Err(Error::Input(d)) => *d,
        Err(e) => panic!("not an input error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn ascii_and_binary_round_trip() {
    let m = sample();
    let mut read = Vec::new();
    for f in [Format::Ascii, Format::Little, Format::Big] {
        let data = parse(&encode(&m, f)).unwrap();
        let mesh = data.mesh;
        let want: Vec<Vec3> = m.positions.iter().map(|p| Vec3::from_array(*p)).collect();
        assert_eq!(mesh.positions, want);
        assert_eq!(mesh.normals, vec![Vec3::Z; 5]);
        assert_eq!(mesh.uvs[4], Vec2::new(0.5, 0.5));
        assert_eq!(mesh.colors[0].to_array(), [1.0, 0.0, 0.0]);
        assert!((mesh.colors[4].g() - 0.4).abs() < 1e-6);
        // The quad is cut into a fan of two triangles, then the triangle.
        assert_eq!(mesh.indices, vec![[0, 1, 2], [0, 2, 3], [3, 2, 4]]);
        read.push(mesh);
    }
    assert!(read.windows(2).all(|w| w[0] == w[1]));
}

#[test]
fn polygons_are_triangulated_and_short_faces_skipped() {
    let text = "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\n\
                property float z\nelement face 2\nproperty list uchar uint vertex_index\n\
                end_header\n0 0 0\n1 0 0\n2 1 0\n1 2 0\n0 1 0\n5 0 1 2 3 4\n2 0 1\n";
    let data = parse(text.as_bytes()).unwrap();
    assert_eq!(data.mesh.indices, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    assert!(data.mesh.normals.is_empty() && data.mesh.uvs.is_empty());
    assert!(
        data.warnings
            .iter()
            .any(|w| w.contains("1 faces with fewer than 3"))
    );
}

#[test]
fn truncated_binary_is_a_located_error() {
    let bytes = encode(&sample(), Format::Little);
    for cut in [bytes.len() - 9, bytes.len() - 20, 400] {
        let d = input_error(parse(&bytes[..cut]));
        assert_eq!(d.file, Path::new("test.ply"));
        assert!(d.message.contains("byte"), "{}", d.message);
    }
    // A count beyond what the file could hold is refused before anything is allocated.
    let huge = String::from_utf8_lossy(&bytes)
        .replace("element vertex 5", "element vertex 4000000000")
        .into_bytes();
    let d = input_error(parse(&huge));
    assert!(
        d.message.contains("declares 4000000000 instances"),
        "{}",
        d.message
    );
}

#[test]
fn bad_headers_and_bodies_are_located() {
    let base = String::from_utf8(encode(&sample(), Format::Ascii)).unwrap();
    // A property type that does not exist: header line 5, column of the type.
    let bad = base.replacen("property float x", "property flaot x", 1);
    let d = input_error(parse(bad.as_bytes()));
    assert_eq!((d.line, d.column), (5, 10), "{d}");
    assert!(d.message.contains("flaot"), "{d}");
    // Not a number in the body: its line and column.
    let bad = base.replacen("0.5 2 -0.25", "0.5 zwei -0.25", 1);
    let d = input_error(parse(bad.as_bytes()));
    let line = bad.lines().position(|l| l.contains("zwei")).unwrap() + 1;
    assert_eq!((d.line, d.column), (line, 5), "{d}");
    // A face naming a vertex that does not exist.
    let bad = base.replacen("3 3 2 4", "3 3 2 9", 1);
    let d = input_error(parse(bad.as_bytes()));
    assert!(d.message.contains("names vertex 9"), "{d}");
    assert!(d.line > 0);
    for (text, fragment) in [
        ("", "no `end_header`"),
        ("plx\nend_header\n", "first line must be `ply`"),
        ("ply\nelement vertex 0\nend_header\n", "no `format` line"),
        ("ply\nformat ascii 1.0\nend_header\n", "no faces"),
        (
            "ply\nformat ascii 1.0\nelement vertex x\nend_header\n",
            "expected a count",
        ),
    ] {
        let d = input_error(parse(text.as_bytes()));
        assert!(d.message.contains(fragment), "{text:?}: {d}");
    }
}

#[test]
fn toml_scenes_and_direct_rendering_read_ply() {
    let dir = temp_dir("toml");
    std::fs::write(dir.join("mesh.ply"), encode(&sample(), Format::Big)).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\neye = [0, 1, 3.4]\nlook_at = [0, 1, 0]\nfov = 40\nwidth = 16\nheight = 16\n\n\
         [materials.white]\ntype = \"diffuse\"\nalbedo = 0.7\n\n\
         [[objects]]\ntype = \"mesh\"\nfile = \"mesh.ply\"\nmaterial = \"white\"\ntranslate = [0, 0, 1]\n",
    )
    .unwrap();
    let d = load_scene_file(&scene).unwrap();
    let ShapeDesc::Mesh(m) = &d.objects[0].shape else {
        panic!()
    };
    assert_eq!(m.indices.len(), 3);
    assert_eq!(m.positions[4], Vec3::new(0.5, 2.0, 0.75));
    // Without a material: an error at the file name.
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(&scene, text.replace("material = \"white\"\n", "")).unwrap();
    match load_scene_file(&scene) {
        Err(Error::Input(e)) => assert!(e.message.contains("give the object a `material`"), "{e}"),
        other => panic!("{other:?}"),
    }
    // Rendered directly: one grey object.
    let model = load_model(&dir.join("mesh.ply")).unwrap();
    assert_eq!(model.objects.len(), 1);
}
