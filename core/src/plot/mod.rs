//! Curve plots for teaching: distance attenuation f_att(d), the depth-cue
//! scale s_o(z), and the intensity along one scanline of a rendered film.
//!
//! Every number plotted comes from the library's one implementation
//! ([`illumination::attenuation`], [`DepthCue::scale`], the film's pixels);
//! this module only samples and draws. Charts are built as plain data
//! ([`Chart`]) and written as SVG by [`Chart::to_svg`]; the command line
//! rasterizes them to PNG (resvg, a front end's dependency, not the core's).
//! Depends on `scene`, `illumination` and `film`.

mod chart;

pub use chart::{Axis, Chart, Guide, Panel, Series, Stroke, escape, power_of_ten};

use crate::film::Film;
use crate::illumination::{self, MIN_LIGHT_DISTANCE};
use crate::scene::{
    Attenuation, DEFAULT_SIGMOID_STEEPNESS, DepthCue, DepthCueCurve, Light, Scene, Shape,
};
use glam::Vec3;

/// Why a plot cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// A depth-cue plot of a scene without `[depth_cue]`.
    #[error("the scene has no [depth_cue] table, so there is no s_o(z) to plot")]
    NoDepthCue,
    /// A scanline below the image.
    #[error("row {row} is outside the image, whose rows are 0 to {}", .height.saturating_sub(1))]
    RowOutOfRange {
        /// The row asked for.
        row: u32,
        /// The image height.
        height: u32,
    },
}

/// The colours of successive curves (colour-blind-safe, after Okabe and Ito).
pub const PALETTE: [&str; 7] = [
    "#0072b2", "#d55e00", "#009e73", "#cc79a7", "#e69f00", "#56b4e9", "#000000",
];

/// The size of a one-panel chart.
pub const CHART_SIZE: (u32, u32) = (900, 540);
/// The size of the two-panel attenuation chart.
pub const WIDE_CHART_SIZE: (u32, u32) = (1200, 560);

/// One attenuation curve to plot: a legend label and the form.
#[derive(Clone, Debug, PartialEq)]
pub struct AttenuationCurve {
    /// The legend entry.
    pub label: String,
    /// The form and constants.
    pub attenuation: Attenuation,
}

/// The formula of an attenuation form, as a legend shows it.
pub fn attenuation_formula(att: Attenuation) -> String {
    match att {
        Attenuation::None => "none: f = 1".into(),
        Attenuation::Inverse => "1/d".into(),
        Attenuation::InverseSquare => "1/d²".into(),
        Attenuation::Windowed { range } => format!("clamp(1 − (d/{range})⁴, 0, 1)²/d²"),
        Attenuation::Safe { c1, c2, c3 } => {
            let mut terms = Vec::new();
            if c1 != 0.0 {
                terms.push(format!("{c1}"));
            }
            if c2 != 0.0 {
                terms.push(format!("{c2}·d"));
            }
            if c3 != 0.0 {
                terms.push(format!("{c3}·d²"));
            }
            format!("min(1/({}), 1)", terms.join(" + "))
        }
    }
}

/// The point lights of a scene as curves, labelled `light i (x, y, z): formula`.
pub fn scene_attenuation_curves(scene: &Scene) -> Vec<AttenuationCurve> {
    scene
        .lights
        .iter()
        .enumerate()
        // A spot light is a point light for f_att(d) (its cone is f_spot).
        .filter_map(|(i, light)| {
            let (position, attenuation) = (light.position()?, light.attenuation()?);
            Some(AttenuationCurve {
                label: format!(
                    "light {i} at ({}, {}, {}): {}",
                    position.x,
                    position.y,
                    position.z,
                    attenuation_formula(attenuation)
                ),
                attenuation,
            })
        })
        .collect()
}

