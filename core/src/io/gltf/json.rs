//! The pre-pass: a glTF file's bytes to the JSON that illume reads, before
//! any of it is interpreted.
//!
//! The `gltf` crate's typed model is stricter than the glTF 2.0
//! specification (it refuses `"count": 3.0`, an `extras` that is not an
//! object, an animation channel without `target.node`, an accessor without a
//! `bufferView`), and it panics on what it did not validate. So the file is
//! read here first, as plain JSON: the GLB container is opened, numbers that
//! are integers written with a fraction (`3.0`) become integers (JSON Schema
//! counts them as integers, and so does the specification), `extras` (free
//! for applications) are dropped, and the extensions are sorted into those
//! illume implements, those it may ignore, and those that refuse the file.
//! What illume reads itself — buffers, accessors, meshes, skins, images —
//! is deserialized here into small lenient types ([`Model`]); the crate is
//! given only the scene graph, materials, samplers, cameras and lights, the
//! parts whose validation it gets right.

use super::super::{ErrorKind, FileError, Warnings};
use serde::Deserialize;
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// The extensions illume implements: accepted in `extensionsRequired`.
///
/// KHR_materials_specular is read for its factors (its textures are not).
pub const IMPLEMENTED_EXTENSIONS: &[&str] = &[
    "EXT_mesh_gpu_instancing",
    "EXT_meshopt_compression",
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_specular",
    "KHR_mesh_quantization",
    "KHR_meshopt_compression",
    "KHR_texture_transform",
];

/// Extensions that supply a texture's image in a format illume does not
/// decode (WebP, KTX2 with Basis Universal, DDS, AVIF). Accepted even when
/// required: only the textures they supply are lost, and each is reported
/// (`gltf-texture-format-unsupported`); the geometry and materials are drawn.
pub const IMAGE_FORMAT_EXTENSIONS: &[&str] = &[
    "EXT_texture_avif",
    "EXT_texture_webp",
    "KHR_texture_basisu",
    "MSFT_texture_dds",
];

/// Extensions whose absence changes nothing that illume draws (animation,
/// material variants, metadata): listed in `extensionsUsed`, they pass
/// without a warning; every other unimplemented one is reported, in one
/// warning.
const HARMLESS_EXTENSIONS: &[&str] = &[
    "KHR_animation_pointer",
    "KHR_materials_variants",
    "KHR_xmp_json_ld",
];

/// The fixes for required extensions that illume refuses.
pub fn fix_for(extension: &str) -> String {
    match extension {
        "KHR_draco_mesh_compression" => "export the model again without Draco compression (in \
             Blender, leave Compression unchecked in the glTF exporter), or decode it with a \
             Draco-aware tool (glTF-Transform, glTF-Pipeline) and write it uncompressed"
            .into(),
        _ => format!(
            "convert the file to one that does not require {extension} (glTF-Transform or the \
             exporter's options), or remove it from extensionsRequired if the file does not need it"
        ),
    }
}

/// Draco's name, which primitives also carry when it is only used.
pub const DRACO: &str = "KHR_draco_mesh_compression";

/// The file as illume reads it.
pub struct Prepared {
    /// The whole JSON, numbers normalized and `extras` dropped.
    pub json: Value,
    /// The GLB container's binary chunk.
    pub blob: Option<Vec<u8>>,
    /// What illume reads itself.
    pub model: Model,
    /// What the crate reads: the scene graph, materials, samplers, cameras, lights.
    pub document: gltf::Document,
}

