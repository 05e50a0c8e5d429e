//! The automatic camera: a view that frames a bounding box, for a mesh
//! rendered on its own (`illume render model.obj`, batch mesh jobs).
//!
//! Framing is a pure function of the box, the image's aspect ratio and the
//! turntable position, so that every process of a sharded batch computes
//! exactly the same camera for the same mesh.

use super::{Camera, Projection};
use crate::math::Aabb;
use glam::Vec3;

/// The vertical field of view of the automatic camera, in degrees.
pub const FRAMING_FOV_Y_DEGREES: f32 = 35.0;
/// How much larger than the bounding sphere the framed sphere is: 1.1 leaves
/// a margin of about a tenth of the radius around the object.
pub const FRAMING_MARGIN: f32 = 1.1;
/// The azimuth of the first view, in degrees about +y from +z towards +x:
/// a three-quarter view.
pub const FRAMING_AZIMUTH_DEGREES: f32 = 35.0;
/// The elevation of the eye above the centre's horizontal plane, in degrees.
pub const FRAMING_ELEVATION_DEGREES: f32 = 25.0;

/// One view of a turntable: view `index` of `count` evenly spaced around the
/// vertical axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Turntable {
    /// The view, from 0.
    pub index: u32,
    /// How many views make the full turn (≥ 1).
    pub count: u32,
}

impl Turntable {
    /// The single view of a still image.
    pub const STILL: Turntable = Turntable { index: 0, count: 1 };

    /// The rotation of this view about the vertical axis, in degrees:
    /// `360° · index / count`.
    pub fn angle_degrees(&self) -> f32 {
        360.0 * self.index as f32 / self.count.max(1) as f32
    }
}

/// The bounding sphere (centre, radius) used to frame `bounds`: the box's
/// centre and half its diagonal. An empty box gives the unit sphere at the
/// origin, and a box of zero size a radius of 1, so the camera is always valid.
pub fn bounding_sphere(bounds: Aabb) -> (Vec3, f32) {
    if bounds.is_empty() || !(bounds.min.is_finite() && bounds.max.is_finite()) {
        return (Vec3::ZERO, 1.0);
    }
    let center = bounds.center();
    let radius = 0.5 * bounds.extent().length();
    let radius = if radius > 1e-6 * center.length().max(1.0) {
        radius
    } else {
        1.0
    };
    (center, radius)
}

/// The direction from the centre to the eye for a turntable view: the
/// three-quarter view above ([`FRAMING_AZIMUTH_DEGREES`],
/// [`FRAMING_ELEVATION_DEGREES`]) turned about +y by the view's angle.
pub fn framing_direction(turntable: Turntable) -> Vec3 {
    let azimuth = (FRAMING_AZIMUTH_DEGREES + turntable.angle_degrees()).to_radians();
    let elevation = FRAMING_ELEVATION_DEGREES.to_radians();
    Vec3::new(
        azimuth.sin() * elevation.cos(),
        elevation.sin(),
        azimuth.cos() * elevation.cos(),
    )
}

/// A perspective camera that shows all of `bounds` in an image of the given
/// aspect ratio (width / height), from the turntable's view.
///
/// # Formula
///
/// ```text
/// (c, r)  = bounding sphere of the box (centre, half the diagonal)
/// θ       = min(fov_y, fov_x) / 2,   fov_x = 2·atan(aspect · tan(fov_y / 2))
/// d       = margin · r / sin θ       (the sphere of radius margin·r touches the view cone)
/// eye     = c + d · (sin φ cos ε, sin ε, cos φ cos ε),  φ = 35° + 360°·k/n,  ε = 25°
/// near    = max(d − margin·r, d / 1000),   far = d + margin·r
/// ```
///
/// # Guarantees
///
/// The camera is valid (eye ≠ target, up not parallel to the view,
/// 0 < near < far) for every input, and the whole box lies between near and far.
pub fn frame_bounds(bounds: Aabb, aspect: f32, turntable: Turntable) -> Camera {
    let (center, radius) = bounding_sphere(bounds);
    let aspect = if aspect.is_finite() && aspect > 0.0 {
        aspect
    } else {
        1.0
    };
    let half_y = 0.5 * FRAMING_FOV_Y_DEGREES.to_radians();
    let half_x = (aspect * half_y.tan()).atan();
    let half = half_y.min(half_x);
    let framed = FRAMING_MARGIN * radius;
    let distance = framed / half.sin();
    let eye = center + distance * framing_direction(turntable);
    Camera {
        eye,
        target: center,
        up: Vec3::Y,
        fov_y_degrees: FRAMING_FOV_Y_DEGREES,
        near: (distance - framed).max(distance * 1e-3),
        far: distance + framed,
        projection: Projection::Perspective,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        }
    }

    #[test]
    fn the_bounding_sphere_fits_the_view_with_a_margin() {
        for aspect in [0.5, 1.0, 16.0 / 9.0] {
            let cam = frame_bounds(unit_box(), aspect, Turntable::STILL);
            let view = cam.view((100.0 * aspect) as u32, 100);
            let (c, r) = bounding_sphere(unit_box());
            let d = (cam.eye - c).length();
            // The angle the sphere subtends, against the narrower half field of view.
            let subtended = (r / d).asin();
            let half_y = 0.5 * cam.fov_y_degrees.to_radians();
            let half_x = (aspect * half_y.tan()).atan();
            assert!(subtended < half_y.min(half_x) * 0.95, "aspect {aspect}");
            assert!(subtended > half_y.min(half_x) * 0.8, "not too small");
            assert!(cam.near > 0.0 && cam.near < d - r && cam.far > d + r);
            assert!(view.near < view.far);
        }
    }

    #[test]
    fn the_eye_is_above_and_turns_about_the_vertical_axis() {
        let b = Aabb {
            min: Vec3::new(1.0, 2.0, 3.0),
            max: Vec3::new(3.0, 3.0, 4.0),
        };
        let c = b.center();
        let first = frame_bounds(b, 1.0, Turntable { index: 0, count: 4 });
        assert!(first.eye.y > c.y, "the eye looks from above");
        assert_eq!(first.target, c);
        let quarter = frame_bounds(b, 1.0, Turntable { index: 1, count: 4 });
        let (a, q) = (first.eye - c, quarter.eye - c);
        assert!((a.y - q.y).abs() < 1e-5, "same height");
        assert!((a.length() - q.length()).abs() < 1e-4, "same distance");
        // A quarter turn about +y: (x, z) → (z, −x) for a positive rotation.
        let turned = glam::Quat::from_rotation_y(90f32.to_radians()) * a;
        assert!((turned - q).length() < 1e-4, "{turned} vs {q}");
        let full = frame_bounds(b, 1.0, Turntable { index: 4, count: 4 });
        assert!((full.eye - first.eye).length() < 1e-4);
    }

    #[test]
    fn degenerate_boxes_still_give_a_valid_camera() {
        let point = Aabb::EMPTY.grow(Vec3::new(5.0, 0.0, 0.0));
        for b in [Aabb::EMPTY, point] {
            let cam = frame_bounds(b, 0.0, Turntable::STILL);
            assert!(cam.eye.is_finite() && cam.eye != cam.target);
            assert!(cam.near > 0.0 && cam.near < cam.far);
        }
    }
}
