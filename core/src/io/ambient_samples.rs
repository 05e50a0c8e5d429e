//! Measured ambient light samples: a CSV file with one sample a line.
//!
//! ```text
//! # measured with a lux meter, 2026-03-01
//! x,y,z,r,g,b
//! 0.5,0.0,0.5,0.11,0.12,0.13
//! ```
//!
//! The first line that is neither blank nor a `#` comment is the header. It
//! must name the six columns `x`, `y`, `z` (world position) and `r`, `g`, `b`
//! (the measured I_a, ≥ 0), each once, in any order and any letter case.
//! Other columns are refused rather than ignored, so that a misspelt name
//! (`R `, `red`) cannot leave a channel unread. Every later line that is not
//! blank or a comment is one sample. A UTF-8 byte-order mark and CRLF line ends
//! are accepted. The format is plain comma-separated numbers, so it is read by
//! hand here: that keeps the line of every error exact.

use super::{FileError, read_text};
use crate::illumination::{AmbientFit, AmbientSample, FitKind, fit_ambient_field};
use crate::math::Rgb;
use glam::Vec3;
use std::path::Path;

const COLUMNS: [&str; 6] = ["x", "y", "z", "r", "g", "b"];

/// Reads the samples file at `path` (see the module docs for the format).
pub fn load_ambient_samples(path: &Path) -> Result<Vec<AmbientSample>, FileError> {
    parse_ambient_samples(&read_text(path)?, path)
}

/// Reads samples from CSV text; `path` names the file in errors.
pub fn parse_ambient_samples(text: &str, path: &Path) -> Result<Vec<AmbientSample>, FileError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, message: String, fix: &str| {
        FileError::new(path, Some(line), message, fix.to_string())
    };
    // For each header position, which of x, y, z, r, g, b it holds.
    let mut header: Option<Vec<usize>> = None;
    let mut samples = Vec::new();
    for (index, raw) in text.split('\n').enumerate() {
        let line = index + 1;
        let content = raw.strip_suffix('\r').unwrap_or(raw).trim();
        if content.is_empty() || content.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = content.split(',').map(|f| unquote(f.trim())).collect();
        let Some(order) = &header else {
            header = Some(parse_header(&fields, line, path)?);
            continue;
        };
        if fields.len() != order.len() {
            return Err(err(
                line,
                format!(
                    "this line has {} values, the header has {} columns",
                    fields.len(),
                    order.len()
                ),
                "give one value per column, x,y,z,r,g,b, separated by commas",
            ));
        }
        let mut values = [0.0f32; 6];
        for (field, &column) in fields.iter().zip(order) {
            let name = COLUMNS[column];
            let v: f32 = field.parse().map_err(|_| {
                err(
                    line,
                    format!("column '{name}': '{field}' is not a number"),
                    "write a decimal number such as 0.25 or 1.5e-2",
                )
            })?;
            if !v.is_finite() {
                return Err(err(
                    line,
                    format!("column '{name}': '{field}' is NaN or infinite"),
                    "use a finite number; leave out a sample that was not measured",
                ));
            }
            if column >= 3 && v < 0.0 {
                return Err(err(
                    line,
                    format!("column '{name}': the intensity {v} is negative"),
                    "intensities are ≥ 0; re-measure, or write 0 for a reading below the \
                     meter's floor",
                ));
            }
            values[column] = v;
        }
        samples.push(AmbientSample {
            position: Vec3::new(values[0], values[1], values[2]),
            intensity: Rgb::new(values[3], values[4], values[5]),
        });
    }
    if header.is_none() {
        return Err(FileError::new(
            path,
            None,
            "the samples file is empty (no header, no samples)",
            "start it with the header line x,y,z,r,g,b and give one sample a line",
        ));
    }
    if samples.is_empty() {
        return Err(FileError::new(
            path,
            None,
            "the samples file has a header but no samples",
            "add one line x,y,z,r,g,b per measurement",
        ));
    }
    Ok(samples)
}

fn unquote(field: &str) -> &str {
    field
        .strip_prefix('"')
        .and_then(|f| f.strip_suffix('"'))
        .map_or(field, str::trim)
}

