//! Newton's method for constrained equilibria of a vesicle.
//!
//! Unknowns: the control points X, the tension γ and the pressure P. The
//! Lagrangian `L = E_bend + E_strain + γ (A_f − A_f0) − P (V − V0)` is stationary at
//! an equilibrium:
//!
//! ```text
//! r(X, γ, P) = ∇E + γ ∇A_f − P ∇V = 0,    A_f(X) = A_f0,    V(X) = V0.
//! ```
//!
//! Each iteration solves the KKT system with λ = (γ, −P) and C = (∇A_f; ∇V):
//!
//! ```text
//! [K + δM  Cᵀ] [δX]   [−r]        K = ∇²E + γ ∇²A_f − P ∇²V + ∇²S
//! [C       0 ] [δλ] = [−c],       c = (A_f − A_f0, V − V0)
//! ```
//!
//! by one LDLᵀ factorization of K + δM and three solves: y = −K⁻¹r, Z = K⁻¹Cᵀ,
//! S = C Z (2×2), δλ = S⁻¹(C y + c), δX = y − Z δλ (the Schur complement; the
//! bordered matrix itself is never factored). The inertia of the Hessian reduced to
//! the constraint manifold follows from Haynsworth's formula for the KKT matrix:
//! `n_neg = n_neg(K) + n_neg(−S) − 2 = n_neg(K) + n_pos(S) − 2`.
//!
//! # Tangential stabilization
//!
//! The fluid has no in-plane stiffness: tangential motions of its control points are
//! zero modes of the continuum and near-zero modes, of either sign, of the discrete
//! Hessian (at an ellipsoidal start the tangential eigenvalues reach −1e-2 of the mean
//! diagonal; see validation/RESULTS.md). Full tangential equilibrium is a mesh-
//! optimization problem that Newton cannot resolve robustly, and its answer is a
//! discretization artefact. We therefore use the A-stabilization of Sauer et al.
//! (2017), in the proximal form of Ma & Klug (2008): a tangential penalty relative to
//! an anchor state X^a (the start of the solve),
//!
//! ```text
//! S(X) = ½ Σ_i μ m_i |P_i (X_i − X^a_i)|²,   P_i = I − n_i n_iᵀ   (n_i at X^a),
//! ```
//!
//! on the vertices that carry no solid element (the solid has real in-plane
//! stiffness), with m_i the lumped area and μ = θ d̄/m̄ relative to the mean Hessian
//! diagonal d̄. Newton solves ∇(L + S) = 0 exactly, so it converges quadratically,
//! and since P_i n_i = 0 the *normal* force balance n_i·r_i = 0 of the physical
//! problem holds exactly at the reported state; only the tangential force of the
//! fluid is balanced by the stabilization (reported as `tangential_residual`, with the
//! stabilization energy S). The solve is then repeated with the anchor moved to the
//! converged state and θ divided by 10 ("iterated until it vanishes"), down to
//! `min_tangential_stiffness` or until the tangential residual is below the tolerance.
//! S also removes the six rigid-body modes (a rigid motion has a tangential part at
//! some vertex), so no vertex is pinned and nothing is biased by pinning.
//!
//! # Globalization ([`Mode::Minimize`], the default)
//!
//! The flat-cap start of a composite vesicle has a crease at the rim (bending forces
//! of the order of the whole residual) and a stiff solid (Y = β/(t̄R)², 1e4 at
//! t̄ = 1e-2): the full Newton step leaves the region where the quadratic model
//! holds, and with the old merit, the squared residual norm, the line search
//! stagnated at α ≈ 1e-2..1e-3 with the relative residual at 0.7 (the residual of a
//! non-convex problem has valleys that are not equilibria, and a Newton direction
//! built on an indefinite K need not decrease it). Equilibria we want are constrained
//! *minima* of E + S, so the iteration is globalized on the energy:
//!
//! 1. *Inertia control.* The unshifted K is factored first; its inertia gives the
//!    state's stability `n_neg` (the value reported at convergence). If the reduced
//!    Hessian is not positive definite (`n_neg > 0`, or a zero pivot), the step is
//!    computed with K + δM, M the lumped-area mass (m_i/m̄ on each vertex's 3×3
//!    diagonal block) and δ (relative to d̄) raised tenfold from `min_shift` — or from
//!    a quarter of the previous iteration's δ — until `n_neg(K + δM) + n_pos(S) − 2 =
//!    0` (the inertia-controlling strategy of IPOPT, equivalently a Levenberg–
//!    Marquardt trust region in the M-norm: a large δ gives a short gradient-like
//!    step). The step is then a descent direction on the constraint manifold even
//!    from an unstable state, so the iteration descends along negative curvature
//!    towards a stable state instead of being attracted by a saddle.
//! 2. *Augmented-Lagrangian merit* with the updated multipliers λ⁺ = λ + δλ:
//!    `φ(X) = E + S + γ⁺ c_A − P⁺ c_V + (ρ/2)(ĉ_A² + ĉ_V²)`, ĉ = c/target. From the
//!    KKT rows, `φ'(0) = −δXᵀ(K + δM)δX − ρ(ĉ_A² + ĉ_V²)` with
//!    `δXᵀ(K + δM)δX = δX·(−r) + c·δλ`; ρ (never decreased within a solve) is raised
//!    to `−2 δXᵀ(K + δM)δX / |ĉ|²` when that curvature is negative (possible off the
//!    manifold), so φ'(0) < 0 always. Backtracking (halving from the `max_step`
//!    cap, Armijo constant 1e-4) accepts the first trial that decreases φ enough.
//!    Near the solution the decrease of φ (∝ r²) drowns in the round-off of E, so a
//!    trial is also accepted when no shift was needed (the reduced Hessian is positive
//!    definite, the unmodified Newton step) and it decreases the residual merit
//!    `(‖r + ∇S‖/s₀)² + ĉ_A² + ĉ_V²` (s₀ the force scale below, fixed at the iterate).
//!    Full steps are then taken and convergence is quadratic.
//! 3. *Saddle escape on the stabilized Hessian* (off by default, `max_escapes` = 0).
//!    Newton can land on a saddle (zero gradient, `n_neg > 0`). Then the direction
//!    of most negative curvature on the constraint manifold is estimated by inverse
//!    iteration with K + δM (δ from step 1, so the iterates converge to the lowest
//!    mode of the pencil (K, M)), projected on C v = 0 by the same Schur complement;
//!    if its Rayleigh quotient vᵀKv is negative the state is moved along ±v by the
//!    line search of step 4 and Newton resumes, at most `max_escapes` times per
//!    anchored solve. It sees only what the stabilized count sees on the first level
//!    (below), and the descent that follows keeps the anchor of the start: from the
//!    fluid oblate at v̄ = 0.9 (level 3, aspect-0.6 start) it escaped at iteration 6
//!    and then did not converge in 300 iterations (relative residual 0.4–0.99, shifts
//!    up to 1e3 d̄: the tangential penalty anchored at the oblate resists the whole
//!    change of shape); re-anchoring it at the escaped state converged but left the
//!    θ = 1e-4 level failing. Step 4 replaces it.
//! 4. *Physical saddle escape.* After the anchored levels converge (below), the
//!    physical count n_neg of [`crate::stability`] decides: if n_neg > 0, the lowest
//!    min(n_neg, 2) eigenpairs of [`Stability::lowest`] (normal displacement on fluid
//!    vertices, full on solid ones, as control-point displacements, M-orthonormal;
//!    the curvature of the Lagrangian along u is uᵀ∇²L u = λ) are the descent
//!    directions. The line search (one piece of code with step 3, `descend`)
//!    tries ±εu for each, the largest control-point
//!    displacement starting at `escape_length` (0.02) R and halving (ten times);
//!    each trial is put back on A_f = A_f0, V = V0 by Gauss–Newton along the
//!    constraint gradients, and the first length at which some trial lowers the
//!    Lagrangian (no stabilization: the physical one, with the saddle's multipliers,
//!    = E on the constraints) by a tenth of its model ½ε²λ is taken, the trial of
//!    lowest energy among the ± signs and the directions. For an O(2)-symmetric
//!    saddle the two vectors are an (almost) degenerate pair and any combination
//!    descends equally to second order; we take the better of the two returned
//!    eigenvectors (the mesh's own splitting of the pair picks the orientation), not
//!    a combination. From there the full θ schedule runs again with a fresh anchor at
//!    the escaped state (so the penalty does not resist the descent and sees the mode:
//!    the stabilized count is ≥ 1 there), and the loop repeats at most
//!    `max_physical_escapes` (3) times. A new equilibrium whose E is not below the
//!    saddle's, a line search that finds no descent, or a failed solve stop it
//!    (`escape_failure`); the state is then returned as the converged equilibrium it
//!    is, with `n_neg > 0`, as also when the budget runs out.
//!    Measured on icosphere level 3 (2 shared cores):
//!    - fluid oblate, v̄ = 0.9, aspect-0.6 start (`vesicle solve --mesh
//!      meshes/icosphere-3.off --init oblate --vbar 0.9`): the levels converge in 58
//!      iterations to the oblate saddle (Ē = 1.217892, n_neg = 2, λ̄ ≈ −4.6
//!      twice); one physical escape (0.02 R); the new solve takes 85 iterations
//!      (4 levels) to a stable prolate, Ē = 1.189810, n_neg = 0, lowest λ̄ 12.25,
//!      12.43; 137 iterations, 13 s. (From the prolate start: Ē = 1.189657.)
//!    - composite Φ = 0.15, t̄ = 1e-2, β = 1, v̄ = 0.95 from the flat cap (`vesicle
//!      solve --scene meshes/scenes/composite.toml`): the levels converge in 31
//!      iterations to the axisymmetric saddle, Ē = 1.121742, n_neg = 2 (λ̄ = −6.5
//!      twice, m = 2); one physical escape; the new solve's first three levels take
//!      47 iterations to Ē = 1.111586, n_neg = 0 (lowest λ̄ 3.89, 6.02), its θ = 1e-4
//!      level does not converge in 300 plain-Newton iterations (the fluid's
//!      tangential rebalancing; residual stuck at 7e-3), so the θ = 1e-3 equilibrium
//!      is returned (`smaller_theta_failure`); 373 iterations, 47–67 s. The state
//!      is quasi-prolate (gyration eigenvalues 0.233, 0.266, 0.498 R² against the
//!      saddle's oblate 0.204, 0.388, 0.388) with the solid bent mostly about one
//!      direction, a roll: area-mean principal curvatures 1.16/R and 0.24/R,
//!      anisotropy ⟨H² − K⟩/⟨H²⟩ = 0.43 against the saddle's 0.26 (tests/escape.rs;
//!      validation/figures/composite-escape-roll-{iso,z}.png).
//!
//! Only the first stabilization level is globalized by steps 1–3; the re-anchored
//! levels start converged and only rebalance the fluid's tangential forces, by plain
//! Newton (as in [`Mode::Stationary`]). Minimizing there would follow the negative
//! modes that appear as θ drops (measured on the composite flat-cap equilibrium at
//! Φ = 0.15, t̄ = 1e-2: a degenerate pair, hidden by the θ = 0.1 penalty anchored at
//! the flat cap, present from θ = 1e-2 down to 1e-4) into a descent longer than one
//! anchored solve allows; step 4 takes that descent instead, after the levels, with
//! a fresh anchor.
//!
//! [`Mode::Stationary`] keeps plain Newton on the residual merit (no shift, no
//! escape): it converges to the nearest equilibrium of any stability, as needed to
//! follow unstable branches by continuation.
//!
//! # Exact restarts
//!
//! A converged state balances the fluid's tangential forces with the stabilization of
//! its final level, whose anchor is the previous level's state. Solved again with a
//! fresh anchor at itself, its residual is that tangential force (6e-5 relative on a
//! level-3 prolate at v̄ = 0.9), and the re-run levels move the mesh tangentially and
//! change the discrete energy in the 6th digit. Every [`Equilibrium`] therefore
//! carries its final [`Anchor`] (anchor points, θ and d̄), and
//! [`NewtonSolver::restart`] rebuilds exactly that stabilization: a stored state is
//! then its own solution (0 iterations, the same bits). The restored level is solved
//! in [`Mode::Stationary`], as the re-anchored levels are, so a stored saddle is not
//! escaped from (nor by step 4: continuation must be able to follow unstable branches).
//!
//! # Reported stability
//!
//! The counts above are of the *stabilized* K + δM: they steer the iteration, but
//! they include the fluid's tangential near-zero modes of either sign, so they are
//! not the state's stability (a fluid oblate at v̄ = 0.9 on icosphere level 3 shows
//! 13 where it has 2 physical unstable modes). The `n_neg` of a returned
//! [`Equilibrium`] is therefore recounted on the physical Hessian restricted to
//! normal displacements of the fluid with the rigid motions deflated
//! ([`crate::stability`]: one assembly and one factorization per solve); the
//! stabilized count stays available as `stabilized_n_neg` (that of the last factored
//! iterate: a converged iterate takes no step and is not factored again, unless a
//! saddle escape of step 3 may start there).
//!
//! Large changes of the targets A_f0, V0 are driven by [`NewtonSolver::solve_to`]
//! (see [`super::drive`]).
//!
//! Convergence: the relative residual of the stabilized system ρ_r = max(‖r + ∇S‖ /
//! (‖∇E‖ + |γ|‖∇A_f‖ + |P|‖∇V‖), |A_f − A_f0|/A_f0, |V − V0|/V0) below `tolerance`.
//! A solve that does not reach it returns a [`Failure`] (the typed reason and the
//! whole residual history), never the last iterate.
//!
//! The round-off floor: a thin solid's membrane forces are Y(g − G)/2 summed over
//! elements with Y R²/B_f up to 1e10, so their cancellation leaves a relative residual
//! that no step can lower, and that grows as t̄ falls and the mesh refines (measured:
//! 1.1e-10 at t̄ = 1e-3 on level 4, 2e-9 at t̄ = 3e-4 on level 4, 2e-8 on level 5).
//! With the tolerance just below it a solve used to spend its whole iteration budget
//! there or fail its line search. A state is therefore also converged when its
//! residual lies within [`FLOOR_BAND`] of the tolerance and either the last three
//! iterates (full steps) no longer halve it, or no unshifted Newton step lowers the
//! merit at all; its `last.residual` says how far it got.

