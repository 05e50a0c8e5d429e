//! Packets of primary rays that share an origin, walked through the triangle
//! hierarchy together: one interval-arithmetic box test per node for the
//! whole packet (SSE, with a bit-identical scalar twin), exact per-ray box and
//! triangle tests only at the leaves.
//!
//! # Why the interval test never loses a ray's hit
//! All rays of a packet start at the same origin `o` and their reciprocal
//! directions have the same sign per axis, all finite. For a slab plane at
//! `p`, every ray's own box test computes `s = p − o` (the same number for all
//! of them) and then `s · inv`, rounded. Rounding is monotone, so the rounded
//! `s · inv` of every ray lies between the rounded `s · inv_lo` and
//! `s · inv_hi` (`inv_lo`, `inv_hi` the packet's smallest and largest
//! reciprocal on that axis). Taking the smaller of the two for the near
//! planes and the larger for the far planes, with the packet's smallest
//! `t_min` and largest `t_max`, bounds every ray's entry from below and exit
//! from above: the packet test rejects a box only when every ray's own test
//! would reject it.

use super::boxes4::Boxes4;
use glam::Vec3;

/// Rays per packet.
pub(crate) const PACKET: usize = 8;

/// The interval bounds of a packet of rays with a common origin.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Frustum {
    origin: [f32; 3],
    inv_lo: [f32; 3],
    inv_hi: [f32; 3],
    /// Row of `Boxes4` holding the near plane per axis (`axis` or `axis + 3`).
    near_row: [usize; 3],
    far_row: [usize; 3],
}

impl Frustum {
    /// The bounds of rays from `origin` along `directions`, or `None` unless
    /// every reciprocal direction is finite and they agree in sign per axis.
    #[cfg(test)]
    pub(crate) fn new(origin: Vec3, directions: impl IntoIterator<Item = Vec3>) -> Option<Self> {
        let rays: Vec<crate::math::Ray> = directions
            .into_iter()
            .map(|d| crate::math::Ray::new(origin, d))
            .collect();
        if rays.is_empty() || rays.len() > PACKET {
            return None;
        }
        let t_min = vec![0.0; rays.len()];
        Rays8::new(&rays, &t_min).frustum()
    }

