//! A bounding volume hierarchy over boxes: built binary with the binned
//! surface area heuristic, then collapsed into 4-wide nodes whose four child
//! boxes are tested at once ([`boxes4`](crate::wide::boxes4)).
//!
//! The hierarchy knows only boxes; what the primitives are is the caller's
//! business, through the closure passed to [`Bvh::traverse`]. Primitives are
//! referred to through [`Bvh::order`], so callers reorder their own data to
//! match and leaves touch contiguous memory.
//!
//! Why this shape (callgrind, 1M-triangle torus, primary rays): the binary
//! hierarchy's 32-byte nodes had their child pairs straddle cache lines, and
//! every box test was its own scalar slab test. A 4-wide node is 128 bytes,
//! aligned to a cache-line pair, with its children's boxes stored as
//! structure of arrays, so one node visit is one 4-lane test and about half
//! the levels of the binary tree disappear.
//!
//! The build gives each parallel half its own node vector and links them
//! through [`Built`] instead of copying every subtree into its parent's
//! vector (which made the build copy each node once per level).
//!
//! Why the build moves 32-byte primitives (box corners as SIMD vectors, the
//! index in a spare lane) and bins runs in registers (10M-triangle torus,
//! 2 cores): reading boxes and centroids through an index array made every
//! level a gather, and adding each primitive to its bin in memory made each
//! addition wait on the last; with both gone, and the ray tracer's triangle
//! corners read from the meshes instead of a copy, the build takes 3.9 s
//! instead of 6.4 s and the tracer's peak is 105 instead of 164 bytes per
//! triangle. The hierarchy is the same, node for node.

use crate::math::{Aabb, Ray};
use crate::wide::boxes4::{Boxes4, RayBoxes, Stack};
#[cfg(target_arch = "x86_64")]
use crate::wide::packet::{Frustum, PACKET, Rays8};
use glam::{Vec3, Vec4};

/// Bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Ranges above this many primitives build their halves in parallel.
const PARALLEL_THRESHOLD: usize = 8 * 1024;
/// Leaves hold at most this many primitives.
const MAX_LEAF: usize = 8;
/// Ranges this small always become leaves.
const MIN_LEAF: usize = 4;
/// Traversal stack entries: up to three pushes per 4-wide level.
pub(crate) const STACK: usize = 256;

/// One 4-wide node: four child boxes and what each child is.
///
/// Lane `i` is an interior child (`count[i] == 0`, node `child[i]`), a leaf
/// (`order[child[i] .. child[i] + count[i]]`), or empty (an inverted box no ray
/// enters, `count[i] == 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub(crate) struct Node {
    /// Child boxes, structure of arrays.
    pub bounds: Boxes4,
    /// Node index (interior) or first primitive position (leaf).
    pub child: [u32; 4],
    /// Primitive count; 0 for an interior or empty lane.
    pub count: [u32; 4],
}

impl Node {
    const EMPTY: Node = Node {
        bounds: [
            [f32::INFINITY; 4],
            [f32::INFINITY; 4],
            [f32::INFINITY; 4],
            [f32::NEG_INFINITY; 4],
            [f32::NEG_INFINITY; 4],
            [f32::NEG_INFINITY; 4],
        ],
        child: [0; 4],
        count: [0; 4],
    };

    fn set_box(&mut self, lane: usize, b: Aabb) {
        for axis in 0..3 {
            self.bounds[axis][lane] = b.min[axis];
            self.bounds[axis + 3][lane] = b.max[axis];
        }
    }

    fn lane_box(&self, lane: usize) -> Aabb {
        let row = |r: usize| {
            Vec3::new(
                self.bounds[r][lane],
                self.bounds[r + 1][lane],
                self.bounds[r + 2][lane],
            )
        };
        Aabb {
            min: row(0),
            max: row(3),
        }
    }

    pub(crate) fn is_used(&self, lane: usize) -> bool {
        !self.lane_box(lane).is_empty()
    }
}

/// The hierarchy.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// 4-wide nodes, the root first (always interior when there are primitives).
    pub(crate) nodes: Vec<Node>,
    /// Primitive indices in leaf order.
    pub(crate) order: Vec<u32>,
}

impl Bvh {
    /// Builds the hierarchy over primitives with these bounding boxes.
    pub fn build(bounds: &[Aabb]) -> Bvh {
        use rayon::prelude::*;
        Bvh::build_prims(
            bounds
                .par_iter()
                .enumerate()
                .map(|(i, &b)| Prim::new(b, i as u32))
                .collect(),
        )
    }

