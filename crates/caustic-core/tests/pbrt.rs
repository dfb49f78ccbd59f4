//! pbrt-v4 scene files (`formats::pbrt`): camera conventions (the field of view's axis,
//! LookAt's left-handed frame, checked by rendering an asymmetric scene), transforms,
//! area lights and their facing, materials, textures, media, instancing, includes, the
//! shipped Cornell box against its TOML twin, located errors, and mutated files that must
//! fail cleanly. Every scene is written by the test itself (or is one of `scenes/`).

use std::path::{Path, PathBuf};

use caustic_core::desc::{IntegratorKind, MeshDesc, SceneDesc, ShapeDesc};
use caustic_core::film::Film;
use caustic_core::formats::pbrt::color::{blackbody_rgb, blackbody_xyz};
use caustic_core::formats::pbrt::settings::horizontal_fov;
use caustic_core::formats::{load_pbrt_scene, parse_scene_str};
use caustic_core::integrator::Integrator;
use caustic_core::material::Bsdf;
use caustic_core::render::{RenderRequest, render};
use caustic_core::world::Scene;
use caustic_core::{Color, Error, Vec3};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-pbrt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: impl AsRef<[u8]>) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn load(name: &str, text: &str) -> SceneDesc {
    let dir = temp_dir(name);
    let path = write(&dir, "scene.pbrt", text);
    load_pbrt_scene(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The error of a scene that must fail: (line, column, message).
fn fails(name: &str, text: &str) -> (usize, usize, String) {
    let dir = temp_dir(name);
    let path = write(&dir, "scene.pbrt", text);
    match load_pbrt_scene(&path) {
        Err(Error::Input(d)) => {
            assert_eq!(d.file, path, "{d}");
            (d.line, d.column, d.message)
        }
        other => panic!("{name}: expected an input error, got {other:?}"),
    }
}

/// A right-handed camera (pbrt's `Scale -1 1 1` before `LookAt`, as exporters write it):
/// caustic's world is pbrt's, unmirrored.
const RIGHT_HANDED: &str = "Scale -1 1 1\nLookAt 0 0 5  0 0 0  0 1 0\nCamera \"perspective\" \"float fov\" 40\nFilm \"rgb\" \"integer xresolution\" 32 \"integer yresolution\" 16\nWorldBegin\n";

fn mesh(desc: &SceneDesc, i: usize) -> &MeshDesc {
    match &desc.objects[i].shape {
        ShapeDesc::Mesh(m) => m,
        other => panic!("object {i} is {other:?}"),
    }
}

fn face_normal(m: &MeshDesc, t: usize) -> Vec3 {
    let [a, b, c] = m.indices[t].map(|i| m.positions[i as usize]);
    (b - a).cross(c - a).normalize()
}

fn close(a: Vec3, b: Vec3) {
    assert!((a - b).length() < 1e-4, "{a} != {b}");
}

fn warned(desc: &SceneDesc, fragment: &str) -> bool {
    desc.warnings.iter().any(|w| w.contains(fragment))
}

fn render_film(desc: &SceneDesc, spp: u32, seed: u64) -> Film {
    let scene = Scene::build(desc);
    let integrator = Integrator::new(&scene, desc.render.integrator).unwrap();
    let mut film = Film::new(desc.camera.width, desc.camera.height);
    let request = RenderRequest {
        spp,
        samples: 0..spp,
        seed,
        threads: Some(2),
    };
    render(&scene, &integrator, &request, &mut film, &|_| {}).unwrap();
    film
}

/// The summed luminance-ish value (r + g + b) of the pixels of columns `x0..x1`.
fn column_sum(film: &Film, x0: u32, x1: u32) -> f64 {
    let mut s = 0.0;
    for y in 0..film.height() {
        for x in x0..x1 {
            s += film.pixel_f64(x, y).iter().sum::<f64>();
        }
    }
    s
}

#[test]
fn the_field_of_view_spans_the_shorter_axis() {
    // Wide image: fov is vertical.
    let t = |deg: f32| (deg.to_radians() / 2.0).tan();
    let wide = horizontal_fov(30.0, 64, 32);
    assert!((t(wide) - 2.0 * t(30.0)).abs() < 1e-5, "{wide}");
    // Tall image: fov is horizontal.
    assert!((horizontal_fov(30.0, 32, 64) - 30.0).abs() < 1e-4);
    let desc = load(
        "fov",
        "LookAt 0 0 5 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 30\nFilm \"rgb\" \"integer xresolution\" 64 \"integer yresolution\" 32\nWorldBegin\nShape \"sphere\"\n",
    );
    assert!((desc.camera.fov_x_degrees - wide).abs() < 1e-4);
    assert_eq!((desc.camera.width, desc.camera.height), (64, 32));
    close(desc.camera.eye, Vec3::new(0.0, 0.0, 5.0));
    close(
        (desc.camera.look_at - desc.camera.eye).normalize(),
        Vec3::new(0.0, 0.0, -1.0),
    );
    // pbrt's defaults: 1280 x 720, 16 samples, volpath with maxdepth 5, fov 90.
    let d = load(
        "defaults",
        "Camera \"perspective\"\nWorldBegin\nShape \"sphere\"\n",
    );
    assert_eq!((d.camera.width, d.camera.height), (1280, 720));
    assert_eq!(d.render.spp, 16);
    assert_eq!(d.render.integrator, IntegratorKind::Path);
    assert_eq!(d.render.path.max_depth, Some(5));
    assert!((d.camera.fov_x_degrees - horizontal_fov(90.0, 1280, 720)).abs() < 1e-4);
}

/// An area-lit sphere at world +x, seen by a pbrt camera on +z: pbrt's left-handed
/// LookAt puts world +x on the image's left (its x axis is up x dir = -x); with
/// `Scale -1 1 1` first it is on the right. Rendered, so that a mirrored import fails.
#[test]
fn lookat_is_left_handed_and_the_image_is_not_mirrored() {
    let body = "WorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nTranslate 1.2 0 0\nShape \"sphere\" \"float radius\" 0.5\nAttributeEnd\n";
    let head = "Camera \"perspective\" \"float fov\" 60\nFilm \"rgb\" \"integer xresolution\" 32 \"integer yresolution\" 16\nSampler \"independent\" \"integer pixelsamples\" 4\nIntegrator \"path\" \"integer maxdepth\" 1\n";
    let plain = load("lh", &format!("LookAt 0 0 5 0 0 0 0 1 0\n{head}{body}"));
    let film = render_film(&plain, 4, 0);
    let (left, right) = (column_sum(&film, 0, 16), column_sum(&film, 16, 32));
    assert!(
        left > 10.0 && right == 0.0,
        "pbrt's image has the sphere on the left: {left} {right}"
    );
    let flipped = load(
        "rh",
        &format!("Scale -1 1 1\nLookAt 0 0 5 0 0 0 0 1 0\n{head}{body}"),
    );
    let film = render_film(&flipped, 4, 0);
    let (left, right) = (column_sum(&film, 0, 16), column_sum(&film, 16, 32));
    assert!(
        right > 10.0 && left == 0.0,
        "mirrored camera: the sphere on the right: {left} {right}"
    );
    // The same upwards: a sphere at +y is at the top either way.
    let up = load(
        "up",
        &format!(
            "LookAt 0 0 5 0 0 0 0 1 0\n{head}{}",
            body.replace("Translate 1.2 0 0", "Translate 0 0.6 0")
        ),
    );
    let film = render_film(&up, 4, 0);
    let mut top = 0.0;
    let mut bottom = 0.0;
    for y in 0..16 {
        for x in 0..32 {
            let v: f64 = film.pixel_f64(x, y).iter().sum();
            if y < 8 { top += v } else { bottom += v }
        }
    }
    assert!(top > 2.0 * bottom, "{top} {bottom}");
}

/// A one-sided emitting triangle pair facing the camera lights the image; reversed (by
/// ReverseOrientation, by its winding, or by a mirroring Scale) it is dark, under both
/// camera conventions (the importer's mirror must not turn faces).
#[test]
fn area_lights_face_where_pbrt_says() {
    let quad = "Shape \"trianglemesh\" \"point3 P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] \"integer indices\" [0 1 2 0 2 3]\n";
    let cases = [
        ("", true),
        ("ReverseOrientation\n", false),
        // pbrt carries the object normal +z by the transform: to -z here.
        ("Scale 1 1 -1\n", false),
        ("Scale -1 1 1\n", true),
        ("Scale -1 1 1\nReverseOrientation\n", false),
    ];
    for camera in ["", "Scale -1 1 1\n"] {
        for (pre, lit) in cases {
            let text = format!(
                "{camera}LookAt 0 0 5 0 0 0 0 1 0\nCamera \"perspective\" \"float fov\" 40\nFilm \"rgb\" \"integer xresolution\" 8 \"integer yresolution\" 8\nWorldBegin\nAttributeBegin\nAreaLightSource \"diffuse\" \"rgb L\" [2 2 2]\n{pre}{quad}AttributeEnd\n"
            );
            let desc = load("facing", &text);
            let m = mesh(&desc, 0);
            // The quad's winding normal, as seen by caustic (the camera is on +z).
            let towards_camera = face_normal(m, 0).dot(desc.camera.eye - m.positions[0]) > 0.0;
            assert_eq!(towards_camera, lit, "camera {camera:?}, {pre:?}");
            let film = render_film(&desc, 1, 0);
            let sum = column_sum(&film, 0, 8);
            assert_eq!(sum > 0.0, lit, "camera {camera:?}, {pre:?}: {sum}");
        }
    }
    // Two-sided: lit from behind too; scale multiplies L.
    let desc = load(
        "twosided",
        &format!(
            "{RIGHT_HANDED}AreaLightSource \"diffuse\" \"rgb L\" [2 3 4] \"float scale\" 0.5 \"bool twosided\" true\nReverseOrientation\n{quad}"
        ),
    );
    let m = &desc.materials[desc.objects[0].material as usize];
    assert_eq!(m.emission, Color::new(1.0, 1.5, 2.0));
    assert!(m.two_sided_emission);
}

#[test]
fn transforms_compose_as_pbrt_composes_them() {
    let centre = |body: &str| -> (Vec3, f32) {
        let desc = load(
            "tf",
            &format!("{RIGHT_HANDED}{body}\nShape \"sphere\" \"float radius\" 0.5\n"),
        );
        match desc.objects.last().unwrap().shape {
            ShapeDesc::Sphere { center, radius } => (center, radius),
            ref other => panic!("{other:?}"),
        }
    };
    // Each directive post-multiplies: the last one written applies to the shape first.
    let (c, r) = centre("Translate 1 0 0\nScale 2 2 2\nTranslate 0 1 0");
    close(c, Vec3::new(1.0, 2.0, 0.0));
    assert!((r - 1.0).abs() < 1e-6);
    // Rotate: degrees counter-clockwise about the axis (right-handed).
    let (c, _) = centre("Rotate 90 0 0 1\nTranslate 1 0 0");
    close(c, Vec3::new(0.0, 1.0, 0.0));
    // Transform: 16 numbers, column by column (the translation last).
    let (c, _) = centre("Transform [1 0 0 0  0 1 0 0  0 0 1 0  3 4 5 1]");
    close(c, Vec3::new(3.0, 4.0, 5.0));
    let (c, _) = centre("Translate 1 0 0\nConcatTransform [2 0 0 0  0 2 0 0  0 0 2 0  0 1 0 1]");
    close(c, Vec3::new(1.0, 1.0, 0.0));
    // Attributes and (pbrt-v3) transform blocks restore; named coordinate systems.
    let (c, _) = centre("Translate 1 0 0\nAttributeBegin\nTranslate 5 5 5\nAttributeEnd");
    close(c, Vec3::new(1.0, 0.0, 0.0));
    let (c, _) = centre("Translate 1 0 0\nTransformBegin\nTranslate 5 5 5\nTransformEnd");
    close(c, Vec3::new(1.0, 0.0, 0.0));
    let (c, _) = centre(
        "Translate 0 0 7\nCoordinateSystem \"seven\"\nIdentity\nTranslate 1 0 0\nCoordSysTransform \"seven\"",
    );
    close(c, Vec3::new(0.0, 0.0, 7.0));
    // "camera" is the camera's frame: a sphere at camera-space z = 2 lies 2 in front of it.
    let (c, _) = centre("CoordSysTransform \"camera\"\nTranslate 0 0 2");
    close(c, Vec3::new(0.0, 0.0, 3.0));
    let desc = load(
        "tb",
        &format!("{RIGHT_HANDED}TransformBegin\nTransformEnd\nShape \"sphere\"\n"),
    );
    assert!(warned(&desc, "TransformBegin is pbrt-v3's"));
}

#[test]
fn shapes_meshes_and_files() {
    let dir = temp_dir("shapes");
    write(
        &dir,
        "tri.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
    );
    let text = format!(
        "{RIGHT_HANDED}Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"point2 uv\" [0 0 1 0 0 1]\n\
         Shape \"plymesh\" \"string filename\" \"tri.ply\"\n\
         Shape \"bilinearmesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0 1 1 0]\n\
         Shape \"disk\" \"float radius\" 2 \"float height\" 1\n\
         Shape \"sphere\" \"float zmax\" 0.5\n\
         Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"normal N\" [0 0 -1 0 0 -1 0 0 -1]\n\
         Shape \"cylinder\"\n"
    );
    let path = write(&dir, "scene.pbrt", text);
    let desc = load_pbrt_scene(&path).unwrap();
    assert_eq!(desc.objects.len(), 6, "the cylinder is skipped");
    assert!(warned(&desc, "the shape \"cylinder\" is not supported"));
    assert!(warned(&desc, "partial spheres"));
    let tri = mesh(&desc, 0);
    close(face_normal(tri, 0), Vec3::Z);
    // pbrt's v runs up, caustic's down.
    assert_eq!(tri.uvs[2], caustic_core::Vec2::new(0.0, 0.0));
    assert_eq!(tri.uvs[0], caustic_core::Vec2::new(0.0, 1.0));
    assert_eq!(mesh(&desc, 1).positions, tri.positions);
    close(face_normal(mesh(&desc, 1), 0), Vec3::Z);
    // A bilinear patch: two triangles facing dp/du x dp/dv = +z.
    let quad = mesh(&desc, 2);
    assert_eq!(quad.indices.len(), 2);
    for t in 0..2 {
        close(face_normal(quad, t), Vec3::Z);
    }
    let disk = mesh(&desc, 3);
    assert!(
        disk.positions
            .iter()
            .all(|p| (p.z - 1.0).abs() < 1e-6 && p.length() <= 2.3)
    );
    close(face_normal(disk, 0), Vec3::Z);
    let area: f32 = (0..disk.indices.len())
        .map(|t| {
            let [a, b, c] = disk.indices[t].map(|i| disk.positions[i as usize]);
            (b - a).cross(c - a).length() / 2.0
        })
        .sum();
    assert!(
        (area / (std::f32::consts::PI * 4.0) - 1.0).abs() < 1e-3,
        "{area}"
    );
    // With normals the surface faces them (pbrt's FaceForward).
    close(face_normal(mesh(&desc, 5), 0), -Vec3::Z);
}

#[test]
fn materials_map_to_their_nearest() {
    let mapped = |material: &str| -> (Bsdf, SceneDesc) {
        let desc = load(
            "mat",
            &format!("{RIGHT_HANDED}Material {material}\nShape \"sphere\"\n"),
        );
        (desc.materials[desc.objects[0].material as usize].bsdf, desc)
    };
    let (b, _) = mapped("\"diffuse\" \"rgb reflectance\" [0.2 0.3 0.4]");
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::new(0.2, 0.3, 0.4)
        }
    );
    let (b, d) = mapped("\"diffuse\" \"rgb reflectance\" [2 0.3 0.4]");
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::new(1.0, 0.3, 0.4)
        }
    );
    assert!(warned(&d, "clamped"));
    let (b, d) = mapped("\"dielectric\" \"float eta\" 1.33");
    assert_eq!(
        b,
        Bsdf::Transmissive {
            ior: 1.33,
            exponent: None,
            absorption: Color::ZERO
        }
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    let (b, d) = mapped("\"dielectric\" \"spectrum eta\" \"glass-BK7\"");
    assert!(
        matches!(b, Bsdf::Transmissive { ior, exponent: None, .. } if (ior - 1.5168).abs() < 1e-6)
    );
    assert!(warned(&d, "no dispersion"));
    let (b, d) = mapped("\"dielectric\" \"float roughness\" 0.01");
    // remaproughness: alpha = sqrt(0.01) = 0.1, the GGX rough dielectric pbrt renders.
    assert_eq!(
        b,
        Bsdf::RoughDielectric {
            ior: 1.5,
            alpha: 0.1
        }
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    let conductor = |b: Bsdf| match b {
        Bsdf::Conductor(c) => c,
        other => panic!("not a conductor: {other:?}"),
    };
    // A reflectance r becomes eta 1, k = 2 sqrt(r) / sqrt(1 - r) (pbrt-v4), which
    // reflects r at normal incidence.
    let (b, d) = mapped("\"conductor\" \"rgb reflectance\" [0.5 0.8 0.25]");
    let c = conductor(b);
    assert_eq!((c.alpha, c.eta, c.tint), (0.0, Color::ONE, Color::ONE));
    let f0 = caustic_core::material::conductor::fresnel_conductor(1.0, c.eta, c.k);
    for (got, want) in f0.to_array().into_iter().zip([0.5, 0.8, 0.25]) {
        assert!((got - want).abs() < 1e-5, "{f0:?}");
    }
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    // pbrt's default conductor is copper, as Mitsuba's table gives it.
    let cu = caustic_core::material::conductor::preset("copper").unwrap();
    let (b, d) = mapped("\"conductor\"");
    let c = conductor(b);
    assert_eq!((c.eta.to_array(), c.k.to_array()), (cu.eta, cu.k));
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
    let au = caustic_core::material::conductor::preset("gold").unwrap();
    let (b, _) = mapped(
        "\"conductor\" \"spectrum eta\" \"metal-Au-eta\" \"spectrum k\" \"metal-Au-k\" \"float roughness\" 0.04 \"bool remaproughness\" false",
    );
    let c = conductor(b);
    assert_eq!(
        (c.eta.to_array(), c.k.to_array(), c.alpha),
        (au.eta, au.k, 0.04)
    );
    let (b, _) = mapped("\"conductor\" \"rgb eta\" [0.2 0.2 0.2] \"rgb k\" [3 3 3]");
    let c = conductor(b);
    assert_eq!((c.eta, c.k), (Color::splat(0.2), Color::splat(3.0)));
    let (b, d) = mapped("\"coateddiffuse\" \"rgb reflectance\" [0.5 0.5 0.5]");
    let f0 = 0.04f32;
    assert!(
        matches!(b, Bsdf::Plastic { kd, ks, exponent } if (kd.r() - 0.5 * (1.0 - f0)).abs() < 1e-6 && (ks.r() - f0).abs() < 1e-6 && exponent == 10000.0),
        "{b:?}"
    );
    assert!(warned(&d, "Phong plastic"));
    let (b, d) = mapped("\"hair\"");
    assert_eq!(
        b,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(warned(&d, "\"hair\" is not supported"));
    // An unread parameter is named.
    let (_, d) = mapped("\"diffuse\" \"float sigma\" 20");
    assert!(
        warned(&d, "\"float sigma\" is not supported"),
        "{:?}",
        d.warnings
    );
    // Named materials, shared by shapes; mix is its first.
    let desc = load(
        "named",
        &format!(
            "{RIGHT_HANDED}MakeNamedMaterial \"a\" \"string type\" \"diffuse\" \"rgb reflectance\" [0.1 0.2 0.3]\nMakeNamedMaterial \"m\" \"string type\" \"mix\" \"string materials\" [\"a\" \"a\"]\nNamedMaterial \"a\"\nShape \"sphere\"\nShape \"sphere\"\nNamedMaterial \"m\"\nShape \"sphere\"\n"
        ),
    );
    assert_eq!(desc.objects[0].material, desc.objects[1].material);
    assert_eq!(
        desc.materials[desc.objects[2].material as usize].bsdf,
        Bsdf::Diffuse {
            albedo: Color::new(0.1, 0.2, 0.3)
        }
    );
    // The default material: diffuse 0.5.
    let desc = load("default", &format!("{RIGHT_HANDED}Shape \"sphere\"\n"));
    assert_eq!(
        desc.materials[0].bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
}

#[test]
fn textures_and_spectra() {
    let dir = temp_dir("tex");
    // A 2 x 1 PNG: red, blue.
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, 2, 1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&[255, 0, 0, 0, 0, 255]).unwrap();
    }
    write(&dir, "t.png", png);
    let text = format!(
        "{RIGHT_HANDED}Texture \"img\" \"spectrum\" \"imagemap\" \"string filename\" \"t.png\" \"float scale\" 0.5\n\
         Texture \"check\" \"spectrum\" \"checkerboard\" \"rgb tex1\" [1 1 1] \"rgb tex2\" [0 0 0]\n\
         Material \"diffuse\" \"texture reflectance\" \"img\"\nShape \"sphere\"\n\
         Material \"diffuse\" \"texture reflectance\" \"check\"\nShape \"sphere\"\n\
         Material \"diffuse\" \"spectrum reflectance\" [400 0.2 500 0.4 600 0.6]\nShape \"sphere\"\n"
    );
    let desc = load_pbrt_scene(&write(&dir, "scene.pbrt", text)).unwrap();
    let m0 = &desc.materials[desc.objects[0].material as usize];
    assert_eq!(
        m0.bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    let tex = m0.textures.base_color.as_ref().expect("an image texture");
    let a = tex.average();
    assert!((a.x - 0.5).abs() < 0.01 && (a.z - 0.5).abs() < 0.01, "{a}");
    let m1 = &desc.materials[desc.objects[1].material as usize];
    assert_eq!(
        m1.bsdf,
        Bsdf::Diffuse {
            albedo: Color::splat(0.5)
        }
    );
    assert!(warned(&desc, "no procedural textures"));
    let m2 = &desc.materials[desc.objects[2].material as usize];
    assert!(matches!(m2.bsdf, Bsdf::Diffuse { albedo } if (albedo.g() - 0.4).abs() < 1e-6));
    assert!(warned(&desc, "read as grey"));
}

/// pbrt-v4's blackbody: normalised to luminance 1, with the chromaticity of Planck's law.
/// CIE illuminant A (2856 K) is at (0.44757, 0.40745) (CIE 15:2004); the fitted matching
/// functions are within 0.002 of it. A wrong temperature scale would miss by far more.
#[test]
fn blackbody_has_the_planckian_chromaticity() {
    for (t, x, y) in [(2856.0, 0.44757, 0.40745), (6500.0, 0.3135, 0.3237)] {
        let [cx, cy, cz] = blackbody_xyz(t);
        let s = cx + cy + cz;
        assert!((cy - 1.0).abs() < 1e-9);
        assert!(
            (cx / s - x).abs() < 0.002 && (cy / s - y).abs() < 0.002,
            "{t} K: {} {}",
            cx / s,
            cy / s
        );
    }
    let warm = blackbody_rgb(2856.0);
    assert!(warm.r() > warm.g() && warm.g() > warm.b());
    let desc = load(
        "bb",
        &format!(
            "{RIGHT_HANDED}AreaLightSource \"diffuse\" \"blackbody L\" 6500 \"float scale\" 2\nShape \"sphere\"\n"
        ),
    );
    let e = desc.materials[desc.objects[0].material as usize].emission;
    let luminance = 0.2126 * e.r() + 0.7152 * e.g() + 0.0722 * e.b();
    assert!((luminance - 2.0).abs() < 0.01, "{e:?}");
}

#[test]
fn lights_and_settings() {
    let desc = load(
        "lights",
        &format!(
            "Sampler \"zsobol\" \"integer pixelsamples\" 8 \"integer seed\" 3\nIntegrator \"bdpt\" \"integer maxdepth\" 7\n{RIGHT_HANDED}\
             LightSource \"point\" \"rgb I\" [1 2 3] \"point3 from\" [1 2 3]\n\
             AttributeBegin\nTranslate 0 1 0\nLightSource \"spot\" \"rgb I\" [5 5 5] \"point3 from\" [0 0 0] \"point3 to\" [0 -1 0] \"float coneangle\" 20 \"float conedelta\" 5\nAttributeEnd\n\
             LightSource \"distant\" \"rgb L\" [2 2 2] \"point3 from\" [0 1 0] \"point3 to\" [0 0 0]\n\
             LightSource \"infinite\" \"rgb L\" [0.1 0.2 0.3]\n\
             LightSource \"goniometric\"\nShape \"sphere\"\n"
        ),
    );
    // (The Sampler and Integrator came before the camera; order is free before WorldBegin.)
    assert_eq!(desc.render.spp, 8);
    assert_eq!(desc.render.seed, 3);
    assert_eq!(desc.render.integrator, IntegratorKind::Bdpt);
    assert_eq!(desc.render.vcm.max_depth, Some(7));
    assert_eq!(desc.point_lights[0].intensity, Color::new(1.0, 2.0, 3.0));
    close(desc.point_lights[0].position, Vec3::new(1.0, 2.0, 3.0));
    let spot = &desc.spot_lights[0];
    close(spot.position, Vec3::Y);
    close(spot.direction.normalize(), -Vec3::Y);
    assert!((spot.outer_angle - 20f32.to_radians()).abs() < 1e-6);
    assert!((spot.inner_angle - 15f32.to_radians()).abs() < 1e-6);
    close(desc.directional_lights[0].direction.normalize(), -Vec3::Y);
    assert_eq!(desc.background, Color::new(0.1, 0.2, 0.3));
    assert!(warned(&desc, "\"goniometric\" is not supported"));
    let d = load(
        "sppm",
        &format!(
            "Integrator \"sppm\" \"integer maxdepth\" 3 \"float radius\" 0.2\n{RIGHT_HANDED}Shape \"sphere\"\n"
        ),
    );
    assert_eq!(d.render.integrator, IntegratorKind::Sppm);
    assert_eq!(
        (d.render.sppm.max_depth, d.render.sppm.initial_radius),
        (3, Some(0.2))
    );
    let d = load(
        "ao",
        &format!("Integrator \"ambientocclusion\"\n{RIGHT_HANDED}Shape \"sphere\"\n"),
    );
    assert_eq!(d.render.integrator, IntegratorKind::Path);
    assert!(warned(&d, "no counterpart"));
    let d = load(
        "unbounded",
        &format!(
            "Integrator \"volpath\" \"integer maxdepth\" -1\n{RIGHT_HANDED}Shape \"sphere\"\n"
        ),
    );
    assert_eq!(d.render.path.max_depth, None);
}

#[test]
fn media_and_interfaces() {
    let desc = load(
        "media",
        &format!(
            "MakeNamedMedium \"fog\" \"string type\" \"homogeneous\" \"rgb sigma_a\" [0.1 0.1 0.1] \"rgb sigma_s\" [0.5 0.5 0.5] \"float scale\" 2 \"float g\" 0.3\n\
             MediumInterface \"\" \"fog\"\n{RIGHT_HANDED}\
             MakeNamedMedium \"milk\" \"string type\" \"homogeneous\" \"rgb sigma_s\" [4 4 4]\n\
             MakeNamedMedium \"cloud\" \"string type\" \"nanovdb\"\n\
             AttributeBegin\nMediumInterface \"milk\" \"fog\"\nMaterial \"interface\"\nShape \"sphere\"\nAttributeEnd\n\
             AttributeBegin\nMediumInterface \"milk\" \"fog\"\nMaterial \"dielectric\"\nShape \"sphere\"\nAttributeEnd\n"
        ),
    );
    assert_eq!(desc.media.len(), 2);
    assert_eq!(desc.medium, Some(0), "the camera's medium fills the scene");
    let caustic_core::medium::Medium::Homogeneous(h) = &desc.media[0].medium else {
        panic!()
    };
    let want = caustic_core::medium::Homogeneous::new(Color::splat(0.2), Color::splat(1.0), 0.3);
    assert_eq!(*h, want);
    let boundary = &desc.materials[desc.objects[0].material as usize];
    assert!(boundary.boundary);
    assert_eq!((boundary.medium, boundary.outside_medium), (Some(1), None));
    let glass = &desc.materials[desc.objects[1].material as usize];
    assert!(!glass.boundary && glass.medium == Some(1));
    assert!(warned(&desc, "\"nanovdb\" is not supported"));
}

/// Object `o`'s mesh in world coordinates, corner by corner in winding order, and its
/// vertex normals (an instance's carried out of object space).
fn world_triangles(o: &caustic_core::desc::ObjectDesc) -> (Vec<[Vec3; 3]>, Vec<Vec3>) {
    let (mesh, to_world) = match &o.shape {
        ShapeDesc::Mesh(m) => (m.clone(), glam::Affine3A::IDENTITY),
        ShapeDesc::Instance(i) => ((*i.mesh).clone(), i.to_world),
        other => panic!("not a mesh: {other:?}"),
    };
    let normal = to_world.matrix3.inverse().transpose();
    let tris = mesh
        .indices
        .iter()
        .map(|t| t.map(|k| to_world.transform_point3(mesh.positions[k as usize])))
        .collect();
    let normals = mesh
        .normals
        .iter()
        .map(|&n| Vec3::from(normal * glam::Vec3A::from(n)).normalize())
        .collect();
    (tris, normals)
}

/// Instances place, mesh by mesh, the geometry that the same shapes written out in place
/// give; their meshes are stored once per handedness of the placement.
#[test]
fn instances_equal_their_shapes_written_out() {
    let shapes = "Shape \"sphere\" \"float radius\" 0.25\nTranslate 0 1 0\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2] \"normal N\" [0 0.6 0.8 0 0 1 0.6 0 0.8]\n";
    let places = [
        "Translate 2 0 0",
        "Rotate 90 0 1 0\nScale 2 2 2",
        "Translate 0 0 3\nScale -1 1 1",
        "Translate 0 3 0",
    ];
    let instanced: String = places
        .iter()
        .map(|p| format!("AttributeBegin\n{p}\nObjectInstance \"thing\"\nAttributeEnd\n"))
        .collect();
    let inline: String = places
        .iter()
        .map(|p| format!("AttributeBegin\n{p}\n{shapes}AttributeEnd\n"))
        .collect();
    let instanced = load(
        "inst",
        &format!("{RIGHT_HANDED}ObjectBegin \"thing\"\n{shapes}ObjectEnd\n{instanced}"),
    );
    let inline = load("inline", &format!("{RIGHT_HANDED}{inline}"));
    assert_eq!(instanced.objects.len(), 8);
    for (a, b) in instanced.objects.iter().zip(&inline.objects) {
        match (&a.shape, &b.shape) {
            (ShapeDesc::Sphere { .. }, _) => assert_eq!(a.shape, b.shape),
            (ShapeDesc::Instance(_), ShapeDesc::Mesh(_)) => {
                let ((ta, na), (tb, nb)) = (world_triangles(a), world_triangles(b));
                assert_eq!(ta.len(), tb.len());
                for (x, y) in ta.iter().zip(&tb) {
                    for k in 0..3 {
                        close(x[k], y[k]);
                    }
                }
                for (x, y) in na.iter().zip(&nb) {
                    close(*x, *y);
                }
            }
            other => panic!("{other:?}"),
        }
    }
    let meshes: Vec<_> = instanced
        .objects
        .iter()
        .filter_map(|o| match &o.shape {
            ShapeDesc::Instance(i) => Some(i.mesh.clone()),
            _ => None,
        })
        .collect();
    // Three placements keep handedness and share one mesh; the mirrored one has its own.
    assert_eq!(meshes.len(), 4);
    assert!(std::sync::Arc::ptr_eq(&meshes[0], &meshes[1]));
    assert!(std::sync::Arc::ptr_eq(&meshes[0], &meshes[3]));
    assert!(!std::sync::Arc::ptr_eq(&meshes[0], &meshes[2]));
    assert!(
        matches!(instanced.objects[2].shape, ShapeDesc::Sphere { radius, .. } if (radius - 0.5).abs() < 1e-6)
    );
}

#[test]
fn includes_resolve_against_the_scene_directory() {
    let dir = temp_dir("include");
    std::fs::create_dir_all(dir.join("parts")).unwrap();
    write(
        &dir,
        "parts/materials.pbrt",
        "MakeNamedMaterial \"red\" \"string type\" \"diffuse\" \"rgb reflectance\" [0.8 0.1 0.1]\nInclude \"parts/shape.pbrt\"\n",
    );
    write(
        &dir,
        "parts/shape.pbrt",
        "NamedMaterial \"red\"\nShape \"sphere\"\n",
    );
    let path = write(
        &dir,
        "scene.pbrt",
        format!("{RIGHT_HANDED}Include \"parts/materials.pbrt\"\nImport \"parts/shape.pbrt\"\n"),
    );
    let desc = load_pbrt_scene(&path).unwrap();
    assert_eq!(desc.objects.len(), 2);
    // An error in an included file names that file.
    write(
        &dir,
        "parts/bad.pbrt",
        "\n  Shape \"sphere\" \"float radius\" \"x\"\n",
    );
    let path = write(
        &dir,
        "bad.pbrt",
        format!("{RIGHT_HANDED}Include \"parts/bad.pbrt\"\n"),
    );
    match load_pbrt_scene(&path) {
        Err(Error::Input(d)) => {
            assert!(d.file.ends_with("parts/bad.pbrt"), "{d}");
            assert_eq!((d.line, d.column), (2, 33), "{d}");
        }
        other => panic!("{other:?}"),
    }
    // A file including itself stops at the nesting limit.
    write(&dir, "loop.pbrt", "Include \"loop.pbrt\"\n");
    let path = write(
        &dir,
        "loops.pbrt",
        format!("{RIGHT_HANDED}Include \"loop.pbrt\"\n"),
    );
    let Err(Error::Input(d)) = load_pbrt_scene(&path) else {
        panic!()
    };
    assert!(d.message.contains("nest deeper than 16"), "{d}");
}

#[test]
fn malformed_input_is_located() {
    let cases: [(&str, (usize, usize), &str); 6] = [
        (
            "Camera \"perspective\"\nWorldBegin\nShape \"sphere\" \"float radius\" [1\n",
            (3, 32),
            "`]`",
        ),
        (
            "Camera \"perspective\"\nWorldBegin\n  Shapes \"sphere\"\n",
            (3, 3),
            "unknown directive `Shapes`",
        ),
        (
            "Camera \"perspective\"\nWorldBegin\nShape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 3]\n",
            (3, 53),
            "index 3 is out of range",
        ),
        (
            "Camera \"perspective\" \"float fov\" 180\nWorldBegin\nShape \"sphere\"\n",
            (1, 22),
            "fov must lie in (0, 180)",
        ),
        (
            "Camera \"perspective\"\nShape \"sphere\"\nWorldBegin\n",
            (2, 1),
            "only allowed after WorldBegin",
        ),
        (
            "Camera \"perspective\"\nWorldBegin\nShape \"sphere\" \"string s\" \"tab\\q\"\n",
            (3, 31),
            "unknown escape",
        ),
    ];
    for (text, at, fragment) in cases {
        let (line, col, msg) = fails("bad", text);
        assert_eq!((line, col), at, "{msg}");
        assert!(msg.contains(fragment), "{msg}");
    }
}

/// Random byte edits of a valid scene: each must load or fail with a located input
/// error, never panic.
#[test]
fn mutated_scenes_fail_cleanly() {
    let seed = format!(
        "{RIGHT_HANDED}MakeNamedMaterial \"w\" \"string type\" \"diffuse\" \"rgb reflectance\" [0.5 0.5 0.5]\n\
         AttributeBegin\nNamedMaterial \"w\"\nAreaLightSource \"diffuse\" \"rgb L\" [1 1 1]\nTranslate 0 1 0\n\
         Shape \"trianglemesh\" \"point3 P\" [0 0 0 1 0 0 0 1 0] \"integer indices\" [0 1 2] \"normal N\" [0 0 1 0 0 1 0 0 1]\nAttributeEnd\n\
         ObjectBegin \"o\"\nShape \"sphere\" \"float radius\" 0.5\nObjectEnd\nObjectInstance \"o\"\n\
         LightSource \"spot\" \"point3 from\" [0 2 0] \"point3 to\" [0 0 0]\n"
    );
    let dir = temp_dir("mutate");
    let path = dir.join("m.pbrt");
    let ok = load_pbrt_scene(&write(&dir, "m.pbrt", &seed));
    assert!(ok.is_ok(), "{ok:?}");
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let alphabet = b" \n\"[]#-.0123456789eAZaz\\";
    let mut failures = 0;
    for _ in 0..400 {
        let mut bytes = seed.clone().into_bytes();
        for _ in 0..1 + next() % 3 {
            let i = (next() % bytes.len() as u64) as usize;
            match next() % 3 {
                0 => bytes[i] = alphabet[(next() % alphabet.len() as u64) as usize],
                1 => {
                    bytes.remove(i);
                }
                _ => bytes.insert(i, alphabet[(next() % alphabet.len() as u64) as usize]),
            }
        }
        std::fs::write(&path, &bytes).unwrap();
        match load_pbrt_scene(&path) {
            Ok(_) => {}
            Err(Error::Input(d)) => {
                failures += 1;
                assert!(d.line >= 1 && d.column >= 1, "unlocated: {d}");
            }
            Err(e) => panic!("not an input error: {e}"),
        }
    }
    assert!(
        failures > 50,
        "the mutations should break most scenes ({failures})"
    );
}

/// The shipped `scenes/cornell-box.pbrt` against `scenes/cornell-diffuse.toml`: the same
/// camera, surfaces (facing included) and materials, and the same image mean within the
/// standard error of four independent renders each.
#[test]
fn the_shipped_cornell_box_matches_its_toml_twin() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let pbrt = load_pbrt_scene(&root.join("scenes/cornell-box.pbrt")).unwrap();
    let toml_path = root.join("scenes/cornell-diffuse.toml");
    let toml = parse_scene_str(&std::fs::read_to_string(&toml_path).unwrap(), &toml_path).unwrap();
    assert!(
        pbrt.warnings.iter().all(|w| w.contains("filename")),
        "{:?}",
        pbrt.warnings
    );
    let (a, b) = (&pbrt.camera, &toml.camera);
    close(a.eye, b.eye);
    close(
        (a.look_at - a.eye).normalize(),
        (b.look_at - b.eye).normalize(),
    );
    close(a.up.normalize(), b.up.normalize());
    assert!((a.fov_x_degrees - b.fov_x_degrees).abs() < 1e-4);
    assert_eq!((a.width, a.height), (b.width, b.height));
    assert_eq!(pbrt.objects.len(), toml.objects.len());
    for (p, t) in pbrt.objects.iter().zip(&toml.objects) {
        let (pm, tm) = (
            &pbrt.materials[p.material as usize],
            &toml.materials[t.material as usize],
        );
        assert_eq!(pm.bsdf, tm.bsdf, "{} / {}", p.name, t.name);
        assert_eq!(pm.emission, tm.emission);
        assert_eq!(pm.two_sided_emission, tm.two_sided_emission);
        match (&p.shape, &t.shape) {
            (ShapeDesc::Mesh(pm), ShapeDesc::Mesh(tm)) => {
                let mut pp = pm.positions.clone();
                let mut tp = tm.positions.clone();
                let key = |v: &Vec3| (v.x.to_bits(), v.y.to_bits(), v.z.to_bits());
                pp.sort_by_key(key);
                tp.sort_by_key(key);
                assert_eq!(pp, tp, "{}", t.name);
                for i in 0..pm.indices.len() {
                    close(face_normal(pm, i), face_normal(tm, 0));
                }
            }
            (a, b) => assert_eq!(a, b),
        }
    }
    // Renders: 32 x 32 at 8 samples, four seeds each.
    let small = |d: &SceneDesc| {
        let mut d = d.clone();
        d.camera.width = 32;
        d.camera.height = 32;
        d
    };
    let (pbrt, toml) = (small(&pbrt), small(&toml));
    let stats = |d: &SceneDesc| {
        let means: Vec<[f64; 3]> = (0..4u64)
            .map(|seed| {
                let c = render_film(d, 8, seed).mean_color();
                [c.r() as f64, c.g() as f64, c.b() as f64]
            })
            .collect();
        let mut out = [(0.0, 0.0); 3];
        for (c, o) in out.iter_mut().enumerate() {
            let m = means.iter().map(|v| v[c]).sum::<f64>() / 4.0;
            let var = means.iter().map(|v| (v[c] - m).powi(2)).sum::<f64>() / 3.0;
            *o = (m, (var / 4.0).sqrt());
        }
        out
    };
    let (sp, st) = (stats(&pbrt), stats(&toml));
    for c in 0..3 {
        let se = (sp[c].1.powi(2) + st[c].1.powi(2)).sqrt();
        assert!(se > 0.0);
        assert!(
            (sp[c].0 - st[c].0).abs() < 4.5 * se,
            "channel {c}: pbrt {:?} toml {:?}",
            sp[c],
            st[c]
        );
        // A wrong light (its red and blue swapped) would be found.
        assert!((sp[0].0 - st[2].0).abs() > 4.5 * se);
    }
}

/// Clarberg's mapping keeps areas: uniform directions fall uniformly on the square (each
/// of 16 cells within 4.5 standard errors of 1/16), and the poles and axes land where
/// pbrt-v4 puts them.
#[test]
fn the_octahedral_mapping_is_equal_area() {
    use caustic_core::formats::pbrt::octahedral::sphere_to_square;
    use glam::Vec3A;
    let near = |a: glam::Vec2, b: [f32; 2]| (a - glam::Vec2::from(b)).length() < 1e-5;
    assert!(near(sphere_to_square(Vec3A::Z), [0.5, 0.5]));
    assert!(near(sphere_to_square(Vec3A::X), [1.0, 0.5]));
    assert!(near(sphere_to_square(Vec3A::Y), [0.5, 1.0]));
    assert!(near(sphere_to_square(-Vec3A::X), [0.0, 0.5]));
    let c = sphere_to_square(-Vec3A::Z);
    assert!(
        [0.0, 1.0].contains(&c.x) && [0.0, 1.0].contains(&c.y),
        "{c}"
    );
    let n = 64_000u32;
    let mut cells = [0u32; 16];
    for i in 0..n {
        // A Fibonacci lattice: uniform directions.
        let z = 1.0 - (2.0 * i as f32 + 1.0) / n as f32;
        let phi = i as f32 * 2.399_963;
        let r = (1.0 - z * z).sqrt();
        let p = sphere_to_square(Vec3A::new(r * phi.cos(), r * phi.sin(), z));
        assert!((0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y));
        let (cx, cy) = ((p.x * 4.0).min(3.0) as usize, (p.y * 4.0).min(3.0) as usize);
        cells[cy * 4 + cx] += 1;
    }
    let expected = n as f64 / 16.0;
    let se = (n as f64 * (1.0 / 16.0) * (15.0 / 16.0)).sqrt();
    for (i, &c) in cells.iter().enumerate() {
        assert!(
            (c as f64 - expected).abs() < 4.5 * se,
            "cell {i}: {c} of {expected}"
        );
    }
}

/// An infinite light's octahedral image becomes the environment map: bright where the
/// light's +z hemisphere is (the centre of the square), dark below; `Rotate` turns it.
#[test]
fn infinite_light_images_are_resampled() {
    use caustic_core::envmap::EnvironmentMap;
    use glam::{Mat3A, Vec3A};
    let dir = temp_dir("octa");
    let n = 64usize;
    let mut pfm = format!("PF\n{n} {n}\n-1.0\n").into_bytes();
    for y in 0..n {
        for x in 0..n {
            let (u, v) = ((x as f32 + 0.5) / n as f32, (y as f32 + 0.5) / n as f32);
            let bright = (u - 0.5).abs() + (v - 0.5).abs() < 0.5;
            for _ in 0..3 {
                pfm.extend(if bright { 2.0f32 } else { 0.0 }.to_le_bytes());
            }
        }
    }
    write(&dir, "sky.pfm", pfm);
    let env_of = |rotate: &str| {
        let text = format!(
            "{RIGHT_HANDED}AttributeBegin\n{rotate}LightSource \"infinite\" \"string filename\" \"sky.pfm\" \"float scale\" 0.5\nAttributeEnd\nShape \"sphere\"\n"
        );
        let desc = load_pbrt_scene(&write(&dir, "scene.pbrt", text)).unwrap();
        assert!(warned(&desc, "resampled"));
        let e = desc.environment.expect("an environment map");
        EnvironmentMap::new(e.width, e.height, &e.rgb, e.scale, Mat3A::IDENTITY)
    };
    let env = env_of("");
    let l = |env: &EnvironmentMap, d: Vec3A| env.radiance(-d).r();
    // The radiance arriving from +z (seen by a ray travelling along -z... and back).
    let up = env.radiance(Vec3A::new(0.3, 0.2, 0.9).normalize()).r();
    let down = env.radiance(Vec3A::new(0.3, 0.2, -0.9).normalize()).r();
    assert!((up - 1.0).abs() < 1e-3 && down < 1e-3, "{up} {down}");
    // pbrt scenes turn z-up maps to y-up with Rotate -90 1 0 0: the bright half is then +y.
    let turned = env_of("Rotate -90 1 0 0\n");
    assert!(l(&turned, -Vec3A::Y) > 0.99 && l(&turned, Vec3A::Y) < 1e-3);
}
