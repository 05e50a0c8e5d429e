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
/// Pixels of the floor-and-sphere images allowed off the equations' image by
/// more than 2 codes: measured 0 in all 28 images (both backends, every near,
/// far and fov below); 8 for silhouette and horizon pixels that another
/// compiler's rounding could tip.
const EDGE: usize = 8;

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
    scene(&floor_and_sphere_text(near, far, fov, [0.0; 3], 1.0, false))
}

/// [`floor_and_sphere`]'s file, every position scaled by `scale` and then
/// moved by `offset` (the near and far planes scaled too): under a
/// directional light, without attenuation or depth cueing, the same image.
/// With `point_light`, the light is a point light (no attenuation) at
/// (3, 5, 4), scaled and moved with the rest.
fn floor_and_sphere_text(
    near: &str,
    far: &str,
    fov: &str,
    offset: [f64; 3],
    scale: f64,
    point_light: bool,
) -> String {
    let p = |v: [f64; 3]| {
        let q: Vec<String> = (0..3)
            .map(|i| format!("{:e}", v[i] * scale + offset[i]))
            .collect();
        format!("[{}]", q.join(", "))
    };
    let n = |v: &str| format!("{:e}", v.parse::<f64>().unwrap() * scale);
    format!(
        r#"
[image]
width = 160
height = 120
background = [0.2, 0.3, 0.5]
[camera]
eye = {eye}
target = {target}
near = {near}
far = {far}
fov = {fov}
{light}
[[objects]]
plane = {{ point = {origin}, normal = [0.0, 1.0, 0.0] }}
[[objects]]
sphere = {{ center = {centre}, radius = {radius:e} }}
"#,
        eye = p([0.0, 1.0, 5.0]),
        target = p([0.0, 0.8, 0.0]),
        near = if scale == 1.0 {
            near.to_string()
        } else {
            n(near)
        },
        far = if scale == 1.0 {
            far.to_string()
        } else {
            n(far)
        },
        origin = p([0.0; 3]),
        centre = p([0.0, 0.8, 0.0]),
        radius = 0.8 * scale,
        light = if point_light {
            format!(
                "[[lights]]\nkind = \"point\"\nposition = {}",
                p([3.0, 5.0, 4.0])
            )
        } else {
            "[[lights]]\nkind = \"directional\"\ndirection = [0.2, -1.0, -0.3]".to_string()
        },
    )
}

/// The image [`floor_and_sphere`] must give, from the equations alone, in f64
/// and without either backend: each pixel's centre ray from the camera's
/// frame; the nearer of the floor (y = 0) and the sphere whose view depth lies
/// in [near, far]; I = I_a·k_a + I_p·k_d·max(N·L, 0) with the defaults
/// (I_a = 0.2, k_a = 0.2, k_d = 0.8, I_p = 1, no highlight), else the
/// background; 8-bit by the direct mapping.
fn floor_and_sphere_expected(near: f64, far: f64, fov_degrees: f64) -> Vec<[u8; 3]> {
    type V = [f64; 3];
    let sub = |a: V, b: V| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: V, b: V| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let norm = |a: V| {
        let l = dot(a, a).sqrt();
        [a[0] / l, a[1] / l, a[2] / l]
    };
    let cross = |a: V, b: V| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let (w, h) = (160usize, 120usize);
    let (eye, target, centre, radius) = ([0.0, 1.0, 5.0], [0.0, 0.8, 0.0], [0.0, 0.8, 0.0], 0.8);
    let forward = norm(sub(target, eye));
    let right = norm(cross(forward, [0.0, 1.0, 0.0]));
    let up = cross(right, forward);
    let half_h = (0.5 * fov_degrees.to_radians()).tan();
    let half_w = half_h * w as f64 / h as f64;
    let to_light = norm([-0.2, 1.0, 0.3]);
    let code = |v: f64| (v.clamp(0.0, 1.0) * 255.0 + 0.5).floor() as u8;
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let nx = (2.0 * (x as f64 + 0.5) / w as f64 - 1.0) * half_w;
            let ny = (1.0 - 2.0 * (y as f64 + 0.5) / h as f64) * half_h;
            let d = norm([
                forward[0] + nx * right[0] + ny * up[0],
                forward[1] + nx * right[1] + ny * up[1],
                forward[2] + nx * right[2] + ny * up[2],
            ]);
            let in_range = |t: f64| {
                let z = t * dot(d, forward);
                t > 0.0 && z >= near && z <= far
            };
            let mut hit: Option<(f64, V)> = None;
            // The floor, seen from above.
            if d[1] < 0.0 {
                let t = -eye[1] / d[1];
                if in_range(t) {
                    hit = Some((t, [0.0, 1.0, 0.0]));
                }
            }
            // The sphere: the nearer root whose depth is in range.
            let oc = sub(eye, centre);
            let (b, c) = (dot(oc, d), dot(oc, oc) - radius * radius);
            let disc = b * b - c;
            if disc >= 0.0 {
                for t in [-b - disc.sqrt(), -b + disc.sqrt()] {
                    if in_range(t) && hit.is_none_or(|(th, _)| t < th) {
                        let p = [eye[0] + t * d[0], eye[1] + t * d[1], eye[2] + t * d[2]];
                        let n = norm(sub(p, centre));
                        // Only a face turned towards the eye is drawn (culling).
                        if dot(n, d) < 0.0 {
                            hit = Some((t, n));
                            break;
                        }
                    }
                }
            }
            out.push(match hit {
                None => [code(0.2), code(0.3), code(0.5)],
                Some((_, n)) => {
                    let i = 0.2 * 0.2 + 0.8 * dot(n, to_light).max(0.0);
                    [code(i); 3]
                }
            });
        }
    }
    out
}

