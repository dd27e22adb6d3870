//! `vesicle trace --parameter`: continuation in a material parameter at fixed v̄. The
//! problem's G_λ against a finite difference of its residual; traces in ln t̄ of a
//! composite (cut short and resumed) and in c̄0 of a fluid (and off its branch point)
//! through the command line and their run files; and the refusals of bad input.

mod common;

use common::cli::{
    arg, fails_with, json, json_with, level2_mesh, number, remove_run, scratch, switch_branch,
};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;
use vesicle::io::run_file::{xdmf_path, RunFile};
use vesicle::model::{MembraneQuadrature, Parameter, Parameters, Vesicle};
use vesicle::numerics::continuation::ContinuationProblem;
use vesicle::solve::newton::{Anchor, NewtonSettings, NewtonSolver};
use vesicle::solve::trace::{Continued, VesicleProblem};

/// ‖a − b‖ / ‖b‖.
fn relative(a: &[f64], b: &[f64]) -> f64 {
    let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let n: f64 = b.iter().map(|y| y * y).sum();
    (d / n).sqrt()
}

/// G_λ of every material parameter (linear and, for t̄ and β, logarithmic) against
/// the central difference (G(λ + h) − G(λ − h))/2h of the full residual, which runs
/// through the solver's own evaluation (stabilized force and constraints), at a
/// perturbed composite that is no equilibrium. t̄'s G_λ is exact, β's and c̄0's a
/// difference exact up to rounding, ν's and ln β's O(h²) (module doc of
/// vesicle::solve::trace): all agree to far better than 1e-6.
#[test]
fn parameter_derivative_matches_a_finite_difference_of_the_residual() {
    parameter_derivatives(MembraneQuadrature::Full, &Parameter::ALL);
    // The vertex rule's share of the main rule depends on t̄: its t̄ derivative is a
    // difference of its own.
    parameter_derivatives(MembraneQuadrature::Vertex, &[Parameter::Tbar]);
}

fn parameter_derivatives(membrane_quadrature: MembraneQuadrature, parameters: &[Parameter]) {
    let p = Parameters {
        solid_fraction: Some(0.15),
        tbar: 5e-2,
        beta: 2.0,
        poisson: 0.3,
        spontaneous_curvature: 0.7,
        membrane_quadrature,
        ..Parameters::default()
    };
    let vesicle = Vesicle::new(&common::icosphere(2), p).unwrap();
    let mut solver = NewtonSolver::new(&vesicle, NewtonSettings::default()).unwrap();
    let x = common::displaced(&vesicle.mesh.vertices, 0.02, 7);
    let state = solver.start_at(&x);
    let anchor = Anchor {
        x: vesicle.mesh.vertices.clone(),
        theta: 1e-2,
        mean_diagonal: 1.0,
    };
    let mut u: Vec<f64> = state.x.iter().flat_map(|q| [q.x, q.y, q.z]).collect();
    u.extend([state.tension, state.pressure]);
    let n = u.len();
    for (parameter, log) in [
        (Parameter::Tbar, false),
        (Parameter::Tbar, true),
        (Parameter::Beta, false),
        (Parameter::Beta, true),
        (Parameter::Poisson, false),
        (Parameter::SpontaneousCurvature, false),
    ]
    .into_iter()
    .filter(|(parameter, _)| parameters.contains(parameter))
    {
        let continued = Continued::new(parameter, log, 0.9).unwrap();
        let lambda = continued.lambda(parameter.of(&p).unwrap());
        let mut problem = VesicleProblem::at(&mut solver, continued, &anchor);
        let mut exact = vec![0.0; n];
        problem
            .d_residual_d_parameter(&u, lambda, &mut exact)
            .unwrap();
        // The differences moved the parameter: it is back at the point asked about.
        let value = continued.value(lambda);
        assert!((parameter.of(&vesicle.parameters()).unwrap() - value).abs() <= 1e-15 * value);
        let h = 1e-5 * lambda.abs().max(1.0);
        let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
        problem.residual(&u, lambda + h, &mut plus).unwrap();
        problem.residual(&u, lambda - h, &mut minus).unwrap();
        let difference: Vec<f64> = plus
            .iter()
            .zip(&minus)
            .map(|(a, b)| (a - b) / (2.0 * h))
            .collect();
        let error = relative(&exact, &difference);
        eprintln!(
            "{membrane_quadrature} membrane, {}{}: ‖G_λ‖ = {:.3e}, relative difference {error:.2e}",
            if log { "ln " } else { "" },
            parameter.name(),
            exact.iter().map(|g| g * g).sum::<f64>().sqrt()
        );
        assert!(exact.iter().any(|&g| g != 0.0), "{parameter:?}");
        assert!(error < 1e-6, "{parameter:?} log {log}: {error:e}");
        // v̄ is held: the constraint rows do not move with a material parameter.
        assert_eq!(exact[n - 2..], [0.0, 0.0]);
        assert!(difference[n - 2..].iter().all(|d| d.abs() < 1e-9));
    }
}

