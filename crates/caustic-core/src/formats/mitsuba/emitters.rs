//! Mitsuba 3 emitters that stand alone (Mitsuba 3 docs, "Emitters"): `point`, `spot`,
//! `directional`, `constant` and `envmap` (caustic's environment map, whose mapping is
//! Mitsuba's; a second `envmap` becomes a constant background of its mean radiance,
//! warned). Area emitters sit in shapes (see the parent module).

use glam::Mat4;

use super::props::{Ctx, Plugin, Value};
use super::textures;
use super::transform::{apply_point, apply_vector};
use super::xml::Node;
use crate::desc::{
    DirectionalLightDesc, EnvironmentDesc, PointLightDesc, SceneDesc, SpotLightDesc,
};
use crate::image_io::read_image;
use crate::{Color, Result, Vec3};

/// Adds the stand-alone `<emitter>` `node` to `scene`.
pub fn map_emitter(ctx: &Ctx, node: &Node, scene: &mut SceneDesc) -> Result<()> {
    let p = Plugin::new(ctx, node)?;
    let m = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
    match p.ty {
        "point" => {
            let intensity = spectrum(ctx, &p, "intensity", Color::ONE)?;
            let position = match p.vec3("position")? {
                Some(v) => v,
                None => apply_point(&m, Vec3::ZERO),
            };
            scene.point_lights.push(PointLightDesc {
                position,
                intensity,
            });
        }
        "spot" => {
            // Mitsuba 3 `spot`: cutoff_angle 20 degrees, beam_width 3/4 of it, pointing
            // along the local +z of to_world; its falloff is linear in the angle between
            // them, caustic's the square of a linear ramp in cos(theta) (glTF's).
            let intensity = spectrum(ctx, &p, "intensity", Color::ONE)?;
            let cutoff = p.float_or("cutoff_angle", 20.0)?;
            let beam = p.float_or("beam_width", cutoff * 0.75)?;
            let outer = cutoff.clamp(0.01, 90.0).to_radians();
            let inner = beam.clamp(0.0, cutoff).to_radians().min(outer);
            if inner < outer {
                p.warn(
                    "the falloff between beam_width and cutoff_angle follows caustic's curve \
                     (glTF's: a squared ramp in cos(theta)), not Mitsuba's (linear in the angle)",
                );
            }
            if cutoff > 90.0 {
                p.warn(format!("cutoff_angle {cutoff} clamped to 90 degrees"));
            }
            scene.spot_lights.push(SpotLightDesc {
                position: apply_point(&m, Vec3::ZERO),
                direction: nonzero(&p, apply_vector(&m, Vec3::Z))?,
                intensity,
                inner_angle: inner,
                outer_angle: outer,
            });
        }
        "directional" => {
            let irradiance = spectrum(ctx, &p, "irradiance", Color::ONE)?;
            let direction = match p.vec3("direction")? {
                Some(d) => d,
                None => apply_vector(&m, Vec3::Z),
            };
            scene.directional_lights.push(DirectionalLightDesc {
                direction: nonzero(&p, direction)?,
                irradiance,
            });
        }
        "constant" => {
            scene.background += spectrum(ctx, &p, "radiance", Color::ONE)?;
        }
        "envmap" => {
            let scale = p.float_or("scale", 1.0)?;
            let _ = p.string("filter_type")?;
            let _ = p.bool_or("mis_compensation", false)?;
            if !scale.is_finite() || scale < 0.0 {
                return Err(p.error(format!("`scale` must not be negative, found {scale}")));
            }
            let Some(name) = p.string("filename")? else {
                return Err(p.error("<emitter type=\"envmap\"> needs a `filename`"));
            };
            let path = p.path(name);
            let (width, height, rgb) = read_image(&path).map_err(|e| p.located(e))?;
            if scene.environment.is_some() {
                let mean = equirect_mean(width, height, &rgb) * scale;
                p.warn(format!(
                    "caustic has one environment map: this second one is a constant background \
                     of its mean radiance {:?} (weighted by solid angle)",
                    mean.to_array()
                ));
                scene.background += mean;
            } else {
                let env = EnvironmentDesc {
                    width,
                    height,
                    // Texels below zero (a PFM or EXR may hold them) count as black.
                    rgb: std::sync::Arc::new(rgb.into_iter().map(|v| v.max(0.0)).collect()),
                    scale,
                    to_world: rotation_of(&p, &m),
                };
                env.validate()
                    .map_err(|why| p.error(format!("{}: {why}", path.display())))?;
                scene.environment = Some(env);
            }
        }
        "area" => {
            p.warn("an area emitter must be nested in a shape; ignored");
            return Ok(());
        }
        other => {
            p.warn(format!(
                "the emitter type \"{other}\" is not supported; skipped"
            ));
            return Ok(());
        }
    }
    p.finish();
    Ok(())
}

/// A radiometric colour property: a constant, or a texture's mean (warned). Negative
/// values are an error.
pub fn spectrum(ctx: &Ctx, p: &Plugin, name: &str, default: Color) -> Result<Color> {
    let c = match p.color(name)? {
        None => default,
        Some(Value::Const(c)) => c,
        Some(Value::Texture(t)) => {
            let c = textures::mean(ctx, t)?;
            p.warn(format!(
                "a textured `{name}` is replaced by its mean {:?}",
                c.to_array()
            ));
            c
        }
    };
    if !c.is_non_negative() {
        return Err(p.error(format!(
            "`{name}` must not be negative, found {:?}",
            c.to_array()
        )));
    }
    Ok(c)
}

/// The rotation part of an envmap's `to_world` (row-major): its linear part with the
/// columns made orthonormal (Gram-Schmidt), warned when that changed it (Mitsuba would
/// look the map up along unnormalised directions; caustic rotates only).
fn rotation_of(p: &Plugin, m: &Mat4) -> [[f32; 3]; 3] {
    let linear = glam::Mat3::from_mat4(*m);
    let x = linear.x_axis.normalize_or(Vec3::X);
    let y = (linear.y_axis - x * x.dot(linear.y_axis)).normalize_or(Vec3::Y);
    let rotation = glam::Mat3::from_cols(x, y, x.cross(y));
    if !rotation.abs_diff_eq(linear, 1e-3) {
        p.warn("the envmap's to_world is not a rotation: only its rotation is used");
    }
    // The columns of the transpose are the rotation's rows.
    rotation.transpose().to_cols_array_2d()
}

fn nonzero(p: &Plugin, d: Vec3) -> Result<Vec3> {
    if d.length_squared() > 0.0 && d.is_finite() {
        Ok(d)
    } else {
        Err(p.error("the light's direction is zero or not finite"))
    }
}

/// The solid-angle mean of a latitude-longitude map (rows weighted by sin(theta)).
pub fn equirect_mean(width: u32, height: u32, rgb: &[f32]) -> Color {
    let (w, h) = (width as usize, height as usize);
    let mut sum = [0.0f64; 3];
    let mut weight = 0.0f64;
    for y in 0..h {
        let theta = std::f64::consts::PI * (y as f64 + 0.5) / h as f64;
        let s = theta.sin();
        for x in 0..w {
            let i = 3 * (y * w + x);
            if let Some(px) = rgb.get(i..i + 3) {
                for c in 0..3 {
                    sum[c] += s * px[c] as f64;
                }
                weight += s;
            }
        }
    }
    if weight <= 0.0 {
        return Color::ZERO;
    }
    Color::new(
        (sum[0] / weight) as f32,
        (sum[1] / weight) as f32,
        (sum[2] / weight) as f32,
    )
}
