//! The illumination model of SPEC §1, written once: every backend and every
//! shading method reduces a visible point to a [`SurfaceSample`] and calls
//! [`shade`] (or [`shade_terms`] to see each term apart), then applies depth
//! cueing with [`Lighting::depth_cue`]. The model never casts a ray: shadows
//! come in through the [`Visibility`] trait, which the ray tracer answers with
//! shadow rays and the rasterizer with [`AlwaysVisible`].
//!
//! # Formula
//! ```text
//! I_λ = I_aλ(P)·k_aλ + Σ_i f_spot,i·f_att(d_i)·I_pλ,i·[k_dλ·max(N·L_i, 0) + k_sλ·spec_i] + k_eλ
//! f_spot,i = 1 for point and directional lights (see [`spot_factor`] for spot lights)
//! spec_i = max(R_i·V, 0)^n  (Phong, R_i = 2(N·L_i)N − L_i)
//!        | max(N·H_i, 0)^n  (Blinn–Phong, H_i = normalize(L_i + V)),  0 where N·L_i ≤ 0
//! I'_λ = s_o·I_λ + (1 − s_o)·I_dcλ                       (depth cueing)
//! ```
//! References: Phong, "Illumination for computer generated pictures" (CACM
//! 1975); Blinn, "Models of light reflection for computer synthesized pictures"
//! (SIGGRAPH 1977); Foley, van Dam et al., *Computer Graphics*, §16.1.

mod ambient_fit;
mod record;

pub use ambient_fit::{
    AmbientFit, AmbientSample, FitError, FitKind, FitResidual, RANK_TOLERANCE, SampleLayout,
    fit_ambient_field, residual_of,
};
pub use record::{
    BounceRecord, CueRecord, HitRecord, Interpolation, SampleRecord, TermSample, VertexShade,
};

use crate::math::Rgb;
use crate::scene::{
    Ambient, AmbientField, Attenuation, DepthCue, DepthCueCurve, Light, Material, Scene,
    SpecularModel, SpotCone, Terms, Tint,
};
use glam::Vec3;

/// The distance below which point-light attenuation treats `d` as this value.
///
/// `1/d` and `1/d²` grow without bound as a surface point approaches the light
/// (the lecture's warning); clamping `d` to 10⁻³ scene units bounds them at 10³
/// and 10⁶, finite, so no inf or NaN ever reaches the image. The safe form
/// needs no guard: `min(1/q, 1)` is computed as `1` whenever `q ≤ 1`,
/// including `q = 0`.
pub const MIN_LIGHT_DISTANCE: f32 = 1e-3;

/// A visible point, reduced to what the model needs.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceSample<'a> {
    /// P, world space.
    pub position: Vec3,
    /// N, the unit shading normal, on the viewer's side of the surface.
    pub normal: Vec3,
    /// V, the unit direction from P to the eye.
    pub to_viewer: Vec3,
    /// The material at P.
    pub material: &'a Material,
    /// What the textures and vertex colours at P multiply k_a, k_d and k_s by
    /// ([`Tint::NONE`] where there are none).
    pub tint: Tint,
}

/// One light as seen from a surface point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// `f_att(d) · I_p`.
    pub radiance: Rgb,
    /// L, the unit direction from the point to the light.
    pub to_light: Vec3,
    /// d, the distance to the light (infinite for directional lights).
    pub distance: f32,
    /// f_att(d).
    pub attenuation: f32,
    /// f_spot(α), the spot light's fall-off off its axis; 1 for other lights.
    pub spot: f32,
}

impl LightSample {
    /// The light's position, for a point light sampled at `point`
    /// (`point + d·L`; infinitely far for a directional light).
    #[inline]
    pub fn position_seen_from(&self, point: Vec3) -> Vec3 {
        point + self.to_light * self.distance
    }
}

/// Answers whether a light reaches a point (shadows).
pub trait Visibility {
    /// Whether nothing blocks the segment from the surface point `point`
    /// towards `light`. An implementation that casts rays knows the surface
    /// it was made for (its geometric normal, to offset the ray's origin).
    fn is_unoccluded(&self, point: Vec3, light: &LightSample) -> bool;
}

/// Every light reaches every point: the classic model, without shadows.
#[derive(Clone, Copy, Debug, Default)]
pub struct AlwaysVisible;

impl Visibility for AlwaysVisible {
    #[inline]
    fn is_unoccluded(&self, _: Vec3, _: &LightSample) -> bool {
        true
    }
}

/// Everything the model reads that does not depend on the point: the lights,
/// the ambient light, the depth cue, and which terms are on.
#[derive(Clone, Copy, Debug)]
pub struct Lighting<'a> {
    /// The light sources.
    pub lights: &'a [Light],
    /// I_a.
    pub ambient: &'a Ambient,
    /// The depth cue, if any and if its term is on.
    pub depth_cue: Option<&'a DepthCue>,
    /// The terms switched on.
    pub terms: Terms,
    /// The default specular formula.
    pub specular: SpecularModel,
    /// Whether a distance between a light and a visible point may pass
    /// [`VAST_DISTANCE`] (the far plane or a light that far from the eye),
    /// where its square overflows f32: the lights' distances are then
    /// measured at any scale ([`sample_light`]), and the rasterizer does not
    /// use its 8-wide path, which squares them.
    pub vast: bool,
}

/// A distance from which squares approach f32's end (3.4·10³⁸): 10¹⁷,
/// with room for sums of squares.
pub const VAST_DISTANCE: f32 = 1e17;

/// The terms of the model at one point, before depth cueing. Their sum is the
/// intensity (see [`TermContributions::total`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TermContributions {
    /// `I_a(P)·k_a`.
    pub ambient: Rgb,
    /// `Σ f_att·I_p·k_d·max(N·L, 0)`.
    pub diffuse: Rgb,
    /// `Σ f_att·I_p·k_s·spec`.
    pub specular: Rgb,
    /// `k_e`, the light the surface emits (for colour-only, unlit materials:
    /// their colour k_d).
    pub emission: Rgb,
}

