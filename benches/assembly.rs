//! Assembly timings without a benchmark framework: `cargo bench --bench assembly`.
//!
//! For the composite vesicle (Φ = 0.15) on icosphere levels 4, 5 and 6 and rayon pools
//! of 1 and 2 threads, prints the median wall time of a gradient-only and of a
//! gradient + Hessian assembly, with the Hessian pattern's stored nonzeros, as a
//! markdown table. Medians because the machines this runs on are shared.
//!
//! Environment (all optional): `VESICLE_BENCH_LEVELS` (default `4,5,6`),
//! `VESICLE_BENCH_THREADS` (default `1,2`), `VESICLE_BENCH_REPS` (default 7).

use std::time::Instant;
use vesicle::energy::Order;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};

fn list(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().expect("comma-separated integers"))
        .collect()
}

/// Median wall time of `reps` assemblies, after one untimed warm-up.
fn median_seconds(v: &Vesicle, order: Order, reps: usize) -> f64 {
    let mut ws = v.workspace();
    let coefficients = vec![1.0; v.terms.len()];
    v.assemble(&v.mesh.vertices, &coefficients, order, &mut ws);
    let mut times: Vec<f64> = (0..reps)
        .map(|_| {
            let start = Instant::now();
            v.assemble(&v.mesh.vertices, &coefficients, order, &mut ws);
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[reps / 2]
}

fn main() {
    let levels = list("VESICLE_BENCH_LEVELS", "4,5,6");
    let threads = list("VESICLE_BENCH_THREADS", "1,2");
    let reps = list("VESICLE_BENCH_REPS", "7")[0].max(1);
    println!("Composite vesicle, Φ = 0.15; median of {reps} runs (wall seconds).\n");
    println!("| level | vertices | elements | nnz | threads | gradient | gradient + Hessian |");
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for &level in &levels {
        let parameters = Parameters {
            solid_fraction: Some(0.15),
            ..Parameters::default()
        };
        let mesh = icosphere(level as u32).expect("icosphere level");
        let v = Vesicle::new(&mesh, parameters).expect("valid vesicle");
        for &n in &threads {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .expect("thread pool");
            let (gradient, hessian) = pool.install(|| {
                (
                    median_seconds(&v, Order::Gradient, reps),
                    median_seconds(&v, Order::Hessian, reps),
                )
            });
            println!(
                "| {level} | {} | {} | {} | {n} | {gradient:.4} | {hessian:.4} |",
                v.n_vertices(),
                v.surface.n_elements(),
                v.assembler.pattern().nnz(),
            );
        }
    }
}
