//! The z-buffer rasterizer: vertex transform, clip, cull, set-up and binning
//! into tiles, scan conversion into a per-tile visibility buffer (depth and
//! triangle id per sample), then a resolve pass that shades each visible
//! sample once.
//!
//! Shading modes choose *where* [`shade`] runs: flat once per
//! polygon (at its centroid), Gouraud once per vertex (the intensities are
//! interpolated with perspective-correct weights), Phong once per sample (with
//! the perspective-correctly interpolated normal; spheres and planes use their
//! exact surface and normal). Depth cueing is atmospheric and applies per
//! sample in every mode. Perspective-correct weights come from intersecting the
//! sample's primary ray with the visible triangle, the same ray the ray tracer
//! casts, so both backends see the same points.
//!
//! Tiles are independent and rasterize their triangles in submission order,
//! so the image is identical for any number of threads.

mod fill;
mod setup;
mod tessellate;

pub use setup::SetupStats;

use crate::Progress;
use crate::film::Film;
use crate::illumination::{
    AlwaysVisible, HitRecord, Interpolation, LightTerm, Lighting, SampleRecord, SurfaceSample,
    TermContributions, TermSample, VertexShade, ambient_at, shade, shade_terms,
    shade_terms_observed,
};
use crate::math::Rgb;
use crate::scene::{
    Aov, Material, Mesh, Scene, Shading, Shape, ShapeHit, Tint, TriangleRanges, View,
};
use crate::wide;
use fill::{EMPTY, TileBuffer};
use glam::{Vec3, Vec4};
use rayon::prelude::*;
use setup::{BACK_FACE, Bins, SamplePattern, TILE, Target, project, setup_chunk};
use std::borrow::Cow;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

/// Triangles per set-up task. Fixed (not derived from the thread count) so
/// that the submission order, and so the image, never depends on it.
const CHUNK: usize = 16 * 1024;

/// What the rasterizer did, and how long each stage took.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RasterStats {
    /// Triangle counts through set-up (spheres and planes included, tessellated).
    pub setup: SetupStats,
    /// Triangles generated for spheres and planes.
    pub tessellated: u64,
    /// Seconds for tessellation and the vertex stage (transform, vertex lighting).
    pub vertex_seconds: f64,
    /// Seconds for set-up and binning.
    pub setup_seconds: f64,
    /// Seconds for scan conversion, shading and assembling the film.
    pub tile_seconds: f64,
}

impl std::fmt::Display for RasterStats {
    /// The lines of `--stats`: the time of each stage and what set-up did
    /// with the triangles.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let s = &self.setup;
        let lines: [(f64, &str); 3] = [
            (
                self.vertex_seconds,
                "vertex stage: tessellation, transform, vertex lighting",
            ),
            (self.setup_seconds, "set-up: clip, cull, bin"),
            (self.tile_seconds, "tiles: scan conversion, shading"),
        ];
        for (i, (secs, what)) in lines.iter().enumerate() {
            let label = if i == 0 { "  stages  " } else { "          " };
            writeln!(f, "{label}  {:10.1} ms  {what}", secs * 1e3)?;
        }
        writeln!(
            f,
            "  triangles {:10}     submitted ({} mesh, {} tessellated spheres/planes)",
            s.submitted,
            s.submitted - self.tessellated,
            self.tessellated
        )?;
        writeln!(
            f,
            "            {:10}     outside the view volume",
            s.outside
        )?;
        writeln!(f, "            {:10}     back faces culled", s.culled)?;
        writeln!(f, "            {:10}     clipped", s.clipped)?;
        writeln!(f, "            {:10}     covering no sample", s.empty)?;
        writeln!(f, "            {:10}     rasterized", s.binned)
    }
}

/// One object's triangles and what shading needs of them.
struct Part<'a> {
    /// The object's mesh, or the tessellation of its sphere or plane.
    mesh: Cow<'a, Mesh>,
    /// The object's own shape: the exact surface behind a tessellation.
    shape: &'a Shape,
    material: &'a Material,
    clip: Vec<Vec4>,
    /// Gouraud: per-vertex intensity for front faces and (culling off) back faces.
    /// Flat: per-triangle intensity for front and back faces.
    front: Vec<Rgb>,
    back: Vec<Rgb>,
    /// With term images: the terms behind `front` and `back`.
    front_terms: Vec<TermContributions>,
    back_terms: Vec<TermContributions>,
    /// Gouraud on the resolve's short path: the vertex intensities for front
    /// and back faces, computed where a visible sample first needs them
    /// (instead of `front` and `back`, which stay empty).
    on_demand: Option<[Vec<LitVertex>; 2]>,
}

/// A vertex intensity computed on first use, by whichever tile needs it
/// first: the bits of r, g, b, then 1 once they are stored. Two tiles may
/// compute the same vertex at once; both store the same bits.
#[derive(Default)]
struct LitVertex([AtomicU32; 4]);

impl LitVertex {
    #[inline]
    fn get_or(&self, compute: impl FnOnce() -> Rgb) -> Rgb {
        let c = &self.0;
        if c[3].load(Ordering::Acquire) != 0 {
            let bits = [0, 1, 2].map(|k| f32::from_bits(c[k].load(Ordering::Relaxed)));
            return Rgb::from_array(bits);
        }
        let v = compute();
        for (cell, x) in c.iter().zip(v.to_array()) {
            cell.store(x.to_bits(), Ordering::Relaxed);
        }
        c[3].store(1, Ordering::Release);
        v
    }
}

