//! glTF materials in the classic model: the metallic–roughness rule
//! ([`material_from_metallic_roughness`]), KHR_materials_specular and
//! KHR_materials_emissive_strength, and the base-colour texture with its
//! sampler and KHR_texture_transform.
//!
//! Only the base-colour texture is read (the classic model has no term for
//! normal, occlusion or metallic–roughness maps). A texture whose image
//! cannot be had — no source, a format illume does not decode (WebP, KTX2,
//! DDS, AVIF), a missing or broken file — is left out with a warning, and
//! the material keeps its factors.

use super::super::FileError;
use super::Loader;
use super::buffer::read_uri;
use super::json::Model;
use crate::math::Rgb;
use crate::scene::{Material, Texture, TextureMap, Wrap};
use glam::Vec2;
use serde_json::Value;
use std::sync::Arc;

/// The shininess range of [`material_from_metallic_roughness`]: n = 2/α² − 2
/// is 0 at roughness 1 (a highlight over the whole lit side) and unbounded as
/// roughness → 0, so it is kept within [1, 10⁴].
pub const GLTF_SHININESS_RANGE: (f32, f32) = (1.0, 1.0e4);

/// The classic model's coefficients for a glTF metallic–roughness material.
///
/// # Formula
/// ```text
/// k_d = base·(1 − metallic)
/// k_s = 0.04·(1 − metallic) + base·metallic     (mix(0.04, base, metallic))
/// n   = clamp(2/α² − 2, 1, 10⁴),  α = roughness²
/// k_a = k_d
/// k_e = emissive·strength
/// ```
/// The diffuse colour of a metal is black and its specular colour is its
/// base colour; a dielectric reflects 4 % specularly (glTF's F0 for an index of
/// refraction of 1.5). The exponent is the Phong lobe that matches a Beckmann
/// (and, closely, GGX) distribution of width α (Walter et al., "Microfacet
/// models for refraction", EGSR 2007, §5.2), with glTF's α = roughness².
/// k_a = k_d because glTF has no ambient colour: the ambient light then shows
/// the surface's own colour, as ambient occlusion–free PBR viewers do.
/// `base`, `metallic` and `roughness` are clamped to [0, 1].
pub fn material_from_metallic_roughness(
    name: &str,
    base: Rgb,
    metallic: f32,
    roughness: f32,
    emission: Rgb,
) -> Material {
    let base = base.clamp(Rgb::ZERO, Rgb::ONE);
    let metallic = if metallic.is_finite() {
        metallic.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let roughness = if roughness.is_finite() {
        roughness.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let kd = base * (1.0 - metallic);
    let ks = Rgb::splat(0.04) * (1.0 - metallic) + base * metallic;
    let alpha = roughness * roughness;
    let (lo, hi) = GLTF_SHININESS_RANGE;
    let shininess = if alpha > 0.0 {
        (2.0 / (alpha * alpha) - 2.0).clamp(lo, hi)
    } else {
        hi
    };
    Material {
        name: name.to_string(),
        ka: kd,
        kd,
        ks,
        shininess,
        emission: emission.max(Rgb::ZERO),
        ..Material::default()
    }
}
fn material_from(m: &gltf::Material) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, _alpha] = pbr.base_color_factor();
    let strength = m.emissive_strength().unwrap_or(1.0);
    let emission = Rgb::from(m.emissive_factor()) * strength;
    let name = m
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| format!("material {}", m.index().unwrap_or(0)));
    let base = Rgb::new(r, g, b);
    let mut material = material_from_metallic_roughness(
        &name,
        base,
        pbr.metallic_factor(),
        pbr.roughness_factor(),
        if emission.is_finite() {
            emission
        } else {
            Rgb::ZERO
        },
    );
    if let Some(s) = m.specular() {
        material.ks = specular_extension(
            base,
            pbr.metallic_factor(),
            s.specular_factor(),
            Rgb::from(s.specular_color_factor()),
        );
    }
    material
}

/// k_s under KHR_materials_specular: the dielectric's 4 % scaled by
/// `specularColorFactor · specularFactor` (clamped to 1), mixed with the base
/// colour by metallic as without the extension:
/// k_s = min(0.04·color·factor, 1)·(1 − metallic) + base·metallic.
pub fn specular_extension(base: Rgb, metallic: f32, factor: f32, color: Rgb) -> Rgb {
    let clean = |v: f32, default: f32| {
        if v.is_finite() {
            v.clamp(0.0, 1.0)
        } else {
            default
        }
    };
    let metallic = clean(metallic, 0.0);
    let factor = clean(factor, 1.0);
    let color = if color.is_finite() {
        color.max(Rgb::ZERO)
    } else {
        Rgb::ONE
    };
    let dielectric = (Rgb::splat(0.04) * color * factor).min(Rgb::ONE);
    dielectric * (1.0 - metallic) + base.clamp(Rgb::ZERO, Rgb::ONE) * metallic
}

