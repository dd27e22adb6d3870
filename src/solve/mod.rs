//! Equilibria: fill-reducing orderings ([`ordering`]), sparse symmetric
//! factorization with inertia ([`linear`]), the globalized Newton method on the
//! constrained (KKT) system ([`newton`]) and the homotopy on the constraint targets
//! ([`drive`]).

pub mod drive;
pub mod linear;
pub mod newton;
pub mod ordering;

pub use drive::Ramp;
pub use linear::{FactorError, Inertia, LinearSolverStats, SymmetricFactor};
pub use ordering::Ordering;
