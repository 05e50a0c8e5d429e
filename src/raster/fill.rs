//! Scan conversion of set-up triangles into one tile's depth and id buffers.
//!
//! Edge functions are evaluated exactly in 64-bit fixed point, with the
//! top-left fill rule, so two triangles sharing an edge cover every sample on
//! it exactly once. The depth test is `Less` and triangles arrive in
//! submission order, so the result does not depend on the thread count.

use super::setup::{ONE, RasterTri, SamplePattern, TILE};

/// No triangle covers the sample.
pub const EMPTY: u32 = u32::MAX;

/// One tile's visibility buffer: per sample, the nearest depth and triangle id.
pub struct TileBuffer {
    /// The tile's left pixel column.
    pub x0: u32,
    /// The tile's top pixel row.
    pub y0: u32,
    /// Depth per sample, `(row · TILE + column) · samples + sample`.
    pub depth: Vec<f32>,
    /// Triangle id per sample, or [`EMPTY`].
    pub id: Vec<u32>,
}

impl TileBuffer {
    /// A cleared buffer for the tile whose top-left pixel is `(x0, y0)`.
    pub fn new(x0: u32, y0: u32, samples: usize) -> Self {
        let n = (TILE * TILE) as usize * samples;
        TileBuffer {
            x0,
            y0,
            depth: vec![f32::INFINITY; n],
            id: vec![EMPTY; n],
        }
    }

    /// Rasterizes one triangle into the tile.
    #[inline]
    pub fn fill(&mut self, t: &RasterTri, pattern: &SamplePattern) {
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
            let top_left = (dy == 0 && dx > 0) || dy < 0;
            if !top_left {
                c[k] -= 1;
            }
        }
        let area = (xs[1] - xs[0]) * (ys[2] - ys[0]) - (ys[1] - ys[0]) * (xs[2] - xs[0]);
        debug_assert!(area > 0);
        // Depth plane relative to vertex 0, per fixed-point unit.
        let inv_area = 1.0 / area as f64;
        let dz1 = (t.z[1] - t.z[0]) as f64;
        let dz2 = (t.z[2] - t.z[0]) as f64;
        let ex = ((xs[1] - xs[0]) as f64, (ys[1] - ys[0]) as f64);
        let ey = ((xs[2] - xs[0]) as f64, (ys[2] - ys[0]) as f64);
        let dzdx = ((dz1 * ey.1 - dz2 * ex.1) * inv_area) as f32;
        let dzdy = ((dz2 * ex.0 - dz1 * ey.0) * inv_area) as f32;
        let samples = pattern.offsets.len();
        let step = ONE;
        for py in y_lo..=y_hi {
            let row = ((py - self.y0) * TILE) as usize;
            let fy = py as i64 * ONE;
            for (s, &(ox, oy)) in pattern.offsets.iter().enumerate() {
                let sy = fy + oy;
                let sx0 = x_lo as i64 * ONE + ox;
                let mut e = [0i64; 3];
                for k in 0..3 {
                    e[k] = a[k] * sx0 + b[k] * sy + c[k];
                }
                let mut z = t.z[0] + dzdx * (sx0 - xs[0]) as f32 + dzdy * (sy - ys[0]) as f32;
                let dz = dzdx * step as f32;
                for px in x_lo..=x_hi {
                    if (e[0] | e[1] | e[2]) >= 0 {
                        let i = (row + (px - self.x0) as usize) * samples + s;
                        if z < self.depth[i] {
                            self.depth[i] = z;
                            self.id[i] = t.id;
                        }
                    }
                    e[0] += a[0] * step;
                    e[1] += a[1] * step;
                    e[2] += a[2] * step;
                    z += dz;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::setup::{Bins, SamplePattern, Target, setup_chunk};
    use glam::Vec4;
    use proptest::prelude::*;

    /// Rasterizes triangles given in NDC (z = 0.5) into one 64×64 tile.
    fn raster(ndc: &[[f32; 2]], tris: &[[u32; 3]], cull: bool) -> (TileBuffer, Bins) {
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
        let bins = setup_chunk(&clip, tris, 0, &target);
        let mut tile = TileBuffer::new(0, 0, 1);
        for t in &bins.tris {
            tile.fill(t, &pattern);
        }
        (tile, bins)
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
}
