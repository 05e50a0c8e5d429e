//! Scan conversion of set-up triangles into one tile's depth and id buffers.
//!
//! Edge functions are exact integers in fixed point, with the top-left fill
//! rule, so two triangles sharing an edge cover every sample on it exactly
//! once. The depth test is `Less` and triangles arrive in submission order,
//! so the result does not depend on the thread count.
//!
//! The buffers are sample-major and column-major (sample `s` of the pixel at
//! `(column, row)` at `(s · TILE + column) · TILE + row`), so that 8 rows of
//! one column are adjacent: triangles whose bounds span less than 64 pixels
//! (nearly all of a large mesh) are scanned 8 rows at a time with 32-bit edge
//! values by [`crate::wide`]; larger ones keep the 64-bit scalar loop. Both
//! compute each sample's depth as the same running f32 sum along its row,
//! from the triangle's first column in the tile, so the depth test, and so
//! the image, is the same either way.

use super::setup::{ONE, RasterTri, SamplePattern, TILE};
use crate::wide::{ColumnScan, LANES, scan_columns};

/// A triangle over at most this many pixels (2 × 2) tests its samples'
/// coverage before it sets up depth, in the scalar loop: fewer instructions
/// than even one vector scan for most of a large mesh's triangles at 1080p.
const TINY_PIXELS: usize = 4;
/// … as long as its pixels hold at most this many samples (one mask word).
const TINY_SAMPLES: usize = 64;
/// The widest bounds (in raster units of 1/256 pixel: 64 pixels) whose edge
/// values the 32-bit SIMD scan can hold: |E| < 2·2¹⁴·(2¹⁴ + 10·2⁸) < 2³¹.
const SMALL_EXTENT: i32 = 1 << 14;

/// No triangle covers the sample.
pub const EMPTY: u32 = u32::MAX;

/// One tile's visibility buffer: per sample, the nearest depth and triangle id.
pub struct TileBuffer {
    /// The tile's left pixel column.
    pub x0: u32,
    /// The tile's top pixel row.
    pub y0: u32,
    samples: usize,
    /// Depth per sample, `(sample · TILE + column) · TILE + row`.
    pub depth: Vec<f32>,
    /// Triangle id per sample, or [`EMPTY`].
    pub id: Vec<u32>,
}

impl TileBuffer {
    /// A buffer for tiles of `samples` samples per pixel; [`clear`](Self::clear)
    /// it for a tile before filling.
    pub fn new(samples: usize) -> Self {
        let n = (TILE * TILE) as usize * samples;
        TileBuffer {
            x0: 0,
            y0: 0,
            samples,
            depth: vec![f32::INFINITY; n],
            id: vec![EMPTY; n],
        }
    }

    /// Empties the buffer for the tile whose top-left pixel is `(x0, y0)`.
    pub fn clear(&mut self, x0: u32, y0: u32) {
        self.x0 = x0;
        self.y0 = y0;
        self.depth.fill(f32::INFINITY);
        self.id.fill(EMPTY);
    }

    /// The id of the triangle covering sample `s` of the pixel at `(col, row)`
    /// of the tile, or [`EMPTY`].
    #[inline]
    pub fn id_at(&self, col: u32, row: u32, s: usize) -> u32 {
        self.id[index(col, row, s)]
    }

    /// Per column of the tile, bit `row` set where some sample of the pixel
    /// at `(column, row)` is covered.
    pub fn occupied_columns(&self) -> [u64; TILE as usize] {
        let mut columns = [0u64; TILE as usize];
        let n = (TILE * TILE) as usize;
        for s in 0..self.samples {
            crate::wide::occupancy(&self.id[s * n..(s + 1) * n], EMPTY, &mut columns);
        }
        columns
    }

    /// Rasterizes one triangle into the tile.
    #[inline]
    pub fn fill(&mut self, t: &RasterTri, pattern: &SamplePattern) {
        self.fill_with(t, pattern, true);
    }

