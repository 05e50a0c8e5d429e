//! The `[ambient]`, `[depth_cue]` and `[[lights]]` tables.

use super::MeshSource;
use super::check::Ctx;
use super::raw::{
    RawAmbient, RawAttenuation, RawCurve, RawDepthCue, RawField, RawLight, RawLightKind, S,
};
use crate::illumination::FitKind;
use crate::io::{ErrorKind, FileError, fit_ambient_file};
use crate::math::Rgb;
use crate::scene::{Ambient, AmbientField, Attenuation, DepthCue, DepthCueCurve, Light, SpotCone};

/// The `[ambient]` table.
pub(super) fn ambient(
    ctx: &Ctx,
    raw: Option<&RawAmbient>,
    source: &MeshSource,
) -> Result<Ambient, FileError> {
    let mut ambient = Ambient::default();
    if let Some(a) = raw {
        match (&a.intensity, &a.field) {
            (Some(_), Some(f)) => {
                return Err(ctx.err(
                    ErrorKind::Conflict,
                    &f.span(),
                    "[ambient] has both `intensity` and `field`",
                    "keep one of them",
                ));
            }
            (Some(i), None) => {
                ambient = Ambient::Constant(ctx.coef(i, "ambient intensity", None)?)
            }
            (None, Some(f)) => {
                ambient = Ambient::Field(ambient_field(ctx, f, source)?.shifted(ctx.origin))
            }
            (None, None) => {}
        }
    }

    Ok(ambient)
}

/// The `[depth_cue]` table; `None` when absent.
pub(super) fn depth_cue(
    ctx: &Ctx,
    raw: Option<&S<RawDepthCue>>,
) -> Result<Option<DepthCue>, FileError> {
    Ok(match raw {
        None => None,
        Some(d) => {
            let r = d.get_ref();
            let front = *r.front.get_ref();
            let back = *r.back.get_ref();
            if !front.is_finite() || !back.is_finite() || front >= back {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &r.back.span(),
                    format!("depth cue front ({front}) must be less than back ({back})"),
                    "make front < back (distances from the eye along the view axis)",
                ));
            }
            Some(DepthCue {
                color: r
                    .color
                    .as_ref()
                    .map(|c| ctx.colour(c, "depth cue color", None))
                    .transpose()?
                    .unwrap_or(Rgb::ZERO),
                front,
                back,
                front_scale: r
                    .front_scale
                    .as_ref()
                    .map(|v| ctx.unit(v, "front_scale"))
                    .transpose()?
                    .unwrap_or(1.0),
                back_scale: r
                    .back_scale
                    .as_ref()
                    .map(|v| ctx.unit(v, "back_scale"))
                    .transpose()?
                    .unwrap_or(0.0),
                curve: match (r.curve, &r.steepness) {
                    (Some(RawCurve::Sigmoid), k) => DepthCueCurve::Sigmoid {
                        steepness: k
                            .as_ref()
                            .map(|k| ctx.positive(k, "steepness"))
                            .transpose()?
                            .unwrap_or(crate::scene::DEFAULT_SIGMOID_STEEPNESS),
                    },
                    (_, Some(k)) => {
                        return Err(ctx.err(
                            ErrorKind::Conflict,
                            &k.span(),
                            "`steepness` applies only to curve = \"sigmoid\"",
                            "remove steepness, or set curve = \"sigmoid\"",
                        ));
                    }
                    (Some(RawCurve::Smoothstep), None) => DepthCueCurve::Smoothstep,
                    (Some(RawCurve::Linear) | None, None) => DepthCueCurve::Linear,
                },
            })
        }
    })
}

/// A key this kind of light cannot do without, or an error at the light's line.
fn required<'k, T>(
    ctx: &Ctx,
    light: &std::ops::Range<usize>,
    key: &'k Option<S<T>>,
    message: &str,
    fix: &str,
) -> Result<&'k S<T>, FileError> {
    key.as_ref()
        .ok_or_else(|| ctx.err(ErrorKind::Missing, light, message, fix))
}

