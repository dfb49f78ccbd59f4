//! The renderable scene: every primitive in one BVH, materials, lights and the camera,
//! built from a validated [`SceneDesc`].

use crate::Color;
use crate::accel::{Accel, Hit, Shape};
use crate::camera::Camera;
use crate::desc::{RenderSettings, SceneDesc, ShapeDesc};
use crate::envmap::EnvironmentMap;
use crate::geometry::{Bounds, Ray, Sphere, Triangle};
use crate::light::{EmitterObject, Light, LightBvh, LightSample, LightSampler};
use crate::material::{Bsdf, Material};
use crate::medium::Medium;
use glam::{Vec2, Vec3A};
use std::sync::Arc;

mod hit;
pub mod shading_normal;
mod texturing;
mod transmittance;
pub use hit::SurfaceHit;
use texturing::{mean_over_triangle, sphere_uv, tinted, uv_without_coordinates};
pub use transmittance::MAX_CROSSINGS;

/// What a primitive belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PrimInfo {
    material: u32,
    /// Mesh index and triangle index for triangles; `u32::MAX` mesh for spheres.
    mesh: u32,
    tri: u32,
    /// Index into [`Scene::placements`] of an instanced mesh's placement, or `u32::MAX`.
    instance: u32,
}

/// The primitives of one object: a sphere, or a mesh's triangles in order. Primitives are
/// numbered object after object, so a table of these, one per object, says what every
/// primitive belongs to (found by a binary search over the objects), where a table per
/// primitive cost 16 bytes a triangle and a cache miss a hit on a large mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PrimSpan {
    /// The object's first primitive.
    first: u32,
    material: u32,
    /// The mesh's index, `u32::MAX` for a sphere.
    mesh: u32,
    /// Where the object's primitives' lights start in [`Scene::emissive_lights`], or
    /// `u32::MAX` when it emits nothing.
    lights: u32,
    /// Index into [`Scene::placements`] for an instance, `u32::MAX` otherwise.
    instance: u32,
}

/// What shading needs of an instance's placement: its mesh's data are in object space.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlacementShading {
    /// Carries object-space normals to world space (the inverse transpose).
    normal: glam::Mat3A,
    to_world: glam::Affine3A,
    to_object: glam::Affine3A,
}

impl PlacementShading {
    fn new(to_world: glam::Affine3A) -> Self {
        PlacementShading {
            normal: to_world.matrix3.inverse().transpose(),
            to_world,
            to_object: to_world.inverse(),
        }
    }

    /// Rounding that the instance's transforms add to a hit point `p` (world space):
    /// the world triangle was carried out of object space, and the next ray from `p` is
    /// carried back in (pbrt-v4's `Transform::ApplyPointWithError`, both ways; the
    /// backward error grown by the forward map's norm).
    fn error(&self, p: Vec3A) -> Vec3A {
        let abs_apply = |m: &glam::Affine3A, q: Vec3A| {
            m.matrix3.x_axis.abs() * q.x.abs()
                + m.matrix3.y_axis.abs() * q.y.abs()
                + m.matrix3.z_axis.abs() * q.z.abs()
                + m.translation.abs()
        };
        let local = self.to_object.transform_point3a(p);
        let forward = abs_apply(&self.to_world, local);
        let backward = abs_apply(&self.to_object, p);
        let backward_in_world = abs_apply(
            &glam::Affine3A {
                translation: Vec3A::ZERO,
                ..self.to_world
            },
            backward,
        );
        crate::geometry::gamma(4) * (2.0 * forward + backward_in_world)
    }
}

