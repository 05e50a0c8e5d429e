//! The rasterizer and the ray tracer render the same scene to the same image
//! where both apply (no mirrors, no shadows): the proof the model is shared.

use super::*;
use illume::scene::Shading;

/// Raster (Phong) against trace: PSNR at least `min_db` (set 3 dB under the
/// measured value) and at most `max_off` pixels more than 8 codes apart (a
/// silhouette sample may fall on either side of a tessellated edge).
fn agreement(path: &str, width: u32, height: u32, min_db: f64, max_off: usize) {
    let mut s = illume::io::load_scene(&repo().join(path)).unwrap();
    s.image.width = width;
    s.image.height = height;
    s.render.shading = Shading::Phong;
    let raster = render(&s, Backend::Raster);
    let trace = render(&s, Backend::Trace);
    let db = psnr(&raster, &trace);
    let (a, b) = (
        raster.to_rgb8(illume::film::Encoding::Linear),
        trace.to_rgb8(illume::film::Encoding::Linear),
    );
    let off = a
        .chunks(3)
        .zip(b.chunks(3))
        .filter(|(p, q)| p.iter().zip(*q).any(|(x, y)| x.abs_diff(*y) > 8))
        .count();
    eprintln!("{path}: raster vs trace PSNR {db:.1} dB, {off} pixels more than 8 codes apart");
    assert!(
        db >= min_db,
        "{path}: raster and trace differ, PSNR {db:.1} dB < {min_db}"
    );
    assert!(
        off <= max_off,
        "{path}: {off} pixels differ by more than 8 codes (cap {max_off})"
    );
}

// Measured on 2026-12-13 (the commit that set them): default 61.9 dB with 18
// pixels (of 57,600) more than 8 codes apart; the 5 × 5 grid at one sample per
// pixel 43.0 dB with 42 (of 40,000) — silhouette pixels, all of them.
const MEASURED_DEFAULT_DB: f64 = 61.9;
const MAX_OFF_DEFAULT: usize = 30;
const MEASURED_SPHERES_DB: f64 = 43.0;
const MAX_OFF_SPHERES: usize = 60;

#[test]
fn default_scene_agrees() {
    agreement(
        "scenes/default.toml",
        320,
        180,
        MEASURED_DEFAULT_DB - 3.0,
        MAX_OFF_DEFAULT,
    );
}

#[test]
fn sphere_grid_agrees() {
    agreement(
        "scenes/spheres.toml",
        200,
        200,
        MEASURED_SPHERES_DB - 3.0,
        MAX_OFF_SPHERES,
    );
}

#[test]
fn thread_count_does_not_change_the_image() {
    let mut s = illume::io::load_scene(&repo().join("scenes/default.toml")).unwrap();
    s.image.width = 200;
    s.image.height = 120;
    for backend in [Backend::Raster, Backend::Trace] {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| render(&s, backend));
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| render(&s, backend));
        assert!(one == three, "{backend:?} depends on the thread count");
    }
}

#[test]
fn a_sphere_cut_by_the_near_plane_looks_the_same_in_both_backends() {
    // The near plane (2.5 from the eye) cuts the front cap off a unit sphere:
    // through the hole the ray meets the sphere's inside, a back face.
    let text = r#"
[image]
width = 96
height = 96
background = [0.0, 0.2, 0.0]
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 60.0
near = 2.5
[[lights]]
position = [0.0, 0.0, 2.0]
[materials.m]
ka = 0.2
kd = 0.8
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;
    let mut s = scene(text);
    for cull in [true, false] {
        s.render.cull_backfaces = cull;
        let raster = render(&s, Backend::Raster);
        let trace = render(&s, Backend::Trace);
        let centre = [pixel8(&raster, 48, 48), pixel8(&trace, 48, 48)];
        if cull {
            // The inside is a back face: culled, so the background shows in both.
            assert_eq!(centre, [code(Vec3::new(0.0, 0.2, 0.0)); 2], "culling on");
        } else {
            // Lit from inside with the normal turned to the viewer: the light at z = 2
            // reaches the far wall head-on (N·L = 1 at distance 3): 0.2·0.2 + 0.8.
            for c in centre {
                assert_close8(c, code(Vec3::splat(0.04 + 0.8)), 2, "culling off");
            }
        }
        let db = psnr(&raster, &trace);
        assert!(db > 40.0, "cull {cull}: raster vs trace {db:.1} dB");
    }
}

/// A floor and a sphere on it, with the camera's near, far and fov given.
fn floor_and_sphere(near: &str, far: &str, fov: &str) -> Scene {
    scene(&format!(
        r#"
[image]
width = 160
height = 120
background = [0.2, 0.3, 0.5]
[camera]
eye = [0.0, 1.0, 5.0]
target = [0.0, 0.8, 0.0]
near = {near}
far = {far}
fov = {fov}
[[lights]]
kind = "directional"
direction = [0.2, -1.0, -0.3]
[[objects]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }}
[[objects]]
sphere = {{ center = [0.0, 0.8, 0.0], radius = 0.8 }}
"#
    ))
}

/// Pixels whose 8-bit codes differ by more than 8 in some channel.
fn differing(a: &Film, b: &Film) -> usize {
    let (a, b) = (
        a.to_rgb8(illume::film::Encoding::Linear),
        b.to_rgb8(illume::film::Encoding::Linear),
    );
    a.chunks(3)
        .zip(b.chunks(3))
        .filter(|(p, q)| p.iter().zip(*q).any(|(x, y)| x.abs_diff(*y) > 8))
        .count()
}

#[test]
fn infinite_planes_with_far_planes_at_any_distance_agree() {
    // A grid reaching 2·far lost whole regions of the floor from far ≈ 2·10⁹ on
    // (4713 of 19200 pixels wrong at 3·10⁹).
    for far in ["100.0", "1e6", "3e9", "1e12", "1e30"] {
        let s = floor_and_sphere("0.1", far, "45.0");
        let (r, t) = (render(&s, Backend::Raster), render(&s, Backend::Trace));
        let bad = differing(&r, &t);
        assert!(
            bad <= 4,
            "far = {far}: {bad} pixels differ between the backends"
        );
    }
}

#[test]
fn tiny_near_planes_keep_depth_order() {
    // With z/w depth, near = 1e-7 made the sphere and the floor fight over 1188 pixels.
    for near in ["1e-3", "1e-5", "1e-6", "3e-7", "1e-7", "1e-9"] {
        let s = floor_and_sphere(near, "100.0", "45.0");
        let (r, t) = (render(&s, Backend::Raster), render(&s, Backend::Trace));
        let bad = differing(&r, &t);
        eprintln!("near = {near}: {bad}");
        assert!(
            bad <= 4,
            "near = {near}: {bad} pixels differ between the backends"
        );
    }
}

#[test]
fn narrow_fields_of_view_agree_or_are_refused() {
    for fov in ["1.0", "1e-3", "1e-6"] {
        let s = floor_and_sphere("0.1", "100.0", fov);
        let (r, t) = (render(&s, Backend::Raster), render(&s, Backend::Trace));
        let bad = differing(&r, &t);
        assert!(
            bad <= 4,
            "fov = {fov}: {bad} pixels differ between the backends"
        );
    }
    let e = illume::io::parse_scene("[camera]\nfov = 1e-11\n", Path::new("narrow.toml"), None)
        .unwrap_err();
    assert_eq!(e.line, Some(2));
    assert!(e.fix.contains("orthographic"), "{e}");
}
