//! Fitting an [`AmbientField`] to measured samples by linear least squares.
//!
//! A room's ambient light is measured at a few dozen positions; the fit finds
//! the linear or quadratic polynomial per channel that is closest to those
//! measurements in the least-squares sense, so that the scene can be lit by
//! what was measured (SPEC §1, ambient field).
//!
//! The solver is shaped by three concerns:
//!
//! - **Soundness.** The normal equations square the condition number; this
//!   module factors the design matrix itself with a singular value
//!   decomposition (nalgebra, in f64), which also tells the rank.
//! - **Units.** Positions in millimetres make the quadratic columns 10⁶ times
//!   larger than in metres. Before factoring, positions are taken relative to
//!   their centroid and every column of the design matrix is divided by its
//!   Euclidean norm (equilibration), so the scaled problem — and therefore the
//!   rank decision and the accuracy — is the same in any unit. The
//!   coefficients are then scaled back and re-expanded about the origin,
//!   because [`AmbientField`] is a polynomial in world coordinates.
//! - **Refusals that help.** Too few samples, or samples that cannot determine
//!   the polynomial (all on one point, line, plane or quadric surface), are
//!   refused with a [`FitError`] that says which and what to do.
//!
//! # Formula
//! ```text
//! minimise Σ_k (f(p_k) − I_k)²  per channel, f the polynomial
//! A = [1, u, v, w (, u², v², w², uv, vw, wu)],  (u, v, w) = p − centroid
//! A·D⁻¹ = U·Σ·Vᵀ  (D = diag of column norms);  a = D⁻¹·V·Σ⁻¹·Uᵀ·I
//! rank = #{ σ_i > RANK_TOLERANCE · σ_max }
//! ```
//! Reference: Golub and Van Loan, *Matrix Computations*, §5.3 (the full-rank
//! least-squares problem) and §5.5 (rank deficiency).

use crate::math::Rgb;
use crate::scene::AmbientField;
use glam::{DVec3, Vec3};
use nalgebra::{DMatrix, Matrix3};
use std::fmt;

/// One measurement of the ambient light: where, and how much per channel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmbientSample {
    /// World position of the measurement.
    pub position: Vec3,
    /// The measured I_a, per channel, ≥ 0.
    pub intensity: Rgb,
}

/// Which polynomial to fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum FitKind {
    /// `c0 + cx·x + cy·y + cz·z`: 4 coefficients per channel.
    Linear,
    /// The linear terms plus `x², y², z², xy, yz, zx`: 10 per channel.
    Quadratic,
}

impl FitKind {
    /// Coefficients per channel (and so the fewest samples the fit accepts).
    pub fn coefficient_count(self) -> usize {
        match self {
            FitKind::Linear => 4,
            FitKind::Quadratic => 10,
        }
    }

    /// The name used in scene files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            FitKind::Linear => "linear",
            FitKind::Quadratic => "quadratic",
        }
    }
}

impl crate::Choice for FitKind {
    const ALL: &'static [Self] = &[FitKind::Linear, FitKind::Quadratic];
    fn name(self) -> &'static str {
        FitKind::name(self)
    }
    fn help(self) -> &'static str {
        match self {
            FitKind::Linear => "c0 + cx·x + cy·y + cz·z: 4 coefficients per channel",
            FitKind::Quadratic => "The linear terms plus x², y², z², xy, yz, zx: 10 per channel",
        }
    }
}

impl fmt::Display for FitKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The singular value, relative to the largest, below which the equilibrated
/// design matrix counts as rank-deficient.
///
/// Sample positions are f32, with a relative rounding error of about 6·10⁻⁸:
/// samples on a tilted plane or a sphere, written in f32, sit off it by that
/// much, which leaves a singular value of that order rather than 0. 10⁻⁶ sits
/// well above that noise, and far below the ratio of any sample set that
/// really spans a room (10⁻³ for samples a millimetre off one plane across a
/// metre).
pub const RANK_TOLERANCE: f64 = 1e-6;

/// How the sample positions are laid out, when they cannot determine a fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleLayout {
    /// Every sample is at the same position.
    OnePoint,
    /// The samples lie on one straight line.
    Collinear,
    /// The samples lie on one plane.
    Coplanar,
    /// The samples span space but lie on one quadric surface (a sphere, a
    /// cylinder, a cone, two planes), or at too few distinct positions.
    OnQuadric {
        /// The number of distinct positions.
        distinct_positions: usize,
    },
}

