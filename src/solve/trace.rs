//! The vesicle's constrained equilibrium as a continuation problem in one scalar
//! parameter of the model ([`Continued`]: the reduced volume v̄ or a material
//! parameter t̄, β, ν, c̄0, in itself or in its logarithm), and [`trace_vesicle`],
//! which follows a branch from a converged state.
//!
//! Unknowns u = (X, γ, P) (3n + 2) and the continuation variable λ: the parameter p
//! itself, or ln p ([`Continued::logarithmic`], for t̄ and β). In v̄, the volume target
//! is V0(v̄) = v̄ · 4πR³/3 ([`crate::model::Reduced::volume_at`]) and
//!
//! ```text
//! G(u, v̄) = (r + ∇S, A_f − A_f0, V − V0(v̄)),   G_λ = (0, 0, −dV0/dv̄) = (0, 0, −4πR³/3),
//! ```
//!
//! with r + ∇S the stabilized force of [`super::stabilization`]. In a material
//! parameter p, v̄ (so V0) stays fixed, the vesicle's moduli follow λ
//! ([`crate::model::Vesicle::set_parameter`], set before every evaluation at a new λ),
//! and only the energy's gradient depends on p (the constraints, their multipliers'
//! terms γ∇A_f − P∇V and the stabilization ∇S do not):
//!
//! ```text
//! G_λ = (∂∇E/∂p · dp/dλ, 0, 0),   dp/dλ = 1, or p for λ = ln p.
//! ```
//!
//! ∂∇E/∂p (`d_residual_d_parameter` of [`VesicleProblem`]): for t̄ exactly, since the
//! strain energy is linear in Y = β/(t̄R)², `∂∇E/∂t̄ = −(2/t̄) ∇E_strain` (not on the
//! membrane's vertex rule, whose share of the main rule depends on t̄: there by a
//! central difference with the step PARAMETER_STEP in ln t̄); for β, ν and
//! c̄0 by a central difference of the assembled gradient ∇E_bend + ∇E_strain in λ
//! with the step h = [`PARAMETER_STEP`] · max(1, |λ|) (kept inside ν's range). That
//! difference is exact up to rounding where the energy is a polynomial of degree ≤ 2
//! in λ: in β (linear: B_s = β, Y ∝ β) and in c̄0 (the bending density
//! (B/2)(2H − c0)² is quadratic in c0); its error is O(h²) ≈ 1e-8 relative in ν
//! (W ∝ 1/(1 − ν²)) and in ln β.
//!
//! Every matrix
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
//! the reduced tension by 1 would weigh as much as a displacement of R), and 1 on λ
//! (every parameter is of order one, or continued in its logarithm).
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
//!
//! # The vesicle's parameters along a trace
//!
//! The vesicle is shared with the caller, and a trace in a material parameter changes
//! it: while the trace runs, [`crate::model::Vesicle::parameters`] are those of the
//! last evaluation (a trial point, possibly). Every accepted state is handed to the
//! callback with the parameter set to the state's value, and every special point
//! must be measured with [`Continued::apply`] at its own λ (the callback of the CLI
//! does); after the trace the parameter is that of the last state.

use super::kkt::Factored;
use super::newton::{Equilibrium, NewtonSolver, SolveError, Timings};
use super::stabilization::{Anchor, Stabilization};
use crate::assembly::Assembly;
use crate::energy::Order;
use crate::model::Vesicle;
use crate::model::{lumped_areas, FluidMotion, ModelError, Parameter, State, Targets};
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

/// Relative step of the central difference of ∂∇E/∂λ (module doc).
pub const PARAMETER_STEP: f64 = 1e-4;

/// What a trace continues in (module doc): `parameter` itself or, `logarithmic`,
/// λ = ln(parameter), at the fixed reduced volume `vbar` unless the parameter is v̄.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Continued {
    pub parameter: Parameter,
    pub logarithmic: bool,
    /// The v̄ held fixed (unused when the parameter is v̄).
    pub vbar: f64,
}

