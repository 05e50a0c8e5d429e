//! What the model computed for one sample of one pixel, as `explain` shows
//! it. Both backends fill a [`SampleRecord`] from the very calls that render
//! the image (through [`super::Observer`]), so the record and the picture
//! cannot disagree.

use super::{LightTerm, TermContributions};
use crate::math::Rgb;
use crate::scene::{Aov, Tint};
use glam::{Vec2, Vec3};

/// One sample of a pixel: what it hit and every quantity of the model there.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleRecord {
    /// The sample's position inside the pixel, (0.5, 0.5) being the centre.
    pub offset: Vec2,
    /// What the sample's ray (or z-buffer) found; `None` on the background.
    pub hit: Option<HitRecord>,
    /// I_a(P), the ambient light at the point.
    pub ambient_light: Rgb,
    /// Each light's share where the model was evaluated at the sample
    /// (Phong, the tracer's hits); for flat and Gouraud see `interpolation`.
    pub lights: Vec<LightTerm>,
    /// The terms of the model, before depth cueing; `mirror` is apart.
    pub terms: TermContributions,
    /// `k_r · I_reflected` (ray tracer).
    pub mirror: Rgb,
    /// The mirror bounces, first to last (ray tracer).
    pub bounces: Vec<BounceRecord>,
    /// Where flat and Gouraud shading evaluated the model instead.
    pub interpolation: Option<Interpolation>,
    /// I, the sum of the terms before depth cueing.
    pub intensity: Rgb,
    /// z_o, s_o and I_dc, when the depth cue applies.
    pub depth_cue: Option<CueRecord>,
    /// The sample's final value: after depth cueing, or the background.
    pub value: Rgb,
}

/// The visible point of a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitRecord {
    /// Index into the scene's objects.
    pub object: usize,
    /// The triangle of a mesh (or of a sphere's or plane's tessellation in the rasterizer).
    pub triangle: Option<u32>,
    /// P.
    pub position: Vec3,
    /// N, the shading normal on the viewer's side.
    pub normal: Vec3,
    /// V.
    pub to_viewer: Vec3,
    /// z_o, the view depth.
    pub depth: f32,
    /// Whether the surface was seen from behind (culling off: lit with its normal turned).
    pub back_face: bool,
    /// The texture coordinates at P, where the surface has them.
    pub uv: Option<Vec2>,
    /// What the textures (and, per sample, the vertex colours) multiplied
    /// k_a, k_d and k_s by at this sample; flat and Gouraud shading apply
    /// vertex colours where they evaluate the model and the textures here.
    pub tint: Tint,
}

/// Flat and Gouraud shading: where the model was evaluated, and how the
/// sample's intensity follows from it.
#[derive(Clone, Debug, PartialEq)]
pub enum Interpolation {
    /// Once per polygon, at its anchor; the sample takes that intensity.
    Flat {
        /// The point (the polygon's area-weighted centroid) and its normal.
        anchor: VertexShade,
    },
    /// Once per vertex; the sample interpolates with perspective-correct weights.
    Gouraud {
        /// The barycentric weights of the three vertices at the sample.
        weights: Vec3,
        /// The triangle's vertices as lit.
        vertices: Box<[VertexShade; 3]>,
    },
}

/// The model evaluated at one vertex (Gouraud) or polygon anchor (flat).
#[derive(Clone, Debug, PartialEq)]
pub struct VertexShade {
    /// The mesh's vertex index (Gouraud) or triangle index (flat).
    pub index: u32,
    /// Where.
    pub position: Vec3,
    /// With which normal (turned for a back face).
    pub normal: Vec3,
    /// I_a there.
    pub ambient_light: Rgb,
    /// Each light's share.
    pub lights: Vec<LightTerm>,
    /// The terms.
    pub terms: TermContributions,
    /// Their sum, the value the rasterizer stored.
    pub intensity: Rgb,
}

/// One mirror bounce of the ray tracer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BounceRecord {
    /// 1 for the first reflection.
    pub depth: u32,
    /// k_r of the mirror.
    pub reflectance: Rgb,
    /// The reflected direction.
    pub direction: Vec3,
    /// What the reflected ray hit (object, point); `None`: the background,
    /// or the recursion limit.
    pub hit: Option<(usize, Vec3)>,
    /// I_reflected, the intensity seen along it.
    pub seen: Rgb,
    /// `k_r · I_reflected`.
    pub contribution: Rgb,
}

/// The depth cue at a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CueRecord {
    /// z_o.
    pub z: f32,
    /// s_o.
    pub s: f32,
    /// I_dc.
    pub color: Rgb,
}

/// The values of the term images at one sample, as the backends compute them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TermSample {
    /// The object seen; `None` on the background.
    pub object: Option<usize>,
    /// The terms before depth cueing.
    pub terms: TermContributions,
    /// `k_r · I_reflected`.
    pub mirror: Rgb,
    /// N, the shading normal.
    pub normal: Vec3,
    /// z_o.
    pub depth: f32,
    /// s_o (1 without a depth cue).
    pub cue: f32,
    /// k_d.
    pub albedo: Rgb,
}

impl TermSample {
    /// A background sample: nothing hit, seen at the far distance.
    pub fn background(far: f32) -> Self {
        TermSample {
            depth: far,
            cue: 1.0,
            ..Default::default()
        }
    }

    /// One pixel of a term image from its samples: the samples' mean, but the
    /// nearest depth and the first sample's object.
    pub fn reduce(aov: Aov, samples: &[TermSample]) -> Rgb {
        let n = samples.len() as f32;
        let mean = |f: fn(&TermSample) -> Rgb| samples.iter().map(f).sum::<Rgb>() / n;
        match aov {
            Aov::Ambient => mean(|s| s.terms.ambient),
            Aov::Diffuse => mean(|s| s.terms.diffuse),
            Aov::Specular => mean(|s| s.terms.specular),
            Aov::Mirror => mean(|s| s.mirror),
            Aov::Emission => mean(|s| s.terms.emission),
            Aov::Normal => mean(|s| s.normal),
            Aov::Albedo => mean(|s| s.albedo),
            Aov::DepthCue => mean(|s| Rgb::splat(s.cue)),
            Aov::Depth => Rgb::splat(
                samples
                    .iter()
                    .map(|s| s.depth)
                    .fold(f32::INFINITY, f32::min),
            ),
            Aov::ObjectId => Rgb::splat(
                samples
                    .first()
                    .and_then(|s| s.object)
                    .map_or(0.0, |o| o as f32 + 1.0),
            ),
        }
    }
}
