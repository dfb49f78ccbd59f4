//! Mitsuba 3 scene files (`formats::mitsuba`): shapes, transforms, the sensor's field of
//! view, defaults and `$` substitution, `ref`/`id`, `include`, each BSDF mapping and its
//! warning, emitters, the integrator's depths, and located errors. Every scene is written
//! by the test itself.

use std::path::{Path, PathBuf};

use caustic_core::desc::{SceneDesc, ShapeDesc};
use caustic_core::formats::load_mitsuba_scene;
use caustic_core::formats::mitsuba::bsdf::phong_exponent;
use caustic_core::formats::mitsuba::sensor::horizontal_fov;
use caustic_core::material::{Bsdf, Conductor};
use caustic_core::texture::ShadingMap;
use caustic_core::{Color, Error, Vec3};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-mitsuba-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).unwrap();
    }
    std::fs::write(&path, text).unwrap();
    path
}

/// A scene with a small sensor and `body`.
fn scene(body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="16"/><rfilter type="box"/></film>
    </sensor>
{body}
</scene>
"#
    )
}

fn load(name: &str, text: &str) -> SceneDesc {
    let dir = temp_dir(name);
    let path = write(&dir, "scene.xml", text);
    load_mitsuba_scene(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The error of a scene that must fail: (line, column, message).
fn fails(name: &str, text: &str) -> (usize, usize, String) {
    let dir = temp_dir(name);
    let path = write(&dir, "scene.xml", text);
    match load_mitsuba_scene(&path) {
        Err(Error::Input(d)) => {
            assert_eq!(d.file, path, "{d}");
            (d.line, d.column, d.message)
        }
        Err(e) => panic!("{name}: not an input error: {e}"),
        Ok(_) => panic!("{name}: accepted"),
    }
}

fn mesh(desc: &SceneDesc, i: usize) -> &caustic_core::desc::MeshDesc {
    match &desc.objects[i].shape {
        ShapeDesc::Mesh(m) => m,
        other => panic!("not a mesh: {other:?}"),
    }
}

fn close(a: Vec3, b: Vec3) {
    assert!((a - b).length() < 1e-4, "{a:?} != {b:?}");
}

fn face_normal(m: &caustic_core::desc::MeshDesc, t: usize) -> Vec3 {
    let [a, b, c] = m.indices[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

fn warned(desc: &SceneDesc, fragment: &str) -> bool {
    desc.warnings.iter().any(|w| w.contains(fragment))
}

const DIFFUSE: &str = r#"<bsdf type="twosided"><bsdf type="diffuse"/></bsdf>"#;

#[test]
fn rectangle_cube_disk_and_sphere() {
    let body = format!(
        r#"<shape type="rectangle">{DIFFUSE}</shape>
<shape type="cube">{DIFFUSE}</shape>
<shape type="disk">{DIFFUSE}</shape>
<shape type="sphere"><point name="center" x="1" y="2" z="3"/><float name="radius" value="0.5"/>
  <transform name="to_world"><scale value="2"/><translate x="1"/></transform>{DIFFUSE}</shape>"#
    );
    let d = load("shapes", &scene(&body));
    assert_eq!(d.objects.len(), 4);
    // Rectangle: [-1, 1]^2 at z = 0, facing +z.
    let r = mesh(&d, 0);
    assert_eq!(r.indices.len(), 2);
    for p in &r.positions {
        assert_eq!(p.x.abs(), 1.0);
        assert_eq!(p.y.abs(), 1.0);
        assert_eq!(p.z, 0.0);
    }
    for t in 0..2 {
        close(face_normal(r, t), Vec3::Z);
    }
    // Cube: [-1, 1]^3, 12 triangles facing outwards.
    let c = mesh(&d, 1);
    assert_eq!(c.indices.len(), 12);
    for t in 0..12 {
        let [a, b, cc] = c.indices[t].map(|i| c.positions[i as usize]);
        let centroid = (a + b + cc) / 3.0;
        assert!(
            face_normal(c, t).dot(centroid) > 0.9,
            "face {t} faces inwards"
        );
        assert!(a.abs().max_element() == 1.0);
    }
    // Disk: unit radius at z = 0, facing +z.
    let k = mesh(&d, 2);
    assert!(k.indices.len() >= 64);
    assert!(
        k.positions
            .iter()
            .all(|p| p.length() <= 1.0 + 1e-6 && p.z == 0.0)
    );
    for t in 0..k.indices.len() {
        close(face_normal(k, t), Vec3::Z);
    }
    // Sphere: centre and radius inside to_world (scale 2, then translate x by 1).
    match d.objects[3].shape {
        ShapeDesc::Sphere { center, radius } => {
            close(center, Vec3::new(3.0, 4.0, 6.0));
            assert!((radius - 1.0).abs() < 1e-6);
        }
        ref other => panic!("{other:?}"),
    }
}

#[test]
fn transforms_compose_in_order() {
    // Scale, then rotate 90 degrees about z, then translate: (1, 0, 0) -> (2, 0) -> (0, 2)
    // -> (0, 2, 5). The other order puts it elsewhere.
    let body = format!(
        r#"<shape type="rectangle"><transform name="to_world">
    <scale x="2"/><rotate z="1" angle="90"/><translate z="5"/></transform>{DIFFUSE}</shape>
<shape type="rectangle"><transform name="to_world">
    <translate z="5"/><rotate z="1" angle="90"/><scale x="2"/></transform>{DIFFUSE}</shape>
<shape type="rectangle"><transform name="to_world">
    <matrix value="1 0 0 10  0 1 0 20  0 0 1 30  0 0 0 1"/></transform>{DIFFUSE}</shape>
<shape type="rectangle"><transform name="to_world">
    <rotate x="1" angle="-90"/></transform>{DIFFUSE}</shape>"#
    );
    let d = load("transforms", &scene(&body));
    // Corner (1, -1, 0) of the rectangle (index 1).
    close(mesh(&d, 0).positions[1], Vec3::new(1.0, 2.0, 5.0));
    close(mesh(&d, 1).positions[1], Vec3::new(2.0, 1.0, 5.0));
    // A row-major matrix: the last column translates.
    close(mesh(&d, 2).positions[0], Vec3::new(9.0, 19.0, 30.0));
    // Rotating +z by -90 degrees about x gives +y (counter-clockwise, right-handed).
    close(face_normal(mesh(&d, 3), 0), Vec3::Y);
}

#[test]
fn mirroring_transforms_keep_the_facing_of_analytic_shapes() {
    let body = format!(
        r#"<shape type="rectangle"><transform name="to_world"><scale x="-1"/></transform>{DIFFUSE}</shape>"#
    );
    let d = load("mirror", &scene(&body));
    // Mitsuba transforms the rectangle's normal by the inverse transpose: still +z.
    close(face_normal(mesh(&d, 0), 0), Vec3::Z);
}

#[test]
fn fov_axis_conversion() {
    // Checked against Mitsuba 3.9.1's `x_fov` of a perspective sensor of fov 30.
    let cases = [
        ("x", 200, 100, 30.0),
        ("y", 200, 100, 56.373_57),
        ("y", 100, 200, 15.261_48),
        ("diagonal", 200, 100, 26.954_74),
        ("diagonal", 100, 200, 13.6664),
        ("smaller", 200, 100, 56.373_57),
        ("smaller", 100, 200, 30.0),
        ("larger", 200, 100, 30.0),
        ("larger", 100, 200, 15.261_48),
    ];
    for (axis, w, h, want) in cases {
        let got = horizontal_fov(30.0, axis, w, h).unwrap();
        assert!((got - want).abs() < 1e-3, "{axis} {w}x{h}: {got} != {want}");
    }
    assert!(horizontal_fov(30.0, "z", 1, 1).is_none());
    // Through a file: fov_axis y on a 32 x 16 film.
    let text = scene("").replace(
        r#"<float name="fov" value="40"/>"#,
        r#"<float name="fov" value="30"/><string name="fov_axis" value="y"/>"#,
    );
    let text = text.replace(
        "</scene>",
        &format!("<shape type=\"cube\">{DIFFUSE}</shape></scene>"),
    );
    let d = load("fov", &text);
    assert!((d.camera.fov_x_degrees - 56.373_57).abs() < 1e-3);
    assert_eq!((d.camera.width, d.camera.height), (32, 16));
    // The camera looks along the lookat direction with its up.
    close(d.camera.eye, Vec3::new(0.0, 0.0, 5.0));
    close((d.camera.look_at - d.camera.eye).normalize(), -Vec3::Z);
    close(d.camera.up, Vec3::Y);
    // focal_length: 35 mm gives Mitsuba's x_fov of 57.871 on a 200 x 100 film.
    let t = horizontal_fov(
        caustic_core::formats::mitsuba::sensor::focal_length_fov(35.0),
        "diagonal",
        200,
        100,
    )
    .unwrap();
    assert!((t - 57.871_19).abs() < 1e-3, "{t}");
}

#[test]
fn defaults_substitution_and_settings() {
    let text = format!(
        r#"<scene version="3.0.0">
    <default name="spp" value="37"/>
    <default name="res" value="24"/>
    <default name="depth" value="5"/>
    <integrator type="path">
        <integer name="max_depth" value="$depth"/>
        <integer name="rr_depth" value="7"/>
    </integrator>
    <sensor type="thinlens">
        <float name="fov" value="45"/>
        <float name="aperture_radius" value="0.1"/>
        <float name="focus_distance" value="4"/>
        <sampler type="independent"><integer name="sample_count" value="$spp"/><integer name="seed" value="9"/></sampler>
        <film type="hdrfilm"><integer name="width" value="$res"/><integer name="height" value="${{res}}"/><rfilter type="box"/></film>
    </sensor>
    <shape type="cube">{DIFFUSE}</shape>
</scene>"#
    )
    .replace("${res}", "$res");
    let d = load("defaults", &text);
    assert_eq!(d.render.spp, 37);
    assert_eq!(d.render.seed, 9);
    assert_eq!((d.camera.width, d.camera.height), (24, 24));
    // Mitsuba's max_depth 5 (path segments) is caustic's 4 (bounces after the first hit).
    assert_eq!(d.render.path.max_depth, Some(4));
    assert_eq!(d.render.path.rr_start, 7);
    assert_eq!(d.camera.aperture_radius, 0.1);
    assert_eq!(d.camera.focus_distance, Some(4.0));

    let unbounded = load(
        "unbounded",
        &scene(&format!(
            r#"<integrator type="path"><integer name="max_depth" value="-1"/></integrator><shape type="cube">{DIFFUSE}</shape>"#
        )),
    );
    assert_eq!(unbounded.render.path.max_depth, None);
    assert_eq!(unbounded.render.path.rr_start, 5);
    let direct_only = load(
        "depth2",
        &scene(&format!(
            r#"<integrator type="path"><integer name="max_depth" value="2"/></integrator><shape type="cube">{DIFFUSE}</shape>"#
        )),
    );
    assert_eq!(direct_only.render.path.max_depth, Some(1));

    let (line, col, msg) = fails(
        "undefined",
        &scene(r#"<shape type="sphere"><float name="radius" value="$nope"/></shape>"#),
    );
    assert!(msg.contains("$nope"), "{msg}");
    assert_eq!(line, 7);
    assert!(col > 1);
}

#[test]
fn ref_and_id_share_one_material() {
    let body = r#"<bsdf type="diffuse" id="grey"><rgb name="reflectance" value="0.25, 0.5, 0.75"/></bsdf>
<shape type="rectangle"><ref id="grey"/></shape>
<shape type="cube"><ref id="grey"/></shape>
<shape type="disk"/>"#;
    let d = load("refs", &scene(body));
    assert_eq!(d.objects[0].material, d.objects[1].material);
    let m = &d.materials[d.objects[0].material as usize];
    assert_eq!(m.name, "grey");
    assert_eq!(
        m.bsdf,
        Bsdf::Diffuse {
            albedo: Color::new(0.25, 0.5, 0.75)
        }
    );
    // A shape without a BSDF gets Mitsuba's default: diffuse 0.5.
    let m = &d.materials[d.objects[2].material as usize];
    assert_eq!(
        m.bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    let (line, _, msg) = fails(
        "missing-ref",
        &scene(r#"<shape type="cube"><ref id="nothing"/></shape>"#),
    );
    assert_eq!(line, 7);
    assert!(msg.contains("nothing"), "{msg}");
    let (line, _, msg) = fails(
        "twice",
        &scene(
            r#"<bsdf type="diffuse" id="a"/>
<bsdf type="diffuse" id="a"/>"#,
        ),
    );
    assert_eq!(line, 8);
    assert!(msg.contains("given twice"), "{msg}");
}

#[test]
fn includes_resolve_relative_paths() {
    let dir = temp_dir("include");
    write(
        &dir,
        "parts/materials.xml",
        r#"<scene version="3.0.0">
    <bsdf type="conductor" id="metal"/>
    <include filename="shapes.xml"/>
</scene>"#,
    );
    write(
        &dir,
        "parts/shapes.xml",
        r#"<scene version="3.0.0"><shape type="cube"><ref id="metal"/></shape></scene>"#,
    );
    let main = write(
        &dir,
        "scene.xml",
        scene(r#"<include filename="parts/materials.xml"/>"#),
    );
    let d = load_mitsuba_scene(&main).unwrap();
    assert_eq!(d.objects.len(), 1);
    assert!(matches!(d.materials[0].bsdf, Bsdf::Conductor(c) if c.is_smooth()));
    // A file that includes itself stops at the depth limit, located.
    let selfish = write(
        &dir,
        "self.xml",
        r#"<scene version="3.0.0"><include filename="self.xml"/></scene>"#,
    );
    let Err(Error::Input(e)) = load_mitsuba_scene(&selfish) else {
        panic!("accepted")
    };
    assert!(e.message.contains("nest deeper"), "{e}");
    assert!(e.line >= 1);
}

/// The material the one shape of a scene of `bsdf` gets, and the scene's warnings.
fn mapped(name: &str, bsdf: &str) -> (Bsdf, SceneDesc) {
    let d = load(
        name,
        &scene(&format!("<shape type=\"cube\">{bsdf}</shape>")),
    );
    (d.materials[d.objects[0].material as usize].bsdf, d)
}

#[test]
fn each_bsdf_mapping() {
    let (b, d) = mapped(
        "diffuse",
        r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.1 0.2 0.3"/></bsdf>"#,
    );
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::new(0.1, 0.2, 0.3)
        }
    );
    // Not inside twosided: Mitsuba's is black from behind, which is said.
    assert!(warned(&d, "black seen from behind"), "{:?}", d.warnings);
    assert!(warned(&d, "scene.xml:"), "{:?}", d.warnings);

    let (b, d) = mapped("twosided", DIFFUSE);
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);

    let (b, d) = mapped(
        "dielectric",
        r#"<bsdf type="dielectric"><string name="int_ior" value="bk7"/><string name="ext_ior" value="air"/></bsdf>"#,
    );
    let Bsdf::Transmissive {
        ior,
        exponent: None,
        ..
    } = b
    else {
        panic!("{b:?}")
    };
    assert!((ior - 1.5046 / 1.00028).abs() < 1e-5);
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);

    let (b, d) = mapped("thin", r#"<bsdf type="thindielectric"/>"#);
    assert!(matches!(
        b,
        Bsdf::Transmissive {
            ior: 1.0,
            exponent: None,
            ..
        }
    ));
    assert!(warned(&d, "thin dielectric"));

    let (b, d) = mapped(
        "roughdielectric",
        r#"<bsdf type="roughdielectric"><float name="alpha" value="0.2"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#,
    );
    assert_eq!(
        b,
        Bsdf::RoughDielectric {
            ior: 1.5,
            alpha: 0.2
        }
    );
    // Mitsuba's default distribution is Beckmann: rendered as GGX, said.
    assert!(warned(&d, "roughdielectric") && warned(&d, "\"beckmann\""));
    let (b, d) = mapped(
        "roughdielectric-ggx",
        r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/></bsdf>"#,
    );
    assert!(
        matches!(b, Bsdf::RoughDielectric { alpha: 0.3, .. }),
        "{b:?}"
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);

    let (b, d) = mapped(
        "mirror",
        r#"<bsdf type="twosided"><bsdf type="conductor"/></bsdf>"#,
    );
    // Mitsuba's default conductor is "none", index 0 + 1i: a perfect smooth mirror.
    assert_eq!(
        b,
        Bsdf::Conductor(Conductor {
            alpha: 0.0,
            eta: Color::ZERO,
            k: Color::ONE,
            tint: Color::ONE
        })
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);

    // eta/k are taken as they are, exactly (complex Fresnel).
    let (b, d) = mapped(
        "etak",
        r#"<bsdf type="twosided"><bsdf type="conductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/></bsdf></bsdf>"#,
    );
    let Bsdf::Conductor(c) = b else {
        panic!("{b:?}")
    };
    assert_eq!(
        (c.eta, c.k),
        (Color::new(0.2, 0.9, 1.1), Color::new(3.9, 2.4, 2.1))
    );
    assert!(c.is_smooth() && d.warnings.is_empty(), "{:?}", d.warnings);

    // A named metal: Mitsuba's own RGB index; its normal-incidence reflectance is the
    // one Mitsuba renders (bench/peers/mitsuba/conductor_f0.py: 0.9667 ... 0.3241).
    let (b, _) = mapped(
        "gold",
        r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#,
    );
    let Bsdf::Conductor(c) = b else {
        panic!("{b:?}")
    };
    let f0 = caustic_core::material::conductor::fresnel_conductor(1.0, c.eta, c.k);
    assert!(
        (f0.r() - 0.9667).abs() < 1e-3 && (f0.b() - 0.3241).abs() < 1e-3,
        "{f0}"
    );

    let (b, d) = mapped(
        "roughconductor",
        r#"<bsdf type="roughconductor"><float name="alpha" value="0.1"/></bsdf>"#,
    );
    assert!(
        matches!(b, Bsdf::Conductor(c) if c.alpha == 0.1 && c.k == Color::ONE),
        "{b:?}"
    );
    assert!(warned(&d, "\"beckmann\""), "{:?}", d.warnings);
    let (b, d) = mapped(
        "roughconductor-ggx",
        r#"<bsdf type="twosided"><bsdf type="roughconductor"><string name="distribution" value="ggx"/><float name="alpha" value="0.2"/><string name="material" value="Cu"/></bsdf></bsdf>"#,
    );
    assert!(matches!(b, Bsdf::Conductor(c) if c.alpha == 0.2), "{b:?}");
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    // Walter's 198 about the half vector, a quarter of it about the mirror direction
    // (still the plastic's mapping).
    assert!((phong_exponent(0.1) - 49.5).abs() < 1e-3);

    let (b, d) = mapped(
        "plastic",
        r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.5"/><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#,
    );
    let Bsdf::Plastic { kd, ks, exponent } = b else {
        panic!("{b:?}")
    };
    assert!((ks.r() - 0.04).abs() < 1e-6 && (kd.r() - 0.5 * 0.96).abs() < 1e-6);
    assert_eq!(exponent, 10000.0);
    assert!(warned(&d, "Phong plastic"));

    let (b, _) = mapped(
        "roughplastic",
        r#"<bsdf type="roughplastic"><float name="alpha" value="0.5"/></bsdf>"#,
    );
    assert!(matches!(b, Bsdf::Plastic { exponent: 1.5, .. }), "{b:?}");

    let (b, d) = mapped(
        "bump",
        r#"<bsdf type="bumpmap"><texture type="checkerboard"/><bsdf type="diffuse"/></bsdf>"#,
    );
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(warned(&d, "no bitmap height texture"));

    // normalmap and bumpmap with bitmaps: the nested BSDF with the map, decoded as the
    // bitmap's `raw` says (Mitsuba's rule).
    let dir = temp_dir("maps");
    caustic_core::image_io::write_srgb8_png(&dir.join("n.png"), 2, 2, &[191, 128, 238].repeat(4))
        .unwrap();
    let body = r#"<bsdf type="normalmap" id="n"><texture name="normalmap" type="bitmap"><string name="filename" value="n.png"/><boolean name="raw" value="true"/></texture><bsdf type="diffuse"/></bsdf>
<bsdf type="bumpmap" id="b"><texture type="bitmap"><string name="filename" value="n.png"/><boolean name="raw" value="true"/></texture><float name="scale" value="0.25"/><bsdf type="diffuse"/></bsdf>
<shape type="sphere"><ref id="n"/></shape><shape type="sphere"><ref id="b"/></shape>"#;
    let path = write(&dir, "scene.xml", scene(body));
    let d = load_mitsuba_scene(&path).unwrap();
    let material = |i: usize| &d.materials[d.objects[i].material as usize];
    match &material(0).textures.shading {
        Some(ShadingMap::Normal(m)) => {
            assert!(!m.texture.srgb);
            assert_eq!(m.scale, 1.0);
        }
        other => panic!("{other:?}"),
    }
    match &material(1).textures.shading {
        Some(ShadingMap::Bump(m)) => assert_eq!(m.scale, 0.25),
        other => panic!("{other:?}"),
    }
    assert!(
        !d.warnings.iter().any(|w| w.contains("unperturbed")),
        "{:?}",
        d.warnings
    );

    let d = load(
        "mask",
        &scene(
            r#"<shape type="cube"><bsdf type="mask"><float name="opacity" value="0.3"/><bsdf type="diffuse"/></bsdf></shape>"#,
        ),
    );
    let m = &d.materials[0];
    let alpha = m.textures.alpha.as_ref().unwrap();
    assert_eq!((alpha.factor, alpha.cutoff), (0.3, 0.5));
    assert!(warned(&d, "cut-out"));

    let (b, d) = mapped("null", r#"<bsdf type="null"/>"#);
    assert_eq!(b, Bsdf::INVISIBLE);
    assert!(warned(&d, "straight transmission"));

    let (b, d) = mapped("principled", r#"<bsdf type="principled"/>"#);
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(warned(&d, "\"principled\" has no caustic counterpart"));

    // Checkerboard reflectance: its mean, warned.
    let (b, d) = mapped(
        "checker",
        r#"<bsdf type="twosided"><bsdf type="diffuse"><texture type="checkerboard" name="reflectance"/></bsdf></bsdf>"#,
    );
    let Bsdf::Diffuse { albedo } = b else {
        panic!("{b:?}")
    };
    assert!((albedo.r() - 0.3).abs() < 1e-6);
    assert!(warned(&d, "checkerboard"));

    // A property caustic does not read is named.
    let (_, d) = mapped(
        "unread",
        r#"<bsdf type="twosided"><bsdf type="diffuse"><float name="sheen" value="1"/></bsdf></bsdf>"#,
    );
    assert!(warned(&d, "property `sheen`"), "{:?}", d.warnings);
}

#[test]
fn emitters() {
    let dir = temp_dir("envmap");
    // A 2 x 1 environment map: the first envmap is the scene's map (file, scale and
    // to_world), a second one a constant background of its mean.
    let env = dir.join("sky.pfm");
    caustic_core::image_io::write_image(
        &env,
        2,
        1,
        &[1.0, 2.0, 3.0, 3.0, 2.0, 1.0],
        &Default::default(),
    )
    .unwrap();
    let body = format!(
        r#"<shape type="rectangle"><bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
  <emitter type="area"><rgb name="radiance" value="17, 12, 4"/></emitter></shape>
<emitter type="point"><point name="position" x="1" y="2" z="3"/><rgb name="intensity" value="5"/></emitter>
<emitter type="spot"><transform name="to_world"><lookat origin="0, 4, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
  <float name="cutoff_angle" value="30"/></emitter>
<emitter type="directional"><vector name="direction" x="0" y="-1" z="0"/><rgb name="irradiance" value="2"/></emitter>
<emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
<emitter type="envmap"><string name="filename" value="{0}"/><float name="scale" value="3"/>
  <transform name="to_world"><rotate y="1" angle="90"/></transform></emitter>
<emitter type="envmap"><string name="filename" value="{0}"/></emitter>"#,
        env.display()
    );
    let path = write(&dir, "scene.xml", scene(&body));
    let d = load_mitsuba_scene(&path).unwrap();
    let light = &d.materials[d.objects[0].material as usize];
    assert_eq!(light.emission, Color::new(17.0, 12.0, 4.0));
    assert!(!light.two_sided_emission);
    assert_eq!(d.point_lights[0].position, Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(d.point_lights[0].intensity, Color::splat(5.0));
    let s = &d.spot_lights[0];
    close(s.position, Vec3::new(0.0, 4.0, 0.0));
    close(s.direction.normalize(), -Vec3::Y);
    assert!((s.outer_angle - 30f32.to_radians()).abs() < 1e-6);
    assert!((s.inner_angle - 22.5f32.to_radians()).abs() < 1e-6);
    assert!(warned(&d, "falloff"));
    assert_eq!(d.directional_lights[0].irradiance, Color::splat(2.0));
    close(d.directional_lights[0].direction, -Vec3::Y);
    // The map, as read, with its scale and rotation.
    let e = d
        .environment
        .as_ref()
        .expect("the envmap is the scene's map");
    assert_eq!((e.width, e.height, e.scale), (2, 1, 3.0));
    assert_eq!(e.rgb.as_slice(), &[1.0, 2.0, 3.0, 3.0, 2.0, 1.0]);
    let want = caustic_core::desc::EnvironmentDesc::rotation_y(90.0);
    for (r, w) in e.to_world.iter().zip(&want) {
        for (a, b) in r.iter().zip(w) {
            assert!((a - b).abs() < 1e-5, "{:?} vs {want:?}", e.to_world);
        }
    }
    // Constant 0.1 plus the second map's mean (2, 2, 2).
    let bg = d.background;
    assert!(
        (bg.r() - 2.1).abs() < 1e-4 && (bg.b() - 2.1).abs() < 1e-4,
        "{bg:?}"
    );
    assert!(warned(&d, "this second one is a constant background"));
}

#[test]
fn malformed_input_is_located() {
    // An unclosed tag: roxmltree's position, line and column.
    let (line, col, msg) = fails(
        "unclosed",
        "<scene version=\"3.0.0\">\n  <shape type=\"cube\">\n</scene>\n",
    );
    assert!(msg.contains("malformed XML"), "{msg}");
    assert_eq!(line, 3, "{msg}");
    assert!(col >= 1);
    // A bad number: the line and column of the value.
    let text = scene(r#"<shape type="sphere"><float name="radius" value="1.2.3"/></shape>"#);
    let (line, col, msg) = fails("number", &text);
    assert_eq!(line, 7);
    let src = text.lines().nth(6).unwrap();
    assert_eq!(col, src.find("1.2.3").unwrap() + 1, "{msg}");
    assert!(
        msg.contains("expected a finite number") && msg.contains("1.2.3"),
        "{msg}"
    );
    // An unknown element is an error; an unknown plugin type a warning.
    let (line, _, msg) = fails("element", &scene("<shapes type=\"cube\"/>"));
    assert_eq!(line, 7);
    assert!(msg.contains("unknown element <shapes>"), "{msg}");
    let d = load(
        "plugin",
        &scene(&format!(
            "<shape type=\"cylinder\"/><shape type=\"cube\">{DIFFUSE}</shape>"
        )),
    );
    assert_eq!(d.objects.len(), 1);
    assert!(warned(&d, "<shape type=\"cylinder\">"), "{:?}", d.warnings);
    assert!(warned(&d, "scene.xml:7:"), "{:?}", d.warnings);
    // Film sizes are checked against desc::limits before anything is allocated.
    let (_, _, msg) = fails(
        "film",
        &scene("").replace("value=\"32\"", "value=\"100000000\""),
    );
    assert!(msg.contains("film width"), "{msg}");
    // Not a scene.
    let (line, _, msg) = fails("root", "<shape type=\"cube\"/>");
    assert_eq!(line, 1);
    assert!(msg.contains("<scene"), "{msg}");
}

#[test]
fn obj_and_ply_shapes_are_read_and_placed() {
    let dir = temp_dir("meshes");
    write(&dir, "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    write(
        &dir,
        "quad.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
    );
    let body = format!(
        r#"<shape type="obj"><string name="filename" value="tri.obj"/>
  <transform name="to_world"><translate x="5"/></transform>{DIFFUSE}</shape>
<shape type="ply"><string name="filename" value="quad.ply"/><boolean name="flip_normals" value="true"/>{DIFFUSE}</shape>"#
    );
    let path = write(&dir, "scene.xml", scene(&body));
    let d = load_mitsuba_scene(&path).unwrap();
    close(mesh(&d, 0).positions[1], Vec3::new(6.0, 0.0, 0.0));
    let q = mesh(&d, 1);
    assert_eq!(q.indices.len(), 2);
    close(face_normal(q, 0), -Vec3::Z);
    // Under a mirroring to_world, Mitsuba's front follows the vertex normals when there
    // are any (it stays +z here), else the transformed winding (it turns to -z).
    write(
        &dir,
        "normals.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         property float nx\nproperty float ny\nproperty float nz\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n-1 -1 0 0 0 1\n1 -1 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n",
    );
    let mirrored = |file: &str| {
        format!(
            r#"<shape type="ply"><string name="filename" value="{file}"/>
  <transform name="to_world"><scale x="-1"/></transform>{DIFFUSE}</shape>"#
        )
    };
    let body = mirrored("normals.ply") + &mirrored("quad.ply");
    let path = write(&dir, "mirrored.xml", scene(&body));
    let d = load_mitsuba_scene(&path).unwrap();
    close(face_normal(mesh(&d, 0), 0), Vec3::Z);
    close(face_normal(mesh(&d, 1), 0), -Vec3::Z);
    // A missing mesh is an error at the shape.
    let path = write(
        &dir,
        "missing.xml",
        scene(r#"<shape type="ply"><string name="filename" value="nope.ply"/></shape>"#),
    );
    let Err(Error::Input(e)) = load_mitsuba_scene(&path) else {
        panic!("accepted")
    };
    assert_eq!((e.file.as_path(), e.line), (path.as_path(), 7));
    assert!(e.message.contains("nope.ply"), "{e}");
}

#[test]
fn the_cornell_box_of_the_peer_comparison_loads() {
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .join("bench/peers/mitsuba/xml/cornell-spheres.xml");
    let d = load_mitsuba_scene(&path).unwrap();
    assert_eq!(d.objects.len(), 8);
    assert_eq!(d.render.spp, 64);
    assert_eq!(d.render.path.max_depth, None);
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    // The light faces down and is 0.5 wide.
    let light = d.objects.iter().position(|o| o.name == "light").unwrap();
    let m = mesh(&d, light);
    close(face_normal(m, 0), -Vec3::Y);
    let xs: Vec<f32> = m.positions.iter().map(|p| p.x).collect();
    assert!((xs.iter().cloned().fold(f32::MIN, f32::max) - 0.25).abs() < 1e-6);
}

/// A mesh to serialize: positions and triangles.
type RawMesh = (Vec<[f32; 3]>, Vec<[u32; 3]>);

/// A Mitsuba serialized file (version 4) holding `meshes`.
fn serialized(meshes: &[RawMesh]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for (k, (positions, triangles)) in meshes.iter().enumerate() {
        offsets.push(out.len() as u64);
        out.extend(0x041Cu16.to_le_bytes());
        out.extend(4u16.to_le_bytes());
        let mut raw = Vec::new();
        raw.extend(0x1000u32.to_le_bytes()); // single precision, positions only
        raw.extend(format!("mesh{k}\0").as_bytes());
        raw.extend((positions.len() as u64).to_le_bytes());
        raw.extend((triangles.len() as u64).to_le_bytes());
        for v in positions.iter().flatten() {
            raw.extend(v.to_le_bytes());
        }
        for i in triangles.iter().flatten() {
            raw.extend(i.to_le_bytes());
        }
        out.extend(miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6));
    }
    for o in &offsets {
        out.extend(o.to_le_bytes());
    }
    out.extend((meshes.len() as u32).to_le_bytes());
    out
}

#[test]
fn serialized_meshes() {
    let dir = temp_dir("serialized");
    let tri = (
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    );
    let quad = (
        vec![
            [0.0, 0.0, 1.0],
            [2.0, 0.0, 1.0],
            [2.0, 2.0, 1.0],
            [0.0, 2.0, 1.0],
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    let bytes = serialized(&[tri, quad]);
    std::fs::write(dir.join("m.serialized"), &bytes).unwrap();
    let body = format!(
        r#"<shape type="serialized"><string name="filename" value="m.serialized"/>{DIFFUSE}</shape>
<shape type="serialized"><string name="filename" value="m.serialized"/><integer name="shape_index" value="1"/>
  <transform name="to_world"><translate x="1"/></transform>{DIFFUSE}</shape>"#
    );
    let path = write(&dir, "scene.xml", scene(&body));
    let d = load_mitsuba_scene(&path).unwrap();
    assert_eq!(mesh(&d, 0).indices.len(), 1);
    let q = mesh(&d, 1);
    assert_eq!(q.indices, vec![[0, 1, 2], [0, 2, 3]]);
    close(q.positions[2], Vec3::new(3.0, 2.0, 1.0));
    // A truncated file, a count beyond the data, a shape_index beyond the meshes: errors.
    use caustic_core::formats::mitsuba::serialized::parse_serialized;
    let p = Path::new("m.serialized");
    for (bad, fragment) in [
        (bytes[..bytes.len() - 3].to_vec(), "dictionary"),
        (bytes[..20].to_vec(), ""),
        (vec![0x1c, 0x04, 9, 0], "version 9"),
    ] {
        let Err(Error::Input(e)) = parse_serialized(&bad, 0, p) else {
            panic!("accepted")
        };
        assert!(e.message.contains(fragment), "{e}");
    }
    let Err(Error::Input(e)) = parse_serialized(&bytes, 2, p) else {
        panic!("accepted")
    };
    assert!(e.message.contains("holds 2 meshes"), "{e}");
    let big = serialized(&[(vec![[0.0; 3]; 3], vec![[0, 1, 2]; 1])]);
    let mut raw = miniz_oxide::inflate::decompress_to_vec_zlib(&big[4..big.len() - 12]).unwrap();
    raw[10..18].copy_from_slice(&u64::MAX.to_le_bytes());
    let mut forged = big[..4].to_vec();
    forged.extend(miniz_oxide::deflate::compress_to_vec_zlib(&raw, 6));
    forged.extend(0u64.to_le_bytes());
    forged.extend(1u32.to_le_bytes());
    let Err(Error::Input(e)) = parse_serialized(&forged, 0, p) else {
        panic!("accepted")
    };
    assert!(e.message.contains("do not fit"), "{e}");
}

#[test]
fn old_scenes_have_their_names_upgraded() {
    use caustic_core::formats::mitsuba::props::snake_case;
    assert_eq!(snake_case("fovAxis"), "fov_axis");
    assert_eq!(snake_case("intIOR"), "int_ior");
    assert_eq!(snake_case("toWorld"), "to_world");
    assert_eq!(snake_case("sampleCount"), "sample_count");
    let text = scene(
        r#"<shape type="sphere"><bsdf type="dielectric"><float name="intIOR" value="2"/><float name="extIOR" value="1"/></bsdf></shape>"#,
    )
    .replace("version=\"3.0.0\"", "version=\"0.6.0\"");
    let d = load("old", &text);
    assert!(matches!(
        d.materials[0].bsdf,
        Bsdf::Transmissive { ior: 2.0, .. }
    ));
    assert!(warned(&d, "version 0.6.0"), "{:?}", d.warnings);
}

/// Media: the sensor's medium fills the scene, a `null` cube's heterogeneous interior
/// (a `.vol` grid placed by its `to_world`) becomes a boundary holding a grid medium, and a
/// dielectric's interior its glass's medium; coefficients follow Mitsuba's sigma_t x scale
/// and albedo.
#[test]
fn media_map_onto_caustic_media() {
    use caustic_core::formats::vol::write_vol;
    use caustic_core::geometry::Bounds;
    use caustic_core::medium::Medium;
    let dir = temp_dir("media");
    let unit = Bounds {
        min: glam::Vec3A::ZERO,
        max: glam::Vec3A::ONE,
    };
    let values: Vec<f32> = (0..8).map(|i| i as f32 / 7.0).collect();
    write(&dir, "smoke.vol", write_vol([2, 2, 2], unit, &values));
    let text = r#"<scene version="3.0.0">
    <medium type="homogeneous" id="fog">
        <float name="sigma_t" value="0.2"/>
        <rgb name="albedo" value="0.5, 0.75, 1"/>
        <float name="scale" value="2"/>
        <phase type="hg"><float name="g" value="0.3"/></phase>
    </medium>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
        <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="16"/><rfilter type="box"/></film>
        <ref id="fog"/>
    </sensor>
    <shape type="cube">
        <transform name="to_world"><scale value="0.5"/></transform>
        <bsdf type="null"/>
        <medium type="heterogeneous" name="interior">
            <volume type="gridvolume" name="sigma_t">
                <string name="filename" value="smoke.vol"/>
                <transform name="to_world"><translate value="-0.5, -0.5, -0.5"/></transform>
            </volume>
            <volume type="constvolume" name="albedo"><rgb name="value" value="0.9"/></volume>
            <float name="scale" value="4"/>
        </medium>
        <ref name="exterior" id="fog"/>
    </shape>
    <shape type="sphere">
        <point name="center" x="2" y="0" z="0"/>
        <bsdf type="dielectric"/>
        <medium type="homogeneous" name="interior"><float name="sigma_t" value="1"/></medium>
    </shape>
</scene>
"#;
    let path = write(&dir, "scene.xml", text);
    let desc = load_mitsuba_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(desc.warnings.is_empty(), "{:?}", desc.warnings);
    assert_eq!(desc.media.len(), 3);
    let fog = desc.medium.expect("the sensor's medium fills the scene") as usize;
    let Medium::Homogeneous(h) = &desc.media[fog].medium else {
        panic!("{:?}", desc.media[fog])
    };
    assert_eq!(desc.media[fog].name, "fog");
    // sigma_t = 0.2 x 2, sigma_s = albedo sigma_t.
    let close = |a: Color, b: Color| assert!((a - b).abs().max_element() < 1e-6, "{a} vs {b}");
    close(h.sigma_s, Color::new(0.2, 0.3, 0.4));
    close(h.sigma_a, Color::new(0.2, 0.1, 0.0));
    assert_eq!(h.phase.g, 0.3);
    let cube = &desc.materials[desc.objects[0].material as usize];
    assert!(cube.boundary && cube.bsdf == Bsdf::INVISIBLE);
    let Medium::Grid(g) = &desc.media[cube.medium.unwrap() as usize].medium else {
        panic!()
    };
    assert_eq!(g.density.bounds().min, glam::Vec3A::splat(-0.5));
    assert_eq!(g.density.bounds().max, glam::Vec3A::splat(0.5));
    close(g.sigma_s, Color::splat(3.6));
    close(g.sigma_a, Color::splat(0.4));
    assert_eq!(g.phase.g, 0.0);
    let glass = &desc.materials[desc.objects[1].material as usize];
    assert!(matches!(glass.bsdf, Bsdf::Transmissive { .. }) && !glass.boundary);
    let Medium::Homogeneous(inside) = &desc.media[glass.medium.unwrap() as usize].medium else {
        panic!()
    };
    // Mitsuba's default albedo, 0.75.
    close(inside.sigma_s, Color::splat(0.75));

    // The cube's exterior is the medium outside it.
    assert_eq!(cube.outside_medium, Some(fog as u32));

    // An exterior medium on a shape without an interior one, other than the sensor's, is
    // warned about; a medium behind an opaque BSDF too.
    let interior =
        r#"<medium type="homogeneous" name="interior"><float name="sigma_t" value="1"/></medium>"#;
    let text = text.replace(interior, "").replace(
        r#"<bsdf type="dielectric"/>"#,
        r#"<bsdf type="dielectric"/><medium type="homogeneous" name="exterior"/>"#,
    );
    let path = write(&dir, "scene2.xml", &text);
    let desc = load_mitsuba_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        warned(&desc, "an `exterior` medium on a shape without"),
        "{:?}",
        desc.warnings
    );
    let text = scene(
        r#"<shape type="sphere"><bsdf type="twosided"><bsdf type="diffuse"/></bsdf><medium type="homogeneous" name="interior"/></shape>"#,
    );
    let desc = load("media-opaque", &text);
    assert!(warned(&desc, "never reached"), "{:?}", desc.warnings);

    // A missing grid file is a located error.
    let text = scene(
        r#"<shape type="cube"><bsdf type="null"/><medium type="heterogeneous" name="interior">
        <volume type="gridvolume" name="sigma_t"><string name="filename" value="none.vol"/></volume>
        </medium></shape>"#,
    );
    let (line, _, message) = fails("media-missing", &text);
    assert!(
        message.contains("cannot read the grid \"none.vol\""),
        "{message}"
    );
    assert_eq!(line, 8, "{message}"); // the <volume> element
}
