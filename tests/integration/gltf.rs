//! glTF 2.0 files of `../shared/data/models` load and render on their own;
//! these tests skip, with a message, when `../shared` is absent.

use super::*;
use illume::io::{MESH_SCENE_BACKGROUND, load_mesh_scene};
use illume::scene::{Attenuation, Light, Overrides, SpotCone, Turntable, Wrap};

const SAMPLES: [&str; 7] = [
    "gltf-box/glTF-Embedded/Box.gltf",
    "gltf-box-textured/glTF/BoxTextured.gltf",
    "gltf-box-textured/glTF-Binary/BoxTextured.glb",
    "gltf-box-textured/glTF-Embedded/BoxTextured.gltf",
    "gltf-lights/Directional/LightsDirectional.gltf",
    "gltf-lights/Point/LightsPoint.gltf",
    "gltf-lights/Spot/LightsSpot.gltf",
];

fn small() -> Overrides {
    Overrides {
        width: Some(96),
        height: Some(72),
        ..Overrides::default()
    }
}

fn load(dir: &Path, relative: &str) -> Scene {
    load_mesh_scene(&dir.join(relative), Turntable::STILL, &small())
        .unwrap_or_else(|e| panic!("{relative}: {e}"))
}

/// The share of pixels that are not the background.
fn covered(film: &Film) -> f64 {
    film.pixels
        .iter()
        .filter(|p| **p != MESH_SCENE_BACKGROUND)
        .count() as f64
        / film.pixels.len() as f64
}

#[test]
fn gltf_samples_render_with_both_backends() {
    let Some(dir) = shared_models() else { return };
    for relative in SAMPLES {
        let s = load(&dir, relative);
        assert!(s.triangle_count() >= 2, "{relative}");
        let raster = render(&s, Backend::Raster);
        let trace = render(&s, Backend::Trace);
        for (film, backend) in [(&raster, "raster"), (&trace, "trace")] {
            assert!(
                film.pixels.iter().all(|p| p.is_finite()),
                "{relative} {backend}: NaN or inf"
            );
            let c = covered(film);
            assert!(c > 0.05, "{relative} {backend}: the model covers {c}");
        }
        let db = psnr(&raster, &trace);
        assert!(db > 30.0, "{relative}: raster and trace differ: {db} dB");
    }
}

/// The three containers of BoxTextured hold the same mesh, material and
/// PNG; the published samples differ only in the sampler: the separate-files
/// form wraps MIRRORED_REPEAT × CLAMP_TO_EDGE, the other two REPEAT. So the
/// .glb and embedded forms give one image bit for bit, and the .gltf form the
/// same image with its texture taken off (and its own wrap modes on).
#[test]
fn gltf_box_textured_in_three_containers_gives_one_image() {
    let Some(dir) = shared_models() else { return };
    let scenes: Vec<Scene> = SAMPLES[1..4].iter().map(|r| load(&dir, r)).collect();
    let wraps: Vec<[Wrap; 2]> = scenes
        .iter()
        .map(|s| {
            let m = s.materials.iter().find(|m| m.maps.diffuse.is_some());
            m.expect("BoxTextured has its base-colour texture")
                .maps
                .diffuse
                .as_ref()
                .unwrap()
                .wrap
        })
        .collect();
    assert_eq!(wraps[0], [Wrap::Mirror, Wrap::Clamp]);
    assert_eq!(wraps[1], [Wrap::Repeat, Wrap::Repeat]);
    assert_eq!(wraps[2], [Wrap::Repeat, Wrap::Repeat]);
    let films: Vec<Film> = scenes.iter().map(|s| render(s, Backend::Raster)).collect();
    assert!(covered(&films[0]) > 0.05);
    assert!(
        films[1].pixels == films[2].pixels,
        ".glb and embedded BoxTextured differ"
    );
    let untextured: Vec<Film> = scenes
        .into_iter()
        .map(|mut s| {
            s.materials
                .iter_mut()
                .for_each(|m| m.maps = Default::default());
            render(&s, Backend::Raster)
        })
        .collect();
    assert!(
        untextured[0].pixels == untextured[1].pixels,
        ".gltf and .glb BoxTextured differ beyond their samplers"
    );
    // The texture shows: the textured image is not the untextured one.
    assert!(films[1].pixels != untextured[1].pixels);
}

