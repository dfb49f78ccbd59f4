//! An 8-wide BVH: each node holds the boxes of up to eight children in structure-of-arrays
//! form, tested against a ray in two passes of 4-lane arithmetic, and leaves hold
//! triangles four to a packet ([`Tri4`]) or single spheres. This is the shape of Embree's
//! BVH8 with `Triangle4` leaves (Wald et al. 2014); the tree itself comes from obvhs's
//! binary PLOC build (Meister and Bittner 2018) with reinsertion, cut into leaves of one or
//! two packets where a subtree holds at most eight triangles, and widened by pulling up the children of the
//! largest children (Wald et al. 2008).
//!
//! Traversal visits the nearest child first and keeps the others on a stack with their
//! entry distance, skipping any whose box begins beyond the closest hit so far; shadow
//! rays stop at the first accepted hit.

use super::tri4::{LANES, ShearedRay, Tri4};
use super::{Hit, Shape};
use crate::geometry::{Bounds, Ray, Sphere, Triangle, gamma};
use glam::{Vec3A, Vec4};
use obvhs::aabb::Aabb;
use obvhs::bvh2::Bvh2;
use obvhs::bvh2::builder::build_bvh2;
use obvhs::{Boundable, BvhBuildParams};
use rayon::prelude::*;
use std::mem::MaybeUninit;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// Children per node: eight, tested as two 4-lane halves. Eight halves the tree's depth
/// against four, and with it the chain of dependent node loads that a ray waits on in a
/// mesh larger than the caches (perf: the first load of a node was most of the traversal's
/// time with four).
const WIDTH: usize = 8;

/// Lanes of a box test.
const HALF: usize = 4;

/// The most triangles in one leaf: two packets. With one packet at most, 47 % of the
/// bunny's nodes had just two children, both packets of a subtree of five to eight
/// triangles: a node visit (a dependent load, mostly a cache miss) to choose between two
/// packet tests. Leaves of up to two packets, `cargo bench --bench kernel_ratio` against
/// Embree, one run each: 1.31M-triangle bumpy sphere primary 0.576 -> 0.674, bounce 0.506
/// -> 0.593, any hit 0.579 -> 0.666; bunny 0.577 -> 0.651, 0.540 -> 0.614, 0.673 -> 0.768.
/// Three packets (12) and four (16) were slower on the bunny (0.613 and 0.601 primary).
const LEAF_MAX_TRIANGLES: u32 = 8;

/// Marks a binary subtree that cannot become one leaf (a sphere in it, or too many
/// triangles).
const NOT_A_PACKET: u32 = u32::MAX;

/// A child reference: a node index, or (top bit set) a leaf: [`LEAF_SPHERES`] for spheres,
/// packet count - 1 in bits 27..30, first packet (or sphere) in bits 0..27.
type ChildRef = u32;
const LEAF: u32 = 1 << 31;
const LEAF_SPHERES: u32 = 1 << 30;
const COUNT_SHIFT: u32 = 27;
const INDEX_MASK: u32 = (1 << COUNT_SHIFT) - 1;
/// An empty child slot (its box is empty, so it is never entered).
const NO_CHILD: ChildRef = u32::MAX;

/// Eight child boxes: `halves[h][2 * axis]` the low sides of children `4h..4h + 4`,
/// `halves[h][2 * axis + 1]` the high ones. The child references and the first half come
/// first: a node of at most four children (most of those near the leaves) is read from
/// its first two cache lines.
#[derive(Debug, Clone, Copy)]
#[repr(C, align(64))]
struct Node8 {
    children: [ChildRef; WIDTH],
    halves: [[Vec4; 6]; 2],
}

impl Node8 {
    /// No children: low sides at +inf, high at -inf, which every ray misses.
    const EMPTY: Node8 = Node8 {
        children: [NO_CHILD; WIDTH],
        halves: [[
            Vec4::INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::INFINITY,
            Vec4::NEG_INFINITY,
            Vec4::INFINITY,
            Vec4::NEG_INFINITY,
        ]; 2],
    };

