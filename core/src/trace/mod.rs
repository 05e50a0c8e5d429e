//! The ray tracer: primary rays through the same sample positions as the
//! rasterizer, closest hits through a BVH over all triangles (and one over the
//! spheres; planes are tested directly), shadow rays, and perfect-mirror
//! recursion.
//!
//! Every hit is reduced to a [`SurfaceSample`] and lit by
//! [`shade_terms`]; shadows enter through [`Visibility`], answered
//! here with shadow rays. Shading methods map as follows: `phong` and
//! `gouraud` use the interpolated vertex normal at the hit (a ray tracer has
//! no vertices to light, so Gouraud cannot be reproduced per hit), `flat` uses
//! the triangle's face normal. Spheres and planes always use their exact
//! normal. Mirror reflection adds `k_r · I(reflected ray)`; depth cueing
//! applies once, to the sum at the primary hit, with its view depth.
//!
//! Pixels are independent, so the image is the same for any thread count.

mod batch;
pub(crate) mod bvh;

use crate::Progress;
use crate::film::{Film, sample_offsets};
use crate::illumination::{
    AlwaysVisible, BounceRecord, HitRecord, LightSample, Lighting, SampleRecord, SurfaceSample,
    TermContributions, TermSample, Visibility, ambient_at, reflect, shade_terms,
    shade_terms_observed,
};
use crate::math::{Aabb, Ray, Rgb};
use crate::scene::{
    Material, Mesh, Scene, Shading, Shape, ShapeHit, SurfaceGeometry, TriangleRanges, View,
};
use crate::wide::boxes4::RayBoxes;
use crate::wide::packet::{Frustum, PACKET, Rays8};
use crate::wide::tri4::Tri4;
use bvh::{Bvh, Node, Prim, traverse_leaves, traverse_leaves_unordered};
use glam::Vec3;
use rayon::prelude::*;
use std::cell::Cell;

/// Tile edge in pixels for parallel work.
const TILE: u32 = 16;

/// What the ray tracer did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceStats {
    /// Triangles in the BVH.
    pub triangles: u64,
    /// BVH nodes.
    pub nodes: u64,
    /// Seconds spent building the BVHs.
    pub build_seconds: f64,
    /// Seconds spent tracing, after the build.
    pub trace_seconds: f64,
    /// Primary rays cast.
    pub primary_rays: u64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
    /// Mirror rays cast.
    pub mirror_rays: u64,
}

impl std::fmt::Display for TraceStats {
    /// The lines of `--stats`: build, trace, ray counts and throughput.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "  build     {:10.1} ms  (BVH over {} triangles, {} nodes)",
            self.build_seconds * 1e3,
            self.triangles,
            self.nodes
        )?;
        writeln!(
            f,
            "  trace     {:10.1} ms  (after the build)",
            self.trace_seconds * 1e3
        )?;
        writeln!(f, "  rays      {:10}     primary", self.primary_rays)?;
        writeln!(f, "            {:10}     shadow", self.shadow_rays)?;
        writeln!(f, "            {:10}     mirror", self.mirror_rays)?;
        if self.trace_seconds > 0.0 {
            let all = self.primary_rays + self.shadow_rays + self.mirror_rays;
            writeln!(
                f,
                "            {:10.2}     Mrays/s (all rays)",
                all as f64 / self.trace_seconds / 1e6
            )?;
        }
        Ok(())
    }
}

/// The packet walk's choice at a leaf of `count` triangles (in
/// `count.div_ceil(4)` blocks) entered by `rays` of the packet: each
/// triangle against all eight rays at once (AVX) costs about
/// `EIGHT_RAY_TRIANGLE_COST`, each block of four against one ray (SSE)
/// `ONE_RAY_BLOCK_COST`, in the same units; the cheaper way is taken
/// (`count · 6 < rays · blocks · 5`). Either gives every ray the same hit.
const EIGHT_RAY_TRIANGLE_COST: u32 = 6;
/// See [`EIGHT_RAY_TRIANGLE_COST`].
const ONE_RAY_BLOCK_COST: u32 = 5;

/// What a ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Hit {
    /// The triangle in lane `lane` of block `block` (BVH position
    /// `block_first[block] + lane`) at barycentric (u, v): the block keeps
    /// the corner and edges the face normal is made of.
    Triangle {
        block: u32,
        lane: u8,
        u: f32,
        v: f32,
    },
    /// Sphere `index` in the scene's sphere list.
    Sphere { index: u32 },
    /// Plane `index` in the scene's plane list.
    Plane { index: u32 },
}

/// A sphere (`a` the centre, `b.x` the radius) or a plane (`a` a point,
/// `b` the normal), kept unpacked for the intersection loops.
struct Analytic<'a> {
    a: Vec3,
    b: Vec3,
    shape: &'a Shape,
    material: &'a Material,
    object: usize,
}

/// The scene prepared for ray queries.
pub struct Tracer<'a> {
    scene: &'a Scene,
    /// Mesh objects (shape, material, object index), numbered by `ranges`.
    meshes: Vec<(&'a Shape, &'a Material, usize)>,
    ranges: TriangleRanges,
    /// The triangle hierarchy's nodes; a leaf lane's `child` is its first
    /// block in `blocks`, its `count` the number of triangles.
    triangle_nodes: Vec<Node>,
    /// The triangles in leaf order, four to a block, each leaf starting a new
    /// block (its last block's unused lanes hold a zero triangle).
    blocks: Vec<Tri4>,
    /// The BVH-order position of each block's lane 0 (lane `l` is `+ l`).
    block_first: Vec<u32>,
    /// Global triangle id per BVH-order position.
    triangle_ids: Vec<u32>,
    spheres: Vec<Analytic<'a>>,
    sphere_bvh: Bvh,
    planes: Vec<Analytic<'a>>,
    cull_backfaces: bool,
    /// Whether the CPU has AVX (packets of primary rays use it).
    avx: bool,
    stats: TraceStats,
}

impl<'a> Tracer<'a> {
    /// Builds the acceleration structures for a scene.
    pub fn new(scene: &'a Scene) -> Self {
        let start = std::time::Instant::now();
        let mut meshes = Vec::new();
        let mut spheres = Vec::new();
        let mut planes = Vec::new();
        let mut mesh_list: Vec<&Mesh> = Vec::new();
        for (object, o) in scene.objects.iter().enumerate() {
            let material = &scene.materials[o.material as usize];
            let shape = &o.shape;
            match shape {
                Shape::Mesh(m) => {
                    meshes.push((shape, material, object));
                    mesh_list.push(m);
                }
                &Shape::Sphere { center, radius } => spheres.push(Analytic {
                    a: center,
                    b: Vec3::splat(radius),
                    shape,
                    material,
                    object,
                }),
                &Shape::Plane { point, normal } => planes.push(Analytic {
                    a: point,
                    b: normal,
                    shape,
                    material,
                    object,
                }),
            }
        }
        let ranges = TriangleRanges::new(mesh_list.iter().map(|m| m.triangles.len()));
        // One box per triangle, straight from the meshes: the build moves
        // these, and the triangles' corners are read from the meshes again
        // only when the leaves are filled (no copy of every corner).
        let mut prims = Vec::with_capacity(mesh_list.iter().map(|m| m.triangles.len()).sum());
        let mut first = 0u32;
        for m in &mesh_list {
            prims.par_extend((0..m.triangles.len()).into_par_iter().map(|t| {
                let [a, b, c] = m.triangle_positions(t);
                Prim::new(Aabb::EMPTY.grow(a).grow(b).grow(c), first + t as u32)
            }));
            first += m.triangles.len() as u32;
        }
        let triangle_count = prims.len() as u64;
        let Bvh {
            nodes: mut triangle_nodes,
            order: triangle_ids,
        } = Bvh::build_prims(prims);
        let corners_of = |id: u32| {
            let (m, local) = ranges.locate(id);
            mesh_list[m].triangle_positions(local as usize)
        };
        let (blocks, block_first) = leaf_blocks(&mut triangle_nodes, &triangle_ids, corners_of);
        let sphere_bounds: Vec<Aabb> = spheres
            .iter()
            .map(|s| Aabb {
                min: s.a - s.b,
                max: s.a + s.b,
            })
            .collect();
        let sphere_bvh = Bvh::build(&sphere_bounds);
        let stats = TraceStats {
            triangles: triangle_count,
            nodes: (triangle_nodes.len() + sphere_bvh.node_count()) as u64,
            build_seconds: start.elapsed().as_secs_f64(),
            ..Default::default()
        };
        Tracer {
            scene,
            meshes,
            ranges,
            triangle_nodes,
            blocks,
            block_first,
            triangle_ids,
            spheres,
            sphere_bvh,
            planes,
            cull_backfaces: scene.render.cull_backfaces,
            avx: cpu_has_avx(),
            stats,
        }
    }

