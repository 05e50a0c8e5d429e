//! The illumination model of SPEC §1 for 8 surface points at once, for the
//! common case of point lights: what `illumination::shade` computes for each
//! lane, with the same IEEE-754 single-precision operations in the same
//! order (no fused multiply–add, no reassociation), so that every lane has
//! the same bits as the one-point model. `powf` stays the C library's, lane
//! by lane. The caller decides when a scene and material fit
//! (`raster::Resolver`), and reduces what does not depend on the point
//! (ambient and emission terms, k_d and k_s with their tint) beforehand, as
//! the model does.

use super::LANES;

/// A point light, as the model sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// World position.
    pub position: [f32; 3],
    /// I_p.
    pub intensity: [f32; 3],
    /// `Some((c1, c2, c3))`: f_att = min(1 / (c1 + c2·d + c3·d²), 1);
    /// `None`: f_att = 1.
    pub safe: Option<[f32; 3]>,
}

/// What does not depend on the point.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The ambient term `I_a·k_a·tint` (zero when switched off).
    pub ambient: [f32; 3],
    /// The emission term (zero when switched off).
    pub emission: [f32; 3],
    /// `k_d·tint`.
    pub kd: [f32; 3],
    /// `k_s·tint`.
    pub ks: [f32; 3],
    /// The exponent n.
    pub shininess: f32,
    /// The diffuse term is on.
    pub diffuse: bool,
    /// The specular term is on and k_s is not zero.
    pub specular: bool,
    /// Blinn–Phong (N·H) rather than Phong (R·V).
    pub blinn: bool,
    /// The lights, in the scene's order.
    pub lights: Vec<PointLight>,
}

/// 8 points, structure of arrays: position P, unit normal N, unit direction
/// to the viewer V; component `k` of lane `i` at `[k][i]`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Points {
    /// P.
    pub p: [[f32; LANES]; 3],
    /// N.
    pub n: [[f32; LANES]; 3],
    /// V.
    pub v: [[f32; LANES]; 3],
}

/// The intensity I (before depth cueing) at each of the 8 points, channel
/// `c` of lane `i` at `[c][i]`, every light reaching every point.
#[inline]
pub fn shade(model: &Model, points: &Points) -> [[f32; LANES]; 3] {
    shade_visible(model, points, &[])
}

/// [`shade`] with shadows: bit `i` of `visible[j]` clear means light `j`
/// does not reach point `i` (its shadow ray was blocked), which the model
/// treats as `Visibility::is_unoccluded` answering false. An empty
/// `visible` lets every light reach every point.
///
/// # Panics
/// If `visible` is neither empty nor one mask per light.
#[inline]
pub fn shade_visible(model: &Model, points: &Points, visible: &[u8]) -> [[f32; LANES]; 3] {
    assert!(visible.is_empty() || visible.len() == model.lights.len());
    #[cfg(target_arch = "x86_64")]
    if super::avx2() {
        // SAFETY: AVX2 is present.
        return unsafe { super::x86::shade_avx2(model, points, visible) };
    }
    shade_scalar(model, points, visible)
}

/// The portable path of [`shade_visible`], lane by lane: the model as
/// `illumination::shade_terms_observed` writes it.
#[allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]
pub fn shade_scalar(model: &Model, points: &Points, visible: &[u8]) -> [[f32; LANES]; 3] {
    let mut out = [[0f32; LANES]; 3];
    for i in 0..LANES {
        let p = [0, 1, 2].map(|k| points.p[k][i]);
        let n = [0, 1, 2].map(|k| points.n[k][i]);
        let v = [0, 1, 2].map(|k| points.v[k][i]);
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let mut diffuse = [0f32; 3];
        let mut specular = [0f32; 3];
        if model.diffuse || model.specular {
            for (j, light) in model.lights.iter().enumerate() {
                if visible.get(j).is_some_and(|m| m & (1 << i) == 0) {
                    continue;
                }
                let offset = [0, 1, 2].map(|k| light.position[k] - p[k]);
                let distance = dot(offset, offset).sqrt();
                if !(distance > 0.0 && distance.is_finite()) {
                    continue;
                }
                let f = match light.safe {
                    Some([c1, c2, c3]) => {
                        let q = c1 + c2 * distance + c3 * distance * distance;
                        if q <= 1.0 { 1.0 } else { 1.0 / q }
                    }
                    None => 1.0,
                };
                let l = offset.map(|o| o / distance);
                let radiance = light.intensity.map(|c| c * f);
                let n_dot_l = dot(n, l);
                if !(n_dot_l > 0.0) {
                    continue;
                }
                if model.diffuse {
                    for c in 0..3 {
                        diffuse[c] += radiance[c] * model.kd[c] * n_dot_l;
                    }
                }
                if model.specular {
                    let cosine = if model.blinn {
                        let s = [0, 1, 2].map(|k| l[k] + v[k]);
                        let rcp = 1.0 / dot(s, s).sqrt();
                        if rcp.is_finite() && rcp > 0.0 {
                            dot(n, s.map(|x| x * rcp))
                        } else {
                            0.0
                        }
                    } else {
                        let twice = 2.0 * dot(n, l);
                        let r = [0, 1, 2].map(|k| twice * n[k] - l[k]);
                        dot(r, v)
                    };
                    let factor = cosine.max(0.0).powf(model.shininess);
                    for c in 0..3 {
                        specular[c] += radiance[c] * model.ks[c] * factor;
                    }
                }
            }
        }
        for c in 0..3 {
            out[c][i] = model.ambient[c] + diffuse[c] + specular[c] + model.emission[c];
        }
    }
    out
}
