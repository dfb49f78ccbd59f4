//! A kd-tree over a flat array of points (the left-balanced photon map tree of Jensen,
//! "Realistic Image Synthesis Using Photon Mapping", 2001, ch. 6): no pointers, built in
//! O(n log n) by median selection,
//! queried for the k nearest points within a maximum radius with a bounded max-heap.
//!
//! Layout: the tree over `items[lo..hi]` has its root at the median `m = lo + (hi - lo) / 2`,
//! its left subtree over `items[lo..m]` and its right subtree over `items[m + 1..hi]`. Every
//! point of the left subtree is at most the root's coordinate on the root's split axis,
//! every point of the right subtree at least. The split axis (the longest side of the range's
//! bounding box, from a sample of about 4096 of its points in larger ranges) is kept in the
//! item itself ([`KdPoint::set_axis`]), so a photon pays one byte for it. Ranges of at most
//! [`LEAF_SIZE`] points are leaves, scanned in full.
//!
//! The k-nearest and the nearest-point query are one traversal with two collectors of what
//! is found: a bounded max-heap ([`KnnHeap`]) and the best so far.

use rayon::join;

/// Ranges this small are not split: a query scans them.
pub const LEAF_SIZE: usize = 6;

/// Ranges larger than this are built on two threads.
const PARALLEL_BUILD: usize = 1 << 14;
/// Points sampled, at most (about), to choose a range's split axis.
const BOUNDS_SAMPLE: usize = 1 << 12;

/// A point the tree can hold.
pub trait KdPoint: Send {
    /// Its position.
    fn position(&self) -> [f32; 3];
    /// The split axis stored by [`KdPoint::set_axis`] (0, 1 or 2).
    fn axis(&self) -> usize;
    /// Stores the split axis of the node this item is the root of.
    fn set_axis(&mut self, axis: usize);
}

/// A kd-tree over `T`, owning its items in tree order.
#[derive(Clone)]
pub struct KdTree<T> {
    items: Vec<T>,
}

/// Shows the size only: a photon map holds millions of items.
impl<T> std::fmt::Debug for KdTree<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("KdTree")
            .field("len", &self.items.len())
            .finish_non_exhaustive()
    }
}

impl<T> Default for KdTree<T> {
    fn default() -> Self {
        KdTree { items: Vec::new() }
    }
}

impl<T: KdPoint> KdTree<T> {
    /// Builds the tree (reorders `items`). Deterministic: the result depends only on the
    /// input order, not on the number of threads.
    pub fn build(mut items: Vec<T>) -> Self {
        build_range(&mut items);
        KdTree { items }
    }

    /// A tree of `items` already in tree order (the items of a built tree, changed in
    /// place without moving them).
    pub(super) fn from_built(items: Vec<T>) -> Self {
        KdTree { items }
    }

    /// The items, in tree order.
    pub fn items(&self) -> &[T] {
        &self.items
    }

    /// Number of items.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// True if the tree holds nothing.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The at most `heap.capacity()` nearest items to `q` within `sqrt(max_dist2)`, into
    /// `heap` (cleared first; unordered). `key(item, dist2)` rejects an item (`None`) or
    /// gives the squared distance it is ranked by, which must be at least `dist2` (e.g. a
    /// metric that stretches one direction, for a disc-shaped search).
    #[inline]
    pub fn knn<F>(&self, q: [f32; 3], max_dist2: f32, heap: &mut KnnHeap, key: F)
    where
        F: Fn(&T, f32) -> Option<f32>,
    {
        heap.clear(max_dist2);
        if heap.k == 0 || self.items.is_empty() {
            return;
        }
        self.search(q, heap, &key);
    }

    /// The nearest item within `sqrt(max_dist2)` by `key` (as for [`KdTree::knn`]): its
    /// index and ranking distance.
    #[inline]
    pub fn nearest<F>(&self, q: [f32; 3], max_dist2: f32, key: F) -> Option<(usize, f32)>
    where
        F: Fn(&T, f32) -> Option<f32>,
    {
        self.nearest_approx(q, max_dist2, 1.0, key)
    }

