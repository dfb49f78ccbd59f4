//! A light BVH: chooses among many lights by an estimate of each one's contribution at
//! the shading point (Conty Estevez and Kulla 2018, "Importance Sampling of Many Lights
//! with Adaptive Tree Splitting"; the structure of pbrt-v4's `BVHLightSampler`, Pharr,
//! Jakob and Humphreys 2023, sec. 12.6.3, written anew).
//!
//! Every light that has a position (points, spots, emissive triangles and spheres) sits in
//! a binary tree whose nodes bound their lights: a box, a total intensity `phi`, a cone of
//! emission normals (axis, `theta_o`) widened by the spread `theta_e` of the emission about
//! each normal, and two-sidedness. A query walks from the root, taking each child with
//! probability proportional to a conservative bound of what its lights can send to the
//! point ([`LightBounds::importance`]); the product of those probabilities is the light's
//! pmf, which [`LightBvh::pmf`] recomputes for a given light by following its bit trail
//! from the root, so that BSDF-sampled hits of an emitter weigh against light sampling
//! exactly. Lights at infinity (directional lights, the environment) are chosen beside the
//! tree with a fixed probability, as pbrt does.

use super::Light;
use glam::Vec3A;
use std::f32::consts::PI;

/// Buckets per axis of the cost-based split (pbrt-v4's 12).
const BUCKETS: usize = 12;

/// The deepest a leaf may be, so that its bit trail (one bit per level below a leading
/// one bit) fits in a `u64`; the build splits at the median where a cost-based split could
/// go deeper.
const MAX_DEPTH: u32 = 62;

/// The largest `u` below one, so that rescaled numbers stay in [0, 1).
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

/// What a node knows of its lights.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightBounds {
    /// Lower corner of the box around the lights' points.
    pub min: Vec3A,
    /// Upper corner.
    pub max: Vec3A,
    /// Sum of the lights' intensities (W/sr for a point; radiance times area for an
    /// emitting surface, the intensity it sends along its normal): mean of the channels.
    pub phi: f32,
    /// Unit axis of the cone of emission normals.
    pub axis: Vec3A,
    /// Cosine of the cone's half-angle `theta_o` (-1: every direction).
    pub cos_theta_o: f32,
    /// Cosine of `theta_e`, how far from its normal a light emits (0: a hemisphere).
    pub cos_theta_e: f32,
    /// Some light emits from both sides of its normal.
    pub two_sided: bool,
}

/// cos(max(0, a - b)) from the sines and cosines of `a` and `b` in [0, pi].
#[inline]
fn cos_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        1.0
    } else {
        cos_a * cos_b + sin_a * sin_b
    }
}

/// sin(max(0, a - b)) from the sines and cosines of `a` and `b` in [0, pi].
#[inline]
fn sin_sub_clamped(sin_a: f32, cos_a: f32, sin_b: f32, cos_b: f32) -> f32 {
    if cos_a > cos_b {
        0.0
    } else {
        sin_a * cos_b - cos_a * sin_b
    }
}

#[inline]
fn safe_sqrt(x: f32) -> f32 {
    x.max(0.0).sqrt()
}

/// The angle between two unit vectors, without acos's loss of precision near 0 and pi.
fn angle_between(a: Vec3A, b: Vec3A) -> f32 {
    if a.dot(b) < 0.0 {
        PI - 2.0 * ((a + b).length() / 2.0).min(1.0).asin()
    } else {
        2.0 * ((b - a).length() / 2.0).min(1.0).asin()
    }
}

