//! The sparse LDLᵀ's fill-reducing orderings: valid permutations, the inertia they
//! give against a dense eigen-decomposition, what is bitwise identical across thread
//! counts, and the linear-algebra counts a solve reports.

mod common;

use common::cli::json;
use common::states::ellipsoid;
use nalgebra::{DMatrix, SymmetricEigen};
use vesicle::energy::Order;
use vesicle::model::Vesicle;
use vesicle::numerics::ordering::{self, Ordering};
use vesicle::solve::SymmetricFactor;

/// Upper-CSC values of the Hessian of the Lagrangian at the vesicle's own vertices,
/// with least-squares-like multipliers (indefinite: negative tension and pressure).
fn hessian(v: &Vesicle) -> Vec<f64> {
    let mut coefficients = vec![0.0; v.terms.len()];
    v.lagrangian_coefficients(-2.0, -3.0, &mut coefficients);
    let mut ws = v.workspace();
    v.assemble(&v.mesh.vertices, &coefficients, Order::Hessian, &mut ws);
    ws.hessian
}

fn factor(v: &Vesicle, ordering: Ordering) -> SymmetricFactor {
    let p = v.assembler.pattern();
    let n = p.n_dofs();
    SymmetricFactor::with_ordering(
        n,
        p.col_ptr().to_vec(),
        p.row_idx().to_vec(),
        &ordering::uniform_groups(n, 3),
        ordering,
    )
    .unwrap()
}

fn dense(v: &Vesicle, values: &[f64]) -> DMatrix<f64> {
    let p = v.assembler.pattern();
    let n = p.n_dofs();
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        let column = p.col_ptr()[j]..p.col_ptr()[j + 1];
        for (&i, &value) in p.row_idx()[column.clone()].iter().zip(&values[column]) {
            a[(i, j)] = value;
            a[(j, i)] = value;
        }
    }
    a
}

#[test]
fn nested_dissection_is_a_valid_vertex_ordering_with_less_fill() {
    let v = ellipsoid(4, 1.5);
    let nd = factor(&v, Ordering::NestedDissection);
    let amd = factor(&v, Ordering::Amd);
    assert_eq!(nd.ordering(), Ordering::NestedDissection);
    assert_eq!(amd.ordering(), Ordering::Amd);
    let perm = nd.permutation().expect("an ordering was used");
    assert!(perm.is_valid());
    assert_eq!(perm.forward.len(), 3 * v.n_vertices());
    // The three coordinates of a vertex are eliminated together, in order.
    for k in (0..perm.forward.len()).step_by(3) {
        assert_eq!(perm.forward[k] % 3, 0);
        assert_eq!(perm.forward[k + 1], perm.forward[k] + 1);
        assert_eq!(perm.forward[k + 2], perm.forward[k] + 2);
    }
    // The same pattern gives the same ordering (fixed seed).
    assert_eq!(
        factor(&v, Ordering::NestedDissection).permutation(),
        Some(perm)
    );
    assert!(amd.permutation().unwrap().is_valid());
    // Level 4 (7,686 unknowns): the fill is below AMD's.
    assert!(
        nd.factor_nnz() < amd.factor_nnz(),
        "nested dissection {} against AMD {}",
        nd.factor_nnz(),
        amd.factor_nnz()
    );
    // Automatic picks nested dissection at this size.
    assert_eq!(
        v.assembler.pattern().symmetric_factor().unwrap().ordering(),
        Ordering::NestedDissection
    );
}

#[test]
fn inertia_is_the_dense_eigenvalue_count_for_every_ordering() {
    // Level 3: 1,926 unknowns, large enough for the supernodal factorization.
    let v = ellipsoid(3, 1.5);
    let h = hessian(&v);
    let a = dense(&v, &h);
    let n = a.nrows();
    let mut eigenvalues: Vec<f64> = SymmetricEigen::new(a).eigenvalues.iter().copied().collect();
    eigenvalues.sort_by(f64::total_cmp);
    let diagonal = v.assembler.pattern();
    let diagonal: Vec<usize> = (0..n).map(|j| diagonal.col_ptr()[j + 1] - 1).collect();
    let mut factors = [
        factor(&v, Ordering::Amd),
        factor(&v, Ordering::NestedDissection),
    ];
    // Shifts midway between neighbouring eigenvalues (well separated from both), at
    // several places of the spectrum, including below zero.
    let mut checked = 0;
    for k in [3, 10, n / 20, n / 4, n / 2, n - 10] {
        let (lo, hi) = (eigenvalues[k - 1], eigenvalues[k]);
        if hi - lo < 1e-8 * eigenvalues[n - 1].abs() {
            continue;
        }
        let sigma = 0.5 * (lo + hi);
        let mut shifted = h.clone();
        for &d in &diagonal {
            shifted[d] -= sigma;
        }
        for f in &mut factors {
            let inertia = f.factor(&shifted).unwrap();
            assert_eq!(inertia.negative, k, "{:?} at σ = {sigma:e}", f.ordering());
            assert_eq!(inertia.positive, n - k);
        }
        checked += 1;
    }
    assert!(checked >= 4, "only {checked} separated shifts");
    assert!(eigenvalues[0] < 0.0, "the test matrix should be indefinite");
    // And the solves are accurate where unpivoted LDLᵀ is backward stable: the
    // matrix shifted below its spectrum (condition number about 100; in the middle
    // of the spectrum the counts above stay exact, but the solve is as ill-conditioned
    // as the shift is close to an eigenvalue).
    let b: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
    let mut shifted = h.clone();
    let sigma = eigenvalues[0] - 0.01 * (eigenvalues[n - 1] - eigenvalues[0]);
    for &d in &diagonal {
        shifted[d] -= sigma;
    }
    let mut solutions = Vec::new();
    for f in &mut factors {
        f.factor(&shifted).unwrap();
        let mut x = b.clone();
        f.solve_in_place(&mut x, 1);
        solutions.push(x);
    }
    let residual = |x: &[f64]| {
        let mut ax = vec![0.0; n];
        let p = v.assembler.pattern();
        vesicle::numerics::linear::symmetric_product(
            p.col_ptr(),
            p.row_idx(),
            &shifted,
            x,
            &mut ax,
        );
        let r: f64 = ax.iter().zip(&b).map(|(a, b)| (a - b).powi(2)).sum();
        let s: f64 = b.iter().map(|b| b * b).sum();
        (r / s).sqrt()
    };
    for x in &solutions {
        assert!(residual(x) < 1e-9, "relative residual {:e}", residual(x));
    }
}

