//! Refinement of a vesicle by global Loop subdivision (`Vesicle::refined`,
//! `vesicle solve --init RUN.h5 --refine N`): the refined vesicle has the same limit
//! surface, solid and reference, so a subdivided state has the coarse state's
//! energies and constraints; an equilibrium of the finer space has no higher energy
//! than the coarse one (the spaces are nested); and a refined run is rebuilt from
//! its file exactly.

mod common;

use common::cli::{arg, json, number, scratch, solved, write_icosphere};
use common::icosphere;
use common::states::composite;
use vesicle::io::run_file::RunFile;
use vesicle::model::{Energies, Vesicle};
use vesicle::solve::newton::NewtonSettings;
use vesicle::subdivision::refine::subdivide_points;

/// Largest relative difference of the energies and constrained quantities.
fn largest_relative_difference(a: &Energies, b: &Energies) -> f64 {
    let pairs = [
        (a.bending, b.bending),
        (a.strain, b.strain),
        (a.fluid_area, b.fluid_area),
        (a.solid_area, b.solid_area),
        (a.volume, b.volume),
    ];
    pairs
        .iter()
        .filter(|(x, _)| *x != 0.0)
        .map(|(x, y)| ((x - y) / x).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_subdivided_equilibrium_keeps_its_energies_on_the_refined_vesicle() {
    let settings = NewtonSettings {
        tolerance: 1e-9,
        ..NewtonSettings::default()
    };
    let (coarse, eq) = composite(2, 0.05, settings);
    assert!(
        eq.energies.strain > 1e-4 * eq.energies.bending,
        "a strained state"
    );
    let fine = coarse.refined().unwrap();
    assert_eq!(fine.refinements, 1);
    assert_eq!(fine.n_vertices(), icosphere(3).n_vertices());
    let coarse_solid = coarse.solid.as_ref().unwrap();
    let fine_solid = fine.solid.as_ref().unwrap();
    assert_eq!(
        fine_solid.n_solid_elements(),
        4 * coarse_solid.n_solid_elements()
    );
    // Same reference limit surface: A_s0 differs by the coarse quadrature error only.
    let da = (fine_solid.reference_area / coarse_solid.reference_area - 1.0).abs();
    assert!(da < 1e-6, "reference area moved by {da:e}");

    let x = subdivide_points(&coarse.mesh, &eq.state.x).unwrap();
    let d = largest_relative_difference(&coarse.energies(&eq.state.x), &fine.energies(&x));
    eprintln!("reference area moved by {da:.1e}, energies of the subdivided state by {d:.1e}");
    // Measured (printed above): 1.6e-7 and 4.1e-7; both bounds 5-6x over.
    assert!(d < 2e-6, "energies of the subdivided state differ by {d:e}");
    // A different state (not the equilibrium) must differ: the check can fail.
    let moved: Vec<_> = x.iter().map(|p| 1.01 * p).collect();
    assert!(
        largest_relative_difference(&coarse.energies(&eq.state.x), &fine.energies(&moved)) > 1e-3
    );
}

#[test]
fn a_refined_fluid_is_the_same_fluid() {
    let coarse = Vesicle::new(
        &icosphere(2).ellipsoid(1.3),
        vesicle::model::Parameters::default(),
    )
    .unwrap();
    let fine = coarse.refined().unwrap().refined().unwrap();
    assert_eq!(fine.refinements, 2);
    let d = (fine.fluid_area_target / coarse.fluid_area_target - 1.0).abs();
    assert!(d < 1e-6, "area target moved by {d:e}");
    let x = subdivide_points(&coarse.mesh, &coarse.mesh.vertices).unwrap();
    let x = subdivide_points(&coarse.refined().unwrap().mesh, &x).unwrap();
    assert_eq!(x, fine.mesh.vertices, "the initial net is subdivided");
}

#[test]
fn solve_refines_a_stored_state_and_the_refined_run_restarts_exactly() {
    let mesh = scratch("refine-icosphere-2.off");
    write_icosphere(2, &mesh);
    // At t̄ = 0.1 both stabilized solves complete their schedule (measured 223 and 23
    // iterations, `stabilized`); at t̄ = 0.05 the coarse one's smallest level fails
    // (not an equilibrium, exit code 3), and radial fluid motion does not yet survive
    // a refinement (validation/COMPOSITE_NETS.md).
    let physics = ["--solid-fraction", "0.15", "--tbar", "0.1"];
    let coarse = solved(
        "refine-coarse.h5",
        &[
            &["--mesh", arg(&mesh), "--vbar", "0.95", "--json"][..],
            &physics[..],
        ]
        .concat(),
    );
    let e_coarse = RunFile::open(&coarse)
        .unwrap()
        .state(0)
        .unwrap()
        .scalars
        .energy;

    let fine = scratch("refine-fine.h5");
    let init_coarse = format!("{}:0", arg(&coarse));
    let init = init_coarse.clone();
    let s = json(&[
        "solve",
        "--init",
        &init,
        "--refine",
        "1",
        "--vbar",
        "0.95",
        "-o",
        arg(&fine),
        "--json",
    ]);
    let run = RunFile::open(&fine).unwrap();
    assert_eq!(run.header().refinements, 1);
    assert_eq!(run.header().mesh_level, Some(3));
    let mesh = run.mesh().unwrap();
    assert_eq!(
        mesh.input_points.len(),
        162,
        "the recipe keeps the level-2 input"
    );
    assert_eq!(mesh.reference_points.len(), 642);
    // The stored state says which problem it solves, as the report does (to the
    // last bit or so: serde_json's default float parsing may be one ulp off): a
    // stabilized one, whose penalty holds energy.
    let stored = run.state(0).unwrap().scalars;
    for (name, value) in [
        ("tangential_residual", stored.tangential_residual),
        ("stabilization_energy", stored.stabilization_energy),
    ] {
        let (value, reported) = (value.unwrap(), number(&s, name));
        assert!(value > 0.0, "{name} {value}");
        assert!(
            (value - reported).abs() <= 1e-15 * reported,
            "{name} {value} {reported}"
        );
    }
    // Nested spaces, same constraints: the finer minimum is not above the coarse one
    // (beyond the quadrature difference of the energies, ~1e-6).
    let e_fine = number(&s, "energy");
    assert!(e_fine <= e_coarse + 1e-6, "{e_fine} > {e_coarse}");
    assert!(
        number(&s, "iterations") > 0.0,
        "the refined state is not yet converged"
    );

    // The refined vesicle is rebuilt from the file (recipe + refinements) bit for bit:
    // an exact restart takes no iteration.
    let again = scratch("refine-again.h5");
    let init = format!("{}:0", arg(&fine));
    let r = json(&[
        "solve",
        "--init",
        &init,
        "--vbar",
        "0.95",
        "-o",
        arg(&again),
        "--json",
    ]);
    assert_eq!(number(&r, "iterations"), 0.0, "{r}");
    assert_eq!(number(&r, "energy"), e_fine);

    // A trace can start on the refined net too, at the stored state's v̄.
    let traced = scratch("refine-trace.h5");
    let t = json(&[
        "trace",
        "--from",
        &init_coarse,
        "--refine",
        "1",
        "--steps",
        "2",
        "--fixed-anchor",
        "--tolerance",
        "1e-9",
        "--out",
        arg(&traced),
        "--json",
    ]);
    assert_eq!(number(&t, "accepted_steps"), 2.0, "{t}");
    assert!((number(&t, "vbar_first") - 0.95).abs() < 1e-12, "{t}");
    assert_eq!(RunFile::open(&traced).unwrap().header().refinements, 1);
    // A branch point belongs to its run's own net.
    common::cli::fails_with(
        &[
            "trace",
            "--from",
            &init_coarse,
            "--branch-point",
            "0",
            "--refine",
            "1",
            "--steps",
            "2",
            "--out",
            arg(&traced),
            "--force",
        ],
        &["refine", "--branch-point"],
    );
}
