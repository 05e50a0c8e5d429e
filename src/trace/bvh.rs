//! A bounding volume hierarchy over boxes, built with the binned surface area
//! heuristic, stored flat in 32-byte nodes whose two children are adjacent.
//!
//! The hierarchy knows only boxes; what the primitives are is the caller's
//! business, through the closure passed to [`Bvh::traverse`]. Primitives are
//! referred to through [`Bvh::order`], so callers reorder their own data to
//! match and leaves touch contiguous memory.

use crate::math::{Aabb, Ray};
use glam::Vec3;

/// Bins per axis for the SAH sweep.
const BINS: usize = 16;
/// Ranges above this many primitives build their halves in parallel.
const PARALLEL_THRESHOLD: usize = 8 * 1024;
/// Leaves hold at most this many primitives.
const MAX_LEAF: usize = 8;
/// Ranges this small always become leaves.
const MIN_LEAF: usize = 4;

/// One node: its box and either two children or a run of primitives.
#[doc(hidden)]
///
/// An interior node's children are `index` and `index + 1`.
/// A leaf (`count > 0`) holds `order[index .. index + count]`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub(crate) struct Node {
    /// Lower corner.
    pub min: [f32; 3],
    /// Second child (interior) or first primitive (leaf).
    pub index: u32,
    /// Upper corner.
    pub max: [f32; 3],
    /// Primitive count; 0 for an interior node.
    pub count: u32,
}

/// The hierarchy.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    /// Nodes, the root first.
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
        let nodes = build_range(&mut order, 0, bounds, &centroids);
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

    /// The number of nodes.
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
        let inv = ray.direction.recip();
        let origin = ray.origin;
        let enter = |n: &Node, t_max: f32| -> f32 {
            let t0 = (Vec3::from(n.min) - origin) * inv;
            let t1 = (Vec3::from(n.max) - origin) * inv;
            let near = t0.min(t1).max_element().max(t_min);
            let far = t0.max(t1).min_element().min(t_max);
            if near <= far { near } else { f32::INFINITY }
        };
        if enter(&self.nodes[0], *t_max) == f32::INFINITY {
            return;
        }
        let mut stack = [0u32; 64];
        let mut top = 0usize;
        let mut current = 0u32;
        loop {
            let node = &self.nodes[current as usize];
            if node.count > 0 {
                for k in node.index..node.index + node.count {
                    if hit(k, t_max) {
                        return;
                    }
                }
            } else {
                let (a, b) = (node.index, node.index + 1);
                let ta = enter(&self.nodes[a as usize], *t_max);
                let tb = enter(&self.nodes[b as usize], *t_max);
                let (near, far, tn, tf) = if ta <= tb {
                    (a, b, ta, tb)
                } else {
                    (b, a, tb, ta)
                };
                if tn != f32::INFINITY {
                    if tf != f32::INFINITY {
                        stack[top] = far;
                        top += 1;
                    }
                    current = near;
                    continue;
                }
            }
            // Pop the next subtree (its entry distance may now exceed t_max; the
            // box test on its children rejects it cheaply).
            if top == 0 {
                return;
            }
            top -= 1;
            current = stack[top];
        }
    }

    /// Checks the invariants: every primitive in exactly one leaf, and every
    /// box holding its children's boxes and its primitives' boxes.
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
        let contains = |outer: &Node, inner: Aabb| {
            Vec3::from(outer.min).cmple(inner.min + 1e-5).all()
                && Vec3::from(outer.max).cmpge(inner.max - 1e-5).all()
        };
        let as_box = |n: &Node| Aabb {
            min: n.min.into(),
            max: n.max.into(),
        };
        for (i, n) in self.nodes.iter().enumerate() {
            if n.count > 0 {
                for &p in &self.order[n.index as usize..(n.index + n.count) as usize] {
                    if !contains(n, bounds[p as usize]) {
                        return Err(format!("leaf {i} does not hold primitive {p}"));
                    }
                }
            } else {
                for c in [n.index as usize, n.index as usize + 1] {
                    if c >= self.nodes.len() || c <= i || !contains(n, as_box(&self.nodes[c])) {
                        return Err(format!("node {i} does not hold child {c}"));
                    }
                }
            }
        }
        Ok(())
    }
}

/// Builds the subtree over `order` (which starts at `offset` in the full
/// order array) and returns its nodes, root first, with indices relative to
/// the returned vector.
fn build_range(order: &mut [u32], offset: usize, bounds: &[Aabb], centroids: &[Vec3]) -> Vec<Node> {
    let n = order.len();
    let mut node_box = Aabb::EMPTY;
    let mut centre_box = Aabb::EMPTY;
    for &p in order.iter() {
        node_box = node_box.union(bounds[p as usize]);
        centre_box = centre_box.grow(centroids[p as usize]);
    }
    let leaf = |node_box: Aabb| {
        vec![Node {
            min: node_box.min.into(),
            index: offset as u32,
            max: node_box.max.into(),
            count: n as u32,
        }]
    };
    if n <= MIN_LEAF {
        return leaf(node_box);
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
            return leaf(node_box);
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
                return leaf(node_box);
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
    let (left_order, right_order) = order.split_at_mut(split);
    let (left, right) = if n > PARALLEL_THRESHOLD {
        rayon::join(
            || build_range(left_order, offset, bounds, centroids),
            || build_range(right_order, offset + split, bounds, centroids),
        )
    } else {
        (
            build_range(left_order, offset, bounds, centroids),
            build_range(right_order, offset + split, bounds, centroids),
        )
    };
    // Layout [root, left root, right root, rest of left, rest of right]: the two
    // children of every node are adjacent, so one fetch brings both boxes.
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(Node {
        min: node_box.min.into(),
        index: 1,
        max: node_box.max.into(),
        count: 0,
    });
    let shift = |mut node: Node, by: u32| {
        if node.count == 0 {
            node.index += by;
        }
        node
    };
    // Subtree-local index k ≥ 1 moves to k + 2 (left) or k + |left| + 1 (right).
    let (left_shift, right_shift) = (2, left.len() as u32 + 1);
    nodes.push(shift(left[0], left_shift));
    nodes.push(shift(right[0], right_shift));
    nodes.extend(left[1..].iter().map(|&nd| shift(nd, left_shift)));
    nodes.extend(right[1..].iter().map(|&nd| shift(nd, right_shift)));
    nodes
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
