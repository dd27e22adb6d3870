//! Dense 2×2 systems: the solve and the inertia of a 2×2 matrix, as met in the
//! Schur complement of two global constraints (a bordered system's 2×2 block).
//!
//! The solve is Cramer's rule, `x = adj(s) b / det s`, refused (`None`) when det s is
//! not finite or |det s| ≤ 1e-300: an exactly or numerically singular block, whose
//! quotient would overflow or divide by zero. The inertia counts the positive
//! eigenvalues of the symmetric part `(s + sᵀ)/2`, in closed form
//! `λ± = (a + d)/2 ± √(((a − d)/2)² + b²)`; a zero eigenvalue is not positive.

/// Solution of `s x = b`, `None` when s is singular (module doc).
pub fn solve(s: [[f64; 2]; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
    if !det.is_finite() || det.abs() <= 1e-300 {
        return None;
    }
    Some([
        (s[1][1] * b[0] - s[0][1] * b[1]) / det,
        (s[0][0] * b[1] - s[1][0] * b[0]) / det,
    ])
}

/// The number of positive eigenvalues of the symmetric part of `s` (module doc).
pub fn positive_eigenvalues(s: [[f64; 2]; 2]) -> usize {
    let (a, d, b) = (s[0][0], s[1][1], 0.5 * (s[0][1] + s[1][0]));
    let disc = ((a - d) * (a - d) / 4.0 + b * b).sqrt();
    let mid = (a + d) / 2.0;
    [mid + disc, mid - disc]
        .iter()
        .filter(|&&l| l > 0.0)
        .count()
}
