//! Writing films: 8-bit PNG (the direct mapping or sRGB), PFM and OpenEXR
//! (linear, unclamped floats; EXR in [`super::exr`]). A file is written whole or not at all: the bytes go to
//! a temporary file beside the target, which is renamed over it only once
//! complete.

use crate::film::{Encoding, Film};
use crate::math::Rgb;
use crate::scene::Aov;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The kind of image file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    /// 8-bit RGB PNG.
    Png,
    /// Portable float map: 32-bit linear RGB, unclamped (HDR).
    Pfm,
    /// OpenEXR: 32-bit linear RGB, unclamped (HDR), channels `R`, `G`, `B`.
    Exr,
}

impl ImageFormat {
    /// The format an output path asks for by its extension, if known.
    pub fn from_path(path: &Path) -> Option<ImageFormat> {
        use crate::Choice as _;
        ImageFormat::from_name(&path.extension()?.to_str()?.to_ascii_lowercase())
    }
}

impl crate::Choice for ImageFormat {
    const ALL: &'static [Self] = &[ImageFormat::Png, ImageFormat::Pfm, ImageFormat::Exr];
    /// The name, which is also the file extension.
    fn name(self) -> &'static str {
        match self {
            ImageFormat::Png => "png",
            ImageFormat::Pfm => "pfm",
            ImageFormat::Exr => "exr",
        }
    }
    fn help(self) -> &'static str {
        match self {
            ImageFormat::Png => "8-bit PNG",
            ImageFormat::Pfm => "Portable float map (linear, unclamped)",
            ImageFormat::Exr => "OpenEXR (linear, unclamped)",
        }
    }
}

/// The path of term image `aov` beside the image at `path`: `OUT.TERM.EXT`
/// for `OUT.EXT` (SPEC §4), e.g. `out.ambient.png` beside `out.png`.
pub fn aov_path(path: &Path, aov: Aov) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{}.{}", aov.name(), ext.to_string_lossy()),
        None => format!("{stem}.{}", aov.name()),
    };
    path.with_file_name(name)
}

/// A term image made readable in 8 bits: normals as `(N + 1)/2`, depth as
/// `z_o / far`, object ids as their number (code = id + 1, 0 the
/// background); every other term as it is (the direct mapping, so 0.5 → 128).
/// HDR formats keep the raw values instead.
pub fn aov_for_8bit(aov: Aov, film: &Film, far: f32) -> Film {
    let map = |v: Rgb| match aov {
        Aov::Normal => (v + Rgb::ONE) * 0.5,
        Aov::Depth => v / far,
        Aov::ObjectId => v / 255.0,
        _ => v,
    };
    Film {
        width: film.width,
        height: film.height,
        pixels: film.pixels.iter().map(|&v| map(v)).collect(),
    }
}

/// Writes `film` to `path` atomically.
pub fn write_image(
    film: &Film,
    path: &Path,
    format: ImageFormat,
    encoding: Encoding,
) -> std::io::Result<()> {
    OutputFile::create(path)?.write_image(film, format, encoding)
}

/// The files being written now (their temporary names), so that a signal
/// handler can remove them: see [`remove_partial_files`].
static PARTIAL_FILES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn partial_files() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the lock was held leaves the list as it was: still usable.
    PARTIAL_FILES.lock().unwrap_or_else(|p| p.into_inner())
}

/// Removes every temporary output file of this process that is not yet
/// complete, and keeps any more from being renamed into place: the lock is
/// held until the process ends. Meant for a SIGINT/SIGTERM handler, which
/// calls it and then exits (SPEC §5: an interrupted render leaves no partial
/// file).
pub fn remove_partial_files() -> impl Drop {
    let guard = partial_files();
    for tmp in guard.iter() {
        let _ = std::fs::remove_file(tmp);
    }
    guard
}

/// [`remove_partial_files`] for a process that is out of memory: does
/// nothing (and returns `None`) if another thread holds the list, which
/// waiting for could deadlock. Allocates nothing for paths shorter than
/// 384 bytes (the standard library converts those on the stack).
pub fn try_remove_partial_files() -> Option<impl Drop> {
    let guard = match PARTIAL_FILES.try_lock() {
        Ok(g) => g,
        Err(std::sync::TryLockError::Poisoned(p)) => p.into_inner(),
        Err(std::sync::TryLockError::WouldBlock) => return None,
    };
    for tmp in guard.iter() {
        let _ = std::fs::remove_file(tmp);
    }
    Some(guard)
}