impl fmt::Display for SampleLayout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleLayout::OnePoint => f.write_str("all samples are at one position"),
            SampleLayout::Collinear => f.write_str("the samples lie on one straight line"),
            SampleLayout::Coplanar => f.write_str("the samples lie on one plane"),
            SampleLayout::OnQuadric { distinct_positions } => write!(
                f,
                "the samples ({distinct_positions} distinct positions) lie on one quadric surface \
                 (such as a sphere, a cylinder or a pair of planes)"
            ),
        }
    }
}

/// Why a fit was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Fewer samples than coefficients per channel.
    #[error(
        "a {kind} ambient fit has {needed} coefficients per channel and needs at least \
         {needed} samples, but there {}",
        if *got == 1 { "is 1".to_string() } else { format!("are {got}") }
    )]
    TooFewSamples {
        /// The fit asked for.
        kind: FitKind,
        /// Its coefficient count.
        needed: usize,
        /// The samples given.
        got: usize,
    },
    /// The samples do not determine the polynomial.
    #[error(
        "the samples cannot determine a {kind} ambient field: {layout} \
         (the design matrix has rank {rank} of {needed})"
    )]
    Degenerate {
        /// The fit asked for.
        kind: FitKind,
        /// What is wrong with the positions.
        layout: SampleLayout,
        /// The numerical rank found.
        rank: usize,
        /// The coefficient count.
        needed: usize,
    },
    /// A coefficient does not fit in an f32 (only with absurd inputs).
    #[error("the fitted {kind} coefficients are too large for 32-bit floats")]
    Overflow {
        /// The fit asked for.
        kind: FitKind,
    },
}

impl FitError {
    /// What the user can do about it.
    pub fn fix(&self) -> String {
        match self {
            FitError::TooFewSamples { kind, needed, .. } => match kind {
                FitKind::Linear => format!(
                    "measure at least {needed} positions, not all on one plane (several times \
                     that averages out the noise)"
                ),
                FitKind::Quadratic => format!(
                    "measure at least {needed} positions spread through the room, or use \
                     fit = \"linear\" (4 samples)"
                ),
            },
            FitError::Degenerate { kind, layout, .. } => match (kind, layout) {
                (_, SampleLayout::OnePoint) => {
                    "measure at several positions spread through the room".to_string()
                }
                (_, SampleLayout::Collinear) => {
                    "add samples off that line, in all three directions (and at other heights)"
                        .to_string()
                }
                (FitKind::Linear, _) => {
                    "add samples off that plane (for example at other heights); even a linear \
                     field needs samples in three dimensions"
                        .to_string()
                }
                (FitKind::Quadratic, SampleLayout::Coplanar) => {
                    "add samples off that plane (for example at other heights); a linear fit \
                     needs them too"
                        .to_string()
                }
                (FitKind::Quadratic, SampleLayout::OnQuadric { .. }) => {
                    "use fit = \"linear\", or add samples at positions off that surface".to_string()
                }
            },
            FitError::Overflow { .. } => {
                "check the sample positions and intensities for wrong units".to_string()
            }
        }
    }
}

/// How far the fitted field is from the samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitResidual {
    /// Root mean square of `f(p) − I` per channel.
    pub rms: Rgb,
    /// Largest `|f(p) − I|` per channel.
    pub max_abs: Rgb,
    /// The number of samples.
    pub samples: usize,
}

/// A fitted field and how well it fits.
#[derive(Clone, Debug, PartialEq)]
pub struct AmbientFit {
    /// The polynomial, in world coordinates, f32 as the renderer uses it.
    pub field: AmbientField,
    /// The residual of exactly that f32 field at the samples.
    pub residual: FitResidual,
}

