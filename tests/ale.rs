//! Arbitrary Lagrangian–Eulerian fluid motion (`fluid_motion = ale`, module doc of
//! `vesicle::solve::ale`), on the problem-fitted composite net with 24 rim vertices
//! (301 control points; Φ = 0.15, t̄ = 1e-2, v̄ = 0.95): the Jacobian against central
//! differences of the residual, quadratic convergence, no stabilization left, an
//! exact restart, and the refusal of a trace.

mod common;

use common::cli::{arg, fails_with, scratch, vesicle};
use nalgebra::Vector3;
use vesicle::mesh::composite::{composite_net, CompositeNetSpec};
use vesicle::mesh::write_mesh;
use vesicle::model::{FluidMotion, Parameters, State, Targets, Vesicle};
use vesicle::solve::ale::AleSystem;
use vesicle::solve::newton::{EquilibriumKind, NewtonSettings, NewtonSolver};
use vesicle::solve::{KktSystem, Timings};

fn composite() -> Vesicle {
    let net = composite_net(&CompositeNetSpec::new(0.15, 24))
        .unwrap()
        .mesh;
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar: 1e-2,
        fluid_motion: FluidMotion::Ale,
        ..Parameters::default()
    };
    Vesicle::new(&net, p).unwrap()
}

/// The first equilibrium the minimizer reaches (no escape: the ale re-solve from an
/// escaped state is not yet reliable, module doc).
fn settings() -> NewtonSettings {
    NewtonSettings {
        max_physical_escapes: 0,
        ..NewtonSettings::default()
    }
}

#[test]
fn an_ale_composite_converges_quadratically_with_no_stabilization_and_restarts_exactly() {
    let v = composite();
    let mut solver = NewtonSolver::new(&v, settings()).unwrap();
    let targets = Targets::at(&v, 0.95);
    let start = solver.start_at(&v.mesh.vertices);
    let eq = solver.solve(start, targets).unwrap();
    assert_eq!(eq.kind(1e-10), EquilibriumKind::Ale);
    assert_eq!(eq.stabilization_energy, 0.0);
    assert!(eq.last.residual < 1e-10, "{:?}", eq.last);
    // The normal balance holds to round-off; what is left across the surface is the
    // fluid's discretization error (2.9e-2 on this coarse net, printed).
    assert!(eq.last.normal_residual < 1e-12, "{:?}", eq.last);
    eprintln!("tangential residual {:.2e}", eq.last.tangential_residual);
    assert!(eq.last.tangential_residual > 1e-3);
    // Quadratic convergence: the last steps square the residual (measured: 8.5e-4,
    // 9.7e-5, 1.4e-7, 2.6e-12; r_k+1/r_k² 134, 14, 140).
    let h: Vec<f64> = eq.history.iter().map(|i| i.residual).collect();
    let tail = &h[h.len() - 4..];
    eprintln!(
        "last residuals {tail:?}, r_k+1/r_k² {:?}",
        tail.windows(2)
            .map(|w| w[1] / (w[0] * w[0]))
            .collect::<Vec<_>>()
    );
    for w in tail.windows(2).skip(1) {
        assert!(
            w[1] < 1e3 * w[0] * w[0] || w[1] < 1e-12,
            "not quadratic: {tail:?}"
        );
    }
    // A restart from the stored state takes no step and keeps every bit.
    let again = solver
        .restart(eq.state.clone(), &eq.anchor, targets)
        .unwrap();
    assert_eq!(again.iterations(), 0);
    assert_eq!(again.state.x, eq.state.x);
    assert_eq!(
        again.energies.bending.to_bits(),
        eq.energies.bending.to_bits()
    );
}

/// J·d against the central difference of the residual F along a random d, at the
/// converged state (where the basis' own derivative, which the Jacobian leaves out,
/// multiplies a vanishing residual) and at a perturbed one for the physical rows.
#[test]
fn the_ale_jacobian_matches_central_differences() {
    let v = composite();
    let mut solver = NewtonSolver::new(&v, settings()).unwrap();
    let targets = Targets::at(&v, 0.95);
    let start = solver.start_at(&v.mesh.vertices);
    let eq = solver.solve(start, targets).unwrap();
    let fluid = v.fluid_vertices();
    let mut kkt = KktSystem::new(&v).unwrap();
    let mut ale = AleSystem::new(&v).unwrap();
    // The net's rigid forces μ at the equilibrium (the solve from it only finds μ).
    let (again, _) = ale
        .solve(
            &v,
            &mut kkt,
            eq.state.clone(),
            &targets,
            1e-10,
            20,
            0.05,
            &mut Vec::new(),
            &mut Timings::default(),
        )
        .unwrap();
    let mu = ale.rigid_forces();
    let moved = again
        .x
        .iter()
        .zip(&eq.state.x)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(moved < 1e-9, "the equilibrium moved by {moved:e}");
    for (label, shift) in [("converged", 0.0), ("perturbed", 1e-3)] {
        let x: Vec<Vector3<f64>> = eq
            .state
            .x
            .iter()
            .enumerate()
            .map(|(i, p)| {
                p + shift
                    * Vector3::new(
                        (i % 7) as f64 - 3.0,
                        (i % 5) as f64 - 2.0,
                        (i % 3) as f64 - 1.0,
                    )
            })
            .collect();
        let state = State {
            x: x.clone(),
            ..again.clone()
        };
        kkt.assemble(&state, &mut Timings::default());
        ale.fill(&v, &kkt, &state, &mu);
        let n = 3 * x.len();
        let d: Vec<f64> = (0..n)
            .map(|k| ((k * 2_654_435_761) % 1000) as f64 / 1000.0 - 0.5)
            .collect();
        let jd = ale.jacobian_times(&d);
        let eps = 1e-6;
        let mut at = |s: f64| {
            let xs = x
                .iter()
                .enumerate()
                .map(|(i, p)| p + s * eps * Vector3::new(d[3 * i], d[3 * i + 1], d[3 * i + 2]))
                .collect();
            let st = State {
                x: xs,
                ..state.clone()
            };
            kkt.assemble(&st, &mut Timings::default());
            ale.fill(&v, &kkt, &st, &mu).0
        };
        let (fp, fm) = (at(1.0), at(-1.0));
        let (mut physical, mut mesh) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
        for k in 0..n {
            let fd = (fp[k] - fm[k]) / (2.0 * eps);
            let row = if fluid[k / 3] && k % 3 != 0 {
                &mut mesh
            } else {
                &mut physical
            };
            row.0 = row.0.max((fd - jd[k]).abs());
            row.1 = row.1.max(fd.abs());
        }
        eprintln!(
            "{label}: physical {:.1e}, net {:.1e}",
            physical.0 / physical.1,
            mesh.0 / mesh.1
        );
        assert!(
            // Measured 7.7e-11 and 7.7e-11 (central differences, ε = 1e-6).
            physical.0 < 1e-9 * physical.1,
            "{label}: physical rows {physical:?}"
        );
        if shift == 0.0 {
            // Measured 1.1e-10; at the perturbed state 2.8e-3, the basis' own
            // derivative times the net's residual there.
            assert!(mesh.0 < 1e-9 * mesh.1, "{label}: net rows {mesh:?}");
        }
    }
}