/// Opens the container, normalizes the JSON, applies the extension rules
/// (an unimplemented required extension refuses the file, by name) and
/// deserializes the parts illume reads.
pub fn prepare(path: &Path, bytes: &[u8], warnings: &Warnings) -> Result<Prepared, FileError> {
    let (text, blob) = if bytes.starts_with(b"glTF") {
        let (json, bin) = glb_chunks(path, bytes)?;
        (json, bin.map(<[u8]>::to_vec))
    } else {
        (bytes, None)
    };
    let text = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
    let mut json: Value = serde_json::from_slice(text).map_err(|e| {
        FileError::new(
            path,
            Some(e.line()).filter(|&l| l > 0),
            format!("the glTF JSON is malformed: {e}"),
            "check the file against the glTF 2.0 schema (for example with the Khronos glTF validator)",
        )
    })?;
    let Value::Object(root) = &mut json else {
        return Err(invalid(path, "the glTF JSON is not an object"));
    };
    check_version(path, root, warnings)?;
    normalize(&mut json);
    let model = Model::from_json(path, &json)?;
    check_extensions(path, &model, warnings)?;
    let document = crate_document(path, &json)?;
    Ok(Prepared {
        json,
        blob,
        model,
        document,
    })
}

/// An error for a file that breaks the glTF 2.0 specification.
pub fn invalid(path: &Path, message: impl Into<String>) -> FileError {
    FileError::new(
        path,
        None,
        message,
        "fix or re-export the file (the Khronos glTF validator names each problem)",
    )
    .kind(ErrorKind::OutOfRange)
}

