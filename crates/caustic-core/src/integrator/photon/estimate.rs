//! Density estimates from a photon map (Jensen 1996, eq. 8):
//! `L(x, w) ~= 1/(pi r^2) sum_p f(x, w_p, w) Phi_p`, `r` the radius of the disc holding the
//! k nearest photons, optionally weighted by a cone or Gaussian filter with its
//! normalisation (Jensen 2001). The sum leaves out the k-th photon, whose distance sets `r`:
//! the (k - 1) / (pi r_k^2) form, unbiased for a uniform density (Silverman 1986,
//! sec. 5.2; k / (pi r_k^2) is k / (k - 1) too bright).
//!
//! The search is a *disc* on the query's surface, not a sphere (a sphere gathers the
//! photons of a nearby wall and of the other side of a thin surface): a photon counts only if the normal stored with it agrees with the query's
//! (`dot >= 0.9`, so photons of the other wall at a corner, or of the other side of a thin
//! surface, are not gathered), and photons are ranked by a distance that stretches the
//! normal direction by [`PLANE_STRETCH`], so that the photons found lie in a flat
//! ellipsoid, within `r / PLANE_STRETCH` of the tangent plane. Their projections onto the
//! tangent plane fill a disc, whose area on the surface ([`coverage`]) is the estimate's
//! denominator. A radiance estimate on a glossy dielectric takes the photons of both of its
//! sides (a normal that agrees with the query's or its opposite): the light it refracts
//! towards the viewer landed on the other side.

use super::kdtree::{KdTree, KnnHeap};
use super::store::{IrradiancePoint, Photon};
use crate::Color;
use crate::desc::PhotonFilter;
use crate::geometry::{Frame, Ray};
use crate::material::Bsdf;
use crate::world::{Scene, SurfaceHit};
use glam::Vec3A;
use std::f32::consts::{PI, TAU};

/// Smallest cosine between a photon's normal and the query's.
pub const NORMAL_AGREEMENT: f32 = 0.9;
/// The search ellipsoid is this many times thinner along the normal than across.
pub const PLANE_STRETCH: f32 = 5.0;
/// Jensen's cone filter constant.
const CONE_K: f32 = 1.1;
const GAUSS_ALPHA: f32 = 0.918;
const GAUSS_BETA: f32 = 1.953;

/// The ranking distance of a photon at `p` with normal `np` from a query at `x` with
/// normal `n`, or `None` if it is not on the query's surface.
#[inline(always)]
pub fn disc_key(p: Vec3A, np: Vec3A, x: Vec3A, n: Vec3A, d2: f32) -> Option<f32> {
    if np.dot(n) < NORMAL_AGREEMENT {
        return None;
    }
    let h = (p - x).dot(n);
    Some(d2 + (PLANE_STRETCH * PLANE_STRETCH - 1.0) * h * h)
}

/// Weight of a photon at squared distance `d2` in a disc of squared radius `r2`, and the
/// filter's normalisation (divide the sum by it).
#[inline]
fn filter_weight(filter: PhotonFilter, d2: f32, r2: f32) -> f32 {
    match filter {
        PhotonFilter::Box => 1.0,
        PhotonFilter::Cone => (1.0 - (d2 / r2).sqrt() / CONE_K).max(0.0),
        PhotonFilter::Gaussian => {
            GAUSS_ALPHA
                * (1.0
                    - (1.0 - (-GAUSS_BETA * d2 / (2.0 * r2)).exp()) / (1.0 - (-GAUSS_BETA).exp()))
        }
    }
}

#[inline]
fn filter_norm(filter: PhotonFilter) -> f32 {
    match filter {
        PhotonFilter::Box => 1.0,
        PhotonFilter::Cone => 1.0 - 2.0 / (3.0 * CONE_K),
        // Jensen's Gaussian weights, as published, average not 1 but this over the disc
        // (about 0.531): the integral of alpha (1 - (1 - e^(-beta x / 2)) / (1 - e^(-beta)))
        // for x = d^2 / r^2 from 0 to 1.
        PhotonFilter::Gaussian => {
            let e = (-GAUSS_BETA).exp();
            let e_half = (-GAUSS_BETA / 2.0).exp();
            GAUSS_ALPHA * (1.0 - (1.0 - 2.0 / GAUSS_BETA * (1.0 - e_half)) / (1.0 - e))
        }
    }
}

