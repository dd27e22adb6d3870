//! The crate-wide error: every layer's own error converts into it, and every failure
//! a user can cause names what is wrong. It sits above every other module of the
//! library (no module below imports it).

use crate::analysis::crossing::CrossingError;
use crate::analysis::AnalysisError;
use crate::checks::OutOfRange;
use crate::geometry::GeometryError;
use crate::io::run_file::RunFileError;
use crate::io::IoError;
use crate::mesh::{CompositeNetError, IcosphereError, MeshError, MeshIoError, SolidError};
use crate::model::ModelError;
use crate::numerics::continuation::ContinuationError;
use crate::numerics::linear::FactorError;
use crate::render::RenderError;
use crate::stability::StabilityError;
use crate::subdivision::patch::PatchError;
use crate::subdivision::quadrature::UnknownDegree;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    MeshIo(#[from] MeshIoError),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Icosphere(#[from] IcosphereError),
    #[error(transparent)]
    Solid(#[from] SolidError),
    #[error(transparent)]
    CompositeNet(#[from] CompositeNetError),
    #[error(transparent)]
    Patch(#[from] PatchError),
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error(transparent)]
    Quadrature(#[from] UnknownDegree),
    #[error(transparent)]
    Factor(#[from] FactorError),
    #[error(transparent)]
    RunFile(#[from] RunFileError),
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Continuation(#[from] ContinuationError),
    #[error(transparent)]
    Crossing(#[from] CrossingError),
    #[error("{path_a} and {path_b} are runs of different vesicles: {field} is {value_a} in {path_a} but {value_b} in {path_b} (their physical parameters must agree to a relative {tolerance:e})")]
    DifferentSystems {
        field: &'static str,
        path_a: String,
        value_a: String,
        path_b: String,
        value_b: String,
        tolerance: f64,
    },
    #[error(transparent)]
    Analysis(#[from] AnalysisError),
    #[error("Newton-KKT: {0}")]
    Newton(#[from] crate::solve::newton::SolveError),
    #[error("Newton-KKT: {0}")]
    Solve(#[from] crate::solve::newton::Failure),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Files(#[from] IoError),
    #[error("{field} = {value} is outside the allowed range {allowed}")]
    Parameter {
        field: &'static str,
        value: String,
        allowed: &'static str,
    },
    #[error("{field} = {value} is not one of the allowed values: {allowed}")]
    Choice {
        field: &'static str,
        value: String,
        allowed: &'static str,
    },
    #[error("{failed} validation studies failed their tolerances (see the written results)")]
    ValidationFailed { failed: usize },
    #[error("{path} exists; refusing to overwrite it without --force")]
    WouldOverwrite { path: String },
    #[error(
        "{path}: cannot tell which mesh format to write: the file name must end in .off or .ply"
    )]
    OutputFormat { path: String },
    #[error("{field} is required: give {how}")]
    Missing {
        field: &'static str,
        how: &'static str,
    },
    #[error(
        "{flag} applies only to a solid: give --solid-fraction too (a pure fluid has no solid)"
    )]
    NeedsSolid { flag: &'static str },
    #[error("scene file {path}: {message}")]
    Scene { path: String, message: String },
    #[error("campaign {path}: {message}")]
    Campaign { path: String, message: String },
    #[error("cannot encode the JSON summary: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, Error>;

pub use crate::checks::check_open_range;

impl From<OutOfRange> for Error {
    fn from(e: OutOfRange) -> Self {
        Error::Parameter {
            field: e.field,
            value: e.value,
            allowed: e.allowed,
        }
    }
}