/// The ln t̄ trace of the composite below, from its start at t̄ = 1e-1 to `end`.
fn tbar_trace_args<'a>(mesh: &'a Path, run: &'a Path, end: &'a str) -> Vec<&'a str> {
    vec![
        "trace",
        "--mesh",
        arg(mesh),
        "--solid-fraction",
        "0.15",
        "--tbar",
        "1e-1",
        "--vbar",
        "0.95",
        "--parameter",
        "tbar",
        "--log",
        "--end",
        end,
        "--fixed-anchor",
        "--ds",
        "0.5",
        "--ds-max",
        "1",
        "--out",
        arg(run),
        "--json",
    ]
}

/// The composite Φ = 0.15 at v̄ = 0.95 traced down one decade in t̄, in ln t̄, on the
/// level-2 net: the trace reaches 1e-2 from 1e-1, holds v̄, writes t̄ as a column
/// (logarithmic recorded), and the corrector stays within the measured iterations per
/// step. (Below t̄ ≈ 3e-3 the steps shrink to ds ~ 1e-2: 1e-2 → 1e-3 takes 135 steps
/// on this net, validation/THIN.md, too long for a test.) The same trace stopped at
/// t̄ = 3e-2 and resumed to 1e-2 ends in the same state.
#[test]
fn composite_traced_down_a_decade_in_log_tbar_and_resumed() {
    let mesh = level2_mesh("param-tbar-ico2.off");
    let run = scratch("param-tbar.h5");
    let summary = json(&tbar_trace_args(&mesh, &run, "1e-2"));
    eprintln!("{summary}");
    assert_eq!(summary["parameter"], "tbar");
    assert_eq!(summary["logarithmic"], true);
    let iterations: Vec<u64> = summary["newton_iterations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i.as_u64().unwrap())
        .collect();
    eprintln!("corrector iterations per step: {iterations:?}");
    assert!(!iterations.is_empty());
    assert!(
        iterations.iter().all(|&i| i <= MAX_TBAR_ITERATIONS),
        "{iterations:?}"
    );
    // The last step lands on the end: t̄ = exp(ln 1e-2), within two ulps of 1e-2.
    let landed = number(&summary, "parameter_last");
    assert!((landed - 1e-2).abs() <= 1e-15 * 1e-2, "{summary}");

    let file = RunFile::open(&run).unwrap();
    assert_eq!(file.continued().unwrap(), (Parameter::Tbar, true));
    let tbar = file.branch_column("tbar").unwrap();
    let vbar = file.branch_column("vbar").unwrap();
    assert_eq!(tbar.len(), file.n_states());
    assert!((tbar[0] - 1e-1).abs() < 1e-15, "{tbar:?}");
    assert!(tbar.windows(2).all(|w| w[1] < w[0]), "{tbar:?}");
    for v in &vbar {
        assert!((v - 0.95).abs() < 1e-8, "v̄ held: {vbar:?}");
    }
    for r in file.branch_column("residual").unwrap() {
        assert!(r < 1e-9, "converged states: {r}");
    }
    // Each state keeps the round-off floor its corrector accepted it against: ε‖|K||x|‖,
    // positive and far below the tolerance on this thick solid.
    let floor = file.branch_column("residual_floor").unwrap();
    eprintln!(
        "residual floors {:.1e} … {:.1e}",
        floor[0],
        floor[floor.len() - 1]
    );
    assert!(floor.iter().all(|f| *f > 0.0 && *f < 1e-9), "{floor:?}");
    // γ̃ = t̄²γ̄/(βΦ) is computed with each state's own t̄.
    let tension = file.branch_column("tension").unwrap();
    let strain_tension = file.branch_column("strain_tension").unwrap();
    for k in 0..tbar.len() {
        let expected = tbar[k].powi(2) * tension[k] / 0.15;
        assert!(
            (strain_tension[k] - expected).abs() <= 1e-12 * expected.abs(),
            "state {k}"
        );
    }
    // A restart from the last state rebuilds the vesicle at its own t̄: it is its own
    // solution again (0 iterations).
    let last = file.n_states() - 1;
    drop(file);
    let restart = json(&[
        "solve",
        "--init",
        &format!("{}:{last}", arg(&run)),
        "--vbar",
        "0.95",
        "--json",
    ]);
    assert_eq!(number(&restart, "iterations"), 0.0, "{restart}");
    assert_eq!(
        number(&restart["parameters"], "tbar"),
        tbar[last],
        "{restart}"
    );

    assert_eq!(tbar[last], landed);
    // Cut short after the steps that reach t̄ < 3e-2 (a trace ended by --steps does
    // not land), it has the uninterrupted trace's first states.
    let cut = scratch("param-tbar-cut.h5");
    let k = tbar.iter().position(|&t| t < 3e-2).unwrap();
    assert!(k >= 2 && k + 2 <= last, "{tbar:?}");
    let steps = k.to_string();
    let mut cut_args = tbar_trace_args(&mesh, &cut, "1e-2");
    cut_args.extend(["--steps", &steps]);
    let part = json(&cut_args);
    assert_eq!(number(&part, "states") as usize - 1, k, "{part}");
    assert_eq!(number(&part, "parameter_last"), tbar[k], "{part}");
    // Resumed with the step length the uninterrupted trace had there (its arclength
    // column), it takes the same steps: a resume restarts at --ds.
    let file = RunFile::open(&run).unwrap();
    let arclength = file.branch_column("arclength").unwrap();
    let energy = file.branch_column("energy").unwrap();
    drop(file);
    let ds = format!("{}", arclength[k + 1] - arclength[k]);
    let resumed = json(&[
        "trace",
        "--resume",
        "--parameter",
        "tbar",
        "--log",
        "--end",
        "1e-2",
        "--fixed-anchor",
        "--ds",
        &ds,
        "--ds-max",
        "1",
        "--out",
        arg(&cut),
        "--json",
    ]);
    eprintln!("{resumed}");
    assert_eq!(resumed["resumed"], true, "{resumed}");
    assert_eq!(number(&resumed, "parameter_first"), tbar[k], "{resumed}");
    let file = RunFile::open(&cut).unwrap();
    assert!(file.is_complete());
    assert_eq!(file.continued().unwrap(), (Parameter::Tbar, true));
    // One table on: every state once, t̄ and the arclength monotone across the resume.
    let tbar_resumed = file.branch_column("tbar").unwrap();
    let arclength_resumed = file.branch_column("arclength").unwrap();
    assert_eq!(tbar_resumed.len(), file.n_states());
    assert_eq!(tbar_resumed.len(), tbar.len(), "{tbar_resumed:?}");
    assert!(
        tbar_resumed.windows(2).all(|w| w[1] < w[0]),
        "{tbar_resumed:?}"
    );
    assert!(arclength_resumed.windows(2).all(|w| w[1] > w[0]));
    // The same states as the uninterrupted trace's, to rounding: measured at most
    // 1.8e-15 (t̄) and 2.0e-15 (Ē) relative (the resumed steps' states; the states
    // before the cut are bitwise the same), by a temporary print of the worst of
    // these differences under `cargo test --release --test trace_parameter`.
    let energy_resumed = file.branch_column("energy").unwrap();
    let worst = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| ((x - y) / y).abs())
            .fold(0.0, f64::max)
    };
    let (tbar_error, energy_error) = (worst(&tbar_resumed, &tbar), worst(&energy_resumed, &energy));
    eprintln!("resumed vs uninterrupted: t̄ {tbar_error:.1e}, Ē {energy_error:.1e}");
    assert!(
        tbar_error < 2e-14 && energy_error < 2e-14,
        "{tbar_error:e} {energy_error:e}"
    );
    drop(file);
    remove_run(&run);
    remove_run(&cut);
}

