//! The bias of the fluid's tangential stabilization (solve::newton module doc) on the
//! level-3 prolate at v̄ = 0.8, against the axisymmetric reference, for a range of
//! final stabilization strengths θ_min. Measured (validation/CONVERGENCE.md, level 3): θ_min = 1e-4 gives
//! Ē +1.46e-5, scale identity −1.2e-5 (26 iterations); 1e-6 and 1e-8 both give
//! Ē +1.18e-5, scale identity −1.3e-5 (372 iterations: below θ = 1e-4 the anchored
//! solves fail and the last converged level is kept, as the newton module doc says).
//! So a weaker final stabilization is not the remedy for the bias of
//! validation/AXISYMMETRIC_CHECK.md; re-anchoring (that page) or a normal-only
//! parametrization of the fluid's control points is.
//! Ignored (about a minute): `cargo test --release --test tangential_bias -- --ignored --nocapture`.

mod common;

use common::icosphere;
use vesicle::model::Targets;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{Mode, NewtonSettings, NewtonSolver};
use vesicle::validation::axisymmetric::REFERENCE_TABLE;

const VBAR: f64 = 0.8;

/// (θ_min, relative errors of Ē, γ̄, P̄, scale identity (2γ̄ − P̄v̄)/|2γ̄|, iterations).
fn solved(level: u32, min_theta: f64) -> (f64, [f64; 3], f64, usize) {
    let ell = icosphere(level).ellipsoid(1.5);
    let v = Vesicle::new(&ell, Parameters::default()).unwrap();
    let settings = NewtonSettings {
        mode: Mode::Stationary,
        min_tangential_stiffness: min_theta,
        ..NewtonSettings::default()
    };
    let mut solver = NewtonSolver::new(&v, settings).unwrap();
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: v.reduced.volume_at(VBAR),
    };
    let start = solver.start_at(&ell.vertices);
    let eq = solver.solve(start, targets).expect("converges");
    let r = v.reduced;
    let values = [
        r.energy(eq.energies.bending),
        r.tension(eq.state.tension),
        r.pressure(eq.state.pressure),
    ];
    let reference = REFERENCE_TABLE
        .iter()
        .find(|row| row.0 == VBAR)
        .expect("v̄ = 0.8 is tabulated")
        .1;
    let errors = [0, 1, 2].map(|k| (values[k] - reference[k]) / reference[k].abs());
    let scale = (2.0 * values[1] - values[2] * VBAR) / (2.0 * values[1]).abs();
    (min_theta, errors, scale, eq.iterations())
}

#[test]
#[ignore]
fn a_weaker_final_stabilization_does_not_remove_the_anchor_bias() {
    let rows: Vec<_> = [1e-4, 1e-6, 1e-8]
        .into_iter()
        .map(|t| solved(3, t))
        .collect();
    println!("| θ_min | Ē − ref | γ̄ − ref | P̄ − ref | 2γ̄ − P̄v̄ | iterations |");
    for (t, e, s, it) in &rows {
        println!(
            "| {t:.0e} | {:+.2e} | {:+.2e} | {:+.2e} | {s:+.1e} | {it} |",
            e[0], e[1], e[2]
        );
    }
    // The scale identity is exact at a discrete equilibrium, so what is left is the
    // stabilization's. If a solver change lets θ_min → 0 resolve the tangential
    // equilibrium, this fails: then the remedy exists and the docs must say so.
    assert!(rows[2].2.abs() > 0.5 * rows[0].2.abs(), "{rows:?}");
    assert!(rows[0].1[0].abs() > 1e-6, "{rows:?}");
}
