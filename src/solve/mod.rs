//! Equilibria: sparse symmetric factorization with inertia ([`linear`]) and the
//! Newton method on the constrained (KKT) system ([`newton`]).

pub mod linear;
pub mod newton;

pub use linear::{FactorError, Inertia, SymmetricFactor};
