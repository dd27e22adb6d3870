//! Equilibria the solver and stability tests start from.

use super::icosphere;
use vesicle::model::Targets;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{Equilibrium, NewtonSettings, NewtonSolver};
use vesicle::subdivision::SurfaceIntegrals;

/// A fluid vesicle on an icosphere of the given level stretched to an ellipsoid of
/// the given aspect (> 1 prolate, < 1 oblate along z).
pub fn ellipsoid(level: u32, aspect: f64) -> Vesicle {
    Vesicle::new(&icosphere(level).ellipsoid(aspect), Parameters::default()).unwrap()
}

/// The fluid ellipsoid driven to reduced volume `vbar` at its area.
pub fn fluid_to(
    level: u32,
    aspect: f64,
    vbar: f64,
    settings: NewtonSettings,
) -> (Vesicle, Equilibrium) {
    fluid_at(ellipsoid(level, aspect), vbar, settings)
}

/// The fluid vesicle `v` driven from its own net to reduced volume `vbar` at its area.
pub fn fluid_at(v: Vesicle, vbar: f64, settings: NewtonSettings) -> (Vesicle, Equilibrium) {
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let targets = Targets {
        fluid_area: g.area,
        volume: v.reduced.volume_at(vbar),
    };
    let eq = {
        let mut solver = NewtonSolver::new(&v, settings).unwrap();
        let start = solver.start_at(&v.mesh.vertices);
        solver.solve(start, targets).unwrap()
    };
    (v, eq)
}

/// A composite vesicle (Φ = 0.15, β = 1) at its flat-cap start.
pub fn composite_vesicle(level: u32, tbar: f64) -> Vesicle {
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar,
        beta: 1.0,
        ..Parameters::default()
    };
    Vesicle::new(&icosphere(level), p).unwrap()
}

/// The composite of [`composite_vesicle`] solved from its flat-cap start at the
/// start's volume.
pub fn composite(level: u32, tbar: f64, settings: NewtonSettings) -> (Vesicle, Equilibrium) {
    let v = composite_vesicle(level, tbar);
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: g.volume,
    };
    let eq = {
        let mut solver = NewtonSolver::new(&v, settings).unwrap();
        let start = solver.start_at(&v.mesh.vertices);
        solver.solve(start, targets).unwrap()
    };
    (v, eq)
}
