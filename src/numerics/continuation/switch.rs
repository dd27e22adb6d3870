//! The direction of a new branch at a located branch point.
//!
//! # The algebraic bifurcation equation (ABE)
//!
//! At a simple branch point x* the n × (n+1) Jacobian `F' = [G_u G_λ]` has rank
//! n − 1: `G_u` has a one-dimensional kernel φ (left kernel ψ) and `G_λ ∈ range G_u`
//! (`ψᵀG_λ = 0`), so `ker F'` is two-dimensional, spanned by
//!
//! ```text
//!     e₁ = (φ, 0),     e₂ = (−z̃, 1),    G_u z̃ = G_λ,  z̃ ⊥ φ.
//! ```
//!
//! Every branch through x* has its tangent t = α e₁ + β e₂ in this plane, and
//! differentiating `G(x(s)) = 0` twice and projecting on ψ (which removes the
//! unknown second derivative, `ψᵀ F' x'' = 0`) leaves the ABE
//!
//! ```text
//!     ψᵀ F''[t, t] = c₁₁ α² + 2 c₁₂ αβ + c₂₂ β² = 0,     c_ij = ψᵀ F''[e_i, e_j].
//! ```
//!
//! A simple branch point is one where its discriminant `c₁₂² − c₁₁c₂₂` is positive:
//! two distinct roots (α : β), two branches crossing transversally. One of them is
//! the branch we came along; the other is the new one.
//!
//! # What is implemented
//!
//! [`SwitchDirection::Bifurcation`]: z̃ from the bordered system `[G_u φ; φᵀ 0] (z̃, ξ)
//! = (G_λ, 0)` (non-singular at a simple branch point, solved by
//! [`super::bordered`] on the factor of `G_u` at the located point), e₁, e₂ made
//! W-orthonormal, ψ by inverse iteration with the transposed solve, and the c_ij by
//! central second differences of ψᵀG along e₁, e₂ and e₁ ± e₂ (nine residual
//! evaluations, no second derivatives from the problem; step
//! `bifurcation_difference_step · max(1, ‖x*‖_W)`). With t(θ) = cos θ e₁ + sin θ e₂
//! the ABE reads `A + B cos 2θ + C sin 2θ = 0` (A = (c₁₁ + c₂₂)/2, B = (c₁₁ − c₂₂)/2,
//! C = c₁₂), solved in closed form; the root farther from the traced tangent is
//! the new branch. For a symmetry-breaking pitchfork c₁₁ = 0 (by the symmetry), the
//! roots are θ = 0 and θ = π/2 and the new tangent is e₁ = (φ, 0); for a
//! transcritical point the ABE tilts it towards λ.
//!
//! [`SwitchDirection::NullVector`]: the new tangent (φ, 0) without the ABE — exact
//! for symmetry-breaking pitchforks, and the choice for a kernel of dimension two,
//! where the ABE becomes a system of two quadratics in three unknowns that is not
//! solved here. For O(2)-symmetric problems whose double zero eigenvalue is split
//! by the mesh, the located point carries both null vectors (set
//! `null_space_dimension = 2`) and the caller picks one, or any combination with
//! [`SwitchDirection::Custom`].

use super::curve::Curve;
use super::nullspace::left_null_vector;
use super::problem::ContinuationProblem;
use super::record::{Rejection, SpecialPoint};
use super::space::{dot, Extended};

/// Inverse iterations for the left null vector (from φ, at a located point).
const LEFT_ITERATIONS: usize = 4;

/// How to choose the new branch's direction (module doc).
#[derive(Clone, Copy, Debug)]
pub enum SwitchDirection<'a> {
    /// The other root of the algebraic bifurcation equation, with null vector
    /// `null_vector` of the point.
    Bifurcation { null_vector: usize },
    /// `(φ, 0)` with φ = null vector `index` of the point.
    NullVector { index: usize },
    /// Any direction `(u, λ)` in the extended space.
    Custom { u: &'a [f64], lambda: f64 },
}

/// Why no new direction or no first point was found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SwitchFailure {
    #[error("null vector {index} requested, the point has {available}")]
    NoSuchNullVector { index: usize, available: usize },
    #[error("the direction has {found} entries in u, the problem {expected}")]
    Dimension { expected: usize, found: usize },
    #[error("the direction is zero or not finite")]
    DegenerateDirection,
    #[error(
        "the bifurcation equation (c11 = {c11:.3e}, c12 = {c12:.3e}, c22 = {c22:.3e}) has no two \
         distinct real roots: not a simple branch point; choose a null vector instead"
    )]
    NotSimple { c11: f64, c12: f64, c22: f64 },
    #[error("the linear algebra at the branch point failed: {0}")]
    Problem(Rejection),
    #[error("no point on the new branch could be corrected down to ds_min: {0}")]
    Correction(Rejection),
}

impl From<Rejection> for SwitchFailure {
    fn from(r: Rejection) -> Self {
        SwitchFailure::Problem(r)
    }
}