/// The nearest and farthest distances from any point light of `scene` to
/// its objects (spheres, meshes' boxes; planes give a nearest distance only).
pub fn light_distance_range(scene: &Scene) -> Option<(f64, f64)> {
    let mut near = f64::INFINITY;
    let mut far: f64 = 0.0;
    for light in &scene.lights {
        let Some(l) = &light.position() else {
            continue;
        };
        for object in &scene.objects {
            let (n, f) = match &object.shape {
                Shape::Sphere { center, radius } => {
                    let d = center.distance(*l);
                    ((d - radius).max(0.0), Some(d + radius))
                }
                Shape::Plane { point, normal } => ((*l - *point).dot(*normal).abs(), None),
                Shape::Mesh(mesh) => {
                    let b = mesh.bounds();
                    let nearest = l.clamp(b.min, b.max).distance(*l);
                    let farthest = (0..8)
                        .map(|k| {
                            let corner = Vec3::new(
                                if k & 1 == 0 { b.min.x } else { b.max.x },
                                if k & 2 == 0 { b.min.y } else { b.max.y },
                                if k & 4 == 0 { b.min.z } else { b.max.z },
                            );
                            corner.distance(*l)
                        })
                        .fold(0.0, f32::max);
                    (nearest, Some(farthest))
                }
            };
            near = near.min(n as f64);
            if let Some(f) = f {
                far = far.max(f as f64);
            }
        }
    }
    (near.is_finite() && far > 0.0).then_some((near, far.max(near)))
}

/// The smallest of 1, 2, 2.5, 5 times a power of ten that is ≥ `v`.
fn nice_ceil(v: f64) -> f64 {
    let magnitude = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * magnitude)
        .find(|&x| x >= v * (1.0 - 1e-9))
        .unwrap_or(10.0 * magnitude)
}

/// Solid, then dashed, then dotted: curves that coincide stay visible.
fn stroke_of(i: usize) -> Stroke {
    [Stroke::Solid, Stroke::Dashed, Stroke::Dotted][i % 3]
}

/// `f_att(d)` from the library, in f64 for plotting.
fn f_att(att: Attenuation, d: f64) -> f64 {
    illumination::attenuation(att, d as f32) as f64
}

/// The attenuation chart of a scene's point lights (see [`attenuation_chart`]).
pub fn scene_attenuation_chart(scene: &Scene, name: &str) -> Chart {
    let mut chart = attenuation_chart(
        &format!("Distance attenuation f_att(d) — {name}"),
        &scene_attenuation_curves(scene),
        light_distance_range(scene),
    );
    let directional: Vec<String> = scene
        .lights
        .iter()
        .enumerate()
        .filter(|(_, l)| matches!(l, Light::Directional { .. }))
        .map(|(i, _)| i.to_string())
        .collect();
    if !directional.is_empty() {
        chart.panels[0].notes.push(format!(
            "Directional light {} (at infinity): f_att = 1.",
            directional.join(", ")
        ));
    }
    chart
}

