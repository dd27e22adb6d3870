//! Helfrich bending density `f = (B/2)(2H − c0)² J` per parametric area, with modulus
//! `B`, spontaneous curvature `c0` (default 0) and the sign convention of
//! [`crate::geometry`]: `H < 0` on a sphere with outward normal, so `c0 = −2/R0` favours
//! spheres of radius `R0`.
//!
//! # Derivation
//! With `c = a1 × a2`, `h_αβ = a_αβ·c = J b_αβ`, `D = det g = J²` and
//! ```text
//! Q = g22 h11 − 2 g12 h12 + g11 h22,      2H = g^{αβ} b_αβ = Q D^{−3/2} =: t,
//! ```
//! the density is a function of `(Q, D)`: `φ(Q, D) = (B/2)(t − c0)² D^{1/2}`. With
//! `r = t − c0`, `∂t/∂Q = D^{−3/2}`, `∂t/∂D = −(3/2) t/D`:
//! ```text
//! φ_Q  = B r / D,                       φ_D  = B r (r − 6t) / (4J),
//! φ_QQ = B / (D² J),                    φ_QD = −B (3t + 2r) / (2D²),
//! φ_DD = B (18t² + 18rt − r²) / (8 D J).
//! ```
//! `Q` and `D` are polynomials in the six invariants `s = (g11, g12, g22, h11, h12, h22)`:
//! `Q' = ∂Q/∂s = (h22, −2h12, h11, g22, −2g12, g11)`, `D' = (g22, −2g12, g11, 0, 0, 0)`,
//! and with the constant `P` of [`crate::energy`], `∂²D/∂g² = ∂²Q/∂g∂h = P` (`∂²Q/∂g²`
//! and `∂²Q/∂h²` vanish). Hence the derivatives of `f` in `s`:
//! ```text
//! F  = φ_Q Q' + φ_D D',
//! FF = φ_QQ Q'Q'ᵀ + φ_QD (Q'D'ᵀ + D'Q'ᵀ) + φ_DD D'D'ᵀ + [[φ_D P, φ_Q P], [φ_Q P, 0]].
//! ```
//! The invariants are metric components and the triple products
//! `h_αβ = a_αβ·(a1×a2)`, whose first and second derivatives are given in
//! [`crate::energy`]; in particular `∂h_αβ/∂a_αβ = c`, so the curvature slots enter only
//! through `c`. The general chain rule then gives, per block of `(a1, a2, a11, a12, a22)`:
//! ```text
//! (a1a2, a1a2):  Σ F_g ∂²g + Σ F_h ∂²h|_(a1,a2) + Σ_kl FF_kl d_k d_lᵀ,
//! (a1a2, a_m):   Σ F_h ∂²h|_(a1a2, a_m) + e_m cᵀ,        e_m = Σ_k FF_{h_m,k} d_k,
//! (a_m, a_n):    FF_{h_m h_n} c cᵀ,
//! ```
//! with `d_k = ∂s_k/∂(a1, a2)`. Cost: a 6×6 rank-6 update plus a few 3×3 blocks.

use std::ops::Range;

use nalgebra::Vector3;

use super::{
    add_metric_curvature, add_tangent_gradient, add_tangent_outer, add_triple_product_hessian,
    tangent_pair, triple_product_gradient, Density, DensityDerivs, Order, Tangents, DET_HESSIAN,
    TANGENT_OFFSET,
};
use crate::geometry::{slot, Jet};

/// The Helfrich bending density `(B/2)(2H − c0)² J`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Helfrich {
    /// Bending modulus `B`.
    pub modulus: f64,
    /// Spontaneous curvature `c0`, in units of `2H` (so the preferred value of `2H`).
    pub spontaneous_curvature: f64,
}

const CURVATURE_SLOTS: [usize; 3] = [slot::A11, slot::A12, slot::A22];

/// The curvature-dependent invariants of a jet on top of its [`Tangents`].
struct Invariants {
    t: Tangents,
    /// `a11, a12, a22`.
    a: [Vector3<f64>; 3],
    /// `h_αβ = a_αβ · (a1 × a2)`.
    h: [f64; 3],
    /// `Q = g22 h11 − 2 g12 h12 + g11 h22`.
    q: f64,
}

impl Invariants {
    #[inline(always)]
    fn new(jet: &Jet) -> Self {
        let t = Tangents::new(jet);
        let a = CURVATURE_SLOTS.map(|s| jet.vec(s));
        let h = a.map(|ak| ak.dot(&t.c));
        let dq = t.det_gradient();
        let q = dq[0] * h[0] + dq[1] * h[1] + dq[2] * h[2];
        Invariants { t, a, h, q }
    }
}

impl Helfrich {
    /// A bending density without spontaneous curvature.
    pub fn new(modulus: f64) -> Self {
        Helfrich {
            modulus,
            spontaneous_curvature: 0.0,
        }
    }

