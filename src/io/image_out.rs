//! Writing films: 8-bit PNG (the direct mapping or sRGB), PFM and OpenEXR
//! (linear, unclamped floats; EXR in [`super::exr`]). A file is written whole or not at all: the bytes go to
//! a temporary file beside the target, which is renamed over it only once
//! complete.

use crate::film::{Encoding, Film};
use crate::math::Rgb;
use crate::scene::Aov;
use std::io::Write;
use std::path::{Path, PathBuf};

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
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "png" => Some(ImageFormat::Png),
            "pfm" => Some(ImageFormat::Pfm),
            "exr" => Some(ImageFormat::Exr),
            _ => None,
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
    let bytes = match format {
        ImageFormat::Png => encode_png(film, encoding)?,
        ImageFormat::Pfm => encode_pfm(film),
        ImageFormat::Exr => super::exr::encode_exr(&[super::ExrLayer {
            name: "",
            pixels: super::ExrPixels::Rgb(film),
        }])?,
    };
    write_atomically(path, &bytes)
}

/// Writes `bytes` to a temporary file beside `path`, then renames it over
/// `path`; on any error the temporary file is removed.
pub(super) fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = temporary_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.partial", std::process::id()))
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

fn encode_pfm(film: &Film) -> Vec<u8> {
    // PFM stores rows bottom to top; a negative scale means little-endian.
    let mut out = format!("PF\n{} {}\n-1.0\n", film.width, film.height).into_bytes();
    for y in (0..film.height).rev() {
        for x in 0..film.width {
            for c in film.get(x, y).to_array() {
                out.extend(c.to_le_bytes());
            }
        }
    }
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
