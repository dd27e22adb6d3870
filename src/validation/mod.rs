//! Independent references against which the finite-element solver is validated.
//!
//! Nothing here uses the mesh, subdivision or assembly layers: a reference that
//! shared code with the solver it checks would not be independent.
//! - [`axisymmetric`]: spectrally accurate up-down symmetric equilibria of pure-fluid
//!   vesicles (the prolate and oblate branches of Seifert, Berndl & Lipowsky 1991),
//!   with energies, tensions and pressures in reduced units.

pub mod axisymmetric;
