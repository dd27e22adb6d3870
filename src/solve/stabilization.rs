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
//! # The unstabilized level (θ = 0)
//!
//! With θ = 0 the penalty vanishes and the rigid-body modes are exact zero modes of
//! the Hessian. They are removed by a 3-2-1 support instead, which costs nothing at a
//! solution: three control points a, b, c far apart are held by springs, a in all
//! three directions, b across the line ab, c across the plane abc (the projectors
//! `Q_a = I`, `Q_b = I − e eᵀ`, `Q_c = p pᵀ`, e along ab, p normal to abc, all at
//! the anchor). E, A_f and V are invariant under rigid motions, so the physical
//! residual r has zero total force and moment at every state; where r vanishes on
//! every unsupported coordinate, those six balance equations force the six supported
//! components to vanish too. The springs then carry no force, their energy is zero
//! and the state is a stationary point of the physical Lagrangian in every
//! control-point direction: an equilibrium of the discrete problem with no bias.
//!
//! # Radial fluid motion (no penalty)
//!
//! With `fluid_motion = radial` ([`crate::model`] module doc) the fluid's control
//! points move along fixed rays d_i only, and the tangential modes are not in the
//! space at all: S = 0, no support, and the residual of a fluid vertex is the force
//! along its ray, `d_i (d_i · r_i)` ([`Stabilization::total_force`]); the Newton
//! system is the Hessian restricted to the rays ([`super::kkt`]). The penalty's
//! θ is kept only as a record.
//!
//! An [`Anchor`] is what a stored state needs to rebuild exactly the stabilization it
//! was converged with (X^a, θ, d̄): then it is its own solution again.

use crate::model::{limit_normals, lumped_areas, Vesicle};
use nalgebra::{Matrix3, Vector3};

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
    /// The vertices whose tangential force the penalty carries (those of no solid
    /// element): where the physical tangential residual is measured.
    pub(super) fluid: Vec<bool>,
    /// The 3-2-1 support of the unstabilized level (module doc): vertex, spring
    /// stiffness times the projector Q. Empty for θ > 0.
    pub(super) supports: Vec<(usize, Matrix3<f64>)>,
    /// The fluid's rays of radial motion (module doc); `None`: the penalty.
    pub(super) rays: Option<Vec<Vector3<f64>>>,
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
        let rays = vesicle.fluid_rays();
        // Radial motion has no penalty (module doc).
        let mu = if rays.is_some() {
            0.0
        } else {
            theta * mean_diag / mean_area
        };
        // The springs' stiffness does not change the solution (module doc); the
        // diagonal's scale keeps the factorization's pivots of one size.
        let supports = if theta == 0.0 && rays.is_none() {
            three_two_one(x)
                .into_iter()
                .map(|(v, q)| (v, q * mean_diag))
                .collect()
        } else {
            Vec::new()
        };
        Stabilization {
            anchor: x.to_vec(),
            normals: limit_normals(vesicle, x),
            weight: (0..nv)
                .map(|v| if fluid_vertex[v] { mu * area[v] } else { 0.0 })
                .collect(),
            mass: area.iter().map(|a| a / mean_area).collect(),
            mean_diag,
            theta,
            fluid: fluid_vertex.to_vec(),
            supports,
            rays,
        }
    }

    /// No penalty, and the fluid's residual measured along the limit normals at `x`:
    /// the residual of `fluid_motion = ale` ([`super::ale`]), whose fluid vertices
    /// balance the normal force only.
    pub fn along_normals(vesicle: &Vesicle, fluid_vertex: &[bool], x: &[Vector3<f64>]) -> Self {
        let mut s = Self::new(vesicle, fluid_vertex, x, 1.0, 1.0);
        s.weight.iter_mut().for_each(|w| *w = 0.0);
        s.theta = 0.0;
        s.rays = Some(s.normals.clone());
        s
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

    /// The 3 × 3 block ∇²S at vertex `v`: μ m_v (I − n nᵀ), plus a support's spring.
    pub fn stiffness(&self, v: usize) -> Matrix3<f64> {
        let n = self.normals[v];
        let mut k = self.weight[v] * (Matrix3::identity() - n * n.transpose());
        for (s, q) in &self.supports {
            if *s == v {
                k += q;
            }
        }
        k
    }

    /// ∇S at vertex `v`.
    pub fn force(&self, v: usize, x: &Vector3<f64>) -> Vector3<f64> {
        let d = x - self.anchor[v];
        let n = self.normals[v];
        let mut f = self.weight[v] * (d - n * n.dot(&d));
        for (s, q) in &self.supports {
            if *s == v {
                f += q * d;
            }
        }
        f
    }

    /// The residual the solve drives to zero at vertex `v` for the physical force
    /// `r`: `r + ∇S`, or the force along the ray of a radially moving fluid vertex.
    pub fn total_force(&self, v: usize, r: Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
        match &self.rays {
            Some(rays) if self.fluid[v] => rays[v] * rays[v].dot(&r),
            _ => r + self.force(v, x),
        }
    }

    /// S(X).
    pub fn energy(&self, x: &[Vector3<f64>]) -> f64 {
        let tangential: f64 = (0..x.len())
            .map(|v| {
                let d = x[v] - self.anchor[v];
                let n = self.normals[v];
                0.5 * self.weight[v] * (d - n * n.dot(&d)).norm_squared()
            })
            .sum();
        let springs: f64 = self
            .supports
            .iter()
            .map(|(v, q)| {
                let d = x[*v] - self.anchor[*v];
                0.5 * d.dot(&(q * d))
            })
            .sum();
        tangential + springs
    }

    /// Whether the penalty carries the tangential force at `v` (a fluid vertex).
    pub fn is_fluid(&self, v: usize) -> bool {
        self.fluid[v]
    }
}

