//! Curvature of the solid as a whole: the area averages ⟨|H|⟩R and ⟨|K|⟩R², the
//! solid's mean curvature tensor in material coordinates and its most bent direction,
//! and the total turning angle of the normal along that direction.
//!
//! - Averages: ⟨f⟩ = ∫_{S_s} f dA / A_s by the element quadrature of the limit surface
//!   (the energy's own rule, composite at extraordinary corners), made dimensionless
//!   with R = sqrt(A/4π) of the run.
//! - Mean curvature tensor: at each quadrature point the second fundamental form
//!   b_αβ (in the element parameters) is pulled back to the material plane (X, Y):
//!   b_XY = J⁻ᵀ b J⁻¹ with J = ∂(X, Y)/∂(v, w) the reference map's Jacobian, and
//!   averaged over the current area: B̄ = ⟨b_XY⟩. Its eigenvalues κ₁, κ₂ (|κ₁| ≥ |κ₂|)
//!   are the solid's overall principal bends; the eigenvector of κ₁ is the *most bent
//!   material direction* ψ. A cylindrical roll of radius ρ about Y has B̄ = diag(−1/ρ, 0)
//!   (ψ = 0, its generators along Y); a spherical cap has B̄ = −I/R_cap (ψ arbitrary).
//!   Material coordinates make the average meaningful for large bends, where the
//!   tangent planes of different points differ.
//! - Turning angle Θ: the normal's total rotation along the material diameter through
//!   the centre in the direction ψ, Θ = Σ_k ∠(n_k, n_{k+1}) over [`TURNING_SAMPLES`]
//!   material points from r = −W to W. A roll of radius ρ turns by 2W/ρ, a cap by
//!   2W/R_cap; a fold concentrates the same turn in a narrow band.

use super::frame::SolidSample;
use super::material::MaterialMap;
use super::AnalysisError;
use nalgebra::{Matrix2, Vector3};

/// Points along the diameter (even, so that the centre, possibly an extraordinary
/// vertex, is never one of them).
pub const TURNING_SAMPLES: usize = 200;

/// The solid's curvature features (module doc).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SolidCurvature {
    /// ⟨|H|⟩R.
    pub mean_abs_h: f64,
    /// ⟨|K|⟩R².
    pub mean_abs_k: f64,
    /// κ₁R, κ₂R: eigenvalues of the mean curvature tensor B̄ (|κ₁| ≥ |κ₂|).
    pub principal_bends: [f64; 2],
    /// ψ: the most bent material direction (radians, in (−π/2, π/2]).
    pub bend_direction: f64,
    /// Θ: total turning angle of the normal along ψ (radians).
    pub turning_angle: f64,
}

/// ⟨|H|⟩R, ⟨|K|⟩R² and the mean curvature tensor from the solid's quadrature points.
pub fn solid_curvature(
    map: &MaterialMap,
    samples: &[SolidSample],
    reference: &[Vector3<f64>],
    surface: &crate::subdivision::LoopSurface,
    radius: f64,
    x: &[Vector3<f64>],
) -> Result<SolidCurvature, AnalysisError> {
    let frame = &map.frame;
    let area: f64 = samples.iter().map(|s| s.weight).sum();
    let mean = |f: &dyn Fn(&SolidSample) -> f64| {
        samples.iter().map(|s| s.weight * f(s)).sum::<f64>() / area
    };
    let mut tensor = Matrix2::zeros();
    for s in samples {
        let rest = surface.jet(s.element, s.q, reference);
        let (a1, a2) = (rest.vec(1), rest.vec(2));
        let jac = Matrix2::new(
            a1.dot(&frame.e1),
            a2.dot(&frame.e1),
            a1.dot(&frame.e2),
            a2.dot(&frame.e2),
        );
        let Some(inv) = jac.try_inverse() else {
            return Err(AnalysisError::DegenerateReference { element: s.element });
        };
        let [b11, b12, b22] = s.point.second_form;
        let b = Matrix2::new(b11, b12, b12, b22);
        tensor += s.weight * inv.transpose() * b * inv;
    }
    tensor /= area;
    let (p, q, t) = (tensor[(0, 0)], tensor[(0, 1)], tensor[(1, 1)]);
    let half_sum = 0.5 * (p + t);
    let split = (0.25 * (p - t).powi(2) + q * q).sqrt();
    let (high, low) = (half_sum + split, half_sum - split);
    // The direction of the algebraically larger eigenvalue; turned by π/2 if the
    // other one is larger in magnitude.
    let mut psi = 0.5 * (2.0 * q).atan2(p - t);
    let (k1, k2) = if high.abs() >= low.abs() {
        (high, low)
    } else {
        psi += std::f64::consts::FRAC_PI_2;
        (low, high)
    };
    if psi > std::f64::consts::FRAC_PI_2 {
        psi -= std::f64::consts::PI;
    }
    Ok(SolidCurvature {
        mean_abs_h: mean(&|s| s.point.mean_curvature.abs()) * radius,
        mean_abs_k: mean(&|s| s.point.gaussian_curvature.abs()) * radius * radius,
        principal_bends: [k1 * radius, k2 * radius],
        bend_direction: psi,
        turning_angle: turning_angle(map, x, psi)?,
    })
}

/// Θ along the material diameter in direction ψ (module doc).
pub fn turning_angle(
    map: &MaterialMap,
    x: &[Vector3<f64>],
    psi: f64,
) -> Result<f64, AnalysisError> {
    let w = map.frame.radius;
    let (c, s) = (psi.cos(), psi.sin());
    let n = TURNING_SAMPLES;
    let normals = (0..n)
        .map(|k| {
            let t = w * (-1.0 + 2.0 * k as f64 / (n - 1) as f64);
            Ok(map.surface_point(&map.at_plane([t * c, t * s])?, x)?.normal)
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;
    Ok(normals
        .windows(2)
        .map(|p| p[0].dot(&p[1]).clamp(-1.0, 1.0).acos())
        .sum())
}
