//! MTL: `mtllib` names (several on a line, names with spaces), and the
//! material statements read as tinyobjloader reads them (values clamped,
//! what cannot be read ignored with a warning), textures included.

use super::*;

/// The MTL files an `mtllib` statement names: several, separated by spaces
/// (as the OBJ specification allows), each of which may hold spaces escaped
/// as `\ ` or, where `exists` says a file of that name is there, unescaped.
/// At each word the longest run of words that names an existing file is
/// taken; a word that starts no such run is a name of its own (missing).
pub(super) fn mtllib_names(whole: &str, exists: impl Fn(&str) -> bool) -> Vec<String> {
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

pub(super) fn parse_float(w: &str) -> Option<f32> {
    w.parse::<f32>().ok().filter(|v| v.is_finite())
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
pub(super) fn parse_mtl(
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
pub(super) fn mtl_colour(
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
pub(super) fn texture_statement(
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
    let texture = match crate::io::load_texture(&file) {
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
