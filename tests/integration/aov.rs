//! Term images (SPEC §4): the terms before depth cueing add up to the
//! intensity, in both backends and every shading method; files are named
//! `OUT.TERM.EXT` beside the image.

use super::*;
use illume::scene::{Aov, Shading};

const TERMS: [Aov; 5] = [
    Aov::Ambient,
    Aov::Diffuse,
    Aov::Specular,
    Aov::Mirror,
    Aov::Emission,
];

fn sum_of_terms(out: &illume::RenderOutput) -> Vec<Vec3> {
    let mut sum = vec![Vec3::ZERO; out.film.pixels.len()];
    for (aov, film) in &out.aovs {
        if TERMS.contains(aov) {
            for (s, p) in sum.iter_mut().zip(&film.pixels) {
                *s += *p;
            }
        }
    }
    sum
}

fn terms_add_up(mut scene: Scene, what: &str) {
    scene.image.width = 80;
    scene.image.height = 60;
    scene.image.background = Vec3::ZERO;
    scene.render.terms.depth_cue = false;
    scene.render.aovs = Aov::ALL.to_vec();
    for backend in [Backend::Raster, Backend::Trace] {
        for shading in [Shading::Flat, Shading::Gouraud, Shading::Phong] {
            for samples in [1, 4] {
                let mut s = scene.clone();
                s.render.backend = backend;
                s.render.shading = shading;
                s.image.samples = samples;
                let out = illume::render(&s, &NoProgress);
                assert_eq!(out.aovs.len(), Aov::ALL.len());
                let plain = {
                    let mut p = s.clone();
                    p.render.aovs.clear();
                    illume::render(&p, &NoProgress).film
                };
                assert_eq!(out.film, plain, "{what}: term images change the image");
                let sum = sum_of_terms(&out);
                for (i, (a, b)) in sum.iter().zip(&out.film.pixels).enumerate() {
                    // One sample: the same additions in the same order. Several: the
                    // means of the terms versus the mean of their sums, a rounding apart.
                    let tol = if samples == 1 && shading == Shading::Phong {
                        0.0
                    } else {
                        2e-6 * (1.0 + b.abs().max_element())
                    };
                    assert!(
                        (*a - *b).abs().max_element() <= tol,
                        "{what} {backend:?} {shading:?} {samples} spp pixel {i}: terms {a} vs image {b}"
                    );
                }
            }
        }
    }
}

#[test]
fn terms_add_up_to_the_image() {
    let load = |n: &str| illume::io::load_scene(&repo().join("scenes").join(n)).unwrap();
    terms_add_up(load("default.toml"), "default");
    terms_add_up(load("shading.toml"), "shading");
    let mut mirror = load("mirror.toml");
    mirror.render.shadows = false;
    terms_add_up(mirror, "mirror");
}

#[test]
fn term_images_hold_their_quantities() {
    let text = r#"
[image]
width = 32
height = 32
[camera]
eye = [0.0, 0.0, 5.0]
target = [0.0, 0.0, 0.0]
far = 50.0
[ambient]
intensity = 0.5
[[lights]]
kind = "directional"
direction = [0.0, 0.0, -1.0]
[materials.m]
color = [0.5, 1.0, 0.25]
ka = 0.4
kd = 0.8
[[objects]]
sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }
material = "m"
"#;
    let mut s = scene(text);
    s.render.aovs = vec![
        Aov::Albedo,
        Aov::Normal,
        Aov::Depth,
        Aov::ObjectId,
        Aov::DepthCue,
        Aov::Ambient,
    ];
    for backend in [Backend::Raster, Backend::Trace] {
        s.render.backend = backend;
        let out = illume::render(&s, &NoProgress);
        let get =
            |a: Aov, x: u32, y: u32| out.aovs.iter().find(|(b, _)| *b == a).unwrap().1.get(x, y);
        assert_eq!(get(Aov::Albedo, 16, 16), Vec3::new(0.4, 0.8, 0.2));
        assert!(
            get(Aov::Normal, 16, 16).distance(Vec3::Z) < 0.1,
            "{backend:?} {}",
            get(Aov::Normal, 16, 16)
        );
        assert!(
            (get(Aov::Depth, 16, 16).x - 4.0).abs() < 0.01,
            "{backend:?}"
        );
        assert_eq!(
            get(Aov::Depth, 0, 0),
            Vec3::splat(50.0),
            "the far distance on the background"
        );
        assert_eq!(get(Aov::ObjectId, 16, 16), Vec3::ONE);
        assert_eq!(get(Aov::ObjectId, 0, 0), Vec3::ZERO);
        assert_eq!(get(Aov::DepthCue, 16, 16), Vec3::ONE);
        assert!(
            (get(Aov::Ambient, 16, 16) - Vec3::new(0.1, 0.2, 0.05))
                .abs()
                .max_element()
                < 1e-6
        );
    }
}

