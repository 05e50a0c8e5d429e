//! Geometry and colour primitives shared by every module: [`Rgb`], [`Ray`],
//! [`Aabb`], [`Frame`] and the affine [`Transform`] of scene objects.
//!
//! This module depends only on glam. It knows nothing about scenes or pixels.
//!
//! # Coordinate spaces
//!
//! - **World**: right-handed, y is up. Scene files are written in it.
//! - **Camera**: the eye at the origin looking down −z, y up, x right
//!   (`camera_from_world` is glam's right-handed `look_at_mat4`).
//! - **Clip**: `clip_from_camera` is glam's right-handed, Direct3D-style
//!   `perspective` or `orthographic`, so clip z runs from 0 at the near plane
//!   to w at the far plane (depth range [0, 1] after the divide), y up.
//! - **NDC**: clip / w; x and y in [−1, 1], y up.
//! - **Raster**: pixels, origin at the top-left corner, x right, y down;
//!   pixel (x, y) covers [x, x+1) × [y, y+1) and its centre is (x+0.5, y+0.5).
//!
//! The *view depth* z_o of a point (SPEC §1, depth cueing) is its distance from
//! the eye along the viewing axis: `(p − eye) · forward`.
//!
//! Front faces wind counter-clockwise seen from the viewer; a triangle's
//! geometric normal `(p1 − p0) × (p2 − p0)` points to its front.

use glam::{Mat3, Mat4, Quat, Vec3};

/// A linear RGB triple. Channels are unbounded until output clamps them.
pub type Rgb = Vec3;

/// The ray–triangle determinant `e1 · (d × e2)` below which (in magnitude) a
/// ray counts as parallel to the triangle's plane, for every ray–triangle test.
///
/// Only exact parallels and denormal determinants are refused: a relative
/// threshold would cost a length per test in the tracer's inner loop, and the
/// barycentric range tests already reject the ill-conditioned rest.
pub const MIN_TRIANGLE_DETERMINANT: f32 = f32::MIN_POSITIVE * 1e6;

#[inline]
fn is_usable_determinant(det: f32) -> bool {
    det.abs() >= MIN_TRIANGLE_DETERMINANT && det.is_finite()
}

