//! pbrt-v4's rendering options: `Camera`, `Film`, `Sampler` and `Integrator`.
//!
//! pbrt's camera space is left-handed: `LookAt` builds a frame whose x axis (the image's
//! right) is `up x dir` (pbrt-v4 `LookAt`), where caustic's camera puts `dir x up` on the
//! right. Where the two differ (a plain `LookAt`), the importer mirrors the whole scene
//! across the plane of the view and up directions, which leaves the camera where it is
//! and gives pbrt's image, not its mirror image; scenes exported from right-handed tools
//! (`Scale -1 1 1` before `LookAt`) need no mirror.

use glam::{Mat4, Vec3A};

use super::params::{Params, Reader};
use crate::desc::limits::{MAX_IMAGE_SIDE, MAX_PIXELS};
use crate::desc::{CameraDesc, IntegratorKind, RenderSettings};
use crate::{Result, Vec3};

/// The camera in caustic's terms and the transform that takes pbrt's world to caustic's.
pub struct CameraSetup {
    /// The camera.
    pub camera: CameraDesc,
    /// caustic's world from pbrt's world: the identity, or the mirror that keeps the image
    /// the right way round.
    pub world: Mat4,
}

/// The horizontal field of view for pbrt's `fov`, which spans the shorter image axis
/// (pbrt-v4 `PerspectiveCamera`: the screen window is [-1, 1] along the shorter side).
pub fn horizontal_fov(fov_degrees: f32, width: u32, height: u32) -> f32 {
    let shorter = width.min(height) as f32;
    let t = (fov_degrees.to_radians() / 2.0).tan() * width as f32 / shorter;
    2.0 * t.atan().to_degrees()
}

/// The camera of a `Camera` directive whose transformation matrix was `camera_from_world`,
/// for an image of `width` x `height`.
pub fn camera(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    camera_from_world: Mat4,
    width: u32,
    height: u32,
) -> Result<CameraSetup> {
    if ty != "perspective" {
        r.warn(
            params.loc,
            format!("the camera \"{ty}\" is not supported; read as perspective"),
        );
    }
    let fov = params.float_or(r, "fov", 90.0)?;
    if !(fov > 0.0 && fov < 180.0) {
        return Err(r.error(
            params.loc_of("fov"),
            format!("fov must lie in (0, 180) degrees, found {fov}"),
        ));
    }
    let lens = params.float_or(r, "lensradius", 0.0)?;
    let focal = params.float_or(r, "focaldistance", 1e6)?;
    if !((0.0..1e15).contains(&lens) && focal > 0.0 && focal < 1e30) {
        return Err(r.error(
            params.loc,
            format!("lensradius must be >= 0 and focaldistance > 0, found {lens} and {focal}"),
        ));
    }
    for p in [
        "frameaspectratio",
        "screenwindow",
        "shutteropen",
        "shutterclose",
    ] {
        if params.has(p) {
            r.warn(params.loc_of(p), format!("`{p}` is not supported; ignored"));
            params.ignore(p);
        }
    }
    params.finish(r, &format!("Camera \"{ty}\""));
    let det = camera_from_world.determinant();
    if !(det.is_finite() && det.abs() > 1e-12) {
        return Err(r.error(params.loc, "the camera's transformation is singular"));
    }
    let c = camera_from_world.inverse();
    let eye = c.transform_point3(Vec3::ZERO);
    let (ex, ey, ez) = (
        c.transform_vector3(Vec3::X),
        c.transform_vector3(Vec3::Y),
        c.transform_vector3(Vec3::Z),
    );
    let (lx, ly, lz) = (ex.length(), ey.length(), ez.length());
    let similar = (lx - lz).abs() <= 1e-4 * lz
        && (ly - lz).abs() <= 1e-4 * lz
        && ex.dot(ey).abs() + ey.dot(ez).abs() + ex.dot(ez).abs() <= 1e-4 * lz * lz;
    if !similar {
        r.warn(
            params.loc,
            "the camera's transformation stretches or shears; only its rotation is used",
        );
    }
    let dir = ez.normalize();
    let up = (ey - dir * ey.dot(dir)).normalize();
    if !(eye.is_finite() && dir.is_finite() && up.is_finite()) {
        return Err(r.error(params.loc, "the camera's transformation is degenerate"));
    }
    // caustic's image right is dir x up; pbrt's is the camera's x axis.
    let caustic_right = dir.cross(up);
    let world = if ex.dot(caustic_right) < 0.0 {
        // The reflection across the plane through the eye spanned by dir and up.
        let n = Vec3A::from(caustic_right);
        let reflect =
            glam::Mat3A::IDENTITY - 2.0 * glam::Mat3A::from_cols(n * n.x, n * n.y, n * n.z);
        let e = Vec3A::from(eye);
        Mat4::from_translation(eye)
            * Mat4::from_mat3a(reflect)
            * Mat4::from_translation(-Vec3::from(e))
    } else {
        Mat4::IDENTITY
    };
    Ok(CameraSetup {
        camera: CameraDesc {
            eye,
            look_at: eye + dir,
            up,
            fov_x_degrees: horizontal_fov(fov, width, height),
            width,
            height,
            aperture_radius: lens,
            focus_distance: (lens > 0.0).then_some(focal),
        },
        world,
    })
}

