//! PLY meshes, ASCII and binary (either byte order).
//!
//! Hand-written: the PLY crates on crates.io report no line or record
//! numbers, and this parser reads the 34 MB ASCII dragon in well under a
//! second. Only `vertex` (x, y, z; optional nx, ny, nz; optional colours
//! red, green, blue — integers scaled by their type's maximum, so uchar
//! 255 is 1, floats as they are; optional texture coordinates u, v, s, t or
//! texture_u, texture_v, with v counted up from the bottom as in OBJ) and
//! `face` (`vertex_indices` or `vertex_index`) are used; every other element
//! and property is read past.

use super::{FileError, Warnings};
use crate::math::Rgb;
use crate::scene::{IndexedTriangles, Mesh, MeshBuilder};
use glam::{Vec2, Vec3};
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn parse(name: &str) -> Option<Scalar> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    /// The factor that maps the type's range to [0, 1] for colours.
    fn colour_scale(self) -> f64 {
        match self {
            Scalar::U8 | Scalar::I8 => 1.0 / 255.0,
            Scalar::U16 | Scalar::I16 => 1.0 / 65535.0,
            Scalar::U32 | Scalar::I32 => 1.0 / 4294967295.0,
            Scalar::F32 | Scalar::F64 => 1.0,
        }
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }
}

#[derive(Clone, Debug)]
struct Property {
    name: String,
    /// `Some(count type)` for a list property.
    list: Option<Scalar>,
    item: Scalar,
}

#[derive(Clone, Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
    line: usize,
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLittle,
    BinaryBig,
}

