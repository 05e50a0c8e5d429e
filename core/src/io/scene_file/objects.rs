//! The `[[objects]]` array: spheres, planes and meshes, with their
//! transforms; mesh files are loaded here.

use super::check::Ctx;
use super::check::FAR_FROM_ORIGIN;
use super::raw::{RawCoef, RawObject, S};
use super::{MeshSource, TEAPOT_OBJ};
use crate::io::{ErrorKind, FileError, MeshPart, Warnings, load_mesh, load_obj};
use crate::math::Transform;
use crate::scene::{Material, MaterialId, Object, Shape};
use glam::{DMat4, DQuat, DVec3, Vec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The `[[objects]]` array; materials that meshes bring are appended to `materials`.
pub(super) fn objects(
    ctx: &Ctx,
    raw: &[S<RawObject>],
    material_ids: &HashMap<String, MaterialId>,
    materials: &mut Vec<Material>,
    meshes: &MeshSource,
    eye: Vec3,
) -> Result<Vec<Object>, FileError> {
    let mut objects = Vec::new();
    for (index, o) in raw.iter().enumerate() {
        let r = o.get_ref();
        let name = r
            .name
            .clone()
            .unwrap_or_else(|| format!("object {}", index + 1));
        let material = match &r.material {
            Some(m) => Some(*material_ids.get(m.get_ref()).ok_or_else(|| {
                let mut known: Vec<&str> = material_ids.keys().map(|s| s.as_str()).collect();
                known.sort();
                ctx.err(
                    ErrorKind::Undefined,
                    &m.span(),
                    format!("material '{}' is not defined", m.get_ref()),
                    if known.is_empty() {
                        "define it in a [materials.NAME] table".to_string()
                    } else {
                        format!(
                            "define [materials.{}] or use one of: {}",
                            m.get_ref(),
                            known.join(", ")
                        )
                    },
                )
            })?),
            None => None,
        };
        // The translation as written (f64), and the transform with the
        // translation relative to the scene's origin (f32).
        let translate64 = r
            .transform
            .as_ref()
            .and_then(|t| t.get_ref().translate)
            .map_or(DVec3::ZERO, DVec3::from);
        let transform = match &r.transform {
            Some(t) => {
                let tr = t.get_ref();
                let scale = tr.scale.map(RawCoef::rgb).unwrap_or(Vec3::ONE);
                let transform = Transform {
                    translate: ctx.local(translate64.to_array()),
                    rotate_degrees: Vec3::new(
                        tr.rotate_x.unwrap_or(0.0),
                        tr.rotate_y.unwrap_or(0.0),
                        tr.rotate_z.unwrap_or(0.0),
                    ),
                    scale,
                };
                if !(transform.translate.is_finite()
                    && transform.rotate_degrees.is_finite()
                    && scale.is_finite())
                    || scale.abs().min_element() == 0.0
                {
                    return Err(ctx.err(
                        ErrorKind::OutOfRange,
                        &t.span(),
                        "the transform has a NaN, infinite or zero-scale component",
                        "use finite numbers and a non-zero scale",
                    ));
                }
                transform
            }
            None => Transform {
                translate: ctx.local([0.0; 3]),
                ..Transform::default()
            },
        };
        let shapes = [r.sphere.is_some(), r.plane.is_some(), r.mesh.is_some()]
            .iter()
            .filter(|&&b| b)
            .count();
        if shapes != 1 {
            return Err(ctx.err(
                ErrorKind::Missing,
                &o.span(),
                format!(
                    "{name} must have exactly one of `sphere`, `plane` or `mesh` (it has {shapes})"
                ),
                "give each [[objects]] entry one shape",
            ));
        }
        let m = transform.to_world_from_object();
        // Far from the origin (the scene's, or the file's when the scene has
        // none), a position is placed in f64 and only then rounded to f32;
        // near it, in f32 as it always was (the same bits).
        let far = |p: DVec3| {
            ctx.origin != DVec3::ZERO
                || p.abs().max_element() >= FAR_FROM_ORIGIN
                || translate64.abs().max_element() >= FAR_FROM_ORIGIN
        };
        let place = |p: [f64; 3]| -> Vec3 {
            let p = DVec3::from(p);
            if far(p) {
                ctx.local(
                    world_from_object64(&transform, translate64)
                        .transform_point3(p)
                        .to_array(),
                )
            } else {
                m.transform_point3(p.as_vec3())
            }
        };
        if let Some(s) = &r.sphere {
            let raw_s = s.get_ref();
            let center = place(raw_s.center);
            if !(center.is_finite() && raw_s.radius.is_finite() && raw_s.radius > 0.0) {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &s.span(),
                    "a sphere needs a finite center and a radius > 0",
                    "e.g. sphere = { center = [0, 1, 0], radius = 0.5 }",
                ));
            }
            let sc = transform.scale.abs();
            if sc.max_element() - sc.min_element() > 1e-6 * sc.max_element() {
                return Err(ctx.err(
                    ErrorKind::Conflict,
                    &s.span(),
                    "a sphere cannot be scaled unevenly",
                    "use one scale factor, or a mesh for an ellipsoid",
                ));
            }
            // f32's step where the sphere lies, against the smaller of its
            // radius and its surface's distance from the eye (a planet seen
            // from near its ground needs the step far below that distance).
            let radius = (raw_s.radius * sc.x) as f64;
            let reach = center.abs().max_element() + raw_s.radius * sc.x;
            let surface = ((center.as_dvec3() - eye.as_dvec3()).length() - radius).abs();
            if crate::scene::ulp(reach) as f64 > 1e-3 * radius.min(surface.max(1e-30)) {
                ctx.warnings.warn(
                    ctx.path,
                    Some(ctx.line(&s.span())),
                    "far-precision",
                    format!(
                        "a sphere of radius {radius:.3e} reaches {reach:.3e} from the scene's \
                         origin, where 32-bit floats step by {:.3e}, more than a thousandth of its \
                         radius or of its distance from the eye ({surface:.3e}): its surface is \
                         placed only that finely",
                        crate::scene::ulp(reach)
                    ),
                    "rendered as it is; for a surface seen from near by, a plane or a smaller \
                     sphere keeps its precision",
                );
            }
            objects.push(Object {
                name,
                shape: Shape::Sphere {
                    center,
                    radius: raw_s.radius * sc.x,
                },
                material: material.unwrap_or(0),
            });
        } else if let Some(p) = &r.plane {
            let raw_p = p.get_ref();
            let point = place(raw_p.point);
            let normal = Vec3::from(raw_p.normal);
            let Some(normal) = normal.try_normalize().filter(|_| point.is_finite()) else {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &p.span(),
                    "a plane needs a finite point and a non-zero normal",
                    "e.g. plane = { point = [0, 0, 0], normal = [0, 1, 0] }",
                ));
            };
            objects.push(Object {
                name,
                shape: Shape::Plane {
                    point,
                    normal: (transform.to_normal_matrix() * normal).normalize(),
                },
                material: material.unwrap_or(0),
            });
        } else if let Some(mesh_path) = &r.mesh {
            let crease = match &r.crease_angle {
                Some(c) => {
                    let a = *c.get_ref();
                    if !(0.0..=180.0).contains(&a) {
                        return Err(ctx.err(
                            ErrorKind::OutOfRange,
                            &c.span(),
                            format!("crease_angle must lie in [0, 180] degrees, not {a}"),
                            "use e.g. crease_angle = 60.0",
                        ));
                    }
                    a
                }
                None => 60.0,
            };
            let parts = load_object_mesh(ctx, mesh_path, meshes, crease, material.is_none())?;
            for part in parts {
                let MeshPart {
                    name: part_name,
                    mut mesh,
                    material: file_material,
                    origin: mesh_origin,
                } = part;
                // A mesh stored relative to a far point of its own: that
                // point placed in f64, the vertices relative to it in f32.
                let mut placed = transform;
                if mesh_origin != DVec3::ZERO {
                    placed.translate = ctx.local(
                        world_from_object64(&transform, translate64)
                            .transform_point3(mesh_origin)
                            .to_array(),
                    );
                }
                mesh.transform(&placed);
                if let Some(w) = crate::io::precision_warning(
                    &mesh,
                    &format!("mesh '{}'", mesh_path.get_ref()),
                    ctx.path,
                    Some(ctx.line(&mesh_path.span())),
                ) {
                    ctx.warnings.add(w);
                }
                let id = match (material, file_material) {
                    (Some(id), _) => id,
                    (None, Some(mut fm)) => {
                        fm.name = format!("{}:{}", mesh_path.get_ref(), fm.name);
                        materials.push(fm);
                        materials.len() as MaterialId - 1
                    }
                    (None, None) => 0,
                };
                objects.push(Object {
                    name: if part_name == "default" {
                        name.clone()
                    } else {
                        format!("{name}/{part_name}")
                    },
                    shape: Shape::Mesh(mesh.into()),
                    material: id,
                });
            }
        }
    }

    Ok(objects)
}

