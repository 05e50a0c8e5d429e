//! Bytes to types and back: the TOML scene file, OBJ/MTL, PLY and glTF 2.0 meshes in;
//! PNG, PFM and OpenEXR images out; measured ambient samples (CSV) in. Every loader reports problems as a [`FileError`]
//! naming the file, the line where the format has lines, and the fix.

mod ambient_samples;
mod decimal;
mod exr;
mod gltf;
mod image_out;
mod load;
mod memory_mesh;
mod mesh_cache;
mod mesh_scene;
mod obj;
pub(crate) mod ply;
mod scene_file;
mod texture;

pub use self::exr::{ExrLayer, ExrPixels, encode_exr, write_exr};
pub use self::gltf::{
    GLTF_SHININESS_RANGE, GltfScene, load_gltf, material_from_metallic_roughness,
    specular_extension,
};
pub use crate::warning::{Warning, Warnings, printable};
pub use ambient_samples::{fit_ambient_file, load_ambient_samples, parse_ambient_samples};
pub use image_out::{
    ImageFormat, OutputError, OutputFile, Outputs, STALE_PARTIAL_AGE, aov_for_8bit, aov_path,
    encode_image, finite_for_file, png_bytes, read_png, remove_partial_files,
    remove_stale_partials, try_remove_partial_files, write_image,
};
pub use load::{DEFAULT_SCENE_NAME, Source, default_scene, load};
pub use memory_mesh::{MEMORY_MESH_PREFIX, MeshArrays};
pub use mesh_cache::MeshCache;
pub use mesh_scene::{
    FILL_LIGHT_INTENSITY, KEY_LIGHT_INTENSITY, MESH_CREASE_ANGLE_DEGREES, MESH_SCENE_AMBIENT,
    MESH_SCENE_BACKGROUND, MeshFile, default_lights, extension, is_mesh_path, load_mesh_file,
    load_mesh_scene, mesh_file_scene, mesh_scene, reframe,
};
pub use obj::load_obj;
pub use ply::{load_ply, load_ply_part};
pub use scene_file::{
    DEFAULT_SCENE, MAX_COEFFICIENT, MeshLoader, load_scene, load_scene_with_meshes,
    parse_program_scene, parse_scene, parse_scene_with_meshes, read_scene_from,
};
pub use texture::{MAX_TEXTURE_SIZE, decode_texture, load_texture};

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
    /// Valid, but loading it would need more memory than the process may
    /// hold (exit 1: a resource, not bad input).
    Memory,
}

impl ErrorKind {
    /// The kind's name in `--json-errors` output (docs/exit-codes.md).
    pub fn name(self) -> &'static str {
        match self {
            ErrorKind::Unreadable => "unreadable",
            ErrorKind::Malformed => "malformed",
            ErrorKind::Missing => "missing",
            ErrorKind::OutOfRange => "out-of-range",
            ErrorKind::Conflict => "conflict",
            ErrorKind::Undefined => "undefined",
            ErrorKind::Unsupported => "unsupported",
            ErrorKind::Memory => "memory",
        }
    }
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
    /// `FILE:LINE: message` and a `fix:` line. Control characters are escaped
    /// (a message may repeat a file's bytes, and an ESC sequence must not
    /// reach the terminal); `--json-errors` escapes them as JSON does.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", printable(&self.path.display().to_string()))?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
        }
        write!(f, ": {}", printable(&self.message))?;
        if !self.fix.is_empty() {
            write!(f, "\n  fix: {}", printable(&self.fix))?;
        }
        Ok(())
    }
}