/// KHR_texture_transform of a texture reference: the matrix that takes a
/// vertex's (u, v) to where the texture is read, and the texture
/// coordinate set it overrides.
///
/// # Formula
/// ```text
/// (u′, v′, 1)ᵀ = T(offset) · R(rotation) · S(scale) · (u, v, 1)ᵀ
/// u′ =  cos r · sx · u + sin r · sy · v + ox
/// v′ = −sin r · sx · u + cos r · sy · v + oy
/// ```
/// (KHR_texture_transform, "glTF Schema Updates"; the rotation is
/// counter-clockwise in the image, whose v runs down.) The map is affine, so
/// applying it to the vertices' coordinates before interpolation equals
/// applying it to each interpolated one, which is how illume uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// The 2×3 matrix as its three columns: (u′, v′) = c0·u + c1·v + c2.
    pub columns: [Vec2; 3],
    /// `texCoord`, when the extension gives one.
    pub tex_coord: Option<u32>,
}

impl UvTransform {
    /// The transform in a textureInfo's `extensions`, if any; `None` also
    /// when it is the identity.
    pub fn from_texture_info(info: &Value) -> Option<UvTransform> {
        let t = info.get("extensions")?.get("KHR_texture_transform")?;
        let pair = |key: &str, default: [f32; 2]| {
            t.get(key)
                .and_then(Value::as_array)
                .filter(|a| a.len() == 2)
                .and_then(|a| Some([a[0].as_f64()? as f32, a[1].as_f64()? as f32]))
                .filter(|v| v.iter().all(|c| c.is_finite()))
                .unwrap_or(default)
        };
        let offset = pair("offset", [0.0, 0.0]);
        let scale = pair("scale", [1.0, 1.0]);
        let r = t
            .get("rotation")
            .and_then(Value::as_f64)
            .map(|r| r as f32)
            .filter(|r| r.is_finite())
            .unwrap_or(0.0);
        let tex_coord = t.get("texCoord").and_then(Value::as_u64).map(|s| s as u32);
        let (sin, cos) = r.sin_cos();
        let columns = [
            Vec2::new(cos * scale[0], -sin * scale[0]),
            Vec2::new(sin * scale[1], cos * scale[1]),
            Vec2::from(offset),
        ];
        let identity = [Vec2::X, Vec2::Y, Vec2::ZERO];
        (columns != identity || tex_coord.is_some()).then_some(UvTransform { columns, tex_coord })
    }

    /// Where the texture is read for the vertex coordinate `uv`.
    #[inline]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        self.columns[0] * uv.x + self.columns[1] * uv.y + self.columns[2]
    }
}

/// How a primitive reads its material's base-colour texture.
pub struct BaseTexture {
    /// `textures[i]`.
    pub texture: usize,
    /// The TEXCOORD set (the transform's override applied).
    pub set: u32,
    /// KHR_texture_transform.
    pub transform: Option<UvTransform>,
}

