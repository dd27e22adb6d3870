//! Equilibria of the vesicle and branches of them.
//!
//! - [`stabilization`]: the fluid's tangential stabilization and its [`Anchor`];
//! - [`kkt`]: the KKT system of one state (LDLᵀ of the stabilized Hessian, Schur
//!   complement of the two constraints, inertia);
//! - [`newton`]: the globalized Newton driver on it, with stabilization levels;
//! - [`ale`]: the fluid's normal and its net's tangential balance solved at once
//!   (`fluid_motion = ale`);
//! - [`escape`]: leaving saddles along negative curvature;
//! - [`march`]: sequences of solves in v̄ (step rule, fallback policy, typed failures);
//! - [`trace`]: the vesicle as a continuation problem in v̄, for
//!   [`crate::numerics::continuation`].

pub mod ale;
pub mod escape;
pub mod kkt;
pub mod march;
pub mod newton;
pub mod stabilization;
pub mod trace;

pub use crate::numerics::linear::{
    FactorError, Inertia, Kernel, LinearSolverStats, SymmetricFactor,
};
pub use crate::numerics::ordering::Ordering;
pub use kkt::KktSystem;
pub use newton::{
    Equilibrium, EquilibriumKind, Failure, Iteration, Mode, NewtonSettings, NewtonSolver,
    SolveError, Timings, FLOOR_BAND,
};
pub use stabilization::{Anchor, Stabilization};
