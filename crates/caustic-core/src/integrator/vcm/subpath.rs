//! Light subpaths: emission from a light chosen by power (the environment map too: a
//! direction from the map, then a point of a disc of the scene's radius across it), a
//! random walk in importance transport, the vertices that camera subpaths connect to and
//! merge with, and light tracing (each vertex connected to a point of the camera's lens, or
//! its pinhole, and splatted where it lands on the film).

use super::media::{Scatterer, Step, next_vertex, visibility};
use super::mis::{MisFactors, SubpathMis, weight_light_tracing};
use super::{Vcm, survival_weight};
use crate::Color;
use crate::geometry::{Ray, spawn_ray, spawn_ray_to};
use crate::integrator::TraceStats;
use crate::light::Light;
use crate::material::{Bsdf, TransportMode};
use crate::medium::HenyeyGreenstein;
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// A vertex of a light subpath at a surface that is not purely specular, or in a medium.
#[derive(Debug, Clone, Copy)]
pub struct LightVertex {
    /// Where it is (in a medium: a point without normal, see `vcm::media`).
    pub hit: SurfaceHit,
    /// The BSDF there (unused in a medium).
    pub bsdf: Bsdf,
    /// The phase function, at a vertex in a medium.
    pub phase: Option<HenyeyGreenstein>,
    /// The medium the light arrived in.
    pub medium: Option<u32>,
    /// Unit direction towards the previous vertex (where the light came from).
    pub w_light: Vec3A,
    /// Throughput: the power the subpath carries here, over its density.
    pub beta: Color,
    /// Segments from the light to here.
    pub length: u32,
    /// The MIS quantities here.
    pub mis: SubpathMis,
}

impl LightVertex {
    /// What scatters here.
    #[inline]
    pub(super) fn scatterer(&self) -> Scatterer<'_> {
        Scatterer {
            hit: &self.hit,
            bsdf: &self.bsdf,
            phase: self.phase,
        }
    }
}

/// f at `hit` for light leaving towards `wo` that arrived from `wi` (radiance) or
/// the adjoint (importance), with the shading normal on the side of `wo`.
#[inline]
pub fn eval_at(bsdf: &Bsdf, hit: &SurfaceHit, wo: Vec3A, wi: Vec3A, mode: TransportMode) -> Color {
    // Through a mapped normal, nothing reaches the other side of the geometric surface.
    if !(hit.keeps_side(wo) && hit.keeps_side(wi)) {
        return Color::ZERO;
    }
    let (ns, ng, front) = side_of(hit, wo);
    bsdf.eval_mode(wo, wi, ns, ng, front, mode)
}

/// The solid-angle density with which a walk in `mode` that arrived along `wo` samples
/// `wi` at `hit`.
#[inline]
pub fn pdf_at(bsdf: &Bsdf, hit: &SurfaceHit, wo: Vec3A, wi: Vec3A, mode: TransportMode) -> f32 {
    let (ns, _, front) = side_of(hit, wo);
    bsdf.pdf_mode(wo, wi, ns, front, mode)
}

/// The shading and geometric normals on the side of `w`, and whether that is the
/// surface's outside.
#[inline]
fn side_of(hit: &SurfaceHit, w: Vec3A) -> (Vec3A, Vec3A, bool) {
    if w.dot(hit.n) >= 0.0 {
        (hit.ns, hit.n, hit.front_face)
    } else {
        (-hit.ns, -hit.n, !hit.front_face)
    }
}

/// What light `light` emits at its point `point` in direction `dir`: radiance for an
/// emissive surface (with its emission texture), intensity for a point or spot light,
/// irradiance for a directional light, the map's radiance arriving along `-dir` for the
/// environment.
#[inline]
pub fn emitted(scene: &Scene, index: usize, point: Vec3A, dir: Vec3A) -> Color {
    match &scene.lights[index] {
        Light::Triangle { emission, .. } => *emission * scene.emission_scale(index, point),
        Light::Sphere { emission, .. } => *emission,
        Light::Directional { irradiance, .. } => *irradiance,
        Light::Environment { map, .. } => map.radiance(-dir),
        l => l.intensity_towards(dir),
    }
}

/// A splat of light tracing: the film pixel (row-major) and its contribution.
pub type Splat = (u32, Color);