/// Two panels: `f_att(d)` of each curve on linear axes over the distances
/// the scene spans (`range`, the nearest and farthest object from a light,
/// marked), and the same near d = 0 on log–log axes beside the unguarded
/// 1/d², where the guard at [`MIN_LIGHT_DISTANCE`] shows.
pub fn attenuation_chart(
    title: &str,
    curves: &[AttenuationCurve],
    range: Option<(f64, f64)>,
) -> Chart {
    let d_max = nice_ceil(range.map_or(10.0, |(_, far)| far * 1.1).max(1.0));
    const N: usize = 400;

    // Linear panel.
    let linear_d: Vec<f64> = (0..=N).map(|i| d_max * i as f64 / N as f64).collect();
    let from = range.map_or(d_max / 10.0, |(near, _)| near.max(d_max / 50.0));
    let peak = curves
        .iter()
        .flat_map(|c| {
            linear_d
                .iter()
                .filter(|&&d| d >= from)
                .map(|&d| f_att(c.attenuation, d))
        })
        .fold(1.0, f64::max);
    let y_max = (peak * 1.1).clamp(1.1, 5.0);
    let mut linear = Panel {
        title: "f_att(d) over the scene's distances".into(),
        x: Axis::linear("d, distance from the light (scene units)", 0.0, d_max),
        y: Axis::linear("f_att(d)", 0.0, y_max),
        guides: vec![Guide {
            vertical: false,
            value: 1.0,
            label: "f = 1: full intensity".into(),
        }],
        series: Vec::new(),
        notes: Vec::new(),
    };
    if let Some((near, far)) = range {
        linear.guides.push(Guide {
            vertical: true,
            value: near,
            label: format!("nearest object {near:.2}"),
        });
        linear.guides.push(Guide {
            vertical: true,
            value: far,
            label: format!("farthest {far:.2}"),
        });
    }
    for (i, c) in curves.iter().enumerate() {
        let points = linear_d
            .iter()
            .map(|&d| [d, f_att(c.attenuation, d)])
            .collect();
        linear.series.push(
            Series::line(&c.label, PALETTE[i % PALETTE.len()], points).stroked(stroke_of(i), 2.5),
        );
    }
    if curves.is_empty() {
        linear
            .notes
            .push("This scene has no point lights: nothing is attenuated.".into());
    }
    if curves.iter().any(|c| {
        matches!(
            c.attenuation,
            Attenuation::Inverse | Attenuation::InverseSquare | Attenuation::Windowed { .. }
        )
    }) {
        linear
            .notes
            .push("1/d and 1/d² leave the top of the axis as d → 0: see the right panel.".into());
    }

    // Log–log panel near d = 0.
    let d_lo = 1e-5;
    let log_d: Vec<f64> = (0..=N)
        .map(|i| d_lo * (d_max / d_lo).powf(i as f64 / N as f64))
        .collect();
    let mut log = Panel {
        title: "Near d = 0, log–log: the guard".into(),
        x: Axis::log("d (log scale)", d_lo, d_max),
        y: Axis::log("f_att(d) (log scale)", 1e-4, 1e11),
        guides: vec![Guide {
            vertical: true,
            value: MIN_LIGHT_DISTANCE as f64,
            label: format!(
                "d_min = {}",
                power_of_ten(MIN_LIGHT_DISTANCE.log10().round() as i32)
            ),
        }],
        series: vec![
            Series::line(
                "1/d² without a guard (→ ∞ at d = 0)",
                "#888888",
                log_d.iter().map(|&d| [d, 1.0 / (d * d)]).collect(),
            )
            .stroked(Stroke::Dashed, 2.0),
        ],
        notes: vec![
            "illume evaluates 1/d and 1/d² at max(d, d_min), d_min = MIN_LIGHT_DISTANCE,".into(),
            "so they stay ≤ 10³ and ≤ 10⁶: never inf or NaN.".into(),
            "The safe form min(1/(c1 + c2·d + c3·d²), 1) needs no guard.".into(),
        ],
    };
    let mut log_curves: Vec<(String, Attenuation, &str, Stroke, f64)> = curves
        .iter()
        .enumerate()
        .map(|(i, c)| {
            (
                c.label.clone(),
                c.attenuation,
                PALETTE[i % PALETTE.len()],
                stroke_of(i),
                2.5,
            )
        })
        .collect();
    for (label, att, stroke) in [
        (
            "1/d² in illume (guarded)",
            Attenuation::InverseSquare,
            Stroke::Solid,
        ),
        (
            "1/d in illume (guarded)",
            Attenuation::Inverse,
            Stroke::Dotted,
        ),
    ] {
        if !curves.iter().any(|c| c.attenuation == att) {
            log_curves.push((label.into(), att, "#444444", stroke, 1.75));
        }
    }
    for (label, att, color, stroke, width) in log_curves {
        let points = log_d.iter().map(|&d| [d, f_att(att, d)]).collect();
        log.series
            .push(Series::line(label, color, points).stroked(stroke, width));
    }
    let (w, h) = WIDE_CHART_SIZE;
    Chart {
        title: title.into(),
        width: w,
        height: h,
        panels: vec![linear, log],
    }
}

