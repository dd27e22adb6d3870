//! The solid's two frames: the *material* frame of its flat reference and the frame
//! of its deformed shape, both from area-weighted quadrature over the solid elements.
//!
//! - Reference (material) frame: centre C = ∫X dA₀ / A_s0, normal N = ∫n₀ dA₀ / |…|
//!   (the reference is flat, so n₀ is the same everywhere and N is exact), in-plane
//!   axes e₁ = the global x-axis projected on the plane (the y-axis if x is normal to
//!   it) and e₂ = N × e₁, and the solid's radius W = sqrt(A_s0 / π), the radius of the
//!   disc of the reference area. The flat reference (src/mesh/solid.rs) is a disc up to
//!   the element-scale wiggle of its boundary, so its geodesic and projected radii
//!   coincide; defining W by the area keeps it independent of that wiggle.
//!   A material point is (r, φ): X = C + r (cos φ e₁ + sin φ e₂).
//! - Deformed frame: centroid c = ∫x dA / A_s and axis n̂ = ∫n dA / |∫n dA| over the
//!   current solid (the "axis through the solid's centroid along its mean normal").
//!   Normal deflections w = (x − c)·n̂ are measured along n̂.

use super::AnalysisError;
use crate::geometry::SurfacePoint;
use crate::model::Vesicle;
use nalgebra::Vector3;

/// One quadrature point of a solid element: its geometry and weight w_q J.
#[derive(Clone, Copy, Debug)]
pub struct SolidSample {
    pub element: usize,
    /// Its quadrature point in the element.
    pub q: usize,
    pub point: SurfacePoint,
    /// Area weight w_q · J (sums to the solid's area).
    pub weight: f64,
}

/// The limit surface of control points `x` at every quadrature point of the solid.
pub fn solid_samples(
    vesicle: &Vesicle,
    x: &[Vector3<f64>],
) -> Result<Vec<SolidSample>, AnalysisError> {
    let solid = vesicle.solid.as_ref().ok_or(AnalysisError::NoSolidDomain)?;
    let surface = &vesicle.surface;
    let mut out = Vec::new();
    for e in (0..surface.n_elements()).filter(|&e| solid.is_solid[e]) {
        for q in 0..surface.n_quadrature_points(e) {
            let point = SurfacePoint::from_jet(&surface.jet(e, q, x))?;
            out.push(SolidSample {
                element: e,
                q,
                point,
                weight: surface.weight(e, q) * point.area_element,
            });
        }
    }
    Ok(out)
}

/// Area-weighted centroid, unit mean normal and area of a set of samples.
fn centroid_and_axis(samples: &[SolidSample]) -> (Vector3<f64>, Vector3<f64>, f64) {
    let area: f64 = samples.iter().map(|s| s.weight).sum();
    let centroid = samples
        .iter()
        .map(|s| s.weight * s.point.position)
        .sum::<Vector3<f64>>()
        / area;
    let normal = samples
        .iter()
        .map(|s| s.weight * s.point.normal)
        .sum::<Vector3<f64>>()
        .normalize();
    (centroid, normal, area)
}

/// The material frame of the flat reference (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialFrame {
    pub center: Vector3<f64>,
    pub e1: Vector3<f64>,
    pub e2: Vector3<f64>,
    pub normal: Vector3<f64>,
    /// W = sqrt(A_s0/π).
    pub radius: f64,
}

impl MaterialFrame {
    /// The frame of the vesicle's reference (its initial control net).
    pub fn of_reference(vesicle: &Vesicle) -> Result<Self, AnalysisError> {
        let samples = solid_samples(vesicle, &vesicle.mesh.vertices)?;
        let (center, normal, area) = centroid_and_axis(&samples);
        let project = |a: Vector3<f64>| a - a.dot(&normal) * normal;
        let x_axis = project(Vector3::x());
        let e1 = if x_axis.norm() > 0.5 {
            x_axis.normalize()
        } else {
            project(Vector3::y()).normalize()
        };
        Ok(MaterialFrame {
            center,
            e1,
            e2: normal.cross(&e1),
            normal,
            radius: (area / std::f64::consts::PI).sqrt(),
        })
    }

    /// In-plane coordinates (X, Y) of a reference point.
    pub fn plane(&self, p: Vector3<f64>) -> [f64; 2] {
        let d = p - self.center;
        [d.dot(&self.e1), d.dot(&self.e2)]
    }

    /// The azimuth φ ∈ (−π, π] of a reference point.
    pub fn azimuth(&self, p: Vector3<f64>) -> f64 {
        let [x, y] = self.plane(p);
        y.atan2(x)
    }
}

/// The deformed solid's centroid and axis (module doc).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DeformedFrame {
    pub centroid: [f64; 3],
    pub axis: [f64; 3],
    /// The current solid area A_s (mesh units).
    pub area: f64,
}

impl DeformedFrame {
    pub fn of(samples: &[SolidSample]) -> Self {
        let (c, n, area) = centroid_and_axis(samples);
        DeformedFrame {
            centroid: [c.x, c.y, c.z],
            axis: [n.x, n.y, n.z],
            area,
        }
    }

    /// Normal deflection (x − c)·n̂.
    pub fn deflection(&self, x: Vector3<f64>) -> f64 {
        (x - Vector3::from(self.centroid)).dot(&Vector3::from(self.axis))
    }
}