/// Per-vertex shading data of a mesh.
#[derive(Debug, Clone, Default)]
struct MeshShading {
    /// Corner indices per triangle; empty when the other arrays are.
    indices: Vec<[u32; 3]>,
    normals: Vec<Vec3A>,
    uvs: Vec<Vec2>,
    /// Per-vertex base-colour factors (glTF COLOR_0), or empty.
    colors: Vec<Color>,
    /// Per-vertex tangents (glTF TANGENT: xyz and the bitangent's sign), or empty.
    tangents: Vec<glam::Vec4>,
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
    /// Spot lights.
    pub spot_lights: usize,
    /// Directional lights.
    pub directional_lights: usize,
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
    /// Every light: point lights, spot lights, emissive primitives, directional lights.
    pub lights: Vec<Light>,
    /// Chooses lights by power, wherever the point: photon emission, light subpaths and
    /// their connections (bdpt, vcm), and light sampling unless the tree is used.
    pub light_sampler: LightSampler,
    /// Chooses lights by their estimated contribution at the shading point
    /// ([`crate::desc::LightSamplerKind`]); `None`: light sampling picks by power.
    light_bvh: Option<LightBvh>,
    /// Emissive objects as wholes (for point-approximated direct light).
    pub emitters: Vec<EmitterObject>,
    /// Constant radiance of rays that leave the scene (the environment map's comes on top:
    /// [`Scene::background_radiance`]).
    pub background: Color,
    /// The environment light: its index in `lights` and its map.
    environment: Option<(usize, Arc<EnvironmentMap>)>,
    /// Participating media, by index (materials name them).
    pub media: Vec<Medium>,
    /// The medium outside every object, which camera rays start in.
    pub medium: Option<u32>,
    /// True if any ray can travel in a medium: integrators take their volumetric paths
    /// only then, so scenes without media pay one test per camera ray.
    has_media: bool,
    accel: Accel,
    /// Per object, its primitives, in primitive order.
    spans: Vec<PrimSpan>,
    meshes: Vec<MeshShading>,
    /// Per instance placement, what shading needs of it.
    placements: Vec<PlacementShading>,
    /// For each primitive of an emissive object, its index in `lights` (or `u32::MAX`).
    emissive_lights: Vec<u32>,
    /// True if some material has an alpha mask: rays then test coverage at each hit.
    alpha_tested: bool,
    stats: SceneStats,
}

/// The light of each primitive of the emissive objects of `spans` (`u32::MAX` for one
/// that emits nothing, e.g. a triangle of zero area), object after object; sets each
/// emissive object's `lights` to where its primitives start. `prims` primitives in all.
fn emissive_light_table(spans: &mut [PrimSpan], lights: &[Light], prims: usize) -> Vec<u32> {
    let mut emitting = vec![false; spans.len()];
    let object_of = |spans: &[PrimSpan], prim: u32| spans.partition_point(|s| s.first <= prim) - 1;
    for light in lights {
        if let Light::Triangle { prim, .. } | Light::Sphere { prim, .. } = light {
            emitting[object_of(spans, *prim)] = true;
        }
    }
    let mut table = Vec::new();
    for k in 0..spans.len() {
        if emitting[k] {
            let end = spans.get(k + 1).map_or(prims as u32, |s| s.first);
            spans[k].lights = table.len() as u32;
            table.resize(table.len() + (end - spans[k].first) as usize, u32::MAX);
        }
    }
    for (i, light) in lights.iter().enumerate() {
        if let Light::Triangle { prim, .. } | Light::Sphere { prim, .. } = light {
            let span = &spans[object_of(spans, *prim)];
            table[(span.lights + (prim - span.first)) as usize] = i as u32;
        }
    }
    table
}