    fn set_child(&mut self, slot: usize, aabb: &Aabb, child: ChildRef) {
        let (half, lane) = (slot / HALF, slot % HALF);
        for axis in 0..3 {
            for (side, value) in [(0, aabb.min[axis]), (1, aabb.max[axis])] {
                let mut lanes = self.halves[half][2 * axis + side].to_array();
                lanes[lane] = value;
                self.halves[half][2 * axis + side] = Vec4::from_array(lanes);
            }
        }
        self.children[slot] = child;
    }
}

/// A ray prepared for box tests: its inverse direction and, per axis, which side of a box
/// it enters first (the low side when the direction is positive, +0 included).
#[derive(Debug, Clone, Copy)]
struct BoxRay {
    origin: [Vec4; 3],
    inv_dir: [Vec4; 3],
    near_side: [usize; 3],
}

/// Slab distances are exact to 3 rounding steps; growing the far one by 1 + 2 gamma(3)
/// makes the test conservative (pbrt-v4, 6.8.2): a ray that meets a triangle never misses
/// its box, even a flat one.
fn far_growth() -> f32 {
    1.0 + 2.0 * gamma(3)
}

impl BoxRay {
    fn new(ray: &Ray) -> BoxRay {
        let inv = Vec3A::ONE / ray.dir;
        let negative = inv.is_negative_bitmask();
        let side = |axis: usize| 2 * axis + ((negative >> axis) & 1) as usize;
        BoxRay {
            origin: [0, 1, 2].map(|a| Vec4::splat(ray.origin[a])),
            inv_dir: [0, 1, 2].map(|a| Vec4::splat(inv[a])),
            near_side: [side(0), side(1), side(2)],
        }
    }

    /// The children of `node` the ray enters within `(0, t_max)`: a bit per slot, and the
    /// entry distances.
    ///
    /// A slab distance is NaN only for a ray with a zero direction component whose origin
    /// lies in that side's plane; the ray then runs inside the slab, and the argument order
    /// of `max`/`min` (SSE returns the second operand when either is NaN) drops it.
    #[inline]
    fn hits(&self, node: &Node8, t_max: f32) -> (u32, [f32; WIDTH]) {
        let mut mask = 0;
        let mut entry = [0.0; WIDTH];
        // Children fill the slots in order; most nodes near the leaves have four or fewer.
        let halves = if node.children[HALF] == NO_CHILD {
            1
        } else {
            2
        };
        for half in 0..halves {
            let mut near = Vec4::ZERO;
            let mut far = Vec4::INFINITY;
            for axis in 0..3 {
                let n = self.near_side[axis];
                let f = n ^ 1;
                let t_near = (node.halves[half][n] - self.origin[axis]) * self.inv_dir[axis];
                let t_far = (node.halves[half][f] - self.origin[axis]) * self.inv_dir[axis];
                near = t_near.max(near);
                far = t_far.min(far);
            }
            let far = (far * Vec4::splat(far_growth())).min(Vec4::splat(t_max));
            mask |= near.cmple(far).bitmask() << (HALF * half);
            near.write_to_slice(&mut entry[HALF * half..HALF * (half + 1)]);
        }
        (mask, entry)
    }
}

/// What a tree is made of, for `caustic check` and for tuning the build.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BvhLayout {
    /// Inner nodes.
    pub nodes: usize,
    /// Triangle packets.
    pub packets: usize,
    /// Triangles in them (at most four per packet).
    pub packed_triangles: usize,
}

/// The tree.
pub struct Bvh8 {
    nodes: Vec<Node8>,
    packets: Vec<Tri4>,
    spheres: Vec<(Sphere, u32)>,
    /// Per primitive (the caller's index), where it is stored: packet * 4 + lane for a
    /// triangle, [`LEAF_SPHERES`] | index for a sphere. Made on the first call of
    /// [`Bvh8::shape`]: tracing never reads it (a hit carries its shape), and it costs 4
    /// bytes a triangle.
    locations: OnceLock<Vec<u32>>,
    /// Primitives in the tree.
    len: usize,
    /// Stack entries a traversal can need (seven per level, plus one).
    stack_need: usize,
}

