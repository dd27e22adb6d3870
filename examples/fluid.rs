//! Fluid ellipsoid (ASPECT > 1 prolate, < 1 oblate) driven to VBAR: LEVEL, RAMP=1.
use vesicle::geometry::SurfaceIntegrals;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{NewtonSettings, NewtonSolver, Targets};
use vesicle::solve::Ramp;

fn env<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let level: u32 = env("LEVEL", 3);
    let aspect: f64 = env("ASPECT", 1.5);
    let vbar: f64 = env("VBAR", 0.8);
    let ell = icosphere(level).unwrap().ellipsoid(aspect);
    let v = Vesicle::new(&ell, Parameters::default()).unwrap();
    let g = SurfaceIntegrals::of(&v.surface, &ell.vertices).unwrap();
    println!("start vbar {:.5}", g.reduced_volume());
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let start = solver.start_at(&ell.vertices);
    let r = v.reduced;
    let targets = Targets {
        fluid_area: g.area,
        volume: vbar * 4.0 * std::f64::consts::PI * r.radius.powi(3) / 3.0,
    };
    let res = if env("RAMP", 0) == 1 {
        solver.solve_to(start, targets, Ramp::default())
    } else {
        solver.solve(start, targets)
    };
    for h in solver.last_history() {
        println!("  rho {:.3e} t {:.2e} a {:.2e} v {:.2e} alpha {:.3e} theta {:.1e} nred {} shift {:.1e}{}", h.residual, h.tangential_residual, h.area_residual, h.volume_residual, h.step_length, h.tangential_stiffness, h.reduced_negative, h.shift, if h.escape { " ESCAPE" } else { "" });
    }
    match res {
        Ok(eq) => {
            let (gb, pb) = (r.tension(eq.state.tension), r.pressure(eq.state.pressure));
            let x = &eq.state.x;
            let zext = x.iter().map(|p| p.z.abs()).fold(0.0, f64::max);
            let rext = x.iter().map(|p| p.x.hypot(p.y)).fold(0.0, f64::max);
            println!("E {:.6} gamma {:.4} P {:.4} 2g-Pv {:.2e} nneg {} iters {} ramp {} escapes {} z/r {:.3} t {:.2}s fail {:?}", r.energy(eq.energies.bending), gb, pb, 2.0 * gb - pb * vbar, eq.n_neg, eq.iterations(), eq.ramp_steps, eq.escapes, zext / rext, eq.timings.total_s, eq.smaller_theta_failure);
        }
        Err(e) => println!("error: {e}"),
    }
}
