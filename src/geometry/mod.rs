//! Differential geometry of the limit surface at one quadrature point.
//!
//! Every energy of `vesicle` is a function of the local *jet* of the limit surface,
//! `j = (x, a_1, a_2, a_11, a_12, a_22)`: the position and its first and second
//! derivatives with respect to the element's barycentric parameters `(ξ¹, ξ²)`.
//! The jet is linear in the control points (`j = Σ_I N_I(ξ) x_I` with the Loop basis
//! and its derivatives), so all nonlinearity lives in small functions of `j`.
//!
//! From the jet (Cirak, Ortiz & Schröder 2000, §2):
//! - covariant metric `g_αβ = a_α · a_β`, area element `J = |a_1 × a_2| = sqrt(det g)`;
//! - unit normal `n = a_1 × a_2 / J` (outward for a counter-clockwise face);
//! - second fundamental form `b_αβ = a_αβ · n`;
//! - mean curvature `H = ½ g^{αβ} b_αβ`, Gaussian curvature `K = det b / det g`.
//!
//! Sign convention (docs/conventions.md): with the outward normal, `b_αβ` is negative
//! on a sphere, so a sphere of radius R has `H = -1/R` and `K = 1/R²`.

use nalgebra::Vector3;

/// Number of scalar entries of a jet: six 3-vectors.
pub const JET_LEN: usize = 18;

/// Index of each 3-vector of the jet in the flat layout `[x, a1, a2, a11, a12, a22]`.
pub mod slot {
    pub const X: usize = 0;
    pub const A1: usize = 1;
    pub const A2: usize = 2;
    pub const A11: usize = 3;
    pub const A12: usize = 4;
    pub const A22: usize = 5;
}

/// The local jet of the surface at a parametric point, stored flat as
/// `[x(3), a1(3), a2(3), a11(3), a12(3), a22(3)]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet(pub [f64; JET_LEN]);

impl Jet {
    pub fn zero() -> Self {
        Jet([0.0; JET_LEN])
    }

    /// The `k`-th 3-vector of the jet (see [`slot`]).
    #[inline]
    pub fn vec(&self, k: usize) -> Vector3<f64> {
        Vector3::new(self.0[3 * k], self.0[3 * k + 1], self.0[3 * k + 2])
    }

    #[inline]
    pub fn set_vec(&mut self, k: usize, v: Vector3<f64>) {
        self.0[3 * k..3 * k + 3].copy_from_slice(v.as_slice());
    }

    /// Builds the jet from basis values `phi[I] = [N, N_1, N_2, N_11, N_12, N_22]`
    /// and control points `x[I]`.
    pub fn from_basis(phi: &[[f64; 6]], x: impl Fn(usize) -> Vector3<f64>) -> Self {
        let mut j = [0.0; JET_LEN];
        for (i, p) in phi.iter().enumerate() {
            let xi = x(i);
            for (k, pk) in p.iter().enumerate() {
                j[3 * k] += pk * xi.x;
                j[3 * k + 1] += pk * xi.y;
                j[3 * k + 2] += pk * xi.z;
            }
        }
        Jet(j)
    }
}

/// Geometric quantities of the surface at a point, derived from its jet.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    pub position: Vector3<f64>,
    /// Covariant metric `[g11, g12, g22]`.
    pub metric: [f64; 3],
    /// Area element `J = |a1 × a2|`.
    pub area_element: f64,
    /// Outward unit normal.
    pub normal: Vector3<f64>,
    /// Second fundamental form `[b11, b12, b22]`.
    pub second_form: [f64; 3],
    /// Mean curvature `H = ½ g^{αβ} b_αβ` (negative on a sphere with outward normal).
    pub mean_curvature: f64,
    /// Gaussian curvature `K = det b / det g`.
    pub gaussian_curvature: f64,
}

/// Why a jet has no well-defined geometry.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("degenerate tangent plane: |a1 x a2| = {area_element:e}")]
    Degenerate { area_element: f64 },
}

impl SurfacePoint {
    pub fn from_jet(j: &Jet) -> Result<Self, GeometryError> {
        let a1 = j.vec(slot::A1);
        let a2 = j.vec(slot::A2);
        let c = a1.cross(&a2);
        let area_element = c.norm();
        // Written to reject NaN as well as zero and infinity.
        if area_element.is_nan() || area_element <= 0.0 || area_element.is_infinite() {
            return Err(GeometryError::Degenerate { area_element });
        }
        let normal = c / area_element;
        let g11 = a1.dot(&a1);
        let g12 = a1.dot(&a2);
        let g22 = a2.dot(&a2);
        let det_g = g11 * g22 - g12 * g12;
        let b11 = j.vec(slot::A11).dot(&normal);
        let b12 = j.vec(slot::A12).dot(&normal);
        let b22 = j.vec(slot::A22).dot(&normal);
        let mean_curvature = 0.5 * (g22 * b11 - 2.0 * g12 * b12 + g11 * b22) / det_g;
        let gaussian_curvature = (b11 * b22 - b12 * b12) / det_g;
        Ok(SurfacePoint {
            position: j.vec(slot::X),
            metric: [g11, g12, g22],
            area_element,
            normal,
            second_form: [b11, b12, b22],
            mean_curvature,
            gaussian_curvature,
        })
    }
}