/// The smallest cone (of this construction) holding the cones `(a, cos_a)` and
/// `(b, cos_b)` (pbrt-v4's `Union` of `DirectionCone`s).
fn cone_union(a: Vec3A, cos_a: f32, b: Vec3A, cos_b: f32) -> (Vec3A, f32) {
    let theta_a = cos_a.clamp(-1.0, 1.0).acos();
    let theta_b = cos_b.clamp(-1.0, 1.0).acos();
    let theta_d = angle_between(a, b);
    if (theta_d + theta_b).min(PI) <= theta_a {
        return (a, cos_a);
    }
    if (theta_d + theta_a).min(PI) <= theta_b {
        return (b, cos_b);
    }
    let theta_o = (theta_a + theta_d + theta_b) / 2.0;
    if theta_o >= PI {
        return (a, -1.0);
    }
    // Turn `a` towards `b` by theta_o - theta_a about their common perpendicular.
    let theta_r = theta_o - theta_a;
    let k = a.cross(b);
    if k.length_squared() == 0.0 {
        return (a, -1.0);
    }
    let k = k.normalize();
    let w = (a * theta_r.cos() + k.cross(a) * theta_r.sin()).normalize();
    (w, theta_o.cos())
}

impl LightBounds {
    /// The bounds of one light, or `None` for a light at infinity or one that emits
    /// nothing (never chosen by the tree).
    pub fn of(light: &Light) -> Option<LightBounds> {
        let mean = |c: crate::Color| c.element_sum() / 3.0;
        let point =
            |p: Vec3A, phi: f32, axis: Vec3A, cos_o: f32, cos_e: f32, two: bool| LightBounds {
                min: p,
                max: p,
                phi,
                axis,
                cos_theta_o: cos_o,
                cos_theta_e: cos_e,
                two_sided: two,
            };
        let b = match light {
            Light::Directional { .. } | Light::Environment { .. } => return None,
            // Every direction: theta_o = pi, and theta_e = pi / 2 as pbrt has it.
            Light::Point {
                position,
                intensity,
            } => point(*position, mean(*intensity), Vec3A::Z, -1.0, 0.0, false),
            Light::Spot {
                position,
                direction,
                intensity,
                cos_inner,
                cos_outer,
            } => {
                // Full intensity within theta_inner, none past theta_outer.
                let spread = cos_outer.clamp(-1.0, 1.0).acos() - cos_inner.clamp(-1.0, 1.0).acos();
                point(
                    *position,
                    mean(*intensity),
                    *direction,
                    *cos_inner,
                    spread.max(0.0).cos(),
                    false,
                )
            }
            Light::Triangle {
                tri,
                emission,
                two_sided,
                ..
            } => {
                let normal = tri.cross().normalize_or_zero();
                if normal == Vec3A::ZERO {
                    return None;
                }
                let [a, b, c] = tri.p;
                LightBounds {
                    min: a.min(b).min(c),
                    max: a.max(b).max(c),
                    phi: mean(*emission) * tri.area(),
                    axis: normal,
                    cos_theta_o: 1.0,
                    cos_theta_e: 0.0,
                    two_sided: *two_sided,
                }
            }
            Light::Sphere {
                sphere, emission, ..
            } => {
                // Its intensity in any direction outside: L times the projected disc.
                let r = Vec3A::splat(sphere.radius);
                LightBounds {
                    min: sphere.center - r,
                    max: sphere.center + r,
                    phi: mean(*emission) * PI * sphere.radius * sphere.radius,
                    axis: Vec3A::Z,
                    cos_theta_o: -1.0,
                    cos_theta_e: 0.0,
                    // Inside a two-sided sphere the box holds the point: every direction.
                    two_sided: false,
                }
            }
        };
        (b.phi > 0.0 && b.phi.is_finite()).then_some(b)
    }

    /// The bounds of two sets of lights together.
    pub fn union(&self, other: &LightBounds) -> LightBounds {
        let (axis, cos_theta_o) =
            cone_union(self.axis, self.cos_theta_o, other.axis, other.cos_theta_o);
        LightBounds {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
            phi: self.phi + other.phi,
            axis,
            cos_theta_o,
            cos_theta_e: self.cos_theta_e.min(other.cos_theta_e),
            two_sided: self.two_sided || other.two_sided,
        }
    }

    fn centroid(&self) -> Vec3A {
        0.5 * (self.min + self.max)
    }

