//! The measured ambient field end to end: `field = { fit, samples }` in a
//! scene, `illume fit-ambient`, and their agreement; OpenEXR from the CLI.

use super::*;
use illume::scene::{Ambient, AmbientField};
use std::process::Command;

fn illume() -> Command {
    illume_command()
}

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("fit", name)
}

/// Runs `illume fit-ambient` and returns its stdout.
fn fit_ambient(samples: &Path, fit: &str) -> String {
    let out = illume()
        .arg("fit-ambient")
        .arg(samples)
        .args(["--fit", fit])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "fit-ambient failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// `scenes/room.toml` with its `field = { fit, samples }` line replaced by
/// `ambient` (the printed `[ambient]` table), small and fast.
fn room_with(ambient: &str) -> Scene {
    let text = std::fs::read_to_string(repo().join("scenes/room.toml")).unwrap();
    let start = text.find("[ambient]\n").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let pasted = format!("{}{}{}", &text[..start], ambient.trim_end(), &text[end..]);
    small(
        illume::io::parse_scene(
            &pasted,
            Path::new("pasted.toml"),
            Some(&repo().join("scenes")),
        )
        .unwrap(),
    )
}

fn small(mut scene: Scene) -> Scene {
    scene.image.width = 120;
    scene.image.height = 80;
    scene.image.samples = 1;
    scene
}

fn bits(film: &Film) -> Vec<[u32; 3]> {
    film.pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn fit_in_scene_renders_exactly_as_pasted_coefficients() {
    let csv = repo().join("scenes/room_samples.csv");
    let fitted = small(illume::io::load_scene(&repo().join("scenes/room.toml")).unwrap());
    assert!(matches!(
        fitted.ambient,
        Ambient::Field(AmbientField::Quadratic(_))
    ));
    let printed = fit_ambient(&csv, "quadratic");
    assert!(
        printed.starts_with("[ambient]\nfield = { r = ["),
        "{printed}"
    );
    assert!(printed.contains("# residual: RMS r 0.00"), "{printed}");
    assert!(printed.contains("60 samples"), "{printed}");
    let pasted = room_with(&printed);
    assert_eq!(
        pasted.ambient, fitted.ambient,
        "the printed floats round-trip"
    );
    for backend in [Backend::Trace, Backend::Raster] {
        let a = render(&fitted, backend);
        let b = render(&pasted, backend);
        assert!(bits(&a) == bits(&b), "{backend:?}: the films differ");
    }

    // A linear fit round-trips too.
    let linear = fit_ambient(&csv, "linear");
    let scene = room_with(&linear);
    let samples = illume::io::load_ambient_samples(&csv).unwrap();
    let direct =
        illume::illumination::fit_ambient_field(&samples, illume::illumination::FitKind::Linear)
            .unwrap();
    assert_eq!(scene.ambient, Ambient::Field(direct.field));
}

#[test]
fn fit_recovers_the_documented_room_field() {
    // room_samples.csv: r = 0.10 + 0.010 x + 0.05 y + 0.030 y², noise σ = 0.004.
    let fitted = illume::io::fit_ambient_file(
        &repo().join("scenes/room_samples.csv"),
        illume::illumination::FitKind::Quadratic,
    )
    .unwrap();
    let AmbientField::Quadratic(c) = &fitted.field else {
        panic!()
    };
    let truth = [
        [0.10, 0.010, 0.05, 0.0, 0.0, 0.030, 0.0, 0.0, 0.0, 0.0],
        [0.10, 0.008, 0.05, 0.0, 0.0, 0.028, 0.0, 0.0, 0.0, 0.0],
        [0.11, 0.006, 0.05, 0.0, 0.0, 0.026, 0.0, 0.0, 0.0, 0.0],
    ];
    // 60 samples only: the linear terms within 0.01, the quadratic within 0.003.
    for (got, want) in c.iter().zip(truth) {
        for j in 0..10 {
            let tol = if j < 4 { 0.01 } else { 0.003 };
            assert!(
                (got[j] - want[j]).abs() < tol,
                "{j}: {} vs {}",
                got[j],
                want[j]
            );
        }
    }
    for ch in 0..3 {
        assert!(
            (0.003..0.005).contains(&fitted.residual.rms[ch]),
            "{:?}",
            fitted.residual
        );
    }
}

fn scene_error(dir: &Path, field: &str) -> illume::io::FileError {
    let text = format!("[ambient]\n{field}\n");
    let path = dir.join("s.toml");
    std::fs::write(&path, text).unwrap();
    illume::io::load_scene(&path).unwrap_err()
}

#[test]
fn fit_scene_key_problems_name_the_line_and_fix() {
    let dir = temp_dir("keys");
    std::fs::write(dir.join("ok.csv"), "x,y,z,r,g,b\n0,0,0,1,1,1\n").unwrap();
    let cases = [
        ("field = { fit = \"linear\" }", "needs `samples`"),
        ("field = { samples = \"ok.csv\" }", "needs `fit`"),
        (
            "field = { fit = \"linear\", samples = \"ok.csv\", r = [0.1, 0, 0, 0] }",
            "both `samples`",
        ),
        (
            "field = { fit = \"cubic\", samples = \"ok.csv\" }",
            "unknown ambient fit 'cubic'",
        ),
    ];
    for (field, says) in cases {
        let e = scene_error(&dir, field);
        assert_eq!(e.line, Some(2), "{field}: {e}");
        assert!(e.path.ends_with("s.toml"));
        assert!(e.message.contains(says), "{field}: {e}");
        assert!(!e.fix.is_empty());
    }
    // The embedded scene has no folder to find samples in.
    let e = illume::io::parse_scene(
        "[ambient]\nfield = { fit = \"linear\", samples = \"ok.csv\" }\n",
        Path::new("<embedded>"),
        None,
    )
    .unwrap_err();
    assert_eq!(e.line, Some(2));
    assert!(e.message.contains("no folder"), "{e}");
}

#[test]
fn fit_samples_problems_name_the_csv_and_the_scene_line() {
    let dir = temp_dir("csv");
    // A CSV error: the CSV file and its line, and the scene line in the fix.
    std::fs::write(
        dir.join("bad.csv"),
        "# c\nx,y,z,r,g,b\n0,0,0,0.1,0.1,0.1\n1,2,3,0.1,x,0.1\n",
    )
    .unwrap();
    let e = scene_error(&dir, "field = { fit = \"linear\", samples = \"bad.csv\" }");
    assert!(e.path.ends_with("bad.csv"), "{e}");
    assert_eq!(e.line, Some(4));
    assert!(e.fix.contains("s.toml:2"), "{e}");

    // A missing file.
    let e = scene_error(&dir, "field = { fit = \"linear\", samples = \"none.csv\" }");
    assert!(e.path.ends_with("none.csv"), "{e}");
    assert!(e.fix.contains("relative to the scene file"), "{e}");

    // Too few samples, and samples all on the floor.
    let mut floor = String::from("x,y,z,r,g,b\n");
    for i in 0..12 {
        floor += &format!("{},0,{},0.2,0.2,0.2\n", i % 4, i / 4);
    }
    std::fs::write(dir.join("floor.csv"), &floor).unwrap();
    let e = scene_error(
        &dir,
        "field = { fit = \"quadratic\", samples = \"floor.csv\" }",
    );
    assert!(e.path.ends_with("floor.csv"));
    assert!(e.message.contains("one plane"), "{e}");
    assert!(e.fix.contains("other heights"), "{e}");
    let few: String = floor.lines().take(4).map(|l| format!("{l}\n")).collect();
    std::fs::write(dir.join("few.csv"), few).unwrap();
    let e = scene_error(&dir, "field = { fit = \"linear\", samples = \"few.csv\" }");
    assert!(
        e.message.contains("at least 4 samples, but there are 3"),
        "{e}"
    );
}

#[test]
fn fit_ambient_bad_input_exits_2_with_the_message() {
    let dir = temp_dir("cli");
    std::fs::write(dir.join("neg.csv"), "x,y,z,r,g,b\n0,0,0,0.1,-1,0.1\n").unwrap();
    std::fs::write(
        dir.join("three.csv"),
        "x,y,z,r,g,b\n0,0,0,1,1,1\n1,0,0,1,1,1\n0,1,0,1,1,1\n",
    )
    .unwrap();
    for (file, says) in [
        (
            "neg.csv",
            "neg.csv:2: column 'g': the intensity -1 is negative",
        ),
        ("three.csv", "needs at least 4 samples"),
        ("missing.csv", "cannot read the file"),
    ] {
        let out = illume()
            .arg("fit-ambient")
            .arg(dir.join(file))
            .args(["--fit", "linear"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{file}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{file}: {err}");
        assert!(err.contains("fix:"), "{file}: {err}");
        assert!(out.stdout.is_empty());
    }
}

#[test]
fn fit_cli_writes_a_readable_exr_equal_to_the_pfm() {
    use exr::prelude::{ReadChannels, ReadLayers};
    let dir = temp_dir("exr");
    for name in ["out.exr", "out.pfm"] {
        let status = illume()
            .args(["render", "--width", "40", "--height", "30", "-o"])
            .arg(dir.join(name))
            .status()
            .unwrap();
        assert!(status.success(), "{name}");
    }
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(dir.join("out.exr"))
        .unwrap();
    assert_eq!(image.layer_data.size, exr::prelude::Vec2(40, 30));
    let channel = |name: &str| {
        let c = image
            .layer_data
            .channel_data
            .list
            .iter()
            .find(|c| c.name.to_string() == name)
            .unwrap_or_else(|| panic!("no channel {name}"));
        c.sample_data.values_as_f32().collect::<Vec<f32>>()
    };
    let (r, g, b) = (channel("R"), channel("G"), channel("B"));
    // The PFM holds the same floats, bottom row first.
    let pfm = std::fs::read(dir.join("out.pfm")).unwrap();
    let header = b"PF\n40 30\n-1.0\n".len();
    let pfm_value = |x: usize, y: usize, c: usize| {
        let at = header + (((29 - y) * 40 + x) * 3 + c) * 4;
        f32::from_le_bytes(pfm[at..at + 4].try_into().unwrap())
    };
    for y in 0..30 {
        for x in 0..40 {
            let i = y * 40 + x;
            assert_eq!(r[i].to_bits(), pfm_value(x, y, 0).to_bits());
            assert_eq!(g[i].to_bits(), pfm_value(x, y, 1).to_bits());
            assert_eq!(b[i].to_bits(), pfm_value(x, y, 2).to_bits());
        }
    }
    assert!(r.iter().any(|&v| v > 0.1), "the default scene is not black");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        2,
        "no stray files"
    );
}
