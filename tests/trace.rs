//! `vesicle trace`: pseudo-arclength continuation of the fluid prolate branch in v̄,
//! checked against direct solves and its run file; and its refusals of bad input.

mod common;

use common::cli::{arg, fails_with, json, level2_mesh, number, remove_run, scratch, switch_branch};
use vesicle::io::run_file::RunFile;

#[test]
fn prolate_trace_from_097_to_085_agrees_with_direct_solves() {
    let mesh = level2_mesh("trace-ico2.off");
    let run = scratch("trace-prolate.h5");
    let summary = json(&[
        "trace",
        "--mesh",
        arg(&mesh),
        "--init",
        "prolate",
        "--vbar",
        "0.97",
        "--vbar-end",
        "0.85",
        "--ds",
        "0.05",
        "--ds-max",
        "0.1",
        "--out",
        arg(&run),
        "--json",
    ]);
    let accepted = number(&summary, "accepted_steps") as usize;
    assert!(accepted >= 3, "{summary}");
    assert_eq!(number(&summary, "states") as usize, accepted + 1);
    assert_eq!(summary["folds"].as_array().unwrap().len(), 0, "{summary}");
    // Branch points are detected on the physical count, which does not change on this
    // stable branch (the stabilized KKT count crosses at tangential modes of the
    // weakly stabilized fluid, θ = 1e-4, and must not be reported).
    assert_eq!(
        summary["branch_points"].as_array().unwrap().len(),
        0,
        "{summary}"
    );
    assert!(number(&summary, "wall_s") > 0.0);

    let file = RunFile::open(&run).unwrap();
    assert_eq!(file.n_states(), accepted + 1, "one state per accepted step");
    let vbar = file.branch_column("vbar").unwrap();
    let energy = file.branch_column("energy").unwrap();
    for name in ["tension", "pressure", "n_neg", "residual"] {
        assert_eq!(
            file.branch_column(name).unwrap().len(),
            vbar.len(),
            "{name}"
        );
    }
    for r in file.branch_column("residual").unwrap() {
        assert!(r < 1e-9, "every accepted state is converged: residual {r}");
    }
    // No fold on this branch: v̄ (of the state's volume) decreases monotonically from
    // the start to the end, on which the last step lands (the volume constraint holds
    // to the corrector's tolerance).
    assert!((vbar[0] - 0.97).abs() < 1e-9, "{vbar:?}");
    assert!(vbar.windows(2).all(|w| w[1] < w[0]), "{vbar:?}");
    assert!((vbar.last().unwrap() - 0.85).abs() < 1e-9, "{vbar:?}");
    // The prolate is stable here.
    assert!(file
        .branch_column("n_neg")
        .unwrap()
        .iter()
        .all(|&n| n == 0.0));

    // Energies at a few v̄ against `vesicle solve` at the same v̄ (the same branch,
    // anchored differently: measured 8e-7 .. 1.2e-6 relative at level 2).
    let mut worst: f64 = 0.0;
    // (Not at the last v̄ ≈ 0.84: the direct solve from the prolate start fails its
    // θ = 1e-4 level there and stops at θ = 1e-2, 2.5e-5 away.)
    for k in [1, 2, vbar.len() / 2] {
        let vbar_k = format!("{}", vbar[k]);
        let direct = json(&[
            "solve",
            "--mesh",
            arg(&mesh),
            "--init",
            "prolate",
            "--vbar",
            &vbar_k,
            "--json",
        ]);
        let e = number(&direct, "energy");
        let relative = (energy[k] - e).abs() / e.abs();
        eprintln!(
            "v̄ = {}: traced Ē = {}, direct Ē = {e}, relative {relative:.2e}",
            vbar[k], energy[k]
        );
        worst = worst.max(relative);
    }
    assert!(worst < 5e-6, "traced vs direct energies: {worst:e}");
    remove_run(&run);
}

