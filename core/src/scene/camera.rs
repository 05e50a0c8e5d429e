//! The camera: where the eye is, what it sees, and the rays and matrices both
//! backends derive from it (so that their samples agree exactly).

use crate::math::{Frame, Ray};
use glam::camera::rh::{proj::directx, view};
use glam::{Mat4, Vec3, Vec4};

/// Perspective or parallel projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole camera with the camera's vertical field of view.
    Perspective,
    /// Parallel rays; `view_height` world units fill the image vertically.
    Orthographic {
        /// The height of the view volume in world units.
        view_height: f32,
    },
}

/// A validated camera: `eye ≠ target`, `up` not parallel to the view,
/// `0 < near < far`, `0 < fov < 180°`.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// The eye point.
    pub eye: Vec3,
    /// The point looked at.
    pub target: Vec3,
    /// The approximate up direction.
    pub up: Vec3,
    /// Vertical field of view in degrees (perspective).
    pub fov_y_degrees: f32,
    /// Distance of the near plane along the view axis.
    pub near: f32,
    /// Distance of the far plane along the view axis.
    pub far: f32,
    /// Perspective or orthographic.
    pub projection: Projection,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            eye: Vec3::new(0.0, 1.0, 5.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            near: 0.1,
            far: 100.0,
            projection: Projection::Perspective,
        }
    }
}

/// Eight primary rays from the eye ([`View::primary_rays8`]): unit
/// directions, structure of arrays, and each ray's `t` at the near and far
/// planes.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Rays8Soa {
    pub direction: [[f32; 8]; 3],
    pub t_near: [f32; 8],
    pub t_far: [f32; 8],
}

/// A camera prepared for one image size: its frame and the per-pixel mapping.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// The eye point.
    pub eye: Vec3,
    /// The orthonormal view frame.
    pub frame: Frame,
    /// Image width in pixels.
    pub width: f32,
    /// Image height in pixels.
    pub height: f32,
    /// Half the view's height at unit depth (perspective), or in world units (orthographic).
    half_height: f32,
    /// `half_height · aspect`.
    half_width: f32,
    orthographic: bool,
    /// Near plane distance.
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// The projection matrix times the view matrix.
    pub clip_from_world: Mat4,
}

impl Camera {
    /// The view for an image of `width × height` pixels.
    ///
    /// # Panics
    /// If the camera is degenerate (the scene loader refuses such cameras).
    pub fn view(&self, width: u32, height: u32) -> View {
        let frame = Frame::from_look_at(self.eye, self.target, self.up).expect("validated camera");
        let aspect = width as f32 / height as f32;
        let to_target = self.target - self.eye;
        let l2 = to_target.length_squared();
        let camera_from_world = if l2.is_finite() && l2 >= f32::MIN_POSITIVE {
            view::look_at_mat4(self.eye, self.target, frame.up)
        } else {
            // A target so far (or so near) that the squared distance leaves
            // f32: the direction from the frame, which finds it at any scale.
            view::look_to_mat4(self.eye, frame.forward, frame.up)
        };
        let (half_height, orthographic, clip_from_camera) = match self.projection {
            Projection::Perspective => {
                let fov = self.fov_y_degrees.to_radians();
                (
                    (0.5 * fov).tan(),
                    false,
                    directx::perspective(fov, aspect, self.near, self.far),
                )
            }
            Projection::Orthographic { view_height } => {
                let h = 0.5 * view_height;
                let w = h * aspect;
                (
                    h,
                    true,
                    directx::orthographic(-w, w, -h, h, self.near, self.far),
                )
            }
        };
        View {
            eye: self.eye,
            frame,
            width: width as f32,
            height: height as f32,
            half_height,
            half_width: half_height * aspect,
            orthographic,
            near: self.near,
            far: self.far,
            clip_from_world: clip_from_camera * camera_from_world,
        }
    }
}

impl View {
    /// Whether rays are parallel.
    pub fn is_orthographic(&self) -> bool {
        self.orthographic
    }