/// Parses a PLY file's bytes into a mesh, computing normals with the crease
/// angle (degrees) when the file has none.
///
/// A file whose first vertex lies [`crate::math::FAR_FROM_ORIGIN`] or more
/// from its origin gives positions relative to that vertex:
/// [`load_ply_part`] returns it with the mesh.
pub fn load_ply(
    bytes: &[u8],
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<Mesh, FileError> {
    load_ply_part(bytes, path, crease_angle_degrees, warnings).map(|(mesh, _)| mesh)
}

/// [`load_ply`], with the point the positions are relative to ((0, 0, 0)
/// unless the file lies far from its origin).
pub fn load_ply_part(
    bytes: &[u8],
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<(Mesh, glam::DVec3), FileError> {
    load_ply_with(
        bytes,
        path,
        crease_angle_degrees,
        Some(ASCII_PIECE),
        warnings,
    )
}

/// [`load_ply_part`] of a file read whole, which is dropped as soon as its
/// vertices and faces are read (before the normals are computed), so a large
/// file and its mesh are not held at once for longer than the reading.
pub fn load_ply_file_bytes(
    bytes: Vec<u8>,
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<(Mesh, glam::DVec3), FileError> {
    match read_bulk(&bytes, path, Some(ASCII_PIECE))? {
        Some((bulk, origin)) => {
            drop(bytes);
            Ok((bulk.build(crease_angle_degrees), origin))
        }
        None => read_records(&bytes, path, crease_angle_degrees, warnings),
    }
}

/// The size (bytes, rounded up to a line end) of the pieces of an ASCII
/// file that are parsed in parallel.
const ASCII_PIECE: usize = 1 << 20;

/// How a PLY file's faces will be read, as far as the file's first and last
/// bytes tell before it is read ([`crate::memory`] estimates the load from
/// it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum FacesAhead {
    /// Binary, and the file is exactly as long as its header, its fixed-size
    /// vertex records and triangle face records: read straight into an
    /// indexed mesh.
    BinaryTriangles,
    /// ASCII, faces last, and the face lines at the end of the file are all
    /// triangles: most likely read into an indexed mesh.
    AsciiTriangles,
    /// Polygons, or nothing certain.
    Unknown,
}

/// The face count of a PLY file and how its faces will be read, from its
/// first bytes `head` (which must hold the header), its last bytes `tail`
/// and its size; `None` if `head` holds no readable header.
pub(crate) fn faces_ahead(head: &[u8], tail: &[u8], size: u64) -> Option<(u64, FacesAhead)> {
    let bom = head.starts_with(b"\xEF\xBB\xBF") as u64 * 3;
    let head = &head[bom as usize..];
    let header = read_header(head, Path::new("")).ok()?;
    let face = header.elements.iter().find(|e| e.name == "face")?;
    let faces = face.count as u64;
    let triangle_list = match &face.properties[..] {
        [p] => p
            .list
            .map(|count| (count.size() + 3 * p.item.size()) as u64),
        _ => None,
    };
    let shape = match (header.format, triangle_list) {
        (Format::BinaryLittle | Format::BinaryBig, Some(record)) => {
            let fixed = header
                .elements
                .iter()
                .filter(|e| e.name != "face")
                .map(|e| {
                    let mut stride = 0u64;
                    for p in &e.properties {
                        p.list.is_none().then_some(())?;
                        stride += p.item.size() as u64;
                    }
                    (e.count as u64).checked_mul(stride)
                })
                .try_fold(0u64, |a, b| a.checked_add(b?));
            let expected = fixed
                .zip(faces.checked_mul(record))
                .and_then(|(v, f)| (bom + header.body as u64).checked_add(v)?.checked_add(f));
            if expected == Some(size) {
                FacesAhead::BinaryTriangles
            } else {
                FacesAhead::Unknown
            }
        }
        (Format::Ascii, Some(_)) if header.elements.last().is_some_and(|e| e.name == "face") => {
            // The complete lines of the tail (not its first, cut one), or
            // of the face section when the tail is the whole file.
            let whole = tail.len() as u64 == size;
            let (text, skip) = match whole {
                true => {
                    let before =
                        header.elements.iter().map(|e| e.count).sum::<usize>() - face.count;
                    (tail.get(bom as usize + header.body..)?, before)
                }
                false => (tail, 1),
            };
            let mut lines = text
                .split(|&b| b == b'\n')
                .skip(skip)
                .map(|l| l.trim_ascii())
                .filter(|l| !l.is_empty())
                .peekable();
            let sampled = lines.peek().is_some();
            let triangles = lines.all(|l| {
                let mut words = l
                    .split(|b| b.is_ascii_whitespace())
                    .filter(|w| !w.is_empty());
                words.next() == Some(b"3") && words.count() == 3
            });
            if sampled && triangles {
                FacesAhead::AsciiTriangles
            } else {
                FacesAhead::Unknown
            }
        }
        _ => FacesAhead::Unknown,
    };
    Some((faces, shape))
}

/// What the bulk readers read: indexed triangles, or polygons.
enum Bulk {
    Triangles(IndexedTriangles),
    Polygons(MeshBuilder),
}

impl Bulk {
    fn build(self, crease_angle_degrees: f32) -> Mesh {
        match self {
            Bulk::Triangles(t) => t.build(crease_angle_degrees).0,
            Bulk::Polygons(b) => b.build(crease_angle_degrees).0,
        }
    }
}

/// [`load_ply`], with the ASCII piece size given: `None` reads ASCII files
/// with the record reader only (the tests compare the two).
fn load_ply_with(
    bytes: &[u8],
    path: &Path,
    crease_angle_degrees: f32,
    ascii_piece: Option<usize>,
    warnings: &Warnings,
) -> Result<(Mesh, glam::DVec3), FileError> {
    match read_bulk(bytes, path, ascii_piece)? {
        Some((bulk, origin)) => Ok((bulk.build(crease_angle_degrees), origin)),
        None => read_records(bytes, path, crease_angle_degrees, warnings),
    }
}

/// A file in the usual layout read in bulk (binary: vertices, then faces of
/// one index list; ASCII: the same, with other elements only if they have
/// no records), or `None` for the record reader (anything unusual, or
/// wrong: it says exactly where).
fn read_bulk(
    bytes: &[u8],
    path: &Path,
    ascii_piece: Option<usize>,
) -> Result<Option<(Bulk, glam::DVec3)>, FileError> {
    let origin_of = |o: Option<[f64; 3]>| o.map_or(glam::DVec3::ZERO, glam::DVec3::from);
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let Header {
        format,
        elements,
        body: pos,
        ..
    } = read_header(bytes, path)?;
    let (vertex, face, layout, _) = vertex_layout(&elements, path)?;
    if format != Format::Ascii
        && vertex + 1 == face
        && elements[..vertex].iter().all(|e| e.properties.is_empty())
        && let Some((bulk, origin)) = bulk_binary(
            &bytes[pos..],
            format == Format::BinaryLittle,
            &elements[vertex],
            &elements[face],
            layout,
        )
    {
        return Ok(Some((bulk, origin_of(origin))));
    }
    if format == Format::Ascii
        && let Some(piece) = ascii_piece
        && vertex + 1 == face
        && elements[..vertex].iter().all(|e| e.count == 0)
        && elements[face + 1..].iter().all(|e| e.count == 0)
        && let Some((bulk, origin)) = bulk_ascii(
            &bytes[pos..],
            piece,
            &elements[vertex],
            &elements[face],
            layout,
        )
    {
        #[cfg(test)]
        BULK_ASCII_READS.with(|n| n.set(n.get() + 1));
        return Ok(Some((bulk, origin_of(origin))));
    }
    Ok(None)
}

/// The record reader: every file, with the line or record of any problem.
fn read_records(
    bytes: &[u8],
    path: &Path,
    crease_angle_degrees: f32,
    warnings: &Warnings,
) -> Result<(Mesh, glam::DVec3), FileError> {
    let origin_of = |o: Option<[f64; 3]>| o.map_or(glam::DVec3::ZERO, glam::DVec3::from);
    // A UTF-8 byte-order mark before `ply` is accepted (SPEC §6).
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let err =
        |line: Option<usize>, message: String, fix: &str| FileError::new(path, line, message, fix);
    let Header {
        format,
        elements,
        body: pos,
        lines: line_no,
    } = read_header(bytes, path)?;
    let (vertex, face, layout, indices) = vertex_layout(&elements, path)?;
    let [px, py, pz] = layout.position;
    let (normal_props, colour_props, uv_props) = (layout.normal, layout.colour, layout.uv);
    // The first vertex decides the origin (far from the file's, that vertex).
    let mut origin: Option<Option<[f64; 3]>> = None;
    let mut builder = MeshBuilder::new();
    let n_vertices = elements[vertex].count;
    // The header's count is not trusted for allocation: a record takes at least one byte.
    builder.positions.reserve(n_vertices.min(bytes.len()));
    let mut reader = Reader {
        bytes,
        pos,
        line: line_no,
        format,
    };
    let mut values: Vec<f64> = Vec::new();
    let mut list: Vec<f64> = Vec::new();
    // Faces read before the vertices (a face element declared first, which
    // other PLY readers accept) wait here, each its corners and its record's
    // location, until the vertices are known.
    let mut early_faces: Vec<(Vec<u32>, Location)> = Vec::new();
    // Positions that are not finite: refused only where a face uses one.
    let mut nonfinite: Vec<bool> = Vec::new();
    let mut corners: Vec<u32> = Vec::new();
    let (with_normals, with_uvs) = (normal_props.is_some(), uv_props.is_some());
    // `record` names the face in messages (worded only for an error).
    let add_face = |builder: &mut MeshBuilder,
                    corners: &[u32],
                    nonfinite: &[bool],
                    line: Option<usize>,
                    record: &dyn std::fmt::Display| {
        if let Some(bad) = corners
            .iter()
            .find(|&&i| nonfinite.get(i as usize) == Some(&true))
        {
            return Err(err(
                line,
                format!("{record}: the face uses vertex {bad}, whose position is not finite"),
                "fix the vertex's coordinates, or remove the faces that use it",
            ));
        }
        builder.add_textured_polygon(
            corners
                .iter()
                .map(|&i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
            0,
        );
        Ok(())
    };
    for (ei, element) in elements.iter().enumerate() {
        // A binary element without properties takes no bytes, whatever its count
        // (found by fuzzing: a count of 10¹⁴ spun for hours reading nothing).
        if element.properties.is_empty() && reader.format != Format::Ascii {
            continue;
        }
        for record in 0..element.count {
            let here = reader.location(&element.name, record);
            // The file ending early means the header's count is wrong (or the
            // file cut short): blame the header line that gave the count.
            let ended = || {
                err(
                    Some(element.line),
                    format!(
                        "the header declares {} {} records, but the file ends after {record}",
                        element.count, element.name
                    ),
                    "correct the count on this line, or restore the missing records",
                )
            };
            reader.begin_record().map_err(|m| {
                if reader.pos >= bytes.len() {
                    return ended();
                }
                err(
                    here.0,
                    format!("{}: {m}", here.1),
                    "check that the file is complete and matches its header",
                )
            })?;
            values.clear();
            list.clear();
            for (pi, p) in element.properties.iter().enumerate() {
                let bad = |m: String| {
                    if m.starts_with("the file ends") {
                        return ended();
                    }
                    err(
                        here.0,
                        format!("{}: {m}", here.1),
                        "check that the file is complete and matches its header",
                    )
                };
                match p.list {
                    None => values.push(reader.scalar(p.item).map_err(bad)?),
                    Some(count_type) => {
                        let n = reader.scalar(count_type).map_err(bad)?;
                        values.push(f64::NAN);
                        let keep = ei == face && pi == indices;
                        for _ in 0..n as usize {
                            let v = reader.scalar(p.item).map_err(bad)?;
                            if keep {
                                list.push(v);
                            }
                        }
                    }
                }
            }
            reader.end_record().map_err(|m| {
                err(
                    here.0,
                    format!("{}: {m}", here.1),
                    "give each record on its own line, as the header declares",
                )
            })?;
            if ei == vertex {
                let xyz = [values[px], values[py], values[pz]];
                let p = crate::math::relative_to(
                    xyz,
                    *origin.get_or_insert_with(|| crate::math::far_point(xyz)),
                );
                if !p.is_finite() {
                    nonfinite.resize(builder.positions.len(), false);
                    nonfinite.push(true);
                }
                builder.positions.push(p);
                if let Some(k) = colour_props {
                    let c = Rgb::from(k.map(|(i, scale)| (values[i] * scale) as f32));
                    let c = if c.is_finite() && c.min_element() >= 0.0 {
                        c
                    } else {
                        warnings.warn(
                            path,
                            here.0,
                            "ply-bad-colour",
                            format!("{}: the colour is negative or not finite", here.1),
                            "the vertex is white",
                        );
                        Rgb::ONE
                    };
                    builder.colors.push(c);
                }
                if let Some([u, v]) = uv_props {
                    let uv = Vec2::new(values[u] as f32, 1.0 - values[v] as f32);
                    builder
                        .uvs
                        .push(if uv.is_finite() { uv } else { Vec2::ZERO });
                }
                if let Some([a, b, c]) = normal_props {
                    builder.normals.push(Vec3::new(
                        values[a] as f32,
                        values[b] as f32,
                        values[c] as f32,
                    ));
                }
            } else if ei == face {
                if list.len() < 3 {
                    warnings.warn(
                        path,
                        here.0,
                        "ply-short-face",
                        format!(
                            "{}: a face has {} vertices, fewer than 3",
                            here.1,
                            list.len()
                        ),
                        "it is left out",
                    );
                    continue;
                }
                for &i in &list {
                    if i < 0.0 || i as usize >= n_vertices || i.fract() != 0.0 {
                        return Err(err(
                            here.0,
                            format!(
                                "{}: vertex index {i} is out of range (the file has {n_vertices} vertices)",
                                here.1
                            ),
                            "indices count from 0 and must be below the vertex count",
                        ));
                    }
                }
                corners.clear();
                corners.extend(list.iter().map(|&i| i as u32));
                if face < vertex {
                    early_faces.push((corners.clone(), (here.0, here.1.to_string())));
                    continue;
                }
                add_face(&mut builder, &corners, &nonfinite, here.0, &here.1)?;
            }
        }
    }
    for (corners, (line, record)) in &early_faces {
        add_face(&mut builder, corners, &nonfinite, *line, record)?;
    }
    if builder.polygon_count() == 0 {
        return Err(err(
            None,
            "the file has no faces".into(),
            "give a PLY mesh with faces",
        ));
    }
    Ok((
        builder.build(crease_angle_degrees).0,
        origin_of(origin.flatten()),
    ))
}

/// A record's line (ASCII) and how messages name it, kept for a face read
/// before the vertices.
type Location = (Option<usize>, String);

/// A PLY header: the format, the elements with their properties, where the
/// body starts and how many lines the header took.
struct Header {
    format: Format,
    elements: Vec<Element>,
    body: usize,
    lines: usize,
}

/// Reads the header of a PLY file (after any byte-order mark), with the
/// line of whatever is wrong in it.
fn read_header(bytes: &[u8], path: &Path) -> Result<Header, FileError> {
    let err =
        |line: Option<usize>, message: String, fix: &str| FileError::new(path, line, message, fix);
    let mut pos = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(end) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            return Err(err(
                None,
                "the header has no 'end_header' line".into(),
                "check that this is a complete PLY file",
            ));
        };
        let line = String::from_utf8_lossy(&bytes[pos..pos + end])
            .trim()
            .to_string();
        pos += end + 1;
        line_no += 1;
        if line_no == 1 {
            if line != "ply" {
                return Err(err(
                    Some(1),
                    "the file does not start with 'ply'".into(),
                    "give a PLY file",
                ));
            }
            continue;
        }
        let words: Vec<&str> = line.split_ascii_whitespace().collect();
        let orphan = || {
            err(
                Some(line_no),
                "a property comes before any element".into(),
                "declare 'element' first",
            )
        };
        match words.as_slice() {
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::BinaryLittle,
                    "binary_big_endian" => Format::BinaryBig,
                    _ => {
                        return Err(err(
                            Some(line_no),
                            format!("unknown PLY format '{f}'"),
                            "use ascii, binary_little_endian or binary_big_endian",
                        ));
                    }
                })
            }
            ["element", name, count] => elements.push(Element {
                name: name.to_string(),
                count: count.parse().map_err(|_| {
                    err(
                        Some(line_no),
                        format!("element count '{count}' is not a number"),
                        "write 'element NAME COUNT'",
                    )
                })?,
                properties: Vec::new(),
                line: line_no,
            }),
            ["property", "list", count, item, name] => {
                let (Some(c), Some(i)) = (Scalar::parse(count), Scalar::parse(item)) else {
                    return Err(err(
                        Some(line_no),
                        format!("unknown list types '{count} {item}'"),
                        "use PLY scalar types such as uchar and int",
                    ));
                };
                push_property(
                    &mut elements,
                    Property {
                        name: name.to_string(),
                        list: Some(c),
                        item: i,
                    },
                )
                .ok_or_else(orphan)?;
            }
            ["property", ty, name] => {
                let t = Scalar::parse(ty).ok_or_else(|| {
                    err(
                        Some(line_no),
                        format!("unknown property type '{ty}'"),
                        "use a PLY scalar type such as float",
                    )
                })?;
                push_property(
                    &mut elements,
                    Property {
                        name: name.to_string(),
                        list: None,
                        item: t,
                    },
                )
                .ok_or_else(orphan)?;
            }
            ["end_header"] => break,
            ["comment", ..] | ["obj_info", ..] | [] => {}
            _ => {
                return Err(err(
                    Some(line_no),
                    format!("unexpected header line '{line}'"),
                    "check the PLY header",
                ));
            }
        }
    }
    let format = format.ok_or_else(|| {
        err(
            None,
            "the header has no 'format' line".into(),
            "add 'format ascii 1.0'",
        )
    })?;
    Ok(Header {
        format,
        elements,
        body: pos,
        lines: line_no,
    })
}