/// The JSON and binary chunks of a GLB container. Chunks of unknown types
/// are skipped, as the specification requires.
fn glb_chunks<'a>(path: &Path, bytes: &'a [u8]) -> Result<(&'a [u8], Option<&'a [u8]>), FileError> {
    let word = |at: usize| {
        bytes
            .get(at..at + 4)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    let truncated = || {
        FileError::new(
            path,
            None,
            "the .glb file is truncated (its header promises more bytes than it has)",
            "export the file again, or copy it completely",
        )
    };
    let version = word(4).ok_or_else(truncated)?;
    if version != 2 {
        return Err(FileError::new(
            path,
            None,
            format!("the .glb container is version {version}; illume reads glTF 2.0"),
            "convert the file to glTF 2.0 (for example with the Khronos glTF 1.0 → 2.0 converter)",
        )
        .kind(ErrorKind::Unsupported));
    }
    let length = word(8).ok_or_else(truncated)?;
    if length > bytes.len() {
        return Err(truncated());
    }
    let bytes_in = &bytes[..length];
    let (mut json, mut bin) = (None, None);
    let mut at = 12;
    while at + 8 <= bytes_in.len() {
        let size = word(at).ok_or_else(truncated)?;
        let kind = word(at + 4).ok_or_else(truncated)?;
        let data = bytes_in
            .get(at + 8..(at + 8).saturating_add(size))
            .ok_or_else(truncated)?;
        match kind {
            0x4E4F_534A if json.is_none() => json = Some(data),
            0x004E_4942 if bin.is_none() => bin = Some(data),
            _ => {}
        }
        // Chunks are 4-byte aligned; their stated sizes include the padding.
        at = at + 8 + size;
    }
    let json = json.ok_or_else(|| {
        FileError::new(
            path,
            None,
            "the .glb file has no JSON chunk",
            "export the file again",
        )
    })?;
    Ok((json, bin))
}

/// `asset.version` must be 2.x; a missing `asset` is read as 2.0, with a warning.
fn check_version(
    path: &Path,
    root: &mut Map<String, Value>,
    warnings: &Warnings,
) -> Result<(), FileError> {
    let version = root
        .get("asset")
        .and_then(|a| a.get("version"))
        .and_then(Value::as_str)
        .map(str::to_string);
    match version {
        Some(v) if v.split('.').next() == Some("2") => Ok(()),
        Some(v) => Err(FileError::new(
            path,
            None,
            format!("the file is glTF {v}; illume reads glTF 2.0"),
            "convert the file to glTF 2.0 (for example with the Khronos glTF 1.0 → 2.0 converter)",
        )
        .kind(ErrorKind::Unsupported)),
        None => {
            warnings.warn(
                path,
                None,
                "gltf-asset-version-missing",
                "the file has no asset.version",
                "read it as glTF 2.0",
            );
            root.insert("asset".into(), serde_json::json!({ "version": "2.0" }));
            Ok(())
        }
    }
}

/// Integers written with a fraction (`3.0`, `5126.0`) become integers, and
/// `extras` are dropped, everywhere in the document.
///
/// A float is an integer when its fractional part is zero and it lies
/// within ±2⁵³ (where every integer is exact); glTF's float fields accept
/// integers, so the change is harmless where a float was meant.
pub fn normalize(value: &mut Value) {
    match value {
        Value::Object(map) => {
            map.remove("extras");
            map.values_mut().for_each(normalize);
        }
        Value::Array(items) => items.iter_mut().for_each(normalize),
        Value::Number(n) if !(n.is_u64() || n.is_i64()) => {
            const EXACT: f64 = 9_007_199_254_740_992.0;
            if let Some(f) = n.as_f64()
                && f.fract() == 0.0
                && f.abs() <= EXACT
            {
                *value = if f >= 0.0 {
                    Value::from(f as u64)
                } else {
                    Value::from(f as i64)
                };
            }
        }
        _ => {}
    }
}

/// `extensionsRequired`: each must be implemented (or only cost textures);
/// `extensionsUsed`: those illume neither implements nor may ignore are
/// reported once, in one warning.
fn check_extensions(path: &Path, model: &Model, warnings: &Warnings) -> Result<(), FileError> {
    for name in &model.extensions_required {
        let known = IMPLEMENTED_EXTENSIONS.contains(&name.as_str())
            || IMAGE_FORMAT_EXTENSIONS.contains(&name.as_str());
        if !known {
            return Err(FileError::new(
                path,
                None,
                format!(
                    "the file requires the glTF extension {name}, which illume does not implement"
                ),
                fix_for(name),
            )
            .kind(ErrorKind::Unsupported));
        }
    }
    let ignored: Vec<&str> = model
        .extensions_used
        .iter()
        .map(String::as_str)
        .filter(|n| {
            !IMPLEMENTED_EXTENSIONS.contains(n)
                && !IMAGE_FORMAT_EXTENSIONS.contains(n)
                && !HARMLESS_EXTENSIONS.contains(n)
        })
        .collect();
    if !ignored.is_empty() {
        warnings.warn(
            path,
            None,
            "gltf-extension-ignored",
            format!(
                "extensionsUsed lists {}, which illume does not implement",
                ignored.join(", ")
            ),
            "drew the file without them",
        );
    }
    Ok(())
}

/// The crate's document, from a copy of the JSON without the parts that
/// illume reads itself (so that the crate never follows an index into them)
/// and without the animations (not drawn; and the crate's model refuses the
/// channels of KHR_animation_pointer). Its validation then checks what is
/// left: indices between nodes, scenes, materials, textures and samplers,
/// and the enumerations.
fn crate_document(path: &Path, json: &Value) -> Result<gltf::Document, FileError> {
    let mut copy = json.clone();
    if let Value::Object(root) = &mut copy {
        for key in [
            "accessors",
            "animations",
            "bufferViews",
            "buffers",
            "images",
            "meshes",
            "skins",
            "extensionsRequired",
            "extensionsUsed",
        ] {
            root.remove(key);
        }
        for (array, fields) in [
            ("nodes", &["mesh", "skin", "weights"][..]),
            ("textures", &["source"][..]),
        ] {
            if let Some(Value::Array(items)) = root.get_mut(array) {
                for item in items.iter_mut().filter_map(Value::as_object_mut) {
                    for f in fields {
                        item.remove(*f);
                    }
                }
            }
        }
    }
    let root: gltf::json::Root = serde_json::from_value(copy).map_err(|e| {
        FileError::new(
            path,
            None,
            format!("the glTF JSON does not have the structure of glTF 2.0: {e}"),
            "check the file with the Khronos glTF validator; if it finds no error, please report \
             this to illume",
        )
    })?;
    use gltf::json::validation::Validate;
    let mut list = Vec::new();
    root.validate(&root, gltf::json::Path::new, &mut |p, e| {
        list.push((p(), e))
    });
    // The copy's textures have no `source` (illume resolves images itself,
    // and a texture may take its image from an extension instead).
    list.retain(|(p, _)| {
        !(p.as_str().starts_with("textures[") && p.as_str().ends_with("].source"))
    });
    if !list.is_empty() {
        let shown: Vec<String> = list
            .iter()
            .take(3)
            .map(|(p, e)| format!("{p}: {e}"))
            .collect();
        return Err(invalid(
            path,
            format!(
                "the file breaks the glTF 2.0 specification: {}",
                shown.join("; ")
            ),
        ));
    }
    let document = gltf::Document::from_json_without_validation(root);
    Ok(document)
}

/// The parts of the file that illume reads itself, as lenient types: every
/// optional field has the specification's default, unknown fields are
/// ignored.
#[derive(Debug, Default)]
pub struct Model {
    /// `accessors`.
    pub accessors: Vec<Accessor>,
    /// `bufferViews`.
    pub views: Vec<View>,
    /// `buffers`.
    pub buffers: Vec<Buffer>,
    /// `meshes`.
    pub meshes: Vec<Mesh>,
    /// `nodes`, only their mesh, skin and weights.
    pub nodes: Vec<NodeRefs>,
    /// `skins`.
    pub skins: Vec<Skin>,
    /// `images`.
    pub images: Vec<Image>,
    /// `textures`, only their image.
    pub textures: Vec<Texture>,
    /// `extensionsUsed`.
    pub extensions_used: Vec<String>,
    /// `extensionsRequired`.
    pub extensions_required: Vec<String>,
}

impl Model {
    fn from_json(path: &Path, json: &Value) -> Result<Model, FileError> {
        Ok(Model {
            accessors: array(path, json, "accessors")?,
            views: array(path, json, "bufferViews")?,
            buffers: array(path, json, "buffers")?,
            meshes: array(path, json, "meshes")?,
            nodes: array(path, json, "nodes")?,
            skins: array(path, json, "skins")?,
            images: array(path, json, "images")?,
            textures: array(path, json, "textures")?,
            extensions_used: array(path, json, "extensionsUsed")?,
            extensions_required: array(path, json, "extensionsRequired")?,
        })
    }

    /// Whether `extensionsUsed` lists `name`.
    pub fn uses(&self, name: &str) -> bool {
        self.extensions_used.iter().any(|n| n == name)
    }
}

/// The elements of the top-level array `key`, each deserialized on its own
/// so that an error names its place (`accessors[3]: …`).
fn array<T: for<'de> Deserialize<'de>>(
    path: &Path,
    json: &Value,
    key: &str,
) -> Result<Vec<T>, FileError> {
    match json.get(key) {
        None => Ok(Vec::new()),
        Some(Value::Array(items)) => items
            .iter()
            .enumerate()
            .map(|(i, item)| {
                T::deserialize(item)
                    .map_err(|e| invalid(path, format!("{key}[{i}] is not valid glTF 2.0: {e}")))
            })
            .collect(),
        Some(_) => Err(invalid(path, format!("{key} is not an array"))),
    }
}

/// An accessor: a typed view of a buffer view, or zeros, with sparse substitutions.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Accessor {
    /// Absent: the accessor starts as zeros.
    pub buffer_view: Option<usize>,
    /// Bytes from the start of the view.
    #[serde(default)]
    pub byte_offset: usize,
    /// 5120 byte, 5121 unsigned byte, 5122 short, 5123 unsigned short, 5125 unsigned int, 5126 float.
    pub component_type: u32,
    /// Integers mapped to [0, 1] or [−1, 1].
    #[serde(default)]
    pub normalized: bool,
    /// The number of elements.
    pub count: usize,
    /// SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4.
    #[serde(rename = "type")]
    pub kind: String,
    /// Elements that differ from the view's (or from zero).
    pub sparse: Option<Sparse>,
}

