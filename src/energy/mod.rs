//! Energy densities of the local jet with exact gradients and Hessians.
//!
//! Every energy term of `vesicle` is an integral over the parameter domain of a density
//! `f(j; params)` of the jet `j = (x, a1, a2, a11, a12, a22)` (see [`crate::geometry`]):
//! the element integral is `Σ_qp w_qp f(j_qp)`, with `f` per unit *parametric* area.
//! Because `j` is linear in the control points (`j = B x`), the element gradient is
//! `Bᵀ ∂f/∂j` and the element Hessian `Bᵀ (∂²f/∂j²) B`, so a term only has to supply
//! `f`, `∂f/∂j` (18) and `∂²f/∂j²` (18×18). They are written by hand for speed and
//! checked against automatic differentiation and finite differences in
//! `tests/energy_density.rs`.
//!
//! Terms, one file each: [`bending`] (Helfrich), [`membrane`] (St Venant–Kirchhoff),
//! [`area`] and [`volume`].
//!
//! # Contract
//! [`Density::accumulate`] *adds* `scale · f` and, as far as [`Order`] asks, its
//! derivatives into a [`DensityDerivs`]. The assembly clears one buffer per quadrature
//! point, accumulates every term with `scale = w_qp · coefficient` (a Lagrange multiplier
//! for the constraint terms), and contracts with the basis once, instead of once per term.
//! Only the slots of [`Density::slots`] are touched; derivatives in the other slots are
//! identically zero, so the assembly may skip those blocks. The Hessian is written in full
//! and is exactly symmetric (mirrored entries are copies, not recomputations).
//!
//! Precondition shared by all terms: `J = |a1 × a2| > 0`. Densities are not guarded
//! against degenerate tangent planes (that would cost a branch in the hottest loop);
//! [`crate::geometry::SurfacePoint::from_jet`] is the checked path for output.
//!
//! # Shared derivation pieces
//! All terms are functions of a few invariants `s(j)`; the chain rule reads
//! ```text
//! ∂f/∂j   = Σ_k F_k ∂s_k/∂j,
//! ∂²f/∂j² = Σ_k F_k ∂²s_k/∂j² + Σ_kl F_kl (∂s_k/∂j)(∂s_l/∂j)ᵀ,
//! ```
//! with `F_k = ∂f/∂s_k`, `F_kl = ∂²f/∂s_k∂s_l`. Two kinds of invariants occur:
//!
//! 1. Metric components `g11 = a1·a1`, `g12 = a1·a2`, `g22 = a2·a2` (`g12` counted once):
//!    ```text
//!    ∂g11 = (2a1, 0),  ∂g12 = (a2, a1),  ∂g22 = (0, 2a2)        [w.r.t. (a1, a2)]
//!    ∂²g11/∂a1² = 2I,  ∂²g12/∂a1∂a2 = I,  ∂²g22/∂a2² = 2I        (all others zero)
//!    ```
//!    and `D = det g = g11 g22 − g12² = |a1×a2|²` has `∂D/∂g = (g22, −2g12, g11)` and the
//!    constant `∂²D/∂g² = P = [[0,0,1],[0,−2,0],[1,0,0]]`.
//! 2. Triple products `T = p·(q×r)` (volume: `x·(a1×a2)`; bending: `a_αβ·(a1×a2)`):
//!    ```text
//!    ∂T/∂p = q×r,  ∂T/∂q = r×p,  ∂T/∂r = p×q,
//!    ∂²T/∂p∂q = −[r]×,  ∂²T/∂q∂r = −[p]×,  ∂²T/∂r∂p = −[q]×,   ∂²T/∂p² = 0 …
//!    ```
//!    where `[r]× y = r × y`; the blocks follow from `T` being cyclic and linear in each
//!    argument (`∂²T/∂p_i∂q_j = ε_ijk r_k`).
//!
//! The dense part `Σ_kl F_kl ∂s_k ∂s_lᵀ` is only dense on the 6 tangent entries
//! `(a1, a2)`; it is formed as `Σ_l ∂s_l e_lᵀ` with `e_l = Σ_k F_lk ∂s_k`
//! (`add_tangent_outer`), which is also what the bending term reuses for its
//! tangent–curvature blocks.

