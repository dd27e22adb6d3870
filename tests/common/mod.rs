//! Shared helpers of the integration tests.
#![allow(dead_code)]

pub mod campaign;
pub mod cli;
pub mod dense;
pub mod kkt;
pub mod reference;
pub mod restricted;
pub mod states;

use nalgebra::Vector3;
use vesicle::mesh::TriMesh;
use vesicle::subdivision::{LoopSurface, TriangleRule};

pub use vesicle::numerics::random::SplitMix as Rng;

pub fn surface(mesh: &TriMesh) -> LoopSurface {
    LoopSurface::new(mesh, TriangleRule::default()).expect("valid mesh")
}

/// Every point moved by a random vector of length up to `amplitude`.
pub fn displaced(x: &[Vector3<f64>], amplitude: f64, seed: u64) -> Vec<Vector3<f64>> {
    let mut rng = Rng(seed);
    x.iter().map(|p| p + amplitude * rng.vector()).collect()
}

/// Every vertex moved by a random vector of length up to `amplitude`.
pub fn perturbed(mesh: &TriMesh, amplitude: f64, seed: u64) -> TriMesh {
    mesh.with_vertices(displaced(&mesh.vertices, amplitude, seed))
}

/// The icosphere of the mesh module (vertices on the unit sphere).
pub fn icosphere(level: u32) -> TriMesh {
    vesicle::mesh::icosphere(level).expect("levels 0..=7 exist")
}
