//! The renderable scene: every primitive in one BVH, materials, lights and the camera,
//! built from a validated [`SceneDesc`].

use super::desc::{RenderSettings, SceneDesc, ShapeDesc};
use crate::Color;
use crate::accel::{Accel, Hit, Shape};
use crate::camera::Camera;
use crate::geometry::{Bounds, Ray, Sphere, Triangle};
use crate::light::{EmitterObject, Light, LightSampler};
use crate::material::{Bsdf, Material};
use glam::{Vec2, Vec3A};

/// What a primitive belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PrimInfo {
    material: u32,
    /// Mesh index and triangle index for triangles; `u32::MAX` mesh for spheres.
    mesh: u32,
    tri: u32,
}

/// Per-vertex shading data of a mesh.
#[derive(Debug, Clone, Default)]
struct MeshShading {
    indices: Vec<[u32; 3]>,
    normals: Vec<Vec3A>,
    uvs: Vec<Vec2>,
}

/// Where a ray met a surface, with what shading needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Ray parameter.
    pub t: f32,
    /// The point on the surface.
    pub p: Vec3A,
    /// Absolute floating-point error bound of `p`, for spawning rays.
    pub p_error: Vec3A,
    /// Unit geometric normal, on the side the ray came from.
    pub n: Vec3A,
    /// Unit shading normal (interpolated for smooth meshes), on the same side as `n`.
    pub ns: Vec3A,
    /// True if the ray hit the side the surface's own normal (winding or outward) points to.
    pub front_face: bool,
    /// Texture coordinates.
    pub uv: Vec2,
    /// Material index.
    pub material: u32,
    /// Primitive index.
    pub prim: u32,
}

/// Counts that `caustic check` and the render summary report.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneStats {
    /// Objects in the description.
    pub objects: usize,
    /// Triangles.
    pub triangles: usize,
    /// Spheres.
    pub spheres: usize,
    /// Emissive primitives.
    pub area_lights: usize,
    /// Point lights.
    pub point_lights: usize,
    /// Materials.
    pub materials: usize,
    /// World bounds of the geometry.
    pub bounds: Bounds,
}

/// A scene ready to render.
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// Integrator, samples and seed.
    pub render: RenderSettings,
    /// Materials, by index.
    pub materials: Vec<Material>,
    /// Every light: point lights, then emissive primitives.
    pub lights: Vec<Light>,
    /// Chooses lights by power.
    pub light_sampler: LightSampler,
    /// Emissive objects as wholes (for point-approximated direct light).
    pub emitters: Vec<EmitterObject>,
    /// Radiance of rays that leave the scene.
    pub background: Color,
    accel: Accel,
    prims: Vec<PrimInfo>,
    meshes: Vec<MeshShading>,
    /// For each primitive, its index in `lights` (or `u32::MAX`).
    light_of_prim: Vec<u32>,
    stats: SceneStats,
}

impl Scene {
    /// Builds the scene: flattens every object into primitives and builds the BVH.
    pub fn build(desc: &SceneDesc) -> Scene {
        let mut shapes = Vec::new();
        let mut prims = Vec::new();
        let mut meshes = Vec::new();
        let mut lights: Vec<Light> = desc
            .point_lights
            .iter()
            .map(|p| Light::Point {
                position: p.position.into(),
                intensity: p.intensity,
            })
            .collect();
        let mut emitters = Vec::new();
        let (mut triangles, mut spheres) = (0, 0);

        for object in &desc.objects {
            let material = &desc.materials[object.material as usize];
            let first_light = lights.len();
            let mut weighted_center = Vec3A::ZERO;
            let mut total_area = 0.0f32;
            match &object.shape {
                ShapeDesc::Sphere { center, radius } => {
                    let sphere = Sphere {
                        center: (*center).into(),
                        radius: *radius,
                    };
                    let prim = shapes.len() as u32;
                    shapes.push(Shape::Sphere(sphere));
                    prims.push(PrimInfo {
                        material: object.material,
                        mesh: u32::MAX,
                        tri: 0,
                    });
                    spheres += 1;
                    if material.is_emissive() {
                        lights.push(Light::Sphere {
                            sphere,
                            emission: material.emission,
                            two_sided: material.two_sided_emission,
                            prim,
                        });
                        weighted_center = sphere.center;
                        total_area = 1.0;
                    }
                }
                ShapeDesc::Mesh(mesh) => {
                    let mesh_index = meshes.len() as u32;
                    let positions: Vec<Vec3A> = mesh.positions.iter().map(|&p| p.into()).collect();
                    for (i, idx) in mesh.indices.iter().enumerate() {
                        let tri = Triangle {
                            p: idx.map(|k| positions[k as usize]),
                        };
                        let prim = shapes.len() as u32;
                        shapes.push(Shape::Triangle(tri));
                        prims.push(PrimInfo {
                            material: object.material,
                            mesh: mesh_index,
                            tri: i as u32,
                        });
                        if material.is_emissive() {
                            let area = tri.area();
                            if area > 0.0 {
                                weighted_center += (tri.p[0] + tri.p[1] + tri.p[2]) / 3.0 * area;
                                total_area += area;
                                lights.push(Light::Triangle {
                                    tri,
                                    emission: material.emission,
                                    two_sided: material.two_sided_emission,
                                    prim,
                                });
                            }
                        }
                    }
                    triangles += mesh.indices.len();
                    meshes.push(MeshShading {
                        indices: mesh.indices.clone(),
                        normals: mesh.normals.iter().map(|&n| n.into()).collect(),
                        uvs: mesh.uvs.clone(),
                    });
                }
            }
            if lights.len() > first_light {
                emitters.push(EmitterObject {
                    center: weighted_center / total_area,
                    lights: first_light..lights.len(),
                });
            }
        }

        let mut light_of_prim = vec![u32::MAX; shapes.len()];
        for (i, light) in lights.iter().enumerate() {
            if let Light::Triangle { prim, .. } | Light::Sphere { prim, .. } = light {
                light_of_prim[*prim as usize] = i as u32;
            }
        }
        let accel = Accel::build(&shapes);
        let stats = SceneStats {
            objects: desc.objects.len(),
            triangles,
            spheres,
            area_lights: lights.len() - desc.point_lights.len(),
            point_lights: desc.point_lights.len(),
            materials: desc.materials.len(),
            bounds: accel.bounds(),
        };
        Scene {
            light_sampler: LightSampler::new(&lights),
            camera: Camera::new(&desc.camera),
            render: desc.render.clone(),
            materials: desc.materials.clone(),
            lights,
            emitters,
            background: desc.background,
            accel,
            prims,
            meshes,
            light_of_prim,
            stats,
        }
    }