    /// Builds the hierarchy over `prims` (consumed: they are reordered in
    /// place, and only their indices are kept, as [`Bvh::order`]).
    pub(crate) fn build_prims(mut prims: Vec<Prim>) -> Bvh {
        use rayon::prelude::*;
        if prims.is_empty() {
            return Bvh::default();
        }
        let boxes = boxes_of(&prims);
        let built = build_range(&mut prims, 0, boxes);
        let order: Vec<u32> = prims.par_iter().map(Prim::index).collect();
        drop(prims);
        let mut nodes = Vec::with_capacity(built.count_nodes() / 2 + 1);
        let root = BinRef::root(&built);
        if root.is_leaf() {
            let mut node = Node::EMPTY;
            node.set_box(0, root.aabb());
            let (first, count) = root.leaf();
            node.child[0] = first;
            node.count[0] = count;
            nodes.push(node);
        } else {
            collapse(root, &mut nodes);
        }
        Bvh { nodes, order }
    }

    /// Visits, nearest first, every leaf whose box the ray enters within
    /// `(t_min, t_max)`. `hit(primitive, &mut t_max)` tests one primitive and
    /// may shrink `t_max`; returning `true` from it stops the walk (any-hit).
    #[inline]
    pub fn traverse(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        mut hit: impl FnMut(u32, &mut f32) -> bool,
    ) {
        let mut t_max = t_max;
        self.traverse_positions(ray, t_min, &mut t_max, |k, t| {
            hit(self.order[k as usize], t)
        });
    }

    /// [`Bvh::traverse`] for a ray already prepared for box tests.
    #[inline]
    pub(crate) fn traverse_with(
        &self,
        boxes: &RayBoxes,
        t_min: f32,
        t_max: f32,
        mut hit: impl FnMut(u32, &mut f32) -> bool,
    ) {
        let mut t_max = t_max;
        traverse_leaves(&self.nodes, boxes, t_min, &mut t_max, |first, count, t| {
            (first..first + count).any(|k| hit(self.order[k as usize], t))
        });
    }

    /// The number of 4-wide nodes.
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Primitive indices in leaf order: callers that store their primitives
    /// in this order can use [`Bvh::traverse_positions`].
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Like [`Bvh::traverse`], but hands out positions in [`Bvh::order`]
    /// (for callers that store their primitives in leaf order).
    ///
    /// Children are visited in order of their entry distance; a subtree
    /// popped from the stack is skipped when it starts beyond the current
    /// `t_max`.
    #[inline]
    pub fn traverse_positions(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: &mut f32,
        mut hit: impl FnMut(u32, &mut f32) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let boxes = RayBoxes::new(ray.origin, ray.direction);
        traverse_leaves(&self.nodes, &boxes, t_min, t_max, |first, count, t_max| {
            (first..first + count).any(|k| hit(k, t_max))
        });
    }

    /// Checks the invariants: every primitive in exactly one leaf, every
    /// lane's box holding its child's boxes or its primitives' boxes, every
    /// interior child after its parent.
    pub fn check_consistent(&self, bounds: &[Aabb]) -> Result<(), String> {
        let mut seen = vec![false; bounds.len()];
        for &p in &self.order {
            if std::mem::replace(&mut seen[p as usize], true) {
                return Err(format!("primitive {p} appears twice"));
            }
        }
        if seen.iter().any(|s| !s) {
            return Err("a primitive is missing".into());
        }
        let contains = |outer: Aabb, inner: Aabb| {
            outer.min.cmple(inner.min + 1e-5).all() && outer.max.cmpge(inner.max - 1e-5).all()
        };
        let mut covered = vec![false; self.order.len()];
        for (i, n) in self.nodes.iter().enumerate() {
            for lane in 0..4 {
                if !n.is_used(lane) {
                    continue;
                }
                let b = n.lane_box(lane);
                let (c, k) = (n.child[lane] as usize, n.count[lane] as usize);
                if k > 0 {
                    for (pos, &p) in self.order[c..c + k].iter().enumerate() {
                        covered[c + pos] = true;
                        if !contains(b, bounds[p as usize]) {
                            return Err(format!("leaf {i}.{lane} does not hold primitive {p}"));
                        }
                    }
                } else {
                    if c >= self.nodes.len() || c <= i {
                        return Err(format!("node {i}.{lane} points to {c}"));
                    }
                    let child = &self.nodes[c];
                    for l in (0..4).filter(|&l| child.is_used(l)) {
                        if !contains(b, child.lane_box(l)) {
                            return Err(format!("node {i}.{lane} does not hold child {c}.{l}"));
                        }
                    }
                }
            }
        }
        if covered.iter().any(|c| !c) {
            return Err("a position is in no leaf".into());
        }
        Ok(())
    }
}

