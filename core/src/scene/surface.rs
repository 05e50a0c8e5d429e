//! From a hit to a surface: the one place where a point that a backend found
//! visible on an object becomes the geometry the illumination model needs
//! (in the spirit of pbrt's `Triangle::InteractionFromIntersection`). The
//! rasterizer's resolve pass and the ray tracer both call
//! [`Shape::surface_at`]; textures, vertex colours and `explain` extend it here.

use super::{Mesh, Shading, Shape};
use crate::math::{Ray, Rgb};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Where on a shape a visible point lies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ShapeHit {
    /// Triangle `index` of a mesh (or of a shape's tessellation), at
    /// barycentric `weights` (w0, w1, w2) of its corners, summing to 1.
    Triangle {
        /// The triangle, local to the mesh.
        index: u32,
        /// Barycentric weights of the corners.
        weights: Vec3,
    },
    /// A point on an analytic sphere or plane (the position says where).
    Exact,
}

/// The geometry at a visible point.
///
/// # Guarantees
/// Both normals are unit length and finite, and on the same side of the
/// surface (the front, where the geometric normal points).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceGeometry {
    /// The geometric (face) normal: where the surface itself faces.
    pub geometric: Vec3,
    /// The shading normal: the face normal for flat shading, else the
    /// interpolated vertex normal or the analytic normal.
    pub normal: Vec3,
    /// Texture coordinates (u, v), (0, 0) the top-left of an image: the
    /// mesh's interpolated, or a sphere's or plane's own ([`sphere_uv`],
    /// [`plane_uv`]); `None` for a mesh without them.
    pub uv: Option<Vec2>,
    /// The interpolated vertex colour, for a mesh that has vertex colours.
    pub color: Option<Rgb>,
}

impl Shape {
    /// The surface of this shape at `position`, which `hit` locates.
    ///
    /// A triangle hit on a sphere or plane (the rasterizer's tessellation)
    /// still gets the analytic normal at `position`.
    pub fn surface_at(&self, position: Vec3, hit: ShapeHit, shading: Shading) -> SurfaceGeometry {
        self.surface_at_with(position, hit, shading, true)
    }

    /// [`Shape::surface_at`], with a sphere's or plane's texture coordinates
    /// only if `analytic_uv` (they cost an `atan2` and an `acos` per point,
    /// for materials that may not read them; [`Shape::analytic_uv`] gives
    /// them later).
    #[inline]
    pub fn surface_at_with(
        &self,
        position: Vec3,
        hit: ShapeHit,
        shading: Shading,
        analytic_uv: bool,
    ) -> SurfaceGeometry {
        self.surface_at_face(position, hit, shading, analytic_uv, None)
    }

    /// [`Shape::surface_at_with`], given a triangle's face normal when the
    /// caller has it as [`Mesh::face_normal`] computes it (the ray tracer,
    /// from the corner and edges its hierarchy keeps).
    #[inline]
    pub fn surface_at_face(
        &self,
        position: Vec3,
        hit: ShapeHit,
        shading: Shading,
        analytic_uv: bool,
        face: Option<Vec3>,
    ) -> SurfaceGeometry {
        match (self, hit) {
            (Shape::Mesh(mesh), ShapeHit::Triangle { index, weights }) => {
                let geometric = face.unwrap_or_else(|| mesh.face_normal(index as usize));
                let normal = match shading {
                    Shading::Flat => geometric,
                    _ => mesh.interpolated_normal(index as usize, weights, geometric),
                };
                SurfaceGeometry {
                    geometric,
                    normal,
                    uv: mesh.interpolated_uv(index as usize, weights),
                    color: mesh.interpolated_color(index as usize, weights),
                }
            }
            (&Shape::Sphere { center, radius }, _) => {
                let n = ((position - center) / radius)
                    .try_normalize()
                    .unwrap_or(Vec3::Y);
                SurfaceGeometry {
                    geometric: n,
                    normal: n,
                    uv: analytic_uv.then(|| sphere_uv(n)),
                    color: None,
                }
            }
            (&Shape::Plane { point, normal }, _) => SurfaceGeometry {
                geometric: normal,
                normal,
                uv: analytic_uv.then(|| plane_uv(position - point, normal)),
                color: None,
            },
            (Shape::Mesh(_), ShapeHit::Exact) => SurfaceGeometry {
                geometric: Vec3::Y,
                normal: Vec3::Y,
                uv: None,
                color: None,
            },
        }
    }