/// An output image being written: a temporary file `.NAME.PID.partial`
/// beside the target, created up front (so that an unwritable output is
/// found before a long render), renamed over the target only once complete.
///
/// # Guarantees
///
/// The target is either left untouched or replaced by the complete file.
/// The temporary file is removed on any error, when the `OutputFile` is
/// dropped unwritten, and by [`remove_partial_files`].
#[derive(Debug)]
pub struct OutputFile {
    target: PathBuf,
    tmp: PathBuf,
    file: Option<std::fs::File>,
}

impl OutputFile {
    /// Creates the temporary file beside `path`. Fails, before any work is
    /// done, if `path` is a folder or its folder is missing or not writable.
    pub fn create(path: &Path) -> std::io::Result<OutputFile> {
        if path.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "it is a folder",
            ));
        }
        let tmp = temporary_path(path);
        let mut list = partial_files();
        let file = std::fs::File::create(&tmp)?;
        list.push(tmp.clone());
        Ok(OutputFile {
            target: path.to_path_buf(),
            tmp,
            file: Some(file),
        })
    }

    /// The file this will become.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// The temporary file, `.NAME.PID.partial` beside the target.
    pub fn temporary_path(&self) -> &Path {
        &self.tmp
    }

    /// Encodes `film` into the file and renames it into place.
    pub fn write_image(
        self,
        film: &Film,
        format: ImageFormat,
        encoding: Encoding,
    ) -> std::io::Result<()> {
        if format == ImageFormat::Exr {
            // Block by block, not the whole encoded file in memory.
            return self.write_exr(&[super::ExrLayer {
                name: "",
                pixels: super::ExrPixels::Rgb(film),
            }]);
        }
        self.write_with(|w| encode_image(film, format, encoding, w))
    }

    /// Writes `layers` as one OpenEXR file, block by block, and renames it
    /// into place.
    pub fn write_exr(self, layers: &[super::ExrLayer]) -> std::io::Result<()> {
        self.write_seekable(|w| super::exr::encode_exr_to(layers, w))
    }

    /// Lets `write` fill the file (buffered), then syncs it and renames it
    /// over the target; on any error the temporary file is removed.
    pub fn write_with(
        self,
        write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        self.write_seekable(|w| write(w))
    }

    /// [`OutputFile::write_with`] for an encoder that seeks back (OpenEXR's
    /// offset table).
    fn write_seekable(
        mut self,
        write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let file = self.file.take().expect("an OutputFile is written once");
        let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
        write(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        // Under the lock, so that a signal handler either sees the file
        // still partial (and removes it) or not at all.
        let mut list = partial_files();
        std::fs::rename(&self.tmp, &self.target)?;
        list.retain(|p| *p != self.tmp);
        self.tmp = PathBuf::new();
        Ok(())
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if self.tmp.as_os_str().is_empty() {
            return;
        }
        self.file = None;
        let mut list = partial_files();
        let _ = std::fs::remove_file(&self.tmp);
        list.retain(|p| *p != self.tmp);
    }
}

/// Why an output file cannot be written: the file, the error, and what to
/// do about it ([`OutputError::fix`]).
#[derive(Debug, thiserror::Error)]
#[error("{}", self.message())]
pub struct OutputError {
    /// The file that could not be created or written.
    pub path: PathBuf,
    /// What the system said.
    #[source]
    pub source: std::io::Error,
}

impl OutputError {
    fn folder(&self) -> String {
        match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.display().to_string(),
            _ => ".".to_string(),
        }
    }

    /// What went wrong, in a sentence that names the file or its folder.
    pub fn message(&self) -> String {
        use std::io::ErrorKind as K;
        let (path, e) = (self.path.display(), &self.source);
        match e.kind() {
            K::IsADirectory => format!("the output '{path}' is a folder"),
            K::NotFound => format!("the output folder '{}' does not exist", self.folder()),
            K::PermissionDenied | K::ReadOnlyFilesystem => {
                format!(
                    "cannot create '{path}' in the folder '{}': {e}",
                    self.folder()
                )
            }
            _ => format!("cannot write '{path}': {e}"),
        }
    }

    /// What to do about it.
    pub fn fix(&self) -> String {
        use std::io::ErrorKind as K;
        match self.source.kind() {
            K::IsADirectory => format!("name an image file, e.g. -o {}", self.path.join("out.png").display()),
            K::NotFound => {
                let dir = self.folder();
                format!("create it (mkdir -p {dir}), or write the image elsewhere with -o")
            }
            K::PermissionDenied | K::ReadOnlyFilesystem => {
                "write the image to a folder you may write to (-o), or change the folder's permissions".to_string()
            }
            _ => "check the path and the free space".to_string(),
        }
    }
}

