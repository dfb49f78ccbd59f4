//! Scenes built in code, shared by the integration tests (no files from ../shared).
#![allow(dead_code)]

pub mod corpus;
pub mod regions;

use caustic_core::Color;
use caustic_core::camera::Camera;
use caustic_core::desc::{
    CameraDesc, IntegratorKind, MeshDesc, ObjectDesc, PointLightDesc, SceneDesc, ShapeDesc,
};
use caustic_core::material::{Bsdf, Material};
use glam::{DVec3, Vec2, Vec3};

/// A Lambertian material.
pub fn diffuse(name: &str, albedo: [f32; 3]) -> Material {
    Material::new(
        name,
        Bsdf::Diffuse {
            albedo: Color::from(albedo),
        },
    )
}

/// An object with material index `material`.
pub fn object(name: &str, shape: ShapeDesc, material: u32) -> ObjectDesc {
    ObjectDesc {
        name: name.into(),
        shape,
        material,
    }
}

/// The quad with `corners`, wound so that its normal points along `facing`.
pub fn quad(corners: [[f32; 3]; 4], facing: [f32; 3]) -> ShapeDesc {
    let mut c = corners.map(Vec3::from);
    let n = (c[1] - c[0]).cross(c[2] - c[0]);
    if n.dot(Vec3::from(facing)) < 0.0 {
        c.reverse();
    }
    ShapeDesc::Mesh(MeshDesc::quad(c))
}

/// `../shared/scenes/cornell.md`, built in code: `spheres` picks cornell-spheres (mirror and
/// glass) over cornell-diffuse (both white).
pub fn cornell(spheres: bool, width: u32, height: u32) -> SceneDesc {
    let mut light = Material::new("light", Bsdf::BLACK);
    light.emission = Color::new(17.0, 12.0, 4.0);
    let materials = vec![
        diffuse("white", [0.725, 0.725, 0.725]),
        diffuse("red", [0.63, 0.065, 0.05]),
        diffuse("green", [0.14, 0.45, 0.091]),
        light,
        Material::new(
            "mirror",
            Bsdf::Reflective {
                tint: Color::ONE,
                exponent: None,
            },
        ),
        Material::new(
            "glass",
            Bsdf::Transmissive {
                ior: 1.5,
                exponent: None,
                absorption: Color::ZERO,
            },
        ),
    ];
    let (a, b) = if spheres { (4, 5) } else { (0, 0) };
    let objects = vec![
        object(
            "floor",
            quad(
                [[-1., 0., -1.], [1., 0., -1.], [1., 0., 1.], [-1., 0., 1.]],
                [0., 1., 0.],
            ),
            0,
        ),
        object(
            "ceiling",
            quad(
                [[-1., 2., -1.], [1., 2., -1.], [1., 2., 1.], [-1., 2., 1.]],
                [0., -1., 0.],
            ),
            0,
        ),
        object(
            "back",
            quad(
                [[-1., 0., -1.], [1., 0., -1.], [1., 2., -1.], [-1., 2., -1.]],
                [0., 0., 1.],
            ),
            0,
        ),
        object(
            "left",
            quad(
                [[-1., 0., -1.], [-1., 0., 1.], [-1., 2., 1.], [-1., 2., -1.]],
                [1., 0., 0.],
            ),
            1,
        ),
        object(
            "right",
            quad(
                [[1., 0., -1.], [1., 0., 1.], [1., 2., 1.], [1., 2., -1.]],
                [-1., 0., 0.],
            ),
            2,
        ),
        object(
            "light",
            quad(
                [
                    [-0.25, 1.99, -0.25],
                    [0.25, 1.99, -0.25],
                    [0.25, 1.99, 0.25],
                    [-0.25, 1.99, 0.25],
                ],
                [0., -1., 0.],
            ),
            3,
        ),
        object(
            "A",
            ShapeDesc::Sphere {
                center: Vec3::new(-0.45, 0.4, -0.3),
                radius: 0.4,
            },
            a,
        ),
        object(
            "B",
            ShapeDesc::Sphere {
                center: Vec3::new(0.45, 0.4, 0.25),
                radius: 0.4,
            },
            b,
        ),
    ];
    let mut desc = SceneDesc {
        camera: CameraDesc {
            eye: Vec3::new(0.0, 1.0, 3.4),
            look_at: Vec3::new(0.0, 1.0, 0.0),
            fov_x_degrees: 40.0,
            width,
            height,
            ..Default::default() // up +y, a pinhole
        },
        materials,
        objects,
        ..Default::default()
    };
    desc.render.integrator = IntegratorKind::Whitted;
    desc
}

/// A point light.
pub fn point_light(position: [f32; 3], intensity: [f32; 3]) -> PointLightDesc {
    PointLightDesc {
        position: position.into(),
        intensity: intensity.into(),
    }
}

/// Scales every length of a scene by `s` (positions, radii, camera); radiance unchanged.
pub fn scaled(desc: &SceneDesc, s: f32) -> SceneDesc {
    let mut d = desc.clone();
    d.camera.eye *= s;
    d.camera.look_at *= s;
    d.camera.focus_distance = d.camera.focus_distance.map(|f| f * s);
    d.camera.aperture_radius *= s;
    for o in &mut d.objects {
        match &mut o.shape {
            ShapeDesc::Sphere { center, radius } => {
                *center *= s;
                *radius *= s;
            }
            ShapeDesc::Mesh(m) => m.positions.iter_mut().for_each(|p| *p *= s),
            ShapeDesc::Instance(i) => {
                i.to_world = glam::Affine3A::from_scale(Vec3::splat(s)) * i.to_world;
            }
        }
    }
    for p in &mut d.point_lights {
        p.position *= s;
        // Keep the irradiance the same: I / d^2 is invariant when I scales with s^2.
        p.intensity *= s * s;
    }
    d
}

