//! glTF 2.0, as `.glb` bytes or `.gltf` JSON (with no external buffers).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let dir = std::env::temp_dir().join(format!("illume-fuzz-gltf-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let name = if data.starts_with(b"glTF") {
        "f.glb"
    } else {
        "f.gltf"
    };
    let path = dir.join(name);
    if std::fs::write(&path, data).is_ok() {
        let _ = illume::io::load_mesh(&path, 60.0, true, &illume::Warnings::new());
    }
});