impl TermContributions {
    /// The terms with k_a, k_d and k_s multiplied by `tint` after the fact
    /// (the model is linear in each): how flat and Gouraud shading apply a
    /// texture per pixel to intensities computed elsewhere. An unlit
    /// material's colour (its `emission` here) follows k_d.
    #[inline]
    pub fn tinted(self, tint: Tint, unlit: bool) -> TermContributions {
        TermContributions {
            ambient: self.ambient * tint.ambient,
            diffuse: self.diffuse * tint.diffuse,
            specular: self.specular * tint.specular,
            emission: if unlit {
                self.emission * tint.diffuse
            } else {
                self.emission
            },
        }
    }

    /// The intensity I: the sum of the terms.
    #[inline]
    pub fn total(&self) -> Rgb {
        self.ambient + self.diffuse + self.specular + self.emission
    }
}

impl<'a> Lighting<'a> {
    /// The lighting of a scene, honouring its term switches.
    pub fn from_scene(scene: &'a Scene) -> Self {
        let terms = scene.render.terms;
        Lighting {
            lights: &scene.lights,
            ambient: &scene.ambient,
            depth_cue: scene.depth_cue.as_ref().filter(|_| terms.depth_cue),
            terms,
            specular: scene.render.specular,
            vast: scene.camera.far >= VAST_DISTANCE
                || scene.lights.iter().any(|l| match *l {
                    Light::Point { position, .. } | Light::Spot { position, .. } => {
                        (position - scene.camera.eye).abs().max_element() >= VAST_DISTANCE
                    }
                    Light::Directional { .. } => false,
                }),
        }
    }

    /// The depth cue's record at view depth `depth`, if a depth cue applies.
    pub fn cue_record(&self, depth: f32) -> Option<CueRecord> {
        self.depth_cue.map(|cue| CueRecord {
            z: depth,
            s: cue.scale(depth),
            color: cue.color,
        })
    }

    /// Applies depth cueing to the intensity of a point at view depth `depth`.
    #[inline]
    pub fn depth_cue(&self, intensity: Rgb, depth: f32) -> Rgb {
        match self.depth_cue {
            Some(cue) => cue.apply(intensity, depth),
            None => intensity,
        }
    }
}

/// The intensity `I` at a point, before depth cueing.
#[inline]
pub fn shade(sample: &SurfaceSample, lighting: &Lighting, visibility: &impl Visibility) -> Rgb {
    shade_terms(sample, lighting, visibility).total()
}

/// The model's terms at a point, each on its own.
#[inline]
pub fn shade_terms(
    sample: &SurfaceSample,
    lighting: &Lighting,
    visibility: &impl Visibility,
) -> TermContributions {
    shade_terms_observed(sample, lighting, visibility, &mut ())
}

/// [`shade_terms`], telling `observer` each light's share as it is computed:
/// the one code path for rendering and for `explain`.
pub fn shade_terms_observed<O: Observer>(
    sample: &SurfaceSample,
    lighting: &Lighting,
    visibility: &impl Visibility,
    observer: &mut O,
) -> TermContributions {
    let m = sample.material;
    let terms = lighting.terms;
    let tint = sample.tint;
    let kd = m.kd * tint.diffuse;
    if m.unlit {
        return TermContributions {
            emission: if terms.emission { kd } else { Rgb::ZERO },
            ..Default::default()
        };
    }
    let mut out = TermContributions {
        emission: if terms.emission {
            m.emission
        } else {
            Rgb::ZERO
        },
        ..Default::default()
    };
    if terms.ambient {
        out.ambient = ambient_at(lighting.ambient, sample.position) * m.ka * tint.ambient;
    }
    if !(terms.diffuse || terms.specular || O::WANTS_DETAIL) {
        return out;
    }
    let ks = m.ks * tint.specular;
    let n = sample.normal;
    let v = sample.to_viewer;
    let model = m.specular.unwrap_or(lighting.specular);
    for (index, light) in lighting.lights.iter().enumerate() {
        let Some(ls) = sample_light(light, sample.position, terms.attenuation) else {
            observer.light(&LightTerm::unreachable(index));
            continue;
        };
        let n_dot_l = n.dot(ls.to_light);
        let facing = n_dot_l > 0.0;
        let visible = facing && visibility.is_unoccluded(sample.position, &ls);
        let mut record = LightTerm {
            index,
            sample: Some(ls),
            n_dot_l,
            visible,
            highlight: None,
            diffuse: Rgb::ZERO,
            specular: Rgb::ZERO,
        };
        if visible {
            if terms.diffuse {
                record.diffuse = ls.radiance * kd * n_dot_l;
                out.diffuse += record.diffuse;
            }
            if terms.specular && (ks != Rgb::ZERO || O::WANTS_DETAIL) {
                let h = highlight(model, n, ls.to_light, v, m.shininess);
                if ks != Rgb::ZERO {
                    record.specular = ls.radiance * ks * h.factor;
                    out.specular += record.specular;
                }
                record.highlight = Some(h);
            }
        }
        observer.light(&record);
    }
    out
}

