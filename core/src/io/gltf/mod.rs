//! glTF 2.0 in (`.gltf` with external or embedded buffers, and `.glb`): the
//! default scene's node hierarchy with its transforms, every triangle
//! primitive as a [`MeshPart`] with its material, the KHR_lights_punctual
//! lights and the cameras.
//!
//! What the glTF 2.0 specification allows is read, whatever a library
//! would rather refuse; what a peer loader repairs is repaired with a
//! warning; what cannot be drawn is refused by name (SPEC §6;
//! docs/scene-format.md lists each case). The reading is split by what each
//! part owns:
//!
//! - [`json`]: the pre-pass — the GLB container, the JSON normalized
//!   (integers written `3.0`, `extras` of any type), the extension rules,
//!   and the lenient types of what illume reads itself;
//! - [`buffer`]: buffers and views, EXT_meshopt_compression decoded;
//! - [`accessor`]: accessors — zeros without a view, sparse substitution,
//!   normalized and quantized integers (KHR_mesh_quantization), bounds;
//! - `primitive`: a primitive's triangles in world space — morph targets at
//!   their default weights, skins in the pose their joint nodes hold;
//! - [`material`]: materials, the base-colour texture, KHR_texture_transform.
//!
//! The `gltf` crate reads the rest (nodes, scenes, materials, samplers,
//! cameras, lights) from a copy of the JSON stripped of what illume reads
//! itself, after its own validation. It could panic on files that it had
//! not validated (fuzzing found an index out of bounds in gltf-json 1.4.1):
//! such a panic is still caught, as a last resort.

mod accessor;
mod buffer;
mod json;
mod material;
mod primitive;

pub use material::{GLTF_SHININESS_RANGE, material_from_metallic_roughness, specular_extension};

use super::{ErrorKind, FileError, MeshPart, Warnings};
use crate::math::{Aabb, Rgb};
use crate::scene::{Attenuation, Camera, Light, Projection, SpotCone, Texture};
use buffer::Buffers;
use glam::{Mat4, Vec3};
use gltf::khr_lights_punctual::Kind;
use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

/// What a glTF file holds that illume can show.
#[derive(Clone, Debug)]
pub struct GltfScene {
    /// One part per triangle primitive, in world space, with its material
    /// (`None` where the primitive names none: illume's default material,
    /// rather than glTF's black, fully metallic default).
    pub parts: Vec<MeshPart>,
    /// The KHR_lights_punctual lights, in world space. I_p = colour ×
    /// intensity, as the file gives it: glTF's photometric units (candela for
    /// point and spot lights, lux for directional ones) are not converted, so
    /// an exporter's physically scaled lights (Blender writes hundreds or
    /// thousands) light their surroundings brighter than 1. Point and spot
    /// lights fall off as glTF's do: 1/d² without `range`, and
    /// [`Attenuation::Windowed`] with it.
    pub lights: Vec<Light>,
    /// The first camera met in the node hierarchy, if any.
    pub camera: Option<Camera>,
    /// Every camera placed in the node hierarchy, in the order met, with its
    /// name (the camera's, else its node's) and its index in the file's
    /// `cameras` array: a scene file picks one by either.
    pub cameras: Vec<(Option<String>, usize, Camera)>,
}

fn error(path: &Path, message: impl Into<String>, fix: impl Into<String>) -> FileError {
    FileError::new(path, None, message, fix)
}

