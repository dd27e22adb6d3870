//! The continuation loop: predictor–corrector steps with step-length control,
//! detection after every accepted step, hooks, and branch switching.
//!
//! # Step control
//!
//! A step of length Δs from the accepted node (x₀, t₀) predicts x₀ + Δs t₀ and
//! corrects on the hyperplane `⟨t₀, x − x₀⟩_W = Δs` ([`super::curve`]). It is
//! rejected, and retried with Δs/2, when the corrector fails (no convergence within
//! the budget, growth of the residual, a non-finite value, an error of the
//! problem), when the correction is longer than `max_correction · Δs` (the
//! corrector jumped to another branch), or when the new tangent turns by more than
//! `max_angle` (the step overshot the curve's bends, where folds and branch points
//! hide). A Δs halved below `ds_min` ends the trace with
//! [`ContinuationError::StepTooSmall`], which carries the partial trace. After an
//! accepted step with k corrector iterations and tangent angle θ, the next step is
//! `Δs · min(k_target/k, θ_max/2θ)`, the factor clamped to [½, 2] (to [½, 1] right
//! after a rejection, so that the step does not grow straight back into it) and Δs
//! to [ds_min, ds_max]: few iterations mean the predictor was close and the step
//! can grow; a large turn means the curve bends and the step should shrink before
//! the angle test has to reject one.
//!
//! # Landing on a bound
//! With `land_on_bounds`, a step whose predictor would pass a finite bound λ_b of
//! `[lambda_min, lambda_max]` is shortened to Δs_b = (λ_b − λ₀)/t₀,λ, so that the
//! predictor lies on λ = λ_b, and corrected on the hyperplane λ = λ_b instead of the
//! arclength one: the last state is the equilibrium at the bound itself (a trace in
//! t̄ asked to end at 1e-2 ends at t̄ = 1e-2, not one step past it). The landing step
//! passes the angle test like any other; its correction is not compared with Δs_b
//! (which may be tiny); a re-correction after the problem changed keeps it at
//! λ = λ_b too. If it is rejected, the trace takes ordinary steps from there on and
//! ends past the bound, as without landing.
//!
//! # Order of work after an accepted step
//!
//! tangent and inertia at the new state (with the problem as it was during the
//! step) → detection and localization between the two states (same problem) →
//! progress callback → [`ContinuationProblem::accepted`] → if the problem changed,
//! re-correction and a new tangent and inertia, which the next interval's
//! detection starts from.

use super::curve::{Correction, Curve, Hyperplane, Node, Orientation};
use super::detect::special_points;
use super::problem::{
    AcceptedState, ContinuationProblem, InertiaInfo, ProblemChange, ProblemError, Scaling,
};
use super::record::{
    CountChange, Flow, Progress, RejectedStep, Rejection, SpecialKind, SpecialPoint, StateSummary,
    StopReason, Trace,
};
use super::space::Extended;
use super::switch::{new_tangent, SwitchDirection, SwitchFailure};
use super::Settings;

/// The result of the engine's calls.
pub type Result<T> = std::result::Result<T, ContinuationError>;
use std::time::Instant;

/// Failures of a continuation run.
#[derive(Debug, thiserror::Error)]
pub enum ContinuationError {
    /// A setting outside its range (the message has the form of every range error).
    #[error("{field} = {value} is outside the allowed range {allowed}")]
    Setting {
        field: &'static str,
        value: String,
        allowed: &'static str,
    },
    /// The problem failed outside a step's correction (where it would reject the step).
    #[error(transparent)]
    Problem(#[from] ProblemError),
    #[error("the start point has {found} unknowns, the problem {expected}")]
    Dimension { expected: usize, found: usize },
    #[error("the problem's arclength scaling is invalid: {problem}")]
    Scaling { problem: &'static str },
    #[error("the start point at λ = {lambda} did not converge: {rejection}")]
    Start { lambda: f64, rejection: Rejection },
    #[error(
        "continuation failed at λ = {lambda} (arclength {arclength}, after {accepted} accepted \
         steps): the step fell below ds_min = {ds_min}; last rejection: {rejection}"
    )]
    StepTooSmall {
        lambda: f64,
        arclength: f64,
        ds_min: f64,
        accepted: usize,
        rejection: Rejection,
        /// Everything accepted before the failure.
        trace: Box<Trace>,
    },
    #[error(
        "re-correcting the state at λ = {lambda} after the problem changed failed: {rejection}"
    )]
    Recorrection { lambda: f64, rejection: Rejection },
    #[error("branch switching needs a branch point, not a {kind:?}")]
    NotABranchPoint { kind: SpecialKind },
    #[error("branch switching at λ = {lambda}: {reason}")]
    Switch { lambda: f64, reason: SwitchFailure },
}

