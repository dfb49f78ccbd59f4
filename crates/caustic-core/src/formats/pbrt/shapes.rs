//! pbrt-v4 shapes as caustic geometry: `sphere`, `trianglemesh`, `plymesh` (caustic's PLY
//! reader), `bilinearmesh` (each patch two triangles) and `disk` (a fan of triangles).
//!
//! Which side a surface faces (the side an area light lights, the outside of glass) is
//! where pbrt-v4 puts it: a triangle's normal is its object-space winding normal carried
//! by the transform, turned by `ReverseOrientation` (pbrt-v4 `Triangle`: the world-space
//! cross product, flipped when reverse orientation differs from the transform's change of
//! handedness); with per-vertex normals `N` the surface faces them (pbrt's `FaceForward`).
//! caustic's triangle faces along its winding, so the winding is turned wherever the two
//! differ.

use glam::{Mat3, Mat4, Vec4};

use super::params::{Params, Reader};
use crate::desc::limits::MAX_COORDINATE;
use crate::desc::{MeshDesc, ShapeDesc};
use crate::formats::ply;
use crate::{Result, Vec2, Vec3};

/// Segments of the triangle fan that stands for a disk (its area is 0.9997 of the disk's).
pub const DISK_SEGMENTS: u32 = 128;

/// Where a shape goes.
#[derive(Debug, Clone, Copy)]
pub struct Placement {
    /// caustic's world from the shape's object space (the camera's mirror, if any, times
    /// pbrt's current transformation matrix).
    pub to_world: Mat4,
    /// Whether pbrt's own object-to-world transform changes handedness (it decides which
    /// way pbrt's spheres and disks face).
    pub pbrt_mirrors: bool,
    /// `ReverseOrientation` is in effect.
    pub reverse: bool,
}

impl Placement {
    fn mirrors(&self) -> bool {
        self.to_world.determinant() < 0.0
    }
}

/// A mapped shape, and whether pbrt's normal points into it (a sphere whose orientation
/// is reversed, which caustic's spheres cannot be).
pub struct Shape {
    /// The geometry in caustic's world.
    pub shape: ShapeDesc,
    /// pbrt's surface faces inwards where caustic's faces outwards.
    pub inward: bool,
}

/// The shape `ty` with `params`; `None` (warned) for shapes caustic does not read.
pub fn map_shape(
    r: &mut Reader,
    ty: &str,
    params: &Params,
    at: Placement,
    dir: &std::path::Path,
) -> Result<Option<Shape>> {
    let what = format!("Shape \"{ty}\"");
    for p in ["alpha", "emissionfilename", "displacement", "edgelength"] {
        if params.has(p) {
            r.warn(
                params.loc_of(p),
                format!("{what}: `{p}` is not supported; ignored"),
            );
            params.ignore(p);
        }
    }
    let shape = match ty {
        "sphere" => sphere(r, params, at)?,
        "trianglemesh" => {
            let mesh = triangle_mesh(r, params)?;
            Shape {
                shape: place(r, params, mesh, at)?,
                inward: false,
            }
        }
        "plymesh" => {
            let Some(filename) = params.string(r, "filename")? else {
                return Err(r.error(params.loc, "a plymesh needs a \"string filename\""));
            };
            let path = dir.join(filename);
            let data = ply::load_ply(&path).map_err(|e| match e {
                crate::Error::Input(d) => r.error(params.loc_of("filename"), d.to_string()),
                other => other,
            })?;
            for w in data.warnings {
                r.warn(params.loc_of("filename"), w);
            }
            let mut mesh = data.mesh;
            // PLY texture coordinates have v up, as pbrt's do.
            for t in &mut mesh.uvs {
                t.y = 1.0 - t.y;
            }
            Shape {
                shape: place(r, params, mesh, at)?,
                inward: false,
            }
        }
        "bilinearmesh" => {
            let mesh = bilinear_mesh(r, params)?;
            Shape {
                shape: place(r, params, mesh, at)?,
                inward: false,
            }
        }
        "disk" => {
            let mesh = disk(r, params)?;
            // pbrt-v4's disk faces +z in object space, turned by reverse orientation and
            // by a mirroring transform, as its spheres are.
            let at = Placement {
                reverse: at.reverse ^ at.pbrt_mirrors,
                ..at
            };
            Shape {
                shape: place(r, params, mesh, at)?,
                inward: false,
            }
        }
        other => {
            r.warn(
                params.loc,
                format!("the shape \"{other}\" is not supported; skipped"),
            );
            for p in &params.list {
                p.used.set(true);
            }
            return Ok(None);
        }
    };
    params.finish(r, &what);
    Ok(Some(shape))
}