/// `accessor.sparse`.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Sparse {
    /// How many elements are substituted.
    pub count: usize,
    /// Which elements.
    pub indices: SparseIndices,
    /// Their values, tightly packed.
    pub values: SparseValues,
}

/// `accessor.sparse.indices`.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct SparseIndices {
    /// The view that holds them.
    pub buffer_view: usize,
    /// Bytes from the start of the view.
    #[serde(default)]
    pub byte_offset: usize,
    /// 5121, 5123 or 5125.
    pub component_type: u32,
}

/// `accessor.sparse.values`.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct SparseValues {
    /// The view that holds them.
    pub buffer_view: usize,
    /// Bytes from the start of the view.
    #[serde(default)]
    pub byte_offset: usize,
}

/// A buffer view.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct View {
    /// The buffer.
    pub buffer: usize,
    /// Bytes from the start of the buffer.
    #[serde(default)]
    pub byte_offset: usize,
    /// Its length in bytes.
    pub byte_length: usize,
    /// Bytes between the starts of two elements; absent: tightly packed.
    pub byte_stride: Option<usize>,
    /// EXT_meshopt_compression / KHR_meshopt_compression.
    #[serde(default)]
    pub extensions: ViewExtensions,
}

/// `bufferView.extensions`, those illume reads.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct ViewExtensions {
    /// EXT_meshopt_compression.
    #[serde(rename = "EXT_meshopt_compression")]
    pub ext_meshopt: Option<Meshopt>,
    /// KHR_meshopt_compression (the same, ratified: a newer codec version
    /// and the COLOR filter).
    #[serde(rename = "KHR_meshopt_compression")]
    pub khr_meshopt: Option<Meshopt>,
}