/// Visits, nearest first, every leaf of `nodes` (a hierarchy's 4-wide nodes,
/// the root first) whose box the ray enters within `(t_min, t_max)`, as
/// `leaf(child, count, &mut t_max)` with the lane's `child` and `count`; the
/// leaf may shrink `t_max`, and returning `true` stops the walk (any-hit).
///
/// Children are visited in order of their entry distance; a subtree popped
/// from the stack is skipped when it starts beyond the current `t_max`.
#[inline]
pub(crate) fn traverse_leaves(
    nodes: &[Node],
    boxes: &RayBoxes,
    t_min: f32,
    t_max: &mut f32,
    leaf: impl FnMut(u32, u32, &mut f32) -> bool,
) {
    traverse::<true>(nodes, boxes, t_min, t_max, leaf)
}

/// [`traverse_leaves`] for any-hit queries whose leaves never shrink
/// `t_max`: the leaves visited are then the same in any order, so children
/// are taken in lane order, unsorted (the answer is the same; only the work
/// before the first blocker differs).
#[inline]
pub(crate) fn traverse_leaves_unordered(
    nodes: &[Node],
    boxes: &RayBoxes,
    t_min: f32,
    t_max: f32,
    mut leaf: impl FnMut(u32, u32) -> bool,
) {
    let mut t_max = t_max;
    traverse::<false>(nodes, boxes, t_min, &mut t_max, |c, k, _| leaf(c, k))
}

#[inline]
fn traverse<const SORTED: bool>(
    nodes: &[Node],
    boxes: &RayBoxes,
    t_min: f32,
    t_max: &mut f32,
    mut leaf: impl FnMut(u32, u32, &mut f32) -> bool,
) {
    if nodes.is_empty() {
        return;
    }
    // (node or leaf child, primitive count or 0, entry distance)
    let mut stack: Stack<(u32, u32, f32), STACK> = Stack::new();
    let (mut child, mut count) = (0u32, 0u32);
    loop {
        if count > 0 {
            if leaf(child, count, t_max) {
                return;
            }
        } else {
            let node = &nodes[child as usize];
            let (mask, near) = boxes.intersect4(&node.bounds, t_min, *t_max);
            if mask != 0 && !SORTED {
                let first = mask.trailing_zeros() as usize;
                let mut m = mask & (mask - 1);
                while m != 0 {
                    let lane = m.trailing_zeros() as usize;
                    m &= m - 1;
                    stack.push((node.child[lane], node.count[lane], near[lane]));
                }
                child = node.child[first];
                count = node.count[first];
                continue;
            }
            if mask != 0 {
                let (lanes, n) = nearest_first(mask, &near);
                // Farthest deepest in the stack.
                for &lane in lanes[1..n].iter().rev() {
                    stack.push((node.child[lane], node.count[lane], near[lane]));
                }
                child = node.child[lanes[0]];
                count = node.count[lanes[0]];
                continue;
            }
        }
        loop {
            let Some((c, k, near)) = stack.pop() else {
                return;
            };
            if near <= *t_max {
                child = c;
                count = k;
                break;
            }
        }
    }
}

/// The lanes of `mask`, nearest entry first (at most four; ties keep lane
/// order): the order both walks, single rays and packets, visit children in.
#[inline(always)]
fn nearest_first(mask: u32, near: &[f32; 4]) -> ([usize; 4], usize) {
    let mut lanes = [0usize; 4];
    let mut n = 0;
    let mut m = mask;
    while m != 0 {
        let lane = m.trailing_zeros() as usize;
        m &= m - 1;
        let mut j = n;
        while j > 0 && near[lanes[j - 1]] > near[lane] {
            lanes[j] = lanes[j - 1];
            j -= 1;
        }
        lanes[j] = lane;
        n += 1;
    }
    (lanes, n)
}

