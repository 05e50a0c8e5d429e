//! glTF 2.0 in (`.gltf` with external or embedded buffers, and `.glb`),
//! through the `gltf` crate: the default scene's node hierarchy with its
//! transforms, every triangle primitive as a [`MeshPart`] with its material,
//! the KHR_lights_punctual lights and the first camera.
//!
//! The file's metallic–roughness materials are mapped to the classic model by
//! one rule, [`material_from_metallic_roughness`]; its physically based light
//! units are taken as they are (see [`GltfScene::lights`]). Everything the
//! crate does not check (accessor types and bounds, index ranges, NaN) is
//! checked here, so a malformed file is an error, never a panic.

use super::{ErrorKind, FileError, MeshPart, Warnings};
use crate::math::{Aabb, Rgb};
use crate::scene::{
    Attenuation, Camera, Light, Material, MeshBuilder, Projection, SpotCone, Texture, TextureMap,
    Wrap,
};
use glam::{Mat3, Mat4, Vec2, Vec3};
use gltf::accessor::{DataType, Dimensions};
use gltf::khr_lights_punctual::Kind;
use gltf::mesh::Mode;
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

/// The shininess range of [`material_from_metallic_roughness`]: n = 2/α² − 2
/// is 0 at roughness 1 (a highlight over the whole lit side) and unbounded as
/// roughness → 0, so it is kept within [1, 10⁴].
pub const GLTF_SHININESS_RANGE: (f32, f32) = (1.0, 1.0e4);

/// The classic model's coefficients for a glTF metallic–roughness material.
///
/// # Formula
/// ```text
/// k_d = base·(1 − metallic)
/// k_s = 0.04·(1 − metallic) + base·metallic     (mix(0.04, base, metallic))
/// n   = clamp(2/α² − 2, 1, 10⁴),  α = roughness²
/// k_a = k_d
/// k_e = emissive·strength
/// ```
/// The diffuse colour of a metal is black and its specular colour is its
/// base colour; a dielectric reflects 4 % specularly (glTF's F0 for an index of
/// refraction of 1.5). The exponent is the Phong lobe that matches a Beckmann
/// (and, closely, GGX) distribution of width α (Walter et al., "Microfacet
/// models for refraction", EGSR 2007, §5.2), with glTF's α = roughness².
/// k_a = k_d because glTF has no ambient colour: the ambient light then shows
/// the surface's own colour, as ambient occlusion–free PBR viewers do.
/// `base`, `metallic` and `roughness` are clamped to [0, 1].
pub fn material_from_metallic_roughness(
    name: &str,
    base: Rgb,
    metallic: f32,
    roughness: f32,
    emission: Rgb,
) -> Material {
    let base = base.clamp(Rgb::ZERO, Rgb::ONE);
    let metallic = if metallic.is_finite() {
        metallic.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let roughness = if roughness.is_finite() {
        roughness.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let kd = base * (1.0 - metallic);
    let ks = Rgb::splat(0.04) * (1.0 - metallic) + base * metallic;
    let alpha = roughness * roughness;
    let (lo, hi) = GLTF_SHININESS_RANGE;
    let shininess = if alpha > 0.0 {
        (2.0 / (alpha * alpha) - 2.0).clamp(lo, hi)
    } else {
        hi
    };
    Material {
        name: name.to_string(),
        ka: kd,
        kd,
        ks,
        shininess,
        emission: emission.max(Rgb::ZERO),
        ..Material::default()
    }
}

fn error(path: &Path, message: impl Into<String>, fix: impl Into<String>) -> FileError {
    FileError::new(path, None, message, fix)
}

fn gltf_error(path: &Path, e: gltf::Error) -> FileError {
    use gltf::Error as E;
    match e {
        E::Deserialize(j) => FileError::new(
            path,
            Some(j.line()).filter(|&l| l > 0),
            format!("the glTF JSON is malformed: {j}"),
            "check the file against the glTF 2.0 schema (for example with the Khronos glTF validator)",
        ),
        E::Io(io) => error(
            path,
            format!("a buffer of the glTF file cannot be read: {io}"),
            "keep the .bin files beside the .gltf, under the names its `uri`s give",
        )
        .kind(ErrorKind::Unreadable),
        E::Validation(list) => {
            let shown: Vec<String> = list
                .iter()
                .take(3)
                .map(|(p, e)| format!("{p}: {e}"))
                .collect();
            error(
                path,
                format!("the glTF file is invalid: {}", shown.join("; ")),
                "fix or re-export the file (the Khronos glTF validator names each problem)",
            )
            .kind(ErrorKind::OutOfRange)
        }
        E::UnsupportedScheme => error(
            path,
            "a buffer `uri` uses a scheme other than a relative path or a data: URI",
            "make the buffers files beside the .gltf, or embed them",
        )
        .kind(ErrorKind::Unsupported),
        other => error(
            path,
            format!("the glTF file cannot be read: {other}"),
            "check that the file is glTF 2.0 (.gltf JSON or .glb binary) and complete",
        ),
    }
}

/// Loads a `.gltf` or `.glb` file. Normals the file lacks are computed with
/// the crease angle (degrees), as for OBJ and PLY.
///
/// The `gltf` crate can panic on some malformed files (fuzzing found an index
/// out of bounds in its mesh validation, gltf-json 1.4.1): such a panic is
/// caught, silently, and reported as a malformed file.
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
            "the glTF file is malformed (its validation failed inside the gltf reader)",
            "check the file with the Khronos glTF validator, or export it again",
        ))
    })
}

