//! Primary hits shaded eight at a time: the hits of a tile whose material
//! fits [`wide::shade::shade_visible`] (point lights, a constant ambient
//! light, no textures, vertex colours or mirror, no term images) wait in a
//! batch per material (sphere and triangle hits as what their surface is
//! made of); a full batch finds its eight surfaces at once, casts its shadow
//! rays light by light as one packet
//! ([`Tracer::occluded_rays`](super::Tracer::occluded_rays)) and is lit by
//! the 8-wide model. Every step is a lane of what [`Context::pixel_sample`]
//! does for one hit — the same surface, the same shadow rays, the model's
//! operations in the same order — so each pixel keeps its bits; everything
//! else goes through `pixel_sample`.

use super::{Context, Hit, Primary, shadow_query};
use crate::illumination::{Lighting, batch_model, sample_light};
use crate::math::{Ray, Rgb};
use crate::scene::{MaterialId, Scene, Shading, Shape};
use crate::wide::{self, LANES};
use glam::Vec3;

/// The most lights a batch takes (one visibility mask each).
const MAX_LIGHTS: usize = 32;

/// Batches a tile keeps waiting at once; a hit of another material flushes
/// the oldest (a part-filled batch gives the same bits).
const WAITING: usize = 8;

/// Per material, the model of [`wide::shade()`] when its hits may be batched.
pub(super) fn models(scene: &Scene, lighting: &Lighting) -> Vec<Option<wide::Model>> {
    let terms = scene.render.terms;
    scene
        .materials
        .iter()
        .map(|m| {
            let mirror = terms.mirror && m.mirror != Rgb::ZERO;
            let fits = !m.maps.any() && !mirror && lighting.lights.len() <= MAX_LIGHTS;
            fits.then(|| batch_model(lighting, m)).flatten()
        })
        .collect()
}

/// Hits of one material waiting to be shaded.
struct Batch {
    material: MaterialId,
    len: usize,
    /// P, N (facing the ray) and V per lane.
    points: wide::Points,
    /// The geometric normal facing the ray, for the shadow rays' origins.
    geometric: [Vec3; LANES],
    /// Where each lane's value goes.
    dest: [usize; LANES],
    /// The lanes that hit a sphere, whose P, N and geometric normal wait to
    /// be found eight at a time ([`Batch::sphere_surfaces`]) from the ray's
    /// origin and `t`, and the sphere's centre and radius.
    spheres: u8,
    origin: [[f32; LANES]; 3],
    t: [f32; LANES],
    center: [[f32; LANES]; 3],
    radius: [f32; LANES],
    /// The lanes that hit a triangle, whose surface waits likewise
    /// ([`Batch::triangle_surfaces`]): its edges, its corners' vertex
    /// normals and the hit's barycentric weights (and `origin`, `t`).
    triangles: u8,
    e1: [[f32; LANES]; 3],
    e2: [[f32; LANES]; 3],
    corner_normals: [[[f32; LANES]; 3]; 3],
    weights: [[f32; LANES]; 3],
}