    /// [`fill`](Self::fill), with the short paths (the 32-bit SIMD scan, and
    /// the coverage-first path of the tiniest triangles) allowed or not:
    /// without, every triangle takes the 64-bit scalar loop (tests compare
    /// the two).
    #[inline]
    fn fill_with(&mut self, t: &RasterTri, pattern: &SamplePattern, wide: bool) {
        let x_lo = (t.pixels[0] as u32).max(self.x0);
        let y_lo = (t.pixels[1] as u32).max(self.y0);
        let x_hi = (t.pixels[2] as u32).min(self.x0 + TILE - 1);
        let y_hi = (t.pixels[3] as u32).min(self.y0 + TILE - 1);
        if x_lo > x_hi || y_lo > y_hi {
            return;
        }
        let xs = t.x.map(|v| v as i64);
        let ys = t.y.map(|v| v as i64);
        // Edge k runs from vertex k+1 to vertex k+2 and is zero on that edge,
        // positive inside: E_k(p) = a_k·p.x + b_k·p.y + c_k.
        let mut a = [0i64; 3];
        let mut b = [0i64; 3];
        let mut c = [0i64; 3];
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let (dx, dy) = (xs[j] - xs[i], ys[j] - ys[i]);
            a[k] = -dy;
            b[k] = dx;
            c[k] = dy * xs[i] - dx * ys[i];
            // Top-left rule (raster y down, clockwise on screen): a top edge runs
            // right along a row, a left edge runs up. Samples exactly on any other
            // edge belong to the neighbour.
            let top_left = (dy == 0) & (dx > 0) | (dy < 0);
            c[k] -= !top_left as i64;
        }
        // The 32-bit scan: every edge value it reaches lies within the bounds
        // widened by a pixel and an 8-row group, |E| < 2·2¹⁴·(2¹⁴ + 10·2⁸) < 2³¹.
        let extent = |v: [i32; 3]| v[0].max(v[1]).max(v[2]) - v[0].min(v[1]).min(v[2]);
        let columns = (x_hi - x_lo + 1) as usize;
        let pixels = columns * (y_hi - y_lo + 1) as usize;
        // A triangle over at most 2 × 2 pixels (most of a large mesh's at
        // 1080p) costs fewer instructions in the scalar loop than in setting up
        // even one vector scan; and many of them cover no sample at all, which
        // `tiny_coverage` finds before the depth plane is set up.
        let tiny = pixels <= TINY_PIXELS;
        if wide && tiny && pixels * pattern.offsets.len() <= TINY_SAMPLES {
            let covered = tiny_coverage(&a, &b, &c, x_lo, y_lo, x_hi, y_hi, pattern);
            if covered != 0 {
                self.fill_covered(t, &xs, &ys, covered, [x_lo, y_lo, x_hi, y_hi], pattern);
            }
            return;
        }
        let (dzdx, dzdy) = depth_plane(t, &xs, &ys);
        let small = wide && !tiny && extent(t.x) < SMALL_EXTENT && extent(t.y) < SMALL_EXTENT;
        for (s, &(ox, oy)) in pattern.offsets.iter().enumerate() {
            let sx0 = x_lo as i64 * ONE + ox;
            let zx = t.z[0] + dzdx * (sx0 - xs[0]) as f32;
            if small {
                let first = (y_lo - self.y0) as usize / LANES * LANES;
                for group in (first..=(y_hi - self.y0) as usize).step_by(LANES) {
                    let row0 = self.y0 + group as u32;
                    let sy0 = row0 as i64 * ONE + oy;
                    let (lo, hi) = (y_lo.saturating_sub(row0), (y_hi - row0).min(7));
                    let scan = ColumnScan {
                        edge: [0, 1, 2].map(|k| (a[k] * sx0 + b[k] * sy0 + c[k]) as i32),
                        edge_down: [0, 1, 2].map(|k| (b[k] * ONE) as i32),
                        edge_step: [0, 1, 2].map(|k| (a[k] * ONE) as i32),
                        depth: zx,
                        depth_down: dzdy,
                        dy: (sy0 - ys[0]) as i32,
                        dy_down: ONE as i32,
                        depth_step: dzdx * ONE as f32,
                        lanes: ((0xffu32 << lo) & (0xffu32 >> (7 - hi))) as u8,
                        id: t.id,
                    };
                    let start = index(x_lo - self.x0, group as u32, s);
                    scan_columns(
                        &scan,
                        columns,
                        TILE as usize,
                        &mut self.depth[start..],
                        &mut self.id[start..],
                    );
                }
                continue;
            }
            let dz = dzdx * ONE as f32;
            for py in y_lo..=y_hi {
                let sy = py as i64 * ONE + oy;
                let mut e = [0i64; 3];
                for k in 0..3 {
                    e[k] = a[k] * sx0 + b[k] * sy + c[k];
                }
                let mut z = zx + dzdy * (sy - ys[0]) as f32;
                for px in x_lo..=x_hi {
                    if (e[0] | e[1] | e[2]) >= 0 {
                        let i = index(px - self.x0, py - self.y0, s);
                        if z < self.depth[i] {
                            self.depth[i] = z;
                            self.id[i] = t.id;
                        }
                    }
                    e[0] += a[0] * ONE;
                    e[1] += a[1] * ONE;
                    e[2] += a[2] * ONE;
                    z += dz;
                }
            }
        }
    }
}

