//! The gallery's page: one self-contained HTML file (inline CSS, no scripts,
//! nothing fetched from the network) that refers to the images and plots
//! beside it by relative paths.

use super::{Demonstration, PlotSpec, image_name};
use illume::film::Film;
use illume::plot::escape;
use std::collections::BTreeMap;
use std::fmt::Write as _;

const STYLE: &str = "
body { font-family: 'DejaVu Sans', 'Segoe UI', Helvetica, Arial, sans-serif; margin: 0 auto;
       max-width: 1280px; padding: 0 24px 48px; color: #1d1d24; background: #f6f6f8; line-height: 1.45; }
header { padding: 24px 0 8px; }
h1 { font-size: 1.6em; margin: 0 0 8px; }
h2 { font-size: 1.25em; margin: 36px 0 6px; border-bottom: 1px solid #ccd; padding-bottom: 4px; }
p.text { max-width: 62em; }
nav a { margin-right: 14px; }
code { background: #e8e8ee; padding: 1px 4px; border-radius: 3px; }
.images, .plots { display: flex; flex-wrap: wrap; gap: 18px; align-items: flex-start; }
figure { margin: 0; background: white; padding: 8px; border: 1px solid #dde; border-radius: 4px;
         width: min-content; }
figure img { display: block; }
figcaption { font-size: 0.9em; margin-top: 6px; min-width: 16em; }
figcaption a { color: #555; font-size: 0.9em; }
.plots { margin-top: 18px; }
.plots figure { flex: 1 1 640px; max-width: 1000px; width: auto; }
.plots img { width: 100%; height: auto; }
.marked { position: relative; }
.marked .row { position: absolute; left: 0; right: 0; height: 0; border-top: 1px dashed #00ffff; }
table.grid { border-collapse: collapse; }
table.grid th { font-weight: normal; font-size: 0.9em; padding: 0 8px; }
table.grid th.rowtitle { writing-mode: vertical-rl; transform: rotate(180deg); }
table.grid td { padding: 0; }
.columns { display: flex; }
.columns span { text-align: center; font-size: 0.9em; }
.note { color: #555; font-size: 0.9em; }
";

/// The whole page.
pub(super) fn page(demos: &[Demonstration], films: &BTreeMap<&str, Film>) -> String {
    let mut s = String::new();
    s.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    s.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    s.push_str("<title>illume gallery: the classic illumination model</title>\n");
    let _ = writeln!(s, "<style>{STYLE}</style>\n</head>\n<body>\n<header>");
    s.push_str("<h1>illume gallery: the classic illumination model in eight demonstrations</h1>\n");
    s.push_str(
        "<p class=\"text\">Rendered by <code>illume gallery</code>. Each image is an ordinary scene \
         file, linked under it and written to <code>scenes/gallery/</code> beside this page: copy it, \
         change a value and run <code>illume render scenes/gallery/NAME.toml</code>. Pixels use \
         the direct mapping, 8-bit = round(255 · clamp(I, 0, 1)), so the numbers in the captions \
         can be read off the images. Plots are drawn from the renderer's own functions.</p>\n<nav>",
    );
    for d in demos {
        let _ = write!(s, "<a href=\"#{}\">{}</a>", d.id, escape(d.title));
    }
    s.push_str("</nav>\n</header>\n");
    for d in demos {
        section(&mut s, d, films);
    }
    s.push_str("</body>\n</html>\n");
    s
}

fn section(s: &mut String, d: &Demonstration, films: &BTreeMap<&str, Film>) {
    let _ = writeln!(
        s,
        "<section id=\"{}\">\n<h2>{}</h2>\n<p class=\"text\">{}</p>\n<div class=\"images\">",
        d.id,
        escape(d.title),
        escape(d.text)
    );
    // Rows marked on images because a scanline plot follows them.
    let marked = |scene: &str| {
        d.plots.iter().find_map(|p| match p {
            PlotSpec::Scanline { scenes, row, .. } if scenes.contains(&scene) => Some(*row),
            _ => None,
        })
    };
    for image in d.images {
        let (w, h) = films
            .get(image.scene)
            .map_or((0, 0), |f| (f.width, f.height));
        let img = format!(
            "<img src=\"images/{}\" width=\"{w}\" height=\"{h}\" alt=\"{}\">",
            image_name(image.scene),
            escape(image.caption)
        );
        s.push_str("<figure>\n");
        match (d.grid, marked(image.scene)) {
            (Some(grid), _) => grid_table(s, &img, &grid, w, h),
            (None, Some(row)) => {
                let _ = writeln!(
                    s,
                    "<div class=\"marked\">{img}<div class=\"row\" style=\"top: {:.3}%\"></div></div>",
                    100.0 * (row as f64 + 0.5) / h.max(1) as f64
                );
            }
            (None, None) => {
                let _ = writeln!(s, "{img}");
            }
        }
        let mark_note = marked(image.scene)
            .map(|row| format!(" The dashed line marks row {row}, plotted below."))
            .unwrap_or_default();
        // A scene file, or a model file rendered on its own.
        let link = super::MODEL_SCENES
            .iter()
            .find(|(name, _)| *name == image.scene)
            .map_or(format!("scenes/gallery/{}", image.scene), |(_, model)| {
                format!("scenes/{model}")
            });
        let label = link.rsplit('/').next().unwrap_or_default().to_string();
        let _ = writeln!(
            s,
            "<figcaption>{}{} <a href=\"{link}\">{label}</a></figcaption>\n</figure>",
            escape(image.caption),
            escape(&mark_note),
        );
    }
    s.push_str("</div>\n");
    if !d.plots.is_empty() {
        s.push_str("<div class=\"plots\">\n");
        for p in d.plots {
            let name = match p {
                PlotSpec::Attenuation { name, .. }
                | PlotSpec::DepthCue { name, .. }
                | PlotSpec::Scanline { name, .. } => name,
            };
            let _ = writeln!(
                s,
                "<figure><img src=\"plots/{name}.svg\" alt=\"plot: {name}\"><figcaption class=\"note\">\
                 plots/{name}.svg</figcaption></figure>"
            );
        }
        s.push_str("</div>\n");
    }
    s.push_str("</section>\n");
}

/// The ambient grid: the image with the row values to its left and the
/// column values under it.
fn grid_table(s: &mut String, img: &str, grid: &super::GridLabels, w: u32, h: u32) {
    let rows = grid.rows.len().max(1) as u32;
    let cols = grid.columns.len().max(1) as u32;
    s.push_str("<table class=\"grid\">\n");
    for (i, label) in grid.rows.iter().enumerate() {
        s.push_str("<tr>");
        if i == 0 {
            let _ = write!(
                s,
                "<th class=\"rowtitle\" rowspan=\"{rows}\">{}</th>",
                escape(grid.row_title)
            );
        }
        let _ = write!(
            s,
            "<th style=\"height: {}px\">I_a = {}</th>",
            h / rows,
            escape(label)
        );
        if i == 0 {
            let _ = write!(s, "<td rowspan=\"{rows}\">{img}</td>");
        }
        s.push_str("</tr>\n");
    }
    let _ = write!(s, "<tr><td></td><td></td><td><div class=\"columns\">");
    for label in grid.columns {
        let _ = write!(
            s,
            "<span style=\"width: {}px\">k_a = {}</span>",
            w / cols,
            escape(label)
        );
    }
    let _ = writeln!(
        s,
        "</div><div class=\"columns\"><span style=\"width: {w}px\">{}</span></div></td></tr>\n</table>",
        escape(grid.column_title)
    );
}
