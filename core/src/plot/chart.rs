//! A small SVG line-chart writer: panels side by side, each with linear or
//! logarithmic axes, ticks, a title, guide lines, polylines and a legend.
//!
//! The SVG describes its own scale: every panel's `<g class="panel">` carries
//! `data-plot` (left, top, width, height of the plot area in pixels) and
//! `data-x` / `data-y` (min, max, `lin` or `log`), so a test, or a person with
//! a text editor, can turn any polyline point back into the numbers plotted.

use std::fmt::Write as _;

/// Font stack for every label; DejaVu Sans first because it is what Debian
/// installs by default and it covers the superscripts and Greek letters used.
const FONT: &str = "DejaVu Sans, Liberation Sans, Arial, Helvetica, sans-serif";
const TITLE_SIZE: f64 = 17.0;
const LABEL_SIZE: f64 = 13.0;
const TICK_SIZE: f64 = 11.5;
const LEGEND_SIZE: f64 = 12.0;
/// Average advance of DejaVu Sans in ems, to lay out legends without a font.
const EM_ADVANCE: f64 = 0.6;

/// A figure: a title over one or more panels placed side by side.
#[derive(Clone, Debug)]
pub struct Chart {
    /// The figure's title.
    pub title: String,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The panels, left to right.
    pub panels: Vec<Panel>,
}

/// One set of axes.
#[derive(Clone, Debug)]
pub struct Panel {
    /// Shown above the plot area.
    pub title: String,
    /// The horizontal axis.
    pub x: Axis,
    /// The vertical axis.
    pub y: Axis,
    /// Straight reference lines, drawn under the series.
    pub guides: Vec<Guide>,
    /// The data, drawn in order.
    pub series: Vec<Series>,
    /// Lines of text under the legend.
    pub notes: Vec<String>,
}

/// An axis range and its label.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The label under (or beside) the axis.
    pub label: String,
    /// The value at the lower end.
    pub min: f64,
    /// The value at the upper end (> `min`; both > 0 on a log axis).
    pub max: f64,
    /// Logarithmic (base 10) rather than linear.
    pub log: bool,
}

impl Axis {
    /// A linear axis.
    pub fn linear(label: impl Into<String>, min: f64, max: f64) -> Self {
        Axis {
            label: label.into(),
            min,
            max,
            log: false,
        }
    }

    /// A base-10 logarithmic axis.
    pub fn log(label: impl Into<String>, min: f64, max: f64) -> Self {
        Axis {
            label: label.into(),
            min,
            max,
            log: true,
        }
    }

    /// Where `v` falls along the axis, 0 at `min` and 1 at `max`; `None` for
    /// values a log axis cannot show (≤ 0) and for non-finite values.
    pub fn fraction(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            return None;
        }
        if self.log {
            (v > 0.0)
                .then(|| (v.log10() - self.min.log10()) / (self.max.log10() - self.min.log10()))
        } else {
            Some((v - self.min) / (self.max - self.min))
        }
    }
}

/// A line of constant x (vertical) or constant y (horizontal), with a label.
#[derive(Clone, Debug)]
pub struct Guide {
    /// Vertical (at an x value) or horizontal (at a y value).
    pub vertical: bool,
    /// The x or y value.
    pub value: f64,
    /// Written beside the line.
    pub label: String,
}

/// How a series is stroked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stroke {
    /// A continuous line.
    Solid,
    /// Long dashes.
    Dashed,
    /// Dots.
    Dotted,
    /// No line: a marker at each point.
    Markers,
}

/// A named sequence of points.
#[derive(Clone, Debug)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// An SVG colour.
    pub color: String,
    /// Line width in pixels.
    pub width: f64,
    /// Line style.
    pub stroke: Stroke,
    /// (x, y) pairs; a non-finite or unplottable value breaks the line.
    pub points: Vec<[f64; 2]>,
}

impl Series {
    /// A solid line of width 2.
    pub fn line(label: impl Into<String>, color: &str, points: Vec<[f64; 2]>) -> Self {
        Series {
            label: label.into(),
            color: color.into(),
            width: 2.0,
            stroke: Stroke::Solid,
            points,
        }
    }

    /// The same series with another stroke.
    pub fn stroked(mut self, stroke: Stroke, width: f64) -> Self {
        self.stroke = stroke;
        self.width = width;
        self
    }
}

struct Area {
    left: f64,
    top: f64,
    width: f64,
    height: f64,
}