    /// What the scene holds.
    pub fn stats(&self) -> &SceneStats {
        &self.stats
    }

    /// The acceleration structure.
    pub fn accel(&self) -> &Accel {
        &self.accel
    }

    /// The nearest surface along the ray.
    #[inline]
    pub fn intersect(&self, ray: &Ray) -> Option<SurfaceHit> {
        let hit = self.accel.closest_hit(ray)?;
        Some(self.surface_hit(ray, &hit))
    }

    /// True if something blocks the segment `(0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        self.accel.occluded(ray)
    }

    /// The material of a hit.
    #[inline]
    pub fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// The scattering model at a hit, with any spatially varying parameter resolved there.
    #[inline]
    pub fn bsdf_at(&self, hit: &SurfaceHit) -> Bsdf {
        self.material(hit).bsdf
    }

    /// The light index of an emissive primitive, if it is one.
    #[inline]
    pub fn light_of_prim(&self, prim: u32) -> Option<usize> {
        let l = self.light_of_prim[prim as usize];
        (l != u32::MAX).then_some(l as usize)
    }

    /// Radiance emitted by the hit surface back along the ray.
    #[inline]
    pub fn emitted(&self, hit: &SurfaceHit) -> Color {
        let m = self.material(hit);
        if m.two_sided_emission || hit.front_face {
            m.emission
        } else {
            Color::ZERO
        }
    }

    /// Completes a BVH hit into a surface description.
    pub fn surface_hit(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let info = self.prims[hit.prim as usize];
        let (p, p_error, ng, ns, uv) = match self.accel_shape(hit.prim) {
            Shape::Sphere(s) => {
                let (p, err, n) = s.surface_point(ray, hit.t);
                let uv = Vec2::new(
                    0.5 + n.z.atan2(n.x) / std::f32::consts::TAU,
                    n.y.clamp(-1.0, 1.0).acos() / std::f32::consts::PI,
                );
                (p, err, n, n, uv)
            }
            Shape::Triangle(tri) => {
                let (p, err) = tri.surface_point(hit.b);
                let ng = tri.cross().normalize_or_zero();
                let mesh = &self.meshes[info.mesh as usize];
                let idx = mesh.indices[info.tri as usize];
                let interpolate_n = |v: &[Vec3A]| {
                    (v[idx[0] as usize] * hit.b[0]
                        + v[idx[1] as usize] * hit.b[1]
                        + v[idx[2] as usize] * hit.b[2])
                        .normalize_or_zero()
                };
                let mut ns = if mesh.normals.is_empty() {
                    ng
                } else {
                    interpolate_n(&mesh.normals)
                };
                if ns == Vec3A::ZERO {
                    ns = ng;
                }
                let uv = if mesh.uvs.is_empty() {
                    Vec2::new(hit.b[1], hit.b[2])
                } else {
                    mesh.uvs[idx[0] as usize] * hit.b[0]
                        + mesh.uvs[idx[1] as usize] * hit.b[1]
                        + mesh.uvs[idx[2] as usize] * hit.b[2]
                };
                (p, err, ng, ns, uv)
            }
        };
        let front_face = ray.dir.dot(ng) < 0.0;
        let n = if front_face { ng } else { -ng };
        let ns = if ns.dot(n) < 0.0 { -ns } else { ns };
        SurfaceHit {
            t: hit.t,
            p,
            p_error,
            n,
            ns,
            front_face,
            uv,
            material: info.material,
            prim: hit.prim,
        }
    }

    fn accel_shape(&self, prim: u32) -> Shape {
        self.accel.shape(prim)
    }
}
