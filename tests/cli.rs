//! Tests of the `vesicle` binary as a user runs it: the files it writes, the numbers it
//! reports with `--json`, and how it fails on bad input (exit code 2, a message naming
//! what is wrong, never a panic).

mod common;

use common::cli::{
    arg, fails_with, icosphere_mesh, json, number, scratch, shipped, stderr, stdout, vesicle,
};
use serde_json::Value;
use std::path::PathBuf;

// ------------------------------------------------------------------ mesh icosphere

#[test]
fn icosphere_level_3_is_the_shipped_mesh() {
    let path = scratch("icosphere-3.off");
    let summary = icosphere_mesh(3, None, &path);
    let written = std::fs::read(&path).unwrap();
    assert!(
        written == std::fs::read(shipped("icosphere-3.off")).unwrap(),
        "written file differs from meshes/icosphere-3.off"
    );
    assert_eq!(summary["vertices"], 642);
    assert_eq!(summary["faces"], 1280);
    assert_eq!(summary["edges"], 1920);
    assert_eq!(summary["quality"]["valence_histogram"]["5"], 12);
    assert!(summary.get("solid_faces").is_none(), "{summary}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn icosphere_refuses_to_overwrite_without_force() {
    let path = scratch("overwrite.off");
    std::fs::write(&path, "keep me").unwrap();
    let args = ["mesh", "icosphere", "--level", "1", "-o", arg(&path)];
    fails_with(&args, &[arg(&path), "--force"]);
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "keep me");

    let forced = vesicle(&[&args[..], &["--force"]].concat());
    assert!(forced.status.success(), "{}", stderr(&forced));
    assert!(std::fs::read_to_string(&path)
        .unwrap()
        .starts_with("OFF\n42 80 120\n"));
    let _ = std::fs::remove_file(&path);
}

#[test]
fn icosphere_with_a_solid_fraction_reports_its_solid_faces() {
    let path = scratch("cap.off");
    let summary = icosphere_mesh(3, Some("0.15"), &path);
    // Φ = 0.15 is cut as a cap of Φ' = Φ/(1 − Φ) (model::flat_cap_start), which
    // labels 235 faces at level 3 (meshes/README.md lists caps by Φ').
    assert_eq!(summary["solid_faces"], 235);
    // The flat cap moved the solid's control points off the sphere, onto z = 1 − 2Φ'.
    let plane = 1.0 - 2.0 * 0.15 / 0.85;
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.lines().any(|l| {
            let w: Vec<f64> = l
                .split_whitespace()
                .filter_map(|t| t.parse().ok())
                .collect();
            w.len() == 3 && w[0] == 0.0 && w[1] == 0.0 && (w[2] - plane).abs() < 1e-15
        }),
        "pole not on the cap's plane"
    );
    let _ = std::fs::remove_file(&path);
}

#[test]
fn icosphere_rejects_bad_levels_and_output_paths() {
    let path = scratch("level9.off");
    fails_with(
        &["mesh", "icosphere", "--level", "9", "-o", arg(&path)],
        &["level", "0..=7"],
    );
    assert!(!path.exists());
    fails_with(
        &[
            "mesh",
            "icosphere",
            "--level",
            "1",
            "-o",
            arg(&scratch("mesh.txt")),
        ],
        &[".off or .ply"],
    );
    let missing_dir = std::env::temp_dir()
        .join(format!("vesicle-cli-{}-no-such-dir", std::process::id()))
        .join("x.off");
    fails_with(
        &["mesh", "icosphere", "--level", "1", "-o", arg(&missing_dir)],
        &["cannot write"],
    );
}

// ------------------------------------------------------------------ geometry

