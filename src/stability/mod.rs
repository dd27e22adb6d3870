//! Stability of equilibria: the lowest eigenvalues of the physical Hessian of the
//! Lagrangian on the constraint manifold, mass-weighted, by shift-invert Lanczos on
//! a sparse LDLᵀ with an inertia certificate, and the count n_neg of unstable
//! directions that decides whether a state is stable.
//!
//! # Why not the Newton solver's count
//! Newton factors ∇²L plus a tangential stabilization of the fluid (θ down to 1e-4
//! of the mean diagonal, [`crate::solve::newton`]). The tangential motions of fluid
//! control points are reparametrizations in the continuum (zero modes) and
//! near-zero modes of either sign of the discrete Hessian, so the Haynsworth count
//! of the stabilized matrix counts some of them: a fluid oblate at v̄ = 0.9 on
//! icosphere level 3 showed 13 where the analysis below finds 2, a prolate at
//! v̄ = 0.95 showed 10 where it has none. Stability is decided here on the physical
//! Hessian `∇²L = ∇²E + γ∇²A_f − P∇²V` (no stabilization) with the
//! reparametrizations and the rigid motions removed.
//!
//! # The space: normal displacements of the fluid ([`reduced`])
//! A perturbation is `u = T q`: φ_i n_i on a fluid vertex (control point of no solid
//! element, n_i the limit-surface normal at the vertex), the full displacement on a
//! solid vertex (the solid has real in-plane stiffness, and its tangential modes are
//! physical). The eigenproblem is
//!
//! ```text
//! H_T q = λ M_T q + Bᵀμ,   B q = 0,     H_T = Tᵀ∇²L T,   M_T = Tᵀ M T,
//! ```
//!
//! M the lumped area mass (m_i I₃, a third of the incident limit-surface area per
//! vertex), so λ is the continuum eigenvalue of the second variation per unit area
//! and converges under refinement (λ̄ = λR⁴/B_f of the oblate's unstable pair at
//! v̄ = 0.9: −3.89, −4.60, −4.79 on levels 2, 3, 4). Why this space:
//! - In the continuum the second variation of a fluid membrane at an equilibrium
//!   depends only on the normal part of the perturbation (tangential ones are
//!   reparametrizations), so nothing physical is lost on the fluid.
//! - It is exact for the discrete problem it states: the Newton solver balances the
//!   normal force at every vertex and the whole force at solid vertices exactly
//!   (only the fluid's tangential force is carried by its stabilization), so
//!   `q = 0` is an exact constrained stationary point of `L(x + T q)` and H_T on
//!   `B q = 0` is its exact second-order model: independent of the stabilization
//!   and of the fluid's residual tangential force, with no ∇L·x'' term.
//! - It is a Galerkin restriction of the full problem: by the min–max principle its
//!   eigenvalues lie above those of the full problem, so it can only remove negative
//!   eigenvalues — the spurious tangential ones — and would hide a physical
//!   instability only if that needed tangential motion of the fluid, which it never
//!   does in the continuum.
//!
//! With `fluid_motion = radial` ([`crate::model`] module doc) the fluid coordinate is
//! the displacement φ_i d_i along the vertex's ray instead: that is the space the
//! restricted problem is solved on, its equilibria balance the force along the rays
//! (not the normal one), so `q = 0` is again an exact constrained stationary point
//! and H_T its exact second-order model. For a near-spherical fluid d_i ≈ n_i.
//!
//! H_T keeps the vertex-block structure of the control-point Hessian with 1 or 3
//! rows per vertex: its own upper-CSC pattern, analysed once per mesh and solid
//! domain by [`SymmetricFactor::with_ordering`] (nested dissection on the vertices,
//! AMD on small nets), filled per state from the assembled ∇²L by a fixed block
//! scatter.
//!
//! # Rigid motions: deflated as constraints
//! At an equilibrium the normal parts of the six rigid motions are near-zero modes
//! (exact zero modes in the continuum): without them in B, the fluid prolate at
//! v̄ = 0.9 (level 2) has five eigenvalues λ̄ = 0.016 … 0.11 below its first
//! physical one (11.4), and the composite (Φ = 0.15, t̄ = 0.1) has six between
//! 0.012 and 1.8 below 12.8 — of either sign in general, a discretization error that
//! need not shrink under refinement (it also carries the residual tangential force
//! of the state: ∇²L (ω×x) = ω×r). Their signs are no physics, so they are removed
//! exactly: each kept rigid direction r̂ adds the constraint ⟨r̂, q⟩_M = 0, i.e. the
//! eigenproblem lives on the M-orthogonal complement of span{M⁻¹C_Tᵀ, r̂}, with
//! C_T = (∇A_f; ∇V) T. Since the r̂ are approximate eigenvectors, removing them
//! changes the other eigenvalues at second order in their coupling (measured: 21.43
//! → 21.41 for the prolate's third). A rigid direction is kept when its reduced
//! image keeps at least `rigid_fraction` (1e-3) of its M-norm²: the generalized
//! eigenvalues f of the 6×6 Gram matrices (after vs before Tᵀ) are the normal
//! fractions. A rotation about the symmetry axis of an axisymmetric fluid shape is
//! purely tangential (measured f ≤ 1e-5 on levels 2 and 3, every other f ≥ 0.13): its
//! normal part is mesh noise, not a near-zero mode, and is not a constraint. On a
//! composite all six keep a normal part (the solid's in-plane rotation; f ≥ 0.18).
//! Pinning vertices instead (3-2-1) would not be M-symmetric and would bias the
//! modes near the pins; a tolerance ε wide enough to swallow the rigid eigenvalues
//! would depend on the mesh and the state (0.01 … 2 above) and hide weak
//! instabilities.
//!
//! # Shift-invert Lanczos on the constraint subspace ([`crate::numerics::lanczos`])
//! With A = H_T − σM_T factored (unpivoted LDLᵀ, the inertia for free) and the m
//! constraints as B = Cᵀ M_T (C M-orthonormal), the operator
//!
//! ```text
//! u = A⁻¹ M_T v,   μ = S⁻¹ B u,   w = u − Z μ,    Z = A⁻¹ Bᵀ,  S = B Z  (m × m),
//! ```
//!
//! solves the bordered system [A Bᵀ; B 0][w; μ] = [M_T v; 0] by the Schur complement
//! of the m ≤ 8 constraint rows on the same factor (the bordered matrix's zero block
//! would break unpivoted LDLᵀ). On null(B), w = Z_B (Z_Bᵀ A Z_B)⁻¹ Z_Bᵀ M_T v with
//! Z_B a basis of null(B): M-self-adjoint, with eigenvalues θ = 1/(λ − σ). The pole
//! σ is put below the spectrum (moved down in decades of B_f/R⁴ from the requested
//! shift, default −ε, until the inertia at σ says no eigenvalue lies below), so the
//! largest θ are the lowest λ. Thick-restart Lanczos with full reorthogonalization
//! in the M inner product finds them; each Ritz pair's residual on the original
//! problem, `r = H_T y − λ M_T y − Bᵀμ` with the least-squares μ = Cᵀr, is checked
//! and reported: then M⁻¹r lies in null(B) and an exact eigenvalue lies within
//! ‖r‖_{M⁻¹} of λ (Weinstein's bound for y M-normalized).
//!
//! # The inertia certificate
//! Haynsworth's formula for the bordered matrix gives the number of eigenvalues of
//! the constrained pencil below any shift s from one factorization:
//! `n(s) = n_neg(H_T − s M_T) + n_pos(S_s) − m`. The result is certified by
//! n(σ) = 0 at the pole and, at τ just above the k-th eigenvalue found (by
//! max(1e-6 max(|λ_k|, B_f/R⁴), 100 ‖r_k‖)), n(τ) = the number found below τ: every
//! eigenvalue in (σ, τ) has then been found, whatever the start vector. A Krylov
//! space holds only one vector of an (almost) double eigenvalue — the O(2)-symmetric
//! shapes have such pairs, split only by the mesh — so when n(τ) is larger, Lanczos
//! runs again from a new random vector with the found vectors locked (projected out
//! of every basis vector) until the counts agree (`max_start_vectors` runs). The
//! fluid prolate (level 2, k = 6) needs two: its 6th and 7th eigenvalues are a pair.
//!
//! # n_neg
//! n_neg = n(−ε), one factorization: the eigenvalues below −ε with ε =
//! `zero_tolerance` B_f/R⁴ = 1e-6 B_f/R⁴. Far above the error of the count and of the
//! eigenvalues (Lanczos residuals ≤ 1e-7 B_f/R⁴ on level 4; the LDLᵀ's backward error
//! is ~1e-16 ‖H_T‖), and far below every eigenvalue seen away from a bifurcation
//! (|λ̄| ≥ 0.5 in all tested states, once the rigid modes are deflated), so it
//! moves a detected stability change by only ε/|dλ̄/dv̄| in the parameter. The count
//! is exact for the discrete problem; the discretization error of λ̄ itself (0.2 on
//! level 4 for the oblate's pair) says how close to a bifurcation the continuum's
//! sign is undecided.
//!
//! Measurements (the oblate's unstable pair near the sphere, cost per analysis) are
//! in validation/STABILITY.md.
//!
//! # Condition estimate (`condition.rs`)
//! κ = λ_max/min|λ| of the same pencil, λ_max by Lanczos on the unshifted operator
//! (no factorization): [`Stability::condition`].
//!
//! [`Vesicle::fluid_vertices`]: crate::model::Vesicle::fluid_vertices

