//! Files as other tools write them (`tests/assets/wild/`, one per class of
//! SPEC §6): illume reads what tinyobjloader reads — compared here with the
//! `tobj` crate, an independent reader in its spirit — repairs with the
//! warnings listed for each file, refuses what cannot be drawn, and under
//! `--strict` turns the first warning into an error at the same line.

use super::{illume_command, repo, temp_dir_in};
use illume::io::{Warning, Warnings, load_mesh};
use std::path::{Path, PathBuf};

fn wild(name: &str) -> PathBuf {
    repo().join("tests/assets/wild").join(name)
}

/// A file of the corpus, the warnings illume gives for it (kind, line, further
/// occurrences), and whether tobj reads it the same way (where it does not,
/// the reason).
struct Case {
    file: &'static str,
    warnings: &'static [(&'static str, usize, usize)],
    triangles: usize,
    tobj: Result<(), &'static str>,
}

const CASES: &[Case] = &[
    Case {
        file: "obj/cornell-light.obj",
        warnings: &[("mtl-value-out-of-range", 7, 3)],
        triangles: 4,
        tobj: Ok(()),
    },
    Case {
        file: "obj/missing-texture.obj",
        warnings: &[("mtl-missing-texture", 3, 0)],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/texture-options.obj",
        warnings: &[("mtl-unknown-texture-option", 4, 0)],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/mtllib-several.obj",
        warnings: &[],
        triangles: 3,
        tobj: Err("tobj reads `mtllib` as one file name"),
    },
    Case {
        file: "obj/missing-mtl.obj",
        warnings: &[("obj-missing-mtl", 1, 0), ("obj-undefined-material", 7, 0)],
        triangles: 2,
        tobj: Err("tobj reads `mtllib` as one file name"),
    },
    Case {
        file: "obj/indices-without-vn-vt.obj",
        warnings: &[
            ("obj-bad-texcoord-index", 6, 5),
            ("obj-bad-normal-index", 6, 5),
        ],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/lines-points-free-form.obj",
        warnings: &[("obj-lines-points", 5, 3), ("obj-free-form", 9, 4)],
        triangles: 1,
        tobj: Err("tobj reads `l 1 2 3` as a triangle; tinyobjloader and Blender read a polyline"),
    },
    Case {
        file: "obj/crease-tags.obj",
        warnings: &[],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/vertex-w.obj",
        warnings: &[],
        triangles: 2,
        tobj: Err("tobj divides by w; tinyobjloader and Blender leave x, y, z as written"),
    },
    Case {
        file: "obj/smoothing-groups.obj",
        warnings: &[],
        triangles: 12,
        tobj: Ok(()),
    },
    Case {
        file: "obj/usemtl-before-o.obj",
        warnings: &[],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/whitespace.obj",
        warnings: &[],
        triangles: 1,
        tobj: Ok(()),
    },
    Case {
        file: "obj/pbr-mtl.obj",
        warnings: &[],
        triangles: 1,
        tobj: Ok(()),
    },
    Case {
        file: "obj/undefined-material.obj",
        warnings: &[("obj-undefined-material", 7, 0)],
        triangles: 2,
        tobj: Ok(()),
    },
    Case {
        file: "obj/short-faces.obj",
        warnings: &[("obj-short-face", 4, 1)],
        triangles: 1,
        tobj: Ok(()),
    },
    Case {
        file: "obj/colours-odd.obj",
        warnings: &[("obj-bad-vertex-colour", 2, 1)],
        triangles: 1,
        tobj: Err("tobj refuses it (\"face vertex color index out of bounds\")"),
    },
    Case {
        file: "obj/nonfinite-unused.obj",
        warnings: &[],
        triangles: 1,
        tobj: Ok(()),
    },
    Case {
        file: "ply/face-first.ply",
        warnings: &[],
        triangles: 2,
        tobj: Err("not an OBJ file"),
    },
];

