//! Wavefront OBJ with MTL materials.
//!
//! Hand-written rather than tobj because users need errors with line numbers
//! (tobj reports none) and because smoothing groups (`s`), which tobj drops,
//! decide where computed normals are sharp.
//!
//! Built for files of hundreds of megabytes (as rapidobj is): the file is read
//! in blocks (no whole-file copy, no UTF-8 pass: bytes are parsed, names are
//! decoded leniently), each block is cut at line ends into pieces parsed in
//! parallel ([`parse_piece`]), and the pieces are stitched in order
//! ([`Stitcher`]), which resolves indices (relative ones too), turns each
//! corner into a vertex (one per distinct position/normal/texture-coordinate
//! triple) and each polygon into triangles at once, so no list of corners is
//! ever held. A part per material; a mesh whose corners all have file normals
//! is assembled directly (a one-part file whose every position is one vertex
//! with its own normal keeps its arrays as read: [`Stitcher::mesh_as_read`]),
//! one without goes through [`MeshBuilder`] for its computed normals.
//!
//! Speed: the numbers and corners as exporters write them (`-0.004877`,
//! `12//12`) are read in one pass ([`super::decimal`], [`plain_corner`]);
//! anything else takes the general path, which also words the errors. The
//! pieces' buffers are reused from block to block (fresh mappings would be
//! page faults). The blocks are 8 MB: small enough that two blocks of parsed
//! pieces in flight cost little memory, large enough for both cores.

use super::{ErrorKind, FileError, MeshPart, Warnings};
use crate::math::Rgb;
use crate::scene::{
    Material, MaterialMaps, Mesh, MeshBuilder, TextureMap, Wrap, triangulate_polygon,
};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// Reads MTL files named by `mtllib`.
pub type MtlReader<'a> = dyn Fn(&Path) -> Result<String, FileError> + 'a;

/// The size of the blocks a file is read in.
const BLOCK: usize = 8 << 20;
/// Pieces of a block below this size are not split further.
const MIN_PIECE: usize = 1 << 20;

/// Parses OBJ text from `path`. With `read_mtl`, `mtllib` files are read and
/// each `usemtl` material becomes the part's material; without it, `mtllib`
/// is ignored (the scene gives the material).
pub fn load_obj(
    text: &str,
    path: &Path,
    crease_angle_degrees: f32,
    read_mtl: Option<&MtlReader>,
    warnings: &Warnings,
) -> Result<Vec<MeshPart>, FileError> {
    let mut stitcher = Stitcher::new(path, read_mtl, warnings);
    let text = strip_bom(text.as_bytes());
    stitcher.origin = far_origin(text);
    stitcher.block(text)?;
    stitcher.finish(crease_angle_degrees)
}

/// [`load_obj`] of the file at `path`, read in blocks and parsed in parallel.
pub fn load_obj_file(
    path: &Path,
    crease_angle_degrees: f32,
    read_mtl: Option<&MtlReader>,
    warnings: &Warnings,
) -> Result<Vec<MeshPart>, FileError> {
    load_obj_blocks(path, crease_angle_degrees, read_mtl, BLOCK, warnings)
}

fn load_obj_blocks(
    path: &Path,
    crease_angle_degrees: f32,
    read_mtl: Option<&MtlReader>,
    block_size: usize,
    warnings: &Warnings,
) -> Result<Vec<MeshPart>, FileError> {
    let mut file = std::fs::File::open(path).map_err(|e| super::read_error(path, &e))?;
    let mut stitcher = Stitcher::new(path, read_mtl, warnings);
    let mut buffer: Vec<u8> = Vec::new();
    let mut first = true;
    // Block k is stitched (in order, on this thread) while block k + 1 is
    // parsed on the others. The pieces of block k then hold block k + 2: their
    // buffers are reused, not given back and mapped afresh (page faults).
    let mut pending: Vec<Piece> = Vec::new();
    let mut spare: Vec<Piece> = Vec::new();
    loop {
        // Keep the unfinished last line of the previous block, then fill up.
        let kept = buffer.len();
        (&mut file)
            .take(block_size as u64)
            .read_to_end(&mut buffer)
            .map_err(|e| super::read_error(path, &e))?;
        let at_end = buffer.len() < kept + block_size;
        let cut = if at_end {
            buffer.len()
        } else {
            match memchr::memrchr(b'\n', &buffer) {
                Some(i) => i + 1,
                None => continue, // one line longer than a block: read on
            }
        };
        let block = if first {
            strip_bom(&buffer[..cut])
        } else {
            &buffer[..cut]
        };
        if first {
            stitcher.origin = far_origin(block);
        }
        first = false;
        let reuse = std::mem::take(&mut spare);
        let origin = stitcher.origin;
        let (stitched, parsed) = std::thread::scope(|scope| {
            let parsing = scope.spawn(|| parse_block(block, reuse, origin));
            let stitched = stitcher.pieces(&pending);
            (stitched, parsing.join())
        });
        stitched?;
        spare = std::mem::replace(
            &mut pending,
            parsed.unwrap_or_else(|panic| std::panic::resume_unwind(panic)),
        );
        if at_end {
            break;
        }
        buffer.drain(..cut);
    }
    drop(buffer);
    drop(spare);
    stitcher.pieces(&pending)?;
    drop(pending);
    stitcher.finish(crease_angle_degrees)
}

/// Parses a block (whole lines) in pieces, in parallel, into `reuse` (as many
/// of them as there are pieces, and more if needed).
fn parse_block(block: &[u8], mut reuse: Vec<Piece>, origin: Option<[f64; 3]>) -> Vec<Piece> {
    let bytes = pieces(block);
    reuse.resize_with(bytes.len(), Piece::default);
    reuse
        .par_iter_mut()
        .zip(bytes)
        .for_each(|(piece, bytes)| parse_piece(bytes, piece, origin));
    reuse
}

/// The first `v` line's position, read in f64, when it lies
/// [`crate::math::FAR_FROM_ORIGIN`] or more from the file's origin: then
/// every position is stored relative to it ([`super::MeshPart::origin`]).
fn far_origin(block: &[u8]) -> Option<[f64; 3]> {
    let mut rest = block;
    while !rest.is_empty() {
        let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
        let line = &rest[..end];
        rest = &rest[(end + 1).min(rest.len())..];
        let mut at = 0;
        if word(line, &mut at) != Some(b"v") {
            continue;
        }
        let mut p = [0f64; 3];
        for c in &mut p {
            *c = fast_float2::parse::<f64, _>(word(line, &mut at)?).ok()?;
        }
        return crate::math::far_point(p);
    }
    None
}

fn strip_bom(bytes: &[u8]) -> &[u8] {
    // Without this, a byte-order mark would hide the first line's keyword.
    bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes)
}

/// Absent index (OBJ indices are never 0).
const NONE: u32 = u32::MAX;

/// A statement that changes the parser's state, between faces.
enum Event {
    Usemtl(String),
    Smoothing(u32),
    Mtllib(String),
}

/// A face of a piece: where its corners end, the counts of each kind of
/// vertex data before its line (for range checks and relative indices), and
/// its line within the piece (0-based).
struct FaceRecord {
    corners_end: u32,
    v: u32,
    vt: u32,
    vn: u32,
    line: u32,
}

/// One piece of a block, parsed on its own.
#[derive(Default)]
struct Piece {
    /// Line ends in the piece.
    lines: u32,
    positions: Vec<Vec3>,
    /// Vertex colours, as long as `positions` once any vertex of the piece has one.
    colors: Vec<Rgb>,
    normals: Vec<Vec3>,
    texcoords: Vec<Vec2>,
    /// Raw (position, texcoord, normal) indices as written; 0 = absent.
    corners: Vec<[i64; 3]>,
    faces: Vec<FaceRecord>,
    /// Events, each before face `.0` of the piece, at line `.1`.
    events: Vec<(u32, u32, Event)>,
    /// The first error: its line in the piece, message, fix.
    error: Option<(u32, String, String)>,
    /// What was repaired: the first of each kind in the piece, with a count.
    notes: Vec<Note>,
    /// Whether a position has a coordinate that is NaN or infinite (refused
    /// only where a face uses it).
    nonfinite: bool,
}

/// A repair made while parsing a piece, reported as a [`super::Warning`]
/// when the piece is stitched (then its line is known in the file).
struct Note {
    line: u32,
    kind: &'static str,
    message: String,
    action: &'static str,
    more: usize,
}

/// Records a repair, once per kind per piece: the message is only worded
/// for the first (a file of a million `l` lines words one).
#[cold]
fn note(
    notes: &mut Vec<Note>,
    line: u32,
    kind: &'static str,
    message: impl FnOnce() -> String,
    action: &'static str,
) {
    match notes.iter_mut().find(|n| n.kind == kind) {
        Some(n) => n.more += 1,
        None => notes.push(Note {
            line,
            kind,
            message: message(),
            action,
            more: 0,
        }),
    }
}

impl Piece {
    /// Empty, keeping the buffers.
    fn clear(&mut self) {
        self.lines = 0;
        self.positions.clear();
        self.colors.clear();
        self.normals.clear();
        self.texcoords.clear();
        self.corners.clear();
        self.faces.clear();
        self.events.clear();
        self.error = None;
        self.notes.clear();
        self.nonfinite = false;
    }
}

/// Splits `block` at line ends into pieces for the threads.
fn pieces(block: &[u8]) -> Vec<&[u8]> {
    let n = (block.len() / MIN_PIECE).clamp(1, 4 * rayon::current_num_threads());
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    for k in 1..n {
        let target = block.len() * k / n;
        if target <= start {
            continue;
        }
        match memchr::memchr(b'\n', &block[target..]) {
            Some(i) => {
                let end = target + i + 1;
                out.push(&block[start..end]);
                start = end;
            }
            None => break,
        }
    }
    out.push(&block[start..]);
    out
}

