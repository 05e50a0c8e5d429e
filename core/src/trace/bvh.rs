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

use crate::math::{Aabb, Ray};
use crate::wide::boxes4::{Boxes4, RayBoxes, Stack};
#[cfg(target_arch = "x86_64")]
use crate::wide::packet::{Frustum, PACKET, Rays8};
use glam::Vec3;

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

    fn is_used(&self, lane: usize) -> bool {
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
        if bounds.is_empty() {
            return Bvh::default();
        }
        let centroids: Vec<Vec3> = bounds.iter().map(|b| b.center()).collect();
        let mut order: Vec<u32> = (0..bounds.len() as u32).collect();
        let built = build_range(&mut order, 0, bounds, &centroids);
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
/// enter it; `leaf` tests its primitives, shrinks `limit` (the rays' current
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
                    }
                }
            }
            if mask != 0 {
                let (order, k) = nearest_first(mask, &near);
                for &c in order[1..k].iter().rev() {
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

/// Builds the subtree over `order` (which starts at `offset` in the full
/// order array).
fn build_range(order: &mut [u32], offset: usize, bounds: &[Aabb], centroids: &[Vec3]) -> Built {
    if order.len() > PARALLEL_THRESHOLD {
        let (node_box, split) = choose_split(order, bounds, centroids);
        let Some(split) = split else {
            unreachable!("ranges above MAX_LEAF always split")
        };
        let (left_order, right_order) = order.split_at_mut(split);
        let halves = rayon::join(
            || build_range(left_order, offset, bounds, centroids),
            || build_range(right_order, offset + split, bounds, centroids),
        );
        Built::Split {
            bounds: node_box,
            halves: Box::new(halves),
        }
    } else {
        let mut nodes = Vec::with_capacity(order.len() / 2 + 1);
        build_sequential(order, offset, bounds, centroids, &mut nodes);
        Built::Nodes(nodes)
    }
}

/// Appends the subtree over `order` to `nodes` depth first (left child right
/// after its parent).
fn build_sequential(
    order: &mut [u32],
    offset: usize,
    bounds: &[Aabb],
    centroids: &[Vec3],
    nodes: &mut Vec<BinNode>,
) {
    let (node_box, split) = choose_split(order, bounds, centroids);
    let Some(split) = split else {
        nodes.push(BinNode {
            bounds: node_box,
            index: offset as u32,
            count: order.len() as u32,
        });
        return;
    };
    let me = nodes.len();
    nodes.push(BinNode {
        bounds: node_box,
        index: 0,
        count: 0,
    });
    let (left_order, right_order) = order.split_at_mut(split);
    build_sequential(left_order, offset, bounds, centroids, nodes);
    nodes[me].index = nodes.len() as u32;
    build_sequential(right_order, offset + split, bounds, centroids, nodes);
}

/// The box of the range and where to split it (after partitioning `order`),
/// or `None` for a leaf.
fn choose_split(order: &mut [u32], bounds: &[Aabb], centroids: &[Vec3]) -> (Aabb, Option<usize>) {
    let n = order.len();
    let mut node_box = Aabb::EMPTY;
    let mut centre_box = Aabb::EMPTY;
    for &p in order.iter() {
        node_box = node_box.union(bounds[p as usize]);
        centre_box = centre_box.grow(centroids[p as usize]);
    }
    if n <= MIN_LEAF {
        return (node_box, None);
    }
    let extent = centre_box.extent();
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let split = if extent[axis] <= 0.0 {
        // All centroids coincide: no SAH split exists.
        if n <= MAX_LEAF {
            return (node_box, None);
        }
        n / 2
    } else {
        let lo = centre_box.min[axis];
        let scale = BINS as f32 / extent[axis];
        let bin_of = |p: u32| (((centroids[p as usize][axis] - lo) * scale) as usize).min(BINS - 1);
        let mut bin_box = [Aabb::EMPTY; BINS];
        let mut bin_count = [0usize; BINS];
        for &p in order.iter() {
            let b = bin_of(p);
            bin_box[b] = bin_box[b].union(bounds[p as usize]);
            bin_count[b] += 1;
        }
        // Sweep from the right, then from the left.
        let mut right_cost = [0.0f32; BINS];
        let mut acc = Aabb::EMPTY;
        let mut count = 0;
        for b in (1..BINS).rev() {
            acc = acc.union(bin_box[b]);
            count += bin_count[b];
            right_cost[b] = acc.half_area() * count as f32;
        }
        let mut best = (f32::INFINITY, 0);
        let mut acc = Aabb::EMPTY;
        let mut count = 0;
        for b in 0..BINS - 1 {
            acc = acc.union(bin_box[b]);
            count += bin_count[b];
            if count == 0 || count == n {
                continue;
            }
            let cost = acc.half_area() * count as f32 + right_cost[b + 1];
            if cost < best.0 {
                best = (cost, b);
            }
        }
        // Relative costs: traversing a node ~ one primitive test.
        let leaf_cost = node_box.half_area() * n as f32;
        if best.0 == f32::INFINITY || (n <= MAX_LEAF && best.0 + node_box.half_area() >= leaf_cost)
        {
            if n <= MAX_LEAF {
                return (node_box, None);
            }
            n / 2
        } else {
            // Partition in place: bins ≤ best to the front.
            let mut i = 0;
            let mut j = n;
            while i < j {
                if bin_of(order[i]) <= best.1 {
                    i += 1;
                } else {
                    j -= 1;
                    order.swap(i, j);
                }
            }
            i
        }
    };
    if split == n / 2 && extent[axis] > 0.0 {
        order.select_nth_unstable_by(split, |&a, &b| {
            centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
        });
    }
    (node_box, Some(split))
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
    }

    #[test]
    fn identical_boxes_still_build() {
        let b = vec![Aabb::EMPTY.grow(Vec3::ZERO).grow(Vec3::ONE); 100];
        let bvh = Bvh::build(&b);
        assert_eq!(bvh.check_consistent(&b), Ok(()));
    }
}