fn sphere(r: &mut Reader, params: &Params, at: Placement) -> Result<Shape> {
    let radius = params.float_or(r, "radius", 1.0)?;
    if !(radius > 0.0 && radius <= MAX_COORDINATE) {
        return Err(r.error(
            params.loc_of("radius"),
            format!("a sphere's radius must be in (0, {MAX_COORDINATE:e}], found {radius}"),
        ));
    }
    let zmin = params.float_or(r, "zmin", -radius)?;
    let zmax = params.float_or(r, "zmax", radius)?;
    let phimax = params.float_or(r, "phimax", 360.0)?;
    if zmin > -radius || zmax < radius || phimax < 360.0 {
        r.warn(
            params.loc,
            "partial spheres (zmin, zmax, phimax) are not supported: the whole sphere is used",
        );
    }
    let m = Mat3::from_mat4(at.to_world);
    let lengths = [m.x_axis.length(), m.y_axis.length(), m.z_axis.length()];
    let scale = m.determinant().abs().cbrt();
    let orthogonal =
        m.x_axis.dot(m.y_axis).abs() + m.y_axis.dot(m.z_axis).abs() + m.x_axis.dot(m.z_axis).abs()
            <= 1e-4 * scale * scale;
    if lengths.iter().any(|l| (l - scale).abs() > 1e-4 * scale) || !orthogonal {
        r.warn(
            params.loc,
            "a sphere under a transform that stretches or shears it is read as a sphere of \
             the transform's mean scale",
        );
    }
    let center = at.to_world.transform_point3(Vec3::ZERO);
    let radius = radius * scale;
    check_point(r, params, center)?;
    if !(radius > 0.0 && radius <= MAX_COORDINATE) {
        return Err(r.error(
            params.loc,
            format!("the transformed sphere's radius {radius} is out of range"),
        ));
    }
    Ok(Shape {
        shape: ShapeDesc::Sphere { center, radius },
        inward: at.reverse ^ at.pbrt_mirrors,
    })
}

pub(super) fn check_point(r: &Reader, params: &Params, p: Vec3) -> Result<()> {
    if p.is_finite() && p.abs().max_element() <= MAX_COORDINATE {
        Ok(())
    } else {
        Err(r.error(
            params.loc,
            format!("a point of the shape lies beyond {MAX_COORDINATE:e} from the origin once transformed ({p})"),
        ))
    }
}

/// `P`, `N`, `uv` and `indices` of a triangle or bilinear mesh, checked; `corners` is 3 or
/// 4 (the vertices of one face, which may go without `indices`).
fn vertices(r: &mut Reader, params: &Params, corners: usize) -> Result<(MeshDesc, Vec<u32>)> {
    let Some(positions) = params.vec3s(r, "P")? else {
        return Err(r.error(params.loc, "a mesh needs \"point3 P\""));
    };
    let n = positions.len();
    if n > u32::MAX as usize {
        return Err(r.error(params.loc_of("P"), "too many vertices"));
    }
    let indices = match params.indices(r, "indices")? {
        Some(i) => i,
        None if n == corners => (0..corners as u32).collect(),
        None => {
            return Err(r.error(
                params.loc,
                format!("a mesh of {n} vertices needs \"integer indices\" (only {corners} may go without)"),
            ));
        }
    };
    if indices.len() % corners != 0 {
        return Err(r.error(
            params.loc_of("indices"),
            format!(
                "{} indices are not whole faces of {corners} vertices",
                indices.len()
            ),
        ));
    }
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
        return Err(r.error(
            params.loc_of("indices"),
            format!("index {bad} is out of range: the mesh has {n} vertices"),
        ));
    }
    let normals = params.vec3s(r, "N")?.unwrap_or_default();
    if !normals.is_empty() && normals.len() != n {
        return Err(r.error(
            params.loc_of("N"),
            format!(
                "{} normals for {n} vertices (there must be one per vertex)",
                normals.len()
            ),
        ));
    }
    let uvs = match params.floats(r, "uv", &["point2", "float"])? {
        None => Vec::new(),
        Some(v) if v.len() == 2 * n => v
            .chunks_exact(2)
            // pbrt's v runs up the image, caustic's down it.
            .map(|c| Vec2::new(c[0], 1.0 - c[1]))
            .collect(),
        Some(v) => {
            return Err(r.error(
                params.loc_of("uv"),
                format!(
                    "{} uv numbers for {n} vertices (there must be two per vertex)",
                    v.len()
                ),
            ));
        }
    };
    for p in ["S", "faceIndices", "emission"] {
        params.ignore(p);
    }
    Ok((
        MeshDesc {
            positions,
            normals,
            uvs,
            ..Default::default()
        },
        indices,
    ))
}

