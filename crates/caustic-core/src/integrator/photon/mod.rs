//! Photon mapping (Jensen, "Global Illumination using Photon Maps", 1996; Christensen,
//! "Faster Photon Map Global Illumination", 1999): an emission pass builds a global, a caustic and a
//! visibility (direct and shadow photon) map once, then each camera ray is rendered with
//! direct light by shadow rays, specular surfaces by tracing, caustics from the caustic map
//! and indirect light by final gathering over irradiance precomputed at photon positions
//! (Christensen 1999). The caustic map's irradiance is precomputed the same way, so that a
//! diffuse camera hit reads its caustic with one nearest-point query instead of a k-nearest
//! search.
//!
//! - [`emit`]: photon tracing (projection maps in [`projection`]).
//! - [`kdtree`]: the flat kd-tree and its k-nearest query.
//! - [`store`]: the 32-byte photon and the irradiance point.
//! - [`estimate`]: radiance and irradiance estimates (disc search, filters).
//! - [`gather`]: the rendering pass.

mod delta_walk;
pub mod emit;
pub mod estimate;
pub mod gather;
pub mod kdtree;
pub mod projection;
pub mod store;
pub mod volume;
mod volume_gather;

use crate::desc::{PhotonFilter, PhotonSettings};
use crate::world::Scene;
use glam::{Vec2, Vec3A};
use kdtree::{KdTree, KnnHeap};
use rayon::prelude::*;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use store::{IrradiancePoint, Photon, PhotonKind};
use volume::VolumeMap;

/// Irradiance is precomputed at every this-many-th photon of the global map.
pub const IRRADIANCE_STRIDE: usize = 4;
/// The squared search radius of an irradiance precomputation starts at this many times the
/// previous point's. On cornell-spheres' pass, interleaved runs: 0.50 s with the full
/// radius, 0.36 s with 1.5. Single runs of other factors (noisy): 1.3 to 2 about 0.34 to
/// 0.43 s; 1.0 about 0.52 s, its searches failing and repeated too often.
const GUESS_GROWTH: f32 = 1.5;
/// Caustic irradiance is precomputed at every this-many-th photon of the caustic map.
pub const CAUSTIC_IRRADIANCE_STRIDE: usize = 4;
/// Area cells per side of a light's projection map.
pub const PROJECTION_AREA_CELLS: u32 = 8;
/// Direction cells per side of a light's projection map.
pub const PROJECTION_DIR_CELLS: u32 = 64;

/// Counts and timings of the photon pass.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhotonStats {
    /// Photons emitted for the global map.
    pub global_emitted: u64,
    /// Photons emitted for the caustic map.
    pub caustic_emitted: u64,
    /// Share of the lights' power aimed at specular objects (power-weighted over lights).
    pub caustic_fraction: f64,
    /// Time spent tracing photons.
    pub emit_time: Duration,
    /// Time spent building the kd-trees.
    pub build_time: Duration,
    /// Time spent precomputing irradiance (global and caustic).
    pub irradiance_time: Duration,
}

/// The photon maps of a scene.
#[derive(Debug, Clone, Default)]
pub struct PhotonMaps {
    /// Photons after at least one bounce, at non-delta surfaces.
    pub global: KdTree<Photon>,
    /// Photons after one or more specular bounces.
    pub caustic: KdTree<Photon>,
    /// Direct photons (first hits of the lights' photons) and, with `shadow_photons` set,
    /// shadow photons (behind first hits).
    pub visibility: KdTree<Photon>,
    /// Irradiance precomputed at every [`IRRADIANCE_STRIDE`]-th global photon.
    pub irradiance: KdTree<IrradiancePoint>,
    /// Caustic irradiance (with the caustic filter) precomputed at every
    /// [`CAUSTIC_IRRADIANCE_STRIDE`]-th caustic photon.
    pub caustic_irradiance: KdTree<IrradiancePoint>,
    /// Photons where global photons scattered in media after a bounce or a scattering
    /// (Jensen & Christensen 1998; direct in-scattering is sampled from the lights).
    pub volume: VolumeMap,
    /// Photons where caustic photons first scattered in media (light, specular+, medium).
    pub volume_caustic: VolumeMap,
    /// Largest search radius in the global map (and for irradiance points).
    pub global_radius: f32,
    /// Largest search radius in the caustic map.
    pub caustic_radius: f32,
    /// Counts and timings.
    pub stats: PhotonStats,
}

