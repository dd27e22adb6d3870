//! `vesicle compare`: the energy crossing of the prolate and oblate fluid branches,
//! traced at level 2, checked against the stored states; and its answers to bad input.

mod common;

use common::cli::{
    arg, fails_with, json, number, remove_run, scratch, stdout, vesicle, write_icosphere,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use vesicle::io::run_file::{RunFile, RunWriter};

/// Traces a fluid branch from v̄ = 0.75 down to `vbar_end` at level 2.
fn trace(mesh: &Path, init: &str, vbar_end: &str, name: &str) -> PathBuf {
    let run = scratch(name);
    json(&[
        "trace",
        "--mesh",
        arg(mesh),
        "--init",
        init,
        "--vbar",
        "0.75",
        "--vbar-end",
        vbar_end,
        "--ds",
        "0.05",
        "--ds-max",
        "0.1",
        "--out",
        arg(&run),
        "--json",
    ]);
    run
}

/// A fluid run of `vesicle solve` at the given v̄ list (one state each).
fn solve(mesh: &Path, vbar: &str, extra: &[&str], name: &str) -> PathBuf {
    let run = scratch(name);
    let mut args = vec![
        "solve",
        "--mesh",
        arg(mesh),
        "--vbar",
        vbar,
        "-o",
        arg(&run),
    ];
    args.extend_from_slice(extra);
    args.push("--json");
    json(&args);
    run
}

fn columns(path: &Path) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let run = RunFile::open(path).unwrap();
    let column = |name: &str| run.branch_column(name).unwrap();
    (column("vbar"), column("energy"), column("pressure"))
}

/// The bracketing state `side` (0: lower v̄) of a crossing on branch `branch`.
fn bracket(crossing: &Value, branch: &str, side: usize) -> (usize, f64) {
    let s = &crossing[format!("bracket_{branch}")][side];
    (s["index"].as_u64().unwrap() as usize, number(s, "vbar"))
}

#[test]
fn prolate_and_oblate_energies_cross_between_their_bracketing_states() {
    let mesh = scratch("compare-ico2.off");
    write_icosphere(2, &mesh);
    // Measured at level 2: the crossing is at v̄ = 0.65125 (the continuum value is
    // 0.652); the prolate is traced past it (14 states, spacing ≈ 0.008), the oblate
    // in long steps (5 states, spacing ≈ 0.047).
    let prolate = trace(&mesh, "prolate", "0.645", "compare-prolate.h5");
    let oblate = trace(&mesh, "oblate", "0.62", "compare-oblate.h5");

    // The slope the interpolation uses, dĒ/dv̄ = P̄/6, on the stored prolate trace:
    // the three-point derivative on the uneven spacing (second order). Measured: up to
    // 1.6e-3 relative here, not shrinking with the spacing (a fine oblate trace,
    // spacing 0.0035, agrees to 2e-6): each traced state is converged with the
    // tangential stabilization anchored at the previous state, whose V-derivative
    // P̄ includes and Ē does not. A wrong sign or factor would be off by O(1).
    let (va, ea, pa) = columns(&prolate);
    for k in 1..va.len() - 1 {
        let (h0, h1) = (va[k] - va[k - 1], va[k + 1] - va[k]);
        let slope = (h0 * h0 * ea[k + 1] - h1 * h1 * ea[k - 1] + (h1 * h1 - h0 * h0) * ea[k])
            / (h0 * h1 * (h0 + h1));
        let relative = (slope - pa[k] / 6.0).abs() / slope.abs();
        assert!(
            relative < 3e-3,
            "state {k}: dĒ/dv̄ = {slope}, P̄/6 = {}",
            pa[k] / 6.0
        );
    }

    let summary = json(&["compare", arg(&prolate), arg(&oblate), "--json"]);
    assert_eq!(summary["result"], "crossing", "{summary}");
    assert_eq!(summary["same_mesh"], true);
    assert_eq!(summary["a"]["segments"], 1);
    let crossings = summary["crossings"].as_array().unwrap();
    assert_eq!(crossings.len(), 1, "{summary}");
    let x = &crossings[0];
    let vbar = number(x, "vbar");
    // Against the axisymmetric reference's converged crossing, 0.6510764838
    // (tests/axisymmetric.rs), not Seifert et al.'s three digits (0.652): measured
    // 0.6512460 at level 2 (temporary print, `cargo test --release --test compare`),
    // 1.7e-4 off; asserted to 1e-3 (was 0.652 ± 0.005).
    assert!(
        (vbar - 0.651_076_483_8).abs() < 1e-3,
        "level-2 crossing at {vbar}"
    );
    // Between the bracketing states of both branches, which are neighbours.
    let (vb, eb, _) = columns(&oblate);
    for (branch, v) in [("a", &va), ("b", &vb)] {
        let ((k0, v0), (k1, v1)) = (bracket(x, branch, 0), bracket(x, branch, 1));
        assert_eq!(k0, k1 + 1, "traced downwards in v̄: {x}");
        assert!(v0 <= vbar && vbar <= v1, "{branch}: {v0} {vbar} {v1}");
        assert_eq!((v[k0], v[k1]), (v0, v1));
    }
    // Ē_A − Ē_B changes sign across the crossing in the stored data: at A's bracketing
    // states against B's chord (its error, ≈ h²|Ē''|/8 ≈ 3e-4, is far below |ΔĒ| there,
    // ≈ 1.6 |v̄ − v̄×|).
    let ((kb0, _), (kb1, _)) = (bracket(x, "b", 0), bracket(x, "b", 1));
    let chord_b = |v: f64| eb[kb0] + (eb[kb1] - eb[kb0]) * (v - vb[kb0]) / (vb[kb1] - vb[kb0]);
    let ((ka0, _), (ka1, _)) = (bracket(x, "a", 0), bracket(x, "a", 1));
    let below = ea[ka0] - chord_b(va[ka0]);
    let above = ea[ka1] - chord_b(va[ka1]);
    assert!(below * above < 0.0, "ΔĒ {below} and {above}");
    // The prolate is lower above the crossing (towards the sphere), the oblate below.
    assert_eq!(
        (x["lower_below"].as_str(), x["lower_above"].as_str()),
        (Some("b"), Some("a"))
    );
    assert_eq!(below > 0.0, x["lower_below"] == "b");
    // Ē, P̄ and γ̄ lie between the bracketing states' (all monotone here).
    let energy = number(x, "energy");
    assert!(ea[ka1] < energy && energy < ea[ka0], "{x}");
    assert!(eb[kb1] < energy && energy < eb[kb0], "{x}");
    assert!(pa[ka0] < number(x, "pressure_a") && number(x, "pressure_a") < pa[ka1]);
    // The chord estimate is the spacing's order squared, a bound not an error.
    let uncertainty = number(x, "vbar_uncertainty");
    // Measured 7.5e-5 (same print); was below 1e-3.
    assert!(uncertainty > 0.0 && uncertainty < 5e-4, "{x}");
    assert!(summary["lower"].is_null());

    // Swapping the runs swaps the roles, not the crossing.
    let swapped = json(&["compare", arg(&oblate), arg(&prolate), "--json"]);
    let y = &swapped["crossings"][0];
    assert!((number(y, "vbar") - vbar).abs() < 1e-12, "{y}");
    assert_eq!(
        (y["lower_below"].as_str(), y["lower_above"].as_str()),
        (Some("a"), Some("b"))
    );
    // The human form leads with the answer.
    let text = stdout(&vesicle(&["compare", arg(&prolate), arg(&oblate)]));
    assert!(text.starts_with("Ē_A = Ē_B at v̄ = 0.65"), "{text}");

    // An incomplete run (reopened for appending and left so) is compared, with a
    // warning.
    let open_run = scratch("compare-open.h5");
    std::fs::copy(&oblate, &open_run).unwrap();
    drop(RunWriter::append(&open_run).unwrap());
    let out = vesicle(&["compare", arg(&prolate), arg(&open_run), "--json"]);
    assert!(out.status.success());
    let err = common::cli::stderr(&out);
    assert!(
        err.contains("warning:") && err.contains("not complete"),
        "{err}"
    );
    let last: Value = serde_json::from_str(stdout(&out).lines().last().unwrap()).unwrap();
    assert_eq!(last["b"]["complete"], false);
    assert_eq!(last["crossings"][0]["vbar"], x["vbar"]);

    for path in [&prolate, &oblate, &open_run, &mesh] {
        remove_run(path);
    }
}