/// Factors and solves in a pool of `threads` threads; the pivots and the solution.
fn factor_in_pool(v: &Vesicle, values: &[f64], threads: usize) -> (Vec<u64>, Vec<u64>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut f = factor(v, Ordering::NestedDissection);
        f.factor(values).unwrap();
        let n = f.dim();
        let mut x: Vec<f64> = (0..2 * n).map(|i| ((i * 13) % 7) as f64 - 3.0).collect();
        f.solve_in_place(&mut x, 2);
        (
            f.pivots().iter().map(|d| d.to_bits()).collect(),
            x.iter().map(|a| a.to_bits()).collect(),
        )
    })
}

#[test]
fn factorization_and_solves_are_bitwise_identical_for_one_and_two_threads() {
    // Level 5 (30,726 unknowns): separators large enough that faer splits the dense
    // supernode work among threads.
    let v = ellipsoid(5, 1.5);
    let mut h = hessian(&v);
    // Positive definite (a large diagonal shift), so that every factorization succeeds.
    let p = v.assembler.pattern();
    let big = h.iter().fold(0.0f64, |m, x| m.max(x.abs())) * 100.0;
    for j in 0..p.n_dofs() {
        h[p.col_ptr()[j + 1] - 1] += big;
    }
    let one = factor_in_pool(&v, &h, 1);
    let two = factor_in_pool(&v, &h, 2);
    assert!(one.0 == two.0, "the pivots differ between 1 and 2 threads");
    assert!(
        one.1 == two.1,
        "the solutions differ between 1 and 2 threads"
    );
}

/// `vesicle solve --json` on the level-3 prolate (AMD: 1,926 unknowns).
fn solve_summary(extra: &[&str]) -> serde_json::Value {
    let mut args = vec![
        "solve",
        "--mesh",
        "meshes/icosphere-3.off",
        "--init",
        "prolate",
        "--vbar",
        "0.9",
        "--json",
    ];
    args.extend_from_slice(extra);
    json(&args)
}

#[test]
fn a_solve_reports_its_linear_algebra() {
    // Stationary: plain Newton, one factorization per step; a converged iterate is
    // not factored again, except when an anchored level converges at its first
    // iterate (nothing factored yet there).
    let s = solve_summary(&["--stationary"]);
    let ls = &s["linear_solver"];
    assert_eq!(ls["ordering"], "amd", "{ls}");
    let iterations = s["iterations"].as_u64().unwrap();
    let levels = s["anchor_levels"].as_u64().unwrap();
    let factorizations = ls["factorizations"].as_u64().unwrap();
    assert!(iterations > 0);
    assert!(factorizations >= iterations, "{ls}");
    assert!(factorizations <= iterations + levels, "{ls}");
    let per = ls["factorizations_per_iteration"].as_f64().unwrap();
    assert!((per - factorizations as f64 / iterations as f64).abs() < 1e-12);
    assert!(ls["factor_nnz"].as_u64().unwrap() > 0);
    assert!(ls["symbolic_s"].as_f64().unwrap() >= 0.0);
    // The stability analysis: one count of the final state.
    assert_eq!(ls["stability"]["factorizations"], 1, "{ls}");
    assert!(ls["stability"]["factor_nnz"].as_u64().unwrap() > 0);

    // Minimizing: the physical-escape check and the reported n_neg count the same
    // final state once.
    let s = solve_summary(&[]);
    let ls = &s["linear_solver"];
    assert_eq!(s["n_neg"], 0);
    assert_eq!(s["physical_escapes"], 0);
    assert_eq!(ls["stability"]["factorizations"], 1, "{ls}");
    assert!(ls["factorizations"].as_u64().unwrap() >= s["iterations"].as_u64().unwrap());
}
