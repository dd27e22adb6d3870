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
//! [K  Cᵀ] [δX]   [−r]        K = ∇²E + γ ∇²A_f − P ∇²V (+ regularization)
//! [C  0 ] [δλ] = [−c],       c = (A_f − A_f0, V − V0)
//! ```
//!
//! by one LDLᵀ factorization of K and three solves: y = −K⁻¹r, Z = K⁻¹Cᵀ,
//! S = C Z (2×2), δλ = S⁻¹(C y + c), δX = y − Z δλ (the Schur complement; the
//! bordered matrix itself is never factored). The inertia of the Hessian reduced to
//! the constraint manifold follows from Haynsworth's formula for the KKT matrix:
//! `n_neg = n_neg(K) + n_neg(−S) − 2 = n_neg(K) + n_pos(S) − 2`.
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
//! Globalization: backtracking (Armijo) on the squared residual norm with at most `max_step`
//! displacement per iteration (relative to R), rejecting trial states whose surface
//! degenerates (non-finite energy). Convergence: the relative residual of the
//! stabilized system ρ = max(‖r + ∇S‖/(‖∇E‖ + |γ|‖∇A_f‖ + |P|‖∇V‖),
//! |A_f − A_f0|/A_f0, |V − V0|/V0) below `tolerance`.

use super::linear::{FactorError, Inertia, SymmetricFactor};
use crate::assembly::Assembly;
use crate::energy::Order;
use crate::model::{Energies, Vesicle};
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
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tolerance: 1e-10,
            max_iterations: 40,
            tangential_stiffness: 1e-1,
            min_tangential_stiffness: 1e-4,
            max_step: 0.05,
        }
    }
}

/// One Newton iteration, for the residual history.
#[derive(Clone, Copy, Debug, serde::Serialize)]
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
    /// Accepted step length (1 = full Newton step; 0 on the last record).
    pub step_length: f64,
    /// θ of the stabilization.
    pub tangential_stiffness: f64,
    /// Negative pivots of the factored (stabilized) Hessian.
    pub hessian_negative: usize,
}

/// Wall time spent in each part of the solve.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub assembly_s: f64,
    pub factorization_s: f64,
    pub solve_s: f64,
    pub total_s: f64,
}

/// A converged equilibrium with its diagnostics.
#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub state: State,
    pub energies: Energies,
    pub history: Vec<Iteration>,
    /// Final record (residual parts at the returned state).
    pub last: Iteration,
    /// Negative eigenvalues of the stabilized Hessian reduced to the constraint manifold.
    pub n_neg: usize,
    /// S at the returned state (unreduced).
    pub stabilization_energy: f64,
    /// Number of anchored solves (stabilization levels) used.
    pub anchor_levels: usize,
    pub timings: Timings,
}

impl Equilibrium {
    pub fn stable(&self) -> bool {
        self.n_neg == 0
    }
    pub fn iterations(&self) -> usize {
        self.history.len().saturating_sub(self.anchor_levels)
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
    #[error("line search failed at Newton iteration {iteration} (relative residual {residual:e}): no step along the Newton direction reduces the residual")]
    LineSearch { iteration: usize, residual: f64 },
    #[error("no convergence in {iterations} Newton iterations (relative residual {residual:e}, tolerance {tolerance:e})")]
    MaxIterations {
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
    #[error("the initial state is degenerate (non-finite energy or residual)")]
    DegenerateStart,
    #[error("the constraint gradients are linearly dependent (singular Schur complement) at iteration {iteration}")]
    SingularConstraints { iteration: usize },
}

/// Unscaled residual parts for the line search, whose merit
/// φ = (‖r + ∇S‖/s₀)² + (ΔA/A0)² + (ΔV/V0)² keeps the force scale s₀ of the iterate
/// that computed the step (a scale that moved with the trial would make φ non-smooth).
#[derive(Clone, Copy, Debug)]
struct Merit {
    force: f64,
    scale: f64,
    area: f64,
    volume: f64,
}

impl Merit {
    fn value(&self, scale: f64) -> f64 {
        (self.force / scale).powi(2) + self.area.powi(2) + self.volume.powi(2)
    }
}

/// The tangential stabilization S of the module doc, fixed during one anchored solve.
struct Stabilization {
    anchor: Vec<Vector3<f64>>,
    normals: Vec<Vector3<f64>>,
    /// μ m_i on fluid vertices, 0 on vertices of solid elements.
    weight: Vec<f64>,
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

/// The Newton solver of one vesicle: factorization and buffers reused across solves.
pub struct NewtonSolver<'a> {
    vesicle: &'a Vesicle,
    pub settings: NewtonSettings,
    factor: SymmetricFactor,
    ws: Assembly,
    trial: Assembly,
    /// Value positions of each vertex's diagonal block, (r, c) for r ≤ c.
    diagonal_blocks: Vec<[usize; 6]>,
    /// Vertices that carry no solid element (stabilized).
    fluid_vertex: Vec<bool>,
    hessian: Vec<f64>,
    rhs: Vec<f64>,
    solution: Vec<f64>,
    coefficients: Vec<f64>,
    zeros: Vec<f64>,
    /// Residual history of the last solve, kept also when it fails.
    last_history: Vec<Iteration>,
}

const BLOCK_UPPER: [(usize, usize); 6] = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)];

