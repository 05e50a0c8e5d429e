//! The `[materials.NAME]` tables.

use super::MeshSource;
use super::check::{Ctx, MAX_COEFFICIENT};
use super::raw::{RawCoef, RawMaterial, RawWrap, S};
use crate::io::{ErrorKind, FileError, load_texture};
use crate::math::Rgb;
use crate::scene::{Material, MaterialId, MaterialMaps, TextureMap, Wrap};
use std::collections::{BTreeMap, HashMap};

/// The `[materials.NAME]` tables, after the built-in `default` (id 0), and
/// the id of each name.
pub(super) fn materials(
    ctx: &Ctx,
    raw: &BTreeMap<String, S<RawMaterial>>,
    files: &MeshSource,
) -> Result<(Vec<Material>, HashMap<String, MaterialId>), FileError> {
    let mut materials = vec![Material::default()];
    let mut material_ids: HashMap<String, MaterialId> = HashMap::new();
    for (name, m) in raw {
        let r = m.get_ref();
        let color = r
            .color
            .as_ref()
            .map(|c| ctx.colour(c, "color", Some(MAX_COEFFICIENT)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let specular_color = r
            .specular_color
            .as_ref()
            .map(|c| ctx.colour(c, "specular_color", Some(MAX_COEFFICIENT)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let d = Material::default();
        let coef = |v: &Option<S<RawCoef>>, what: &str, default: Rgb| -> Result<Rgb, FileError> {
            Ok(v.as_ref()
                .map(|c| ctx.coef(c, what, Some(MAX_COEFFICIENT)))
                .transpose()?
                .unwrap_or(default))
        };
        let shininess = match &r.shininess {
            Some(s) => {
                let n = *s.get_ref();
                if !(n.is_finite() && n >= 0.0) {
                    return Err(ctx.err(
                        ErrorKind::OutOfRange,
                        &s.span(),
                        format!("shininess must be a finite number ≥ 0, not {n}"),
                        "use e.g. shininess = 40.0",
                    ));
                }
                n
            }
            None => d.shininess,
        };
        materials.push(Material {
            name: name.clone(),
            ka: coef(&r.ka, "ka", d.ka)? * color,
            kd: coef(&r.kd, "kd", d.kd)? * color,
            ks: coef(&r.ks, "ks", d.ks)? * specular_color,
            shininess,
            mirror: coef(&r.mirror, "mirror", d.mirror)?,
            specular: r.specular,
            emission: r
                .emission
                .as_ref()
                .map(|e| ctx.coef(e, "emission", None))
                .transpose()?
                .unwrap_or(Rgb::ZERO),
            unlit: r.unlit.unwrap_or(false),
            maps: maps(ctx, r, files)?,
        });
        material_ids.insert(name.clone(), materials.len() as MaterialId - 1);
    }

    Ok((materials, material_ids))
}

/// A material's `texture`, `ambient_texture` and `specular_texture`, read
/// relative to the scene file, with its `texture_wrap`.
fn maps(ctx: &Ctx, r: &RawMaterial, files: &MeshSource) -> Result<MaterialMaps, FileError> {
    let wrap = match r.texture_wrap.unwrap_or(RawWrap::Repeat) {
        RawWrap::Repeat => Wrap::Repeat,
        RawWrap::Clamp => Wrap::Clamp,
        RawWrap::Mirror => Wrap::Mirror,
    };
    let map = |key: &str, v: &Option<S<String>>| -> Result<Option<TextureMap>, FileError> {
        let Some(name) = v else { return Ok(None) };
        let Some(dir) = files.dir() else {
            return Err(ctx.err(
                ErrorKind::Unsupported,
                &name.span(),
                format!(
                    "`{key}` needs a scene file: the embedded scene has no folder to read it from"
                ),
                "write the scene to a file beside the texture and render that file",
            ));
        };
        let path = dir.join(name.get_ref());
        let texture = load_texture(&path).map_err(|e| {
            ctx.err(
                e.kind,
                &name.span(),
                format!("{key} '{}': {}", name.get_ref(), e.message),
                e.fix,
            )
        })?;
        Ok(Some(TextureMap {
            texture,
            wrap: [wrap; 2],
            source: path.display().to_string(),
            transform: None,
        }))
    };
    Ok(MaterialMaps {
        ambient: map("ambient_texture", &r.ambient_texture)?,
        diffuse: map("texture", &r.texture)?,
        specular: map("specular_texture", &r.specular_texture)?,
    })
}
