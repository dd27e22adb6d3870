//! Points on the solution curve: the Newton corrector and the tangent.
//!
//! # Keller's pseudo-arclength equations
//!
//! From an accepted point x₀ = (u₀, λ₀) with unit tangent t₀ (`‖t₀‖_W = 1`), the
//! predictor is x₀ + Δs t₀ and the corrector solves the n + 1 equations
//!
//! ```text
//!     G(u, λ) = 0,        N(x) = ⟨t₀, x − x₀⟩_W − Δs = 0
//! ```
//!
//! (Keller 1977): the new point lies on the hyperplane orthogonal to t₀ at distance
//! Δs. N is linear, so it holds exactly after the first Newton step. Newton's step
//! δx = (δu, δλ) solves the bordered system of [`super::bordered`]
//!
//! ```text
//!     [G_u     G_λ    ] [δu]     [G]
//!     [W_u t₀ᵤ  w_λ t₀λ] [δλ] = − [N],
//! ```
//!
//! non-singular on a regular branch, folds included (there G_u is singular but
//! G_λ ∉ range G_u and t₀ is not orthogonal to the null vector). The same rows with
//! `c = 0, d = 1` fix λ: the natural-parameter Newton used for the start point.
//! Iteration stops when the problem's [`residual_norm`](super::ContinuationProblem::residual_norm)
//! of G is below the tolerance, or when from the second iteration on it stagnates
//! (does not halve) within `floor_band` times the tolerance or below the problem's
//! [`residual_floor`](super::ContinuationProblem::residual_floor): the round-off
//! floor of a stiff problem, which no step can lower. From the second iteration on
//! (when N(x) = 0 holds, and holds along any part of the step) a Newton step taken
//! from a residual below `DAMPING_BELOW` that raises it is halved, up to
//! `DAMPING_TRIALS` times: on a stiff problem the full step of a corrector that is
//! nearly converged can overshoot (the deflated composite at t̄ = 1e-1 on level 3 of
//! validation/DEFLATION.md, on its branch back from the fold at v̄ = 0.6838, stalled
//! at v̄ = 0.6897: residuals 4.8e-8 → 1.8e-7 after two full steps, until the step
//! length fell below ds_min; with the halvings the same trace goes on; and the level-3
//! roll traced in ln t̄ from 1e-2 to 1e-5 with the vertex membrane rule and a fixed
//! anchor, which reached only t̄ = 2.35e-5 in 1000 steps, now ends at 1e-5 after 886,
//! median 2 Newton iterations per step). It is abandoned
//! (the step rejected) when the residual is non-finite, still grows from the second
//! iteration on after the halvings, or the iteration budget runs out.
//!
//! # The tangent
//!
//! At the corrected point the tangent solves `G_u t_u + G_λ t_λ = 0`; with
//! `z₁ = G_u⁻¹ G_λ` it is `t ∝ (−z₁, 1)`. It is computed as the solution of the
//! bordered system with the previous tangent as border,
//!
//! ```text
//!     [G_u      G_λ    ] t = [0]
//!     [W_u t₀ᵤ  w_λ t₀λ]     [1],
//! ```
//!
//! which is the same (−z₁, 1) up to the factor `1/(w_λ t₀λ − ⟨t₀ᵤ, z₁⟩_W)`, then
//! normalized in W. The last row makes `⟨t, t₀⟩_W > 0`: the orientation is kept by
//! construction, also through a fold, where t_λ changes sign while z₁ passes through
//! infinity (the bordered form stays well posed there, the explicit `(−z₁, 1)` does
//! not). At the start there is no previous tangent: the border `(0, 1)` gives
//! `t ∝ ±(−z₁, 1)` with the sign of the requested initial direction of λ.

use super::bordered::BorderedSystem;
use super::problem::{ContinuationProblem, InertiaInfo, Scaling};
use super::record::Rejection;
use super::space::{axpy, dot, Extended};

/// The linear row `n(x) = ⟨c, x⟩ − offset` (a plain dot product with the covector
/// c) that completes G to n + 1 equations.
pub(super) struct Hyperplane {
    c: Extended,
    offset: f64,
}

impl Hyperplane {
    /// `⟨t, x − base⟩_W = σ`.
    pub fn arclength(scaling: &Scaling, base: &Extended, t: &Extended, sigma: f64) -> Self {
        let c = scaling.covector(t);
        let offset = dot(&c.u, &base.u) + c.lambda * base.lambda + sigma;
        Hyperplane { c, offset }
    }

