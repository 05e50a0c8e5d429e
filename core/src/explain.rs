//! `illume explain`: every quantity of the model behind one pixel (SPEC §4),
//! as JSON of the documented shape or as text with the lecture's symbols.
//!
//! The numbers come from the backends' own probes (`raster::probe`,
//! `trace::probe`), which run the very code that renders the image with a
//! recorder attached, so `rgb8` is exactly the pixel of the rendered PNG.

use crate::film::{Encoding, encode};
use crate::illumination::{Interpolation, LightTerm, SampleRecord, VertexShade};
use crate::math::Rgb;
use crate::scene::{Backend, Light, Scene, Shading, SpecularModel};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// One pixel, explained.
#[derive(Clone, Debug, PartialEq)]
pub struct Explanation {
    /// (x, y) from the top-left corner.
    pub pixel: (u32, u32),
    /// The backend that rendered it.
    pub backend: Backend,
    /// The shading method.
    pub shading: Shading,
    /// What each sample saw.
    pub samples: Vec<SampleRecord>,
    /// The pixel: the samples' mean, unclamped.
    pub value: Rgb,
    /// Each channel clamped to [0, 1].
    pub clamped: Rgb,
    /// The 8-bit pixel, in the scene's encoding.
    pub rgb8: [u8; 3],
    /// The encoding of `rgb8`.
    pub encoding: Encoding,
}

/// Why a pixel cannot be explained.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ExplainError {
    /// The pixel lies outside the image.
    #[error("pixel {x},{y} is outside the {width} × {height} image (x from 0 to {}, y from 0 to {})", width - 1, height - 1)]
    Outside {
        /// The pixel asked for.
        x: u32,
        /// See `x`.
        y: u32,
        /// The image's size.
        width: u32,
        /// See `width`.
        height: u32,
    },
    /// The scene is one the renderers cannot draw ([`Scene::validate`]).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
}

/// Explains pixel `(x, y)` of the scene as its settings render it.
///
/// ```
/// let scene = illume::io::parse_scene(illume::io::DEFAULT_SCENE, "d".as_ref(), None).unwrap();
/// let e = illume::explain(&scene, 480, 300).unwrap();
/// assert_eq!(e.to_json(&scene)["pixel"], serde_json::json!([480, 300]));
/// assert!(matches!(
///     illume::explain(&scene, 960, 0),
///     Err(illume::ExplainError::Outside { width: 960, .. })
/// ));
/// ```
pub fn explain(scene: &Scene, x: u32, y: u32) -> Result<Explanation, ExplainError> {
    scene.validate()?;
    let (width, height) = (scene.image.width, scene.image.height);
    if x >= width || y >= height {
        return Err(ExplainError::Outside {
            x,
            y,
            width,
            height,
        });
    }
    let (value, samples) = match scene.render.backend {
        Backend::Raster => crate::raster::probe(scene, x, y),
        Backend::Trace => crate::trace::probe(scene, x, y),
    };
    let encoding = scene.image.encoding;
    Ok(Explanation {
        pixel: (x, y),
        backend: scene.render.backend,
        shading: scene.render.shading,
        samples,
        value,
        clamped: value.clamp(Rgb::ZERO, Rgb::ONE),
        rgb8: value.to_array().map(|c| encode(c, encoding)),
        encoding,
    })
}

fn v3(v: glam::Vec3) -> Value {
    json!([v.x, v.y, v.z])
}

/// A position of the scene in the coordinates of its file: as stored, or
/// in f64 with the scene's origin added back when it has one (far from the
/// origin, [`Scene::origin`]).
fn world_json(scene: &Scene, p: glam::Vec3) -> Value {
    if scene.origin == glam::DVec3::ZERO {
        return v3(p);
    }
    let w = p.as_dvec3() + scene.origin;
    json!([w.x, w.y, w.z])
}

/// [`world_json`] as text, `(x, y, z)` with four decimals.
fn world_text(scene: &Scene, p: glam::Vec3) -> String {
    let w = p.as_dvec3() + scene.origin;
    format!("({:.4}, {:.4}, {:.4})", w.x, w.y, w.z)
}