impl<'a> NewtonSolver<'a> {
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
        let mut fluid_vertex = vec![true; nv];
        if let Some(solid) = &vesicle.solid {
            for e in 0..vesicle.surface.n_elements() {
                if solid.is_solid[e] {
                    for &c in vesicle.surface.control_points(e) {
                        fluid_vertex[c as usize] = false;
                    }
                }
            }
        }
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
            rhs: vec![0.0; 9 * nv],
            solution: vec![0.0; 9 * nv],
            coefficients: vec![0.0; nt],
            zeros: vec![0.0; nt],
            last_history: Vec::new(),
        })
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
        if !(det.abs() > 1e-300) {
            return (0.0, 0.0);
        }
        // Normal equations of min |ge + γ ga − P gv|²: [aa −av; −av vv] [γ; P] = [−ea; ev].
        ((-ea * vv - av * ev) / det, (aa * ev + av * ea) / det)
    }

    fn stabilization(&self, x: &[Vector3<f64>], theta: f64) -> Stabilization {
        let nv = x.len();
        let area = lumped_areas(self.vesicle, x);
        let mean_area = area.iter().sum::<f64>() / nv as f64;
        let mean_diag = (0..nv)
            .map(|v| {
                let b = &self.diagonal_blocks[v];
                self.ws.hessian[b[0]].abs()
                    + self.ws.hessian[b[2]].abs()
                    + self.ws.hessian[b[5]].abs()
            })
            .sum::<f64>()
            / (3 * nv) as f64;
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
            theta,
        }
    }

    fn coefficients_for(&mut self, tension: f64, pressure: f64) {
        let i = self.vesicle.index;
        self.coefficients.fill(0.0);
        self.coefficients[i.bending] = 1.0;
        if let Some(k) = i.strain {
            self.coefficients[k] = 1.0;
        }
        self.coefficients[i.fluid_area] = tension;
        self.coefficients[i.volume] = -pressure;
    }

    /// Residual parts at `state` from the gradients in `ws`; fills `rhs[..n]` with
    /// −(r + ∇S) when `fill` is set.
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
        let area = (e.fluid_area - targets.fluid_area).abs() / targets.fluid_area;
        let volume = (e.volume - targets.volume).abs() / targets.volume;
        let merit = Merit {
            force: total2.sqrt(),
            scale,
            area,
            volume,
        };
        let record = Iteration {
            residual: (total2.sqrt() / scale).max(area).max(volume),
            force_residual: phys2.sqrt() / scale,
            normal_residual: normal2.sqrt() / scale,
            tangential_residual: tang2.max(0.0).sqrt() / scale,
            area_residual: area,
            volume_residual: volume,
            step_length: 0.0,
            tangential_stiffness: stab.theta,
            hessian_negative: 0,
        };
        (record, merit)
    }

    /// Equilibrium from `start` with the given targets: anchored Newton solves with
    /// decreasing tangential stiffness (see the module doc).
    pub fn solve(&mut self, start: State, targets: Targets) -> Result<Equilibrium, SolveError> {
        let t_total = Instant::now();
        let mut history = Vec::new();
        let mut timings = Timings::default();
        let mut theta = self.settings.tangential_stiffness;
        let mut state = start;
        let mut best: Option<Equilibrium> = None;
        let mut levels = 0;
        let result = loop {
            match self.anchored(state.clone(), targets, theta, &mut history, &mut timings) {
                Ok(mut eq) => {
                    levels += 1;
                    eq.anchor_levels = levels;
                    let done = eq.last.tangential_residual < self.settings.tolerance
                        || theta <= self.settings.min_tangential_stiffness * (1.0 + 1e-12);
                    state = eq.state.clone();
                    best = Some(eq);
                    if done {
                        break Ok(());
                    }
                    theta = (theta / 10.0).max(self.settings.min_tangential_stiffness);
                }
                Err(e) => break Err(e),
            }
        };
        self.last_history = history.clone();
        match (result, best) {
            // A failure at a smaller θ keeps the last converged, stabilized state.
            (_, Some(mut eq)) => {
                timings.total_s = t_total.elapsed().as_secs_f64();
                eq.history = history;
                eq.timings = timings;
                Ok(eq)
            }
            (Err(e), None) => Err(e),
            (Ok(()), None) => unreachable!("a successful loop has a state"),
        }
    }

    /// Newton on ∇(L + S) = 0 with the anchor at `start`.
    fn anchored(
        &mut self,
        start: State,
        targets: Targets,
        theta: f64,
        history: &mut Vec<Iteration>,
        timings: &mut Timings,
    ) -> Result<Equilibrium, SolveError> {
        let n = 3 * start.x.len();
        let radius = self.vesicle.reduced.radius;
        let mut state = start;
        let mut stab: Option<Stabilization> = None;
        for iteration in 0..=self.settings.max_iterations {
            let t = Instant::now();
            self.coefficients_for(state.tension, state.pressure);
            let coefficients = self.coefficients.clone();
            self.vesicle
                .assemble(&state.x, &coefficients, Order::Hessian, &mut self.ws);
            timings.assembly_s += t.elapsed().as_secs_f64();
            if !self.ws.values.iter().all(|v| v.is_finite()) {
                return Err(SolveError::DegenerateStart);
            }
            let stab_ref = stab.get_or_insert_with(|| self.stabilization(&state.x, theta));
            let stab_now = Stabilization {
                anchor: std::mem::take(&mut stab_ref.anchor),
                normals: std::mem::take(&mut stab_ref.normals),
                weight: std::mem::take(&mut stab_ref.weight),
                theta,
            };
            let (mut record, merit) = self.residual(false, &state, &targets, &stab_now, true);
            if !record.residual.is_finite() {
                return Err(SolveError::DegenerateStart);
            }
            let t = Instant::now();
            let inertia = self
                .factor_stabilized(&stab_now)
                .map_err(|source| SolveError::Factor { iteration, source })?;
            timings.factorization_s += t.elapsed().as_secs_f64();
            record.hessian_negative = inertia.negative;
            let converged = record.residual < self.settings.tolerance;
            if converged || iteration == self.settings.max_iterations {
                history.push(record);
                if !converged {
                    return Err(SolveError::MaxIterations {
                        iterations: self.settings.max_iterations,
                        residual: record.residual,
                        tolerance: self.settings.tolerance,
                    });
                }
                let t = Instant::now();
                let (s, _) = self.schur(n);
                timings.solve_s += t.elapsed().as_secs_f64();
                let n_neg = (inertia.negative + symmetric2_positive(s)).saturating_sub(2);
                return Ok(Equilibrium {
                    energies: self.vesicle.energies_from(&self.ws),
                    stabilization_energy: stab_now.energy(&state.x),
                    state,
                    history: Vec::new(),
                    last: record,
                    n_neg,
                    anchor_levels: 0,
                    timings: Timings::default(),
                });
            }
            // KKT step by the Schur complement (module doc).
            let t = Instant::now();
            let e = self.vesicle.energies_from(&self.ws);
            let c = [e.fluid_area - targets.fluid_area, e.volume - targets.volume];
            let (s, y_c) = self.schur(n);
            let b = [y_c[0] + c[0], y_c[1] + c[1]];
            let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
            if !(det.abs() > 1e-300) || !det.is_finite() {
                return Err(SolveError::SingularConstraints { iteration });
            }
            let dl = [
                (s[1][1] * b[0] - s[0][1] * b[1]) / det,
                (s[0][0] * b[1] - s[1][0] * b[0]) / det,
            ];
            let (y, z) = self.solution.split_at(n);
            let (za, zv) = z.split_at(n);
            let dx: Vec<f64> = (0..n)
                .map(|k| y[k] - za[k] * dl[0] - zv[k] * dl[1])
                .collect();
            // λ = (γ, −P): δγ = dl[0], δP = −dl[1].
            let (dgamma, dpressure) = (dl[0], -dl[1]);
            timings.solve_s += t.elapsed().as_secs_f64();

            let max_disp = (0..n / 3)
                .map(|v| (dx[3 * v].powi(2) + dx[3 * v + 1].powi(2) + dx[3 * v + 2].powi(2)).sqrt())
                .fold(0.0, f64::max);
            let mut alpha =
                (self.settings.max_step * radius / max_disp.max(f64::MIN_POSITIVE)).min(1.0);
            let mut accepted = None;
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
                    let (_, m) = self.residual(true, &trial, &targets, &stab_now, false);
                    let phi = m.value(merit.scale);
                    // Armijo on φ: the Newton step predicts φ(α) ≈ (1 − α)² φ(0).
                    if phi.is_finite() && phi <= (1.0 - 2e-4 * alpha) * merit.value(merit.scale) {
                        accepted = Some(trial);
                        break;
                    }
                }
                alpha *= 0.5;
            }
            let Some(next) = accepted else {
                history.push(record);
                return Err(SolveError::LineSearch {
                    iteration,
                    residual: record.residual,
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

    /// Factors ∇²L + ∇²S; returns the inertia of the factored matrix.
    fn factor_stabilized(&mut self, stab: &Stabilization) -> Result<Inertia, FactorError> {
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
        self.factor.factor(&self.hessian)
    }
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
fn lumped_areas(v: &Vesicle, x: &[Vector3<f64>]) -> Vec<f64> {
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
