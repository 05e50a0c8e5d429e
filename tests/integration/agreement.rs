//! The rasterizer and the ray tracer render the same scene to the same image
//! where both apply (no mirrors, no shadows): the proof the model is shared.

use super::*;
use illume::scene::Shading;

fn agreement(path: &str, width: u32, height: u32, min_db: f64) {
    let mut s = illume::io::load_scene(&repo().join(path)).unwrap();
    s.image.width = width;
    s.image.height = height;
    s.render.shading = Shading::Phong;
    let raster = render(&s, Backend::Raster);
    let trace = render(&s, Backend::Trace);
    let db = psnr(&raster, &trace);
    eprintln!("{path}: raster vs trace PSNR {db:.1} dB");
    assert!(
        db >= min_db,
        "{path}: raster and trace differ, PSNR {db:.1} dB < {min_db}"
    );
}

#[test]
fn default_scene_agrees() {
    agreement("scenes/default.toml", 320, 180, 40.0);
}

#[test]
fn sphere_grid_agrees() {
    agreement("scenes/spheres.toml", 200, 200, 40.0);
}

#[test]
fn thread_count_does_not_change_the_image() {
    let mut s = illume::io::load_scene(&repo().join("scenes/default.toml")).unwrap();
    s.image.width = 200;
    s.image.height = 120;
    for backend in [Backend::Raster, Backend::Trace] {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| render(&s, backend));
        let three = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap()
            .install(|| render(&s, backend));
        assert!(one == three, "{backend:?} depends on the thread count");
    }
}
