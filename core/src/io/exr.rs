//! OpenEXR output: linear, unclamped 32-bit float images with named layers.
//!
//! Every layer goes into one part of one file, as channels whose names carry
//! the layer as a prefix — the layout Nuke, Blender and OpenImageIO read as
//! layers:
//!
//! | layer | channels |
//! |---|---|
//! | `""` (the main image) | `R`, `G`, `B` |
//! | an RGB layer, e.g. `ambient` | `ambient.R`, `ambient.G`, `ambient.B` |
//! | `depth` (one value a pixel) | `depth.Z` (Nuke's and OpenEXR's name for depth) |
//! | any other single-value layer, e.g. `object-id` | `object-id.Y` (a grey channel that viewers show as such) |
//!
//! Every value is clamped to ±`f32::MAX` as PFM's are
//! ([`super::image_out::finite_for_file`]), so no file holds an infinity.
//!
//! Rows are stored top row first (OpenEXR's increasing line order; unlike
//! PFM there is no flip), with lossless ZIP compression, so every value reads
//! back bit for bit. The file is written whole or not at all, like every
//! image in [`super::write_image`].

use crate::film::Film;
use ::exr::prelude::{
    AnyChannel, AnyChannels, Encoding, FlatSamples, Image, Layer, LayerAttributes, SmallVec, Vec2,
    WritableImage,
};
use std::io::{Error, ErrorKind};
use std::path::Path;

/// The pixels of one layer.
#[derive(Clone, Copy, Debug)]
pub enum ExrPixels<'a> {
    /// Linear RGB, e.g. the image or a term of the model.
    Rgb(&'a Film),
    /// One value a pixel, a film's first channel (depth, object id, the
    /// depth cue's scale as term images hold them).
    Grey(&'a Film),
    /// One value a pixel, row-major from the top-left (depth, object id).
    Single {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
        /// `width · height` values.
        values: &'a [f32],
    },
}

/// One layer of an OpenEXR file.
#[derive(Clone, Copy, Debug)]
pub struct ExrLayer<'a> {
    /// `""` for the main image, else the layer's name (`ambient`, `depth`, …).
    pub name: &'a str,
    /// Its pixels.
    pub pixels: ExrPixels<'a>,
}

impl ExrLayer<'_> {
    fn size(&self) -> (u32, u32) {
        match self.pixels {
            ExrPixels::Rgb(film) | ExrPixels::Grey(film) => (film.width, film.height),
            ExrPixels::Single { width, height, .. } => (width, height),
        }
    }

    fn channel_name(&self, channel: &str) -> String {
        if self.name.is_empty() {
            channel.to_string()
        } else {
            format!("{}.{channel}", self.name)
        }
    }
}

/// Writes `layers` to `path` as one OpenEXR file, atomically (a temporary
/// file beside the target, renamed over it when complete; removed on error).
///
/// All layers must have the same size, and their names must differ.
pub fn write_exr(path: &Path, layers: &[ExrLayer]) -> std::io::Result<()> {
    super::OutputFile::create(path)?.write_exr(layers)
}

/// The bytes of the OpenEXR file holding `layers`.
pub fn encode_exr(layers: &[ExrLayer]) -> std::io::Result<Vec<u8>> {
    let mut bytes = Vec::new();
    encode_exr_to(layers, std::io::Cursor::new(&mut bytes))?;
    Ok(bytes)
}

