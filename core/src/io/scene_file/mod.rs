//! The TOML scene file (SPEC §3, every key in `docs/scene-format.md`).
//!
//! Parsing goes in two steps: serde reads the text into the `raw` types that
//! keep the source span of every value (unknown keys and wrong types are
//! refused there, with their line), then one builder per table checks every
//! value's range (with the helpers in `check`) and turns it into part of a
//! [`Scene`], reporting the line of the offending value.

mod check;
mod lighting;
mod materials;
mod objects;
mod raw;
mod settings;

use super::{ErrorKind, FileError};
use crate::scene::Scene;
use check::Ctx;
pub use check::MAX_COEFFICIENT;
use raw::RawScene;
use std::path::Path;

/// The embedded default scene (also at `scenes/default.toml`).
pub const DEFAULT_SCENE: &str = include_str!("../../../../scenes/default.toml");
/// The Utah teapot, embedded for the default scene (provenance in `assets/PROVENANCE.md`).
pub(super) const TEAPOT_OBJ: &str = include_str!("../../../../assets/teapot.obj");

/// Where mesh paths in a scene are looked up.
pub(super) enum MeshSource<'a> {
    /// Relative to this directory (the scene file's).
    Dir(&'a Path),
    /// From the meshes embedded in the binary.
    Embedded,
    /// Relative to this directory, read through a caller's loader (a cache).
    Loader(&'a Path, &'a MeshLoader<'a>),
    /// A program's scene: meshes named `memory:N` from its loader, files
    /// through the same loader relative to `dir`, or the embedded meshes
    /// without one.
    Program {
        dir: Option<&'a Path>,
        load: &'a MeshLoader<'a>,
    },
}

impl MeshSource<'_> {
    /// The folder that relative paths start from, if the scene has one.
    pub(super) fn dir(&self) -> Option<&Path> {
        match self {
            MeshSource::Dir(dir) | MeshSource::Loader(dir, _) => Some(dir),
            MeshSource::Program { dir, .. } => *dir,
            MeshSource::Embedded => None,
        }
    }
}

/// Loads the mesh file at a path with a crease angle in degrees, and with or
/// without its materials, as [`super::load_mesh`] does; a batch passes a cache.
/// What the file gets wrong and illume repairs goes to the [`super::Warnings`].
pub type MeshLoader<'a> =
    dyn Fn(&Path, f32, bool, &super::Warnings) -> Result<Vec<super::MeshPart>, FileError> + 'a;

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

/// Reads a scene from `reader` (standard input, `illume render -`); `name`
/// stands for it in messages, mesh paths are relative to `dir`.
pub fn read_scene_from(
    reader: &mut dyn std::io::Read,
    name: &Path,
    dir: &Path,
) -> Result<Scene, FileError> {
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes).map_err(|e| {
        FileError::new(
            name,
            None,
            format!("cannot read the scene: {e}"),
            "pipe a TOML scene file in: illume render - < scene.toml",
        )
        .kind(ErrorKind::Unreadable)
    })?;
    let text = super::text_from_bytes(bytes, name)?;
    build(&text, name, MeshSource::Dir(dir))
}

/// [`parse_scene`] of text whose mesh paths are relative to `dir` and read
/// through `meshes` (a cache): `illume serve` re-reads its edited scene this way.
pub fn parse_scene_with_meshes(
    text: &str,
    name: &Path,
    dir: &Path,
    meshes: &MeshLoader,
) -> Result<Scene, FileError> {
    build(text, name, MeshSource::Loader(dir, meshes))
}