/// The model of `lighting` for `material` (untinted) as [`wide::shade`](crate::wide::shade())
/// evaluates it, 8 points at a time: for point lights with no attenuation
/// or the safe form, a constant ambient light and a lit material; `None`
/// otherwise. Everything here is what [`shade_terms_observed`]
/// computes before its loop over the lights, in the same way.
pub(crate) fn batch_model(lighting: &Lighting, material: &Material) -> Option<crate::wide::Model> {
    let terms = lighting.terms;
    let tint = Tint::NONE;
    if material.unlit || !matches!(lighting.ambient, Ambient::Constant(_)) || lighting.vast {
        return None;
    }
    let lights = lighting
        .lights
        .iter()
        .map(|light| match *light {
            Light::Point {
                position,
                intensity,
                attenuation,
            } => {
                let safe = match (terms.attenuation, attenuation) {
                    (false, _) | (true, Attenuation::None) => None,
                    (true, Attenuation::Safe { c1, c2, c3 }) => Some([c1, c2, c3]),
                    _ => return None,
                };
                Some(crate::wide::PointLight {
                    position: position.to_array(),
                    intensity: intensity.to_array(),
                    safe,
                })
            }
            _ => None,
        })
        .collect::<Option<Vec<_>>>()?;
    let ambient = if terms.ambient {
        ambient_at(lighting.ambient, Vec3::ZERO) * material.ka * tint.ambient
    } else {
        Rgb::ZERO
    };
    let emission = if terms.emission {
        material.emission
    } else {
        Rgb::ZERO
    };
    let ks = material.ks * tint.specular;
    Some(crate::wide::Model {
        ambient: ambient.to_array(),
        emission: emission.to_array(),
        kd: (material.kd * tint.diffuse).to_array(),
        ks: ks.to_array(),
        shininess: material.shininess,
        diffuse: terms.diffuse,
        specular: terms.specular && ks != Rgb::ZERO,
        blinn: material.specular.unwrap_or(lighting.specular) == SpecularModel::Blinn,
        lights,
    })
}

/// One light's share at a point, as [`shade_terms_observed`] computed it:
/// the quantities of SPEC §1 for `explain`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerm {
    /// The light's index in the scene.
    pub index: usize,
    /// L, d, f_att and `f_att·I_p`; `None` when the point is at the light.
    pub sample: Option<LightSample>,
    /// N·L = cos θ (≤ 0: the light is behind the surface and adds nothing).
    pub n_dot_l: f32,
    /// Whether the light reaches the point: N·L > 0 and nothing blocks it.
    pub visible: bool,
    /// The specular geometry, where the specular term was evaluated.
    pub highlight: Option<Highlight>,
    /// `f_att·I_p·k_d·max(N·L, 0)`.
    pub diffuse: Rgb,
    /// `f_att·I_p·k_s·spec`.
    pub specular: Rgb,
}

impl LightTerm {
    fn unreachable(index: usize) -> Self {
        LightTerm {
            index,
            sample: None,
            n_dot_l: 0.0,
            visible: false,
            highlight: None,
            diffuse: Rgb::ZERO,
            specular: Rgb::ZERO,
        }
    }
}

/// The specular geometry for one light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Highlight {
    /// Phong (R·V) or Blinn–Phong (N·H).
    pub model: SpecularModel,
    /// R = 2(N·L)N − L for Phong, H = normalize(L + V) for Blinn–Phong.
    pub vector: Vec3,
    /// R·V or N·H.
    pub cosine: f32,
    /// spec = max(cosine, 0)^n.
    pub factor: f32,
}

/// Receives each light's share as the model computes it (for `explain`);
/// `()` receives nothing and costs nothing.
pub trait Observer {
    /// Whether the observer wants the specular geometry even where k_s = 0.
    const WANTS_DETAIL: bool = true;
    /// One light's share.
    fn light(&mut self, term: &LightTerm);
}

impl Observer for () {
    const WANTS_DETAIL: bool = false;
    #[inline]
    fn light(&mut self, _: &LightTerm) {}
}

impl Observer for Vec<LightTerm> {
    fn light(&mut self, term: &LightTerm) {
        self.push(*term);
    }
}

/// The specular geometry and factor for a light with `N·L > 0` (see [`specular_factor`]).
#[inline(always)]
pub fn highlight(
    model: SpecularModel,
    n: Vec3,
    to_light: Vec3,
    to_viewer: Vec3,
    shininess: f32,
) -> Highlight {
    let (vector, cosine) = match model {
        SpecularModel::Phong => {
            let r = reflect(to_light, n);
            (r, r.dot(to_viewer))
        }
        SpecularModel::Blinn => match (to_light + to_viewer).try_normalize() {
            Some(h) => (h, n.dot(h)),
            None => (Vec3::ZERO, 0.0),
        },
    };
    Highlight {
        model,
        vector,
        cosine,
        factor: cosine.max(0.0).powf(shininess),
    }
}

/// `spec`: the specular factor for a light with `N·L > 0`.
///
/// # Formula
/// ```text
/// Phong:  max(R·V, 0)^n,  R = 2(N·L)N − L
/// Blinn:  max(N·H, 0)^n,  H = normalize(L + V)
/// ```
#[inline]
pub fn specular_factor(
    model: SpecularModel,
    n: Vec3,
    to_light: Vec3,
    to_viewer: Vec3,
    shininess: f32,
) -> f32 {
    highlight(model, n, to_light, to_viewer, shininess).factor
}

/// `R = 2(N·L)N − L`, the mirror image of `l` about the unit normal `n`.
#[inline]
pub fn reflect(l: Vec3, n: Vec3) -> Vec3 {
    2.0 * n.dot(l) * n - l
}

