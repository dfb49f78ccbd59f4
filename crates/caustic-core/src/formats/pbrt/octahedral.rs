//! pbrt-v4's image infinite lights: a square image in the equal-area octahedral mapping of
//! Clarberg ("Fast Equal-Area Mapping of the (Hemi)Sphere using SIMD", JGT 2008), which
//! pbrt-v4's `ImageInfiniteLight` uses, resampled into caustic's latitude-longitude
//! environment map.

use glam::{Mat3A, Mat4, Vec2, Vec3A};

use crate::desc::EnvironmentDesc;
use crate::envmap::EnvironmentMap;

/// The largest height of the latitude-longitude map a conversion makes (its width is
/// twice that): 2048 x 4096 texels, 100 MiB of radiance.
pub const MAX_LATLONG_HEIGHT: u32 = 2048;

/// The point of the unit square of the unit direction `d` in the equal-area octahedral
/// mapping: +z at the centre, -z at the corners, +x towards u = 1, +y towards v = 1.
pub fn sphere_to_square(d: Vec3A) -> Vec2 {
    let (x, y, z) = (d.x.abs(), d.y.abs(), d.z.abs());
    // Distance from the centre of the (signed) square: r^2 = 1 - |z| keeps areas.
    let r = (1.0 - z).max(0.0).sqrt();
    let (a, b) = (x.max(y), x.min(y));
    let b = if a == 0.0 { 0.0 } else { b / a };
    // The angle about z within the octant, as a fraction of a quarter turn.
    let mut phi = b.atan() * std::f32::consts::FRAC_2_PI;
    if x < y {
        phi = 1.0 - phi;
    }
    let mut v = phi * r;
    let mut u = r - v;
    if d.z < 0.0 {
        // The lower hemisphere folds out to the corners.
        std::mem::swap(&mut u, &mut v);
        u = 1.0 - u;
        v = 1.0 - v;
    }
    let u = u.copysign(d.x);
    let v = v.copysign(d.y);
    Vec2::new(0.5 * (u + 1.0), 0.5 * (v + 1.0))
}

/// The bilinear value of an RGB image at `p` in [0, 1]^2 (texel centres at (i + 1/2) / n,
/// clamped at the edges; row 0 at p.y = 0).
fn bilinear(w: usize, h: usize, rgb: &[f32], p: Vec2) -> [f32; 3] {
    let x = (p.x * w as f32 - 0.5).clamp(0.0, (w - 1) as f32);
    let y = (p.y * h as f32 - 0.5).clamp(0.0, (h - 1) as f32);
    let (x0, y0) = (x.floor() as usize, y.floor() as usize);
    let (x1, y1) = ((x0 + 1).min(w - 1), (y0 + 1).min(h - 1));
    let (fx, fy) = (x - x0 as f32, y - y0 as f32);
    let at = |i: usize, j: usize, c: usize| rgb[3 * (j * w + i) + c];
    std::array::from_fn(|c| {
        let top = at(x0, y0, c) * (1.0 - fx) + at(x1, y0, c) * fx;
        let bottom = at(x0, y1, c) * (1.0 - fx) + at(x1, y1, c) * fx;
        top * (1.0 - fy) + bottom * fy
    })
}

/// The latitude-longitude map of the octahedral image `rgb` (`w` x `h`, row by row) of a
/// light placed by `to_world` (caustic's world from the light's space): each texel is the
/// image where pbrt looks for the radiance arriving from its direction.
pub fn to_latlong(w: u32, h: u32, rgb: &[f32], scale: f32, to_world: Mat4) -> EnvironmentDesc {
    let height = h.clamp(2, MAX_LATLONG_HEIGHT);
    let width = 2 * height;
    let frame = EnvironmentMap::new(1, 1, &[1.0, 1.0, 1.0], 1.0, Mat3A::IDENTITY);
    let to_light = Mat3A::from_mat4(to_world).inverse();
    let mut out = Vec::with_capacity(3 * width as usize * height as usize);
    for y in 0..height {
        for x in 0..width {
            // caustic's texel centres: u at (x + 1/2) / W, v at y / (H - 1).
            let uv = Vec2::new(
                (x as f32 + 0.5) / width as f32,
                y as f32 / (height - 1) as f32,
            );
            let (dir, _) = frame.direction_of(uv);
            let local = (to_light * dir).normalize_or(Vec3A::Z);
            let p = sphere_to_square(local);
            out.extend(bilinear(w as usize, h as usize, rgb, p));
        }
    }
    EnvironmentDesc {
        width,
        height,
        rgb: std::sync::Arc::new(out),
        scale,
        to_world: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    }
}