mod condition;
pub mod reduced;

use crate::numerics::lanczos;
pub use condition::{Condition, LARGEST_TOLERANCE, LOWEST_TOLERANCE};
pub use reduced::ReducedSpace;

use crate::assembly::Assembly;
use crate::energy::Order;
use crate::model::Vesicle;
use crate::model::{limit_normals, lumped_areas, State};
use crate::numerics::linear::{symmetric_product, FactorError, LinearSolverStats, SymmetricFactor};
use crate::numerics::random::SplitMix;
use nalgebra::{DMatrix, DVector, SymmetricEigen, Vector3};
use std::time::Instant;

/// Tunables of the stability analysis (eigenvalues in reduced units B_f/R⁴).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StabilitySettings {
    /// ε: eigenvalues below −ε count as unstable (module doc).
    pub zero_tolerance: f64,
    /// A rigid motion's direction is deflated when at least this fraction of its
    /// M-norm² survives the restriction to the reduced space (module doc).
    pub rigid_fraction: f64,
    /// Lanczos basis size between restarts (raised to 2k + 1 when smaller).
    pub krylov_dimension: usize,
    /// Lanczos convergence: ‖Op y − θ y‖_M ≤ tolerance |θ|.
    pub tolerance: f64,
    /// A Ritz pair is accepted when its residual on the original problem (Weinstein's
    /// bound on its eigenvalue's error) is at most this times max(|λ|, B_f/R⁴). Not
    /// √tolerance: the shift-invert of a thin solid's Hessian (Y R²/B_f ~ 1e6 beside
    /// the fluid's 1) cannot reach it in double precision (measured: residual 1.6e-4
    /// B_f/R⁴ at λ̄ = 25.9, level-4 composite, t̄ = 1e-3, Lanczos converged to 1e-12
    /// in its own metric), while an eigenvalue known to 1e-4 of its size is more than
    /// stability needs; the residuals are reported with the pairs.
    pub max_relative_residual: f64,
    /// Restarts allowed per Lanczos run.
    pub max_restarts: usize,
    /// Lanczos runs (start vectors) allowed to satisfy the inertia certificate.
    pub max_start_vectors: usize,
}

