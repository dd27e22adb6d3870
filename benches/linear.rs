//! Linear-algebra and solve timings without a benchmark framework:
//! `cargo bench --bench linear`.
//!
//! Prints markdown tables (medians, because the machines this runs on are shared):
//!
//! 1. *Factorization*: on icosphere levels (`VESICLE_BENCH_LEVELS`, default 3,4,5,6)
//!    the control-point Hessian of the fluid prolate start (aspect 1.5) for each
//!    ordering — AMD, nested dissection on the vertices (what the solver uses), and
//!    at `VESICLE_BENCH_SCALAR_ND` levels (default 6) METIS on the scalar graph for
//!    reference —: nnz(L), the symbolic analysis, one numeric LDLᵀ and one solve, for
//!    each thread count of `VESICLE_BENCH_THREADS` (default 1,2), with the Hessian
//!    assembly beside it. And the same for the stability analysis' reduced Hessian of
//!    the fluid and of the composite (Φ = 0.15), whose fluid vertices carry one
//!    coordinate and solid ones three.
//! 2. *Whole solves* (`VESICLE_BENCH_SOLVE_LEVELS`, default 3,4,5; add 6 for level
//!    6, about five minutes on two idle cores): the fluid prolate at v̄ = 0.8 from the
//!    aspect-1.5 ellipsoid in the stationary mode (the convergence study's case), on
//!    the pool of the first entry of `VESICLE_BENCH_SOLVE_THREADS` (default 2, a list
//!    runs each): Newton iterations, numeric factorizations per iteration, wall time
//!    per iteration against one numeric factorization in the same run, the whole
//!    solve, the error of Ē, γ̄ and P̄ against the axisymmetric reference, and the
//!    process's peak resident memory so far.
//!
//! `VESICLE_BENCH_REPS` (default 5) sets the repetitions of the timed kernels;
//! `VESICLE_BENCH_THREADS=` (empty) skips the numeric factorizations and prints the
//! orderings' fill and symbolic analysis alone (deterministic, cheap on a busy machine).

use std::time::Instant;
use vesicle::energy::Order;
use vesicle::mesh::icosphere;
use vesicle::model::Targets;
use vesicle::model::{Parameters, Vesicle};
use vesicle::numerics::ordering::{self, Ordering};
use vesicle::solve::newton::{Mode, NewtonSettings, NewtonSolver};
use vesicle::solve::{Kernel, SymmetricFactor};
use vesicle::stability::ReducedSpace;
use vesicle::validation::axisymmetric::{self, Branch};

fn list(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().expect("comma-separated integers"))
        .collect()
}

fn median(mut times: Vec<f64>) -> f64 {
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool")
}

/// Peak resident memory of this process so far (VmHWM), in GB.
fn peak_memory_gb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1e6)
}

/// A symmetric matrix to factor: its pattern, groups and upper values (made
/// positive definite by a diagonal shift, so that every ordering factors it; the
/// work of an unpivoted LDLᵀ does not depend on the values).
struct Matrix {
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    groups: Vec<usize>,
    values: Vec<f64>,
}

impl Matrix {
    fn n(&self) -> usize {
        self.col_ptr.len() - 1
    }

    fn shifted(
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        groups: Vec<usize>,
        mut values: Vec<f64>,
    ) -> Self {
        let big = values.iter().fold(0.0f64, |m, x| m.max(x.abs())) * 100.0;
        for j in 0..col_ptr.len() - 1 {
            values[col_ptr[j + 1] - 1] += big;
        }
        Matrix {
            col_ptr,
            row_idx,
            groups,
            values,
        }
    }
}

fn lagrangian_hessian(v: &Vesicle) -> Vec<f64> {
    let mut coefficients = vec![0.0; v.terms.len()];
    v.lagrangian_coefficients(-2.0, -3.0, &mut coefficients);
    let mut ws = v.workspace();
    v.assemble(&v.mesh.vertices, &coefficients, Order::Hessian, &mut ws);
    ws.hessian
}