use super::linear::{FactorError, Inertia, LinearSolverStats, SymmetricFactor};
use crate::assembly::Assembly;
use crate::energy::Order;
use crate::model::{Energies, Vesicle};
use crate::random::SplitMix;
use crate::stability::{Stability, StabilityError};
use nalgebra::Vector3;
use std::time::Instant;

/// The constraint targets A_f0 and V0.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Targets {
    pub fluid_area: f64,
    pub volume: f64,
}

/// A point of the constrained problem.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    pub x: Vec<Vector3<f64>>,
    /// γ (unreduced).
    pub tension: f64,
    /// P (unreduced).
    pub pressure: f64,
}

/// What the iteration looks for (module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Mode {
    /// A stable equilibrium: inertia control, energy merit, saddle escape.
    Minimize,
    /// The nearest equilibrium of any stability: plain Newton on the residual.
    Stationary,
}

/// How far above the tolerance a residual may stagnate and still count as converged
/// (the round-off floor, module doc).
pub const FLOOR_BAND: f64 = 10.0;

/// Tunables of the Newton iteration.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct NewtonSettings {
    /// Relative residual at which an iteration stops.
    pub tolerance: f64,
    /// Newton iterations allowed per stabilization level.
    pub max_iterations: usize,
    /// θ of the first solve (tangential stiffness relative to the mean diagonal).
    pub tangential_stiffness: f64,
    /// Smallest θ of the re-anchored solves.
    pub min_tangential_stiffness: f64,
    /// Largest control-point displacement of one iteration, relative to R.
    pub max_step: f64,
    pub mode: Mode,
    /// First inertia shift δ tried (relative to the mean diagonal d̄).
    pub min_shift: f64,
    /// Largest inertia shift before the solve gives up.
    pub max_shift: f64,
    /// Escapes along negative curvature of the stabilized Hessian allowed per anchored
    /// solve (module doc, step 3; off by default: step 4 does it better).
    pub max_escapes: usize,
    /// Escapes along the physical unstable modes allowed per solve in
    /// [`Mode::Minimize`], each followed by a full solve (module doc, step 4).
    pub max_physical_escapes: usize,
    /// First trial displacement of an escape: its largest control-point
    /// displacement, relative to R (halved until the Lagrangian decreases).
    pub escape_length: f64,
    /// Relative residual below which a state with `n_neg > 0` is treated as a saddle
    /// to escape from.
    pub escape_residual: f64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tolerance: 1e-10,
            max_iterations: 300,
            tangential_stiffness: 1e-1,
            min_tangential_stiffness: 1e-4,
            max_step: 0.05,
            mode: Mode::Minimize,
            min_shift: 1e-8,
            max_shift: 1e6,
            max_escapes: 0,
            max_physical_escapes: 3,
            escape_length: 0.02,
            escape_residual: 1e-6,
        }
    }
}

/// One Newton iteration, for the residual history.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Iteration {
    /// Relative residual ρ of the stabilized system at the start of the iteration.
    pub residual: f64,
    /// Physical force residual ‖r‖ (without stabilization), relative.
    pub force_residual: f64,
    /// Normal part of the physical force residual (all vertices), relative.
    pub normal_residual: f64,
    /// Tangential physical force on stabilized (fluid) vertices, relative.
    pub tangential_residual: f64,
    pub area_residual: f64,
    pub volume_residual: f64,
    /// Accepted step length (1 = full Newton step; 0 on the last record of a solve;
    /// for an escape, the displacement along the negative-curvature mode relative to R).
    pub step_length: f64,
    /// θ of the stabilization.
    pub tangential_stiffness: f64,
    /// Negative pivots of the factored (stabilized, unshifted) Hessian.
    pub hessian_negative: usize,
    /// Negative eigenvalues of the unshifted Hessian reduced to the constraints.
    pub reduced_negative: usize,
    /// Inertia shift δ/d̄ used for the step (0: plain Newton).
    pub shift: f64,
    /// The step was a saddle escape along negative curvature.
    pub escape: bool,
}

