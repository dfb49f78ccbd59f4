//! The TOML scene format and OBJ loading: the canonical Cornell scenes, every kind of bad
//! input (with the line and column it must be reported at), and no panic on junk.

mod common;

use common::corpus;

use std::path::{Path, PathBuf};

use caustic_core::desc::{IntegratorKind, SceneDesc, ShapeDesc};
use caustic_core::formats::obj;
use caustic_core::material::Bsdf;
use caustic_core::{Color, Diagnostic, Error, Vec3};
use caustic_core::{Result, formats};
use proptest::prelude::*;

const CAMERA: &str = common::CAMERA_TOML;

const WHITE: &str = "
[materials.white]
type = \"diffuse\"
albedo = 0.5
";

fn parse(text: &str) -> Result<SceneDesc> {
    formats::parse_scene_str(text, Path::new("test.toml"))
}

fn ok(text: &str) -> SceneDesc {
    match parse(text) {
        Ok(s) => s,
        Err(e) => panic!("expected the scene to parse, got:\n{e}\n--- scene ---\n{text}"),
    }
}

fn diagnostic(r: Result<SceneDesc>, text: &str) -> Diagnostic {
    match r {
        Err(Error::Input(d)) => *d,
        Err(e) => panic!("expected Error::Input, got {e:?}\n--- scene ---\n{text}"),
        Ok(_) => panic!("expected an error, the scene parsed\n--- scene ---\n{text}"),
    }
}

/// Line and column (1-based, in characters) of the only occurrence of `needle`, or of
/// the place marked `|` in it (`"ior = |0"` is the `0`).
fn position_of(text: &str, needle: &str) -> (usize, usize) {
    let mark = needle.find('|').unwrap_or(0);
    let needle = needle.replacen('|', "", 1);
    let at = text
        .find(&needle)
        .unwrap_or_else(|| panic!("`{needle}` is not in the text"))
        + mark;
    assert_eq!(
        text.matches(&needle).count(),
        1,
        "`{needle}` must occur once in:\n{text}"
    );
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count()
        + 1;
    (line, col)
}

/// Asserts that `text` fails at `needle` (see [`position_of`]) with a message containing
/// `message`.
#[track_caller]
fn fails_at(text: &str, needle: &str, message: &str) -> Diagnostic {
    let d = diagnostic(parse(text), text);
    let (line, col) = position_of(text, needle);
    assert_eq!(
        (d.line, d.column),
        (line, col),
        "wrong position for `{needle}`: {d}\n--- scene ---\n{text}"
    );
    assert!(
        d.message.contains(message),
        "message {:?} lacks {message:?}",
        d.message
    );
    assert_eq!(d.file, Path::new("test.toml"));
    assert!(d.source_line.is_some());
    d
}

fn repo_file(rel: &str) -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join(rel)
}

/// A fresh directory for files that a test writes.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-scene-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn mesh(s: &ShapeDesc) -> &caustic_core::desc::MeshDesc {
    match s {
        ShapeDesc::Mesh(m) => m,
        other => panic!("expected a mesh, got {other:?}"),
    }
}