/// Buffers for building leaves, reused from leaf to leaf.
#[derive(Default)]
struct LeafScratch {
    prims: Vec<u32>,
    stack: Vec<usize>,
    tris: Vec<(Triangle, u32)>,
    spheres: Vec<(Sphere, u32)>,
}

/// Wide levels built before the rest of the tree is split into subtrees built in parallel:
/// two levels leave up to 64 subtrees, enough to keep the threads of a workstation busy.
const SEQUENTIAL_LEVELS: usize = 2;

/// Binary levels whose post-order pass forks onto rayon in [`packet_sizes`].
const PARALLEL_BINARY_LEVELS: usize = 8;

/// A wide subtree built on its own: its nodes, packets and spheres, indexed from 0, and
/// the inner binary children it leaves to others ([`Part::deferred`]).
#[derive(Default)]
struct Part {
    nodes: Vec<Node8>,
    packets: Vec<Tri4>,
    spheres: Vec<(Sphere, u32)>,
    /// Stack entries its traversal can need, counted from the tree's root.
    stack_need: usize,
    /// Whether some leaf became a node of a triangle leaf and a sphere leaf.
    mixed_leaves: bool,
    /// (binary node, wide node, slot, wide depth) of each child left unbuilt.
    deferred: Vec<(usize, usize, usize, usize)>,
}

/// The binary tree and what the wide build reads of it.
struct Source<'a> {
    bvh2: &'a Bvh2,
    packets: &'a [u32],
    shapes: &'a [Shape],
}

impl Source<'_> {
    /// Whether binary node `n` becomes a leaf of the wide tree.
    fn is_leaf(&self, n: usize) -> bool {
        self.bvh2.nodes[n].is_leaf() || self.packets[n] != NOT_A_PACKET
    }
}

/// A primitive's box for the binary build.
struct PrimBox(Bounds);

impl Boundable for PrimBox {
    fn aabb(&self) -> Aabb {
        Aabb::new(self.0.min, self.0.max)
    }
}

/// Entries of the traversal stack kept on the thread's stack; deeper trees use the heap.
const INLINE_STACK: usize = 256;

impl Bvh8 {
    /// Builds the tree over `shapes` (at least one), on all rayon threads.
    ///
    /// The wide tree's top two levels are built first; the subtrees below them
    /// are built in parallel and appended in order, so the tree (its shape, child order and
    /// packets, hence every hit) is the same on any number of threads.
    pub fn build(shapes: &[Shape]) -> Bvh8 {
        assert!(!shapes.is_empty(), "a BVH needs a primitive");
        let boxes: Vec<PrimBox> = shapes.par_iter().map(|s| PrimBox(s.bounds())).collect();
        // Leaves of one primitive: `packet_sizes` decides which subtrees become packets.
        // obvhs's second reinsertion pass follows its leaf collapsing, which is not run here.
        let params = BvhBuildParams {
            max_prims_per_leaf: 1,
            post_collapse_reinsertion_batch_ratio_multiplier: 0.0,
            ..BvhBuildParams::medium_build()
        };
        let bvh2 = build_bvh2(&boxes, params, &mut Duration::default());
        drop(boxes);
        let packets = packet_sizes(&bvh2, shapes);
        let source = Source {
            bvh2: &bvh2,
            packets: &packets,
            shapes,
        };
        let mut top = Part::widen(&source, 0, 0, Some(SEQUENTIAL_LEVELS));
        let deferred = std::mem::take(&mut top.deferred);
        let parts: Vec<Part> = deferred
            .par_iter()
            .map(|&(binary, _, _, depth)| Part::widen(&source, binary, depth, None))
            .collect();
        for (&(_, wide, slot, _), part) in deferred.iter().zip(parts) {
            top.nodes[wide].children[slot] = top.nodes.len() as ChildRef;
            top.append(part);
        }
        // Appending the parts grew the arrays by doubling: up to half of each unused.
        top.nodes.shrink_to_fit();
        top.packets.shrink_to_fit();
        top.spheres.shrink_to_fit();
        Bvh8 {
            stack_need: top.stack_need + if top.mixed_leaves { WIDTH - 1 } else { 0 },
            nodes: top.nodes,
            packets: top.packets,
            spheres: top.spheres,
            locations: OnceLock::new(),
            len: shapes.len(),
        }
    }

