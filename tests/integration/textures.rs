//! Textures and vertex colours (SPEC §1): a texture drawn texel for texel
//! comes out exactly, a lit textured surface follows the equations with
//! k_a·T and k_d·T, minification does not alias, vertex colours multiply the
//! material colour, and both backends agree.

use super::*;
use illume::film::Encoding;
use illume::scene::{Shading, srgb_to_linear};

/// Writes an 8-bit RGB PNG.
fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) {
    let file = std::fs::File::create(path).unwrap();
    let mut e = png::Encoder::new(std::io::BufWriter::new(file), width, height);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header().unwrap().write_image_data(rgb).unwrap();
}

/// A deterministic texture with every texel different from its neighbours.
fn pattern(width: u32, height: u32) -> Vec<u8> {
    (0..width * height)
        .flat_map(|i| {
            let (x, y) = (i % width, i / width);
            [
                (x * 37 + y * 11) % 256,
                (1000 - x * 13 - y * 29) % 256,
                (x * y * 7 + 40) % 256,
            ]
            .map(|c| c as u8)
        })
        .collect()
}

/// An OBJ quad from (−w/2, −h/2) to (w/2, h/2) at z = 0, facing +z, with
/// texture coordinates spanning [0, 1]² (OBJ's v up: v = 0 at the bottom).
fn quad_obj(w: f32, h: f32) -> String {
    let (x, y) = (w / 2.0, h / 2.0);
    format!(
        "v {} {} 0\nv {x} {} 0\nv {x} {y} 0\nv {} {y} 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
        -x, -y, -y, -x
    )
}