impl PhotonMaps {
    /// Traces the photons of `scene` and builds the maps (on every rayon thread; the result
    /// depends only on the scene, the settings and `seed`).
    pub fn build(scene: &Scene, settings: &PhotonSettings, seed: u64) -> PhotonMaps {
        let never = AtomicBool::new(false);
        PhotonMaps::build_until(scene, settings, seed, &never)
            .expect("a photon pass that is never stopped completes")
    }

    /// [`PhotonMaps::build`], abandoned (`None`) once `stop` becomes true. The flag is
    /// watched by every chunk of the emission and every piece of the irradiance
    /// precomputation, and between the stages, so that an interrupt ends the pass within
    /// a fraction of a second (one kd-tree build at most), as it ends a render pass.
    pub fn build_until(
        scene: &Scene,
        settings: &PhotonSettings,
        seed: u64,
        stop: &AtomicBool,
    ) -> Option<PhotonMaps> {
        let stopped = || stop.load(Ordering::Relaxed);
        let start = Instant::now();
        let emitted = emit::emit_until(
            scene,
            seed,
            (
                settings.global_photons as u64,
                settings.caustic_photons as u64,
            ),
            PROJECTION_AREA_CELLS,
            PROJECTION_DIR_CELLS,
            settings.shadow_photons,
            stop,
        )?;
        let emit_time = start.elapsed();
        let diagonal = scene
            .stats()
            .bounds
            .diagonal_length()
            .max(f32::MIN_POSITIVE);
        let global_radius = settings.global_radius.unwrap_or(diagonal / 10.0);
        let caustic_radius = settings.caustic_radius.unwrap_or(diagonal / 50.0);
        let volume_radius = settings.volume.radius.unwrap_or(diagonal / 20.0);
        let volume_k = settings.volume.k as usize;
        let start = Instant::now();
        let ((global, (caustic, visibility)), (volume, volume_caustic)) = rayon::join(
            || {
                rayon::join(
                    || KdTree::build(emitted.global),
                    || {
                        rayon::join(
                            || KdTree::build(emitted.caustic),
                            || KdTree::build(emitted.visibility),
                        )
                    },
                )
            },
            || {
                rayon::join(
                    || VolumeMap::build(emitted.volume, volume_k, volume_radius),
                    || VolumeMap::build(emitted.volume_caustic, volume_k, volume_radius),
                )
            },
        );
        let build_time = start.elapsed();
        if stopped() {
            return None;
        }
        let start = Instant::now();
        let (irradiance, caustic_irradiance) = rayon::join(
            || {
                let k = settings.global_k as usize;
                precompute_irradiance(
                    scene,
                    &global,
                    k,
                    global_radius,
                    IRRADIANCE_STRIDE,
                    PhotonFilter::Box,
                    stop,
                )
            },
            || {
                let k = settings.caustic_k as usize;
                let stride = CAUSTIC_IRRADIANCE_STRIDE;
                let filter = settings.filter;
                precompute_irradiance(scene, &caustic, k, caustic_radius, stride, filter, stop)
            },
        );
        let (irradiance, caustic_irradiance) = (irradiance?, caustic_irradiance?);
        let irradiance_time = start.elapsed();
        let total_power: f64 = scene
            .lights
            .iter()
            .map(|l| l.power().element_sum() as f64)
            .sum();
        let aimed: f64 = scene
            .lights
            .iter()
            .zip(&emitted.caustic_fraction)
            .map(|(l, f)| l.power().element_sum() as f64 * f)
            .sum();
        Some(PhotonMaps {
            global,
            caustic,
            visibility,
            irradiance,
            caustic_irradiance,
            volume,
            volume_caustic,
            global_radius,
            caustic_radius,
            stats: PhotonStats {
                global_emitted: emitted.global_emitted.iter().sum(),
                caustic_emitted: emitted.caustic_emitted.iter().sum(),
                caustic_fraction: if total_power > 0.0 {
                    aimed / total_power
                } else {
                    0.0
                },
                emit_time,
                build_time,
                irradiance_time,
            },
        })
    }

