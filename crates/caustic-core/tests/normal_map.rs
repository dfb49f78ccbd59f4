//! Normal maps and bump maps (`texture::ShadingMap`, `world::shading_normal`): a flat map
//! is exactly no map; a constant tilted map shades as a tilted plane (Lambert's cosine);
//! at grazing views the bent normal leaves no black pixels, the directional albedo of a
//! white surface is the clipped cosine lobe's (never above 1) and no light leaks through
//! the surface; a bump map of a ramp tilts the normal by the ramp's slope; the TOML keys
//! and their located errors. Textures are built in code (PNGs in a temporary directory).

mod common;

use common::regions::render_image;

use std::path::PathBuf;
use std::sync::Arc;

use caustic_core::Color;
use caustic_core::desc::{
    CameraDesc, DirectionalLightDesc, IntegratorKind, MeshDesc, SceneDesc, ShapeDesc,
};
use caustic_core::film::Film;
use caustic_core::geometry::Ray;
use caustic_core::material::{Bsdf, Material};
use caustic_core::texture::{BumpMap, ImageData, NormalMap, ShadingMap, Texture, Wrap};
use caustic_core::world::{Scene, shading_normal};
use common::{diffuse, object};
use glam::{Vec2, Vec3, Vec3A};

/// A constant `w` x `h` texture of one texel value, read linear.
fn constant_texture(texel: [u8; 3], w: u32, h: u32) -> Arc<Texture> {
    let t = [texel[0], texel[1], texel[2], 255];
    let image = ImageData::from_rgba8("test", w, h, vec![t; (w * h) as usize]).unwrap();
    Arc::new(Texture::new(Arc::new(image), false, [Wrap::Repeat; 2]))
}

fn normal_map(texel: [u8; 3]) -> ShadingMap {
    ShadingMap::Normal(NormalMap {
        texture: constant_texture(texel, 4, 4),
        scale: 1.0,
    })
}

/// The tangent-space normal a texel decodes to, normalised (x, y, z).
fn decoded(texel: [u8; 3]) -> Vec3 {
    Vec3::from(texel.map(|c| c as f32 / 255.0 * 2.0 - 1.0)).normalize()
}

/// A square y = 0 of half-size `b` facing +y, with texture coordinates u = (x + b) / 2b
/// and v = (z + b) / 2b: dp/du along +x, dp/dv along +z (so the bitangent, towards
/// decreasing v, is -z).
fn floor(b: f32) -> ShapeDesc {
    ShapeDesc::Mesh(MeshDesc {
        positions: vec![
            Vec3::new(-b, 0.0, -b),
            Vec3::new(b, 0.0, -b),
            Vec3::new(b, 0.0, b),
            Vec3::new(-b, 0.0, b),
        ],
        uvs: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(0.0, 1.0),
        ],
        indices: vec![[0, 2, 1], [0, 3, 2]],
        ..Default::default()
    })
}

fn camera(eye: Vec3, look_at: Vec3, fov: f32, w: u32, h: u32) -> CameraDesc {
    CameraDesc {
        eye,
        look_at,
        up: if (look_at - eye).normalize().y.abs() > 0.99 {
            Vec3::NEG_Z
        } else {
            Vec3::Y
        },
        fov_x_degrees: fov,
        width: w,
        height: h,
        ..Default::default()
    }
}

/// White diffuse floor under a directional light arriving from `to_light`, seen from above.
fn lit_floor(material: Material, to_light: Vec3) -> SceneDesc {
    SceneDesc {
        camera: camera(Vec3::new(0.0, 5.0, 0.0), Vec3::ZERO, 40.0, 12, 8),
        materials: vec![material],
        objects: vec![object("floor", floor(50.0), 0)],
        directional_lights: vec![DirectionalLightDesc {
            direction: -to_light,
            irradiance: Color::splat(1.0),
        }],
        ..Default::default()
    }
}

fn with_map(mut m: Material, map: ShadingMap) -> Material {
    m.textures.shading = Some(map);
    m
}

