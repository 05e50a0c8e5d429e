//! Memory under limits (issue 18, items 1 and 2), through the binary: the
//! estimate `--stats` prints is within ±25 % of the measured peak on the
//! cases bench/RESULTS.md lists; a render or a mesh that cannot fit is
//! refused before it starts, under `--max-memory`, `ulimit -v` and a memory
//! cgroup; an allocation that fails anyway ends as exit 1 with a message
//! and no file left.

use super::{illume_command, shared_models, temp_dir_in, under_ulimit};
use std::path::{Path, PathBuf};
use std::process::Command;

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("memory", name)
}

/// `--stats`' estimate and peak, in MiB, of `illume render ARGS` in `dir`.
fn estimate_and_peak(dir: &Path, args: &[&str]) -> (f64, f64) {
    let out = illume_command()
        .arg("render")
        .args(args)
        .args(["--stats", "-q"])
        .current_dir(dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{args:?}: {}{stdout}",
        String::from_utf8_lossy(&out.stderr)
    );
    let number = |key: &str, field: usize| -> f64 {
        let line = stdout
            .lines()
            .find(|l| l.trim_start().starts_with(key))
            .unwrap_or_else(|| panic!("no '{key}' line in {stdout}"));
        line.split_whitespace().nth(field).unwrap().parse().unwrap()
    };
    (number("estimate", 1), number("peak mem", 2))
}

const HEAD: &str = r#"
[image]
width = 640
height = 480
[camera]
eye = [EX, EY, EZ]
target = [TX, TY, 0.0]
fov = 40.0
near = 0.01
far = 1000.0
[render]
backend = "BACKEND"
[ambient]
intensity = [0.2, 0.2, 0.2]
[[lights]]
kind = "point"
position = [5.0, 5.0, 5.0]
intensity = [1.0, 1.0, 1.0]
[materials.m]
color = [0.8, 0.5, 0.3]
ka = 0.3
kd = 0.7
ks = 0.3
shininess = 20.0
"#;

fn head(eye: [f64; 3], target: [f64; 2], backend: &str) -> String {
    HEAD.replace("EX", &format!("{:.3}", eye[0]))
        .replace("EY", &format!("{:.3}", eye[1]))
        .replace("EZ", &format!("{:.3}", eye[2]))
        .replace("TX", &format!("{:.3}", target[0]))
        .replace("TY", &format!("{:.3}", target[1]))
        .replace("BACKEND", backend)
}

/// A grid of `n` spheres of radius 0.4, seen whole.
fn spheres(n: usize) -> String {
    let k = (n as f64).sqrt().round();
    let mut s = head([k / 2.0, k / 2.0, k * 1.3], [k / 2.0, k / 2.0], "raster");
    for i in 0..n {
        let (x, y) = (i as f64 % k, (i as f64 / k).floor());
        s += &format!(
            "[[objects]]\nsphere = {{ center = [{x:.1}, {y:.1}, 0.0], radius = 0.4 }}\nmaterial = \"m\"\n"
        );
    }
    s
}

/// A bumpy torus of about `triangles` triangles as a binary PLY without
/// normals (as scanners write and bench/src/bin/mktorus.rs writes the 100M
/// one), seen whole.
fn torus_ply(dir: &Path, triangles: usize, backend: &str) -> String {
    let nv = ((triangles as f64 / 6.0).sqrt().round() as usize).max(3);
    let nu = 3 * nv;
    let mut bytes = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {}\nproperty float x\nproperty float y\n\
         property float z\nelement face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        nu * nv,
        2 * nu * nv
    )
    .into_bytes();
    let tau = std::f64::consts::TAU;
    for i in 0..nu {
        for j in 0..nv {
            let (u, v) = (tau * i as f64 / nu as f64, tau * j as f64 / nv as f64);
            let r = 0.25 * (1.0 + 0.12 * (7.0 * u).sin() * (5.0 * v).sin());
            let p = [
                (0.7 + r * v.cos()) * u.cos(),
                r * v.sin(),
                (0.7 + r * v.cos()) * u.sin(),
            ];
            p.iter()
                .for_each(|c| bytes.extend_from_slice(&(*c as f32).to_le_bytes()));
        }
    }
    let at = |i: usize, j: usize| ((i % nu) * nv + j % nv) as u32;
    for i in 0..nu {
        for j in 0..nv {
            for t in [
                [at(i, j), at(i + 1, j), at(i + 1, j + 1)],
                [at(i, j), at(i + 1, j + 1), at(i, j + 1)],
            ] {
                bytes.push(3);
                t.iter()
                    .for_each(|k| bytes.extend_from_slice(&k.to_le_bytes()));
            }
        }
    }
    let path = dir.join(format!("torus{triangles}.ply"));
    std::fs::write(&path, bytes).unwrap();
    head([0.0, 1.2, 3.0], [0.0, 0.0], backend)
        + &format!(
            "[[objects]]\nmesh = \"{}\"\nmaterial = \"m\"\n",
            path.display()
        )
}

