//! The Loop basis: partition of unity, reproduction of planes, derivatives against
//! finite differences, consistency with global Loop subdivision, C1 continuity
//! across element edges and limit positions, on regular and extraordinary elements.

mod common;

use common::icosphere;
use common::{perturbed, surface, Rng};
use nalgebra::Vector3;
use vesicle::geometry::{Jet, SurfacePoint};
use vesicle::mesh::TriMesh;
use vesicle::subdivision::patch::{control_points, evaluate, is_regular};
use vesicle::subdivision::refine::loop_subdivide;

fn jet_at(mesh: &TriMesh, f: usize, v: f64, w: f64) -> Jet {
    let face = mesh.faces[f];
    let ctrl = control_points(mesh.topology(), face).unwrap();
    let phi = evaluate(mesh.topology(), face, &ctrl, v, w).unwrap();
    Jet::from_basis(&phi, |i| mesh.vertices[ctrl[i] as usize])
}

/// A uniformly random point of the parametric triangle, at least 0.01 inside.
fn random_interior_point(rng: &mut Rng) -> (f64, f64) {
    let (mut v, mut w) = (0.5 * (rng.next() + 1.0), 0.5 * (rng.next() + 1.0));
    if v + w > 1.0 {
        (v, w) = (1.0 - v, 1.0 - w);
    }
    (0.01 + 0.97 * v, 0.01 + 0.97 * w)
}

/// A mesh with extraordinary vertices of valence 3, 4, 5, 7 and 8 besides 6.
fn mixed_valence_mesh() -> TriMesh {
    // Flip edges of a level-2 icosphere to create valences other than 5 and 6.
    let base = icosphere(2);
    let mut faces = base.faces.clone();
    let flips = [(0usize, 1usize), (40, 41), (100, 101), (150, 151)];
    for &(f, _) in &flips {
        let [a, b, c] = faces[f];
        // find the face across edge (a, b)
        if let Some(g) = faces
            .iter()
            .position(|h| (0..3).any(|k| h[k] == b && h[(k + 1) % 3] == a))
        {
            let h = faces[g];
            let k = (0..3).find(|&k| h[k] == b && h[(k + 1) % 3] == a).unwrap();
            let d = h[(k + 2) % 3];
            faces[f] = [c, a, d];
            faces[g] = [d, b, c];
        }
    }
    TriMesh::new(base.vertices.clone(), faces).expect("edge flips keep a valid mesh")
}

#[test]
fn partition_of_unity_on_every_element_kind() {
    let mesh = mixed_valence_mesh();
    let top = mesh.topology();
    let valences: std::collections::BTreeSet<usize> = (0..mesh.n_vertices() as u32)
        .map(|v| top.valence(v))
        .collect();
    assert!(
        valences.len() >= 4,
        "test mesh should mix valences: {valences:?}"
    );
    let mut rng = Rng(7);
    let mut irregular = 0;
    for (f, &face) in mesh.faces.iter().enumerate() {
        let ctrl = control_points(top, face).unwrap();
        if !is_regular(top, face) {
            irregular += 1;
        }
        for _ in 0..3 {
            let (v, w) = random_interior_point(&mut rng);
            let phi = evaluate(top, face, &ctrl, v, w).unwrap();
            let mut sum = [0.0; 6];
            for p in &phi {
                for k in 0..6 {
                    sum[k] += p[k];
                }
            }
            assert!((sum[0] - 1.0).abs() < 1e-13, "face {f}: ΣN = {}", sum[0]);
            for (k, s) in sum.iter().enumerate().skip(1) {
                assert!(s.abs() < 1e-10, "face {f}: Σ derivative {k} = {s}");
            }
            assert!(
                phi.iter().all(|p| p[0] >= -1e-15),
                "Loop basis is non-negative"
            );
        }
    }
    assert!(irregular > 20);
}

