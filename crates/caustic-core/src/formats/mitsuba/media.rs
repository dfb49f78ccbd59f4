//! Mitsuba 3 participating media (docs, "Participating media"): `homogeneous`, and
//! `heterogeneous` whose `sigma_t` is a `gridvolume` read from a `.vol` file, with the
//! `isotropic` and `hg` phase functions. A medium takes sigma_t = `scale` x `sigma_t` and
//! sigma_s = albedo x sigma_t, as Mitsuba defines them.
//!
//! Where media go: a shape's `interior` medium fills it (its BSDF must let light in:
//! `null` becomes caustic's invisible boundary, a dielectric a glass holding the medium);
//! the sensor's medium is the scene's, around everything. caustic has one outside medium,
//! so an `exterior` medium other than the sensor's is warned about and not used.

use glam::Mat4;

use super::props::{Ctx, Plugin, Value};
use super::transform::apply_point;
use super::xml::Node;
use crate::desc::limits::MAX_SIGMA;
use crate::formats::vol;
use crate::geometry::Bounds;
use crate::medium::{DensityGrid, Grid, Homogeneous, Medium};
use crate::{Color, Result, Vec3};
use std::sync::Arc;

/// Mitsuba's default albedo of both medium types.
const DEFAULT_ALBEDO: f32 = 0.75;

/// The caustic medium of the `<medium>` element `node`.
pub fn map_medium(ctx: &Ctx, node: &Node) -> Result<Medium> {
    let p = Plugin::new(ctx, node)?;
    let scale = p.float_or("scale", 1.0)?;
    if !(0.0..=MAX_SIGMA).contains(&scale) {
        return Err(p.error(format!(
            "`scale` must be from 0 to {MAX_SIGMA:e}, found {scale}"
        )));
    }
    let albedo = constant(ctx, &p, "albedo", Color::splat(DEFAULT_ALBEDO))?;
    if !(albedo.is_non_negative() && albedo.max_element() <= 1.0) {
        return Err(p.error(format!(
            "`albedo` must be in [0, 1] per channel, found {:?}",
            albedo.to_array()
        )));
    }
    let g = phase_g(ctx, &p)?;
    let medium = match p.ty {
        "homogeneous" => {
            let sigma_t = constant(ctx, &p, "sigma_t", Color::ONE)? * scale;
            check_sigma(&p, sigma_t)?;
            Medium::Homogeneous(Homogeneous::new(
                sigma_t * (Color::ONE - albedo),
                sigma_t * albedo,
                g,
            ))
        }
        "heterogeneous" => {
            let density = Arc::new(grid(ctx, &p)?);
            let sigma_t = Color::splat(scale);
            Medium::Grid(Grid {
                sigma_a: sigma_t * (Color::ONE - albedo),
                sigma_s: sigma_t * albedo,
                phase: crate::medium::HenyeyGreenstein { g },
                density,
            })
        }
        other => {
            return Err(p.error(format!(
                "the medium type \"{other}\" is not supported; expected homogeneous or \
                 heterogeneous"
            )));
        }
    };
    let _ = p.bool_or("sample_emitters", true)?;
    p.finish();
    Ok(medium)
}

fn check_sigma(p: &Plugin, sigma_t: Color) -> Result<()> {
    if sigma_t.is_non_negative() && sigma_t.max_element() <= MAX_SIGMA {
        Ok(())
    } else {
        Err(p.error(format!(
            "`sigma_t` must be from 0 to {MAX_SIGMA:e} per channel, found {:?}",
            sigma_t.to_array()
        )))
    }
}

