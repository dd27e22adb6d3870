//! Shared helpers of the integration tests.
#![allow(dead_code)]

use nalgebra::Vector3;
use vesicle::mesh::TriMesh;
use vesicle::subdivision::{LoopSurface, TriangleRule};

/// Deterministic pseudo-random numbers in [-1, 1) (splitmix64), so tests need no seed handling.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }

    pub fn vector(&mut self) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next())
    }
}

pub fn surface(mesh: &TriMesh) -> LoopSurface {
    LoopSurface::new(mesh, TriangleRule::default()).expect("valid mesh")
}

/// Every vertex moved by a random vector of length up to `amplitude`.
pub fn perturbed(mesh: &TriMesh, amplitude: f64, seed: u64) -> TriMesh {
    let mut rng = Rng(seed);
    mesh.with_vertices(
        mesh.vertices
            .iter()
            .map(|x| x + amplitude * rng.vector())
            .collect(),
    )
}

/// The icosphere of the mesh module (vertices on the unit sphere).
pub fn icosphere(level: u32) -> TriMesh {
    vesicle::mesh::icosphere(level).expect("levels 0..=7 exist")
}
