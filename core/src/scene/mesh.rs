//! Triangle meshes, and the one place where polygons become triangles and
//! missing normals are computed.
//!
//! Loaders feed polygons into a [`MeshBuilder`]; [`MeshBuilder::build`] cuts
//! them into triangles (`triangulate`: a fan if convex, else ear clipping), unifies corners into vertices, and computes
//! area-weighted vertex normals where the file has none: faces meet smoothly
//! across an edge when they share a smoothing group (if the file has smoothing
//! groups) or, otherwise, when their normals differ by less than the crease
//! angle, so a cube stays sharp and a sphere smooth.

use super::indexed::IndexedTriangles;
use super::triangulate;
use crate::math::{Aabb, Rgb, Transform};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::f32::consts::PI;

/// An indexed triangle mesh in world space, with one unit normal per vertex.
///
/// # Guarantees
/// `positions.len() == normals.len()`; `uvs` and `colors` are empty or as
/// long as `positions`; every index is in range, and `polygons` is empty or
/// has one entry per triangle.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Vertex normals, unit length.
    pub normals: Vec<Vec3>,
    /// Counter-clockwise (front) vertex index triples.
    pub triangles: Vec<[u32; 3]>,
    /// The polygon each triangle was cut from, for flat shading of polygons;
    /// empty when every polygon is a triangle.
    pub polygons: Vec<u32>,
    /// Texture coordinates per vertex, (0, 0) the top-left of an image; empty if none.
    pub uvs: Vec<Vec2>,
    /// Linear vertex colours, which multiply the material colour; empty if none.
    pub colors: Vec<Rgb>,
}

/// Where a mesh's vertex normals came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NormalSource {
    /// Every corner had a normal in the file.
    File,
    /// Computed from the faces, by smoothing group.
    SmoothingGroups,
    /// Computed from the faces with a crease angle.
    CreaseAngle,
}

const NO_NORMAL: u32 = u32::MAX;

/// Collects polygons and builds a [`Mesh`].
#[derive(Clone, Debug, Default)]
pub struct MeshBuilder {
    /// Positions referred to by corners.
    pub positions: Vec<Vec3>,
    /// Normals referred to by corners (from the file).
    pub normals: Vec<Vec3>,
    /// Texture coordinates referred to by corners, (0, 0) the top-left of an image.
    pub uvs: Vec<Vec2>,
    /// Linear vertex colours, one per position, or empty.
    pub colors: Vec<Rgb>,
    corner_position: Vec<u32>,
    corner_normal: Vec<u32>,
    /// Per corner, or empty while no corner has texture coordinates.
    corner_uv: Vec<u32>,
    polygon_start: Vec<u32>,
    polygon_smoothing: Vec<u32>,
    has_smoothing: bool,
    /// Per face, the polygon it belongs to, when faces are triangles already
    /// cut from polygons ([`MeshBuilder::add_triangle_of_polygon`]); else empty.
    face_polygon: Vec<u32>,
    /// With `face_polygon`: whether every polygon was a triangle.
    all_triangles: bool,
}

impl MeshBuilder {
    /// An empty builder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a polygon of at least three corners, each a position index and an
    /// optional normal index, in smoothing group `smoothing` (0 = none; any
    /// non-zero group makes the builder honour smoothing groups).
    ///
    /// Indices must be in range of `positions` and `normals` (loaders check).
    pub fn add_polygon(
        &mut self,
        corners: impl IntoIterator<Item = (u32, Option<u32>)>,
        smoothing: u32,
    ) {
        self.add_textured_polygon(corners.into_iter().map(|(p, n)| (p, n, None)), smoothing);
    }