    /// A lower bound of every ray's entry distance into each of four boxes,
    /// and the mask of the boxes some ray may enter within `[t_min, t_max]`.
    #[inline]
    pub(crate) fn intersect4(&self, boxes: &Boxes4, t_min: f32, t_max: f32) -> (u32, [f32; 4]) {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: SSE is part of the x86_64 baseline.
            unsafe { self.intersect4_sse(boxes, t_min, t_max) }
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            self.intersect4_scalar(boxes, t_min, t_max)
        }
    }

    /// The scalar twin of [`Frustum::intersect4`], with the same rounding.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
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
            let (n, f) = (self.near_row[axis], self.far_row[axis]);
            let (lo, hi) = (self.inv_lo[axis], self.inv_hi[axis]);
            for lane in 0..4 {
                let sn = boxes[n][lane] - self.origin[axis];
                let sf = boxes[f][lane] - self.origin[axis];
                near[lane] = max(min(sn * lo, sn * hi), near[lane]);
                far[lane] = min(max(sf * lo, sf * hi), far[lane]);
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
        // SAFETY: SSE is baseline; loads are unaligned-tolerant.
        unsafe {
            let mut near = _mm_set1_ps(t_min);
            let mut far = _mm_set1_ps(t_max);
            for axis in 0..3 {
                let o = _mm_set1_ps(self.origin[axis]);
                let lo = _mm_set1_ps(self.inv_lo[axis]);
                let hi = _mm_set1_ps(self.inv_hi[axis]);
                let sn = _mm_sub_ps(_mm_loadu_ps(boxes[self.near_row[axis]].as_ptr()), o);
                let sf = _mm_sub_ps(_mm_loadu_ps(boxes[self.far_row[axis]].as_ptr()), o);
                let tn = _mm_min_ps(_mm_mul_ps(sn, lo), _mm_mul_ps(sn, hi));
                let tf = _mm_max_ps(_mm_mul_ps(sf, lo), _mm_mul_ps(sf, hi));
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

/// The rays of a packet, structure of arrays, for the eight-lane (AVX) box
/// and triangle tests at the leaves. Unused lanes repeat the last ray.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub(crate) struct Rays8 {
    pub o: [[f32; PACKET]; 3],
    pub d: [[f32; PACKET]; 3],
    /// `1 / d`, as the single-ray box test computes it.
    pub inv: [[f32; PACKET]; 3],
    pub t_min: [f32; PACKET],
    /// Rows of `Boxes4` holding the near and far planes per axis (the same
    /// for every ray of a packet: [`Frustum::new`] checks the signs).
    near_row: [usize; 3],
    far_row: [usize; 3],
}

impl Rays8 {
    /// The lanes of `rays` (one to [`PACKET`]), each with its `t_min`.
    #[cfg(test)]
    pub(crate) fn new(rays: &[crate::math::Ray], t_min: &[f32]) -> Self {
        Self::gather(rays.len(), |k| (rays[k], t_min[k]))
    }

    /// The lanes of rays `0..n` (one to [`PACKET`]) as `ray(k)` gives them
    /// (the ray and its `t_min`).
    #[inline]
    pub(crate) fn gather(n: usize, ray: impl Fn(usize) -> (crate::math::Ray, f32)) -> Self {
        let mut r = Rays8 {
            o: [[0.0; PACKET]; 3],
            d: [[0.0; PACKET]; 3],
            inv: [[0.0; PACKET]; 3],
            t_min: [0.0; PACKET],
            near_row: [0, 1, 2],
            far_row: [3, 4, 5],
        };
        for lane in 0..PACKET {
            let (ray, t_min) = ray(lane.min(n - 1));
            for axis in 0..3 {
                r.o[axis][lane] = ray.origin[axis];
                r.d[axis][lane] = ray.direction[axis];
            }
            r.t_min[lane] = t_min;
        }
        // The same reciprocal as the rays' own box tests (`RayBoxes::new`).
        for axis in 0..3 {
            for lane in 0..PACKET {
                r.inv[axis][lane] = 1.0 / r.d[axis][lane];
            }
        }
        r
    }

    /// The interval bounds of the first `n` lanes, or `None` unless they
    /// share their origin and every reciprocal direction is finite, with the
    /// same sign per axis; also sets the lanes' near and far rows.
    pub(crate) fn frustum(&mut self) -> Option<Frustum> {
        let mut f = Frustum {
            origin: [self.o[0][0], self.o[1][0], self.o[2][0]],
            inv_lo: [0.0; 3],
            inv_hi: [0.0; 3],
            near_row: [0; 3],
            far_row: [0; 3],
        };
        // Lanes past the packet's rays repeat its last one, so all eight
        // lanes give the same answer as the rays alone.
        for axis in 0..3 {
            let (inv, o) = (&self.inv[axis], &self.o[axis]);
            let negative = inv[0].is_sign_negative();
            let (mut lo, mut hi) = (inv[0], inv[0]);
            let mut ok = true;
            for lane in 0..PACKET {
                let x = inv[lane];
                ok &= x.is_finite()
                    & (x.is_sign_negative() == negative)
                    & (o[lane].to_bits() == f.origin[axis].to_bits());
                lo = if x < lo { x } else { lo };
                hi = if x > hi { x } else { hi };
            }
            if !ok {
                return None;
            }
            f.inv_lo[axis] = lo;
            f.inv_hi[axis] = hi;
            f.near_row[axis] = if negative { axis + 3 } else { axis };
            f.far_row[axis] = if negative { axis } else { axis + 3 };
        }
        self.near_row = f.near_row;
        self.far_row = f.far_row;
        Some(f)
    }

    /// For rays that need not share an origin (shadow rays): whether every
    /// lane's reciprocal direction is finite with the same sign per axis, as
    /// the eight-ray box test ([`Rays8::enter_avx`]) needs to pick each
    /// lane's near and far planes as its own test does; if so, sets them.
    pub(crate) fn same_signs(&mut self) -> bool {
        for axis in 0..3 {
            let inv = &self.inv[axis];
            let negative = inv[0].is_sign_negative();
            if !inv
                .iter()
                .all(|x| x.is_finite() & (x.is_sign_negative() == negative))
            {
                return false;
            }
            self.near_row[axis] = if negative { axis + 3 } else { axis };
            self.far_row[axis] = if negative { axis } else { axis + 3 };
        }
        true
    }

    /// The ray of `lane`.
    fn ray(&self, lane: usize) -> crate::math::Ray {
        let v = |r: &[[f32; PACKET]; 3]| Vec3::new(r[0][lane], r[1][lane], r[2][lane]);
        crate::math::Ray::new(v(&self.o), v(&self.d))
    }

    /// Scalar twin of [`Rays8::enter_avx`]: the lanes whose own box test
    /// ([`RayBoxes::intersect4`](super::boxes4::RayBoxes)) enters box `c` of
    /// `boxes` within `(t_min, limit)`.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    pub(crate) fn enter_scalar(&self, boxes: &Boxes4, c: usize, limit: &[f32; PACKET]) -> u32 {
        let mut mask = 0;
        for (lane, (&t_min, &t_max)) in self.t_min.iter().zip(limit).enumerate() {
            let ray = self.ray(lane);
            let rb = super::boxes4::RayBoxes::new(ray.origin, ray.direction);
            let (m, _) = rb.intersect4_scalar(boxes, t_min, t_max);
            mask |= ((m >> c) & 1) << lane;
        }
        mask
    }

    /// The lanes whose own box test enters box `c` of `boxes` within
    /// `(t_min, limit)`, eight at once, with the single-ray test's operations.
    ///
    /// Compiled with AVX: callable without `unsafe` only from functions
    /// compiled with it too (the tracer's packet walk).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    pub(crate) fn enter_avx(&self, boxes: &Boxes4, c: usize, limit: &[f32; PACKET]) -> u32 {
        use std::arch::x86_64::*;
        // SAFETY: the loads read 8 floats at `t_min`, `limit`, `o` and `inv`, each an
        // array of 8, `Rays8`'s 32-byte aligned (`_mm256_load_ps`), `limit` not
        // (`_mm256_loadu_ps`).
        unsafe {
            let mut near = _mm256_load_ps(self.t_min.as_ptr());
            let mut far = _mm256_loadu_ps(limit.as_ptr());
            for axis in 0..3 {
                let o = _mm256_load_ps(self.o[axis].as_ptr());
                let inv = _mm256_load_ps(self.inv[axis].as_ptr());
                let pn = _mm256_set1_ps(boxes[self.near_row[axis]][c]);
                let pf = _mm256_set1_ps(boxes[self.far_row[axis]][c]);
                let tn = _mm256_mul_ps(_mm256_sub_ps(pn, o), inv);
                let tf = _mm256_mul_ps(_mm256_sub_ps(pf, o), inv);
                near = _mm256_max_ps(tn, near);
                far = _mm256_min_ps(tf, far);
            }
            _mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(near, far)) as u32
        }
    }

    /// The eight lanes against one sphere: the lanes that meet it in
    /// `(t_min, limit)`, where (the nearer root inside the range, else with
    /// `!front_only` the farther), and the lanes the common formula covers.
    /// Each lane does [`Ray::sphere_roots`](crate::math::Ray::sphere_roots)'
    /// operations and [`Ray::intersect_sphere`](crate::math::Ray::intersect_sphere)'s
    /// (`intersect_sphere_front`'s) comparisons, as a loop over the lanes
    /// without branches, which compiles to vector instructions; a lane outside
    /// the third mask (a radius whose square is not a normal float, a
    /// perpendicular distance whose square overflows) takes the rescaled
    /// formula, which the caller asks of the single ray.
    #[inline(always)]
    pub(crate) fn sphere_hits(
        &self,
        center: Vec3,
        radius: f32,
        limit: &[f32; PACKET],
        front_only: bool,
    ) -> (u32, [f32; PACKET], u32) {
        let r2 = radius * radius;
        let r2_ok = r2.is_finite() && r2 >= f32::MIN_POSITIVE;
        let c = [center.x, center.y, center.z];
        let (mut t, mut hit, mut exact) = ([0.0f32; PACKET], 0u32, 0u32);
        for i in 0..PACKET {
            let oc = [0, 1, 2].map(|k| self.o[k][i] - c[k]);
            let d = [0, 1, 2].map(|k| self.d[k][i]);
            let b = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
            let perp = [0, 1, 2].map(|k| oc[k] - b * d[k]);
            let p2 = perp[0] * perp[0] + perp[1] * perp[1] + perp[2] * perp[2];
            let ok = r2_ok & p2.is_finite();
            let disc = r2 - p2;
            let root = disc.sqrt();
            let (near, far) = (-b - root, -b + root);
            let (lo, hi) = (self.t_min[i], limit[i]);
            let near_in = (near > lo) & (near < hi);
            let far_in = !front_only & (far > lo) & (far < hi);
            t[i] = if near_in { near } else { far };
            hit |= ((ok & (disc >= 0.0) & (near_in | far_in)) as u32) << i;
            exact |= (ok as u32) << i;
        }
        (hit, t, exact)
    }

    /// Scalar twin of [`Rays8::triangle_avx`]: [`Ray::intersect_triangle`](crate::math::Ray::intersect_triangle) per lane.
    #[cfg_attr(target_arch = "x86_64", allow(dead_code))]
    pub(crate) fn triangle_scalar(
        &self,
        p0: Vec3,
        e1: Vec3,
        e2: Vec3,
        limit: &[f32; PACKET],
    ) -> (u32, [f32; PACKET], [f32; PACKET], [f32; PACKET]) {
        let (mut mask, mut t, mut u, mut v) = (0, [0.0; PACKET], [0.0; PACKET], [0.0; PACKET]);
        for lane in 0..PACKET {
            if let Some(h) =
                self.ray(lane)
                    .intersect_triangle(p0, e1, e2, self.t_min[lane], limit[lane])
            {
                mask |= 1 << lane;
                (t[lane], u[lane], v[lane]) = h;
            }
        }
        (mask, t, u, v)
    }

    /// One triangle against the eight rays, each within `(t_min, limit)`:
    /// the lanes that hit, and `t`, `u`, `v` per lane, bit for bit those of
    /// [`Ray::intersect_triangle`](crate::math::Ray::intersect_triangle).
    ///
    /// Compiled with AVX: callable without `unsafe` only from functions
    /// compiled with it too (the tracer's packet walk).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    pub(crate) fn triangle_avx(
        &self,
        p0: Vec3,
        e1: Vec3,
        e2: Vec3,
        limit: &[f32; PACKET],
    ) -> (u32, [f32; PACKET], [f32; PACKET], [f32; PACKET]) {
        use std::arch::x86_64::*;
        // SAFETY: the loads read 8 floats of `Rays8`'s 32-byte aligned rows and of
        // `limit` (unaligned); the stores write 8 floats into arrays of 8.
        unsafe {
            let s = _mm256_set1_ps;
            let (e1x, e1y, e1z) = (s(e1.x), s(e1.y), s(e1.z));
            let (e2x, e2y, e2z) = (s(e2.x), s(e2.y), s(e2.z));
            let dx = _mm256_load_ps(self.d[0].as_ptr());
            let dy = _mm256_load_ps(self.d[1].as_ptr());
            let dz = _mm256_load_ps(self.d[2].as_ptr());
            let (mul, add, sub) = (_mm256_mul_ps, _mm256_add_ps, _mm256_sub_ps);
            // pv = d × e2
            let pvx = sub(mul(dy, e2z), mul(e2y, dz));
            let pvy = sub(mul(dz, e2x), mul(e2z, dx));
            let pvz = sub(mul(dx, e2y), mul(e2x, dy));
            let det = add(add(mul(e1x, pvx), mul(e1y, pvy)), mul(e1z, pvz));
            let abs = _mm256_andnot_ps(s(-0.0), det);
            let usable = _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GE_OQ>(abs, s(crate::math::MIN_TRIANGLE_DETERMINANT)),
                _mm256_cmp_ps::<_CMP_LT_OQ>(abs, s(f32::INFINITY)),
            );
            let inv = _mm256_div_ps(s(1.0), det);
            // tv = o − p0
            let tvx = sub(_mm256_load_ps(self.o[0].as_ptr()), s(p0.x));
            let tvy = sub(_mm256_load_ps(self.o[1].as_ptr()), s(p0.y));
            let tvz = sub(_mm256_load_ps(self.o[2].as_ptr()), s(p0.z));
            let u = mul(add(add(mul(tvx, pvx), mul(tvy, pvy)), mul(tvz, pvz)), inv);
            let (zero, one) = (_mm256_setzero_ps(), s(1.0));
            let mut ok = _mm256_and_ps(
                usable,
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GE_OQ>(u, zero),
                    _mm256_cmp_ps::<_CMP_LE_OQ>(u, one),
                ),
            );
            // qv = tv × e1
            let qvx = sub(mul(tvy, e1z), mul(e1y, tvz));
            let qvy = sub(mul(tvz, e1x), mul(e1z, tvx));
            let qvz = sub(mul(tvx, e1y), mul(e1x, tvy));
            let v = mul(add(add(mul(dx, qvx), mul(dy, qvy)), mul(dz, qvz)), inv);
            // Rejected when v < 0 or u + v > 1 (a NaN passes, as in the scalar test).
            ok = _mm256_and_ps(
                ok,
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_NLT_UQ>(v, zero),
                    _mm256_cmp_ps::<_CMP_NGT_UQ>(add(u, v), one),
                ),
            );
            let t = mul(add(add(mul(e2x, qvx), mul(e2y, qvy)), mul(e2z, qvz)), inv);
            ok = _mm256_and_ps(
                ok,
                _mm256_and_ps(
                    _mm256_cmp_ps::<_CMP_GT_OQ>(t, _mm256_load_ps(self.t_min.as_ptr())),
                    _mm256_cmp_ps::<_CMP_LT_OQ>(t, _mm256_loadu_ps(limit.as_ptr())),
                ),
            );
            let (mut to, mut uo, mut vo) = ([0.0; PACKET], [0.0; PACKET], [0.0; PACKET]);
            _mm256_storeu_ps(to.as_mut_ptr(), t);
            _mm256_storeu_ps(uo.as_mut_ptr(), u);
            _mm256_storeu_ps(vo.as_mut_ptr(), v);
            (_mm256_movemask_ps(ok) as u32, to, uo, vo)
        }
    }
}

