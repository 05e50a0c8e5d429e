//! Indexed triangle meshes (one set of attributes per vertex, three vertex
//! indices per triangle, as PLY files and numpy arrays hold them) built
//! without the corner machinery of [`MeshBuilder`]: the vertices stay the
//! file's, in the file's order, and missing normals are computed at memory
//! speed.
//!
//! The normals are those of [`MeshBuilder::build`] bit for bit (its tests
//! compare every corner): a vertex's faces are summed in triangle order, the
//! vertex is smooth when all its faces lie within half the crease angle of
//! their mean direction, and only the rare creased vertices have their faces
//! compared pair by pair. What makes it fast:
//!
//! - **no corners**: a vertex's sums are made in place, so the arrays are the
//!   positions, the triangles and two sums per vertex, each sized once;
//! - **vertex ranges**: the vertices are cut into ranges, each summed by one
//!   thread over the triangles that touch it, found from the index span of
//!   each block of triangles (a scanned or generated mesh lists neighbouring
//!   triangles together, so a range reads a few blocks). Each vertex is
//!   summed by one thread in triangle order: the sums do not depend on the
//!   number of threads;
//! - **the weld without a hash map of all vertices**: bit-identical positions
//!   (a seam written twice) share their faces as in [`MeshBuilder`]; they are
//!   found by cutting the vertices into buckets by a hash of their bits and
//!   sorting each bucket, which fits in cache. A mesh with none (the usual
//!   case) keeps no weld table at all.

use super::mesh::{Mesh, MeshBuilder, NormalSource};
use crate::math::Rgb;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::Ordering;

/// An indexed triangle mesh as a file holds it: per vertex a position and,
/// optionally, a normal, a texture coordinate and a colour (each array empty
/// or as long as `positions`); three vertex indices per triangle.
///
/// Indices must be in range and positions finite (loaders check).
#[derive(Clone, Debug, Default)]
pub struct IndexedTriangles {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Counter-clockwise (front) vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// Vertex normals from the file, or empty (then they are computed).
    pub normals: Vec<Vec3>,
    /// Texture coordinates, (0, 0) the top-left of an image, or empty.
    pub uvs: Vec<Vec2>,
    /// Linear vertex colours, or empty.
    pub colors: Vec<Rgb>,
}

/// Triangles per block whose index span is recorded.
const BLOCK: usize = 1 << 13;

impl IndexedTriangles {
    /// The mesh, with normals computed for a crease angle (degrees) where the
    /// file has none: the mesh [`MeshBuilder::build`] makes of the same
    /// triangles (every corner's position, normal, texture coordinate and
    /// colour the same, bit for bit), with the vertices in the file's order
    /// (those no triangle uses dropped, a creased vertex's further normals
    /// added at the end).
    pub fn build(self, crease_angle_degrees: f32) -> (Mesh, NormalSource) {
        let n = self.positions.len();
        let with_normals = self.normals.len() == n && n > 0;
        let cos_max = crease_angle_degrees.to_radians().cos();
        // Outside this range MeshBuilder compares every pair of faces at every
        // vertex (no vertex is treated as smooth as a whole); so does it here.
        let shortcut = (-0.9998..0.99985).contains(&cos_max);
        if (!with_normals && !shortcut)
            || (with_normals && !self.normals.par_iter().all(|v| v.try_normalize().is_some()))
        {
            return self.into_builder().build_corners(crease_angle_degrees);
        }
        let IndexedTriangles {
            positions,
            mut triangles,
            normals,
            uvs,
            colors,
        } = self;
        let with_uv = uvs.len() == n && n > 0;
        let with_color = colors.len() == n && n > 0;
        let mut every_vertex_used = false;
        let (normals, extra, source) = if with_normals {
            let normals: Vec<Vec3> = normals.into_par_iter().map(Vec3::normalize).collect();
            (normals, Vec::new(), NormalSource::File)
        } else {
            let (normals, extra, all_used) = computed_normals(&positions, &mut triangles, cos_max);
            every_vertex_used = all_used;
            (normals, extra, NormalSource::CreaseAngle)
        };
        let mut mesh = Mesh {
            positions,
            normals,
            triangles,
            polygons: Vec::new(),
            uvs: if with_uv { uvs } else { Vec::new() },
            colors: if with_color { colors } else { Vec::new() },
        };
        for (from, normal) in extra {
            mesh.positions.push(mesh.positions[from as usize]);
            mesh.normals.push(normal);
            if with_uv {
                let uv = mesh.uvs[from as usize];
                mesh.uvs.push(uv);
            }
            if with_color {
                let c = mesh.colors[from as usize];
                mesh.colors.push(c);
            }
        }
        if !every_vertex_used {
            drop_unused_vertices(&mut mesh);
        }
        (mesh, source)
    }

