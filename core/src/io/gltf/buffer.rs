//! Buffers and buffer views: the bytes that accessors and images read.
//!
//! A buffer is a file beside the glTF (its `uri` percent-decoded), a base64
//! `data:` URI, or the GLB container's binary chunk. A buffer view is a
//! range of a buffer, or — under EXT_meshopt_compression (and its ratified
//! twin KHR_meshopt_compression) — bytes decoded by meshoptimizer's decoders
//! (the `meshopt` crate, which documents them as safe on untrusted input),
//! once, when the file is opened. A meshopt fallback buffer has no bytes of
//! its own; a view into it that is not compressed is an error.

use super::super::{ErrorKind, FileError};
use super::json::{Meshopt, Model, invalid};
use std::path::Path;

/// The bytes of every buffer and every decoded view.
pub struct Buffers {
    buffers: Vec<Option<Vec<u8>>>,
    decoded: Vec<Option<Vec<u8>>>,
}

impl Buffers {
    /// Reads every buffer (relative paths from `base`) and decodes every
    /// compressed view.
    pub fn load(
        path: &Path,
        base: &Path,
        model: &Model,
        blob: Option<Vec<u8>>,
    ) -> Result<Buffers, FileError> {
        let mut blob = blob;
        let mut buffers = Vec::with_capacity(model.buffers.len());
        for (i, b) in model.buffers.iter().enumerate() {
            let bytes = match &b.uri {
                None if b.is_fallback() => None,
                None if i == 0 && blob.is_some() => blob.take(),
                None => {
                    return Err(invalid(
                        path,
                        format!("buffers[{i}] has no uri and is not the GLB binary chunk"),
                    ));
                }
                Some(uri) => Some(read_uri(path, base, uri, &format!("buffers[{i}]"))?),
            };
            if let Some(bytes) = &bytes
                && bytes.len() < b.byte_length
            {
                return Err(FileError::new(
                    path,
                    None,
                    format!(
                        "buffers[{i}] has {} bytes, fewer than its byteLength {}",
                        bytes.len(),
                        b.byte_length
                    ),
                    "copy the buffer completely, or export the file again",
                )
                .kind(ErrorKind::OutOfRange));
            }
            buffers.push(bytes);
        }
        let mut out = Buffers {
            buffers,
            decoded: vec![None; model.views.len()],
        };
        for (i, v) in model.views.iter().enumerate() {
            if let Some(m) = v
                .extensions
                .ext_meshopt
                .as_ref()
                .or(v.extensions.khr_meshopt.as_ref())
            {
                let place = format!("bufferViews[{i}]");
                let encoded = out.range(path, m.buffer, m.byte_offset, m.byte_length, &place)?;
                let bytes = decode_meshopt(m, encoded).map_err(|why| {
                    FileError::new(
                        path,
                        None,
                        format!("{place}: its EXT_meshopt_compression data does not decode: {why}"),
                        "export the file again (gltfpack -c writes this compression)",
                    )
                })?;
                out.decoded[i] = Some(bytes);
            }
        }
        Ok(out)
    }

    /// The bytes of buffer view `index`.
    pub fn view<'a>(
        &'a self,
        path: &Path,
        model: &Model,
        index: usize,
    ) -> Result<&'a [u8], FileError> {
        let place = format!("bufferViews[{index}]");
        let v = model
            .views
            .get(index)
            .ok_or_else(|| invalid(path, format!("{place} does not exist")))?;
        if let Some(Some(d)) = self.decoded.get(index) {
            return Ok(d);
        }
        self.range(path, v.buffer, v.byte_offset, v.byte_length, &place)
    }

    fn range<'a>(
        &'a self,
        path: &Path,
        buffer: usize,
        offset: usize,
        length: usize,
        place: &str,
    ) -> Result<&'a [u8], FileError> {
        let data = match self.buffers.get(buffer) {
            None => {
                return Err(invalid(
                    path,
                    format!("{place}: buffers[{buffer}] does not exist"),
                ));
            }
            Some(None) => {
                return Err(invalid(
                    path,
                    format!(
                        "{place} reads buffers[{buffer}], a meshopt fallback buffer without data, \
                         and is not compressed"
                    ),
                ));
            }
            Some(Some(d)) => d,
        };
        offset
            .checked_add(length)
            .and_then(|end| data.get(offset..end))
            .ok_or_else(|| {
                FileError::new(
                    path,
                    None,
                    format!(
                        "{place} reaches outside buffers[{buffer}] (bytes {offset}..+{length} of {})",
                        data.len()
                    ),
                    "re-export the file; its buffers are shorter than its views say",
                )
                .kind(ErrorKind::OutOfRange)
            })
    }
}

