//! The Newton-KKT solver: quadratic convergence, exact normal equilibrium, the
//! constraints, and the scale identity of pure-fluid equilibria.

mod common;

use common::icosphere;
use nalgebra::Vector3;
use vesicle::geometry::SurfaceIntegrals;
use vesicle::model::{Parameters, Vesicle};
use vesicle::solve::newton::{NewtonSettings, NewtonSolver, State, Targets};

fn prolate_start(level: u32, aspect: f64) -> Vesicle {
    let sphere = icosphere(level);
    let s = aspect.sqrt();
    let ell = sphere.with_vertices(
        sphere
            .vertices
            .iter()
            .map(|p| Vector3::new(p.x / s, p.y / s, p.z * aspect))
            .collect(),
    );
    Vesicle::new(&ell, Parameters::default()).unwrap()
}

#[test]
fn fluid_prolate_converges_quadratically_to_an_exact_normal_equilibrium() {
    let v = prolate_start(2, 1.3);
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let (tension, pressure) = solver.least_squares_multipliers(&v.mesh.vertices);
    let targets = Targets {
        fluid_area: g.area,
        volume: g.volume,
    };
    let start = State {
        x: v.mesh.vertices.clone(),
        tension,
        pressure,
    };
    let eq = solver.solve(start, targets).unwrap();
    assert!(eq.last.residual < 1e-10 && eq.last.normal_residual < 1e-10);
    assert!(eq.last.area_residual < 1e-12 && eq.last.volume_residual < 1e-12);
    // Quadratic convergence in the last anchored solve: r_{k+1} ≤ C r_k² once r_k < 1e-3.
    let last_level: Vec<f64> = eq
        .history
        .iter()
        .rev()
        .take_while(|h| h.tangential_stiffness == eq.last.tangential_stiffness)
        .map(|h| h.residual)
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    // The last three residuals of the final level: r_{k+1} ≤ C r_k² (C = 1e3 allows
    // the round-off floor ~1e-14 in the very last step).
    let tail = &last_level[last_level.len().saturating_sub(3)..];
    assert!(tail.len() == 3 && tail[0] < 1e-3, "history {last_level:?}");
    for w in tail.windows(2) {
        assert!(
            w[1] <= 1e3 * w[0] * w[0],
            "not quadratic: {} -> {} ({last_level:?})",
            w[0],
            w[1]
        );
    }
    // Scale invariance of the bending energy: 2γ̄ = P̄ v̄, up to the tangential
    // force the stabilization carries.
    let r = v.reduced;
    let (gb, pb) = (r.tension(eq.state.tension), r.pressure(eq.state.pressure));
    assert!(
        gb < 0.0,
        "a slightly deflated prolate is under negative tension: {gb}"
    );
    let vbar = r.volume(targets.volume);
    assert!(
        (2.0 * gb - pb * vbar).abs() < 1e-2 * gb.abs(),
        "2γ̄ = {} vs P̄v̄ = {}",
        2.0 * gb,
        pb * vbar
    );
    assert!(eq.stable(), "the prolate is the stable branch near v̄ = 1");
}

#[test]
fn a_failed_solve_reports_why() {
    let v = prolate_start(1, 1.2);
    let settings = NewtonSettings {
        max_iterations: 1,
        ..NewtonSettings::default()
    };
    let mut solver = NewtonSolver::new(&v, settings).unwrap();
    let start = State {
        x: v.mesh.vertices.clone(),
        tension: 0.0,
        pressure: 0.0,
    };
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let err = solver
        .solve(
            start,
            Targets {
                fluid_area: g.area,
                volume: 0.8 * g.volume,
            },
        )
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("no convergence in 1 Newton iterations"),
        "{err}"
    );
    assert!(!solver.last_history().is_empty());
}