/// Fits a linear or quadratic polynomial per channel to `samples` by least
/// squares (see the module docs for the method).
///
/// # Guarantees
/// The returned coefficients are finite, and [`FitResidual`] is measured with
/// [`AmbientField::evaluate`], the same f32 arithmetic the renderer uses.
pub fn fit_ambient_field(samples: &[AmbientSample], kind: FitKind) -> Result<AmbientFit, FitError> {
    let needed = kind.coefficient_count();
    if samples.len() < needed {
        return Err(FitError::TooFewSamples {
            kind,
            needed,
            got: samples.len(),
        });
    }
    let n = samples.len();
    let positions: Vec<DVec3> = samples.iter().map(|s| s.position.as_dvec3()).collect();
    let centroid = positions.iter().copied().sum::<DVec3>() / n as f64;

    let mut design = DMatrix::<f64>::zeros(n, needed);
    for (k, p) in positions.iter().enumerate() {
        let row = monomials(*p - centroid);
        for (j, v) in row.iter().take(needed).enumerate() {
            design[(k, j)] = *v;
        }
    }
    // Equilibration: unit-norm columns make the problem independent of units.
    let mut scale = vec![1.0; needed];
    for (j, s) in scale.iter_mut().enumerate() {
        let norm = design.column(j).norm();
        if norm > 0.0 {
            *s = norm;
            design.column_mut(j).unscale_mut(norm);
        }
    }
    let mut rhs = DMatrix::<f64>::zeros(n, 3);
    for (k, s) in samples.iter().enumerate() {
        for c in 0..3 {
            rhs[(k, c)] = s.intensity[c] as f64;
        }
    }

    let svd = design.svd(true, true);
    let sigma_max = svd.singular_values.max();
    let rank = svd
        .singular_values
        .iter()
        .filter(|&&s| s > RANK_TOLERANCE * sigma_max)
        .count();
    if rank < needed {
        return Err(FitError::Degenerate {
            kind,
            layout: layout_of(&positions, centroid),
            rank,
            needed,
        });
    }
    let solution = svd
        .solve(&rhs, RANK_TOLERANCE * sigma_max)
        .map_err(|_| FitError::Overflow { kind })?;

    let mut channels = [[0.0f64; 10]; 3];
    for (c, channel) in channels.iter_mut().enumerate() {
        let mut centred = [0.0f64; 10];
        for j in 0..needed {
            centred[j] = solution[(j, c)] / scale[j];
        }
        *channel = about_origin(&centred, centroid);
    }
    let to_f32 = |v: f64| v as f32;
    let field = match kind {
        FitKind::Linear => {
            AmbientField::Linear(channels.map(|c| std::array::from_fn(|j| to_f32(c[j]))))
        }
        FitKind::Quadratic => {
            AmbientField::Quadratic(channels.map(|c| std::array::from_fn(|j| to_f32(c[j]))))
        }
    };
    let finite = match &field {
        AmbientField::Linear(c) => c.iter().flatten().all(|v| v.is_finite()),
        AmbientField::Quadratic(c) => c.iter().flatten().all(|v| v.is_finite()),
    };
    if !finite {
        return Err(FitError::Overflow { kind });
    }
    let residual = residual_of(&field, samples);
    Ok(AmbientFit { field, residual })
}

/// The residual of `field` at `samples`, computed with the renderer's f32
/// evaluation and accumulated in f64.
pub fn residual_of(field: &AmbientField, samples: &[AmbientSample]) -> FitResidual {
    let mut sum_sq = DVec3::ZERO;
    let mut max_abs = DVec3::ZERO;
    for s in samples {
        let e = (field.evaluate(s.position).as_dvec3() - s.intensity.as_dvec3()).abs();
        sum_sq += e * e;
        max_abs = max_abs.max(e);
    }
    let n = samples.len().max(1) as f64;
    FitResidual {
        rms: (sum_sq / n).map(f64::sqrt).as_vec3(),
        max_abs: max_abs.as_vec3(),
        samples: samples.len(),
    }
}

/// The ten monomials in the order of [`AmbientField::Quadratic`] (the first
/// four are [`AmbientField::Linear`]'s).
fn monomials(u: DVec3) -> [f64; 10] {
    [
        1.0,
        u.x,
        u.y,
        u.z,
        u.x * u.x,
        u.y * u.y,
        u.z * u.z,
        u.x * u.y,
        u.y * u.z,
        u.z * u.x,
    ]
}