/// Traces light subpath number `path` of the pass (its numbers from `sampler`):
/// appends its vertices to `vertices` and the light-tracing contributions to `splats`.
pub(super) fn trace_light_path(
    vcm: &Vcm,
    scene: &Scene,
    f: &MisFactors,
    sampler: &mut Sampler,
    vertices: &mut Vec<LightVertex>,
    splats: &mut Vec<Splat>,
    stats: &mut TraceStats,
) {
    let [u_light, ua, ub, _] = sampler.next_4d();
    let [uc, ud, _, _] = sampler.next_4d();
    let Some((index, pick)) = scene.light_sampler.choose(u_light) else {
        return;
    };
    let light = &scene.lights[index];
    let e = light.sample_le(Vec2::new(ua, ub), Vec2::new(uc, ud));
    let (pdf_pos, pdf_dir) = light.pdf_le(e.normal, e.dir);
    let emission_pdf_w = pick * pdf_pos * pdf_dir;
    let area = !light.is_delta();
    let cos_light = if area { e.normal.dot(e.dir).abs() } else { 1.0 };
    if emission_pdf_w <= 0.0 || cos_light <= 0.0 {
        return;
    }
    let mut beta = emitted(scene, index, e.point, e.dir) * (cos_light / emission_pdf_w);
    // The light vertex of the environment is at infinity: light sampling picks its
    // direction, of solid-angle density pick * pdf_map, whatever the first hit (Georgiev's
    // tech. report, infinite lights: dVCM = directPdfW / emissionPdfW, and no distance on
    // the first segment). Other area lights: the direct-sampling density depends on the
    // first hit (cone sampling of spheres), so dVCM is set there.
    let environment = matches!(light, Light::Environment { .. });
    let direct_pdf = if environment { pick * pdf_dir } else { pick };
    let mut mis = SubpathMis::light(emission_pdf_w, direct_pdf, cos_light, light.is_delta(), f);
    let finite = !matches!(light, Light::Directional { .. } | Light::Environment { .. });
    let mut ray = if area {
        spawn_ray(e.point, e.point_error, e.normal, e.dir)
    } else {
        Ray::new(e.point, e.dir)
    };
    let max_length = vcm.max_depth.map_or(u32::MAX, |d| d.saturating_add(1));
    let mut length = 0u32;
    let mut prev = e.point;
    // Photons leave the lights in the scene's medium.
    let mut medium = scene.medium;
    loop {
        stats.rays += 1;
        let (hit, bsdf, phase, flight) =
            match next_vertex(scene, &ray, &mut medium, &mut beta, sampler, stats) {
                Step::Escaped => return, // light leaving the scene reaches no camera
                Step::Surface(hit, bsdf) => (hit, bsdf, None, Color::ONE),
                Step::Medium(hit, m, weight) => (
                    hit,
                    Bsdf::BLACK,
                    Some(scene.media[m as usize].phase()),
                    weight,
                ),
            };
        length += 1;
        let w_light = -ray.dir.normalize();
        let dist2 = (hit.p - prev).length_squared();
        if length == 1 && area && !environment {
            let direct_pdf_a =
                pick * light.pdf_li(hit.p, e.point, e.normal) * cos_light / dist2.max(1e-30);
            mis.d_vcm = super::mis::mis(direct_pdf_a / emission_pdf_w);
        }
        if phase.is_some() {
            mis.hit_medium(dist2, length > 1 || finite);
        } else {
            mis.hit(dist2, w_light.dot(hit.n).abs(), length > 1 || finite);
        }
        let ends = match phase {
            Some(_) => beta == Color::ZERO, // absorbed
            None => bsdf.is_black(),
        };
        if ends {
            return;
        }
        if phase.is_some() || !bsdf.is_delta() {
            let v = LightVertex {
                hit,
                bsdf,
                phase,
                medium,
                w_light,
                beta,
                length,
                mis,
            };
            // Light tracing makes paths one segment longer.
            if length < max_length {
                splat_to_camera(vcm, scene, f, &v, splats, sampler, stats);
            }
            vertices.push(v);
        }
        // Connections add at least two segments: no use going further.
        if length + 1 >= max_length {
            return;
        }
        let u = sampler.next_4d();
        let walk = Walk {
            mode: TransportMode::Importance,
            length,
        };
        let at = Scatterer {
            hit: &hit,
            bsdf: &bsdf,
            phase,
        };
        let Some(next) = walk.scatter(vcm, f, &at, w_light, flight, u, &mut mis, &mut beta) else {
            return;
        };
        if phase.is_none() && next.dir.dot(hit.n) < 0.0 {
            medium = scene.medium_across(scene.material(&hit), &hit, medium);
        }
        prev = hit.p;
        ray = next;
    }
}

/// A subpath's walk: its transport (importance from a light, radiance from the camera)
/// and its vertices so far.
pub(super) struct Walk {
    /// How it transports light.
    pub mode: TransportMode,
    /// Vertices so far (for Russian roulette).
    pub length: u32,
}

