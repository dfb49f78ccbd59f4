//! Model files as scenes: [`load_model`] reads one into a [`Model`] (geometry, materials,
//! and the model's own cameras and lights); [`load_model_scene`] makes a whole renderable
//! [`SceneDesc`] of it, adding a camera that frames the model and default lighting when the
//! file has none. `docs/import.md` describes the mappings.

use std::path::Path;
use std::time::Instant;

use super::gltf;
use super::model::{Model, ModelFormat, fallback_material};
use super::obj::{self, ObjOptions};
use crate::desc::{
    CameraDesc, DirectionalLightDesc, EnvironmentDesc, IntegratorKind, ObjectDesc, SceneDesc,
    ShapeDesc,
};
use crate::{Color, Diagnostic, Result, Vec3};

/// Reads a model file. OBJ files are read leniently: missing MTL or texture files and
/// unknown materials are warnings, and faces without a material get a grey diffuse one.
pub fn load_model(path: &Path) -> Result<Model> {
    match ModelFormat::from_path(path) {
        Some(ModelFormat::Gltf) => gltf::load_gltf(path),
        Some(ModelFormat::Obj) => load_obj_model(path),
        Some(ModelFormat::Ply) => load_ply_model(path),
        None => Err(Diagnostic::whole_file(
            path,
            "not a model file: expected a .gltf, .glb, .obj or .ply extension",
        )
        .into()),
    }
}

fn load_obj_model(path: &Path) -> Result<Model> {
    let options = ObjOptions {
        materials: true,
        lenient: true,
    };
    let data = obj::load_obj_with(path, &options)?;
    let mut model = Model {
        materials: data.materials,
        warnings: data.warnings,
        ..Default::default()
    };
    let mut fallback = None;
    for m in data.meshes {
        let material = match m.material {
            Some(k) => k as u32,
            None => *fallback.get_or_insert_with(|| {
                model.materials.push(fallback_material());
                (model.materials.len() - 1) as u32
            }),
        };
        model.objects.push(ObjectDesc {
            name: m.name,
            shape: ShapeDesc::Mesh(m.mesh),
            material,
        });
    }
    Ok(model)
}

/// A PLY file as a model: one mesh of grey diffuse ([`fallback_material`]).
fn load_ply_model(path: &Path) -> Result<Model> {
    let data = super::ply::load_ply(path)?;
    let name = path
        .file_stem()
        .map_or_else(|| "ply".to_string(), |s| s.to_string_lossy().into_owned());
    Ok(Model {
        materials: vec![fallback_material()],
        objects: vec![ObjectDesc {
            name,
            shape: ShapeDesc::Mesh(data.mesh),
            material: 0,
        }],
        warnings: data.warnings,
        ..Default::default()
    })
}

/// Radiance of the default environment (background) when a model has no lights.
pub const DEFAULT_BACKGROUND: f32 = 0.25;
/// Irradiance of the default key light when a model has no lights.
pub const DEFAULT_KEY_IRRADIANCE: f32 = 2.5;
/// Direction the default key light travels in: from the upper left front, down.
pub const DEFAULT_KEY_DIRECTION: Vec3 = Vec3::new(0.45, -0.8, -0.4);
/// Horizontal field of view of the framing camera, in degrees.
pub const FRAMING_FOV: f32 = 40.0;
/// Image side of the framing camera, in pixels.
pub const FRAMING_SIZE: u32 = 512;

/// Reads a model file into a whole scene: the model's camera when it has one (otherwise
/// one that frames the model: along -z for a model with lights, from the upper front
/// right for one without), its lights when it has any (point, spot,
/// directional or emissive materials; otherwise a constant environment of radiance
/// [`DEFAULT_BACKGROUND`] and a directional key light), rendered by the path tracer.
/// Returns the scene and the lines to show the user: the model's warnings, then what was
/// added and how long loading took.
pub fn load_model_scene(path: &Path) -> Result<(SceneDesc, Vec<String>)> {
    load_model_scene_in(path, None)
}

