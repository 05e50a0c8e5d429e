//! Wavefront OBJ with MTL materials.
//!
//! Hand-written rather than tobj because users need errors with line numbers
//! (tobj reports none) and because smoothing groups (`s`), which tobj drops,
//! decide where computed normals are sharp. One pass over the text; faces are
//! kept flat and split by material at the end, one [`MeshPart`] per material.

use super::{ErrorKind, FileError, MeshPart};
use crate::math::Rgb;
use crate::scene::{Material, MaterialMaps, MeshBuilder, TextureMap, Wrap};
use glam::{Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

/// Reads MTL files named by `mtllib`.
pub type MtlReader<'a> = dyn Fn(&Path) -> Result<String, FileError> + 'a;

/// Parses OBJ text from `path`. With `read_mtl`, `mtllib` files are read and
/// each `usemtl` material becomes the part's material; without it, `mtllib`
/// is ignored (the scene gives the material).
pub fn load_obj(
    text: &str,
    path: &Path,
    crease_angle_degrees: f32,
    read_mtl: Option<&MtlReader>,
) -> Result<Vec<MeshPart>, FileError> {
    // Without this, a byte-order mark would hide the first line's keyword.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err =
        |line: usize, message: String, fix: &str| FileError::new(path, Some(line), message, fix);
    let mut positions: Vec<Vec3> = Vec::new();
    let mut normals: Vec<Vec3> = Vec::new();
    let mut texcoords: Vec<Vec2> = Vec::new();
    // Vertex colours (`v x y z r g b`), one per position once any vertex has one.
    let mut colors: Vec<Rgb> = Vec::new();
    let mut materials: HashMap<String, Material> = HashMap::new();
    let mut mtl_loaded = false;
    // Parts by material name ("" = none).
    let mut part_names: Vec<String> = vec![String::new()];
    let mut part_of: HashMap<String, u16> = HashMap::from([(String::new(), 0)]);
    let mut current_part = 0u16;
    let mut smoothing = 0u32;
    let mut has_smoothing_groups = false;
    // Faces, flat.
    let mut face_part: Vec<u16> = Vec::new();
    let mut face_smoothing: Vec<u32> = Vec::new();
    let mut face_start: Vec<u32> = Vec::new();
    let mut corners: Vec<(u32, u32, u32)> = Vec::new();

    for (index, raw) in text.lines().enumerate() {
        let line_no = index + 1;
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_ascii_whitespace();
        let keyword = words.next().unwrap_or("");
        match keyword {
            "v" | "vn" => {
                let mut xyz = [0.0f32; 3];
                for (k, c) in xyz.iter_mut().enumerate() {
                    let w = words.next().ok_or_else(|| {
                        err(
                            line_no,
                            format!("'{keyword}' needs 3 numbers, found {k}"),
                            "write x y z",
                        )
                    })?;
                    *c = parse_float(w).ok_or_else(|| {
                        err(
                            line_no,
                            format!("'{w}' is not a finite number"),
                            "write a decimal number such as 0.5",
                        )
                    })?;
                }
                if keyword == "v" {
                    positions.push(Vec3::from(xyz));
                    // `v x y z r g b`: a vertex colour (a fourth number alone is a weight w).
                    let rest: Vec<&str> = words.collect();
                    if rest.len() >= 3 {
                        let mut rgb = [0.0f32; 3];
                        for (c, w) in rgb.iter_mut().zip(&rest) {
                            *c = parse_float(w).filter(|v| *v >= 0.0).ok_or_else(|| {
                                err(
                                    line_no,
                                    format!("vertex colour '{w}' is not a finite number ≥ 0"),
                                    "write 'v x y z r g b' with colours between 0 and 1",
                                )
                            })?;
                        }
                        if colors.is_empty() {
                            colors = vec![Rgb::ONE; positions.len() - 1];
                        }
                        colors.push(Rgb::from(rgb));
                    } else if !colors.is_empty() {
                        colors.push(Rgb::ONE);
                    }
                } else {
                    normals.push(Vec3::from(xyz));
                }
            }
            "vt" => {
                let mut uv = [0.0f32; 2];
                for (k, c) in uv.iter_mut().enumerate() {
                    let Some(w) = words.next() else {
                        if k == 1 {
                            break; // 'vt u' alone: v = 0
                        }
                        return Err(err(
                            line_no,
                            "'vt' needs 2 numbers, found 0".into(),
                            "write vt u v",
                        ));
                    };
                    *c = parse_float(w).ok_or_else(|| {
                        err(
                            line_no,
                            format!("'{w}' is not a finite number"),
                            "write a decimal number such as 0.5",
                        )
                    })?;
                }
                // OBJ counts v up from the bottom of the image; textures count rows down.
                texcoords.push(Vec2::new(uv[0], 1.0 - uv[1]));
            }
            "f" => {
                face_part.push(current_part);
                face_smoothing.push(smoothing);
                face_start.push(corners.len() as u32);
                let mut count = 0;
                for w in words {
                    let mut fields = w.split('/');
                    let resolve = |field: Option<&str>,
                                   len: usize,
                                   what: &str|
                     -> Result<Option<u32>, FileError> {
                        let Some(f) = field.filter(|f| !f.is_empty()) else {
                            return Ok(None);
                        };
                        let i: i64 = f.parse().map_err(|_| {
                            err(
                                line_no,
                                format!("'{w}' is not a valid face vertex"),
                                "write v, v/vt, v//vn or v/vt/vn with integer indices",
                            )
                        })?;
                        let resolved = if i > 0 { i - 1 } else { len as i64 + i };
                        if i == 0 || resolved < 0 || resolved >= len as i64 {
                            return Err(err(
                                line_no,
                                format!(
                                    "{what} index {i} is out of range: {len} {} defined before this line",
                                    plural(len, what)
                                ),
                                "refer only to earlier vertices (1-based, or negative counting back)",
                            ));
                        }
                        Ok(Some(resolved as u32))
                    };
                    let p =
                        resolve(fields.next(), positions.len(), "vertex")?.ok_or_else(|| {
                            err(
                                line_no,
                                format!("'{w}' has no vertex index"),
                                "write v, v/vt, v//vn or v/vt/vn",
                            )
                        })?;
                    let t = resolve(fields.next(), texcoords.len(), "texture coordinate")?;
                    let n = resolve(fields.next(), normals.len(), "normal")?;
                    corners.push((p, n.unwrap_or(u32::MAX), t.unwrap_or(u32::MAX)));
                    count += 1;
                }
                if count < 3 {
                    return Err(err(
                        line_no,
                        format!("a face needs at least 3 vertices, this one has {count}"),
                        "remove the line or add the missing vertices",
                    ));
                }
            }
            "s" => {
                has_smoothing_groups = true;
                let w = words.next().unwrap_or("off");
                smoothing = if w == "off" {
                    0
                } else {
                    w.parse().map_err(|_| {
                        err(
                            line_no,
                            format!("smoothing group '{w}' is not a number"),
                            "write 's N' or 's off'",
                        )
                    })?
                };
            }
            "usemtl" => {
                let name = line[keyword.len()..].trim().to_string();
                let next = part_of.len() as u16;
                current_part = *part_of.entry(name.clone()).or_insert_with(|| {
                    part_names.push(name.clone());
                    next
                });
                if mtl_loaded && !materials.contains_key(&name) {
                    return Err(err(
                        line_no,
                        format!("material '{name}' is not defined in the mtllib files"),
                        "add it to the MTL file or fix the name",
                    ));
                }
            }
            "mtllib" => {
                let Some(read_mtl) = read_mtl else { continue };
                // One file name (which may hold spaces), or several separated by spaces.
                let whole = line[keyword.len()..].trim();
                let dir = path.parent().unwrap_or(Path::new(""));
                let texts = match read_mtl(&dir.join(whole)) {
                    Ok(text) => vec![(whole.to_string(), text)],
                    Err(first) => {
                        let names: Vec<&str> = whole.split_ascii_whitespace().collect();
                        let each: Result<Vec<_>, FileError> = if names.len() > 1 {
                            names
                                .iter()
                                .map(|n| read_mtl(&dir.join(n)).map(|t| (n.to_string(), t)))
                                .collect()
                        } else {
                            Err(first)
                        };
                        each.map_err(|e| {
                            err(
                                line_no,
                                format!("mtllib '{whole}': {}: {}", e.path.display(), e.message),
                                "put the MTL file beside the OBJ, or give the object a `material` in the scene",
                            )
                        })?
                    }
                };
                for (name, text) in texts {
                    parse_mtl(&text, &dir.join(name), &mut materials)?;
                }
                mtl_loaded = true;
            }
            _ => {} // o, g, l, p, vp, curves and vendor extensions carry nothing we draw
        }
    }
    if face_start.is_empty() {
        return Err(FileError::new(
            path,
            None,
            "the file has no faces",
            "export the mesh with faces ('f' lines)",
        ));
    }

    let mut parts = Vec::new();
    let mut remap = vec![u32::MAX; positions.len()];
    for (pid, name) in part_names.iter().enumerate() {
        let mut builder = MeshBuilder::new();
        builder.normals = normals.clone();
        builder.uvs = texcoords.clone();
        if has_smoothing_groups {
            builder.honour_smoothing_groups();
        }
        remap.iter_mut().for_each(|r| *r = u32::MAX);
        for f in 0..face_start.len() {
            if face_part[f] as usize != pid {
                continue;
            }
            let end = face_start.get(f + 1).map_or(corners.len(), |&e| e as usize);
            let face = &corners[face_start[f] as usize..end];
            for &(p, _, _) in face {
                if remap[p as usize] == u32::MAX {
                    remap[p as usize] = builder.positions.len() as u32;
                    builder.positions.push(positions[p as usize]);
                    if !colors.is_empty() {
                        builder.colors.push(colors[p as usize]);
                    }
                }
            }
            let some = |i: u32| (i != u32::MAX).then_some(i);
            builder.add_textured_polygon(
                face.iter()
                    .map(|&(p, n, t)| (remap[p as usize], some(n), some(t))),
                face_smoothing[f],
            );
        }
        if builder.polygon_count() == 0 {
            continue;
        }
        let (mesh, _) = builder.build(crease_angle_degrees);
        parts.push(MeshPart {
            name: if name.is_empty() {
                "default".into()
            } else {
                name.clone()
            },
            mesh,
            material: materials.get(name).cloned(),
        });
    }
    Ok(parts)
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

/// Why `w` is not a usable MTL number, if it is not.
fn bad_number(w: &str) -> Option<String> {
    match w.parse::<f64>() {
        Err(_) => Some(format!("'{w}' is not a number")),
        Ok(v) if v.is_nan() => Some(format!("'{w}' is not a number (NaN)")),
        Ok(v) if !(v as f32).is_finite() => Some(format!(
            "'{w}' is too large (the largest allowed is about 3.4e38)"
        )),
        Ok(_) => None,
    }
}

/// Parses MTL text into `materials`, mapping Ka/Kd/Ks/Ke/Ns/illum to the model.
///
/// `illum 0` is colour only (the surface shows Kd, unlit); `1` has no
/// highlight; `2` has one; `3` to `7` add mirror reflection with k_r = Ks.
/// A missing Ka is 0.2 · Kd. Ke is the emission k_e (≥ 0, may exceed 1).
fn parse_mtl(
    text: &str,
    path: &Path,
    materials: &mut HashMap<String, Material>,
) -> Result<(), FileError> {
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
        let err = |message: String, fix: &str| FileError::new(path, Some(line_no), message, fix);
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
            if matches!(keyword, "Ka" | "Kd" | "Ks" | "Ns" | "illum") {
                return Err(err(
                    format!("'{keyword}' comes before any 'newmtl'"),
                    "start the material with 'newmtl NAME'",
                ));
            }
            continue;
        };
        match keyword {
            "Ka" | "Kd" | "Ks" => {
                let words: Vec<&str> = words.collect();
                if let Some(why) = words.iter().take(3).find_map(|w| bad_number(w)) {
                    return Err(err(
                        format!("{keyword}: {why}"),
                        "write 1 or 3 numbers between 0 and 1, e.g. 'Kd 0.8 0.2 0.2'",
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                let values: Vec<f32> = words.into_iter().map_while(parse_float).collect();
                let c = match values.as_slice() {
                    [v] => Rgb::splat(*v),
                    [r, g, b, ..] => Rgb::new(*r, *g, *b),
                    _ => {
                        return Err(err(
                            format!("'{keyword}' needs 1 or 3 numbers"),
                            "write e.g. 'Kd 0.8 0.2 0.2'",
                        ));
                    }
                };
                if c.min_element() < 0.0 || c.max_element() > 1.0 {
                    return Err(err(
                        format!("{keyword} {} {} {} is outside [0, 1]", c.x, c.y, c.z),
                        "reflection coefficients must lie between 0 and 1",
                    ));
                }
                match keyword {
                    "Ka" => m.ka = Some(c),
                    "Kd" => m.kd = Some(c),
                    _ => m.ks = Some(c),
                }
            }
            "Ke" => {
                let values: Vec<f32> = words.map_while(parse_float).collect();
                let c = match values.as_slice() {
                    [v] => Rgb::splat(*v),
                    [r, g, b, ..] => Rgb::new(*r, *g, *b),
                    _ => {
                        return Err(err(
                            "'Ke' needs 1 or 3 numbers".into(),
                            "write e.g. 'Ke 1 0.9 0.8'",
                        ));
                    }
                };
                if c.min_element() < 0.0 {
                    return Err(err(
                        format!("Ke {} {} {} is negative", c.x, c.y, c.z),
                        "emission must be ≥ 0",
                    ));
                }
                m.ke = Some(c);
            }
            "Ns" => {
                let w = words.next().unwrap_or("");
                if let Some(why) = bad_number(w).filter(|_| !w.is_empty()) {
                    return Err(err(
                        format!("Ns: {why}"),
                        "write the shininess as a number ≥ 0, e.g. 'Ns 32' (up to about 1000 is usual)",
                    )
                    .kind(ErrorKind::OutOfRange));
                }
                let v = parse_float(w).filter(|v| *v >= 0.0);
                m.ns =
                    Some(v.ok_or_else(|| {
                        err("'Ns' needs a number ≥ 0".into(), "write e.g. 'Ns 32'")
                    })?);
            }
            "illum" => {
                let v = words
                    .next()
                    .and_then(|w| w.parse::<u32>().ok())
                    .filter(|v| *v <= 10);
                m.illum = v.ok_or_else(|| {
                    err(
                        "'illum' needs an integer 0 to 10".into(),
                        "write e.g. 'illum 2'",
                    )
                })?;
            }
            "map_Kd" | "map_Ka" | "map_Ks" => {
                let rest = line[keyword.len()..].trim();
                let map = texture_statement(rest, path)
                    .map_err(|(message, fix)| err(format!("{keyword}: {message}"), &fix))?;
                match keyword {
                    "map_Kd" => m.maps.diffuse = Some(map),
                    "map_Ka" => m.maps.ambient = Some(map),
                    _ => m.maps.specular = Some(map),
                }
            }
            _ => {} // Ni, d, Tr, Tf, bump and other maps: not part of this model
        }
    }
    if let Some(done) = current.take() {
        materials.insert(done.name.clone(), finish(done));
    }
    Ok(())
}

/// A `map_K?` statement's options and file: `-clamp on|off` sets the wrap
/// mode, `-s u v` and `-o u v` scale and offset the texture coordinates; the
/// other options of the format (`-blendu`, `-blendv`, `-bm`, `-boost`,
/// `-cc`, `-imfchan`, `-mm`, `-t`, `-texres`) are read and have no effect.
/// The file is relative to the MTL file and is read at once.
fn texture_statement(rest: &str, mtl: &Path) -> Result<TextureMap, (String, String)> {
    let words: Vec<&str> = rest.split_ascii_whitespace().collect();
    let mut i = 0;
    let mut wrap = Wrap::Repeat;
    let mut scale = Vec2::ONE;
    let mut offset = Vec2::ZERO;
    let numbers = |i: &mut usize, most: usize| -> Vec<f32> {
        let mut out = Vec::new();
        while out.len() < most
            && let Some(v) = words.get(*i).and_then(|w| parse_float(w))
        {
            out.push(v);
            *i += 1;
        }
        out
    };
    while i < words.len() && words[i].starts_with('-') && words[i].len() > 1 {
        let option = words[i];
        i += 1;
        match option {
            "-clamp" => {
                wrap = match words.get(i) {
                    Some(&"on") => Wrap::Clamp,
                    Some(&"off") => Wrap::Repeat,
                    _ => {
                        return Err((
                            "-clamp needs 'on' or 'off'".into(),
                            "write e.g. 'map_Kd -clamp on wood.png'".into(),
                        ));
                    }
                };
                i += 1;
            }
            "-blendu" | "-blendv" | "-cc" => i += 1,
            "-bm" | "-boost" | "-texres" | "-imfchan" => i += 1,
            "-mm" => i += 2,
            "-s" | "-o" => {
                let v = numbers(&mut i, 3);
                if v.is_empty() {
                    return Err((
                        format!("{option} needs 1 to 3 numbers"),
                        format!("write e.g. 'map_Kd {option} 2 2 wood.png'"),
                    ));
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
                return Err((
                    format!("unknown option '{option}'"),
                    "use -clamp, -s, -o (or -blendu, -blendv, -bm, -boost, -cc, -imfchan, -mm, -t, -texres)".into(),
                ));
            }
        }
    }
    let name = words.get(i..).map(|w| w.join(" ")).unwrap_or_default();
    if name.is_empty() {
        return Err((
            "no texture file is named".into(),
            "write e.g. 'map_Kd wood.png'".into(),
        ));
    }
    let file = mtl
        .parent()
        .unwrap_or(Path::new(""))
        .join(name.replace('\\', "/"));
    let texture = super::load_texture(&file).map_err(|e| {
        (
            format!("texture {}: {}", file.display(), e.message),
            "put the texture beside the MTL file, remove the line, or give the object a `material` in the scene (which replaces the file's)".to_string(),
        )
    })?;
    Ok(TextureMap {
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
        let map = texture_statement("-s 2 2 -o 0.5 0 -bm 1 -clamp on t.png", &mtl).unwrap();
        assert_eq!(map.wrap, [Wrap::Clamp; 2]);
        // OBJ's u' = 2u + 0.5, v' = 2v; rows count down: v_img' = 1 − 2·(1 − v_img).
        assert_eq!(
            map.transform,
            Some((Vec2::new(2.0, 2.0), Vec2::new(0.5, -1.0)))
        );
        let plain = texture_statement("t.png", &mtl).unwrap();
        assert_eq!((plain.wrap, plain.transform), ([Wrap::Repeat; 2], None));
        let (message, fix) = texture_statement("-zz t.png", &mtl).unwrap_err();
        assert!(message.contains("unknown option '-zz'") && fix.contains("-clamp"));
        let (message, _) = texture_statement("-clamp t.png", &mtl).unwrap_err();
        assert!(message.contains("'on' or 'off'"), "{message}");
        let (message, _) = texture_statement("-clamp on", &mtl).unwrap_err();
        assert!(message.contains("no texture file"), "{message}");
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
        let e = load_obj("v 0 0 0 1 x 0\n", Path::new("c.obj"), 60.0, None).unwrap_err();
        assert_eq!(e.line, Some(1));
        assert!(e.message.contains("vertex colour 'x'"), "{e}");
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
        let e = load_obj(
            "mtllib a.mtl c.mtl\n",
            Path::new("m.obj"),
            60.0,
            Some(&read),
        )
        .unwrap_err();
        assert!(e.message.contains("c.mtl") && e.line == Some(1), "{e}");
    }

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
        let mtl = |text: &'static str| move |_: &Path| Ok(text.to_string());
        let e = load_obj(
            "mtllib m.mtl\n",
            Path::new("m.obj"),
            60.0,
            Some(&mtl("newmtl a\nKs nan 0 0\n")),
        )
        .unwrap_err();
        assert!(e.message.contains("'nan' is not a number (NaN)"), "{e}");
        assert_eq!((e.line, e.kind), (Some(2), ErrorKind::OutOfRange));
        let e = load_obj(
            "mtllib m.mtl\n",
            Path::new("m.obj"),
            60.0,
            Some(&mtl("newmtl a\nNs 1e39\n")),
        )
        .unwrap_err();
        assert!(e.message.contains("'1e39' is too large"), "{e}");
        assert_eq!(e.line, Some(2));
    }

    #[test]
    fn unknown_material_and_bad_numbers_are_errors() {
        let read = |_: &Path| Ok("newmtl a\nKd 1 1 1\n".to_string());
        let e = load_obj(
            "mtllib m.mtl\nusemtl b\n",
            Path::new("m.obj"),
            60.0,
            Some(&read),
        )
        .unwrap_err();
        assert_eq!(e.line, Some(2));
        let e = load_obj("v 0 nan 0\n", Path::new("m.obj"), 60.0, None).unwrap_err();
        assert_eq!(e.line, Some(1));
        let bad_mtl = |_: &Path| Ok("newmtl a\nKd 1.5 1 1\n".to_string());
        let e = load_obj("mtllib m.mtl\n", Path::new("m.obj"), 60.0, Some(&bad_mtl)).unwrap_err();
        assert!(e.message.contains("outside [0, 1]"), "{e}");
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
        for (bad, needle) in [("Ke -1 0 0", "negative"), ("Ke", "1 or 3 numbers")] {
            let read = |_: &Path| Ok(format!("newmtl a\n{bad}\n"));
            let e = load_obj(
                "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
                Path::new("m.obj"),
                60.0,
                Some(&read),
            )
            .unwrap_err();
            assert!(e.to_string().contains(needle) && e.line == Some(2), "{e}");
        }
    }
}
