//! Textures: images that vary a material's coefficients over a surface
//! (SPEC §1). A colour texture multiplies the material colour, so
//! `k_a = ka·color·T(u, v)` and `k_d = kd·color·T(u, v)`; a specular texture
//! multiplies `k_s`.
//!
//! Texels are stored linear (8-bit colour images are sRGB-decoded when
//! loaded), row 0 at the top: `(u, v) = (0, 0)` is the top-left corner of the
//! image, as in glTF (OBJ's `vt` counts v from the bottom; its loader flips
//! it). A lookup is bilinear between the four nearest texel centres, wrapped
//! per axis as the file says. Against aliasing when a texture is minified,
//! every texture keeps a mipmap pyramid (each level a 2×2 box filter of the
//! one below, in linear light) and a lookup with a footprint of more than
//! one texel blends the two levels around `log2(footprint)` (trilinear); a
//! footprint of one texel or less reads level 0 only, so a texture drawn
//! texel for texel comes out exactly.

use crate::math::Rgb;
use glam::Vec2;
use std::sync::Arc;

/// How texture coordinates outside [0, 1] are brought back in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// The texture tiles the plane (OBJ's default, glTF's REPEAT).
    #[default]
    Repeat,
    /// Coordinates are clamped to the edge texels (MTL `-clamp on`, glTF CLAMP_TO_EDGE).
    Clamp,
    /// Every other tile is mirrored (glTF MIRRORED_REPEAT).
    Mirror,
}

/// One level of a mipmap pyramid.
#[derive(Clone, Debug, PartialEq)]
struct Level {
    width: u32,
    height: u32,
    texels: Vec<Rgb>,
}

impl Level {
    #[inline]
    fn texel(&self, x: u32, y: u32) -> Rgb {
        self.texels[(y * self.width + x) as usize]
    }

    /// The next smaller level: each texel the mean of (up to) 2×2 texels.
    fn halve(&self) -> Level {
        let width = (self.width / 2).max(1);
        let height = (self.height / 2).max(1);
        let mut texels = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let (x0, y0) = (2 * x, 2 * y);
                let x1 = (x0 + 1).min(self.width - 1);
                let y1 = (y0 + 1).min(self.height - 1);
                texels.push(
                    (self.texel(x0, y0)
                        + self.texel(x1, y0)
                        + self.texel(x0, y1)
                        + self.texel(x1, y1))
                        * 0.25,
                );
            }
        }
        Level {
            width,
            height,
            texels,
        }
    }

    /// Bilinear lookup at `(u, v)` (texel centres at `(i + ½)/width`).
    fn bilinear(&self, uv: Vec2, wrap: [Wrap; 2]) -> Rgb {
        let x = uv.x * self.width as f32 - 0.5;
        let y = uv.y * self.height as f32 - 0.5;
        let (fx, fy) = (x.floor(), y.floor());
        let (tx, ty) = (x - fx, y - fy);
        let (ix, iy) = (fx as i64, fy as i64);
        let x0 = wrap_index(ix, self.width, wrap[0]);
        let x1 = wrap_index(ix + 1, self.width, wrap[0]);
        let y0 = wrap_index(iy, self.height, wrap[1]);
        let y1 = wrap_index(iy + 1, self.height, wrap[1]);
        let top = self.texel(x0, y0) * (1.0 - tx) + self.texel(x1, y0) * tx;
        let bottom = self.texel(x0, y1) * (1.0 - tx) + self.texel(x1, y1) * tx;
        // Exact at texel centres: weight 0 contributes nothing.
        if ty == 0.0 {
            top
        } else {
            top * (1.0 - ty) + bottom * ty
        }
    }
}

/// The texel index for integer coordinate `i` on an axis of `n` texels.
#[inline]
fn wrap_index(i: i64, n: u32, wrap: Wrap) -> u32 {
    let n = n as i64;
    let k = match wrap {
        Wrap::Repeat => i.rem_euclid(n),
        Wrap::Clamp => i.clamp(0, n - 1),
        Wrap::Mirror => {
            let m = i.rem_euclid(2 * n);
            if m < n { m } else { 2 * n - 1 - m }
        }
    };
    k as u32
}

/// A texture image, linear, with its mipmap pyramid.
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    levels: Vec<Level>,
}

impl Texture {
    /// A texture of `width × height` linear texels, row 0 at the top.
    ///
    /// # Panics
    /// If the size is zero or `texels` has the wrong length.
    pub fn new(width: u32, height: u32, texels: Vec<Rgb>) -> Texture {
        assert!(width > 0 && height > 0);
        assert_eq!(texels.len(), (width * height) as usize);
        let mut levels = vec![Level {
            width,
            height,
            texels,
        }];
        while let Some(last) = levels.last()
            && (last.width > 1 || last.height > 1)
        {
            let next = last.halve();
            levels.push(next);
        }
        Texture { levels }
    }