/// A constant volume property: a colour or float, or a `constvolume` holding one.
fn constant(ctx: &Ctx, p: &Plugin, name: &str, default: Color) -> Result<Color> {
    if let Some(volume) = p.volume(name)? {
        let v = Plugin::new(ctx, volume)?;
        if v.ty != "constvolume" {
            return Err(v.error(format!(
                "`{name}` as a \"{}\" volume is not supported here; expected a constant \
                 (rgb, float or constvolume)",
                v.ty
            )));
        }
        let c = match v.color("value")? {
            Some(Value::Const(c)) => c,
            Some(Value::Texture(_)) => return Err(v.error("a textured constvolume value")),
            None => Color::ONE,
        };
        v.finish();
        return Ok(c);
    }
    match p.color(name)? {
        Some(Value::Const(c)) => Ok(c),
        Some(Value::Texture(_)) => Err(p.error(format!("`{name}` cannot be a texture"))),
        None => Ok(default),
    }
}

/// The Henyey-Greenstein asymmetry of the nested `<phase>` (isotropic: 0).
fn phase_g(ctx: &Ctx, p: &Plugin) -> Result<f32> {
    let Some(node) = p.objects("phase")?.first().copied() else {
        return Ok(0.0);
    };
    let phase = Plugin::new(ctx, node)?;
    let g = match phase.ty {
        "isotropic" => 0.0,
        "hg" => phase.float_or("g", 0.8)?,
        other => {
            phase.warn(format!(
                "the phase function \"{other}\" is not supported; isotropic used"
            ));
            0.0
        }
    };
    if !(g > -1.0 && g < 1.0) {
        return Err(phase.error(format!(
            "`g` must be between -1 and 1, exclusive; found {g}"
        )));
    }
    phase.finish();
    Ok(g)
}

/// The density grid of a heterogeneous medium: its `sigma_t` `gridvolume`, whose `to_world`
/// maps the unit cube onto the box (Mitsuba's convention; the file's own box is used only
/// with `use_grid_bbox`).
fn grid(ctx: &Ctx, p: &Plugin) -> Result<DensityGrid> {
    let Some(volume) = p.volume("sigma_t")? else {
        return Err(p.error("a heterogeneous medium needs a `sigma_t` gridvolume"));
    };
    let v = Plugin::new(ctx, volume)?;
    if v.ty != "gridvolume" {
        return Err(v.error(format!(
            "sigma_t as a \"{}\" volume is not supported; expected a gridvolume",
            v.ty
        )));
    }
    let Some(file) = v.string("filename")? else {
        return Err(v.error("a gridvolume needs a `filename` (grids given as data are not read)"));
    };
    let path = v.path(file);
    let bytes = crate::files::read_input_file(&path).map_err(|e| {
        v.error(format!(
            "cannot read the grid \"{file}\" ({}): {e}",
            path.display()
        ))
    })?;
    let data = vol::parse_vol(&bytes, &path).map_err(|e| v.located(e))?;
    let bounds = if v.bool_or("use_grid_bbox", false)? {
        data.bounds
    } else {
        let m = v.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
        let corners = (0..8).map(|i| {
            let c = Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32);
            apply_point(&m, c)
        });
        let b = corners.fold(Bounds::EMPTY, |b, c| b.including(c.into()));
        let axis_aligned = (0..3).all(|col| {
            let c = m.col(col).truncate();
            (c.x != 0.0) as u8 + (c.y != 0.0) as u8 + (c.z != 0.0) as u8 <= 1
        });
        if !axis_aligned {
            v.warn("a rotated grid is placed in the axis-aligned box around it, unrotated");
        }
        b
    };
    if !DensityGrid::can_span(&bounds) {
        return Err(v.error(format!(
            "the grid's box must have a positive size on every axis and corners within {:e}; \
             it is {:?} to {:?}",
            crate::desc::limits::MAX_COORDINATE,
            bounds.min.to_array(),
            bounds.max.to_array()
        )));
    }
    for ignored in ["filter_type", "wrap_mode", "raw"] {
        if v.has(ignored) {
            let _ = v.string(ignored);
            v.warn(format!(
                "`{ignored}` is not read: caustic interpolates trilinearly and clamps at the faces"
            ));
        }
    }
    v.finish();
    Ok(DensityGrid::new(bounds, data.res, data.values))
}
