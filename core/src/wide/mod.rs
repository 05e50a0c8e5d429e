//! Explicit SIMD, in one place — the only module of the core with `unsafe`
//! — with AVX2/AVX where the CPU has it (detected at run time), SSE (the
//! x86_64 baseline), and a scalar twin of every kernel. The rasterizer's:
//! the depth test of one column of 8 samples at a time ([`scan_columns`]);
//! which rows of a tile column are covered ([`occupancy`], for the resolve);
//! and the illumination model for 8 points at once ([`shade()`], for Phong's
//! samples and Gouraud's vertices). The ray tracer's: four boxes against one
//! ray and the traversal stack ([`boxes4`]), four triangles against one ray
//! ([`tri4`]), and a packet of eight rays ([`packet`]: the interval test of a
//! node, the rays' own box and triangle tests at a leaf, and
//! [`packet::closest_hits`], the one call into the AVX-compiled packet walk).
//!
//! A kernel compiled for AVX or AVX2 is a safe `#[target_feature]`
//! function: code compiled with the same feature calls it without
//! `unsafe`, and every call from ordinary code is here, after the check
//! ([`avx2`], [`avx`]) that the CPU has the feature.
//!
//! Both paths do the same IEEE-754 single-precision additions and comparisons
//! on the same values in the same order (no fused multiply–add, no
//! reassociation), so they write the same bits; the tests below check that.
//!
//! Measured (callgrind, one thread, the 871k-triangle dragon at 1920×1080,
//! Gouraud): most of its triangles cover at most 2 × 2 pixels, and sending
//! those through this scan too cost 48 M instructions a frame more than the
//! scalar loop (791 M against 743 M), so `raster::fill` keeps them scalar; the
//! scan is for the larger triangles, where one vector step tests 8 samples.

pub(crate) mod boxes4;
pub(crate) mod packet;
mod scalar;
pub mod shade;
pub(crate) mod tri4;

/// Whether `ILLUME_SIMD=scalar` asked for the scalar paths: read once, then
/// cached (0 not yet read, 1 SIMD allowed, 2 scalar only).
static FORCED: std::sync::atomic::AtomicU8 = std::sync::atomic::AtomicU8::new(0);

/// Whether the SIMD paths may run: not when the environment variable
/// `ILLUME_SIMD` is `scalar`, which makes every kernel here and in the ray
/// tracer (boxes, triangles, packets) take its scalar twin — the same bits,
/// more slowly, as on a CPU without the instructions. Any other value, or
/// none, lets the CPU decide.
#[inline]
pub fn simd_allowed() -> bool {
    use std::sync::atomic::Ordering;
    match FORCED.load(Ordering::Relaxed) {
        1 => true,
        2 => false,
        _ => {
            let scalar = std::env::var_os("ILLUME_SIMD").is_some_and(|v| v == "scalar");
            FORCED.store(if scalar { 2 } else { 1 }, Ordering::Relaxed);
            !scalar
        }
    }
}

/// Whether the AVX2 kernels run: the CPU has AVX2 and [`simd_allowed`].
#[inline]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        simd_allowed() && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the AVX kernels (the tracer's packets) run.
#[inline]
pub fn avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        simd_allowed() && std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the SSE kernels (the tracer's boxes and triangles, four at a
/// time) run: SSE is part of x86-64, so only [`simd_allowed`] decides.
#[inline]
pub fn sse() -> bool {
    cfg!(target_arch = "x86_64") && simd_allowed()
}

/// Asks the CPU to bring the cache lines of `value` (up to three, 192
/// bytes from its start) into the caches, without waiting for them: for a
/// hierarchy node or leaf a walk will visit soon.
#[inline(always)]
pub(crate) fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let p = (value as *const T).cast::<i8>();
        // SAFETY: a prefetch is a hint that never faults; each line starts
        // inside `value`, a valid reference.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            if std::mem::size_of::<T>() > 64 {
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
            }
            if std::mem::size_of::<T>() > 128 {
                _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(128));
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}

pub use shade::{Model, PointLight, Points, shade};
#[cfg(target_arch = "x86_64")]
mod x86;

/// Lanes per vector: 8 consecutive sample rows of one tile column.
pub const LANES: usize = 8;

/// One triangle's edge functions and depth over 8 sample rows (the lanes),
/// starting at one column and stepping right.
///
/// In lane `i` at the first column, edge `k` is `edge[k] + i · edge_down[k]`
/// and the depth is `depth + depth_down · (dy + i · dy_down) as f32` (one
/// product, one sum, as the scalar scan computes it).
///
/// # Guarantees
/// The caller has checked that every edge value the scan reaches (the columns
/// scanned and one step beyond) fits in an `i32`, so the 32-bit sums are exact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnScan {
    /// Edge function values of the three edges in lane 0 at the first column.
    pub edge: [i32; 3],
    /// What each edge function gains per lane (row).
    pub edge_down: [i32; 3],
    /// What each edge function gains per column.
    pub edge_step: [i32; 3],
    /// The depth where `dy` is 0, at the first column.
    pub depth: f32,
    /// What the depth gains per unit of `dy`.
    pub depth_down: f32,
    /// Lane 0's vertical offset from the depth's origin, in fixed point.
    pub dy: i32,
    /// What `dy` gains per lane.
    pub dy_down: i32,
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
    if avx2() {
        // SAFETY: AVX2 is present, and the slices hold every lane the scan
        // touches (checked above).
        unsafe { x86::scan_columns_avx2(scan, columns, stride, depth, ids) };
        return;
    }
    scalar::scan_columns(scan, columns, stride, depth, ids);
}