/// The refused files and a part of their message.
const REFUSED: &[(&str, usize, &str)] = &[
    (
        "obj/refused-index-zero.obj",
        4,
        "vertex index 0 is out of range",
    ),
    (
        "obj/refused-index-past-end.obj",
        4,
        "vertex index 4 is out of range",
    ),
    (
        "obj/refused-index-before-first.obj",
        4,
        "vertex index -4 is out of range",
    ),
    ("obj/refused-nonfinite-used.obj", 5, "not a finite point"),
    ("obj/refused-no-faces.obj", 0, "no faces"),
];

fn loaded(path: &Path) -> (Vec<illume::io::MeshPart>, Vec<Warning>) {
    let w = Warnings::new();
    let parts = load_mesh(path, 60.0, true, &w).unwrap_or_else(|e| panic!("{e}"));
    (parts, w.take())
}

/// Every triangle as its three corner positions, in a canonical order (the
/// order of corners and of triangles is each reader's own).
fn triangle_set(triangles: impl Iterator<Item = [[f32; 3]; 3]>) -> Vec<[[u32; 3]; 3]> {
    let mut out: Vec<[[u32; 3]; 3]> = triangles
        .map(|t| {
            let mut t = t.map(|p| p.map(f32::to_bits));
            t.sort();
            t
        })
        .collect();
    out.sort();
    out
}

#[test]
fn the_corpus_loads_with_exactly_its_warnings() {
    for case in CASES {
        let (parts, said) = loaded(&wild(case.file));
        let triangles: usize = parts.iter().map(|p| p.mesh.triangles.len()).sum();
        assert_eq!(triangles, case.triangles, "{}", case.file);
        let got: Vec<(&str, usize, usize)> = said
            .iter()
            .map(|w| (w.kind, w.line.unwrap_or(0), w.more))
            .collect();
        assert_eq!(got, case.warnings, "{}: {said:#?}", case.file);
        for part in &parts {
            let m = &part.mesh;
            assert!(m.positions.iter().all(|p| p.is_finite()), "{}", case.file);
            assert!(
                m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4),
                "{}: normals are unit length",
                case.file
            );
        }
    }
}

#[test]
fn tobj_reads_the_same_triangles_and_materials() {
    let options = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut compared = 0;
    for case in CASES.iter().filter(|c| c.tobj.is_ok()) {
        let path = wild(case.file);
        let (models, materials) =
            tobj::load_obj(&path, &options).unwrap_or_else(|e| panic!("tobj, {}: {e}", case.file));
        let theirs = triangle_set(models.iter().flat_map(|m| {
            let p = &m.mesh.positions;
            let at = |i: u32| {
                [
                    p[3 * i as usize],
                    p[3 * i as usize + 1],
                    p[3 * i as usize + 2],
                ]
            };
            m.mesh
                .indices
                .chunks_exact(3)
                .map(move |t| [at(t[0]), at(t[1]), at(t[2])])
        }));
        let (parts, _) = loaded(&path);
        let ours = triangle_set(parts.iter().flat_map(|part| {
            let m = &part.mesh;
            m.triangles
                .iter()
                .map(|t| t.map(|i| m.positions[i as usize].to_array()))
        }));
        assert_eq!(
            ours, theirs,
            "{}: the triangles differ from tobj's",
            case.file
        );
        // The materials tobj found: illume's coefficients are tobj's, clamped to [0, 1].
        let materials = materials.unwrap_or_default();
        for part in &parts {
            let Some(ours) = &part.material else { continue };
            let Some(theirs) = materials.iter().find(|m| m.name == ours.name) else {
                continue;
            };
            let clamp = |c: Option<[f32; 3]>| c.map(|c| c.map(|v| v.clamp(0.0, 1.0)));
            for (what, o, t) in [
                ("Ka", ours.ka, clamp(theirs.ambient)),
                ("Kd", ours.kd, clamp(theirs.diffuse)),
                ("Ks", ours.ks, clamp(theirs.specular)),
            ] {
                if let Some(t) = t {
                    assert_eq!(o.to_array(), t, "{}: {} {what}", case.file, ours.name);
                }
            }
            if let Some(n) = theirs.shininess {
                assert_eq!(
                    ours.shininess,
                    n.max(0.0),
                    "{}: {} Ns",
                    case.file,
                    ours.name
                );
            }
            compared += 1;
        }
    }
    assert!(compared >= 5, "only {compared} materials compared");
}

