//! [`Scene::validate`]: the checks a scene must pass before it is rendered,
//! for scenes a program builds by hand (a scene file's loader checks the
//! same things with the file's lines, and more). What the renderers index or
//! divide by is checked here, so that a bad scene is an error, never a panic
//! or a NaN image.

use super::{
    Ambient, AmbientField, Light, MAX_DEPTH, MAX_IMAGE_SIZE, MAX_SAMPLES, Projection, Scene, Shape,
    SpotCone,
};
use crate::math::{Frame, Rgb};
use glam::Vec3;

/// Why a scene cannot be rendered: where in the scene, and what is wrong.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{place}: {message}")]
pub struct SceneError {
    /// The part of the scene, as a path: `objects[3].material`, `camera.near`.
    pub place: String,
    /// What is wrong with it.
    pub message: String,
}

fn error(place: impl Into<String>, message: impl Into<String>) -> SceneError {
    SceneError {
        place: place.into(),
        message: message.into(),
    }
}

/// A colour or coefficient: finite and ≥ 0.
fn colour(c: Rgb, place: impl FnOnce() -> String) -> Result<(), SceneError> {
    if c.is_finite() && c.min_element() >= 0.0 {
        Ok(())
    } else {
        Err(error(
            place(),
            format!("{c} must be finite and ≥ 0 in each channel"),
        ))
    }
}

fn point(p: Vec3, place: impl FnOnce() -> String) -> Result<(), SceneError> {
    if p.is_finite() {
        Ok(())
    } else {
        Err(error(place(), format!("{p} must be finite")))
    }
}

fn direction(d: Vec3, place: impl FnOnce() -> String) -> Result<(), SceneError> {
    if d.is_finite() && d != Vec3::ZERO {
        Ok(())
    } else {
        Err(error(
            place(),
            format!("{d} must be a finite, non-zero direction"),
        ))
    }
}

