//! Camera subpaths and every strategy that ends at one of their vertices: emission found
//! by the walk (no light vertex), a light sample (one), a connection to each vertex of the
//! pixel's light subpath (more), and merging with nearby light vertices ([`super::merge`]).

use super::media::{Scatterer, Step, next_vertex, visibility};
use super::merge::merge_at;
use super::mis::{
    MisFactors, SubpathMis, weight_connection, weight_emission_hit, weight_light_sample,
};
use super::subpath::{LightVertex, Walk};
use super::{Pass, Vcm, escaped_radiance};
use crate::Color;
use crate::geometry::{Ray, spawn_ray_to};
use crate::integrator::TraceStats;
use crate::light::Light;
use crate::material::{Bsdf, TransportMode};
use crate::sampling::Sampler;
use crate::world::{Scene, SurfaceHit};
use glam::{Vec2, Vec3A};

/// The camera subpath along `ray` (a camera ray) and the strategies at its vertices,
/// against `light_path` (the vertices of the pixel's light subpath).
pub(super) fn camera_path(
    vcm: &Vcm,
    scene: &Scene,
    pass: &Pass,
    light_path: &[LightVertex],
    ray: &Ray,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Color {
    let f = &pass.factors;
    let mut mis = SubpathMis::camera(scene.camera.pixel_pdf_w(ray.dir.normalize()), f);
    let mut l = Color::ZERO;
    let mut beta = Color::ONE;
    let mut ray = *ray;
    let mut prev = ray.origin;
    let max_length = vcm.max_depth.map_or(u32::MAX, |d| d.saturating_add(1));
    let mut length = 0u32;
    let mut medium = scene.medium;
    loop {
        stats.rays += 1;
        let (hit, bsdf, phase, flight) =
            match next_vertex(scene, &ray, &mut medium, &mut beta, sampler, stats) {
                Step::Escaped => {
                    // The constant background is no light (weight 1); the environment
                    // map's is weighted against the strategies with light vertices.
                    let dir = ray.dir.normalize();
                    if length == 0 {
                        l += beta * escaped_radiance(scene, dir, None);
                    } else if !vcm.light_tracing_only {
                        l += beta * escaped_radiance(scene, dir, Some(&mis));
                    }
                    break;
                }
                Step::Surface(hit, bsdf) => (hit, bsdf, None, Color::ONE),
                Step::Medium(hit, m, weight) => (
                    hit,
                    Bsdf::BLACK,
                    Some(scene.media[m as usize].phase()),
                    weight,
                ),
            };
        length += 1;
        let wo = -ray.dir.normalize();
        let dist2 = (hit.p - prev).length_squared();
        if phase.is_some() {
            mis.hit_medium(dist2, true);
            if beta == Color::ZERO || length >= max_length {
                break;
            }
        } else {
            mis.hit(dist2, wo.dot(hit.n).abs(), true);

            // ---- no light vertex: the walk found an emitter
            let le = scene.emitted(&hit);
            // (Light tracing alone keeps the emitters seen directly: no light subpath
            // makes those paths.)
            if le != Color::ZERO && (!vcm.light_tracing_only || length == 1) {
                let w = if length == 1 {
                    1.0
                } else {
                    emission_weight(scene, &mis, prev, &hit, wo)
                };
                l += beta * le * w;
            }
            if bsdf.is_black() || length >= max_length {
                break;
            }
        }
        let u_walk = sampler.next_4d();
        let [u_light, lx, ly, _] = sampler.next_4d();
        let at = Scatterer {
            hit: &hit,
            bsdf: &bsdf,
            phase,
        };
        if (phase.is_some() || !bsdf.is_delta()) && !vcm.light_tracing_only {
            let v = CameraVertex {
                at,
                wo,
                medium,
                mis: &mis,
                length,
            };
            // ---- one light vertex: a light sample
            l += beta * light_sample(scene, f, &v, u_light, Vec2::new(lx, ly), sampler, stats);
            // ---- more: connect to the pixel's light subpath
            for lv in light_path {
                if lv.length + length < max_length {
                    l += beta * connect(scene, f, &v, lv, sampler, stats);
                }
            }
            // ---- merging with the light vertices nearby (on surfaces only)
            if let (Some(grid), None) = (&pass.merging, phase) {
                l += beta * merge_at(grid, f, &v, max_length);
            }
        }
        let walk = Walk {
            mode: TransportMode::Radiance,
            length,
        };
        let Some(next) = walk.scatter(vcm, f, &at, wo, flight, u_walk, &mut mis, &mut beta) else {
            break;
        };
        if phase.is_none() && next.dir.dot(hit.n) < 0.0 {
            medium = scene.medium_across(scene.material(&hit), &hit, medium);
        }
        prev = hit.p;
        ray = next;
    }
    l
}

/// A vertex of a camera subpath, as the strategies see it.
pub(super) struct CameraVertex<'a> {
    /// Where it is and what scatters there (a BSDF that is not purely specular, or a
    /// phase function).
    pub at: Scatterer<'a>,
    /// Unit direction towards the previous vertex (towards the camera).
    pub wo: Vec3A,
    /// The medium the walk arrived in.
    pub medium: Option<u32>,
    /// The MIS quantities here.
    pub mis: &'a SubpathMis,
    /// Segments from the camera to here.
    pub length: u32,
}