/// `+` or `−`: the initial direction of λ ([`Continuation::trace`]) or the side of
/// the new branch ([`Continuation::switch_branch`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sign {
    Plus,
    Minus,
}

impl Sign {
    pub fn value(self) -> f64 {
        match self {
            Sign::Plus => 1.0,
            Sign::Minus => -1.0,
        }
    }
}

/// The pseudo-arclength engine on one problem.
pub struct Continuation<'p, P: ContinuationProblem + ?Sized> {
    curve: Curve<'p, P>,
    settings: Settings,
}

fn check_scaling(scaling: &Scaling, n: usize) -> Result<()> {
    let problem = if scaling.u.len() != n {
        "it must have one weight per unknown"
    } else if scaling.u.iter().any(|w| !(w.is_finite() && *w >= 0.0)) {
        "the weights of u must be finite and ≥ 0"
    } else if !(scaling.lambda.is_finite() && scaling.lambda > 0.0) {
        "the weight of λ must be finite and > 0"
    } else {
        return Ok(());
    };
    Err(ContinuationError::Scaling { problem })
}

impl<'p, P: ContinuationProblem + ?Sized> Continuation<'p, P> {
    pub fn new(problem: &'p mut P, settings: Settings) -> Result<Self> {
        settings.check()?;
        let curve = Curve::new(problem, &settings);
        check_scaling(&curve.scaling, curve.n)?;
        Ok(Continuation { curve, settings })
    }

    pub fn problem(&mut self) -> &mut P {
        self.curve.problem
    }

    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Follows the branch through `(u0, λ0)` (corrected at fixed λ0 first), leaving
    /// with λ increasing (`Sign::Plus`) or decreasing.
    pub fn trace(
        &mut self,
        u0: &[f64],
        lambda0: f64,
        direction: Sign,
        mut progress: impl FnMut(&Progress) -> Flow,
    ) -> Result<Trace> {
        let start = Instant::now();
        if u0.len() != self.curve.n {
            return Err(ContinuationError::Dimension {
                expected: self.curve.n,
                found: u0.len(),
            });
        }
        let mut x = Extended {
            u: u0.to_vec(),
            lambda: lambda0,
        };
        let start_error = |rejection| ContinuationError::Start {
            lambda: lambda0,
            rejection,
        };
        let plane = Hyperplane::fixed_parameter(self.curve.n, lambda0);
        let correction = self.curve.correct(&mut x, &plane).map_err(start_error)?;
        let (t, inertia) = self
            .curve
            .tangent(&x, Orientation::Parameter(direction.value()))
            .map_err(start_error)?;
        let inertia = self.stability_of(&x, inertia).map_err(start_error)?;
        let node = Node {
            x,
            t,
            inertia,
            arclength: 0.0,
        };
        self.run(
            node,
            correction.iterations,
            self.settings.ds,
            start,
            &mut progress,
        )
    }