/// A light as seen from `point`; `None` when the point is at the light itself
/// (no direction exists, so the light adds nothing there).
///
/// # Formula
/// ```text
/// point:        radiance = f_att(d)·I_p
/// spot:         radiance = f_spot(α)·f_att(d)·I_p,  cos α = D·(−L)
/// directional:  radiance = I_p,  L = −direction,  d = ∞
/// ```
// Always inlined: as a call, its `Option<LightSample>` went through memory;
// inlined, a dragon frame takes 3 M (Gouraud) to 8 M (Phong) fewer
// instructions (callgrind).
#[inline(always)]
pub fn sample_light(light: &Light, point: Vec3, attenuation_on: bool) -> Option<LightSample> {
    let towards = |position: Vec3, att: Attenuation| {
        let offset = position - point;
        let mut distance = offset.length();
        if !distance.is_finite() && offset.is_finite() {
            // Beyond about 1.8·10¹⁹ the square overflows: measured in units
            // of the largest component instead.
            let m = offset.abs().max_element();
            distance = m * (offset / m).length();
        }
        if !(distance > 0.0 && distance.is_finite()) {
            return None;
        }
        let f = if attenuation_on {
            attenuation(att, distance)
        } else {
            1.0
        };
        Some((offset / distance, distance, f))
    };
    match *light {
        Light::Point {
            position,
            intensity,
            attenuation: att,
        } => {
            let (to_light, distance, f) = towards(position, att)?;
            Some(LightSample {
                radiance: intensity * f,
                to_light,
                distance,
                attenuation: f,
                spot: 1.0,
            })
        }
        Light::Spot {
            position,
            direction,
            intensity,
            attenuation: att,
            cone,
        } => {
            let (to_light, distance, f) = towards(position, att)?;
            let spot = spot_factor(cone, direction.dot(-to_light));
            Some(LightSample {
                radiance: intensity * (f * spot),
                to_light,
                distance,
                attenuation: f,
                spot,
            })
        }
        Light::Directional {
            direction,
            intensity,
        } => Some(LightSample {
            radiance: intensity,
            to_light: -direction,
            distance: f32::INFINITY,
            attenuation: 1.0,
            spot: 1.0,
        }),
    }
}

/// `f_spot(α)` in [0, 1], from `cos_alpha` = cos α = D·(−L), the cosine of the
/// angle between the spot's axis D and the direction from the light to the point.
///
/// # Formula
/// ```text
/// Warn:    f_spot = cos(α)^p                                   α ≤ cutoff
///                 = 0                                          α > cutoff
/// smooth:  f_spot = clamp((cos α − cos θ_outer) / (cos θ_inner − cos θ_outer), 0, 1)²
/// ```
/// Warn, "Lighting controls for synthetic images" (SIGGRAPH 1983), as in
/// fixed-function OpenGL's `GL_SPOT_EXPONENT` and `GL_SPOT_CUTOFF`; the smooth
/// form is the one the KHR_lights_punctual extension recommends. Where
/// θ_inner = θ_outer the smooth form is a hard edge at θ_outer (1 inside, 0
/// outside) rather than a division by zero.
#[inline]
pub fn spot_factor(cone: SpotCone, cos_alpha: f32) -> f32 {
    match cone {
        SpotCone::Warn {
            exponent,
            cutoff_degrees,
        } => {
            if cos_alpha < cutoff_degrees.to_radians().cos() {
                0.0
            } else {
                // α ≤ cutoff ≤ 90°, so cos α ≥ 0 up to rounding; a rounded
                // −0.0000001 must not reach powf (NaN for fractional p).
                cos_alpha.clamp(0.0, 1.0).powf(exponent)
            }
        }
        SpotCone::Smooth {
            inner_degrees,
            outer_degrees,
        } => {
            let cos_outer = outer_degrees.to_radians().cos();
            let cos_inner = inner_degrees.to_radians().cos();
            let span = cos_inner - cos_outer;
            let t = if span > 0.0 {
                ((cos_alpha - cos_outer) / span).clamp(0.0, 1.0)
            } else if cos_alpha >= cos_outer {
                1.0
            } else {
                0.0
            };
            t * t
        }
    }
}

/// `f_att(d)`, finite and non-negative for every `d ≥ 0` (see [`MIN_LIGHT_DISTANCE`]).
///
/// # Formula
/// ```text
/// none: 1    inverse: 1/d    inverse-square: 1/d²    safe: min(1/(c1 + c2·d + c3·d²), 1)
/// windowed: clamp(1 − (d/range)⁴, 0, 1)² / d²
/// ```
/// The windowed form is KHR_lights_punctual's recommended fall-off for a
/// light with a `range`: the inverse square law, brought smoothly (with zero
/// slope) to exactly 0 at d = range and kept at 0 beyond.
#[inline(always)]
pub fn attenuation(att: Attenuation, distance: f32) -> f32 {
    let d = distance.max(MIN_LIGHT_DISTANCE);
    match att {
        Attenuation::None => 1.0,
        Attenuation::Inverse => 1.0 / d,
        Attenuation::InverseSquare => 1.0 / (d * d),
        Attenuation::Windowed { range } => {
            let r = distance / range;
            let window = (1.0 - r * r * r * r).clamp(0.0, 1.0);
            window * window / (d * d)
        }
        Attenuation::Safe { c1, c2, c3 } => {
            let q = c1 + c2 * distance + c3 * distance * distance;
            if q <= 1.0 { 1.0 } else { 1.0 / q }
        }
    }
}

/// `I_a(P)`, never below 0.
#[inline]
pub fn ambient_at(ambient: &Ambient, p: Vec3) -> Rgb {
    match ambient {
        Ambient::Constant(c) => *c,
        Ambient::Field(field) => field.evaluate(p).max(Rgb::ZERO),
    }
}

impl AmbientField {
    /// The polynomial's value at `p`, per channel (may be negative; see [`ambient_at`]).
    pub fn evaluate(&self, p: Vec3) -> Rgb {
        let channel = |i: usize| match self {
            AmbientField::Linear(c) => {
                let c = &c[i];
                c[0] + c[1] * p.x + c[2] * p.y + c[3] * p.z
            }
            AmbientField::Quadratic(c) => {
                let c = &c[i];
                c[0] + c[1] * p.x
                    + c[2] * p.y
                    + c[3] * p.z
                    + c[4] * p.x * p.x
                    + c[5] * p.y * p.y
                    + c[6] * p.z * p.z
                    + c[7] * p.x * p.y
                    + c[8] * p.y * p.z
                    + c[9] * p.z * p.x
            }
        };
        Rgb::new(channel(0), channel(1), channel(2))
    }
}