impl Scene {
    /// Builds the scene: flattens every object into primitives and builds the BVH.
    pub fn build(desc: &SceneDesc) -> Scene {
        let mut shapes = Vec::new();
        let mut spans = Vec::with_capacity(desc.objects.len());
        let mut meshes = Vec::new();
        let mut lights: Vec<Light> = desc
            .point_lights
            .iter()
            .map(|p| Light::Point {
                position: p.position.into(),
                intensity: p.intensity,
            })
            .collect();
        lights.extend(desc.spot_lights.iter().map(|s| {
            let outer = s.outer_angle.clamp(1e-4, std::f32::consts::FRAC_PI_2);
            let inner = s.inner_angle.clamp(0.0, outer);
            Light::Spot {
                position: s.position.into(),
                direction: Vec3A::from(s.direction).normalize_or(Vec3A::NEG_Z),
                intensity: s.intensity,
                cos_inner: inner.cos(),
                cos_outer: outer.cos(),
            }
        }));
        let mut emitters = Vec::new();
        let (mut triangles, mut spheres) = (0, 0);
        let mut instanced = Vec::new();

        for object in &desc.objects {
            if let ShapeDesc::Instance(instance) = &object.shape {
                // Numbered after every other primitive (see `place_instances`).
                instanced.push((object.material, instance));
                continue;
            }
            let material = &desc.materials[object.material as usize];
            let first_light = lights.len();
            let mut weighted_center = Vec3A::ZERO;
            let mut total_area = 0.0f32;
            spans.push(PrimSpan {
                first: shapes.len() as u32,
                material: object.material,
                mesh: u32::MAX,
                lights: u32::MAX,
                instance: u32::MAX,
            });
            match &object.shape {
                ShapeDesc::Sphere { center, radius } => {
                    let sphere = Sphere {
                        center: (*center).into(),
                        radius: *radius,
                    };
                    let prim = shapes.len() as u32;
                    shapes.push(Shape::Sphere(sphere));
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
                ShapeDesc::Instance(_) => unreachable!("instances are placed below"),
                ShapeDesc::Mesh(mesh) => {
                    let mesh_index = meshes.len() as u32;
                    spans.last_mut().expect("pushed above").mesh = mesh_index;
                    let positions: Vec<Vec3A> = mesh.positions.iter().map(|&p| p.into()).collect();
                    for idx in &mesh.indices {
                        let tri = Triangle {
                            p: idx.map(|k| positions[k as usize]),
                        };
                        let prim = shapes.len() as u32;
                        shapes.push(Shape::Triangle(tri));
                        if material.is_emissive() {
                            let centre = (&mut weighted_center, &mut total_area);
                            lights.extend(emissive_triangle(
                                material, &mesh.uvs, idx, tri, prim, centre,
                            ));
                        }
                    }
                    triangles += mesh.indices.len();
                    meshes.push(MeshShading::of(mesh));
                }
            }
            if lights.len() > first_light {
                emitters.push(EmitterObject {
                    center: weighted_center / total_area,
                    lights: first_light..lights.len(),
                });
            }
        }

        let placed = place_instances(
            &instanced,
            desc,
            shapes.len() as u32,
            &mut lights,
            &mut emitters,
        );
        triangles += placed.triangles;
        let first_mesh = meshes.len() as u32;
        spans.extend(placed.spans.iter().map(|&s| PrimSpan {
            mesh: s.mesh + first_mesh,
            ..s
        }));
        meshes.extend(placed.meshes);
        let emissive_lights = emissive_light_table(&mut spans, &lights, placed.prims_end as usize);
        let accel = Accel::build(&shapes).with_instances(placed.set);
        let area_lights = lights.len() - desc.point_lights.len() - desc.spot_lights.len();
        let bounds = accel.bounds();
        let scene_radius = if bounds.is_empty() {
            1.0
        } else {
            // Twice this from any point in the box is outside it.
            0.5 * bounds.diagonal_length()
        };
        lights.extend(desc.directional_lights.iter().map(|d| Light::Directional {
            direction: Vec3A::from(d.direction).normalize_or(Vec3A::NEG_Y),
            irradiance: d.irradiance,
            scene_radius,
            scene_center: if bounds.is_empty() {
                Vec3A::ZERO
            } else {
                0.5 * (bounds.min + bounds.max)
            },
        }));
        let scene_center = if bounds.is_empty() {
            Vec3A::ZERO
        } else {
            0.5 * (bounds.min + bounds.max)
        };
        let environment = desc.environment.as_ref().map(|e| {
            let to_world = glam::Mat3A::from_cols_array_2d(&e.to_world).transpose();
            let map = Arc::new(EnvironmentMap::new(
                e.width, e.height, &e.rgb, e.scale, to_world,
            ));
            lights.push(Light::Environment {
                map: map.clone(),
                // A margin keeps photons' starting points outside the geometry's box.
                scene_radius: scene_radius * 1.01 + 1e-6 * scene_center.abs().max_element(),
                scene_center,
            });
            (lights.len() - 1, map)
        });
        let alpha_tested = desc
            .objects
            .iter()
            .any(|o| desc.materials[o.material as usize].textures.alpha.is_some());
        let stats = SceneStats {
            objects: desc.objects.len(),
            triangles,
            spheres,
            area_lights,
            point_lights: desc.point_lights.len(),
            spot_lights: desc.spot_lights.len(),
            directional_lights: desc.directional_lights.len(),
            materials: desc.materials.len(),
            bounds: accel.bounds(),
        };
        let light_bvh = {
            use crate::desc::LightSamplerKind;
            let finite = lights
                .iter()
                .filter(|l| !matches!(l, Light::Directional { .. } | Light::Environment { .. }))
                .count();
            let tree = match desc.render.light_sampler {
                LightSamplerKind::Power => false,
                LightSamplerKind::Bvh => true,
                LightSamplerKind::Auto => finite > LightSamplerKind::AUTO_BVH_LIGHTS,
            };
            tree.then(|| LightBvh::new(&lights))
        };
        Scene {
            light_sampler: LightSampler::new(&lights),
            light_bvh,
            camera: Camera::new(&desc.camera),
            render: desc.render.clone(),
            materials: desc.materials.clone(),
            lights,
            emitters,
            background: desc.background,
            environment,
            media: desc.media.iter().map(|m| m.medium.clone()).collect(),
            medium: desc.medium,
            has_media: desc.uses_media(),
            accel,
            spans,
            meshes,
            placements: placed.shading,
            emissive_lights,
            alpha_tested,
            stats,
        }
    }

    /// Radiance seen by a ray that leaves the scene travelling along `dir`: the constant
    /// background plus the environment map's. Every integrator's escaped rays end here,
    /// except where light sampling also finds the map (then
    /// [`Scene::environment_radiance`] is weighted against it).
    #[inline]
    pub fn background_radiance(&self, dir: Vec3A) -> Color {
        match &self.environment {
            Some((_, map)) => self.background + map.radiance(dir),
            None => self.background,
        }
    }

    /// The environment map's radiance alone along `dir` (zero without a map).
    #[inline]
    pub fn environment_radiance(&self, dir: Vec3A) -> Color {
        self.environment
            .as_ref()
            .map_or(Color::ZERO, |(_, map)| map.radiance(dir))
    }

    /// True if the scene has an environment map (a light in [`Scene::lights`]).
    #[inline]
    pub fn has_environment(&self) -> bool {
        self.environment.is_some()
    }

    /// The index in [`Scene::lights`] of the environment light, if the scene has one.
    #[inline]
    pub fn environment_light(&self) -> Option<usize> {
        self.environment.as_ref().map(|(index, _)| *index)
    }

    /// The density (per solid angle, light choice included) with which one light sample
    /// picks the direction `dir` on the environment map; zero without one. The choice of
    /// the environment does not depend on the shading point, with either sampler.
    #[inline]
    pub fn environment_pdf(&self, dir: Vec3A) -> f32 {
        let pick = |index: usize| match &self.light_bvh {
            Some(bvh) => bvh.infinite_pmf(),
            None => self.light_sampler.pmf(index),
        };
        match &self.environment {
            Some((index, map)) => pick(*index) * map.pdf(dir),
            None => 0.0,
        }
    }

    /// A light for light sampling at the point `p` of shading normal `n` (zero for a point
    /// in a medium) from `u` in [0, 1), and the probability of the choice: by the light
    /// BVH when the scene uses one, by power otherwise. `None` when no light can reach `p`.
    #[inline]
    pub fn choose_light(&self, p: Vec3A, n: Vec3A, u: f32) -> Option<(usize, f32)> {
        match &self.light_bvh {
            Some(bvh) => bvh.choose(p, n, u),
            None => self.light_sampler.choose(u),
        }
    }

    /// The probability that [`Scene::choose_light`] at `p` (normal `n`) picks `light`.
    #[inline]
    pub fn light_pmf(&self, p: Vec3A, n: Vec3A, light: usize) -> f32 {
        match &self.light_bvh {
            Some(bvh) => bvh.pmf(p, n, light),
            None => self.light_sampler.pmf(light),
        }
    }

    /// True if light sampling at shading points chooses lights by the light BVH.
    #[inline]
    pub fn uses_light_bvh(&self) -> bool {
        self.light_bvh.is_some()
    }

    /// True if a ray can travel in a participating medium (the scene has a medium, or a
    /// material names one).
    #[inline]
    pub fn has_media(&self) -> bool {
        self.has_media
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
        let hit = if self.alpha_tested {
            self.accel
                .closest_hit_filtered(ray, |prim, t, b| self.opaque_at(ray, prim, t, b))?
        } else {
            self.accel.closest_hit(ray)?
        };
        Some(self.surface_hit(ray, &hit))
    }

    /// True if something blocks the segment `(0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray) -> bool {
        if self.alpha_tested {
            self.accel
                .occluded_filtered(ray, |prim, t, b| self.opaque_at(ray, prim, t, b))
        } else {
            self.accel.occluded(ray)
        }
    }