impl From<&Warning> for FileError {
    /// The error that `--strict` makes of a warning: the same file, line and
    /// message, exit 2.
    fn from(w: &Warning) -> Self {
        FileError {
            path: w.path.clone(),
            line: w.line,
            kind: ErrorKind::Malformed,
            message: format!("{} (--strict: warnings are errors)", w.message),
            fix: format!(
                "repair the file, or leave out --strict and illume will go on: {}",
                w.action
            ),
        }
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
    /// Where the mesh's (0, 0, 0) lies in the file's coordinates: its
    /// positions are stored relative to it. The file's first vertex when
    /// that lies [`crate::math::FAR_FROM_ORIGIN`] or more from the file's
    /// origin (UTM coordinates: millions of metres), read in f64, so that
    /// such a file keeps its precision in f32; else (0, 0, 0).
    pub origin: glam::DVec3,
}

/// The warning for a mesh that f32 cannot hold faithfully where it lies
/// ([`crate::scene::Mesh::precision_loss`]), if it is one.
pub fn precision_warning(
    mesh: &crate::scene::Mesh,
    what: &str,
    path: &Path,
    line: Option<usize>,
) -> Option<Warning> {
    let (reach, step, edge) = mesh.precision_loss()?;
    Some(Warning {
        path: path.to_path_buf(),
        line,
        kind: "far-precision",
        message: format!(
            "{what} reaches {reach:.3e} from the scene's origin, where 32-bit floats step by \
             {step:.3e}, more than a thousandth of its typical edge ({edge:.3e}): its triangles \
             are drawn distorted"
        ),
        action: "rendered as it is; keep each mesh's parts near one another (a mesh file is \
                 stored relative to its first vertex, a scene relative to its eye)"
            .into(),
        more: 0,
    })
}

/// Loads a mesh file by its extension (`.obj`, `.ply`, `.gltf`, `.glb`),
/// computing missing normals with the given crease angle in degrees. With
/// `materials`, an OBJ's MTL files are read too, and a glTF file's materials
/// are kept (without, its parts have none). A glTF file's lights and cameras
/// are not part of a mesh: [`load_gltf`] returns them. What the file gets
/// wrong and illume repairs goes to `warnings` (SPEC §6).
pub fn load_mesh(
    path: &Path,
    crease_angle_degrees: f32,
    materials: bool,
    warnings: &Warnings,
) -> Result<Vec<MeshPart>, FileError> {
    crate::memory::check_load(path).map_err(|e| FileError {
        path: path.to_path_buf(),
        line: None,
        kind: ErrorKind::Memory,
        message: e.message,
        fix: "give the process more memory (--max-memory, ulimit -v, the job's memory request) \
              or load a smaller mesh (a decimated copy)"
            .into(),
    })?;
    let ext = mesh_scene::extension(path);
    match ext.as_str() {
        "obj" => {
            let reader = |mtl: &Path| read_text_lenient(mtl);
            obj::load_obj_file(
                path,
                crease_angle_degrees,
                materials.then_some(&reader as &obj::MtlReader),
                warnings,
            )
        }
        "ply" => {
            // The magic first: a large file that is not PLY (random bytes named
            // .ply) is refused after a few bytes, not after reading it whole.
            use std::io::Read;
            let mut file = std::fs::File::open(path).map_err(|e| read_error(path, &e))?;
            let mut bytes = Vec::new();
            (&mut file)
                .take(8)
                .read_to_end(&mut bytes)
                .map_err(|e| read_error(path, &e))?;
            let magic = bytes.strip_prefix(UTF8_BOM).unwrap_or(&bytes);
            if !(magic.starts_with(b"ply\n") || magic.starts_with(b"ply\r")) {
                return Err(FileError::new(
                    path,
                    Some(1),
                    "the file does not start with 'ply'",
                    "give a PLY file (its first line is 'ply')",
                ));
            }
            let bytes = read_rest(&file, bytes).map_err(|e| read_error(path, &e))?;
            let (mesh, origin) =
                ply::load_ply_file_bytes(bytes, path, crease_angle_degrees, warnings)?;
            Ok(vec![MeshPart {
                name: path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                mesh,
                material: None,
                origin,
            }])
        }
        "gltf" | "glb" => {
            let mut parts = load_gltf(path, crease_angle_degrees, warnings)?.parts;
            if !materials {
                parts.iter_mut().for_each(|p| p.material = None);
            }
            Ok(parts)
        }
        _ => Err(FileError::new(
            path,
            None,
            format!("unknown mesh format '.{ext}'"),
            "use a Wavefront OBJ (.obj), PLY (.ply) or glTF 2.0 (.gltf, .glb) file",
        )
        .kind(ErrorKind::Unsupported)),
    }
}

/// `head`, the bytes of `file` read so far, and the rest of the file after
/// them. A large file is read in pieces by every thread at once (on Unix:
/// positioned reads into one buffer, whose pages each reader touches first),
/// which halves the time of a file in the page cache on two cores; then
/// whatever the file grew by while it was read is appended, as
/// `read_to_end` would. A file that shrinks meanwhile is read again from
/// `head` on, in one piece.
fn read_rest(file: &std::fs::File, mut head: Vec<u8>) -> std::io::Result<Vec<u8>> {
    use std::io::{Read, Seek, SeekFrom};
    /// Bytes per piece, and the least file read in pieces.
    const PIECE: usize = 4 << 20;
    let from = head.len();
    let size = file.metadata().map_or(0, |m| m.len()) as usize;
    #[cfg(unix)]
    if size >= from + 4 * PIECE {
        use rayon::prelude::*;
        use std::os::unix::fs::FileExt;
        // (Zeroed by the allocator, untouched until a piece is read into it.)
        let mut bytes = vec![0u8; size];
        bytes[..from].copy_from_slice(&head);
        let read = bytes[from..]
            .par_chunks_mut(PIECE)
            .enumerate()
            .try_for_each(|(i, piece)| file.read_exact_at(piece, (from + i * PIECE) as u64));
        match read {
            Ok(()) => {
                let mut file = file;
                file.seek(SeekFrom::Start(size as u64))?;
                file.read_to_end(&mut bytes)?;
                return Ok(bytes);
            }
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => {}
            Err(e) => return Err(e),
        }
    }
    let mut file = file;
    file.seek(SeekFrom::Start(from as u64))?;
    file.read_to_end(&mut head)?;
    Ok(head)
}

/// Reads a UTF-8 text file, with a useful error; a byte-order mark at the
/// start is dropped.
pub fn read_text(path: &Path) -> Result<String, FileError> {
    let bytes = std::fs::read(path).map_err(|e| read_error(path, &e))?;
    text_from_bytes(bytes, path)
}

/// UTF-8 text from `bytes`, without a leading byte-order mark.
pub(crate) fn text_from_bytes(mut bytes: Vec<u8>, path: &Path) -> Result<String, FileError> {
    if bytes.starts_with(UTF8_BOM) {
        bytes.drain(..UTF8_BOM.len());
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        FileError::new(
            path,
            Some(line),
            format!("the file is not UTF-8 text (bad byte at offset {at})"),
            "save the file as UTF-8",
        )
        .kind(ErrorKind::Unreadable)
    })
}

