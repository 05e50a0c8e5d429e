//! The ray tracer's own features: mirrors, shadows, and their offsets.

use super::*;

/// A mirror sphere seen head-on; behind the eye, a wall of a known uniform
/// (unlit) colour faces it. The centre pixel's reflected ray returns straight
/// towards the eye and sees the wall.
const MIRROR: &str = r#"
[image]
width = 101
height = 101
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
fov = 30.0
[render]
backend = "trace"
max_depth = 3
[ambient]
intensity = 0.4
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
intensity = 0.5
[materials.mirror]
color = [1.0, 1.0, 1.0]
ka = 0.1
kd = 0.2
ks = 0.0
mirror = [0.8, 0.6, 0.4]
[materials.wall]
color = [0.5, 0.75, 1.0]
kd = 1.0
unlit = true
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "mirror"
[[objects]]
plane = { point = [0.0, 0.0, 10.0], normal = [0.0, 0.0, -1.0] }
material = "wall"
"#;

#[test]
fn mirror_shows_kr_times_what_it_sees_plus_its_own_terms() {
    let s = scene(MIRROR);
    let film = render(&s, Backend::Trace);
    let local = Vec3::splat(0.4 * 0.1 + 0.5 * 0.2);
    let seen = Vec3::new(0.5, 0.75, 1.0);
    let expected = local + Vec3::new(0.8, 0.6, 0.4) * seen;
    assert_close8(pixel8(&film, 50, 50), code(expected), 1, "mirror centre");
    // Mirror off: only the local terms.
    let mut off = s.clone();
    off.render.terms.mirror = false;
    assert_close8(
        pixel8(&render(&off, Backend::Trace), 50, 50),
        code(local),
        1,
        "mirror off",
    );
    // Depth 0: the reflection sees the background (black).
    let mut shallow = s.clone();
    shallow.render.max_depth = 0;
    assert_close8(
        pixel8(&render(&shallow, Backend::Trace), 50, 50),
        code(local),
        1,
        "max_depth 0",
    );
}

#[test]
fn mirrors_recurse_between_two_walls() {
    // Two parallel mirrors: the centre ray bounces max_depth times, each bounce
    // multiplying by k_r, and ends on the background.
    let text = r#"
[image]
width = 11
height = 11
background = [1.0, 1.0, 1.0]
[camera]
eye = [0.0, 0.0, 0.0]
target = [0.0, 0.0, -1.0]
fov = 10.0
near = 0.01
[render]
backend = "trace"
cull_backfaces = false
max_depth = 3
[ambient]
intensity = 0.0
[materials.m]
kd = 0.0
mirror = 0.5
[[objects]]
plane = { point = [0.0, 0.0, -1.0], normal = [0.0, 0.0, 1.0] }
material = "m"
[[objects]]
plane = { point = [0.0, 0.0, 1.0], normal = [0.0, 0.0, -1.0] }
material = "m"
"#;
    let s = scene(text);
    // Bounces: hit at depth 0, 1, 2, 3; the 4th reflection is beyond max_depth → background.
    let got = render(&s, Backend::Trace).get(5, 5).x;
    assert!((got - 0.5f32.powi(4)).abs() < 1e-4, "{got}");
}

const SHADOW: &str = r#"
[image]
width = 160
height = 120
[camera]
eye = [0.0, 3.0, 6.0]
target = [0.0, 0.5, 0.0]
fov = 40.0
[render]
backend = "trace"
shadows = true
[ambient]
intensity = 0.2
[[lights]]
position = [0.0, 6.0, 0.0]
intensity = 0.8
[materials.m]
ka = 1.0
kd = 0.8
ks = 0.3
shininess = 20.0
[[objects]]
plane = { point = [0.0, 0.0, 0.0], normal = [0.0, 1.0, 0.0] }
material = "m"
[[objects]]
sphere = { center = [0.0, 1.0, 0.0], radius = 1.0 }
material = "m"
"#;

/// The raster position of a world point in the SHADOW scene.
fn project(s: &Scene, p: Vec3) -> (u32, u32) {
    let view = s.camera.view(s.image.width, s.image.height);
    let r = view.clip_to_raster(view.to_clip(p));
    (r.x as u32, r.y as u32)
}