impl Chart {
    /// The chart as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let (w, h) = (self.width as f64, self.height as f64);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" viewBox="0 0 {} {}" font-family="{FONT}">"#,
            self.width, self.height, self.width, self.height
        );
        let _ = writeln!(s, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="28" font-size="{TITLE_SIZE}" font-weight="bold" text-anchor="middle">{}</text>"#,
            w / 2.0,
            escape(&self.title)
        );
        let n = self.panels.len().max(1) as f64;
        let panel_width = w / n;
        for (i, panel) in self.panels.iter().enumerate() {
            panel.write_svg(
                &mut s,
                i,
                i as f64 * panel_width,
                44.0,
                panel_width,
                h - 44.0,
            );
        }
        s.push_str("</svg>\n");
        s
    }
}

impl Panel {
    fn legend_rows(&self, width: f64) -> Vec<Vec<usize>> {
        let mut rows: Vec<Vec<usize>> = vec![Vec::new()];
        let mut used = 0.0;
        for (i, series) in self.series.iter().enumerate() {
            let entry = legend_entry_width(&series.label);
            if used > 0.0 && used + entry > width {
                rows.push(Vec::new());
                used = 0.0;
            }
            rows.last_mut().expect("one row").push(i);
            used += entry;
        }
        rows.retain(|r| !r.is_empty());
        rows
    }

    fn write_svg(
        &self,
        s: &mut String,
        index: usize,
        left: f64,
        top: f64,
        width: f64,
        height: f64,
    ) {
        let margin_left = 78.0;
        let margin_right = 24.0;
        let plot_width = (width - margin_left - margin_right).max(10.0);
        let legend = self.legend_rows(plot_width);
        let below = 52.0 + legend.len() as f64 * 20.0 + self.notes.len() as f64 * 17.0 + 8.0;
        let area = Area {
            left: left + margin_left,
            top: top + 44.0,
            width: plot_width,
            height: (height - 44.0 - below).max(10.0),
        };
        let axis_tag =
            |a: &Axis| format!("{} {} {}", a.min, a.max, if a.log { "log" } else { "lin" });
        let _ = writeln!(
            s,
            r#"<g class="panel" data-plot="{} {} {} {}" data-x="{}" data-y="{}">"#,
            area.left,
            area.top,
            area.width,
            area.height,
            axis_tag(&self.x),
            axis_tag(&self.y)
        );
        let clip = format!("plot-area-{index}");
        let _ = writeln!(
            s,
            r#"<clipPath id="{clip}"><rect x="{}" y="{}" width="{}" height="{}"/></clipPath>"#,
            area.left, area.top, area.width, area.height
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="{LABEL_SIZE}" font-weight="bold" text-anchor="middle">{}</text>"##,
            area.left + area.width / 2.0,
            top + 16.0,
            escape(&self.title)
        );
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#fbfbfd" stroke="none"/>"##,
            area.left, area.top, area.width, area.height
        );
        self.write_ticks(s, &area);
        let px = |x: f64| self.x.fraction(x).map(|f| area.left + f * area.width);
        let py = |y: f64| {
            self.y
                .fraction(y)
                .map(|f| area.top + area.height - f * area.height)
        };

        // Guides, clipped; the labels of vertical ones go above the plot area.
        let mut labels = Vec::new();
        let _ = writeln!(s, r#"<g clip-path="url(#{clip})">"#);
        for g in &self.guides {
            let style = r##"stroke="#555" stroke-width="1" stroke-dasharray="6 4""##;
            if g.vertical {
                if let Some(x) = px(g.value) {
                    let _ = writeln!(
                        s,
                        r#"<line class="guide" x1="{x:.2}" y1="{}" x2="{x:.2}" y2="{}" {style}/>"#,
                        area.top,
                        area.top + area.height
                    );
                    labels.push((x, &g.label));
                }
            } else if let Some(y) = py(g.value) {
                let _ = writeln!(
                    s,
                    r#"<line class="guide" x1="{}" y1="{y:.2}" x2="{}" y2="{y:.2}" {style}/>"#,
                    area.left,
                    area.left + area.width
                );
                let _ = writeln!(
                    s,
                    r##"<text x="{}" y="{:.2}" font-size="{TICK_SIZE}" fill="#333" text-anchor="end">{}</text>"##,
                    area.left + area.width - 4.0,
                    y - 4.0,
                    escape(&g.label)
                );
            }
        }
        // Series, clipped.
        for series in &self.series {
            write_series(s, series, &px, &py);
        }
        s.push_str("</g>\n");
        for (x, label) in labels {
            let _ = writeln!(
                s,
                r##"<text x="{x:.2}" y="{}" font-size="{TICK_SIZE}" fill="#333" text-anchor="middle">{}</text>"##,
                area.top - 6.0,
                escape(label)
            );
        }
        let _ = writeln!(
            s,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#222" stroke-width="1"/>"##,
            area.left, area.top, area.width, area.height
        );

        // Axis labels.
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" font-size="{LABEL_SIZE}" text-anchor="middle">{}</text>"#,
            area.left + area.width / 2.0,
            area.top + area.height + 40.0,
            escape(&self.x.label)
        );
        let (lx, ly) = (left + 18.0, area.top + area.height / 2.0);
        let _ = writeln!(
            s,
            r#"<text x="{lx}" y="{ly}" font-size="{LABEL_SIZE}" text-anchor="middle" transform="rotate(-90 {lx} {ly})">{}</text>"#,
            escape(&self.y.label)
        );