impl Default for StabilitySettings {
    fn default() -> Self {
        StabilitySettings {
            zero_tolerance: 1e-6,
            rigid_fraction: 1e-3,
            krylov_dimension: 30,
            tolerance: 1e-12,
            max_relative_residual: 1e-4,
            max_restarts: 100,
            max_start_vectors: 8,
        }
    }
}

/// Why a stability analysis failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StabilityError {
    #[error("the state is degenerate (non-finite Hessian or constraint gradients)")]
    Degenerate,
    #[error("LDLᵀ factorization of H − σM at σ = {shift:e} (reduced) failed: {source}")]
    Factor { shift: f64, source: FactorError },
    #[error("the constraint directions are linearly dependent on the factor at σ = {shift:e} (singular Schur complement)")]
    SingularConstraints { shift: f64 },
    #[error("no shift below the lowest eigenvalue found down to σ = {shift:e} (reduced)")]
    NoLowerBound { shift: f64 },
    #[error("k = {k} eigenvalues asked for; the constrained space has dimension {dimension} (k must be in 1..={dimension})")]
    Count { k: usize, dimension: usize },
    #[error(
        "Lanczos did not converge: {converged} of {wanted} Ritz pairs after {restarts} restarts"
    )]
    NoConvergence {
        converged: usize,
        wanted: usize,
        restarts: usize,
    },
    #[error("Ritz pair λ̄ = {eigenvalue:e} has residual {residual:e} (reduced): Lanczos converged in its own metric but not on the eigenproblem")]
    Inaccurate { eigenvalue: f64, residual: f64 },
    #[error("inertia certificate failed after {runs} Lanczos runs: {counted} eigenvalues below σ = {shift:e} (reduced) by inertia, {found} found")]
    Certificate {
        shift: f64,
        counted: usize,
        found: usize,
        runs: usize,
    },
}

/// The inertia checks that certify a [`Spectrum`] (shifts in reduced units).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Certificate {
    /// The Lanczos pole σ.
    pub pole: f64,
    /// Eigenvalues below σ by inertia (0: σ lies below the spectrum).
    pub below_pole: usize,
    /// τ, just above the returned eigenvalues.
    pub upper: f64,
    /// Eigenvalues below τ by inertia; equal to the number found below τ.
    pub below_upper: usize,
}

