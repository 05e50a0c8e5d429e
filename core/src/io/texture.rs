//! Texture images in: PNG (the `png` crate) and JPEG (`zune-jpeg`), decoded
//! from sRGB to linear, each file read once while any material still uses it.

use super::{ErrorKind, FileError};
use crate::math::Rgb;
use crate::scene::{Texture, srgb_to_linear};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};
use std::time::SystemTime;

/// The largest texture side accepted, in texels.
pub const MAX_TEXTURE_SIZE: u32 = 16384;

type Key = (PathBuf, Option<SystemTime>, u64);

/// Textures already decoded, by file (and its modification time and size,
/// so an edited file is read again).
static CACHE: Mutex<Option<HashMap<Key, Weak<Texture>>>> = Mutex::new(None);

/// Reads the colour texture at `path` (sRGB-encoded, as colour textures are:
/// SPEC §1) into linear texels. A file already loaded and still in use is
/// shared, not read again. Grey images become grey RGB; alpha is ignored.
pub fn load_texture(path: &Path) -> Result<Arc<Texture>, FileError> {
    let meta = std::fs::metadata(path).map_err(|e| {
        FileError::new(
            path,
            None,
            format!("cannot read the texture: {e}"),
            "check the texture's file name; it is relative to the file that names it",
        )
        .kind(ErrorKind::Unreadable)
    })?;
    if meta.is_dir() {
        return Err(FileError::new(
            path,
            None,
            "the texture is a folder, not an image",
            "name a PNG or JPEG file",
        )
        .kind(ErrorKind::Unreadable));
    }
    let key = (
        std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        meta.modified().ok(),
        meta.len(),
    );
    if let Some(t) = CACHE
        .lock()
        .ok()
        .and_then(|c| c.as_ref().and_then(|m| m.get(&key)).and_then(Weak::upgrade))
    {
        return Ok(t);
    }
    let bytes = std::fs::read(path).map_err(|e| {
        FileError::new(
            path,
            None,
            format!("cannot read the texture: {e}"),
            "check the file",
        )
        .kind(ErrorKind::Unreadable)
    })?;
    let texture = Arc::new(decode_texture(&bytes, path)?);
    if let Ok(mut c) = CACHE.lock() {
        let map = c.get_or_insert_with(HashMap::new);
        map.retain(|_, w| w.strong_count() > 0);
        map.insert(key, Arc::downgrade(&texture));
    }
    Ok(texture)
}

/// Decodes PNG or JPEG bytes (`path` names them in messages) into a linear texture.
pub fn decode_texture(bytes: &[u8], path: &Path) -> Result<Texture, FileError> {
    let undecodable = |e: String| {
        FileError::new(
            path,
            None,
            format!("cannot decode the texture: {e}"),
            format!(
                "re-export it as an 8-bit PNG or JPEG of at most {MAX_TEXTURE_SIZE}×{MAX_TEXTURE_SIZE} texels"
            ),
        )
    };
    let texels = if bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        decode_png(bytes).map_err(undecodable)?
    } else if bytes.starts_with(&[0xff, 0xd8, 0xff]) {
        decode_jpeg(bytes).map_err(undecodable)?
    } else {
        let (message, fix) = match other_image_format(bytes) {
            Some(name) => (
                format!("{name} textures are not supported"),
                "convert it to PNG or JPEG",
            ),
            None => (
                "the texture is not a PNG or JPEG image".to_string(),
                "convert it to PNG or JPEG",
            ),
        };
        return Err(FileError::new(path, None, message, fix).kind(ErrorKind::Unsupported));
    };
    let (width, height, texels) = texels;
    Ok(Texture::new(width, height, texels))
}

/// The image formats a texture might be in that illume does not read, by
/// their signatures, to name in the refusal.
fn other_image_format(bytes: &[u8]) -> Option<&'static str> {
    let signatures: [(&[u8], &str); 7] = [
        (b"GIF8", "GIF"),
        (b"BM", "BMP"),
        (b"II*\0", "TIFF"),
        (b"MM\0*", "TIFF"),
        (b"#?RADIANCE", "Radiance HDR"),
        (b"\x76\x2f\x31\x01", "OpenEXR"),
        (b"DDS ", "DDS"),
    ];
    if bytes.len() >= 12 && &bytes[..4] == b"RIFF" && &bytes[8..12] == b"WEBP" {
        return Some("WebP");
    }
    if bytes.len() >= 12 && &bytes[4..8] == b"ftyp" {
        return Some("AVIF/HEIF");
    }
    if bytes.starts_with(&[0xab, b'K', b'T', b'X']) {
        return Some("KTX");
    }
    signatures
        .iter()
        .find(|(magic, _)| bytes.starts_with(magic))
        .map(|(_, name)| *name)
}