/// The `[[lights]]` array.
pub(super) fn lights(ctx: &Ctx, raw: &[S<RawLight>]) -> Result<Vec<Light>, FileError> {
    let mut lights = Vec::new();
    for l in raw {
        let r = l.get_ref();
        let intensity = r
            .intensity
            .as_ref()
            .map(|i| ctx.coef(i, "light intensity", None))
            .transpose()?
            .unwrap_or(Rgb::ONE);
        let kind = r.kind.unwrap_or(RawLightKind::Point);
        if kind != RawLightKind::Spot {
            let cone_key = [
                ("exponent", &r.exponent),
                ("cutoff", &r.cutoff),
                ("inner_cone", &r.inner_cone),
                ("outer_cone", &r.outer_cone),
            ]
            .into_iter()
            .find_map(|(k, v)| v.as_ref().map(|v| (k, v.span())));
            if let Some((key, span)) = cone_key {
                return Err(ctx.err(
                    ErrorKind::Conflict,
                    &span,
                    format!("`{key}` belongs to a spot light's cone"),
                    format!("remove `{key}`, or set kind = \"spot\" with a direction"),
                ));
            }
        }
        // Point and spot lights attenuate with distance; none by default.
        let light_attenuation = || -> Result<Attenuation, FileError> {
            Ok(r.attenuation
                .as_ref()
                .map(|a| attenuation(ctx, a))
                .transpose()?
                .unwrap_or_default())
        };
        let span = l.span();
        lights.push(match kind {
            RawLightKind::Point => {
                let p = required(
                    ctx,
                    &span,
                    &r.position,
                    "a point light needs `position`",
                    "add position = [x, y, z], or kind = \"directional\" with a direction",
                )?;
                if let Some(d) = &r.direction {
                    return Err(ctx.err(
                        ErrorKind::Conflict,
                        &d.span(),
                        "a point light shines every way and has no `direction`",
                        "remove `direction`, or use kind = \"directional\" (a light at infinity, without position)",
                    ));
                }
                Light::Point {
                    position: ctx.point(p, "light position")?,
                    intensity,
                    attenuation: light_attenuation()?,
                }
            }
            RawLightKind::Spot => {
                let p = required(
                    ctx,
                    &span,
                    &r.position,
                    "a spot light needs `position`",
                    "add position = [x, y, z], where the light is",
                )?;
                let d = required(
                    ctx,
                    &span,
                    &r.direction,
                    "a spot light needs `direction`, its axis",
                    "add direction = [x, y, z], from the light into the scene",
                )?;
                Light::Spot {
                    position: ctx.point(p, "light position")?,
                    direction: unit_direction(ctx, d)?,
                    intensity,
                    attenuation: light_attenuation()?,
                    cone: spot_cone(ctx, l)?,
                }
            }
            RawLightKind::Directional => {
                let d = required(
                    ctx,
                    &span,
                    &r.direction,
                    "a directional light needs `direction`",
                    "add direction = [x, y, z], the way the light travels",
                )?;
                if let Some(p) = &r.position {
                    return Err(ctx.err(
                        ErrorKind::Conflict,
                        &p.span(),
                        "a directional light is at infinity and has no `position`",
                        "remove `position`, or use kind = \"point\" without `direction`",
                    ));
                }
                let direction = unit_direction(ctx, d)?;
                if let Some(a) = &r.attenuation {
                    return Err(ctx.err(
                        ErrorKind::Conflict,
                        &a.span(),
                        "a directional light has no attenuation (f_att = 1)",
                        "remove `attenuation` or use a point light",
                    ));
                }
                Light::Directional {
                    direction,
                    intensity,
                }
            }
        });
    }

    Ok(lights)
}

fn unit_direction(ctx: &Ctx, d: &S<[f32; 3]>) -> Result<glam::Vec3, FileError> {
    ctx.finite3(d, "light direction")?
        .try_normalize()
        .ok_or_else(|| {
            ctx.err(
                ErrorKind::OutOfRange,
                &d.span(),
                "the light direction has zero length",
                "give a direction such as [0, -1, 0]",
            )
        })
}