    /// Whether primary rays are traced as packets: the CPU has AVX (and
    /// `ILLUME_SIMD` allows it) and there is a hierarchy to walk.
    fn packets(&self) -> bool {
        self.avx && !(self.triangle_nodes.is_empty() && self.sphere_bvh.nodes.is_empty())
    }

    /// The nearest hit in `(t_min, t_max)`; with `cull`, back faces are passed through.
    pub fn closest_hit(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        cull: bool,
    ) -> Option<(f32, HitRef)> {
        let mut best: Option<(f32, Hit)> = None;
        let mut t_best = t_max;
        let d = ray.direction;
        let boxes = RayBoxes::new(ray.origin, ray.direction);
        self.traverse_triangles(
            ray,
            &boxes,
            t_min,
            &mut t_best,
            |block, b, lane, t, u, v| {
                if cull && faces_away(block.get(lane), d) {
                    return false;
                }
                let lane = lane as u8;
                best = Some((
                    t,
                    Hit::Triangle {
                        block: b,
                        lane,
                        u,
                        v,
                    },
                ));
                true
            },
        );
        self.analytic_hit(ray, &boxes, t_min, t_best, best, cull)
    }

    /// The nearest hit of `ray`, given `best`, its nearest triangle hit
    /// before `t_best`: the spheres and planes are tested after the triangles.
    #[inline]
    fn analytic_hit(
        &self,
        ray: &Ray,
        boxes: &RayBoxes,
        t_min: f32,
        mut t_best: f32,
        mut best: Option<(f32, Hit)>,
        cull: bool,
    ) -> Option<(f32, HitRef)> {
        if self.spheres.is_empty() && self.planes.is_empty() {
            return best.map(|(t, h)| (t, HitRef(h)));
        }
        self.sphere_bvh
            .traverse_with(boxes, t_min, t_best, |i, t_limit| {
                if let Some(t) = self.sphere_hit(i, ray, t_min, *t_limit, cull) {
                    *t_limit = t;
                    t_best = t;
                    best = Some((t, Hit::Sphere { index: i }));
                }
                false
            });
        self.plane_hits(ray, t_min, t_best, &mut best, cull);
        best.map(|(t, h)| (t, HitRef(h)))
    }

    /// The hit of `ray` on sphere `i` in `(t_min, t_max)`: with `cull`, only
    /// where it enters the sphere (its front face), as the rasterizer keeps
    /// the tessellation's front faces. Both walks accept spheres here.
    #[inline(always)]
    fn sphere_hit(&self, i: u32, ray: &Ray, t_min: f32, t_max: f32, cull: bool) -> Option<f32> {
        let (c, r) = (self.spheres[i as usize].a, self.spheres[i as usize].b.x);
        if cull {
            ray.intersect_sphere_front(c, r, t_min, t_max)
        } else {
            ray.intersect_sphere(c, r, t_min, t_max)
        }
    }

    /// The planes, tested after the triangles and spheres (both walks):
    /// `best` becomes the nearest plane hit before `t_best`; with `cull`, a
    /// plane seen from behind is passed through.
    #[inline(always)]
    fn plane_hits(
        &self,
        ray: &Ray,
        t_min: f32,
        mut t_best: f32,
        best: &mut Option<(f32, Hit)>,
        cull: bool,
    ) {
        for (i, p) in self.planes.iter().enumerate() {
            let (point, normal) = (p.a, p.b);
            if cull && normal.dot(ray.direction) > 0.0 {
                continue;
            }
            if let Some(t) = ray.intersect_plane(point, normal, t_min, t_best) {
                t_best = t;
                *best = Some((t, Hit::Plane { index: i as u32 }));
            }
        }
    }

    /// Tests triangles leaf by leaf, four at a time, in leaf order;
    /// `accept(block, b, lane, t, u, v)` is called for each geometric hit
    /// closer than `t_best` (`b` the block's index) and returns whether
    /// to keep it. The calls are those of testing the leaf's triangles one by
    /// one, in order, each against the closest hit kept so far.
    #[inline]
    fn traverse_triangles(
        &self,
        ray: &Ray,
        boxes: &RayBoxes,
        t_min: f32,
        t_best: &mut f32,
        mut accept: impl FnMut(&Tri4, u32, usize, f32, f32, f32) -> bool,
    ) {
        traverse_leaves(
            &self.triangle_nodes,
            boxes,
            t_min,
            t_best,
            |first, count, limit| {
                for b in first..first + count.div_ceil(4) {
                    let block = &self.blocks[b as usize];
                    let h = block.intersect(ray, t_min, *limit);
                    let mut m = h.mask;
                    while m != 0 {
                        let lane = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let t = h.t[lane];
                        if t < *limit && accept(block, b, lane, t, h.u[lane], h.v[lane]) {
                            *limit = t;
                        }
                    }
                }
                false
            },
        );
    }

    /// The nearest hits of up to [`PACKET`] rays from one origin (bounded by
    /// `frustum`), each in `(t_min[r], t_max[r])`, ray by ray: the scalar twin
    /// of [`Tracer::closest_hits_packet_avx`], which
    /// [`wide::packet::closest_hits`](crate::wide::packet::closest_hits) picks
    /// where the CPU has AVX.
    pub(crate) fn closest_hits_packet_scalar(
        &self,
        lanes: &Rays8,
        rays: &[Ray],
        t_max: &[f32],
        cull: bool,
    ) -> [Option<(f32, HitRef)>; PACKET] {
        let mut out = [None; PACKET];
        for (r, ray) in rays.iter().enumerate() {
            out[r] = self.closest_hit(ray, lanes.t_min[r], t_max[r], cull);
        }
        out
    }