    /// [`MeshBuilder::add_polygon`] with a texture-coordinate index per corner
    /// (into `uvs`; a corner without one gets (0, 0) when others have them).
    pub fn add_textured_polygon(
        &mut self,
        corners: impl IntoIterator<Item = (u32, Option<u32>, Option<u32>)>,
        smoothing: u32,
    ) {
        self.polygon_start.push(self.corner_position.len() as u32);
        for (p, n, t) in corners {
            debug_assert!((p as usize) < self.positions.len());
            self.corner_position.push(p);
            self.corner_normal.push(n.unwrap_or(NO_NORMAL));
            if let Some(t) = t {
                debug_assert!((t as usize) < self.uvs.len());
                if self.corner_uv.is_empty() {
                    self.corner_uv = vec![NO_NORMAL; self.corner_position.len() - 1];
                }
                self.corner_uv.push(t);
            } else if !self.corner_uv.is_empty() {
                self.corner_uv.push(NO_NORMAL);
            }
        }
        self.polygon_smoothing.push(smoothing);
        self.has_smoothing |= smoothing != 0;
    }

    /// Adds a triangle that a loader already cut from polygon `polygon`, so
    /// that flat shading still shades the whole polygon as one.
    pub fn add_triangle_of_polygon(
        &mut self,
        corners: [(u32, Option<u32>, Option<u32>); 3],
        smoothing: u32,
        polygon: u32,
    ) {
        if self.face_polygon.len() < self.polygon_start.len() {
            self.face_polygon = (0..self.polygon_start.len() as u32).collect();
        }
        self.add_textured_polygon(corners, smoothing);
        self.face_polygon.push(polygon);
    }

    /// With [`MeshBuilder::add_triangle_of_polygon`]: say whether every
    /// polygon was a triangle (then the mesh keeps no polygon numbers).
    pub fn polygons_are_triangles(&mut self, all: bool) {
        self.all_triangles = all;
    }

    /// Honours smoothing groups even if every polygon is in group 0 (the file
    /// said `s off`): such polygons are then flat, whatever the crease angle.
    pub fn honour_smoothing_groups(&mut self) {
        self.has_smoothing = true;
    }

    /// The number of polygons added.
    pub fn polygon_count(&self) -> usize {
        self.polygon_start.len()
    }

    /// Cuts the polygons into triangles (a fan if convex, else ear clipping:
    /// `scene::triangulate`) and computes missing normals with the given
    /// crease angle (degrees) unless the file has smoothing groups.
    pub fn build(self, crease_angle_degrees: f32) -> (Mesh, NormalSource) {
        if self.is_indexed() {
            self.into_indexed().build(crease_angle_degrees)
        } else {
            self.build_corners(crease_angle_degrees)
        }
    }

    /// Whether the polygons are an [`IndexedTriangles`] already: triangles
    /// only, no smoothing groups, and each corner's normal and texture
    /// coordinate (if any) those of its position.
    fn is_indexed(&self) -> bool {
        let n = self.positions.len();
        let same = |corner: &[u32], len: usize| {
            len == n && corner.len() == self.corner_position.len() && corner == self.corner_position
        };
        let normals_ok = self.corner_normal.iter().all(|&c| c == NO_NORMAL)
            || same(&self.corner_normal, self.normals.len());
        let uvs_ok = self.corner_uv.is_empty() || same(&self.corner_uv, self.uvs.len());
        !self.has_smoothing
            && self.face_polygon.is_empty()
            && self.corner_position.len() == 3 * self.polygon_start.len()
            && normals_ok
            && uvs_ok
    }

    /// The [`IndexedTriangles`] of polygons that [`is_indexed`](Self::is_indexed).
    fn into_indexed(self) -> IndexedTriangles {
        let with_normals = !self.corner_normal.is_empty() && self.corner_normal[0] != NO_NORMAL;
        let with_uvs = !self.corner_uv.is_empty();
        IndexedTriangles {
            triangles: self
                .corner_position
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            positions: self.positions,
            normals: if with_normals {
                self.normals
            } else {
                Vec::new()
            },
            uvs: if with_uvs { self.uvs } else { Vec::new() },
            colors: self.colors,
        }
    }

