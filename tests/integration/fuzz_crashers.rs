//! Inputs the fuzzers (fuzz/, see fuzz/README.md) found to crash, hang or
//! exhaust memory, kept in `tests/fuzz-crashers/<target>/`: each must now be
//! read, accepted or refused, quickly and without a panic.

use super::*;
use std::time::{Duration, Instant};

fn each_crasher(target: &str, run: impl Fn(&[u8])) {
    let dir = repo().join("tests/fuzz-crashers").join(target);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for entry in entries.flatten() {
        let bytes = std::fs::read(entry.path()).unwrap();
        let start = Instant::now();
        run(&bytes);
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "{}: took {:?}",
            entry.path().display(),
            start.elapsed()
        );
    }
}

#[test]
fn ply_crashers_are_handled() {
    each_crasher("ply", |b| {
        let _ = illume::io::load_ply(b, Path::new("crasher.ply"), 60.0, &illume::Warnings::new());
    });
}

#[test]
fn scene_crashers_are_handled() {
    each_crasher("scene", |b| {
        if let Ok(t) = std::str::from_utf8(b) {
            let _ = illume::io::parse_scene(t, Path::new("crasher.toml"), None);
        }
    });
}

#[test]
fn obj_crashers_are_handled() {
    each_crasher("obj", |b| {
        let text = String::from_utf8_lossy(b);
        let _ = illume::io::load_obj(
            &text,
            Path::new("crasher.obj"),
            60.0,
            None,
            &illume::Warnings::new(),
        );
    });
}

#[test]
fn gltf_crashers_are_handled() {
    let dir = temp_dir_in("fuzz", "gltf");
    each_crasher("gltf", |b| {
        let name = if b.starts_with(b"glTF") {
            "c.glb"
        } else {
            "c.gltf"
        };
        std::fs::write(dir.join(name), b).unwrap();
        let r = illume::io::load_mesh(&dir.join(name), 60.0, true, &illume::Warnings::new());
        assert!(r.is_err(), "a malformed glTF is refused");
    });
}