#[test]
fn values_the_corpus_repairs_are_what_the_warnings_say() {
    let (parts, _) = loaded(&wild("obj/cornell-light.obj"));
    let light = parts.iter().find(|p| p.name == "light").unwrap();
    let m = light.material.as_ref().unwrap();
    assert_eq!(m.ka.to_array(), [1.0; 3]);
    assert_eq!(m.kd.to_array(), [1.0; 3]);
    assert_eq!(m.ks.to_array(), [0.0; 3]);
    assert_eq!(m.shininess, 0.0);
    // The texture whose file is missing: the material's colour alone.
    let (parts, _) = loaded(&wild("obj/missing-texture.obj"));
    let m = parts[0].material.as_ref().unwrap();
    assert!(m.maps.diffuse.is_none());
    assert_eq!(m.kd.to_array(), [0.6, 0.4, 0.2]);
    // The other tools' options are read; -s 2 2 still scales the coordinates.
    let (parts, _) = loaded(&wild("obj/texture-options.obj"));
    let m = parts[0].material.as_ref().unwrap();
    let map = m.maps.diffuse.as_ref().unwrap();
    assert_eq!(map.transform.map(|t| t.0.to_array()), Some([2.0, 2.0]));
    assert!(
        m.maps.ambient.is_some(),
        "the map with an unknown option is kept"
    );
    // Several MTL files on one line, names with spaces escaped or not.
    let (parts, _) = loaded(&wild("obj/mtllib-several.obj"));
    let kd: Vec<[f32; 3]> = parts
        .iter()
        .map(|p| p.material.as_ref().unwrap().kd.to_array())
        .collect();
    assert_eq!(kd, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
    // A missing MTL file: the materials of the others still load.
    let (parts, _) = loaded(&wild("obj/missing-mtl.obj"));
    assert_eq!(
        parts[0].material.as_ref().unwrap().kd.to_array(),
        [1.0, 0.0, 0.0]
    );
    assert!(parts[1].material.is_none());
    // Smoothing groups: `s off` and `s 0` flat, `s 1` and `s on` smooth
    // (Blender's reading); the cube's flat faces keep their own vertices.
    let (parts, _) = loaded(&wild("obj/smoothing-groups.obj"));
    assert_eq!(parts[0].mesh.triangles.len(), 12);
    // Odd vertex colours: the bad ones are white.
    let (parts, _) = loaded(&wild("obj/colours-odd.obj"));
    let m = &parts[0].mesh;
    let colour_at = |x: f32, y: f32| {
        let i = m
            .positions
            .iter()
            .position(|p| p.x == x && p.y == y)
            .unwrap();
        m.colors[i].to_array()
    };
    assert_eq!(colour_at(0.0, 0.0), [1.0, 0.0, 0.0]);
    assert_eq!(colour_at(1.0, 0.0), [1.0; 3]);
    assert_eq!(colour_at(0.0, 1.0), [1.0; 3]);
}

fn run(args: &[&str]) -> (i32, String) {
    let out = illume_command().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn the_binary_renders_warns_and_is_strict_when_asked() {
    let dir = temp_dir_in("wild", "binary");
    let png = dir.join("out.png");
    let png = png.to_str().unwrap();
    let size = ["--width", "48", "--height", "32"];
    for case in CASES {
        let path = wild(case.file);
        let file = path.to_str().unwrap();
        let (code, stderr) = run(&[&["render", file, "-o", png, "-q"], &size[..]].concat());
        assert_eq!(code, 0, "{}: {stderr}", case.file);
        for (kind, line, _) in case.warnings {
            let _ = kind;
            assert!(
                stderr
                    .lines()
                    .any(|l| l.starts_with("warning: ") && l.contains(&format!(":{line}: "))),
                "{}: no warning at line {line} in:\n{stderr}",
                case.file
            );
        }
        let warnings = stderr
            .lines()
            .filter(|l| l.starts_with("warning: "))
            .count();
        assert_eq!(warnings, case.warnings.len(), "{}:\n{stderr}", case.file);
        // The image shows the mesh: not every pixel is the background.
        let (_, _, rgb) = illume::io::read_png(Path::new(png)).unwrap();
        assert!(
            rgb.chunks(3).any(|p| p != &rgb[..3]),
            "{}: nothing drawn",
            case.file
        );

        // --strict: the first warning is the error, exit 2, no image.
        let strict_png = dir.join("strict.png");
        let (code, stderr) = run(&[
            "--strict",
            "render",
            file,
            "-o",
            strict_png.to_str().unwrap(),
        ]);
        match case.warnings.iter().min_by_key(|w| w.1) {
            None => {
                assert_eq!(code, 0, "{}: {stderr}", case.file);
                std::fs::remove_file(&strict_png).unwrap();
            }
            Some((_, line, _)) => {
                assert_eq!(code, 2, "{}: {stderr}", case.file);
                assert!(stderr.starts_with("error: "), "{stderr}");
                assert!(
                    stderr.contains(&format!(":{line}: ")),
                    "{}: {stderr}",
                    case.file
                );
                assert!(stderr.contains("--strict"), "{stderr}");
                assert!(
                    !strict_png.exists(),
                    "{}: --strict left an image",
                    case.file
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn warnings_are_json_with_json_errors_and_quiet_does_not_hide_them() {
    let dir = temp_dir_in("wild", "json");
    let out = dir.join("o.png");
    let file = wild("obj/cornell-light.obj");
    let (code, stderr) = run(&[
        "--json-errors",
        "render",
        file.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "-q",
        "--width",
        "32",
        "--height",
        "24",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let objects: Vec<serde_json::Value> = stderr
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    assert_eq!(objects.len(), 1, "{stderr}");
    let w = &objects[0];
    assert_eq!(w["level"], "warning");
    assert_eq!(w["kind"], "mtl-value-out-of-range");
    assert_eq!(w["line"], 7);
    assert_eq!(w["more"], 3);
    assert!(w["file"].as_str().unwrap().ends_with("cornell-light.mtl"));
    assert!(w["action"].as_str().unwrap().contains("clamped"));
    // explain reads the same files and says the same.
    let (code, stderr) = run(&[
        "explain",
        file.to_str().unwrap(),
        "--pixel",
        "3,3",
        "--width",
        "8",
        "--height",
        "8",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stderr.contains("warning: ") && stderr.contains("cornell-light.mtl:7: Ka 20 20 20"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn what_cannot_be_drawn_is_refused_with_its_line() {
    let dir = temp_dir_in("wild", "refused");
    let out = dir.join("o.png");
    for (file, line, needle) in REFUSED {
        let path = wild(file);
        let (code, stderr) = run(&[
            "render",
            path.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code, 2, "{file}: {stderr}");
        assert!(stderr.contains(needle), "{file}: {stderr}");
        if *line > 0 {
            assert!(
                stderr.contains(&format!("{file}:{line}: ")),
                "{file}: {stderr}"
            );
        }
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_file_stays_strict_while_its_meshes_are_repaired() {
    let dir = temp_dir_in("wild", "scene");
    let mesh = wild("obj/cornell-light.obj");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        format!("[[objects]]\nmesh = \"{}\"\n", mesh.display()),
    )
    .unwrap();
    let out = dir.join("o.png");
    let (code, stderr) = run(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--width",
        "16",
        "--height",
        "16",
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.contains("cornell-light.mtl:7:"), "{stderr}");
    // The scene's own value out of range is still an error, with its line.
    std::fs::write(
        &scene,
        format!(
            "[materials.m]\nkd = 1.5\n[[objects]]\nmesh = \"{}\"\nmaterial = \"m\"\n",
            mesh.display()
        ),
    )
    .unwrap();
    let (code, stderr) = run(&[
        "render",
        scene.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{stderr}");
    assert!(stderr.contains("s.toml:2"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
