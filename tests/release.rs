//! The released level of the Newton solver (solve::newton module doc): the fluid's
//! tangential stabilization brought to zero, so the returned state is a stationary
//! point of the discrete Lagrangian in every control-point direction. Checked on a
//! level-2 fluid prolate at v̄ = 0.8 against the same solve stabilized: the
//! tangential residual, the stabilization energy and the scale identity
//! 2γ̄ = P̄v̄ (exact at any discrete equilibrium of a fluid, and the stabilization's
//! virial otherwise), and the exact restart of a released state.

mod common;

use common::states;
use vesicle::model::{Targets, Vesicle};
use vesicle::solve::newton::{Equilibrium, EquilibriumKind, NewtonSettings, NewtonSolver};

const VBAR: f64 = 0.8;

fn prolate(release: bool) -> (Vesicle, Equilibrium) {
    let settings = NewtonSettings {
        release_stabilization: release,
        ..NewtonSettings::default()
    };
    states::fluid_to(2, 1.5, VBAR, settings)
}

/// |2γ̄ − P̄v̄| / |2γ̄| at `eq`.
fn scale_identity(v: &Vesicle, eq: &Equilibrium) -> f64 {
    let r = v.reduced;
    let (gb, pb) = (r.tension(eq.state.tension), r.pressure(eq.state.pressure));
    let vbar = r.volume(eq.energies.volume);
    (2.0 * gb - pb * vbar).abs() / (2.0 * gb).abs()
}

#[test]
fn the_released_prolate_is_an_equilibrium_in_every_direction() {
    let tolerance = NewtonSettings::default().tolerance;
    let (v, stabilized) = prolate(false);
    let (_, released) = prolate(true);

    // The stabilized state carries a tangential force, and its virial shows in the
    // scale identity: what the released level must remove.
    assert_eq!(stabilized.kind(tolerance), EquilibriumKind::Stabilized);
    assert!(
        stabilized.last.tangential_residual > 1e-6,
        "{:?}",
        stabilized.last
    );
    let biased = scale_identity(&v, &stabilized);
    assert!(biased > 1e-7, "stabilized scale identity {biased:e}");

    assert_eq!(released.kind(tolerance), EquilibriumKind::Discrete);
    assert!(released.smaller_theta_failure.is_none(), "{released:?}");
    assert!(released.last.residual < tolerance, "{:?}", released.last);
    assert!(
        released.last.tangential_residual < tolerance,
        "{:?}",
        released.last
    );
    // The penalty is anchored at the returned state: no energy, no force.
    assert!(
        released.stabilization_energy.abs() <= 1e-14 * released.energies.bending,
        "S = {:e}",
        released.stabilization_energy
    );
    let exact = scale_identity(&v, &released);
    assert!(
        exact < 1e-9,
        "released scale identity {exact:e} (stabilized {biased:e})"
    );
    assert!(released.stable(), "n_neg {}", released.n_neg);
    // The discrete energy without the stabilization's hold is lower.
    assert!(
        released.energies.bending < stabilized.energies.bending,
        "{} vs {}",
        released.energies.bending,
        stabilized.energies.bending
    );
}

#[test]
fn a_released_state_restarts_in_zero_iterations() {
    let (v, released) = prolate(true);
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: v.reduced.volume_at(VBAR),
    };
    let settings = NewtonSettings {
        release_stabilization: true,
        ..NewtonSettings::default()
    };
    let mut solver = NewtonSolver::new(&v, settings).unwrap();
    let again = solver
        .restart(released.state.clone(), &released.anchor, targets)
        .expect("a released state is its own solution");
    assert_eq!(again.iterations(), 0, "{:?}", again.history);
    assert_eq!(again.state.x, released.state.x);
    assert_eq!(
        again.state.tension.to_bits(),
        released.state.tension.to_bits()
    );
}