/// Loads a `.gltf` or `.glb` file. Normals the file lacks are computed with
/// the crease angle (degrees), as for OBJ and PLY; what the file gets wrong
/// and illume repairs goes to `warnings`.
///
/// # Guarantees
/// No panic on any input: every index, offset and count is checked, and the
/// `gltf` crate, which reads the scene graph, runs under `catch_unwind`.
pub fn load_gltf(
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<GltfScene, FileError> {
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let result =
        std::panic::catch_unwind(|| load_gltf_unguarded(path, crease_angle_degrees, warnings));
    std::panic::set_hook(hook);
    result.unwrap_or_else(|_| {
        Err(FileError::new(
            path,
            None,
            "the glTF file could not be read (the gltf reader failed on it)",
            "check the file with the Khronos glTF validator; if it finds no error, please report \
             this to illume",
        ))
    })
}

fn load_gltf_unguarded(
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<GltfScene, FileError> {
    let bytes = std::fs::read(path).map_err(|e| super::read_error(path, &e))?;
    let json::Prepared {
        json,
        blob,
        model,
        document,
    } = json::prepare(path, &bytes, warnings)?;
    drop(bytes);
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let buffers = Buffers::load(path, base, &model, blob)?;
    let mut loader = Loader {
        path,
        base: base.to_path_buf(),
        json: &json,
        model: &model,
        document: &document,
        buffers: &buffers,
        warnings,
        textures: HashMap::new(),
        crease: crease_angle_degrees,
        out: GltfScene {
            parts: Vec::new(),
            lights: Vec::new(),
            camera: None,
            cameras: Vec::new(),
        },
        cameras: Vec::new(),
        worlds: None,
        bounds: Aabb::EMPTY,
        depth: 0,
    };
    let roots: Vec<gltf::Node> = match document.default_scene().or(document.scenes().next()) {
        Some(scene) => scene.nodes().collect(),
        // No scene: every node that is no other node's child is a root.
        None => {
            let mut child = vec![false; document.nodes().len()];
            for n in document.nodes() {
                for c in n.children() {
                    child[c.index()] = true;
                }
            }
            document.nodes().filter(|n| !child[n.index()]).collect()
        }
    };
    for node in roots {
        loader.node(&node, Mat4::IDENTITY)?;
    }
    if loader.out.parts.is_empty() {
        return Err(error(
            path,
            "the glTF file has no triangles in its scene",
            "export the meshes as triangles (points and lines are not drawn)",
        )
        .kind(ErrorKind::Missing));
    }
    let bounds = loader.bounds;
    let cameras = std::mem::take(&mut loader.cameras);
    let mut out = loader.out;
    for (camera, world, node_name) in cameras {
        let name = camera.name().map(str::to_string).or(node_name);
        let index = camera.index();
        out.cameras
            .push((name, index, camera_from(path, &camera, world, bounds)?));
    }
    out.camera = out.cameras.first().map(|c| c.2.clone());
    Ok(out)
}

/// glTF nodes may nest deeper only by mistake (the specification forbids cycles).
const MAX_NODE_DEPTH: usize = 256;

/// One file being read.
struct Loader<'a> {
    path: &'a Path,
    /// The folder that relative URIs start from.
    base: std::path::PathBuf,
    /// The normalized JSON (for what neither the crate nor [`json::Model`] types).
    json: &'a serde_json::Value,
    /// What illume reads itself.
    model: &'a json::Model,
    /// What the crate reads.
    document: &'a gltf::Document,
    buffers: &'a Buffers,
    warnings: &'a Warnings,
    /// Images decoded so far, by index (`None`: it could not be, and was reported).
    textures: HashMap<usize, Option<Arc<Texture>>>,
    crease: f32,
    out: GltfScene,
    cameras: Vec<(gltf::Camera<'a>, Mat4, Option<String>)>,
    /// Every node's world transform, computed when a skin first needs its joints'.
    worlds: Option<Vec<Mat4>>,
    bounds: Aabb,
    depth: usize,
}

impl<'a> Loader<'a> {
    fn node(&mut self, node: &gltf::Node<'a>, parent: Mat4) -> Result<(), FileError> {
        if self.depth > MAX_NODE_DEPTH {
            return Err(error(
                self.path,
                format!("the node hierarchy is deeper than {MAX_NODE_DEPTH} (a cycle?)"),
                "a node must not be its own ancestor",
            ));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(error(
                self.path,
                format!("nodes[{}] has a NaN or infinite transform", node.index()),
                "give the node a finite matrix, or translation, rotation and scale",
            )
            .kind(ErrorKind::OutOfRange));
        }
        if let Some(mesh) = self.model.nodes.get(node.index()).and_then(|n| n.mesh) {
            match self.instances(node.index())? {
                None => self.mesh(node.index(), mesh, world)?,
                Some(instances) => {
                    for local in instances {
                        self.mesh(node.index(), mesh, world * local)?;
                    }
                }
            }
        }
        if let Some(light) = node.light() {
            self.out.lights.push(light_from(&light, world));
        }
        if let Some(camera) = node.camera() {
            self.cameras
                .push((camera, world, node.name().map(str::to_string)));
        }
        self.depth += 1;
        for child in node.children() {
            self.node(&child, world)?;
        }
        self.depth -= 1;
        Ok(())
    }

    /// EXT_mesh_gpu_instancing: each instance's transform T·R·S, which the
    /// node's world transform then places (the extension's order); `None`
    /// for a node without it.
    fn instances(&self, node: usize) -> Result<Option<Vec<Mat4>>, FileError> {
        let Some(attributes) = self
            .json
            .get("nodes")
            .and_then(|n| n.get(node))
            .and_then(|n| n.get("extensions"))
            .and_then(|e| e.get("EXT_mesh_gpu_instancing"))
            .and_then(|e| e.get("attributes"))
        else {
            return Ok(None);
        };
        let reader = accessor::Reader {
            path: self.path,
            model: self.model,
            buffers: self.buffers,
        };
        let read = |name: &str, shape: &str| -> Result<Option<Vec<f32>>, FileError> {
            let Some(index) = attributes.get(name).and_then(serde_json::Value::as_u64) else {
                return Ok(None);
            };
            let place = format!("nodes[{node}].extensions.EXT_mesh_gpu_instancing.{name}");
            let f = reader.floats(index as usize, &place)?;
            if f.shape.name != shape {
                return Err(json::invalid(
                    self.path,
                    format!("{place} is {}, not {shape}", f.shape.name),
                ));
            }
            Ok(Some(f.values))
        };
        let t = read("TRANSLATION", "VEC3")?;
        let r = read("ROTATION", "VEC4")?;
        let s = read("SCALE", "VEC3")?;
        let counts = [(&t, 3), (&r, 4), (&s, 3)].map(|(v, n)| v.as_ref().map(|v| v.len() / n));
        let Some(count) = counts.iter().flatten().copied().next() else {
            return Ok(None);
        };
        if counts.iter().flatten().any(|&c| c != count) {
            return Err(json::invalid(
                self.path,
                format!("nodes[{node}]: the EXT_mesh_gpu_instancing attributes differ in count"),
            ));
        }
        fn at(v: &Option<Vec<f32>>, k: usize, n: usize) -> Option<&[f32]> {
            v.as_ref().map(|v| &v[k * n..k * n + n])
        }
        Ok(Some(
            (0..count)
                .map(|k| {
                    let t = at(&t, k, 3).map_or(Vec3::ZERO, Vec3::from_slice);
                    let s = at(&s, k, 3).map_or(Vec3::ONE, Vec3::from_slice);
                    // Quantized rotations are only nearly unit length.
                    let r = at(&r, k, 4)
                        .and_then(|q| glam::Vec4::from_slice(q).try_normalize())
                        .map_or(glam::Quat::IDENTITY, glam::Quat::from_vec4);
                    Mat4::from_scale_rotation_translation(s, r, t)
                })
                .collect(),
        ))
    }

    /// Every node's world transform: its parents' transforms times its own,
    /// for nodes in any scene or none.
    fn worlds(&mut self) -> Result<&[Mat4], FileError> {
        if self.worlds.is_none() {
            let n = self.document.nodes().len();
            let mut parent = vec![None; n];
            for node in self.document.nodes() {
                for c in node.children() {
                    parent[c.index()] = Some(node.index());
                }
            }
            let locals: Vec<Mat4> = self
                .document
                .nodes()
                .map(|node| Mat4::from_cols_array_2d(&node.transform().matrix()))
                .collect();
            let mut worlds = Vec::with_capacity(n);
            for (i, &local) in locals.iter().enumerate() {
                let mut m = local;
                let mut at = i;
                let mut steps = 0;
                while let Some(p) = parent[at] {
                    m = locals[p] * m;
                    at = p;
                    steps += 1;
                    if steps > MAX_NODE_DEPTH {
                        return Err(error(
                            self.path,
                            format!(
                                "the node hierarchy is deeper than {MAX_NODE_DEPTH} (a cycle?)"
                            ),
                            "a node must not be its own ancestor",
                        ));
                    }
                }
                worlds.push(m);
            }
            self.worlds = Some(worlds);
        }
        Ok(self.worlds.as_deref().unwrap_or_default())
    }
}

/// A KHR_lights_punctual light at its node: at the node's origin, shining
/// along the node's −z.
fn light_from(light: &gltf::khr_lights_punctual::Light, world: Mat4) -> Light {
    let intensity = (Rgb::from(light.color()) * light.intensity()).max(Rgb::ZERO);
    let intensity = if intensity.is_finite() {
        intensity
    } else {
        Rgb::ZERO
    };
    let position = world.transform_point3(Vec3::ZERO);
    let direction = world
        .transform_vector3(Vec3::NEG_Z)
        .try_normalize()
        .unwrap_or(Vec3::NEG_Y);
    let attenuation = match light.range() {
        Some(range) if range > 0.0 && range.is_finite() => Attenuation::Windowed { range },
        _ => Attenuation::InverseSquare,
    };
    match light.kind() {
        Kind::Directional => Light::Directional {
            direction,
            intensity,
        },
        Kind::Point => Light::Point {
            position,
            intensity,
            attenuation,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            let outer = outer_cone_angle.to_degrees().clamp(0.0, 90.0);
            Light::Spot {
                position,
                direction,
                intensity,
                attenuation,
                cone: SpotCone::Smooth {
                    inner_degrees: inner_cone_angle.to_degrees().clamp(0.0, outer),
                    outer_degrees: outer,
                },
            }
        }
    }
}

/// A glTF camera at its node (looking along the node's −z, up its +y). A
/// perspective camera keeps its vertical field of view (the image's own
/// aspect ratio is used, not the file's `aspectRatio`); an orthographic one
/// shows 2·ymag vertically. Without `zfar`, the far plane lies beyond all the
/// geometry.
fn camera_from(
    path: &Path,
    camera: &gltf::Camera,
    world: Mat4,
    bounds: Aabb,
) -> Result<Camera, FileError> {
    let bad = |message: String| {
        error(
            path,
            format!("camera {}: {message}", camera.index()),
            "fix the camera or its node, or delete it to use the automatic framing",
        )
        .kind(ErrorKind::OutOfRange)
    };
    let eye = world.transform_point3(Vec3::ZERO);
    let forward = world.transform_vector3(Vec3::NEG_Z).try_normalize();
    let up = world.transform_vector3(Vec3::Y).try_normalize();
    let (Some(forward), Some(up)) = (forward, up) else {
        return Err(bad(
            "its node's transform collapses the view direction".into()
        ));
    };
    if forward.cross(up).length_squared() < 1e-8 {
        return Err(bad(
            "its node's transform makes up parallel to the view".into()
        ));
    }
    // Beyond the farthest corner of the geometry, with room to spare.
    let reach = if bounds.is_empty() {
        100.0
    } else {
        2.0 * (eye.distance(bounds.center()) + 0.5 * bounds.extent().length())
    };
    let (near, far, fov_y_degrees, projection) = match camera.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let fov = p.yfov().to_degrees();
            if !(fov > 0.0 && fov < 180.0) {
                return Err(bad(format!("yfov {} is not between 0 and π", p.yfov())));
            }
            let near = p.znear();
            let far = p.zfar().unwrap_or(reach.max(1000.0 * near));
            (near, far, fov, Projection::Perspective)
        }
        gltf::camera::Projection::Orthographic(o) => {
            let view_height = 2.0 * o.ymag().abs();
            if !(view_height > 0.0 && view_height.is_finite()) {
                return Err(bad(format!("ymag {} gives no view", o.ymag())));
            }
            let far = o.zfar();
            // glTF allows znear = 0 for a parallel view; illume needs it > 0.
            let near = if o.znear() > 0.0 {
                o.znear()
            } else {
                1e-4 * far
            };
            (near, far, 45.0, Projection::Orthographic { view_height })
        }
    };
    if !(near > 0.0 && near < far && far.is_finite()) {
        return Err(bad(format!(
            "znear {near} and zfar {far} must satisfy 0 < znear < zfar"
        )));
    }
    Ok(Camera {
        eye,
        target: eye + forward,
        up,
        fov_y_degrees,
        near,
        far,
        projection,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangle under a translated parent and a scaled child, a camera and
    /// a point light, in a `.gltf` with an external buffer in a temporary folder.
    fn write_sample(name: &str, mode: u32, index: u16) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("illume-gltf-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut bin = Vec::new();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        for i in [0u16, 1, index, 0] {
            bin.extend_from_slice(&i.to_le_bytes());
        }
        std::fs::write(dir.join("t.bin"), &bin).unwrap();
        let json = format!(
            r#"{{
  "asset": {{ "version": "2.0" }},
  "scene": 0,
  "scenes": [{{ "nodes": [0] }}],
  "nodes": [
    {{ "translation": [0, 0, -5], "children": [1, 2, 3] }},
    {{ "mesh": 0, "scale": [2, 2, 2] }},
    {{ "camera": 0, "translation": [0, 0, 10] }},
    {{ "extensions": {{ "KHR_lights_punctual": {{ "light": 0 }} }}, "translation": [0, 3, 0] }}
  ],
  "extensionsUsed": ["KHR_lights_punctual"],
  "extensions": {{ "KHR_lights_punctual": {{ "lights": [
    {{ "type": "point", "color": [1, 0.5, 0.25], "intensity": 2 }}
  ] }} }},
  "cameras": [{{ "type": "perspective", "perspective": {{ "yfov": 0.7, "znear": 0.1 }} }}],
  "meshes": [{{ "primitives": [{{ "attributes": {{ "POSITION": 0 }}, "indices": 1, "mode": {mode} }}] }}],
  "buffers": [{{ "uri": "t.bin", "byteLength": {len} }}],
  "bufferViews": [
    {{ "buffer": 0, "byteOffset": 0, "byteLength": 36 }},
    {{ "buffer": 0, "byteOffset": 36, "byteLength": 6 }}
  ],
  "accessors": [
    {{ "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0] }},
    {{ "bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR" }}
  ]
}}"#,
            len = bin.len()
        );
        let path = dir.join("t.gltf");
        std::fs::write(&path, json).unwrap();
        path
    }

    #[test]
    fn hierarchy_camera_and_light_are_in_world_space() {
        let path = write_sample("ok", 4, 2);
        let g = load_gltf(&path, 60.0, &Warnings::new()).unwrap();
        assert_eq!(g.parts.len(), 1);
        let m = &g.parts[0].mesh;
        let mut p = m.positions.clone();
        p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        assert_eq!(
            p,
            [
                Vec3::new(0.0, 0.0, -5.0),
                Vec3::new(0.0, 2.0, -5.0),
                Vec3::new(2.0, 0.0, -5.0)
            ]
        );
        // No NORMAL: computed, facing +z (counter-clockwise seen from +z).
        assert!(m.normals.iter().all(|n| (*n - Vec3::Z).length() < 1e-6));
        assert!(g.parts[0].material.is_none());
        let c = g.camera.as_ref().unwrap();
        assert!((c.eye - Vec3::new(0.0, 0.0, 5.0)).length() < 1e-6);
        assert!((c.target - Vec3::new(0.0, 0.0, 4.0)).length() < 1e-6);
        assert!((c.fov_y_degrees - 0.7f32.to_degrees()).abs() < 1e-4);
        assert!(c.near == 0.1 && c.far > 10.0, "{c:?}");
        assert_eq!(
            g.lights,
            [Light::Point {
                position: Vec3::new(0.0, 3.0, -5.0),
                intensity: Rgb::new(2.0, 1.0, 0.5),
                attenuation: Attenuation::InverseSquare,
            }]
        );
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }

    #[test]
    fn lines_are_left_out_and_bad_indices_refused_clearly() {
        // A file of lines only: a warning for the primitive, then no faces.
        let lines = write_sample("lines", 1, 2);
        let w = Warnings::new();
        let e = load_gltf(&lines, 60.0, &w).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Missing, "{e}");
        assert!(e.message.contains("no triangles"), "{e}");
        let w = w.take();
        assert_eq!(w[0].kind, "gltf-primitive-not-triangles");
        assert!(
            w[0].message
                .contains("meshes[0].primitives[0] is drawn as LINES"),
            "{}",
            w[0].message
        );
        let bad = write_sample("index", 4, 7);
        let e = load_gltf(&bad, 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::OutOfRange, "{e}");
        assert!(e.message.contains("index 7"), "{e}");
        // A missing buffer and malformed JSON name the problem.
        std::fs::remove_file(bad.with_file_name("t.bin")).unwrap();
        let e = load_gltf(&bad, 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unreadable, "{e}");
        std::fs::write(&bad, "{ \"asset\": \n [").unwrap();
        let e = load_gltf(&bad, 60.0, &Warnings::new()).unwrap_err();
        assert!(e.line == Some(2) && e.message.contains("malformed"), "{e}");
        for p in [lines, bad] {
            let _ = std::fs::remove_dir_all(p.parent().unwrap());
        }
    }

    #[test]
    fn on_its_own_a_gltf_file_is_seen_by_its_camera_and_lit_by_its_lights() {
        use crate::scene::{Overrides, Turntable};
        let path = write_sample("alone", 4, 2);
        let small = Overrides {
            width: Some(32),
            height: Some(24),
            ..Overrides::default()
        };
        let s = super::super::load_mesh_scene(&path, Turntable::STILL, &small).unwrap();
        assert_eq!((s.image.width, s.image.height), (32, 24));
        assert!((s.camera.eye - Vec3::new(0.0, 0.0, 5.0)).length() < 1e-6);
        assert!(matches!(s.lights.as_slice(), [Light::Point { .. }]));
        // The triangle (x, y in [0, 2] at z = −5, seen from z = 5) covers the
        // pixels just up and right of the centre.
        let film = crate::render(&s, &crate::NoProgress).film;
        assert_ne!(film.get(18, 10), super::super::MESH_SCENE_BACKGROUND);
        let _ = std::fs::remove_dir_all(path.parent().unwrap());
    }
}