/// The geometric normal of triangle `t` of a mesh: (p1 - p0) x (p2 - p0), normalised.
fn normal(m: &caustic_core::desc::MeshDesc, t: usize) -> Vec3 {
    let [a, b, c] = m.indices[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

// ---------------------------------------------------------------------------------------
// The canonical scenes.

fn check_cornell_box(s: &SceneDesc) {
    let cam = &s.camera;
    assert_eq!(cam.eye, Vec3::new(0.0, 1.0, 3.4));
    assert_eq!(cam.look_at, Vec3::new(0.0, 1.0, 0.0));
    assert_eq!(cam.up, Vec3::Y);
    assert_eq!(cam.fov_x_degrees, 40.0);
    assert_eq!((cam.width, cam.height), (256, 256));
    assert_eq!(cam.aperture_radius, 0.0);
    assert_eq!(cam.focus_distance, None);
    assert_eq!(s.background, Color::ZERO);
    assert!(s.point_lights.is_empty());

    let material = |name: &str| {
        s.materials
            .iter()
            .find(|m| m.name == name)
            .unwrap_or_else(|| panic!("no material {name}"))
    };
    let diffuse = |name: &str, rgb: [f32; 3]| {
        let m = material(name);
        assert_eq!(
            m.bsdf,
            Bsdf::Diffuse {
                albedo: Color::from(rgb)
            },
            "{name}"
        );
        assert_eq!(m.emission, Color::ZERO, "{name}");
    };
    diffuse("white", [0.725, 0.725, 0.725]);
    diffuse("red", [0.63, 0.065, 0.05]);
    diffuse("green", [0.14, 0.45, 0.091]);
    let light = material("light");
    assert_eq!(light.bsdf, Bsdf::BLACK);
    assert!(light.bsdf.is_black());
    assert_eq!(light.emission, Color::new(17.0, 12.0, 4.0));
    assert!(!light.two_sided_emission);

    let quads: [(&str, [[f32; 3]; 4], Vec3, &str); 6] = [
        (
            "floor",
            [[-1., 0., -1.], [1., 0., -1.], [1., 0., 1.], [-1., 0., 1.]],
            Vec3::Y,
            "white",
        ),
        (
            "ceiling",
            [[-1., 2., -1.], [1., 2., -1.], [1., 2., 1.], [-1., 2., 1.]],
            -Vec3::Y,
            "white",
        ),
        (
            "back",
            [[-1., 0., -1.], [1., 0., -1.], [1., 2., -1.], [-1., 2., -1.]],
            Vec3::Z,
            "white",
        ),
        (
            "left",
            [[-1., 0., -1.], [-1., 0., 1.], [-1., 2., 1.], [-1., 2., -1.]],
            Vec3::X,
            "red",
        ),
        (
            "right",
            [[1., 0., -1.], [1., 0., 1.], [1., 2., 1.], [1., 2., -1.]],
            -Vec3::X,
            "green",
        ),
        (
            "light",
            [
                [-0.25, 1.99, -0.25],
                [0.25, 1.99, -0.25],
                [0.25, 1.99, 0.25],
                [-0.25, 1.99, 0.25],
            ],
            -Vec3::Y,
            "light",
        ),
    ];
    assert_eq!(s.objects.len(), 8);
    for (o, (name, corners, facing, mat)) in s.objects.iter().zip(quads) {
        assert_eq!(o.name, name);
        assert_eq!(s.materials[o.material as usize].name, mat, "{name}");
        let m = mesh(&o.shape);
        let want: Vec<Vec3> = corners.iter().map(|c| Vec3::from(*c)).collect();
        assert_eq!(m.positions, want, "{name}");
        assert_eq!(m.indices.len(), 2, "{name}");
        for t in 0..2 {
            assert!(
                normal(m, t).abs_diff_eq(facing, 1e-6),
                "{name} faces {}",
                normal(m, t)
            );
        }
        assert!(m.normals.is_empty() && m.uvs.is_empty());
    }
    let spheres = [
        ("A", Vec3::new(-0.45, 0.4, -0.3)),
        ("B", Vec3::new(0.45, 0.4, 0.25)),
    ];
    for (o, (name, c)) in s.objects[6..].iter().zip(spheres) {
        assert_eq!(o.name, name);
        assert_eq!(
            o.shape,
            ShapeDesc::Sphere {
                center: c,
                radius: 0.4
            }
        );
    }
}

#[test]
fn cornell_spheres_is_cornell_md() {
    let s = formats::load_scene_file(&repo_file("scenes/cornell-spheres.toml")).unwrap();
    check_cornell_box(&s);
    assert_eq!(s.render.integrator, IntegratorKind::Whitted);
    assert_eq!(s.render.spp, 16);
    assert_eq!(s.render.seed, 0);
    assert_eq!(s.render.whitted.max_depth, 10);
    assert_eq!(s.render.path.max_depth, None);
    assert_eq!(s.materials.len(), 6);
    let by_name = |n: &str| s.materials.iter().find(|m| m.name == n).unwrap();
    assert_eq!(
        by_name("mirror").bsdf,
        Bsdf::Reflective {
            tint: Color::ONE,
            exponent: None
        }
    );
    assert_eq!(
        by_name("glass").bsdf,
        Bsdf::Transmissive {
            ior: 1.5,
            exponent: None,
            absorption: Color::ZERO
        }
    );
    assert!(by_name("mirror").bsdf.is_delta() && by_name("glass").bsdf.is_delta());
    assert_eq!(s.materials[s.objects[6].material as usize].name, "mirror");
    assert_eq!(s.materials[s.objects[7].material as usize].name, "glass");
}

#[test]
fn cornell_diffuse_is_cornell_md() {
    let s = formats::load_scene_file(&repo_file("scenes/cornell-diffuse.toml")).unwrap();
    check_cornell_box(&s);
    assert_eq!(s.render.integrator, IntegratorKind::Path);
    assert_eq!(s.render.path.max_depth, None, "Russian roulette only");
    assert_eq!(s.materials.len(), 4);
    for o in &s.objects[6..] {
        assert_eq!(s.materials[o.material as usize].name, "white");
    }
}

// ---------------------------------------------------------------------------------------
// Every feature of the format.

#[test]
fn defaults() {
    let s = ok(CAMERA);
    assert_eq!(s.render, caustic_core::desc::RenderSettings::default());
    assert_eq!(s.camera.up, Vec3::Y);
    assert!(s.materials.is_empty() && s.objects.is_empty() && s.point_lights.is_empty());
}

#[test]
fn settings_and_camera_options() {
    let s = ok(&format!(
        "{CAMERA}up = [1, 1, 0]\naperture = 0.05\nfocus_distance = 2.5\n\
         [render]\nintegrator = \"photon\"\nspp = 4294967295\nseed = 9223372036854775807\n\
         background = 0.25\n[whitted]\nmax_depth = 0\n\
         [path]\nmax_depth = 64\nrr_start = 0\nshadow_rays = 4\n"
    ));
    assert_eq!(s.camera.up, Vec3::new(1.0, 1.0, 0.0));
    assert_eq!(s.camera.aperture_radius, 0.05);
    assert_eq!(s.camera.focus_distance, Some(2.5));
    assert_eq!(s.render.integrator, IntegratorKind::Photon);
    assert_eq!(s.render.spp, u32::MAX);
    assert_eq!(s.render.seed, i64::MAX as u64);
    assert_eq!(s.background, Color::splat(0.25));
    assert_eq!(s.render.whitted.max_depth, 0);
    assert_eq!(s.render.path.max_depth, Some(64));
    assert_eq!(s.render.path.rr_start, 0);
    assert_eq!(s.render.path.shadow_rays, 4);
}

#[test]
fn every_material_type() {
    let s = ok(&format!(
        "{CAMERA}
[materials.d]
type = \"diffuse\"
albedo = [0.1, 0.2, 0.3]
emission = 2
two_sided = true
[materials.m]
type = \"mirror\"
[materials.g]
type = \"glossy\"
reflectance = 0.9
exponent = 100
[materials.gl]
type = \"glass\"
ior = 1.33
exponent = 1000
absorption = [0.1, 0, 0]
[materials.p]
type = \"plastic\"
kd = [0.5, 0.5, 0.5]
ks = 0.5
exponent = 20
[materials.e]
type = \"emitter\"
emission = [1, 2, 3]
[materials.\"name with spaces\"]
type = \"mirror\"
reflectance = [1, 0.5, 0]
"
    ));
    let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        ["d", "m", "g", "gl", "p", "e", "name with spaces"],
        "file order"
    );
    let m = &s.materials;
    assert_eq!(
        m[0].bsdf,
        Bsdf::Diffuse {
            albedo: Color::new(0.1, 0.2, 0.3)
        }
    );
    assert_eq!(m[0].emission, Color::splat(2.0));
    assert!(m[0].two_sided_emission && m[0].is_emissive());
    assert_eq!(
        m[1].bsdf,
        Bsdf::Reflective {
            tint: Color::ONE,
            exponent: None
        }
    );
    assert_eq!(
        m[2].bsdf,
        Bsdf::Reflective {
            tint: Color::splat(0.9),
            exponent: Some(100.0)
        }
    );
    assert_eq!(
        m[3].bsdf,
        Bsdf::Transmissive {
            ior: 1.33,
            exponent: Some(1000.0),
            absorption: Color::new(0.1, 0.0, 0.0)
        }
    );
    assert_eq!(
        m[4].bsdf,
        Bsdf::Plastic {
            kd: Color::splat(0.5),
            ks: Color::splat(0.5),
            exponent: 20.0
        }
    );
    assert_eq!(m[5].bsdf, Bsdf::BLACK);
    assert_eq!(m[5].emission, Color::new(1.0, 2.0, 3.0));
    assert!(!m[5].two_sided_emission);
    assert_eq!(
        m[6].bsdf,
        Bsdf::Reflective {
            tint: Color::new(1.0, 0.5, 0.0),
            exponent: None
        }
    );
    // glass defaults to ior 1.5
    let s = ok(&format!("{CAMERA}[materials.g]\ntype = \"glass\"\n"));
    assert_eq!(
        s.materials[0].bsdf,
        Bsdf::Transmissive {
            ior: 1.5,
            exponent: None,
            absorption: Color::ZERO
        }
    );
}

#[test]
fn objects_lights_and_inline_tables() {
    let s = ok(&format!(
        "{CAMERA}{WHITE}
[[objects]]
type = \"triangle\"
corners = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
material = \"white\"
[[objects]]
type = \"triangle\"
corners = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
facing = [0, 0, -1]
material = \"white\"
name = \"flipped\"
[[objects]]
type = \"quad\"
corners = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
facing = [0.1, 0.2, 5]
material = \"white\"

[[lights]]
type = \"point\"
position = [0, 1.9, 0]
intensity = [5, 5, 5]
"
    ));
    assert_eq!(s.objects.len(), 3);
    assert_eq!(s.objects[0].name, "objects[0]");
    assert_eq!(
        normal(mesh(&s.objects[0].shape), 0),
        Vec3::Z,
        "winding kept"
    );
    assert_eq!(s.objects[1].name, "flipped");
    assert_eq!(
        normal(mesh(&s.objects[1].shape), 0),
        -Vec3::Z,
        "winding flipped"
    );
    assert_eq!(normal(mesh(&s.objects[2].shape), 1), Vec3::Z);
    assert_eq!(
        s.point_lights,
        [caustic_core::desc::PointLightDesc {
            position: Vec3::new(0.0, 1.9, 0.0),
            intensity: Color::splat(5.0)
        }]
    );
    // The same scene with inline tables, materials after objects.
    let s = ok(&format!(
        "objects = [{{ type = \"sphere\", center = [0, 0, 0], radius = 1, material = \"m\" }}]\n\
         lights = [{{ type = \"point\", position = [0, 0, 0], intensity = 1 }}]\n\
         materials = {{ m = {{ type = \"mirror\" }} }}\n{CAMERA}"
    ));
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.point_lights.len(), 1);
    assert_eq!(s.materials[0].name, "m");
}

#[test]
fn crlf_bom_and_comments() {
    let text = format!(
        "\u{feff}# comment\r\n{}",
        CAMERA.replace('\n', " # note\r\n")
    );
    let s = ok(&text);
    assert_eq!(s.camera.width, 16);
    let d = diagnostic(parse(&text.replace("fov = 40", "fov = 400")), &text);
    assert_eq!((d.line, d.column), (5, 7), "{d}");
    assert!(!d.source_line.unwrap().contains('\r'));
}

// ---------------------------------------------------------------------------------------
// Bad input: each is reported where it is.

#[test]
fn toml_syntax_and_structure() {
    fails_at(&format!("{CAMERA}spp = = 3\n"), "= 3", "");
    fails_at("[camera\neye = 1\n", "\neye", "");
    fails_at(
        &format!("{CAMERA}eye = [1, 2, 3]\n"),
        "eye = [1, 2, 3]",
        "duplicate key `eye`",
    );
    let t = format!("{CAMERA}{WHITE}{}", WHITE.replace("0.5", "0.25"));
    let d = fails_at(
        &t,
        "white]\ntype = \"diffuse\"\nalbedo = 0.25",
        "duplicate key `white`",
    );
    assert_eq!((d.line, d.column), (12, 12));
    let t = format!("{CAMERA}[render]\nspp = 1\n[render]\nseed = 2\n");
    fails_at(&t, "render]\nseed", "duplicate key");
}

#[test]
fn duplicate_material_name() {
    let t =
        format!("{CAMERA}[materials.red]\ntype = \"mirror\"\n[materials.red]\ntype = \"glass\"\n");
    fails_at(&t, "red]\ntype = \"glass\"", "duplicate key `red`");
    let t = format!(
        "{CAMERA}[materials]\nred = {{ type = \"mirror\" }}\n\"red\" = {{ type = \"glass\" }}\n"
    );
    fails_at(&t, "\"red\" =", "duplicate key");
}

#[test]
fn unknown_keys() {
    fails_at(
        &format!("{CAMERA}focal = 3\n"),
        "focal",
        "camera: unknown field `focal`, expected one of",
    );
    fails_at(&format!("spp = 3\n{CAMERA}"), "spp", "unknown field `spp`");
    let t = format!("{CAMERA}[materials.\"a.b\"]\ntype = \"mirror\"\nior = 1\n");
    let d = fails_at(&t, "ior", "materials.\"a.b\": unknown field `ior`");
    assert!(d.message.starts_with("materials.\"a.b\": "), "{d}");
    fails_at(
        &format!("{CAMERA}[render]\nintegrater = \"path\"\n"),
        "integrater",
        "render: unknown field",
    );
    fails_at(
        &format!("{CAMERA}[photon]\nphotons = 3\n"),
        "photons",
        "photon: unknown field `photons`, expected one of `global_photons`",
    );
    fails_at(
        &format!("{CAMERA}[materials.a]\ntype = \"mirror\"\nalbedo = 1\n"),
        "albedo",
        "materials.a: unknown field `albedo`, expected one of `type`, `reflectance`, `emission`, `two_sided`",
    );
    fails_at(
        &format!(
            "{CAMERA}{WHITE}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\ncorners = 1\n"
        ),
        "corners",
        "objects[0]: unknown field `corners`",
    );
    fails_at(
        &format!(
            "{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\nintensity = 1\nradius = 2\n"
        ),
        "radius",
        "lights[0]: unknown field `radius`",
    );
}

#[test]
fn wrong_types() {
    fails_at(
        &CAMERA.replace("fov = 40", "fov = \"40\""),
        "\"40\"",
        "camera.fov: invalid type: string \"40\", expected a number",
    );
    fails_at(
        &CAMERA.replace("width = 16", "width = 16.0"),
        "16.0",
        "camera.width: expected a whole number",
    );
    fails_at(
        &CAMERA.replace("width = 16", "width = true"),
        "true",
        "expected a whole number",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = 3"),
        "eye = |3",
        "expected an array of 3 numbers",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = [0, 1]"),
        "[0, 1]",
        "exactly 3 numbers, found 2",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = [0, 1, 3, 4]"),
        "[0, 1, 3, 4]",
        "found 4 numbers",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = [0, \"1\", 3]"),
        "\"1\"",
        "camera.eye[1]: invalid type: string",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = [0, [1], 3]"),
        "[1]",
        "camera.eye[1]: invalid type: sequence",
    );
    fails_at(
        &CAMERA.replace("eye = [0, 1, 3]", "eye = {x = 1}"),
        "{x = 1}",
        "a table or a date",
    );
    fails_at(
        &format!("{CAMERA}[render]\nbackground = 1979-05-27\n"),
        "1979",
        "a table or a date",
    );
    fails_at(
        &format!("{CAMERA}[render]\nintegrator = 3\n"),
        "integrator = |3",
        "render.integrator: invalid type: integer",
    );
    fails_at(&format!("{CAMERA}render = 3\n"), "render = 3", "");
    fails_at(
        &format!("materials = 3\n{CAMERA}"),
        "materials = |3",
        "`materials` must be a table of named tables",
    );
    fails_at(
        &format!("objects = 3\n{CAMERA}"),
        "objects = |3",
        "`objects` must be an array of tables",
    );
    fails_at(
        &format!("objects = [3]\n{CAMERA}"),
        "[|3]",
        "objects[0] must be a table, found integer",
    );
    fails_at(
        &format!("{CAMERA}[materials]\nm = 3\n"),
        "m = |3",
        "materials.m must be a table",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = \"mirror\"\ntwo_sided = 1\n"),
        "two_sided = |1",
        "invalid type: integer `1`, expected a boolean",
    );
    fails_at(
        &format!(
            "{CAMERA}{WHITE}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\nname = 4\n"
        ),
        "name = |4",
        "objects[0].name: invalid type: integer",
    );
    fails_at(
        &format!(
            "{CAMERA}{WHITE}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = [\"white\"]\n"
        ),
        "[\"white\"]",
        "expected a string",
    );
}

