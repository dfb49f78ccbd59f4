//! pbrt-v4 light sources: `point`, `spot` and `distant` as caustic's lights, `infinite` with
//! a constant `L` as the background and with an image as caustic's environment map
//! (resampled from pbrt's octahedral mapping by [`super::octahedral`]), and `AreaLightSource "diffuse"` as the emission of the
//! shapes that follow it. A light's RGB is taken as caustic's radiometric quantity as is:
//! pbrt-v4 divides a light's spectrum by its illuminant's luminance and its film turns the
//! result back into the same RGB, so `"rgb L" [1 1 1]` seen directly is 1 in both.

use glam::Mat4;

use super::params::{ColorValue, Params, Reader};
use crate::desc::{DirectionalLightDesc, PointLightDesc, SceneDesc, SpotLightDesc};
use crate::{Color, Result, Vec3};

/// An `AreaLightSource "diffuse"` in effect.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AreaLight {
    /// Emitted radiance (`L` times `scale`).
    pub radiance: Color,
    /// `twosided`.
    pub two_sided: bool,
}

fn check_color(r: &Reader, params: &Params, name: &str, c: Color) -> Result<Color> {
    if c.is_finite() && c.is_non_negative() {
        Ok(c)
    } else {
        Err(r.error(
            params.loc_of(name),
            format!(
                "`{name}` must be finite and not negative, found {:?}",
                c.to_array()
            ),
        ))
    }
}

/// `name` (an emitted spectrum) times `scale`; a texture is an error (pbrt has none there).
fn emitted(r: &mut Reader, params: &Params, name: &str) -> Result<Color> {
    let c = match params.color(r, name, true)? {
        None => Color::ONE,
        Some(ColorValue::Const(c)) => c,
        Some(ColorValue::Texture(_)) => {
            return Err(r.error(
                params.loc_of(name),
                format!("`{name}` of a light cannot be a texture"),
            ));
        }
    };
    let scale = params.float_or(r, "scale", 1.0)?;
    if params.has("power") {
        r.warn(
            params.loc_of("power"),
            "a light's `power` is not supported; `scale` and the spectrum are used",
        );
        params.ignore("power");
    }
    check_color(r, params, name, c * scale)
}

/// An `AreaLightSource`: `None` (warned) for types other than `diffuse`.
pub fn area_light(r: &mut Reader, ty: &str, params: &Params) -> Result<Option<AreaLight>> {
    if ty != "diffuse" {
        r.warn(
            params.loc,
            format!("the area light \"{ty}\" is not supported; the shapes do not emit"),
        );
        return Ok(None);
    }
    let radiance = emitted(r, params, "L")?;
    let two_sided = params.bool_or(r, "twosided", false)?;
    if params.has("filename") {
        r.warn(
            params.loc_of("filename"),
            "image area lights are not supported; `L` is used",
        );
        params.ignore("filename");
    }
    params.finish(r, "AreaLightSource \"diffuse\"");
    Ok(Some(AreaLight {
        radiance,
        two_sided,
    }))
}

/// A `LightSource` under `to_world` (caustic's world from the light's space), added to
/// `scene`.
pub fn light_source(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    to_world: Mat4,
    dir: &std::path::Path,
    scene: &mut SceneDesc,
) -> Result<()> {
    let point = |r: &Reader, name: &str, default: Vec3| -> Result<Vec3> {
        let p = params.vec3(r, name)?.unwrap_or(default);
        let w = to_world.transform_point3(p);
        if w.is_finite() && w.abs().max_element() <= crate::desc::limits::MAX_COORDINATE {
            Ok(w)
        } else {
            Err(r.error(
                params.loc_of(name),
                format!("`{name}` lies out of range ({w})"),
            ))
        }
    };
    match ty {
        "point" => {
            let intensity = emitted(r, params, "I")?;
            let position = point(r, "from", Vec3::ZERO)?;
            scene.point_lights.push(PointLightDesc {
                position,
                intensity,
            });
        }
        "spot" => {
            let intensity = emitted(r, params, "I")?;
            let from = point(r, "from", Vec3::ZERO)?;
            let to = point(r, "to", Vec3::Z)?;
            let cone = params.float_or(r, "coneangle", 30.0)?;
            let delta = params.float_or(r, "conedelta", 5.0)?;
            if !(cone > 0.0 && cone <= 90.0 && (0.0..=cone).contains(&delta)) {
                return Err(r.error(
                    params.loc,
                    format!("a spot light needs 0 < coneangle <= 90 and 0 <= conedelta <= coneangle, found {cone} and {delta}"),
                ));
            }
            let direction = to - from;
            if direction.length_squared() == 0.0 {
                return Err(r.error(params.loc, "a spot light's `from` and `to` coincide"));
            }
            r.warn(
                params.loc,
                "a spot light's falloff is caustic's (a squared ramp in cos theta), not pbrt's \
                 smoothstep",
            );
            scene.spot_lights.push(SpotLightDesc {
                position: from,
                direction,
                intensity,
                inner_angle: (cone - delta).to_radians().min(cone.to_radians() * 0.9999),
                outer_angle: cone.to_radians(),
            });
        }
        "distant" => {
            let irradiance = emitted(r, params, "L")?;
            let from = point(r, "from", Vec3::ZERO)?;
            let to = point(r, "to", Vec3::Z)?;
            let direction = to - from;
            if direction.length_squared() == 0.0 {
                return Err(r.error(params.loc, "a distant light's `from` and `to` coincide"));
            }
            // pbrt: light arrives from `from`, travelling towards `to`.
            scene.directional_lights.push(DirectionalLightDesc {
                direction,
                irradiance,
            });
        }
        "infinite" => {
            for p in ["portal", "illuminance"] {
                if params.has(p) {
                    r.warn(params.loc_of(p), format!("`{p}` is not supported; ignored"));
                    params.ignore(p);
                }
            }
            if let Some(filename) = params.string(r, "filename")? {
                let loc = params.loc_of("filename");
                let path = dir.join(filename);
                let (w, h, rgb) = crate::image_io::read_image(&path).map_err(|e| {
                    r.error(
                        loc,
                        format!("cannot read the image \"{}\": {e}", path.display()),
                    )
                })?;
                let scale = params.float_or(r, "scale", 1.0)?;
                if w != h {
                    r.warn(
                        loc,
                        format!(
                            "an octahedral map should be square, found {w} x {h}; read as stretched"
                        ),
                    );
                }
                let env = super::octahedral::to_latlong(w, h, &rgb, scale, to_world);
                env.validate().map_err(|e| r.error(loc, e))?;
                if scene.environment.is_some() {
                    r.warn(
                        loc,
                        "caustic has one environment map: this second one is skipped",
                    );
                } else {
                    r.warn(
                        loc,
                        format!(
                            "pbrt's equal-area octahedral map is resampled into caustic's \
                             latitude-longitude map of {} x {} texels",
                            env.width, env.height
                        ),
                    );
                    scene.environment = Some(env);
                }
                params.finish(r, "LightSource \"infinite\"");
                return Ok(());
            }
            scene.background += emitted(r, params, "L")?;
        }
        other => {
            r.warn(
                params.loc,
                format!("the light \"{other}\" is not supported; skipped"),
            );
            for p in &params.list {
                p.used.set(true);
            }
            return Ok(());
        }
    }
    params.finish(r, &format!("LightSource \"{ty}\""));
    Ok(())
}
