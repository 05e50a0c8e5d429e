//! `illume plot`: the SVG parses as XML, its polylines map back to the
//! library's own numbers (f_att, s_o, the film) within a pixel, PNG output
//! has the chart's size, and the command line's bad input exits 2.

use super::*;
use illume::illumination::attenuation;
use illume::plot;
use illume::scene::Light;
use std::process::Command;

/// A panel's mapping between values and pixels, read back from the SVG.
struct PanelMap {
    area: [f64; 4],
    x: (f64, f64, bool),
    y: (f64, f64, bool),
    /// (label, points in pixels) for every polyline.
    lines: Vec<(String, Vec<[f64; 2]>)>,
}

impl PanelMap {
    fn to_px(axis: (f64, f64, bool), v: f64) -> f64 {
        let (lo, hi, log) = axis;
        if log {
            (v.log10() - lo.log10()) / (hi.log10() - lo.log10())
        } else {
            (v - lo) / (hi - lo)
        }
    }
    fn from_px(axis: (f64, f64, bool), f: f64) -> f64 {
        let (lo, hi, log) = axis;
        if log {
            10f64.powf(lo.log10() + f * (hi.log10() - lo.log10()))
        } else {
            lo + f * (hi - lo)
        }
    }
    /// The data x of a pixel column.
    fn x_value(&self, px: f64) -> f64 {
        Self::from_px(self.x, (px - self.area[0]) / self.area[2])
    }
    /// The pixel row of a data y.
    fn y_pixel(&self, y: f64) -> f64 {
        self.area[1] + self.area[3] - Self::to_px(self.y, y) * self.area[3]
    }
    fn line(&self, label_start: &str) -> Vec<[f64; 2]> {
        let points: Vec<[f64; 2]> = self
            .lines
            .iter()
            .filter(|(l, _)| l.starts_with(label_start))
            .flat_map(|(_, p)| p.clone())
            .collect();
        assert!(!points.is_empty(), "no polyline labelled {label_start}…");
        points
    }
    /// Asserts that every plotted point inside the area lies within a pixel
    /// of `expected(x)`; returns how many were checked.
    fn check(&self, label: &str, expected: impl Fn(f64) -> f64) -> usize {
        let mut checked = 0;
        for [px, py] in self.line(label) {
            let want = self.y_pixel(expected(self.x_value(px)));
            if !(self.area[1]..=self.area[1] + self.area[3]).contains(&want) {
                continue;
            }
            assert!(
                (py - want).abs() <= 1.0,
                "{label}: at x = {} the plot is at pixel row {py}, the library's value at {want}",
                self.x_value(px)
            );
            checked += 1;
        }
        checked
    }
}

fn numbers(s: &str) -> Vec<f64> {
    s.split_whitespace()
        .filter_map(|t| t.parse().ok())
        .collect()
}

fn axis(s: &str) -> (f64, f64, bool) {
    let n = numbers(s);
    (n[0], n[1], s.ends_with("log"))
}

