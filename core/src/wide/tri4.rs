//! Four triangles tested against one ray at once: the leaves of the triangle
//! hierarchy stored as blocks of four, structure of arrays, in leaf order.
//!
//! The SSE test (baseline on x86_64, no run-time detection needed) does, lane
//! by lane, exactly the operations of [`Ray::intersect_triangle`] in the same
//! order (no fused multiply–add, the same `1 / det`), so its `t`, `u` and `v`
//! are bit for bit the scalar test's; only the early exits become masks. The
//! scalar twin calls [`Ray::intersect_triangle`] per lane, and a test checks
//! the two agree. Unused lanes hold a zero triangle (determinant 0), which the
//! degeneracy threshold always rejects.

use crate::math::Ray;
use glam::Vec3;

/// Four triangles: corner `p0` and edges `e1 = p1 − p0`, `e2 = p2 − p0`,
/// each as rows x, y, z of four lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Tri4 {
    pub p0: [[f32; 4]; 3],
    pub e1: [[f32; 4]; 3],
    pub e2: [[f32; 4]; 3],
}

/// The hits of one ray with the four triangles of a block: a bit per lane
/// that hit within `(t_min, t_max)`, and `t`, `u`, `v` per lane (meaningful
/// where the bit is set).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hits4 {
    pub mask: u32,
    pub t: [f32; 4],
    pub u: [f32; 4],
    pub v: [f32; 4],
}

impl Tri4 {
    /// Puts triangle (`p0`, `e1`, `e2`) into `lane`.
    pub(crate) fn set(&mut self, lane: usize, p0: Vec3, e1: Vec3, e2: Vec3) {
        for axis in 0..3 {
            self.p0[axis][lane] = p0[axis];
            self.e1[axis][lane] = e1[axis];
            self.e2[axis][lane] = e2[axis];
        }
    }

    /// The corner and edges of `lane`.
    #[inline]
    pub(crate) fn get(&self, lane: usize) -> (Vec3, Vec3, Vec3) {
        let row = |r: &[[f32; 4]; 3]| Vec3::new(r[0][lane], r[1][lane], r[2][lane]);
        (row(&self.p0), row(&self.e1), row(&self.e2))
    }

    /// The ray's hits with the four triangles.
    #[inline]
    pub(crate) fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Hits4 {
        #[cfg(target_arch = "x86_64")]
        if super::sse() {
            // SAFETY: SSE and SSE2 are part of the x86_64 baseline.
            return unsafe { self.intersect_sse(ray, t_min, t_max) };
        }
        self.intersect_scalar(ray, t_min, t_max)
    }

    /// The scalar twin of [`Tri4::intersect`]: the one triangle test, lane by lane.
    pub(crate) fn intersect_scalar(&self, ray: &Ray, t_min: f32, t_max: f32) -> Hits4 {
        let mut h = Hits4 {
            mask: 0,
            t: [0.0; 4],
            u: [0.0; 4],
            v: [0.0; 4],
        };
        for lane in 0..4 {
            let (p0, e1, e2) = self.get(lane);
            if let Some((t, u, v)) = ray.intersect_triangle(p0, e1, e2, t_min, t_max) {
                h.mask |= 1 << lane;
                h.t[lane] = t;
                h.u[lane] = u;
                h.v[lane] = v;
            }
        }
        h
    }