fn load_gltf_unguarded(
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<GltfScene, FileError> {
    let _ = warnings;
    let bytes = std::fs::read(path).map_err(|e| super::read_error(path, &e))?;
    let text_start = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice(text_start).map_err(|e| gltf_error(path, e))?;
    let base = path.parent().filter(|p| !p.as_os_str().is_empty());
    let buffers = gltf::import_buffers(&document, Some(base.unwrap_or(Path::new("."))), blob)
        .map_err(|e| gltf_error(path, e))?;

    let mut loader = Loader {
        path,
        base: base.unwrap_or(Path::new(".")).to_path_buf(),
        textures: HashMap::new(),
        buffers: &buffers,
        crease: crease_angle_degrees,
        out: GltfScene {
            parts: Vec::new(),
            lights: Vec::new(),
            camera: None,
            cameras: Vec::new(),
        },
        cameras: Vec::new(),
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

/// glTF nodes may nest deeper only by mistake (the validator refuses cycles).
const MAX_NODE_DEPTH: usize = 256;

struct Loader<'a> {
    path: &'a Path,
    /// The folder that relative URIs start from.
    base: std::path::PathBuf,
    /// Images decoded so far, by index.
    textures: HashMap<usize, Arc<Texture>>,
    buffers: &'a [gltf::buffer::Data],
    crease: f32,
    out: GltfScene,
    cameras: Vec<(gltf::Camera<'a>, Mat4, Option<String>)>,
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
                format!("node {} has a NaN or infinite transform", node.index()),
                "give the node a finite matrix, or translation, rotation and scale",
            )
            .kind(ErrorKind::OutOfRange));
        }
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                self.primitive(&mesh, &primitive, world)?;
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

    fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        primitive: &gltf::Primitive,
        world: Mat4,
    ) -> Result<(), FileError> {
        let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
        let mode = primitive.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            return Err(error(
                self.path,
                format!("{what} is drawn as {mode:?}: only triangles can be shaded"),
                "export the mesh as triangles (mode 4, 5 or 6), or remove its points and lines",
            )
            .kind(ErrorKind::Unsupported));
        }
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let Some(position_accessor) = primitive.get(&gltf::Semantic::Positions) else {
            return Err(error(
                self.path,
                format!("{what} has no POSITION attribute"),
                "give every primitive its vertex positions",
            )
            .kind(ErrorKind::Missing));
        };
        self.check_accessor(
            &what,
            "POSITION",
            &position_accessor,
            &[DataType::F32],
            Dimensions::Vec3,
        )?;
        let positions: Vec<Vec3> = reader
            .read_positions()
            .map(|it| it.map(Vec3::from).collect())
            .unwrap_or_default();
        let count = position_accessor.count();
        if positions.len() != count {
            return Err(self.outside(&what, "POSITION"));
        }
        if positions.iter().any(|p| !p.is_finite()) {
            return Err(error(
                self.path,
                format!("{what} has a NaN or infinite position"),
                "re-export the mesh",
            )
            .kind(ErrorKind::OutOfRange));
        }
        let normals: Option<Vec<Vec3>> = match primitive.get(&gltf::Semantic::Normals) {
            None => None,
            Some(a) => {
                self.check_accessor(&what, "NORMAL", &a, &[DataType::F32], Dimensions::Vec3)?;
                let n: Vec<Vec3> = reader
                    .read_normals()
                    .map(|it| it.map(Vec3::from).collect())
                    .unwrap_or_default();
                if n.len() != count {
                    return Err(self.outside(&what, "NORMAL"));
                }
                // A zero or NaN normal is replaced by the computed one.
                n.iter()
                    .all(|v| v.is_finite() && v.length_squared() > 0.0)
                    .then_some(n)
            }
        };
        let gm = primitive.material();
        let base_texture = gm.pbr_metallic_roughness().base_color_texture();
        let set = base_texture.as_ref().map_or(0, |t| t.tex_coord());
        let uvs: Option<Vec<Vec2>> = match primitive.get(&gltf::Semantic::TexCoords(set)) {
            Some(a) if base_texture.is_some() => {
                self.check_accessor(
                    &what,
                    "TEXCOORD",
                    &a,
                    &[DataType::F32, DataType::U8, DataType::U16],
                    Dimensions::Vec2,
                )?;
                let t: Vec<Vec2> = reader
                    .read_tex_coords(set)
                    .map(|it| it.into_f32().map(Vec2::from).collect())
                    .unwrap_or_default();
                if t.len() != count {
                    return Err(self.outside(&what, "TEXCOORD"));
                }
                Some(
                    t.into_iter()
                        .map(|v| if v.is_finite() { v } else { Vec2::ZERO })
                        .collect(),
                )
            }
            _ => None,
        };
        let colors: Option<Vec<Rgb>> = match primitive.get(&gltf::Semantic::Colors(0)) {
            Some(a) => {
                self.check_accessor(
                    &what,
                    "COLOR_0",
                    &a,
                    &[DataType::F32, DataType::U8, DataType::U16],
                    a.dimensions(),
                )?;
                if !matches!(a.dimensions(), Dimensions::Vec3 | Dimensions::Vec4) {
                    return Err(error(
                        self.path,
                        format!("{what}: COLOR_0 must be a VEC3 or VEC4"),
                        "re-export the vertex colours as RGB or RGBA",
                    ));
                }
                let c: Vec<Rgb> = reader
                    .read_colors(0)
                    .map(|it| it.into_rgb_f32().map(Rgb::from).collect())
                    .unwrap_or_default();
                if c.len() != count {
                    return Err(self.outside(&what, "COLOR_0"));
                }
                Some(
                    c.into_iter()
                        .map(|v| {
                            if v.is_finite() {
                                v.max(Rgb::ZERO)
                            } else {
                                Rgb::ONE
                            }
                        })
                        .collect(),
                )
            }
            None => None,
        };
        let indices: Vec<u32> = match primitive.indices() {
            None => (0..count as u32).collect(),
            Some(a) => {
                self.check_accessor(
                    &what,
                    "indices",
                    &a,
                    &[DataType::U8, DataType::U16, DataType::U32],
                    Dimensions::Scalar,
                )?;
                let i: Vec<u32> = reader
                    .read_indices()
                    .map(|it| it.into_u32().collect())
                    .unwrap_or_default();
                if i.len() != a.count() {
                    return Err(self.outside(&what, "indices"));
                }
                if let Some(bad) = i.iter().find(|&&i| i as usize >= count) {
                    return Err(error(
                        self.path,
                        format!("{what} has index {bad}, past its {count} vertices"),
                        "re-export the mesh; every index must be below the vertex count",
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                i
            }
        };
        let triangles = triangles(mode, &indices);
        if triangles.is_empty() {
            return Ok(());
        }

        let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
        let mirrored = world.determinant() < 0.0;
        let mut b = MeshBuilder::new();
        b.positions = positions
            .iter()
            .map(|&p| world.transform_point3(p))
            .collect();
        for &p in &b.positions {
            self.bounds = self.bounds.grow(p);
        }
        if let Some(n) = &normals {
            b.normals = n
                .iter()
                .map(|&v| (normal_matrix * v).try_normalize().unwrap_or(Vec3::Y))
                .collect();
        }
        let with_normals = normals.is_some();
        let with_uvs = uvs.is_some();
        b.uvs = uvs.unwrap_or_default();
        b.colors = colors.unwrap_or_default();
        for [a, c1, c2] in triangles {
            let [a, c1, c2] = if mirrored { [a, c2, c1] } else { [a, c1, c2] };
            b.add_textured_polygon(
                [a, c1, c2].map(|i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
                0,
            );
        }
        let (built, _) = b.build(self.crease);
        let material = match gm.index() {
            Some(_) => {
                let mut m = material_from(&gm);
                if let Some(info) = base_texture {
                    m.maps.diffuse = Some(self.texture_map(&info.texture())?);
                }
                Some(m)
            }
            None => None,
        };
        let name = match (mesh.name(), mesh.primitives().len()) {
            (Some(n), 1) => n.to_string(),
            (Some(n), _) => format!("{n} #{}", primitive.index()),
            (None, _) => what,
        };
        self.out.parts.push(MeshPart {
            name,
            mesh: built,
            material,
        });
        Ok(())
    }

    /// A texture of the file, its image decoded (once) from sRGB, wrapped as its sampler says.
    fn texture_map(&mut self, t: &gltf::Texture) -> Result<TextureMap, FileError> {
        let image = t.source();
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let sampler = t.sampler();
        let source = match image.source() {
            gltf::image::Source::Uri { uri, .. } if !uri.starts_with("data:") => uri.to_string(),
            _ => format!("{} image {}", self.path.display(), image.index()),
        };
        let texture = match self.textures.get(&image.index()) {
            Some(t) => t.clone(),
            None => {
                let t = self.decode_image(&image)?;
                self.textures.insert(image.index(), t.clone());
                t
            }
        };
        Ok(TextureMap {
            texture,
            wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
            source,
            transform: None,
        })
    }

    fn decode_image(&self, image: &gltf::Image) -> Result<Arc<Texture>, FileError> {
        let here = format!("image {}", image.index());
        let fail = |message: String| {
            error(
                self.path,
                format!("{here}: {message}"),
                "re-export the model with its textures as PNG or JPEG",
            )
        };
        match image.source() {
            gltf::image::Source::View { view, .. } => {
                let data = self
                    .buffers
                    .get(view.buffer().index())
                    .map(|d| &d.0[..])
                    .ok_or_else(|| fail("its buffer is missing".into()))?;
                let bytes = data
                    .get(view.offset()..view.offset().saturating_add(view.length()))
                    .ok_or_else(|| fail("its buffer view reaches outside the buffer".into()))?;
                super::decode_texture(bytes, self.path)
                    .map(Arc::new)
                    .map_err(|e| fail(e.message))
            }
            gltf::image::Source::Uri { uri, .. } => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    use base64::Engine;
                    let encoded = rest
                        .split_once(";base64,")
                        .map(|(_, d)| d)
                        .ok_or_else(|| fail("its data URI is not base64".into()))?;
                    let bytes = base64::engine::general_purpose::STANDARD
                        .decode(encoded)
                        .map_err(|e| fail(format!("its data URI does not decode: {e}")))?;
                    super::decode_texture(&bytes, self.path)
                        .map(Arc::new)
                        .map_err(|e| fail(e.message))
                } else {
                    let name = urlencoding::decode(uri)
                        .map(|c| c.into_owned())
                        .unwrap_or_else(|_| uri.to_string());
                    super::load_texture(&self.base.join(name)).map_err(|e| {
                        error(
                            &e.path,
                            format!("{here} of {}: {}", self.path.display(), e.message),
                            "put the texture beside the glTF file, as its URI says",
                        )
                        .kind(e.kind)
                    })
                }
            }
        }
    }

    fn outside(&self, what: &str, attribute: &str) -> FileError {
        error(
            self.path,
            format!("{what}: the {attribute} accessor reaches outside its buffer"),
            "re-export the file; its buffers are shorter than its accessors say",
        )
        .kind(ErrorKind::OutOfRange)
    }

    /// The accessor has the component types and shape the reader assumes,
    /// at least one element, and no normalised integers posing as floats.
    fn check_accessor(
        &self,
        what: &str,
        attribute: &str,
        a: &gltf::Accessor,
        types: &[DataType],
        dimensions: Dimensions,
    ) -> Result<(), FileError> {
        if !types.contains(&a.data_type()) || a.dimensions() != dimensions || a.normalized() {
            return Err(error(
                self.path,
                format!(
                    "{what}: {attribute} is {:?} {:?}{}, not {dimensions:?} of {types:?}",
                    a.dimensions(),
                    a.data_type(),
                    if a.normalized() { " (normalized)" } else { "" }
                ),
                "re-export the mesh without quantisation (KHR_mesh_quantization is not supported)",
            )
            .kind(ErrorKind::Unsupported));
        }
        if a.count() == 0 {
            return Err(error(
                self.path,
                format!("{what}: the {attribute} accessor has no elements"),
                "remove the empty primitive",
            )
            .kind(ErrorKind::Missing));
        }
        Ok(())
    }
}