/// [`parse_scene`] for a program that holds meshes in memory (the Python
/// package): a mesh named `memory:N` ([`super::MEMORY_MESH_PREFIX`]) is asked
/// of `meshes` by that name; other mesh paths are read through `meshes`
/// relative to `dir`, or without `dir` are the embedded meshes.
pub fn parse_program_scene(
    text: &str,
    name: &Path,
    dir: Option<&Path>,
    meshes: &MeshLoader,
) -> Result<Scene, FileError> {
    build(text, name, MeshSource::Program { dir, load: meshes })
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

fn build(text: &str, path: &Path, meshes: MeshSource) -> Result<Scene, FileError> {
    let warnings = super::Warnings::new();
    let ctx = Ctx {
        text,
        path,
        warnings: &warnings,
        origin: glam::DVec3::ZERO,
    };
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
        let kind = if message.contains("missing field") {
            ErrorKind::Missing
        } else {
            ErrorKind::Malformed
        };
        FileError::new(path, line, message, fix).kind(kind)
    })?;

    let ctx = Ctx {
        origin: check::far_origin(
            raw.camera
                .as_ref()
                .and_then(|c| c.eye.as_ref())
                .map(|e| *e.get_ref()),
        ),
        ..ctx
    };

    // A mesh file named by several objects is read once; each object gets a
    // copy. (Only those: holding a copy of a mesh used once would double the
    // memory of a large one.)
    let shared: Vec<std::path::PathBuf> = match &meshes {
        MeshSource::Dir(dir) => shared_meshes(&raw, dir),
        _ => Vec::new(),
    };
    let cache = super::MeshCache::new();
    let cached = |file: &Path, crease: f32, materials: bool, warnings: &super::Warnings| {
        if !shared.iter().any(|s| s == file) {
            return super::load_mesh(file, crease, materials, warnings);
        }
        cache.load(file, crease, materials, warnings)
    };
    let meshes = match meshes {
        MeshSource::Dir(dir) if !shared.is_empty() => MeshSource::Loader(dir, &cached),
        other => other,
    };

    // Table by table, in the order of the format's reference.
    let image = settings::image(&ctx, raw.image.as_ref())?;
    let camera = settings::camera(&ctx, raw.camera.as_ref(), &meshes)?;
    let render = settings::render(&ctx, raw.render.as_ref())?;
    let ambient = lighting::ambient(&ctx, raw.ambient.as_ref(), &meshes)?;
    let depth_cue = lighting::depth_cue(&ctx, raw.depth_cue.as_ref())?;
    let lights = lighting::lights(&ctx, &raw.lights)?;
    let (mut materials, material_ids) = materials::materials(&ctx, &raw.materials, &meshes)?;
    let objects = objects::objects(
        &ctx,
        &raw.objects,
        &material_ids,
        &mut materials,
        &meshes,
        camera.eye,
    )?;
    Ok(Scene {
        image,
        camera,
        render,
        ambient,
        depth_cue,
        lights,
        materials,
        objects,
        warnings: warnings.take(),
        origin: ctx.origin,
    })
}

