//! Every example scene under `scenes/` loads and renders with both backends.

use super::*;

#[test]
fn every_example_scene_renders_with_both_backends() {
    let mut count = 0;
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let mut s = illume::io::load_scene(&path).unwrap_or_else(|e| panic!("{e}"));
        s.image.width = 96;
        s.image.height = 64;
        s.image.samples = 1;
        for backend in [Backend::Raster, Backend::Trace] {
            let film = render(&s, backend);
            let lit = film
                .pixels
                .iter()
                .filter(|p| **p != s.image.background)
                .count();
            assert!(
                lit > 96 * 64 / 20,
                "{}: only {lit} pixels differ from the background with {backend:?}",
                path.display()
            );
            assert!(
                film.pixels
                    .iter()
                    .all(|p| p.is_finite() && p.min_element() >= 0.0)
            );
        }
        count += 1;
    }
    assert!(count >= 6, "expected the example scenes, found {count}");
}

#[test]
fn embedded_default_matches_scenes_default_toml() {
    let embedded =
        illume::io::parse_scene(illume::io::DEFAULT_SCENE, Path::new("embedded"), None).unwrap();
    let file = illume::io::load_scene(&repo().join("scenes/default.toml")).unwrap();
    assert_eq!(embedded.triangle_count(), file.triangle_count());
    assert_eq!(embedded.lights, file.lights);
    assert_eq!(embedded.materials, file.materials);
}

/// What the loaders give passes `Scene::validate` (issue 19, item 2): every
/// scene of scenes/ and scenes/gallery/, and every corpus file of
/// tests/assets/wild/ that loads, shown on its own.
#[test]
fn loaded_scenes_pass_validation() {
    let mut checked = 0;
    for dir in ["scenes", "scenes/gallery"] {
        for entry in std::fs::read_dir(repo().join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "toml") {
                let s = illume::io::load_scene(&path).unwrap();
                assert_eq!(s.validate(), Ok(()), "{}", path.display());
                checked += 1;
            }
        }
    }
    for dir in ["obj", "ply", "gltf"] {
        for entry in std::fs::read_dir(repo().join("tests/assets/wild").join(dir)).unwrap() {
            let path = entry.unwrap().path();
            if !illume::io::is_mesh_path(&path) {
                continue;
            }
            let Ok(s) = illume::io::load_mesh_scene(
                &path,
                illume::scene::Turntable::STILL,
                &Default::default(),
            ) else {
                continue;
            };
            assert_eq!(s.validate(), Ok(()), "{}", path.display());
            checked += 1;
        }
    }
    assert!(checked > 40, "{checked} scenes");
}