#[test]
fn gltf_box_has_its_hierarchy_and_material() {
    let Some(dir) = shared_models() else { return };
    let parts =
        illume::io::load_mesh(&dir.join(SAMPLES[0]), 60.0, true, &illume::Warnings::new()).unwrap();
    assert_eq!(parts.len(), 1);
    let mesh = &parts[0].mesh;
    assert_eq!(mesh.triangles.len(), 12);
    // The root's Z-up → Y-up matrix keeps the unit cube a unit cube about the origin.
    let b = mesh.bounds();
    assert!(
        (b.min - Vec3::splat(-0.5)).abs().max_element() < 1e-6,
        "{b:?}"
    );
    assert!(
        (b.max - Vec3::splat(0.5)).abs().max_element() < 1e-6,
        "{b:?}"
    );
    // baseColorFactor (0.8, 0, 0) with glTF's default metallic = roughness = 1:
    // a red metal, k_d = 0, k_s = base, n at its floor.
    let m = parts[0].material.as_ref().unwrap();
    assert_eq!(m.kd, Vec3::ZERO);
    assert!((m.ks - Vec3::new(0.8, 0.0, 0.0)).abs().max_element() < 1e-6);
    assert_eq!(m.shininess, illume::io::GLTF_SHININESS_RANGE.0);
    // Without materials the parts have none (a scene's material applies).
    let bare = illume::io::load_mesh(&dir.join(SAMPLES[0]), 60.0, false, &illume::Warnings::new())
        .unwrap();
    assert!(bare[0].material.is_none());
}

#[test]
fn gltf_lights_are_read_and_light_their_scenes() {
    let Some(dir) = shared_models() else { return };
    for (relative, count) in [(SAMPLES[4], 1), (SAMPLES[5], 3), (SAMPLES[6], 3)] {
        let s = load(&dir, relative);
        assert_eq!(s.lights.len(), count, "{relative}: {:?}", s.lights);
        let lit = render(&s, Backend::Raster);
        let mut dark = s.clone();
        dark.lights.clear();
        let unlit = render(&dark, Backend::Raster);
        let differ = lit
            .pixels
            .iter()
            .zip(&unlit.pixels)
            .filter(|(a, b)| (**a - **b).max_element() > 0.02)
            .count();
        assert!(
            differ > lit.pixels.len() / 50,
            "{relative}: only {differ} pixels are lit"
        );
    }
    // The sun: colour × intensity, shining along its node's −z (down and away).
    let s = load(&dir, SAMPLES[4]);
    let Light::Directional {
        direction,
        intensity,
    } = s.lights[0]
    else {
        panic!("{:?}", s.lights[0])
    };
    assert!(
        (intensity - Vec3::new(0.8, 0.2, 0.2) * 20000.0)
            .abs()
            .max_element()
            < 0.1
    );
    assert!(direction.y < -0.5, "{direction}");
    // Point lights at their nodes, with range 10: the windowed fall-off.
    let s = load(&dir, SAMPLES[5]);
    let Light::Point {
        position,
        attenuation,
        ..
    } = s.lights[0]
    else {
        panic!()
    };
    assert!((position - Vec3::new(2.0, 1.0, 0.0)).length() < 1e-5);
    assert_eq!(attenuation, Attenuation::Windowed { range: 10.0 });
    // Spot lights point down (their node is turned −90° about x), with
    // glTF's cone in degrees; only the blue one has a range.
    let s = load(&dir, SAMPLES[6]);
    for (i, light) in s.lights.iter().enumerate() {
        let Light::Spot {
            direction,
            cone,
            attenuation,
            ..
        } = light
        else {
            panic!("{light:?}")
        };
        assert!(direction.y < -0.99, "{direction}");
        let SpotCone::Smooth {
            inner_degrees,
            outer_degrees,
        } = *cone
        else {
            panic!("{cone:?}")
        };
        assert!((inner_degrees - 18.0).abs() < 1e-3 && (outer_degrees - 30.0).abs() < 1e-3);
        let expected = if i == 2 {
            Attenuation::Windowed { range: 40.0 }
        } else {
            Attenuation::InverseSquare
        };
        assert_eq!(*attenuation, expected);
    }
}