/// The 3-2-1 support of the module doc on the points `x`: a the first point, b the
/// one farthest from a, c the one farthest from the line ab; unit-stiffness
/// projectors.
fn three_two_one(x: &[Vector3<f64>]) -> Vec<(usize, Matrix3<f64>)> {
    let a = 0;
    let farthest = |f: &dyn Fn(&Vector3<f64>) -> f64| {
        (0..x.len())
            .max_by(|&i, &j| f(&x[i]).total_cmp(&f(&x[j])))
            .expect("a net has points")
    };
    let b = farthest(&|p| (p - x[a]).norm_squared());
    let e = (x[b] - x[a]).normalize();
    let c = farthest(&|p| (p - x[a]).cross(&e).norm_squared());
    let p = e.cross(&(x[c] - x[a])).normalize();
    vec![
        (a, Matrix3::identity()),
        (b, Matrix3::identity() - e * e.transpose()),
        (c, p * p.transpose()),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The support holds each of the six rigid motions (its 6 × 6 Gram matrix on
    /// them is positive definite) with exactly six constrained directions (3 + 2 + 1),
    /// so it fixes the rigid-body modes and nothing else.
    #[test]
    fn the_three_two_one_support_holds_exactly_the_rigid_motions() {
        let x: Vec<Vector3<f64>> = (0..40)
            .map(|k| {
                let (t, p) = (0.37 * k as f64, 0.11 * (k * k) as f64);
                Vector3::new(t.cos() * p.sin(), t.sin() * p.sin(), 1.3 * p.cos())
            })
            .collect();
        let supports = three_two_one(&x);
        let rank: f64 = supports.iter().map(|(_, q)| q.trace()).sum();
        assert!((rank - 6.0).abs() < 1e-12, "rank {rank}");
        let rigid = |a: usize, p: &Vector3<f64>| -> Vector3<f64> {
            let e = Vector3::ith(a % 3, 1.0);
            if a < 3 {
                e
            } else {
                e.cross(p)
            }
        };
        let gram = nalgebra::Matrix6::<f64>::from_fn(|a, b| {
            supports
                .iter()
                .map(|(v, q)| rigid(a, &x[*v]).dot(&(q * rigid(b, &x[*v]))))
                .sum::<f64>()
        });
        let eigen = gram.symmetric_eigen().eigenvalues;
        assert!(eigen.min() > 1e-3 * eigen.max(), "{eigen:?}");
    }
}
