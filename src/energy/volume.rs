//! Enclosed-volume density `f = (1/3) x·(a1 × a2)`.
//!
//! By the divergence theorem `V = (1/3) ∮ x·n dA`, and `n dA = (a1 × a2) dξ¹dξ²`, so the
//! sum of `w_qp f` over a closed surface with outward orientation is its volume
//! (independent of the origin; the density itself is not translation invariant).
//!
//! `f` is a third of the triple product `T = x·(a1×a2)` (module doc of
//! [`crate::energy`]):
//! ```text
//! ∂f/∂x = (a1×a2)/3,   ∂f/∂a1 = (a2×x)/3,   ∂f/∂a2 = (x×a1)/3,
//! ∂²f/∂x∂a1 = −[a2]×/3,   ∂²f/∂a1∂a2 = −[x]×/3,   ∂²f/∂a2∂x = −[a1]×/3,
//! ```
//! and zero diagonal blocks.

use std::ops::Range;

use super::{add_triple_product_hessian, triple_product_gradient, Density, DensityDerivs, Order};
use crate::geometry::{slot, Jet};

/// The volume density `(1/3) x·(a1 × a2)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Volume;

const SLOTS: [usize; 3] = [slot::X, slot::A1, slot::A2];

impl Density for Volume {
    fn slots(&self) -> Range<usize> {
        slot::X..slot::A2 + 1
    }

    #[inline]
    fn value(&self, jet: &Jet) -> f64 {
        jet.vec(slot::X)
            .dot(&jet.vec(slot::A1).cross(&jet.vec(slot::A2)))
            / 3.0
    }

    #[inline]
    fn accumulate(&self, jet: &Jet, order: Order, scale: f64, out: &mut DensityDerivs) {
        let vecs = SLOTS.map(|s| jet.vec(s));
        let [x, a1, a2] = &vecs;
        let grad = triple_product_gradient(x, a1, a2);
        out.value += scale * (x.dot(&grad[0]) / 3.0);
        let w = scale / 3.0;
        if order < Order::Gradient {
            return;
        }
        for (s, g) in SLOTS.iter().zip(&grad) {
            out.add_gradient(*s, &(w * g));
        }
        if order < Order::Hessian {
            return;
        }
        add_triple_product_hessian(out, w, SLOTS, [x, a1, a2]);
    }
}
