//! Texture images in: PNG and JPEG (the `image` crate), decoded from sRGB to
//! linear, each file read once while any material still uses it.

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
    let format = image::guess_format(bytes).map_err(|_| {
        FileError::new(
            path,
            None,
            "the texture is not a PNG or JPEG image",
            "convert it to PNG or JPEG",
        )
        .kind(ErrorKind::Unsupported)
    })?;
    if !matches!(format, image::ImageFormat::Png | image::ImageFormat::Jpeg) {
        return Err(FileError::new(
            path,
            None,
            format!("{format:?} textures are not supported"),
            "convert it to PNG or JPEG",
        )
        .kind(ErrorKind::Unsupported));
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_TEXTURE_SIZE);
    limits.max_image_height = Some(MAX_TEXTURE_SIZE);
    limits.max_alloc = Some(2 << 30);
    reader.limits(limits);
    let image = reader.decode().map_err(|e| {
        FileError::new(
            path,
            None,
            format!("cannot decode the texture: {e}"),
            format!("re-export it as an 8-bit PNG or JPEG of at most {MAX_TEXTURE_SIZE}×{MAX_TEXTURE_SIZE} texels"),
        )
    })?;
    Ok(texture_from_image(image))
}

/// A decoded image as a linear texture: 8- and 16-bit channels are sRGB-decoded.
pub(crate) fn texture_from_image(image: image::DynamicImage) -> Texture {
    let (width, height) = (image.width(), image.height());
    let texels: Vec<Rgb> = match image {
        image::DynamicImage::ImageRgb16(_)
        | image::DynamicImage::ImageRgba16(_)
        | image::DynamicImage::ImageLuma16(_)
        | image::DynamicImage::ImageLumaA16(_) => image
            .to_rgb16()
            .pixels()
            .map(|p| Rgb::from(p.0.map(|c| srgb_to_linear(c as f32 / 65535.0))))
            .collect(),
        _ => {
            let table: Vec<f32> = (0..256).map(|c| srgb_to_linear(c as f32 / 255.0)).collect();
            image
                .to_rgb8()
                .pixels()
                .map(|p| Rgb::from(p.0.map(|c| table[c as usize])))
                .collect()
        }
    };
    Texture::new(width, height, texels)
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

    #[test]
    fn jpeg_texels_are_decoded_too() {
        // A flat 8×8 JPEG of sRGB (200, 100, 50): lossy, but a flat block keeps its colour.
        let mut bytes = Vec::new();
        let rgb: Vec<u8> = (0..64).flat_map(|_| [200u8, 100, 50]).collect();
        image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
            .encode(&rgb, 8, 8, image::ExtendedColorType::Rgb8)
            .unwrap();
        let t = decode_texture(&bytes, Path::new("t.jpg")).unwrap();
        assert_eq!(t.size(), (8, 8));
        let v = t.sample(glam::Vec2::splat(0.5), [crate::scene::Wrap::Repeat; 2], 0.0);
        for (got, code) in v.to_array().into_iter().zip([200.0f32, 100.0, 50.0]) {
            let want = srgb_to_linear(code / 255.0);
            assert!((got - want).abs() < 0.02, "{got} vs {want}");
        }
    }

    #[test]
    fn a_non_image_is_refused_with_the_fix() {
        let e = decode_texture(b"hello", Path::new("t.png")).unwrap_err();
        assert!(e.message.contains("not a PNG or JPEG"), "{e}");
        assert_eq!(e.kind, ErrorKind::Unsupported);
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