fn pixels(film: &Film) -> Vec<[f64; 3]> {
    let mut v = Vec::new();
    for y in 0..film.height() {
        for x in 0..film.width() {
            v.push(film.pixel_f64(x, y));
        }
    }
    v
}

#[test]
fn a_flat_map_renders_exactly_as_no_map() {
    // A Cornell box whose every material carries a flat normal map (texel 128, 128, 255)
    // or a constant bump map, with a smooth-shaded sphere in it: the same bytes as without.
    let mut base = common::ball_over_floor(
        diffuse("ball", [0.8, 0.6, 0.4]),
        ShapeDesc::Mesh(common::uv_sphere(Vec3::new(1.1, 0.5, 0.0), 0.4, 8, 12)),
        24,
    );
    let sphere = ShapeDesc::Sphere {
        center: Vec3::new(0.6, 0.3, 0.5),
        radius: 0.3,
    };
    base.objects.push(object("analytic ball", sphere, 1));
    base.point_lights
        .push(common::point_light([1.5, 2.0, 0.5], [3.0; 3]));
    base.background = Color::splat(0.2);
    for map in [
        normal_map([128, 128, 255]),
        normal_map([127, 127, 255]),
        ShadingMap::Bump(BumpMap {
            texture: constant_texture([90, 90, 90], 4, 4),
            scale: 3.0,
        }),
    ] {
        let mut mapped = base.clone();
        for m in &mut mapped.materials {
            m.textures.shading = Some(map.clone());
        }
        for kind in [IntegratorKind::Path, IntegratorKind::Bdpt] {
            let a = render_image(&base, kind, 2, 3);
            let b = render_image(&mapped, kind, 2, 3);
            assert_eq!(pixels(&a), pixels(&b), "{kind:?} {map:?}");
        }
    }
}

/// The pixels' mean radiance of a lit floor (every pixel the same up to f32 rounding:
/// direct light from a directional light has no noise).
fn lit_floor_radiance(material: Material, to_light: Vec3) -> f64 {
    let desc = lit_floor(material, to_light);
    let film = render_image(&desc, IntegratorKind::Path, 1, 1);
    let v = pixels(&film);
    let mean = v.iter().map(|p| p[1]).sum::<f64>() / v.len() as f64;
    for p in &v {
        assert!(
            (p[1] - mean).abs() < 1e-4 * mean.max(1e-3),
            "{p:?} vs {mean}"
        );
    }
    mean
}

#[test]
fn a_tilted_map_shades_like_a_tilted_plane() {
    // Light from 30 degrees off vertical towards +x; the map tilts the normal about 30
    // degrees towards +x (x = 191), so the light arrives almost along it. The tilt the
    // other way (x = 64) sees the light at about 60 degrees.
    let beta = 30f32.to_radians();
    let to_light = Vec3::new(beta.sin(), beta.cos(), 0.0);
    let flat = lit_floor_radiance(diffuse("white", [1.0; 3]), to_light);
    // Lambert without a map: E cos(beta) / pi.
    let expected_flat = f64::from(beta.cos()) / std::f64::consts::PI;
    assert!(
        (flat - expected_flat).abs() < 1e-4,
        "{flat} vs {expected_flat}"
    );
    for texel in [[191, 128, 238], [64, 128, 238], [128, 191, 238]] {
        let t = decoded(texel);
        // Tangent space to world: x along dp/du (+x), y towards decreasing v (-z), z up.
        let n = Vec3::new(t.x, t.z, -t.y);
        let cos = f64::from(n.dot(to_light).max(0.0));
        let m = with_map(diffuse("white", [1.0; 3]), normal_map(texel));
        let got = lit_floor_radiance(m, to_light);
        let expected = cos / std::f64::consts::PI;
        assert!(
            (got - expected).abs() < 1e-4,
            "texel {texel:?}: {got} vs Lambert {expected} (cos {cos})"
        );
    }
    // And a plane really rotated by the map's tilt shades the same.
    let t = decoded([191, 128, 238]);
    let n = Vec3::new(t.x, t.z, -t.y);
    let rotated = Material::new("white", Bsdf::Diffuse { albedo: Color::ONE });
    let mut desc = lit_floor(rotated, to_light);
    let frame_x = Vec3::Y.cross(n).normalize();
    let frame_z = frame_x.cross(n);
    let corner = |a: f32, b: f32| frame_x * a + frame_z * b;
    desc.objects = vec![object(
        "tilted",
        common::quad(
            [
                corner(-50.0, -50.0).into(),
                corner(50.0, -50.0).into(),
                corner(50.0, 50.0).into(),
                corner(-50.0, 50.0).into(),
            ],
            n.into(),
        ),
        0,
    )];
    let film = render_image(&desc, IntegratorKind::Path, 1, 1);
    let centre = film.pixel_f64(6, 4)[1];
    let mapped = lit_floor_radiance(
        with_map(diffuse("white", [1.0; 3]), normal_map([191, 128, 238])),
        to_light,
    );
    assert!((centre - mapped).abs() < 1e-4, "{centre} vs {mapped}");
}