/// A meshopt-compressed buffer view.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Meshopt {
    /// The buffer holding the compressed bytes.
    pub buffer: usize,
    /// Where they start.
    #[serde(default)]
    pub byte_offset: usize,
    /// How many compressed bytes.
    pub byte_length: usize,
    /// Bytes per element once decoded.
    pub byte_stride: usize,
    /// Elements once decoded.
    pub count: usize,
    /// ATTRIBUTES, TRIANGLES or INDICES.
    pub mode: String,
    /// NONE, OCTAHEDRAL, QUATERNION, EXPONENTIAL (or COLOR).
    #[serde(default)]
    pub filter: Option<String>,
}

/// A buffer.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Buffer {
    /// A relative path or a data: URI; absent: the GLB's binary chunk (or a
    /// meshopt fallback with no data).
    pub uri: Option<String>,
    /// Its length.
    pub byte_length: usize,
    /// EXT_meshopt_compression's `fallback`.
    #[serde(default)]
    pub extensions: BufferExtensions,
}

/// `buffer.extensions`, those illume reads.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct BufferExtensions {
    /// EXT_meshopt_compression.
    #[serde(rename = "EXT_meshopt_compression")]
    pub ext_meshopt: Option<MeshoptBuffer>,
    /// KHR_meshopt_compression.
    #[serde(rename = "KHR_meshopt_compression")]
    pub khr_meshopt: Option<MeshoptBuffer>,
}

/// `buffer.extensions.EXT_meshopt_compression`.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct MeshoptBuffer {
    /// The buffer has no data of its own: every view into it is compressed.
    #[serde(default)]
    pub fallback: bool,
}

impl Buffer {
    /// Whether the buffer is a meshopt placeholder without data.
    pub fn is_fallback(&self) -> bool {
        let e = &self.extensions;
        e.ext_meshopt
            .as_ref()
            .or(e.khr_meshopt.as_ref())
            .is_some_and(|m| m.fallback)
    }
}

/// A mesh.
#[derive(Clone, Debug, Deserialize)]
pub struct Mesh {
    /// Its name.
    pub name: Option<String>,
    /// Its primitives.
    #[serde(default)]
    pub primitives: Vec<Primitive>,
    /// The default morph weights.
    pub weights: Option<Vec<f32>>,
}