impl DepthCueCurve {
    /// The curve's weight w(t) ∈ [0, 1] at t = (z_b − z)/(z_b − z_f) ∈ [0, 1]
    /// (see [`DepthCue::scale`]).
    #[inline]
    pub fn weight(self, t: f32) -> f32 {
        match self {
            DepthCueCurve::Linear => t,
            DepthCueCurve::Sigmoid { steepness: k } => {
                // In f64: for small k the numerator and denominator are
                // differences of nearly equal numbers.
                let sigma = |x: f64| 1.0 / (1.0 + (-x).exp());
                let k = k as f64;
                let (lo, hi) = (sigma(-0.5 * k), sigma(0.5 * k));
                ((sigma(k * (t as f64 - 0.5)) - lo) / (hi - lo)).clamp(0.0, 1.0) as f32
            }
            DepthCueCurve::Smoothstep => t * t * (3.0 - 2.0 * t),
        }
    }
}

impl DepthCue {
    /// `s_o`, the scale factor at view depth `z`.
    ///
    /// # Formula
    /// ```text
    /// s_o = s_f                                     z ≤ z_f
    ///     = s_b + (s_f − s_b)·w(t),  t = (z_b − z)/(z_b − z_f)   z_f < z < z_b
    ///     = s_b                                     z ≥ z_b
    /// w(t) = t                                                (linear)
    ///      = (σ(k(t − ½)) − σ(−k/2)) / (σ(k/2) − σ(−k/2))      (sigmoid, σ(x) = 1/(1 + e^(−x)))
    ///      = 3t² − 2t³                                        (smoothstep)
    /// ```
    /// The sigmoid is the lecture's "gradual exponential rise and exponential
    /// tapering" (SPEC §1): a logistic curve normalised so that w(0) = 0 and
    /// w(1) = 1 exactly, with no jump at z_f or z_b.
    #[inline]
    pub fn scale(&self, z: f32) -> f32 {
        if z <= self.front {
            return self.front_scale;
        }
        if z >= self.back {
            return self.back_scale;
        }
        let t = (self.back - z) / (self.back - self.front);
        let w = self.curve.weight(t);
        self.back_scale + (self.front_scale - self.back_scale) * w
    }