/// A query point: where, its geometric normal, and the BSDF and directions there.
#[derive(Debug, Clone, Copy)]
pub struct Query<'a> {
    /// The point.
    pub p: Vec3A,
    /// Geometric normal on the side of `wo`.
    pub n: Vec3A,
    /// Shading normal on the same side.
    pub ns: Vec3A,
    /// Whether that side is the outside of the surface.
    pub front_face: bool,
    /// Direction towards the viewer.
    pub wo: Vec3A,
    /// The BSDF.
    pub bsdf: &'a Bsdf,
}

impl<'a> Query<'a> {
    /// The query at a surface hit, seen from `wo`, with the hit's BSDF `bsdf`.
    pub fn at(hit: &SurfaceHit, wo: Vec3A, bsdf: &'a Bsdf) -> Query<'a> {
        Query {
            p: hit.p,
            n: hit.n,
            ns: hit.ns,
            front_face: hit.front_face,
            wo,
            bsdf,
        }
    }
}

/// Radiance leaving `q` towards `q.wo` by the photons of `map` (the heap's capacity is k).
/// With `scene`, the area of a full disc is corrected where the surface ends
/// ([`coverage`]).
pub fn radiance(
    map: &KdTree<Photon>,
    heap: &mut KnnHeap,
    q: &Query,
    max_radius2: f32,
    filter: PhotonFilter,
    scene: Option<&Scene>,
    photons: Photons,
) -> Color {
    let value = |ph: &Photon| q.bsdf.eval(q.wo, ph.wi(), q.ns, q.front_face) * ph.power();
    // A glossy dielectric is lit through: the light it sends towards `wo` by refraction is
    // that of the photons that landed on its other side (stored with the normal of their
    // side), so it gathers both sides, as SPPM's visible points do. One side only left out
    // all the refracted light of rough glass (the whole estimate at ior 1).
    let sides = if q.bsdf.transmits() {
        Sides::Both
    } else {
        Sides::Front
    };
    let disc = Disc {
        p: q.p,
        n: q.n,
        sides,
    };
    density(map, heap, disc, max_radius2, filter, scene, photons, value).0
}

/// Which photons on the query's surface a disc holds, by the side they landed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sides {
    /// Only those whose normal agrees with the query's (an opaque surface).
    Front,
    /// Those of either side (a surface lit through: glass).
    Both,
}

/// The search disc of an estimate: centre, normal and the sides it gathers.
#[derive(Debug, Clone, Copy)]
struct Disc {
    p: Vec3A,
    n: Vec3A,
    sides: Sides,
}

impl Disc {
    /// [`disc_key`] of a photon at `pos` with normal `np`, for the disc's sides.
    #[inline(always)]
    fn key(&self, pos: Vec3A, np: Vec3A, d2: f32) -> Option<f32> {
        let n = match self.sides {
            Sides::Both if np.dot(self.n) < 0.0 => -self.n,
            _ => self.n,
        };
        disc_key(pos, np, self.p, n, d2)
    }
}

/// Which photons of a map an estimate counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Photons {
    /// Every photon.
    All,
    /// All but those that came from a light by specular bounces only
    /// ([`Photon::is_caustic_path`]): a global-map estimate that the caustic map's is added
    /// to.
    NotCausticPaths,
}

/// Irradiance at the point `p` of normal `n` by the photons of `map`: the sum of their
/// powers, weighted by `filter`, over the area of the disc, corrected where the surface ends
/// as in [`radiance`] (so that a diffuse surface's radiance is its albedo over pi times
/// this). Also the disc's radius.
pub fn irradiance(
    scene: &Scene,
    map: &KdTree<Photon>,
    heap: &mut KnnHeap,
    p: Vec3A,
    n: Vec3A,
    max_radius2: f32,
    filter: PhotonFilter,
) -> (Color, f32) {
    let value = |ph: &Photon| ph.power();
    let disc = Disc {
        p,
        n,
        sides: Sides::Front,
    };
    density(
        map,
        heap,
        disc,
        max_radius2,
        filter,
        Some(scene),
        Photons::All,
        value,
    )
}