    /// Where each primitive is stored (see [`Bvh8::locations`]).
    fn make_locations(&self) -> Vec<u32> {
        let mut locations = vec![0; self.len];
        for (p, packet) in self.packets.iter().enumerate() {
            for (lane, &prim) in packet.prims.iter().enumerate() {
                if prim != u32::MAX {
                    locations[prim as usize] = (p * LANES + lane) as u32;
                }
            }
        }
        for (i, &(_, prim)) in self.spheres.iter().enumerate() {
            locations[prim as usize] = LEAF_SPHERES | i as u32;
        }
        locations
    }

    /// The shape of primitive `prim` (the caller's index), from where the tree stores it.
    /// The first call makes the table of locations (4 bytes a primitive).
    #[inline]
    pub fn shape(&self, prim: u32) -> Shape {
        let locations = self.locations.get_or_init(|| self.make_locations());
        self.shape_at(locations[prim as usize])
    }

    /// The shape stored at `at` (a value of `locations`).
    #[inline]
    fn shape_at(&self, at: u32) -> Shape {
        if at & LEAF_SPHERES != 0 {
            Shape::Sphere(self.spheres[(at & !LEAF_SPHERES) as usize].0)
        } else {
            let packet = &self.packets[at as usize / LANES];
            Shape::Triangle(packet.triangle(at as usize % LANES))
        }
    }

    /// Its nodes, packets and the triangles they hold.
    pub fn layout(&self) -> BvhLayout {
        BvhLayout {
            nodes: self.nodes.len(),
            packets: self.packets.len(),
            packed_triangles: self
                .packets
                .iter()
                .map(|p| p.prims.iter().filter(|&&prim| prim != u32::MAX).count())
                .sum(),
        }
    }

    /// Bytes held.
    pub fn memory_bytes(&self) -> usize {
        self.locations.get().map_or(0, |l| l.capacity() * 4)
            + self.nodes.capacity() * size_of::<Node8>()
            + self.packets.capacity() * size_of::<Tri4>()
            + self.spheres.capacity() * size_of::<(Sphere, u32)>()
    }

    /// The nearest hit in `(0, ray.t_max)` that `accept(prim, t, b)` accepts.
    #[inline]
    pub fn closest_hit(
        &self,
        ray: &Ray,
        accept: impl Fn(u32, f32, [f32; 3]) -> bool,
    ) -> Option<Hit> {
        if self.stack_need <= INLINE_STACK {
            let mut stack = [MaybeUninit::uninit(); INLINE_STACK];
            self.closest_with(ray, &accept, &mut stack)
        } else {
            let mut stack = vec![MaybeUninit::uninit(); self.stack_need];
            self.closest_with(ray, &accept, &mut stack)
        }
    }

    /// True if anything that `accept` accepts lies on `(0, ray.t_max)`.
    #[inline]
    pub fn occluded(&self, ray: &Ray, accept: impl Fn(u32, f32, [f32; 3]) -> bool) -> bool {
        if self.stack_need <= INLINE_STACK {
            let mut stack = [MaybeUninit::uninit(); INLINE_STACK];
            self.occluded_with(ray, &accept, &mut stack)
        } else {
            let mut stack = vec![MaybeUninit::uninit(); self.stack_need];
            self.occluded_with(ray, &accept, &mut stack)
        }
    }