fn control_point_matrix(v: &Vesicle) -> Matrix {
    let p = v.assembler.pattern();
    Matrix::shifted(
        p.col_ptr().to_vec(),
        p.row_idx().to_vec(),
        ordering::uniform_groups(p.n_dofs(), 3),
        lagrangian_hessian(v),
    )
}

fn reduced_matrix(v: &Vesicle) -> Matrix {
    let space = ReducedSpace::new(v);
    let h = lagrangian_hessian(v);
    let normals = vesicle::model::limit_normals(v, &v.mesh.vertices);
    let mut values = vec![0.0; space.row_idx().len()];
    space.restrict_hessian(v.assembler.pattern(), &h, &normals, &mut values);
    Matrix::shifted(
        space.col_ptr().to_vec(),
        space.row_idx().to_vec(),
        space.vertex_offsets().to_vec(),
        values,
    )
}

/// nnz(L), symbolic seconds, and per thread count the median numeric factorization
/// and solve.
/// nnz(L), the symbolic analysis, and per thread count: the numeric LDLᵀ (ours,
/// faer's kernel, their pairwise ratio) and one solve.
type Timed = (usize, f64, Vec<(usize, (f64, f64, f64), f64)>);

fn time_factor(
    m: &Matrix,
    ordering: Ordering,
    scalar: bool,
    threads: &[usize],
    reps: usize,
) -> Timed {
    let n = m.n();
    let groups = if scalar {
        ordering::uniform_groups(n, 1)
    } else {
        m.groups.clone()
    };
    let mut out = Vec::new();
    let mut nnz = 0;
    let mut symbolic = f64::NAN;
    if threads.is_empty() {
        let start = Instant::now();
        let f = SymmetricFactor::with_ordering(
            n,
            m.col_ptr.clone(),
            m.row_idx.clone(),
            &groups,
            ordering,
        )
        .expect("symbolic analysis");
        return (f.factor_nnz(), start.elapsed().as_secs_f64(), out);
    }
    for &t in threads {
        let (s, f, x) = pool(t).install(|| {
            let start = Instant::now();
            let mut f = SymmetricFactor::with_ordering(
                n,
                m.col_ptr.clone(),
                m.row_idx.clone(),
                &groups,
                ordering,
            )
            .expect("symbolic analysis");
            let s = start.elapsed().as_secs_f64();
            nnz = f.factor_nnz();
            // The two numeric kernels in turn, so that a drift of the machine's speed
            // meets both alike.
            let time = |f: &mut SymmetricFactor, kernel| {
                let start = Instant::now();
                f.factor_with(&m.values, kernel).expect("factorization");
                start.elapsed().as_secs_f64()
            };
            time(&mut f, Kernel::SubtreeParallel);
            time(&mut f, Kernel::Faer);
            let (ours, faers): (Vec<f64>, Vec<f64>) = (0..reps)
                .map(|_| {
                    (
                        time(&mut f, Kernel::SubtreeParallel),
                        time(&mut f, Kernel::Faer),
                    )
                })
                .unzip();
            let ratio = median(ours.iter().zip(&faers).map(|(a, b)| a / b).collect());
            let factor = (median(ours), median(faers), ratio);
            f.factor(&m.values).expect("factorization");
            let mut rhs = vec![1.0; n];
            let solve = median(
                (0..reps)
                    .map(|_| {
                        let start = Instant::now();
                        f.solve_in_place(&mut rhs, 1);
                        start.elapsed().as_secs_f64()
                    })
                    .collect(),
            );
            (s, factor, solve)
        });
        if symbolic.is_nan() {
            symbolic = s;
        }
        out.push((t, f, x));
    }
    (nnz, symbolic, out)
}

fn assembly_seconds(v: &Vesicle, threads: usize, reps: usize) -> f64 {
    pool(threads).install(|| {
        let mut ws = v.workspace();
        let coefficients = vec![1.0; v.terms.len()];
        v.assemble(&v.mesh.vertices, &coefficients, Order::Hessian, &mut ws);
        median(
            (0..reps)
                .map(|_| {
                    let start = Instant::now();
                    v.assemble(&v.mesh.vertices, &coefficients, Order::Hessian, &mut ws);
                    start.elapsed().as_secs_f64()
                })
                .collect(),
        )
    })
}

