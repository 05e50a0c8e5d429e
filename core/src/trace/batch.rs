//! Primary hits shaded eight at a time: the hits of a tile whose material
//! fits [`wide::shade_visible`] (point lights, a constant ambient light, no
//! textures, vertex colours or mirror, no term images) wait in a batch per
//! material; a full batch casts its shadow rays light by light as one
//! packet ([`Tracer::occluded_rays`]) and is lit by the 8-wide model. Every
//! step is a lane of what [`Context::pixel_sample`] does for one hit — the
//! same surface, the same shadow rays, the model's operations in the same
//! order — so each pixel keeps its bits; everything else goes through
//! `pixel_sample`.

use super::{Context, Primary, shadow_query};
use crate::illumination::{Lighting, batch_model, sample_light};
use crate::math::{Ray, Rgb};
use crate::scene::{MaterialId, Scene};
use crate::wide::{self, LANES};
use glam::Vec3;

/// The most lights a batch takes (one visibility mask each).
const MAX_LIGHTS: usize = 32;

/// Batches a tile keeps waiting at once; a hit of another material flushes
/// the oldest (a part-filled batch gives the same bits).
const WAITING: usize = 8;

/// Per material, the model of [`wide::shade`] when its hits may be batched.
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
}

impl Batch {
    fn new(material: MaterialId) -> Self {
        Batch {
            material,
            len: 0,
            points: wide::Points::default(),
            geometric: [Vec3::ZERO; LANES],
            dest: [0; LANES],
        }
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
        let s = ctx.tracer.surface(&p.ray, t, hit, scene.render.shading);
        let material = scene.objects[s.object].material;
        if self.models[material as usize].is_none() || s.geometry.color.is_some() {
            self.values[k] = ctx.pixel_sample(p, None, None);
            return;
        }
        let at = match self.waiting.iter().position(|b| b.material == material) {
            Some(at) => at,
            None => {
                if self.waiting.len() == WAITING {
                    let oldest = self.waiting.remove(0);
                    ctx.flush(&oldest, self.models, &mut self.values);
                }
                self.waiting.push(Batch::new(material));
                self.waiting.len() - 1
            }
        };
        let batch = &mut self.waiting[at];
        batch.push(k, s.position, s.normal, -p.ray.direction, s.geometric);
        if batch.len == LANES {
            ctx.flush(batch, self.models, &mut self.values);
            batch.len = 0;
        }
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
        for (k, p) in self.primary_hits(x0, y0, x1, y1, offsets).iter().enumerate() {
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
                for i in 0..n {
                    let point = Batch::lane(&batch.points.p, i);
                    let Some(ls) = sample_light(light, point, terms.attenuation) else {
                        continue;
                    };
                    // Only a light in front of the point is asked about.
                    let facing = Batch::lane(&batch.points.n, i).dot(ls.to_light) > 0.0;
                    if !facing {
                        continue;
                    }
                    (rays[q], t_max[q]) = shadow_query(point, batch.geometric[i], &ls);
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
        let out = wide::shade::shade_visible(model, &batch.points, visible);
        for i in 0..n {
            let intensity = Rgb::new(out[0][i], out[1][i], out[2][i]);
            let depth = self.view.depth(Batch::lane(&batch.points.p, i));
            values[batch.dest[i]] = self.lighting.depth_cue(intensity, depth);
        }
    }
}
