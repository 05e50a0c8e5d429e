//! Settings that a command line or a batch manifest changes on a loaded
//! scene: the `[image]` and `[render]` keys, each optional.

use super::{Backend, Scene, Shading, SpecularModel};
use crate::film::Encoding;

/// Per-term switches; `None` leaves the scene's setting.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TermOverrides {
    /// The ambient term.
    pub ambient: Option<bool>,
    /// The diffuse term.
    pub diffuse: Option<bool>,
    /// The specular term.
    pub specular: Option<bool>,
    /// Distance attenuation.
    pub attenuation: Option<bool>,
    /// Depth cueing.
    pub depth_cue: Option<bool>,
    /// Mirror reflection.
    pub mirror: Option<bool>,
    /// Emission.
    pub emission: Option<bool>,
}

/// Changes to a scene's image and render settings, named as in the scene
/// file (`docs/scene-format.md`); `None` keeps the scene's value.
#[derive(Clone, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    /// `[image] width`.
    pub width: Option<u32>,
    /// `[image] height`.
    pub height: Option<u32>,
    /// `[image] samples`.
    pub samples: Option<u32>,
    /// `[image] encoding`.
    pub encoding: Option<Encoding>,
    /// `[render] backend`.
    pub backend: Option<Backend>,
    /// `[render] shading`.
    pub shading: Option<Shading>,
    /// `[render] specular`.
    pub specular: Option<SpecularModel>,
    /// `[render] cull_backfaces`.
    pub cull_backfaces: Option<bool>,
    /// `[render] shadows`.
    pub shadows: Option<bool>,
    /// `[render] max_depth`.
    pub max_depth: Option<u32>,
    /// `[render] terms`.
    #[serde(default)]
    pub terms: TermOverrides,
    /// Term images to render beside the image (`--aov`, a manifest's
    /// `"aovs": ["diffuse", "depth"]`), added to the scene's.
    pub aovs: Option<Vec<super::Aov>>,
}

/// The ranges [`Overrides::validate`] enforces, the same as the scene file's.
pub const MAX_IMAGE_SIZE: u32 = 16384;
/// The largest samples-per-pixel count.
pub const MAX_SAMPLES: u32 = 256;
/// The deepest mirror recursion.
pub const MAX_DEPTH: u32 = 64;

impl Overrides {
    /// Refuses values outside the scene file's ranges, saying which and why.
    pub fn validate(&self) -> Result<(), String> {
        let check = |v: Option<u32>, what: &str, lo: u32, hi: u32| match v {
            Some(x) if !(lo..=hi).contains(&x) => Err(format!(
                "{what} must be an integer from {lo} to {hi}, not {x}"
            )),
            _ => Ok(()),
        };
        check(self.width, "width", 1, MAX_IMAGE_SIZE)?;
        check(self.height, "height", 1, MAX_IMAGE_SIZE)?;
        check(self.samples, "samples", 1, MAX_SAMPLES)?;
        check(self.max_depth, "max_depth", 0, MAX_DEPTH)
    }

    /// Applies the overrides to a scene.
    pub fn apply(&self, scene: &mut Scene) {
        let image = &mut scene.image;
        image.width = self.width.unwrap_or(image.width);
        image.height = self.height.unwrap_or(image.height);
        image.samples = self.samples.unwrap_or(image.samples);
        image.encoding = self.encoding.unwrap_or(image.encoding);
        let r = &mut scene.render;
        r.backend = self.backend.unwrap_or(r.backend);
        r.shading = self.shading.unwrap_or(r.shading);
        r.specular = self.specular.unwrap_or(r.specular);
        r.cull_backfaces = self.cull_backfaces.unwrap_or(r.cull_backfaces);
        r.shadows = self.shadows.unwrap_or(r.shadows);
        r.max_depth = self.max_depth.unwrap_or(r.max_depth);
        let (t, o) = (&mut r.terms, &self.terms);
        t.ambient = o.ambient.unwrap_or(t.ambient);
        t.diffuse = o.diffuse.unwrap_or(t.diffuse);
        t.specular = o.specular.unwrap_or(t.specular);
        t.attenuation = o.attenuation.unwrap_or(t.attenuation);
        t.depth_cue = o.depth_cue.unwrap_or(t.depth_cue);
        t.mirror = o.mirror.unwrap_or(t.mirror);
        t.emission = o.emission.unwrap_or(t.emission);
        for &aov in self.aovs.iter().flatten() {
            if !r.aovs.contains(&aov) {
                r.aovs.push(aov);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_change_only_what_they_name() {
        let mut scene = crate::io::parse_scene(
            crate::io::DEFAULT_SCENE,
            std::path::Path::new("default"),
            None,
        )
        .unwrap();
        let before = scene.clone();
        let o: Overrides = serde_json::from_str(
            r#"{"samples": 4, "backend": "trace", "terms": {"specular": false}}"#,
        )
        .unwrap();
        o.validate().unwrap();
        o.apply(&mut scene);
        assert_eq!(scene.image.samples, 4);
        assert_eq!(scene.render.backend, Backend::Trace);
        assert!(!scene.render.terms.specular);
        assert_eq!(scene.image.width, before.image.width);
        assert_eq!(scene.render.shading, before.render.shading);
        assert!(scene.render.terms.diffuse);
        let bad = Overrides {
            samples: Some(0),
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().contains("samples"));
        assert!(serde_json::from_str::<Overrides>(r#"{"sampels": 4}"#).is_err());
    }
}
