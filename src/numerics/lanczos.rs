//! Thick-restart Lanczos for the largest eigenvalues θ of an operator that is
//! self-adjoint in the inner product ⟨a, b⟩_M = Σ_k m_k a_k b_k (M diagonal and
//! positive), on the subspace the operator maps into.
//!
//! With full reorthogonalization (classical Gram–Schmidt, applied twice: "twice is
//! enough") the basis V stays M-orthonormal to round-off, so the projected matrix
//! G = Vᵀ M Op V can be read off the Gram–Schmidt coefficients themselves; it is
//! tridiagonal except for the arrow row a thick restart leaves. The relation
//! `Op V_m = V_m G_m + β v_{m+1} e_mᵀ` gives each Ritz pair (θ, V s) the residual
//! `‖Op V s − θ V s‖_M = |β s_m|`, the convergence test here (relative to |θ|); the
//! caller checks the residual of the original problem.
//!
//! Restart (Wu & Simon 2000; Stewart's Krylov–Schur in the symmetric case): the
//! basis is compressed to the p Ritz vectors of largest θ plus v_{m+1}; their
//! projected matrix is diag(θ), coupled to v_{m+1} by the row β s_m, which the next
//! Gram–Schmidt step recomputes. Vectors in `locked` (eigenvectors found before)
//! are projected out of every new vector, so a second run finds what the first
//! one missed (its start vector had no component along them).
//!
//! Breakdown (an invariant subspace: β ≈ 0) continues with a fresh random vector
//! orthogonal to everything, coupled by 0; the Ritz pairs of the invariant part
//! then have exactly zero residual, as they should.

use crate::numerics::random::SplitMix;
use nalgebra::{DMatrix, SymmetricEigen};

/// Tunables of one Lanczos run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Settings {
    /// Largest basis size (the number of vectors between restarts).
    pub krylov_dimension: usize,
    /// Convergence: |β s_m| ≤ tolerance |θ|.
    pub tolerance: f64,
    pub max_restarts: usize,
}

/// The converged Ritz pairs of largest θ (descending), M-orthonormal.
pub(crate) struct RitzPairs {
    pub values: Vec<f64>,
    pub vectors: Vec<Vec<f64>>,
    pub applications: usize,
    pub restarts: usize,
}

/// Why a run stopped without its pairs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NotConverged {
    pub converged: usize,
    pub applications: usize,
    pub restarts: usize,
}

pub(crate) fn m_dot(mass: &[f64], a: &[f64], b: &[f64]) -> f64 {
    mass.iter().zip(a).zip(b).map(|((m, x), y)| m * x * y).sum()
}

/// Removes from `w` its M-components along `locked` and `basis` (twice), adding the
/// basis coefficients to `h`.
fn orthogonalize(
    mass: &[f64],
    locked: &[Vec<f64>],
    basis: &[Vec<f64>],
    w: &mut [f64],
    h: &mut [f64],
) {
    for _ in 0..2 {
        for l in locked {
            let c = m_dot(mass, l, w);
            w.iter_mut().zip(l).for_each(|(a, b)| *a -= c * b);
        }
        let coefficients: Vec<f64> = basis.iter().map(|v| m_dot(mass, v, w)).collect();
        for (i, (v, c)) in basis.iter().zip(&coefficients).enumerate() {
            w.iter_mut().zip(v).for_each(|(a, b)| *a -= c * b);
            h[i] += c;
        }
    }
}