#[test]
fn geometry_of_the_level_4_icosphere_is_a_sphere() {
    let g = json(&["geometry", "--mesh", "meshes/icosphere-4.off", "--json"]);
    assert_eq!(g["vertices"], 2562);
    assert_eq!(g["faces"], 5120);
    // Tolerances sit 4-6x over the values measured by
    // `vesicle geometry --mesh meshes/icosphere-4.off --json`: Gauss-Bonnet 2.6e-9,
    // reduced volume 1.6e-6, bending integral 5.0e-4, area deficit 2.9e-3.
    assert!((number(&g, "gauss_bonnet") - 1.0).abs() < 1e-8, "{g}");
    assert!((number(&g, "reduced_volume") - 1.0).abs() < 1e-5, "{g}");
    assert!((number(&g, "bending_integral") - 1.0).abs() < 2e-3, "{g}");
    // The limit surface lies just inside the unit control sphere.
    let deficit = 1.0 - number(&g, "area") / (4.0 * std::f64::consts::PI);
    assert!(deficit > 0.0 && deficit < 1e-2, "{g}");
    assert!(number(&g, "wall_s") >= 0.0);
    assert!(number(&g["quality"], "min_angle_deg") > 50.0, "{g}");
    assert!(g.get("solid_area_fraction").is_none(), "{g}");
}

#[test]
fn geometry_of_the_flat_cap_has_the_requested_solid_fraction() {
    let g = json(&[
        "geometry",
        "--mesh",
        "meshes/icosphere-4.off",
        "--solid-fraction",
        "0.15",
        "--json",
    ]);
    // Tolerances sit 5-6x over the values measured by `vesicle geometry --mesh
    // meshes/icosphere-4.off --solid-fraction 0.15 --json`: solid fraction off by 1.1e-3,
    // the reference disc by 1.9e-3, Gauss-Bonnet by 7.9e-5.
    assert!(
        (number(&g, "solid_area_fraction") - 0.15).abs() < 5e-3,
        "{g}"
    );
    // The flat disc of the reference has radius sin θ_c: area 4πΦ'(1 − Φ') with
    // Φ' = Φ/(1 − Φ), up to the discretization of its rim.
    let cap = 0.15 / 0.85;
    let disc = 4.0 * std::f64::consts::PI * cap * (1.0 - cap);
    assert!(
        (number(&g, "reference_solid_area") / disc - 1.0).abs() < 1e-2,
        "{g}"
    );
    // The cap of Φ' = Φ/(1 − Φ) labels 900 faces at level 4.
    assert_eq!(g["solid_faces"], 900);
    // Still a closed genus-0 C1 surface.
    assert!((number(&g, "gauss_bonnet") - 1.0).abs() < 5e-4, "{g}");
}

