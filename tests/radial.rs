//! Radial fluid motion (`fluid_motion = radial`, module doc of `vesicle::model`): the
//! fluid's control points move along fixed rays from the origin, so the solve has no
//! tangential stabilization and its equilibrium is that of one discrete problem.
//! Checked on Loop-spaced sphere nets of levels 2-3 (162 and 642 vertices): the
//! properties that follow from the restriction exactly (the scale identity, no
//! stabilization, states on their rays, the same state by any path, exact restarts,
//! quadratic convergence), the stability count on the rays, a composite, and the
//! command line's handling of the choice.

mod common;

use common::cli::{arg, fails_with, json, remove_run, scratch, vesicle};
use serde_json::Value;
use std::path::{Path, PathBuf};
use vesicle::model::{FluidMotion, Parameters, State, Targets, Vesicle};
use vesicle::solve::newton::{Equilibrium, EquilibriumKind, Mode, NewtonSettings, NewtonSolver};
use vesicle::subdivision::sphere::loop_sphere;
use vesicle::subdivision::SurfaceIntegrals;

fn radial() -> Parameters {
    Parameters {
        fluid_motion: FluidMotion::Radial,
        ..Parameters::default()
    }
}

/// A radial fluid vesicle on the Loop-spaced net of `level` stretched to `aspect`.
fn fluid(level: u32, aspect: f64) -> Vesicle {
    Vesicle::new(&loop_sphere(level).unwrap().ellipsoid(aspect), radial()).unwrap()
}

fn targets(v: &Vesicle, vbar: f64) -> Targets {
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    Targets {
        fluid_area: g.area,
        volume: v.reduced.volume_at(vbar),
    }
}

fn stationary() -> NewtonSettings {
    NewtonSettings {
        mode: Mode::Stationary,
        ..NewtonSettings::default()
    }
}

fn solve_from(v: &Vesicle, start: &State, vbar: f64) -> Equilibrium {
    let mut solver = NewtonSolver::new(v, stationary()).unwrap();
    solver.solve(start.clone(), targets(v, vbar)).unwrap()
}

fn solve(v: &Vesicle, vbar: f64) -> Equilibrium {
    let start = NewtonSolver::new(v, stationary())
        .unwrap()
        .start_at(&v.mesh.vertices);
    solve_from(v, &start, vbar)
}

/// (Ē, γ̄, P̄) of `eq`.
fn reduced(v: &Vesicle, eq: &Equilibrium) -> [f64; 3] {
    let r = v.reduced;
    [
        r.energy(eq.energies.bending),
        r.tension(eq.state.tension),
        r.pressure(eq.state.pressure),
    ]
}

/// |2γ̄ − P̄v̄| / |2γ̄|: exactly 0 at an equilibrium of a problem that contains the
/// scaling x → λx.
fn scale_identity(v: &Vesicle, eq: &Equilibrium) -> f64 {
    let [_, gb, pb] = reduced(v, eq);
    let vbar = v.reduced.volume(eq.energies.volume);
    (2.0 * gb - pb * vbar).abs() / (2.0 * gb).abs()
}

/// Largest |x_i × d_i| / |x_i| over the fluid vertices: how far a state is off its
/// rays.
fn off_rays(v: &Vesicle, x: &[nalgebra::Vector3<f64>]) -> f64 {
    let rays = v.fluid_rays().expect("radial");
    x.iter()
        .zip(&rays)
        .zip(v.fluid_vertices())
        .filter(|(_, fluid)| *fluid)
        .map(|((p, d), _)| p.cross(d).norm() / p.norm())
        .fold(0.0, f64::max)
}