/// Renders the scene with the z-buffer rasterizer: the image, then one film
/// per term image the settings ask for.
pub fn render(scene: &Scene, progress: &dyn Progress) -> (Film, Vec<Film>, RasterStats) {
    let (film, aovs, stats, _) = run(scene, progress, None);
    (film, aovs, stats)
}

/// The slices of each sphere of `scene` (in the order of its objects) for
/// `view`: by projected size ([`tessellate::sphere_slices`]), under one
/// budget for the whole view ([`tessellate::fit_sphere_budget`]).
fn sphere_slices(scene: &Scene, view: &View) -> Vec<u32> {
    let mut slices: Vec<u32> = scene
        .objects
        .iter()
        .filter_map(|o| match o.shape {
            Shape::Sphere { center, radius } => {
                Some(tessellate::sphere_slices(center, radius, view))
            }
            _ => None,
        })
        .collect();
    tessellate::fit_sphere_budget(&mut slices);
    slices
}

/// The triangles the rasterizer will tessellate `scene`'s spheres and
/// planes into at its image size (as [`render`] cuts them), for the memory
/// estimate.
pub(crate) fn tessellated_triangles(scene: &Scene) -> u64 {
    let view = scene.camera.view(scene.image.width, scene.image.height);
    let planes = scene
        .objects
        .iter()
        .filter(|o| matches!(o.shape, Shape::Plane { .. }))
        .count() as u64;
    let spheres: u64 = sphere_slices(scene, &view)
        .iter()
        .map(|&s| tessellate::sphere_triangles(s))
        .sum();
    spheres + planes * tessellate::PLANE_TRIANGLES
}

/// The pixel at `(x, y)` exactly as [`render`] computes it, and what each of
/// its samples saw: only the pixel's tile is scan-converted.
///
/// # Panics
/// If the pixel lies outside the image.
pub fn probe(scene: &Scene, x: u32, y: u32) -> (Rgb, Vec<SampleRecord>) {
    assert!(x < scene.image.width && y < scene.image.height);
    let (film, _, _, records) = run(scene, &crate::NoProgress, Some((x, y)));
    (film.get(x, y), records)
}

