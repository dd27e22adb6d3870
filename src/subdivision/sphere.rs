//! Loop-spaced sphere nets: the icosahedron Loop-subdivided `level` times, every
//! vertex moved to its limit position and then radially onto the unit sphere.
//!
//! Why not the icosphere ([`crate::mesh::icosphere`]): midpoint splitting followed
//! by projection spaces the vertices by a map from the icosahedron's faces to the
//! sphere that is smooth inside each face but kinked across its edges, so the
//! spacing jumps there by a fixed ratio at every level. The limit surface of such a
//! net carries a curvature ripple along the kinks whose amplitude does not shrink
//! with refinement. Where the control points can slide along the surface (the
//! stabilized fluid) a solve can partly undo the kink; where they cannot (radial
//! fluid motion, [`crate::model`] module doc) the ripple stays: on the fluid prolate
//! at v̄ = 0.8 with radial motion the icosphere's energy error only halves per level
//! (order 1, validation/CONVERGENCE.md).
//!
//! Here the spacing is that of the Loop limit surface of the icosahedron: level-L
//! vertices sit at the limit positions of Loop's scheme, i.e. at the dyadic
//! parameters of one map from the icosahedron to a smooth surface (C2 away from the
//! twelve valence-5 vertices, C1 at them), then projected onto the sphere, which
//! keeps it smooth. Connectivity and numbering are those of
//! [`super::refine::loop_subdivide`] (the twelve corners keep indices 0..12, corner 0
//! on the +z pole, so a solid cap is centred on a five-fold patch as on the
//! icosphere); the vertex counts are the icosphere's, `10·4^L + 2`.

use super::refine::loop_subdivide;
use super::rules::limit_weight;
use crate::mesh::icosphere::{icosphere, IcosphereError, MAX_ICOSPHERE_LEVEL};
use crate::mesh::TriMesh;
use nalgebra::Vector3;

/// The level-`level` Loop-spaced unit-sphere net (module doc); `level` in
/// 0..=[`MAX_ICOSPHERE_LEVEL`].
pub fn loop_sphere(level: u32) -> Result<TriMesh, IcosphereError> {
    if level > MAX_ICOSPHERE_LEVEL {
        return Err(IcosphereError::LevelOutOfRange { level });
    }
    let mut mesh = icosphere(0)?;
    for _ in 0..level {
        mesh = loop_subdivide(&mesh)?;
    }
    let top = mesh.topology();
    let x = &mesh.vertices;
    let on_sphere: Vec<Vector3<f64>> = (0..mesh.n_vertices() as u32)
        .map(|v| {
            let ring = top.one_ring(v);
            let chi = limit_weight(ring.len());
            let sum: Vector3<f64> = ring.iter().map(|&u| x[u as usize]).sum();
            ((1.0 - ring.len() as f64 * chi) * x[v as usize] + chi * sum).normalize()
        })
        .collect();
    Ok(mesh.with_vertices(on_sphere))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::icosphere::icosphere_vertex_count;

    /// Same counts as the icosphere, on the unit sphere, corner 0 on the +z pole.
    #[test]
    fn loop_sphere_has_the_icosphere_counts_on_the_unit_sphere() {
        for level in 0..=3 {
            let m = loop_sphere(level).unwrap();
            assert_eq!(m.n_vertices(), icosphere_vertex_count(level));
            for p in &m.vertices {
                assert!((p.norm() - 1.0).abs() < 1e-15);
            }
            assert!((m.vertices[0] - Vector3::z()).norm() < 1e-15);
        }
        assert!(loop_sphere(MAX_ICOSPHERE_LEVEL + 1).is_err());
    }

    /// The spacing has no kink along the icosahedron's edges. The tangential second
    /// difference of the vertex positions along the three lines through a valence-6
    /// vertex, over the edge length, is O(1) at a kink. Its largest value over the
    /// vertices two rings or more from the corners measured 0.198, 0.313, 0.342 on
    /// icosphere levels 3-5 (the kinks) and 0.056, 0.079, 0.084 on the Loop-spaced
    /// nets, where what remains is the self-similar (level-independent) spacing
    /// around the twelve corners that Loop's scheme has by construction. Asserted:
    /// the Loop-spaced value below half the icosphere's on every level.
    #[test]
    fn loop_sphere_spacing_has_no_kink_where_the_icosphere_has_one() {
        let kink = |m: &TriMesh| {
            let top = m.topology();
            let x = &m.vertices;
            let regular = |v: u32| top.one_ring(v).len() == 6;
            let mut worst: f64 = 0.0;
            for v in 0..m.n_vertices() as u32 {
                let ring = top.one_ring(v);
                let near_corner = !regular(v)
                    || ring
                        .iter()
                        .any(|&u| !regular(u) || top.one_ring(u).iter().any(|&w| !regular(w)));
                if near_corner {
                    continue;
                }
                let (p, n) = (x[v as usize], x[v as usize].normalize());
                for k in 0..3 {
                    let (a, b) = (x[ring[k] as usize], x[ring[k + 3] as usize]);
                    let second = a + b - 2.0 * p;
                    let tangential = second - n * n.dot(&second);
                    let h = 0.5 * ((a - p).norm() + (b - p).norm());
                    worst = worst.max(tangential.norm() / h);
                }
            }
            worst
        };
        let ico: Vec<f64> = (3..=5).map(|l| kink(&icosphere(l).unwrap())).collect();
        let smooth: Vec<f64> = (3..=5).map(|l| kink(&loop_sphere(l).unwrap())).collect();
        println!("largest tangential second difference: icosphere {ico:?}, Loop-spaced {smooth:?}");
        for (s, i) in smooth.iter().zip(&ico) {
            assert!(*s < 0.5 * i, "{smooth:?} against {ico:?}");
        }
    }
}
