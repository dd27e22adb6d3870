//! Newton's method for constrained equilibria of a vesicle.
//!
//! Unknowns: the control points X, the tension γ and the pressure P. The Lagrangian
//! `L = E_bend + E_strain + γ (A_f − A_f0) − P (V − V0)` is stationary at an
//! equilibrium:
//!
//! ```text
//! r(X, γ, P) = ∇E + γ ∇A_f − P ∇V = 0,    A_f(X) = A_f0,    V(X) = V0.
//! ```
//!
//! Each iteration solves the KKT system of [`super::kkt`] for ∇(L + S) = 0, S the
//! fluid's tangential stabilization of [`super::stabilization`].
//!
//! # Stabilization levels
//!
//! A solve is a sequence of anchored solves: the first anchored at the start with
//! θ = `tangential_stiffness`, each next one anchored at the previous level's
//! equilibrium with θ divided by 10, down to `min_tangential_stiffness` or until the
//! physical tangential residual is below the tolerance. A failure at a smaller θ
//! returns the previous level's equilibrium and says so (`smaller_theta_failure`).
//! Only the first level is globalized towards a minimum; the re-anchored levels start
//! converged and only rebalance the fluid's tangential forces, by plain Newton (as in
//! [`Mode::Stationary`]): minimizing there would follow negative modes that appear as
//! θ drops into a descent longer than one level allows.
//!
//! # Radial fluid motion (`fluid_motion = radial`)
//!
//! When the vesicle's fluid moves along fixed rays ([`crate::model`] module doc),
//! there is no stabilization and one level only: a fresh start is first moved onto
//! the rays ([`Vesicle::onto_rays`]), and the solve, globalized as below, converges
//! when the force along the rays (and the whole force on solid vertices) is below
//! the tolerance. The state is an equilibrium of the restricted discrete problem
//! ([`EquilibriumKind::Radial`]) with S = 0, whatever path reached it; a restart
//! solves the same problem again.
//!
//! # The released level (`release_stabilization`, off by default)
//!
//! The levels leave the fluid's tangential force carried by the last level's
//! penalty: the state is an equilibrium of L + S, not of L (its bias is S and the
//! tangential residual). With `release_stabilization` a last level follows that
//! brings the stabilization to zero. It is a proximal Newton iteration: at every
//! iterate the penalty is anchored at the iterate itself, so it exerts no force there
//! and only damps the step's tangential part, with a stiffness σ (relative, as θ)
//! that starts at `min_tangential_stiffness` and is steered like a trust region by
//! the ratio q of the actual to the predicted decrease of φ at the first trial
//! (q < 1/4: σ × 4; q > 3/4 after a full step: σ / 4; below 1e-6 θ_min, σ = 0 and
//! the rigid-body modes are held by the 3-2-1 support of [`super::stabilization`]).
//! An indefinite reduced Hessian raises σ tenfold before any shift in every
//! direction is tried, so the normal equilibrium keeps Newton's rate. Converged
//! means the physical residual, tangential part included, below `tolerance`: a
//! stationary point of the discrete Lagrangian in every control-point direction,
//! with S = 0 at the returned state. A re-anchored level that fails hands its start
//! to the released level. What it costs and where it does not yet converge is
//! measured in validation/NEWTON.md.
//!
//! # Globalization ([`Mode::Minimize`], the default)
//!
//! 1. *Inertia control.* The unshifted K is factored first; its inertia steers the
//!    iteration. If the reduced Hessian is not positive definite (or a pivot is
//!    zero), the step is computed with K + δM, δ raised tenfold from `min_shift` (or
//!    a quarter of the previous iteration's δ) until `n_neg(K + δM) + n_pos(S) − 2 = 0`
//!    (the inertia-controlling strategy of IPOPT; a Levenberg–Marquardt trust region
//!    in the M-norm). The step is then a descent direction on the constraint
//!    manifold even from an unstable state.
//! 2. *Augmented-Lagrangian merit* with the updated multipliers λ⁺ = λ + δλ:
//!    `φ(X) = E + S + γ⁺ c_A − P⁺ c_V + (ρ/2)(ĉ_A² + ĉ_V²)`, ĉ = c/target, with
//!    `φ'(0) = −δXᵀ(K + δM)δX − ρ(ĉ_A² + ĉ_V²)`; ρ (never decreased in a solve) is
//!    raised to `−2 δXᵀ(K + δM)δX / |ĉ|²` when that curvature is negative, so
//!    φ'(0) < 0. Backtracking from the `max_step` cap (halving, Armijo constant 1e-4)
//!    takes the first trial that lowers φ enough, or — for an unshifted step, whose
//!    decrease of φ ∝ r² drowns in the round-off of E near the solution — one that
//!    lowers the residual merit `(‖r + ∇S‖/s₀)² + ĉ_A² + ĉ_V²`. Full steps are then
//!    taken and convergence is quadratic.
//! 3. *Saddle escape on the stabilized Hessian* (`max_escapes`, off by default):
//!    at a saddle of small residual the direction of most negative curvature on the
//!    constraint manifold is found by inverse iteration with K + δM and the state is
//!    moved along it ([`super::escape`]).
//! 4. *Physical saddle escape* (`max_physical_escapes`): after the levels converge,
//!    if the physical count n_neg of [`crate::stability`] is positive, the state is
//!    moved along the lowest physical unstable modes and the levels run again from a
//!    fresh anchor there ([`super::escape`]).
//!
//! [`Mode::Stationary`] keeps plain Newton on the residual merit (no shift, no
//! escape): it converges to the nearest equilibrium of any stability, as
//! continuation needs.
//!
//! # Exact restarts
//!
//! A converged state balances the fluid's tangential force with the stabilization of
//! its final level. Every [`Equilibrium`] therefore carries that level's [`Anchor`],
//! and [`NewtonSolver::restart`] rebuilds exactly that stabilization and solves only
//! that level, in [`Mode::Stationary`]: a stored state is then its own solution
//! (0 iterations, the same bits).
//!
//! # Convergence and reported stability
//!
//! Converged: the relative residual ρ_r = max(‖r + ∇S‖ / (‖∇E‖ + |γ|‖∇A_f‖ + |P|‖∇V‖),
//! |A_f − A_f0|/A_f0, |V − V0|/V0) below `tolerance`, or — the round-off floor of
//! stiff membranes, whose forces Y(g − G)/2 cancel to a relative residual no step can
//! lower — within [`FLOOR_BAND`] of it with the last three full steps no longer
//! halving it, or no unshifted step lowering the merit at all. In that band the line
//! search tries [`BAND_TRIALS`] lengths only (the full step down to 1/8 of it): a step
//! the merit rejects there is rejected by round-off, not by its direction, and every
//! further halving costs an assembly. A solve that gets
//! neither returns a [`Failure`] (typed reason and whole history), never the last
//! iterate. The `n_neg` of a returned equilibrium is the physical count of
//! [`crate::stability`] (normal displacements of the fluid, rigid motions deflated);
//! the count of the stabilized K, which includes the fluid's tangential near-zero
//! modes, stays available as `stabilized_n_neg` (that of the last factored iterate:
//! a converged iterate takes no step and is not factored again, unless a saddle
//! escape of step 3 may start there).
//!
//! Measurements of these choices (iteration counts, failures of the alternatives)
//! are in validation/NEWTON.md.