    /// Leaves the branch point `point` (of a trace on this problem) along a new
    /// branch, on the side `side` of its direction, with a first step of length `ds`
    /// (scaled norm, ≥ ds_min; halved on failure), and follows it.
    ///
    /// The direction ([`SwitchDirection`]) is that of the algebraic bifurcation
    /// equation, a null vector (a symmetry-breaking pitchfork), or any vector (one
    /// mode of a near-double pair, or a combination); `Sign::Plus` is the side where
    /// the null vector's component is positive (null vectors have their largest
    /// entry positive), or along a custom vector. The first step's corrector works
    /// on the hyperplane orthogonal to that direction at distance ds from the point.
    pub fn switch_branch(
        &mut self,
        point: &SpecialPoint,
        direction: SwitchDirection<'_>,
        side: Sign,
        ds: f64,
        mut progress: impl FnMut(&Progress) -> Flow,
    ) -> Result<Trace> {
        let start = Instant::now();
        if point.kind != SpecialKind::BranchPoint {
            return Err(ContinuationError::NotABranchPoint { kind: point.kind });
        }
        let failure = |reason| ContinuationError::Switch {
            lambda: point.lambda,
            reason,
        };
        if point.u.len() != self.curve.n {
            return Err(ContinuationError::Dimension {
                expected: self.curve.n,
                found: point.u.len(),
            });
        }
        if !(ds.is_finite() && ds >= self.settings.ds_min) {
            return Err(ContinuationError::Setting {
                field: "switch_branch.ds",
                value: ds.to_string(),
                allowed: "finite and ≥ ds_min",
            });
        }
        let x_star = Extended {
            u: point.u.clone(),
            lambda: point.lambda,
        };
        let mut t = new_tangent(
            &mut self.curve,
            point,
            &x_star,
            direction,
            self.settings.bifurcation_difference_step,
        )
        .map_err(failure)?;
        t.scale(side.value());
        let kernel = free_directions(&self.curve.scaling, point, &t);
        let mut ds = ds;
        let (node, correction) = loop {
            match self.step_along(&x_star, &t, 0.0, ds, &kernel) {
                Ok((node, correction, _)) => break (node, correction),
                Err(rejection) if ds / 2.0 < self.settings.ds_min => {
                    return Err(failure(SwitchFailure::Correction(rejection)))
                }
                Err(_) => ds /= 2.0,
            }
        };
        // Go on with the step length that worked.
        self.run(node, correction.iterations, ds, start, &mut progress)
    }

    /// One predictor–corrector step from (x0, t0) (module doc).
    fn step(
        &mut self,
        x0: &Extended,
        t0: &Extended,
        arclength0: f64,
        ds: f64,
    ) -> std::result::Result<(Node, Correction, f64), Rejection> {
        self.step_along(x0, t0, arclength0, ds, &[])
    }

    /// The bound that a step of length `ds` from `current` would pass, and the
    /// step length that ends on it (module doc, "Landing on a bound").
    fn landing(&self, current: &Node, ds: f64) -> Option<(f64, f64)> {
        let s = &self.settings;
        let (lambda, rate) = (current.x.lambda, current.t.lambda);
        let predicted = lambda + ds * rate;
        let bound = if rate > 0.0 && predicted > s.lambda_max && lambda < s.lambda_max {
            s.lambda_max
        } else if rate < 0.0 && predicted < s.lambda_min && lambda > s.lambda_min {
            s.lambda_min
        } else {
            return None;
        };
        Some((bound, (bound - lambda) / rate))
    }

    /// A step of length `ds` from (x₀, t₀) corrected at λ = `bound`.
    fn land(
        &mut self,
        x0: &Extended,
        t0: &Extended,
        arclength0: f64,
        (bound, ds): (f64, f64),
    ) -> std::result::Result<(Node, Correction, f64), Rejection> {
        let mut x = x0.clone();
        x.add_scaled(ds, t0);
        // Exactly on the bound, whatever the rounding of λ₀ + Δs t₀,λ.
        x.lambda = bound;
        let plane = Hyperplane::fixed_parameter(x.u.len(), bound);
        let correction = self.curve.correct(&mut x, &plane)?;
        let (node, angle) = self.corrected_node(x, t0, arclength0 + ds, true)?;
        Ok((node, correction, angle))
    }

