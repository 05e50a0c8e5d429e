//! Triangle set-up: clip-space rejection, clipping against the near and far
//! planes and a guard band, back-face culling, snapping to fixed point, and
//! binning into screen tiles.
//!
//! Clipping only keeps positions. The rasterizer resolves each visible sample
//! against the *original* world-space triangle (see `raster::resolve`), so a
//! clipped piece needs no interpolated attributes, and a triangle crossing
//! the near plane is shaded exactly like an unclipped one.

use crate::scene::clip_to_raster;
use glam::{Vec3, Vec4};

/// Bits of sub-pixel precision of snapped vertex positions.
pub const SUBPIXEL_BITS: u32 = 8;
/// One pixel in fixed point.
pub const ONE: i64 = 1 << SUBPIXEL_BITS;
/// Tile edge in pixels.
pub const TILE: u32 = 64;
/// The high bit of a triangle id marks a back face (culling off).
pub const BACK_FACE: u32 = 1 << 31;

/// A triangle snapped to raster space, wound so that its signed area is positive.
#[derive(Clone, Copy, Debug)]
pub struct RasterTri {
    /// Vertex x in fixed point.
    pub x: [i32; 3],
    /// Vertex y in fixed point.
    pub y: [i32; 3],
    /// Depth: −1/w (w the view depth) in perspective, z/w in parallel
    /// projection; smaller is nearer.
    pub z: [f32; 3],
    /// Pixel bounds of the samples it may cover: x0, y0, x1, y1 inclusive.
    pub pixels: [u16; 4],
    /// Global triangle id, with [`BACK_FACE`] set for back faces.
    pub id: u32,
}

/// The samples' sub-pixel positions in fixed point, and their range.
#[derive(Clone, Debug)]
pub struct SamplePattern {
    /// Offsets from the pixel's top-left corner.
    pub offsets: Vec<(i64, i64)>,
    min: (i64, i64),
    max: (i64, i64),
}

impl SamplePattern {
    /// The fixed-point version of `film::sample_offsets(samples)`.
    pub fn new(samples: u32) -> Self {
        let offsets: Vec<(i64, i64)> = crate::film::sample_offsets(samples)
            .iter()
            .map(|o| {
                (
                    (o.x * ONE as f32).round() as i64,
                    (o.y * ONE as f32).round() as i64,
                )
            })
            .collect();
        let min = offsets
            .iter()
            .fold((i64::MAX, i64::MAX), |m, o| (m.0.min(o.0), m.1.min(o.1)));
        let max = offsets
            .iter()
            .fold((i64::MIN, i64::MIN), |m, o| (m.0.max(o.0), m.1.max(o.1)));
        SamplePattern { offsets, min, max }
    }

    /// The sub-pixel position of sample `s` in pixels.
    pub fn offset_px(&self, s: usize) -> (f32, f32) {
        let (x, y) = self.offsets[s];
        (x as f32 / ONE as f32, y as f32 / ONE as f32)
    }
}

/// Counters of what set-up did with the triangles it was given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SetupStats {
    /// Triangles submitted.
    pub submitted: u64,
    /// Entirely outside the view volume.
    pub outside: u64,
    /// Culled as back faces.
    pub culled: u64,
    /// Needed clipping.
    pub clipped: u64,
    /// Zero area after snapping, or covering no sample position.
    pub empty: u64,
    /// Passed to the tile rasterizer.
    pub binned: u64,
}

impl std::ops::AddAssign for SetupStats {
    fn add_assign(&mut self, o: Self) {
        self.submitted += o.submitted;
        self.outside += o.outside;
        self.culled += o.culled;
        self.clipped += o.clipped;
        self.empty += o.empty;
        self.binned += o.binned;
    }
}

/// The set-up triangles of one chunk, sorted by tile.
pub struct Bins {
    /// Triangles in submission order.
    pub tris: Vec<RasterTri>,
    /// `refs[tile_start[t]..tile_start[t + 1]]` index the triangles touching tile `t`.
    pub tile_start: Vec<u32>,
    /// Triangle indices, grouped by tile, in submission order within a tile.
    pub refs: Vec<u32>,
    /// What happened to the chunk's triangles.
    pub stats: SetupStats,
}

/// The screen and the fixed settings of set-up.
pub struct Target<'a> {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Skip back faces.
    pub cull_backfaces: bool,
    /// The sample positions.
    pub pattern: &'a SamplePattern,
    /// Parallel projection: w = 1 everywhere, so depth is the projection's z.
    pub orthographic: bool,
    /// The near and far distances along the view axis.
    pub near: f32,
    /// See `near`.
    pub far: f32,
}

