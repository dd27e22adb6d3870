use vesicle::geometry::SurfaceIntegrals;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{NewtonSettings, NewtonSolver, State, Targets};
fn main() {
    let level: u32 = std::env::var("LEVEL")
        .map(|s| s.parse().unwrap())
        .unwrap_or(3);
    let tbar: f64 = std::env::var("TBAR")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1e-2);
    let vfac: f64 = std::env::var("VFAC")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.0);
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar,
        ..Parameters::default()
    };
    let v = Vesicle::new(&icosphere(level).unwrap(), p).unwrap();
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let e0 = v.energies(&v.mesh.vertices);
    println!(
        "start vbar {:.6} fluid area {:.6} target {:.6}",
        g.reduced_volume(),
        e0.fluid_area,
        v.fluid_area_target
    );
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let (gamma, pr) = solver.least_squares_multipliers(&v.mesh.vertices);
    let start = State {
        x: v.mesh.vertices.clone(),
        tension: gamma,
        pressure: pr,
    };
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: g.volume * vfac,
    };
    let res = solver.solve(start, targets);
    for h in solver.last_history() {
        println!("  rho {:.3e} f {:.2e} (n {:.2e} t {:.2e}) a {:.2e} v {:.2e} alpha {:.3} theta {:.1e} nneg(K) {}", h.residual, h.force_residual, h.normal_residual, h.tangential_residual, h.area_residual, h.volume_residual, h.step_length, h.tangential_stiffness, h.hessian_negative);
    }
    match res {
        Ok(eq) => {
            let r = &v.reduced;
            println!("vbar {:.5} E {:.8} Eb {:.8} Es {:.3e} gamma {:.5} P {:.5} nneg {} Sreg {:.2e} t {:.2}s", r.volume(eq.energies.volume), r.energy(eq.energies.bending + eq.energies.strain), r.energy(eq.energies.bending), r.energy(eq.energies.strain), r.tension(eq.state.tension), r.pressure(eq.state.pressure), eq.n_neg, eq.stabilization_energy, eq.timings.total_s);
            println!(
                "solid area / ref {:.6}",
                eq.energies.solid_area / v.solid.as_ref().unwrap().reference_area
            );
        }
        Err(e) => println!("error: {e}"),
    }
}