/// Work counts of one [`Stability::lowest`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct LanczosStats {
    /// Applications of the shift-invert operator (one sparse solve each).
    pub applications: usize,
    pub restarts: usize,
    /// Lanczos runs (start vectors).
    pub runs: usize,
    /// Numeric LDLᵀ factorizations.
    pub factorizations: usize,
    /// Assembling and reducing the Hessian, mass and constraints.
    pub assembly_s: f64,
    pub wall_s: f64,
}

/// The lowest eigenpairs of the constrained, mass-weighted physical Hessian.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// λ̄ = λ R⁴/B_f, ascending.
    pub eigenvalues: Vec<f64>,
    /// Control-point displacement of each vertex per eigenvalue, M-orthonormal:
    /// Σ_v m_v u_v·u'_v = δ (m_v the lumped area, mesh units).
    pub vectors: Vec<Vec<Vector3<f64>>>,
    /// ‖H v − λ M v − Bᵀμ‖_{M⁻¹} (reduced units) per pair: a bound on the distance
    /// from λ̄ to an exact eigenvalue.
    pub residuals: Vec<f64>,
    /// The requested shift (reduced) and the eigenvalues below it by inertia.
    pub shift: f64,
    pub n_below_shift: usize,
    pub certificate: Certificate,
    /// Rigid-motion directions deflated (module doc).
    pub rigid_modes: usize,
    /// Reduced coordinates, and linear constraints on them (2 + rigid_modes).
    pub dimension: usize,
    pub constraints: usize,
    pub stats: LanczosStats,
}

/// The reduced eigenproblem at a state, in unreduced units, for inspection and
/// dense checks: `H q = λ M q` on `{q : ⟨c, q⟩_M = 0 for every c in constraints}`.
#[derive(Clone, Debug)]
pub struct ReducedProblem {
    /// Upper-CSC values of H_T on the pattern of [`Stability::space`].
    pub hessian: Vec<f64>,
    /// Diagonal of M_T.
    pub mass: Vec<f64>,
    /// M-orthonormal constraint directions: M⁻¹C_Tᵀ (area, volume) and the rigid modes.
    pub constraints: Vec<Vec<f64>>,
    pub rigid_modes: usize,
    /// The fluid coordinates' directions at the vertices: the limit-surface normals,
    /// or the rays of radial fluid motion (module doc).
    pub normals: Vec<Vector3<f64>>,
    /// B_f/R⁴: the unit of reduced eigenvalues.
    pub unit: f64,
}

/// A factorization of H − σM with the Schur complement of the constraints.
struct Shifted {
    /// σ, unreduced.
    shift: f64,
    /// Z = (H − σM)⁻¹ M C, one column per constraint.
    z: Vec<Vec<f64>>,
    s_inverse: DMatrix<f64>,
    /// Eigenvalues of the constrained pencil below σ.
    below: usize,
}

/// Stability analysis of one vesicle: the reduced pattern's symbolic analysis and
/// the buffers, reused for every state (a clone shares the symbolic analysis).
#[derive(Clone)]
pub struct Stability<'a> {
    vesicle: &'a Vesicle,
    pub settings: StabilitySettings,
    space: ReducedSpace,
    factor: SymmetricFactor,
    ws: Assembly,
    coefficients: Vec<f64>,
    shifted: Vec<f64>,
    /// Value position of each reduced diagonal entry.
    diagonal: Vec<usize>,
    factorizations: usize,
    /// The last [`Self::count_negative`]: its state, ε and count (a solve asks
    /// twice for its final state).
    last_count: Option<(State, f64, usize)>,
    /// The fluid coordinates' rays for radial fluid motion (module doc); `None`:
    /// the limit normals of each state.
    rays: Option<Vec<Vector3<f64>>>,
}

impl<'a> Stability<'a> {
    /// The reduced space and the symbolic analysis of its Hessian pattern.
    pub fn new(vesicle: &'a Vesicle) -> Result<Self, FactorError> {
        Self::with_settings(vesicle, StabilitySettings::default())
    }

    pub fn with_settings(
        vesicle: &'a Vesicle,
        settings: StabilitySettings,
    ) -> Result<Self, FactorError> {
        let space = ReducedSpace::new(vesicle);
        let factor = space.symmetric_factor()?;
        let diagonal = space.diagonal_positions();
        Ok(Stability {
            vesicle,
            settings,
            factor,
            ws: vesicle.workspace(),
            coefficients: vec![0.0; vesicle.terms.len()],
            shifted: vec![0.0; space.row_idx().len()],
            diagonal,
            space,
            factorizations: 0,
            last_count: None,
            rays: vesicle.fluid_rays(),
        })
    }

