//! One global Loop subdivision step of a control mesh: the same limit surface on a
//! four-times finer control net. Used to check the element evaluation (the limit
//! surface of a child face must equal the parent's over the child's region) and to
//! draw smooth pictures, and to refine a vesicle together with its states
//! ([`crate::model::Vesicle::refined`]): Loop's spaces are nested, so a state of the
//! coarse net is exactly a state of the fine one.
//!
//! Numbering: old vertices keep their index; the edge point of the k-th sorted
//! edge `(i < j)` is vertex `n_vertices + k`. Face f has children 4f..4f+3 in the
//! order A = (a, e_ab, e_ca), B = (e_ab, b, e_bc), C = (e_ca, e_bc, c),
//! D = (e_bc, e_ca, e_ab), the same as in [`super::patch`].

use super::rules::{vertex_weight, EDGE_END, EDGE_OPPOSITE};
use crate::mesh::{MeshError, TriMesh};
use nalgebra::Vector3;
use std::collections::HashMap;

/// The once-subdivided mesh.
pub fn loop_subdivide(mesh: &TriMesh) -> Result<TriMesh, MeshError> {
    let top = mesh.topology();
    let x = &mesh.vertices;
    let nv = mesh.n_vertices();
    let edges = top.edges();
    let edge_id: HashMap<(u32, u32), u32> = edges
        .iter()
        .enumerate()
        .map(|(k, &e)| (e, (nv + k) as u32))
        .collect();
    let mut vertices = Vec::with_capacity(nv + edges.len());
    for v in 0..nv as u32 {
        let ring = top.one_ring(v);
        let beta = vertex_weight(ring.len());
        let sum: Vector3<f64> = ring.iter().map(|&u| x[u as usize]).sum();
        vertices.push((1.0 - ring.len() as f64 * beta) * x[v as usize] + beta * sum);
    }
    for &(i, j) in &edges {
        let (c, d) = (
            top.apex(i, j).expect("closed mesh"),
            top.apex(j, i).expect("closed mesh"),
        );
        vertices.push(
            EDGE_END * (x[i as usize] + x[j as usize])
                + EDGE_OPPOSITE * (x[c as usize] + x[d as usize]),
        );
    }
    let e = |i: u32, j: u32| edge_id[&(i.min(j), i.max(j))];
    let mut faces = Vec::with_capacity(4 * mesh.n_faces());
    for &[a, b, c] in &mesh.faces {
        let (eab, ebc, eca) = (e(a, b), e(b, c), e(c, a));
        faces.extend_from_slice(&[[a, eab, eca], [eab, b, ebc], [eca, ebc, c], [ebc, eca, eab]]);
    }
    TriMesh::new(vertices, faces)
}

/// The control points of `x` (on the connectivity of `mesh`) after one subdivision
/// step: the same limit surface on the net of [`loop_subdivide`]`(mesh)`.
pub fn subdivide_points(
    mesh: &TriMesh,
    x: &[Vector3<f64>],
) -> Result<Vec<Vector3<f64>>, MeshError> {
    Ok(loop_subdivide(&mesh.with_vertices(x.to_vec()))?.vertices)
}