/// The walk of a packet of `n` rays (`lanes8`, bounded by `frustum`, the
/// rays of `all` in it) through a hierarchy's `nodes`, nearest first as
/// [`traverse_leaves`] walks one ray: one interval test per node for the
/// whole packet, each ray's own box test (eight at once) for the leaves,
/// and `leaf(child, count, rays, limit)` for every leaf with the rays that
/// enter it (`fetch(child)` as soon as some ray is known to enter it, to
/// start loading its primitives); `leaf` tests its primitives, shrinks `limit` (the rays' current
/// `t_max`, beyond `t_lo`, the smallest `t_min`) and says whether it did.
///
/// Compiled with AVX (the eight-ray box test), and so is everything
/// inlined into it, such as the leaf tests' closures written inside other
/// AVX functions.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[allow(clippy::too_many_arguments)]
#[inline]
pub(super) fn packet_walk(
    nodes: &[Node],
    frustum: &Frustum,
    lanes8: &Rays8,
    limit: &mut [f32; PACKET],
    n: usize,
    all: u32,
    t_lo: f32,
    fetch: impl Fn(u32),
    mut leaf: impl FnMut(u32, u32, u32, &mut [f32; PACKET]) -> bool,
) {
    if nodes.is_empty() {
        return;
    }
    let farthest =
        |limit: &[f32; PACKET]| limit[..n].iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let mut t_hi = farthest(limit);
    // (node or leaf child, primitive count or 0, rays, entry bound)
    let mut stack: Stack<(u32, u32, u32, f32), STACK> = Stack::new();
    let (mut child, mut count, mut lanes) = (0u32, 0u32, all);
    'walk: loop {
        if count > 0 {
            if leaf(child, count, lanes, limit) {
                t_hi = farthest(limit);
            }
        } else {
            let node = &nodes[child as usize];
            let (mut mask, near) = frustum.intersect4(&node.bounds, t_lo, t_hi);
            let mut rays_of = [lanes; 4];
            let mut l = mask;
            while l != 0 {
                let c = l.trailing_zeros() as usize;
                l &= l - 1;
                if node.count[c] > 0 {
                    // Which rays enter the leaf: their own box tests.
                    rays_of[c] = lanes8.enter_avx(&node.bounds, c, limit) & lanes;
                    if rays_of[c] == 0 {
                        mask &= !(1 << c);
                    } else {
                        // The leaf's primitives, fetched while the walk goes on.
                        fetch(node.child[c]);
                    }
                }
            }
            if mask != 0 {
                let (order, k) = nearest_first(mask, &near);
                for &c in order[1..k].iter().rev() {
                    if node.count[c] == 0 {
                        // Fetched while the nearer subtree is walked.
                        crate::wide::prefetch(&nodes[node.child[c] as usize]);
                    }
                    stack.push((node.child[c], node.count[c], rays_of[c], near[c]));
                }
                let c = order[0];
                (child, count, lanes) = (node.child[c], node.count[c], rays_of[c]);
                continue;
            }
        }
        loop {
            let Some((c, k, l, near)) = stack.pop() else {
                break 'walk;
            };
            if near <= t_hi {
                (child, count, lanes) = (c, k, l);
                break;
            }
        }
    }
}

/// The walk of eight rays (`lanes8`, each its own origin, with
/// [`Rays8::same_signs`]) that ask only whether anything blocks them, each
/// in `(t_min, limit)`: every leaf that a ray's own walk
/// ([`traverse_leaves_unordered`]) would reach is offered to
/// `leaf(child, count, rays)` with the rays among `live` that reach it, and
/// `leaf` answers the rays it found blocked, which then stop. Returns the
/// rays found blocked. Each ray's box tests are its own (eight at once), so
/// each ray reaches the leaves its own walk reaches, and the order does not
/// matter to a yes-or-no answer.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
pub(super) fn occlusion_walk(
    nodes: &[Node],
    lanes8: &Rays8,
    limit: &[f32; PACKET],
    live: u32,
    mut leaf: impl FnMut(u32, u32, u32) -> u32,
) -> u32 {
    let mut blocked = 0u32;
    if nodes.is_empty() || live == 0 {
        return blocked;
    }
    // (node or leaf child, primitive count or 0, rays)
    let mut stack: Stack<(u32, u32, u32), STACK> = Stack::new();
    let (mut child, mut count, mut lanes) = (0u32, 0u32, live);
    loop {
        if count > 0 {
            blocked |= leaf(child, count, lanes);
            if blocked == live {
                return blocked;
            }
        } else {
            let node = &nodes[child as usize];
            let mut first = None;
            for c in 0..4 {
                // An unused lane's empty box is rejected by every ray's test.
                let rays = lanes8.enter_avx(&node.bounds, c, limit) & lanes;
                if rays == 0 {
                    continue;
                }
                let entry = (node.child[c], node.count[c], rays);
                if first.is_none() {
                    first = Some(entry);
                } else {
                    stack.push(entry);
                }
            }
            if let Some(e) = first {
                (child, count, lanes) = e;
                continue;
            }
        }
        loop {
            let Some((c, k, l)) = stack.pop() else {
                return blocked;
            };
            let l = l & !blocked;
            if l != 0 {
                (child, count, lanes) = (c, k, l);
                break;
            }
        }
    }
}

