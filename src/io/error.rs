//! Why a file could not be read or written: the run file's own failures, the
//! vesicle a run file describes, and the plain file-system errors of scene files and
//! atomic writes, each naming the file.

use super::run_file::RunFileError;
use crate::checks::OutOfRange;
use crate::mesh::{MeshError, MeshIoError, SolidError};
use crate::model::ModelError;

#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error(transparent)]
    RunFile(#[from] RunFileError),
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Range(#[from] OutOfRange),
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    MeshIo(#[from] MeshIoError),
    #[error(transparent)]
    Solid(#[from] SolidError),
    #[error("{path} exists; refusing to overwrite it without --force")]
    WouldOverwrite { path: String },
    #[error("scene file {path}: {message}")]
    Scene { path: String, message: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, IoError>;