#[test]
fn types_of_tables() {
    fails_at(
        &format!("{CAMERA}[materials.m]\nalbedo = 1\n"),
        "[materials.m]",
        "materials.m has no `type`; expected type = one of \"diffuse\"",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = \"metal\"\n"),
        "\"metal\"",
        "unknown type \"metal\"; expected one of \"diffuse\", \"mirror\", \"glossy\", \"glass\", \"plastic\", \"emitter\"",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = 1\n"),
        "type = |1",
        "materials.m.type: expected a string",
    );
    fails_at(
        &format!("{CAMERA}[[objects]]\ntype = \"cube\"\n"),
        "\"cube\"",
        "expected one of \"sphere\", \"triangle\", \"quad\", \"mesh\"",
    );
    fails_at(
        &format!("{CAMERA}[[objects]]\nradius = 1\n"),
        "[[objects]]",
        "objects[0] has no `type`",
    );
    fails_at(
        &format!("{CAMERA}[[lights]]\ntype = \"spot\"\n"),
        "\"spot\"",
        "expected one of \"point\"",
    );
    fails_at(
        &format!("{CAMERA}[render]\nintegrator = \"bidir\"\n"),
        "\"bidir\"",
        "unknown integrator \"bidir\"; expected one of \"whitted\", \"path\", \"photon\"",
    );
}

#[test]
fn light_sampler_is_read_and_a_bad_one_is_located() {
    use caustic_core::desc::LightSamplerKind;
    let default = ok(&format!("{CAMERA}{WHITE}"));
    assert_eq!(default.render.light_sampler, LightSamplerKind::Power);
    for kind in [
        LightSamplerKind::Auto,
        LightSamplerKind::Power,
        LightSamplerKind::Bvh,
    ] {
        let text = format!(
            "{CAMERA}{WHITE}[render]\nlight_sampler = \"{}\"\n",
            kind.name()
        );
        assert_eq!(ok(&text).render.light_sampler, kind);
    }
    fails_at(
        &format!("{CAMERA}[render]\nlight_sampler = \"tree\"\n"),
        "\"tree\"",
        "unknown light sampler \"tree\"; expected one of \"auto\", \"power\", \"bvh\"",
    );
}

#[test]
fn missing_fields() {
    fails_at("[render]\nspp = 1\n", "[render]", "missing field `camera`");
    let d = fails_at("# only a comment\n", "# only", "missing field `camera`");
    assert_eq!((d.line, d.column), (1, 1));
    fails_at(
        &CAMERA.replace("fov = 40\n", ""),
        "[camera]",
        "camera: missing field `fov`",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = \"diffuse\"\n"),
        "[materials.m]",
        "materials.m: missing field `albedo`",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = \"plastic\"\nkd = 0.5\nks = 0.5\n"),
        "[materials.m]",
        "missing field `exponent`",
    );
    fails_at(
        &format!("{CAMERA}[materials.m]\ntype = \"emitter\"\n"),
        "[materials.m]",
        "missing field `emission`",
    );
    fails_at(
        &format!(
            "{CAMERA}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nmaterial = \"white\"\n"
        ),
        "[[objects]]",
        "objects[0]: missing field `radius`",
    );
    fails_at(
        &format!("{CAMERA}[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n"),
        "[[objects]]",
        "missing field `corners`",
    );
    fails_at(
        &format!("{CAMERA}[[objects]]\ntype = \"mesh\"\n"),
        "[[objects]]",
        "missing field `file`",
    );
    fails_at(
        &format!("{CAMERA}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n"),
        "[[objects]]",
        "missing field `material`",
    );
    fails_at(
        &format!("{CAMERA}[[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\n"),
        "[[lights]]",
        "missing field `intensity`",
    );
}

#[test]
fn empty_unreadable_and_non_utf8_files() {
    for text in ["", "  \n\t\n"] {
        let d = diagnostic(parse(text), text);
        assert_eq!(d.line, 0);
        assert!(d.message.contains("empty"), "{d}");
    }
    let dir = temp_dir("files");
    let missing = dir.join("missing.toml");
    let Err(Error::Input(d)) = formats::load_scene_file(&missing) else {
        panic!("a missing file must be Error::Input");
    };
    assert_eq!((d.file.as_path(), d.line), (missing.as_path(), 0));
    assert!(d.message.contains("cannot read"), "{d}");
    let Err(Error::Input(d)) = formats::load_scene_file(&dir) else {
        panic!("a directory must be Error::Input");
    };
    assert!(d.message.contains("cannot read"), "{d}");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, b"[camera]\neye = \"\xff\xfe\"\n").unwrap();
    let Err(Error::Input(d)) = formats::load_scene_file(&bad) else {
        panic!("non-UTF-8 must be Error::Input");
    };
    assert_eq!((d.line, d.column), (2, 8), "{d}");
    assert!(d.message.contains("UTF-8"), "{d}");
    let empty = dir.join("empty.toml");
    std::fs::write(&empty, b"").unwrap();
    assert!(matches!(
        formats::load_scene_file(&empty),
        Err(Error::Input(_))
    ));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn non_finite_and_huge_numbers() {
    for (bad, msg) in [
        ("nan", "expected a finite number, found nan"),
        ("+nan", "expected a finite number, found nan"),
        ("-nan", "expected a finite number, found nan"),
        ("inf", "expected a finite number, found infinity"),
        ("-inf", "expected a finite number, found infinity"),
        ("1e39", "the number 1e39 is too large"),
        ("-3.5e300", "the number -3.5e300 is too large"),
    ] {
        fails_at(
            &CAMERA.replace("fov = 40", &format!("fov = {bad}")),
            bad,
            msg,
        );
        let t = CAMERA.replace("look_at = [0, 1, 0]", &format!("look_at = [0, {bad}, 0]"));
        fails_at(&t, bad, &format!("camera.look_at[1]: {msg}"));
        let t = format!("{CAMERA}[render]\nbackground = {bad}\n");
        fails_at(&t, bad, &format!("render.background: {msg}"));
    }
    fails_at(
        &format!("{CAMERA}[render]\nspp = 99999999999999999999999\n"),
        "99999999999999999999999",
        "",
    );
    fails_at(
        &format!("{CAMERA}[render]\nspp = 4294967296\n"),
        "4294967296",
        "render.spp must be at most 4294967295",
    );
    fails_at(
        &format!("{CAMERA}[render]\nspp = -1\n"),
        "-1",
        "render.spp must be a whole number from 1 to 4294967295",
    );
    fails_at(
        &format!("{CAMERA}[render]\nseed = -1\n"),
        "-1",
        "render.seed must be a whole number from 0",
    );
}