    /// The alpha test: false where the primitive's material has an alpha mask whose
    /// coverage at the hit (`t` along `ray`, barycentrics `b`) is below its cutoff.
    #[inline]
    fn opaque_at(&self, ray: &Ray, prim: u32, t: f32, b: [f32; 3]) -> bool {
        let info = self.prim_info(prim);
        let Some(mask) = &self.materials[info.material as usize].textures.alpha else {
            return true;
        };
        // A sphere's shape is read back from the tree; a triangle needs only `b`.
        let sphere = (info.mesh == u32::MAX).then(|| self.accel_shape(prim));
        let uv = match sphere {
            Some(Shape::Sphere(s)) => sphere_uv((ray.at(t) - s.center).normalize_or_zero()),
            _ => self.mesh_uv(info, b),
        };
        mask.opaque_at(uv)
    }

    /// Texture coordinates on a mesh triangle from barycentrics; a mesh without texture
    /// coordinates uses the barycentrics (b1, b2) of [`uv_without_coordinates`].
    #[inline]
    fn mesh_uv(&self, info: PrimInfo, b: [f32; 3]) -> Vec2 {
        let mesh = &self.meshes[info.mesh as usize];
        if mesh.uvs.is_empty() {
            return uv_without_coordinates(b);
        }
        let idx = mesh.indices[info.tri as usize];
        mesh.uvs[idx[0] as usize] * b[0]
            + mesh.uvs[idx[1] as usize] * b[1]
            + mesh.uvs[idx[2] as usize] * b[2]
    }

