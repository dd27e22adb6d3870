//! The Loop-subdivision limit surface as a finite-element basis (Cirak, Ortiz &
//! Schröder 2000).
//!
//! - [`box_spline`]: the 12 quartic basis functions of a regular patch (Stam 1998);
//! - [`rules`]: Loop's subdivision weights, shared by local and global refinement;
//! - [`patch`]: exact evaluation on any element, including those with corners of
//!   valence ≠ 6, by repeated local subdivision until the evaluation point lies in a
//!   regular sub-patch (exact: interior points need finitely many steps);
//! - [`refine`]: one global Loop subdivision step of a control mesh;
//! - [`quadrature`]: Dunavant rules on the parametric triangle;
//! - [`surface`]: per-mesh tables (control points and basis jets at quadrature points);
//! - [`integrals`]: area, volume, bending and Gauss–Bonnet integrals of a limit surface.

pub mod box_spline;
pub mod integrals;
pub mod patch;
pub mod quadrature;
pub mod refine;
pub mod rules;
pub mod sphere;
pub mod surface;

pub use box_spline::BasisJet;
pub use integrals::SurfaceIntegrals;
pub use quadrature::TriangleRule;
pub use surface::LoopSurface;
