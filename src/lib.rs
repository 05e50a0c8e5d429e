//! illume: a CPU renderer for the classic illumination and shading model.
//!
//! A [`Scene`] (camera, lights, materials, spheres, planes, meshes) goes
//! through a visible-surface backend — the z-buffer rasterizer in [`raster`]
//! or the ray tracer in [`trace`] — and every visible point is lit by the one
//! illumination model in [`illumination`]: ambient, Lambert diffuse, Phong or
//! Blinn–Phong specular, distance attenuation and depth cueing.
//!
//! A tour of the modules, each depending only on those above it:
//!
//! - [`math`]: rays, boxes, frames, transforms, colour (glam underneath).
//! - [`scene`]: the scene as plain data; meshes and normal computation.
//! - [`illumination`]: the model of SPEC §1, written once.
//! - [`film`]: the linear image, the sample pattern, 8-bit encodings.
//! - [`raster`]: clip, cull, bin, scan-convert, resolve and shade.
//! - [`trace`]: BVH, closest hits, shadow rays, mirror recursion.
//! - [`io`]: scene files, OBJ/MTL, PLY in; PNG, PFM out.
//! - [`plot`]: SVG/PNG charts of f_att(d), s_o(z) and a scanline's intensity.
//! - [`gallery`]: the eight demonstrations of SPEC §7, rendered with a page.
//!
//! ```
//! let scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "default".as_ref(), None).unwrap();
//! let mut small = scene.clone();
//! small.image.width = 64;
//! small.image.height = 36;
//! let output = illume::render(&small, &illume::film::NoProgress);
//! assert_eq!(output.film.pixels.len(), 64 * 36);
//! ```

#![warn(missing_docs)]

pub mod film;
pub mod gallery;
pub mod illumination;
pub mod io;
pub mod math;
pub mod plot;
pub mod raster;
pub mod scene;
pub mod trace;

pub use film::Film;
pub use scene::Scene;

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The image.
    pub film: Film,
    /// Rasterizer counters (zero for the ray tracer).
    pub raster: raster::RasterStats,
    /// Ray tracer counters (zero for the rasterizer).
    pub trace: trace::TraceStats,
}

/// Renders a scene with the backend its settings name.
pub fn render(scene: &Scene, progress: &dyn film::Progress) -> RenderOutput {
    match scene.render.backend {
        scene::Backend::Raster => {
            let (film, raster) = raster::render(scene, progress);
            RenderOutput {
                film,
                raster,
                trace: Default::default(),
            }
        }
        scene::Backend::Trace => {
            let (film, trace) = trace::render(scene, progress);
            RenderOutput {
                film,
                raster: Default::default(),
                trace,
            }
        }
    }
}
