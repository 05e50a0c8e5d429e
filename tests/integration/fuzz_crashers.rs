//! Inputs that broke, or could break, a parser, kept in
//! `tests/fuzz-crashers/<target>/`: those the fuzzers (fuzz/, see
//! fuzz/README.md) found to crash, hang or exhaust memory, and the hard cases
//! written by hand beside them (overflowing indices, names that are empty,
//! nesting that could overflow a stack). Each must now be read, accepted or
//! refused, quickly and without a panic. Every target has a folder with
//! inputs in it: a test that found none would pass by running nothing.

use super::*;
use illume::Warnings;
use std::time::{Duration, Instant};

/// Runs `run` on every input of the target's folder; returns how many.
fn each_crasher(target: &str, run: impl Fn(&Path, &[u8])) -> usize {
    let dir = repo().join("tests/fuzz-crashers").join(target);
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .flatten()
        .collect::<Vec<_>>();
    assert!(!entries.is_empty(), "{} holds no inputs", dir.display());
    for entry in &entries {
        let bytes = std::fs::read(entry.path()).unwrap();
        let start = Instant::now();
        run(&entry.path(), &bytes);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{}: took {:?}",
            entry.path().display(),
            start.elapsed()
        );
    }
    entries.len()
}

#[test]
fn ply_crashers_are_handled() {
    let n = each_crasher("ply", |_, b| {
        let _ = illume::io::load_ply(b, Path::new("crasher.ply"), 60.0, &Warnings::new());
    });
    assert!(n >= 2);
}

#[test]
fn scene_crashers_are_handled() {
    let n = each_crasher("scene", |path, b| {
        let t = std::str::from_utf8(b).unwrap();
        match illume::io::parse_scene(t, path, None) {
            Err(e) => assert!(e.line.is_some(), "{}: {e}", path.display()),
            // Accepted: it renders to finite, non-negative values in both backends.
            Ok(mut scene) => {
                scene.image.width = 16;
                scene.image.height = 12;
                for backend in [
                    illume::scene::Backend::Raster,
                    illume::scene::Backend::Trace,
                ] {
                    let film = render(&scene, backend);
                    assert!(
                        film.pixels
                            .iter()
                            .all(|p| p.is_finite() && p.min_element() >= 0.0),
                        "{}: {backend:?}",
                        path.display()
                    );
                }
            }
        }
    });
    assert!(n >= 3);
}

#[test]
fn obj_crashers_are_handled() {
    let n = each_crasher("obj", |path, b| {
        let text = String::from_utf8_lossy(b);
        let read = |_: &Path| Ok(String::new());
        let direct = illume::io::load_obj(&text, path, 60.0, Some(&read), &Warnings::new());
        // The file reader (blocks, MTL files beside it) says the same.
        let file = illume::io::load_mesh(path, 60.0, true, &Warnings::new());
        assert_eq!(
            direct.as_ref().map(|p| p.len()).map_err(|e| e.line),
            file.as_ref().map(|p| p.len()).map_err(|e| e.line),
            "{}",
            path.display()
        );
    });
    assert!(n >= 5);
}

#[test]
fn mtl_crashers_are_handled() {
    let n = each_crasher("mtl", |path, b| {
        let mtl = String::from_utf8_lossy(b).into_owned();
        let read = move |_: &Path| Ok(mtl.clone());
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
        let w = Warnings::new();
        // Nothing in an MTL file refuses the model (SPEC §6): repaired, with warnings.
        let parts = illume::io::load_obj(obj, Path::new("m.obj"), 60.0, Some(&read), &w)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(parts.len(), 1);
        let m = parts[0].material.clone().unwrap_or_default();
        for c in [m.ka, m.kd, m.ks, m.emission] {
            assert!(
                c.is_finite() && c.min_element() >= 0.0,
                "{}: {m:?}",
                path.display()
            );
        }
        assert!(
            m.ka.max_element() <= 1.0 && m.kd.max_element() <= 1.0 && m.ks.max_element() <= 1.0
        );
        assert!(
            m.shininess.is_finite() && m.shininess >= 0.0,
            "{}",
            path.display()
        );
        assert!(!w.is_empty(), "{}: the repairs are said", path.display());
    });
    assert!(n >= 2);
}

#[test]
fn gltf_crashers_are_handled() {
    let dir = temp_dir_in("fuzz", "gltf");
    let n = each_crasher("gltf", |_, b| {
        let name = if b.starts_with(b"glTF") {
            "c.glb"
        } else {
            "c.gltf"
        };
        std::fs::write(dir.join(name), b).unwrap();
        let r = illume::io::load_mesh(&dir.join(name), 60.0, true, &Warnings::new());
        assert!(r.is_err(), "a malformed glTF is refused");
    });
    assert!(n >= 1);
}
