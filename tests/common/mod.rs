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

/// Temporary icosphere until the mesh module lands: icosahedron, midpoint split, projected.
pub fn icosphere(level: u32) -> TriMesh {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<Vector3<f64>> = Vec::new();
    for &a in &[-1.0, 1.0] {
        for &b in &[-phi, phi] {
            v.push(Vector3::new(0.0, a, b));
            v.push(Vector3::new(a, b, 0.0));
            v.push(Vector3::new(b, 0.0, a));
        }
    }
    let mut faces = Vec::new();
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                let e = |a: usize, b: usize| ((v[a] - v[b]).norm() - 2.0).abs() < 1e-9;
                if e(i, j) && e(j, k) && e(i, k) {
                    let f = if v[i].dot(&(v[j] - v[i]).cross(&(v[k] - v[i]))) > 0.0 {
                        [i as u32, j as u32, k as u32]
                    } else {
                        [i as u32, k as u32, j as u32]
                    };
                    faces.push(f);
                }
            }
        }
    }
    let mut mesh = TriMesh::new(v.iter().map(|x| x.normalize()).collect(), faces).unwrap();
    for _ in 0..level {
        let fine = vesicle::subdivision::refine::loop_subdivide(&mesh).unwrap();
        let mut x = mesh.vertices.clone();
        for (a, b) in mesh.topology().edges() {
            x.push((mesh.vertices[a as usize] + mesh.vertices[b as usize]).normalize());
        }
        mesh = fine.with_vertices(x);
    }
    mesh
}