    /// `λ = lambda`.
    pub fn fixed_parameter(n: usize, lambda: f64) -> Self {
        let mut c = Extended::zeros(n);
        c.lambda = 1.0;
        Hyperplane { c, offset: lambda }
    }

    fn value(&self, x: &Extended) -> f64 {
        dot(&self.c.u, &x.u) + self.c.lambda * x.lambda - self.offset
    }
}

/// How to orient a tangent.
pub(super) enum Orientation<'a> {
    /// Positive W-product with this (the previous) tangent.
    Along(&'a Extended),
    /// At the start: the sign of t_λ.
    Parameter(f64),
}

/// An accepted point with its tangent and inertia.
#[derive(Clone, Debug)]
pub(super) struct Node {
    pub x: Extended,
    pub t: Extended,
    pub inertia: InertiaInfo,
    pub arclength: f64,
}

pub(super) struct Correction {
    pub iterations: usize,
}

/// The problem with the engine's workspace: one Newton iteration allocates nothing.
pub(super) struct Curve<'p, P: ContinuationProblem + ?Sized> {
    pub problem: &'p mut P,
    pub scaling: Scaling,
    pub n: usize,
    pub tolerance: f64,
    /// A residual stagnating within this factor of `tolerance` is converged (the
    /// round-off floor, [`super::Settings::floor_band`]).
    pub floor_band: f64,
    pub max_iterations: usize,
    pub refinement_steps: usize,
    bordered: BorderedSystem,
    g: Vec<f64>,
    g_lambda: Vec<f64>,
    /// The Newton step δu and the point it was taken from (the damped iterations).
    step: Vec<f64>,
    base: Extended,
}

/// Halvings of a Newton step tried, from the second corrector iteration on, before a
/// growing residual counts as divergence (module doc).
pub const DAMPING_TRIALS: usize = 4;

/// The largest residual whose Newton step is damped (module doc).
pub const DAMPING_BELOW: f64 = 1e-6;

impl<'p, P: ContinuationProblem + ?Sized> Curve<'p, P> {
    pub fn new(problem: &'p mut P, settings: &super::Settings) -> Self {
        let n = problem.dim();
        let scaling = problem.scaling();
        Curve {
            problem,
            scaling,
            n,
            tolerance: settings.tolerance,
            floor_band: settings.floor_band,
            max_iterations: settings.max_corrector_iterations,
            refinement_steps: settings.refinement_steps,
            bordered: BorderedSystem::new(n),
            g: vec![0.0; n],
            g_lambda: vec![0.0; n],
            step: vec![0.0; n],
            base: Extended::zeros(n),
        }
    }

    /// `residual_norm(G(x))`, the residual left in the workspace.
    pub fn residual_norm(&mut self, x: &Extended) -> Result<f64, Rejection> {
        self.problem.residual(&x.u, x.lambda, &mut self.g)?;
        Ok(self.problem.residual_norm(&self.g))
    }

    /// `G(x)` into `out`.
    pub fn residual_into(&mut self, x: &Extended, out: &mut [f64]) -> Result<(), Rejection> {
        self.problem.residual(&x.u, x.lambda, out)?;
        Ok(())
    }