fn factor_tables(levels: &[usize], scalar_levels: &[usize], threads: &[usize], reps: usize) {
    println!("## One factorization (median of {reps}; wall seconds)\n");
    println!("Control-point Hessian of the fluid prolate start (3 unknowns per vertex), its assembly (gradient + Hessian) beside it.\n");
    println!("Numeric LDLᵀ: the solver's subtree-parallel kernel, faer's own supernodal kernel on the same analysis, and the median of their ratio over pairs timed in turn.\n");
    println!("| level | vertices | unknowns | ordering | nnz(L) | symbolic | threads | assembly | numeric LDLᵀ | faer's kernel | ratio | one solve |");
    println!("|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for &level in levels {
        let mesh = icosphere(level as u32)
            .expect("icosphere level")
            .ellipsoid(1.5);
        let v = Vesicle::new(&mesh, Parameters::default()).expect("valid vesicle");
        let m = control_point_matrix(&v);
        let assembly: Vec<f64> = threads
            .iter()
            .map(|&t| assembly_seconds(&v, t, reps))
            .collect();
        let mut cases = vec![
            ("AMD", Ordering::Amd, false),
            (
                "nested dissection (vertices)",
                Ordering::NestedDissection,
                false,
            ),
        ];
        if scalar_levels.contains(&level) {
            cases.push((
                "nested dissection (scalar graph)",
                Ordering::NestedDissection,
                true,
            ));
        }
        for (name, ordering, scalar) in cases {
            let (nnz, symbolic, rows) = time_factor(&m, ordering, scalar, threads, reps);
            if rows.is_empty() {
                println!(
                    "| {level} | {} | {} | {name} | {nnz} | {symbolic:.3} | — | — | — | — | — | — |",
                    v.n_vertices(),
                    m.n()
                );
            }
            for (k, (t, (f, faer, ratio), s)) in rows.into_iter().enumerate() {
                println!(
                    "| {level} | {} | {} | {name} | {nnz} | {symbolic:.3} | {t} | {:.4} | {f:.4} | {faer:.4} | {ratio:.3} | {s:.5} |",
                    v.n_vertices(),
                    m.n(),
                    assembly[k],
                );
            }
        }
    }
    println!("\nReduced Hessian of the stability analysis (normal displacement on fluid vertices, full on solid ones).\n");
    println!("| level | vesicle | unknowns | ordering | nnz(L) | symbolic | threads | numeric LDLᵀ | faer's kernel | ratio | one solve |");
    println!("|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---:|");
    for &level in levels {
        for (name, parameters) in [
            ("fluid", Parameters::default()),
            (
                "composite Φ = 0.15",
                Parameters {
                    solid_fraction: Some(0.15),
                    ..Parameters::default()
                },
            ),
        ] {
            let mesh = icosphere(level as u32).expect("icosphere level");
            let mesh = if parameters.solid_fraction.is_some() {
                mesh
            } else {
                mesh.ellipsoid(1.5)
            };
            let v = Vesicle::new(&mesh, parameters).expect("valid vesicle");
            let m = reduced_matrix(&v);
            for (oname, ordering) in [
                ("AMD", Ordering::Amd),
                ("nested dissection", Ordering::NestedDissection),
            ] {
                let (nnz, symbolic, rows) = time_factor(&m, ordering, false, threads, reps);
                if rows.is_empty() {
                    println!(
                        "| {level} | {name} | {} | {oname} | {nnz} | {symbolic:.3} | — | — | — | — | — |",
                        m.n()
                    );
                }
                for (t, (f, faer, ratio), s) in rows {
                    println!("| {level} | {name} | {} | {oname} | {nnz} | {symbolic:.3} | {t} | {f:.4} | {faer:.4} | {ratio:.3} | {s:.5} |", m.n());
                }
            }
        }
    }
}