/// Wall time spent in each part of the solve.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub assembly_s: f64,
    pub factorization_s: f64,
    pub solve_s: f64,
    pub total_s: f64,
}

/// The stabilization of an equilibrium's final level (module doc, exact restarts).
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    /// The anchor's control points X^a.
    pub x: Vec<Vector3<f64>>,
    /// θ of the level.
    pub theta: f64,
    /// d̄, the mean |diagonal| of the Hessian at the anchor.
    pub mean_diagonal: f64,
}

/// A converged equilibrium with its diagnostics.
#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub state: State,
    /// The final level's stabilization, for [`NewtonSolver::restart`].
    pub anchor: Anchor,
    pub energies: Energies,
    pub history: Vec<Iteration>,
    /// Final record (residual parts at the returned state).
    pub last: Iteration,
    /// Unstable directions: eigenvalues below −ε of the physical Hessian on the
    /// constraint manifold, fluid tangential and rigid motions removed
    /// ([`Stability::count_negative`]).
    pub n_neg: usize,
    /// The same count for the stabilized Hessian (final level's θ), which includes
    /// tangential near-zero modes (module doc); a diagnostic.
    pub stabilized_n_neg: usize,
    /// S at the returned state (unreduced).
    pub stabilization_energy: f64,
    /// Number of anchored solves (stabilization levels) of the final solve.
    pub anchor_levels: usize,
    /// Intermediate target steps of [`NewtonSolver::solve_to`] (0 for a direct solve).
    pub ramp_steps: usize,
    /// Saddle escapes on the stabilized Hessian taken by the final solve (module doc,
    /// step 3).
    pub escapes: usize,
    /// Escapes along physical unstable modes, each followed by a new solve (module
    /// doc, step 4); the solves before the last one are in `history`.
    pub physical_escapes: usize,
    /// Why the physical escape stopped with `n_neg > 0` before its budget, if it did
    /// (the returned state is then the unstable equilibrium it started from).
    pub escape_failure: Option<SolveError>,
    /// Why a re-anchored solve at a smaller θ failed, if it did: the returned state is
    /// then the converged equilibrium of the previous level (larger θ, as in `last`).
    pub smaller_theta_failure: Option<SolveError>,
    pub timings: Timings,
}

impl Equilibrium {
    pub fn stable(&self) -> bool {
        self.n_neg == 0
    }
    /// Newton steps taken (records with a step).
    pub fn iterations(&self) -> usize {
        self.history.iter().filter(|h| h.step_length > 0.0).count()
    }
}

/// Why a solve did not converge. Never a silently returned non-solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    #[error("factorization failed at Newton iteration {iteration}: {source}")]
    Factor {
        iteration: usize,
        source: FactorError,
    },
    #[error("line search failed at Newton iteration {iteration} (relative residual {residual:e}): no step along the Newton direction decreases the merit")]
    LineSearch { iteration: usize, residual: f64 },
    #[error("no convergence in {iterations} Newton iterations (relative residual {residual:e}, tolerance {tolerance:e})")]
    MaxIterations {
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
    #[error("inertia control failed at Newton iteration {iteration} (relative residual {residual:e}): the Hessian shifted by {shift:e} d̄ M is still not positive definite on the constraint manifold")]
    InertiaCorrection {
        iteration: usize,
        residual: f64,
        shift: f64,
    },
    #[error("the initial state is degenerate (non-finite energy or residual)")]
    DegenerateStart,
    #[error("the surface degenerated (non-finite energy) at Newton iteration {iteration} (relative residual {residual:e})")]
    Degenerate { iteration: usize, residual: f64 },
    #[error("the constraint gradients are linearly dependent (singular Schur complement) at iteration {iteration}")]
    SingularConstraints { iteration: usize },
    #[error("stability analysis of the converged state failed: {0}")]
    Stability(StabilityError),
    #[error("no displacement along the {n_neg} unstable modes lowers the energy at a constraint-restored state")]
    NoDescent { n_neg: usize },
    #[error("the solve after a saddle escape ended at Ē = {after} (reduced), not below the saddle's {before}")]
    NoLowerEquilibrium { before: f64, after: f64 },
}

/// A failed solve: the reason, where it happened, and the residual history up to it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{stage}: {error}")]
pub struct Failure {
    pub error: SolveError,
    /// Which solve failed ("solve", or the ramp step of [`NewtonSolver::solve_to`]).
    pub stage: String,
    pub history: Vec<Iteration>,
}

/// Residual parts at one state, for the two merits of the module doc. The residual
/// merit keeps the force scale s₀ of the iterate that computed the step (a scale
/// that moved with the trial would make it non-smooth).
#[derive(Clone, Copy, Debug)]
struct Merit {
    force: f64,
    scale: f64,
    /// (A_f − A_f0)/A_f0, signed.
    area: f64,
    /// (V − V0)/V0, signed.
    volume: f64,
    /// E + S.
    energy: f64,
}

impl Merit {
    fn residual(&self, scale: f64) -> f64 {
        (self.force / scale).powi(2) + self.area.powi(2) + self.volume.powi(2)
    }
    fn violation(&self) -> f64 {
        self.area.powi(2) + self.volume.powi(2)
    }
    /// The augmented Lagrangian φ with multipliers (γ, P) and penalty ρ.
    fn lagrangian(&self, targets: &Targets, tension: f64, pressure: f64, rho: f64) -> f64 {
        self.energy + tension * self.area * targets.fluid_area
            - pressure * self.volume * targets.volume
            + 0.5 * rho * self.violation()
    }
}

/// The tangential stabilization S of the module doc, fixed during one anchored solve.
struct Stabilization {
    anchor: Vec<Vector3<f64>>,
    normals: Vec<Vector3<f64>>,
    /// μ m_i on fluid vertices, 0 on vertices of solid elements.
    weight: Vec<f64>,
    /// m_i/m̄ on all vertices: the mass M of the inertia shift.
    mass: Vec<f64>,
    /// d̄, the mean |diagonal| of the Hessian at the anchor: the unit of δ.
    mean_diag: f64,
    theta: f64,
}

impl Stabilization {
    fn force(&self, v: usize, x: &Vector3<f64>) -> Vector3<f64> {
        let d = x - self.anchor[v];
        let n = self.normals[v];
        self.weight[v] * (d - n * n.dot(&d))
    }
    fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        (0..x.len())
            .map(|v| {
                let d = x[v] - self.anchor[v];
                let n = self.normals[v];
                0.5 * self.weight[v] * (d - n * n.dot(&d)).norm_squared()
            })
            .sum()
    }
}

/// A direction of negative curvature at a converged state, for [`NewtonSolver::descend`].
struct Descent {
    /// Displacement per control point.
    direction: Vec<Vector3<f64>>,
    /// dᵀ K d < 0, the second-order change of the Lagrangian along d (K the Hessian
    /// the direction was found on).
    curvature: f64,
}

/// A factorization of K + δM with its Schur complement (module doc).
#[derive(Clone, Copy, Debug)]
struct Factored {
    inertia: Inertia,
    /// S = C (K + δM)⁻¹ Cᵀ.
    schur: [[f64; 2]; 2],
    /// C y with y = −(K + δM)⁻¹ (r + ∇S).
    cy: [f64; 2],
    /// n_neg(K + δM) + n_pos(S) − 2.
    reduced_negative: usize,
}

/// The Newton solver of one vesicle: factorization and buffers reused across solves.
pub struct NewtonSolver<'a> {
    pub(super) vesicle: &'a Vesicle,
    pub settings: NewtonSettings,
    factor: SymmetricFactor,
    ws: Assembly,
    trial: Assembly,
    /// Value positions of each vertex's diagonal block, (r, c) for r ≤ c.
    diagonal_blocks: Vec<[usize; 6]>,
    /// Vertices that carry no solid element (stabilized).
    fluid_vertex: Vec<bool>,
    /// ∇²L + ∇²S (upper CSC values) at the current iterate.
    hessian: Vec<f64>,
    /// The same plus the inertia shift δM.
    shifted: Vec<f64>,
    rhs: Vec<f64>,
    solution: Vec<f64>,
    coefficients: Vec<f64>,
    zeros: Vec<f64>,
    /// Residual history of the last solve, kept also when it fails.
    pub(super) last_history: Vec<Iteration>,
    /// The physical stability count of returned equilibria.
    stability: Stability<'a>,
}

const BLOCK_UPPER: [(usize, usize); 6] = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)];
/// Slots of BLOCK_UPPER on the diagonal.
const BLOCK_DIAGONAL: [usize; 3] = [0, 2, 5];