impl From<super::problem::ProblemError> for SwitchFailure {
    fn from(e: super::problem::ProblemError) -> Self {
        SwitchFailure::Problem(e.into())
    }
}

/// The unit (scaled) direction of the new branch at x* (the point's u and λ),
/// before the choice of side.
pub(super) fn new_tangent<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    point: &SpecialPoint,
    x_star: &Extended,
    direction: SwitchDirection<'_>,
    difference_step: f64,
) -> Result<Extended, SwitchFailure> {
    let null_vector = |index: usize| {
        point
            .null_vectors
            .get(index)
            .map(|v| v.vector.clone())
            .ok_or(SwitchFailure::NoSuchNullVector {
                index,
                available: point.null_vectors.len(),
            })
    };
    let mut t = match direction {
        SwitchDirection::NullVector { index } => Extended {
            u: null_vector(index)?,
            lambda: 0.0,
        },
        SwitchDirection::Custom { u, lambda } => {
            if u.len() != curve.n {
                return Err(SwitchFailure::Dimension {
                    expected: curve.n,
                    found: u.len(),
                });
            }
            Extended {
                u: u.to_vec(),
                lambda,
            }
        }
        SwitchDirection::Bifurcation { null_vector: index } => {
            bifurcation_root(curve, point, x_star, &null_vector(index)?, difference_step)?
        }
    };
    let length = curve.scaling.normalize(&mut t);
    if !(length.is_finite() && length > 0.0 && t.is_finite()) {
        return Err(SwitchFailure::DegenerateDirection);
    }
    Ok(t)
}

/// The ABE root of the new branch (module doc), with a positive e₁ component.
fn bifurcation_root<P: ContinuationProblem + ?Sized>(
    curve: &mut Curve<'_, P>,
    point: &SpecialPoint,
    x_star: &Extended,
    phi: &[f64],
    difference_step: f64,
) -> Result<Extended, SwitchFailure> {
    let n = curve.n;
    curve.prepare(x_star)?;
    let mut g_lambda = vec![0.0; n];
    curve
        .problem
        .d_residual_d_parameter(&x_star.u, x_star.lambda, &mut g_lambda)?;
    // z̃ from [G_u φ; φᵀ 0] (z̃, ξ) = (G_λ, 0).
    let mut z = g_lambda;
    curve.solve_bordered(phi, phi, 0.0, &mut z, 0.0)?;
    let psi = left_null_vector(curve.problem, phi, LEFT_ITERATIONS)?;

    let scaling = curve.scaling.clone();
    let mut e1 = Extended {
        u: phi.to_vec(),
        lambda: 0.0,
    };
    scaling.normalize(&mut e1);
    let mut e2 = Extended {
        u: z.iter().map(|x| -x).collect(),
        lambda: 1.0,
    };
    e2.add_scaled(-scaling.dot(&e2, &e1), &e1);
    scaling.normalize(&mut e2);

    let h = difference_step * scaling.norm(x_star).max(1.0);
    let mut g = vec![0.0; n];
    let mut psi_g = |a: f64, b: f64| -> Result<f64, SwitchFailure> {
        let mut x = x_star.clone();
        x.add_scaled(a * h, &e1);
        x.add_scaled(b * h, &e2);
        curve.residual_into(&x, &mut g)?;
        Ok(dot(&psi, &g))
    };
    let f0 = psi_g(0.0, 0.0)?;
    let c11 = (psi_g(1.0, 0.0)? - 2.0 * f0 + psi_g(-1.0, 0.0)?) / (h * h);
    let c22 = (psi_g(0.0, 1.0)? - 2.0 * f0 + psi_g(0.0, -1.0)?) / (h * h);
    let c12 = (psi_g(1.0, 1.0)? - psi_g(1.0, -1.0)? - psi_g(-1.0, 1.0)? + psi_g(-1.0, -1.0)?)
        / (4.0 * h * h);

    let (a, b, c) = (0.5 * (c11 + c22), 0.5 * (c11 - c22), c12);
    let r = b.hypot(c);
    // Distinct real roots need |A| < R, with a margin for the differences' noise.
    if !(r > 0.0 && a.abs() < r * (1.0 - 1e-6)) {
        return Err(SwitchFailure::NotSimple { c11, c12, c22 });
    }
    let delta = c.atan2(b);
    let spread = (-a / r).acos();
    let known = Extended {
        u: point.tangent_u.clone(),
        lambda: point.tangent_lambda,
    };
    let along = |theta: f64| {
        let mut t = e1.clone();
        t.scale(theta.cos());
        t.add_scaled(theta.sin(), &e2);
        t
    };
    let (t1, t2) = (along(0.5 * (delta + spread)), along(0.5 * (delta - spread)));
    let mut t = if scaling.dot(&t1, &known).abs() <= scaling.dot(&t2, &known).abs() {
        t1
    } else {
        t2
    };
    if scaling.dot(&t, &e1) < 0.0 {
        t.scale(-1.0);
    }
    Ok(t)
}
