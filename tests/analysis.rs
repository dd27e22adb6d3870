//! Shape analysis (src/analysis/) on surfaces whose answer is known: imposed wrinkles,
//! a cylindrical roll and a spherical cap on the level-4 composite's flat-cap net;
//! and `vesicle analyze` on a solved composite, with its errors.

mod common;

use common::cli::{arg, fails_with, json, number, scratch, solved, write_icosphere};
use common::states::composite_vesicle;
use nalgebra::Vector3;
use std::f64::consts::PI;
use vesicle::analysis::{analyze, Analysis, ShapeClass};
use vesicle::io::run_file::{RunFile, RunWriter};
use vesicle::model::Vesicle;

/// The level-4 composite (Φ = 0.15) and the height of its flat reference plane.
fn flat_cap() -> (Vesicle, f64) {
    let v = composite_vesicle(4, 1e-2);
    let h = v.mesh.vertices.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    (v, h)
}

/// The control net with every flattened point (z = h) moved by `map`.
fn with_flat_points(
    v: &Vesicle,
    h: f64,
    map: impl Fn(Vector3<f64>) -> Vector3<f64>,
) -> Vec<Vector3<f64>> {
    v.mesh
        .vertices
        .iter()
        .map(|&p| if (p.z - h).abs() < 1e-12 { map(p) } else { p })
        .collect()
}

fn show(name: &str, a: &Analysis) {
    let d = &a.deflection;
    eprintln!(
        "{name}: class {:?} margin {:.3}  <|H|>R {:.4} <|K|>R2 {:.4}  turn {:.4} psi {:.3}  \
         L/W {:.3} onset {:?} <m> {:?} <q> {:?} s_max {:.4} t_max {:.4}  rim peaks {} (median {:.3}, next {:.3})  crumples {} (max KW2 {:.3})",
        a.classification.class,
        a.classification.margin,
        a.curvature.mean_abs_h,
        a.curvature.mean_abs_k,
        a.curvature.turning_angle,
        a.curvature.bend_direction,
        d.wrinkle_length,
        d.wrinkle_onset,
        d.wrinkle_number,
        d.concentration,
        d.max_slope,
        d.max_nonaxisymmetry,
        a.rim.peaks.len(),
        a.rim.median_kappa,
        a.rim.highest_non_peak_ratio,
        a.crumples.count,
        a.crumples.max_k,
    );
}

#[test]
fn the_flat_reference_is_a_cap_of_zero_curvature() {
    let (v, _) = flat_cap();
    let a = analyze(&v, &v.mesh.vertices).unwrap();
    show("flat", &a);
    assert!(a.curvature.mean_abs_h < 1e-9 && a.curvature.mean_abs_k < 1e-9);
    assert!(a.curvature.turning_angle < 1e-9);
    assert_eq!(a.deflection.wrinkle_length, 0.0);
    assert!(a.strain_fraction.abs() < 1e-12);
    assert_eq!(a.classification.class, ShapeClass::Cap);
}

/// w = a(r) cos 12φ with a(r) = 0 for r < 0.6W rising to 0.02W over 0.05W.
#[test]
fn imposed_wrinkles_give_m_12_and_l_over_w_0_4() {
    let (v, h) = flat_cap();
    let w = (v.solid.as_ref().unwrap().reference_area / PI).sqrt();
    let x = with_flat_points(&v, h, |p| {
        let r = p.x.hypot(p.y) / w;
        let a = 0.02 * w * ((r - 0.6) / 0.05).clamp(0.0, 1.0);
        p + Vector3::z() * a * (12.0 * p.y.atan2(p.x)).cos()
    });
    let a = analyze(&v, &x).unwrap();
    show("wrinkles", &a);
    let d = &a.deflection;
    assert_eq!(a.classification.class, ShapeClass::Wrinkle);
    assert_eq!(d.wrinkle_number, Some(12.0));
    assert!(
        (d.wrinkle_length - 0.4).abs() < 0.05,
        "L/W = {}",
        d.wrinkle_length
    );
    for s in &d.profile {
        if s.r > 0.7 {
            assert_eq!(s.mode, 12, "at r/W = {}", s.r);
            assert!(
                s.concentration > 0.95,
                "q = {} at r/W = {}",
                s.concentration,
                s.r
            );
        }
    }
}