use super::ale::AleSystem;
use super::kkt::{Factored, KktSystem};
pub use super::stabilization::Anchor;
use super::stabilization::Stabilization;
use crate::model::{Energies, FluidMotion, State, Targets, Vesicle};
use crate::numerics::linear::{FactorError, LinearSolverStats};
use crate::stability::{Stability, StabilityError};
use nalgebra::Vector3;
use std::time::Instant;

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

/// Step lengths tried by the line search of an unshifted step from a state in the
/// round-off band (module doc); 30 elsewhere.
pub const BAND_TRIALS: usize = 4;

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
    /// End with the released level (module doc): the stabilization brought to zero,
    /// the state a stationary point of the physical Lagrangian in every direction.
    pub release_stabilization: bool,
    /// Largest control-point displacement of one iteration, relative to R.
    pub max_step: f64,
    pub mode: Mode,
    /// First inertia shift δ tried (relative to the mean diagonal d̄).
    pub min_shift: f64,
    /// Largest inertia shift before the solve gives up.
    pub max_shift: f64,
    /// Escapes along negative curvature of the stabilized Hessian allowed per anchored
    /// solve (module doc, step 3; off by default: step 4 is the better escape in
    /// general, see [`super::escape`] for where this one is still needed).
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
            release_stabilization: false,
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
    /// The round-off floor of the residual at this iterate, relative as the
    /// residual: ε‖|K||x|‖, the force left by rounding the positions (module doc);
    /// 0 where no Hessian was loaded (line-search trials).
    pub floor: f64,
}

