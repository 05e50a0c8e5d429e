//! The AVX2 path of [`super::scan_columns`].

use super::ColumnScan;
use std::arch::x86_64::*;

/// See [`super::scan_columns`].
///
/// # Safety
/// The CPU must support AVX2, and `depth` and `ids` must hold
/// `(columns − 1) · stride + 8` elements.
#[target_feature(enable = "avx2")]
pub unsafe fn scan_columns_avx2(
    scan: &ColumnScan,
    columns: usize,
    stride: usize,
    depth: &mut [f32],
    ids: &mut [u32],
) {
    // SAFETY (whole body): the loads and stores touch lanes
    // `c · stride .. c · stride + 8` for `c < columns`, inside the slices by
    // the caller's contract; unaligned accesses are used throughout.
    unsafe {
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let per_lane = |start: i32, down: i32| {
            _mm256_add_epi32(
                _mm256_set1_epi32(start),
                _mm256_mullo_epi32(_mm256_set1_epi32(down), lane),
            )
        };
        let mut e0 = per_lane(scan.edge[0], scan.edge_down[0]);
        let mut e1 = per_lane(scan.edge[1], scan.edge_down[1]);
        let mut e2 = per_lane(scan.edge[2], scan.edge_down[2]);
        let s0 = _mm256_set1_epi32(scan.edge_step[0]);
        let s1 = _mm256_set1_epi32(scan.edge_step[1]);
        let s2 = _mm256_set1_epi32(scan.edge_step[2]);
        let dy = _mm256_cvtepi32_ps(per_lane(scan.dy, scan.dy_down));
        let mut z = _mm256_add_ps(
            _mm256_set1_ps(scan.depth),
            _mm256_mul_ps(_mm256_set1_ps(scan.depth_down), dy),
        );
        let dz = _mm256_set1_ps(scan.depth_step);
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let lanes = _mm256_cmpeq_epi32(
            _mm256_and_si256(_mm256_set1_epi32(scan.lanes as i32), bits),
            bits,
        );
        let id = _mm256_set1_epi32(scan.id as i32);
        let minus_one = _mm256_set1_epi32(-1);
        let dp = depth.as_mut_ptr();
        let ip = ids.as_mut_ptr() as *mut __m256i;
        for c in 0..columns {
            let base = c * stride;
            let any = _mm256_or_si256(_mm256_or_si256(e0, e1), e2);
            let inside = _mm256_and_si256(_mm256_cmpgt_epi32(any, minus_one), lanes);
            if _mm256_movemask_ps(_mm256_castsi256_ps(inside)) != 0 {
                let d = _mm256_loadu_ps(dp.add(base));
                // `_CMP_LT_OQ` is Rust's `<`: false when either side is NaN.
                let nearer = _mm256_cmp_ps::<_CMP_LT_OQ>(z, d);
                let write = _mm256_and_ps(nearer, _mm256_castsi256_ps(inside));
                _mm256_storeu_ps(dp.add(base), _mm256_blendv_ps(d, z, write));
                let old = _mm256_loadu_si256(ip.byte_add(base * 4));
                let new = _mm256_castps_si256(_mm256_blendv_ps(
                    _mm256_castsi256_ps(old),
                    _mm256_castsi256_ps(id),
                    write,
                ));
                _mm256_storeu_si256(ip.byte_add(base * 4), new);
            }
            e0 = _mm256_add_epi32(e0, s0);
            e1 = _mm256_add_epi32(e1, s1);
            e2 = _mm256_add_epi32(e2, s2);
            z = _mm256_add_ps(z, dz);
        }
    }
}

/// See [`super::occupancy`].
///
/// # Safety
/// The CPU must support AVX2, and `ids` must hold `64 · out.len()` elements.
#[target_feature(enable = "avx2")]
pub unsafe fn occupancy_avx2(ids: &[u32], empty: u32, out: &mut [u64]) {
    // SAFETY (whole body): 8 loads of 8 lanes per word of `out`, inside
    // `ids` by the caller's contract.
    unsafe {
        let empty = _mm256_set1_epi32(empty as i32);
        let p = ids.as_ptr() as *const __m256i;
        for (j, word) in out.iter_mut().enumerate() {
            let mut bits = 0u64;
            for k in 0..8 {
                let v = _mm256_loadu_si256(p.add(8 * j + k));
                let is_empty = _mm256_cmpeq_epi32(v, empty);
                let m = _mm256_movemask_ps(_mm256_castsi256_ps(is_empty)) as u64;
                bits |= (!m & 0xff) << (8 * k);
            }
            *word |= bits;
        }
    }
}