/// A scene file in `dir` looking straight at the quad.
fn quad_scene(dir: &Path, width: u32, height: u32, material: &str, extra: &str) -> Scene {
    std::fs::write(dir.join("quad.obj"), quad_obj(width as f32, height as f32)).unwrap();
    let text = format!(
        "[image]\nwidth = {width}\nheight = {height}\n\
         [camera]\nprojection = \"orthographic\"\nview_height = {height}.0\n\
         eye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
         {extra}\n\
         [materials.m]\n{material}\n\
         [[objects]]\nmesh = \"quad.obj\"\nmaterial = \"m\"\n"
    );
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn an_unlit_textured_quad_reproduces_the_texture_texel_for_texel() {
    let dir = temp_dir_in("textures", "texel");
    let (w, h) = (24u32, 16u32);
    let texels = pattern(w, h);
    write_png(&dir.join("t.png"), w, h, &texels);
    let s = quad_scene(
        &dir,
        w,
        h,
        "unlit = true\nkd = 1.0\ntexture = \"t.png\"",
        "",
    );
    for backend in [Backend::Raster, Backend::Trace] {
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let mut s = s.clone();
            s.render.shading = shading;
            let film = render(&s, backend);
            for y in 0..h {
                for x in 0..w {
                    let i = ((y * w + x) * 3) as usize;
                    let want = [texels[i], texels[i + 1], texels[i + 2]];
                    // Linear texels back through the sRGB encoding: the file's codes.
                    let got = film.get(x, y).to_array().map(|c| encode(c, Encoding::Srgb));
                    assert_eq!(got, want, "{backend:?} {shading:?} texel ({x}, {y})");
                    // And the linear value is the decoded texel.
                    let lin = film.get(x, y).x;
                    assert!((lin - srgb_to_linear(want[0] as f32 / 255.0)).abs() < 1e-5);
                }
            }
        }
    }
    // The same through the binary, as a user meets it: an sRGB PNG equal to the texture.
    let out = dir.join("out.png");
    let status = illume_command()
        .args(["render"])
        .arg(dir.join("scene.toml"))
        .args(["--srgb", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (ow, oh, pixels) = illume::io::read_png(&out).unwrap();
    assert_eq!((ow, oh), (w, h));
    assert_eq!(pixels, texels, "the written PNG is the texture");
    // `explain` shows the texture coordinates and the texel that multiplies k_d.
    let out = illume_command()
        .args(["explain"])
        .arg(dir.join("scene.toml"))
        .args(["--pixel", "5,3", "--json", "--srgb"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let hit = &json["samples"][0]["hit"];
    let uv = hit["uv"].as_array().unwrap();
    assert!(
        (uv[0].as_f64().unwrap() - 5.5 / 24.0).abs() < 1e-5,
        "{uv:?}"
    );
    assert!(
        (uv[1].as_f64().unwrap() - 3.5 / 16.0).abs() < 1e-5,
        "{uv:?}"
    );
    let i = ((3 * w + 5) * 3) as usize;
    for c in 0..3 {
        let t = hit["tint"]["diffuse"][c].as_f64().unwrap() as f32;
        assert!((t - srgb_to_linear(texels[i + c] as f32 / 255.0)).abs() < 1e-6);
        assert_eq!(json["rgb8"][c].as_u64().unwrap() as u8, texels[i + c]);
    }
    assert!(
        hit["material"]["textures"]["diffuse"]
            .as_str()
            .unwrap()
            .ends_with("t.png")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A lit textured quad: each pixel is I_a·k_a·T + f·I_p·k_d·T·(N·L) + k_s·spec
/// (the texture multiplies k_a and k_d, not k_s), computed here from the equations.
#[test]
fn a_lit_textured_quad_follows_the_equations() {
    let dir = temp_dir_in("textures", "lit");
    let (w, h) = (8u32, 8u32);
    let texels = pattern(w, h);
    write_png(&dir.join("t.png"), w, h, &texels);
    let s = quad_scene(
        &dir,
        w,
        h,
        "ka = 0.3\nkd = 0.6\nks = 0.0\ntexture = \"t.png\"",
        "[ambient]\nintensity = 0.5\n[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, -1.0]\nintensity = [1.0, 0.8, 0.6]\n",
    );
    let light = Vec3::new(1.0, 0.8, 0.6);
    for backend in [Backend::Raster, Backend::Trace] {
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            let mut s = s.clone();
            s.render.shading = shading;
            let film = render(&s, backend);
            for y in 0..h {
                for x in 0..w {
                    let i = ((y * w + x) * 3) as usize;
                    let t = Vec3::new(
                        srgb_to_linear(texels[i] as f32 / 255.0),
                        srgb_to_linear(texels[i + 1] as f32 / 255.0),
                        srgb_to_linear(texels[i + 2] as f32 / 255.0),
                    );
                    // N·L = 1 everywhere on the quad.
                    let want = 0.5 * 0.3 * t + light * 0.6 * t;
                    let got = film.get(x, y);
                    assert!(
                        (got - want).abs().max_element() < 1e-5,
                        "{backend:?} {shading:?} ({x}, {y}): {got} vs {want}"
                    );
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_minified_checker_does_not_alias() {
    // A 256×256 one-texel checker on a 16×16-pixel quad: 16 texels per pixel.
    let dir = temp_dir_in("textures", "minified");
    let n = 256u32;
    let texels: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let v = if (i % n + i / n).is_multiple_of(2) {
                255
            } else {
                0
            };
            [v, v, v]
        })
        .collect();
    write_png(&dir.join("checker.png"), n, n, &texels);
    let s = quad_scene(
        &dir,
        16,
        16,
        "unlit = true\nkd = 1.0\ntexture = \"checker.png\"",
        "",
    );
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        for p in &film.pixels {
            // The mean of the checker in linear light is ½; point sampling
            // would give 0 or 1.
            assert!((p.x - 0.5).abs() < 0.02, "{backend:?}: {p}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn map_kd_in_an_mtl_file_textures_the_obj_and_clamp_is_honoured() {
    let dir = temp_dir_in("textures", "mtl");
    write_png(&dir.join("two.png"), 2, 1, &[255, 0, 0, 0, 0, 255]);
    // u from −1 to 2: with -clamp on the left third is red, the right third blue.
    std::fs::write(
        dir.join("wide.obj"),
        "mtllib wide.mtl\nv -3 -1 0\nv 3 -1 0\nv 3 1 0\nv -3 1 0\nvt -1 0\nvt 2 0\nvt 2 1\nvt -1 1\nusemtl t\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    for (option, left) in [("-clamp on ", [255, 0, 0]), ("", [0, 0, 255])] {
        std::fs::write(
            dir.join("wide.mtl"),
            format!("newmtl t\nKd 1 1 1\nillum 0\nmap_Kd {option}two.png\n"),
        )
        .unwrap();
        let text = "[image]\nwidth = 30\nheight = 10\n[camera]\nprojection = \"orthographic\"\nview_height = 2.0\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[[objects]]\nmesh = \"wide.obj\"\n";
        let path = dir.join("scene.toml");
        std::fs::write(&path, text).unwrap();
        let s = illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
        for backend in [Backend::Raster, Backend::Trace] {
            let film = render(&s, backend);
            // Pixel x has u = −1 + 3·(x + ½)/30. Pixel 7 lies at u = −0.25: clamped,
            // the red texel; repeated, u = 0.75, the blue texel's centre.
            assert_eq!(pixel8(&film, 7, 5), left, "{backend:?} '{option}'");
            // The middle third (u in [0, 1]) shows both texels at their centres either way.
            assert_eq!(pixel8(&film, 12, 5), [255, 0, 0], "{backend:?} '{option}'");
            assert_eq!(pixel8(&film, 17, 5), [0, 0, 255], "{backend:?} '{option}'");
        }
    }
    // A missing texture is left out with a warning that names the MTL line:
    // the material's colour alone.
    std::fs::write(dir.join("wide.mtl"), "newmtl t\nmap_Kd gone.png\n").unwrap();
    let s = illume::io::load_scene(&dir.join("scene.toml")).unwrap();
    let text = s.warnings[0].to_string();
    assert!(
        text.contains("wide.mtl:2") && text.contains("gone.png"),
        "{text}"
    );
    assert!(text.contains("colour alone"), "{text}");
    assert!(s.materials.iter().all(|m| m.maps.diffuse.is_none()));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A triangle with red, green and blue vertices, unlit: at each corner its
/// colour; at the centroid the mean; both backends; PLY (uchar) and OBJ
/// (`v x y z r g b`) give the same image.
#[test]
fn vertex_colours_multiply_the_material_colour_and_interpolate() {
    let dir = temp_dir_in("textures", "colours");
    std::fs::write(
        dir.join("tri.ply"),
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n\
         property uchar red\nproperty uchar green\nproperty uchar blue\n\
         element face 1\nproperty list uchar int vertex_indices\nend_header\n\
         -1 -1 0 255 0 0\n1 -1 0 0 255 0\n-1 1 0 0 0 255\n3 0 1 2\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("tri.obj"),
        "v -1 -1 0 1 0 0\nv 1 -1 0 0 1 0\nv -1 1 0 0 0 1\nf 1 2 3\n",
    )
    .unwrap();
    let mut films = Vec::new();
    for file in ["tri.ply", "tri.obj"] {
        let text = format!(
            "[image]\nwidth = 40\nheight = 40\n[camera]\nprojection = \"orthographic\"\nview_height = 2.0\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n[materials.m]\nunlit = true\nkd = 1.0\ncolor = [1.0, 1.0, 0.5]\n[[objects]]\nmesh = \"{file}\"\nmaterial = \"m\"\n"
        );
        let path = dir.join("scene.toml");
        std::fs::write(&path, text).unwrap();
        let s = illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        for backend in [Backend::Raster, Backend::Trace] {
            for shading in [Shading::Gouraud, Shading::Phong] {
                let mut s = s.clone();
                s.render.shading = shading;
                let film = render(&s, backend);
                // Pixel (x, y) centre in world: (−1 + (x + ½)/20, 1 − (y + ½)/20).
                let at = |x: u32, y: u32| {
                    let (px, py) = (
                        -1.0 + (x as f32 + 0.5) / 20.0,
                        1.0 - (y as f32 + 0.5) / 20.0,
                    );
                    // Barycentric weights of (px, py) in the corners above.
                    let (w1, w2) = ((px + 1.0) / 2.0, (py + 1.0) / 2.0);
                    let w0 = 1.0 - w1 - w2;
                    Vec3::new(w0, w1, w2 * 0.5)
                };
                for (x, y) in [(1, 38), (30, 38), (1, 8), (10, 25)] {
                    let got = film.get(x, y);
                    let want = at(x, y);
                    assert!(
                        (got - want).abs().max_element() < 1e-4,
                        "{file} {backend:?} {shading:?} ({x}, {y}): {got} vs {want}"
                    );
                }
                films.push(film);
            }
        }
    }
    // PLY and OBJ give the same image.
    assert!(films[0].pixels == films[4].pixels);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Spot (Keenan Crane's cow) with its own texture, through a scene file,
/// in both backends: the texture shows and the backends agree.
#[test]
fn spot_renders_with_its_texture() {
    let Some(models) = shared_models() else {
        return;
    };
    let dir = temp_dir_in("textures", "spot");
    let spot = models.join("spot");
    let text = format!(
        "[image]\nwidth = 160\nheight = 120\n\
         [camera]\neye = [1.6, 0.6, 2.2]\ntarget = [0.0, 0.1, 0.0]\nfov = 40.0\n\
         [[lights]]\nposition = [3.0, 4.0, 5.0]\n\
         [materials.cow]\nks = 0.2\nshininess = 30.0\ntexture = {:?}\n\
         [[objects]]\nmesh = {:?}\nmaterial = \"cow\"\n",
        spot.join("spot_texture.png").display().to_string(),
        spot.join("spot_triangulated.obj").display().to_string()
    );
    let path = dir.join("spot.toml");
    std::fs::write(&path, text).unwrap();
    let s = illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let textured_raster = render(&s, Backend::Raster);
    let textured_trace = render(&s, Backend::Trace);
    let mut plain = s.clone();
    plain
        .materials
        .iter_mut()
        .for_each(|m| m.maps = Default::default());
    let plain = render(&plain, Backend::Raster);
    let db = psnr(&textured_raster, &textured_trace);
    assert!(db > 35.0, "raster and trace Spot differ: {db} dB");
    // The texture changes the picture: Spot's patches are not the plain white.
    let changed = textured_raster
        .pixels
        .iter()
        .zip(&plain.pixels)
        .filter(|(a, b)| (**a - **b).abs().max_element() > 0.05)
        .count();
    assert!(changed > 2000, "only {changed} pixels show the texture");
    // Its colours vary: the cow is not one colour.
    let hues: std::collections::HashSet<[u8; 3]> = textured_raster
        .pixels
        .iter()
        .map(|p| p.to_array().map(|c| encode(c, Encoding::Linear) / 32))
        .collect();
    assert!(hues.len() > 10, "{} colours", hues.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A textured sphere and a textured floor: spheres are mapped by longitude
/// and latitude, planes by world units; the rasterizer (on its tessellation)
/// and the tracer (on the exact surfaces) give the same picture.
#[test]
fn textured_spheres_and_planes_agree_between_backends() {
    let dir = temp_dir_in("textures", "sphere");
    let n = 64u32;
    let texels: Vec<u8> = (0..n * n)
        .flat_map(|i| {
            let (x, y) = (i % n, i / n);
            let on = (x / 8 + y / 8).is_multiple_of(2);
            if on { [230, 200, 40] } else { [30, 60, 200] }
        })
        .collect();
    write_png(&dir.join("checker.png"), n, n, &texels);
    let text = "[image]\nwidth = 160\nheight = 120\n\
        [camera]\neye = [0.0, 1.5, 4.0]\ntarget = [0.0, 0.6, 0.0]\nfov = 45.0\n\
        [[lights]]\nposition = [2.0, 4.0, 3.0]\n\
        [materials.ball]\nks = 0.3\ntexture = \"checker.png\"\n\
        [materials.floor]\ntexture = \"checker.png\"\n\
        [[objects]]\nsphere = { center = [0.0, 1.0, 0.0], radius = 1.0 }\nmaterial = \"ball\"\n\
        [[objects]]\nplane = { point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }\nmaterial = \"floor\"\n";
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    let s = illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
    let raster = render(&s, Backend::Raster);
    let trace = render(&s, Backend::Trace);
    let db = psnr(&raster, &trace);
    assert!(db > 28.0, "raster and trace differ: {db:.1} dB");
    // Both colours of the checker show on the sphere (its centre column).
    let column: Vec<[u8; 3]> = (20..60).map(|y| pixel8(&trace, 80, y)).collect();
    assert!(column.iter().any(|p| p[0] > p[2]) && column.iter().any(|p| p[2] > p[0]));
    let _ = std::fs::remove_dir_all(&dir);
}
