//! The scene file: parse and validate as `illume render` does, then render
//! what parses at a tiny size with both backends.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(mut scene) = illume::io::parse_scene(text, Path::new("fuzz.toml"), None) else {
        return;
    };
    // Keep a render small: the size and samples are the scene's to choose.
    scene.image.width = scene.image.width.min(16);
    scene.image.height = scene.image.height.min(12);
    scene.image.samples = scene.image.samples.min(2);
    scene.render.max_depth = scene.render.max_depth.min(2);
    for backend in [
        illume::scene::Backend::Raster,
        illume::scene::Backend::Trace,
    ] {
        scene.render.backend = backend;
        let film = illume::render(&scene, &illume::NoProgress).film;
        assert!(film.pixels.iter().all(|p| !p.is_nan()), "NaN in the image");
    }
});
