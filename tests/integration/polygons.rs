//! Concave polygons (SPEC §3): triangulated by ear clipping, so that a star
//! covers exactly the star in both backends, with no triangle flipped.

use super::*;

/// A star of `tips` points, outer radius 1, inner `inner`, counter-clockwise
/// in the z = 0 plane.
fn star(tips: usize, inner: f32) -> Vec<Vec3> {
    (0..2 * tips)
        .map(|k| {
            let angle = k as f32 * std::f32::consts::PI / tips as f32;
            let r = if k % 2 == 0 { 1.0 } else { inner };
            Vec3::new(r * angle.cos(), r * angle.sin(), 0.0)
        })
        .collect()
}

#[test]
fn a_twenty_corner_star_covers_its_area_in_both_backends() {
    let (tips, inner) = (10, 0.4);
    let points = star(tips, inner);
    let mut b = MeshBuilder::new();
    b.positions = points.clone();
    b.add_polygon((0..points.len() as u32).map(|i| (i, None)), 0);
    let mesh = b.build(60.0).0;
    assert_eq!(mesh.triangles.len(), points.len() - 2);
    for t in 0..mesh.triangles.len() {
        let [p0, p1, p2] = mesh.triangle_positions(t);
        assert!(
            (p1 - p0).cross(p2 - p0).z > 0.0,
            "triangle {t} is flipped against the polygon's normal (+z)"
        );
    }

    let (size, view_height) = (200u32, 2.2f32);
    let text = format!(
        "[image]\nwidth = {size}\nheight = {size}\n[camera]\neye = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\
         projection = \"orthographic\"\nview_height = {view_height}\n[materials.white]\nkd = 1.0\nunlit = true\n"
    );
    let mut s = scene(&text);
    add_mesh(&mut s, mesh, "white");
    let pixel = view_height / size as f32;
    let exact_area = tips as f32 * inner * (std::f32::consts::PI / tips as f32).sin();
    let expected = exact_area / (pixel * pixel);
    let perimeter: f32 = (0..points.len())
        .map(|k| points[k].distance(points[(k + 1) % points.len()]))
        .sum();
    let edge_pixels = perimeter / pixel;
    for backend in [Backend::Raster, Backend::Trace] {
        let film = render(&s, backend);
        let covered = film.pixels.iter().filter(|p| p.x > 0.5).count() as f32;
        assert!(
            (covered - expected).abs() < 0.5 * edge_pixels,
            "{backend:?}: {covered} pixels covered, the star has {expected:.0} (± {:.0} at the edges)",
            0.5 * edge_pixels
        );
    }
}