/// [`load_model_scene`] lit by `environment` when one is given (`caustic render
/// --envmap`): the map is then the scene's light, and an unlit model gets none of the
/// default lighting.
pub fn load_model_scene_in(
    path: &Path,
    environment: Option<EnvironmentDesc>,
) -> Result<(SceneDesc, Vec<String>)> {
    let start = Instant::now();
    let model = load_model(path)?;
    let mut log = model.warnings;
    if model.objects.is_empty() {
        return Err(Diagnostic::whole_file(path, "the model has no triangles to render").into());
    }
    let mut desc = SceneDesc {
        materials: model.materials,
        objects: model.objects,
        point_lights: model.point_lights,
        spot_lights: model.spot_lights,
        directional_lights: model.directional_lights,
        ..Default::default()
    };
    desc.render.integrator = IntegratorKind::Path;
    desc.render.spp = 64;
    let (min, max) = bounds(&desc.objects);
    let name = path.display();
    let emissive = desc
        .objects
        .iter()
        .any(|o| desc.materials[o.material as usize].is_emissive());
    let punctual = desc.point_lights.len() + desc.spot_lights.len() + desc.directional_lights.len();
    let lit = punctual > 0 || emissive;
    match model.camera {
        Some(c) => {
            log.push(format!("{name}: using the model's camera"));
            desc.camera = c;
        }
        None => {
            // A model with its own lights is a scene (a Cornell box): look in from the
            // front. An unlit one is an object: a three-quarter view from above.
            desc.camera = if lit {
                framing_camera(min, max)
            } else {
                framing_camera_above(min, max)
            };
            log.push(format!(
                "{name}: the model has no camera; framing it from {} (eye {:?}, {} deg)",
                if lit { "+z" } else { "the upper front right" },
                desc.camera.eye.to_array(),
                FRAMING_FOV
            ));
        }
    }
    if environment.is_some() {
        desc.environment = environment;
        log.push(format!("{name}: lit by the environment map given"));
    } else if !lit {
        desc.background = Color::splat(DEFAULT_BACKGROUND);
        desc.directional_lights.push(DirectionalLightDesc {
            direction: DEFAULT_KEY_DIRECTION,
            irradiance: Color::splat(DEFAULT_KEY_IRRADIANCE),
        });
        log.push(format!(
            "{name}: the model has no lights; added a default environment (background radiance \
             {DEFAULT_BACKGROUND}) and a directional key light (irradiance \
             {DEFAULT_KEY_IRRADIANCE}, from the upper left front)"
        ));
    } else {
        log.push(format!(
            "{name}: using the model's lights ({punctual} punctual{})",
            if emissive { ", emissive surfaces" } else { "" }
        ));
    }
    let triangles: usize = desc.objects.iter().map(|o| o.shape.triangle_count()).sum();
    log.push(format!(
        "{name}: loaded {triangles} triangles, {} materials in {:.3} s",
        desc.materials.len(),
        start.elapsed().as_secs_f64()
    ));
    Ok((desc, log))
}

/// Bounds of every vertex and sphere.
fn bounds(objects: &[ObjectDesc]) -> (Vec3, Vec3) {
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for o in objects {
        o.shape.grow_bounds(&mut min, &mut max);
    }
    (min, max)
}

/// Direction from the model to the camera of [`framing_camera_above`].
pub const FRAMING_VIEW_ABOVE: Vec3 = Vec3::new(0.55, 0.5, 1.0);

/// A square camera looking at the centre of the box `min`..`max` from along
/// [`FRAMING_VIEW_ABOVE`], far enough that the box's bounding sphere fits the view.
pub fn framing_camera_above(min: Vec3, max: Vec3) -> CameraDesc {
    let center = 0.5 * (min + max);
    let radius = (0.5 * (max - min)).length().max(1e-6);
    let distance = radius / (FRAMING_FOV.to_radians() * 0.5).sin();
    framing(center + FRAMING_VIEW_ABOVE.normalize() * distance, center)
}

/// A square camera on the +z side of the box `min`..`max`, looking along -z at its centre,
/// just far enough that the box's front face fits the view with a 5 % margin.
pub fn framing_camera(min: Vec3, max: Vec3) -> CameraDesc {
    let center = 0.5 * (min + max);
    let half = (0.5 * (max - min)).max(Vec3::splat(1e-6));
    let tan = (FRAMING_FOV.to_radians() * 0.5).tan();
    let distance = half.x.max(half.y) / tan * 1.05 + half.z;
    framing(center + Vec3::Z * distance, center)
}

/// The framing camera at `eye`, looking at `center`: square, [`FRAMING_FOV`] wide.
fn framing(eye: Vec3, center: Vec3) -> CameraDesc {
    CameraDesc {
        eye,
        look_at: center,
        up: Vec3::Y,
        fov_x_degrees: FRAMING_FOV,
        width: FRAMING_SIZE,
        height: FRAMING_SIZE,
        ..Default::default()
    }
}
