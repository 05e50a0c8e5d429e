//! Pixel values computed by hand from the equations of SPEC §1.

use super::*;
use illume::scene::Shading;

/// A sphere of radius 1 at the origin seen head-on from z = 5, 101×101 pixels
/// (pixel 50's centre is the image centre), lit by a directional light from
/// behind the eye: at the front point N = V = L, so N·L = 1 and R·V = 1.
const HEAD_ON: &str = r#"
[image]
width = 101
height = 101
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
[ambient]
intensity = [0.3, 0.2, 0.1]
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = [0.5, 0.6, 0.4]
[materials.m]
color = [0.9, 0.5, 0.3]
ka = 0.5
kd = 0.6
ks = 0.4
specular_color = [1.0, 0.8, 0.6]
shininess = 20.0
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;

#[test]
fn head_on_sphere_centre_is_ambient_plus_diffuse_plus_specular() {
    let s = scene(HEAD_ON);
    let (ia, ip) = (Vec3::new(0.3, 0.2, 0.1), Vec3::new(0.5, 0.6, 0.4));
    let color = Vec3::new(0.9, 0.5, 0.3);
    let (ka, kd, ks) = (0.5 * color, 0.6 * color, 0.4 * Vec3::new(1.0, 0.8, 0.6));
    let expected = ia * ka + ip * kd + ip * ks;
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        assert_close8(
            pixel8(&film, 50, 50),
            code(expected),
            1,
            &format!("{backend:?}"),
        );
        // The corner sees the background.
        assert_eq!(pixel8(&film, 0, 0), [0, 0, 0]);
    }
    // Blinn–Phong gives the same peak (H = N there).
    let mut blinn = s.clone();
    blinn.render.specular = illume::scene::SpecularModel::Blinn;
    assert_close8(
        pixel8(&render(&blinn, Backend::Raster), 50, 50),
        code(expected),
        1,
        "blinn",
    );
}

#[test]
fn each_term_switched_off_removes_exactly_its_share() {
    let s = scene(HEAD_ON);
    let color = Vec3::new(0.9, 0.5, 0.3);
    let ambient = Vec3::new(0.3, 0.2, 0.1) * 0.5 * color;
    let diffuse = Vec3::new(0.5, 0.6, 0.4) * 0.6 * color;
    let specular = Vec3::new(0.5, 0.6, 0.4) * 0.4 * Vec3::new(1.0, 0.8, 0.6);
    let cases = [
        ("ambient", ambient),
        ("diffuse", diffuse),
        ("specular", specular),
    ];
    for (name, removed) in cases {
        let mut t = s.clone();
        match name {
            "ambient" => t.render.terms.ambient = false,
            "diffuse" => t.render.terms.diffuse = false,
            _ => t.render.terms.specular = false,
        }
        let expected = ambient + diffuse + specular - removed;
        let film = render(&t, Backend::Raster);
        let got = film.get(50, 50);
        assert!(
            (got - expected).abs().max_element() < 2e-3,
            "{name} off: {got} vs {expected}"
        );
    }
}

/// A square facing the camera at distance 4, lit by a point light on its
/// axis at distance `d` in front of it.
fn lambert_scene(attenuation: &str, d: f32) -> String {
    format!(
        r#"
[image]
width = 41
height = 41
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
fov = 20.0
[ambient]
intensity = 0.1
[[lights]]
position = [0.0, 0.0, {d}]
intensity = [0.8, 0.8, 0.8]
attenuation = {attenuation}
[materials.m]
ka = 1.0
kd = 0.5
ks = 0.0
[[objects]]
plane = {{ point = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }}
material = "m"
"#
    )
}

