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

/// A sphere of an emissive-only material (k_a = k_d = k_s = 0) under a
/// light and ambient light.
fn glowing_sphere(material: &str) -> String {
    format!(
        r#"
[image]
width = 41
height = 41
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
[ambient]
intensity = 0.5
[[lights]]
position = [2.0, 3.0, 4.0]
intensity = 1.0
{material}
"#
    )
}

#[test]
fn an_emissive_only_material_renders_exactly_its_emission() {
    let ke = Vec3::new(0.3, 0.6, 0.9);
    let s = scene(&glowing_sphere(
        "[materials.glow]\nka = 0.0\nkd = 0.0\nks = 0.0\nemission = [0.3, 0.6, 0.9]\n\
         [[objects]]\nsphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }\nmaterial = \"glow\"",
    ));
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        // Every pixel the sphere covers fully is k_e, lit side and dark side alike.
        for (x, y) in [(20, 20), (14, 20), (26, 20), (20, 14), (20, 26)] {
            assert_eq!(film.get(x, y), ke, "{backend:?} ({x}, {y})");
        }
        assert_eq!(film.get(0, 0), Vec3::ZERO);
    }
}

#[test]
fn mtl_ke_is_the_emission() {
    let dir = std::env::temp_dir().join(format!("illume-ke-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("glow.mtl"),
        "newmtl glow\nKa 0 0 0\nKd 0 0 0\nKs 0 0 0\nKe 0.25 0.5 0.75\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("glow.obj"),
        "mtllib glow.mtl\nv -2 -2 0\nv 2 -2 0\nv 2 2 0\nv -2 2 0\nusemtl glow\nf 1 2 3 4\n",
    )
    .unwrap();
    let text = glowing_sphere("[[objects]]\nmesh = \"glow.obj\"");
    let s = illume::io::parse_scene(&text, &dir.join("glow.toml"), Some(&dir)).unwrap();
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        assert_eq!(film.get(20, 20), Vec3::new(0.25, 0.5, 0.75), "{backend:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