/// A spot light's cone: Warn's (`exponent`, `cutoff`) or glTF's (`inner_cone`,
/// `outer_cone`), never both; angles in degrees.
fn spot_cone(ctx: &Ctx, l: &S<RawLight>) -> Result<SpotCone, FileError> {
    let r = l.get_ref();
    let warn = r.exponent.as_ref().or(r.cutoff.as_ref());
    let smooth = r.inner_cone.as_ref().or(r.outer_cone.as_ref());
    let angle = |v: &S<f32>, key: &str, lo_open: bool| -> Result<f32, FileError> {
        let a = *v.get_ref();
        let low_ok = if lo_open { a > 0.0 } else { a >= 0.0 };
        if !(a.is_finite() && low_ok && a <= 90.0) {
            let range = if lo_open { "(0, 90]" } else { "[0, 90]" };
            return Err(ctx.err(
                ErrorKind::OutOfRange,
                &v.span(),
                format!("{key} must lie in {range} degrees, not {a}"),
                format!("give {key} in degrees from the axis, e.g. 30"),
            ));
        }
        Ok(a)
    };
    match (warn, smooth) {
        (Some(_), Some(s)) => Err(ctx.err(
            ErrorKind::Conflict,
            &s.span(),
            "a spot light has both Warn's cone (exponent, cutoff) and glTF's (inner_cone, outer_cone)",
            "keep one form: exponent and cutoff, or inner_cone and outer_cone",
        )),
        (None, None) => Err(ctx.err(
            ErrorKind::Missing,
            &l.span(),
            "a spot light needs a cone",
            "add cutoff = 30.0 (degrees; with exponent = p for cos(α)^p), or inner_cone and outer_cone",
        )),
        (Some(_), None) => {
            let Some(c) = &r.cutoff else {
                return Err(ctx.err(
                    ErrorKind::Missing,
                    &l.span(),
                    "a spot light with `exponent` needs `cutoff`, the cone's half-angle",
                    "add cutoff = 30.0 (degrees, in (0, 90])",
                ));
            };
            let cutoff_degrees = angle(c, "cutoff", true)?;
            let exponent = match &r.exponent {
                None => 0.0,
                Some(e) => {
                    let p = *e.get_ref();
                    if !(p.is_finite() && p >= 0.0) {
                        return Err(ctx.err(
                            ErrorKind::OutOfRange,
                            &e.span(),
                            format!("exponent must be a finite number ≥ 0, not {p}"),
                            "give the spot exponent p of cos(α)^p, e.g. 8",
                        ));
                    }
                    p
                }
            };
            Ok(SpotCone::Warn {
                exponent,
                cutoff_degrees,
            })
        }
        (None, Some(_)) => {
            let Some(o) = &r.outer_cone else {
                return Err(ctx.err(
                    ErrorKind::Missing,
                    &l.span(),
                    "a spot light with `inner_cone` needs `outer_cone`",
                    "add outer_cone (degrees, larger than inner_cone, at most 90)",
                ));
            };
            let outer_degrees = angle(o, "outer_cone", true)?;
            let inner_degrees = match &r.inner_cone {
                None => 0.0,
                Some(i) => angle(i, "inner_cone", false)?,
            };
            if inner_degrees >= outer_degrees {
                let span = r.inner_cone.as_ref().map(|i| i.span()).unwrap_or(o.span());
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &span,
                    format!(
                        "inner_cone ({inner_degrees}) must be less than outer_cone ({outer_degrees})"
                    ),
                    "make 0 ≤ inner_cone < outer_cone ≤ 90 (degrees)",
                ));
            }
            Ok(SpotCone::Smooth {
                inner_degrees,
                outer_degrees,
            })
        }
    }
}

fn attenuation(ctx: &Ctx, a: &S<RawAttenuation>) -> Result<Attenuation, FileError> {
    match a.get_ref() {
        RawAttenuation::Named(n) => match n.as_str() {
            "none" => Ok(Attenuation::None),
            "inverse" => Ok(Attenuation::Inverse),
            "inverse-square" => Ok(Attenuation::InverseSquare),
            other => Err(ctx.err(
                ErrorKind::OutOfRange,
                &a.span(),
                format!("unknown attenuation '{other}'"),
                "use \"none\", \"inverse\", \"inverse-square\" or { c1 = 1.0, c2 = 0.0, c3 = 0.0 }",
            )),
        },
        RawAttenuation::Coefficients {
            c1: None,
            c2: None,
            c3: None,
            range: Some(range),
        } => {
            if !(range.is_finite() && *range > 0.0) {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &a.span(),
                    format!("attenuation range must be a finite number > 0, not {range}"),
                    "give the distance at which the light reaches zero, e.g. { range = 10.0 }",
                ));
            }
            Ok(Attenuation::Windowed { range: *range })
        }
        RawAttenuation::Coefficients { range: Some(_), .. } => Err(ctx.err(
            ErrorKind::Conflict,
            &a.span(),
            "attenuation has both `range` and coefficients c1, c2, c3",
            "use { range = R } (glTF's windowed 1/d²) or { c1, c2, c3 }, not both",
        )),
        RawAttenuation::Coefficients { c1, c2, c3, .. } => {
            let (c1, c2, c3) = (c1.unwrap_or(1.0), c2.unwrap_or(0.0), c3.unwrap_or(0.0));
            let all = [c1, c2, c3];
            if all.iter().any(|c| !c.is_finite() || *c < 0.0) || all.iter().all(|c| *c == 0.0) {
                return Err(ctx.err(
                    ErrorKind::OutOfRange,
                    &a.span(),
                    format!(
                        "attenuation coefficients ({c1}, {c2}, {c3}) must be finite, ≥ 0 and not all 0"
                    ),
                    "use e.g. { c1 = 1.0, c2 = 0.05, c3 = 0.01 }",
                ));
            }
            Ok(Attenuation::Safe { c1, c2, c3 })
        }
    }
}