    pub fn space(&self) -> &ReducedSpace {
        &self.space
    }

    /// Ordering, fill and numeric factorizations of the reduced Hessian so far.
    pub fn linear_solver(&self) -> LinearSolverStats {
        self.factor.stats()
    }

    /// The reduced problem at `state` (an equilibrium: the Hessian is that of the
    /// Lagrangian with the state's multipliers).
    pub fn reduced_problem(&mut self, state: &State) -> Result<ReducedProblem, StabilityError> {
        let v = self.vesicle;
        v.lagrangian_coefficients(state.tension, state.pressure, &mut self.coefficients);
        v.assemble(&state.x, &self.coefficients, Order::Hessian, &mut self.ws);
        let finite = |a: &[f64]| a.iter().all(|x| x.is_finite());
        let i = v.index;
        if !finite(&self.ws.hessian)
            || !finite(&self.ws.gradients[i.fluid_area])
            || !finite(&self.ws.gradients[i.volume])
        {
            return Err(StabilityError::Degenerate);
        }
        let normals = match &self.rays {
            Some(rays) => rays.clone(),
            None => limit_normals(v, &state.x),
        };
        let mut hessian = vec![0.0; self.space.row_idx().len()];
        self.space.restrict_hessian(
            v.assembler.pattern(),
            &self.ws.hessian,
            &normals,
            &mut hessian,
        );
        let areas = lumped_areas(v, &state.x);
        let mass = self.space.restrict_mass(&areas);
        let n = self.space.dim();
        let mut constraints = Vec::new();
        for term in [i.fluid_area, i.volume] {
            let mut c = vec![0.0; n];
            self.space
                .restrict(&normals, &self.ws.gradients[term], &mut c);
            c.iter_mut().zip(&mass).for_each(|(a, m)| *a /= m);
            constraints.push(c);
        }
        let rigid = self.rigid_directions(&state.x, &normals, &areas, &mass);
        let rigid_modes = rigid.len();
        constraints.extend(rigid);
        let constraints = m_orthonormal(&mass, constraints);
        if constraints.len() < 2 + rigid_modes {
            return Err(StabilityError::SingularConstraints { shift: 0.0 });
        }
        Ok(ReducedProblem {
            hessian,
            mass,
            constraints,
            rigid_modes,
            normals,
            unit: self.unit(),
        })
    }

    /// B_f/R⁴: the unit of the reduced eigenvalues λ̄ of a [`Spectrum`] (B_f = 1 in
    /// model units).
    pub fn unit(&self) -> f64 {
        1.0 / self.vesicle.reduced.radius.powi(4)
    }

    /// The rigid motions' directions in the reduced space that keep at least
    /// `rigid_fraction` of their M-norm² (module doc), M-orthonormal.
    fn rigid_directions(
        &self,
        x: &[Vector3<f64>],
        normals: &[Vector3<f64>],
        area: &[f64],
        mass: &[f64],
    ) -> Vec<Vec<f64>> {
        let nv = x.len();
        let total: f64 = area.iter().sum();
        let centre = x
            .iter()
            .zip(area)
            .fold(Vector3::zeros(), |c, (p, m)| c + p * *m)
            / total;
        let motion = |k: usize, v: usize| -> Vector3<f64> {
            if k < 3 {
                Vector3::ith(k, 1.0)
            } else {
                Vector3::ith(k - 3, 1.0).cross(&(x[v] - centre))
            }
        };
        let n = self.space.dim();
        let mut full = vec![0.0; 3 * nv];
        let reduced: Vec<Vec<f64>> = (0..6)
            .map(|k| {
                for v in 0..nv {
                    full[3 * v..3 * v + 3].copy_from_slice(motion(k, v).as_slice());
                }
                let mut q = vec![0.0; n];
                self.space.restrict(normals, &full, &mut q);
                q
            })
            .collect();
        // Gram matrices of the six motions before (full) and after the restriction.
        let gram_full = DMatrix::from_fn(6, 6, |a, b| {
            (0..nv)
                .map(|v| area[v] * motion(a, v).dot(&motion(b, v)))
                .sum()
        });
        let gram = DMatrix::from_fn(6, 6, |a, b| lanczos::m_dot(mass, &reduced[a], &reduced[b]));
        let Some(chol) = gram_full.clone().cholesky() else {
            return Vec::new();
        };
        let l_inv = chol
            .l()
            .try_inverse()
            .expect("the Cholesky factor of a positive definite matrix is invertible");
        let fractions = SymmetricEigen::new(&l_inv * &gram * l_inv.transpose());
        let coefficients = l_inv.transpose() * &fractions.eigenvectors;
        (0..6)
            .filter(|&k| fractions.eigenvalues[k] >= self.settings.rigid_fraction)
            .map(|k| {
                let scale = fractions.eigenvalues[k].sqrt();
                let mut q = vec![0.0; n];
                for (a, r) in reduced.iter().enumerate() {
                    let c = coefficients[(a, k)] / scale;
                    q.iter_mut().zip(r).for_each(|(o, b)| *o += c * b);
                }
                q
            })
            .collect()
    }

