use std::time::Instant;
use vesicle::assembly::{Assembler, Integrand};
use vesicle::energy::{Helfrich, Order};
use vesicle::model::{AreaOf, Bending, EnclosedVolume};
use vesicle::subdivision::{LoopSurface, TriangleRule};
#[path = "../tests/common/mod.rs"]
mod common;
fn main() {
    for level in [std::env::var("LEVEL")
        .map(|s| s.parse().unwrap())
        .unwrap_or(6)]
    {
        let mesh = common::icosphere(level);
        let t = Instant::now();
        let s = LoopSurface::new(&mesh, TriangleRule::default()).unwrap();
        let tb = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let asm = Assembler::new(&s);
        let tp = t.elapsed().as_secs_f64();
        let b = Bending {
            fluid: Helfrich::new(1.0),
            solid: Helfrich::new(1.0),
            is_solid: None,
        };
        let a = AreaOf {
            mask: None,
            solid: false,
        };
        let v = EnclosedVolume;
        let terms: [&dyn Integrand; 3] = [&b, &a, &v];
        let mut ws = asm.workspace(3, s.n_elements());
        for order in [Order::Gradient, Order::Hessian] {
            let mut ts = vec![];
            for _ in 0..3 {
                let t = Instant::now();
                asm.assemble(
                    &s,
                    &mesh.vertices,
                    &terms,
                    &[1.0, 0.3, -0.2],
                    order,
                    &mut ws,
                );
                ts.push(t.elapsed().as_secs_f64());
            }
            ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
            println!("L{level} V={} nnz={} colors={} basis {tb:.2}s pattern {tp:.2}s {order:?}: median {:.3}s  E={:.6} A={:.6} V={:.6}", mesh.n_vertices(), asm.pattern().nnz(), asm.n_colors(), ts[1], ws.values[0]/(8.0*std::f64::consts::PI), ws.values[1], ws.values[2]);
        }
    }
}