    #[inline]
    fn closest_with(
        &self,
        ray: &Ray,
        accept: &impl Fn(u32, f32, [f32; 3]) -> bool,
        stack: &mut [MaybeUninit<(ChildRef, f32)>],
    ) -> Option<Hit> {
        let boxes = BoxRay::new(ray);
        let sheared = ShearedRay::new(ray);
        let mut t_max = ray.t_max;
        // The closest accepted hit so far and where it is stored (see `locations`).
        let mut best: Option<(f32, u32, [f32; 3], u32)> = None;
        let mut depth = 0;
        let mut current: ChildRef = 0;
        loop {
            if current & LEAF == 0 {
                let node = &self.nodes[current as usize];
                let (mut mask, near) = boxes.hits(node, t_max);
                if mask != 0 {
                    // Nearest child next; the others onto the stack, farthest deepest.
                    let mut order = [(0.0f32, 0u32); WIDTH];
                    let mut count = 0;
                    while mask != 0 {
                        let slot = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let entry = (near[slot], node.children[slot]);
                        let mut i = count;
                        while i > 0 && order[i - 1].0 < entry.0 {
                            order[i] = order[i - 1];
                            i -= 1;
                        }
                        order[i] = entry;
                        count += 1;
                    }
                    for &(t, child) in &order[..count - 1] {
                        self.prefetch(child);
                        stack[depth].write((child, t));
                        depth += 1;
                    }
                    current = order[count - 1].1;
                    continue;
                }
            } else {
                let first = (current & INDEX_MASK) as usize;
                let count = ((current >> COUNT_SHIFT) & 0b111) as usize + 1;
                if current & LEAF_SPHERES == 0 {
                    for (p, packet) in self.packets[first..first + count].iter().enumerate() {
                        let hits = packet.intersect(&sheared, t_max);
                        let mut mask = hits.mask;
                        while mask != 0 {
                            let lane = mask.trailing_zeros() as usize;
                            mask &= mask - 1;
                            let (t, b) = hits.lane(lane);
                            let prim = packet.prims[lane];
                            if t < t_max && accept(prim, t, b) {
                                t_max = t;
                                best = Some((t, prim, b, ((first + p) * LANES + lane) as u32));
                            }
                        }
                    }
                } else {
                    for (i, &(sphere, prim)) in
                        self.spheres[first..first + count].iter().enumerate()
                    {
                        let bounded = Ray { t_max, ..*ray };
                        if let Some(t) = sphere.intersect(&bounded)
                            && accept(prim, t, [0.0; 3])
                        {
                            t_max = t;
                            best = Some((t, prim, [0.0; 3], LEAF_SPHERES | (first + i) as u32));
                        }
                    }
                }
            }
            // The next stacked child whose box begins before the closest hit.
            loop {
                if depth == 0 {
                    return best.map(|(t, prim, b, at)| Hit {
                        t,
                        prim,
                        b,
                        shape: self.shape_at(at),
                    });
                }
                depth -= 1;
                // SAFETY: every entry below `depth` was written by the push that raised it.
                let (child, near) = unsafe { stack[depth].assume_init() };
                if near <= t_max {
                    current = child;
                    break;
                }
            }
        }
    }

