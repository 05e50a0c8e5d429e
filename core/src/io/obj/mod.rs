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

mod mtl;
mod piece;
mod stitch;

use super::{ErrorKind, FileError, MeshPart, Warnings};
use crate::math::Rgb;
use crate::scene::{
    Material, MaterialMaps, Mesh, MeshBuilder, TextureMap, Wrap, triangulate_polygon,
};
use glam::{Vec2, Vec3};
use mtl::*;
use piece::*;
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;
use stitch::*;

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
