//! Feature buffers: each camera sample's first hit, for every integrator alike.
//!
//! Every integrator starts a pixel's sample `s` from the same camera ray
//! ([`camera_ray`]: the sampler of `(seed, pixel, s)`, its jitter, then its lens sample), so
//! one pass here, before the integrator's, serves them all: it traces that ray to its first
//! surface (through invisible medium boundaries) and reads, at the hit, what Intel Open
//! Image Denoise asks of its auxiliary images (OIDN documentation, "RT" filter, `albedo`
//! and `normal`):
//!
//! - **albedo**: the BSDF's reflectance at the hit, textures and vertex colours included
//!   ([`Scene::bsdf_at`]): a diffuse surface's albedo, a plastic's `kd + ks`, a mirror's
//!   or a metal's tint, and 1 for glass and rough dielectrics (OIDN: "The albedo for
//!   dielectric surfaces (e.g. glass) should be either 1 or [...] the Fresnel blend of the
//!   reflected and transmitted albedos"; for metals "if these are constant [...] the albedo
//!   can be simply 1 as well"). Delta surfaces are *not* followed to what they show: the
//!   first hit only, so that the buffers cost one ray per sample and carry no noise of
//!   their own.
//! - **normal**: the hit's shading normal (normal maps and interpolation included) in
//!   world space, turned to face the camera (OIDN: "shading normals [...] either in
//!   world-space or view-space").
//! - **depth**: the hit's distance along the camera's optical axis (planar depth, as
//!   Cycles' Z pass and the OpenEXR `Z` channel of compositing tools).
//!
//! A sample that leaves the scene adds zero albedo and normal and no depth
//! ([`FeatureSample::BACKGROUND`]); media along the ray are ignored.

use crate::Color;
use crate::film::features::{FeatureSample, FeatureTile};
use crate::geometry::{Ray, spawn_ray};
use crate::material::Bsdf;
use crate::sampling::Sampler;
use crate::world::{MAX_CROSSINGS, Scene};
use glam::Vec2;

/// The camera ray of pixel `(x, y)`'s sample `s` and the sampler after it, as every
/// integrator draws them: the pixel jitter first, then the lens sample where the camera
/// has a lens.
#[inline(always)]
pub fn camera_ray(scene: &Scene, seed: u64, spp: u32, x: u32, y: u32, s: u32) -> (Ray, Sampler) {
    let pixel_index = y as u64 * scene.camera.width() as u64 + x as u64;
    let mut sampler = Sampler::new(seed, pixel_index, s, spp);
    let jitter = sampler.pixel_jitter();
    let lens = if scene.camera.has_lens() {
        let [u, v, _, _] = sampler.next_4d();
        Vec2::new(u, v)
    } else {
        Vec2::ZERO
    };
    let ray = scene
        .camera
        .generate_ray(Vec2::new(x as f32, y as f32) + jitter, lens);
    (ray, sampler)
}

/// The reflectance a denoiser's albedo image takes for `bsdf` (see the module
/// documentation), in [0, 1] per channel.
pub fn albedo_of(bsdf: &Bsdf) -> Color {
    let a = match bsdf {
        Bsdf::Diffuse { albedo } => *albedo,
        Bsdf::Plastic { kd, ks, .. } => *kd + *ks,
        Bsdf::Reflective { tint, .. } => *tint,
        Bsdf::Conductor(c) => c.tint,
        Bsdf::Transmissive { .. } | Bsdf::RoughDielectric { .. } => Color::ONE,
    };
    a.clamp(Color::ZERO, Color::ONE)
}

/// What camera ray `ray` sees first, and the rays it traced.
pub fn first_hit(scene: &Scene, ray: &Ray) -> (FeatureSample, u64) {
    let mut ray = *ray;
    let mut rays = 0;
    let mut crossings = 0;
    loop {
        rays += 1;
        let Some(hit) = scene.intersect(&ray) else {
            return (FeatureSample::BACKGROUND, rays);
        };
        let material = scene.material(&hit);
        if material.boundary {
            crossings += 1;
            if crossings > MAX_CROSSINGS {
                return (FeatureSample::BACKGROUND, rays);
            }
            ray = spawn_ray(hit.p, hit.p_error, hit.n, ray.dir);
            continue;
        }
        let camera = &scene.camera;
        let depth = (hit.p - camera.position()).dot(camera.forward());
        let sample = FeatureSample {
            albedo: albedo_of(&scene.bsdf_at(&hit)),
            normal: hit.ns.to_array(),
            depth: Some(depth.max(0.0)),
        };
        return (sample, rays);
    }
}

/// The feature sums of samples `samples` of every pixel of `tile` (a tile of the film's
/// pixels, as [`FeatureTile::new`] makes it), in sample order; returns the rays traced.
pub fn render_feature_tile(
    scene: &Scene,
    seed: u64,
    spp: u32,
    samples: std::ops::Range<u32>,
    tile: &mut FeatureTile,
    pixels: impl Iterator<Item = (u32, u32)>,
) -> u64 {
    let mut rays = 0;
    for (x, y) in pixels {
        for s in samples.clone() {
            let (ray, _) = camera_ray(scene, seed, spp, x, y, s);
            let (sample, n) = first_hit(scene, &ray);
            rays += n;
            tile.add(x, y, &sample);
        }
    }
    rays
}