/// A binary node of the build: its box and either its right child (the left
/// one follows it) or a run of primitives.
#[derive(Clone, Copy, Debug)]
struct BinNode {
    bounds: Aabb,
    /// Right child (interior) or first primitive (leaf).
    index: u32,
    /// Primitive count; 0 for an interior node.
    count: u32,
}

/// A built binary subtree: sequential subtrees are one vector in depth-first
/// order; parallel splits link their two halves' results without copying.
enum Built {
    Nodes(Vec<BinNode>),
    Split {
        bounds: Aabb,
        halves: Box<(Built, Built)>,
    },
}

impl Built {
    fn count_nodes(&self) -> usize {
        match self {
            Built::Nodes(v) => v.len(),
            Built::Split { halves, .. } => 1 + halves.0.count_nodes() + halves.1.count_nodes(),
        }
    }
}

/// A binary node, wherever it is stored.
#[derive(Clone, Copy)]
enum BinRef<'a> {
    InVec(&'a [BinNode], u32),
    Split(&'a Built),
}

impl<'a> BinRef<'a> {
    fn root(b: &'a Built) -> Self {
        match b {
            Built::Nodes(v) => BinRef::InVec(v, 0),
            Built::Split { .. } => BinRef::Split(b),
        }
    }

    fn aabb(self) -> Aabb {
        match self {
            BinRef::InVec(v, i) => v[i as usize].bounds,
            BinRef::Split(Built::Split { bounds, .. }) => *bounds,
            BinRef::Split(Built::Nodes(v)) => v[0].bounds,
        }
    }

    fn is_leaf(self) -> bool {
        matches!(self, BinRef::InVec(v, i) if v[i as usize].count > 0)
    }

    fn leaf(self) -> (u32, u32) {
        match self {
            BinRef::InVec(v, i) => (v[i as usize].index, v[i as usize].count),
            BinRef::Split(_) => unreachable!("a split is never a leaf"),
        }
    }

    fn children(self) -> (BinRef<'a>, BinRef<'a>) {
        match self {
            BinRef::InVec(v, i) => (
                BinRef::InVec(v, i + 1),
                BinRef::InVec(v, v[i as usize].index),
            ),
            BinRef::Split(Built::Split { halves, .. }) => {
                (BinRef::root(&halves.0), BinRef::root(&halves.1))
            }
            BinRef::Split(Built::Nodes(v)) => BinRef::InVec(v, 0).children(),
        }
    }
}

/// Writes the 4-wide node for interior binary node `root` and, after it,
/// its subtrees (depth first); returns its index.
///
/// The four lanes come from opening, among the collected children, the
/// interior one with the largest surface area until there are four.
fn collapse(root: BinRef<'_>, nodes: &mut Vec<Node>) -> u32 {
    let (a, b) = root.children();
    let mut lanes = [a, b, a, a];
    let mut n = 2;
    while n < 4 {
        let best = lanes[..n]
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.is_leaf())
            .max_by(|x, y| x.1.aabb().half_area().total_cmp(&y.1.aabb().half_area()))
            .map(|(i, _)| i);
        let Some(i) = best else { break };
        let (l, r) = lanes[i].children();
        lanes.copy_within(i + 1..n, i + 2);
        lanes[i] = l;
        lanes[i + 1] = r;
        n += 1;
    }
    let lanes = &lanes[..n];
    let index = nodes.len();
    nodes.push(Node::EMPTY);
    let mut node = Node::EMPTY;
    for (lane, l) in lanes.iter().enumerate() {
        node.set_box(lane, l.aabb());
        if l.is_leaf() {
            let (first, count) = l.leaf();
            node.child[lane] = first;
            node.count[lane] = count;
        } else {
            node.child[lane] = collapse(*l, nodes);
        }
    }
    nodes[index] = node;
    index as u32
}

/// A primitive while the hierarchy is built: its box's corners as 4-lane
/// vectors, so that growing a box by it is one SIMD min and one max, with
/// its index in the lower corner's fourth lane. The build moves these (not
/// indices into other arrays) as it partitions a range, so that every level
/// reads its range in memory order.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct Prim {
    lo: Vec4,
    hi: Vec4,
}

/// The index is kept with this bit flipped, so that its lane holds a
/// normal float (denormal operands can be slow) for every index below
/// 2^30; whatever the box arithmetic makes of that lane is never read.
const INDEX_FLIP: u32 = 1 << 30;