/// Vertex-index triples of a triangle list, strip or fan, counter-clockwise
/// as glTF defines them.
fn triangles(mode: Mode, indices: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
            .map(|i| {
                // glTF: {v_i, v_(i + 1 + i%2), v_(i + 2 − i%2)}.
                let odd = i % 2;
                [indices[i], indices[i + 1 + odd], indices[i + 2 - odd]]
            })
            .collect(),
        Mode::TriangleFan => (1..indices.len().saturating_sub(1))
            .map(|i| [indices[i], indices[i + 1], indices[0]])
            .collect(),
        _ => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
    }
}

fn material_from(m: &gltf::Material) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, _alpha] = pbr.base_color_factor();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let emission = Rgb::from(m.emissive_factor()) * strength;
    let name = m
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("material {}", m.index().unwrap_or(0)));
    let base = Rgb::new(r, g, b);
    let mut material = material_from_metallic_roughness(
        &name,
        base,
        pbr.metallic_factor(),
        pbr.roughness_factor(),
        if emission.is_finite() {
            emission
        } else {
            Rgb::ZERO
        },
    );
    if let Some(s) = m.specular() {
        material.ks = specular_extension(
            base,
            pbr.metallic_factor(),
            s.specular_factor(),
            Rgb::from(s.specular_color_factor()),
        );
    }
    material
}

