//! Null vectors of `G_u` at a located point, by inverse iteration on its factor.
//!
//! At a located fold or branch point `G_u` has an eigenvalue μ₁ ≈ 0, so inverse
//! iteration `Q ← orth(G_u⁻¹ Q)` converges at the rate |μ₁/μ₂| per step: one or two
//! steps suffice for a simple zero. With k columns (block inverse iteration) the
//! iteration converges to the invariant subspace of the k eigenvalues nearest zero
//! at the rate |μ_k/μ_{k+1}|; k = 2 resolves the pairs of nearly equal eigenvalues of
//! O(2)-symmetric problems discretized on a mesh that splits them slightly, where a
//! single vector would be an arbitrary mixture of the two modes.
//!
//! The Ritz step works for non-symmetric `G_u` too: with `Y = G_u Q` (k products),
//! the eigenvectors v of the k × k Gram matrix `YᵀY` (ascending) give the unit
//! vectors `φ = Q v` of the subspace that minimize `‖G_u φ‖`, the reported residual.
//! `φᵀ G_u φ` is also reported: for symmetric `G_u` it is the signed eigenvalue.
//!
//! The same block iteration, warm-started from point to point, gives the signed
//! Ritz values of `Qᵀ G_u Q` that serve as the branch-point test function of
//! [`super::detect`]. The left null vector ψ (`ψᵀ G_u = 0`), needed by the
//! algebraic bifurcation equation, comes from inverse iteration with the
//! transposed solve.

use super::problem::Result;
use super::problem::{ContinuationProblem, Spectrum};
use super::record::NullVector;
use super::space::{axpy, dot, norm, normalize_signed};
use crate::numerics::random::SplitMix;
use nalgebra::DMatrix;

/// Subspace change below which block inverse iteration stops.
const SUBSPACE_TOLERANCE: f64 = 1e-12;

/// An orthonormal n × k block: the first columns of `start` (column-major, any
/// number), completed by deterministic random vectors.
pub(super) fn start_block(start: &[f64], n: usize, k: usize) -> Vec<f64> {
    let mut rng = SplitMix(0x5EED_0F4E);
    let mut q: Vec<f64> = (0..n * k).map(|_| rng.next()).collect();
    let given = start.len().min(n * k);
    q[..given].copy_from_slice(&start[..given]);
    orthonormalize(&mut q, n);
    q
}

/// Block inverse iteration `Q ← orth(G_u⁻¹ Q)` on the prepared factor, at most
/// `iterations` times, stopping when the span settles.
pub(super) fn inverse_iterate<P: ContinuationProblem + ?Sized>(
    problem: &mut P,
    q: &mut Vec<f64>,
    iterations: usize,
) -> Result<()> {
    let n = problem.dim();
    let k = q.len() / n;
    for _ in 0..iterations {
        let mut next = q.clone();
        problem.solve(&mut next, k)?;
        orthonormalize(&mut next, n);
        // The part of the new basis outside the old span.
        let change = next
            .chunks(n)
            .map(|v| {
                let mut r = v.to_vec();
                for old in q.chunks(n) {
                    axpy(-dot(old, v), old, &mut r);
                }
                norm(&r)
            })
            .fold(0.0, f64::max);
        *q = next;
        if change < SUBSPACE_TOLERANCE {
            break;
        }
    }
    Ok(())
}

/// `G_u Q`, column by column.
fn apply_block<P: ContinuationProblem + ?Sized>(problem: &mut P, q: &[f64]) -> Result<Vec<f64>> {
    let n = problem.dim();
    let mut y = vec![0.0; q.len()];
    for (qj, yj) in q.chunks(n).zip(y.chunks_mut(n)) {
        problem.apply_jacobian(qj, yj)?;
    }
    Ok(y)
}

/// The k × k matrix `AᵀB` of two n × k blocks.
fn gram(a: &[f64], b: &[f64], n: usize) -> DMatrix<f64> {
    let k = a.len() / n;
    DMatrix::from_fn(k, k, |i, j| {
        dot(&a[i * n..(i + 1) * n], &b[j * n..(j + 1) * n])
    })
}

