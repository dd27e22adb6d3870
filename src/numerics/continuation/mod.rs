//! Pseudo-arclength continuation of `G(u, λ) = 0`: follows a branch of solutions
//! through folds, detects and locates folds and branch points, and switches
//! branches — on any problem that can factor its Jacobian `G_u` and solve with it
//! ([`ContinuationProblem`]). The engine never forms or factors a bordered matrix
//! and never holds a dense Jacobian: every extra row is eliminated against the
//! problem's own factorization, so a large sparse `G_u` (the vesicle's KKT matrix,
//! solved by LDLᵀ of K and a Schur complement) costs one factorization per Newton
//! iteration and a few solves.
//!
//! Modules, in the order of the algorithm:
//! - [`problem`]: the trait, the scaling of the arclength norm, inertia, hooks;
//! - [`bordered`]: the bordered system `[G_u b; cᵀ d]` by block elimination with
//!   iterative refinement (the derivation, and why it stays accurate at a fold);
//! - [`curve`]: Keller's pseudo-arclength corrector and the oriented tangent;
//! - [`engine`]: step control, rejection, hooks, the run loop ([`Continuation`]);
//! - [`detect`]: fold and branch-point detection and localization;
//! - [`nullspace`]: null vectors by (block) inverse iteration on the factor;
//! - [`switch`]: the algebraic bifurcation equation and branch switching;
//! - [`record`]: the trace and its JSON summary;
//! - [`samples`]: small analytic problems with known answers, for the tests.
//!
//! The vesicle's Newton-KKT system as such a problem is `vesicle::solve::trace`;
//! where the energies of two traced branches cross is `vesicle::analysis::crossing`.
//!
//! Typical use: build a [`Continuation`] on the problem with [`Settings`], call
//! [`Continuation::trace`] from a solution, read the [`Trace`]'s folds and branch
//! points, and call [`Continuation::switch_branch`] at a branch point to follow
//! the new branch.

pub mod bordered;
pub mod curve;
pub mod detect;
pub mod engine;
pub mod nullspace;
pub mod problem;
pub mod record;
pub mod samples;
pub mod settings;
pub mod space;
pub mod switch;

pub use engine::{Continuation, ContinuationError, Result, Sign};
pub use problem::{
    AcceptedState, ContinuationProblem, InertiaInfo, ProblemChange, ProblemError, Scaling, Spectrum,
};
pub use record::{
    CountChange, Flow, NullVector, Progress, RejectedStep, Rejection, SpecialKind, SpecialPoint,
    StateSummary, StopReason, Trace,
};
pub use settings::{LocateSettings, Settings};
pub use space::Extended;
pub use switch::{SwitchDirection, SwitchFailure};