fn parse_header(fields: &[&str], line: usize, path: &Path) -> Result<Vec<usize>, FileError> {
    let err =
        |message: String, fix: &str| FileError::new(path, Some(line), message, fix.to_string());
    if fields.iter().any(|f| f.parse::<f64>().is_ok()) {
        return Err(err(
            "the first line holds numbers, not the column names".to_string(),
            "add the header line x,y,z,r,g,b above the samples",
        ));
    }
    let mut order = Vec::with_capacity(fields.len());
    for field in fields {
        let name = field.to_ascii_lowercase();
        let Some(column) = COLUMNS.iter().position(|&c| c == name) else {
            return Err(err(
                format!("unknown column '{field}'"),
                "the columns are x, y, z (position) and r, g, b (intensity); remove or \
                 rename the others",
            ));
        };
        if order.contains(&column) {
            return Err(err(
                format!("the column '{name}' appears twice"),
                "name each of x, y, z, r, g, b once",
            ));
        }
        order.push(column);
    }
    let missing: Vec<&str> = COLUMNS
        .iter()
        .enumerate()
        .filter(|(i, _)| !order.contains(i))
        .map(|(_, c)| *c)
        .collect();
    if !missing.is_empty() {
        return Err(err(
            format!("the header lacks the column(s) {}", missing.join(", ")),
            "the header must name x, y, z, r, g and b, for example x,y,z,r,g,b",
        ));
    }
    Ok(order)
}

/// Reads the samples file at `path` and fits a field of the given kind; a
/// refused fit is reported against the file, with the fit's advice as the fix.
pub fn fit_ambient_file(path: &Path, kind: FitKind) -> Result<AmbientFit, FileError> {
    let samples = load_ambient_samples(path)?;
    fit_ambient_field(&samples, kind)
        .map_err(|e| FileError::new(path, None, e.to_string(), e.fix()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Vec<AmbientSample>, FileError> {
        parse_ambient_samples(text, Path::new("room.csv"))
    }

    fn line_of(text: &str) -> (Option<usize>, String) {
        let e = parse(text).unwrap_err();
        (e.line, e.message)
    }

    #[test]
    fn ambient_csv_reads_bom_crlf_comments_and_any_column_order() {
        let text = "\u{feff}# measured 2026-03-01\r\n\r\nR,G,B,X,Y,Z\r\n0.1,0.2,0.3,1,2,3\r\n# a comment\r\n  0.4 , 0.5 , 0.6 , -1 , 0 , 2.5e-1 \r\n";
        let s = parse(text).unwrap();
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].position, Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(s[0].intensity, Rgb::new(0.1, 0.2, 0.3));
        assert_eq!(s[1].position, Vec3::new(-1.0, 0.0, 0.25));
        assert_eq!(s[1].intensity, Rgb::new(0.4, 0.5, 0.6));
        let quoted = parse("\"x\",\"y\",\"z\",\"r\",\"g\",\"b\"\n1,2,3,0,0,0\n").unwrap();
        assert_eq!(quoted.len(), 1);
    }

    #[test]
    fn ambient_csv_errors_name_the_line() {
        let head = "# comment\nx,y,z,r,g,b\n";
        let (line, msg) = line_of(&format!("{head}0,0,0,0.1,0.1,0.1\n\n1,1,abc,0.1,0.1,0.1\n"));
        assert_eq!(line, Some(5));
        assert!(msg.contains("'z'") && msg.contains("not a number"), "{msg}");

        let (line, msg) = line_of(&format!("{head}0,0,0,0.1,NaN,0.1\n"));
        assert_eq!(line, Some(3));
        assert!(msg.contains("NaN or infinite"), "{msg}");
        let (_, msg) = line_of(&format!("{head}0,0,0,0.1,inf,0.1\n"));
        assert!(msg.contains("NaN or infinite"), "{msg}");

        let (line, msg) = line_of(&format!(
            "{head}0,0,0,0.1,0.1,0.1\r\n0,0,0,0.1,-0.2,0.1\r\n"
        ));
        assert_eq!(line, Some(4));
        assert!(msg.contains("negative"), "{msg}");

        let (line, msg) = line_of(&format!("{head}0,0,0,0.1,0.1\n"));
        assert_eq!(line, Some(3));
        assert!(
            msg.contains("5 values") && msg.contains("6 columns"),
            "{msg}"
        );
    }

    #[test]
    fn ambient_csv_header_problems() {
        assert_eq!(line_of("0,0,0,1,1,1\n").0, Some(1));
        let (line, msg) = line_of("\n#c\nx,y,z,r,g,b,lux\n");
        assert_eq!(line, Some(3));
        assert!(msg.contains("unknown column 'lux'"), "{msg}");
        assert!(line_of("x,y,z,r,g,g\n").1.contains("twice"));
        assert!(line_of("x,y,z,r,g\n").1.contains("lacks the column(s) b"));
        let e = parse("# nothing\n").unwrap_err();
        assert_eq!(e.line, None);
        assert!(e.message.contains("empty"));
        assert!(
            parse("x,y,z,r,g,b\n")
                .unwrap_err()
                .message
                .contains("no samples")
        );
    }
}