/// The depth of `p` along the camera's viewing axis (z_o of SPEC §1).
fn view_depth(scene: &Scene, p: Vec3) -> f32 {
    let forward = (scene.camera.target - scene.camera.eye).normalize_or_zero();
    (p - scene.camera.eye).dot(forward)
}

fn curve_name(curve: DepthCueCurve) -> String {
    match curve {
        DepthCueCurve::Linear => "linear".into(),
        DepthCueCurve::Sigmoid { steepness } => format!("sigmoid, k = {steepness}"),
        DepthCueCurve::Smoothstep => "smoothstep".into(),
    }
}

/// `s_o(z)` of the scene's depth cue, with the linear and sigmoid curves of
/// the same z_f, z_b, s_f, s_b for comparison, z_f and z_b marked, and the
/// depths of the scene's objects (sphere centres, mesh box centres) as dots.
pub fn depth_cue_chart(scene: &Scene, name: &str) -> Result<Chart, PlotError> {
    let cue = scene.depth_cue.as_ref().ok_or(PlotError::NoDepthCue)?;
    let objects: Vec<f64> = scene
        .objects
        .iter()
        .filter_map(|o| match &o.shape {
            Shape::Sphere { center, .. } => Some(view_depth(scene, *center) as f64),
            Shape::Mesh(m) => Some(view_depth(scene, m.bounds().center()) as f64),
            Shape::Plane { .. } => None,
        })
        .collect();
    Ok(depth_cue_curves_chart(
        &format!("Depth cueing s_o(z) — {name}"),
        cue,
        &objects,
    ))
}

/// The chart of [`depth_cue_chart`] for a given cue and object depths.
pub fn depth_cue_curves_chart(title: &str, cue: &DepthCue, object_depths: &[f64]) -> Chart {
    let (zf, zb) = (cue.front as f64, cue.back as f64);
    let span = zb - zf;
    let lo = (zf - 0.25 * span).max(0.0);
    let farthest = object_depths.iter().copied().fold(zb, f64::max);
    let hi = (zb + 0.25 * span).max((farthest + 0.05 * span).min(zb + span));
    const N: usize = 500;
    let zs: Vec<f64> = (0..=N)
        .map(|i| lo + (hi - lo) * i as f64 / N as f64)
        .collect();
    let curve_points = |c: &DepthCue| -> Vec<[f64; 2]> {
        zs.iter().map(|&z| [z, c.scale(z as f32) as f64]).collect()
    };
    let steepness = match cue.curve {
        DepthCueCurve::Sigmoid { steepness } => steepness,
        _ => DEFAULT_SIGMOID_STEEPNESS,
    };
    let mut series = vec![
        Series::line(
            format!("this scene: {}", curve_name(cue.curve)),
            PALETTE[1],
            curve_points(cue),
        )
        .stroked(Stroke::Solid, 3.5),
    ];
    for (i, curve) in [DepthCueCurve::Linear, DepthCueCurve::Sigmoid { steepness }]
        .into_iter()
        .enumerate()
    {
        if curve == cue.curve {
            continue;
        }
        let other = DepthCue {
            curve,
            ..cue.clone()
        };
        series.push(
            Series::line(
                format!("{} (same z_f, z_b, s_f, s_b)", curve_name(curve)),
                PALETTE[[0, 2][i]],
                curve_points(&other),
            )
            .stroked(Stroke::Dashed, 2.0),
        );
    }
    if !object_depths.is_empty() {
        series.push(
            Series::line(
                "objects of the scene (centre depth)",
                "#000000",
                object_depths
                    .iter()
                    .map(|&z| [z, cue.scale(z as f32) as f64])
                    .collect(),
            )
            .stroked(Stroke::Markers, 2.5),
        );
    }
    let panel = Panel {
        title: format!(
            "I' = s_o·I + (1 − s_o)·I_dc,  I_dc = ({}, {}, {})",
            cue.color.x, cue.color.y, cue.color.z
        ),
        x: Axis::linear("z_o, depth along the view axis (scene units)", lo, hi),
        y: Axis::linear("s_o, the share of the object's own intensity", 0.0, 1.05),
        guides: vec![
            Guide {
                vertical: true,
                value: zf,
                label: format!("z_f = {}", cue.front),
            },
            Guide {
                vertical: true,
                value: zb,
                label: format!("z_b = {}", cue.back),
            },
        ],
        series,
        notes: vec![format!(
            "s_f = {} in front of z_f, s_b = {} behind z_b; the background is not depth-cued.",
            cue.front_scale, cue.back_scale
        )],
    };
    let (w, h) = CHART_SIZE;
    Chart {
        title: title.into(),
        width: w,
        height: h,
        panels: vec![panel],
    }
}

