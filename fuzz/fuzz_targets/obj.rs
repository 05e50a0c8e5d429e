//! OBJ text (with an MTL library that is empty), as `load_mesh` reads it.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let reader = |_: &Path| Ok(String::new());
    let _ = illume::io::load_obj(&text, Path::new("fuzz.obj"), 60.0, Some(&reader), &illume::Warnings::new());
});
