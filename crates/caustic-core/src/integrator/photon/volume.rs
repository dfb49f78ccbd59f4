//! Volume photon maps (Jensen & Christensen, "Efficient Simulation of Light Transport in
//! Scenes with Participating Media using Photon Maps", SIGGRAPH 1998) and the two estimates
//! of the radiance that a ray segment through a medium gathers from them:
//!
//! - **march** (Jensen & Christensen 1998): steps of fixed length along the segment (the
//!   first one jittered), at each the k nearest volume photons of the segment's medium
//!   over the sphere that holds them, `sum p(w_p, -w) Phi_p / (4/3 pi r^3)`, times the
//!   step length and the transmittance to the step;
//! - **beam** (Jarosz, Zwicker & Jensen, "The Beam Radiance Estimate for Volumetric Photon
//!   Mapping", EG 2008): every photon carries a radius (its k-th neighbour's distance) and
//!   every photon whose disc of that radius, facing the ray, the segment crosses gives
//!   `p(w_p, -w) Phi_p T(t_p) / (pi r_p^2)`: the 3-D kernel integrated along the ray, with
//!   no step length. The photons' spheres are bounded by boxes over the kd-tree's nodes
//!   (the tree's own median layout, read as a bounding-volume hierarchy).
//!
//! A photon's power is stored after its flight's weight (`T sigma_s / p(t)` per channel,
//! [`crate::medium::FreeFlight`]): the stored photons are then samples of the density
//! `sigma_s(x) Phi(x, w)`, the source term of in-scattering, in every channel of a
//! chromatic medium; the estimates above need no division by sigma_s.

use super::kdtree::{KdPoint, KdTree, KnnHeap, LEAF_SIZE};
use super::store::{decode_oct, encode_oct16};
use crate::Color;
use crate::geometry::Ray;
use crate::medium::Medium;
use glam::{Vec2, Vec3A};
use rayon::prelude::*;
use std::f32::consts::PI;

/// A photon stored where it scattered in a medium: 40 bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct VolumePhoton {
    /// Where it scattered.
    pub position: [f32; 3],
    /// Its power after the flight's weight (W per channel).
    pub power: [f32; 3],
    /// The radius of its disc in the beam estimate (its k-th neighbour's distance).
    pub radius: f32,
    dir: [u16; 2],
    medium: u16,
    /// Split axis in bits 0-1, [`CAUSTIC_PATH`] in bit 2.
    flags: u8,
    _pad: [u8; 5],
}

const _: () = assert!(std::mem::size_of::<VolumePhoton>() == 40);

/// Flag of a photon of the global pass that came from a light by specular bounces only
/// (light, specular+, medium): the volume caustic map holds that light too.
const CAUSTIC_PATH: u8 = 1 << 2;

impl VolumePhoton {
    /// A photon at `position` of medium `medium`, travelling along unit `dir` when it
    /// scattered.
    pub fn new(position: Vec3A, power: Color, dir: Vec3A, medium: u32) -> Self {
        VolumePhoton {
            position: position.into(),
            power: power.into(),
            radius: 0.0,
            dir: encode_oct16(dir),
            medium: medium.min(u16::MAX as u32) as u16,
            flags: 0,
            _pad: [0; 5],
        }
    }

    /// Marked as having come from a light by specular bounces only.
    pub fn on_caustic_path(mut self) -> Self {
        self.flags |= CAUSTIC_PATH;
        self
    }

    /// Whether it came from a light by specular bounces only (light, specular+, here).
    #[inline]
    pub fn is_caustic_path(&self) -> bool {
        self.flags & CAUSTIC_PATH != 0
    }

    /// Its position.
    #[inline]
    pub fn pos(&self) -> Vec3A {
        Vec3A::from(self.position)
    }

    /// Its power.
    #[inline]
    pub fn power(&self) -> Color {
        Color::from(self.power)
    }

    /// The unit direction it travelled in.
    #[inline]
    pub fn dir(&self) -> Vec3A {
        decode_oct(Vec2::new(self.dir[0] as f32, self.dir[1] as f32) / 65535.0)
    }

    /// The index of the medium it scattered in.
    #[inline]
    pub fn medium(&self) -> u32 {
        self.medium as u32
    }
}

impl KdPoint for VolumePhoton {
    #[inline(always)]
    fn position(&self) -> [f32; 3] {
        self.position
    }
    #[inline(always)]
    fn axis(&self) -> usize {
        (self.flags & 3) as usize
    }
    #[inline(always)]
    fn set_axis(&mut self, axis: usize) {
        self.flags = (self.flags & !3) | axis as u8;
    }
}

/// Which photons of a map an estimate takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VolumePhotons {
    /// All of them.
    All,
    /// All but those of caustic paths (a volume caustic map holds that light).
    NotCausticPaths,
}

impl VolumePhotons {
    #[inline]
    fn takes(self, ph: &VolumePhoton) -> bool {
        self == VolumePhotons::All || !ph.is_caustic_path()
    }
}