    /// The same mesh as polygons of a [`MeshBuilder`] (the way for what the
    /// fast path does not take).
    fn into_builder(self) -> MeshBuilder {
        let n = self.positions.len();
        let with_normals = self.normals.len() == n && n > 0;
        let with_uv = self.uvs.len() == n && n > 0;
        let mut b = MeshBuilder::new();
        for t in &self.triangles {
            b.add_textured_polygon(
                t.iter()
                    .map(|&i| (i, with_normals.then_some(i), with_uv.then_some(i))),
                0,
            );
        }
        b.positions = self.positions;
        b.normals = self.normals;
        b.uvs = self.uvs;
        b.colors = self.colors;
        b
    }
}

/// Computed normals, one per vertex, and the further vertices of creased
/// ones (the vertex they copy, their normal), numbered from
/// `positions.len()` on (`triangles` are renumbered for those); and whether
/// every vertex is known to be used by a face.
fn computed_normals(
    positions: &[Vec3],
    triangles: &mut [[u32; 3]],
    cos_max: f32,
) -> (Vec<Vec3>, Vec<(u32, Vec3)>, bool) {
    let n = positions.len();
    let weld = weld(positions);
    let tris: &[[u32; 3]] = triangles;
    let cross_of = |t: usize| {
        let [a, b, c] = tris[t].map(|i| positions[i as usize]);
        (b - a).cross(c - a)
    };
    let corners = Corners::new(tris, weld.as_deref());
    let ranges = vertex_ranges(n);
    let range_len = ranges.first().map_or(1, |r| r.len().max(1));

    // A vertex is smooth when every face lies within half the crease angle
    // (less a margin for rounding) of the mean direction.
    let threshold = (((cos_max as f64).acos() / 2.0 - 1e-3).cos()) as f32;
    // Per vertex, the sum of its face normals (length twice the area), faces
    // in triangle order: for a smooth vertex, normalised, its normal. Each
    // range of vertices is one task; what it needs beside that (the sum of
    // the faces' directions and their count, per vertex) is scratch that
    // each thread reuses, small enough to stay in cache.
    let mut sum = vec![Vec3::ZERO; n];
    struct Scratch {
        faces: BlockFaces,
        mean: Vec<[f32; 4]>,
        creased: Vec<bool>,
    }
    // Per range: its creased corners (triangle, corner, normal) and how many
    // vertices it has in use.
    type RangeResult = (Vec<(usize, usize, Vec3)>, usize);
    let results: Vec<RangeResult> = sum
        .par_chunks_mut(range_len)
        .zip(&ranges)
        .map_init(
            || Scratch {
                faces: BlockFaces::default(),
                mean: Vec::with_capacity(range_len),
                creased: Vec::with_capacity(range_len),
            },
            |scratch, (sum, r)| {
                let Scratch {
                    faces,
                    mean,
                    creased,
                } = scratch;
                mean.clear();
                mean.resize(r.len(), [0.0; 4]);
                corners.each_block(r, |block| {
                    faces.compute(positions, &tris[block.clone()]);
                    corners.each_in(r, block.clone(), |t, _, i| {
                        let (c, u) = faces.get(t - block.start);
                        sum[i] += c;
                        let m = &mut mean[i];
                        m[0] += u.x;
                        m[1] += u.y;
                        m[2] += u.z;
                        m[3] += 1.0;
                    });
                });
                // The faces' directions u are unit (or zero), so with S their
                // sum over k faces and m = S / |S|, the deficits 1 - u·m are at
                // least 0 and add up to k - |S|: every face has u·m >= |S| - k
                // + 1. A vertex for which that bound clears the threshold by
                // more than the rounding of the sums is smooth without a look
                // at its faces again; the others are tested face by face, as
                // MeshBuilder does.
                let mut undecided = false;
                let mut unused = 0;
                for m in mean.iter_mut() {
                    let s = Vec3::new(m[0], m[1], m[2]);
                    let k = m[3];
                    let direction = s.normalize_or_zero();
                    let margin = 1e-4 + k * k * 2.4e-7;
                    let test = k > 0.0 && s.length() - k + 1.0 < threshold + margin;
                    unused += (k == 0.0) as usize;
                    undecided |= test;
                    *m = [direction.x, direction.y, direction.z, test as u32 as f32];
                }
                creased.clear();
                creased.resize(r.len(), false);
                let mut any_creased = false;
                if undecided {
                    let mut last = (usize::MAX, Vec3::ZERO);
                    corners.each(r, |t, _, i| {
                        let m = mean[i];
                        if m[3] == 0.0 {
                            return;
                        }
                        if last.0 != t {
                            last = (t, cross_of(t).normalize_or_zero());
                        }
                        let cos = last.1.dot(Vec3::new(m[0], m[1], m[2]));
                        if cos < threshold || cos.is_nan() {
                            creased[i] = true;
                            any_creased = true;
                        }
                    });
                }
                for s in sum.iter_mut() {
                    *s = s.try_normalize().unwrap_or(Vec3::Y);
                }
                if !any_creased {
                    return (Vec::new(), unused);
                }
                // Creased vertices: each corner joins the faces within the
                // crease angle of its own (MeshBuilder's pairwise test), in
                // triangle order.
                let mut fans: Vec<(u32, u32, u8)> = Vec::new();
                corners.each(r, |t, k, i| {
                    if creased[i] {
                        fans.push((i as u32, t as u32, k as u8));
                    }
                });
                fans.sort_by_key(|&(i, _, _)| i);
                let mut out = Vec::with_capacity(fans.len());
                for fan in fans.chunk_by(|a, b| a.0 == b.0) {
                    let faces: Vec<(usize, Vec3, Vec3)> = fan
                        .iter()
                        .map(|&(_, t, _)| {
                            let c = cross_of(t as usize);
                            (t as usize, c, c.normalize_or_zero())
                        })
                        .collect();
                    for (&(_, t, k), &(_, _, unit)) in fan.iter().zip(&faces) {
                        let mut s = Vec3::ZERO;
                        for &(g, cross, g_unit) in &faces {
                            if g == t as usize || unit.dot(g_unit) >= cos_max {
                                s += cross;
                            }
                        }
                        let normal = s
                            .try_normalize()
                            .or_else(|| faces.iter().map(|f| f.1).sum::<Vec3>().try_normalize())
                            .unwrap_or(Vec3::Y);
                        out.push((t as usize, k as usize, normal));
                    }
                }
                (out, unused)
            },
        )
        .collect();
    // Without a weld, a vertex no face uses has no faces in its range.
    let unused: usize = results.iter().map(|r| r.1).sum();
    let creased_corners: Vec<(usize, usize, Vec3)> =
        results.into_iter().flat_map(|r| r.0).collect();
    // Every vertex takes its welded vertex's normal.
    let mut normals = match &weld {
        Some(w) => w.par_iter().map(|&r| sum[r as usize]).collect(),
        None => sum,
    };
    // A creased vertex keeps the normal of its first corner (in triangle
    // order); each other normal its corners have becomes a vertex of its own.
    drop(corners);
    let mut creased_corners = creased_corners;
    creased_corners.par_sort_unstable_by_key(|&(t, k, _)| (t, k));
    let mut extra: Vec<(u32, Vec3)> = Vec::new();
    let mut seen: std::collections::HashMap<u32, Vec<u32>> = std::collections::HashMap::new();
    for (t, k, normal) in creased_corners {
        let v = triangles[t][k];
        let mine = seen.entry(v).or_default();
        let at = if mine.is_empty() {
            normals[v as usize] = normal;
            mine.push(v);
            v
        } else {
            let normal_of = |u: u32| {
                if u < n as u32 {
                    normals[u as usize]
                } else {
                    extra[(u - n as u32) as usize].1
                }
            };
            match mine.iter().copied().find(|&u| normal_of(u) == normal) {
                Some(u) => u,
                None => {
                    let u = (n + extra.len()) as u32;
                    extra.push((v, normal));
                    mine.push(u);
                    u
                }
            }
        };
        triangles[t][k] = at;
    }
    (normals, extra, weld.is_none() && unused == 0)
}