/// A primitive.
#[derive(Clone, Debug, Deserialize)]
pub struct Primitive {
    /// Semantic → accessor.
    #[serde(default)]
    pub attributes: BTreeMap<String, usize>,
    /// The index accessor.
    pub indices: Option<usize>,
    /// The material.
    pub material: Option<usize>,
    /// 0 points, 1 lines, 2 line loop, 3 line strip, 4 triangles, 5 strip, 6 fan.
    #[serde(default = "triangles_mode")]
    pub mode: u32,
    /// Morph targets: semantic → accessor of displacements.
    #[serde(default)]
    pub targets: Vec<BTreeMap<String, usize>>,
    /// The primitive's extensions (KHR_draco_mesh_compression is looked for).
    #[serde(default)]
    pub extensions: Map<String, Value>,
}

fn triangles_mode() -> u32 {
    4
}

/// A node's references that illume follows itself.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct NodeRefs {
    /// Its mesh.
    pub mesh: Option<usize>,
    /// Its skin.
    pub skin: Option<usize>,
    /// Morph weights that override the mesh's.
    pub weights: Option<Vec<f32>>,
}

/// A skin.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Skin {
    /// The joint nodes.
    #[serde(default)]
    pub joints: Vec<usize>,
    /// MAT4 per joint; absent: identities.
    pub inverse_bind_matrices: Option<usize>,
}

/// An image.
#[derive(Clone, Debug, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Image {
    /// A relative path or a data: URI.
    pub uri: Option<String>,
    /// Or a buffer view.
    pub buffer_view: Option<usize>,
    /// Its MIME type, given with a buffer view.
    pub mime_type: Option<String>,
}

/// A texture: only where its image comes from.
#[derive(Clone, Debug, Deserialize)]
pub struct Texture {
    /// The core image (PNG or JPEG, or a fallback for an extension's).
    pub source: Option<usize>,
    /// Extensions that may supply the image instead.
    #[serde(default)]
    pub extensions: Map<String, Value>,
}

impl Texture {
    /// The first image-format extension that supplies an image, with its index.
    pub fn extension_source(&self) -> Option<(&str, Option<usize>)> {
        IMAGE_FORMAT_EXTENSIONS.iter().find_map(|&name| {
            let e = self.extensions.get(name)?;
            let source = e.get("source").and_then(Value::as_u64).map(|s| s as usize);
            Some((name, source))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integers_written_as_floats_become_integers_and_extras_go() {
        let mut v: Value = serde_json::from_str(
            r#"{"count": 3.0, "componentType": 5126.0, "x": 0.5, "n": -2.0, "big": 1e300,
                "extras": "anything", "a": [{"extras": 5, "k": 1.0}]}"#,
        )
        .unwrap();
        normalize(&mut v);
        assert_eq!(v["count"], Value::from(3u64));
        assert!(v["count"].is_u64() && v["componentType"].is_u64());
        assert_eq!(v["x"], Value::from(0.5));
        assert!(v["n"].is_i64());
        assert!(v["big"].is_f64(), "beyond 2^53 a float stays a float");
        assert!(v.get("extras").is_none() && v["a"][0].get("extras").is_none());
        assert!(v["a"][0]["k"].is_u64());
    }

    fn prepared(text: &str) -> Result<(Prepared, Vec<crate::io::Warning>), FileError> {
        let w = Warnings::new();
        let p = prepare(Path::new("t.gltf"), text.as_bytes(), &w)?;
        Ok((p, w.take()))
    }

    #[test]
    fn required_extensions_are_checked_by_name() {
        let e = prepared(
            r#"{"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
                "extensionsRequired": ["KHR_draco_mesh_compression"]}"#,
        )
        .err()
        .unwrap();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        assert!(e.message.contains("KHR_draco_mesh_compression"), "{e}");
        assert!(e.fix.contains("without Draco"), "{e}");
        // Implemented ones and image formats pass; an unknown used one warns once.
        let (_, w) = prepared(
            r#"{"asset": {"version": "2.0"},
                "extensionsUsed": ["KHR_mesh_quantization", "EXT_texture_webp", "EXT_foo", "EXT_bar"],
                "extensionsRequired": ["KHR_mesh_quantization", "EXT_texture_webp"]}"#,
        )
        .unwrap();
        assert_eq!(w.len(), 1);
        assert_eq!(w[0].kind, "gltf-extension-ignored");
        assert!(
            w[0].message.contains("EXT_foo, EXT_bar"),
            "{}",
            w[0].message
        );
    }