    /// A sphere's or plane's texture coordinates at `position` (on it), as
    /// [`Shape::surface_at`] gives them; `None` for a mesh.
    pub fn analytic_uv(&self, position: Vec3) -> Option<Vec2> {
        match self {
            Shape::Mesh(_) => None,
            _ => {
                self.surface_at_with(position, ShapeHit::Exact, Shading::Phong, true)
                    .uv
            }
        }
    }

    /// The extent along u and along v of one pixel's image on the surface
    /// near a hit with texture coordinates `uv`: the larger distance, per
    /// axis, from `uv` to where `neighbours` (the rays through the next pixel
    /// to the right and below) meet the surface's plane at the hit (its
    /// tangent plane for a sphere). Textures choose their mipmap level by it;
    /// 0 where it cannot be told.
    pub fn uv_footprint(
        &self,
        position: Vec3,
        hit: ShapeHit,
        uv: Vec2,
        neighbours: &[Ray; 2],
    ) -> Vec2 {
        let wrapped = |d: Vec2| {
            // A sphere's u wraps around: the short way round.
            let du = d.x.abs();
            Vec2::new(du.min((1.0 - du).abs()), d.y)
        };
        let mut extent = Vec2::ZERO;
        for ray in neighbours {
            let other = match (self, hit) {
                (Shape::Mesh(mesh), ShapeHit::Triangle { index, .. }) => {
                    let [p0, p1, p2] = mesh.triangle_positions(index as usize);
                    ray.triangle_plane_hit(p0, p1 - p0, p2 - p0)
                        .and_then(|(_, u, v)| {
                            mesh.interpolated_uv(index as usize, Vec3::new(1.0 - u - v, u, v))
                        })
                }
                (&Shape::Sphere { center, radius }, _) => {
                    let n = ((position - center) / radius).try_normalize();
                    n.and_then(|n| ray.intersect_plane(position, n, 0.0, f32::INFINITY))
                        .and_then(|t| ((ray.at(t) - center) / radius).try_normalize())
                        .map(sphere_uv)
                }
                (&Shape::Plane { point, normal }, _) => ray
                    .intersect_plane(point, normal, 0.0, f32::INFINITY)
                    .or_else(|| ray.intersect_plane(point, -normal, 0.0, f32::INFINITY))
                    .map(|t| plane_uv(ray.at(t) - point, normal)),
                (Shape::Mesh(_), ShapeHit::Exact) => None,
            };
            let Some(other) = other else { continue };
            let d = other - uv;
            let d = if matches!(self, Shape::Sphere { .. }) {
                wrapped(d)
            } else {
                d
            };
            if d.is_finite() {
                extent = extent.max(d.abs());
            }
        }
        extent
    }
}

/// A sphere's texture coordinates at unit normal `n`: longitude and latitude
/// (equirectangular), u = φ/2π with φ measured from +x towards −z about the
/// y axis, v = θ/π with θ from the +y pole, so the top of the image is the
/// north pole, as `Mesh::uv_sphere` lays out its vertices.
#[inline]
pub fn sphere_uv(n: Vec3) -> Vec2 {
    let phi = (-n.z).atan2(n.x);
    let phi = if phi < 0.0 { phi + 2.0 * PI } else { phi };
    Vec2::new(phi / (2.0 * PI), n.y.clamp(-1.0, 1.0).acos() / PI)
}

/// A plane's texture coordinates at offset `d` from its point: world units
/// along two directions in the plane (a texture repeats every unit). For a
/// floor (normal +y), u = x and v = z.
#[inline]
pub fn plane_uv(d: Vec3, normal: Vec3) -> Vec2 {
    let a = if normal.x.abs() < 0.9 {
        Vec3::X
    } else {
        Vec3::Y
    };
    let t1 = (a - normal * a.dot(normal)).normalize_or_zero();
    let t2 = normal.cross(t1);
    Vec2::new(d.dot(t1), -d.dot(t2))
}

impl Mesh {
    /// The unit normal of triangle `t`'s plane, `(p1 − p0) × (p2 − p0)`
    /// normalised, or +y for a degenerate triangle.
    #[inline]
    pub fn face_normal(&self, t: usize) -> Vec3 {
        let [a, b, c] = self.triangle_positions(t);
        (b - a).cross(c - a).try_normalize().unwrap_or(Vec3::Y)
    }

    /// The vertex normals of triangle `t` interpolated with barycentric
    /// `weights` and normalised; `fallback` where they cancel out.
    #[inline]
    pub fn interpolated_normal(&self, t: usize, weights: Vec3, fallback: Vec3) -> Vec3 {
        let [a, b, c] = self.triangles[t];
        let n = &self.normals;
        (n[a as usize] * weights.x + n[b as usize] * weights.y + n[c as usize] * weights.z)
            .try_normalize()
            .unwrap_or(fallback)
    }

