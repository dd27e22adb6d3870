//! Geometry of the limit surface: flat nets, exact curvature convergence on smooth
//! regular nets (cylinder, sphere), Gauss–Bonnet and the bending integral on
//! icospheres.

mod common;

use common::{icosphere, perturbed, surface};
use nalgebra::Vector3;
use vesicle::geometry::{Jet, SurfaceIntegrals, SurfacePoint};
use vesicle::subdivision::box_spline::{regular_basis, LATTICE};
use vesicle::subdivision::{LoopSurface, TriangleRule};

/// A regular 12-point patch whose control points sample `map` at the triangular
/// lattice of spacing h; returns the worst |H − H_exact| and |K − K_exact| over the
/// quadrature points of the element.
fn regular_patch_error(
    h: f64,
    map: impl Fn(f64, f64) -> Vector3<f64>,
    exact_h: f64,
    exact_k: f64,
) -> (f64, f64) {
    // Equilateral lattice directions e_v, e_w in the plane.
    let (ev, ew) = ([1.0, 0.0], [0.5, 0.75f64.sqrt()]);
    let ctrl: Vec<Vector3<f64>> = LATTICE
        .iter()
        .map(|&[a, b]| {
            let (a, b) = (a as f64, b as f64);
            map(h * (a * ev[0] + b * ew[0]), h * (a * ev[1] + b * ew[1]))
        })
        .collect();
    let rule = TriangleRule::dunavant(6).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for p in &rule.points {
        let phi = regular_basis(p[0], p[1]);
        let sp = SurfacePoint::from_jet(&Jet::from_basis(&phi, |i| ctrl[i])).unwrap();
        worst.0 = worst.0.max((sp.mean_curvature - exact_h).abs());
        worst.1 = worst.1.max((sp.gaussian_curvature - exact_k).abs());
    }
    worst
}

/// Observed orders of (H, K) errors between spacings h and h/2, for h = 0.2 .. 0.025.
fn orders(map: impl Fn(f64, f64) -> Vector3<f64> + Copy, eh: f64, ek: f64) -> Vec<(f64, f64)> {
    let errs: Vec<(f64, f64)> = [0.2, 0.1, 0.05, 0.025]
        .iter()
        .map(|&h| regular_patch_error(h, map, eh, ek))
        .collect();
    errs.windows(2)
        .map(|w| {
            (
                (w[0].0 / w[1].0).log2(),
                (w[0].1 / w[1].1).log2().max(f64::NAN),
            )
        })
        .collect()
}

#[test]
fn cylinder_curvatures_converge_quadratically() {
    let r = 1.0;
    // Outward normal with (v, w) counter-clockwise seen from outside.
    let cyl = |x: f64, y: f64| Vector3::new(r * (x / r).sin(), y, r * (x / r).cos());
    let e = regular_patch_error(0.025, cyl, -0.5 / r, 0.0);
    assert!(e.0 < 1e-4 && e.1 < 1e-4, "cylinder errors {e:?}");
    for (oh, _) in orders(cyl, -0.5 / r, 0.0) {
        assert!(oh > 1.8, "H order {oh}");
    }
}

#[test]
fn sphere_curvatures_converge_quadratically() {
    let r = 2.0;
    // Exponential map of the plane onto the sphere around its north pole.
    let sph = |x: f64, y: f64| {
        let rho = (x * x + y * y).sqrt();
        let th = rho / r;
        let s = if rho > 0.0 { th.sin() / rho } else { 1.0 / r };
        Vector3::new(r * s * x, r * s * y, r * th.cos())
    };
    let e = regular_patch_error(0.025, sph, -1.0 / r, 1.0 / (r * r));
    assert!(e.0 < 1e-4 && e.1 < 1e-4, "sphere errors {e:?}");
    for (oh, ok) in orders(sph, -1.0 / r, 1.0 / (r * r)) {
        assert!(oh > 1.8 && ok > 1.8, "orders H {oh} K {ok}");
    }
}

#[test]
fn gauss_bonnet_holds_to_quadrature_accuracy() {
    for level in 3..=5 {
        let mesh = icosphere(level);
        let gb = SurfaceIntegrals::of(&surface(&mesh), &mesh.vertices)
            .unwrap()
            .gauss_bonnet;
        let tol = if level >= 4 { 1e-6 } else { 1e-5 };
        assert!((gb - 1.0).abs() < tol, "level {level}: {gb}");
    }
}

#[test]
fn gauss_bonnet_is_topological_on_perturbed_spheres() {
    // A rough net (5% of the edge length) and a stretched one: still 1, and the
    // remaining error is quadrature error (it falls when the quadrature is refined).
    let mesh = icosphere(4);
    let rough = perturbed(&mesh, 0.05 / 16.0, 21);
    let s = surface(&mesh);
    let gb = SurfaceIntegrals::of(&s, &rough.vertices)
        .unwrap()
        .gauss_bonnet;
    assert!((gb - 1.0).abs() < 1e-6, "rough: {gb}");
    let stretched = mesh.with_vertices(
        mesh.vertices
            .iter()
            .map(|x| Vector3::new(1.6 * x.x, 0.7 * x.y, x.z + 0.3 * x.x * x.x))
            .collect(),
    );
    let gb = SurfaceIntegrals::of(&s, &stretched.vertices)
        .unwrap()
        .gauss_bonnet;
    assert!((gb - 1.0).abs() < 1e-6, "stretched: {gb}");
    let coarse = LoopSurface::new(&mesh, TriangleRule::dunavant(2).unwrap()).unwrap();
    let gb_coarse = SurfaceIntegrals::of(&coarse, &rough.vertices)
        .unwrap()
        .gauss_bonnet;
    assert!(
        (gb_coarse - 1.0).abs() > 10.0 * (gb - 1.0).abs(),
        "a cruder rule must be worse"
    );
}

#[test]
fn sphere_area_volume_and_bending_integral_converge() {
    let mut prev: Option<f64> = None;
    for level in 2..=5 {
        let mesh = icosphere(level);
        let i = SurfaceIntegrals::of(&surface(&mesh), &mesh.vertices).unwrap();
        let err = i.bending_integral - 1.0;
        assert!(
            err > 0.0,
            "a non-spherical closed surface has W > 1 (Willmore)"
        );
        if let Some(p) = prev {
            let order = (p / err).log2();
            assert!(order > 0.9, "level {level}: bending order {order}");
        }
        prev = Some(err);
        assert!((i.reduced_volume() - 1.0).abs() < 1e-4 * 4f64.powi(3 - level as i32).max(0.01));
    }
}