    /// Approximate bytes held by the scene: primitives, BVH, shading data, lights, textures
    /// (each image counted once). Divide by `stats().triangles` for memory per triangle.
    pub fn memory_bytes(&self) -> usize {
        use std::mem::size_of;
        let meshes: usize = self
            .meshes
            .iter()
            .map(|m| {
                m.indices.capacity() * 12
                    + m.normals.capacity() * size_of::<Vec3A>()
                    + m.uvs.capacity() * 8
                    + m.colors.capacity() * size_of::<Color>()
                    + m.tangents.capacity() * size_of::<glam::Vec4>()
                    + size_of::<MeshShading>()
            })
            .sum();
        let mut images: Vec<*const crate::texture::ImageData> = Vec::new();
        let mut texture_bytes = 0;
        for m in &self.materials {
            for image in m.textures.images() {
                let ptr = std::sync::Arc::as_ptr(image);
                if !images.contains(&ptr) {
                    images.push(ptr);
                    texture_bytes += image.memory_bytes();
                }
            }
        }
        self.accel.memory_bytes()
            + self.spans.capacity() * size_of::<PrimSpan>()
            + self.emissive_lights.capacity() * 4
            + meshes
            + self.lights.capacity() * size_of::<Light>()
            + self.light_sampler_bytes()
            + self.materials.capacity() * size_of::<Material>()
            + texture_bytes
    }

    fn light_sampler_bytes(&self) -> usize {
        // The sampler keeps a cdf and a pmf per light.
        self.lights.len() * 8 + self.light_bvh.as_ref().map_or(0, LightBvh::memory_bytes)
    }

    /// Radiance that a light sample `ls` of light `light` carries, with the emission
    /// texture of an emissive triangle looked up at the sampled point (the light itself
    /// holds the triangle's mean, which [`Light::sample_li`] returns). For lights without
    /// textures this is `ls.radiance`.
    pub fn light_sample_radiance(&self, light: usize, ls: &LightSample) -> Color {
        self.textured_emission(light, ls.point)
            .unwrap_or(ls.radiance)
    }

    /// How much more (per channel) light `light` emits at its point `point` than its mean
    /// ([`Light::power`] is the mean's): the emission texture there over the triangle's
    /// mean; one for a light without an emission texture. A photon that leaves `point`
    /// carries its share of the light's power times this (a channel whose mean is zero
    /// stays zero), so that photons leave a textured emitter as the texture has it.
    pub fn emission_scale(&self, light: usize, point: Vec3A) -> Color {
        let (Some(textured), Light::Triangle { emission, .. }) =
            (self.textured_emission(light, point), &self.lights[light])
        else {
            return Color::ONE;
        };
        let ratio = |t: f32, m: f32| if m > 0.0 { t / m } else { 0.0 };
        Color::new(
            ratio(textured.r(), emission.r()),
            ratio(textured.g(), emission.g()),
            ratio(textured.b(), emission.b()),
        )
    }