    /// [`MeshBuilder::build`] by corners: any polygons, smoothing groups and
    /// attributes indexed apart (the way of OBJ files); also the reference
    /// the indexed path is tested against.
    pub(super) fn build_corners(mut self, crease_angle_degrees: f32) -> (Mesh, NormalSource) {
        let n_poly = self.polygon_start.len();
        let corner_end = |i: usize| {
            if i + 1 < n_poly {
                self.polygon_start[i + 1] as usize
            } else {
                self.corner_position.len()
            }
        };
        // Triangles as corner-index triples.
        let mut tri_corners: Vec<[u32; 3]> =
            Vec::with_capacity(self.corner_position.len().saturating_sub(2 * n_poly));
        let mut tri_polygon: Vec<u32> = Vec::with_capacity(tri_corners.capacity());
        let mut any_polygon = false;
        let mut scratch = triangulate::Scratch::default();
        let mut corner_points = Vec::new();
        let mut local = Vec::new();
        for p in 0..n_poly {
            let start = self.polygon_start[p] as usize;
            let end = corner_end(p);
            any_polygon |= end - start > 3;
            if end - start == 3 {
                tri_corners.push([start as u32, start as u32 + 1, start as u32 + 2]);
                tri_polygon.push(self.face_polygon.get(p).copied().unwrap_or(p as u32));
                continue;
            }
            corner_points.clear();
            corner_points.extend(
                self.corner_position[start..end]
                    .iter()
                    .map(|&i| self.positions[i as usize]),
            );
            local.clear();
            triangulate::triangulate(&corner_points, &mut scratch, &mut local);
            for t in &local {
                tri_corners.push(t.map(|k| start as u32 + k));
                tri_polygon.push(p as u32);
            }
        }
        let all_have_normals =
            self.corner_normal.iter().all(|&n| n != NO_NORMAL) && !self.corner_normal.is_empty();
        // What is not needed any more goes now: at 10M triangles each of
        // these is 40 to 120 MB.
        let keep_polygons = any_polygon || (!self.face_polygon.is_empty() && !self.all_triangles);
        drop(std::mem::take(&mut self.polygon_start));
        drop(std::mem::take(&mut self.face_polygon));
        if !all_have_normals {
            drop(std::mem::take(&mut self.corner_normal));
        }

        let (corner_normal_vec, source): (Vec<Vec3>, NormalSource) = if all_have_normals {
            let fallback = face_normals(&self.positions, &self.corner_position, &tri_corners);
            let mut out = vec![Vec3::ZERO; self.corner_position.len()];
            for (t, tc) in tri_corners.iter().enumerate() {
                for &c in tc {
                    let n = self.normals[self.corner_normal[c as usize] as usize];
                    out[c as usize] = n
                        .try_normalize()
                        .unwrap_or(fallback[t].try_normalize().unwrap_or(Vec3::Y));
                }
            }
            (out, NormalSource::File)
        } else {
            let source = if self.has_smoothing {
                NormalSource::SmoothingGroups
            } else {
                NormalSource::CreaseAngle
            };
            let tri_smoothing: Vec<u32> = tri_polygon
                .iter()
                .map(|&p| self.polygon_smoothing[p as usize])
                .collect();
            let normals = computed_corner_normals(
                &self.positions,
                &self.corner_position,
                &tri_corners,
                match source {
                    NormalSource::SmoothingGroups => Smoothing::Groups(&tri_smoothing),
                    _ => Smoothing::Crease(crease_angle_degrees.to_radians().cos()),
                },
            );
            (normals, source)
        };

        // Unify corners into vertices: same position index, same normal bits
        // and same texture coordinates.
        let with_uv = !self.corner_uv.is_empty();
        let with_color = self.colors.len() == self.positions.len() && !self.colors.is_empty();
        let corner_uv = |c: usize| -> Vec2 {
            match self.corner_uv.get(c) {
                Some(&t) if t != NO_NORMAL => self.uvs[t as usize],
                _ => Vec2::ZERO,
            }
        };
        let mut head = vec![u32::MAX; self.positions.len()];
        let mut next: Vec<u32> = Vec::new();
        let mut positions = Vec::new();
        let mut normals = Vec::new();
        let mut uvs: Vec<Vec2> = Vec::new();
        let mut colors: Vec<Rgb> = Vec::new();
        let mut corner_vertex = vec![0u32; self.corner_position.len()];
        for c in 0..self.corner_position.len() {
            let p = self.corner_position[c];
            let n = corner_normal_vec[c];
            let uv = if with_uv { corner_uv(c) } else { Vec2::ZERO };
            let mut v = head[p as usize];
            while v != u32::MAX && (normals[v as usize] != n || (with_uv && uvs[v as usize] != uv))
            {
                v = next[v as usize];
            }
            if v == u32::MAX {
                v = positions.len() as u32;
                positions.push(self.positions[p as usize]);
                normals.push(n);
                if with_uv {
                    uvs.push(uv);
                }
                if with_color {
                    colors.push(self.colors[p as usize]);
                }
                next.push(head[p as usize]);
                head[p as usize] = v;
            }
            corner_vertex[c] = v;
        }
        let triangles = tri_corners
            .iter()
            .map(|t| {
                [
                    corner_vertex[t[0] as usize],
                    corner_vertex[t[1] as usize],
                    corner_vertex[t[2] as usize],
                ]
            })
            .collect();
        let mesh = Mesh {
            positions,
            normals,
            triangles,
            polygons: if keep_polygons {
                tri_polygon
            } else {
                Vec::new()
            },
            uvs,
            colors,
        };
        (mesh, source)
    }
}

