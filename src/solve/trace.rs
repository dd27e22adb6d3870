//! The vesicle's constrained equilibrium as a continuation problem in the reduced
//! volume v̄, and [`trace_vesicle`], which follows a branch from a converged state.
//!
//! Unknowns u = (X, γ, P) (3n + 2), parameter λ = v̄ with the volume target
//! V0(v̄) = v̄ · 4πR³/3 ([`crate::model::Reduced::volume_at`]), and
//!
//! ```text
//! G(u, v̄) = (r + ∇S, A_f − A_f0, V − V0(v̄)),   G_λ = (0, 0, −dV0/dv̄) = (0, 0, −4πR³/3),
//! ```
//!
//! with r + ∇S the stabilized force of [`super::stabilization`]. Every matrix
//! operation is the solver's own [`super::kkt::KktSystem`], as Newton uses it in
//! [`super::newton::Mode::Stationary`]: `prepare` assembles the stabilized Hessian K of the Lagrangian and factors it
//! unshifted (continuation follows unstable branches too), `solve` eliminates the two
//! constraint rows by the Schur complement S = C K⁻¹ Cᵀ for all k right-hand sides at
//! once, `apply_jacobian` is the product with `[K Cᵀ; C 0]`.
//!
//! # The sign of P
//!
//! The solver's KKT matrix is symmetric in the multipliers (γ, −P). In u's order
//! (γ, P) the pressure column is −∇V while the volume row is +∇Vᵀ, so
//! `G_u = J D` with J the symmetric KKT matrix and D = diag(I, 1, −1): hence
//! `G_u⁻¹ b = D J⁻¹ b` and `G_u⁻ᵀ b = J⁻¹ D b`, and `solve_transposed` is overridden
//! (G_u itself is not symmetric, contrary to the default's assumption).
//!
//! # Inertia
//!
//! `n_neg` is Haynsworth's count `n_neg(K) + n_pos(S) − 2` of the *stabilized* K: it
//! changes exactly when an eigenvalue of the KKT matrix crosses zero, which is all the
//! engine needs. It includes tangential near-zero modes of the fluid, so it is not the
//! state's physical stability; that is counted per accepted state by
//! [`crate::stability`] (one extra factorization) and written with the state.
//!
//! # Scaling and tolerance
//!
//! The arclength weights (see [`crate::numerics::continuation::problem`]): `m_i/(A R²)` on the three
//! coordinates of vertex i (m_i its lumped area, A the total: Σ wδx² is the mean
//! squared displacement in units of R), `ε (R²/B)²` on γ and `ε (R³/B)²` on P with
//! ε = [`MULTIPLIER_WEIGHT`] (the multipliers follow the shape; with ε = 1 a change of
//! the reduced tension by 1 would weigh as much as a displacement of R), and 1 on v̄.
//! The weights are recomputed at every accepted state. The corrector's norm is the
//! solver's relative residual ρ_r = max(‖r + ∇S‖/s, |A_f − A_f0|/A_f0, |V − V0|/V0),
//! s = ‖∇E‖ + |γ|‖∇A_f‖ + |P|‖∇V‖ of the state last evaluated.
//!
//! # Tangential stabilization along the trace
//!
//! The start's stabilization is its final level's [`Anchor`] (θ, d̄, X^a), so a stored
//! state is its own solution. At every accepted state the anchor moves to that state
//! (same θ and d̄: the mean diagonal changes little along a branch, and a fixed unit
//! keeps the penalty a smooth function of the trace), and `accepted` returns
//! [`ProblemChange::Changed`], so the engine re-corrects the state with the new
//! stabilization before the next step. The state handed to the callback (written to the
//! run file) is the one converged with the anchor in force during its step, and that
//! anchor is stored with it: a restart from it is exact.
//!
//! Re-anchoring can be switched off (`reanchor = false`, `vesicle trace
//! --fixed-anchor`): the start's anchor then holds along the whole trace. That is
//! needed for thin solids: d̄ is the mean Hessian diagonal over *all* vertices, which
//! the solid's stretching stiffness dominates for small t̄ (Y = B_s/(t̄R)²), so the
//! fluid's penalty θd̄ is strong and the tangential force it carries at a converged
//! state large; moving the anchor then releases that force at once, and the
//! re-correction can diverge (validation/THIN.md). With a fixed anchor the problem
//! stays one smooth homotopy; the penalty grows with the tangential distance from the
//! start (its energy is each state's `Equilibrium::stabilization_energy`).

