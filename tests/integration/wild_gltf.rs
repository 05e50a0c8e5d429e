//! glTF 2.0 files as people have them (issue 17): each file of
//! `tests/assets/wild/gltf/` (written by its `make.py`) is read with
//! [`illume::io::load_gltf`] and compared with values worked out by hand
//! from the glTF 2.0 specification's rules; then rendered by the binary,
//! and under `--strict` the files that warn are refused with the warning.

use super::*;
use glam::Vec2;
use illume::io::{GltfScene, Warning, Warnings, load_gltf};

fn asset(name: &str) -> PathBuf {
    repo().join("tests/assets/wild/gltf").join(name)
}

fn load(name: &str) -> (GltfScene, Vec<Warning>) {
    let w = Warnings::new();
    let g = load_gltf(&asset(name), 60.0, &w).unwrap_or_else(|e| panic!("{name}: {e}"));
    (g, w.take())
}

fn kinds(w: &[Warning]) -> Vec<(&'static str, usize)> {
    w.iter().map(|w| (w.kind, w.more)).collect()
}

/// The part's vertices are exactly the expected points (in any order, each
/// at least once), within 1e-6.
fn assert_positions(g: &GltfScene, part: usize, expected: &[[f32; 3]], what: &str) {
    let m = &g.parts[part].mesh;
    let near = |p: Vec3, e: Vec3| (p - e).abs().max_element() < 1e-6;
    for p in &m.positions {
        assert!(
            expected.iter().any(|&e| near(*p, Vec3::from(e))),
            "{what}: unexpected vertex {p} (expected {expected:?})"
        );
    }
    for &e in expected {
        assert!(
            m.positions.iter().any(|&p| near(p, Vec3::from(e))),
            "{what}: no vertex at {e:?} (has {:?})",
            m.positions
        );
    }
}

fn triangles(g: &GltfScene) -> Vec<usize> {
    g.parts.iter().map(|p| p.mesh.triangles.len()).collect()
}

const QUAD: [[f32; 3]; 4] = [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]];
const TRIANGLE: [[f32; 3]; 3] = [[0., 0., 0.], [1., 0., 0.], [0., 1., 0.]];

