//! Mitsuba 3 shapes as caustic geometry (Mitsuba 3 docs, "Shapes"): `obj`, `ply` and
//! `serialized` meshes, `rectangle` ([-1, 1]^2 in the z = 0 plane, facing +z), `cube`
//! ([-1, 1]^3, facing out), `disk` (the unit disk in z = 0, facing +z; 256 triangles here),
//! `sphere` (`center`, `radius`), each placed by its `to_world`. The other shapes are
//! warned about and skipped.

use glam::Mat4;

use super::props::Plugin;
use super::serialized;
use super::transform::{apply_normal, apply_point};
use crate::desc::limits::MAX_COORDINATE;
use crate::desc::{MeshDesc, ShapeDesc};
use crate::formats::{obj, ply};
use crate::{Result, Vec2, Vec3};

/// Triangles of the tessellated `disk`: its area is 0.9999 of the disk's.
pub const DISK_SEGMENTS: u32 = 256;

/// The geometry of the `<shape>` of `p`, in world space; `None` when it is skipped.
pub fn map_shape(p: &Plugin) -> Result<Option<ShapeDesc>> {
    let m = p.transform("to_world")?.unwrap_or(Mat4::IDENTITY);
    let flip = p.bool_or("flip_normals", false)?;
    let mesh = match p.ty {
        "sphere" => return sphere(p, &m, flip).map(Some),
        "rectangle" => analytic(rectangle(), &m),
        "cube" => analytic(cube(), &m),
        "disk" => analytic(disk(), &m),
        "obj" | "ply" | "serialized" => {
            let mut mesh = file_mesh(p)?;
            if p.bool_or("face_normals", false)? {
                mesh.normals.clear();
            }
            transform_mesh(&mut mesh, &m);
            // Mitsuba's front (the side an area emitter lights) follows the vertex normals
            // when a mesh has them, else the winding of the transformed triangles (checked
            // with Mitsuba 3.9.1 under a mirroring to_world): caustic's front is the
            // winding, so it turns only where normals must lead.
            if m.determinant() < 0.0 && !mesh.normals.is_empty() {
                for t in &mut mesh.indices {
                    t.swap(1, 2);
                }
            }
            mesh
        }
        other => {
            p.warn(format!(
                "the shape type \"{other}\" is not supported; shape skipped"
            ));
            return Ok(None);
        }
    };
    let mut mesh = mesh;
    if flip {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
        for n in &mut mesh.normals {
            *n = -*n;
        }
    }
    let limit = Vec3::splat(MAX_COORDINATE);
    if !mesh
        .positions
        .iter()
        .all(|v| v.is_finite() && v.abs().cmple(limit).all())
    {
        let msg = format!(
            "the transformed shape has coordinates that are not finite or beyond \
             +-{MAX_COORDINATE:e}"
        );
        return Err(p.error(msg));
    }
    if mesh.indices.is_empty() {
        p.warn("the shape has no triangles; skipped");
        return Ok(None);
    }
    Ok(Some(ShapeDesc::Mesh(mesh)))
}

/// An analytic shape's mesh placed by `m`: normals by the inverse transpose, as Mitsuba's
/// analytic shapes transform theirs, so a mirroring `m` turns the winding back to match.
fn analytic(mut mesh: MeshDesc, m: &Mat4) -> MeshDesc {
    transform_mesh(&mut mesh, m);
    if m.determinant() < 0.0 {
        for t in &mut mesh.indices {
            t.swap(1, 2);
        }
    }
    mesh
}

/// Positions by `m`, normals by its inverse transpose.
fn transform_mesh(mesh: &mut MeshDesc, m: &Mat4) {
    for v in &mut mesh.positions {
        *v = apply_point(m, *v);
    }
    for n in &mut mesh.normals {
        *n = apply_normal(m, *n);
    }
    if mesh.normals.contains(&Vec3::ZERO) {
        mesh.normals.clear();
    }
}

/// Mitsuba's rectangle: [-1, 1]^2 at z = 0, normal +z, uv = (x + 1, y + 1) / 2.
pub fn rectangle() -> MeshDesc {
    let mut m = MeshDesc::quad([
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ]);
    m.uvs = vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(1.0, 0.0),
        Vec2::new(1.0, 1.0),
        Vec2::new(0.0, 1.0),
    ];
    m
}

/// Mitsuba's cube: [-1, 1]^3, six faces wound to face outwards.
pub fn cube() -> MeshDesc {
    let mut mesh = MeshDesc::default();
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    for i in 0..3 {
        for s in [1.0f32, -1.0] {
            // u x v = s e_i: the face's outward normal.
            let (n, u, v) = (axes[i] * s, axes[(i + 1) % 3], axes[(i + 2) % 3] * s);
            let base = mesh.positions.len() as u32;
            mesh.positions
                .extend([n - u - v, n + u - v, n + u + v, n - u + v]);
            mesh.uvs.extend([
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 1.0),
            ]);
            mesh.indices
                .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
        }
    }
    mesh
}

