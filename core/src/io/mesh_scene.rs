//! A mesh file rendered on its own: the scene around it.
//!
//! `illume render model.obj` and the mesh jobs of `illume batch` have no
//! scene file, so this module supplies what one would: the camera of
//! [`frame_bounds`](crate::scene::frame_bounds), a default pair of lights, and
//! the mesh file's own materials (or the default material). The lights are
//! fixed to the camera, so every view of a turntable is lit alike, as an
//! object turning on a stand under studio lights would be. A glTF file may
//! bring its own lights and camera; `illume render model.gltf` uses them
//! (see [`load_mesh_scene`]).

use super::{FileError, MeshPart, Warning, Warnings, load_gltf, load_mesh};
use crate::math::{Aabb, Frame, Rgb};
use crate::scene::{
    Ambient, Camera, ImageSettings, Light, Material, MaterialId, Object, Overrides, RenderSettings,
    Scene, Shape, Turntable, frame_bounds,
};
use glam::Vec3;
use std::path::Path;

/// The crease angle for normals a mesh file lacks, in degrees (as in a scene file).
pub const MESH_CREASE_ANGLE_DEGREES: f32 = 60.0;

/// The key light's intensity: warm white.
pub const KEY_LIGHT_INTENSITY: Rgb = Vec3::new(0.95, 0.88, 0.78);
/// The fill light's intensity: a dimmer cool blue.
pub const FILL_LIGHT_INTENSITY: Rgb = Vec3::new(0.28, 0.34, 0.45);
/// The constant ambient light.
pub const MESH_SCENE_AMBIENT: Rgb = Vec3::new(0.18, 0.18, 0.2);
/// The background colour.
pub const MESH_SCENE_BACKGROUND: Rgb = Vec3::new(0.1, 0.1, 0.12);

/// Whether `path` names a mesh file rather than a scene, by its extension
/// (`.obj`, `.ply`, `.gltf`, `.glb`, any case). Everything else is a scene file.
pub fn is_mesh_path(path: &Path) -> bool {
    matches!(extension(path).as_str(), "obj" | "ply" | "gltf" | "glb")
}

/// A file name's extension in lower case (`""` without one): how the mesh
/// loaders tell the formats apart.
pub fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default()
}

/// A mesh file's contents: its parts, and the lights and camera a glTF file
/// may hold (an OBJ or PLY file has neither).
#[derive(Clone, Debug)]
pub struct MeshFile {
    /// The mesh parts with their materials.
    pub parts: Vec<MeshPart>,
    /// The file's own lights (glTF KHR_lights_punctual), world space.
    pub lights: Vec<Light>,
    /// The file's own camera (glTF), if it has one.
    pub camera: Option<Camera>,
    /// What was wrong with the file and repaired (SPEC §6).
    pub warnings: Vec<Warning>,
}

/// Loads a mesh file with its materials, and for glTF its lights and camera.
pub fn load_mesh_file(path: &Path) -> Result<MeshFile, FileError> {
    let warnings = &Warnings::new();
    let gltf = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"));
    if gltf {
        let g = load_gltf(path, MESH_CREASE_ANGLE_DEGREES, warnings)?;
        return Ok(MeshFile {
            parts: g.parts,
            lights: g.lights,
            camera: g.camera,
            warnings: warnings.take(),
        });
    }
    Ok(MeshFile {
        parts: load_mesh(path, MESH_CREASE_ANGLE_DEGREES, true, warnings)?,
        lights: Vec::new(),
        camera: None,
        warnings: warnings.take(),
    })
}

/// Loads a mesh file and builds the scene that shows it on its own, with the
/// `overrides` (image size, backend, …) applied: the file's own camera if it
/// has one (a glTF camera), else the automatic framing from the turntable's
/// view for the final image size; the file's own lights if it has some (glTF
/// KHR_lights_punctual), else the default pair of [`default_lights`] for that
/// camera.
pub fn load_mesh_scene(
    path: &Path,
    turntable: Turntable,
    overrides: &Overrides,
) -> Result<Scene, FileError> {
    Ok(mesh_file_scene(
        load_mesh_file(path)?,
        path,
        turntable,
        overrides,
    ))
}

/// [`load_mesh_scene`] of a mesh file already read (a program that renders
/// one file many times reads it once): framed for the final image size.
pub fn mesh_file_scene(
    file: MeshFile,
    path: &Path,
    turntable: Turntable,
    overrides: &Overrides,
) -> Scene {
    let (lights, camera) = (file.lights, file.camera);
    let far: Vec<Warning> = file
        .parts
        .iter()
        .filter_map(|p| {
            super::precision_warning(&p.mesh, &format!("part '{}'", p.name), path, None)
        })
        .collect();
    let mut scene = mesh_scene(file.parts, turntable);
    scene.warnings = file.warnings;
    scene.warnings.extend(far);
    overrides.apply(&mut scene);
    // Frame for the final image size.
    reframe(&mut scene, turntable);
    if let Some(camera) = camera {
        scene.lights = default_lights(&camera.eye, &camera.target);
        scene.camera = camera;
    }
    if !lights.is_empty() {
        scene.lights = lights;
    }
    scene
}

