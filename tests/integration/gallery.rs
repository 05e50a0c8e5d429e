//! `illume gallery`: the page and everything it refers to are written, the
//! images are the scene files' own renders, and the ambient grid rises.

use super::*;
use illume::scene::Projection;
use std::process::Command;

/// The values of every `attr="…"` in an HTML text.
fn attributes<'a>(html: &'a str, attr: &str) -> Vec<&'a str> {
    let key = format!(" {attr}=\"");
    html.split(key.as_str())
        .skip(1)
        .map(|rest| &rest[..rest.find('"').expect("a closing quote")])
        .collect()
}

#[test]
fn gallery_writes_its_page_and_everything_it_refers_to() {
    let dir = std::env::temp_dir().join(format!("illume-gallery-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    // From a folder without scenes/: the gallery needs nothing from the repository.
    let out = Command::new(env!("CARGO_BIN_EXE_illume"))
        .current_dir(std::env::temp_dir())
        .arg("gallery")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    assert!(
        html.starts_with("<!DOCTYPE html>")
            && !html.contains("http://")
            && !html.contains("https://")
    );
    let sources = attributes(&html, "src");
    let pngs = sources.iter().filter(|s| s.ends_with(".png")).count();
    let svgs = sources.iter().filter(|s| s.ends_with(".svg")).count();
    assert_eq!(pngs, 21);
    assert_eq!(svgs, 3);
    for src in &sources {
        let path = dir.join(src);
        if src.ends_with(".png") {
            let (w, h, _) = illume::io::read_png(&path).unwrap_or_else(|e| panic!("{src}: {e}"));
            assert!(w > 0 && h > 0);
        } else {
            let svg = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{src}: {e}"));
            roxmltree::Document::parse(&svg).unwrap_or_else(|e| panic!("{src}: {e}"));
        }
    }
    for href in attributes(&html, "href")
        .iter()
        .filter(|h| !h.starts_with('#'))
    {
        assert!(
            dir.join(href).is_file(),
            "the page links {href}, which is missing"
        );
    }
    for heading in 1..=9 {
        assert!(
            html.contains(&format!("<h2>{heading}. ")),
            "demonstration {heading}"
        );
    }
    assert!(html.contains("k_a = 0.9") && html.contains("I_a = 0.1"));

    // The written scene renders, from its own folder, to the gallery's image.
    let scene = illume::io::load_scene(&dir.join("scenes/gallery/shading_gouraud.toml")).unwrap();
    let film = illume::render(&scene, &NoProgress).film;
    let (_, _, rgb) = illume::io::read_png(&dir.join("images/shading_gouraud.png")).unwrap();
    assert_eq!(rgb, film.to_rgb8(Encoding::Linear));

    ambient_grid_rises(&dir);
    gltf_spot_lights_show(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The glTF demonstration is the file rendered on its own, and shows its
/// three spot lights: discs of pure red, green and blue, and their overlaps.
fn gltf_spot_lights_show(dir: &Path) {
    let model = dir.join("scenes/models/gltf-lights-spot/LightsSpot.gltf");
    let out = dir.join("spot-check.png");
    let status = Command::new(env!("CARGO_BIN_EXE_illume"))
        .arg("render")
        .arg(&model)
        .args(["--width", "560", "--height", "420", "--samples", "4", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (_, _, mine) = illume::io::read_png(&out).unwrap();
    let (w, h, gallery) = illume::io::read_png(&dir.join("images/gltf_lights_spot.png")).unwrap();
    assert_eq!((w, h), (560, 420));
    assert_eq!(
        mine, gallery,
        "the gallery's image is `illume render LightsSpot.gltf`"
    );
    // A channel a light reaches is clipped at 255; one it does not shows
    // the ambient light on the grey plane alone (about 37).
    let count = |on: [bool; 3]| {
        gallery
            .chunks(3)
            .filter(|p| (0..3).all(|c| if on[c] { p[c] >= 250 } else { p[c] <= 60 }))
            .count()
    };
    for (on, least) in [
        ([true, false, false], 1000),
        ([false, true, false], 1000),
        ([false, false, true], 1000),
        ([true, true, true], 100),
    ] {
        assert!(count(on) > least, "{on:?}: {} pixels", count(on));
    }
}

/// The red channel at each sphere's centre rises left to right and bottom to top.
fn ambient_grid_rises(dir: &Path) {
    let scene = illume::io::load_scene(&dir.join("scenes/gallery/ambient_grid.toml")).unwrap();
    let Projection::Orthographic { view_height } = scene.camera.projection else {
        panic!("the ambient grid is orthographic")
    };
    let (w, h) = (scene.image.width as f32, scene.image.height as f32);
    let view_width = view_height * w / h;
    let (_, _, rgb) = illume::io::read_png(&dir.join("images/ambient_grid.png")).unwrap();
    let red = |x: f32, y: f32| {
        let px = ((x - scene.camera.eye.x + view_width / 2.0) / view_width * w) as usize;
        let py = ((scene.camera.eye.y + view_height / 2.0 - y) / view_height * h) as usize;
        rgb[(py * w as usize + px) * 3]
    };
    // Sphere centres are at x, y = 0, 2, 4, 6, 8 (column = k_a, row = I_a).
    for i in 0..5 {
        for j in 0..4 {
            let (a, b) = (2.0 * j as f32, 2.0 * (j + 1) as f32);
            let c = 2.0 * i as f32;
            assert!(
                red(b, c) > red(a, c),
                "row y = {c}: k_a rises left to right"
            );
            assert!(
                red(c, b) > red(c, a),
                "column x = {c}: I_a rises bottom to top"
            );
        }
    }
    assert!(
        red(0.0, 0.0) < 70 && red(8.0, 8.0) > 220,
        "the grid spans dark to bright"
    );
}
