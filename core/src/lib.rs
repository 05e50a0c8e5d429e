//! illume: a CPU renderer for the classic illumination and shading model.
//!
//! A [`Scene`] (camera, lights, materials, spheres, planes, meshes) goes
//! through a visible-surface backend — a z-buffer rasterizer or a ray tracer
//! — and every visible point is lit by the one illumination model in
//! [`illumination`]: ambient, Lambert diffuse, Phong or Blinn–Phong specular,
//! distance attenuation and depth cueing. [`render`] picks the backend the
//! scene's settings name.
//!
//! A tour of the modules, each depending only on those above it:
//!
//! - [`math`]: rays, boxes, frames, transforms, colour (glam underneath).
//! - [`Warning`]s: what a loader repaired in a file made by another tool.
//! - [`film`]: the linear image, the sample pattern, 8-bit encodings.
//! - [`scene`]: the scene as plain data; meshes, normals, the surface at a hit.
//! - [`illumination`]: the model of SPEC §1, written once.
//! - `raster` (private): clip, cull, bin, scan-convert, resolve and shade.
//! - `trace` (private): BVH, closest hits, shadow rays, mirror recursion.
//! - `wide` (private): every SIMD kernel (the rasterizer's and the tracer's), each with a
//!   scalar twin; all of the crate's `unsafe`.
//! - [`io`]: scene files, OBJ/MTL, PLY, ambient samples in; PNG, PFM, OpenEXR out.
//! - [`explain()`]: every quantity of the model behind one pixel.
//! - [`plot`]: SVG charts of f_att(d), s_o(z) and a scanline's intensity.
//!
//! The front ends live in their own crates beside this one and depend on it:
//! the `illume` command line (`cli/`: render, explain, plot, gallery, batch
//! manifests sharded over a cluster, and `serve`'s web page), and the Python
//! package. This crate has no command-line parser, web server or progress bar.
//!
//! ```
//! let scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "default".as_ref(), None).unwrap();
//! let mut small = scene.clone();
//! small.image.width = 64;
//! small.image.height = 36;
//! let output = illume::render(&small, &illume::NoProgress);
//! assert_eq!(output.film.pixels.len(), 64 * 36);
//! ```

#![warn(missing_docs)]

mod explain;
pub mod film;
pub mod illumination;
pub mod io;
pub mod math;
pub mod memory;
pub mod plot;
mod progress;
mod raster;
pub mod scene;
mod trace;
mod warning;
mod wide;

/// Which SIMD paths run: the CPU's and `ILLUME_SIMD=scalar`'s say
/// ([`simd::simd_allowed`]); the kernels themselves are private.
pub mod simd {
    pub use crate::wide::{avx, avx2, simd_allowed, sse};
}

pub use explain::{ExplainError, Explanation, explain};
pub use film::Film;
pub use progress::{Cancel, NoProgress, Progress};
pub use raster::{RasterStats, SetupStats};
pub use scene::{Choice, Scene};
pub use trace::TraceStats;
pub use trace::bvh::Bvh;
pub use warning::{Warning, Warnings};

/// What a render produced.
#[derive(Clone, Debug)]
pub struct RenderOutput {
    /// The image.
    pub film: Film,
    /// The term images the settings asked for (`scene.render.aovs`), in that
    /// order: linear and unclamped, before depth cueing.
    pub aovs: Vec<(scene::Aov, Film)>,
    /// What the backend did, and how long it took.
    pub stats: RenderStats,
}

/// The counters of whichever backend rendered; `Display` prints them as
/// `--stats` shows them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RenderStats {
    /// The rasterizer's.
    Raster(RasterStats),
    /// The ray tracer's.
    Trace(TraceStats),
}

impl RenderStats {
    /// The rasterizer's counters, if it rendered.
    pub fn raster(&self) -> Option<&RasterStats> {
        match self {
            RenderStats::Raster(r) => Some(r),
            RenderStats::Trace(_) => None,
        }
    }

    /// The ray tracer's counters, if it rendered.
    pub fn trace(&self) -> Option<&TraceStats> {
        match self {
            RenderStats::Trace(t) => Some(t),
            RenderStats::Raster(_) => None,
        }
    }
}

impl std::fmt::Display for RenderStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RenderStats::Raster(r) => r.fmt(f),
            RenderStats::Trace(t) => t.fmt(f),
        }
    }
}

/// Why [`try_render`] gives no image.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum RenderError {
    /// The scene is one the renderers cannot draw ([`Scene::validate`]).
    #[error(transparent)]
    Scene(#[from] scene::SceneError),
    /// The progress said stop ([`Progress::cancelled`]) before the image was whole.
    #[error("the render was cancelled")]
    Cancelled,
}

/// [`render`] after [`Scene::validate`]: a scene a program built by hand
/// that the renderers could not draw is an error, not a panic; a render that
/// `progress` cancels ([`Progress::cancelled`], e.g. with [`Cancel`]) is
/// [`RenderError::Cancelled`], not a partial image.
///
/// ```
/// let mut scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
/// scene.image.width = 32;
/// scene.image.height = 18;
/// assert!(illume::try_render(&scene, &illume::NoProgress).is_ok());
/// scene.camera.near = -1.0;
/// assert!(matches!(
///     illume::try_render(&scene, &illume::NoProgress),
///     Err(illume::RenderError::Scene(e)) if e.place == "camera.near"
/// ));
/// ```
pub fn try_render(scene: &Scene, progress: &dyn Progress) -> Result<RenderOutput, RenderError> {
    scene.validate()?;
    if progress.cancelled() {
        return Err(RenderError::Cancelled);
    }
    let output = render(scene, progress);
    if progress.cancelled() {
        return Err(RenderError::Cancelled);
    }
    Ok(output)
}

/// Renders a scene with the backend its settings name.
///
/// # Panics
/// If the scene is one [`Scene::validate`] refuses (a scene file's loader
/// never gives one; a scene built by hand may: use [`try_render`]).
pub fn render(scene: &Scene, progress: &dyn Progress) -> RenderOutput {
    match scene.render.backend {
        scene::Backend::Raster => {
            let (film, aovs, stats) = raster::render(scene, progress);
            RenderOutput {
                film,
                aovs: scene.render.aovs.iter().copied().zip(aovs).collect(),
                stats: RenderStats::Raster(stats),
            }
        }
        scene::Backend::Trace => {
            let (film, aovs, stats) = trace::render(scene, progress);
            RenderOutput {
                film,
                aovs: scene.render.aovs.iter().copied().zip(aovs).collect(),
                stats: RenderStats::Trace(stats),
            }
        }
    }
}