/// The bytes of a `uri`: a base64 `data:` URI, or a file relative to `base`.
pub fn read_uri(path: &Path, base: &Path, uri: &str, place: &str) -> Result<Vec<u8>, FileError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        use base64::Engine;
        let encoded = rest
            .split_once(";base64,")
            .map(|(_, d)| d)
            .ok_or_else(|| invalid(path, format!("{place}: its data URI is not base64")))?;
        return base64::engine::general_purpose::STANDARD
            .decode(encoded.trim())
            .map_err(|e| invalid(path, format!("{place}: its data URI does not decode: {e}")));
    }
    if uri.contains("://") {
        return Err(FileError::new(
            path,
            None,
            format!("{place}: its uri {uri:?} is not a relative path or a data: URI"),
            "make the buffers and images files beside the .gltf, or embed them",
        )
        .kind(ErrorKind::Unsupported));
    }
    let name = urlencoding::decode(uri)
        .map(|c| c.into_owned())
        .unwrap_or_else(|_| uri.to_string());
    let file = base.join(name);
    std::fs::read(&file).map_err(|e| {
        FileError::new(
            path,
            None,
            format!("{place}: cannot read {}: {e}", file.display()),
            "keep the .bin files beside the .gltf, under the names its `uri`s give",
        )
        .kind(ErrorKind::Unreadable)
    })
}

/// A fixed-size element for meshopt's generic decoders.
#[derive(Clone, Copy)]
struct Bytes<const N: usize>([u8; N]);

impl<const N: usize> Default for Bytes<N> {
    fn default() -> Self {
        Bytes([0; N])
    }
}

fn vertices<const N: usize>(encoded: &[u8], count: usize) -> Result<Vec<u8>, String> {
    let v: Vec<Bytes<N>> =
        meshopt::decode_vertex_buffer(encoded, count).map_err(|e| e.to_string())?;
    Ok(v.into_iter().flat_map(|b| b.0).collect())
}

/// meshoptimizer's decoders for one view.
///
/// # Formula
/// Filters, applied after ATTRIBUTES decoding (EXT_meshopt_compression §
/// Filters): OCTAHEDRAL unpacks (x, y) to a unit vector; QUATERNION
/// rebuilds the largest component; EXPONENTIAL is m·2ᵉ per 32-bit word;
/// COLOR (KHR only) turns YCoCg into RGB.
fn decode_meshopt(m: &Meshopt, encoded: &[u8]) -> Result<Vec<u8>, String> {
    let (count, stride) = (m.count, m.byte_stride);
    // The decoders allocate count × stride bytes first: refuse a size that no
    // data of this length encodes (the codecs spend at least 2 bits on 16
    // bytes, 64:1; 128:1 leaves room), rather than let a forged count abort
    // the process on allocation.
    let size = count.checked_mul(stride).ok_or("its size overflows")?;
    if size > encoded.len().saturating_mul(128).saturating_add(1 << 16) {
        return Err(format!(
            "{size} bytes cannot come from {} compressed ones",
            encoded.len()
        ));
    }
    let mut out = match m.mode.as_str() {
        "ATTRIBUTES" => {
            macro_rules! by_stride {
                ($($n:literal)*) => {
                    match stride {
                        $($n => vertices::<$n>(encoded, count)?,)*
                        _ => return Err(format!("byteStride {stride} is not a multiple of 4 up to 256")),
                    }
                };
            }
            by_stride!(4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64 68 72 76 80 84 88 92 96 100
                104 108 112 116 120 124 128 132 136 140 144 148 152 156 160 164 168 172 176 180
                184 188 192 196 200 204 208 212 216 220 224 228 232 236 240 244 248 252 256)
        }
        "TRIANGLES" | "INDICES" => {
            let triangles = m.mode == "TRIANGLES";
            if triangles && count % 3 != 0 {
                return Err(format!(
                    "TRIANGLES with a count of {count}, not a multiple of 3"
                ));
            }
            match (stride, triangles) {
                (2, true) => le(meshopt::decode_index_buffer::<u16>(encoded, count)),
                (4, true) => le(meshopt::decode_index_buffer::<u32>(encoded, count)),
                (2, false) => le(meshopt::decode_index_sequence::<u16>(encoded, count)),
                (4, false) => le(meshopt::decode_index_sequence::<u32>(encoded, count)),
                _ => Err(format!("byteStride {stride} for indices (2 or 4)")),
            }?
        }
        other => return Err(format!("unknown mode {other:?}")),
    };
    let filter = m.filter.as_deref().unwrap_or("NONE");
    match (filter, stride) {
        ("NONE", _) => {}
        ("OCTAHEDRAL", 4) => filter4::<i8>(&mut out, meshopt::decode_filter_oct),
        ("OCTAHEDRAL", 8) => filter4::<i16>(&mut out, meshopt::decode_filter_oct),
        ("QUATERNION", 8) => filter4::<i16>(&mut out, meshopt::decode_filter_quat),
        ("COLOR", 4) => filter4::<u8>(&mut out, meshopt::decode_filter_color),
        ("COLOR", 8) => filter4::<u16>(&mut out, meshopt::decode_filter_color),
        ("EXPONENTIAL", s) if s % 4 == 0 => {
            // Each 32-bit word is decoded on its own.
            let mut words: Vec<[u32; 1]> = out
                .chunks_exact(4)
                .map(|c| [u32::from_le_bytes([c[0], c[1], c[2], c[3]])])
                .collect();
            meshopt::decode_filter_exp(&mut words);
            out = words.into_iter().flat_map(|[w]| w.to_le_bytes()).collect();
        }
        (f, s) => return Err(format!("filter {f} with byteStride {s}")),
    }
    Ok(out)
}