    fn surface_area(&self) -> f32 {
        let d = self.max - self.min;
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    /// A bound of what these lights send to the point `p` of normal `n` (zero `n`: a point
    /// in a medium, where no cosine applies): `phi` times the cosine of the smallest angle
    /// any of them can emit at towards `p`, times the receiver's |cos| bound, over the
    /// squared distance to the box's centre (at least its half diagonal's). Zero only
    /// where no light of the set can reach `p` (pbrt-v4's `LightBounds::Importance`).
    #[inline]
    pub fn importance(&self, p: Vec3A, n: Vec3A) -> f32 {
        let pc = self.centroid();
        let half_diagonal2 = 0.25 * (self.max - self.min).length_squared();
        let d2 = (p - pc).length_squared().max(half_diagonal2);
        let to_p = p - pc;
        let wi = if to_p.length_squared() > 0.0 {
            to_p.normalize()
        } else {
            self.axis
        };
        let mut cos_w = self.axis.dot(wi);
        if self.two_sided {
            cos_w = cos_w.abs();
        }
        let sin_w = safe_sqrt(1.0 - cos_w * cos_w);
        // The angle the box's bounding sphere subtends from `p` (all of them from inside).
        let radius2 = half_diagonal2;
        let dist2 = to_p.length_squared();
        let (sin_b, cos_b) = if dist2 < radius2 || dist2 == 0.0 {
            (0.0, -1.0)
        } else {
            let sin2 = radius2 / dist2;
            (sin2.sqrt(), safe_sqrt(1.0 - sin2))
        };
        // theta' = max(0, theta_w - theta_o - theta_b): the angle to the nearest normal.
        let sin_o = safe_sqrt(1.0 - self.cos_theta_o * self.cos_theta_o);
        let cos_x = cos_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let sin_x = sin_sub_clamped(sin_w, cos_w, sin_o, self.cos_theta_o);
        let cos_p = cos_sub_clamped(sin_x, cos_x, sin_b, cos_b);
        if cos_p <= self.cos_theta_e {
            return 0.0;
        }
        let mut importance = self.phi * cos_p / d2;
        if n != Vec3A::ZERO {
            // The receiver's cosine, either side (transmission), at its best over the box.
            let cos_i = wi.dot(n).abs();
            let sin_i = safe_sqrt(1.0 - cos_i * cos_i);
            importance *= cos_sub_clamped(sin_i, cos_i, sin_b, cos_b);
        }
        importance.max(0.0)
    }

    /// pbrt-v4's orientation cost of a split: the solid-angle measure `M_Omega` of the
    /// cone widened by `theta_e`, times `phi` and the box's area.
    fn cost(&self, dim_regularity: f32) -> f32 {
        let theta_o = self.cos_theta_o.clamp(-1.0, 1.0).acos();
        let theta_e = self.cos_theta_e.clamp(-1.0, 1.0).acos();
        let theta_w = (theta_o + theta_e).min(PI);
        let sin_o = safe_sqrt(1.0 - self.cos_theta_o * self.cos_theta_o);
        let m_omega = 2.0 * PI * (1.0 - self.cos_theta_o)
            + PI / 2.0
                * (2.0 * theta_w * sin_o - (theta_o - 2.0 * theta_w).cos() - 2.0 * theta_o * sin_o
                    + self.cos_theta_o);
        self.phi * m_omega * dim_regularity * self.surface_area()
    }
}

/// A node, 52 bytes: its bounds, and either its light (a leaf) or its second child (the
/// first follows it).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    min: [f32; 3],
    max: [f32; 3],
    axis: [f32; 3],
    phi: f32,
    cos_theta_o: f32,
    cos_theta_e: f32,
    /// Light index (leaf) or second child's node index, below [`LEAF`] and [`TWO_SIDED`].
    bits: u32,
}

/// The bit of [`Node::bits`] that marks a leaf.
const LEAF: u32 = 1 << 31;
/// The bit of [`Node::bits`] that marks two-sided bounds.
const TWO_SIDED: u32 = 1 << 30;