/// The files of one render: the image and its term images, created (as
/// temporary files) before the render starts, so that a path that cannot be
/// written fails before any work, and written whole after it (SPEC §4): one
/// file a term image beside the image (`OUT.TERM.EXT`), or for OpenEXR one
/// file with a layer each (depth, depth cue and object id as one channel).
///
/// ```
/// # let dir = std::env::temp_dir().join(format!("illume-outputs-doc-{}", std::process::id()));
/// # std::fs::create_dir_all(&dir).unwrap();
/// use illume::io::{ImageFormat, Outputs};
/// let mut scene = illume::io::default_scene().unwrap();
/// (scene.image.width, scene.image.height) = (32, 18);
/// scene.render.aovs = vec![illume::scene::Aov::Diffuse];
/// let path = dir.join("out.png");
/// let outputs = Outputs::create(&path, ImageFormat::Png)?.with_terms(&scene.render.aovs)?;
/// let output = illume::render(&scene, &illume::NoProgress);
/// outputs.write(&output, &scene)?;
/// assert!(path.is_file() && dir.join("out.diffuse.png").is_file());
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok::<(), illume::io::OutputError>(())
/// ```
#[derive(Debug)]
pub struct Outputs {
    main: OutputFile,
    format: ImageFormat,
    terms: Vec<(Aov, OutputFile)>,
}

impl Outputs {
    /// Creates the image's temporary file, `path` in `format`.
    pub fn create(path: &Path, format: ImageFormat) -> Result<Outputs, OutputError> {
        let main = OutputFile::create(path).map_err(|source| OutputError {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(Outputs {
            main,
            format,
            terms: Vec::new(),
        })
    }

    /// Creates the files of term images `aovs` beside the image (none for
    /// OpenEXR, whose layers go into the image's file).
    pub fn with_terms(mut self, aovs: &[Aov]) -> Result<Outputs, OutputError> {
        if self.format == ImageFormat::Exr {
            return Ok(self);
        }
        for &aov in aovs {
            let path = aov_path(self.main.path(), aov);
            let file = OutputFile::create(&path).map_err(|source| OutputError { path, source })?;
            self.terms.push((aov, file));
        }
        Ok(self)
    }

    /// How many files beside the image will be written.
    pub fn beside(&self) -> usize {
        self.terms.len()
    }

    /// Writes `output` — the image in the scene's encoding, and each term
    /// image the files were made for (linear; for 8-bit PNG as
    /// [`aov_for_8bit`] maps it) — and renames every file into place.
    pub fn write(
        self,
        output: &crate::RenderOutput,
        scene: &crate::Scene,
    ) -> Result<(), OutputError> {
        let error = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputError { path, source }
        };
        let path = self.main.path().to_path_buf();
        if self.format == ImageFormat::Exr && !output.aovs.is_empty() {
            let mut layers = vec![super::ExrLayer {
                name: "",
                pixels: super::ExrPixels::Rgb(&output.film),
            }];
            for (aov, film) in &output.aovs {
                let pixels = match aov.channels() {
                    1 => super::ExrPixels::Grey(film),
                    _ => super::ExrPixels::Rgb(film),
                };
                layers.push(super::ExrLayer {
                    name: aov.name(),
                    pixels,
                });
            }
            return self.main.write_exr(&layers).map_err(error(&path));
        }
        self.main
            .write_image(&output.film, self.format, scene.image.encoding)
            .map_err(error(&path))?;
        for (aov, file) in self.terms {
            let path = file.path().to_path_buf();
            let Some((_, film)) = output.aovs.iter().find(|(a, _)| *a == aov) else {
                let source =
                    std::io::Error::other(format!("the render made no {} term image", aov.name()));
                return Err(OutputError { path, source });
            };
            let written = match self.format {
                ImageFormat::Png => file.write_image(
                    &aov_for_8bit(aov, film, scene.camera.far),
                    self.format,
                    Encoding::Linear,
                ),
                _ => file.write_image(film, self.format, Encoding::Linear),
            };
            written.map_err(error(&path))?;
        }
        Ok(())
    }
}

/// `.NAME.PID.partial` beside the target, with the host's name when it has
/// one (`.NAME.HOST.PID.partial`): batch shards on several machines share an
/// output folder, and two of them may run under the same process id.
fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let host = host_name();
    let pid = std::process::id();
    if host.is_empty() {
        path.with_file_name(format!(".{name}.{pid}.partial"))
    } else {
        path.with_file_name(format!(".{name}.{host}.{pid}.partial"))
    }
}