use super::kkt::Factored;
use super::newton::{Equilibrium, NewtonSolver, SolveError, Timings};
use super::stabilization::{Anchor, Stabilization};
use crate::model::Vesicle;
use crate::model::{lumped_areas, State, Targets};
use crate::numerics::continuation::{
    AcceptedState, Continuation, ContinuationError, ContinuationProblem, Flow, InertiaInfo,
    ProblemChange, ProblemError, Progress, Scaling, Settings, Sign, SpecialPoint, Spectrum,
    SwitchDirection, Trace,
};
use nalgebra::Vector3;
use std::cell::Cell;
use std::rc::Rc;

/// ε of the multipliers' arclength weights (module doc).
pub const MULTIPLIER_WEIGHT: f64 = 1e-2;

/// An accepted state of a trace, as shown to the callback of [`trace_vesicle`].
pub struct TracedState<'a> {
    /// 0 for the start.
    pub step: usize,
    pub vbar: f64,
    pub arclength: f64,
    /// Length of the step that reached it (0 for the start).
    pub ds: f64,
    /// Corrector (Newton) iterations of that step.
    pub iterations: usize,
    /// The state with its energies, anchor and physical `n_neg`.
    pub equilibrium: &'a Equilibrium,
    /// Folds and branch points located since the previous state.
    pub special_points: &'a [SpecialPoint],
}

/// What the progress callback saw of the step being accepted: (ds, iterations).
type StepInfo = Rc<Cell<(f64, usize)>>;

/// The result of the problem's callbacks.
type Result<T> = std::result::Result<T, ProblemError>;

type OnState<'c> = dyn FnMut(&TracedState<'_>) -> Result<()> + 'c;

/// The vesicle's KKT system in v̄ (module doc).
pub struct VesicleProblem<'s, 'v, 'c> {
    solver: &'s mut NewtonSolver<'v>,
    vesicle: &'v Vesicle,
    anchor: Anchor,
    stabilization: Stabilization,
    factor: Option<Factored>,
    /// Targets and force scale of the last residual, for `residual_norm`.
    targets: Targets,
    force_scale: f64,
    scaling: Scaling,
    step_info: StepInfo,
    on_state: Box<OnState<'c>>,
    /// Whether the anchor moves to every accepted state (module doc).
    reanchor: bool,
}

impl<'s, 'v, 'c> VesicleProblem<'s, 'v, 'c> {
    /// The problem stabilized by `anchor` (the start's final level).
    fn new(
        solver: &'s mut NewtonSolver<'v>,
        anchor: &Anchor,
        reanchor: bool,
        step_info: StepInfo,
        on_state: Box<OnState<'c>>,
    ) -> Self {
        let vesicle = solver.vesicle();
        let stabilization = solver.kkt().restored(anchor);
        VesicleProblem {
            scaling: Self::scaling_at(vesicle, &anchor.x),
            stabilization,
            anchor: anchor.clone(),
            solver,
            vesicle,
            factor: None,
            targets: Targets::at(vesicle, 1.0),
            force_scale: 1.0,
            step_info,
            on_state,
            reanchor,
        }
    }

    fn targets(&self, vbar: f64) -> Targets {
        Targets::at(self.vesicle, vbar)
    }

    /// The arclength weights at the control points x (module doc).
    fn scaling_at(vesicle: &Vesicle, x: &[Vector3<f64>]) -> Scaling {
        let r = &vesicle.reduced;
        let unit = r.total_area * r.radius * r.radius;
        let mut u: Vec<f64> = lumped_areas(vesicle, x)
            .iter()
            .flat_map(|m| [m / unit; 3])
            .collect();
        let b = r.bending_fluid;
        u.push(MULTIPLIER_WEIGHT * (r.radius.powi(2) / b).powi(2));
        u.push(MULTIPLIER_WEIGHT * (r.radius.powi(3) / b).powi(2));
        Scaling { u, lambda: 1.0 }
    }

    fn prepared(&self) -> Result<Factored> {
        self.factor
            .ok_or_else(|| "the Jacobian was used before it was prepared".into())
    }