    /// Factors H − σM (σ unreduced) and eliminates the constraints.
    fn factor_at(
        &mut self,
        problem: &ReducedProblem,
        shift: f64,
    ) -> Result<Shifted, StabilityError> {
        let reduced_shift = shift / problem.unit;
        self.shifted.copy_from_slice(&problem.hessian);
        for (k, &p) in self.diagonal.iter().enumerate() {
            self.shifted[p] -= shift * problem.mass[k];
        }
        self.factorizations += 1;
        let inertia =
            self.factor
                .factor(&self.shifted)
                .map_err(|source| StabilityError::Factor {
                    shift: reduced_shift,
                    source,
                })?;
        let n = self.space.dim();
        let m = problem.constraints.len();
        let mut rhs = vec![0.0; n * m];
        for (j, c) in problem.constraints.iter().enumerate() {
            for k in 0..n {
                rhs[j * n + k] = problem.mass[k] * c[k];
            }
        }
        self.factor.solve_in_place(&mut rhs, m);
        let z: Vec<Vec<f64>> = rhs.chunks(n).map(<[f64]>::to_vec).collect();
        let s = DMatrix::from_fn(m, m, |a, b| {
            0.5 * (lanczos::m_dot(&problem.mass, &problem.constraints[a], &z[b])
                + lanczos::m_dot(&problem.mass, &problem.constraints[b], &z[a]))
        });
        let eigen = SymmetricEigen::new(s);
        let largest = eigen.eigenvalues.amax();
        if !(largest.is_finite() && largest > 0.0)
            || eigen
                .eigenvalues
                .iter()
                .any(|&e| e.abs() <= 1e-14 * largest)
        {
            return Err(StabilityError::SingularConstraints {
                shift: reduced_shift,
            });
        }
        let positive = eigen.eigenvalues.iter().filter(|&&e| e > 0.0).count();
        let below = (inertia.negative + positive).checked_sub(m).ok_or(
            StabilityError::SingularConstraints {
                shift: reduced_shift,
            },
        )?;
        let s_inverse = &eigen.eigenvectors
            * DMatrix::from_diagonal(&eigen.eigenvalues.map(|e| 1.0 / e))
            * eigen.eigenvectors.transpose();
        Ok(Shifted {
            shift,
            z,
            s_inverse,
            below,
        })
    }

    /// [`Self::factor_at`], moving σ by a relative 1e-7 when it hits a (numerically)
    /// singular matrix: a count at σ ± 1e-7|σ| answers the same question.
    fn factor_near(
        &mut self,
        problem: &ReducedProblem,
        shift: f64,
    ) -> Result<Shifted, StabilityError> {
        let mut last = None;
        for attempt in 0..3 {
            let s = shift - attempt as f64 * 1e-7 * shift.abs().max(problem.unit);
            match self.factor_at(problem, s) {
                Ok(f) => return Ok(f),
                Err(e) => last = Some(e),
            }
        }
        Err(last.expect("three attempts"))
    }

    /// w = P (H − σM)⁻¹ M v: the shift-invert operator on the constraint subspace.
    fn apply(&mut self, problem: &ReducedProblem, f: &Shifted, v: &[f64], w: &mut [f64]) {
        for ((o, m), a) in w.iter_mut().zip(&problem.mass).zip(v) {
            *o = m * a;
        }
        self.factor.solve_in_place(w, 1);
        let b = DVector::from_iterator(
            problem.constraints.len(),
            problem
                .constraints
                .iter()
                .map(|c| lanczos::m_dot(&problem.mass, c, w)),
        );
        let mu = &f.s_inverse * b;
        for (zj, &mj) in f.z.iter().zip(mu.iter()) {
            w.iter_mut().zip(zj).for_each(|(o, z)| *o -= mj * z);
        }
    }