/// Parses the SVG (it must be well-formed XML) into its panels.
fn panels(svg: &str) -> Vec<PanelMap> {
    let doc = roxmltree::Document::parse(svg).expect("the plot is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.attribute("class") == Some("panel"))
        .map(|g| {
            let area = numbers(g.attribute("data-plot").unwrap());
            PanelMap {
                area: [area[0], area[1], area[2], area[3]],
                x: axis(g.attribute("data-x").unwrap()),
                y: axis(g.attribute("data-y").unwrap()),
                lines: g
                    .descendants()
                    .filter(|n| n.has_tag_name("polyline"))
                    .map(|p| {
                        let pts = p
                            .attribute("points")
                            .unwrap()
                            .split_whitespace()
                            .map(|xy| {
                                let (x, y) = xy.split_once(',').unwrap();
                                [x.parse().unwrap(), y.parse().unwrap()]
                            })
                            .collect();
                        (p.attribute("data-label").unwrap_or("").to_string(), pts)
                    })
                    .collect(),
            }
        })
        .collect()
}

fn load(name: &str) -> Scene {
    illume::io::load_scene(&repo().join("scenes").join(name)).unwrap()
}

#[test]
fn attenuation_plot_is_the_library_function_with_the_guard_shown() {
    let scene = load("attenuation.toml");
    let Light::Point {
        attenuation: att, ..
    } = scene.lights[0]
    else {
        panic!("a point light")
    };
    let svg = plot::scene_attenuation_chart(&scene, "attenuation.toml").to_svg();
    let p = panels(&svg);
    assert_eq!(p.len(), 2);
    let f = |d: f64| attenuation(att, d as f32) as f64;
    assert!(p[0].check("light 0", f) > 100);
    assert!(p[1].check("light 0", f) > 100);
    // The log–log panel shows 1/d² unguarded beside the guarded one.
    let guarded = |d: f64| attenuation(illume::scene::Attenuation::InverseSquare, d as f32) as f64;
    assert!(p[1].check("1/d² in illume", guarded) > 100);
    assert!(p[1].check("1/d² without a guard", |d| 1.0 / (d * d)) > 50);
    assert!(svg.contains("d_min = 10⁻³"));
}

#[test]
fn depth_cue_plot_is_the_library_scale() {
    let scene = load("depth_cue.toml");
    let cue = scene.depth_cue.clone().unwrap();
    let svg = plot::depth_cue_chart(&scene, "depth_cue.toml")
        .unwrap()
        .to_svg();
    let p = panels(&svg);
    assert!(p[0].check("this scene", |z| cue.scale(z as f32) as f64) > 200);
    let sigmoid = illume::scene::DepthCue {
        curve: illume::scene::DepthCueCurve::Sigmoid { steepness: 10.0 },
        ..cue.clone()
    };
    assert!(p[0].check("sigmoid", |z| sigmoid.scale(z as f32) as f64) > 200);
    assert!(svg.contains("z_f = 4") && svg.contains("z_b = 40"));
    // A scene without depth cueing has nothing to plot.
    assert_eq!(
        plot::depth_cue_chart(&load("shading.toml"), "x").unwrap_err(),
        plot::PlotError::NoDepthCue
    );
}

#[test]
fn scanline_plot_is_the_unclamped_film() {
    let mut s = load("shading.toml");
    s.image.width = 160;
    s.image.height = 120;
    let film = illume::render(&s, &NoProgress).film;
    let row = 60;
    let svg = plot::scanline_chart(&film, row, "shading")
        .unwrap()
        .to_svg();
    let p = panels(&svg);
    for (c, label) in ["R", "G", "B"].iter().enumerate() {
        let value = |x: f64| film.get((x.floor() as u32).min(159), row).to_array()[c] as f64;
        assert_eq!(p[0].check(label, value), 160, "{label}");
    }
    assert!(svg.contains("1.0: clamped"));
}

#[test]
fn png_output_has_the_charts_size() {
    let chart = plot::scene_attenuation_chart(&load("attenuation.toml"), "a");
    let path = temp_dir("png").join("a.png");
    let out = illume()
        .current_dir(repo())
        .args(["plot", "attenuation", "scenes/attenuation.toml", "-o"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (w, h, rgb) = illume::io::read_png(&path).unwrap();
    assert_eq!((w, h), (chart.width, chart.height));
    assert!(
        rgb.iter().any(|&c| c < 100),
        "something is drawn on the white"
    );
}

fn illume() -> Command {
    illume_command()
}

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("plot", name)
}

#[test]
fn cli_plots_svg_and_png() {
    let dir = temp_dir("cli");
    let svg = dir.join("x.svg");
    let out = illume()
        .current_dir(repo())
        .args(["plot", "depth-cue", "scenes/depth_cue.toml", "-o"])
        .arg(&svg)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(panels(&std::fs::read_to_string(&svg).unwrap()).len(), 1);

    let png = dir.join("a.png");
    let out = illume()
        .args(["plot", "attenuation", "-o"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (w, h, _) = illume::io::read_png(&png).unwrap();
    assert_eq!((w, h), plot::WIDE_CHART_SIZE);
}

#[test]
fn cli_bad_plot_input_exits_2() {
    let dir = temp_dir("bad");
    let cases: [(&[&str], &str); 4] = [
        (&["plot", "brightness", "-o", "x.svg"], "brightness"),
        (&["plot", "scanline", "-o", "x.svg"], "--row"),
        (
            &["plot", "scanline", "--row", "5000", "-o", "x.svg"],
            "outside the image",
        ),
        (&["plot", "attenuation", "-o", "x.gif"], ".svg or .png"),
    ];
    for (args, needle) in cases {
        let out = illume().current_dir(&dir).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let out = illume()
        .current_dir(&dir)
        .args(["plot", "depth-cue", "-o", "x.svg"])
        .arg(repo().join("scenes/shading.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "shading.toml has no depth cue");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "no output on bad input"
    );
}