/// ORs into `out[j]` bit `i` for each `ids[64 · j + i]` that is not `empty`:
/// which of a tile column's 64 rows a triangle covers, for the resolve.
///
/// # Panics
/// If `ids` does not hold exactly 64 entries per word of `out`.
#[inline]
pub fn occupancy(ids: &[u32], empty: u32, out: &mut [u64]) {
    assert_eq!(ids.len(), out.len() * 64);
    #[cfg(target_arch = "x86_64")]
    if avx2() {
        // SAFETY: AVX2 is present; the lengths were checked above.
        unsafe { x86::occupancy_avx2(ids, empty, out) };
        return;
    }
    scalar::occupancy(ids, empty, out);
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
            edge: [0, 1, 1],
            edge_down: [-1, 0, 0],
            edge_step: [-1, 0, 0],
            depth: 0.5,
            depth_down: 0.0,
            dy: 0,
            dy_down: 256,
            depth_step: 0.0,
            lanes: 0b1111_1011,
            id: 7,
        };
        let mut depth = vec![1.0f32; 64 + 8];
        depth[3] = 0.25;
        let mut ids = vec![EMPTY_ID; 64 + 8];
        scalar::scan_columns(&scan, 2, 64, &mut depth, &mut ids);
        // Column 0: lane 0 on edge 0 (in), lanes 1 to 7 outside it.
        assert_eq!(
            &ids[..8],
            &[
                7, EMPTY_ID, EMPTY_ID, EMPTY_ID, EMPTY_ID, EMPTY_ID, EMPTY_ID, EMPTY_ID
            ]
        );
        // Column 1: edge 0 has stepped to −1 in lane 0.
        assert_eq!(&ids[64..72], &[EMPTY_ID; 8]);
        let scan = ColumnScan {
            edge: [5, 1, 1],
            edge_down: [0; 3],
            ..scan
        };
        let mut depth = vec![1.0f32; 8];
        depth[3] = 0.25;
        let mut ids = vec![EMPTY_ID; 8];
        scalar::scan_columns(&scan, 1, 64, &mut depth, &mut ids);
        // Lane 2 is not in `lanes`; lane 3 is farther than what is stored.
        assert_eq!(&ids[..], &[7, 7, EMPTY_ID, EMPTY_ID, 7, 7, 7, 7]);
    }

    const EMPTY_ID: u32 = u32::MAX;

    proptest! {
        /// The dispatched occupancy (AVX2 where present) equals the scalar one.
        #[test]
        fn occupancy_simd_equals_scalar(
            ids in proptest::collection::vec(prop_oneof![Just(EMPTY_ID), any::<u32>(), Just(0)], 64 * 5),
            before in proptest::collection::vec(any::<u64>(), 5),
        ) {
            let mut a = before.clone();
            let mut b = before.clone();
            scalar::occupancy(&ids, EMPTY_ID, &mut a);
            occupancy(&ids, EMPTY_ID, &mut b);
            prop_assert_eq!(&a, &b);
            for (j, word) in a.iter().enumerate() {
                for i in 0..64 {
                    let expected = before[j] >> i & 1 == 1 || ids[64 * j + i] != EMPTY_ID;
                    prop_assert_eq!(word >> i & 1 == 1, expected);
                }
            }
        }
    }

    proptest! {
        /// The dispatched path (AVX2 where present) equals the scalar path bit for bit.
        #[test]
        fn simd_equals_scalar(
            edge in proptest::array::uniform3(-1000i32..1000),
            edge_down in proptest::array::uniform3(-300i32..300),
            edge_step in proptest::array::uniform3(-300i32..300),
            depth in -1.0f32..1.0,
            depth_down in -0.01f32..0.01,
            dy in -5000i32..5000,
            depth_step in -0.1f32..0.1,
            lanes in any::<u8>(),
            columns in 0usize..=57,
            stored in proptest::collection::vec(-1.0f32..1.0, 64 * 64),
        ) {
            let scan = ColumnScan {
                edge, edge_down, edge_step, depth, depth_down, dy, dy_down: 256,
                depth_step, lanes, id: 42,
            };
            let [a, b] = run_both(&scan, columns, &stored);
            prop_assert_eq!(a.1, b.1);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.0), bits(&b.0));
        }
    }

    #[test]
    fn simd_equals_scalar_on_ties_nan_and_infinity() {
        let mut scan = ColumnScan {
            edge: [0, 0, i32::MAX - 100],
            edge_down: [1, 0, 0],
            edge_step: [-1, 1, 1],
            depth: 0.5,
            depth_down: 1e-3,
            dy: -2,
            dy_down: 1,
            depth_step: 1e-8,
            lanes: 0xff,
            id: 3,
        };
        let mut stored = vec![0.5f32; 64 * 8];
        stored[2] = 0.0;
        stored[3] = -0.0;
        stored[4] = f32::INFINITY;
        stored[5] = f32::NAN;
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (depth, depth_down) in [(0.5, 1e-3), (f32::NAN, 0.0), (-0.0, 0.0), (0.0, -0.0)]
            .into_iter()
            .chain([(f32::INFINITY, 1.0), (1.0, f32::INFINITY), (1e-30, 1e-38)])
        {
            scan.depth = depth;
            scan.depth_down = depth_down;
            let [a, b] = run_both(&scan, 8, &stored);
            assert_eq!(a.1, b.1);
            assert_eq!(bits(&a.0), bits(&b.0));
        }
    }
}