    /// The nearest hits of a packet, walking each hierarchy with the whole
    /// packet: nodes are tested once for all rays (see [`crate::wide::packet`]); a
    /// leaf's box is tested for each ray (eight at once), and its triangles
    /// for each ray that enters it, eight rays at once or ray by ray, with
    /// the same per-ray tests and acceptance as [`Tracer::closest_hit`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    pub(crate) fn closest_hits_packet_avx(
        &self,
        frustum: &Frustum,
        lanes8: &Rays8,
        rays: &[Ray],
        t_max: &[f32],
        cull: bool,
    ) -> [Option<(f32, HitRef)>; PACKET] {
        let n = rays.len();
        debug_assert!(n <= PACKET && n == t_max.len());
        let t_min = &lanes8.t_min;
        let mut limit = [0.0f32; PACKET];
        // Eight moves: a `copy_from_slice` here became a call to `memcpy`.
        #[allow(clippy::manual_memcpy)]
        for r in 0..n {
            limit[r] = t_max[r];
        }
        let mut best: [Option<(f32, Hit)>; PACKET] = [None; PACKET];
        let t_lo = t_min[..n].iter().copied().fold(f32::INFINITY, f32::min);
        let all = (1u32 << n) - 1;
        bvh::packet_walk(
            &self.triangle_nodes,
            frustum,
            lanes8,
            &mut limit,
            n,
            all,
            t_lo,
            |child| crate::wide::prefetch(&self.blocks[child as usize]),
            |child, count, lanes, limit| {
                let mut changed = false;
                let blocks = count.div_ceil(4);
                let eight_rays = count * EIGHT_RAY_TRIANGLE_COST;
                if eight_rays < lanes.count_ones() * blocks * ONE_RAY_BLOCK_COST {
                    // Eight rays against one triangle at a time, in leaf order.
                    for k in 0..count {
                        let b = (child + k / 4) as usize;
                        let lane = (k % 4) as usize;
                        let block = &self.blocks[b];
                        let corners = block.get(lane);
                        let (p0, e1, e2) = corners;
                        let (mask, t, u, v) = lanes8.triangle_avx(p0, e1, e2, limit);
                        let mut hits = mask & lanes;
                        while hits != 0 {
                            let r = hits.trailing_zeros() as usize;
                            hits &= hits - 1;
                            if cull && faces_away(corners, rays[r].direction) {
                                continue;
                            }
                            let hit = Hit::Triangle {
                                block: b as u32,
                                lane: lane as u8,
                                u: u[r],
                                v: v[r],
                            };
                            best[r] = Some((t[r], hit));
                            limit[r] = t[r];
                            changed = true;
                        }
                    }
                } else {
                    // Ray by ray, four triangles at a time, as `closest_hit` does.
                    let mut m = lanes;
                    while m != 0 {
                        let r = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let (ray, d) = (&rays[r], rays[r].direction);
                        for b in child..child + blocks {
                            let block = &self.blocks[b as usize];
                            let h = block.intersect(ray, t_min[r], limit[r]);
                            let mut hits = h.mask;
                            while hits != 0 {
                                let lane = hits.trailing_zeros() as usize;
                                hits &= hits - 1;
                                let t = h.t[lane];
                                if t >= limit[r] || (cull && faces_away(block.get(lane), d)) {
                                    continue;
                                }
                                best[r] = Some((
                                    t,
                                    Hit::Triangle {
                                        block: b,
                                        lane: lane as u8,
                                        u: h.u[lane],
                                        v: h.v[lane],
                                    },
                                ));
                                limit[r] = t;
                                changed = true;
                            }
                        }
                    }
                }
                changed
            },
        );
        let order = &self.sphere_bvh.order;
        bvh::packet_walk(
            &self.sphere_bvh.nodes,
            frustum,
            lanes8,
            &mut limit,
            n,
            all,
            t_lo,
            |_| {},
            |child, count, lanes, limit| {
                // Sphere by sphere, the eight rays at once: each ray meets the
                // leaf's spheres in the order, and with the limits, that a walk
                // ray by ray gives it.
                let mut changed = false;
                for k in child..child + count {
                    let i = order[k as usize];
                    let s = &self.spheres[i as usize];
                    let (hits, t, exact) = lanes8.sphere_hits(s.a, s.b.x, limit, cull);
                    let mut m = hits & lanes;
                    while m != 0 {
                        let r = m.trailing_zeros() as usize;
                        m &= m - 1;
                        limit[r] = t[r];
                        best[r] = Some((t[r], Hit::Sphere { index: i }));
                        changed = true;
                    }
                    let mut m = lanes & !exact;
                    while m != 0 {
                        let r = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if let Some(t) = self.sphere_hit(i, &rays[r], t_min[r], limit[r], cull) {
                            limit[r] = t;
                            best[r] = Some((t, Hit::Sphere { index: i }));
                            changed = true;
                        }
                    }
                }
                changed
            },
        );
        let mut out = [None; PACKET];
        for r in 0..n {
            self.plane_hits(&rays[r], t_min[r], limit[r], &mut best[r], cull);
            out[r] = best[r].map(|(t, h)| (t, HitRef(h)));
        }
        out
    }

    /// Which of up to [`PACKET`] segments `rays[r]` (each from its own
    /// origin, up to `t_max[r]`) something blocks, bit `r` for ray `r`:
    /// [`Tracer::occluded`]'s answers, eight rays at a time
    /// ([`Tracer::occluded_packet_avx`]) where the CPU has AVX and the rays'
    /// directions agree in sign per axis, else ray by ray.
    pub(crate) fn occluded_rays(&self, rays: &[Ray], t_max: &[f32]) -> u32 {
        let n = rays.len();
        debug_assert!(n <= PACKET && n == t_max.len());
        if self.avx && n > 1 {
            let mut lanes = Rays8::gather(n, |k| (rays[k], 0.0));
            if lanes.same_signs() {
                return crate::wide::packet::occluded(self, &lanes, rays, t_max);
            }
        }
        self.occluded_each(rays, t_max)
    }

    /// [`Tracer::occluded_rays`] ray by ray.
    pub(crate) fn occluded_each(&self, rays: &[Ray], t_max: &[f32]) -> u32 {
        (0..rays.len()).fold(0, |m, r| {
            m | (self.occluded(&rays[r], t_max[r]) as u32) << r
        })
    }

    /// [`Tracer::occluded_rays`] for eight rays at once: each hierarchy
    /// walked by the packet with each ray's own box tests
    /// ([`bvh::occlusion_walk`]), a leaf's triangles and spheres tested
    /// against its rays eight at a time with the single ray's operations.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    pub(crate) fn occluded_packet_avx(&self, lanes8: &Rays8, rays: &[Ray], t_max: &[f32]) -> u32 {
        let n = rays.len();
        let limit: [f32; PACKET] = std::array::from_fn(|r| t_max[r.min(n - 1)]);
        let live = (1u32 << n) - 1;
        let mut blocked = bvh::occlusion_walk(
            &self.triangle_nodes,
            lanes8,
            &limit,
            live,
            |child, count, lanes| {
                let mut hit = 0;
                for k in 0..count {
                    let (p0, e1, e2) = self.blocks[(child + k / 4) as usize].get((k % 4) as usize);
                    hit |= lanes8.triangle_avx(p0, e1, e2, &limit).0 & lanes;
                    if hit == lanes {
                        break;
                    }
                }
                hit
            },
        );
        let order = &self.sphere_bvh.order;
        blocked |= bvh::occlusion_walk(
            &self.sphere_bvh.nodes,
            lanes8,
            &limit,
            live & !blocked,
            |child, count, lanes| {
                let mut hit = 0;
                for k in child..child + count {
                    let s = &self.spheres[order[k as usize] as usize];
                    let (h, _, exact) = lanes8.sphere_hits(s.a, s.b.x, &limit, false);
                    hit |= h & exact & lanes;
                    let mut m = lanes & !exact & !hit;
                    while m != 0 {
                        let r = m.trailing_zeros() as usize;
                        m &= m - 1;
                        if rays[r]
                            .intersect_sphere(s.a, s.b.x, 0.0, t_max[r])
                            .is_some()
                        {
                            hit |= 1 << r;
                        }
                    }
                    if hit == lanes {
                        break;
                    }
                }
                hit
            },
        );
        let mut m = live & !blocked;
        while m != 0 {
            let r = m.trailing_zeros() as usize;
            m &= m - 1;
            if self
                .planes
                .iter()
                .any(|p| rays[r].intersect_plane(p.a, p.b, 0.0, t_max[r]).is_some())
            {
                blocked |= 1 << r;
            }
        }
        blocked
    }

    /// Whether anything blocks the segment from `origin` along `direction` up to `t_max`.
    pub fn occluded(&self, ray: &Ray, t_max: f32) -> bool {
        let boxes = RayBoxes::new(ray.origin, ray.direction);
        let mut blocked = false;
        traverse_leaves_unordered(&self.triangle_nodes, &boxes, 0.0, t_max, |first, count| {
            blocked = (first..first + count.div_ceil(4))
                .any(|b| self.blocks[b as usize].intersect(ray, 0.0, t_max).mask != 0);
            blocked
        });
        if blocked {
            return true;
        }
        let order = &self.sphere_bvh.order;
        traverse_leaves_unordered(
            &self.sphere_bvh.nodes,
            &boxes,
            0.0,
            t_max,
            |first, count| {
                blocked = (first..first + count).any(|k| {
                    let s = &self.spheres[order[k as usize] as usize];
                    ray.intersect_sphere(s.a, s.b.x, 0.0, t_max).is_some()
                });
                blocked
            },
        );
        if blocked {
            return true;
        }
        self.planes
            .iter()
            .any(|p| ray.intersect_plane(p.a, p.b, 0.0, t_max).is_some())
    }
}