#[test]
fn a_bump_ramp_tilts_the_normal_by_its_slope() {
    // Heights rising 4/255 per texel along u over 64 texels: dh/du = scale * 4/255 * 64.
    let (w, scale) = (64u32, 0.5f32);
    let texels: Vec<[u8; 4]> = (0..w * 4)
        .map(|i| {
            let v = ((i % w) * 4) as u8;
            [v, v, v, 255]
        })
        .collect();
    let image = ImageData::from_rgba8("ramp", w, 4, texels).unwrap();
    let texture = Arc::new(Texture::new(Arc::new(image), false, [Wrap::Repeat; 2]));
    let bump = ShadingMap::Bump(BumpMap { texture, scale });
    let slope_per_u = scale * 4.0 / 255.0 * w as f32;
    // A surface whose dp/du is 2 x (world units per unit u) and dp/dv is -3 z.
    let (dpdu, dpdv) = (Vec3A::new(2.0, 0.0, 0.0), Vec3A::new(0.0, 0.0, -3.0));
    for u in [0.2f32, 0.5, 0.8] {
        let n =
            shading_normal::perturbed_normal(&bump, Vec2::new(u, 0.5), Vec3A::Y, dpdu, dpdv, None)
                .unwrap();
        // The height field y = (slope_per_u / 2) x has the normal (-slope/2, 1, 0).
        let expected = Vec3A::new(-slope_per_u / 2.0, 1.0, 0.0).normalize();
        assert!((n - expected).length() < 1e-4, "u {u}: {n} vs {expected}");
    }
    // The same tilt as a render: lit from straight above, the floor's radiance falls by
    // the cosine of the slope's angle.
    // The floor spans 100 units per unit u: a height scale 100 times larger gives it the
    // same slope in world units.
    let bump = match bump {
        ShadingMap::Bump(b) => ShadingMap::Bump(BumpMap {
            scale: b.scale * 100.0,
            ..b
        }),
        other => other,
    };
    let world_slope = slope_per_u * 100.0 / 100.0;
    let cos = 1.0 / (1.0 + world_slope.powi(2)).sqrt();
    let m = with_map(diffuse("white", [1.0; 3]), bump);
    let got = lit_floor_radiance(m, Vec3::Y);
    let expected = f64::from(cos) / std::f64::consts::PI;
    assert!((got - expected).abs() < 1e-5, "{got} vs {expected}");
    assert!(cos < 0.9, "the test must see a tilt: cos {cos}");
}

/// A white diffuse floor under a uniform background of radiance 1, with a map tilting its
/// normal by about 70 degrees away from the camera, seen at 80 degrees from the normal
/// through a narrow field of view (so that every pixel sees nearly the same direction).
fn grazing_furnace() -> SceneDesc {
    let eye = Vec3::new(0.0, 80f32.to_radians().cos(), 80f32.to_radians().sin()) * 10.0;
    SceneDesc {
        camera: camera(eye, Vec3::ZERO, 4.0, 16, 12),
        materials: vec![with_map(
            diffuse("white", [1.0; 3]),
            // Tangent y = 0.94: towards decreasing v, -z, away from the camera at +z.
            normal_map([128, 247, 172]),
        )],
        objects: vec![object("floor", floor(50.0), 0)],
        background: Color::ONE,
        ..Default::default()
    }
}

