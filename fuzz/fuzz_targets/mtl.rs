//! MTL text, read through an OBJ that names it and uses its materials.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

const OBJ: &str =
    "mtllib fuzz.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n";

fuzz_target!(|data: &[u8]| {
    let mtl = String::from_utf8_lossy(data).into_owned();
    let reader = move |_: &Path| Ok(mtl.clone());
    let _ = illume::io::load_obj(OBJ, Path::new("fuzz.obj"), 60.0, Some(&reader), &illume::Warnings::new());
});