    /// Asks for the node or first packet behind `child` to be brought into the cache while
    /// its siblings are traversed (Embree does the same): in a mesh larger than the caches
    /// the node load is where traversal waits.
    #[inline(always)]
    fn prefetch(&self, child: ChildRef) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
            let index = (child & INDEX_MASK) as usize;
            let address = if child & LEAF == 0 {
                self.nodes.as_ptr().wrapping_add(index) as *const i8
            } else if child & LEAF_SPHERES == 0 {
                self.packets.as_ptr().wrapping_add(index) as *const i8
            } else {
                return;
            };
            // SAFETY: a prefetch never faults, whatever the address; these are in bounds.
            unsafe {
                // A node's first two lines hold up to four children; a packet spans three.
                for line in 0..3 {
                    _mm_prefetch::<_MM_HINT_T0>(address.wrapping_add(64 * line));
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = child;
    }

    #[inline]
    fn occluded_with(
        &self,
        ray: &Ray,
        accept: &impl Fn(u32, f32, [f32; 3]) -> bool,
        stack: &mut [MaybeUninit<ChildRef>],
    ) -> bool {
        let boxes = BoxRay::new(ray);
        let sheared = ShearedRay::new(ray);
        let mut depth = 0;
        stack[0].write(0);
        depth += 1;
        while depth > 0 {
            depth -= 1;
            // SAFETY: every entry below `depth` was written by the push that raised it.
            let current = unsafe { stack[depth].assume_init() };
            if current & LEAF == 0 {
                let node = &self.nodes[current as usize];
                let (mut mask, _) = boxes.hits(node, ray.t_max);
                while mask != 0 {
                    let slot = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    self.prefetch(node.children[slot]);
                    stack[depth].write(node.children[slot]);
                    depth += 1;
                }
                continue;
            }
            let first = (current & INDEX_MASK) as usize;
            let count = ((current >> COUNT_SHIFT) & 0b111) as usize + 1;
            if current & LEAF_SPHERES == 0 {
                for packet in &self.packets[first..first + count] {
                    let hits = packet.intersect(&sheared, ray.t_max);
                    let mut mask = hits.mask;
                    while mask != 0 {
                        let lane = mask.trailing_zeros() as usize;
                        mask &= mask - 1;
                        let (t, b) = hits.lane(lane);
                        if accept(packet.prims[lane], t, b) {
                            return true;
                        }
                    }
                }
            } else {
                for &(sphere, prim) in &self.spheres[first..first + count] {
                    if let Some(t) = sphere.intersect(ray)
                        && accept(prim, t, [0.0; 3])
                    {
                        return true;
                    }
                }
            }
        }
        false
    }
}

impl Part {
    /// The wide subtree of inner binary node `root` (or, at the tree's root, of a leaf),
    /// whose wide node sits at `depth`; with `stop`, its inner children at that depth are
    /// left in [`Part::deferred`] instead of built.
    fn widen(source: &Source, root: usize, depth: usize, stop: Option<usize>) -> Part {
        let bvh2 = source.bvh2;
        let mut part = Part {
            nodes: vec![Node8::EMPTY],
            stack_need: 4,
            ..Part::default()
        };
        // Buffers reused by every leaf: allocating them per leaf was most of this pass.
        let mut scratch = LeafScratch::default();
        if source.is_leaf(root) {
            let leaf = part.leaf(source, root, &mut scratch);
            part.nodes[0].set_child(0, bvh2.nodes[root].aabb(), leaf);
            return part;
        }
        // (binary node, wide node it becomes, depth of the wide node)
        let mut work = vec![(root, 0usize, depth)];
        while let Some((binary, wide, depth)) = work.pop() {
            // Each level pushes at most seven children (eight, less the one popped).
            part.stack_need = part.stack_need.max((WIDTH - 1) * (depth + 1) + 1);
            let first = bvh2.nodes[binary].first_index as usize;
            let mut slots = [0usize; WIDTH];
            (slots[0], slots[1]) = (first, first + 1);
            let mut count = 2;
            // Open the largest inner child until eight children or only leaves remain.
            while count < WIDTH {
                let largest = slots[..count]
                    .iter()
                    .enumerate()
                    .filter(|&(_, &c)| !source.is_leaf(c))
                    .max_by(|a, b| {
                        let area = |c: usize| bvh2.nodes[c].aabb().half_area();
                        area(*a.1).total_cmp(&area(*b.1))
                    })
                    .map(|(slot, _)| slot);
                let Some(slot) = largest else { break };
                // Out with the opened child (the last takes its place), in with its two.
                let first = bvh2.nodes[slots[slot]].first_index as usize;
                slots[slot] = slots[count - 1];
                (slots[count - 1], slots[count]) = (first, first + 1);
                count += 1;
            }
            for (slot, &child) in slots[..count].iter().enumerate() {
                let reference = if source.is_leaf(child) {
                    part.leaf(source, child, &mut scratch)
                } else if stop == Some(depth + 1) {
                    part.deferred.push((child, wide, slot, depth + 1));
                    NO_CHILD
                } else {
                    part.nodes.push(Node8::EMPTY);
                    let index = part.nodes.len() - 1;
                    work.push((child, index, depth + 1));
                    index as ChildRef
                };
                part.nodes[wide].set_child(slot, bvh2.nodes[child].aabb(), reference);
            }
        }
        part
    }