#[test]
fn at_grazing_view_no_pixel_is_black_and_the_albedo_is_the_clipped_lobe() {
    let desc = grazing_furnace();
    let scene = Scene::build(&desc);
    // The shading normal the camera's rays get, and the share of its cosine lobe above
    // the floor, (1 + cos theta) / 2: the white floor's directional albedo once samples
    // below the surface are rejected.
    let cam = caustic_core::camera::Camera::new(&desc.camera);
    let ray = cam.generate_ray(Vec2::new(8.0, 6.0), Vec2::ZERO);
    let hit = scene.intersect(&ray).expect("the floor");
    assert!(hit.mapped);
    let wo = -ray.dir.normalize();
    // Without the bend the view would be below the mapped normal (a black pixel).
    let raw = decoded([128, 247, 172]);
    let raw_n = Vec3A::new(raw.x, raw.z, -raw.y);
    assert!(
        wo.dot(raw_n) < 0.0,
        "the test must need the bend: {}",
        wo.dot(raw_n)
    );
    assert!(wo.dot(hit.ns) > 0.0);
    let expected = 0.5 * (1.0 + f64::from(hit.ns.dot(hit.n)));
    // Pixels of independent renders are independent samples of the estimate.
    let mut values = Vec::new();
    for seed in 0..4 {
        let film = render_image(&desc, IntegratorKind::Path, 16, 100 + seed);
        for p in pixels(&film) {
            assert!(p[0] > 0.0, "a black pixel at grazing view");
            assert!(p[0] <= 1.0 + 1e-6, "albedo above one: {}", p[0]);
            values.push(p[0]);
        }
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let se = (var / n).sqrt();
    // The bend varies a little over the 4-degree field of view: 1e-3 for that.
    assert!(
        (mean - expected).abs() < 5.0 * se + 1e-3,
        "albedo {mean} +- {se} vs the clipped lobe {expected}"
    );
    assert!(mean <= 1.0 && expected < 0.99, "{mean} {expected}");
}

#[test]
fn no_light_leaks_through_a_mapped_surface() {
    // Seen from below, a strongly mapped sheet under a large emitter, in a black world:
    // its BSDF samples and light samples that would pass up through the sheet are
    // rejected, so the underside is black. (Without the rejection a share (1 - cos) / 2
    // of its BSDF samples would reach the emitter.)
    let mut desc = grazing_furnace();
    desc.background = Color::ZERO;
    let mut light = Material::new("light", Bsdf::BLACK);
    light.emission = Color::splat(4.0);
    desc.materials.push(light);
    desc.objects.push(object(
        "emitter",
        common::quad(
            [
                [-60.0, 1.0, -60.0],
                [60.0, 1.0, -60.0],
                [60.0, 1.0, 60.0],
                [-60.0, 1.0, 60.0],
            ],
            [0.0, -1.0, 0.0],
        ),
        1,
    ));
    desc.camera = camera(Vec3::new(0.0, -1.0, 1.7), Vec3::ZERO, 30.0, 12, 8);
    let scene = Scene::build(&desc);
    let cam = caustic_core::camera::Camera::new(&desc.camera);
    let ray: Ray = cam.generate_ray(Vec2::new(6.0, 4.0), Vec2::ZERO);
    let hit = scene.intersect(&ray).expect("the sheet");
    assert!(hit.mapped && hit.n.y < 0.0);
    let leak_share = 0.5 * (1.0 - hit.ns.dot(hit.n));
    assert!(
        leak_share > 0.2,
        "the test must be able to leak: {leak_share}"
    );
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Bdpt,
        IntegratorKind::Photon,
    ] {
        let film = render_image(&desc, kind, 8, 5);
        for p in pixels(&film) {
            assert_eq!(p, [0.0; 3], "{kind:?}: light leaked through the sheet");
        }
    }
}