impl Target<'_> {
    /// Tiles across.
    pub fn tiles_x(&self) -> u32 {
        self.width.div_ceil(TILE)
    }
    /// Tiles down.
    pub fn tiles_y(&self) -> u32 {
        self.height.div_ceil(TILE)
    }
    /// The guard band in NDC units: screen coordinates stay within ±16k pixels,
    /// so fixed-point edge functions fit in i64 with room to spare.
    fn guard(&self) -> f32 {
        (16384.0 / self.width.max(self.height) as f32).max(1.0)
    }

    fn depth_planes(&self) -> DepthPlanes {
        DepthPlanes {
            orthographic: self.orthographic,
            near: self.near,
            far: self.far,
        }
    }
}

const OUT_VIEW: u32 = 0b11_1111;
const OUT_NEAR: u32 = 1 << 4;
const OUT_FAR: u32 = 1 << 5;
const OUT_GUARD: u32 = 0b1111 << 6;

/// How far inside the near and far planes a clip-space point is (≥ 0 inside).
///
/// In perspective w is the view depth itself, so the planes are tested on w:
/// the projection's z = a·(w − near) has a = far/(far − near), which rounds
/// to 1 in f32 once near/far < 6·10⁻⁸, and then nothing beyond the far plane
/// was ever clipped. A parallel projection has w = 1 and a z linear in depth.
#[derive(Clone, Copy)]
struct DepthPlanes {
    orthographic: bool,
    near: f32,
    far: f32,
}

impl DepthPlanes {
    #[inline]
    fn near(self, c: Vec4) -> f32 {
        if self.orthographic {
            c.z
        } else {
            c.w - self.near
        }
    }

    #[inline]
    fn far(self, c: Vec4) -> f32 {
        if self.orthographic {
            c.w - c.z
        } else {
            self.far - c.w
        }
    }
}

#[inline]
fn outcode(c: Vec4, guard: f32, depth: DepthPlanes) -> u32 {
    let gw = guard * c.w;
    (c.x < -c.w) as u32
        | ((c.x > c.w) as u32) << 1
        | ((c.y < -c.w) as u32) << 2
        | ((c.y > c.w) as u32) << 3
        | ((depth.near(c) < 0.0) as u32) << 4
        | ((depth.far(c) < 0.0) as u32) << 5
        | ((c.x < -gw) as u32) << 6
        | ((c.x > gw) as u32) << 7
        | ((c.y < -gw) as u32) << 8
        | ((c.y > gw) as u32) << 9
}

/// A vertex as every triangle using it needs it: its outcode and, when the
/// vertex lies inside the near and far planes and the guard band, its snapped
/// raster position and depth (meaningless otherwise: such a triangle is clipped
/// and goes back to the clip-space positions).
///
/// Projecting once per vertex rather than once per triangle corner (a closed
/// mesh has about six corners per vertex; the outcode, the division by w and
/// the snapping were about half of set-up's instructions on the 871k-triangle
/// dragon at 1920×1080, callgrind, one thread).
#[derive(Clone, Copy, Debug)]
pub struct Projected {
    x: i32,
    y: i32,
    z: f32,
    code: u32,
}

/// Projects and classifies every clip-space vertex of a mesh, for [`setup_chunk`].
pub fn project(clip: &[Vec4], target: &Target) -> Vec<Projected> {
    use rayon::prelude::*;
    let guard = target.guard();
    let depth = target.depth_planes();
    let (width, height) = (target.width as f32, target.height as f32);
    let orthographic = target.orthographic;
    clip.par_iter()
        .with_min_len(4096)
        .map(|&c| {
            let code = outcode(c, guard, depth);
            let r = to_raster(c, width, height, orthographic);
            Projected {
                x: snap(r.x),
                y: snap(r.y),
                z: r.z,
                code,
            }
        })
        .collect()
}

/// x and y in pixels; for depth, −1/w instead of the projection's z/w:
/// linear in screen space like z/w (so the plane interpolation in `fill` is
/// exact) but with f32's relative precision at every distance, however small
/// the near plane. z/w crowds every depth against 1 as near → 0 (near = 1e-7
/// gave z-fighting over a sixth of an image); the clip planes still use z.
/// (An orthographic camera has w = 1: its z is linear in depth already.)
#[inline]
fn to_raster(c: Vec4, width: f32, height: f32, orthographic: bool) -> Vec3 {
    let r = clip_to_raster(c, width, height);
    if orthographic {
        r
    } else {
        Vec3::new(r.x, r.y, -1.0 / c.w)
    }
}