/// The next whitespace-separated word of `line` after `*at`.
#[inline]
fn word<'a>(line: &'a [u8], at: &mut usize) -> Option<&'a [u8]> {
    let mut i = *at;
    while i < line.len() && line[i].is_ascii_whitespace() {
        i += 1;
    }
    if i == line.len() {
        *at = i;
        return None;
    }
    let s = i;
    while i < line.len() && !line[i].is_ascii_whitespace() {
        i += 1;
    }
    *at = i;
    Some(&line[s..i])
}

/// The smoothing group of `s on` (and of a group that is not a number).
const SMOOTH_ON: u32 = 1;

/// Why [`floats`] could not fill its numbers.
enum FloatsError {
    /// The line ended after this many numbers, fewer than required.
    Short(usize),
    /// A word is not a number: the message and the fix.
    Bad(String, &'static str),
}

impl FloatsError {
    /// The message and fix, for a line that is not repaired.
    fn into_message(self, what: &str, needed: usize) -> (String, &'static str) {
        match self {
            FloatsError::Short(k) => (
                format!("'{what}' needs {needed} numbers, found {k}"),
                "write the missing numbers",
            ),
            FloatsError::Bad(message, fix) => (message, fix),
        }
    }
}

/// Fills `out` with the next numbers of `line` (at least `required` of them;
/// the rest keep their values if the line ends), or says what is wrong. A
/// `v` line may hold `nan` or `inf` (refused only where a face uses the
/// vertex); elsewhere numbers are finite.
fn floats(
    line: &[u8],
    at: &mut usize,
    out: &mut [f32],
    required: usize,
    what: &str,
    fix: &'static str,
) -> Result<(), FloatsError> {
    for k in 0..out.len() {
        if let Some(v) = super::decimal::plain_f32(line, at) {
            out[k] = v;
            continue;
        }
        let Some(w) = word(line, at) else {
            if k < required {
                if k == 0 {
                    return Err(FloatsError::Bad(
                        format!("'{what}' needs {} numbers, found none", out.len()),
                        fix,
                    ));
                }
                return Err(FloatsError::Short(k));
            }
            return Ok(());
        };
        let value = match what {
            "v" => fast_float2::parse::<f32, _>(w).ok(),
            _ => number(w),
        };
        out[k] = value.ok_or_else(|| {
            FloatsError::Bad(
                format!("'{}' is not a finite number", text(w)),
                "write a decimal number such as 0.5",
            )
        })?;
    }
    Ok(())
}

/// The face corner (`v`, `v/vt`, `v//vn` or `v/vt/vn`, indices of at most 9
/// digits, not 0) that starts `line` at `*at` after spaces and ends at a space
/// or the end of the line, as [`parse_piece`] records it; `*at` moves past it.
/// `None`, with `*at` as it was, for the end of the line and anything else,
/// which the general path reads (and reports).
#[inline]
fn plain_corner(line: &[u8], at: &mut usize) -> Option<[i64; 3]> {
    let mut i = *at;
    while i < line.len() && line[i].is_ascii_whitespace() {
        i += 1;
    }
    let mut c = [0i64; 3];
    for (k, slot) in c.iter_mut().enumerate() {
        if k > 0 {
            match line.get(i) {
                Some(b'/') => i += 1,
                Some(d) if !d.is_ascii_whitespace() => return None,
                _ => break,
            }
        }
        let negative = line.get(i) == Some(&b'-');
        i += negative as usize;
        let start = i;
        let mut v: i64 = 0;
        while let Some(&d) = line.get(i) {
            if !d.is_ascii_digit() {
                break;
            }
            v = v * 10 + (d - b'0') as i64;
            i += 1;
            if i - start > 9 {
                return None;
            }
        }
        let n = i - start;
        if n == 0 {
            if k == 1 && !negative && line.get(i) == Some(&b'/') {
                continue; // v//vn: no texture coordinate
            }
            return None;
        }
        if v == 0 {
            return None;
        }
        *slot = if negative { -v } else { v };
    }
    if let Some(&end) = line.get(i)
        && !end.is_ascii_whitespace()
    {
        return None;
    }
    *at = i;
    Some(c)
}

/// The MTL files an `mtllib` statement names: several, separated by spaces
/// (as the OBJ specification allows), each of which may hold spaces escaped
/// as `\ ` or, where `exists` says a file of that name is there, unescaped.
/// At each word the longest run of words that names an existing file is
/// taken; a word that starts no such run is a name of its own (missing).
fn mtllib_names(whole: &str, exists: impl Fn(&str) -> bool) -> Vec<String> {
    let mut words: Vec<String> = Vec::new();
    let mut current = String::new();
    let mut chars = whole.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' if chars.peek().is_some_and(|n| n.is_whitespace()) => {
                current.push(chars.next().unwrap_or(' '));
            }
            c if c.is_whitespace() => {
                if !current.is_empty() {
                    words.push(std::mem::take(&mut current));
                }
            }
            c => current.push(c),
        }
    }
    if !current.is_empty() {
        words.push(current);
    }
    let mut names = Vec::new();
    let mut i = 0;
    while i < words.len() {
        let longest = (i + 1..=words.len())
            .rev()
            .find(|&j| j == i + 1 || exists(&words[i..j].join(" ")))
            .unwrap_or(i + 1);
        let joined = words[i..longest].join(" ");
        names.push(joined);
        i = longest;
    }
    names
}

/// A decimal integer with an optional sign, if `w` is one (and fits).
#[inline]
fn integer(w: &[u8]) -> Option<i64> {
    let (negative, digits) = match w.first() {
        Some(b'-') => (true, &w[1..]),
        Some(b'+') => (false, &w[1..]),
        _ => (false, w),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut v: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v * 10 + (d - b'0') as i64;
    }
    Some(if negative { -v } else { v })
}

#[inline]
fn number(w: &[u8]) -> Option<f32> {
    fast_float2::parse::<f32, _>(w)
        .ok()
        .filter(|v| v.is_finite())
}

/// Bytes as text; bytes that are not UTF-8 (Latin-1 names) read as Latin-1,
/// as MTL files are read, so the names match.
fn text(w: &[u8]) -> String {
    super::text_from_bytes_lenient(w)
}

