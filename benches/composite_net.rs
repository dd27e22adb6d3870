//! Assembly cost per element on composite nets against the icosphere:
//! `cargo bench --bench composite_net`.
//!
//! A composite net has many more extraordinary vertices than an icosphere (whose twelve
//! are the icosahedron's corners), and each element touching one is integrated with the
//! composite rule of the subdivided patch; this measures whether that dominates. For
//! the composite vesicle Φ = 0.15 on icosphere levels and on composite nets of N rim
//! vertices, prints the median wall time of a gradient + Hessian assembly, per element,
//! on one thread (medians: the machines are shared), interleaving the meshes'
//! repetitions so a change of machine load hits them alike. The ratio of a net's cost
//! per element to an icosphere's is taken within each repetition (the two timed one
//! after the other) and its median printed: robust to load that changes slowly.
//!
//! What an element costs: the quadrature points it is integrated at (an element at an
//! extraordinary vertex has the composite rule of `vesicle::subdivision::surface`, 10
//! to 22 copies of the base rule) and the work per point (its N + 6 control points
//! against a regular element's 12: the local Hessian grows as their square). The
//! basis at every point is tabulated once per mesh, so the irregular patch evaluation
//! is not part of an assembly. The table therefore also gives the points per element
//! and the time per point.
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
    println!("| mesh | vertices | elements | irregular vertices | elements at an irregular vertex | quadrature points per element | wall (s) | per element (µs) | per point (ns) |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for ((name, v), t) in cases.iter().zip(&times) {
        let median = median_of(t);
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
        let points = quadrature_points(v);
        println!(
            "| {name} | {} | {elements} | {} | {at_irregular} | {:.1} | {median:.4} | {:.2} | {:.0} |",
            v.n_vertices(),
            irregular.iter().filter(|&&b| b).count(),
            points as f64 / elements as f64,
            1e6 * median / elements as f64,
            1e9 * median / points as f64,
        );
    }
    println!("\nCost per element of each net over each icosphere level: median over the repetitions of the ratio within one repetition (per quadrature point in brackets).\n");
    let icospheres = levels.len();
    print!("| net |");
    for (name, _) in &cases[..icospheres] {
        print!(" / {name} |");
    }
    println!("\n|---|{}", "---:|".repeat(icospheres));
    for (k, (name, v)) in cases.iter().enumerate().skip(icospheres) {
        print!("| {name} |");
        for (i, (_, ico)) in cases[..icospheres].iter().enumerate() {
            let ratio = |per: &dyn Fn(&Vesicle) -> f64| {
                let within: Vec<f64> = times[k]
                    .iter()
                    .zip(&times[i])
                    .map(|(net, sphere)| (net / per(v)) / (sphere / per(ico)))
                    .collect();
                median_of(&within)
            };
            let per_element = ratio(&|v| v.surface.n_elements() as f64);
            let per_point = ratio(&|v| quadrature_points(v) as f64);
            print!(" {per_element:.2} ({per_point:.2}) |");
        }
        println!();
    }
}

fn median_of(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted[sorted.len() / 2]
}

/// Quadrature points of all elements (the composite rule's on irregular ones).
fn quadrature_points(v: &Vesicle) -> usize {
    (0..v.surface.n_elements())
        .map(|e| v.surface.n_quadrature_points(e))
        .sum()
}
