//! The twelve quartic box-spline basis functions of a regular Loop patch.
//!
//! A triangle whose three corners have valence 6 is a regular patch: its limit
//! surface is a quartic three-directional box spline over 12 control points
//! (Stam 1998, "Evaluation of Loop subdivision surfaces", appendix), numbered on
//! the triangular lattice
//!
//! ```text
//!         1   2
//!       3   4   5
//!     6   7   8   9
//!       10  11  12
//! ```
//!
//! The element is the triangle (4, 7, 8) with barycentric coordinates
//! `(u, v, w)`, `u = 1 - v - w`: vertex 4 at u = 1, 7 at v = 1, 8 at w = 1, so the
//! parametric coordinates are `(ξ¹, ξ²) = (v, w)`. Each basis function is a
//! homogeneous quartic in (u, v, w) with integer coefficients over 12; they are
//! stored as monomial lists and differentiated exactly through `∂/∂v = ∂_v − ∂_u`,
//! `∂/∂w = ∂_w − ∂_u`. In terms of the element's counter-clockwise face (a, b, c)
//! the lattice is found by `apex` lookups (see [`super::patch`]).

/// `(coefficient, power of u, power of v, power of w)`; the basis is Σ coef·u^i v^j w^k / 12.
type Monomial = (f64, i32, i32, i32);

const BASIS: [&[Monomial]; 12] = [
    &[(1., 4, 0, 0), (2., 3, 1, 0)],
    &[(1., 4, 0, 0), (2., 3, 0, 1)],
    &[
        (1., 4, 0, 0),
        (2., 3, 0, 1),
        (6., 3, 1, 0),
        (6., 2, 1, 1),
        (12., 2, 2, 0),
        (6., 1, 2, 1),
        (6., 1, 3, 0),
        (2., 0, 3, 1),
        (1., 0, 4, 0),
    ],
    &[
        (6., 4, 0, 0),
        (24., 3, 0, 1),
        (24., 2, 0, 2),
        (8., 1, 0, 3),
        (1., 0, 0, 4),
        (24., 3, 1, 0),
        (60., 2, 1, 1),
        (36., 1, 1, 2),
        (6., 0, 1, 3),
        (24., 2, 2, 0),
        (36., 1, 2, 1),
        (12., 0, 2, 2),
        (8., 1, 3, 0),
        (6., 0, 3, 1),
        (1., 0, 4, 0),
    ],
    &[
        (1., 4, 0, 0),
        (6., 3, 0, 1),
        (12., 2, 0, 2),
        (6., 1, 0, 3),
        (1., 0, 0, 4),
        (2., 3, 1, 0),
        (6., 2, 1, 1),
        (6., 1, 1, 2),
        (2., 0, 1, 3),
    ],
    &[(2., 1, 3, 0), (1., 0, 4, 0)],
    &[
        (1., 4, 0, 0),
        (6., 3, 0, 1),
        (12., 2, 0, 2),
        (6., 1, 0, 3),
        (1., 0, 0, 4),
        (8., 3, 1, 0),
        (36., 2, 1, 1),
        (36., 1, 1, 2),
        (8., 0, 1, 3),
        (24., 2, 2, 0),
        (60., 1, 2, 1),
        (24., 0, 2, 2),
        (24., 1, 3, 0),
        (24., 0, 3, 1),
        (6., 0, 4, 0),
    ],
    &[
        (1., 4, 0, 0),
        (8., 3, 0, 1),
        (24., 2, 0, 2),
        (24., 1, 0, 3),
        (6., 0, 0, 4),
        (6., 3, 1, 0),
        (36., 2, 1, 1),
        (60., 1, 1, 2),
        (24., 0, 1, 3),
        (12., 2, 2, 0),
        (36., 1, 2, 1),
        (24., 0, 2, 2),
        (6., 1, 3, 0),
        (8., 0, 3, 1),
        (1., 0, 4, 0),
    ],
    &[(2., 1, 0, 3), (1., 0, 0, 4)],
    &[(2., 0, 3, 1), (1., 0, 4, 0)],
    &[
        (2., 1, 0, 3),
        (1., 0, 0, 4),
        (6., 1, 1, 2),
        (6., 0, 1, 3),
        (6., 1, 2, 1),
        (12., 0, 2, 2),
        (2., 1, 3, 0),
        (6., 0, 3, 1),
        (1., 0, 4, 0),
    ],
    &[(2., 0, 1, 3), (1., 0, 0, 4)],
];

/// Lattice coordinates of the 12 control points in the basis e_v = x_7 − x_4,
/// e_w = x_8 − x_4 (the element is then (0,0), (1,0), (0,1)).
pub const LATTICE: [[i32; 2]; 12] = [
    [0, -1],
    [-1, 0],
    [1, -1],
    [0, 0],
    [-1, 1],
    [2, -1],
    [1, 0],
    [0, 1],
    [-1, 2],
    [2, 0],
    [1, 1],
    [0, 2],
];