/// Wall time spent in each part of the solve.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub assembly_s: f64,
    /// Assemblies of ∇²L (with gradients): one per Newton iterate when none repeats.
    pub hessian_assemblies: usize,
    /// Of those, line-search trials assembled with ∇²L and then rejected (module
    /// doc of [`super::kkt`]): the assemblies spent for nothing.
    pub discarded_hessian_assemblies: usize,
    /// Assemblies of values and gradients only at trial states
    /// ([`super::KktSystem::evaluate`]: line searches and escapes).
    pub gradient_assemblies: usize,
    pub factorization_s: f64,
    /// Numeric factorizations of the stabilized Hessian.
    pub factorizations: usize,
    pub solve_s: f64,
    pub total_s: f64,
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
    /// The fluid moved along its rays only (module doc): the state solves the
    /// restricted problem, with no stabilization.
    pub radial: bool,
    /// The state solves the `ale` system ([`super::ale`]): no stabilization.
    pub ale: bool,
    pub timings: Timings,
}

/// Of which discrete problem a converged state is an equilibrium.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum EquilibriumKind {
    /// Of the physical Lagrangian L in every control-point direction: the
    /// tangential residual is below the tolerance too (the released level, or a
    /// level whose penalty carried no force above it).
    Discrete,
    /// Of L + S with the final level's penalty, which carries the fluid's
    /// tangential force: biased by S (module doc).
    Stabilized,
    /// Of L + S at a larger θ than the schedule's last, which failed
    /// (`smaller_theta_failure`).
    StabilizedIncomplete,
    /// Of L on the nets whose fluid control points lie on their rays (radial fluid
    /// motion, module doc): no stabilization; the force across the rays is not
    /// balanced, a discretization error.
    Radial,
    /// Of the `ale` system ([`super::ale`]): the force along the normals balanced
    /// and the fluid net at its tangential balance, no stabilization.
    Ale,
}

impl Equilibrium {
    pub fn stable(&self) -> bool {
        self.n_neg == 0
    }

    /// Which problem this state solves, for a solve run with `tolerance`.
    pub fn kind(&self, tolerance: f64) -> EquilibriumKind {
        if self.ale {
            EquilibriumKind::Ale
        } else if self.radial {
            EquilibriumKind::Radial
        } else if self.last.tangential_residual < tolerance {
            EquilibriumKind::Discrete
        } else if self.smaller_theta_failure.is_some() {
            EquilibriumKind::StabilizedIncomplete
        } else {
            EquilibriumKind::Stabilized
        }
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
    #[error("a KKT solve used a factorization that a later one replaced")]
    StaleFactorization,
    #[error("stability analysis of the converged state failed: {0}")]
    Stability(StabilityError),
    #[error("no displacement along the {n_neg} unstable modes lowers the energy at a constraint-restored state")]
    NoDescent { n_neg: usize },
    #[error("the solve after a saddle escape ended at Ē = {after} (reduced), not below the saddle's {before}")]
    NoLowerEquilibrium { before: f64, after: f64 },
    #[error("the ale Newton system failed at iteration {iteration}: {reason}")]
    Ale { iteration: usize, reason: String },
}

/// A failed solve: the reason, where it happened, and the residual history up to it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{stage}: {error}")]
pub struct Failure {
    pub error: SolveError,
    /// Which solve failed ("solve" or "restart").
    pub stage: String,
    pub history: Vec<Iteration>,
}

/// The Newton solver of one vesicle: its KKT system and stability analysis, reused
/// across solves.
pub struct NewtonSolver<'a> {
    pub(super) vesicle: &'a Vesicle,
    pub settings: NewtonSettings,
    pub(super) kkt: KktSystem<'a>,
    /// Residual history of the last solve, kept also when it fails.
    pub(super) last_history: Vec<Iteration>,
    /// The physical stability count of returned equilibria.
    pub(super) stability: Stability<'a>,
    /// The Newton system of `fluid_motion = ale` ([`super::ale`]).
    pub(super) ale: Option<AleSystem>,
}