    /// The primary ray through the raster point `(x, y)` (pixels from the
    /// top-left corner; a pixel's centre is at `+0.5`), and the factor that turns
    /// its parameter `t` into view depth (`depth = t · depth_per_t`).
    pub fn primary_ray(&self, x: f32, y: f32) -> (Ray, f32) {
        let ndc_x = 2.0 * x / self.width - 1.0;
        let ndc_y = 1.0 - 2.0 * y / self.height;
        let offset = self.frame.right * (ndc_x * self.half_width)
            + self.frame.up * (ndc_y * self.half_height);
        if self.orthographic {
            (Ray::new(self.eye + offset, self.frame.forward), 1.0)
        } else {
            let d = self.frame.forward + offset;
            let len = d.length();
            (Ray::new(self.eye, d / len), 1.0 / len)
        }
    }

    /// [`View::primary_ray`] for eight raster points at once, as structure of
    /// arrays: the directions' three components, and the near and far planes'
    /// `t` (`near / depth_per_t`, `far / depth_per_t`, as the tracer clips
    /// each ray). Every lane does `primary_ray`'s operations in its order (a
    /// lane's bits are that ray's), written as loops over the lanes so that
    /// they compile to vector instructions. `None` for an orthographic view.
    #[inline]
    pub(crate) fn primary_rays8(&self, x: &[f32; 8], y: &[f32; 8]) -> Option<Rays8Soa> {
        if self.orthographic {
            return None;
        }
        let (right, up, forward) = (self.frame.right, self.frame.up, self.frame.forward);
        let mut out = Rays8Soa::default();
        let mut len = [0.0f32; 8];
        for k in 0..8 {
            let ndc_x = 2.0 * x[k] / self.width - 1.0;
            let ndc_y = 1.0 - 2.0 * y[k] / self.height;
            let (sx, sy) = (ndc_x * self.half_width, ndc_y * self.half_height);
            let d = [
                forward.x + (right.x * sx + up.x * sy),
                forward.y + (right.y * sx + up.y * sy),
                forward.z + (right.z * sx + up.z * sy),
            ];
            len[k] = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            for (axis, &c) in d.iter().enumerate() {
                out.direction[axis][k] = c;
            }
        }
        for (k, &len) in len.iter().enumerate() {
            for axis in 0..3 {
                out.direction[axis][k] /= len;
            }
            let depth_per_t = 1.0 / len;
            out.t_near[k] = self.near / depth_per_t;
            out.t_far[k] = self.far / depth_per_t;
        }
        Some(out)
    }

    /// How many pixels one world unit covers, across the view, at view depth `depth`.
    pub fn pixels_per_unit(&self, depth: f32) -> f32 {
        if self.orthographic {
            0.5 * self.height / self.half_height
        } else {
            0.5 * self.height / (self.half_height * depth.max(self.near))
        }
    }

    /// The unit direction from `p` towards the viewer (constant for orthographic).
    #[inline]
    pub fn to_viewer(&self, p: Vec3) -> Vec3 {
        if self.orthographic {
            -self.frame.forward
        } else {
            crate::math::unit(self.eye - p).unwrap_or(-self.frame.forward)
        }
    }

    /// z_o: the distance of `p` from the eye along the viewing axis.
    #[inline]
    pub fn depth(&self, p: Vec3) -> f32 {
        (p - self.eye).dot(self.frame.forward)
    }

    /// The clip-space position of a world point.
    #[inline]
    pub fn to_clip(&self, p: Vec3) -> Vec4 {
        self.clip_from_world * p.extend(1.0)
    }

    /// The raster position of a clip-space point with `w > 0`: (x, y) in
    /// pixels from the top-left corner and z in [0, 1].
    #[inline]
    pub fn clip_to_raster(&self, c: Vec4) -> Vec3 {
        clip_to_raster(c, self.width, self.height)
    }
}