/// `q` normalised as glam's `try_normalize` does it (`q · (1 / |q|)` where
/// that reciprocal is finite and positive), else `fallback`; without
/// branches, so that a loop over lanes of it compiles to vector code.
#[inline(always)]
fn normalized_or(q: [f32; 3], fallback: [f32; 3]) -> [f32; 3] {
    let rcp = 1.0 / (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    let ok = rcp.is_finite() & (rcp > 0.0);
    [0, 1, 2].map(|k| if ok { q[k] * rcp } else { fallback[k] })
}

/// Three components of eight lanes: `[k][i]` is component `k` of lane `i`.
type Rows = [[f32; LANES]; 3];

/// Copies the lanes of `mask` of the positions, shading normals and
/// geometric normals `(p, n, g)` found for them into the batch's points.
fn take_lanes(
    mask: u8,
    (p, n, g): (&Rows, &Rows, &Rows),
    points: &mut wide::Points,
    geometric: &mut [Vec3; LANES],
) {
    let mut m = mask;
    while m != 0 {
        let i = m.trailing_zeros() as usize;
        m &= m - 1;
        for k in 0..3 {
            points.p[k][i] = p[k][i];
            points.n[k][i] = n[k][i];
        }
        geometric[i] = Batch::lane(g, i);
    }
}

impl Batch {
    fn new(material: MaterialId) -> Self {
        Batch {
            material,
            len: 0,
            points: wide::Points::default(),
            geometric: [Vec3::ZERO; LANES],
            dest: [0; LANES],
            spheres: 0,
            origin: [[0.0; LANES]; 3],
            t: [0.0; LANES],
            center: [[0.0; LANES]; 3],
            radius: [1.0; LANES],
            triangles: 0,
            e1: [[0.0; LANES]; 3],
            e2: [[0.0; LANES]; 3],
            corner_normals: [[[0.0; LANES]; 3]; 3],
            weights: [[0.0; LANES]; 3],
        }
    }

    /// A triangle hit at `t` along `ray`, the triangle's edges `e1`, `e2`,
    /// its corners' vertex normals and the hit's weights: its surface is
    /// found at the flush.
    #[allow(clippy::too_many_arguments)]
    fn push_triangle(
        &mut self,
        dest: usize,
        ray: &Ray,
        t: f32,
        (e1, e2): (Vec3, Vec3),
        normals: [Vec3; 3],
        weights: Vec3,
    ) {
        let i = self.push_ray(dest, ray, t);
        for k in 0..3 {
            self.e1[k][i] = e1[k];
            self.e2[k][i] = e2[k];
            self.weights[k][i] = weights[k];
            for (c, n) in normals.iter().enumerate() {
                self.corner_normals[c][k][i] = n[k];
            }
        }
        self.triangles |= 1 << i;
    }

    /// The surface of each triangle lane as `Tracer::surface` finds it for
    /// one hit — P = o + t·d, the face normal e1 × e2 normalised (+y where
    /// that fails), the shading normal the corners' normals weighted and
    /// normalised (the face normal where that fails; the face normal itself
    /// when `flat`), both turned to face the ray — as loops over the lanes
    /// without branches.
    fn triangle_surfaces(
        &self,
        flat: bool,
        points: &mut wide::Points,
        geometric: &mut [Vec3; LANES],
    ) {
        let (mut p, mut g, mut n) = ([[0f32; LANES]; 3], [[0f32; LANES]; 3], [[0f32; LANES]; 3]);
        for i in 0..LANES {
            let d = [0, 1, 2].map(|k| -self.points.v[k][i]);
            let at = [0, 1, 2].map(|k| self.origin[k][i] + self.t[i] * d[k]);
            let (a, b) = (
                [0, 1, 2].map(|k| self.e1[k][i]),
                [0, 1, 2].map(|k| self.e2[k][i]),
            );
            let cross = [
                a[1] * b[2] - b[1] * a[2],
                a[2] * b[0] - b[2] * a[0],
                a[0] * b[1] - b[0] * a[1],
            ];
            let face = normalized_or(cross, Vec3::Y.to_array());
            let w = [0, 1, 2].map(|c| self.weights[c][i]);
            let c = &self.corner_normals;
            let sum = [0, 1, 2].map(|k| c[0][k][i] * w[0] + c[1][k][i] * w[1] + c[2][k][i] * w[2]);
            let shading = if flat { face } else { normalized_or(sum, face) };
            let flipped = face[0] * d[0] + face[1] * d[1] + face[2] * d[2] > 0.0;
            let side = if flipped { -1.0 } else { 1.0 };
            for k in 0..3 {
                p[k][i] = at[k];
                g[k][i] = side * face[k];
                n[k][i] = side * shading[k];
            }
        }
        take_lanes(self.triangles, (&p, &n, &g), points, geometric);
    }

    /// A sphere hit at `t` along `ray`: its surface is found at the flush.
    fn push_sphere(&mut self, dest: usize, ray: &Ray, t: f32, center: Vec3, radius: f32) {
        let i = self.push_ray(dest, ray, t);
        for k in 0..3 {
            self.center[k][i] = center[k];
        }
        self.radius[i] = radius;
        self.spheres |= 1 << i;
    }

    /// A new lane for a hit at `t` along `ray` whose surface waits: V, the
    /// ray's origin and `t`, and where its value goes.
    fn push_ray(&mut self, dest: usize, ray: &Ray, t: f32) -> usize {
        let i = self.len;
        for k in 0..3 {
            self.points.v[k][i] = -ray.direction[k];
            self.origin[k][i] = ray.origin[k];
        }
        self.t[i] = t;
        self.dest[i] = dest;
        self.len += 1;
        i
    }

    /// The surface of each sphere lane as `Tracer::surface` finds it for
    /// one hit — P = o + t·d, N = ((P − c) / r) normalised (+y where that
    /// fails), both normals turned to face the ray — as loops over the
    /// lanes without branches, which compile to vector instructions.
    fn sphere_surfaces(&self, points: &mut wide::Points, geometric: &mut [Vec3; LANES]) {
        let (mut p, mut n) = ([[0f32; LANES]; 3], [[0f32; LANES]; 3]);
        for i in 0..LANES {
            // V is −d, so −V is d, exactly.
            let d = [0, 1, 2].map(|k| -self.points.v[k][i]);
            let at = [0, 1, 2].map(|k| self.origin[k][i] + self.t[i] * d[k]);
            let q = [0, 1, 2].map(|k| (at[k] - self.center[k][i]) / self.radius[i]);
            let unit = normalized_or(q, Vec3::Y.to_array());
            let flipped = unit[0] * d[0] + unit[1] * d[1] + unit[2] * d[2] > 0.0;
            let side = if flipped { -1.0 } else { 1.0 };
            for k in 0..3 {
                p[k][i] = at[k];
                n[k][i] = side * unit[k];
            }
        }
        // A sphere's geometric normal is its shading normal.
        take_lanes(self.spheres, (&p, &n, &n), points, geometric);
    }

    fn lane(rows: &[[f32; LANES]; 3], i: usize) -> Vec3 {
        Vec3::new(rows[0][i], rows[1][i], rows[2][i])
    }

    fn push(
        &mut self,
        dest: usize,
        position: Vec3,
        normal: Vec3,
        to_viewer: Vec3,
        geometric: Vec3,
    ) {
        let i = self.len;
        for k in 0..3 {
            self.points.p[k][i] = position[k];
            self.points.n[k][i] = normal[k];
            self.points.v[k][i] = to_viewer[k];
        }
        self.geometric[i] = geometric;
        self.dest[i] = dest;
        self.len += 1;
    }
}

/// A tile's values as its primary rays come in: the hits that fit wait in
/// batches, the others are shaded at once by [`Context::pixel_sample`].
struct Shader<'c, 'a> {
    ctx: &'c Context<'a>,
    models: &'c [Option<wide::Model>],
    values: Vec<Rgb>,
    waiting: Vec<Batch>,
}

impl Shader<'_, '_> {
    /// Takes primary ray `p`, whose value goes to `values[k]`.
    #[inline]
    fn add(&mut self, k: usize, p: &Primary) {
        let Some((t, hit)) = p.hit else { return };
        let ctx = self.ctx;
        let scene = ctx.tracer.scene;
        if let Hit::Sphere { index } = hit.0 {
            // A sphere has no vertex colours: its material decides.
            let sphere = &ctx.tracer.spheres[index as usize];
            let material = scene.objects[sphere.object].material;
            if self.models[material as usize].is_none() {
                self.values[k] = ctx.pixel_sample(p, None, None);
                return;
            }
            let (center, radius) = (sphere.a, sphere.b.x);
            let at = self.batch(material);
            self.waiting[at].push_sphere(k, &p.ray, t, center, radius);
            self.full(at);
        } else if let Hit::Triangle { block, lane, u, v } = hit.0 {
            let tracer = ctx.tracer;
            let index = tracer.block_first[block as usize] + lane as u32;
            let (m, local) = tracer.ranges.locate(tracer.triangle_ids[index as usize]);
            let (shape, _, object) = tracer.meshes[m];
            let material = scene.objects[object].material;
            let Shape::Mesh(mesh) = shape else {
                unreachable!("a mesh's triangle")
            };
            if self.models[material as usize].is_none() || !mesh.colors.is_empty() {
                self.values[k] = ctx.pixel_sample(p, None, None);
                return;
            }
            let (_, e1, e2) = tracer.blocks[block as usize].get(lane as usize);
            // Flat shading reads no vertex normal (nor does `Tracer::surface`).
            let normals = if scene.render.shading == Shading::Flat {
                [Vec3::ZERO; 3]
            } else {
                let [a, b, c] = mesh.triangles[local as usize];
                let n = &mesh.normals;
                [n[a as usize], n[b as usize], n[c as usize]]
            };
            let weights = Vec3::new(1.0 - u - v, u, v);
            let at = self.batch(material);
            self.waiting[at].push_triangle(k, &p.ray, t, (e1, e2), normals, weights);
            self.full(at);
        } else {
            // A plane: its surface at once (it is one subtraction away).
            let s = ctx.tracer.surface(&p.ray, t, hit, scene.render.shading);
            let material = scene.objects[s.object].material;
            if self.models[material as usize].is_none() || s.geometry.color.is_some() {
                self.values[k] = ctx.pixel_sample(p, None, None);
                return;
            }
            let to_viewer = -p.ray.direction;
            let at = self.batch(material);
            self.waiting[at].push(k, s.position, s.normal, to_viewer, s.geometric);
            self.full(at);
        }
    }

    /// Shades batch `at` if it is full, and empties it.
    #[inline]
    fn full(&mut self, at: usize) {
        let batch = &mut self.waiting[at];
        if batch.len == LANES {
            self.ctx.flush(batch, self.models, &mut self.values);
            batch.len = 0;
            batch.spheres = 0;
            batch.triangles = 0;
        }
    }

    /// Where the waiting batch of `material` is (a new one if none waits;
    /// the oldest is flushed to make room).
    fn batch(&mut self, material: MaterialId) -> usize {
        if let Some(at) = self.waiting.iter().position(|b| b.material == material) {
            return at;
        }
        if self.waiting.len() == WAITING {
            let oldest = self.waiting.remove(0);
            self.ctx.flush(&oldest, self.models, &mut self.values);
        }
        self.waiting.push(Batch::new(material));
        self.waiting.len() - 1
    }

    /// The values, once every primary ray has come in.
    fn finish(mut self) -> Vec<Rgb> {
        for batch in &self.waiting {
            self.ctx.flush(batch, self.models, &mut self.values);
        }
        self.values
    }
}

impl Context<'_> {
    /// The final intensity of each primary ray of the pixels `x0..x1` ×
    /// `y0..y1` (row by row, the samples of a pixel together), as
    /// [`Context::pixel_sample`] gives it (without records or term images),
    /// with the hits on materials that have a model in `models` shaded in
    /// batches, once the whole tile is traced. (Shading each packet as it
    /// came from the walk measured 3–4 % slower on the torus.)
    pub(super) fn shade_tile(
        &self,
        x0: u32,
        y0: u32,
        x1: u32,
        y1: u32,
        offsets: &[glam::Vec2],
        models: &[Option<wide::Model>],
    ) -> Vec<Rgb> {
        let n = ((x1 - x0) * (y1 - y0)) as usize * offsets.len();
        let mut shader = Shader {
            ctx: self,
            models,
            values: vec![self.tracer.scene.image.background; n],
            waiting: Vec::with_capacity(WAITING),
        };
        for (k, p) in self
            .primary_hits(x0, y0, x1, y1, offsets)
            .iter()
            .enumerate()
        {
            shader.add(k, p);
        }
        shader.finish()
    }

    /// Shades `batch` into `values`: its shadow rays light by light, then
    /// the model for its lanes, then the depth cue.
    fn flush(&self, batch: &Batch, models: &[Option<wide::Model>], values: &mut [Rgb]) {
        let n = batch.len;
        if n == 0 {
            return;
        }
        let model = models[batch.material as usize]
            .as_ref()
            .expect("a batched material");
        let (mut points, mut geometric) = (batch.points, batch.geometric);
        if batch.spheres != 0 {
            batch.sphere_surfaces(&mut points, &mut geometric);
        }
        if batch.triangles != 0 {
            let flat = self.tracer.scene.render.shading == Shading::Flat;
            batch.triangle_surfaces(flat, &mut points, &mut geometric);
        }
        let terms = self.tracer.scene.render.terms;
        let lights = self.lighting.lights;
        let mut visible = [u8::MAX; MAX_LIGHTS];
        // The model casts no shadow ray when neither term that needs light is on.
        let shadows = self.tracer.scene.render.shadows && (terms.diffuse || terms.specular);
        if shadows {
            for (j, light) in lights.iter().enumerate() {
                let mut rays = [Ray::new(Vec3::ZERO, Vec3::X); LANES];
                let mut t_max = [0.0f32; LANES];
                let mut lane_of = [0usize; LANES];
                let mut q = 0;
                for (i, &geometric) in geometric.iter().enumerate().take(n) {
                    let point = Batch::lane(&points.p, i);
                    let Some(ls) = sample_light(light, point, terms.attenuation) else {
                        continue;
                    };
                    // Only a light in front of the point is asked about.
                    let facing = Batch::lane(&points.n, i).dot(ls.to_light) > 0.0;
                    if !facing {
                        continue;
                    }
                    (rays[q], t_max[q]) = shadow_query(point, geometric, &ls);
                    lane_of[q] = i;
                    q += 1;
                }
                if q == 0 {
                    continue;
                }
                self.counts.shadow.set(self.counts.shadow.get() + q as u64);
                let blocked = self.tracer.occluded_rays(&rays[..q], &t_max[..q]);
                for (r, &i) in lane_of[..q].iter().enumerate() {
                    if blocked & (1 << r) != 0 {
                        visible[j] &= !(1 << i);
                    }
                }
            }
        }
        let visible = if shadows {
            &visible[..lights.len()]
        } else {
            &[]
        };
        let out = wide::shade::shade_visible(model, &points, visible);
        for i in 0..n {
            let intensity = Rgb::new(out[0][i], out[1][i], out[2][i]);
            let depth = self.view.depth(Batch::lane(&points.p, i));
            values[batch.dest[i]] = self.lighting.depth_cue(intensity, depth);
        }
    }
}