/// The 8-point Gauss-Legendre rule on [-1, 1] as `(node, weight)` pairs.
pub const GAUSS_LEGENDRE_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// The camera rays through the centres of an `m` x `m` grid of sub-pixels of pixel
/// `(x, y)` (pinhole), as double-precision origin and unit direction, row by row.
pub fn sub_pixel_rays(camera: &Camera, x: u32, y: u32, m: u32) -> Vec<(DVec3, DVec3)> {
    let mut rays = Vec::with_capacity((m * m) as usize);
    for j in 0..m {
        for i in 0..m {
            let film = Vec2::new(
                x as f32 + (i as f32 + 0.5) / m as f32,
                y as f32 + (j as f32 + 0.5) / m as f32,
            );
            let ray = camera.generate_ray(film, Vec2::ZERO);
            rays.push((ray.origin.as_dvec3(), ray.dir.as_dvec3().normalize()));
        }
    }
    rays
}

/// A diffuse plane y = 0 of `albedo`, 100 units across, under `lights`, seen from above
/// at 48 x 32 pixels.
pub fn lit_plane(albedo: [f32; 3], lights: Vec<PointLightDesc>) -> SceneDesc {
    let big = 50.0;
    SceneDesc {
        camera: CameraDesc {
            eye: Vec3::new(0.3, 4.0, 0.2),
            look_at: Vec3::ZERO,
            up: Vec3::NEG_Z,
            fov_x_degrees: 70.0,
            width: 48,
            height: 32,
            ..Default::default()
        },
        materials: vec![diffuse("white", albedo)],
        objects: vec![object(
            "plane",
            ShapeDesc::Mesh(MeshDesc::quad([
                Vec3::new(-big, 0.0, -big),
                Vec3::new(-big, 0.0, big),
                Vec3::new(big, 0.0, big),
                Vec3::new(big, 0.0, -big),
            ])),
            0,
        )],
        point_lights: lights,
        ..Default::default()
    }
}

/// A `[camera]` table of a scene file: 16 x 16 pixels looking down -z at y = 1.
pub const CAMERA_TOML: &str = "\
[camera]
eye = [0, 1, 3]
look_at = [0, 1, 0]
fov = 40
width = 16
height = 16
";

/// A UV sphere of `rings` x `segments` facets about `center`, with per-vertex normals (the
/// sphere's own), so that it is smooth-shaded: the shading normal differs from the facet's
/// by up to about half a facet's angle.
pub fn uv_sphere(center: Vec3, radius: f32, rings: u32, segments: u32) -> MeshDesc {
    use std::f32::consts::{PI, TAU};
    let mut positions = vec![center + Vec3::Y * radius];
    let mut normals = vec![Vec3::Y];
    for i in 1..rings {
        let theta = PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = TAU * j as f32 / segments as f32;
            let n = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            positions.push(center + n * radius);
            normals.push(n);
        }
    }
    positions.push(center - Vec3::Y * radius);
    normals.push(Vec3::NEG_Y);
    let bottom = positions.len() as u32 - 1;
    let ring = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
    let mut indices = Vec::new();
    for j in 0..segments {
        indices.push([0, ring(1, j + 1), ring(1, j)]);
        indices.push([bottom, ring(rings - 1, j), ring(rings - 1, j + 1)]);
        for i in 1..rings - 1 {
            let (a, b) = (ring(i, j), ring(i, j + 1));
            let (c, d) = (ring(i + 1, j), ring(i + 1, j + 1));
            indices.push([a, b, d]);
            indices.push([a, d, c]);
        }
    }
    // Wound outwards, so that the outside is the front face (glass is entered there).
    for t in &mut indices {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        if (b - a).cross(c - a).dot(a + b + c - 3.0 * center) < 0.0 {
            t.swap(1, 2);
        }
    }
    MeshDesc {
        positions,
        normals,
        indices,
        ..Default::default()
    }
}

/// A ball of `ball` material (`shape`, about (0, 1, 0), radius 0.5) over a diffuse floor
/// y = 0 of albedo 1/2, lit from the upper left (from (-4, 5, 0): the ball's shadow and
/// anything focused through it fall on the floor about (1, 0, 0)), with no other surface and
/// a black background. The camera looks straight down from (1.1, 3, 0) at the floor
/// x 0.3 .. 1.9, z -0.8 .. 0.8 beside the ball, `size` x `size` pixels: the film is
/// parallel to the floor, so pixels are equal rectangles of it and the ball is not in view.
pub fn ball_over_floor(ball: Material, shape: ShapeDesc, size: u32) -> SceneDesc {
    let big = 20.0;
    SceneDesc {
        camera: CameraDesc {
            eye: Vec3::new(1.1, 3.0, 0.0),
            look_at: Vec3::new(1.1, 0.0, 0.0),
            up: Vec3::NEG_Z,
            fov_x_degrees: 2.0 * (0.8f32 / 3.0).atan().to_degrees(),
            width: size,
            height: size,
            ..Default::default()
        },
        materials: vec![diffuse("floor", [0.5; 3]), ball],
        objects: vec![
            object(
                "floor",
                ShapeDesc::Mesh(MeshDesc::quad([
                    Vec3::new(-big, 0.0, -big),
                    Vec3::new(-big, 0.0, big),
                    Vec3::new(big, 0.0, big),
                    Vec3::new(big, 0.0, -big),
                ])),
                0,
            ),
            object("ball", shape, 1),
        ],
        ..Default::default()
    }
}