    /// The node at the corrected point `x` of a step from tangent `t0`: its tangent
    /// (oriented along `t0`), the angle between them, rejected above `max_angle` when
    /// `check_angle`, and its inertia.
    fn corrected_node(
        &mut self,
        x: Extended,
        t0: &Extended,
        arclength: f64,
        check_angle: bool,
    ) -> std::result::Result<(Node, f64), Rejection> {
        let (t, inertia) = self.curve.tangent(&x, Orientation::Along(t0))?;
        let angle = self.curve.scaling.angle(t0, &t);
        if check_angle && angle > self.settings.max_angle {
            return Err(Rejection::Angle {
                angle,
                max_angle: self.settings.max_angle,
            });
        }
        let inertia = self.stability_of(&x, inertia)?;
        let node = Node {
            x,
            t,
            inertia,
            arclength,
        };
        Ok((node, angle))
    }

    /// [`Self::step`], with the correction's length measured without its components
    /// along the W-orthonormal directions `free` (at a branch point:
    /// [`free_directions`]) and, when there are such directions, no limit on the
    /// tangent's turn.
    fn step_along(
        &mut self,
        x0: &Extended,
        t0: &Extended,
        arclength0: f64,
        ds: f64,
        free: &[Extended],
    ) -> std::result::Result<(Node, Correction, f64), Rejection> {
        let mut x = x0.clone();
        x.add_scaled(ds, t0);
        let predictor = x.clone();
        let plane = Hyperplane::arclength(&self.curve.scaling, x0, t0, ds);
        let correction = self.curve.correct(&mut x, &plane)?;
        let mut moved = x.clone();
        moved.add_scaled(-1.0, &predictor);
        for f in free {
            let along = self.curve.scaling.dot(f, &moved);
            moved.add_scaled(-along, f);
        }
        let ratio = self.curve.scaling.norm(&moved) / ds;
        if ratio > self.settings.max_correction {
            return Err(Rejection::CorrectionTooLong { ratio });
        }
        // Leaving a branch point, t0 is the null vector at the located point, not the
        // new branch's tangent: only the correction's length is checked.
        let (node, angle) = self.corrected_node(x, t0, arclength0 + ds, free.is_empty())?;
        Ok((node, correction, angle))
    }

    fn run(
        &mut self,
        mut current: Node,
        start_iterations: usize,
        mut ds: f64,
        start: Instant,
        progress: &mut impl FnMut(&Progress) -> Flow,
    ) -> Result<Trace> {
        let settings = self.settings;
        let mut trace = Trace::new();
        self.accept(
            &mut current,
            0,
            0.0,
            start_iterations,
            Vec::new(),
            None,
            &mut trace,
        )?;
        // Whether the step being tried was shortened by a rejection.
        let mut shortened = false;
        // A rejected landing is not tried again (module doc).
        let mut may_land = settings.land_on_bounds;
        loop {
            if let Some(stop) = self.stop_reason(&current, &trace) {
                trace.stop = stop;
                break;
            }
            let step = trace.accepted_steps + 1;
            let landing = self.landing(&current, ds).filter(|_| may_land);
            let attempt = match landing {
                Some(landing) => self.land(&current.x, &current.t, current.arclength, landing),
                None => self.step(&current.x, &current.t, current.arclength, ds),
            };
            let flow = match attempt {
                Ok((mut next, correction, angle)) => {
                    let detected =
                        special_points(&mut self.curve, &current, &next, &settings, step);
                    trace.accepted_steps = step;
                    let flow = progress(&Progress {
                        step,
                        lambda: next.x.lambda,
                        ds,
                        corrector_iterations: correction.iterations,
                        accepted: true,
                        inertia: next.inertia,
                        rejection: None,
                    });
                    self.accept(
                        &mut next,
                        step,
                        ds,
                        correction.iterations,
                        detected.points,
                        detected.unresolved,
                        &mut trace,
                    )?;
                    current = next;
                    ds = self.next_ds(ds, correction.iterations, angle, shortened);
                    shortened = false;
                    flow
                }
                Err(rejection) => {
                    may_land &= landing.is_none();
                    trace.rejected_steps += 1;
                    trace.rejections.push(RejectedStep {
                        from_step: step - 1,
                        lambda: current.x.lambda,
                        ds,
                        reason: rejection.clone(),
                    });
                    let flow = progress(&Progress {
                        step: step - 1,
                        lambda: current.x.lambda,
                        ds,
                        corrector_iterations: 0,
                        accepted: false,
                        inertia: current.inertia,
                        rejection: Some(rejection.clone()),
                    });
                    ds /= 2.0;
                    shortened = true;
                    if ds < settings.ds_min {
                        trace.wall_s = start.elapsed().as_secs_f64();
                        return Err(ContinuationError::StepTooSmall {
                            lambda: current.x.lambda,
                            arclength: current.arclength,
                            ds_min: settings.ds_min,
                            accepted: trace.accepted_steps,
                            rejection,
                            trace: Box::new(trace),
                        });
                    }
                    flow
                }
            };
            if flow == Flow::Stop {
                trace.stop = StopReason::Cancelled;
                break;
            }
        }
        trace.wall_s = start.elapsed().as_secs_f64();
        Ok(trace)
    }