enum Smoothing<'a> {
    Groups(&'a [u32]),
    Crease(f32),
}

/// Unnormalised face normals `(p1 − p0) × (p2 − p0)` (length = twice the area).
fn face_normals(positions: &[Vec3], corner_position: &[u32], tris: &[[u32; 3]]) -> Vec<Vec3> {
    tris.par_iter()
        .map(|t| {
            let p = |k: usize| positions[corner_position[t[k] as usize] as usize];
            (p(1) - p(0)).cross(p(2) - p(0))
        })
        .collect()
}

fn computed_corner_normals(
    positions: &[Vec3],
    corner_position: &[u32],
    tris: &[[u32; 3]],
    smoothing: Smoothing,
) -> Vec<Vec3> {
    corner_normals_of_fans(positions, corner_position, tris, smoothing, true)
}

/// [`computed_corner_normals`]; `smooth_vertices` off tests every pair of
/// faces at every vertex (the reference the shortcut is tested against).
fn corner_normals_of_fans(
    positions: &[Vec3],
    corner_position: &[u32],
    tris: &[[u32; 3]],
    smoothing: Smoothing,
    smooth_vertices: bool,
) -> Vec<Vec3> {
    // Weld bit-identical positions so that duplicated seam vertices still share normals.
    let mut weld_of: HashMap<[u32; 3], u32, foldhash::fast::FixedState> =
        HashMap::with_capacity_and_hasher(positions.len(), Default::default());
    let welded: Vec<u32> = positions
        .iter()
        .map(|p| {
            let key = [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
            let next = weld_of.len() as u32;
            *weld_of.entry(key).or_insert(next)
        })
        .collect();
    let n_weld = weld_of.len();
    drop(weld_of);

    let cross = face_normals(positions, corner_position, tris);
    let unit: Vec<Vec3> = cross.par_iter().map(|c| c.normalize_or_zero()).collect();

    // Compressed adjacency: welded vertex -> triangles.
    let mut start = vec![0u32; n_weld + 1];
    for t in tris {
        for &c in t {
            start[welded[corner_position[c as usize] as usize] as usize + 1] += 1;
        }
    }
    for i in 0..n_weld {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut adjacent = vec![0u32; start[n_weld] as usize];
    for (ti, t) in tris.iter().enumerate() {
        for &c in t {
            let w = welded[corner_position[c as usize] as usize] as usize;
            adjacent[fill[w] as usize] = ti as u32;
            fill[w] += 1;
        }
    }

    // A vertex whose faces all lie within half the crease angle (less a
    // margin for rounding) of their mean direction is smooth: every pair of
    // its faces joins, so each of its corners gets the sum of all its faces,
    // added in the same order as below — computed once per vertex, not once
    // per corner with a test per pair.
    let smooth_fan: Vec<Option<Vec3>> = match smoothing {
        Smoothing::Crease(cos_max) if smooth_vertices && (-0.9998..0.99985).contains(&cos_max) => {
            let half = (cos_max as f64).acos() / 2.0 - 1e-3;
            let threshold = half.cos() as f32;
            (0..n_weld)
                .into_par_iter()
                .map(|w| {
                    let fan = &adjacent[start[w] as usize..start[w + 1] as usize];
                    let mean = fan
                        .iter()
                        .map(|&g| unit[g as usize])
                        .sum::<Vec3>()
                        .normalize_or_zero();
                    let smooth = fan.iter().all(|&g| unit[g as usize].dot(mean) >= threshold);
                    smooth.then(|| {
                        let mut sum = Vec3::ZERO;
                        for &g in fan {
                            sum += cross[g as usize];
                        }
                        sum
                    })
                })
                .collect()
        }
        _ => Vec::new(),
    };

    let normals_of = |ti: usize| {
        let t = &tris[ti];
        let mut normals = [Vec3::ZERO; 3];
        for k in 0..3 {
            let w = welded[corner_position[t[k] as usize] as usize] as usize;
            let neighbours = &adjacent[start[w] as usize..start[w + 1] as usize];
            let sum = match smooth_fan.get(w) {
                Some(&Some(sum)) => sum,
                _ => {
                    let mut sum = Vec3::ZERO;
                    for &g in neighbours {
                        let joins = g as usize == ti
                            || match smoothing {
                                Smoothing::Groups(sg) => sg[ti] != 0 && sg[g as usize] == sg[ti],
                                Smoothing::Crease(cos_max) => {
                                    unit[ti].dot(unit[g as usize]) >= cos_max
                                }
                            };
                        if joins {
                            sum += cross[g as usize];
                        }
                    }
                    sum
                }
            };
            normals[k] = sum
                .try_normalize()
                .or_else(|| {
                    neighbours
                        .iter()
                        .map(|&g| cross[g as usize])
                        .sum::<Vec3>()
                        .try_normalize()
                })
                .unwrap_or(Vec3::Y);
        }
        normals
    };
    let mut out = vec![Vec3::ZERO; corner_position.len()];
    // Triangle t made of corners 3t, 3t + 1, 3t + 2 (no polygon was cut):
    // its normals go straight to their place.
    let in_order = 3 * tris.len() == out.len()
        && tris.par_iter().enumerate().all(|(t, c)| {
            let t = 3 * t as u32;
            *c == [t, t + 1, t + 2]
        });
    if in_order {
        out.par_chunks_mut(3)
            .enumerate()
            .for_each(|(t, o)| o.copy_from_slice(&normals_of(t)));
        return out;
    }
    // Otherwise a corner may be in several triangles of a fan: the last wins.
    let per_tri: Vec<[Vec3; 3]> = (0..tris.len()).into_par_iter().map(normals_of).collect();
    for (t, n) in tris.iter().zip(per_tri) {
        for k in 0..3 {
            out[t[k] as usize] = n[k];
        }
    }
    out
}

impl Mesh {
    /// Whether f32 is too coarse where the mesh lies for the size of its
    /// triangles: `Some((reach, step, edge))` when the step of f32 at the
    /// farthest vertex from (0, 0, 0) (`reach`) is more than a thousandth of
    /// the median edge of up to 1,024 triangles spread over the mesh (its
    /// vertices are then visibly moved). Scenes are stored relative to their
    /// eye and far mesh files relative to their first vertex, so this is
    /// what even that cannot help: a mesh whose parts lie too far apart.
    pub fn precision_loss(&self) -> Option<(f32, f32, f32)> {
        if self.triangles.is_empty() {
            return None;
        }
        let reach = self
            .positions
            .par_iter()
            .map(|p| p.abs().max_element())
            .reduce(|| 0.0, f32::max);
        let step = ulp(reach);
        let every = (self.triangles.len() / 1024).max(1);
        let mut edges: Vec<f32> = self
            .triangles
            .iter()
            .step_by(every)
            .flat_map(|t| {
                let p = t.map(|i| self.positions[i as usize]);
                [
                    p[0].distance(p[1]),
                    p[1].distance(p[2]),
                    p[2].distance(p[0]),
                ]
            })
            .filter(|e| e.is_finite() && *e > 0.0)
            .collect();
        if edges.is_empty() {
            return None;
        }
        let mid = edges.len() / 2;
        let edge = *edges.select_nth_unstable_by(mid, f32::total_cmp).1;
        (reach.is_finite() && step > 1e-3 * edge).then_some((reach, step, edge))
    }

    /// The bytes its arrays hold (their capacity), for the memory estimate.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        self.positions.capacity() * size_of::<Vec3>()
            + self.normals.capacity() * size_of::<Vec3>()
            + self.triangles.capacity() * size_of::<[u32; 3]>()
            + self.polygons.capacity() * size_of::<u32>()
            + self.uvs.capacity() * size_of::<Vec2>()
            + self.colors.capacity() * size_of::<Rgb>()
    }

    /// The bounding box of all vertices.
    pub fn bounds(&self) -> Aabb {
        self.positions.iter().fold(Aabb::EMPTY, |b, &p| b.grow(p))
    }

    /// Moves the mesh by `transform` (positions, normals, and the winding when
    /// the transform mirrors).
    pub fn transform(&mut self, transform: &Transform) {
        if transform.is_identity() {
            return;
        }
        let m = transform.to_world_from_object();
        let n = transform.to_normal_matrix();
        self.positions
            .par_iter_mut()
            .for_each(|p| *p = m.transform_point3(*p));
        self.normals
            .par_iter_mut()
            .for_each(|v| *v = (n * *v).try_normalize().unwrap_or(Vec3::Y));
        if m.determinant() < 0.0 {
            self.triangles.par_iter_mut().for_each(|t| t.swap(1, 2));
        }
    }

    /// A UV sphere with `slices` around the y axis and `slices / 2` stacks
    /// (at least 6), vertices at `radius` from `center`, exact normals,
    /// counter-clockwise seen from outside. Each quad of the grid (a triangle
    /// at the poles) is one polygon, so flat shading colours quads.
    ///
    pub fn uv_sphere(center: Vec3, radius: f32, slices: u32) -> Mesh {
        let slices = slices.max(3);
        let stacks = (slices / 2).max(6);
        // Exactly as long as they will be (the memory estimate counts them so).
        let vertices = ((stacks + 1) * (slices + 1)) as usize;
        let triangles = (2 * slices * (stacks - 1)) as usize;
        let mut mesh = Mesh {
            positions: Vec::with_capacity(vertices),
            normals: Vec::with_capacity(vertices),
            triangles: Vec::with_capacity(triangles),
            polygons: Vec::with_capacity(triangles),
            ..Mesh::default()
        };
        for i in 0..=stacks {
            let theta = PI * i as f32 / stacks as f32;
            for j in 0..=slices {
                // The seam column repeats the first (φ = 0, not 2π) bit for bit.
                let phi = 2.0 * PI * (j % slices) as f32 / slices as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                );
                mesh.positions.push(center + radius * n);
                mesh.normals.push(n);
            }
        }
        let row = slices + 1;
        for i in 0..stacks {
            for j in 0..slices {
                let a = i * row + j;
                let (b, c, d) = (a + 1, a + row, a + row + 1);
                let polygon = i * slices + j;
                if i != 0 {
                    mesh.triangles.push([a, c, b]);
                    mesh.polygons.push(polygon);
                }
                if i != stacks - 1 {
                    mesh.triangles.push([b, c, d]);
                    mesh.polygons.push(polygon);
                }
            }
        }
        mesh.orient_outwards(|p| p - center);
        mesh
    }

    /// Makes every triangle counter-clockwise seen from the side that
    /// `outward(centroid)` points to.
    pub fn orient_outwards(&mut self, outward: impl Fn(Vec3) -> Vec3) {
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.triangle_positions(t);
            if (b - a).cross(c - a).dot(outward((a + b + c) / 3.0)) < 0.0 {
                self.triangles[t].swap(1, 2);
            }
        }
    }

    /// The three corner positions of triangle `t`.
    #[inline]
    pub fn triangle_positions(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [
            self.positions[a as usize],
            self.positions[b as usize],
            self.positions[c as usize],
        ]
    }

    /// For each triangle, the point and unit normal at which flat shading
    /// evaluates the model: the area-weighted centroid and the normal of the
    /// polygon the triangle belongs to, so a flat quad is one colour.
    pub fn flat_anchors(&self) -> Vec<(Vec3, Vec3)> {
        let tri_data = |t: usize| {
            let [a, b, c] = self.triangle_positions(t);
            let cross = (b - a).cross(c - a);
            (cross, (a + b + c) / 3.0)
        };
        if self.polygons.is_empty() {
            return (0..self.triangles.len())
                .into_par_iter()
                .map(|t| {
                    let (cross, centroid) = tri_data(t);
                    (centroid, cross.try_normalize().unwrap_or(Vec3::Y))
                })
                .collect();
        }
        let n_poly = self
            .polygons
            .iter()
            .copied()
            .max()
            .map_or(0, |m| m as usize + 1);
        let mut acc = vec![(Vec3::ZERO, Vec3::ZERO, 0.0f32, Vec3::ZERO, 0u32); n_poly];
        for t in 0..self.triangles.len() {
            let (cross, centroid) = tri_data(t);
            let area = cross.length();
            let a = &mut acc[self.polygons[t] as usize];
            a.0 += cross;
            a.1 += centroid * area;
            a.2 += area;
            a.3 += centroid;
            a.4 += 1;
        }
        self.polygons
            .iter()
            .map(|&p| {
                let (cross, weighted, area, plain, count) = acc[p as usize];
                let centroid = if area > 0.0 {
                    weighted / area
                } else {
                    plain / count as f32
                };
                (centroid, cross.try_normalize().unwrap_or(Vec3::Y))
            })
            .collect()
    }
}