/// The 256 sRGB codes as linear values.
fn srgb_table() -> [f32; 256] {
    std::array::from_fn(|c| srgb_to_linear(c as f32 / 255.0))
}

type Decoded = (u32, u32, Vec<Rgb>);

/// A PNG of any colour type and depth: palettes and low depths expanded,
/// grey replicated, alpha dropped, 16-bit channels decoded from sRGB at
/// full precision.
fn decode_png(bytes: &[u8]) -> Result<Decoded, String> {
    let mut decoder =
        png::Decoder::new_with_limits(std::io::Cursor::new(bytes), png::Limits { bytes: 2 << 30 });
    decoder.set_transformations(png::Transformations::EXPAND);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let (width, height) = (reader.info().width, reader.info().height);
    if width > MAX_TEXTURE_SIZE || height > MAX_TEXTURE_SIZE {
        return Err(format!("it is {width}×{height} texels"));
    }
    let mut buf = vec![0; reader.output_buffer_size().ok_or("it is too large")?];
    let frame = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let data = &buf[..frame.buffer_size()];
    let channels = frame.color_type.samples();
    let texels = match frame.bit_depth {
        png::BitDepth::Sixteen => data
            .chunks_exact(2 * channels)
            .map(|p| {
                let c = |k: usize| {
                    srgb_to_linear(u16::from_be_bytes([p[2 * k], p[2 * k + 1]]) as f32 / 65535.0)
                };
                match channels {
                    1 | 2 => Rgb::splat(c(0)),
                    _ => Rgb::new(c(0), c(1), c(2)),
                }
            })
            .collect(),
        _ => {
            let table = srgb_table();
            data.chunks_exact(channels)
                .map(|p| match channels {
                    1 | 2 => Rgb::splat(table[p[0] as usize]),
                    _ => Rgb::new(
                        table[p[0] as usize],
                        table[p[1] as usize],
                        table[p[2] as usize],
                    ),
                })
                .collect()
        }
    };
    Ok((width, height, texels))
}