    /// Solves with the symmetric KKT matrix J (module doc).
    fn solve_symmetric(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        let factor = self.prepared()?;
        Ok(self.solver.kkt().solve(&factor, rhs, k)?)
    }

    /// Negates the P entry of every column: the D of the module doc.
    fn flip_pressure(&self, block: &mut [f64], k: usize) {
        let m = self.dim();
        for j in 0..k {
            block[j * m + m - 1] *= -1.0;
        }
    }
}

impl ContinuationProblem for VesicleProblem<'_, '_, '_> {
    fn dim(&self) -> usize {
        3 * self.vesicle.n_vertices() + 2
    }

    fn residual(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        let targets = self.targets(lambda);
        let n = out.len() - 2;
        let degenerate = SolveError::Degenerate {
            iteration: 0,
            residual: f64::NAN,
        };
        let (record, merit) = self
            .solver
            .kkt()
            .evaluate(
                &State::from_unknowns(u),
                &targets,
                &self.stabilization,
                Some(&mut out[..n]),
                &mut Timings::default(),
            )
            .ok_or(degenerate.clone())?;
        if !record.residual.is_finite() {
            return Err(degenerate.into());
        }
        [out[n], out[n + 1]] = merit.constraints(&targets);
        self.targets = targets;
        self.force_scale = merit.scale;
        Ok(())
    }

    fn prepare(&mut self, u: &[f64], lambda: f64) -> Result<InertiaInfo> {
        self.factor = None;
        let state = State::from_unknowns(u);
        let targets = self.targets(lambda);
        let timings = &mut Timings::default();
        let kkt = self.solver.kkt();
        if !kkt.assemble(&state, timings) {
            return Err(SolveError::DegenerateStart.into());
        }
        kkt.load(&state, &targets, &self.stabilization);
        let f = kkt
            .factor(&self.stabilization, 0.0, timings)
            .map_err(|source| SolveError::Factor {
                iteration: 0,
                source,
            })?;
        self.factor = Some(f);
        Ok(InertiaInfo {
            n_neg: Some(f.reduced_negative),
            det_sign: None,
            stability: None,
        })
    }

    fn solve(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        self.solve_symmetric(rhs, k)?;
        self.flip_pressure(rhs, k);
        Ok(())
    }

    fn solve_transposed(&mut self, rhs: &mut [f64], k: usize) -> Result<()> {
        self.flip_pressure(rhs, k);
        self.solve_symmetric(rhs, k)
    }

    fn apply_jacobian(&mut self, v: &[f64], out: &mut [f64]) -> Result<()> {
        self.prepared()?;
        let mut dv = v.to_vec();
        self.flip_pressure(&mut dv, 1);
        self.solver.kkt().apply(&dv, out);
        Ok(())
    }

    fn d_residual_d_parameter(&mut self, u: &[f64], _lambda: f64, out: &mut [f64]) -> Result<()> {
        let _ = u;
        out.fill(0.0);
        out[out.len() - 1] = -self.vesicle.reduced.volume_at(1.0);
        Ok(())
    }

    fn residual_norm(&self, g: &[f64]) -> f64 {
        let n = g.len() - 2;
        let force = g[..n].iter().map(|x| x * x).sum::<f64>().sqrt() / self.force_scale;
        force
            .max((g[n] / self.targets.fluid_area).abs())
            .max((g[n + 1] / self.targets.volume).abs())
    }

    fn scaling(&self) -> Scaling {
        self.scaling.clone()
    }

    fn stability(&mut self, u: &[f64], _vbar: f64, k: usize) -> Result<Option<Spectrum>> {
        let state = State::from_unknowns(u);
        let stability = self.solver.stability_mut();
        let stability_error = SolveError::Stability;
        if k == 0 {
            let n_neg = stability.count_negative(&state).map_err(stability_error)?;
            return Ok(Some(Spectrum {
                n_neg,
                ..Spectrum::default()
            }));
        }
        // At most 8 constraints (area, volume, six rigid motions) leave this many free.
        let free = stability.space().dim().saturating_sub(8);
        let lowest = stability
            .lowest(&state, k.min(free).max(1), None)
            .map_err(stability_error)?;
        Ok(Some(Spectrum {
            n_neg: lowest.n_below_shift,
            vectors: lowest
                .vectors
                .iter()
                .map(|d| {
                    let mut v: Vec<f64> = d.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
                    v.extend([0.0, 0.0]);
                    v
                })
                .collect(),
            eigenvalues: lowest.eigenvalues,
            residuals: lowest.residuals,
        }))
    }

    fn accepted(&mut self, accepted: &AcceptedState<'_>) -> Result<ProblemChange> {
        let (ds, iterations) = if accepted.step == 0 {
            (0.0, 0)
        } else {
            self.step_info.get()
        };
        let state = State::from_unknowns(accepted.u);
        let targets = self.targets(accepted.lambda);
        let stabilized = accepted.inertia.n_neg.unwrap_or(0);
        let equilibrium = self.solver.equilibrium_at(
            state,
            &targets,
            &self.anchor,
            iterations,
            stabilized,
            accepted.inertia.stability,
        )?;
        (self.on_state)(&TracedState {
            step: accepted.step,
            vbar: accepted.lambda,
            arclength: accepted.arclength,
            ds,
            iterations,
            equilibrium: &equilibrium,
            special_points: accepted.special_points,
        })?;
        if !self.reanchor {
            return Ok(ProblemChange::Unchanged);
        }
        // Re-anchor at the accepted state (module doc).
        self.anchor = Anchor {
            x: equilibrium.state.x,
            ..self.anchor.clone()
        };
        self.stabilization = self.solver.kkt().restored(&self.anchor);
        self.scaling = Self::scaling_at(self.vesicle, &self.anchor.x);
        Ok(ProblemChange::Changed)
    }
}