/// Parses one piece: vertex data, faces (raw) and state changes.
fn parse_piece(bytes: &[u8], p: &mut Piece, origin: Option<[f64; 3]>) {
    p.clear();
    let mut line_no = 0u32;
    // Each line without its comment: one search for the first '\n' or '#'.
    let mut rest = bytes;
    let lines = std::iter::from_fn(move || {
        if rest.is_empty() {
            return None;
        }
        let (line, after) = match memchr::memchr2(b'\n', b'#', rest) {
            Some(i) if rest[i] == b'\n' => (&rest[..i], &rest[i + 1..]),
            Some(i) => match memchr::memchr(b'\n', &rest[i..]) {
                Some(j) => (&rest[..i], &rest[i + j + 1..]),
                None => (&rest[..i], &rest[rest.len()..]),
            },
            None => (rest, &rest[rest.len()..]),
        };
        rest = after;
        Some(line)
    });
    for line in lines {
        let line_here = line_no;
        line_no += 1;
        let mut at = 0;
        let Some(keyword) = word(line, &mut at) else {
            continue;
        };
        let mut fail = |message: String, fix: &str| {
            p.error = Some((line_here, message, fix.to_string()));
        };
        match keyword {
            b"v" | b"vn" => {
                let mut xyz = [0.0f32; 3];
                let what = if keyword == b"v" { "v" } else { "vn" };
                let start = at;
                match floats(line, &mut at, &mut xyz, 3, what, "write x y z") {
                    Ok(()) => {}
                    // As tinyobjloader reads `v 1 2`: the missing coordinates are 0.
                    Err(FloatsError::Short(found)) => note(
                        &mut p.notes,
                        line_here,
                        "obj-short-vertex",
                        || format!("'{what}' has {found} of its 3 coordinates"),
                        "the missing ones are 0",
                    ),
                    Err(e) => {
                        let (message, fix) = e.into_message(what, 3);
                        fail(message, fix);
                        break;
                    }
                }
                if keyword == b"vn" {
                    p.normals.push(Vec3::from(xyz));
                    continue;
                }
                if let Some(o) = origin {
                    // Far from the origin: the position read again in f64,
                    // relative to the file's first vertex.
                    let mut again = start;
                    for (c, o) in xyz.iter_mut().zip(o) {
                        match word(line, &mut again).map(fast_float2::parse::<f64, _>) {
                            Some(Ok(v)) => *c = (v - o) as f32,
                            _ => break,
                        }
                    }
                }
                p.nonfinite |= !Vec3::from(xyz).is_finite();
                p.positions.push(Vec3::from(xyz));
                // `v x y z r g b`: a vertex colour (a fourth number alone is a weight w).
                let mut rest: [&[u8]; 3] = [b""; 3];
                let mut found = 0;
                while found < 3 {
                    match word(line, &mut at) {
                        Some(w) => rest[found] = w,
                        None => break,
                    }
                    found += 1;
                }
                let mut rgb = [1.0f32; 3];
                if found == 3 {
                    for (c, w) in rgb.iter_mut().zip(&rest) {
                        match number(w).filter(|v| *v >= 0.0) {
                            Some(v) => *c = v,
                            None => {
                                note(
                                    &mut p.notes,
                                    line_here,
                                    "obj-bad-vertex-colour",
                                    || {
                                        format!(
                                            "vertex colour '{}' is not a finite number ≥ 0",
                                            text(w)
                                        )
                                    },
                                    "the vertex is white",
                                );
                                rgb = [1.0; 3];
                                break;
                            }
                        }
                    }
                    if p.colors.is_empty() {
                        p.colors = vec![Rgb::ONE; p.positions.len() - 1];
                    }
                    p.colors.push(Rgb::from(rgb));
                } else if !p.colors.is_empty() {
                    p.colors.push(Rgb::ONE);
                }
            }
            b"vt" => {
                // 'vt u' alone: v = 0.
                let mut uv = [0.0f32; 2];
                if let Err(e) = floats(line, &mut at, &mut uv, 1, "vt", "write vt u v") {
                    let (message, fix) = e.into_message("vt", 1);
                    fail(message, fix);
                    break;
                }
                // OBJ counts v up from the bottom of the image; textures count rows down.
                p.texcoords.push(Vec2::new(uv[0], 1.0 - uv[1]));
            }
            b"f" => {
                let first = p.corners.len();
                let mut bad = false;
                loop {
                    if let Some(c) = plain_corner(line, &mut at) {
                        p.corners.push(c);
                        continue;
                    }
                    let Some(w) = word(line, &mut at) else { break };
                    let mut fields = w.split(|&b| b == b'/');
                    let mut c = [0i64; 3];
                    for (k, slot) in c.iter_mut().enumerate() {
                        let Some(f) = fields.next() else { break };
                        if f.is_empty() {
                            if k == 0 {
                                fail(
                                    format!("'{}' has no vertex index", text(w)),
                                    "write v, v/vt, v//vn or v/vt/vn",
                                );
                                bad = true;
                            }
                            continue;
                        }
                        match integer(f) {
                            Some(i) if i != 0 => *slot = i,
                            Some(_) => *slot = i64::MIN, // 0: out of range, reported when stitched
                            None => {
                                fail(
                                    format!("'{}' is not a valid face vertex", text(w)),
                                    "write v, v/vt, v//vn or v/vt/vn with integer indices",
                                );
                                bad = true;
                                break;
                            }
                        }
                    }
                    if bad {
                        break;
                    }
                    p.corners.push(c);
                }
                if bad {
                    break;
                }
                let count = p.corners.len() - first;
                if count < 3 {
                    // What Blender and tinyobjloader do with it: nothing to draw.
                    note(
                        &mut p.notes,
                        line_here,
                        "obj-short-face",
                        || format!("a face has {count} vertices, fewer than 3"),
                        "it is left out",
                    );
                    p.corners.truncate(first);
                    continue;
                }
                p.faces.push(FaceRecord {
                    corners_end: p.corners.len() as u32,
                    v: p.positions.len() as u32,
                    vt: p.texcoords.len() as u32,
                    vn: p.normals.len() as u32,
                    line: line_here,
                });
            }
            b"s" => {
                let w = word(line, &mut at).unwrap_or(b"off");
                // As Blender reads it: `off` and 0 are flat, anything else smooth.
                let group = match w {
                    b"off" => 0,
                    b"on" => SMOOTH_ON,
                    _ => match std::str::from_utf8(w).ok().and_then(|w| w.parse().ok()) {
                        Some(g) => g,
                        None => {
                            note(
                                &mut p.notes,
                                line_here,
                                "obj-bad-smoothing-group",
                                || format!("smoothing group '{}' is not a number", text(w)),
                                "read as 's on' (smooth)",
                            );
                            SMOOTH_ON
                        }
                    },
                };
                p.events
                    .push((p.faces.len() as u32, line_here, Event::Smoothing(group)));
            }
            b"usemtl" | b"mtllib" => {
                let rest = text(line[at..].trim_ascii());
                let event = if keyword == b"usemtl" {
                    Event::Usemtl(rest)
                } else {
                    Event::Mtllib(rest)
                };
                p.events.push((p.faces.len() as u32, line_here, event));
            }
            b"l" | b"p" => note(
                &mut p.notes,
                line_here,
                "obj-lines-points",
                || {
                    format!(
                        "'{}' elements (polylines and points) have no surface to shade",
                        text(keyword)
                    )
                },
                "they are left out",
            ),
            b"vp" | b"cstype" | b"deg" | b"bmat" | b"step" | b"curv" | b"curv2" | b"surf"
            | b"parm" | b"trim" | b"hole" | b"scrv" | b"sp" | b"con" => note(
                &mut p.notes,
                line_here,
                "obj-free-form",
                || {
                    format!(
                        "free-form geometry ('{}': curves and surfaces) is not drawn",
                        text(keyword)
                    )
                },
                "it is left out; export it as polygons to draw it",
            ),
            // o, g, mg, t (crease tags), end, bevel, lod, maplib, usemap and
            // vendor extensions carry nothing the model draws.
            _ => {}
        }
    }
    // Line ends: the lines read, less an unfinished last one.
    p.lines = if bytes.ends_with(b"\n") || bytes.is_empty() {
        line_no
    } else {
        line_no - 1
    };
    if p.error.is_some() {
        // Stopped early; only the error's line matters now.
        p.lines = 0;
    }
}

/// A part's triangles, as they are stitched.
#[derive(Default)]
struct PartTriangles {
    triangles: Vec<[u32; 3]>,
    /// Per triangle, the polygon it was cut from (numbered within the part);
    /// empty while every polygon is a triangle (triangle k is polygon k).
    polygon: Vec<u32>,
    /// Per triangle, its smoothing group; empty while all are 0.
    smoothing: Vec<u32>,
    polygons: u32,
    any_polygon: bool,
}

impl PartTriangles {
    fn push(&mut self, t: [u32; 3], polygon: u32, smoothing: u32) {
        let k = self.triangles.len();
        self.triangles.push(t);
        if self.any_polygon {
            self.polygon.push(polygon);
        }
        if smoothing != 0 || !self.smoothing.is_empty() {
            self.smoothing.resize(k, 0); // the zeros not stored so far
            self.smoothing.push(smoothing);
        }
    }

    /// The first polygon that is not a triangle: from now on polygons are numbered.
    fn start_polygons(&mut self) {
        if !self.any_polygon {
            self.any_polygon = true;
            self.polygon = (0..self.triangles.len() as u32).collect();
        }
    }

    fn polygon(&self, k: usize) -> u32 {
        if self.any_polygon {
            self.polygon[k]
        } else {
            k as u32
        }
    }

    fn smoothing(&self, k: usize) -> u32 {
        self.smoothing.get(k).copied().unwrap_or(0)
    }

    /// The mesh's triangles and polygon numbers (none if all are triangles).
    fn into_mesh_arrays(self) -> (Vec<[u32; 3]>, Vec<u32>) {
        let polygons = if self.any_polygon {
            self.polygon
        } else {
            Vec::new()
        };
        (self.triangles, polygons)
    }
}

/// The state carried from piece to piece.
struct Stitcher<'a> {
    /// Where what the file gets wrong and illume repairs is reported.
    warnings: &'a Warnings,
    path: &'a Path,
    read_mtl: Option<&'a MtlReader<'a>>,
    /// Lines before the current piece.
    line_base: usize,
    positions: Vec<Vec3>,
    /// As long as `positions` once any vertex has a colour (`has_colors`).
    colors: Vec<Rgb>,
    has_colors: bool,
    normals: Vec<Vec3>,
    texcoords: Vec<Vec2>,
    /// Vertices: one per distinct (position, normal, texcoord) triple, chained per position.
    head: Vec<u32>,
    next: Vec<u32>,
    vertex: Vec<[u32; 3]>,
    materials: HashMap<String, Material>,
    mtl_loaded: bool,
    /// Whether some position is not finite (then faces check theirs).
    nonfinite: bool,
    part_names: Vec<String>,
    part_of: HashMap<String, usize>,
    parts: Vec<PartTriangles>,
    current_part: usize,
    smoothing: u32,
    has_smoothing_groups: bool,
    faces: usize,
    scratch: crate::scene::TriangulationScratch,
    local: Vec<[u32; 3]>,
    points: Vec<Vec3>,
    ids: Vec<u32>,
    /// Where the positions are read relative to ([`far_origin`]), if anywhere.
    origin: Option<[f64; 3]>,
}

impl<'a> Stitcher<'a> {
    fn new(path: &'a Path, read_mtl: Option<&'a MtlReader<'a>>, warnings: &'a Warnings) -> Self {
        Stitcher {
            path,
            read_mtl,
            warnings,
            line_base: 0,
            positions: Vec::new(),
            colors: Vec::new(),
            has_colors: false,
            normals: Vec::new(),
            texcoords: Vec::new(),
            head: Vec::new(),
            next: Vec::new(),
            vertex: Vec::new(),
            materials: HashMap::new(),
            mtl_loaded: false,
            nonfinite: false,
            part_names: vec![String::new()],
            part_of: HashMap::from([(String::new(), 0)]),
            parts: vec![PartTriangles::default()],
            current_part: 0,
            smoothing: 0,
            has_smoothing_groups: false,
            faces: 0,
            scratch: Default::default(),
            local: Vec::new(),
            points: Vec::new(),
            ids: Vec::new(),
            origin: None,
        }
    }

    fn err(&self, line: usize, message: String, fix: &str) -> FileError {
        FileError::new(self.path, Some(line), message, fix)
    }

    /// Parses a block (whole lines) in parallel and stitches its pieces in order.
    fn block(&mut self, block: &[u8]) -> Result<(), FileError> {
        self.pieces(&parse_block(block, Vec::new(), self.origin))
    }

    /// Stitches parsed pieces, in order.
    fn pieces(&mut self, parsed: &[Piece]) -> Result<(), FileError> {
        for piece in parsed {
            self.piece(piece)?;
        }
        Ok(())
    }

