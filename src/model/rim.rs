//! How well a composite's flat reference reproduces the round solid it stands for: the
//! limit rim of the reference (the image of the boundary loop's control edges on the
//! Loop limit surface of the reference net) against the circle of radius W = sin θ_c in
//! the plane z = cos θ_c, and the reference solid area A_s0 (the quadrature of the
//! reference limit surface over the solid elements) against the disc's πW².
//!
//! The limit rim is sampled where [`SurfaceSampler`] evaluates the surface: at the rim's
//! control vertices and the midpoints of its edges.

use super::error::Result;
use super::{SurfaceSampler, Vesicle};

/// Deviations of a composite's reference from the round disc (lengths in units of the
/// unit sphere the net was built on).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RimFidelity {
    /// W, the radius of the cap's circle.
    pub disc_radius: f64,
    /// The largest |r − W| over the samples of the limit rim, r the distance from the axis.
    pub max_radial_deviation: f64,
    /// The largest |z − cos θ_c| over the same samples (0 up to rounding: the reference
    /// net is planar).
    pub max_height_deviation: f64,
    /// A_s0 as the solve uses it.
    pub reference_area: f64,
    /// πW².
    pub disc_area: f64,
    /// The rim samples' number.
    pub samples: usize,
}

impl RimFidelity {
    /// The figures of a composite vesicle (`None` for a pure fluid).
    pub fn of(vesicle: &Vesicle) -> Result<Option<Self>> {
        let Some(solid) = &vesicle.solid else {
            return Ok(None);
        };
        let Some(phi) = vesicle.parameters().solid_fraction else {
            return Ok(None);
        };
        let cap_height = 1.0 - 2.0 * crate::mesh::solid::cap_fraction_of(phi);
        let disc_radius = (1.0 - cap_height * cap_height).sqrt();
        let sampler = SurfaceSampler::new(vesicle)?;
        let sampled = sampler.sample(vesicle, &solid.reference_points)?;
        let mut rim: Vec<u32> = sampled.boundary_edges.iter().flatten().copied().collect();
        rim.sort_unstable();
        rim.dedup();
        let (mut radial, mut height) = (0.0f64, 0.0f64);
        for &v in &rim {
            let p = sampled.positions[v as usize];
            radial = radial.max((p.x.hypot(p.y) - disc_radius).abs());
            height = height.max((p.z - cap_height).abs());
        }
        Ok(Some(RimFidelity {
            disc_radius,
            max_radial_deviation: radial,
            max_height_deviation: height,
            reference_area: solid.reference_area,
            disc_area: std::f64::consts::PI * disc_radius * disc_radius,
            samples: rim.len(),
        }))
    }
}
