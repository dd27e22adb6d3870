//! Why a vesicle could not be built or sampled: an input outside its range, or the
//! failure of a layer below (mesh, solid labelling, subdivision, geometry).

use crate::checks::OutOfRange;
use crate::geometry::GeometryError;
use crate::mesh::{MeshError, SolidError};
use crate::subdivision::patch::PatchError;
use crate::subdivision::quadrature::UnknownDegree;

#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error(transparent)]
    Range(#[from] OutOfRange),
    #[error("{field} = {value} is not one of the allowed values: {allowed}")]
    Choice {
        field: &'static str,
        value: String,
        allowed: &'static str,
    },
    #[error("{field} is required: give {how}")]
    Missing {
        field: &'static str,
        how: &'static str,
    },
    #[error("fluid_motion = radial needs every control point away from the origin (the centre of its rays): control point {vertex} is at distance {distance:e} of a mesh of radius {radius:e}; centre the mesh or use fluid_motion = stabilized")]
    RayAtOrigin {
        vertex: usize,
        distance: f64,
        radius: f64,
    },
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Solid(#[from] SolidError),
    #[error(transparent)]
    Patch(#[from] PatchError),
    #[error(transparent)]
    Geometry(#[from] GeometryError),
    #[error(transparent)]
    Quadrature(#[from] UnknownDegree),
}

pub type Result<T> = std::result::Result<T, ModelError>;
