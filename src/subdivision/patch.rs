//! Exact evaluation of the Loop limit surface on any element.
//!
//! The limit surface over a face (a, b, c) depends only on its *one-neighbourhood*:
//! the vertices of all faces that touch a, b or c (12 points for a regular face,
//! N + 6 with one corner of valence N). Where all three corners have valence 6 the
//! surface is the box spline of [`super::box_spline`]. Otherwise we follow Stam's
//! observation (Stam 1998, §3) without his eigen-decomposition: one Loop step maps
//! the one-neighbourhood of the face onto the one-neighbourhoods of its four
//! children; the child containing the evaluation point is kept and the step is
//! repeated until the child has three regular corners. The regular child is then
//! evaluated by the box spline, and its derivatives are mapped back through the
//! affine child-to-parent maps. Each step is exact, and a point at distance δ
//! from an extraordinary corner needs about log₂(1/δ) steps, so this is exact
//! evaluation for every interior point and any valence ≥ 3 (also faces with
//! several extraordinary corners). The basis is carried as weights over the
//! element's control points, so the result is the basis itself, not a surface.
//!
//! Children of (a, b, c) with edge points e_ab, e_bc, e_ca, in the parent's (v, w):
//! A = (a, e_ab, e_ca) for v + w ≤ ½, B = (e_ab, b, e_bc) for v ≥ ½,
//! C = (e_ca, e_bc, c) for w ≥ ½, and the centre D = (e_bc, e_ca, e_ab), whose
//! local coordinates are (1 − 2v, 1 − 2w).

use super::box_spline::{regular_basis, BasisJet};
use super::rules::{vertex_weight, EDGE_END, EDGE_OPPOSITE};
use crate::mesh::Topology;
use std::collections::HashMap;

/// Why a point of an element cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PatchError {
    #[error("point (v={v}, w={w}) lies outside the parametric triangle")]
    OutsideElement { v: f64, w: f64 },
    #[error("point (v={v}, w={w}) is at (or within 2^-{depth} of) an extraordinary corner, where second derivatives do not exist")]
    AtExtraordinaryCorner { v: f64, w: f64, depth: usize },
    #[error("face ({a}, {b}, {c}) is not a face of the mesh")]
    NotAFace { a: u32, b: u32, c: u32 },
}

/// Deepest local subdivision before a point counts as sitting on a corner.
const MAX_DEPTH: usize = 40;

/// Whether all three corners of the face have valence 6.
pub fn is_regular(top: &Topology, face: [u32; 3]) -> bool {
    face.iter().all(|&v| top.valence(v) == 6)
}

/// The element's control points. For a regular face they are in the lattice order
/// of [`super::box_spline`] with (a, b, c) = (4, 7, 8); otherwise a, b, c first, then
/// the rest of the one-neighbourhood in the order met walking the corners' rings.
pub fn control_points(top: &Topology, face: [u32; 3]) -> Result<Vec<u32>, PatchError> {
    let [a, b, c] = face;
    let not_a_face = || PatchError::NotAFace { a, b, c };
    if top.apex(a, b) != Some(c) {
        return Err(not_a_face());
    }
    if is_regular(top, face) {
        let ap = |x: u32, y: u32| top.apex(x, y).ok_or_else(not_a_face);
        let (p4, p7, p8) = (a, b, c);
        let p3 = ap(p7, p4)?;
        let p5 = ap(p4, p8)?;
        let p11 = ap(p8, p7)?;
        let p1 = ap(p3, p4)?;
        let p2 = ap(p4, p5)?;
        let p6 = ap(p7, p3)?;
        let p9 = ap(p5, p8)?;
        let p10 = ap(p11, p7)?;
        let p12 = ap(p8, p11)?;
        return Ok(vec![p1, p2, p3, p4, p5, p6, p7, p8, p9, p10, p11, p12]);
    }
    let mut ctrl = vec![a, b, c];
    for &corner in &face {
        for &n in top.one_ring(corner) {
            if !ctrl.contains(&n) {
                ctrl.push(n);
            }
        }
    }
    Ok(ctrl)
}

/// A small local control net whose vertices are linear combinations (weights over
/// the element's control points) of the original control points.
struct LocalNet {
    faces: Vec<[usize; 3]>,
    weights: Vec<Vec<f64>>,
}

