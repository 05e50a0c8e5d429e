//! Polygons to triangles: a fan for convex polygons (the triangles illume has
//! always made, so existing images do not change), ear clipping for the rest.
//!
//! Ear clipping works in the plane of the polygon's Newell normal, the
//! best-fit plane of a polygon that is not exactly planar. A polygon that has
//! no usable plane (all corners on a line, or far from planar) or that ear
//! clipping cannot finish (it crosses itself) falls back to the fan: its
//! triangles are then no worse than before.

use glam::{Vec2, Vec3};

/// How far (relative to the polygon's size) a corner may lie off the
/// best-fit plane before the polygon counts as non-planar and is fanned.
const PLANARITY_TOLERANCE: f32 = 0.05;

/// Reusable buffers, so that triangulating millions of polygons allocates
/// nothing per polygon.
#[derive(Default)]
pub(crate) struct Scratch {
    flat: Vec<Vec2>,
    remaining: Vec<u32>,
}

/// The Newell normal of a closed polygon: twice its vector area, pointing to
/// the side from which the corners run counter-clockwise.
///
/// # Formula
///
/// ```text
/// N = Σ_i (p_i − c) × (p_{i+1} − c)      (c any point; here the first corner)
/// ```
pub(crate) fn newell_normal(points: &[Vec3]) -> Vec3 {
    let Some(&origin) = points.first() else {
        return Vec3::ZERO;
    };
    let mut n = Vec3::ZERO;
    for i in 1..points.len().saturating_sub(1) {
        n += (points[i] - origin).cross(points[i + 1] - origin);
    }
    n
}

/// Appends the triangles of the polygon with corners `points` to `out`, as
/// triples of corner numbers (0 to `points.len()` − 1), each wound like the
/// polygon.
///
/// # Guarantees
///
/// A convex polygon gives the fan `(0, k, k + 1)`; any polygon of n ≥ 3
/// corners gives n − 2 triangles that use every corner.
pub(crate) fn triangulate(points: &[Vec3], scratch: &mut Scratch, out: &mut Vec<[u32; 3]>) {
    let n = points.len();
    if n < 3 {
        return;
    }
    if n == 3 || !project(points, &mut scratch.flat) || is_convex(&scratch.flat) {
        fan(n, 0, out);
        return;
    }
    let before = out.len();
    if !clip_ears(&scratch.flat, &mut scratch.remaining, out) {
        out.truncate(before);
        fan(n, 0, out);
    }
}

fn fan(n: usize, first: u32, out: &mut Vec<[u32; 3]>) {
    for k in 1..n as u32 - 1 {
        out.push([first, first + k, first + k + 1]);
    }
}

/// Projects the polygon onto its best-fit plane, counter-clockwise seen from
/// its Newell normal. False if it has no usable plane.
fn project(points: &[Vec3], flat: &mut Vec<Vec2>) -> bool {
    let normal = newell_normal(points);
    let (min, max) = points.iter().fold((points[0], points[0]), |(lo, hi), &p| {
        (lo.min(p), hi.max(p))
    });
    let size = (max - min).max_element();
    let Some(n) = normal.try_normalize() else {
        return false;
    };
    // A polygon whose area is tiny for its size is (nearly) a line.
    if !size.is_finite() || size <= 0.0 || normal.length() < 1e-6 * size * size {
        return false;
    }
    let u = n.any_orthonormal_vector();
    let v = n.cross(u);
    let origin = points[0];
    flat.clear();
    let mut off_plane = 0.0f32;
    for &p in points {
        let d = p - origin;
        off_plane = off_plane.max(d.dot(n).abs());
        flat.push(Vec2::new(d.dot(u), d.dot(v)));
    }
    off_plane <= PLANARITY_TOLERANCE * size
}

/// `(b − a) × (c − a)`: positive for a left (counter-clockwise) turn.
fn cross(a: Vec2, b: Vec2, c: Vec2) -> f32 {
    (b - a).perp_dot(c - a)
}

/// Convex: no right turn, and the turns add up to one full circle (a
/// pentagram turns left everywhere, but twice round).
fn is_convex(flat: &[Vec2]) -> bool {
    let n = flat.len();
    let scale = flat
        .iter()
        .fold(0.0f32, |m, p| m.max((*p - flat[0]).length_squared()));
    let mut turning = 0.0f32;
    for i in 0..n {
        let a = flat[(i + n - 1) % n];
        let b = flat[i];
        let c = flat[(i + 1) % n];
        if cross(a, b, c) < -1e-6 * scale {
            return false;
        }
        let (d0, d1) = (b - a, c - b);
        if d0 != Vec2::ZERO && d1 != Vec2::ZERO {
            turning += d0.perp_dot(d1).atan2(d0.dot(d1));
        }
    }
    (turning - std::f32::consts::TAU).abs() < 0.1
}

