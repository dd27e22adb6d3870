//! The Loop basis: partition of unity, reproduction of planes, derivatives against
//! finite differences, consistency with global Loop subdivision, C1 continuity
//! across element edges and limit positions, on regular and extraordinary elements.

mod common;

use common::icosphere;
use common::{perturbed, surface, Rng};
use nalgebra::Vector3;
use vesicle::geometry::{Jet, SurfacePoint};
use vesicle::mesh::TriMesh;
use vesicle::subdivision::patch::{control_points, evaluate, is_regular, PatchError};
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

/// The parametric triangle is v ≥ 0, w ≥ 0, v + w ≤ 1 (to 1e-14): a point that
/// breaks any one of the three is refused, on regular and irregular elements alike,
/// and the edges themselves are inside.
#[test]
fn points_outside_the_parametric_triangle_are_refused() {
    let mesh = mixed_valence_mesh();
    let top = mesh.topology();
    let mut kinds = [false; 2];
    for &face in &mesh.faces {
        let regular = is_regular(top, face);
        if kinds[regular as usize] {
            continue;
        }
        kinds[regular as usize] = true;
        let ctrl = control_points(top, face).unwrap();
        for (v, w) in [(-1e-3, 0.5), (0.5, -1e-3), (0.6, 0.4 + 1e-3)] {
            assert_eq!(
                evaluate(top, face, &ctrl, v, w),
                Err(PatchError::OutsideElement { v, w }),
                "regular {regular}: ({v}, {w})"
            );
        }
        for (v, w) in [(0.0, 0.5), (0.5, 0.0), (0.6, 0.4)] {
            assert!(
                evaluate(top, face, &ctrl, v, w).is_ok(),
                "regular {regular}: ({v}, {w})"
            );
        }
    }
    assert_eq!(kinds, [true, true], "the mesh has both kinds of element");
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

// ------------------------------------------------------------------ Loop's rules, pinned

/// Loop's vertex weight β_n = (1/n)(5/8 − (3/8 + ¼ cos 2π/n)²) at valences 3–8,
/// written out by hand (exact forms where cos 2π/n is a radical, else the f64 of
/// 30-digit mpmath values), with the limit weight χ_n = 1/(n + 3/(8β_n)) and Loop's
/// subdominant eigenvalue λ_n = 3/8 + ¼ cos 2π/n: (n, β_n, χ_n, λ_n).
fn loop_table() -> [(usize, f64, f64, f64); 6] {
    let (s2, s5) = (2f64.sqrt(), 5f64.sqrt());
    [
        (3, 3.0 / 16.0, 1.0 / 5.0, 1.0 / 4.0),
        (4, 31.0 / 256.0, 31.0 / 220.0, 3.0 / 8.0),
        (
            5,
            (13.0 - s5) / 128.0,
            0.105_715_654_625_119_43,
            (5.0 + s5) / 16.0,
        ),
        (6, 1.0 / 16.0, 1.0 / 12.0, 1.0 / 2.0),
        (
            7,
            0.049_024_920_191_088_9,
            0.068_263_248_271_239_58,
            0.530_872_450_464_683_3,
        ),
        (
            8,
            (29.0 - 6.0 * s2) / 512.0,
            0.057_606_560_422_829_48,
            (3.0 + s2) / 8.0,
        ),
    ]
}

#[test]
fn vertex_and_limit_weights_are_loops_at_valences_3_to_8() {
    use vesicle::subdivision::rules::{limit_weight, vertex_weight};
    for (n, beta, chi, _) in loop_table() {
        // Measured (`cargo test --release --test basis -- --nocapture`, temporary
        // print): equal, or 6.9e-18 apart (valence 8); 1e-16 is a few ulps of β and χ.
        assert!(
            (vertex_weight(n) - beta).abs() < 1e-16,
            "β_{n} = {}",
            vertex_weight(n)
        );
        assert!(
            (limit_weight(n) - chi).abs() < 1e-16,
            "χ_{n} = {}",
            limit_weight(n)
        );
    }
}

/// A closed bipyramid over an n-gon: vertex 0 (the top apex) has valence n, its
/// one-ring is 1..=n in counter-clockwise order, n + 1 is the bottom apex.
fn bipyramid(n: usize) -> TriMesh {
    let mut vertices = vec![Vector3::new(0.0, 0.0, 1.0)];
    for i in 0..n {
        let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
        vertices.push(Vector3::new(t.cos(), t.sin(), 0.0));
    }
    vertices.push(Vector3::new(0.0, 0.0, -1.0));
    let ring = |i: usize| (1 + i % n) as u32;
    let bottom = (n + 1) as u32;
    let faces = (0..n)
        .flat_map(|i| [[0, ring(i), ring(i + 1)], [bottom, ring(i + 1), ring(i)]])
        .collect();
    TriMesh::new(vertices, faces).expect("a bipyramid is a closed manifold")
}

/// The (n+1)×(n+1) matrix S of one step of the code's global Loop subdivision
/// restricted to the one-ring of a valence-n vertex: rows are the new vertex point
/// and the edge points of its n edges, columns the old vertex and its ring. Built
/// column by column by subdividing unit data.
fn one_ring_subdivision_matrix(n: usize) -> nalgebra::DMatrix<f64> {
    let mesh = bipyramid(n);
    let mut edges: Vec<(u32, u32)> = mesh
        .faces
        .iter()
        .flat_map(|f| (0..3).map(move |k| (f[k].min(f[(k + 1) % 3]), f[k].max(f[(k + 1) % 3]))))
        .collect();
    edges.sort_unstable();
    edges.dedup();
    // The edge point of the k-th sorted edge is vertex n_vertices + k (refine's numbering).
    let edge_point = |i: u32| mesh.n_vertices() + edges.binary_search(&(0, i)).unwrap();
    let mut s = nalgebra::DMatrix::zeros(n + 1, n + 1);
    for col in 0..=n {
        let unit: Vec<Vector3<f64>> = (0..mesh.n_vertices())
            .map(|v| Vector3::new(f64::from(u8::from(v == col)), 0.0, 0.0))
            .collect();
        let fine = loop_subdivide(&mesh.with_vertices(unit)).unwrap().vertices;
        s[(0, col)] = fine[0].x;
        for i in 1..=n {
            s[(i, col)] = fine[edge_point(i as u32)].x;
        }
    }
    s
}

/// Loop's eigen-analysis of the one-ring matrix: eigenvalues 1, then the double
/// subdominant λ_n = 3/8 + ¼ cos 2π/n, the other Fourier modes 3/8 + ¼ cos 2πk/n,
/// and the second rotation-invariant mode 5/8 − nβ_n, which Loop's β makes equal to
/// λ_n² (the condition for a tangent-plane-continuous, non-degenerate limit). The
/// left eigenvector of eigenvalue 1 is the limit mask (1 − nχ_n, χ_n, …, χ_n).
#[test]
fn one_ring_subdivision_matrix_has_loops_spectrum_at_valences_3_to_8() {
    for (n, _, chi, lambda) in loop_table() {
        let s = one_ring_subdivision_matrix(n);
        let mut computed: Vec<f64> = s
            .clone()
            .complex_eigenvalues()
            .iter()
            .map(|z| {
                assert!(z.im.abs() < 1e-14, "valence {n}: complex eigenvalue {z}");
                z.re
            })
            .collect();
        computed.sort_by(|a, b| b.total_cmp(a));
        let mut expected: Vec<f64> = (1..n)
            .map(|k| 0.375 + 0.25 * (2.0 * std::f64::consts::PI * k as f64 / n as f64).cos())
            .chain([1.0, lambda * lambda])
            .collect();
        expected.sort_by(|a, b| b.total_cmp(a));
        // Measured as above (valences 3–8): largest difference 2.7e-15 (valence 6),
        // subdominant pair within 1.2e-15, its gap to the next ≥ 0.177, imaginary parts
        // 0, 5/8 − nβ − λ² ≤ 2.8e-17, limit-mask residual ≤ 1.1e-16. Tolerances 4-10x.
        let worst = computed
            .iter()
            .zip(&expected)
            .map(|(c, e)| (c - e).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-14, "valence {n}: {computed:?} vs {expected:?}");
        // 1 is simple and the subdominant λ_n double, strictly above the rest.
        assert!((computed[1] - lambda).abs() < 1e-14 && (computed[2] - lambda).abs() < 1e-14);
        assert!(computed[0] - computed[1] > 0.4 && computed[2] - computed[3] > 0.1);
        // Loop's condition, through the rotation-invariant vector (a, b, …, b) that
        // S maps to itself: 5/8 − nβ = λ_n².
        // On the span of e₀ and the ring's constant S is [[S₀₀, ΣS₀ⱼ], [S₁₀, ΣS₁ⱼ]]
        // (rows sum to 1), whose eigenvalues are 1 and its trace minus 1.
        let mu = s[(0, 0)] + (1..=n).map(|j| s[(1, j)]).sum::<f64>() - 1.0;
        assert!(
            (mu - lambda * lambda).abs() < 2e-16,
            "valence {n}: 5/8 − nβ = {mu}"
        );
        // The limit mask is the left eigenvector of eigenvalue 1.
        let mut mask = nalgebra::DVector::from_element(n + 1, chi);
        mask[0] = 1.0 - n as f64 * chi;
        let residual = (s.transpose() * &mask - &mask).amax();
        assert!(
            residual < 5e-16,
            "valence {n}: limit mask residual {residual:e}"
        );
    }
}