#[test]
fn attenuation_forms_at_the_pixel() {
    // Centre pixel: I = 0.1·1 + f_att(d)·0.8·0.5·(N·L = 1).
    for d in [0.5f32, 1.0, 4.0] {
        let forms: [(&str, f32); 4] = [
            ("\"none\"", 1.0),
            ("\"inverse\"", 1.0 / d),
            ("\"inverse-square\"", 1.0 / (d * d)),
            (
                "{ c1 = 1.0, c2 = 0.5, c3 = 0.25 }",
                (1.0 / (1.0 + 0.5 * d + 0.25 * d * d)).min(1.0),
            ),
        ];
        // The rendered values, per backend, to check the lecture's ordering on them.
        let mut rendered = [Vec::new(), Vec::new()];
        for (form, f) in forms {
            let s = scene(&lambert_scene(form, d));
            for (k, backend) in [Backend::Raster, Backend::Trace].into_iter().enumerate() {
                let got = render(&s, backend).get(20, 20).x;
                let expected = 0.1 + f * 0.4;
                assert!(
                    (got - expected).abs() < 1e-3,
                    "{form} at d = {d} ({backend:?}): {got} vs {expected}"
                );
                rendered[k].push(got);
            }
        }
        for v in &rendered {
            // Near the light 1/d² > 1/d > none > safe; far from it none > 1/d > 1/d².
            if d == 0.5 {
                assert!(v[2] > v[1] && v[1] > v[0] && v[0] > v[3], "{v:?}");
            }
            if d == 4.0 {
                assert!(v[0] > v[1] && v[1] > v[2] && v[3] > v[2], "{v:?}");
            }
        }
    }
}

#[test]
fn light_on_the_surface_is_finite() {
    // The light sits exactly on the plane at the centre: d = 0 there.
    let s = scene(&lambert_scene("\"inverse-square\"", 0.0));
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        assert!(
            film.pixels
                .iter()
                .all(|p| p.is_finite() && p.min_element() >= 0.0),
            "{backend:?}"
        );
    }
}

#[test]
fn depth_cue_far_takes_the_cue_colour_near_is_unchanged() {
    let text = r#"
[image]
width = 120
height = 60
[camera]
eye = [0.0, 0.0, 0.0]
target = [0.0, 0.0, -1.0]
fov = 40.0
far = 200.0
[ambient]
intensity = 0.5
[depth_cue]
color = [0.2, 0.4, 0.6]
front = 5.0
back = 20.0
front_scale = 1.0
back_scale = 0.0
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 0.5
[materials.m]
color = [1.0, 0.5, 0.2]
ka = 0.6
kd = 0.8
ks = 0.0
[[objects]]
name = "near"
sphere = { center = [-1.0, 0.0, -3.0], radius = 0.5 }
material = "m"
[[objects]]
name = "far"
sphere = { center = [20.0, 0.0, -60.0], radius = 10.0 }
material = "m"
"#;
    let s = scene(text);
    let mut plain = s.clone();
    plain.render.terms.depth_cue = false;
    for backend in [Backend::Raster, Backend::Trace] {
        let cued = render(&s, backend);
        let uncued = render(&plain, backend);
        // The near sphere's centre projects to x = 60 − 0.333/tan(20°)·30 ≈ 32.5.
        let (nx, ny) = (32, 30);
        assert_ne!(pixel8(&uncued, nx, ny), [0, 0, 0], "near sphere is there");
        assert_eq!(
            cued.get(nx, ny),
            uncued.get(nx, ny),
            "{backend:?}: near sphere unchanged at s_f = 1"
        );
        // The far sphere's centre projects to x = 60 + (20/60)/tan(20°)·30 ≈ 87.5.
        let (fx, fy) = (87, 30);
        assert_ne!(pixel8(&uncued, fx, fy), [0, 0, 0], "far sphere is there");
        assert_close8(
            pixel8(&cued, fx, fy),
            code(Vec3::new(0.2, 0.4, 0.6)),
            0,
            &format!("{backend:?}: far sphere is I_dc"),
        );
        // The background is never cued.
        assert_eq!(pixel8(&cued, 119, 0), [0, 0, 0]);
    }
}