#[test]
fn planar_control_nets_give_flat_limit_surfaces() {
    // Flatten the cap z > 0.2 of a mixed-valence sphere (like the solid domain's
    // reference): every element whose whole one-neighbourhood lies in the plane must
    // have a planar limit surface, H = K = 0, whatever its corners' valences.
    let sphere = perturbed(&mixed_valence_mesh(), 0.02, 9);
    let flat = sphere.with_vertices(
        sphere
            .vertices
            .iter()
            .map(|x| Vector3::new(x.x, x.y, x.z.min(0.2)))
            .collect(),
    );
    let s = surface(&flat);
    let (mut regular, mut irregular) = (0, 0);
    for e in 0..s.n_elements() {
        if !s
            .control_points(e)
            .iter()
            .all(|&i| flat.vertices[i as usize].z == 0.2)
        {
            continue;
        }
        if s.is_regular(e) {
            regular += 1
        } else {
            irregular += 1
        }
        for q in 0..s.n_quadrature_points(e) {
            let j = s.jet(e, q, &flat.vertices);
            let p = SurfacePoint::from_jet(&j).unwrap();
            assert!((p.position.z - 0.2).abs() < 1e-14);
            assert!((p.normal.z - 1.0).abs() < 1e-14);
            // Exactly zero up to round-off in the second derivatives, which grow like
            // 4^depth near extraordinary corners.
            let scale = (3..6).map(|k| j.vec(k).norm()).fold(0.0, f64::max);
            for b in p.second_form {
                assert!(b.abs() < 1e-11 * scale, "b = {b:e}, |a_ab| = {scale:e}");
            }
        }
    }
    assert!(
        regular > 10 && irregular >= 5,
        "{regular} regular, {irregular} irregular"
    );
}

#[test]
fn derivatives_match_finite_differences_on_irregular_elements() {
    let mesh = perturbed(&mixed_valence_mesh(), 0.05, 3);
    let top = mesh.topology();
    let h = 1e-5;
    let mut checked = 0;
    for (f, &face) in mesh.faces.iter().enumerate() {
        if is_regular(top, face) && f % 10 != 0 {
            continue;
        }
        let ctrl = control_points(top, face).unwrap();
        let ev = |v: f64, w: f64| evaluate(top, face, &ctrl, v, w).unwrap();
        // Points off the dyadic sub-patch boundaries, where third derivatives jump and
        // central differences lose an order.
        for &(v, w) in &[(0.13, 0.21), (0.41, 0.33), (0.07, 0.69)] {
            let (c, vp, vm, wp, wm) = (
                ev(v, w),
                ev(v + h, w),
                ev(v - h, w),
                ev(v, w + h),
                ev(v, w - h),
            );
            for i in 0..ctrl.len() {
                let fd = [
                    (vp[i][0] - vm[i][0]) / (2.0 * h),
                    (wp[i][0] - wm[i][0]) / (2.0 * h),
                    (vp[i][1] - vm[i][1]) / (2.0 * h),
                    (wp[i][1] - wm[i][1]) / (2.0 * h),
                    (vp[i][2] - vm[i][2]) / (2.0 * h),
                    (wp[i][2] - wm[i][2]) / (2.0 * h),
                ];
                let an = [c[i][1], c[i][2], c[i][3], c[i][4], c[i][4], c[i][5]];
                for k in 0..6 {
                    assert!(
                        (fd[k] - an[k]).abs() < 1e-6 * (1.0 + an[k].abs()),
                        "face {f} ctrl {i} deriv {k}: fd {} vs {}",
                        fd[k],
                        an[k]
                    );
                }
            }
            checked += 1;
        }
    }
    assert!(checked > 50);
}

/// Parent coordinates of a child's local point (children as in `refine`).
fn child_to_parent(child: usize, v: f64, w: f64) -> (f64, f64, f64) {
    match child {
        0 => (0.5 * v, 0.5 * w, 0.5),
        1 => (0.5 + 0.5 * v, 0.5 * w, 0.5),
        2 => (0.5 * v, 0.5 + 0.5 * w, 0.5),
        _ => (0.5 - 0.5 * v, 0.5 - 0.5 * w, -0.5),
    }
}