/// A half-line `origin + t · direction`, `t` in `[t_min, t_max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Ray {
    /// A ray from `origin` along `direction`, which must be unit length.
    pub fn new(origin: Vec3, direction: Vec3) -> Self {
        debug_assert!((direction.length() - 1.0).abs() < 1e-3);
        Ray { origin, direction }
    }

    /// The point at parameter `t`.
    #[inline]
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + t * self.direction
    }

    /// Where the ray meets the plane of the triangle with corner `p0` and edges
    /// `e1 = p1 − p0`, `e2 = p2 − p0`: `(t, u, v)` with the point
    /// `(1 − u − v)·p0 + u·p1 + v·p2`, whether or not it lies inside the
    /// triangle; `None` when the ray is parallel to the plane (see
    /// [`MIN_TRIANGLE_DETERMINANT`]).
    ///
    /// # Formula
    /// Möller and Trumbore, "Fast, minimum storage ray/triangle intersection"
    /// (JGT 1997), without the culling and range tests.
    #[inline]
    pub fn triangle_plane_hit(&self, p0: Vec3, e1: Vec3, e2: Vec3) -> Option<(f32, f32, f32)> {
        let pv = self.direction.cross(e2);
        let det = e1.dot(pv);
        if !is_usable_determinant(det) {
            return None;
        }
        let inv = 1.0 / det;
        let tv = self.origin - p0;
        let u = tv.dot(pv) * inv;
        let qv = tv.cross(e1);
        let v = self.direction.dot(qv) * inv;
        let t = e2.dot(qv) * inv;
        Some((t, u, v))
    }

    /// The hit with the triangle (corner `p0`, edges `e1`, `e2`) inside it and
    /// with `t` in `(t_min, t_max)`, as `(t, u, v)`: the same test as
    /// [`Ray::triangle_plane_hit`] with the same degeneracy threshold, leaving
    /// early as soon as a barycentric coordinate falls outside.
    #[inline]
    pub fn intersect_triangle(
        &self,
        p0: Vec3,
        e1: Vec3,
        e2: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<(f32, f32, f32)> {
        let pv = self.direction.cross(e2);
        let det = e1.dot(pv);
        if !is_usable_determinant(det) {
            return None;
        }
        let inv = 1.0 / det;
        let tv = self.origin - p0;
        let u = tv.dot(pv) * inv;
        if !(0.0..=1.0).contains(&u) {
            return None;
        }
        let qv = tv.cross(e1);
        let v = self.direction.dot(qv) * inv;
        if v < 0.0 || u + v > 1.0 {
            return None;
        }
        let t = e2.dot(qv) * inv;
        (t > t_min && t < t_max).then_some((t, u, v))
    }

    /// The two parameters `(near, far)` where the ray's line meets the
    /// sphere (`near ≤ far`; either may be negative), or `None` if it misses.
    /// The ray enters the sphere at `near` (the outside, a front face) and
    /// leaves it at `far` (the inside).
    #[inline]
    pub fn sphere_roots(&self, center: Vec3, radius: f32) -> Option<(f32, f32)> {
        // Solve |o + t·d − c|² = r² with |d| = 1, in the numerically stable form
        // (the discriminant from the perpendicular distance, Hearn & Baker / RTG ch. 7).
        let oc = self.origin - center;
        let b = oc.dot(self.direction);
        let perp = oc - b * self.direction;
        let (r2, p2) = (radius * radius, perp.length_squared());
        let root = if r2.is_finite() && p2.is_finite() && r2 >= f32::MIN_POSITIVE {
            let disc = r2 - p2;
            if disc < 0.0 {
                return None;
            }
            disc.sqrt()
        } else {
            // A radius whose square overflows f32 (above about 1.8·10¹⁹) or
            // underflows it: the same equation in units of the radius.
            let disc = 1.0 - (perp / radius).length_squared();
            if disc.is_nan() || disc < 0.0 {
                return None;
            }
            radius * disc.sqrt()
        };
        Some((-b - root, -b + root))
    }

    /// The nearest `t` in `(t_min, t_max)` where the ray meets the sphere.
    #[inline]
    pub fn intersect_sphere(
        &self,
        center: Vec3,
        radius: f32,
        t_min: f32,
        t_max: f32,
    ) -> Option<f32> {
        let (near, far) = self.sphere_roots(center, radius)?;
        if near > t_min && near < t_max {
            Some(near)
        } else if far > t_min && far < t_max {
            Some(far)
        } else {
            None
        }
    }

    /// The `t` in `(t_min, t_max)` where the ray enters the sphere from
    /// outside: its front face only, as back-face culling sees it (a sphere
    /// cut open by the near plane shows no inside).
    #[inline]
    pub fn intersect_sphere_front(
        &self,
        center: Vec3,
        radius: f32,
        t_min: f32,
        t_max: f32,
    ) -> Option<f32> {
        let (near, _) = self.sphere_roots(center, radius)?;
        (near > t_min && near < t_max).then_some(near)
    }

    /// The `t` in `(t_min, t_max)` where the ray meets the plane through
    /// `point` with normal `normal`.
    #[inline]
    pub fn intersect_plane(
        &self,
        point: Vec3,
        normal: Vec3,
        t_min: f32,
        t_max: f32,
    ) -> Option<f32> {
        let denom = normal.dot(self.direction);
        if denom == 0.0 {
            return None;
        }
        let t = (point - self.origin).dot(normal) / denom;
        (t > t_min && t < t_max).then_some(t)
    }
}

/// An axis-aligned bounding box. The empty box has `min > max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The lower corner.
    pub min: Vec3,
    /// The upper corner.
    pub max: Vec3,
}