/// Ear clipping, O(n²): repeatedly cuts off a corner whose triangle turns
/// left and holds no other corner. False if it gets stuck (a polygon that
/// crosses itself).
fn clip_ears(flat: &[Vec2], remaining: &mut Vec<u32>, out: &mut Vec<[u32; 3]>) -> bool {
    remaining.clear();
    remaining.extend(0..flat.len() as u32);
    let mut i = 0;
    let mut since_last_ear = 0;
    while remaining.len() > 3 {
        let m = remaining.len();
        let (ia, ib, ic) = (
            remaining[(i + m - 1) % m],
            remaining[i % m],
            remaining[(i + 1) % m],
        );
        if is_ear(flat, remaining, ia, ib, ic) {
            out.push([ia, ib, ic]);
            remaining.remove(i % m);
            since_last_ear = 0;
            // Step back so that the previous corner, whose neighbour changed, is tried again.
            i = (i + m - 2) % (m - 1);
        } else {
            i = (i + 1) % m;
            since_last_ear += 1;
            if since_last_ear > m {
                return false;
            }
        }
    }
    out.push([remaining[0], remaining[1], remaining[2]]);
    true
}

fn is_ear(flat: &[Vec2], remaining: &[u32], ia: u32, ib: u32, ic: u32) -> bool {
    let (a, b, c) = (flat[ia as usize], flat[ib as usize], flat[ic as usize]);
    if cross(a, b, c) <= 0.0 {
        return false;
    }
    remaining.iter().all(|&k| {
        let p = flat[k as usize];
        // A corner at the same place as one of the ear's (a polygon that
        // touches itself there) does not block it.
        k == ia || k == ib || k == ic || p == a || p == b || p == c || !inside(p, a, b, c)
    })
}

/// Inside or on the edge of the counter-clockwise triangle `a b c`.
fn inside(p: Vec2, a: Vec2, b: Vec2, c: Vec2) -> bool {
    cross(a, b, p) >= 0.0 && cross(b, c, p) >= 0.0 && cross(c, a, p) >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(points: &[Vec3]) -> Vec<[u32; 3]> {
        let mut out = Vec::new();
        triangulate(points, &mut Scratch::default(), &mut out);
        out
    }

    fn area(points: &[Vec3], tris: &[[u32; 3]]) -> f32 {
        tris.iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| points[i as usize]);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    /// A star of `tips` points, outer radius 1, inner `inner`, in a tilted plane.
    pub(crate) fn star(tips: usize, inner: f32) -> Vec<Vec3> {
        let frame = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.4, -0.7, 0.2);
        (0..2 * tips)
            .map(|k| {
                let angle = k as f32 * std::f32::consts::PI / tips as f32;
                let r = if k % 2 == 0 { 1.0 } else { inner };
                frame * Vec3::new(r * angle.cos(), r * angle.sin(), 0.0) + Vec3::splat(3.0)
            })
            .collect()
    }

    #[test]
    fn convex_polygons_keep_their_fan() {
        let hexagon: Vec<Vec3> = (0..6)
            .map(|k| {
                let a = k as f32 * std::f32::consts::TAU / 6.0;
                Vec3::new(a.cos(), a.sin(), 0.0)
            })
            .collect();
        assert_eq!(
            run(&hexagon),
            vec![[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]
        );
        // A square with a corner on one edge (collinear) is convex too.
        let square = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 0.5, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
        ];
        assert_eq!(run(&square), vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    }

    #[test]
    fn a_star_is_cut_into_unflipped_triangles_of_its_area() {
        let points = star(10, 0.4);
        let tris = run(&points);
        assert_eq!(tris.len(), points.len() - 2);
        let exact = 10.0 * 1.0 * 0.4 * (std::f32::consts::PI / 10.0).sin();
        assert!((area(&points, &tris) - exact).abs() < 1e-4 * exact);
        let n = newell_normal(&points);
        for t in &tris {
            let [a, b, c] = t.map(|i| points[i as usize]);
            assert!((b - a).cross(c - a).dot(n) > 0.0, "flipped triangle {t:?}");
        }
    }

    #[test]
    fn an_l_shape_has_no_triangle_outside_it() {
        // Concave at corner 3; the fan from corner 0 would cover the notch.
        let l = [
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        ];
        let tris = run(&l);
        assert_eq!(tris.len(), 4);
        assert!((area(&l, &tris) - 3.0).abs() < 1e-5);
        // Clockwise input: the triangles are clockwise too.
        let reversed: Vec<Vec3> = l.iter().rev().copied().collect();
        let tris = run(&reversed);
        assert!((area(&reversed, &tris) - 3.0).abs() < 1e-5);
        for t in &tris {
            let [a, b, c] = t.map(|i| reversed[i as usize]);
            assert!((b - a).cross(c - a).z < 0.0);
        }
    }

    #[test]
    fn degenerate_and_self_crossing_polygons_fall_back_to_the_fan() {
        let line = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
        ];
        assert_eq!(run(&line), vec![[0, 1, 2], [0, 2, 3]]);
        let bow_tie = [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::X, Vec3::Y];
        assert_eq!(run(&bow_tie).len(), 2);
        let twisted = [
            Vec3::ZERO,
            Vec3::X,
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.5, 0.2, -1.0),
            Vec3::Y,
        ];
        assert_eq!(run(&twisted), vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
        assert!(run(&[Vec3::ZERO, Vec3::X]).is_empty());
    }
}