/// Finds the vertex and face elements and which vertex properties hold the
/// position, normal, colour and texture coordinates (and the face's index
/// list): `(vertex, face, layout, index list)`.
fn vertex_layout(
    elements: &[Element],
    path: &Path,
) -> Result<(usize, usize, VertexLayout, usize), FileError> {
    let err =
        |line: Option<usize>, message: String, fix: &str| FileError::new(path, line, message, fix);
    let vertex = elements
        .iter()
        .position(|e| e.name == "vertex")
        .ok_or_else(|| {
            err(
                None,
                "the file has no 'vertex' element".into(),
                "give a PLY mesh with vertices and faces",
            )
        })?;
    let face = elements
        .iter()
        .position(|e| e.name == "face")
        .ok_or_else(|| {
            err(
                None,
                "the file has no 'face' element".into(),
                "give a PLY mesh with faces (a point cloud cannot be drawn)",
            )
        })?;
    let find = |e: usize, name: &str| {
        elements[e]
            .properties
            .iter()
            .position(|p| p.name == name && p.list.is_none())
    };
    let (Some(px), Some(py), Some(pz)) = (find(vertex, "x"), find(vertex, "y"), find(vertex, "z"))
    else {
        return Err(err(
            Some(elements[vertex].line),
            "the vertex element lacks x, y or z".into(),
            "declare float x, y and z",
        ));
    };
    let normal_props = match (find(vertex, "nx"), find(vertex, "ny"), find(vertex, "nz")) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let colour_props = match (
        find(vertex, "red").or(find(vertex, "diffuse_red")),
        find(vertex, "green").or(find(vertex, "diffuse_green")),
        find(vertex, "blue").or(find(vertex, "diffuse_blue")),
    ) {
        (Some(a), Some(b), Some(c)) => {
            let scale = |i: usize| elements[vertex].properties[i].item.colour_scale();
            Some([(a, scale(a)), (b, scale(b)), (c, scale(c))])
        }
        _ => None,
    };
    let uv_props = [("u", "v"), ("s", "t"), ("texture_u", "texture_v")]
        .iter()
        .find_map(|(u, v)| Some([find(vertex, u)?, find(vertex, v)?]));
    let Some(indices) = elements[face]
        .properties
        .iter()
        .position(|p| p.list.is_some() && (p.name == "vertex_indices" || p.name == "vertex_index"))
    else {
        return Err(err(
            Some(elements[face].line),
            "the face element has no 'vertex_indices' list".into(),
            "declare 'property list uchar int vertex_indices'",
        ));
    };

    let layout = VertexLayout {
        position: [px, py, pz],
        normal: normal_props,
        colour: colour_props,
        uv: uv_props,
    };
    Ok((vertex, face, layout, indices))
}

/// Which vertex properties hold what the mesh needs (indices into the
/// vertex element's properties; colours with their type's scale).
#[derive(Clone, Copy)]
struct VertexLayout {
    position: [usize; 3],
    normal: Option<[usize; 3]>,
    colour: Option<[(usize, f64); 3]>,
    uv: Option<[usize; 2]>,
}

/// The layout the bulk readers take: vertices of scalars only, faces of
/// one index list and nothing else.
fn usual_layout(vertex: &Element, face: &Element) -> bool {
    vertex.properties.iter().all(|p| p.list.is_none())
        && face.properties.len() == 1
        && face.properties[0].list.is_some()
}

