//! Pixels: a linear f32 RGB film, the sub-pixel sample pattern both backends
//! share, and the encodings from linear values to 8-bit pixels.

use crate::math::Rgb;
use glam::Vec2;

/// How linear values map to 8-bit pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// A value maps directly to a pixel: `round(255 · clamp(v, 0, 1))`, so 0.5 → 128.
    #[default]
    Linear,
    /// The sRGB transfer curve, for display on a monitor.
    Srgb,
}

/// A linear, unclamped RGB image, row-major from the top-left corner.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width · height` pixels, each the mean of its samples.
    pub pixels: Vec<Rgb>,
}

impl Film {
    /// A film filled with one colour.
    pub fn new(width: u32, height: u32, fill: Rgb) -> Self {
        Film {
            width,
            height,
            pixels: vec![fill; width as usize * height as usize],
        }
    }

    /// Copies a rectangle of pixels, row-major and `width` wide, into the film
    /// with its top-left corner at `(x0, y0)` (how both backends assemble tiles).
    ///
    /// # Panics
    /// If the rectangle does not fit inside the film.
    pub fn write_rect(&mut self, x0: u32, y0: u32, width: u32, pixels: &[Rgb]) {
        let w = width as usize;
        for (row, chunk) in pixels.chunks(w).enumerate() {
            let start = (y0 as usize + row) * self.width as usize + x0 as usize;
            self.pixels[start..start + w].copy_from_slice(chunk);
        }
    }

    /// The pixel at column `x`, row `y`.
    #[inline]
    pub fn get(&self, x: u32, y: u32) -> Rgb {
        self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// The peak signal-to-noise ratio in dB between the 8-bit encodings
    /// (direct mapping) of two films of the same size; infinite when equal.
    ///
    /// # Formula
    /// ```text
    /// PSNR = 10·log10(255² / MSE),  MSE over every channel of every pixel
    /// ```
    ///
    /// # Panics
    /// If the films differ in size.
    pub fn psnr(&self, other: &Film) -> f64 {
        assert_eq!(
            (self.width, self.height),
            (other.width, other.height),
            "films differ in size"
        );
        let (a, b) = (
            self.to_rgb8(Encoding::Linear),
            other.to_rgb8(Encoding::Linear),
        );
        let mse = a
            .iter()
            .zip(&b)
            .map(|(&p, &q)| (p as f64 - q as f64).powi(2))
            .sum::<f64>()
            / a.len() as f64;
        if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        }
    }

    /// 8-bit RGB bytes, row-major, each channel clamped to [0, 1] and encoded.
    pub fn to_rgb8(&self, encoding: Encoding) -> Vec<u8> {
        use rayon::prelude::*;
        let mut out = vec![0u8; self.pixels.len() * 3];
        // Rows of 4096 pixels or so per task, on all cores.
        const CHUNK: usize = 4096;
        out.par_chunks_mut(3 * CHUNK)
            .zip(self.pixels.par_chunks(CHUNK))
            .for_each(|(out, pixels)| {
                for (o, p) in out.chunks_exact_mut(3).zip(pixels) {
                    for (o, c) in o.iter_mut().zip(p.to_array()) {
                        *o = encode(c, encoding);
                    }
                }
            });
        out
    }
}

/// A linear value to an 8-bit code: clamp to [0, 1], apply the encoding,
/// round to nearest (so 0.5 → 128 with the direct mapping). NaN maps to 0.
#[inline]
pub fn encode(value: f32, encoding: Encoding) -> u8 {
    let v = if value.is_nan() {
        0.0
    } else {
        value.clamp(0.0, 1.0)
    };
    let v = match encoding {
        Encoding::Linear => v,
        Encoding::Srgb => {
            if v <= 0.003_130_8 {
                12.92 * v
            } else {
                1.055 * v.powf(1.0 / 2.4) - 0.055
            }
        }
    };
    (v * 255.0 + 0.5) as u8
}