/// See [`super::shade::shade`].
///
/// # Safety
/// The CPU must support AVX2.
#[target_feature(enable = "avx2")]
pub unsafe fn shade_avx2(
    model: &super::shade::Model,
    points: &super::shade::Points,
    visible: &[u8],
) -> [[f32; 8]; 3] {
    // SAFETY (whole body): loads and stores of whole `[f32; 8]` arrays.
    unsafe {
        let load = |a: &[f32; 8]| _mm256_loadu_ps(a.as_ptr());
        let p = points.p.each_ref().map(load);
        let n = points.n.each_ref().map(load);
        let v = points.v.each_ref().map(load);
        let zero = _mm256_setzero_ps();
        let one = _mm256_set1_ps(1.0);
        let infinity = _mm256_set1_ps(f32::INFINITY);
        // (a·b) as glam's `dot`: (a0·b0 + a1·b1) + a2·b2.
        let dot = |a: [__m256; 3], b: [__m256; 3]| {
            _mm256_add_ps(
                _mm256_add_ps(_mm256_mul_ps(a[0], b[0]), _mm256_mul_ps(a[1], b[1])),
                _mm256_mul_ps(a[2], b[2]),
            )
        };
        // 0 < x < ∞ (false for NaN), as `x > 0.0 && x.is_finite()`.
        let positive_finite = |x: __m256| {
            _mm256_and_ps(
                _mm256_cmp_ps::<_CMP_GT_OQ>(x, zero),
                _mm256_cmp_ps::<_CMP_LT_OQ>(x, infinity),
            )
        };
        let bits = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        let mut diffuse = [zero; 3];
        let mut specular = [zero; 3];
        if model.diffuse || model.specular {
            for (j, light) in model.lights.iter().enumerate() {
                let offset =
                    [0, 1, 2].map(|k| _mm256_sub_ps(_mm256_set1_ps(light.position[k]), p[k]));
                let distance = _mm256_sqrt_ps(dot(offset, offset));
                let reached = positive_finite(distance);
                let f = match light.safe {
                    Some([c1, c2, c3]) => {
                        let q = _mm256_add_ps(
                            _mm256_add_ps(
                                _mm256_set1_ps(c1),
                                _mm256_mul_ps(_mm256_set1_ps(c2), distance),
                            ),
                            _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(c3), distance), distance),
                        );
                        let near = _mm256_cmp_ps::<_CMP_LE_OQ>(q, one);
                        _mm256_blendv_ps(_mm256_div_ps(one, q), one, near)
                    }
                    None => one,
                };
                let l = offset.map(|o| _mm256_div_ps(o, distance));
                let radiance = light.intensity.map(|c| _mm256_mul_ps(_mm256_set1_ps(c), f));
                let n_dot_l = dot(n, l);
                // Where the light is reached and in front: the scalar model's
                // `continue`s elsewhere; masked lanes add +0, which leaves a
                // sum that started at +0 unchanged.
                let mut lit = _mm256_and_ps(reached, _mm256_cmp_ps::<_CMP_GT_OQ>(n_dot_l, zero));
                if let Some(&m) = visible.get(j) {
                    let m = _mm256_and_si256(_mm256_set1_epi32(m as i32), bits);
                    lit = _mm256_and_ps(lit, _mm256_castsi256_ps(_mm256_cmpeq_epi32(m, bits)));
                }
                let lanes = _mm256_movemask_ps(lit);
                if lanes == 0 {
                    continue;
                }
                if model.diffuse {
                    for c in 0..3 {
                        let d = _mm256_mul_ps(
                            _mm256_mul_ps(radiance[c], _mm256_set1_ps(model.kd[c])),
                            n_dot_l,
                        );
                        diffuse[c] = _mm256_add_ps(diffuse[c], _mm256_and_ps(d, lit));
                    }
                }
                if model.specular {
                    let cosine = if model.blinn {
                        let s = [0, 1, 2].map(|k| _mm256_add_ps(l[k], v[k]));
                        let rcp = _mm256_div_ps(one, _mm256_sqrt_ps(dot(s, s)));
                        let h = s.map(|x| _mm256_mul_ps(x, rcp));
                        _mm256_and_ps(dot(n, h), positive_finite(rcp))
                    } else {
                        let twice = _mm256_mul_ps(_mm256_set1_ps(2.0), n_dot_l);
                        let r = [0, 1, 2].map(|k| _mm256_sub_ps(_mm256_mul_ps(twice, n[k]), l[k]));
                        dot(r, v)
                    };
                    let mut cosines = [0f32; 8];
                    _mm256_storeu_ps(cosines.as_mut_ptr(), cosine);
                    let mut factors = [0f32; 8];
                    for (i, (factor, cosine)) in factors.iter_mut().zip(cosines).enumerate() {
                        if lanes & (1 << i) != 0 {
                            *factor = cosine.max(0.0).powf(model.shininess);
                        }
                    }
                    let factor = _mm256_loadu_ps(factors.as_ptr());
                    for c in 0..3 {
                        let s = _mm256_mul_ps(
                            _mm256_mul_ps(radiance[c], _mm256_set1_ps(model.ks[c])),
                            factor,
                        );
                        specular[c] = _mm256_add_ps(specular[c], _mm256_and_ps(s, lit));
                    }
                }
            }
        }
        let mut out = [[0f32; 8]; 3];
        for c in 0..3 {
            let total = _mm256_add_ps(
                _mm256_add_ps(
                    _mm256_add_ps(_mm256_set1_ps(model.ambient[c]), diffuse[c]),
                    specular[c],
                ),
                _mm256_set1_ps(model.emission[c]),
            );
            _mm256_storeu_ps(out[c].as_mut_ptr(), total);
        }
        out
    }
}