/// The flat cap rolled onto a cylinder of radius ρ = 1.5W about the y-axis (space
/// bent about the axis, so the fluid around it follows).
#[test]
fn a_cylindrical_roll_turns_by_2w_over_rho() {
    let (v, h) = flat_cap();
    let w = (v.solid.as_ref().unwrap().reference_area / PI).sqrt();
    let rho = 1.5 * w;
    let x: Vec<Vector3<f64>> = v
        .mesh
        .vertices
        .iter()
        .map(|&p| {
            let d = p.z - h;
            if d > -0.9 * rho {
                let s = rho + d;
                Vector3::new(s * (p.x / rho).sin(), p.y, h - rho + s * (p.x / rho).cos())
            } else {
                p
            }
        })
        .collect();
    let a = analyze(&v, &x).unwrap();
    show("roll", &a);
    let c = &a.curvature;
    assert!(
        (c.turning_angle - 2.0 * w / rho).abs() < 0.03 * 2.0 * w / rho,
        "Θ = {}",
        c.turning_angle
    );
    assert!(c.bend_direction.abs() < 0.02, "ψ = {}", c.bend_direction);
    let radius = v.reduced.radius;
    assert!((c.principal_bends[0] + radius / rho).abs() < 0.03 * radius / rho);
    assert!(c.principal_bends[1].abs() < 0.03 * radius / rho);
    // Not 0: the limit surface is not C2 at the valence-5 vertex at the solid's centre.
    assert!(
        c.mean_abs_k < 0.05 * (radius / rho).powi(2),
        "<|K|>R² = {}",
        c.mean_abs_k
    );
    assert_eq!(a.classification.class, ShapeClass::Roll);
}

/// The flat cap wrapped isometrically along its radii onto a sphere of radius 2W.
#[test]
fn a_spherical_cap_has_k_of_its_sphere() {
    let (v, h) = flat_cap();
    let w = (v.solid.as_ref().unwrap().reference_area / PI).sqrt();
    let r_cap = 2.0 * w;
    let x = with_flat_points(&v, h, |p| {
        let (r, phi) = (p.x.hypot(p.y), p.y.atan2(p.x));
        let theta = r / r_cap;
        Vector3::new(
            r_cap * theta.sin() * phi.cos(),
            r_cap * theta.sin() * phi.sin(),
            h - r_cap + r_cap * theta.cos(),
        )
    });
    let a = analyze(&v, &x).unwrap();
    show("cap", &a);
    let radius = v.reduced.radius;
    let c = &a.curvature;
    let k = (radius / r_cap).powi(2);
    assert!(
        (c.mean_abs_k - k).abs() < 0.03 * k,
        "<|K|>R² = {} vs {k}",
        c.mean_abs_k
    );
    assert!((c.mean_abs_h - radius / r_cap).abs() < 0.02 * radius / r_cap);
    assert!(
        (c.turning_angle - 2.0 * w / r_cap).abs() < 0.03,
        "Θ = {}",
        c.turning_angle
    );
    assert_eq!(a.classification.class, ShapeClass::Cap);
}

// ------------------------------------------------------------------ the command

/// A solved composite (Φ = 0.15, t̄ = 0.01, level 3, v̄ = 0.95, radial fluid motion;
/// 92 iterations, about 9 s on one thread).
fn composite_run(name: &str) -> std::path::PathBuf {
    solved(name, &["--scene", "meshes/scenes/composite.toml"])
}

const CLASSES: [&str; 6] = [
    "roll",
    "edge-fold",
    "polygonal-fold",
    "crumple",
    "wrinkle",
    "cap",
];