fn load_object_mesh(
    ctx: &Ctx,
    mesh_path: &S<String>,
    source: &MeshSource,
    crease: f32,
    materials: bool,
) -> Result<Vec<MeshPart>, FileError> {
    let rel = PathBuf::from(mesh_path.get_ref());
    let wrap = |e: FileError| {
        // Keep the mesh file's own location, and say which scene line asked for it.
        FileError {
            fix: format!(
                "{} (the mesh is named at {}:{})",
                e.fix,
                ctx.path.display(),
                ctx.line(&mesh_path.span())
            ),
            ..e
        }
    };
    match source {
        // A mesh a program holds in memory: its loader answers for the name.
        MeshSource::Program { load, .. }
            if mesh_path
                .get_ref()
                .starts_with(crate::io::MEMORY_MESH_PREFIX) =>
        {
            let (parts, said) = Warnings::collect(|w| load(&rel, crease, materials, w));
            ctx.warnings.extend(said);
            parts.map_err(wrap)
        }
        MeshSource::Program { dir, load } => {
            let files = dir.map_or(MeshSource::Embedded, |dir| MeshSource::Loader(dir, load));
            load_object_mesh(ctx, mesh_path, &files, crease, materials)
        }
        MeshSource::Dir(dir) | MeshSource::Loader(dir, _) => {
            let full = dir.join(&rel);
            if full.is_dir() {
                return Err(ctx.err(
                    ErrorKind::Unreadable,
                    &mesh_path.span(),
                    format!(
                        "mesh path '{}' is a folder, not a mesh file (looked at {})",
                        rel.display(),
                        full.display()
                    ),
                    "name the .obj or .ply file inside it",
                ));
            }
            if !full.is_file() {
                return Err(ctx.err(
                    ErrorKind::Missing,
                    &mesh_path.span(),
                    format!(
                        "mesh file '{}' does not exist (looked for {})",
                        rel.display(),
                        full.display()
                    ),
                    "check the path; it is relative to the scene file",
                ));
            }
            // Each load reports to a collector of its own, merged into the
            // scene's: a file read twice (another crease angle) is said once.
            let (parts, said) = Warnings::collect(|w| match source {
                MeshSource::Loader(_, load) => load(&full, crease, materials, w),
                _ => load_mesh(&full, crease, materials, w),
            });
            ctx.warnings.extend(said);
            parts.map_err(wrap)
        }
        MeshSource::Embedded => {
            if rel.file_name().and_then(|n| n.to_str()) == Some("teapot.obj") {
                load_obj(
                    TEAPOT_OBJ,
                    Path::new("<embedded teapot.obj>"),
                    crease,
                    None,
                    ctx.warnings,
                )
                .map_err(wrap)
            } else {
                Err(ctx.err(
                    ErrorKind::Undefined,
                    &mesh_path.span(),
                    format!("'{}' is not an embedded mesh", rel.display()),
                    "the embedded scene can only use teapot.obj",
                ))
            }
        }
    }
}

/// `transform`'s matrix in f64: its rotation and scale (as the scene file
/// gave them, in f32) and the translation `translate` as written.
fn world_from_object64(transform: &Transform, translate: DVec3) -> DMat4 {
    let r = transform.rotate_degrees.as_dvec3() * (std::f64::consts::PI / 180.0);
    let rotation =
        DQuat::from_rotation_z(r.z) * DQuat::from_rotation_y(r.y) * DQuat::from_rotation_x(r.x);
    DMat4::from_scale_rotation_translation(transform.scale.as_dvec3(), rotation, translate)
}
