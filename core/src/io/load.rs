//! The one way from where a scene comes from — a scene file, a mesh file on
//! its own, TOML in memory or on standard input, or the embedded default —
//! with a front end's overrides, to a scene ready to render: what
//! `illume render`, `illume explain` and the Python package call.

use super::{DEFAULT_SCENE, FileError};
use crate::scene::{Backend, Overrides, Scene, Turntable};
use std::path::Path;

/// The name the embedded default scene has in messages.
pub const DEFAULT_SCENE_NAME: &str = "<embedded default scene>";

/// Where a scene comes from.
pub enum Source<'a> {
    /// The embedded default scene (the Utah teapot, `scenes/default.toml`).
    Default,
    /// A scene file (TOML), or a mesh file (OBJ, PLY, glTF), which renders
    /// on its own: framed for the final image size, with default lights
    /// (or the file's own camera and lights).
    File(&'a Path),
    /// Scene TOML in memory: `name` stands for it in messages, and mesh paths
    /// in it are relative to `dir`.
    Text {
        /// The TOML.
        toml: &'a str,
        /// What messages call it.
        name: &'a Path,
        /// The folder mesh paths are relative to.
        dir: &'a Path,
    },
    /// Scene TOML from a reader (standard input): `name` stands for it in
    /// messages, and mesh paths are relative to the current folder.
    Reader {
        /// Where the TOML is read from.
        reader: &'a mut dyn std::io::Read,
        /// What messages call it.
        name: &'a Path,
    },
}

/// The embedded default scene, as `illume render` without a scene renders it.
///
/// ```
/// let scene = illume::io::default_scene().unwrap();
/// assert_eq!((scene.image.width, scene.image.height), (960, 540));
/// ```
pub fn default_scene() -> Result<Scene, FileError> {
    super::parse_scene(DEFAULT_SCENE, Path::new(DEFAULT_SCENE_NAME), None)
}

/// Loads a scene and applies `overrides` (a command line's `--width`,
/// `--backend`, …): the scene's own warnings are in [`Scene::warnings`], and
/// what its backend cannot do in [`Scene::unhonoured`]. A scene without
/// objects is refused (its image would be only the background).
///
/// ```
/// use illume::io::{Source, load};
/// use illume::scene::{Backend, Overrides};
/// let overrides = Overrides { width: Some(64), height: Some(36), backend: Some(Backend::Trace), ..Overrides::default() };
/// let scene = load(Source::Default, &overrides).unwrap();
/// assert_eq!((scene.image.width, scene.render.backend), (64, Backend::Trace));
///
/// let toml = "[[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\n";
/// let scene = load(Source::Text { toml, name: "inline".as_ref(), dir: ".".as_ref() }, &Overrides::default()).unwrap();
/// assert_eq!(scene.objects.len(), 1);
/// let empty = load(Source::Text { toml: "", name: "empty".as_ref(), dir: ".".as_ref() }, &Overrides::default());
/// assert!(empty.unwrap_err().message.contains("no objects"));
/// ```
pub fn load(source: Source, overrides: &Overrides) -> Result<Scene, FileError> {
    let (mut scene, name) = match source {
        // Framed (or seen by the file's own camera) for the final image size.
        Source::File(path) if super::is_mesh_path(path) => {
            return super::load_mesh_scene(path, Turntable::STILL, overrides);
        }
        Source::File(path) => (super::load_scene(path)?, path),
        Source::Default => (default_scene()?, Path::new(DEFAULT_SCENE_NAME)),
        Source::Text { toml, name, dir } => (super::parse_scene(toml, name, Some(dir))?, name),
        Source::Reader { reader, name } => {
            (super::read_scene_from(reader, name, Path::new(""))?, name)
        }
    };
    overrides.apply(&mut scene);
    if scene.objects.is_empty() {
        return Err(FileError::new(
            name,
            None,
            "the scene has no objects, so the image would be only the background",
            "add an [[objects]] table: a mesh, a sphere or a plane (docs/scene-format.md)",
        )
        .kind(super::ErrorKind::Missing));
    }
    Ok(scene)
}

impl Scene {
    /// What the scene asks that its backend cannot do (SPEC §2), to say
    /// rather than drop silently: the rasterizer has no shadows and no mirror
    /// reflection.
    ///
    /// ```
    /// let mut scene = illume::io::default_scene().unwrap();
    /// scene.render.shadows = true;
    /// assert_eq!(scene.unhonoured(), ["the rasterizer has no shadows; use --backend trace"]);
    /// ```
    pub fn unhonoured(&self) -> Vec<&'static str> {
        let mut said = Vec::new();
        if self.render.backend != Backend::Raster {
            return said;
        }
        if self.render.shadows {
            said.push("the rasterizer has no shadows; use --backend trace");
        }
        let mirrors = self.render.terms.mirror
            && self.render.max_depth > 0
            && self.objects.iter().any(|o| {
                self.materials
                    .get(o.material as usize)
                    .is_some_and(|m| m.mirror.max_element() > 0.0)
            });
        if mirrors {
            said.push(
                "the rasterizer has no mirror reflection (materials with `mirror` are drawn without it); use --backend trace",
            );
        }
        said
    }
}