/// A volume photon map: the photons in a kd-tree, each with its radius, and for each node
/// of the tree the box around its photons' spheres.
#[derive(Debug, Clone, Default)]
pub struct VolumeMap {
    tree: KdTree<VolumePhoton>,
    /// Box (min, max) over the spheres of the node whose root is item `i`, at `i`.
    boxes: Vec<[Vec3A; 2]>,
    /// The largest radius given to a photon (its k-th neighbour was farther).
    pub max_radius: f32,
    /// The photons per estimate of the march, and the neighbour that gives a radius.
    pub k: usize,
}

/// Photons per piece of the radius computation.
const RADIUS_CHUNK: usize = 1024;

impl VolumeMap {
    /// Builds the map: each photon's radius is the distance to its `k`-th nearest
    /// neighbour in the same medium, at most `max_radius` (in fixed pieces on rayon: the
    /// result does not depend on the number of threads).
    pub fn build(photons: Vec<VolumePhoton>, k: usize, max_radius: f32) -> VolumeMap {
        let k = k.max(1);
        let tree = KdTree::build(photons);
        let max_r2 = max_radius * max_radius;
        let radii: Vec<f32> = tree
            .items()
            .par_chunks(RADIUS_CHUNK)
            .flat_map_iter(|piece| {
                let mut heap = KnnHeap::new(k + 1);
                let tree = &tree;
                piece.iter().map(move |ph| {
                    let m = ph.medium;
                    tree.knn(ph.position, max_r2, &mut heap, |q, d2| {
                        (q.medium == m).then_some(d2)
                    });
                    // The photon itself is its own nearest neighbour.
                    if heap.is_full() {
                        heap.radius2().sqrt().max(f32::MIN_POSITIVE)
                    } else {
                        max_radius
                    }
                })
            })
            .collect();
        let mut items = tree.items().to_vec();
        for (ph, r) in items.iter_mut().zip(&radii) {
            ph.radius = *r;
        }
        // The items keep their tree order (and split axes): the same tree.
        let tree = KdTree::from_built(items);
        let mut boxes = vec![[Vec3A::ZERO; 2]; tree.len()];
        fill_boxes(tree.items(), 0, &mut boxes);
        VolumeMap {
            tree,
            boxes,
            max_radius,
            k,
        }
    }

    /// The photons, in tree order.
    pub fn items(&self) -> &[VolumePhoton] {
        self.tree.items()
    }

    /// Number of photons.
    pub fn len(&self) -> usize {
        self.tree.len()
    }

    /// True if the map holds nothing.
    pub fn is_empty(&self) -> bool {
        self.tree.is_empty()
    }

    /// The beam radiance estimate (Jarosz et al. 2008) along `ray` over parameters
    /// `(0, t_end)` in medium `medium`: the sum over the photons of that medium whose
    /// sphere the ray passes through within the segment of
    /// `p(w_p, -w) Phi_p T(t_p) / (pi r_p^2)`. `rng` serves media whose transmittance is
    /// estimated.
    pub fn beam(
        &self,
        media: &[Medium],
        ray: &Ray,
        t_end: f32,
        medium: u32,
        photons: VolumePhotons,
        rng: &mut impl FnMut() -> f32,
    ) -> Color {
        if self.is_empty() {
            return Color::ZERO;
        }
        let m = &media[medium as usize];
        let phase = m.phase();
        let len = ray.dir.length();
        let w = ray.dir / len;
        let s_end = t_end * len;
        let inv_dir = Vec3A::ONE / w;
        let unit = Ray::new(ray.origin, w);
        let items = self.tree.items();
        let mut sum = Color::ZERO;
        let mut stack = [(0usize, 0usize); 64];
        let mut top = 1;
        stack[0] = (0, items.len());
        while top > 0 {
            top -= 1;
            let (lo, hi) = stack[top];
            let mid = lo + (hi - lo) / 2;
            if !slab_hit(&self.boxes[mid], ray.origin, inv_dir, s_end) {
                continue;
            }
            let mut consider = |ph: &VolumePhoton| {
                if ph.medium() != medium || !photons.takes(ph) {
                    return;
                }
                let v = ph.pos() - ray.origin;
                let s = v.dot(w);
                if !(s > 0.0 && s < s_end) {
                    return;
                }
                let d2 = (v.length_squared() - s * s).max(0.0);
                let r2 = ph.radius * ph.radius;
                if d2 >= r2 {
                    return;
                }
                let tr = m.transmittance(&unit, s, rng);
                let p = phase.p(ph.dir(), -w);
                sum += ph.power() * tr * (p / (PI * r2));
            };
            if hi - lo <= LEAF_SIZE {
                items[lo..hi].iter().for_each(&mut consider);
            } else {
                consider(&items[mid]);
                stack[top] = (lo, mid);
                stack[top + 1] = (mid + 1, hi);
                top += 2;
            }
        }
        sum
    }