    /// ‖H y − λ M y − Bᵀμ‖_{M⁻¹} with the least-squares μ, for M-normalized y.
    fn residual(&self, problem: &ReducedProblem, lambda: f64, y: &[f64]) -> f64 {
        let mut r = vec![0.0; y.len()];
        symmetric_product(
            self.space.col_ptr(),
            self.space.row_idx(),
            &problem.hessian,
            y,
            &mut r,
        );
        for ((o, m), a) in r.iter_mut().zip(&problem.mass).zip(y) {
            *o -= lambda * m * a;
        }
        // With B = Cᵀ M and C M-orthonormal, μ = Cᵀ r.
        for c in &problem.constraints {
            let mu: f64 = c.iter().zip(&r).map(|(a, b)| a * b).sum();
            for ((o, m), a) in r.iter_mut().zip(&problem.mass).zip(c) {
                *o -= mu * m * a;
            }
        }
        r.iter()
            .zip(&problem.mass)
            .map(|(a, m)| a * a / m)
            .sum::<f64>()
            .sqrt()
    }

    /// ε in unreduced units.
    fn zero(&self, problem: &ReducedProblem) -> f64 {
        self.settings.zero_tolerance * problem.unit
    }

    /// n_neg: the number of eigenvalues below −ε (module doc), by one inertia count.
    pub fn count_negative(&mut self, state: &State) -> Result<usize, StabilityError> {
        let tolerance = self.settings.zero_tolerance;
        if let Some((s, t, count)) = &self.last_count {
            if s == state && *t == tolerance {
                return Ok(*count);
            }
        }
        let problem = self.reduced_problem(state)?;
        let eps = self.zero(&problem);
        let count = self.factor_near(&problem, -eps)?.below;
        self.last_count = Some((state.clone(), tolerance, count));
        Ok(count)
    }

    /// The number of eigenvalues below `shift` (reduced units).
    pub fn count_below(&mut self, state: &State, shift: f64) -> Result<usize, StabilityError> {
        let problem = self.reduced_problem(state)?;
        Ok(self.factor_near(&problem, shift * problem.unit)?.below)
    }

    /// The lowest `k` eigenpairs at `state`, certified by inertia (module doc).
    /// `shift` (reduced units) is a guess at or below the lowest eigenvalue; default −ε.
    pub fn lowest(
        &mut self,
        state: &State,
        k: usize,
        shift: Option<f64>,
    ) -> Result<Spectrum, StabilityError> {
        self.lowest_from(state, k, shift, None)
    }

