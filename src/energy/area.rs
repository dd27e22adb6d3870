//! Area density `f = J = |a1 × a2| = sqrt(D)`, `D = det g` (per parametric area, so
//! `Σ_qp w_qp f` is the surface area). Used for the fluid-area constraint and the
//! solid-area output.
//!
//! As a function of the metric `g = (g11, g12, g22)` (see the module doc of
//! [`crate::energy`] for `∂D/∂g` and `P = ∂²D/∂g²`):
//! ```text
//! ∂J/∂g   = ∂D/∂g / (2J),
//! ∂²J/∂g² = P / (2J) − (∂D/∂g)(∂D/∂g)ᵀ / (4J³),
//! ```
//! then the metric chain rule to `(a1, a2)`. (Equivalently `∂J/∂a1 = a2 × n`,
//! `∂J/∂a2 = n × a1`.)

use std::ops::Range;

use super::{Density, DensityDerivs, MetricDensity, Order, Tangents, DET_HESSIAN};
use crate::geometry::{slot, Jet};

/// The area element `|a1 × a2|`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Area;

impl Density for Area {
    fn slots(&self) -> Range<usize> {
        slot::A1..slot::A2 + 1
    }

    #[inline]
    fn value(&self, jet: &Jet) -> f64 {
        Tangents::new(jet).det.sqrt()
    }

    #[inline]
    fn accumulate(&self, jet: &Jet, order: Order, scale: f64, out: &mut DensityDerivs) {
        let t = Tangents::new(jet);
        let j = t.det.sqrt();
        let dd = t.det_gradient();
        // 1/D does not wait for the square root.
        let w1 = 0.5 * scale / j;
        let w2 = 0.5 * w1 / t.det;
        MetricDensity {
            value: scale * j,
            first: dd.map(|x| w1 * x),
            second: std::array::from_fn(|k| {
                std::array::from_fn(|l| w1 * DET_HESSIAN[k][l] - w2 * dd[k] * dd[l])
            }),
        }
        .accumulate(&t, order, out);
    }
}