#[test]
fn term_image_files_are_written_beside_the_output() {
    let dir = temp_dir_in("aov", "files");
    let bin = env!("CARGO_BIN_EXE_illume");
    let out = std::process::Command::new(bin)
        .args([
            "render",
            "--width",
            "48",
            "--height",
            "27",
            "--aov",
            "ambient,normal,object-id",
            "-o",
        ])
        .arg(dir.join("t.png"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in ["t.png", "t.ambient.png", "t.normal.png", "t.object-id.png"] {
        let (w, h, _) = illume::io::read_png(&dir.join(name)).unwrap();
        assert_eq!((w, h), (48, 27), "{name}");
    }
    assert!(!dir.join("t.diffuse.png").exists());
    let out = std::process::Command::new(bin)
        .args(["render", "--aov", "ambiant", "-o"])
        .arg(dir.join("u.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("ambient"));
    assert!(!dir.join("u.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn openexr_holds_every_term_as_a_layer_of_one_file() {
    use exr::prelude::{ReadChannels, ReadLayers};
    let dir = temp_dir_in("aov", "exr");
    let scene = dir.join("s.toml");
    // A black background and no depth cue: the image is the sum of the terms.
    std::fs::write(
        &scene,
        "[image]\nwidth = 40\nheight = 30\n[camera]\neye = [0, 1, 4]\ntarget = [0, 0.5, 0]\n\
         [[lights]]\nposition = [2, 3, 3]\n[materials.m]\nks = 0.5\nshininess = 20\n\
         [[objects]]\nsphere = { center = [0, 0.5, 0], radius = 1 }\nmaterial = \"m\"\n\
         [[objects]]\nplane = { point = [0, -0.5, 0], normal = [0, 1, 0] }\n",
    )
    .unwrap();
    let out = illume_command()
        .arg("render")
        .arg(&scene)
        .args(["--aov", "all", "-o"])
        .arg(dir.join("t.exr"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        !dir.join("t.ambient.exr").exists(),
        "one file, not one per term"
    );
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(dir.join("t.exr"))
        .unwrap();
    let channel = |name: &str| -> Vec<f32> {
        image
            .layer_data
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .unwrap_or_else(|| panic!("no channel {name}"))
            .sample_data
            .values_as_f32()
            .collect()
    };
    for c in ["R", "G", "B"] {
        let main = channel(c);
        let mut sum = vec![0.0f32; main.len()];
        for term in ["ambient", "diffuse", "specular", "mirror", "emission"] {
            for (s, v) in sum.iter_mut().zip(channel(&format!("{term}.{c}"))) {
                *s += v;
            }
        }
        for (a, b) in sum.iter().zip(&main) {
            assert_eq!(a, b, "channel {c}: terms {a} vs image {b}");
        }
    }
    assert!(channel("depth.Z").iter().all(|d| d.is_finite() && *d > 0.0));
    assert!(channel("object-id.Y").contains(&1.0));
    let _ = std::fs::remove_dir_all(&dir);
}