    /// The emission of a textured emissive triangle at its point `point`; `None` for every
    /// other light.
    fn textured_emission(&self, light: usize, point: Vec3A) -> Option<Color> {
        let Light::Triangle { tri, prim, .. } = &self.lights[light] else {
            return None;
        };
        let info = self.prim_info(*prim);
        let m = &self.materials[info.material as usize];
        let tex = m.textures.emission.as_ref()?;
        // Barycentrics of the point.
        let (e1, e2) = (tri.p[1] - tri.p[0], tri.p[2] - tri.p[0]);
        let d = point - tri.p[0];
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if det <= 0.0 {
            return None;
        }
        let (d1, d2) = (d.dot(e1), d.dot(e2));
        let b1 = (d22 * d1 - d12 * d2) / det;
        let b2 = (d11 * d2 - d12 * d1) / det;
        let uv = self.mesh_uv(info, [1.0 - b1 - b2, b1, b2]);
        Some(m.emission * tex.color(uv))
    }

    /// The material of a hit.
    #[inline]
    pub fn material(&self, hit: &SurfaceHit) -> &Material {
        &self.materials[hit.material as usize]
    }

    /// The nearest surface along `ray` and its BSDF, with `beta` (a throughput or a
    /// photon's power) attenuated by Beer's law when the ray ran inside absorbing glass.
    #[inline]
    pub fn next_surface(&self, ray: &Ray, beta: &mut Color) -> Option<(SurfaceHit, Bsdf)> {
        let hit = self.intersect(ray)?;
        let bsdf = self.bsdf_at(&hit);
        if let Some(transmittance) = hit.interior_transmittance(&bsdf, ray) {
            *beta *= transmittance;
        }
        Some((hit, bsdf))
    }

    /// The scattering model at a hit, with any spatially varying parameter resolved there.
    #[inline]
    pub fn bsdf_at(&self, hit: &SurfaceHit) -> Bsdf {
        let m = self.material(hit);
        let bsdf = match &m.textures.base_color {
            None => m.bsdf,
            Some(t) => tinted(m.bsdf, t.color(hit.uv)),
        };
        // Base colour = factor x texture x COLOR_0 (glTF 2.0 specification, section 3.9.2).
        if hit.vertex_color == Color::ONE {
            bsdf
        } else {
            tinted(bsdf, hit.vertex_color)
        }
    }

    /// The object that primitive `prim` belongs to.
    #[inline]
    fn span_of(&self, prim: u32) -> &PrimSpan {
        // The last object starting at or before `prim`; the first starts at 0.
        let i = self.spans.partition_point(|s| s.first <= prim);
        &self.spans[i.saturating_sub(1)]
    }

    /// What primitive `prim` belongs to.
    #[inline]
    fn prim_info(&self, prim: u32) -> PrimInfo {
        let span = self.span_of(prim);
        PrimInfo {
            material: span.material,
            mesh: span.mesh,
            tri: prim - span.first,
            instance: span.instance,
        }
    }

    /// The material index of primitive `prim`.
    #[inline]
    pub fn prim_material(&self, prim: u32) -> u32 {
        self.span_of(prim).material
    }

    /// The light index of an emissive primitive, if it is one.
    #[inline]
    pub fn light_of_prim(&self, prim: u32) -> Option<usize> {
        let span = self.span_of(prim);
        if span.lights == u32::MAX {
            return None;
        }
        let l = self.emissive_lights[(span.lights + (prim - span.first)) as usize];
        (l != u32::MAX).then_some(l as usize)
    }

    /// Radiance emitted by the hit surface back along the ray.
    #[inline]
    pub fn emitted(&self, hit: &SurfaceHit) -> Color {
        let m = self.material(hit);
        if !(m.two_sided_emission || hit.front_face) {
            Color::ZERO
        } else if let Some(t) = &m.textures.emission {
            m.emission * t.color(hit.uv)
        } else {
            m.emission
        }
    }