#[test]
fn flat_shaded_polygon_is_uniform_and_phong_is_not() {
    let text = r#"
[image]
width = 64
height = 64
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 50.0
[ambient]
intensity = 0.1
[[lights]]
position = [0.8, 0.6, 0.7]
intensity = 1.0
attenuation = "inverse"
[materials.m]
ka = 1.0
kd = 0.7
ks = 0.3
shininess = 8.0
[[objects]]
mesh = "models/quad.obj"
material = "m"
"#;
    let mut s = scene(text);
    s.render.shading = Shading::Flat;
    let flat = render(&s, Backend::Raster);
    s.render.shading = Shading::Phong;
    let phong = render(&s, Backend::Raster);
    // The quad spans [-1, 1]² at z = 0: pixels 16..48 hold it; stay inside.
    let inside: Vec<[u8; 3]> = (18..46)
        .flat_map(|y| (18..46).map(move |x| (x, y)))
        .map(|(x, y)| pixel8(&flat, x, y))
        .collect();
    assert!(
        inside.iter().all(|p| *p == inside[0]),
        "flat quad is not uniform"
    );
    assert_ne!(inside[0], [0, 0, 0]);
    let varied: std::collections::HashSet<[u8; 3]> =
        (18..46).map(|x| pixel8(&phong, x, 30)).collect();
    assert!(varied.len() > 5, "phong should vary across the quad");
}

#[test]
fn gouraud_and_phong_differ_where_the_highlight_falls_between_vertices() {
    let text = r#"
[image]
width = 96
height = 96
[camera]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]
fov = 40.0
[ambient]
intensity = 0.1
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 0.6
[materials.m]
ka = 0.5
kd = 0.5
ks = 0.5
shininess = 200.0
"#;
    let mut s = scene(text);
    // 8 slices: the point facing the camera (+z) lies between vertices.
    let mut mesh = uv_sphere(Vec3::ZERO, 1.0, 8);
    mesh.transform(&illume::math::Transform {
        rotate_degrees: Vec3::new(0.0, 22.5, 0.0),
        ..Default::default()
    });
    add_mesh(&mut s, mesh, "m");
    s.render.shading = Shading::Phong;
    let phong = render(&s, Backend::Raster);
    s.render.shading = Shading::Gouraud;
    let gouraud = render(&s, Backend::Raster);
    let peak = |f: &Film| f.pixels.iter().map(|p| p.x).fold(0.0f32, f32::max);
    // Phong reaches the full highlight 0.05 + 0.3 + 0.3 = 0.65 near the centre,
    // Gouraud interpolates vertex values far from the highlight.
    assert!(peak(&phong) > 0.6, "phong peak {}", peak(&phong));
    assert!(
        peak(&gouraud) < peak(&phong) - 0.1,
        "gouraud {} vs phong {}",
        peak(&gouraud),
        peak(&phong)
    );
}

#[test]
fn culling_halves_the_triangles_and_keeps_the_image() {
    let text = "[image]\nwidth = 128\nheight = 128\n[camera]\neye = [0.3, 0.4, 4.0]\ntarget = [0.0, 0.0, 0.0]\n[[lights]]\nposition = [2.0, 3.0, 4.0]\n[materials.m]\nks = 0.3\n";
    let mut s = scene(text);
    let mesh = uv_sphere(Vec3::ZERO, 1.0, 48);
    // From a finite distance a little less than half a sphere faces the eye:
    // count the front faces from the geometry.
    let eye = s.camera.eye;
    let front = (0..mesh.triangles.len())
        .filter(|&t| {
            let [a, b, c] = mesh.triangle_positions(t);
            (b - a).cross(c - a).dot(eye - a) > 0.0
        })
        .count();
    add_mesh(&mut s, mesh, "m");
    let culled = illume::render(&s, &NoProgress);
    s.render.cull_backfaces = false;
    let all = illume::render(&s, &NoProgress);
    let (c, a) = (
        culled.stats.raster().unwrap().setup,
        all.stats.raster().unwrap().setup,
    );
    assert_eq!(c.submitted, a.submitted);
    // Every triangle is culled or not by its facing (tiny ones may cover no sample).
    assert_eq!(c.culled + c.binned + c.empty, a.binned + a.empty);
    let kept = (c.binned + c.empty) as f64;
    assert!(
        (kept / front as f64 - 1.0).abs() < 0.01,
        "kept {kept}, front-facing {front}"
    );
    let ratio = c.binned as f64 / a.binned as f64;
    assert!(
        (0.3..0.55).contains(&ratio),
        "culling kept {} of {} ({ratio})",
        c.binned,
        a.binned
    );
    // The image is the same (up to silhouette samples that a back face wins by the fill
    // rule), in every shading mode.
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        s.render.shading = shading;
        s.render.cull_backfaces = true;
        let culled = illume::render(&s, &NoProgress).film;
        s.render.cull_backfaces = false;
        let all = illume::render(&s, &NoProgress).film;
        let differ = culled
            .pixels
            .iter()
            .zip(&all.pixels)
            .filter(|(p, q)| p != q)
            .count();
        assert!(
            differ <= culled.pixels.len() / 500,
            "{shading:?}: {differ} pixels changed"
        );
        assert!(
            culled.pixels.iter().filter(|p| p.x > 0.05).count() > 3000,
            "{shading:?}: the sphere is lit"
        );
    }
}