/// The k nearest photons of `map` on the surface at `p` (unit normal `n`): the sum of
/// `value` over them, weighted by `filter`, over the area of their disc, and the disc's
/// radius.
///
/// The disc's radius is measured in the tangent plane: that of the farthest photon found
/// when k were found (on a flat surface the k-th ranking distance; on a curved one less,
/// since the ranking stretches the height above the plane, and dividing by the ranking
/// radius would darken a sphere of radius 1 by some 7 % at a radius of 0.1), else the
/// search limit. With `scene`, a full disc's area is corrected where the surface ends
/// ([`coverage`]); a sparse region (fewer than k photons within the limit) is dim, and
/// its empty sectors would each cost two probe rays.
#[allow(clippy::too_many_arguments)]
#[inline]
fn density(
    map: &KdTree<Photon>,
    heap: &mut KnnHeap,
    disc: Disc,
    max_radius2: f32,
    filter: PhotonFilter,
    scene: Option<&Scene>,
    photons: Photons,
    value: impl Fn(&Photon) -> Color,
) -> (Color, f32) {
    let (p, n) = (disc.p, disc.n);
    let skip_caustic_paths = photons == Photons::NotCausticPaths;
    map.knn(p.into(), max_radius2, heap, |ph, d2| {
        if skip_caustic_paths && ph.is_caustic_path() {
            return None;
        }
        disc.key(ph.pos(), ph.normal(), d2)
    });
    if heap.is_empty() {
        return (Color::ZERO, max_radius2.sqrt());
    }
    let along2 = |i: u32| {
        let d = map.items()[i as usize].pos() - p;
        let h = d.dot(n);
        (d.length_squared() - h * h).max(0.0)
    };
    let (rim, farthest) = heap
        .entries()
        .iter()
        .enumerate()
        .map(|(e, &(_, i))| (e, along2(i)))
        .fold((usize::MAX, 0.0), |a, b| if b.1 > a.1 { b } else { a });
    // A full heap's disc is set by its farthest photon, which is left out of the sum: k
    // photons over the k-th one's disc average lambda k / (k - 1) for a uniform density
    // lambda (pi lambda r_k^2 is Gamma(k) distributed, E[1 / Gamma(k)] = 1 / (k - 1)),
    // while given r_k the other k - 1 are uniform in the disc, so their sum is unbiased
    // with any filter (+1.6 % at k = 64 otherwise). A disc of the search limit is a fixed
    // disc: all its photons count; so does the one photon of k = 1 (no form is unbiased).
    let (r2, skip) = match heap.entries().len() {
        n if heap.is_full() && farthest > 0.0 => (farthest, if n > 1 { rim } else { usize::MAX }),
        _ => (heap.radius2(), usize::MAX),
    };
    let mut sum = Color::ZERO;
    for (e, &(_, i)) in heap.entries().iter().enumerate() {
        if e != skip {
            sum += value(&map.items()[i as usize]) * filter_weight(filter, along2(i), r2);
        }
    }
    let share = match scene {
        Some(s) if heap.is_full() => coverage(s, map, heap, p, n, r2),
        _ => 1.0,
    };
    (sum / (PI * r2 * share * filter_norm(filter)), r2.sqrt())
}

/// Angular sectors of the disc tested by [`coverage`].
pub const SECTORS: u32 = 8;

