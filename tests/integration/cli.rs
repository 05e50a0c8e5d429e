//! The command line: the default render, and bad input (SPEC §6): each case
//! exits non-zero, names the file, the line and the fix, and leaves no output.

use super::*;
use std::process::Command;

fn illume() -> Command {
    illume_command()
}

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("test", name)
}

#[test]
fn default_render_writes_a_png() {
    let dir = temp_dir("default");
    let out = dir.join("illume.png");
    let status = illume()
        .args(["render", "--width", "192", "--height", "108", "-o"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success());
    let (w, h, rgb) = illume::io::read_png(&out).unwrap();
    assert_eq!((w, h), (192, 108));
    assert!(
        rgb.iter().any(|&c| c > 100),
        "the default scene is not dark"
    );
    assert!(
        std::fs::read_dir(&dir).unwrap().count() == 1,
        "no stray temporary files"
    );
}

#[test]
fn stats_and_help_are_printed() {
    let dir = temp_dir("stats");
    let out = illume()
        .args(["render", "--width", "64", "--height", "36", "--stats", "-o"])
        .arg(dir.join("s.png"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for word in ["load", "render", "write", "triangles", "pixels", "peak mem"] {
        assert!(text.contains(word), "--stats lacks {word}: {text}");
    }
    let help = illume().args(["render", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    for flag in [
        "--backend",
        "--shading",
        "--samples",
        "--no-ambient",
        "--stats",
        "--srgb",
    ] {
        assert!(text.contains(flag), "help lacks {flag}");
    }
}

/// Runs `illume render` on a scene file with this text; returns the error text.
fn bad_scene(name: &str, text: &str, extra_files: &[(&str, &[u8])]) -> (String, PathBuf) {
    let dir = temp_dir(name);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    for (file, bytes) in extra_files {
        std::fs::write(dir.join(file), bytes).unwrap();
    }
    let out_png = dir.join("out.png");
    let out = illume()
        .arg("render")
        .arg(&scene)
        .arg("-o")
        .arg(&out_png)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "{name}: exit code {:?}",
        out.status.code()
    );
    assert!(!out_png.exists(), "{name}: an output file was written");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!stderr.contains("panicked"), "{name}: {stderr}");
    assert!(stderr.contains("fix:"), "{name}: no fix given: {stderr}");
    (stderr, dir)
}

const SPHERE: &str = "[[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\n";

#[test]
fn bad_scene_files_are_reported_with_file_line_and_fix() {
    let cases: &[(&str, String, &str, &str)] = &[
        ("syntax", format!("[camera\n{SPHERE}"), "scene.toml:1", ""),
        (
            "negative",
            format!("[[lights]]\nposition = [0, 1, 0]\nintensity = [1, -0.5, 1]\n{SPHERE}"),
            "scene.toml:3",
            "negative",
        ),
        (
            "k_range",
            format!("[materials.a]\nks = 1.2\n{SPHERE}"),
            "scene.toml:2",
            "above 1",
        ),
        (
            "nan",
            format!("[camera]\nfov = nan\n{SPHERE}"),
            "scene.toml:2",
            "fov",
        ),
        (
            "up",
            format!("[camera]\nup = [0.0, 0.0, 0.0]\n{SPHERE}"),
            "scene.toml:2",
            "zero length",
        ),
        (
            "near_far",
            format!("[camera]\nnear = 5.0\nfar = 2.0\n{SPHERE}"),
            "scene.toml:3",
            "near",
        ),
        (
            "unknown_key",
            format!("[image]\nwidht = 100\n{SPHERE}"),
            "scene.toml:2",
            "unknown field",
        ),
        (
            "missing_mesh",
            "[[objects]]\nmesh = \"nothere.obj\"\n".to_string(),
            "scene.toml:2",
            "does not exist",
        ),
    ];
    for (name, text, location, needle) in cases {
        let (stderr, _) = bad_scene(name, text, &[]);
        assert!(
            stderr.contains(location),
            "{name}: no {location} in: {stderr}"
        );
        assert!(
            stderr.contains(needle),
            "{name}: no '{needle}' in: {stderr}"
        );
    }
}

#[test]
fn bad_meshes_are_reported_with_file_line_and_fix() {
    let obj_past_end: &[u8] = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n";
    let (stderr, _) = bad_scene(
        "obj_index",
        "[[objects]]\nmesh = \"m.obj\"\n",
        &[("m.obj", obj_past_end)],
    );
    assert!(
        stderr.contains("m.obj:5") && stderr.contains("out of range"),
        "{stderr}"
    );
    let ply_past_end: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n";
    let (stderr, _) = bad_scene(
        "ply_index",
        "[[objects]]\nmesh = \"m.ply\"\n",
        &[("m.ply", ply_past_end)],
    );
    assert!(
        stderr.contains("m.ply:13") && stderr.contains("out of range"),
        "{stderr}"
    );
    let ply_nan: &[u8] = b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n";
    let (stderr, _) = bad_scene(
        "ply_nan",
        "[[objects]]\nmesh = \"m.ply\"\n",
        &[("m.ply", ply_nan)],
    );
    assert!(stderr.contains("m.ply:11"), "{stderr}");
    let (stderr, _) = bad_scene(
        "mtl_missing",
        "[[objects]]\nmesh = \"m.obj\"\n",
        &[(
            "m.obj",
            b"mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
        )],
    );
    assert!(
        stderr.contains("m.obj:1") && stderr.contains("gone.mtl"),
        "{stderr}"
    );
    // Degenerate triangles are handled, not fatal.
    let dir = temp_dir("degenerate");
    std::fs::write(
        dir.join("d.obj"),
        "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\neye = [0.5, 0.3, 3]\ntarget = [0.5, 0.3, 0]\n[[objects]]\nmesh = \"d.obj\"\n",
    )
    .unwrap();
    let status = illume()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .arg("-o")
        .arg(dir.join("d.png"))
        .status()
        .unwrap();
    assert!(status.success());
}

#[test]
fn bad_command_lines_fail_cleanly() {
    let dir = temp_dir("cli");
    let out = illume()
        .args(["render", "-o"])
        .arg(dir.join("x.jpg"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains(".png"));
    let out = illume()
        .args(["render", "--samples", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = illume()
        .args(["render", "no/such/scene.toml", "-o"])
        .arg(dir.join("x.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/scene.toml"));
    assert!(!dir.join("x.png").exists());
}
