//! `vesicle`: equilibrium shapes, energies and stability of lipid vesicles carrying a
//! solid domain, discretized with C1 Loop-subdivision thin-shell elements
//! (Cirak, Ortiz & Schröder 2000).
//!
//! # Layers
//!
//! Each module uses only the modules listed before it (checked by tests/layers.rs,
//! which reads the list below):
//!
//! 1. [`numerics`]: domain-free numerics: random source, Lanczos, root finding, the
//!    pseudo-arclength continuation engine;
//! 2. [`files`]: atomic file writes; [`checks`]: range checks of inputs;
//! 3. [`geometry`]: metric, normal and curvatures from the local jet;
//! 4. [`mesh`]: validated closed control meshes, icospheres, solid-domain labelling;
//! 5. [`subdivision`]: the exact Loop limit-surface basis, quadrature tables and
//!    surface integrals;
//! 6. [`energy`]: energy densities of the jet with exact gradients and Hessians;
//! 7. [`assembly`]: element loops into a fixed sparse pattern;
//! 8. [`model`]: the vesicle (parameters, solid reference, terms, reduced units), its
//!    state and constraint targets, and its limit surface sampled for output;
//! 9. [`stability`]: lowest eigenvalues of the constrained Hessian and the count n_neg;
//! 10. [`solve`]: sparse LDLᵀ with inertia, the KKT system, the Newton driver, the
//!     homotopy on the targets and the vesicle as a continuation problem;
//! 11. [`io`]: scene files, the HDF5 run file and its XDMF sidecar;
//! 12. [`analysis`]: shape features and class of a state's solid domain, energy
//!     crossings of traced branches;
//! 13. [`validation`]: independent references (axisymmetric fluid vesicles);
//! 14. [`render`]: pictures and plots from plain arrays;
//! 15. [`error`]: the crate-wide error, which every layer's own error converts into;
//! 16. [`campaign`]: parameter studies as planned jobs, run locally or as Slurm job
//!     arrays, and collected into tables.
//!
//! The validation studies behind `vesicle validate` are an application of this API
//! and live in the program (src/studies), not here.
//!
//! # Example
//!
//! The equilibrium of a pure-fluid vesicle at reduced volume v̄ = 0.9 on the level-2
//! icosphere, from a prolate start:
//!
//! ```
//! use vesicle::mesh::icosphere;
//! use vesicle::model::{Parameters, Targets, Vesicle};
//! use vesicle::solve::{NewtonSettings, NewtonSolver};
//!
//! # fn main() -> vesicle::error::Result<()> {
//! let mesh = icosphere(2)?.ellipsoid(1.5);
//! let vesicle = Vesicle::new(&mesh, Parameters::default())?;
//! let mut solver = NewtonSolver::new(&vesicle, NewtonSettings::default())?;
//! let start = solver.start_at(&mesh.vertices);
//! let eq = solver.solve(start, Targets::at(&vesicle, 0.9))?;
//! assert!(eq.last.residual < 1e-10);
//! println!("Ē = {:.6}", vesicle.reduced.energy(eq.energies.bending));
//! # Ok(())
//! # }
//! ```

pub mod numerics;

pub mod files;

pub mod checks;

pub mod geometry;

pub mod mesh;

pub mod subdivision;

pub mod energy;

pub mod assembly;

pub mod model;

pub mod stability;

pub mod solve;

pub mod io;

pub mod analysis;
pub mod validation;

pub mod render;

pub mod error;

pub mod campaign;