    /// Like [`KdTree::nearest`], but a subtree is skipped unless it could hold an item
    /// `slack` times nearer than the best found so far: the item returned is at most
    /// `slack` times farther than the nearest (`slack = 1` is exact).
    #[inline]
    pub fn nearest_approx<F>(
        &self,
        q: [f32; 3],
        max_dist2: f32,
        slack: f32,
        key: F,
    ) -> Option<(usize, f32)>
    where
        F: Fn(&T, f32) -> Option<f32>,
    {
        let mut best = Nearest {
            index: u32::MAX,
            dist2: max_dist2,
            shrink2: 1.0 / (slack * slack).max(1.0),
        };
        if !self.items.is_empty() {
            self.search(q, &mut best, &key);
        }
        (best.index != u32::MAX).then_some((best.index as usize, best.dist2))
    }

    /// The one traversal of both queries, without recursion: down the nearer sides to a
    /// leaf, leaving each node and its far side on a stack; then, latest first, each node is
    /// considered and its far side searched if its splitting plane is within the
    /// collector's pruning distance (the order of a recursive search: near side, node, far
    /// side).
    fn search<C, F>(&self, q: [f32; 3], found: &mut C, key: &F)
    where
        C: Collector,
        F: Fn(&T, f32) -> Option<f32>,
    {
        // (far side's range, squared distance to its splitting plane, the node); the tree's
        // depth is under 64 for any length.
        let mut stack = [(0usize, 0usize, 0.0f32, 0usize); 64];
        let mut top = 0;
        let (mut lo, mut hi) = (0, self.items.len());
        loop {
            while hi - lo > LEAF_SIZE {
                let m = lo + (hi - lo) / 2;
                let node = &self.items[m];
                let axis = node.axis();
                let diff = q[axis] - node.position()[axis];
                let far = if diff < 0.0 {
                    let far = (m + 1, hi);
                    hi = m;
                    far
                } else {
                    let far = (lo, m);
                    lo = m + 1;
                    far
                };
                stack[top] = (far.0, far.1, diff * diff, m);
                top += 1;
            }
            for i in lo..hi {
                self.consider(i, q, found, key);
            }
            loop {
                if top == 0 {
                    return;
                }
                top -= 1;
                let (far_lo, far_hi, plane2, m) = stack[top];
                self.consider(m, q, found, key);
                if plane2 < found.prune2() {
                    (lo, hi) = (far_lo, far_hi);
                    break;
                }
            }
        }
    }

    #[inline(always)]
    fn consider<C, F>(&self, i: usize, q: [f32; 3], found: &mut C, key: &F)
    where
        C: Collector,
        F: Fn(&T, f32) -> Option<f32>,
    {
        let item = &self.items[i];
        let d2 = dist2(item.position(), q);
        if d2 < found.bound2()
            && let Some(k) = key(item, d2)
            && k < found.bound2()
        {
            found.offer(k, i as u32);
        }
    }
}

/// What a search collects: the k nearest ([`KnnHeap`]) or the nearest ([`Nearest`]).
trait Collector {
    /// Squared ranking distance a candidate must be under to be offered.
    fn bound2(&self) -> f32;
    /// Squared distance a splitting plane must be under for its far side to be searched.
    #[inline(always)]
    fn prune2(&self) -> f32 {
        self.bound2()
    }
    /// Takes a candidate under [`Collector::bound2`].
    fn offer(&mut self, key2: f32, index: u32);
}

/// The best candidate so far, and how much nearer a far subtree must be to be searched.
struct Nearest {
    index: u32,
    dist2: f32,
    shrink2: f32,
}

impl Collector for Nearest {
    #[inline(always)]
    fn bound2(&self) -> f32 {
        self.dist2
    }
    #[inline(always)]
    fn prune2(&self) -> f32 {
        self.dist2 * self.shrink2
    }
    #[inline(always)]
    fn offer(&mut self, key2: f32, index: u32) {
        (self.index, self.dist2) = (index, key2);
    }
}

impl Collector for KnnHeap {
    #[inline(always)]
    fn bound2(&self) -> f32 {
        self.bound
    }
    #[inline(always)]
    fn offer(&mut self, key2: f32, index: u32) {
        self.push(key2, index);
    }
}