/// `n` Stanford dragons side by side.
fn dragons(n: usize, models: &Path, backend: &str) -> String {
    let ply = models.join("stanford-dragon/dragon_vrip.ply");
    let w = 0.1 * n as f64;
    let mut s = head([w, 0.1, 0.6 + 0.12 * n as f64], [w, 0.1], backend);
    for i in 0..n {
        s += &format!(
            "[[objects]]\nmesh = \"{}\"\nmaterial = \"m\"\ntransform = {{ translate = [{:.1}, 0.0, 0.0] }}\n",
            ply.display(),
            0.2 * i as f64
        );
    }
    s
}

/// The estimate within ±25 % of the peak: bench/RESULTS.md's cases, one at
/// a time (so that their peaks are their own).
#[test]
fn the_estimate_is_within_a_quarter_of_the_measured_peak() {
    let dir = temp_dir("estimate");
    let mut cases: Vec<(String, Vec<String>)> = Vec::new();
    let file = |name: &str, text: String| {
        std::fs::write(dir.join(name), text).unwrap();
        vec![name.to_string(), "-o".into(), "a.png".into()]
    };
    cases.push(("1,000 spheres".into(), file("s1000.toml", spheres(1000))));
    cases.push(("10,000 spheres".into(), file("s10000.toml", spheres(10000))));
    let words = |s: &str| s.split_whitespace().map(String::from).collect::<Vec<_>>();
    cases.push((
        "default 4096², 4 samples".into(),
        words("--width 4096 --height 4096 --samples 4 -o a.png"),
    ));
    cases.push((
        "default 2048², all term images, PNG".into(),
        words("--width 2048 --height 2048 --aov all -o a.png"),
    ));
    cases.push((
        "default 2048², all term images, EXR".into(),
        words("--width 2048 --height 2048 --aov all -o a.exr"),
    ));
    for backend in ["raster", "trace"] {
        let name = format!("t{backend}.toml");
        cases.push((
            format!("2M-triangle torus, binary PLY, {backend}"),
            file(&name, torus_ply(&dir, 2_000_000, backend)),
        ));
    }
    if let Some(models) = shared_models() {
        for n in [1, 10] {
            for backend in ["raster", "trace"] {
                let name = format!("d{n}{backend}.toml");
                cases.push((
                    format!("{n} dragon(s), {backend}"),
                    file(&name, dragons(n, &models, backend)),
                ));
            }
        }
    }
    let mut failures = Vec::new();
    for (what, args) in &cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let (estimate, peak) = estimate_and_peak(&dir, &args);
        let ratio = estimate / peak;
        eprintln!("{what}: estimate {estimate:.1} MiB, peak {peak:.1} MiB, {ratio:.2}");
        if !(0.75..=1.25).contains(&ratio) {
            failures.push(format!("{what}: {estimate:.1} / {peak:.1} = {ratio:.2}"));
        }
    }
    assert!(failures.is_empty(), "outside ±25 %: {failures:#?}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn files_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

/// An allocation that fails after the check (here the check is told there
/// is room, `--max-memory 100G`, under a 2 GB address space) ends the
/// process with exit 1 and a message, as text and as JSON, and leaves no
/// temporary file: not an abort (134) with the partial file left.
#[test]
fn an_allocation_that_fails_anyway_exits_1_and_leaves_no_file() {
    let dir = temp_dir("allocation");
    let args = "render --width 16384 --height 16384 --max-memory 100G -o big.png";
    let out = under_ulimit(&dir, 2_000_000, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.starts_with("error: out of memory: an allocation of ")
            && stderr.contains("MiB failed\n  fix: "),
        "{stderr}"
    );
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    let out = under_ulimit(&dir, 2_000_000, &format!("{args} --json-errors"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let json: serde_json::Value = serde_json::from_str(stderr.trim()).expect("one JSON object");
    assert_eq!(json["kind"], "failure");
    assert!(json["message"].as_str().unwrap().contains("out of memory"));
    assert!(files_in(&dir).is_empty(), "{:?}", files_in(&dir));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mesh file too large for the limit is refused from its size and first
/// and last lines before it is read (exit 1, kind `memory`): a sparse 3 GB
/// OBJ under `--max-memory 1G`, and under `ulimit -v` without it.
#[test]
fn a_mesh_too_large_for_the_limit_is_refused_before_it_is_read() {
    let dir = temp_dir("mesh-size");
    let obj = dir.join("huge.obj");
    {
        use std::io::Write as _;
        let mut f = std::fs::File::create(&obj).unwrap();
        for i in 0..2000 {
            writeln!(f, "v {i}.5 0.25 1.125").unwrap();
        }
        f.set_len(3 << 30).unwrap();
    }
    let started = std::time::Instant::now();
    let out = illume_command()
        .args(["render", "huge.obj", "--max-memory", "1G", "--json-errors"])
        .args(["-o", "o.png"])
        .current_dir(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let json: serde_json::Value = serde_json::from_str(stderr.trim()).expect("one JSON object");
    assert_eq!(json["kind"], "memory", "{stderr}");
    assert_eq!(json["file"], "huge.obj");
    let message = json["message"].as_str().unwrap();
    assert!(
        message.starts_with("loading huge.obj would need about ")
            && message.ends_with("more than the --max-memory limit, 1.0 GiB"),
        "{message}"
    );
    let out = under_ulimit(&dir, 1_000_000, "render huge.obj -o o.png");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("(ulimit -v)"), "{stderr}");
    // Read whole, 3 GB of zeros would take seconds; refused from 512 KB it takes none.
    assert!(started.elapsed().as_secs() < 20);
    assert_eq!(files_in(&dir), vec!["huge.obj".to_string()]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A memory cgroup (v1 `memory.limit_in_bytes` or v2 `memory.max`, as Slurm
/// and Kubernetes set them) of 1 GiB: a render that would be OOM-killed in
/// it is refused before it starts, exit 1, the cgroup named; one that fits
/// renders. Where this machine does not let the test make a cgroup (not
/// root, no writable controller), it says so and counts as skipped — not a
/// failure in CI either, since the limits themselves are tested on files
/// (src/memory.rs) and under `ulimit -v` above.
#[test]
fn a_memory_cgroup_refuses_renders_that_cannot_fit_in_it() {
    let v1 = Path::new("/sys/fs/cgroup/memory");
    let v2 = Path::new("/sys/fs/cgroup");
    let name = format!("illume-test-{}", std::process::id());
    let (group, limit_file) = if std::fs::create_dir(v1.join(&name)).is_ok() {
        (v1.join(&name), "memory.limit_in_bytes")
    } else if v2.join("cgroup.controllers").exists() && std::fs::create_dir(v2.join(&name)).is_ok()
    {
        (v2.join(&name), "memory.max")
    } else {
        super::skip_where_machine_lacks(
            "the memory cgroup test",
            "cannot make a memory cgroup here (not root, or no writable memory controller)",
        );
        return;
    };
    let dir = temp_dir("cgroup");
    let ok = std::fs::write(group.join(limit_file), "1073741824").is_ok();
    let run = |args: &str| {
        Command::new("sh")
            .arg("-c")
            .arg(format!(
                "echo $$ > {}/cgroup.procs && exec \"$0\" {args}",
                group.display()
            ))
            .arg(env!("CARGO_BIN_EXE_illume"))
            .current_dir(&dir)
            .output()
            .unwrap()
    };
    let big = run("render --width 16384 --height 16384 -o big.png");
    let small = run("render --width 320 --height 180 -o small.png");
    let _ = std::fs::remove_dir(&group);
    assert!(ok, "cannot set {limit_file}");
    let stderr = String::from_utf8_lossy(&big.stderr);
    assert_eq!(big.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("would need about") && stderr.contains("cgroup"),
        "{stderr}"
    );
    assert_eq!(
        small.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&small.stderr)
    );
    assert_eq!(files_in(&dir), vec!["small.png".to_string()]);
    let _ = std::fs::remove_dir_all(&dir);
}