const NEAR_PLANE: &str = r#"
[image]
width = 80
height = 60
[camera]
eye = [0.0, 1.0, 0.0]
target = [0.0, 1.0, -1.0]
near = 0.5
far = 50.0
[ambient]
intensity = 0.5
[materials.m]
ka = 1.0
"#;

#[test]
fn geometry_behind_the_eye_never_shows() {
    let mut s = scene(NEAR_PLANE);
    // A large triangle entirely behind the eye (z > 0), facing it.
    let mut b = MeshBuilder::new();
    b.positions = vec![
        Vec3::new(-50.0, -50.0, 2.0),
        Vec3::new(50.0, -50.0, 2.0),
        Vec3::new(0.0, 50.0, 2.0),
    ];
    b.add_polygon([(0, None), (2, None), (1, None)], 0);
    add_mesh(&mut s, b.build(60.0).0, "m");
    s.render.cull_backfaces = false;
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        assert!(
            film.pixels.iter().all(|p| *p == Vec3::ZERO),
            "{backend:?} drew geometry behind the eye"
        );
    }
}

#[test]
fn triangle_crossing_the_near_plane_shows_its_front_part() {
    let mut s = scene(NEAR_PLANE);
    // A floor triangle from far in front (z = −20) to behind the eye (z = +5), at y = 0.
    let mut b = MeshBuilder::new();
    b.positions = vec![
        Vec3::new(-30.0, 0.0, 5.0),
        Vec3::new(30.0, 0.0, 5.0),
        Vec3::new(0.0, 0.0, -20.0),
    ];
    b.add_polygon([(0, None), (1, None), (2, None)], 0);
    add_mesh(&mut s, b.build(60.0).0, "m");
    let raster = render(&s, Backend::Raster);
    let trace = render(&s, Backend::Trace);
    // The lower half of the image sees the floor (ambient only: I_a·k_a = 0.5 · 1).
    assert_close8(
        pixel8(&raster, 40, 59),
        code(Vec3::splat(0.5)),
        0,
        "floor below the eye",
    );
    assert_eq!(pixel8(&raster, 40, 5), [0, 0, 0], "sky above the horizon");
    let covered = raster.pixels.iter().filter(|p| **p != Vec3::ZERO).count();
    assert!(covered > 80 * 60 / 3, "only {covered} pixels of floor");
    assert!(
        psnr(&raster, &trace) > 40.0,
        "raster and trace disagree: {} dB",
        psnr(&raster, &trace)
    );
}

#[test]
fn orthographic_camera_sees_parallel_rays() {
    let text = r#"
[image]
width = 64
height = 64
[camera]
eye = [0.0, 0.0, 10.0]
target = [0.0, 0.0, 0.0]
projection = "orthographic"
view_height = 4.0
[ambient]
intensity = 0.0
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
[materials.m]
kd = 1.0
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;
    let s = scene(text);
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        // With parallel rays the sphere's image is a disc of radius 1/4 of the view: 16 px.
        let covered = film.pixels.iter().filter(|p| p.x > 0.0).count() as f32;
        let disc = std::f32::consts::PI * 16.0 * 16.0;
        assert!(
            (covered / disc - 1.0).abs() < 0.05,
            "{backend:?}: {covered} vs {disc}"
        );
        // Lambert at a point whose normal makes angle θ with the view: I = cos θ.
        // Pixel (40, 32) is 8.5 px right of centre: x = 8.5/16, cos θ = sqrt(1 − x²).
        let x = 8.5f32 / 16.0;
        let expected = (1.0 - x * x).sqrt();
        assert!(
            (film.get(40, 31).x - expected).abs() < 0.01
                || (film.get(40, 32).x - expected).abs() < 0.01
        );
    }
}