/// The scene showing a loaded mesh on its own: 640 × 480, one sample per
/// pixel, the raster backend with Phong shading and no back-face culling (a
/// mesh file need not be closed, and its back faces are then lit from their
/// own side), the file's materials or the default one, framed and lit by
/// [`reframe`].
pub fn mesh_scene(parts: Vec<MeshPart>, turntable: Turntable) -> Scene {
    let mut materials = vec![Material::default()];
    let mut objects = Vec::with_capacity(parts.len());
    // The parts of one file share its origin (far from the file's (0, 0, 0),
    // its first vertex): the scene is stored relative to it.
    let origin = parts.first().map_or(glam::DVec3::ZERO, |p| p.origin);
    for part in parts {
        let material = match part.material {
            Some(m) => {
                materials.push(m);
                (materials.len() - 1) as MaterialId
            }
            None => 0,
        };
        objects.push(Object {
            name: part.name,
            shape: Shape::Mesh(part.mesh.into()),
            material,
        });
    }
    let mut scene = Scene {
        image: ImageSettings {
            background: MESH_SCENE_BACKGROUND,
            ..ImageSettings::default()
        },
        camera: Default::default(),
        render: RenderSettings {
            cull_backfaces: false,
            ..RenderSettings::default()
        },
        ambient: Ambient::Constant(MESH_SCENE_AMBIENT),
        depth_cue: None,
        lights: Vec::new(),
        materials,
        objects,
        warnings: Vec::new(),
        origin,
    };
    reframe(&mut scene, turntable);
    scene
}

/// Points the camera at everything in the scene for its current image size
/// (call it again after changing the width or height) and sets the default
/// lights for that camera.
pub fn reframe(scene: &mut Scene, turntable: Turntable) {
    let bounds = scene
        .objects
        .iter()
        .fold(Aabb::EMPTY, |b, o| match &o.shape {
            Shape::Mesh(m) => b.union(m.bounds()),
            Shape::Sphere { center, radius } => b
                .grow(*center - Vec3::splat(*radius))
                .grow(*center + Vec3::splat(*radius)),
            // An infinite plane has no bounds to frame.
            Shape::Plane { .. } => b,
        });
    let aspect = scene.image.width as f32 / scene.image.height.max(1) as f32;
    scene.camera = frame_bounds(bounds, aspect, turntable);
    scene.lights = default_lights(&scene.camera.eye, &scene.camera.target);
}

/// The default pair of directional lights for a camera at `eye` looking at
/// `target`: a warm key light from the upper left, behind the camera, and a
/// cool fill light from the right, a little below.
///
/// # Formula
///
/// ```text
/// (r, u, f) = the camera's right, up and forward vectors
/// key  travels along normalize( 0.55·r − 0.65·u + 0.5·f), intensity (0.95, 0.88, 0.78)
/// fill travels along normalize(−0.8·r + 0.15·u + 0.6·f),  intensity (0.28, 0.34, 0.45)
/// ```
pub fn default_lights(eye: &Vec3, target: &Vec3) -> Vec<Light> {
    let frame = Frame::from_look_at(*eye, *target, Vec3::Y).unwrap_or(Frame {
        right: Vec3::X,
        up: Vec3::Y,
        forward: Vec3::NEG_Z,
    });
    let along = |r: f32, u: f32, f: f32| {
        (frame.right * r + frame.up * u + frame.forward * f)
            .try_normalize()
            .unwrap_or(frame.forward)
    };
    vec![
        Light::Directional {
            direction: along(0.55, -0.65, 0.5),
            intensity: KEY_LIGHT_INTENSITY,
        },
        Light::Directional {
            direction: along(-0.8, 0.15, 0.6),
            intensity: FILL_LIGHT_INTENSITY,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mesh_paths_are_told_by_extension() {
        for p in ["a.obj", "b.PLY", "dir/c.gltf", "d.glb"] {
            assert!(is_mesh_path(Path::new(p)), "{p}");
        }
        for p in ["a.toml", "b", "c.obj.toml", "d.txt"] {
            assert!(!is_mesh_path(Path::new(p)), "{p}");
        }
    }

    #[test]
    fn a_mesh_scene_shows_the_mesh_lit_by_two_lights() {
        let parts = super::super::load_obj(
            "v 0 0 0\nv 2 0 0\nv 2 2 0\nv 0 2 0\nf 1 2 3 4\n",
            Path::new("square.obj"),
            60.0,
            None,
            &Warnings::new(),
        )
        .unwrap();
        let mut scene = mesh_scene(parts, Turntable::STILL);
        assert_eq!(scene.lights.len(), 2);
        assert_eq!(scene.objects.len(), 1);
        assert_eq!(scene.objects[0].material, 0);
        let c = scene.camera.target;
        assert!((c - Vec3::new(1.0, 1.0, 0.0)).length() < 1e-6);
        scene.image.width = 64;
        scene.image.height = 64;
        reframe(&mut scene, Turntable::STILL);
        let film = crate::render(&scene, &crate::NoProgress).film;
        let centre = film.get(32, 32);
        assert!(
            centre.max_element() > MESH_SCENE_BACKGROUND.max_element() + 0.1,
            "the triangle is in view and lit: {centre}"
        );
    }
}
