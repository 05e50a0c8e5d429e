//! The 4-wide ray–box test of the BVH's nodes: SSE on x86_64 (part of the
//! baseline instruction set, so no run-time detection is needed) and a scalar
//! version that gives bit-identical results elsewhere and in the tests.
//!
//! # NaN
//! A ray lying exactly in a slab's plane, parallel to it, gives `0 · ∞ = NaN`.
//! `max(a, b)` and `min(a, b)` here return `b` unless `a` is strictly
//! greater (smaller), as SSE's `maxps`/`minps` do, and the candidate slab
//! distance is always the first operand, so a NaN leaves the running bound
//! unchanged: the box is treated as unbounded on that axis (conservative).

/// Four boxes, structure of arrays: rows `min x, min y, min z, max x, max y, max z`.
pub(crate) type Boxes4 = [[f32; 4]; 6];

/// A ray prepared for box tests.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RayBoxes {
    origin: [f32; 3],
    inv: [f32; 3],
    /// Row of `Boxes4` holding the near plane per axis (`axis` or `axis + 3`).
    near_row: [usize; 3],
}

impl RayBoxes {
    /// Prepares a ray with this origin and direction.
    #[inline]
    pub(crate) fn new(origin: glam::Vec3, direction: glam::Vec3) -> Self {
        let inv = direction.recip();
        let row = |axis: usize, d: f32| if d.is_sign_negative() { axis + 3 } else { axis };
        RayBoxes {
            origin: origin.into(),
            inv: inv.into(),
            near_row: [row(0, inv.x), row(1, inv.y), row(2, inv.z)],
        }
    }

    /// The entry distance of the ray into each of four boxes within
    /// `[t_min, t_max]`, and the bit mask of the boxes it enters.
    #[inline]
    pub(crate) fn intersect4(&self, boxes: &Boxes4, t_min: f32, t_max: f32) -> (u32, [f32; 4]) {
        #[cfg(target_arch = "x86_64")]
        if super::sse() {
            // SAFETY: SSE is part of the x86_64 baseline.
            return unsafe { self.intersect4_sse(boxes, t_min, t_max) };
        }
        self.intersect4_scalar(boxes, t_min, t_max)
    }

    /// The scalar version of [`RayBoxes::intersect4`], with the same rounding.
    #[inline]
    pub(crate) fn intersect4_scalar(
        &self,
        boxes: &Boxes4,
        t_min: f32,
        t_max: f32,
    ) -> (u32, [f32; 4]) {
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let mut near = [t_min; 4];
        let mut far = [t_max; 4];
        for axis in 0..3 {
            let n = self.near_row[axis];
            let f = if n >= 3 { n - 3 } else { n + 3 };
            for lane in 0..4 {
                let tn = (boxes[n][lane] - self.origin[axis]) * self.inv[axis];
                let tf = (boxes[f][lane] - self.origin[axis]) * self.inv[axis];
                near[lane] = max(tn, near[lane]);
                far[lane] = min(tf, far[lane]);
            }
        }
        let mut mask = 0;
        for lane in 0..4 {
            mask |= ((near[lane] <= far[lane]) as u32) << lane;
        }
        (mask, near)
    }

    #[cfg(target_arch = "x86_64")]
    #[inline]
    unsafe fn intersect4_sse(&self, boxes: &Boxes4, t_min: f32, t_max: f32) -> (u32, [f32; 4]) {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees SSE; loads are unaligned-tolerant.
        unsafe {
            let mut near = _mm_set1_ps(t_min);
            let mut far = _mm_set1_ps(t_max);
            for axis in 0..3 {
                let n = self.near_row[axis];
                let f = if n >= 3 { n - 3 } else { n + 3 };
                let o = _mm_set1_ps(self.origin[axis]);
                let inv = _mm_set1_ps(self.inv[axis]);
                let tn = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(boxes[n].as_ptr()), o), inv);
                let tf = _mm_mul_ps(_mm_sub_ps(_mm_loadu_ps(boxes[f].as_ptr()), o), inv);
                near = _mm_max_ps(tn, near);
                far = _mm_min_ps(tf, far);
            }
            let mask = _mm_movemask_ps(_mm_cmple_ps(near, far)) as u32;
            let mut out = [0.0f32; 4];
            _mm_storeu_ps(out.as_mut_ptr(), near);
            (mask, out)
        }
    }
}

