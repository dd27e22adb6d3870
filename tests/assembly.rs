//! Assembled energies: gradients and Hessians against finite differences for every
//! term (fluid and solid, regular and extraordinary elements), invariances, the
//! analytic uniform stretch of the membrane (thread-count independence and the
//! kernel's reference comparison: tests/assembly_kernel.rs).

mod common;

use common::{displaced, icosphere, Rng};
use nalgebra::{Rotation3, Vector3};
use vesicle::energy::Order;
use vesicle::model::check::check_derivatives;
use vesicle::model::{Parameters, Vesicle};
use vesicle::subdivision::SurfaceIntegrals;

fn composite(level: u32, phi: f64, tbar: f64) -> Vesicle {
    let p = Parameters {
        solid_fraction: Some(phi),
        tbar,
        beta: 3.0,
        poisson: 0.3,
        spontaneous_curvature: 0.7,
        ..Parameters::default()
    };
    Vesicle::new(&icosphere(level), p).unwrap()
}

#[test]
fn every_term_matches_finite_differences_on_a_strained_composite() {
    let v = composite(2, 0.2, 0.05);
    assert!(
        v.surface.n_elements() > 0 && (0..v.surface.n_elements()).any(|e| !v.surface.is_regular(e))
    );
    let x = displaced(&v.mesh.vertices, 0.03, 1);
    let e = v.energies(&x);
    assert!(e.strain > 0.0 && e.bending > 0.0);
    let check = check_derivatives(&v, &x, 3, 42);
    for t in &check.per_term {
        assert!(
            t.gradient_rel_error < 1e-7,
            "{}: gradient {:e}",
            t.name,
            t.gradient_rel_error
        );
        assert!(
            t.hessian_rel_error < 1e-7,
            "{}: Hessian {:e}",
            t.name,
            t.hessian_rel_error
        );
    }
    assert_eq!(check.per_term.len(), 5);
}

#[test]
fn pure_fluid_terms_match_finite_differences() {
    let v = Vesicle::new(&icosphere(2), Parameters::default()).unwrap();
    assert!(
        v.solid.is_none() && v.terms.len() == 3,
        "a fluid scene builds no solid terms"
    );
    let x = displaced(&v.mesh.vertices, 0.05, 2);
    let check = check_derivatives(&v, &x, 3, 7);
    assert!(
        check.gradient_rel_error < 1e-7 && check.hessian_rel_error < 1e-7,
        "{check:?}"
    );
}

#[test]
fn the_check_catches_a_wrong_hessian() {
    // A check that cannot fail asserts nothing: compare the bending Hessian with the
    // gradient of a *different* state and the error must be large.
    let v = Vesicle::new(&icosphere(1), Parameters::default()).unwrap();
    let x = displaced(&v.mesh.vertices, 0.05, 3);
    let y = displaced(&v.mesh.vertices, 0.05, 4);
    let good = check_derivatives(&v, &x, 2, 1).hessian_rel_error;
    let mut ws = v.workspace();
    let c = [1.0, 0.0, 0.0];
    v.assemble(&y, &c, Order::Hessian, &mut ws);
    let wrong = ws.hessian.clone();
    v.assemble(&x, &c, Order::Hessian, &mut ws);
    let mut d = vec![0.0; 3 * x.len()];
    let mut rng = Rng(5);
    d.iter_mut().for_each(|v| *v = rng.next());
    let (mut a, mut b) = (vec![0.0; d.len()], vec![0.0; d.len()]);
    let pattern = v.assembler.pattern();
    vesicle::model::check::symmetric_upper_matvec(pattern, &ws.hessian, &d, &mut a);
    vesicle::model::check::symmetric_upper_matvec(pattern, &wrong, &d, &mut b);
    let diff: f64 = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).powi(2))
        .sum::<f64>()
        .sqrt();
    let norm: f64 = a.iter().map(|p| p * p).sum::<f64>().sqrt();
    assert!(
        good < 1e-7 && diff / norm > 1e-3,
        "good {good:e}, other state {:e}",
        diff / norm
    );
}

/// Gradient components along the 6 rigid modes, relative to the gradient's norm.
fn rigid_components(g: &[f64], x: &[Vector3<f64>]) -> f64 {
    let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut worst: f64 = 0.0;
    for axis in 0..3 {
        let mut e = Vector3::zeros();
        e[axis] = 1.0;
        let trans: f64 = (0..x.len()).map(|i| g[3 * i + axis]).sum();
        let rot: f64 = (0..x.len())
            .map(|i| {
                let r = e.cross(&x[i]);
                g[3 * i] * r.x + g[3 * i + 1] * r.y + g[3 * i + 2] * r.z
            })
            .sum();
        worst = worst.max(trans.abs() / norm).max(rot.abs() / norm);
    }
    worst
}