impl TileBuffer {
    /// The depth test and write of the samples `covered` marks (in the order
    /// of [`tiny_coverage`]) in the pixel bounds `[x_lo, y_lo, x_hi, y_hi]`,
    /// each with the depth the scalar loop of [`fill_with`](Self::fill_with)
    /// computes there: the same products, and the same running sum along the
    /// row from `x_lo`.
    #[inline]
    fn fill_covered(
        &mut self,
        t: &RasterTri,
        xs: &[i64; 3],
        ys: &[i64; 3],
        covered: u64,
        [x_lo, y_lo, x_hi, y_hi]: [u32; 4],
        pattern: &SamplePattern,
    ) {
        let (dzdx, dzdy) = depth_plane(t, xs, ys);
        let dz = dzdx * ONE as f32;
        let mut bit = 0;
        for (s, &(ox, oy)) in pattern.offsets.iter().enumerate() {
            let sx0 = x_lo as i64 * ONE + ox;
            let zx = t.z[0] + dzdx * (sx0 - xs[0]) as f32;
            for py in y_lo..=y_hi {
                let sy = py as i64 * ONE + oy;
                let mut z = zx + dzdy * (sy - ys[0]) as f32;
                for px in x_lo..=x_hi {
                    if covered >> bit & 1 != 0 {
                        let i = index(px - self.x0, py - self.y0, s);
                        if z < self.depth[i] {
                            self.depth[i] = z;
                            self.id[i] = t.id;
                        }
                    }
                    bit += 1;
                    z += dz;
                }
            }
        }
    }
}

/// The depth plane of `t` relative to vertex 0, per fixed-point unit:
/// `(dz/dx, dz/dy)`.
#[inline]
fn depth_plane(t: &RasterTri, xs: &[i64; 3], ys: &[i64; 3]) -> (f32, f32) {
    let area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0]);
    debug_assert!(area > 0);
    let inv_area = 1.0 / area as f64;
    let dz1 = (t.z[1] - t.z[0]) as f64;
    let dz2 = (t.z[2] - t.z[0]) as f64;
    let ex = ((xs[1] - xs[0]) as f64, (ys[1] - ys[0]) as f64);
    let ey = ((xs[2] - xs[0]) as f64, (ys[2] - ys[0]) as f64);
    let dzdx = ((dz1 * ey.1 - dz2 * ex.1) * inv_area) as f32;
    let dzdy = ((dz2 * ex.0 - dz1 * ey.0) * inv_area) as f32;
    (dzdx, dzdy)
}

/// Which samples of the at most 64 in the pixel bounds `x_lo..=x_hi`,
/// `y_lo..=y_hi` the edges `a·x + b·y + c ≥ 0` cover, one bit each (zero:
/// none, and the triangle leaves the tile untouched).
#[allow(clippy::too_many_arguments)]
#[inline]
fn tiny_coverage(
    a: &[i64; 3],
    b: &[i64; 3],
    c: &[i64; 3],
    x_lo: u32,
    y_lo: u32,
    x_hi: u32,
    y_hi: u32,
    pattern: &SamplePattern,
) -> u64 {
    let mut covered = 0u64;
    let mut bit = 0;
    for &(ox, oy) in &pattern.offsets {
        for py in y_lo..=y_hi {
            let sy = py as i64 * ONE + oy;
            for px in x_lo..=x_hi {
                let sx = px as i64 * ONE + ox;
                let e = [0, 1, 2].map(|k| a[k] * sx + b[k] * sy + c[k]);
                covered |= (((e[0] | e[1] | e[2]) >= 0) as u64) << bit;
                bit += 1;
            }
        }
    }
    covered
}