fn solve_table(levels: &[usize], threads: &[usize]) {
    let reference = axisymmetric::solve(Branch::Prolate, 0.8, 48).expect("axisymmetric reference");
    println!(
        "\n## Whole solves: fluid prolate, v̄ = 0.8, stationary, from the aspect-1.5 ellipsoid\n"
    );
    println!("Reference (axisymmetric, 48 modes): Ē = {:.8}, γ̄ = {:.8}, P̄ = {:.8}. Iteration = the solver's total (without the final stability count) / Newton iterations; factorization = the mean numeric LDLᵀ of the same solve.\n", reference.energy, reference.tension, reference.pressure);
    println!("| level | vertices | threads | ordering | nnz(L) | iterations | factorizations | per iteration | symbolic (s) | iteration (s) | factorization (s) | iteration / factorization | solve (s) | Ē − ref | γ̄ − ref | P̄ − ref | peak RSS so far (GB) |");
    println!(
        "|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for &level in levels {
        for &t in threads {
            pool(t).install(|| {
                let mesh = icosphere(level as u32).expect("icosphere level").ellipsoid(1.5);
                let v = Vesicle::new(&mesh, Parameters::default()).expect("valid vesicle");
                let settings = NewtonSettings {
                    mode: Mode::Stationary,
                    ..NewtonSettings::default()
                };
                let start_all = Instant::now();
                let mut solver = NewtonSolver::new(&v, settings).expect("solver");
                let targets = Targets {
                    fluid_area: v.fluid_area_target,
                    volume: v.reduced.volume_at(0.8),
                };
                let start = solver.start_at(&mesh.vertices);
                let eq = solver.solve(start, targets).expect("the prolate converges");
                let wall = start_all.elapsed().as_secs_f64();
                let (hessian, stability) = solver.linear_solver();
                let iterations = eq.iterations();
                // The solve's own total: the final stability count comes after it.
                let newton = eq.timings.total_s;
                let _ = stability;
                let r = v.reduced;
                let rel = |q: f64, q0: f64| (q - q0) / q0.abs();
                println!(
                    "| {level} | {} | {t} | {} | {} | {iterations} | {} | {:.2} | {:.3} | {:.3} | {:.3} | {:.2} | {wall:.1} | {:+.2e} | {:+.2e} | {:+.2e} | {:.2} |",
                    v.n_vertices(),
                    hessian.ordering,
                    hessian.factor_nnz,
                    hessian.factorizations,
                    hessian.factorizations as f64 / iterations as f64,
                    hessian.symbolic_s,
                    newton / iterations as f64,
                    hessian.factorization_s / hessian.factorizations as f64,
                    newton / iterations as f64 / (hessian.factorization_s / hessian.factorizations as f64),
                    rel(r.energy(eq.energies.bending + eq.energies.strain), reference.energy),
                    rel(r.tension(eq.state.tension), reference.tension),
                    rel(r.pressure(eq.state.pressure), reference.pressure),
                    peak_memory_gb(),
                );
            });
        }
    }
}

fn main() {
    let levels = list("VESICLE_BENCH_LEVELS", "3,4,5,6");
    let scalar = list("VESICLE_BENCH_SCALAR_ND", "6");
    let threads = list("VESICLE_BENCH_THREADS", "1,2");
    let reps = list("VESICLE_BENCH_REPS", "5")[0].max(1);
    let solve_levels = list("VESICLE_BENCH_SOLVE_LEVELS", "3,4,5");
    let solve_threads = list("VESICLE_BENCH_SOLVE_THREADS", "2");
    let cpus = std::thread::available_parallelism().map_or(0, |n| n.get());
    println!("Machine: {cpus} logical CPUs available to this process.\n");
    if !levels.is_empty() {
        factor_tables(&levels, &scalar, &threads, reps);
    }
    if !solve_levels.is_empty() {
        solve_table(&solve_levels, &solve_threads);
    }
}