/// The share of the search disc about `p` (normal `n`, squared radius `r2`) that lies on the
/// surface, in eighths: near a wall corner or the edge of a surface half the disc holds no
/// photons because there is no surface there, and dividing by the whole disc's area would
/// darken the edge by up to half. A sector counts if one of the
/// found photons lies in it (in the outer ring, `r/2 .. r`, where an interior sector holds
/// about 6 of 64 photons); an empty sector is probed with two short rays, along the surface
/// from `p` to a point `3r/4` out and down onto the surface there: it counts if the surface
/// goes on unobstructed. So a shadow or a caustic's edge (surface, but no light) is not
/// mistaken for the surface's end.
pub fn coverage(
    scene: &Scene,
    map: &KdTree<Photon>,
    heap: &KnnHeap,
    p: Vec3A,
    n: Vec3A,
    r2: f32,
) -> f32 {
    let frame = Frame::from_normal(n);
    let mut occupied = 0u32;
    for &(d2, i) in heap.entries() {
        if d2 < 0.25 * r2 {
            continue;
        }
        let d = map.items()[i as usize].pos() - p;
        occupied |= 1 << sector(d.dot(frame.s), d.dot(frame.t));
    }
    if occupied.count_ones() == SECTORS {
        return 1.0;
    }
    let r = r2.sqrt();
    let lift = n * (0.1 * r);
    let start = p + n * (1e-4 * r + 1e-6 * p.abs().max_element());
    let mut covered = occupied.count_ones();
    for empty in (0..SECTORS).filter(|s| occupied & (1 << s) == 0) {
        let angle = ((empty as f32 + 0.5) / SECTORS as f32 - 0.5) * TAU;
        let dir = frame.s * angle.cos() + frame.t * angle.sin();
        let along = Ray {
            origin: start,
            dir: dir * (0.75 * r),
            t_max: 1.0,
        };
        if scene.occluded(&along) {
            continue;
        }
        let q = p + dir * (0.75 * r);
        let down = Ray {
            origin: q + lift,
            dir: -lift,
            t_max: 2.0,
        };
        if scene
            .intersect(&down)
            .is_some_and(|h| h.n.dot(n).abs() >= NORMAL_AGREEMENT)
        {
            covered += 1;
        }
    }
    (covered.max(1) as f32) / SECTORS as f32
}

/// The sector of the disc that the direction `(x, y)` (in the disc's frame) lies in:
/// sector `i` holds the angles `-pi + i pi/4 .. -pi + (i + 1) pi/4`, told by signs and one
/// comparison instead of an `atan2` (the sectors are octants).
#[inline]
fn sector(x: f32, y: f32) -> u32 {
    const OCTANT: [u32; 8] = [0, 1, 3, 2, 7, 6, 4, 5];
    let index =
        ((y >= 0.0) as usize) << 2 | ((x >= 0.0) as usize) << 1 | (y.abs() > x.abs()) as usize;
    OCTANT[index]
}

/// An irradiance lookup for final gathering may return a point this many times farther
/// than the nearest (it is still one of the nearest few; the search visits about half as
/// many nodes).
pub const NEAREST_SLACK: f32 = 2.0;

/// A precomputed irradiance point near `p` on the surface of normal `n`, within
/// `sqrt(max_radius2)`: the nearest, to within `slack` ([`KdTree::nearest_approx`]), and
/// its squared ranking distance ([`disc_key`]).
#[inline]
pub fn lookup_irradiance(
    points: &KdTree<IrradiancePoint>,
    p: Vec3A,
    n: Vec3A,
    max_radius2: f32,
    slack: f32,
) -> Option<(&IrradiancePoint, f32)> {
    let (i, d2) = points.nearest_approx(p.into(), max_radius2, slack, |ip, d2| {
        disc_key(Vec3A::from(ip.position), ip.normal(), p, n, d2)
    })?;
    Some((&points.items()[i], d2))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The octant test puts a direction in the sector its angle says.
    #[test]
    fn sectors_follow_the_angle() {
        for i in 0..720 {
            // Half a degree apart, never on a boundary.
            let angle = ((i as f32 + 0.25) / 720.0 - 0.5) * TAU;
            let expected = ((angle / TAU + 0.5) * SECTORS as f32) as u32 % SECTORS;
            assert_eq!(sector(angle.cos(), angle.sin()), expected, "angle {angle}");
        }
    }

    /// Each filter, integrated over the unit disc with its normalisation, gives 1 (its
    /// estimate of a uniform photon density is unbiased).
    #[test]
    fn filters_are_normalised() {
        for filter in [
            PhotonFilter::Box,
            PhotonFilter::Cone,
            PhotonFilter::Gaussian,
        ] {
            let n = 4000;
            let mut integral = 0.0f64;
            for i in 0..n {
                let r = (i as f64 + 0.5) / n as f64;
                let w = filter_weight(filter, (r * r) as f32, 1.0) as f64;
                integral += w * 2.0 * std::f64::consts::PI * r / n as f64;
            }
            let value = integral / std::f64::consts::PI / filter_norm(filter) as f64;
            assert!((value - 1.0).abs() < 2e-3, "{filter:?}: {value}");
        }
    }
}
