//! Closed triangle meshes: the control nets of the Loop-subdivision surface.
//!
//! A [`TriMesh`] is validated on construction: every edge is shared by exactly two
//! faces traversed in opposite directions (closed, 2-manifold, consistently
//! oriented), every vertex has a single fan of faces (no pinched vertices), no
//! face repeats a vertex, and the Euler characteristic `V - E + F` is 2 (genus 0,
//! the topology of a vesicle). Faces are counter-clockwise seen from outside.

pub mod composite;
pub mod icosphere;
pub mod io;
pub mod quality;
pub mod solid;
pub mod topology;

pub use composite::{composite_net, CompositeNet, CompositeNetError, CompositeNetSpec};
pub use icosphere::{icosphere, IcosphereError};
pub use io::{read_mesh, write_mesh, write_off, write_ply, MeshFormat, MeshIoError};
pub use quality::MeshQuality;
pub use solid::{
    align_cap, flat_cap, flat_cap_with, CapAlignment, ReferenceProjection, SolidDomain, SolidError,
};
pub use topology::Topology;

use nalgebra::Vector3;

/// What is wrong with a mesh.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error("mesh has no faces")]
    Empty,
    #[error("face {face} references vertex {vertex}, but the mesh has {n_vertices} vertices")]
    VertexOutOfRange {
        face: usize,
        vertex: u32,
        n_vertices: usize,
    },
    #[error("face {face} is degenerate: it repeats vertex {vertex}")]
    DegenerateFace { face: usize, vertex: u32 },
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex { vertex: usize },
    #[error("mesh is not closed: edge ({a}, {b}) has no neighbouring face on its other side")]
    OpenEdge { a: u32, b: u32 },
    #[error("mesh is not a manifold or not consistently oriented: directed edge ({a}, {b}) is used by {count} faces (an edge must be used once in each direction)")]
    NonManifoldEdge { a: u32, b: u32, count: usize },
    #[error("mesh is not a manifold: vertex {vertex} is pinched (a walk around it reaches {walked} of its {total} faces)")]
    NonManifoldVertex {
        vertex: u32,
        walked: usize,
        total: usize,
    },
    #[error("vertex {vertex} is used by no face")]
    IsolatedVertex { vertex: u32 },
    #[error("mesh has Euler characteristic {chi} (V={v}, E={e}, F={f}); a vesicle needs genus 0, i.e. V - E + F = 2")]
    WrongGenus {
        chi: i64,
        v: usize,
        e: usize,
        f: usize,
    },
    #[error("mesh has inward-pointing orientation (enclosed volume {volume:e} < 0); faces must be counter-clockwise seen from outside")]
    InwardOrientation { volume: f64 },
}

/// A validated closed, oriented, genus-0 triangle mesh, optionally carrying the
/// solid domain it was made for (a composite control net, [`composite`]): per face,
/// whether it is solid; the solid faces form one disc (checked when attached,
/// [`TriMesh::with_solid_labels`]).
#[derive(Clone, Debug)]
pub struct TriMesh {
    pub vertices: Vec<Vector3<f64>>,
    pub faces: Vec<[u32; 3]>,
    topology: Topology,
    solid_labels: Option<Vec<bool>>,
}

impl TriMesh {
    /// Validates and builds the mesh (see the module doc for what is checked).
    pub fn new(vertices: Vec<Vector3<f64>>, faces: Vec<[u32; 3]>) -> Result<Self, MeshError> {
        if let Some(v) = vertices
            .iter()
            .position(|p| !p.iter().all(|c| c.is_finite()))
        {
            return Err(MeshError::NonFiniteVertex { vertex: v });
        }
        let topology = Topology::build(&faces, vertices.len())?;
        let mesh = TriMesh {
            vertices,
            faces,
            topology,
            solid_labels: None,
        };
        let volume = mesh.polyhedral_volume();
        if volume < 0.0 {
            return Err(MeshError::InwardOrientation { volume });
        }
        Ok(mesh)
    }

    pub fn topology(&self) -> &Topology {
        &self.topology
    }

    /// The solid labels the net carries (one per face), if it is a composite net.
    pub fn solid_labels(&self) -> Option<&[bool]> {
        self.solid_labels.as_deref()
    }

    pub fn n_vertices(&self) -> usize {
        self.vertices.len()
    }

    pub fn n_faces(&self) -> usize {
        self.faces.len()
    }

    /// Volume enclosed by the flat-faceted control polyhedron (not the limit surface).
    pub fn polyhedral_volume(&self) -> f64 {
        self.faces
            .iter()
            .map(|f| {
                let [a, b, c] = f.map(|i| self.vertices[i as usize]);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// The mesh stretched to the volume-preserving ellipsoid of height/diameter ratio
    /// `aspect` along z (x, y scaled by 1/√aspect, z by aspect): > 1 prolate, < 1
    /// oblate starts of a solve.
    pub fn ellipsoid(&self, aspect: f64) -> Self {
        let s = aspect.sqrt();
        self.with_vertices(
            self.vertices
                .iter()
                .map(|p| Vector3::new(p.x / s, p.y / s, p.z * aspect))
                .collect(),
        )
    }

    /// Replaces the vertex positions (same connectivity).
    pub fn with_vertices(&self, vertices: Vec<Vector3<f64>>) -> Self {
        assert_eq!(vertices.len(), self.vertices.len());
        TriMesh {
            vertices,
            faces: self.faces.clone(),
            topology: self.topology.clone(),
            solid_labels: self.solid_labels.clone(),
        }
    }
}