    /// Bytes the photon pass of `settings` needs at least, before anything is traced, to
    /// refuse a request that cannot fit ([`PhotonMaps::memory_bytes`] is what the maps
    /// take once built). Every emitted global photon is counted as one direct and one
    /// global photon (what a closed scene of moderate albedo stores; brighter ones store
    /// more, one per bounce), plus one shadow photon with `shadow_photons` (up to 8 are
    /// stored), every caustic photon as one, all twice (the per-chunk lists and the map
    /// they are gathered into exist together), plus the irradiance points. Volume photons
    /// are not counted: a photon stores one at each scattering in a medium, as many as the
    /// medium's albedo and depth make (a few per photon in thin fog).
    pub fn estimated_bytes(settings: &PhotonSettings) -> u64 {
        let global = settings.global_photons as u64;
        let caustic = settings.caustic_photons as u64;
        let per_global = 2 + settings.shadow_photons as u64;
        let photons = 2 * (global * per_global + caustic);
        let points = global / IRRADIANCE_STRIDE as u64 + caustic / CAUSTIC_IRRADIANCE_STRIDE as u64;
        photons * std::mem::size_of::<Photon>() as u64
            + points * std::mem::size_of::<IrradiancePoint>() as u64
    }

    /// Bytes the maps take.
    pub fn memory_bytes(&self) -> usize {
        (self.global.len() + self.caustic.len() + self.visibility.len())
            * std::mem::size_of::<Photon>()
            + (self.volume.len() + self.volume_caustic.len())
                * (std::mem::size_of::<volume::VolumePhoton>() + 32)
            + (self.irradiance.len() + self.caustic_irradiance.len())
                * std::mem::size_of::<IrradiancePoint>()
    }
}

/// Points per piece of work of [`precompute_irradiance`].
const IRRADIANCE_CHUNK: usize = 256;

/// Irradiance at every `stride`-th photon of `map`, from its `k` nearest weighted by
/// `filter`.
///
/// The points are computed in fixed pieces of [`IRRADIANCE_CHUNK`], each in order from a
/// full-radius search: what a point's search starts from never depends on how rayon shares
/// the pieces out, so the result is the same on any number of threads.
/// `None` when `stop` became true (each piece looks at it before it starts).
fn precompute_irradiance(
    scene: &Scene,
    map: &KdTree<Photon>,
    k: usize,
    max_radius: f32,
    stride: usize,
    filter: PhotonFilter,
    stop: &AtomicBool,
) -> Option<KdTree<IrradiancePoint>> {
    let max_r2 = max_radius * max_radius;
    // Pieces of whole strides, so that taking every stride-th photon of each piece takes
    // every stride-th photon of the map.
    let pieces = map.items().par_chunks(IRRADIANCE_CHUNK * stride);
    let points: Vec<IrradiancePoint> = pieces
        .flat_map_iter(|piece| {
            // Once stopped, the pieces not yet started are left empty.
            let piece = if stop.load(Ordering::Relaxed) {
                &piece[..0]
            } else {
                piece
            };
            let mut heap = KnnHeap::new(k.max(1));
            let mut last_r2 = max_r2;
            piece.iter().step_by(stride).map(move |ph| {
                let n = ph.normal().normalize();
                // The points come in tree order, each near the last: a search limited to
                // a little more than the last one's disc finds the same k nearest (when it
                // finds k) and prunes far more while its heap fills; else it is made again
                // in full.
                let guess = (GUESS_GROWTH * last_r2).min(max_r2);
                let mut estimate =
                    estimate::irradiance(scene, map, &mut heap, ph.pos(), n, guess, filter);
                if !heap.is_full() && guess < max_r2 {
                    estimate =
                        estimate::irradiance(scene, map, &mut heap, ph.pos(), n, max_r2, filter);
                }
                last_r2 = if heap.is_full() {
                    heap.radius2()
                } else {
                    max_r2
                };
                let (e, r) = estimate;
                IrradiancePoint::new(ph.pos(), e, r, n)
            })
        })
        .collect();
    if stop.load(Ordering::Relaxed) {
        return None;
    }
    Some(KdTree::build(points))
}

/// The photon-mapping integrator: its settings and the maps built for one scene.
#[derive(Debug, Clone)]
pub struct PhotonMapper {
    /// Settings.
    pub settings: PhotonSettings,
    maps: Arc<PhotonMaps>,
}

impl PhotonMapper {
    /// Traces the photons of `scene` (seeded by the scene's seed) and builds the maps,
    /// volume photon maps included where the scene has participating media.
    pub fn new(scene: &Scene, settings: &PhotonSettings) -> Self {
        let never = AtomicBool::new(false);
        PhotonMapper::new_until(scene, settings, &never)
            .expect("a photon pass that is never stopped completes")
    }

