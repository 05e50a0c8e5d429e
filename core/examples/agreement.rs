//! Renders every example scene without mirrors or shadows with both backends
//! (Phong shading) and prints the PSNR between the two images.
//!
//! `cargo run --release --example agreement [SCENE ...]`

use illume::NoProgress;
use illume::scene::{Backend, Shading};
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut paths: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if paths.is_empty() {
        let dir = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join("scenes");
        paths = std::fs::read_dir(dir)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        paths.sort();
    }
    for path in paths {
        let mut scene = illume::io::load_scene(&path)?;
        let has_mirror = scene.materials.iter().any(|m| m.mirror != glam::Vec3::ZERO);
        if has_mirror || scene.render.shadows {
            println!(
                "{:<28} skipped (mirrors or shadows: the rasterizer has neither)",
                path.file_name().unwrap().to_string_lossy()
            );
            continue;
        }
        scene.render.shading = Shading::Phong;
        scene.render.backend = Backend::Raster;
        let raster = illume::render(&scene, &NoProgress).film;
        scene.render.backend = Backend::Trace;
        let trace = illume::render(&scene, &NoProgress).film;
        println!(
            "{:<28} {}x{}, {} spp: raster vs trace PSNR {:.1} dB",
            path.file_name().unwrap().to_string_lossy(),
            scene.image.width,
            scene.image.height,
            scene.image.samples,
            raster.psnr(&trace)
        );
    }
    Ok(())
}