    /// The vertex texture coordinates of triangle `t` interpolated with
    /// barycentric `weights`; `None` if the mesh has none.
    #[inline]
    pub fn interpolated_uv(&self, t: usize, weights: Vec3) -> Option<Vec2> {
        if self.uvs.is_empty() {
            return None;
        }
        let [a, b, c] = self.triangles[t];
        let uv = &self.uvs;
        Some(uv[a as usize] * weights.x + uv[b as usize] * weights.y + uv[c as usize] * weights.z)
    }

    /// The vertex colours of triangle `t` interpolated with barycentric
    /// `weights`; `None` if the mesh has none.
    #[inline]
    pub fn interpolated_color(&self, t: usize, weights: Vec3) -> Option<Rgb> {
        if self.colors.is_empty() {
            return None;
        }
        let [a, b, c] = self.triangles[t];
        let k = &self.colors;
        Some(k[a as usize] * weights.x + k[b as usize] * weights.y + k[c as usize] * weights.z)
    }
}

/// Global triangle ids over a list of meshes, numbered one after another:
/// which mesh an id belongs to and its index there. Both backends number
/// their triangles this way.
#[derive(Clone, Debug, Default)]
pub struct TriangleRanges {
    first: Vec<u32>,
}

impl TriangleRanges {
    /// Ranges for meshes with these triangle counts, in order.
    pub fn new(counts: impl IntoIterator<Item = usize>) -> Self {
        let mut next = 0u32;
        let first = counts
            .into_iter()
            .map(|n| {
                let f = next;
                next += n as u32;
                f
            })
            .collect();
        TriangleRanges { first }
    }

    /// The first global id of mesh `slot`.
    #[inline]
    pub fn first(&self, slot: usize) -> u32 {
        self.first[slot]
    }

    /// The mesh that global triangle `id` belongs to, and the triangle's index in it.
    ///
    /// # Panics
    /// If there are no meshes.
    #[inline]
    pub fn locate(&self, id: u32) -> (usize, u32) {
        let slot = self.first.partition_point(|&f| f <= id) - 1;
        (slot, id - self.first[slot])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_locate_ids_and_skip_empty_meshes() {
        let r = TriangleRanges::new([3, 0, 2, 5]);
        assert_eq!(r.locate(0), (0, 0));
        assert_eq!(r.locate(2), (0, 2));
        assert_eq!(r.locate(3), (2, 0));
        assert_eq!(r.locate(4), (2, 1));
        assert_eq!(r.locate(9), (3, 4));
        assert_eq!(r.first(3), 5);
    }

    #[test]
    fn analytic_uv_later_is_the_uv_at_once() {
        let shapes = [
            Shape::Sphere {
                center: Vec3::new(1.0, 2.0, 3.0),
                radius: 2.0,
            },
            Shape::Plane {
                point: Vec3::new(0.0, -1.0, 0.0),
                normal: Vec3::Y,
            },
        ];
        for shape in &shapes {
            for p in [Vec3::new(2.0, 3.5, 4.2), Vec3::new(-0.3, -1.0, 7.0)] {
                let full = shape.surface_at(p, ShapeHit::Exact, Shading::Phong);
                let lean = shape.surface_at_with(p, ShapeHit::Exact, Shading::Phong, false);
                assert_eq!(lean.uv, None);
                assert_eq!(lean.normal, full.normal);
                assert_eq!(shape.analytic_uv(p), full.uv);
                assert!(full.uv.is_some());
            }
        }
    }

    #[test]
    fn flat_uses_the_face_and_smooth_interpolates() {
        let mesh = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            normals: vec![Vec3::Z, Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::Z],
            triangles: vec![[0, 1, 2]],
            ..Default::default()
        };
        let shape = Shape::Mesh(mesh.into());
        let hit = ShapeHit::Triangle {
            index: 0,
            weights: Vec3::new(0.0, 1.0, 0.0),
        };
        let flat = shape.surface_at(Vec3::X, hit, Shading::Flat);
        assert_eq!(flat.normal, Vec3::Z);
        let smooth = shape.surface_at(Vec3::X, hit, Shading::Phong);
        assert!(smooth.normal.distance(Vec3::new(1.0, 0.0, 1.0).normalize()) < 1e-6);
        assert_eq!(smooth.geometric, Vec3::Z);
        let sphere = Shape::Sphere {
            center: Vec3::ONE,
            radius: 2.0,
        };
        let s = sphere.surface_at(Vec3::new(1.0, 3.0, 1.0), ShapeHit::Exact, Shading::Flat);
        assert_eq!(s.normal, Vec3::Y);
    }
}