/// Whether a triangle (corner, edge 1, edge 2) faces away from a ray along
/// `direction`: culling passes such a hit through. Both walks, single rays
/// and packets, cull triangles here.
#[inline(always)]
fn faces_away((_, e1, e2): (Vec3, Vec3, Vec3), direction: Vec3) -> bool {
    e1.cross(e2).dot(direction) > 0.0
}

/// An opaque reference to a hit, resolved by the tracer when shading.
#[derive(Clone, Copy, Debug)]
pub struct HitRef(Hit);

/// A hit point ready for shading.
struct Surface<'a> {
    /// Index into the scene's objects.
    object: usize,
    /// The mesh's triangle, for meshes.
    triangle: Option<u32>,
    position: Vec3,
    /// Unit geometric normal, facing the incoming ray.
    geometric: Vec3,
    /// Unit shading normal, on the same side as `geometric`.
    normal: Vec3,
    /// Whether the ray met the surface's back (the normals were turned).
    geometric_flipped: bool,
    material: &'a Material,
    /// The shape and where on it, for the texture footprint.
    shape: &'a Shape,
    shape_hit: ShapeHit,
    /// Texture coordinates and vertex colour, as `Shape::surface_at` gives them.
    geometry: SurfaceGeometry,
}

/// Whether the packet traversal's eight-lane tests can run.
fn cpu_has_avx() -> bool {
    crate::wide::avx()
}

/// Fills the blocks of four triangles, in leaf order, each leaf starting a
/// new block, and points the leaf lanes of `nodes` at their first block.
/// Returns the blocks and the BVH-order position of each block's lane 0.
fn leaf_blocks(
    nodes: &mut [Node],
    order: &[u32],
    corners: impl Fn(u32) -> [Vec3; 3] + Sync,
) -> (Vec<Tri4>, Vec<u32>) {
    // (first position, count, node, lane) of every leaf, in position order:
    // the order of a depth-first walk, lanes in order (the build numbers
    // positions so).
    fn walk(nodes: &[Node], i: u32, leaves: &mut Vec<(u32, u32, u32, u8)>) {
        let n = &nodes[i as usize];
        for lane in 0..4 {
            if n.count[lane] > 0 {
                leaves.push((n.child[lane], n.count[lane], i, lane as u8));
            } else if n.is_used(lane) {
                walk(nodes, n.child[lane], leaves);
            }
        }
    }
    let mut leaves: Vec<(u32, u32, u32, u8)> = Vec::new();
    if !nodes.is_empty() {
        walk(nodes, 0, &mut leaves);
    }
    debug_assert!(leaves.windows(2).all(|w| w[0].0 + w[0].1 == w[1].0));
    let mut block_first = Vec::new();
    for &(first, count, node, lane) in &leaves {
        nodes[node as usize].child[lane as usize] = block_first.len() as u32;
        block_first.extend((0..count.div_ceil(4)).map(|b| first + 4 * b));
    }
    // Each leaf's last block ends at the leaf's end.
    let mut block_end = vec![0u32; block_first.len()];
    let mut b = 0;
    for &(first, count, _, _) in &leaves {
        for _ in 0..count.div_ceil(4) {
            block_end[b] = first + count;
            b += 1;
        }
    }
    let blocks = block_first
        .par_iter()
        .zip(&block_end)
        .map(|(&first, &end)| {
            let mut block = Tri4::default();
            for (lane, k) in (first..end.min(first + 4)).enumerate() {
                let c = corners(order[k as usize]);
                block.set(lane, c[0], c[1] - c[0], c[2] - c[0]);
            }
            block
        })
        .collect();
    (blocks, block_first)
}

impl Tracer<'_> {
    fn surface(&self, ray: &Ray, t: f32, hit: HitRef, shading: Shading) -> Surface<'_> {
        let position = ray.at(t);
        // A triangle's face normal from its block, as `Mesh::face_normal`
        // computes it from the same corner and edges.
        let mut face = None;
        let (shape, shape_hit, material, object) = match hit.0 {
            Hit::Triangle { block, lane, u, v } => {
                let (_, e1, e2) = self.blocks[block as usize].get(lane as usize);
                face = Some(e1.cross(e2).try_normalize().unwrap_or(Vec3::Y));
                let index = self.block_first[block as usize] + lane as u32;
                let (m, local) = self.ranges.locate(self.triangle_ids[index as usize]);
                let (shape, material, object) = self.meshes[m];
                let weights = Vec3::new(1.0 - u - v, u, v);
                let hit = ShapeHit::Triangle {
                    index: local,
                    weights,
                };
                (shape, hit, material, object)
            }
            Hit::Sphere { index } => {
                let s = &self.spheres[index as usize];
                (s.shape, ShapeHit::Exact, s.material, s.object)
            }
            Hit::Plane { index } => {
                let p = &self.planes[index as usize];
                (p.shape, ShapeHit::Exact, p.material, p.object)
            }
        };
        let triangle = match shape_hit {
            ShapeHit::Triangle { index, .. } => Some(index),
            ShapeHit::Exact => None,
        };
        let g = shape.surface_at_face(position, shape_hit, shading, material.maps.any(), face);
        let flipped = g.geometric.dot(ray.direction) > 0.0;
        let side = if flipped { -1.0 } else { 1.0 };
        Surface {
            object,
            triangle,
            position,
            geometric: side * g.geometric,
            normal: side * g.normal,
            geometric_flipped: flipped,
            material,
            shape,
            shape_hit,
            geometry: g,
        }
    }
}

/// Shadow rays from one surface point.
struct ShadowRays<'a> {
    tracer: &'a Tracer<'a>,
    geometric: Vec3,
    counter: &'a Cell<u64>,
}

/// Secondary rays cast, counted per tile (one shared atomic made the two
/// cores fight over one cache line for every shadow ray).
#[derive(Default)]
struct RayCounts {
    shadow: Cell<u64>,
    mirror: Cell<u64>,
}

/// The offset of a secondary ray's origin from the surface, scaled with the
/// point's magnitude: f32 positions carry a relative error of about 6·10⁻⁸, so
/// 10⁻⁴ relative (plus an absolute floor) clears it with a wide margin on both
/// flat and curved surfaces, while staying far below any feature that would
/// let light leak through a contact point.
#[inline]
fn offset_origin(p: Vec3, geometric: Vec3, towards: Vec3) -> Vec3 {
    let eps = 1e-4 * (1.0 + p.abs().max_element());
    let side = if geometric.dot(towards) >= 0.0 {
        geometric
    } else {
        -geometric
    };
    p + side * eps
}

/// The shadow ray from surface point `point` (geometric normal
/// `geometric`) towards `light`, and how far it must stay unblocked: to just
/// short of a point light, without end for a directional one.
#[inline]
fn shadow_query(point: Vec3, geometric: Vec3, light: &LightSample) -> (Ray, f32) {
    let origin = offset_origin(point, geometric, light.to_light);
    let ray = Ray::new(origin, light.to_light);
    let t_max = if light.distance.is_finite() {
        (light.position_seen_from(point) - origin).length() * (1.0 - 1e-5)
    } else {
        f32::INFINITY
    };
    (ray, t_max)
}

