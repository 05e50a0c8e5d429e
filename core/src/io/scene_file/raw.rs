//! The scene file's TOML as serde reads it: every value keeps its source span
//! (for error lines), unknown keys and wrong types are refused here. The
//! setting enums are the scene's own (`Backend`, `Shading`, …), which derive
//! `Deserialize`.

use crate::film::Encoding;
use crate::math::Rgb;
use crate::scene::{Backend, Shading, SpecularModel};
use serde::Deserialize;
use std::collections::BTreeMap;
use toml::Spanned;

pub(super) type S<T> = Spanned<T>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    pub(super) image: Option<RawImage>,
    pub(super) camera: Option<RawCamera>,
    pub(super) render: Option<RawRender>,
    pub(super) ambient: Option<RawAmbient>,
    pub(super) depth_cue: Option<S<RawDepthCue>>,
    #[serde(default)]
    pub(super) lights: Vec<S<RawLight>>,
    #[serde(default)]
    pub(super) materials: BTreeMap<String, S<RawMaterial>>,
    #[serde(default)]
    pub(super) objects: Vec<S<RawObject>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawImage {
    pub(super) width: Option<S<i64>>,
    pub(super) height: Option<S<i64>>,
    pub(super) background: Option<S<[f32; 3]>>,
    pub(super) samples: Option<S<i64>>,
    pub(super) encoding: Option<Encoding>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub(super) eye: Option<S<[f64; 3]>>,
    pub(super) target: Option<S<[f64; 3]>>,
    pub(super) up: Option<S<[f32; 3]>>,
    pub(super) fov: Option<S<f32>>,
    pub(super) near: Option<S<f32>>,
    pub(super) far: Option<S<f32>>,
    pub(super) projection: Option<RawProjection>,
    pub(super) view_height: Option<S<f32>>,
    pub(super) gltf: Option<S<String>>,
    pub(super) gltf_camera: Option<S<RawCameraPick>>,
}

#[derive(Deserialize, Clone)]
#[serde(untagged)]
pub(super) enum RawCameraPick {
    Index(i64),
    Name(String),
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawProjection {
    Perspective,
    Orthographic,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRender {
    pub(super) backend: Option<Backend>,
    pub(super) shading: Option<Shading>,
    pub(super) cull_backfaces: Option<bool>,
    pub(super) specular: Option<SpecularModel>,
    pub(super) shadows: Option<bool>,
    pub(super) max_depth: Option<S<i64>>,
    pub(super) terms: Option<RawTerms>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTerms {
    pub(super) ambient: Option<bool>,
    pub(super) diffuse: Option<bool>,
    pub(super) specular: Option<bool>,
    pub(super) attenuation: Option<bool>,
    pub(super) depth_cue: Option<bool>,
    pub(super) mirror: Option<bool>,
    pub(super) emission: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAmbient {
    pub(super) intensity: Option<S<RawCoef>>,
    pub(super) field: Option<S<RawField>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawField {
    pub(super) fit: Option<String>,
    pub(super) samples: Option<String>,
    pub(super) r: Option<Vec<f32>>,
    pub(super) g: Option<Vec<f32>>,
    pub(super) b: Option<Vec<f32>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
pub(super) enum RawCoef {
    Scalar(f32),
    Rgb([f32; 3]),
}

impl RawCoef {
    pub(super) fn rgb(self) -> Rgb {
        match self {
            RawCoef::Scalar(s) => Rgb::splat(s),
            RawCoef::Rgb(c) => Rgb::from(c),
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDepthCue {
    pub(super) color: Option<S<[f32; 3]>>,
    pub(super) front: S<f32>,
    pub(super) back: S<f32>,
    pub(super) front_scale: Option<S<f32>>,
    pub(super) back_scale: Option<S<f32>>,
    pub(super) curve: Option<RawCurve>,
    pub(super) steepness: Option<S<f32>>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawCurve {
    Linear,
    Sigmoid,
    Smoothstep,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLight {
    pub(super) kind: Option<RawLightKind>,
    pub(super) position: Option<S<[f64; 3]>>,
    pub(super) direction: Option<S<[f32; 3]>>,
    pub(super) intensity: Option<S<RawCoef>>,
    pub(super) attenuation: Option<S<RawAttenuation>>,
    pub(super) exponent: Option<S<f32>>,
    pub(super) cutoff: Option<S<f32>>,
    pub(super) inner_cone: Option<S<f32>>,
    pub(super) outer_cone: Option<S<f32>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawLightKind {
    Point,
    Directional,
    Spot,
}

#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum RawAttenuation {
    Named(String),
    Coefficients {
        c1: Option<f32>,
        c2: Option<f32>,
        c3: Option<f32>,
        range: Option<f32>,
    },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) color: Option<S<[f32; 3]>>,
    pub(super) ka: Option<S<RawCoef>>,
    pub(super) kd: Option<S<RawCoef>>,
    pub(super) ks: Option<S<RawCoef>>,
    pub(super) specular_color: Option<S<[f32; 3]>>,
    pub(super) shininess: Option<S<f32>>,
    pub(super) mirror: Option<S<RawCoef>>,
    pub(super) specular: Option<SpecularModel>,
    pub(super) emission: Option<S<RawCoef>>,
    pub(super) unlit: Option<bool>,
    pub(super) texture: Option<S<String>>,
    pub(super) ambient_texture: Option<S<String>>,
    pub(super) specular_texture: Option<S<String>>,
    pub(super) texture_wrap: Option<RawWrap>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawWrap {
    Repeat,
    Clamp,
    Mirror,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    pub(super) name: Option<String>,
    pub(super) sphere: Option<S<RawSphere>>,
    pub(super) plane: Option<S<RawPlane>>,
    pub(super) mesh: Option<S<String>>,
    pub(super) material: Option<S<String>>,
    pub(super) transform: Option<S<RawTransform>>,
    pub(super) crease_angle: Option<S<f32>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSphere {
    pub(super) center: [f64; 3],
    pub(super) radius: f32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPlane {
    pub(super) point: [f64; 3],
    pub(super) normal: [f32; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTransform {
    pub(super) translate: Option<[f64; 3]>,
    pub(super) rotate_x: Option<f32>,
    pub(super) rotate_y: Option<f32>,
    pub(super) rotate_z: Option<f32>,
    pub(super) scale: Option<RawCoef>,
}