/// A fixed-capacity stack of traversal entries that is not zeroed when made:
/// the traversal starts one per ray, and zeroing 256 entries cost more than
/// a typical primary ray's whole walk of the torus (callgrind).
///
/// # Panics
/// `push` panics past the capacity (the safe outcome for a tree deeper than
/// the traversal allows).
pub(crate) struct Stack<T: Copy, const N: usize> {
    items: [std::mem::MaybeUninit<T>; N],
    len: usize,
}

impl<T: Copy, const N: usize> Stack<T, N> {
    #[inline]
    pub(crate) fn new() -> Self {
        Stack {
            items: [const { std::mem::MaybeUninit::uninit() }; N],
            len: 0,
        }
    }

    #[inline]
    pub(crate) fn push(&mut self, item: T) {
        self.items[self.len] = std::mem::MaybeUninit::new(item);
        self.len += 1;
    }

    #[inline]
    pub(crate) fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: every entry below `len` was written by `push`.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;
    use proptest::prelude::*;

    fn lanes() -> impl Strategy<Value = [f32; 4]> {
        prop_oneof![
            4 => proptest::array::uniform4(-4.0f32..4.0),
            1 => Just([0.0, 1.0, -1.0, 2.0]),
            1 => Just([f32::INFINITY, f32::NEG_INFINITY, 0.5, 0.0]),
        ]
    }

    fn component() -> impl Strategy<Value = f32> {
        prop_oneof![4 => -2.0f32..2.0, 1 => Just(0.0f32), 1 => Just(-0.0f32), 1 => Just(1.0f32)]
    }

    proptest! {
        /// SSE and scalar agree bit for bit (mask and entry distances), also
        /// for axis-parallel rays on slab planes (NaN) and empty lanes.
        #[test]
        fn sse_equals_scalar(
            rows in proptest::array::uniform6(lanes()),
            o in proptest::array::uniform3(component()),
            d in proptest::array::uniform3(component()),
            t_min in 0.0f32..1.0, t_max in prop_oneof![Just(f32::INFINITY), 1.0f32..10.0],
        ) {
            let r = RayBoxes::new(Vec3::from(o), Vec3::from(d));
            let (m1, n1) = r.intersect4(&rows, t_min, t_max);
            let (m2, n2) = r.intersect4_scalar(&rows, t_min, t_max);
            prop_assert_eq!(m1, m2);
            for lane in 0..4 {
                if m1 & (1 << lane) != 0 {
                    prop_assert_eq!(n1[lane].to_bits(), n2[lane].to_bits());
                }
            }
        }
    }

    #[test]
    fn stack_is_last_in_first_out() {
        let mut s: Stack<(u32, f32), 4> = Stack::new();
        assert_eq!(s.pop(), None);
        s.push((1, 1.0));
        s.push((2, 2.0));
        assert_eq!(s.pop(), Some((2, 2.0)));
        s.push((3, 3.0));
        assert_eq!(s.pop(), Some((3, 3.0)));
        assert_eq!(s.pop(), Some((1, 1.0)));
        assert_eq!(s.pop(), None);
    }

    #[test]
    #[should_panic]
    fn stack_overflow_panics() {
        let mut s: Stack<u32, 2> = Stack::new();
        for i in 0..3 {
            s.push(i);
        }
    }

    #[test]
    fn empty_lanes_are_never_entered() {
        let mut rows = [[0.0f32; 4]; 6];
        for r in &mut rows[..3] {
            *r = [f32::INFINITY; 4];
        }
        for r in &mut rows[3..] {
            *r = [f32::NEG_INFINITY; 4];
        }
        for d in [Vec3::X, -Vec3::Y, Vec3::new(0.0, -0.0, 1.0), Vec3::ONE] {
            let r = RayBoxes::new(Vec3::ZERO, d);
            assert_eq!(r.intersect4(&rows, 0.0, f32::INFINITY).0, 0);
            assert_eq!(r.intersect4_scalar(&rows, 0.0, f32::INFINITY).0, 0);
        }
    }
}
