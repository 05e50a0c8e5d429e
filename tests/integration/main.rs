//! The integration tests: one binary, one module per area.

mod agreement;
mod analytic;
mod cli;
mod gallery;
mod golden;
mod models;
mod plot;
mod properties;
mod scenes;
mod trace;

use glam::Vec3;
use illume::film::{Film, NoProgress, encode};
use illume::scene::{Backend, Encoding, Mesh, MeshBuilder, Object, Scene, Shape};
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

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `../shared/data/models`, or `None` (with a message) when it is absent.
pub fn shared_models() -> Option<PathBuf> {
    let dir = repo().join("../shared/data/models");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "skipped: ../shared/data/models is absent (this test needs the shared test models)"
        );
        None
    }
}

/// A UV sphere mesh with `slices` around y, built through the mesh builder
/// (normals computed, smooth).
pub fn uv_sphere(center: Vec3, radius: f32, slices: u32) -> Mesh {
    let stacks = slices / 2;
    let mut b = MeshBuilder::new();
    b.positions.push(center + Vec3::Y * radius);
    for i in 1..stacks {
        let theta = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let phi = std::f32::consts::TAU * j as f32 / slices as f32;
            b.positions.push(
                center
                    + radius
                        * Vec3::new(
                            theta.sin() * phi.cos(),
                            theta.cos(),
                            -theta.sin() * phi.sin(),
                        ),
            );
        }
    }
    let south = b.positions.len() as u32;
    b.positions.push(center - Vec3::Y * radius);
    let ring = |i: u32, j: u32| 1 + (i - 1) * slices + j % slices;
    for j in 0..slices {
        b.add_polygon([(0, None), (ring(1, j), None), (ring(1, j + 1), None)], 0);
        b.add_polygon(
            [
                (south, None),
                (ring(stacks - 1, j + 1), None),
                (ring(stacks - 1, j), None),
            ],
            0,
        );
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            b.add_polygon(
                [
                    (ring(i, j), None),
                    (ring(i + 1, j), None),
                    (ring(i + 1, j + 1), None),
                    (ring(i, j + 1), None),
                ],
                0,
            );
        }
    }
    let (mesh, _) = b.build(90.0);
    // Make the winding face outwards whatever the parametrisation's orientation.
    let mut mesh = mesh;
    for t in 0..mesh.triangles.len() {
        let [a, bb, c] = mesh.triangle_positions(t);
        if (bb - a).cross(c - a).dot((a + bb + c) / 3.0 - center) < 0.0 {
            mesh.triangles[t].swap(1, 2);
        }
    }
    mesh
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
        shape: Shape::Mesh(mesh),
        material: id,
    });
}