impl Loader<'_> {
    /// The base-colour texture of `materials[index]`, if it names one.
    pub(super) fn base_texture(&self, index: usize) -> Option<BaseTexture> {
        let m = self.document.materials().nth(index)?;
        let info = m.pbr_metallic_roughness().base_color_texture()?;
        let json = self
            .json
            .get("materials")?
            .get(index)?
            .get("pbrMetallicRoughness")?
            .get("baseColorTexture")?;
        let transform = UvTransform::from_texture_info(json);
        Some(BaseTexture {
            texture: info.texture().index(),
            set: transform
                .and_then(|t| t.tex_coord)
                .unwrap_or(info.tex_coord()),
            transform,
        })
    }

    /// `materials[index]` in the classic model, with its base-colour texture
    /// if its image can be had (else a warning).
    pub(super) fn material(&mut self, index: usize) -> Result<Option<Material>, FileError> {
        let Some(gm) = self.document.materials().nth(index) else {
            return Err(super::json::invalid(
                self.path,
                format!("a primitive refers to materials[{index}], which does not exist"),
            ));
        };
        let mut m = material_from(&gm);
        if let Some(base) = self.base_texture(index) {
            m.maps.diffuse = self.texture_map(base.texture, index);
        }
        Ok(Some(m))
    }

    /// `textures[index]`: its image decoded (once) from sRGB, wrapped as its
    /// sampler says; `None`, with a warning, when the image cannot be had.
    fn texture_map(&mut self, index: usize, material: usize) -> Option<TextureMap> {
        let place = format!("materials[{material}]: textures[{index}]");
        let model: &Model = self.model;
        let t = model.textures.get(index)?;
        let image = match (t.source, t.extension_source()) {
            (Some(s), _) => s,
            (None, Some((name, _))) => {
                self.warnings.warn(
                    self.path,
                    None,
                    "gltf-texture-format-unsupported",
                    format!(
                        "{place} has its image only through {name}, a format illume does not decode"
                    ),
                    "drew the material without that texture",
                );
                return None;
            }
            (None, None) => {
                self.warnings.warn(
                    self.path,
                    None,
                    "gltf-texture-without-source",
                    format!("{place} has no source image"),
                    "drew the material without that texture",
                );
                return None;
            }
        };
        let texture = match self.textures.get(&image) {
            Some(t) => t.clone()?,
            None => {
                let t = self.decode_image(image, &place);
                self.textures.insert(image, t.clone());
                t?
            }
        };
        let gt = self.document.textures().nth(index)?;
        let wrap = |m: gltf::texture::WrappingMode| match m {
            gltf::texture::WrappingMode::ClampToEdge => Wrap::Clamp,
            gltf::texture::WrappingMode::MirroredRepeat => Wrap::Mirror,
            gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
        };
        let sampler = gt.sampler();
        let source = match model.images.get(image).and_then(|i| i.uri.as_deref()) {
            Some(uri) if !uri.starts_with("data:") => uri.to_string(),
            _ => format!("{} image {image}", self.path.display()),
        };
        Some(TextureMap {
            texture,
            wrap: [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())],
            source,
            transform: None,
        })
    }

    /// `images[index]`, decoded; `None`, with a warning, when it cannot be.
    fn decode_image(&self, index: usize, place: &str) -> Option<Arc<Texture>> {
        let warn = |kind: &'static str, why: String| {
            self.warnings.warn(
                self.path,
                None,
                kind,
                format!("{place}: images[{index}] {why}"),
                "drew the material without that texture",
            );
            None
        };
        let Some(image) = self.model.images.get(index) else {
            return warn("gltf-texture-unreadable", "does not exist".into());
        };
        let bytes = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => {
                match read_uri(self.path, &self.base, uri, &format!("images[{index}]")) {
                    Ok(b) => b,
                    Err(e) => {
                        return warn(
                            "gltf-texture-unreadable",
                            format!("cannot be read ({})", e.message),
                        );
                    }
                }
            }
            (None, Some(v)) => match self.buffers.view(self.path, self.model, v) {
                Ok(b) => b.to_vec(),
                Err(e) => {
                    return warn(
                        "gltf-texture-unreadable",
                        format!("cannot be read ({})", e.message),
                    );
                }
            },
            (None, None) => {
                return warn(
                    "gltf-texture-unreadable",
                    "has neither uri nor bufferView".into(),
                );
            }
        };
        if !is_png_or_jpeg(&bytes) {
            let what = image
                .mime_type
                .clone()
                .unwrap_or_else(|| "not PNG or JPEG".into());
            return warn(
                "gltf-texture-format-unsupported",
                format!("is {what}, a format illume does not decode"),
            );
        }
        match super::super::decode_texture(&bytes, self.path) {
            Ok(t) => Some(Arc::new(t)),
            Err(e) => warn(
                "gltf-texture-unreadable",
                format!("does not decode: {}", e.message),
            ),
        }
    }
}