impl Node {
    fn new(b: &LightBounds, index: u32, leaf: bool) -> Node {
        Node {
            min: b.min.into(),
            max: b.max.into(),
            axis: b.axis.into(),
            phi: b.phi,
            cos_theta_o: b.cos_theta_o,
            cos_theta_e: b.cos_theta_e,
            bits: index | if leaf { LEAF } else { 0 } | if b.two_sided { TWO_SIDED } else { 0 },
        }
    }

    #[inline]
    fn is_leaf(&self) -> bool {
        self.bits & LEAF != 0
    }

    #[inline]
    fn index(&self) -> usize {
        (self.bits & !(LEAF | TWO_SIDED)) as usize
    }

    #[inline]
    fn importance(&self, p: Vec3A, n: Vec3A) -> f32 {
        LightBounds {
            min: self.min.into(),
            max: self.max.into(),
            phi: self.phi,
            axis: self.axis.into(),
            cos_theta_o: self.cos_theta_o,
            cos_theta_e: self.cos_theta_e,
            two_sided: self.bits & TWO_SIDED != 0,
        }
        .importance(p, n)
    }
}

/// The tree over a scene's finite lights, and the lights at infinity beside it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LightBvh {
    nodes: Vec<Node>,
    /// Indices (in the scene's lights) of the directional and environment lights.
    infinite: Vec<u32>,
    /// Per light, the path from the root to its leaf, one bit per level from the lowest
    /// (1: second child), above a leading 1 that marks its end; 0 for lights not in the
    /// tree.
    trails: Vec<u64>,
}

/// One light while building.
#[derive(Clone, Copy)]
struct BuildLight {
    light: u32,
    bounds: LightBounds,
}

impl LightBvh {
    /// The tree over `lights` (deterministic: the same lights give the same tree).
    pub fn new(lights: &[Light]) -> LightBvh {
        let mut build = Vec::new();
        let mut infinite = Vec::new();
        for (i, light) in lights.iter().enumerate() {
            match light {
                Light::Directional { .. } | Light::Environment { .. } => {
                    if super::power_weight(light.power()) > 0.0 {
                        infinite.push(i as u32);
                    }
                }
                _ => {
                    if let Some(bounds) = LightBounds::of(light) {
                        build.push(BuildLight {
                            light: i as u32,
                            bounds,
                        });
                    }
                }
            }
        }
        let mut bvh = LightBvh {
            nodes: Vec::with_capacity(2 * build.len()),
            infinite,
            trails: vec![0; lights.len()],
        };
        if !build.is_empty() {
            bvh.build(&mut build, 1, 0);
        }
        bvh
    }

    /// Lights in the tree.
    pub fn tree_lights(&self) -> usize {
        self.nodes.len().div_ceil(2)
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
            + self.infinite.capacity() * 4
            + self.trails.capacity() * 8
    }

    /// Builds the subtree of `lights` whose root's trail is `trail` (with its leading 1)
    /// at `depth`; returns its bounds.
    fn build(&mut self, lights: &mut [BuildLight], trail: u64, depth: u32) -> LightBounds {
        if lights.len() == 1 {
            let l = lights[0];
            self.nodes.push(Node::new(&l.bounds, l.light, true));
            self.trails[l.light as usize] = trail;
            return l.bounds;
        }
        let mid = Self::split(lights, depth);
        let at = self.nodes.len();
        // A placeholder, filled once both children are built.
        self.nodes.push(Node::new(&lights[0].bounds, 0, false));
        let (first, second) = lights.split_at_mut(mid);
        let a = self.build(first, trail << 1, depth + 1);
        let second_at = self.nodes.len() as u32;
        let b = self.build(second, (trail << 1) | 1, depth + 1);
        let bounds = a.union(&b);
        self.nodes[at] = Node::new(&bounds, second_at, false);
        bounds
    }

