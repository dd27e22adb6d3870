//! Shape analysis of a state's solid domain: the features that tell the paper's shape
//! classes apart (roll, edge-fold, polygonal-fold, crumple, wrinkle, cap; the paper's
//! Sec. V and appendix B) and the class itself, with margins.
//!
//! Everything is measured on the exact Loop limit surface of the state's control
//! points, in the solid's *material* coordinates: the solid is Lagrangian, so each of
//! its points keeps the reference radius r ∈ [0, W] and azimuth φ it has on the flat
//! reference disc (W = sqrt(A_s0/π); [`frame`]), and a field f(r, φ) of the deformed
//! surface is evaluated at a fixed material point by locating it once in the
//! reference ([`material`]). The features, one module each:
//!
//! - [`curvature`]: ⟨|H|⟩R, ⟨|K|⟩R² (area averages over the solid), the mean curvature
//!   tensor's principal bends and most bent direction ψ, and the normal's total
//!   turning angle Θ along ψ;
//! - [`deflection`]: the normal deflection w(r, φ) relative to the axisymmetric fit
//!   on 24 material circles, its angular spectrum a_m(r) ([`fourier`]), the wrinkle
//!   amplitude and slope profiles, the wrinkle zone L/W and the wrinkle number m;
//! - [`boundary`]: the curvature profile on the fluid side of the rim against the
//!   material azimuth, and its peaks;
//! - [`crumples`]: the number of localized high-|K| regions at the rim;
//! - E_strain/E from the vesicle's energies at the state;
//! - [`classify`]: the documented decision tree and the margins of its decisions.
//!
//! Beside the features of one state, [`crossing`] finds where the energies of two
//! traced branches cross (a first-order transition).
//!
//! R is the run's R = sqrt(A/4π), A = A_f0 + A_s0, so features of different runs
//! compare in the reduced units of docs/conventions.md.

pub mod boundary;
pub mod classify;
pub mod crossing;
pub mod crumples;
pub mod curvature;
pub mod deflection;
pub mod fourier;
pub mod frame;
pub mod material;

use crate::geometry::GeometryError;
use crate::model::Vesicle;
use crate::subdivision::patch::PatchError;
use nalgebra::Vector3;

pub use classify::{Classification, ShapeClass};

/// Why a state cannot be analysed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    #[error(
        "no solid domain: the vesicle is a pure fluid, and the shape analysis measures the solid"
    )]
    NoSolidDomain,
    #[error("{path}: no solid domain: the run is of a pure-fluid vesicle, and the shape analysis measures the solid")]
    NoSolidInRun { path: String },
    #[error("the solid's reference is degenerate in element {element} (zero-area reference map)")]
    DegenerateReference { element: usize },
    #[error("evaluating the limit surface: {0}")]
    Patch(#[from] PatchError),
    #[error("the state's limit surface is degenerate on the solid: {0}")]
    Geometry(#[from] GeometryError),
}

/// Every feature of one state (module doc).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Analysis {
    /// The class, the decisions on its path and their smallest margin.
    pub classification: Classification,
    /// W, the reference solid radius, in mesh units and as W/R.
    pub solid_radius: f64,
    pub solid_radius_over_r: f64,
    /// E_strain / (E_bend + E_strain).
    pub strain_fraction: f64,
    pub curvature: curvature::SolidCurvature,
    pub deflection: deflection::Deflection,
    pub rim: boundary::RimProfile,
    pub crumples: crumples::Crumples,
    /// The deformed solid's centroid, axis and area.
    pub frame: frame::DeformedFrame,
}

/// Analyses the state with control points `x` of `vesicle`.
pub fn analyze(vesicle: &Vesicle, x: &[Vector3<f64>]) -> Result<Analysis, AnalysisError> {
    let map = material::MaterialMap::new(vesicle)?;
    let samples = frame::solid_samples(vesicle, x)?;
    let deformed = frame::DeformedFrame::of(&samples);
    let radius = vesicle.reduced.radius;
    let curvature = curvature::solid_curvature(
        &map,
        &samples,
        &vesicle.mesh.vertices,
        &vesicle.surface,
        radius,
        x,
    )?;
    let rim = boundary::rim_profile(vesicle, &map.frame, x)?;
    // Three samples per boundary edge of the control mesh (module boundary).
    let max_mode = deflection::max_mode_for(rim.samples.len() / 3);
    let deflection = deflection::deflection(&map, &deformed, x, max_mode)?;
    let crumples = crumples::crumples(&map, x, deflection::SAMPLES_PER_MODE * max_mode)?;
    let energies = vesicle.energies(x);
    let total = energies.bending + energies.strain;
    let strain_fraction = if total > 0.0 {
        energies.strain / total
    } else {
        0.0
    };
    Ok(Analysis {
        classification: classify::classify(&deflection, &crumples, &rim, strain_fraction),
        solid_radius: map.frame.radius,
        solid_radius_over_r: map.frame.radius / radius,
        strain_fraction,
        curvature,
        deflection,
        rim,
        crumples,
        frame: deformed,
    })
}