    /// Completes a BVH hit into a surface description: the one place a hit's shading
    /// frame is made (interpolated normals, then a material's normal or bump map, bent for
    /// the ray by [`shading_normal::bend`]), so every integrator sees the same.
    pub fn surface_hit(&self, ray: &Ray, hit: &Hit) -> SurfaceHit {
        let info = self.prim_info(hit.prim);
        let textures = &self.materials[info.material as usize].textures;
        let map = textures.shading.as_ref();
        let (p, p_error, ng, ns, uv, vertex_color, mapped) = match hit.shape {
            Shape::Sphere(s) => {
                let (p, err, n) = s.surface_point(ray, hit.t);
                // atan2 and acos on every hit are wasted unless a texture reads them.
                let textured = !textures.is_empty();
                let uv = if textured { sphere_uv(n) } else { Vec2::ZERO };
                let mapped = map.and_then(|m| {
                    let (dpdu, dpdv) = shading_normal::sphere_tangents(n, s.radius);
                    shading_normal::perturbed_normal(m, uv, n, dpdu, dpdv, None)
                });
                (
                    p,
                    err,
                    n,
                    mapped.unwrap_or(n),
                    uv,
                    Color::ONE,
                    mapped.is_some(),
                )
            }
            Shape::Triangle(tri) => {
                let (p, mut err) = tri.surface_point(hit.b);
                let ng = tri.cross().normalize_or_zero();
                let placement = self.placements.get(info.instance as usize);
                if let Some(placement) = placement {
                    err += placement.error(p);
                }
                let mesh = &self.meshes[info.mesh as usize];
                // Read only where some per-vertex array below is not empty.
                let idx = mesh
                    .indices
                    .get(info.tri as usize)
                    .copied()
                    .unwrap_or_default();
                let interpolate_n = |v: &[Vec3A]| {
                    (v[idx[0] as usize] * hit.b[0]
                        + v[idx[1] as usize] * hit.b[1]
                        + v[idx[2] as usize] * hit.b[2])
                        .normalize_or_zero()
                };
                let mut ns = if mesh.normals.is_empty() {
                    ng
                } else if let Some(placement) = placement {
                    (placement.normal * interpolate_n(&mesh.normals)).normalize_or_zero()
                } else {
                    interpolate_n(&mesh.normals)
                };
                if ns == Vec3A::ZERO {
                    ns = ng;
                }
                let vertex_color = if mesh.colors.is_empty() {
                    Color::ONE
                } else {
                    let c = |k: usize| mesh.colors[idx[k] as usize];
                    c(0) * hit.b[0] + c(1) * hit.b[1] + c(2) * hit.b[2]
                };
                let uv = self.mesh_uv(info, hit.b);
                let mapped = map.and_then(|m| {
                    let corner_uv = |k: usize| match mesh.uvs.is_empty() {
                        true => uv_without_coordinates(
                            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]][k],
                        ),
                        false => mesh.uvs[idx[k] as usize],
                    };
                    let (dpdu, dpdv) = shading_normal::triangle_tangents(
                        tri.p,
                        [corner_uv(0), corner_uv(1), corner_uv(2)],
                        ng,
                    );
                    let tangent = (!mesh.tangents.is_empty()).then(|| {
                        let t = |k: usize| mesh.tangents[idx[k] as usize];
                        let t = t(0) * hit.b[0] + t(1) * hit.b[1] + t(2) * hit.b[2];
                        // An instance's tangents are in object space; the sign stays.
                        match placement {
                            Some(at) => {
                                let xyz = at.to_world.matrix3 * Vec3A::from(t.truncate());
                                glam::Vec4::from((glam::Vec3::from(xyz), t.w))
                            }
                            None => t,
                        }
                    });
                    shading_normal::perturbed_normal(m, uv, ns, dpdu, dpdv, tangent)
                });
                (
                    p,
                    err,
                    ng,
                    mapped.unwrap_or(ns),
                    uv,
                    vertex_color,
                    mapped.is_some(),
                )
            }
        };
        let front_face = ray.dir.dot(ng) < 0.0;
        let n = if front_face { ng } else { -ng };
        let mut ns = if ns.dot(n) < 0.0 { -ns } else { ns };
        if mapped {
            ns = shading_normal::bend(ns, n, -ray.dir.normalize());
        }
        SurfaceHit {
            t: hit.t,
            p,
            p_error,
            n,
            ns,
            mapped,
            front_face,
            uv,
            vertex_color,
            material: info.material,
            prim: hit.prim,
        }
    }

    fn accel_shape(&self, prim: u32) -> Shape {
        self.accel.shape(prim)
    }
}

