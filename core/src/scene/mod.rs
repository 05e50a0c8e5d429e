//! The scene as plain data: what is drawn, never how.
//!
//! A [`Scene`] holds the camera, the image settings, the render settings, the
//! lights, the materials and the objects, all in world space and already
//! validated (the loaders in `io` refuse anything out of range, so the
//! backends never have to). Materials are referred to by [`MaterialId`], an
//! index into [`Scene::materials`].

pub(crate) mod camera;
mod framing;
mod indexed;
mod mesh;
mod overrides;
mod surface;
mod texture;
mod triangulate;
mod validate;

pub use camera::{Camera, Projection, View, clip_to_raster};
pub use framing::{
    FRAMING_AZIMUTH_DEGREES, FRAMING_ELEVATION_DEGREES, FRAMING_FOV_Y_DEGREES, FRAMING_MARGIN,
    Turntable, bounding_sphere, frame_bounds, framing_direction,
};
pub use indexed::IndexedTriangles;
pub use mesh::{Mesh, MeshBuilder, NormalSource, ulp};
pub use overrides::{MAX_DEPTH, MAX_IMAGE_SIZE, MAX_SAMPLES, Overrides, TermOverrides};
pub use surface::{ShapeHit, SurfaceGeometry, TriangleRanges, plane_uv, sphere_uv};
pub use texture::{MaterialMaps, Texture, TextureMap, Tint, Wrap, srgb_to_linear};
pub(crate) use triangulate::{Scratch as TriangulationScratch, triangulate as triangulate_polygon};
pub use validate::SceneError;

use crate::film::Encoding;
use crate::math::Rgb;
use glam::Vec3;

/// An index into [`Scene::materials`].
pub type MaterialId = u32;

/// A complete, validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The image to produce.
    pub image: ImageSettings,
    /// The viewpoint.
    pub camera: Camera,
    /// Which backend and shading method, and which terms.
    pub render: RenderSettings,
    /// The ambient light I_a.
    pub ambient: Ambient,
    /// Atmospheric attenuation; `None` for none.
    pub depth_cue: Option<DepthCue>,
    /// The point, directional and spot lights.
    pub lights: Vec<Light>,
    /// Every material any object uses.
    pub materials: Vec<Material>,
    /// What is drawn.
    pub objects: Vec<Object>,
    /// What the mesh, material and texture files made by other tools got
    /// wrong and the loaders repaired (SPEC §6), for the front ends to print,
    /// record, or refuse under `--strict`. Empty for a hand-built scene.
    pub warnings: Vec<crate::warning::Warning>,
    /// Where the scene's (0, 0, 0) lies in the coordinates of its file: the
    /// camera's eye when that is far from the origin (SPEC §6, far from the
    /// origin), so that every position is stored in `f32` relative to the
    /// eye and keeps its precision; `(0, 0, 0)` otherwise. `explain` adds it
    /// back to the positions it prints.
    pub origin: glam::DVec3,
}

impl Scene {
    /// The number of triangles in all meshes (spheres and planes are not counted).
    pub fn triangle_count(&self) -> usize {
        self.objects
            .iter()
            .map(|o| match &o.shape {
                Shape::Mesh(m) => m.triangles.len(),
                _ => 0,
            })
            .sum()
    }
}

/// The `[image]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageSettings {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The colour where no object is hit (never depth-cued).
    pub background: Rgb,
    /// Samples per pixel (antialiasing); 1 samples the pixel centre.
    pub samples: u32,
    /// Output encoding of 8-bit images.
    pub encoding: Encoding,
}

impl Default for ImageSettings {
    fn default() -> Self {
        ImageSettings {
            width: 640,
            height: 480,
            background: Rgb::ZERO,
            samples: 1,
            encoding: Encoding::Linear,
        }
    }
}

/// Which visible-surface algorithm renders the scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The z-buffer rasterizer.
    #[default]
    Raster,
    /// The ray tracer.
    Trace,
}

/// Where the illumination model is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Shading {
    /// Once per polygon, at its centroid, with its face normal.
    Flat,
    /// Once per vertex; the intensities are interpolated.
    Gouraud,
    /// Once per pixel sample, with the interpolated normal.
    #[default]
    Phong,
}