/// The MIS weight of the emitter at `hit` found from `prev` (the walk's vertex before).
fn emission_weight(
    scene: &Scene,
    mis: &SubpathMis,
    prev: Vec3A,
    hit: &SurfaceHit,
    wo: Vec3A,
) -> f32 {
    let Some(index) = scene.light_of_prim(hit.prim) else {
        return 1.0; // an emitter that is no light (none today): nothing else finds it
    };
    let light = &scene.lights[index];
    let pick = scene.light_sampler.pmf(index);
    let dist2 = (hit.p - prev).length_squared();
    let cos_light = wo.dot(hit.n).abs();
    let direct_pdf_a = pick * light.pdf_li(prev, hit.p, hit.n) * cos_light / dist2;
    let (pdf_pos, pdf_dir) = light.pdf_le(hit.n, wo);
    weight_emission_hit(mis, direct_pdf_a, pick * pdf_pos * pdf_dir)
}

/// Next-event estimation at `v`, MIS-weighted against every other strategy.
fn light_sample(
    scene: &Scene,
    f: &MisFactors,
    v: &CameraVertex,
    u_light: f32,
    u: Vec2,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Color {
    let Some((index, pick)) = scene.light_sampler.choose(u_light) else {
        return Color::ZERO;
    };
    let light = &scene.lights[index];
    let hit = v.at.hit;
    let Some(ls) = light.sample_li(hit.p, u) else {
        return Color::ZERO;
    };
    if ls.pdf <= 0.0 {
        return Color::ZERO;
    }
    let fc = v.at.f(v.wo, ls.wi, TransportMode::Radiance);
    if fc == Color::ZERO {
        return Color::ZERO;
    }
    let dist2 = (ls.point - hit.p).length_squared();
    let to_vertex = -ls.wi;
    let (direct_pdf_w, cos_light, emission_normal) = match light {
        Light::Point { .. } | Light::Spot { .. } => (dist2, 1.0, Vec3A::ZERO),
        Light::Directional { .. } => (1.0, 1.0, Vec3A::ZERO),
        // At infinity: the density per solid angle, no cosine at the light (SmallVCM's
        // background light, `cosAtLight = 1`).
        Light::Environment { .. } => (ls.pdf, 1.0, to_vertex),
        _ => {
            let n = if ls.normal.dot(to_vertex) >= 0.0 {
                ls.normal
            } else {
                -ls.normal
            };
            (ls.pdf, n.dot(to_vertex), n)
        }
    };
    let (pdf_pos, pdf_dir) = light.pdf_le(emission_normal, to_vertex);
    let bsdf_fwd = v.at.pdf(v.wo, ls.wi, TransportMode::Radiance);
    let bsdf_rev = v.at.pdf(ls.wi, v.wo, TransportMode::Importance);
    let w = weight_light_sample(
        v.mis,
        f,
        bsdf_fwd,
        bsdf_rev,
        pick * direct_pdf_w,
        pick * pdf_pos * pdf_dir,
        v.at.cos(ls.wi),
        cos_light,
        light.is_delta(),
    );
    let contribution = fc
        * scene.light_sample_radiance(index, &ls)
        * (w * v.at.cos_shading(ls.wi) / (pick * ls.pdf));
    if contribution == Color::ZERO {
        return Color::ZERO;
    }
    stats.rays += 1;
    let shadow = spawn_ray_to(
        hit.p,
        hit.p_error,
        hit.n,
        ls.point,
        ls.point_error,
        ls.normal,
    );
    let start = v.at.medium_towards(scene, v.medium, ls.wi);
    let tr = visibility(scene, &shadow, start, sampler);
    if tr == Color::ZERO {
        Color::ZERO
    } else {
        contribution * tr
    }
}

/// The connection of the camera vertex `v` to the light vertex `lv` (Veach 1997, sec.
/// 10.2), MIS-weighted.
fn connect(
    scene: &Scene,
    f: &MisFactors,
    v: &CameraVertex,
    lv: &LightVertex,
    sampler: &mut Sampler,
    stats: &mut TraceStats,
) -> Color {
    let (hit, light_at) = (v.at.hit, lv.scatterer());
    let d = lv.hit.p - hit.p;
    let dist2 = d.length_squared();
    if dist2 <= 0.0 {
        return Color::ZERO;
    }
    let d = d / dist2.sqrt();
    let fc = v.at.f(v.wo, d, TransportMode::Radiance);
    if fc == Color::ZERO {
        return Color::ZERO;
    }
    let fl = light_at.f(lv.w_light, -d, TransportMode::Importance);
    if fl == Color::ZERO {
        return Color::ZERO;
    }
    let (cos_c, cos_l) = (v.at.cos(d), light_at.cos(d));
    let cam_fwd = v.at.pdf(v.wo, d, TransportMode::Radiance);
    let cam_rev = v.at.pdf(d, v.wo, TransportMode::Importance);
    let light_fwd = light_at.pdf(lv.w_light, -d, TransportMode::Importance);
    let light_rev = light_at.pdf(-d, lv.w_light, TransportMode::Radiance);
    let w = weight_connection(
        v.mis,
        &lv.mis,
        f,
        cam_fwd * cos_l / dist2,
        cam_rev,
        light_fwd * cos_c / dist2,
        light_rev,
    );
    let g = v.at.cos_shading(d) * light_at.cos_shading(d) / dist2;
    let contribution = fc * fl * lv.beta * (w * g);
    if contribution == Color::ZERO {
        return Color::ZERO;
    }
    stats.rays += 1;
    let shadow = spawn_ray_to(
        hit.p,
        hit.p_error,
        hit.n,
        lv.hit.p,
        lv.hit.p_error,
        lv.hit.n,
    );
    let start = v.at.medium_towards(scene, v.medium, d);
    let tr = visibility(scene, &shadow, start, sampler);
    if tr == Color::ZERO {
        Color::ZERO
    } else {
        contribution * tr
    }
}