impl LocalNet {
    /// The faces of the control mesh touching a corner of `face`, in local indices.
    fn initial(top: &Topology, face: [u32; 3], control: &[u32]) -> Self {
        let local: HashMap<u32, usize> = control.iter().enumerate().map(|(i, &g)| (g, i)).collect();
        let mut faces: Vec<[usize; 3]> = Vec::new();
        for &corner in &face {
            let ring = top.one_ring(corner);
            for k in 0..ring.len() {
                let f = [corner, ring[k], ring[(k + 1) % ring.len()]].map(|g| local[&g]);
                if !faces.iter().any(|g| same_cycle(g, &f)) {
                    faces.push(f);
                }
            }
        }
        let n = control.len();
        let weights = (0..n)
            .map(|i| {
                let mut w = vec![0.0; n];
                w[i] = 1.0;
                w
            })
            .collect();
        LocalNet { faces, weights }
    }

    /// Valence of a local vertex (correct for vertices whose fan is complete).
    fn valence(&self, v: usize) -> usize {
        self.faces.iter().filter(|f| f.contains(&v)).count()
    }

    fn apex(&self, a: usize, b: usize) -> usize {
        self.faces
            .iter()
            .find_map(|f| {
                (0..3).find_map(|k| (f[k] == a && f[(k + 1) % 3] == b).then_some(f[(k + 2) % 3]))
            })
            .expect("regular target triangle has complete corner fans")
    }

    /// One Loop step of the whole local net, then kept: the faces touching a corner
    /// of the chosen child of `target`. Returns the new net and the child's corners.
    /// Vertices whose rule would need faces outside the net get NaN weights; by the
    /// one-neighbourhood property none of them survive the restriction.
    fn subdivide(&self, target: [usize; 3], child: Child) -> (LocalNet, [usize; 3]) {
        let n_ctrl = self.weights[0].len();
        let nv = self.weights.len();
        // Edges with their opposite vertices.
        let mut edges: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for f in &self.faces {
            for k in 0..3 {
                let (i, j) = (f[k], f[(k + 1) % 3]);
                edges
                    .entry((i.min(j), i.max(j)))
                    .or_default()
                    .push(f[(k + 2) % 3]);
            }
        }
        let mut edge_keys: Vec<(usize, usize)> = edges.keys().copied().collect();
        edge_keys.sort_unstable();
        let edge_id: HashMap<(usize, usize), usize> = edge_keys
            .iter()
            .enumerate()
            .map(|(k, &e)| (e, nv + k))
            .collect();

        let mut weights = vec![vec![f64::NAN; n_ctrl]; nv + edge_keys.len()];
        for (v, w_out) in weights.iter_mut().enumerate().take(nv) {
            let nbrs: Vec<usize> = edge_keys
                .iter()
                .filter_map(|&(i, j)| (i == v).then_some(j).or((j == v).then_some(i)))
                .collect();
            let n_faces = self.valence(v);
            if nbrs.is_empty() || nbrs.len() != n_faces {
                continue; // open fan at the net's border
            }
            let beta = vertex_weight(nbrs.len());
            let center = 1.0 - nbrs.len() as f64 * beta;
            for (c, out) in w_out.iter_mut().enumerate() {
                *out = center * self.weights[v][c]
                    + beta * nbrs.iter().map(|&u| self.weights[u][c]).sum::<f64>();
            }
        }
        for (&(i, j), opp) in &edges {
            if opp.len() != 2 {
                continue;
            }
            let out = &mut weights[edge_id[&(i, j)]];
            for (c, o) in out.iter_mut().enumerate() {
                *o = EDGE_END * (self.weights[i][c] + self.weights[j][c])
                    + EDGE_OPPOSITE * (self.weights[opp[0]][c] + self.weights[opp[1]][c]);
            }
        }
        let e = |i: usize, j: usize| edge_id[&(i.min(j), i.max(j))];
        let mut faces = Vec::with_capacity(4 * self.faces.len());
        for &[i, j, k] in &self.faces {
            let (eij, ejk, eki) = (e(i, j), e(j, k), e(k, i));
            faces.extend_from_slice(&[
                [i, eij, eki],
                [eij, j, ejk],
                [eki, ejk, k],
                [ejk, eki, eij],
            ]);
        }
        let [p, q, r] = target;
        let (epq, eqr, erp) = (e(p, q), e(q, r), e(r, p));
        let corners = match child {
            Child::A => [p, epq, erp],
            Child::B => [epq, q, eqr],
            Child::C => [erp, eqr, r],
            Child::D => [eqr, erp, epq],
        };
        // Restrict to the child's one-neighbourhood and renumber.
        let kept: Vec<[usize; 3]> = faces
            .into_iter()
            .filter(|f| f.iter().any(|v| corners.contains(v)))
            .collect();
        let mut renumber: HashMap<usize, usize> = HashMap::new();
        let mut new_weights = Vec::new();
        let mut map = |v: usize, new_weights: &mut Vec<Vec<f64>>| {
            *renumber.entry(v).or_insert_with(|| {
                new_weights.push(weights[v].clone());
                new_weights.len() - 1
            })
        };
        let faces: Vec<[usize; 3]> = kept
            .iter()
            .map(|f| f.map(|v| map(v, &mut new_weights)))
            .collect();
        let corners = corners.map(|v| map(v, &mut new_weights));
        (
            LocalNet {
                faces,
                weights: new_weights,
            },
            corners,
        )
    }
}

