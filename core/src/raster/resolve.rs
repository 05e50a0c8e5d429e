//! The resolve pass: each visible sample of a tile's visibility buffer is
//! shaded once — flat and Gouraud from the intensities lit before the scan,
//! Phong at the sample with the interpolated normal (eight samples at a time
//! through `wide::shade`, [`Batch`]), spheres and planes on their exact
//! surface — with the short path for tiles whose samples all see one part
//! ([`fast_part`]) and the term images beside the image.

use super::*;

/// Shades the visible samples of a tile.
pub(super) struct Resolver<'a> {
    pub(super) parts: &'a [Part<'a>],
    pub(super) ranges: &'a TriangleRanges,
    pub(super) view: &'a View,
    pub(super) lighting: &'a Lighting<'a>,
    pub(super) shading: Shading,
    pub(super) background: Rgb,
    pub(super) pattern: &'a SamplePattern,
    /// Per part: whether [`Resolver::fast_sample`] computes its samples
    /// (see [`fast_part`]).
    pub(super) fast: Vec<bool>,
    /// Per part, Phong on the short path: the model for 8 samples at once
    /// (see [`batch_model`]), where the lights and material allow it.
    pub(super) models: Vec<Option<wide::Model>>,
}

/// Phong samples waiting to be shaded 8 at a time, all of one part.
pub(super) struct Batch {
    pub(super) slot: usize,
    pub(super) len: usize,
    pub(super) points: wide::Points,
    /// Where each lane's value goes, and its position (for the depth cue).
    pub(super) dest: [usize; wide::LANES],
    pub(super) position: [Vec3; wide::LANES],
}

impl Batch {
    pub(super) fn new() -> Self {
        Batch {
            slot: 0,
            len: 0,
            points: wide::Points::default(),
            dest: [0; wide::LANES],
            position: [Vec3::ZERO; wide::LANES],
        }
    }

    #[inline]
    pub(super) fn push(&mut self, slot: usize, dest: usize, sample: &SurfaceSample) {
        let i = self.len;
        self.slot = slot;
        self.dest[i] = dest;
        self.position[i] = sample.position;
        for (k, (p, (n, v))) in sample
            .position
            .to_array()
            .into_iter()
            .zip(
                sample
                    .normal
                    .to_array()
                    .into_iter()
                    .zip(sample.to_viewer.to_array()),
            )
            .enumerate()
        {
            self.points.p[k][i] = p;
            self.points.n[k][i] = n;
            self.points.v[k][i] = v;
        }
        self.len += 1;
    }
}

/// Whether the samples of `part` can take the resolve's short path, which
/// computes the same values as [`Resolver::shade_sample`] with what it has
/// kept of the last triangle: no textures (their tint and footprint are per
/// pixel), and for Phong a mesh without vertex colours (spheres and planes
/// are shaded on their exact surface).
pub(super) fn fast_part(part: &Part, shading: Shading) -> bool {
    !part.material.maps.any()
        && (shading != Shading::Phong
            || matches!(part.shape, Shape::Mesh(_)) && part.mesh.colors.is_empty())
}

/// The perspective-correct barycentric weights of the point `(1 − u − v)·p0
/// + u·p1 + v·p2`, clamped into the triangle and renormalised.
#[inline]
pub(super) fn normalized_weights(u: f32, v: f32) -> Vec3 {
    let w = Vec3::new(1.0 - u - v, u, v).max(Vec3::ZERO);
    w / (w.x + w.y + w.z).max(f32::MIN_POSITIVE)
}