    fn piece(&mut self, p: &Piece) -> Result<(), FileError> {
        let (v0, vt0, vn0) = (
            self.positions.len(),
            self.texcoords.len(),
            self.normals.len(),
        );
        // Vertex data first: faces refer only to what came before them.
        if !p.colors.is_empty() && !self.has_colors {
            self.colors = vec![Rgb::ONE; v0];
            self.has_colors = true;
        }
        if self.has_colors {
            if p.colors.is_empty() {
                self.colors
                    .extend(std::iter::repeat_n(Rgb::ONE, p.positions.len()));
            } else {
                self.colors.extend_from_slice(&p.colors);
            }
        }
        self.positions.extend_from_slice(&p.positions);
        self.nonfinite |= p.nonfinite;
        for n in &p.notes {
            self.warnings.add(super::Warning {
                path: self.path.to_path_buf(),
                line: Some(self.line_base + n.line as usize + 1),
                kind: n.kind,
                message: n.message.clone(),
                action: n.action.to_string(),
                more: n.more,
            });
        }
        self.normals.extend_from_slice(&p.normals);
        self.texcoords.extend_from_slice(&p.texcoords);
        self.head.resize(self.positions.len(), NONE);

        let mut events = p.events.iter().peekable();
        let mut corner = 0usize;
        for (f, face) in p.faces.iter().enumerate() {
            while let Some((_, line, e)) = events.next_if(|(at, _, _)| *at as usize <= f) {
                self.event(self.line_base + *line as usize + 1, e)?;
            }
            let line = self.line_base + face.line as usize + 1;
            // The first error of the piece lies after its last whole face.
            let end = face.corners_end as usize;
            self.face(
                &p.corners[corner..end],
                [
                    v0 + face.v as usize,
                    vt0 + face.vt as usize,
                    vn0 + face.vn as usize,
                ],
                line,
            )?;
            corner = end;
        }
        for (_, line, e) in events {
            if let Some((error_line, _, _)) = &p.error
                && line > error_line
            {
                break;
            }
            self.event(self.line_base + *line as usize + 1, e)?;
        }
        if let Some((line, message, fix)) = &p.error {
            return Err(self.err(self.line_base + *line as usize + 1, message.clone(), fix));
        }
        self.line_base += p.lines as usize;
        Ok(())
    }

    fn event(&mut self, line: usize, e: &Event) -> Result<(), FileError> {
        match e {
            Event::Smoothing(group) => {
                self.has_smoothing_groups = true;
                self.smoothing = *group;
            }
            Event::Usemtl(name) => {
                let next = self.part_names.len();
                self.current_part = *self.part_of.entry(name.clone()).or_insert_with(|| {
                    self.part_names.push(name.clone());
                    self.parts.push(PartTriangles::default());
                    next
                });
                if self.mtl_loaded && !self.materials.contains_key(name) {
                    self.warnings.warn(
                        self.path,
                        Some(line),
                        "obj-undefined-material",
                        format!("material '{name}' is not defined in the mtllib files"),
                        "its faces get the default material",
                    );
                }
            }
            Event::Mtllib(whole) => {
                let Some(read_mtl) = self.read_mtl else {
                    return Ok(());
                };
                let dir = self.path.parent().unwrap_or(Path::new(""));
                for name in mtllib_names(whole, |n| dir.join(n).is_file()) {
                    match read_mtl(&dir.join(&name)) {
                        Ok(text) => {
                            parse_mtl(&text, &dir.join(&name), &mut self.materials, self.warnings)
                        }
                        Err(e) => self.warnings.warn(
                            self.path,
                            Some(line),
                            "obj-missing-mtl",
                            format!("mtllib '{name}': {}", e.message),
                            "its materials get the default material",
                        ),
                    }
                }
                self.mtl_loaded = true;
            }
        }
        Ok(())
    }

    /// Resolves one index written `raw` (0 = absent) against `len` earlier items.
    #[inline(always)]
    fn resolve(&self, raw: i64, len: usize, what: &str, line: usize) -> Result<u32, FileError> {
        if raw == 0 {
            return Ok(NONE);
        }
        let resolved = if raw > 0 { raw - 1 } else { len as i64 + raw };
        if raw == i64::MIN || resolved < 0 || resolved >= len as i64 {
            return Err(self.out_of_range(raw, len, what, line));
        }
        Ok(resolved as u32)
    }

    /// Resolves a texture-coordinate or normal index as [`Self::resolve`]
    /// does; one that points nowhere (most often: the file has no `vt` or
    /// `vn` lines at all) is dropped with a warning, as tinyobjloader and
    /// Blender drop it, and the corner has none (normals are then computed).
    #[inline(always)]
    fn resolve_attribute(&self, raw: i64, len: usize, what: &'static str, line: usize) -> u32 {
        match self.resolve(raw, len, what, line) {
            Ok(i) => i,
            Err(_) => self.dropped_attribute(raw, len, what, line),
        }
    }

    #[cold]
    #[inline(never)]
    fn dropped_attribute(&self, raw: i64, len: usize, what: &'static str, line: usize) -> u32 {
        let (kind, statement, action) = match what {
            "normal" => (
                "obj-bad-normal-index",
                "vn",
                "the index is ignored and the normal computed",
            ),
            _ => (
                "obj-bad-texcoord-index",
                "vt",
                "the index is ignored (no texture coordinate there)",
            ),
        };
        let shown = if raw == i64::MIN { 0 } else { raw };
        let message = match len {
            0 => format!("{what} index {shown}, but the file has no '{statement}' lines before it"),
            _ => format!(
                "{what} index {shown} is out of range: {len} {} defined before this line",
                plural(len, what)
            ),
        };
        self.warnings
            .warn(self.path, Some(line), kind, message, action);
        NONE
    }

    /// The error for a face that uses a position that is not finite.
    #[cold]
    #[inline(never)]
    fn nonfinite_vertex(&self, p: u32, line: usize) -> FileError {
        let v = self.positions[p as usize];
        self.err(
            line,
            format!(
                "the face uses vertex {} at ({}, {}, {}), which is not a finite point",
                p + 1,
                v.x,
                v.y,
                v.z
            ),
            "fix the vertex's coordinates, or remove the faces that use it",
        )
        .kind(ErrorKind::OutOfRange)
    }

    #[cold]
    #[inline(never)]
    fn out_of_range(&self, raw: i64, len: usize, what: &str, line: usize) -> FileError {
        let shown = if raw == i64::MIN { 0 } else { raw };
        self.err(
            line,
            format!(
                "{what} index {shown} is out of range: {len} {} defined before this line",
                plural(len, what)
            ),
            "refer only to earlier vertices (1-based, or negative counting back)",
        )
    }

    /// One face: its corners become vertices, the polygon triangles.
    fn face(
        &mut self,
        corners: &[[i64; 3]],
        before: [usize; 3],
        line: usize,
    ) -> Result<(), FileError> {
        self.ids.clear();
        for c in corners {
            let p = self.resolve(c[0], before[0], "vertex", line)?;
            if self.nonfinite && !self.positions[p as usize].is_finite() {
                return Err(self.nonfinite_vertex(p, line));
            }
            let t = self.resolve_attribute(c[1], before[1], "texture coordinate", line);
            let n = self.resolve_attribute(c[2], before[2], "normal", line);
            // The vertex for (p, n, t): follow p's chain.
            let mut v = self.head[p as usize];
            while v != NONE && self.vertex[v as usize] != [p, n, t] {
                v = self.next[v as usize];
            }
            if v == NONE {
                v = self.vertex.len() as u32;
                self.vertex.push([p, n, t]);
                self.next.push(self.head[p as usize]);
                self.head[p as usize] = v;
            }
            self.ids.push(v);
        }
        self.faces += 1;
        let part = &mut self.parts[self.current_part];
        let polygon = part.polygons;
        part.polygons += 1;
        if self.ids.len() == 3 {
            part.push(
                [self.ids[0], self.ids[1], self.ids[2]],
                polygon,
                self.smoothing,
            );
            return Ok(());
        }
        part.start_polygons();
        self.points.clear();
        for &v in &self.ids {
            self.points
                .push(self.positions[self.vertex[v as usize][0] as usize]);
        }
        self.local.clear();
        triangulate_polygon(&self.points, &mut self.scratch, &mut self.local);
        for t in &self.local {
            part.push(t.map(|k| self.ids[k as usize]), polygon, self.smoothing);
        }
        Ok(())
    }

    /// The parts, one per material used, each a mesh of its own vertices.
    fn finish(mut self, crease_angle_degrees: f32) -> Result<Vec<MeshPart>, FileError> {
        if self.faces == 0 {
            return Err(FileError::new(
                self.path,
                None,
                "the file has no faces",
                "export the mesh with faces ('f' lines)",
            ));
        }
        drop(std::mem::take(&mut self.head));
        drop(std::mem::take(&mut self.next));
        let mut out = Vec::new();
        let mut remap = vec![NONE; self.vertex.len()];
        let parts = std::mem::take(&mut self.parts);
        let one_part = parts.iter().filter(|p| !p.triangles.is_empty()).count() == 1;
        for (pid, part) in parts.into_iter().enumerate() {
            if part.triangles.is_empty() {
                continue;
            }
            let mesh = match one_part {
                true => self.mesh_as_read(part),
                false => Err(part),
            };
            let mesh =
                mesh.unwrap_or_else(|part| self.part_mesh(part, &mut remap, crease_angle_degrees));
            let name = &self.part_names[pid];
            out.push(MeshPart {
                name: if name.is_empty() {
                    "default".into()
                } else {
                    name.clone()
                },
                mesh,
                material: self.materials.get(name).cloned(),
                origin: self.origin.map_or(glam::DVec3::ZERO, glam::DVec3::from),
            });
        }
        Ok(out)
    }

    /// The mesh of a file of one part whose vertex k is position k with
    /// normal k (`f 1//1 2//2 3//3 …`, as many exporters write): the arrays as
    /// read are the mesh's, moved rather than gathered — the mesh of
    /// [`Self::part_mesh`] with its vertices in the file's order instead of
    /// the order of first use (so vertex k is the file's `v` number k + 1).
    /// The part back if the file is not so.
    fn mesh_as_read(&mut self, mut part: PartTriangles) -> Result<Mesh, PartTriangles> {
        let n = self.positions.len();
        if self.vertex.len() != n || self.normals.len() != n {
            return Err(part);
        }
        // As many vertices as positions, each a position with the normal of
        // its number: every position is one vertex.
        let as_read = self.vertex.par_iter().all(|v| {
            let normal = self.normals[v[0] as usize];
            v[1] == v[0] && v[2] == NONE && normal.is_finite() && normal.length_squared() > 0.0
        });
        if !as_read {
            return Err(part);
        }
        let vertex = &self.vertex;
        part.triangles
            .par_iter_mut()
            .for_each(|t| *t = t.map(|v| vertex[v as usize][0]));
        let mut normals = std::mem::take(&mut self.normals);
        normals.par_iter_mut().for_each(|n| *n = n.normalize());
        let (triangles, polygons) = part.into_mesh_arrays();
        Ok(Mesh {
            positions: std::mem::take(&mut self.positions),
            normals,
            triangles,
            polygons,
            uvs: Vec::new(),
            colors: std::mem::take(&mut self.colors),
        })
    }

