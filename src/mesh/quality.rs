//! Shape-quality figures of a control mesh: extreme triangle angles, the spread of
//! edge lengths and the valence distribution.
//!
//! They tell whether a mesh is fit for the Loop elements: slivers (small angles) and
//! strongly graded edges make the element stiffness ill-conditioned, and vertices of
//! valence other than 6 need the costlier extraordinary-patch evaluation. The solid-cap
//! construction moves vertices, so its result is checked with the same figures.

use super::TriMesh;
use serde::Serialize;
use std::collections::BTreeMap;

/// Quality figures of a triangle mesh (angles in degrees).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeshQuality {
    /// Smallest interior angle of any face.
    pub min_angle_deg: f64,
    /// Largest interior angle of any face.
    pub max_angle_deg: f64,
    /// Longest over shortest edge (infinite if an edge has zero length).
    pub edge_length_ratio: f64,
    /// Number of vertices of each valence.
    pub valence_histogram: BTreeMap<usize, usize>,
}

impl MeshQuality {
    pub fn of(mesh: &TriMesh) -> Self {
        let mut min_angle = f64::INFINITY;
        let mut max_angle = f64::NEG_INFINITY;
        for face in &mesh.faces {
            let p = face.map(|i| mesh.vertices[i as usize]);
            for k in 0..3 {
                let (u, w) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                // atan2 stays accurate for angles near 0 and 180°, unlike acos.
                let angle = u.cross(&w).norm().atan2(u.dot(&w)).to_degrees();
                min_angle = min_angle.min(angle);
                max_angle = max_angle.max(angle);
            }
        }

        let topology = mesh.topology();
        let (shortest, longest) =
            topology
                .edges()
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), &(a, b)| {
                    let l = (mesh.vertices[a as usize] - mesh.vertices[b as usize]).norm();
                    (lo.min(l), hi.max(l))
                });

        let mut valence_histogram = BTreeMap::new();
        for v in 0..mesh.n_vertices() as u32 {
            *valence_histogram.entry(topology.valence(v)).or_insert(0) += 1;
        }

        MeshQuality {
            min_angle_deg: min_angle,
            max_angle_deg: max_angle,
            edge_length_ratio: longest / shortest,
            valence_histogram,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    /// A tetrahedron with one corner stretched along z: known angles and edge ratio.
    #[test]
    fn figures_of_a_stretched_tetrahedron() {
        let vertices = vec![
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.0, 0.0, 3.0),
        ];
        let faces = vec![[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];
        let q = MeshQuality::of(&TriMesh::new(vertices, faces).unwrap());
        // Smallest angle: at the apex of face (0, 1, 3), atan(1/3).
        assert!((q.min_angle_deg - (1.0f64 / 3.0).atan().to_degrees()).abs() < 1e-12);
        assert!((q.max_angle_deg - 90.0).abs() < 1e-12);
        // Longest edge sqrt(10) (1-3 and 2-3), shortest 1.
        assert!((q.edge_length_ratio - 10f64.sqrt()).abs() < 1e-12);
        assert_eq!(q.valence_histogram, BTreeMap::from([(3, 4)]));
    }
}