    /// Width and height of the full-resolution image.
    pub fn size(&self) -> (u32, u32) {
        (self.levels[0].width, self.levels[0].height)
    }

    /// The number of mipmap levels (1 for a 1×1 texture).
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// The texture at `uv`, bilinear, over a footprint of `footprint` texels
    /// of level 0 (the larger extent of a pixel's image in the texture; 0 or
    /// less than 1 reads level 0). Never negative, never NaN for finite input.
    pub fn sample(&self, uv: Vec2, wrap: [Wrap; 2], footprint: f32) -> Rgb {
        let uv = if uv.is_finite() { uv } else { Vec2::ZERO };
        if footprint.is_nan() || footprint <= 1.0 || self.levels.len() == 1 {
            return self.levels[0].bilinear(uv, wrap);
        }
        let lod = footprint.log2().min((self.levels.len() - 1) as f32);
        let lo = lod.floor() as usize;
        let t = lod - lo as f32;
        let a = self.levels[lo].bilinear(uv, wrap);
        if t == 0.0 || lo + 1 >= self.levels.len() {
            return a;
        }
        let b = self.levels[lo + 1].bilinear(uv, wrap);
        a * (1.0 - t) + b * t
    }
}

/// A texture as a material uses it: the image, how it wraps, and where it came from.
#[derive(Clone, Debug)]
pub struct TextureMap {
    /// The image (shared by every material that names the same file).
    pub texture: Arc<Texture>,
    /// Wrap mode along u and along v.
    pub wrap: [Wrap; 2],
    /// The file it was read from, for messages and `explain`.
    pub source: String,
    /// `(scale, offset)`: the texture is read at `uv·scale + offset` (MTL `-s`, `-o`).
    pub transform: Option<(Vec2, Vec2)>,
}

impl PartialEq for TextureMap {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.texture, &other.texture)
            && self.wrap == other.wrap
            && self.transform == other.transform
    }
}

impl TextureMap {
    /// The texture's value at `uv` over a footprint of `footprint` (the
    /// extent of a pixel along u and along v, in uv units).
    #[inline]
    pub fn sample(&self, uv: Vec2, footprint: Vec2) -> Rgb {
        let (w, h) = self.texture.size();
        let (uv, footprint) = match self.transform {
            Some((scale, offset)) => (uv * scale + offset, footprint * scale.abs()),
            None => (uv, footprint),
        };
        let texels = (footprint * Vec2::new(w as f32, h as f32)).max_element();
        self.texture.sample(uv, self.wrap, texels)
    }
}

/// The textures of a material, each optional.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MaterialMaps {
    /// Multiplies k_a (MTL `map_Ka`; by default the diffuse map does).
    pub ambient: Option<TextureMap>,
    /// Multiplies k_d, and k_a where there is no ambient map (MTL `map_Kd`,
    /// glTF base colour, the scene file's `texture`).
    pub diffuse: Option<TextureMap>,
    /// Multiplies k_s (MTL `map_Ks`).
    pub specular: Option<TextureMap>,
}

impl MaterialMaps {
    /// Whether any map is present.
    pub fn any(&self) -> bool {
        self.ambient.is_some() || self.diffuse.is_some() || self.specular.is_some()
    }
}

/// Per-point multipliers of a material's coefficients: from textures and
/// vertex colours. All ones leave the material as it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tint {
    /// Multiplies k_a.
    pub ambient: Rgb,
    /// Multiplies k_d (and an unlit material's colour).
    pub diffuse: Rgb,
    /// Multiplies k_s.
    pub specular: Rgb,
}

impl Tint {
    /// No change.
    pub const NONE: Tint = Tint {
        ambient: Rgb::ONE,
        diffuse: Rgb::ONE,
        specular: Rgb::ONE,
    };

    /// The vertex colour `c` (which multiplies the material colour: k_a and k_d).
    pub fn color(c: Rgb) -> Tint {
        Tint {
            ambient: c,
            diffuse: c,
            specular: Rgb::ONE,
        }
    }

    /// Both tints applied.
    pub fn then(self, other: Tint) -> Tint {
        Tint {
            ambient: self.ambient * other.ambient,
            diffuse: self.diffuse * other.diffuse,
            specular: self.specular * other.specular,
        }
    }
}

impl MaterialMaps {
    /// The texture tint at `uv` (footprint in uv units); [`Tint::NONE`]
    /// without maps or without texture coordinates.
    pub fn tint(&self, uv: Option<Vec2>, footprint: Vec2) -> Tint {
        let Some(uv) = uv else { return Tint::NONE };
        let look = |m: &Option<TextureMap>| m.as_ref().map(|m| m.sample(uv, footprint));
        let diffuse = look(&self.diffuse);
        Tint {
            ambient: look(&self.ambient).or(diffuse).unwrap_or(Rgb::ONE),
            diffuse: diffuse.unwrap_or(Rgb::ONE),
            specular: look(&self.specular).unwrap_or(Rgb::ONE),
        }
    }
}