impl Aabb {
    /// The empty box: growing it by a point gives that point.
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    /// The smallest box holding `self` and `p`.
    #[inline]
    pub fn grow(self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The smallest box holding both boxes.
    #[inline]
    pub fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    /// The centre point.
    #[inline]
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// The edge lengths (zero for the empty box).
    #[inline]
    pub fn extent(&self) -> Vec3 {
        (self.max - self.min).max(Vec3::ZERO)
    }

    /// Half the surface area (the SAH cost only needs ratios).
    #[inline]
    pub fn half_area(&self) -> f32 {
        let e = self.extent();
        e.x * e.y + e.y * e.z + e.z * e.x
    }
}

/// An orthonormal basis: `right × up = −forward` (right-handed, looking down −z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// Unit vector to the right of the view.
    pub right: Vec3,
    /// Unit vector up in the view.
    pub up: Vec3,
    /// Unit viewing direction.
    pub forward: Vec3,
}

impl Frame {
    /// The viewing frame looking from `eye` at `target` with `up` as the
    /// approximate up direction; `None` when they are degenerate (eye on the
    /// target, zero up vector, or up parallel to the view direction).
    pub fn from_look_at(eye: Vec3, target: Vec3, up: Vec3) -> Option<Frame> {
        let forward = unit(target - eye)?;
        let right = forward.cross(up).try_normalize()?;
        let up = right.cross(forward);
        Some(Frame { right, up, forward })
    }
}

/// How far from the file's origin (in any coordinate) the eye must be for
/// the scene to be stored relative to the eye: 2¹⁴, where `f32` steps by
/// 2⁻⁹ (0.002). Nearer, positions are stored as written, bit for bit as
/// before; farther (UTM coordinates are millions of metres), `f32` would
/// step by 0.5 at 5·10⁶ and facet a unit sphere.
pub const FAR_FROM_ORIGIN: f64 = 16384.0;

/// `p` if it lies [`FAR_FROM_ORIGIN`] or more from the origin in some
/// coordinate (and is finite): a mesh file's first vertex that its
/// positions are then stored relative to.
pub fn far_point(p: [f64; 3]) -> Option<[f64; 3]> {
    (p.iter().all(|c| c.is_finite()) && p.iter().any(|c| c.abs() >= FAR_FROM_ORIGIN)).then_some(p)
}

/// `p` relative to `origin` in f32, computed in f64; without an origin the
/// nearest f32 of each coordinate (the same bits as before origins).
#[inline]
pub fn relative_to(p: [f64; 3], origin: Option<[f64; 3]>) -> Vec3 {
    match origin {
        None => Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32),
        Some(o) => Vec3::new(
            (p[0] - o[0]) as f32,
            (p[1] - o[1]) as f32,
            (p[2] - o[2]) as f32,
        ),
    }
}

/// `v` scaled to unit length, at any scale: as `try_normalize` where
/// `v`'s squared length is a normal f32 (the same bits), else `v` divided
/// by its largest component first, so that a vector of length 10²⁰ (whose
/// square overflows) or 10⁻²⁰ (whose square underflows) has a direction
/// too. `None` for a zero or non-finite `v`.
pub fn unit(v: Vec3) -> Option<Vec3> {
    let l2 = v.length_squared();
    if l2.is_finite() && l2 >= f32::MIN_POSITIVE {
        return v.try_normalize();
    }
    let m = v.abs().max_element();
    if !(m.is_finite() && m > 0.0) {
        return None;
    }
    (v / m).try_normalize()
}

/// The placement of an object in the world: scale, then rotate about x, y and
/// z (in that order), then translate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// Translation, applied last.
    pub translate: Vec3,
    /// Rotation about the x, y and z axes in degrees, applied in that order.
    pub rotate_degrees: Vec3,
    /// Per-axis scale, applied first. No component may be zero.
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Transform {
            translate: Vec3::ZERO,
            rotate_degrees: Vec3::ZERO,
            scale: Vec3::ONE,
        }
    }
}

impl Transform {
    /// The matrix `world_from_object`.
    pub fn to_world_from_object(&self) -> Mat4 {
        let r = self.rotate_degrees * (std::f32::consts::PI / 180.0);
        let rotation =
            Quat::from_rotation_z(r.z) * Quat::from_rotation_y(r.y) * Quat::from_rotation_x(r.x);
        Mat4::from_scale_rotation_translation(self.scale, rotation, self.translate)
    }

