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
mod gouraud;
mod resolve;
mod setup;
mod tessellate;

pub use setup::SetupStats;

use crate::Progress;
use crate::film::Film;
use crate::illumination::{
    AlwaysVisible, HitRecord, Interpolation, LightTerm, Lighting, SampleRecord, SurfaceSample,
    TermContributions, TermSample, VertexShade, ambient_at, batch_model, shade, shade_terms,
    shade_terms_observed,
};
use crate::math::Rgb;
use crate::scene::{
    Aov, Material, Mesh, Scene, Shading, Shape, ShapeHit, Tint, TriangleRanges, View,
};
use crate::wide;
use fill::{EMPTY, TileBuffer};
use glam::{Vec3, Vec4};
use gouraud::*;
use rayon::prelude::*;
use resolve::*;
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

/// The objects as the rasterizer draws them: meshes as they are, spheres
/// and planes tessellated for this view (counted in `stats.tessellated`).
fn parts<'a>(scene: &'a Scene, view: &View, stats: &mut RasterStats) -> Vec<Part<'a>> {
    let mut parts: Vec<Part> = Vec::with_capacity(scene.objects.len());
    // One tessellation budget for all spheres of the view.
    let mut slices = sphere_slices(scene, view).into_iter();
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
                let reach = tessellate::plane_reach(point, normal, view);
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
    parts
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
    let mut parts = parts(scene, &view, &mut stats);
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
            // (In parallel: the pages of a large table are first touched here.)
            let side = |on: bool| {
                (0..if on { n } else { 0 })
                    .into_par_iter()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::illumination::{LightSample, Visibility, sample_light};
    use crate::math::Ray;
    use proptest::prelude::*;

    fn vec3() -> impl Strategy<Value = Vec3> {
        proptest::array::uniform3(-10.0f32..10.0).prop_map(Vec3::from)
    }

    proptest! {
        /// The model of 8 points at a time (AVX2 where present, and its
        /// scalar twin) gives each lane the bits `illumination::shade` gives
        /// that point, for any mix of terms, both specular forms, attenuated
        /// or not, k_s zero or not, points at a light and facing away, and
        /// with shadows: each light reaching the lanes of a random mask.
        #[test]
        fn batched_model_equals_the_model(
            seed in any::<u64>(),
            masks in any::<[u8; 2]>(),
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
            let (simd, scalar) = (wide::shade(&model, &points), wide::shade::shade_scalar(&model, &points, &[]));
            for (i, sample) in samples.iter().enumerate() {
                let expected = shade(sample, &lighting, &AlwaysVisible).to_array().map(f32::to_bits);
                prop_assert_eq!(bits(simd, i), expected, "lane {} (SIMD)", i);
                prop_assert_eq!(bits(scalar, i), expected, "lane {} (scalar)", i);
            }
            // Shadows: light j reaches lane i where bit i of masks[j] is set
            // (the same mask for both lights if they coincide, when the
            // model's query cannot tell them apart).
            let masks = if lights[0] == lights[1] { [masks[0]; 2] } else { masks };
            struct Masked<'a> { lane: usize, masks: [u8; 2], lights: &'a [Light], attenuation: bool }
            impl Visibility for Masked<'_> {
                fn is_unoccluded(&self, point: Vec3, light: &LightSample) -> bool {
                    let j = self.lights.iter().position(|l| {
                        sample_light(l, point, self.attenuation).is_some_and(|s| s == *light)
                    }).expect("one of the lights");
                    self.masks[j] & (1 << self.lane) != 0
                }
            }
            let (simd, scalar) = (
                wide::shade::shade_visible(&model, &points, &masks),
                wide::shade::shade_scalar(&model, &points, &masks),
            );
            for (i, sample) in samples.iter().enumerate() {
                let shadows = Masked { lane: i, masks, lights: &lights, attenuation: lighting.terms.attenuation };
                let expected = shade(sample, &lighting, &shadows).to_array().map(f32::to_bits);
                prop_assert_eq!(bits(simd, i), expected, "lane {} (SIMD, shadows)", i);
                prop_assert_eq!(bits(scalar, i), expected, "lane {} (scalar, shadows)", i);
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