/// How many pixels of `film` are more than `tol` codes off `expected`.
fn off_expected(film: &Film, expected: &[[u8; 3]], tol: u8) -> usize {
    film.to_rgb8(illume::film::Encoding::Linear)
        .chunks(3)
        .zip(expected)
        .filter(|(p, q)| p.iter().zip(q.iter()).any(|(a, b)| a.abs_diff(*b) > tol))
        .count()
}

/// Both backends against [`floor_and_sphere_expected`]: a bug that blanks or
/// shifts both at once, which their agreement alone would let through, fails
/// here. At most `edge` pixels (where a pixel's centre lies within rounding
/// of a silhouette or the horizon) may be more than 2 codes off.
fn assert_as_expected(near: f64, far: f64, fov: f64, film: &Film, edge: usize, what: &str) {
    let expected = floor_and_sphere_expected(near, far, fov);
    assert!(
        expected.iter().any(|p| *p != [51, 77, 128]),
        "{what}: the expected image shows the floor or the sphere"
    );
    let off = off_expected(film, &expected, 2);
    assert!(
        off <= edge,
        "{what}: {off} pixels differ from the equations' image"
    );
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
        let f: f64 = far.parse().unwrap();
        assert_as_expected(0.1, f, 45.0, &r, EDGE, &format!("raster, far = {far}"));
        assert_as_expected(0.1, f, 45.0, &t, EDGE, &format!("trace, far = {far}"));
    }
}

#[test]
fn tiny_near_planes_keep_depth_order() {
    // With z/w depth, near = 1e-7 made the sphere and the floor fight over 1188 pixels.
    for near in ["1e-3", "1e-5", "1e-6", "3e-7", "1e-7", "1e-9"] {
        let s = floor_and_sphere(near, "100.0", "45.0");
        let (r, t) = (render(&s, Backend::Raster), render(&s, Backend::Trace));
        let bad = differing(&r, &t);
        assert!(
            bad <= 4,
            "near = {near}: {bad} pixels differ between the backends"
        );
        let n: f64 = near.parse().unwrap();
        assert_as_expected(n, 100.0, 45.0, &r, EDGE, &format!("raster, near = {near}"));
        assert_as_expected(n, 100.0, 45.0, &t, EDGE, &format!("trace, near = {near}"));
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
        let v: f64 = fov.parse().unwrap();
        assert_as_expected(0.1, 100.0, v, &r, EDGE, &format!("raster, fov = {fov}"));
        assert_as_expected(0.1, 100.0, v, &t, EDGE, &format!("trace, fov = {fov}"));
    }
    let e = illume::io::parse_scene("[camera]\nfov = 1e-11\n", Path::new("narrow.toml"), None)
        .unwrap_err();
    assert_eq!(e.line, Some(2));
    assert!(e.fix.contains("orthographic"), "{e}");
}