fn light_json(scene: &Scene, l: &LightTerm) -> Value {
    let kind = scene.lights.get(l.index).map_or("?", Light::kind_name);
    let mut o = json!({
        "index": l.index,
        "kind": kind,
        "to_light": l.sample.map(|s| v3(s.to_light)),
        "distance": l.sample.map(|s| if s.distance.is_finite() { json!(s.distance) } else { json!("infinite") }),
        "attenuation": l.sample.map(|s| s.attenuation),
        "spot": l.sample.map(|s| s.spot),
        "radiance": l.sample.map(|s| v3(s.radiance)),
        "n_dot_l": l.n_dot_l,
        "theta_degrees": l.n_dot_l.clamp(-1.0, 1.0).acos().to_degrees(),
        "visible": l.visible,
        "diffuse": v3(l.diffuse),
        "specular": v3(l.specular),
    });
    if let Some(h) = &l.highlight {
        let m = o.as_object_mut().expect("an object");
        match h.model {
            SpecularModel::Phong => {
                m.insert("reflected".into(), v3(h.vector));
                m.insert("r_dot_v".into(), json!(h.cosine));
            }
            SpecularModel::Blinn => {
                m.insert("half".into(), v3(h.vector));
                m.insert("n_dot_h".into(), json!(h.cosine));
            }
        }
        m.insert("specular_model".into(), json!(h.model));
        m.insert("specular_factor".into(), json!(h.factor));
    }
    o
}

fn terms_json(t: &crate::illumination::TermContributions, mirror: Rgb) -> Value {
    json!({
        "ambient": v3(t.ambient),
        "diffuse": v3(t.diffuse),
        "specular": v3(t.specular),
        "mirror": v3(mirror),
        "emission": v3(t.emission),
    })
}

fn vertex_json(scene: &Scene, v: &VertexShade) -> Value {
    json!({
        "index": v.index,
        "position": world_json(scene, v.position),
        "normal": v3(v.normal),
        "ambient_light": v3(v.ambient_light),
        "lights": v.lights.iter().map(|l| light_json(scene, l)).collect::<Vec<_>>(),
        "terms": terms_json(&v.terms, Rgb::ZERO),
        "intensity": v3(v.intensity),
    })
}

fn sample_json(scene: &Scene, s: &SampleRecord) -> Value {
    let hit = s.hit.map(|h| {
        let object = scene.objects.get(h.object);
        let material = object.map(|o| &scene.materials[o.material as usize]);
        json!({
            "object": h.object,
            "name": object.map(|o| o.name.clone()),
            "triangle": h.triangle,
            "position": world_json(scene, h.position),
            "normal": v3(h.normal),
            "to_viewer": v3(h.to_viewer),
            "depth": h.depth,
            "back_face": h.back_face,
            "material": material.map(|m| json!({
                "name": m.name,
                "ka": v3(m.ka), "kd": v3(m.kd), "ks": v3(m.ks),
                "shininess": m.shininess,
                "mirror": v3(m.mirror),
                "emission": v3(m.emission),
                "unlit": m.unlit,
                "textures": {
                    "ambient": m.maps.ambient.as_ref().map(|t| t.source.clone()),
                    "diffuse": m.maps.diffuse.as_ref().map(|t| t.source.clone()),
                    "specular": m.maps.specular.as_ref().map(|t| t.source.clone()),
                },
            })),
            "uv": h.uv.map(|uv| [uv.x, uv.y]),
            "tint": {
                "ambient": v3(h.tint.ambient),
                "diffuse": v3(h.tint.diffuse),
                "specular": v3(h.tint.specular),
            },
        })
    });
    let interpolation = s.interpolation.as_ref().map(|i| match i {
        Interpolation::Flat { anchor } => json!({
            "method": "flat",
            "anchor": vertex_json(scene, anchor),
        }),
        Interpolation::Gouraud { weights, vertices } => json!({
            "method": "gouraud",
            "weights": v3(*weights),
            "vertices": vertices.iter().map(|v| vertex_json(scene, v)).collect::<Vec<_>>(),
        }),
    });
    json!({
        "offset": [s.offset.x, s.offset.y],
        "hit": hit,
        "ambient_light": s.hit.map(|_| v3(s.ambient_light)),
        "lights": s.lights.iter().map(|l| light_json(scene, l)).collect::<Vec<_>>(),
        "interpolation": interpolation,
        "terms": terms_json(&s.terms, s.mirror),
        "bounces": s.bounces.iter().map(|b| json!({
            "depth": b.depth,
            "reflectance": v3(b.reflectance),
            "direction": v3(b.direction),
            "hit": b.hit.map(|(o, p)| json!({ "object": o, "position": world_json(scene, p) })),
            "seen": v3(b.seen),
            "contribution": v3(b.contribution),
        })).collect::<Vec<_>>(),
        "intensity": v3(s.intensity),
        "depth_cue": s.depth_cue.map(|c| json!({ "z": c.z, "s": c.s, "color": v3(c.color) })),
        "value": v3(s.value),
    })
}