use std::ops::Range;

use nalgebra::{Matrix3, Vector3};

use crate::geometry::{slot, Jet, JET_LEN};

pub mod area;
pub mod bending;
pub mod membrane;
pub mod volume;

pub use area::Area;
pub use bending::Helfrich;
pub use membrane::{ReferenceMetric, StrainInvariants, SvkMaterial, SvkMembrane};
pub use volume::Volume;

/// How many derivatives a caller needs. Ordered: each order includes the lower ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Order {
    Value,
    Gradient,
    Hessian,
}

/// Value, gradient `∂f/∂j` and Hessian `∂²f/∂j²` of a density, in the flat jet layout.
///
/// `hessian[r][c]` is row-major: block `(p, q)` of slots `p, q` (see
/// [`crate::geometry::slot`]) sits at rows `3p..3p+3`, columns `3q..3q+3`.
#[derive(Clone, Debug, PartialEq)]
pub struct DensityDerivs {
    pub value: f64,
    pub gradient: [f64; JET_LEN],
    pub hessian: [[f64; JET_LEN]; JET_LEN],
}

impl Default for DensityDerivs {
    fn default() -> Self {
        Self::zero()
    }
}

impl DensityDerivs {
    pub fn zero() -> Self {
        DensityDerivs {
            value: 0.0,
            gradient: [0.0; JET_LEN],
            hessian: [[0.0; JET_LEN]; JET_LEN],
        }
    }

    /// Resets to zero the parts an accumulation of `order` writes.
    pub fn clear(&mut self, order: Order) {
        self.value = 0.0;
        if order >= Order::Gradient {
            self.gradient = [0.0; JET_LEN];
        }
        if order >= Order::Hessian {
            self.hessian = [[0.0; JET_LEN]; JET_LEN];
        }
    }

    /// Resets what an accumulation of `order` writes for a density whose
    /// [`Density::slots`] lie in `slots`: the value, the gradient and the Hessian
    /// rows of `slots`. Much cheaper than [`Self::clear`] for few-slot terms, in
    /// the assembly's innermost loop.
    #[inline]
    pub fn clear_slots(&mut self, order: Order, slots: Range<usize>) {
        let dofs = 3 * slots.start..3 * slots.end;
        self.value = 0.0;
        if order >= Order::Gradient {
            self.gradient = [0.0; JET_LEN];
        }
        if order >= Order::Hessian {
            // Whole rows: fixed-size stores, cheaper than short variable-length fills.
            for row in &mut self.hessian[dofs] {
                *row = [0.0; JET_LEN];
            }
        }
    }

    /// The 3-vector of the gradient belonging to slot `p`.
    pub fn gradient_slot(&self, p: usize) -> Vector3<f64> {
        Vector3::from_column_slice(&self.gradient[3 * p..3 * p + 3])
    }

    /// The 3×3 Hessian block of slots `(p, q)`.
    pub fn block(&self, p: usize, q: usize) -> Matrix3<f64> {
        Matrix3::from_fn(|r, c| self.hessian[3 * p + r][3 * q + c])
    }

    #[inline(always)]
    fn add_gradient(&mut self, p: usize, v: &Vector3<f64>) {
        for r in 0..3 {
            self.gradient[3 * p + r] += v[r];
        }
    }

    /// Adds `m` to block `(p, q)` and `mᵀ` to block `(q, p)`. For `p == q` the caller
    /// passes a symmetric `m` and it is added once.
    #[inline(always)]
    fn add_block(&mut self, p: usize, q: usize, m: &Matrix3<f64>) {
        for r in 0..3 {
            for c in 0..3 {
                self.hessian[3 * p + r][3 * q + c] += m[(r, c)];
            }
        }
        if p != q {
            for r in 0..3 {
                for c in 0..3 {
                    self.hessian[3 * q + c][3 * p + r] += m[(r, c)];
                }
            }
        }
    }

