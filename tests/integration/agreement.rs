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

#[test]
fn a_sphere_cut_by_the_near_plane_looks_the_same_in_both_backends() {
    // The near plane (2.5 from the eye) cuts the front cap off a unit sphere:
    // through the hole the ray meets the sphere's inside, a back face.
    let text = r#"
[image]
width = 96
height = 96
background = [0.0, 0.2, 0.0]
[camera]
eye = [0.0, 0.0, 3.0]
target = [0.0, 0.0, 0.0]
fov = 60.0
near = 2.5
[[lights]]
position = [0.0, 0.0, 2.0]
[materials.m]
ka = 0.2
kd = 0.8
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;
    let mut s = scene(text);
    for cull in [true, false] {
        s.render.cull_backfaces = cull;
        let raster = render(&s, Backend::Raster);
        let trace = render(&s, Backend::Trace);
        let centre = [pixel8(&raster, 48, 48), pixel8(&trace, 48, 48)];
        if cull {
            // The inside is a back face: culled, so the background shows in both.
            assert_eq!(centre, [code(Vec3::new(0.0, 0.2, 0.0)); 2], "culling on");
        } else {
            // Lit from inside with the normal turned to the viewer: the light at z = 2
            // reaches the far wall head-on (N·L = 1 at distance 3): 0.2·0.2 + 0.8.
            for c in centre {
                assert_close8(c, code(Vec3::splat(0.04 + 0.8)), 2, "culling off");
            }
        }
        let db = psnr(&raster, &trace);
        assert!(db > 40.0, "cull {cull}: raster vs trace {db:.1} dB");
    }
}