    /// `I' = s_o·I + (1 − s_o)·I_dc`.
    #[inline]
    pub fn apply(&self, intensity: Rgb, z: f32) -> Rgb {
        let s = self.scale(z);
        s * intensity + (1.0 - s) * self.color
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn material() -> Material {
        Material {
            ka: Rgb::new(0.3, 0.2, 0.1),
            kd: Rgb::new(0.6, 0.5, 0.4),
            ks: Rgb::new(0.5, 0.5, 0.5),
            shininess: 10.0,
            ..Material::default()
        }
    }

    fn lighting<'a>(lights: &'a [Light], ambient: &'a Ambient) -> Lighting<'a> {
        Lighting {
            lights,
            ambient,
            depth_cue: None,
            terms: Terms::default(),
            specular: SpecularModel::Phong,
            vast: false,
        }
    }

    fn close(a: Rgb, b: Rgb) -> bool {
        (a - b).abs().max_element() < 1e-5
    }

    #[test]
    fn lambert_at_normal_incidence_is_kd_i_over_d_squared() {
        let lights = [Light::Point {
            position: Vec3::new(0.0, 2.0, 0.0),
            intensity: Rgb::new(1.0, 0.5, 0.25),
            attenuation: Attenuation::InverseSquare,
        }];
        let ambient = Ambient::Constant(Rgb::ZERO);
        let m = Material {
            ks: Rgb::ZERO,
            ..material()
        };
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Y,
            to_viewer: Vec3::Z,
            material: &m,
            tint: Tint::NONE,
        };
        let i = shade(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        // kd · I / d² with d = 2.
        assert!(
            close(
                i,
                Rgb::new(0.6 * 1.0 / 4.0, 0.5 * 0.5 / 4.0, 0.4 * 0.25 / 4.0)
            ),
            "{i}"
        );
    }

    #[test]
    fn lambert_at_sixty_degrees_halves() {
        let dir = Vec3::new(3f32.sqrt() / 2.0, -0.5, 0.0); // 60° from the normal
        let lights = [Light::Directional {
            direction: dir,
            intensity: Rgb::ONE,
        }];
        let ambient = Ambient::Constant(Rgb::ZERO);
        let m = Material {
            ks: Rgb::ZERO,
            ..material()
        };
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Y,
            to_viewer: Vec3::Y,
            material: &m,
            tint: Tint::NONE,
        };
        let i = shade(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        assert!(close(i, m.kd * 0.5), "{i}");
    }

    #[test]
    fn head_on_sum_is_ambient_plus_diffuse_plus_specular() {
        // Light behind the eye, eye on the normal: N·L = 1 and R·V = 1.
        let lights = [Light::Directional {
            direction: -Vec3::Z,
            intensity: Rgb::new(0.8, 0.8, 0.8),
        }];
        let ambient = Ambient::Constant(Rgb::splat(0.5));
        let m = material();
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Z,
            to_viewer: Vec3::Z,
            material: &m,
            tint: Tint::NONE,
        };
        let t = shade_terms(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        assert!(close(t.ambient, Rgb::new(0.15, 0.1, 0.05)));
        assert!(close(t.diffuse, Rgb::new(0.48, 0.4, 0.32)));
        assert!(close(t.specular, Rgb::splat(0.4)));
    }

    #[test]
    fn phong_peak_sits_on_the_mirror_direction() {
        let n = Vec3::Y;
        let l = Vec3::new(1.0, 1.0, 0.0).normalize();
        let mirror = Vec3::new(-1.0, 1.0, 0.0).normalize();
        let peak = specular_factor(SpecularModel::Phong, n, l, mirror, 50.0);
        assert!((peak - 1.0).abs() < 1e-5);
        for angle in [0.05f32, 0.2, 0.5] {
            let off = glam::Quat::from_rotation_z(angle) * mirror;
            assert!(specular_factor(SpecularModel::Phong, n, l, off, 50.0) < peak);
            // R·V = cos(angle) exactly, so the factor is cos^n.
            let expected = angle.cos().powf(50.0);
            assert!(
                (specular_factor(SpecularModel::Phong, n, l, off, 50.0) - expected).abs() < 1e-4
            );
        }
        // Blinn–Phong peaks there too (H = N).
        assert!((specular_factor(SpecularModel::Blinn, n, l, mirror, 50.0) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn blinn_uses_the_half_vector() {
        // L along the normal, V at 60°: H at 30°, so N·H = cos 30°.
        let v = Vec3::new(60f32.to_radians().sin(), 60f32.to_radians().cos(), 0.0);
        let f = specular_factor(SpecularModel::Blinn, Vec3::Y, Vec3::Y, v, 4.0);
        assert!((f - (30f32.to_radians().cos()).powi(4)).abs() < 1e-5, "{f}");
        // Phong at the same geometry: R = N, R·V = cos 60° = 0.5.
        let f = specular_factor(SpecularModel::Phong, Vec3::Y, Vec3::Y, v, 4.0);
        assert!((f - 0.0625).abs() < 1e-5);
    }

    #[test]
    fn no_light_from_behind_the_surface() {
        let lights = [Light::Point {
            position: Vec3::new(0.0, -1.0, 0.0),
            intensity: Rgb::ONE,
            attenuation: Attenuation::None,
        }];
        let ambient = Ambient::Constant(Rgb::splat(0.1));
        let m = material();
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Y,
            to_viewer: -Vec3::Y,
            material: &m,
            tint: Tint::NONE,
        };
        let t = shade_terms(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        assert_eq!(t.diffuse, Rgb::ZERO);
        assert_eq!(t.specular, Rgb::ZERO);
        assert!(close(t.ambient, m.ka * 0.1));
    }

    #[test]
    fn attenuation_forms_ordered_and_finite() {
        let safe = Attenuation::Safe {
            c1: 1.0,
            c2: 0.5,
            c3: 0.25,
        };
        // d = 0.5: 1/d² = 4 > 1/d = 2 > none = 1 ≥ safe (clamped to 1).
        assert_eq!(attenuation(Attenuation::InverseSquare, 0.5), 4.0);
        assert_eq!(attenuation(Attenuation::Inverse, 0.5), 2.0);
        assert_eq!(attenuation(Attenuation::None, 0.5), 1.0);
        assert_eq!(attenuation(safe, 0.5), 1.0 / (1.0 + 0.25 + 0.0625));
        // d = 1: all the pure forms are 1.
        assert_eq!(attenuation(Attenuation::InverseSquare, 1.0), 1.0);
        assert_eq!(attenuation(Attenuation::Inverse, 1.0), 1.0);
        assert_eq!(attenuation(safe, 1.0), 1.0 / 1.75);
        // d = 4: none > 1/d > 1/d², safe = 1/(1 + 2 + 4).
        assert_eq!(attenuation(Attenuation::Inverse, 4.0), 0.25);
        assert_eq!(attenuation(Attenuation::InverseSquare, 4.0), 0.0625);
        assert!((attenuation(safe, 4.0) - 1.0 / 7.0).abs() < 1e-7);
        // The safe form never exceeds 1.
        let strong = Attenuation::Safe {
            c1: 0.1,
            c2: 0.0,
            c3: 0.0,
        };
        assert_eq!(attenuation(strong, 2.0), 1.0);
        // d = 0 never gives inf or NaN.
        for att in [
            Attenuation::None,
            Attenuation::Inverse,
            Attenuation::InverseSquare,
            safe,
            strong,
        ] {
            let f = attenuation(att, 0.0);
            assert!(f.is_finite() && f >= 0.0, "{att:?} {f}");
        }
        let zero = Attenuation::Safe {
            c1: 0.0,
            c2: 1.0,
            c3: 0.0,
        };
        assert_eq!(attenuation(zero, 0.0), 1.0);
    }

    #[test]
    fn light_at_the_point_adds_nothing_and_no_nan() {
        let lights = [Light::Point {
            position: Vec3::ZERO,
            intensity: Rgb::ONE,
            attenuation: Attenuation::InverseSquare,
        }];
        let ambient = Ambient::Constant(Rgb::splat(0.1));
        let m = material();
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Y,
            to_viewer: Vec3::Y,
            material: &m,
            tint: Tint::NONE,
        };
        let i = shade(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        assert!(i.is_finite());
        assert!(close(i, m.ka * 0.1));
    }

    #[test]
    fn depth_cue_hits_its_end_values() {
        for curve in [
            DepthCueCurve::Linear,
            DepthCueCurve::Sigmoid { steepness: 10.0 },
            DepthCueCurve::Smoothstep,
        ] {
            let cue = DepthCue {
                color: Rgb::new(0.6, 0.6, 0.7),
                front: 2.0,
                back: 10.0,
                front_scale: 1.0,
                back_scale: 0.2,
                curve,
            };
            let i = Rgb::new(0.9, 0.1, 0.3);
            assert_eq!(cue.apply(i, 1.0), i);
            assert!(close(cue.apply(i, 2.0), i));
            assert!(close(cue.apply(i, 10.0), 0.2 * i + 0.8 * cue.color));
            assert!(close(cue.apply(i, 50.0), 0.2 * i + 0.8 * cue.color));
            // Monotonic in between, and continuous at both ends.
            let mut last = cue.scale(2.0);
            for k in 1..=80 {
                let s = cue.scale(2.0 + k as f32 * 0.1);
                assert!(s <= last + 1e-6);
                last = s;
            }
            assert!(
                (cue.scale(2.0001) - 1.0).abs() < 1e-3 && (cue.scale(9.9999) - 0.2).abs() < 1e-3
            );
        }
        let linear = DepthCue {
            color: Rgb::ZERO,
            front: 2.0,
            back: 10.0,
            front_scale: 1.0,
            back_scale: 0.0,
            curve: DepthCueCurve::Linear,
        };
        // s_o = s_b + (z_b − z)(s_f − s_b)/(z_b − z_f) = (10 − 4)/8.
        assert!((linear.scale(4.0) - 0.75).abs() < 1e-6);
        let smooth = DepthCue {
            curve: DepthCueCurve::Smoothstep,
            ..linear.clone()
        };
        assert!((smooth.scale(6.0) - 0.5).abs() < 1e-6);
        assert!(smooth.scale(4.0) > linear.scale(4.0));
        // The logistic sigmoid at t = 3/4 (z = 4) with k = 10, by hand:
        // σ(2.5) = 0.924142, σ(−5) = 0.006693, σ(5) = 0.993307,
        // w = (0.924142 − 0.006693)/(0.993307 − 0.006693) = 0.929896.
        let sigmoid = DepthCue {
            curve: DepthCueCurve::Sigmoid { steepness: 10.0 },
            ..linear.clone()
        };
        assert!((sigmoid.scale(6.0) - 0.5).abs() < 1e-6);
        assert!(
            (sigmoid.scale(4.0) - 0.929896).abs() < 1e-5,
            "{}",
            sigmoid.scale(4.0)
        );
        assert!((sigmoid.scale(8.0) - (1.0 - 0.929896)).abs() < 1e-5);
        // k = 2 at t = 3/4: σ(0.5) = 0.622459, σ(−1) = 0.268941, σ(1) = 0.731059:
        // w = 0.353518/0.462117 = 0.764996 (flatter: closer to linear's 0.75).
        let gentle = DepthCue {
            curve: DepthCueCurve::Sigmoid { steepness: 2.0 },
            ..linear.clone()
        };
        assert!(
            (gentle.scale(4.0) - 0.764996).abs() < 1e-5,
            "{}",
            gentle.scale(4.0)
        );
    }

    #[test]
    fn ambient_field_is_evaluated_and_never_negative() {
        let field = AmbientField::Linear([
            [0.5, 0.1, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0, 0.0],
        ]);
        let a = ambient_at(&Ambient::Field(field), Vec3::new(2.0, 0.25, 0.0));
        assert!(close(a, Rgb::new(0.7, 0.25, 0.0)));
        let q = AmbientField::Quadratic([[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5]; 3]);
        // x² + 0.5·z·x at (2, 0, 3) = 4 + 3.
        assert!(close(q.evaluate(Vec3::new(2.0, 0.0, 3.0)), Rgb::splat(7.0)));
    }

    #[test]
    fn each_term_switches_off_alone() {
        let lights = [Light::Directional {
            direction: -Vec3::Z,
            intensity: Rgb::ONE,
        }];
        let ambient = Ambient::Constant(Rgb::splat(0.5));
        let m = material();
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Z,
            to_viewer: Vec3::Z,
            material: &m,
            tint: Tint::NONE,
        };
        let all = shade_terms(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        for (off, pick) in [
            (
                Terms {
                    ambient: false,
                    ..Terms::default()
                },
                0,
            ),
            (
                Terms {
                    diffuse: false,
                    ..Terms::default()
                },
                1,
            ),
            (
                Terms {
                    specular: false,
                    ..Terms::default()
                },
                2,
            ),
        ] {
            let mut l = lighting(&lights, &ambient);
            l.terms = off;
            let t = shade_terms(&s, &l, &AlwaysVisible);
            let parts = [t.ambient, t.diffuse, t.specular];
            let full = [all.ambient, all.diffuse, all.specular];
            for k in 0..3 {
                assert_eq!(parts[k], if k == pick { Rgb::ZERO } else { full[k] });
            }
        }
    }

    #[test]
    fn unlit_material_shows_its_colour() {
        let m = Material {
            unlit: true,
            ..material()
        };
        let ambient = Ambient::Constant(Rgb::ZERO);
        let s = SurfaceSample {
            position: Vec3::ZERO,
            normal: Vec3::Z,
            to_viewer: Vec3::Z,
            material: &m,
            tint: Tint::NONE,
        };
        assert_eq!(shade(&s, &lighting(&[], &ambient), &AlwaysVisible), m.kd);
    }

    fn at_degrees(a: f32) -> f32 {
        a.to_radians().cos()
    }

    #[test]
    fn warn_spot_is_cos_to_the_p_inside_the_cutoff_and_zero_beyond() {
        let cone = SpotCone::Warn {
            exponent: 2.0,
            cutoff_degrees: 30.0,
        };
        // On the axis, inside (20°: cos² 20° = 0.883022), at the cut-off
        // (cos² 30° = 3/4, included) and beyond it.
        assert_eq!(spot_factor(cone, 1.0), 1.0);
        assert!((spot_factor(cone, at_degrees(20.0)) - 0.883_022_2).abs() < 1e-6);
        assert!((spot_factor(cone, at_degrees(30.0)) - 0.75).abs() < 1e-6);
        assert_eq!(spot_factor(cone, at_degrees(30.5)), 0.0);
        assert_eq!(spot_factor(cone, -1.0), 0.0);
        // p = 0: a hard-edged disc of full intensity; a 90° cut-off lights the
        // half-space and never takes a power of a negative cosine.
        let hard = SpotCone::Warn {
            exponent: 0.0,
            cutoff_degrees: 90.0,
        };
        assert_eq!(spot_factor(hard, at_degrees(89.0)), 1.0);
        assert_eq!(spot_factor(hard, -1e-8), 1.0);
        assert_eq!(spot_factor(hard, -0.1), 0.0);
        let fractional = SpotCone::Warn {
            exponent: 1.5,
            cutoff_degrees: 90.0,
        };
        assert!(spot_factor(fractional, -1e-8).is_finite());
    }

    #[test]
    fn smooth_spot_ramps_between_the_inner_and_outer_cones() {
        let cone = SpotCone::Smooth {
            inner_degrees: 15.0,
            outer_degrees: 30.0,
        };
        assert_eq!(spot_factor(cone, 1.0), 1.0);
        assert_eq!(spot_factor(cone, at_degrees(10.0)), 1.0);
        assert!((spot_factor(cone, at_degrees(15.0)) - 1.0).abs() < 1e-5);
        // 22.5°: t = (cos 22.5° − cos 30°)/(cos 15° − cos 30°) = 0.579118, t² = 0.335378.
        assert!((spot_factor(cone, at_degrees(22.5)) - 0.335_378).abs() < 1e-4);
        assert!(spot_factor(cone, at_degrees(30.0)).abs() < 1e-6);
        assert_eq!(spot_factor(cone, at_degrees(45.0)), 0.0);
        // θ_inner = θ_outer: a hard edge, no division by zero.
        let edge = SpotCone::Smooth {
            inner_degrees: 20.0,
            outer_degrees: 20.0,
        };
        assert_eq!(spot_factor(edge, at_degrees(19.0)), 1.0);
        assert_eq!(spot_factor(edge, at_degrees(21.0)), 0.0);
    }

    #[test]
    fn a_spot_light_scales_the_radiance_like_attenuation_and_records_it() {
        // The spot 2 above the origin points straight down; P = (1, 0, 0) is
        // at cos α = 2/√5 (α = 26.57°), so cos⁸ α = (4/5)⁴ = 0.4096, and d² = 5.
        let spot = |cone| Light::Spot {
            position: Vec3::new(0.0, 2.0, 0.0),
            direction: -Vec3::Y,
            intensity: Rgb::new(1.0, 0.5, 0.25),
            attenuation: Attenuation::InverseSquare,
            cone,
        };
        let warn = spot(SpotCone::Warn {
            exponent: 8.0,
            cutoff_degrees: 30.0,
        });
        let p = Vec3::new(1.0, 0.0, 0.0);
        let ls = sample_light(&warn, p, true).unwrap();
        assert!((ls.spot - 0.4096).abs() < 1e-5, "{}", ls.spot);
        assert!((ls.attenuation - 0.2).abs() < 1e-6);
        assert!(close(ls.radiance, Rgb::new(1.0, 0.5, 0.25) * 0.4096 * 0.2));
        // Attenuation switched off leaves the spot factor in place.
        let ls = sample_light(&warn, p, false).unwrap();
        assert!(close(ls.radiance, Rgb::new(1.0, 0.5, 0.25) * 0.4096));
        // Outside the cone (P = (2, 0, 0), α = 45°): nothing.
        let outside = sample_light(&warn, Vec3::new(2.0, 0.0, 0.0), true).unwrap();
        assert_eq!((outside.spot, outside.radiance), (0.0, Rgb::ZERO));
        // The smooth form at the same P: t = (0.894427 − cos 30°)/(cos 15° − cos 30°)
        // = 0.284301, t² = 0.080827.
        let smooth = spot(SpotCone::Smooth {
            inner_degrees: 15.0,
            outer_degrees: 30.0,
        });
        let ls = sample_light(&smooth, p, true).unwrap();
        assert!((ls.spot - 0.080_827).abs() < 1e-4, "{}", ls.spot);
        // Other lights record f_spot = 1.
        let point = Light::Point {
            position: Vec3::Y,
            intensity: Rgb::ONE,
            attenuation: Attenuation::None,
        };
        assert_eq!(sample_light(&point, p, true).unwrap().spot, 1.0);
        // The diffuse term on a floor facing up: f_spot·f_att·I_p·k_d·(N·L).
        let lights = [warn];
        let ambient = Ambient::Constant(Rgb::ZERO);
        let m = Material {
            ks: Rgb::ZERO,
            ..material()
        };
        let s = SurfaceSample {
            position: p,
            normal: Vec3::Y,
            to_viewer: Vec3::Y,
            material: &m,
            tint: Tint::NONE,
        };
        let i = shade(&s, &lighting(&lights, &ambient), &AlwaysVisible);
        let n_dot_l = 2.0 / 5f32.sqrt();
        let expected = Rgb::new(1.0, 0.5, 0.25) * m.kd * (0.4096 * 0.2 * n_dot_l);
        assert!(close(i, expected), "{i} vs {expected}");
    }

    #[test]
    fn the_windowed_inverse_square_reaches_zero_at_its_range() {
        let w = Attenuation::Windowed { range: 10.0 };
        // d = 5: (1 − 0.5⁴)² / 25 = 0.9375² / 25 = 0.03515625.
        assert!((attenuation(w, 5.0) - 0.035_156_25).abs() < 1e-7);
        // Near the light it is the inverse square law.
        assert!(
            (attenuation(w, 0.5) / attenuation(Attenuation::InverseSquare, 0.5) - 1.0).abs() < 1e-3
        );
        assert_eq!(attenuation(w, 10.0), 0.0);
        assert_eq!(attenuation(w, 25.0), 0.0);
        // Guarded at d = 0 like 1/d², and smooth at the range: just inside, tiny.
        assert!(attenuation(w, 0.0).is_finite());
        assert!(attenuation(w, 9.99) < 1e-5);
    }
}