impl<'a> NewtonSolver<'a> {
    /// The physical stability analysis of this solver's vesicle (shared: one
    /// symbolic analysis per mesh).
    pub(crate) fn stability_mut(&mut self) -> &mut Stability<'a> {
        &mut self.stability
    }

    /// The same, shared (a clone is a new workspace on the same symbolic analysis).
    pub fn stability(&self) -> &Stability<'a> {
        &self.stability
    }

    pub fn new(vesicle: &'a Vesicle, settings: NewtonSettings) -> Result<Self, FactorError> {
        let pattern = vesicle.assembler.pattern();
        let factor = SymmetricFactor::new(pattern)?;
        let nv = vesicle.n_vertices();
        let diagonal_blocks = (0..nv as u32)
            .map(|v| {
                let k = pattern.block_index(v, v);
                BLOCK_UPPER.map(|(r, c)| pattern.position(k, v, r, c))
            })
            .collect();
        let fluid_vertex = vesicle.fluid_vertices();
        let nt = vesicle.terms.len();
        Ok(NewtonSolver {
            vesicle,
            settings,
            factor,
            ws: vesicle.workspace(),
            trial: vesicle.workspace(),
            diagonal_blocks,
            fluid_vertex,
            hessian: vec![0.0; pattern.nnz()],
            shifted: vec![0.0; pattern.nnz()],
            rhs: vec![0.0; 9 * nv],
            solution: vec![0.0; 9 * nv],
            coefficients: vec![0.0; nt],
            zeros: vec![0.0; nt],
            last_history: Vec::new(),
            stability: Stability::new(vesicle)?,
        })
    }

    /// The vesicle this solver solves.
    pub fn vesicle(&self) -> &'a Vesicle {
        self.vesicle
    }

    /// The factor of the stabilized Hessian K (Newton, the continuation corrector)
    /// and that of the stability analysis' reduced Hessian: ordering, fill, numeric
    /// factorizations so far.
    pub fn linear_solver(&self) -> (LinearSolverStats, LinearSolverStats) {
        (self.factor.stats(), self.stability.linear_solver())
    }

    /// The residual history of the last solve (also after a failure).
    pub fn last_history(&self) -> &[Iteration] {
        &self.last_history
    }

    /// Multipliers minimizing ‖∇E + γ∇A_f − P∇V‖ at x (a consistent start).
    pub fn least_squares_multipliers(&mut self, x: &[Vector3<f64>]) -> (f64, f64) {
        self.vesicle
            .assemble(x, &self.zeros, Order::Gradient, &mut self.ws);
        let i = self.vesicle.index;
        let n = 3 * x.len();
        let ge: Vec<f64> = (0..n)
            .map(|k| energy_gradient(self.vesicle, &self.ws, k))
            .collect();
        let (ga, gv) = (
            &self.ws.gradients[i.fluid_area],
            &self.ws.gradients[i.volume],
        );
        let (aa, av, vv) = (dot(ga, ga), dot(ga, gv), dot(gv, gv));
        let (ea, ev) = (dot(&ge, ga), dot(&ge, gv));
        let det = aa * vv - av * av;
        if det.abs().partial_cmp(&1e-300) != Some(std::cmp::Ordering::Greater) {
            return (0.0, 0.0);
        }
        // Normal equations of min |ge + γ ga − P gv|²: [aa −av; −av vv] [γ; P] = [−ea; ev].
        ((-ea * vv - av * ev) / det, (aa * ev + av * ea) / det)
    }

    /// The state `x` with least-squares multipliers (the usual start of a solve).
    pub fn start_at(&mut self, x: &[Vector3<f64>]) -> State {
        let (tension, pressure) = self.least_squares_multipliers(x);
        State {
            x: x.to_vec(),
            tension,
            pressure,
        }
    }

    /// The stabilization anchored at x, with d̄ from the Hessian assembled there.
    fn stabilization(&self, x: &[Vector3<f64>], theta: f64) -> Stabilization {
        let nv = x.len();
        let mean_diag = (0..nv)
            .map(|v| {
                let b = &self.diagonal_blocks[v];
                BLOCK_DIAGONAL
                    .iter()
                    .map(|&s| self.ws.hessian[b[s]].abs())
                    .sum::<f64>()
            })
            .sum::<f64>()
            / (3 * nv) as f64;
        self.stabilization_with(x, theta, mean_diag)
    }

    /// The stabilization anchored at x with a given d̄ (also a restored [`Anchor`]).
    fn stabilization_with(&self, x: &[Vector3<f64>], theta: f64, mean_diag: f64) -> Stabilization {
        let nv = x.len();
        let area = lumped_areas(self.vesicle, x);
        let mean_area = area.iter().sum::<f64>() / nv as f64;
        let mu = theta * mean_diag / mean_area;
        Stabilization {
            anchor: x.to_vec(),
            normals: limit_normals(self.vesicle, x),
            weight: (0..nv)
                .map(|v| {
                    if self.fluid_vertex[v] {
                        mu * area[v]
                    } else {
                        0.0
                    }
                })
                .collect(),
            mass: area.iter().map(|a| a / mean_area).collect(),
            mean_diag,
            theta,
        }
    }

    fn coefficients_for(&mut self, tension: f64, pressure: f64) {
        self.vesicle
            .lagrangian_coefficients(tension, pressure, &mut self.coefficients);
    }

    /// Residual parts at `state` from the gradients in `ws` (or `trial`); fills
    /// `rhs[..n]` with −(r + ∇S) when `fill` is set.
    fn residual(
        &mut self,
        use_trial: bool,
        state: &State,
        targets: &Targets,
        stab: &Stabilization,
        fill: bool,
    ) -> (Iteration, Merit) {
        let ws = if use_trial { &self.trial } else { &self.ws };
        let i = self.vesicle.index;
        let (ga, gv) = (&ws.gradients[i.fluid_area], &ws.gradients[i.volume]);
        let (mut ge2, mut ga2, mut gv2) = (0.0, 0.0, 0.0);
        let (mut total2, mut phys2, mut normal2, mut tang2) = (0.0, 0.0, 0.0, 0.0);
        for v in 0..state.x.len() {
            let mut r = Vector3::zeros();
            for c in 0..3 {
                let k = 3 * v + c;
                let ge = energy_gradient(self.vesicle, ws, k);
                ge2 += ge * ge;
                ga2 += ga[k] * ga[k];
                gv2 += gv[k] * gv[k];
                r[c] = ge + state.tension * ga[k] - state.pressure * gv[k];
            }
            let n = stab.normals[v];
            let rn = r.dot(&n);
            phys2 += r.norm_squared();
            normal2 += rn * rn;
            if stab.weight[v] > 0.0 {
                tang2 += r.norm_squared() - rn * rn;
            }
            let total = r + stab.force(v, &state.x[v]);
            total2 += total.norm_squared();
            if fill {
                for c in 0..3 {
                    self.rhs[3 * v + c] = -total[c];
                }
            }
        }
        let scale =
            (ge2.sqrt() + state.tension.abs() * ga2.sqrt() + state.pressure.abs() * gv2.sqrt())
                .max(f64::MIN_POSITIVE);
        let e = self.vesicle.energies_from(ws);
        let area = (e.fluid_area - targets.fluid_area) / targets.fluid_area;
        let volume = (e.volume - targets.volume) / targets.volume;
        let merit = Merit {
            force: total2.sqrt(),
            scale,
            area,
            volume,
            energy: e.bending + e.strain + stab.energy(&state.x),
        };
        let record = Iteration {
            residual: (total2.sqrt() / scale).max(area.abs()).max(volume.abs()),
            force_residual: phys2.sqrt() / scale,
            normal_residual: normal2.sqrt() / scale,
            tangential_residual: tang2.max(0.0).sqrt() / scale,
            area_residual: area.abs(),
            volume_residual: volume.abs(),
            step_length: 0.0,
            tangential_stiffness: stab.theta,
            hessian_negative: 0,
            reduced_negative: 0,
            shift: 0.0,
            escape: false,
        };
        (record, merit)
    }

    /// Equilibrium from `start` with the given targets: anchored Newton solves with
    /// decreasing tangential stiffness (see the module doc).
    pub fn solve(&mut self, start: State, targets: Targets) -> Result<Equilibrium, Failure> {
        let t_total = Instant::now();
        let mut history = Vec::new();
        let mut timings = Timings::default();
        let result = self.levels(start, targets, None, &mut history, &mut timings);
        timings.total_s = t_total.elapsed().as_secs_f64();
        self.finish(result, history, timings, "solve")
    }

    /// [`NewtonSolver::solve`] from a stored equilibrium with its final stabilization
    /// restored (module doc, exact restarts): with the targets it was solved for, it
    /// converges in 0 iterations to the same state.
    pub fn restart(
        &mut self,
        start: State,
        anchor: &Anchor,
        targets: Targets,
    ) -> Result<Equilibrium, Failure> {
        let t_total = Instant::now();
        let mut history = Vec::new();
        let mut timings = Timings::default();
        let result = self.levels(start, targets, Some(anchor), &mut history, &mut timings);
        timings.total_s = t_total.elapsed().as_secs_f64();
        self.finish(result, history, timings, "restart")
    }

    /// Attaches the history and timings to a result (and keeps the history).
    pub(super) fn finish(
        &mut self,
        result: Result<Equilibrium, SolveError>,
        history: Vec<Iteration>,
        timings: Timings,
        stage: &str,
    ) -> Result<Equilibrium, Failure> {
        self.last_history = history.clone();
        let result = result.and_then(|mut eq| {
            eq.n_neg = self
                .stability
                .count_negative(&eq.state)
                .map_err(SolveError::Stability)?;
            Ok(eq)
        });
        match result {
            Ok(mut eq) => {
                eq.history = history;
                eq.timings = timings;
                Ok(eq)
            }
            Err(error) => Err(Failure {
                error,
                stage: stage.to_string(),
                history,
            }),
        }
    }

    /// The anchored solves of [`Self::anchored_levels`]; in [`Mode::Minimize`] from a
    /// fresh anchor (not a restart), followed by up to `max_physical_escapes` escapes
    /// along the physical unstable modes, each with a new solve (module doc, step 4).
    pub(super) fn levels(
        &mut self,
        start: State,
        targets: Targets,
        anchor: Option<&Anchor>,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let mut eq = self.anchored_levels(start, targets, anchor, history, timings)?;
        if self.settings.mode != Mode::Minimize || anchor.is_some() {
            return Ok(eq);
        }
        let mut physical_escapes = 0;
        while physical_escapes < self.settings.max_physical_escapes {
            match self.physical_escape(&eq, &targets, history, timings) {
                Ok(None) => break,
                Ok(Some(next)) => {
                    physical_escapes += 1;
                    eq = next;
                }
                Err(e) => {
                    eq.escape_failure = Some(e);
                    break;
                }
            }
        }
        eq.physical_escapes = physical_escapes;
        Ok(eq)
    }

    /// One escape from the converged `eq` along its physical unstable modes (module
    /// doc, step 4) and the solve from there: `None` when `eq` is stable, else the new
    /// equilibrium, or why there is none below `eq`.
    fn physical_escape(
        &mut self,
        eq: &Equilibrium,
        targets: &Targets,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Option<Equilibrium>, SolveError> {
        let n_neg = self
            .stability
            .count_negative(&eq.state)
            .map_err(SolveError::Stability)?;
        if n_neg == 0 {
            return Ok(None);
        }
        let t = Instant::now();
        // The lowest two: both members of an O(2) pair (module doc, step 4).
        let spectrum = self
            .stability
            .lowest(&eq.state, n_neg.min(2), None)
            .map_err(SolveError::Stability)?;
        timings.solve_s += t.elapsed().as_secs_f64();
        let unit = self.stability.unit();
        let descents: Vec<Descent> = spectrum
            .eigenvalues
            .iter()
            .zip(spectrum.vectors)
            .filter(|(l, _)| **l < 0.0)
            .map(|(l, direction)| Descent {
                direction,
                curvature: l * unit,
            })
            .collect();
        // The physical Lagrangian: no stabilization (θ = 0).
        let physical = self.stabilization_with(&eq.state.x, 0.0, 1.0);
        let (next, length) = self
            .descend(&eq.state, targets, &physical, &descents, timings)
            .ok_or(SolveError::NoDescent { n_neg })?;
        history.push(Iteration {
            step_length: length,
            reduced_negative: n_neg,
            hessian_negative: 0,
            shift: 0.0,
            escape: true,
            ..eq.last
        });
        let after = self.anchored_levels(next, *targets, None, history, timings)?;
        let reduced = self.vesicle.reduced;
        let energy = |e: &Equilibrium| reduced.energy(e.energies.bending + e.energies.strain);
        if energy(&after) >= energy(eq) {
            return Err(SolveError::NoLowerEquilibrium {
                before: energy(eq),
                after: energy(&after),
            });
        }
        Ok(Some(after))
    }

    /// The anchored solves with θ decreasing by 10 per level (module doc), the first
    /// one with a restored `anchor` if given.
    fn anchored_levels(
        &mut self,
        start: State,
        targets: Targets,
        anchor: Option<&Anchor>,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let mut restored = anchor;
        // A restart reproduces the stored solve's final level and stops there: the
        // levels below it were tried by that solve already (a stored state whose
        // smaller θ failed would otherwise repeat the failure, 300 iterations, and no
        // longer restart in 0 iterations).
        let restarting = anchor.is_some();
        let mut theta = anchor.map_or(self.settings.tangential_stiffness, |a| a.theta);
        let mut state = start;
        let mut best: Option<Equilibrium> = None;
        let mut levels = 0;
        let mut escapes = 0;
        loop {
            // Only the first level globalizes towards a minimum; the re-anchored ones
            // start converged and only rebalance the fluid's tangential forces, by
            // plain Newton (see the module doc for why they must not minimize).
            let mode = if levels == 0 && restored.is_none() {
                self.settings.mode
            } else {
                Mode::Stationary
            };
            let level = self.anchored(
                state.clone(),
                targets,
                theta,
                mode,
                restored.take(),
                history,
                timings,
            );
            match level {
                Ok(mut eq) => {
                    levels += 1;
                    escapes += eq.escapes;
                    eq.anchor_levels = levels;
                    eq.escapes = escapes;
                    let done = eq.last.tangential_residual < self.settings.tolerance
                        || theta <= self.settings.min_tangential_stiffness * (1.0 + 1e-12);
                    state = eq.state.clone();
                    if done || restarting {
                        return Ok(eq);
                    }
                    best = Some(eq);
                    theta = (theta / 10.0).max(self.settings.min_tangential_stiffness);
                }
                // A failure at a smaller θ keeps the last converged, stabilized state,
                // saying so.
                Err(e) => {
                    return match best {
                        Some(mut eq) => {
                            eq.smaller_theta_failure = Some(e);
                            Ok(eq)
                        }
                        None => Err(e),
                    }
                }
            }
        }
    }

    /// Newton on ∇(L + S) = 0 with the anchor at `start` (or the restored `anchor`),
    /// globalized as in the module doc for [`Mode::Minimize`].
    #[allow(clippy::too_many_arguments)]
    pub(super) fn anchored(
        &mut self,
        start: State,
        targets: Targets,
        theta: f64,
        mode: Mode,
        anchor: Option<&Anchor>,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let n = 3 * start.x.len();
        let radius = self.vesicle.reduced.radius;
        let minimize = mode == Mode::Minimize;
        let mut state = start;
        let mut stab: Option<Stabilization> =
            anchor.map(|a| self.stabilization_with(&a.x, a.theta, a.mean_diagonal));
        let mut shift_memory = 0.0;
        let mut rho: f64 = 0.0;
        let mut escapes = 0;
        // (hessian_negative, reduced_negative) of the last unshifted factorization.
        let mut last_counts: Option<(usize, usize)> = None;
        for iteration in 0..=self.settings.max_iterations {
            let t = Instant::now();
            self.coefficients_for(state.tension, state.pressure);
            let coefficients = std::mem::take(&mut self.coefficients);
            self.vesicle
                .assemble(&state.x, &coefficients, Order::Hessian, &mut self.ws);
            self.coefficients = coefficients;
            timings.assembly_s += t.elapsed().as_secs_f64();
            if !self.ws.values.iter().all(|v| v.is_finite()) {
                return Err(SolveError::DegenerateStart);
            }
            let stab_now = match stab.take() {
                Some(s) => s,
                None => self.stabilization(&state.x, theta),
            };
            let (mut record, merit) = self.residual(false, &state, &targets, &stab_now, true);
            if !record.residual.is_finite() {
                return Err(SolveError::DegenerateStart);
            }
            self.stabilized_hessian(&stab_now);
            // The round-off floor (module doc): three iterates in the band that full
            // steps no longer halve are as converged as this arithmetic allows.
            let band = FLOOR_BAND * self.settings.tolerance;
            let recent = &history[history.len().saturating_sub(2)..];
            let stagnant = record.residual < band
                && recent.len() == 2
                && recent
                    .iter()
                    .all(|h| h.residual < band && h.step_length == 1.0)
                && record.residual > 0.5 * recent[0].residual.min(recent[1].residual);
            let converged = record.residual < self.settings.tolerance || stagnant;
            // A converged state takes no step, so it is not factored again: its
            // stabilized counts are those of the last factored iterate of this solve,
            // one (quadratically convergent) step before. It is factored when nothing
            // was yet, or when a saddle escape may start from it.
            let may_escape = minimize && escapes < self.settings.max_escapes;
            if let (true, false, Some((hessian_negative, reduced_negative))) =
                (converged, may_escape, last_counts)
            {
                record.hessian_negative = hessian_negative;
                record.reduced_negative = reduced_negative;
                history.push(record);
                return Ok(self.converged_equilibrium(
                    state,
                    record,
                    &stab_now,
                    reduced_negative,
                    escapes,
                ));
            }
            // The unshifted factorization first: its inertia is the state's stability.
            let mut factored = match self.factor_shifted(&stab_now, 0.0, n, timings) {
                Ok(f) => Some(f),
                Err(_) if minimize => None,
                Err(source) => return Err(SolveError::Factor { iteration, source }),
            };
            if let Some(f) = factored {
                record.hessian_negative = f.inertia.negative;
                record.reduced_negative = f.reduced_negative;
                last_counts = Some((f.inertia.negative, f.reduced_negative));
            }
            // Near a saddle (small residual, indefinite reduced Hessian) the shifted
            // steps only converge linearly to it when the gradient has no component
            // along the negative modes (as for an axisymmetric shape and its m = 2
            // modes): leave it along negative curvature.
            let near_saddle = minimize
                && record.residual < self.settings.escape_residual
                && factored.is_some_and(|f| f.reduced_negative > 0)
                && escapes < self.settings.max_escapes;
            if near_saddle {
                let escaped = self
                    .stabilized_descent(&stab_now, n, timings)
                    .and_then(|d| self.descend(&state, &targets, &stab_now, &[d], timings));
                if let Some((next, length)) = escaped {
                    history.push(Iteration {
                        step_length: length,
                        escape: true,
                        ..record
                    });
                    escapes += 1;
                    state = next;
                    stab = Some(stab_now);
                    continue;
                }
            }
            if converged {
                let Some(f) = factored else {
                    let source = FactorError::ZeroPivot { index: 0 };
                    return Err(SolveError::Factor { iteration, source });
                };
                history.push(record);
                return Ok(self.converged_equilibrium(
                    state,
                    record,
                    &stab_now,
                    f.reduced_negative,
                    escapes,
                ));
            }
            if iteration == self.settings.max_iterations {
                history.push(record);
                return Err(SolveError::MaxIterations {
                    iterations: self.settings.max_iterations,
                    residual: record.residual,
                    tolerance: self.settings.tolerance,
                });
            }
            let mut shift = 0.0;
            if minimize && factored.is_none_or(|f| f.reduced_negative > 0) {
                match self.correct_inertia(&stab_now, shift_memory / 4.0, n, timings) {
                    Ok((f, s)) => {
                        factored = Some(f);
                        shift = s;
                    }
                    Err(s) => {
                        history.push(record);
                        return Err(SolveError::InertiaCorrection {
                            iteration,
                            residual: record.residual,
                            shift: s,
                        });
                    }
                }
            }
            shift_memory = shift;
            record.shift = shift;
            let f = factored.expect("factored unless minimizing, which shifts until it factors");

            // KKT step by the Schur complement (module doc).
            let t = Instant::now();
            let c = [
                merit.area * targets.fluid_area,
                merit.volume * targets.volume,
            ];
            let dl = solve2(f.schur, [f.cy[0] + c[0], f.cy[1] + c[1]])
                .ok_or(SolveError::SingularConstraints { iteration })?;
            let (y, z) = self.solution.split_at(n);
            let (za, zv) = z.split_at(n);
            let dx: Vec<f64> = (0..n)
                .map(|k| y[k] - za[k] * dl[0] - zv[k] * dl[1])
                .collect();
            // λ = (γ, −P): δγ = dl[0], δP = −dl[1].
            let (dgamma, dpressure) = (dl[0], -dl[1]);
            let (tension, pressure) = (state.tension + dgamma, state.pressure + dpressure);
            // δXᵀ(K + δM)δX from the KKT rows, and the slope of φ (module doc).
            let curvature = dot(&dx, &self.rhs[..n]) + c[0] * dl[0] + c[1] * dl[1];
            let violation = merit.violation();
            if curvature < 0.0 && violation > 0.0 {
                rho = rho.max(-2.0 * curvature / violation);
            }
            let slope = -curvature - rho * violation;
            let phi0 = merit.lagrangian(&targets, tension, pressure, rho);
            let residual0 = merit.residual(merit.scale);
            timings.solve_s += t.elapsed().as_secs_f64();

            let max_disp = (0..n / 3)
                .map(|v| (dx[3 * v].powi(2) + dx[3 * v + 1].powi(2) + dx[3 * v + 2].powi(2)).sqrt())
                .fold(0.0, f64::max);
            let mut alpha =
                (self.settings.max_step * radius / max_disp.max(f64::MIN_POSITIVE)).min(1.0);
            let mut accepted = None;
            let mut any_finite = false;
            for _ in 0..30 {
                let trial = State {
                    x: state
                        .x
                        .iter()
                        .enumerate()
                        .map(|(v, p)| {
                            p + alpha * Vector3::new(dx[3 * v], dx[3 * v + 1], dx[3 * v + 2])
                        })
                        .collect(),
                    tension: state.tension + alpha * dgamma,
                    pressure: state.pressure + alpha * dpressure,
                };
                let t = Instant::now();
                self.vesicle
                    .assemble(&trial.x, &self.zeros, Order::Gradient, &mut self.trial);
                timings.assembly_s += t.elapsed().as_secs_f64();
                if self.trial.values.iter().all(|v| v.is_finite()) {
                    any_finite = true;
                    let (_, m) = self.residual(true, &trial, &targets, &stab_now, false);
                    // Armijo on φ (energy) or, for an unshifted step, on the residual
                    // merit, whose Newton model is φ_r(α) ≈ (1 − α)² φ_r(0).
                    let energy_ok = minimize
                        && slope < 0.0
                        && m.lagrangian(&targets, tension, pressure, rho)
                            <= phi0 + 1e-4 * alpha * slope;
                    // (Also shifted steps at a saddle that could not be escaped, so
                    // that it converges and is reported with its n_neg.)
                    let residual_ok = (shift == 0.0
                        || record.residual < self.settings.escape_residual)
                        && m.residual(merit.scale) <= (1.0 - 2e-4 * alpha) * residual0;
                    if energy_ok || residual_ok {
                        accepted = Some(trial);
                        break;
                    }
                }
                alpha *= 0.5;
            }
            let Some(next) = accepted else {
                history.push(record);
                // No unshifted Newton step lowers the merit of a state in the band:
                // round-off, not a bad direction (module doc).
                if shift == 0.0 && record.residual < FLOOR_BAND * self.settings.tolerance {
                    return Ok(self.converged_equilibrium(
                        state,
                        record,
                        &stab_now,
                        f.reduced_negative,
                        escapes,
                    ));
                }
                return Err(if any_finite {
                    SolveError::LineSearch {
                        iteration,
                        residual: record.residual,
                    }
                } else {
                    SolveError::Degenerate {
                        iteration,
                        residual: record.residual,
                    }
                });
            };
            history.push(Iteration {
                step_length: alpha,
                ..record
            });
            state = next;
            stab = Some(stab_now);
        }
        unreachable!("the loop returns at its last iteration")
    }

    /// Raises δ tenfold from max(`start`, `min_shift`) until K + δM has the right
    /// reduced inertia; returns the factorization and δ, or the δ it gave up at.
    fn correct_inertia(
        &mut self,
        stab: &Stabilization,
        start: f64,
        n: usize,
        timings: &mut Timings,
    ) -> Result<(Factored, f64), f64> {
        let mut shift = start.max(self.settings.min_shift);
        while shift <= self.settings.max_shift {
            if let Ok(f) = self.factor_shifted(stab, shift, n, timings) {
                if f.reduced_negative == 0 {
                    return Ok((f, shift));
                }
            }
            shift *= 10.0;
        }
        Err(shift)
    }

    /// The direction of most negative curvature of the stabilized K on the constraint
    /// manifold at a converged saddle (module doc, step 3), by inverse iteration with
    /// K + δM; `None` when its Rayleigh quotient is not negative.
    fn stabilized_descent(
        &mut self,
        stab: &Stabilization,
        n: usize,
        timings: &mut Timings,
    ) -> Option<Descent> {
        let (f, _) = self.correct_inertia(stab, 0.0, n, timings).ok()?;
        let t = Instant::now();
        // Inverse iteration for the pencil (K, M) on C v = 0: Z = (K + δM)⁻¹Cᵀ is in
        // solution[n..3n] from the factorization; the iterate's solve uses [..n].
        let mut rng = SplitMix(0x005e_ede5_ca9e);
        let mut v: Vec<f64> = (0..n).map(|_| rng.next()).collect();
        let mut kv = vec![0.0; n];
        for _ in 0..12 {
            for (k, (out, vk)) in self.solution[..n].iter_mut().zip(&v).enumerate() {
                *out = stab.mass[k / 3] * vk;
            }
            self.factor.solve_in_place(&mut self.solution[..n], 1);
            let (w, z) = self.solution.split_at(n);
            let (za, zv) = z.split_at(n);
            let (ca, cv) = (&self.rhs[n..2 * n], &self.rhs[2 * n..3 * n]);
            let mu = solve2(f.schur, [dot(ca, w), dot(cv, w)])?;
            for (k, vk) in v.iter_mut().enumerate() {
                *vk = w[k] - za[k] * mu[0] - zv[k] * mu[1];
            }
            let norm = mass_norm(&v, &stab.mass);
            v.iter_mut().for_each(|a| *a /= norm);
        }
        symmetric_product(self.vesicle, &self.hessian, &v, &mut kv);
        let curvature = dot(&v, &kv);
        timings.solve_s += t.elapsed().as_secs_f64();
        (curvature < 0.0).then(|| Descent {
            direction: v.chunks(3).map(Vector3::from_column_slice).collect(),
            curvature,
        })
    }

    /// The line search of both saddle escapes (module doc, steps 3 and 4): the state
    /// moved by ±ε d along each direction d, put back on the constraints
    /// ([`Self::restore_constraints`]), with ε from `escape_length` R of largest
    /// displacement down by halving (ten times); the first length at which some trial
    /// lowers the Lagrangian (with the state's multipliers and the stabilization
    /// `stab`) by a tenth of its second-order model ½ε² dᵀKd is taken, with the
    /// trial of lowest Lagrangian. Returns the new state and the largest displacement
    /// over R; `None` when no trial lowers it.
    fn descend(
        &mut self,
        state: &State,
        targets: &Targets,
        stab: &Stabilization,
        descents: &[Descent],
        timings: &mut Timings,
    ) -> Option<(State, f64)> {
        let radius = self.vesicle.reduced.radius;
        let t = Instant::now();
        self.vesicle
            .assemble(&state.x, &self.zeros, Order::Gradient, &mut self.trial);
        timings.assembly_s += t.elapsed().as_secs_f64();
        let (_, m0) = self.residual(true, state, targets, stab, false);
        let phi0 = m0.lagrangian(targets, state.tension, state.pressure, 0.0);
        let largest: Vec<f64> = descents
            .iter()
            .map(|d| d.direction.iter().map(|u| u.norm()).fold(0.0, f64::max))
            .collect();
        let mut displacement = self.settings.escape_length * radius;
        for _ in 0..10 {
            let mut best: Option<(f64, State)> = None;
            for (d, &largest) in descents.iter().zip(&largest) {
                let length = displacement / largest;
                let wanted = phi0 + 0.05 * length * length * d.curvature;
                for sign in [1.0, -1.0] {
                    let mut x: Vec<Vector3<f64>> = state
                        .x
                        .iter()
                        .zip(&d.direction)
                        .map(|(p, u)| p + sign * length * u)
                        .collect();
                    let t = Instant::now();
                    let restored = self.restore_constraints(&mut x, targets);
                    timings.assembly_s += t.elapsed().as_secs_f64();
                    if !restored {
                        continue;
                    }
                    let trial = State { x, ..state.clone() };
                    let (_, m) = self.residual(true, &trial, targets, stab, false);
                    let phi = m.lagrangian(targets, state.tension, state.pressure, 0.0);
                    if phi < wanted && best.as_ref().is_none_or(|(b, _)| phi < *b) {
                        best = Some((phi, trial));
                    }
                }
            }
            if let Some((_, trial)) = best {
                return Some((trial, displacement / radius));
            }
            displacement *= 0.5;
        }
        None
    }

    /// Puts `x` back on A_f = A_f0, V = V0 by Gauss–Newton along the constraint
    /// gradients, x ← x − Cᵀ(CCᵀ)⁻¹c (the smallest correction; quadratic, so a
    /// displacement of 0.02 R is restored to round-off in three steps), leaving `trial`
    /// assembled at the returned x. False when the surface degenerates or eight steps
    /// do not reach 1e-2 `tolerance`.
    fn restore_constraints(&mut self, x: &mut [Vector3<f64>], targets: &Targets) -> bool {
        let i = self.vesicle.index;
        let goal = (1e-2 * self.settings.tolerance).max(1e-14);
        for _ in 0..8 {
            self.vesicle
                .assemble(x, &self.zeros, Order::Gradient, &mut self.trial);
            if !self.trial.values.iter().all(|v| v.is_finite()) {
                return false;
            }
            let e = self.vesicle.energies_from(&self.trial);
            let c = [e.fluid_area - targets.fluid_area, e.volume - targets.volume];
            if (c[0] / targets.fluid_area).abs() < goal && (c[1] / targets.volume).abs() < goal {
                return true;
            }
            let (ga, gv) = (
                &self.trial.gradients[i.fluid_area],
                &self.trial.gradients[i.volume],
            );
            let gram = [[dot(ga, ga), dot(ga, gv)], [dot(gv, ga), dot(gv, gv)]];
            let Some(w) = solve2(gram, c) else {
                return false;
            };
            for (v, p) in x.iter_mut().enumerate() {
                for k in 0..3 {
                    p[k] -= w[0] * ga[3 * v + k] + w[1] * gv[3 * v + k];
                }
            }
        }
        false
    }

    /// Fills `hessian` with ∇²L + ∇²S from the assembled ∇²L.
    fn stabilized_hessian(&mut self, stab: &Stabilization) {
        self.hessian.copy_from_slice(&self.ws.hessian);
        for (v, b) in self.diagonal_blocks.iter().enumerate() {
            let w = stab.weight[v];
            if w == 0.0 {
                continue;
            }
            let nrm = stab.normals[v];
            for (slot, &(r, c)) in BLOCK_UPPER.iter().enumerate() {
                let delta = if r == c { 1.0 } else { 0.0 };
                self.hessian[b[slot]] += w * (delta - nrm[r] * nrm[c]);
            }
        }
    }

    /// Factors ∇²L + ∇²S + δ d̄ M and solves for the Schur complement (rhs[..n] must
    /// hold −(r + ∇S)).
    /// The converged equilibrium at `state` (its residual below the tolerance, or at
    /// the round-off floor within [`FLOOR_BAND`] of it); the energies are those of
    /// the assembly in `ws`, which is `state`'s.
    fn converged_equilibrium(
        &self,
        state: State,
        record: Iteration,
        stab_now: &Stabilization,
        n_neg: usize,
        escapes: usize,
    ) -> Equilibrium {
        Equilibrium {
            energies: self.vesicle.energies_from(&self.ws),
            stabilization_energy: stab_now.energy(&state.x),
            anchor: Anchor {
                x: stab_now.anchor.clone(),
                theta: stab_now.theta,
                mean_diagonal: stab_now.mean_diag,
            },
            state,
            history: Vec::new(),
            last: record,
            n_neg,
            stabilized_n_neg: n_neg,
            anchor_levels: 0,
            ramp_steps: 0,
            escapes,
            physical_escapes: 0,
            escape_failure: None,
            smaller_theta_failure: None,
            timings: Timings::default(),
        }
    }

    fn factor_shifted(
        &mut self,
        stab: &Stabilization,
        shift: f64,
        n: usize,
        timings: &mut Timings,
    ) -> Result<Factored, FactorError> {
        let t = Instant::now();
        let inertia = if shift == 0.0 {
            self.factor.factor(&self.hessian)
        } else {
            self.shifted.copy_from_slice(&self.hessian);
            let unit = shift * stab.mean_diag;
            for (v, b) in self.diagonal_blocks.iter().enumerate() {
                for &s in &BLOCK_DIAGONAL {
                    self.shifted[b[s]] += unit * stab.mass[v];
                }
            }
            self.factor.factor(&self.shifted)
        };
        timings.factorization_s += t.elapsed().as_secs_f64();
        let inertia = inertia?;
        let t = Instant::now();
        let (schur, cy) = self.schur(n);
        timings.solve_s += t.elapsed().as_secs_f64();
        let reduced_negative = (inertia.negative + symmetric2_positive(schur)).saturating_sub(2);
        Ok(Factored {
            inertia,
            schur,
            cy,
            reduced_negative,
        })
    }

    /// Solves K [y, Z] = [−(r + ∇S), ∇A_f, ∇V] into `solution` (rhs[..n] must hold
    /// −(r + ∇S)); returns S = C Z and C y.
    fn schur(&mut self, n: usize) -> ([[f64; 2]; 2], [f64; 2]) {
        let i = self.vesicle.index;
        self.rhs[n..2 * n].copy_from_slice(&self.ws.gradients[i.fluid_area]);
        self.rhs[2 * n..3 * n].copy_from_slice(&self.ws.gradients[i.volume]);
        self.solution[..3 * n].copy_from_slice(&self.rhs[..3 * n]);
        self.factor.solve_in_place(&mut self.solution[..3 * n], 3);
        let (ca, cv) = (&self.rhs[n..2 * n], &self.rhs[2 * n..3 * n]);
        let (y, z) = self.solution[..3 * n].split_at(n);
        let (za, zv) = z.split_at(n);
        (
            [[dot(ca, za), dot(ca, zv)], [dot(cv, za), dot(cv, zv)]],
            [dot(ca, y), dot(cv, y)],
        )
    }
}

