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
        .args([
            "render",
            "--width",
            "64",
            "--height",
            "36",
            "--samples",
            "1",
            "--stats",
            "-o",
        ])
        .arg(dir.join("s.png"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "load",
        "render",
        "write",
        "triangles",
        "pixels",
        "peak mem",
        "1 sample each",
    ] {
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

/// `--repeat` (which keeps a frame's freed memory for the next) renders the
/// same image as one render, with both backends, and reports its renders.
#[test]
fn repeated_renders_give_the_single_render_s_image() {
    let dir = temp_dir("repeat");
    for backend in ["raster", "trace"] {
        let render = |repeat: &str, name: &str| {
            let path = dir.join(format!("{backend}-{name}.png"));
            let out = illume()
                .args([
                    "render",
                    "--backend",
                    backend,
                    "--width",
                    "160",
                    "--height",
                    "90",
                ])
                .args(["--samples", "4", "--stats", "--repeat", repeat, "-o"])
                .arg(&path)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            (
                std::fs::read(&path).unwrap(),
                String::from_utf8_lossy(&out.stdout).into_owned(),
            )
        };
        let (once, _) = render("1", "once");
        let (again, stats) = render("4", "again");
        assert!(once == again, "{backend}: --repeat 4 changed the image");
        assert!(
            stats
                .lines()
                .any(|l| l.contains("renders") && l.contains(" 4 ") && l.contains("median")),
            "{backend}: {stats}"
        );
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
        Some(2),
        "{name}: bad input exits 2, not {:?}",
        out.status.code()
    );
    assert!(!out_png.exists(), "{name}: an output file was written");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1 + extra_files.len(),
        "{name}: a temporary file was left"
    );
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
    // A position that is not finite is refused at the face that uses it.
    assert!(
        stderr.contains("m.ply:13") && stderr.contains("not finite"),
        "{stderr}"
    );
    // A missing MTL file (made by another tool) is a warning, not a refusal.
    let dir = temp_dir("mtl_missing");
    std::fs::write(
        dir.join("m.obj"),
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(dir.join("scene.toml"), "[[objects]]\nmesh = \"m.obj\"\n").unwrap();
    let out = illume()
        .arg("render")
        .arg(dir.join("scene.toml"))
        .arg("-o")
        .arg(dir.join("out.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning: ") && stderr.contains("m.obj:1: mtllib 'gone.mtl'"),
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
    assert_eq!(out.status.code(), Some(2));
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
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such/scene.toml"));
    assert!(!dir.join("x.png").exists());
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "no temporary file"
    );
    // An explain pixel outside the image is a bad command line too.
    let out = illume()
        .args(["explain", "--width", "8", "--height", "8", "--pixel", "9,0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `--json-errors`: one JSON object a line on stderr, for a file error, a
/// command-line error and an output error, with the exit codes of SPEC §4.
#[test]
fn json_errors_are_one_object_a_line() {
    let dir = temp_dir("json");
    std::fs::write(
        dir.join("s.toml"),
        format!("[camera]\nfov = -3.0\n{SPHERE}"),
    )
    .unwrap();
    let parse = |out: &std::process::Output| -> serde_json::Value {
        let text = String::from_utf8_lossy(&out.stderr).into_owned();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1, "one line: {text}");
        let v: serde_json::Value = serde_json::from_str(lines[0]).expect(lines[0]);
        for key in ["file", "line", "column", "key", "message", "fix", "kind"] {
            assert!(v.get(key).is_some(), "no {key} in {v}");
        }
        v
    };
    let out = illume()
        .args(["--json-errors", "render"])
        .arg(dir.join("s.toml"))
        .arg("-o")
        .arg(dir.join("o.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let v = parse(&out);
    assert!(v["file"].as_str().unwrap().ends_with("s.toml"), "{v}");
    assert_eq!(v["line"], 2, "{v}");
    assert_eq!(v["kind"], "out-of-range", "{v}");
    assert!(v["fix"].is_string(), "{v}");
    // A usage error found by the argument parser, the flag after the subcommand.
    let out = illume()
        .args(["render", "--samples", "0", "--json-errors"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(parse(&out)["kind"], "usage");
    // An output that cannot be written: exit 1, the file named.
    let out = illume()
        .args(["render", "--json-errors", "-o"])
        .arg(dir.join("missing/o.png"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v = parse(&out);
    assert_eq!(v["kind"], "failure", "{v}");
    assert!(v["file"].as_str().unwrap().ends_with("o.png"), "{v}");
}

/// The output is created before the scene is even read: a bad output is
/// reported (exit 1, with a fix) although the scene is bad too, and no file is
/// left behind.
#[test]
fn outputs_are_checked_before_rendering() {
    let dir = temp_dir("outputs");
    let bad_scene = dir.join("bad.toml");
    std::fs::write(&bad_scene, "[camera\n").unwrap();
    let folder = dir.join("out.png");
    std::fs::create_dir(&folder).unwrap();
    let run = |output: &Path| {
        illume()
            .arg("render")
            .arg(&bad_scene)
            .arg("-o")
            .arg(output)
            .output()
            .unwrap()
    };
    let cases = [
        (folder.clone(), "is a folder"),
        (dir.join("nope/out.png"), "does not exist"),
        (dir.clone(), "is a folder"),
    ];
    for (output, needle) in &cases {
        let out = run(output);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{}: {stderr}", output.display());
        assert!(stderr.contains(needle), "{}: {stderr}", output.display());
        assert!(stderr.contains("fix:"), "{stderr}");
        assert!(!stderr.contains("cannot tell the image format"), "{stderr}");
    }
    // A read-only folder (root may write anyway: then there is nothing to test).
    let read_only = dir.join("ro");
    std::fs::create_dir(&read_only).unwrap();
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::set_permissions(&read_only, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::write(read_only.join("probe"), b"").is_err() {
        let out = run(&read_only.join("out.png"));
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("fix:"), "{stderr}");
    }
    std::fs::set_permissions(&read_only, std::fs::Permissions::from_mode(0o755)).unwrap();
    let _ = std::fs::remove_file(read_only.join("probe"));
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 3, "only the scene and the folders: {left:?}");
    assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
}

/// `-o -` writes the image to standard output; `-` reads the scene from
/// standard input, with mesh paths relative to the current folder.
#[test]
fn standard_input_and_output() {
    use std::io::Write as _;
    let dir = temp_dir("stdio");
    let out = illume()
        .args(["render", "--width", "16", "--height", "8", "-o", "-"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.stdout.starts_with(b"\x89PNG\r\n"), "a PNG on stdout");
    let out = illume()
        .args([
            "render", "--width", "16", "--height", "8", "--stats", "-o", "-",
        ])
        .output()
        .unwrap();
    assert!(
        out.stdout.starts_with(b"\x89PNG\r\n"),
        "only the PNG on stdout"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("illume statistics"));
    let out = illume()
        .args([
            "render", "--width", "16", "--height", "8", "--format", "pfm", "-o", "-",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    assert!(out.stdout.starts_with(b"PF\n16 8\n"));
    assert_eq!(out.stdout.len(), b"PF\n16 8\n-1.0\n".len() + 16 * 8 * 12);

    std::fs::write(dir.join("m.obj"), "v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let scene = "[image]\nwidth = 32\nheight = 32\n[[lights]]\nposition = [0, 0, 5]\nintensity = [1, 1, 1]\n[[objects]]\nmesh = \"m.obj\"\n";
    let mut child = illume()
        .args(["render", "-", "-o", "t.png"])
        .current_dir(&dir)
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(scene.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (_, _, rgb) = illume::io::read_png(&dir.join("t.png")).unwrap();
    assert!(rgb.iter().any(|&c| c > 0), "the triangle is drawn");
}

/// Sends `signal` to `child` once its partial output file exists (and, with
/// `grown`, has bytes in it: the write has begun); returns the exit code and
/// what is left in the folder.
fn interrupt(name: &str, signal: &str, grown: bool) -> (Option<i32>, Vec<String>) {
    let dir = temp_dir(name);
    std::fs::write(
        dir.join("s.toml"),
        format!("[image]\nwidth = 4096\nheight = 4096\n[camera]\neye = [0, 0, 3]\ntarget = [0, 0, 0]\n{SPHERE}"),
    )
    .unwrap();
    let mut child = illume()
        .args(["render", "s.toml", "-q", "-o", "big.pfm"])
        .current_dir(&dir)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // `.big.pfm.HOST.PID.partial` (the host's name where it has one).
    let suffix = format!(".{}.partial", child.id());
    let partial = || {
        std::fs::read_dir(&dir)
            .ok()?
            .flatten()
            .map(|e| e.path())
            .find(|p| {
                let n = p.file_name().unwrap().to_string_lossy().into_owned();
                n.starts_with(".big.pfm.") && n.ends_with(&suffix)
            })
    };
    let start = std::time::Instant::now();
    loop {
        let size = partial()
            .ok_or(())
            .and_then(|p| std::fs::metadata(p).map(|m| m.len()).map_err(|_| ()));
        if size.is_ok_and(|n| !grown || n > 0) {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "{name}: illume ended before the partial file was seen"
        );
        assert!(start.elapsed().as_secs() < 120, "{name}: no partial file");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let killed = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(child.id().to_string())
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    let left = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "s.toml")
        .collect();
    (status.code(), left)
}

/// SIGTERM during a large PFM write, and SIGINT during the render: the exit
/// codes of SPEC §4 and no file left, partial or whole (SPEC §5).
#[test]
fn interrupted_renders_leave_no_file() {
    let (code, left) = interrupt("sigterm", "TERM", true);
    assert_eq!(code, Some(143));
    assert!(left.is_empty(), "left behind: {left:?}");
    let (code, left) = interrupt("sigint", "INT", false);
    assert_eq!(code, Some(130));
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// What the rasterizer cannot do is said once on stderr; an empty scene is
/// refused as bad input (SPEC §2, §6).
#[test]
fn unhonoured_settings_warn_and_empty_scenes_are_refused() {
    let dir = temp_dir("honour");
    let mirror = "[materials.m]\nmirror = 0.5\n[[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\nmaterial = \"m\"\n";
    std::fs::write(dir.join("m.toml"), mirror).unwrap();
    let run = |args: &[&str]| {
        illume()
            .arg("render")
            .args(args)
            .args(["--width", "16", "--height", "16", "-o"])
            .arg(dir.join("o.png"))
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let out = run(&["m.toml", "--shadows"]);
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        stderr
            .matches("the rasterizer has no shadows; use --backend trace")
            .count(),
        1,
        "{stderr}"
    );
    assert_eq!(
        stderr.matches("no mirror reflection").count(),
        1,
        "{stderr}"
    );
    let out = run(&["m.toml", "--shadows", "--backend", "trace"]);
    assert!(out.status.success());
    // Nothing but what was written: no warning.
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.lines().count() == 1 && stderr.starts_with("wrote "),
        "{stderr}"
    );

    std::fs::write(dir.join("empty.toml"), "[image]\nwidth = 16\n").unwrap();
    let out = run(&["empty.toml"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("empty.toml") && stderr.contains("no objects") && stderr.contains("fix:"),
        "{stderr}"
    );
}

/// A render whose memory estimate exceeds `--max-memory` is refused before
/// it starts (exit 1), with the estimate and the limit; a bad SIZE is a bad
/// command line (exit 2).
#[test]
fn renders_too_large_for_the_memory_limit_are_refused() {
    let dir = temp_dir("memory");
    let out = dir.join("o.png");
    let run = |limit: &str| {
        illume()
            .args([
                "render",
                "--width",
                "2048",
                "--height",
                "2048",
                "--max-memory",
                limit,
                "-o",
            ])
            .arg(&out)
            .output()
            .unwrap()
    };
    let refused = run("8M");
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("would need about")
            && stderr.contains("8.0 MiB")
            && stderr.contains("--max-memory"),
        "{stderr}"
    );
    assert!(stderr.contains("fix:"), "{stderr}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "no file left");
    let out_small = illume()
        .args([
            "render",
            "--width",
            "32",
            "--height",
            "32",
            "--max-memory",
            "1.5GiB",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        out_small.status.success(),
        "{}",
        String::from_utf8_lossy(&out_small.stderr)
    );
    assert_eq!(run("12X").status.code(), Some(2));
}

/// Input that lies (issue 18, item 11): a huge file that is not PLY is
/// refused from its first bytes, not read whole; what a file says is never
/// sent to the terminal raw; a number too large for f32 is called that; a
/// tiny memory limit is printed in its own unit.
#[test]
fn input_that_lies_is_refused_for_what_it_is() {
    let dir = temp_dir("lies");
    // 600 MB of zeros (a sparse file: no disk), under a 300 MB address-space
    // limit: reading it whole would fail to allocate and abort.
    let big = dir.join("big.ply");
    std::fs::File::create(&big)
        .unwrap()
        .set_len(600 << 20)
        .unwrap();
    let out = under_ulimit(&dir, 300_000, "render big.ply -o o.png");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("big.ply:1: the file does not start with 'ply'"),
        "{stderr}"
    );

    // Escape sequences in a file's words reach the terminal escaped.
    for (text, code, needle) in [
        (
            &b"v 0 0 0\nv 1 0 0\nv 0 1 0\ns \x1b[2J\x1b]0;pwned\x07\nf 1 2 3\n"[..],
            0,
            "esc.obj:4: smoothing group '\\u{1b}[2J\\u{1b}]0;pwned\\u{7}'",
        ),
        (
            &b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1/\x1b[31m 2 3\n"[..],
            2,
            "esc.obj:5: '1/\\u{1b}[31m' is not a valid face vertex",
        ),
    ] {
        let obj = dir.join("esc.obj");
        std::fs::write(&obj, text).unwrap();
        let out = illume()
            .args([
                "render",
                obj.to_str().unwrap(),
                "--width",
                "8",
                "--height",
                "8",
                "-o",
            ])
            .arg(dir.join("o.png"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{stderr}");
        assert!(
            !out.stderr.contains(&0x1b) && !out.stderr.contains(&0x07),
            "{stderr:?}"
        );
        assert!(stderr.contains(needle), "{stderr}");
    }

    // 1e300 is finite, too large for f32: said so, with the line.
    let scene = dir.join("big.toml");
    std::fs::write(
        &scene,
        "[[lights]]\nposition = [0.0, 1.0, 0.0]\nintensity = [1e300, 1.0, 1.0]\n[[objects]]\nsphere = { center = [0.0, 0.0, 0.0], radius = 1.0 }\n",
    )
    .unwrap();
    let render_scene = || {
        let out = illume()
            .arg("render")
            .arg(&scene)
            .arg("-o")
            .arg(dir.join("o.png"))
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stderr) = render_scene();
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("big.toml:3") && stderr.contains("too large") && !stderr.contains("NaN"),
        "{stderr}"
    );
    std::fs::write(
        &scene,
        "[[lights]]\nposition = [0.0, 1.0, 0.0]\nintensity = [nan, 1.0, 1.0]\n",
    )
    .unwrap();
    let (code, stderr) = render_scene();
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("NaN or infinite"), "{stderr}");

    // A limit of 1K is 1.0 KiB, not "0.0 MiB".
    let out = illume()
        .args(["render", "--max-memory", "1K", "-o"])
        .arg(dir.join("o.png"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("1.0 KiB") && !stderr.contains("0.0 MiB"),
        "{stderr}"
    );

    // ILLUME_BATCH_JOBS must be a number of jobs.
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(&manifest, "{\"scene\": \"x.toml\"}\n").unwrap();
    for bad in ["0", "many"] {
        let out = illume()
            .args(["batch", manifest.to_str().unwrap(), "-q"])
            .env("ILLUME_BATCH_JOBS", bad)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {stderr}");
        assert!(stderr.contains("ILLUME_BATCH_JOBS"), "{stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Under `ulimit -v` (issue 18, item 1) a render that cannot fit in the
/// address space is refused before it starts (exit 1, the limit named, no
/// file left), and one that fits still renders.
#[test]
fn the_address_space_limit_refuses_renders_that_cannot_fit() {
    let dir = temp_dir("ulimit");
    let run = |args: &str| under_ulimit(&dir, 2_000_000, &format!("render {args}"));
    let out = run("--width 16384 --height 16384 --samples 4 -o big.png");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("ulimit -v") && stderr.contains("would need about"),
        "{stderr}"
    );
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "no file left: {stderr}"
    );
    let out = run("--width 320 --height 180 -o small.png");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("small.png").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ILLUME_SIMD=scalar` (issue 19, item 3) makes every kernel take its scalar
/// twin — `--stats` says so — and the images are the same bytes: the
/// rasterizer's scan, occupancy and 8-wide shading, the tracer's boxes,
/// triangles and packets.
#[test]
fn the_scalar_switch_gives_the_same_bytes() {
    let dir = temp_dir("simd");
    let run = |scalar: bool, args: &[&str], out: &str| -> String {
        let mut cmd = illume();
        if scalar {
            cmd.env("ILLUME_SIMD", "scalar");
        } else {
            cmd.env_remove("ILLUME_SIMD");
        }
        let o = cmd
            .arg("render")
            .args(args)
            .args(["--width", "320", "--height", "180", "--stats", "-q", "-o"])
            .arg(dir.join(out))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
        stdout
            .lines()
            .find(|l| l.trim_start().starts_with("simd"))
            .unwrap_or_else(|| panic!("no simd line in {stdout}"))
            .to_string()
    };
    for (name, args) in [
        ("phong", &["--samples", "4"][..]),
        ("gouraud", &["--shading", "gouraud", "--samples", "2"][..]),
        ("flat", &["--shading", "flat", "--no-cull"][..]),
        (
            "trace",
            &["--backend", "trace", "--shadows", "--samples", "2"][..],
        ),
        ("trace-no-cull", &["--backend", "trace", "--no-cull"][..]),
    ] {
        let auto = run(false, args, &format!("{name}-auto.pfm"));
        let scalar = run(true, args, &format!("{name}-scalar.pfm"));
        assert!(scalar.contains("ILLUME_SIMD=scalar"), "{scalar}");
        assert_ne!(auto, scalar);
        let read = |s: &str| std::fs::read(dir.join(format!("{name}-{s}.pfm"))).unwrap();
        assert!(
            read("auto") == read("scalar"),
            "{name}: the scalar paths changed the image"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `render` says what it wrote (issue 19, item 6), and `-q` hides it; the
/// README's batch manifest names files that exist and renders.
#[test]
fn render_says_what_it_wrote_and_the_readme_batch_runs() {
    let dir = temp_dir("wrote");
    let out = dir.join("scene.png");
    let o = illume()
        .args([
            "render", "--width", "64", "--height", "36", "--aov", "diffuse", "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let line = format!("wrote {} (64 × 36, ", out.display());
    assert!(
        stderr.starts_with(&line)
            && stderr
                .trim_end()
                .ends_with("s), and 1 term image beside it"),
        "{stderr}"
    );
    let o = illume()
        .args(["render", "--width", "64", "--height", "36", "-q", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        o.status.success() && o.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let renders = dir.join("renders");
    let o = illume()
        .arg("batch")
        .arg(repo().join("scenes/batch.jsonl"))
        .arg("--out")
        .arg(&renders)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    for name in ["default.png", "shading-gouraud.png", "2-0.png", "2-3.png"] {
        assert!(renders.join(name).is_file(), "{name}: {stderr}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