/// The nearest hits of up to [`PACKET`] rays from one origin (`rays`,
/// prepared as `lanes`, bounded by `frustum`), each in `(t_min[r], t_max[r])`;
/// with `cull`, back faces are passed through. Each is the hit
/// [`Tracer::closest_hit`](crate::trace::Tracer::closest_hit) finds: the
/// whole-packet walk where the CPU has AVX (and `ILLUME_SIMD` allows it),
/// else ray by ray.
pub(crate) fn closest_hits(
    tracer: &crate::trace::Tracer,
    frustum: &Frustum,
    lanes: &Rays8,
    rays: &[crate::math::Ray],
    t_max: &[f32],
    cull: bool,
) -> [Option<(f32, crate::trace::HitRef)>; PACKET] {
    #[cfg(target_arch = "x86_64")]
    if super::avx() {
        // SAFETY: the CPU has AVX, the one feature the packet walk is compiled with.
        return unsafe { tracer.closest_hits_packet_avx(frustum, lanes, rays, t_max, cull) };
    }
    let _ = frustum;
    tracer.closest_hits_packet_scalar(lanes, rays, t_max, cull)
}

/// Which of up to [`PACKET`] shadow rays (`rays`, prepared as `lanes` with
/// [`Rays8::same_signs`], each up to `t_max[r]`) something blocks, bit `r`
/// for ray `r`: [`Tracer::occluded`](crate::trace::Tracer::occluded)'s
/// answers, the packet's walk where the CPU has AVX, else ray by ray.
pub(crate) fn occluded(
    tracer: &crate::trace::Tracer,
    lanes: &Rays8,
    rays: &[crate::math::Ray],
    t_max: &[f32],
) -> u32 {
    #[cfg(target_arch = "x86_64")]
    if super::avx() {
        // SAFETY: the CPU has AVX, the one feature the walk is compiled with.
        return unsafe { tracer.occluded_packet_avx(lanes, rays, t_max) };
    }
    let _ = lanes;
    tracer.occluded_each(rays, t_max)
}