    /// [`Self::lowest`] with the first Lanczos run started from `start` (reduced
    /// coordinates, e.g. an eigenvector of the previous state along a branch);
    /// further runs, if the certificate needs them, start from random vectors.
    pub fn lowest_from(
        &mut self,
        state: &State,
        k: usize,
        shift: Option<f64>,
        start: Option<&[f64]>,
    ) -> Result<Spectrum, StabilityError> {
        let t0 = Instant::now();
        self.factorizations = 0;
        let problem = self.reduced_problem(state)?;
        let assembly_s = t0.elapsed().as_secs_f64();
        let unit = problem.unit;
        let n = self.space.dim();
        let free = n - problem.constraints.len();
        if k == 0 || k > free {
            return Err(StabilityError::Count { k, dimension: free });
        }
        let requested = shift.map_or(-self.zero(&problem), |s| s * unit);
        let at_requested = self.factor_near(&problem, requested)?;
        let n_below_shift = at_requested.below;
        // The pole must lie below the spectrum: then the largest θ = 1/(λ − σ) are
        // the lowest λ. Move it down in decades of the unit until inertia says so.
        let mut pole = at_requested;
        let mut decade = 0;
        while pole.below > 0 {
            if decade > 16 {
                return Err(StabilityError::NoLowerBound {
                    shift: pole.shift / unit,
                });
            }
            let s = requested - unit * 10f64.powi(decade);
            pole = self.factor_near(&problem, s)?;
            decade += 1;
        }
        let settings = lanczos::Settings {
            krylov_dimension: self.settings.krylov_dimension,
            tolerance: self.settings.tolerance,
            max_restarts: self.settings.max_restarts,
        };
        let mut stats = LanczosStats::default();
        let mut rng = SplitMix(0x57ab_1e5e_ed00);
        // Found eigenpairs (λ unreduced, M-normalized vector), ascending.
        let mut found: Vec<(f64, Vec<f64>)> = Vec::new();
        let mut wanted = k;
        let mut pole_active = true;
        // (τ, count below τ, found below τ) of the last failed certificate.
        let mut mismatch = (f64::NAN, 0, 0);
        loop {
            let locked: Vec<Vec<f64>> = found.iter().map(|p| p.1.clone()).collect();
            let wanted_now = wanted.min(free - locked.len());
            if stats.runs == self.settings.max_start_vectors || wanted_now == 0 {
                return Err(StabilityError::Certificate {
                    shift: mismatch.0 / unit,
                    counted: mismatch.1,
                    found: mismatch.2,
                    runs: stats.runs,
                });
            }
            if !pole_active {
                pole = self.factor_near(&problem, pole.shift)?;
            }
            let start: Vec<f64> = match (stats.runs, start) {
                (0, Some(s)) if s.len() == n => s.to_vec(),
                _ => (0..n).map(|_| rng.next()).collect(),
            };
            stats.runs += 1;
            let run = {
                let pole_ref = &pole;
                let problem_ref = &problem;
                let this = &mut *self;
                lanczos::largest(
                    |v, w| this.apply(problem_ref, pole_ref, v, w),
                    &problem.mass,
                    wanted_now,
                    &start,
                    &locked,
                    free,
                    settings,
                    rng.0,
                )
            };
            let pairs = match run {
                Ok(p) => p,
                Err(e) => {
                    return Err(StabilityError::NoConvergence {
                        converged: e.converged,
                        wanted: wanted_now,
                        restarts: e.restarts,
                    })
                }
            };
            stats.applications += pairs.applications;
            stats.restarts += pairs.restarts;
            for (theta, y) in pairs.values.into_iter().zip(pairs.vectors) {
                let lambda = pole.shift + 1.0 / theta;
                // Weinstein: an exact eigenvalue lies within the residual of λ.
                let residual = self.residual(&problem, lambda, &y);
                let bound = self.settings.max_relative_residual * lambda.abs().max(unit);
                if residual.is_nan() || residual > bound {
                    return Err(StabilityError::Inaccurate {
                        eigenvalue: lambda / unit,
                        residual: residual / unit,
                    });
                }
                found.push((lambda, y));
            }
            found.sort_by(|a, b| a.0.total_cmp(&b.0));
            // Certificate: τ just above the k-th eigenvalue (by more than its error).
            let lambda_k = found[k.min(found.len()) - 1].0;
            let residual_k = self.residual(&problem, lambda_k, &found[k.min(found.len()) - 1].1);
            let gap = (1e-6 * lambda_k.abs().max(unit)).max(100.0 * residual_k);
            let upper = self.factor_near(&problem, lambda_k + gap)?;
            pole_active = false;
            let found_below = found.iter().filter(|p| p.0 < upper.shift).count();
            if upper.below == found_below && found.len() >= k {
                let certificate = Certificate {
                    pole: pole.shift / unit,
                    below_pole: pole.below,
                    upper: upper.shift / unit,
                    below_upper: upper.below,
                };
                found.truncate(k);
                let residuals = found
                    .iter()
                    .map(|(l, y)| self.residual(&problem, *l, y) / unit)
                    .collect();
                stats.factorizations = self.factorizations;
                stats.assembly_s = assembly_s;
                stats.wall_s = t0.elapsed().as_secs_f64();
                return Ok(Spectrum {
                    eigenvalues: found.iter().map(|p| p.0 / unit).collect(),
                    vectors: found
                        .iter()
                        .map(|p| self.space.extend(&problem.normals, &p.1))
                        .collect(),
                    residuals,
                    shift: requested / unit,
                    n_below_shift,
                    certificate,
                    rigid_modes: problem.rigid_modes,
                    dimension: n,
                    constraints: problem.constraints.len(),
                    stats,
                });
            }
            if upper.below < found_below {
                return Err(StabilityError::Certificate {
                    shift: upper.shift / unit,
                    counted: upper.below,
                    found: found_below,
                    runs: stats.runs,
                });
            }
            mismatch = (upper.shift, upper.below, found_below);
            // Eigenvalues below τ that the Krylov space did not contain (a cluster
            // partner orthogonal to the start vector): look for them, locked to the
            // ones found.
            wanted = (upper.below - found_below).max(k.saturating_sub(found.len()));
        }
    }
}

/// Gram–Schmidt (twice) in the M inner product; drops vectors that are dependent
/// on the previous ones to 1e-8 relative.
fn m_orthonormal(mass: &[f64], vectors: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for mut v in vectors {
        let original = lanczos::m_dot(mass, &v, &v).sqrt();
        for _ in 0..2 {
            for u in &out {
                let c = lanczos::m_dot(mass, u, &v);
                v.iter_mut().zip(u).for_each(|(a, b)| *a -= c * b);
            }
        }
        let norm = lanczos::m_dot(mass, &v, &v).sqrt();
        if norm > 1e-8 * original {
            v.iter_mut().for_each(|a| *a /= norm);
            out.push(v);
        }
    }
    out
}