impl Visibility for ShadowRays<'_> {
    fn is_unoccluded(&self, point: Vec3, light: &LightSample) -> bool {
        self.counter.set(self.counter.get() + 1);
        let (ray, t_max) = shadow_query(point, self.geometric, light);
        !self.tracer.occluded(&ray, t_max)
    }
}

/// A tile's corner, its pixels, its pixels of each term image, and its
/// shadow and mirror ray counts.
type TracedTile = (u32, u32, Vec<Rgb>, Vec<Vec<Rgb>>, [u64; 2]);

/// Renders the scene with the ray tracer: the image, then one film per term
/// image the settings ask for.
pub fn render(scene: &Scene, progress: &dyn Progress) -> (Film, Vec<Film>, TraceStats) {
    let tracer = Tracer::new(scene);
    let clock = std::time::Instant::now();
    let image = &scene.image;
    let view = scene.camera.view(image.width, image.height);
    let lighting = Lighting::from_scene(scene);
    let models = batch::models(scene, &lighting);
    let offsets = sample_offsets(image.samples);
    let tiles_x = image.width.div_ceil(TILE);
    let tiles_y = image.height.div_ceil(TILE);
    progress.start((tiles_x * tiles_y) as u64);
    let aovs = &scene.render.aovs;
    let tiles: Vec<TracedTile> = (0..tiles_x * tiles_y)
        .into_par_iter()
        .map(|t| {
            let (x0, y0) = ((t % tiles_x) * TILE, (t / tiles_x) * TILE);
            let (x1, y1) = ((x0 + TILE).min(image.width), (y0 + TILE).min(image.height));
            let n = ((x1 - x0) * (y1 - y0)) as usize;
            if progress.cancelled() {
                // Left black: a cancelled render is not used (`try_render`).
                let black = || vec![Rgb::ZERO; n];
                return (
                    x0,
                    y0,
                    black(),
                    aovs.iter().map(|_| black()).collect(),
                    [0, 0],
                );
            }
            let mut out = Vec::with_capacity(n);
            let mut terms: Vec<Vec<Rgb>> = aovs.iter().map(|_| Vec::with_capacity(n)).collect();
            let mut samples = vec![TermSample::default(); offsets.len()];
            let counts = RayCounts::default();
            let ctx = Context {
                tracer: &tracer,
                view: &view,
                lighting: &lighting,
                counts: &counts,
            };
            if aovs.is_empty() {
                // The image alone: hits shaded in batches where they fit.
                let values = ctx.shade_tile(x0, y0, x1, y1, &offsets, &models);
                for pixel in values.chunks_exact(offsets.len()) {
                    let mut sum = Rgb::ZERO;
                    for &v in pixel {
                        sum += v;
                    }
                    out.push(sum / offsets.len() as f32);
                }
            } else {
                let primaries = ctx.primary_hits(x0, y0, x1, y1, &offsets);
                for pixel in primaries.chunks_exact(offsets.len()) {
                    let mut sum = Rgb::ZERO;
                    for (p, t) in pixel.iter().zip(&mut samples) {
                        let t = (!aovs.is_empty()).then_some(t);
                        sum += ctx.pixel_sample(p, None, t);
                    }
                    out.push(sum / offsets.len() as f32);
                    for (image, &aov) in terms.iter_mut().zip(aovs) {
                        image.push(TermSample::reduce(aov, &samples));
                    }
                }
            }
            progress.advance(1);
            (
                x0,
                y0,
                out,
                terms,
                [counts.shadow.get(), counts.mirror.get()],
            )
        })
        .collect();
    let mut film = Film::new(image.width, image.height, image.background);
    let mut aov_films: Vec<Film> = aovs
        .iter()
        .map(|_| Film::new(image.width, image.height, Rgb::ZERO))
        .collect();
    let mut rays = [0u64; 2];
    for (x0, y0, pixels, terms, counts) in tiles {
        rays[0] += counts[0];
        rays[1] += counts[1];
        let w = TILE.min(image.width - x0);
        film.write_rect(x0, y0, w, &pixels);
        for (f, tile) in aov_films.iter_mut().zip(&terms) {
            f.write_rect(x0, y0, w, tile);
        }
    }
    let mut stats = tracer.stats;
    stats.primary_rays = (image.width as u64) * (image.height as u64) * offsets.len() as u64;
    stats.shadow_rays = rays[0];
    stats.mirror_rays = rays[1];
    stats.trace_seconds = clock.elapsed().as_secs_f64();
    (film, aov_films, stats)
}

struct Context<'a> {
    tracer: &'a Tracer<'a>,
    view: &'a View,
    lighting: &'a Lighting<'a>,
    /// This tile's (or probe's) ray counts.
    counts: &'a RayCounts,
}

/// A primary ray through raster point `(x, y)`, its range (the view volume
/// between the near and far planes) and its nearest hit.
#[derive(Clone, Copy)]
struct Primary {
    x: f32,
    y: f32,
    ray: Ray,
    t_min: f32,
    t_max: f32,
    hit: Option<(f32, HitRef)>,
}

/// Pixels per packet block: 4 × 2 pixels, all their samples, [`PACKET`] rays at a time.
const BLOCK: (u32, u32) = (4, 2);

/// A primary ray of a packet: its position in a tile's list of primary rays
/// (row by row, the samples of a pixel together), its pixel and its sample.
#[derive(Clone, Copy)]
struct Member {
    index: usize,
    x: u32,
    y: u32,
    sample: usize,
}

/// Calls `packet` with the members of each packet of the pixels `x0..x1` ×
/// `y0..y1` (`spp` samples each), in tracing order: block by block of
/// [`BLOCK`] pixels (aligned to multiples of its size, so a tile's blocks are
/// the same whether it is rendered whole or probed), a block's rays
/// [`PACKET`] at a time.
fn each_packet(x0: u32, y0: u32, x1: u32, y1: u32, spp: usize, mut packet: impl FnMut(&[Member])) {
    let w = (x1 - x0) as usize;
    let mut members = Vec::with_capacity((BLOCK.0 * BLOCK.1) as usize * spp);
    for by in (y0..y1).step_by(BLOCK.1 as usize) {
        for bx in (x0..x1).step_by(BLOCK.0 as usize) {
            members.clear();
            for y in by..(by + BLOCK.1).min(y1) {
                for x in bx..(bx + BLOCK.0).min(x1) {
                    let first = ((y - y0) as usize * w + (x - x0) as usize) * spp;
                    members.extend((0..spp).map(|sample| Member {
                        index: first + sample,
                        x,
                        y,
                        sample,
                    }));
                }
            }
            members.chunks(PACKET).for_each(&mut packet);
        }
    }
}