#[test]
fn geometry_prints_a_readable_report_by_default() {
    let out = vesicle(&["geometry", "--mesh", "meshes/icosphere-3.off"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    for field in [
        "area",
        "reduced_volume",
        "bending_integral",
        "gauss_bonnet",
        "quality",
    ] {
        assert!(
            text.lines().any(|l| l.trim_start().starts_with(field)),
            "{field}: {text}"
        );
    }
    assert!(!text.trim_start().starts_with('{'), "{text}");
}

// ------------------------------------------------------------------ energy

#[test]
fn energy_of_the_flat_cap_has_no_strain() {
    let e = json(&[
        "energy",
        "--mesh",
        "meshes/icosphere-4.off",
        "--solid-fraction",
        "0.15",
        "--tbar",
        "1e-2",
        "--json",
    ]);
    for field in [
        "energy",
        "bending",
        "strain",
        "fluid_area",
        "solid_area",
        "volume",
        "reduced_volume",
        "young_modulus",
        "wall_s",
    ] {
        number(&e, field);
    }
    assert_eq!(e["vertices"], 2562);
    // The flat cap is the solid's own reference: no strain at all.
    assert_eq!(number(&e, "strain"), 0.0, "{e}");
    assert!(
        (number(&e, "energy") - number(&e, "bending")).abs() < 1e-12,
        "{e}"
    );
    // The flat cap bends much more than a sphere (the rim). Both numbers are
    // deterministic functions of the mesh (no solve), measured by `vesicle energy --mesh
    // meshes/icosphere-4.off --solid-fraction 0.15 --tbar 1e-2 --json`: Ē = 3.5731022198,
    // v̄ = 0.9503091867; pinned to 1e-8 relative (the parallel sums vary by ~1e-15).
    assert!(
        (number(&e, "bending") / 3.573_102_219_8 - 1.0).abs() < 1e-8,
        "{e}"
    );
    assert!(
        (number(&e, "reduced_volume") / 0.950_309_186_7 - 1.0).abs() < 1e-8,
        "{e}"
    );
    // At its reference the solid has its reference area (`vesicle geometry` of the
    // same mesh reports it): 1.8297858763, equal to the last digit.
    let g = json(&[
        "geometry",
        "--mesh",
        "meshes/icosphere-4.off",
        "--solid-fraction",
        "0.15",
        "--json",
    ]);
    assert!(
        (number(&e, "solid_area") / number(&g, "reference_solid_area") - 1.0).abs() < 1e-14,
        "{e} {g}"
    );

    let p = &e["parameters"];
    assert_eq!(number(p, "solid_fraction"), 0.15);
    assert_eq!(number(p, "tbar"), 1e-2);
    assert_eq!(number(p, "beta"), 1.0);
    assert!((number(p, "poisson") - 1.0 / 3.0).abs() < 1e-15);
    assert_eq!(number(p, "spontaneous_curvature"), 0.0);
    // Y = B_s/(t̄R)² with R = sqrt(A/4π) from the reference areas.
    let r = number(&e, "radius");
    assert!(
        (number(&e, "young_modulus") * (1e-2 * r).powi(2) - 1.0).abs() < 1e-12,
        "{e}"
    );
}

#[test]
fn energy_of_a_fluid_sphere_is_one() {
    let e = json(&["energy", "--mesh", "meshes/icosphere-4.off", "--json"]);
    // Measured by `vesicle energy --mesh meshes/icosphere-4.off --json`: Ē − 1 = 5.0e-4,
    // v̄ − 1 = −1.6e-6; tolerances 4x and 6x over.
    assert!((number(&e, "energy") - 1.0).abs() < 2e-3, "{e}");
    assert_eq!(number(&e, "strain"), 0.0);
    assert_eq!(number(&e, "solid_area"), 0.0);
    assert!((number(&e, "reduced_volume") - 1.0).abs() < 1e-5, "{e}");
    assert!(e["parameters"]["solid_fraction"].is_null(), "{e}");
}

#[test]
fn energy_passes_the_physics_flags_through() {
    let e = json(&[
        "energy",
        "--mesh",
        "meshes/icosphere-3.off",
        "--solid-fraction",
        "0.1",
        "--tbar",
        "0.5",
        "--beta",
        "5",
        "--nu",
        "0.25",
        "--spontaneous-curvature",
        "-2",
        "--quadrature-degree",
        "4",
        "--json",
    ]);
    let p = &e["parameters"];
    assert_eq!(number(p, "tbar"), 0.5);
    assert_eq!(number(p, "beta"), 5.0);
    assert_eq!(number(p, "poisson"), 0.25);
    assert_eq!(number(p, "spontaneous_curvature"), -2.0);
    assert_eq!(p["quadrature_degree"], 4);
}

#[test]
fn the_membrane_quadrature_flag_reaches_the_model_and_bad_values_are_named() {
    let energy = |rule: &str| {
        json(&[
            "energy",
            "--mesh",
            "meshes/icosphere-3.off",
            "--solid-fraction",
            "0.15",
            "--membrane-quadrature",
            rule,
            "--json",
        ])
    };
    let (full, reduced) = (energy("full"), energy("reduced"));
    assert_eq!(full["parameters"]["membrane_quadrature"], "full");
    assert_eq!(reduced["parameters"]["membrane_quadrature"], "reduced");
    // The flat cap is its own reference: unstrained under either rule, and the
    // bending (on the main rule) is the same.
    assert_eq!(number(&full, "strain"), 0.0);
    assert_eq!(number(&reduced, "strain"), 0.0);
    assert_eq!(number(&full, "bending"), number(&reduced, "bending"));
    fails_with(
        &[
            "energy",
            "--mesh",
            "meshes/icosphere-3.off",
            "--solid-fraction",
            "0.15",
            "--membrane-quadrature",
            "half",
        ],
        &["membrane_quadrature", "half", "full, reduced"],
    );
}

// ------------------------------------------------------------------ errors

#[test]
fn missing_and_garbage_mesh_files_are_reported() {
    let missing = scratch("missing.off");
    fails_with(
        &["geometry", "--mesh", arg(&missing)],
        &[arg(&missing), "cannot read"],
    );
    fails_with(
        &["energy", "--mesh", arg(&missing)],
        &[arg(&missing), "cannot read"],
    );

    let garbage = scratch("garbage.off");
    std::fs::write(&garbage, "this is not a mesh\n1 2 3\n").unwrap();
    fails_with(
        &["geometry", "--mesh", arg(&garbage)],
        &[arg(&garbage), "OFF"],
    );
    fails_with(
        &["energy", "--mesh", arg(&garbage)],
        &[arg(&garbage), "OFF"],
    );
    let _ = std::fs::remove_file(&garbage);
}

#[test]
fn an_open_mesh_is_rejected() {
    // A tetrahedron with one face removed.
    let path = scratch("open-tetrahedron.off");
    std::fs::write(
        &path,
        "OFF\n4 3 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 1 2 3\n",
    )
    .unwrap();
    fails_with(&["geometry", "--mesh", arg(&path)], &["not closed"]);
    fails_with(&["energy", "--mesh", arg(&path)], &["not closed"]);
    let _ = std::fs::remove_file(&path);
}

#[test]
fn parameters_out_of_range_name_the_field_and_the_range() {
    let mesh = ["--mesh", "meshes/icosphere-3.off"];
    fails_with(
        &[&["geometry"], &mesh[..], &["--solid-fraction", "0.7"]].concat(),
        &["solid_fraction = 0.7 is outside the allowed range (0, 1/3)"],
    );
    fails_with(
        &[&["energy"], &mesh[..], &["--solid-fraction", "0.7"]].concat(),
        &["solid_fraction = 0.7 is outside the allowed range (0, 1/3)"],
    );
    fails_with(
        &[
            &["energy"],
            &mesh[..],
            &["--solid-fraction", "0.15", "--tbar", "-1"],
        ]
        .concat(),
        &["tbar = -1", "(0, 10]"],
    );
    fails_with(
        &[
            &["energy"],
            &mesh[..],
            &["--solid-fraction", "0.15", "--nu", "1"],
        ]
        .concat(),
        &["poisson = 1", "(-1, 1)"],
    );
    fails_with(
        &[&["geometry"], &mesh[..], &["--quadrature-degree", "3"]].concat(),
        &["quadrature degree 3"],
    );
}

#[test]
fn solid_parameters_need_a_solid_fraction() {
    // A pure fluid has no t̄: silently ignoring it would hide a forgotten flag.
    let out = vesicle(&[
        "energy",
        "--mesh",
        "meshes/icosphere-3.off",
        "--tbar",
        "1e-2",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("--solid-fraction"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn a_solid_fraction_needs_a_unit_sphere_mesh() {
    let path = scratch("cap-twice.off");
    icosphere_mesh(3, Some("0.15"), &path);
    // The flat-cap shape is no longer a unit sphere: a second cap is refused.
    fails_with(
        &["geometry", "--mesh", arg(&path), "--solid-fraction", "0.15"],
        &["unit sphere"],
    );
    let _ = std::fs::remove_file(&path);
}

#[test]
fn derivative_check_of_the_assembled_terms() {
    // Pure fluid: every term has a non-zero value and gradient, so both checks are
    // meaningful. A wrong derivative gives O(1). Measured by `vesicle energy --mesh
    // meshes/icosphere-3.off --check-derivatives --json`: gradient 1.2e-10, Hessian
    // 8.5e-9 (bending); with `--solid-fraction 0.15`: gradient 9.8e-11, Hessian 9.0e-9,
    // every term's gradient ≤ 9.8e-11. Tolerances 5x over the Hessian, 10x over the gradient.
    let e = json(&[
        "energy",
        "--mesh",
        "meshes/icosphere-3.off",
        "--check-derivatives",
        "--json",
    ]);
    assert!(number(&e, "gradient_rel_error") < 1e-9, "{e}");
    assert!(number(&e, "hessian_rel_error") < 5e-8, "{e}");
    let names: Vec<&str> = e["per_term"]
        .as_array()
        .expect("per_term is a list")
        .iter()
        .map(|t| t["name"].as_str().expect("a term has a name"))
        .collect();
    assert_eq!(names, ["bending", "fluid_area", "volume"]);

    // With a solid, at the flat cap: the strain term sits at its minimum (zero value
    // and gradient); its gradient is checked against the second-order change over the
    // step, limited by round-off in the strain (~1e-6).
    let e = json(&[
        "energy",
        "--mesh",
        "meshes/icosphere-3.off",
        "--solid-fraction",
        "0.15",
        "--check-derivatives",
        "--json",
    ]);
    assert!(number(&e, "hessian_rel_error") < 5e-8, "{e}");
    for term in e["per_term"].as_array().expect("per_term is a list") {
        assert!(number(term, "gradient_rel_error") < 1e-9, "{term}");
        assert!(number(term, "hessian_rel_error") < 5e-8, "{term}");
    }
    assert!(e["per_term"]
        .as_array()
        .unwrap()
        .iter()
        .any(|t| t["name"] == "strain"));
}

// ------------------------------------------------------------------ solve

#[test]
fn solve_a_fluid_prolate_to_the_axisymmetric_reference() {
    let s = json(&[
        "solve",
        "--mesh",
        "meshes/icosphere-3.off",
        "--vbar",
        "0.9",
        "--json",
    ]);
    assert_eq!(s["converged"], Value::Bool(true), "{s}");
    assert_eq!(s["init"], "prolate");
    assert_eq!(s["stable"], Value::Bool(true), "{s}");
    assert_eq!(number(&s, "n_neg"), 0.0);
    // The default solve keeps the fluid's tangential force in its stabilization, and
    // says so (the tangential residual is above the tolerance).
    assert_eq!(s["equilibrium"], "stabilized", "{s}");
    assert!(number(&s, "tangential_residual") > 1e-10, "{s}");
    let vbar = number(&s, "vbar");
    assert!((vbar - 0.9).abs() < 1e-9, "vbar = {vbar}");
    assert!(number(&s, "residual") < 1e-9, "{s}");
    let (_, prolate, _) = vesicle::validation::axisymmetric::REFERENCE_TABLE
        .iter()
        .find(|(v, _, _)| *v == 0.9)
        .expect("v̄ = 0.9 is tabulated");
    // Measured by `vesicle solve --mesh meshes/icosphere-3.off --vbar 0.9 --json`:
    // Ē − Ē_ref = 1.29e-5 and |2γ̄ − P̄v̄|/|2γ̄| = 1.02e-5; tolerances 8x and 5x over.
    let energy = number(&s, "energy");
    assert!(
        (energy - prolate[0]).abs() < 1e-4,
        "Ē = {energy} vs {}",
        prolate[0]
    );
    // Scale invariance of the bending energy: 2γ̄ = P̄v̄ at any equilibrium.
    let (gamma, pressure) = (number(&s, "tension"), number(&s, "pressure"));
    let identity = (2.0 * gamma - pressure * vbar).abs() / (2.0 * gamma).abs();
    assert!(
        identity < 5e-5,
        "2γ̄ = {} vs P̄v̄ = {}",
        2.0 * gamma,
        pressure * vbar
    );
    assert!(s["strain_tension"].is_null() && s["solid_area_fraction"].is_null());
    assert!(s["residual_history"]
        .as_array()
        .is_some_and(|h| h.len() > 1));
    assert!(number(&s["timings"], "total_s") > 0.0);
    assert_eq!(number(&s, "vertices"), 642.0);
}

#[test]
fn solve_rejects_bad_inputs() {
    let mesh = "meshes/icosphere-3.off";
    for vbar in ["1.5", "0", "-0.2"] {
        fails_with(
            &["solve", "--mesh", mesh, "--vbar", vbar],
            &["vbar", "(0, 1]"],
        );
    }
    // Above 1: only a solid stretches; a fluid is refused once its vesicle is known.
    fails_with(
        &["solve", "--mesh", mesh, "--vbar", "1.05"],
        &["vbar", "(0, 1] for a pure fluid"],
    );
    fails_with(
        &[
            "solve",
            "--mesh",
            mesh,
            "--vbar",
            "1.2",
            "--solid-fraction",
            "0.15",
        ],
        &["vbar", "(0, 1.1] with a solid"],
    );
    fails_with(
        &[
            "solve",
            "--mesh",
            mesh,
            "--vbar",
            "0.9",
            "--solid-fraction",
            "0.15",
            "--init",
            "oblate",
        ],
        &["init", "oblate"],
    );
    fails_with(
        &[
            "solve", "--mesh", mesh, "--vbar", "0.9", "--init", "flat-cap",
        ],
        &["init", "solid-fraction"],
    );
    fails_with(
        &[
            "solve", "--mesh", mesh, "--vbar", "0.9", "--init", "oblate", "--aspect", "1.2",
        ],
        &["aspect"],
    );
    fails_with(&["solve", "--vbar", "0.9"], &["--mesh"]);
    fails_with(
        &[
            "solve",
            "--mesh",
            "meshes/no-such-mesh.off",
            "--vbar",
            "0.9",
        ],
        &["no-such-mesh.off"],
    );
}

#[test]
fn a_solve_that_does_not_converge_is_an_error() {
    let args = [
        "solve",
        "--mesh",
        "meshes/icosphere-3.off",
        "--vbar",
        "0.9",
        "--max-iterations",
        "1",
        "--json",
    ];
    fails_with(&args, &["Newton", "relative residual"]);
    assert!(
        vesicle(&args).stdout.is_empty(),
        "a failure prints no report"
    );
}

/// A composite whose smallest stabilization level fails to converge (Φ = 0.15,
/// t̄ = 1e-2 on level 3 with 30 iterations per level: the first levels converge, the
/// last does not, measured 102 iterations in 13 s on one thread) has found no
/// equilibrium of the problem asked for: exit code 3, the report printed with
/// `converged` false and the failure named, the state not stored and the run file
/// left incomplete for --resume.
#[test]
fn a_solve_whose_stabilization_stays_is_not_an_equilibrium() {
    let run = scratch("incomplete-stabilization.h5");
    common::cli::remove_run(&run);
    let out = vesicle(&[
        "--json",
        "solve",
        "--mesh",
        "meshes/icosphere-3.off",
        "--solid-fraction",
        "0.15",
        "--tbar",
        "1e-2",
        "--vbar",
        "0.95",
        "--max-iterations",
        "30",
        "-o",
        arg(&run),
    ]);
    let (text, err) = (stdout(&out), stderr(&out));
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(
        err.contains("not an equilibrium") && err.contains("--fluid-motion radial"),
        "{err}"
    );
    let report: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(report["converged"], false, "{report}");
    assert_eq!(report["equilibrium"], "stabilized-incomplete", "{report}");
    assert!(report["smaller_theta_failure"].is_string(), "{report}");
    assert!(report["state"].is_null(), "{report}");
    let file = vesicle::io::run_file::RunFile::open(&run).unwrap();
    assert_eq!(file.n_states(), 0);
    assert!(!file.is_complete());
    drop(file);
    common::cli::remove_run(&run);
}
/// A scene file in a scratch folder whose mesh path is relative to the scene.
fn scene(name: &str, body: &str) -> PathBuf {
    let dir = scratch(name);
    std::fs::create_dir_all(&dir).unwrap();
    let mesh = shipped("icosphere-3.off");
    std::fs::copy(mesh, dir.join("sphere.off")).unwrap();
    let path = dir.join("scene.toml");
    std::fs::write(&path, format!("mesh = \"sphere.off\"\n{body}")).unwrap();
    path
}

#[test]
fn a_scene_file_supplies_the_inputs_and_flags_override_it() {
    let path = scene(
        "scene-override",
        "vbar = 0.95\ninit = \"prolate\"\naspect = 1.2\n[parameters]\nspontaneous_curvature = -0.5\n[newton]\nmax_iterations = 50\n",
    );
    let s = json(&["solve", "--scene", arg(&path), "--json"]);
    assert!((number(&s, "vbar") - 0.95).abs() < 1e-9, "{s}");
    assert_eq!(number(&s, "aspect"), 1.2);
    assert_eq!(number(&s["parameters"], "spontaneous_curvature"), -0.5);
    assert_eq!(s["settings"]["max_iterations"], 50);
    let s = json(&[
        "solve",
        "--scene",
        arg(&path),
        "--vbar",
        "0.97",
        "--spontaneous-curvature",
        "0",
        "--json",
    ]);
    assert!((number(&s, "vbar") - 0.97).abs() < 1e-9, "{s}");
    assert_eq!(number(&s["parameters"], "spontaneous_curvature"), 0.0);
    assert_eq!(
        number(&s, "aspect"),
        1.2,
        "not overridden: kept from the scene"
    );
}

#[test]
fn a_bad_scene_file_is_an_error_naming_the_key_and_line() {
    let path = scene("scene-typo", "vbar = 0.9\n[parameters]\ntbra = 1e-3\n");
    fails_with(
        &["solve", "--scene", arg(&path)],
        &["scene.toml", "line 4", "tbra"],
    );
    let path = scene("scene-init", "vbar = 0.9\ninit = \"banana\"\n");
    fails_with(
        &["solve", "--scene", arg(&path)],
        &["init = banana", "prolate"],
    );
    fails_with(
        &["solve", "--scene", "no/such/scene.toml"],
        &["no/such/scene.toml"],
    );
    fails_with(
        &["solve", "--mesh", "meshes/icosphere-3.off"],
        &["vbar is required"],
    );
}

#[test]
fn every_shipped_scene_parses_and_names_a_shipped_mesh_or_a_valid_net() {
    let dir = shipped("scenes");
    let (mut files, mut nets) = (0, 0);
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let s = vesicle::io::Scene::read(&path).unwrap_or_else(|e| panic!("{e}"));
            if let Some(net) = s.composite_net {
                let phi = s.parameters.and_then(|p| p.solid_fraction);
                let spec = net.spec(phi).expect("a shipped net has its solid fraction");
                vesicle::mesh::composite_net(&spec)
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                nets += 1;
                continue;
            }
            let mesh = s.mesh.expect("a shipped scene names its mesh or a net");
            assert!(
                mesh.is_file(),
                "{}: {} missing",
                path.display(),
                mesh.display()
            );
            files += 1;
        }
    }
    assert!(files >= 2 && nets >= 1, "scenes in {}", dir.display());
}