#[test]
fn a_trace_refuses_ale_motion_by_name() {
    let mesh = scratch("ale-net.ply");
    write_mesh(
        &composite_net(&CompositeNetSpec::new(0.15, 24))
            .unwrap()
            .mesh,
        &mesh,
    )
    .unwrap();
    let out = vesicle(&[
        "trace",
        "--mesh",
        arg(&mesh),
        "--solid-fraction",
        "0.15",
        "--fluid-motion",
        "ale",
        "--vbar",
        "0.95",
        "--vbar-end",
        "0.9",
        "-o",
        arg(&scratch("ale-trace.h5")),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("fluid_motion") && err.contains("ale"), "{err}");
    let _ = std::fs::remove_file(&mesh);
}

/// On the level-3 icosphere (Φ = 0.15, t̄ = 1e-2, v̄ = 0.95) the minimizer's stable
/// roll is polished into an ale root, and a start whose fluid points were slid along
/// the surface ends at the same root: the solid pins the net's conformal freedom
/// (module doc of `vesicle::solve::ale`, "Only with a solid").
#[test]
fn the_level3_roll_is_one_ale_root_from_two_starts() {
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar: 1e-2,
        fluid_motion: FluidMotion::Ale,
        ..Parameters::default()
    };
    let v = Vesicle::new(&common::icosphere(3), p).unwrap();
    let targets = Targets::at(&v, 0.95);
    let solve = |x: &[Vector3<f64>]| {
        let mut solver = NewtonSolver::new(&v, NewtonSettings::default()).unwrap();
        let start = solver.start_at(x);
        solver.solve(start, targets).unwrap()
    };
    let eq = solve(&v.mesh.vertices);
    assert_eq!(eq.kind(1e-10), EquilibriumKind::Ale);
    assert_eq!(eq.stabilization_energy, 0.0);
    assert!(eq.last.residual < 1e-10, "{:?}", eq.last);
    // The stabilized levels stop at the axisymmetric saddle (Ē ≈ 1.122, n_neg 2);
    // the polish starts from the stable roll that the escape reaches.
    assert!(eq.physical_escapes >= 1 && eq.n_neg == 0, "{eq:?}");
    let energy = |e: &vesicle::solve::newton::Equilibrium| {
        v.reduced.energy(e.energies.bending + e.energies.strain)
    };
    assert!(energy(&eq) < 1.118, "Ē = {}", energy(&eq));
    // The second start: the root's fluid points twisted about the axis by 0.2 z rad
    // and pushed out by 2 %, the solid's left where they are.
    let fluid = v.fluid_vertices();
    let moved: Vec<Vector3<f64>> = eq
        .state
        .x
        .iter()
        .zip(&fluid)
        .map(|(p, &f)| {
            if !f {
                return *p;
            }
            let (s, c) = (0.2 * p.z).sin_cos();
            1.02 * Vector3::new(c * p.x - s * p.y, s * p.x + c * p.y, p.z)
        })
        .collect();
    let again = solve(&moved);
    assert_eq!(again.kind(1e-10), EquilibriumKind::Ale);
    let (e1, e2) = (energy(&eq), energy(&again));
    eprintln!(
        "Ē {e1} and {e2}: {:.1e}; γ {:.1e}, P {:.1e} apart",
        (e1 - e2).abs() / e1,
        (eq.state.tension - again.state.tension).abs(),
        (eq.state.pressure - again.state.pressure).abs()
    );
    assert!((e1 - e2).abs() < 1e-9 * e1, "Ē {e1} against {e2}");
    assert!((eq.state.pressure - again.state.pressure).abs() < 1e-8 * eq.state.pressure.abs());
}

#[test]
fn a_fluid_vesicle_refuses_ale_motion_by_name() {
    let args = "solve --mesh meshes/icosphere-3.off --init prolate --vbar 0.8 --fluid-motion ale";
    fails_with(
        &args.split(' ').collect::<Vec<_>>(),
        &["fluid_motion", "ale", "radial"],
    );
}