/// Round half away from zero by truncation: `f32::round` is a libm call on
/// the baseline x86-64 target and showed up at 4 % of a dragon frame. Exact
/// here because |v · 256| < 2²³ inside the guard band.
#[inline]
fn snap(v: f32) -> i32 {
    let t = v * ONE as f32;
    (t + 0.5f32.copysign(t)) as i32
}

/// Sets up triangles `ids` (global ids `first_id..`) of a mesh whose vertices
/// are already in clip space (`clip`) and projected (`projected`, from
/// [`project`]), and bins them.
#[inline(never)]
pub fn setup_chunk(
    clip: &[Vec4],
    projected: &[Projected],
    triangles: &[[u32; 3]],
    first_id: u32,
    target: &Target,
) -> Bins {
    let guard = target.guard();
    let depth = target.depth_planes();
    let tiles_x = target.tiles_x() as usize;
    let n_tiles = tiles_x * target.tiles_y() as usize;
    let mut tris = Vec::with_capacity(triangles.len() / 2);
    let mut stats = SetupStats {
        submitted: triangles.len() as u64,
        ..Default::default()
    };
    let (width, height) = (target.width as f32, target.height as f32);
    let orthographic = target.orthographic;
    let to_raster = |c: Vec4| to_raster(c, width, height, orthographic);
    for (k, t) in triangles.iter().enumerate() {
        let id = first_id + k as u32;
        let p = [
            projected[t[0] as usize],
            projected[t[1] as usize],
            projected[t[2] as usize],
        ];
        let codes = [p[0].code, p[1].code, p[2].code];
        if codes[0] & codes[1] & codes[2] & OUT_VIEW != 0 {
            stats.outside += 1;
            continue;
        }
        if (codes[0] | codes[1] | codes[2]) & (OUT_NEAR | OUT_FAR | OUT_GUARD) == 0 {
            emit_snapped(
                [p[0].x, p[1].x, p[2].x],
                [p[0].y, p[1].y, p[2].y],
                [p[0].z, p[1].z, p[2].z],
                id,
                target,
                &mut tris,
                &mut stats,
            );
            continue;
        }
        let v = [
            clip[t[0] as usize],
            clip[t[1] as usize],
            clip[t[2] as usize],
        ];
        stats.clipped += 1;
        let mut poly = ClipPolygon::new(v);
        poly.clip(|c| depth.near(c));
        poly.clip(|c| depth.far(c));
        poly.clip(|c| c.x + guard * c.w);
        poly.clip(|c| guard * c.w - c.x);
        poly.clip(|c| c.y + guard * c.w);
        poly.clip(|c| guard * c.w - c.y);
        if poly.len < 3 {
            stats.outside += 1;
            continue;
        }
        let p0 = to_raster(poly.v[0]);
        for i in 1..poly.len - 1 {
            emit(
                [p0, to_raster(poly.v[i]), to_raster(poly.v[i + 1])],
                id,
                target,
                &mut tris,
                &mut stats,
            );
        }
    }
    // A clipped triangle may emit several pieces; count it once as binned.
    stats.binned = tris.len() as u64;

    // Counting sort of (triangle, tile) pairs by tile.
    let mut tile_start = vec![0u32; n_tiles + 1];
    let tile_range = |t: &RasterTri| {
        let [x0, y0, x1, y1] = t.pixels.map(|p| p as usize / TILE as usize);
        (x0, y0, x1, y1)
    };
    for t in &tris {
        let (x0, y0, x1, y1) = tile_range(t);
        for ty in y0..=y1 {
            for tx in x0..=x1 {
                tile_start[ty * tiles_x + tx + 1] += 1;
            }
        }
    }
    for i in 0..n_tiles {
        tile_start[i + 1] += tile_start[i];
    }
    let mut fill = tile_start.clone();
    let mut refs = vec![0u32; tile_start[n_tiles] as usize];
    for (i, t) in tris.iter().enumerate() {
        let (x0, y0, x1, y1) = tile_range(t);
        for ty in y0..=y1 {
            for tx in x0..=x1 {
                let slot = &mut fill[ty * tiles_x + tx];
                refs[*slot as usize] = i as u32;
                *slot += 1;
            }
        }
    }
    Bins {
        tris,
        tile_start,
        refs,
        stats,
    }
}

