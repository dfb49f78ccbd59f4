//! The camera and render settings: `<sensor>` (`perspective`, `thinlens`) with its `<film>`
//! and `<sampler>`, and `<integrator>` (Mitsuba 3 docs, "Sensors", "Films", "Samplers",
//! "Integrators").

use glam::Mat4;

use super::props::{Ctx, Plugin};
use super::transform::{apply_point, apply_vector};
use super::xml::Node;
use crate::desc::limits::{MAX_IMAGE_SIDE, MAX_PIXELS};
use crate::desc::{CameraDesc, IntegratorKind, RenderSettings};
use crate::{Result, Vec3};

/// The horizontal field of view (degrees) of a Mitsuba `fov` measured along `fov_axis`
/// (x, y, diagonal, smaller, larger) of a `width` x `height` film: the view plane's extent
/// along an axis is proportional to that axis's pixel count, so
/// tan(fov_x / 2) = tan(fov / 2) * width / (extent of the axis in pixels).
pub fn horizontal_fov(fov: f32, axis: &str, width: u32, height: u32) -> Option<f32> {
    let (w, h) = (width as f32, height as f32);
    let along = match axis {
        "x" => w,
        "y" => h,
        "diagonal" => (w * w + h * h).sqrt(),
        "smaller" => w.min(h),
        "larger" => w.max(h),
        _ => return None,
    };
    let t = (fov.to_radians() * 0.5).tan() * w / along;
    Some((2.0 * t.atan()).to_degrees())
}

/// Mitsuba 3's field of view from `focal_length` (35 mm equivalent, e.g. "50mm"): along the
/// diagonal of the 36 x 24 mm frame, fov = 2 atan(sqrt(36^2 + 24^2) / (2 f)).
pub fn focal_length_fov(mm: f32) -> f32 {
    let diagonal = (36.0f32 * 36.0 + 24.0 * 24.0).sqrt();
    (2.0 * (diagonal / (2.0 * mm)).atan()).to_degrees()
}

/// Reads `<sensor>` `node` into the camera and the sample count and seed of `render`.
/// Maps the `<sensor>` `node` onto the camera and render settings; returns the medium the
/// sensor sits in, if it names one.
pub fn map_sensor<'a>(
    ctx: &'a Ctx<'a>,
    node: &'a Node,
    camera: &mut CameraDesc,
    render: &mut RenderSettings,
) -> Result<Option<&'a Node>> {
    let p = Plugin::new(ctx, node)?;
    if !matches!(p.ty, "perspective" | "thinlens") {
        p.warn(format!(
            "the sensor type \"{}\" is not supported; read as a perspective camera",
            p.ty
        ));
    }
    // Film first: the field of view depends on its aspect ratio.
    let (width, height) = match p.objects("film")?.first() {
        Some(film) => map_film(ctx, film)?,
        None => (768, 576),
    };
    camera.width = width;
    camera.height = height;
    if let Some(sampler) = p.objects("sampler")?.first() {
        let s = Plugin::new(ctx, sampler)?;
        let count = s.int("sample_count")?.unwrap_or(4);
        if !(1..=u32::MAX as i64).contains(&count) {
            let msg = format!("sample_count must be at least 1, found {count}");
            return Err(s.error(msg));
        }
        render.spp = count as u32;
        let seed = s.int("seed")?.unwrap_or(0);
        render.seed = seed as u64;
        // The sampler's kind (independent, stratified, ...) changes the noise, not the
        // expected image; caustic uses its own.
        s.finish();
    } else {
        render.spp = 4;
    }
    let m = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
    // Mitsuba cameras look along their local +z with +y up (lookat: columns left, up,
    // dir, origin); a mirroring to_world mirrors the image, which caustic cannot.
    if glam::Mat3::from_mat4(m).determinant() < 0.0 {
        p.warn("to_world mirrors the image; caustic renders it unmirrored");
    }
    let eye = apply_point(&m, Vec3::ZERO);
    let dir = apply_vector(&m, Vec3::Z).normalize_or_zero();
    let up = apply_vector(&m, Vec3::Y).normalize_or_zero();
    if dir == Vec3::ZERO || up == Vec3::ZERO || dir.cross(up).length() < 1e-4 {
        return Err(p.error("the sensor's to_world has no view direction or up vector"));
    }
    camera.eye = eye;
    camera.look_at = eye + dir;
    camera.up = up;
    let fov_x = match p.float("fov")? {
        Some(fov) => {
            if !(fov > 0.0 && fov < 180.0) {
                let msg = format!("fov must lie in (0, 180) degrees, found {fov}");
                return Err(p.error(msg));
            }
            let axis = p.string("fov_axis")?.unwrap_or("x");
            horizontal_fov(fov, axis, width, height).ok_or_else(|| {
                let msg =
                    format!("fov_axis must be x, y, diagonal, smaller or larger, found \"{axis}\"");
                p.error(msg)
            })?
        }
        None => {
            let f = p.string("focal_length")?.unwrap_or("50mm");
            let mm = super::props::parse_float(f.trim_end_matches("mm"))
                .filter(|mm| *mm > 0.0)
                .ok_or_else(|| {
                    p.error(format!("focal_length must be like \"50mm\", found \"{f}\""))
                })?;
            horizontal_fov(focal_length_fov(mm), "diagonal", width, height).unwrap_or(45.0)
        }
    };
    if !(fov_x > 0.0 && fov_x < 180.0) {
        return Err(p.error(format!(
            "the horizontal field of view must lie in (0, 180) degrees, found {fov_x}"
        )));
    }
    camera.fov_x_degrees = fov_x;
    if p.ty == "thinlens" {
        // Mitsuba 3 `thinlens`: aperture_radius 0.03 and focus_distance 0 by default.
        let aperture = p.float_or("aperture_radius", 0.03)?;
        let focus = p.float_or("focus_distance", 0.0)?;
        if aperture.is_nan() || aperture < 0.0 || focus.is_nan() || focus <= 0.0 {
            let msg = format!(
                "thinlens needs aperture_radius >= 0 and focus_distance > 0, found {aperture} \
                 and {focus}"
            );
            return Err(p.error(msg));
        }
        camera.aperture_radius = aperture;
        camera.focus_distance = Some(focus);
    }
    // Clip planes: caustic starts rays at the eye and never ends them.
    for name in ["near_clip", "far_clip"] {
        if let Some(v) = p.float(name)? {
            let default = if name == "near_clip" { 0.01 } else { 10000.0 };
            if v != default {
                p.warn(format!(
                    "{name} {v} is not supported: caustic does not clip"
                ));
            }
        }
    }
    let medium = p.objects("medium")?.first().copied();
    p.finish();
    Ok(medium)
}