    fn part_mesh(&self, mut part: PartTriangles, remap: &mut [u32], crease: f32) -> Mesh {
        // The part's vertices, in order of first use.
        let mut used: Vec<u32> = Vec::new();
        for t in &mut part.triangles {
            for v in t.iter_mut() {
                if remap[*v as usize] == NONE {
                    remap[*v as usize] = used.len() as u32;
                    used.push(*v);
                }
                *v = remap[*v as usize];
            }
        }
        for &v in &used {
            remap[v as usize] = NONE;
        }
        // Plain slices: the closures below run on other threads.
        let (vertices, positions, normals, texcoords, colors) = (
            &self.vertex[..],
            &self.positions[..],
            &self.normals[..],
            &self.texcoords[..],
            &self.colors[..],
        );
        let vertex = |i: u32| vertices[i as usize];
        let with_normals = used.iter().all(|&v| {
            let n = vertex(v)[1];
            n != NONE && {
                let n = normals[n as usize];
                n.is_finite() && n.length_squared() > 0.0
            }
        });
        let with_uvs = used.iter().any(|&v| vertex(v)[2] != NONE);
        let uv = |v: [u32; 3]| {
            if v[2] == NONE {
                Vec2::ZERO
            } else {
                texcoords[v[2] as usize]
            }
        };
        if with_normals {
            // Every corner has its normal: the vertices are the mesh's.
            let positions: Vec<Vec3> = used
                .par_iter()
                .map(|&v| positions[vertex(v)[0] as usize])
                .collect();
            let normals = used
                .par_iter()
                .map(|&v| normals[vertex(v)[1] as usize].normalize())
                .collect();
            let uvs = if with_uvs {
                used.par_iter().map(|&v| uv(vertex(v))).collect()
            } else {
                Vec::new()
            };
            let colors = if colors.is_empty() {
                Vec::new()
            } else {
                used.par_iter()
                    .map(|&v| colors[vertex(v)[0] as usize])
                    .collect()
            };
            let (triangles, polygons) = part.into_mesh_arrays();
            return Mesh {
                positions,
                normals,
                triangles,
                polygons,
                uvs,
                colors,
            };
        }
        // Normals to compute: the builder, one corner per vertex of each triangle.
        let mut b = MeshBuilder::new();
        if self.has_smoothing_groups {
            b.honour_smoothing_groups();
        }
        b.positions = used
            .iter()
            .map(|&v| self.positions[vertex(v)[0] as usize])
            .collect();
        if !self.colors.is_empty() {
            b.colors = used
                .iter()
                .map(|&v| self.colors[vertex(v)[0] as usize])
                .collect();
        }
        b.normals = self.normals.clone();
        if with_uvs {
            b.uvs = used.iter().map(|&v| uv(vertex(v))).collect();
        }
        for (k, t) in part.triangles.iter().enumerate() {
            let corner = |i: u32| {
                let n = vertex(used[i as usize])[1];
                (i, (n != NONE).then_some(n), with_uvs.then_some(i))
            };
            b.add_triangle_of_polygon(t.map(corner), part.smoothing(k), part.polygon(k));
        }
        b.polygons_are_triangles(!part.any_polygon);
        b.build(crease).0
    }
}

fn parse_float(w: &str) -> Option<f32> {
    w.parse::<f32>().ok().filter(|v| v.is_finite())
}

/// "1 vertex is", "3 vertices are", "0 normals are".
fn plural(n: usize, what: &str) -> String {
    match (n, what) {
        (1, _) => format!("1 {what} is"),
        (_, "vertex") => format!("{n} vertices are"),
        _ => format!("{n} {what}s are"),
    }
}

/// Parses MTL text into `materials`, mapping Ka/Kd/Ks/Ke/Ns/illum to the model.
///
/// `illum 0` is colour only (the surface shows Kd, unlit); `1` has no
/// highlight; `2` has one; `3` to `7` add mirror reflection with k_r = Ks.
/// A missing Ka is 0.2 · Kd. Ke is the emission k_e (≥ 0, may exceed 1).
///
/// MTL files come from other tools and are read as tinyobjloader reads them:
/// nothing in one refuses the model. Values out of range are clamped, a
/// statement that cannot be read is ignored, a texture that is missing is
/// left out — each with a warning naming the line.
fn parse_mtl(
    text: &str,
    path: &Path,
    materials: &mut HashMap<String, Material>,
    warnings: &Warnings,
) {
    struct Raw {
        name: String,
        ka: Option<Rgb>,
        kd: Option<Rgb>,
        ks: Option<Rgb>,
        ke: Option<Rgb>,
        ns: Option<f32>,
        illum: u32,
        maps: MaterialMaps,
    }
    let finish = |r: Raw| {
        let kd = r.kd.unwrap_or(Rgb::splat(0.8));
        let ks = r.ks.unwrap_or(Rgb::ZERO);
        Material {
            name: r.name,
            ka: r.ka.unwrap_or(0.2 * kd),
            kd,
            ks: if r.illum == 1 { Rgb::ZERO } else { ks },
            shininess: r.ns.unwrap_or(32.0),
            mirror: if (3..=7).contains(&r.illum) {
                ks
            } else {
                Rgb::ZERO
            },
            specular: None,
            emission: r.ke.unwrap_or(Rgb::ZERO),
            unlit: r.illum == 0,
            maps: r.maps,
        }
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut current: Option<Raw> = None;
    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let warn = |kind: &'static str, message: String, action: &str| {
            warnings.warn(path, Some(line_no), kind, message, action)
        };
        let line = raw.split('#').next().unwrap_or("").trim();
        let mut words = line.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        if keyword == "newmtl" {
            if let Some(done) = current.take() {
                materials.insert(done.name.clone(), finish(done));
            }
            current = Some(Raw {
                name: line[keyword.len()..].trim().to_string(),
                ka: None,
                kd: None,
                ks: None,
                ke: None,
                ns: None,
                illum: 2,
                maps: MaterialMaps::default(),
            });
            continue;
        }
        let Some(m) = current.as_mut() else {
            if matches!(keyword, "Ka" | "Kd" | "Ks" | "Ke" | "Ns" | "illum")
                || keyword.starts_with("map_")
            {
                warn(
                    "mtl-before-newmtl",
                    format!("'{keyword}' comes before any 'newmtl'"),
                    "it is ignored",
                );
            }
            continue;
        };
        match keyword {
            "Ka" | "Kd" | "Ks" | "Ke" => {
                let words: Vec<&str> = words.collect();
                let Some(c) = mtl_colour(keyword, &words, &warn) else {
                    continue;
                };
                // Coefficients beyond [0, 1] (a Cornell box's `Ka 20 20 20`
                // marks its light) are clamped; emission only below.
                let high = if keyword == "Ke" { f32::INFINITY } else { 1.0 };
                let clamped = c.clamp(Rgb::ZERO, Rgb::splat(high));
                if clamped != c {
                    warn(
                        "mtl-value-out-of-range",
                        format!(
                            "{keyword} {} {} {} is outside {}",
                            c.x,
                            c.y,
                            c.z,
                            if keyword == "Ke" {
                                "[0, ∞)"
                            } else {
                                "[0, 1]"
                            }
                        ),
                        &format!("clamped to {} {} {}", clamped.x, clamped.y, clamped.z),
                    );
                }
                match keyword {
                    "Ka" => m.ka = Some(clamped),
                    "Kd" => m.kd = Some(clamped),
                    "Ks" => m.ks = Some(clamped),
                    _ => m.ke = Some(clamped),
                }
            }
            "Ns" => {
                let w = words.next().unwrap_or("");
                match parse_float(w) {
                    Some(v) if v >= 0.0 => m.ns = Some(v),
                    Some(v) => {
                        warn(
                            "mtl-value-out-of-range",
                            format!("Ns {v} is negative"),
                            "clamped to 0",
                        );
                        m.ns = Some(0.0);
                    }
                    None => warn(
                        "mtl-bad-number",
                        format!("Ns '{w}' is not a finite number"),
                        "the statement is ignored (shininess 32)",
                    ),
                }
            }
            "illum" => {
                let w = words.next().unwrap_or("");
                match w.parse::<u32>() {
                    Ok(v) if v <= 10 => m.illum = v,
                    _ => warn(
                        "mtl-bad-illum",
                        format!("illum '{w}' is not an illumination model 0 to 10"),
                        "the statement is ignored (illum 2)",
                    ),
                }
            }
            "map_Kd" | "map_Ka" | "map_Ks" => {
                let rest = line[keyword.len()..].trim();
                let map = texture_statement(rest, path, line_no, warnings);
                match keyword {
                    "map_Kd" => m.maps.diffuse = map,
                    "map_Ka" => m.maps.ambient = map,
                    _ => m.maps.specular = map,
                }
            }
            // Ni, d, Tr, Tf, the PBR extension (Pr, Pm, Ps, Pc, Pcr, aniso,
            // anisor, norm, map_Pr, …), bump, disp, decal, refl and the other
            // maps: not part of this model (docs/scene-format.md).
            _ => {}
        }
    }
    if let Some(done) = current.take() {
        materials.insert(done.name.clone(), finish(done));
    }
}

