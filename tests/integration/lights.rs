//! Spot lights (SPEC §1) rendered by both backends, against values computed by hand.

use super::*;

/// A floor (y = 0, facing up) seen straight down through an orthographic
/// camera, 0.1 world units a pixel: pixel (50 + k, 50) has its centre k/10
/// from the middle, which lies under a spot 2 above it that points down.
fn spot_on_a_floor(cone: &str) -> Scene {
    scene(&format!(
        r#"
[image]
width = 101
height = 101
[camera]
eye = [0.0, 10.0, 0.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
projection = "orthographic"
view_height = 10.1
[ambient]
intensity = 0.1
[[lights]]
kind = "spot"
position = [0.0, 2.0, 0.0]
direction = [0.0, -1.0, 0.0]
intensity = 1.0
{cone}
[materials.floor]
ka = 0.5
kd = 0.8
[[objects]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }}
material = "floor"
"#
    ))
}

/// At distance r from the middle of the disc: cos α = N·L = 2/√(4 + r²).
fn floor_value(spot: f32) -> Vec3 {
    let r = 1.0f32;
    let n_dot_l = 2.0 / (4.0 + r * r).sqrt();
    Vec3::splat(0.1 * 0.5 + 0.8 * spot * n_dot_l)
}

#[test]
fn a_warn_spot_lights_a_disc_on_a_floor() {
    let s = spot_on_a_floor("exponent = 8.0\ncutoff = 30.0");
    // At r = 1, cos α = 2/√5, so cos⁸ α = (4/5)⁴ = 0.4096.
    let ring = floor_value(0.4096);
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        let what = format!("{backend:?}");
        // The middle: on the axis, N·L = 1, f_spot = 1.
        assert_close8(pixel8(&film, 50, 50), code(Vec3::splat(0.85)), 1, &what);
        for (x, y) in [(60, 50), (40, 50), (50, 60), (50, 40)] {
            assert_close8(pixel8(&film, x, y), code(ring), 1, &what);
        }
        // Outside the cone (tan 30° · 2 = 1.155 from the middle): ambient only.
        for (x, y) in [(0, 50), (50, 0), (63, 50), (100, 100)] {
            assert_eq!(
                pixel8(&film, x, y),
                code(Vec3::splat(0.05)),
                "{what} ({x}, {y})"
            );
        }
    }
}

#[test]
fn a_gltf_style_spot_ramps_between_its_cones() {
    let s = spot_on_a_floor("inner_cone = 15.0\nouter_cone = 30.0");
    // r = 1: t = (2/√5 − cos 30°)/(cos 15° − cos 30°) = 0.284301, t² = 0.080827.
    let ring = floor_value(0.080_827);
    // r = 0.5 lies inside the inner cone (α = 14.04°): full intensity.
    let inner = Vec3::splat(0.05 + 0.8 * 2.0 / 4.25f32.sqrt());
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        let what = format!("{backend:?}");
        assert_close8(pixel8(&film, 50, 50), code(Vec3::splat(0.85)), 1, &what);
        assert_close8(pixel8(&film, 55, 50), code(inner), 1, &what);
        assert_close8(pixel8(&film, 60, 50), code(ring), 1, &what);
        for (x, y) in [(0, 50), (64, 50), (100, 100)] {
            assert_eq!(
                pixel8(&film, x, y),
                code(Vec3::splat(0.05)),
                "{what} ({x}, {y})"
            );
        }
    }
}

#[test]
fn explain_shows_the_spot_factor() {
    let s = spot_on_a_floor("exponent = 8.0\ncutoff = 30.0");
    let e = illume::explain(&s, 60, 50).unwrap();
    let json = e.to_json(&s);
    let light = &json["samples"][0]["lights"][0];
    assert_eq!(light["kind"], "spot");
    let spot = light["spot"].as_f64().unwrap();
    assert!((spot - 0.4096).abs() < 1e-4, "{spot}");
    assert!(
        e.to_text(&s).contains("f_spot = 0.4096"),
        "{}",
        e.to_text(&s)
    );
}