/// The film's size. Its reconstruction filter: caustic's is a one-pixel box; any other
/// (Mitsuba's default is a Gaussian) is warned about.
fn map_film(ctx: &Ctx, node: &Node) -> Result<(u32, u32)> {
    let p = Plugin::new(ctx, node)?;
    let side = |name: &str, default: i64| -> Result<u32> {
        let v = p.int(name)?.unwrap_or(default);
        if !(1..=MAX_IMAGE_SIDE as i64).contains(&v) {
            return Err(p.error(format!(
                "film {name} must be between 1 and {MAX_IMAGE_SIDE}, found {v}"
            )));
        }
        Ok(v as u32)
    };
    let (w, h) = (side("width", 768)?, side("height", 576)?);
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(p.error(format!(
            "the film of {w} x {h} pixels is too large (at most {MAX_PIXELS} pixels)"
        )));
    }
    // Output encoding: caustic's command line chooses it.
    for name in ["pixel_format", "component_format", "file_format"] {
        let _ = p.string(name)?;
    }
    let _ = p.bool_or("banner", false)?;
    let _ = p.bool_or("high_quality_edges", false)?;
    match p.objects("rfilter")?.first() {
        Some(f) if f.attr("type") == Some("box") => {}
        Some(f) => p.warn(format!(
            "the reconstruction filter \"{}\" is not supported; caustic's one-pixel box filter \
             is used",
            f.attr("type").unwrap_or("")
        )),
        None => p.warn(
            "no rfilter: Mitsuba's default is a Gaussian (stddev 0.5 pixels); caustic's \
             one-pixel box filter is used",
        ),
    }
    p.finish();
    Ok((w, h))
}

/// Reads `<integrator>` `node` into `render`. Mitsuba's `max_depth` counts path segments
/// (1: emitters seen directly, 2: direct light; -1: unbounded), caustic's `max_depth`
/// bounces after the first hit (0: emitters seen directly), so Mitsuba M is caustic M - 1.
/// Both start Russian roulette once the path has `rr_depth` (caustic: `rr_start`)
/// bounces: Mitsuba 3's path.cpp tests `depth >= rr_depth` after counting the bounce, as
/// caustic does.
pub fn map_integrator(ctx: &Ctx, node: &Node, render: &mut RenderSettings) -> Result<()> {
    let p = Plugin::new(ctx, node)?;
    render.integrator = IntegratorKind::Path;
    let mut ty = p.ty;
    if matches!(ty, "aov" | "moment") {
        p.warn("only the nested integrator of an aov/moment integrator is read");
    }
    let nested = p.objects("integrator")?;
    let inner;
    let q = match nested.first() {
        Some(n) if matches!(p.ty, "aov" | "moment" | "stokes") => {
            inner = Plugin::new(ctx, n)?;
            ty = inner.ty;
            &inner
        }
        _ => &p,
    };
    match ty {
        "path" | "volpath" | "volpathmis" | "prb" | "direct" => {}
        other => q.warn(format!(
            "the integrator \"{other}\" has no caustic counterpart; caustic's path tracer is \
             used"
        )),
    }
    let max_depth = q.int("max_depth")?.unwrap_or(-1);
    let rr_depth = q.int("rr_depth")?.unwrap_or(5);
    if ty == "direct" {
        q.warn(
            "mapped to caustic's path tracer with one bounce (its sampling of emitters and \
             BSDFs differs, the expected image does not)",
        );
        render.path.max_depth = Some(1);
        for name in ["emitter_samples", "bsdf_samples", "shading_samples"] {
            let _ = q.int(name)?;
        }
    } else {
        render.path.max_depth = match max_depth {
            -1 => None,
            0 => {
                q.warn(
                    "max_depth 0 renders black in Mitsuba; caustic's smallest depth (emitters \
                     seen directly) is used",
                );
                Some(0)
            }
            d if d >= 1 && d - 1 <= u32::MAX as i64 => Some((d - 1) as u32),
            d => {
                return Err(q.error(format!(
                    "max_depth must be -1 (unbounded) or at least 0, found {d}"
                )));
            }
        };
    }
    if !(0..=u32::MAX as i64).contains(&rr_depth) {
        return Err(q.error(format!("rr_depth must be >= 0, found {rr_depth}")));
    }
    render.path.rr_start = rr_depth as u32;
    if q.bool_or("hide_emitters", false)? {
        q.warn("hide_emitters is not supported: emitters seen directly are rendered");
    }
    q.finish();
    if !std::ptr::eq(q, &p) {
        p.finish();
    }
    Ok(())
}