/// A `Film`: the image size (pbrt's default 1280 x 720).
pub fn film(r: &mut Reader, ty: &str, params: &Params) -> Result<(u32, u32)> {
    if !matches!(ty, "rgb" | "gbuffer" | "spectral") {
        r.warn(
            params.loc,
            format!("the film \"{ty}\" is not known; read as rgb"),
        );
    }
    let mut size = [1280u32, 720u32];
    for (i, name) in ["xresolution", "yresolution"].into_iter().enumerate() {
        if let Some(v) = params.int(r, name)? {
            if !(1..=MAX_IMAGE_SIDE as i64).contains(&v) {
                return Err(r.error(
                    params.loc_of(name),
                    format!("{name} must be between 1 and {MAX_IMAGE_SIDE}, found {v}"),
                ));
            }
            size[i] = v as u32;
        }
    }
    if size[0] as u64 * size[1] as u64 > MAX_PIXELS {
        return Err(r.error(
            params.loc,
            format!(
                "the film of {} x {} pixels is too large (at most {MAX_PIXELS} pixels)",
                size[0], size[1]
            ),
        ));
    }
    if let Some(name) = params.string(r, "filename")? {
        r.warn(
            params.loc_of("filename"),
            format!(
                "the film's filename \"{name}\" is not used: the command line's -o names the output"
            ),
        );
    }
    for p in ["cropwindow", "pixelbounds"] {
        if params.has(p) {
            r.warn(
                params.loc_of(p),
                format!("`{p}` is not supported: the whole image is rendered"),
            );
            params.ignore(p);
        }
    }
    // Tone and sensor settings that do not change caustic's linear output.
    for p in [
        "diagonal",
        "iso",
        "exposuretime",
        "whitebalance",
        "sensor",
        "savefp16",
        "maxcomponentvalue",
    ] {
        if params.has(p) {
            r.warn(
                params.loc_of(p),
                format!("the film's `{p}` is not modelled; ignored"),
            );
            params.ignore(p);
        }
    }
    params.finish(r, &format!("Film \"{ty}\""));
    Ok((size[0], size[1]))
}

/// A `Sampler`: `pixelsamples` (pbrt's default 16) and `seed`. Its type changes only the
/// noise (caustic uses its own sampler).
pub fn sampler(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    render: &mut RenderSettings,
) -> Result<()> {
    let _ = ty;
    if let Some(n) = params.int(r, "pixelsamples")? {
        if !(1..=1 << 24).contains(&n) {
            return Err(r.error(
                params.loc_of("pixelsamples"),
                format!("pixelsamples must be between 1 and {}, found {n}", 1 << 24),
            ));
        }
        render.spp = n as u32;
    }
    if let Some(seed) = params.int(r, "seed")? {
        render.seed = seed as u64;
    }
    for p in [
        "randomization",
        "jitter",
        "xsamples",
        "ysamples",
        "dimensions",
    ] {
        params.ignore(p);
    }
    params.finish(r, &format!("Sampler \"{ty}\""));
    Ok(())
}

/// An `Integrator`: `path` and `volpath` are caustic's path tracer, `bdpt` and `sppm`
/// caustic's own; others are the path tracer (warned). `maxdepth` (pbrt's default 5)
/// counts bounces as caustic's `max_depth` does (1: direct light); negative is unbounded.
pub fn integrator(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    render: &mut RenderSettings,
) -> Result<()> {
    let depth = params.int(r, "maxdepth")?.unwrap_or(5);
    if depth > 100_000 {
        return Err(r.error(
            params.loc_of("maxdepth"),
            format!("maxdepth must be at most 100000, found {depth}"),
        ));
    }
    let max_depth = u32::try_from(depth).ok();
    render.integrator = match ty {
        "path" | "volpath" => IntegratorKind::Path,
        "bdpt" => IntegratorKind::Bdpt,
        "sppm" => IntegratorKind::Sppm,
        other => {
            r.warn(params.loc, format!("the integrator \"{other}\" has no counterpart in caustic; the path tracer is used"));
            for p in &params.list {
                p.used.set(true);
            }
            IntegratorKind::Path
        }
    };
    match render.integrator {
        IntegratorKind::Bdpt => render.vcm.max_depth = max_depth,
        IntegratorKind::Sppm => {
            render.sppm.max_depth = max_depth.unwrap_or(100);
            if let Some(n) = params.int(r, "photonsperiteration")?
                && n > 0
            {
                render.sppm.photons_per_pass =
                    Some(n.min(crate::desc::limits::MAX_PHOTONS as i64) as u32);
            }
            if let Some(radius) = params.float(r, "radius")? {
                if radius.is_nan() || radius <= 0.0 {
                    return Err(r.error(
                        params.loc_of("radius"),
                        format!("radius must be > 0, found {radius}"),
                    ));
                }
                render.sppm.initial_radius = Some(radius);
            }
            params.ignore("seed");
        }
        _ => render.path.max_depth = max_depth,
    }
    for p in [
        "lightsampler",
        "regularize",
        "visualizestrategies",
        "visualizeweights",
    ] {
        if params.has(p) {
            r.warn(
                params.loc_of(p),
                format!("`{p}` is not supported; caustic's own choice is used"),
            );
            params.ignore(p);
        }
    }
    params.finish(r, &format!("Integrator \"{ty}\""));
    Ok(())
}