// ---------------------------------------------------------------- scene files

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("caustic-nmap-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_png(path: &std::path::Path, w: u32, h: u32, texel: [u8; 3]) {
    let rgb: Vec<u8> = (0..w * h).flat_map(|_| texel).collect();
    caustic_core::image_io::write_srgb8_png(path, w, h, &rgb).unwrap();
}

fn scene_with(material: &str) -> String {
    format!(
        "{}\n[materials.floor]\n{material}\n\n[[objects]]\ntype = \"quad\"\nmaterial = \"floor\"\n\
         corners = [[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]]\n",
        common::CAMERA_TOML
    )
}

#[test]
fn scene_files_read_normal_and_bump_maps() {
    let dir = temp_dir("ok");
    write_png(&dir.join("n.png"), 2, 2, [191, 128, 238]);
    write_png(&dir.join("h.png"), 2, 2, [50, 50, 50]);
    let path = dir.join("s.toml");
    let text = scene_with(
        "type = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\nnormal_map = \"n.png\"\nnormal_scale = 0.5",
    );
    let desc = caustic_core::formats::scene_file::parse_scene_str(&text, &path).unwrap();
    match &desc.materials[0].textures.shading {
        Some(ShadingMap::Normal(m)) => {
            assert_eq!(m.scale, 0.5);
            assert!(!m.texture.srgb, "a normal map is read raw");
            assert_eq!(m.texture.texel(1, 1).x, 191.0 / 255.0);
        }
        other => panic!("{other:?}"),
    }
    let text = scene_with(
        "type = \"plastic\"\nkd = [0.4, 0.4, 0.4]\nks = [0.1, 0.1, 0.1]\nexponent = 20\nbump_map = \"h.png\"\nbump_scale = -2",
    );
    let desc = caustic_core::formats::scene_file::parse_scene_str(&text, &path).unwrap();
    match &desc.materials[0].textures.shading {
        Some(ShadingMap::Bump(m)) => assert_eq!(m.scale, -2.0),
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_map_keys_are_located_errors() {
    let dir = temp_dir("bad");
    write_png(&dir.join("n.png"), 2, 2, [128, 128, 255]);
    std::fs::write(dir.join("not-an-image.png"), "hello").unwrap();
    let path = dir.join("s.toml");
    let cases = [
        (
            "normal_map = \"missing.png\"",
            "normal_map: cannot use the image \"missing.png\"",
        ),
        ("normal_map = 3", "normal_map"),
        (
            "normal_map = \"n.png\"\nnormal_scale = \"big\"",
            "normal_scale",
        ),
        (
            "normal_map = \"n.png\"\nnormal_scale = nan",
            "normal_scale: expected a finite",
        ),
        ("normal_scale = 2", "normal_scale scales a `normal_map`"),
        ("bump_scale = 2", "bump_scale scales a `bump_map`"),
        ("normal_map = \"n.png\"\nbump_map = \"n.png\"", "not both"),
        (
            "normal_map = \"n.png\"\nbump_scale = 1",
            "bump_scale scales a `bump_map`",
        ),
        ("normal_map = \"not-an-image.png\"", "not a PNG or JPEG"),
    ];
    for (keys, message) in cases {
        let text = scene_with(&format!(
            "type = \"diffuse\"\nalbedo = [0.5, 0.5, 0.5]\n{keys}"
        ));
        let err = caustic_core::formats::scene_file::parse_scene_str(&text, &path)
            .expect_err(keys)
            .to_string();
        assert!(err.contains(message), "{keys}: {err}");
        // Located: the file, then the line of the offending key.
        let key_line = text
            .lines()
            .position(|l| l.starts_with(keys.lines().last().unwrap().split(' ').next().unwrap()))
            .unwrap()
            + 1;
        assert!(
            err.contains(&format!("s.toml:{key_line}:")),
            "{keys}: not located at line {key_line}: {err}"
        );
    }
    // An emitter has no shading normal: the key is unknown there.
    let text = scene_with("type = \"emitter\"\nemission = [1, 1, 1]\nnormal_map = \"n.png\"");
    let err = caustic_core::formats::scene_file::parse_scene_str(&text, &path)
        .expect_err("emitter")
        .to_string();
    assert!(err.contains("normal_map"), "{err}");
}