    /// The leaf for binary subtree `binary`: its triangles in packets, or its spheres; a
    /// leaf holding both becomes a node with one leaf of each.
    fn leaf(&mut self, source: &Source, binary: usize, scratch: &mut LeafScratch) -> ChildRef {
        let node = &source.bvh2.nodes[binary];
        let LeafScratch {
            prims,
            stack,
            tris,
            spheres,
        } = scratch;
        prims.clear();
        tris.clear();
        spheres.clear();
        subtree_prims(source.bvh2, binary, prims, stack);
        for &prim in prims.iter() {
            match source.shapes[prim as usize] {
                Shape::Triangle(t) => tris.push((t, prim)),
                Shape::Sphere(s) => spheres.push((s, prim)),
            }
        }
        let (tris, spheres) = (&*tris, &*spheres);
        let tri_leaf = |part: &mut Part| {
            let first = part.packets.len();
            part.packets.extend(tris.chunks(LANES).map(Tri4::new));
            leaf_ref(0, first, part.packets.len() - first)
        };
        let sphere_leaf = |part: &mut Part| {
            let first = part.spheres.len();
            part.spheres.extend_from_slice(spheres);
            leaf_ref(LEAF_SPHERES, first, spheres.len())
        };
        match (tris.is_empty(), spheres.is_empty()) {
            (false, true) => tri_leaf(self),
            (true, false) => sphere_leaf(self),
            _ => {
                let mut both = Node8::EMPTY;
                let tris_ref = tri_leaf(self);
                let spheres_ref = sphere_leaf(self);
                // Both halves under the binary leaf's box: exact enough for a rare case.
                both.set_child(0, node.aabb(), tris_ref);
                both.set_child(1, node.aabb(), spheres_ref);
                self.nodes.push(both);
                self.mixed_leaves = true;
                (self.nodes.len() - 1) as ChildRef
            }
        }
    }

    /// Appends `other` (whose root becomes node `self.nodes.len()`), moving its
    /// references past what `self` already holds.
    fn append(&mut self, other: Part) {
        let (nodes, packets, spheres) = (self.nodes.len(), self.packets.len(), self.spheres.len());
        let moved = |child: ChildRef| {
            let offset = if child == NO_CHILD {
                return child;
            } else if child & LEAF == 0 {
                nodes
            } else if child & LEAF_SPHERES == 0 {
                packets
            } else {
                spheres
            };
            let index = (child & INDEX_MASK) as usize + offset;
            assert!(
                index <= INDEX_MASK as usize,
                "a BVH of more than 2^27 nodes or packets"
            );
            (child & !INDEX_MASK) | index as ChildRef
        };
        self.nodes.extend(other.nodes.into_iter().map(|mut node| {
            node.children = node.children.map(moved);
            node
        }));
        self.packets.extend(other.packets);
        self.spheres.extend(other.spheres);
        self.stack_need = self.stack_need.max(other.stack_need);
        self.mixed_leaves |= other.mixed_leaves;
    }
}

/// Per binary node, the triangles under it if they are few enough for one leaf (and no
/// sphere is among them), else [`NOT_A_PACKET`]. A subtree of at most
/// [`LEAF_MAX_TRIANGLES`] triangles is always a leaf: one packet test costs about what one
/// box test does, and splitting it would add a box test over the same area to the packet
/// tests below (SAH, MacDonald and Booth 1990, with a packet's cost independent of how many
/// lanes it fills).
fn packet_sizes(bvh2: &Bvh2, shapes: &[Shape]) -> Vec<u32> {
    // Without spheres every leaf is all triangles; looking each primitive up was a cache
    // miss per leaf.
    let has_spheres = shapes.iter().any(|s| matches!(s, Shape::Sphere(_)));
    let sizes: Vec<AtomicU32> = (0..bvh2.nodes.len())
        .map(|_| AtomicU32::new(NOT_A_PACKET))
        .collect();
    let pass = SizePass {
        bvh2,
        shapes,
        has_spheres,
        sizes: &sizes,
    };
    pass.subtree(0, 0);
    sizes.into_iter().map(AtomicU32::into_inner).collect()
}

/// The post-order pass of [`packet_sizes`]: its top binary levels fork onto rayon, each
/// subtree below them runs over an explicit stack. Every node's size is written once, by
/// the task that owns its subtree (relaxed atomics: plain stores on x86).
struct SizePass<'a> {
    bvh2: &'a Bvh2,
    shapes: &'a [Shape],
    has_spheres: bool,
    sizes: &'a [AtomicU32],
}