/// Measured (levels 2 and 3, prolate v̄ = 0.8, plain Newton): scale identity 9.5e-14
/// and 3.6e-12, off the rays 2.8e-16 and 4.2e-16; asserted at 1e-10 and 1e-13.
#[test]
fn a_radial_prolate_is_an_equilibrium_with_no_stabilization_and_the_exact_scale_identity() {
    let tolerance = NewtonSettings::default().tolerance;
    for level in [2, 3] {
        let v = fluid(level, 1.5);
        let eq = solve(&v, 0.8);
        assert_eq!(eq.kind(tolerance), EquilibriumKind::Radial);
        assert!(eq.radial);
        assert!(eq.last.residual < tolerance, "{:?}", eq.last);
        assert_eq!(eq.stabilization_energy, 0.0);
        assert_eq!(eq.anchor_levels, 1);
        let identity = scale_identity(&v, &eq);
        let off = off_rays(&v, &eq.state.x);
        println!("level {level}: scale identity {identity:e}, off the rays {off:e}");
        assert!(identity < 1e-10, "level {level}: {identity:e}");
        assert!(off < 1e-13, "level {level}: off the rays by {off:e}");
        // The force across the rays is what the restriction carries: a
        // discretization error, not zero (7.4e-3 on level 3).
        assert!(eq.last.tangential_residual > 1e-4, "{:?}", eq.last);
        // Level 2 is too coarse for the prolate: plain Newton from the ellipsoid
        // stops at a saddle there (n_neg = 2, Ē = 1.39012; the minimizer escapes it
        // to Ē = 1.38954, n_neg = 0). From level 3 on it is the stable prolate.
        if level == 3 {
            assert!(eq.stable(), "n_neg {}", eq.n_neg);
        }
    }
}

/// The same v̄ = 0.8 reached from the ellipsoid, from v̄ = 0.85 above and from
/// v̄ = 0.75 below. Measured on level 2: the three agree to 4e-13 in Ē, 5.7e-12 in γ̄
/// and P̄ (the tolerance 1e-10 of the solves); asserted at 1e-10. The stabilized solver
/// differs between such paths by 1e-6 … 1e-3 (validation/NEWTON.md).
#[test]
fn a_radial_equilibrium_does_not_depend_on_the_path_that_reached_it() {
    let v = fluid(2, 1.5);
    let direct = solve(&v, 0.8);
    let above = solve_from(&v, &solve(&v, 0.85).state, 0.8);
    let below = solve_from(&v, &solve(&v, 0.75).state, 0.8);
    let q = reduced(&v, &direct);
    for (name, other) in [("from above", &above), ("from below", &below)] {
        let p = reduced(&v, other);
        for k in 0..3 {
            let d = (p[k] - q[k]).abs() / q[k].abs();
            println!("{name}: quantity {k} differs by {d:e}");
            assert!(d < 1e-10, "{name}: {p:?} against {q:?}");
        }
    }
}

/// A stored radial state is its own solution: 0 iterations, the same bits.
#[test]
fn a_radial_state_restarts_in_zero_iterations() {
    let v = fluid(2, 1.5);
    let eq = solve(&v, 0.8);
    let mut solver = NewtonSolver::new(&v, stationary()).unwrap();
    let again = solver
        .restart(eq.state.clone(), &eq.anchor, targets(&v, 0.8))
        .unwrap();
    assert_eq!(again.iterations(), 0, "{:?}", again.history);
    assert_eq!(again.state.x, eq.state.x);
    assert_eq!(again.state.pressure.to_bits(), eq.state.pressure.to_bits());
}

/// Newton on the restricted problem converges quadratically: from the ellipsoid on
/// level 3 the last full steps take the residual 3.5e-2 → 1.9e-3 → 7.6e-6 → 1.5e-11
/// (measured), the last exponent ratio log r_{k+1} / log r_k = 2.1; asserted > 1.6
/// on the last full step that starts in (1e-9, 1e-2).
#[test]
fn radial_newton_converges_quadratically() {
    let v = fluid(3, 1.5);
    let eq = solve(&v, 0.8);
    let r: Vec<f64> = eq.history.iter().map(|h| h.residual).collect();
    println!("residuals {r:?}");
    let k = (0..r.len() - 1)
        .rev()
        .find(|&k| r[k] > 1e-9 && r[k] < 1e-2 && eq.history[k].step_length == 1.0)
        .expect("a full step from a residual in (1e-9, 1e-2)");
    let ratio = r[k + 1].ln() / r[k].ln();
    assert!(
        ratio > 1.6,
        "r {} → {}: exponent ratio {ratio}",
        r[k],
        r[k + 1]
    );
}

/// The stability count is taken on the rays. An oblate at v̄ = 0.9 has the
/// unstable non-axisymmetric pair of the fluid oblate near the sphere (n_neg = 2,
/// as on the normals of the stabilized problem, module doc of `vesicle::stability`);
/// the prolate at v̄ = 0.8 has none (asserted in the first test).
#[test]
fn the_radial_oblate_near_the_sphere_has_its_unstable_pair() {
    let v = fluid(2, 0.8);
    let eq = solve(&v, 0.9);
    assert_eq!(eq.n_neg, 2, "{:?}", eq.last);
}

