//! Files `vesicle` reads ([`scene`] files) and writes. Every single-shot output goes
//! through [`write_atomically`] (of [`crate::files`]), so a crash or a full disk never leaves a half-written
//! file that looks complete. The run file ([`run_file`]) grows state by state instead
//! and marks its completeness itself; its XDMF sidecar ([`xdmf`]) is rewritten
//! atomically after each state.

pub mod error;
pub mod run_file;
pub mod xdmf;

pub mod scene;

pub use crate::files::{temporary_beside, write_atomically};
pub use error::{IoError, Result};
pub use scene::Scene;
