//! Material points of the solid: from reference coordinates (r, φ) to an element and
//! its parameters (v, w), so that any field of the deformed limit surface can be
//! evaluated at a fixed material point.
//!
//! The solid is Lagrangian: a material point keeps its element and parameters while
//! the shape changes, so the map is built once on the reference. Over a solid element
//! the reference limit surface X(v, w) lies in the reference plane (the flat cap is a
//! planar control net, whose Loop limit is planar; src/mesh/solid.rs), and the point
//! with in-plane coordinates P is the root of X(v, w) − P = 0, found by Newton's
//! method on the 2×2 Jacobian [A₁·e₁ A₂·e₁; A₁·e₂ A₂·e₂] of the exact patch evaluation
//! ([`patch::evaluate`]). The start is the nearest of a grid of [`GRID`]-per-edge
//! reference samples of all solid elements; the [`CANDIDATES`] elements of the nearest
//! samples are tried in turn and the first whose root lies inside its triangle wins.
//! A point outside every solid element (beyond the wiggly polygonal boundary of the
//! limit disc, at r ≳ W) gets the nearest point of the solid (the root of the
//! candidate with the smallest residual, iterates kept in the triangle): callers that
//! sample up to r = W therefore never leave the solid.
//!
//! Iterates are kept [`CORNER_GAP`] inside the triangle, because at an extraordinary
//! corner the second derivatives do not exist ([`patch::PatchError`]); the material
//! point then differs from the asked one by ~1e-9 element sizes.

use super::frame::MaterialFrame;
use super::AnalysisError;
use crate::geometry::{Jet, SurfacePoint};
use crate::model::Vesicle;
use crate::subdivision::{patch, BasisJet};
use nalgebra::{Matrix2, Vector2, Vector3};

/// Reference samples per element edge for the starting guesses.
const GRID: usize = 4;
/// Elements tried per point.
const CANDIDATES: usize = 6;
/// Newton iterations per element (the map is nearly affine: 3-5 suffice).
const MAX_NEWTON: usize = 30;
/// Distance kept from the triangle's edges and corners (see the module doc).
const CORNER_GAP: f64 = 1e-9;
/// A root is accepted when |X(v, w) − P| < ROOT_TOLERANCE · W.
const ROOT_TOLERANCE: f64 = 1e-10;

/// A located material point: its element, parameters and basis there.
#[derive(Clone, Debug)]
pub struct MaterialPoint {
    pub element: usize,
    pub vw: [f64; 2],
    pub basis: Vec<BasisJet>,
}

/// The reference map of the solid (module doc).
pub struct MaterialMap<'a> {
    vesicle: &'a Vesicle,
    pub frame: MaterialFrame,
    /// (element, (v, w), in-plane reference position) of every grid sample.
    samples: Vec<(usize, [f64; 2], [f64; 2])>,
}

/// (v, w) moved into the triangle, [`CORNER_GAP`] from its edges.
fn into_triangle([v, w]: [f64; 2]) -> [f64; 2] {
    let (mut v, mut w) = (v.max(CORNER_GAP), w.max(CORNER_GAP));
    let excess = v + w - (1.0 - CORNER_GAP);
    if excess > 0.0 {
        // Orthogonal projection onto the edge v + w = 1, then onto its end points.
        v -= excess / 2.0;
        w -= excess / 2.0;
        if v < CORNER_GAP {
            (v, w) = (CORNER_GAP, 1.0 - 2.0 * CORNER_GAP);
        } else if w < CORNER_GAP {
            (v, w) = (1.0 - 2.0 * CORNER_GAP, CORNER_GAP);
        }
    }
    [v, w]
}

impl<'a> MaterialMap<'a> {
    pub fn new(vesicle: &'a Vesicle) -> Result<Self, AnalysisError> {
        let frame = MaterialFrame::of_reference(vesicle)?;
        let solid = vesicle.solid.as_ref().ok_or(AnalysisError::NoSolidDomain)?;
        let mut map = MaterialMap {
            vesicle,
            frame,
            samples: Vec::new(),
        };
        let reference = &vesicle.mesh.vertices;
        for e in (0..vesicle.surface.n_elements()).filter(|&e| solid.is_solid[e]) {
            for i in 0..=GRID {
                for j in 0..=GRID - i {
                    let vw = into_triangle([i as f64 / GRID as f64, j as f64 / GRID as f64]);
                    let basis = map.basis(e, vw)?;
                    let p = map.jet(e, &basis, reference).vec(0);
                    map.samples.push((e, vw, frame.plane(p)));
                }
            }
        }
        Ok(map)
    }

    fn basis(&self, e: usize, [v, w]: [f64; 2]) -> Result<Vec<BasisJet>, AnalysisError> {
        let mesh = &self.vesicle.mesh;
        let ctrl = self.vesicle.surface.control_points(e);
        Ok(patch::evaluate(mesh.topology(), mesh.faces[e], ctrl, v, w)?)
    }