/// The sub-pixel positions of `n` samples in the unit square, the same for
/// every pixel and both backends.
///
/// # Guarantees
/// One sample is the pixel centre (0.5, 0.5). A square count k² is a regular
/// k × k grid of cell centres; any other count is a Hammersley set (x = (i+½)/n,
/// y = the base-2 radical inverse of i, shifted by half a cell).
pub fn sample_offsets(n: u32) -> Vec<Vec2> {
    let n = n.max(1);
    let k = (n as f32).sqrt().round() as u32;
    if k * k == n {
        let mut out = Vec::with_capacity(n as usize);
        for j in 0..k {
            for i in 0..k {
                out.push(Vec2::new(
                    (i as f32 + 0.5) / k as f32,
                    (j as f32 + 0.5) / k as f32,
                ));
            }
        }
        return out;
    }
    (0..n)
        .map(|i| {
            let y = (i.reverse_bits() as f64 / (1u64 << 32) as f64) as f32;
            Vec2::new((i as f32 + 0.5) / n as f32, (y + 0.5 / n as f32).fract())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use Encoding;

    #[test]
    fn direct_mapping_reads_the_numbers() {
        assert_eq!(encode(0.5, Encoding::Linear), 128);
        assert_eq!(encode(0.0, Encoding::Linear), 0);
        assert_eq!(encode(1.0, Encoding::Linear), 255);
        assert_eq!(encode(7.0, Encoding::Linear), 255);
        assert_eq!(encode(-1.0, Encoding::Linear), 0);
        assert_eq!(encode(f32::NAN, Encoding::Linear), 0);
        assert_eq!(encode(0.2, Encoding::Linear), 51);
    }

    #[test]
    fn rectangles_land_where_asked() {
        let mut film = Film::new(4, 3, Rgb::ZERO);
        film.write_rect(1, 1, 2, &[Rgb::X, Rgb::Y, Rgb::Z, Rgb::ONE]);
        assert_eq!(film.get(1, 1), Rgb::X);
        assert_eq!(film.get(2, 1), Rgb::Y);
        assert_eq!(film.get(1, 2), Rgb::Z);
        assert_eq!(film.get(2, 2), Rgb::ONE);
        assert_eq!(film.get(0, 1), Rgb::ZERO);
        assert_eq!(film.get(3, 2), Rgb::ZERO);
    }

    #[test]
    fn psnr_of_one_code_everywhere() {
        let a = Film::new(4, 4, Rgb::splat(0.5));
        let b = Film::new(4, 4, Rgb::splat(129.0 / 255.0));
        assert_eq!(a.psnr(&a), f64::INFINITY);
        // 0.5 → 128, 129/255 → 129: MSE 1, PSNR = 20·log10(255).
        assert!((a.psnr(&b) - 20.0 * 255f64.log10()).abs() < 1e-9);
    }

    #[test]
    fn srgb_mapping_matches_the_standard() {
        // sRGB(0.5) = 0.7354 → 188; sRGB(0.2) = 0.4845 → 124.
        assert_eq!(encode(0.5, Encoding::Srgb), 188);
        assert_eq!(encode(0.2, Encoding::Srgb), 124);
        assert_eq!(encode(1.0, Encoding::Srgb), 255);
    }

    #[test]
    fn sample_patterns_are_inside_and_centred() {
        assert_eq!(sample_offsets(1), vec![Vec2::splat(0.5)]);
        for n in [2, 3, 4, 5, 8, 9, 16] {
            let s = sample_offsets(n);
            assert_eq!(s.len(), n as usize);
            assert!(
                s.iter()
                    .all(|p| p.x > 0.0 && p.x < 1.0 && p.y > 0.0 && p.y < 1.0)
            );
            let mean = s.iter().copied().sum::<Vec2>() / n as f32;
            assert!(mean.distance(Vec2::splat(0.5)) < 0.15, "{n}: {mean}");
        }
    }
}
