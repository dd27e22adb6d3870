//! Where a run's control mesh comes from: a file (`--mesh`, or `mesh` in the scene),
//! or a composite net the scene describes in `[composite_net]` and the run generates
//! in memory ([`vesicle::mesh::composite_net`], the generator of `vesicle mesh
//! composite`, so the same parameters give the same net to the bit and bad ones the
//! same refusals). A flag overrides the scene; the net is made for the run's solid
//! fraction unless the scene gives its own.

use super::shown;
use std::path::{Path, PathBuf};
use vesicle::error::Error;
use vesicle::io::scene::CompositeNetScene;
use vesicle::io::Scene;
use vesicle::mesh::{composite_net, read_mesh, TriMesh};

/// The control mesh of a run, before it is read or generated.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum ControlMesh {
    File(PathBuf),
    /// `[composite_net]` of the scene file `scene`.
    Generated {
        scene: PathBuf,
        net: CompositeNetScene,
    },
}

impl ControlMesh {
    /// The flag's file, else the scene's mesh file or net (`scene_path` is the scene's
    /// file, for naming the net).
    pub(super) fn given(
        flag: Option<&PathBuf>,
        scene_path: Option<&Path>,
        scene: Option<&Scene>,
    ) -> Option<ControlMesh> {
        if let Some(path) = flag {
            return Some(ControlMesh::File(path.clone()));
        }
        let scene_file = scene?;
        if let Some(path) = &scene_file.mesh {
            return Some(ControlMesh::File(path.clone()));
        }
        scene_file.composite_net.map(|net| ControlMesh::Generated {
            scene: scene_path.map_or_else(PathBuf::new, Path::to_path_buf),
            net,
        })
    }

    /// The name a run records and reports for it.
    pub(super) fn name(&self) -> String {
        match self {
            ControlMesh::File(path) => shown(path),
            ControlMesh::Generated { scene, .. } => format!("{} [composite_net]", shown(scene)),
        }
    }

    /// The mesh, read and validated, or generated for `solid_fraction` (the run's)
    /// unless the scene's net names its own.
    pub(super) fn load(&self, solid_fraction: Option<f64>) -> Result<TriMesh, Error> {
        match self {
            ControlMesh::File(path) => Ok(read_mesh(path)?),
            ControlMesh::Generated { net, .. } => {
                let spec = net.spec(solid_fraction).ok_or(Error::Missing {
                    field: "solid_fraction",
                    how: "solid_fraction in the scene's [parameters] or [composite_net] \
                          (or --solid-fraction PHI): a composite net is made for one",
                })?;
                Ok(composite_net(&spec)?.mesh)
            }
        }
    }
}