impl Continued {
    /// The trace in v̄ itself.
    pub const VBAR: Continued = Continued {
        parameter: Parameter::Vbar,
        logarithmic: false,
        vbar: f64::NAN,
    };

    /// `parameter` (in its logarithm when `logarithmic`) at the fixed v̄ `vbar`;
    /// refused for a logarithm of a parameter that may be negative or zero.
    pub fn new(
        parameter: Parameter,
        logarithmic: bool,
        vbar: f64,
    ) -> std::result::Result<Self, ModelError> {
        if logarithmic && !parameter.may_be_logarithmic() {
            return Err(ModelError::Choice {
                field: "log",
                value: format!("--log with --parameter {parameter}"),
                allowed: "only for tbar and beta (positive, over decades); nu and spontaneous-curvature may be negative or zero, vbar is of order one",
            });
        }
        Ok(Continued {
            parameter,
            logarithmic,
            vbar,
        })
    }

    /// The parameter's value at λ.
    pub fn value(&self, lambda: f64) -> f64 {
        if self.logarithmic {
            lambda.exp()
        } else {
            lambda
        }
    }

    /// λ of a value of the parameter.
    pub fn lambda(&self, value: f64) -> f64 {
        if self.logarithmic {
            value.ln()
        } else {
            value
        }
    }

    /// The reduced volume whose target holds at λ.
    pub fn vbar_at(&self, lambda: f64) -> f64 {
        match self.parameter {
            Parameter::Vbar => lambda,
            _ => self.vbar,
        }
    }

    /// Sets the vesicle's parameter to its value at λ (nothing for v̄) and returns the
    /// constraint targets there; an error outside the parameter's range.
    pub fn apply(
        &self,
        vesicle: &Vesicle,
        lambda: f64,
    ) -> std::result::Result<Targets, ModelError> {
        if self.parameter != Parameter::Vbar {
            vesicle.set_parameter(self.parameter, self.value(lambda))?;
        }
        Ok(Targets::at(vesicle, self.vbar_at(lambda)))
    }
}

/// An accepted state of a trace, as shown to the callback of [`trace_vesicle`].
pub struct TracedState<'a> {
    /// 0 for the start.
    pub step: usize,
    /// The v̄ of the volume target.
    pub vbar: f64,
    /// The continued parameter's value (v̄ in a trace in v̄).
    pub parameter: f64,
    /// The continuation variable: the parameter or its logarithm.
    pub lambda: f64,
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

/// The vesicle's KKT system in a parameter (module doc).
pub struct VesicleProblem<'s, 'v, 'c> {
    solver: &'s mut NewtonSolver<'v>,
    vesicle: &'v Vesicle,
    continued: Continued,
    /// Its own assembly buffers for G_λ (the solver's are in use).
    gradient: Assembly,
    anchor: Anchor,
    stabilization: Stabilization,
    factor: Option<Factored>,
    /// Targets and force scale of the last residual, for `residual_norm`.
    targets: Targets,
    force_scale: f64,
    /// The round-off floor of the residual at the last prepared point, relative as
    /// the residual norm ([`crate::solve::newton::Iteration::floor`]).
    floor: f64,
    scaling: Scaling,
    step_info: StepInfo,
    on_state: Box<OnState<'c>>,
    /// Whether the anchor moves to every accepted state (module doc).
    reanchor: bool,
}

impl<'s, 'v, 'c> VesicleProblem<'s, 'v, 'c> {
    /// The problem in `continued` stabilized by `anchor` (the start's final level),
    /// without callbacks: to evaluate G and its derivatives (e.g. in a test).
    pub fn at(solver: &'s mut NewtonSolver<'v>, continued: Continued, anchor: &Anchor) -> Self {
        Self::new(
            solver,
            continued,
            anchor,
            true,
            Rc::new(Cell::new((0.0, 0))),
            Box::new(|_| Ok(())),
        )
    }