/// The corners of a mesh by the (welded) vertex they are at.
struct Corners<'a> {
    triangles: &'a [[u32; 3]],
    weld: Option<&'a [u32]>,
    /// Each block's span of (welded) vertex indices.
    spans: Vec<(u32, u32)>,
}

/// The face normals of a block of triangles, their directions computed
/// together (the square roots and divisions of eight at once).
#[derive(Default)]
struct BlockFaces {
    cross: Vec<Vec3>,
    rcp: Vec<f32>,
}

impl BlockFaces {
    fn compute(&mut self, positions: &[Vec3], triangles: &[[u32; 3]]) {
        self.cross.clear();
        self.cross.extend(triangles.iter().map(|t| {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            (b - a).cross(c - a)
        }));
        self.rcp.clear();
        self.rcp.extend(self.cross.iter().map(|c| c.dot(*c)));
        // `Vec3::normalize_or_zero`'s reciprocal, bit for bit (a correctly
        // rounded square root and division, in lanes).
        for r in &mut self.rcp {
            *r = 1.0 / r.sqrt();
        }
    }

    /// Face `j`'s normal and its direction (`normalize_or_zero`'s).
    #[inline]
    fn get(&self, j: usize) -> (Vec3, Vec3) {
        let (c, r) = (self.cross[j], self.rcp[j]);
        (
            c,
            if r.is_finite() && r > 0.0 {
                c * r
            } else {
                Vec3::ZERO
            },
        )
    }
}