impl Explanation {
    /// The JSON object of SPEC §4 (with keys added, none renamed).
    pub fn to_json(&self, scene: &Scene) -> Value {
        json!({
            "pixel": [self.pixel.0, self.pixel.1],
            "backend": self.backend,
            "shading": self.shading,
            "encoding": self.encoding,
            "samples": self.samples.iter().map(|s| sample_json(scene, s)).collect::<Vec<_>>(),
            "value": v3(self.value),
            "clamped": v3(self.clamped),
            "rgb8": self.rgb8,
        })
    }

    /// A readable account, labelled with the lecture's symbols.
    pub fn to_text(&self, scene: &Scene) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "pixel ({}, {}) — {:?} backend, {:?} shading, {} sample{}",
            self.pixel.0,
            self.pixel.1,
            self.backend,
            self.shading,
            self.samples.len(),
            if self.samples.len() == 1 { "" } else { "s" }
        );
        for (k, s) in self.samples.iter().enumerate() {
            sample_text(&mut t, scene, k, s);
        }
        let _ = writeln!(
            t,
            "\npixel value (mean of the samples) = {}",
            rgb_text(self.value)
        );
        let _ = writeln!(
            t,
            "clamped to [0, 1]                 = {}",
            rgb_text(self.clamped)
        );
        let _ = writeln!(
            t,
            "8-bit ({:?})                   = [{}, {}, {}]",
            self.encoding, self.rgb8[0], self.rgb8[1], self.rgb8[2]
        );
        t
    }
}

/// A colour as explain prints it.
fn rgb_text(v: Rgb) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// A vector as explain prints it.
fn vec_text(v: glam::Vec3) -> String {
    format!("({:.4}, {:.4}, {:.4})", v.x, v.y, v.z)
}

/// The lines of each light's share at a point, indented by `indent`.
fn lights_text(t: &mut String, scene: &Scene, lights: &[LightTerm], indent: &str) {
    for l in lights {
        let _ = writeln!(t, "{indent}light {}:", l.index);
        match l.sample {
            None => {
                let _ = writeln!(t, "{indent}  at the point itself: adds nothing");
            }
            Some(ls) => {
                let distance = if ls.distance.is_finite() {
                    format!("{:.4}", ls.distance)
                } else {
                    "∞".into()
                };
                if matches!(scene.lights.get(l.index), Some(Light::Spot { .. })) {
                    let _ = writeln!(
                        t,
                        "{indent}  L = {}, d = {distance}, f_att = {:.6}, f_spot = {:.6}, f_spot·f_att·I_p = {}",
                        vec_text(ls.to_light),
                        ls.attenuation,
                        ls.spot,
                        rgb_text(ls.radiance)
                    );
                } else {
                    let _ = writeln!(
                        t,
                        "{indent}  L = {}, d = {distance}, f_att = {:.6}, f_att·I_p = {}",
                        vec_text(ls.to_light),
                        ls.attenuation,
                        rgb_text(ls.radiance)
                    );
                }
                let _ = writeln!(
                    t,
                    "{indent}  N·L = cos θ = {:.6} (θ = {:.2}°){}",
                    l.n_dot_l,
                    l.n_dot_l.clamp(-1.0, 1.0).acos().to_degrees(),
                    if l.n_dot_l <= 0.0 {
                        ": behind the surface, no light"
                    } else if !l.visible {
                        ": in shadow"
                    } else {
                        ""
                    }
                );
                if let Some(hl) = &l.highlight {
                    let (name, dot) = match hl.model {
                        SpecularModel::Phong => ("R", "R·V"),
                        SpecularModel::Blinn => ("H", "N·H"),
                    };
                    let _ = writeln!(
                        t,
                        "{indent}  {name} = {}, {dot} = {:.6}, spec = max({dot}, 0)^n = {:.6}",
                        vec_text(hl.vector),
                        hl.cosine,
                        hl.factor
                    );
                }
                let _ = writeln!(
                    t,
                    "{indent}  diffuse  f_att·I_p·k_d·(N·L) = {}",
                    rgb_text(l.diffuse)
                );
                let _ = writeln!(
                    t,
                    "{indent}  specular f_att·I_p·k_s·spec  = {}",
                    rgb_text(l.specular)
                );
            }
        }
    }
}