/// The specular term's formula.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SpecularModel {
    /// `max(R·V, 0)^n`.
    #[default]
    Phong,
    /// `max(N·H, 0)^n`, `H = normalize(L + V)`.
    Blinn,
}

/// A setting with a fixed set of named values: its names are the ones scene
/// files, `--backend`-style options and the Python package spell, and its
/// help is what `illume --help` lists beside each.
///
/// ```
/// use illume::Choice;
/// use illume::scene::Shading;
/// assert_eq!(Shading::from_name("gouraud"), Some(Shading::Gouraud));
/// assert_eq!(Shading::ALL.iter().map(|s| s.name()).collect::<Vec<_>>(), ["flat", "gouraud", "phong"]);
/// ```
pub trait Choice: Copy + PartialEq + Send + Sync + 'static {
    /// Every value, in the order a list of them shows.
    const ALL: &'static [Self];
    /// The value's name.
    fn name(self) -> &'static str;
    /// What the value does, in a few words.
    fn help(self) -> &'static str;
    /// The value of a name, if one has it.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|c| c.name() == name)
    }
}

impl Choice for Backend {
    const ALL: &'static [Self] = &[Backend::Raster, Backend::Trace];
    fn name(self) -> &'static str {
        match self {
            Backend::Raster => "raster",
            Backend::Trace => "trace",
        }
    }
    fn help(self) -> &'static str {
        match self {
            Backend::Raster => "The z-buffer rasterizer",
            Backend::Trace => "The ray tracer",
        }
    }
}

impl Choice for Shading {
    const ALL: &'static [Self] = &[Shading::Flat, Shading::Gouraud, Shading::Phong];
    fn name(self) -> &'static str {
        match self {
            Shading::Flat => "flat",
            Shading::Gouraud => "gouraud",
            Shading::Phong => "phong",
        }
    }
    fn help(self) -> &'static str {
        match self {
            Shading::Flat => "Once per polygon, at its centroid, with its face normal",
            Shading::Gouraud => "Once per vertex; the intensities are interpolated",
            Shading::Phong => "Once per pixel sample, with the interpolated normal",
        }
    }
}

impl Choice for SpecularModel {
    const ALL: &'static [Self] = &[SpecularModel::Phong, SpecularModel::Blinn];
    fn name(self) -> &'static str {
        match self {
            SpecularModel::Phong => "phong",
            SpecularModel::Blinn => "blinn",
        }
    }
    fn help(self) -> &'static str {
        match self {
            SpecularModel::Phong => "max(R·V, 0)^n",
            SpecularModel::Blinn => "max(N·H, 0)^n, H = normalize(L + V)",
        }
    }
}

/// Which terms of the model are on; each can be switched off alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Terms {
    /// `I_a · k_a`.
    pub ambient: bool,
    /// `k_d · max(N·L, 0)`.
    pub diffuse: bool,
    /// `k_s · spec`.
    pub specular: bool,
    /// `f_att(d)`; off means `f_att = 1`.
    pub attenuation: bool,
    /// Depth cueing; off means `s_o = 1`.
    pub depth_cue: bool,
    /// Mirror reflection `k_r · I_reflected` (ray tracer).
    pub mirror: bool,
    /// Emission `k_e` (and the colour of unlit materials).
    pub emission: bool,
}

impl Default for Terms {
    fn default() -> Self {
        Terms {
            ambient: true,
            diffuse: true,
            specular: true,
            attenuation: true,
            depth_cue: true,
            mirror: true,
            emission: true,
        }
    }
}

/// The `[render]` table.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Raster or trace.
    pub backend: Backend,
    /// Flat, Gouraud or Phong.
    pub shading: Shading,
    /// Skip triangles that face away from the viewer.
    pub cull_backfaces: bool,
    /// Default specular formula (a material may choose its own).
    pub specular: SpecularModel,
    /// Shadow rays (ray tracer only).
    pub shadows: bool,
    /// Mirror recursion depth (ray tracer only).
    pub max_depth: u32,
    /// The terms switched on.
    pub terms: Terms,
    /// Term images (AOVs) to render beside the image.
    pub aovs: Vec<Aov>,
}