fn run(
    scene: &Scene,
    progress: &dyn Progress,
    probe: Option<(u32, u32)>,
) -> (Film, Vec<Film>, RasterStats, Vec<SampleRecord>) {
    let image = &scene.image;
    let view = scene.camera.view(image.width, image.height);
    let lighting = Lighting::from_scene(scene);
    let settings = &scene.render;
    let mut stats = RasterStats::default();
    let clock = std::time::Instant::now();

    // Geometry: meshes as they are, spheres and planes tessellated for this view.
    let mut parts: Vec<Part> = Vec::with_capacity(scene.objects.len());
    // One tessellation budget for all spheres of the view.
    let mut slices = sphere_slices(scene, &view).into_iter();
    for object in &scene.objects {
        let material = &scene.materials[object.material as usize];
        let shape = &object.shape;
        let mesh = match shape {
            Shape::Mesh(m) => Cow::Borrowed(&**m),
            &Shape::Sphere { center, radius } => {
                let slices = slices.next().unwrap_or(12);
                Cow::Owned(tessellate::sphere(center, radius, slices))
            }
            &Shape::Plane { point, normal } => {
                let reach = tessellate::plane_reach(point, normal, &view);
                Cow::Owned(tessellate::plane(point, normal, view.eye, reach))
            }
        };
        if !matches!(shape, Shape::Mesh(_)) {
            stats.tessellated += mesh.triangles.len() as u64;
        }
        parts.push(Part {
            mesh,
            shape,
            material,
            clip: Vec::new(),
            front: Vec::new(),
            back: Vec::new(),
            front_terms: Vec::new(),
            back_terms: Vec::new(),
            on_demand: None,
        });
    }
    let ranges = TriangleRanges::new(parts.iter().map(|p| p.mesh.triangles.len()));

    // Vertex stage: clip positions. (The intensities of flat and Gouraud shading
    // come after set-up, for the vertices and polygons that visible triangles use.)
    let two_sided = !settings.cull_backfaces;
    for part in &mut parts {
        part.clip = part
            .mesh
            .positions
            .par_iter()
            .map(|&p| view.to_clip(p))
            .collect();
    }

    stats.vertex_seconds = clock.elapsed().as_secs_f64();

    // Set-up and binning, in fixed-size chunks.
    let clock = std::time::Instant::now();
    let pattern = SamplePattern::new(image.samples);
    let target = Target {
        width: image.width,
        height: image.height,
        cull_backfaces: settings.cull_backfaces,
        pattern: &pattern,
        orthographic: view.is_orthographic(),
        near: view.near,
        far: view.far,
    };
    let projected: Vec<_> = parts.iter().map(|p| project(&p.clip, &target)).collect();
    let jobs: Vec<(usize, usize)> = parts
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            (0..p.mesh.triangles.len())
                .step_by(CHUNK)
                .map(move |s| (i, s))
        })
        .collect();
    let bins: Vec<Bins> = jobs
        .par_iter()
        .map(|&(i, start)| {
            let p = &parts[i];
            let end = (start + CHUNK).min(p.mesh.triangles.len());
            setup_chunk(
                &p.clip,
                &projected[i],
                &p.mesh.triangles[start..end],
                ranges.first(i) + start as u32,
                &target,
            )
        })
        .collect();
    for b in &bins {
        stats.setup += b.stats;
    }
    stats.setup_seconds = clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();
    // Gouraud on the resolve's short path lights a vertex where a visible
    // sample first needs it: on the 871k-triangle dragon at 1920×1080 fewer
    // than half the vertices of the triangles that reach the tiles.
    let fast: Vec<bool> = parts
        .iter()
        .map(|p| fast_part(p, settings.shading))
        .collect();
    let on_demand =
        settings.shading == Shading::Gouraud && settings.aovs.is_empty() && probe.is_none();
    for (part, &fast) in parts.iter_mut().zip(&fast) {
        // (Where the lighting fits `wide::shade`, all the vertices of the
        // binned triangles 8 at a time cost fewer instructions than the
        // visible ones one by one: `light_vertices`.)
        if on_demand && fast && gouraud_model(part, &lighting).is_none() {
            let n = part.mesh.positions.len();
            let side = |on: bool| {
                (0..if on { n } else { 0 })
                    .map(|_| LitVertex::default())
                    .collect()
            };
            part.on_demand = Some([side(true), side(two_sided)]);
        }
    }
    if settings.shading != Shading::Phong {
        light_vertices(
            &mut parts,
            &ranges,
            &bins,
            &jobs,
            settings.shading,
            two_sided,
            !settings.aovs.is_empty(),
            &view,
            &lighting,
        );
    }
    stats.vertex_seconds += clock.elapsed().as_secs_f64();
    let clock = std::time::Instant::now();

    // Tiles: scan conversion, then resolve.
    let (tiles_x, tiles_y) = (target.tiles_x(), target.tiles_y());
    let n_tiles = (tiles_x * tiles_y) as usize;
    progress.start(n_tiles as u64);
    let resolver = Resolver {
        parts: &parts,
        ranges: &ranges,
        view: &view,
        lighting: &lighting,
        shading: settings.shading,
        background: image.background,
        pattern: &pattern,
        models: parts
            .iter()
            .zip(&fast)
            .map(|(p, &fast)| {
                let phong = fast && settings.shading == Shading::Phong;
                phong.then(|| batch_model(&lighting, p.material)).flatten()
            })
            .collect(),
        fast,
    };
    let samples = pattern.offsets.len();
    let fill_tile =
        |buffer: &mut TileBuffer, t: usize| scan_tile(buffer, &bins, t, tiles_x, &pattern);
    let mut film = Film::new(image.width, image.height, image.background);
    let mut aov_films: Vec<Film> = settings
        .aovs
        .iter()
        .map(|_| Film::new(image.width, image.height, Rgb::ZERO))
        .collect();
    let mut records = Vec::new();
    if let Some((px, py)) = probe {
        let t = ((py / TILE) * tiles_x + px / TILE) as usize;
        let mut buffer = TileBuffer::new(samples);
        fill_tile(&mut buffer, t);
        let value = resolver.resolve_pixel(
            &buffer,
            px - buffer.x0,
            py - buffer.y0,
            Some(&mut records),
            None,
        );
        film.write_rect(px, py, 1, &[value]);
    } else {
        // Every tile writes its own rows of the film and term images in place,
        // and each worker reuses one visibility buffer for all its tiles.
        let mut term_rows: Vec<_> = aov_films
            .iter_mut()
            .map(|f| tile_rows(&mut f.pixels, image.width, tiles_x).into_iter())
            .collect();
        let outputs: Vec<_> = tile_rows(&mut film.pixels, image.width, tiles_x)
            .into_iter()
            .map(|rows| {
                let terms: Vec<_> = term_rows.iter_mut().map(|t| t.next().unwrap()).collect();
                (rows, terms)
            })
            .collect();
        outputs.into_par_iter().enumerate().for_each_init(
            || TileBuffer::new(samples),
            |buffer, (t, (mut rows, mut terms))| {
                if progress.cancelled() {
                    return;
                }
                fill_tile(buffer, t);
                resolver.resolve(buffer, &mut rows, &mut terms, &settings.aovs);
                progress.advance(1);
            },
        );
    }
    stats.tile_seconds = clock.elapsed().as_secs_f64();
    (film, aov_films, stats, records)
}

/// Scan-converts tile `t`'s triangles, chunk after chunk, into `buffer`.
/// (Never inlined, so that a profile shows the scan apart from the resolve.)
#[inline(never)]
fn scan_tile(
    buffer: &mut TileBuffer,
    bins: &[Bins],
    t: usize,
    tiles_x: u32,
    pattern: &SamplePattern,
) {
    buffer.clear((t as u32 % tiles_x) * TILE, (t as u32 / tiles_x) * TILE);
    for b in bins {
        for &r in &b.refs[b.tile_start[t] as usize..b.tile_start[t + 1] as usize] {
            buffer.fill(&b.tris[r as usize], pattern);
        }
    }
}

