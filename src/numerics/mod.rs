//! Domain-free numerics: nothing here knows of vesicles, meshes or energies.
//!
//! - [`random`]: a seeded random source for reproducible checks and start vectors;
//! - [`ordering`]: fill-reducing orderings (nested dissection by METIS, AMD);
//! - [`linear`]: sparse symmetric LDLᵀ factorization with inertia (faer);
//! - [`general`]: sparse LU of a general square matrix (faer);
//! - [`supernodal`]: its numeric supernodal factorization, parallel over subtrees;
//! - [`lanczos`]: thick-restart Lanczos for the extreme eigenvalues of an operator
//!   self-adjoint in a diagonal inner product;
//! - [`roots`]: bracketed scalar root finding (Illinois regula falsi);
//! - [`two_by_two`]: the solve and the inertia of a dense 2×2 system;
//! - [`continuation`]: pseudo-arclength continuation of `G(u, λ) = 0` with fold and
//!   branch-point detection and branch switching, on any problem that can factor
//!   its Jacobian.

pub mod continuation;
pub mod general;
pub mod lanczos;
pub mod linear;
pub mod ordering;
pub mod random;
pub mod roots;
pub mod supernodal;
pub mod two_by_two;