        // Legend and notes, under the axis label.
        let mut y = area.top + area.height + 64.0;
        for row in &legend {
            let mut x = area.left;
            for &i in row {
                let series = &self.series[i];
                write_legend_swatch(s, series, x, y - 4.0);
                let _ = writeln!(
                    s,
                    r#"<text x="{:.2}" y="{y:.2}" font-size="{LEGEND_SIZE}">{}</text>"#,
                    x + 32.0,
                    escape(&series.label)
                );
                x += legend_entry_width(&series.label);
            }
            y += 20.0;
        }
        for note in &self.notes {
            let _ = writeln!(
                s,
                r##"<text x="{}" y="{y:.2}" font-size="{LEGEND_SIZE}" fill="#444" font-style="italic">{}</text>"##,
                area.left,
                escape(note)
            );
            y += 17.0;
        }
        s.push_str("</g>\n");
    }

    fn write_ticks(&self, s: &mut String, area: &Area) {
        for (v, label) in ticks(&self.x) {
            let Some(f) = self.x.fraction(v) else {
                continue;
            };
            let x = area.left + f * area.width;
            let bottom = area.top + area.height;
            let _ = writeln!(
                s,
                r##"<line x1="{x:.2}" y1="{}" x2="{x:.2}" y2="{bottom}" stroke="#e3e3ea" stroke-width="1"/><line x1="{x:.2}" y1="{bottom}" x2="{x:.2}" y2="{}" stroke="#222"/>"##,
                area.top,
                bottom + 5.0
            );
            let _ = writeln!(
                s,
                r#"<text x="{x:.2}" y="{}" font-size="{TICK_SIZE}" text-anchor="middle">{}</text>"#,
                bottom + 19.0,
                escape(&label)
            );
        }
        for (v, label) in ticks(&self.y) {
            let Some(f) = self.y.fraction(v) else {
                continue;
            };
            let y = area.top + area.height - f * area.height;
            let _ = writeln!(
                s,
                r##"<line x1="{}" y1="{y:.2}" x2="{}" y2="{y:.2}" stroke="#e3e3ea" stroke-width="1"/><line x1="{}" y1="{y:.2}" x2="{}" y2="{y:.2}" stroke="#222"/>"##,
                area.left,
                area.left + area.width,
                area.left - 5.0,
                area.left
            );
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{:.2}" font-size="{TICK_SIZE}" text-anchor="end">{}</text>"#,
                area.left - 8.0,
                y + 4.0,
                escape(&label)
            );
        }
    }
}