/// Signed Ritz values of `G_u` on the span of Q, ascending: the eigenvalues of
/// `Qᵀ G_u Q` (symmetrized). For symmetric `G_u` and Q spanning the eigenvectors of
/// the k eigenvalues nearest zero, these are those eigenvalues.
pub(super) fn ritz_values<P: ContinuationProblem + ?Sized>(
    problem: &mut P,
    q: &[f64],
) -> Result<Vec<f64>> {
    let n = problem.dim();
    let y = apply_block(problem, q)?;
    let b = gram(q, &y, n);
    let mut values: Vec<f64> = (0.5 * (&b + b.transpose()))
        .symmetric_eigenvalues()
        .iter()
        .copied()
        .collect();
    values.sort_by(f64::total_cmp);
    Ok(values)
}

/// The k null vectors of the prepared `G_u` nearest zero, starting from `start`
/// (n × m, completed by deterministic random vectors).
pub(super) fn null_vectors<P: ContinuationProblem + ?Sized>(
    problem: &mut P,
    start: &[f64],
    k: usize,
    max_iterations: usize,
) -> Result<Vec<NullVector>> {
    let n = problem.dim();
    let k = k.clamp(1, n);
    let mut q = start_block(start, n, k);
    inverse_iterate(problem, &mut q, max_iterations)?;
    // Ritz step on ‖G_u φ‖ (module doc).
    let y = apply_block(problem, &q)?;
    let eigen = gram(&y, &y, n).symmetric_eigen();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    let mut vectors = Vec::with_capacity(k);
    for &i in &order {
        let v = eigen.eigenvectors.column(i);
        let mut phi = vec![0.0; n];
        let mut g_phi = vec![0.0; n];
        for j in 0..k {
            axpy(v[j], &q[j * n..(j + 1) * n], &mut phi);
            axpy(v[j], &y[j * n..(j + 1) * n], &mut g_phi);
        }
        let rayleigh = dot(&phi, &g_phi);
        normalize_signed(&mut phi);
        vectors.push(NullVector {
            residual: norm(&g_phi),
            rayleigh,
            vector: phi,
        });
    }
    Ok(vectors)
}

/// The k eigenpairs of a problem's own spectrum nearest zero, as null vectors
/// (smallest |eigenvalue| first; unit, largest entry positive; `residual` is the
/// eigenpair's residual bound and `rayleigh` its eigenvalue, in the problem's units).
pub(super) fn nearest_zero(spectrum: &Spectrum, k: usize) -> Vec<NullVector> {
    let mut order: Vec<usize> =
        (0..spectrum.eigenvalues.len().min(spectrum.vectors.len())).collect();
    order.sort_by(|&a, &b| {
        spectrum.eigenvalues[a]
            .abs()
            .total_cmp(&spectrum.eigenvalues[b].abs())
    });
    order
        .into_iter()
        .take(k)
        .map(|i| {
            let mut vector = spectrum.vectors[i].clone();
            normalize_signed(&mut vector);
            NullVector {
                vector,
                residual: spectrum.residuals.get(i).copied().unwrap_or(f64::NAN),
                rayleigh: spectrum.eigenvalues[i],
            }
        })
        .collect()
}

/// ψ with `ψᵀ G_u ≈ 0` by inverse iteration with the transposed solve.
pub(super) fn left_null_vector<P: ContinuationProblem + ?Sized>(
    problem: &mut P,
    start: &[f64],
    iterations: usize,
) -> Result<Vec<f64>> {
    let mut psi = start.to_vec();
    normalize_signed(&mut psi);
    for _ in 0..iterations.max(2) {
        problem.solve_transposed(&mut psi, 1)?;
        normalize_signed(&mut psi);
    }
    Ok(psi)
}

/// Modified Gram–Schmidt, twice, on the column-major `n × k` block.
fn orthonormalize(q: &mut [f64], n: usize) {
    let k = q.len() / n;
    for _ in 0..2 {
        for j in 0..k {
            let (done, rest) = q.split_at_mut(j * n);
            let col = &mut rest[..n];
            for prev in done.chunks(n) {
                axpy(-dot(prev, col), prev, col);
            }
            let length = norm(col);
            col.iter_mut().for_each(|x| *x /= length);
        }
    }
}