/// The most corrector iterations of one step of the t̄ trace above, with one to spare
/// (measured: 4, 4, 3, 4, 3, 4, 3, 4, 4, 4, 4 over its 11 steps).
const MAX_TBAR_ITERATIONS: u64 = 5;

/// A fluid prolate at v̄ = 0.9 traced in c̄0 from 0 to 1.5: c̄0 is a column, v̄ is
/// held, the energy grows with c̄0 > 0 (the outward normal: a convex shape prefers
/// c0 < 0), and the prolate loses its stability at a branch point located in c̄0
/// (n_neg 0 → 2), whose row records c̄0 and its error. `--branch-point` leaves it in
/// c̄0 onto the branch of shapes with an elliptic cross-section.
#[test]
fn fluid_prolate_traced_in_spontaneous_curvature_to_a_branch_point_and_switched() {
    let mesh = level2_mesh("param-c0-ico2.off");
    let run = scratch("param-c0.h5");
    // One thread, and a measured fragility: the branch point is a degenerate pair
    // (n_neg 0 → 2) whose location converges or not with the last bit of the area
    // target (it failed when the target was rayon's reduction on two threads, and with
    // an element-order sum: error 5.4e-8, `located` false; it passes with the pairwise
    // sum the target now uses, on any thread count).
    let summary = json_with(
        &[("RAYON_NUM_THREADS", "1")],
        &[
            "trace",
            "--mesh",
            arg(&mesh),
            "--init",
            "prolate",
            "--vbar",
            "0.9",
            "--parameter",
            "spontaneous-curvature",
            "--end",
            "1.5",
            "--ds",
            "0.2",
            "--ds-max",
            "0.5",
            "--out",
            arg(&run),
            "--json",
        ],
    );
    eprintln!("{summary}");
    let file = RunFile::open(&run).unwrap();
    assert_eq!(
        file.continued().unwrap(),
        (Parameter::SpontaneousCurvature, false)
    );
    let c0 = file.branch_column("spontaneous_curvature").unwrap();
    let energy = file.branch_column("energy").unwrap();
    assert!(c0[0] == 0.0 && *c0.last().unwrap() >= 1.5, "{c0:?}");
    assert!(c0.windows(2).all(|w| w[1] > w[0]), "{c0:?}");
    assert!(energy.windows(2).all(|w| w[1] > w[0]), "{energy:?}");
    for v in file.branch_column("vbar").unwrap() {
        assert!((v - 0.9).abs() < 1e-8);
    }
    // Measured on level 2: c̄0 = 1.14795310 located to ±4.5e-10, crossing eigenvalue
    // −1.0e-6 (a pair, n_neg 0 → 2). Pinned to 1e-6.
    let points = summary["branch_points"].as_array().unwrap();
    assert_eq!(points.len(), 1, "{summary}");
    let p = &points[0];
    let value = number(&p["parameter"], "value");
    assert!((value - 1.147_953_10).abs() < 1e-6, "{p}");
    assert!(number(&p["parameter"], "error") < 1e-8, "{p}");
    assert_eq!(number(p, "vbar"), 0.9);
    assert_eq!(number(p, "vbar_error"), 0.0);
    assert_eq!(
        (p["n_neg_before"].as_u64(), p["n_neg_after"].as_u64()),
        (Some(0), Some(2))
    );
    let record = file.special_point(0).unwrap();
    let stored = record.scalars.parameter.unwrap();
    assert_eq!(stored.parameter, Parameter::SpontaneousCurvature);
    assert_eq!(stored.value, value);
    // Its energy is measured at its own c̄0, between its neighbours'.
    let k = record.scalars.state_before;
    assert!(energy[k] < record.scalars.energy && record.scalars.energy < energy[k + 1]);
    // The prolate is axisymmetric along the whole trace: measured ≤ 4.7e-14 on the
    // arclength-corrected states, 1.1e-12 on the last one, landed on c̄0 = 1.5 by a
    // fixed-c̄0 correction past the branch point (the unstable pair amplifies
    // round-off there).
    let last = file.n_states() - 1;
    for k in 0..=last {
        let a = transverse_asymmetry(&file.state(k).unwrap().state.x);
        let bound = if k == last { 1e-11 } else { 5e-13 };
        assert!(a < bound, "state {k} of {last}: {a:e}");
    }
    drop(file);

    // Leaving the branch point in c̄0: the new run starts at the point's c̄0 (its
    // recipe holds it), and its shapes lose the axisymmetry.
    let branch = scratch("param-c0-switched.h5");
    let switched = switch_branch(
        &[("RAYON_NUM_THREADS", "1")],
        (&run, &branch),
        ("6", "0.02"),
        &["--parameter", "spontaneous-curvature"],
    );
    eprintln!("{switched}");
    assert_eq!(number(&switched, "accepted_steps"), 6.0, "{switched}");
    let file = RunFile::open(&branch).unwrap();
    assert_eq!(
        file.continued().unwrap(),
        (Parameter::SpontaneousCurvature, false)
    );
    assert_eq!(file.parameters().spontaneous_curvature, value);
    let c0 = file.branch_column("spontaneous_curvature").unwrap();
    // Measured: the first state at c̄0 = 1.13926064, 8.7e-3 below the point (the
    // offset of the stabilized problem's singular point, as in v̄: tests/trace.rs),
    // and the new branch bends back to lower c̄0 (1.13734691 after 6 steps). Leaving
    // from λ = v̄ = 0.9 would start 0.25 away.
    assert!((c0[0] - value).abs() < 3e-2, "{c0:?}");
    assert!(c0.windows(2).all(|w| w[1] < w[0]), "{c0:?}");
    // Measured: 3.80e-3 at the first state, growing to 1.02e-2 after 6 steps.
    let asymmetry: Vec<f64> = (0..file.n_states())
        .map(|k| transverse_asymmetry(&file.state(k).unwrap().state.x))
        .collect();
    eprintln!("transverse asymmetry along the new branch: {asymmetry:?}");
    assert!(asymmetry[0] > 1e-3, "{asymmetry:?}");
    assert!(asymmetry.windows(2).all(|w| w[1] > w[0]), "{asymmetry:?}");
    for r in file.branch_column("residual").unwrap() {
        assert!(r < 1e-9, "converged states: {r}");
    }
    drop(file);
    remove_run(&run);
    remove_run(&branch);
}