/// What the resolve keeps of the triangle it saw last: consecutive samples
/// mostly see the same one, and everything here depends on the triangle
/// alone (the eye is every primary ray's origin in perspective).
#[derive(Clone, Copy)]
pub(super) struct Seen {
    /// The triangle id, with [`BACK_FACE`]; [`EMPTY`] before the first.
    pub(super) id: u32,
    pub(super) slot: usize,
    pub(super) fast: bool,
    /// The corners.
    pub(super) p: [Vec3; 3],
    /// The edges `p1 − p0` and `p2 − p0`.
    pub(super) e1: Vec3,
    pub(super) e2: Vec3,
    /// `eye − p0` and its cross product with `e1`: the parts of the ray–plane
    /// test that depend only on the triangle (perspective only).
    pub(super) tv: Vec3,
    pub(super) qv: Vec3,
    /// Gouraud: the corners' intensities (on the side seen); Phong: the
    /// corners' normals; flat: the polygon's intensity three times.
    pub(super) corner: [Vec3; 3],
    /// Phong: the geometric normal, where the interpolated one cancels out.
    pub(super) geometric: Vec3,
}

impl Seen {
    pub(super) const NONE: Seen = Seen {
        id: EMPTY,
        slot: 0,
        fast: false,
        p: [Vec3::ZERO; 3],
        e1: Vec3::ZERO,
        e2: Vec3::ZERO,
        tv: Vec3::ZERO,
        qv: Vec3::ZERO,
        corner: [Vec3::ZERO; 3],
        geometric: Vec3::ZERO,
    };

    /// The ray–plane test's share of the triangle with corners `p`, for rays
    /// from `eye`.
    #[inline]
    pub(super) fn set_corners(&mut self, p: [Vec3; 3], eye: Vec3) {
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let tv = eye - p[0];
        self.p = p;
        self.e1 = e1;
        self.e2 = e2;
        self.tv = tv;
        self.qv = tv.cross(e1);
    }

    /// The weights of the point where `ray` meets the triangle's plane, as
    /// [`Ray::triangle_plane_hit`] and [`normalized_weights`] compute them
    /// (the same operations on the same values, so the same bits).
    #[inline(always)]
    pub(super) fn weights(&self, ray: &crate::math::Ray, orthographic: bool) -> Vec3 {
        let (tv, qv) = if orthographic {
            let tv = ray.origin - self.p[0];
            (tv, tv.cross(self.e1))
        } else {
            (self.tv, self.qv)
        };
        let pv = ray.direction.cross(self.e2);
        let det = self.e1.dot(pv);
        if !(det.abs() >= crate::math::MIN_TRIANGLE_DETERMINANT && det.is_finite()) {
            return Vec3::splat(1.0 / 3.0);
        }
        let inv = 1.0 / det;
        let u = tv.dot(pv) * inv;
        let v = ray.direction.dot(qv) * inv;
        normalized_weights(u, v)
    }
}

/// A sample's triangle and where on it, as [`Resolver::shade_sample`]
/// found them: the part, the triangle (local index and corners), the
/// perspective-correct weights and the point they give, the face seen, and
/// the primary ray through the sample.
pub(super) struct SampleAt<'p, 'a> {
    pub(super) part: &'p Part<'a>,
    pub(super) local: u32,
    pub(super) tri: [u32; 3],
    pub(super) weights: Vec3,
    pub(super) position: Vec3,
    pub(super) back: bool,
    pub(super) ray: crate::math::Ray,
    pub(super) x: f32,
    pub(super) y: f32,
}

impl SampleAt<'_, '_> {
    /// The barycentric mix of three corner values.
    #[inline(always)]
    fn lerp<T: std::ops::Mul<f32, Output = T> + std::ops::Add<Output = T>>(
        &self,
        a: T,
        b: T,
        c: T,
    ) -> T {
        a * self.weights.x + b * self.weights.y + c * self.weights.z
    }

    fn hit(&self) -> ShapeHit {
        ShapeHit::Triangle {
            index: self.local,
            weights: self.weights,
        }
    }

    fn sign(&self) -> f32 {
        if self.back { -1.0 } else { 1.0 }
    }
}

/// What shading found at a sample, before depth cueing: the intensity, the
/// point (moved onto a sphere's or plane's exact surface for Phong), the
/// normal, the terms, and what explain records.
pub(super) struct Shaded {
    intensity: Rgb,
    position: Vec3,
    normal: Vec3,
    terms: Option<TermContributions>,
    detail: Option<(Vec<LightTerm>, TermContributions)>,
    interpolation: Option<Interpolation>,
    uv: Option<glam::Vec2>,
    tint: Tint,
    albedo: Rgb,
}