fn le<T: Copy + Into<u32>>(r: meshopt::Result<Vec<T>>) -> Result<Vec<u8>, String> {
    let v = r.map_err(|e| e.to_string())?;
    let width = std::mem::size_of::<T>();
    Ok(v.into_iter()
        .flat_map(|i| {
            let w: u32 = i.into();
            w.to_le_bytes().into_iter().take(width)
        })
        .collect())
}

/// A component type of four-component filters, read from and written back to little-endian bytes.
trait Component: Copy + Default {
    const SIZE: usize;
    fn from_le(b: &[u8]) -> Self;
    fn to_le(self, out: &mut Vec<u8>);
}

macro_rules! component {
    ($($t:ty),*) => {$(
        impl Component for $t {
            const SIZE: usize = std::mem::size_of::<$t>();
            fn from_le(b: &[u8]) -> Self {
                let mut a = [0u8; std::mem::size_of::<$t>()];
                a.copy_from_slice(b);
                <$t>::from_le_bytes(a)
            }
            fn to_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    )*};
}
component!(i8, u8, i16, u16);

fn filter4<C: Component>(bytes: &mut Vec<u8>, filter: fn(&mut [[C; 4]])) {
    let mut items: Vec<[C; 4]> = bytes
        .chunks_exact(4 * C::SIZE)
        .map(|e| {
            let mut item = [C::default(); 4];
            for (k, c) in item.iter_mut().enumerate() {
                *c = C::from_le(&e[k * C::SIZE..(k + 1) * C::SIZE]);
            }
            item
        })
        .collect();
    filter(&mut items);
    let mut out = Vec::with_capacity(bytes.len());
    for item in items {
        item.into_iter().for_each(|c| c.to_le(&mut out));
    }
    *bytes = out;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meshopt(mode: &str, stride: usize, count: usize, filter: Option<&str>) -> Meshopt {
        Meshopt {
            buffer: 0,
            byte_offset: 0,
            byte_length: 0,
            byte_stride: stride,
            count,
            mode: mode.into(),
            filter: filter.map(str::to_string),
        }
    }

    #[test]
    fn meshopt_vertices_and_indices_round_trip() {
        let verts: [[f32; 3]; 4] = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.5],
        ];
        let encoded = meshopt::encode_vertex_buffer(&verts).unwrap();
        let out = decode_meshopt(&meshopt("ATTRIBUTES", 12, 4, None), &encoded).unwrap();
        let expected: Vec<u8> = verts
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        assert_eq!(out, expected);
        let indices = [0u32, 1, 2, 2, 1, 3];
        let encoded = meshopt::encode_index_buffer(&indices, 4).unwrap();
        let out = decode_meshopt(&meshopt("TRIANGLES", 2, 6, None), &encoded).unwrap();
        let expected: Vec<u8> = indices
            .iter()
            .flat_map(|&i| (i as u16).to_le_bytes())
            .collect();
        assert_eq!(out, expected);
        // Garbage is an error, never a panic; a bad stride is named.
        assert!(decode_meshopt(&meshopt("ATTRIBUTES", 12, 4, None), &[1, 2, 3]).is_err());
        let e = decode_meshopt(&meshopt("ATTRIBUTES", 6, 4, None), &encoded).unwrap_err();
        assert!(e.contains("byteStride 6"), "{e}");
        assert!(decode_meshopt(&meshopt("TRIANGLES", 2, 1 << 40, None), &encoded).is_err());
    }

    #[test]
    fn the_exponential_filter_is_m_times_two_to_the_e() {
        // e = −2 (0xFE), m = 6: 6 · 2⁻² = 1.5.
        let word = (0xFEu32 << 24) | 6;
        let raw = [word, word];
        let encoded = meshopt::encode_vertex_buffer(&[raw]).unwrap();
        let out =
            decode_meshopt(&meshopt("ATTRIBUTES", 8, 1, Some("EXPONENTIAL")), &encoded).unwrap();
        let f = f32::from_le_bytes([out[0], out[1], out[2], out[3]]);
        assert_eq!(f, 1.5);
    }
}
