//! The TOML scene file (SPEC §3, every key in `docs/scene-format.md`).
//!
//! Parsing goes in two steps: serde reads the text into `Raw*` structs that
//! keep the source span of every value (unknown keys and wrong types are
//! refused there, with their line), then `build` checks every value's range
//! and turns it into a [`Scene`], reporting the line of the offending value.

use super::{FileError, MeshPart, load_mesh, load_obj};
use crate::math::{Rgb, Transform};
use crate::scene::{
    Ambient, AmbientField, Attenuation, Backend, Camera, DepthCue, DepthCueCurve, Encoding,
    ImageSettings, Light, Material, MaterialId, Object, Projection, RenderSettings, Scene, Shading,
    Shape, SpecularModel, Terms,
};
use glam::Vec3;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::ops::Range;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The embedded default scene (also at `scenes/default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../scenes/default.toml");
/// The Utah teapot, embedded for the default scene (provenance in `assets/PROVENANCE.md`).
const TEAPOT_OBJ: &str = include_str!("../../assets/teapot.obj");

type S<T> = Spanned<T>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    image: Option<RawImage>,
    camera: Option<RawCamera>,
    render: Option<RawRender>,
    ambient: Option<RawAmbient>,
    depth_cue: Option<S<RawDepthCue>>,
    #[serde(default)]
    lights: Vec<S<RawLight>>,
    #[serde(default)]
    materials: BTreeMap<String, S<RawMaterial>>,
    #[serde(default)]
    objects: Vec<S<RawObject>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawImage {
    width: Option<S<i64>>,
    height: Option<S<i64>>,
    background: Option<S<[f32; 3]>>,
    samples: Option<S<i64>>,
    encoding: Option<RawEncoding>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawEncoding {
    Linear,
    Srgb,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    eye: Option<S<[f32; 3]>>,
    target: Option<S<[f32; 3]>>,
    up: Option<S<[f32; 3]>>,
    fov: Option<S<f32>>,
    near: Option<S<f32>>,
    far: Option<S<f32>>,
    projection: Option<RawProjection>,
    view_height: Option<S<f32>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum RawProjection {
    Perspective,
    Orthographic,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRender {
    backend: Option<RawBackend>,
    shading: Option<RawShading>,
    cull_backfaces: Option<bool>,
    specular: Option<RawSpecular>,
    shadows: Option<bool>,
    max_depth: Option<S<i64>>,
    terms: Option<RawTerms>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawBackend {
    Raster,
    Trace,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawShading {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawSpecular {
    Phong,
    Blinn,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTerms {
    ambient: Option<bool>,
    diffuse: Option<bool>,
    specular: Option<bool>,
    attenuation: Option<bool>,
    depth_cue: Option<bool>,
    mirror: Option<bool>,
    emission: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAmbient {
    intensity: Option<S<RawCoef>>,
    field: Option<S<RawField>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawField {
    fit: Option<String>,
    samples: Option<String>,
    r: Option<Vec<f32>>,
    g: Option<Vec<f32>>,
    b: Option<Vec<f32>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
enum RawCoef {
    Scalar(f32),
    Rgb([f32; 3]),
}

impl RawCoef {
    fn rgb(self) -> Rgb {
        match self {
            RawCoef::Scalar(s) => Rgb::splat(s),
            RawCoef::Rgb(c) => Rgb::from(c),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDepthCue {
    color: Option<S<[f32; 3]>>,
    front: S<f32>,
    back: S<f32>,
    front_scale: Option<S<f32>>,
    back_scale: Option<S<f32>>,
    curve: Option<RawCurve>,
    steepness: Option<S<f32>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawCurve {
    Linear,
    Sigmoid,
    Smoothstep,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    kind: Option<RawLightKind>,
    position: Option<S<[f32; 3]>>,
    direction: Option<S<[f32; 3]>>,
    intensity: Option<S<RawCoef>>,
    attenuation: Option<S<RawAttenuation>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
enum RawLightKind {
    Point,
    Directional,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawAttenuation {
    Named(String),
    Coefficients {
        c1: Option<f32>,
        c2: Option<f32>,
        c3: Option<f32>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    color: Option<S<[f32; 3]>>,
    ka: Option<S<RawCoef>>,
    kd: Option<S<RawCoef>>,
    ks: Option<S<RawCoef>>,
    specular_color: Option<S<[f32; 3]>>,
    shininess: Option<S<f32>>,
    mirror: Option<S<RawCoef>>,
    specular: Option<RawSpecular>,
    emission: Option<S<RawCoef>>,
    unlit: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    name: Option<String>,
    sphere: Option<S<RawSphere>>,
    plane: Option<S<RawPlane>>,
    mesh: Option<S<String>>,
    material: Option<S<String>>,
    transform: Option<S<RawTransform>>,
    crease_angle: Option<S<f32>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSphere {
    center: [f32; 3],
    radius: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlane {
    point: [f32; 3],
    normal: [f32; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransform {
    translate: Option<[f32; 3]>,
    rotate_x: Option<f32>,
    rotate_y: Option<f32>,
    rotate_z: Option<f32>,
    scale: Option<RawCoef>,
}

/// Where mesh paths in a scene are looked up.
enum MeshSource<'a> {
    /// Relative to this directory (the scene file's).
    Dir(&'a Path),
    /// From the meshes embedded in the binary.
    Embedded,
    /// Relative to this directory, read through a caller's loader (a cache).
    Loader(&'a Path, &'a MeshLoader<'a>),
}

/// Loads the mesh file at a path with a crease angle in degrees, and with or
/// without its materials, as [`load_mesh`] does; a batch passes a cache.
pub type MeshLoader<'a> = dyn Fn(&Path, f32, bool) -> Result<Vec<MeshPart>, FileError> + 'a;

/// [`load_scene`], with every mesh file read through `meshes`.
pub fn load_scene_with_meshes(path: &Path, meshes: &MeshLoader) -> Result<Scene, FileError> {
    let text = super::read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    build(&text, path, MeshSource::Loader(dir, meshes))
}

/// Reads and checks the scene file at `path`; mesh paths are relative to it.
pub fn load_scene(path: &Path) -> Result<Scene, FileError> {
    let text = super::read_text(path)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    build(&text, path, MeshSource::Dir(dir))
}

/// Checks a scene given as text. With `dir`, mesh paths are relative to it;
/// without, only the embedded meshes (`teapot.obj`) can be named, as in the
/// embedded default scene.
pub fn parse_scene(text: &str, name: &Path, dir: Option<&Path>) -> Result<Scene, FileError> {
    build(
        text,
        name,
        dir.map_or(MeshSource::Embedded, MeshSource::Dir),
    )
}

struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Ctx<'_> {
    fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    fn err(
        &self,
        span: &Range<usize>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> FileError {
        FileError::new(self.path, Some(self.line(span)), message, fix)
    }

    fn finite3(&self, v: &S<[f32; 3]>, what: &str) -> Result<Vec3, FileError> {
        let a = Vec3::from(*v.get_ref());
        if !a.is_finite() {
            return Err(self.err(
                &v.span(),
                format!("{what} has a NaN or infinite component"),
                "use finite numbers",
            ));
        }
        Ok(a)
    }

    fn colour(&self, v: &S<[f32; 3]>, what: &str, max: Option<f32>) -> Result<Rgb, FileError> {
        let c = self.finite3(v, what)?;
        self.check_range(c, &v.span(), what, max)
    }

    fn coef(&self, v: &S<RawCoef>, what: &str, max: Option<f32>) -> Result<Rgb, FileError> {
        let c = v.get_ref().rgb();
        if !c.is_finite() {
            return Err(self.err(
                &v.span(),
                format!("{what} is NaN or infinite"),
                "use finite numbers",
            ));
        }
        self.check_range(c, &v.span(), what, max)
    }

    fn check_range(
        &self,
        c: Rgb,
        span: &Range<usize>,
        what: &str,
        max: Option<f32>,
    ) -> Result<Rgb, FileError> {
        if c.min_element() < 0.0 {
            return Err(self.err(
                span,
                format!("{what} is negative ({} {} {})", c.x, c.y, c.z),
                "intensities and coefficients must be ≥ 0",
            ));
        }
        if let Some(m) = max.filter(|&m| c.max_element() > m) {
            return Err(self.err(
                span,
                format!("{what} ({} {} {}) is above {m}", c.x, c.y, c.z),
                format!("{what} must lie in [0, {m}]"),
            ));
        }
        Ok(c)
    }

    fn positive(&self, v: &S<f32>, what: &str) -> Result<f32, FileError> {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(self.err(
                &v.span(),
                format!("{what} must be a finite number > 0, not {x}"),
                format!("give {what} a positive value"),
            ));
        }
        Ok(x)
    }

    fn unit(&self, v: &S<f32>, what: &str) -> Result<f32, FileError> {
        let x = *v.get_ref();
        if !(0.0..=1.0).contains(&x) {
            return Err(self.err(
                &v.span(),
                format!("{what} must lie in [0, 1], not {x}"),
                format!("give {what} a value between 0 and 1"),
            ));
        }
        Ok(x)
    }

    fn int_in(&self, v: &S<i64>, what: &str, lo: i64, hi: i64) -> Result<u32, FileError> {
        let x = *v.get_ref();
        if !(lo..=hi).contains(&x) {
            return Err(self.err(
                &v.span(),
                format!("{what} must be an integer from {lo} to {hi}, not {x}"),
                format!("set {what} within {lo}..={hi}"),
            ));
        }
        Ok(x as u32)
    }
}

fn build(text: &str, path: &Path, meshes: MeshSource) -> Result<Scene, FileError> {
    let ctx = Ctx { text, path };
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| ctx.line(&s));
        let message = e.message().trim().to_string();
        let fix = if message.contains("unknown field") {
            "remove or rename the key (every key is listed in docs/scene-format.md)"
        } else if message.contains("unknown variant") {
            "use one of the values listed in the message"
        } else if message.contains("missing field") {
            "add the missing key"
        } else {
            "fix the TOML syntax or the value's type (docs/scene-format.md)"
        };
        FileError::new(path, line, message, fix)
    })?;

    // [image]
    let mut image = ImageSettings::default();
    if let Some(i) = &raw.image {
        if let Some(w) = &i.width {
            image.width = ctx.int_in(w, "width", 1, 16384)?;
        }
        if let Some(h) = &i.height {
            image.height = ctx.int_in(h, "height", 1, 16384)?;
        }
        if let Some(b) = &i.background {
            image.background = ctx.colour(b, "background", None)?;
        }
        if let Some(s) = &i.samples {
            image.samples = ctx.int_in(s, "samples", 1, 256)?;
        }
        if let Some(e) = i.encoding {
            image.encoding = match e {
                RawEncoding::Linear => Encoding::Linear,
                RawEncoding::Srgb => Encoding::Srgb,
            };
        }
    }

    // [camera]
    let mut camera = Camera::default();
    let mut camera_span = 0..0;
    if let Some(c) = &raw.camera {
        if let Some(v) = &c.eye {
            camera.eye = ctx.finite3(v, "eye")?;
            camera_span = v.span();
        }
        if let Some(v) = &c.target {
            camera.target = ctx.finite3(v, "target")?;
        }
        if let Some(v) = &c.up {
            camera.up = ctx.finite3(v, "up")?;
            if camera.up.length_squared() == 0.0 {
                return Err(ctx.err(
                    &v.span(),
                    "the up vector has zero length",
                    "give a direction such as [0, 1, 0]",
                ));
            }
            camera_span = v.span();
        }
        if let Some(v) = &c.fov {
            let f = *v.get_ref();
            if !(f > 0.0 && f < 180.0) {
                return Err(ctx.err(
                    &v.span(),
                    format!("fov must lie strictly between 0 and 180 degrees, not {f}"),
                    "use e.g. fov = 45.0",
                ));
            }
            camera.fov_y_degrees = f;
        }
        if let Some(v) = &c.near {
            camera.near = ctx.positive(v, "near")?;
        }
        if let Some(v) = &c.far {
            camera.far = ctx.positive(v, "far")?;
            if camera.near >= camera.far {
                return Err(ctx.err(
                    &v.span(),
                    format!(
                        "near ({}) must be less than far ({})",
                        camera.near, camera.far
                    ),
                    "make near smaller than far",
                ));
            }
        }
        if camera.near >= camera.far {
            let span = c.near.as_ref().map(|n| n.span()).unwrap_or(0..0);
            return Err(ctx.err(
                &span,
                format!(
                    "near ({}) must be less than far ({})",
                    camera.near, camera.far
                ),
                "make near smaller than far",
            ));
        }
        if c.projection == Some(RawProjection::Orthographic) {
            let Some(h) = &c.view_height else {
                return Err(FileError::new(
                    path,
                    None,
                    "an orthographic camera needs `view_height`",
                    "add view_height = <world units> to [camera]",
                ));
            };
            camera.projection = Projection::Orthographic {
                view_height: ctx.positive(h, "view_height")?,
            };
        }
    }
    if crate::math::Frame::from_look_at(camera.eye, camera.target, camera.up).is_none() {
        return Err(ctx.err(
            &camera_span,
            "the camera is degenerate: eye equals target, or up is parallel to the view direction",
            "move the target away from the eye, or choose another up vector",
        ));
    }

    // [render]
    let mut render = RenderSettings::default();
    if let Some(r) = &raw.render {
        if let Some(b) = r.backend {
            render.backend = match b {
                RawBackend::Raster => Backend::Raster,
                RawBackend::Trace => Backend::Trace,
            };
        }
        if let Some(s) = r.shading {
            render.shading = match s {
                RawShading::Flat => Shading::Flat,
                RawShading::Gouraud => Shading::Gouraud,
                RawShading::Phong => Shading::Phong,
            };
        }
        render.cull_backfaces = r.cull_backfaces.unwrap_or(render.cull_backfaces);
        if let Some(s) = r.specular {
            render.specular = specular_model(s);
        }
        render.shadows = r.shadows.unwrap_or(render.shadows);
        if let Some(d) = &r.max_depth {
            render.max_depth = ctx.int_in(d, "max_depth", 0, 64)?;
        }
        if let Some(t) = &r.terms {
            let d = Terms::default();
            render.terms = Terms {
                ambient: t.ambient.unwrap_or(d.ambient),
                diffuse: t.diffuse.unwrap_or(d.diffuse),
                specular: t.specular.unwrap_or(d.specular),
                attenuation: t.attenuation.unwrap_or(d.attenuation),
                depth_cue: t.depth_cue.unwrap_or(d.depth_cue),
                mirror: t.mirror.unwrap_or(d.mirror),
                emission: t.emission.unwrap_or(d.emission),
            };
        }
    }

    // [ambient]
    let mut ambient = Ambient::default();
    if let Some(a) = &raw.ambient {
        match (&a.intensity, &a.field) {
            (Some(_), Some(f)) => {
                return Err(ctx.err(
                    &f.span(),
                    "[ambient] has both `intensity` and `field`",
                    "keep one of them",
                ));
            }
            (Some(i), None) => {
                ambient = Ambient::Constant(ctx.coef(i, "ambient intensity", None)?)
            }
            (None, Some(f)) => ambient = Ambient::Field(ambient_field(&ctx, f)?),
            (None, None) => {}
        }
    }

    // [depth_cue]
    let depth_cue = match &raw.depth_cue {
        None => None,
        Some(d) => {
            let r = d.get_ref();
            let front = *r.front.get_ref();
            let back = *r.back.get_ref();
            if !front.is_finite() || !back.is_finite() || front >= back {
                return Err(ctx.err(
                    &r.back.span(),
                    format!("depth cue front ({front}) must be less than back ({back})"),
                    "make front < back (distances from the eye along the view axis)",
                ));
            }
            Some(DepthCue {
                color: r
                    .color
                    .as_ref()
                    .map(|c| ctx.colour(c, "depth cue color", None))
                    .transpose()?
                    .unwrap_or(Rgb::ZERO),
                front,
                back,
                front_scale: r
                    .front_scale
                    .as_ref()
                    .map(|v| ctx.unit(v, "front_scale"))
                    .transpose()?
                    .unwrap_or(1.0),
                back_scale: r
                    .back_scale
                    .as_ref()
                    .map(|v| ctx.unit(v, "back_scale"))
                    .transpose()?
                    .unwrap_or(0.0),
                curve: match (r.curve, &r.steepness) {
                    (Some(RawCurve::Sigmoid), k) => DepthCueCurve::Sigmoid {
                        steepness: k
                            .as_ref()
                            .map(|k| ctx.positive(k, "steepness"))
                            .transpose()?
                            .unwrap_or(crate::scene::DEFAULT_SIGMOID_STEEPNESS),
                    },
                    (_, Some(k)) => {
                        return Err(ctx.err(
                            &k.span(),
                            "`steepness` applies only to curve = \"sigmoid\"",
                            "remove steepness, or set curve = \"sigmoid\"",
                        ));
                    }
                    (Some(RawCurve::Smoothstep), None) => DepthCueCurve::Smoothstep,
                    (Some(RawCurve::Linear) | None, None) => DepthCueCurve::Linear,
                },
            })
        }
    };

    // [[lights]]
    let mut lights = Vec::new();
    for l in &raw.lights {
        let r = l.get_ref();
        let intensity = r
            .intensity
            .as_ref()
            .map(|i| ctx.coef(i, "light intensity", None))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let kind = r.kind.unwrap_or(RawLightKind::Point);
        lights.push(match kind {
            RawLightKind::Point => {
                let Some(p) = &r.position else {
                    return Err(ctx.err(
                        &l.span(),
                        "a point light needs `position`",
                        "add position = [x, y, z], or kind = \"directional\" with a direction",
                    ));
                };
                Light::Point {
                    position: ctx.finite3(p, "light position")?,
                    intensity,
                    attenuation: r
                        .attenuation
                        .as_ref()
                        .map(|a| attenuation(&ctx, a))
                        .transpose()?
                        .unwrap_or_default(),
                }
            }
            RawLightKind::Directional => {
                let Some(d) = &r.direction else {
                    return Err(ctx.err(
                        &l.span(),
                        "a directional light needs `direction`",
                        "add direction = [x, y, z], the way the light travels",
                    ));
                };
                let Some(direction) = ctx.finite3(d, "light direction")?.try_normalize() else {
                    return Err(ctx.err(
                        &d.span(),
                        "the light direction has zero length",
                        "give a direction such as [0, -1, 0]",
                    ));
                };
                if let Some(a) = &r.attenuation {
                    return Err(ctx.err(
                        &a.span(),
                        "a directional light has no attenuation (f_att = 1)",
                        "remove `attenuation` or use a point light",
                    ));
                }
                Light::Directional {
                    direction,
                    intensity,
                }
            }
        });
    }

    // [materials.*]
    let mut materials = vec![Material::default()];
    let mut material_ids: HashMap<String, MaterialId> = HashMap::new();
    for (name, m) in &raw.materials {
        let r = m.get_ref();
        let color = r
            .color
            .as_ref()
            .map(|c| ctx.colour(c, "color", Some(1.0)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let specular_color = r
            .specular_color
            .as_ref()
            .map(|c| ctx.colour(c, "specular_color", Some(1.0)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let d = Material::default();
        let coef = |v: &Option<S<RawCoef>>, what: &str, default: Rgb| -> Result<Rgb, FileError> {
            Ok(v.as_ref()
                .map(|c| ctx.coef(c, what, Some(1.0)))
                .transpose()?
                .unwrap_or(default))
        };
        let shininess = match &r.shininess {
            Some(s) => {
                let n = *s.get_ref();
                if !(n.is_finite() && n >= 0.0) {
                    return Err(ctx.err(
                        &s.span(),
                        format!("shininess must be a finite number ≥ 0, not {n}"),
                        "use e.g. shininess = 40.0",
                    ));
                }
                n
            }
            None => d.shininess,
        };
        materials.push(Material {
            name: name.clone(),
            ka: coef(&r.ka, "ka", d.ka)? * color,
            kd: coef(&r.kd, "kd", d.kd)? * color,
            ks: coef(&r.ks, "ks", d.ks)? * specular_color,
            shininess,
            mirror: coef(&r.mirror, "mirror", d.mirror)?,
            specular: r.specular.map(specular_model),
            emission: r
                .emission
                .as_ref()
                .map(|e| ctx.coef(e, "emission", None))
                .transpose()?
                .unwrap_or(Rgb::ZERO),
            unlit: r.unlit.unwrap_or(false),
        });
        material_ids.insert(name.clone(), materials.len() as MaterialId - 1);
    }

    // [[objects]]
    let mut objects = Vec::new();
    for (index, o) in raw.objects.iter().enumerate() {
        let r = o.get_ref();
        let name = r
            .name
            .clone()
            .unwrap_or_else(|| format!("object {}", index + 1));
        let material = match &r.material {
            Some(m) => Some(*material_ids.get(m.get_ref()).ok_or_else(|| {
                let mut known: Vec<&str> = material_ids.keys().map(|s| s.as_str()).collect();
                known.sort();
                ctx.err(
                    &m.span(),
                    format!("material '{}' is not defined", m.get_ref()),
                    if known.is_empty() {
                        "define it in a [materials.NAME] table".to_string()
                    } else {
                        format!(
                            "define [materials.{}] or use one of: {}",
                            m.get_ref(),
                            known.join(", ")
                        )
                    },
                )
            })?),
            None => None,
        };
        let transform = match &r.transform {
            Some(t) => {
                let tr = t.get_ref();
                let scale = tr.scale.map(RawCoef::rgb).unwrap_or(Vec3::ONE);
                let transform = Transform {
                    translate: Vec3::from(tr.translate.unwrap_or([0.0; 3])),
                    rotate_degrees: Vec3::new(
                        tr.rotate_x.unwrap_or(0.0),
                        tr.rotate_y.unwrap_or(0.0),
                        tr.rotate_z.unwrap_or(0.0),
                    ),
                    scale,
                };
                if !(transform.translate.is_finite()
                    && transform.rotate_degrees.is_finite()
                    && scale.is_finite())
                    || scale.abs().min_element() == 0.0
                {
                    return Err(ctx.err(
                        &t.span(),
                        "the transform has a NaN, infinite or zero-scale component",
                        "use finite numbers and a non-zero scale",
                    ));
                }
                transform
            }
            None => Transform::default(),
        };
        let shapes = [r.sphere.is_some(), r.plane.is_some(), r.mesh.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        if shapes != 1 {
            return Err(ctx.err(
                &o.span(),
                format!(
                    "{name} must have exactly one of `sphere`, `plane` or `mesh` (it has {shapes})"
                ),
                "give each [[objects]] entry one shape",
            ));
        }
        let m = transform.to_world_from_object();
        if let Some(s) = &r.sphere {
            let raw_s = s.get_ref();
            let center = Vec3::from(raw_s.center);
            if !(center.is_finite() && raw_s.radius.is_finite() && raw_s.radius > 0.0) {
                return Err(ctx.err(
                    &s.span(),
                    "a sphere needs a finite center and a radius > 0",
                    "e.g. sphere = { center = [0, 1, 0], radius = 0.5 }",
                ));
            }
            let sc = transform.scale.abs();
            if sc.max_element() - sc.min_element() > 1e-6 * sc.max_element() {
                return Err(ctx.err(
                    &s.span(),
                    "a sphere cannot be scaled unevenly",
                    "use one scale factor, or a mesh for an ellipsoid",
                ));
            }
            objects.push(Object {
                name,
                shape: Shape::Sphere {
                    center: m.transform_point3(center),
                    radius: raw_s.radius * sc.x,
                },
                material: material.unwrap_or(0),
            });
        } else if let Some(p) = &r.plane {
            let raw_p = p.get_ref();
            let point = Vec3::from(raw_p.point);
            let normal = Vec3::from(raw_p.normal);
            let Some(normal) = normal.try_normalize().filter(|_| point.is_finite()) else {
                return Err(ctx.err(
                    &p.span(),
                    "a plane needs a finite point and a non-zero normal",
                    "e.g. plane = { point = [0, 0, 0], normal = [0, 1, 0] }",
                ));
            };
            objects.push(Object {
                name,
                shape: Shape::Plane {
                    point: m.transform_point3(point),
                    normal: (transform.to_normal_matrix() * normal).normalize(),
                },
                material: material.unwrap_or(0),
            });
        } else if let Some(mesh_path) = &r.mesh {
            let crease = match &r.crease_angle {
                Some(c) => {
                    let a = *c.get_ref();
                    if !(0.0..=180.0).contains(&a) {
                        return Err(ctx.err(
                            &c.span(),
                            format!("crease_angle must lie in [0, 180] degrees, not {a}"),
                            "use e.g. crease_angle = 60.0",
                        ));
                    }
                    a
                }
                None => 60.0,
            };
            let parts = load_object_mesh(&ctx, mesh_path, &meshes, crease, material.is_none())?;
            for part in parts {
                let MeshPart {
                    name: part_name,
                    mut mesh,
                    material: file_material,
                } = part;
                mesh.transform(&transform);
                let id = match (material, file_material) {
                    (Some(id), _) => id,
                    (None, Some(mut fm)) => {
                        fm.name = format!("{}:{}", mesh_path.get_ref(), fm.name);
                        materials.push(fm);
                        materials.len() as MaterialId - 1
                    }
                    (None, None) => 0,
                };
                objects.push(Object {
                    name: if part_name == "default" {
                        name.clone()
                    } else {
                        format!("{name}/{part_name}")
                    },
                    shape: Shape::Mesh(mesh),
                    material: id,
                });
            }
        }
    }

    Ok(Scene {
        image,
        camera,
        render,
        ambient,
        depth_cue,
        lights,
        materials,
        objects,
    })
}

fn specular_model(s: RawSpecular) -> SpecularModel {
    match s {
        RawSpecular::Phong => SpecularModel::Phong,
        RawSpecular::Blinn => SpecularModel::Blinn,
    }
}

fn attenuation(ctx: &Ctx, a: &S<RawAttenuation>) -> Result<Attenuation, FileError> {
    match a.get_ref() {
        RawAttenuation::Named(n) => match n.as_str() {
            "none" => Ok(Attenuation::None),
            "inverse" => Ok(Attenuation::Inverse),
            "inverse-square" => Ok(Attenuation::InverseSquare),
            other => Err(ctx.err(
                &a.span(),
                format!("unknown attenuation '{other}'"),
                "use \"none\", \"inverse\", \"inverse-square\" or { c1 = 1.0, c2 = 0.0, c3 = 0.0 }",
            )),
        },
        RawAttenuation::Coefficients { c1, c2, c3 } => {
            let (c1, c2, c3) = (c1.unwrap_or(1.0), c2.unwrap_or(0.0), c3.unwrap_or(0.0));
            let all = [c1, c2, c3];
            if all.iter().any(|c| !c.is_finite() || *c < 0.0) || all.iter().all(|c| *c == 0.0) {
                return Err(ctx.err(&a.span(), format!("attenuation coefficients ({c1}, {c2}, {c3}) must be finite, ≥ 0 and not all 0"), "use e.g. { c1 = 1.0, c2 = 0.05, c3 = 0.01 }"));
            }
            Ok(Attenuation::Safe { c1, c2, c3 })
        }
    }
}

fn ambient_field(ctx: &Ctx, f: &S<RawField>) -> Result<AmbientField, FileError> {
    let r = f.get_ref();
    if r.fit.is_some() || r.samples.is_some() {
        return Err(ctx.err(
            &f.span(),
            "fitting the ambient field to measured samples is not supported yet",
            "give the polynomial's coefficients: field = { r = [c0, cx, cy, cz], g = [...], b = [...] }",
        ));
    }
    let (Some(cr), Some(cg), Some(cb)) = (&r.r, &r.g, &r.b) else {
        return Err(ctx.err(
            &f.span(),
            "an ambient field needs coefficient lists r, g and b",
            "field = { r = [c0, cx, cy, cz], g = [...], b = [...] }",
        ));
    };
    let len = cr.len();
    if cg.len() != len || cb.len() != len || !(len == 4 || len == 10) {
        return Err(ctx.err(
            &f.span(),
            "r, g and b must each have 4 (linear) or 10 (quadratic) coefficients",
            "linear: [c0, cx, cy, cz]; quadratic adds [cxx, cyy, czz, cxy, cyz, czx]",
        ));
    }
    if cr.iter().chain(cg).chain(cb).any(|c| !c.is_finite()) {
        return Err(ctx.err(
            &f.span(),
            "an ambient field coefficient is NaN or infinite",
            "use finite numbers",
        ));
    }
    Ok(if len == 4 {
        AmbientField::Linear([cr, cg, cb].map(|c| [c[0], c[1], c[2], c[3]]))
    } else {
        AmbientField::Quadratic([cr, cg, cb].map(|c| std::array::from_fn(|i| c[i])))
    })
}

fn load_object_mesh(
    ctx: &Ctx,
    mesh_path: &S<String>,
    source: &MeshSource,
    crease: f32,
    materials: bool,
) -> Result<Vec<MeshPart>, FileError> {
    let rel = PathBuf::from(mesh_path.get_ref());
    let wrap = |e: FileError| {
        // Keep the mesh file's own location, and say which scene line asked for it.
        FileError {
            fix: format!(
                "{} (the mesh is named at {}:{})",
                e.fix,
                ctx.path.display(),
                ctx.line(&mesh_path.span())
            ),
            ..e
        }
    };
    match source {
        MeshSource::Dir(dir) | MeshSource::Loader(dir, _) => {
            let full = dir.join(&rel);
            if !full.is_file() {
                return Err(ctx.err(
                    &mesh_path.span(),
                    format!(
                        "mesh file '{}' does not exist (looked for {})",
                        rel.display(),
                        full.display()
                    ),
                    "check the path; it is relative to the scene file",
                ));
            }
            match source {
                MeshSource::Loader(_, load) => load(&full, crease, materials).map_err(wrap),
                _ => load_mesh(&full, crease, materials).map_err(wrap),
            }
        }
        MeshSource::Embedded => {
            if rel.file_name().and_then(|n| n.to_str()) == Some("teapot.obj") {
                load_obj(TEAPOT_OBJ, Path::new("<embedded teapot.obj>"), crease, None).map_err(wrap)
            } else {
                Err(ctx.err(
                    &mesh_path.span(),
                    format!("'{}' is not an embedded mesh", rel.display()),
                    "the embedded scene can only use teapot.obj",
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scene, FileError> {
        parse_scene(text, Path::new("test.toml"), None)
    }

    #[test]
    fn default_scene_parses() {
        let s = parse(DEFAULT_SCENE).unwrap();
        assert!(s.lights.len() >= 2);
        assert!(s.objects.iter().any(|o| matches!(o.shape, Shape::Mesh(_))));
        assert!(
            s.objects
                .iter()
                .any(|o| matches!(o.shape, Shape::Plane { .. }))
        );
    }

    #[test]
    fn coefficients_multiply_colours() {
        let s = parse("[materials.m]\ncolor = [0.5, 1.0, 0.0]\nka = 0.4\nkd = [0.2, 0.4, 0.6]\nks = 0.5\nspecular_color = [1.0, 0.5, 0.25]\n[[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\nmaterial = \"m\"\n").unwrap();
        let m = &s.materials[s.objects[0].material as usize];
        assert_eq!(m.ka, Rgb::new(0.2, 0.4, 0.0));
        assert_eq!(m.kd, Rgb::new(0.1, 0.4, 0.0));
        assert_eq!(m.ks, Rgb::new(0.5, 0.25, 0.125));
    }

    #[test]
    fn errors_carry_lines() {
        let cases: &[(&str, usize, &str)] = &[
            ("[camera]\nnear = 10.0\nfar = 1.0\n", 3, "less than far"),
            ("[camera]\nup = [0, 0, 0]\n", 2, "zero length"),
            ("\n[materials.a]\nkd = 1.5\n", 3, "above 1"),
            (
                "[[lights]]\nposition = [0, 0, 0]\nintensity = [-1, 0, 0]\n",
                3,
                "negative",
            ),
            ("[image]\nwidth = 0\n", 2, "width"),
            ("[image]\nwidht = 3\n", 2, "unknown field"),
            ("[render]\nbackend = \"rays\"\n", 2, "unknown variant"),
            (
                "[[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\nmaterial = \"nope\"\n",
                3,
                "not defined",
            ),
            ("[camera]\nfov = nan\n", 2, "fov"),
            (
                "[camera]\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n",
                2,
                "degenerate",
            ),
            (
                "[depth_cue]\nfront = 5.0\nback = 1.0\n",
                3,
                "less than back",
            ),
        ];
        for (text, line, needle) in cases {
            let e = parse(text).unwrap_err();
            assert_eq!(e.line, Some(*line), "{text}: {e}");
            assert!(e.to_string().contains(needle), "{text}: {e}");
            assert!(!e.fix.is_empty());
        }
    }
}
