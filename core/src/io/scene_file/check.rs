//! Checks shared by every table's builder: each refuses a value out of its
//! range with the line of the value and a fix.

use super::raw::{RawCoef, S};
use crate::io::{ErrorKind, FileError};
use crate::math::Rgb;
use glam::Vec3;
use std::ops::Range;
use std::path::Path;

/// The largest value of a coefficient the scene file bounds by 1: k_a,
/// k_d, k_s and k_r (`ka`, `kd`, `ks`, `mirror`), a material's `color` and
/// `specular_color`, and the depth cue's `front_scale` and `back_scale`; each
/// lies in [0, MAX_COEFFICIENT]. The builders check them against it, and
/// `illume serve`'s sliders for them end at it.
pub const MAX_COEFFICIENT: f32 = 1.0;

pub(super) struct Ctx<'a> {
    pub(super) text: &'a str,
    pub(super) path: &'a Path,
    /// Where the warnings of the mesh files the scene reads go.
    pub(super) warnings: &'a crate::io::Warnings,
    /// The scene's origin in the file's coordinates ([`far_origin`]): every
    /// position is stored relative to it.
    pub(super) origin: glam::DVec3,
}

pub use crate::math::FAR_FROM_ORIGIN;

/// The origin a scene is stored relative to: its eye, when that lies
/// [`FAR_FROM_ORIGIN`] or more from the file's origin; else (0, 0, 0).
pub(super) fn far_origin(eye: Option<[f64; 3]>) -> glam::DVec3 {
    match eye.map(glam::DVec3::from) {
        Some(e) if e.is_finite() && e.abs().max_element() >= FAR_FROM_ORIGIN => e,
        _ => glam::DVec3::ZERO,
    }
}

impl Ctx<'_> {
    pub(super) fn line(&self, span: &Range<usize>) -> usize {
        self.text[..span.start.min(self.text.len())]
            .bytes()
            .filter(|&b| b == b'\n')
            .count()
            + 1
    }

    /// The line of the table header `[name]` (for a table whose own span
    /// serde does not keep), if the text has one.
    pub(super) fn table_line(&self, name: &str) -> Option<usize> {
        let header = format!("[{name}]");
        self.text
            .lines()
            .position(|l| l.trim_start().starts_with(&header))
            .map(|i| i + 1)
    }

    /// An error of `kind` at the line of `span`.
    pub(super) fn err(
        &self,
        kind: ErrorKind,
        span: &Range<usize>,
        message: impl Into<String>,
        fix: impl Into<String>,
    ) -> FileError {
        FileError::new(self.path, Some(self.line(span)), message, fix).kind(kind)
    }

    /// Why a value read as f32 is not finite: written as `nan` or `inf`, or
    /// a finite number too large for f32 (`1e300`), by the text at `span`.
    fn not_finite(&self, span: &Range<usize>, what: &str) -> (String, &'static str) {
        let text = self
            .text
            .get(span.clone())
            .unwrap_or_default()
            .to_ascii_lowercase();
        if text.contains("nan") || text.contains("inf") {
            (format!("{what} is NaN or infinite"), "use finite numbers")
        } else {
            (
                format!(
                    "{what} is too large: illume computes in 32-bit floats, which end at about 3.4e38"
                ),
                "use a smaller number (intensities and coefficients are usually below 100)",
            )
        }
    }

    /// A position of the file, relative to the scene's origin, in `f32`
    /// (computed in `f64`: nothing of the file's precision is lost before).
    pub(super) fn point(&self, v: &S<[f64; 3]>, what: &str) -> Result<Vec3, FileError> {
        let p = self.local(*v.get_ref());
        if !p.is_finite() {
            let (message, fix) = self.not_finite(&v.span(), what);
            return Err(self.err(ErrorKind::OutOfRange, &v.span(), message, fix));
        }
        Ok(p)
    }

    /// `p` relative to the scene's origin, in `f32` (not checked). With the
    /// origin at (0, 0, 0), the nearest `f32` of each number, as serde
    /// would read it.
    pub(super) fn local(&self, p: [f64; 3]) -> Vec3 {
        let d = glam::DVec3::from(p) - self.origin;
        Vec3::new(d.x as f32, d.y as f32, d.z as f32)
    }

    pub(super) fn finite3(&self, v: &S<[f32; 3]>, what: &str) -> Result<Vec3, FileError> {
        let a = Vec3::from(*v.get_ref());
        if !a.is_finite() {
            let (message, fix) = self.not_finite(&v.span(), what);
            return Err(self.err(ErrorKind::OutOfRange, &v.span(), message, fix));
        }
        Ok(a)
    }

    pub(super) fn colour(
        &self,
        v: &S<[f32; 3]>,
        what: &str,
        max: Option<f32>,
    ) -> Result<Rgb, FileError> {
        let c = self.finite3(v, what)?;
        self.check_range(c, &v.span(), what, max)
    }

    pub(super) fn coef(
        &self,
        v: &S<RawCoef>,
        what: &str,
        max: Option<f32>,
    ) -> Result<Rgb, FileError> {
        let c = v.get_ref().rgb();
        if !c.is_finite() {
            let (message, fix) = self.not_finite(&v.span(), what);
            return Err(self.err(ErrorKind::OutOfRange, &v.span(), message, fix));
        }
        self.check_range(c, &v.span(), what, max)
    }

    pub(super) fn check_range(
        &self,
        c: Rgb,
        span: &Range<usize>,
        what: &str,
        max: Option<f32>,
    ) -> Result<Rgb, FileError> {
        if c.min_element() < 0.0 {
            return Err(self.err(
                ErrorKind::OutOfRange,
                span,
                format!("{what} is negative ({} {} {})", c.x, c.y, c.z),
                "intensities and coefficients must be ≥ 0",
            ));
        }
        if let Some(m) = max.filter(|&m| c.max_element() > m) {
            return Err(self.err(
                ErrorKind::OutOfRange,
                span,
                format!("{what} ({} {} {}) is above {m}", c.x, c.y, c.z),
                format!("{what} must lie in [0, {m}]"),
            ));
        }
        Ok(c)
    }

    pub(super) fn positive(&self, v: &S<f32>, what: &str) -> Result<f32, FileError> {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(self.err(
                ErrorKind::OutOfRange,
                &v.span(),
                format!("{what} must be a finite number > 0, not {x}"),
                format!("give {what} a positive value"),
            ));
        }
        Ok(x)
    }

    pub(super) fn unit(&self, v: &S<f32>, what: &str) -> Result<f32, FileError> {
        let x = *v.get_ref();
        if !(0.0..=MAX_COEFFICIENT).contains(&x) {
            return Err(self.err(
                ErrorKind::OutOfRange,
                &v.span(),
                format!("{what} must lie in [0, {MAX_COEFFICIENT}], not {x}"),
                format!("give {what} a value between 0 and {MAX_COEFFICIENT}"),
            ));
        }
        Ok(x)
    }

    pub(super) fn int_in(
        &self,
        v: &S<i64>,
        what: &str,
        lo: i64,
        hi: i64,
    ) -> Result<u32, FileError> {
        let x = *v.get_ref();
        if !(lo..=hi).contains(&x) {
            return Err(self.err(
                ErrorKind::OutOfRange,
                &v.span(),
                format!("{what} must be an integer from {lo} to {hi}, not {x}"),
                format!("set {what} within {lo}..={hi}"),
            ));
        }
        Ok(x as u32)
    }
}
