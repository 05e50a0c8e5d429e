//! Accessors: typed elements read from buffer views, as the glTF 2.0
//! specification (§3.6.2) defines them, every read bounds-checked.
//!
//! An accessor without a `bufferView` is zeros; a sparse accessor then
//! substitutes the listed elements (§3.6.2.3). Integer components are read
//! as their value, or normalized (§3.11): the component types of
//! KHR_mesh_quantization need nothing more. Matrix columns of 1- and 2-byte
//! components start on 4-byte boundaries (§3.6.2.4).

use super::super::{ErrorKind, FileError};
use super::buffer::Buffers;
use super::json::{Accessor, Model, invalid};
use std::path::Path;

/// A component type (`accessor.componentType`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Component {
    /// 5120.
    I8,
    /// 5121.
    U8,
    /// 5122.
    I16,
    /// 5123.
    U16,
    /// 5125.
    U32,
    /// 5126.
    F32,
}

impl Component {
    /// The type for a `componentType` code.
    pub fn from_code(code: u32) -> Option<Component> {
        Some(match code {
            5120 => Component::I8,
            5121 => Component::U8,
            5122 => Component::I16,
            5123 => Component::U16,
            5125 => Component::U32,
            5126 => Component::F32,
            _ => return None,
        })
    }

    /// Bytes per component.
    pub fn size(self) -> usize {
        match self {
            Component::I8 | Component::U8 => 1,
            Component::I16 | Component::U16 => 2,
            Component::U32 | Component::F32 => 4,
        }
    }

    /// The glTF name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            Component::I8 => "BYTE",
            Component::U8 => "UNSIGNED_BYTE",
            Component::I16 => "SHORT",
            Component::U16 => "UNSIGNED_SHORT",
            Component::U32 => "UNSIGNED_INT",
            Component::F32 => "FLOAT",
        }
    }

    /// The component at the start of `b` as a number.
    ///
    /// # Formula
    /// Normalized (glTF 2.0 §3.11): `f = max(c / 127, −1)` for BYTE,
    /// `c / 255` for UNSIGNED_BYTE, `max(c / 32767, −1)` for SHORT,
    /// `c / 65535` for UNSIGNED_SHORT; otherwise `f = c`.
    #[inline]
    fn read(self, b: &[u8], normalized: bool) -> f32 {
        match (self, normalized) {
            (Component::F32, _) => f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            (Component::I8, false) => b[0] as i8 as f32,
            (Component::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
            (Component::U8, false) => b[0] as f32,
            (Component::U8, true) => b[0] as f32 / 255.0,
            (Component::I16, n) => {
                let v = i16::from_le_bytes([b[0], b[1]]) as f32;
                if n { (v / 32767.0).max(-1.0) } else { v }
            }
            (Component::U16, n) => {
                let v = u16::from_le_bytes([b[0], b[1]]) as f32;
                if n { v / 65535.0 } else { v }
            }
            (Component::U32, _) => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32,
        }
    }

    #[inline]
    fn read_u32(self, b: &[u8]) -> u32 {
        match self {
            Component::U8 => b[0] as u32,
            Component::U16 => u16::from_le_bytes([b[0], b[1]]) as u32,
            Component::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]),
            // Not index types: callers check first.
            Component::I8 | Component::I16 | Component::F32 => 0,
        }
    }
}

/// The most components an accessor without a `bufferView` may have.
const MAX_ZERO_COMPONENTS: usize = 1 << 27;

/// An accessor's shape: components per element, and the rows of a matrix column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// The glTF name (`VEC3`).
    pub name: &'static str,
    /// Components per element.
    pub components: usize,
    /// Rows per column for matrices (columns are aligned), 0 otherwise.
    pub rows: usize,
}

impl Shape {
    fn from_name(name: &str) -> Option<Shape> {
        let (name, components, rows) = match name {
            "SCALAR" => ("SCALAR", 1, 0),
            "VEC2" => ("VEC2", 2, 0),
            "VEC3" => ("VEC3", 3, 0),
            "VEC4" => ("VEC4", 4, 0),
            "MAT2" => ("MAT2", 4, 2),
            "MAT3" => ("MAT3", 9, 3),
            "MAT4" => ("MAT4", 16, 4),
            _ => return None,
        };
        Some(Shape {
            name,
            components,
            rows,
        })
    }
}

/// Where each component of an element lies, and the element's size.
#[derive(Clone, Debug)]
struct Layout {
    offsets: Vec<usize>,
    size: usize,
}