#[test]
fn analyze_a_solved_composite_and_store_the_features() {
    let run = composite_run("analyze-composite.h5");
    let s = json(&["analyze", arg(&run), "--json"]);
    assert!(CLASSES.contains(&s["class"].as_str().unwrap()), "{s}");
    // The scene's state (Φ = 0.15, t̄ = 1e-2, v̄ = 0.95, level 3, radial fluid motion)
    // is the roll the minimizer reaches from the flat cap, bent about an axis at
    // azimuth π/10 (the icosphere's five-fold symmetry). Its features, measured by `vesicle solve
    // --scene meshes/scenes/composite.toml -o run.h5` and `vesicle analyze run.h5
    // --json`, are pinned to 1e-3 relative (they are smooth functionals of a state
    // converged to 1e-10, reproducible to ~1 ulp; a wrong feature is off by far more):
    // another equilibrium, or a changed feature, fails here.
    assert_eq!(s["class"], "roll", "{s}");
    assert_eq!(s["wrinkle_length_over_w"], 0.0, "{s}");
    assert_eq!(s["crumples"], 0, "{s}");
    for (field, measured) in [
        ("margin", 0.228_529_1),
        ("solid_radius_over_r", 0.774_596_7),
        ("mean_abs_h_r", 0.692_825_2),
        ("mean_abs_k_r2", 0.349_466_6),
        ("strain_fraction", 0.005_305_029),
        ("turning_angle", 1.656_115),
        ("bend_direction", 0.314_159_3),
        ("max_wrinkle_slope", 0.020_313_82),
        ("max_nonaxisymmetry", 0.106_414_7),
        ("rim_median_kappa_r", 1.547_855),
        ("crumple_max_k_w2", 0.904_839_0),
    ] {
        let got = number(&s, field);
        assert!(
            (got / measured - 1.0).abs() < 1e-3,
            "{field} = {got}, measured {measured}"
        );
    }
    // The analysis's E_strain/E is that of the energies the solve stored.
    let stored = RunFile::open(&run).unwrap().state(0).unwrap().scalars;
    let fraction = stored.strain / stored.energy;
    assert!((number(&s, "strain_fraction") - fraction).abs() < 1e-9 * fraction.max(1.0));
    assert_eq!(s["radial_profile"].as_array().unwrap().len(), 24);
    assert_eq!(s["spectra"].as_array().unwrap().len(), 4);
    assert!(!s["rim_profile"].as_array().unwrap().is_empty());

    // Stored twice (the second replaces the first), read back, the run intact.
    for _ in 0..2 {
        let t = json(&["analyze", arg(&run), "--store", "--json"]);
        assert_eq!(t["stored"], "/analysis/000000");
    }
    let file = RunFile::open(&run).unwrap();
    assert!(file.is_complete());
    assert_eq!(file.n_states(), 1);
    file.state(0).unwrap();
    let group = file.annotation("analysis/000000").unwrap().expect("stored");
    let scalar = |n: &str| {
        group
            .scalars
            .iter()
            .find(|(k, _)| k == n)
            .unwrap_or_else(|| panic!("no {n}"))
            .1
            .as_f64()
    };
    // The same analysis run twice: equal to round-off (the sampling's parallel sums
    // are not bitwise reproducible across runs; measured 1 ulp).
    for name in [
        "margin",
        "mean_abs_h_r",
        "mean_abs_k_r2",
        "strain_fraction",
        "turning_angle",
        "max_wrinkle_slope",
        "max_nonaxisymmetry",
        "rim_median_kappa_r",
        "crumple_max_k_w2",
    ] {
        let (stored, shown) = (scalar(name), number(&s, name));
        assert!(
            (stored - shown).abs() <= 1e-12 * shown.abs().max(1.0),
            "{name}: stored {stored} vs {shown}"
        );
    }
    let class = &group.strings.iter().find(|(k, _)| k == "class").unwrap().1;
    assert_eq!(class, s["class"].as_str().unwrap());
    let spectra = group.arrays.iter().find(|a| a.name == "spectra").unwrap();
    assert_eq!(spectra.shape[0], 24);
    assert!(spectra.data.iter().all(|x| x.is_finite()));
}

#[test]
fn bad_input_to_analyze_is_a_clear_error() {
    let run = composite_run("analyze-bad.h5");
    fails_with(
        &["analyze", arg(&run), "--state", "3"],
        &["no state 3", "the only state is 0"],
    );
    let text = scratch("analyze-not-a-run.h5");
    std::fs::write(&text, "not hdf5").unwrap();
    fails_with(&["analyze", arg(&text)], &["not an HDF5 file"]);
    // A run that is not complete (here: reopened for appending and left so) is
    // analysed, but not written to.
    drop(RunWriter::append(&run).unwrap());
    json(&["analyze", arg(&run), "--json"]);
    fails_with(&["analyze", arg(&run), "--store"], &["not marked complete"]);
    assert!(RunFile::open(&run)
        .unwrap()
        .annotation("analysis/000000")
        .unwrap()
        .is_none());

    let mesh = scratch("analyze-level-2.off");
    write_icosphere(2, &mesh);
    let fluid = solved(
        "analyze-fluid.h5",
        &["--mesh", arg(&mesh), "--vbar", "0.95"],
    );
    fails_with(
        &["analyze", arg(&fluid)],
        &["no solid domain", "pure-fluid"],
    );
}