/// Where sample `s` of the tile's pixel at `(col, row)` lives in the buffers.
#[inline]
fn index(col: u32, row: u32, s: usize) -> usize {
    (s * TILE as usize + col as usize) * TILE as usize + row as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::setup::{Bins, ONE, SamplePattern, TILE, Target, project, setup_chunk};
    use glam::Vec4;
    use proptest::prelude::*;

    /// One tile's triangle ids, row-major.
    struct Coverage {
        id: Vec<u32>,
    }

    /// Rasterizes triangles given in NDC (z = 0.5) into one 64×64 tile.
    fn raster(ndc: &[[f32; 2]], tris: &[[u32; 3]], cull: bool) -> (Coverage, Bins) {
        let pattern = SamplePattern::new(1);
        let target = Target {
            width: 64,
            height: 64,
            cull_backfaces: cull,
            pattern: &pattern,
            orthographic: false,
            near: 0.5,
            far: 2.0,
        };
        let clip: Vec<Vec4> = ndc
            .iter()
            .map(|p| Vec4::new(p[0], p[1], 0.5, 1.0))
            .collect();
        let bins = setup_chunk(&clip, &project(&clip, &target), tris, 0, &target);
        let mut tile = TileBuffer::new(1);
        tile.clear(0, 0);
        for t in &bins.tris {
            tile.fill(t, &pattern);
        }
        let id = (0..64 * 64)
            .map(|i| tile.id_at(i % 64, i / 64, 0))
            .collect();
        (Coverage { id }, bins)
    }

    /// Whether the pixel centre `(x + ½, y + ½)` lies inside the convex polygon
    /// `ndc` (any winding), and how far from its nearest edge in pixels.
    fn inside_convex(ndc: &[[f32; 2]], x: usize, y: usize) -> (bool, f64) {
        let p = (x as f64 + 0.5, y as f64 + 0.5);
        let v: Vec<(f64, f64)> = ndc
            .iter()
            .map(|q| ((q[0] as f64 + 1.0) * 32.0, (1.0 - q[1] as f64) * 32.0))
            .collect();
        let mut sign = 0.0;
        let mut nearest = f64::INFINITY;
        let mut inside = true;
        for i in 0..v.len() {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let (ex, ey) = (b.0 - a.0, b.1 - a.1);
            let cross = ex * (p.1 - a.1) - ey * (p.0 - a.0);
            nearest = nearest.min(cross.abs() / ex.hypot(ey));
            if cross != 0.0 {
                if sign == 0.0 {
                    sign = cross.signum();
                } else if cross.signum() != sign {
                    inside = false;
                }
            }
        }
        (inside, nearest)
    }

    /// Every pixel centre clearly inside the convex polygon is covered exactly once,
    /// every one clearly outside not at all (a crack or an overlap fails).
    fn assert_exact_coverage(ndc: &[[f32; 2]], counts: &[u32]) {
        for y in 0..64 {
            for x in 0..64 {
                let (inside, distance) = inside_convex(ndc, x, y);
                // Snapping moves vertices by up to 1/512 px.
                if distance < 0.01 {
                    continue;
                }
                assert_eq!(
                    counts[y * 64 + x],
                    inside as u32,
                    "pixel {x},{y} (inside: {inside}) covered {} times",
                    counts[y * 64 + x]
                );
            }
        }
    }

    #[test]
    fn shared_edge_is_covered_exactly_once() {
        // A quad split along its diagonal; count coverage per pixel with both triangles
        // drawn in separate passes.
        let v = [[-0.8, -0.7], [0.9, -0.8], [0.7, 0.85], [-0.75, 0.6]];
        let (a, _) = raster(&v, &[[0, 1, 2]], true);
        let (b, _) = raster(&v, &[[0, 2, 3]], true);
        let (both, _) = raster(&v, &[[0, 1, 2], [0, 2, 3]], true);
        let counts: Vec<u32> = (0..a.id.len())
            .map(|i| {
                let count = (a.id[i] != EMPTY) as u32 + (b.id[i] != EMPTY) as u32;
                assert!(count <= 1, "pixel {i} covered twice");
                assert_eq!(count == 1, both.id[i] != EMPTY);
                count
            })
            .collect();
        assert_exact_coverage(&v, &counts);
    }

    #[test]
    fn axis_aligned_edges_follow_top_left_rule() {
        // A square from pixel edge 16 to 32 exactly in both axes covers pixels 16..32:
        // centres 16.5 … 31.5; pixel boundaries at 16 and 32 are never centres, so
        // use a square whose edges pass through centres: 16.5 to 32.5.
        let to_ndc = |p: f32| p / 32.0 - 1.0;
        let v = [
            [to_ndc(16.5), -to_ndc(16.5)],
            [to_ndc(16.5), -to_ndc(32.5)],
            [to_ndc(32.5), -to_ndc(32.5)],
            [to_ndc(32.5), -to_ndc(16.5)],
        ];
        let (tile, _) = raster(&v, &[[0, 1, 2], [0, 2, 3]], false);
        let covered: Vec<(u32, u32)> = (0..64 * 64)
            .filter(|&i| tile.id[i] != EMPTY)
            .map(|i| (i as u32 % 64, i as u32 / 64))
            .collect();
        // Left and top edges (x = 16.5, y = 16.5 in raster) are in; right and bottom out.
        assert_eq!(covered.len(), 16 * 16);
        assert!(
            covered
                .iter()
                .all(|&(x, y)| (16..32).contains(&x) && (16..32).contains(&y))
        );
    }

    #[test]
    fn back_faces_are_culled_only_when_asked() {
        let v = [[-0.5, -0.5], [0.5, -0.5], [0.0, 0.5]];
        let (_, front) = raster(&v, &[[0, 1, 2]], true);
        let (_, back) = raster(&v, &[[0, 2, 1]], true);
        let (_, back_kept) = raster(&v, &[[0, 2, 1]], false);
        assert_eq!(front.stats.binned, 1);
        assert_eq!(back.stats.culled, 1);
        assert_eq!(back_kept.stats.binned, 1);
    }

    proptest! {
        /// A fan around a centre point covers every sample inside its hull exactly once.
        #[test]
        fn fans_cover_each_sample_once(cx in -0.3f32..0.3, cy in -0.3f32..0.3, n in 3usize..9, jitter in 0.0f32..0.4) {
            let mut v = vec![[cx, cy]];
            for k in 0..n {
                let ang = k as f32 / n as f32 * std::f32::consts::TAU;
                let r = 0.6 + jitter * ((k * 7 % 5) as f32 / 5.0);
                v.push([cx + r * ang.cos(), cy + r * ang.sin()]);
            }
            let tris: Vec<[u32; 3]> = (0..n as u32).map(|k| [0, 1 + k, 1 + (k + 1) % n as u32]).collect();
            let mut counts = vec![0u32; 64 * 64];
            for t in &tris {
                let (tile, _) = raster(&v, std::slice::from_ref(t), false);
                for (count, id) in counts.iter_mut().zip(&tile.id) {
                    *count += (*id != EMPTY) as u32;
                }
            }
            prop_assert!(counts.iter().all(|&c| c <= 1));
            // The fan's union is star-shaped, not convex: check it triangle by
            // triangle (each convex), summing the exact coverage.
            let mut expected = vec![Some(0u32); 64 * 64];
            for t in &tris {
                let corners: Vec<[f32; 2]> = t.iter().map(|&i| v[i as usize]).collect();
                for (i, e) in expected.iter_mut().enumerate() {
                    let (inside, distance) = inside_convex(&corners, i % 64, i / 64);
                    *e = match *e {
                        Some(_) if distance < 0.01 => None,
                        Some(c) => Some(c + inside as u32),
                        None => None,
                    };
                }
            }
            for (i, e) in expected.iter().enumerate() {
                if let Some(e) = e {
                    prop_assert_eq!(counts[i], *e, "pixel {} covered {} times, expected {}", i, counts[i], e);
                }
            }
            // The pixel at the fan centre is covered.
            let px = ((cx + 1.0) * 32.0) as usize;
            let py = ((1.0 - cy) * 32.0) as usize;
            prop_assert_eq!(counts[py * 64 + px], 1);
        }
    }

    /// A jittered grid of sub-pixel quads, two triangles each, tiling the
    /// square from raster 8 to 56; its triangles in NDC, with random depths.
    fn jittered_grid(cells: u32, seed: u64) -> (Vec<Vec4>, Vec<[u32; 3]>) {
        let mut state = seed | 1;
        let mut random = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let n = cells + 1;
        let mut clip = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let cell = 48.0 / cells as f32;
                let jitter = |k: u32, r: f32| {
                    if k == 0 || k == cells {
                        0.0
                    } else {
                        (r - 0.5) * 0.3 * cell
                    }
                };
                let x = 8.0 + i as f32 * cell + jitter(i, random());
                let y = 8.0 + j as f32 * cell + jitter(j, random());
                let z = 0.3 + 0.4 * random();
                clip.push(Vec4::new(x / 32.0 - 1.0, 1.0 - y / 32.0, z, 1.0));
            }
        }
        let mut tris = Vec::new();
        for j in 0..cells {
            for i in 0..cells {
                let v = j * n + i;
                let quad = [v, v + 1, v + n + 1, v + n];
                if random() < 0.5 {
                    tris.push([quad[0], quad[3], quad[2]]);
                    tris.push([quad[0], quad[2], quad[1]]);
                } else {
                    tris.push([quad[0], quad[3], quad[1]]);
                    tris.push([quad[1], quad[3], quad[2]]);
                }
            }
        }
        (clip, tris)
    }

    fn target(pattern: &SamplePattern) -> Target<'_> {
        Target {
            width: 64,
            height: 64,
            cull_backfaces: false,
            pattern,
            orthographic: false,
            near: 0.5,
            far: 2.0,
        }
    }

    #[test]
    fn sub_pixel_grid_covers_each_sample_exactly_once() {
        for samples in [1, 4, 5] {
            let pattern = SamplePattern::new(samples);
            for (cells, seed) in [(70, 1), (100, 2), (31, 3)] {
                let (clip, tris) = jittered_grid(cells, seed);
                let target = target(&pattern);
                let bins = setup_chunk(&clip, &project(&clip, &target), &tris, 0, &target);
                let mut counts = vec![0u32; 64 * 64 * samples as usize];
                for t in &bins.tris {
                    // One buffer per triangle: counts coverage, not visibility.
                    let mut tile = TileBuffer::new(samples as usize);
                    tile.clear(0, 0);
                    tile.fill(t, &pattern);
                    for (count, id) in counts.iter_mut().zip(&tile.id) {
                        *count += (*id != EMPTY) as u32;
                    }
                }
                for py in 0..64u32 {
                    for px in 0..64u32 {
                        for (s, &(ox, oy)) in pattern.offsets.iter().enumerate() {
                            let (sx, sy) = (px as i64 * ONE + ox, py as i64 * ONE + oy);
                            let inside = |v: i64| v > 8 * ONE && v < 56 * ONE;
                            let outside = |v: i64| !(8 * ONE..=56 * ONE).contains(&v);
                            let count = counts[index(px, py, s)];
                            if inside(sx) && inside(sy) {
                                assert_eq!(
                                    count, 1,
                                    "sample {s} of pixel {px},{py}, {samples} spp"
                                );
                            } else if outside(sx) || outside(sy) {
                                assert_eq!(
                                    count, 0,
                                    "sample {s} of pixel {px},{py}, {samples} spp"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    proptest! {
        /// The short paths (the 32-bit SIMD scan, the coverage-first path of
        /// triangles over at most 4 pixels) and the 64-bit scalar loop leave the same
        /// depth and id in every sample, for overlapping triangles of every size
        /// at any place in any tile.
        #[test]
        fn wide_scan_equals_64_bit_scan(
            coords in proptest::collection::vec((-1.2f32..1.2, -1.2f32..1.2, 0.2f32..0.9), 3..30),
            scale in prop_oneof![Just(0.02f32), Just(0.2), Just(1.0)],
            samples in prop_oneof![Just(1u32), Just(2), Just(4), Just(9)],
            tile in 0u32..4,
        ) {
            let pattern = SamplePattern::new(samples);
            let mut target = target(&pattern);
            target.width = 128;
            target.height = 128;
            // Triangles around each coordinate, `scale` in size.
            let mut clip = Vec::new();
            let mut tris = Vec::new();
            for (k, &(x, y, z)) in coords.iter().enumerate() {
                let base = clip.len() as u32;
                let d = scale * (1.0 + (k % 3) as f32);
                clip.push(Vec4::new(x, y, z, 1.0));
                clip.push(Vec4::new(x + d, y + 0.3 * d, z + 0.1, 1.0));
                clip.push(Vec4::new(x + 0.2 * d, y + d, z - 0.1, 1.0));
                tris.push([base, base + 1, base + 2]);
            }
            let bins = setup_chunk(&clip, &project(&clip, &target), &tris, 0, &target);
            let (x0, y0) = ((tile % 2) * TILE, (tile / 2) * TILE);
            let mut a = TileBuffer::new(samples as usize);
            let mut b = TileBuffer::new(samples as usize);
            a.clear(x0, y0);
            b.clear(x0, y0);
            for t in &bins.tris {
                a.fill_with(t, &pattern, true);
                b.fill_with(t, &pattern, false);
            }
            prop_assert_eq!(&a.id, &b.id);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.depth), bits(&b.depth));
        }
    }
}