impl Prim {
    pub(crate) fn new(bounds: Aabb, index: u32) -> Prim {
        Prim {
            lo: bounds.min.extend(f32::from_bits(index ^ INDEX_FLIP)),
            hi: bounds.max.extend(0.0),
        }
    }

    fn index(&self) -> u32 {
        self.lo.w.to_bits() ^ INDEX_FLIP
    }

    /// The box's centre (as [`Aabb::center`], lane for lane).
    #[inline(always)]
    fn centroid(&self) -> Vec4 {
        0.5 * (self.lo + self.hi)
    }
}

/// A box accumulated in 4-lane vectors (the fourth lane is ignored).
#[derive(Clone, Copy, Debug)]
struct Box4 {
    min: Vec4,
    max: Vec4,
}

impl Box4 {
    const EMPTY: Box4 = Box4 {
        min: Vec4::splat(f32::INFINITY),
        max: Vec4::splat(f32::NEG_INFINITY),
    };

    #[inline(always)]
    fn grow(&mut self, min: Vec4, max: Vec4) {
        // (`Vec4::min` keeps the argument on ties, as `Aabb::union` does.)
        self.min = self.min.min(min);
        self.max = self.max.max(max);
    }

    fn union(mut self, o: Box4) -> Box4 {
        self.grow(o.min, o.max);
        self
    }