/// Mitsuba's disk: the unit disk at z = 0 facing +z, as a fan of [`DISK_SEGMENTS`]
/// triangles; uv = (r, phi / 2 pi) as Mitsuba's.
pub fn disk() -> MeshDesc {
    let mut mesh = MeshDesc {
        positions: vec![Vec3::ZERO],
        uvs: vec![Vec2::ZERO],
        ..Default::default()
    };
    for k in 0..DISK_SEGMENTS {
        let phi = std::f32::consts::TAU * k as f32 / DISK_SEGMENTS as f32;
        mesh.positions.push(Vec3::new(phi.cos(), phi.sin(), 0.0));
        mesh.uvs
            .push(Vec2::new(1.0, k as f32 / DISK_SEGMENTS as f32));
        let next = (k + 1) % DISK_SEGMENTS;
        mesh.indices.push([0, k + 1, next + 1]);
    }
    mesh
}

/// Mitsuba's sphere: `center` (0) and `radius` (1) inside `to_world`.
fn sphere(p: &Plugin, m: &Mat4, flip: bool) -> Result<ShapeDesc> {
    let center = p.vec3("center")?.unwrap_or(Vec3::ZERO);
    let radius = p.float("radius")?.unwrap_or(1.0);
    let linear = glam::Mat3::from_mat4(*m);
    let scale = linear.determinant().abs().cbrt();
    let gram = linear.transpose() * linear;
    let similar = (gram - glam::Mat3::from_diagonal(Vec3::splat(scale * scale)))
        .to_cols_array()
        .iter()
        .all(|x| x.abs() <= 1e-4 * scale * scale);
    if !similar {
        p.warn(format!(
            "caustic's spheres cannot be stretched or sheared: to_world's scale is taken as \
             uniform ({scale})"
        ));
    }
    if flip {
        p.warn("flip_normals on a sphere is not supported (caustic's spheres face outwards)");
    }
    let center = apply_point(m, center);
    let radius = (radius * scale).abs();
    let inside = center.is_finite() && center.abs().max_element() <= MAX_COORDINATE;
    if !(radius > 0.0 && radius <= MAX_COORDINATE && inside) {
        let msg = format!(
            "the sphere's radius must be > 0 and its centre and radius within \
             +-{MAX_COORDINATE:e} (found radius {radius})"
        );
        return Err(p.error(msg));
    }
    Ok(ShapeDesc::Sphere { center, radius })
}

/// The mesh of an `obj` or `ply` shape's `filename`, relative to the scene file.
fn file_mesh(p: &Plugin) -> Result<MeshDesc> {
    let Some(filename) = p.string("filename")? else {
        return Err(p.error(format!("<shape type=\"{}\"> needs a `filename`", p.ty)));
    };
    let path = p.path(filename);
    let located = |e: crate::Error| p.located(e);
    if p.ty == "serialized" {
        let index = p.int("shape_index")?.unwrap_or(0);
        let index = usize::try_from(index)
            .map_err(|_| p.error(format!("shape_index must be >= 0, found {index}")))?;
        return serialized::load_serialized(&path, index).map_err(located);
    }
    if p.ty == "ply" {
        let data = ply::load_ply(&path).map_err(located)?;
        for w in data.warnings {
            p.warn(w);
        }
        return Ok(data.mesh);
    }
    // Mitsuba 3 `obj`: `flip_tex_coords` (default true) flips v, as caustic's OBJ reader
    // always does; false flips it back.
    let flip_v = p.bool_or("flip_tex_coords", true)?;
    let data = obj::load_obj(&path, false).map_err(located)?;
    let mut out = MeshDesc::default();
    let all_normals = data.meshes.iter().all(|m| !m.mesh.normals.is_empty());
    let all_uvs = data.meshes.iter().all(|m| !m.mesh.uvs.is_empty());
    for m in &data.meshes {
        let offset = u32::try_from(out.positions.len())
            .ok()
            .filter(|o| o.checked_add(m.mesh.positions.len() as u32).is_some())
            .ok_or_else(|| p.error("the OBJ mesh has too many vertices".to_string()))?;
        out.positions.extend_from_slice(&m.mesh.positions);
        if all_normals {
            out.normals.extend_from_slice(&m.mesh.normals);
        }
        if all_uvs {
            out.uvs.extend(m.mesh.uvs.iter().map(|t| {
                if flip_v {
                    *t
                } else {
                    Vec2::new(t.x, 1.0 - t.y)
                }
            }));
        }
        out.indices
            .extend(m.mesh.indices.iter().map(|t| t.map(|i| i + offset)));
    }
    Ok(out)
}