/// Writes the OpenEXR file holding `layers` to `out`, block by block (the
/// encoded file is not held in memory; the channels are, as copies of the
/// layers' values, 4 bytes a channel a pixel).
pub fn encode_exr_to(
    layers: &[ExrLayer],
    out: impl std::io::Write + std::io::Seek,
) -> std::io::Result<()> {
    let invalid = |m: String| Error::new(ErrorKind::InvalidInput, m);
    let Some(first) = layers.first() else {
        return Err(invalid("an OpenEXR file needs at least one layer".into()));
    };
    let (width, height) = first.size();
    let pixel_count = width as usize * height as usize;
    let mut channels = SmallVec::new();
    let mut names: Vec<String> = Vec::new();
    for layer in layers {
        if layer.size() != (width, height) {
            return Err(invalid(format!(
                "the layer '{}' is {}×{}, the first layer {width}×{height}",
                layer.name,
                layer.size().0,
                layer.size().1
            )));
        }
        let mut add = |name: String, mut values: Vec<f32>| {
            values
                .iter_mut()
                .for_each(|v| *v = super::image_out::finite_for_file(*v));
            names.push(name.clone());
            channels.push(AnyChannel::new(name.as_str(), FlatSamples::F32(values)));
        };
        if let ExrPixels::Rgb(film) | ExrPixels::Grey(film) = layer.pixels
            && film.pixels.len() != pixel_count
        {
            return Err(invalid(format!(
                "the layer '{}' has {} pixels for {width}×{height}",
                layer.name,
                film.pixels.len()
            )));
        }
        match layer.pixels {
            ExrPixels::Rgb(film) => {
                for (c, letter) in ["R", "G", "B"].into_iter().enumerate() {
                    let values = film.pixels.iter().map(|p| p[c]).collect();
                    add(layer.channel_name(letter), values);
                }
            }
            ExrPixels::Grey(film) => {
                let letter = if layer.name == "depth" { "Z" } else { "Y" };
                add(
                    layer.channel_name(letter),
                    film.pixels.iter().map(|p| p.x).collect(),
                );
            }
            ExrPixels::Single { values, .. } => {
                if values.len() != pixel_count {
                    return Err(invalid(format!(
                        "the layer '{}' has {} values for {width}×{height}",
                        layer.name,
                        values.len()
                    )));
                }
                let letter = if layer.name == "depth" { "Z" } else { "Y" };
                add(layer.channel_name(letter), values.to_vec());
            }
        }
    }
    let mut sorted = names.clone();
    sorted.sort();
    sorted.dedup();
    if sorted.len() != names.len() {
        return Err(invalid("two OpenEXR layers have the same name".into()));
    }
    let layer = Layer::new(
        Vec2(width as usize, height as usize),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    Image::from_layer(layer)
        .write()
        .to_buffered(out)
        .map_err(Error::other)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;
    use ::exr::prelude::{ReadChannels, ReadLayers};

    /// Every channel of the file at `path`, by name.
    pub(crate) fn read_channels(path: &Path) -> (usize, usize, Vec<(String, Vec<f32>)>) {
        let image = ::exr::prelude::read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_file(path)
            .unwrap();
        let size = image.layer_data.size;
        let channels = image
            .layer_data
            .channel_data
            .list
            .iter()
            .map(|c| {
                let values = match &c.sample_data {
                    FlatSamples::F32(v) => v.clone(),
                    other => panic!("channel {} is not f32: {other:?}", c.name),
                };
                (c.name.to_string(), values)
            })
            .collect();
        (size.0, size.1, channels)
    }

    #[test]
    fn exr_values_are_clamped_to_finite() {
        let dir = std::env::temp_dir().join(format!("illume-exr-inf-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let film = Film::new(1, 1, Rgb::new(f32::INFINITY, f32::NEG_INFINITY, 2.0));
        let path = dir.join("inf.exr");
        write_exr(
            &path,
            &[ExrLayer {
                name: "",
                pixels: ExrPixels::Rgb(&film),
            }],
        )
        .unwrap();
        let (_, _, channels) = read_channels(&path);
        let get = |n: &str| channels.iter().find(|c| c.0 == n).unwrap().1[0];
        assert_eq!((get("R"), get("G"), get("B")), (f32::MAX, -f32::MAX, 2.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exr_two_layers_read_back_bit_exact_top_left_first() {
        let dir = std::env::temp_dir().join(format!("illume-exr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut film = Film::new(3, 2, Rgb::ZERO);
        for (i, p) in film.pixels.iter_mut().enumerate() {
            *p = Rgb::new(i as f32 + 0.125, -(i as f32) * 1e-3, 7.5e6 + i as f32);
        }
        film.pixels[0] = Rgb::new(3.5, -0.25, f32::MIN_POSITIVE); // top-left, unclamped
        let depth: Vec<f32> = (0..6).map(|i| 1.0 / (i as f32 + 3.0)).collect();
        let path = dir.join("two.exr");
        write_exr(
            &path,
            &[
                ExrLayer {
                    name: "",
                    pixels: ExrPixels::Rgb(&film),
                },
                ExrLayer {
                    name: "depth",
                    pixels: ExrPixels::Single {
                        width: 3,
                        height: 2,
                        values: &depth,
                    },
                },
            ],
        )
        .unwrap();
        let (w, h, channels) = read_channels(&path);
        assert_eq!((w, h), (3, 2));
        let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["B", "G", "R", "depth.Z"]);
        let get = |name: &str| &channels.iter().find(|(n, _)| n == name).unwrap().1;
        for (i, p) in film.pixels.iter().enumerate() {
            assert_eq!(get("R")[i].to_bits(), p.x.to_bits());
            assert_eq!(get("G")[i].to_bits(), p.y.to_bits());
            assert_eq!(get("B")[i].to_bits(), p.z.to_bits());
            assert_eq!(get("depth.Z")[i].to_bits(), depth[i].to_bits());
        }
        assert_eq!(get("R")[0], 3.5);
        // Nothing but the file is left in the folder.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn exr_refuses_mismatched_layers_and_leaves_nothing() {
        let dir = std::env::temp_dir().join(format!("illume-exr-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let film = Film::new(2, 2, Rgb::ONE);
        let short = [0.0f32; 3];
        let layers = [
            ExrLayer {
                name: "ambient",
                pixels: ExrPixels::Rgb(&film),
            },
            ExrLayer {
                name: "object-id",
                pixels: ExrPixels::Single {
                    width: 2,
                    height: 2,
                    values: &short,
                },
            },
        ];
        assert!(write_exr(&dir.join("bad.exr"), &layers).is_err());
        assert!(write_exr(&dir.join("none.exr"), &[]).is_err());
        let twice = [layers[0], layers[0]];
        assert!(write_exr(&dir.join("twice.exr"), &twice).is_err());
        assert!(write_exr(&dir.join("missing/a.exr"), &layers[..1]).is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        // The layer names become channel prefixes.
        let path = dir.join("ok.exr");
        write_exr(&path, &layers[..1]).unwrap();
        let (_, _, channels) = read_channels(&path);
        let names: Vec<&str> = channels.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["ambient.B", "ambient.G", "ambient.R"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