    fn jet(&self, e: usize, basis: &[BasisJet], x: &[Vector3<f64>]) -> Jet {
        let ctrl = self.vesicle.surface.control_points(e);
        Jet::from_basis(basis, |k| x[ctrl[k] as usize])
    }

    /// The material point at polar reference coordinates (r, φ).
    pub fn at_polar(&self, r: f64, phi: f64) -> Result<MaterialPoint, AnalysisError> {
        self.at_plane([r * phi.cos(), r * phi.sin()])
    }

    /// The material point at in-plane reference coordinates (X, Y).
    pub fn at_plane(&self, target: [f64; 2]) -> Result<MaterialPoint, AnalysisError> {
        let d2 = |p: [f64; 2]| (p[0] - target[0]).powi(2) + (p[1] - target[1]).powi(2);
        let mut order: Vec<(f64, usize)> = self
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| (d2(s.2), i))
            .collect();
        // Only the nearest few samples matter: enough for CANDIDATES elements.
        let keep = (CANDIDATES * (GRID + 1) * (GRID + 2) / 2).min(order.len());
        if keep < order.len() {
            order.select_nth_unstable_by(keep, |a, b| a.0.total_cmp(&b.0));
            order.truncate(keep);
        }
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut tried: Vec<usize> = Vec::new();
        let mut best: Option<(f64, MaterialPoint)> = None;
        for &(_, i) in &order {
            let (e, vw, _) = self.samples[i];
            if tried.contains(&e) {
                continue;
            }
            tried.push(e);
            let (residual, point) = self.newton(e, vw, target)?;
            if residual < ROOT_TOLERANCE * self.frame.radius {
                return Ok(point);
            }
            if best.as_ref().is_none_or(|(r, _)| residual < *r) {
                best = Some((residual, point));
            }
            if tried.len() == CANDIDATES {
                break;
            }
        }
        best.map(|(_, p)| p).ok_or(AnalysisError::NoSolidDomain)
    }

    /// Newton's method for X(v, w) = target in element e, iterates kept in the
    /// triangle; returns the final residual |X − target| and the point.
    fn newton(
        &self,
        e: usize,
        start: [f64; 2],
        target: [f64; 2],
    ) -> Result<(f64, MaterialPoint), AnalysisError> {
        let reference = &self.vesicle.mesh.vertices;
        let f = &self.frame;
        let mut vw = start;
        let mut basis = self.basis(e, vw)?;
        let residual_at = |basis: &[BasisJet]| {
            let jet = self.jet(e, basis, reference);
            let p = f.plane(jet.vec(0));
            (jet, Vector2::new(target[0] - p[0], target[1] - p[1]))
        };
        for _ in 0..MAX_NEWTON {
            let (jet, r) = residual_at(&basis);
            if r.norm() < ROOT_TOLERANCE * f.radius {
                break;
            }
            let (a1, a2) = (jet.vec(1), jet.vec(2));
            let jac = Matrix2::new(a1.dot(&f.e1), a2.dot(&f.e1), a1.dot(&f.e2), a2.dot(&f.e2));
            let Some(inv) = jac.try_inverse() else { break };
            let step = inv * r;
            let next = into_triangle([vw[0] + step.x, vw[1] + step.y]);
            let moved = (next[0] - vw[0]).abs() + (next[1] - vw[1]).abs();
            vw = next;
            basis = self.basis(e, vw)?;
            if moved < 1e-15 {
                // Stuck on the triangle's border: the root lies outside.
                break;
            }
        }
        Ok((
            residual_at(&basis).1.norm(),
            MaterialPoint {
                element: e,
                vw,
                basis,
            },
        ))
    }

    /// The deformed surface of control points `x` at a material point.
    pub fn surface_point(
        &self,
        p: &MaterialPoint,
        x: &[Vector3<f64>],
    ) -> Result<SurfacePoint, AnalysisError> {
        Ok(SurfacePoint::from_jet(&self.jet(p.element, &p.basis, x))?)
    }

    /// The deformed surface at `n` material points φ_k = 2πk/n of the circle of
    /// reference radius r.
    pub fn circle(
        &self,
        r: f64,
        n: usize,
        x: &[Vector3<f64>],
    ) -> Result<Vec<SurfacePoint>, AnalysisError> {
        (0..n)
            .map(|k| {
                let phi = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                self.surface_point(&self.at_polar(r, phi)?, x)
            })
            .collect()
    }

    /// The reference jet at a material point (for pulling tensors back to (X, Y)).
    pub fn reference_jet(&self, p: &MaterialPoint) -> Jet {
        self.jet(p.element, &p.basis, &self.vesicle.mesh.vertices)
    }
}