impl<'a> Corners<'a> {
    /// Calls `f` with the triangle range of each block that has a corner in `r`.
    fn each_block(&self, r: &Range<usize>, mut f: impl FnMut(Range<usize>)) {
        let (lo, hi) = (r.start as u32, r.end as u32);
        for (b, &(s_lo, s_hi)) in self.spans.iter().enumerate() {
            if s_hi >= lo && s_lo < hi {
                f(b * BLOCK..((b + 1) * BLOCK).min(self.triangles.len()));
            }
        }
    }

    /// [`Corners::each`] for the triangles `block` only.
    #[inline]
    fn each_in(
        &self,
        r: &Range<usize>,
        block: Range<usize>,
        mut f: impl FnMut(usize, usize, usize),
    ) {
        let (lo, hi) = (r.start as u32, r.end as u32);
        for t in block {
            let w = welded(self.weld, &self.triangles[t]);
            for (k, &w) in w.iter().enumerate() {
                if w >= lo && w < hi {
                    f(t, k, (w - lo) as usize);
                }
            }
        }
    }

    fn new(triangles: &'a [[u32; 3]], weld: Option<&'a [u32]>) -> Self {
        let spans = triangles
            .par_chunks(BLOCK)
            .map(|block| {
                block
                    .iter()
                    .flat_map(|t| welded(weld, t))
                    .fold((u32::MAX, 0), |(lo, hi), i| (lo.min(i), hi.max(i)))
            })
            .collect();
        Corners {
            triangles,
            weld,
            spans,
        }
    }

    /// Calls `f(t, k, w - lo)` for every corner k of triangle t whose welded
    /// vertex w lies in `r`, in triangle order.
    fn each(&self, r: &Range<usize>, mut f: impl FnMut(usize, usize, usize)) {
        self.each_block(r, |block| self.each_in(r, block, &mut f));
    }
}

#[inline]
fn welded(weld: Option<&[u32]>, t: &[u32; 3]) -> [u32; 3] {
    match weld {
        Some(w) => t.map(|i| w[i as usize]),
        None => *t,
    }
}

/// The vertices cut into ranges summed by one task each: at most 65,536
/// (a task's scratch, 1 MiB, stays in cache) and a few per thread, none
/// shorter than 4,096 vertices.
fn vertex_ranges(n: usize) -> Vec<Range<usize>> {
    let pieces = (rayon::current_num_threads() * 4)
        .max(n.div_ceil(1 << 16))
        .clamp(1, n.div_ceil(4096).max(1));
    let len = n.div_ceil(pieces).max(1);
    (0..n).step_by(len).map(|s| s..(s + len).min(n)).collect()
}

