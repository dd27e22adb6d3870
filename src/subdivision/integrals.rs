//! Global integrals of the limit surface by element quadrature:
//! area `∫ dA`, volume `⅓ ∮ x·n dA`, the bending integral `∫ (2H)² dA / 16π`
//! (1 for any sphere) and the Gauss–Bonnet ratio `∫ K dA / 4π` (1 for genus 0).
//! `dA = J dξ¹dξ²` with `J = |a_1 × a_2|` on the parametric triangle.

use super::LoopSurface;
use crate::geometry::{GeometryError, SurfacePoint};
use nalgebra::Vector3;
use rayon::prelude::*;
use std::f64::consts::PI;

/// Integrals of the limit surface over all elements or a subset.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct SurfaceIntegrals {
    pub area: f64,
    pub volume: f64,
    /// `∫ (2H)² dA / 16π`.
    pub bending_integral: f64,
    /// `∫ K dA / 4π`.
    pub gauss_bonnet: f64,
}

impl SurfaceIntegrals {
    fn add(self, o: Self) -> Self {
        SurfaceIntegrals {
            area: self.area + o.area,
            volume: self.volume + o.volume,
            bending_integral: self.bending_integral + o.bending_integral,
            gauss_bonnet: self.gauss_bonnet + o.gauss_bonnet,
        }
    }

    /// Integrals over the elements for which `select(e)` holds.
    pub fn over(
        surface: &LoopSurface,
        x: &[Vector3<f64>],
        select: impl Fn(usize) -> bool + Sync,
    ) -> Result<Self, GeometryError> {
        (0..surface.n_elements())
            .into_par_iter()
            .filter(|&e| select(e))
            .map(|e| {
                let mut acc = SurfaceIntegrals::default();
                for q in 0..surface.n_quadrature_points(e) {
                    let p = SurfacePoint::from_jet(&surface.jet(e, q, x))?;
                    let da = surface.weight(e, q) * p.area_element;
                    acc.area += da;
                    acc.volume += da * p.position.dot(&p.normal) / 3.0;
                    acc.bending_integral += da * (2.0 * p.mean_curvature).powi(2) / (16.0 * PI);
                    acc.gauss_bonnet += da * p.gaussian_curvature / (4.0 * PI);
                }
                Ok(acc)
            })
            .collect::<Result<Vec<_>, _>>()
            // Summed pairwise in a tree fixed by the element count, not by rayon's
            // reduction tree: that tree follows the thread count, and these integrals
            // set the vesicle's area target, so its bits (and every solve after it)
            // would too.
            .map(|elements| pairwise_sum(&elements))
    }

    /// Integrals over the whole closed surface.
    pub fn of(surface: &LoopSurface, x: &[Vector3<f64>]) -> Result<Self, GeometryError> {
        Self::over(surface, x, |_| true)
    }

    /// Reduced volume `v̄ = sqrt(36π) V / A^{3/2}` (1 for a sphere).
    pub fn reduced_volume(&self) -> f64 {
        (36.0 * PI).sqrt() * self.volume / self.area.powf(1.5)
    }
}

/// The sum of `parts`, halving recursively (a tree fixed by the count alone).
fn pairwise_sum(parts: &[SurfaceIntegrals]) -> SurfaceIntegrals {
    match parts.len() {
        0 => SurfaceIntegrals::default(),
        1 => parts[0],
        n => {
            let (a, b) = parts.split_at(n / 2);
            pairwise_sum(a).add(pairwise_sum(b))
        }
    }
}