#[test]
fn camera_values() {
    fails_at(
        &CAMERA.replace("fov = 40", "fov = 0"),
        "fov = |0",
        "camera.fov (horizontal, in degrees) must be between 0 and 180",
    );
    fails_at(
        &CAMERA.replace("fov = 40", "fov = 180"),
        "180",
        "between 0 and 180",
    );
    fails_at(
        &CAMERA.replace("fov = 40", "fov = -5"),
        "-5",
        "between 0 and 180",
    );
    fails_at(
        &CAMERA.replace("width = 16", "width = 0"),
        "width = |0",
        "camera.width must be a whole number from 1 to 65536, found 0",
    );
    fails_at(
        &CAMERA.replace("height = 16", "height = 65537"),
        "65537",
        "camera.height must be a whole number from 1 to 65536",
    );
    fails_at(
        &CAMERA
            .replace("width = 16", "width = 65536")
            .replace("height = 16", "height = 4097"),
        "4097",
        "too large",
    );
    fails_at(
        &CAMERA.replace("look_at = [0, 1, 0]", "look_at = [0, 1, 3]"),
        "[0, 1, 3]\nfov",
        "camera.look_at must differ from camera.eye",
    );
    fails_at(
        &format!("{CAMERA}up = [0, 0, -2]\n"),
        "[0, 0, -2]",
        "camera.up is parallel to the view direction",
    );
    fails_at(
        &format!("{CAMERA}up = [0, 0, 0]\n"),
        "[0, 0, 0]",
        "camera.up must not be the zero vector",
    );
    fails_at(
        &CAMERA.replace("look_at = [0, 1, 0]", "look_at = [0, 5, 3]"),
        "[0, 5, 3]",
        "give camera.up",
    );
    fails_at(
        &format!("{CAMERA}aperture = -0.1\n"),
        "-0.1",
        "camera.aperture (lens radius) must be >= 0",
    );
    fails_at(
        &format!("{CAMERA}focus_distance = 0\n"),
        "focus_distance = |0",
        "camera.focus_distance must be > 0",
    );
}

#[test]
fn render_values() {
    fails_at(
        &format!("{CAMERA}[render]\nspp = 0\n"),
        "spp = |0",
        "render.spp must be a whole number from 1",
    );
    fails_at(
        &format!("{CAMERA}[whitted]\nmax_depth = 1001\n"),
        "1001",
        "whitted.max_depth must be a whole number from 0 to 1000",
    );
    fails_at(
        &format!("{CAMERA}[path]\nshadow_rays = 0\n"),
        "shadow_rays = |0",
        "path.shadow_rays must be a whole number from 1 to 1024",
    );
    fails_at(
        &format!("{CAMERA}[path]\nmax_depth = -1\n"),
        "-1",
        "path.max_depth must be",
    );
    fails_at(
        &format!("{CAMERA}[path]\nrr_start = 1.5\n"),
        "1.5",
        "whole number",
    );
    fails_at(
        &format!("{CAMERA}[render]\nbackground = [0, -1, 0]\n"),
        "[0, -1, 0]",
        "render.background must not be negative; channel green is -1",
    );
}

#[test]
fn material_values() {
    let m = |body: &str| format!("{CAMERA}[materials.m]\n{body}\n");
    fails_at(
        &m("type = \"diffuse\"\nalbedo = [0.5, 1.2, 0]"),
        "[0.5, 1.2, 0]",
        "materials.m.albedo must be in [0, 1] per channel",
    );
    fails_at(
        &m("type = \"diffuse\"\nalbedo = -0.1"),
        "-0.1",
        "channel red is -0.1",
    );
    fails_at(
        &m("type = \"diffuse\"\nalbedo = 0.5\nemission = [1, 1, -1]"),
        "[1, 1, -1]",
        "materials.m.emission must not be negative",
    );
    fails_at(
        &m("type = \"emitter\"\nemission = -3"),
        "-3",
        "must not be negative",
    );
    fails_at(
        &m("type = \"mirror\"\nreflectance = 2"),
        "reflectance = |2",
        "materials.m.reflectance must be in [0, 1]",
    );
    fails_at(
        &m("type = \"glossy\"\nexponent = -1"),
        "-1",
        "materials.m.exponent (Phong exponent) must be >= 0",
    );
    fails_at(
        &m("type = \"glass\"\nior = 0"),
        "ior = |0",
        "materials.m.ior (index of refraction) must be > 0",
    );
    fails_at(&m("type = \"glass\"\nior = -1.5"), "-1.5", "must be > 0");
    fails_at(
        &m("type = \"glass\"\nexponent = -2"),
        "-2",
        "exponent (Phong exponent) must be >= 0",
    );
    fails_at(
        &m("type = \"glass\"\nabsorption = [0, -1, 0]"),
        "[0, -1, 0]",
        "materials.m.absorption must not be negative",
    );
    fails_at(
        &m("type = \"plastic\"\nkd = 0.5\nks = [0.5, 0.6, 0.5]\nexponent = 10"),
        "[0.5, 0.6, 0.5]",
        "kd + ks must be at most 1 per channel",
    );
    fails_at(
        &m("type = \"plastic\"\nkd = 0.5\nks = 0.5\nexponent = -10"),
        "-10",
        "exponent (Phong exponent) must be >= 0",
    );
    fails_at(
        &m("type = \"plastic\"\nkd = 1.5\nks = 0\nexponent = 1"),
        "1.5",
        "materials.m.kd must be in [0, 1]",
    );
    fails_at(
        &format!("{CAMERA}[materials.\"\"]\ntype = \"mirror\"\n"),
        "\"\"]",
        "must not be empty",
    );
}

#[test]
fn object_values() {
    let o = |body: &str| {
        format!(
            "{CAMERA}{WHITE}[materials.glow]\ntype = \"emitter\"\nemission = 1\n[[objects]]\n{body}\n"
        )
    };
    fails_at(
        &o("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\nmaterial = \"white\""),
        "-1",
        "objects[0].radius must be > 0 and at most 1e15, found -1",
    );
    fails_at(
        &o("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1e16\nmaterial = \"white\""),
        "1e16",
        "at most 1e15",
    );
    fails_at(
        &o("type = \"sphere\"\ncenter = [0, -1e16, 0]\nradius = 1\nmaterial = \"white\""),
        "[0, -1e16, 0]",
        "objects[0].center: coordinates must be within +-1e15",
    );
    fails_at(
        &o("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0\nmaterial = \"white\""),
        "radius = |0",
        "radius must be > 0",
    );
    fails_at(
        &o("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"blue\""),
        "\"blue\"",
        "objects[0].material: unknown material \"blue\"; the file defines \"glow\", \"white\"",
    );
    let t = format!(
        "{CAMERA}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"blue\"\n"
    );
    fails_at(&t, "\"blue\"", "the file defines no materials");
    let tri = |c: &str| {
        o(&format!(
            "type = \"triangle\"\ncorners = {c}\nmaterial = \"glow\""
        ))
    };
    fails_at(
        &tri("[[0, 0, 0], [1, 1, 1], [2, 2, 2]]"),
        "[[0",
        "objects[0].corners: the triangle has zero area",
    );
    fails_at(
        &tri("[[0, 0, 0], [0, 0, 0], [0, 1, 0]]"),
        "[[0",
        "zero area",
    );
    fails_at(
        &tri("[[0, 0, 0], [1, 0, 0]]"),
        "[[0",
        "a triangle has 3 corners [[x, y, z], ...], found 2",
    );
    fails_at(
        &tri("[[0, 0, 0], [1, 0, 0], [0, nan, 0]]"),
        "nan",
        "objects[0].corners[2][1]: expected a finite number",
    );
    let quad = |c: &str| {
        o(&format!(
            "type = \"quad\"\ncorners = {c}\nmaterial = \"glow\""
        ))
    };
    fails_at(
        &quad("[[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]]"),
        "[[0",
        "the quad has zero area",
    );
    fails_at(
        &quad("[[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]]"),
        "[[0",
        "must go around it in order",
    );
    fails_at(
        &quad("[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.5]]"),
        "[[0",
        "must lie in one plane",
    );
    fails_at(
        &quad("[[0, 0, 0], [1, 0, 0], [1, 1, 0]]"),
        "[[0",
        "a quad has 4 corners",
    );
    fails_at(
        &quad("[[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 0]]"),
        "[[0",
        "found 5",
    );
    let facing = |f: &str| {
        o(&format!(
            "type = \"quad\"\ncorners = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\nfacing = {f}\nmaterial = \"white\""
        ))
    };
    fails_at(
        &facing("[1, 0, 0]"),
        "facing = |[1, 0, 0]",
        "objects[0].facing [1, 0, 0] lies in the plane of the quad",
    );
    fails_at(
        &facing("[0, 0, 0]"),
        "facing = |[0, 0, 0]",
        "objects[0].facing must not be the zero vector",
    );
    fails_at(
        &o("type = \"mesh\"\nfile = \"bunny.stl\"\nmaterial = \"white\""),
        "\"bunny.stl\"",
        "only Wavefront OBJ (.obj), glTF 2.0 (.gltf, .glb) and PLY (.ply) models are supported",
    );
    fails_at(
        &o("type = \"mesh\"\nfile = \"nowhere/bunny.obj\"\nmaterial = \"white\""),
        "\"nowhere/bunny.obj\"",
        "objects[0].file: cannot read the mesh \"nowhere/bunny.obj\"",
    );
    fails_at(
        &o("type = \"mesh\"\nfile = \"a.obj\"\nmaterial = \"red\""),
        "\"red\"",
        "unknown material",
    );
}