    /// [`Aabb::half_area`] of the box, computed as it computes it.
    #[inline(always)]
    fn half_area(self) -> f32 {
        let e = (self.max - self.min).max(Vec4::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    fn aabb(self) -> Aabb {
        Aabb {
            min: self.min.truncate(),
            max: self.max.truncate(),
        }
    }
}

/// The boxes of a range: of its primitives, and of their centroids.
#[derive(Clone, Copy, Debug)]
struct Boxes {
    node: Aabb,
    centres: Aabb,
}

/// [`Boxes`] while they are accumulated, with a primitive count.
#[derive(Clone, Copy, Debug)]
struct Bin {
    node: Box4,
    centres: Box4,
    count: usize,
}

impl Bin {
    const EMPTY: Bin = Bin {
        node: Box4::EMPTY,
        centres: Box4::EMPTY,
        count: 0,
    };

    #[inline(always)]
    fn add(&mut self, p: &Prim, centroid: Vec4) {
        self.node.grow(p.lo, p.hi);
        self.centres.grow(centroid, centroid);
        self.count += 1;
    }

    fn union(self, o: Bin) -> Bin {
        Bin {
            node: self.node.union(o.node),
            centres: self.centres.union(o.centres),
            count: self.count + o.count,
        }
    }

    fn boxes(self) -> Boxes {
        Boxes {
            node: self.node.aabb(),
            centres: self.centres.aabb(),
        }
    }
}

/// Ranges above this many primitives are binned in parallel pieces.
const PARALLEL_BINNING: usize = 1 << 20;

fn boxes_of(prims: &[Prim]) -> Boxes {
    use rayon::prelude::*;
    let of = |prims: &[Prim]| {
        let mut bin = Bin::EMPTY;
        for p in prims {
            bin.add(p, p.centroid());
        }
        bin
    };
    if prims.len() > PARALLEL_BINNING {
        // Unions are exact, so the pieces' order does not matter.
        prims
            .par_chunks(1 << 16)
            .map(of)
            .reduce(|| Bin::EMPTY, Bin::union)
            .boxes()
    } else {
        of(prims).boxes()
    }
}

/// The bins of `prims` along `axis`: `bin_of` maps a centroid's coordinate
/// on that axis to its bin.
fn bins_of(prims: &[Prim], axis: usize, bin_of: impl Fn(f32) -> usize + Sync) -> [Bin; BINS] {
    use rayon::prelude::*;
    let of = |prims: &[Prim]| {
        let mut bins = [Bin::EMPTY; BINS];
        // Neighbours in a range are near, so runs of primitives fall in one
        // bin: a run is gathered in registers and merged into its bin once
        // (adding every primitive to its bin in memory waits on the previous
        // addition, and was most of the build).
        let mut run = Bin::EMPTY;
        let mut run_bin = 0;
        for p in prims {
            let c = p.centroid();
            let b = bin_of(c[axis]);
            if b != run_bin {
                bins[run_bin] = bins[run_bin].union(run);
                run = Bin::EMPTY;
                run_bin = b;
            }
            run.add(p, c);
        }
        bins[run_bin] = bins[run_bin].union(run);
        bins
    };
    if prims.len() > PARALLEL_BINNING {
        prims.par_chunks(1 << 16).map(of).reduce(
            || [Bin::EMPTY; BINS],
            |a, b| std::array::from_fn(|i| a[i].union(b[i])),
        )
    } else {
        of(prims)
    }
}

/// Builds the subtree over `prims` (which start at `offset` in the full
/// order), whose boxes are `boxes`.
fn build_range(prims: &mut [Prim], offset: usize, boxes: Boxes) -> Built {
    if prims.len() > PARALLEL_THRESHOLD {
        let Some((split, halves)) = choose_split(prims, boxes) else {
            unreachable!("ranges above MAX_LEAF always split")
        };
        let (left, right) = prims.split_at_mut(split);
        let halves = rayon::join(
            || {
                build_range(
                    left,
                    offset,
                    halves.map_or_else(|| boxes_of(left), |h| h[0]),
                )
            },
            || {
                build_range(
                    right,
                    offset + split,
                    halves.map_or_else(|| boxes_of(right), |h| h[1]),
                )
            },
        );
        Built::Split {
            bounds: boxes.node,
            halves: Box::new(halves),
        }
    } else {
        let mut nodes = Vec::with_capacity(prims.len() / 2 + 1);
        build_sequential(prims, offset, boxes, &mut nodes);
        Built::Nodes(nodes)
    }
}

/// Appends the subtree over `prims` to `nodes` depth first (left child right
/// after its parent).
fn build_sequential(prims: &mut [Prim], offset: usize, boxes: Boxes, nodes: &mut Vec<BinNode>) {
    let Some((split, halves)) = choose_split(prims, boxes) else {
        nodes.push(BinNode {
            bounds: boxes.node,
            index: offset as u32,
            count: prims.len() as u32,
        });
        return;
    };
    let me = nodes.len();
    nodes.push(BinNode {
        bounds: boxes.node,
        index: 0,
        count: 0,
    });
    let (left, right) = prims.split_at_mut(split);
    let [left_boxes, right_boxes] = halves.unwrap_or_else(|| [boxes_of(left), boxes_of(right)]);
    build_sequential(left, offset, left_boxes, nodes);
    nodes[me].index = nodes.len() as u32;
    build_sequential(right, offset + split, right_boxes, nodes);
}

/// Where to split the range `prims` with boxes `boxes` (after partitioning
/// it), with the halves' boxes when the binning knows them; `None` for a
/// leaf.
fn choose_split(prims: &mut [Prim], boxes: Boxes) -> Option<(usize, Option<[Boxes; 2]>)> {
    let n = prims.len();
    let Boxes {
        node: node_box,
        centres: centre_box,
    } = boxes;
    if n <= MIN_LEAF {
        return None;
    }
    let extent = centre_box.extent();
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    // The halves' boxes, when the bins give them.
    let mut halves = None;
    let split = if extent[axis] <= 0.0 {
        // All centroids coincide: no SAH split exists.
        if n <= MAX_LEAF {
            return None;
        }
        n / 2
    } else {
        let lo = centre_box.min[axis];
        let scale = BINS as f32 / extent[axis];
        // (As `((c - lo) * scale) as usize` capped at the last bin, which it
        // equals for the non-negative values it sees; the float cap and the
        // 32-bit conversion are a third of the cost of the 64-bit one.)
        let bin_of = |c: f32| ((c - lo) * scale).min((BINS - 1) as f32) as i32 as usize;
        let bins = bins_of(prims, axis, bin_of);
        // Sweep from the right, then from the left, over the bins that hold
        // primitives: a split after an empty bin costs what the split after
        // the bin before it costs, and the first of equal costs wins.
        let mut used = [0usize; BINS];
        let mut m = 0;
        for (b, bin) in bins.iter().enumerate() {
            if bin.count > 0 {
                used[m] = b;
                m += 1;
            }
        }
        let used = &used[..m];
        // right_cost[k]: the cost of the bins from used[k] on.
        let mut right_cost = [0.0f32; BINS];
        let mut acc = Box4::EMPTY;
        let mut count = 0;
        for k in (1..m).rev() {
            acc = acc.union(bins[used[k]].node);
            count += bins[used[k]].count;
            right_cost[k] = acc.half_area() * count as f32;
        }
        let mut best = (f32::INFINITY, 0);
        let mut acc = Box4::EMPTY;
        let mut count = 0;
        for k in 0..m.saturating_sub(1) {
            acc = acc.union(bins[used[k]].node);
            count += bins[used[k]].count;
            let cost = acc.half_area() * count as f32 + right_cost[k + 1];
            if cost < best.0 {
                best = (cost, used[k]);
            }
        }
        // Relative costs: traversing a node ~ one primitive test.
        let leaf_cost = node_box.half_area() * n as f32;
        if best.0 == f32::INFINITY || (n <= MAX_LEAF && best.0 + node_box.half_area() >= leaf_cost)
        {
            if n <= MAX_LEAF {
                return None;
            }
            n / 2
        } else {
            // Partition in place: bins ≤ best to the front.
            let i = partition(prims, |p| bin_of(p.centroid()[axis]) <= best.1);
            let side = |bins: &[Bin]| bins.iter().fold(Bin::EMPTY, |a, &b| a.union(b)).boxes();
            halves = Some([side(&bins[..=best.1]), side(&bins[best.1 + 1..])]);
            i
        }
    };
    if split == n / 2 && extent[axis] > 0.0 {
        // (Also after a partition that happens to halve the range: it then
        // reorders each half within itself, as the hierarchy has always
        // been built.)
        prims.select_nth_unstable_by(split, |a, b| {
            a.centroid()[axis].total_cmp(&b.centroid()[axis])
        });
    }
    Some((split, halves))
}

/// Partitions `prims` in place, those for which `left` holds first, and
/// returns how many they are. The order is that of the classic loop which
/// swaps an element that belongs on the right with the last unsorted one
/// (the hierarchy's shape depends on it), but every element is moved once:
/// the element in hand is written to its side's next free slot and the one
/// read next is the front's or the back's, as that loop would swap it in.
fn partition(prims: &mut [Prim], left: impl Fn(&Prim) -> bool) -> usize {
    let n = prims.len();
    if n == 0 {
        return 0;
    }
    let (mut i, mut j) = (0, n);
    let mut hand = prims[0];
    loop {
        if left(&hand) {
            prims[i] = hand;
            i += 1;
            if i == j {
                return i;
            }
            hand = prims[i];
        } else {
            j -= 1;
            if j == i {
                prims[j] = hand;
                return i;
            }
            std::mem::swap(&mut prims[j], &mut hand);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn boxes(points: &[(f32, f32, f32)]) -> Vec<Aabb> {
        points
            .iter()
            .map(|&(x, y, z)| {
                Aabb::EMPTY
                    .grow(Vec3::new(x, y, z))
                    .grow(Vec3::new(x + 0.3, y + 0.2, z + 0.1))
            })
            .collect()
    }

    proptest! {
        #[test]
        fn hierarchy_is_consistent(points in proptest::collection::vec((-10.0f32..10.0, -10.0f32..10.0, -10.0f32..10.0), 1..400)) {
            let b = boxes(&points);
            let bvh = Bvh::build(&b);
            prop_assert_eq!(bvh.check_consistent(&b), Ok(()));
        }

        #[test]
        fn partition_orders_as_the_swapping_loop(sides in proptest::collection::vec(any::<bool>(), 0..200)) {
            // `sides[k]`: whether primitive k belongs on the left.
            let prims: Vec<Prim> = (0..sides.len()).map(|k| Prim::new(Aabb::EMPTY.grow(Vec3::splat(k as f32)), k as u32)).collect();
            let left = |p: &Prim| sides[p.index() as usize];
            let mut expected = prims.clone();
            let (mut i, mut j) = (0, expected.len());
            while i < j {
                if left(&expected[i]) {
                    i += 1;
                } else {
                    j -= 1;
                    expected.swap(i, j);
                }
            }
            let mut got = prims;
            prop_assert_eq!(partition(&mut got, left), i);
            let ids = |v: &[Prim]| v.iter().map(Prim::index).collect::<Vec<_>>();
            prop_assert_eq!(ids(&got), ids(&expected));
        }
    }

    #[test]
    fn prims_keep_any_index() {
        for index in [
            0,
            1,
            12345,
            (1 << 23) - 1,
            1 << 23,
            (1 << 30) - 1,
            1 << 30,
            u32::MAX,
        ] {
            let p = Prim::new(Aabb::EMPTY.grow(Vec3::new(1.0, -2.0, 3.0)), index);
            assert_eq!(p.index(), index);
            assert_eq!(p.centroid().truncate(), Vec3::new(1.0, -2.0, 3.0));
        }
    }

    #[test]
    fn identical_boxes_still_build() {
        let b = vec![Aabb::EMPTY.grow(Vec3::ZERO).grow(Vec3::ONE); 100];
        let bvh = Bvh::build(&b);
        assert_eq!(bvh.check_consistent(&b), Ok(()));
    }
}
