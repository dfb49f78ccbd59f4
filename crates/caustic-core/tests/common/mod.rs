//! Scenes built in code, shared by the integration tests (no files from ../shared).
#![allow(dead_code)]

use caustic_core::Color;
use caustic_core::desc::{
    CameraDesc, IntegratorKind, MeshDesc, ObjectDesc, PointLightDesc, SceneDesc, ShapeDesc,
};
use caustic_core::material::{Bsdf, Material};
use glam::Vec3;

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
            up: Vec3::Y,
            fov_x_degrees: 40.0,
            width,
            height,
            aperture_radius: 0.0,
            focus_distance: None,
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
        }
    }
    for p in &mut d.point_lights {
        p.position *= s;
        // Keep the irradiance the same: I / d^2 is invariant when I scales with s^2.
        p.intensity *= s * s;
    }
    d
}
