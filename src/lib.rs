//! `vesicle`: equilibrium shapes, energies and stability of lipid vesicles carrying a
//! solid domain, discretized with C1 Loop-subdivision thin-shell elements
//! (Cirak, Ortiz & Schröder 2000).
//!
//! Layers, each trusting only the ones above it in this list:
//! - [`mesh`]: validated closed control meshes, icospheres, solid-domain labelling;
//! - [`subdivision`]: the exact Loop limit-surface basis and quadrature tables;
//! - [`geometry`]: metric, normal and curvatures from the local jet;
//! - [`energy`]: energy densities of the jet with exact gradients and Hessians;
//! - [`assembly`]: element loops into a fixed sparse pattern;
//! - [`model`]: the vesicle: solid reference state and energy integrands on the mesh,
//!   and its limit surface sampled for output;
//! - [`solve`]: the Newton-KKT solver;
//! - [`continuation`]: a generic pseudo-arclength engine (folds, branch points,
//!   branch switching) on any problem that can factor its Jacobian;
//! - [`stability`]: lowest eigenvalues of the constrained Hessian and the count n_neg;
//! - [`io`]: files: scenes, atomic writes, the HDF5 run file and its XDMF sidecar.
//!
//! - [`analysis`]: shape features and class of a state's solid domain.
//!
//! Beside them, [`render`] draws shapes and branch plots as PNG (it needs only plain
//! arrays of positions, triangles and values).

pub mod analysis;
pub mod assembly;
pub mod campaign;
pub mod continuation;
pub mod energy;
pub mod error;
pub mod geometry;
pub mod io;
pub mod mesh;
pub mod model;
pub mod random;
pub mod render;
pub mod report;
pub mod solve;
pub mod stability;
pub mod subdivision;
pub mod validation;