/// A baseline or progressive JPEG: grey stays grey, every other colour
/// space (YCbCr, CMYK, ...) becomes RGB.
fn decode_jpeg(bytes: &[u8]) -> Result<Decoded, String> {
    use zune_jpeg::zune_core::{
        bytestream::ZCursor, colorspace::ColorSpace, options::DecoderOptions,
    };
    let options = DecoderOptions::default()
        .set_strict_mode(false)
        .set_max_width(MAX_TEXTURE_SIZE as usize)
        .set_max_height(MAX_TEXTURE_SIZE as usize);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(|e| e.to_string())?;
    let grey = matches!(
        decoder.input_colorspace(),
        Some(ColorSpace::Luma | ColorSpace::LumaA)
    );
    let out = if grey {
        ColorSpace::Luma
    } else {
        ColorSpace::RGB
    };
    decoder.set_options(decoder.options().jpeg_set_out_colorspace(out));
    let data = decoder.decode().map_err(|e| e.to_string())?;
    let (width, height) = decoder.dimensions().ok_or("it has no frame")?;
    let table = srgb_table();
    let texels = match grey {
        true => data
            .iter()
            .map(|&c| Rgb::splat(table[c as usize]))
            .collect(),
        false => data
            .chunks_exact(3)
            .map(|p| {
                Rgb::new(
                    table[p[0] as usize],
                    table[p[1] as usize],
                    table[p[2] as usize],
                )
            })
            .collect(),
    };
    Ok((width as u32, height as u32, texels))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut e = png::Encoder::new(&mut out, width, height);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        e.write_header().unwrap().write_image_data(rgb).unwrap();
        out
    }

    #[test]
    fn png_texels_are_decoded_from_srgb_top_row_first() {
        let bytes = png(2, 1, &[255, 0, 0, 0, 188, 255]);
        let t = decode_texture(&bytes, Path::new("t.png")).unwrap();
        assert_eq!(t.size(), (2, 1));
        let left = t.sample(
            glam::Vec2::new(0.25, 0.5),
            [crate::scene::Wrap::Clamp; 2],
            0.0,
        );
        assert_eq!(left, Rgb::new(1.0, 0.0, 0.0));
        let right = t.sample(
            glam::Vec2::new(0.75, 0.5),
            [crate::scene::Wrap::Clamp; 2],
            0.0,
        );
        assert!((right.y - srgb_to_linear(188.0 / 255.0)).abs() < 1e-6);
        assert!((right.y - 0.5029).abs() < 1e-3);
    }

    /// JPEG files made by the `image` crate's encoder (tests/assets/textures):
    /// a flat block keeps its colour exactly; a grey ramp stays grey.
    #[test]
    fn jpeg_texels_are_decoded_too() {
        let flat = include_bytes!("../../../tests/assets/textures/flat-200-100-50.jpg");
        let t = decode_texture(flat, Path::new("t.jpg")).unwrap();
        assert_eq!(t.size(), (8, 8));
        let v = t.sample(glam::Vec2::splat(0.5), [crate::scene::Wrap::Repeat; 2], 0.0);
        let want = [200.0f32, 100.0, 50.0].map(|c| srgb_to_linear(c / 255.0));
        assert_eq!(v.to_array(), want);

        let ramp = include_bytes!("../../../tests/assets/textures/grey-ramp-16x8.jpg");
        let t = decode_texture(ramp, Path::new("t.jpg")).unwrap();
        assert_eq!(t.size(), (16, 8));
        for i in 0..16 {
            let u = (i as f32 + 0.5) / 16.0;
            let v = t.sample(glam::Vec2::new(u, 0.5), [crate::scene::Wrap::Clamp; 2], 0.0);
            assert!(v.x == v.y && v.y == v.z, "grey stays grey: {v:?}");
            let code = (0..=255u8)
                .find(|&c| srgb_to_linear(c as f32 / 255.0) == v.x)
                .expect("an 8-bit code");
            assert!((code as i32 - 16 * i).abs() <= 3, "texel {i}: {code}");
        }
    }

    #[test]
    fn pngs_of_every_colour_type_are_read() {
        // Grey 8-bit, grey + alpha, palette, and 16-bit RGB: the same mid grey.
        let mut cases: Vec<Vec<u8>> = Vec::new();
        let mut encode = |color, depth, data: &[u8], palette: Option<&[u8]>| {
            let mut out = Vec::new();
            let mut e = png::Encoder::new(&mut out, 1, 1);
            e.set_color(color);
            e.set_depth(depth);
            if let Some(p) = palette {
                e.set_palette(p.to_vec());
            }
            e.write_header().unwrap().write_image_data(data).unwrap();
            cases.push(out);
        };
        encode(
            png::ColorType::Grayscale,
            png::BitDepth::Eight,
            &[188],
            None,
        );
        encode(
            png::ColorType::GrayscaleAlpha,
            png::BitDepth::Eight,
            &[188, 7],
            None,
        );
        encode(
            png::ColorType::Indexed,
            png::BitDepth::Eight,
            &[0],
            Some(&[188, 188, 188]),
        );
        let c = (188u16 * 257).to_be_bytes();
        encode(
            png::ColorType::Rgb,
            png::BitDepth::Sixteen,
            &[c[0], c[1], c[0], c[1], c[0], c[1]],
            None,
        );
        for bytes in cases {
            let t = decode_texture(&bytes, Path::new("t.png")).unwrap();
            let v = t.sample(glam::Vec2::splat(0.5), [crate::scene::Wrap::Clamp; 2], 0.0);
            assert_eq!(v, Rgb::splat(srgb_to_linear(188.0 / 255.0)));
        }
    }

    #[test]
    fn a_non_image_is_refused_with_the_fix() {
        let e = decode_texture(b"hello", Path::new("t.png")).unwrap_err();
        assert!(e.message.contains("not a PNG or JPEG"), "{e}");
        assert_eq!(e.kind, ErrorKind::Unsupported);
        let e = decode_texture(b"GIF89a\x01\0\x01\0", Path::new("t.gif")).unwrap_err();
        assert!(e.message.contains("GIF textures are not supported"), "{e}");
        let e = load_texture(Path::new("/no/such/texture.png")).unwrap_err();
        assert_eq!(e.kind, ErrorKind::Unreadable);
    }

    #[test]
    fn one_file_is_decoded_once_while_in_use() {
        let dir = std::env::temp_dir().join(format!("illume-tex-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.png");
        std::fs::write(&path, png(1, 1, &[10, 20, 30])).unwrap();
        let a = load_texture(&path).unwrap();
        let b = load_texture(&path).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