impl SizePass<'_> {
    /// The size of binary node `n` at binary depth `depth`, its subtree's written.
    fn subtree(&self, n: usize, depth: usize) -> u32 {
        let node = &self.bvh2.nodes[n];
        if depth >= PARALLEL_BINARY_LEVELS || node.is_leaf() {
            return self.sequential(n);
        }
        let first = node.first_index as usize;
        let (a, b) = rayon::join(
            || self.subtree(first, depth + 1),
            || self.subtree(first + 1, depth + 1),
        );
        self.set(n, inner_size(a, b))
    }

    /// The size of `n`, its subtree's written, in one thread. Post-order over an explicit
    /// stack of (node, children done): no allocation per leaf (one per leaf made this pass
    /// 0.31 s of a 1.1M-triangle mesh's 1.0 s build).
    fn sequential(&self, n: usize) -> u32 {
        let nodes = &self.bvh2.nodes;
        let mut stack = vec![(n, false)];
        while let Some((m, done)) = stack.pop() {
            let node = &nodes[m];
            if node.is_leaf() {
                self.set(m, self.leaf_size(m));
            } else if done {
                let first = node.first_index as usize;
                let get = |c: usize| self.sizes[c].load(Ordering::Relaxed);
                self.set(m, inner_size(get(first), get(first + 1)));
            } else {
                let first = node.first_index as usize;
                stack.extend([(m, true), (first, false), (first + 1, false)]);
            }
        }
        self.sizes[n].load(Ordering::Relaxed)
    }

    fn set(&self, n: usize, size: u32) -> u32 {
        self.sizes[n].store(size, Ordering::Relaxed);
        size
    }

    /// A binary leaf's size: its triangle count if it holds only triangles and fits a packet.
    fn leaf_size(&self, n: usize) -> u32 {
        let node = &self.bvh2.nodes[n];
        let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
        let all_triangles = !self.has_spheres
            || self.bvh2.primitive_indices[range]
                .iter()
                .all(|&p| matches!(self.shapes[p as usize], Shape::Triangle(_)));
        if all_triangles && node.prim_count as usize <= LANES {
            node.prim_count
        } else {
            NOT_A_PACKET
        }
    }
}

/// An inner node's size from its children's: their sum while it fits one leaf.
fn inner_size(a: u32, b: u32) -> u32 {
    if a != NOT_A_PACKET && b != NOT_A_PACKET && a + b <= LEAF_MAX_TRIANGLES {
        a + b
    } else {
        NOT_A_PACKET
    }
}

/// The primitives (the caller's indices) in the leaves under binary node `n`, appended
/// to `prims`; `stack` is scratch space.
fn subtree_prims(bvh2: &Bvh2, n: usize, prims: &mut Vec<u32>, stack: &mut Vec<usize>) {
    stack.clear();
    stack.push(n);
    while let Some(n) = stack.pop() {
        let node = &bvh2.nodes[n];
        if node.is_leaf() {
            let range = node.first_index as usize..(node.first_index + node.prim_count) as usize;
            prims.extend_from_slice(&bvh2.primitive_indices[range]);
        } else {
            stack.extend([node.first_index as usize, node.first_index as usize + 1]);
        }
    }
}

/// A leaf reference of `kind` (0 or [`LEAF_SPHERES`]) over `count` items from `first`.
fn leaf_ref(kind: u32, first: usize, count: usize) -> ChildRef {
    assert!(
        (1..=8).contains(&count) && first <= INDEX_MASK as usize,
        "a BVH leaf of {count} items at {first} does not fit its reference"
    );
    LEAF | kind | ((count as u32 - 1) << COUNT_SHIFT) | first as u32
}