/// The distance from `x` to the next larger f32 (the step of f32 there).
pub fn ulp(x: f32) -> f32 {
    let x = x.abs();
    if !x.is_finite() {
        return f32::INFINITY;
    }
    f32::from_bits(x.to_bits() + 1) - x
}

#[cfg(test)]
mod tests {
    #[test]
    fn smooth_vertices_get_the_normals_of_the_pairwise_test_bit_for_bit() {
        // A bumpy sphere (smooth vertices and creased ones) at several crease angles.
        let mut sphere = Mesh::uv_sphere(glam::Vec3::ZERO, 1.0, 48);
        let mut state = 12345u32;
        for p in &mut sphere.positions {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            *p *= 1.0 + (state >> 8) as f32 / (1 << 24) as f32 * 0.3;
        }
        let corners: Vec<u32> = sphere.triangles.iter().flatten().copied().collect();
        let tris: Vec<[u32; 3]> = (0..sphere.triangles.len() as u32)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect();
        let mut shortcuts = 0;
        for degrees in [5.0f32, 20.0, 45.0, 60.0, 89.0, 120.0, 170.0] {
            let cos = degrees.to_radians().cos();
            let fast = corner_normals_of_fans(
                &sphere.positions,
                &corners,
                &tris,
                Smoothing::Crease(cos),
                true,
            );
            let exact = corner_normals_of_fans(
                &sphere.positions,
                &corners,
                &tris,
                Smoothing::Crease(cos),
                false,
            );
            let bits = |v: &[Vec3]| {
                v.iter()
                    .map(|n| n.to_array().map(f32::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&fast), bits(&exact), "{degrees}°");
            // Some vertices are creased at the small angles, all smooth at the large.
            let distinct = |v: &[Vec3]| {
                v.iter()
                    .map(|n| n.to_array().map(f32::to_bits))
                    .collect::<std::collections::HashSet<_>>()
                    .len()
            };
            shortcuts += (distinct(&fast) < corners.len()) as u32;
        }
        assert!(shortcuts >= 5);
    }

    use super::*;

    /// A unit cube of six quads, no normals.
    fn cube() -> MeshBuilder {
        let mut b = MeshBuilder::new();
        for i in 0..8 {
            b.positions.push(Vec3::new(
                (i & 1) as f32,
                ((i >> 1) & 1) as f32,
                ((i >> 2) & 1) as f32,
            ));
        }
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        for q in quads {
            b.add_polygon(q.iter().map(|&i| (i, None)), 0);
        }
        b
    }

    #[test]
    fn cube_stays_sharp_with_crease_angle() {
        let (mesh, source) = cube().build(60.0);
        assert_eq!(source, NormalSource::CreaseAngle);
        assert_eq!(mesh.triangles.len(), 12);
        // Every corner of every face carries that face's normal: 24 vertices.
        assert_eq!(mesh.positions.len(), 24);
        for t in 0..12 {
            let [a, b, c] = mesh.triangle_positions(t);
            let face = (b - a).cross(c - a).normalize();
            for &v in &mesh.triangles[t] {
                assert!(mesh.normals[v as usize].distance(face) < 1e-6);
            }
        }
    }

    #[test]
    fn cube_is_smooth_beyond_the_crease_angle() {
        let (mesh, _) = cube().build(100.0);
        assert_eq!(mesh.positions.len(), 8);
        // A corner normal points along the diagonal.
        let n = mesh.normals[mesh.positions.iter().position(|p| *p == Vec3::ONE).unwrap()];
        assert!(n.distance(Vec3::ONE.normalize()) < 1e-6);
    }

    #[test]
    fn smoothing_groups_override_crease_angle() {
        let mut b = cube();
        b.polygon_smoothing.iter_mut().for_each(|s| *s = 1);
        b.has_smoothing = true;
        let (mesh, source) = b.build(10.0);
        assert_eq!(source, NormalSource::SmoothingGroups);
        assert_eq!(mesh.positions.len(), 8);
    }

    #[test]
    fn quad_flat_anchor_is_shared() {
        let (mesh, _) = cube().build(60.0);
        let anchors = mesh.flat_anchors();
        assert_eq!(anchors[0], anchors[1]);
        assert!(anchors[0].0.distance(Vec3::new(0.5, 0.5, 0.0)) < 1e-6);
        assert!(anchors[0].1.distance(-Vec3::Z) < 1e-6);
    }

    #[test]
    fn degenerate_triangle_gets_a_finite_normal() {
        let mut b = MeshBuilder::new();
        b.positions = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        b.add_polygon([(0, None), (1, None), (2, None)], 0);
        let (mesh, _) = b.build(60.0);
        assert!(
            mesh.normals
                .iter()
                .all(|n| n.is_finite() && (n.length() - 1.0).abs() < 1e-5)
        );
    }
}