/// This machine's name as temporary files carry it (letters, digits, `-`).
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|h| {
            h.trim()
                .chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
                .collect::<String>()
        })
        .unwrap_or_default()
}

/// A temporary file of another host is taken for abandoned after this long
/// (its process cannot be asked about): longer than any render of a batch job.
pub const STALE_PARTIAL_AGE: std::time::Duration = std::time::Duration::from_secs(24 * 3600);

/// Removes the temporary files (`.NAME[.HOST].PID.partial`) that a killed
/// process left beside `target`: those of this host whose process is gone,
/// and those of any host older than [`STALE_PARTIAL_AGE`]. A running
/// process's own file is never touched. Returns the files removed.
pub fn remove_stale_partials(target: &Path) -> Vec<PathBuf> {
    let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return Vec::new();
    };
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let prefix = format!(".{name}.");
    let host = host_name();
    let mut removed = Vec::new();
    for entry in entries.flatten() {
        let file = entry.file_name().to_string_lossy().into_owned();
        let Some(middle) = file
            .strip_prefix(&prefix)
            .and_then(|r| r.strip_suffix(".partial"))
        else {
            continue;
        };
        // HOST.PID or PID (a host has no dots: see `host_name`).
        let (their_host, pid) = match middle.rsplit_once('.') {
            Some((h, p)) => (h, p),
            None => ("", middle),
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        let same_host = their_host == host || their_host.is_empty();
        let gone =
            same_host && pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists();
        let old = entry
            .metadata()
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| t.elapsed().ok())
            .is_some_and(|age| age > STALE_PARTIAL_AGE);
        if (gone || (old && pid != std::process::id()))
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed.push(entry.path());
        }
    }
    removed
}

/// Encodes `film` as `format` into `out` (also standard output, `-o -`).
pub fn encode_image(
    film: &Film,
    format: ImageFormat,
    encoding: Encoding,
    out: &mut dyn Write,
) -> std::io::Result<()> {
    match format {
        ImageFormat::Png => out.write_all(&encode_png(film, encoding)?),
        ImageFormat::Pfm => write_pfm(film, out),
        ImageFormat::Exr => out.write_all(&super::exr::encode_exr(&[super::ExrLayer {
            name: "",
            pixels: super::ExrPixels::Rgb(film),
        }])?),
    }
}

/// The 8-bit PNG file [`write_image`] writes, as bytes (for `illume serve`).
pub fn png_bytes(film: &Film, encoding: Encoding) -> std::io::Result<Vec<u8>> {
    encode_png(film, encoding)
}

fn encode_png(film: &Film, encoding: Encoding) -> std::io::Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, film.width, film.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        if encoding == Encoding::Srgb {
            encoder.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        }
        let mut writer = encoder.write_header().map_err(std::io::Error::other)?;
        writer
            .write_image_data(&film.to_rgb8(encoding))
            .map_err(std::io::Error::other)?;
    }
    Ok(out)
}

/// A linear value as HDR files store it: clamped to ±`f32::MAX`, so that a
/// huge but finite intensity (whose sum overflowed to infinity) is written as
/// the largest finite float, never as inf, which many readers reject.
pub fn finite_for_file(v: f32) -> f32 {
    v.clamp(-f32::MAX, f32::MAX)
}

