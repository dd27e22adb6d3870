//! The fluid's tangential stabilization.
//!
//! The fluid has no in-plane stiffness: tangential motions of its control points are
//! zero modes of the continuum and near-zero modes, of either sign, of the discrete
//! Hessian. They are regularized by the A-stabilization of Sauer et al. (2017) in the
//! proximal form of Ma & Klug (2008): a tangential penalty relative to an anchor
//! state X^a,
//!
//! ```text
//! S(X) = ½ Σ_i μ m_i |P_i (X_i − X^a_i)|²,   P_i = I − n_i n_iᵀ   (n_i at X^a),
//! ```
//!
//! on the vertices that carry no solid element (the solid has real in-plane
//! stiffness), with m_i the lumped area and μ = θ d̄/m̄ relative to the mean Hessian
//! diagonal d̄ at the anchor. Since P_i n_i = 0, the normal force balance of the
//! physical problem holds exactly wherever ∇(L + S) = 0; only the fluid's tangential
//! force is carried by S. S also removes the six rigid-body modes (a rigid motion has
//! a tangential part at some vertex), so no vertex is pinned.
//!
//! An [`Anchor`] is what a stored state needs to rebuild exactly the stabilization it
//! was converged with (X^a, θ, d̄): then it is its own solution again.

use crate::model::{limit_normals, lumped_areas, Vesicle};
use nalgebra::Vector3;

/// The stabilization of an equilibrium's final level: enough to rebuild it exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct Anchor {
    /// The anchor's control points X^a.
    pub x: Vec<Vector3<f64>>,
    /// θ of the level.
    pub theta: f64,
    /// d̄, the mean |diagonal| of the Hessian at the anchor.
    pub mean_diagonal: f64,
}

/// The penalty S of the module doc, fixed during one anchored solve.
#[derive(Clone, Debug)]
pub struct Stabilization {
    pub(super) anchor: Vec<Vector3<f64>>,
    pub(super) normals: Vec<Vector3<f64>>,
    /// μ m_i on fluid vertices, 0 on vertices of solid elements.
    pub(super) weight: Vec<f64>,
    /// m_i/m̄ on all vertices: the mass M of the inertia shift.
    pub(super) mass: Vec<f64>,
    /// d̄, the mean |diagonal| of the Hessian at the anchor: the unit of δ.
    pub(super) mean_diag: f64,
    pub(super) theta: f64,
}

impl Stabilization {
    /// The penalty anchored at `x` with stiffness θ relative to `mean_diag`, on the
    /// vertices where `fluid_vertex` is set.
    pub fn new(
        vesicle: &Vesicle,
        fluid_vertex: &[bool],
        x: &[Vector3<f64>],
        theta: f64,
        mean_diag: f64,
    ) -> Self {
        let nv = x.len();
        let area = lumped_areas(vesicle, x);
        let mean_area = area.iter().sum::<f64>() / nv as f64;
        let mu = theta * mean_diag / mean_area;
        Stabilization {
            anchor: x.to_vec(),
            normals: limit_normals(vesicle, x),
            weight: (0..nv)
                .map(|v| if fluid_vertex[v] { mu * area[v] } else { 0.0 })
                .collect(),
            mass: area.iter().map(|a| a / mean_area).collect(),
            mean_diag,
            theta,
        }
    }

    /// The stabilization a stored [`Anchor`] describes.
    pub fn restored(vesicle: &Vesicle, fluid_vertex: &[bool], anchor: &Anchor) -> Self {
        Self::new(
            vesicle,
            fluid_vertex,
            &anchor.x,
            anchor.theta,
            anchor.mean_diagonal,
        )
    }

    /// What a stored state keeps of this stabilization.
    pub fn anchor(&self) -> Anchor {
        Anchor {
            x: self.anchor.clone(),
            theta: self.theta,
            mean_diagonal: self.mean_diag,
        }
    }

    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// ∇S at vertex `v`.
    pub fn force(&self, v: usize, x: &Vector3<f64>) -> Vector3<f64> {
        let d = x - self.anchor[v];
        let n = self.normals[v];
        self.weight[v] * (d - n * n.dot(&d))
    }

    /// S(X).
    pub fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        (0..x.len())
            .map(|v| {
                let d = x[v] - self.anchor[v];
                let n = self.normals[v];
                0.5 * self.weight[v] * (d - n * n.dot(&d)).norm_squared()
            })
            .sum()
    }
}