/// One binary scalar at the start of `b` (which holds at least its size).
#[inline]
fn binary_scalar(b: &[u8], t: Scalar, little: bool) -> f64 {
    let mut a = [0u8; 8];
    let n = t.size();
    a[..n].copy_from_slice(&b[..n]);
    if !little {
        a[..n].reverse();
    }
    match t {
        Scalar::I8 => a[0] as i8 as f64,
        Scalar::U8 => a[0] as f64,
        Scalar::I16 => i16::from_le_bytes([a[0], a[1]]) as f64,
        Scalar::U16 => u16::from_le_bytes([a[0], a[1]]) as f64,
        Scalar::I32 => i32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::U32 => u32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::F32 => f32::from_le_bytes([a[0], a[1], a[2], a[3]]) as f64,
        Scalar::F64 => f64::from_le_bytes(a),
    }
}

/// The vertex and face elements of a binary file read in bulk: vertices in
/// parallel (fixed-size records), faces in one pass. `None` when the layout
/// is not the usual one (a face element with more than its index list) or
/// anything is wrong (the file too short, a non-finite value, a bad index):
/// the record reader then reads the file and reports the problem.
fn bulk_binary(
    data: &[u8],
    little: bool,
    vertex: &Element,
    face: &Element,
    layout: VertexLayout,
) -> Option<(Bulk, Option<[f64; 3]>)> {
    use rayon::prelude::*;
    let VertexLayout {
        position: [px, py, pz],
        normal: normal_props,
        colour: colour_props,
        uv: uv_props,
    } = layout;
    if !usual_layout(vertex, face) {
        return None;
    }
    let mut offset = Vec::with_capacity(vertex.properties.len());
    let mut stride = 0usize;
    for p in &vertex.properties {
        offset.push(stride);
        stride += p.item.size();
    }
    let bytes = vertex.count.checked_mul(stride)?;
    let records = data.get(..bytes)?;
    let get =
        |r: &[u8], i: usize| binary_scalar(&r[offset[i]..], vertex.properties[i].item, little);
    let chunks = records.par_chunks_exact(stride.max(1));
    let xyz = |r: &[u8]| [get(r, px), get(r, py), get(r, pz)];
    let origin = records
        .get(..stride)
        .filter(|_| stride > 0)
        .and_then(|r| crate::math::far_point(xyz(r)));
    let positions: Vec<Vec3> = chunks
        .clone()
        .map(|r| crate::math::relative_to(xyz(r), origin))
        .collect();
    if positions.len() != vertex.count || !positions.par_iter().all(|p| p.is_finite()) {
        return None;
    }
    let mut b = MeshBuilder::new();
    b.positions = positions;
    if let Some([x, y, z]) = normal_props {
        b.normals = chunks
            .clone()
            .map(|r| Vec3::new(get(r, x) as f32, get(r, y) as f32, get(r, z) as f32))
            .collect();
    }
    if let Some(k) = colour_props {
        b.colors = chunks
            .clone()
            .map(|r| Rgb::from(k.map(|(i, scale)| (get(r, i) * scale) as f32)))
            .collect();
        if !b
            .colors
            .par_iter()
            .all(|c| c.is_finite() && c.min_element() >= 0.0)
        {
            return None;
        }
    }
    if let Some([u, v]) = uv_props {
        b.uvs = chunks
            .map(|r| {
                let uv = Vec2::new(get(r, u) as f32, 1.0 - get(r, v) as f32);
                if uv.is_finite() { uv } else { Vec2::ZERO }
            })
            .collect();
    }
    let list = &face.properties[0];
    let (count_type, item) = (list.list?, list.item);
    let (cs, is) = (count_type.size(), item.size());
    // Triangles only (every count 3, so every record the same size): read in
    // parallel, straight into the mesh's triangles.
    if face.count > 0
        && let Some(records) = data.get(bytes..bytes + face.count.checked_mul(cs + 3 * is)?)
        && let Some(triangles) = binary_triangles(records, count_type, item, little, vertex.count)
    {
        return Some((
            Bulk::Triangles(IndexedTriangles {
                positions: b.positions,
                triangles,
                normals: b.normals,
                uvs: b.uvs,
                colors: b.colors,
            }),
            origin,
        ));
    }
    let mut at = bytes;
    let n = vertex.count as f64;
    let mut corners: Vec<u32> = Vec::with_capacity(8);
    let (with_normals, with_uvs) = (normal_props.is_some(), uv_props.is_some());
    for _ in 0..face.count {
        let k = binary_scalar(data.get(at..at + cs)?, count_type, little);
        at += cs;
        if !(3.0..=1e6).contains(&k) || k.fract() != 0.0 {
            return None;
        }
        let k = k as usize;
        let indices = data.get(at..at + k * is)?;
        at += k * is;
        corners.clear();
        for c in indices.chunks_exact(is) {
            let i = binary_scalar(c, item, little);
            if !(0.0..n).contains(&i) || i.fract() != 0.0 {
                return None;
            }
            corners.push(i as u32);
        }
        b.add_textured_polygon(
            corners
                .iter()
                .map(|&i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
            0,
        );
    }
    (b.polygon_count() > 0).then_some((Bulk::Polygons(b), origin))
}

/// Face records that are all triangles (count 3), read in parallel; `None`
/// if any is not a triangle or has an index out of `0..n_vertices`.
fn binary_triangles(
    records: &[u8],
    count_type: Scalar,
    item: Scalar,
    little: bool,
    n_vertices: usize,
) -> Option<Vec<[u32; 3]>> {
    use rayon::prelude::*;
    let (cs, is) = (count_type.size(), item.size());
    let size = cs + 3 * is;
    let mut triangles = vec![[0u32; 3]; records.len() / size];
    let n = n_vertices as f64;
    // The usual file: a uchar count, 32-bit indices, this machine's byte order.
    let common = count_type == Scalar::U8
        && matches!(item, Scalar::I32 | Scalar::U32)
        && little == cfg!(target_endian = "little");
    let ok = triangles
        .par_chunks_mut(1 << 14)
        .zip(records.par_chunks(size << 14))
        .all(|(out, records)| {
            out.iter_mut()
                .zip(records.chunks_exact(size))
                .all(|(t, r)| {
                    if common {
                        let at = |k: usize| {
                            u32::from_ne_bytes([
                                r[1 + 4 * k],
                                r[2 + 4 * k],
                                r[3 + 4 * k],
                                r[4 + 4 * k],
                            ])
                        };
                        *t = [at(0), at(1), at(2)];
                        // A negative int is above every u32 vertex count.
                        r[0] == 3 && t.iter().all(|&i| (i as usize) < n_vertices)
                    } else {
                        if binary_scalar(r, count_type, little) != 3.0 {
                            return false;
                        }
                        for (k, i) in t.iter_mut().enumerate() {
                            let v = binary_scalar(&r[cs + k * is..], item, little);
                            if !(0.0..n).contains(&v) || v.fract() != 0.0 {
                                return false;
                            }
                            *i = v as u32;
                        }
                        true
                    }
                })
        });
    ok.then_some(triangles)
}

#[cfg(test)]
thread_local! {
    /// How many files this thread read with [`bulk_ascii`] (for the tests).
    static BULK_ASCII_READS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// What one piece of an ASCII file holds, parsed.
#[derive(Default)]
struct AsciiPiece {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    colors: Vec<Rgb>,
    uvs: Vec<Vec2>,
    /// The faces while every face of the piece is a triangle.
    triangles: Vec<[u32; 3]>,
    /// After a face that is not: per face, its corner count and then its
    /// vertex indices (the triangles before it moved here).
    faces: Vec<u32>,
}

/// The number of records (lines not all whitespace) in `text`.
fn ascii_records(text: &[u8]) -> usize {
    let mut start = 0;
    let mut n = 0;
    for end in memchr::memchr_iter(b'\n', text) {
        n += !is_blank(&text[start..end]) as usize;
        start = end + 1;
    }
    n + (start < text.len() && !is_blank(&text[start..])) as usize
}

/// A line the record reader skips (all whitespace).
#[inline]
fn is_blank(line: &[u8]) -> bool {
    line.iter().all(|b| b.is_ascii_whitespace())
}

/// Whether `b` separates values on a line, for the record reader.
#[inline(always)]
fn is_separator(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r')
}

/// The values of the ASCII record at `text[*at..]` (which starts with a
/// value), separated as the record reader separates them (spaces, tabs,
/// carriage returns) and parsed as it parses them, into `out`; `*at` is
/// moved past the line. `None` unless the line holds exactly `out.len()`
/// finite numbers (or if it has other whitespace, such as a form feed).
#[inline]
fn ascii_values(text: &[u8], at: &mut usize, out: &mut [f64]) -> Option<()> {
    let (mut i, mut k, n) = (*at, 0, text.len());
    loop {
        while i < n && is_separator(text[i]) {
            i += 1;
        }
        if i == n || text[i] == b'\n' {
            break;
        }
        if let Some(v) = super::decimal::plain_f64(text, &mut i) {
            *out.get_mut(k)? = v;
            k += 1;
            continue;
        }
        let start = i;
        while i < n && !text[i].is_ascii_whitespace() {
            i += 1;
        }
        if start == i {
            return None;
        }
        let v: f64 = fast_float2::parse(&text[start..i]).ok()?;
        if !v.is_finite() {
            return None;
        }
        *out.get_mut(k)? = v;
        k += 1;
    }
    *at = i + 1;
    (k == out.len()).then_some(())
}

/// A plain decimal integer of at most 10 digits at `text[*at..]`, after
/// separators, and followed by a separator or the line's end.
#[inline(always)]
fn ascii_uint(text: &[u8], at: &mut usize) -> Option<u64> {
    let (mut i, n) = (*at, text.len());
    while i < n && is_separator(text[i]) {
        i += 1;
    }
    let start = i;
    let mut v: u64 = 0;
    while i < n {
        let d = text[i].wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        v = v.wrapping_mul(10).wrapping_add(d as u64);
        i += 1;
    }
    if i == start || i - start > 10 || (i < n && !is_separator(text[i]) && text[i] != b'\n') {
        return None;
    }
    *at = i;
    Some(v)
}

/// The face record at `text[*at..]`: its corner count (at least 3) and
/// then as many vertex indices, all plain decimal integers, the indices
/// below `n_vertices`, appended to `out`; `*at` is moved past the line.
/// `None` for anything else (`out` then holds garbage).
#[inline]
fn ascii_face(text: &[u8], at: &mut usize, n_vertices: usize, out: &mut Vec<u32>) -> Option<()> {
    let mut i = *at;
    let k = ascii_uint(text, &mut i)?;
    if k < 3 || k as usize > text.len() - i {
        return None;
    }
    out.push(k as u32);
    for _ in 0..k {
        let v = ascii_uint(text, &mut i)?;
        if v >= n_vertices as u64 || v > u32::MAX as u64 {
            return None;
        }
        out.push(v as u32);
    }
    // Nothing but separators may follow.
    while i < text.len() && is_separator(text[i]) {
        i += 1;
    }
    if i < text.len() && text[i] != b'\n' {
        return None;
    }
    *at = i + 1;
    Some(())
}

/// The vertex and face elements of an ASCII file (`data` starts after the
/// header), read in parallel: cut into pieces of about `piece` bytes at
/// line ends, the records (non-blank lines) of each piece counted, then
/// each piece parsed knowing which records it holds. `None` when the face
/// element has more than its index list, or anything is unusual or wrong
/// (a bad number, a wrong count of values, an index out of range, the
/// file too short, no faces): the record reader then reads the file and
/// reports the problem. The values equal the record reader's, bit for bit.
fn bulk_ascii(
    data: &[u8],
    piece: usize,
    vertex: &Element,
    face: &Element,
    layout: VertexLayout,
) -> Option<(Bulk, Option<[f64; 3]>)> {
    use rayon::prelude::*;
    let VertexLayout {
        position: [px, py, pz],
        normal: normal_props,
        colour: colour_props,
        uv: uv_props,
    } = layout;
    if !usual_layout(vertex, face) || face.count == 0 {
        return None;
    }
    // The first vertex, read on its own: far from the file's origin, every
    // position is stored relative to it.
    let origin = {
        let mut values = vec![0.0f64; vertex.properties.len()];
        let mut at = 0;
        while at < data.len() && data[at].is_ascii_whitespace() {
            at += 1;
        }
        ascii_values(data, &mut at, &mut values)
            .and_then(|()| crate::math::far_point([values[px], values[py], values[pz]]))
    };
    let (n_vertices, n_records) = (vertex.count, vertex.count.checked_add(face.count)?);
    let mut pieces: Vec<&[u8]> = Vec::new();
    let mut start = 0;
    while start < data.len() {
        let at = (start + piece.max(1)).min(data.len());
        let end = match memchr::memchr(b'\n', &data[at - 1..]) {
            Some(i) => at + i,
            None => data.len(),
        };
        pieces.push(&data[start..end]);
        start = end;
    }
    // The first record of each piece.
    let counts: Vec<usize> = pieces.par_iter().map(|p| ascii_records(p)).collect();
    let mut first = Vec::with_capacity(pieces.len());
    let mut total = 0usize;
    for c in &counts {
        first.push(total);
        total += c;
    }
    if total < n_records {
        return None;
    }
    let n_props = vertex.properties.len();
    let parsed: Vec<Option<AsciiPiece>> = pieces
        .par_iter()
        .zip(first)
        .map(|(text, mut record)| {
            let mut out = AsciiPiece::default();
            if record >= n_records {
                return Some(out);
            }
            let mut values = vec![0.0f64; n_props];
            let mut face = Vec::with_capacity(8);
            let mut at = 0;
            while record < n_records {
                // Blank lines and leading whitespace, skipped as the record reader does.
                while at < text.len() && text[at].is_ascii_whitespace() {
                    at += 1;
                }
                if at == text.len() {
                    break;
                }
                if record < n_vertices {
                    ascii_values(text, &mut at, &mut values)?;
                    let p = crate::math::relative_to([values[px], values[py], values[pz]], origin);
                    if !p.is_finite() {
                        return None;
                    }
                    out.positions.push(p);
                    if let Some(k) = colour_props {
                        let c = Rgb::from(k.map(|(i, scale)| (values[i] * scale) as f32));
                        if !(c.is_finite() && c.min_element() >= 0.0) {
                            return None;
                        }
                        out.colors.push(c);
                    }
                    if let Some([u, v]) = uv_props {
                        let uv = Vec2::new(values[u] as f32, 1.0 - values[v] as f32);
                        out.uvs.push(if uv.is_finite() { uv } else { Vec2::ZERO });
                    }
                    if let Some([a, b, c]) = normal_props {
                        out.normals.push(Vec3::new(
                            values[a] as f32,
                            values[b] as f32,
                            values[c] as f32,
                        ));
                    }
                } else if out.faces.is_empty() {
                    face.clear();
                    ascii_face(text, &mut at, n_vertices, &mut face)?;
                    if let &[3, a, b, c] = &face[..] {
                        out.triangles.push([a, b, c]);
                    } else {
                        for [a, b, c] in out.triangles.drain(..) {
                            out.faces.extend([3, a, b, c]);
                        }
                        out.faces.extend_from_slice(&face);
                    }
                } else {
                    ascii_face(text, &mut at, n_vertices, &mut out.faces)?;
                }
                record += 1;
            }
            Some(out)
        })
        .collect();
    let parsed: Vec<AsciiPiece> = parsed.into_iter().collect::<Option<_>>()?;
    let mut b = MeshBuilder::new();
    b.positions.reserve(n_vertices);
    for p in &parsed {
        b.positions.extend_from_slice(&p.positions);
        b.normals.extend_from_slice(&p.normals);
        b.colors.extend_from_slice(&p.colors);
        b.uvs.extend_from_slice(&p.uvs);
    }
    if b.positions.len() != n_vertices {
        return None;
    }
    // Triangles only (each face's record `3 a b c`): indexed as they are.
    if parsed.iter().all(|p| p.faces.is_empty()) {
        let mut triangles = Vec::with_capacity(face.count);
        for p in &parsed {
            triangles.extend_from_slice(&p.triangles);
        }
        if triangles.len() != face.count {
            return None;
        }
        drop(parsed);
        let mesh = IndexedTriangles {
            positions: b.positions,
            triangles,
            normals: b.normals,
            uvs: b.uvs,
            colors: b.colors,
        };
        return Some((Bulk::Triangles(mesh), origin));
    }
    let (with_normals, with_uvs) = (normal_props.is_some(), uv_props.is_some());
    let add = |b: &mut MeshBuilder, corners: &[u32]| {
        b.add_textured_polygon(
            corners
                .iter()
                .map(|&i| (i, with_normals.then_some(i), with_uvs.then_some(i))),
            0,
        );
    };
    for p in &parsed {
        for t in &p.triangles {
            add(&mut b, t);
        }
        let mut faces = &p.faces[..];
        while let [k, rest @ ..] = faces {
            let (corners, rest) = rest.split_at(*k as usize);
            add(&mut b, corners);
            faces = rest;
        }
    }
    (b.polygon_count() == face.count).then_some((Bulk::Polygons(b), origin))
}

fn push_property(elements: &mut [Element], p: Property) -> Option<()> {
    elements.last_mut()?.properties.push(p);
    Some(())
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    format: Format,
}

/// A record, as messages name it: "vertex 12" or "face 3 (byte 1024)".
#[derive(Clone, Copy)]
struct Record<'e> {
    element: &'e str,
    record: usize,
    byte: Option<usize>,
}

impl std::fmt::Display for Record<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} {}", self.element, self.record)?;
        if let Some(b) = self.byte {
            write!(f, " (byte {b})")?;
        }
        Ok(())
    }
}