/// Writes `film` as PFM, row by row (a large image streams to the file).
fn write_pfm(film: &Film, out: &mut dyn Write) -> std::io::Result<()> {
    // PFM stores rows bottom to top; a negative scale means little-endian.
    write!(out, "PF\n{} {}\n-1.0\n", film.width, film.height)?;
    let mut row = Vec::with_capacity(film.width as usize * 12);
    for y in (0..film.height).rev() {
        row.clear();
        for x in 0..film.width {
            for c in film.get(x, y).to_array() {
                row.extend(finite_for_file(c).to_le_bytes());
            }
        }
        out.write_all(&row)?;
    }
    Ok(())
}

#[cfg(test)]
fn encode_pfm(film: &Film) -> Vec<u8> {
    let mut out = Vec::new();
    write_pfm(film, &mut out).expect("writing to memory");
    out
}

/// Reads an 8-bit RGB or RGBA PNG into `(width, height, rgb bytes)`; for tests and tools.
pub fn read_png(path: &Path) -> std::io::Result<(u32, u32, Vec<u8>)> {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path)?));
    let mut reader = decoder.read_info().map_err(std::io::Error::other)?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut buf).map_err(std::io::Error::other)?;
    let data = &buf[..info.buffer_size()];
    let rgb = match info.color_type {
        png::ColorType::Rgb => data.to_vec(),
        png::ColorType::Rgba => data.chunks(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        other => {
            return Err(std::io::Error::other(format!(
                "unsupported PNG colour type {other:?}"
            )));
        }
    };
    Ok((info.width, info.height, rgb))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pfm_keeps_unclamped_values_bottom_row_first() {
        let mut film = Film::new(2, 2, Rgb::ZERO);
        film.pixels[0] = Rgb::new(3.5, -0.25, 0.5); // top-left
        let bytes = encode_pfm(&film);
        let header = b"PF\n2 2\n-1.0\n";
        assert_eq!(&bytes[..header.len()], header);
        // The top row is stored last: pixel (0, 0) starts the second stored row.
        let at = header.len() + 2 * 12;
        let value =
            |k: usize| f32::from_le_bytes(bytes[at + 4 * k..at + 4 * k + 4].try_into().unwrap());
        assert_eq!((value(0), value(1), value(2)), (3.5, -0.25, 0.5));
    }

    #[test]
    fn hdr_files_hold_no_infinity() {
        let mut film = Film::new(2, 1, Rgb::ZERO);
        film.pixels[0] = Rgb::new(f32::INFINITY, f32::NEG_INFINITY, 3.0e38);
        let bytes = encode_pfm(&film);
        let header = b"PF\n2 1\n-1.0\n".len();
        let value = |k: usize| {
            f32::from_le_bytes(
                bytes[header + 4 * k..header + 4 * k + 4]
                    .try_into()
                    .unwrap(),
            )
        };
        assert_eq!(
            (value(0), value(1), value(2)),
            (f32::MAX, -f32::MAX, 3.0e38)
        );
    }

    #[test]
    fn aov_files_sit_beside_the_image() {
        assert_eq!(
            aov_path(Path::new("dir/out.png"), Aov::Ambient),
            Path::new("dir/out.ambient.png")
        );
        assert_eq!(
            aov_path(Path::new("out.pfm"), Aov::ObjectId),
            Path::new("out.object-id.pfm")
        );
        let film = Film::new(1, 1, Rgb::new(-1.0, 0.0, 1.0));
        assert_eq!(
            aov_for_8bit(Aov::Normal, &film, 10.0).pixels[0],
            Rgb::new(0.0, 0.5, 1.0)
        );
        let depth = Film::new(1, 1, Rgb::splat(5.0));
        assert_eq!(
            aov_for_8bit(Aov::Depth, &depth, 10.0).pixels[0],
            Rgb::splat(0.5)
        );
    }

    #[test]
    fn png_round_trips_and_no_partial_file_is_left() {
        let dir = std::env::temp_dir().join(format!("illume-png-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let film = Film::new(3, 2, Rgb::new(0.5, 0.0, 1.0));
        let path = dir.join("a.png");
        write_image(&film, &path, ImageFormat::Png, Encoding::Linear).unwrap();
        let (w, h, rgb) = read_png(&path).unwrap();
        assert_eq!((w, h), (3, 2));
        assert_eq!(&rgb[..3], &[128, 0, 255]);
        // Writing into a missing folder fails and leaves nothing behind.
        assert!(
            write_image(
                &film,
                &dir.join("missing/b.png"),
                ImageFormat::Png,
                Encoding::Linear
            )
            .is_err()
        );
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