    /// `inertia` with the problem's stability count at an accepted point, when
    /// branch points are detected (module doc of [`super::problem`]).
    fn stability_of(
        &mut self,
        x: &Extended,
        inertia: InertiaInfo,
    ) -> std::result::Result<InertiaInfo, Rejection> {
        if self.settings.detect_branch_points {
            self.curve.with_stability(x, inertia)
        } else {
            Ok(inertia)
        }
    }

    fn stop_reason(&self, current: &Node, trace: &Trace) -> Option<StopReason> {
        let s = &self.settings;
        let (lambda, rate) = (current.x.lambda, current.t.lambda);
        // A landed state is on the bound (equality), an overshooting one past it.
        let at_min = lambda < s.lambda_min || (s.land_on_bounds && lambda == s.lambda_min);
        let at_max = lambda > s.lambda_max || (s.land_on_bounds && lambda == s.lambda_max);
        if (at_min && rate < 0.0) || (at_max && rate > 0.0) {
            Some(StopReason::ParameterBound)
        } else if current.arclength >= s.max_arclength {
            Some(StopReason::MaxArclength)
        } else if trace.accepted_steps >= s.max_steps {
            Some(StopReason::MaxSteps)
        } else {
            None
        }
    }

    fn next_ds(&self, ds: f64, iterations: usize, angle: f64, shortened: bool) -> f64 {
        let s = &self.settings;
        let by_iterations = s.target_iterations as f64 / iterations.max(1) as f64;
        let by_angle = if angle > 0.0 {
            0.5 * s.max_angle / angle
        } else {
            f64::INFINITY
        };
        let largest = if shortened { 1.0 } else { 2.0 };
        (ds * by_iterations.min(by_angle).clamp(0.5, largest)).clamp(s.ds_min, s.ds_max)
    }

