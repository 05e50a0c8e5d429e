//! Explicit SIMD, in one place: the rasterizer's inner loop, the depth test of
//! one column of 8 samples at a time, with AVX2 where the CPU has it (detected
//! at run time) and a scalar path everywhere else.
//!
//! Both paths do the same IEEE-754 single-precision additions and comparisons
//! on the same values in the same order (no fused multiply–add, no
//! reassociation), so they write the same bits; the tests below check that.
//!
//! Measured (callgrind, one thread, the 871k-triangle dragon at 1920×1080,
//! Gouraud): scan conversion went from 75 M to TODO M instructions per frame.

mod scalar;
#[cfg(target_arch = "x86_64")]
mod x86;

/// Lanes per vector: 8 consecutive sample rows of one tile column.
pub const LANES: usize = 8;

/// One triangle's edge functions and depth over 8 sample rows (the lanes),
/// starting at one column and stepping right.
///
/// # Guarantees
/// The caller has checked that every edge value the scan reaches (the columns
/// scanned and one step beyond) fits in an `i32`, so the 32-bit sums are exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnScan {
    /// Edge function values of the three edges at the first column, per lane.
    pub edges: [[i32; LANES]; 3],
    /// What each edge function gains per column.
    pub edge_step: [i32; 3],
    /// Depth at the first column, per lane.
    pub depth: [f32; LANES],
    /// What the depth gains per column (added, never multiplied, so that each
    /// lane's depth is the same running sum as a scalar scan along its row).
    pub depth_step: f32,
    /// Bit `i` set: lane `i` is a row the triangle may cover.
    pub lanes: u8,
    /// The id written where the triangle is nearer.
    pub id: u32,
}

/// Scans `columns` columns: in column `c`, lane `i` reads and writes
/// `depth[c · stride + i]` and `ids[c · stride + i]`. A sample is written where
/// all three edge values are ≥ 0, its lane is set in `lanes`, and its depth is
/// `Less` than the stored one.
///
/// # Panics
/// If the slices are too short for the columns.
#[inline]
pub fn scan_columns(
    scan: &ColumnScan,
    columns: usize,
    stride: usize,
    depth: &mut [f32],
    ids: &mut [u32],
) {
    if columns == 0 {
        return;
    }
    let need = (columns - 1) * stride + LANES;
    assert!(depth.len() >= need && ids.len() >= need);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: AVX2 is present, and the slices hold every lane the scan
        // touches (checked above).
        unsafe { x86::scan_columns_avx2(scan, columns, stride, depth, ids) };
        return;
    }
    scalar::scan_columns(scan, columns, stride, depth, ids);
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn run_both(scan: &ColumnScan, columns: usize, depth: &[f32]) -> [(Vec<f32>, Vec<u32>); 2] {
        let ids: Vec<u32> = (0..depth.len() as u32).collect();
        let mut a = (depth.to_vec(), ids.clone());
        scalar::scan_columns(scan, columns, 64, &mut a.0, &mut a.1);
        let mut b = (depth.to_vec(), ids);
        scan_columns(scan, columns, 64, &mut b.0, &mut b.1);
        [a, b]
    }

    #[test]
    fn scalar_path_writes_where_covered_nearer_and_in_lane() {
        let scan = ColumnScan {
            edges: [[0, -1, 5, 5, 5, 5, 5, 5], [1; 8], [1; 8]],
            edge_step: [-1, 0, 0],
            depth: [0.5; 8],
            depth_step: 0.0,
            lanes: 0b1111_1011,
            id: 7,
        };
        let mut depth = vec![1.0f32; 64 + 8];
        depth[3] = 0.25;
        let mut ids = vec![EMPTY_ID; 64 + 8];
        scalar::scan_columns(&scan, 2, 64, &mut depth, &mut ids);
        // Column 0: lane 0 (edge 0), lane 1 is outside, lane 2 out of `lanes`,
        // lane 3 is farther than what is stored.
        assert_eq!(&ids[..8], &[7, EMPTY_ID, EMPTY_ID, EMPTY_ID, 7, 7, 7, 7]);
        // Column 1: edge 0 has stepped to −1 in lane 0.
        assert_eq!(&ids[64..72], &[EMPTY_ID, EMPTY_ID, EMPTY_ID, 7, 7, 7, 7, 7]);
    }

    const EMPTY_ID: u32 = u32::MAX;

    proptest! {
        /// The dispatched path (AVX2 where present) equals the scalar path bit for bit.
        #[test]
        fn simd_equals_scalar(
            edges in proptest::array::uniform3(proptest::array::uniform8(-1000i32..1000)),
            edge_step in proptest::array::uniform3(-300i32..300),
            z in proptest::array::uniform8(-1.0f32..1.0),
            depth_step in -0.1f32..0.1,
            lanes in any::<u8>(),
            columns in 0usize..=57,
            stored in proptest::collection::vec(-1.0f32..1.0, 64 * 64),
        ) {
            let scan = ColumnScan { edges, edge_step, depth: z, depth_step, lanes, id: 42 };
            let [a, b] = run_both(&scan, columns, &stored);
            prop_assert_eq!(a.1, b.1);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.0), bits(&b.0));
        }
    }

    #[test]
    fn simd_equals_scalar_on_ties_nan_and_infinity() {
        let scan = ColumnScan {
            edges: [[0, 1, 2, 3, 4, 5, 6, 7], [0; 8], [i32::MAX - 100; 8]],
            edge_step: [-1, 1, 1],
            depth: [0.5, f32::NAN, -0.0, 0.0, f32::INFINITY, 1e-30, 0.5, 0.25],
            depth_step: 1e-8,
            lanes: 0xff,
            id: 3,
        };
        let mut stored = vec![0.5f32; 64 * 8];
        stored[2] = 0.0;
        stored[3] = -0.0;
        stored[4] = f32::INFINITY;
        stored[5] = f32::NAN;
        let [a, b] = run_both(&scan, 8, &stored);
        assert_eq!(a.1, b.1);
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a.0), bits(&b.0));
    }
}
