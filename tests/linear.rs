//! The sparse LDLᵀ's fill-reducing orderings: valid permutations, the inertia they
//! give against a dense eigen-decomposition, what is bitwise identical across thread
//! counts, and the linear-algebra counts a solve reports.

mod common;

use common::cli::{json, json_with};
use common::states::ellipsoid;
use nalgebra::{DMatrix, SymmetricEigen};
use vesicle::energy::Order;
use vesicle::model::Vesicle;
use vesicle::numerics::ordering::{self, Ordering};
use vesicle::solve::{Kernel, SymmetricFactor};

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
fn nested_dissection_called_from_several_threads_at_once_is_the_serial_ordering() {
    // METIS draws from one process-wide random state; unserialized concurrent calls
    // interleave their draws and give orderings that depend on the timing.
    let v = ellipsoid(4, 1.5);
    let p = v.assembler.pattern();
    let groups = ordering::uniform_groups(p.n_dofs(), 3);
    let order = || ordering::nested_dissection(p.col_ptr(), p.row_idx(), &groups).unwrap();
    let serial = order();
    let concurrent: Vec<_> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..4)
            .map(|_| scope.spawn(|| (0..6).map(|_| order()).collect::<Vec<_>>()))
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap())
            .collect()
    });
    assert_eq!(concurrent.len(), 24);
    for (k, permutation) in concurrent.iter().enumerate() {
        assert!(*permutation == serial, "call {k} gave another ordering");
    }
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
            for kernel in [Kernel::SubtreeParallel, Kernel::Faer] {
                let inertia = f.factor_with(&shifted, kernel).unwrap();
                assert_eq!(
                    inertia.negative,
                    k,
                    "{:?} {kernel:?} at σ = {sigma:e}",
                    f.ordering()
                );
                assert_eq!(inertia.positive, n - k);
            }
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

/// The pivots and the solution of `b` by one kernel.
fn factor_and_solve(
    f: &mut SymmetricFactor,
    values: &[f64],
    kernel: Kernel,
    b: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    f.factor_with(values, kernel).unwrap();
    let mut x = b.to_vec();
    f.solve_in_place(&mut x, 1);
    (f.pivots(), x)
}

fn max_relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}

#[test]
fn the_subtree_parallel_kernel_agrees_with_faers_own() {
    // Level 4 (7,686 unknowns, nested dissection): a top set of separators and four
    // lists of subtrees. The Hessian of the Lagrangian (indefinite, as Newton factors
    // it) and the same shifted to positive definite.
    // Measured (this test, --nocapture): pivots 7.4e-8 and solution 7.0e-8 apart for
    // the indefinite matrix, 6.6e-16 and 1.1e-15 for the definite one; at dd9ddf5
    // 1.4e-7 and 2.9e-8 (indefinite, in every run on a quiet machine) and once, in a
    // CI run beside a full build and another test run, pivots 5.3e-6 and solution
    // 1.1e-7 apart: faer's own kernel (`Par::rayon`) did not give the same bits under
    // load, and the indefinite matrix's near-singular pivots (the shifted zero modes)
    // amplify any change of summation order. The indefinite bound is set over that
    // outlier; the definite case keeps the sharp one.
    // The Hessian's exact zero modes (translations) are moved to −σ, so that no
    // pivot's sign is decided by round-off.
    let v = ellipsoid(4, 1.5);
    let mut h = hessian(&v);
    let p = v.assembler.pattern();
    let n = p.n_dofs();
    let big = h.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let mut definite = h.clone();
    for j in 0..n {
        h[p.col_ptr()[j + 1] - 1] -= 1e-6 * big;
        definite[p.col_ptr()[j + 1] - 1] += big;
    }
    let b: Vec<f64> = (0..n).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
    let mut f = factor(&v, Ordering::NestedDissection);
    for (values, pivot_bound, solution_bound) in [(&h, 3e-5, 1e-6), (&definite, 1e-14, 1e-14)] {
        let inertia = f.factor_with(values, Kernel::Faer).unwrap();
        let reference = factor_and_solve(&mut f, values, Kernel::Faer, &b);
        assert_eq!(
            f.factor_with(values, Kernel::SubtreeParallel).unwrap(),
            inertia
        );
        let ours = factor_and_solve(&mut f, values, Kernel::SubtreeParallel, &b);
        let (dp, dx) = (
            max_relative_difference(&ours.0, &reference.0),
            max_relative_difference(&ours.1, &reference.1),
        );
        eprintln!(
            "pivots {dp:e}, solution {dx:e} (negative pivots {})",
            inertia.negative
        );
        assert!(dp < pivot_bound, "pivots differ by {dp:e}");
        assert!(dx < solution_bound, "solutions differ by {dx:e}");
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
    // Level 5 (30,726 unknowns): a top set of separators and four lists of subtrees
    // run on the pool's threads, and faer's solves split their work among them.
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

#[test]
fn a_whole_solve_is_bitwise_identical_for_one_and_two_threads() {
    // Level 4 (7,686 unknowns, nested dissection, the subtree-parallel kernel): the
    // assembly, the factorizations and the solves keep their bits, so the whole
    // Newton history and the state reached do.
    let run = |threads: &str| {
        json_with(
            &[("RAYON_NUM_THREADS", threads)],
            &[
                "solve",
                "--mesh",
                "meshes/icosphere-4.off",
                "--init",
                "prolate",
                "--aspect",
                "1.5",
                "--vbar",
                "0.8",
                "--stationary",
                "--json",
            ],
        )
    };
    let (one, two) = (run("1"), run("2"));
    assert_eq!(one["linear_solver"]["ordering"], "nested-dissection");
    for key in ["residual_history", "energy", "tension", "pressure", "n_neg"] {
        assert_eq!(one[key], two[key], "{key} differs between 1 and 2 threads");
    }
    assert!(one["iterations"].as_u64().unwrap() > 3);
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
    // Assemblies: no state's ∇²L is assembled twice. The start of each anchored
    // level is the last iterate of the one before, and a first line-search trial
    // assembled with its Hessian is, once accepted, the next iterate's: one ∇²L for
    // the start, one per step, and those of rejected trials.
    let t = &s["timings"];
    let count = |k: &str| t[k].as_u64().unwrap();
    let steps = s["residual_history"].as_array().unwrap().len() as u64 - levels;
    assert_eq!(steps, iterations, "{s}");
    assert_eq!(
        count("hessian_assemblies"),
        1 + steps + count("discarded_hessian_assemblies"),
        "{t}"
    );
    assert!(count("discarded_hessian_assemblies") < steps / 4, "{t}");

    // Minimizing: the physical-escape check and the reported n_neg count the same
    // final state once.
    let s = solve_summary(&[]);
    let ls = &s["linear_solver"];
    assert_eq!(s["n_neg"], 0);
    assert_eq!(s["physical_escapes"], 0);
    assert_eq!(ls["stability"]["factorizations"], 1, "{ls}");
    assert!(ls["factorizations"].as_u64().unwrap() >= s["iterations"].as_u64().unwrap());
}