/// For each vertex, the first vertex at a bit-identical position (itself if
/// none comes before it), or `None` when all positions differ.
fn weld(positions: &[Vec3]) -> Option<Vec<u32>> {
    let n = positions.len();
    if n < 2 {
        return None;
    }
    // A 64-bit hash of the position's bits (a folded multiply: one 128-bit
    // product mixes all 96 bits into both halves).
    let hash = |p: &Vec3| {
        let a = (p.x.to_bits() as u64 | (p.y.to_bits() as u64) << 32) ^ 0x243f_6a88_85a3_08d3;
        let b = p.z.to_bits() as u64 ^ 0x1319_8a2e_0370_7344;
        let m = a as u128 * (b | 1 << 63) as u128;
        let h = (m as u64) ^ ((m >> 64) as u64);
        h.wrapping_mul(0x9e37_79b9_7f4a_7c15)
    };
    // Up to 1,024 buckets, by the hash's top bits; each entry is the hash's
    // low 32 bits and the vertex.
    let bits = ((n / 8192).max(1).ilog2()).min(10);
    let buckets = 1usize << bits;
    let bucket = |h: u64| {
        if bits == 0 {
            0
        } else {
            (h >> (64 - bits)) as usize
        }
    };
    let chunk = n.div_ceil(rayon::current_num_threads() * 2).max(1 << 15);
    let counts: Vec<Vec<usize>> = positions
        .par_chunks(chunk)
        .map(|ps| {
            let mut c = vec![0usize; buckets];
            ps.iter().for_each(|p| c[bucket(hash(p))] += 1);
            c
        })
        .collect();
    // Each chunk's piece of each bucket: buckets in order, chunks in order
    // within a bucket, so a bucket lists its vertices in increasing order.
    let mut slots = vec![0u64; n];
    let mut pieces: Vec<Vec<&mut [u64]>> = (0..counts.len())
        .map(|_| Vec::with_capacity(buckets))
        .collect();
    let mut rest = &mut slots[..];
    for b in 0..buckets {
        for (c, count) in counts.iter().enumerate() {
            let (piece, tail) = rest.split_at_mut(count[b]);
            pieces[c].push(piece);
            rest = tail;
        }
    }
    positions
        .par_chunks(chunk)
        .zip(pieces)
        .enumerate()
        .for_each(|(c, (ps, mut pieces))| {
            let mut fill = vec![0usize; buckets];
            for (i, p) in ps.iter().enumerate() {
                let h = hash(p);
                let b = bucket(h);
                pieces[b][fill[b]] = (h & 0xffff_ffff) << 32 | (c * chunk + i) as u64;
                fill[b] += 1;
            }
        });
    let mut starts = vec![0usize; buckets + 1];
    for b in 0..buckets {
        starts[b + 1] = starts[b] + counts.iter().map(|c| c[b]).sum::<usize>();
    }
    let bucket_slices: Vec<&[u64]> = (0..buckets)
        .map(|b| &slots[starts[b]..starts[b + 1]])
        .collect();
    let bits_of = |v: u64| {
        positions[(v & 0xffff_ffff) as usize]
            .to_array()
            .map(f32::to_bits)
    };
    // Within a bucket (in cache), an open-addressed table by the low hash:
    // the first vertex of each position stays, a later one is its copy.
    let pairs: Vec<(u32, u32)> = bucket_slices
        .into_par_iter()
        .flat_map_iter(|entries| {
            let size = (2 * entries.len()).next_power_of_two().max(16);
            let mut table = vec![u64::MAX; size];
            let mut pairs = Vec::new();
            for &e in entries {
                let mut at = ((e >> 32) as usize).wrapping_mul(0x9e37_79b9) & (size - 1);
                loop {
                    let there = table[at];
                    if there == u64::MAX {
                        table[at] = e;
                        break;
                    }
                    if there >> 32 == e >> 32 && bits_of(there) == bits_of(e) {
                        pairs.push((e as u32, there as u32));
                        break;
                    }
                    at = (at + 1) & (size - 1);
                }
            }
            pairs
        })
        .collect();
    if pairs.is_empty() {
        return None;
    }
    let mut rep: Vec<u32> = (0..n as u32).collect();
    for (v, first) in pairs {
        rep[v as usize] = first;
    }
    Some(rep)
}

