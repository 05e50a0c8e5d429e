//! PLY bytes, ASCII and binary (the header says which).
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let _ = illume::io::load_ply(data, Path::new("fuzz.ply"), 60.0, &illume::Warnings::new());
});
