//! The `[image]`, `[camera]` and `[render]` tables.

use super::check::Ctx;
use super::raw::{RawCamera, RawImage, RawProjection, RawRender};
use crate::io::{ErrorKind, FileError};
use crate::scene::{
    Camera, ImageSettings, MAX_DEPTH, MAX_IMAGE_SIZE, MAX_SAMPLES, Projection, RenderSettings,
    Terms,
};

/// The `[image]` table.
pub(super) fn image(ctx: &Ctx, raw: Option<&RawImage>) -> Result<ImageSettings, FileError> {
    let mut image = ImageSettings::default();
    if let Some(i) = raw {
        if let Some(w) = &i.width {
            image.width = ctx.int_in(w, "width", 1, MAX_IMAGE_SIZE as i64)?;
        }
        if let Some(h) = &i.height {
            image.height = ctx.int_in(h, "height", 1, MAX_IMAGE_SIZE as i64)?;
        }
        if let Some(b) = &i.background {
            image.background = ctx.colour(b, "background", None)?;
        }
        if let Some(s) = &i.samples {
            image.samples = ctx.int_in(s, "samples", 1, MAX_SAMPLES as i64)?;
        }
        image.encoding = i.encoding.unwrap_or(image.encoding);
    }

    Ok(image)
}

/// The narrowest vertical field of view accepted, in degrees: both backends
/// agree down to 1e-9° (tested at 1e-3 … 1e-9), and break near 1e-11°.
pub(super) const MIN_FOV_DEGREES: f32 = 1e-6;

/// The `[camera]` table.
pub(super) fn camera(
    ctx: &Ctx,
    raw: Option<&RawCamera>,
    files: &super::MeshSource,
) -> Result<Camera, FileError> {
    if let Some(c) = raw
        && let Some(file) = &c.gltf
    {
        return gltf_camera(ctx, c, file, files);
    }
    if let Some(c) = raw
        && let Some(pick) = &c.gltf_camera
    {
        return Err(ctx.err(
            ErrorKind::Missing,
            &pick.span(),
            "`gltf_camera` picks a camera of the file named by `gltf`, and there is none",
            "add gltf = \"model.glb\" to [camera]",
        ));
    }
    let mut camera = Camera::default();
    // The defaults are positions of the file too.
    camera.eye = ctx.local(camera.eye.as_dvec3().to_array());
    camera.target = ctx.local(camera.target.as_dvec3().to_array());
    let mut camera_span = 0..0;
    if let Some(c) = raw {
        if let Some(v) = &c.eye {
            camera.eye = ctx.point(v, "eye")?;
            camera_span = v.span();
        }
        if let Some(v) = &c.target {
            camera.target = ctx.point(v, "target")?;
        }
        if let Some(v) = &c.up {
            camera.up = ctx.finite3(v, "up")?;
            if camera.up.length_squared() == 0.0 {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &v.span(),
                    "the up vector has zero length",
                    "give a direction such as [0, 1, 0]",
                ));
            }
            camera_span = v.span();
        }
        if let Some(v) = &c.fov {
            let f = *v.get_ref();
            if !(f > 0.0 && f < 180.0) {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &v.span(),
                    format!("fov must lie strictly between 0 and 180 degrees, not {f}"),
                    "use e.g. fov = 45.0",
                ));
            }
            if f < MIN_FOV_DEGREES {
                // Below about 1e-10° the projection's scale overflows what f32
                // positions can resolve and the rasterizer's image is wrong.
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &v.span(),
                    format!("fov = {f}° is too narrow to render (the smallest is {MIN_FOV_DEGREES}°)"),
                    "for an extreme telephoto view use projection = \"orthographic\" with view_height",
                ));
            }
            camera.fov_y_degrees = f;
        }
        if let Some(v) = &c.near {
            camera.near = ctx.positive(v, "near")?;
        }
        if let Some(v) = &c.far {
            camera.far = ctx.positive(v, "far")?;
            if camera.near >= camera.far {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &v.span(),
                    format!(
                        "near ({}) must be less than far ({})",
                        camera.near, camera.far
                    ),
                    "make near smaller than far",
                ));
            }
        }
        if camera.near >= camera.far {
            let span = c.near.as_ref().map(|n| n.span()).unwrap_or(0..0);
            return Err(ctx.err(
                ErrorKind::OutOfRange,
                &span,
                format!(
                    "near ({}) must be less than far ({})",
                    camera.near, camera.far
                ),
                "make near smaller than far",
            ));
        }
        if c.projection == Some(RawProjection::Orthographic) {
            let Some(h) = &c.view_height else {
                return Err(FileError::new(
                    ctx.path,
                    ctx.table_line("camera"),
                    "an orthographic camera needs `view_height`",
                    "add view_height = <world units> to [camera]",
                )
                .kind(ErrorKind::Missing));
            };
            camera.projection = Projection::Orthographic {
                view_height: ctx.positive(h, "view_height")?,
            };
        }
    }
    if crate::math::Frame::from_look_at(camera.eye, camera.target, camera.up).is_none() {
        return Err(ctx.err(
            ErrorKind::OutOfRange,
            &camera_span,
            "the camera is degenerate: eye equals target, or up is parallel to the view direction",
            "move the target away from the eye, or choose another up vector",
        ));
    }

    Ok(camera)
}

