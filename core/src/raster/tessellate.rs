//! Spheres and infinite planes as triangle meshes for the rasterizer.
//!
//! A sphere is cut finely enough for its projected size: the chord error of
//! the silhouette stays under a twentieth of a pixel, so that the rasterizer
//! and the ray tracer (which intersects the exact sphere) agree on
//! silhouettes. A plane becomes a grid centred under the eye that reaches past
//! the far plane, so the clipper cuts it to the view volume and a floor
//! reaches the horizon; its cells grow quadratically away from the eye, small
//! where Gouraud shading can see them. The whole plane is one polygon: flat
//! shading gives it one intensity, evaluated at the point under the eye.

use crate::scene::Mesh;
use crate::scene::View;
use glam::Vec3;
use std::f32::consts::PI;

/// The largest silhouette error, in pixels, that sphere tessellation allows.
const SILHOUETTE_TOLERANCE_PX: f32 = 0.05;

/// Cells along each side of a plane's grid.
const PLANE_CELLS: u32 = 64;

/// The number of slices (around the axis) for a sphere of `radius` at `center`.
pub fn sphere_slices(center: Vec3, radius: f32, view: &View) -> u32 {
    let radius_px = radius * view.pixels_per_unit(view.depth(center) - radius);
    // A chord of angle 2π/slices deviates r·(1 − cos(π/slices)) from the circle.
    let c = 1.0 - SILHOUETTE_TOLERANCE_PX / radius_px.max(1.0);
    let slices = if c <= 0.0 {
        12.0
    } else {
        (PI / c.acos()).ceil()
    };
    (slices as u32).clamp(12, 1024)
}

/// The most triangles all spheres of a view are tessellated into together:
/// about 2 million (some 150 MiB of meshes, clip positions and bins).
pub const SPHERE_TRIANGLE_BUDGET: u64 = 2_000_000;

/// The triangles of a sphere of `slices` ([`Mesh::uv_sphere`]: `slices / 2`
/// stacks of `slices` quads, triangles at the poles).
pub fn sphere_triangles(slices: u32) -> u64 {
    let stacks = (slices / 2).max(6) as u64;
    2 * slices as u64 * (stacks - 1)
}

/// One budget for the whole view: when the spheres' own slice counts
/// ([`sphere_slices`], by projected size) would exceed
/// [`SPHERE_TRIANGLE_BUDGET`] together, every sphere is coarsened by the same
/// factor (never below 12 slices), so many overlapping spheres cannot
/// exhaust memory, and large ones stay finer than small ones.
pub fn fit_sphere_budget(slices: &mut [u32]) {
    let total: u64 = slices.iter().map(|&s| sphere_triangles(s)).sum();
    if total <= SPHERE_TRIANGLE_BUDGET {
        return;
    }
    let scale = (SPHERE_TRIANGLE_BUDGET as f64 / total as f64).sqrt();
    for s in slices.iter_mut() {
        *s = ((*s as f64 * scale).floor() as u32).max(12);
    }
}

/// The triangles of a plane's grid ([`plane`]).
pub const PLANE_TRIANGLES: u64 = 2 * PLANE_CELLS as u64 * PLANE_CELLS as u64;

/// The sphere's tessellation: a [`Mesh::uv_sphere`] whose vertices lie
/// slightly outside the sphere, by the factor that gives a regular
/// `slices`-gon the area of its circle, so that the tessellated silhouette
/// neither shrinks nor grows the sphere on average.
pub fn sphere(center: Vec3, radius: f32, slices: u32) -> Mesh {
    let step = 2.0 * PI / slices as f32;
    Mesh::uv_sphere(center, radius * (step / step.sin()).sqrt(), slices)
}