    /// The matrix that carries object-space normals to world space
    /// (the inverse transpose of the linear part).
    pub fn to_normal_matrix(&self) -> Mat3 {
        Mat3::from_mat4(self.to_world_from_object())
            .inverse()
            .transpose()
    }

    /// Whether this is the identity.
    pub fn is_identity(&self) -> bool {
        *self == Transform::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_is_orthonormal_and_right_handed() {
        let f = Frame::from_look_at(Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, Vec3::Y).unwrap();
        assert!((f.right.length() - 1.0).abs() < 1e-6);
        assert!(f.right.dot(f.up).abs() < 1e-6);
        assert!(f.right.cross(f.up).distance(-f.forward) < 1e-6);
        assert!(f.right.distance(Vec3::X) < 1e-6);
    }

    #[test]
    fn degenerate_frames_are_refused() {
        assert!(Frame::from_look_at(Vec3::ZERO, Vec3::ZERO, Vec3::Y).is_none());
        assert!(Frame::from_look_at(Vec3::ZERO, Vec3::Z, Vec3::ZERO).is_none());
        assert!(Frame::from_look_at(Vec3::ZERO, Vec3::Y, Vec3::Y).is_none());
    }

    #[test]
    fn transform_scales_then_rotates_then_translates() {
        let t = Transform {
            translate: Vec3::new(1.0, 0.0, 0.0),
            rotate_degrees: Vec3::new(0.0, 90.0, 0.0),
            scale: Vec3::splat(2.0),
        };
        let p = t.to_world_from_object().transform_point3(Vec3::X);
        // (1,0,0) scaled to (2,0,0), rotated 90° about y to (0,0,-2), moved to (1,0,-2).
        assert!(p.distance(Vec3::new(1.0, 0.0, -2.0)) < 1e-5, "{p}");
    }

    #[test]
    fn ray_hits_triangle_sphere_and_plane() {
        let ray = Ray::new(Vec3::new(0.25, 0.25, 5.0), -Vec3::Z);
        let (p0, e1, e2) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (t, u, v) = ray
            .intersect_triangle(p0, e1, e2, 0.0, f32::INFINITY)
            .unwrap();
        assert!((t - 5.0).abs() < 1e-6 && (u - 0.25).abs() < 1e-6 && (v - 0.25).abs() < 1e-6);
        assert_eq!(ray.triangle_plane_hit(p0, e1, e2), Some((t, u, v)));
        assert!(ray.intersect_triangle(p0, e1, e2, 0.0, 4.0).is_none());
        let miss = Ray::new(Vec3::new(1.0, 1.0, 5.0), -Vec3::Z);
        assert!(
            miss.intersect_triangle(p0, e1, e2, 0.0, f32::INFINITY)
                .is_none()
        );
        let (_, u, v) = miss.triangle_plane_hit(p0, e1, e2).unwrap();
        assert!(u + v > 1.0);
        let parallel = Ray::new(Vec3::new(0.0, 0.0, 1.0), Vec3::X);
        assert!(parallel.triangle_plane_hit(p0, e1, e2).is_none());
        let s = Ray::new(Vec3::new(0.0, 0.0, 10.0), -Vec3::Z);
        assert!((s.intersect_sphere(Vec3::ZERO, 2.0, 0.0, 100.0).unwrap() - 8.0).abs() < 1e-5);
        assert!((s.intersect_sphere(Vec3::ZERO, 2.0, 9.0, 100.0).unwrap() - 12.0).abs() < 1e-5);
        assert!(
            s.intersect_sphere(Vec3::new(3.0, 0.0, 0.0), 2.0, 0.0, 100.0)
                .is_none()
        );
        assert!((s.intersect_plane(Vec3::ZERO, Vec3::Z, 0.0, 100.0).unwrap() - 10.0).abs() < 1e-6);
    }

    #[test]
    fn aabb_area_and_union() {
        let b = Aabb::EMPTY.grow(Vec3::ZERO).grow(Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(b.half_area(), 2.0 + 6.0 + 3.0);
        assert!(Aabb::EMPTY.is_empty());
        assert_eq!(Aabb::EMPTY.union(b), b);
    }
}