/// Re-expands a polynomial in `u = p − c` as one in `p`.
///
/// # Formula
/// ```text
/// q(u) = a0 + bᵀu + uᵀMu,  M symmetric (M_xx = a_xx, M_xy = a_xy / 2, …)
/// q(p − c) = (a0 − bᵀc + cᵀMc) + (b − 2Mc)ᵀp + pᵀMp
/// ```
fn about_origin(a: &[f64; 10], c: DVec3) -> [f64; 10] {
    let m = Matrix3::new(
        a[4],
        a[7] / 2.0,
        a[9] / 2.0,
        a[7] / 2.0,
        a[5],
        a[8] / 2.0,
        a[9] / 2.0,
        a[8] / 2.0,
        a[6],
    );
    let cv = nalgebra::Vector3::new(c.x, c.y, c.z);
    let b = nalgebra::Vector3::new(a[1], a[2], a[3]);
    let mc = m * cv;
    let linear = b - 2.0 * mc;
    let constant = a[0] - b.dot(&cv) + cv.dot(&mc);
    [
        constant, linear.x, linear.y, linear.z, a[4], a[5], a[6], a[7], a[8], a[9],
    ]
}

/// Describes why positions cannot determine a fit, from the spread of the
/// positions along their principal axes.
fn layout_of(positions: &[DVec3], centroid: DVec3) -> SampleLayout {
    let mut scatter = Matrix3::<f64>::zeros();
    for p in positions {
        let d = *p - centroid;
        let v = nalgebra::Vector3::new(d.x, d.y, d.z);
        scatter += v * v.transpose();
    }
    // Singular values of the scatter matrix are squared spreads; compare spreads.
    let spreads = scatter.singular_values().map(|s| s.max(0.0).sqrt());
    let largest = spreads.max();
    let extent = positions
        .iter()
        .map(|p| p.abs().max_element())
        .fold(0.0, f64::max);
    // A spread at the level of f32 rounding of the coordinates is no spread.
    if largest <= extent * 1e-6 {
        return SampleLayout::OnePoint;
    }
    let dims = spreads
        .iter()
        .filter(|&&s| s > RANK_TOLERANCE * largest)
        .count();
    match dims {
        0 | 1 => SampleLayout::Collinear,
        2 => SampleLayout::Coplanar,
        _ => {
            let mut distinct: Vec<[u64; 3]> = positions
                .iter()
                .map(|p| p.to_array().map(f64::to_bits))
                .collect();
            distinct.sort_unstable();
            distinct.dedup();
            SampleLayout::OnQuadric {
                distinct_positions: distinct.len(),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64, so that the noise is the same on every run and machine.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        fn uniform(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Standard normal (Box–Muller).
        fn normal(&mut self) -> f64 {
            let u1 = 1.0 - self.uniform();
            let u2 = self.uniform();
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    /// `n` samples of `field` inside the box `[0, size]` (metres) times
    /// `unit`, plus Gaussian noise of standard deviation `sigma`.
    fn samples(
        field: &AmbientField,
        n: usize,
        size: Vec3,
        unit: f32,
        sigma: f64,
        seed: u64,
    ) -> Vec<AmbientSample> {
        let mut rng = Rng(seed);
        (0..n)
            .map(|_| {
                let metres = Vec3::new(
                    rng.uniform() as f32,
                    rng.uniform() as f32,
                    rng.uniform() as f32,
                ) * size;
                let clean = field.evaluate(metres);
                let noise = Vec3::new(
                    (rng.normal() * sigma) as f32,
                    (rng.normal() * sigma) as f32,
                    (rng.normal() * sigma) as f32,
                );
                AmbientSample {
                    position: metres * unit,
                    intensity: clean + noise,
                }
            })
            .collect()
    }

    fn coefficients(field: &AmbientField) -> Vec<[f32; 10]> {
        match field {
            AmbientField::Linear(c) => c
                .iter()
                .map(|c| std::array::from_fn(|j| if j < 4 { c[j] } else { 0.0 }))
                .collect(),
            AmbientField::Quadratic(c) => c.to_vec(),
        }
    }

    const ROOM: Vec3 = Vec3::new(5.0, 3.0, 4.0);
    const NOISE: f64 = 0.005;

    fn linear_truth() -> AmbientField {
        AmbientField::Linear([
            [0.10, 0.010, 0.060, -0.005],
            [0.12, 0.000, 0.050, 0.000],
            [0.15, -0.008, 0.040, 0.010],
        ])
    }

    fn quadratic_truth() -> AmbientField {
        AmbientField::Quadratic([
            [
                0.10, 0.020, 0.030, 0.010, -0.004, 0.012, -0.002, 0.003, 0.000, 0.001,
            ],
            [
                0.12, 0.010, 0.020, 0.000, -0.002, 0.010, 0.000, 0.000, 0.002, 0.000,
            ],
            [
                0.15, 0.000, 0.010, 0.020, 0.000, 0.008, -0.003, 0.000, 0.000, 0.002,
            ],
        ])
    }

    #[test]
    fn ambient_linear_coefficients_recovered_from_noisy_samples() {
        // 400 samples, noise σ = 0.005: the standard errors of the coefficients
        // are about σ/(√N · spread) ≈ 3·10⁻⁴, so 2·10⁻³ is over 6 standard errors.
        let truth = linear_truth();
        let s = samples(&truth, 400, ROOM, 1.0, NOISE, 1);
        let fit = fit_ambient_field(&s, FitKind::Linear).unwrap();
        for (got, want) in coefficients(&fit.field).iter().zip(coefficients(&truth)) {
            for j in 0..4 {
                assert!(
                    (got[j] - want[j]).abs() < 2e-3,
                    "coefficient {j}: {} vs {}",
                    got[j],
                    want[j]
                );
            }
        }
        // The residual is the noise: RMS ≈ σ (within 10 %), max within 4.5 σ.
        for c in 0..3 {
            let rms = fit.residual.rms[c] as f64;
            assert!((rms - NOISE).abs() < 0.1 * NOISE, "rms {rms}");
            assert!((fit.residual.max_abs[c] as f64) < 4.5 * NOISE);
        }
        assert_eq!(fit.residual.samples, 400);
    }

    #[test]
    fn ambient_quadratic_coefficients_recovered_from_noisy_samples() {
        // 1000 samples, σ = 0.005. Quadratic coefficients are less well
        // determined (their columns correlate with the linear ones): 3·10⁻³
        // for the constant and linear terms, 10⁻³ for the quadratic ones.
        let truth = quadratic_truth();
        let s = samples(&truth, 1000, ROOM, 1.0, NOISE, 2);
        let fit = fit_ambient_field(&s, FitKind::Quadratic).unwrap();
        for (got, want) in coefficients(&fit.field).iter().zip(coefficients(&truth)) {
            for j in 0..10 {
                let tol = if j < 4 { 3e-3 } else { 1e-3 };
                assert!(
                    (got[j] - want[j]).abs() < tol,
                    "coefficient {j}: {} vs {}",
                    got[j],
                    want[j]
                );
            }
        }
        for c in 0..3 {
            let rms = fit.residual.rms[c] as f64;
            assert!((rms - NOISE).abs() < 0.1 * NOISE, "rms {rms}");
        }
    }

    #[test]
    fn ambient_noise_free_fit_is_exact() {
        let truth = quadratic_truth();
        let s = samples(&truth, 50, ROOM, 1.0, 0.0, 3);
        let fit = fit_ambient_field(&s, FitKind::Quadratic).unwrap();
        assert!(
            fit.residual.max_abs.max_element() < 1e-6,
            "{:?}",
            fit.residual
        );
    }

    #[test]
    fn ambient_millimetres_fit_as_well_as_metres() {
        let truth = quadratic_truth();
        let metres = fit_ambient_field(
            &samples(&truth, 300, ROOM, 1.0, NOISE, 4),
            FitKind::Quadratic,
        )
        .unwrap();
        let mm = fit_ambient_field(
            &samples(&truth, 300, ROOM, 1000.0, NOISE, 4),
            FitKind::Quadratic,
        )
        .unwrap();
        // Same samples, same noise: the residuals agree to 0.1 % of the noise level.
        for c in 0..3 {
            assert!((metres.residual.rms[c] - mm.residual.rms[c]).abs() < 1e-3 * NOISE as f32);
        }
        // And the coefficients are the metre ones in per-millimetre units.
        let per_mm = [1.0, 1e-3, 1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6];
        for (m, k) in coefficients(&metres.field)
            .iter()
            .zip(coefficients(&mm.field))
        {
            for j in 0..10 {
                let expected = m[j] as f64 * per_mm[j];
                let scale = per_mm[j] * 1e-4;
                assert!(
                    (k[j] as f64 - expected).abs() < scale,
                    "coefficient {j}: {} vs {expected}",
                    k[j]
                );
            }
        }
    }

    #[test]
    fn ambient_too_few_samples_refused() {
        let s = samples(&linear_truth(), 9, ROOM, 1.0, 0.0, 5);
        let e = fit_ambient_field(&s, FitKind::Quadratic).unwrap_err();
        assert_eq!(
            e,
            FitError::TooFewSamples {
                kind: FitKind::Quadratic,
                needed: 10,
                got: 9
            }
        );
        assert!(e.fix().contains("linear"));
        assert!(fit_ambient_field(&s[..3], FitKind::Linear).is_err());
        assert!(fit_ambient_field(&s[..4], FitKind::Linear).is_ok());
    }

    fn layout_error(s: &[AmbientSample], kind: FitKind) -> SampleLayout {
        match fit_ambient_field(s, kind) {
            Err(FitError::Degenerate { layout, .. }) => layout,
            other => panic!("expected a degenerate fit, got {other:?}"),
        }
    }

    #[test]
    fn ambient_degenerate_layouts_refused_and_named() {
        let truth = linear_truth();
        let mut floor = samples(&truth, 40, ROOM, 1.0, NOISE, 6);
        for s in &mut floor {
            s.position.y = 0.0;
        }
        assert_eq!(
            layout_error(&floor, FitKind::Quadratic),
            SampleLayout::Coplanar
        );
        assert_eq!(
            layout_error(&floor, FitKind::Linear),
            SampleLayout::Coplanar
        );

        // A tilted plane, written in f32, is still a plane.
        let mut tilted = floor.clone();
        for s in &mut tilted {
            s.position.y = 0.3 * s.position.x - 0.7 * s.position.z + 1.1;
        }
        assert_eq!(
            layout_error(&tilted, FitKind::Quadratic),
            SampleLayout::Coplanar
        );

        let line: Vec<AmbientSample> = (0..20)
            .map(|i| AmbientSample {
                position: Vec3::new(1.0, 0.5, 2.0) * i as f32 * 0.1,
                intensity: Rgb::splat(0.2),
            })
            .collect();
        assert_eq!(
            layout_error(&line, FitKind::Linear),
            SampleLayout::Collinear
        );

        let point = vec![
            AmbientSample {
                position: Vec3::new(1.0, 2.0, 3.0),
                intensity: Rgb::splat(0.2),
            };
            12
        ];
        assert_eq!(
            layout_error(&point, FitKind::Quadratic),
            SampleLayout::OnePoint
        );

        // On a sphere, a linear fit works but a quadratic one cannot.
        let mut rng = Rng(7);
        let sphere: Vec<AmbientSample> = (0..60)
            .map(|_| {
                let d = Vec3::new(
                    rng.normal() as f32,
                    rng.normal() as f32,
                    rng.normal() as f32,
                )
                .normalize();
                AmbientSample {
                    position: Vec3::new(2.0, 1.5, 2.0) + d,
                    intensity: Rgb::splat(0.2),
                }
            })
            .collect();
        assert!(fit_ambient_field(&sphere, FitKind::Linear).is_ok());
        let e = fit_ambient_field(&sphere, FitKind::Quadratic).unwrap_err();
        assert!(
            matches!(
                e,
                FitError::Degenerate {
                    layout: SampleLayout::OnQuadric {
                        distinct_positions: 60
                    },
                    rank: 9,
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.fix().contains("linear"));
    }

    #[test]
    fn ambient_origin_expansion_matches_centred_polynomial() {
        let a = [0.3, 0.1, -0.2, 0.05, 0.01, 0.02, -0.03, 0.04, 0.005, -0.015];
        let c = DVec3::new(1.5, -2.0, 0.75);
        let b = about_origin(&a, c);
        let p = DVec3::new(0.3, 0.9, -1.2);
        let eval =
            |k: &[f64; 10], u: DVec3| monomials(u).iter().zip(k).map(|(m, k)| m * k).sum::<f64>();
        assert!((eval(&a, p - c) - eval(&b, p)).abs() < 1e-12);
    }
}