    #[test]
    fn what_the_crate_refuses_but_the_specification_allows_is_read() {
        // An animation channel without target.node (KHR_animation_pointer),
        // integers as floats, extras of any type, a texture without source.
        let (p, w) = prepared(
            r#"{"asset": {"version": "2.0", "extras": 1},
                "extensionsUsed": ["KHR_animation_pointer", "EXT_texture_webp"],
                "nodes": [{"mesh": 0.0, "extras": "x"}],
                "scenes": [{"nodes": [0.0]}], "scene": 0.0,
                "textures": [{"extensions": {"EXT_texture_webp": {"source": 0}}}],
                "images": [{"uri": "a.webp"}],
                "animations": [{"channels": [{"sampler": 0, "target": {"path": "pointer",
                    "extensions": {"KHR_animation_pointer": {"pointer": "/nodes/0/scale"}}}}],
                    "samplers": [{"input": 0, "output": 1}]}]}"#,
        )
        .unwrap();
        assert!(w.is_empty(), "{w:?}");
        assert_eq!(p.model.nodes[0].mesh, Some(0));
        assert_eq!(p.document.nodes().len(), 1);
        assert_eq!(
            p.model.textures[0].extension_source(),
            Some(("EXT_texture_webp", Some(0)))
        );
    }

    #[test]
    fn versions_and_broken_references_are_named() {
        let e = prepared(r#"{"asset": {"version": "1.0"}}"#).err().unwrap();
        assert_eq!(e.kind, ErrorKind::Unsupported);
        let (_, w) = prepared(r#"{"scenes": []}"#).unwrap();
        assert_eq!(w[0].kind, "gltf-asset-version-missing");
        let e = prepared(r#"{"asset": {"version": "2.0"}, "scenes": [{"nodes": [4]}]}"#)
            .err()
            .unwrap();
        assert!(e.message.contains("scenes[0].nodes[0]"), "{e}");
        let e = prepared(r#"{"asset": {"version": "2.0"}, "accessors": [{"count": "3"}]}"#)
            .err()
            .unwrap();
        assert!(e.message.contains("accessors[0]"), "{e}");
    }

    #[test]
    fn glb_chunks_are_found_and_unknown_ones_skipped() {
        let json = br#"{"asset":{"version":"2.0"}}    "#;
        let mut glb = Vec::new();
        glb.extend_from_slice(b"glTF");
        glb.extend_from_slice(&2u32.to_le_bytes());
        let total = 12 + 8 + json.len() + 8 + 4 + 8 + 4;
        glb.extend_from_slice(&(total as u32).to_le_bytes());
        glb.extend_from_slice(&(json.len() as u32).to_le_bytes());
        glb.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
        glb.extend_from_slice(json);
        glb.extend_from_slice(&4u32.to_le_bytes());
        glb.extend_from_slice(&0x1234_5678u32.to_le_bytes());
        glb.extend_from_slice(&[9, 9, 9, 9]);
        glb.extend_from_slice(&4u32.to_le_bytes());
        glb.extend_from_slice(&0x004E_4942u32.to_le_bytes());
        glb.extend_from_slice(&[1, 2, 3, 4]);
        let (j, b) = glb_chunks(Path::new("t.glb"), &glb).unwrap();
        assert_eq!(j, json);
        assert_eq!(b, Some(&[1u8, 2, 3, 4][..]));
        assert!(glb_chunks(Path::new("t.glb"), &glb[..20]).is_err());
    }
}