/// A term image: one quantity of the model per pixel (SPEC §4), written as
/// `OUT.NAME.EXT` beside the image (or a layer of an OpenEXR file).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Aov {
    /// `I_a(P)·k_a`.
    Ambient,
    /// `Σ f_att·I_p·k_d·max(N·L, 0)`.
    Diffuse,
    /// `Σ f_att·I_p·k_s·spec`.
    Specular,
    /// `k_r·I_reflected` (ray tracer).
    Mirror,
    /// `k_e`.
    Emission,
    /// The shading normal N, world space (8-bit: `(N + 1)/2`).
    Normal,
    /// z_o, the view depth; the far distance on the background (8-bit: `z_o / far`).
    Depth,
    /// s_o, the depth cue's scale; 1 where nothing is cued.
    DepthCue,
    /// k_d, the diffuse colour.
    Albedo,
    /// The index of the object seen at the pixel's first sample, plus one;
    /// 0 on the background (8-bit: the code is the number).
    ObjectId,
}

impl Aov {
    /// The values a pixel: 1 for depth, the depth cue's scale and the object
    /// id, 3 for the others.
    pub fn channels(self) -> usize {
        match self {
            Aov::Depth | Aov::DepthCue | Aov::ObjectId => 1,
            _ => 3,
        }
    }

    /// Every term image, in the order of SPEC §4.
    pub const ALL: [Aov; 10] = [
        Aov::Ambient,
        Aov::Diffuse,
        Aov::Specular,
        Aov::Mirror,
        Aov::Emission,
        Aov::Normal,
        Aov::Depth,
        Aov::DepthCue,
        Aov::Albedo,
        Aov::ObjectId,
    ];

    /// The name in `--aov` lists, file names and EXR layers.
    pub fn name(self) -> &'static str {
        match self {
            Aov::Ambient => "ambient",
            Aov::Diffuse => "diffuse",
            Aov::Specular => "specular",
            Aov::Mirror => "mirror",
            Aov::Emission => "emission",
            Aov::Normal => "normal",
            Aov::Depth => "depth",
            Aov::DepthCue => "depth-cue",
            Aov::Albedo => "albedo",
            Aov::ObjectId => "object-id",
        }
    }
}

impl Default for RenderSettings {
    fn default() -> Self {
        RenderSettings {
            backend: Backend::Raster,
            shading: Shading::Phong,
            cull_backfaces: true,
            specular: SpecularModel::Phong,
            shadows: false,
            max_depth: 4,
            terms: Terms::default(),
            aovs: Vec::new(),
        }
    }
}

/// A polynomial in world coordinates, one per channel, for an ambient field.
#[derive(Clone, Debug, PartialEq)]
pub enum AmbientField {
    /// `c0 + cx·x + cy·y + cz·z` per channel.
    Linear([[f32; 4]; 3]),
    /// `c0 + cx·x + cy·y + cz·z + cxx·x² + cyy·y² + czz·z² + cxy·xy + cyz·yz + czx·zx`.
    Quadratic([[f32; 10]; 3]),
}

impl AmbientField {
    /// The same field for positions relative to `origin`: `shifted(o)` at
    /// p is `self` at p + o, the coefficients expanded in f64 (a scene
    /// stored relative to its eye, [`Scene::origin`]). The same field when
    /// `origin` is (0, 0, 0).
    pub fn shifted(self, origin: glam::DVec3) -> AmbientField {
        if origin == glam::DVec3::ZERO {
            return self;
        }
        let [ox, oy, oz] = origin.to_array();
        let f = |c: f32| c as f64;
        match self {
            AmbientField::Linear(ch) => AmbientField::Linear(ch.map(|c| {
                let c0 = f(c[0]) + f(c[1]) * ox + f(c[2]) * oy + f(c[3]) * oz;
                [c0 as f32, c[1], c[2], c[3]]
            })),
            AmbientField::Quadratic(ch) => AmbientField::Quadratic(ch.map(|c| {
                // c0 + cx·x + cy·y + cz·z + cxx·x² + cyy·y² + czz·z² + cxy·xy + cyz·yz + czx·zx
                let [c0, cx, cy, cz, cxx, cyy, czz, cxy, cyz, czx] = c.map(f);
                let value = c0
                    + cx * ox
                    + cy * oy
                    + cz * oz
                    + cxx * ox * ox
                    + cyy * oy * oy
                    + czz * oz * oz
                    + cxy * ox * oy
                    + cyz * oy * oz
                    + czx * oz * ox;
                let dx = cx + 2.0 * cxx * ox + cxy * oy + czx * oz;
                let dy = cy + 2.0 * cyy * oy + cxy * ox + cyz * oz;
                let dz = cz + 2.0 * czz * oz + cyz * oy + czx * ox;
                [
                    value as f32,
                    dx as f32,
                    dy as f32,
                    dz as f32,
                    c[4],
                    c[5],
                    c[6],
                    c[7],
                    c[8],
                    c[9],
                ]
            })),
        }
    }
}