/// k_s under KHR_materials_specular: the dielectric's 4 % scaled by
/// `specularColorFactor · specularFactor` (clamped to 1), mixed with the base
/// colour by metallic as without the extension:
/// k_s = min(0.04·color·factor, 1)·(1 − metallic) + base·metallic.
pub fn specular_extension(base: Rgb, metallic: f32, factor: f32, color: Rgb) -> Rgb {
    let clean = |v: f32, default: f32| {
        if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            default
        }
    };
    let metallic = clean(metallic, 0.0);
    let factor = clean(factor, 1.0);
    let color = if color.is_finite() {
        color.max(Rgb::ZERO)
    } else {
        Rgb::ONE
    };
    let dielectric = (Rgb::splat(0.04) * color * factor).min(Rgb::ONE);
    dielectric * (1.0 - metallic) + base.clamp(Rgb::ZERO, Rgb::ONE) * metallic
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

    #[test]
    fn the_specular_extension_scales_the_dielectric_reflectance() {
        let base = Rgb::new(0.8, 0.4, 0.2);
        // Without tint or scale it is the plain rule's k_s.
        let plain = material_from_metallic_roughness("m", base, 0.25, 0.5, Rgb::ZERO).ks;
        let same = specular_extension(base, 0.25, 1.0, Rgb::ONE);
        assert!((plain - same).abs().max_element() < 1e-7);
        // Factor 0.5 and a red tint on a dielectric: 0.04 · (1, 0.5, 0.5) · 0.5.
        let k = specular_extension(base, 0.0, 0.5, Rgb::new(1.0, 0.5, 0.5));
        assert!((k - Rgb::new(0.02, 0.01, 0.01)).abs().max_element() < 1e-7);
        // A metal ignores it: k_s = base.
        assert_eq!(specular_extension(base, 1.0, 0.0, Rgb::ZERO), base);
        // Colour factors up to 1/0.04 would exceed 1: clamped.
        assert_eq!(
            specular_extension(base, 0.0, 1.0, Rgb::splat(100.0)),
            Rgb::ONE
        );
    }

    #[test]
    fn metallic_roughness_maps_to_the_classic_coefficients() {
        let base = Rgb::new(0.8, 0.4, 0.2);
        // A dielectric of roughness 0.5: α = 0.25, n = 2/0.0625 − 2 = 30.
        let d = material_from_metallic_roughness("d", base, 0.0, 0.5, Rgb::ZERO);
        assert_eq!(d.kd, base);
        assert_eq!(d.ka, base);
        assert_eq!(d.ks, Rgb::splat(0.04));
        assert!((d.shininess - 30.0).abs() < 1e-4, "{}", d.shininess);
        // A metal: no diffuse colour, its base colour reflected specularly.
        let m = material_from_metallic_roughness("m", base, 1.0, 0.5, Rgb::ZERO);
        assert_eq!(m.kd, Rgb::ZERO);
        assert_eq!(m.ka, Rgb::ZERO);
        assert_eq!(m.ks, base);
        assert!((m.shininess - 30.0).abs() < 1e-4);
        // Half metallic: the mix.
        let h = material_from_metallic_roughness("h", base, 0.5, 0.5, Rgb::ZERO);
        assert!((h.kd - base * 0.5).abs().max_element() < 1e-6);
        assert!((h.ks - (Rgb::splat(0.02) + base * 0.5)).abs().max_element() < 1e-6);
        // The exponent stays in its range at both ends of roughness.
        let rough = material_from_metallic_roughness("r", base, 0.0, 1.0, Rgb::ZERO);
        assert_eq!(rough.shininess, GLTF_SHININESS_RANGE.0);
        let smooth = material_from_metallic_roughness("s", base, 0.0, 0.0, Rgb::ZERO);
        assert_eq!(smooth.shininess, GLTF_SHININESS_RANGE.1);
        // Emission passes through; out-of-range inputs are clamped.
        let e = material_from_metallic_roughness("e", Rgb::splat(2.0), -1.0, 0.5, Rgb::splat(3.0));
        assert_eq!((e.kd, e.emission), (Rgb::ONE, Rgb::splat(3.0)));
    }

    #[test]
    fn strips_and_fans_become_counter_clockwise_triangles() {
        let i = [0, 1, 2, 3, 4];
        assert_eq!(
            triangles(Mode::TriangleStrip, &i),
            vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]
        );
        assert_eq!(
            triangles(Mode::TriangleFan, &i),
            vec![[1, 2, 0], [2, 3, 0], [3, 4, 0]]
        );
        assert_eq!(
            triangles(Mode::Triangles, &[0, 1, 2, 3, 4, 5, 6]),
            vec![[0, 1, 2], [3, 4, 5]]
        );
        assert!(triangles(Mode::TriangleStrip, &[0, 1]).is_empty());
    }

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
    fn lines_and_bad_indices_are_refused_clearly() {
        let lines = write_sample("lines", 1, 2);
        let e = load_gltf(&lines, 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unsupported, "{e}");
        assert!(
            e.message.contains("Lines") && e.message.contains("triangles"),
            "{e}"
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