    /// Orders `lights` and returns where to split them: the bucket boundary of least
    /// orientation cost over the three axes (pbrt-v4's `EvaluateCost`), or the median when
    /// no boundary separates the centroids or the tree is deep.
    fn split(lights: &mut [BuildLight], depth: u32) -> usize {
        let mut cmin = Vec3A::splat(f32::INFINITY);
        let mut cmax = Vec3A::splat(f32::NEG_INFINITY);
        let mut total = lights[0].bounds;
        for (k, l) in lights.iter().enumerate() {
            let c = l.bounds.centroid();
            cmin = cmin.min(c);
            cmax = cmax.max(c);
            if k > 0 {
                total = total.union(&l.bounds);
            }
        }
        let extent = total.max - total.min;
        let mut best: Option<(f32, usize, usize)> = None;
        // Median splits from here on reach the leaves within ceil(log2(len)) levels.
        let median_levels = usize::BITS - (lights.len() - 1).leading_zeros();
        if depth + median_levels < MAX_DEPTH {
            for dim in 0..3 {
                let width = cmax[dim] - cmin[dim];
                if width.is_nan() || width <= 0.0 {
                    continue;
                }
                let bucket_of = |l: &BuildLight| {
                    let t = (l.bounds.centroid()[dim] - cmin[dim]) / width;
                    ((t * BUCKETS as f32) as usize).min(BUCKETS - 1)
                };
                let mut buckets: [Option<LightBounds>; BUCKETS] = [None; BUCKETS];
                for l in lights.iter() {
                    let b = &mut buckets[bucket_of(l)];
                    *b = Some(b.map_or(l.bounds, |x| x.union(&l.bounds)));
                }
                let regularity = extent.max_element() / extent[dim].max(f32::MIN_POSITIVE);
                for cut in 1..BUCKETS {
                    let join = |range: &[Option<LightBounds>]| {
                        range
                            .iter()
                            .flatten()
                            .fold(None, |acc: Option<LightBounds>, b| {
                                Some(acc.map_or(*b, |a| a.union(b)))
                            })
                    };
                    let (Some(lo), Some(hi)) = (join(&buckets[..cut]), join(&buckets[cut..]))
                    else {
                        continue;
                    };
                    let cost = lo.cost(regularity) + hi.cost(regularity);
                    if cost.is_finite() && best.is_none_or(|(c, _, _)| cost < c) {
                        best = Some((cost, dim, cut));
                    }
                }
            }
        }
        match best {
            Some((_, dim, cut)) => {
                let width = cmax[dim] - cmin[dim];
                let below = |l: &BuildLight| {
                    let t = (l.bounds.centroid()[dim] - cmin[dim]) / width;
                    ((t * BUCKETS as f32) as usize).min(BUCKETS - 1) < cut
                };
                // A stable partition keeps the build deterministic and order-preserving.
                let (mut lo, hi): (Vec<BuildLight>, Vec<BuildLight>) =
                    lights.iter().copied().partition(|l| below(l));
                let mid = lo.len();
                lo.extend(hi);
                lights.copy_from_slice(&lo);
                mid
            }
            None => {
                // Median along the widest axis of the centroids, ties by light index.
                let e = cmax - cmin;
                let dim = if e.x >= e.y && e.x >= e.z {
                    0
                } else if e.y >= e.z {
                    1
                } else {
                    2
                };
                lights.sort_by(|a, b| {
                    a.bounds.centroid()[dim]
                        .total_cmp(&b.bounds.centroid()[dim])
                        .then(a.light.cmp(&b.light))
                });
                lights.len() / 2
            }
        }
    }

    /// The probability of choosing one of the lights at infinity as a group.
    #[inline]
    fn p_infinite(&self) -> f32 {
        let n = self.infinite.len() as f32;
        let tree = if self.nodes.is_empty() { 0.0 } else { 1.0 };
        if n == 0.0 { 0.0 } else { n / (n + tree) }
    }