/// A radial composite, Φ = 0.15 and t̄ = 0.1, on the level-2 net (its flat-cap start).
fn composite() -> Vesicle {
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar: 0.1,
        ..radial()
    };
    Vesicle::new(&loop_sphere(2).unwrap(), p).unwrap()
}

/// A composite (Φ = 0.15, t̄ = 0.1) from its flat cap on the level-2 net: the solid's
/// vertices move freely, the fluid's along their rays; converged with the whole
/// residual (solid vertices included) below the tolerance and no stabilization.
#[test]
fn a_radial_composite_converges_with_no_stabilization() {
    let v = composite();
    let g = SurfaceIntegrals::of(&v.surface, &v.mesh.vertices).unwrap();
    let targets = Targets {
        fluid_area: v.fluid_area_target,
        volume: g.volume,
    };
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let start = solver.start_at(&v.mesh.vertices);
    let eq = solver.solve(start, targets).unwrap();
    let tolerance = NewtonSettings::default().tolerance;
    assert_eq!(eq.kind(tolerance), EquilibriumKind::Radial);
    assert!(eq.last.residual < tolerance, "{:?}", eq.last);
    assert_eq!(eq.stabilization_energy, 0.0);
    assert!(off_rays(&v, &eq.state.x) < 1e-13);
}

/// A level-2 Loop-spaced net written by the command line, and a radial solve on it at
/// v̄ = 0.9 into the run `name` (its summary).
fn radial_run(name: &str) -> (PathBuf, PathBuf, Value) {
    let mesh = scratch(&format!("{name}.off"));
    let written = vesicle(&[
        "mesh",
        "icosphere",
        "--level",
        "2",
        "--spacing",
        "loop",
        "-o",
        arg(&mesh),
        "--force",
    ]);
    assert!(written.status.success());
    let run = scratch(&format!("{name}.h5"));
    remove_run(&run);
    let solved = json(&[
        "--json",
        "solve",
        "--mesh",
        arg(&mesh),
        "--vbar",
        "0.9",
        "--fluid-motion",
        "radial",
        "-o",
        arg(&run),
    ]);
    (mesh, run, solved)
}

/// `solve --init RUN --vbar VBAR` into a scratch run: the restart's summary.
fn restarted(run: &Path, vbar: &str) -> Value {
    json(&[
        "--json",
        "solve",
        "--init",
        arg(run),
        "--vbar",
        vbar,
        "-o",
        arg(&scratch("radial-restart.h5")),
        "--force",
    ])
}

/// The command line: `--fluid-motion radial` is written to the run and reported, a
/// restart keeps it; an unknown choice and a restart that names the other one are
/// refused naming the field.
#[test]
fn the_command_line_keeps_the_choice_and_refuses_bad_values() {
    let (mesh, run, solved) = radial_run("radial-cli");
    assert_eq!(solved["equilibrium"], "radial", "{solved}");
    assert_eq!(solved["stabilization_energy"], 0.0);
    // The state stores what the report says of the problem it solves (to the last
    // bit or so: serde_json's default float parsing may be one ulp off).
    let stored = vesicle::io::run_file::RunFile::open(&run)
        .unwrap()
        .state(0)
        .unwrap()
        .scalars;
    assert_eq!(stored.stabilization_energy, Some(0.0));
    let (across, reported) = (
        stored.tangential_residual.unwrap(),
        solved["tangential_residual"].as_f64().unwrap(),
    );
    assert!(across > 0.0 && (across - reported).abs() <= 1e-15 * reported);
    let again = restarted(&run, "0.9");
    assert_eq!(again["equilibrium"], "radial", "{again}");
    assert_eq!(again["iterations"], 0, "{again}");
    fails_with(
        &["solve", "--mesh", arg(&mesh), "--fluid-motion", "sideways"],
        &["fluid_motion", "stabilized, radial"],
    );
    fails_with(
        &[
            "solve",
            "--init",
            arg(&run),
            "--vbar",
            "0.9",
            "--fluid-motion",
            "stabilized",
            "-o",
            arg(&scratch("radial-mismatch.h5")),
            "--force",
        ],
        &["fluid_motion"],
    );
    remove_run(&run);
}