/// `[camera]` with `gltf = "FILE"`: a camera of that glTF file (relative to
/// the scene file), the first in its node hierarchy or the one `gltf_camera`
/// names (by name, or by index in the file's `cameras`), in the file's own
/// coordinates. The other camera keys would contradict it.
fn gltf_camera(
    ctx: &Ctx,
    c: &RawCamera,
    file: &super::raw::S<String>,
    files: &super::MeshSource,
) -> Result<Camera, FileError> {
    use super::raw::RawCameraPick;
    let others = [
        ("eye", c.eye.as_ref().map(|v| v.span())),
        ("target", c.target.as_ref().map(|v| v.span())),
        ("up", c.up.as_ref().map(|v| v.span())),
        ("fov", c.fov.as_ref().map(|v| v.span())),
        ("near", c.near.as_ref().map(|v| v.span())),
        ("far", c.far.as_ref().map(|v| v.span())),
        ("view_height", c.view_height.as_ref().map(|v| v.span())),
    ];
    if let Some((key, Some(span))) = others.iter().find(|(_, s)| s.is_some()) {
        return Err(ctx.err(
            ErrorKind::Conflict,
            span,
            format!("`{key}` contradicts `gltf`: the camera comes from the glTF file"),
            format!("remove `{key}`, or remove `gltf` to place the camera yourself"),
        ));
    }
    if c.projection.is_some() {
        return Err(FileError::new(
            ctx.path,
            ctx.table_line("camera"),
            "`projection` contradicts `gltf`: the camera comes from the glTF file",
            "remove `projection`",
        )
        .kind(ErrorKind::Conflict));
    }
    let Some(dir) = files.dir() else {
        return Err(ctx.err(
            ErrorKind::Unsupported,
            &file.span(),
            "`gltf` needs a scene file: the embedded scene has no folder to read it from",
            "write the scene to a file beside the glTF file",
        ));
    };
    let path = dir.join(file.get_ref());
    let (g, said) = crate::io::Warnings::collect(|w| crate::io::load_gltf(&path, 60.0, w));
    ctx.warnings.extend(said);
    let g = g.map_err(|e| {
        ctx.err(
            e.kind,
            &file.span(),
            format!("gltf '{}': {}", file.get_ref(), e.message),
            e.fix,
        )
    })?;
    let names = || {
        g.cameras
            .iter()
            .map(|(n, i, _)| format!("{} ({i})", n.as_deref().unwrap_or("unnamed")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let found = match c.gltf_camera.as_ref().map(|p| (p.get_ref(), p.span())) {
        None => g.cameras.first(),
        Some((RawCameraPick::Index(i), _)) => g.cameras.iter().find(|c| c.1 as i64 == *i),
        Some((RawCameraPick::Name(n), _)) => g.cameras.iter().find(|c| c.0.as_deref() == Some(n)),
    };
    match found {
        Some((_, _, camera)) => Ok(camera.clone()),
        None if g.cameras.is_empty() => Err(ctx.err(
            ErrorKind::Undefined,
            &file.span(),
            format!("'{}' places no camera in its scene", file.get_ref()),
            "remove `gltf` and give eye and target, or add a camera to the file",
        )),
        None => Err(ctx.err(
            ErrorKind::Undefined,
            &c.gltf_camera.as_ref().map_or(file.span(), |p| p.span()),
            format!(
                "'{}' has no such camera; it has: {}",
                file.get_ref(),
                names()
            ),
            "pick one of those by name or index",
        )),
    }
}

/// The `[render]` table.
pub(super) fn render(ctx: &Ctx, raw: Option<&RawRender>) -> Result<RenderSettings, FileError> {
    let mut render = RenderSettings::default();
    if let Some(r) = raw {
        render.backend = r.backend.unwrap_or(render.backend);
        render.shading = r.shading.unwrap_or(render.shading);
        render.cull_backfaces = r.cull_backfaces.unwrap_or(render.cull_backfaces);
        render.specular = r.specular.unwrap_or(render.specular);
        render.shadows = r.shadows.unwrap_or(render.shadows);
        if let Some(d) = &r.max_depth {
            render.max_depth = ctx.int_in(d, "max_depth", 0, MAX_DEPTH as i64)?;
        }
        if let Some(t) = &r.terms {
            let d = Terms::default();
            render.terms = Terms {
                ambient: t.ambient.unwrap_or(d.ambient),
                diffuse: t.diffuse.unwrap_or(d.diffuse),
                specular: t.specular.unwrap_or(d.specular),
                attenuation: t.attenuation.unwrap_or(d.attenuation),
                depth_cue: t.depth_cue.unwrap_or(d.depth_cue),
                mirror: t.mirror.unwrap_or(d.mirror),
                emission: t.emission.unwrap_or(d.emission),
            };
        }
    }

    Ok(render)
}