#[test]
fn invariances_of_the_energies() {
    let v = composite(3, 0.15, 0.05);
    let x = displaced(&v.mesh.vertices, 0.02, 9);
    let mut ws = v.workspace();
    let zeros = vec![0.0; v.terms.len()];
    v.assemble(&x, &zeros, Order::Gradient, &mut ws);
    let i = v.index;
    let strain = i.strain.unwrap();
    for (t, name) in [
        (i.bending, "bending"),
        (strain, "strain"),
        (i.fluid_area, "area"),
    ] {
        let r = rigid_components(&ws.gradients[t], &x);
        assert!(r < 1e-12, "{name}: gradient along rigid modes {r:e}");
    }
    // ∇V summed over vertices is ⅓∮ n dA, zero on a closed surface. The degree-6 rule
    // integrates a1×a2 (degree 6) exactly on regular elements; the composite rule on
    // extraordinary ones leaves a quadrature residue, which is all that remains.
    let gv = &ws.gradients[i.volume];
    let sum: Vector3<f64> = (0..x.len())
        .map(|k| Vector3::new(gv[3 * k], gv[3 * k + 1], gv[3 * k + 2]))
        .sum();
    let norm = gv.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(sum.norm() < 1e-6 * norm, "∮ n dA = {sum:?}");
    // Rotated state: identical energies. Translated: identical but for the volume,
    // which moves by c·⅓∮n dA, the quadrature residue above. Measured (temporary
    // print of the relative differences, `cargo test --release --test assembly`):
    // |∑∇V|/|∇V| 1.3e-7; bending 2.1e-14, strain 3.4e-15, area 1.7e-16, volume 0
    // rotated and 3.0e-8 translated. The energy bounds were 1e-11, 1e-11, 1e-12, 1e-12.
    let rot = Rotation3::from_euler_angles(0.3, -1.1, 2.0);
    let shift = Vector3::new(0.4, -2.0, 1.5);
    let a = v.energies(&x);
    for (moved, volume_tol) in [
        (x.iter().map(|p| rot * p).collect::<Vec<_>>(), 1e-14),
        (x.iter().map(|p| p + shift).collect::<Vec<_>>(), 1e-7),
    ] {
        let b = v.energies(&moved);
        for (p, q, name, tol) in [
            (a.bending, b.bending, "bending", 2e-13),
            (a.strain, b.strain, "strain", 3e-14),
            (a.fluid_area, b.fluid_area, "area", 2e-15),
            (a.volume, b.volume, "volume", volume_tol),
        ] {
            assert!((p - q).abs() < tol * p.abs(), "{name}: {p} vs {q}");
        }
    }
    // Uniform scaling: bending (without spontaneous curvature) is scale invariant.
    let fluid = Vesicle::new(&icosphere(3), Parameters::default()).unwrap();
    let y = displaced(&fluid.mesh.vertices, 0.02, 10);
    let scaled: Vec<Vector3<f64>> = y.iter().map(|p| 2.7 * p).collect();
    let (e1, e2) = (fluid.energies(&y), fluid.energies(&scaled));
    assert!((e1.bending - e2.bending).abs() < 1e-12 * e1.bending);
    assert!((e2.fluid_area / e1.fluid_area - 2.7f64.powi(2)).abs() < 1e-12 * 8.0);
    assert!((e2.volume / e1.volume - 2.7f64.powi(3)).abs() < 1e-12 * 20.0);
}

#[test]
fn strain_vanishes_on_the_reference_and_its_rigid_motions() {
    let v = composite(3, 0.15, 1e-3);
    let x0 = v.mesh.vertices.clone();
    let e0 = v.energies(&x0);
    let scale = v.young_modulus() * e0.solid_area;
    assert!(
        e0.strain.abs() < 1e-14 * scale,
        "strain at reference {}",
        e0.strain
    );
    let rot = Rotation3::from_euler_angles(1.0, 0.2, -0.4);
    let moved: Vec<Vector3<f64>> = x0
        .iter()
        .map(|p| rot * p + Vector3::new(3.0, 1.0, -2.0))
        .collect();
    let e1 = v.energies(&moved);
    assert!(
        e1.strain.abs() < 1e-13 * scale,
        "strain after rigid motion {}",
        e1.strain
    );
    let solid = v.solid.as_ref().unwrap();
    assert!((e0.solid_area - solid.reference_area).abs() < 1e-13 * solid.reference_area);
}

#[test]
fn uniform_stretch_gives_the_analytic_svk_energy() {
    // g = (1+s)² G  ⇒  ε = e I with e = ((1+s)² − 1)/2 and W = Y e² / (1 − ν).
    let v = composite(3, 0.15, 1e-2);
    let (y, nu) = (v.young_modulus(), v.parameters().poisson);
    let a0 = v.solid.as_ref().unwrap().reference_area;
    for s in [1e-3, 0.05, -0.1] {
        let x: Vec<Vector3<f64>> = v
            .mesh
            .vertices
            .iter()
            .map(|p| Vector3::new((1.0 + s) * p.x, (1.0 + s) * p.y, p.z))
            .collect();
        let e = ((1.0f64 + s).powi(2) - 1.0) / 2.0;
        let exact = y * e * e / (1.0 - nu) * a0;
        let got = v.energies(&x).strain;
        assert!(
            (got - exact).abs() < 1e-12 * exact,
            "s = {s}: {got} vs {exact}"
        );
    }
}

#[test]
fn area_and_volume_terms_agree_with_the_geometry_integrals() {
    let v = composite(3, 0.1, 1e-2);
    let x = displaced(&v.mesh.vertices, 0.01, 11);
    let e = v.energies(&x);
    let g = SurfaceIntegrals::of(&v.surface, &x).unwrap();
    assert!((e.fluid_area + e.solid_area - g.area).abs() < 1e-12 * g.area);
    assert!((e.volume - g.volume).abs() < 1e-12 * g.volume);
}