/// Solution of the 2×2 system s x = b, `None` when s is (numerically) singular.
fn solve2(s: [[f64; 2]; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
    if !det.is_finite() || det.abs() <= 1e-300 {
        return None;
    }
    Some([
        (s[1][1] * b[0] - s[0][1] * b[1]) / det,
        (s[0][0] * b[1] - s[1][0] * b[0]) / det,
    ])
}

/// ‖v‖_M with the lumped mass per vertex.
fn mass_norm(v: &[f64], mass: &[f64]) -> f64 {
    v.iter()
        .enumerate()
        .map(|(k, a)| mass[k / 3] * a * a)
        .sum::<f64>()
        .sqrt()
}

/// out = A v for the symmetric matrix whose upper triangle `values` lies on the
/// vesicle's Hessian pattern.
fn symmetric_product(vesicle: &Vesicle, values: &[f64], v: &[f64], out: &mut [f64]) {
    let pattern = vesicle.assembler.pattern();
    super::linear::symmetric_product(pattern.col_ptr(), pattern.row_idx(), values, v, out);
}

/// Number of positive eigenvalues of a symmetric 2×2 matrix.
fn symmetric2_positive(s: [[f64; 2]; 2]) -> usize {
    let (a, d, b) = (s[0][0], s[1][1], 0.5 * (s[0][1] + s[1][0]));
    let disc = ((a - d) * (a - d) / 4.0 + b * b).sqrt();
    let mid = (a + d) / 2.0;
    [mid + disc, mid - disc]
        .iter()
        .filter(|&&l| l > 0.0)
        .count()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// ∂E/∂x_k (bending + strain).
fn energy_gradient(v: &Vesicle, ws: &Assembly, k: usize) -> f64 {
    let i = v.index;
    ws.gradients[i.bending][k] + i.strain.map_or(0.0, |s| ws.gradients[s][k])
}

/// Lumped area per vertex: a third of each incident face's limit-surface area.
pub(crate) fn lumped_areas(v: &Vesicle, x: &[Vector3<f64>]) -> Vec<f64> {
    let s = &v.surface;
    let mut area = vec![0.0; x.len()];
    for e in 0..s.n_elements() {
        let a: f64 = (0..s.n_quadrature_points(e))
            .map(|q| {
                let j = s.jet(e, q, x);
                s.weight(e, q) * j.vec(1).cross(&j.vec(2)).norm()
            })
            .sum();
        for &c in &s.face(e) {
            area[c as usize] += a / 3.0;
        }
    }
    area
}

/// Limit-surface unit normals at the vertices (from the limit tangent masks
/// Σ cos(2πk/n) x_k, Σ sin(2πk/n) x_k over the counter-clockwise one-ring).
pub fn limit_normals(v: &Vesicle, x: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
    let top = v.mesh.topology();
    (0..x.len() as u32)
        .map(|i| {
            let ring = top.one_ring(i);
            let n = ring.len() as f64;
            let (mut t1, mut t2) = (Vector3::zeros(), Vector3::zeros());
            for (k, &u) in ring.iter().enumerate() {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n;
                t1 += a.cos() * x[u as usize];
                t2 += a.sin() * x[u as usize];
            }
            let c = t1.cross(&t2);
            let len = c.norm();
            if len > 0.0 {
                c / len
            } else {
                Vector3::zeros()
            }
        })
        .collect()
}

/// A fixed tangential stabilization, for callers that drive the KKT system themselves
/// (the continuation problem of [`crate::continuation::vesicle`]).
pub(crate) struct FixedStabilization(Stabilization);

/// One unshifted factorization of the stabilized K at a state, with its Schur
/// complement (the Z = K⁻¹Cᵀ columns stay in the solver until the next prepare).
#[derive(Clone, Copy, Debug)]
pub(crate) struct KktFactor {
    /// S = C K⁻¹ Cᵀ.
    pub schur: [[f64; 2]; 2],
    /// Haynsworth's n_neg(K) + n_pos(S) − 2 (module doc).
    pub reduced_negative: usize,
}

/// The KKT pieces of Newton's iteration, for continuation: the same residual, the
/// same stabilized Hessian, factorization and Schur elimination as [`NewtonSolver::solve`]
/// in [`Mode::Stationary`], in the symmetric KKT order (X, γ, −P) of the module doc.
impl NewtonSolver<'_> {
    /// The stabilization of a stored [`Anchor`] (exactly as [`NewtonSolver::restart`]).
    pub(crate) fn fixed_stabilization(&self, anchor: &Anchor) -> FixedStabilization {
        FixedStabilization(self.stabilization_with(&anchor.x, anchor.theta, anchor.mean_diagonal))
    }

    /// `out = (r + ∇S, A_f − A_f0, V − V0)` at `state` (length 3n + 2), the residual
    /// record (its `residual` is the solver's relative residual ρ_r) and the force
    /// scale ‖∇E‖ + |γ|‖∇A_f‖ + |P|‖∇V‖ that ρ_r divides by.
    /// `None` when the surface is degenerate (non-finite gradients).
    pub(crate) fn kkt_residual(
        &mut self,
        state: &State,
        targets: &Targets,
        stab: &FixedStabilization,
        out: &mut [f64],
    ) -> Option<(Iteration, f64)> {
        let n = 3 * state.x.len();
        // Into `trial`, so that the prepared point's gradients in `ws` stay.
        self.vesicle
            .assemble(&state.x, &self.zeros, Order::Gradient, &mut self.trial);
        if !self.trial.values.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (record, merit) = self.residual(true, state, targets, &stab.0, true);
        for (o, r) in out[..n].iter_mut().zip(&self.rhs[..n]) {
            *o = -r;
        }
        out[n] = merit.area * targets.fluid_area;
        out[n + 1] = merit.volume * targets.volume;
        record.residual.is_finite().then_some((record, merit.scale))
    }

    /// Assembles the stabilized Hessian of the Lagrangian at `state`, factors it
    /// unshifted and forms the Schur complement of the two constraint rows.
    pub(crate) fn kkt_prepare(
        &mut self,
        state: &State,
        targets: &Targets,
        stab: &FixedStabilization,
    ) -> Result<KktFactor, SolveError> {
        let n = 3 * state.x.len();
        self.coefficients_for(state.tension, state.pressure);
        let coefficients = std::mem::take(&mut self.coefficients);
        self.vesicle
            .assemble(&state.x, &coefficients, Order::Hessian, &mut self.ws);
        self.coefficients = coefficients;
        if !self.ws.values.iter().all(|v| v.is_finite()) {
            return Err(SolveError::DegenerateStart);
        }
        // rhs[..n] = −(r + ∇S), which the Schur solve reads.
        self.residual(false, state, targets, &stab.0, true);
        self.stabilized_hessian(&stab.0);
        let f = self
            .factor_shifted(&stab.0, 0.0, n, &mut Timings::default())
            .map_err(|source| SolveError::Factor {
                iteration: 0,
                source,
            })?;
        Ok(KktFactor {
            schur: f.schur,
            reduced_negative: f.reduced_negative,
        })
    }

    /// Solves `[K Cᵀ; C 0] (x, μ) = (b, c)` in place for the k columns (each of length
    /// 3n + 2) of `rhs`, with the factorization of the last [`Self::kkt_prepare`]:
    /// y = K⁻¹b, μ = S⁻¹(C y − c), x = y − Z μ.
    pub(crate) fn kkt_solve(
        &mut self,
        factor: &KktFactor,
        rhs: &mut [f64],
        k: usize,
    ) -> Result<(), SolveError> {
        let n = self.factor_dimension();
        let m = n + 2;
        let mut y: Vec<f64> = (0..k)
            .flat_map(|j| rhs[j * m..j * m + n].iter().copied())
            .collect();
        self.factor.solve_in_place(&mut y, k);
        let i = self.vesicle.index;
        let (ca, cv) = (
            &self.ws.gradients[i.fluid_area],
            &self.ws.gradients[i.volume],
        );
        let (za, zv) = self.solution[n..3 * n].split_at(n);
        for j in 0..k {
            let yj = &y[j * n..(j + 1) * n];
            let col = &mut rhs[j * m..(j + 1) * m];
            let mu = solve2(
                factor.schur,
                [dot(ca, yj) - col[n], dot(cv, yj) - col[n + 1]],
            )
            .ok_or(SolveError::SingularConstraints { iteration: 0 })?;
            for q in 0..n {
                col[q] = yj[q] - za[q] * mu[0] - zv[q] * mu[1];
            }
            col[n] = mu[0];
            col[n + 1] = mu[1];
        }
        Ok(())
    }

    /// `out = [K Cᵀ; C 0] v` with the K and C of the last [`Self::kkt_prepare`].
    pub(crate) fn kkt_apply(&self, v: &[f64], out: &mut [f64]) {
        let n = self.factor_dimension();
        let i = self.vesicle.index;
        let (ca, cv) = (
            &self.ws.gradients[i.fluid_area],
            &self.ws.gradients[i.volume],
        );
        symmetric_product(self.vesicle, &self.hessian, &v[..n], &mut out[..n]);
        for q in 0..n {
            out[q] += ca[q] * v[n] + cv[q] * v[n + 1];
        }
        out[n] = dot(ca, &v[..n]);
        out[n + 1] = dot(cv, &v[..n]);
    }

    /// The converged `state` as an [`Equilibrium`] with the stabilization `anchor`
    /// (for the run file): energies, residual record, the physical n_neg (`n_neg`
    /// if already counted, else [`Stability::count_negative`]) and `iterations`
    /// Newton steps in its history.
    pub(crate) fn equilibrium_at(
        &mut self,
        state: State,
        targets: &Targets,
        anchor: &Anchor,
        iterations: usize,
        stabilized_n_neg: usize,
        n_neg: Option<usize>,
    ) -> Result<Equilibrium, SolveError> {
        let stab = self.fixed_stabilization(anchor);
        self.vesicle
            .assemble(&state.x, &self.zeros, Order::Gradient, &mut self.trial);
        let (last, _) = self.residual(true, &state, targets, &stab.0, false);
        let n_neg = match n_neg {
            Some(n) => n,
            None => self
                .stability
                .count_negative(&state)
                .map_err(SolveError::Stability)?,
        };
        let step = Iteration {
            step_length: 1.0,
            ..last
        };
        let mut history = vec![step; iterations];
        history.push(last);
        Ok(Equilibrium {
            energies: self.vesicle.energies_from(&self.trial),
            stabilization_energy: stab.0.energy(&state.x),
            anchor: anchor.clone(),
            state,
            history,
            last,
            n_neg,
            stabilized_n_neg,
            anchor_levels: 1,
            ramp_steps: 0,
            escapes: 0,
            physical_escapes: 0,
            escape_failure: None,
            smaller_theta_failure: None,
            timings: Timings::default(),
        })
    }

    /// 3 × vertices, the order of K.
    fn factor_dimension(&self) -> usize {
        3 * self.vesicle.n_vertices()
    }
}