#[test]
fn object_index_in_messages() {
    let t = format!(
        "{CAMERA}{WHITE}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n\
         [[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = -2\nmaterial = \"white\"\n"
    );
    fails_at(&t, "-2", "objects[1].radius");
}

#[test]
fn diagnostics_show_file_line_column_and_caret() {
    let text = CAMERA.replace("fov = 40", "fov = 400");
    let e = parse(&text).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert_eq!(
        e.to_string(),
        "test.toml:4:7: error: camera.fov (horizontal, in degrees) must be between 0 and 180, \
         exclusive; found 400\n    | fov = 400\n    |       ^"
    );
}

#[test]
fn deep_nesting_and_long_input() {
    for open in ["[", "{a=", "[{a=["] {
        let text = format!("a = {}", open.repeat(50_000));
        let d = diagnostic(parse(&text), "deeply nested");
        assert_eq!(d.line, 1, "{d}");
    }
    let sphere =
        "[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"white\"\n";
    let long = format!("{CAMERA}{WHITE}{}", sphere.repeat(5000));
    assert_eq!(ok(&long).objects.len(), 5000);
    let t = format!(
        "{long}[[objects]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0.0\nmaterial = \"white\"\n"
    );
    let d = fails_at(&t, "radius = |0.0", "objects[5000].radius");
    assert_eq!(d.line, 6 + 4 + 5000 * 5 + 4);
}

// ---------------------------------------------------------------------------------------
// OBJ meshes.

const CUBE_OBJ: &str = "\
# a unit cube's bottom and top, with normals and uvs
mtllib cube.mtl
o bottom
v 0 0 0
v 1 0 0
v 1 0 1
v 0 0 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 -1 0
usemtl grey
f 1/1/1 2/2/1 3/3/1 4/4/1
o top
v 0 1 0 # trailing comment
v 1 1 0
v 1 1 1
v 0 1 1
vn 0 1 0
usemtl lamp
f -4/1/2 -1/4/2 -2/3/2 -3/2/2
";

const CUBE_MTL: &str = "\
newmtl grey
Kd 0.5 0.5 0.5 # comment
Ke 0 0 0
newmtl lamp
Kd 0 0 0
Ke 10 10 10
";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn mesh_scene(dir: &Path, object: &str) -> (PathBuf, String) {
    let text = format!("{CAMERA}{WHITE}[[objects]]\ntype = \"mesh\"\n{object}\n");
    (write(dir, "scene.toml", &text), text)
}

#[track_caller]
fn mesh_fails(dir: &Path, object: &str) -> Diagnostic {
    let (path, text) = mesh_scene(dir, object);
    match formats::load_scene_file(&path) {
        Err(Error::Input(d)) => *d,
        other => panic!("expected Error::Input, got {other:?}\n{text}"),
    }
}