    /// Adds `w·I` to block `(p, q)` (and `(q, p)`).
    #[inline(always)]
    fn add_identity(&mut self, p: usize, q: usize, w: f64) {
        for r in 0..3 {
            self.hessian[3 * p + r][3 * q + r] += w;
            if p != q {
                self.hessian[3 * q + r][3 * p + r] += w;
            }
        }
    }
}

/// An energy density of the jet, per unit parametric area.
pub trait Density {
    /// The jet slots (see [`crate::geometry::slot`]) the density depends on, as a range
    /// of slot indices; every derivative outside them is zero.
    fn slots(&self) -> Range<usize>;

    /// The density alone (the cheap path, e.g. for a line search).
    fn value(&self, jet: &Jet) -> f64;

    /// Adds `scale · f` and, as far as `order` asks, `scale · ∂f/∂j` and
    /// `scale · ∂²f/∂j²` into `out`. Precondition: `|a1 × a2| > 0`.
    fn accumulate(&self, jet: &Jet, order: Order, scale: f64, out: &mut DensityDerivs);

    /// The density and its derivatives up to `order` on their own (non-hot paths).
    fn evaluate(&self, jet: &Jet, order: Order) -> DensityDerivs {
        let mut out = DensityDerivs::zero();
        self.accumulate(jet, order, 1.0, &mut out);
        out
    }
}

/// Offset of the tangent pair `(a1, a2)` in the flat jet: the 6 entries where all
/// metric invariants live.
const TANGENT_OFFSET: usize = 3 * slot::A1;

/// `∂²D/∂g²` for `D = g11 g22 − g12²` in the variables `(g11, g12, g22)`; by the
/// symmetry of `Q = g22 h11 − 2 g12 h12 + g11 h22` it is also `∂²Q/∂g∂h` (bending).
const DET_HESSIAN: [[f64; 3]; 3] = [[0.0, 0.0, 1.0], [0.0, -2.0, 0.0], [1.0, 0.0, 0.0]];

/// The tangent vectors of a jet with the metric invariants all terms share.
#[derive(Clone, Copy, Debug)]
struct Tangents {
    a1: Vector3<f64>,
    a2: Vector3<f64>,
    /// `c = a1 × a2`, the unnormalized outward normal.
    c: Vector3<f64>,
    /// `[g11, g12, g22]`.
    g: [f64; 3],
    /// `D = det g = |c|²` (taken from `c`, which avoids the cancellation in
    /// `g11 g22 − g12²` for nearly parallel tangents).
    det: f64,
}

impl Tangents {
    #[inline(always)]
    fn new(jet: &Jet) -> Self {
        let a1 = jet.vec(slot::A1);
        let a2 = jet.vec(slot::A2);
        let c = a1.cross(&a2);
        Tangents {
            a1,
            a2,
            c,
            g: [a1.dot(&a1), a1.dot(&a2), a2.dot(&a2)],
            det: c.norm_squared(),
        }
    }

    /// `∂D/∂(g11, g12, g22) = (g22, −2 g12, g11)`; equals `∂Q/∂(h11, h12, h22)`.
    #[inline(always)]
    fn det_gradient(&self) -> [f64; 3] {
        [self.g[2], -2.0 * self.g[1], self.g[0]]
    }

    /// `∂g_k/∂(a1, a2)` for `k = 11, 12, 22`, as 6-vectors `(∂/∂a1, ∂/∂a2)`.
    #[inline(always)]
    fn metric_jacobian(&self) -> [[f64; 6]; 3] {
        let (u, v) = (&self.a1, &self.a2);
        [
            [2.0 * u.x, 2.0 * u.y, 2.0 * u.z, 0.0, 0.0, 0.0],
            [v.x, v.y, v.z, u.x, u.y, u.z],
            [0.0, 0.0, 0.0, 2.0 * v.x, 2.0 * v.y, 2.0 * v.z],
        ]
    }
}

/// Concatenates the `(a1, a2)` parts of an invariant's gradient into a 6-vector.
#[inline(always)]
fn tangent_pair(d1: &Vector3<f64>, d2: &Vector3<f64>) -> [f64; 6] {
    [d1.x, d1.y, d1.z, d2.x, d2.y, d2.z]
}