#[test]
fn wild_gltf_sparse_accessors_with_and_without_a_buffer_view() {
    let (g, w) = load("sparse.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [2, 2]);
    // Zeros, then elements 1, 2, 3 substituted: the unit quad.
    assert_positions(&g, 0, &QUAD, "no bufferView");
    // The quad from its view, element 2 replaced by (1, 1, 0.5), at x + 2;
    // its all-zero morph target (weight 1) moves nothing.
    assert_positions(
        &g,
        1,
        &[[2., 0., 0.], [3., 0., 0.], [3., 1., 0.5], [2., 1., 0.]],
        "with bufferView",
    );
}

#[test]
fn wild_gltf_integers_written_as_floats() {
    let (g, w) = load("float-integers.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [1]);
    assert_positions(&g, 0, &TRIANGLE, "float integers");
    // baseColorFactor (1, 0, 0), metallic 0: k_d = base.
    let m = g.parts[0].material.as_ref().unwrap();
    assert_eq!(m.kd, Vec3::new(1.0, 0.0, 0.0));
    assert_eq!(m.ks, Vec3::splat(0.04));
}

#[test]
fn wild_gltf_extras_and_custom_properties_anywhere() {
    let (g, w) = load("extras.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [1]);
    assert_positions(&g, 0, &TRIANGLE, "extras");
}

#[test]
fn wild_gltf_animation_channel_without_a_node() {
    let (g, w) = load("animation-pointer.gltf");
    assert!(w.is_empty(), "animations are not drawn, silently: {w:?}");
    // The still pose: the node's own (absent) translation.
    assert_positions(&g, 0, &TRIANGLE, "animation pointer");
}

#[test]
fn wild_gltf_texture_from_an_undecodable_extension_is_left_out() {
    let (g, w) = load("texture-webp.gltf");
    assert_eq!(kinds(&w), [("gltf-texture-format-unsupported", 0)]);
    assert!(
        w[0].message.contains("EXT_texture_webp"),
        "{}",
        w[0].message
    );
    let m = g.parts[0].material.as_ref().unwrap();
    assert!(m.maps.diffuse.is_none());
    assert_eq!(m.kd, Vec3::new(0.0, 1.0, 0.0));
}

#[test]
fn wild_gltf_unknown_used_extension_warns_once() {
    let (g, w) = load("unknown-used.gltf");
    assert_eq!(kinds(&w), [("gltf-extension-ignored", 0)]);
    assert!(w[0].message.contains("EXT_made_up_extension"));
    assert_positions(&g, 0, &TRIANGLE, "unknown used");
}

#[test]
fn wild_gltf_mesh_quantization() {
    let (g, w) = load("quantized.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [2, 1]);
    // Normalized SHORT: max(c / 32767, −1), then the node's scale 2 and z − 1.
    let q = 16384.0 / 32767.0;
    assert_positions(
        &g,
        0,
        &[
            [0., 0., -1.],
            [2., 0., -1.],
            [0., 2., -1.],
            [2. * q, -2., -1.],
        ],
        "normalized shorts",
    );
    // UNSIGNED_BYTE, not normalized: the integers themselves, at x + 5.
    assert_positions(&g, 1, &[[5., 0., 0.], [8., 0., 0.], [5., 3., 0.]], "bytes");
    // BYTE 127 and SHORT 32767 normalized: the unit +z normal.
    for part in &g.parts {
        for n in &part.mesh.normals {
            assert!((*n - Vec3::Z).length() < 1e-6, "{n}");
        }
    }
}

#[test]
fn wild_gltf_texture_transform_on_the_texture_coordinates() {
    let (g, w) = load("texture-transform.gltf");
    assert!(w.is_empty(), "{w:?}");
    let part = &g.parts[0];
    let map = part
        .material
        .as_ref()
        .unwrap()
        .maps
        .diffuse
        .as_ref()
        .unwrap();
    assert_eq!(
        map.wrap,
        [illume::scene::Wrap::Clamp, illume::scene::Wrap::Mirror]
    );
    assert_eq!(map.texture.size(), (2, 2));
    // texCoord 1 (UNSIGNED_SHORT (0,0) (4,0) (4,4) (0,4), not TEXCOORD_0's
    // (0.5, 0.5)); at rotation π/2, scale 0.25, offset (0, 1):
    // u′ = cos·sx·u + sin·sy·v + ox = v/4,  v′ = −sin·sx·u + cos·sy·v + oy = 1 − u/4.
    let expected = [
        (Vec3::new(0., 0., 0.), Vec2::new(0., 1.)),
        (Vec3::new(1., 0., 0.), Vec2::new(0., 0.)),
        (Vec3::new(1., 1., 0.), Vec2::new(1., 0.)),
        (Vec3::new(0., 1., 0.), Vec2::new(1., 1.)),
    ];
    let m = &part.mesh;
    assert_eq!(m.uvs.len(), m.positions.len());
    for (p, uv) in m.positions.iter().zip(&m.uvs) {
        let (_, want) = expected
            .iter()
            .find(|(e, _)| (*e - *p).length() < 1e-6)
            .unwrap_or_else(|| panic!("unexpected vertex {p}"));
        assert!(
            (*uv - *want).length() < 1e-5,
            "at {p}: uv {uv}, expected {want}"
        );
    }
}

#[test]
fn wild_gltf_meshopt_compression_is_decoded() {
    let (g, w) = load("meshopt.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [2]);
    assert_positions(&g, 0, &QUAD, "meshopt");
}

#[test]
fn wild_gltf_draco_fallback_is_read_and_required_draco_refused() {
    let (g, w) = load("draco-fallback.gltf");
    assert_eq!(kinds(&w), [("gltf-extension-ignored", 0)]);
    assert!(w[0].message.contains("KHR_draco_mesh_compression"));
    assert_positions(&g, 0, &TRIANGLE, "draco fallback");
    let e = load_gltf(&asset("draco.gltf"), 60.0, &Warnings::new()).unwrap_err();
    assert_eq!(e.kind, illume::io::ErrorKind::Unsupported, "{e}");
    assert!(e.message.contains("KHR_draco_mesh_compression"), "{e}");
    assert!(
        !e.message.contains("invalid") && !e.message.contains("malformed"),
        "{e}"
    );
    let e = load_gltf(&asset("unknown-required.gltf"), 60.0, &Warnings::new()).unwrap_err();
    assert!(e.message.contains("EXT_imaginary_geometry"), "{e}");
}

#[test]
fn wild_gltf_skin_in_the_pose_of_its_joints() {
    let (g, w) = load("skin.gltf");
    assert!(w.is_empty(), "{w:?}");
    // Joint B = T(0,1,0)·Rz(90°) with IBM T(0,−1,0): (x, y) ↦ (−(y − 1), x + 1).
    // (0,2) ↦ (−1, 1); (1,2) half on A (itself) and half on B (−1, 2): (0, 2).
    // The mesh node's translation (100, 0, 0) is ignored.
    assert_positions(
        &g,
        0,
        &[[0., 0., 0.], [1., 0., 0.], [-1., 1., 0.], [0., 2., 0.]],
        "skin",
    );
    assert_eq!(triangles(&g), [2]);
}

#[test]
fn wild_gltf_morph_targets_at_default_weights() {
    let (g, w) = load("morph.gltf");
    assert!(w.is_empty(), "{w:?}");
    // Mesh weights (0.5, 1): + 0.5·(0,0,1), vertex 1 + (1,0,0).
    assert_positions(
        &g,
        0,
        &[[0., 0., 0.5], [2., 0., 0.5], [0., 1., 0.5]],
        "mesh weights",
    );
    // Node weights (0, 0.5) override them: vertex 1 + (0.5,0,0), at z − 3.
    assert_positions(
        &g,
        1,
        &[[0., 0., -3.], [1.5, 0., -3.], [0., 1., -3.]],
        "node weights",
    );
}

#[test]
fn wild_gltf_gpu_instancing() {
    let (g, w) = load("instancing.gltf");
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(triangles(&g), [1, 1]);
    // World = node · T·R·S: the first instance is the triangle at z = −1;
    // the second, scaled 2, turned 90° ((x, y) ↦ (−y, x)), moved 2 along x.
    assert_positions(
        &g,
        0,
        &[[0., 0., -1.], [1., 0., -1.], [0., 1., -1.]],
        "instance 0",
    );
    assert_positions(
        &g,
        1,
        &[[2., 0., -1.], [2., 2., -1.], [0., 0., -1.]],
        "instance 1",
    );
}

#[test]
fn wild_gltf_points_and_lines_are_left_out() {
    let (g, w) = load("points-lines.gltf");
    assert_eq!(triangles(&g), [1]);
    assert_positions(&g, 0, &TRIANGLE, "points and lines");
    let mut k = kinds(&w);
    k.sort();
    assert_eq!(
        k,
        [
            ("gltf-primitive-not-triangles", 1),
            ("gltf-primitive-without-positions", 0)
        ]
    );
    let e = load_gltf(&asset("lines-only.gltf"), 60.0, &Warnings::new()).unwrap_err();
    assert!(e.message.contains("no triangles"), "{e}");
}

/// Every file of the corpus, with what the binary must do: `Ok(warns)` for
/// a file that renders (and whether it warns), `Err(word)` for one refused
/// with `word` in its message.
const CORPUS: [(&str, Result<bool, &str>); 17] = [
    ("sparse.gltf", Ok(false)),
    ("float-integers.gltf", Ok(false)),
    ("extras.gltf", Ok(false)),
    ("animation-pointer.gltf", Ok(false)),
    ("texture-webp.gltf", Ok(true)),
    ("unknown-used.gltf", Ok(true)),
    ("quantized.gltf", Ok(false)),
    ("texture-transform.gltf", Ok(false)),
    ("meshopt.gltf", Ok(false)),
    ("draco-fallback.gltf", Ok(true)),
    ("skin.gltf", Ok(false)),
    ("morph.gltf", Ok(false)),
    ("instancing.gltf", Ok(false)),
    ("points-lines.gltf", Ok(true)),
    ("draco.gltf", Err("KHR_draco_mesh_compression")),
    ("unknown-required.gltf", Err("EXT_imaginary_geometry")),
    ("lines-only.gltf", Err("no triangles")),
];

#[test]
fn wild_gltf_corpus_is_complete() {
    let mut on_disk: Vec<String> = std::fs::read_dir(asset(""))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".gltf"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = CORPUS.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed, "run tests/assets/wild/gltf/make.py");
}

#[test]
fn wild_gltf_files_render_through_the_binary() {
    let dir = temp_dir_in("wild-gltf", "render");
    for (name, expect) in CORPUS {
        let out = dir.join(format!("{name}.png"));
        let run = |strict: bool| {
            let mut c = illume_command();
            if strict {
                c.arg("--strict");
            }
            c.arg("render")
                .arg(asset(name))
                .args(["--width", "40", "--height", "30", "-o"])
                .arg(&out)
                .output()
                .unwrap()
        };
        let r = run(false);
        let stderr = String::from_utf8_lossy(&r.stderr).to_string();
        match expect {
            Ok(warns) => {
                assert!(r.status.success(), "{name}: {stderr}");
                let (_, _, rgb) = illume::io::read_png(&out).unwrap();
                let first = &rgb[..3];
                assert!(
                    rgb.chunks(3).any(|p| p != first),
                    "{name}: nothing is drawn"
                );
                assert_eq!(stderr.contains("warning:"), warns, "{name}: {stderr}");
                let (_, w) = load(name);
                let s = run(true);
                if warns {
                    assert_eq!(s.status.code(), Some(2), "{name} under --strict");
                    let text = String::from_utf8_lossy(&s.stderr);
                    assert!(text.contains(&w[0].message), "{name}: {text}");
                } else {
                    assert!(s.status.success(), "{name} under --strict");
                }
            }
            Err(word) => {
                assert_eq!(r.status.code(), Some(2), "{name}: {stderr}");
                assert!(stderr.contains(word), "{name}: {stderr}");
                assert!(!out.exists(), "{name}: no output on refusal");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Prints the meshopt payload that `make.py` embeds (run with `--ignored
/// --nocapture` and paste, if the file is ever to change).
#[test]
#[ignore]
fn print_meshopt_payload() {
    let quad: Vec<[f32; 3]> = QUAD.to_vec();
    let v = meshopt::encode_vertex_buffer_level(&quad, 2, Some(0)).unwrap();
    let i = meshopt::encode_index_buffer(&[0, 1, 2, 0, 2, 3], 4).unwrap();
    let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    println!("MESHOPT_VERTICES = \"{}\"", hex(&v));
    println!("MESHOPT_INDICES = \"{}\"", hex(&i));
}