fn same_cycle(f: &[usize; 3], g: &[usize; 3]) -> bool {
    (0..3).any(|s| (0..3).all(|k| f[k] == g[(k + s) % 3]))
}

#[derive(Clone, Copy, Debug)]
enum Child {
    A,
    B,
    C,
    D,
}

/// Which child holds the local point, and the point in the child's coordinates.
fn locate_child(v: f64, w: f64) -> (Child, f64, f64, f64) {
    // Returns (child, v', w', sign) with (v', w') = sign * 2 (v, w) + offset; the
    // child-to-parent Jacobian is (sign / 2) I.
    if v + w <= 0.5 {
        (Child::A, 2.0 * v, 2.0 * w, 1.0)
    } else if v >= 0.5 {
        (Child::B, 2.0 * v - 1.0, 2.0 * w, 1.0)
    } else if w >= 0.5 {
        (Child::C, 2.0 * v, 2.0 * w - 1.0, 1.0)
    } else {
        (Child::D, 1.0 - 2.0 * v, 1.0 - 2.0 * w, -1.0)
    }
}

/// The basis of the element `face` with control points `control` (from
/// [`control_points`]) at the parametric point (v, w): one [`BasisJet`]
/// `[N, N_,v, N_,w, N_,vv, N_,vw, N_,ww]` per control point.
pub fn evaluate(
    top: &Topology,
    face: [u32; 3],
    control: &[u32],
    v: f64,
    w: f64,
) -> Result<Vec<BasisJet>, PatchError> {
    let tol = 1e-14;
    if !(v >= -tol && w >= -tol && v + w <= 1.0 + tol) {
        return Err(PatchError::OutsideElement { v, w });
    }
    let n = control.len();
    if is_regular(top, face) {
        return Ok(regular_basis(v, w).to_vec());
    }
    let mut net = LocalNet::initial(top, face, control);
    let mut target = [0usize, 1, 2];
    let (mut lv, mut lw) = (v.clamp(0.0, 1.0), w.clamp(0.0, 1.0));
    // d(local)/d(original) = scale * I.
    let mut scale = 1.0;
    for depth in 0..MAX_DEPTH {
        if target.iter().all(|&c| net.valence(c) == 6) {
            let [p4, p7, p8] = target;
            let p3 = net.apex(p7, p4);
            let p5 = net.apex(p4, p8);
            let p11 = net.apex(p8, p7);
            let lattice = [
                net.apex(p3, p4),
                net.apex(p4, p5),
                p3,
                p4,
                p5,
                net.apex(p7, p3),
                p7,
                p8,
                net.apex(p5, p8),
                net.apex(p11, p7),
                p11,
                net.apex(p8, p11),
            ];
            let box_basis = regular_basis(lv, lw);
            let chain = [
                1.0,
                scale,
                scale,
                scale * scale,
                scale * scale,
                scale * scale,
            ];
            let mut out = vec![[0.0; 6]; n];
            for (k, &lk) in lattice.iter().enumerate() {
                for (c, o) in out.iter_mut().enumerate() {
                    let wgt = net.weights[lk][c];
                    for d in 0..6 {
                        o[d] += wgt * box_basis[k][d] * chain[d];
                    }
                }
            }
            debug_assert!(out.iter().flatten().all(|x| x.is_finite()));
            return Ok(out);
        }
        if depth + 1 == MAX_DEPTH {
            break;
        }
        let (child, cv, cw, sign) = locate_child(lv, lw);
        let (next, corners) = net.subdivide(target, child);
        net = next;
        target = corners;
        lv = cv;
        lw = cw;
        scale *= 2.0 * sign;
    }
    Err(PatchError::AtExtraordinaryCorner {
        v,
        w,
        depth: MAX_DEPTH,
    })
}