fn is_png_or_jpeg(bytes: &[u8]) -> bool {
    bytes.starts_with(b"\x89PNG") || bytes.starts_with(&[0xFF, 0xD8, 0xFF])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_specular_extension_scales_the_dielectric_reflectance() {
        let base = Rgb::new(0.8, 0.4, 0.2);
        // Without tint or scale it is the plain rule's k_s.
        let plain = material_from_metallic_roughness("m", base, 0.25, 0.5, Rgb::ZERO).ks;
        let same = specular_extension(base, 0.25, 1.0, Rgb::ONE);
        assert!((plain - same).abs().max_element() < 1e-7);
        // Factor 0.5 and a red tint on a dielectric: 0.04 · (1, 0.5, 0.5) · 0.5.
        let k = specular_extension(base, 0.0, 0.5, Rgb::new(1.0, 0.5, 0.5));
        assert!((k - Rgb::new(0.02, 0.01, 0.01)).abs().max_element() < 1e-7);
        // A metal ignores it: k_s = base.
        assert_eq!(specular_extension(base, 1.0, 0.0, Rgb::ZERO), base);
        // Colour factors up to 1/0.04 would exceed 1: clamped.
        assert_eq!(
            specular_extension(base, 0.0, 1.0, Rgb::splat(100.0)),
            Rgb::ONE
        );
    }

    #[test]
    fn metallic_roughness_maps_to_the_classic_coefficients() {
        let base = Rgb::new(0.8, 0.4, 0.2);
        // A dielectric of roughness 0.5: α = 0.25, n = 2/0.0625 − 2 = 30.
        let d = material_from_metallic_roughness("d", base, 0.0, 0.5, Rgb::ZERO);
        assert_eq!(d.kd, base);
        assert_eq!(d.ka, base);
        assert_eq!(d.ks, Rgb::splat(0.04));
        assert!((d.shininess - 30.0).abs() < 1e-4, "{}", d.shininess);
        // A metal: no diffuse colour, its base colour reflected specularly.
        let m = material_from_metallic_roughness("m", base, 1.0, 0.5, Rgb::ZERO);
        assert_eq!(m.kd, Rgb::ZERO);
        assert_eq!(m.ka, Rgb::ZERO);
        assert_eq!(m.ks, base);
        assert!((m.shininess - 30.0).abs() < 1e-4);
        // Half metallic: the mix.
        let h = material_from_metallic_roughness("h", base, 0.5, 0.5, Rgb::ZERO);
        assert!((h.kd - base * 0.5).abs().max_element() < 1e-6);
        assert!((h.ks - (Rgb::splat(0.02) + base * 0.5)).abs().max_element() < 1e-6);
        // The exponent stays in its range at both ends of roughness.
        let rough = material_from_metallic_roughness("r", base, 0.0, 1.0, Rgb::ZERO);
        assert_eq!(rough.shininess, GLTF_SHININESS_RANGE.0);
        let smooth = material_from_metallic_roughness("s", base, 0.0, 0.0, Rgb::ZERO);
        assert_eq!(smooth.shininess, GLTF_SHININESS_RANGE.1);
        // Emission passes through; out-of-range inputs are clamped.
        let e = material_from_metallic_roughness("e", Rgb::splat(2.0), -1.0, 0.5, Rgb::splat(3.0));
        assert_eq!((e.kd, e.emission), (Rgb::ONE, Rgb::splat(3.0)));
    }

    #[test]
    fn the_texture_transform_is_offset_rotation_scale() {
        let info: Value = serde_json::from_str(
            r#"{"index": 0, "extensions": {"KHR_texture_transform":
                {"offset": [0.5, 0.25], "rotation": 1.5707963, "scale": [2, 3], "texCoord": 1}}}"#,
        )
        .unwrap();
        let t = UvTransform::from_texture_info(&info).unwrap();
        assert_eq!(t.tex_coord, Some(1));
        // u' = cos·2·u + sin·3·v + 0.5, v' = −sin·2·u + cos·3·v + 0.25 at r = π/2:
        // (1, 0) → (0.5, −1.75); (0, 1) → (3.5, 0.25).
        assert!((t.apply(Vec2::new(1.0, 0.0)) - Vec2::new(0.5, -1.75)).length() < 1e-6);
        assert!((t.apply(Vec2::new(0.0, 1.0)) - Vec2::new(3.5, 0.25)).length() < 1e-6);
        // Scale and offset alone: uv·scale + offset, as MTL's -s and -o.
        let info: Value = serde_json::from_str(
            r#"{"extensions": {"KHR_texture_transform": {"offset": [0.1, 0.2], "scale": [4, 5]}}}"#,
        )
        .unwrap();
        let t = UvTransform::from_texture_info(&info).unwrap();
        assert!((t.apply(Vec2::new(0.5, 0.5)) - Vec2::new(2.1, 2.7)).length() < 1e-6);
        // None, or the identity: no transform.
        assert!(UvTransform::from_texture_info(&serde_json::json!({"index": 0})).is_none());
        let identity = serde_json::json!({"extensions": {"KHR_texture_transform": {}}});
        assert!(UvTransform::from_texture_info(&identity).is_none());
    }
}