/// The linear, unclamped intensity of each channel along row `row` of a
/// rendered film (top row 0), with the 1.0 clamp level of 8-bit output marked.
pub fn scanline_chart(film: &Film, row: u32, name: &str) -> Result<Chart, PlotError> {
    if row >= film.height {
        return Err(PlotError::RowOutOfRange {
            row,
            height: film.height,
        });
    }
    let values: Vec<[f32; 3]> = (0..film.width)
        .map(|x| film.get(x, row).to_array())
        .collect();
    let peak = values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max) as f64;
    let series = [("R", "#d62728"), ("G", "#2ca02c"), ("B", "#1f77b4")]
        .iter()
        .enumerate()
        .map(|(c, (label, color))| {
            Series::line(
                *label,
                color,
                values
                    .iter()
                    .enumerate()
                    .map(|(x, v)| [x as f64 + 0.5, v[c] as f64])
                    .collect(),
            )
            .stroked(Stroke::Solid, 1.75)
        })
        .collect();
    let panel = Panel {
        title: format!(
            "Row y = {row} of {} × {}: the linear film, unclamped",
            film.width, film.height
        ),
        x: Axis::linear("x, pixel column", 0.0, film.width as f64),
        y: Axis::linear("intensity I (per channel)", 0.0, (peak * 1.08).max(1.1)),
        guides: vec![Guide {
            vertical: false,
            value: 1.0,
            label: "1.0: clamped to 255 in 8-bit output".into(),
        }],
        series,
        notes: vec![
            "Values above 1.0 are kept here; a PNG shows them all as full intensity.".into(),
        ],
    };
    let (w, h) = CHART_SIZE;
    Ok(Chart {
        title: format!("Scanline intensity profile — {name}"),
        width: w,
        height: h,
        panels: vec![panel],
    })
}

