//! The piece parser: one piece of a block (whole lines) parsed into its
//! positions, normals, texture coordinates and face records, in parallel
//! with the other pieces, with what it noted for warnings and errors; the
//! fast paths for numbers and corners as exporters write them.

use super::*;

/// Absent index (OBJ indices are never 0).
pub(super) const NONE: u32 = u32::MAX;

/// A statement that changes the parser's state, between faces.
pub(super) enum Event {
    Usemtl(String),
    Smoothing(u32),
    Mtllib(String),
}

/// A face of a piece: where its corners end, the counts of each kind of
/// vertex data before its line (for range checks and relative indices), and
/// its line within the piece (0-based).
pub(super) struct FaceRecord {
    pub(super) corners_end: u32,
    pub(super) v: u32,
    pub(super) vt: u32,
    pub(super) vn: u32,
    pub(super) line: u32,
}

/// One piece of a block, parsed on its own.
#[derive(Default)]
pub(super) struct Piece {
    /// Line ends in the piece.
    pub(super) lines: u32,
    pub(super) positions: Vec<Vec3>,
    /// Vertex colours, as long as `positions` once any vertex of the piece has one.
    pub(super) colors: Vec<Rgb>,
    pub(super) normals: Vec<Vec3>,
    pub(super) texcoords: Vec<Vec2>,
    /// Raw (position, texcoord, normal) indices as written; 0 = absent.
    pub(super) corners: Vec<[i64; 3]>,
    pub(super) faces: Vec<FaceRecord>,
    /// Events, each before face `.0` of the piece, at line `.1`.
    pub(super) events: Vec<(u32, u32, Event)>,
    /// The first error: its line in the piece, message, fix.
    pub(super) error: Option<(u32, String, String)>,
    /// What was repaired: the first of each kind in the piece, with a count.
    pub(super) notes: Vec<Note>,
    /// Whether a position has a coordinate that is NaN or infinite (refused
    /// only where a face uses it).
    pub(super) nonfinite: bool,
}

/// A repair made while parsing a piece, reported as a [`crate::io::Warning`]
/// when the piece is stitched (then its line is known in the file).
pub(super) struct Note {
    pub(super) line: u32,
    pub(super) kind: &'static str,
    pub(super) message: String,
    pub(super) action: &'static str,
    pub(super) more: usize,
}

/// Records a repair, once per kind per piece: the message is only worded
/// for the first (a file of a million `l` lines words one).
#[cold]
pub(super) fn note(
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
    pub(super) fn clear(&mut self) {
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
pub(super) fn pieces(block: &[u8]) -> Vec<&[u8]> {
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
pub(super) fn word<'a>(line: &'a [u8], at: &mut usize) -> Option<&'a [u8]> {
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
pub(super) const SMOOTH_ON: u32 = 1;

/// Why [`floats`] could not fill its numbers.
pub(super) enum FloatsError {
    /// The line ended after this many numbers, fewer than required.
    Short(usize),
    /// A word is not a number: the message and the fix.
    Bad(String, &'static str),
}

impl FloatsError {
    /// The message and fix, for a line that is not repaired.
    pub(super) fn into_message(self, what: &str, needed: usize) -> (String, &'static str) {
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
pub(super) fn floats(
    line: &[u8],
    at: &mut usize,
    out: &mut [f32],
    required: usize,
    what: &str,
    fix: &'static str,
) -> Result<(), FloatsError> {
    for k in 0..out.len() {
        if let Some(v) = crate::io::decimal::plain_f32(line, at) {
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
pub(super) fn plain_corner(line: &[u8], at: &mut usize) -> Option<[i64; 3]> {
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

/// A decimal integer with an optional sign, if `w` is one (and fits).
#[inline]
pub(super) fn integer(w: &[u8]) -> Option<i64> {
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
pub(super) fn number(w: &[u8]) -> Option<f32> {
    fast_float2::parse::<f32, _>(w)
        .ok()
        .filter(|v| v.is_finite())
}

/// Bytes as text; bytes that are not UTF-8 (Latin-1 names) read as Latin-1,
/// as MTL files are read, so the names match.
pub(super) fn text(w: &[u8]) -> String {
    crate::io::text_from_bytes_lenient(w)
}

/// Parses one piece: vertex data, faces (raw) and state changes.
pub(super) fn parse_piece(bytes: &[u8], p: &mut Piece, origin: Option<[f64; 3]>) {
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