/// Values and parametric derivatives of one basis function:
/// `[N, N_,v, N_,w, N_,vv, N_,vw, N_,ww]`.
pub type BasisJet = [f64; 6];

/// `x^n` with the convention that negative powers (from differentiating a zero
/// power) multiply a zero coefficient, so return 0 for them.
#[inline]
fn pw(x: f64, n: i32) -> f64 {
    if n < 0 {
        0.0
    } else {
        x.powi(n)
    }
}

/// Partial derivative of a monomial in the homogeneous coordinates, of orders
/// `(du, dv, dw)` applied to `u^i v^j w^k`, evaluated at (u, v, w).
fn monomial_partial(m: &Monomial, d: [i32; 3], uvw: [f64; 3]) -> f64 {
    let (c, i, j, k) = *m;
    let falling = |n: i32, r: i32| (0..r).map(|s| (n - s) as f64).product::<f64>();
    c * falling(i, d[0])
        * falling(j, d[1])
        * falling(k, d[2])
        * pw(uvw[0], i - d[0])
        * pw(uvw[1], j - d[1])
        * pw(uvw[2], k - d[2])
}

/// The 12 regular basis functions and their first and second derivatives with
/// respect to (v, w) at the parametric point (v, w).
pub fn regular_basis(v: f64, w: f64) -> [BasisJet; 12] {
    let uvw = [1.0 - v - w, v, w];
    // Directional derivatives: d/dv = ∂v − ∂u, d/dw = ∂w − ∂u; expanded into the
    // homogeneous partials with their signs.
    let dv: [([i32; 3], f64); 2] = [([0, 1, 0], 1.0), ([1, 0, 0], -1.0)];
    let dw: [([i32; 3], f64); 2] = [([0, 0, 1], 1.0), ([1, 0, 0], -1.0)];
    let add = |a: [i32; 3], b: [i32; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
    let mut out = [[0.0; 6]; 12];
    for (n, poly) in BASIS.iter().enumerate() {
        let eval = |d: [i32; 3]| {
            poly.iter()
                .map(|m| monomial_partial(m, d, uvw))
                .sum::<f64>()
        };
        let first = |dir: &[([i32; 3], f64); 2]| dir.iter().map(|(d, s)| s * eval(*d)).sum::<f64>();
        let second = |p: &[([i32; 3], f64); 2], q: &[([i32; 3], f64); 2]| {
            let mut acc = 0.0;
            for (a, sa) in p {
                for (b, sb) in q {
                    acc += sa * sb * eval(add(*a, *b));
                }
            }
            acc
        };
        out[n] = [
            eval([0, 0, 0]),
            first(&dv),
            first(&dw),
            second(&dv, &dv),
            second(&dv, &dw),
            second(&dw, &dw),
        ]
        .map(|x| x / 12.0);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partition_of_unity_and_linear_precision() {
        let lat = LATTICE.map(|p| p.map(f64::from));
        for &(v, w) in &[(0.1, 0.2), (0.3, 0.6), (0.0, 0.0), (1.0, 0.0), (0.25, 0.25)] {
            let b = regular_basis(v, w);
            let mut s = [0.0; 6];
            let mut x = [[0.0; 6]; 2];
            for (n, bn) in b.iter().enumerate() {
                for k in 0..6 {
                    s[k] += bn[k];
                    x[0][k] += bn[k] * lat[n][0];
                    x[1][k] += bn[k] * lat[n][1];
                }
            }
            let expect = [1.0, 0., 0., 0., 0., 0.];
            for k in 0..6 {
                assert!((s[k] - expect[k]).abs() < 1e-14, "unity {k}: {}", s[k]);
            }
            let ex = [[v, 1., 0., 0., 0., 0.], [w, 0., 1., 0., 0., 0.]];
            for c in 0..2 {
                for k in 0..6 {
                    assert!((x[c][k] - ex[c][k]).abs() < 1e-14, "linear {c} {k}");
                }
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let (v, w) = (0.21, 0.37);
        let h = 1e-5;
        let b = regular_basis(v, w);
        let bvp = regular_basis(v + h, w);
        let bvm = regular_basis(v - h, w);
        let bwp = regular_basis(v, w + h);
        let bwm = regular_basis(v, w - h);
        for n in 0..12 {
            let fd = [
                (bvp[n][0] - bvm[n][0]) / (2.0 * h),
                (bwp[n][0] - bwm[n][0]) / (2.0 * h),
                (bvp[n][1] - bvm[n][1]) / (2.0 * h),
                (bwp[n][1] - bwm[n][1]) / (2.0 * h),
                (bvp[n][2] - bvm[n][2]) / (2.0 * h),
                (bwp[n][2] - bwm[n][2]) / (2.0 * h),
            ];
            let an = [b[n][1], b[n][2], b[n][3], b[n][4], b[n][4], b[n][5]];
            for k in 0..6 {
                assert!((fd[k] - an[k]).abs() < 1e-8, "basis {n} derivative {k}");
            }
        }
    }
}