fn ambient_field(
    ctx: &Ctx,
    f: &S<RawField>,
    source: &MeshSource,
) -> Result<AmbientField, FileError> {
    let r = f.get_ref();
    if r.fit.is_some() || r.samples.is_some() {
        return fitted_ambient_field(ctx, f, source);
    }
    let (Some(cr), Some(cg), Some(cb)) = (&r.r, &r.g, &r.b) else {
        return Err(ctx.err(
            ErrorKind::Missing,
            &f.span(),
            "an ambient field needs coefficient lists r, g and b",
            "field = { r = [c0, cx, cy, cz], g = [...], b = [...] }",
        ));
    };
    let len = cr.len();
    if cg.len() != len || cb.len() != len || !(len == 4 || len == 10) {
        return Err(ctx.err(
            ErrorKind::OutOfRange,
            &f.span(),
            "r, g and b must each have 4 (linear) or 10 (quadratic) coefficients",
            "linear: [c0, cx, cy, cz]; quadratic adds [cxx, cyy, czz, cxy, cyz, czx]",
        ));
    }
    if cr.iter().chain(cg).chain(cb).any(|c| !c.is_finite()) {
        return Err(ctx.err(
            ErrorKind::OutOfRange,
            &f.span(),
            "an ambient field coefficient is NaN or infinite",
            "use finite numbers",
        ));
    }
    Ok(if len == 4 {
        AmbientField::Linear([cr, cg, cb].map(|c| [c[0], c[1], c[2], c[3]]))
    } else {
        AmbientField::Quadratic([cr, cg, cb].map(|c| std::array::from_fn(|i| c[i])))
    })
}

/// `field = { fit = "linear" | "quadratic", samples = "room.csv" }`: the CSV
/// is read relative to the scene file and fitted by least squares.
fn fitted_ambient_field(
    ctx: &Ctx,
    f: &S<RawField>,
    source: &MeshSource,
) -> Result<AmbientField, FileError> {
    let r = f.get_ref();
    let example = "field = { fit = \"linear\", samples = \"room.csv\" }";
    let (Some(fit), Some(samples)) = (&r.fit, &r.samples) else {
        return Err(if r.fit.is_some() {
            ctx.err(
                ErrorKind::Missing,
                &f.span(),
                "an ambient field with `fit` needs `samples`, the CSV file of measurements",
                format!("name the file: {example}"),
            )
        } else {
            ctx.err(
                ErrorKind::Missing,
                &f.span(),
                "an ambient field with `samples` needs `fit`",
                format!("add fit = \"linear\" or fit = \"quadratic\": {example}"),
            )
        });
    };
    if r.r.is_some() || r.g.is_some() || r.b.is_some() {
        return Err(ctx.err(
            ErrorKind::Conflict,
            &f.span(),
            "an ambient field has both `samples` to fit and coefficients r, g, b",
            "keep one: either fit and samples, or the coefficient lists",
        ));
    }
    let kind = match fit.as_str() {
        "linear" => FitKind::Linear,
        "quadratic" => FitKind::Quadratic,
        other => {
            return Err(ctx.err(
                ErrorKind::OutOfRange,
                &f.span(),
                format!("unknown ambient fit '{other}'"),
                "use fit = \"linear\" (4 coefficients a channel) or fit = \"quadratic\" (10)",
            ));
        }
    };
    let Some(dir) = source.dir() else {
        return Err(ctx.err(
            ErrorKind::Unsupported,
            &f.span(),
            "this scene has no folder, so its samples file cannot be found",
            "save the scene to a file beside the samples and load it from there, or paste \
             the coefficients that `illume fit-ambient` prints",
        ));
    };
    let line = ctx.line(&f.span());
    fit_ambient_file(&dir.join(samples), kind)
        .map(|fit| fit.field)
        .map_err(|e| FileError {
            fix: format!(
                "{} (the samples are named at {}:{line})",
                e.fix,
                ctx.path.display()
            ),
            ..e
        })
}
