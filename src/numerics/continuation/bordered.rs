//! Solves of the once-bordered system on the factor of `G_u` alone.
//!
//! Every linear system of pseudo-arclength continuation has the form
//!
//! ```text
//!     M [y]   [f]        M = [A   b]     A = G_u (n × n, factored by the problem),
//!       [η] = [g],           [cᵀ  d],    b ∈ ℝⁿ (G_λ, or a null vector), c ∈ ℝⁿ, d ∈ ℝ:
//! ```
//!
//! the corrector's Newton step (`b = G_λ`, `(c, d)` the arclength row), the tangent
//! (`f = 0`, `g = 1`) and the reduction to a complement of a null vector at a
//! branch point. M itself is never formed: its zero-free structure would have to be
//! re-analysed, and an unpivoted LDLᵀ of it would meet the border's pivot.
//!
//! # Block elimination (BED)
//!
//! With `A z = b` and `A y₀ = f` (two solves on the existing factor), the first block
//! row gives `y = y₀ − z η`, and the last row `cᵀy + d η = g` then gives
//!
//! ```text
//!     δ* η = g − cᵀy₀,      δ* = d − cᵀz  (the Schur complement of A in M),
//! ```
//!
//! and `det M = det A · δ*`. M is non-singular exactly when δ* ≠ 0 for non-singular
//! A; at a simple fold A is singular but M is not (A's null vector φ is the tangent
//! direction and the border is the previous tangent, so `cᵀφ ≠ 0`; and `b = G_λ` is
//! outside range A, the fold condition). So the bordered problem stays well posed
//! through a fold. BED, however, passes through A: as A becomes singular, z and y₀
//! grow like 1/σ_min(A), δ* and `g − cᵀy₀` grow alike, and η and y come out as
//! ratios and differences of large numbers. BED is then not backward stable for M
//! (its error grows with the condition of A, not of M; Govaerts, *Numerical Methods
//! for Bifurcations of Dynamical Equilibria*, SIAM 2000, ch. 3).
//!
//! # The remedy: one step of iterative refinement
//!
//! Govaerts and Pryce (BIT 30, 1990) showed that BED followed by one step of
//! iterative refinement in working precision solves bordered systems accurately
//! when the factorization of A is backward stable, even with A close to singular.
//! A refinement step computes the residual `(r_f, r_g) = (f − A y − b η, g − cᵀy − dη)`
//! with one product by A ([`super::ContinuationProblem::apply_jacobian`]) and solves
//! `M (δy, δη) = (r_f, r_g)` by BED again with the same z: one more solve. The
//! alternative, mixed block elimination (BEM), needs a transposed solve `Aᵀv = c`
//! for every new border, which the vesicle's Schur-complement solver would have to
//! provide; refinement does not, so it is what is implemented
//! ([`Settings::refinement_steps`](super::Settings), default 1). The test
//! `bordered_refinement_near_fold` measures the residual of M with and without it
//! on the discretized Bratu problem approaching its fold.

use super::problem::ContinuationProblem;
use super::problem::Result;
use super::space::{axpy, dot};

/// A bordered operator on the factor of A currently prepared in the problem: holds
/// `b` and `z = A⁻¹b` for any number of borders and right-hand sides.
pub struct BorderedSystem {
    b: Vec<f64>,
    z: Vec<f64>,
    /// Scratch: the right-hand side kept for refinement, and a residual.
    f0: Vec<f64>,
    r: Vec<f64>,
}

impl BorderedSystem {
    pub fn new(n: usize) -> Self {
        BorderedSystem {
            b: vec![0.0; n],
            z: vec![0.0; n],
            f0: vec![0.0; n],
            r: vec![0.0; n],
        }
    }

    /// Sets the column `b` and computes `z = A⁻¹ b` with the prepared factor.
    pub fn set_column<P: ContinuationProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        b: &[f64],
    ) -> Result<()> {
        self.b.copy_from_slice(b);
        self.z.copy_from_slice(b);
        problem.solve(&mut self.z, 1)
    }

    /// `A⁻¹ b` of the last [`set_column`](Self::set_column).
    pub fn z(&self) -> &[f64] {
        &self.z
    }

    /// Solves `M (y, η) = (f, g)` with border `(c, d)`: `f` is replaced by y, and η
    /// is returned. `refinement_steps` steps of iterative refinement follow BED.
    pub fn solve<P: ContinuationProblem + ?Sized>(
        &mut self,
        problem: &mut P,
        c: &[f64],
        d: f64,
        f: &mut [f64],
        g: f64,
        refinement_steps: usize,
    ) -> Result<f64> {
        self.f0.copy_from_slice(f);
        let mut eta = eliminate(&self.z, problem, c, d, f, g)?;
        for _ in 0..refinement_steps {
            // r_f = f − A y − b η,  r_g = g − cᵀy − d η.
            problem.apply_jacobian(f, &mut self.r)?;
            for ((r, f0), b) in self.r.iter_mut().zip(&self.f0).zip(&self.b) {
                *r = f0 - *r - b * eta;
            }
            let r_g = g - dot(c, f) - d * eta;
            eta += eliminate(&self.z, problem, c, d, &mut self.r, r_g)?;
            axpy(1.0, &self.r, f);
        }
        Ok(eta)
    }
}

/// BED with `z = A⁻¹b`: `y₀ = A⁻¹f` (in place), `η = (g − cᵀy₀)/(d − cᵀz)`,
/// `y = y₀ − z η`.
fn eliminate<P: ContinuationProblem + ?Sized>(
    z: &[f64],
    problem: &mut P,
    c: &[f64],
    d: f64,
    f: &mut [f64],
    g: f64,
) -> Result<f64> {
    problem.solve(f, 1)?;
    let schur = d - dot(c, z);
    let eta = (g - dot(c, f)) / schur;
    axpy(-eta, z, f);
    Ok(eta)
}