#[test]
fn floor_under_the_sphere_is_in_shadow_beside_it_is_lit() {
    let s = scene(SHADOW);
    let lit = {
        let mut t = s.clone();
        t.render.shadows = false;
        render(&t, Backend::Trace)
    };
    let shadowed = render(&s, Backend::Trace);
    // The light is straight above: the sphere's shadow on the floor is a disc of radius
    // 1·6/5 around the origin; the point (0, 0, 1.15) is inside it, in front of the
    // sphere's contact, and visible from the camera.
    let (x, y) = project(&s, Vec3::new(0.0, 0.0, 1.15));
    assert_close8(
        pixel8(&shadowed, x, y),
        code(Vec3::splat(0.2)),
        1,
        "in shadow: ambient only",
    );
    assert!(
        lit.get(x, y).x > 0.3,
        "without shadows the same point is lit"
    );
    // Beside the shadow the floor is lit, identically with and without shadows.
    let (x, y) = project(&s, Vec3::new(2.5, 0.0, 0.5));
    assert!(shadowed.get(x, y).x > 0.3);
    assert_eq!(shadowed.get(x, y), lit.get(x, y));
}

#[test]
fn no_shadow_acne_on_lit_curved_and_flat_surfaces() {
    let s = scene(SHADOW);
    let mut t = s.clone();
    t.render.shadows = false;
    let lit = render(&t, Backend::Trace);
    let shadowed = render(&s, Backend::Trace);
    // Wherever a point sees the light (N·L > 0 on the sphere's upper half, the floor
    // outside the shadow disc), shadows must change nothing: compare the pixels the
    // shadow disc and the sphere's lower half cannot reach.
    let view = s.camera.view(s.image.width, s.image.height);
    let mut compared = 0;
    for y in 0..s.image.height {
        for x in 0..s.image.width {
            let (ray, _) = view.primary_ray(x as f32 + 0.5, y as f32 + 0.5);
            let sphere_t = ray.intersect_sphere(Vec3::Y, 1.0, 0.0, f32::INFINITY);
            let floor_t = ray.intersect_plane(Vec3::ZERO, Vec3::Y, 0.0, f32::INFINITY);
            let safe = match (sphere_t, floor_t) {
                (Some(t), _) => ray.at(t).y > 1.05,
                (None, Some(t)) => {
                    let p = ray.at(t);
                    (p.x * p.x + p.z * p.z).sqrt() > 1.3
                }
                _ => false,
            };
            if safe {
                compared += 1;
                assert_eq!(shadowed.get(x, y), lit.get(x, y), "acne at pixel {x},{y}");
            }
        }
    }
    assert!(compared > 5000);
}

#[test]
fn no_light_leaks_at_the_contact_point() {
    // A camera just above the floor looks under the sphere at its contact point.
    let mut s = scene(SHADOW);
    s.camera.eye = Vec3::new(0.0, 0.25, 5.0);
    s.camera.target = Vec3::new(0.0, 0.25, 0.0);
    let film = render(&s, Backend::Trace);
    let view = s.camera.view(s.image.width, s.image.height);
    let mut checked = 0;
    for dz in [0.02f32, 0.05, 0.1, 0.2, 0.4] {
        let (x, y) = project(&s, Vec3::new(0.0, 0.0, dz));
        let (ray, _) = view.primary_ray(x as f32 + 0.5, y as f32 + 0.5);
        let floor = ray.intersect_plane(Vec3::ZERO, Vec3::Y, 0.0, f32::INFINITY);
        let sphere = ray.intersect_sphere(Vec3::Y, 1.0, 0.0, f32::INFINITY);
        if floor.is_some_and(|f| sphere.is_none_or(|t| f < t)) {
            // The floor under the sphere sees no light from above: ambient only.
            assert_close8(
                pixel8(&film, x, y),
                code(Vec3::splat(0.2)),
                1,
                &format!("floor at dz = {dz}"),
            );
            checked += 1;
        }
    }
    assert!(checked >= 3, "only {checked} contact points visible");
}

#[test]
fn a_point_in_shadow_keeps_its_ambient_term_only_for_that_light() {
    // Two lights; the sphere blocks one of them from the floor point under it.
    let text = SHADOW.replace("[materials.m]", "[[lights]]\nkind = \"directional\"\ndirection = [0.0, -1.0, -1.0]\nintensity = 0.3\n[materials.m]");
    let s = scene(&text);
    let film = render(&s, Backend::Trace);
    let (x, y) = project(&s, Vec3::new(0.0, 0.0, 1.15));
    // Light 1 (above) is blocked; light 2 from behind-above reaches the point at N·L = cos 45°.
    let expected = 0.2 + 0.3 * 0.8 * std::f32::consts::FRAC_1_SQRT_2;
    let got = film.get(x, y).x;
    assert!((got - expected).abs() < 0.01, "{got} vs {expected}");
}