/// How far from the eye's foot a plane's grid reaches: past the far plane
/// (so clipping cuts it to the view volume), but no farther than where the
/// rest of the plane lies within a twentieth of a pixel of the horizon.
///
/// # Why
/// With a far plane of 10⁹ or more, a grid reaching 2·far has cells of
/// millions of units and clip coordinates beyond f32's precision, and whole
/// regions went missing. Beyond a distance D the plane at height h under the
/// eye is seen less than h/D radians below the horizon; with the view's
/// pixels per radian P, D = 20·h·P leaves out less than 1/20 pixel, whatever
/// `far` is.
pub fn plane_reach(point: Vec3, normal: Vec3, view: &View) -> f32 {
    let full = 2.0 * view.far;
    if view.is_orthographic() {
        return full;
    }
    let height = (view.eye - point).dot(normal).abs();
    // Pixels per radian at the view's edge (the corner of the image sees the
    // most pixels per radian: 1 + tan² of its half-diagonal).
    let centre = view.pixels_per_unit(1.0);
    let half_diagonal = (view.width.hypot(view.height) * 0.5) / centre;
    let per_radian = centre * (1.0 + half_diagonal * half_diagonal);
    let horizon =
        (height.max(view.near) * per_radian / SILHOUETTE_TOLERANCE_PX).max(4.0 * view.near);
    full.min(horizon)
}

/// A square grid on the plane through `point` with unit `normal`, centred at
/// the eye's foot, reaching `reach` from it, with cell edges at
/// `±reach·(k/half)²` (the nearest cells are `reach/half²` wide).
pub fn plane(point: Vec3, normal: Vec3, eye: Vec3, reach: f32) -> Mesh {
    let (u, v) = normal.any_orthonormal_pair();
    let foot = eye - normal * (eye - point).dot(normal);
    let mut mesh = Mesh::default();
    let n = PLANE_CELLS;
    let coordinate = |i: u32| {
        let k = i as f32 / n as f32 * 2.0 - 1.0;
        k * k.abs() * reach
    };
    for i in 0..=n {
        for j in 0..=n {
            mesh.positions
                .push(foot + coordinate(i) * u + coordinate(j) * v);
            mesh.normals.push(normal);
        }
    }
    for i in 0..n {
        for j in 0..n {
            let a = i * (n + 1) + j;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            mesh.triangles.push([a, c, b]);
            mesh.triangles.push([b, c, d]);
        }
    }
    mesh.polygons = vec![0; mesh.triangles.len()];
    mesh.orient_outwards(|_| normal);
    mesh
}

#[cfg(test)]
mod budget_tests {
    use super::*;

    #[test]
    fn many_spheres_share_one_budget() {
        // A few spheres keep their own counts.
        let mut few = vec![100, 200];
        fit_sphere_budget(&mut few);
        assert_eq!(few, vec![100, 200]);
        // A thousand large ones are coarsened together, in proportion.
        let mut many = vec![1024u32; 999];
        many.push(512);
        fit_sphere_budget(&mut many);
        let total: u64 = many.iter().map(|&s| sphere_triangles(s)).sum();
        assert!(total <= SPHERE_TRIANGLE_BUDGET, "{total}");
        assert!(many[0] >= 2 * many[999] - 1 && many[999] >= 12, "{many:?}");
        assert_eq!(sphere_triangles(12), 2 * 12 * 5);
        assert_eq!(
            sphere_triangles(64) as usize,
            sphere(Vec3::ZERO, 1.0, 64).triangles.len()
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_faces_outwards_and_is_closed() {
        let c = Vec3::new(1.0, 2.0, 3.0);
        let m = sphere(c, 2.0, 24);
        for t in 0..m.triangles.len() {
            let [a, b, d] = m.triangle_positions(t);
            let n = (b - a).cross(d - a);
            assert!(n.length() > 0.0);
            assert!(n.dot((a + b + d) / 3.0 - c) > 0.0);
        }
        // Euler characteristic of a closed surface: V − E + F = 2 over unique positions
        // is awkward with seams, so check area instead: close to 4πr².
        let area: f32 = (0..m.triangles.len())
            .map(|t| {
                let [a, b, d] = m.triangle_positions(t);
                0.5 * (b - a).cross(d - a).length()
            })
            .sum();
        assert!((area / (4.0 * PI * 4.0) - 1.0).abs() < 0.03, "{area}");
    }

    #[test]
    fn plane_grid_faces_its_normal() {
        let m = plane(Vec3::ZERO, Vec3::Y, Vec3::new(3.0, 2.0, 1.0), 10.0);
        for t in 0..m.triangles.len() {
            let [a, b, c] = m.triangle_positions(t);
            assert!((b - a).cross(c - a).y > 0.0);
            assert!(a.y.abs() < 1e-6);
        }
    }
}
