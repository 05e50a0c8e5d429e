//! The real models of `../shared/data/models` load and render. These tests
//! skip, with a message, when `../shared` is absent (a user's clone).

use super::*;

fn render_model(relative: &str, material: Option<&str>) -> Option<(Scene, Film)> {
    let dir = shared_models()?;
    let path = dir.join(relative);
    let mat = material
        .map(|m| format!("material = \"{m}\"\n"))
        .unwrap_or_default();
    let text = format!(
        "[image]\nwidth = 160\nheight = 120\n[camera]\neye = [0.0, 0.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n[[lights]]\nposition = [2.0, 3.0, 4.0]\n[materials.m]\nks = 0.3\n[[objects]]\nmesh = {:?}\n{mat}",
        path.display().to_string()
    );
    let mut s = scene(&text);
    // Frame the model: fit its bounds into the view.
    let bounds = s
        .objects
        .iter()
        .fold(illume::math::Aabb::EMPTY, |b, o| match &o.shape {
            Shape::Mesh(m) => b.union(m.bounds()),
            _ => b,
        });
    let size = bounds.extent().max_element();
    s.camera.target = bounds.center();
    s.camera.eye = bounds.center() + Vec3::new(0.2, 0.3, 1.4) * size;
    s.camera.near = 0.01 * size;
    s.camera.far = 10.0 * size;
    let film = render(&s, Backend::Raster);
    Some((s, film))
}

fn coverage(film: &Film) -> f64 {
    film.pixels.iter().filter(|p| **p != Vec3::ZERO).count() as f64 / film.pixels.len() as f64
}

#[test]
fn bunny_ply_and_obj_agree() {
    let Some((ply_scene, ply)) = render_model("stanford-bunny/bun_zipper.ply", Some("m")) else {
        return;
    };
    let (obj_scene, obj) = render_model("stanford-bunny/stanford-bunny.obj", Some("m")).unwrap();
    assert_eq!(ply_scene.triangle_count(), 69_451);
    assert_eq!(obj_scene.triangle_count(), 69_451);
    assert!(coverage(&ply) > 0.1, "bunny covers {}", coverage(&ply));
    assert!(
        psnr(&ply, &obj) > 40.0,
        "PLY and OBJ bunny differ: {} dB",
        psnr(&ply, &obj)
    );
}

#[test]
fn dragon_loads_and_renders() {
    let Some((s, film)) = render_model("stanford-dragon/dragon_vrip.ply", Some("m")) else {
        return;
    };
    assert_eq!(s.triangle_count(), 871_414);
    assert!(coverage(&film) > 0.1);
}

#[test]
fn teapot_and_suzanne_render() {
    for (model, tris) in [
        ("utah-teapot/teapot.obj", 6_320),
        ("suzanne/suzanne.obj", 968),
    ] {
        let Some((s, film)) = render_model(model, Some("m")) else {
            return;
        };
        assert_eq!(s.triangle_count(), tris, "{model}");
        assert!(coverage(&film) > 0.1, "{model}");
    }
}

#[test]
fn cornell_boxes_load_with_their_materials() {
    let Some(dir) = shared_models() else { return };
    for entry in std::fs::read_dir(dir.join("cornell-box")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().and_then(|e| e.to_str()) != Some("obj") {
            continue;
        }
        let parts = illume::io::load_mesh(&path, 60.0, true, &illume::Warnings::new())
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            parts.len() >= 5,
            "{}: {} parts",
            path.display(),
            parts.len()
        );
        assert!(
            parts.iter().all(|p| p.material.is_some()),
            "{}",
            path.display()
        );
    }
}

#[test]
fn cornell_box_shows_its_mtl_colours() {
    // The repository's copy, seen through its open side.
    let mut s = illume::io::load_scene(&repo().join("scenes/cornell.toml")).unwrap();
    s.image.width = 128;
    s.image.height = 128;
    s.image.samples = 1;
    let film = render(&s, Backend::Raster);
    // The red and green walls show their MTL colours.
    let red = film
        .pixels
        .iter()
        .filter(|p| p.x > 2.0 * p.y && p.x > 0.1)
        .count();
    let green = film
        .pixels
        .iter()
        .filter(|p| p.y > 2.0 * p.x && p.y > 0.1)
        .count();
    assert!(red > 100 && green > 100, "red {red}, green {green}");
}

#[test]
fn spot_with_uvs_and_polygons_loads() {
    let Some(dir) = shared_models() else { return };
    let parts = illume::io::load_mesh(
        &dir.join("spot/spot_control_mesh.obj"),
        60.0,
        false,
        &illume::Warnings::new(),
    )
    .unwrap();
    let tris: usize = parts.iter().map(|p| p.mesh.triangles.len()).sum();
    assert_eq!(tris, 372);
}

/// Every model file in `../shared/data/models` (OBJ, PLY, glTF) renders on
/// its own — framed by the automatic camera, lit by its own lights or the
/// default pair — with both backends: finite, the model in view, and the two
/// backends agreeing (without mirrors, which only the tracer draws).
#[test]
fn every_shared_model_renders_with_both_backends() {
    let Some(dir) = shared_models() else { return };
    let mut files = Vec::new();
    let mut stack = vec![dir.clone()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if illume::io::is_mesh_path(&path) {
                files.push(path);
            }
        }
    }
    files.sort();
    assert!(files.len() >= 30, "found only {} model files", files.len());
    let overrides = illume::scene::Overrides {
        width: Some(64),
        height: Some(48),
        ..Default::default()
    };
    for path in &files {
        let name = path.strip_prefix(&dir).unwrap().display().to_string();
        let scene = illume::io::load_mesh_scene(path, illume::scene::Turntable::STILL, &overrides)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let raster = render(&scene, Backend::Raster);
        let trace = render(&scene, Backend::Trace);
        for (film, backend) in [(&raster, "raster"), (&trace, "trace")] {
            assert!(
                film.pixels
                    .iter()
                    .all(|p| p.is_finite() && p.min_element() >= 0.0),
                "{name} {backend}: a NaN, infinite or negative pixel"
            );
            let background = scene.image.background;
            let covered = film.pixels.iter().filter(|p| **p != background).count();
            assert!(
                covered * 20 > film.pixels.len(),
                "{name} {backend}: the model covers only {covered} pixels"
            );
        }
        // Where both apply: without the tracer's mirrors (MTL illum 3).
        let mut plain = scene.clone();
        plain.render.terms.mirror = false;
        let db = psnr(&raster, &render(&plain, Backend::Trace));
        assert!(db > 25.0, "{name}: raster and trace differ: {db:.1} dB");
        eprintln!(
            "{name}: {} triangles, raster/trace {db:.1} dB",
            scene.triangle_count()
        );
    }
}