impl Resolver<'_> {
    /// Writes the tile's pixels into `rows` (the tile's rows of the image,
    /// clipped to it), each the mean of its samples, and into `terms[i]` the
    /// same rows of the term image `aovs[i]`.
    #[inline(never)]
    pub(super) fn resolve(
        &self,
        buffer: &TileBuffer,
        rows: &mut [&mut [Rgb]],
        terms: &mut [Vec<&mut [Rgb]>],
        aovs: &[Aov],
    ) {
        // A pixel no triangle covers is the background, computed as
        // `resolve_pixel` would (the same sum and division, so the same bits).
        let samples = self.pattern.offsets.len();
        let mut empty = Rgb::ZERO;
        for _ in 0..samples {
            empty += self.background;
        }
        let empty = empty / samples as f32;
        if aovs.is_empty() {
            // Column by column, as the buffer lies, and only where a triangle
            // covers a sample; the film starts as the background, so where
            // that is what an empty pixel computes to the pixel is left alone.
            let prefilled =
                empty.to_array().map(f32::to_bits) == self.background.to_array().map(f32::to_bits);
            let occupied = buffer.occupied_columns();
            let in_image = u64::MAX >> (64 - rows.len());
            let mut seen = Seen::NONE;
            let batched = self.models.iter().any(Option::is_some);
            let mut pixels = Vec::new();
            for (col, &column) in occupied.iter().take(rows[0].len()).enumerate() {
                let column = column & in_image;
                if !prefilled {
                    for (row, line) in rows.iter_mut().enumerate() {
                        if column >> row & 1 == 0 {
                            line[col] = empty;
                        }
                    }
                }
                let mut left = column;
                while left != 0 {
                    let row = left.trailing_zeros() as usize;
                    left &= left - 1;
                    if batched {
                        pixels.push((col as u32, row as u32));
                    } else {
                        rows[row][col] =
                            self.resolve_pixel_fast(buffer, col as u32, row as u32, &mut seen);
                    }
                }
            }
            if batched {
                self.resolve_batched(buffer, &pixels, rows);
            }
            return;
        }
        let mut list = Vec::new();
        for (row, line) in rows.iter_mut().enumerate() {
            for (col, out) in line.iter_mut().enumerate() {
                let (col, row) = (col as u32, row as u32);
                list.clear();
                *out = self.resolve_pixel(buffer, col, row, None, Some(&mut list));
                for (image, &aov) in terms.iter_mut().zip(aovs) {
                    image[row as usize][col as usize] = TermSample::reduce(aov, &list);
                }
            }
        }
    }

    /// One pixel of the tile: the mean of its samples; with `records`, what
    /// each sample saw is recorded too, and with `terms`, its term-image values.
    pub(super) fn resolve_pixel(
        &self,
        buffer: &TileBuffer,
        col: u32,
        row: u32,
        mut records: Option<&mut Vec<SampleRecord>>,
        mut terms: Option<&mut Vec<TermSample>>,
    ) -> Rgb {
        let samples = self.pattern.offsets.len();
        let mut sum = Rgb::ZERO;
        for s in 0..samples {
            let id = buffer.id_at(col, row, s);
            let (ox, oy) = self.pattern.offset_px(s);
            let mut record = records.as_ref().map(|_| SampleRecord {
                offset: glam::Vec2::new(ox, oy),
                ..Default::default()
            });
            let mut term = terms
                .as_ref()
                .map(|_| TermSample::background(self.view.far));
            let value = if id == EMPTY {
                self.background
            } else {
                self.shade_sample(
                    id,
                    (buffer.x0 + col) as f32 + ox,
                    (buffer.y0 + row) as f32 + oy,
                    record.as_mut(),
                    term.as_mut(),
                )
            };
            sum += value;
            if let (Some(list), Some(mut r)) = (records.as_deref_mut(), record) {
                r.value = value;
                list.push(r);
            }
            if let (Some(list), Some(t)) = (terms.as_deref_mut(), term) {
                list.push(t);
            }
        }
        sum / samples as f32
    }

    /// [`resolve_pixel`](Self::resolve_pixel) without records or term
    /// images: the same sum of the same sample values, through
    /// [`fast_sample`](Self::fast_sample) where the part allows it.
    #[inline]
    pub(super) fn resolve_pixel_fast(
        &self,
        buffer: &TileBuffer,
        col: u32,
        row: u32,
        seen: &mut Seen,
    ) -> Rgb {
        let samples = self.pattern.offsets.len();
        let mut sum = Rgb::ZERO;
        for s in 0..samples {
            let id = buffer.id_at(col, row, s);
            let value = if id == EMPTY {
                self.background
            } else {
                let (ox, oy) = self.pattern.offset_px(s);
                let (x, y) = ((buffer.x0 + col) as f32 + ox, (buffer.y0 + row) as f32 + oy);
                if id != seen.id {
                    self.see(id, seen);
                }
                if seen.fast {
                    self.fast_sample(seen, x, y)
                } else {
                    self.shade_sample(id, x, y, None, None)
                }
            };
            sum += value;
        }
        sum / samples as f32
    }

    /// Keeps in `seen` what [`fast_sample`](Self::fast_sample) needs of
    /// triangle `id`.
    #[inline]
    pub(super) fn see(&self, id: u32, seen: &mut Seen) {
        let back = id & BACK_FACE != 0;
        let (slot, local) = self.ranges.locate(id & !BACK_FACE);
        seen.id = id;
        seen.slot = slot;
        seen.fast = self.fast[slot];
        if !seen.fast {
            return;
        }
        let part = &self.parts[slot];
        let mesh = &part.mesh;
        let local = local as usize;
        let tri = mesh.triangles[local];
        let table = if back { &part.back } else { &part.front };
        seen.corner = match self.shading {
            Shading::Flat => [table[local]; 3],
            Shading::Gouraud => match &part.on_demand {
                Some(lit) => {
                    let sign = if back { -1.0 } else { 1.0 };
                    tri.map(|i| {
                        lit[back as usize][i as usize].get_or(|| {
                            vertex_intensity(
                                mesh,
                                part.material,
                                i as usize,
                                sign,
                                self.view,
                                self.lighting,
                            )
                        })
                    })
                }
                None => tri.map(|i| table[i as usize]),
            },
            Shading::Phong => {
                seen.geometric = mesh.face_normal(local);
                tri.map(|i| mesh.normals[i as usize])
            }
        };
        seen.set_corners(mesh.triangle_positions(local), self.view.eye);
    }

    /// [`see`](Self::see) for Phong, in the batched resolve (a second caller
    /// of `see` cost Gouraud's short path its inlining).
    #[inline]
    pub(super) fn see_phong(&self, id: u32, seen: &mut Seen) {
        let (slot, local) = self.ranges.locate(id & !BACK_FACE);
        seen.id = id;
        seen.slot = slot;
        seen.fast = self.fast[slot];
        if !seen.fast {
            return;
        }
        let mesh = &self.parts[slot].mesh;
        let local = local as usize;
        seen.geometric = mesh.face_normal(local);
        seen.corner = mesh.triangles[local].map(|i| mesh.normals[i as usize]);
        seen.set_corners(mesh.triangle_positions(local), self.view.eye);
    }

    /// [`shade_sample`](Self::shade_sample) without a record or term sample,
    /// for a part [`fast_part`] allows: the same operations on the same
    /// values (so the same bits), with the triangle's share computed once in
    /// [`see`](Self::see).
    #[inline]
    pub(super) fn fast_sample(&self, seen: &Seen, x: f32, y: f32) -> Rgb {
        let flat = self.shading == Shading::Flat;
        let cue = self.lighting.depth_cue.is_some();
        if flat && !cue {
            return seen.corner[0];
        }
        let (ray, _) = self.view.primary_ray(x, y);
        let weights = seen.weights(&ray, self.view.is_orthographic());
        let lerp = |[a, b, c]: [Vec3; 3]| a * weights.x + b * weights.y + c * weights.z;
        let intensity = match self.shading {
            Shading::Flat => seen.corner[0],
            Shading::Gouraud => lerp(seen.corner),
            Shading::Phong => {
                let sample = self.phong_point(seen, &ray, weights);
                let intensity = shade(&sample, self.lighting, &AlwaysVisible);
                if !cue {
                    return intensity;
                }
                return self
                    .lighting
                    .depth_cue(intensity, self.view.depth(sample.position));
            }
        };
        if !cue {
            return intensity;
        }
        let depth = self.view.depth(lerp(seen.p));
        self.lighting.depth_cue(intensity, depth)
    }

    /// The surface sample Phong shades where `ray` meets the kept triangle,
    /// at `weights`: as [`shade_sample`](Self::shade_sample) finds it.
    #[inline(always)]
    pub(super) fn phong_point(
        &self,
        seen: &Seen,
        ray: &crate::math::Ray,
        weights: Vec3,
    ) -> SurfaceSample<'_> {
        let lerp = |[a, b, c]: [Vec3; 3]| a * weights.x + b * weights.y + c * weights.z;
        let normal = lerp(seen.corner).try_normalize().unwrap_or(seen.geometric);
        SurfaceSample {
            position: lerp(seen.p),
            normal: if seen.id & BACK_FACE != 0 {
                -normal
            } else {
                normal
            },
            to_viewer: -ray.direction,
            material: self.parts[seen.slot].material,
            tint: Tint::NONE,
        }
    }

    /// The resolve of the tile's `pixels` (column, row) for Phong with
    /// [`wide::shade`]: each sample's value into `values` (pixel by pixel,
    /// sample by sample), the model 8 samples at a time where the part has a
    /// [`batch_model`], then each pixel's mean as
    /// [`resolve_pixel_fast`](Self::resolve_pixel_fast) sums it.
    #[inline(never)]
    pub(super) fn resolve_batched(
        &self,
        buffer: &TileBuffer,
        pixels: &[(u32, u32)],
        rows: &mut [&mut [Rgb]],
    ) {
        let samples = self.pattern.offsets.len();
        let mut values = vec![Rgb::ZERO; pixels.len() * samples];
        let mut batch = Batch::new();
        let mut seen = Seen::NONE;
        for (k, &(col, row)) in pixels.iter().enumerate() {
            for s in 0..samples {
                let id = buffer.id_at(col, row, s);
                let dest = k * samples + s;
                if id == EMPTY {
                    values[dest] = self.background;
                    continue;
                }
                let (ox, oy) = self.pattern.offset_px(s);
                let (x, y) = ((buffer.x0 + col) as f32 + ox, (buffer.y0 + row) as f32 + oy);
                if id != seen.id {
                    self.see_phong(id, &mut seen);
                }
                if seen.fast && self.models[seen.slot].is_some() {
                    let (ray, _) = self.view.primary_ray(x, y);
                    let weights = seen.weights(&ray, self.view.is_orthographic());
                    let sample = self.phong_point(&seen, &ray, weights);
                    if batch.len == wide::LANES || (batch.len > 0 && batch.slot != seen.slot) {
                        self.flush(&mut batch, &mut values);
                    }
                    batch.push(seen.slot, dest, &sample);
                } else if seen.fast {
                    let (ray, _) = self.view.primary_ray(x, y);
                    let weights = seen.weights(&ray, self.view.is_orthographic());
                    let sample = self.phong_point(&seen, &ray, weights);
                    let intensity = shade(&sample, self.lighting, &AlwaysVisible);
                    values[dest] = match self.lighting.depth_cue {
                        None => intensity,
                        Some(_) => self
                            .lighting
                            .depth_cue(intensity, self.view.depth(sample.position)),
                    };
                } else {
                    values[dest] = self.shade_sample(id, x, y, None, None);
                }
            }
        }
        self.flush(&mut batch, &mut values);
        for (k, &(col, row)) in pixels.iter().enumerate() {
            let mut sum = Rgb::ZERO;
            for value in &values[k * samples..(k + 1) * samples] {
                sum += *value;
            }
            rows[row as usize][col as usize] = sum / samples as f32;
        }
    }

    /// Shades the waiting samples of `batch` into `values`.
    pub(super) fn flush(&self, batch: &mut Batch, values: &mut [Rgb]) {
        if batch.len == 0 {
            return;
        }
        let model = self.models[batch.slot].as_ref().expect("a batched part");
        let out = wide::shade(model, &batch.points);
        for i in 0..batch.len {
            let intensity = Rgb::new(out[0][i], out[1][i], out[2][i]);
            values[batch.dest[i]] = match self.lighting.depth_cue {
                None => intensity,
                Some(_) => self
                    .lighting
                    .depth_cue(intensity, self.view.depth(batch.position[i])),
            };
        }
        batch.len = 0;
    }

    /// The final (depth-cued) intensity of the sample at raster `(x, y)`
    /// covered by triangle `id`; with `record`, everything the model computed.
    pub(super) fn shade_sample(
        &self,
        id: u32,
        x: f32,
        y: f32,
        record: Option<&mut SampleRecord>,
        term: Option<&mut TermSample>,
    ) -> Rgb {
        let back = id & BACK_FACE != 0;
        let (slot, local) = self.ranges.locate(id & !BACK_FACE);
        let part = &self.parts[slot];
        let [p0, p1, p2] = part.mesh.triangle_positions(local as usize);
        let (ray, _) = self.view.primary_ray(x, y);
        let weights = match ray.triangle_plane_hit(p0, p1 - p0, p2 - p0) {
            Some((_, u, v)) => normalized_weights(u, v),
            None => Vec3::splat(1.0 / 3.0),
        };
        let at = SampleAt {
            part,
            local,
            tri: part.mesh.triangles[local as usize],
            weights,
            position: p0 * weights.x + p1 * weights.y + p2 * weights.z,
            back,
            ray,
            x,
            y,
        };
        let (recording, terms_wanted) = (record.is_some(), term.is_some());
        let shaded = match self.shading {
            Shading::Flat | Shading::Gouraud => {
                self.shade_interpolated(&at, recording, terms_wanted)
            }
            Shading::Phong => self.shade_exact(&at, recording, terms_wanted),
        };
        let depth = self.view.depth(shaded.position);
        let value = self.lighting.depth_cue(shaded.intensity, depth);
        if let Some(t) = term {
            *t = TermSample {
                object: Some(slot),
                terms: shaded.terms.unwrap_or_default(),
                mirror: Rgb::ZERO,
                normal: shaded.normal,
                depth,
                cue: self.lighting.cue_record(depth).map_or(1.0, |c| c.s),
                albedo: shaded.albedo,
            };
        }
        if let Some(r) = record {
            self.record_sample(r, &at, slot, depth, shaded);
        }
        value
    }

    /// Flat and Gouraud at a sample: the intensities lit before the scan
    /// (interpolated for Gouraud), tinted where the material has textures;
    /// with `record`, the anchor or vertices lit again for explain.
    fn shade_interpolated(&self, at: &SampleAt, record: bool, term: bool) -> Shaded {
        let (part, local, tri, weights, x, y) = (at.part, at.local, at.tri, at.weights, at.x, at.y);
        let (mesh, material, position, hit) = (&part.mesh, part.material, at.position, at.hit());
        let (table, side_terms) = match at.back {
            true => (&part.back, &part.back_terms),
            false => (&part.front, &part.front_terms),
        };
        let sign = at.sign();
        let textured = material.maps.any();
        let per_pixel = term || record;
        let mut normal = Vec3::ZERO;
        let terms;
        let mut interpolation = None;
        let mut uv = None;
        let mut tint = Tint::NONE;
        let mut albedo = material.kd;
        let intensity = {
            let flat = self.shading == Shading::Flat;
            if record {
                if flat {
                    let (p, n) = mesh.flat_anchors()[local as usize];
                    let t = vertex_tint(mesh, local as usize, false);
                    let anchor = self.vertex_shade(local, p, sign * n, material, t);
                    debug_assert!(textured || anchor.intensity == table[local as usize]);
                    normal = anchor.normal;
                    interpolation = Some(Interpolation::Flat { anchor });
                } else {
                    let v = tri.map(|i| {
                        let (p, n) = (mesh.positions[i as usize], mesh.normals[i as usize]);
                        let t = vertex_tint(mesh, i as usize, true);
                        self.vertex_shade(i, p, sign * n, material, t)
                    });
                    normal = at
                        .lerp(v[0].normal, v[1].normal, v[2].normal)
                        .normalize_or_zero();
                    interpolation = Some(Interpolation::Gouraud {
                        weights,
                        vertices: Box::new(v),
                    });
                }
            }
            if per_pixel || textured {
                // A sphere's (u, v) only where a texture or a record reads it.
                let uv_read = textured || record;
                let g = part
                    .shape
                    .surface_at_with(position, hit, Shading::Phong, uv_read);
                uv = g.uv;
                if textured {
                    let footprint = self.footprint(at.part.shape, position, hit, g.uv, x, y);
                    tint = material.maps.tint(g.uv, footprint);
                }
                albedo = material.kd * tint.diffuse * g.color.unwrap_or(Rgb::ONE);
            }
            let interpolated = (term || textured).then(|| {
                if flat {
                    side_terms[local as usize]
                } else {
                    let [a, b, c] = tri.map(|i| side_terms[i as usize]);
                    TermContributions {
                        ambient: at.lerp(a.ambient, b.ambient, c.ambient),
                        diffuse: at.lerp(a.diffuse, b.diffuse, c.diffuse),
                        specular: at.lerp(a.specular, b.specular, c.specular),
                        emission: at.lerp(a.emission, b.emission, c.emission),
                    }
                }
            });
            if term {
                normal = if flat {
                    sign * mesh.face_normal(local as usize)
                } else {
                    let n = &mesh.normals;
                    (sign * at.lerp(n[tri[0] as usize], n[tri[1] as usize], n[tri[2] as usize]))
                        .normalize_or_zero()
                };
            }
            match interpolated {
                Some(t) if textured => {
                    let t = t.tinted(tint, material.unlit);
                    terms = Some(t);
                    t.total()
                }
                other => {
                    terms = other;
                    if flat {
                        table[local as usize]
                    } else {
                        at.lerp(
                            table[tri[0] as usize],
                            table[tri[1] as usize],
                            table[tri[2] as usize],
                        )
                    }
                }
            }
        };
        Shaded {
            intensity,
            position,
            normal,
            terms,
            detail: None,
            interpolation,
            uv,
            tint,
            albedo,
        }
    }

    /// Phong at a sample: the model evaluated there with the interpolated
    /// normal, on the exact surface of a sphere or plane.
    fn shade_exact(&self, at: &SampleAt, record: bool, term: bool) -> Shaded {
        let (part, ray, back, x, y) = (at.part, &at.ray, at.back, at.x, at.y);
        let (material, hit) = (part.material, at.hit());
        let textured = material.maps.any();
        let mut position = at.position;
        let mut terms = None;
        let mut detail = None;
        let (normal, uv, tint, albedo);
        let intensity = {
            // Spheres and planes are shaded on their exact surface.
            let exact = match *at.part.shape {
                // A back face of the tessellation (seen through a cut by the
                // near plane, culling off) stands for where the ray leaves.
                Shape::Sphere { center, radius } => ray
                    .sphere_roots(center, radius)
                    .map(|(near, far)| if back { far } else { near }),
                Shape::Plane { point, normal } => {
                    ray.intersect_plane(point, normal, 0.0, f32::INFINITY)
                }
                Shape::Mesh(_) => None,
            };
            if let Some(t) = exact {
                position = ray.at(t);
            }
            let uv_read = textured || record;
            let g = part
                .shape
                .surface_at_with(position, hit, Shading::Phong, uv_read);
            normal = if back { -g.normal } else { g.normal };
            uv = g.uv;
            let footprint = if textured {
                self.footprint(at.part.shape, position, hit, g.uv, x, y)
            } else {
                glam::Vec2::ZERO
            };
            tint = material.tint_at(&g, footprint);
            albedo = material.kd * tint.diffuse;
            let sample = SurfaceSample {
                position,
                normal,
                to_viewer: -ray.direction,
                material,
                tint,
            };
            if record {
                let mut lights = Vec::new();
                let terms =
                    shade_terms_observed(&sample, self.lighting, &AlwaysVisible, &mut lights);
                detail = Some((lights, terms));
                terms.total()
            } else if term {
                let t = shade_terms(&sample, self.lighting, &AlwaysVisible);
                terms = Some(t);
                t.total()
            } else {
                shade(&sample, self.lighting, &AlwaysVisible)
            }
        };
        Shaded {
            intensity,
            position,
            normal,
            terms,
            detail,
            interpolation: None,
            uv,
            tint,
            albedo,
        }
    }

    /// Fills explain's record of a sample from what shading found.
    fn record_sample(
        &self,
        r: &mut SampleRecord,
        at: &SampleAt,
        slot: usize,
        depth: f32,
        shaded: Shaded,
    ) {
        let Shaded {
            intensity,
            position,
            normal,
            detail,
            interpolation,
            uv,
            tint,
            ..
        } = shaded;
        let (material, local, back, ray) = (at.part.material, at.local, at.back, &at.ray);
        r.hit = Some(HitRecord {
            object: slot,
            triangle: Some(local),
            position,
            normal,
            to_viewer: -ray.direction,
            depth,
            back_face: back,
            uv,
            tint,
        });
        r.ambient_light = ambient_at(self.lighting.ambient, position);
        let unlit = material.unlit;
        match (detail, &interpolation) {
            (Some((lights, terms)), _) => {
                r.lights = lights;
                r.terms = terms;
            }
            (None, Some(Interpolation::Flat { anchor })) => {
                r.terms = anchor.terms.tinted(tint, unlit)
            }
            (None, Some(Interpolation::Gouraud { vertices: v, .. })) => {
                let mix = |f: fn(&TermContributions) -> Rgb| {
                    at.lerp(f(&v[0].terms), f(&v[1].terms), f(&v[2].terms))
                };
                r.terms = TermContributions {
                    ambient: mix(|t| t.ambient),
                    diffuse: mix(|t| t.diffuse),
                    specular: mix(|t| t.specular),
                    emission: mix(|t| t.emission),
                }
                .tinted(tint, unlit);
            }
            (None, None) => {}
        }
        r.interpolation = interpolation;
        r.intensity = intensity;
        r.depth_cue = self.lighting.cue_record(depth);
    }

    /// The extent in uv units of pixel `(x, y)`'s image on the surface at a
    /// hit with texture coordinates `uv` (the rays through the next pixels
    /// right and below, as the tracer does): the mipmap level's measure.
    pub(super) fn footprint(
        &self,
        shape: &Shape,
        position: Vec3,
        hit: ShapeHit,
        uv: Option<glam::Vec2>,
        x: f32,
        y: f32,
    ) -> glam::Vec2 {
        let Some(uv) = uv else {
            return glam::Vec2::ZERO;
        };
        let neighbours = [
            self.view.primary_ray(x + 1.0, y).0,
            self.view.primary_ray(x, y + 1.0).0,
        ];
        shape.uv_footprint(position, hit, uv, &neighbours)
    }

    /// The model at a vertex or polygon anchor, recorded (for flat and Gouraud).
    pub(super) fn vertex_shade(
        &self,
        index: u32,
        position: Vec3,
        normal: Vec3,
        m: &Material,
        tint: Tint,
    ) -> VertexShade {
        let sample = vertex_sample(self.view, position, normal, m, tint);
        let mut lights = Vec::new();
        let terms = shade_terms_observed(&sample, self.lighting, &AlwaysVisible, &mut lights);
        VertexShade {
            index,
            position,
            normal,
            ambient_light: ambient_at(self.lighting.ambient, position),
            lights,
            terms,
            intensity: terms.total(),
        }
    }
}