/// One channel (0 = R, 1 = G, 2 = B) along row `row` of several films of
/// the same size, one curve each: shading methods compared on one scanline.
pub fn scanline_comparison_chart(
    title: &str,
    films: &[(String, &Film)],
    row: u32,
    channel: usize,
) -> Result<Chart, PlotError> {
    let (width, height) = films.first().map_or((0, 0), |(_, f)| (f.width, f.height));
    if row >= height {
        return Err(PlotError::RowOutOfRange { row, height });
    }
    let channel = channel.min(2);
    let mut peak: f64 = 0.0;
    let mut series = Vec::new();
    for (i, (label, film)) in films.iter().enumerate() {
        let points: Vec<[f64; 2]> = (0..film.width.min(width))
            .map(|x| [x as f64 + 0.5, film.get(x, row).to_array()[channel] as f64])
            .collect();
        peak = points
            .iter()
            .map(|p| p[1])
            .filter(|v| v.is_finite())
            .fold(peak, f64::max);
        series.push(
            Series::line(label, PALETTE[i % PALETTE.len()], points).stroked(stroke_of(i), 2.0),
        );
    }
    let name = ["R", "G", "B"][channel];
    let panel = Panel {
        title: format!("Channel {name} along row y = {row}: the linear film, unclamped"),
        x: Axis::linear("x, pixel column", 0.0, width as f64),
        y: Axis::linear(format!("intensity I_{name}"), 0.0, (peak * 1.08).max(1.1)),
        guides: vec![Guide {
            vertical: false,
            value: 1.0,
            label: "1.0: clamped to 255 in 8-bit output".into(),
        }],
        series,
        notes: Vec::new(),
    };
    let (w, h) = CHART_SIZE;
    Ok(Chart {
        title: title.into(),
        width: w,
        height: h,
        panels: vec![panel],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rgb;

    fn cue(curve: DepthCueCurve) -> DepthCue {
        DepthCue {
            color: Rgb::splat(0.5),
            front: 2.0,
            back: 10.0,
            front_scale: 1.0,
            back_scale: 0.0,
            curve,
        }
    }

    #[test]
    fn formulas_read_as_the_lecture_writes_them() {
        assert_eq!(
            attenuation_formula(Attenuation::Safe {
                c1: 1.0,
                c2: 0.0,
                c3: 0.25
            }),
            "min(1/(1 + 0.25·d²), 1)"
        );
        assert_eq!(attenuation_formula(Attenuation::InverseSquare), "1/d²");
    }

    #[test]
    fn nice_ceil_rounds_up_to_round_numbers() {
        assert_eq!(nice_ceil(7.3), 10.0);
        assert_eq!(nice_ceil(2.2), 2.5);
        assert_eq!(nice_ceil(20.0), 20.0);
    }

    #[test]
    fn attenuation_chart_samples_the_library() {
        let curves = [AttenuationCurve {
            label: "square".into(),
            attenuation: Attenuation::InverseSquare,
        }];
        let chart = attenuation_chart("t", &curves, Some((1.0, 8.0)));
        let s = &chart.panels[0].series[0];
        for &[d, f] in &s.points {
            assert_eq!(
                f,
                illumination::attenuation(Attenuation::InverseSquare, d as f32) as f64
            );
        }
        // The guarded curve is finite at d = 0 and bounded by 1/d_min².
        assert!(s.points[0][1].is_finite());
        assert!(s.points[0][1] <= 1.0 / (MIN_LIGHT_DISTANCE as f64).powi(2) * 1.0001);
        // The unguarded reference is the first series of the log panel.
        assert!(chart.panels[1].series[0].label.contains("without a guard"));
    }

    #[test]
    fn depth_cue_chart_compares_linear_and_sigmoid() {
        let chart = depth_cue_curves_chart("t", &cue(DepthCueCurve::Smoothstep), &[4.0]);
        let labels: Vec<&str> = chart.panels[0]
            .series
            .iter()
            .map(|s| s.label.as_str())
            .collect();
        assert_eq!(labels.len(), 4, "{labels:?}");
        assert!(labels[1].starts_with("linear") && labels[2].starts_with("sigmoid"));
        // A linear scene is not compared with itself.
        let chart = depth_cue_curves_chart("t", &cue(DepthCueCurve::Linear), &[]);
        assert_eq!(chart.panels[0].series.len(), 2);
    }

    #[test]
    fn scanline_rejects_a_row_past_the_bottom() {
        let film = Film::new(4, 3, Rgb::ONE);
        assert_eq!(
            scanline_chart(&film, 3, "t").unwrap_err(),
            PlotError::RowOutOfRange { row: 3, height: 3 }
        );
        let chart = scanline_chart(&film, 2, "t").unwrap();
        assert_eq!(chart.panels[0].series.len(), 3);
    }
}
