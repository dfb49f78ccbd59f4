//! `<transform>` elements: `translate`, `rotate`, `scale`, `matrix` and `lookat`, composed
//! in the order written (Mitsuba 3 docs, "Scene file format", Transformations: each
//! operation is applied after the ones before it, i.e. M = T_n ... T_2 T_1).

use glam::{Mat4, Vec3A, Vec4};

use super::props::{Ctx, describe, parse_numbers, vec3_of};
use super::xml::Node;
use crate::{Result, Vec3};

/// The matrix of a `<transform>` element.
pub fn parse(ctx: &Ctx, node: &Node) -> Result<Mat4> {
    let mut m = Mat4::IDENTITY;
    for op in &node.children {
        let t = match op.tag.as_str() {
            "translate" => Mat4::from_translation(vec3_of(ctx, op, 0.0)?),
            "scale" => Mat4::from_scale(vec3_of(ctx, op, 1.0)?),
            "rotate" => {
                // Mitsuba 3: `value` or `x y z` is the axis, `angle` in degrees,
                // counter-clockwise about the axis (right-handed).
                let axis = vec3_of(ctx, op, 0.0)?;
                let angle = number(ctx, op, "angle")?;
                let Some(axis) = axis.try_normalize() else {
                    let msg = "<rotate> needs a non-zero axis (x, y, z or value)";
                    return Err(ctx.error(op.loc, msg));
                };
                Mat4::from_axis_angle(axis, angle.to_radians())
            }
            "matrix" => {
                let v = op.attr("value").unwrap_or("");
                let n = parse_numbers(v);
                match n.as_deref() {
                    // Row-major, as written.
                    Some(n) if n.len() == 16 => Mat4::from_cols_slice(n).transpose(),
                    Some(n) if n.len() == 9 => {
                        Mat4::from_mat3(glam::Mat3::from_cols_slice(n).transpose())
                    }
                    _ => {
                        let msg = format!(
                            "<matrix value>: expected 16 (or 9) numbers, row by row, found `{v}`"
                        );
                        return Err(ctx.error(op.attr_loc("value"), msg));
                    }
                }
            }
            "lookat" => {
                let origin = point(ctx, op, "origin")?;
                let target = point(ctx, op, "target")?;
                let up = match op.attr("up") {
                    Some(_) => point(ctx, op, "up")?,
                    None => Vec3::Y,
                };
                look_at(origin, target, up).ok_or_else(|| {
                    let msg = "<lookat>: origin and target coincide, or up is parallel to the \
                               view direction";
                    ctx.error(op.loc, msg)
                })?
            }
            _ => {
                let msg = format!(
                    "{} inside <transform>: expected translate, rotate, scale, matrix or lookat",
                    describe(op)
                );
                return Err(ctx.error(op.loc, msg));
            }
        };
        m = t * m;
    }
    if !m.is_finite() {
        return Err(ctx.error(node.loc, "the transform is not finite"));
    }
    Ok(m)
}

/// Mitsuba 3's `Transform4f::look_at`: columns (left, up, dir, origin) with dir = the unit
/// view direction, left = normalize(up x dir), up' = dir x left; the camera looks along its
/// local +z.
pub fn look_at(origin: Vec3, target: Vec3, up: Vec3) -> Option<Mat4> {
    let dir = (target - origin).try_normalize()?;
    let left = up.cross(dir).try_normalize()?;
    let new_up = dir.cross(left);
    Some(Mat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        dir.extend(0.0),
        origin.extend(1.0),
    ))
}

fn number(ctx: &Ctx, op: &Node, key: &str) -> Result<f32> {
    let v = op.attr(key).unwrap_or("");
    super::props::parse_float(v).ok_or_else(|| {
        let msg = format!(
            "{}: expected a number for `{key}`, found `{v}`",
            describe(op)
        );
        ctx.error(op.attr_loc(key), msg)
    })
}

fn point(ctx: &Ctx, op: &Node, key: &str) -> Result<Vec3> {
    let v = op.attr(key).unwrap_or("");
    match parse_numbers(v).as_deref() {
        Some([x, y, z]) => Ok(Vec3::new(*x, *y, *z)),
        _ => {
            let msg = format!(
                "{}: expected three numbers `x, y, z` for `{key}`, found `{v}`",
                describe(op)
            );
            Err(ctx.error(op.attr_loc(key), msg))
        }
    }
}

/// The position of a point under `m`.
pub fn apply_point(m: &Mat4, p: Vec3) -> Vec3 {
    m.transform_point3(p)
}

/// A direction under `m` (no translation).
pub fn apply_vector(m: &Mat4, v: Vec3) -> Vec3 {
    m.transform_vector3(v)
}

/// A normal under `m`: by the inverse transpose, unit length (zero when degenerate).
pub fn apply_normal(m: &Mat4, n: Vec3) -> Vec3 {
    let inv_t = m.inverse().transpose();
    let v = inv_t * Vec4::new(n.x, n.y, n.z, 0.0);
    Vec3A::new(v.x, v.y, v.z).normalize_or_zero().into()
}