#[test]
fn supersampling_averages_the_samples_of_an_edge_pixel() {
    // Orthographic, 20 × 20 pixels over [-1, 1]²: raster x = 10·(world x + 1).
    // A unit-colour quad ends at world x = 0.05, raster x = 10.5, the middle of pixel 10.
    let text = r#"
[image]
width = 20
height = 20
samples = 4
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
projection = "orthographic"
view_height = 2.0
[materials.white]
kd = 1.0
unlit = true
"#;
    let mut s = scene(text);
    let mut b = MeshBuilder::new();
    b.positions = vec![
        Vec3::new(-2.0, -2.0, 0.0),
        Vec3::new(0.05, -2.0, 0.0),
        Vec3::new(0.05, 2.0, 0.0),
        Vec3::new(-2.0, 2.0, 0.0),
    ];
    b.add_polygon((0..4).map(|i| (i, None)), 0);
    add_mesh(&mut s, b.build(60.0).0, "white");
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        // 2 × 2 grid at offsets 0.25 and 0.75: two of the four samples of pixel 10 are covered.
        assert_eq!(film.get(9, 7).x, 1.0, "{backend:?}");
        assert_eq!(film.get(10, 7).x, 0.5, "{backend:?}");
        assert_eq!(film.get(11, 7).x, 0.0, "{backend:?}");
    }
}

/// A square facing +z at the origin, lit by a directional light from the
/// side the camera is on (SPEC §2, two-sided lighting).
fn lit_square(eye_z: f32, cull: bool, shading: Shading) -> Scene {
    let mut s = scene(&format!(
        r#"
[image]
width = 41
height = 41
[camera]
eye = [0.0, 0.0, {eye_z}]
target = [0.0, 0.0, 0.0]
fov = 30.0
[render]
cull_backfaces = {cull}
shading = "{}"
[ambient]
intensity = 0.2
[[lights]]
kind = "directional"
direction = [0.0, 0.0, {}]
intensity = 0.7
[materials.m]
ka = 0.5
kd = 0.6
ks = 0.3
shininess = 10.0
"#,
        format!("{shading:?}").to_lowercase(),
        -eye_z.signum()
    ));
    let mut b = MeshBuilder::new();
    b.positions = vec![
        Vec3::new(-1.0, -1.0, 0.0),
        Vec3::new(1.0, -1.0, 0.0),
        Vec3::new(1.0, 1.0, 0.0),
        Vec3::new(-1.0, 1.0, 0.0),
    ];
    b.add_polygon([(0, None), (1, None), (2, None), (3, None)], 0);
    add_mesh(&mut s, b.build(60.0).0, "m");
    s
}

#[test]
fn a_back_face_is_lit_as_the_front_with_culling_off() {
    // Head-on from either side with the light behind the eye: N·L = R·V = 1
    // once the normal is turned towards the viewer.
    let expected = Vec3::splat(0.2 * 0.5 + 0.7 * 0.6 + 0.7 * 0.3);
    for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
        for backend in [Backend::Raster, Backend::Trace] {
            let what = format!("{backend:?} {shading:?}");
            let front = render(&lit_square(5.0, false, shading), backend);
            let back = render(&lit_square(-5.0, false, shading), backend);
            // (Gouraud lights the corners, where V is off the normal: only the
            // agreement of the two sides is checked there.)
            if shading != Shading::Gouraud {
                assert_close8(pixel8(&front, 20, 20), code(expected), 1, &what);
            }
            assert_eq!(
                pixel8(&back, 20, 20),
                pixel8(&front, 20, 20),
                "{what}: the back face"
            );
            // With culling on, the back face is not drawn at all.
            let culled = render(&lit_square(-5.0, true, shading), backend);
            assert!(
                culled.pixels.iter().all(|p| *p == Vec3::ZERO),
                "{what}: a culled back face was drawn"
            );
            let front_culled = render(&lit_square(5.0, true, shading), backend);
            assert_eq!(
                pixel8(&front_culled, 20, 20),
                pixel8(&front, 20, 20),
                "{what}"
            );
        }
    }
}