/// Snaps, culls and bounds one raster-space triangle.
#[inline]
fn emit(p: [Vec3; 3], id: u32, target: &Target, out: &mut Vec<RasterTri>, stats: &mut SetupStats) {
    emit_snapped(
        [snap(p[0].x), snap(p[1].x), snap(p[2].x)],
        [snap(p[0].y), snap(p[1].y), snap(p[2].y)],
        [p[0].z, p[1].z, p[2].z],
        id,
        target,
        out,
        stats,
    );
}

/// Culls and bounds one snapped triangle.
#[inline]
fn emit_snapped(
    mut x: [i32; 3],
    mut y: [i32; 3],
    mut z: [f32; 3],
    id: u32,
    target: &Target,
    out: &mut Vec<RasterTri>,
    stats: &mut SetupStats,
) {
    let area = (x[1] as i64 - x[0] as i64) * (y[2] as i64 - y[0] as i64)
        - (y[1] as i64 - y[0] as i64) * (x[2] as i64 - x[0] as i64);
    if area == 0 {
        stats.empty += 1;
        return;
    }
    // Raster y points down, so a front face (counter-clockwise as seen) has negative area.
    let back = area > 0;
    if back && target.cull_backfaces {
        stats.culled += 1;
        return;
    }
    if area < 0 {
        x.swap(1, 2);
        y.swap(1, 2);
        z.swap(1, 2);
    }
    let pat = target.pattern;
    let (min_x, max_x) = (
        *x.iter().min().unwrap() as i64,
        *x.iter().max().unwrap() as i64,
    );
    let (min_y, max_y) = (
        *y.iter().min().unwrap() as i64,
        *y.iter().max().unwrap() as i64,
    );
    let px0 = (min_x - pat.max.0 + ONE - 1).div_euclid(ONE).max(0);
    let py0 = (min_y - pat.max.1 + ONE - 1).div_euclid(ONE).max(0);
    let px1 = (max_x - pat.min.0)
        .div_euclid(ONE)
        .min(target.width as i64 - 1);
    let py1 = (max_y - pat.min.1)
        .div_euclid(ONE)
        .min(target.height as i64 - 1);
    if px0 > px1 || py0 > py1 {
        stats.empty += 1;
        return;
    }
    out.push(RasterTri {
        x,
        y,
        z,
        pixels: [px0 as u16, py0 as u16, px1 as u16, py1 as u16],
        id: if back { id | BACK_FACE } else { id },
    });
}

/// A convex polygon being clipped (Sutherland–Hodgman), at most 9 vertices.
struct ClipPolygon {
    v: [Vec4; 9],
    len: usize,
}

impl ClipPolygon {
    fn new(t: [Vec4; 3]) -> Self {
        let mut v = [Vec4::ZERO; 9];
        v[..3].copy_from_slice(&t);
        ClipPolygon { v, len: 3 }
    }

    /// Keeps the part where `distance(c) ≥ 0`.
    fn clip(&mut self, distance: impl Fn(Vec4) -> f32) {
        if self.len == 0 {
            return;
        }
        let mut out = [Vec4::ZERO; 9];
        let mut n = 0;
        for i in 0..self.len {
            let a = self.v[i];
            let b = self.v[(i + 1) % self.len];
            let (da, db) = (distance(a), distance(b));
            if da >= 0.0 && n < 9 {
                out[n] = a;
                n += 1;
            }
            if (da >= 0.0) != (db >= 0.0) && n < 9 {
                let t = da / (da - db);
                out[n] = a + (b - a) * t;
                n += 1;
            }
        }
        self.v = out;
        self.len = n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Clipped polygons stay inside the clip volume (within rounding).
        #[test]
        fn clipped_polygons_stay_inside(coords in proptest::collection::vec(-4.0f32..4.0, 12)) {
            let v = [
                Vec4::new(coords[0], coords[1], coords[2], coords[3]),
                Vec4::new(coords[4], coords[5], coords[6], coords[7]),
                Vec4::new(coords[8], coords[9], coords[10], coords[11]),
            ];
            let mut p = ClipPolygon::new(v);
            p.clip(|c| c.z);
            p.clip(|c| c.w - c.z);
            p.clip(|c| c.x + c.w);
            p.clip(|c| c.w - c.x);
            for c in &p.v[..p.len] {
                prop_assert!(c.z >= -1e-4 && c.z <= c.w + 1e-4 && c.x.abs() <= c.w + 1e-4);
            }
        }
    }
}