/// Far from the origin (issue 18, item 10): the floor and sphere moved to UTM
/// coordinates (5·10⁶, where f32 steps by 0.5) and to 10¹⁵, and scaled to a
/// sphere of radius 8·10¹⁹, render the image the equations give at the
/// origin, in both backends (they were faceted, black or empty), and
/// `explain` prints the hit point in the file's coordinates.
#[test]
fn scenes_far_from_the_origin_render_as_at_the_origin() {
    let expected_at_origin = floor_and_sphere_expected(0.1, 100.0, 45.0);
    for (offset, scale, what) in [
        ([5.0e6, 0.0, -4.2e6], 1.0, "5·10⁶ from the origin (UTM)"),
        ([3.0e5, 2.0e4, 1.0e5], 1.0, "3·10⁵ from the origin"),
        ([1.0e15, 0.0, 1.0e15], 1.0, "10¹⁵ from the origin"),
        ([0.0; 3], 1.0e20, "scaled by 10²⁰"),
    ] {
        let text = floor_and_sphere_text("0.1", "100.0", "45.0", offset, scale, false);
        let s = scene(&text);
        // A point light (whose distances are 10²⁰ when scaled): as at the origin.
        let lit = scene(&floor_and_sphere_text(
            "0.1", "100.0", "45.0", offset, scale, true,
        ));
        let lit_at_origin = scene(&floor_and_sphere_text(
            "0.1", "100.0", "45.0", [0.0; 3], 1.0, true,
        ));
        for backend in [Backend::Raster, Backend::Trace] {
            let film = render(&s, backend);
            let off = off_expected(&film, &expected_at_origin, 2);
            assert!(
                off <= EDGE,
                "{what}, {backend:?}: {off} pixels differ from the equations' image"
            );
            let reference = render(&lit_at_origin, backend);
            let expected: Vec<[u8; 3]> = reference
                .to_rgb8(illume::film::Encoding::Linear)
                .chunks(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            assert!(
                expected.iter().any(|p| p[0] > 100),
                "the point light lights the scene"
            );
            let off = off_expected(&render(&lit, backend), &expected, 2);
            assert!(
                off <= EDGE,
                "{what}, {backend:?}, point light: {off} pixels differ from the scene at the origin"
            );
        }
        // The pixel at the centre sees the sphere, at (0, 0.8 − 0.8·…, 0.8…) near its front.
        let e = illume::explain(&s, 80, 60).unwrap();
        let json = e.to_json(&s);
        let p = &json["samples"][0]["hit"]["position"];
        let world: Vec<f64> = (0..3).map(|i| p[i].as_f64().unwrap()).collect();
        let local: Vec<f64> = (0..3).map(|i| (world[i] - offset[i]) / scale).collect();
        assert!(
            local[0].abs() < 0.1
                && (0.3..1.6).contains(&local[1])
                && (0.5..0.85).contains(&local[2]),
            "{what}: explain's P = {world:?}, {local:?} at the origin's scale"
        );
    }
}

/// An OBJ file in UTM coordinates (its vertices 5·10⁶ from its origin, where
/// f32 steps by 0.5) renders as the same file at the origin: its positions
/// are read in f64 relative to its first vertex. Placed by a scene file (in
/// both backends) and rendered on its own; explain prints the file's
/// coordinates.
#[test]
fn a_mesh_file_far_from_the_origin_renders_as_at_the_origin() {
    let dir = temp_dir_in("agreement", "utm-mesh");
    let sphere = uv_sphere(Vec3::new(0.0, 0.8, 0.0), 0.8, 96);
    let offset = [5.0e6, 0.0, -4.2e6];
    let write = |name: &str, offset: [f64; 3]| {
        use std::fmt::Write as _;
        let mut text = String::new();
        let v = |t: &mut String, p: [f64; 3]| {
            let _ = writeln!(
                t,
                "v {:.6} {:.6} {:.6}",
                p[0] + offset[0],
                p[1] + offset[1],
                p[2] + offset[2]
            );
        };
        for p in &sphere.positions {
            v(&mut text, p.as_dvec3().to_array());
        }
        for t in &sphere.triangles {
            let _ = writeln!(text, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
        }
        std::fs::write(dir.join(name), &text).unwrap();
        let p = |q: [f64; 3]| {
            format!(
                "[{}, {}, {}]",
                q[0] + offset[0],
                q[1] + offset[1],
                q[2] + offset[2]
            )
        };
        let scene = format!(
            "[image]\nwidth = 160\nheight = 120\nbackground = [0.2, 0.3, 0.5]\n[camera]\neye = {}\ntarget = {}\n\
             [[lights]]\nkind = \"point\"\nposition = {}\n[[objects]]\nplane = {{ point = {}, normal = [0.0, 1.0, 0.0] }}\n\
             [[objects]]\nmesh = \"{name}\"\n",
            p([0.0, 1.0, 5.0]),
            p([0.0, 0.8, 0.0]),
            p([3.0, 5.0, 4.0]),
            p([0.0; 3]),
        );
        let toml = dir.join(format!("{name}.toml"));
        std::fs::write(&toml, scene).unwrap();
        (dir.join(name), toml)
    };
    let (near_obj, near_toml) = write("near.obj", [0.0; 3]);
    let (far_obj, far_toml) = write("utm.obj", offset);
    let (near, far) = (
        illume::io::load_scene(&near_toml).unwrap(),
        illume::io::load_scene(&far_toml).unwrap(),
    );
    assert_eq!(
        far.origin,
        glam::DVec3::from(offset) + glam::DVec3::new(0.0, 1.0, 5.0)
    );
    let codes = |f: &Film| -> Vec<[u8; 3]> {
        f.to_rgb8(illume::film::Encoding::Linear)
            .chunks(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    };
    for backend in [Backend::Raster, Backend::Trace] {
        let expected = codes(&render(&near, backend));
        assert!(expected.iter().any(|p| p[0] > 100), "the sphere is lit");
        let off = off_expected(&render(&far, backend), &expected, 2);
        assert!(
            off <= EDGE,
            "{backend:?}: {off} pixels differ from the mesh at the origin"
        );
    }
    // On its own, framed by its bounds (relative to its first vertex).
    let own = |path: &Path| {
        illume::io::load_mesh_scene(path, illume::scene::Turntable::STILL, &Default::default())
            .unwrap()
    };
    let (near_own, far_own) = (own(&near_obj), own(&far_obj));
    let expected = codes(&render(&near_own, Backend::Raster));
    let off = off_expected(&render(&far_own, Backend::Raster), &expected, 2);
    assert!(
        off <= EDGE,
        "on its own: {off} pixels differ from the mesh at the origin"
    );
    let (w, h) = (far_own.image.width, far_own.image.height);
    let json = illume::explain(&far_own, w / 2, h / 2)
        .unwrap()
        .to_json(&far_own);
    let p = &json["samples"][0]["hit"]["position"];
    let world: Vec<f64> = (0..3).map(|i| p[i].as_f64().unwrap()).collect();
    assert!(
        (world[0] - offset[0]).abs() < 1.0 && (world[2] - offset[2]).abs() < 1.0,
        "explain's P = {world:?} is in the file's coordinates"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Where even a scene stored relative to its eye cannot help, a warning says
/// so (never a silent wrong image): a planet-sized sphere seen from 2 units
/// above its ground, and a mesh whose triangles lie 10¹⁵ apart. The scenes
/// of scenes/ and the default scene get no such warning.
/// The scene's `far-precision` warnings.
fn far_precision(s: &Scene) -> Vec<&illume::io::Warning> {
    s.warnings
        .iter()
        .filter(|w| w.kind == "far-precision")
        .collect()
}

#[test]
fn what_f32_cannot_hold_is_warned_about() {
    let dir = temp_dir_in("agreement", "precision");
    let planet = "[camera]\neye = [0.0, 2.0, 10.0]\ntarget = [0.0, 0.0, 0.0]\n\
                  [[objects]]\nsphere = { center = [0.0, -1e20, 0.0], radius = 1e20 }\n";
    let s = illume::io::parse_scene(planet, Path::new("planet.toml"), None).unwrap();
    let w = far_precision(&s);
    assert_eq!(w.len(), 1, "{:?}", s.warnings);
    assert_eq!(w[0].line, Some(5));
    assert!(
        w[0].message.contains("32-bit floats step by"),
        "{}",
        w[0].message
    );
    std::fs::write(
        dir.join("apart.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1e15 0 0\nv 1.000000000000001e15 0 0\nv 1e15 1 0\nf 1 2 3\nf 4 5 6\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("apart.toml"),
        "[[objects]]\nmesh = \"apart.obj\"\n",
    )
    .unwrap();
    let s = illume::io::load_scene(&dir.join("apart.toml")).unwrap();
    let w = far_precision(&s);
    assert_eq!(w.len(), 1, "{:?}", s.warnings);
    assert_eq!(w[0].line, Some(2));
    assert!(
        w[0].message
            .starts_with("mesh 'apart.obj' reaches 1.000e15"),
        "{}",
        w[0].message
    );
    let own = illume::io::load_mesh_scene(
        &dir.join("apart.obj"),
        illume::scene::Turntable::STILL,
        &Default::default(),
    )
    .unwrap();
    assert!(
        own.warnings.iter().any(|w| w.kind == "far-precision"),
        "{:?}",
        own.warnings
    );
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = illume::io::load_scene(&path).unwrap();
            assert!(
                s.warnings.iter().all(|w| w.kind != "far-precision"),
                "{}: {:?}",
                path.display(),
                s.warnings
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