/// Adds `Σ_k f_k d_k` to the `(a1, a2)` part of the gradient.
#[inline(always)]
fn add_tangent_gradient<const N: usize>(out: &mut DensityDerivs, d: &[[f64; 6]; N], f: &[f64; N]) {
    let tangent = &mut out.gradient[TANGENT_OFFSET..TANGENT_OFFSET + 6];
    for (i, g) in tangent.iter_mut().enumerate() {
        *g += f.iter().zip(d).map(|(fk, dk)| fk * dk[i]).sum::<f64>();
    }
}

/// Adds the metric second-derivative part `Σ_k f_k ∂²g_k` (identity blocks).
#[inline(always)]
fn add_metric_curvature(out: &mut DensityDerivs, f: &[f64; 3]) {
    out.add_identity(slot::A1, slot::A1, 2.0 * f[0]);
    out.add_identity(slot::A1, slot::A2, f[1]);
    out.add_identity(slot::A2, slot::A2, 2.0 * f[2]);
}

/// Adds `Σ_kl F_kl d_k d_lᵀ` on the `(a1, a2)` block and returns `e_l = Σ_k F_lk d_k`.
/// Only the upper triangle is computed; the lower one is its copy.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // index loops mirror Σ_l d_l e_lᵀ
fn add_tangent_outer<const N: usize>(
    out: &mut DensityDerivs,
    d: &[[f64; 6]; N],
    f: &[[f64; N]; N],
) -> [[f64; 6]; N] {
    let mut e = [[0.0; 6]; N];
    for l in 0..N {
        for k in 0..N {
            for i in 0..6 {
                e[l][i] += f[l][k] * d[k][i];
            }
        }
    }
    for i in 0..6 {
        for j in i..6 {
            let mut s = 0.0;
            for l in 0..N {
                s += d[l][i] * e[l][j];
            }
            out.hessian[TANGENT_OFFSET + i][TANGENT_OFFSET + j] += s;
            if i != j {
                out.hessian[TANGENT_OFFSET + j][TANGENT_OFFSET + i] += s;
            }
        }
    }
    e
}

/// Gradient of the triple product `p·(q×r)` with respect to `(p, q, r)`.
#[inline(always)]
fn triple_product_gradient(
    p: &Vector3<f64>,
    q: &Vector3<f64>,
    r: &Vector3<f64>,
) -> [Vector3<f64>; 3] {
    [q.cross(r), r.cross(p), p.cross(q)]
}

/// Adds `w · ∂²[p·(q×r)]` for vectors `p, q, r` in jet slots `slots = [sp, sq, sr]`
/// (pairwise distinct): blocks `(p,q) = −w[r]×` and its cyclic images.
#[inline(always)]
fn add_triple_product_hessian(
    out: &mut DensityDerivs,
    w: f64,
    slots: [usize; 3],
    [p, q, r]: [&Vector3<f64>; 3],
) {
    let [sp, sq, sr] = slots;
    out.add_block(sp, sq, &(-w * r).cross_matrix());
    out.add_block(sq, sr, &(-w * p).cross_matrix());
    out.add_block(sr, sp, &(-w * q).cross_matrix());
}

/// A density that depends on the jet only through the metric `g = (g11, g12, g22)`:
/// its value, `∂f/∂g` and `∂²f/∂g²` (already multiplied by the caller's scale).
struct MetricDensity {
    value: f64,
    first: [f64; 3],
    second: [[f64; 3]; 3],
}

impl MetricDensity {
    /// Chain rule from `g` to the jet (area and membrane).
    #[inline(always)]
    fn accumulate(&self, t: &Tangents, order: Order, out: &mut DensityDerivs) {
        out.value += self.value;
        if order < Order::Gradient {
            return;
        }
        let d = t.metric_jacobian();
        add_tangent_gradient(out, &d, &self.first);
        if order < Order::Hessian {
            return;
        }
        add_metric_curvature(out, &self.first);
        add_tangent_outer(out, &d, &self.second);
    }
}