#[test]
fn obj_with_mtl_materials() {
    let dir = temp_dir("mtl");
    write(&dir, "cube.obj", CUBE_OBJ);
    write(&dir, "cube.mtl", CUBE_MTL);
    let (path, _) = mesh_scene(&dir, "file = \"cube.obj\"\nname = \"cube\"");
    let s = formats::load_scene_file(&path).unwrap();
    assert_eq!(s.objects.len(), 2);
    assert_eq!(s.materials.len(), 3, "white plus the two MTL materials");
    assert_eq!(s.objects[0].name, "cube/grey");
    assert_eq!(s.objects[1].name, "cube/lamp");
    let grey = &s.materials[s.objects[0].material as usize];
    assert_eq!(grey.name, "cube.obj/grey");
    assert_eq!(
        grey.bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(!grey.is_emissive());
    let lamp = &s.materials[s.objects[1].material as usize];
    assert_eq!(lamp.emission, Color::splat(10.0));
    assert_eq!(lamp.bsdf, Bsdf::BLACK);
    let bottom = mesh(&s.objects[0].shape);
    assert_eq!(bottom.indices.len(), 2, "a quad face becomes two triangles");
    assert_eq!(bottom.positions.len(), 4);
    assert_eq!(bottom.normals, vec![-Vec3::Y; 4]);
    assert_eq!(bottom.uvs.len(), 4);
    assert_eq!(normal(bottom, 0), -Vec3::Y, "OBJ winding is kept");
    let top = mesh(&s.objects[1].shape);
    assert_eq!(normal(top, 0), Vec3::Y, "relative indices");
    assert!(top.positions.iter().all(|p| p.y == 1.0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn obj_with_scene_material_and_transform() {
    let dir = temp_dir("xform");
    write(&dir, "cube.obj", &CUBE_OBJ.replace('\n', "\r\n"));
    // No cube.mtl: a scene material makes it unnecessary.
    let (path, _) = mesh_scene(
        &dir,
        "file = \"cube.obj\"\nmaterial = \"white\"\nsmooth = false\n\
         scale = [2, -1, 1]\nrotate = [0, 90, 0]\ntranslate = [10, 0, 0]",
    );
    let s = formats::load_scene_file(&path).unwrap();
    assert_eq!(s.objects.len(), 1, "one material, one object");
    assert_eq!(s.objects[0].name, "objects[0]");
    assert_eq!(s.materials.len(), 1);
    let m = mesh(&s.objects[0].shape);
    assert_eq!(m.indices.len(), 4);
    assert!(m.normals.is_empty(), "smooth = false");
    assert_eq!(m.uvs.len(), 8);
    // (1, 0, 1) -> scale (2, 0, 1) -> 90 degrees about y (0, 0, -2)... -> + (10, 0, 0)
    let p = m.positions[2];
    let want = glam::Mat3::from_rotation_y(90f32.to_radians()) * Vec3::new(2.0, 0.0, 1.0)
        + Vec3::new(10.0, 0.0, 0.0);
    assert!(p.abs_diff_eq(want, 1e-5), "{p} vs {want}");
    // The bottom faced -y; mirrored in y it faces +y, and the winding is turned to agree.
    assert!(normal(m, 0).abs_diff_eq(Vec3::Y, 1e-5), "{}", normal(m, 0));

    let (path, _) = mesh_scene(&dir, "file = \"cube.obj\"\nmaterial = \"white\"");
    let s = formats::load_scene_file(&path).unwrap();
    let m = mesh(&s.objects[0].shape);
    assert_eq!(m.normals.len(), 8, "smooth by default");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn obj_problems_in_the_scene_file() {
    let dir = temp_dir("objscene");
    write(&dir, "cube.obj", CUBE_OBJ);
    let d = mesh_fails(&dir, "file = \"missing.obj\"\nmaterial = \"white\"");
    assert_eq!((d.line, d.column), (13, 8), "{d}");
    assert!(
        d.message.contains("cannot read the mesh \"missing.obj\""),
        "{d}"
    );
    let d = mesh_fails(
        &dir,
        "file = \"cube.obj\"\nmaterial = \"white\"\nscale = [1, 0, 1]",
    );
    assert_eq!((d.line, d.column), (15, 9), "{d}");
    assert!(
        d.message.contains("objects[0].scale must not be zero"),
        "{d}"
    );
    let d = mesh_fails(
        &dir,
        "file = \"cube.obj\"\nmaterial = \"white\"\nscale = 1e30",
    );
    assert_eq!((d.line, d.column), (15, 9), "{d}");
    assert!(d.message.contains("coordinates beyond +-1e15"), "{d}");
    let d = mesh_fails(
        &dir,
        "file = \"cube.obj\"\nmaterial = \"white\"\nsmooth = 1",
    );
    assert_eq!((d.line, d.column), (15, 10), "{d}");
    // No material and no cube.mtl: the OBJ's mtllib line is at fault.
    let d = mesh_fails(&dir, "file = \"cube.obj\"");
    assert_eq!(d.file, dir.join("cube.obj"));
    assert_eq!((d.line, d.column), (2, 8), "{d}");
    assert!(d.message.contains("cannot read the MTL file"), "{d}");
    assert!(d.message.contains("mesh of objects[0]"), "{d}");
    // No material and no mtllib at all.
    write(&dir, "plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    let d = mesh_fails(&dir, "file = \"plain.obj\"");
    assert_eq!((d.line, d.column), (13, 8), "{d}");
    assert!(d.message.contains("has no MTL material"), "{d}");
    assert!(d.message.contains("give the object a `material`"), "{d}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Loads `obj` (with `mtl` as `m.mtl`) through the library and returns the diagnostic.
#[track_caller]
fn obj_fails(obj_text: &str, mtl: Option<&str>, materials: bool) -> Diagnostic {
    let dir = temp_dir("objerr");
    let path = write(&dir, "m.obj", obj_text);
    if let Some(mtl) = mtl {
        write(&dir, "m.mtl", mtl);
    }
    let r = obj::load_obj(&path, materials);
    let _ = std::fs::remove_dir_all(&dir);
    match r {
        Err(Error::Input(d)) => *d,
        other => panic!("expected Error::Input, got {other:?}\n{obj_text}"),
    }
}

#[test]
fn obj_errors_name_the_line() {
    let tri = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
    let cases: &[(&str, (usize, usize), &str)] = &[
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            (4, 7),
            "vertex index 4 is out of range: 3 `v` line(s)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n",
            (4, 7),
            "indices start at 1",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
            (4, 7),
            "out of range",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -9223372036854775808\n",
            (4, 7),
            "out of range",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",
            (4, 7),
            "is not an index",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2 3\n",
            (4, 3),
            "texture coordinate index 1 is out of range",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//1 2 3\n",
            (4, 3),
            "normal index 1",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/2/3/4 2 3\n",
            (4, 3),
            "bad face vertex",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/x 2 3\n",
            (4, 3),
            "is not an index",
        ),
        (
            "v 0 0 0\nv 1 0 0\nf 1 2\n",
            (3, 1),
            "a face needs at least 3 vertices",
        ),
        (
            "v 0 0 0\nv 1 nan 0\n",
            (2, 5),
            "expected a finite number, found `nan`",
        ),
        ("v 0 0 0\nv 1 inf 0\n", (2, 5), "finite"),
        ("v 0 0 0\nv 1 1e39 0\n", (2, 5), "finite"),
        ("v 0 0 0\nv 1 x 0\n", (2, 5), "expected a number, found `x`"),
        ("v 0 0\n", (1, 1), "a vertex has 2 numbers"),
        ("v 0 0 0 1 1\n", (1, 1), "a vertex has 5 numbers"),
        ("v 0 0 0 0\n", (1, 9), "w must be non-zero"),
        ("vt 0\n", (1, 1), "expected a texture coordinate"),
        ("vn 0 1\n", (1, 1), "expected a normal"),
        (
            "\r\n\r\nv 0 0 0\r\nvn 0 1 a\r\n",
            (4, 8),
            "expected a number",
        ),
        ("usemtl\n", (1, 7), "`usemtl` needs a name"),
        ("mtllib   \n", (1, 10), "`mtllib` needs a name"),
    ];
    for (text, (line, col), msg) in cases {
        let d = obj_fails(text, None, false);
        assert_eq!((d.line, d.column), (*line, *col), "{d}\n{text}");
        assert!(d.message.contains(msg), "{d}");
        assert!(d.file.ends_with("m.obj"));
    }
    // Whole-file problems.
    let d = obj_fails("# nothing\n", None, false);
    assert!(d.message.contains("no faces"), "{d}");
    let d = obj_fails(&format!("{tri}f 1 1 1\n"), None, false);
    assert!(d.message.contains("no faces (with non-zero area)"), "{d}");
    let d = obj_fails(
        &format!("{tri}f 1 2 3\n").replace("v 0 1 0", "v 0 1 \u{0}"),
        None,
        false,
    );
    assert_eq!(d.line, 3, "{d}");
    let dir = temp_dir("objutf8");
    let p = dir.join("m.obj");
    std::fs::write(&p, b"v 0 0 0\nv 1 0 0\nv 0 1 \xff\nf 1 2 3\n").unwrap();
    let Err(Error::Input(d)) = obj::load_obj(&p, false) else {
        panic!("non-UTF-8 OBJ");
    };
    assert_eq!(d.line, 3, "{d}");
    let Err(Error::Input(d)) = obj::load_obj(&dir.join("none.obj"), false) else {
        panic!("missing OBJ");
    };
    assert!(d.message.contains("cannot read"), "{d}");
    let _ = std::fs::remove_dir_all(&dir);

    // MTL problems are reported in the MTL file.
    let obj_text = format!("mtllib m.mtl\n{tri}usemtl a\nf 1 2 3\n");
    let mtl_cases: &[(&str, (usize, usize), &str)] = &[
        (
            "newmtl a\nKd 1.5 0 0\n",
            (2, 1),
            "Kd (diffuse albedo) must be in [0, 1]",
        ),
        (
            "newmtl a\nKe 1 -1 0\n",
            (2, 1),
            "Ke (emission) must not be negative",
        ),
        (
            "newmtl a\nKd 0.5\n",
            (2, 1),
            "expected three numbers `Kd r g b`",
        ),
        ("newmtl a\nKa 0.5 0.5 x\n", (2, 12), "expected a number"),
        ("newmtl a\nNs\n", (2, 1), "expected a number after `Ns`"),
        ("newmtl a\nillum x\n", (2, 1), "illumination model"),
        ("newmtl a\nmap_Kd\n", (2, 1), "needs a file name"),
        ("newmtl\n", (1, 1), "`newmtl` needs a name"),
    ];
    for (mtl, (line, col), msg) in mtl_cases {
        let d = obj_fails(&obj_text, Some(mtl), true);
        assert_eq!((d.line, d.column), (*line, *col), "{d}\n{mtl}");
        assert!(d.message.contains(msg), "{d}");
        assert!(d.file.ends_with("m.mtl"), "{d}");
    }
    let d = obj_fails(&obj_text, Some("newmtl b\nKd 1 1 1\n"), true);
    assert_eq!((d.line, d.column), (5, 8), "{d}");
    assert!(d.message.contains("material `a` is not defined"), "{d}");
    assert!(d.file.ends_with("m.obj"));
    let d = obj_fails(&format!("{tri}usemtl a\nf 1 2 3\n"), None, true);
    assert!(d.message.contains("no `mtllib`"), "{d}");
}

#[test]
fn obj_details() {
    let dir = temp_dir("objdetails");
    // A pentagon as a fan; CRLF; tabs; vertex colours, points, lines and groups ignored;
    // a zero normal drops the normals; a degenerate triangle is dropped.
    let text = "v\t0 0 0 1 0 0\r\nv 1 0 0 1 0 0\r\nv 2 1 0 1 0 0\r\nv 1 2 0 1 0 0\r\n\
                v 0 1 0 1 0 0\r\nvn 0 0 0\r\ns 1\r\np 1\r\nl 1 2 3\r\ng\r\n\
                f 1//1 2//1 3//1 4//1 5//1\r\nf 1 1 2\r\n";
    let p = write(&dir, "fan.obj", text);
    let data = obj::load_obj(&p, false).unwrap();
    assert_eq!(data.meshes.len(), 1);
    let m = &data.meshes[0].mesh;
    assert_eq!(m.indices.len(), 3, "fan of 3, the degenerate one dropped");
    assert!(m.normals.is_empty());
    assert!(
        m.indices
            .iter()
            .flatten()
            .all(|&i| (i as usize) < m.positions.len())
    );
    assert!(data.materials.is_empty());
    // Two mtllib files on one line; a material without Kd gets the default albedo.
    write(&dir, "a.mtl", "newmtl a\nKe 1 1 1\n");
    write(&dir, "b.mtl", "newmtl b\nKd 0.25 0.25 0.25\n");
    let p = write(
        &dir,
        "two.obj",
        "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 3 2 1\n",
    );
    let data = obj::load_obj(&p, true).unwrap();
    assert_eq!(data.materials.len(), 2);
    assert_eq!(
        data.materials[0].bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(obj::DEFAULT_MTL_ALBEDO)
        }
    );
    assert_eq!(data.materials[0].emission, Color::ONE);
    assert_eq!(data.materials[1].name, "two.obj/b");
    assert_eq!(data.meshes.len(), 2);
    assert_eq!(data.meshes[0].material, Some(0));
    assert_eq!(data.meshes[1].material, Some(1));
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// The corpus: each file is a bad scene whose first line says where it must fail:
// `# expect: LINE:COLUMN message fragment`.

#[test]
fn corpus_of_bad_scenes() {
    let files = corpus::files_with_extension(&corpus::corpus("scenes"), "toml");
    assert!(files.len() >= 10, "the corpus has {} files", files.len());
    for file in files {
        let expect = corpus::expectation(&file);
        let (want, fragment) = ((expect.line, expect.column), &expect.fragment);
        match formats::load_scene_file(&file) {
            Err(Error::Input(d)) => {
                assert!(d.line > 0, "{d}");
                assert_eq!((d.line, d.column), want, "{}: {d}", file.display());
                assert!(
                    d.message.contains(fragment.as_str()),
                    "{}: {d}",
                    file.display()
                );
                assert_eq!(d.file, file);
            }
            other => panic!("{}: expected Error::Input, got {other:?}", file.display()),
        }
    }
}

// ---------------------------------------------------------------------------------------
// No input panics.

fn valid_scene() -> String {
    std::fs::read_to_string(repo_file("scenes/cornell-spheres.toml")).unwrap()
}

/// Every error must carry a sane position.
fn check_no_panic(text: &str) {
    if let Err(e) = parse(text) {
        match e {
            Error::Input(d) => {
                assert!(d.line <= text.lines().count() + 1, "{d}");
                let _ = d.to_string();
            }
            other => panic!("unexpected error kind {other:?}"),
        }
    }
}

const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "-",
    "1e400",
    "1e39",
    "0",
    "-1",
    "99999999999999999999",
    "4294967296",
    "[",
    "]",
    "[[",
    "]]",
    "{",
    "}",
    "\"",
    "'",
    "=",
    ",",
    ".",
    "\n",
    "#",
    " ",
    "\\",
    "\u{0}",
    "\u{feff}",
    "é",
    "true",
    "type",
    "quad",
    "sphere",
    "mesh",
    "\"x.obj\"",
    "[0, 0, 0]",
    "1979-05-27",
    "0x7fffffffffffffff",
    "\"\"\"",
    "[materials.white]",
    "[[objects]]",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check_no_panic(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_toml_like_text_never_panics(text in "[\\[\\]{}=,.\"'a-z0-9 \\n#+-]{0,200}") {
        check_no_panic(&text);
    }

    #[test]
    fn mutated_valid_scenes_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), 0usize..3, prop::sample::select(TOKENS), 0usize..12), 1..6)
    ) {
        let mut text = valid_scene();
        for (at, kind, token, len) in edits {
            let mut i = at.index(text.len() + 1);
            while !text.is_char_boundary(i) {
                i -= 1;
            }
            let mut end = (i + len).min(text.len());
            while !text.is_char_boundary(end) {
                end -= 1;
            }
            match kind {
                0 => text.insert_str(i, token),
                1 => text.replace_range(i..end, token),
                _ => text.replace_range(i..end, ""),
            }
        }
        check_no_panic(&text);
    }

    #[test]
    fn random_obj_text_never_panics(
        lines in proptest::collection::vec(
            ("(v|vt|vn|f|usemtl|mtllib|o|g|l|p|#|newmtl)",
             proptest::collection::vec("(-?[0-9]{1,3}(/-?[0-9]{0,2}){0,3}|nan|1e40|x| )", 0..6)),
            0..12)
    ) {
        let text: String = lines
            .iter()
            .map(|(k, args)| format!("{k} {}\n", args.join(" ")))
            .collect();
        let path = std::env::temp_dir().join("caustic-proptest-none").join("m.obj");
        for materials in [false, true] {
            match obj::parse_obj(text.as_bytes(), &path, materials) {
                Ok(data) => {
                    for m in &data.meshes {
                        let n = m.mesh.positions.len();
                        prop_assert!(m.mesh.indices.iter().flatten().all(|&i| (i as usize) < n));
                        prop_assert!(m.mesh.normals.is_empty() || m.mesh.normals.len() == n);
                        prop_assert!(m.mesh.positions.iter().all(|p| p.is_finite()));
                    }
                }
                Err(Error::Input(_)) => {}
                Err(e) => prop_assert!(false, "unexpected error {e:?}"),
            }
        }
    }
}

// Participating media: `[media.NAME]`, `[render] medium`, a glass's `medium` and the
// `boundary` material.

#[test]
fn media_are_read_with_both_ways_of_giving_their_coefficients() {
    use caustic_core::medium::{Homogeneous, Medium};
    let text = format!(
        "{CAMERA}
[render]
integrator = \"path\"
medium = \"fog\"

[materials.milky]
type = \"glass\"
ior = 1.33
medium = \"milk\"

[materials.box]
type = \"boundary\"
medium = \"smoke\"

[media.fog]
type = \"homogeneous\"
sigma_a = [0.01, 0.02, 0.03]
sigma_s = 0.1
g = 0.3

[media.milk]
type = \"homogeneous\"
albedo = [0.9, 0.8, 0.5]
mean_free_path = [0.5, 0.25, 2]
g = -0.2

[media.smoke]
type = \"homogeneous\"
sigma_s = 2
"
    );
    let s = ok(&text);
    let names: Vec<&str> = s.media.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["fog", "milk", "smoke"]);
    assert_eq!(s.medium, Some(0));
    assert!(s.uses_media());
    let Medium::Homogeneous(fog) = s.media[0].medium else {
        panic!("a homogeneous medium")
    };
    assert_eq!(fog.sigma_a, Color::new(0.01, 0.02, 0.03));
    assert_eq!(fog.sigma_s, Color::splat(0.1));
    assert_eq!(fog.phase.g, 0.3);
    let Medium::Homogeneous(milk) = s.media[1].medium else {
        panic!("a homogeneous medium")
    };
    let want =
        Homogeneous::from_albedo(Color::new(0.9, 0.8, 0.5), Color::new(0.5, 0.25, 2.0), -0.2);
    assert_eq!(milk, want);
    // sigma_t = 1 / mean free path; sigma_s = albedo sigma_t.
    let st = milk.sigma_t().to_array();
    for (c, want) in [2.0f32, 4.0, 0.5].into_iter().enumerate() {
        assert!((st[c] - want).abs() < 1e-6, "channel {c}: {}", st[c]);
    }
    assert!((milk.sigma_s.g() - 3.2).abs() < 1e-6);
    let Medium::Homogeneous(smoke) = s.media[2].medium else {
        panic!("a homogeneous medium")
    };
    assert_eq!((smoke.sigma_a, smoke.phase.g), (Color::ZERO, 0.0));

    let milky = &s.materials[0];
    assert_eq!((milky.medium, milky.boundary), (Some(1), false));
    assert!(matches!(milky.bsdf, Bsdf::Transmissive { ior, .. } if ior == 1.33));
    let boundary = &s.materials[1];
    assert_eq!((boundary.medium, boundary.boundary), (Some(2), true));
    assert_eq!(boundary.bsdf, Bsdf::INVISIBLE);

    // Scenes without media use none.
    let plain = ok(&format!("{CAMERA}{WHITE}"));
    assert!(plain.media.is_empty() && plain.medium.is_none() && !plain.uses_media());
}

#[test]
fn a_grid_medium_reads_its_densities_from_a_vol_file() {
    use caustic_core::formats::vol::write_vol;
    use caustic_core::geometry::Bounds;
    use caustic_core::medium::Medium;
    let dir = temp_dir("vol");
    let file_box = Bounds {
        min: glam::Vec3A::new(-1.0, 0.0, -1.0),
        max: glam::Vec3A::new(1.0, 2.0, 1.0),
    };
    let values: Vec<f32> = (0..2 * 3 * 4).map(|i| i as f32 / 8.0).collect();
    std::fs::write(
        dir.join("smoke.vol"),
        write_vol([2, 3, 4], file_box, &values),
    )
    .unwrap();
    let scene = |extra: &str| {
        format!(
            "{CAMERA}
[render]
integrator = \"path\"
medium = \"smoke\"

[media.smoke]
type = \"grid\"
density = \"smoke.vol\"
sigma_a = 0.1
sigma_s = [0.5, 0.6, 0.7]
g = 0.2
{extra}"
        )
    };
    let in_dir = |text: &str| formats::parse_scene_str(text, &dir.join("scene.toml"));
    let text = scene("");
    let s = in_dir(&text).unwrap_or_else(|e| panic!("{e}"));
    let Medium::Grid(grid) = &s.media[0].medium else {
        panic!("{:?}", s.media[0].medium)
    };
    assert_eq!(
        (grid.sigma_a, grid.sigma_s),
        (Color::splat(0.1), Color::new(0.5, 0.6, 0.7))
    );
    assert_eq!(grid.phase.g, 0.2);
    assert_eq!(grid.density.bounds(), file_box);
    // Voxel centres carry the file's values: the last voxel is 23 / 8.
    assert_eq!(
        grid.density.density(glam::Vec3A::new(0.5, 1.75, 0.75)),
        23.0 / 8.0
    );
    assert_eq!(grid.density.max_density(), 23.0 / 8.0);

    // `bounds` and `density_scale` override and scale.
    let text = scene("bounds = [[0, 0, 0], [4, 4, 4]]\ndensity_scale = 2\n");
    let s = in_dir(&text).unwrap_or_else(|e| panic!("{e}"));
    let Medium::Grid(grid) = &s.media[0].medium else {
        panic!()
    };
    assert_eq!(grid.density.bounds().max, glam::Vec3A::splat(4.0));
    assert_eq!(grid.density.max_density(), 23.0 / 4.0);

    // Errors are located at the key, or name the file and the byte.
    for (extra, needle, message) in [
        (
            "bounds = [[0, 0, 0], [0, 4, 4]]\n",
            "bounds = |[[0, 0, 0], [0, 4, 4]]",
            "must have a positive size on every axis",
        ),
        (
            "bounds = [[0, 0, 0]]\n",
            "bounds = |[[0, 0, 0]]",
            "two corners",
        ),
        (
            "density_scale = -1\n",
            "density_scale = |-1",
            "density_scale must be from 0",
        ),
    ] {
        let text = scene(extra);
        let d = diagnostic(in_dir(&text), &text);
        assert!(d.message.contains(message), "{}", d.message);
        assert_eq!(
            (d.line, d.column),
            position_of(&text, needle),
            "{}",
            d.message
        );
    }
    let text = scene("").replace("smoke.vol", "missing.vol");
    let d = diagnostic(in_dir(&text), &text);
    assert!(
        d.message
            .contains("cannot read the density grid \"missing.vol\""),
        "{}",
        d.message
    );
    assert_eq!(
        (d.line, d.column),
        position_of(&text, "density = |\"missing.vol\"")
    );
    // A file whose own box reaches past the coordinate limit, used as it is.
    let far = Bounds {
        min: file_box.min,
        max: glam::Vec3A::new(1e16, 2.0, 1.0),
    };
    std::fs::write(dir.join("smoke.vol"), write_vol([2, 3, 4], far, &values)).unwrap();
    let text = scene("");
    let d = diagnostic(in_dir(&text), &text);
    assert!(d.message.contains("corners within 1e15"), "{}", d.message);
    assert!(d.message.contains("(from the file)"), "{}", d.message);
    let mut bytes = write_vol([2, 3, 4], file_box, &values);
    bytes.truncate(60);
    std::fs::write(dir.join("smoke.vol"), bytes).unwrap();
    let text = scene("");
    let d = diagnostic(in_dir(&text), &text);
    assert!(
        d.message.contains("need a file of 144 bytes; it has 60"),
        "{}",
        d.message
    );
    assert!(d.file.ends_with("smoke.vol"), "{}", d.file.display());
}

#[test]
fn sppm_settings() {
    let d = parse(&format!(
        "{CAMERA}[render]\nintegrator = \"sppm\"\n[sppm]\nphotons_per_pass = 5000\n\
         initial_radius = 0.02\nalpha = 0.7\nmax_depth = 5\n"
    ))
    .unwrap();
    assert_eq!(d.render.integrator, IntegratorKind::Sppm);
    let s = &d.render.sppm;
    assert_eq!(s.photons_per_pass, Some(5000));
    assert_eq!(s.initial_radius, Some(0.02));
    assert_eq!((s.alpha, s.max_depth), (0.7, 5));
    let defaults = parse(CAMERA).unwrap().render.sppm;
    assert_eq!(defaults, caustic_core::desc::SppmSettings::default());
    assert_eq!(defaults.alpha, 2.0 / 3.0);
    fails_at(
        &format!("{CAMERA}[sppm]\nalpha = 1\n"),
        "alpha = |1",
        "sppm.alpha must be > 0 and < 1, found 1",
    );
    fails_at(
        &format!("{CAMERA}[sppm]\ninitial_radius = 0\n"),
        "initial_radius = |0",
        "sppm.initial_radius must be a finite number > 0",
    );
    fails_at(
        &format!("{CAMERA}[sppm]\nphotons_per_pass = 0\n"),
        "photons_per_pass = |0",
        "sppm.photons_per_pass",
    );
    fails_at(
        &format!("{CAMERA}[sppm]\nradius = 1\n"),
        "radius",
        "sppm: unknown field `radius`, expected one of `photons_per_pass`",
    );
}

#[test]
fn vcm_settings() {
    for (name, kind) in [("bdpt", IntegratorKind::Bdpt), ("vcm", IntegratorKind::Vcm)] {
        let d = parse(&format!(
            "{CAMERA}[render]\nintegrator = \"{name}\"\n[vcm]\nmax_depth = 7\nrr_start = 2\n\
             initial_radius = 0.03\nalpha = 0.75\n"
        ))
        .unwrap();
        assert_eq!(d.render.integrator, kind);
        let v = &d.render.vcm;
        assert_eq!((v.max_depth, v.rr_start), (Some(7), 2));
        assert_eq!((v.initial_radius, v.alpha), (Some(0.03), 0.75));
    }
    let defaults = parse(CAMERA).unwrap().render.vcm;
    assert_eq!(defaults, caustic_core::desc::VcmSettings::default());
    // Scenes without the table hash as before it existed.
    assert!(!format!("{:?}", parse(CAMERA).unwrap().render).contains("vcm"));
    fails_at(
        &format!("{CAMERA}[vcm]\nalpha = 1\n"),
        "alpha = |1",
        "vcm.alpha must be > 0 and < 1, found 1",
    );
    fails_at(
        &format!("{CAMERA}[vcm]\ninitial_radius = -1\n"),
        "initial_radius = |-1",
        "vcm.initial_radius must be a finite number > 0",
    );
    fails_at(
        &format!("{CAMERA}[vcm]\nmax_depth = -1\n"),
        "max_depth = |-1",
        "vcm.max_depth",
    );
    fails_at(
        &format!("{CAMERA}[vcm]\nradius = 1\n"),
        "radius",
        "vcm: unknown field `radius`, expected one of `max_depth`",
    );
}

#[test]
fn outside_medium_nests_media() {
    let media = "[media.fog]\ntype = \"homogeneous\"\nsigma_s = 0.1\n\n\
                 [media.milk]\ntype = \"homogeneous\"\nsigma_s = 5\n\n";
    let scene = |materials: &str| format!("{CAMERA}{media}{materials}");
    let s = ok(&scene(
        "[materials.box]\ntype = \"boundary\"\nmedium = \"fog\"\n\n\
         [materials.glass]\ntype = \"glass\"\nmedium = \"milk\"\noutside_medium = \"fog\"\n",
    ));
    let (fog, milk) = (0u32, 1u32);
    let glass = s.materials.iter().find(|m| m.name == "glass").unwrap();
    assert_eq!(
        (glass.medium, glass.outside_medium),
        (Some(milk), Some(fog))
    );
    let boxed = s.materials.iter().find(|m| m.name == "box").unwrap();
    assert_eq!((boxed.medium, boxed.outside_medium), (Some(fog), None));
    let s = ok(&scene(
        "[materials.inner]\ntype = \"boundary\"\nmedium = \"milk\"\noutside_medium = \"fog\"\n",
    ));
    assert_eq!(s.materials[0].outside_medium, Some(fog));
    for (materials, needle, message) in [
        (
            "[materials.g]\ntype = \"glass\"\noutside_medium = \"fog\"\n",
            "outside_medium = |\"fog\"",
            "needs a `medium` inside the object as well",
        ),
        (
            "[materials.g]\ntype = \"glass\"\nmedium = \"fog\"\noutside_medium = \"fog\"\n",
            "outside_medium = |\"fog\"",
            "is the medium inside too",
        ),
        (
            "[materials.g]\ntype = \"glass\"\nmedium = \"fog\"\noutside_medium = \"smoke\"\n",
            "outside_medium = |\"smoke\"",
            "smoke",
        ),
    ] {
        let text = scene(materials);
        let d = diagnostic(parse(&text), &text);
        assert!(d.message.contains(message), "{}", d.message);
        assert_eq!(
            (d.line, d.column),
            position_of(&text, needle),
            "{}",
            d.message
        );
    }
}