/// The mesh files that more than one object names, as paths under `dir`.
fn shared_meshes(raw: &RawScene, dir: &Path) -> Vec<std::path::PathBuf> {
    let mut uses: std::collections::BTreeMap<&str, usize> = Default::default();
    for o in &raw.objects {
        if let Some(m) = &o.get_ref().mesh {
            *uses.entry(m.get_ref().as_str()).or_default() += 1;
        }
    }
    uses.iter()
        .filter(|(_, n)| **n > 1)
        .map(|(m, _)| dir.join(m))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;
    use crate::scene::{DepthCueCurve, Shape};

    fn parse(text: &str) -> Result<Scene, FileError> {
        parse_scene(text, Path::new("test.toml"), None)
    }

    #[test]
    fn a_mesh_named_twice_is_shared_and_both_objects_have_it() {
        let text = "[[objects]]\nmesh = \"models/cube.obj\"\n[[objects]]\nmesh = \"models/cube.obj\"\ntransform = { translate = [3.0, 0.0, 0.0] }\n[[objects]]\nmesh = \"models/quad.obj\"\n";
        let raw: RawScene = toml::from_str(text).unwrap();
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes");
        assert_eq!(shared_meshes(&raw, &dir), vec![dir.join("models/cube.obj")]);
        let s = parse_scene(text, Path::new("t.toml"), Some(&dir)).unwrap();
        let bounds: Vec<_> = s
            .objects
            .iter()
            .map(|o| match &o.shape {
                Shape::Mesh(m) => m.bounds(),
                _ => unreachable!(),
            })
            .collect();
        assert_eq!(
            bounds[1].min,
            bounds[0].min + glam::Vec3::new(3.0, 0.0, 0.0)
        );
        assert_eq!(bounds[0].extent(), bounds[1].extent());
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
    fn missing_and_contradictory_keys_have_their_kinds() {
        let e = parse("[[lights]]\nkind = \"point\"\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Missing, Some(1)));
        let e = parse("[ambient]\nintensity = 0.2\nfield = { r = [0, 0, 0, 0], g = [0, 0, 0, 0], b = [0, 0, 0, 0] }\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(3)));
        let e =
            parse("[depth_cue]\nfront = 1.0\nback = 2.0\ncurve = \"linear\"\nsteepness = 3.0\n")
                .unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(5)));
    }

    #[test]
    fn messages_point_at_the_right_line() {
        // A point light with a direction, a directional light with a position.
        let e = parse("[[lights]]\nposition = [0, 1, 0]\ndirection = [0, -1, 0]\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(3)), "{e}");
        assert!(e.message.contains("no `direction`"), "{e}");
        let e = parse(
            "[[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0]\nposition = [0, 1, 0]\n",
        )
        .unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(4)), "{e}");
        assert!(e.message.contains("no `position`"), "{e}");
        // An orthographic camera without view_height: the camera table's line.
        let e =
            parse("[image]\nwidth = 8\n\n[camera]\nprojection = \"orthographic\"\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Missing, Some(4)), "{e}");
    }

    #[test]
    fn a_mesh_path_that_is_a_folder_says_so() {
        let dir = std::env::temp_dir().join(format!("illume-folder-mesh-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("m.obj")).unwrap();
        std::fs::write(dir.join("s.toml"), "[[objects]]\nmesh = \"m.obj\"\n").unwrap();
        let e = load_scene(&dir.join("s.toml")).unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
        assert!(e.message.contains("is a folder"), "{e}");
        let e = super::super::load_mesh(&dir.join("m.obj"), 60.0, false, &crate::Warnings::new())
            .unwrap_err();
        assert!(e.message.contains("is a folder"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn sigmoid_steepness_defaults_to_ten() {
        let s = parse("[depth_cue]\nfront = 1.0\nback = 2.0\ncurve = \"sigmoid\"\n").unwrap();
        let curve = s.depth_cue.unwrap().curve;
        assert_eq!(curve, DepthCueCurve::Sigmoid { steepness: 10.0 });
        let s = parse("[depth_cue]\nfront = 1.0\nback = 2.0\ncurve = \"smoothstep\"\n").unwrap();
        assert_eq!(s.depth_cue.unwrap().curve, DepthCueCurve::Smoothstep);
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
            let expected_kind = match *needle {
                "unknown field" | "unknown variant" => ErrorKind::Malformed,
                "not defined" => ErrorKind::Undefined,
                _ => ErrorKind::OutOfRange,
            };
            assert_eq!(e.kind, expected_kind, "{text}: {e}");
            assert_eq!(e.line, Some(*line), "{text}: {e}");
            assert!(e.to_string().contains(needle), "{text}: {e}");
            assert!(!e.fix.is_empty());
        }
    }

    #[test]
    fn spot_lights_parse_in_both_forms() {
        use crate::scene::{Light, SpotCone};
        let s = parse(
            "[[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ndirection = [0, -2, 0]\nexponent = 8.0\ncutoff = 35.0\n\
             [[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ndirection = [0, -1, 0]\ninner_cone = 15.0\nouter_cone = 30.0\n\
             [[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ndirection = [1, 0, 0]\ncutoff = 90\n",
        )
        .unwrap();
        let Light::Spot {
            direction, cone, ..
        } = &s.lights[0]
        else {
            panic!("{:?}", s.lights[0])
        };
        assert_eq!(*direction, glam::Vec3::NEG_Y, "the axis is normalised");
        assert_eq!(
            *cone,
            SpotCone::Warn {
                exponent: 8.0,
                cutoff_degrees: 35.0
            }
        );
        let Light::Spot { cone, .. } = &s.lights[1] else {
            panic!()
        };
        assert_eq!(
            *cone,
            SpotCone::Smooth {
                inner_degrees: 15.0,
                outer_degrees: 30.0
            }
        );
        let Light::Spot { cone, .. } = &s.lights[2] else {
            panic!()
        };
        assert_eq!(
            *cone,
            SpotCone::Warn {
                exponent: 0.0,
                cutoff_degrees: 90.0
            }
        );
    }

    #[test]
    fn spot_light_errors_name_their_line() {
        let spot = "[[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ndirection = [0, -1, 0]\n";
        let cases: &[(&str, usize, ErrorKind, &str)] = &[
            (
                "cutoff = 0.0\n",
                5,
                ErrorKind::OutOfRange,
                "cutoff must lie in (0, 90]",
            ),
            ("cutoff = 91.0\n", 5, ErrorKind::OutOfRange, "cutoff"),
            (
                "cutoff = 30.0\nexponent = -1.0\n",
                6,
                ErrorKind::OutOfRange,
                "exponent",
            ),
            ("exponent = 2.0\n", 1, ErrorKind::Missing, "needs `cutoff`"),
            (
                "inner_cone = 20.0\nouter_cone = 20.0\n",
                5,
                ErrorKind::OutOfRange,
                "less than outer_cone",
            ),
            (
                "inner_cone = -1.0\nouter_cone = 20.0\n",
                5,
                ErrorKind::OutOfRange,
                "inner_cone",
            ),
            (
                "outer_cone = 95.0\n",
                5,
                ErrorKind::OutOfRange,
                "outer_cone",
            ),
            (
                "inner_cone = 10.0\n",
                1,
                ErrorKind::Missing,
                "needs `outer_cone`",
            ),
            (
                "cutoff = 30.0\nouter_cone = 20.0\n",
                6,
                ErrorKind::Conflict,
                "both",
            ),
            ("", 1, ErrorKind::Missing, "needs a cone"),
        ];
        for (extra, line, kind, needle) in cases {
            let text = format!("{spot}{extra}");
            let e = parse(&text).unwrap_err();
            assert_eq!((e.kind, e.line), (*kind, Some(*line)), "{text}: {e}");
            assert!(e.to_string().contains(needle), "{text}: {e}");
            assert!(!e.fix.is_empty());
        }
        let e = parse("[[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ncutoff = 30.0\n")
            .unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Missing, Some(1)), "{e}");
        let e = parse("[[lights]]\nkind = \"spot\"\nposition = [0, 4, 0]\ndirection = [0, 0, 0]\ncutoff = 30.0\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::OutOfRange, Some(4)), "{e}");
        // A cone on a point light is refused, not ignored.
        let e = parse("[[lights]]\nposition = [0, 4, 0]\ncutoff = 30.0\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(3)), "{e}");
    }

    #[test]
    fn a_range_gives_the_windowed_attenuation() {
        use crate::scene::{Attenuation, Light};
        let s =
            parse("[[lights]]\nposition = [0, 1, 0]\nattenuation = { range = 10.0 }\n").unwrap();
        assert_eq!(
            s.lights[0].attenuation(),
            Some(Attenuation::Windowed { range: 10.0 })
        );
        assert!(matches!(s.lights[0], Light::Point { .. }));
        let e =
            parse("[[lights]]\nposition = [0, 1, 0]\nattenuation = { range = 0.0 }\n").unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::OutOfRange, Some(3)), "{e}");
        let e =
            parse("[[lights]]\nposition = [0, 1, 0]\nattenuation = { range = 5.0, c1 = 1.0 }\n")
                .unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Conflict, Some(3)), "{e}");
    }
}
