//! The portable path of [`super::scan_columns`], lane by lane.

use super::{ColumnScan, LANES};

/// See [`super::scan_columns`].
pub fn scan_columns(
    scan: &ColumnScan,
    columns: usize,
    stride: usize,
    depth: &mut [f32],
    ids: &mut [u32],
) {
    let mut e = [[0i32; LANES]; 3];
    let mut z = [0f32; LANES];
    for i in 0..LANES {
        for ((edge, start), down) in e.iter_mut().zip(scan.edge).zip(scan.edge_down) {
            edge[i] = start.wrapping_add(down.wrapping_mul(i as i32));
        }
        let dy = scan.dy.wrapping_add(scan.dy_down.wrapping_mul(i as i32));
        z[i] = scan.depth + scan.depth_down * dy as f32;
    }
    for c in 0..columns {
        let base = c * stride;
        for i in 0..LANES {
            let inside = (e[0][i] | e[1][i] | e[2][i]) >= 0 && scan.lanes & (1 << i) != 0;
            if inside && z[i] < depth[base + i] {
                depth[base + i] = z[i];
                ids[base + i] = scan.id;
            }
        }
        for (edge, step) in e.iter_mut().zip(scan.edge_step) {
            for v in edge.iter_mut() {
                *v = v.wrapping_add(step);
            }
        }
        for v in z.iter_mut() {
            *v += scan.depth_step;
        }
    }
}

/// See [`super::occupancy`].
pub fn occupancy(ids: &[u32], empty: u32, out: &mut [u64]) {
    for (word, ids) in out.iter_mut().zip(ids.chunks_exact(64)) {
        for (i, &id) in ids.iter().enumerate() {
            *word |= ((id != empty) as u64) << i;
        }
    }
}