/// The `nev` largest eigenpairs of `op` (which writes Op v into its second argument)
/// from `start`, orthogonal to `locked`. `free` is the dimension of the subspace
/// the operator acts on (the basis never exceeds it); `seed` feeds the random
/// vectors of breakdowns.
#[allow(clippy::too_many_arguments)]
pub(crate) fn largest(
    mut op: impl FnMut(&[f64], &mut [f64]),
    mass: &[f64],
    nev: usize,
    start: &[f64],
    locked: &[Vec<f64>],
    free: usize,
    settings: Settings,
    seed: u64,
) -> Result<RitzPairs, NotConverged> {
    let n = mass.len();
    let room = free.saturating_sub(locked.len());
    let ncv = settings.krylov_dimension.max(2 * nev + 1).min(room);
    let mut rng = SplitMix(seed);
    let mut failed = NotConverged {
        converged: 0,
        applications: 0,
        restarts: 0,
    };
    if nev == 0 || nev > ncv {
        return Err(failed);
    }
    // The start vector goes through the operator once, so it lies in the operator's
    // range (the constrained subspace) whatever the caller passed.
    let mut w = vec![0.0; n];
    op(start, &mut w);
    failed.applications += 1;
    let mut basis: Vec<Vec<f64>> = Vec::with_capacity(ncv + 1);
    orthogonalize(mass, locked, &basis, &mut w, &mut []);
    let norm = m_dot(mass, &w, &w).sqrt();
    if !(norm > 0.0 && norm.is_finite()) {
        return Err(failed);
    }
    w.iter_mut().for_each(|a| *a /= norm);
    basis.push(w);
    let mut g = DMatrix::<f64>::zeros(ncv, ncv);
    let mut kept = 0;
    loop {
        let mut beta = 0.0;
        for j in kept..ncv {
            let mut w = vec![0.0; n];
            op(&basis[j], &mut w);
            failed.applications += 1;
            let scale = m_dot(mass, &w, &w).sqrt();
            let mut h = vec![0.0; j + 1];
            orthogonalize(mass, locked, &basis, &mut w, &mut h);
            for (i, &hi) in h.iter().enumerate() {
                g[(i, j)] = hi;
                g[(j, i)] = hi;
            }
            beta = m_dot(mass, &w, &w).sqrt();
            if !beta.is_finite() {
                return Err(failed);
            }
            if beta <= 1e-12 * scale {
                // Invariant subspace: continue with a random vector, coupled by 0.
                beta = 0.0;
                w = (0..n).map(|_| rng.next()).collect();
                let mut unused = vec![0.0; j + 1];
                orthogonalize(mass, locked, &basis, &mut w, &mut unused);
                let norm = m_dot(mass, &w, &w).sqrt();
                w.iter_mut().for_each(|a| *a /= norm);
            } else {
                w.iter_mut().for_each(|a| *a /= beta);
            }
            basis.push(w);
        }
        let eigen = SymmetricEigen::new(g.clone());
        let mut order: Vec<usize> = (0..ncv).collect();
        order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
        let estimate = |i: usize| (beta * eigen.eigenvectors[(ncv - 1, i)]).abs();
        let converged = order
            .iter()
            .take(nev)
            .take_while(|&&i| estimate(i) <= settings.tolerance * eigen.eigenvalues[i].abs())
            .count();
        failed.converged = converged;
        let ritz = |i: usize| -> Vec<f64> {
            let mut y = vec![0.0; n];
            for (j, v) in basis.iter().take(ncv).enumerate() {
                let s = eigen.eigenvectors[(j, i)];
                y.iter_mut().zip(v).for_each(|(a, b)| *a += s * b);
            }
            y
        };
        if converged == nev {
            return Ok(RitzPairs {
                values: order[..nev].iter().map(|&i| eigen.eigenvalues[i]).collect(),
                vectors: order[..nev].iter().map(|&i| ritz(i)).collect(),
                applications: failed.applications,
                restarts: failed.restarts,
            });
        }
        if failed.restarts == settings.max_restarts {
            return Err(failed);
        }
        failed.restarts += 1;
        // Keep the wanted pairs and half of the rest: enough of the unwanted end to
        // keep the convergence rate, and room to grow.
        kept = (nev + (ncv - nev) / 2).min(ncv - 1);
        let compressed: Vec<Vec<f64>> = order[..kept].iter().map(|&i| ritz(i)).collect();
        let next = basis.pop().expect("the basis has ncv + 1 vectors");
        g.fill(0.0);
        for (k, &i) in order[..kept].iter().enumerate() {
            g[(k, k)] = eigen.eigenvalues[i];
        }
        basis = compressed;
        basis.push(next);
    }
}