/// (g₂ − g₁)/g₃ of the control net's gyration tensor (eigenvalues g₁ ≤ g₂ ≤ g₃): 0
/// for a shape symmetric about its long axis (to rounding on the icosphere, whose
/// second moments are isotropic), the ellipticity of its cross-section otherwise.
fn transverse_asymmetry(x: &[Vector3<f64>]) -> f64 {
    let n = x.len() as f64;
    let centre = x.iter().sum::<Vector3<f64>>() / n;
    let gyration = x
        .iter()
        .map(|p| (p - centre) * (p - centre).transpose())
        .sum::<Matrix3<f64>>()
        / n;
    let mut g: Vec<f64> = gyration.symmetric_eigenvalues().iter().copied().collect();
    g.sort_by(f64::total_cmp);
    (g[1] - g[0]) / g[2]
}

#[test]
fn parameter_trace_refuses_bad_input() {
    let mesh = level2_mesh("param-bad-ico2.off");
    let run = scratch("param-bad.h5");
    let composite = [
        "trace",
        "--mesh",
        arg(&mesh),
        "--solid-fraction",
        "0.15",
        "--vbar",
        "0.95",
        "--out",
        arg(&run),
    ];
    let with = |extra: &[&'static str]| {
        let mut a: Vec<&str> = composite.to_vec();
        a.extend_from_slice(extra);
        a
    };
    fails_with(
        &with(&["--parameter", "thickness", "--end", "1e-3"]),
        &["parameter", "thickness", "tbar, beta, nu"],
    );
    fails_with(
        &with(&["--parameter", "nu", "--log", "--end", "0.4"]),
        &["log", "only for tbar and beta"],
    );
    fails_with(
        &with(&[
            "--parameter",
            "spontaneous-curvature",
            "--log",
            "--end",
            "1",
        ]),
        &["log", "only for tbar and beta"],
    );
    fails_with(
        &with(&["--parameter", "tbar", "--log", "--end", "-0.001"]),
        &["end (tbar)", "(0, 10]"],
    );
    fails_with(
        &with(&["--parameter", "tbar", "--end", "20"]),
        &["end (tbar)", "(0, 10]"],
    );
    fails_with(
        &with(&["--parameter", "beta", "--log", "--end", "2e4"]),
        &["end (beta)", "(0, 1e4)"],
    );
    fails_with(
        &with(&["--parameter", "nu", "--end", "1"]),
        &["end (nu)", "(-1, 1)"],
    );
    fails_with(
        &with(&["--parameter", "tbar", "--vbar-end", "0.9"]),
        &["vbar_end", "--end"],
    );
    fails_with(&with(&["--parameter", "tbar"]), &["end", "--steps"]);
    // A pure fluid has no t̄.
    fails_with(
        &[
            "trace",
            "--mesh",
            arg(&mesh),
            "--vbar",
            "0.95",
            "--parameter",
            "tbar",
            "--end",
            "1e-3",
            "--out",
            arg(&run),
        ],
        &["parameter", "pure fluid"],
    );
    assert!(!run.exists(), "nothing is written on bad input");

    // A trace in ln t̄ is resumed, or left at a point, only in ln t̄: the others are
    // refused naming the /branch attribute, and the run file is left as it was.
    let traced = scratch("param-bad-traced.h5");
    let mut one_step = with(&["--tbar", "1e-1", "--parameter", "tbar", "--log"]);
    one_step.extend(["--steps", "1", "--fixed-anchor", "--json"]);
    *one_step.iter_mut().find(|a| **a == arg(&run)).unwrap() = arg(&traced);
    json(&one_step);
    let files = || {
        [traced.clone(), xdmf_path(&traced)]
            .map(|f| std::fs::read(f).expect("the run and its sidecar"))
    };
    let before = files();
    let resume = |extra: &[&str], needles: &[&str]| {
        let mut a = vec!["trace", "--resume", "--out", arg(&traced)];
        a.extend_from_slice(extra);
        fails_with(&a, needles);
    };
    let parameter = "parameter (/branch continuation_parameter)";
    let log = "log (/branch continuation_logarithmic)";
    resume(
        &["--vbar-end", "0.9"],
        &[parameter, "tbar", "--parameter vbar"],
    );
    resume(
        &["--parameter", "beta", "--log", "--end", "1"],
        &[parameter, "tbar", "--parameter beta"],
    );
    resume(
        &["--parameter", "tbar", "--end", "1e-2"],
        &[log, "ln tbar", "no --log"],
    );
    let other = scratch("param-bad-switched.h5");
    fails_with(
        &[
            "trace",
            "--from",
            arg(&traced),
            "--branch-point",
            "0",
            "--steps",
            "1",
            "--out",
            arg(&other),
        ],
        &[parameter, "tbar", "--parameter vbar"],
    );
    assert!(before == files(), "the run file is untouched");
    assert!(!other.exists(), "nothing is written on bad input");
    remove_run(&traced);
}