    /// Newton on `[G; n] = 0` from `x` (module doc); `x` is left at the solution.
    pub fn correct(
        &mut self,
        x: &mut Extended,
        plane: &Hyperplane,
    ) -> Result<Correction, Rejection> {
        let mut previous = f64::INFINITY;
        // The residual at x when the damped step already evaluated it.
        let mut known = None;
        for iteration in 0.. {
            let residual = match known.take() {
                Some(r) => r,
                None => self.residual_norm(x)?,
            };
            if !residual.is_finite() {
                return Err(Rejection::NonFinite { iteration });
            }
            if residual <= self.tolerance {
                return Ok(Correction {
                    iterations: iteration,
                });
            }
            if iteration >= self.max_iterations {
                return Err(Rejection::MaxIterations {
                    iterations: iteration,
                    residual,
                });
            }
            // At the round-off floor (stagnating within `floor_band` of the
            // tolerance, or below the problem's own floor) the point is as converged
            // as the arithmetic allows; above it, stagnation is divergence.
            if iteration >= 2
                && residual <= (self.floor_band * self.tolerance).max(self.problem.residual_floor())
                && residual > 0.5 * previous
            {
                return Ok(Correction {
                    iterations: iteration,
                });
            }
            if iteration >= 2 && residual >= previous {
                return Err(Rejection::Diverged {
                    iteration,
                    residual,
                    previous,
                });
            }
            previous = residual;
            self.load_jacobian(x)?;
            self.g.iter_mut().for_each(|r| *r = -*r);
            let delta_lambda = self.bordered.solve(
                self.problem,
                &plane.c.u,
                plane.c.lambda,
                &mut self.g,
                -plane.value(x),
                self.refinement_steps,
            )?;
            if iteration == 0 || residual > DAMPING_BELOW {
                // The first step also puts x on the hyperplane; far from the
                // tolerance a step that overshoots is a step too long for the
                // branch (the step control shortens it), and a damped one could
                // slide onto a crossing branch: both taken whole.
                axpy(1.0, &self.g, &mut x.u);
                x.lambda += delta_lambda;
            } else {
                // From the second step on N(x) = 0 holds and stays so along the
                // step; a step that raises the residual is halved (module doc).
                self.step.copy_from_slice(&self.g);
                self.base.u.copy_from_slice(&x.u);
                self.base.lambda = x.lambda;
                let mut alpha = 1.0;
                for trial in 0..=DAMPING_TRIALS {
                    x.u.copy_from_slice(&self.base.u);
                    axpy(alpha, &self.step, &mut x.u);
                    x.lambda = self.base.lambda + alpha * delta_lambda;
                    if !x.is_finite() {
                        return Err(Rejection::NonFinite { iteration });
                    }
                    let r = self.residual_norm(x)?;
                    known = Some(r);
                    if r < residual || trial == DAMPING_TRIALS || !r.is_finite() {
                        break;
                    }
                    alpha *= 0.5;
                }
            }
            if !x.is_finite() {
                return Err(Rejection::NonFinite { iteration });
            }
        }
        unreachable!("the loop returns")
    }

    /// Factors `G_u` at x and sets the bordered column `G_λ`.
    fn load_jacobian(&mut self, x: &Extended) -> Result<InertiaInfo, Rejection> {
        let inertia = self.problem.prepare(&x.u, x.lambda)?;
        self.problem
            .d_residual_d_parameter(&x.u, x.lambda, &mut self.g_lambda)?;
        self.bordered.set_column(self.problem, &self.g_lambda)?;
        Ok(inertia)
    }

    /// `inertia` with the problem's own stability count at x
    /// ([`ContinuationProblem::stability`]), if it supplies one.
    pub fn with_stability(
        &mut self,
        x: &Extended,
        inertia: InertiaInfo,
    ) -> Result<InertiaInfo, Rejection> {
        let spectrum = self.problem.stability(&x.u, x.lambda, 0)?;
        Ok(InertiaInfo {
            stability: spectrum.map(|s| s.n_neg),
            ..inertia
        })
    }

    /// Factors `G_u` at x (nothing else).
    pub fn prepare(&mut self, x: &Extended) -> Result<InertiaInfo, Rejection> {
        Ok(self.problem.prepare(&x.u, x.lambda)?)
    }

    /// The unit tangent at x (module doc) and the inertia there; leaves `G_u(x)`
    /// prepared.
    pub fn tangent(
        &mut self,
        x: &Extended,
        orientation: Orientation<'_>,
    ) -> Result<(Extended, InertiaInfo), Rejection> {
        let inertia = self.load_jacobian(x)?;
        let (c, d, g) = match orientation {
            Orientation::Along(t0) => {
                let c = self.scaling.covector(t0);
                (c.u, c.lambda, 1.0)
            }
            Orientation::Parameter(sign) => (vec![0.0; self.n], 1.0, sign),
        };
        let mut t = Extended::zeros(self.n);
        t.lambda = self
            .bordered
            .solve(self.problem, &c, d, &mut t.u, g, self.refinement_steps)?;
        self.scaling.normalize(&mut t);
        if !t.is_finite() {
            return Err(Rejection::NonFinite { iteration: 0 });
        }
        Ok((t, inertia))
    }

    /// Solves the bordered system `[G_u b; cᵀ d] (y, η) = (f, g)` on the prepared
    /// factor, with an arbitrary column b (for the complement of a null vector).
    pub fn solve_bordered(
        &mut self,
        b: &[f64],
        c: &[f64],
        d: f64,
        f: &mut [f64],
        g: f64,
    ) -> Result<f64, Rejection> {
        self.bordered.set_column(self.problem, b)?;
        Ok(self
            .bordered
            .solve(self.problem, c, d, f, g, self.refinement_steps)?)
    }
}
