//! Draws `bench/scaling.svg` from the measurements `bench/run` collects:
//! time to image and peak memory against triangles, on log axes, one line a
//! program and backend, with the project's own chart writer
//! (`illume::plot`).
//!
//! ```text
//! scaling_svg MEASUREMENTS.tsv OUT.svg
//! ```
//!
//! Each line of the measurements is `program<TAB>triangles<TAB>seconds<TAB>MiB`
//! (`illume raster`, `illume trace`, `llvmpipe`, …); lines starting with `#`
//! are comments. The SVG is written beside its final name and renamed.

use illume::plot::{Axis, Chart, Guide, Panel, Series, Stroke};
use std::collections::BTreeMap;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(input), Some(output)) = (args.get(1), args.get(2)) else {
        eprintln!("usage: scaling_svg MEASUREMENTS.tsv OUT.svg");
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(input).unwrap_or_else(|e| {
        eprintln!("scaling_svg: cannot read {input}: {e}");
        std::process::exit(1);
    });
    // program -> (triangles, seconds, MiB), in the file's order.
    let mut rows: BTreeMap<String, Vec<[f64; 3]>> = BTreeMap::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split('\t').collect();
        let numbers: Option<Vec<f64>> = fields
            .get(1..4)
            .and_then(|f| f.iter().map(|v| v.trim().parse().ok()).collect());
        match (fields.first(), numbers) {
            (Some(program), Some(v)) if v.iter().all(|x| x.is_finite() && *x > 0.0) => {
                rows.entry(program.to_string())
                    .or_default()
                    .push([v[0], v[1], v[2]]);
            }
            _ => {
                eprintln!(
                    "scaling_svg: {input}, line {}: expected program, triangles, seconds and MiB \
                     separated by tabs, all numbers positive; got {line:?}",
                    n + 1
                );
                std::process::exit(1);
            }
        }
    }
    if rows.is_empty() {
        eprintln!("scaling_svg: {input} holds no measurements");
        std::process::exit(1);
    }
    let all = || rows.values().flatten();
    let range = |k: usize| {
        let (lo, hi) = all().fold((f64::INFINITY, 0.0f64), |(lo, hi), r| {
            (lo.min(r[k]), hi.max(r[k]))
        });
        // Whole decades; a count a hair below one (99,846) opens no decade of its own.
        (
            10f64.powf((lo.log10() + 0.01).floor()),
            10f64.powf((hi.log10() - 0.01).ceil()),
        )
    };
    let (t_lo, t_hi) = range(0);
    let colour = |program: &str| match program {
        p if p.contains("raster") => "#1f77b4",
        p if p.contains("trace") => "#d62728",
        p if p.contains("llvmpipe") => "#2ca02c",
        _ => "#7f7f7f",
    };
    let panel = |title: &str, label: &str, k: usize, guides: Vec<Guide>| {
        let (lo, hi) = range(k);
        Panel {
            title: title.into(),
            x: Axis::log("triangles", t_lo, t_hi),
            y: Axis::log(label, lo, hi),
            guides,
            series: rows
                .iter()
                .map(|(program, r)| {
                    let mut points: Vec<[f64; 2]> = r.iter().map(|r| [r[0], r[k]]).collect();
                    points.sort_by(|a, b| a[0].total_cmp(&b[0]));
                    let s = Series::line(program.clone(), colour(program), points);
                    if program.contains("llvmpipe") {
                        s.stroked(Stroke::Dashed, 2.0)
                    } else {
                        s
                    }
                })
                .collect(),
            notes: Vec::new(),
        }
    };
    let guide = |value: f64, label: &str| Guide {
        vertical: false,
        value,
        label: label.into(),
    };
    let chart = Chart {
        title: "illume on the bumpy torus, 1920 × 1080, whole process".into(),
        width: 1100,
        height: 480,
        panels: vec![
            panel(
                "time to image",
                "seconds",
                1,
                vec![
                    guide(10.0, "raster target at 100M"),
                    guide(40.0, "trace target at 100M"),
                ],
            ),
            panel(
                "peak memory",
                "MiB",
                2,
                vec![
                    guide(
                        1e8 * 64.0 / 1048576.0,
                        "raster target at 100M (64 B a triangle)",
                    ),
                    guide(1e8 * 120.0 / 1048576.0, "trace target at 100M (120 B)"),
                ],
            ),
        ],
    };
    let partial = format!("{output}.partial");
    if let Err(e) =
        std::fs::write(&partial, chart.to_svg()).and_then(|()| std::fs::rename(&partial, output))
    {
        eprintln!("scaling_svg: cannot write {output}: {e}");
        let _ = std::fs::remove_file(&partial);
        std::process::exit(1);
    }
}
