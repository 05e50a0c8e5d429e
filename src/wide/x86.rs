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