#[cfg(test)]
mod tests {
    use super::super::boxes4::RayBoxes;
    use super::*;
    use crate::math::Ray;
    use proptest::prelude::*;

    fn lanes() -> impl Strategy<Value = [f32; 4]> {
        prop_oneof![
            4 => proptest::array::uniform4(-4.0f32..4.0),
            1 => Just([0.0, 1.0, -1.0, 2.0]),
            1 => Just([f32::INFINITY, f32::NEG_INFINITY, 0.5, 0.0]),
        ]
    }

    fn boxes() -> impl Strategy<Value = Boxes4> {
        proptest::array::uniform6(lanes())
    }

    /// Directions around `base`, all with the same signs as `base`.
    fn packet(base: Vec3, jitter: &[[f32; 3]]) -> Vec<Vec3> {
        jitter
            .iter()
            .map(|j| (base + 0.2 * Vec3::from(*j) * base.abs()).normalize())
            .collect()
    }

    proptest! {
        /// SSE and scalar agree bit for bit (mask, and bounds where entered).
        #[test]
        fn sse_equals_scalar(
            rows in boxes(),
            o in proptest::array::uniform3(-2.0f32..2.0),
            base in proptest::array::uniform3(prop_oneof![-1.0f32..-0.05, 0.05f32..1.0]),
            jitter in proptest::collection::vec(proptest::array::uniform3(-1.0f32..1.0), 1..9),
            t_min in 0.0f32..1.0, t_max in prop_oneof![Just(f32::INFINITY), 1.0f32..10.0],
        ) {
            let dirs = packet(Vec3::from(base), &jitter);
            let f = Frustum::new(Vec3::from(o), dirs.iter().copied()).expect("same signs");
            let (m1, n1) = f.intersect4(&rows, t_min, t_max);
            let (m2, n2) = f.intersect4_scalar(&rows, t_min, t_max);
            prop_assert_eq!(m1, m2);
            for lane in 0..4 {
                if m1 & (1 << lane) != 0 {
                    prop_assert_eq!(n1[lane].to_bits(), n2[lane].to_bits());
                }
            }
        }

        /// The packet test keeps every box one of its rays enters, with an
        /// entry bound no larger than that ray's entry distance.
        #[test]
        fn packet_test_is_conservative(
            rows in boxes(),
            o in proptest::array::uniform3(-2.0f32..2.0),
            base in proptest::array::uniform3(prop_oneof![-1.0f32..-0.05, 0.05f32..1.0]),
            jitter in proptest::collection::vec(proptest::array::uniform3(-1.0f32..1.0), 1..9),
            t_min in 0.0f32..1.0, t_max in prop_oneof![Just(f32::INFINITY), 1.0f32..10.0],
        ) {
            let dirs = packet(Vec3::from(base), &jitter);
            let f = Frustum::new(Vec3::from(o), dirs.iter().copied()).expect("same signs");
            let (mask, near) = f.intersect4(&rows, t_min, t_max);
            for d in dirs {
                let (m, n) = RayBoxes::new(Vec3::from(o), d).intersect4(&rows, t_min, t_max);
                prop_assert_eq!(m & !mask, 0);
                for lane in (0..4).filter(|l| m & (1 << l) != 0) {
                    prop_assert!(near[lane] <= n[lane]);
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    proptest! {
        /// The eight-lane box and triangle tests equal their scalar twins bit for bit.
        #[test]
        fn avx_lanes_equal_scalar(
            rows in boxes(),
            o in proptest::array::uniform3(-2.0f32..2.0),
            base in proptest::array::uniform3(prop_oneof![-1.0f32..-0.05, 0.05f32..1.0]),
            jitter in proptest::collection::vec(proptest::array::uniform3(-1.0f32..1.0), 1..9),
            t_min in proptest::collection::vec(prop_oneof![Just(0.0f32), 0.0f32..1.0], 8),
            limit in proptest::array::uniform8(prop_oneof![Just(f32::INFINITY), 1.0f32..10.0]),
            tri in proptest::array::uniform3(proptest::array::uniform3(prop_oneof![8 => -3.0f32..3.0, 1 => Just(0.0f32), 1 => Just(f32::NAN)])),
            aimed in any::<bool>(),
        ) {
            if !std::arch::is_x86_feature_detected!("avx") {
                return Ok(());
            }
            let dirs = packet(Vec3::from(base), &jitter);
            let f = Frustum::new(Vec3::from(o), dirs.iter().copied()).expect("same signs");
            let rays: Vec<crate::math::Ray> = dirs.iter().map(|&d| crate::math::Ray::new(Vec3::from(o), d)).collect();
            let mut r = Rays8::new(&rays, &t_min[..rays.len()]);
            prop_assert!(r.frustum().is_some());
            let _ = f;
            for c in 0..4 {
                // SAFETY: AVX was detected above.
                let m = unsafe { r.enter_avx(&rows, c, &limit) };
                prop_assert_eq!(m, r.enter_scalar(&rows, c, &limit));
            }
            let [p0, e1, e2] = tri.map(Vec3::from);
            let p0 = if aimed { rays[0].at(2.0) - 0.3 * e1 - 0.3 * e2 } else { p0 };
            // SAFETY: AVX was detected above.
            let a = unsafe { r.triangle_avx(p0, e1, e2, &limit) };
            let b = r.triangle_scalar(p0, e1, e2, &limit);
            prop_assert_eq!(a.0, b.0);
            for lane in (0..PACKET).filter(|l| a.0 & (1 << l) != 0) {
                prop_assert_eq!(a.1[lane].to_bits(), b.1[lane].to_bits());
                prop_assert_eq!(a.2[lane].to_bits(), b.2[lane].to_bits());
                prop_assert_eq!(a.3[lane].to_bits(), b.3[lane].to_bits());
            }
        }
    }

    proptest! {
        /// Each lane's sphere hit is the single ray's, bit for bit.
        #[test]
        fn sphere_lanes_equal_single_rays(
            jitter in proptest::collection::vec(proptest::array::uniform3(-0.3f32..0.3), 8),
            origin in proptest::array::uniform3(-4.0f32..4.0),
            center in proptest::array::uniform3(-2.0f32..2.0),
            radius in prop_oneof![0.01f32..3.0, Just(1e-30f32), Just(3e19f32)],
            t_min in 0.0f32..2.0,
            limit in proptest::array::uniform8(0.0f32..20.0),
            front_only in any::<bool>(),
        ) {
            let origin = Vec3::from(origin);
            let center = Vec3::from(center);
            let dirs = packet((center - origin).normalize_or(Vec3::X), &jitter);
            let rays: Vec<Ray> = dirs.iter().map(|&d| Ray::new(origin, d)).collect();
            let r = Rays8::new(&rays, &[t_min; 8]);
            let (hit, t, exact) = r.sphere_hits(center, radius, &limit, front_only);
            for (i, ray) in rays.iter().enumerate() {
                if exact >> i & 1 == 0 {
                    continue;
                }
                let single = if front_only {
                    ray.intersect_sphere_front(center, radius, t_min, limit[i])
                } else {
                    ray.intersect_sphere(center, radius, t_min, limit[i])
                };
                let lane = (hit >> i & 1 == 1).then_some(t[i]);
                prop_assert_eq!(lane.map(f32::to_bits), single.map(f32::to_bits));
            }
        }
    }

    #[test]
    fn mixed_signs_and_axis_parallel_rays_make_no_packet() {
        let o = Vec3::ZERO;
        assert!(Frustum::new(o, [Vec3::new(0.6, 0.8, 0.0)]).is_none());
        assert!(Frustum::new(o, [Vec3::new(0.6, 0.0, 0.8), Vec3::new(0.6, -0.0, 0.8)]).is_none());
        assert!(
            Frustum::new(o, [Vec3::new(0.6, 0.48, 0.64), Vec3::new(-0.6, 0.48, 0.64)]).is_none()
        );
        assert!(
            Frustum::new(o, [Vec3::new(0.6, 0.48, 0.64), Vec3::new(0.48, 0.6, 0.64)]).is_some()
        );
        assert!(Frustum::new(o, std::iter::empty()).is_none());
    }
}
