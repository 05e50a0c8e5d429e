//! The `[materials.NAME]` tables.

use super::check::Ctx;
use super::raw::{RawCoef, RawMaterial, S};
use crate::io::{ErrorKind, FileError};
use crate::math::Rgb;
use crate::scene::{Material, MaterialId};
use std::collections::{BTreeMap, HashMap};

/// The `[materials.NAME]` tables, after the built-in `default` (id 0), and
/// the id of each name.
pub(super) fn materials(
    ctx: &Ctx,
    raw: &BTreeMap<String, S<RawMaterial>>,
) -> Result<(Vec<Material>, HashMap<String, MaterialId>), FileError> {
    let mut materials = vec![Material::default()];
    let mut material_ids: HashMap<String, MaterialId> = HashMap::new();
    for (name, m) in raw {
        let r = m.get_ref();
        let color = r
            .color
            .as_ref()
            .map(|c| ctx.colour(c, "color", Some(1.0)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let specular_color = r
            .specular_color
            .as_ref()
            .map(|c| ctx.colour(c, "specular_color", Some(1.0)))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let d = Material::default();
        let coef = |v: &Option<S<RawCoef>>, what: &str, default: Rgb| -> Result<Rgb, FileError> {
            Ok(v.as_ref()
                .map(|c| ctx.coef(c, what, Some(1.0)))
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
        });
        material_ids.insert(name.clone(), materials.len() as MaterialId - 1);
    }

    Ok((materials, material_ids))
}