/// sRGB-encoded value in [0, 1] to linear (IEC 61966-2-1).
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker(w: u32, h: u32) -> Texture {
        let texels = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                Rgb::splat(((x + y) % 2) as f32)
            })
            .collect();
        Texture::new(w, h, texels)
    }

    #[test]
    fn texel_centres_read_their_texel_exactly() {
        let t = checker(4, 2);
        for y in 0..2 {
            for x in 0..4 {
                let uv = Vec2::new((x as f32 + 0.5) / 4.0, (y as f32 + 0.5) / 2.0);
                let want = ((x + y) % 2) as f32;
                assert_eq!(t.sample(uv, [Wrap::Repeat; 2], 1.0), Rgb::splat(want));
            }
        }
    }

    #[test]
    fn bilinear_halfway_between_centres_is_the_mean() {
        let t = Texture::new(2, 1, vec![Rgb::ZERO, Rgb::ONE]);
        let v = t.sample(Vec2::new(0.5, 0.5), [Wrap::Clamp; 2], 0.0);
        assert!((v - Rgb::splat(0.5)).abs().max_element() < 1e-6);
        // A quarter of the way from the first centre (0.25) to the second (0.75).
        let v = t.sample(Vec2::new(0.375, 0.5), [Wrap::Clamp; 2], 0.0);
        assert!((v - Rgb::splat(0.25)).abs().max_element() < 1e-6);
    }

    #[test]
    fn wrap_modes() {
        assert_eq!(wrap_index(-1, 4, Wrap::Repeat), 3);
        assert_eq!(wrap_index(5, 4, Wrap::Repeat), 1);
        assert_eq!(wrap_index(-1, 4, Wrap::Clamp), 0);
        assert_eq!(wrap_index(9, 4, Wrap::Clamp), 3);
        assert_eq!(wrap_index(-1, 4, Wrap::Mirror), 0);
        assert_eq!(wrap_index(4, 4, Wrap::Mirror), 3);
        assert_eq!(wrap_index(5, 4, Wrap::Mirror), 2);
        assert_eq!(wrap_index(8, 4, Wrap::Mirror), 0);
        // Repeat: u and u + 1 read the same value; clamp: beyond the edge is the edge.
        let t = Texture::new(2, 1, vec![Rgb::ZERO, Rgb::ONE]);
        let a = t.sample(Vec2::new(0.3, 0.5), [Wrap::Repeat; 2], 0.0);
        let b = t.sample(Vec2::new(1.3, 0.5), [Wrap::Repeat; 2], 0.0);
        assert!((a - b).abs().max_element() < 1e-6);
        assert_eq!(
            t.sample(Vec2::new(7.0, 0.5), [Wrap::Clamp; 2], 0.0),
            Rgb::ONE
        );
    }

    #[test]
    fn minified_checker_averages_to_grey() {
        let t = checker(64, 64);
        assert_eq!(t.level_count(), 7);
        // A footprint of the whole texture reads the 1×1 level: the mean.
        let v = t.sample(Vec2::new(0.3, 0.7), [Wrap::Repeat; 2], 64.0);
        assert!((v - Rgb::splat(0.5)).abs().max_element() < 1e-6);
        // A footprint of 2 texels reads level 1, where each texel averages 2×2: grey.
        let v = t.sample(Vec2::new(0.3, 0.7), [Wrap::Repeat; 2], 2.0);
        assert!((v - Rgb::splat(0.5)).abs().max_element() < 1e-6);
        // Between levels 0 and 1 the result lies between their values.
        let v = t.sample(Vec2::new(0.5 / 64.0, 0.5 / 64.0), [Wrap::Repeat; 2], 1.5);
        assert!(v.x > 0.0 && v.x < 0.5 + 1e-6);
    }

    #[test]
    fn non_finite_coordinates_give_a_finite_value() {
        let t = checker(4, 4);
        let v = t.sample(
            Vec2::new(f32::NAN, f32::INFINITY),
            [Wrap::Repeat; 2],
            f32::NAN,
        );
        assert!(v.is_finite() && v.min_element() >= 0.0);
    }

    #[test]
    fn srgb_decoding_matches_the_standard() {
        assert_eq!(srgb_to_linear(0.0), 0.0);
        assert!((srgb_to_linear(1.0) - 1.0).abs() < 1e-6);
        // sRGB 0.5 is linear 0.2140.
        assert!((srgb_to_linear(0.5) - 0.21404).abs() < 1e-4);
        assert!((srgb_to_linear(0.04) - 0.04 / 12.92).abs() < 1e-7);
    }
}
