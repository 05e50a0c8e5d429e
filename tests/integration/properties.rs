//! Properties that hold for every scene: intensities are finite and never
//! negative, whatever the lights, materials and geometry.

use super::*;
use illume::scene::Shape;
use proptest::prelude::*;

fn random_scene(seed: &[f32]) -> String {
    let v = |i: usize| seed[i % seed.len()];
    let att = [
        "\"none\"",
        "\"inverse\"",
        "\"inverse-square\"",
        "{ c1 = 0.5, c2 = 0.3, c3 = 0.2 }",
    ][(v(0) * 3.99) as usize];
    let curve = if v(1) > 0.5 { "sigmoid" } else { "linear" };
    format!(
        r#"
[image]
width = 24
height = 18
samples = {samples}
[camera]
eye = [{ex}, {ey}, 4.0]
target = [0.0, 0.0, 0.0]
[render]
cull_backfaces = {cull}
specular = "{spec}"
[ambient]
intensity = [{a}, {a}, {a}]
[depth_cue]
color = [0.3, 0.3, 0.3]
front = 2.0
back = 9.0
front_scale = {sf}
back_scale = {sb}
curve = "{curve}"
[[lights]]
position = [{lx}, {ly}, {lz}]
intensity = [{i}, 1.0, 0.5]
attenuation = {att}
[[lights]]
kind = "directional"
direction = [{lx}, -1.0, 0.2]
intensity = 0.7
[materials.m]
color = [{c}, 0.5, 1.0]
ka = {ka}
kd = {kd}
ks = {ks}
shininess = {n}
[[objects]]
sphere = {{ center = [0.0, 0.0, 0.0], radius = {r} }}
material = "m"
[[objects]]
plane = {{ point = [0.0, -1.0, 0.0], normal = [{lx}, 1.0, 0.1] }}
material = "m"
[[objects]]
mesh = "models/coarse_sphere.obj"
material = "m"
transform = {{ translate = [1.0, 0.5, 0.5], scale = 0.5 }}
"#,
        samples = 1 + (v(2) * 3.0) as u32,
        ex = v(3) * 4.0 - 2.0,
        ey = v(4) * 4.0 - 2.0,
        cull = v(5) > 0.5,
        spec = if v(6) > 0.5 { "blinn" } else { "phong" },
        a = v(7),
        sf = v(8),
        sb = v(9),
        lx = v(10) * 6.0 - 3.0,
        ly = v(11) * 6.0 - 3.0,
        lz = v(12) * 6.0 - 3.0,
        i = v(13) * 3.0,
        c = v(14),
        ka = v(15),
        kd = v(16),
        ks = v(17),
        n = v(18) * 200.0,
        r = 0.2 + v(19),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn intensities_are_finite_and_never_negative(seed in proptest::collection::vec(0.0f32..1.0, 20)) {
        let s = scene(&random_scene(&seed));
        for shading in [illume::scene::Shading::Flat, illume::scene::Shading::Gouraud, illume::scene::Shading::Phong] {
            let mut t = s.clone();
            t.render.shading = shading;
            for backend in [Backend::Raster, Backend::Trace] {
                let film = render(&t, backend);
                for p in &film.pixels {
                    prop_assert!(p.is_finite() && p.min_element() >= 0.0, "{:?} {:?}: {}", shading, backend, p);
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]
    /// Raster (Phong) and trace agree on random scenes of spheres and a mesh
    /// under random lights, and neither depends on the thread count.
    #[test]
    fn backends_agree_on_random_scenes_for_any_thread_count(seed in proptest::collection::vec(0.0f32..1.0, 20)) {
        let mut s = scene(&random_scene(&seed));
        s.depth_cue = None;
        s.objects.retain(|o| !matches!(o.shape, Shape::Plane { .. }));
        s.image.width = 64;
        s.image.height = 48;
        s.image.samples = 4;
        s.render.shading = illume::scene::Shading::Phong;
        let mut films = Vec::new();
        for backend in [Backend::Raster, Backend::Trace] {
            let mut per_threads = Vec::new();
            for threads in [1, 2, 8] {
                let film = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| render(&s, backend));
                per_threads.push(film);
            }
            prop_assert!(per_threads[0] == per_threads[1] && per_threads[1] == per_threads[2], "{:?} depends on the thread count", backend);
            films.push(per_threads.swap_remove(0));
        }
        let db = psnr(&films[0], &films[1]);
        // Random cases measured from 38.5 dB (thin silhouettes at 64 × 48) to 60 dB;
        // 30 dB still fails for a wrong term or a missing object.
        prop_assert!(db > 30.0, "raster vs trace {:.1} dB", db);
    }
}

/// Applies byte edits (position, replacement) to a valid text, keeping it UTF-8.
fn mutate(valid: &str, edits: &[(usize, u8)]) -> Vec<u8> {
    let mut bytes = valid.as_bytes().to_vec();
    for &(at, b) in edits {
        if bytes.is_empty() {
            break;
        }
        let i = at % bytes.len();
        match b % 4 {
            0 => {
                bytes.remove(i);
            }
            1 => bytes.insert(i, b" -.0123456789e/\n[]{}=\"#nanif"[b as usize % 28]),
            _ => bytes[i] = b" -.0123456789e/\n[]{}=\"#nanif"[b as usize % 28],
        }
    }
    bytes
}

const OBJ: &str = "mtllib x.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\nvt 0 0\ns 1\nusemtl a\nf 1/1/1 2/1/1 3/1/1 4/1/1\nf -1 -2 -3\n";
const PLY: &str = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n4 0 1 2 3\n";

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    /// Damaged scene files, OBJ and PLY files give errors, never panics.
    #[test]
    fn damaged_inputs_never_panic(edits in proptest::collection::vec((0usize..10_000, 0u8..=255), 1..12)) {
        let scene_text = String::from_utf8_lossy(&mutate(illume::io::DEFAULT_SCENE, &edits)).into_owned();
        let _ = illume::io::parse_scene(&scene_text, Path::new("fuzz.toml"), None);
        let obj = String::from_utf8_lossy(&mutate(OBJ, &edits)).into_owned();
        let mtl = |_: &Path| Ok("newmtl a\nKd 0.5 0.5 0.5\nNs 10\nillum 3\n".to_string());
        let _ = illume::io::load_obj(&obj, Path::new("fuzz.obj"), 60.0, Some(&mtl), &illume::Warnings::new());
        let _ = illume::io::load_ply(&mutate(PLY, &edits), Path::new("fuzz.ply"), 60.0, &illume::Warnings::new());
    }

    /// Binary PLY bodies of any bytes give errors, never panics.
    #[test]
    fn random_binary_ply_bodies_never_panic(body in proptest::collection::vec(0u8..=255, 0..200)) {
        let mut bytes = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
        bytes.extend(body);
        let _ = illume::io::load_ply(&bytes, Path::new("fuzz.ply"), 60.0, &illume::Warnings::new());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// A random triangle around the eye, often straddling the near plane or
    /// behind the eye: every sample the rasterizer covers lies in front of the
    /// near plane on the triangle itself, and the tracer sees the triangle there.
    #[test]
    fn triangles_straddling_the_near_plane_draw_only_what_is_in_front(
        coords in proptest::collection::vec(-3.0f32..3.0, 9),
    ) {
        let mut s = scene("[image]\nwidth = 40\nheight = 30\n[camera]\neye = [0.0, 0.0, 0.0]\ntarget = [0.0, 0.0, -1.0]\nnear = 0.5\nfar = 50.0\n[render]\ncull_backfaces = false\n");
        let p: Vec<Vec3> = coords.chunks(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect();
        prop_assume!((p[1] - p[0]).cross(p[2] - p[0]).length() > 1e-3);
        let mesh = Mesh {
            positions: p.clone(),
            normals: vec![Vec3::Z; 3],
            triangles: vec![[0, 1, 2]],
            polygons: Vec::new(),
            ..Default::default()
        };
        s.materials.push(illume::scene::Material { name: "m".into(), ..Default::default() });
        add_mesh(&mut s, mesh, "m");
        s.render.aovs = vec![illume::scene::Aov::ObjectId, illume::scene::Aov::Depth];
        let raster = illume::render(&s, &NoProgress);
        s.render.backend = Backend::Trace;
        let trace = illume::render(&s, &NoProgress);
        let (ids, depth) = (&raster.aovs[0].1, &raster.aovs[1].1);
        let traced = &trace.aovs[0].1;
        let mut covered = 0;
        let mut disagree = 0;
        for i in 0..ids.pixels.len() {
            if ids.pixels[i].x > 0.0 {
                covered += 1;
                prop_assert!(depth.pixels[i].x >= 0.5 * (1.0 - 1e-3), "a fragment at depth {} before the near plane", depth.pixels[i].x);
            }
            disagree += ((ids.pixels[i].x > 0.0) != (traced.pixels[i].x > 0.0)) as usize;
        }
        // Coverage may differ only along edges (where a centre falls on either side).
        prop_assert!(disagree <= 2 + covered / 10 + 40, "{} of {} covered pixels disagree", disagree, covered);
    }
}