/// The raster position of a clip-space point with `w > 0` on an image of
/// `width × height` pixels: (x, y) in pixels from the top-left corner, z in [0, 1].
///
/// # Formula
/// ```text
/// x = (c.x/c.w + 1)·width/2    y = (1 − c.y/c.w)·height/2    z = c.z/c.w
/// ```
#[inline]
pub fn clip_to_raster(c: Vec4, width: f32, height: f32) -> Vec3 {
    let inv_w = 1.0 / c.w;
    Vec3::new(
        (c.x * inv_w + 1.0) * 0.5 * width,
        (1.0 - c.y * inv_w) * 0.5 * height,
        c.z * inv_w,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(projection: Projection) -> View {
        Camera {
            eye: Vec3::new(1.0, 2.0, 6.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            projection,
            ..Camera::default()
        }
        .view(320, 200)
    }

    #[test]
    fn rays_and_projection_agree() {
        for projection in [
            Projection::Perspective,
            Projection::Orthographic { view_height: 3.0 },
        ] {
            let v = view(projection);
            for &(x, y) in &[(0.5, 0.5), (160.0, 100.0), (300.25, 17.75)] {
                let (ray, depth_per_t) = v.primary_ray(x, y);
                let p = ray.at(4.0);
                let r = v.clip_to_raster(v.to_clip(p));
                assert!(
                    (r.x - x).abs() < 1e-3 && (r.y - y).abs() < 1e-3,
                    "{projection:?} {r} vs {x},{y}"
                );
                assert!((v.depth(p) - 4.0 * depth_per_t).abs() < 1e-4);
            }
        }
    }

    proptest::proptest! {
        /// The batched rays are the single rays, bit for bit, with the
        /// tracer's near and far `t` (`near / depth_per_t`).
        #[test]
        fn eight_rays_are_the_single_rays(
            eye in proptest::array::uniform3(-50.0f32..50.0),
            target in proptest::array::uniform3(-50.0f32..50.0),
            fov in 5.0f32..170.0,
            size in (1u32..4000, 1u32..4000),
            points in proptest::array::uniform8((0.0f32..1.0, 0.0f32..1.0)),
        ) {
            let (eye, target) = (Vec3::from(eye), Vec3::from(target));
            proptest::prop_assume!(eye.distance(target) > 1e-2);
            let camera = Camera {
                eye,
                target,
                fov_y_degrees: fov,
                near: 0.25,
                far: 400.0,
                ..Camera::default()
            };
            let v = camera.view(size.0, size.1);
            let x = points.map(|p| p.0 * size.0 as f32);
            let y = points.map(|p| p.1 * size.1 as f32);
            let r = v.primary_rays8(&x, &y).expect("a perspective view");
            for k in 0..8 {
                let (ray, depth_per_t) = v.primary_ray(x[k], y[k]);
                let d = [0, 1, 2].map(|a| r.direction[a][k].to_bits());
                proptest::prop_assert_eq!(d, ray.direction.to_array().map(f32::to_bits));
                proptest::prop_assert_eq!(r.t_near[k].to_bits(), (v.near / depth_per_t).to_bits());
                proptest::prop_assert_eq!(r.t_far[k].to_bits(), (v.far / depth_per_t).to_bits());
            }
        }
    }

    #[test]
    fn orthographic_views_have_no_batched_rays() {
        let v = view(Projection::Orthographic { view_height: 3.0 });
        assert!(v.primary_rays8(&[1.0; 8], &[1.0; 8]).is_none());
    }

    #[test]
    fn centre_ray_looks_at_target() {
        let v = view(Projection::Perspective);
        let (ray, k) = v.primary_ray(160.0, 100.0);
        assert!(ray.direction.distance(v.frame.forward) < 1e-6);
        assert_eq!(k, 1.0);
    }

    #[test]
    fn near_and_far_map_to_depth_range() {
        let v = view(Projection::Perspective);
        let near = v.clip_to_raster(v.to_clip(v.eye + v.frame.forward * v.near));
        let far = v.clip_to_raster(v.to_clip(v.eye + v.frame.forward * v.far));
        assert!(
            near.z.abs() < 1e-5 && (far.z - 1.0).abs() < 1e-4,
            "{near} {far}"
        );
    }
}
