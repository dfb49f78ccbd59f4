//! Vertex merging (Georgiev et al. 2012, "Light Transport Simulation with Vertex
//! Connection and Merging"; Hachisuka et al. 2012's unified path sampling): a camera
//! vertex takes every light vertex of the pass within the radius as if the light subpath
//! had ended exactly there, a photon-mapping estimate weighted by MIS against the
//! connections.

use super::connect::CameraVertex;
use super::mis::{MisFactors, weight_merge};
use super::subpath::{LightVertex, eval_at, pdf_at};
use crate::Color;
use crate::integrator::photon::emit::stored_power;
use crate::integrator::sppm::grid::Grid;
use crate::material::TransportMode;

/// A camera vertex takes a light vertex only from a surface facing within 60 degrees of
/// its own, as SPPM's gathering does: light does not leak through thin walls or around
/// corners; as the radius shrinks only its own surface is left, so the bias vanishes.
const MIN_NORMAL_COS: f32 = 0.5;

/// The light vertices of one pass in a hash grid, with the pass's radius.
pub struct MergeGrid<'a> {
    /// Every light vertex of the pass, in path order.
    pub vertices: &'a [LightVertex],
    /// The grid over them (each a ball of the radius).
    pub grid: Grid,
    /// The merging radius of the pass.
    pub radius: f32,
}

impl<'a> MergeGrid<'a> {
    /// The grid of `vertices`, each a ball of `radius`.
    pub fn build(vertices: &'a [LightVertex], radius: f32) -> MergeGrid<'a> {
        let balls: Vec<_> = vertices.iter().map(|v| (v.hit.p, radius)).collect();
        MergeGrid {
            vertices,
            grid: Grid::build(&balls),
            radius,
        }
    }
}

/// The merging estimate at the camera vertex `v` (before its throughput): the sum over
/// the light vertices within the radius of the weighted f times their throughput, over
/// `pi r^2` and the number of light paths (Georgiev 2012, eq. 12). Paths longer than
/// `max_length` segments are left out.
pub(super) fn merge_at(
    grid: &MergeGrid,
    f: &MisFactors,
    v: &CameraVertex,
    max_length: u32,
) -> Color {
    let r2 = grid.radius * grid.radius;
    let mut sum = Color::ZERO;
    grid.grid.for_each_candidate(v.at.hit.p, |i| {
        let lv = &grid.vertices[i as usize];
        let (hit, bsdf) = (v.at.hit, v.at.bsdf);
        // Merging is done on surfaces only (`vcm::media`).
        if lv.phase.is_some()
            || lv.length.saturating_add(v.length) > max_length
            || (lv.hit.p - hit.p).length_squared() > r2
            || lv.hit.n.dot(hit.n) < MIN_NORMAL_COS
        {
            return;
        }
        let fc = eval_at(bsdf, hit, v.wo, lv.w_light, TransportMode::Radiance);
        if fc == Color::ZERO {
            return;
        }
        let cam_fwd = pdf_at(bsdf, hit, v.wo, lv.w_light, TransportMode::Radiance);
        let cam_rev = pdf_at(bsdf, hit, lv.w_light, v.wo, TransportMode::Importance);
        let w = weight_merge(v.mis, &lv.mis, f, cam_fwd, cam_rev);
        sum += fc * stored_power(lv.beta, lv.w_light, hit) * w;
    });
    let eta = std::f32::consts::PI * r2 * f.n_light;
    sum / eta
}
