//! The integration tests: one binary, one module per area.

mod agreement;
mod analytic;
mod aov;
mod batch;
mod cli;
mod explain;
mod fit;
mod fuzz_crashers;
mod gallery;
mod gltf;
mod golden;
mod lights;
mod memory;
mod models;
mod plot;
mod polygons;
mod properties;
mod python;
mod scenes;
mod serve;
mod textures;
mod trace;
mod wild;
mod wild_gltf;

use glam::Vec3;
use illume::NoProgress;
use illume::film::{Encoding, Film, encode};
use illume::scene::{Backend, Mesh, MeshBuilder, Object, Scene, Shape};
use std::path::{Path, PathBuf};

/// A scene from TOML text (mesh paths relative to the repository's `scenes/`).
pub fn scene(text: &str) -> Scene {
    illume::io::parse_scene(text, Path::new("test.toml"), Some(&repo().join("scenes")))
        .unwrap_or_else(|e| panic!("test scene does not parse: {e}"))
}

/// Renders with the given backend.
pub fn render(scene: &Scene, backend: Backend) -> Film {
    let mut s = scene.clone();
    s.render.backend = backend;
    illume::render(&s, &NoProgress).film
}

/// The 8-bit pixel the direct mapping writes.
pub fn pixel8(film: &Film, x: u32, y: u32) -> [u8; 3] {
    film.get(x, y)
        .to_array()
        .map(|c| encode(c, Encoding::Linear))
}

/// The 8-bit code of an expected linear value.
pub fn code(v: Vec3) -> [u8; 3] {
    v.to_array().map(|c| encode(c, Encoding::Linear))
}

/// Asserts two 8-bit pixels agree within `tol` per channel.
pub fn assert_close8(actual: [u8; 3], expected: [u8; 3], tol: u8, what: &str) {
    for c in 0..3 {
        assert!(
            actual[c].abs_diff(expected[c]) <= tol,
            "{what}: pixel {actual:?}, expected {expected:?} (tolerance {tol})"
        );
    }
}

/// PSNR in dB between two films after 8-bit encoding.
pub fn psnr(a: &Film, b: &Film) -> f64 {
    a.psnr(b)
}

/// A fresh, empty folder for one test (`area` and `name` keep tests apart).
pub fn temp_dir_in(area: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("illume-{area}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The `illume` binary built for these tests.
pub fn illume_command() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_illume"))
}

/// `sh -c 'ulimit -v KB && exec illume ARGS'` in `dir`.
pub fn under_ulimit(dir: &Path, kb: u64, args: &str) -> std::process::Output {
    std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {kb} && exec \"$0\" {args}"))
        .arg(env!("CARGO_BIN_EXE_illume"))
        .current_dir(dir)
        .output()
        .unwrap()
}

/// The repository root (the command line's crate is `cli/` in it).
pub fn repo() -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// `../shared/data/models`, or `None` when it is absent: the test then skips
/// ([`skip`]). In CI (`CI` set), where `../shared` is always laid beside the
/// clone, its absence is a failure rather than a skip.
pub fn shared_models() -> Option<PathBuf> {
    let dir = repo().join("../shared/data/models");
    if dir.is_dir() {
        return Some(dir);
    }
    skip(
        "the shared test models",
        "../shared/data/models is absent (a clone without ../shared)",
    );
    None
}

/// The tests that skipped, for the count printed after the harness's summary.
static SKIPPED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// Says that a test cannot run here and returns, for the caller to return.
/// In CI (`CI` set) that is a failure: everything a test needs is installed
/// by `.ci/run`, so a missing browser, Slurm or `../shared` must not turn
/// into a green run. Elsewhere the skip is written to the terminal at once
/// (stderr itself, which the harness does not capture) and counted in a
/// `N skipped` line after the harness's summary.
pub fn skip(what: &str, why: &str) {
    assert!(
        std::env::var_os("CI").is_none(),
        "{what} cannot run: {why} (in CI every test must run; .ci/run installs what they need)"
    );
    skip_where_machine_lacks(what, why);
}

/// Like [`skip`], but also in CI only a visible, counted skip: for what a
/// machine may rightly lack (the permission to make a memory cgroup), where
/// the same code is tested by other means too. Use [`skip`] for anything
/// `.ci/run` installs.
pub fn skip_where_machine_lacks(what: &str, why: &str) {
    use std::io::Write as _;
    let _ = writeln!(std::io::stderr(), "skipped: {what}: {why}");
    let mut list = SKIPPED.lock().unwrap_or_else(|e| e.into_inner());
    if list.is_empty() {
        // SAFETY: registers a plain function with the C library, once.
        unsafe {
            libc::atexit(print_skipped);
        }
    }
    list.push(format!("{what} ({why})"));
}

/// After the harness's `test result:` line: how many tests skipped, and why.
extern "C" fn print_skipped() {
    let list = SKIPPED.lock().unwrap_or_else(|e| e.into_inner());
    use std::io::Write as _;
    let mut err = std::io::stderr();
    let _ = writeln!(err, "\nintegration: {} skipped", list.len());
    for s in list.iter() {
        let _ = writeln!(err, "  skipped: {s}");
    }
}

/// A UV sphere mesh with `slices` around y (the one builder, exact normals).
pub fn uv_sphere(center: Vec3, radius: f32, slices: u32) -> Mesh {
    Mesh::uv_sphere(center, radius, slices)
}

/// Adds a mesh object with the named material.
pub fn add_mesh(scene: &mut Scene, mesh: Mesh, material: &str) {
    let id = scene
        .materials
        .iter()
        .position(|m| m.name == material)
        .expect("material exists") as u32;
    scene.objects.push(Object {
        name: "test mesh".into(),
        shape: Shape::Mesh(mesh.into()),
        material: id,
    });
}
