//! Golden images in `tests/images/`: one per shading method of the
//! rasterizer, the ray tracer, mirrors with shadows, and supersampling.
//!
//! Tolerance: a pixel differs when any channel is more than 1 code off; at
//! most 0.05 % of pixels may differ (9 of a 160 × 120 image). Measured: every
//! golden is reproduced exactly, 0 pixels off by even 1 code (the renderer's
//! arithmetic is deterministic, its SIMD paths bit-identical to the scalar
//! ones); the margin is for edges that a different compiler's floating-point
//! contraction could move, never interiors. On failure the actual image
//! and a diff (differing pixels in red) are written under `target/golden/`.
//!
//! Changing a golden takes two steps, so that nobody accepts a change unseen:
//! `UPDATE_GOLDEN=1 cargo test --release golden` creates missing goldens and, for each
//! one that would change, writes the candidate and the diff under
//! `target/golden/` and fails saying how many pixels change; after looking at
//! them, `UPDATE_GOLDEN=accept cargo test --release golden` writes the candidates.

use super::*;
use illume::film::Film;
use illume::io::{ImageFormat, read_png, write_image};
use illume::scene::Shading;

const CHANNEL_TOLERANCE: u8 = 1;
const MAX_DIFFERING: f64 = 0.0005;

fn check(name: &str, film: &Film) {
    let golden = repo().join("tests/images").join(format!("{name}.png"));
    let update = std::env::var("UPDATE_GOLDEN").ok();
    if update.as_deref() == Some("accept") || (update.is_some() && !golden.exists()) {
        std::fs::create_dir_all(golden.parent().unwrap()).unwrap();
        write_image(film, &golden, ImageFormat::Png, Encoding::Linear).unwrap();
        return;
    }
    let (w, h, expected) = read_png(&golden).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run with UPDATE_GOLDEN=1 to create it)",
            golden.display()
        )
    });
    assert_eq!((w, h), (film.width, film.height), "{name}: size changed");
    let actual = film.to_rgb8(Encoding::Linear);
    let mut diff = Film::new(w, h, Vec3::ZERO);
    let mut differing = 0;
    for i in 0..(w * h) as usize {
        let bad =
            (0..3).any(|c| actual[3 * i + c].abs_diff(expected[3 * i + c]) > CHANNEL_TOLERANCE);
        if bad {
            differing += 1;
            diff.pixels[i] = Vec3::X;
        } else {
            diff.pixels[i] = Vec3::splat(actual[3 * i] as f32 / 255.0 * 0.3);
        }
    }
    let fraction = differing as f64 / (w * h) as f64;
    let reviewing = update.is_some() && differing > 0;
    if fraction > MAX_DIFFERING || reviewing {
        let out = repo().join("target/golden");
        std::fs::create_dir_all(&out).unwrap();
        let stem = name.replace('/', "-");
        write_image(
            film,
            &out.join(format!("{stem}-actual.png")),
            ImageFormat::Png,
            Encoding::Linear,
        )
        .unwrap();
        write_image(
            &diff,
            &out.join(format!("{stem}-diff.png")),
            ImageFormat::Png,
            Encoding::Linear,
        )
        .unwrap();
        if reviewing {
            panic!(
                "{name}: the golden would change in {differing} pixels ({:.2} %); look at target/golden/{stem}-actual.png and -diff.png, then accept with UPDATE_GOLDEN=accept",
                fraction * 100.0
            );
        }
        panic!(
            "{name}: {differing} pixels ({:.2} %) differ by more than {CHANNEL_TOLERANCE}; see target/golden/{stem}-actual.png and -diff.png",
            fraction * 100.0
        );
    }
}

fn shading_scene(shading: Shading) -> Film {
    let mut s = illume::io::load_scene(&repo().join("scenes/shading.toml")).unwrap();
    s.image.width = 160;
    s.image.height = 120;
    s.render.shading = shading;
    render(&s, Backend::Raster)
}

#[test]
fn golden_flat() {
    check("shading/flat", &shading_scene(Shading::Flat));
}

#[test]
fn golden_gouraud() {
    check("shading/gouraud", &shading_scene(Shading::Gouraud));
}

#[test]
fn golden_phong() {
    check("shading/phong", &shading_scene(Shading::Phong));
}

fn scene_file(name: &str, width: u32, height: u32) -> Scene {
    let mut s = illume::io::load_scene(&repo().join("scenes").join(name)).unwrap();
    s.image.width = width;
    s.image.height = height;
    s
}

#[test]
fn golden_trace_default() {
    let mut s = scene_file("default.toml", 192, 108);
    s.image.samples = 1;
    check("trace/default", &render(&s, Backend::Trace));
}

#[test]
fn golden_trace_mirror_with_shadows() {
    let s = scene_file("mirror.toml", 160, 120);
    assert!(s.render.shadows, "the mirror scene casts shadows");
    check("trace/mirror", &render(&s, Backend::Trace));
}

#[test]
fn golden_supersampled_both_backends() {
    let mut s = scene_file("spheres.toml", 120, 120);
    s.image.samples = 9;
    check("supersampled/raster", &render(&s, Backend::Raster));
    check("supersampled/trace", &render(&s, Backend::Trace));
}
