//! Icosphere control meshes: the icosahedron refined `level` times by 1-to-4 midpoint
//! splitting, every vertex pushed onto the unit sphere.
//!
//! These are the default control nets of a vesicle. They are nearly uniform, every
//! vertex has valence 6 except the 12 icosahedron corners (valence 5), and from level 1
//! on no triangle touches two of those corners, which is what the Loop basis wants (at
//! most one extraordinary vertex per element).
//!
//! The icosahedron is placed with a corner on each pole (vertex 0 at +z, vertex 11 at
//! −z), so that a solid cap around +z is centred on a five-fold symmetric patch. Its
//! coordinates are built from square roots only (no `sin`/`cos`): IEEE `sqrt` is
//! correctly rounded, so the meshes are bit-identical on every platform and the shipped
//! files in `meshes/` can be checked byte for byte. Vertex and face order is fixed by
//! the traversal (the original vertices first, then midpoints in order of first use);
//! the hash map only answers look-ups and is never iterated.

use super::{MeshError, TriMesh};
use nalgebra::Vector3;
use std::collections::HashMap;

/// The finest level accepted: level 7 has 163,842 vertices and 327,680 faces, beyond
/// any mesh the solver can factor on a workstation.
pub const MAX_ICOSPHERE_LEVEL: u32 = 7;

/// Why an icosphere could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IcosphereError {
    #[error("level = {level} is outside the allowed range 0..={max}", max = MAX_ICOSPHERE_LEVEL)]
    LevelOutOfRange { level: u32 },
    /// Cannot happen for a correct construction; kept so that a bug shows as an error.
    #[error("icosphere failed mesh validation: {0}")]
    Invalid(#[from] MeshError),
}

/// Number of vertices of the level-`level` icosphere, `10·4^L + 2`.
pub fn icosphere_vertex_count(level: u32) -> usize {
    10 * 4usize.pow(level) + 2
}

/// Number of faces of the level-`level` icosphere, `20·4^L`.
pub fn icosphere_face_count(level: u32) -> usize {
    20 * 4usize.pow(level)
}

/// The level-`level` icosphere (`level` in `0..=7`): unit-sphere vertices, faces
/// counter-clockwise seen from outside.
pub fn icosphere(level: u32) -> Result<TriMesh, IcosphereError> {
    if level > MAX_ICOSPHERE_LEVEL {
        return Err(IcosphereError::LevelOutOfRange { level });
    }
    let (mut vertices, mut faces) = icosahedron();
    for _ in 0..level {
        faces = split_faces(&mut vertices, &faces);
    }
    Ok(TriMesh::new(vertices, faces)?)
}

/// The icosahedron with corners at the poles and two staggered rings of five at
/// `z = ±1/√5`.
fn icosahedron() -> (Vec<Vector3<f64>>, Vec<[u32; 3]>) {
    let sqrt5 = 5f64.sqrt();
    // Ring radius and height of the inner corners: 2/√5 and 1/√5.
    let (rho, h) = (2.0 / sqrt5, 1.0 / sqrt5);
    // cos and sin of 36° and 72°, in radicals.
    let (c36, s36) = ((1.0 + sqrt5) / 4.0, (10.0 - 2.0 * sqrt5).sqrt() / 4.0);
    let (c72, s72) = ((sqrt5 - 1.0) / 4.0, (10.0 + 2.0 * sqrt5).sqrt() / 4.0);
    // Azimuths 0°, 72°, ..., 288° (upper ring) and 36°, 108°, ..., 324° (lower ring).
    let upper = [
        (1.0, 0.0),
        (c72, s72),
        (-c36, s36),
        (-c36, -s36),
        (c72, -s72),
    ];
    let lower = [
        (c36, s36),
        (-c72, s72),
        (-1.0, 0.0),
        (-c72, -s72),
        (c36, -s36),
    ];

    let mut vertices = Vec::with_capacity(12);
    vertices.push(Vector3::new(0.0, 0.0, 1.0));
    vertices.extend(
        upper
            .iter()
            .map(|&(c, s)| Vector3::new(rho * c, rho * s, h)),
    );
    vertices.extend(
        lower
            .iter()
            .map(|&(c, s)| Vector3::new(rho * c, rho * s, -h)),
    );
    vertices.push(Vector3::new(0.0, 0.0, -1.0));
    for v in &mut vertices {
        *v = v.normalize();
    }

    let (north, south) = (0u32, 11u32);
    let up = |k: u32| 1 + k % 5;
    let low = |k: u32| 6 + k % 5;
    let mut faces = Vec::with_capacity(20);
    for k in 0..5 {
        faces.push([north, up(k), up(k + 1)]);
        faces.push([up(k), low(k), up(k + 1)]);
        faces.push([up(k + 1), low(k), low(k + 1)]);
        faces.push([south, low(k + 1), low(k)]);
    }
    (vertices, faces)
}

/// One 1-to-4 refinement: each edge gets one shared midpoint (on the unit sphere),
/// each face `(a, b, c)` becomes three corner triangles and the middle one, all
/// keeping the parent's orientation.
fn split_faces(vertices: &mut Vec<Vector3<f64>>, faces: &[[u32; 3]]) -> Vec<[u32; 3]> {
    let mut midpoint: HashMap<(u32, u32), u32> = HashMap::with_capacity(faces.len() * 3 / 2);
    let mut midpoint_of = |a: u32, b: u32, vertices: &mut Vec<Vector3<f64>>| -> u32 {
        let key = (a.min(b), a.max(b));
        *midpoint.entry(key).or_insert_with(|| {
            let m = (vertices[a as usize] + vertices[b as usize]).normalize();
            vertices.push(m);
            (vertices.len() - 1) as u32
        })
    };
    let mut children = Vec::with_capacity(faces.len() * 4);
    for &[a, b, c] in faces {
        let ab = midpoint_of(a, b, vertices);
        let bc = midpoint_of(b, c, vertices);
        let ca = midpoint_of(c, a, vertices);
        children.extend([[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]);
    }
    children
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_levels_beyond_the_maximum() {
        let err = icosphere(8).unwrap_err();
        assert_eq!(err, IcosphereError::LevelOutOfRange { level: 8 });
        let msg = err.to_string();
        assert!(msg.contains("level") && msg.contains("0..=7"), "{msg}");
    }

    #[test]
    fn icosahedron_edges_have_equal_length() {
        let mesh = icosphere(0).unwrap();
        let lengths: Vec<f64> = mesh
            .topology()
            .edges()
            .iter()
            .map(|&(a, b)| (mesh.vertices[a as usize] - mesh.vertices[b as usize]).norm())
            .collect();
        // Edge of the unit-circumradius icosahedron: 4 / sqrt(10 + 2 sqrt 5).
        let exact = 4.0 / (10.0 + 2.0 * 5f64.sqrt()).sqrt();
        assert_eq!(lengths.len(), 30);
        for l in lengths {
            assert!((l - exact).abs() < 1e-14, "{l} vs {exact}");
        }
    }
}