/// One sample's lines of [`Explanation::to_text`].
fn sample_text(t: &mut String, scene: &Scene, k: usize, s: &SampleRecord) {
    let _ = writeln!(
        t,
        "\nsample {k} at ({:.3}, {:.3}) in the pixel",
        s.offset.x, s.offset.y
    );
    let Some(h) = &s.hit else {
        let _ = writeln!(t, "  hits nothing: the background {}", rgb_text(s.value));
        return;
    };
    let o = &scene.objects[h.object];
    let m = &scene.materials[o.material as usize];
    let _ = writeln!(
        t,
        "  hits object {} '{}'{}{}",
        h.object,
        o.name,
        h.triangle
            .map(|t| format!(", triangle {t}"))
            .unwrap_or_default(),
        if h.back_face {
            " (its back face, normal turned)"
        } else {
            ""
        }
    );
    let _ = writeln!(t, "  P   = {}", world_text(scene, h.position));
    let _ = writeln!(t, "  N   = {}", vec_text(h.normal));
    let _ = writeln!(t, "  V   = {}", vec_text(h.to_viewer));
    let _ = writeln!(t, "  z_o = {:.4}", h.depth);
    let _ = writeln!(
        t,
        "  material '{}': k_a = {}, k_d = {}, k_s = {}, n = {}, k_r = {}, k_e = {}",
        m.name,
        rgb_text(m.ka),
        rgb_text(m.kd),
        rgb_text(m.ks),
        m.shininess,
        rgb_text(m.mirror),
        rgb_text(m.emission)
    );
    for (what, map) in [
        ("map_Ka", &m.maps.ambient),
        ("map_Kd", &m.maps.diffuse),
        ("map_Ks", &m.maps.specular),
    ] {
        if let Some(map) = map {
            let _ = writeln!(t, "    {what} {}", map.source);
        }
    }
    if let Some(uv) = h.uv {
        let _ = writeln!(t, "  (u, v) = ({:.4}, {:.4})", uv.x, uv.y);
    }
    if h.tint != crate::scene::Tint::NONE {
        let _ = writeln!(
            t,
            "  textures and vertex colour at P multiply k_a by {}, k_d by {}, k_s by {}",
            rgb_text(h.tint.ambient),
            rgb_text(h.tint.diffuse),
            rgb_text(h.tint.specular)
        );
    }
    let _ = writeln!(t, "  I_a(P) = {}", rgb_text(s.ambient_light));
    lights_text(t, scene, &s.lights, "  ");
    match &s.interpolation {
        Some(Interpolation::Flat { anchor }) => {
            let _ = writeln!(
                t,
                "  flat: the model at the polygon's centroid {} with its normal {}:",
                world_text(scene, anchor.position),
                vec_text(anchor.normal)
            );
            lights_text(t, scene, &anchor.lights, "    ");
            let _ = writeln!(t, "    I = {}", rgb_text(anchor.intensity));
        }
        Some(Interpolation::Gouraud { weights, vertices }) => {
            let _ = writeln!(
                t,
                "  Gouraud: I = {:.4}·I_{} + {:.4}·I_{} + {:.4}·I_{}",
                weights.x,
                vertices[0].index,
                weights.y,
                vertices[1].index,
                weights.z,
                vertices[2].index
            );
            for v in vertices.iter() {
                let _ = writeln!(
                    t,
                    "    vertex {}: P = {}, N = {}, I = {}",
                    v.index,
                    world_text(scene, v.position),
                    vec_text(v.normal),
                    rgb_text(v.intensity)
                );
                lights_text(t, scene, &v.lights, "      ");
            }
        }
        None => {}
    }
    let _ = writeln!(t, "  terms:");
    let _ = writeln!(
        t,
        "    ambient  I_a·k_a         = {}",
        rgb_text(s.terms.ambient)
    );
    let _ = writeln!(
        t,
        "    diffuse  Σ               = {}",
        rgb_text(s.terms.diffuse)
    );
    let _ = writeln!(
        t,
        "    specular Σ               = {}",
        rgb_text(s.terms.specular)
    );
    let _ = writeln!(t, "    mirror   k_r·I_reflected = {}", rgb_text(s.mirror));
    let _ = writeln!(
        t,
        "    emission k_e             = {}",
        rgb_text(s.terms.emission)
    );
    for b in &s.bounces {
        let _ = writeln!(
            t,
            "    bounce {}: k_r = {}, sees {} along {} → {}",
            b.depth,
            rgb_text(b.reflectance),
            match b.hit {
                Some((o, _)) => format!("object {o}"),
                None => "the background".into(),
            },
            vec_text(b.direction),
            rgb_text(b.contribution)
        );
    }
    let _ = writeln!(t, "  I   = {} (before depth cueing)", rgb_text(s.intensity));
    match &s.depth_cue {
        Some(q) => {
            let _ = writeln!(
                t,
                "  depth cue: z_o = {:.4}, s_o = {:.6}, I_dc = {}: I' = s_o·I + (1 − s_o)·I_dc = {}",
                q.z,
                q.s,
                rgb_text(q.color),
                rgb_text(s.value)
            );
        }
        None => {
            let _ = writeln!(t, "  no depth cue: I' = I = {}", rgb_text(s.value));
        }
    }
}