fn triangle_mesh(r: &mut Reader, params: &Params) -> Result<MeshDesc> {
    let (mut mesh, indices) = vertices(r, params, 3)?;
    mesh.indices = indices
        .chunks_exact(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    Ok(mesh)
}

/// Each patch (p00, p10, p01, p11) as triangles (p00, p10, p11) and (p00, p11, p01), both
/// wound as pbrt's patch normal, dp/du x dp/dv.
fn bilinear_mesh(r: &mut Reader, params: &Params) -> Result<MeshDesc> {
    let (mut mesh, indices) = vertices(r, params, 4)?;
    mesh.indices = indices
        .chunks_exact(4)
        .flat_map(|c| [[c[0], c[1], c[3]], [c[0], c[3], c[2]]])
        .collect();
    Ok(mesh)
}

fn disk(r: &mut Reader, params: &Params) -> Result<MeshDesc> {
    let height = params.float_or(r, "height", 0.0)?;
    let radius = params.float_or(r, "radius", 1.0)?;
    let inner = params.float_or(r, "innerradius", 0.0)?;
    let phimax = params.float_or(r, "phimax", 360.0)?;
    if !(radius > 0.0 && radius <= MAX_COORDINATE && (0.0..radius).contains(&inner)) {
        return Err(r.error(
            params.loc,
            format!("a disk needs 0 <= innerradius < radius, found {inner} and {radius}"),
        ));
    }
    if phimax < 360.0 {
        r.warn(
            params.loc_of("phimax"),
            "partial disks (phimax) are not supported: the whole disk is used",
        );
    }
    let mut mesh = MeshDesc::default();
    let k = DISK_SEGMENTS;
    for i in 0..k {
        let phi = i as f32 / k as f32 * std::f32::consts::TAU;
        let (s, c) = phi.sin_cos();
        mesh.positions
            .push(Vec3::new(radius * c, radius * s, height));
        mesh.positions.push(Vec3::new(inner * c, inner * s, height));
    }
    for i in 0..k {
        let j = (i + 1) % k;
        let (o0, i0, o1, i1) = (2 * i, 2 * i + 1, 2 * j, 2 * j + 1);
        // Counter-clockwise seen from +z: facing +z.
        mesh.indices.push([i0, o0, o1]);
        if inner > 0.0 {
            mesh.indices.push([i0, o1, i1]);
        }
    }
    Ok(mesh)
}

/// The mesh in caustic's world, facing where pbrt's faces (a disk's caller folds pbrt's
/// own mirroring into `reverse`).
fn place(r: &mut Reader, params: &Params, mut mesh: MeshDesc, at: Placement) -> Result<ShapeDesc> {
    let m = at.to_world;
    for p in &mut mesh.positions {
        *p = m.transform_point3(*p);
        check_point(r, params, *p)?;
    }
    let inv_t = m.inverse().transpose();
    for n in &mut mesh.normals {
        let v = inv_t * Vec4::new(n.x, n.y, n.z, 0.0);
        let v = Vec3::new(v.x, v.y, v.z).normalize_or_zero();
        // pbrt-v4 turns the vertex normals of a reversed mesh.
        *n = if at.reverse { -v } else { v };
    }
    if !mesh.normals.is_empty() {
        // Face the normals, as pbrt's geometric normal does.
        let (p, n) = (&mesh.positions, &mesh.normals);
        for t in &mut mesh.indices {
            let [a, b, c] = t.map(|i| i as usize);
            let cross = (p[b] - p[a]).cross(p[c] - p[a]);
            if cross.dot(n[a] + n[b] + n[c]) < 0.0 {
                t.swap(1, 2);
            }
        }
    } else {
        // caustic's winding normal is the transformed object normal times the sign of the
        // determinant (the camera's mirror is part of `to_world`); pbrt's is the
        // transformed object normal, turned by reverse orientation.
        if at.mirrors() != at.reverse {
            for t in &mut mesh.indices {
                t.swap(1, 2);
            }
        }
    }
    if mesh.indices.is_empty() {
        r.warn(params.loc, "a mesh without triangles; skipped");
    }
    Ok(ShapeDesc::Mesh(mesh))
}