impl Context<'_> {
    /// The primary rays of the pixels `x0..x1` × `y0..y1` (row by row, the
    /// samples of a pixel together) with their nearest hits: the rays of each
    /// 4 × 2-pixel block (aligned to multiples of 4 and 2, so a tile's blocks
    /// are the same whether it is rendered whole or probed) are traced as
    /// packets of [`PACKET`] when they share an origin.
    fn primary_hits(
        &self,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
        offsets: &[glam::Vec2],
    ) -> Vec<Primary> {
        if self.tracer.packets() && !self.view.is_orthographic() {
            return self.primary_packets(x0, y0, x1, y1, offsets);
        }
        let spp = offsets.len();
        let mut out = Vec::with_capacity(((x1 - x0) * (y1 - y0)) as usize * spp);
        for y in y0..y1 {
            for x in x0..x1 {
                for o in offsets {
                    let (x, y) = (x as f32 + o.x, y as f32 + o.y);
                    let (ray, depth_per_t) = self.view.primary_ray(x, y);
                    // Clip to the view volume between the near and far planes, as the rasterizer does.
                    out.push(Primary {
                        x,
                        y,
                        ray,
                        t_min: self.view.near / depth_per_t,
                        t_max: self.view.far / depth_per_t,
                        hit: None,
                    });
                }
            }
        }
        each_packet(x0, y0, x1, y1, spp, |packet| {
            self.trace_packet(&mut out, packet)
        });
        out
    }

    /// [`Context::primary_hits`] for a perspective view where packets are
    /// traced: the rays of each packet made eight at a time
    /// ([`View::primary_rays8`], the single rays' bits) straight into the
    /// packet's lanes, in the blocks and order of `primary_hits`, instead of
    /// one by one into a list and gathered from it again.
    fn primary_packets(
        &self,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
        offsets: &[glam::Vec2],
    ) -> Vec<Primary> {
        let tracer = self.tracer;
        let cull = tracer.cull_backfaces;
        let (spp, w) = (offsets.len(), (x1 - x0) as usize);
        let eye = self.view.eye;
        let unset = Primary {
            x: 0.0,
            y: 0.0,
            ray: Ray::new(eye, Vec3::Z),
            t_min: 0.0,
            t_max: 0.0,
            hit: None,
        };
        let mut out = vec![unset; w * (y1 - y0) as usize * spp];
        each_packet(x0, y0, x1, y1, spp, |packet| {
            let n = packet.len();
            // Raster points; lanes past the packet's rays repeat its
            // last one, as `Rays8::gather` fills them.
            let point = |j: usize| {
                let m = packet[j.min(n - 1)];
                (
                    m.x as f32 + offsets[m.sample].x,
                    m.y as f32 + offsets[m.sample].y,
                )
            };
            let (xs, ys) = (
                std::array::from_fn(|j| point(j).0),
                std::array::from_fn(|j| point(j).1),
            );
            let Some(r) = self.view.primary_rays8(&xs, &ys) else {
                unreachable!("a perspective view")
            };
            let rays: [Ray; PACKET] = std::array::from_fn(|j| {
                let d = Vec3::new(r.direction[0][j], r.direction[1][j], r.direction[2][j]);
                Ray::new(eye, d)
            });
            let mut lanes = Rays8::gather(PACKET, |j| (rays[j], r.t_near[j]));
            let hits = match lanes.frustum() {
                Some(f) => crate::wide::packet::closest_hits(
                    tracer,
                    &f,
                    &lanes,
                    &rays[..n],
                    &r.t_far[..n],
                    cull,
                ),
                None => std::array::from_fn(|j| {
                    (j < n)
                        .then(|| tracer.closest_hit(&rays[j], r.t_near[j], r.t_far[j], cull))
                        .flatten()
                }),
            };
            for (j, m) in packet.iter().enumerate() {
                out[m.index] = Primary {
                    x: xs[j],
                    y: ys[j],
                    ray: rays[j],
                    t_min: r.t_near[j],
                    t_max: r.t_far[j],
                    hit: hits[j],
                };
            }
        });
        out
    }

    /// Finds the nearest hits of the primary rays `members` of `primaries`
    /// (at most [`PACKET`]): as one packet when they share an origin and
    /// their directions' signs, one by one otherwise.
    fn trace_packet(&self, primaries: &mut [Primary], members: &[Member]) {
        let tracer = self.tracer;
        let cull = tracer.cull_backfaces;
        let n = members.len();
        if tracer.packets() {
            let origin = primaries[members[0].index].ray.origin;
            let mut rays = [Ray::new(origin, Vec3::X); PACKET];
            let (mut t_min, mut t_max) = ([0.0; PACKET], [0.0; PACKET]);
            for (r, m) in members.iter().enumerate() {
                let p = &primaries[m.index];
                (rays[r], t_min[r], t_max[r]) = (p.ray, p.t_min, p.t_max);
            }
            let mut lanes = Rays8::gather(n, |k| (rays[k], t_min[k]));
            if let Some(f) = lanes.frustum() {
                let hits = crate::wide::packet::closest_hits(
                    tracer,
                    &f,
                    &lanes,
                    &rays[..n],
                    &t_max[..n],
                    cull,
                );
                for (m, hit) in members.iter().zip(hits) {
                    primaries[m.index].hit = hit;
                }
                return;
            }
        }
        for m in members {
            let p = &mut primaries[m.index];
            p.hit = tracer.closest_hit(&p.ray, p.t_min, p.t_max, cull);
        }
    }

    /// The final intensity of primary ray `p`.
    fn pixel_sample(
        &self,
        p: &Primary,
        mut record: Option<&mut SampleRecord>,
        term: Option<&mut TermSample>,
    ) -> Rgb {
        if p.hit.is_none() && record.is_none() && term.is_none() {
            return self.tracer.scene.image.background;
        }
        let (ray, x, y) = (p.ray, p.x, p.y);
        let value = match self.radiance_of(
            &ray,
            Some(p.hit),
            p.t_min,
            p.t_max,
            0,
            Some((x, y)),
            record.as_deref_mut(),
        ) {
            Some(seen) => {
                let depth = self.view.depth(seen.position);
                if let Some(r) = record.as_deref_mut() {
                    if let Some(h) = &mut r.hit {
                        h.depth = depth;
                    }
                    r.depth_cue = self.lighting.cue_record(depth);
                    r.bounces.sort_by_key(|b| b.depth);
                }
                if let Some(t) = term {
                    *t = TermSample {
                        object: Some(seen.object),
                        terms: seen.terms,
                        mirror: seen.mirror,
                        normal: seen.normal,
                        depth,
                        cue: self.lighting.cue_record(depth).map_or(1.0, |c| c.s),
                        albedo: seen.albedo,
                    };
                }
                self.lighting.depth_cue(seen.intensity, depth)
            }
            None => {
                if let Some(t) = term {
                    *t = TermSample::background(self.view.far);
                }
                self.tracer.scene.image.background
            }
        };
        if let Some(r) = record {
            r.value = value;
        }
        value
    }

    /// The intensity seen along `ray` (before depth cueing) and the point
    /// hit; with `record`, the primary hit (depth 0) is recorded in full and
    /// every mirror bounce below it as a [`BounceRecord`].
    fn radiance(
        &self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        depth: u32,
        pixel: Option<(f32, f32)>,
        record: Option<&mut SampleRecord>,
    ) -> Option<Seen> {
        self.radiance_of(ray, None, t_min, t_max, depth, pixel, record)
    }

    /// [`Context::radiance`], given the ray's nearest hit when `known`.
    #[allow(clippy::too_many_arguments)]
    fn radiance_of(
        &self,
        ray: &Ray,
        known: Option<Option<(f32, HitRef)>>,
        t_min: f32,
        t_max: f32,
        depth: u32,
        pixel: Option<(f32, f32)>,
        mut record: Option<&mut SampleRecord>,
    ) -> Option<Seen> {
        let scene = self.tracer.scene;
        let settings = &scene.render;
        let (t, hit) = match known {
            Some(hit) => hit?,
            None => self
                .tracer
                .closest_hit(ray, t_min, t_max, self.tracer.cull_backfaces)?,
        };
        let s = self.tracer.surface(ray, t, hit, settings.shading);
        // Textures: a primary ray's footprint is the pixel's (the rays through
        // the next pixels right and below); mirror rays read the full-size level.
        let footprint = match (pixel, s.geometry.uv) {
            (Some((x, y)), Some(uv)) if s.material.maps.any() => {
                let neighbours = [
                    self.view.primary_ray(x + 1.0, y).0,
                    self.view.primary_ray(x, y + 1.0).0,
                ];
                s.shape
                    .uv_footprint(s.position, s.shape_hit, uv, &neighbours)
            }
            _ => glam::Vec2::ZERO,
        };
        let tint = s.material.tint_at(&s.geometry, footprint);
        let sample = SurfaceSample {
            position: s.position,
            normal: s.normal,
            to_viewer: -ray.direction,
            material: s.material,
            tint,
        };
        let mut lights = Vec::new();
        let primary = depth == 0 && record.is_some();
        let terms = match (settings.shadows, primary) {
            (true, _) => {
                let shadows = ShadowRays {
                    tracer: self.tracer,
                    geometric: s.geometric,
                    counter: &self.counts.shadow,
                };
                if primary {
                    shade_terms_observed(&sample, self.lighting, &shadows, &mut lights)
                } else {
                    shade_terms(&sample, self.lighting, &shadows)
                }
            }
            (false, true) => {
                shade_terms_observed(&sample, self.lighting, &AlwaysVisible, &mut lights)
            }
            (false, false) => shade_terms(&sample, self.lighting, &AlwaysVisible),
        };
        let mut intensity = terms.total();
        let mut mirror = Rgb::ZERO;
        let kr = s.material.mirror;
        if settings.terms.mirror && kr != Rgb::ZERO && !s.material.unlit {
            let direction = reflect(-ray.direction, s.normal).normalize();
            let (seen, seen_hit) = if depth < settings.max_depth {
                self.counts.mirror.set(self.counts.mirror.get() + 1);
                let reflected =
                    Ray::new(offset_origin(s.position, s.geometric, direction), direction);
                match self.radiance(
                    &reflected,
                    0.0,
                    f32::INFINITY,
                    depth + 1,
                    None,
                    record.as_deref_mut(),
                ) {
                    Some(seen) => (seen.intensity, Some((seen.object, seen.position))),
                    None => (scene.image.background, None),
                }
            } else {
                (scene.image.background, None)
            };
            mirror = kr * seen;
            intensity += mirror;
            if let Some(r) = record.as_deref_mut() {
                r.bounces.push(BounceRecord {
                    depth: depth + 1,
                    reflectance: kr,
                    direction,
                    hit: seen_hit,
                    seen,
                    contribution: mirror,
                });
            }
        }
        if primary && let Some(r) = record {
            r.hit = Some(HitRecord {
                object: s.object,
                triangle: s.triangle,
                position: s.position,
                normal: s.normal,
                to_viewer: -ray.direction,
                depth: 0.0,
                back_face: s.geometric_flipped,
                uv: s.geometry.uv.or_else(|| s.shape.analytic_uv(s.position)),
                tint,
            });
            r.ambient_light = ambient_at(self.lighting.ambient, s.position);
            r.lights = lights;
            r.terms = terms;
            r.mirror = mirror;
            r.intensity = intensity;
        }
        Some(Seen {
            intensity,
            position: s.position,
            object: s.object,
            terms,
            mirror,
            normal: s.normal,
            albedo: s.material.kd * tint.diffuse,
        })
    }
}