/// The rows of an image `width` pixels wide, cut at the tile columns: entry
/// `t` holds tile `t`'s rows, top to bottom (clipped to the image).
fn tile_rows(pixels: &mut [Rgb], width: u32, tiles_x: u32) -> Vec<Vec<&mut [Rgb]>> {
    let mut tiles: Vec<Vec<&mut [Rgb]>> = Vec::new();
    for (y, row) in pixels.chunks_mut(width as usize).enumerate() {
        if y % TILE as usize == 0 {
            tiles.extend((0..tiles_x).map(|_| Vec::with_capacity(TILE as usize)));
        }
        let first = (y / TILE as usize) * tiles_x as usize;
        for (tile, part) in tiles[first..].iter_mut().zip(row.chunks_mut(TILE as usize)) {
            tile.push(part);
        }
    }
    tiles
}

/// A set of indices, filled from many threads.
struct Mask(Vec<AtomicU64>);

impl Mask {
    fn new(n: usize) -> Self {
        Mask((0..n.div_ceil(64)).map(|_| AtomicU64::new(0)).collect())
    }

    #[inline]
    fn insert(&self, i: usize) {
        self.0[i / 64].fetch_or(1 << (i % 64), Ordering::Relaxed);
    }

    #[inline]
    fn contains(&self, i: usize) -> bool {
        self.0[i / 64].load(Ordering::Relaxed) & (1 << (i % 64)) != 0
    }
}

/// Evaluates the model where flat and Gouraud shading need it: once per vertex
/// (Gouraud) or per polygon (flat, at its centroid), for the front and, with
/// culling off, the back side, but only for the vertices and polygons of
/// triangles that reached the tiles. The rest are never looked up.
#[allow(clippy::too_many_arguments)]
fn light_vertices(
    parts: &mut [Part],
    ranges: &TriangleRanges,
    bins: &[Bins],
    jobs: &[(usize, usize)],
    shading: Shading,
    two_sided: bool,
    with_terms: bool,
    view: &View,
    lighting: &Lighting,
) {
    let per_vertex = shading == Shading::Gouraud;
    let size = |p: &Part| {
        if per_vertex {
            p.mesh.positions.len()
        } else {
            p.mesh.triangles.len()
        }
    };
    let masks: Vec<[Mask; 2]> = parts
        .iter()
        .map(|p| {
            let n = if p.on_demand.is_some() { 0 } else { size(p) };
            [Mask::new(n), Mask::new(n)]
        })
        .collect();
    bins.par_iter().zip(jobs).for_each(|(b, &(i, _))| {
        let (p, m) = (&parts[i], &masks[i]);
        if p.on_demand.is_some() {
            return;
        }
        for t in &b.tris {
            let side = &m[(t.id & BACK_FACE != 0) as usize];
            let local = ((t.id & !BACK_FACE) - ranges.first(i)) as usize;
            if per_vertex {
                p.mesh.triangles[local]
                    .iter()
                    .for_each(|&v| side.insert(v as usize));
            } else {
                side.insert(local);
            }
        }
    });
    for (part, [front, back]) in parts.iter_mut().zip(&masks) {
        if part.on_demand.is_some() {
            continue;
        }
        let material = part.material;
        // A textured material keeps its terms apart: the texture multiplies
        // them per pixel (see `Resolver::shade_sample`).
        let with_terms = with_terms || material.maps.any();
        let mesh = &part.mesh;
        let tint = |i: usize| vertex_tint(mesh, i, per_vertex);
        let points: Vec<(Vec3, Vec3)> = if per_vertex {
            Vec::new()
        } else {
            mesh.flat_anchors()
        };
        let point = |i: usize| {
            if per_vertex {
                (mesh.positions[i], mesh.normals[i])
            } else {
                points[i]
            }
        };
        let intensities = |mask: &Mask, sign: f32| -> Vec<Rgb> {
            (0..size(part))
                .into_par_iter()
                .map(|i| {
                    if !mask.contains(i) {
                        Rgb::ZERO
                    } else if per_vertex {
                        vertex_intensity(mesh, material, i, sign, view, lighting)
                    } else {
                        let (p, n) = point(i);
                        shade(
                            &vertex_sample(view, p, sign * n, material, tint(i)),
                            lighting,
                            &AlwaysVisible,
                        )
                    }
                })
                .collect()
        };
        let table = |mask: &Mask, sign: f32| -> Vec<TermContributions> {
            (0..size(part))
                .into_par_iter()
                .map(|i| {
                    if mask.contains(i) {
                        let (p, n) = point(i);
                        shade_terms(
                            &vertex_sample(view, p, sign * n, material, tint(i)),
                            lighting,
                            &AlwaysVisible,
                        )
                    } else {
                        TermContributions::default()
                    }
                })
                .collect()
        };
        let totals =
            |t: &[TermContributions]| -> Vec<Rgb> { t.par_iter().map(|t| t.total()).collect() };
        let (mut front_terms, mut back_terms) = (Vec::new(), Vec::new());
        let batched = (per_vertex && !with_terms)
            .then(|| gouraud_model(part, lighting))
            .flatten();
        let (f, b) = if let Some(model) = &batched {
            let b = if two_sided {
                lit_in_batches(mesh, model, back, -1.0, view)
            } else {
                Vec::new()
            };
            (lit_in_batches(mesh, model, front, 1.0, view), b)
        } else if with_terms {
            front_terms = table(front, 1.0);
            if two_sided {
                back_terms = table(back, -1.0);
            }
            (totals(&front_terms), totals(&back_terms))
        } else {
            let b = if two_sided {
                intensities(back, -1.0)
            } else {
                Vec::new()
            };
            (intensities(front, 1.0), b)
        };
        part.front = f;
        part.back = b;
        part.front_terms = front_terms;
        part.back_terms = back_terms;
    }
}

