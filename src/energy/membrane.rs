//! St Venant–Kirchhoff membrane energy of the solid domain (docs/conventions.md):
//! ```text
//! W = Y/(2(1+ν)) [ tr(ε²) + ν/(1−ν) (tr ε)² ]      per unit reference area,
//! ε = ½ G⁻¹ (g − G)                                 mixed Green–Lagrange strain,
//! f = W sqrt(det G)                                 per unit parametric area,
//! ```
//! with `g` the current metric of `(a1, a2)` and `G` the reference metric stored per
//! quadrature point. `Y` is the 2D Young modulus; `−1 < ν < 1`.
//!
//! # Derivation
//! Write the covariant strain `E = ½(g − G)` in the variables `(E11, E12, E22)` (`E12`
//! once) and `Γ = G⁻¹ = (Γ11, Γ12, Γ22)`. Then `tr ε = Γ^{αβ} E_αβ = aᵀE` with
//! `a = (Γ11, 2Γ12, Γ22)`, and `tr(ε²) = Γ^{αγ} E_γβ Γ^{βδ} E_δα = EᵀTE` with
//! ```text
//!     ⎡ Γ11²        2Γ11Γ12            Γ12²    ⎤
//! T = ⎢ 2Γ11Γ12     2Γ12² + 2Γ11Γ22    2Γ22Γ12 ⎥
//!     ⎣ Γ12²        2Γ22Γ12            Γ22²    ⎦
//! ```
//! (from `tr(Γ e_ab Γ e_cd) = Γ_da Γ_bc` for matrix units `e_ab`). So
//! `f = Eᵀ M E` with the constant symmetric `M = sqrt(det G) μ (T + κ a aᵀ)`,
//! `μ = Y/(2(1+ν))`, `κ = ν/(1−ν)`, and since `∂E/∂g = ½`:
//! ```text
//! ∂f/∂g = M E,        ∂²f/∂g² = ½ M        (constant),
//! ```
//! followed by the metric chain rule to `(a1, a2)` shared with [`super::area`]. The
//! energy is quadratic in `g`, so all of its nonlinearity in the jet comes from `g` being
//! quadratic in `(a1, a2)`. `M` is positive definite for `−1 < ν < 1`
//! (`(tr ε)² ≤ 2 tr ε²`), so the Hessian at `g = G` is positive semidefinite.

use std::ops::Range;

use super::{Density, DensityDerivs, MetricDensity, Order, Tangents};
use crate::geometry::{slot, GeometryError, Jet, SurfacePoint};

/// Elastic constants of the solid membrane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SvkMaterial {
    /// 2D Young modulus `Y` (energy per area).
    pub young: f64,
    /// Poisson ratio `ν`, `−1 < ν < 1`.
    pub poisson: f64,
}

impl SvkMaterial {
    /// Shear modulus `μ = Y/(2(1+ν))`, the prefactor of `W`.
    pub fn shear_modulus(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }
}

/// The reference (stress-free) metric `G` at one quadrature point, with its inverse and
/// area element precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceMetric {
    /// `[G11, G12, G22]`.
    pub metric: [f64; 3],
    /// `G⁻¹ = [G^11, G^12, G^22]`.
    pub inverse: [f64; 3],
    /// `sqrt(det G)`: reference area per parametric area.
    pub area_element: f64,
}

impl ReferenceMetric {
    /// Precondition: `G` positive definite.
    pub fn new(metric: [f64; 3]) -> Self {
        let [g11, g12, g22] = metric;
        let det = g11 * g22 - g12 * g12;
        ReferenceMetric {
            metric,
            inverse: [g22 / det, -g12 / det, g11 / det],
            area_element: det.sqrt(),
        }
    }

    /// Covariant Green–Lagrange strain `E = ½(g − G)` as `[E11, E12, E22]`.
    #[inline(always)]
    fn strain(&self, g: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|k| 0.5 * (g[k] - self.metric[k]))
    }
}

/// Strain measures at a point, for output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrainInvariants {
    /// `tr ε` (areal strain to first order).
    pub trace: f64,
    /// Eigenvalues of the mixed strain `ε = G⁻¹E`, largest first. `ε` is self-adjoint
    /// with respect to `G`, so they are real.
    pub principal: [f64; 2],
    /// `W`, strain energy per unit reference area.
    pub energy_density: f64,
}

/// The SVK membrane density at one quadrature point: material and reference metric,
/// with the constant quadratic form `M` of the module doc precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SvkMembrane {
    pub material: SvkMaterial,
    pub reference: ReferenceMetric,
    /// `f = Eᵀ M E` with `E = [E11, E12, E22]`.
    stiffness: [[f64; 3]; 3],
}

impl SvkMembrane {
    pub fn new(material: SvkMaterial, reference: ReferenceMetric) -> Self {
        let [i11, i12, i22] = reference.inverse;
        let t = [
            [i11 * i11, 2.0 * i11 * i12, i12 * i12],
            [
                2.0 * i11 * i12,
                2.0 * (i12 * i12 + i11 * i22),
                2.0 * i22 * i12,
            ],
            [i12 * i12, 2.0 * i22 * i12, i22 * i22],
        ];
        let a = [i11, 2.0 * i12, i22];
        let kappa = material.poisson / (1.0 - material.poisson);
        let w = reference.area_element * material.shear_modulus();
        SvkMembrane {
            material,
            reference,
            stiffness: std::array::from_fn(|k| {
                std::array::from_fn(|l| w * (t[k][l] + kappa * a[k] * a[l]))
            }),
        }
    }

    /// `M E`.
    #[inline(always)]
    fn stress(&self, e: &[f64; 3]) -> [f64; 3] {
        self.stiffness
            .map(|row| row[0] * e[0] + row[1] * e[1] + row[2] * e[2])
    }

    /// Strain invariants of the jet relative to this point's reference metric.
    pub fn strain_invariants(&self, jet: &Jet) -> Result<StrainInvariants, GeometryError> {
        let point = SurfacePoint::from_jet(jet)?;
        let [e11, e12, e22] = self.reference.strain(&point.metric);
        let [i11, i12, i22] = self.reference.inverse;
        let trace = i11 * e11 + 2.0 * i12 * e12 + i22 * e22;
        let det = (e11 * e22 - e12 * e12) * (i11 * i22 - i12 * i12);
        // The discriminant is ≥ 0 exactly; clamp the rounding of an isotropic strain.
        let radius = (0.25 * trace * trace - det).max(0.0).sqrt();
        Ok(StrainInvariants {
            trace,
            principal: [0.5 * trace + radius, 0.5 * trace - radius],
            energy_density: self.value(jet) / self.reference.area_element,
        })
    }
}

impl Density for SvkMembrane {
    fn slots(&self) -> Range<usize> {
        slot::A1..slot::A2 + 1
    }

    #[inline]
    fn value(&self, jet: &Jet) -> f64 {
        let e = self.reference.strain(&Tangents::new(jet).g);
        let s = self.stress(&e);
        e[0] * s[0] + e[1] * s[1] + e[2] * s[2]
    }

    #[inline]
    fn accumulate(&self, jet: &Jet, order: Order, scale: f64, out: &mut DensityDerivs) {
        let t = Tangents::new(jet);
        let e = self.reference.strain(&t.g);
        let s = self.stress(&e);
        MetricDensity {
            value: scale * (e[0] * s[0] + e[1] * s[1] + e[2] * s[2]),
            first: s.map(|x| scale * x),
            second: self.stiffness.map(|row| row.map(|x| 0.5 * scale * x)),
        }
        .accumulate(&t, order, out);
    }
}