    /// [`PhotonMapper::new`], abandoned (`None`) once `stop` becomes true
    /// ([`PhotonMaps::build_until`]).
    pub fn new_until(scene: &Scene, settings: &PhotonSettings, stop: &AtomicBool) -> Option<Self> {
        let maps = PhotonMaps::build_until(scene, settings, scene.render.seed, stop)?;
        Some(PhotonMapper {
            settings: settings.clone(),
            maps: Arc::new(maps),
        })
    }

    /// The maps.
    pub fn maps(&self) -> &PhotonMaps {
        &self.maps
    }
}

/// The stored photons drawn over a black image as `scene.camera` sees them (as in Jensen
/// 1996's pictures of photon maps): global and direct photons white, shadow photons red, caustic photons cyan,
/// each as one pixel where it is visible from the camera. Linear RGB, row-major, `width` x
/// `height` (the camera's aspect ratio is kept by scaling its film).
///
/// Of a map with more than `max_per_map` photons only every n-th is drawn (in the kd-tree's
/// order, which keeps near photons together, so the thinning is even over the surfaces):
/// a million caustic photons would paint every pixel. Returns the image and the share of
/// each map drawn (global, caustic, visibility).
pub fn draw_photons(
    scene: &Scene,
    maps: &PhotonMaps,
    width: u32,
    height: u32,
    max_per_map: usize,
) -> (Vec<f32>, [f64; 3]) {
    let mut image = vec![0.0f32; width as usize * height as usize * 3];
    let stride = |map: &KdTree<Photon>| map.len().div_ceil(max_per_map.max(1)).max(1);
    let drawn = [&maps.global, &maps.caustic, &maps.visibility].map(|m| 1.0 / stride(m) as f64);
    let Some(projector) = Projector::new(scene) else {
        return (image, drawn);
    };
    let layers: [(&KdTree<Photon>, [f32; 3], Option<PhotonKind>); 4] = [
        (&maps.visibility, [1.0, 1.0, 1.0], Some(PhotonKind::Direct)),
        (&maps.global, [1.0, 1.0, 1.0], None),
        (&maps.visibility, [1.0, 0.1, 0.1], Some(PhotonKind::Shadow)),
        (&maps.caustic, [0.1, 0.8, 1.0], None),
    ];
    let sx = width as f32 / scene.camera.width() as f32;
    let sy = height as f32 / scene.camera.height() as f32;
    for (map, color, kind) in layers {
        let pixels: Vec<Option<usize>> = map
            .items()
            .par_iter()
            .step_by(stride(map))
            .map(|ph| {
                if kind.is_some_and(|k| ph.kind() != k) {
                    return None;
                }
                let film = projector.project(scene, ph.pos(), ph.normal())?;
                let (x, y) = ((film.x * sx) as i64, (film.y * sy) as i64);
                if x < 0 || y < 0 || x >= width as i64 || y >= height as i64 {
                    return None;
                }
                Some((y as usize * width as usize + x as usize) * 3)
            })
            .collect();
        for i in pixels.into_iter().flatten() {
            image[i..i + 3].copy_from_slice(&color);
        }
    }
    (image, drawn)
}

/// Draws the volume photons over `image` (as [`draw_photons`] makes it): the volume map's
/// orange, the volume caustic map's magenta, each as one pixel where the camera sees its
/// point through nothing but media and invisible boundaries, at most `max_per_map` a map.
/// Returns the share of each map drawn (volume, volume caustic).
pub fn draw_volume_photons(
    scene: &Scene,
    maps: &PhotonMaps,
    image: &mut [f32],
    width: u32,
    height: u32,
    max_per_map: usize,
) -> [f64; 2] {
    let stride = |n: usize| n.div_ceil(max_per_map.max(1)).max(1);
    let (volume, caustic) = (maps.volume.items(), maps.volume_caustic.items());
    let drawn = [volume, caustic].map(|m| 1.0 / stride(m.len()) as f64);
    let Some(projector) = Projector::new(scene) else {
        return drawn;
    };
    let sx = width as f32 / scene.camera.width() as f32;
    let sy = height as f32 / scene.camera.height() as f32;
    for (photons, color) in [(volume, [1.0, 0.55, 0.1]), (caustic, [1.0, 0.2, 0.9])] {
        let pixels: Vec<Option<usize>> = photons
            .par_iter()
            .step_by(stride(photons.len()))
            .map(|ph| {
                let film = projector.project_in_media(scene, ph.pos())?;
                let (x, y) = ((film.x * sx) as i64, (film.y * sy) as i64);
                if x < 0 || y < 0 || x >= width as i64 || y >= height as i64 {
                    return None;
                }
                Some((y as usize * width as usize + x as usize) * 3)
            })
            .collect();
        for i in pixels.into_iter().flatten() {
            if let Some(px) = image.get_mut(i..i + 3) {
                px.copy_from_slice(&color);
            }
        }
    }
    drawn
}