/// Shades the visible samples of a tile.
struct Resolver<'a> {
    parts: &'a [Part<'a>],
    ranges: &'a TriangleRanges,
    view: &'a View,
    lighting: &'a Lighting<'a>,
    shading: Shading,
    background: Rgb,
    pattern: &'a SamplePattern,
    /// Per part: whether [`Resolver::fast_sample`] computes its samples
    /// (see [`fast_part`]).
    fast: Vec<bool>,
    /// Per part, Phong on the short path: the model for 8 samples at once
    /// (see [`batch_model`]), where the lights and material allow it.
    models: Vec<Option<wide::Model>>,
}

/// The model of `lighting` for `material` (untinted) as [`wide::shade`]
/// evaluates it, 8 points at a time: for point lights with no attenuation
/// or the safe form, a constant ambient light and a lit material; `None`
/// otherwise. Everything here is what `illumination::shade_terms_observed`
/// computes before its loop over the lights, in the same way.
fn batch_model(lighting: &Lighting, material: &Material) -> Option<wide::Model> {
    use crate::scene::{Ambient, Attenuation, Light, SpecularModel};
    let terms = lighting.terms;
    let tint = Tint::NONE;
    if material.unlit || !matches!(lighting.ambient, Ambient::Constant(_)) || lighting.vast {
        return None;
    }
    let lights = lighting
        .lights
        .iter()
        .map(|light| match *light {
            Light::Point {
                position,
                intensity,
                attenuation,
            } => {
                let safe = match (terms.attenuation, attenuation) {
                    (false, _) | (true, Attenuation::None) => None,
                    (true, Attenuation::Safe { c1, c2, c3 }) => Some([c1, c2, c3]),
                    _ => return None,
                };
                Some(wide::PointLight {
                    position: position.to_array(),
                    intensity: intensity.to_array(),
                    safe,
                })
            }
            _ => None,
        })
        .collect::<Option<Vec<_>>>()?;
    let ambient = if terms.ambient {
        ambient_at(lighting.ambient, Vec3::ZERO) * material.ka * tint.ambient
    } else {
        Rgb::ZERO
    };
    let emission = if terms.emission {
        material.emission
    } else {
        Rgb::ZERO
    };
    let ks = material.ks * tint.specular;
    Some(wide::Model {
        ambient: ambient.to_array(),
        emission: emission.to_array(),
        kd: (material.kd * tint.diffuse).to_array(),
        ks: ks.to_array(),
        shininess: material.shininess,
        diffuse: terms.diffuse,
        specular: terms.specular && ks != Rgb::ZERO,
        blinn: material.specular.unwrap_or(lighting.specular) == SpecularModel::Blinn,
        lights,
    })
}

/// Phong samples waiting to be shaded 8 at a time, all of one part.
struct Batch {
    slot: usize,
    len: usize,
    points: wide::Points,
    /// Where each lane's value goes, and its position (for the depth cue).
    dest: [usize; wide::LANES],
    position: [Vec3; wide::LANES],
}

impl Batch {
    fn new() -> Self {
        Batch {
            slot: 0,
            len: 0,
            points: wide::Points::default(),
            dest: [0; wide::LANES],
            position: [Vec3::ZERO; wide::LANES],
        }
    }