/// The colour of a `Ka`, `Kd`, `Ks` or `Ke` statement: `r g b`, one number
/// for all three, or `xyz x y z` (CIE XYZ, converted to linear sRGB, the
/// primaries illume works in); `spectral file.rfl [factor]`, a word that is
/// not a number, or no number at all is warned of and ignored (`None`).
fn mtl_colour(
    keyword: &str,
    words: &[&str],
    warn: &dyn Fn(&'static str, String, &str),
) -> Option<Rgb> {
    let (xyz, numbers) = match words.first() {
        Some(&"xyz") => (true, &words[1..]),
        Some(&"spectral") => {
            warn(
                "mtl-spectral",
                format!("{keyword} spectral: a reflectance curve file"),
                "the statement is ignored (illume has no spectral colours)",
            );
            return None;
        }
        _ => (false, words),
    };
    let values: Vec<f32> = numbers
        .iter()
        .take(3)
        .map_while(|w| parse_float(w))
        .collect();
    if values.len() < numbers.len().min(3) || values.is_empty() {
        let shown = numbers
            .iter()
            .take(3)
            .copied()
            .collect::<Vec<_>>()
            .join(" ");
        warn(
            "mtl-bad-number",
            format!("{keyword} '{shown}' is not 1 or 3 finite numbers"),
            "the statement is ignored",
        );
        return None;
    }
    let c = match values.as_slice() {
        [v] => Rgb::splat(*v),
        [r, g, b, ..] => Rgb::new(*r, *g, *b),
        [a, _] => Rgb::splat(*a),
        [] => unreachable!("checked above"),
    };
    if !xyz {
        return Some(c);
    }
    // CIE XYZ (D65) to linear sRGB (IEC 61966-2-1).
    Some(Rgb::new(
        3.2406 * c.x - 1.5372 * c.y - 0.4986 * c.z,
        -0.9689 * c.x + 1.8758 * c.y + 0.0415 * c.z,
        0.0557 * c.x - 0.2040 * c.y + 1.0570 * c.z,
    ))
}

/// A `map_K?` statement's options and file: `-clamp on|off` sets the wrap
/// mode, `-s u v` and `-o u v` scale and offset the texture coordinates; the
/// other options of the format and its common extensions (`-blendu`,
/// `-blendv`, `-bm`, `-boost`, `-cc`, `-colorspace`, `-imfchan`, `-mm`,
/// `-t`, `-texres`, `-type`) are read and have no effect. The file is
/// relative to the MTL file and is read at once. What a loader would skip —
/// an unknown option, a bad option value, no file name, a texture that is
/// missing or cannot be decoded — is warned of: the option or the map is
/// left out (`None`: the material's colour alone).
fn texture_statement(
    rest: &str,
    mtl: &Path,
    line: usize,
    warnings: &Warnings,
) -> Option<TextureMap> {
    let warn = |kind: &'static str, message: String, action: &str| {
        warnings.warn(mtl, Some(line), kind, message, action)
    };
    let words: Vec<&str> = rest.split_ascii_whitespace().collect();
    let mut i = 0;
    let mut wrap = Wrap::Repeat;
    let mut scale = Vec2::ONE;
    let mut offset = Vec2::ZERO;
    // The numbers after an option, at most `most`, never the last word (the file).
    let numbers = |i: &mut usize, most: usize| -> Vec<f32> {
        let mut out = Vec::new();
        while out.len() < most
            && *i + 1 < words.len()
            && let Some(v) = parse_float(words[*i])
        {
            out.push(v);
            *i += 1;
        }
        out
    };
    // Words that take one argument, whatever it is (never the last word).
    let skip = |i: &mut usize, n: usize| *i = (*i + n).min(words.len().saturating_sub(1));
    while i + 1 < words.len() && words[i].starts_with('-') && words[i].len() > 1 {
        let option = words[i];
        i += 1;
        match option {
            "-clamp" => {
                // Its value, never the last word (the file).
                let value = (i + 1 < words.len()).then(|| words[i]);
                match value {
                    Some("on") => wrap = Wrap::Clamp,
                    Some("off") => wrap = Wrap::Repeat,
                    other => warn(
                        "mtl-bad-texture-option",
                        format!(
                            "-clamp '{}' is neither 'on' nor 'off'",
                            other.unwrap_or_default()
                        ),
                        "the option is ignored (the texture repeats)",
                    ),
                }
                i += value.is_some() as usize;
            }
            "-blendu" | "-blendv" | "-cc" | "-bm" | "-boost" | "-texres" | "-imfchan"
            | "-colorspace" | "-type" => skip(&mut i, 1),
            "-mm" => {
                numbers(&mut i, 2);
            }
            "-s" | "-o" => {
                let v = numbers(&mut i, 3);
                if v.is_empty() {
                    warn(
                        "mtl-bad-texture-option",
                        format!("{option} has no numbers"),
                        "the option is ignored",
                    );
                    continue;
                }
                let uv = Vec2::new(
                    v[0],
                    *v.get(1).unwrap_or(&if option == "-s" { 1.0 } else { 0.0 }),
                );
                if option == "-s" {
                    scale = uv;
                } else {
                    offset = uv;
                }
            }
            "-t" => {
                numbers(&mut i, 3);
            }
            _ => {
                // Unknown: its values, if numbers or on/off, go with it.
                while i + 1 < words.len()
                    && (parse_float(words[i]).is_some() || matches!(words[i], "on" | "off"))
                {
                    i += 1;
                }
                warn(
                    "mtl-unknown-texture-option",
                    format!("unknown texture option '{option}'"),
                    "it is ignored",
                );
            }
        }
    }
    let name = words.get(i..).map(|w| w.join(" ")).unwrap_or_default();
    if name.is_empty() {
        warn(
            "mtl-bad-texture-option",
            "the statement names no texture file".into(),
            "it is ignored",
        );
        return None;
    }
    let file = mtl
        .parent()
        .unwrap_or(Path::new(""))
        .join(name.replace('\\', "/"));
    let texture = match super::load_texture(&file) {
        Ok(t) => t,
        Err(e) => {
            let (kind, why) = match file.is_file() {
                true => ("mtl-bad-texture", e.message),
                false => ("mtl-missing-texture", "the file does not exist".to_string()),
            };
            warn(
                kind,
                format!("texture {}: {why}", file.display()),
                "the material is drawn with its colour alone",
            );
            return None;
        }
    };
    Some(TextureMap {
        texture,
        wrap: [wrap; 2],
        source: file.display().to_string(),
        // In OBJ's coordinates (v up) u' = s·u + o; rows count down, v = 1 − v_obj.
        transform: Some((scale, Vec2::new(offset.x, 1.0 - offset.y - scale.y)))
            .filter(|_| scale != Vec2::ONE || offset != Vec2::ZERO),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // The loaders as most tests call them, their warnings dropped; the tests
    // of warnings call `super::` with a collector.
    fn load_obj(
        text: &str,
        path: &Path,
        crease: f32,
        read_mtl: Option<&MtlReader>,
    ) -> Result<Vec<MeshPart>, FileError> {
        super::load_obj(text, path, crease, read_mtl, &Warnings::new())
    }

    fn load_obj_file(
        path: &Path,
        crease: f32,
        read_mtl: Option<&MtlReader>,
    ) -> Result<Vec<MeshPart>, FileError> {
        super::load_obj_file(path, crease, read_mtl, &Warnings::new())
    }

    fn load_obj_blocks(
        path: &Path,
        crease: f32,
        read_mtl: Option<&MtlReader>,
        block: usize,
    ) -> Result<Vec<MeshPart>, FileError> {
        super::load_obj_blocks(path, crease, read_mtl, block, &Warnings::new())
    }

    /// What the general path of [`parse_piece`] records for one corner.
    fn general_corner(w: &[u8]) -> Option<[i64; 3]> {
        let mut c = [0i64; 3];
        let mut fields = w.split(|&b| b == b'/');
        for (k, slot) in c.iter_mut().enumerate() {
            let Some(f) = fields.next() else { break };
            if f.is_empty() {
                if k == 0 {
                    return None;
                }
                continue;
            }
            *slot = match integer(f)? {
                0 => i64::MIN,
                i => i,
            };
        }
        Some(c)
    }

    #[test]
    fn a_mesh_used_as_read_is_the_general_paths_mesh() {
        static NO_WARNINGS: std::sync::LazyLock<Warnings> = std::sync::LazyLock::new(Warnings::new);
        let path = Path::new("m.obj");
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvn 0 0 2\nvn 0 0 1\nvn 0 1 1\nvn 1 0 1\n";
        let stitched = |faces: &str| {
            let mut s = Stitcher::new(path, None, &NO_WARNINGS);
            s.block(format!("{text}{faces}").as_bytes()).unwrap();
            let part = std::mem::take(&mut s.parts[0]);
            (s, part)
        };
        for (faces, as_read) in [
            ("f 1//1 2//2 3//3\nf 2//2 4//4 3//3\n", true),
            ("f 1//1 2//2 3//3 4//4\n", true),
            ("f 2//2 1//1 3//3\nf 2//2 4//4 3//3\n", true),
            // A normal shared, or a position unused: the general path.
            ("f 1//1 2//1 3//3\nf 2//2 4//4 3//3\n", false),
            ("f 1//1 2//2 3//3\n", false),
        ] {
            let (mut s, part) = stitched(faces);
            let fast = s.mesh_as_read(part);
            assert_eq!(fast.is_ok(), as_read, "{faces}");
            let Ok(fast) = fast else { continue };
            let (general_s, part) = stitched(faces);
            let mut remap = vec![NONE; general_s.vertex.len()];
            let general = general_s.part_mesh(part, &mut remap, 60.0);
            // The same triangles, corner for corner; vertex k is the file's k.
            assert_eq!(fast.positions.len(), general.positions.len());
            for (a, b) in fast.triangles.iter().zip(&general.triangles) {
                for (&i, &j) in a.iter().zip(b) {
                    assert_eq!(fast.positions[i as usize], general.positions[j as usize]);
                    assert_eq!(fast.normals[i as usize], general.normals[j as usize]);
                }
            }
            assert_eq!(fast.triangles.len(), general.triangles.len());
            assert_eq!(fast.positions[1], Vec3::X);
            assert_eq!(fast.polygons, general.polygons, "{faces}");
            assert!(fast.uvs.is_empty() && general.uvs.is_empty());
        }
    }

    #[test]
    fn the_corner_fast_path_records_what_the_general_path_does() {
        let parts: [&[u8]; 9] = [
            b"1",
            b"23",
            b"-4",
            b"0",
            b"",
            b"+5",
            b"x",
            b"1234567890",
            b"-",
        ];
        let mut checked = 0;
        for a in parts {
            for sep1 in [&b""[..], b"/"] {
                for b in parts {
                    for sep2 in [&b""[..], b"/", b"//"] {
                        for c in parts {
                            let w = [a, sep1, b, sep2, c].concat();
                            if w.is_empty() {
                                continue;
                            }
                            let line = [b"  ", &w[..], b" 7"].concat();
                            let mut at = 0;
                            if let Some(fast) = plain_corner(&line, &mut at) {
                                assert_eq!(Some(fast), general_corner(&w), "{:?}", text(&w));
                                assert_eq!(at, 2 + w.len());
                                checked += 1;
                            } else {
                                assert_eq!(at, 0);
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    #[test]
    fn errors_deep_in_a_large_file_name_their_line() {
        // Several megabytes: the text is parsed in pieces on several threads.
        let mut text = String::new();
        let mut lines = 0;
        while text.len() < 5 * MIN_PIECE {
            text.push_str("v 0.125 0.25 0.5\nvn 0 0 1\n# a comment line\n");
            lines += 3;
        }
        text.push_str("f 1//1 2//2 3//3\n");
        let good = load_obj(&text, Path::new("big.obj"), 60.0, None).unwrap();
        assert_eq!(good[0].mesh.triangles.len(), 1);
        for (bad, what) in [
            ("v 1 2 nope\n", "'nope' is not a finite number"),
            (
                "f 1 2 999999999\n",
                "vertex index 999999999 is out of range",
            ),
            ("f 1 0 2\n", "vertex index 0 is out of range"),
        ] {
            let e =
                load_obj(&format!("{text}{bad}"), Path::new("big.obj"), 60.0, None).unwrap_err();
            assert_eq!(e.line, Some(lines + 2), "{bad}: {e}");
            assert!(e.message.contains(what), "{e}");
            // The same through the file reader, in blocks.
            let dir = std::env::temp_dir().join(format!("illume-objbig-{}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join("big.obj");
            std::fs::write(&path, format!("{text}{bad}")).unwrap();
            let e = load_obj_file(&path, 60.0, None).unwrap_err();
            assert_eq!(e.line, Some(lines + 2), "{bad}: {e}");
            // In blocks much smaller than the file.
            let e = load_obj_blocks(&path, 60.0, None, 100_000).unwrap_err();
            assert_eq!(e.line, Some(lines + 2), "{bad}, in blocks: {e}");
            std::fs::write(&path, &text).unwrap();
            let parts = load_obj_blocks(&path, 60.0, None, 100_000).unwrap();
            assert_eq!(parts[0].mesh.positions, good[0].mesh.positions);
            std::fs::remove_dir_all(&dir).unwrap();
        }
        // Blocks shorter than a line, on a small file.
        let dir = std::env::temp_dir().join(format!("illume-objsmall-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("small.obj");
        std::fs::write(
            &path,
            "v 0 0 0\nv 1 0 0 # a long comment here\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
        )
        .unwrap();
        let e = load_obj_blocks(&path, 60.0, None, 7).unwrap_err();
        assert_eq!(e.line, Some(5), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
        // Relative indices across pieces.
        let rel = load_obj(
            &format!("{text}f -3//-1 -2//-1 -1//-1\n"),
            Path::new("r.obj"),
            60.0,
            None,
        )
        .unwrap();
        assert_eq!(rel[0].mesh.triangles.len(), 2);
    }

    #[test]
    fn texture_statements_read_their_options() {
        let dir = std::env::temp_dir().join(format!("illume-mtl-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut png = Vec::new();
        {
            let mut e = png::Encoder::new(&mut png, 1, 1);
            e.set_color(png::ColorType::Rgb);
            e.write_header()
                .unwrap()
                .write_image_data(&[1, 2, 3])
                .unwrap();
        }
        std::fs::write(dir.join("t.png"), &png).unwrap();
        let mtl = dir.join("m.mtl");
        let w = Warnings::new();
        let map = texture_statement("-s 2 2 -o 0.5 0 -bm 1 -clamp on t.png", &mtl, 1, &w).unwrap();
        assert_eq!(map.wrap, [Wrap::Clamp; 2]);
        // OBJ's u' = 2u + 0.5, v' = 2v; rows count down: v_img' = 1 − 2·(1 − v_img).
        assert_eq!(
            map.transform,
            Some((Vec2::new(2.0, 2.0), Vec2::new(0.5, -1.0)))
        );
        let plain = texture_statement("t.png", &mtl, 2, &w).unwrap();
        assert_eq!((plain.wrap, plain.transform), ([Wrap::Repeat; 2], None));
        // Options of other tools are read and have no effect.
        let other = texture_statement(
            "-colorspace sRGB -type sphere -texres 512 t.png",
            &mtl,
            3,
            &w,
        );
        assert_eq!(other.unwrap().transform, None);
        assert!(w.is_empty(), "{:?}", w.take());
        // Unknown options and bad values are skipped with a warning; the map stays.
        let map = texture_statement("-zz 1 2 t.png", &mtl, 4, &w).unwrap();
        assert_eq!(map.wrap, [Wrap::Repeat; 2]);
        let said = w.take();
        assert_eq!(
            (said[0].kind, said[0].line),
            ("mtl-unknown-texture-option", Some(4))
        );
        assert!(said[0].message.contains("'-zz'"), "{}", said[0]);
        assert!(texture_statement("-clamp maybe t.png", &mtl, 5, &w).is_some());
        assert!(w.take()[0].message.contains("'on' nor 'off'"));
        // A missing texture: the material keeps its colour.
        assert!(texture_statement("-clamp on gone.png", &mtl, 6, &w).is_none());
        let said = w.take();
        assert_eq!(
            (said[0].kind, said[0].line),
            ("mtl-missing-texture", Some(6))
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn texture_coordinates_and_vertex_colours_reach_the_mesh() {
        let text = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n";
        let parts = load_obj(text, Path::new("c.obj"), 60.0, None).unwrap();
        let m = &parts[0].mesh;
        // A vertex without a colour is white; v counts down in the mesh.
        let at = |p: Vec3| m.positions.iter().position(|q| *q == p).unwrap();
        assert_eq!(m.colors[at(Vec3::ZERO)], Rgb::new(1.0, 0.0, 0.0));
        assert_eq!(m.colors[at(Vec3::Y)], Rgb::ONE);
        assert_eq!(m.uvs[at(Vec3::Y)], Vec2::new(0.0, 0.0));
        assert_eq!(m.uvs[at(Vec3::ZERO)], Vec2::new(0.0, 1.0));
        let w = Warnings::new();
        let text = "v 0 0 0 1 x 0\nv 1 0 0 0 1 0\nv 0 1 0\nf 1 2 3\n";
        let parts = super::load_obj(text, Path::new("c.obj"), 60.0, None, &w).unwrap();
        assert_eq!(parts[0].mesh.colors[0], Rgb::ONE);
        let said = w.take();
        assert_eq!(
            (said[0].kind, said[0].line),
            ("obj-bad-vertex-colour", Some(1))
        );
        assert!(said[0].message.contains("vertex colour 'x'"), "{}", said[0]);
    }

    #[test]
    fn quads_negative_indices_and_crlf() {
        let text = "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nf -4 -3 -2 -1\r\n";
        let parts = load_obj(text, Path::new("q.obj"), 60.0, None).unwrap();
        assert_eq!(parts.len(), 1);
        let m = &parts[0].mesh;
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.polygons, vec![0, 0]);
        assert!(m.normals.iter().all(|n| n.distance(Vec3::Z) < 1e-6));
    }

    #[test]
    fn smoothing_groups_decide_computed_normals() {
        let cube = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n";
        let faces = "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 4 8 7 3\nf 1 5 8 4\nf 2 3 7 6\n";
        // No smoothing groups: the 60° crease keeps the cube sharp (24 vertices).
        let sharp = load_obj(&format!("{cube}{faces}"), Path::new("c.obj"), 60.0, None).unwrap();
        assert_eq!(sharp[0].mesh.positions.len(), 24);
        // One smoothing group over all faces: smooth despite the crease angle (8 vertices).
        let smooth = load_obj(
            &format!("{cube}s 1\n{faces}"),
            Path::new("c.obj"),
            60.0,
            None,
        )
        .unwrap();
        assert_eq!(smooth[0].mesh.positions.len(), 8);
        // 's off' for all faces: sharp, even with a crease angle that would smooth.
        let off = load_obj(
            &format!("{cube}s 1\ns off\n{faces}"),
            Path::new("c.obj"),
            120.0,
            None,
        )
        .unwrap();
        assert_eq!(
            off[0].mesh.positions.len(),
            8 * 3,
            "smoothing groups are in the file, so s off means flat"
        );
    }

    #[test]
    fn file_normals_are_used() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 2\nvt 0 0\nf 1/1/1 2/1/1 3//1\n";
        let parts = load_obj(text, Path::new("n.obj"), 60.0, None).unwrap();
        assert!(parts[0].mesh.normals.iter().all(|n| *n == Vec3::Z));
    }

    #[test]
    fn bad_index_names_the_line() {
        let text = "v 0 0 0\nv 1 0 0\n\nf 1 2 3\n";
        let e = load_obj(text, Path::new("bad.obj"), 60.0, None).unwrap_err();
        assert_eq!(e.line, Some(4));
        assert!(e.message.contains("out of range"), "{e}");
    }

    #[test]
    fn mtl_maps_to_the_model() {
        let mtl = "newmtl red\nKa 0.1 0 0\nKd 0.8 0.1 0.1\nKs 0.5 0.5 0.5\nNs 40\nillum 2\n\
                   newmtl flat\nKd 0.2 0.4 0.6\nillum 0\nnewmtl mirror\nKs 0.9 0.9 0.9\nillum 3\n";
        let read = |_: &Path| Ok(mtl.to_string());
        let text = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\nusemtl flat\nf 1 3 2\nusemtl mirror\nf 1 2 3\n";
        let parts = load_obj(text, Path::new("m.obj"), 60.0, Some(&read)).unwrap();
        assert_eq!(parts.len(), 3);
        let red = parts[0].material.as_ref().unwrap();
        assert_eq!(
            (red.ka, red.kd, red.ks, red.shininess),
            (
                Rgb::new(0.1, 0.0, 0.0),
                Rgb::new(0.8, 0.1, 0.1),
                Rgb::splat(0.5),
                40.0
            )
        );
        let flat = parts[1].material.as_ref().unwrap();
        assert!(flat.unlit && flat.kd == Rgb::new(0.2, 0.4, 0.6));
        let mirror = parts[2].material.as_ref().unwrap();
        assert_eq!(mirror.mirror, Rgb::splat(0.9));
    }

    #[test]
    fn mtllib_may_name_several_files() {
        let read = |p: &Path| match p.file_name().and_then(|n| n.to_str()) {
            Some("a.mtl") => Ok("newmtl a\nKd 1 0 0\n".to_string()),
            Some("b.mtl") => Ok("newmtl b\nKd 0 1 0\n".to_string()),
            _ => Err(FileError::new(p, None, "no such file", "")),
        };
        let text = "mtllib a.mtl b.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl b\nf 1 2 3\n";
        let parts = load_obj(text, Path::new("m.obj"), 60.0, Some(&read)).unwrap();
        assert_eq!(
            parts[0].material.as_ref().unwrap().kd,
            Rgb::new(0.0, 1.0, 0.0)
        );
        // A missing one is a warning; the faces of its materials get the default.
        let (parts, said) = warned(
            "mtllib a.mtl b.mtl c.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl b\nf 1 2 3\nusemtl c1\nf 1 3 2\n",
            &read,
        );
        let parts = parts.unwrap();
        assert_eq!(
            parts[0].material.as_ref().unwrap().kd,
            Rgb::new(0.0, 1.0, 0.0)
        );
        assert!(parts[1].material.is_none());
        let kinds: Vec<_> = said.iter().map(|w| (w.kind, w.line)).collect();
        assert_eq!(
            kinds,
            [
                ("obj-missing-mtl", Some(1)),
                ("obj-undefined-material", Some(7))
            ]
        );
        assert!(said[0].message.contains("c.mtl"), "{}", said[0]);
    }

    #[test]
    fn mtllib_names_split_at_spaces_unless_a_file_has_them() {
        let files = ["my file.mtl", "b.mtl", "odd name.mtl"];
        let exists = |n: &str| files.contains(&n);
        assert_eq!(mtllib_names("a.mtl b.mtl", exists), ["a.mtl", "b.mtl"]);
        assert_eq!(
            mtllib_names("my file.mtl b.mtl", exists),
            ["my file.mtl", "b.mtl"]
        );
        assert_eq!(mtllib_names("odd\\ name.mtl", exists), ["odd name.mtl"]);
        assert_eq!(mtllib_names("  x.mtl\ty.mtl ", exists), ["x.mtl", "y.mtl"]);
        assert!(mtllib_names("", exists).is_empty());
    }

    /// The OBJ text loaded with MTL files from `read`, and its warnings.
    fn warned(
        text: &str,
        read: &MtlReader,
    ) -> (Result<Vec<MeshPart>, FileError>, Vec<crate::io::Warning>) {
        let w = Warnings::new();
        let parts = super::load_obj(text, Path::new("m.obj"), 60.0, Some(read), &w);
        (parts, w.take())
    }

    const TRIANGLE_A: &str = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";

    #[test]
    fn counts_and_mtl_numbers_are_worded_right() {
        let e = load_obj("v 0 0 0\nf 1 2 3\n", Path::new("m.obj"), 60.0, None).unwrap_err();
        assert!(e.message.contains("1 vertex is defined"), "{e}");
        let e = load_obj(
            "v 0 0 0\nv 0 0 0\nf 1 2 3\n",
            Path::new("m.obj"),
            60.0,
            None,
        )
        .unwrap_err();
        assert!(e.message.contains("2 vertices are defined"), "{e}");
        // MTL numbers that cannot be read: the statement is ignored, with its line.
        let mtl = |text: &'static str| move |_: &Path| Ok(text.to_string());
        let (parts, said) = warned(TRIANGLE_A, &mtl("newmtl a\nKs nan 0 0\nKd 0.5\n"));
        assert_eq!(parts.unwrap()[0].material.as_ref().unwrap().ks, Rgb::ZERO);
        assert_eq!((said[0].kind, said[0].line), ("mtl-bad-number", Some(2)));
        assert!(said[0].message.contains("'nan 0 0'"), "{}", said[0]);
        let (parts, said) = warned(TRIANGLE_A, &mtl("newmtl a\nNs 1e39\n"));
        assert_eq!(parts.unwrap()[0].material.as_ref().unwrap().shininess, 32.0);
        assert_eq!((said[0].kind, said[0].line), ("mtl-bad-number", Some(2)));
    }

    #[test]
    fn out_of_range_coefficients_are_clamped_and_unused_nan_is_harmless() {
        // A Cornell box's light: `Ka 20 20 20`.
        let read = |_: &Path| Ok("newmtl a\nKa 20 20 20\nKd 1.5 -1 0.5\nKs 2\n".to_string());
        let (parts, said) = warned(TRIANGLE_A, &read);
        let m = parts.unwrap()[0].material.clone().unwrap();
        assert_eq!(
            (m.ka, m.kd, m.ks),
            (Rgb::ONE, Rgb::new(1.0, 0.0, 0.5), Rgb::ONE)
        );
        assert_eq!(said.len(), 1, "{said:?}");
        assert_eq!(
            (said[0].kind, said[0].line, said[0].more),
            ("mtl-value-out-of-range", Some(2), 2)
        );
        assert!(
            said[0].message.contains("Ka 20 20 20 is outside [0, 1]"),
            "{}",
            said[0]
        );
        assert!(said[0].action.contains("clamped to 1 1 1"), "{}", said[0]);
        // A non-finite position no face uses is harmless; one a face uses is refused.
        let parts = load_obj(
            "v 0 nan 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 2 3 4\n",
            Path::new("m.obj"),
            60.0,
            None,
        );
        assert_eq!(parts.unwrap()[0].mesh.triangles.len(), 1);
        let e = load_obj(
            "v 0 inf 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
            Path::new("m.obj"),
            60.0,
            None,
        )
        .unwrap_err();
        assert_eq!((e.line, e.kind), (Some(4), ErrorKind::OutOfRange), "{e}");
        assert!(e.message.contains("vertex 1"), "{e}");
    }

    #[test]
    fn what_peers_skip_is_skipped_with_a_warning() {
        let none = |_: &Path| Err(FileError::new(Path::new("x"), None, "no", ""));
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1\n\
                    l 1 2\np 3\nvp 0.5 0.5\ncstype bspline\n\
                    s on\nf 1/1/1 2/2/2 3/3/3\nf 1 2\ns smooth\nf 2 4 3\nf 1/9 2/9 3/9\n";
        let (parts, said) = warned(text, &none);
        let parts = parts.unwrap();
        assert_eq!(parts[0].mesh.triangles.len(), 3);
        // `v 1 1`: z = 0; no vn lines, so the normals are computed (unit length).
        assert_eq!(parts[0].mesh.positions.len(), 4);
        assert!(
            parts[0]
                .mesh
                .normals
                .iter()
                .all(|n| (n.length() - 1.0).abs() < 1e-5)
        );
        let kinds: Vec<_> = said
            .iter()
            .map(|w| (w.line.unwrap(), w.kind, w.more))
            .collect();
        assert_eq!(
            kinds,
            [
                (4, "obj-short-vertex", 0),
                (5, "obj-lines-points", 1),
                (7, "obj-free-form", 1),
                (10, "obj-bad-texcoord-index", 5),
                (10, "obj-bad-normal-index", 2),
                (11, "obj-short-face", 0),
                (12, "obj-bad-smoothing-group", 0),
            ]
        );
        assert!(said[3].message.contains("no 'vt' lines"), "{}", said[3]);
        assert!(said[4].action.contains("normal computed"), "{}", said[4]);
    }

    #[test]
    fn ke_is_the_emission() {
        let mtl = "newmtl lamp\nKd 0.78 0.78 0.78\nKe 17 12 4\nnewmtl grey\nKe 0.25\nnewmtl plain\nKd 1 1 1\n";
        let read = |_: &Path| Ok(mtl.to_string());
        let text = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl lamp\nf 1 2 3\nusemtl grey\nf 1 3 2\nusemtl plain\nf 1 2 3\n";
        let parts = load_obj(text, Path::new("m.obj"), 60.0, Some(&read)).unwrap();
        let emission: Vec<Rgb> = parts
            .iter()
            .map(|p| p.material.as_ref().unwrap().emission)
            .collect();
        assert_eq!(
            emission,
            [Rgb::new(17.0, 12.0, 4.0), Rgb::splat(0.25), Rgb::ZERO]
        );
        for (bad, kind, emission) in [
            (
                "Ke -1 0.5 0",
                "mtl-value-out-of-range",
                Rgb::new(0.0, 0.5, 0.0),
            ),
            ("Ke", "mtl-bad-number", Rgb::ZERO),
        ] {
            let read = |_: &Path| Ok(format!("newmtl a\n{bad}\n"));
            let (parts, said) = warned(TRIANGLE_A, &read);
            assert_eq!(
                parts.unwrap()[0].material.as_ref().unwrap().emission,
                emission
            );
            assert_eq!((said[0].kind, said[0].line), (kind, Some(2)), "{bad}");
        }
    }
}