impl Layout {
    fn new(shape: Shape, component: Component) -> Layout {
        let c = component.size();
        if shape.rows == 0 {
            return Layout {
                offsets: (0..shape.components).map(|k| k * c).collect(),
                size: shape.components * c,
            };
        }
        let column = (shape.rows * c).next_multiple_of(4);
        Layout {
            offsets: (0..shape.components)
                .map(|k| (k / shape.rows) * column + (k % shape.rows) * c)
                .collect(),
            size: column * (shape.components / shape.rows),
        }
    }
}

/// The elements of an accessor, as numbers: `values[i·components + k]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Floats {
    /// Its shape.
    pub shape: Shape,
    /// Its component type.
    pub component: Component,
    /// Whether integers were normalized.
    pub normalized: bool,
    /// Elements × components.
    pub values: Vec<f32>,
}

impl Floats {
    /// The number of elements.
    pub fn count(&self) -> usize {
        self.values.len() / self.shape.components.max(1)
    }
}

/// Reads accessors of one file, naming their places in errors.
pub struct Reader<'a> {
    /// The file, for messages.
    pub path: &'a Path,
    /// Its accessors and views.
    pub model: &'a Model,
    /// Its bytes.
    pub buffers: &'a Buffers,
}

impl Reader<'_> {
    fn accessor(
        &self,
        index: usize,
        place: &str,
    ) -> Result<(&Accessor, Shape, Component), FileError> {
        let a = self.model.accessors.get(index).ok_or_else(|| {
            invalid(
                self.path,
                format!("{place} refers to accessors[{index}], which does not exist"),
            )
        })?;
        let shape = Shape::from_name(&a.kind).ok_or_else(|| {
            invalid(
                self.path,
                format!("accessors[{index}] has the unknown type {:?}", a.kind),
            )
        })?;
        let component = Component::from_code(a.component_type).ok_or_else(|| {
            invalid(
                self.path,
                format!(
                    "accessors[{index}] has the unknown componentType {}",
                    a.component_type
                ),
            )
        })?;
        Ok((a, shape, component))
    }

    /// The shape and component type of accessor `index`, without reading it.
    pub fn kind(&self, index: usize, place: &str) -> Result<(Shape, Component, bool), FileError> {
        let (a, shape, component) = self.accessor(index, place)?;
        Ok((shape, component, a.normalized))
    }

    /// Whether accessor `index` has data of its own (a view or sparse values),
    /// rather than zeros.
    pub fn has_data(&self, index: usize) -> bool {
        self.model
            .accessors
            .get(index)
            .is_some_and(|a| a.buffer_view.is_some() || a.sparse.is_some())
    }

    /// Accessor `index` as numbers (integers normalized as it says).
    pub fn floats(&self, index: usize, place: &str) -> Result<Floats, FileError> {
        let (a, shape, component) = self.accessor(index, place)?;
        let normalized = a.normalized && component != Component::F32;
        let read = |b: &[u8]| component.read(b, normalized);
        let values = self.elements(index, a, shape, component, &read)?;
        Ok(Floats {
            shape,
            component,
            normalized,
            values,
        })
    }

    /// Accessor `index` as vertex indices: SCALAR of UNSIGNED_BYTE, _SHORT or _INT.
    pub fn indices(&self, index: usize, place: &str) -> Result<Vec<u32>, FileError> {
        let (a, shape, component) = self.accessor(index, place)?;
        if shape.components != 1
            || !matches!(component, Component::U8 | Component::U16 | Component::U32)
        {
            return Err(invalid(
                self.path,
                format!(
                    "{place} (accessors[{index}]) is {} of {}; indices are SCALAR of \
                     UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
                    shape.name,
                    component.name()
                ),
            ));
        }
        self.elements(index, a, shape, component, &|b| component.read_u32(b))
    }

    /// Every component of every element, through `read`, with the sparse
    /// substitutions.
    fn elements<T: Copy + Default>(
        &self,
        index: usize,
        a: &Accessor,
        shape: Shape,
        component: Component,
        read: &dyn Fn(&[u8]) -> T,
    ) -> Result<Vec<T>, FileError> {
        let place = format!("accessors[{index}]");
        let layout = Layout::new(shape, component);
        let n = shape.components;
        let total = a.count.checked_mul(n).ok_or_else(|| self.outside(&place))?;
        let mut out = match a.buffer_view {
            None => {
                // Zeros, as many as the accessor says: no buffer bounds the
                // count, so a forged one must not make the allocation abort
                // the process. 2²⁷ components (44 M VEC3s) is beyond any
                // mesh illume could render in its memory anyway.
                if total > MAX_ZERO_COMPONENTS {
                    return Err(FileError::new(
                        self.path,
                        None,
                        format!(
                            "{place} has {} elements of zeros (no bufferView), more than illume reads",
                            a.count
                        ),
                        "check the accessor's count",
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                vec![T::default(); total]
            }
            Some(v) => {
                let data = self.buffers.view(self.path, self.model, v)?;
                let stride = match self.model.views.get(v).and_then(|v| v.byte_stride) {
                    Some(s) if s < layout.size => {
                        return Err(invalid(
                            self.path,
                            format!(
                                "{place}: bufferViews[{v}] has byteStride {s}, less than the \
                                 {}-byte element",
                                layout.size
                            ),
                        ));
                    }
                    Some(s) => s,
                    None => layout.size,
                };
                let data = self.span(data, a.byte_offset, stride, a.count, layout.size, &place)?;
                let mut out = Vec::with_capacity(total);
                for e in 0..a.count {
                    let element = &data[e * stride..e * stride + layout.size];
                    out.extend(layout.offsets.iter().map(|&o| read(&element[o..])));
                }
                out
            }
        };
        if let Some(s) = &a.sparse {
            let sparse_place = format!("{place}.sparse");
            let ic = Component::from_code(s.indices.component_type)
                .filter(|c| matches!(c, Component::U8 | Component::U16 | Component::U32))
                .ok_or_else(|| {
                    invalid(
                        self.path,
                        format!(
                            "{sparse_place}.indices has componentType {}, not an unsigned integer",
                            s.indices.component_type
                        ),
                    )
                })?;
            let idata = self
                .buffers
                .view(self.path, self.model, s.indices.buffer_view)?;
            let idata = self.span(
                idata,
                s.indices.byte_offset,
                ic.size(),
                s.count,
                ic.size(),
                &sparse_place,
            )?;
            let vdata = self
                .buffers
                .view(self.path, self.model, s.values.buffer_view)?;
            let vdata = self.span(
                vdata,
                s.values.byte_offset,
                layout.size,
                s.count,
                layout.size,
                &sparse_place,
            )?;
            for k in 0..s.count {
                let target = ic.read_u32(&idata[k * ic.size()..]) as usize;
                if target >= a.count {
                    return Err(invalid(
                        self.path,
                        format!(
                            "{sparse_place}.indices has index {target}, past the accessor's {} elements",
                            a.count
                        ),
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                let element = &vdata[k * layout.size..(k + 1) * layout.size];
                for (c, &o) in layout.offsets.iter().enumerate() {
                    out[target * n + c] = read(&element[o..]);
                }
            }
        }
        Ok(out)
    }

    /// The bytes of `count` elements of `size` bytes, `stride` apart, from
    /// `offset` in `data`, checked to lie inside it.
    fn span<'d>(
        &self,
        data: &'d [u8],
        offset: usize,
        stride: usize,
        count: usize,
        size: usize,
        place: &str,
    ) -> Result<&'d [u8], FileError> {
        if count == 0 {
            return Ok(&[]);
        }
        let end = (count - 1)
            .checked_mul(stride)
            .and_then(|s| s.checked_add(size))
            .and_then(|s| s.checked_add(offset));
        match end {
            Some(end) if end <= data.len() => Ok(&data[offset..]),
            _ => Err(self.outside(place)),
        }
    }

    fn outside(&self, place: &str) -> FileError {
        FileError::new(
            self.path,
            None,
            format!("{place} reaches outside its buffer view"),
            "re-export the file; its buffers are shorter than its accessors say",
        )
        .kind(ErrorKind::OutOfRange)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::Warnings;

    /// A model with one buffer (given as base64) and the given accessors and views.
    fn reader_for(bin: &[u8], views: &str, accessors: &str) -> (Model, Buffers) {
        use base64::Engine;
        let data = base64::engine::general_purpose::STANDARD.encode(bin);
        let text = format!(
            r#"{{"asset": {{"version": "2.0"}},
                "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{data}"}}],
                "bufferViews": {views}, "accessors": {accessors}}}"#,
            bin.len()
        );
        let p = super::super::json::prepare(Path::new("t.gltf"), text.as_bytes(), &Warnings::new())
            .unwrap();
        let b = Buffers::load(Path::new("t.gltf"), Path::new("."), &p.model, p.blob).unwrap();
        (p.model, b)
    }

    fn floats(model: &Model, buffers: &Buffers, i: usize) -> Result<Floats, FileError> {
        Reader {
            path: Path::new("t.gltf"),
            model,
            buffers,
        }
        .floats(i, "test")
    }

    #[test]
    fn zeros_then_sparse_substitution() {
        // Sparse: elements 1 and 3 of 4 become (1, 2, 3) and (4, 5, 6).
        let mut bin = Vec::new();
        bin.extend_from_slice(&[1u8, 3, 0, 0]);
        for v in [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        let (m, b) = reader_for(
            &bin,
            r#"[{"buffer": 0, "byteLength": 2}, {"buffer": 0, "byteOffset": 4, "byteLength": 24}]"#,
            r#"[{"componentType": 5126, "count": 4, "type": "VEC3"},
                {"componentType": 5126, "count": 4, "type": "VEC3",
                 "sparse": {"count": 2, "indices": {"bufferView": 0, "componentType": 5121},
                            "values": {"bufferView": 1}}},
                {"bufferView": 1, "componentType": 5126, "count": 2, "type": "VEC3",
                 "sparse": {"count": 1, "indices": {"bufferView": 0, "componentType": 5121},
                            "values": {"bufferView": 1}}}]"#,
        );
        assert_eq!(floats(&m, &b, 0).unwrap().values, vec![0.0; 12]);
        let s = floats(&m, &b, 1).unwrap().values;
        assert_eq!(s, [0., 0., 0., 1., 2., 3., 0., 0., 0., 4., 5., 6.]);
        // With a view: element 1 of (1,2,3),(4,5,6) replaced by (1,2,3).
        let s = floats(&m, &b, 2).unwrap().values;
        assert_eq!(s, [1., 2., 3., 1., 2., 3.]);
    }

    #[test]
    fn quantized_components_are_normalized_by_the_specification() {
        let mut bin = Vec::new();
        for v in [32767i16, -32768, 16384, 0] {
            bin.extend_from_slice(&v.to_le_bytes());
        }
        bin.extend_from_slice(&[255u8, 0, 127, 0x80]);
        let (m, b) = reader_for(
            &bin,
            r#"[{"buffer": 0, "byteLength": 8}, {"buffer": 0, "byteOffset": 8, "byteLength": 4}]"#,
            r#"[{"bufferView": 0, "componentType": 5122, "normalized": true, "count": 1, "type": "VEC4"},
                {"bufferView": 0, "componentType": 5122, "count": 1, "type": "VEC4"},
                {"bufferView": 1, "componentType": 5121, "normalized": true, "count": 2, "type": "VEC2"},
                {"bufferView": 1, "componentType": 5120, "normalized": true, "count": 1, "type": "VEC4"}]"#,
        );
        assert_eq!(
            floats(&m, &b, 0).unwrap().values,
            [1.0, -1.0, 16384.0 / 32767.0, 0.0]
        );
        assert_eq!(
            floats(&m, &b, 1).unwrap().values,
            [32767.0, -32768.0, 16384.0, 0.0]
        );
        assert_eq!(
            floats(&m, &b, 2).unwrap().values,
            [1.0, 0.0, 127.0 / 255.0, 128.0 / 255.0]
        );
        // BYTE −128 clamps to −1.
        assert_eq!(
            floats(&m, &b, 3).unwrap().values,
            [-1.0 / 127.0, 0.0, 1.0, -1.0]
        );
    }

    #[test]
    fn strides_matrix_columns_and_bounds() {
        // Two VEC2 of u8 with stride 4; a MAT2 of u8 (columns padded to 4 bytes).
        let bin = [1u8, 2, 9, 9, 3, 4, 9, 9];
        let (m, b) = reader_for(
            &bin,
            r#"[{"buffer": 0, "byteLength": 8, "byteStride": 4}, {"buffer": 0, "byteLength": 8}]"#,
            r#"[{"bufferView": 0, "componentType": 5121, "count": 2, "type": "VEC2"},
                {"bufferView": 1, "componentType": 5121, "count": 1, "type": "MAT2"},
                {"bufferView": 0, "componentType": 5121, "count": 3, "type": "VEC2"},
                {"bufferView": 1, "componentType": 5126, "count": 1, "type": "VEC3"}]"#,
        );
        assert_eq!(floats(&m, &b, 0).unwrap().values, [1., 2., 3., 4.]);
        assert_eq!(floats(&m, &b, 1).unwrap().values, [1., 2., 3., 4.]);
        let e = floats(&m, &b, 2).unwrap_err();
        assert_eq!(e.kind, ErrorKind::OutOfRange, "{e}");
        assert!(e.message.contains("accessors[2]"), "{e}");
        assert!(floats(&m, &b, 3).is_err());
        assert!(
            floats(&m, &b, 9)
                .unwrap_err()
                .message
                .contains("accessors[9]")
        );
    }
}