/// The light of triangle `tri` (corners `idx` of a mesh with texture coordinates `uvs`),
/// primitive `prim`, of the emissive `material`; none where its area or emission is zero.
/// Its centre weighted by its area is added to `centre` (sum of weighted centres, area).
fn emissive_triangle(
    material: &Material,
    uvs: &[Vec2],
    idx: &[u32; 3],
    tri: Triangle,
    prim: u32,
    centre: (&mut Vec3A, &mut f32),
) -> Option<Light> {
    let area = tri.area();
    let emission = match &material.textures.emission {
        Some(t) => material.emission * mean_over_triangle(t, uvs, idx),
        None => material.emission,
    };
    if area > 0.0 && emission.max_element() > 0.0 {
        *centre.0 += (tri.p[0] + tri.p[1] + tri.p[2]) / 3.0 * area;
        *centre.1 += area;
        Some(Light::Triangle {
            tri,
            emission,
            two_sided: material.two_sided_emission,
            prim,
        })
    } else {
        None
    }
}

impl MeshShading {
    /// The per-vertex data of `mesh` that shading reads.
    fn of(mesh: &crate::desc::MeshDesc) -> MeshShading {
        // Without per-vertex data nothing reads a triangle's corner indices after the build
        // (the hit carries its triangle): 12 bytes per triangle saved on bare meshes.
        let per_vertex =
            !(mesh.normals.is_empty() && mesh.uvs.is_empty() && mesh.colors.is_empty());
        MeshShading {
            indices: if per_vertex {
                mesh.indices.clone()
            } else {
                Vec::new()
            },
            normals: mesh.normals.iter().map(|&n| n.into()).collect(),
            uvs: mesh.uvs.clone(),
            colors: mesh.colors.clone(),
            tangents: mesh.tangents.clone(),
        }
    }
}

/// The instances of a scene, placed: their structure, spans, shading data and lights.
struct Placed {
    set: crate::accel::instances::InstanceSet,
    spans: Vec<PrimSpan>,
    /// Each shared mesh's shading data once; spans index them from 0.
    meshes: Vec<MeshShading>,
    shading: Vec<PlacementShading>,
    triangles: usize,
    /// One past the last instanced primitive.
    prims_end: u32,
}

/// Places the `instanced` objects (material, instance) with primitives numbered from
/// `first`, object after object: each mesh shared by `Arc` gets one tree in object space
/// and one copy of its shading data; emissive instances add their triangles' lights, in
/// world space, to `lights` and `emitters`.
fn place_instances(
    instanced: &[(u32, &crate::desc::InstanceDesc)],
    desc: &SceneDesc,
    first: u32,
    lights: &mut Vec<Light>,
    emitters: &mut Vec<EmitterObject>,
) -> Placed {
    use std::collections::HashMap;
    let mut index_of: HashMap<*const crate::desc::MeshDesc, u32> = HashMap::new();
    let mut trees = Vec::new();
    let mut meshes = Vec::new();
    let mut placements = Vec::new();
    let mut spans = Vec::new();
    let mut shading = Vec::new();
    let mut next = first;
    let mut triangles = 0;
    for &(material_index, instance) in instanced {
        let mesh = &instance.mesh;
        let m = *index_of
            .entry(std::sync::Arc::as_ptr(mesh))
            .or_insert_with(|| {
                let shapes: Vec<Shape> = mesh.triangles().map(Shape::Triangle).collect();
                trees.push(Accel::build(&shapes));
                meshes.push(MeshShading::of(mesh));
                (meshes.len() - 1) as u32
            });
        let material = &desc.materials[material_index as usize];
        let span = PrimSpan {
            first: next,
            material: material_index,
            mesh: m,
            lights: u32::MAX,
            instance: shading.len() as u32,
        };
        if material.is_emissive() {
            let first_light = lights.len();
            let (mut weighted_center, mut total_area) = (Vec3A::ZERO, 0.0f32);
            for (k, (idx, local)) in mesh.indices.iter().zip(mesh.triangles()).enumerate() {
                let tri = Triangle {
                    p: local.p.map(|p| instance.to_world.transform_point3a(p)),
                };
                let prim = next + k as u32;
                let centre = (&mut weighted_center, &mut total_area);
                lights.extend(emissive_triangle(
                    material, &mesh.uvs, idx, tri, prim, centre,
                ));
            }
            if lights.len() > first_light {
                emitters.push(EmitterObject {
                    center: weighted_center / total_area,
                    lights: first_light..lights.len(),
                });
            }
        }
        spans.push(span);
        shading.push(PlacementShading::new(instance.to_world));
        placements.push((m, instance.to_world, next));
        next += mesh.indices.len() as u32;
        triangles += mesh.indices.len();
    }
    Placed {
        set: crate::accel::instances::InstanceSet::new(trees, &placements),
        spans,
        meshes,
        shading,
        triangles,
        prims_end: next,
    }
}