impl Reader<'_> {
    /// The line (ASCII) and a description of the record, for messages
    /// (formatted only if a message needs it).
    fn location<'e>(&self, element: &'e str, record: usize) -> (Option<usize>, Record<'e>) {
        let binary = (self.format != Format::Ascii).then_some(self.pos);
        let line = (self.format == Format::Ascii).then_some(self.line + 1);
        (
            line,
            Record {
                element,
                record,
                byte: binary,
            },
        )
    }

    fn begin_record(&mut self) -> Result<(), String> {
        if self.format == Format::Ascii {
            // Skip blank lines.
            while self.pos < self.bytes.len() && self.bytes[self.pos].is_ascii_whitespace() {
                if self.bytes[self.pos] == b'\n' {
                    self.line += 1;
                }
                self.pos += 1;
            }
            self.line += 1;
        }
        if self.pos >= self.bytes.len() {
            return Err("the file ends before this record".into());
        }
        Ok(())
    }

    fn end_record(&mut self) -> Result<(), String> {
        if self.format != Format::Ascii {
            return Ok(());
        }
        while self.pos < self.bytes.len() && self.bytes[self.pos] != b'\n' {
            if !self.bytes[self.pos].is_ascii_whitespace() {
                return Err("the line has more values than the header declares".into());
            }
            self.pos += 1;
        }
        self.pos += 1;
        Ok(())
    }

    #[inline]
    fn scalar(&mut self, t: Scalar) -> Result<f64, String> {
        match self.format {
            Format::Ascii => {
                while self.pos < self.bytes.len()
                    && (self.bytes[self.pos] == b' '
                        || self.bytes[self.pos] == b'\t'
                        || self.bytes[self.pos] == b'\r')
                {
                    self.pos += 1;
                }
                let start = self.pos;
                while self.pos < self.bytes.len() && !self.bytes[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                if start == self.pos {
                    return Err("the line has fewer values than the header declares".into());
                }
                let bytes = &self.bytes[start..self.pos];
                let word = || String::from_utf8_lossy(bytes);
                // `nan` and `inf` as a binary file may hold them: a position
                // that is not finite is refused only where a face uses it.
                fast_float2::parse(bytes).map_err(|_| format!("'{}' is not a number", word()))
            }
            _ => {
                let n = t.size();
                let Some(b) = self.bytes.get(self.pos..self.pos + n) else {
                    return Err("the file ends before this record".into());
                };
                self.pos += n;
                Ok(binary_scalar(b, t, self.format == Format::BinaryLittle))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "ply\nformat ascii 1.0\ncomment test\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float confidence\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n";

    #[test]
    fn colours_and_texture_coordinates_are_read() {
        let text = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
            property ushort red\nproperty ushort green\nproperty ushort blue\nproperty float s\nproperty float t\n\
            element face 1\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0 65535 0 0 0 0\n1 0 0 0 65535 0 1 0\n0 1 0 0 0 32768 0 1\n3 0 1 2\n";
        let m = load_ply(text.as_bytes(), Path::new("c.ply"), 60.0, &Warnings::new()).unwrap();
        let at = |p: Vec3| m.positions.iter().position(|q| *q == p).unwrap();
        assert_eq!(m.colors[at(Vec3::ZERO)], Rgb::new(1.0, 0.0, 0.0));
        assert!((m.colors[at(Vec3::Y)].z - 32768.0 / 65535.0).abs() < 1e-6);
        // t counts up from the bottom of the image; the mesh's v counts down.
        assert_eq!(m.uvs[at(Vec3::Y)], Vec2::new(0.0, 0.0));
        assert_eq!(m.uvs[at(Vec3::X)], Vec2::new(1.0, 1.0));
        let bad = text
            .replace("0 0 0 65535 0 0 0 0", "0 0 0 -1 0 0 0 0")
            .replace("ushort red", "float red");
        let w = Warnings::new();
        let m = load_ply(bad.as_bytes(), Path::new("c.ply"), 60.0, &w).unwrap();
        assert_eq!(m.colors[at(Vec3::ZERO)], Rgb::ONE);
        let said = w.take();
        assert_eq!((said[0].kind, said[0].line), ("ply-bad-colour", Some(15)));
    }

    #[test]
    fn bulk_binary_reading_equals_the_record_reader() {
        // Normals, uchar colours and a quad: read in bulk, and (with an extra
        // face property that forces the record reader) record by record.
        let header = |extra: &str| {
            format!(
                "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                 property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
                 element face 1\nproperty list uchar int vertex_indices\n{extra}end_header\n"
            )
        };
        let mut body = Vec::new();
        for (p, c) in [
            ([0f32, 0., 0.], [255u8, 0, 0]),
            ([1., 0., 0.], [0, 255, 0]),
            ([1., 1., 0.], [0, 0, 255]),
            ([0., 1., 0.], [9, 9, 9]),
        ] {
            for v in p.iter().chain(&[0.0, 0.0, 1.0]) {
                body.extend_from_slice(&v.to_be_bytes());
            }
            body.extend_from_slice(&c);
        }
        body.push(4);
        for i in [0i32, 1, 2, 3] {
            body.extend_from_slice(&i.to_be_bytes());
        }
        let mut bulk = header("").into_bytes();
        bulk.extend_from_slice(&body);
        let mut records = header("property uchar flags\n").into_bytes();
        records.extend_from_slice(&body);
        records.push(7);
        let a = load_ply(&bulk, Path::new("a.ply"), 60.0, &Warnings::new()).unwrap();
        let b = load_ply(&records, Path::new("b.ply"), 60.0, &Warnings::new()).unwrap();
        assert_eq!(a.triangles.len(), 2);
        assert_eq!(
            (&a.positions, &a.normals, &a.colors, &a.triangles),
            (&b.positions, &b.normals, &b.colors, &b.triangles)
        );
        assert!((a.colors[3].x - 9.0 / 255.0).abs() < 1e-7);
        // A cut-short file is still reported at the header's count.
        let e = load_ply(
            &bulk[..bulk.len() - 3],
            Path::new("a.ply"),
            60.0,
            &Warnings::new(),
        )
        .unwrap_err();
        assert!(e.message.contains("ends"), "{e}");
    }

    /// Reads `text` in parallel pieces of `piece` bytes and with the record
    /// reader; checks that the pieces were used and the meshes are equal.
    fn both_readers_agree(text: &str, piece: usize) -> Mesh {
        let before = BULK_ASCII_READS.with(|n| n.get());
        let a = load_ply_with(
            text.as_bytes(),
            Path::new("a.ply"),
            60.0,
            Some(piece),
            &Warnings::new(),
        )
        .unwrap();
        assert_eq!(
            BULK_ASCII_READS.with(|n| n.get()),
            before + 1,
            "not read in pieces"
        );
        let b = load_ply_with(
            text.as_bytes(),
            Path::new("a.ply"),
            60.0,
            None,
            &Warnings::new(),
        )
        .unwrap();
        let bits = |m: &Mesh| {
            let f = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (
                f(&m.positions
                    .iter()
                    .flat_map(|p| p.to_array())
                    .collect::<Vec<_>>()),
                f(&m.normals
                    .iter()
                    .flat_map(|p| p.to_array())
                    .collect::<Vec<_>>()),
                f(&m.uvs.iter().flat_map(|p| p.to_array()).collect::<Vec<_>>()),
                f(&m.colors
                    .iter()
                    .flat_map(|c| [c.x, c.y, c.z])
                    .collect::<Vec<_>>()),
                m.triangles.clone(),
                m.polygons.clone(),
            )
        };
        assert_eq!(bits(&a.0), bits(&b.0));
        assert_eq!(a.1, b.1, "the same origin");
        a.0
    }

    /// UTM-sized coordinates (5·10⁶, where f32 steps by 0.5) are kept to
    /// the millimetre: stored relative to the first vertex, read in f64, by
    /// the record reader, the ASCII pieces and the binary bulk reader alike.
    #[test]
    fn a_file_far_from_its_origin_keeps_its_precision() {
        let o: [f64; 3] = [5_000_000.0, 20.0, -4_200_000.0];
        let corners: [[f64; 3]; 4] = [
            [0.0, 0.0, 0.0],
            [0.001, 0.0, 0.0],
            [0.0, 0.0, -0.001],
            [0.001, 0.25, -0.001],
        ];
        let mut ascii = String::from(
            "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\n\
             property double z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n",
        );
        let mut binary = ascii
            .replace("format ascii 1.0", "format binary_little_endian 1.0")
            .into_bytes();
        for c in corners {
            let p = [o[0] + c[0], o[1] + c[1], o[2] + c[2]];
            ascii += &format!("{:.3} {:.3} {:.3}\n", p[0], p[1], p[2]);
            for v in p {
                binary.extend_from_slice(&v.to_le_bytes());
            }
        }
        ascii += "3 0 1 2\n3 1 3 2\n";
        for f in [[0i32, 1, 2], [1, 3, 2]] {
            binary.push(3);
            for i in f {
                binary.extend_from_slice(&i.to_le_bytes());
            }
        }
        let check = |(mesh, origin): (Mesh, glam::DVec3), what: &str| {
            assert_eq!(origin, glam::DVec3::from(o), "{what}");
            for c in corners {
                let close =
                    |p: &Vec3| (p.as_dvec3() - glam::DVec3::from(c)).abs().max_element() < 1e-7;
                assert!(
                    mesh.positions.iter().any(close),
                    "{what}: no vertex at {c:?}: {:?}",
                    mesh.positions
                );
            }
        };
        let w = Warnings::new();
        check(
            load_ply_with(ascii.as_bytes(), Path::new("a.ply"), 60.0, None, &w).unwrap(),
            "records",
        );
        check(
            load_ply_with(ascii.as_bytes(), Path::new("a.ply"), 60.0, Some(16), &w).unwrap(),
            "ASCII pieces",
        );
        check(
            load_ply_part(&binary, Path::new("b.ply"), 60.0, &w).unwrap(),
            "binary",
        );
        // Near the origin: none, and the positions as written.
        let near = load_ply_part(
            ascii
                .replace("5000000.", "5.")
                .replace("-4200000.", "-4.")
                .as_bytes(),
            Path::new("n.ply"),
            60.0,
            &w,
        )
        .unwrap();
        assert_eq!(near.1, glam::DVec3::ZERO);
        assert_eq!(near.0.positions[0], Vec3::new(5.0, 20.0, -4.0));
    }

    /// An ASCII file of `n` × `n` vertices on a grid (normals, uchar colours,
    /// texture coordinates, a confidence), cut into quads and triangles, with
    /// blank lines, CRLF line ends and odd spacing here and there.
    fn grid(n: usize) -> String {
        let mut body = String::new();
        for j in 0..n {
            for i in 0..n {
                let (x, y) = (i as f64 / 7.0, j as f64 * 0.1 - 3.3e-3);
                let sep = if (i + j) % 5 == 0 { " \t " } else { " " };
                let end = if (i * j) % 7 == 3 { " \r\n" } else { "\n" };
                body += &format!(
                    "{x}{sep}{y} {} 0 0.6 0.8 {} {} {} {x} {} 0.5{end}",
                    (x * y).sin(),
                    (i * 37) % 256,
                    (j * 11) % 256,
                    (i + j) % 256,
                    y * 0.5,
                );
                if (i + j) % 13 == 0 {
                    body += if i % 2 == 0 { "\n" } else { "  \r\n" };
                }
            }
        }
        let mut faces = 0;
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let a = j * n + i;
                let (b, c, d) = (a + 1, a + n + 1, a + n);
                if (i + j) % 3 == 0 {
                    body += &format!("3 {a} {b} {c}\n3 {a} {c} {d}\n");
                    faces += 2;
                } else {
                    body += &format!("  4 {a}  {b} {c} {d}\t\n");
                    faces += 1;
                }
                if i % 17 == 0 {
                    body += "\n";
                }
            }
        }
        format!(
            "ply\nformat ascii 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
             property float nx\nproperty float ny\nproperty float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
             property float u\nproperty float v\nproperty float confidence\nelement face {faces}\n\
             property list uchar int vertex_indices\nend_header\n{body}",
            n * n
        )
    }

    #[test]
    fn ascii_pieces_equal_the_record_reader() {
        let text = grid(30);
        for piece in [1, 7, 100, 4096, 1 << 20] {
            let m = both_readers_agree(&text, piece);
            assert_eq!(m.positions.len(), 900);
            assert!(!m.colors.is_empty() && !m.uvs.is_empty() && !m.polygons.is_empty());
        }
        // No trailing line end, and an empty element before the vertices.
        let text = text.trim_end().replace(
            "element vertex",
            "element junk 0\nproperty int w\nelement vertex",
        );
        both_readers_agree(&text, 64);
        // Plain positions (the dragon's layout).
        let plain = format!("{HEADER}0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n3 0 1 2\n3 0 2 3\n");
        both_readers_agree(&plain, 3);
    }

    #[test]
    fn errors_deep_in_a_large_ascii_file_name_their_line() {
        let text = grid(40);
        let lines: Vec<&str> = text.split('\n').collect();
        let header = lines.iter().position(|l| *l == "end_header").unwrap() + 1;
        // A bad number among the vertices, a wrong count of values, an index
        // out of range, a face of two corners, a bad colour, a cut-short file.
        let vertex = header + 1000;
        let face = lines.len() - 50;
        let last_face = (0..lines.len())
            .rev()
            .find(|&i| !lines[i].trim().is_empty())
            .unwrap();
        assert!(
            lines[vertex].split_whitespace().count() == 12,
            "{}",
            lines[vertex]
        );
        assert!(lines[face].starts_with('3') || lines[face].trim_start().starts_with('4'));
        let edit = |at: usize, f: &dyn Fn(&str) -> String| {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l[at] = f(&l[at]);
            l.join("\n")
        };
        let cases = [
            (
                edit(vertex, &|l| {
                    l.replacen(' ', " 1.2.3 ", 1).replacen(' ', "", 1)
                }),
                vertex,
                "is not a number",
            ),
            (edit(vertex, &|l| format!("{l} 7")), vertex, "more values"),
            (
                edit(vertex, &|l| l.rsplit_once(' ').unwrap().0.to_string()),
                vertex,
                "fewer values",
            ),
            (
                edit(face, &|_| "3 0 1 1600".to_string()),
                face,
                "out of range",
            ),
            (
                edit(face, &|_| "3 0 1 2.5".to_string()),
                face,
                "out of range",
            ),
        ];
        for (text, at, message) in &cases {
            let e = load_ply_with(
                text.as_bytes(),
                Path::new("a.ply"),
                60.0,
                Some(512),
                &Warnings::new(),
            )
            .unwrap_err();
            let r = load_ply_with(
                text.as_bytes(),
                Path::new("a.ply"),
                60.0,
                None,
                &Warnings::new(),
            )
            .unwrap_err();
            assert_eq!(e.line, Some(at + 1), "{e}");
            assert!(e.message.contains(message), "{e}");
            assert_eq!((e.line, &e.message), (r.line, &r.message));
        }
        // The last face missing: the header's count is blamed.
        let short = lines[..last_face].join("\n");
        let e = load_ply_with(
            short.as_bytes(),
            Path::new("a.ply"),
            60.0,
            Some(512),
            &Warnings::new(),
        )
        .unwrap_err();
        let count_line = lines
            .iter()
            .position(|l| l.starts_with("element face"))
            .unwrap()
            + 1;
        assert_eq!(e.line, Some(count_line), "{e}");
        assert!(e.message.contains("ends after"), "{e}");
    }

    #[test]
    fn faces_before_vertices_are_read_as_other_readers_read_them() {
        let text = "ply\nformat ascii 1.0\nelement face 3\nproperty list uchar int vertex_indices\n\
            element vertex 4\nproperty float x\nproperty float y\nproperty float z\nend_header\n\
            3 0 1 2\n2 0 1\n3 0 2 3\n0 0 0\n1 0 0\n1 1 0\nnan 0 0\n";
        let w = Warnings::new();
        let e = load_ply(text.as_bytes(), Path::new("f.ply"), 60.0, &w).unwrap_err();
        // The third face uses the non-finite vertex 3: refused at its line.
        assert_eq!(e.line, Some(12), "{e}");
        assert!(e.message.contains("vertex 3"), "{e}");
        let text = text.replace("nan 0 0", "0 1 0");
        let m = load_ply(text.as_bytes(), Path::new("f.ply"), 60.0, &w).unwrap();
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.positions.len(), 4);
        assert!(m.normals.iter().all(|n| n.distance(Vec3::Z) < 1e-6));
        let said = w.take();
        assert_eq!((said[0].kind, said[0].line), ("ply-short-face", Some(11)));
        // The same file with the vertices first: the same mesh.
        let first = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
            element face 2\nproperty list uchar int vertex_indices\nend_header\n\
            0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
        let same = load_ply(first.as_bytes(), Path::new("f.ply"), 60.0, &w).unwrap();
        assert_eq!((same.positions, same.triangles), (m.positions, m.triangles));
    }

    #[test]
    fn ascii_quad() {
        let text = format!("{HEADER}0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n3 0 1 2\n3 0 2 3\n");
        let m = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap();
        assert_eq!(m.triangles.len(), 2);
        assert!(m.normals.iter().all(|n| n.distance(Vec3::Z) < 1e-6));
    }

    #[test]
    fn binary_matches_ascii() {
        for little in [true, false] {
            let mut bytes = format!(
                "ply\nformat {} 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n",
                if little { "binary_little_endian" } else { "binary_big_endian" }
            )
            .into_bytes();
            for p in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
                for (k, c) in p.iter().enumerate() {
                    if k == 2 {
                        let v = *c as f64;
                        bytes.extend(if little {
                            v.to_le_bytes()
                        } else {
                            v.to_be_bytes()
                        });
                    } else {
                        bytes.extend(if little {
                            c.to_le_bytes()
                        } else {
                            c.to_be_bytes()
                        });
                    }
                }
            }
            bytes.push(3);
            for i in 0u32..3 {
                bytes.extend(if little {
                    i.to_le_bytes()
                } else {
                    i.to_be_bytes()
                });
            }
            let m = load_ply(&bytes, Path::new("b.ply"), 60.0, &Warnings::new()).unwrap();
            assert_eq!(m.triangles.len(), 1);
            assert_eq!(m.positions[1], Vec3::X);
        }
    }

    #[test]
    fn errors_name_the_line() {
        let text = format!("{HEADER}0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n3 0 1 2\n3 0 2 9\n");
        let e = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(17));
        assert!(e.message.contains("out of range"), "{e}");
        // A NaN coordinate is refused at the face that uses it.
        let text = format!("{HEADER}0 0 0 1\n1 0 nan 1\n1 1 0 1\n0 1 0 1\n3 0 2 3\n3 0 1 2\n");
        let e = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(17), "{e}");
        assert!(e.message.contains("vertex 1"), "{e}");
        let text = format!("{HEADER}0 0 0 1\n1 0 x 1\n");
        let e = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(13));
        let text = format!("{HEADER}0 0 0 1\n");
        let e = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert!(e.message.contains("ends"), "{e}");
    }

    #[test]
    fn a_huge_binary_element_without_properties_takes_no_time() {
        // A fuzzer's find: an element with no properties and a count of 1.3·10¹⁴.
        let mut file = b"ply\nformat binary_little_endian 1.0\nelement junk 133712154934787\n\
            element vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
            element face 1\nproperty list uchar int vertex_indices\nend_header\n"
            .to_vec();
        for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
            file.extend(v.to_le_bytes());
        }
        file.push(3);
        for i in [0i32, 1, 2] {
            file.extend(i.to_le_bytes());
        }
        let start = std::time::Instant::now();
        let mesh = load_ply(&file, Path::new("junk.ply"), 60.0, &Warnings::new()).unwrap();
        assert_eq!(mesh.triangles.len(), 1);
        assert!(start.elapsed().as_secs() < 1);
    }

    #[test]
    fn a_count_larger_than_the_file_blames_the_header() {
        // Two faces declared on line 9, one given.
        let text = format!("{HEADER}0 0 0 1\n1 0 0 1\n1 1 0 1\n0 1 0 1\n3 0 1 2\n");
        let e = load_ply(text.as_bytes(), Path::new("q.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(9), "{e}");
        assert!(e.message.contains("declares 2 face records"), "{e}");
        // Binary: the vertices run out (line 3 declares 5, the bytes hold 1).
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n".to_vec();
        bytes.extend([0u8; 12]);
        let e = load_ply(&bytes, Path::new("b.ply"), 60.0, &Warnings::new()).unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.message.contains("ends after 1"), "{e}");
    }
}