    /// The problem stabilized by `anchor` (the start's final level).
    fn new(
        solver: &'s mut NewtonSolver<'v>,
        continued: Continued,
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
            gradient: vesicle.workspace(),
            solver,
            vesicle,
            continued,
            factor: None,
            targets: Targets::at(vesicle, 1.0),
            force_scale: 1.0,
            floor: 0.0,
            step_info,
            on_state,
            reanchor,
        }
    }

    /// The targets at λ, with the vesicle's parameter set there.
    fn targets(&self, lambda: f64) -> Result<Targets> {
        Ok(self.continued.apply(self.vesicle, lambda)?)
    }

    /// ∇E_bend + ∇E_strain at x for the parameter at λ, into `out` (3n long).
    fn energy_gradient(&mut self, x: &[Vector3<f64>], lambda: f64, out: &mut [f64]) -> Result<()> {
        self.targets(lambda)?;
        let zeros = vec![0.0; self.vesicle.terms.len()];
        self.vesicle
            .assemble(x, &zeros, Order::Gradient, &mut self.gradient);
        let i = self.vesicle.index;
        out.copy_from_slice(&self.gradient.gradients[i.bending]);
        if let Some(k) = i.strain {
            for (o, g) in out.iter_mut().zip(&self.gradient.gradients[k]) {
                *o += g;
            }
        }
        Ok(())
    }

    /// ∂∇E/∂λ at x (module doc), into `out` (3n long).
    fn d_energy_gradient(
        &mut self,
        x: &[Vector3<f64>],
        lambda: f64,
        out: &mut [f64],
    ) -> Result<()> {
        let vertex_rule = self
            .vesicle
            .solid
            .as_ref()
            .is_some_and(|s| s.has_vertex_membrane());
        if self.continued.parameter == Parameter::Tbar && !vertex_rule {
            // E_strain ∝ Y ∝ t̄⁻²: ∂∇E/∂t̄ = −(2/t̄)∇E_strain, and ∂/∂ln t̄ = −2∇E_strain.
            self.targets(lambda)?;
            let zeros = vec![0.0; self.vesicle.terms.len()];
            self.vesicle
                .assemble(x, &zeros, Order::Gradient, &mut self.gradient);
            let k = self
                .vesicle
                .index
                .strain
                .ok_or("t̄ of a vesicle without a solid")?;
            let factor = -2.0 / self.continued.value(lambda)
                * if self.continued.logarithmic {
                    self.continued.value(lambda)
                } else {
                    1.0
                };
            for (o, g) in out.iter_mut().zip(&self.gradient.gradients[k]) {
                *o = factor * g;
            }
            return Ok(());
        }
        let mut h = PARAMETER_STEP * lambda.abs().max(1.0);
        if self.continued.parameter == Parameter::Poisson {
            h = h.min(0.5 * (1.0 - lambda.abs()));
        }
        if self.continued.parameter == Parameter::Tbar {
            // The vertex rule's share depends on t̄ (not linear in Y): a difference
            // relative to t̄, the step PARAMETER_STEP in ln t̄.
            h = PARAMETER_STEP
                * match self.continued.logarithmic {
                    true => 1.0,
                    false => lambda,
                };
        }
        let mut minus = vec![0.0; out.len()];
        self.energy_gradient(x, lambda + h, out)?;
        self.energy_gradient(x, lambda - h, &mut minus)?;
        for (o, m) in out.iter_mut().zip(&minus) {
            *o = (*o - m) / (2.0 * h);
        }
        // Back to λ: the vesicle's parameter is that of the point asked about.
        self.targets(lambda)?;
        Ok(())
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
        let targets = self.targets(lambda)?;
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
        let targets = self.targets(lambda)?;
        let timings = &mut Timings::default();
        let kkt = self.solver.kkt();
        if !kkt.assemble(&state, timings) {
            return Err(SolveError::DegenerateStart.into());
        }
        self.floor = kkt.load(&state, &targets, &self.stabilization).0.floor;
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

    fn d_residual_d_parameter(&mut self, u: &[f64], lambda: f64, out: &mut [f64]) -> Result<()> {
        out.fill(0.0);
        let n = out.len() - 2;
        if self.continued.parameter == Parameter::Vbar {
            out[n + 1] = -self.vesicle.reduced.volume_at(1.0);
            return Ok(());
        }
        let state = State::from_unknowns(u);
        self.d_energy_gradient(&state.x, lambda, &mut out[..n])
    }

    fn residual_floor(&self) -> f64 {
        self.floor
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

    fn stability(&mut self, u: &[f64], lambda: f64, k: usize) -> Result<Option<Spectrum>> {
        self.targets(lambda)?;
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
        let targets = self.targets(accepted.lambda)?;
        let stabilized = accepted.inertia.n_neg.unwrap_or(0);
        let mut equilibrium = self.solver.equilibrium_at(
            state,
            &targets,
            &self.anchor,
            iterations,
            stabilized,
            accepted.inertia.stability,
        )?;
        // The floor the corrector accepted the state against: that of the last
        // prepared point of its correction (the residual's evaluation alone does
        // not assemble the Hessian the floor needs).
        equilibrium.last.floor = self.floor;
        (self.on_state)(&TracedState {
            step: accepted.step,
            vbar: self.continued.vbar_at(accepted.lambda),
            parameter: self.continued.value(accepted.lambda),
            lambda: accepted.lambda,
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
    /// From an equilibrium converged at `lambda0` with its anchor (e.g. by
    /// [`NewtonSolver::solve`]), leaving with λ in `direction`.
    State {
        start: &'a Equilibrium,
        lambda0: f64,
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

/// How the tangential stabilization's anchor is kept along a trace (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchoring {
    /// Replaces the θ of the start's anchor; `None` keeps it (a start state is then
    /// corrected in 0 iterations).
    pub theta: Option<f64>,
    /// Moves the anchor to every accepted state; without it the start's anchor holds
    /// along the whole trace.
    pub reanchor: bool,
}

impl Anchoring {
    /// The start's θ, re-anchored at every accepted state.
    pub const MOVING: Anchoring = Anchoring {
        theta: None,
        reanchor: true,
    };
}

/// Follows a branch of equilibria in `continued` from `departure`, calling `on_state` for every
/// accepted state (the start first) and `progress` after every step, with the
/// stabilization's anchor kept as `anchoring` says.
pub fn trace_vesicle<'c>(
    solver: &mut NewtonSolver<'_>,
    continued: Continued,
    departure: Departure<'_>,
    settings: Settings,
    anchoring: Anchoring,
    on_state: impl FnMut(&TracedState<'_>) -> Result<()> + 'c,
    mut progress: impl FnMut(&Progress) -> Flow,
) -> std::result::Result<Trace, ContinuationError> {
    if solver.vesicle().parameters().fluid_motion == FluidMotion::Ale {
        return Err(ContinuationError::Setting {
            field: "fluid_motion",
            value: "ale".into(),
            allowed: "stabilized or radial in a trace (the ale Newton iteration of vesicle::solve::ale is not a continuation corrector); vesicle solve takes ale",
        });
    }
    let step_info: StepInfo = Rc::new(Cell::new((0.0, 0)));
    let start_anchor = match &departure {
        Departure::State { start, .. } => &start.anchor,
        Departure::BranchPoint { anchor, .. } => *anchor,
    };
    let anchor = Anchor {
        theta: anchoring.theta.unwrap_or(start_anchor.theta),
        ..start_anchor.clone()
    };
    let mut problem = VesicleProblem::new(
        solver,
        continued,
        &anchor,
        anchoring.reanchor,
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
            lambda0,
            direction,
        } => continuation.trace(&State::unknowns(&start.state), lambda0, direction, progress),
        Departure::BranchPoint {
            point,
            direction,
            side,
            ds,
            ..
        } => continuation.switch_branch(point, direction, side, ds, progress),
    }
}