impl Walk {
    /// Continues the walk from the vertex `at`, reached along `w` (unit, away from the
    /// vertex), by a BSDF (or phase-function) sample with the numbers `[u_lobe, ux, uy,
    /// u_rr]`: the subpath's MIS quantities scatter (the reverse density is the other
    /// walk's), `beta` takes the sample's weight and then Russian roulette's, on the
    /// sample's weight times `flight` (the free flight's weight that led to a medium
    /// vertex, one at a surface). The next ray, or `None` where the path ends.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn scatter(
        &self,
        vcm: &Vcm,
        f: &MisFactors,
        at: &Scatterer,
        w: Vec3A,
        flight: Color,
        [u_lobe, ux, uy, u_rr]: [f32; 4],
        mis: &mut SubpathMis,
        beta: &mut Color,
    ) -> Option<Ray> {
        let u = Vec2::new(ux, uy);
        let hit = at.hit;
        if let Some(phase) = at.phase {
            // The phase function is symmetric: the reverse density is the forward one.
            let ps = phase.sample(-w, u);
            if ps.pdf <= 0.0 {
                return None;
            }
            mis.scatter(1.0, ps.pdf, ps.pdf, false, f);
            *beta *= ps.weight;
            *beta *= survival_weight(vcm, flight * ps.weight, self.length, u_rr)?;
            return Some(Ray::new(hit.p, ps.wi));
        }
        let bsdf = at.bsdf;
        let bs = hit.sample_bsdf_mode(bsdf, w, u_lobe, u, self.mode)?;
        if bs.weight == Color::ZERO || bs.pdf <= 0.0 {
            return None;
        }
        let reverse = match self.mode {
            TransportMode::Importance => TransportMode::Radiance,
            TransportMode::Radiance => TransportMode::Importance,
        };
        let pdf_rev = if bs.delta {
            bs.pdf
        } else {
            pdf_at(bsdf, hit, bs.wi, w, reverse)
        };
        mis.scatter(bs.wi.dot(hit.n).abs(), bs.pdf, pdf_rev, bs.delta, f);
        *beta *= bs.weight;
        *beta *= survival_weight(vcm, bs.weight, self.length, u_rr)?;
        Some(spawn_ray(hit.p, hit.p_error, hit.n, bs.wi))
    }
}

/// Light tracing (the strategy with one camera vertex): the vertex `v` connected to the
/// pinhole, or to a point of the thin lens drawn uniformly (pbrt-v3's
/// `PerspectiveCamera::Sample_Wi`), splatted at the pixel it projects to, MIS-weighted
/// against the other strategies (Georgiev 2012, sec. 5; Veach 1997, sec. 10.2). With a
/// lens the contribution and the weight are the pinhole's taken from the lens point: We
/// of the lens, 1 / (A_pixel A_lens cos^4), over the point's area density 1 / A_lens,
/// leaves the pinhole's `pixel_pdf_w / cos`, and every strategy picks the lens point with
/// the same density, which cancels in the weights.
fn splat_to_camera(
    vcm: &Vcm,
    scene: &Scene,
    f: &MisFactors,
    v: &LightVertex,
    splats: &mut Vec<Splat>,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) {
    let camera = &scene.camera;
    // (A pinhole draws no number: its renders stay as they were.)
    let eye = if camera.has_lens() {
        camera.lens_point(sampler.next_2d())
    } else {
        camera.position()
    };
    let Some(film) = camera.project_from_lens(eye, v.hit.p) else {
        return;
    };
    let to_camera = eye - v.hit.p;
    let dist2 = to_camera.length_squared();
    if dist2 <= 0.0 {
        return;
    }
    let d = to_camera / dist2.sqrt();
    let at = v.scatterer();
    let fl = at.f(v.w_light, d, TransportMode::Importance);
    if fl == Color::ZERO {
        return;
    }
    let camera_pdf_w = camera.pixel_pdf_w(-d);
    let cos_geometric = at.cos(d);
    let camera_pdf_a = camera_pdf_w * cos_geometric / dist2;
    let weight = if vcm.light_tracing_only {
        1.0
    } else {
        let rev = at.pdf(d, v.w_light, TransportMode::Radiance);
        weight_light_tracing(&v.mis, f, camera_pdf_a, rev)
    };
    // We cos_camera G / n_light: the pixel's importance carried to the vertex.
    let cos_shading = at.cos_shading(d);
    let contribution = v.beta * fl * (weight * cos_shading * camera_pdf_w / (dist2 * f.n_light));
    if contribution == Color::ZERO {
        return;
    }
    stats.rays += 1;
    let shadow = spawn_ray_to(
        v.hit.p,
        v.hit.p_error,
        v.hit.n,
        eye,
        Vec3A::ZERO,
        Vec3A::ZERO,
    );
    let start = at.medium_towards(scene, v.medium, d);
    let tr = visibility(scene, &shadow, start, sampler);
    if tr == Color::ZERO {
        return;
    }
    let (x, y) = (film.x as u32, film.y as u32);
    let pixel = y.min(camera.height() - 1) * camera.width() + x.min(camera.width() - 1);
    splats.push((pixel, contribution * tr));
}