    #[cfg(target_arch = "x86_64")]
    #[inline]
    unsafe fn intersect_sse(&self, ray: &Ray, t_min: f32, t_max: f32) -> Hits4 {
        use std::arch::x86_64::*;
        // SAFETY: SSE/SSE2 are baseline; every load is from an aligned row of four.
        unsafe {
            let ld = |r: &[f32; 4]| _mm_load_ps(r.as_ptr());
            let (e1x, e1y, e1z) = (ld(&self.e1[0]), ld(&self.e1[1]), ld(&self.e1[2]));
            let (e2x, e2y, e2z) = (ld(&self.e2[0]), ld(&self.e2[1]), ld(&self.e2[2]));
            let dx = _mm_set1_ps(ray.direction.x);
            let dy = _mm_set1_ps(ray.direction.y);
            let dz = _mm_set1_ps(ray.direction.z);
            // pv = d × e2
            let pvx = _mm_sub_ps(_mm_mul_ps(dy, e2z), _mm_mul_ps(e2y, dz));
            let pvy = _mm_sub_ps(_mm_mul_ps(dz, e2x), _mm_mul_ps(e2z, dx));
            let pvz = _mm_sub_ps(_mm_mul_ps(dx, e2y), _mm_mul_ps(e2x, dy));
            // det = e1 · pv
            let det = _mm_add_ps(
                _mm_add_ps(_mm_mul_ps(e1x, pvx), _mm_mul_ps(e1y, pvy)),
                _mm_mul_ps(e1z, pvz),
            );
            let abs = _mm_andnot_ps(_mm_set1_ps(-0.0), det);
            let usable = _mm_and_ps(
                _mm_cmpge_ps(abs, _mm_set1_ps(crate::math::MIN_TRIANGLE_DETERMINANT)),
                _mm_cmplt_ps(abs, _mm_set1_ps(f32::INFINITY)),
            );
            let inv = _mm_div_ps(_mm_set1_ps(1.0), det);
            // tv = o − p0
            let tvx = _mm_sub_ps(_mm_set1_ps(ray.origin.x), ld(&self.p0[0]));
            let tvy = _mm_sub_ps(_mm_set1_ps(ray.origin.y), ld(&self.p0[1]));
            let tvz = _mm_sub_ps(_mm_set1_ps(ray.origin.z), ld(&self.p0[2]));
            let u = _mm_mul_ps(
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(tvx, pvx), _mm_mul_ps(tvy, pvy)),
                    _mm_mul_ps(tvz, pvz),
                ),
                inv,
            );
            let zero = _mm_setzero_ps();
            let one = _mm_set1_ps(1.0);
            let mut ok = _mm_and_ps(
                usable,
                _mm_and_ps(_mm_cmpge_ps(u, zero), _mm_cmple_ps(u, one)),
            );
            // qv = tv × e1
            let qvx = _mm_sub_ps(_mm_mul_ps(tvy, e1z), _mm_mul_ps(e1y, tvz));
            let qvy = _mm_sub_ps(_mm_mul_ps(tvz, e1x), _mm_mul_ps(e1z, tvx));
            let qvz = _mm_sub_ps(_mm_mul_ps(tvx, e1y), _mm_mul_ps(e1x, tvy));
            let v = _mm_mul_ps(
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(dx, qvx), _mm_mul_ps(dy, qvy)),
                    _mm_mul_ps(dz, qvz),
                ),
                inv,
            );
            // Rejected when v < 0 or u + v > 1 (a NaN passes, as in the scalar test).
            ok = _mm_and_ps(
                ok,
                _mm_and_ps(_mm_cmpnlt_ps(v, zero), _mm_cmpngt_ps(_mm_add_ps(u, v), one)),
            );
            let t = _mm_mul_ps(
                _mm_add_ps(
                    _mm_add_ps(_mm_mul_ps(e2x, qvx), _mm_mul_ps(e2y, qvy)),
                    _mm_mul_ps(e2z, qvz),
                ),
                inv,
            );
            ok = _mm_and_ps(
                ok,
                _mm_and_ps(
                    _mm_cmpgt_ps(t, _mm_set1_ps(t_min)),
                    _mm_cmplt_ps(t, _mm_set1_ps(t_max)),
                ),
            );
            let mut h = Hits4 {
                mask: _mm_movemask_ps(ok) as u32,
                t: [0.0; 4],
                u: [0.0; 4],
                v: [0.0; 4],
            };
            _mm_storeu_ps(h.t.as_mut_ptr(), t);
            _mm_storeu_ps(h.u.as_mut_ptr(), u);
            _mm_storeu_ps(h.v.as_mut_ptr(), v);
            h
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn coord() -> impl Strategy<Value = f32> {
        prop_oneof![
            6 => -3.0f32..3.0,
            1 => Just(0.0f32),
            1 => Just(1.0f32),
            1 => Just(-1.0f32),
            1 => Just(1e-20f32),
            1 => Just(f32::INFINITY),
            1 => Just(f32::NAN),
        ]
    }

    fn vec3() -> impl Strategy<Value = Vec3> {
        proptest::array::uniform3(coord()).prop_map(Vec3::from)
    }

    proptest! {
        /// SSE and scalar agree bit for bit: the mask, and t, u, v of every lane that hit.
        #[test]
        fn sse_equals_scalar(
            tris in proptest::array::uniform4((vec3(), vec3(), vec3(), 0u8..4)),
            o in proptest::array::uniform3(-3.0f32..3.0),
            d in proptest::array::uniform3(-1.0f32..1.0),
            t_min in prop_oneof![Just(0.0f32), 0.0f32..1.0],
            t_max in prop_oneof![Just(f32::INFINITY), 0.5f32..10.0],
        ) {
            let Some(d) = Vec3::from(d).try_normalize() else { return Ok(()) };
            let ray = Ray::new(Vec3::from(o), d);
            let mut b = Tri4::default();
            for (lane, &(p, e1, e2, kind)) in tris.iter().enumerate() {
                // Some lanes aimed at the ray, so that hits are common.
                let p = if kind == 0 { ray.at(2.0) - 0.3 * e1 - 0.3 * e2 } else { p };
                if kind != 3 {
                    b.set(lane, p, e1, e2);
                }
            }
            let (s, r) = (b.intersect(&ray, t_min, t_max), b.intersect_scalar(&ray, t_min, t_max));
            prop_assert_eq!(s.mask, r.mask);
            for lane in (0..4).filter(|l| s.mask & (1 << l) != 0) {
                prop_assert_eq!(s.t[lane].to_bits(), r.t[lane].to_bits());
                prop_assert_eq!(s.u[lane].to_bits(), r.u[lane].to_bits());
                prop_assert_eq!(s.v[lane].to_bits(), r.v[lane].to_bits());
            }
        }
    }

    #[test]
    fn empty_lanes_never_hit() {
        let b = Tri4::default();
        for d in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::ONE.normalize()] {
            let ray = Ray::new(Vec3::ZERO, d);
            assert_eq!(b.intersect(&ray, 0.0, f32::INFINITY).mask, 0);
            assert_eq!(b.intersect_scalar(&ray, 0.0, f32::INFINITY).mask, 0);
        }
    }
}