    /// The in-scattered radiance per unit length (`sigma_s` times the in-scattered
    /// radiance) at `p` of `medium` towards `-w` (unit), from the `k` nearest photons of
    /// that medium within [`VolumeMap::max_radius`] over the sphere that holds them
    /// (Jensen & Christensen 1998, eq. 8, times sigma_s).
    pub fn source(
        &self,
        media: &[Medium],
        heap: &mut KnnHeap,
        p: Vec3A,
        w: Vec3A,
        medium: u32,
        photons: VolumePhotons,
    ) -> Color {
        if self.is_empty() {
            return Color::ZERO;
        }
        let max_r2 = self.max_radius * self.max_radius;
        let m = medium.min(u16::MAX as u32) as u16;
        self.tree.knn(p.into(), max_r2, heap, |ph, d2| {
            (ph.medium == m && photons.takes(ph)).then_some(d2)
        });
        if heap.is_empty() {
            return Color::ZERO;
        }
        let r2 = if heap.is_full() {
            heap.radius2()
        } else {
            max_r2
        };
        if r2 <= 0.0 {
            return Color::ZERO;
        }
        let phase = media[medium as usize].phase();
        let items = self.tree.items();
        let mut sum = Color::ZERO;
        for &(_, i) in heap.entries() {
            let ph = &items[i as usize];
            sum += ph.power() * phase.p(ph.dir(), -w);
        }
        sum / (4.0 / 3.0 * PI * r2 * r2.sqrt())
    }
}

/// Whether the unit-direction ray from `origin` meets the box within `(0, s_end)`.
#[inline]
fn slab_hit(b: &[Vec3A; 2], origin: Vec3A, inv_dir: Vec3A, s_end: f32) -> bool {
    let t0 = (b[0] - origin) * inv_dir;
    let t1 = (b[1] - origin) * inv_dir;
    let near = t0.min(t1).max_element().max(0.0);
    let far = t0.max(t1).min_element().min(s_end);
    // NaN (a zero direction component on a box face) counts as a hit.
    near <= far || near.is_nan() || far.is_nan()
}

/// Fills `boxes` for the node over `items` (whose first item is item `offset` of the
/// tree) and its descendants; returns the node's box.
fn fill_boxes(items: &[VolumePhoton], offset: usize, boxes: &mut [[Vec3A; 2]]) -> [Vec3A; 2] {
    let n = items.len();
    let mid = n / 2;
    let sphere = |ph: &VolumePhoton| {
        let r = Vec3A::splat(ph.radius);
        [ph.pos() - r, ph.pos() + r]
    };
    let union = |a: [Vec3A; 2], b: [Vec3A; 2]| [a[0].min(b[0]), a[1].max(b[1])];
    let empty = [Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY)];
    let b = if n <= LEAF_SIZE {
        items.iter().map(sphere).fold(empty, union)
    } else {
        let left = fill_boxes(&items[..mid], offset, boxes);
        let right = fill_boxes(&items[mid + 1..], offset + mid + 1, boxes);
        union(union(left, right), sphere(&items[mid]))
    };
    if n > 0 {
        boxes[offset + mid] = b;
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::medium::Homogeneous;

    /// The beam estimate's traversal of the node boxes finds what a scan of every photon
    /// finds.
    #[test]
    fn the_beam_traversal_equals_a_scan_of_every_photon() {
        let mut photons = Vec::new();
        let mut state = 12345u64;
        let mut rnd = || {
            state = crate::sampling::mix64(state.wrapping_add(1));
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        for _ in 0..5000 {
            let p = Vec3A::new(rnd(), rnd(), rnd()) * 2.0 - Vec3A::ONE;
            let d = Vec3A::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5).normalize();
            photons.push(VolumePhoton::new(p, Color::splat(rnd()), d, 0));
        }
        let map = VolumeMap::build(photons, 8, 0.3);
        let media = [Medium::Homogeneous(Homogeneous::new(
            Color::splat(0.2),
            Color::splat(0.5),
            0.4,
        ))];
        for i in 0..50 {
            let o = Vec3A::new(rnd(), rnd(), rnd()) * 3.0 - Vec3A::splat(1.5);
            let d = Vec3A::new(rnd() - 0.5, rnd() - 0.5, rnd() - 0.5) * 2.0;
            let ray = Ray::new(o, d);
            let t_end = 0.5 + i as f32 * 0.05;
            let got = map.beam(&media, &ray, t_end, 0, VolumePhotons::All, &mut || 0.5);
            // The same sum by a scan.
            let (len, w) = (d.length(), d.normalize());
            let mut want = Color::ZERO;
            for ph in map.items() {
                let v = ph.pos() - o;
                let s = v.dot(w);
                let d2 = v.length_squared() - s * s;
                if s > 0.0 && s < t_end * len && d2 < ph.radius * ph.radius {
                    let tr = media[0].transmittance(&Ray::new(o, w), s, &mut || 0.5);
                    let p = media[0].phase().p(ph.dir(), -w);
                    want += ph.power() * tr * (p / (PI * ph.radius * ph.radius));
                }
            }
            let err = (got - want).abs().max_element();
            assert!(err <= 1e-4 * want.max_element() + 1e-9, "{got} vs {want}");
        }
    }
}