    /// A light for the point `p` of normal `n` (zero in a medium) from `u` in [0, 1), and
    /// the probability it was chosen with; `None` when `u` falls to the tree and the
    /// root's bound says that no light in it can reach `p`. No allocation.
    #[inline]
    pub fn choose(&self, p: Vec3A, n: Vec3A, u: f32) -> Option<(usize, f32)> {
        let p_inf = self.p_infinite();
        if u < p_inf {
            let k =
                ((u / p_inf * self.infinite.len() as f32) as usize).min(self.infinite.len() - 1);
            return Some((
                self.infinite[k] as usize,
                p_inf / self.infinite.len() as f32,
            ));
        }
        if self.nodes.is_empty() {
            return None;
        }
        let mut u = ((u - p_inf) / (1.0 - p_inf)).min(ONE_MINUS_EPSILON);
        let mut pmf = 1.0 - p_inf;
        let mut at = 0usize;
        loop {
            let node = &self.nodes[at];
            if node.is_leaf() {
                if at == 0 && node.importance(p, n) <= 0.0 {
                    return None;
                }
                return Some((node.index(), pmf));
            }
            let (first, second) = (at + 1, node.index());
            let p0 = self.first_child_probability(first, second, p, n);
            if u < p0 {
                at = first;
                u = (u / p0).min(ONE_MINUS_EPSILON);
                pmf *= p0;
            } else {
                at = second;
                u = ((u - p0) / (1.0 - p0)).min(ONE_MINUS_EPSILON);
                pmf *= 1.0 - p0;
            }
        }
    }

    /// The probability that [`LightBvh::choose`] at `p` (normal `n`) picks light `light`:
    /// the same products, along the light's bit trail.
    #[inline]
    pub fn pmf(&self, p: Vec3A, n: Vec3A, light: usize) -> f32 {
        let Some(&trail) = self.trails.get(light) else {
            return 0.0;
        };
        if trail == 0 {
            return match self.infinite.contains(&(light as u32)) {
                true => self.infinite_pmf(),
                false => 0.0,
            };
        }
        let mut pmf = 1.0 - self.p_infinite();
        // Bits below the leading 1, read from the top down.
        let levels = 63 - trail.leading_zeros();
        let mut at = 0usize;
        for level in (0..levels).rev() {
            let node = &self.nodes[at];
            let (first, second) = (at + 1, node.index());
            let p0 = self.first_child_probability(first, second, p, n);
            if (trail >> level) & 1 == 0 {
                at = first;
                pmf *= p0;
            } else {
                at = second;
                pmf *= 1.0 - p0;
            }
        }
        if at == 0 && self.nodes[0].importance(p, n) <= 0.0 {
            return 0.0;
        }
        pmf
    }

    /// The probability of taking the child `first` rather than `second` at `(p, n)`: in
    /// proportion to their importances. Where both are zero (a parent's looser bound let
    /// the walk in, but neither child's can reach `p`), in proportion to their intensities,
    /// so that no probability is lost and the pmf sums to one (pbrt-v4 gives up there
    /// instead, and its pmf sums to less).
    #[inline]
    fn first_child_probability(&self, first: usize, second: usize, p: Vec3A, n: Vec3A) -> f32 {
        let (a, b) = (&self.nodes[first], &self.nodes[second]);
        // In f64, so that huge importances (a point light at `p`) do not overflow.
        let (i0, i1) = (a.importance(p, n) as f64, b.importance(p, n) as f64);
        let (i0, i1) = (i0.min(f32::MAX as f64), i1.min(f32::MAX as f64));
        if i0 > 0.0 || i1 > 0.0 {
            (i0 / (i0 + i1)) as f32
        } else {
            (a.phi as f64 / (a.phi as f64 + b.phi as f64)) as f32
        }
    }

    /// The probability of each light at infinity, wherever the point.
    #[inline]
    pub fn infinite_pmf(&self) -> f32 {
        if self.infinite.is_empty() {
            0.0
        } else {
            self.p_infinite() / self.infinite.len() as f32
        }
    }
}