#[test]
fn compare_refuses_different_vesicles_and_bad_files() {
    let mesh = scratch("compare-bad-ico2.off");
    write_icosphere(2, &mesh);
    let fluid = solve(&mesh, "0.95,0.93", &[], "compare-fluid.h5");
    let curved = solve(
        &mesh,
        "0.95",
        &["--spontaneous-curvature", "0.5"],
        "compare-c0.h5",
    );
    let composite = solve(
        &mesh,
        "0.95",
        // Radial: the stabilized solve's smallest level does not converge here.
        &["--solid-fraction", "0.1", "--fluid-motion", "radial"],
        "compare-composite.h5",
    );
    let (f, c, s) = (arg(&fluid), arg(&curved), arg(&composite));
    fails_with(
        &["compare", s, f],
        &[
            "different vesicles",
            "solid_fraction",
            "0.1",
            "none (a pure fluid)",
            s,
            f,
        ],
    );
    fails_with(
        &["compare", f, c],
        &["spontaneous_curvature", "is 0 in", "but 0.5 in"],
    );
    // One state cannot be interpolated (the check of the parameters comes first).
    fails_with(&["compare", c, c], &[c, "at least 2 states", "it has 1"]);
    let missing = scratch("compare-no-such.h5");
    fails_with(&["compare", f, arg(&missing)], &["no such run file"]);
    fails_with(&["compare", arg(&mesh), f], &["not an HDF5 file"]);

    // Disjoint v̄ ranges are an answer: no overlap, exit code 0.
    let higher = solve(&mesh, "0.97,0.96", &[], "compare-higher.h5");
    let summary = json(&["compare", f, arg(&higher), "--json"]);
    assert_eq!(summary["result"], "no overlap", "{summary}");
    assert!(summary["overlap"].is_null() && summary["closest"].is_null());
    assert_eq!(summary["crossings"].as_array().unwrap().len(), 0);
    for path in [&fluid, &curved, &composite, &higher, &mesh] {
        remove_run(path);
    }
}