    #[inline]
    fn push(&mut self, slot: usize, dest: usize, sample: &SurfaceSample) {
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
fn fast_part(part: &Part, shading: Shading) -> bool {
    !part.material.maps.any()
        && (shading != Shading::Phong
            || matches!(part.shape, Shape::Mesh(_)) && part.mesh.colors.is_empty())
}

/// The perspective-correct barycentric weights of the point `(1 − u − v)·p0
/// + u·p1 + v·p2`, clamped into the triangle and renormalised.
#[inline]
fn normalized_weights(u: f32, v: f32) -> Vec3 {
    let w = Vec3::new(1.0 - u - v, u, v).max(Vec3::ZERO);
    w / (w.x + w.y + w.z).max(f32::MIN_POSITIVE)
}

/// What the resolve keeps of the triangle it saw last: consecutive samples
/// mostly see the same one, and everything here depends on the triangle
/// alone (the eye is every primary ray's origin in perspective).
#[derive(Clone, Copy)]
struct Seen {
    /// The triangle id, with [`BACK_FACE`]; [`EMPTY`] before the first.
    id: u32,
    slot: usize,
    fast: bool,
    /// The corners.
    p: [Vec3; 3],
    /// The edges `p1 − p0` and `p2 − p0`.
    e1: Vec3,
    e2: Vec3,
    /// `eye − p0` and its cross product with `e1`: the parts of the ray–plane
    /// test that depend only on the triangle (perspective only).
    tv: Vec3,
    qv: Vec3,
    /// Gouraud: the corners' intensities (on the side seen); Phong: the
    /// corners' normals; flat: the polygon's intensity three times.
    corner: [Vec3; 3],
    /// Phong: the geometric normal, where the interpolated one cancels out.
    geometric: Vec3,
}

impl Seen {
    const NONE: Seen = Seen {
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
    fn set_corners(&mut self, p: [Vec3; 3], eye: Vec3) {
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
    fn weights(&self, ray: &crate::math::Ray, orthographic: bool) -> Vec3 {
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

impl Resolver<'_> {
    /// Writes the tile's pixels into `rows` (the tile's rows of the image,
    /// clipped to it), each the mean of its samples, and into `terms[i]` the
    /// same rows of the term image `aovs[i]`.
    #[inline(never)]
    fn resolve(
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
    fn resolve_pixel(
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
    fn resolve_pixel_fast(&self, buffer: &TileBuffer, col: u32, row: u32, seen: &mut Seen) -> Rgb {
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
    fn see(&self, id: u32, seen: &mut Seen) {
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
    fn see_phong(&self, id: u32, seen: &mut Seen) {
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
    fn fast_sample(&self, seen: &Seen, x: f32, y: f32) -> Rgb {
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
    fn phong_point(&self, seen: &Seen, ray: &crate::math::Ray, weights: Vec3) -> SurfaceSample<'_> {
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
    fn resolve_batched(&self, buffer: &TileBuffer, pixels: &[(u32, u32)], rows: &mut [&mut [Rgb]]) {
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
    fn flush(&self, batch: &mut Batch, values: &mut [Rgb]) {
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
    fn shade_sample(
        &self,
        id: u32,
        x: f32,
        y: f32,
        record: Option<&mut SampleRecord>,
        term: Option<&mut TermSample>,
    ) -> Rgb {
        let back = id & BACK_FACE != 0;
        let gid = id & !BACK_FACE;
        let (slot, local) = self.ranges.locate(gid);
        let part = &self.parts[slot];
        let mesh = &part.mesh;
        let material = part.material;
        let tri = mesh.triangles[local as usize];
        let [p0, p1, p2] = mesh.triangle_positions(local as usize);
        let (ray, _) = self.view.primary_ray(x, y);
        let weights = match ray.triangle_plane_hit(p0, p1 - p0, p2 - p0) {
            Some((_, u, v)) => normalized_weights(u, v),
            None => Vec3::splat(1.0 / 3.0),
        };
        let lerp = |a: Vec3, b: Vec3, c: Vec3| a * weights.x + b * weights.y + c * weights.z;
        let mut position = lerp(p0, p1, p2);
        let table = if back { &part.back } else { &part.front };
        let side_terms = if back {
            &part.back_terms
        } else {
            &part.front_terms
        };
        let sign = if back { -1.0 } else { 1.0 };
        let hit = ShapeHit::Triangle {
            index: local,
            weights,
        };
        let textured = material.maps.any();
        let per_pixel = term.is_some() || record.is_some();
        let mut normal = Vec3::ZERO;
        let mut detail: Option<(Vec<LightTerm>, TermContributions)> = None;
        let mut terms = None;
        let mut interpolation = None;
        let mut uv = None;
        let mut tint = Tint::NONE;
        let mut albedo = material.kd;
        let intensity = match self.shading {
            Shading::Flat | Shading::Gouraud => {
                let flat = self.shading == Shading::Flat;
                if record.is_some() {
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
                        normal = lerp(v[0].normal, v[1].normal, v[2].normal).normalize_or_zero();
                        interpolation = Some(Interpolation::Gouraud {
                            weights,
                            vertices: Box::new(v),
                        });
                    }
                }
                if per_pixel || textured {
                    // A sphere's (u, v) only where a texture or a record reads it.
                    let uv_read = textured || record.is_some();
                    let g = part
                        .shape
                        .surface_at_with(position, hit, Shading::Phong, uv_read);
                    uv = g.uv;
                    if textured {
                        let footprint = self.footprint(part.shape, position, hit, g.uv, x, y);
                        tint = material.maps.tint(g.uv, footprint);
                    }
                    albedo = material.kd * tint.diffuse * g.color.unwrap_or(Rgb::ONE);
                }
                let interpolated = (term.is_some() || textured).then(|| {
                    if flat {
                        side_terms[local as usize]
                    } else {
                        let [a, b, c] = tri.map(|i| side_terms[i as usize]);
                        TermContributions {
                            ambient: lerp(a.ambient, b.ambient, c.ambient),
                            diffuse: lerp(a.diffuse, b.diffuse, c.diffuse),
                            specular: lerp(a.specular, b.specular, c.specular),
                            emission: lerp(a.emission, b.emission, c.emission),
                        }
                    }
                });
                if term.is_some() {
                    normal = if flat {
                        sign * mesh.face_normal(local as usize)
                    } else {
                        let n = &mesh.normals;
                        (sign * lerp(n[tri[0] as usize], n[tri[1] as usize], n[tri[2] as usize]))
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
                            lerp(
                                table[tri[0] as usize],
                                table[tri[1] as usize],
                                table[tri[2] as usize],
                            )
                        }
                    }
                }
            }
            Shading::Phong => {
                // Spheres and planes are shaded on their exact surface.
                let exact = match *part.shape {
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
                let uv_read = textured || record.is_some();
                let g = part
                    .shape
                    .surface_at_with(position, hit, Shading::Phong, uv_read);
                normal = if back { -g.normal } else { g.normal };
                uv = g.uv;
                let footprint = if textured {
                    self.footprint(part.shape, position, hit, g.uv, x, y)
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
                if record.is_some() {
                    let mut lights = Vec::new();
                    let terms =
                        shade_terms_observed(&sample, self.lighting, &AlwaysVisible, &mut lights);
                    detail = Some((lights, terms));
                    terms.total()
                } else if term.is_some() {
                    let t = shade_terms(&sample, self.lighting, &AlwaysVisible);
                    terms = Some(t);
                    t.total()
                } else {
                    shade(&sample, self.lighting, &AlwaysVisible)
                }
            }
        };
        let depth = self.view.depth(position);
        let value = self.lighting.depth_cue(intensity, depth);
        if let Some(t) = term {
            *t = TermSample {
                object: Some(slot),
                terms: terms.unwrap_or_default(),
                mirror: Rgb::ZERO,
                normal,
                depth,
                cue: self.lighting.cue_record(depth).map_or(1.0, |c| c.s),
                albedo,
            };
        }
        if let Some(r) = record {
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
                        lerp(f(&v[0].terms), f(&v[1].terms), f(&v[2].terms))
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
        value
    }

    /// The extent in uv units of pixel `(x, y)`'s image on the surface at a
    /// hit with texture coordinates `uv` (the rays through the next pixels
    /// right and below, as the tracer does): the mipmap level's measure.
    fn footprint(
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
    fn vertex_shade(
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

/// The model for Gouraud's vertices of `part` 8 at a time, where
/// [`batch_model`] has one and the vertices have no colours of their own.
fn gouraud_model(part: &Part, lighting: &Lighting) -> Option<wide::Model> {
    if !part.mesh.colors.is_empty() || part.material.maps.any() {
        return None;
    }
    batch_model(lighting, part.material)
}

/// [`vertex_intensity`] of every vertex of `mesh` in `mask` (zero elsewhere),
/// with [`wide::shade`] 8 vertices at a time: the same bits.
fn lit_in_batches(
    mesh: &Mesh,
    model: &wide::Model,
    mask: &Mask,
    sign: f32,
    view: &View,
) -> Vec<Rgb> {
    const PIECE: usize = 4096;
    // Zeroed on all cores (60 MB at 5M vertices, a serial stretch otherwise).
    let mut out: Vec<Rgb> = (0..mesh.positions.len())
        .into_par_iter()
        .with_min_len(PIECE)
        .map(|_| Rgb::ZERO)
        .collect();
    out.par_chunks_mut(PIECE)
        .enumerate()
        .for_each(|(c, piece)| {
            let mut points = wide::Points::default();
            let mut lanes = [0usize; wide::LANES];
            let mut len = 0;
            let flush = |points: &wide::Points, lanes: &[usize], piece: &mut [Rgb]| {
                let lit = wide::shade(model, points);
                for (i, &j) in lanes.iter().enumerate() {
                    piece[j] = Rgb::new(lit[0][i], lit[1][i], lit[2][i]);
                }
            };
            for j in 0..piece.len() {
                let i = c * PIECE + j;
                if !mask.contains(i) {
                    continue;
                }
                let position = mesh.positions[i];
                // As `vertex_sample` makes them for `vertex_intensity`.
                let (normal, to_viewer) = (sign * mesh.normals[i], view.to_viewer(position));
                for k in 0..3 {
                    points.p[k][len] = position[k];
                    points.n[k][len] = normal[k];
                    points.v[k][len] = to_viewer[k];
                }
                lanes[len] = j;
                len += 1;
                if len == wide::LANES {
                    flush(&points, &lanes, piece);
                    len = 0;
                }
            }
            flush(&points, &lanes[..len], piece);
        });
    out
}

/// Gouraud's intensity at vertex `i` of `mesh`, with the normal times
/// `sign` (−1 for back faces): what `light_vertices` computes for its table.
#[inline]
fn vertex_intensity(
    mesh: &Mesh,
    material: &Material,
    i: usize,
    sign: f32,
    view: &View,
    lighting: &Lighting,
) -> Rgb {
    let (p, n) = (mesh.positions[i], mesh.normals[i]);
    let tint = vertex_tint(mesh, i, true);
    shade(
        &vertex_sample(view, p, sign * n, material, tint),
        lighting,
        &AlwaysVisible,
    )
}

/// The surface sample at a vertex or polygon anchor, seen from the eye.
#[inline]
fn vertex_sample<'m>(
    view: &View,
    position: Vec3,
    normal: Vec3,
    material: &'m Material,
    tint: Tint,
) -> SurfaceSample<'m> {
    SurfaceSample {
        position,
        normal,
        to_viewer: view.to_viewer(position),
        material,
        tint,
    }
}

/// The vertex colour where flat and Gouraud shading evaluate the model:
/// vertex `i`'s own (Gouraud), or the mean of triangle `i`'s three (flat).
#[inline]
fn vertex_tint(mesh: &Mesh, i: usize, per_vertex: bool) -> Tint {
    if mesh.colors.is_empty() {
        Tint::NONE
    } else if per_vertex {
        Tint::color(mesh.colors[i])
    } else {
        let c = mesh.triangles[i].map(|v| mesh.colors[v as usize]);
        Tint::color((c[0] + c[1] + c[2]) / 3.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Ray;
    use proptest::prelude::*;

    fn vec3() -> impl Strategy<Value = Vec3> {
        proptest::array::uniform3(-10.0f32..10.0).prop_map(Vec3::from)
    }

    proptest! {
        /// The model of 8 points at a time (AVX2 where present, and its
        /// scalar twin) gives each lane the bits `illumination::shade` gives
        /// that point, for any mix of terms, both specular forms, attenuated
        /// or not, k_s zero or not, points at a light and facing away.
        #[test]
        fn batched_model_equals_the_model(
            seed in any::<u64>(),
            blinn in any::<bool>(),
            safe in any::<bool>(),
            ks_zero in any::<bool>(),
            shininess in prop_oneof![Just(0.0f32), 0.5f32..200.0],
            switches in any::<u8>(),
        ) {
            use crate::scene::{Ambient, Attenuation, Light, SpecularModel, Terms};
            let mut state = seed | 1;
            let mut random = move |lo: f32, hi: f32| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                lo + (hi - lo) * ((state >> 40) as f32 / (1u64 << 24) as f32)
            };
            let mut v3 = |lo, hi| Vec3::new(random(lo, hi), random(lo, hi), random(lo, hi));
            let attenuation = if safe {
                Attenuation::Safe { c1: 1.0, c2: 0.05, c3: 0.01 }
            } else {
                Attenuation::None
            };
            let lights = [
                Light::Point { position: v3(-4.0, 4.0), intensity: v3(0.0, 1.0), attenuation },
                Light::Point { position: v3(-4.0, 4.0), intensity: v3(0.0, 1.0), attenuation },
            ];
            let ambient = Ambient::Constant(v3(0.0, 0.3));
            let bit = |i: u8| switches & (1 << i) != 0;
            let lighting = Lighting {
                lights: &lights,
                ambient: &ambient,
                depth_cue: None,
                terms: Terms {
                    ambient: bit(0),
                    diffuse: bit(1) || bit(5),
                    specular: bit(2) || bit(6),
                    attenuation: bit(3),
                    depth_cue: false,
                    mirror: false,
                    emission: bit(4),
                },
                specular: SpecularModel::Phong,
                vast: false,
            };
            let material = Material {
                ka: v3(0.0, 1.0),
                kd: v3(0.0, 1.0),
                ks: if ks_zero { Rgb::ZERO } else { v3(0.0, 1.0) },
                shininess,
                specular: blinn.then_some(SpecularModel::Blinn),
                emission: v3(0.0, 0.2),
                ..Material::default()
            };
            let model = batch_model(&lighting, &material).expect("point lights");
            let mut points = wide::Points::default();
            let mut samples = Vec::new();
            for i in 0..wide::LANES {
                let position = if i == 3 { lights[0].position().unwrap_or(Vec3::ZERO) } else { v3(-2.0, 2.0) };
                let normal = v3(-1.0, 1.0).try_normalize().unwrap_or(Vec3::Z);
                let to_viewer = v3(-1.0, 1.0).try_normalize().unwrap_or(Vec3::X);
                for k in 0..3 {
                    points.p[k][i] = position[k];
                    points.n[k][i] = normal[k];
                    points.v[k][i] = to_viewer[k];
                }
                samples.push(SurfaceSample { position, normal, to_viewer, material: &material, tint: Tint::NONE });
            }
            let bits = |out: [[f32; wide::LANES]; 3], i: usize| [0, 1, 2].map(|c| out[c][i].to_bits());
            let (simd, scalar) = (wide::shade(&model, &points), wide::shade::shade_scalar(&model, &points));
            for (i, sample) in samples.iter().enumerate() {
                let expected = shade(sample, &lighting, &AlwaysVisible).to_array().map(f32::to_bits);
                prop_assert_eq!(bits(simd, i), expected, "lane {} (SIMD)", i);
                prop_assert_eq!(bits(scalar, i), expected, "lane {} (scalar)", i);
            }
        }

        /// The resolve's short path finds the same weights, bit for bit, as
        /// the ray–triangle test and the clamping of the full path, for rays
        /// from the eye (perspective) and from anywhere (orthographic).
        #[test]
        fn kept_triangle_weights_equal_the_ray_test(
            p0 in vec3(), p1 in vec3(), p2 in vec3(), eye in vec3(), origin in vec3(),
            direction in vec3(), degenerate in any::<bool>(),
        ) {
            let p2 = if degenerate { p0 + (p1 - p0) * 0.5 } else { p2 };
            let Some(direction) = direction.try_normalize() else { return Ok(()) };
            let mut seen = Seen::NONE;
            seen.set_corners([p0, p1, p2], eye);
            for (ray, orthographic) in [
                (Ray::new(eye, direction), false),
                (Ray::new(origin, direction), true),
            ] {
                let expected = match ray.triangle_plane_hit(p0, p1 - p0, p2 - p0) {
                    Some((_, u, v)) => normalized_weights(u, v),
                    None => Vec3::splat(1.0 / 3.0),
                };
                let got = seen.weights(&ray, orthographic);
                prop_assert_eq!(expected.to_array().map(f32::to_bits), got.to_array().map(f32::to_bits));
            }
        }
    }
}
