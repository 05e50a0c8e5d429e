//! `illume plot … -o x.png`: a chart's SVG to PNG through resvg, with the
//! machine's fonts (the core writes SVG only, so it needs no resvg).
use std::sync::OnceLock;

/// Why an SVG could not be rasterized.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot rasterize the plot: {0}")]
pub struct SvgError(String);

/// A rasterized chart.
#[derive(Clone, Debug)]
pub struct Png {
    /// The encoded PNG file.
    pub bytes: Vec<u8>,
    /// Whether a font was found; without one the PNG has no text (no crash).
    pub has_text: bool,
}

/// The system fonts, loaded once per process (the scan takes tens of ms).
fn fonts() -> &'static std::sync::Arc<resvg::usvg::fontdb::Database> {
    static FONTS: OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> = OnceLock::new();
    FONTS.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        db.load_system_fonts();
        // usvg's generic `sans-serif` means Arial unless told otherwise; point
        // it at a family this machine has.
        for family in ["DejaVu Sans", "Liberation Sans", "Noto Sans"] {
            let query = resvg::usvg::fontdb::Query {
                families: &[resvg::usvg::fontdb::Family::Name(family)],
                ..Default::default()
            };
            if db.query(&query).is_some() {
                db.set_sans_serif_family(family);
                break;
            }
        }
        std::sync::Arc::new(db)
    })
}

/// Renders an SVG document to an RGBA PNG of the document's own size.
pub fn svg_to_png(svg: &str) -> Result<Png, SvgError> {
    rasterize(svg, fonts().clone())
}

fn rasterize(
    svg: &str,
    fontdb: std::sync::Arc<resvg::usvg::fontdb::Database>,
) -> Result<Png, SvgError> {
    let has_text = !fontdb.is_empty();
    let options = resvg::usvg::Options {
        fontdb,
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &options).map_err(|e| SvgError(e.to_string()))?;
    let size = tree.size().to_int_size();
    let (width, height) = (size.width(), size.height());
    let mut pixmap = resvg::tiny_skia::Pixmap::new(width, height)
        .ok_or_else(|| SvgError(format!("cannot make a {width} × {height} image")))?;
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::default(),
        &mut pixmap.as_mut(),
    );
    let rgba: Vec<u8> = pixmap
        .pixels()
        .iter()
        .flat_map(|p| {
            let c = p.demultiply();
            [c.red(), c.green(), c.blue(), c.alpha()]
        })
        .collect();
    let mut bytes = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut bytes, width, height);
        encoder.set_color(png::ColorType::Rgba);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| SvgError(e.to_string()))?;
        writer
            .write_image_data(&rgba)
            .map_err(|e| SvgError(e.to_string()))?;
    }
    Ok(Png { bytes, has_text })
}

#[cfg(test)]
mod tests {
    use super::*;
    use illume::film::Film;
    use illume::math::Rgb;
    use illume::plot::{CHART_SIZE, scanline_chart};

    /// The width and height in a PNG's header (IHDR, after the signature).
    fn size(png: &Png) -> (u32, u32) {
        let be = |at: usize| u32::from_be_bytes(png.bytes[at..at + 4].try_into().unwrap());
        (be(16), be(20))
    }

    #[test]
    fn svg_rasterizes_to_its_own_size() {
        let film = Film::new(8, 2, Rgb::splat(0.5));
        let svg = scanline_chart(&film, 0, "t").unwrap().to_svg();
        let png = svg_to_png(&svg).unwrap();
        assert_eq!(&png.bytes[1..4], b"PNG");
        assert_eq!(size(&png), CHART_SIZE);
    }

    #[test]
    fn no_font_means_no_text_not_a_crash() {
        let svg = r#"<svg xmlns="http://www.w3.org/2000/svg" width="40" height="20"><rect width="40" height="20" fill="white"/><text x="2" y="15" font-size="12">f_att</text></svg>"#;
        let empty = std::sync::Arc::new(resvg::usvg::fontdb::Database::new());
        let png = rasterize(svg, empty).unwrap();
        assert!(!png.has_text);
        assert_eq!(size(&png), (40, 20));
    }
}
