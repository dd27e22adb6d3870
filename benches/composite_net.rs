//! Assembly cost per element on composite nets against the icosphere:
//! `cargo bench --bench composite_net`.
//!
//! A composite net has many more extraordinary vertices than an icosphere (whose twelve
//! are the icosahedron's corners), and each element touching one is integrated with the
//! composite rule of the subdivided patch; this measures whether that dominates. For
//! the composite vesicle Φ = 0.15 on icosphere levels and on composite nets of N rim
//! vertices, prints the median wall time of a gradient + Hessian assembly, per element,
//! on one thread (medians: the machines are shared), interleaving the meshes'
//! repetitions so a change of machine load hits them alike.
//!
//! Environment (optional): `VESICLE_BENCH_LEVELS` (default `4,5`),
//! `VESICLE_BENCH_NETS` (default `96,192`), `VESICLE_BENCH_REPS` (default 7).

use std::time::Instant;
use vesicle::energy::Order;
use vesicle::mesh::{composite_net, icosphere, CompositeNetSpec};
use vesicle::model::{Parameters, Vesicle};

fn list(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| s.trim().parse().expect("comma-separated integers"))
        .collect()
}

fn seconds(v: &Vesicle, ws: &mut vesicle::assembly::Assembly) -> f64 {
    let coefficients = vec![1.0; v.terms.len()];
    let start = Instant::now();
    v.assemble(&v.mesh.vertices, &coefficients, Order::Hessian, ws);
    start.elapsed().as_secs_f64()
}

fn main() {
    let levels = list("VESICLE_BENCH_LEVELS", "4,5");
    let nets = list("VESICLE_BENCH_NETS", "96,192");
    let reps = list("VESICLE_BENCH_REPS", "7")[0].max(1);
    let parameters = Parameters {
        solid_fraction: Some(0.15),
        ..Parameters::default()
    };
    let mut cases: Vec<(String, Vesicle)> = Vec::new();
    for &level in &levels {
        let mesh = icosphere(level as u32).expect("icosphere level");
        cases.push((
            format!("icosphere level {level}"),
            Vesicle::new(&mesh, parameters).expect("valid vesicle"),
        ));
    }
    for &n in &nets {
        let net = composite_net(&CompositeNetSpec::new(0.15, n)).expect("composite net");
        cases.push((
            format!("composite net N = {n}"),
            Vesicle::new(&net.mesh, parameters).expect("valid vesicle"),
        ));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("thread pool");
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    pool.install(|| {
        let mut workspaces: Vec<_> = cases.iter().map(|(_, v)| v.workspace()).collect();
        for ((_, v), ws) in cases.iter().zip(workspaces.iter_mut()) {
            seconds(v, ws);
        }
        for _ in 0..reps {
            for (k, ((_, v), ws)) in cases.iter().zip(workspaces.iter_mut()).enumerate() {
                times[k].push(seconds(v, ws));
            }
        }
    });
    println!(
        "Composite vesicle Φ = 0.15, gradient + Hessian assembly, 1 thread, median of {reps}.\n"
    );
    println!("| mesh | vertices | elements | irregular vertices | elements at an irregular vertex | wall (s) | per element (µs) |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    for ((name, v), t) in cases.iter().zip(times.iter_mut()) {
        t.sort_by(f64::total_cmp);
        let median = t[t.len() / 2];
        let topology = v.mesh.topology();
        let irregular: Vec<bool> = (0..v.mesh.n_vertices() as u32)
            .map(|i| topology.valence(i) != 6)
            .collect();
        let at_irregular = v
            .mesh
            .faces
            .iter()
            .filter(|f| f.iter().any(|&i| irregular[i as usize]))
            .count();
        let elements = v.surface.n_elements();
        println!(
            "| {name} | {} | {elements} | {} | {at_irregular} | {median:.4} | {:.2} |",
            v.n_vertices(),
            irregular.iter().filter(|&&b| b).count(),
            1e6 * median / elements as f64,
        );
    }
}
