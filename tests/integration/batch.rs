//! `illume batch` through the real binary: resume, sharding (by flag and by
//! the variables Slurm and Kubernetes set), failure containment, malformed
//! manifests, mesh turntables; `illume render model.obj`; the deploy recipes
//! (the Kubernetes manifest parsed, the Slurm array run on a real one-node
//! cluster when `ILLUME_SLURM_TEST=1`).

use super::*;
use std::collections::BTreeMap;
use std::process::{Command, Output};

/// The variables that choose a shard, removed so that a test run inside a
/// Slurm job or a pod is not sharded by accident.
const SHARD_VARS: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
];

fn illume() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_illume"));
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    c
}

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("batch", name)
}

/// A manifest of seven small jobs over the repository's scenes and meshes
/// (scene jobs with overrides, both backends, a mesh still, a turntable, an
/// explicit output), written to `dir/jobs.jsonl`.
fn write_manifest(dir: &Path) -> PathBuf {
    let r = repo();
    let scenes = r.join("scenes");
    let s = |name: &str| scenes.join(name).display().to_string();
    let teapot = r.join("assets/teapot.obj").display().to_string();
    let cube = scenes.join("models/cube.obj").display().to_string();
    let lines = [
        format!(
            r#"{{"scene": "{}", "width": 48, "height": 32}}"#,
            s("default.toml")
        ),
        format!(
            r#"{{"scene": "{}", "width": 40, "height": 30, "backend": "trace", "samples": 2}}"#,
            s("spheres.toml")
        ),
        format!(r#"{{"mesh": "{teapot}", "width": 32, "height": 32}}"#),
        String::new(),
        format!(
            r#"{{"mesh": "{cube}", "views": 3, "width": 24, "height": 24, "shading": "flat"}}"#
        ),
        format!(
            r#"{{"scene": "{}", "width": 32, "height": 24, "terms": {{"specular": false}}, "output": "named/mirror.png"}}"#,
            s("mirror.toml")
        ),
        format!(r#"{{"mesh": "{teapot}", "width": 24, "height": 20, "samples": 4}}"#),
        format!(
            r#"{{"scene": "{}", "width": 30, "height": 30}}"#,
            s("shading.toml")
        ),
    ];
    let path = dir.join("jobs.jsonl");
    std::fs::write(&path, lines.join("\n") + "\n").unwrap();
    path
}

/// Every file under `dir` but the report, by relative path, with its bytes.
fn images(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else if p.file_name().unwrap() != "report.jsonl"
                && p.file_name().unwrap() != "jobs.jsonl"
            {
                out.insert(
                    p.strip_prefix(root).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The report's lines as JSON values.
fn report(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("report.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn run(cmd: &mut Command) -> Output {
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    out
}

fn batch(manifest: &Path, out: &Path, extra: &[&str]) -> Output {
    run(illume()
        .arg("batch")
        .arg(manifest)
        .arg("--out")
        .arg(out)
        .args(extra))
}

/// The images of one unsharded run of the standard manifest (the reference
/// every sharded run must equal), in `dir/`, and the manifest's path.
fn reference_run(name: &str) -> (PathBuf, PathBuf, BTreeMap<PathBuf, Vec<u8>>) {
    let dir = temp_dir(name);
    let manifest = write_manifest(&dir);
    let out = batch(&manifest, &dir.join("out"), &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // `output` is relative to the output folder: named/ lands inside it.
    let all = images(&dir.join("out"));
    assert!(all.contains_key(Path::new("named/mirror.png")));
    (dir, manifest, all)
}

/// Asserts a run over `dir` gave exactly the reference images and that its
/// report has every job rendered ("ok") exactly once.
fn assert_same_images(dir: &Path, reference: &BTreeMap<PathBuf, Vec<u8>>, what: &str) {
    let all = images(&dir.join("out"));
    assert_eq!(
        all.keys().collect::<Vec<_>>(),
        reference.keys().collect::<Vec<_>>(),
        "{what}: the same files"
    );
    for (k, v) in reference {
        assert!(
            all[k] == *v,
            "{what}: {} differs from the single run",
            k.display()
        );
    }
    let mut ok: BTreeMap<u64, usize> = BTreeMap::new();
    for line in report(&dir.join("out")) {
        if line["status"] == "ok" {
            *ok.entry(line["line"].as_u64().unwrap()).or_default() += 1;
        }
        assert_ne!(line["status"], "failed", "{what}: {line}");
    }
    assert_eq!(
        ok.keys().copied().collect::<Vec<_>>(),
        (0..7).collect::<Vec<_>>(),
        "{what}: every job"
    );
    assert!(
        ok.values().all(|&n| n == 1),
        "{what}: each job rendered once: {ok:?}"
    );
}

#[test]
fn a_second_run_skips_and_force_renders_again() {
    let dir = temp_dir("resume");
    let manifest = write_manifest(&dir);
    let out_dir = dir.join("out");
    let first = batch(&manifest, &out_dir, &[]);
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let before = images(&out_dir);
    assert_eq!(
        before.len(),
        1 + 1 + 1 + 3 + 1 + 1 + 1,
        "0, 1, 2, 3-0..3-2, named/mirror, 5, 6 .png"
    );
    let mtimes: Vec<_> = before
        .keys()
        .map(|p| {
            std::fs::metadata(out_dir.join(p))
                .unwrap()
                .modified()
                .unwrap()
        })
        .collect();
    assert!(report(&out_dir).iter().all(|l| l["status"] == "ok"));

    let second = batch(&manifest, &out_dir, &[]);
    assert_eq!(second.status.code(), Some(0));
    let lines = report(&out_dir);
    assert_eq!(lines.len(), 14, "one line per job and run");
    assert!(
        lines[7..].iter().all(|l| l["status"] == "skipped"),
        "{lines:?}"
    );
    assert_eq!(images(&out_dir), before, "files untouched");
    let after: Vec<_> = before
        .keys()
        .map(|p| {
            std::fs::metadata(out_dir.join(p))
                .unwrap()
                .modified()
                .unwrap()
        })
        .collect();
    assert_eq!(after, mtimes, "not rewritten");

    // A lost view of the turntable is rendered again, the rest are skipped.
    std::fs::remove_file(out_dir.join("3-1.png")).unwrap();
    batch(&manifest, &out_dir, &[]);
    let lines = report(&out_dir);
    let third: Vec<_> = lines[14..].iter().filter(|l| l["status"] == "ok").collect();
    assert_eq!(third.len(), 1);
    assert_eq!(third[0]["line"], 3);
    assert_eq!(images(&out_dir), before);

    let forced = batch(&manifest, &out_dir, &["--force"]);
    assert_eq!(forced.status.code(), Some(0));
    let lines = report(&out_dir);
    assert!(lines[21..].iter().all(|l| l["status"] == "ok") && lines.len() == 28);
    assert_eq!(images(&out_dir), before, "re-rendered to the same bytes");
    assert!(
        std::fs::read_dir(&out_dir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .ends_with(".partial")),
        "no temporary files left"
    );
}

#[test]
fn shards_in_any_order_and_repeated_give_the_images_of_one_run() {
    let (_, _, reference) = reference_run("shard-ref");
    let dir = temp_dir("shards");
    let manifest = write_manifest(&dir);
    for shard in ["2/3", "0/3", "2/3", "1/3", "0/3"] {
        let out = batch(&manifest, &dir.join("out"), &["--shard", shard]);
        assert_eq!(out.status.code(), Some(0), "{shard}");
    }
    assert_same_images(&dir, &reference, "--shard");
    // Each shard rendered only its own jobs: k mod 3.
    for line in report(&dir.join("out")) {
        let k = line["line"].as_u64().unwrap();
        assert_eq!(line["shard"], format!("{}/3", k % 3), "{line}");
    }
}

#[test]
fn slurm_and_kubernetes_variables_choose_the_shard() {
    let (_, _, reference) = reference_run("env-ref");
    let dir = temp_dir("slurm-env");
    let manifest = write_manifest(&dir);
    for id in [3, 1, 0, 2] {
        let out = run(illume()
            .arg("batch")
            .arg(&manifest)
            .arg("--out")
            .arg(dir.join("out"))
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "4"));
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_same_images(&dir, &reference, "SLURM_ARRAY_TASK_ID");
    for line in report(&dir.join("out")) {
        assert_eq!(
            line["shard"],
            format!("{}/4", line["line"].as_u64().unwrap() % 4)
        );
    }

    // An array given by its bounds, 1-2 (no count).
    let dir = temp_dir("slurm-bounds");
    let manifest = write_manifest(&dir);
    for id in ["2", "1"] {
        let out = run(illume()
            .arg("batch")
            .arg(&manifest)
            .arg("--out")
            .arg(dir.join("out"))
            .env("SLURM_ARRAY_TASK_ID", id)
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "2"));
        assert_eq!(out.status.code(), Some(0));
    }
    assert_same_images(&dir, &reference, "SLURM_ARRAY_TASK_MIN/MAX");

    let dir = temp_dir("k8s-env");
    let manifest = write_manifest(&dir);
    for index in ["1", "0", "1"] {
        let out = run(illume()
            .arg("batch")
            .arg(&manifest)
            .args(["--shards", "2", "--out"])
            .arg(dir.join("out"))
            .env("JOB_COMPLETION_INDEX", index));
        assert_eq!(out.status.code(), Some(0));
    }
    assert_same_images(&dir, &reference, "JOB_COMPLETION_INDEX");

    // The index without the count is a usage error, said with a fix.
    let out = run(illume()
        .arg("batch")
        .arg(&manifest)
        .env("JOB_COMPLETION_INDEX", "0"));
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--shards") && stderr.contains("fix:"),
        "{stderr}"
    );
}

#[test]
fn a_failing_job_is_reported_and_the_others_go_on() {
    let dir = temp_dir("failure");
    let scenes = repo().join("scenes");
    let text = format!(
        "{{\"scene\": \"{0}\", \"width\": 32, \"height\": 24}}\n{{\"scene\": \"missing.toml\"}}\n{{\"scene\": \"{0}\", \"width\": 24, \"height\": 24, \"samples\": 999}}\n{{\"mesh\": \"{1}\", \"width\": 24, \"height\": 24}}\n",
        scenes.join("spheres.toml").display(),
        scenes.join("models/cube.obj").display()
    );
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(&manifest, text).unwrap();
    let out = batch(&manifest, &dir.join("out"), &[]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("jobs.jsonl:2: job 1 failed"), "{stderr}");
    assert!(
        stderr.contains("missing.toml") && stderr.contains("fix:"),
        "{stderr}"
    );
    assert!(
        stderr.contains("jobs.jsonl:3: job 2 failed") && stderr.contains("samples"),
        "{stderr}"
    );
    let lines = report(&dir.join("out"));
    let by_job: BTreeMap<u64, &serde_json::Value> = lines
        .iter()
        .map(|l| (l["line"].as_u64().unwrap(), l))
        .collect();
    assert_eq!(by_job.len(), 4);
    assert_eq!(by_job[&0]["status"], "ok");
    assert_eq!(by_job[&1]["status"], "failed");
    assert!(
        by_job[&1]["error"]
            .as_str()
            .unwrap()
            .contains("missing.toml")
    );
    assert_eq!(by_job[&1]["manifest_line"], 2);
    assert!(by_job[&1]["seconds"].as_f64().unwrap() >= 0.0);
    assert_eq!(by_job[&2]["status"], "failed");
    assert_eq!(by_job[&3]["status"], "ok");
    assert!(dir.join("out/0.png").is_file() && dir.join("out/3.png").is_file());
    assert!(!dir.join("out/1.png").exists() && !dir.join("out/2.png").exists());
}

#[test]
fn each_jobs_warnings_are_in_its_report_line_and_strict_fails_the_job() {
    let dir = temp_dir("warnings");
    let wild = repo().join("tests/assets/wild/obj");
    let cornell = wild.join("cornell-light.obj").display().to_string();
    let clean = wild.join("whitespace.obj").display().to_string();
    // The warned mesh twice (the second from the mesh cache), and a clean one.
    let lines = [
        format!(r#"{{"mesh": "{cornell}", "width": 24, "height": 16}}"#),
        format!(r#"{{"mesh": "{clean}", "width": 24, "height": 16}}"#),
        format!(r#"{{"mesh": "{cornell}", "width": 20, "height": 16}}"#),
    ];
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(&manifest, lines.join("\n") + "\n").unwrap();
    let out = batch(&manifest, &dir.join("out"), &["-q"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    // -q does not hide them: once per job whose files have them.
    assert_eq!(
        stderr.matches("cornell-light.mtl:7: Ka 20 20 20").count(),
        2,
        "{stderr}"
    );
    let mut lines = report(&dir.join("out"));
    lines.sort_by_key(|l| l["line"].as_u64());
    let kinds: Vec<Vec<&str>> = lines
        .iter()
        .map(|l| {
            l["warnings"]
                .as_array()
                .unwrap()
                .iter()
                .map(|w| w["kind"].as_str().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(
        kinds,
        [
            vec!["mtl-value-out-of-range"],
            vec![],
            vec!["mtl-value-out-of-range"]
        ]
    );
    assert_eq!(lines[0]["warnings"][0]["line"], 7);
    assert_eq!(lines[0]["warnings"][0]["level"], "warning");
    // --strict: the warned jobs fail with the warning's line, the clean one renders.
    let out = batch(&manifest, &dir.join("strict"), &["-q", "--strict"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut lines = report(&dir.join("strict"));
    lines.sort_by_key(|l| l["line"].as_u64());
    let statuses: Vec<&str> = lines
        .iter()
        .map(|l| l["status"].as_str().unwrap())
        .collect();
    assert_eq!(statuses, ["failed", "ok", "failed"]);
    let error = lines[0]["error"].as_str().unwrap();
    assert!(
        error.contains("cornell-light.mtl:7:") && error.contains("--strict"),
        "{error}"
    );
    assert!(!dir.join("strict/0.png").exists());
    assert!(dir.join("strict/1.png").exists());
}

#[test]
fn outputs_stay_inside_the_output_folder() {
    let dir = temp_dir("outside");
    let teapot = repo().join("assets/teapot.obj").display().to_string();
    let victim = dir.join("victim.png");
    std::fs::write(&victim, b"the user's file").unwrap();
    for output in [
        "../victim.png",
        "a/../../victim.png",
        victim.to_str().unwrap(),
    ] {
        let manifest = dir.join("jobs.jsonl");
        std::fs::write(
            &manifest,
            format!(
                "{{\"mesh\": \"{teapot}\", \"width\": 8, \"height\": 8}}\n{{\"mesh\": \"{teapot}\", \"width\": 8, \"height\": 8, \"output\": {output:?}}}\n"
            ),
        )
        .unwrap();
        let out = batch(&manifest, &dir.join("out"), &["-q"]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{output}: {stderr}");
        assert!(
            stderr.contains("jobs.jsonl:2") && stderr.contains("outside the output folder"),
            "{stderr}"
        );
        assert!(stderr.contains("--allow-outside-out"), "{stderr}");
        assert_eq!(
            std::fs::read(&victim).unwrap(),
            b"the user's file",
            "{output}"
        );
        assert!(!dir.join("out/0.png").exists(), "nothing renders");
    }
    // Allowed: the absolute output is written.
    let out = batch(
        &dir.join("jobs.jsonl"),
        &dir.join("out"),
        &["-q", "--allow-outside-out", "--force"],
    );
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read(&victim).unwrap().starts_with(b"\x89PNG"));
    // A relative output is inside --out, not beside the manifest.
    let manifest = dir.join("named.jsonl");
    std::fs::write(
        &manifest,
        format!(
            "{{\"mesh\": \"{teapot}\", \"width\": 8, \"height\": 8, \"output\": \"sub/t.png\"}}\n"
        ),
    )
    .unwrap();
    let out = batch(&manifest, &dir.join("elsewhere"), &["-q"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("elsewhere/sub/t.png").exists());
    assert!(!dir.join("sub/t.png").exists());
    // A name no file system takes: refused at once with its line, not a render
    // that fails later with a misleading message.
    let long = "x".repeat(10_000);
    std::fs::write(
        &manifest,
        format!("{{\"mesh\": \"{teapot}\", \"output\": \"{long}.png\"}}\n"),
    )
    .unwrap();
    let out = batch(&manifest, &dir.join("out"), &["-q"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("named.jsonl:1") && stderr.contains("10004 bytes long"),
        "{}",
        &stderr[..stderr.len().min(500)]
    );
    assert!(
        stderr.len() < 2000,
        "the message does not repeat the name: {} bytes",
        stderr.len()
    );
}

#[test]
fn a_rerun_removes_what_a_killed_run_left() {
    let dir = temp_dir("partials");
    let teapot = repo().join("assets/teapot.obj").display().to_string();
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(
        &manifest,
        format!("{{\"mesh\": \"{teapot}\", \"width\": 8, \"height\": 8}}\n"),
    )
    .unwrap();
    let out_dir = dir.join("out");
    std::fs::create_dir_all(&out_dir).unwrap();
    let host: String = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap_or_default()
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '-')
        .collect();
    // Process ids above the kernel's largest (2^22) never run.
    let mine_gone = out_dir.join(format!(".0.png.{host}.4194999.partial"));
    let mine_running = out_dir.join(format!(".0.png.{host}.{}.partial", std::process::id()));
    let other_fresh = out_dir.join(".0.png.otherhost.17.partial");
    let other_old = out_dir.join(".0.png.otherhost.18.partial");
    for f in [&mine_gone, &mine_running, &other_fresh, &other_old] {
        std::fs::write(f, vec![0u8; 4096]).unwrap();
    }
    let touched = Command::new("touch")
        .args(["-d", "3 days ago"])
        .arg(&other_old)
        .status()
        .unwrap();
    assert!(touched.success());
    let out = batch(&manifest, &out_dir, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("removed 2 temporary files"), "{stderr}");
    assert!(!mine_gone.exists() && !other_old.exists());
    assert!(mine_running.exists(), "a running process's file stays");
    assert!(other_fresh.exists(), "another host's recent file stays");
    assert!(out_dir.join("0.png").exists());
}

#[test]
fn a_malformed_manifest_stops_before_any_render() {
    let scene = repo().join("scenes/spheres.toml").display().to_string();
    let good = format!("{{\"scene\": \"{scene}\", \"width\": 16, \"height\": 16}}");
    let cases = [
        ("json", "{\"scene\": ".to_string(), "not valid JSON"),
        ("array", "[1, 2]".to_string(), "JSON object"),
        (
            "unknown",
            format!("{{\"scene\": \"{scene}\", \"sampels\": 4}}"),
            "sampels",
        ),
        ("neither", "{\"samples\": 4}".to_string(), "neither"),
        (
            "both",
            format!("{{\"scene\": \"{scene}\", \"mesh\": \"m.obj\"}}"),
            "both",
        ),
        (
            "type",
            format!("{{\"scene\": \"{scene}\", \"samples\": \"four\"}}"),
            "samples",
        ),
    ];
    for (name, bad, words) in cases {
        let dir = temp_dir(&format!("malformed-{name}"));
        let manifest = dir.join("jobs.jsonl");
        std::fs::write(&manifest, format!("{good}\n\n{bad}\n{good}\n")).unwrap();
        let out = batch(&manifest, &dir.join("out"), &[]);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("jobs.jsonl:3: "), "{name}: {stderr}");
        assert!(
            stderr.contains(words) && stderr.contains("fix: "),
            "{name}: {stderr}"
        );
        assert!(!dir.join("out").exists(), "{name}: nothing rendered");
    }
    let out = run(illume().arg("batch").arg("/nonexistent/jobs.jsonl"));
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_mesh_shared_by_jobs_is_parsed_once() {
    let dir = temp_dir("cache");
    let cube = repo().join("scenes/models/cube.obj");
    std::fs::copy(&cube, dir.join("cube.obj")).unwrap();
    // A scene naming the mesh without a material reads it as a mesh job does
    // (with its materials, crease angle 60°): one cache entry for both.
    std::fs::write(
        dir.join("cube.toml"),
        "[image]\nwidth = 24\nheight = 24\n\n[[lights]]\nposition = [2.0, 3.0, 4.0]\n\n[[objects]]\nmesh = \"cube.obj\"\n",
    )
    .unwrap();
    let mut lines = String::new();
    for k in 0..12 {
        lines += &if k % 2 == 0 {
            format!(
                "{{\"mesh\": \"cube.obj\", \"width\": {}, \"height\": 16}}\n",
                16 + k
            )
        } else {
            format!("{{\"scene\": \"cube.toml\", \"samples\": {}}}\n", 1 + k % 3)
        };
    }
    std::fs::write(dir.join("jobs.jsonl"), lines).unwrap();
    let out = batch(&dir.join("jobs.jsonl"), &dir.join("out"), &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("12 rendered") && stderr.contains("1 mesh files parsed"),
        "{stderr}"
    );
    assert_eq!(images(&dir.join("out")).len(), 12);
}

#[test]
fn a_mesh_turntable_writes_one_distinct_image_per_view() {
    let dir = temp_dir("turntable");
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(
        &manifest,
        format!(
            "{{\"mesh\": \"{}\", \"views\": 4, \"width\": 48, \"height\": 40}}\n",
            repo().join("assets/teapot.obj").display()
        ),
    )
    .unwrap();
    let out = batch(&manifest, &dir.join("out"), &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let imgs = images(&dir.join("out"));
    let names: Vec<_> = imgs.keys().map(|p| p.display().to_string()).collect();
    assert_eq!(names, ["0-0.png", "0-1.png", "0-2.png", "0-3.png"]);
    let pixels: Vec<Vec<u8>> = names
        .iter()
        .map(|n| {
            let (w, h, rgb) = illume::io::read_png(&dir.join("out").join(n)).unwrap();
            assert_eq!((w, h), (48, 40));
            let background = code(illume::io::MESH_SCENE_BACKGROUND);
            let covered = rgb.chunks(3).filter(|p| *p != background).count();
            assert!(
                covered > 48 * 40 / 10,
                "{n}: the teapot fills part of the view"
            );
            rgb
        })
        .collect();
    for a in 0..4 {
        for b in a + 1..4 {
            assert_ne!(pixels[a], pixels[b], "views {a} and {b} differ");
        }
    }
}

#[test]
fn render_takes_a_mesh_file_in_place_of_a_scene() {
    let dir = temp_dir("render-mesh");
    for (mesh, out) in [
        (repo().join("assets/teapot.obj"), dir.join("teapot.png")),
        (repo().join("scenes/models/cube.obj"), dir.join("cube.png")),
    ] {
        let status = run(illume()
            .arg("render")
            .arg(&mesh)
            .args(["--width", "64", "--height", "48", "-o"])
            .arg(&out));
        assert!(
            status.status.success(),
            "{}",
            String::from_utf8_lossy(&status.stderr)
        );
        let (w, h, rgb) = illume::io::read_png(&out).unwrap();
        assert_eq!((w, h), (64, 48));
        let centre = &rgb[(24 * 64 + 32) * 3..][..3];
        assert_ne!(
            centre,
            code(illume::io::MESH_SCENE_BACKGROUND),
            "{}: the mesh is in the middle",
            mesh.display()
        );
        // The frame's border is background: the margin keeps the mesh inside.
        let background = code(illume::io::MESH_SCENE_BACKGROUND);
        for x in 0..64 {
            assert_eq!(&rgb[x * 3..][..3], background, "top row");
            assert_eq!(&rgb[(47 * 64 + x) * 3..][..3], background, "bottom row");
        }
    }
    // A missing mesh is bad input with a fix, and writes nothing.
    let out = run(illume()
        .arg("render")
        .arg(dir.join("nope.ply"))
        .arg("-o")
        .arg(dir.join("nope.png")));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("fix:"));
    assert!(!dir.join("nope.png").exists());
}

/// Finds `key` in a YAML mapping.
fn yaml<'a>(node: &'a yaml_rust2::Yaml, path: &[&str]) -> &'a yaml_rust2::Yaml {
    path.iter().fold(node, |n, k| &n[*k])
}

#[test]
fn the_kubernetes_recipe_is_an_indexed_job_running_illume_batch() {
    let path = repo().join("deploy/kubernetes/illume-batch.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let docs = yaml_rust2::YamlLoader::load_from_str(&text).unwrap();
    let job = docs
        .iter()
        .find(|d| d["kind"].as_str() == Some("Job"))
        .expect("a Job");
    assert_eq!(job["apiVersion"].as_str(), Some("batch/v1"));
    let spec = &job["spec"];
    assert_eq!(spec["completionMode"].as_str(), Some("Indexed"));
    let completions = spec["completions"].as_i64().expect("completions");
    assert_eq!(spec["parallelism"].as_i64(), Some(completions));
    let container = &yaml(spec, &["template", "spec", "containers"])[0];
    let mut argv: Vec<String> = container["command"]
        .as_vec()
        .expect("command")
        .iter()
        .chain(
            container["args"]
                .as_vec()
                .map(|v| v.as_slice())
                .unwrap_or(&[]),
        )
        .map(|a| a.as_str().expect("string arguments").to_string())
        .collect();
    assert_eq!(argv[0], "illume");
    assert_eq!(argv[1], "batch");
    let shards = argv.iter().position(|a| a == "--shards").expect("--shards");
    assert_eq!(
        argv[shards + 1],
        completions.to_string(),
        "--shards equals completions"
    );
    assert_eq!(
        yaml(spec, &["template", "spec", "restartPolicy"]).as_str(),
        Some("Never")
    );
    // The command line is one the binary accepts: run it on a one-job
    // manifest, with the pod's index, through the real parser.
    let dir = temp_dir("k8s-recipe");
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(
        &manifest,
        format!(
            "{{\"mesh\": \"{}\", \"width\": 16, \"height\": 16}}\n",
            repo().join("scenes/models/cube.obj").display()
        ),
    )
    .unwrap();
    let manifest_at = argv
        .iter()
        .position(|a| a.ends_with(".jsonl"))
        .expect("a manifest argument");
    argv[manifest_at] = manifest.display().to_string();
    if let Some(o) = argv.iter().position(|a| a == "--out") {
        argv[o + 1] = dir.join("out").display().to_string();
    }
    let out = run(illume().args(&argv[1..]).env("JOB_COMPLETION_INDEX", "0"));
    assert_eq!(
        out.status.code(),
        Some(0),
        "{argv:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn the_slurm_recipe_runs_an_array_on_a_one_node_cluster() {
    if std::env::var("ILLUME_SLURM_TEST").ok().as_deref() != Some("1") {
        skip(
            "the Slurm recipe",
            "set ILLUME_SLURM_TEST=1 to run the Slurm array on a local one-node cluster (needs root and apt; tests/slurm/cluster.sh)",
        );
        return;
    }
    let script = repo().join("tests/slurm/cluster.sh");
    let cluster = repo().join("target/slurm-test");
    let (_, _, reference) = reference_run("slurm-ref");
    let dir = temp_dir("slurm-cluster");
    let manifest = write_manifest(&dir);
    let start = Command::new("bash")
        .arg(&script)
        .arg("start")
        .arg(&cluster)
        .output()
        .unwrap();
    if start.status.code() == Some(77) {
        skip(
            "the Slurm recipe",
            String::from_utf8_lossy(&start.stderr).trim(),
        );
        return;
    }
    // Stop the daemons whatever happens from here.
    struct Stop<'a>(&'a Path, &'a Path);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            let _ = Command::new("bash")
                .arg(self.0)
                .arg("stop")
                .arg(self.1)
                .status();
        }
    }
    let _stop = Stop(&script, &cluster);
    assert!(
        start.status.success(),
        "cluster.sh start failed:\n{}\n{}",
        String::from_utf8_lossy(&start.stdout),
        String::from_utf8_lossy(&start.stderr)
    );
    // Bounded twice: Slurm ends each task after 10 minutes (--time), and
    // `timeout` ends the waiting sbatch after 15 whatever the cluster does.
    let submit = Command::new("timeout")
        .args([
            "900",
            "sbatch",
            "--wait",
            "--time=10",
            "--array=0-3",
            "--chdir",
        ])
        .arg(&dir)
        .arg("--output")
        .arg(dir.join("slurm-%A_%a.log"))
        .arg(repo().join("deploy/slurm/illume-batch.sbatch"))
        .arg(&manifest)
        .arg(dir.join("out"))
        .env("ILLUME", env!("CARGO_BIN_EXE_illume"))
        .env("SLURM_CONF", cluster.join("slurm.conf"))
        .output()
        .unwrap();
    let logs: String = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".log"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
        .collect();
    assert!(
        submit.status.success(),
        "sbatch failed: {}\n{}\nlogs:\n{logs}",
        String::from_utf8_lossy(&submit.stdout),
        String::from_utf8_lossy(&submit.stderr)
    );
    assert_same_images(&dir, &reference, "sbatch --array=0-3");
    let shards: std::collections::BTreeSet<String> = report(&dir.join("out"))
        .iter()
        .map(|l| l["shard"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        shards.into_iter().collect::<Vec<_>>(),
        ["0/4", "1/4", "2/4", "3/4"],
        "four array tasks, each its own shard"
    );
}

/// A job that asks for term images (`"aovs"`) gets them from `illume batch`
/// as `illume render --aov` writes them: the same files beside the image,
/// byte for byte.
#[test]
fn batch_writes_a_scenes_term_images_as_render_does() {
    let dir = temp_dir("terms");
    let scene = dir.join("terms.toml");
    std::fs::write(
        &scene,
        "[image]\nwidth = 40\nheight = 30\n\
         [[lights]]\nposition = [2, 3, 4]\n[materials.m]\nkd = [0.8, 0.4, 0.2]\n\
         [[objects]]\nsphere = { center = [0, 0, 0], radius = 1 }\nmaterial = \"m\"\n",
    )
    .unwrap();
    let manifest = dir.join("jobs.jsonl");
    std::fs::write(
        &manifest,
        format!(
            r#"{{"scene": "{}", "output": "t.png", "aovs": ["diffuse", "depth"]}}"#,
            scene.display()
        ) + "\n",
    )
    .unwrap();
    let out = batch(&manifest, &dir.join("out"), &[]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference = dir.join("ref.png");
    let status = illume()
        .args(["render", "-q", "--aov", "diffuse,depth"])
        .arg(&scene)
        .arg("-o")
        .arg(&reference)
        .status()
        .unwrap();
    assert!(status.success());
    for (batch_file, render_file) in [
        ("t.png", "ref.png"),
        ("t.diffuse.png", "ref.diffuse.png"),
        ("t.depth.png", "ref.depth.png"),
    ] {
        let a = std::fs::read(dir.join("out").join(batch_file)).unwrap();
        let b = std::fs::read(dir.join(render_file)).unwrap();
        assert!(a == b, "{batch_file} differs from {render_file}");
    }
}