const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Text from `bytes` for formats whose non-ASCII bytes only ever sit in
/// comments and names (OBJ, MTL): valid UTF-8 is kept, and each byte that is
/// not is read as Latin-1 (one character per byte, so that two different
/// names stay different); a leading byte-order mark is dropped.
pub(crate) fn text_from_bytes_lenient(bytes: &[u8]) -> String {
    let mut rest = bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes);
    let mut text = String::with_capacity(rest.len());
    loop {
        match std::str::from_utf8(rest) {
            Ok(valid) => {
                text.push_str(valid);
                return text;
            }
            Err(e) => {
                let (valid, after) = rest.split_at(e.valid_up_to());
                text.push_str(std::str::from_utf8(valid).unwrap_or_default());
                let bad = e.error_len().unwrap_or(after.len());
                text.extend(after[..bad].iter().map(|&b| char::from(b)));
                rest = &after[bad..];
            }
        }
    }
}

/// Reads an OBJ or MTL file as [`text_from_bytes_lenient`] does.
fn read_text_lenient(path: &Path) -> Result<String, FileError> {
    let bytes = std::fs::read(path).map_err(|e| read_error(path, &e))?;
    Ok(text_from_bytes_lenient(&bytes))
}

fn read_error(path: &Path, e: &std::io::Error) -> FileError {
    if path.is_dir() {
        return FileError::new(
            path,
            None,
            "this is a folder, not a file",
            "name the file inside it",
        )
        .kind(ErrorKind::Unreadable);
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, bytes: &[u8]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("illume-bom-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    const BOM: &str = "\u{feff}";

    #[test]
    fn a_large_file_read_in_parallel_pieces_is_the_file() {
        use std::io::Read;
        // 17 MiB and a few bytes: pieces of 4 MiB and a short last one.
        let bytes: Vec<u8> = (0..(17usize << 20) + 13)
            .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
            .collect();
        let path = temp("pieces.bin", &bytes);
        for head in [0, 8, 4099] {
            let mut file = std::fs::File::open(&path).unwrap();
            let mut start = Vec::new();
            (&mut file).take(head).read_to_end(&mut start).unwrap();
            let read = read_rest(&file, start).unwrap();
            assert!(read == bytes, "head of {head} bytes");
        }
        // A small file takes the one-piece path.
        let small = temp("small.bin", &bytes[..1000]);
        let file = std::fs::File::open(&small).unwrap();
        assert_eq!(read_rest(&file, Vec::new()).unwrap(), &bytes[..1000]);
        std::fs::remove_file(path).unwrap();
    }

    #[test]
    fn a_byte_order_mark_is_accepted_in_every_text_format() {
        // OBJ: the first line is a vertex, which must not be dropped.
        let obj = temp(
            "bom.obj",
            format!("{BOM}v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n").as_bytes(),
        );
        let parts = load_mesh(&obj, 60.0, false, &Warnings::new()).unwrap();
        assert_eq!(parts[0].mesh.triangles.len(), 1);
        // MTL through an OBJ.
        temp("bom.mtl", format!("{BOM}newmtl red\nKd 1 0 0\n").as_bytes());
        let obj = temp(
            "bom-mtl.obj",
            b"mtllib bom.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n",
        );
        let parts = load_mesh(&obj, 60.0, true, &Warnings::new()).unwrap();
        assert_eq!(parts[0].material.as_ref().unwrap().kd.x, 1.0);
        // PLY.
        let ply = temp(
            "bom.ply",
            format!("{BOM}ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes(),
        );
        assert_eq!(
            load_mesh(&ply, 60.0, false, &Warnings::new()).unwrap()[0]
                .mesh
                .triangles
                .len(),
            1
        );
        // TOML scene.
        let scene = temp(
            "bom.toml",
            format!("{BOM}[image]\r\nwidth = 7\r\n").as_bytes(),
        );
        assert_eq!(load_scene(&scene).unwrap().image.width, 7);
        // CSV samples.
        let csv = temp(
            "bom.csv",
            format!("{BOM}x,y,z,r,g,b\n0,0,0,1,1,1\n").as_bytes(),
        );
        assert_eq!(load_ambient_samples(&csv).unwrap().len(), 1);
    }

    #[test]
    fn latin1_bytes_in_obj_comments_and_names_are_harmless() {
        // 0xE9 is 'é' in Latin-1 and not valid UTF-8.
        temp("latin1.mtl", b"# caf\xE9\nnewmtl caf\xE9\nKd 0 1 0\n");
        let obj = temp(
            "latin1.obj",
            b"# mod\xE8le export\xE9\nmtllib latin1.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl caf\xE9\nf 1 2 3\n",
        );
        let parts = load_mesh(&obj, 60.0, true, &Warnings::new()).unwrap();
        assert_eq!(parts[0].name, "café");
        assert_eq!(parts[0].material.as_ref().unwrap().kd.y, 1.0);
        // A bad byte where a number must be is still an error, with its line.
        let obj = temp("latin1-bad.obj", b"v 0 0 0\nv 1 \xE9 0\n");
        let e = load_mesh(&obj, 60.0, false, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
        // Scene files stay strict UTF-8 (TOML requires it), with the line.
        let scene = temp("latin1.toml", b"[image]\n# caf\xE9\nwidth = 7\n");
        let e = load_scene(&scene).unwrap_err();
        assert_eq!((e.kind, e.line), (ErrorKind::Unreadable, Some(2)), "{e}");
    }
}
