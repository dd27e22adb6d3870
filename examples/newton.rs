use nalgebra::Vector3;
use vesicle::geometry::SurfaceIntegrals;
use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{NewtonSettings, NewtonSolver, State, Targets};
fn main() {
    let level: u32 = std::env::var("LEVEL")
        .map(|s| s.parse().unwrap())
        .unwrap_or(3);
    let aspect: f64 = std::env::var("ASPECT")
        .map(|s| s.parse().unwrap())
        .unwrap_or(1.3);
    let sphere = icosphere(level).unwrap();
    let ell = sphere.with_vertices(
        sphere
            .vertices
            .iter()
            .map(|p| Vector3::new(p.x / aspect.sqrt(), p.y / aspect.sqrt(), p.z * aspect))
            .collect(),
    );
    let v = Vesicle::new(&ell, Parameters::default()).unwrap();
    let g = SurfaceIntegrals::of(&v.surface, &ell.vertices).unwrap();
    println!("start vbar {:.6} area {:.6}", g.reduced_volume(), g.area);
    let mut settings = NewtonSettings::default();
    if let Ok(t) = std::env::var("THETAMIN") {
        settings.min_tangential_stiffness = t.parse().unwrap();
    }
    if let Ok(t) = std::env::var("THETA") {
        settings.tangential_stiffness = t.parse().unwrap();
    }
    let mut solver = NewtonSolver::new(&v, settings).unwrap();
    let (gamma, p) = solver.least_squares_multipliers(&ell.vertices);
    let start = State {
        x: ell.vertices.clone(),
        tension: gamma,
        pressure: p,
    };
    let targets = Targets {
        fluid_area: g.area,
        volume: g.volume,
    };
    match solver.solve(start, targets) {
        Ok(eq) => {
            for h in &eq.history {
                println!("  rho {:.3e} f {:.2e} (n {:.2e} t {:.2e}) a {:.2e} v {:.2e} alpha {:.3} theta {:.1e} nneg(K) {}", h.residual, h.force_residual, h.normal_residual, h.tangential_residual, h.area_residual, h.volume_residual, h.step_length, h.tangential_stiffness, h.hessian_negative);
            }
            let r = &v.reduced;
            println!(
                "Sreg {:.3e} levels {} E {:.10} gamma {:.6} P {:.6} 2g-Pv {:.3e} nneg {} t {:?}",
                eq.stabilization_energy,
                eq.anchor_levels,
                r.energy(eq.energies.bending),
                r.tension(eq.state.tension),
                r.pressure(eq.state.pressure),
                2.0 * r.tension(eq.state.tension)
                    - r.pressure(eq.state.pressure) * g.reduced_volume(),
                eq.n_neg,
                eq.timings
            );
            let q = vesicle::mesh::MeshQuality::of(&v.mesh.with_vertices(eq.state.x.clone()));
            println!(
                "quality min angle {:.2} max {:.2}",
                q.min_angle_deg, q.max_angle_deg
            );
        }
        Err(e) => {
            for h in solver.last_history() {
                println!("  rho {:.3e} f {:.2e} (n {:.2e} t {:.2e}) a {:.2e} v {:.2e} alpha {:.3} theta {:.1e} nneg(K) {}", h.residual, h.force_residual, h.normal_residual, h.tangential_residual, h.area_residual, h.volume_residual, h.step_length, h.tangential_stiffness, h.hessian_negative);
            }
            println!("error: {e}")
        }
    }
}