/// Drops the vertices no triangle uses (MeshBuilder never makes them),
/// keeping the others' order.
fn drop_unused_vertices(mesh: &mut Mesh) {
    let n = mesh.positions.len();
    let used: Vec<std::sync::atomic::AtomicBool> = (0..n)
        .into_par_iter()
        .map(|_| std::sync::atomic::AtomicBool::new(false))
        .collect();
    mesh.triangles.par_iter().for_each(|t| {
        for &i in t {
            used[i as usize].store(true, Ordering::Relaxed);
        }
    });
    let used: Vec<bool> = used.into_iter().map(|u| u.into_inner()).collect();
    if used.par_iter().all(|&u| u) {
        return;
    }
    let mut index = vec![u32::MAX; n];
    let mut next = 0u32;
    for (i, &u) in used.iter().enumerate() {
        if u {
            index[i] = next;
            next += 1;
        }
    }
    mesh.triangles
        .par_iter_mut()
        .for_each(|t| *t = t.map(|i| index[i as usize]));
    fn keep<T: Copy>(v: &mut Vec<T>, used: &[bool]) {
        if v.len() == used.len() {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                used[k - 1]
            });
            v.shrink_to_fit();
        }
    }
    keep(&mut mesh.positions, &used);
    keep(&mut mesh.normals, &used);
    keep(&mut mesh.uvs, &used);
    keep(&mut mesh.colors, &used);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each corner's position, normal, texture coordinate and colour, as bits.
    fn corners(mesh: &Mesh) -> Vec<[u32; 11]> {
        mesh.triangles
            .iter()
            .flatten()
            .map(|&v| {
                let v = v as usize;
                let mut c = [0u32; 11];
                let p = mesh.positions[v].to_array();
                let n = mesh.normals[v].to_array();
                let uv = mesh.uvs.get(v).map_or([0.0; 2], |t| t.to_array());
                let col = mesh.colors.get(v).map_or([0.0; 3], |c| c.to_array());
                for (o, x) in c.iter_mut().zip(p.iter().chain(&n).chain(&uv).chain(&col)) {
                    *o = x.to_bits();
                }
                c
            })
            .collect()
    }

    /// Builds `mesh` both ways and compares every corner, and the vertex count.
    fn same_as_by_corners(mesh: &IndexedTriangles, degrees: f32) -> Mesh {
        let (fast, source) = mesh.clone().build(degrees);
        let (reference, reference_source) = mesh.clone().into_builder().build_corners(degrees);
        assert_eq!(source, reference_source);
        assert_eq!(fast.triangles.len(), reference.triangles.len());
        assert_eq!(corners(&fast), corners(&reference), "{degrees}°");
        assert_eq!(
            fast.positions.len(),
            reference.positions.len(),
            "{degrees}°"
        );
        assert_eq!(fast.normals.len(), fast.positions.len());
        fast
    }

    fn indexed(mesh: &Mesh) -> IndexedTriangles {
        IndexedTriangles {
            positions: mesh.positions.clone(),
            triangles: mesh.triangles.clone(),
            ..Default::default()
        }
    }

    /// A UV sphere (its seam column repeats the first bit for bit) whose
    /// vertices are moved in and out, so some are creased at a given angle.
    fn bumpy_sphere(slices: u32) -> Mesh {
        let mut sphere = Mesh::uv_sphere(Vec3::ZERO, 1.0, slices);
        let mut state = 12345u32;
        let n = sphere.positions.len();
        for i in 0..n {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            let scale = 1.0 + (state >> 8) as f32 / (1 << 24) as f32 * 0.3;
            // The seam copies keep the bits of the vertex they repeat.
            let column = i % (slices as usize + 1);
            sphere.positions[i] = if column == slices as usize {
                sphere.positions[i - slices as usize]
            } else {
                sphere.positions[i] * scale
            };
        }
        sphere
    }

    #[test]
    fn every_corner_is_the_corner_builders_bit_for_bit() {
        let sphere = bumpy_sphere(48);
        let used = sphere
            .triangles
            .iter()
            .flatten()
            .collect::<std::collections::HashSet<_>>()
            .len();
        let mut creased = 0;
        for degrees in [0.5f32, 5.0, 20.0, 45.0, 60.0, 89.0, 120.0, 170.0, 179.9] {
            let fast = same_as_by_corners(&indexed(&sphere), degrees);
            creased += (fast.positions.len() > used) as u32;
        }
        // Some angles split vertices, others leave every vertex smooth.
        assert!((2..9).contains(&creased), "{creased}");
    }

    #[test]
    fn a_triangle_soup_is_welded_as_the_corner_builder_welds_it() {
        // Every triangle with vertices of its own: only the weld joins them.
        let sphere = bumpy_sphere(32);
        let positions: Vec<Vec3> = sphere
            .triangles
            .iter()
            .flatten()
            .map(|&v| sphere.positions[v as usize])
            .collect();
        let soup = IndexedTriangles {
            triangles: (0..positions.len() as u32 / 3)
                .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
                .collect(),
            positions,
            ..Default::default()
        };
        assert!(weld(&soup.positions).is_some());
        for degrees in [30.0, 60.0, 150.0] {
            let fast = same_as_by_corners(&soup, degrees);
            // Smooth: neighbouring corners share a normal although not a vertex.
            let v0 = fast.triangles[fast.triangles.len() / 2][0] as usize;
            let n0 = fast.normals[v0];
            let mut shared = fast
                .triangles
                .iter()
                .flatten()
                .filter(|&&v| fast.positions[v as usize] == fast.positions[v0]);
            assert!(shared.clone().count() > 1);
            if degrees > 100.0 {
                assert!(shared.all(|&v| fast.normals[v as usize] == n0));
            }
        }
    }

    #[test]
    fn cube_corners_unused_vertices_degenerate_faces_and_attributes() {
        let mut positions: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        // Two vertices no face uses, one at a cube corner's very position.
        positions.push(Vec3::splat(7.0));
        positions.push(Vec3::ONE);
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let mut triangles: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        // A face of no area, and one with a vertex twice.
        triangles.push([0, 1, 1]);
        triangles.push([2, 2, 2]);
        let n = positions.len();
        let cube = IndexedTriangles {
            uvs: (0..n).map(|i| Vec2::new(i as f32 / 10.0, 0.5)).collect(),
            colors: (0..n).map(|i| Rgb::splat(i as f32)).collect(),
            positions,
            triangles,
            ..Default::default()
        };
        for degrees in [30.0, 60.0, 100.0] {
            let fast = same_as_by_corners(&cube, degrees);
            assert!(
                fast.normals
                    .iter()
                    .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-5)
            );
            assert!(!fast.positions.contains(&Vec3::splat(7.0)));
        }
        // The file's own normals (one of them not unit length).
        let mut with_normals = cube.clone();
        with_normals.normals = with_normals
            .positions
            .iter()
            .map(|p| *p - Vec3::splat(0.5))
            .collect();
        with_normals.normals[9] = Vec3::splat(3.0);
        same_as_by_corners(&with_normals, 60.0);
        // One that cannot be normalised: the corner builder's fallback.
        with_normals.normals[3] = Vec3::ZERO;
        same_as_by_corners(&with_normals, 60.0);
    }

    #[test]
    fn a_large_mesh_in_shuffled_order_gets_the_same_normals() {
        // Some 130k triangles (more than a block, many vertex ranges), their
        // order shuffled so that blocks span the whole mesh.
        let mut sphere = bumpy_sphere(256);
        let mut state = 99u64;
        for i in (1..sphere.triangles.len()).rev() {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            sphere.triangles.swap(i, (state >> 33) as usize % (i + 1));
        }
        for degrees in [10.0, 60.0] {
            same_as_by_corners(&indexed(&sphere), degrees);
        }
    }

    #[test]
    fn weld_finds_every_bit_identical_position_and_only_those() {
        let mut positions: Vec<Vec3> = (0..20_000)
            .map(|i| Vec3::new(i as f32, (i % 7) as f32, 0.5))
            .collect();
        assert_eq!(weld(&positions), None);
        positions[17_000] = positions[3];
        positions[19_999] = positions[3];
        positions[5] = Vec3::new(-0.0, 5.0, 0.5);
        positions[6] = Vec3::new(0.0, 5.0, 0.5);
        let rep = weld(&positions).unwrap();
        for (i, &r) in rep.iter().enumerate() {
            let expected = match i {
                17_000 | 19_999 => 3,
                _ => i as u32,
            };
            assert_eq!(r, expected, "vertex {i}");
        }
    }
}