#[test]
fn trace_refuses_bad_input() {
    let mesh = level2_mesh("trace-bad-ico2.off");
    let run = scratch("trace-bad.h5");
    let base = [
        "trace",
        "--mesh",
        arg(&mesh),
        "--vbar",
        "0.97",
        "--out",
        arg(&run),
    ];
    let with = |extra: &[&'static str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a
    };
    fails_with(
        &with(&["--vbar-end", "0.9", "--ds", "0.01", "--ds-min", "0.1"]),
        &["continuation.ds", "ds_min ≤ ds ≤ ds_max"],
    );
    fails_with(&with(&["--vbar-end", "1.5"]), &["vbar_end", "(0, 1]"]);
    fails_with(&with(&["--vbar-end", "0"]), &["vbar_end", "(0, 1]"]);
    fails_with(&with(&[]), &["vbar_end", "--steps"]);
    let missing = scratch("no-such-dir").join("run.h5");
    fails_with(
        &[
            "trace",
            "--mesh",
            arg(&mesh),
            "--vbar",
            "0.97",
            "--vbar-end",
            "0.9",
            "--out",
            arg(&missing),
        ],
        &["out", "existing directory"],
    );
    assert!(!run.exists(), "nothing is written on bad input");
}

/// The fluid oblate is unstable near the sphere (an m = 2 pair, n_neg = 2) and stable
/// below v̄ ≈ 0.75: the trace locates that branch point on the physical count, stores
/// it with its null vectors, and `--branch-point` leaves it onto the new
/// (non-axisymmetric) branch, which starts at the oblate's energy.
#[test]
fn oblate_branch_point_is_located_stored_and_switched() {
    let mesh = level2_mesh("trace-oblate-ico2.off");
    let run = scratch("trace-oblate.h5");
    let summary = json(&[
        "trace",
        "--mesh",
        arg(&mesh),
        "--init",
        "oblate",
        "--stationary",
        "--vbar",
        "0.95",
        "--vbar-end",
        "0.7",
        "--eigenvalues",
        "3",
        "--out",
        arg(&run),
        "--json",
    ]);
    let points = summary["branch_points"].as_array().unwrap();
    assert_eq!(points.len(), 1, "{summary}");
    let p = &points[0];
    // Measured on level 2 (`cargo test --release --test trace oblate -- --nocapture`,
    // a temporary print of the summary): v̄ = 0.7536029674 located to ±4.5e-10, a
    // double eigenvalue −1.0056e-6 (the icosphere's 5-fold axis keeps the m = 2 pair
    // double: split by 1.6e-13). The location is on the physical spectrum, so it moves
    // only with the states' convergence (1e-10): pinned to 1e-8.
    let vbar_bp = number(p, "vbar");
    assert!((vbar_bp - 0.753_602_967_4).abs() < 1e-8, "{p}");
    assert_eq!(
        (p["n_neg_before"].as_u64(), p["n_neg_after"].as_u64()),
        (Some(2), Some(0))
    );
    assert!(
        p["located"].as_bool().unwrap() && number(p, "vbar_error") < 3e-9,
        "{p}"
    );
    let nulls = p["null_eigenvalues"].as_array().unwrap();
    assert_eq!(nulls.len(), 2, "{p}");
    let nulls: Vec<f64> = nulls.iter().map(|l| l.as_f64().unwrap()).collect();
    assert!(nulls.iter().all(|l| l.abs() < 1e-5), "{p}");
    assert!((nulls[0] - nulls[1]).abs() < 1e-12, "{p}");

    let file = RunFile::open(&run).unwrap();
    assert_eq!(file.n_special_points(), 1);
    let record = file.special_point(0).unwrap();
    assert_eq!(record.scalars.vbar, vbar_bp);
    let n_neg = file.branch_column("n_neg").unwrap();
    let vbar = file.branch_column("vbar").unwrap();
    let k = record.scalars.state_before;
    assert!(vbar[k] > vbar_bp && vbar[k + 1] < vbar_bp, "{vbar:?}");
    assert_eq!((n_neg[k], n_neg[k + 1]), (2.0, 0.0));
    // The stored lowest eigenvalues (--eigenvalues 3) agree with the counts.
    for (state, negative) in [(k, 2), (k + 1, 0)] {
        let lambda = file.field(state, "eigenvalues").unwrap().data;
        assert_eq!(lambda.len(), 3);
        assert!(lambda.windows(2).all(|w| w[0] <= w[1]), "{lambda:?}");
        assert_eq!(
            lambda.iter().filter(|&&l| l < -1e-6).count(),
            negative,
            "{lambda:?}"
        );
    }
    assert_eq!(record.null_vectors.len(), 2);
    assert_eq!(record.null_vectors[0].len(), 3 * record.state.x.len() + 2);
    let table = file.special_points().unwrap().unwrap();
    assert!(table.iter().all(|c| c.values.len() == 1));
    drop(file);

    let branch = scratch("trace-oblate-switched.h5");
    let switched = switch_branch(&[], (&run, &branch), ("6", "0.02"), &[]);
    assert_eq!(
        number(&switched, "accepted_steps") as usize,
        6,
        "{switched}"
    );
    let file = RunFile::open(&branch).unwrap();
    let energy = file.branch_column("energy").unwrap();
    let vbar_new = file.branch_column("vbar").unwrap();
    // Its first state lies next to the branch point (within the offset of the
    // stabilized problem's singular point, ~4e-3 on level 2), at the oblate's
    // energy there (dĒ/dv̄ = P̄/6), and the branch leaves the axisymmetric shape.
    let first = file.state(0).unwrap();
    assert!((vbar_new[0] - vbar_bp).abs() < 1e-2, "{vbar_new:?}");
    let slope = record.scalars.pressure / 6.0;
    let oblate_there = record.scalars.energy + slope * (vbar_new[0] - vbar_bp);
    // Measured as above: 3.7e-3 from the branch point, 7.3e-6 off the oblate's
    // tangent line there (7x).
    assert!(
        (energy[0] - oblate_there).abs() < 5e-5,
        "Ē = {} vs oblate {oblate_there}",
        energy[0]
    );
    let last = file.state(file.n_states() - 1).unwrap();
    let departure = last
        .state
        .x
        .iter()
        .zip(&record.state.x)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    assert!(departure > 1e-3, "the new branch moved {departure}");
    assert!(first.scalars.residual < 1e-9);
    for f in [&run, &branch] {
        remove_run(f);
    }
}

