//! Bytes to types and back: the TOML scene file, OBJ/MTL and PLY meshes in;
//! PNG, PFM and OpenEXR images out; measured ambient samples (CSV) in. Every loader reports problems as a [`FileError`]
//! naming the file, the line where the format has lines, and the fix.

mod ambient_samples;
mod exr;
mod image_out;
mod mesh_scene;
mod obj;
mod ply;
mod scene_file;

pub use self::exr::{ExrLayer, ExrPixels, write_exr};
pub use ambient_samples::{fit_ambient_file, load_ambient_samples, parse_ambient_samples};
pub use image_out::{ImageFormat, aov_for_8bit, aov_path, png_bytes, read_png, write_image};
pub use mesh_scene::{
    FILL_LIGHT_INTENSITY, KEY_LIGHT_INTENSITY, MESH_CREASE_ANGLE_DEGREES, MESH_SCENE_AMBIENT,
    MESH_SCENE_BACKGROUND, default_lights, is_mesh_path, load_mesh_scene, mesh_scene, reframe,
};
pub use obj::load_obj;
pub use ply::load_ply;
pub use scene_file::{
    DEFAULT_SCENE, MeshLoader, load_scene, load_scene_with_meshes, parse_scene,
    parse_scene_with_meshes,
};

use crate::scene::{Material, Mesh};
use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of problem a [`FileError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The file cannot be read: missing, a folder, no permission, not text.
    Unreadable,
    /// The content breaks its format: syntax, an unknown key, a wrong type,
    /// a malformed record.
    Malformed,
    /// A required key or value is absent.
    Missing,
    /// A value lies outside its range: negative, NaN or infinite, too large,
    /// an index past the end.
    OutOfRange,
    /// Keys or values that contradict each other.
    Conflict,
    /// A name that nothing defines (a material, an embedded mesh).
    Undefined,
    /// Valid, but not something illume supports.
    Unsupported,
}

/// A problem with an input file, stated so that a user can fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct FileError {
    /// The file at fault.
    pub path: PathBuf,
    /// The 1-based line, where the format has lines.
    pub line: Option<usize>,
    /// What kind of problem it is.
    pub kind: ErrorKind,
    /// What is wrong.
    pub message: String,
    /// What to do about it.
    pub fix: String,
}

impl fmt::Display for FileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": {}", self.message)?;
        if !self.fix.is_empty() {
            write!(f, "\n  fix: {}", self.fix)?;
        }
        Ok(())
    }
}

impl FileError {
    /// An error at `line` of `path`, of kind [`ErrorKind::Malformed`] (see [`FileError::kind`]).
    pub fn new(
        path: &Path,
        line: Option<usize>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> Self {
        FileError {
            path: path.to_path_buf(),
            line,
            kind: ErrorKind::Malformed,
            message: message.into(),
            fix: fix.into(),
        }
    }

    /// The same error, of another kind.
    pub fn kind(self, kind: ErrorKind) -> Self {
        FileError { kind, ..self }
    }
}

/// One piece of a mesh file with a single material.
#[derive(Clone, Debug)]
pub struct MeshPart {
    /// The group or material name, for messages.
    pub name: String,
    /// The triangles, with normals.
    pub mesh: Mesh,
    /// The file's material for this part (OBJ `usemtl` through MTL), if any.
    pub material: Option<Material>,
}

/// Loads a mesh file by its extension (`.obj`, `.ply`), computing missing
/// normals with the given crease angle in degrees. With `materials`, an OBJ's
/// MTL files are read too.
pub fn load_mesh(
    path: &Path,
    crease_angle_degrees: f32,
    materials: bool,
) -> Result<Vec<MeshPart>, FileError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => {
            let text = read_text(path)?;
            let reader = |mtl: &Path| read_text(mtl);
            load_obj(
                &text,
                path,
                crease_angle_degrees,
                materials.then_some(&reader as &obj::MtlReader),
            )
        }
        "ply" => {
            let bytes = std::fs::read(path).map_err(|e| read_error(path, &e))?;
            Ok(vec![MeshPart {
                name: path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                mesh: load_ply(&bytes, path, crease_angle_degrees)?,
                material: None,
            }])
        }
        "gltf" | "glb" => Err(FileError::new(
            path,
            None,
            "glTF meshes are not supported yet",
            "convert the mesh to OBJ or PLY (for example with Blender or assimp)",
        )
        .kind(ErrorKind::Unsupported)),
        _ => Err(FileError::new(
            path,
            None,
            format!("unknown mesh format '.{ext}'"),
            "use a Wavefront OBJ (.obj) or PLY (.ply) file",
        )
        .kind(ErrorKind::Unsupported)),
    }
}

/// Reads a UTF-8 text file, with a useful error.
pub(crate) fn read_text(path: &Path) -> Result<String, FileError> {
    let bytes = std::fs::read(path).map_err(|e| read_error(path, &e))?;
    String::from_utf8(bytes).map_err(|e| {
        FileError::new(
            path,
            None,
            format!(
                "the file is not UTF-8 text (bad byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
            "save the file as UTF-8",
        )
        .kind(ErrorKind::Unreadable)
    })
}

fn read_error(path: &Path, e: &std::io::Error) -> FileError {
    let fix = match e.kind() {
        std::io::ErrorKind::NotFound => {
            "check the path; paths in a scene file are relative to the scene file"
        }
        std::io::ErrorKind::PermissionDenied => "make the file readable",
        _ => "check that the file exists and is readable",
    };
    FileError::new(path, None, format!("cannot read the file: {e}"), fix)
        .kind(ErrorKind::Unreadable)
}