    pub fn with_spontaneous_curvature(modulus: f64, spontaneous_curvature: f64) -> Self {
        Helfrich {
            modulus,
            spontaneous_curvature,
        }
    }
}

impl Density for Helfrich {
    fn slots(&self) -> Range<usize> {
        slot::A1..slot::A22 + 1
    }

    #[inline]
    fn value(&self, jet: &Jet) -> f64 {
        let inv = Invariants::new(jet);
        let j = inv.t.det.sqrt();
        let r = inv.q / (inv.t.det * j) - self.spontaneous_curvature;
        0.5 * self.modulus * r * r * j
    }

    #[inline]
    fn accumulate(&self, jet: &Jet, order: Order, scale: f64, out: &mut DensityDerivs) {
        let Invariants { t: tan, a, h, q } = Invariants::new(jet);
        let b = scale * self.modulus;
        let d = tan.det;
        let j = d.sqrt();
        let t = q / (d * j);
        let r = t - self.spontaneous_curvature;
        out.value += 0.5 * b * r * r * j;
        if order < Order::Gradient {
            return;
        }

        let phi_q = b * r / d;
        let phi_d = b * r * (r - 6.0 * t) / (4.0 * j);
        let dd = tan.det_gradient();
        // Q' = (h22, −2h12, h11 | g22, −2g12, g11); D' = (dd | 0).
        let dq: [f64; 6] = [h[2], -2.0 * h[1], h[0], dd[0], dd[1], dd[2]];
        let f: [f64; 6] =
            std::array::from_fn(|k| phi_q * dq[k] + if k < 3 { phi_d * dd[k] } else { 0.0 });

        let [dg11, dg12, dg22] = tan.metric_jacobian();
        let dh = a.map(|ak| triple_product_gradient(&ak, &tan.a1, &tan.a2));
        let ds: [[f64; 6]; 6] = [
            dg11,
            dg12,
            dg22,
            tangent_pair(&dh[0][1], &dh[0][2]),
            tangent_pair(&dh[1][1], &dh[1][2]),
            tangent_pair(&dh[2][1], &dh[2][2]),
        ];
        add_tangent_gradient(out, &ds, &f);
        for (m, s) in CURVATURE_SLOTS.iter().enumerate() {
            out.add_gradient(*s, &(f[3 + m] * tan.c));
        }
        if order < Order::Hessian {
            return;
        }

        let phi_qq = b / (d * d * j);
        let phi_qd = -b * (3.0 * t + 2.0 * r) / (2.0 * d * d);
        let phi_dd = b * (18.0 * t * t + 18.0 * r * t - r * r) / (8.0 * d * j);
        let ff: [[f64; 6]; 6] = std::array::from_fn(|k| {
            std::array::from_fn(|l| {
                let dk = if k < 3 { dd[k] } else { 0.0 };
                let dl = if l < 3 { dd[l] } else { 0.0 };
                let structural = match (k < 3, l < 3) {
                    (true, true) => phi_d * DET_HESSIAN[k][l],
                    (true, false) => phi_q * DET_HESSIAN[k][l - 3],
                    (false, true) => phi_q * DET_HESSIAN[k - 3][l],
                    (false, false) => 0.0,
                };
                phi_qq * dq[k] * dq[l]
                    + phi_qd * (dq[k] * dl + dk * dq[l])
                    + phi_dd * dk * dl
                    + structural
            })
        });

        // Σ F_k ∂²s_k: identity blocks of the metric, skew blocks of the triple products.
        add_metric_curvature(out, &[f[0], f[1], f[2]]);
        for (m, s) in CURVATURE_SLOTS.iter().enumerate() {
            add_triple_product_hessian(
                out,
                f[3 + m],
                [*s, slot::A1, slot::A2],
                [&a[m], &tan.a1, &tan.a2],
            );
        }
        // Σ FF_kl ∂s_k ∂s_lᵀ, by blocks: the curvature slots see only ∂h_m/∂a_m = c.
        let e = add_tangent_outer(out, &ds, &ff);
        let c = tan.c;
        for (em, s) in e[3..].iter().zip(CURVATURE_SLOTS) {
            let col = 3 * s;
            for (i, emi) in em.iter().enumerate() {
                for (k, ck) in c.iter().enumerate() {
                    let v = emi * ck;
                    out.hessian[TANGENT_OFFSET + i][col + k] += v;
                    out.hessian[col + k][TANGENT_OFFSET + i] += v;
                }
            }
        }
        for m in 0..3 {
            for n in m..3 {
                let w = ff[3 + m][3 + n];
                let (rm, cn) = (3 * CURVATURE_SLOTS[m], 3 * CURVATURE_SLOTS[n]);
                for i in 0..3 {
                    for k in 0..3 {
                        let v = w * (c[i] * c[k]); // (c_i c_k) first: exact symmetry when m == n
                        out.hessian[rm + i][cn + k] += v;
                        if m != n {
                            out.hessian[cn + k][rm + i] += v;
                        }
                    }
                }
            }
        }
    }
}