#[test]
fn gltf_mesh_in_a_scene_file() {
    let Some(dir) = shared_models() else { return };
    let path = dir.join(SAMPLES[2]);
    let text = format!(
        "[image]\nwidth = 64\nheight = 64\n[camera]\neye = [1.5, 1.2, 2.0]\ntarget = [0.0, 0.0, 0.0]\n\
         [[lights]]\nposition = [2.0, 3.0, 4.0]\n[[objects]]\nmesh = {:?}\n",
        path.display().to_string()
    );
    let s = scene(&text);
    assert_eq!(s.triangle_count(), 12);
    // The scene's own light only: the file's lights and cameras stay out.
    assert_eq!(s.lights.len(), 1);
    let film = render(&s, Backend::Trace);
    assert!(film.pixels.iter().filter(|p| **p != Vec3::ZERO).count() > 300);
}

/// A glTF file with one triangle and two cameras, written to `dir`.
fn two_camera_gltf(dir: &Path) {
    use base64::Engine;
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    let data = base64::engine::general_purpose::STANDARD.encode(&bin);
    let text = format!(
        r#"{{
  "asset": {{ "version": "2.0" }},
  "scene": 0,
  "scenes": [{{ "nodes": [0, 1, 2] }}],
  "nodes": [
    {{ "mesh": 0 }},
    {{ "name": "FrontNode", "camera": 0, "translation": [0.3, 0.3, 4.0] }},
    {{ "camera": 1, "translation": [4.0, 0.3, 0.0], "rotation": [0.0, 0.7071068, 0.0, 0.7071068] }}
  ],
  "cameras": [
    {{ "type": "perspective", "perspective": {{ "yfov": 0.6, "znear": 0.1 }} }},
    {{ "name": "Side", "type": "perspective", "perspective": {{ "yfov": 0.8, "znear": 0.1 }} }}
  ],
  "meshes": [{{ "primitives": [{{ "attributes": {{ "POSITION": 0 }} }}] }}],
  "accessors": [{{ "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                   "min": [0, 0, 0], "max": [1, 1, 0] }}],
  "bufferViews": [{{ "buffer": 0, "byteLength": 36 }}],
  "buffers": [{{ "byteLength": 36, "uri": "data:application/octet-stream;base64,{data}" }}]
}}"#
    );
    std::fs::write(dir.join("two.gltf"), text).unwrap();
}

#[test]
fn a_scene_file_picks_a_gltf_camera_by_name_or_index() {
    let dir = temp_dir_in("gltf", "cameras");
    two_camera_gltf(&dir);
    let load = |camera: &str| {
        let path = dir.join("scene.toml");
        std::fs::write(
            &path,
            format!("[camera]\ngltf = \"two.gltf\"\n{camera}\n[[objects]]\nmesh = \"two.gltf\"\n"),
        )
        .unwrap();
        illume::io::load_scene(&path)
    };
    // The first camera by default: its node's name stands for the unnamed camera.
    let first = load("").unwrap().camera;
    assert!(first.eye.distance(Vec3::new(0.3, 0.3, 4.0)) < 1e-5);
    assert!((first.fov_y_degrees - 0.6f32.to_degrees()).abs() < 1e-3);
    assert_eq!(
        load("gltf_camera = \"FrontNode\"").unwrap().camera.eye,
        first.eye
    );
    // By name and by index: the side camera, looking along its node's −z (turned to −x).
    for pick in ["gltf_camera = \"Side\"", "gltf_camera = 1"] {
        let side = load(pick).unwrap().camera;
        assert!(side.eye.distance(Vec3::new(4.0, 0.3, 0.0)) < 1e-5, "{pick}");
        let forward = (side.target - side.eye).normalize();
        assert!(
            forward.distance(-Vec3::X) < 1e-4,
            "{pick}: looks along {forward}"
        );
        assert!((side.fov_y_degrees - 0.8f32.to_degrees()).abs() < 1e-3);
    }
    // Unknown cameras are named, contradictions refused, with the line.
    let e = load("gltf_camera = \"Top\"").unwrap_err();
    assert!(
        e.message.contains("Side (1)") && e.message.contains("FrontNode (0)"),
        "{e}"
    );
    assert_eq!(e.line, Some(3));
    let e = load("eye = [0.0, 0.0, 5.0]").unwrap_err();
    assert_eq!(
        (e.kind, e.line),
        (illume::io::ErrorKind::Conflict, Some(3)),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