/// The ambient light I_a.
#[derive(Clone, Debug, PartialEq)]
pub enum Ambient {
    /// The same intensity everywhere.
    Constant(Rgb),
    /// An intensity that varies over space, never below 0.
    Field(AmbientField),
}

impl Default for Ambient {
    fn default() -> Self {
        Ambient::Constant(Rgb::splat(0.2))
    }
}

/// The shape of the depth-cue curve between the reference depths.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum DepthCueCurve {
    /// Linear in depth.
    #[default]
    Linear,
    /// The lecture's "gradual exponential rise and exponential tapering": a
    /// logistic curve of the given steepness k (default 10), normalised so that
    /// it meets both end values without a jump.
    Sigmoid {
        /// k > 0; larger is steeper in the middle and flatter at the ends.
        steepness: f32,
    },
    /// Smoothstep, 3t² − 2t³: the same end values, zero slope at both ends.
    Smoothstep,
}

/// The default steepness k of the sigmoid depth-cue curve.
pub const DEFAULT_SIGMOID_STEEPNESS: f32 = 10.0;

/// Depth cueing (atmospheric attenuation): `I' = s_o·I + (1 − s_o)·I_dc`.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthCue {
    /// I_dc, the colour far objects fade into.
    pub color: Rgb,
    /// z_f, the front reference depth.
    pub front: f32,
    /// z_b, the back reference depth (`front < back`).
    pub back: f32,
    /// s_f ∈ [0, 1].
    pub front_scale: f32,
    /// s_b ∈ [0, 1].
    pub back_scale: f32,
    /// Linear or sigmoid.
    pub curve: DepthCueCurve,
}

/// Distance attenuation `f_att(d)` of a point light.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum Attenuation {
    /// `f_att = 1`.
    #[default]
    None,
    /// `1 / d`.
    Inverse,
    /// `1 / d²`.
    InverseSquare,
    /// `clamp(1 − (d/range)⁴, 0, 1)² / d²`: glTF's inverse square, windowed
    /// smoothly to zero at `range` (KHR_lights_punctual's recommendation).
    Windowed {
        /// The distance at which the light reaches zero (> 0).
        range: f32,
    },
    /// `min(1 / (c1 + c2·d + c3·d²), 1)`.
    Safe {
        /// Constant coefficient.
        c1: f32,
        /// Linear coefficient.
        c2: f32,
        /// Quadratic coefficient.
        c3: f32,
    },
}

/// A light source.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// A point source at `position`.
    Point {
        /// World position.
        position: Vec3,
        /// I_p, RGB.
        intensity: Rgb,
        /// Distance attenuation.
        attenuation: Attenuation,
    },
    /// A source at infinity shining along `direction` (towards the scene).
    Directional {
        /// Unit direction the light travels.
        direction: Vec3,
        /// I_p, RGB.
        intensity: Rgb,
    },
    /// A point source at `position` whose intensity falls off around an axis
    /// (SPEC §1): `f_spot(α)·f_att(d)·I_p`, α the angle between `direction`
    /// and the direction from the light to the lit point.
    Spot {
        /// World position.
        position: Vec3,
        /// D, the unit axis, from the light into the scene.
        direction: Vec3,
        /// I_p, RGB, on the axis.
        intensity: Rgb,
        /// Distance attenuation.
        attenuation: Attenuation,
        /// How the intensity falls off away from the axis.
        cone: SpotCone,
    },
}

impl Light {
    /// The position of a point or spot light; `None` for a directional one.
    pub fn position(&self) -> Option<Vec3> {
        match self {
            Light::Point { position, .. } | Light::Spot { position, .. } => Some(*position),
            Light::Directional { .. } => None,
        }
    }