/// Where a vesicle trace starts ([`trace_vesicle`]).
pub enum Departure<'a> {
    /// From an equilibrium converged at `vbar0` with its anchor (e.g. by
    /// [`NewtonSolver::solve`]), leaving with v̄ in `direction`.
    State {
        start: &'a Equilibrium,
        vbar0: f64,
        direction: Sign,
    },
    /// From a located branch point onto the new branch: `anchor` is the
    /// stabilization the point was located with (stored with it), `direction` and
    /// `side` as in [`Continuation::switch_branch`], `ds` the first step.
    BranchPoint {
        point: &'a SpecialPoint,
        anchor: &'a Anchor,
        direction: SwitchDirection<'a>,
        side: Sign,
        ds: f64,
    },
}

/// Follows a branch of equilibria from `departure`, calling `on_state` for every
/// accepted state (the start first) and `progress` after every step. `theta`
/// replaces the θ of the start's anchor along the trace (module doc); `None` keeps
/// it, and a start state is then corrected in 0 iterations. `reanchor` moves the
/// anchor to every accepted state (module doc); without it the start's anchor holds
/// along the whole trace.
pub fn trace_vesicle<'c>(
    solver: &mut NewtonSolver<'_>,
    departure: Departure<'_>,
    settings: Settings,
    theta: Option<f64>,
    reanchor: bool,
    on_state: impl FnMut(&TracedState<'_>) -> Result<()> + 'c,
    mut progress: impl FnMut(&Progress) -> Flow,
) -> std::result::Result<Trace, ContinuationError> {
    let step_info: StepInfo = Rc::new(Cell::new((0.0, 0)));
    let start_anchor = match &departure {
        Departure::State { start, .. } => &start.anchor,
        Departure::BranchPoint { anchor, .. } => *anchor,
    };
    let anchor = Anchor {
        theta: theta.unwrap_or(start_anchor.theta),
        ..start_anchor.clone()
    };
    let mut problem = VesicleProblem::new(
        solver,
        &anchor,
        reanchor,
        step_info.clone(),
        Box::new(on_state),
    );
    let mut continuation = Continuation::new(&mut problem, settings)?;
    let progress = |p: &Progress| {
        if p.accepted {
            step_info.set((p.ds, p.corrector_iterations));
        }
        progress(p)
    };
    match departure {
        Departure::State {
            start,
            vbar0,
            direction,
        } => continuation.trace(&State::unknowns(&start.state), vbar0, direction, progress),
        Departure::BranchPoint {
            point,
            direction,
            side,
            ds,
            ..
        } => continuation.switch_branch(point, direction, side, ds, progress),
    }
}
