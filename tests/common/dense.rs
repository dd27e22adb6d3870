//! The reduced eigenproblem of vesicle::stability solved densely, for checks of the
//! sparse iterations on small meshes.

use faer::{Mat, Side};
use vesicle::stability::{ReducedProblem, Stability};

/// Eigenvalues (reduced, ascending) of H q = λ M q on the constraint subspace, dense:
/// with M diagonal its Cholesky factor is M^{1/2}, so the pencil is the symmetric
/// M^{-1/2} H M^{-1/2} on the orthogonal complement of M^{1/2}·constraints, whose
/// basis is the trailing columns of a full QR.
pub fn dense_eigenvalues(stability: &Stability, p: &ReducedProblem) -> Vec<f64> {
    let space = stability.space();
    let n = space.dim();
    let m = p.constraints.len();
    let root: Vec<f64> = p.mass.iter().map(|x| x.sqrt()).collect();
    let h = dense_symmetric(space.col_ptr(), space.row_idx(), &p.hessian);
    let a = Mat::<f64>::from_fn(n, n, |i, j| h[(i, j)] / (root[i] * root[j]));
    let y = Mat::<f64>::from_fn(n, m, |i, c| p.constraints[c][i] * root[i]);
    let q = y.qr().compute_Q();
    let null = q.subcols(m, n - m);
    let reduced = null.transpose() * &a * null;
    let eigen = reduced.self_adjoint_eigen(Side::Lower).unwrap();
    let s = eigen.S();
    (0..n - m).map(|i| s[i] / p.unit).collect()
}

/// Weinstein's residual of a pair (λ reduced, q reduced coordinates, M-normalized)
/// in reduced units, densely and without the solver's shortcut: the least-squares
/// multipliers by a QR of the constraint directions in the M^{1/2} scaling (not
/// μ = Cᵀr, which needs C M-orthonormal), so that
/// `min_μ ‖H q − λ M q − Bᵀμ‖_{M⁻¹} = ‖(I − Q Qᵀ) M^{-1/2}(H q − λ M q)‖`,
/// B = Cᵀ M, Q an orthonormal basis of M^{1/2} C.
pub fn dense_residual(stability: &Stability, p: &ReducedProblem, lambda: f64, q: &[f64]) -> f64 {
    let space = stability.space();
    let n = space.dim();
    let m = p.constraints.len();
    let h = dense_symmetric(space.col_ptr(), space.row_idx(), &p.hessian);
    let qv = Mat::<f64>::from_fn(n, 1, |i, _| q[i]);
    let hq = &h * &qv;
    let scaled = Mat::<f64>::from_fn(n, 1, |i, _| {
        (hq[(i, 0)] - lambda * p.unit * p.mass[i] * q[i]) / p.mass[i].sqrt()
    });
    let y = Mat::<f64>::from_fn(n, m, |i, c| p.constraints[c][i] * p.mass[i].sqrt());
    let basis = y.qr().compute_Q();
    let range = basis.subcols(0, m);
    let projected = &scaled - range * (range.transpose() * &scaled);
    projected.norm_l2() / p.unit
}

/// The dense symmetric matrix of an upper-triangle CSC (`col_ptr`, `row_idx`, `values`).
pub fn dense_symmetric(col_ptr: &[usize], row_idx: &[usize], values: &[f64]) -> Mat<f64> {
    let n = col_ptr.len() - 1;
    let mut a = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        for q in col_ptr[j]..col_ptr[j + 1] {
            let i = row_idx[q];
            a[(i, j)] = values[q];
            a[(j, i)] = values[q];
        }
    }
    a
}