/// Rays need every control point away from the origin: a net moved so that one
/// point sits on it is refused, naming the field.
#[test]
fn a_net_through_the_origin_is_refused_for_radial_motion() {
    let sphere = loop_sphere(1).unwrap();
    let shift = sphere.vertices[0];
    let moved = sphere.with_vertices(sphere.vertices.iter().map(|p| p - shift).collect());
    let error = Vesicle::new(&moved, radial()).err().expect("refused");
    assert!(
        error.to_string().contains("fluid_motion = radial"),
        "{error}"
    );
    assert!(Vesicle::new(&moved, Parameters::default()).is_ok());
}

/// A trace keeps the restriction: from a radial solve at v̄ = 0.9 (level 2) down to
/// v̄ = 0.85, every state stays a radial equilibrium, and the last one restarts in 0
/// iterations at its own v̄ (the trace's rays are the run's).
#[test]
fn a_radial_trace_stays_radial_and_its_states_restart_exactly() {
    let (_, run, _) = radial_run("radial-trace-start");
    let traced = scratch("radial-trace.h5");
    remove_run(&traced);
    let trace = json(&[
        "--json",
        "trace",
        "--from",
        arg(&run),
        "--vbar-end",
        "0.85",
        "-o",
        arg(&traced),
    ]);
    assert!(trace["states"].as_u64().unwrap() >= 3, "{trace}");
    let last = trace["vbar_last"].as_f64().unwrap().to_string();
    let again = restarted(&traced, &last);
    assert_eq!(again["equilibrium"], "radial", "{again}");
    assert_eq!(again["iterations"], 0, "{again}");
    remove_run(&run);
    remove_run(&traced);
}

/// A composite's pressure does not depend on the path either: Φ = 0.15, t̄ = 0.1 on
/// the level-2 net at v̄ = 0.95, from the flat cap directly and from the equilibrium
/// at v̄ = 0.93: measured 5.7e-11 apart (absolute, the solves' tolerance), asserted
/// below 1e-9 (the level-3 t̄ = 1e-2 composite measured 3.4e-13 from v̄ = 0.93 and
/// 5.5e-13 from 0.96 on the command line, validation/NEWTON.md).
#[test]
fn a_radial_composite_has_the_same_pressure_by_any_path() {
    let v = composite();
    let at = |vbar: f64| Targets::at(&v, vbar);
    let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
    let flat = solver.start_at(&v.mesh.vertices);
    let direct = solver.solve(flat.clone(), at(0.95)).unwrap();
    let below = solver.solve(flat, at(0.93)).unwrap();
    let via = solver.solve(below.state, at(0.95)).unwrap();
    let pressure = |eq: &Equilibrium| v.reduced.pressure(eq.state.pressure);
    let d = (pressure(&via) - pressure(&direct)).abs();
    println!("P̄ {} against {}: {d:e}", pressure(&via), pressure(&direct));
    assert!(d < 1e-9, "{d:e}");
}

/// The restricted step solves the restricted bordered system (common::kkt), at δ = 0
/// and at a shift (the mass on one ray coordinate per fluid vertex), and moves every
/// fluid vertex along its ray: measured |δx_i × d_i| up to 3.5e-15 of the largest
/// |δx_i| (`cargo test --release --test radial kkt_step -- --nocapture`; δx = y − Zδλ
/// cancels on some rays), asserted at 3e-14.
#[test]
fn a_radial_kkt_step_solves_its_restricted_bordered_system() {
    let v = composite();
    let rays = v.fluid_rays().unwrap();
    let fluid = v.fluid_vertices();
    for step in common::kkt::check_steps(&v, 13) {
        let dx: Vec<nalgebra::Vector3<f64>> = step
            .dx
            .chunks(3)
            .map(|d| nalgebra::Vector3::new(d[0], d[1], d[2]))
            .collect();
        let largest = dx.iter().map(|d| d.norm()).fold(0.0, f64::max);
        let off = (0..dx.len())
            .filter(|&i| fluid[i])
            .map(|i| dx[i].cross(&rays[i]).norm())
            .fold(0.0, f64::max)
            / largest;
        println!("off the rays: {off:.1e} of the largest |δx_i|");
        assert!(off < 3e-14, "{off:e}");
    }
}
