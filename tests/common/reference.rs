//! Independent textbook formulas of the energy densities, generic over num-dual's
//! dual numbers: the automatic-differentiation reference of the hand-written
//! derivatives (tests/energy_density.rs per density, tests/element_autodiff.rs per
//! element through the Loop basis).

use nalgebra::{Matrix2, SVector};
use num_dual::DualNum;
use vesicle::geometry::{slot, JET_LEN};

pub fn v3<D: Copy>(j: &SVector<D, JET_LEN>, k: usize) -> [D; 3] {
    [j[3 * k], j[3 * k + 1], j[3 * k + 2]]
}

pub fn dot<D: DualNum<Primitive = f64> + Copy>(a: [D; 3], b: [D; 3]) -> D {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub fn cross<D: DualNum<Primitive = f64> + Copy>(a: [D; 3], b: [D; 3]) -> [D; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `(B/2)(2H − c0)² J` from the unit normal and `b_αβ`, as in a textbook.
pub fn reference_bending<D: DualNum<Primitive = f64> + Copy>(
    j: &SVector<D, JET_LEN>,
    b: f64,
    c0: f64,
) -> D {
    let (a1, a2) = (v3(j, slot::A1), v3(j, slot::A2));
    let c = cross(a1, a2);
    let area = dot(c, c).sqrt();
    let n = c.map(|x| x / area);
    let [b11, b12, b22] = [slot::A11, slot::A12, slot::A22].map(|s| dot(v3(j, s), n));
    let (g11, g12, g22) = (dot(a1, a1), dot(a1, a2), dot(a2, a2));
    let two_h = (g22 * b11 - g12 * b12 * 2.0 + g11 * b22) / (g11 * g22 - g12 * g12);
    (two_h - c0).powi(2) * area * (0.5 * b)
}

/// SVK from the mixed strain matrix `ε = G⁻¹ E` built by a matrix product.
pub fn reference_membrane<D: DualNum<Primitive = f64> + Copy>(
    j: &SVector<D, JET_LEN>,
    young: f64,
    nu: f64,
    g0: [f64; 3],
) -> D {
    let (a1, a2) = (v3(j, slot::A1), v3(j, slot::A2));
    let gi = Matrix2::new(g0[0], g0[1], g0[1], g0[2])
        .try_inverse()
        .unwrap();
    let e = [
        [(dot(a1, a1) - g0[0]) * 0.5, (dot(a1, a2) - g0[1]) * 0.5],
        [(dot(a1, a2) - g0[1]) * 0.5, (dot(a2, a2) - g0[2]) * 0.5],
    ];
    let eps: [[D; 2]; 2] = std::array::from_fn(|r| {
        std::array::from_fn(|c| e[0][c] * gi[(r, 0)] + e[1][c] * gi[(r, 1)])
    });
    let tr = eps[0][0] + eps[1][1];
    let tr2 = eps[0][0] * eps[0][0] + eps[0][1] * eps[1][0] * 2.0 + eps[1][1] * eps[1][1];
    let sqrt_det = (g0[0] * g0[2] - g0[1] * g0[1]).sqrt();
    (tr2 + tr * tr * (nu / (1.0 - nu))) * (young / (2.0 * (1.0 + nu)) * sqrt_det)
}

pub fn reference_area<D: DualNum<Primitive = f64> + Copy>(j: &SVector<D, JET_LEN>) -> D {
    let c = cross(v3(j, slot::A1), v3(j, slot::A2));
    dot(c, c).sqrt()
}

pub fn reference_volume<D: DualNum<Primitive = f64> + Copy>(j: &SVector<D, JET_LEN>) -> D {
    dot(v3(j, slot::X), cross(v3(j, slot::A1), v3(j, slot::A2))) * (1.0 / 3.0)
}