#[test]
fn element_evaluation_agrees_with_global_subdivision() {
    // The limit surface of child face 4f+k of the subdivided net, at its point
    // (v', w'), must equal the parent's at the mapped point, derivatives scaled.
    let coarse = perturbed(&mixed_valence_mesh(), 0.08, 11);
    let fine = loop_subdivide(&coarse).unwrap();
    let mut rng = Rng(5);
    for f in 0..coarse.n_faces() {
        for child in 0..4 {
            let (v, w) = random_interior_point(&mut rng);
            let jc = jet_at(&fine, 4 * f + child, v, w);
            let (pv, pw, s) = child_to_parent(child, v, w);
            let jp = jet_at(&coarse, f, pv, pw);
            let scale = [1.0, s, s, s * s, s * s, s * s];
            for (k, sk) in scale.iter().enumerate() {
                let d = (jc.vec(k) - *sk * jp.vec(k)).norm();
                assert!(
                    d < 1e-11 * (1.0 + jc.vec(k).norm()),
                    "face {f} child {child} slot {k}: {d:e}"
                );
            }
        }
    }
}

#[test]
fn limit_surface_is_c1_across_every_edge() {
    let mesh = perturbed(&mixed_valence_mesh(), 0.08, 13);
    let corner = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)];
    let on_edge = |k: usize, t: f64| {
        let (a, b) = (corner[k], corner[(k + 1) % 3]);
        ((1.0 - t) * a.0 + t * b.0, (1.0 - t) * a.1 + t * b.1)
    };
    let mut worst_pos: f64 = 0.0;
    let mut worst_normal: f64 = 0.0;
    for (f, face) in mesh.faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (face[k], face[(k + 1) % 3]);
            let g = mesh
                .faces
                .iter()
                .position(|h| (0..3).any(|m| h[m] == b && h[(m + 1) % 3] == a))
                .unwrap();
            let m = (0..3).find(|&m| mesh.faces[g][m] == b).unwrap();
            for &t in &[0.2, 0.5, 0.7] {
                let (v1, w1) = on_edge(k, t);
                let (v2, w2) = on_edge(m, 1.0 - t);
                let p1 = SurfacePoint::from_jet(&jet_at(&mesh, f, v1, w1)).unwrap();
                let p2 = SurfacePoint::from_jet(&jet_at(&mesh, g, v2, w2)).unwrap();
                worst_pos = worst_pos.max((p1.position - p2.position).norm());
                worst_normal = worst_normal.max((p1.normal - p2.normal).norm());
            }
        }
    }
    assert!(worst_pos < 1e-13, "position jump {worst_pos:e}");
    assert!(worst_normal < 1e-11, "normal jump {worst_normal:e}");
}

#[test]
fn corners_reach_the_limit_positions() {
    let mesh = perturbed(&mixed_valence_mesh(), 0.08, 17);
    let s = surface(&mesh);
    let limit = s.limit_positions(&mesh.vertices);
    let top = mesh.topology();
    for (f, &face) in mesh.faces.iter().enumerate() {
        // Approach corner a along the diagonal: the error shrinks like the distance.
        let d1 = (jet_at(&mesh, f, 1e-4, 1e-4).vec(0) - limit[face[0] as usize]).norm();
        let d2 = (jet_at(&mesh, f, 1e-6, 1e-6).vec(0) - limit[face[0] as usize]).norm();
        assert!(d2 < 1e-4, "face {f}: limit position off by {d2:e}");
        assert!(
            d2 < 0.05 * d1 + 1e-13,
            "face {f}: no convergence {d1:e} -> {d2:e}"
        );
        if top.valence(face[0]) == 6 {
            // A regular corner can be evaluated exactly.
            let ctrl = control_points(top, face).unwrap();
            if is_regular(top, face) {
                let phi = evaluate(top, face, &ctrl, 0.0, 0.0).unwrap();
                let x = Jet::from_basis(&phi, |i| mesh.vertices[ctrl[i] as usize]).vec(0);
                assert!((x - limit[face[0] as usize]).norm() < 1e-14);
            }
        }
    }
}
