//! `illume explain`: its numbers are the picture's (rgb8 equals the rendered
//! pixel exactly, for both backends, every shading method and sample count),
//! its JSON has the documented shape, and its terms add up.

use super::*;
use illume::scene::Shading;

fn scene_file(name: &str) -> Scene {
    illume::io::load_scene(&repo().join("scenes").join(name)).unwrap()
}

/// Pixels spread over the image, corners and edges included.
fn pixels(w: u32, h: u32) -> Vec<(u32, u32)> {
    let mut out = vec![(0, 0), (w - 1, h - 1), (w / 2, h / 2)];
    let mut state = 7u32;
    for _ in 0..40 {
        state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        out.push(((state >> 8) % w, (state >> 20) % h));
    }
    out
}

fn check_scene(mut scene: Scene, what: &str) {
    scene.image.width = 96;
    scene.image.height = 72;
    for backend in [Backend::Raster, Backend::Trace] {
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            for samples in [1, 3, 4] {
                let mut s = scene.clone();
                s.render.backend = backend;
                s.render.shading = shading;
                s.image.samples = samples;
                let film = illume::render(&s, &NoProgress).film;
                let rgb = film.to_rgb8(s.image.encoding);
                for (x, y) in pixels(s.image.width, s.image.height) {
                    let e = illume::explain(&s, x, y).unwrap();
                    let i = ((y * s.image.width + x) * 3) as usize;
                    assert_eq!(
                        e.rgb8,
                        [rgb[i], rgb[i + 1], rgb[i + 2]],
                        "{what} {backend:?} {shading:?} {samples} spp, pixel {x},{y}"
                    );
                    assert_eq!(e.value, film.get(x, y), "{what}: the unclamped value too");
                    assert_eq!(e.samples.len(), samples as usize);
                    for r in &e.samples {
                        // The terms add up to the intensity before depth cueing.
                        if r.hit.is_some() {
                            let sum = r.terms.total() + r.mirror;
                            assert!(
                                (sum - r.intensity).abs().max_element()
                                    <= 1e-5 * (1.0 + r.intensity.abs().max_element()),
                                "{what}: terms {sum} vs intensity {}",
                                r.intensity
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn explained_pixels_are_the_rendered_pixels() {
    check_scene(scene_file("default.toml"), "default");
    check_scene(scene_file("depth_cue.toml"), "depth_cue");
    let mut shading = scene_file("shading.toml");
    shading.render.cull_backfaces = false;
    check_scene(shading, "shading, culling off");
}

#[test]
fn explained_mirrors_and_shadows_are_the_rendered_pixels() {
    let mut s = scene_file("mirror.toml");
    s.image.width = 80;
    s.image.height = 60;
    let film = illume::render(&s, &NoProgress).film;
    let mut bounces = 0;
    for (x, y) in pixels(80, 60) {
        let e = illume::explain(&s, x, y).unwrap();
        assert_eq!(e.value, film.get(x, y), "pixel {x},{y}");
        for r in &e.samples {
            bounces += r.bounces.len();
            let mirror: Vec3 = r
                .bounces
                .iter()
                .filter(|b| b.depth == 1)
                .map(|b| b.contribution)
                .sum();
            assert_eq!(mirror, r.mirror, "the first bounce is the mirror term");
        }
    }
    assert!(bounces > 0, "the mirror scene shows a mirror");
}

#[test]
fn phong_explanation_matches_the_equations() {
    // Head-on: N = V = L, so N·L = 1, R·V = 1; I = I_a·k_a + I_p·k_d + I_p·k_s.
    let text = r#"
[image]
width = 33
height = 33
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
[ambient]
intensity = 0.2
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 0.5
[materials.m]
ka = 0.5
kd = 0.6
ks = 0.4
shininess = 10
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;
    let s = scene(text);
    for backend in [Backend::Raster, Backend::Trace] {
        let mut s = s.clone();
        s.render.backend = backend;
        let e = illume::explain(&s, 16, 16).unwrap();
        let r = &e.samples[0];
        let l = &r.lights[0];
        assert!(
            (l.n_dot_l - 1.0).abs() < 1e-3,
            "{backend:?} N·L {}",
            l.n_dot_l
        );
        let h = l.highlight.unwrap();
        assert!((h.cosine - 1.0).abs() < 1e-3, "R·V {}", h.cosine);
        assert!((r.terms.ambient - Vec3::splat(0.1)).abs().max_element() < 1e-6);
        assert!((l.diffuse - Vec3::splat(0.3)).abs().max_element() < 1e-3);
        assert!((l.specular - Vec3::splat(0.2)).abs().max_element() < 2e-3);
        assert_eq!(e.rgb8, code(Vec3::splat(0.6)));
        let json = e.to_json(&s);
        for key in ["pixel", "backend", "samples", "value", "clamped", "rgb8"] {
            assert!(json.get(key).is_some(), "{key}");
        }
        let sample = &json["samples"][0];
        for key in [
            "offset",
            "hit",
            "lights",
            "terms",
            "intensity",
            "depth_cue",
            "value",
        ] {
            assert!(sample.get(key).is_some(), "sample.{key}");
        }
        for key in ["object", "position", "normal", "to_viewer", "depth"] {
            assert!(sample["hit"].get(key).is_some(), "hit.{key}");
        }
        for key in [
            "index",
            "to_light",
            "distance",
            "attenuation",
            "n_dot_l",
            "visible",
            "diffuse",
            "specular",
            "reflected",
            "r_dot_v",
        ] {
            assert!(sample["lights"][0].get(key).is_some(), "light.{key}");
        }
        for key in ["ambient", "diffuse", "specular", "mirror", "emission"] {
            assert!(sample["terms"].get(key).is_some(), "terms.{key}");
        }
    }
}

#[test]
fn gouraud_explanation_interpolates_its_vertices() {
    let mut s = scene_file("shading.toml");
    s.image.width = 120;
    s.image.height = 80;
    s.render.shading = Shading::Gouraud;
    let mut seen = 0;
    for (x, y) in pixels(120, 80) {
        let e = illume::explain(&s, x, y).unwrap();
        for r in &e.samples {
            if let Some(illume::illumination::Interpolation::Gouraud { weights, vertices }) =
                &r.interpolation
            {
                seen += 1;
                assert!((weights.x + weights.y + weights.z - 1.0).abs() < 1e-5);
                let i = vertices[0].intensity * weights.x
                    + vertices[1].intensity * weights.y
                    + vertices[2].intensity * weights.z;
                assert_eq!(i, r.intensity, "I = Σ w_k I_k");
            }
        }
    }
    assert!(seen > 5, "the shading scene has Gouraud-shaded pixels");
}

#[test]
fn explain_through_the_command_line_matches_the_png() {
    let dir = temp_dir_in("explain", "cli");
    let png = dir.join("d.png");
    let bin = env!("CARGO_BIN_EXE_illume");
    let size = ["--width", "64", "--height", "36"];
    let status = std::process::Command::new(bin)
        .arg("render")
        .args(size)
        .arg("-o")
        .arg(&png)
        .status()
        .unwrap();
    assert!(status.success());
    let (_, _, rgb) = illume::io::read_png(&png).unwrap();
    for (x, y) in [(10u32, 20u32), (32, 18), (63, 35)] {
        let out = std::process::Command::new(bin)
            .args(["explain", "--json", "--pixel", &format!("{x},{y}")])
            .args(size)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let i = ((y * 64 + x) * 3) as usize;
        let rgb8: Vec<u8> = v["rgb8"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c.as_u64().unwrap() as u8)
            .collect();
        assert_eq!(rgb8, rgb[i..i + 3].to_vec(), "pixel {x},{y}");
        assert_eq!(v["pixel"], serde_json::json!([x, y]));
    }
    let text = std::process::Command::new(bin)
        .args(["explain", "--pixel", "32,18"])
        .args(size)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    for label in ["N·L", "I_a(P)", "z_o", "8-bit"] {
        assert!(text.contains(label), "text lacks {label}: {text}");
    }
    let outside = std::process::Command::new(bin)
        .args(["explain", "--pixel", "64,0"])
        .args(size)
        .output()
        .unwrap();
    assert!(!outside.status.success());
    assert!(String::from_utf8_lossy(&outside.stderr).contains("outside"));
    let _ = std::fs::remove_dir_all(&dir);
}