impl<'a> NewtonSolver<'a> {
    /// The physical stability analysis of this solver's vesicle, shared (a clone is a
    /// new workspace on the same symbolic analysis).
    pub fn stability(&self) -> &Stability<'a> {
        &self.stability
    }

    pub fn new(vesicle: &'a Vesicle, settings: NewtonSettings) -> Result<Self, FactorError> {
        let ale = match vesicle.parameters().fluid_motion {
            FluidMotion::Ale => {
                Some(AleSystem::new(vesicle).map_err(|e| FactorError::Symbolic(e.to_string()))?)
            }
            _ => None,
        };
        Ok(NewtonSolver {
            ale,
            vesicle,
            settings,
            kkt: KktSystem::new(vesicle)?,
            last_history: Vec::new(),
            stability: Stability::new(vesicle)?,
        })
    }

    /// The vesicle this solver solves.
    pub fn vesicle(&self) -> &'a Vesicle {
        self.vesicle
    }

    /// The KKT system (for callers that drive it themselves: the trace's corrector).
    pub fn kkt(&mut self) -> &mut KktSystem<'a> {
        &mut self.kkt
    }

    /// The physical stability analysis of this solver's vesicle (one symbolic
    /// analysis per mesh).
    pub fn stability_mut(&mut self) -> &mut Stability<'a> {
        &mut self.stability
    }

    /// The factor of the stabilized Hessian K (Newton, the continuation corrector)
    /// and that of the stability analysis' reduced Hessian: ordering, fill, numeric
    /// factorizations so far.
    pub fn linear_solver(&self) -> (LinearSolverStats, LinearSolverStats) {
        (self.kkt.linear_solver(), self.stability.linear_solver())
    }

    /// The residual history of the last solve (also after a failure).
    pub fn last_history(&self) -> &[Iteration] {
        &self.last_history
    }

    /// Multipliers minimizing ‖∇E + γ∇A_f − P∇V‖ at x (a consistent start).
    pub fn least_squares_multipliers(&mut self, x: &[Vector3<f64>]) -> (f64, f64) {
        self.kkt.least_squares_multipliers(x)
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

    /// Attaches the history and timings to a result (and keeps the history), with
    /// the physical n_neg of a converged state.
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
        let minimizing = self.settings.mode == Mode::Minimize && anchor.is_none();
        if !minimizing {
            return self.restricted_levels(start, targets, anchor, history, timings);
        }
        // With `ale`, the stabilized problem is first taken to a stable state and
        // the ale iteration starts from there: started from an unstable stabilized
        // state (the axisymmetric saddle of a composite), its escape lands far from
        // the net's balance, where the ale Newton stalls.
        let ale = self.ale.is_some();
        let mut eq = self.anchored_levels(start, targets, None, history, timings)?;
        let mut physical_escapes = 0;
        let mut polished = !ale;
        loop {
            if physical_escapes == self.settings.max_physical_escapes {
                break;
            }
            match self.physical_escape(&eq, &targets, polished, history, timings) {
                Ok(None) if polished => break,
                Ok(None) => {}
                Ok(Some(next)) => {
                    physical_escapes += 1;
                    eq = next;
                    continue;
                }
                Err(e) => {
                    eq.escape_failure = Some(e);
                    break;
                }
            }
            let levels = eq.anchor_levels;
            eq = self.ale_polish(eq.state, levels, targets, history, timings)?;
            polished = true;
        }
        if !polished {
            let levels = eq.anchor_levels;
            let failure = eq.escape_failure.take();
            eq = self.ale_polish(eq.state, levels, targets, history, timings)?;
            eq.escape_failure = failure;
        }
        eq.physical_escapes = physical_escapes;
        Ok(eq)
    }

    /// [`Self::anchored_levels`]; for `fluid_motion = ale` its first level (unless
    /// restarting) and then the `ale` Newton iteration from its state
    /// ([`super::ale`]), whose result keeps no stabilization.
    pub(super) fn restricted_levels(
        &mut self,
        start: State,
        targets: Targets,
        anchor: Option<&Anchor>,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        if self.ale.is_none() {
            return self.anchored_levels(start, targets, anchor, history, timings);
        }
        let (first, levels) = match anchor {
            Some(_) => (start, 0),
            None => {
                let eq = self.anchored_levels(start, targets, None, history, timings)?;
                (eq.state, eq.anchor_levels)
            }
        };
        self.ale_polish(first, levels, targets, history, timings)
    }

    /// The `ale` Newton iteration ([`super::ale`]) from `first`, the state of
    /// `levels` stabilized levels: an equilibrium with no stabilization.
    fn ale_polish(
        &mut self,
        first: State,
        levels: usize,
        targets: Targets,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let settings = self.settings;
        let Some(ale) = self.ale.as_mut() else {
            unreachable!("checked above")
        };
        let (state, last) = ale.solve(
            self.vesicle,
            &mut self.kkt,
            first,
            &targets,
            settings.tolerance,
            settings.max_iterations,
            settings.max_step,
            history,
            timings,
        )?;
        let anchor = Anchor {
            x: state.x.clone(),
            theta: 0.0,
            mean_diagonal: self.kkt.mean_diagonal(),
        };
        Ok(Equilibrium {
            energies: self.kkt.energies(),
            stabilization_energy: 0.0,
            anchor,
            state,
            history: Vec::new(),
            last,
            n_neg: 0,
            stabilized_n_neg: 0,
            anchor_levels: levels,
            escapes: 0,
            physical_escapes: 0,
            escape_failure: None,
            smaller_theta_failure: None,
            radial: false,
            ale: true,
            timings: Timings::default(),
        })
    }

    /// The anchored solves with θ decreasing by 10 per level (module doc), the first
    /// one with a restored `anchor` if given.
    pub(super) fn anchored_levels(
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
        let release = self.settings.release_stabilization;
        let mut theta = anchor.map_or(self.settings.tangential_stiffness, |a| a.theta);
        let radial = self.kkt.is_radial();
        let mut state = start;
        if radial && anchor.is_none() {
            self.vesicle.onto_rays(&mut state.x);
        }
        let mut best: Option<Equilibrium> = None;
        let mut levels = 0;
        let mut escapes = 0;
        loop {
            let releasing = theta == 0.0 && restored.is_none();
            let mode = if (levels == 0 && restored.is_none()) || releasing {
                self.settings.mode
            } else {
                Mode::Stationary
            };
            let level = self.anchored(
                state.clone(),
                targets,
                if releasing {
                    self.settings.min_tangential_stiffness
                } else {
                    theta
                },
                mode,
                releasing,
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
                    let at_min = theta <= self.settings.min_tangential_stiffness * (1.0 + 1e-12);
                    let done = radial
                        || self.ale.is_some()
                        || eq.last.tangential_residual < self.settings.tolerance
                        || theta == 0.0
                        || (at_min && !release);
                    state = eq.state.clone();
                    if done || restarting {
                        return Ok(eq);
                    }
                    best = Some(eq);
                    theta = if at_min {
                        0.0
                    } else {
                        (theta / 10.0).max(self.settings.min_tangential_stiffness)
                    };
                }
                // A re-anchored level that fails hands its start to the released
                // level, which is globalized; a failure of that one keeps the last
                // converged, stabilized state, saying so.
                Err(e) => {
                    if release && theta > 0.0 && !restarting && best.is_some() {
                        theta = 0.0;
                        continue;
                    }
                    return match best {
                        Some(mut eq) => {
                            eq.smaller_theta_failure = Some(e);
                            Ok(eq)
                        }
                        None => Err(e),
                    };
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
        proximal: bool,
        anchor: Option<&Anchor>,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let radius = self.vesicle.reduced.radius;
        // The proximal stiffness σ of a released level (module doc).
        let mut sigma = theta;
        let minimize = mode == Mode::Minimize;
        let mut state = start;
        let mut stab: Option<Stabilization> = anchor.map(|a| self.kkt.restored(a));
        let mut shift_memory = 0.0;
        let mut rho: f64 = 0.0;
        let mut escapes = 0;
        // (hessian_negative, reduced_negative) of the last unshifted factorization.
        let mut last_counts: Option<(usize, usize)> = None;
        // The first trial is assembled with its Hessian while first trials are being
        // accepted (then it is the next iterate's assembly); after a rejection it is
        // not, as a backtracking search would pay for a Hessian it throws away.
        let mut hessian_at_trial = true;
        for iteration in 0..=self.settings.max_iterations {
            if !self.kkt.assemble(&state, timings) {
                return Err(SolveError::DegenerateStart);
            }
            let mut stab_now = match stab.take() {
                Some(s) if !proximal => s,
                _ => self.kkt.stabilization(
                    &state.x,
                    if proximal { sigma } else { theta },
                    self.kkt.mean_diagonal(),
                ),
            };
            let (mut record, mut merit) = self.kkt.load(&state, &targets, &stab_now);
            if !record.residual.is_finite() {
                return Err(SolveError::DegenerateStart);
            }
            // The round-off floor (module doc): three iterates in the band that full
            // steps no longer halve are as converged as this arithmetic allows.
            let band = (FLOOR_BAND * self.settings.tolerance).max(record.floor);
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
            let mut factored = match self.kkt.factor(&stab_now, 0.0, timings) {
                Ok(f) => Some(f),
                Err(_) if minimize => None,
                Err(source) => return Err(SolveError::Factor { iteration, source }),
            };
            // A released level makes the reduced Hessian definite with its own
            // tangential stiffness first: a shift in every direction would also damp
            // the normal equilibrium (module doc).
            while proximal
                && factored.is_none_or(|f| f.reduced_negative > 0)
                && sigma < self.settings.tangential_stiffness
            {
                sigma = (sigma * 10.0).max(self.settings.min_tangential_stiffness * 1e-4);
                stab_now = self
                    .kkt
                    .stabilization(&state.x, sigma, self.kkt.mean_diagonal());
                (record, merit) = self.kkt.load(&state, &targets, &stab_now);
                factored = self.kkt.factor(&stab_now, 0.0, timings).ok();
            }
            if let Some(f) = factored {
                record.hessian_negative = f.inertia.negative;
                record.reduced_negative = f.reduced_negative;
                last_counts = Some((f.inertia.negative, f.reduced_negative));
            }
            // Near a saddle (small residual, indefinite reduced Hessian) the shifted
            // steps only converge linearly to it when the gradient has no component
            // along the negative modes (as for an axisymmetric shape and its m = 2
            // modes): leave it along negative curvature (step 3).
            let near_saddle = minimize
                && record.residual < self.settings.escape_residual
                && factored.is_some_and(|f| f.reduced_negative > 0)
                && escapes < self.settings.max_escapes;
            if near_saddle {
                let escaped = self
                    .stabilized_descent(&stab_now, timings)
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
                match self.correct_inertia(&stab_now, shift_memory / 4.0, timings) {
                    Ok(f) => {
                        shift = f.shift;
                        factored = Some(f);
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

            // The KKT step and the slope of φ (module doc).
            let t = Instant::now();
            let step = self
                .kkt
                .step(&f, merit.constraints(&targets))?
                .ok_or(SolveError::SingularConstraints { iteration })?;
            let (tension, pressure) = (
                state.tension + step.dtension,
                state.pressure + step.dpressure,
            );
            let violation = merit.violation();
            if step.curvature < 0.0 && violation > 0.0 {
                rho = rho.max(-2.0 * step.curvature / violation);
            }
            let slope = -step.curvature - rho * violation;
            let phi0 = merit.lagrangian(&targets, tension, pressure, rho);
            let residual0 = merit.residual(merit.scale);
            timings.solve_s += t.elapsed().as_secs_f64();

            let dx = &step.dx;
            let max_disp = dx
                .chunks_exact(3)
                .map(|d| (d[0].powi(2) + d[1].powi(2) + d[2].powi(2)).sqrt())
                .fold(0.0, f64::max);
            let mut alpha =
                (self.settings.max_step * radius / max_disp.max(f64::MIN_POSITIVE)).min(1.0);
            let mut accepted = None;
            let mut any_finite = false;
            // Actual over predicted decrease of φ at the first trial (a quadratic
            // model with its minimum at the full step).
            let mut first_ratio = None;
            let mut first_accepted = false;
            let trials = if shift == 0.0 && record.residual < band {
                BAND_TRIALS
            } else {
                30
            };
            for trial_index in 0..trials {
                let trial = State {
                    x: state
                        .x
                        .iter()
                        .zip(dx.chunks_exact(3))
                        .map(|(p, d)| p + alpha * Vector3::new(d[0], d[1], d[2]))
                        .collect(),
                    tension: state.tension + alpha * step.dtension,
                    pressure: state.pressure + alpha * step.dpressure,
                };
                let with_hessian = hessian_at_trial && trial_index == 0;
                let evaluated = if with_hessian {
                    self.kkt
                        .evaluate_with_hessian(&trial, &targets, &stab_now, timings)
                } else {
                    self.kkt
                        .evaluate(&trial, &targets, &stab_now, None, timings)
                };
                if let Some((_, m)) = evaluated {
                    any_finite = true;
                    if first_ratio.is_none() {
                        let predicted = -alpha * slope * (1.0 - 0.5 * alpha);
                        let actual = phi0 - m.lagrangian(&targets, tension, pressure, rho);
                        first_ratio = Some(actual / predicted);
                    }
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
                        if with_hessian {
                            self.kkt.adopt_trial();
                        }
                        first_accepted = trial_index == 0;
                        accepted = Some(trial);
                        break;
                    }
                }
                if with_hessian {
                    timings.discarded_hessian_assemblies += 1;
                }
                alpha *= 0.5;
            }
            hessian_at_trial = first_accepted;
            let Some(next) = accepted else {
                history.push(record);
                // No unshifted Newton step lowers the merit of a state in the band:
                // round-off, not a bad direction (module doc).
                if shift == 0.0 && record.residual < band {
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
            // σ of a released level follows the step's success, as a trust region
            // does: a full step lets the next go further, a halved one restrains it.
            if proximal {
                let ratio = first_ratio.unwrap_or(0.0);
                if ratio < 0.25 {
                    sigma = (sigma * 4.0).max(self.settings.min_tangential_stiffness * 1e-6);
                } else if ratio > 0.75 && alpha == 1.0 {
                    sigma /= 4.0;
                }
                if sigma < self.settings.min_tangential_stiffness * 1e-6 {
                    sigma = 0.0;
                }
            }
            state = next;
            stab = Some(stab_now);
        }
        unreachable!("the loop returns at its last iteration")
    }

    /// Raises δ tenfold from max(`start`, `min_shift`) until K + δM has the right
    /// reduced inertia; returns that factorization, or the δ it gave up at.
    pub(super) fn correct_inertia(
        &mut self,
        stab: &Stabilization,
        start: f64,
        timings: &mut Timings,
    ) -> Result<Factored, f64> {
        let mut shift = start.max(self.settings.min_shift);
        while shift <= self.settings.max_shift {
            if let Ok(f) = self.kkt.factor(stab, shift, timings) {
                if f.reduced_negative == 0 {
                    return Ok(f);
                }
            }
            shift *= 10.0;
        }
        Err(shift)
    }

    /// The converged equilibrium at the loaded `state` (its residual below the
    /// tolerance, or at the round-off floor within [`FLOOR_BAND`] of it).
    fn converged_equilibrium(
        &self,
        state: State,
        record: Iteration,
        stab_now: &Stabilization,
        n_neg: usize,
        escapes: usize,
    ) -> Equilibrium {
        Equilibrium {
            energies: self.kkt.energies(),
            stabilization_energy: stab_now.energy(&state.x),
            anchor: stab_now.anchor(),
            state,
            history: Vec::new(),
            last: record,
            n_neg,
            stabilized_n_neg: n_neg,
            anchor_levels: 0,
            escapes,
            physical_escapes: 0,
            escape_failure: None,
            smaller_theta_failure: None,
            radial: self.kkt.is_radial(),
            ale: false,
            timings: Timings::default(),
        }
    }

    /// The converged `state` as an [`Equilibrium`] with the stabilization `anchor`
    /// (for the run file of a trace): energies, residual record, the physical n_neg
    /// (`n_neg` if already counted, else [`Stability::count_negative`]) and
    /// `iterations` Newton steps in its history.
    pub fn equilibrium_at(
        &mut self,
        state: State,
        targets: &Targets,
        anchor: &Anchor,
        iterations: usize,
        stabilized_n_neg: usize,
        n_neg: Option<usize>,
    ) -> Result<Equilibrium, SolveError> {
        let stab = self.kkt.restored(anchor);
        let (last, _) = self
            .kkt
            .evaluate(&state, targets, &stab, None, &mut Timings::default())
            .ok_or(SolveError::DegenerateStart)?;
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
            energies: self.kkt.evaluated_energies(),
            stabilization_energy: stab.energy(&state.x),
            anchor: anchor.clone(),
            state,
            history,
            last,
            n_neg,
            stabilized_n_neg,
            anchor_levels: 1,
            escapes: 0,
            physical_escapes: 0,
            escape_failure: None,
            smaller_theta_failure: None,
            radial: self.kkt.is_radial(),
            ale: false,
            timings: Timings::default(),
        })
    }
}
