//! A condition estimate of an equilibrium: κ = λ_max / min|λ| of the same
//! constrained, mass-weighted physical Hessian whose lowest eigenvalues decide
//! stability ([`super`]): `H_T q = λ M_T q + Bᵀμ`, `B q = 0` (normal displacements
//! of the fluid, full ones of the solid, area/volume constraints and rigid motions
//! removed).
//!
//! # Why this operator, and not the Newton matrix's pivots
//! - It is the physical problem: its eigenvalues are those of the second variation
//!   per unit area, independent of the fluid's tangential stabilization (whose θ
//!   changes during a solve and whose near-zero modes are no physics) and of the
//!   scaling of the unknowns. λ_min converges under refinement; λ_max grows as the
//!   stiffest resolved mode does — the bending of the shortest wave, B/h⁴, or, for
//!   a solid, its in-plane stretching Y/h² = (β/t̄²)(R/h)² B_f/R⁴ — so κ shows how a
//!   thin solid (small t̄) and a fine mesh (small h) stiffen the problem Newton
//!   solves: the relative accuracy to which a step is computed is about κ ε_mach.
//! - The pivot ratio max|D|/min|D| of the LDLᵀ factor is cheaper but is no
//!   condition number: the pivots of a sparse LDLᵀ depend on the fill-reducing
//!   ordering and can be far from the eigenvalues in either direction, and the
//!   matrix Newton factors carries the stabilization and the inertia shift.
//!
//! # How
//! min|λ|: among the lowest n_neg + 1 eigenvalues (the negative ones and the first
//! non-negative one, [`Stability::lowest`] certified by inertia) the one closest to
//! zero: an unstable state's smallest |λ| is either its highest negative eigenvalue
//! or its lowest non-negative one. Asked to a relative accuracy of 1e-5
//! ([`LOWEST_TOLERANCE`]) rather than the stability analysis' 1e-6: at κ ≳ 1e10 the
//! shift-invert solves do not deliver more.
//!
//! λ_max: Lanczos ([`crate::numerics::lanczos`], the same code as the shift-invert iteration)
//! on the operator `q ↦ P M_T⁻¹ H_T P q`, with P the M-orthogonal projector onto the
//! constraint subspace (the constraints are M-orthonormal, so P = I − Σ c cᵀM). It
//! is M-self-adjoint (⟨P M⁻¹H P u, v⟩_M = (Pu)ᵀ H (Pv)) and its eigenvalues on the
//! constraint subspace are exactly the constrained eigenvalues; the largest is
//! extreme and needs no factorization (one sparse product per step). The Ritz value
//! θ never exceeds λ_max (a Rayleigh quotient), and an exact eigenvalue lies within
//! the Ritz residual of it; the tolerance [`LARGEST_TOLERANCE`] (relative) is ample
//! for a condition estimate, whose use is its order of magnitude.
//!
//! Cost: one extra assembly of the Hessian, ~100–300 sparse products (the top of
//! the spectrum is clustered: many short waves of nearly the same stiffness) and the
//! `lowest` analysis; measured 0.1–0.5 s on level 3 (module doc of the stiff study).

use super::{Stability, StabilityError};
use crate::model::State;
use crate::numerics::lanczos;
use crate::numerics::linear::symmetric_product;
use crate::numerics::random::SplitMix;

/// Relative Ritz residual at which the largest eigenvalue is accepted.
pub const LARGEST_TOLERANCE: f64 = 1e-6;

/// Lanczos tolerance of the lowest eigenvalues in [`Stability::condition`], when the
/// settings ask for less: their residual bound is then √1e-10 = 1e-5 relative
/// (ample for κ), where the default 1e-12 asks for 1e-6, which the shift-invert
/// solves cannot deliver once λ_max/λ_min ≳ 1e11 (measured: the roll at t̄ = 1e-5
/// on level 3, κ ≈ 2e10, λ̄ = 55.9 with residual 7.4e-5 against a bound of 5.6e-5).
pub const LOWEST_TOLERANCE: f64 = 1e-10;

/// The extreme eigenvalues of the constrained, mass-weighted Hessian at a state
/// (reduced units B_f/R⁴) and their ratio.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Condition {
    /// The eigenvalue of smallest magnitude (negative at a state whose closest-to-zero
    /// mode is unstable).
    pub smallest: f64,
    /// The largest eigenvalue λ̄_max.
    pub largest: f64,
    /// κ = λ_max/|λ_smallest|.
    pub kappa: f64,
    /// n_neg of the state (eigenvalues below −ε).
    pub n_neg: usize,
    /// Operator applications of the λ_max iteration.
    pub applications: usize,
}

impl Stability<'_> {
    /// The largest eigenvalue (reduced) of the constrained pencil at `state`, by
    /// Lanczos on P M⁻¹ H P (module doc), with its Ritz residual relative to it below
    /// [`LARGEST_TOLERANCE`]; returns it with the operator applications.
    pub fn largest(&mut self, state: &State) -> Result<(f64, usize), StabilityError> {
        let problem = self.reduced_problem(state)?;
        let n = self.space.dim();
        let free = n - problem.constraints.len();
        let (col_ptr, row_idx) = (self.space.col_ptr(), self.space.row_idx());
        let project = |w: &mut [f64]| {
            for c in &problem.constraints {
                let a = lanczos::m_dot(&problem.mass, c, w);
                w.iter_mut().zip(c).for_each(|(o, b)| *o -= a * b);
            }
        };
        let mut projected = vec![0.0; n];
        let op = |v: &[f64], w: &mut [f64]| {
            projected.copy_from_slice(v);
            project(&mut projected);
            symmetric_product(col_ptr, row_idx, &problem.hessian, &projected, w);
            w.iter_mut().zip(&problem.mass).for_each(|(o, m)| *o /= m);
            project(w);
        };
        let mut rng = SplitMix(0x1a_56e5_7000);
        let start: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let settings = lanczos::Settings {
            krylov_dimension: self.settings.krylov_dimension,
            tolerance: LARGEST_TOLERANCE,
            max_restarts: self.settings.max_restarts,
        };
        let pairs = lanczos::largest(op, &problem.mass, 1, &start, &[], free, settings, rng.0)
            .map_err(|e| StabilityError::NoConvergence {
                converged: e.converged,
                wanted: 1,
                restarts: e.restarts,
            })?;
        let lambda = pairs.values[0] / problem.unit;
        if !lambda.is_finite() {
            return Err(StabilityError::Degenerate);
        }
        Ok((lambda, pairs.applications))
    }

    /// κ = λ_max/min|λ| at `state` (module doc).
    pub fn condition(&mut self, state: &State) -> Result<Condition, StabilityError> {
        let n_neg = self.count_negative(state)?;
        let settings = self.settings;
        self.settings.tolerance = settings.tolerance.max(LOWEST_TOLERANCE);
        let spectrum = self.lowest(state, n_neg + 1, None);
        self.settings = settings;
        let spectrum = spectrum?;
        let smallest = spectrum
            .eigenvalues
            .iter()
            .copied()
            .min_by(|a, b| a.abs().total_cmp(&b.abs()))
            .ok_or(StabilityError::Degenerate)?;
        let (largest, applications) = self.largest(state)?;
        Ok(Condition {
            smallest,
            largest,
            kappa: largest / smallest.abs(),
            n_neg,
            applications,
        })
    }
}
