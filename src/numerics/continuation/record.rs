//! What a trace records: accepted states, rejected steps, located special points,
//! and why it stopped. Everything but the O(n) vectors serializes to the JSON
//! summary; the vectors (solutions, null vectors) stay in memory for the caller
//! (the vesicle writes them to HDF5 from [`super::ContinuationProblem::accepted`]).

use super::problem::InertiaInfo;

/// One accepted state, without its solution vector.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StateSummary {
    pub step: usize,
    pub arclength: f64,
    pub lambda: f64,
    /// Length of the step that reached this state (0 for the start).
    pub ds: f64,
    pub corrector_iterations: usize,
    pub n_neg: Option<usize>,
    pub det_sign: Option<i8>,
    /// λ-component of the unit tangent (in the scaled norm).
    pub dlambda_ds: f64,
    /// Scaled norm of u, `sqrt(Σ wᵢ uᵢ²)`: the ordinate of a bifurcation diagram.
    pub u_norm: f64,
}

/// Why a step was rejected (it is retried with half the length).
#[derive(Clone, Debug, PartialEq, serde::Serialize, thiserror::Error)]
pub enum Rejection {
    #[error("corrector did not converge in {iterations} iterations (residual {residual:.3e})")]
    MaxIterations { iterations: usize, residual: f64 },
    #[error("corrector diverged at iteration {iteration} (residual {residual:.3e} after {previous:.3e})")]
    Diverged {
        iteration: usize,
        residual: f64,
        previous: f64,
    },
    #[error("non-finite residual or Newton step at corrector iteration {iteration}")]
    NonFinite { iteration: usize },
    #[error("the correction was {ratio:.2} step lengths long (a jump to another branch?)")]
    CorrectionTooLong { ratio: f64 },
    #[error("the tangent turned by {angle:.3} rad in one step (allowed {max_angle:.3})")]
    Angle { angle: f64, max_angle: f64 },
    #[error("the problem failed: {message}")]
    Problem { message: String },
}

impl From<super::problem::ProblemError> for Rejection {
    fn from(e: super::problem::ProblemError) -> Self {
        Rejection::Problem {
            message: e.to_string(),
        }
    }
}

/// A rejected step, for the summary.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RejectedStep {
    /// The accepted step it started from.
    pub from_step: usize,
    pub lambda: f64,
    pub ds: f64,
    pub reason: Rejection,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum SpecialKind {
    /// A limit point in λ: dλ/ds changes sign.
    Fold,
    /// An eigenvalue of `G_u` crosses zero while λ keeps its direction.
    BranchPoint,
}

/// A null vector of `G_u` at a located point, unit in the Euclidean norm, largest
/// entry positive.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct NullVector {
    #[serde(skip)]
    pub vector: Vec<f64>,
    /// `‖G_u φ‖`: zero for an exact null vector.
    pub residual: f64,
    /// `φᵀ G_u φ`: the signed eigenvalue for a symmetric `G_u`.
    pub rayleigh: f64,
}

/// A located fold or branch point.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SpecialPoint {
    pub kind: SpecialKind,
    /// The accepted step after which it was found (it lies between that step's
    /// predecessor and it).
    pub step: usize,
    pub lambda: f64,
    pub arclength: f64,
    /// Inertia on either side of the located point (the final bracket's ends).
    pub n_neg_before: Option<usize>,
    pub n_neg_after: Option<usize>,
    pub det_sign_before: Option<i8>,
    pub det_sign_after: Option<i8>,
    /// The test function at the point: dλ/ds (scaled) for a fold, the Ritz value
    /// of the crossing eigenvalue for a branch point.
    pub test_function: f64,
    /// Estimated error of `lambda`: the bracket's λ-width for a branch point, the
    /// quadratic estimate `(dλ/ds)² / 2|d²λ/ds²|` for a fold.
    pub lambda_error: f64,
    pub iterations: usize,
    /// Whether the tolerance was met (else: the best point after the iteration
    /// budget or a failed correction).
    pub located: bool,
    /// The null space of `G_u` at the point, smallest `‖G_u φ‖` first.
    pub null_vectors: Vec<NullVector>,
    #[serde(skip)]
    pub u: Vec<f64>,
    /// The traced branch's unit tangent at the point (scaled norm), in the direction
    /// of travel. At a branch point it is ill-determined in the null direction; it
    /// only identifies the traced branch among the two.
    #[serde(skip)]
    pub tangent_u: Vec<f64>,
    pub tangent_lambda: f64,
}

/// An inertia change between two accepted states that the located points do not
/// account for (a fold and a branch point in the same step).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CountChange {
    pub step: usize,
    pub lambda_before: f64,
    pub lambda_after: f64,
    pub indicator_before: i64,
    pub indicator_after: i64,
}

/// Why a trace ended normally.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum StopReason {
    /// Not finished (only seen inside a failure's partial trace).
    Running,
    MaxSteps,
    /// λ is outside `[lambda_min, lambda_max]` and moving away from it (the last
    /// state is outside; a start outside the range moving towards it goes on).
    ParameterBound,
    MaxArclength,
    /// The progress callback asked to stop.
    Cancelled,
}

/// A followed branch.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Trace {
    pub states: Vec<StateSummary>,
    /// The solution u of every state, when `Settings::keep_solutions`.
    #[serde(skip)]
    pub solutions: Vec<Vec<f64>>,
    pub accepted_steps: usize,
    pub rejected_steps: usize,
    pub rejections: Vec<RejectedStep>,
    pub folds: Vec<SpecialPoint>,
    pub branch_points: Vec<SpecialPoint>,
    pub unresolved: Vec<CountChange>,
    pub stop: StopReason,
    pub wall_s: f64,
}

impl Trace {
    pub(super) fn new() -> Self {
        Trace {
            states: Vec::new(),
            solutions: Vec::new(),
            accepted_steps: 0,
            rejected_steps: 0,
            rejections: Vec::new(),
            folds: Vec::new(),
            branch_points: Vec::new(),
            unresolved: Vec::new(),
            stop: StopReason::Running,
            wall_s: 0.0,
        }
    }

    pub(super) fn add_special(&mut self, point: SpecialPoint) {
        match point.kind {
            SpecialKind::Fold => self.folds.push(point),
            SpecialKind::BranchPoint => self.branch_points.push(point),
        }
    }
}

/// Shown to the progress callback after every accepted or rejected step.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Accepted steps so far (including this one if `accepted`).
    pub step: usize,
    /// λ of the new state (accepted) or of the state the step started from.
    pub lambda: f64,
    /// The step's length (for a rejected step: the length that failed).
    pub ds: f64,
    /// 0 for a rejected step.
    pub corrector_iterations: usize,
    pub accepted: bool,
    pub inertia: InertiaInfo,
    /// Why a rejected step was rejected (`None` when accepted).
    pub rejection: Option<Rejection>,
}

/// The progress callback's answer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    Continue,
    Stop,
}
