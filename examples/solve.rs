//! The equilibrium of a composite vesicle through the library: a solid domain of area
//! fraction Φ = 0.15 and reduced thickness t̄ = 1e-2 on the level-2 icosphere, solved
//! from the flat-cap start at reduced volume v̄ = 0.95, with its energies in the
//! paper's reduced units and its physical stability count.
//!
//!     cargo run --release --example solve

use vesicle::mesh::icosphere;
use vesicle::model::{Parameters, Targets, Vesicle};
use vesicle::solve::{NewtonSettings, NewtonSolver};

fn main() -> vesicle::error::Result<()> {
    let parameters = Parameters {
        solid_fraction: Some(0.15),
        tbar: 1e-2,
        ..Parameters::default()
    };
    // With a solid fraction the mesh must be a unit-sphere control mesh: the vesicle
    // starts from its flat cap.
    let vesicle = Vesicle::new(&icosphere(2)?, parameters)?;
    let mut solver = NewtonSolver::new(&vesicle, NewtonSettings::default())?;
    let start = solver.start_at(&vesicle.mesh.vertices);
    let eq = solver.solve(start, Targets::at(&vesicle, 0.95))?;
    let r = &vesicle.reduced;
    let e = &eq.energies;
    println!(
        "v̄ = 0.95: Ē = {:.8} (bending {:.8}, strain {:.3e}), γ̄ = {:.5}, P̄ = {:.5}",
        r.energy(e.bending + e.strain),
        r.energy(e.bending),
        r.energy(e.strain),
        r.tension(eq.state.tension),
        r.pressure(eq.state.pressure),
    );
    println!(
        "{} Newton iterations, relative residual {:.1e}, n_neg = {} ({})",
        eq.iterations(),
        eq.last.residual,
        eq.n_neg,
        if eq.stable() { "stable" } else { "unstable" }
    );
    Ok(())
}