/// Projects world points onto the film of a scene's camera (through the lens centre),
/// recovered from the camera's own rays.
struct Projector {
    eye: Vec3A,
    forward: Vec3A,
    right: Vec3A,
    down: Vec3A,
    center: Vec2,
}

impl Projector {
    fn new(scene: &Scene) -> Option<Self> {
        let cam = &scene.camera;
        let lens = Vec2::splat(0.5);
        let center = Vec2::new(cam.width() as f32, cam.height() as f32) * 0.5;
        let r0 = cam.generate_ray(center, lens);
        let rx = cam.generate_ray(center + Vec2::X, lens);
        let ry = cam.generate_ray(center + Vec2::Y, lens);
        let forward = r0.dir.normalize();
        // The pinhole ray through film point c + d is along forward + d.x right + d.y down.
        let right = rx.dir / rx.dir.dot(forward) - forward;
        let down = ry.dir / ry.dir.dot(forward) - forward;
        if right.length_squared() == 0.0 || down.length_squared() == 0.0 {
            return None;
        }
        Some(Projector {
            eye: r0.origin,
            forward,
            right,
            down,
            center,
        })
    }

    /// Film position of `p` if the camera sees it (nothing in between, facing the camera).
    fn project(&self, scene: &Scene, p: Vec3A, n: Vec3A) -> Option<Vec2> {
        let v = p - self.eye;
        if v.dot(n) >= 0.0 {
            return None;
        }
        let film = self.film(p)?;
        let mut ray = crate::geometry::Ray::new(self.eye, v);
        ray.t_max = 1.0 - 1e-3;
        (!scene.occluded(&ray)).then_some(film)
    }

    /// Film position of the point `p` in a medium if the camera sees it through media and
    /// invisible boundaries only.
    fn project_in_media(&self, scene: &Scene, p: Vec3A) -> Option<Vec2> {
        let film = self.film(p)?;
        let mut ray = crate::geometry::Ray::new(self.eye, p - self.eye);
        ray.t_max = 1.0 - 1e-3;
        // Through clear media: only whether a surface blocks the way matters here.
        let tr = scene.transmittance(&ray, None, &mut || 0.5);
        (tr != crate::Color::ZERO).then_some(film)
    }

    /// Film position of `p` in front of the camera.
    fn film(&self, p: Vec3A) -> Option<Vec2> {
        let v = p - self.eye;
        let depth = v.dot(self.forward);
        if depth <= 0.0 {
            return None;
        }
        let q = v / depth - self.forward;
        let film = self.center
            + Vec2::new(
                q.dot(self.right) / self.right.length_squared(),
                q.dot(self.down) / self.down.length_squared(),
            );
        Some(film)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Color;

    /// The precomputation's shortened first searches find what a search to the full radius
    /// finds, at every irradiance point of both maps.
    #[test]
    fn precomputed_irradiance_equals_a_full_search() {
        let mut desc = crate::formats::builtin::cornell_spheres();
        desc.render.photon.global_photons = 20_000;
        desc.render.photon.caustic_photons = 20_000;
        let scene = Scene::build(&desc);
        let settings = &desc.render.photon;
        let maps = PhotonMaps::build(&scene, settings, 7);
        let cases = [
            (
                &maps.irradiance,
                &maps.global,
                settings.global_k,
                maps.global_radius,
                PhotonFilter::Box,
            ),
            (
                &maps.caustic_irradiance,
                &maps.caustic,
                settings.caustic_k,
                maps.caustic_radius,
                settings.filter,
            ),
        ];
        for (points, map, k, radius, filter) in cases {
            assert!(points.len() > 1000, "{} points", points.len());
            let mut heap = KnnHeap::new(k as usize);
            for ip in points.items() {
                let (p, n) = (Vec3A::from(ip.position), ip.normal());
                let (e, r) =
                    estimate::irradiance(&scene, map, &mut heap, p, n, radius * radius, filter);
                let got = Color::from(ip.irradiance);
                assert!(
                    (got - e).abs().max_element() <= 1e-5 * e.max_element()
                        && (ip.radius - r).abs() <= 1e-6 * r,
                    "at {p}: precomputed {got} r {}, full search {e} r {r}",
                    ip.radius
                );
            }
        }
    }
}