    /// The distance attenuation of a point or spot light; `None` for a
    /// directional one (f_att = 1).
    pub fn attenuation(&self) -> Option<Attenuation> {
        match self {
            Light::Point { attenuation, .. } | Light::Spot { attenuation, .. } => {
                Some(*attenuation)
            }
            Light::Directional { .. } => None,
        }
    }

    /// The name of the light's kind, as a scene file writes it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Light::Point { .. } => "point",
            Light::Directional { .. } => "directional",
            Light::Spot { .. } => "spot",
        }
    }
}

/// The fall-off of a spot light, `f_spot(α)`, α the angle off its axis
/// (formulas in `illumination::spot_factor`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SpotCone {
    /// Warn's (fixed-function OpenGL, PHIGS PLUS): `cos(α)^p` for α ≤ cutoff, 0 beyond.
    Warn {
        /// p ≥ 0; 0 gives a hard-edged cone of full intensity.
        exponent: f32,
        /// The cut-off angle in degrees, in (0, 90].
        cutoff_degrees: f32,
    },
    /// glTF's (KHR_lights_punctual): full intensity inside the inner cone,
    /// none outside the outer one, a smooth (squared linear in cos α) ramp between.
    Smooth {
        /// θ_inner in degrees, 0 ≤ θ_inner ≤ θ_outer.
        inner_degrees: f32,
        /// θ_outer in degrees, at most 90.
        outer_degrees: f32,
    },
}

/// A material: the coefficients of the model, already multiplied by their colours.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The name the scene file or MTL gave it.
    pub name: String,
    /// k_a per channel (`ka · color`).
    pub ka: Rgb,
    /// k_d per channel (`kd · color`).
    pub kd: Rgb,
    /// k_s per channel (`ks · specular_color`).
    pub ks: Rgb,
    /// n, the specular exponent.
    pub shininess: f32,
    /// k_r per channel, the mirror reflectance (ray tracer).
    pub mirror: Rgb,
    /// Overrides the render setting's specular formula.
    pub specular: Option<SpecularModel>,
    /// k_e, light the surface emits: added unlit and unattenuated, lighting nothing else.
    pub emission: Rgb,
    /// Colour only (MTL `illum 0`): the surface shows k_d, unlit.
    pub unlit: bool,
    /// Textures that vary k_a, k_d and k_s over the surface.
    pub maps: MaterialMaps,
}

impl Material {
    /// The multipliers of k_a, k_d and k_s at a surface point: its vertex
    /// colour (which multiplies the material colour, k_a and k_d) times its
    /// textures at the point's texture coordinates, read over a footprint of
    /// `footprint` (a pixel's extent along u and v, in uv units; see
    /// [`Shape::uv_footprint`] and [`Texture::sample`]).
    #[inline]
    pub fn tint_at(&self, surface: &SurfaceGeometry, footprint: glam::Vec2) -> Tint {
        let color = surface.color.map_or(Tint::NONE, Tint::color);
        if self.maps.any() {
            color.then(self.maps.tint(surface.uv, footprint))
        } else {
            color
        }
    }
}

impl Default for Material {
    fn default() -> Self {
        Material {
            name: "default".into(),
            ka: Rgb::splat(0.2),
            kd: Rgb::splat(0.8),
            ks: Rgb::ZERO,
            shininess: 32.0,
            mirror: Rgb::ZERO,
            specular: None,
            emission: Rgb::ZERO,
            unlit: false,
            maps: MaterialMaps::default(),
        }
    }
}

/// The geometry of an object, in world space.
#[derive(Clone, Debug)]
pub enum Shape {
    /// A sphere, intersected exactly by the ray tracer and tessellated for the rasterizer.
    Sphere {
        /// Centre.
        center: Vec3,
        /// Radius (> 0).
        radius: f32,
    },
    /// An infinite plane through `point`, facing along `normal`.
    Plane {
        /// A point on the plane.
        point: Vec3,
        /// Unit normal (the front side).
        normal: Vec3,
    },
    /// A triangle mesh, shared: cloning a scene (as `illume serve` does for
    /// each request, with only its parameters changed) does not copy it.
    Mesh(std::sync::Arc<Mesh>),
}

/// One drawable thing: a shape and its material.
#[derive(Clone, Debug)]
pub struct Object {
    /// A name for messages and `explain`.
    pub name: String,
    /// Its geometry.
    pub shape: Shape,
    /// Its material.
    pub material: MaterialId,
}