/// A trace stopped early (`--steps`) and resumed with `--resume` continues from its
/// last state, appends, and ends where an uninterrupted trace ends.
#[test]
fn trace_resumes_from_its_last_state() {
    let mesh = level2_mesh("trace-resume-ico2.off");
    let run = scratch("trace-resume.h5");
    let common = [
        "trace",
        "--mesh",
        arg(&mesh),
        "--init",
        "prolate",
        "--vbar",
        "0.95",
        "--vbar-end",
        "0.88",
        "--ds",
        "0.05",
        "--out",
        arg(&run),
        "--json",
    ];
    let mut first: Vec<&str> = common.to_vec();
    first.extend(["--steps", "1"]);
    let part = json(&first);
    assert_eq!(number(&part, "states") as usize, 2, "{part}");
    let resumed = json(&[
        "trace",
        "--resume",
        "--vbar-end",
        "0.88",
        "--ds",
        "0.05",
        "--out",
        arg(&run),
        "--json",
    ]);
    assert_eq!(resumed["resumed"], true, "{resumed}");
    let file = RunFile::open(&run).unwrap();
    assert!(file.is_complete());
    let vbar = file.branch_column("vbar").unwrap();
    assert_eq!(vbar.len(), number(&resumed, "states") as usize);
    assert!(vbar.len() > 2, "{vbar:?}");
    assert!(vbar.windows(2).all(|w| w[1] < w[0]), "{vbar:?}");
    assert!((vbar.last().unwrap() - 0.88).abs() < 1e-9, "{vbar:?}");
    // The resumed states lie on the same branch: against a solve at the last v̄
    // warm-started from the state before it.
    let k = vbar.len() - 1;
    let previous = format!("{}:{}", arg(&run), k - 1);
    let direct = json(&[
        "solve",
        "--init",
        &previous,
        "--vbar",
        &format!("{}", vbar[k]),
        "--json",
    ]);
    let e = file.branch_column("energy").unwrap()[k];
    let rel = (e - number(&direct, "energy")).abs() / e;
    assert!(rel < 5e-6, "resumed Ē {e} vs direct: {rel:e}");
    // --resume of a run with --from is refused.
    fails_with(
        &[
            "trace",
            "--resume",
            "--from",
            arg(&run),
            "--vbar-end",
            "0.8",
            "--out",
            arg(&run),
        ],
        &["resume"],
    );
    remove_run(&run);
}
