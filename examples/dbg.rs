use std::time::Instant;
use vesicle::energy::Order;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};
fn main() {
    let level: u32 = std::env::var("LEVEL")
        .map(|s| s.parse().unwrap())
        .unwrap_or(6);
    let p = Parameters {
        solid_fraction: Some(0.15),
        ..Parameters::default()
    };
    let v = Vesicle::new(&icosphere(level).unwrap(), p).unwrap();
    let mut ws = v.workspace();
    let coef = vec![1.0; v.terms.len()];
    for order in [Order::Gradient, Order::Hessian] {
        let mut ts = vec![];
        for _ in 0..5 {
            let t = Instant::now();
            v.assemble(&v.mesh.vertices, &coef, order, &mut ws);
            ts.push(t.elapsed().as_secs_f64());
        }
        ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "L{level} V={} nnz={} {order:?}: median {:.3}s",
            v.n_vertices(),
            v.assembler.pattern().nnz(),
            ts[2]
        );
    }
    println!("{:?}", v.energies(&v.mesh.vertices));
}