    /// Records the node, runs the problem's hook, and refreshes the node if the
    /// problem changed (module doc of [`super::problem`]).
    #[allow(clippy::too_many_arguments)]
    fn accept(
        &mut self,
        node: &mut Node,
        step: usize,
        ds: f64,
        iterations: usize,
        special: Vec<SpecialPoint>,
        unresolved: Option<CountChange>,
        trace: &mut Trace,
    ) -> Result<()> {
        let scaling = &self.curve.scaling;
        let u_norm = scaling
            .u
            .iter()
            .zip(&node.x.u)
            .map(|(w, x)| w * x * x)
            .sum::<f64>()
            .sqrt();
        trace.states.push(StateSummary {
            step,
            arclength: node.arclength,
            lambda: node.x.lambda,
            ds,
            corrector_iterations: iterations,
            n_neg: node.inertia.count(),
            det_sign: node.inertia.det_sign,
            dlambda_ds: node.t.lambda,
            u_norm,
        });
        if self.settings.keep_solutions {
            trace.solutions.push(node.x.u.clone());
        }
        let change = self.curve.problem.accepted(&AcceptedState {
            step,
            u: &node.x.u,
            lambda: node.x.lambda,
            tangent_u: &node.t.u,
            tangent_lambda: node.t.lambda,
            arclength: node.arclength,
            inertia: node.inertia,
            special_points: &special,
        })?;
        special.into_iter().for_each(|p| trace.add_special(p));
        trace.unresolved.extend(unresolved);
        let scaling = self.curve.problem.scaling();
        check_scaling(&scaling, self.curve.n)?;
        self.curve.scaling = scaling;
        self.curve.scaling.normalize(&mut node.t);
        if change == ProblemChange::Changed {
            let recorrection = |rejection| ContinuationError::Recorrection {
                lambda: node.x.lambda,
                rejection,
            };
            // A landed state stays on its bound (module doc).
            let s = &self.settings;
            let lambda = node.x.lambda;
            let plane = match s.land_on_bounds && (lambda == s.lambda_min || lambda == s.lambda_max)
            {
                true => Hyperplane::fixed_parameter(node.x.u.len(), lambda),
                false => Hyperplane::arclength(&self.curve.scaling, &node.x, &node.t, 0.0),
            };
            let mut x = node.x.clone();
            self.curve.correct(&mut x, &plane).map_err(recorrection)?;
            let (t, inertia) = self
                .curve
                .tangent(&x, Orientation::Along(&node.t))
                .map_err(recorrection)?;
            node.x = x;
            node.t = t;
            // The stability count stays that of the state shown to the problem: the
            // re-correction only follows the problem's change (module doc of
            // [`super::problem`]), and a second count would cost a factorization.
            node.inertia = InertiaInfo {
                stability: node.inertia.stability,
                ..inertia
            };
        }
        Ok(())
    }
}

/// The directions along which the first corrector from a branch point may move
/// freely, W-orthonormalized against the new direction `t`:
///
/// - the traced branch's tangent at the point: when branch points are located on
///   the problem's own stability count rather than on `G_u`, the singular point of
///   `G_u` can lie a little along the traced branch from the located one (the
///   vesicle's count is a Galerkin restriction of its stabilized `G_u`: measured
///   3.7e-3 in v̄ for the fluid oblate's m = 2 pair on icosphere level 2), and the
///   hyperplane at distance ds along the null vector meets the new branch there;
/// - the other null vectors whose eigenvalue equals that of the one nearest `t` to
///   1 % (a kernel kept degenerate by a symmetry of the mesh, e.g. the m = 2 pair of
///   an axisymmetric vesicle about a 5-fold axis of the icosphere), along which the
///   new branch is a family of solutions (an orbit).
///
/// The first step's correction is measured without these components
/// ([`Continuation::switch_branch`]); the old branch itself cannot be reached on
/// that hyperplane (its null-vector component is zero).
fn free_directions(scaling: &Scaling, point: &SpecialPoint, t: &Extended) -> Vec<Extended> {
    let as_direction = |v: &[f64]| Extended {
        u: v.to_vec(),
        lambda: 0.0,
    };
    let along_t = |v: &[f64]| {
        let d = as_direction(v);
        scaling.dot(&d, t).abs() / scaling.norm(&d)
    };
    let chosen = point
        .null_vectors
        .iter()
        .max_by(|a, b| along_t(&a.vector).total_cmp(&along_t(&b.vector)));
    let mut candidates = Vec::new();
    if point.tangent_u.len() == t.u.len() {
        candidates.push(Extended {
            u: point.tangent_u.clone(),
            lambda: point.tangent_lambda,
        });
    }
    if let Some(chosen) = chosen {
        for v in &point.null_vectors {
            let (a, b) = (v.rayleigh, chosen.rayleigh);
            if !std::ptr::eq(v, chosen) && (a - b).abs() <= 1e-2 * a.abs().max(b.abs()) {
                candidates.push(as_direction(&v.vector));
            }
        }
    }
    let mut basis: Vec<Extended> = vec![t.clone()];
    let mut free = Vec::new();
    for mut f in candidates {
        let size = scaling.norm(&f);
        for q in &basis {
            let along = scaling.dot(q, &f) / scaling.dot(q, q);
            f.add_scaled(-along, q);
        }
        if scaling.norm(&f) > 1e-8 * size {
            scaling.normalize(&mut f);
            basis.push(f.clone());
            free.push(f);
        }
    }
    free
}