fn dash(stroke: Stroke, width: f64) -> String {
    match stroke {
        Stroke::Solid | Stroke::Markers => String::new(),
        Stroke::Dashed => format!(r#" stroke-dasharray="{} {}""#, 4.0 * width, 2.5 * width),
        Stroke::Dotted => format!(
            r#" stroke-dasharray="{} {}" stroke-linecap="round""#,
            0.1,
            2.0 * width
        ),
    }
}

fn write_series(
    s: &mut String,
    series: &Series,
    px: &dyn Fn(f64) -> Option<f64>,
    py: &dyn Fn(f64) -> Option<f64>,
) {
    // Far-off points are pulled in so that the numbers stay readable; the
    // clip path hides them either way.
    let clamp = |v: f64| v.clamp(-1e5, 1e5);
    let mapped = series
        .points
        .iter()
        .map(|&[x, y]| Some((clamp(px(x)?), clamp(py(y)?))));
    let label = escape(&series.label);
    if series.stroke == Stroke::Markers {
        let _ = writeln!(s, r#"<g class="markers" data-label="{label}">"#);
        for (x, y) in mapped.flatten() {
            let _ = writeln!(
                s,
                r#"<circle cx="{x:.2}" cy="{y:.2}" r="{}" fill="{}" stroke="white" stroke-width="1"/>"#,
                series.width * 2.0,
                series.color
            );
        }
        s.push_str("</g>\n");
        return;
    }
    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for p in mapped {
        match p {
            Some(p) => runs.last_mut().expect("one run").push(p),
            None => runs.push(Vec::new()),
        }
    }
    for run in runs.iter().filter(|r| r.len() > 1) {
        let mut points = String::new();
        for (x, y) in run {
            let _ = write!(points, "{x:.2},{y:.2} ");
        }
        let _ = writeln!(
            s,
            r#"<polyline class="series" data-label="{label}" points="{}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round"{}/>"#,
            points.trim_end(),
            series.color,
            series.width,
            dash(series.stroke, series.width)
        );
    }
}

fn write_legend_swatch(s: &mut String, series: &Series, x: f64, y: f64) {
    if series.stroke == Stroke::Markers {
        let _ = writeln!(
            s,
            r#"<circle cx="{:.2}" cy="{y:.2}" r="{}" fill="{}"/>"#,
            x + 13.0,
            series.width * 2.0,
            series.color
        );
    } else {
        let _ = writeln!(
            s,
            r#"<line x1="{x:.2}" y1="{y:.2}" x2="{:.2}" y2="{y:.2}" stroke="{}" stroke-width="{}"{}/>"#,
            x + 26.0,
            series.color,
            series.width,
            dash(series.stroke, series.width)
        );
    }
}

fn legend_entry_width(label: &str) -> f64 {
    32.0 + label.chars().count() as f64 * LEGEND_SIZE * EM_ADVANCE + 18.0
}

/// Tick positions and their labels: 1, 2 or 5 times a power of ten on a
/// linear axis (about six ticks), powers of ten on a log axis.
fn ticks(axis: &Axis) -> Vec<(f64, String)> {
    if axis.log {
        let (lo, hi) = (
            axis.min.log10().ceil() as i32,
            axis.max.log10().floor() as i32,
        );
        let every = ((hi - lo) / 8 + 1).max(1);
        (lo..=hi)
            .filter(|e| (e - lo) % every == 0)
            .map(|e| (10f64.powi(e), power_of_ten(e)))
            .collect()
    } else {
        let span = axis.max - axis.min;
        if span <= 0.0 || !span.is_finite() {
            return Vec::new();
        }
        let raw = span / 6.0;
        let magnitude = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * magnitude)
            .find(|&st| st >= raw)
            .unwrap_or(10.0 * magnitude);
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let first = (axis.min / step).ceil() as i64;
        let last = (axis.max / step + 1e-9).floor() as i64;
        (first..=last)
            .map(|k| {
                let v = k as f64 * step;
                (v, format!("{v:.decimals$}"))
            })
            .collect()
    }
}

/// `10` with a superscript exponent, as `10⁻³`.
pub fn power_of_ten(e: i32) -> String {
    const DIGITS: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::from("10");
    if e < 0 {
        s.push('⁻');
    }
    for c in e.unsigned_abs().to_string().chars() {
        s.push(DIGITS[c.to_digit(10).expect("a digit") as usize]);
    }
    s
}

/// Text made safe for XML content and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_ticks_are_round_numbers() {
        let t = ticks(&Axis::linear("", 0.0, 1.05));
        let values: Vec<&str> = t.iter().map(|(_, l)| l.as_str()).collect();
        assert_eq!(values, ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let t = ticks(&Axis::linear("", 0.0, 320.0));
        assert_eq!(t.first().unwrap().1, "0");
        assert_eq!(t.last().unwrap().1, "300");
    }

    #[test]
    fn log_ticks_are_powers_of_ten() {
        let t = ticks(&Axis::log("", 1e-5, 100.0));
        assert_eq!(t.len(), 8);
        assert_eq!(t[0].1, "10⁻⁵");
        assert_eq!(t[7].1, "10²");
    }

    #[test]
    fn fractions_map_both_scales() {
        assert_eq!(Axis::linear("", 2.0, 4.0).fraction(3.0), Some(0.5));
        let log = Axis::log("", 1.0, 100.0);
        assert!((log.fraction(10.0).unwrap() - 0.5).abs() < 1e-12);
        assert_eq!(log.fraction(0.0), None);
        assert_eq!(log.fraction(f64::NAN), None);
    }

    #[test]
    fn text_is_escaped() {
        assert_eq!(escape(r#"a<b & "c""#), "a&lt;b &amp; &quot;c&quot;");
    }
}