#[inline(always)]
fn dist2(a: [f32; 3], b: [f32; 3]) -> f32 {
    let (x, y, z) = (a[0] - b[0], a[1] - b[1], a[2] - b[2]);
    x * x + y * y + z * z
}

fn build_range<T: KdPoint>(items: &mut [T]) {
    let n = items.len();
    if n <= LEAF_SIZE {
        return;
    }
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    // The split axis is the points' longest extent; in a large range a regular sample of
    // them tells it as well, and a full pass over a range larger than the cache costs as
    // much as the median selection.
    let stride = (n / BOUNDS_SAMPLE).max(1);
    for item in items.iter().step_by(stride) {
        let p = item.position();
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let extent = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let axis = if extent[0] >= extent[1] && extent[0] >= extent[2] {
        0
    } else if extent[1] >= extent[2] {
        1
    } else {
        2
    };
    let m = n / 2;
    items.select_nth_unstable_by(m, |a, b| a.position()[axis].total_cmp(&b.position()[axis]));
    items[m].set_axis(axis);
    let (left, rest) = items.split_at_mut(m);
    let right = &mut rest[1..];
    if n > PARALLEL_BUILD {
        join(|| build_range(left), || build_range(right));
    } else {
        build_range(left);
        build_range(right);
    }
}

/// A bounded max-heap of (squared distance, index) holding the k best candidates; reuse
/// one per thread to keep queries free of allocation.
#[derive(Debug, Clone)]
pub struct KnnHeap {
    k: usize,
    entries: Vec<(f32, u32)>,
    /// Squared search radius: the query's limit until the heap is full, then the largest
    /// squared distance held.
    bound: f32,
    max_dist2: f32,
}

impl KnnHeap {
    /// A heap for `k` neighbours.
    pub fn new(k: usize) -> Self {
        KnnHeap {
            k,
            entries: Vec::with_capacity(k),
            bound: 0.0,
            max_dist2: 0.0,
        }
    }

    /// The k it was made for.
    pub fn capacity(&self) -> usize {
        self.k
    }

    fn clear(&mut self, max_dist2: f32) {
        self.entries.clear();
        self.bound = max_dist2;
        self.max_dist2 = max_dist2;
    }

    /// The neighbours found: (squared distance, item index), in no order.
    pub fn entries(&self) -> &[(f32, u32)] {
        &self.entries
    }

    /// Number found.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True if none was found.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// True when k neighbours were found.
    pub fn is_full(&self) -> bool {
        self.entries.len() == self.k
    }

    /// The squared radius of the search disc: the k-th distance when k were found, else
    /// the search limit (the whole disc of the limit was searched).
    pub fn radius2(&self) -> f32 {
        if self.is_full() {
            self.entries[0].0
        } else {
            self.max_dist2
        }
    }

    #[inline]
    fn push(&mut self, d2: f32, index: u32) {
        if self.entries.len() < self.k {
            // Unordered until full, then made a heap at once (Floyd): cheaper than keeping
            // the order from the start, and the bound only matters once it is full.
            self.entries.push((d2, index));
            if self.entries.len() == self.k {
                for i in (0..self.k / 2).rev() {
                    self.sift_down(i);
                }
                self.bound = self.entries[0].0;
            }
            return;
        }
        // Full: replace the farthest and sift down.
        self.entries[0] = (d2, index);
        self.sift_down(0);
        self.bound = self.entries[0].0;
    }

    /// Moves entry `i` down to where its children are nearer (a hole moves, not swaps).
    #[inline]
    fn sift_down(&mut self, mut i: usize) {
        let e = self.entries.as_mut_slice();
        let n = e.len();
        let item = e[i];
        loop {
            let l = 2 * i + 1;
            if l >= n {
                break;
            }
            let c = if l + 1 < n && e[l + 1].0 > e[l].0 {
                l + 1
            } else {
                l
            };
            if e[c].0 <= item.0 {
                break;
            }
            e[i] = e[c];
            i = c;
        }
        e[i] = item;
    }
}