impl Scene {
    /// Checks what the renderers rely on: an image of 1 to
    /// [`MAX_IMAGE_SIZE`] pixels a side with 1 to [`MAX_SAMPLES`] samples; a
    /// camera with `eye ≠ target`, `up` not along the view, `0 < near < far`
    /// and a field of view in (0, 180°) (or a positive view height); finite
    /// lights with non-zero directions and cones of at most 90°; materials
    /// with finite coefficients ≥ 0; and objects whose material exists, whose
    /// spheres have a positive radius, whose planes have a normal, and whose
    /// meshes index only their own vertices, with one normal (and, if any,
    /// one texture coordinate and colour) a vertex.
    ///
    /// ```
    /// let mut scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
    /// assert!(scene.validate().is_ok());
    /// scene.objects[0].material = 99;
    /// let e = scene.validate().unwrap_err();
    /// assert_eq!(e.place, "objects[0].material");
    /// ```
    pub fn validate(&self) -> Result<(), SceneError> {
        let image = &self.image;
        for (what, v) in [("width", image.width), ("height", image.height)] {
            if !(1..=MAX_IMAGE_SIZE).contains(&v) {
                return Err(error(
                    format!("image.{what}"),
                    format!("{v} must lie in 1..={MAX_IMAGE_SIZE}"),
                ));
            }
        }
        if !(1..=MAX_SAMPLES).contains(&image.samples) {
            return Err(error(
                "image.samples",
                format!("{} must lie in 1..={MAX_SAMPLES}", image.samples),
            ));
        }
        if !image.background.is_finite() {
            return Err(error("image.background", "must be finite"));
        }
        self.validate_camera()?;
        if self.render.max_depth > MAX_DEPTH {
            return Err(error(
                "render.max_depth",
                format!("{} must be at most {MAX_DEPTH}", self.render.max_depth),
            ));
        }
        match &self.ambient {
            Ambient::Constant(c) => colour(*c, || "ambient".into())?,
            Ambient::Field(f) => {
                let finite = match f {
                    AmbientField::Linear(c) => c.iter().flatten().all(|v| v.is_finite()),
                    AmbientField::Quadratic(c) => c.iter().flatten().all(|v| v.is_finite()),
                };
                if !finite {
                    return Err(error("ambient.field", "its coefficients must be finite"));
                }
            }
        }
        if let Some(cue) = &self.depth_cue {
            colour(cue.color, || "depth_cue.color".into())?;
            let values = [cue.front, cue.back, cue.front_scale, cue.back_scale];
            if !values.iter().all(|v| v.is_finite()) {
                return Err(error("depth_cue", "its depths and scales must be finite"));
            }
        }
        for (i, light) in self.lights.iter().enumerate() {
            let at = |what: &str| format!("lights[{i}].{what}");
            match *light {
                Light::Point {
                    position,
                    intensity,
                    ..
                } => {
                    point(position, || at("position"))?;
                    colour(intensity, || at("intensity"))?;
                }
                Light::Directional {
                    direction: d,
                    intensity,
                } => {
                    direction(d, || at("direction"))?;
                    colour(intensity, || at("intensity"))?;
                }
                Light::Spot {
                    position,
                    direction: d,
                    intensity,
                    cone,
                    ..
                } => {
                    point(position, || at("position"))?;
                    direction(d, || at("direction"))?;
                    colour(intensity, || at("intensity"))?;
                    let ok = match cone {
                        SpotCone::Warn {
                            exponent,
                            cutoff_degrees,
                        } => exponent >= 0.0 && cutoff_degrees > 0.0 && cutoff_degrees <= 90.0,
                        SpotCone::Smooth {
                            inner_degrees,
                            outer_degrees,
                        } => {
                            (0.0..=outer_degrees).contains(&inner_degrees)
                                && outer_degrees > 0.0
                                && outer_degrees <= 90.0
                        }
                    };
                    if !ok {
                        return Err(error(
                            at("cone"),
                            format!(
                                "{cone:?}: the angles must lie in (0, 90]°, inner ≤ outer, the exponent ≥ 0"
                            ),
                        ));
                    }
                }
            }
        }
        for (i, m) in self.materials.iter().enumerate() {
            let at = |what: &str| format!("materials[{i}].{what}");
            colour(m.ka, || at("ka"))?;
            colour(m.kd, || at("kd"))?;
            colour(m.ks, || at("ks"))?;
            colour(m.mirror, || at("mirror"))?;
            colour(m.emission, || at("emission"))?;
            if !(m.shininess.is_finite() && m.shininess >= 0.0) {
                return Err(error(
                    at("shininess"),
                    format!("{} must be finite and ≥ 0", m.shininess),
                ));
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            let at = |what: &str| format!("objects[{i}].{what}");
            if o.material as usize >= self.materials.len() {
                return Err(error(
                    at("material"),
                    format!(
                        "{} is not a material: the scene has {} (0 to {})",
                        o.material,
                        self.materials.len(),
                        self.materials.len() as i64 - 1
                    ),
                ));
            }
            match &o.shape {
                &Shape::Sphere { center, radius } => {
                    point(center, || at("center"))?;
                    if !(radius.is_finite() && radius > 0.0) {
                        return Err(error(
                            at("radius"),
                            format!("{radius} must be finite and > 0"),
                        ));
                    }
                }
                &Shape::Plane { point: p, normal } => {
                    point(p, || at("point"))?;
                    direction(normal, || at("normal"))?;
                }
                Shape::Mesh(mesh) => {
                    let n = mesh.positions.len();
                    if let Some((k, t)) = mesh
                        .triangles
                        .iter()
                        .enumerate()
                        .find(|(_, t)| t.iter().any(|&v| v as usize >= n))
                    {
                        return Err(error(
                            at(&format!("triangles[{k}]")),
                            format!("{t:?} indexes past the {n} vertices"),
                        ));
                    }
                    let lengths = [
                        ("normals", mesh.normals.len(), false),
                        ("uvs", mesh.uvs.len(), true),
                        ("colors", mesh.colors.len(), true),
                    ];
                    for (what, len, optional) in lengths {
                        if len != n && !(optional && len == 0) {
                            return Err(error(
                                at(what),
                                format!("{len} for {n} vertices: give one a vertex"),
                            ));
                        }
                    }
                    let polygons = mesh.polygons.len();
                    if polygons != 0 && polygons != mesh.triangles.len() {
                        return Err(error(
                            at("polygons"),
                            format!(
                                "{polygons} for {} triangles: one a triangle, or none",
                                mesh.triangles.len()
                            ),
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    fn validate_camera(&self) -> Result<(), SceneError> {
        let c = &self.camera;
        point(c.eye, || "camera.eye".into())?;
        point(c.target, || "camera.target".into())?;
        direction(c.up, || "camera.up".into())?;
        if Frame::from_look_at(c.eye, c.target, c.up).is_none() {
            return Err(error(
                "camera",
                "eye equals target, or up is parallel to the view direction",
            ));
        }
        if !(c.near.is_finite() && c.near > 0.0 && c.far.is_finite() && c.far > c.near) {
            return Err(error(
                "camera.near",
                format!(
                    "near {} and far {} must satisfy 0 < near < far",
                    c.near, c.far
                ),
            ));
        }
        match c.projection {
            Projection::Perspective => {
                if !(c.fov_y_degrees > 0.0 && c.fov_y_degrees < 180.0) {
                    return Err(error(
                        "camera.fov_y_degrees",
                        format!("{} must lie in (0, 180)", c.fov_y_degrees),
                    ));
                }
            }
            Projection::Orthographic { view_height } => {
                if !(view_height.is_finite() && view_height > 0.0) {
                    return Err(error(
                        "camera.projection",
                        format!("view_height {view_height} must be finite and > 0"),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Material, Mesh, Object};

    fn scene() -> Scene {
        let mut s = crate::io::parse_scene(crate::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
        s.image.width = 16;
        s.image.height = 9;
        s
    }

    /// Each kind of fault a hand-built scene may have is named by its place,
    /// and `try_render` refuses it instead of panicking.
    #[test]
    fn faults_are_named_by_their_place() {
        assert_eq!(scene().validate(), Ok(()));
        type Fault = Box<dyn Fn(&mut Scene)>;
        let cases: Vec<(&str, Fault)> = vec![
            ("image.width", Box::new(|s| s.image.width = 0)),
            ("image.samples", Box::new(|s| s.image.samples = 0)),
            ("camera", Box::new(|s| s.camera.target = s.camera.eye)),
            ("camera.near", Box::new(|s| s.camera.far = s.camera.near)),
            ("camera.eye", Box::new(|s| s.camera.eye.x = f32::NAN)),
            (
                "lights[0].intensity",
                Box::new(|s| {
                    if let Light::Point { intensity, .. } = &mut s.lights[0] {
                        *intensity = Rgb::splat(-1.0);
                    }
                }),
            ),
            (
                "materials[1].shininess",
                Box::new(|s| s.materials[1].shininess = f32::INFINITY),
            ),
            (
                "objects[0].material",
                Box::new(|s| s.objects[0].material = 99),
            ),
            (
                "objects[1].radius",
                Box::new(|s| {
                    if let Some(o) = s
                        .objects
                        .iter_mut()
                        .find(|o| matches!(o.shape, Shape::Sphere { .. }))
                    {
                        o.shape = Shape::Sphere {
                            center: Vec3::ZERO,
                            radius: 0.0,
                        };
                    }
                    let k = s
                        .objects
                        .iter()
                        .position(|o| matches!(o.shape, Shape::Sphere { .. }))
                        .unwrap();
                    s.objects.swap(1, k);
                }),
            ),
        ];
        for (place, fault) in cases {
            let mut s = scene();
            fault(&mut s);
            let e = s.validate().unwrap_err();
            assert_eq!(e.place, place, "{e}");
            assert!(crate::try_render(&s, &crate::NoProgress).is_err());
        }
    }

    #[test]
    fn a_mesh_indexes_only_its_own_vertices() {
        let mut s = scene();
        let mut mesh = Mesh::uv_sphere(Vec3::ZERO, 1.0, 12);
        mesh.triangles[5][1] = mesh.positions.len() as u32;
        s.materials.push(Material::default());
        s.objects.push(Object {
            name: "bad".into(),
            shape: Shape::Mesh(mesh.clone().into()),
            material: 0,
        });
        let k = s.objects.len() - 1;
        assert_eq!(
            s.validate().unwrap_err().place,
            format!("objects[{k}].triangles[5]")
        );
        mesh.triangles[5][1] = 0;
        mesh.normals.pop();
        s.objects[k].shape = Shape::Mesh(mesh.into());
        assert_eq!(
            s.validate().unwrap_err().place,
            format!("objects[{k}].normals")
        );
    }
}