/// What a ray saw: the intensity before depth cueing, the point and its
/// object, and what the term images need.
struct Seen {
    intensity: Rgb,
    position: Vec3,
    object: usize,
    terms: TermContributions,
    mirror: Rgb,
    normal: Vec3,
    albedo: Rgb,
}

/// The pixel at `(x, y)` exactly as [`render`] computes it, and what each of
/// its samples saw.
///
/// # Panics
/// If the pixel lies outside the image.
pub fn probe(scene: &Scene, x: u32, y: u32) -> (Rgb, Vec<SampleRecord>) {
    let image = &scene.image;
    assert!(x < image.width && y < image.height);
    let tracer = Tracer::new(scene);
    let view = scene.camera.view(image.width, image.height);
    let lighting = Lighting::from_scene(scene);
    let counts = RayCounts::default();
    let ctx = Context {
        tracer: &tracer,
        view: &view,
        lighting: &lighting,
        counts: &counts,
    };
    let offsets = sample_offsets(image.samples);
    let mut records = Vec::with_capacity(offsets.len());
    let mut sum = Rgb::ZERO;
    // The pixel's packet block, traced as `render` traces it.
    let (bx, by) = (x / BLOCK.0 * BLOCK.0, y / BLOCK.1 * BLOCK.1);
    let (bx1, by1) = (
        (bx + BLOCK.0).min(image.width),
        (by + BLOCK.1).min(image.height),
    );
    let block = ctx.primary_hits(bx, by, bx1, by1, &offsets);
    let first = ((y - by) * (bx1 - bx) + (x - bx)) as usize * offsets.len();
    for (o, p) in offsets.iter().zip(&block[first..]) {
        let mut r = SampleRecord {
            offset: *o,
            ..Default::default()
        };
        sum += ctx.pixel_sample(p, Some(&mut r), None);
        records.push(r);
    }
    (sum / offsets.len() as f32, records)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, ImageSettings, Object, RenderSettings};
    use proptest::prelude::*;

    fn scene_of(meshes: Vec<Mesh>) -> Scene {
        Scene {
            image: ImageSettings::default(),
            camera: Camera::default(),
            render: RenderSettings::default(),
            ambient: Default::default(),
            depth_cue: None,
            lights: Vec::new(),
            materials: vec![Material::default()],
            objects: meshes
                .into_iter()
                .map(|m| Object {
                    name: "m".into(),
                    shape: Shape::Mesh(m.into()),
                    material: 0,
                })
                .collect(),
            warnings: Vec::new(),
            origin: glam::DVec3::ZERO,
        }
    }

    fn soup(coords: &[f32]) -> Mesh {
        let positions: Vec<Vec3> = coords
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        let triangles = (0..positions.len() as u32 / 3)
            .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
            .collect();
        Mesh {
            normals: vec![Vec3::Y; positions.len()],
            positions,
            triangles,
            polygons: Vec::new(),
            ..Default::default()
        }
    }

    proptest! {
        /// The BVH's closest hit equals a brute-force scan over every triangle.
        #[test]
        fn bvh_closest_hit_equals_brute_force(
            coords in proptest::collection::vec(-5.0f32..5.0, 9..900),
            rays in proptest::collection::vec((-6.0f32..6.0, -6.0f32..6.0, -6.0f32..6.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0), 1..40),
        ) {
            let n = coords.len() / 9 * 9;
            let scene = scene_of(vec![soup(&coords[..n]), soup(&coords[..n.min(90)])]);
            let tracer = Tracer::new(&scene);
            let corners: Vec<[Vec3; 3]> = scene.objects.iter().flat_map(|o| match &o.shape {
                Shape::Mesh(m) => (0..m.triangles.len()).map(|t| m.triangle_positions(t)).collect(),
                _ => Vec::new(),
            }).collect();
            // Every triangle sits in the lane its position names, and no other lane is used.
            let mut used = 0;
            for (b, block) in tracer.blocks.iter().enumerate() {
                for lane in 0..4 {
                    let (p0, e1, e2) = block.get(lane);
                    if (p0, e1, e2) == (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO) {
                        continue;
                    }
                    used += 1;
                    let c = corners[tracer.triangle_ids[(tracer.block_first[b] + lane as u32) as usize] as usize];
                    prop_assert_eq!((p0, e1, e2), (c[0], c[1] - c[0], c[2] - c[0]));
                }
            }
            prop_assert_eq!(used, corners.len());
            for (ox, oy, oz, dx, dy, dz) in rays {
                let Some(dir) = Vec3::new(dx, dy, dz).try_normalize() else { continue };
                let ray = Ray::new(Vec3::new(ox, oy, oz), dir);
                let brute = corners.iter().filter_map(|c| ray.intersect_triangle(c[0], c[1] - c[0], c[2] - c[0], 0.0, f32::INFINITY)).map(|h| h.0).fold(f32::INFINITY, f32::min);
                let bvh = tracer.closest_hit(&ray, 0.0, f32::INFINITY, false).map_or(f32::INFINITY, |h| h.0);
                prop_assert_eq!(bvh, brute);
                prop_assert_eq!(tracer.occluded(&ray, f32::INFINITY), brute.is_finite());
            }
        }
    }

    /// A soup of the whole triangles in `coords`, the spheres (centre,
    /// radius) and, with `plane`, the plane y = −2 facing up.
    fn mixed_scene(coords: &[f32], spheres: &[([f32; 3], f32)], plane: bool) -> Scene {
        let n = coords.len() / 9 * 9;
        let mut scene = scene_of(vec![soup(&coords[..n])]);
        for &(c, r) in spheres {
            scene.objects.push(Object {
                name: "s".into(),
                shape: Shape::Sphere {
                    center: Vec3::from(c),
                    radius: r,
                },
                material: 0,
            });
        }
        if plane {
            scene.objects.push(Object {
                name: "p".into(),
                shape: Shape::Plane {
                    point: Vec3::new(0.0, -2.0, 0.0),
                    normal: Vec3::Y,
                },
                material: 0,
            });
        }
        scene
    }

    proptest! {
        /// Packet traversal gives each ray of the packet the hit that
        /// single-ray traversal gives it, bit for bit (issue 19, item 4): random
        /// triangles, spheres and a plane, culling on and off, packets of one to
        /// eight rays from one origin (as perspective primaries are traced;
        /// orthographic ones never share an origin and take the single path).
        #[test]
        fn packet_hits_equal_single_ray_hits(
            coords in proptest::collection::vec(-3.0f32..3.0, 9..450),
            spheres in proptest::collection::vec((proptest::array::uniform3(-3.0f32..3.0), 0.1f32..1.5), 0..5),
            plane in any::<bool>(),
            origin in proptest::array::uniform3(-6.0f32..6.0),
            aim in proptest::array::uniform3(-1.5f32..1.5),
            jitter in proptest::collection::vec(proptest::array::uniform3(-0.04f32..0.04), 1..9),
            cull in any::<bool>(),
            t_min in prop_oneof![Just(0.0f32), 0.0f32..2.0],
            limit in prop_oneof![Just(f32::INFINITY), 0.5f32..20.0],
        ) {
            let mut scene = mixed_scene(&coords, &spheres, plane);
            scene.render.cull_backfaces = cull;
            let tracer = Tracer::new(&scene);
            if !tracer.avx {
                return Ok(()); // the packet path is the AVX one; without AVX it is the single path
            }
            // Aimed at the middle of the scene, so that most rays hit something.
            let Some(base) = (Vec3::from(aim) - Vec3::from(origin)).try_normalize() else {
                return Ok(());
            };
            let rays: Vec<Ray> = jitter
                .iter()
                .filter_map(|j| (base + Vec3::from(*j)).try_normalize())
                .filter(|d| d.signum() == base.signum())
                .map(|d| Ray::new(Vec3::from(origin), d))
                .collect();
            prop_assume!(!rays.is_empty());
            let t_mins = vec![t_min; rays.len()];
            let t_max = vec![limit; rays.len()];
            let mut lanes = Rays8::new(&rays, &t_mins);
            let Some(frustum) = lanes.frustum() else {
                return Ok(());
            };
            let packet = crate::wide::packet::closest_hits(&tracer, &frustum, &lanes, &rays, &t_max, cull);
            for (r, ray) in rays.iter().enumerate() {
                let single = tracer.closest_hit(ray, t_min, limit, cull);
                let key = |h: Option<(f32, HitRef)>| h.map(|(t, h)| (t.to_bits(), h.0));
                prop_assert_eq!(key(packet[r]), key(single), "ray {} of {}", r, rays.len());
            }
        }
    }

    proptest! {
        /// Shadow rays from different points, eight at a time, get each the
        /// answer the single ray gets: random triangles, spheres and a plane,
        /// points scattered around the scene (some on a sphere, where shadow
        /// rays start in practice), towards one light.
        #[test]
        fn shadow_packets_equal_single_shadow_rays(
            coords in proptest::collection::vec(-3.0f32..3.0, 9..450),
            spheres in proptest::collection::vec((proptest::array::uniform3(-3.0f32..3.0), 0.1f32..1.5), 1..6),
            plane in any::<bool>(),
            light in proptest::array::uniform3(-8.0f32..8.0),
            centre in proptest::array::uniform3(-2.0f32..2.0),
            points in proptest::collection::vec((proptest::array::uniform3(-0.5f32..0.5), any::<bool>()), 1..9),
        ) {
            let scene = mixed_scene(&coords, &spheres, plane);
            let first = spheres[0];
            let tracer = Tracer::new(&scene);
            let light = Vec3::from(light);
            let (mut rays, mut t_max) = (Vec::new(), Vec::new());
            for (offset, on_sphere) in points {
                let p = Vec3::from(centre) + Vec3::from(offset);
                let p = match (on_sphere, (p - Vec3::from(first.0)).try_normalize()) {
                    (true, Some(n)) => {
                        let q = Vec3::from(first.0) + first.1 * n;
                        offset_origin(q, n, light - q)
                    }
                    _ => p,
                };
                let Some(d) = (light - p).try_normalize() else { continue };
                rays.push(Ray::new(p, d));
                t_max.push((light - p).length() * (1.0 - 1e-5));
            }
            prop_assume!(!rays.is_empty());
            let packet = tracer.occluded_rays(&rays, &t_max);
            for (r, ray) in rays.iter().enumerate() {
                prop_assert_eq!(packet >> r & 1 == 1, tracer.occluded(ray, t_max[r]), "ray {} of {}", r, rays.len());
            }
        }
    }

    /// The image of every scene in `scenes/` with the hits shaded in batches
    /// (the image alone) has the bits of the one shaded hit by hit (a term
    /// image asked for beside it takes that path): shadows on and off, one
    /// and four samples, each shading method.
    #[test]
    fn batched_shading_gives_the_hit_by_hit_image() {
        use crate::scene::{Aov, Shading};
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes");
        let mut paths: Vec<std::path::PathBuf> = [root.clone(), root.join("gallery")]
            .iter()
            .flat_map(|dir| {
                std::fs::read_dir(dir)
                    .expect("scenes/")
                    .map(|e| e.expect("an entry").path())
            })
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
        let mut checked = 0;
        for path in paths {
            let base = crate::io::load_scene(&path).expect("a scene of the repo");
            for (shadows, samples, shading) in [
                (true, 1, Shading::Phong),
                (false, 4, Shading::Flat),
                (true, 4, Shading::Gouraud),
            ] {
                let mut scene = base.clone();
                scene.image.width = 64;
                scene.image.height = 48;
                scene.image.samples = samples;
                scene.render.shadows = shadows;
                scene.render.shading = shading;
                scene.render.aovs.clear();
                let (batched, _, stats) = render(&scene, &crate::progress::NoProgress);
                scene.render.aovs = vec![Aov::Ambient];
                let (single, _, single_stats) = render(&scene, &crate::progress::NoProgress);
                let bits = |f: &Film| {
                    f.pixels
                        .iter()
                        .flat_map(|p| p.to_array())
                        .map(f32::to_bits)
                        .collect::<Vec<_>>()
                };
                assert!(
                    bits(&batched) == bits(&single),
                    "{} ({shadows}, {samples}, {shading:?})",
                    path.display()
                );
                assert_eq!(
                    stats.shadow_rays,
                    single_stats.shadow_rays,
                    "{}",
                    path.display()
                );
                checked += 1;
            }
        }
        assert!(checked >= 80, "only {checked} renders of scenes/");
    }

    #[test]
    fn rays_from_inside_a_closed_mesh_always_hit() {
        let scene = scene_of(vec![Mesh::uv_sphere(Vec3::ZERO, 1.0, 37)]);
        let tracer = Tracer::new(&scene);
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32 * 2.0 - 1.0
        };
        for _ in 0..20_000 {
            let origin = Vec3::new(next(), next(), next()) * 0.3;
            let Some(dir) = Vec3::new(next(), next(), next()).try_normalize() else {
                continue;
            };
            let ray = Ray::new(origin, dir);
            assert!(
                tracer
                    .closest_hit(&ray, 0.0, f32::INFINITY, false)
                    .is_some(),
                "ray {ray:?} escaped"
            );
        }
    }
}
